//! The typed API of `uam-sim` without any file: a run built with the `Run` builder, the
//! stepper driven by hand against `Run::simulate`, a user's own controller, refusals of bad
//! settings as `Err`, and a singular plant that ends its run with the typed reason.

use uam_control::{
    build_controller, Command, ControlOutput, Controller, ControllerConfig, LawKind,
    ReferenceSample,
};
use uam_model::{Inputs, Model, Params, Vector8};
use uam_sim::effects::{EffectsConfig, NoiseConfig};
use uam_sim::reference::Setpoint;
use uam_sim::{Divergence, IntegratorKind, Paper, Run, RunStatus};

fn ntstw(params: &Params) -> Box<dyn Controller> {
    build_controller(
        &ControllerConfig::new("NTSTW", LawKind::Ntstw),
        params,
        0.01,
    )
    .expect("valid settings")
}

/// Noise and jitter draw from the run's generator: the stepper must draw in the same order
/// as the loop of `simulate`.
fn noisy_run(params: &Params) -> Run {
    let effects = EffectsConfig {
        noise: Some(NoiseConfig {
            xi_std: [0.001; 8],
            ..Default::default()
        }),
        jitter: 0.002,
        rotor_lag: Some(0.02),
        seed: 11,
        ..Default::default()
    };
    Run::new(Model::new(params))
        .reference(Paper)
        .duration(3.0)
        .payload(1.5, 0.02)
        .effects(effects)
}

#[test]
fn stepping_by_hand_equals_simulate() {
    let params = Params::default();
    let run = noisy_run(&params);
    let mut a = ntstw(&params);
    let whole = run.simulate(a.as_mut()).expect("valid run");
    assert!(whole.status.is_completed(), "{}", whole.status);
    let mut b = ntstw(&params);
    let mut sim = run.start().expect("valid run");
    let mut steps = 0;
    loop {
        let o = *sim.observation();
        assert_eq!(o.t, steps as f64 * 0.01);
        let out = b.update(o.t, &o.xi, &o.xi_dot, &o.reference);
        steps += 1;
        if !sim.apply(&out) {
            break;
        }
    }
    assert!(sim.is_finished());
    // Applying after the end changes nothing.
    let again = ControlOutput {
        command: Command::Actuators(Inputs::zeros()),
        ..whole_output()
    };
    assert!(!sim.apply(&again));
    let by_hand = sim.finish();
    assert_eq!(steps, 301);
    assert_eq!(by_hand.trace, whole.trace, "traces differ");
    assert_eq!(by_hand.steps, whole.steps);
    assert_eq!(by_hand.status, whole.status);
    // The payload is in the trace from its time on.
    assert_eq!(by_hand.trace.payload[149], 0.0);
    assert_eq!(by_hand.trace.payload[150], 0.02);
}

fn whole_output() -> ControlOutput {
    ControlOutput {
        command: Command::Generalized(Vector8::zeros()),
        sliding: Vector8::zeros(),
        error: Vector8::zeros(),
        reference: Vector8::zeros(),
        generalized_force: Vector8::zeros(),
        actuators: Inputs::zeros(),
        beta: Vector8::zeros(),
        alpha: Vector8::zeros(),
        saturated: false,
    }
}

/// A user's controller: hover thrust on every rotor, no joint torque.
struct Hover {
    thrust: f64,
}

impl Controller for Hover {
    fn name(&self) -> &str {
        "hover"
    }
    fn update(
        &mut self,
        _t: f64,
        _xi: &Vector8,
        _xd: &Vector8,
        r: &ReferenceSample,
    ) -> ControlOutput {
        let f = Inputs::from_column_slice(
            &[self.thrust; 4]
                .iter()
                .chain(&[0.0, 0.0])
                .copied()
                .collect::<Vec<_>>(),
        );
        ControlOutput {
            command: Command::Actuators(f),
            reference: r.xi,
            actuators: f,
            ..whole_output()
        }
    }
    fn reset(&mut self) {}
}

#[test]
fn a_user_controller_runs_and_a_falling_vehicle_is_caught_by_the_position_bound() {
    let params = Params::default();
    let model = Model::new(&params);
    // A quarter of the weight per rotor holds the vehicle only with the arm folded still;
    // with no thrust at all it falls freely: z = -g t^2 / 2 passes -10 m at about 1.43 s.
    let mut falling = Hover { thrust: 0.0 };
    let r = Run::new(model.clone())
        .reference(Setpoint(Vector8::zeros()))
        .duration(5.0)
        .simulate(&mut falling)
        .expect("valid run");
    match r.status {
        RunStatus::Diverged {
            t,
            why: Divergence::PositionError { error },
        } => {
            let expected = (2.0 * 10.0 / params.gravity).sqrt();
            assert!(
                (t - expected).abs() < 0.011,
                "t = {t}, expected about {expected}"
            );
            assert!(error > 10.0);
        }
        other => panic!("expected a position-error divergence, got {other}"),
    }
    // The trace stops at the divergence.
    assert_eq!(
        r.trace.len(),
        ((r.trace.t.last().unwrap() / 0.01).round() as usize) + 1
    );
    assert!(r.trace.len() < 200);
}

#[test]
fn bad_settings_are_errors_not_panics() {
    let model = Model::new(&Params::default());
    let mut c = Hover { thrust: 5.0 };
    let cases: Vec<(Run, &str)> = vec![
        (Run::new(model.clone()).period(0.0), "period"),
        (Run::new(model.clone()).period(f64::NAN), "period"),
        (Run::new(model.clone()).period(0.0015), "period"),
        (
            Run::new(model.clone()).integrator(IntegratorKind::Rk4 { step: -1.0 }),
            "integrator.step",
        ),
        (Run::new(model.clone()).duration(f64::INFINITY), "duration"),
        (Run::new(model.clone()).duration(1e9), "duration"),
        (
            Run::new(model.clone()).payload(f64::NAN, 0.1),
            "payload.time",
        ),
        (Run::new(model.clone()).payload(1.0, -0.1), "payload.mass"),
        (
            Run::new(model.clone()).initial(Vector8::from_element(f64::NAN), Vector8::zeros()),
            "initial",
        ),
    ];
    for (run, field) in cases {
        let e = run.simulate(&mut c).expect_err("a bad run must be refused");
        assert_eq!(e.field, field, "{e}");
        assert!(run.start().is_err());
    }
    let mut cfg = ControllerConfig::new("bad", LawKind::Ntstw);
    cfg.beta = Some(uam_control::PerChannel::All(-1.0));
    let e = build_controller(&cfg, &Params::default(), 0.01)
        .err()
        .expect("negative gains are refused");
    assert_eq!(e.errors[0].field, "beta");
    assert!(build_controller(
        &ControllerConfig::new("ok", LawKind::Pd),
        &Params::default(),
        0.0
    )
    .is_err());
}

#[test]
fn a_singular_plant_ends_the_run_with_the_typed_reason() {
    // A massless arm on a base without inertia: the mass matrix is singular everywhere.
    let mut p = Params::default();
    p.arm.link1.mass = 0.0;
    p.arm.link2.mass = 0.0;
    p.arm.link1.inertia = [[0.0; 3]; 3];
    p.arm.link2.inertia = [[0.0; 3]; 3];
    p.base.inertia = [[0.0; 3]; 3];
    let mut c = ntstw(&Params::default());
    let r = Run::new(Model::new(&p))
        .duration(1.0)
        .simulate(c.as_mut())
        .expect("the settings are valid");
    match r.status {
        RunStatus::Diverged {
            t,
            why: Divergence::SingularMassMatrix,
        } => assert!(t < 0.011, "t = {t}"),
        other => panic!("expected a singular mass matrix, got {other}"),
    }
    assert_eq!(r.trace.len(), 1, "the trace holds the first instant");
    // The physical plant runs with the same controller.
    let mut c = ntstw(&Params::default());
    let ok = Run::new(Model::new(&Params::default()))
        .duration(1.0)
        .simulate(c.as_mut())
        .expect("valid");
    assert!(ok.status.is_completed());
}

#[test]
fn a_campaign_in_code_with_a_user_controller_is_reproducible_and_ordered() {
    use rand::Rng;
    use uam_sim::campaign::{Campaign, Case, CaseStatus, InvalidCase, RUN_METRICS};
    use uam_sim::Scenario;
    let params = Params::default();
    let build = |i: usize, rng: &mut rand_chacha::ChaCha8Rng| -> Result<Case, InvalidCase> {
        let mass: f64 = rng.random_range(0.0..0.03);
        let values = vec![format!("{mass}")];
        if i == 2 {
            // A case that breaks a rule is recorded, not run.
            return Err(InvalidCase {
                values,
                reason: "case 2 is refused by the test".into(),
            });
        }
        let run = Run::new(Model::new(&params))
            .duration(1.0)
            .payload(0.5, mass);
        let scenario = Scenario::new("sweep", run).controller_config(
            ControllerConfig::new("NTSTW", LawKind::Ntstw),
            params.clone(),
        );
        let hover = params.total_mass() * params.gravity / 4.0;
        Ok(Case::new(scenario, values).with_controller(Box::new(Hover { thrust: hover })))
    };
    let campaign = Campaign::new(4, 3, vec!["NTSTW".into(), "hover".into()]);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| campaign.run_with(build));
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
        .install(|| campaign.run_with(build));
    assert_eq!(one.len(), 8);
    // (Debug text: NaN metrics of the invalid case compare equal as text, not as f64.)
    assert_eq!(
        format!("{one:?}"),
        format!("{two:?}"),
        "records depend on the thread count"
    );
    for (k, r) in one.iter().enumerate() {
        assert_eq!(r.run, k / 2);
        assert_eq!(r.controller, ["NTSTW", "hover"][k % 2]);
        assert_eq!(r.metrics.len(), RUN_METRICS.len());
        if r.run == 2 {
            assert_eq!(r.status, CaseStatus::Invalid);
            assert!(r.reason.contains("refused"));
        } else {
            assert_eq!(
                r.status,
                CaseStatus::Completed,
                "{}: {}",
                r.controller,
                r.reason
            );
            assert!(r.metrics[0].is_finite());
        }
    }
    // The sampled values come from each case's own generator: the same for both controllers
    // of a case, different between cases.
    assert_eq!(one[0].values, one[1].values);
    assert_ne!(one[0].values, one[2].values);
    // Open-loop hover thrust drifts; NTSTW holds the reference better.
    assert!(one[0].metrics[0] < one[1].metrics[0]);
    // Shards cover the cases once.
    let parts: Vec<_> = (1..=3).map(|k| campaign.shard_range(k, 3)).collect();
    assert_eq!(parts.first().unwrap().start, 0);
    assert_eq!(parts.last().unwrap().end, 4);
    assert!(parts.windows(2).all(|w| w[0].end == w[1].start));
    assert_eq!(campaign.shard_range(0, 3), 0..0);
}
