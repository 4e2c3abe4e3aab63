//! The same scenario run twice gives byte-identical result folders: traces,
//! metrics, summary, page, SVG and PNG figures, whatever the number of threads.

mod support;

use std::path::Path;
use support::{assert_same_files, run_ok, uam};
use uam_test_support::repo;

/// Runs `uam run <scenario> --out <out> --duration 2` with `threads` worker threads.
fn run(scenario: &Path, out: &Path, threads: usize) {
    run_ok(
        uam()
            .arg("run")
            .arg(scenario)
            .arg("--out")
            .arg(out)
            .args(["--duration", "2"])
            .env("RAYON_NUM_THREADS", threads.to_string()),
        &format!("uam run {} with {threads} threads", scenario.display()),
    );
}

fn assert_identical(scenario: &Path) {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    run(scenario, &a, 1);
    run(scenario, &b, 4);
    let ta = assert_same_files(&a, &b);
    for ext in ["csv", "json", "md", "html", "svg", "png"] {
        assert!(
            ta.keys().any(|p| p.extension().is_some_and(|e| e == ext)),
            "a .{ext} file is written: {:?}",
            ta.keys().collect::<Vec<_>>()
        );
    }
    for p in ta.keys() {
        assert!(
            !p.to_string_lossy().contains(".tmp-"),
            "temporary file left: {}",
            p.display()
        );
    }
}

#[test]
fn paper_scenario_twice_gives_identical_files() {
    assert_identical(&repo::path("scenarios/paper-free.toml"));
}

#[test]
fn random_effects_are_reproducible_from_the_seed() {
    // Gusts, measurement noise and jitter draw from the scenario's seeded generator: the same
    // seed, the same bytes.
    let dir = tempfile::tempdir().unwrap();
    let params = repo::path("params/default.toml");
    let text = format!(
        r#"name = "seeded"
plant_params = {params:?}
duration = 2.0

[[events]]
kind = "payload"
time = 1.0
mass = 0.025

[effects]
seed = 7
jitter = 0.002
rotor_lag = 0.02
noise = {{ xi_std = [0.001, 0.001, 0.001, 0.0005, 0.0005, 0.0005, 0.001, 0.001] }}

[[effects.wind]]
kind = "gust"
sigma = [0.3, 0.3, 0.1]
correlation_time = 0.5

[[controllers]]
name = "ANTSTW"
law = "antstw"

[[controllers]]
name = "PD"
law = "pd"

[metrics]
windows = [{{ name = "payload", start = 1.0, end = 2.0 }}]
"#
    );
    let path = dir.path().join("seeded.toml");
    std::fs::write(&path, text).unwrap();
    assert_identical(&path);
}
