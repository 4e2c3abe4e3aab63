//! The forward dynamics' path for robots whose joints are all revolute about a coordinate
//! axis of a joint frame translated only (elementary rotations, offsets along an axis,
//! diagonal inertias) against its general path (`RobotModel::on_general_path`), and against
//! the equations of motion by the mass matrix, bias and gravity (composite rigid bodies and
//! Newton-Euler), on random trees of 0-12 such joints and on the hexarotor with the shipped
//! robot file's arm, with and without payload: equal to 1e-12.

mod common;

use common::{hextilt_arm5_axes, random_axes_robot, random_robot};
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use uam_model::robot::RobotModel;

fn amax(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |m, x| m.max(x.abs()))
}

/// `|a - b|_inf <= tol * max(|a|_inf, 1)`, with the vectors in the message.
fn assert_close(a: &[f64], b: &[f64], tol: f64, what: &str) {
    let scale = amax(a).max(1.0);
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() <= tol * scale, "{what}: {a:?} vs {b:?}");
    }
}

/// Both forward dynamics of `model` on the two paths at a random state and inputs, and the
/// special path's against `M^-1 (U - C xi_dot - G - D q_dot)`.
fn check(model: &RobotModel, seed: u64, what: &str) {
    let general = model.on_general_path();
    assert!(
        model.on_axes_path() && !general.on_axes_path(),
        "{what}: paths"
    );
    let (nv, n, m) = (model.dof(), model.n_joints(), model.n_rotors());
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut xi: Vec<f64> = (0..nv).map(|_| rng.random_range(-2.0..2.0)).collect();
    xi[4] = rng.random_range(-1.2..1.2);
    let xd: Vec<f64> = (0..nv).map(|_| rng.random_range(-3.0..3.0)).collect();
    let u: Vec<f64> = (0..m).map(|_| rng.random_range(0.0..10.0)).collect();
    let tau: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let ext: Vec<f64> = (0..nv).map(|_| rng.random_range(-1.0..1.0)).collect();
    let w = model.rotor_wrench(&u);
    let fast = model
        .forward_dynamics_wrench(&xi, &xd, &w, &tau, &ext)
        .expect("solve");
    let slow = general
        .forward_dynamics_wrench(&xi, &xd, &w, &tau, &ext)
        .expect("solve");
    assert_close(&fast, &slow, 1e-12, what);
    let forces = model.generalized_forces(&xi, &u, &tau);
    let total: Vec<f64> = forces.iter().zip(&ext).map(|(a, b)| a + b).collect();
    let fast2 = model.forward_dynamics(&xi, &xd, &total).expect("solve");
    let slow2 = general.forward_dynamics(&xi, &xd, &total).expect("solve");
    assert_close(&fast2, &slow2, 1e-12, what);
    // M xi_ddot = U - C xi_dot - G - D q_dot, by Cholesky of M.
    let mm = model.mass_matrix(&xi).to_dmatrix();
    let (b, g, d) = (
        model.bias_forces(&xi, &xd),
        model.gravity_vector(&xi),
        model.damping_forces(&xd),
    );
    let rhs: Vec<f64> = (0..nv).map(|i| total[i] - b[i] - g[i] - d[i]).collect();
    let want = mm
        .cholesky()
        .expect("M is positive definite")
        .solve(&DMatrix::from_column_slice(nv, 1, &rhs));
    assert_close(&fast2, want.as_slice(), 1e-10, what);
}

#[test]
fn coordinate_axis_path_equals_the_general_path_on_random_robots() {
    for seed in 0..48u64 {
        let n = (seed % 13) as usize;
        let d = random_axes_robot(seed, n, 1 + (seed % 12) as usize, seed % 2 == 0);
        let model = RobotModel::new(&d).expect("valid");
        check(&model, seed, &format!("seed {seed}, {n} joints"));
        // A payload (on an axis or not) changes the end effector's link's inertia.
        check(
            &model.with_payload(0.2),
            seed + 1000,
            &format!("seed {seed}, payload"),
        );
    }
}

#[test]
fn coordinate_axis_path_on_the_shipped_arm() {
    let model = RobotModel::new(&hextilt_arm5_axes()).expect("valid");
    for seed in 0..8u64 {
        check(&model, seed, "hextilt-arm5 axes");
        check(
            &model.with_payload(0.15),
            seed,
            "hextilt-arm5 axes, payload",
        );
    }
}

#[test]
fn other_joints_take_the_general_path() {
    // Rotated joint frames, axes off the coordinate axes, prismatic joints.
    for seed in 0..8u64 {
        let model = RobotModel::new(&random_robot(seed, 1 + seed as usize, 4, true)).expect("ok");
        assert!(!model.on_axes_path(), "seed {seed}");
    }
    let mut d = hextilt_arm5_axes();
    d.joints[2].kind = uam_model::robot::JointKind::Prismatic;
    assert!(!RobotModel::new(&d).expect("valid").on_axes_path());
}
