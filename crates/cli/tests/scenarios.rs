//! Every shipped scenario of \[P\]'s robot (`scenarios/*.toml` that name no robot file) runs through the real `uam` binary, shortened
//! with `--duration`, and every output it writes exists and parses:
//!
//! - exit code 0;
//! - per controller, `trace.csv` (header = [`trace_header`], every row as wide, numbers that
//!   parse, time from 0 strictly increasing, as many rows as the run's length) and
//!   `metrics.json` (scenario, controller, config and the metrics of `scenarios.md`; its full
//!   position RMSE agrees with the one recomputed from `trace.csv`);
//! - per scenario, `summary.md`, a self-contained `index.html` (every image inline as a PNG
//!   data URI, no external resource) and each figure (tracking, errors, zoom, controls,
//!   gains, paths3d) as PNG (signature) and SVG (complete, naming every controller);
//! - the terminal shows, per scenario, the result folder and the comparison table with a row
//!   per controller, and where to open the results.
//!
//! Also: `uam` with no arguments runs the three paper scenarios as `uam run` does (same
//! folders, same metrics), and `uam --help` / `uam run --help` describe the commands.
//!
//! Durations: a scenario runs for [`SHORT`] s, except one that lists `expect_diverged`
//! controllers: shortened before they diverge, `uam run` counts their completing as a failed
//! run (exit 1), so such a scenario runs for [`PAST_DIVERGENCE`] s, past the divergence of
//! the `printed` gains (about 18.5 s).
// Tests are exempt from the workspace's 80-line rule: a test reads as one sequence of steps.
#![allow(clippy::too_many_lines)]

mod support;

use serde_json::Value;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use support::{files_under, read, read_json, read_text, run_ok, uam};
use uam_config::robot_scenario::names_robot;
use uam_config::ScenarioFile;
use uam_report::scenario::{slug, trace_header, SUMMARY_HEADERS, TERMINAL_HEADERS};
use uam_sim::scenario::Scenario;
use uam_test_support::repo;

/// Duration of a shortened run (s).
const SHORT: f64 = 3.0;
/// Duration of a scenario with expected divergences (s).
const PAST_DIVERGENCE: f64 = 25.0;
/// The figures of a scenario's folder.
const FIGURES: [&str; 6] = ["tracking", "errors", "zoom", "controls", "gains", "paths3d"];
/// The scenarios `uam` runs with no arguments.
const PAPER: [&str; 3] = ["paper-free", "paper-payload", "paper-printed"];

fn load(p: &Path) -> Scenario {
    ScenarioFile::load(p).unwrap_or_else(|es| {
        let m: Vec<String> = es.iter().map(|e| e.to_string()).collect();
        panic!("shipped scenario does not load:\n{}", m.join(""))
    })
}

/// Checks `trace.csv`; returns its rows.
fn check_trace(p: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = read_text(p);
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap_or_else(|| panic!("{}: empty", p.display()))
        .split(',')
        .map(String::from)
        .collect();
    assert_eq!(header, trace_header(), "{}: header", p.display());
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate() {
        let row: Vec<f64> = line
            .split(',')
            .map(|c| {
                c.trim().parse::<f64>().unwrap_or_else(|e| {
                    panic!(
                        "{}: line {}: {c:?} is not a number: {e}",
                        p.display(),
                        i + 2
                    )
                })
            })
            .collect();
        assert_eq!(
            row.len(),
            header.len(),
            "{}: line {} has {} fields, the header {}",
            p.display(),
            i + 2,
            row.len(),
            header.len()
        );
        rows.push(row);
    }
    assert!(!rows.is_empty(), "{}: no rows", p.display());
    assert_eq!(rows[0][0], 0.0, "{}: first time", p.display());
    for w in rows.windows(2) {
        assert!(
            w[1][0] > w[0][0],
            "{}: time not increasing: {} then {}",
            p.display(),
            w[0][0],
            w[1][0]
        );
    }
    (header, rows)
}

fn field<'a>(v: &'a Value, path: &[&str], file: &Path) -> &'a Value {
    let mut cur = v;
    for (i, k) in path.iter().enumerate() {
        cur = cur
            .get(*k)
            .unwrap_or_else(|| panic!("{}: no key {}", file.display(), path[..=i].join(".")));
    }
    cur
}

fn number(v: &Value, path: &[&str], file: &Path) -> f64 {
    let n = field(v, path, file);
    let x = n.as_f64().unwrap_or_else(|| {
        panic!(
            "{}: {} = {n} is not a number",
            file.display(),
            path.join(".")
        )
    });
    assert!(
        x.is_finite(),
        "{}: {} = {x}",
        file.display(),
        path.join(".")
    );
    x
}

const CHANNELS: [&str; 8] = ["x", "y", "z", "phi", "theta", "psi", "eta1", "eta2"];
const INPUTS: [&str; 6] = ["u1", "u2", "u3", "u4", "tau1", "tau2"];

/// Checks `metrics.json`; returns it.
fn check_metrics(p: &Path, scenario: &str, controller: &str) -> Value {
    let v = read_json(p);
    assert_eq!(field(&v, &["scenario"], p), scenario, "{}", p.display());
    assert_eq!(field(&v, &["controller"], p), controller, "{}", p.display());
    assert_eq!(
        field(&v, &["config", "name"], p),
        controller,
        "{}",
        p.display()
    );
    let status = field(&v, &["metrics", "status", "status"], p);
    assert!(
        status == "completed" || status == "diverged",
        "{}: status {status}",
        p.display()
    );
    for k in ["rmse", "iae", "itae", "max_abs"] {
        let x = number(&v, &["metrics", "windows", "full", "position", k], p);
        assert!(x >= 0.0, "{}: position {k} = {x}", p.display());
    }
    for ch in CHANNELS.iter().chain(&["position"]) {
        number(&v, &["metrics", "windows", "full", ch, "rmse"], p);
        let s = field(&v, &["metrics", "settling_time", ch], p);
        assert!(
            s.is_null() || s.as_f64().is_some(),
            "{}: settling_time.{ch} = {s}",
            p.display()
        );
    }
    for u in INPUTS {
        number(&v, &["metrics", "effort", u], p);
        number(
            &v,
            &["metrics", "chattering", u, "total_variation_per_s"],
            p,
        );
        let hf = number(&v, &["metrics", "chattering", u, "hf_power_share"], p);
        assert!(
            (0.0..=1.0).contains(&hf),
            "{}: {u} hf share {hf}",
            p.display()
        );
    }
    number(&v, &["metrics", "time_at_limit"], p);
    for g in ["final_beta", "final_alpha"] {
        let a = field(&v, &["metrics", g], p)
            .as_array()
            .unwrap_or_else(|| panic!("{}: {g} is not a list", p.display()));
        assert_eq!(a.len(), 8, "{}: {g}", p.display());
        assert!(a.iter().all(|x| x.as_f64().is_some_and(f64::is_finite)));
    }
    v
}

fn check_png(p: &Path) {
    let b = read(p);
    assert!(
        b.starts_with(b"\x89PNG\r\n\x1a\n"),
        "{}: not a PNG",
        p.display()
    );
    // IHDR: width and height (big-endian u32 at bytes 16..24) are not zero.
    assert!(
        b.len() > 24 && &b[12..16] == b"IHDR",
        "{}: no IHDR",
        p.display()
    );
    let w = u32::from_be_bytes([b[16], b[17], b[18], b[19]]);
    let h = u32::from_be_bytes([b[20], b[21], b[22], b[23]]);
    assert!(w > 0 && h > 0, "{}: {w} x {h}", p.display());
}

fn check_svg(p: &Path, controllers: &[String]) {
    let s = read_text(p);
    let head = s.trim_start();
    assert!(
        head.starts_with("<svg") || head.starts_with("<?xml"),
        "{}: does not start as SVG: {:?}",
        p.display(),
        &head[..head.len().min(40)]
    );
    assert!(
        s.trim_end().ends_with("</svg>"),
        "{}: incomplete SVG",
        p.display()
    );
    for c in controllers {
        let escaped = c
            .replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;");
        assert!(
            s.contains(c.as_str()) || s.contains(&escaped),
            "{}: does not name controller {c:?}",
            p.display()
        );
    }
}

fn check_html(p: &Path, figures: usize) {
    let s = read_text(p);
    assert!(s.contains("data:image/png;base64,"), "{}", p.display());
    // Every src= is inline, and there is nothing to fetch.
    let srcs: Vec<&str> = s.split("src=\"").skip(1).collect();
    assert_eq!(srcs.len(), figures, "{}: one image per figure", p.display());
    for src in &srcs {
        assert!(
            src.starts_with("data:image/png;base64,iVBORw0KGgo"),
            "{}: image not an inline PNG: {:?}",
            p.display(),
            &src[..src.len().min(40)]
        );
    }
    for bad in ["<link", "href=\"http", "url(http", "<script src", "<iframe"] {
        assert!(
            !s.contains(bad),
            "{}: external resource {bad:?}",
            p.display()
        );
    }
}

/// Checks a scenario's result folder under `out` and the terminal's account of it (which
/// names the folder as `shown`, the `--out` given).
fn check_scenario_outputs(sc: &Scenario, duration: f64, out: &Path, shown: &Path, stdout: &str) {
    let name = &sc.name;
    let dir = out.join(name);
    let controllers: Vec<String> = sc
        .controllers
        .iter()
        .map(|c| c.config.name.clone())
        .collect();
    let ts = sc.control_period();
    let rows_full = (duration / ts).round() as usize + 1;
    // Terminal: the folder, the table's header and a row per controller.
    let banner = format!("== {name} ({})", shown.join(name).display());
    let at = stdout
        .find(&banner)
        .unwrap_or_else(|| panic!("stdout does not show {banner:?}:\n{stdout}"));
    let section = &stdout[at..];
    let section = &section[..section[1..].find("\n== ").map_or(section.len(), |i| i + 1)];
    for h in TERMINAL_HEADERS {
        assert!(
            section.contains(h),
            "{name}: table header {h:?}:\n{section}"
        );
    }
    for l in section.lines().filter(|l| l.starts_with('|')) {
        assert!(
            l.chars().count() <= 100,
            "{name}: a terminal line wider than 100 columns:\n{l}"
        );
    }
    for c in &controllers {
        assert!(
            section.lines().any(|l| l.starts_with(&format!("| {c} "))),
            "{name}: no table row for {c:?}:\n{section}"
        );
    }
    // Per controller.
    for c in &controllers {
        let cdir = dir.join(slug(c));
        let (header, rows) = check_trace(&cdir.join("trace.csv"));
        let m = check_metrics(&cdir.join("metrics.json"), name, c);
        let status = field(&m, &["metrics", "status", "status"], &cdir);
        let expected_diverged = sc.expect_diverged.contains(c);
        if expected_diverged {
            assert_eq!(status, "diverged", "{name}: {c} was expected to diverge");
            assert!(rows.len() < rows_full, "{name}: {c}: {} rows", rows.len());
        } else {
            assert_eq!(status, "completed", "{name}: {c}");
            assert_eq!(rows.len(), rows_full, "{name}: {c}: rows of {duration} s");
            let last = rows[rows.len() - 1][0];
            assert!(
                (last - duration).abs() < 1e-9,
                "{name}: {c}: ends at {last}"
            );
        }
        // metrics.json and trace.csv tell the same story.
        let col = |n: &str| header.iter().position(|h| h == n).expect("column");
        let (ex, ey, ez) = (col("e_x"), col("e_y"), col("e_z"));
        let ms = rows
            .iter()
            .map(|r| r[ex] * r[ex] + r[ey] * r[ey] + r[ez] * r[ez])
            .sum::<f64>()
            / rows.len() as f64;
        let rmse = number(
            &m,
            &["metrics", "windows", "full", "position", "rmse"],
            &cdir,
        );
        assert!(
            (ms.sqrt() - rmse).abs() <= 1e-9 * rmse.max(1e-12),
            "{name}: {c}: position RMSE {rmse} in metrics.json, {} from trace.csv",
            ms.sqrt()
        );
    }
    // Per scenario.
    let summary = read_text(&dir.join("summary.md"));
    for c in &controllers {
        assert!(summary.contains(c.as_str()), "{name}: summary.md lacks {c}");
    }
    for h in SUMMARY_HEADERS {
        let h = h.replace('|', "\\|");
        assert!(
            summary.contains(&h),
            "{name}: summary.md lacks the header {h:?}"
        );
    }
    check_html(&dir.join("index.html"), FIGURES.len());
    for f in FIGURES {
        check_png(&dir.join("figures").join(format!("{f}.png")));
        check_svg(&dir.join("figures").join(format!("{f}.svg")), &controllers);
    }
}

#[test]
fn every_shipped_scenario_runs_shortened_and_writes_every_output() {
    let tmp = tempfile::tempdir().expect("tempdir");
    // [P]'s scenarios (those of robot files: crates/cli/tests/robot_scenarios.rs).
    let files: Vec<PathBuf> = repo::files("scenarios", "toml")
        .into_iter()
        .filter(|p| !names_robot(&read_text(p)))
        .collect();
    let scenarios: Vec<(PathBuf, Scenario)> = files.iter().map(|p| (p.clone(), load(p))).collect();
    for (duration, diverging) in [(SHORT, false), (PAST_DIVERGENCE, true)] {
        let group: Vec<&(PathBuf, Scenario)> = scenarios
            .iter()
            .filter(|(_, s)| s.expect_diverged.is_empty() != diverging)
            .collect();
        if group.is_empty() {
            continue;
        }
        let out = tmp.path().join(format!("out-{duration}"));
        let mut cmd = uam();
        cmd.arg("run")
            .args(group.iter().map(|(p, _)| p))
            .arg("--out")
            .arg(&out)
            .arg("--duration")
            .arg(duration.to_string());
        let what = format!("uam run --duration {duration} ({} scenarios)", group.len());
        let stdout = run_ok(&mut cmd, &what);
        assert!(
            stdout.contains(&format!("Open {}/<scenario>/index.html", out.display())),
            "{what}: stdout does not say where the results are:\n{stdout}"
        );
        for (_, sc) in &group {
            check_scenario_outputs(sc, duration, &out, &out, &stdout);
        }
    }
}

#[test]
fn no_arguments_runs_the_paper_scenarios_like_uam_run() {
    // A working folder with its own copy of scenarios/ and params/ (the binary prefers
    // ./scenarios): `uam` alone, then `uam run`, both full length.
    let tmp = tempfile::tempdir().expect("tempdir");
    for sub in ["scenarios", "params"] {
        let to = tmp.path().join(sub);
        std::fs::create_dir_all(&to).expect("mkdir");
        for e in std::fs::read_dir(repo::path(sub)).expect("read_dir") {
            let p = e.expect("entry").path();
            if p.is_file() {
                std::fs::copy(&p, to.join(p.file_name().expect("name"))).expect("copy");
            }
        }
    }
    let mut bare = uam();
    bare.current_dir(tmp.path());
    let stdout = run_ok(&mut bare, "uam (no arguments)");
    let mut run = uam();
    run.current_dir(tmp.path())
        .args(["run", "--out", "out-run"]);
    let stdout_run = run_ok(&mut run, "uam run --out out-run");
    let (out, out_run) = (tmp.path().join("out"), tmp.path().join("out-run"));
    let names: BTreeSet<String> = std::fs::read_dir(&out)
        .expect("uam wrote ./out")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    let paper: BTreeSet<String> = PAPER.iter().map(|s| s.to_string()).collect();
    assert_eq!(names, paper, "folders written by `uam` in ./out");
    for name in PAPER {
        assert!(stdout_run.contains(&format!("== {name} (out-run/{name})")));
        let (a, b) = (out.join(name), out_run.join(name));
        let (fa, fb) = (files_under(&a), files_under(&b));
        assert_eq!(fa, fb, "{name}: `uam` and `uam run` write different files");
        for f in fa.iter().filter(|f| f.ends_with("metrics.json")) {
            assert_eq!(
                read(&a.join(f)),
                read(&b.join(f)),
                "{name}: {} differs between `uam` and `uam run`",
                f.display()
            );
        }
        let sc = load(&tmp.path().join("scenarios").join(format!("{name}.toml")));
        check_scenario_outputs(&sc, sc.duration(), &out, Path::new("out"), &stdout);
    }
}

#[test]
fn help_describes_the_commands() {
    let mut h = uam();
    h.arg("--help");
    let top = run_ok(&mut h, "uam --help");
    for w in ["run", "replay", "Usage"] {
        assert!(top.contains(w), "uam --help lacks {w:?}:\n{top}");
    }
    let mut h = uam();
    h.args(["run", "--help"]);
    let run = run_ok(&mut h, "uam run --help");
    for w in ["--out", "--duration", "SCENARIOS"] {
        assert!(run.contains(w), "uam run --help lacks {w:?}:\n{run}");
    }
}
