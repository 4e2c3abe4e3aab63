//! `Controller::update` does not touch the heap: after a warm-up, 1000 updates of every law
//! (NTSTW, ANTSTW, PD, TSM) in both actuation modes (`rotors`, `generalized`) make zero heap
//! allocations.
//!
//! Counted by `uam-test-support`'s counting allocator, registered below: it counts the
//! allocations and reallocations of the thread that runs the updates, exactly. The same
//! loop with one deliberate allocation per step must count at least 1000, so the test
//! cannot pass by counting nothing; without the allocator, counting panics (the test fails,
//! it is never skipped).

use std::hint::black_box;
use uam_control::{
    build_controller, ActuationMode, Controller, ControllerConfig, LawKind, ReferenceSample,
};
use uam_model::{Params, Vector8};
use uam_test_support::alloc::count;

uam_test_support::count_allocations!();

/// Updates counted per controller.
const STEPS: usize = 1000;
/// Updates before counting.
const WARM_UP: usize = 10;

/// Every law in both actuation modes, with its label.
fn controllers() -> Vec<(String, Box<dyn Controller>)> {
    let params = Params::default();
    let mut out = Vec::new();
    for law in [LawKind::Ntstw, LawKind::Antstw, LawKind::Pd, LawKind::Tsm] {
        for mode in [ActuationMode::Rotors, ActuationMode::Generalized] {
            let mut cfg = ControllerConfig::new("c", law);
            cfg.actuation = mode;
            let c = build_controller(&cfg, &params, 0.01).expect("valid controller settings");
            out.push((format!("{law:?} ({mode:?})"), c));
        }
    }
    out
}

/// `steps` updates of `c` from step `from` on, at a state near the reference, allocating a
/// vector at each step when `leak`; asserts the outputs are finite.
fn updates(c: &mut dyn Controller, from: usize, steps: usize, leak: bool) {
    let xi = Vector8::from_column_slice(&[0.45, 0.12, 2.9, 0.02, -0.015, 0.01, 0.2, -0.1]);
    let xi_dot = Vector8::from_column_slice(&[-0.1, 0.24, 0.6, 0.05, -0.03, 0.01, 0.3, 0.2]);
    let r = ReferenceSample::constant(Vector8::from_column_slice(&[
        0.5, 0.1, 3.0, 0.0, 0.0, 0.0, 0.25, 0.0,
    ]));
    let mut finite = true;
    for k in from..from + steps {
        let out = c.update(k as f64 * 0.01, black_box(&xi), black_box(&xi_dot), &r);
        finite &= out.actuators.iter().all(|v| v.is_finite());
        black_box(out);
        if leak {
            black_box(vec![k as u8; 16]);
        }
    }
    assert!(finite, "{} gave a non-finite output", c.name());
}

#[test]
fn updates_do_not_allocate() {
    let mut made = Vec::new();
    for (label, mut c) in controllers() {
        updates(c.as_mut(), 0, WARM_UP, false);
        let n = count(|| updates(c.as_mut(), WARM_UP, STEPS, false));
        made.push((label, n));
    }
    eprintln!("heap allocations in {STEPS} updates: {made:?}");
    assert_eq!(made.len(), 8);
    let allocating: Vec<_> = made.iter().filter(|(_, n)| *n != 0).collect();
    assert!(
        allocating.is_empty(),
        "{STEPS} updates made heap allocations: {allocating:?}"
    );
}

#[test]
fn the_counter_sees_an_allocation_per_update() {
    for (label, mut c) in controllers() {
        updates(c.as_mut(), 0, WARM_UP, false);
        let n = count(|| updates(c.as_mut(), WARM_UP, STEPS, true));
        assert!(
            n >= STEPS,
            "{label}: {n} allocations counted in {STEPS} updates that allocate"
        );
    }
}
