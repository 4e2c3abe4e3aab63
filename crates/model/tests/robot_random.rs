//! Invariants of the general model on random robots (trees of 0-12 revolute and prismatic
//! joints with offsets, rotated joint frames and full inertias; 1-12 rotors):
//! - the mass matrix is symmetric positive definite and `1/2 xi_dot^T M xi_dot` is the
//!   kinetic energy computed from the links' velocities;
//! - `M_dot - 2C` is skew-symmetric, with `M_dot` by central differences of `M` along
//!   `xi_dot` and `C(xi, v) w = (b(v + w) - b(v - w)) / 4` from the bias `b = C xi_dot`
//!   (exact for a quadratic form);
//! - the bias is quadratic in `xi_dot`; `G` is the gradient of the potential energy
//!   (central differences);
//! - the forward dynamics solves `M xi_ddot + C xi_dot + G + D q_dot = U`;
//! - the end effector's Jacobian is the derivative of its pose;
//! - free flight without gravity or input (RK4, 1 ms, 10 s) keeps the energy and the linear
//!   and angular momenta to 1e-9.

mod common;

use common::random_robot;
use nalgebra::DMatrix;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use uam_model::robot::{DofVector, RobotModel};

fn state(seed: u64, nv: usize, rate: f64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let mut xi: Vec<f64> = (0..nv).map(|_| rng.random_range(-2.0..2.0)).collect();
    xi[4] = rng.random_range(-1.2..1.2);
    let xd = (0..nv).map(|_| rng.random_range(-rate..rate)).collect();
    (xi, xd)
}

fn amax(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |m, x| m.max(x.abs()))
}

fn axpy(x: &[f64], a: f64, v: &[f64]) -> Vec<f64> {
    x.iter().zip(v).map(|(x, v)| x + a * v).collect()
}

fn model(seed: u64, n: usize, m: usize, damped: bool) -> RobotModel {
    let d = random_robot(seed, n, m, damped);
    RobotModel::new(&d).expect("random robots are valid")
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn mass_matrix_bias_and_gravity(seed in any::<u64>(), n in 0usize..=12, m in 1usize..=12) {
        let model = model(seed, n, m, true).with_payload(0.1);
        let nv = model.dof();
        let (xi, xd) = state(seed, nv, 1.5);
        let mm = model.mass_matrix(&xi).to_dmatrix();
        let scale = mm.amax();
        prop_assert!((&mm - mm.transpose()).amax() <= 1e-13 * scale);
        prop_assert!(mm.clone().cholesky().is_some(), "M not positive definite");
        // Kinetic energy from the links' velocities.
        let v = DMatrix::from_column_slice(nv, 1, &xd);
        let ke = 0.5 * (v.transpose() * &mm * &v)[(0, 0)];
        prop_assert!((model.kinetic_energy(&xi, &xd) - ke).abs() <= 1e-12 * ke);
        // Quadratic bias.
        let b = model.bias_forces(&xi, &xd);
        let s = -1.7;
        let b2 = model.bias_forces(&xi, &xd.iter().map(|x| s * x).collect::<Vec<_>>());
        for i in 0..nv {
            prop_assert!((b2[i] - s * s * b[i]).abs() <= 1e-12 * s * s * amax(&b));
        }
        prop_assert!(amax(&model.bias_forces(&xi, &vec![0.0; nv])) == 0.0);
        // M_dot - 2C skew-symmetric.
        let h = 1e-5;
        let mp = model.mass_matrix(&axpy(&xi, h, &xd)).to_dmatrix();
        let mn = model.mass_matrix(&axpy(&xi, -h, &xd)).to_dmatrix();
        let mdot = (mp - mn) / (2.0 * h);
        let mut c = DMatrix::zeros(nv, nv);
        for j in 0..nv {
            let mut e = vec![0.0; nv];
            e[j] = 1.0;
            let bp = model.bias_forces(&xi, &axpy(&xd, 1.0, &e));
            let bn = model.bias_forces(&xi, &axpy(&xd, -1.0, &e));
            for i in 0..nv {
                c[(i, j)] = (bp[i] - bn[i]) / 4.0;
            }
        }
        let sk = &mdot - c * 2.0;
        let err = (&sk + sk.transpose()).amax();
        prop_assert!(err <= 1e-6 * mdot.amax().max(1e-9 * scale), "M_dot - 2C not skew: {err}");
        // G = grad of the potential energy.
        let g = model.gravity_vector(&xi);
        let h = 1e-6;
        for k in 0..nv {
            let mut e = vec![0.0; nv];
            e[k] = 1.0;
            let fd = (model.potential_energy(&axpy(&xi, h, &e)) - model.potential_energy(&axpy(&xi, -h, &e))) / (2.0 * h);
            prop_assert!((fd - g[k]).abs() <= 1e-6 * amax(&g), "G[{k}] = {} vs {fd}", g[k]);
        }
        // Forward dynamics solves the equations of motion.
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let u: Vec<f64> = (0..m).map(|_| rng.random_range(0.0..10.0)).collect();
        let tau: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let ext: Vec<f64> = (0..nv).map(|_| rng.random_range(-1.0..1.0)).collect();
        let w = model.rotor_wrench(&u);
        let acc = model.forward_dynamics_wrench(&xi, &xd, &w, &tau, &ext).expect("solve");
        let forces = model.generalized_forces(&xi, &u, &tau);
        let total: Vec<f64> = forces.iter().zip(&ext).map(|(a, b)| a + b).collect();
        let acc2 = model.forward_dynamics(&xi, &xd, &total).expect("solve");
        let d = model.damping_forces(&xd);
        let a = DMatrix::from_column_slice(nv, 1, &acc);
        let lhs = &mm * a;
        let res: Vec<f64> = (0..nv).map(|i| lhs[(i, 0)] + b[i] + g[i] + d[i] - total[i]).collect();
        prop_assert!(amax(&res) <= 1e-11 * (amax(&total) + amax(&g) + amax(&b)), "residual {res:?}");
        for i in 0..nv {
            prop_assert!((acc[i] - acc2[i]).abs() <= 1e-12 * amax(&acc));
        }
        // Inverse dynamics: the sum of the four terms, and the forward dynamics' inverse.
        let id = model.inverse_dynamics(&xi, &xd, &acc);
        let sum: Vec<f64> = (0..nv).map(|i| lhs[(i, 0)] + b[i] + g[i] + d[i]).collect();
        let scale = amax(&total) + amax(&g) + amax(&b);
        for i in 0..nv {
            prop_assert!((id[i] - sum[i]).abs() <= 1e-11 * scale, "{id:?} vs {sum:?}");
            prop_assert!((id[i] - total[i]).abs() <= 1e-11 * scale, "{id:?} vs {total:?}");
        }
    }

    #[test]
    fn end_effector_jacobian_is_the_derivative_of_the_pose(seed in any::<u64>(), n in 0usize..=12) {
        let model = model(seed, n, 4, false);
        let nv = model.dof();
        let (xi, xd) = state(seed, nv, 1.0);
        let ee = model.end_effector_state(&xi, &xd);
        let h = 1e-6;
        let pp = model.end_effector_pose(&axpy(&xi, h, &xd));
        let pn = model.end_effector_pose(&axpy(&xi, -h, &xd));
        let v = (pp.translation.vector - pn.translation.vector) / (2.0 * h);
        prop_assert!((v - ee.velocity).amax() <= 1e-7 * (1.0 + v.amax()), "{v} vs {}", ee.velocity);
        let dr = (pp.rotation * pn.rotation.inverse()).scaled_axis() / (2.0 * h);
        prop_assert!((dr - ee.angular_velocity).amax() <= 1e-7 * (1.0 + dr.amax()));
    }
}

/// One RK4 step of `(xi, xi_dot)` without input.
fn rk4(model: &RobotModel, x: &mut [f64], v: &mut [f64], h: f64, zeros: &[f64]) {
    let nv = x.len();
    let f =
        |x: &[f64], v: &[f64]| -> DofVector { model.forward_dynamics(x, v, zeros).expect("solve") };
    let k1v = f(x, v);
    let k1x = DofVector::from_slice(v);
    let x2 = axpy(x, h / 2.0, &k1x);
    let v2 = axpy(v, h / 2.0, &k1v);
    let k2v = f(&x2, &v2);
    let x3 = axpy(x, h / 2.0, &v2);
    let v3 = axpy(v, h / 2.0, &k2v);
    let k3v = f(&x3, &v3);
    let x4 = axpy(x, h, &v3);
    let v4 = axpy(v, h, &k3v);
    let k4v = f(&x4, &v4);
    for i in 0..nv {
        x[i] += h / 6.0 * (k1x[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
        v[i] += h / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    #[test]
    fn free_flight_keeps_energy_and_momenta(seed in any::<u64>(), n in 0usize..=12) {
        let mut d = common::random_robot(seed, n, 1, false);
        d.gravity = 0.0;
        // Lighter links turn the base less: its pitch stays away from the Euler angles'
        // singularity at |theta| = pi/2 over the 10 s.
        for l in &mut d.links[1..] {
            l.mass *= 0.25;
            l.inertia *= 0.25;
        }
        let model = RobotModel::new(&d).expect("valid").with_payload(0.05);
        let nv = model.dof();
        let (mut x, mut v) = state(seed, nv, 0.3);
        x[4] = 0.0;
        for k in 3..6 {
            v[k] *= 0.2;
        }
        let zeros = vec![0.0; nv];
        let e0 = model.kinetic_energy(&x, &v);
        let p0 = model.linear_momentum(&x, &v);
        let l0 = model.angular_momentum(&x, &v);
        let mut theta_max = 0.0_f64;
        for _ in 0..10_000 {
            rk4(&model, &mut x, &mut v, 1e-3, &zeros);
            theta_max = theta_max.max(x[4].abs());
        }
        // A robot that tumbles to the Euler angles' singularity is outside what this test
        // checks (the coordinates, not the physics, fail there): such a draw is discarded.
        prop_assume!(theta_max < 1.4, "near the Euler singularity");
        let e = model.kinetic_energy(&x, &v);
        prop_assert!((e - e0).abs() <= 1e-9 * e0, "energy {e0} -> {e}");
        let p = model.linear_momentum(&x, &v);
        prop_assert!((p - p0).amax() <= 1e-9 * p0.amax().max(1e-3), "{p0} -> {p}");
        let l = model.angular_momentum(&x, &v);
        prop_assert!((l - l0).amax() <= 1e-9 * l0.amax().max(1e-3), "{l0} -> {l}");
    }
}
