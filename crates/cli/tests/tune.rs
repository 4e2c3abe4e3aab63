//! `uam tune` through the real binary: a small tuning (the PD gains of a hover hold)
//! improves its objective; the same seed gives the same files on 1 and 2 threads; a
//! resumed tuning equals an uninterrupted one; every bad input ends with exit 2 and
//! `file:line:col`; the shipped tune files load and the shipped tuned scenario holds the
//! targets it was tuned for.
// Tests are exempt from the workspace's 80-line rule: a test reads as one sequence of steps.
#![allow(clippy::too_many_lines)]

mod support;

use std::path::Path;
use support::{describe as text, line_of, read_text as read, uam_in};
use uam_config::ScenarioFile;
use uam_test_support::repo;

fn uam(args: &[&str], cwd: &Path) -> std::process::Output {
    uam_in(cwd, args)
}

/// A hover hold at 0.5 m for 4 s under the PD baseline, with its default gains.
const HOVER: &str = r#"name = "hover"
duration = 4.0

[reference]
kind = "setpoint"
position = [0.0, 0.0, 0.5]

[[controllers]]
name = "PD"
law = "pd"

[metrics]
windows = [{ name = "late", start = 2.0, end = 4.0 }]

[outputs]
trace = false
figures = false
html = false
"#;

/// Tunes the PD gains of z against the altitude error and the rotors' activity.
const TUNE: &str = r#"name = "hover-pd"
base = "hover.toml"
controller = "PD"

[[free]]
gain = "kp"
channel = "z"
low = 0.5
high = 60.0

[[free]]
gain = "kd"
channel = "z"
low = 0.5
high = 20.0
scale = "linear"

[[objective]]
metric = "windows.full.z.iae"
weight = 1.0

[[objective]]
metric = ["chattering.u1.total_variation_per_s", "chattering.u2.total_variation_per_s"]
weight = 0.0001

[constraints]
rotor_tv = { max = 100.0 }

[budget]
generations = 6
population = 6
seed = 3
"#;

/// A folder with the hover scenario and the tune file (`tune` edited by the caller).
fn setup(tune: &str) -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("hover.toml"), HOVER).unwrap();
    std::fs::write(d.path().join("tune.toml"), tune).unwrap();
    d
}

/// The z IAE of the hover scenario with the controller of a `[[controllers]]` block.
fn hover_iae(dir: &Path, block: Option<&str>) -> f64 {
    let text = match block {
        None => HOVER.to_string(),
        Some(b) => {
            let head = &HOVER[..HOVER.find("[[controllers]]").unwrap()];
            let tail = &HOVER[HOVER.find("[metrics]").unwrap()..];
            let block: String = b
                .lines()
                .filter(|l| !l.starts_with('#'))
                .collect::<Vec<_>>()
                .join("\n");
            format!("{head}{block}\n\n{tail}")
        }
    };
    let sc = ScenarioFile::from_text(&dir.join("hover.toml"), &text).expect("valid scenario");
    let r = sc.run_controller(0).expect("runs");
    assert!(r.result.status.is_completed());
    r.metrics.windows["full"]["z"].iae
}

#[test]
fn a_small_tuning_improves_its_objective() {
    let d = setup(TUNE);
    let o = uam(&["tune", "tune.toml", "--out", "out", "--quiet"], d.path());
    assert!(o.status.success(), "{}", text(&o));
    let out = d.path().join("out/hover-pd");
    for f in [
        "best.toml",
        "history.csv",
        "checkpoint.json",
        "summary.md",
        "index.html",
        "figures/convergence.png",
        "figures/convergence.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    // best.toml is a [[controllers]] block a scenario takes as it is: the tuned gains,
    // run independently of the tuning, beat PD's default gains on the objective's metric.
    let best = read(&out.join("best.toml"));
    assert!(
        best.contains("[[controllers]]") && best.contains("kp = ["),
        "{best}"
    );
    let before = hover_iae(d.path(), None);
    let after = hover_iae(d.path(), Some(&best));
    assert!(after < 0.7 * before, "z IAE {before} -> {after}");
    // The history: one row per generation, the best so far never rising.
    let hist = read(&out.join("history.csv"));
    let mut lines = hist.lines();
    assert_eq!(
        lines.next().unwrap(),
        "stage,weight,generation,evaluations,best,median,step_size,generation_best"
    );
    let best_col: Vec<f64> = lines
        .map(|l| l.split(',').nth(4).unwrap().parse().unwrap())
        .collect();
    assert_eq!(best_col.len(), 6);
    assert!(best_col.windows(2).all(|w| w[1] <= w[0]), "{best_col:?}");
    let summary = read(&out.join("summary.md"));
    assert!(
        summary.contains("kp[z]") && summary.contains("kd[z]"),
        "{summary}"
    );
    // The comparison on the base scenario is written as a scenario's results.
    assert!(out.join("scenario/hover/summary.md").is_file());
}

#[test]
fn same_seed_same_files_on_one_and_two_threads_and_resume_is_exact() {
    // With a trade-off of two more weights (stages), so that the interruption falls in the
    // middle of the second stage.
    let tune = format!(
        "{TUNE}\n[tradeoff]\nterm = 1\nversus = 0\nweights = [0.0, 0.01]\nwithout = [\"rotor_tv\"]\n"
    );
    let d = setup(&tune);
    let run = |args: &[&str]| {
        let o = uam(args, d.path());
        assert!(o.status.success(), "{}", text(&o));
        o
    };
    run(&[
        "tune",
        "tune.toml",
        "--out",
        "one",
        "--threads",
        "1",
        "--quiet",
    ]);
    run(&[
        "tune",
        "tune.toml",
        "--out",
        "two",
        "--threads",
        "2",
        "--quiet",
    ]);
    // Interrupted after 2 generations, then resumed.
    let o = run(&[
        "tune",
        "tune.toml",
        "--out",
        "three",
        "--threads",
        "2",
        "--stop-after",
        "2",
    ]);
    assert!(text(&o).contains("--resume"), "{}", text(&o));
    assert!(!d.path().join("three/hover-pd/best.toml").exists());
    run(&[
        "tune",
        "tune.toml",
        "--out",
        "three",
        "--threads",
        "1",
        "--resume",
        "--quiet",
    ]);
    let ck = read(&d.path().join("three/hover-pd/checkpoint.json"));
    assert!(
        ck.contains("\"stage\": 1"),
        "interrupted in the second stage: {ck}"
    );
    for f in [
        "best.toml",
        "history.csv",
        "checkpoint.json",
        "tradeoff.csv",
    ] {
        let one = read(&d.path().join("one/hover-pd").join(f));
        let two = read(&d.path().join("two/hover-pd").join(f));
        let three = read(&d.path().join("three/hover-pd").join(f));
        assert_eq!(one, two, "{f}: 1 and 2 threads differ");
        assert_eq!(one, three, "{f}: the resumed tuning differs");
    }
    // Another seed explores otherwise.
    std::fs::write(
        d.path().join("tune.toml"),
        TUNE.replace("seed = 3", "seed = 4"),
    )
    .unwrap();
    run(&["tune", "tune.toml", "--out", "four", "--quiet"]);
    assert_ne!(
        read(&d.path().join("one/hover-pd/history.csv")),
        read(&d.path().join("four/hover-pd/history.csv"))
    );
}

/// The library's path (a `Tuner` stepped to its end, `Tuning::finish`, the comparison,
/// `uam_report::tune::write_tuning`) writes the command's files: the same bytes but the
/// timings of the optimizer's line.
#[test]
fn the_library_writes_the_commands_files() {
    let tune = format!("{TUNE}\n[tradeoff]\nterm = 1\nversus = 0\nweights = [0.0, 0.01]\n");
    let d = setup(&tune);
    let o = uam(
        &[
            "tune",
            "tune.toml",
            "--out",
            "cli",
            "--threads",
            "2",
            "--quiet",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", text(&o));

    let t = uam_tune::Tuning::load(&d.path().join("tune.toml")).expect("valid tune file");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut tuner = pool.install(|| uam_tune::Tuner::new(&t, None)).unwrap();
    let mut generations = 0;
    while let Some(g) = pool.install(|| tuner.step(&|| ())).unwrap() {
        generations += 1;
        assert_eq!(g.checkpoint.history.len(), generations);
    }
    assert_eq!(generations, 18, "6 generations of each of the 3 stages");
    let mut tuned = pool.install(|| t.finish(tuner.outcome().expect("every stage ran")));
    pool.install(|| tuned.compare(&t, &|| ()));
    let run = uam_report::tune::TuneRun {
        command_path: "tune.toml".into(),
        threads: 1,
        evaluations_run: 0,
        seconds: 1.0,
        comparison_seconds: 0.0,
    };
    let lib = d.path().join("lib/hover-pd");
    uam_report::tune::write_tuning(&lib, &t, &tuned, &run).unwrap();
    let cli = d.path().join("cli/hover-pd");
    for f in [
        "best.toml",
        "history.csv",
        "tradeoff.csv",
        "scenario/hover/summary.md",
    ] {
        assert_eq!(read(&cli.join(f)), read(&lib.join(f)), "{f}");
    }
    let untimed = |p: &Path| -> String {
        read(p)
            .lines()
            .filter(|l| !l.starts_with("CMA-ES"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(
        untimed(&cli.join("summary.md")),
        untimed(&lib.join("summary.md"))
    );
    assert!(read(&lib.join("summary.md")).contains("## Trade-off"));
}

/// `text` with `from` replaced (once) by `to`; `from` must be there.
fn rep(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "edit of a missing text {from:?}");
    text.replacen(from, to, 1)
}

#[test]
fn bad_tune_files_name_file_line_column_and_field() {
    let campaign = "name = \"hover-mc\"\nbase = \"hover.toml\"\nruns = 4\nseed = 5\n\n\
                    [[vary]]\ntarget = \"reference.position[2]\"\n\
                    dist = { kind = \"uniform\", low = 0.3, high = 0.7 }\n";
    // (edited tune file, text on the reported line, field, words of the message)
    let cases: Vec<(String, &str, &str, &str)> = vec![
        (
            rep(TUNE, "gain = \"kp\"", "gain = \"kpp\""),
            "kpp",
            "free[0].gain",
            "not a gain",
        ),
        (
            rep(TUNE, "channel = \"z\"", "channel = \"zz\""),
            "zz",
            "free[0].channel",
            "not a channel",
        ),
        (
            rep(TUNE, "channel = \"z\"", "channel = 9"),
            "channel = 9",
            "free[0].channel",
            "not a channel",
        ),
        (
            rep(TUNE, "low = 0.5\nhigh = 60.0", "low = 70.0\nhigh = 60.0"),
            "high = 60.0",
            "free[0].high",
            "above low",
        ),
        (
            rep(TUNE, "low = 0.5\nhigh = 60.0", "low = 0.0\nhigh = 60.0"),
            "low = 0.0",
            "free[0].low",
            "log scale",
        ),
        (
            rep(TUNE, "low = 0.5\nhigh = 60.0", "low = -1.0\nhigh = 60.0"),
            "low = -1.0",
            "free[0].low",
            "log scale",
        ),
        (
            rep(TUNE, "windows.full.z.iae", "windows.full.zz.iae"),
            "zz.iae",
            "objective[0].metric",
            "does not exist",
        ),
        (
            rep(TUNE, "windows.full.z.iae", "windows.later.z.iae"),
            "later",
            "objective[0].metric",
            "does not exist",
        ),
        (
            rep(
                TUNE,
                "\"chattering.u2.total_variation_per_s\"",
                "\"chattering.u2.tv\"",
            ),
            "chattering.u2.tv",
            "objective[1].metric[1]",
            "does not exist",
        ),
        (
            rep(TUNE, "controller = \"PD\"", "controller = \"LQR\""),
            "LQR",
            "controller",
            "not a controller",
        ),
        (
            rep(TUNE, "controller = \"PD\"", "controller = 3"),
            "controller = 3",
            "controller",
            "not a controller",
        ),
        (
            rep(TUNE, "generations = 6", "generations = 0"),
            "generations = 0",
            "budget.generations",
            "at least 1",
        ),
        (
            rep(TUNE, "generations = 6", "evaluations = 0"),
            "evaluations = 0",
            "budget.evaluations",
            "at least 1",
        ),
        (
            rep(TUNE, "gain = \"kp\"", "gain = \"beta\""),
            "beta",
            "free[0].gain",
            "not used by",
        ),
        (
            rep(TUNE, "base = \"hover.toml\"", "base = \"nope.toml\""),
            "nope.toml",
            "base",
            "does not exist",
        ),
        (
            rep(TUNE, "seed = 3", "seed = 3\nsead = 4"),
            "sead",
            "budget.sead",
            "unknown field",
        ),
        (
            rep(TUNE, "low = 0.5\nhigh = 60.0", "low = 10.0\nhigh = 60.0"),
            "low = 10.0",
            "free[0].low",
            "must contain",
        ),
        (
            rep(TUNE, "base = \"hover.toml\"", "base = \"mc.toml\"")
                + "\n[validation]\nruns = 2\nseed = 5\n",
            "seed = 5",
            "validation.seed",
            "held-out",
        ),
    ];
    for (tune, on_line, field, words) in cases {
        let d = setup(&tune);
        std::fs::write(d.path().join("mc.toml"), campaign).unwrap();
        let o = uam(&["tune", "tune.toml", "--out", "out"], d.path());
        let msg = text(&o);
        assert_eq!(o.status.code(), Some(2), "{field}: {msg}");
        let line = line_of(&tune, on_line);
        assert!(
            msg.contains(&format!("tune.toml:{line}:")),
            "{field}: expected line {line}: {msg}"
        );
        assert!(msg.contains(&format!("`{field}`")), "{field}: {msg}");
        assert!(msg.contains(words), "{field}: expected {words:?}: {msg}");
        assert!(!msg.contains("panicked"), "{msg}");
        assert!(!d.path().join("out").exists(), "{field}: output written");
    }
}

#[test]
fn resume_refuses_another_tune_file_s_checkpoint_and_a_missing_one() {
    let d = setup(TUNE);
    let o = uam(&["tune", "tune.toml", "--out", "out", "--resume"], d.path());
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("checkpoint.json") && text(&o).contains("no checkpoint"),
        "{}",
        text(&o)
    );

    let o = uam(
        &[
            "tune",
            "tune.toml",
            "--out",
            "out",
            "--stop-after",
            "1",
            "--quiet",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    // The same name, another tuning (another weight): its checkpoint does not fit.
    std::fs::write(
        d.path().join("tune.toml"),
        TUNE.replace("weight = 1.0", "weight = 2.0"),
    )
    .unwrap();
    let o = uam(&["tune", "tune.toml", "--out", "out", "--resume"], d.path());
    let msg = text(&o);
    assert_eq!(o.status.code(), Some(2), "{msg}");
    let ck = read(&d.path().join("out/hover-pd/checkpoint.json"));
    let line = line_of(&ck, "\"fingerprint\"");
    assert!(msg.contains(&format!("checkpoint.json:{line}:")), "{msg}");
    assert!(
        msg.contains("`fingerprint`") && msg.contains("another tuning"),
        "{msg}"
    );
    // A checkpoint that is not one.
    std::fs::write(
        d.path().join("out/hover-pd/checkpoint.json"),
        "{\n  \"fingerprint\": 3\n}\n",
    )
    .unwrap();
    let o = uam(&["tune", "tune.toml", "--out", "out", "--resume"], d.path());
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("checkpoint.json:2:"), "{}", text(&o));
}

#[test]
fn sigterm_stops_a_tuning_at_a_checkpoint_with_143_and_it_resumes_to_the_same_files() {
    // Enough generations that the signal falls in the middle of the search.
    let tune = TUNE.replace("generations = 6", "generations = 60");
    let d = setup(&tune);
    let p = d.path();
    let ck = p.join("out/hover-pd/checkpoint.json");
    let err = p.join("err.txt");
    let mut child = support::spawn(
        p,
        &[
            "tune",
            "tune.toml",
            "--out",
            "out",
            "--quiet",
            "--threads",
            "1",
        ],
        &err,
    );
    // The first checkpoint is written after the handlers are installed.
    let start = std::time::Instant::now();
    while !ck.exists() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the tuning ended first"
        );
        assert!(start.elapsed().as_secs() < 60, "no checkpoint");
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    support::signal(&child, "TERM");
    let code = child.wait().unwrap().code();
    let e = read(&err);
    assert_eq!(code, Some(143), "{e}");
    assert!(e.contains("stopped by SIGTERM"), "{e}");
    assert!(
        e.contains("continue with: uam tune tune.toml --out out --resume"),
        "{e}"
    );
    assert!(!p.join("out/hover-pd/best.toml").exists(), "no result yet");
    // Without --resume the interrupted tuning's checkpoint is not overwritten: exit 2.
    let before = read(&ck);
    let o = uam(&["tune", "tune.toml", "--out", "out", "--quiet"], p);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("holds the checkpoint of an interrupted tuning")
            && text(&o).contains("--resume"),
        "{}",
        text(&o)
    );
    assert_eq!(read(&ck), before);
    let hist: serde_json::Value = serde_json::from_str(&read(&ck)).unwrap();
    let done = hist["history"].as_array().unwrap().len();
    assert!(done < 60, "stopped midway: {done} generations");

    let o = uam(
        &["tune", "tune.toml", "--out", "out", "--resume", "--quiet"],
        p,
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = uam(&["tune", "tune.toml", "--out", "whole", "--quiet"], p);
    assert!(o.status.success(), "{}", text(&o));
    for f in ["best.toml", "history.csv", "checkpoint.json"] {
        assert_eq!(
            read(&p.join("out/hover-pd").join(f)),
            read(&p.join("whole/hover-pd").join(f)),
            "{f}: the resumed tuning differs"
        );
    }
}

#[test]
fn shipped_tune_files_load() {
    let mut n = 0;
    for p in repo::files("tuning", "toml") {
        uam_tune::Tuning::load(&p).unwrap_or_else(|es| {
            panic!(
                "{}: {}",
                p.display(),
                es.iter().map(|e| e.to_string()).collect::<String>()
            )
        });
        n += 1;
    }
    assert!(n >= 1);
}

/// RMS of the two joints' RMSE over a window (rad), as the tables report it.
fn joints(m: &uam_sim::metrics::Metrics, w: &str) -> f64 {
    let a = m.windows[w]["eta1"].rmse;
    let b = m.windows[w]["eta2"].rmse;
    ((a * a + b * b) / 2.0).sqrt()
}

fn rotor_tv(m: &uam_sim::metrics::Metrics) -> f64 {
    ["u1", "u2", "u3", "u4"]
        .iter()
        .map(|u| m.chattering[*u].total_variation_per_s)
        .sum()
}

#[test]
fn the_shipped_tuned_gains_make_the_payload_claim_hold() {
    // scenarios/paper-payload-tuned.toml: [P]'s gains beside the gains of the shipped
    // tunings, at RK4 1 ms. For each law, the tuned gains hold the arm after the 25 g payload
    // (joint RMSE 50-60 s <= 0.05 rad, from about 1.08), keep the base within 5 mm (RMSE
    // 50-60 s), the 40-45 s position error within 1.1 times and the rotor total variation
    // within 1.5 times [P]'s gains'.
    let sc = ScenarioFile::load(&repo::path("scenarios/paper-payload-tuned.toml"))
        .expect("the shipped tuned scenario loads");
    let runs = sc.run_all().expect("runs");
    let by = |n: &str| {
        runs.iter()
            .find(|r| r.name == n)
            .unwrap_or_else(|| panic!("no controller {n}"))
    };
    for law in ["NTSTW", "ANTSTW"] {
        let base = &by(law).metrics;
        let tuned = &by(&format!("{law} tuned")).metrics;
        assert!(by(&format!("{law} tuned")).result.status.is_completed());
        assert!(
            joints(base, "payload") > 1.0,
            "{law}: [P]'s gains lose the arm"
        );
        let j = joints(tuned, "payload");
        assert!(j <= 0.05, "{law} tuned: joint RMSE 50-60 s {j}");
        let p = tuned.windows["payload"]["position"].rmse;
        assert!(p <= 0.005, "{law} tuned: position RMSE 50-60 s {p}");
        let (t, t0) = (
            tuned.windows["transition"]["position"].max_abs,
            base.windows["transition"]["position"].max_abs,
        );
        assert!(t <= 1.1 * t0, "{law} tuned: 40-45 s max error {t} vs {t0}");
        let (v, v0) = (rotor_tv(tuned), rotor_tv(base));
        assert!(v <= 1.5 * v0, "{law} tuned: rotor TV {v} vs {v0}");
    }
}

#[test]
fn the_shipped_tuned_gains_halve_the_held_out_p95_of_the_joint_error() {
    // The validation of each shipped tune file (100 cases of the robustness campaign's
    // distributions, seed 2025: not the tuning's cases) with the gains of
    // scenarios/paper-payload-tuned.toml: every case completes, and the 95th percentile of
    // the joint RMSE after the payload is at most half of [P]'s gains'.
    use uam_sim::campaign::{CaseStatus, RUN_METRICS};
    use uam_tune::file::Aggregate;
    let sc = ScenarioFile::load(&repo::path("scenarios/paper-payload-tuned.toml")).unwrap();
    let k = RUN_METRICS
        .iter()
        .position(|m| *m == "joint_rmse_payload")
        .unwrap();
    for law in ["ntstw", "antstw"] {
        let t = uam_tune::Tuning::load(&repo::path(format!("tuning/paper-payload-{law}.toml")))
            .unwrap_or_else(|_| panic!("{law}: the tune file loads"));
        let name = format!("{} tuned", t.start_config.name);
        let tuned = sc
            .controllers
            .iter()
            .find(|c| c.config.name == name)
            .unwrap_or_else(|| panic!("no {name}"))
            .config
            .clone();
        let cmp = t.compare(&tuned, &|| {});
        assert!(cmp.held_out);
        let (c, records) = cmp.campaign.expect("a validation campaign");
        assert_eq!(c.file.seed, 2025);
        let p95 = |who: &str| {
            let mine: Vec<_> = records.iter().filter(|r| r.controller == who).collect();
            assert_eq!(mine.len(), 100, "{who}");
            assert!(
                mine.iter().all(|r| r.status == CaseStatus::Completed),
                "{who}: a held-out case did not complete"
            );
            let v: Vec<f64> = mine.iter().map(|r| r.metrics[k]).collect();
            uam_tune::score::aggregate(Aggregate::P95, &v)
        };
        let (base, after) = (p95(&t.start_config.name), p95(&name));
        assert!(after <= 0.5 * base, "{law}: p95 {base} -> {after}");
    }
}
