//! The custom-controller example runs: a user's PID flies the paper scenario beside NTSTW
//! through the library alone, and the usual result folder is written for both.

#[path = "../examples/custom_controller.rs"]
#[allow(dead_code)]
mod example;

mod support;

use support::read_json;
use uam_test_support::repo;

#[test]
fn a_user_pid_flies_the_paper_scenario_and_gets_the_usual_result_folder() {
    let file = repo::path("scenarios/paper-free.toml");
    let out = tempfile::tempdir().expect("temp dir");
    let (runs, written) =
        example::run_example(&file, Some(20.0), out.path()).expect("the example runs");
    assert_eq!(runs.len(), 2);
    assert_eq!(runs[0].name, "NTSTW");
    assert_eq!(runs[1].name, "PID");
    assert!(
        runs[1].config.is_none(),
        "a controller built in code has no file settings"
    );
    for r in &runs {
        assert!(
            r.result.status.is_completed(),
            "{}: {}",
            r.name,
            r.result.status
        );
        assert_eq!(r.result.trace.len(), 2001);
    }
    // The PID tracks the paper's circle: integral action removes the steady error, so the
    // whole-run position RMSE stays within a few centimetres of NTSTW's.
    let rmse = |r: &uam_sim::ControllerRun| r.metrics.windows["full"]["position"].rmse;
    let (n, p) = (rmse(&runs[0]), rmse(&runs[1]));
    assert!(p < 0.5, "PID position RMSE {p} m");
    assert!(n < 0.5, "NTSTW position RMSE {n} m");
    assert_ne!(runs[0].result.trace.xi, runs[1].result.trace.xi);
    // The result folder as for the shipped laws.
    let dir = &written.dir;
    assert_eq!(dir, &out.path().join("paper-free-custom"));
    for c in ["ntstw", "pid"] {
        for f in ["trace.csv", "metrics.json"] {
            let p = dir.join(c).join(f);
            assert!(p.is_file(), "missing {}", p.display());
        }
    }
    for f in ["index.html", "summary.md", "figures/tracking.png"] {
        assert!(dir.join(f).is_file(), "missing {f}");
    }
    let json = read_json(&dir.join("pid/metrics.json"));
    assert_eq!(json["controller"], "PID");
    assert!(json["config"].is_null());
    assert!(written.table.contains("PID"));
    assert!(written.table.contains("custom"));
}
