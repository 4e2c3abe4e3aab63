//! Regression snapshots of metrics, shared by the snapshot tests of \[P\]'s scenarios
//! (`snapshots.rs`) and of the robot scenarios (`robot_snapshots.rs`): values rounded to 4
//! significant digits, one `controller / metric = value` line each, compared within one unit
//! of the 4th digit; rewritten with `UAM_UPDATE_SNAPSHOTS=1`.

#![allow(dead_code)]

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// Environment variable that makes the tests rewrite the snapshot files.
pub const UPDATE_VAR: &str = "UAM_UPDATE_SNAPSHOTS";

/// One snapshot value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A number rounded to 4 significant digits.
    Num(f64),
    /// A word (status, reason).
    Text(String),
    /// Not available (a window after the run's end).
    Null,
}

/// Rounds to 4 significant digits (values below 1e-12 in size become 0: rounding noise).
pub fn round4(v: f64) -> f64 {
    if !v.is_finite() || v.abs() < 1e-12 {
        return if v.is_finite() { 0.0 } else { v };
    }
    format!("{v:.3e}").parse().expect("formatted float parses")
}

impl Value {
    pub fn num(v: f64) -> Value {
        Value::Num(round4(v))
    }

    pub fn opt(v: Option<f64>) -> Value {
        v.map_or(Value::Null, Value::num)
    }

    pub fn render(&self) -> String {
        match self {
            Value::Num(v) if *v == 0.0 => "0".into(),
            Value::Num(v) => format!("{v:.3e}"),
            Value::Text(s) => format!("{s:?}"),
            Value::Null => "null".into(),
        }
    }

    pub fn parse(s: &str) -> Result<Value, String> {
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
    pub fn matches(&self, new: &Value) -> bool {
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
pub type ControllerSnapshot = Vec<(String, Value, Option<f64>)>;

/// The kind of a divergence as a word.
pub fn reason_word(why: &uam_sim::run::Divergence) -> String {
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

/// The file's text for a scenario's runs.
pub fn render(scenario: &str, runs: &[(String, ControllerSnapshot)]) -> String {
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
pub type Entries = Vec<((String, String), Value)>;

/// Parses a snapshot file.
pub fn parse(text: &str) -> Result<Entries, String> {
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

/// Compares the snapshots `runs` of `scenario` with the file `file` (or, with
/// [`UPDATE_VAR`]`=1`, writes it); a mismatch fails with every differing metric.
pub fn compare(scenario: &str, runs: &[(String, ControllerSnapshot)], file: &Path) {
    if std::env::var(UPDATE_VAR).is_ok_and(|v| v == "1") {
        std::fs::create_dir_all(file.parent().expect("snapshot folder")).expect("mkdir");
        std::fs::write(file, render(scenario, runs)).expect("write snapshot");
        println!("{scenario}: snapshot written to {}", file.display());
        return;
    }
    let text = std::fs::read_to_string(file).unwrap_or_else(|e| {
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
    for (name, snap) in runs {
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
