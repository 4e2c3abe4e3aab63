//! `uam tune` on a robot scenario: the shipped tuning of the hextilt (gains by channel name)
//! shortened to 2 generations writes its files and its best score is not worse than the
//! start's; the tuned gains are written by name and, flown on their own, score as the tuning
//! says; a channel the robot lacks and a metric that does not exist end with exit 2 and
//! `file:line:col`.
// Tests are exempt from the workspace's 80-line rule: a test reads as one sequence of steps.
#![allow(clippy::too_many_lines)]

mod support;

use support::{describe as text, read_text as read, uam_in};
use uam_test_support::repo;

/// The shipped robot tuning with its base given by absolute path and `generations` set.
fn shortened(generations: u64) -> String {
    let text = read(&repo::path("tuning/hextilt-arm5-hold-pd.toml"));
    let base = repo::path("scenarios/hextilt-arm5-hold.toml");
    let text = text.replacen(
        "base = \"../scenarios/hextilt-arm5-hold.toml\"",
        &format!("base = {:?}", base.display().to_string()),
        1,
    );
    assert!(text.contains("generations = 8"), "{text}");
    text.replacen(
        "generations = 8",
        &format!("generations = {generations}"),
        1,
    )
}

fn setup(tune: &str) -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("tune.toml"), tune).unwrap();
    d
}

#[test]
fn the_shipped_robot_tuning_shortened_writes_its_files_and_does_not_get_worse() {
    let tune = shortened(2);
    let d = setup(&tune);
    let o = uam_in(d.path(), &["tune", "tune.toml", "--out", "out", "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let out = d.path().join("out/hextilt-arm5-hold-pd");
    for f in [
        "best.toml",
        "history.csv",
        "checkpoint.json",
        "summary.md",
        "index.html",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    // The gains by the robot's channel names.
    let best = read(&out.join("best.toml"));
    for name in ["arm_shoulder", "arm_wrist_pitch", "kp", "kd"] {
        assert!(best.contains(name), "{name} not in {best}");
    }
    let hist = read(&out.join("history.csv"));
    assert_eq!(hist.lines().count(), 1 + 2, "{hist}");
    let summary = read(&out.join("summary.md"));
    assert!(
        summary.contains("kp[arm_shoulder,arm_elbow]")
            && summary.contains("windows.motion.position.rmse")
            && summary.contains("The base's and the tuned gains on hextilt-arm5-hold"),
        "{summary}"
    );

    // The library: the same file, the start's score and the best's.
    let path = d.path().join("tune.toml");
    let t = uam_tune::Tuning::from_text(&path, &tune).unwrap_or_else(|e| panic!("{e:?}"));
    assert_eq!(t.n_cases(), 1);
    assert_eq!(t.channels.len(), 11);
    assert_eq!(
        t.channels[6..],
        [
            "arm_yaw",
            "arm_shoulder",
            "arm_elbow",
            "arm_wrist_roll",
            "arm_wrist_pitch"
        ]
    );
    let outcome = t
        .run(None, &|| (), |_, _| true)
        .expect("runs")
        .expect("every stage ran");
    let reference = t.measure_base();
    let scoring = t.scoring(0);
    let start_cfg = t.config(&t.start_values());
    let start = t.score(
        &start_cfg,
        &t.measure(&t.start_values()),
        &reference,
        &scoring,
    );
    let best_values = &outcome.stages[0].best;
    let best_cfg = t.config(best_values);
    let best_score = t.score(&best_cfg, &t.measure(best_values), &reference, &scoring);
    assert!(start.total.is_finite() && start.diverged == 0, "{start:?}");
    assert!(
        best_score.total <= start.total,
        "{} > {}",
        best_score.total,
        start.total
    );
    assert_eq!(best_score.total, outcome.stages[0].best_f);
    // The best gains differ from the start (two generations of 8 found something better) and
    // a channel not free keeps its default: z's kd, the roll's kp.
    assert!(
        best_score.total < start.total,
        "no improvement in 2 generations"
    );
    let names = &t.channels;
    let kd = best_cfg
        .kd
        .as_ref()
        .unwrap()
        .resolve("kd", names, &[0.0; 11])
        .unwrap();
    assert_eq!(kd[2], 3.0);
    assert_eq!(kd[1], kd[0]);
    assert_eq!(kd[7], kd[8]);
    let kp = best_cfg
        .kp
        .as_ref()
        .unwrap()
        .resolve("kp", names, &[0.0; 11])
        .unwrap();
    assert_eq!(kp[3], 64.0);
    assert_eq!(kp[6], kp[9]);
    assert_eq!(kp[6], kp[10]);
}

#[test]
fn a_channel_the_robot_lacks_and_a_missing_metric_are_exit_2_with_file_line_column() {
    let tune = shortened(1);
    let cases: Vec<(String, &str, &str, &str)> = vec![
        (
            tune.replacen(
                "channel = [\"arm_shoulder\", \"arm_elbow\"]",
                "channel = [\"arm_shoulder\", \"elbow\"]",
                1,
            ),
            "free[3].channel[1]",
            "\"elbow\"",
            "is not a channel of the robot: an index 0-10 or one of x, y, z, phi, theta, psi, \
             arm_yaw, arm_shoulder, arm_elbow, arm_wrist_roll, arm_wrist_pitch",
        ),
        (
            tune.replacen(
                "\"windows.motion.arm_elbow.rmse\"",
                "\"windows.motion.eta2.rmse\"",
                1,
            ),
            "objective[1].metric[2]",
            "eta2",
            "is not a metric",
        ),
    ];
    for (tune, field, on_line, words) in cases {
        let d = setup(&tune);
        let o = uam_in(d.path(), &["tune", "tune.toml", "--out", "out"]);
        let msg = text(&o);
        assert_eq!(o.status.code(), Some(2), "{field}: {msg}");
        let line = tune
            .lines()
            .position(|l| l.contains(on_line))
            .expect("the edited line")
            + 1;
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
