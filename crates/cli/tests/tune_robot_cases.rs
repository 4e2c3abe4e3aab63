//! `uam tune` with a robot campaign's cases: a tiny tuning of quad-arm3's PD on a short
//! campaign's first cases and a short scenario (files of the test's own, seconds to run)
//! gives the same `best.toml` on 1 and 2 threads and compares on held-out cases with the
//! robot's campaign columns; a candidate's score equals the one recomputed from the same
//! cases flown as `uam campaign` flies them (and the scenario as `uam run` does); bases of
//! two robots, or of [P]'s and a robot's, are exit 2 with `file:line:col`.
// Tests are exempt from the workspace's 80-line rule: a test reads as one sequence of steps.
#![allow(clippy::too_many_lines)]

mod support;

use std::path::Path;
use support::{describe as text, line_of, read_text as read, uam_in};
use uam_test_support::repo;

/// A 4 s quad-arm3 scenario: hold 1.5 m while the arm swings, a payload at 2.5 s, gusts.
fn scenario() -> String {
    format!(
        r#"name = "quad-arm3-short"
robot = {robot:?}
duration = 4.0

[timing]
control_period = 0.01

[reference.base]
kind = "setpoint"
position = [0.0, 0.0, 1.5]

[reference.joints]
kind = "waypoints"
points = [
  {{ t = 0.5, pose = {{ turret_yaw = 0.0, shoulder_pitch = 0.0, elbow_pitch = 0.0 }} }},
  {{ t = 1.5, pose = {{ turret_yaw = 0.6, shoulder_pitch = 0.9, elbow_pitch = -0.6 }} }},
  {{ t = 3.0, pose = {{ turret_yaw = 0.0, shoulder_pitch = 0.3, elbow_pitch = -0.3 }} }},
]

[initial]
xi = {{ z = 1.5 }}

[[events]]
kind = "payload"
time = 2.5
mass = 0.1

[metrics]
windows = [{{ name = "arm", start = 0.5, end = 3.0 }}]

[effects]
seed = 1
rotor_lag = 0.01
wind = [{{ kind = "gust", sigma = [0.2, 0.2, 0.1], correlation_time = 1.0 }}]

[[controllers]]
name = "NTSTW"
law = "ntstw"
actuation = "rotors"
filter_omega_n = 10.0

[[controllers]]
name = "PD"
law = "pd"
actuation = "rotors"
filter_omega_n = 10.0
"#,
        robot = repo::path("robots/quad-arm3.toml").display().to_string()
    )
}

/// A campaign of 6 cases on `scen.toml`: payload, the upper arm's mass (a mismatch), gusts.
const CAMPAIGN: &str = r#"name = "quad-arm3-short-campaign"
base = "scen.toml"
runs = 6
seed = 3
steady_from = 1.0
payload_window = 1.0

[[vary]]
target = "events[0].mass"
dist = { kind = "uniform", low = 0.0, high = 0.2 }

[[vary]]
target = "robot.links.upper_arm.mass"
dist = { kind = "uniform", low = 0.15, high = 0.25 }

[[vary]]
target = "effects.wind[0].sigma[0]"
dist = { kind = "uniform", low = 0.1, high = 0.4 }
"#;

/// PD's horizontal and arm gains on the campaign's first 3 cases and the scenario; every
/// kind of term: a mean over every case, a max over the campaign's, two fixed caps (one a
/// limit on the campaign's cases only).
const TUNE: &str = r#"name = "quad-arm3-short-pd"
base = ["camp.toml", "scen.toml"]
controller = "PD"
cases = 3

[[free]]
gain = "kp"
channel = ["x", "y"]
low = 0.5
high = 30.0

[[free]]
gain = "kp"
channel = ["shoulder_pitch", "elbow_pitch"]
low = 2.0
high = 400.0

[[objective]]
metric = "windows.arm.position.rmse"
weight = 100.0

[[objective]]
metric = ["windows.full.shoulder_pitch.rmse", "windows.full.elbow_pitch.rmse"]
aggregate = "max"
weight = 10.0
on = 0

[constraints]
rotor_tv = { max = 4.0, penalty = 100.0 }
[[constraints.limit]]
metric = "windows.payload.position.max_abs"
aggregate = "mean"
max = 0.05
penalty = 10.0
on = 0

[budget]
generations = 2
population = 4
seed = 1
sigma0 = 0.15

[validation]
runs = 2
seed = 9
"#;

fn setup(tune: &str) -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("scen.toml"), scenario()).unwrap();
    std::fs::write(d.path().join("camp.toml"), CAMPAIGN).unwrap();
    std::fs::write(d.path().join("tune.toml"), tune).unwrap();
    d
}

#[test]
fn a_robot_campaigns_cases_tune_the_same_on_one_and_two_threads_and_compare_held_out() {
    let d = setup(TUNE);
    let mut best = Vec::new();
    for threads in ["1", "2"] {
        let out = format!("out{threads}");
        let args = [
            "tune",
            "tune.toml",
            "--out",
            &out,
            "--quiet",
            "--threads",
            threads,
        ];
        let o = uam_in(d.path(), &args);
        assert!(o.status.success(), "{}", text(&o));
        let dir = d.path().join(&out).join("quad-arm3-short-pd");
        best.push((read(&dir.join("best.toml")), read(&dir.join("history.csv"))));
        // 3 campaign cases and the scenario per candidate.
        assert!(
            read(&dir.join("best.toml")).contains("on 4 case(s) of camp.toml + scen.toml"),
            "{}",
            read(&dir.join("best.toml"))
        );
        // The held-out cases: the robot's campaign columns, both controllers.
        let runs = read(&dir.join("validation/quad-arm3-short-campaign/runs.csv"));
        let header = runs.lines().next().unwrap();
        for col in ["pos_rmse_arm", "pos_max_payload", "shoulder_pitch_rmse"] {
            assert!(header.contains(col), "{col} not in {header}");
        }
        assert_eq!(runs.lines().count(), 1 + 2 * 2, "{runs}");
        assert!(runs.contains(",PD tuned,"), "{runs}");
        let summary = read(&dir.join("summary.md"));
        assert!(summary.contains("## Held-out cases"), "{summary}");
    }
    assert_eq!(best[0], best[1], "1 and 2 threads differ");
    // best.toml pasted into the campaign file: `uam campaign` flies the tuned gains by name.
    let runs = fly_pasted(d.path(), &best[0].0);
    assert_eq!(runs.lines().count(), 1 + 6, "{runs}");
    for (k, l) in runs.lines().skip(1).enumerate() {
        assert!(l.starts_with(&format!("{k},PD tuned,")), "{runs}");
        assert!(l.contains(",completed,"), "{runs}");
    }
    for name in ["shoulder_pitch", "elbow_pitch", "turret_yaw", "x = "] {
        assert!(best[0].0.contains(name), "{name} not in {}", best[0].0);
    }
}

/// The number of column `name` in a campaign record.
/// The test campaign with `controllers` (a `[[controllers]]` block) pasted after it, flown by
/// `uam campaign` in `dir`: its `runs.csv`.
fn fly_pasted(dir: &Path, controllers: &str) -> String {
    std::fs::write(
        dir.join("pasted.toml"),
        format!("{CAMPAIGN}\n{controllers}"),
    )
    .unwrap();
    let args = [
        "campaign",
        "pasted.toml",
        "--out",
        "oc",
        "--quiet",
        "--no-figures",
    ];
    let o = uam_in(dir, &args);
    assert!(o.status.success(), "{}", text(&o));
    read(&dir.join("oc/quad-arm3-short-campaign/runs.csv"))
}

fn column(names: &[String], r: &uam_sim::campaign::RunRecord, name: &str) -> f64 {
    let k = names.iter().position(|n| n == name).expect(name);
    r.metrics[k]
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-300)
}

#[test]
fn a_candidates_score_is_the_one_recomputed_from_the_campaigns_and_the_scenarios_runs() {
    let d = setup(TUNE);
    let path = d.path().join("tune.toml");
    let t = uam_tune::Tuning::from_text(&path, TUNE).unwrap_or_else(|e| panic!("{e:?}"));
    assert_eq!(t.n_cases(), 4);
    assert_eq!(t.case_base, [0, 0, 0, 1]);
    assert_eq!(
        t.channels,
        [
            "x",
            "y",
            "z",
            "phi",
            "theta",
            "psi",
            "turret_yaw",
            "shoulder_pitch",
            "elbow_pitch"
        ]
    );
    // Not the start: other gains on x, y and the arm.
    let values = [6.0, 120.0];
    let cfg = t.config(&values);
    let m = t.measure_configs(std::slice::from_ref(&cfg)).remove(0);
    let score = t.score(&cfg, &m, &t.measure_base(), &t.scoring(0));
    assert_eq!(score.diverged, 0, "{score:?}");

    // The campaign's first 3 cases with this controller, as `uam campaign` flies them.
    let mut plan = uam_config::CampaignPlan::load(&d.path().join("camp.toml"))
        .unwrap_or_else(|e| panic!("{e:?}"));
    let v = toml::Value::try_from(vec![cfg.clone()]).unwrap();
    plan.base.insert("controllers".into(), v.clone());
    plan.controllers = vec![cfg.name.clone()];
    let records = plan.run_cases(0..3, &|| ());
    assert_eq!(records.len(), 3);
    let names: Vec<String> = plan
        .runner()
        .metric_columns()
        .into_iter()
        .map(|c| c.name)
        .collect();
    let col =
        |name: &str| -> Vec<f64> { records.iter().map(|r| column(&names, r, name)).collect() };
    // The same cases through `uam campaign`, the controller pasted into the campaign file
    // as best.toml writes it: the same numbers in runs.csv.
    let mut doc = toml::Table::new();
    doc.insert("controllers".into(), v);
    let csv = fly_pasted(d.path(), &toml::to_string(&doc).unwrap());
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    for (k, line) in csv.lines().skip(1).take(3).enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        for name in [
            "pos_rmse_arm",
            "pos_max_payload",
            "rotor_tv",
            "elbow_pitch_rmse",
        ] {
            let j = header.iter().position(|h| *h == name).expect(name);
            let x: f64 = cells[j].parse().unwrap();
            assert_eq!(x, column(&names, &records[k], name), "case {k} {name}");
        }
    }
    // The scenario with this controller, as `uam run` flies it.
    let mut sc = uam_config::RobotScenarioFile::load(&d.path().join("scen.toml"))
        .unwrap_or_else(|e| panic!("{e:?}"));
    sc.controllers[1].config = cfg.clone();
    let run = sc
        .run_controller(1, uam_control::build_robot_controller)
        .expect("runs");
    assert!(run.result.status.is_completed());
    let sm = &run.metrics;
    let sc_arm = sm.windows["arm"]["position"].rmse;
    let sc_tv: f64 = (1..=4)
        .map(|k| sm.chattering[&format!("u{k}")].total_variation_per_s)
        .sum();

    // objective 0: mean over the 4 cases; objective 1: max over the campaign's of the sum.
    let mut arm = col("pos_rmse_arm");
    arm.push(sc_arm);
    let t0 = mean(&arm);
    let joints: Vec<f64> = col("shoulder_pitch_rmse")
        .iter()
        .zip(col("elbow_pitch_rmse"))
        .map(|(a, b)| a + b)
        .collect();
    let t1 = joints.iter().copied().fold(f64::MIN, f64::max);
    assert!(close(score.terms[0], t0), "{} vs {t0}", score.terms[0]);
    assert!(close(score.terms[1], t1), "{} vs {t1}", score.terms[1]);
    // The caps: rotor TV's max over every case; the payload limit's mean over the campaign's.
    let mut tv = col("rotor_tv");
    tv.push(sc_tv);
    let tv_max = tv.iter().copied().fold(f64::MIN, f64::max);
    let payload = mean(&col("pos_max_payload"));
    assert!(
        close(score.rotor_tv, tv_max),
        "{} vs {tv_max}",
        score.rotor_tv
    );
    assert!(
        close(score.limits[0], payload),
        "{} vs {payload}",
        score.limits[0]
    );
    let pen = |v: f64, cap: f64, p: f64| if v > cap { p * (v - cap) / cap } else { 0.0 };
    let expected = 100.0 * t0 + 10.0 * t1 + pen(tv_max, 4.0, 100.0) + pen(payload, 0.05, 10.0);
    assert!(
        close(score.total, expected),
        "{} vs {expected}: {score:?}",
        score.total
    );
    // The limit is active (a payload excursion above 5 cm): the penalty path is exercised.
    assert!(payload > 0.05, "{payload}");
    // The tuning scores a campaign case as it scores a scenario: a tune file on the
    // campaign alone with `cases = 1` gives case 0's arm RMSE.
    let one = TUNE
        .replacen(
            "base = [\"camp.toml\", \"scen.toml\"]",
            "base = \"camp.toml\"",
            1,
        )
        .replacen("cases = 3", "cases = 1", 1);
    let t1f = uam_tune::Tuning::from_text(&path, &one).unwrap_or_else(|e| panic!("{e:?}"));
    let cfg1 = t1f.config(&values);
    let m1 = t1f.measure_configs(std::slice::from_ref(&cfg1)).remove(0);
    let s1 = t1f.score(&cfg1, &m1, &t1f.measure_base(), &t1f.scoring(0));
    assert!(close(s1.terms[0], arm[0]), "{} vs {}", s1.terms[0], arm[0]);
}

/// Replaces `from` by `to` once, checking it is there.
fn edit(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "{from:?} not in {text}");
    text.replacen(from, to, 1)
}

fn refused(d: &Path, tune: &str, marker: &str, field: &str, words: &[&str]) {
    std::fs::write(d.join("tune.toml"), tune).unwrap();
    let o = uam_in(d, &["tune", "tune.toml", "--out", "out"]);
    let msg = text(&o);
    assert_eq!(o.status.code(), Some(2), "{field}: {msg}");
    let line = line_of(tune, marker);
    assert!(
        msg.contains(&format!("tune.toml:{line}:")),
        "{field}: expected line {line}: {msg}"
    );
    assert!(msg.contains(&format!("`{field}`")), "{field}: {msg}");
    for w in words {
        assert!(msg.contains(w), "{field}: expected {w:?}: {msg}");
    }
    assert!(!msg.contains("panicked"), "{msg}");
    assert!(!d.join("out").exists(), "{field}: output written");
}

#[test]
fn bases_of_two_robots_or_of_p_and_a_robot_are_exit_2_with_file_line_column() {
    let d = setup(TUNE);
    let hextilt = repo::path("scenarios/hextilt-arm5-hold.toml");
    let paper = repo::path("scenarios/paper-payload.toml");
    let paper_campaign = repo::path("campaigns/smoke.toml");
    let quad_campaign = repo::path("campaigns/quad-arm3-robustness.toml");
    let one_robot = "the bases (and the held-out cases) of a tuning must be of one robot";
    // A robot campaign with a scenario of another robot.
    let two = edit(
        TUNE,
        "base = [\"camp.toml\", \"scen.toml\"]",
        &format!(
            "base = [\"camp.toml\",\n  {:?}]",
            hextilt.display().to_string()
        ),
    );
    refused(
        d.path(),
        &two,
        "hextilt-arm5-hold.toml",
        "base[1]",
        &[
            "robot `hextilt-arm5`",
            "base[0] flies robot `quad-arm3`",
            one_robot,
        ],
    );
    // [P]'s scenario first, then the robot campaign.
    let mixed = edit(
        TUNE,
        "base = [\"camp.toml\", \"scen.toml\"]",
        &format!(
            "base = [{:?},\n  \"camp.toml\"]",
            paper.display().to_string()
        ),
    );
    refused(
        d.path(),
        &mixed,
        "\"camp.toml\"]",
        "base[1]",
        &[
            "flies robot `quad-arm3`",
            "base[0] flies [P]'s robot",
            one_robot,
        ],
    );
    // The robot campaign first, then [P]'s campaign.
    let mixed = edit(
        TUNE,
        "base = [\"camp.toml\", \"scen.toml\"]",
        &format!(
            "base = [\"camp.toml\",\n  {:?}]",
            paper_campaign.display().to_string()
        ),
    );
    refused(
        d.path(),
        &mixed,
        "smoke.toml",
        "base[1]",
        &["it flies [P]'s robot", one_robot],
    );
    // Held-out cases of another campaign on the same robot are fine; of [P]'s, refused.
    let held = edit(
        TUNE,
        "runs = 2\nseed = 9",
        &format!(
            "campaign = {:?}\nruns = 2\nseed = 9",
            paper_campaign.display().to_string()
        ),
    );
    refused(
        d.path(),
        &held,
        "smoke.toml",
        "validation.campaign",
        &["the campaign flies [P]'s robot", one_robot],
    );
    let same_robot = edit(
        TUNE,
        "runs = 2\nseed = 9",
        &format!(
            "campaign = {:?}\nruns = 2\nseed = 9",
            quad_campaign.display().to_string()
        ),
    );
    let path = d.path().join("tune.toml");
    let t = uam_tune::Tuning::from_text(&path, &same_robot).unwrap_or_else(|e| panic!("{e:?}"));
    assert_eq!(t.validation.as_ref().map(|c| c.file.runs), Some(2));
    // `cases` beyond the campaign's runs.
    let many = edit(TUNE, "cases = 3", "cases = 7");
    refused(d.path(), &many, "cases = 7", "cases", &["has only 6 cases"]);
}

#[test]
fn a_campaigns_controllers_are_checked_on_its_robots_channels() {
    let d = setup(TUNE);
    // quad-arm3's joints by name: accepted; a joint it lacks: exit 2 at its line.
    let good = format!(
        "{CAMPAIGN}\n[[controllers]]\nname = \"PD\"\nlaw = \"pd\"\nactuation = \"rotors\"\n\
         filter_omega_n = 10.0\nkp = {{ x = 4.0, shoulder_pitch = 30.0 }}\n"
    );
    let plan = uam_config::CampaignPlan::load(&{
        let p = d.path().join("good.toml");
        std::fs::write(&p, &good).unwrap();
        p
    })
    .unwrap_or_else(|e| panic!("{e:?}"));
    assert_eq!(plan.controllers, ["PD"]);
    let bad = good.replacen("shoulder_pitch = 30.0", "shoulder = 30.0", 1);
    std::fs::write(d.path().join("bad.toml"), &bad).unwrap();
    let o = uam_in(d.path(), &["campaign", "bad.toml", "--out", "out"]);
    let msg = text(&o);
    assert_eq!(o.status.code(), Some(2), "{msg}");
    let line = line_of(&bad, "shoulder = 30.0");
    assert!(msg.contains(&format!("bad.toml:{line}:")), "{msg}");
    assert!(msg.contains("`controllers[0].kp.shoulder`"), "{msg}");
    assert!(
        msg.contains("turret_yaw, shoulder_pitch, elbow_pitch"),
        "{msg}"
    );
    // On [P]'s robot, [P]'s channels: the joint names of a robot are refused.
    let paper = format!(
        "name = \"p\"\nbase = {:?}\nruns = 2\n\n[[controllers]]\nname = \"PD\"\nlaw = \"pd\"\n\
         kp = {{ x = 4.0, shoulder_pitch = 30.0 }}\n",
        repo::path("scenarios/paper-payload.toml")
            .display()
            .to_string()
    );
    std::fs::write(d.path().join("paper.toml"), &paper).unwrap();
    let o = uam_in(d.path(), &["campaign", "paper.toml", "--out", "out"]);
    let msg = text(&o);
    assert_eq!(o.status.code(), Some(2), "{msg}");
    let line = line_of(&paper, "shoulder_pitch = 30.0");
    assert!(msg.contains(&format!("paper.toml:{line}:")), "{msg}");
    assert!(msg.contains("`controllers[0].kp.shoulder_pitch`"), "{msg}");
    assert!(!d.path().join("out").exists());
}

#[test]
fn the_shipped_robot_campaign_tuning_shortened_improves_and_compares_held_out() {
    let shipped = read(&repo::path("tuning/quad-arm3-robustness-pd.toml"));
    let campaign = repo::path("campaigns/quad-arm3-robustness.toml");
    let tune = edit(
        &shipped,
        "base = \"../campaigns/quad-arm3-robustness.toml\"",
        &format!("base = {:?}", campaign.display().to_string()),
    );
    let tune = edit(&tune, "cases = 8", "cases = 2");
    let tune = edit(&tune, "generations = 10", "generations = 2");
    let tune = edit(&tune, "runs = 100", "runs = 3");
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("tune.toml"), &tune).unwrap();
    let o = uam_in(d.path(), &["tune", "tune.toml", "--out", "out", "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let out = d.path().join("out/quad-arm3-robustness-pd");
    let runs = read(&out.join("validation/quad-arm3-robustness/runs.csv"));
    assert_eq!(runs.lines().count(), 1 + 3 * 2, "{runs}");
    let t = uam_tune::Tuning::from_text(&d.path().join("tune.toml"), &tune)
        .unwrap_or_else(|e| panic!("{e:?}"));
    assert_eq!(t.n_cases(), 2);
    assert_eq!(t.validation.as_ref().map(|c| c.file.seed), Some(11));
    let outcome = t
        .run(None, &|| (), |_, _| true)
        .expect("runs")
        .expect("ran");
    let reference = t.measure_base();
    let scoring = t.scoring(0);
    let start_cfg = t.config(&t.start_values());
    let start = t.score(&start_cfg, &reference, &reference, &scoring);
    assert_eq!(start.diverged, 0, "{start:?}");
    assert!(
        outcome.stages[0].best_f < start.total,
        "{} vs {}",
        outcome.stages[0].best_f,
        start.total
    );
}
