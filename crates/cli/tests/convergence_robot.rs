//! `uam convergence --statistics` on a campaign of a robot file's robot (quad-arm3, 3 cases
//! of a 3 s hold while the arm swings, link masses and payload varied): the study runs the
//! robot's cases at the rule's settings through the campaign's runner, compares the robot's
//! own metrics (per joint by name), and its statistics at the reference are the summary that
//! `uam campaign` writes for the same cases.

mod support;

use std::collections::{BTreeMap, BTreeSet};
use support::{read_json, uam_ok};
use uam_test_support::repo;

fn base() -> String {
    format!(
        r#"
name = "arm3-short"
robot = "{}"
duration = 3.0
[timing]
control_period = 0.01
[reference.base]
kind = "setpoint"
position = [0.0, 0.0, 1.5]
[reference.joints]
kind = "waypoints"
points = [
  {{ t = 0.5, pose = {{ turret_yaw = 0.0, shoulder_pitch = 0.0, elbow_pitch = 0.0 }} }},
  {{ t = 2.0, pose = {{ turret_yaw = 0.6, shoulder_pitch = 0.9, elbow_pitch = -0.6 }} }},
]
[initial]
xi = {{ z = 1.5 }}
[[events]]
kind = "payload"
time = 2.0
mass = 0.1
[metrics]
windows = [{{ name = "arm", start = 0.5, end = 2.0 }}]
[[controllers]]
name = "NTSTW"
law = "ntstw"
actuation = "generalized"
[[controllers]]
name = "PD"
law = "pd"
actuation = "generalized"
"#,
        repo::path("robots/quad-arm3.toml").display()
    )
}

const CAMPAIGN: &str = r#"
name = "arm3-few"
base = "base.toml"
runs = 3
seed = 5
steady_from = 1.0
payload_window = 1.0
[[vary]]
target = "events[0].mass"
dist = { kind = "uniform", low = 0.0, high = 0.2 }
[[vary]]
target = "robot.links.forearm.mass"
dist = { kind = "uniform", low = 0.15, high = 0.25 }
[[vary]]
target = "initial.xi.x"
dist = { kind = "uniform", low = -0.05, high = 0.05 }
"#;

/// The rows of a CSV file, each a map from header to field.
fn csv_rows(path: &std::path::Path) -> Vec<BTreeMap<String, String>> {
    let mut csv = csv::Reader::from_path(path).unwrap();
    let headers = csv.headers().unwrap().clone();
    csv.records()
        .map(|r| {
            let r = r.unwrap();
            headers
                .iter()
                .zip(r.iter())
                .map(|(h, v)| (h.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

#[test]
fn convergence_statistics_on_a_robot_campaign() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("base.toml"), base()).unwrap();
    std::fs::write(d.join("few.toml"), CAMPAIGN).unwrap();
    let stdout = uam_ok(
        d,
        &["convergence", "few.toml", "--statistics", "--out", "conv"],
    );
    assert!(
        stdout.contains("== arm3-few (cases 0-2): 6 runs per setting"),
        "{stdout}"
    );

    check_rows(&csv_rows(&d.join("conv/convergence.csv")));
    let stats = csv_rows(&d.join("conv/statistics.csv"));
    check_statistics(d, &stats);
    let md = std::fs::read_to_string(d.join("conv/convergence.md")).unwrap();
    assert!(md.contains("## arm3-few (cases 0-2): statistics"), "{md}");
    assert!(md.contains("elbow_pitch_rmse"), "{md}");
}

/// Every run at the rule's settings, under the robot's metric names, at the setting flown.
fn check_rows(rows: &[BTreeMap<String, String>]) {
    let settings: BTreeSet<&str> = rows.iter().map(|r| r["integrator"].as_str()).collect();
    let want: BTreeSet<&str> = [
        "RK4 1 ms",
        "RK4 0.5 ms",
        "RK4 1 ms, xi(0) + 1e-15 [++++++++]",
        "RK4 2 ms",
        "RK4 2.5 ms",
        "RK4 5 ms",
        "DP45 tol 1e-6",
        "DP45 tol 1e-8",
    ]
    .into();
    assert_eq!(settings, want);
    let metrics: BTreeSet<&str> = rows.iter().map(|r| r["metric"].as_str()).collect();
    for m in [
        "status",
        "run.pos_rmse",
        "run.tilt_max_arm",
        "run.turret_yaw_rmse",
        "run.shoulder_pitch_max",
        "run.elbow_pitch_rmse",
    ] {
        assert!(metrics.contains(m), "{m} missing from {metrics:?}");
    }
    assert!(!metrics.contains("run.joint_rmse"), "{metrics:?}");
    // The setting is the one flown: RK4 at 2 ms evaluates the plant half as often as at
    // 1 ms, at 0.5 ms twice as often.
    let evals = |s: &str, run: &str| -> u64 {
        rows.iter()
            .find(|r| r["integrator"] == s && r["run"] == run)
            .unwrap()["evaluations"]
            .parse()
            .unwrap()
    };
    let reference = evals("RK4 1 ms", "case 1 / PD");
    assert_eq!(reference, 4 * 3000);
    assert_eq!(evals("RK4 2 ms", "case 1 / PD"), reference / 2);
    assert_eq!(evals("RK4 0.5 ms", "case 1 / PD"), reference * 2);
    for r in rows.iter().filter(|r| r["integrator"] == "RK4 1 ms") {
        assert_eq!(r["reference"], r["value"], "{r:?}");
    }
}

/// The perturbed check moves something; the statistics at the reference are the summary of
/// `uam campaign` on the same cases.
fn check_statistics(d: &std::path::Path, stats: &[BTreeMap<String, String>]) {
    // The statistics a moved initial state gives differ from the reference's somewhere:
    // the offset reaches the robot's coordinates.
    let moved = stats
        .iter()
        .filter(|r| r["setting"].starts_with("RK4 1 ms, xi(0)"))
        .any(|r| {
            let reference = stats
                .iter()
                .find(|x| x["statistic"] == r["statistic"] && x["kind"] == "reference")
                .unwrap();
            reference["value"] != r["value"]
        });
    assert!(moved, "the perturbed check changed nothing");

    // The reference's statistics are the campaign's summary of the same cases.
    uam_ok(
        d,
        &[
            "campaign",
            "few.toml",
            "--out",
            "camp",
            "--quiet",
            "--no-figures",
        ],
    );
    let summary = read_json(&d.join("camp/arm3-few/summary.json"));
    let at_reference: BTreeMap<&str, f64> = stats
        .iter()
        .filter(|r| r["kind"] == "reference")
        .map(|r| (r["statistic"].as_str(), r["value"].parse::<f64>().unwrap()))
        .collect();
    let mut compared = 0;
    for c in summary["controllers"].as_array().unwrap() {
        let name = c["controller"].as_str().unwrap();
        let success = c["success_rate"].as_f64().unwrap();
        assert_eq!(at_reference[format!("{name} success").as_str()], success);
        for (m, st) in c["metrics"].as_object().unwrap() {
            for q in ["median", "p95"] {
                let key = format!("{name} {m} {q}");
                let got = at_reference[key.as_str()];
                match st[q].as_f64() {
                    Some(v) => assert_eq!(got, v, "{key}"),
                    None => assert!(got.is_nan(), "{key}: {got}"),
                }
                compared += 1;
            }
        }
    }
    assert!(compared > 2 * 2 * 20, "{compared} statistics compared");
}
