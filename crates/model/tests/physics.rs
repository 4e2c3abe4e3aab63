//! Physics tests of the model (the project's `model.md`), without an integrator.
//!
//! What they prove:
//! - `B(xi)` is symmetric positive definite at random states (with and without payload),
//!   and its quadratic form `1/2 xi_dot^T B xi_dot` is the kinetic energy of the three bodies
//!   computed from an independent forward kinematics written here (velocities by finite
//!   differences of positions and rotation matrices).
//! - `B_dot - 2C` is skew-symmetric, with `B_dot` from central finite differences of
//!   `mass_matrix` along `xi_dot`; the misprinted Christoffel sign of [P] is shown to fail
//!   the same check (so the check has teeth).
//! - `G` is the gradient of `potential_energy` (finite differences), and `potential_energy`
//!   equals `sum m g z` from the independent kinematics, with and without payload.
//! - With massless links, rows x..psi of `B xi_ddot + C xi_dot + G - U` are a rigid
//!   quadrotor's Newton-Euler equations written here from scratch (own `R`, `Q`, `Q_dot`).
//! - Hand-derived arm facts: the joint block of `B` is the classic double pendulum's, the
//!   joint gravity torques at `eta1 = pi/2`, the base pitch gravity torque; the mixer and
//!   `U` against `r x F` and virtual power.

use nalgebra::{Matrix3, Vector3, Vector4};
use proptest::prelude::*;
use std::f64::consts::PI;
use uam_model::{generalized_forces, Inputs, Matrix8, Mixer, Model, Params, Vector8};

// ---------------------------------------------------------------------------------------
// Independent kinematics (written from model.md, not from the crate).
// ---------------------------------------------------------------------------------------

fn rx(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}
fn ry(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}
fn rz(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}
fn r_wb(xi: &Vector8) -> Matrix3<f64> {
    rz(xi[5]) * ry(xi[4]) * rx(xi[3])
}
fn mat(m: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| m[i][j])
}

/// The rigid bodies of the vehicle: mass, inertia about the centre of mass in the body
/// frame, and (for a given `xi`) centre of mass in W and body rotation in W. The payload is
/// a point mass (zero inertia) at the end effector.
struct Pose {
    com: [Vector3<f64>; 4],
    rot: [Matrix3<f64>; 4],
}

fn pose(p: &Params, xi: &Vector8) -> Pose {
    let r = r_wb(xi);
    let base = Vector3::new(xi[0], xi[1], xi[2]);
    let down = Vector3::new(0.0, 0.0, -1.0);
    let r1 = r * ry(xi[6]);
    let r2 = r * ry(xi[6] + xi[7]);
    let j1 = base + r * Vector3::from(p.arm.joint_offset);
    let j2 = j1 + r1 * down * p.arm.link1.length;
    Pose {
        com: [
            base,
            j1 + r1 * down * p.arm.link1.com,
            j2 + r2 * down * p.arm.link2.com,
            j2 + r2 * down * p.arm.link2.length,
        ],
        rot: [r, r1, r2, r2],
    }
}

fn masses(p: &Params, payload: f64) -> [f64; 4] {
    [p.base.mass, p.arm.link1.mass, p.arm.link2.mass, payload]
}
fn inertias(p: &Params) -> [Matrix3<f64>; 4] {
    [
        mat(&p.base.inertia),
        mat(&p.arm.link1.inertia),
        mat(&p.arm.link2.inertia),
        Matrix3::zeros(),
    ]
}

/// Kinetic energy from the independent kinematics: velocities of the centres of mass and
/// body angular velocities by central differences along `xi_dot` (step `s` in time).
fn kinetic_energy_fd(p: &Params, payload: f64, xi: &Vector8, xd: &Vector8) -> f64 {
    let s = 1e-6;
    let a = pose(p, &(xi + xd * s));
    let b = pose(p, &(xi - xd * s));
    let c = pose(p, xi);
    let m = masses(p, payload);
    let inn = inertias(p);
    let mut t = 0.0;
    for k in 0..4 {
        let v = (a.com[k] - b.com[k]) / (2.0 * s);
        let rdot = (a.rot[k] - b.rot[k]) / (2.0 * s);
        let w_hat = c.rot[k].transpose() * rdot; // [w_body]x up to O(s^2)
        let w = Vector3::new(
            0.5 * (w_hat[(2, 1)] - w_hat[(1, 2)]),
            0.5 * (w_hat[(0, 2)] - w_hat[(2, 0)]),
            0.5 * (w_hat[(1, 0)] - w_hat[(0, 1)]),
        );
        t += 0.5 * m[k] * v.norm_squared() + 0.5 * w.dot(&(inn[k] * w));
    }
    t
}

fn potential_energy_indep(p: &Params, payload: f64, xi: &Vector8) -> f64 {
    let ps = pose(p, xi);
    let m = masses(p, payload);
    (0..4).map(|k| m[k] * p.gravity * ps.com[k].z).sum()
}

// ---------------------------------------------------------------------------------------
// Strategies.
// ---------------------------------------------------------------------------------------

/// `xi` with positions in +-10 m, roll and yaw in +-pi, |theta| < 1.4, joints in +-pi.
fn arb_xi() -> impl Strategy<Value = Vector8> {
    (
        prop::array::uniform3(-10.0..10.0f64),
        -PI..PI,
        -1.4..1.4f64,
        -PI..PI,
        prop::array::uniform2(-PI..PI),
    )
        .prop_map(|(p, phi, theta, psi, eta)| {
            Vector8::from_column_slice(&[p[0], p[1], p[2], phi, theta, psi, eta[0], eta[1]])
        })
}

/// `xi_dot` with every entry in +-2 (m/s, rad/s).
fn arb_xd() -> impl Strategy<Value = Vector8> {
    prop::array::uniform8(-2.0..2.0f64).prop_map(|a| Vector8::from_column_slice(&a))
}

fn model(payload: f64) -> Model {
    Model::new(&Params::default()).with_payload(payload)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}

/// `B_dot = sum_k dB/dxi_k xi_dot_k` by central differences of `mass_matrix` along
/// `xi_dot`; the spatial step is `1e-5` whatever the size of `xi_dot`.
fn b_dot_fd(m: &Model, xi: &Vector8, xd: &Vector8) -> Matrix8 {
    let n = xd.amax();
    if n == 0.0 {
        return Matrix8::zeros();
    }
    let s = 1e-5 / n;
    (m.mass_matrix(&(xi + xd * s)) - m.mass_matrix(&(xi - xd * s))) / (2.0 * s)
}

/// `|N + N^T| / (|B_dot| + 2 |C|)` (Frobenius) for `N = B_dot - 2C`.
fn skew_error(b_dot: &Matrix8, c: &Matrix8) -> f64 {
    let n = b_dot - c * 2.0;
    let scale = b_dot.norm() + 2.0 * c.norm();
    if scale == 0.0 {
        return 0.0;
    }
    (n + n.transpose()).norm() / scale
}

// ---------------------------------------------------------------------------------------
// 1. B symmetric positive definite; equal to the kinetic energy's quadratic form.
// ---------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn mass_matrix_is_symmetric_positive_definite(xi in arb_xi(), payload in 0.0..0.1f64) {
        let m = model(payload);
        let b = m.mass_matrix(&xi);
        let asym = (b - b.transpose()).norm() / b.norm();
        prop_assert!(asym < 1e-14, "asymmetry {asym:e}\n{b}");
        prop_assert!(b.cholesky().is_some(), "Cholesky failed\n{b}");
        let eig = b.symmetric_eigenvalues();
        let (lo, hi) = (eig.min(), eig.max());
        // The smallest eigenvalue belongs to link 2 turning about joint 2 (~4e-5 kg m^2);
        // the largest to the translation (~2.1 kg): a condition number below 1e6.
        prop_assert!(lo > 1e-6 * hi, "eigenvalues {eig:?}");
        // B does not depend on the position of the vehicle.
        let mut moved = xi;
        moved[0] += 3.0;
        moved[1] -= 7.0;
        moved[2] += 1.0;
        prop_assert!((m.mass_matrix(&moved) - b).norm() <= 1e-15 * b.norm());
    }

    #[test]
    fn mass_matrix_gives_kinetic_energy_of_independent_kinematics(
        xi in arb_xi(), xd in arb_xd(), payload in 0.0..0.1f64,
    ) {
        let m = model(payload);
        let t_model = 0.5 * xd.dot(&(m.mass_matrix(&xi) * xd));
        let t_fd = kinetic_energy_fd(m.params(), payload, &xi, &xd);
        prop_assert!(
            (t_model - t_fd).abs() <= 1e-7 * t_fd.abs() + 1e-12,
            "T from B {t_model}, from kinematics {t_fd}"
        );
        prop_assert!(rel(m.kinetic_energy(&xi, &xd), t_model) < 1e-14);
    }
}

// ---------------------------------------------------------------------------------------
// 2. Skew-symmetry of B_dot - 2C.
// ---------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn b_dot_minus_two_c_is_skew_symmetric(
        xi in arb_xi(), xd in arb_xd(), payload in 0.0..0.1f64,
    ) {
        let m = model(payload);
        let b_dot = b_dot_fd(&m, &xi, &xd);
        let c = m.coriolis_matrix(&xi, &xd);
        let err = skew_error(&b_dot, &c);
        prop_assert!(err < 1e-6, "relative skew error {err:e}");
        // The finite-difference B_dot agrees with the exact derivatives the crate uses.
        let db = m.mass_matrix_derivatives(&xi);
        let b_dot_ad = (0..8).fold(Matrix8::zeros(), |acc, k| acc + db[k] * xd[k]);
        let d = (b_dot_ad - b_dot).norm() / b_dot.norm().max(1e-300);
        prop_assert!(d < 1e-6 || b_dot.norm() < 1e-12, "B_dot FD vs AD: {d:e}");
    }
}

/// The check above rejects a wrong `C`: the Christoffel sum with [P]'s misprinted `+`
/// sign is far from satisfying it at a generic state.
#[test]
fn skew_check_rejects_misprinted_christoffel_sign() {
    let m = model(0.025);
    let xi = Vector8::from_column_slice(&[0.1, -0.2, 1.0, 0.3, -0.5, 0.7, 0.9, -1.1]);
    let xd = Vector8::from_column_slice(&[0.4, -0.3, 0.2, 0.8, -0.6, 0.5, 1.2, -0.9]);
    let db = m.mass_matrix_derivatives(&xi);
    let c_plus = Matrix8::from_fn(|i, j| {
        (0..8)
            .map(|k| 0.5 * (db[k][(i, j)] + db[j][(i, k)] + db[i][(j, k)]) * xd[k])
            .sum()
    });
    let b_dot = b_dot_fd(&m, &xi, &xd);
    let err_plus = skew_error(&b_dot, &c_plus);
    let err = skew_error(&b_dot, &m.coriolis_matrix(&xi, &xd));
    assert!(err < 1e-6, "crate's C: {err:e}");
    assert!(err_plus > 1e-2, "misprinted C passes: {err_plus:e}");
}

// ---------------------------------------------------------------------------------------
// 3. G = grad u.
// ---------------------------------------------------------------------------------------

fn check_gravity_gradient(xi: &Vector8, payload: f64) -> Result<(), TestCaseError> {
    let m = model(payload);
    let g = m.gravity_vector(xi);
    let h = 1e-5;
    let grad = Vector8::from_fn(|i, _| {
        let mut a = *xi;
        let mut b = *xi;
        a[i] += h;
        b[i] -= h;
        (m.potential_energy(&a) - m.potential_energy(&b)) / (2.0 * h)
    });
    let err = (g - grad).norm() / g.norm();
    prop_assert!(err < 1e-6, "G {g:?}\ngrad u {grad:?}\nrel err {err:e}");
    let u = m.potential_energy(xi);
    let u_ind = potential_energy_indep(m.params(), payload, xi);
    prop_assert!(
        (u - u_ind).abs() <= 1e-12 * (u.abs() + m.total_mass() * m.gravity()),
        "u {u} vs independent {u_ind}"
    );
    // x, y do not enter; z enters as the total weight.
    prop_assert!(g[0] == 0.0 && g[1] == 0.0, "G_x, G_y: {} {}", g[0], g[1]);
    prop_assert!(rel(g[2], m.total_mass() * m.gravity()) < 1e-15);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn gravity_vector_is_gradient_of_potential_energy(xi in arb_xi()) {
        check_gravity_gradient(&xi, 0.0)?;
    }

    #[test]
    fn gravity_vector_is_gradient_of_potential_energy_with_payload(
        xi in arb_xi(), payload in 0.001..0.1f64,
    ) {
        check_gravity_gradient(&xi, payload)?;
    }
}

// ---------------------------------------------------------------------------------------
// 5. Massless arm: the base rows are a rigid quadrotor's Newton-Euler equations.
// ---------------------------------------------------------------------------------------

/// `Q` with `w_B = Q phi_dot`, written from model.md.
fn q_mat(phi: f64, theta: f64) -> Matrix3<f64> {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    Matrix3::new(1.0, 0.0, -st, 0.0, cf, sf * ct, 0.0, -sf, cf * ct)
}

/// `d/dt Q(phi, theta)`, differentiated by hand entry by entry.
fn q_dot_mat(phi: f64, theta: f64, dphi: f64, dtheta: f64) -> Matrix3<f64> {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    Matrix3::new(
        0.0,
        0.0,
        -ct * dtheta,
        0.0,
        -sf * dphi,
        cf * ct * dphi - sf * st * dtheta,
        0.0,
        -cf * dphi,
        -sf * ct * dphi - cf * st * dtheta,
    )
}

/// Rotor thrusts to body torque from `r_i x F_i` plus the rotors' drag reactions
/// (CCW rotors 1 and 3 push the body clockwise, `-c u`; CW rotors 2 and 4 `+c u`).
fn body_torque_from_rotors(p: &Params, u: &[f64; 4]) -> Vector3<f64> {
    let l = p.rotors.arm_length;
    let c = p.rotors.yaw_moment_ratio;
    let pos = [
        Vector3::new(l, 0.0, 0.0),
        Vector3::new(0.0, l, 0.0),
        Vector3::new(-l, 0.0, 0.0),
        Vector3::new(0.0, -l, 0.0),
    ];
    let spin = [-1.0, 1.0, -1.0, 1.0];
    (0..4).fold(Vector3::zeros(), |acc, i| {
        acc + pos[i].cross(&Vector3::new(0.0, 0.0, u[i])) + Vector3::z() * (spin[i] * c * u[i])
    })
}

fn massless_arm_params() -> Params {
    let mut p = Params::default();
    p.arm.link1.mass = 0.0;
    p.arm.link2.mass = 0.0;
    p.arm.link1.inertia = [[0.0; 3]; 3];
    p.arm.link2.inertia = [[0.0; 3]; 3];
    p
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn massless_arm_reduces_to_rigid_quadrotor(
        xi in arb_xi(), xd in arb_xd(), xdd in arb_xd(),
        u in prop::array::uniform4(0.0..10.0f64), tau in prop::array::uniform2(-1.0..1.0f64),
    ) {
        let p = massless_arm_params();
        let m = Model::new(&p);
        let f = Inputs::from_column_slice(&[u[0], u[1], u[2], u[3], tau[0], tau[1]]);
        let uu = generalized_forces(&Mixer::new(&p), &xi, &f);
        let t = m.terms(&xi, &xd);
        let res_ne = t.mass_matrix * xdd + t.bias + t.gravity - uu;
        let res_ch = m.mass_matrix(&xi) * xdd + m.coriolis_matrix(&xi, &xd) * xd
            + m.gravity_vector(&xi) - uu;

        // Rigid quadrotor, written from scratch.
        let mass = p.base.mass;
        let inertia = mat(&p.base.inertia);
        let r = r_wb(&xi);
        let thrust = u.iter().sum::<f64>();
        let accel = Vector3::new(xdd[0], xdd[1], xdd[2]);
        let trans = accel * mass + Vector3::z() * (mass * p.gravity)
            - r * Vector3::z() * thrust;
        let (phi, theta) = (xi[3], xi[4]);
        let rates = Vector3::new(xd[3], xd[4], xd[5]);
        let rates_dd = Vector3::new(xdd[3], xdd[4], xdd[5]);
        let q = q_mat(phi, theta);
        let w = q * rates;
        let w_dot = q * rates_dd + q_dot_mat(phi, theta, xd[3], xd[4]) * rates;
        let tau_b = body_torque_from_rotors(&p, &u);
        let rot = q.transpose() * (inertia * w_dot + w.cross(&(inertia * w)) - tau_b);

        let scale = mass * (accel.norm() + p.gravity) + thrust
            + inertia.norm() * (w_dot.norm() + w.norm_squared()) + tau_b.norm();
        for (name, res) in [("Newton-Euler terms", res_ne), ("Christoffel C", res_ch)] {
            let e_t = (res.fixed_rows::<3>(0) - trans).norm();
            let e_r = (res.fixed_rows::<3>(3) - rot).norm();
            prop_assert!(e_t <= 1e-12 * scale, "{name}: translation rows off by {e_t:e}");
            prop_assert!(e_r <= 1e-12 * scale, "{name}: rotation rows off by {e_r:e}");
        }
    }
}

// ---------------------------------------------------------------------------------------
// 9. Hand-derived arm, gravity and input facts.
// ---------------------------------------------------------------------------------------

/// The joint block of `B` is the double pendulum's (joint axes parallel, rods about +y):
/// `b66 = I1 + m1 c1^2 + I2 + m2 (l1^2 + c2^2 + 2 l1 c2 cos eta2)`,
/// `b67 = I2 + m2 (c2^2 + l1 c2 cos eta2)`, `b77 = I2 + m2 c2^2` (+ payload at `l2`),
/// whatever the base attitude and `eta1`.
#[test]
fn joint_block_is_double_pendulum() {
    let p = Params::default();
    let (m1, l1, c1) = (p.arm.link1.mass, p.arm.link1.length, p.arm.link1.com);
    let (m2, l2, c2) = (p.arm.link2.mass, p.arm.link2.length, p.arm.link2.com);
    let (i1, i2) = (p.arm.link1.inertia[1][1], p.arm.link2.inertia[1][1]);
    for mp in [0.0, 0.025] {
        let m = Model::new(&p).with_payload(mp);
        for (k, eta2) in [-2.0, -0.3, 0.0, 0.9, 2.5].into_iter().enumerate() {
            let xi = Vector8::from_column_slice(&[
                1.0,
                2.0,
                3.0,
                0.3 * k as f64,
                -0.2 * k as f64,
                0.5,
                0.7 - 0.4 * k as f64,
                eta2,
            ]);
            let b = m.mass_matrix(&xi);
            let ce = eta2.cos();
            let b66 = i1
                + m1 * c1 * c1
                + i2
                + m2 * (l1 * l1 + c2 * c2 + 2.0 * l1 * c2 * ce)
                + mp * (l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * ce);
            let b67 = i2 + m2 * (c2 * c2 + l1 * c2 * ce) + mp * (l2 * l2 + l1 * l2 * ce);
            let b77 = i2 + m2 * c2 * c2 + mp * l2 * l2;
            for (got, want, name) in [
                (b[(6, 6)], b66, "b66"),
                (b[(6, 7)], b67, "b67"),
                (b[(7, 6)], b67, "b76"),
                (b[(7, 7)], b77, "b77"),
            ] {
                assert!(
                    rel(got, want) < 1e-12,
                    "payload {mp}, eta2 {eta2}: {name} = {got}, expected {want}"
                );
            }
        }
    }
}

/// With the base level and the arm horizontal (`eta1 = pi/2`, `eta2 = 0`, pointing along
/// -x of B), the gravity torques on the joints are the weights times their lever arms:
/// `G_eta1 = g (m1 c1 + m2 (l1 + c2) + mp (l1 + l2))`, `G_eta2 = g (m2 c2 + mp l2)`. The base
/// pitch row carries the same torque (parallel axes), the roll and yaw rows none. Hanging
/// straight down, all of them vanish.
#[test]
fn joint_gravity_torques_by_hand() {
    let p = Params::default();
    let g = p.gravity;
    let (m1, l1, c1) = (p.arm.link1.mass, p.arm.link1.length, p.arm.link1.com);
    let (m2, l2, c2) = (p.arm.link2.mass, p.arm.link2.length, p.arm.link2.com);
    for mp in [0.0, 0.025] {
        let m = Model::new(&p).with_payload(mp);
        let horizontal = Vector8::from_column_slice(&[
            0.5,
            -1.0,
            2.0,
            0.0,
            0.0,
            1.3,
            std::f64::consts::FRAC_PI_2,
            0.0,
        ]);
        let gv = m.gravity_vector(&horizontal);
        let t1 = g * (m1 * c1 + m2 * (l1 + c2) + mp * (l1 + l2));
        let t2 = g * (m2 * c2 + mp * l2);
        assert!(
            rel(gv[6], t1) < 1e-12,
            "payload {mp}: G_eta1 {} vs {t1}",
            gv[6]
        );
        assert!(
            rel(gv[7], t2) < 1e-12,
            "payload {mp}: G_eta2 {} vs {t2}",
            gv[7]
        );
        assert!(
            rel(gv[4], t1) < 1e-12,
            "payload {mp}: G_theta {} vs {t1}",
            gv[4]
        );
        assert!(
            gv[3].abs() < 1e-15 && gv[5].abs() < 1e-15,
            "G_phi, G_psi: {gv:?}"
        );
        // Link 1 alone (link 2 and payload massless): G_eta1 = m1 c1 g.
        let mut p1 = p.clone();
        p1.arm.link2.mass = 0.0;
        p1.arm.link2.inertia = [[0.0; 3]; 3];
        let g1 = Model::new(&p1).gravity_vector(&horizontal);
        assert!(rel(g1[6], m1 * c1 * g) < 1e-12, "link 1 alone: {}", g1[6]);
        assert!(g1[7].abs() < 1e-15, "link 1 alone, G_eta2 = {}", g1[7]);

        let mut hanging = horizontal;
        hanging[6] = 0.0;
        let gh = m.gravity_vector(&hanging);
        for i in 3..8 {
            assert!(gh[i].abs() < 1e-14, "hanging arm: G[{i}] = {}", gh[i]);
        }
    }
}

/// A level vehicle (any yaw and position) with equal thrusts gets a pure z force equal to
/// the sum of the thrusts, no torque; the joint torques pass through unchanged.
#[test]
fn level_vehicle_with_equal_thrusts_gets_pure_z_force() {
    let p = Params::default();
    let mixer = Mixer::new(&p);
    for (k, psi) in [-3.0, -1.0, 0.0, 0.4, 2.2].into_iter().enumerate() {
        let ui = 1.0 + k as f64;
        let xi = Vector8::from_column_slice(&[k as f64, -2.0, 7.0, 0.0, 0.0, psi, 0.5, -0.4]);
        let f = Inputs::from_column_slice(&[ui, ui, ui, ui, 0.3, -0.7]);
        let u = generalized_forces(&mixer, &xi, &f);
        let want = Vector8::from_column_slice(&[0.0, 0.0, 4.0 * ui, 0.0, 0.0, 0.0, 0.3, -0.7]);
        assert!(
            (u - want).norm() < 1e-14 * want.norm(),
            "psi {psi}: U = {u:?}"
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// The mixer's body torque is `sum r_i x F_i` plus the drag reactions, and `U` does the
    /// right virtual work: `U . xi_dot = F_W . v + tau_B . w_B + tau1 eta1_dot + tau2 eta2_dot`.
    #[test]
    fn mixer_and_input_map_do_the_right_work(
        xi in arb_xi(), xd in arb_xd(),
        u in prop::array::uniform4(0.0..10.0f64), tau in prop::array::uniform2(-1.0..1.0f64),
    ) {
        let p = Params::default();
        let mixer = Mixer::new(&p);
        let w = mixer.wrench(&Vector4::from(u));
        let tau_b = body_torque_from_rotors(&p, &u);
        prop_assert!((w.torque - tau_b).norm() < 1e-13, "{:?} vs {tau_b:?}", w.torque);
        prop_assert!(rel(w.thrust, u.iter().sum()) < 1e-15);
        let f = Inputs::from_column_slice(&[u[0], u[1], u[2], u[3], tau[0], tau[1]]);
        let uu = generalized_forces(&mixer, &xi, &f);
        let force_w = r_wb(&xi) * Vector3::z() * w.thrust;
        let v = Vector3::new(xd[0], xd[1], xd[2]);
        let w_b = q_mat(xi[3], xi[4]) * Vector3::new(xd[3], xd[4], xd[5]);
        let power = force_w.dot(&v) + tau_b.dot(&w_b) + tau[0] * xd[6] + tau[1] * xd[7];
        let got = uu.dot(&xd);
        prop_assert!((got - power).abs() < 1e-12 * (1.0 + power.abs()), "{got} vs {power}");
    }
}
