//! Runs advanced in lockstep (`Run::simulate_lockstep`, the campaign runner) give exactly
//! what `Run::simulate` gives run by run: traces, statuses and counts bit for bit, with
//! runs that differ in payload time and mass, model mismatch, gusts, sinusoidal wind,
//! impulses, noise, rotor lag, jitter and delay, the generalized mode, Dormand-Prince,
//! runs that diverge (position bound, singular mass matrix) at different instants, and
//! groups of fewer than four, and groups whose runs differ in period, step or duration. The
//! campaign's records do not depend on the thread count.

use rand::Rng;
use uam_control::{build_controller, Controller, ControllerConfig, LawKind};
use uam_model::{Model, Params};
use uam_sim::campaign::{Campaign, Case, CaseStatus, RunRecord};
use uam_sim::effects::{EffectsConfig, Mismatch, NoiseConfig, WindConfig};
use uam_sim::{DivergenceLimits, IntegratorKind, Paper, Run, RunResult, Scenario};

fn controller(law: LawKind, params: &Params) -> Box<dyn Controller> {
    let name = format!("{law:?}");
    build_controller(&ControllerConfig::new(&name, law), params, 0.01).expect("valid settings")
}

/// A massless arm and a base without inertia: `B` is singular.
fn singular_params() -> Params {
    let mut p = Params::default();
    p.arm.link1.mass = 0.0;
    p.arm.link2.mass = 0.0;
    p.arm.link1.inertia = [[0.0; 3]; 3];
    p.arm.link2.inertia = [[0.0; 3]; 3];
    p.base.inertia = [[0.0; 3]; 3];
    p
}

/// Run `k` of a varied set: different payloads, effects, settings and fates.
fn run(k: usize) -> Run {
    let params = Params::default();
    let mut effects = EffectsConfig {
        seed: 100 + k as u64,
        ..Default::default()
    };
    let mut plant = params.clone();
    if k.is_multiple_of(3) {
        let m = Mismatch {
            base_mass: 1.1,
            link_mass: 0.9,
            inertia: 1.15,
            link_length: 0.95,
            arm_offset: 1.05,
        };
        plant = m.apply(&params);
    }
    effects.wind.push(WindConfig::Gust {
        sigma: [0.3, 0.3, 0.15],
        correlation_time: 1.0,
    });
    effects.noise = Some(NoiseConfig {
        xi_std: [0.002; 8],
        xi_dot_std: [0.01; 8],
        ..Default::default()
    });
    match k % 8 {
        1 => effects.rotor_lag = Some(0.02),
        2 => effects.wind.push(WindConfig::Impulse {
            time: 1.234,
            impulse: [0.5, -0.2, 0.1],
            duration: 0.013,
        }),
        3 => effects.jitter = 0.002,
        4 => effects.delay = true,
        5 => effects.wind.push(WindConfig::Sinusoid {
            amplitude: [0.2, 0.1, 0.0],
            frequency: 0.7,
            phase: 0.3,
        }),
        _ => {}
    }
    let model = if k == 6 {
        Model::new(&singular_params())
    } else {
        Model::new(&plant)
    };
    let mut r = Run::new(model)
        .reference(Paper)
        .duration(3.0)
        .payload(0.5 + 0.137 * k as f64, 0.01 * (k % 5) as f64)
        .effects(effects);
    if k == 7 {
        r = r.integrator(IntegratorKind::DormandPrince45 {
            rtol: 1e-8,
            atol: 1e-10,
            max_step: 0.01,
        });
    }
    if k % 5 == 4 {
        // Diverges on the position bound, at an instant that differs between runs.
        r = r.limits(DivergenceLimits {
            max_position_error: 0.002 + 0.001 * k as f64,
            ..DivergenceLimits::default()
        });
    }
    r
}

fn law(k: usize) -> LawKind {
    [LawKind::Ntstw, LawKind::Antstw, LawKind::Pd, LawKind::Tsm][k % 4]
}

/// Equal bit for bit: the traces' Debug text (shortest round-trip digits, the sign of zero).
fn assert_same(a: &RunResult, b: &RunResult, what: &str) {
    assert_eq!(a.status, b.status, "{what}: status");
    assert_eq!(a.steps, b.steps, "{what}: steps");
    assert_eq!(a.evaluations, b.evaluations, "{what}: evaluations");
    assert_eq!(
        format!("{:?}", a.trace),
        format!("{:?}", b.trace),
        "{what}: trace"
    );
}

#[test]
fn lockstep_runs_equal_simulate_bit_for_bit() {
    let params = Params::default();
    let runs: Vec<Run> = (0..11).map(run).collect();
    let alone: Vec<RunResult> = runs
        .iter()
        .enumerate()
        .map(|(k, r)| {
            r.simulate(controller(law(k), &params).as_mut())
                .expect("valid run")
        })
        .collect();
    // The set covers what it claims.
    let diverged = alone.iter().filter(|r| !r.status.is_completed()).count();
    assert!(diverged >= 3, "{diverged} runs diverged");
    assert!(
        alone[6].status.to_string().contains("singular"),
        "{}",
        alone[6].status
    );
    let mut controllers: Vec<Box<dyn Controller>> = (0..runs.len())
        .map(|k| controller(law(k), &params))
        .collect();
    let mut jobs: Vec<(&Run, &mut dyn Controller)> = runs
        .iter()
        .zip(controllers.iter_mut())
        .map(|(r, c)| (r, c.as_mut() as &mut dyn Controller))
        .collect();
    let together = Run::simulate_lockstep(&mut jobs);
    assert_eq!(together.len(), runs.len());
    for (k, (a, b)) in together.iter().zip(&alone).enumerate() {
        let a = a.as_ref().expect("valid run");
        assert_same(a, b, &format!("run {k}"));
    }
}

/// Simulations stepped together by `Simulation::apply_lockstep`, with outputs computed
/// outside (as a vectorized environment gives them), follow `Simulation::apply` one by one
/// bit for bit, over the varied set (diverging, singular, ending at different instants;
/// more than four at once, so in several groups), and say the same about going on.
#[test]
fn simulations_applied_together_equal_apply_one_by_one() {
    let params = Params::default();
    let runs: Vec<Run> = (0..11).map(run).collect();
    let start = |r: &Run| r.start().expect("valid run");
    let mut alone: Vec<_> = runs.iter().map(start).collect();
    let mut together: Vec<_> = runs.iter().map(start).collect();
    let mut c_alone: Vec<_> = (0..runs.len())
        .map(|k| controller(law(k), &params))
        .collect();
    let mut c_together: Vec<_> = (0..runs.len())
        .map(|k| controller(law(k), &params))
        .collect();
    let mut periods = 0;
    while alone.iter().any(|s| !s.is_finished()) {
        let output = |sim: &uam_sim::Simulation, c: &mut Box<dyn Controller>| {
            let o = *sim.observation();
            c.update(o.t, &o.xi, &o.xi_dot, &o.reference)
        };
        let expected: Vec<bool> = alone
            .iter_mut()
            .zip(c_alone.iter_mut())
            .map(|(sim, c)| {
                let out = output(sim, c);
                sim.apply(&out)
            })
            .collect();
        let mut jobs: Vec<_> = together
            .iter_mut()
            .zip(c_together.iter_mut())
            .map(|(sim, c)| {
                let out = output(sim, c);
                (sim, out)
            })
            .collect();
        assert_eq!(
            uam_sim::Simulation::apply_lockstep(&mut jobs),
            expected,
            "period {periods}"
        );
        periods += 1;
    }
    assert!(periods > 100, "{periods} periods");
    let diverged = alone.iter().filter(|s| !s.status().is_completed()).count();
    assert!(diverged >= 3, "{diverged} runs diverged");
    for (k, (a, b)) in together.into_iter().zip(alone).enumerate() {
        assert_same(&a.finish(), &b.finish(), &format!("run {k}"));
    }
}

/// A campaign over payload time and mass, mismatch and gusts, with one run in eight held
/// to a tight position bound (it diverges), flown by two controllers.
fn campaign_case(
    i: usize,
    rng: &mut rand_chacha::ChaCha8Rng,
) -> Result<Case, uam_sim::campaign::InvalidCase> {
    let params = Params::default();
    let tp: f64 = rng.random_range(0.3..2.7);
    let mass: f64 = rng.random_range(0.0..0.1);
    let f: f64 = rng.random_range(0.8..1.2);
    let plant = Mismatch {
        base_mass: f,
        link_mass: 2.0 - f,
        inertia: f,
        link_length: 1.0,
        arm_offset: 1.0,
    }
    .apply(&params);
    let effects = EffectsConfig {
        wind: vec![WindConfig::Gust {
            sigma: [0.3, 0.3, 0.15],
            correlation_time: 1.0,
        }],
        seed: i as u64,
        ..Default::default()
    };
    let mut run = Run::new(Model::new(&plant))
        .reference(Paper)
        .duration(3.0)
        .payload(tp, mass)
        .effects(effects);
    if i % 8 == 5 {
        run = run.limits(DivergenceLimits {
            max_position_error: 0.004,
            ..DivergenceLimits::default()
        });
    }
    let sc = Scenario::new("lockstep", run)
        .controller_config(
            ControllerConfig::new("NTSTW", LawKind::Ntstw),
            params.clone(),
        )
        .controller_config(ControllerConfig::new("PD", LawKind::Pd), params);
    Ok(Case::new(sc, vec![format!("{tp}"), format!("{mass}")]))
}

#[test]
fn a_campaign_in_lockstep_gives_the_records_of_runs_one_by_one() {
    let campaign = Campaign::new(11, 7, vec!["NTSTW".into(), "PD".into()]);
    // The oracle: each job run alone by the scalar loop, recorded by the campaign.
    let mut oracle: Vec<RunRecord> = Vec::new();
    for (i, c) in campaign.jobs(0..11) {
        let mut rng = campaign.case_rng(i);
        let case = campaign_case(i, &mut rng).expect("valid case");
        let r = case.scenario.run_controller(c).expect("valid run");
        oracle.push(campaign.record(
            i,
            &campaign.controllers()[c],
            &case.scenario,
            &r,
            case.values,
        ));
    }
    assert!(oracle.iter().any(|r| r.status != CaseStatus::Completed));
    assert!(oracle.iter().any(|r| r.status == CaseStatus::Completed));
    for threads in [1, 2, 3] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a pool");
        let records = pool.install(|| campaign.run_with(campaign_case));
        // (compared as text: metrics without a payload window are NaN, not == NaN)
        assert_eq!(
            format!("{records:?}"),
            format!("{oracle:?}"),
            "{threads} threads"
        );
    }
}

/// The tests above compare the SIMD lanes with the scalar runs only where the lanes run:
/// on a CPU with AVX2 and FMA (unless `UAM_NO_SIMD` asks for the portable copy) the
/// dispatched path must be taken, else they would compare `simulate` with itself.
#[test]
fn the_lanes_are_taken_where_the_cpu_has_them() {
    let forced = std::env::var(uam_model::NO_SIMD_VAR).is_ok_and(|v| !v.is_empty() && v != "0");
    #[cfg(target_arch = "x86_64")]
    let capable = is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma");
    #[cfg(not(target_arch = "x86_64"))]
    let capable = false;
    let expected = if capable && !forced {
        uam_model::HotPath::Fma
    } else {
        uam_model::HotPath::Portable
    };
    assert_eq!(uam_model::hot_path(), expected);
    assert_eq!(
        uam_sim::campaign::lockstep_group(1000) > 1,
        expected == uam_model::HotPath::Fma
    );
}

/// Runs of different timing in one group: the first run's period, RK4 step or duration is
/// its own, the three others share theirs (they fly together, the first alone), and a
/// controller that starts commanding NaN in the middle of the flight ends its lane while
/// the others go on.
#[test]
fn mixed_timing_in_one_group_equals_simulate_bit_for_bit() {
    struct NanAfter(Box<dyn Controller>, f64);
    impl Controller for NanAfter {
        fn name(&self) -> &str {
            self.0.name()
        }
        fn update(
            &mut self,
            t: f64,
            xi: &uam_model::Vector8,
            xi_dot: &uam_model::Vector8,
            reference: &uam_control::ReferenceSample,
        ) -> uam_control::ControlOutput {
            let mut out = self.0.update(t, xi, xi_dot, reference);
            if t >= self.1 {
                // NaN thrusts, in the actuators mode the lanes fly.
                let mut nan = out.actuators;
                nan.fill(f64::NAN);
                out.command = uam_control::Command::Actuators(nan);
            }
            out
        }
        fn reset(&mut self) {
            self.0.reset();
        }
    }
    let params = Params::default();
    let base = |period: f64, step: f64, duration: f64| {
        Run::new(Model::new(&params))
            .reference(Paper)
            .duration(duration)
            .period(period)
            .integrator(IntegratorKind::Rk4 { step })
            .payload(0.777, 0.02)
    };
    let groups: Vec<Vec<Run>> = vec![
        // The first run's period differs.
        vec![
            base(0.02, 0.001, 2.0),
            base(0.01, 0.001, 2.0),
            base(0.01, 0.001, 1.5),
            base(0.01, 0.001, 2.0),
        ],
        // The first run's step differs; one run of a single step per period.
        vec![
            base(0.01, 0.0005, 2.0),
            base(0.01, 0.001, 2.0),
            base(0.01, 0.01, 2.0),
            base(0.01, 0.001, 2.0),
        ],
    ];
    for (g, runs) in groups.iter().enumerate() {
        let make = |k: usize| -> Box<dyn Controller> {
            let inner = controller(law(k), &params);
            // Lane 2 commands NaN from 1.234 s on.
            Box::new(NanAfter(inner, if k == 2 { 1.234 } else { f64::INFINITY }))
        };
        let alone: Vec<RunResult> = runs
            .iter()
            .enumerate()
            .map(|(k, r)| r.simulate(make(k).as_mut()).expect("valid run"))
            .collect();
        assert!(!alone[2].status.is_completed(), "the NaN lane ends early");
        let mut controllers: Vec<Box<dyn Controller>> = (0..runs.len()).map(make).collect();
        let mut jobs: Vec<(&Run, &mut dyn Controller)> = runs
            .iter()
            .zip(controllers.iter_mut())
            .map(|(r, c)| (r, c.as_mut() as &mut dyn Controller))
            .collect();
        for (k, (a, b)) in Run::simulate_lockstep(&mut jobs)
            .iter()
            .zip(&alone)
            .enumerate()
        {
            assert_same(
                a.as_ref().expect("valid run"),
                b,
                &format!("group {g}, run {k}"),
            );
        }
    }
}

/// `Scenario::run_controllers` (the tuner's and `run_all`'s runner) gives what
/// `Scenario::run_controller` gives job by job, bit for bit and in order, on one thread
/// (groups of four) and on five (groups of three), with a job that cannot run kept in its
/// place, and `run_controllers_with` hands each run to its reducer with its job's index.
#[test]
fn scenario_runs_in_lockstep_equal_run_controller() {
    // Runs that go in lockstep: rotor lag, a payload of 30 g, sinusoidal wind.
    let params = Params::default();
    let scenarios: Vec<Scenario> = (0..3)
        .map(|k| {
            let mut sc = Scenario::new("lockstep", run([1, 8, 5][k]));
            for law in [LawKind::Ntstw, LawKind::Antstw, LawKind::Pd, LawKind::Tsm] {
                sc = sc.controller_config(
                    ControllerConfig::new(&format!("{law:?}"), law),
                    params.clone(),
                );
            }
            sc
        })
        .collect();
    let mut jobs: Vec<(&Scenario, usize)> = Vec::new();
    for sc in &scenarios {
        jobs.extend((0..4).map(|c| (sc, c)));
    }
    jobs.insert(5, (&scenarios[1], 9)); // no such controller
    let text = |r: &Result<uam_sim::ControllerRun, uam_sim::RunError>| match r {
        Ok(r) => format!(
            "{} {:?} {:?} {:?}",
            r.name, r.config, r.result.trace, r.metrics
        ),
        Err(e) => e.to_string(),
    };
    let alone: Vec<String> = jobs
        .iter()
        .map(|(sc, c)| text(&sc.run_controller(*c)))
        .collect();
    assert!(alone[5].contains("no controller number 9"), "{}", alone[5]);
    let pool = |n: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .expect("a thread pool")
    };
    let (one, five) = (pool(1), pool(5));
    assert_eq!(
        one.install(|| uam_sim::campaign::lockstep_group(jobs.len())),
        4
    );
    assert_eq!(
        five.install(|| uam_sim::campaign::lockstep_group(jobs.len())),
        3
    );
    let indices = one.install(|| Scenario::run_controllers_with(&jobs, |i, r| (i, text(&r))));
    for (k, (i, t)) in indices.iter().enumerate() {
        assert!(*i == k && *t == alone[k], "job {k}");
    }
    for together in [
        one.install(|| Scenario::run_controllers(&jobs)),
        five.install(|| Scenario::run_controllers(&jobs)),
    ] {
        let together: Vec<String> = together.iter().map(text).collect();
        assert_eq!(together.len(), alone.len());
        for (k, (a, b)) in together.iter().zip(&alone).enumerate() {
            assert!(a == b, "job {k}");
        }
    }
}
