//! The little statistics the distribution figures need, and the quantile of the workspace.

/// The `p`-quantile of values sorted ascending, interpolating linearly between order
/// statistics: with `n` values `x_0 <= ... <= x_(n-1)` and `h = (n - 1) p`, it is
/// `x_i + (h - i) (x_(i+1) - x_i)` for `i = floor(h)` (Hyndman and Fan's type 7, the
/// default of R, NumPy and pandas). So `p = 0` gives the minimum, `p = 1` the maximum, and
/// the median of an even number of values is the mean of the middle two.
///
/// `p` is clamped to `[0, 1]`. `None` for an empty slice or a NaN `p`. The values must be
/// sorted (see [`sorted_finite`]); NaN among them gives an unspecified value, never a panic.
///
/// **Choice:** the interpolation is written `x_i + t (x_(i+1) - x_i)`, not
/// `(1 - t) x_i + t x_(i+1)`: it is exact when the two order statistics are equal (the
/// quantiles of a constant sample are that constant), never leaves `[x_i, x_(i+1)]`, and
/// does not decrease as `p` grows. The two forms differ by a few units in the last place
/// otherwise. Where `x_(i+1) - x_i` is not finite (an infinite order statistic, or values
/// near `f64::MAX` of both signs), the second form is used, so that a quantile between
/// `-inf` and a finite value is `-inf`.
pub fn quantile_sorted(sorted: &[f64], p: f64) -> Option<f64> {
    let n = sorted.len();
    if n == 0 || p.is_nan() {
        return None;
    }
    let h = (n - 1) as f64 * p.clamp(0.0, 1.0);
    let i = (h.floor() as usize).min(n - 1);
    let t = h - i as f64;
    let a = sorted[i];
    let Some(&b) = sorted.get(i + 1) else {
        return Some(a);
    };
    if t == 0.0 {
        return Some(a);
    }
    let d = b - a;
    let q = if d.is_finite() {
        a + t * d
    } else {
        (1.0 - t) * a + t * b
    };
    // Rounding (or a fused multiply-add) must not carry the value past its neighbours.
    Some(if a <= b { q.clamp(a, b) } else { q })
}

/// The finite values of `values` (NaN and infinities left out), sorted ascending: the input
/// [`quantile_sorted`] expects.
pub fn sorted_finite(values: &[f64]) -> Vec<f64> {
    let mut v: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    v.sort_unstable_by(|a, b| a.total_cmp(b));
    v
}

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
    fn quantiles_match_numpy() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile_sorted(&v, 0.5), Some(2.5));
        assert_eq!(quantile_sorted(&v, 0.25), Some(1.75));
        assert!((quantile_sorted(&v, 0.95).unwrap() - 3.85).abs() < 1e-12);
        assert_eq!(quantile_sorted(&v, 0.0), Some(1.0));
        assert_eq!(quantile_sorted(&v, 1.0), Some(4.0));
        assert_eq!(quantile_sorted(&[], 0.5), None);
    }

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
