//! The actuation path: inverse mixer with saturation priority, the command filter, and the
//! two actuation modes at simple states.

use approx::assert_relative_eq;
use nalgebra::{Vector3, Vector4};
use uam_control::{
    build_controller, saturating_thrusts, ActuationMode, Command, CommandFilter, ControllerConfig,
    LawKind, ReferenceSample,
};
use uam_model::{generalized_forces, BodyWrench, Inputs, Mixer, Model, Params, Vector8};

const U_MIN: f64 = 0.0;
const U_MAX: f64 = 10.0;

fn mixer() -> Mixer {
    Mixer::new(&Params::default())
}

fn wrench(thrust: f64, tx: f64, ty: f64, tz: f64) -> BodyWrench {
    BodyWrench {
        thrust,
        torque: Vector3::new(tx, ty, tz),
    }
}

#[test]
fn unsaturated_inverse_mixer_is_exact_inverse() {
    let m = mixer();
    for w in [
        wrench(20.6, 0.0, 0.0, 0.0),
        wrench(20.0, 0.3, -0.2, 0.02),
        wrench(12.0, -0.5, 0.4, -0.05),
        wrench(35.0, 0.1, 0.1, 0.01),
    ] {
        let (u, sat) = saturating_thrusts(&m, U_MIN, U_MAX, &w);
        assert!(!sat, "{w:?}");
        assert_relative_eq!(u, m.thrusts(&w), epsilon = 1e-12);
        let back = m.wrench(&u);
        assert_relative_eq!(back.thrust, w.thrust, epsilon = 1e-12);
        assert_relative_eq!(back.torque, w.torque, epsilon = 1e-12);
    }
    // And the other way: thrusts -> wrench -> thrusts.
    let u = Vector4::new(4.0, 5.5, 6.1, 3.2);
    let (back, sat) = saturating_thrusts(&m, U_MIN, U_MAX, &m.wrench(&u));
    assert!(!sat);
    assert_relative_eq!(back, u, epsilon = 1e-12);
}

fn within_limits(u: &Vector4<f64>) -> bool {
    u.iter().all(|v| *v >= U_MIN && *v <= U_MAX)
}

#[test]
fn saturation_keeps_thrust_first() {
    let m = mixer();
    // Thrust above 4 u_max: clipped to 40 N, no headroom left for any torque.
    let (u, sat) = saturating_thrusts(&m, U_MIN, U_MAX, &wrench(55.0, 0.5, -0.5, 0.1));
    assert!(sat);
    assert_relative_eq!(u, Vector4::from_element(U_MAX), epsilon = 1e-12);
    // Negative thrust: all rotors at u_min.
    let (u, sat) = saturating_thrusts(&m, U_MIN, U_MAX, &wrench(-3.0, 0.1, 0.0, 0.0));
    assert!(sat);
    assert_relative_eq!(u, Vector4::from_element(U_MIN), epsilon = 1e-12);
}

#[test]
fn saturation_keeps_roll_pitch_before_yaw() {
    let m = mixer();
    let l = m.arm_length;
    // T = 20 N (5 N per rotor, headroom 5 N). Roll asks 2 l * 8 N: clipped to 2 l * 5 N;
    // pitch (2 l * 1 N) is kept; thrust is kept.
    let w = wrench(20.0, 2.0 * l * 8.0, 2.0 * l * 1.0, 0.0);
    let (u, sat) = saturating_thrusts(&m, U_MIN, U_MAX, &w);
    assert!(sat && within_limits(&u));
    let got = m.wrench(&u);
    assert_relative_eq!(got.thrust, 20.0, epsilon = 1e-12);
    assert_relative_eq!(got.torque.x, 2.0 * l * 5.0, epsilon = 1e-12);
    assert_relative_eq!(got.torque.y, 2.0 * l * 1.0, epsilon = 1e-12);
    assert_relative_eq!(got.torque.z, 0.0, epsilon = 1e-12);

    // Thrust, roll and pitch feasible, yaw far too large: T, tau_x, tau_y exact, yaw clipped
    // to the largest value that keeps all rotors within limits (one rotor at a limit), with
    // the sign asked for.
    let c = m.yaw_moment_ratio;
    let w = wrench(24.0, 2.0 * l * 1.0, -2.0 * l * 0.5, 4.0 * c * 50.0);
    let (u, sat) = saturating_thrusts(&m, U_MIN, U_MAX, &w);
    assert!(sat && within_limits(&u));
    let got = m.wrench(&u);
    assert_relative_eq!(got.thrust, 24.0, epsilon = 1e-12);
    assert_relative_eq!(got.torque.x, w.torque.x, epsilon = 1e-12);
    assert_relative_eq!(got.torque.y, w.torque.y, epsilon = 1e-12);
    assert!(got.torque.z > 0.0 && got.torque.z < w.torque.z);
    // t4 = 6, a_x = 1, a_y = -0.5: yaw share y <= min(6 - 0.5 - 0, 10 - 6 - 1) = 3.
    assert_relative_eq!(got.torque.z, 4.0 * c * 3.0, epsilon = 1e-12);
    assert!(u
        .iter()
        .any(|v| (*v - U_MAX).abs() < 1e-12 || (*v - U_MIN).abs() < 1e-12));
    // Same yaw the other way: y >= -min(10 - 6 - 0.5, 6 - 1 - 0) = -3.5.
    let w = wrench(24.0, 2.0 * l * 1.0, -2.0 * l * 0.5, -4.0 * c * 50.0);
    let (u, _) = saturating_thrusts(&m, U_MIN, U_MAX, &w);
    assert!(within_limits(&u));
    assert_relative_eq!(m.wrench(&u).torque.z, -4.0 * c * 3.5, epsilon = 1e-12);
}

/// Exact discretization: from rest, a unit step gives
/// `x(t) = 1 - e^(-w t) (1 + w t)`, `x_dot(t) = w^2 t e^(-w t)`,
/// `x_ddot(t) = w^2 e^(-w t) (1 - w t)` at every sample.
#[test]
fn command_filter_matches_continuous_step_response() {
    for (w, ts) in [(20.0, 0.01), (7.0, 0.003), (30.0, 0.05)] {
        let mut f = CommandFilter::new(w, ts);
        let u = 0.37;
        for k in 0..400 {
            let t = k as f64 * ts;
            let e = (-w * t).exp();
            let (x, x_dot) = f.state();
            assert_relative_eq!(x, u * (1.0 - e * (1.0 + w * t)), epsilon = 1e-13);
            assert_relative_eq!(x_dot, u * w * w * t * e, epsilon = 1e-12);
            assert_relative_eq!(
                f.acceleration(u),
                u * w * w * e * (1.0 - w * t),
                epsilon = 1e-10
            );
            f.advance(u);
        }
    }
    // From a moving state: compared with the matrix exponential of the continuous system.
    let (w, ts) = (20.0, 0.01);
    let mut f = CommandFilter::new(w, ts);
    f.set_state(0.2, -1.5);
    f.advance(0.05);
    let a = nalgebra::Matrix3::new(0.0, 1.0, 0.0, -w * w, -2.0 * w, w * w, 0.0, 0.0, 0.0);
    let x = (a * ts).exp() * nalgebra::Vector3::new(0.2, -1.5, 0.05);
    let (p, v) = f.state();
    assert_relative_eq!(p, x[0], epsilon = 1e-12);
    assert_relative_eq!(v, x[1], epsilon = 1e-11);
}

fn hover_controller(law: LawKind, mode: ActuationMode) -> Box<dyn uam_control::Controller> {
    let mut cfg = ControllerConfig::new("c", law);
    cfg.actuation = mode;
    build_controller(&cfg, &Params::default(), 0.01).expect("valid controller settings")
}

/// At rest on a constant reference, every law in both modes asks for exactly the weight.
#[test]
fn hover_at_rest_needs_the_weight() {
    let p = Params::default();
    let model = Model::new(&p);
    let weight = model.gravity_vector(&Vector8::zeros());
    let r = ReferenceSample::constant(Vector8::zeros());
    for law in [LawKind::Ntstw, LawKind::Antstw, LawKind::Pd, LawKind::Tsm] {
        for mode in [ActuationMode::Rotors, ActuationMode::Generalized] {
            let mut c = hover_controller(law, mode);
            let out = c.update(0.0, &Vector8::zeros(), &Vector8::zeros(), &r);
            assert!(!out.saturated);
            assert_relative_eq!(out.generalized_force, weight, epsilon = 1e-12);
            let each = p.total_mass() * p.gravity / 4.0;
            for i in 0..4 {
                assert_relative_eq!(out.actuators[i], each, epsilon = 1e-12);
            }
            match (mode, out.command) {
                (ActuationMode::Rotors, Command::Actuators(f)) => assert_eq!(f, out.actuators),
                (ActuationMode::Generalized, Command::Generalized(u)) => {
                    assert_eq!(u, out.generalized_force)
                }
                _ => panic!("wrong command kind for {mode:?}"),
            }
        }
    }
}

/// Rotors mode at a general state: the reported generalized force is `Rbar_b N f` of the
/// commanded `f`, and a force to the +x side tilts the pitch set-point positively.
#[test]
fn rotors_mode_reports_what_the_rotors_give() {
    let p = Params::default();
    let mixer = Mixer::new(&p);
    let mut c = hover_controller(LawKind::Ntstw, ActuationMode::Rotors);
    let mut xi = Vector8::zeros();
    xi[0] = -0.3; // behind the reference: needs +x force
    xi[3] = 0.02;
    xi[6] = 0.3;
    let xi_dot = Vector8::from_element(0.05);
    let r = ReferenceSample::constant(Vector8::zeros());
    let mut out = c.update(0.0, &xi, &xi_dot, &r);
    for k in 1..5 {
        out = c.update(k as f64 * 0.01, &xi, &xi_dot, &r);
    }
    let Command::Actuators(f) = out.command else {
        panic!("rotors mode must command actuators")
    };
    assert_relative_eq!(
        out.generalized_force,
        generalized_forces(&mixer, &xi, &f),
        epsilon = 1e-12
    );
    assert!(out.reference[4] > 0.0, "theta_d = {}", out.reference[4]);
    assert_relative_eq!(out.error[4], xi[4] - out.reference[4], epsilon = 1e-15);
    let _: Inputs = out.actuators;
}

/// Consistent realization (`control.md`): with a perfect model and no saturation, the plant's
/// accelerations of the channels with direct references (yaw, joints) are exactly the law's
/// commanded accelerations, although the translational force is only what the rotors give.
/// Checked with PD, whose `v` is easy to recompute.
#[test]
fn rotors_mode_realizes_the_commanded_accelerations() {
    let p = Params::default();
    let model = Model::new(&p);
    let mut cfg = ControllerConfig::new("pd", LawKind::Pd);
    cfg.actuation = ActuationMode::Rotors;
    let mut c = build_controller(&cfg, &p, 0.01).expect("valid controller settings");
    let xi = Vector8::from_column_slice(&[0.1, -0.2, 1.0, 0.03, -0.02, 0.1, 0.4, -0.3]);
    let xi_dot = Vector8::from_column_slice(&[0.1, 0.05, -0.1, 0.02, 0.01, -0.03, 0.1, 0.2]);
    let mut r = ReferenceSample::constant(Vector8::zeros());
    r.xi[5] = 0.15;
    r.xi[6] = 0.5;
    r.xi[7] = -0.25;
    r.xi_dot[6] = 0.05;
    r.xi_ddot[7] = 0.3;
    let out = c.update(0.0, &xi, &xi_dot, &r);
    assert!(!out.saturated);
    let acc = model
        .forward_dynamics(&xi, &xi_dot, &out.generalized_force)
        .unwrap();
    let (kp, kd) = (
        uam_control::config::DEFAULT_PD_KP,
        uam_control::config::DEFAULT_PD_KD,
    );
    for i in [5, 6, 7] {
        let v = r.xi_ddot[i] - kp[i] * (xi[i] - r.xi[i]) - kd[i] * (xi_dot[i] - r.xi_dot[i]);
        assert_relative_eq!(acc[i], v, epsilon = 1e-9);
    }
}

/// The `generalized` mode tracks `phi_d = theta_d = 0` whatever the sample holds there.
#[test]
fn generalized_mode_levels_roll_and_pitch_references() {
    let mut c = hover_controller(LawKind::Ntstw, ActuationMode::Generalized);
    let mut r = ReferenceSample::constant(Vector8::zeros());
    r.xi[3] = 0.2;
    r.xi_dot[4] = 1.0;
    let xi = Vector8::from_column_slice(&[0.0, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0]);
    let out = c.update(0.0, &xi, &Vector8::zeros(), &r);
    assert_eq!(out.reference[3], 0.0);
    assert_eq!(out.error[3], 0.1);
    assert_eq!(out.error[4], 0.0);
}
