//! Tests of the model that need the integrator (RK4 on the [`Plant`]):
//! - without gravity and inputs, total energy, linear momentum and angular momentum about
//!   the system's centre of mass are conserved over 10 s from random states;
//! - with gravity and no inputs (free fall), the system's centre of mass follows the
//!   parabola of a point mass and the angular momentum about it is conserved;
//! - hover: rotor thrusts `M g / 4` with the arm hanging down keep the vehicle at rest;
//! - RK4's measured order of convergence on the full model with non-trivial inputs is 4.
//!
//! Euler-angle singularity: ZYX angles are singular at `|theta| = pi/2`, and a random
//! torque-free tumble can get there. Choice: random initial states have `|phi|, |theta| <= 0.5`
//! and rates up to 1 (m/s, rad/s); a trajectory that reaches `|theta| > 1.3` is rejected
//! (not checked) and the tests require at least a fixed number of accepted trajectories,
//! so they cannot pass by rejecting everything.

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use uam_model::{Inputs, Mixer, Model, Params, Vector8};
use uam_sim::plant::{join, split};
use uam_sim::{rk4_step, Plant, PlantInput, PlantState};

/// The plant of `model` with actuator inputs `f` held.
fn plant(model: &Model, f: Inputs) -> Plant<'_> {
    Plant::new(
        model,
        Mixer::new(model.params()),
        PlantInput::Actuators(f),
        Vector8::zeros(),
        None,
    )
}

/// Fixed-step RK4 from `x0` over `n` steps of `h`, calling `each(x)` after every step.
/// Fails (with the step number) if the state stops being finite.
fn run(
    p: &Plant<'_>,
    x0: &PlantState,
    h: f64,
    n: usize,
    mut each: impl FnMut(&PlantState),
) -> PlantState {
    let mut x = *x0;
    for k in 0..n {
        x = rk4_step(p, k as f64 * h, &x, h);
        assert!(
            x.iter().all(|v| v.is_finite()),
            "non-finite state at step {k}"
        );
        each(&x);
    }
    x
}

/// A random state: position in +-5 m, `|phi|, |theta| <= 0.5`, yaw and joints in +-pi,
/// every rate in +-`v` (m/s, rad/s).
fn random_state(rng: &mut ChaCha8Rng, v: f64) -> PlantState {
    let pi = std::f64::consts::PI;
    let xi = Vector8::from_column_slice(&[
        rng.random_range(-5.0..5.0),
        rng.random_range(-5.0..5.0),
        rng.random_range(-5.0..5.0),
        rng.random_range(-0.5..0.5),
        rng.random_range(-0.5..0.5),
        rng.random_range(-pi..pi),
        rng.random_range(-pi..pi),
        rng.random_range(-pi..pi),
    ]);
    let xd = Vector8::from_fn(|_, _| rng.random_range(-v..v));
    join(&xi, &xd)
}

/// Largest `|theta|` allowed along a checked trajectory (rad).
const THETA_MAX: f64 = 1.3;

/// Torque-free flight without gravity: energy, linear momentum and angular momentum about
/// the centre of mass are invariants. Drift over 10 s of RK4 at 1 ms, relative to the
/// initial value; for the momenta the reference size is the larger of the initial value
/// and the momentum scale of the motion (`sqrt(2 M T)` resp. `sqrt(2 I T)` with `T` the
/// kinetic energy, `I` the base's largest moment), so that a momentum close to zero is
/// checked absolutely.
#[test]
fn energy_and_momenta_are_conserved_without_gravity() {
    let params = Params {
        gravity: 0.0,
        ..Params::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let (mut accepted, mut rejected) = (0, 0);
    let mut worst = [0.0f64; 3];
    for case in 0..16 {
        let payload = if case % 2 == 0 { 0.0 } else { 0.025 };
        let model = Model::new(&params).with_payload(payload);
        let p = plant(&model, Inputs::zeros());
        let x0 = random_state(&mut rng, 1.0);
        let (xi0, xd0) = split(&x0);
        let e0 = model.kinetic_energy(&xi0, &xd0) + model.potential_energy(&xi0);
        let p0 = model.linear_momentum(&xi0, &xd0);
        let l0 = model.angular_momentum(&xi0, &xd0);
        let i_max = params.base.inertia[2][2];
        let p_ref = p0.norm().max((2.0 * model.total_mass() * e0).sqrt());
        let l_ref = l0.norm().max((2.0 * i_max * e0).sqrt());
        let mut theta_max = 0.0f64;
        let mut drift = [0.0f64; 3];
        run(&p, &x0, 1e-3, 10_000, |x| {
            let (xi, xd) = split(x);
            theta_max = theta_max.max(xi[4].abs());
            let e = model.kinetic_energy(&xi, &xd) + model.potential_energy(&xi);
            drift[0] = drift[0].max((e - e0).abs() / e0);
            drift[1] = drift[1].max((model.linear_momentum(&xi, &xd) - p0).norm() / p_ref);
            drift[2] = drift[2].max((model.angular_momentum(&xi, &xd) - l0).norm() / l_ref);
        });
        if theta_max > THETA_MAX {
            rejected += 1;
            continue;
        }
        accepted += 1;
        for (k, name) in ["energy", "linear momentum", "angular momentum"]
            .iter()
            .enumerate()
        {
            assert!(
                drift[k] < 1e-8,
                "case {case}: relative drift of {name} {:e} (x0 = {x0:?})",
                drift[k]
            );
            worst[k] = worst[k].max(drift[k]);
        }
    }
    eprintln!(
        "accepted {accepted}, rejected {rejected}; worst drifts {:e} {:e} {:e}",
        worst[0], worst[1], worst[2]
    );
    assert!(
        accepted >= 10,
        "only {accepted} of 16 trajectories accepted"
    );
}

/// Free fall with gravity and no inputs, arm swinging: the centre of mass moves as a point
/// mass, `p_c(t) = p_c0 + v_c0 t - g t^2 / 2 e_z`, and gravity exerts no torque about it, so
/// the angular momentum about the centre of mass stays constant. Total energy is conserved
/// too. 3 s of RK4 at 1 ms.
#[test]
fn free_fall_centre_of_mass_follows_parabola() {
    let params = Params::default();
    let g = params.gravity;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (mut accepted, mut rejected) = (0, 0);
    for case in 0..8 {
        let model = Model::new(&params).with_payload(0.025 * (case % 2) as f64);
        let p = plant(&model, Inputs::zeros());
        let x0 = random_state(&mut rng, 1.0);
        let (xi0, xd0) = split(&x0);
        let c0 = model.centre_of_mass(&xi0);
        let v0 = model.linear_momentum(&xi0, &xd0) / model.total_mass();
        let l0 = model.angular_momentum(&xi0, &xd0);
        let e0 = model.kinetic_energy(&xi0, &xd0) + model.potential_energy(&xi0);
        let t0 = model.kinetic_energy(&xi0, &xd0);
        let l_ref = l0.norm().max((2.0 * params.base.inertia[2][2] * t0).sqrt());
        let h = 1e-3;
        let mut k = 0usize;
        let mut theta_max = 0.0f64;
        let mut err = [0.0f64; 3];
        run(&p, &x0, h, 3000, |x| {
            k += 1;
            let t = k as f64 * h;
            let (xi, xd) = split(x);
            theta_max = theta_max.max(xi[4].abs());
            let want = c0 + v0 * t - Vector3::z() * (0.5 * g * t * t);
            // Relative to the distance fallen plus the vehicle's size (1 m).
            let scale = 1.0 + (c0 - want).norm();
            err[0] = err[0].max((model.centre_of_mass(&xi) - want).norm() / scale);
            err[1] = err[1].max((model.angular_momentum(&xi, &xd) - l0).norm() / l_ref);
            let e = model.kinetic_energy(&xi, &xd) + model.potential_energy(&xi);
            // Energy relative to the kinetic energy gained in the fall.
            let e_scale = t0 + model.total_mass() * g * g * t * t / 2.0;
            err[2] = err[2].max((e - e0).abs() / e_scale);
        });
        if theta_max > THETA_MAX {
            rejected += 1;
            continue;
        }
        accepted += 1;
        for (i, name) in ["centre of mass", "angular momentum", "energy"]
            .iter()
            .enumerate()
        {
            assert!(
                err[i] < 1e-8,
                "case {case}: relative error of {name} {:e} (x0 = {x0:?})",
                err[i]
            );
        }
    }
    eprintln!("free fall: accepted {accepted}, rejected {rejected}");
    assert!(accepted >= 5, "only {accepted} of 8 trajectories accepted");
}

/// Hover: thrusts `u_i = M g / 4` (payload included in `M`), zero joint torques, base level,
/// arm hanging straight down, at rest: no coordinate moves by more than 1e-9 (m, rad) in
/// 10 s of RK4 at 1 ms, at several positions and headings. (In floating point the
/// equilibrium is exact: the measured deviation is 0.)
#[test]
fn hover_is_an_equilibrium() {
    let params = Params::default();
    for (k, payload) in [0.0, 0.025, 0.1].into_iter().enumerate() {
        let model = Model::new(&params).with_payload(payload);
        let ui = model.total_mass() * params.gravity / 4.0;
        let p = plant(
            &model,
            Inputs::from_column_slice(&[ui, ui, ui, ui, 0.0, 0.0]),
        );
        let xi0 = Vector8::from_column_slice(&[
            1.0 * k as f64,
            -2.0,
            3.0,
            0.0,
            0.0,
            0.8 * k as f64,
            0.0,
            0.0,
        ]);
        let x0 = join(&xi0, &Vector8::zeros());
        let mut dev = 0.0f64;
        run(&p, &x0, 1e-3, 10_000, |x| {
            let (xi, _) = split(x);
            dev = dev.max((xi - xi0).amax());
        });
        eprintln!("hover, payload {payload}: largest deviation {dev:e}");
        assert!(dev < 1e-9, "payload {payload}: moved by {dev:e}");
    }
    // The check sees motion: the same thrusts with the arm released from eta1 = 0.2 rad
    // (the arm swings, the base reacts) are no equilibrium.
    let model = Model::new(&params);
    let ui = model.total_mass() * params.gravity / 4.0;
    let p = plant(
        &model,
        Inputs::from_column_slice(&[ui, ui, ui, ui, 0.0, 0.0]),
    );
    let mut xi0 = Vector8::zeros();
    xi0[6] = 0.2;
    let mut dev = 0.0f64;
    run(&p, &join(&xi0, &Vector8::zeros()), 1e-3, 1000, |x| {
        dev = dev.max((split(x).0 - xi0).amax());
    });
    assert!(dev > 1e-2, "released arm: moved by only {dev:e}");
}

/// The test case for the order: unequal thrusts (the vehicle tilts and turns by about
/// 0.4 rad in 1 s), joint torques, rates on every coordinate, gravity and payload.
/// The arm starts near the bottom: with large swings (e.g. `eta = (0.6, -0.4)` and joint
/// rates of 1 rad/s) the error is still pre-asymptotic at h = 1-4 ms (measured "orders"
/// 4.6-4.9, reaching 4.0 only below 0.25 ms), which says nothing about the integrator.
fn order_case() -> (Model, Inputs, PlantState) {
    let model = Model::new(&Params::default()).with_payload(0.025);
    let f = Inputs::from_column_slice(&[5.15, 5.25, 5.2, 5.2, 0.01, -0.002]);
    let xi = Vector8::from_column_slice(&[0.0, 0.0, 1.0, 0.1, -0.15, 0.3, 0.2, -0.1]);
    let xd = Vector8::from_column_slice(&[0.06, -0.03, 0.09, 0.12, -0.09, 0.06, 0.3, -0.24]);
    (model, f, join(&xi, &xd))
}

/// RK4's measured order of convergence on the full model is 4 within 0.2, both against a
/// reference solution (step h/64) and by Richardson's estimate from h, h/2, h/4, for
/// h = 2 ms over 1 s.
#[test]
fn rk4_converges_with_order_four() {
    let (model, f, x0) = order_case();
    let p = plant(&model, f);
    let end = 1.0;
    let solve = |h: f64| {
        let mut theta_max = 0.0f64;
        let x = run(&p, &x0, h, (end / h).round() as usize, |x| {
            theta_max = theta_max.max(x[4].abs());
        });
        assert!(theta_max < THETA_MAX, "|theta| reached {theta_max}");
        x
    };
    let h = 2e-3;
    let x1 = solve(h);
    let x2 = solve(h / 2.0);
    let x4 = solve(h / 4.0);
    let x_ref = solve(h / 64.0);
    let e1 = (x1 - x_ref).norm();
    let e2 = (x2 - x_ref).norm();
    let e4 = (x4 - x_ref).norm();
    let order_ref = [(e1 / e2).log2(), (e2 / e4).log2()];
    let order_richardson = ((x1 - x2).norm() / (x2 - x4).norm()).log2();
    eprintln!(
        "errors {e1:e} {e2:e} {e4:e}; orders {order_ref:?}, Richardson {order_richardson}; \
         moved by {}",
        (x_ref - x0).norm()
    );
    // The motion is non-trivial, and the errors are far above rounding.
    assert!((x_ref - x0).norm() > 0.5, "the test case barely moves");
    assert!(e4 > 1e-10, "errors at rounding level: {e4:e}");
    for o in order_ref.into_iter().chain([order_richardson]) {
        assert!(
            (o - 4.0).abs() < 0.2,
            "measured order {o} (ref {order_ref:?}, Richardson {order_richardson})"
        );
    }
}
