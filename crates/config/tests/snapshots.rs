//! Regression snapshots of the metrics of the three paper scenarios.
//!
//! Each test runs one shipped scenario (`scenarios/paper-*.toml`) for its full 60 s through
//! [`Scenario::load`] and [`Scenario::run_all`], takes a fixed list of metrics per controller
//! (see [`snapshot_of`]), rounds them to 4 significant digits, and compares them with the
//! committed file `crates/sim/tests/snapshots/<scenario>.txt`, one `controller / metric =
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
//! UAM_UPDATE_SNAPSHOTS=1 cargo test --release -p uam-sim --test snapshots
//! ```
//!
//! which rewrites the files instead of comparing; review and commit the diff with the reason
//! of the change. Never regenerate to silence a failure you cannot explain.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use uam_config::ScenarioFile;
use uam_control::LawKind;
use uam_sim::metrics::Metrics;
use uam_sim::run::RunStatus;
use uam_sim::scenario::ControllerRun;

/// Environment variable that makes the tests rewrite the snapshot files.
const UPDATE_VAR: &str = "UAM_UPDATE_SNAPSHOTS";

/// One snapshot value.
#[derive(Debug, Clone, PartialEq)]
enum Value {
    /// A number rounded to 4 significant digits.
    Num(f64),
    /// A word (status, reason).
    Text(String),
    /// Not available (a window after the run's end).
    Null,
}

/// Rounds to 4 significant digits (values below 1e-12 in size become 0: rounding noise).
fn round4(v: f64) -> f64 {
    if !v.is_finite() || v.abs() < 1e-12 {
        return if v.is_finite() { 0.0 } else { v };
    }
    format!("{v:.3e}").parse().expect("formatted float parses")
}

impl Value {
    fn num(v: f64) -> Value {
        Value::Num(round4(v))
    }

    fn opt(v: Option<f64>) -> Value {
        v.map_or(Value::Null, Value::num)
    }

    fn render(&self) -> String {
        match self {
            Value::Num(v) if *v == 0.0 => "0".into(),
            Value::Num(v) => format!("{v:.3e}"),
            Value::Text(s) => format!("{s:?}"),
            Value::Null => "null".into(),
        }
    }

    fn parse(s: &str) -> Result<Value, String> {
        let s = s.trim();
        if s == "null" {
            Ok(Value::Null)
        } else if let Some(inner) = s.strip_prefix('"').and_then(|r| r.strip_suffix('"')) {
            Ok(Value::Text(inner.to_string()))
        } else {
            s.parse::<f64>()
                .map(Value::Num)
                .map_err(|e| format!("{s:?}: {e}"))
        }
    }

    /// Whether `new` (unrounded for numbers) agrees with this snapshot value: within one
    /// unit of its 4th significant digit.
    fn matches(&self, new: &Value) -> bool {
        match (self, new) {
            (Value::Num(old), Value::Num(new)) => {
                if old.is_nan() || new.is_nan() {
                    return old.is_nan() && new.is_nan();
                }
                let unit = if *old == 0.0 {
                    1e-12
                } else {
                    10f64.powf(old.abs().log10().floor() - 3.0)
                };
                (old - new).abs() <= unit * (1.0 + 1e-9)
            }
            (a, b) => a == b,
        }
    }
}

/// Metric name -> value for one controller, in a fixed order.
type ControllerSnapshot = Vec<(String, Value, Option<f64>)>;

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

/// The kind of a divergence as a word.
fn reason_word(why: &uam_sim::run::Divergence) -> String {
    use uam_sim::run::Divergence::*;
    match why {
        NonFinite => "non-finite",
        Attitude { .. } => "attitude",
        PositionError { .. } => "position-error",
        StepUnderflow => "step-underflow",
        SingularMassMatrix => "singular-mass-matrix",
    }
    .to_string()
}

fn snapshot_path(scenario: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/snapshots")
        .join(format!("{scenario}.txt"))
}

/// The file's text for a scenario's runs.
fn render(scenario: &str, runs: &[(String, ControllerSnapshot)]) -> String {
    let mut s = format!(
        "# Metrics of scenarios/{scenario}.toml (60 s), 4 significant digits.\n\
         # Written by crates/sim/tests/snapshots.rs with {UPDATE_VAR}=1; do not edit by hand.\n\
         # Lines: <controller> / <metric> = <value>.\n"
    );
    for (name, snap) in runs {
        s.push('\n');
        for (metric, v, _) in snap {
            let _ = writeln!(s, "{name} / {metric} = {}", v.render());
        }
    }
    s
}

/// `((controller, metric), value)` lines of a snapshot file, in file order.
type Entries = Vec<((String, String), Value)>;

/// Parses a snapshot file.
fn parse(text: &str) -> Result<Entries, String> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let err = |m: String| format!("line {}: {m}: {line:?}", i + 1);
        let (key, value) = line
            .rsplit_once(" = ")
            .ok_or_else(|| err("no ` = `".into()))?;
        let (controller, metric) = key
            .rsplit_once(" / ")
            .ok_or_else(|| err("no ` / `".into()))?;
        out.push((
            (controller.to_string(), metric.to_string()),
            Value::parse(value).map_err(err)?,
        ));
    }
    Ok(out)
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
    let file = snapshot_path(scenario);
    if std::env::var(UPDATE_VAR).is_ok_and(|v| v == "1") {
        std::fs::create_dir_all(file.parent().expect("snapshot folder")).expect("mkdir");
        std::fs::write(&file, render(scenario, &runs)).expect("write snapshot");
        println!("{scenario}: snapshot written to {}", file.display());
        return;
    }
    let text = std::fs::read_to_string(&file).unwrap_or_else(|e| {
        panic!(
            "{scenario}: cannot read the snapshot {}: {e}\n\
             Create it with {UPDATE_VAR}=1 cargo test --release -p uam-sim --test snapshots",
            file.display()
        )
    });
    let old = parse(&text).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    let mut old_map: BTreeMap<(String, String), Value> = BTreeMap::new();
    for (k, v) in old {
        assert!(
            old_map.insert(k.clone(), v).is_none(),
            "{}: {k:?} twice",
            file.display()
        );
    }
    let mut diffs = Vec::new();
    let mut seen = Vec::new();
    for (name, snap) in &runs {
        for (metric, rounded, raw) in snap {
            let key = (name.clone(), metric.clone());
            seen.push(key.clone());
            let new_full = raw.map_or(rounded.clone(), Value::Num);
            match old_map.get(&key) {
                None => diffs.push(format!(
                    "  {name} / {metric}: not in the snapshot, new {}",
                    rounded.render()
                )),
                Some(old) if !old.matches(&new_full) => diffs.push(format!(
                    "  {name} / {metric}: old {}, new {}{}",
                    old.render(),
                    rounded.render(),
                    raw.map_or(String::new(), |v| format!(" (unrounded {v:e})"))
                )),
                Some(_) => {}
            }
        }
    }
    for (k, v) in &old_map {
        if !seen.contains(k) {
            diffs.push(format!(
                "  {} / {}: in the snapshot ({}), no longer computed",
                k.0,
                k.1,
                v.render()
            ));
        }
    }
    assert!(
        diffs.is_empty(),
        "{scenario}: {} metric(s) differ from {}:\n{}\n\
         If the change is intended and explained, rerun with {UPDATE_VAR}=1 and commit the new \
         snapshot.",
        diffs.len(),
        file.display(),
        diffs.join("\n")
    );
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
