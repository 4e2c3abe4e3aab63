//! Proves that stepping the plant does not touch the heap: 1000 RK4 steps of 1 ms of the
//! [`Plant`] (full model, actuator inputs, payload), taken both with `rk4_step` and with
//! `Integrator::advance`, make zero heap allocations.
//!
//! How allocations are counted (choice): the workspace forbids `unsafe` code
//! (`unsafe_code = "forbid"`, which no `#[allow]` can lift), and a counting
//! `#[global_allocator]` needs an `unsafe impl GlobalAlloc`. So this test runs its own binary
//! under Valgrind's memcheck, which counts every `malloc`/`realloc`, once stepping 0 times and
//! once stepping 1000 times (the helper test `child_steps`, which exits the process as soon
//! as it has stepped, so the harness does the same work in both runs), and asserts that the
//! totals are equal (on a mismatch, the smallest of up to three runs each). A third run that allocates on purpose in every step must show those
//! allocations, so the method cannot pass by counting nothing.
//!
//! Without Valgrind on the machine the test prints that it is skipped and passes.

use std::hint::black_box;
use std::process::Command;
use uam_model::{Inputs, Mixer, Model, Params, Vector8};
use uam_sim::plant::join;
use uam_sim::{rk4_step, Integrator, IntegratorKind, Plant, PlantInput};

const STEPS_VAR: &str = "UAM_NO_ALLOC_STEPS";
const LEAK_VAR: &str = "UAM_NO_ALLOC_LEAK";

/// Helper run by [`rk4_steps_do_not_allocate`] in a child process: takes
/// `$UAM_NO_ALLOC_STEPS` RK4 steps with `rk4_step` and as many with `Integrator::advance`,
/// then exits the process. Does nothing when the variable is not set.
#[test]
#[ignore = "helper, run under Valgrind by rk4_steps_do_not_allocate"]
fn child_steps() {
    let Ok(n) = std::env::var(STEPS_VAR) else {
        return;
    };
    let n: usize = match n.parse() {
        Ok(n) => n,
        Err(e) => panic!("{STEPS_VAR}={n}: {e}"),
    };
    let leak = std::env::var_os(LEAK_VAR).is_some();
    // The harness runs this test on a thread of its own while its main thread goes to wait
    // for the result, allocating as it does; let it get there first, so that every run
    // exits with the harness in the same state (without this pause, counts differ by ~4).
    std::thread::sleep(std::time::Duration::from_millis(300));
    let p = Params::default();
    let model = Model::new(&p).with_payload(0.025);
    let plant = Plant::new(
        &model,
        Mixer::new(&p),
        PlantInput::Actuators(Inputs::from_column_slice(&[
            5.15, 5.25, 5.2, 5.2, 0.01, -0.002,
        ])),
        Vector8::from_column_slice(&[0.1, -0.2, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0]),
        None,
    );
    let mut x = join(
        &Vector8::from_column_slice(&[0.0, 0.0, 1.0, 0.1, -0.15, 0.3, 0.2, -0.1]),
        &Vector8::from_column_slice(&[0.06, -0.03, 0.09, 0.12, -0.09, 0.06, 0.3, -0.24]),
    );
    let h = 1e-3;
    for k in 0..n {
        x = rk4_step(&plant, k as f64 * h, black_box(&x), h);
        if leak {
            black_box(vec![k as u8; 16]);
        }
    }
    let mut integ = Integrator::new(IntegratorKind::Rk4 { step: h });
    let mut count = 0usize;
    let out = integ.advance(&plant, 0.0, &x, n as f64 * h, |_, _| count += 1);
    let ok = out.is_ok()
        && count == n
        && out
            .map(|x| x.iter().all(|v| v.is_finite()))
            .unwrap_or(false);
    black_box(&x);
    // Exit here, before the harness reports, so that runs with different `n` do identical
    // work outside the stepping; the exit code tells the parent the steps went well.
    std::process::exit(if ok { 0 } else { 3 });
}

/// Runs `child_steps` under memcheck with `steps` steps; returns the total number of heap
/// allocations of the process.
fn allocations(steps: usize, leak: bool) -> u64 {
    let exe = match std::env::current_exe() {
        Ok(e) => e,
        Err(e) => panic!("cannot find the test binary: {e}"),
    };
    let mut cmd = Command::new("valgrind");
    cmd.args(["--tool=memcheck", "--leak-check=no", "--error-exitcode=0"])
        .arg(&exe)
        .args([
            "child_steps",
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
    let out = match cmd.output() {
        Ok(o) => o,
        Err(e) => panic!("running valgrind: {e}"),
    };
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.code() == Some(0),
        "child ({steps} steps) failed: {:?}\n{log}",
        out.status
    );
    let line = log
        .lines()
        .find(|l| l.contains("total heap usage:"))
        .unwrap_or_else(|| panic!("no heap summary in valgrind's output:\n{log}"));
    let count = line
        .split("total heap usage:")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .map(|s| s.replace(',', ""))
        .and_then(|s| s.parse::<u64>().ok());
    match count {
        Some(c) => c,
        None => panic!("cannot read the allocation count in {line:?}"),
    }
}

#[test]
fn rk4_steps_do_not_allocate() {
    let have_valgrind = Command::new("valgrind")
        .arg("--version")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !have_valgrind {
        eprintln!("SKIPPED rk4_steps_do_not_allocate: valgrind is not installed");
        return;
    }
    // Valgrind and the harness may vary by a few allocations from run to run on a loaded
    // machine (not seen here, but seen by the sibling test of uam-control): on a mismatch,
    // repeat both runs and compare the smallest counts. One allocation per step would add
    // 2000 to every stepped run, so repeating cannot hide it.
    let mut base = allocations(0, false);
    let mut stepped = allocations(1000, false);
    for _ in 0..2 {
        if stepped == base {
            break;
        }
        base = base.min(allocations(0, false));
        stepped = stepped.min(allocations(1000, false));
    }
    let leaky = allocations(1000, true);
    eprintln!(
        "heap allocations: {base} (0 steps), {stepped} (1000 + 1000 steps), \
         {leaky} (1000 + 1000 steps, allocating on purpose in the first 1000)"
    );
    assert_eq!(
        stepped,
        base,
        "1000 + 1000 RK4 steps made {} heap allocations",
        stepped as i64 - base as i64
    );
    // The counter sees allocations: one per step when the child allocates on purpose
    // (give or take the few by which a run may vary).
    assert!(
        leaky + 10 >= stepped + 1000,
        "counting failed: {leaky} allocations with 1000 deliberate ones, {stepped} without"
    );
}
