//! The bounded search space: each free value between its bounds, on a linear or a
//! logarithmic scale, mapped to an unbounded coordinate that the optimizer moves.
//!
//! Coordinate `u` (unbounded) -> `t = reflect(u)` in `[0, 1]` -> value:
//! `low + t (high - low)` on a linear scale, `low (high / low)^t` on a log scale.
//!
//! **Choice:** box bounds by reflection (a triangle wave of period 2): every coordinate maps
//! into the box, a candidate beyond a bound lands as far inside it, the map is continuous and
//! the optimizer keeps its own unbounded coordinates (no repair of its state, no penalty).
//! Scaling every value to the unit interval makes one step size fit all of them; on a log
//! scale, equal steps are equal ratios.

use serde::{Deserialize, Serialize};

/// How a value is spread between its bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scale {
    /// Equal steps are equal differences.
    Linear,
    /// Equal steps are equal ratios (bounds > 0).
    #[default]
    Log,
}

/// One bounded coordinate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounded {
    /// Lower bound (> 0 on a log scale).
    pub low: f64,
    /// Upper bound (> `low`).
    pub high: f64,
    /// Scale.
    pub scale: Scale,
}

/// The triangle wave of period 2 that folds the real line onto `[0, 1]`
/// (`reflect(u) = u` on `[0, 1]`, mirrored at each bound).
pub fn reflect(u: f64) -> f64 {
    if !u.is_finite() {
        return 0.5;
    }
    let t = u.rem_euclid(2.0);
    if t > 1.0 {
        2.0 - t
    } else {
        t
    }
}

impl Bounded {
    /// Whether the bounds are usable: finite, `low < high`, `low > 0` on a log scale.
    pub fn check(&self) -> Result<(), String> {
        if !(self.low.is_finite() && self.high.is_finite()) {
            return Err("bounds must be finite".into());
        }
        if !(self.low < self.high) {
            return Err(format!(
                "low = {} must be below high = {}",
                self.low, self.high
            ));
        }
        if self.scale == Scale::Log && !(self.low > 0.0) {
            return Err(format!(
                "low = {} must be > 0 on a log scale (use scale = \"linear\" to reach 0)",
                self.low
            ));
        }
        Ok(())
    }

    /// The value at coordinate `u`.
    pub fn value(&self, u: f64) -> f64 {
        let t = reflect(u);
        let v = match self.scale {
            Scale::Linear => self.low + t * (self.high - self.low),
            Scale::Log => self.low * (self.high / self.low).powf(t),
        };
        v.clamp(self.low, self.high)
    }

    /// The coordinate in `[0, 1]` of a value inside the bounds.
    pub fn coordinate(&self, v: f64) -> f64 {
        let t = match self.scale {
            Scale::Linear => (v - self.low) / (self.high - self.low),
            Scale::Log => (v / self.low).ln() / (self.high / self.low).ln(),
        };
        t.clamp(0.0, 1.0)
    }

    /// Whether `v` lies within the bounds.
    pub fn contains(&self, v: f64) -> bool {
        v >= self.low && v <= self.high
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reflection_folds_into_the_unit_interval() {
        for (u, t) in [
            (0.25, 0.25),
            (1.25, 0.75),
            (-0.25, 0.25),
            (2.5, 0.5),
            (-1.75, 0.25),
            (1.0, 1.0),
            (0.0, 0.0),
        ] {
            assert!((reflect(u) - t).abs() < 1e-12, "{u}");
        }
        assert_eq!(reflect(f64::NAN), 0.5);
    }

    #[test]
    fn values_and_coordinates_are_inverse() {
        let log = Bounded {
            low: 0.1,
            high: 1000.0,
            scale: Scale::Log,
        };
        let lin = Bounded {
            low: -2.0,
            high: 6.0,
            scale: Scale::Linear,
        };
        for b in [log, lin] {
            for u in [0.0, 0.1, 0.5, 0.9, 1.0] {
                let v = b.value(u);
                assert!(b.contains(v));
                assert!((b.coordinate(v) - u).abs() < 1e-12);
            }
        }
        // The log scale's middle is the geometric mean.
        assert!((log.value(0.5) - 10.0).abs() < 1e-9);
        assert!((lin.value(0.5) - 2.0).abs() < 1e-12);
        // Beyond a bound: mirrored inside.
        assert!((lin.value(1.25) - lin.value(0.75)).abs() < 1e-12);
    }

    #[test]
    fn bad_bounds_are_refused() {
        let b = |low, high, scale| Bounded { low, high, scale };
        assert!(b(1.0, 1.0, Scale::Linear).check().is_err());
        assert!(b(2.0, 1.0, Scale::Linear).check().is_err());
        assert!(b(0.0, 1.0, Scale::Log).check().is_err());
        assert!(b(-1.0, 1.0, Scale::Log).check().is_err());
        assert!(b(0.0, 1.0, Scale::Linear).check().is_ok());
        assert!(b(f64::NAN, 1.0, Scale::Linear).check().is_err());
    }
}
