//! The closed loop on any robot ([`RobotRun`]), with controllers of the tests' own:
//!
//! - cross-check: \[P\]'s robot flown by \[P\]'s PD and NTSTW through the robot loop (the
//!   controller wrapped to the `6 + n` interface) gives \[P\]'s loop's trajectory, in the
//!   generalized and in the rotors mode (thrusts clamped by the robot loop's plant);
//! - a computed-torque PD in generalized mode holds the base and tracks joint waypoints on
//!   the general model; its trace and metrics are named by the channels;
//! - the payload event, divergence with the trace so far, clamping of the actuators;
//! - no heap allocation per control period.

// Test functions may run past the 80-line rule (tests are exempt).
#![allow(clippy::too_many_lines)]

use uam_control::{
    build_controller, ActuationMode, Actuators, Controller, ControllerConfig, LawKind,
    RobotCommand, RobotControlOutput, RobotController, RobotReference,
};
use uam_model::robot::{DofVector, RobotDescription, RobotModel};
use uam_model::Params;
use uam_sim::metrics::{compute_robot, MetricsConfig};
use uam_sim::reference::ReferenceConfig;
use uam_sim::{
    Divergence, JointReference, Paper, RobotReferenceConfig, RobotRun, RobotTrajectory, Run,
    RunStatus, Trajectory,
};
use uam_test_support::alloc::count;

uam_test_support::count_allocations!();

mod common;
use common::computed_torque::ComputedTorque;
use common::wrapped::{dv, Wrapped};

/// \[P\]'s reference on all eight coordinates.
struct PaperAll;

impl RobotTrajectory for PaperAll {
    fn dof(&self) -> usize {
        8
    }
    fn sample(&self, t: f64) -> RobotReference {
        let s = Paper.sample(t);
        RobotReference {
            xi: dv(&s.xi),
            xi_dot: dv(&s.xi_dot),
            xi_ddot: dv(&s.xi_ddot),
        }
    }
}

fn paper_controller(law: LawKind, mode: ActuationMode) -> Box<dyn Controller> {
    let mut c = ControllerConfig::new("C", law);
    c.actuation = mode;
    build_controller(&c, &Params::default(), 0.01).expect("valid")
}

#[test]
fn paper_robot_through_the_robot_loop_flies_as_in_the_paper_loop() {
    let p = Params::default();
    for (law, mode) in [
        (LawKind::Pd, ActuationMode::Generalized),
        (LawKind::Ntstw, ActuationMode::Generalized),
        (LawKind::Ntstw, ActuationMode::Rotors),
    ] {
        let paper = Run::new(uam_model::Model::new(&p))
            .duration(45.0)
            .payload(41.0, 0.025)
            .simulate(paper_controller(law, mode).as_mut())
            .expect("valid");
        let robot = RobotRun::new(RobotModel::from_params(&p).expect("valid"))
            .reference(PaperAll)
            .duration(45.0)
            .payload(41.0, 0.025)
            .simulate(&mut Wrapped(paper_controller(law, mode)))
            .expect("valid");
        assert!(paper.status.is_completed() && robot.status.is_completed());
        let (a, b) = (&paper.trace, &robot.trace);
        assert_eq!(a.len(), b.len());
        assert_eq!(
            b.channels,
            ["x", "y", "z", "phi", "theta", "psi", "eta1", "eta2"]
        );
        let mut worst = 0.0_f64;
        for k in 0..a.len() {
            for i in 0..8 {
                worst = worst.max((a.xi[k][i] - b.row(&b.xi, k)[i]).abs());
            }
            assert_eq!(a.payload[k], b.payload[k], "payload at row {k}");
            assert_eq!(a.saturated[k], b.saturated[k], "saturated at row {k}");
        }
        assert!(worst < 1e-9, "{law:?} {mode:?}: states differ by {worst:e}");
        assert_eq!(paper.steps, robot.steps);
        // The metrics of the robot loop are [P]'s under the same names.
        let cfg = MetricsConfig::default();
        let ma = uam_sim::metrics::compute(a, paper.status, 0.01, &cfg);
        let mb = compute_robot(b, robot.status, 0.01, &cfg);
        let rmse = |m: &uam_sim::metrics::Metrics, ch: &str| m.windows["full"][ch].rmse;
        for ch in ["x", "z", "psi", "eta1", "eta2", "position"] {
            assert!((rmse(&ma, ch) - rmse(&mb, ch)).abs() < 1e-9, "{ch}");
        }
        assert!((ma.effort["u1"] - mb.effort["u1"]).abs() < 1e-6 * ma.effort["u1"]);
        assert!(
            (ma.effort["tau2"] - mb.effort["tau_eta2"]).abs() < 1e-6 * (1.0 + ma.effort["tau2"])
        );
        assert_eq!(ma.time_at_limit, mb.time_at_limit);
    }
}

fn reach() -> RobotReferenceConfig {
    RobotReferenceConfig {
        base: ReferenceConfig::Setpoint {
            position: [0.3, -0.2, 1.5],
            yaw: 0.2,
            joints: [0.0; 2],
        },
        tilt: [0.0; 2],
        joints: JointReference::Waypoints {
            times: vec![1.0, 3.0, 5.0],
            poses: vec![vec![0.0, 0.0], vec![0.8, -0.6], vec![0.3, 0.2]],
        },
    }
}

/// The largest true error over every channel of a run of `ct` on the reach reference at the
/// control period `ts` (s), started on the reference; and the run's trace.
fn ct_run(model: &RobotModel, ts: f64) -> (f64, uam_sim::RobotTrace) {
    let mut ct = ComputedTorque {
        model: model.clone(),
        kp: 16.0,
        kd: 8.0,
    };
    let result = RobotRun::new(model.clone())
        .reference(reach().build())
        .period(ts)
        .duration(8.0)
        .initial(&[0.3, -0.2, 1.5, 0.0, 0.0, 0.2, 0.0, 0.0], &[0.0; 8])
        .simulate(&mut ct)
        .expect("valid");
    assert_eq!(result.status, RunStatus::Completed);
    let t = result.trace;
    let worst = (0..8)
        .map(|i| t.true_error(i).iter().fold(0.0_f64, |m, e| m.max(e.abs())))
        .fold(0.0_f64, f64::max);
    (worst, t)
}

#[test]
fn computed_torque_tracks_joint_waypoints_on_the_general_model() {
    let p = Params::default();
    let model = RobotModel::new(&RobotDescription::paper(&p)).expect("valid");
    assert!(!model.is_closed_form());
    // An exact model started on the reference: the error is the zero-order hold's, of the
    // order of the period ([P]'s arm is light, its second link 0.05 kg and 1e-5 kg m^2: held
    // over 10 ms, the gravity torque it needs changes enough to throw it off by
    // centiradians).
    let (coarse, _) = ct_run(&model, 0.01);
    let (fine, t) = ct_run(&model, 0.001);
    let ratio = coarse / fine;
    assert!(
        fine < 0.02 && (5.0..20.0).contains(&ratio),
        "{coarse} at 10 ms, {fine} at 1 ms"
    );
    assert_eq!(t.len(), 8001);
    assert_eq!(t.xi.len(), 8001 * 8);
    // The joints went through the waypoints.
    let at = |time: f64| t.row(&t.xi, (time / 0.001).round() as usize)[6..].to_vec();
    for (time, want) in [(3.0, [0.8, -0.6]), (8.0, [0.3, 0.2])] {
        let q = at(time);
        assert!(
            (q[0] - want[0]).abs() < 0.02 && (q[1] - want[1]).abs() < 0.02,
            "{q:?}"
        );
    }
    let cfg = MetricsConfig {
        windows: vec![],
        ..Default::default()
    };
    let m = compute_robot(&t, RunStatus::Completed, 0.001, &cfg);
    assert!(m.windows["full"].contains_key("eta1") && m.windows["full"].contains_key("position"));
    assert!(m.effort.contains_key("u4") && m.effort.contains_key("tau_eta2"));
    assert_eq!(
        m.effort["u1"], 0.0,
        "no thrust is commanded in the generalized mode"
    );
}

#[test]
fn payload_divergence_and_clamping() {
    let p = Params::default();
    let model = RobotModel::from_params(&p).expect("valid");
    // A payload at 0.5 s: in the trace from the first instant at or after it.
    let mut ct = ComputedTorque {
        model: model.clone(),
        kp: 16.0,
        kd: 8.0,
    };
    let r = RobotRun::new(model.clone())
        .duration(1.0)
        .payload(0.505, 0.1)
        .simulate(&mut ct)
        .expect("valid");
    assert_eq!(r.trace.payload[50], 0.0);
    assert_eq!(r.trace.payload[51], 0.1);
    // Without thrust the robot falls; the run ends when the base is 10 m off, with its trace.
    struct Off;
    impl RobotController for Off {
        fn name(&self) -> &str {
            "off"
        }
        fn update(
            &mut self,
            _: f64,
            xi: &DofVector,
            _: &DofVector,
            r: &RobotReference,
        ) -> RobotControlOutput {
            let z = DofVector::zeros(xi.len());
            RobotControlOutput {
                command: RobotCommand::Actuators(Actuators::zeros(4, 2)),
                sliding: z,
                error: z,
                reference: r.xi,
                generalized_force: z,
                actuators: Actuators::zeros(4, 2),
                beta: z,
                alpha: z,
                saturated: false,
            }
        }
        fn reset(&mut self) {}
    }
    let r = RobotRun::new(model.clone())
        .duration(5.0)
        .simulate(&mut Off)
        .expect("valid");
    let RunStatus::Diverged {
        t,
        why: Divergence::PositionError { error },
    } = r.status
    else {
        panic!("{:?}", r.status);
    };
    // 10 m of free fall: sqrt(2 * 10 / g) s.
    assert!((t - (20.0_f64 / p.gravity).sqrt()).abs() < 0.02, "t = {t}");
    assert!(error > 10.0);
    assert_eq!(r.trace.len(), (t / 0.01).round() as usize);
    // Zero thrust is below [P]'s lowest thrust: the plant clamps it and says so.
    assert!(
        r.trace.saturated.iter().all(|s| *s) == (model.description().rotors[0].thrust_min > 0.0)
    );
    // A huge thrust is clamped to the largest: the same flight as the largest commanded.
    struct Thrust(f64);
    impl RobotController for Thrust {
        fn name(&self) -> &str {
            "thrust"
        }
        fn update(
            &mut self,
            _: f64,
            xi: &DofVector,
            _: &DofVector,
            r: &RobotReference,
        ) -> RobotControlOutput {
            let z = DofVector::zeros(xi.len());
            let mut a = Actuators::zeros(4, 2);
            a.thrusts_mut().fill(self.0);
            RobotControlOutput {
                command: RobotCommand::Actuators(a),
                sliding: z,
                error: z,
                reference: r.xi,
                generalized_force: z,
                actuators: a,
                beta: z,
                alpha: z,
                saturated: false,
            }
        }
        fn reset(&mut self) {}
    }
    let max = model.description().rotors[0].thrust_max;
    let huge = RobotRun::new(model.clone())
        .duration(1.0)
        .simulate(&mut Thrust(1e6))
        .expect("valid");
    let at_max = RobotRun::new(model)
        .duration(1.0)
        .simulate(&mut Thrust(max))
        .expect("valid");
    assert_eq!(huge.trace.xi, at_max.trace.xi);
    assert!(huge.trace.saturated[..100].iter().all(|s| *s));
    assert!(at_max.trace.saturated.iter().all(|s| !*s));
}

#[test]
fn bad_runs_are_refused() {
    let model = RobotModel::from_params(&Params::default()).expect("valid");
    let e = RobotRun::new(model.clone())
        .initial(&[0.0; 7], &[0.0; 8])
        .check()
        .unwrap_err();
    assert_eq!(e.field, "initial.xi");
    let e = RobotRun::new(model.clone())
        .reference(
            RobotReferenceConfig {
                joints: JointReference::Hold(vec![0.0; 3]),
                ..reach()
            }
            .build(),
        )
        .check()
        .unwrap_err();
    assert_eq!(e.field, "reference");
    let e = RobotRun::new(model).period(0.0125).check().unwrap_err();
    assert_eq!(e.field, "period");
}

#[test]
fn control_periods_do_not_allocate() {
    let p = Params::default();
    for model in [
        RobotModel::from_params(&p).expect("valid"),
        RobotModel::new(&RobotDescription::paper(&p)).expect("valid"),
    ] {
        let mut ct = ComputedTorque {
            model: model.clone(),
            kp: 16.0,
            kd: 8.0,
        };
        let run = RobotRun::new(model)
            .reference(reach().build())
            .duration(6.0)
            .payload(1.0, 0.05);
        let mut sim = run.start().expect("valid");
        for _ in 0..20 {
            sim.step(&mut ct);
        }
        let mut leak = false;
        let mut periods = |sim: &mut uam_sim::RobotSimulation, leak: bool| {
            for k in 0..200 {
                let o = *sim.observation();
                let out = ct.update(o.t, &o.xi, &o.xi_dot, &o.reference);
                assert!(sim.apply(&out));
                if leak {
                    std::hint::black_box(vec![k as u8; 8]);
                }
            }
        };
        let n = count(|| periods(&mut sim, leak));
        assert_eq!(n, 0, "{n} allocations in 200 control periods");
        leak = true;
        let n = count(|| periods(&mut sim, leak));
        assert!(n >= 200, "counting failed: {n}");
        assert!(sim.time() > 1.0, "the payload was attached while counting");
    }
}

/// \[P\]'s effects on \[P\]'s run, and the same effects sized by the robot on the robot loop.
fn both_effects(
    wind: Vec<uam_sim::effects::WindConfig>,
    lag: Option<f64>,
    delay: bool,
    jitter: f64,
) -> (uam_sim::effects::EffectsConfig, uam_sim::RobotEffects) {
    let xi_std = [0.004, 0.005, 0.003, 0.0017, 0.0018, 0.0019, 0.002, 0.0021];
    let xi_dot_std = [0.02, 0.021, 0.019, 0.0087, 0.0088, 0.0089, 0.01, 0.011];
    let xi_bias = [0.001, -0.002, 0.0, 0.0005, 0.0, -0.0004, 0.001, 0.0];
    let paper = uam_sim::effects::EffectsConfig {
        rotor_lag: lag,
        wind: wind.clone(),
        noise: Some(uam_sim::effects::NoiseConfig {
            xi_std,
            xi_dot_std,
            xi_bias,
        }),
        delay,
        jitter,
        mismatch: None,
        seed: 17,
    };
    let robot = uam_sim::RobotEffects {
        rotor_lag: lag,
        wind,
        noise: Some(uam_sim::RobotNoise {
            xi_std: xi_std.to_vec(),
            xi_dot_std: xi_dot_std.to_vec(),
            xi_bias: xi_bias.to_vec(),
        }),
        delay,
        jitter,
        seed: 17,
    };
    (paper, robot)
}

#[test]
fn paper_robot_with_effects_through_the_robot_loop_flies_as_in_the_paper_loop() {
    let p = Params::default();
    let gusts = || common::winds::four_winds(12.345);
    let cases = [
        (
            LawKind::Ntstw,
            ActuationMode::Rotors,
            Some(0.03),
            false,
            0.0,
        ),
        (
            LawKind::Ntstw,
            ActuationMode::Rotors,
            Some(0.02),
            true,
            0.004,
        ),
        (LawKind::Pd, ActuationMode::Generalized, None, false, 0.003),
        (LawKind::Pd, ActuationMode::Rotors, None, true, 0.0),
    ];
    for (law, mode, lag, delay, jitter) in cases {
        let (pe, re) = both_effects(gusts(), lag, delay, jitter);
        let paper = Run::new(uam_model::Model::new(&p))
            .duration(20.0)
            .payload(15.0, 0.025)
            .effects(pe)
            .simulate(paper_controller(law, mode).as_mut())
            .expect("valid");
        let robot = RobotRun::new(RobotModel::from_params(&p).expect("valid"))
            .reference(PaperAll)
            .duration(20.0)
            .payload(15.0, 0.025)
            .effects(re)
            .simulate(&mut Wrapped(paper_controller(law, mode)))
            .expect("valid");
        let what = format!("{law:?} {mode:?} lag {lag:?} delay {delay} jitter {jitter}");
        assert!(
            paper.status.is_completed() && robot.status.is_completed(),
            "{what}: {:?} {:?}",
            paper.status,
            robot.status
        );
        let (a, b) = (&paper.trace, &robot.trace);
        assert_eq!(a.len(), b.len());
        let mut worst = 0.0_f64;
        for k in 0..a.len() {
            for i in 0..8 {
                worst = worst.max((a.xi[k][i] - b.row(&b.xi, k)[i]).abs());
                // What the controllers saw: the same noise draws on the same states.
                worst = worst.max((a.error[k][i] - b.row(&b.error, k)[i]).abs());
            }
        }
        assert!(worst < 1e-9, "{what}: states differ by {worst:e}");
        assert_eq!(paper.steps, robot.steps, "{what}");
        // The effects moved the flight: without them it is another one.
        let plain = Run::new(uam_model::Model::new(&p))
            .duration(20.0)
            .payload(15.0, 0.025)
            .simulate(paper_controller(law, mode).as_mut())
            .expect("valid");
        let moved = (0..a.len())
            .map(|k| (a.xi[k][1] - plain.trace.xi[k][1]).abs())
            .fold(0.0, f64::max);
        assert!(moved > 1e-4, "{what}: the effects moved y by {moved:e}");
    }
}

/// Equal thrusts on every rotor: `u0` (N) over the first period, `u1` after.
struct Step {
    m: usize,
    d: usize,
    u0: f64,
    u1: f64,
}

impl RobotController for Step {
    fn name(&self) -> &str {
        "step"
    }
    fn update(
        &mut self,
        t: f64,
        _xi: &DofVector,
        _xi_dot: &DofVector,
        _r: &RobotReference,
    ) -> RobotControlOutput {
        let mut a = Actuators::zeros(self.m, 0);
        let u = if t < 0.005 { self.u0 } else { self.u1 };
        a.thrusts_mut().iter_mut().for_each(|f| *f = u);
        let z = DofVector::zeros(self.d);
        RobotControlOutput {
            command: RobotCommand::Actuators(a),
            sliding: z,
            error: z,
            reference: z,
            generalized_force: z,
            actuators: a,
            beta: z,
            alpha: z,
            saturated: false,
        }
    }
    fn reset(&mut self) {}
}

#[test]
fn a_rotor_lag_is_a_first_order_step_response_of_its_time_constant() {
    // [P]'s base alone (no arm): level, its vertical motion driven by the four thrusts only.
    let p = Params::default();
    let mut desc = RobotDescription::paper(&p);
    desc.links.truncate(1);
    desc.joints.clear();
    desc.end_effector = 0;
    desc.end_effector_frame = nalgebra::Isometry3::identity();
    let model = RobotModel::new(&desc).expect("valid");
    let mass = desc.links[0].mass;
    let m = model.n_rotors();
    let u0 = mass * desc.gravity / m as f64;
    let u1 = 1.2 * u0;
    for tau in [0.02, 0.07] {
        let run = RobotRun::new(model.clone())
            .duration(0.5)
            .effects(uam_sim::RobotEffects {
                rotor_lag: Some(tau),
                ..Default::default()
            });
        let mut c = Step { m, d: 6, u0, u1 };
        let r = run.simulate(&mut c).expect("valid");
        assert!(r.status.is_completed());
        let tr = &r.trace;
        // z_ddot = m (u(t) - u0) / M, u(t) = u1 + (u0 - u1) e^(-s / tau), s = t - 10 ms.
        let gain = m as f64 * (u1 - u0) / mass;
        let mut worst = 0.0_f64;
        let mut unlagged = 0.0_f64;
        for k in 0..tr.len() {
            let s = (tr.t[k] - 0.01).max(0.0);
            let v = gain * (s - tau * (1.0 - (-s / tau).exp()));
            let vz = tr.row(&tr.xi_dot, k)[2];
            worst = worst.max((vz - v).abs());
            unlagged = unlagged.max((vz - gain * s).abs());
            let (phi, theta) = (tr.row(&tr.xi, k)[3], tr.row(&tr.xi, k)[4]);
            assert!(
                phi.abs() < 1e-12 && theta.abs() < 1e-12,
                "tilted at row {k}"
            );
        }
        assert!(
            worst < 1e-9,
            "tau {tau}: v_z off the first-order response by {worst:e}"
        );
        // The lag shows: without it the velocity would be a ramp from 10 ms on.
        assert!(unlagged > 0.1 * gain * tau, "tau {tau}: {unlagged:e}");
    }
}
