//! A run that fails is a result: it ends with a status and its trace up to that
//! point, the CLI writes everything it has, says what happened and exits 1.

mod support;

use std::path::Path;
use support::{read_json, read_text, uam_fails};
use uam_test_support::repo;

/// The `t` column of a CSV (the first one).
fn times(path: &Path) -> Vec<f64> {
    let text = read_text(path);
    let mut lines = text.lines();
    assert!(lines.next().unwrap().starts_with("t,"));
    lines
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect()
}

#[test]
fn a_diverging_run_writes_its_trace_and_exits_1() {
    // PD gains far too stiff for a 10 ms loop: the attitude leaves its limit within a
    // second. Beside it, a controller that holds the vehicle.
    let dir = tempfile::tempdir().unwrap();
    let params = repo::path("params/default.toml");
    let text = format!(
        r#"name = "diverging"
plant_params = {params:?}
duration = 5.0

[[controllers]]
name = "PD stiff"
law = "pd"
kp = 1e6
kd = 1e3

[[controllers]]
name = "PD"
law = "pd"

[metrics]
windows = []
"#
    );
    std::fs::write(dir.path().join("div.toml"), text).unwrap();
    let stderr = uam_fails(dir.path(), &["run", "div.toml", "--out", "out"], 1);
    assert!(
        stderr.contains("run failed") && stderr.contains("PD stiff") && stderr.contains("diverged"),
        "the message says what happened: {stderr}"
    );
    assert!(!stderr.contains("`PD`:"), "{stderr}");

    let res = dir.path().join("out/diverging");
    let metrics = read_json(&res.join("pd-stiff/metrics.json"));
    let status = &metrics["metrics"]["status"];
    assert_eq!(status["status"], "diverged", "{status}");
    assert!(status["reason"].is_string(), "{status}");
    let t_div = status["t"].as_f64().unwrap();
    assert!(t_div > 0.0 && t_div < 5.0, "{status}");

    // The trace: every control period from 0 up to the divergence.
    let t = times(&res.join("pd-stiff/trace.csv"));
    let ts = 0.01;
    assert_eq!(t[0], 0.0);
    let last = *t.last().unwrap();
    assert!(
        last < t_div + 1e-12 && last >= t_div - ts - 1e-9,
        "trace ends at {last}, divergence at {t_div}"
    );
    assert_eq!(t.len(), (last / ts).round() as usize + 1);
    assert!(t.windows(2).all(|w| ((w[1] - w[0]) - ts).abs() < 1e-9));
    assert!((metrics["metrics"]["duration"].as_f64().unwrap() - last).abs() < 1e-9);

    // The other run, the summary, the figures and the page are written as usual.
    let pd = read_json(&res.join("pd/metrics.json"));
    assert_eq!(pd["metrics"]["status"]["status"], "completed");
    assert_eq!(times(&res.join("pd/trace.csv")).len(), 501);
    for f in [
        "summary.md",
        "index.html",
        "figures/tracking.png",
        "figures/tracking.svg",
    ] {
        assert!(res.join(f).is_file(), "{f} written");
    }
    let summary = read_text(&res.join("summary.md"));
    assert!(summary.contains("diverged"), "{summary}");
}

#[test]
fn a_replay_that_stops_writes_the_states_so_far_and_exits_1() {
    // Thrusts of 1e308 N: their sum overflows, the state is not finite after the first step.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("in.csv"),
        "t,u1,u2,u3,u4,tau1,tau2\n0,1e308,1e308,1e308,1e308,0,0\n1,1e308,1e308,1e308,1e308,0,0\n",
    )
    .unwrap();
    let stderr = uam_fails(
        dir.path(),
        &["replay", "--inputs", "in.csv", "--out", "states.csv"],
        1,
    );
    assert!(stderr.contains("replay stopped"), "{stderr}");
    let t = times(&dir.path().join("states.csv"));
    assert!(!t.is_empty() && *t.last().unwrap() < 1.0, "{t:?}");
}
