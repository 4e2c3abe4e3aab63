//! Regression snapshots of the metrics of the shipped robot scenarios
//! (`scenarios/hextilt-arm5-reach.toml`, `hex-arm5-parallel-reach.toml`,
//! `quad-arm3-reach.toml`, and `hextilt-arm5-gusts.toml` with effects), as `snapshots.rs`
//! pins \[P\]'s: each runs for its full 60 s through [`RobotScenarioFile::load`] and
//! [`uam_sim::RobotScenario::run_all`] with the laws of any robot, and a fixed list of
//! metrics per controller (status, the position error per window, every channel's RMSE and
//! largest error by name, the rotors' total variation, the
//! time at a limit) is compared with `crates/config/tests/snapshots/<scenario>.txt`.
//!
//! **Updating.** When results change on purpose:
//!
//! ```text
//! UAM_UPDATE_SNAPSHOTS=1 cargo test --release -p uam-config --test robot_snapshots
//! ```

mod common;

use common::snapshot::{compare, reason_word, ControllerSnapshot, Value};
use std::path::{Path, PathBuf};
use uam_config::RobotScenarioFile;
use uam_sim::run::RunStatus;
use uam_sim::RobotControllerRun;

/// The metrics pinned for one run of a robot scenario.
fn snapshot_of(run: &RobotControllerRun, windows: &[String]) -> ControllerSnapshot {
    let m = &run.metrics;
    let mut out: ControllerSnapshot = Vec::new();
    let (status, t) = match m.status {
        RunStatus::Completed => ("completed".to_string(), None),
        RunStatus::Diverged { t, why } => (format!("diverged ({})", reason_word(&why)), Some(t)),
    };
    out.push(("status".into(), Value::Text(status), None));
    let mut num = |name: String, v: Option<f64>| out.push((name, Value::opt(v), v));
    num("duration".into(), Some(m.duration));
    num("status.t".into(), t);
    let win = |w: &str, ch: &str| m.windows.get(w).and_then(|w| w.get(ch)).copied();
    for w in std::iter::once("full").chain(windows.iter().map(String::as_str)) {
        num(
            format!("position.rmse.{w}"),
            win(w, "position").map(|e| e.rmse),
        );
        num(
            format!("position.max_abs.{w}"),
            win(w, "position").map(|e| e.max_abs),
        );
    }
    for ch in &run.result.trace.channels {
        num(format!("{ch}.rmse.full"), win("full", ch).map(|e| e.rmse));
        num(
            format!("{ch}.max_abs.full"),
            win("full", ch).map(|e| e.max_abs),
        );
    }
    let tv: f64 = (1..=run.result.trace.rotors)
        .filter_map(|k| m.chattering.get(&format!("u{k}")))
        .map(|c| c.total_variation_per_s)
        .sum();
    num("rotors.total_variation_per_s".into(), Some(tv));
    num("time_at_limit".into(), Some(m.time_at_limit));
    out
}

fn snapshot_path(scenario: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/snapshots")
        .join(format!("{scenario}.txt"))
}

fn check_scenario(scenario: &str) {
    let path = uam_test_support::repo::path(format!("scenarios/{scenario}.toml"));
    let sc = RobotScenarioFile::load(&path).unwrap_or_else(|es| {
        let m: Vec<String> = es.iter().map(|e| e.to_string()).collect();
        panic!("{}", m.join(""))
    });
    assert_eq!(
        sc.duration(),
        60.0,
        "{scenario}: snapshots are of full runs"
    );
    let windows: Vec<String> = sc.metrics.windows.iter().map(|w| w.name.clone()).collect();
    let runs: Vec<(String, ControllerSnapshot)> = sc
        .run_all(uam_control::build_robot_controller)
        .expect("the scenario runs")
        .iter()
        .map(|r| (r.name.clone(), snapshot_of(r, &windows)))
        .collect();
    compare(scenario, &runs, &snapshot_path(scenario));
}

#[test]
fn hextilt_arm5_reach_metrics_match_snapshot() {
    check_scenario("hextilt-arm5-reach");
}

#[test]
fn hex_arm5_parallel_reach_metrics_match_snapshot() {
    check_scenario("hex-arm5-parallel-reach");
}

#[test]
fn quad_arm3_reach_metrics_match_snapshot() {
    check_scenario("quad-arm3-reach");
}

#[test]
fn hextilt_arm5_gusts_metrics_match_snapshot() {
    check_scenario("hextilt-arm5-gusts");
}
