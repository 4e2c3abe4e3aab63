//! One quantile for the workspace: `uam_plot::quantile_sorted` agrees with the copy in
//! `uam_sim::campaign` (which is to be replaced by it; remove this test with that copy).

use proptest::prelude::*;
use uam_plot::{quantile_sorted, sorted_finite};
use uam_sim::campaign::quantile as sim_quantile;

proptest! {
    #[test]
    fn agrees_with_the_campaign_summary(
        raw in prop::collection::vec(-1e6f64..1e6, 1..80),
        p in 0.0f64..=1.0,
    ) {
        let v = sorted_finite(&raw);
        let ours = quantile_sorted(&v, p).unwrap();
        let theirs = sim_quantile(&v, p);
        // Both interpolate linearly between the same order statistics (type 7); the two
        // ways of writing the interpolation differ only by rounding.
        let scale = v.iter().fold(f64::MIN_POSITIVE, |m, x| m.max(x.abs()));
        prop_assert!(
            (ours - theirs).abs() <= 4.0 * f64::EPSILON * scale,
            "p {p}: ours {ours}, sim {theirs}"
        );
    }
}

#[test]
fn agrees_on_the_summary_quantiles() {
    // The quantiles the campaign summary reports (median, 95 %) on a few fixed samples.
    for v in [
        vec![0.25],
        vec![1.0, 2.0, 3.0, 4.0],
        (0..100).map(|k| f64::from(k * k) * 1e-3).collect(),
    ] {
        for p in [0.5, 0.95] {
            let ours = quantile_sorted(&v, p).unwrap();
            let theirs = sim_quantile(&v, p);
            assert!(
                (ours - theirs).abs() <= 1e-12 * theirs.abs().max(1.0),
                "{ours} {theirs}"
            );
        }
    }
    assert!(quantile_sorted(&[], 0.5).is_none() && sim_quantile(&[], 0.5).is_nan());
}
