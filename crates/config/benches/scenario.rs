//! Benchmark of one whole 60 s closed-loop run of the shipped `paper-free` scenario: NTSTW
//! (controller 0) and ANTSTW (controller 1), `rotors` mode, RK4 at 1 ms, `T_s = 10 ms`,
//! metrics included, through [`Scenario::run_controller`] (issue target: median <= 50 ms).
//!
//! Run: `cargo bench -p uam-sim --bench scenario`.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion, SamplingMode};
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;
use uam_config::ScenarioFile;
use uam_control::{ActuationMode, LawKind};
use uam_sim::scenario::Scenario;
use uam_sim::IntegratorKind;

fn paper_free() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-free.toml");
    let sc = ScenarioFile::load(&path).unwrap_or_else(|es| {
        let m: Vec<String> = es.iter().map(|e| e.to_string()).collect();
        panic!("{}", m.join(""))
    });
    // What is measured: the settings the target is stated for.
    assert_eq!(sc.duration(), 60.0);
    assert_eq!(sc.control_period(), 0.01);
    assert_eq!(
        sc.run.integrator_kind(),
        IntegratorKind::Rk4 { step: 0.001 }
    );
    assert!(sc.run.payload_at().is_none());
    for (i, law) in [(0, LawKind::Ntstw), (1, LawKind::Antstw)] {
        assert_eq!(sc.controllers[i].config.law, law);
        assert_eq!(sc.controllers[i].config.actuation, ActuationMode::Rotors);
    }
    sc
}

fn bench_scenario(c: &mut Criterion) {
    let sc = paper_free();
    let mut g = c.benchmark_group("paper_free_60s");
    // One iteration is tens of milliseconds: few samples of one run each.
    g.sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));
    for (i, name) in [(0, "ntstw_rotors"), (1, "antstw_rotors")] {
        g.bench_function(name, |b| {
            b.iter(|| {
                let run = sc.run_controller(black_box(i)).expect("the scenario runs");
                assert!(run.result.status.is_completed());
                black_box(run.metrics.time_at_limit)
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench_scenario);
criterion_main!(benches);
