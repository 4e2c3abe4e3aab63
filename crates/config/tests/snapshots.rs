//! Regression snapshots of the metrics of the three paper scenarios.
//!
//! Each test runs one shipped scenario (`scenarios/paper-*.toml`) for its full 60 s through
//! [`Scenario::load`] and [`Scenario::run_all`], takes a fixed list of metrics per controller
//! (see [`snapshot_of`]), rounds them to 4 significant digits, and compares them with the
//! committed file `crates/config/tests/snapshots/<scenario>.txt`, one `controller / metric =
//! value` line each. Run in release mode (about a second per scenario).
//!
//! A value matches its snapshot when it is within one unit of the snapshot's 4th significant
//! digit (so a value sitting on a rounding boundary does not flip the test); strings (status,
//! reason) and `null` (a window the run never reached) must match exactly. A mismatch fails
//! with every differing metric: its name, the old and the new value.
//!
//! **Updating.** When results change on purpose, rerun with `UAM_UPDATE_SNAPSHOTS=1`:
//!
//! ```text
//! UAM_UPDATE_SNAPSHOTS=1 cargo test --release -p uam-config --test snapshots
//! ```
//!
//! which rewrites the files instead of comparing; review and commit the diff with the reason
//! of the change. Never regenerate to silence a failure you cannot explain.

mod common;

use common::snapshot::{compare, parse, reason_word, render, ControllerSnapshot, Value};
use std::path::{Path, PathBuf};
use uam_config::ScenarioFile;
use uam_control::LawKind;
use uam_sim::metrics::Metrics;
use uam_sim::run::RunStatus;
use uam_sim::scenario::ControllerRun;

const CHANNELS: [&str; 8] = ["x", "y", "z", "phi", "theta", "psi", "eta1", "eta2"];
const ROTORS: [&str; 4] = ["u1", "u2", "u3", "u4"];

/// The metrics pinned for one run: each with its rounded value and, for numbers, the raw one
/// (for the diff).
fn snapshot_of(run: &ControllerRun) -> ControllerSnapshot {
    let m: &Metrics = &run.metrics;
    let mut out: ControllerSnapshot = Vec::new();
    let mut num = |name: &str, v: Option<f64>| out.push((name.to_string(), Value::opt(v), v));
    let win = |w: &str, ch: &str| m.windows.get(w).and_then(|w| w.get(ch)).copied();
    // How the run ended.
    let (status, t, reason) = match m.status {
        RunStatus::Completed => ("completed".to_string(), None, None),
        RunStatus::Diverged { t, why } => {
            let reason = reason_word(&why);
            ("diverged".to_string(), Some(t), Some(reason))
        }
    };
    num("duration", Some(m.duration));
    num("status.t", t);
    // Errors.
    num(
        "position.rmse.full",
        win("full", "position").map(|e| e.rmse),
    );
    for ch in CHANNELS {
        num(&format!("{ch}.rmse.full"), win("full", ch).map(|e| e.rmse));
    }
    num(
        "position.max_abs.transition",
        win("transition", "position").map(|e| e.max_abs),
    );
    num(
        "position.rmse.payload",
        win("payload", "position").map(|e| e.rmse),
    );
    let joints = |w: &str| {
        win(w, "eta1")
            .zip(win(w, "eta2"))
            .map(|(a, b)| ((a.rmse * a.rmse + b.rmse * b.rmse) / 2.0).sqrt())
    };
    num("joints.rmse.full", joints("full"));
    num("joints.rmse.payload", joints("payload"));
    // Chattering and limits.
    for u in ROTORS {
        let c = m.chattering.get(u);
        num(
            &format!("{u}.total_variation_per_s"),
            c.map(|c| c.total_variation_per_s),
        );
        num(&format!("{u}.hf_power_share"), c.map(|c| c.hf_power_share));
    }
    num("time_at_limit", Some(m.time_at_limit));
    // Final adapted gains (ANTSTW only: NTSTW's are its constant gains).
    if run
        .config
        .as_ref()
        .is_some_and(|c| c.law == LawKind::Antstw)
    {
        for (i, ch) in CHANNELS.iter().enumerate() {
            num(&format!("final_beta.{ch}"), m.final_beta.get(i).copied());
        }
        for (i, ch) in CHANNELS.iter().enumerate() {
            num(&format!("final_alpha.{ch}"), m.final_alpha.get(i).copied());
        }
    }
    out.insert(0, ("status".into(), Value::Text(status), None));
    if let Some(r) = reason {
        out.insert(1, ("status.reason".into(), Value::Text(r), None));
    }
    out
}

fn snapshot_path(scenario: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/snapshots")
        .join(format!("{scenario}.txt"))
}

fn check_scenario(scenario: &str) {
    let path = uam_test_support::repo::path(format!("scenarios/{scenario}.toml"));
    let sc = ScenarioFile::load(&path).unwrap_or_else(|es| {
        let m: Vec<String> = es.iter().map(|e| e.to_string()).collect();
        panic!("{}", m.join(""))
    });
    assert_eq!(
        sc.duration(),
        60.0,
        "{scenario}: snapshots are of full runs"
    );
    let runs: Vec<(String, ControllerSnapshot)> = sc
        .run_all()
        .expect("the scenario runs")
        .iter()
        .map(|r| (r.name.clone(), snapshot_of(r)))
        .collect();
    compare(scenario, &runs, &snapshot_path(scenario));
}

#[test]
fn paper_free_metrics_match_snapshot() {
    check_scenario("paper-free");
}

#[test]
fn paper_payload_metrics_match_snapshot() {
    check_scenario("paper-payload");
}

#[test]
fn paper_printed_metrics_match_snapshot() {
    check_scenario("paper-printed");
}

/// The comparison itself: a change in the 4th digit fails, rounding does not.
#[test]
fn snapshot_comparison_tolerates_rounding_only() {
    let old = Value::Num(6.130e-2);
    assert!(old.matches(&Value::Num(0.061304)));
    assert!(old.matches(&Value::Num(0.061296)));
    assert!(old.matches(&Value::Num(0.061309))); // the next rounding up, one unit away
    assert!(!old.matches(&Value::Num(0.061312)));
    assert!(!old.matches(&Value::Num(0.06139)));
    assert!(!old.matches(&Value::Num(0.0612)));
    assert!(Value::Num(0.0).matches(&Value::Num(5e-13)));
    assert!(!Value::Num(0.0).matches(&Value::Num(1e-9)));
    assert!(!Value::Text("completed".into()).matches(&Value::Text("diverged".into())));
    assert!(!Value::Null.matches(&Value::Num(1.0)));
    // Round trip of the file format.
    let runs = vec![(
        "NTSTW (printed)".to_string(),
        vec![
            ("status".to_string(), Value::Text("diverged".into()), None),
            ("a.b".to_string(), Value::num(0.0613046), Some(0.0613046)),
            ("c".to_string(), Value::Null, None),
        ],
    )];
    let parsed = parse(&render("x", &runs)).expect("parses");
    assert_eq!(
        parsed,
        vec![
            (
                ("NTSTW (printed)".into(), "status".into()),
                Value::Text("diverged".into())
            ),
            (
                ("NTSTW (printed)".into(), "a.b".into()),
                Value::Num(6.130e-2)
            ),
            (("NTSTW (printed)".into(), "c".into()), Value::Null),
        ]
    );
}
