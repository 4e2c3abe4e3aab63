//! Cross-checks between the two formulations of the model (Christoffel vs Newton-Euler).
use uam_model::{Model, Params, Vector8};

fn state(seed: u64) -> (Vector8, Vector8) {
    // Small deterministic pseudo-random generator (no dependency needed here).
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let xi = Vector8::from_fn(|i, _| if i < 3 { 3.0 * next() } else { 1.2 * next() });
    let xd = Vector8::from_fn(|_, _| 2.0 * next());
    (xi, xd)
}

#[test]
fn christoffel_times_velocity_equals_newton_euler_bias() {
    let mut p = Params::default();
    p.arm.link1.inertia = [[2e-4, 1e-5, -2e-5], [1e-5, 3e-4, 4e-6], [-2e-5, 4e-6, 1e-4]];
    for payload in [0.0, 0.025] {
        let m = Model::new(&p).with_payload(payload);
        for seed in 0..50 {
            let (xi, xd) = state(seed);
            let c = m.coriolis_matrix(&xi, &xd);
            let h = m.bias_forces(&xi, &xd);
            let ch = c * xd;
            let err = (ch - h).norm() / h.norm().max(1e-12);
            assert!(err < 1e-12, "seed {seed}: rel err {err}\n{ch}\n{h}");
            let b1 = m.mass_matrix(&xi);
            let b2 = m.terms(&xi, &xd).mass_matrix;
            assert!((b1 - b2).norm() < 1e-14 * b1.norm());
        }
    }
}
