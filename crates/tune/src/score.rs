//! From the runs of one candidate to one number: the objective's terms aggregated over the
//! cases, plus the penalties of the constraints.

use crate::file::{Aggregate, Combine};

/// What the runs of one case gave.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseOutcome {
    /// Ran to the end.
    pub completed: bool,
    /// Time covered by the run (s): its duration, or when it diverged.
    pub reached: f64,
    /// The case's duration (s).
    pub duration: f64,
    /// The values of [`crate::Tuning::metric_paths`], in order (NaN where missing).
    pub values: Vec<f64>,
}

/// What one candidate gave on every case.
#[derive(Debug, Clone, PartialEq)]
pub enum Measurement {
    /// The candidate's settings break a rule of the controller (e.g. `p / q` out of (1, 2)),
    /// so nothing ran.
    Invalid(String),
    /// One outcome per case.
    Ran(Vec<CaseOutcome>),
}

/// Linear-interpolated quantile of sorted values, `p` in [0, 1]: the workspace's, as a
/// campaign's summary takes it.
fn quantile(sorted: &[f64], p: f64) -> f64 {
    uam_stats::quantile_sorted(sorted, p).unwrap_or(f64::NAN)
}

/// Combines the values of several paths of one case.
pub fn combine(how: Combine, v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    match how {
        Combine::Sum => v.iter().sum(),
        Combine::Mean => v.iter().sum::<f64>() / v.len() as f64,
        Combine::Rms => (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt(),
        Combine::Max => v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    }
}

/// Aggregates the cases' values; NaN values (missing, or diverged cases) are left out, and
/// with none left the result is NaN.
pub fn aggregate(how: Aggregate, v: &[f64]) -> f64 {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| !x.is_nan()).collect();
    if s.is_empty() {
        return f64::NAN;
    }
    s.sort_by(f64::total_cmp);
    match how {
        Aggregate::Mean => s.iter().sum::<f64>() / s.len() as f64,
        Aggregate::Median => quantile(&s, 0.5),
        Aggregate::P95 => quantile(&s, 0.95),
        Aggregate::Max => s[s.len() - 1],
    }
}

/// Penalty of a cap: `penalty (value - cap) / cap` above the cap (`penalty (value - cap)`
/// for a cap of 0), 0 below it or when the value is undefined.
pub fn cap_penalty(value: f64, cap: f64, penalty: f64) -> f64 {
    if !(value > cap) {
        return 0.0;
    }
    let excess = value - cap;
    penalty * if cap > 0.0 { excess / cap } else { excess }
}

/// Penalty of the diverged cases: `diverged (2 - reached / duration)` per diverged case,
/// averaged over the cases (a case that diverges later costs less, so that the search can
/// tell diverging candidates apart).
pub fn divergence_penalty(cases: &[CaseOutcome], diverged: f64) -> f64 {
    if cases.is_empty() {
        return 0.0;
    }
    let sum: f64 = cases
        .iter()
        .filter(|c| !c.completed)
        .map(|c| {
            let frac = if c.duration > 0.0 {
                (c.reached / c.duration).clamp(0.0, 1.0)
            } else {
                0.0
            };
            diverged * (2.0 - frac)
        })
        .sum();
    sum / cases.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn combine_and_aggregate() {
        assert_eq!(combine(Combine::Sum, &[1.0, 2.0]), 3.0);
        assert_eq!(combine(Combine::Max, &[1.0, 2.0]), 2.0);
        assert!((combine(Combine::Rms, &[3.0, 4.0]) - 12.5f64.sqrt()).abs() < 1e-15);
        assert_eq!(aggregate(Aggregate::Mean, &[1.0, f64::NAN, 3.0]), 2.0);
        assert_eq!(aggregate(Aggregate::Max, &[1.0, 5.0, 3.0]), 5.0);
        assert_eq!(aggregate(Aggregate::Median, &[1.0, 5.0, 3.0]), 3.0);
        let v: Vec<f64> = (0..=100).map(f64::from).collect();
        assert!((aggregate(Aggregate::P95, &v) - 95.0).abs() < 1e-12);
        assert!(aggregate(Aggregate::Mean, &[f64::NAN]).is_nan());
    }

    #[test]
    fn caps_and_divergence() {
        assert_eq!(cap_penalty(1.0, 2.0, 100.0), 0.0);
        assert_eq!(cap_penalty(3.0, 2.0, 100.0), 50.0);
        assert_eq!(cap_penalty(0.5, 0.0, 10.0), 5.0);
        assert_eq!(cap_penalty(f64::NAN, 1.0, 10.0), 0.0);
        let c = |completed, reached| CaseOutcome {
            completed,
            reached,
            duration: 60.0,
            values: vec![],
        };
        assert_eq!(
            divergence_penalty(&[c(true, 60.0), c(true, 60.0)], 1000.0),
            0.0
        );
        // One of two diverged at 30 s: 1000 * 1.5 / 2.
        assert_eq!(
            divergence_penalty(&[c(true, 60.0), c(false, 30.0)], 1000.0),
            750.0
        );
        // Diverging later costs less.
        assert!(
            divergence_penalty(&[c(false, 50.0)], 1000.0)
                < divergence_penalty(&[c(false, 10.0)], 1000.0)
        );
    }
}
