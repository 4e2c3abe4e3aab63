//! The workspace's one quantile: the little statistics that campaign summaries, the
//! convergence study's campaign rule, the tuner's aggregates and the distribution figures
//! share. A leaf crate with no dependencies, so that the simulation crates use the same
//! quantile as the figures without depending on the drawing.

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
}
