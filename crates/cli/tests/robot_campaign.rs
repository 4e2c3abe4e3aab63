//! `uam campaign` on robot files, through the real binary:
//!
//! - a shortened copy of the shipped `campaigns/quad-arm3-robustness.toml` (4 cases): the
//!   result folder with the robot's metric names (per channel by name), every run
//!   completed, summary and figures; byte-identical with one thread and as shards merged;
//! - a link's mass written back at its built value gives the very records of the campaign
//!   without it, and a heavier one other records (the plant changes, the run sees it);
//! - the campaign's `robot` key swaps the plant: the same scenario on `hextilt-arm5` and on
//!   `hex-arm5-parallel` (the same URDF) under generalized actuation, which does not use the
//!   rotors, gives the same errors, and the layouts' own thrusts;
//! - bad input exits 2 with `file:line:col`, the field and the rule: a link the robot lacks
//!   (its links listed), a channel it lacks, a quantity of a link that cannot be varied, a
//!   robot the base scenario cannot fly.

mod support;

use std::path::{Path, PathBuf};
use support::{assert_same_files, line_of, read_text, uam_fails, uam_ok};
use uam_test_support::repo;

/// The campaign file `name` of the repository, with its `base` and `robot` made absolute
/// and `runs` replaced, written to `dir/campaign.toml`.
fn shortened(dir: &Path, name: &str, runs: usize) -> PathBuf {
    let src = repo::path("campaigns").join(name);
    let mut doc: toml::Table = read_text(&src).parse().unwrap();
    for key in ["base", "robot"] {
        if let Some(p) = doc.get(key).and_then(|v| v.as_str()) {
            let full = repo::path("campaigns").join(p);
            doc.insert(key.into(), full.to_string_lossy().into_owned().into());
        }
    }
    doc.insert("runs".into(), (runs as i64).into());
    let out = dir.join("campaign.toml");
    std::fs::write(&out, toml::to_string(&doc).unwrap()).unwrap();
    out
}

/// Runs `uam campaign FILE --out OUT --quiet EXTRA...` in `dir` (exit 0).
fn campaign(dir: &Path, file: &str, out: &str, extra: &[&str]) -> String {
    let mut args = vec!["campaign", file, "--out", out, "--quiet"];
    args.extend(extra);
    uam_ok(dir, &args)
}

/// The rows of a `runs.csv` as (header, rows of cells).
fn runs_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = read_text(path);
    let mut lines = text.lines();
    let split = |l: &str| l.split(',').map(String::from).collect::<Vec<_>>();
    let header = split(lines.next().unwrap());
    (header, lines.map(split).collect())
}

#[test]
fn shipped_quad_campaign_shortened() {
    let dir = tempfile::tempdir().unwrap();
    shortened(dir.path(), "quad-arm3-robustness.toml", 4);
    let out = campaign(dir.path(), "campaign.toml", "out", &[]);
    assert!(out.contains("8 runs (4 cases x 2 controllers)"), "{out}");
    let res = dir.path().join("out/quad-arm3-robustness");
    let (header, rows) = runs_csv(&res.join("runs.csv"));
    for col in [
        "robot.links.upper_arm.mass",
        "pos_rmse",
        "pos_max_arm",
        "tilt_max_payload",
        "time_at_limit",
        "turret_yaw_rmse",
        "shoulder_pitch_max",
        "elbow_pitch_rmse",
        "z_max",
    ] {
        assert!(
            header.iter().any(|h| h == col),
            "no column {col}: {header:?}"
        );
    }
    assert_eq!(rows.len(), 8);
    let status = header.iter().position(|h| h == "status").unwrap();
    let pos = header.iter().position(|h| h == "pos_max").unwrap();
    let controller = header.iter().position(|h| h == "controller").unwrap();
    for r in &rows {
        assert_eq!(r[status], "completed", "{r:?}");
        // The base held within 1 m by PD, and moved at all (a run that did nothing is 0);
        // NTSTW's [P] gains let it wander in the gusts, lag and noise (these four cases:
        // 0.13 to 1.73 m), within 3 m.
        let e: f64 = r[pos].parse().unwrap();
        let bound = if r[controller] == "PD" { 1.0 } else { 3.0 };
        assert!(e > 1e-4 && e < bound, "pos_max {e}: {r:?}");
    }
    let summary = read_text(&res.join("summary.md"));
    for s in [
        "| NTSTW",
        "| PD",
        "pos_rmse (m) median / p95",
        "pos_max_arm (m)",
    ] {
        assert!(summary.contains(s), "summary.md lacks {s}:\n{summary}");
    }
    for f in [
        "figures/pos_max_arm.png",
        "figures/envelope.png",
        "index.html",
    ] {
        assert!(res.join(f).is_file(), "no {f}");
    }
    // One thread, and two shards merged: the same folder, byte for byte.
    campaign(dir.path(), "campaign.toml", "one", &["--threads", "1"]);
    assert_same_files(&res, &dir.path().join("one/quad-arm3-robustness"));
    campaign(dir.path(), "campaign.toml", "s1", &["--shard", "1/2"]);
    campaign(dir.path(), "campaign.toml", "s2", &["--shard", "2/2"]);
    uam_ok(
        dir.path(),
        &[
            "campaign",
            "merge",
            "s2/quad-arm3-robustness",
            "s1/quad-arm3-robustness",
            "--out",
            "merged",
        ],
    );
    assert_same_files(&res, &dir.path().join("merged/quad-arm3-robustness"));
}

/// The shipped scenario `src` (relative to the repository) shortened to `duration` (s),
/// its payload at `payload` (s), its window `arm` on `[0.5, duration - 0.5]` and its robot
/// path absolute, written to `dir/base.toml`.
fn short_base(dir: &Path, src: &str, duration: f64, payload: f64) {
    let src = repo::path(src);
    let mut doc: toml::Table = read_text(&src).parse().unwrap();
    let robot = doc["robot"].as_str().unwrap().to_string();
    let full = src.parent().unwrap().join(robot);
    doc.insert("robot".into(), full.to_string_lossy().into_owned().into());
    doc.insert("duration".into(), duration.into());
    doc["events"].as_array_mut().unwrap()[0]
        .as_table_mut()
        .unwrap()
        .insert("time".into(), payload.into());
    let window = format!(
        "windows = [{{ name = \"arm\", start = 0.5, end = {} }}]",
        duration - 0.5
    );
    let w: toml::Table = window.parse().unwrap();
    doc.insert("metrics".into(), toml::Value::Table(w));
    // Without the effects: these tests compare campaigns of other variations, whose cases'
    // seeds (drawn after the varied values) differ, and so would their noise and gusts.
    doc.remove("effects");
    std::fs::write(dir.join("base.toml"), toml::to_string(&doc).unwrap()).unwrap();
}

/// A campaign of 3 cases on `dir/base.toml`, PD only, the payload's time varied, with
/// `vary` appended.
fn quad_campaign(name: &str, vary: &str) -> String {
    format!(
        r#"name = "{name}"
base = "base.toml"
runs = 3
seed = 5
steady_from = 0.5
controllers = [{{ name = "PD", law = "pd", actuation = "generalized" }}]

[[vary]]
target = "events[0].time"
dist = {{ kind = "uniform", low = 1.0, high = 2.0 }}
{vary}"#
    )
}

/// The metric columns of a `runs.csv` (after `reason`).
fn metrics_of(path: &Path) -> Vec<Vec<String>> {
    let (header, rows) = runs_csv(path);
    let from = header.iter().position(|h| h == "reason").unwrap() + 1;
    rows.into_iter().map(|r| r[from..].to_vec()).collect()
}

#[test]
fn a_link_mass_moves_the_plant() {
    // The model's links: the gripper fixed to the forearm counts in its mass.
    let robot = uam_config::load_robot(&repo::path("robots/quad-arm3.toml")).unwrap();
    let mass = |n: &str| {
        let d = &robot.description;
        d.links.iter().find(|l| l.name == n).map(|l| l.mass)
    };
    assert_eq!(mass("upper_arm"), Some(0.2));
    assert!((mass("forearm").unwrap() - 0.2).abs() < 1e-12);
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    short_base(d, "campaigns/quad-arm3-base.toml", 3.0, 1.5);
    let at = |m: &str| {
        format!(
            "\n[[vary]]\ntarget = \"robot.links.upper_arm.mass\"\ndist = {{ kind = \"choice\", \
             values = [{m}] }}\n"
        )
    };
    for (name, vary) in [
        ("plain", String::new()),
        ("built", at("0.2")),
        ("heavy", at("0.3")),
    ] {
        std::fs::write(d.join(format!("{name}.toml")), quad_campaign(name, &vary)).unwrap();
        campaign(d, &format!("{name}.toml"), "out", &["--no-figures"]);
    }
    let plain = metrics_of(&d.join("out/plain/runs.csv"));
    let built = metrics_of(&d.join("out/built/runs.csv"));
    let heavy = metrics_of(&d.join("out/heavy/runs.csv"));
    assert_eq!(plain.len(), 3);
    assert_eq!(plain, built, "the built mass written back changes the runs");
    for (a, b) in plain.iter().zip(&heavy) {
        // pos_rmse differs: the heavier upper arm pulls the base further while it swings.
        assert_ne!(a[0], b[0], "a 50 % heavier upper arm changes nothing");
        assert_eq!(a.len(), b.len());
    }
}

#[test]
fn the_robot_key_swaps_the_plant() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    short_base(d, "scenarios/hextilt-arm5-compare.toml", 2.0, 1.2);
    for robot in ["hextilt-arm5", "hex-arm5-parallel"] {
        let text = format!(
            r#"name = "{robot}"
base = "base.toml"
robot = "{}"
runs = 2
seed = 1
steady_from = 0.5
controllers = [{{ name = "PD", law = "pd", actuation = "generalized" }}]

[[vary]]
target = "events[0].mass"
dist = {{ kind = "uniform", low = 0.0, high = 0.1 }}

[[vary]]
target = "robot.links.arm_link3.mass"
dist = {{ kind = "uniform", low = 0.1, high = 0.14 }}
"#,
            repo::path("robots").join(format!("{robot}.toml")).display()
        );
        std::fs::write(d.join(format!("{robot}.toml")), text).unwrap();
        campaign(d, &format!("{robot}.toml"), "out", &["--no-figures"]);
    }
    let (ha, a) = runs_csv(&d.join("out/hextilt-arm5/runs.csv"));
    let (hb, b) = runs_csv(&d.join("out/hex-arm5-parallel/runs.csv"));
    assert_eq!((ha.clone(), a.len()), (hb, 2));
    // Generalized actuation applies U to the coordinates: the rotors' axes do not move the
    // robot, every error is the same; the thrusts that would give U are the layout's own.
    let col = |n: &str| ha.iter().position(|h| h == n).unwrap();
    let thrusts = [col("effort_rotors"), col("rotor_tv")];
    for (ra, rb) in a.iter().zip(&b) {
        for k in 0..ra.len() {
            if thrusts.contains(&k) {
                assert_ne!(ra[k], rb[k], "{}: the same thrusts on both layouts", ha[k]);
            } else {
                assert_eq!(ra[k], rb[k], "{}", ha[k]);
            }
        }
    }
    let fa = read_text(&d.join("out/hextilt-arm5/campaign.json"));
    let fb = read_text(&d.join("out/hex-arm5-parallel/campaign.json"));
    assert_ne!(fa, fb, "the two robots' campaigns have one fingerprint");
}

/// `uam campaign` of `text` (written to `dir/bad.toml`) exits 2; its stderr.
fn bad(dir: &Path, text: &str) -> String {
    std::fs::write(dir.join("bad.toml"), text).unwrap();
    uam_fails(dir, &["campaign", "bad.toml", "--out", "out", "--quiet"], 2)
}

#[test]
fn bad_targets_exit_2_with_the_place() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    short_base(d, "campaigns/quad-arm3-base.toml", 3.0, 1.5);
    let vary = |t: &str| {
        quad_campaign(
            "bad",
            &format!(
                "\n[[vary]]\ntarget = \"{t}\"\ndist = {{ kind = \"uniform\", low = 0.1, high = 0.2 }}\n"
            ),
        )
    };
    let text = vary("robot.links.elbow.mass");
    let err = bad(d, &text);
    let line = line_of(&text, "robot.links.elbow.mass");
    assert!(
        err.contains(&format!("bad.toml:{line}:10: field `vary[1].target`")),
        "{err}"
    );
    assert!(
        err.contains("no link `elbow` in robot `quad-arm3`: its links are base_link, turret, upper_arm, forearm"),
        "{err}"
    );
    let text = vary("robot.links.forearm.length");
    let err = bad(d, &text);
    assert!(err.contains("a link's `length` cannot be varied"), "{err}");
    let text = vary("initial.xi.wrist");
    let err = bad(d, &text);
    let line = line_of(&text, "initial.xi.wrist");
    assert!(
        err.contains(&format!("bad.toml:{line}:10: field `vary[1].target`")),
        "{err}"
    );
    assert!(
        err.contains("no channel `wrist` in this robot: its channels are x, y, z, phi, theta, psi, turret_yaw, shoulder_pitch, elbow_pitch"),
        "{err}"
    );
    // The quad's base on a robot of other joints.
    let text = format!(
        "name = \"bad\"\nbase = \"base.toml\"\nrobot = \"{}\"\nruns = 1\n",
        repo::path("robots/hextilt-arm5.toml").display()
    );
    let err = bad(d, &text);
    assert!(err.contains("bad.toml:3:9: field `robot`"), "{err}");
    assert!(err.contains("no joint `turret_yaw`"), "{err}");
}
