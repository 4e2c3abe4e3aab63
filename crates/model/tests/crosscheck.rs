//! Cross-checks between the independent formulations inside the model:
//! - `C(xi, xi_dot) xi_dot` from the Christoffel symbols of `B` (automatic differentiation)
//!   equals the Newton-Euler bias forces of `terms`/`bias_forces`, and `terms` gives the same
//!   `B` as `mass_matrix` (fixed seeds, then proptest over random states and payloads);
//! - `forward_dynamics` (structured Schur-complement solve) equals a general 8x8 LU and a
//!   full Cholesky solve of the same equations, and its result satisfies
//!   `B xi_ddot + C xi_dot + G = U` to rounding.
use nalgebra::Vector3;
use proptest::prelude::*;
use uam_model::{solve_mass_matrix, BodyWrench, Model, Params, SingularMassMatrix, Vector8};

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

/// Default parameters with fully populated (non-diagonal) inertias for both links and a
/// joint offset off the base's z axis, so that every term of the model is exercised (the
/// closed-form sums of the fast path treat each of them separately).
fn params_full_inertia() -> Params {
    let mut p = Params::default();
    p.arm.link1.inertia = [[2e-4, 1e-5, -2e-5], [1e-5, 3e-4, 4e-6], [-2e-5, 4e-6, 1e-4]];
    p.arm.link2.inertia = [
        [3e-5, -2e-6, 5e-6],
        [-2e-6, 2e-5, -3e-6],
        [5e-6, -3e-6, 1e-5],
    ];
    p.base.inertia = [
        [0.0124, 3e-4, -2e-4],
        [3e-4, 0.0131, 1e-4],
        [-2e-4, 1e-4, 0.0248],
    ];
    p.arm.joint_offset = [0.03, -0.02, -0.1];
    p
}

#[test]
fn christoffel_times_velocity_equals_newton_euler_bias() {
    let p = params_full_inertia();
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

fn arb_state() -> impl Strategy<Value = (Vector8, Vector8)> {
    (
        prop::array::uniform8(-1.0..1.0f64),
        prop::array::uniform8(-3.0..3.0f64),
    )
        .prop_map(|(a, v)| {
            // Positions in +-10 m, roll and yaw in +-pi, |theta| < 1.4, joints in +-pi.
            let pi = std::f64::consts::PI;
            let scale = [10.0, 10.0, 10.0, pi, 1.4, pi, pi, pi];
            (
                Vector8::from_fn(|i, _| a[i] * scale[i]),
                Vector8::from_column_slice(&v),
            )
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn christoffel_equals_newton_euler_random(
        (xi, xd) in arb_state(), payload in 0.0..0.1f64, full in any::<bool>(),
    ) {
        let p = if full { params_full_inertia() } else { Params::default() };
        let m = Model::new(&p).with_payload(payload);
        let ch = m.coriolis_matrix(&xi, &xd) * xd;
        let t = m.terms(&xi, &xd);
        // Scale: the size of the individual products |C| |xi_dot| (the sum may cancel).
        let scale = m.coriolis_matrix(&xi, &xd).norm() * xd.norm();
        let err = (ch - t.bias).norm();
        prop_assert!(err <= 1e-12 * scale + 1e-300, "C xi_dot {ch:?}\nbias {:?}\nerr {err:e}", t.bias);
        let b = m.mass_matrix(&xi);
        prop_assert!((b - t.mass_matrix).norm() <= 1e-14 * b.norm());
        let g = m.gravity_vector(&xi);
        prop_assert!((g - t.gravity).norm() <= 1e-14 * g.norm());
    }

    #[test]
    fn forward_dynamics_equals_general_solves(
        (xi, xd) in arb_state(), payload in 0.0..0.1f64,
        forces in prop::array::uniform8(-20.0..20.0f64), full in any::<bool>(),
    ) {
        let p = if full { params_full_inertia() } else { Params::default() };
        let m = Model::new(&p).with_payload(payload);
        let u = Vector8::from_column_slice(&forces);
        let a = m.forward_dynamics(&xi, &xd, &u);
        prop_assert!(a.is_ok(), "forward_dynamics failed at a physical state");
        let a = a.unwrap_or_else(|_| Vector8::zeros());

        // Same equations through the slow path (Christoffel C) and general solvers.
        let b = m.mass_matrix(&xi);
        let rhs = u - m.coriolis_matrix(&xi, &xd) * xd - m.gravity_vector(&xi);
        let lu = b.lu().solve(&rhs);
        prop_assert!(lu.is_some(), "LU failed");
        let lu = lu.unwrap_or_else(Vector8::zeros);
        let chol = b.cholesky().map(|c| c.solve(&rhs));
        prop_assert!(chol.is_some(), "Cholesky failed");
        let chol = chol.unwrap_or_else(Vector8::zeros);

        // Solution error is bounded by cond(B) eps |a|; cond(B) < 1e6 here.
        let tol = 1e-9 * lu.norm().max(1e-12);
        prop_assert!((a - lu).norm() <= tol, "structured {a:?}\nLU {lu:?}");
        prop_assert!((a - chol).norm() <= tol, "structured {a:?}\nCholesky {chol:?}");
        // And the residual of the equations of motion is at rounding level.
        let res = b * a - rhs;
        prop_assert!(res.norm() <= 1e-12 * (rhs.norm() + (b * a).norm()), "residual {res:?}");
    }
}

/// `solve_mass_matrix` refuses a matrix whose Schur complement is not positive definite
/// (massless arm) instead of returning garbage.
#[test]
fn structured_solve_rejects_singular_mass_matrix() {
    let mut p = Params::default();
    p.arm.link1.mass = 0.0;
    p.arm.link2.mass = 0.0;
    p.arm.link1.inertia = [[0.0; 3]; 3];
    p.arm.link2.inertia = [[0.0; 3]; 3];
    let m = Model::new(&p);
    let (xi, _) = state(3);
    let b = m.mass_matrix(&xi);
    let r = Vector8::from_element(1.0);
    assert_eq!(solve_mass_matrix(&b, &r), Err(SingularMassMatrix));
    // The fast path refuses it too: the joints' block of the Schur complement is singular...
    let (_, xd) = state(4);
    assert_eq!(m.forward_dynamics(&xi, &xd, &r), Err(SingularMassMatrix));
    let w = BodyWrench {
        thrust: 20.0,
        torque: Vector3::new(0.01, 0.0, 0.0),
    };
    let ext = Vector8::zeros();
    assert_eq!(
        m.forward_dynamics_wrench(&xi, &xd, &w, [0.0, 0.0], &ext),
        Err(SingularMassMatrix)
    );
    // ...and so is its attitude block when the base has no inertia either.
    p.base.inertia = [[0.0; 3]; 3];
    let m = Model::new(&p);
    assert_eq!(m.forward_dynamics(&xi, &xd, &r), Err(SingularMassMatrix));
    // While the physical model solves at the same state.
    let m = Model::new(&Params::default());
    assert!(m.forward_dynamics(&xi, &xd, &r).is_ok());
}
