//! Bad input through the real binary: one bad file per rule, each must end with
//! exit code 2, a message naming the file, the line and column (`file:LINE:COL`) and the
//! field, and no output written.
//!
//! Every bad file is a copy of a shipped file with one edit: `scenarios/paper-free.toml`
//! (its `plant_params` made absolute), `params/default.toml` (named by an otherwise valid
//! scenario) or a small valid inputs CSV (`uam replay`).
// Tests are exempt from the workspace's 80-line rule: a test reads as one sequence of steps.
#![allow(clippy::too_many_lines)]

mod support;

use std::path::Path;
use support::{line_of, stderr, uam_fails, uam_in, uam_ok};
use uam_test_support::repo;

/// `text` with `from` replaced (once) by `to`; `from` must be there.
fn rep(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "edit of a missing text {from:?}");
    text.replacen(from, to, 1)
}

/// `text` with `insert` (whole lines) after the first line that starts with `line`.
fn after(text: &str, line: &str, insert: &str) -> String {
    let mut out = String::new();
    let mut done = false;
    for l in text.lines() {
        out.push_str(l);
        out.push('\n');
        if !done && l.starts_with(line) {
            out.push_str(insert);
            out.push('\n');
            done = true;
        }
    }
    assert!(done, "no line starting with {line:?}");
    out
}

/// The valid inputs CSV the CSV cases edit: hover thrusts for one second.
const INPUTS: &str = "t,u1,u2,u3,u4,tau1,tau2\n\
                      0,5.1,5.1,5.1,5.1,0,0\n\
                      0.5,5.1,5.1,5.1,5.1,0,0\n\
                      1.0,5.1,5.1,5.1,5.1,0,0\n";

#[derive(Clone, Copy, PartialEq, Debug)]
enum Target {
    /// An edit of `scenarios/paper-free.toml` (`uam run bad.toml`).
    Scenario,
    /// An edit of `params/default.toml`, named by the scenario's `plant_params`.
    Params,
    /// An edit of the inputs CSV (`uam replay --inputs bad.csv`).
    Csv,
}

struct Case {
    /// The rule broken.
    rule: &'static str,
    target: Target,
    edit: fn(&str) -> String,
    /// What the message must name: the field's dotted path (TOML) or its column (CSV);
    /// empty for a syntax error, which has no field.
    field: &'static str,
    /// A text on the offending line of the bad file (its first line containing it); `None`
    /// for a problem of the file as a whole.
    marker: Option<&'static str>,
}

fn cases() -> Vec<Case> {
    use Target::*;
    let c = |rule, target, edit, field, marker| Case {
        rule,
        target,
        edit,
        field,
        marker,
    };
    vec![
        // ---- scenario rules
        c(
            "duration > 0",
            Scenario,
            |t| rep(t, "duration = 60.0", "duration = -5.0"),
            "`duration`",
            Some("duration = -5.0"),
        ),
        c(
            "duration is a number (serde type error)",
            Scenario,
            |t| rep(t, "duration = 60.0", "duration = \"long\""),
            "`duration`",
            Some("duration = \"long\""),
        ),
        c(
            "duration fits in memory",
            Scenario,
            |t| rep(t, "duration = 60.0", "duration = 1e9"),
            "`duration`",
            Some("duration = 1e9"),
        ),
        c(
            "unknown top-level key",
            Scenario,
            |t| after(t, "duration =", "durration = 60.0"),
            "`durration`",
            Some("durration"),
        ),
        c(
            "unknown key in [timing]",
            Scenario,
            |t| after(t, "[timing]", "control_periode = 0.01"),
            "`timing.control_periode`",
            Some("control_periode"),
        ),
        c(
            "T_s a positive whole multiple of the integrator step",
            Scenario,
            |t| rep(t, "control_period = 0.01", "control_period = 0.0125"),
            "`timing.control_period`",
            Some("control_period = 0.0125"),
        ),
        c(
            "T_s > 0",
            Scenario,
            |t| rep(t, "control_period = 0.01", "control_period = 0.0"),
            "`timing.control_period`",
            Some("control_period = 0.0"),
        ),
        c(
            "integrator step > 0",
            Scenario,
            |t| rep(t, "step = 0.001", "step = 0.0"),
            "`timing.integrator.step`",
            Some("step = 0.0"),
        ),
        c(
            "unknown integrator (serde unknown variant)",
            Scenario,
            |t| rep(t, "kind = \"rk4\"", "kind = \"euler\""),
            "`timing.integrator.kind`",
            Some("\"euler\""),
        ),
        c(
            "payload event inside the run",
            Scenario,
            |t| {
                after(
                    t,
                    "integrator =",
                    "\n[[events]]\nkind = \"payload\"\ntime = 75.0\nmass = 0.1",
                )
            },
            "`events[0].time`",
            Some("time = 75.0"),
        ),
        c(
            "payload mass > 0",
            Scenario,
            |t| {
                after(
                    t,
                    "integrator =",
                    "\n[[events]]\nkind = \"payload\"\ntime = 50.0\nmass = -0.1",
                )
            },
            "`events[0].mass`",
            Some("mass = -0.1"),
        ),
        c(
            "impulse inside the run",
            Scenario,
            |t| {
                after(
                    t,
                    "integrator =",
                    "\n[[effects.wind]]\nkind = \"impulse\"\ntime = 99.0\nimpulse = [1.0, 0.0, 0.0]",
                )
            },
            "`effects.wind[0].time`",
            Some("time = 99.0"),
        ),
        c(
            "metric window inside the run",
            Scenario,
            |t| rep(t, "end = 60.0", "end = 80.0"),
            "`metrics.windows[1]`",
            Some("end = 80.0"),
        ),
        c(
            "initial state of length 8 (serde length error)",
            Scenario,
            |t| after(t, "integrator =", "\n[initial]\nxi = [0.0, 0.0, 1.0]"),
            "`initial.xi`",
            Some("xi = [0.0, 0.0, 1.0]"),
        ),
        c(
            "unknown reference kind",
            Scenario,
            |t| rep(t, "kind = \"paper\"", "kind = \"spiral\""),
            "`reference.kind`",
            Some("\"spiral\""),
        ),
        c(
            "attitude limit in (0, pi/2)",
            Scenario,
            |t| after(t, "integrator =", "\n[limits]\nmax_attitude = 2.0"),
            "`limits.max_attitude`",
            Some("max_attitude = 2.0"),
        ),
        c(
            "jitter below the control period",
            Scenario,
            |t| after(t, "integrator =", "\n[effects]\njitter = 0.02"),
            "`effects.jitter`",
            Some("jitter = 0.02"),
        ),
        c(
            "expect_diverged names a controller",
            Scenario,
            |t| after(t, "duration =", "expect_diverged = [\"PID\"]"),
            "`expect_diverged[0]`",
            Some("expect_diverged"),
        ),
        c(
            "controller names unique",
            Scenario,
            |t| rep(t, "name = \"ANTSTW\"", "name = \"NTSTW\""),
            "`controllers[1].name`",
            Some("name = \"NTSTW\"\nlaw = \"antstw\""),
        ),
        c(
            "scenario name without path separators",
            Scenario,
            |t| rep(t, "name = \"paper-free\"", "name = \"../elsewhere\""),
            "`name`",
            Some("name = \"../elsewhere\""),
        ),
        c(
            "plant_params file exists (error at the scenario's key)",
            Scenario,
            |t| {
                let from = t
                    .lines()
                    .find(|l| l.starts_with("plant_params"))
                    .unwrap()
                    .to_string();
                rep(t, &from, "plant_params = \"no-such-params.toml\"")
            },
            "`plant_params`",
            Some("plant_params"),
        ),
        c(
            "a controller's nominal_params file exists",
            Scenario,
            |t| {
                rep(
                    t,
                    "law = \"ntstw\"",
                    "law = \"ntstw\"\nnominal_params = \"missing-nominal.toml\"",
                )
            },
            "`controllers[0].nominal_params`",
            Some("missing-nominal.toml"),
        ),
        c(
            "TOML syntax",
            Scenario,
            |t| rep(t, "duration = 60.0", "duration = = 60.0"),
            "",
            Some("duration = = 60.0"),
        ),
        // ---- controller rules
        c(
            "p odd positive",
            Scenario,
            |t| rep(t, "law = \"ntstw\"", "law = \"ntstw\"\np = 10"),
            "`controllers[0].p`",
            Some("p = 10"),
        ),
        c(
            "rho = p/q in (1, 2)",
            Scenario,
            |t| rep(t, "law = \"ntstw\"", "law = \"ntstw\"\np = 9\nq = 3"),
            "`controllers[0].q`",
            Some("q = 3"),
        ),
        c(
            "q integers (serde untagged error)",
            Scenario,
            |t| {
                rep(
                    t,
                    "law = \"ntstw\"",
                    "law = \"ntstw\"\nq = [9.5, 9, 9, 9, 9, 9, 9, 9]",
                )
            },
            "`controllers[0].q`",
            Some("q = [9.5"),
        ),
        c(
            "w > 0",
            Scenario,
            |t| rep(t, "law = \"ntstw\"", "law = \"ntstw\"\nw = 0.0"),
            "`controllers[0].w`",
            Some("w = 0.0"),
        ),
        c(
            "per-channel gains: one or 8 values",
            Scenario,
            |t| rep(t, "law = \"ntstw\"", "law = \"ntstw\"\nalpha = [1.0, 2.0]"),
            "`controllers[0].alpha`",
            Some("alpha = [1.0, 2.0]"),
        ),
        c(
            "beta > 0 on every channel",
            Scenario,
            |t| {
                rep(
                    t,
                    "law = \"antstw\"",
                    "law = \"antstw\"\nbeta = [1.0, 1.0, 1.0, 1.0, -1.0, 1.0, 1.0, 1.0]",
                )
            },
            "`controllers[1].beta[4]`",
            Some("beta = ["),
        ),
        c(
            "PD gains > 0",
            Scenario,
            |t| rep(t, "law = \"ntstw\"", "law = \"pd\"\nkp = -1.0"),
            "`controllers[0].kp`",
            Some("kp = -1.0"),
        ),
        c(
            "gains only for the law that uses them",
            Scenario,
            |t| rep(t, "law = \"ntstw\"", "law = \"ntstw\"\nkd = 2.0"),
            "`controllers[0].kd`",
            Some("kd = 2.0"),
        ),
        c(
            "tilt limit in (0, pi/2)",
            Scenario,
            |t| rep(t, "law = \"ntstw\"", "law = \"ntstw\"\ntilt_limit = 3.0"),
            "`controllers[0].tilt_limit`",
            Some("tilt_limit = 3.0"),
        ),
        c(
            "unknown law",
            Scenario,
            |t| rep(t, "law = \"antstw\"", "law = \"pid\""),
            "`controllers[1].law`",
            Some("law = \"pid\""),
        ),
        c(
            "unknown key in a controller",
            Scenario,
            |t| rep(t, "law = \"ntstw\"", "law = \"ntstw\"\ngain = \"swapped\""),
            "`controllers[0].gain`",
            Some("gain = \"swapped\""),
        ),
        // ---- parameter rules (params.toml, named by the scenario)
        c(
            "base mass > 0",
            Params,
            |t| rep(t, "mass = 2.0", "mass = 0.0"),
            "`base.mass`",
            Some("mass = 0.0"),
        ),
        c(
            "link length > 0",
            Params,
            |t| rep(t, "length = 0.15", "length = -0.15"),
            "`arm.link1.length`",
            Some("length = -0.15"),
        ),
        c(
            "centre of mass on the link",
            Params,
            |t| rep(t, "com = 0.025", "com = 0.5"),
            "`arm.link2.com`",
            Some("com = 0.5"),
        ),
        c(
            "inertia symmetric",
            Params,
            |t| rep(t, "[[0.0124, 0.0, 0.0]", "[[0.0124, 0.001, 0.0]"),
            "`base.inertia`",
            Some("[[0.0124, 0.001, 0.0]"),
        ),
        c(
            "inertia positive definite",
            Params,
            |t| rep(t, "[0.0, 0.0, 0.0248]", "[0.0, 0.0, -0.0248]"),
            "`base.inertia`",
            Some("-0.0248"),
        ),
        c(
            "principal moments obey the triangle inequality",
            Params,
            |t| {
                rep(
                    t,
                    "[0.0, 0.0, 1e-6]]\n\n[rotors]",
                    "[0.0, 0.0, 1e-3]]\n\n[rotors]",
                )
            },
            "`arm.link2.inertia`",
            Some("[0.0, 0.0, 1e-3]]"),
        ),
        c(
            "inertia 3x3 (serde length error)",
            Params,
            |t| rep(t, "[[0.0124, 0.0, 0.0]", "[[0.0124, 0.0]"),
            "`base.inertia[0]`",
            Some("[[0.0124, 0.0]"),
        ),
        c(
            "thrust_max > thrust_min",
            Params,
            |t| rep(t, "thrust_max = 10.0", "thrust_max = 0.0"),
            "`rotors.thrust_max`",
            Some("thrust_max = 0.0"),
        ),
        c(
            "rotor arm length > 0",
            Params,
            |t| rep(t, "arm_length = 0.21", "arm_length = -0.21"),
            "`rotors.arm_length`",
            Some("arm_length = -0.21"),
        ),
        c(
            "torque limits: 2 values",
            Params,
            |t| rep(t, "torque_limit = [1.0, 1.0]", "torque_limit = [1.0]"),
            "`joints.torque_limit`",
            Some("torque_limit = [1.0]"),
        ),
        c(
            "unknown key in [base]",
            Params,
            |t| after(t, "[base]", "masss = 2.0"),
            "`base.masss`",
            Some("masss"),
        ),
        c(
            "gravity is a number",
            Params,
            |t| rep(t, "gravity = 9.81", "gravity = \"earth\""),
            "`gravity`",
            Some("gravity = \"earth\""),
        ),
        // ---- inputs CSV rules (uam replay)
        c(
            "header has every column",
            Csv,
            |t| {
                t.lines()
                    .map(|l| l.rsplit_once(',').unwrap().0.to_string() + "\n")
                    .collect()
            },
            "column `tau2`",
            Some("t,u1,u2,u3,u4,tau1\n"),
        ),
        c(
            "no unknown column",
            Csv,
            |t| rep(t, "tau1,tau2", "tau1,tau3"),
            "column `tau3`",
            Some("tau3"),
        ),
        c(
            "values are numbers",
            Csv,
            |t| rep(t, "0.5,5.1,5.1", "0.5,5.1,five"),
            "column `u2`",
            Some("five"),
        ),
        c(
            "values are finite",
            Csv,
            |t| rep(t, "1.0,5.1,5.1,5.1,5.1,0,0", "1.0,5.1,5.1,5.1,5.1,0,inf"),
            "column `tau2`",
            Some("inf"),
        ),
        c(
            "first row at t = 0",
            Csv,
            |t| rep(t, "\n0,5.1", "\n0.1,5.1"),
            "column `t`",
            Some("0.1,5.1"),
        ),
        c(
            "times increase strictly",
            Csv,
            |t| rep(t, "1.0,5.1", "0.25,5.1"),
            "column `t`",
            Some("0.25,5.1"),
        ),
        c(
            "rows as wide as the header",
            Csv,
            |t| rep(t, "0.5,5.1,5.1,5.1,5.1,0,0", "0.5,5.1,5.1,5.1,5.1,0"),
            "row has 6 fields",
            Some("0.5,5.1,5.1,5.1,5.1,0\n"),
        ),
        c("file not empty", Csv, |_| String::new(), "empty", None),
    ]
}

/// Whether `msg` holds `name:line:COL:` for some column number COL >= 1.
fn has_position(msg: &str, name: &str, line: usize) -> bool {
    let key = format!("{name}:{line}:");
    msg.match_indices(&key).any(|(i, _)| {
        let rest = &msg[i + key.len()..];
        let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
        !digits.is_empty()
            && digits.parse::<usize>().is_ok_and(|c| c >= 1)
            && rest[digits.len()..].starts_with(':')
    })
}

/// The scenario text with `plant_params` pointing at `params` (absolute).
fn scenario_text(params: &Path) -> String {
    let text = support::read_text(&repo::path("scenarios/paper-free.toml"));
    rep(
        &text,
        "plant_params = \"../params/default.toml\"",
        &format!("plant_params = {:?}", params.display().to_string()),
    )
}

/// The scenario text with `plant_params` pointing at the shipped `params/default.toml`.
fn good_scenario() -> String {
    scenario_text(&repo::path("params/default.toml"))
}

#[test]
fn the_unedited_files_are_good() {
    // The harness itself: the base files pass, so each case fails by its own edit only.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("good.toml"), good_scenario()).unwrap();
    std::fs::write(dir.path().join("in.csv"), INPUTS).unwrap();
    uam_ok(
        dir.path(),
        &["run", "good.toml", "--out", "out", "--duration", "0.05"],
    );
    uam_ok(
        dir.path(),
        &["replay", "--inputs", "in.csv", "--out", "states.csv"],
    );
}

#[test]
fn every_bad_file_is_refused_with_file_line_column_and_field() {
    let cases = cases();
    assert!(cases.len() >= 25);
    let default_params = support::read_text(&repo::path("params/default.toml"));
    let mut failures = Vec::new();
    for case in &cases {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let (bad_name, bad_text, args): (&str, String, Vec<&str>) = match case.target {
            Target::Scenario => (
                "bad.toml",
                (case.edit)(&good_scenario()),
                vec!["run", "bad.toml", "--out", "out"],
            ),
            Target::Params => {
                std::fs::write(
                    d.join("scenario.toml"),
                    scenario_text(&d.join("params.toml")),
                )
                .unwrap();
                (
                    "params.toml",
                    (case.edit)(&default_params),
                    vec!["run", "scenario.toml", "--out", "out"],
                )
            }
            Target::Csv => (
                "bad.csv",
                (case.edit)(INPUTS),
                vec!["replay", "--inputs", "bad.csv", "--out", "out/states.csv"],
            ),
        };
        std::fs::write(d.join(bad_name), &bad_text).unwrap();
        if case.target == Target::Csv {
            // The replay's output folder exists: only the file must not appear.
            std::fs::create_dir(d.join("out")).unwrap();
        }
        let out = uam_in(d, &args);
        let msg = stderr(&out);
        if std::env::var_os("UAM_SHOW_MESSAGES").is_some() {
            // `UAM_SHOW_MESSAGES=1 cargo test --test bad_input -- --nocapture` to read them.
            eprintln!("[{}]\n{msg}", case.rule);
        }
        let mut why = Vec::new();
        if out.status.code() != Some(2) {
            why.push(format!("exit code {:?}, not 2", out.status.code()));
        }
        if !msg.contains(bad_name) {
            why.push(format!("the message does not name {bad_name}"));
        }
        if !msg.contains(case.field) {
            why.push(format!("the message does not name {}", case.field));
        }
        if let Some(marker) = case.marker {
            let line = line_of(&bad_text, marker);
            if !has_position(&msg, bad_name, line) {
                why.push(format!("no `{bad_name}:{line}:COL:` in the message"));
            }
        }
        let written = support::files_under(&d.join("out"));
        if !written.is_empty() {
            why.push(format!("output written for bad input: {written:?}"));
        }
        if !why.is_empty() {
            failures.push(format!(
                "[{}] {}:\n    {}\n  stderr:\n{msg}",
                case.rule,
                why.join("; "),
                bad_text
                    .lines()
                    .filter(|l| case
                        .marker
                        .is_some_and(|m| l.contains(m.lines().next().unwrap())))
                    .collect::<Vec<_>>()
                    .join(" | ")
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

#[test]
fn several_problems_of_one_file_are_reported_together() {
    let dir = tempfile::tempdir().unwrap();
    let mut text = good_scenario();
    text = rep(&text, "duration = 60.0", "duration = -1.0");
    text = rep(&text, "law = \"ntstw\"", "law = \"ntstw\"\np = 4");
    text = rep(&text, "law = \"antstw\"", "law = \"antstw\"\nw = -2.0");
    text = rep(
        &text,
        "settling_band_position = 0.02",
        "settling_band_position = 0.0",
    );
    std::fs::write(dir.path().join("bad.toml"), &text).unwrap();
    let msg = uam_fails(dir.path(), &["run", "bad.toml", "--out", "out"], 2);
    for (field, marker) in [
        ("`duration`", "duration = -1.0"),
        ("`controllers[0].p`", "p = 4"),
        ("`controllers[1].w`", "w = -2.0"),
        (
            "`metrics.settling_band_position`",
            "settling_band_position = 0.0",
        ),
    ] {
        assert!(msg.contains(field), "{field} missing from:\n{msg}");
        assert!(
            has_position(&msg, "bad.toml", line_of(&text, marker)),
            "line of {marker:?} missing from:\n{msg}"
        );
    }
    // In file order.
    let a = msg.find("`duration`").unwrap();
    let b = msg.find("`controllers[0].p`").unwrap();
    let c = msg.find("`controllers[1].w`").unwrap();
    assert!(a < b && b < c, "{msg}");
    assert!(!dir.path().join("out").exists());
}

#[test]
fn every_file_is_checked_before_anything_runs() {
    // A good scenario beside a bad one: nothing runs, nothing is written.
    let dir = tempfile::tempdir().unwrap();
    let good = good_scenario();
    std::fs::write(dir.path().join("good.toml"), &good).unwrap();
    let bad = rep(&good, "name = \"paper-free\"", "name = \"other\"");
    let bad = rep(&bad, "step = 0.001", "step = -1.0");
    std::fs::write(dir.path().join("bad.toml"), &bad).unwrap();
    let msg = uam_fails(
        dir.path(),
        &["run", "good.toml", "bad.toml", "--out", "out"],
        2,
    );
    assert!(msg.contains("`timing.integrator.step`"), "{msg}");
    assert!(!dir.path().join("out").exists());
}

#[test]
fn two_scenarios_with_one_name_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let good = good_scenario();
    std::fs::write(dir.path().join("a.toml"), &good).unwrap();
    std::fs::write(dir.path().join("b.toml"), &good).unwrap();
    let msg = uam_fails(dir.path(), &["run", "a.toml", "b.toml", "--out", "out"], 2);
    let line = line_of(&good, "name = \"paper-free\"");
    assert!(has_position(&msg, "b.toml", line), "{msg}");
    assert!(msg.contains("`name`") && msg.contains("a.toml"), "{msg}");
    assert!(!dir.path().join("out").exists());
}

#[test]
fn missing_files_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let msg = uam_fails(dir.path(), &["run", "nope.toml", "--out", "out"], 2);
    assert!(
        msg.contains("nope.toml") && msg.contains("does not exist"),
        "{msg}"
    );
    let msg = uam_fails(
        dir.path(),
        &["replay", "--inputs", "nope.csv", "--out", "states.csv"],
        2,
    );
    assert!(
        msg.contains("nope.csv") && msg.contains("does not exist"),
        "{msg}"
    );
    assert!(!dir.path().join("out").exists() && !dir.path().join("states.csv").exists());
}

#[test]
fn a_bad_duration_override_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), good_scenario()).unwrap();
    for d in ["-1", "nan", "1e12"] {
        let arg = format!("--duration={d}");
        let msg = uam_fails(dir.path(), &["run", "s.toml", "--out", "out", &arg], 2);
        assert!(msg.contains("duration"), "{msg}");
        assert!(!dir.path().join("out").exists(), "--duration {d}");
    }
}
