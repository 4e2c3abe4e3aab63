//! The laws on a robot's `6 + n` coordinates (`build_robot_controller`):
//! - on \[P\]'s robot as a general `RobotModel`, the `generalized` mode gives \[P\]'s
//!   controller's `U` (`build_controller`, the closed-form model) to 1e-10 over a sequence
//!   of random states, with the same law state (integrals, adapted gains) step after step;
//! - gains by channel name, lists of `6 + n`, and the errors of both;
//! - a closed-loop hold on an 11-coordinate hexarotor with a five-joint arm, integrated by
//!   RK4 on the general forward dynamics (`common/flight.rs`): it settles to the set-point.

mod common;
#[path = "../../model/tests/common/mod.rs"]
mod robots;

use common::flight::{fly, TS};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use uam_control::{
    build_controller, build_robot_controller, channel_names, ActuationMode, Command,
    ControllerConfig, GainReading, GainSet, LawKind, PerChannel, ReferenceSample, RobotCommand,
    RobotController, RobotReference,
};
use uam_model::robot::{DofVector, RobotModel};
use uam_model::{idx, Params, Vector8};

const LAWS: [LawKind; 4] = [LawKind::Ntstw, LawKind::Antstw, LawKind::Pd, LawKind::Tsm];

fn generalized(law: LawKind) -> ControllerConfig {
    let mut cfg = ControllerConfig::new("c", law);
    cfg.actuation = ActuationMode::Generalized;
    cfg
}

fn hextilt() -> RobotModel {
    RobotModel::new(&robots::hextilt_arm5()).expect("valid robot")
}

fn dof(v: &Vector8) -> DofVector {
    DofVector::from_slice(v.as_slice())
}

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= tol * (1.0 + x.abs().max(y.abs())))
}

/// A random state near hover and a random reference (roll and pitch references at 0, as
/// \[P\]'s `generalized` mode tracks them whatever the sample holds).
fn random_step(rng: &mut ChaCha8Rng) -> (Vector8, Vector8, ReferenceSample) {
    let mut r = |a: f64| rng.random_range(-a..a);
    let xi = Vector8::from_fn(|i, _| if (3..6).contains(&i) { r(0.4) } else { r(1.0) });
    let xi_dot = Vector8::from_fn(|_, _| r(0.8));
    let mut reference = ReferenceSample {
        xi: Vector8::from_fn(|_, _| r(1.0)),
        xi_dot: Vector8::from_fn(|_, _| r(0.5)),
        xi_ddot: Vector8::from_fn(|_, _| r(0.5)),
    };
    for ch in [idx::PHI, idx::THETA] {
        reference.xi[ch] = 0.0;
        reference.xi_dot[ch] = 0.0;
        reference.xi_ddot[ch] = 0.0;
    }
    (xi, xi_dot, reference)
}

#[test]
fn paper_robot_generalized_matches_paper_controller() {
    let params = Params::default();
    let robot = RobotModel::from_params(&params).expect("valid");
    assert_eq!(
        channel_names(&robot),
        idx::NAMES.map(String::from).to_vec(),
        "[P]'s robot has [P]'s channel names"
    );
    for law in LAWS {
        let cfg = generalized(law);
        let mut paper = build_controller(&cfg, &params, TS).expect("valid");
        let mut general = build_robot_controller(&cfg, &robot, TS).expect("valid");
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        for step in 0..200 {
            let (xi, xi_dot, r) = random_step(&mut rng);
            let a = paper.update(step as f64 * TS, &xi, &xi_dot, &r);
            let rr = RobotReference {
                xi: dof(&r.xi),
                xi_dot: dof(&r.xi_dot),
                xi_ddot: dof(&r.xi_ddot),
            };
            let b = general.update(step as f64 * TS, &dof(&xi), &dof(&xi_dot), &rr);
            let (Command::Generalized(ua), RobotCommand::Generalized(ub)) = (a.command, b.command)
            else {
                panic!("generalized commands");
            };
            assert!(
                close(ua.as_slice(), &ub, 1e-10),
                "{law:?} step {step}: U {ua:?} vs {ub:?}"
            );
            assert!(close(a.sliding.as_slice(), &b.sliding, 1e-12));
            assert!(close(a.error.as_slice(), &b.error, 1e-12));
            assert!(close(a.beta.as_slice(), &b.beta, 1e-12), "{law:?}: beta");
            assert!(close(a.alpha.as_slice(), &b.alpha, 1e-12), "{law:?}: alpha");
            // The actuators U needs: [P]'s exact inverse mixer against the least squares
            // through the wrench map (the same on four parallel rotors).
            assert!(
                close(&a.actuators.as_slice()[..4], b.actuators.thrusts(), 1e-9),
                "{law:?} step {step}: thrusts {:?} vs {:?}",
                a.actuators,
                b.actuators
            );
            assert!(close(
                &a.actuators.as_slice()[4..],
                b.actuators.torques(),
                1e-10
            ));
            assert_eq!(a.saturated, b.saturated, "{law:?} step {step}");
        }
        // Reset: both back to the start, still equal.
        paper.reset();
        general.reset();
        let (xi, xi_dot, r) = random_step(&mut rng);
        let a = paper.update(0.0, &xi, &xi_dot, &r);
        let rr = RobotReference {
            xi: dof(&r.xi),
            xi_dot: dof(&r.xi_dot),
            xi_ddot: dof(&r.xi_ddot),
        };
        let b = general.update(0.0, &dof(&xi), &dof(&xi_dot), &rr);
        assert!(close(
            a.generalized_force.as_slice(),
            &b.generalized_force,
            1e-10
        ));
    }
}

#[test]
fn paper_robot_gets_paper_gains() {
    let params = Params::default();
    let robot = RobotModel::from_params(&params).expect("valid");
    for reading in [GainReading::Swapped, GainReading::Printed] {
        let mut cfg = generalized(LawKind::Ntstw);
        cfg.gains = reading;
        let names = channel_names(&robot);
        let g: GainSet<8> = cfg.gain_set_for(&names);
        assert_eq!(g, GainSet::paper(reading));
    }
}

/// The gains a controller starts with on `robot` (its first output's `beta`, `alpha`).
fn start_gains(cfg: &ControllerConfig, robot: &RobotModel) -> (DofVector, DofVector) {
    let mut c = build_robot_controller(cfg, robot, TS).expect("valid");
    let d = robot.dof();
    let out = c.update(
        0.0,
        &DofVector::zeros(d),
        &DofVector::zeros(d),
        &RobotReference::constant(DofVector::zeros(d)),
    );
    (out.beta, out.alpha)
}

#[test]
fn gains_by_channel_name_with_defaults() {
    let robot = hextilt();
    let names = channel_names(&robot);
    assert_eq!(names.len(), 11);
    assert_eq!(
        &names[6..],
        ["arm_j1", "arm_j2", "arm_j3", "arm_j4", "arm_j5"]
    );
    let paper = GainSet::paper(GainReading::Swapped);
    // Defaults: [P]'s base channels; joint 1 gets eta1's, joints 2.. get eta2's.
    let (beta, alpha) = start_gains(&generalized(LawKind::Ntstw), &robot);
    for i in 0..11 {
        let p = [0, 1, 2, 3, 4, 5, 6, 7, 7, 7, 7][i];
        assert_eq!(beta[i], paper.twisting.beta[p], "beta {}", names[i]);
        assert_eq!(alpha[i], paper.twisting.alpha[p], "alpha {}", names[i]);
    }
    // A table by name: those channels set, the others at their defaults.
    let mut cfg = generalized(LawKind::Ntstw);
    cfg.beta = Some(PerChannel::Named(BTreeMap::from([
        ("x".to_string(), 0.5),
        ("arm_j3".to_string(), 2.5),
    ])));
    assert!(cfg.validate_for(&names).is_empty());
    let (beta, _) = start_gains(&cfg, &robot);
    assert_eq!(beta[0], 0.5);
    assert_eq!(beta[8], 2.5);
    assert_eq!(beta[1], paper.twisting.beta[1]);
    assert_eq!(beta[9], paper.twisting.beta[7]);
    // A list of 6 + n.
    let list: Vec<f64> = (0..11).map(|i| 1.0 + i as f64).collect();
    cfg.beta = Some(PerChannel::Each(list.clone()));
    let (beta, _) = start_gains(&cfg, &robot);
    assert_eq!(&beta[..], &list[..]);
    // One number.
    cfg.beta = Some(PerChannel::All(0.7));
    let (beta, _) = start_gains(&cfg, &robot);
    assert!(beta.iter().all(|&b| b == 0.7));
}

#[test]
fn resolution_errors_name_the_field() {
    let robot = hextilt();
    let build = |cfg: &ControllerConfig| {
        build_robot_controller(cfg, &robot, TS)
            .err()
            .expect("invalid")
            .errors
    };
    // A name that is no channel.
    let mut cfg = generalized(LawKind::Ntstw);
    cfg.beta = Some(PerChannel::Named(BTreeMap::from([(
        "elbow".to_string(),
        2.0,
    )])));
    let errs = build(&cfg);
    assert_eq!(errs.len(), 1, "{errs:?}");
    assert_eq!(errs[0].field, "beta.elbow");
    assert!(errs[0]
        .rule
        .starts_with("no channel \"elbow\" (channels: x, y, z, phi"));
    assert!(
        errs[0].rule.ends_with("arm_j4, arm_j5)"),
        "{}",
        errs[0].rule
    );
    // A list of the wrong length.
    cfg.beta = Some(PerChannel::Each(vec![1.0; 7]));
    let errs = build(&cfg);
    assert_eq!(errs.len(), 1, "{errs:?}");
    assert_eq!(errs[0].field, "beta");
    assert_eq!(errs[0].value, "7 entries");
    assert!(
        errs[0].rule.starts_with("this robot has 11 channels"),
        "{}",
        errs[0].rule
    );
    // [P]'s 8-entry list is wrong on this robot.
    cfg.beta = Some(PerChannel::Each(vec![1.0; 8]));
    assert_eq!(build(&cfg)[0].value, "8 entries");
    // Rules on a named entry are reported on its path.
    cfg.beta = Some(PerChannel::Named(BTreeMap::from([("z".to_string(), -1.0)])));
    assert_eq!(build(&cfg)[0].field, "beta.z");
    let mut cfg = generalized(LawKind::Tsm);
    cfg.q = Some(PerChannel::Named(BTreeMap::from([(
        "arm_j2".to_string(),
        13,
    )])));
    let errs = build(&cfg);
    assert_eq!(errs[0].field, "q.arm_j2", "{errs:?}");
    assert!(errs[0].rule.contains("(1, 2)"));
    // A floor above the initial gain of a joint names the joint.
    let mut cfg = generalized(LawKind::Antstw);
    cfg.adaptation = Some(uam_control::AdaptationKind::Shtessel);
    cfg.beta_floor = Some(PerChannel::Named(BTreeMap::from([(
        "arm_j5".to_string(),
        100.0,
    )])));
    let errs = build(&cfg);
    assert_eq!(errs[0].field, "beta_floor.arm_j5", "{errs:?}");
    assert!(errs[0].rule.contains("channel arm_j5"));
    // Several errors at once, and a bad period.
    let mut cfg = generalized(LawKind::Pd);
    cfg.kp = Some(PerChannel::Each(vec![1.0; 3]));
    cfg.kd = Some(PerChannel::Named(BTreeMap::from([(
        "wrist".to_string(),
        1.0,
    )])));
    let errs = build_robot_controller(&cfg, &robot, -1.0)
        .err()
        .expect("invalid")
        .errors;
    let fields: Vec<_> = errs.iter().map(|e| e.field.as_str()).collect();
    assert_eq!(fields, ["kp", "kd.wrist", "period"]);
    // On [P]'s own channels a table works too, and [P]'s message for a list stays.
    let mut cfg = ControllerConfig::new("c", LawKind::Ntstw);
    cfg.beta = Some(PerChannel::Named(BTreeMap::from([(
        "eta2".to_string(),
        3.0,
    )])));
    assert!(cfg.validate().is_empty());
    assert_eq!(cfg.gain_set().twisting.beta[7], 3.0);
    cfg.beta = Some(PerChannel::Each(vec![1.0; 7]));
    assert!(cfg.validate()[0].rule.contains("list of 8"));
}

/// Flies `controller` on `model` for `seconds` from `xi` at rest towards the constant
/// `target`; returns the largest |error| over the last second and the final state.
fn hold(
    controller: &mut dyn RobotController,
    model: &RobotModel,
    xi: DofVector,
    target: DofVector,
    seconds: f64,
) -> (f64, DofVector) {
    let reference = RobotReference::constant(target);
    let mut tail = 0.0_f64;
    let end = fly(
        controller,
        model,
        xi,
        seconds,
        |_| reference,
        |t, xi, out| {
            assert!(matches!(out.command, RobotCommand::Generalized(_)));
            if t >= seconds - 1.0 {
                let e = (0..xi.len())
                    .map(|i| (xi[i] - target[i]).abs())
                    .fold(0.0, f64::max);
                tail = tail.max(e);
            }
        },
    );
    (tail, end)
}

#[test]
fn hextilt_holds_the_set_point_in_generalized_mode() {
    let model = hextilt();
    let d = model.dof();
    let mut start = DofVector::zeros(d);
    let mut target = DofVector::zeros(d);
    for (i, (s, t)) in [
        (0.3, 0.0),
        (-0.2, 0.1),
        (0.8, 1.0),
        (0.05, 0.0),
        (-0.05, 0.0),
        (0.2, 0.3),
        (0.3, 0.0),
        (-0.2, 0.4),
        (0.1, -0.3),
        (0.0, 0.2),
        (0.2, -0.1),
    ]
    .into_iter()
    .enumerate()
    {
        start[i] = s;
        target[i] = t;
    }
    for (law, seconds, tol) in [
        (LawKind::Ntstw, 15.0, 2e-3),
        (LawKind::Antstw, 15.0, 2e-3),
        (LawKind::Pd, 15.0, 2e-3),
        // The first-order law switches `k sign(S)` at the period: on the light joints it
        // keeps a limit cycle of about `w (k T_s)^rho` (a few 1e-2 rad) around the set-point.
        (LawKind::Tsm, 15.0, 5e-2),
    ] {
        let mut c = build_robot_controller(&generalized(law), &model, TS).expect("valid");
        let (tail, end) = hold(c.as_mut(), &model, start, target, seconds);
        assert!(
            tail < tol,
            "{law:?}: |e| = {tail} over the last second, at {end:?}"
        );
    }
}
