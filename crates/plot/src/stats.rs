//! The little statistics the distribution figures need; the quantile is the workspace's
//! (`uam-stats`).

pub use uam_stats::{quantile_sorted, sorted_finite};

/// Box-plot summary of sorted finite values: quartiles and Tukey whiskers (the most extreme
/// values within 1.5 interquartile ranges of the box).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BoxSummary {
    pub q1: f64,
    pub median: f64,
    pub q3: f64,
    pub whisker_lo: f64,
    pub whisker_hi: f64,
}

pub(crate) fn box_summary(sorted: &[f64]) -> Option<BoxSummary> {
    let q1 = quantile_sorted(sorted, 0.25)?;
    let median = quantile_sorted(sorted, 0.5)?;
    let q3 = quantile_sorted(sorted, 0.75)?;
    let iqr = q3 - q1;
    let (lo_fence, hi_fence) = (q1 - 1.5 * iqr, q3 + 1.5 * iqr);
    let whisker_lo = sorted
        .iter()
        .copied()
        .find(|&v| v >= lo_fence)
        .unwrap_or(q1);
    let whisker_hi = sorted
        .iter()
        .rev()
        .copied()
        .find(|&v| v <= hi_fence)
        .unwrap_or(q3);
    Some(BoxSummary {
        q1,
        median,
        q3,
        whisker_lo,
        whisker_hi,
    })
}

/// Shared histogram bin edges for all the values given (sorted, finite): the
/// Freedman-Diaconis width `2 IQR n^(-1/3)`, or Sturges' rule when the IQR is zero, with
/// between 5 and 40 bins; a constant sample gets 5 bins around its value.
pub(crate) fn bin_edges(sorted: &[f64]) -> Vec<f64> {
    let n = sorted.len();
    let (lo, hi) = match (sorted.first(), sorted.last()) {
        (Some(&a), Some(&b)) => (a, b),
        _ => (0.0, 1.0),
    };
    let (lo, hi) = if hi - lo > lo.abs().max(hi.abs()) * 1e-12 && hi > lo {
        (lo, hi)
    } else {
        super::axis::axis_range(Some((lo, hi)), 0.0)
    };
    let span = hi - lo;
    let iqr =
        quantile_sorted(sorted, 0.75).unwrap_or(hi) - quantile_sorted(sorted, 0.25).unwrap_or(lo);
    let bins = if n >= 2 && iqr > 0.0 {
        let width = 2.0 * iqr / (n as f64).cbrt();
        (span / width).ceil()
    } else {
        (n.max(1) as f64).log2().ceil() + 1.0
    };
    let bins = (bins as usize).clamp(5, 40);
    (0..=bins)
        .map(|k| lo + span * k as f64 / bins as f64)
        .collect()
}

/// Counts of `sorted` (finite) values in the bins given by `edges` (the last bin closed).
pub(crate) fn histogram(sorted: &[f64], edges: &[f64]) -> Vec<usize> {
    let bins = edges.len().saturating_sub(1);
    let mut counts = vec![0usize; bins];
    if bins == 0 {
        return counts;
    }
    let (lo, hi) = (edges[0], edges[bins]);
    for &v in sorted {
        if v < lo || v > hi {
            continue;
        }
        let k = (((v - lo) / (hi - lo)) * bins as f64).floor() as usize;
        counts[k.min(bins - 1)] += 1;
    }
    counts
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_counts_everything() {
        let v = sorted_finite(&[0.0, 1.0, 1.0, 2.0, 5.0, f64::NAN, 3.0]);
        let e = bin_edges(&v);
        let c = histogram(&v, &e);
        assert_eq!(c.iter().sum::<usize>(), 6);
        let v = sorted_finite(&[2.0; 10]);
        let e = bin_edges(&v);
        assert_eq!(histogram(&v, &e).iter().sum::<usize>(), 10);
    }

    #[test]
    fn whiskers() {
        let mut v: Vec<f64> = (0..20).map(f64::from).collect();
        v.push(100.0);
        let b = box_summary(&v).unwrap();
        assert_eq!(b.whisker_hi, 19.0);
        assert_eq!(b.whisker_lo, 0.0);
    }
}
