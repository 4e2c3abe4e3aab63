//! `uam run --duration` on a scenario that expects a divergence later than the new end:
//! completing is then no failure (exit 0), and the output says why.
use std::path::Path;
use std::process::Command;

#[test]
fn shortened_printed_scenario_is_not_a_failure() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scen = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-printed.toml");
    let out = Command::new(env!("CARGO_BIN_EXE_uam"))
        .args(["run", scen.to_str().unwrap(), "--duration", "2", "--out"])
        .arg(dir.path())
        .output()
        .expect("run uam");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("NTSTW (printed): completed; the scenario expects a divergence"),
        "{stdout}"
    );
}
