//! The quantile of the workspace: known values (R's and NumPy's default, type 7) and the
//! properties that define it.

use proptest::prelude::*;
use uam_stats::{quantile_sorted, sorted_finite};

#[test]
fn known_values() {
    let q = |v: &[f64], p: f64| quantile_sorted(v, p).unwrap();
    let v = [1.0, 2.0, 3.0, 4.0];
    // numpy.quantile([1, 2, 3, 4], [0, 0.1, 0.25, 0.5, 0.95, 1]).
    assert_eq!(q(&v, 0.0), 1.0);
    assert!((q(&v, 0.1) - 1.3).abs() < 1e-15);
    assert_eq!(q(&v, 0.25), 1.75);
    assert_eq!(q(&v, 0.5), 2.5);
    assert!((q(&v, 0.95) - 3.85).abs() < 1e-15);
    assert_eq!(q(&v, 1.0), 4.0);
    // R: quantile(c(1, 3, 7, 15, 31), c(0.3, 0.5, 0.75)) gives 3.8, 7, 15.
    let v = [1.0, 3.0, 7.0, 15.0, 31.0];
    assert!((q(&v, 0.3) - 3.8).abs() < 1e-15);
    assert_eq!(q(&v, 0.5), 7.0);
    assert_eq!(q(&v, 0.75), 15.0);
    // numpy.percentile([[10, 7, 4], [3, 2, 1]], 50) is 3.5 (the example of its manual).
    let v = sorted_finite(&[10.0, 7.0, 4.0, 3.0, 2.0, 1.0]);
    assert_eq!(q(&v, 0.5), 3.5);
    // One value: every quantile is that value.
    for p in [0.0, 0.3, 1.0] {
        assert_eq!(q(&[5.0], p), 5.0);
    }
    assert_eq!(q(&[10.0, 20.0], 0.9), 19.0);
}

#[test]
fn edge_cases() {
    assert_eq!(quantile_sorted(&[], 0.5), None);
    assert_eq!(quantile_sorted(&[1.0, 2.0], f64::NAN), None);
    // p is clamped to [0, 1].
    assert_eq!(quantile_sorted(&[1.0, 2.0], -3.0), Some(1.0));
    assert_eq!(quantile_sorted(&[1.0, 2.0], 7.0), Some(2.0));
    assert_eq!(quantile_sorted(&[1.0, 2.0], f64::INFINITY), Some(2.0));
    // Neighbours whose difference overflows.
    let v = [-f64::MAX, f64::MAX];
    assert_eq!(quantile_sorted(&v, 0.5), Some(0.0));
    // 0.25 (-MAX) + 0.75 MAX: exact with a fused multiply-add, one ulp off without (the
    // default build is portable, without fusing).
    let q = quantile_sorted(&v, 0.75).expect("a value");
    assert!(
        (q - 0.5 * f64::MAX).abs() <= f64::EPSILON * 0.5 * f64::MAX,
        "{q:e}"
    );
    // Infinite order statistics give infinite quantiles next to them.
    let v = [f64::NEG_INFINITY, 0.0, 1.0, f64::INFINITY];
    assert_eq!(quantile_sorted(&v, 0.1), Some(f64::NEG_INFINITY));
    assert_eq!(quantile_sorted(&v, 0.5), Some(0.5));
    assert_eq!(quantile_sorted(&v, 0.9), Some(f64::INFINITY));
    // Unsorted input or NaN inside: some value, no panic.
    let _ = quantile_sorted(&[3.0, 1.0, 2.0], 0.4);
    let _ = quantile_sorted(&[1.0, f64::NAN, 2.0], 0.4);
    // sorted_finite drops what is not finite and sorts the rest.
    let v = sorted_finite(&[3.0, f64::NAN, -1.0, f64::INFINITY, 2.0, f64::NEG_INFINITY]);
    assert_eq!(v, [-1.0, 2.0, 3.0]);
}

fn sample() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(-1e6f64..1e6, 1..60).prop_map(|v| sorted_finite(&v))
}

proptest! {
    #[test]
    fn within_the_sample_and_monotone(v in sample(), p in 0.0f64..=1.0, dp in 0.0f64..=1.0) {
        let q = quantile_sorted(&v, p).unwrap();
        prop_assert!(v[0] <= q && q <= v[v.len() - 1]);
        let q2 = quantile_sorted(&v, (p + dp).min(1.0)).unwrap();
        prop_assert!(q2 >= q, "p {p} -> {q}, p {} -> {q2}", p + dp);
        prop_assert_eq!(quantile_sorted(&v, 0.0), Some(v[0]));
        prop_assert_eq!(quantile_sorted(&v, 1.0), Some(v[v.len() - 1]));
    }

    #[test]
    fn hits_the_order_statistics(v in sample()) {
        // Type 7 is the polyline through (k / (n - 1), x_k).
        let n = v.len();
        let scale = v.iter().fold(1.0f64, |m, x| m.max(x.abs()));
        for (k, &x) in v.iter().enumerate() {
            let p = if n == 1 { 0.5 } else { k as f64 / (n - 1) as f64 };
            let q = quantile_sorted(&v, p).unwrap();
            prop_assert!((q - x).abs() <= 1e-12 * scale, "k {k}: {q} vs {x}");
        }
    }

    #[test]
    fn a_constant_sample_gives_the_constant(c in -1e6f64..1e6, n in 1usize..40, p in 0.0f64..=1.0) {
        prop_assert_eq!(quantile_sorted(&vec![c; n], p), Some(c));
    }

    #[test]
    fn equivariant(v in sample(), p in 0.0f64..=1.0, a in 0.1f64..10.0, b in -100.0f64..100.0) {
        let scale = v.iter().fold(1.0f64, |m, x| m.max(x.abs()));
        let q = quantile_sorted(&v, p).unwrap();
        // An affine map with a > 0 moves the quantile with it ...
        let moved: Vec<f64> = v.iter().map(|x| a * x + b).collect();
        let qm = quantile_sorted(&moved, p).unwrap();
        prop_assert!((qm - (a * q + b)).abs() <= 1e-9 * (a * scale + b.abs()));
        // ... and a reflection swaps p and 1 - p.
        let reflected: Vec<f64> = v.iter().rev().map(|x| -x).collect();
        let qr = quantile_sorted(&reflected, 1.0 - p).unwrap();
        prop_assert!((qr + q).abs() <= 1e-9 * scale, "{qr} vs {q}");
    }
}
