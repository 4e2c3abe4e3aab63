//! Stepping does not touch the heap, after a warm-up:
//!
//! - the plant (full model, actuator inputs, payload): 1000 RK4 steps of 1 ms taken with
//!   `rk4_step`, and 1000 more with `Integrator::advance`;
//! - the closed loop: 1000 control periods of a [`Simulation`] (NTSTW on \[P\]'s
//!   trajectory, a payload attached meanwhile), driven through `observation` / `apply`, with
//!   RK4, with Dormand-Prince 5(4), and with every effect on (rotor lag, constant,
//!   sinusoidal, gust and impulse wind, noise, delay, jitter).
//!
//! Counted by `uam-test-support`'s counting allocator, registered below: it counts the
//! allocations and reallocations of the thread that steps, exactly. The same loops with one
//! deliberate allocation per step must count at least one per step, so the test cannot pass
//! by counting nothing; without the allocator, counting panics (the test fails, it is never
//! skipped).

use std::hint::black_box;
use uam_control::{build_controller, Controller, ControllerConfig, LawKind};
use uam_model::{Inputs, Mixer, Model, Params, Vector8};
use uam_sim::effects::{EffectsConfig, NoiseConfig, WindConfig};
use uam_sim::plant::join;
use uam_sim::{
    rk4_step, Integrator, IntegratorKind, Paper, Plant, PlantInput, PlantState, Run, Simulation,
};
use uam_test_support::alloc::count;

uam_test_support::count_allocations!();

/// Steps counted.
const STEPS: usize = 1000;
/// Control periods run before counting.
const WARM_UP: usize = 50;
/// RK4 step of the plant (s).
const H: f64 = 1e-3;

/// `n` RK4 steps from `x` with `rk4_step`, allocating a vector at each step when `leak`.
fn rk4_steps(plant: &Plant, x: PlantState, n: usize, leak: bool) -> PlantState {
    let mut x = x;
    for k in 0..n {
        x = rk4_step(plant, k as f64 * H, black_box(&x), H);
        if leak {
            black_box(vec![k as u8; 16]);
        }
    }
    x
}

#[test]
fn plant_steps_do_not_allocate() {
    let p = Params::default();
    let model = Model::new(&p).with_payload(0.025);
    let plant = Plant::new(
        &model,
        Mixer::new(&p),
        PlantInput::Actuators(Inputs::from_column_slice(&[
            5.15, 5.25, 5.2, 5.2, 0.01, -0.002,
        ])),
        Vector8::from_column_slice(&[0.1, -0.2, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0]),
        None,
    );
    let x0 = join(
        &Vector8::from_column_slice(&[0.0, 0.0, 1.0, 0.1, -0.15, 0.3, 0.2, -0.1]),
        &Vector8::from_column_slice(&[0.06, -0.03, 0.09, 0.12, -0.09, 0.06, 0.3, -0.24]),
    );
    let x = rk4_steps(&plant, x0, 10, false);
    let mut after = x;
    let by_step = count(|| after = rk4_steps(&plant, x, STEPS, false));
    assert!(after.iter().all(|v| v.is_finite()));

    let mut integ = Integrator::new(IntegratorKind::Rk4 { step: H });
    let warm = integ.advance(&plant, 0.0, &x, 10.0 * H, |_, _| {});
    assert!(warm.is_ok());
    let (mut steps, mut out) = (0usize, None);
    let by_advance = count(|| {
        out = Some(integ.advance(&plant, 0.0, &after, STEPS as f64 * H, |_, _| steps += 1));
    });
    let out = out.expect("advanced").expect("finite");
    assert_eq!(steps, STEPS);
    assert!(out.iter().all(|v| v.is_finite()));

    eprintln!(
        "heap allocations: {by_step} in {STEPS} rk4_step, {by_advance} in {STEPS} steps of \
         Integrator::advance"
    );
    assert_eq!(by_step, 0, "{STEPS} rk4_step calls made heap allocations");
    assert_eq!(
        by_advance, 0,
        "Integrator::advance over {STEPS} steps made heap allocations"
    );

    let leaky = count(|| {
        rk4_steps(&plant, x, STEPS, true);
    });
    assert!(
        leaky >= STEPS,
        "counting failed: {leaky} allocations counted in {STEPS} steps that allocate"
    );
}

/// The closed-loop runs stepped: \[P\]'s trajectory, a payload at 5 s, 11 s long (the
/// counted periods end before the run does).
fn runs() -> Vec<(&'static str, Run)> {
    let p = Params::default();
    let base = || {
        Run::new(Model::new(&p))
            .reference(Paper)
            .duration(11.0)
            .payload(5.0, 0.025)
    };
    let effects = EffectsConfig {
        rotor_lag: Some(0.02),
        wind: vec![
            WindConfig::Constant {
                force: [0.1, -0.05, 0.0],
            },
            WindConfig::Sinusoid {
                amplitude: [0.2, 0.1, 0.05],
                frequency: 0.5,
                phase: 0.3,
            },
            WindConfig::Gust {
                sigma: [0.3, 0.3, 0.15],
                correlation_time: 1.0,
            },
            WindConfig::Impulse {
                time: 3.0,
                impulse: [0.05, 0.0, 0.0],
                duration: 0.015,
            },
        ],
        noise: Some(NoiseConfig {
            xi_std: [0.001; 8],
            xi_dot_std: [0.005; 8],
            xi_bias: [0.0005; 8],
        }),
        delay: true,
        jitter: 0.002,
        mismatch: None,
        seed: 3,
    };
    vec![
        ("RK4", base()),
        (
            "Dormand-Prince 5(4)",
            base().integrator(IntegratorKind::DormandPrince45 {
                rtol: 1e-8,
                atol: 1e-10,
                max_step: 5e-3,
            }),
        ),
        ("RK4, every effect", base().effects(effects)),
    ]
}

/// `n` control periods of `sim` driven by `c` through `observation` / `apply`, allocating a
/// vector at each when `leak`; asserts the run goes on.
fn periods(sim: &mut Simulation, c: &mut dyn Controller, n: usize, leak: bool) {
    for k in 0..n {
        let o = *sim.observation();
        let out = c.update(o.t, &o.xi, &o.xi_dot, &o.reference);
        assert!(
            sim.apply(black_box(&out)),
            "the run ended: {}",
            sim.status()
        );
        if leak {
            black_box(vec![k as u8; 16]);
        }
    }
}

#[test]
fn closed_loop_periods_do_not_allocate() {
    let params = Params::default();
    let ntstw = || {
        build_controller(
            &ControllerConfig::new("NTSTW", LawKind::Ntstw),
            &params,
            0.01,
        )
        .expect("valid settings")
    };
    let mut made = Vec::new();
    for (label, run) in runs() {
        for leak in [false, true] {
            let mut c = ntstw();
            let mut sim = run.start().expect("valid run");
            periods(&mut sim, c.as_mut(), WARM_UP, false);
            let n = count(|| periods(&mut sim, c.as_mut(), STEPS, leak));
            assert!(sim.time() > 5.0, "the payload is attached while counting");
            assert!(sim.status().is_completed(), "{label}: {}", sim.status());
            if leak {
                assert!(
                    n >= STEPS,
                    "{label}: counting failed: {n} allocations counted in {STEPS} periods \
                     that allocate"
                );
            } else {
                made.push((label, n));
            }
        }
    }
    eprintln!("heap allocations in {STEPS} control periods: {made:?}");
    let allocating: Vec<_> = made.iter().filter(|(_, n)| *n != 0).collect();
    assert!(
        allocating.is_empty(),
        "{STEPS} control periods made heap allocations: {allocating:?}"
    );
}
