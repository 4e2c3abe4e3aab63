//! `uam run --duration` on a scenario that expects a divergence later than the new end:
//! completing is then no failure (exit 0), and the output says why.

mod support;

use support::{run_ok, uam};
use uam_test_support::repo;

#[test]
fn shortened_printed_scenario_is_not_a_failure() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scen = repo::path("scenarios/paper-printed.toml");
    let stdout = run_ok(
        uam()
            .arg("run")
            .arg(&scen)
            .args(["--duration", "2", "--out"])
            .arg(dir.path()),
        "uam run paper-printed.toml --duration 2",
    );
    assert!(
        stdout.contains("NTSTW (printed): completed; the scenario expects a divergence"),
        "{stdout}"
    );
}
