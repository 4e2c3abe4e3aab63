//! Axis ranges, tick positions and tick labels.

/// The finite minimum and maximum of `values`, or `None` if there is no finite value.
pub(crate) fn finite_bounds(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for v in values {
        if v.is_finite() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    (lo <= hi).then_some((lo, hi))
}

/// Merges two optional bounds.
pub(crate) fn union(a: Option<(f64, f64)>, b: Option<(f64, f64)>) -> Option<(f64, f64)> {
    match (a, b) {
        (Some(a), Some(b)) => Some((a.0.min(b.0), a.1.max(b.1))),
        (a, None) => a,
        (None, b) => b,
    }
}

/// Largest magnitude an axis limit may have, so that spans and tick arithmetic stay finite.
const LIMIT: f64 = 1e300;

/// Turns data bounds into an axis range: a margin of `margin` times the span on each side; a
/// zero (or negligible) span is widened around its value; no data gives `[0, 1]`.
pub(crate) fn axis_range(bounds: Option<(f64, f64)>, margin: f64) -> (f64, f64) {
    let Some((lo, hi)) = bounds else {
        return (0.0, 1.0);
    };
    let (lo, hi) = (lo.clamp(-LIMIT, LIMIT), hi.clamp(-LIMIT, LIMIT));
    let scale = lo.abs().max(hi.abs());
    let span = hi - lo;
    if span <= scale * 1e-12 || span <= f64::MIN_POSITIVE {
        let c = 0.5 * (lo + hi);
        let d = if c.abs() > 1e-200 { 0.1 * c.abs() } else { 1.0 };
        return (c - d, c + d);
    }
    (lo - margin * span, hi + margin * span)
}

/// Widens a tight range to the nearest round values (multiples of a tick step for about
/// six ticks) when they are within 2 % of the span, so that an axis of 0 ... 59.99 s ends
/// on a labelled 60.
pub(crate) fn snap_to_ticks((lo, hi): (f64, f64)) -> (f64, f64) {
    let t = nice_ticks(lo, hi, 6);
    if t.step.is_nan() || t.step <= 0.0 {
        return (lo, hi);
    }
    let tol = 0.02 * (hi - lo);
    let up = (hi / t.step).ceil() * t.step;
    let down = (lo / t.step).floor() * t.step;
    (
        if lo - down <= tol { down } else { lo },
        if up - hi <= tol { up } else { hi },
    )
}

/// Tick positions of an axis: major ticks (labelled, with a grid line) at a step of 1, 2 or 5
/// times a power of ten, and minor ticks (a fainter grid line) half way between.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Ticks {
    pub major: Vec<f64>,
    pub minor: Vec<f64>,
    pub step: f64,
}

/// Ticks for `[lo, hi]` with about `target` major ticks (never more than about twice that).
pub(crate) fn nice_ticks(lo: f64, hi: f64, target: usize) -> Ticks {
    let span = hi - lo;
    let target = target.max(1) as f64;
    if span.is_nan() || span <= 0.0 || !span.is_finite() {
        return Ticks {
            major: vec![lo],
            minor: vec![],
            step: 0.0,
        };
    }
    // The step of 1, 2 or 5 times a power of ten whose tick count is nearest the target
    // (the coarser one on a tie).
    let raw = span / target;
    let mag = 10f64.powf(raw.log10().floor());
    let count = |step: f64| ((hi / step + 1e-9).floor() - (lo / step - 1e-9).ceil() + 1.0).max(0.0);
    let step = [1.0, 2.0, 5.0, 10.0, 20.0]
        .iter()
        .map(|m| m * mag)
        .min_by(|a, b| {
            let da = (count(*a) - target).abs();
            let db = (count(*b) - target).abs();
            da.total_cmp(&db).then(b.total_cmp(a))
        })
        .unwrap_or(raw);
    let at = |k: f64, step: f64| {
        let v = k * step;
        if v.abs() < step * 1e-9 {
            0.0
        } else {
            v
        }
    };
    let k0 = (lo / step - 1e-9).ceil();
    let k1 = (hi / step + 1e-9).floor();
    let major: Vec<f64> = (0..=((k1 - k0).max(-1.0) as i64).min(1000))
        .map(|i| at(k0 + i as f64, step))
        .collect();
    let half = step / 2.0;
    let m0 = (lo / half - 1e-9).ceil();
    let m1 = (hi / half + 1e-9).floor();
    let minor: Vec<f64> = (0..=((m1 - m0).max(-1.0) as i64).min(2000))
        .map(|i| m0 + i as f64)
        .filter(|k| k.rem_euclid(2.0) != 0.0)
        .map(|k| at(k, half))
        .collect();
    Ticks { major, minor, step }
}

/// How the labels of one axis are written: a fixed number of decimals, in exponent form
/// (with one exponent for the whole axis) when the values are very large or very small.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TickFormat {
    exponent: Option<i32>,
    decimals: usize,
}

fn decimals_for(step: f64) -> usize {
    if step.is_nan() || step <= 0.0 || !step.is_finite() {
        return 0;
    }
    (-step.log10() - 1e-9).ceil().clamp(0.0, 12.0) as usize
}

impl TickFormat {
    /// The format for these ticks: just enough decimals to tell neighbouring ticks apart.
    pub(crate) fn for_ticks(ticks: &Ticks) -> Self {
        let max_abs = ticks.major.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if max_abs >= 1e5 || (max_abs > 0.0 && max_abs < 1e-3) {
            let e = max_abs.log10().floor() as i32;
            let mantissa_step = if ticks.step > 0.0 {
                ticks.step / 10f64.powi(e)
            } else {
                1.0
            };
            Self {
                exponent: Some(e),
                decimals: decimals_for(mantissa_step),
            }
        } else if ticks.step > 0.0 {
            Self {
                exponent: None,
                decimals: decimals_for(ticks.step),
            }
        } else {
            // A single tick (degenerate axis): show the value with a few significant digits.
            let d = if max_abs > 0.0 {
                (3 - max_abs.log10().floor() as i32).clamp(0, 12) as usize
            } else {
                0
            };
            Self {
                exponent: None,
                decimals: d,
            }
        }
    }

    /// The label of one tick value, with a true minus sign.
    pub(crate) fn format(&self, v: f64) -> String {
        let s = match self.exponent {
            Some(_) if v == 0.0 => "0".to_string(),
            Some(e) => format!("{:.*}e{}", self.decimals, v / 10f64.powi(e), e),
            None => format!("{:.*}", self.decimals, v),
        };
        // No "-0.0": a label that rounds to zero is written without a sign.
        let negative_zero = s.starts_with('-')
            && s[1..]
                .split('e')
                .next()
                .is_some_and(|m| m.chars().all(|c| c == '0' || c == '.'));
        if negative_zero {
            s[1..].to_string()
        } else if let Some(rest) = s.strip_prefix('-') {
            format!("\u{2212}{rest}")
        } else {
            s
        }
    }
}

/// A linear f64 axis with explicit tick positions (plotters' own `WithKeyPoints` combinator
/// cannot be given label formatters for f64 axes).
#[derive(Debug, Clone)]
pub(crate) struct TickAxis {
    lo: f64,
    hi: f64,
    major: Vec<f64>,
    minor: Vec<f64>,
}

impl TickAxis {
    pub(crate) fn new(range: (f64, f64), ticks: &Ticks) -> Self {
        Self {
            lo: range.0,
            hi: range.1,
            major: ticks.major.clone(),
            minor: ticks.minor.clone(),
        }
    }
}

impl plotters::coord::ranged1d::Ranged for TickAxis {
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;
    type ValueType = f64;

    /// The same linear map as plotters' `RangedCoordf64`.
    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let span = self.hi - self.lo;
        let actual = limit.1 - limit.0;
        if span == 0.0 || actual == 0 {
            return (limit.0 + limit.1) / 2;
        }
        let t = (*v - self.lo) / span;
        if !t.is_finite() {
            return if t > 0.0 { limit.1 } else { limit.0 };
        }
        if actual > 0 {
            limit.0 + (f64::from(actual) * t + 1e-3).floor() as i32
        } else {
            limit.0 + (f64::from(actual) * t - 1e-3).ceil() as i32
        }
    }

    fn key_points<H: plotters::coord::ranged1d::KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.minor.clone()
        } else {
            self.major.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges() {
        assert_eq!(axis_range(None, 0.05), (0.0, 1.0));
        assert_eq!(axis_range(Some((0.0, 10.0)), 0.05), (-0.5, 10.5));
        let (a, b) = axis_range(Some((2.0, 2.0)), 0.05);
        assert!(a < 2.0 && b > 2.0);
        let (a, b) = axis_range(Some((0.0, 0.0)), 0.05);
        assert_eq!((a, b), (-1.0, 1.0));
        let (a, b) = axis_range(Some((-f64::MAX, f64::MAX)), 0.05);
        assert!(a.is_finite() && b.is_finite() && (b - a).is_finite());
    }

    #[test]
    fn ticks_and_labels() {
        let t = nice_ticks(0.0, 60.0, 6);
        assert_eq!(t.major, vec![0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0]);
        assert_eq!(t.minor.len(), 6);
        let f = TickFormat::for_ticks(&t);
        assert_eq!(f.format(20.0), "20");
        let t = nice_ticks(-0.52, 0.52, 5);
        let f = TickFormat::for_ticks(&t);
        let labels: Vec<String> = t.major.iter().map(|&v| f.format(v)).collect();
        assert_eq!(labels, ["\u{2212}0.4", "\u{2212}0.2", "0.0", "0.2", "0.4"]);
        for (step, decimals) in [
            (0.1, 1),
            (0.2, 1),
            (0.5, 1),
            (1.0, 0),
            (2.0, 0),
            (0.05, 2),
            (0.01, 2),
        ] {
            assert_eq!(decimals_for(step), decimals, "step {step}");
        }
        let t = nice_ticks(-0.5, -0.14, 4);
        let f = TickFormat::for_ticks(&t);
        assert_eq!(f.format(-0.2), "\u{2212}0.2");
        let t = nice_ticks(0.0, 3e-6, 3);
        let f = TickFormat::for_ticks(&t);
        assert_eq!(f.format(1e-6), "1e-6");
        assert_eq!(f.format(0.0), "0");
    }

    #[test]
    fn snapping() {
        assert_eq!(snap_to_ticks((0.0, 59.99)), (0.0, 60.0));
        assert_eq!(snap_to_ticks((0.3, 55.0)), (0.0, 55.0));
        assert_eq!(snap_to_ticks((3.0, 7.0)), (3.0, 7.0));
    }
}
