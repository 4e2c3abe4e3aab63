//! The `rotors` actuation of robot controllers (`build_robot_controller`), flown in closed
//! loop on the general model (RK4 at 1 ms, controller every 10 ms):
//! - the fully actuated hextilt (rank 6) holds its position and a level attitude while its
//!   arm moves, and moves sideways without tilting;
//! - the same robot with its rotors made parallel (rank 4) tilts to move;
//! - thrusts always within their limits, saturation flagged;
//! - on \[P\]'s robot the cascade gives \[P\]'s controller's thrusts where nothing saturates,
//!   both from reset at each state (the general cascade's set-point force leaves out the
//!   previous roll and pitch accelerations that \[P\]'s adds);
//! - layouts that cannot be allocated are errors naming their rank.

mod common;
#[path = "../../model/tests/common/mod.rs"]
mod robots;

use common::flight::{fly, TS};
use nalgebra::{Unit, Vector3};
use std::collections::BTreeMap;
use uam_control::{
    build_controller, build_robot_controller, layout_kind, requires_level_attitude, Command,
    ControllerConfig, LawKind, LayoutKind, PerChannel, ReferenceSample, RobotCommand,
    RobotControlOutput, RobotReference,
};
use uam_model::robot::{DofVector, RobotDescription, RobotModel};
use uam_model::{Params, Vector8};

fn hextilt_description() -> RobotDescription {
    robots::hextilt_arm5()
}

/// The hextilt with every rotor's axis turned to +z of the base (same positions, spins,
/// limits): a flat hexarotor, under-actuated.
fn flat_description() -> RobotDescription {
    let mut d = robots::hextilt_arm5();
    for r in &mut d.rotors {
        r.axis = Vector3::z_axis();
    }
    d
}

fn model(d: &RobotDescription) -> RobotModel {
    RobotModel::new(d).expect("valid robot")
}

fn rotors(law: LawKind) -> ControllerConfig {
    ControllerConfig::new("c", law)
}

/// Hover at 1 m, level, with the arm's joints on `joints(t) -> (q, q_dot, q_ddot)` and x on
/// `x(t)`.
fn reference(
    d: usize,
    t: f64,
    x: impl Fn(f64) -> (f64, f64, f64),
    joints: impl Fn(usize, f64) -> (f64, f64, f64),
) -> RobotReference {
    let mut r = RobotReference::constant(DofVector::zeros(d));
    r.xi[2] = 1.0;
    (r.xi[0], r.xi_dot[0], r.xi_ddot[0]) = x(t);
    for j in 0..d - 6 {
        (r.xi[6 + j], r.xi_dot[6 + j], r.xi_ddot[6 + j]) = joints(j, t);
    }
    r
}

/// A minimum-jerk move of `dist` (m) over `[0, dur]` (s): position, rate, acceleration.
fn min_jerk(dist: f64, dur: f64) -> impl Fn(f64) -> (f64, f64, f64) {
    move |t: f64| {
        let s = (t / dur).clamp(0.0, 1.0);
        let inside = if t < dur { 1.0 } else { 0.0 };
        (
            dist * (10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5)),
            inside * dist / dur * (30.0 * s.powi(2) - 60.0 * s.powi(3) + 30.0 * s.powi(4)),
            inside * dist / (dur * dur) * (60.0 * s - 180.0 * s.powi(2) + 120.0 * s.powi(3)),
        )
    }
}

fn still(_: f64) -> (f64, f64, f64) {
    (0.0, 0.0, 0.0)
}

/// The arm swinging: joint `j` at `0.5 sin(0.8 t + j)` rad.
fn swinging(j: usize, t: f64) -> (f64, f64, f64) {
    let (w, p) = (0.8, j as f64);
    let (s, c) = (w * t + p).sin_cos();
    (0.5 * s, 0.5 * w * c, -0.5 * w * w * s)
}

fn held(_: usize, _: f64) -> (f64, f64, f64) {
    (0.0, 0.0, 0.0)
}

/// The start: at the reference of time 0, at rest.
fn start(r: &RobotReference) -> DofVector {
    r.xi
}

/// Thrusts and torques within the robot's limits.
fn within_limits(d: &RobotDescription, out: &RobotControlOutput) -> bool {
    let RobotCommand::Actuators(a) = out.command else {
        return false;
    };
    let thrusts = a
        .thrusts()
        .iter()
        .zip(&d.rotors)
        .all(|(u, r)| *u >= r.thrust_min && *u <= r.thrust_max);
    let torques = a
        .torques()
        .iter()
        .zip(&d.joints)
        .all(|(t, j)| t.abs() <= j.effort.unwrap_or(f64::INFINITY));
    thrusts && torques
}

/// What a flight records: largest |base position error| after `settle` s, largest |roll|,
/// |pitch| after `settle`, largest |joint error| after `settle`, whether every command was
/// within the limits, whether any step was saturated.
#[derive(Debug, Default)]
struct Record {
    position: f64,
    tilt: f64,
    joints: f64,
    within: bool,
    saturated: bool,
}

fn flight(
    d: &RobotDescription,
    cfg: &ControllerConfig,
    seconds: f64,
    settle: f64,
    reference: impl Fn(f64) -> RobotReference,
) -> Record {
    let plant = model(d);
    let mut c = build_robot_controller(cfg, &plant, TS).expect("valid");
    let mut rec = Record {
        within: true,
        ..Record::default()
    };
    let xi0 = start(&reference(0.0));
    fly(
        c.as_mut(),
        &plant,
        xi0,
        seconds,
        &reference,
        |t, xi, out| {
            rec.within &= within_limits(d, out);
            rec.saturated |= out.saturated;
            if t >= settle {
                let r = reference(t);
                let pos = (0..3).map(|i| (xi[i] - r.xi[i]).abs()).fold(0.0, f64::max);
                rec.position = rec.position.max(pos);
                rec.tilt = rec.tilt.max(xi[3].abs()).max(xi[4].abs());
                let j = (6..xi.len())
                    .map(|i| (xi[i] - r.xi[i]).abs())
                    .fold(0.0, f64::max);
                rec.joints = rec.joints.max(j);
            }
        },
    );
    rec
}

#[test]
fn layouts_are_classified() {
    let (tilted, flat) = (model(&hextilt_description()), model(&flat_description()));
    assert_eq!(layout_kind(&tilted), Ok(LayoutKind::FullyActuated));
    assert!(matches!(
        layout_kind(&flat),
        Ok(LayoutKind::Parallel { .. })
    ));
    assert_eq!(requires_level_attitude(&tilted), Ok(false));
    assert_eq!(requires_level_attitude(&flat), Ok(true));
    let paper = RobotModel::from_params(&Params::default()).expect("valid");
    assert_eq!(requires_level_attitude(&paper), Ok(true));
}

#[test]
fn fully_actuated_holds_position_and_level_attitude_while_the_arm_moves() {
    let d = hextilt_description();
    let n = d.joints.len() + 6;
    // The joints' errors: the light distal links under a 10 ms zero-order hold (their
    // gravity stiffness over inertia is near the sampling rate) keep a few 1e-3 rad with
    // NTSTW and a few 1e-2 rad with the PD, in the `generalized` mode too.
    for (law, joints) in [(LawKind::Ntstw, 5e-3), (LawKind::Pd, 5e-2)] {
        let rec = flight(&d, &rotors(law), 10.0, 3.0, |t| {
            reference(n, t, still, swinging)
        });
        println!("{law:?}: {rec:?}");
        assert!(rec.within && !rec.saturated, "{law:?}: limits");
        assert!(rec.position < 2e-3, "{law:?}: position {}", rec.position);
        assert!(rec.tilt < 3e-3, "{law:?}: tilt {}", rec.tilt);
        assert!(rec.joints < joints, "{law:?}: joints {}", rec.joints);
    }
}

#[test]
fn fully_actuated_moves_sideways_without_tilting_and_parallel_tilts() {
    let (tilted, flat) = (hextilt_description(), flat_description());
    let n = tilted.joints.len() + 6;
    let move_x = |t: f64| reference(n, t, min_jerk(1.0, 4.0), held);
    // Over the whole move (from t = 0) the fully actuated robot stays level.
    for law in [LawKind::Ntstw, LawKind::Pd] {
        let a = flight(&tilted, &rotors(law), 8.0, 0.0, move_x);
        println!("tilted {law:?}: {a:?}");
        assert!(a.within && !a.saturated);
        assert!(a.tilt < 3e-3, "tilted {law:?}: roll/pitch {}", a.tilt);
        assert!(a.position < 2e-2, "tilted {law:?}: tracking {}", a.position);
    }
    // The flat one tilts to move (with the PD, which hovers exactly level: the tilt is the
    // move's), and gets there.
    let pd = rotors(LawKind::Pd);
    let b = flight(&flat, &pd, 8.0, 0.0, move_x);
    println!("flat: {b:?}");
    assert!(b.within);
    assert!(b.tilt > 1e-2, "flat: roll/pitch {}", b.tilt);
    let end = flight(&flat, &pd, 12.0, 10.0, move_x);
    assert!(end.position < 1e-2, "flat: at the end {}", end.position);
    assert!(end.tilt < 1e-3, "flat: level again {}", end.tilt);
}

#[test]
fn saturation_is_flagged_and_limits_hold() {
    for d in [hextilt_description(), flat_description()] {
        let n = d.joints.len() + 6;
        // A stiff PD on z asked to climb 5 m: the collective thrust saturates (from the
        // first step), the limits hold. Flown for 0.2 s only: at the full collective no
        // thrust is left for the attitude, which the arm's reaction then tips over (on both
        // layouts), and the tumbling flight can reach a singular pose of the plant.
        let mut stiff = rotors(LawKind::Pd);
        stiff.kp = Some(PerChannel::Named(BTreeMap::from([(
            "z".to_string(),
            100.0,
        )])));
        stiff.kd = Some(PerChannel::Named(BTreeMap::from([("z".to_string(), 20.0)])));
        let rec = flight(&d, &stiff, 0.2, 0.0, |t| {
            let mut r = reference(n, t, still, held);
            if t > 0.0 {
                r.xi[2] = 6.0;
            }
            r
        });
        assert!(
            rec.within && rec.saturated,
            "{}: {rec:?}",
            d.rotors[0].axis.z
        );
        // Hover without demands: nothing saturates.
        let rec = flight(&d, &rotors(LawKind::Pd), 3.0, 0.0, |t| {
            reference(n, t, still, held)
        });
        assert!(rec.within && !rec.saturated, "{rec:?}");
    }
}

#[test]
fn paper_robot_cascade_matches_paper_rotors_mode_from_reset_when_unsaturated() {
    let params = Params::default();
    let robot = RobotModel::from_params(&params).expect("valid");
    let cfg = rotors(LawKind::Ntstw);
    let mut paper = build_controller(&cfg, &params, TS).expect("valid");
    let mut general = build_robot_controller(&cfg, &robot, TS).expect("valid");
    let mut compared = 0;
    for k in 0..300 {
        let t = k as f64 * TS;
        let (s, c) = (0.7 * t).sin_cos();
        let xi = Vector8::from_column_slice(&[
            0.1 * s,
            -0.05 * c,
            1.0 + 0.1 * s,
            0.02 * c,
            -0.03 * s,
            0.1 * s,
            0.3 * c,
            -0.2 * s,
        ]);
        let xi_dot = Vector8::from_fn(|i, _| 0.05 * ((i as f64) * t).cos());
        let mut r = ReferenceSample::constant(Vector8::zeros());
        r.xi[2] = 1.0;
        r.xi[0] = 0.05 * s;
        // Both from reset at each state: no previous roll and pitch accelerations, which
        // only [P]'s set-point force uses (the general cascade leaves them out).
        paper.reset();
        general.reset();
        let a = paper.update(t, &xi, &xi_dot, &r);
        let dof = |v: &Vector8| DofVector::from_slice(v.as_slice());
        let rr = RobotReference {
            xi: dof(&r.xi),
            xi_dot: dof(&r.xi_dot),
            xi_ddot: dof(&r.xi_ddot),
        };
        let b = general.update(t, &dof(&xi), &dof(&xi_dot), &rr);
        let (Command::Actuators(fa), RobotCommand::Actuators(fb)) = (a.command, b.command) else {
            panic!("actuators");
        };
        assert_eq!(a.saturated, b.saturated, "step {k}");
        for i in 0..8 {
            assert!(
                (a.reference[i] - b.reference[i]).abs() < 1e-9,
                "step {k} ref {i}"
            );
        }
        if !a.saturated {
            compared += 1;
            for i in 0..4 {
                assert!(
                    (fa[i] - fb.thrusts()[i]).abs() < 1e-8,
                    "step {k}: {fa:?} vs {fb:?}"
                );
            }
            for j in 0..2 {
                assert!((fa[4 + j] - fb.torques()[j]).abs() < 1e-8, "step {k}");
            }
        }
    }
    assert!(compared > 200, "{compared} unsaturated steps compared");
}

#[test]
fn layouts_that_cannot_be_allocated_are_errors_naming_their_rank() {
    // Three parallel rotors: rank 3.
    let mut d = flat_description();
    d.rotors.truncate(3);
    let m = model(&d);
    let errs = build_robot_controller(&rotors(LawKind::Ntstw), &m, TS)
        .err()
        .expect("invalid")
        .errors;
    assert_eq!(errs.len(), 1, "{errs:?}");
    assert_eq!(errs[0].field, "actuation");
    assert!(errs[0].rule.contains("rank 3"), "{}", errs[0].rule);
    // The generalized mode does not need an allocatable layout.
    let mut cfg = rotors(LawKind::Ntstw);
    cfg.actuation = uam_control::ActuationMode::Generalized;
    assert!(build_robot_controller(&cfg, &m, TS).is_ok());
    // Parallel axes that are not +z of the base.
    let mut d = flat_description();
    let axis = Unit::new_normalize(Vector3::new(0.3, 0.0, 1.0));
    for r in &mut d.rotors {
        r.axis = axis;
    }
    let errs = build_robot_controller(&rotors(LawKind::Ntstw), &model(&d), TS)
        .err()
        .expect("invalid")
        .errors;
    assert!(errs[0].rule.contains("+z"), "{}", errs[0].rule);
}
