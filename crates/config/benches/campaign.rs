//! Throughput of Monte Carlo campaigns: [`Campaign::run_cases`] on the first 8 cases of the
//! shipped `campaigns/paper-robustness.toml` (full 60 s of \[P\]'s trajectory, payload, +-20 %
//! mismatch, gusts, sensor noise, RK4 at 1 ms, `T_s = 10 ms`, metrics and envelope
//! included), with one controller (NTSTW), on the global rayon pool (all cores) and on one
//! thread. Criterion's throughput is in runs per second; time per run = time / 8.
//!
//! A second group runs the shipped `paper-free` scenario as it is (no effects), NTSTW,
//! 16 runs at once on the global pool: the "1000 runs of the 60 s paper scenario" of the
//! issue, 16 at a time (a campaign adds per case only the building of its scenario, well
//! under a millisecond).
//!
//! Issue target: 1000 runs in at most 30 s on a 2-core machine, i.e. at most 60 ms of one
//! core per run with both cores busy (30 ms of wall time per run).
//!
//! Run: `cargo bench -p uam-sim --bench campaign`.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;
use uam_config::CampaignPlan;

const CASES: usize = 8;

/// The shipped campaign restricted to its first controller.
fn paper_robustness_one_controller() -> CampaignPlan {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../campaigns/paper-robustness.toml");
    let mut c = CampaignPlan::load(&path).unwrap_or_else(|es| {
        let m: Vec<String> = es.iter().map(|e| e.to_string()).collect();
        panic!("{}", m.join(""))
    });
    let first = c.base["controllers"]
        .as_array()
        .and_then(|a| a.first())
        .cloned()
        .expect("the base scenario has controllers");
    c.base
        .insert("controllers".into(), toml::Value::Array(vec![first]));
    c.controllers.truncate(1);
    // What is measured: the settings the target is stated for.
    assert_eq!(c.controllers, ["NTSTW"]);
    assert_eq!(c.file.runs, 1000);
    assert_eq!(c.base["duration"].as_float(), Some(60.0));
    assert_eq!(c.base["timing"]["control_period"].as_float(), Some(0.01));
    let records = c.run_cases(0..CASES, &|| {});
    assert_eq!(records.len(), CASES);
    for r in &records {
        assert_eq!(
            r.status,
            uam_sim::campaign::CaseStatus::Completed,
            "case {}: {}",
            r.run,
            r.reason
        );
    }
    c
}

fn bench_campaign(c: &mut Criterion) {
    let campaign = paper_robustness_one_controller();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a thread pool");
    let mut g = c.benchmark_group("paper_robustness_8_cases_ntstw");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(8))
        .throughput(Throughput::Elements(CASES as u64));
    let threads = rayon::current_num_threads();
    g.bench_function(format!("run_cases_{threads}_threads"), |b| {
        b.iter(|| black_box(campaign.run_cases(black_box(0..CASES), &|| {})).len())
    });
    g.bench_function("run_cases_1_thread", |b| {
        b.iter(|| one.install(|| black_box(campaign.run_cases(black_box(0..CASES), &|| {})).len()))
    });
    g.finish();
}

fn bench_paper_free_batch(c: &mut Criterion) {
    use rayon::prelude::*;
    use uam_config::ScenarioFile;
    const RUNS: usize = 16;
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-free.toml");
    let sc = ScenarioFile::load(&path).unwrap_or_else(|es| {
        let m: Vec<String> = es.iter().map(|e| e.to_string()).collect();
        panic!("{}", m.join(""))
    });
    assert_eq!(sc.duration(), 60.0);
    assert!(sc
        .run_controller(0)
        .expect("the scenario runs")
        .result
        .status
        .is_completed());
    let mut g = c.benchmark_group("paper_free_16_runs_ntstw");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(10))
        .throughput(Throughput::Elements(RUNS as u64));
    let threads = rayon::current_num_threads();
    g.bench_function(format!("{threads}_threads"), |b| {
        b.iter(|| {
            (0..RUNS)
                .into_par_iter()
                .map(|_| {
                    black_box(sc.run_controller(0).expect("the scenario runs"))
                        .result
                        .steps
                })
                .sum::<u64>()
        })
    });
    g.finish();
}

criterion_group!(benches, bench_campaign, bench_paper_free_batch);
criterion_main!(benches);
