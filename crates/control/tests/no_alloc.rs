//! `Controller::update` does not touch the heap: 1000 steps of every law in both actuation
//! modes make zero heap allocations.
//!
//! How allocations are counted (the method of `uam-sim`'s `tests/no_alloc.rs`): the workspace
//! forbids `unsafe` code, which a counting `#[global_allocator]` needs, so this test runs its
//! own binary under Valgrind's memcheck, which counts every `malloc`/`realloc`: once stepping
//! 0 times and once 1000 times (the helper `child_updates`, which builds the same controllers
//! in both runs and exits as soon as it has stepped), and asserts that the totals are equal up
//! to the few allocations by which the rest of the process varies between runs.
//! A third run that allocates on purpose in every step must show those allocations, so the
//! method cannot pass by counting nothing. Without Valgrind the test says it is skipped.

use std::hint::black_box;
use std::process::Command;
use uam_control::{build_controller, ActuationMode, ControllerConfig, LawKind, ReferenceSample};
use uam_model::{Params, Vector8};

const STEPS_VAR: &str = "UAM_CONTROL_NO_ALLOC_STEPS";
const LEAK_VAR: &str = "UAM_CONTROL_NO_ALLOC_LEAK";

/// Helper run by [`updates_do_not_allocate`] in a child process.
#[test]
#[ignore = "helper, run under Valgrind by updates_do_not_allocate"]
fn child_updates() {
    let Ok(n) = std::env::var(STEPS_VAR) else {
        return;
    };
    let n: usize = n.parse().unwrap_or_else(|e| panic!("{STEPS_VAR}={n}: {e}"));
    let leak = std::env::var_os(LEAK_VAR).is_some();
    let params = Params::default();
    let mut controllers = Vec::new();
    for law in [LawKind::Ntstw, LawKind::Antstw, LawKind::Pd, LawKind::Tsm] {
        for mode in [ActuationMode::Rotors, ActuationMode::Generalized] {
            let mut cfg = ControllerConfig::new("c", law);
            cfg.actuation = mode;
            controllers
                .push(build_controller(&cfg, &params, 0.01).expect("valid controller settings"));
        }
    }
    let xi = Vector8::from_column_slice(&[0.45, 0.12, 2.9, 0.02, -0.015, 0.01, 0.2, -0.1]);
    let xi_dot = Vector8::from_column_slice(&[-0.1, 0.24, 0.6, 0.05, -0.03, 0.01, 0.3, 0.2]);
    let r = ReferenceSample::constant(Vector8::from_column_slice(&[
        0.5, 0.1, 3.0, 0.0, 0.0, 0.0, 0.25, 0.0,
    ]));
    let mut ok = true;
    for k in 0..n {
        for c in controllers.iter_mut() {
            let out = c.update(k as f64 * 0.01, black_box(&xi), black_box(&xi_dot), &r);
            ok &= out.actuators.iter().all(|v| v.is_finite());
            black_box(out);
        }
        if leak {
            black_box(vec![k as u8; 16]);
        }
    }
    std::process::exit(if ok { 0 } else { 3 });
}

fn allocations(steps: usize, leak: bool) -> u64 {
    let exe = std::env::current_exe().expect("test binary");
    let mut cmd = Command::new("valgrind");
    cmd.args(["--tool=memcheck", "--leak-check=no", "--error-exitcode=0"])
        .arg(&exe)
        .args([
            "child_updates",
            "--exact",
            "--ignored",
            "--test-threads=1",
            "--nocapture",
        ])
        .env(STEPS_VAR, steps.to_string())
        .env_remove(LEAK_VAR);
    if leak {
        cmd.env(LEAK_VAR, "1");
    }
    let out = cmd.output().expect("running valgrind");
    let log = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(0),
        "child ({steps} steps) failed:\n{log}"
    );
    let line = log
        .lines()
        .find(|l| l.contains("total heap usage:"))
        .unwrap_or_else(|| panic!("no heap summary in valgrind's output:\n{log}"));
    line.split("total heap usage:")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .map(|s| s.replace(',', ""))
        .and_then(|s| s.parse::<u64>().ok())
        .unwrap_or_else(|| panic!("cannot read the allocation count in {line:?}"))
}

#[test]
fn updates_do_not_allocate() {
    let have_valgrind = Command::new("valgrind")
        .arg("--version")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !have_valgrind {
        eprintln!("SKIPPED updates_do_not_allocate: valgrind is not installed");
        return;
    }
    let base = allocations(0, false);
    let stepped = allocations(1000, false);
    let leaky = allocations(1000, true);
    eprintln!(
        "heap allocations: {base} (0 steps), {stepped} (8 x 1000 updates), \
         {leaky} (8 x 1000 updates and 1000 deliberate allocations)"
    );
    // The process outside the stepping (test harness, Valgrind) varies by a few allocations
    // from run to run (0 to 4 seen); one allocation per update would add 8000.
    const JITTER: u64 = 20;
    assert!(
        stepped <= base + JITTER,
        "8 x 1000 updates made {} heap allocations",
        stepped as i64 - base as i64
    );
    // The counter sees allocations: about one per step when the child allocates on purpose.
    assert!(
        leaky + JITTER >= stepped + 1000,
        "counting failed: {leaky} with 1000 deliberate allocations, {stepped} without"
    );
}
