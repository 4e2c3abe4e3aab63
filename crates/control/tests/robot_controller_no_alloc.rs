//! `RobotController::update` does not touch the heap: 500 steps of NTSTW, ANTSTW, PD and TSM
//! on the hextilt with its arm (11 coordinates) in the `generalized` and `rotors` modes and on
//! the same robot with parallel rotors (the tilt cascade) make zero heap allocations (counted
//! by `uam-test-support`'s counting allocator; the same loop with one deliberate allocation
//! per step counts at least 500, so the count is live).

#[path = "../../model/tests/common/mod.rs"]
mod robots;

use nalgebra::Vector3;
use std::hint::black_box;
use uam_control::{
    build_robot_controller, ActuationMode, ControllerConfig, LawKind, RobotController,
    RobotReference,
};
use uam_model::robot::{DofVector, RobotModel};
use uam_test_support::alloc::count;

uam_test_support::count_allocations!();

fn run(c: &mut dyn RobotController, d: usize, steps: usize, leak: bool) -> f64 {
    let mut sum = 0.0;
    let mut target = DofVector::zeros(d);
    target[2] = 1.0;
    let reference = RobotReference::constant(target);
    for k in 0..steps {
        let s = (k % 13) as f64 / 13.0 - 0.5;
        let mut xi = DofVector::zeros(d);
        let mut xi_dot = DofVector::zeros(d);
        for i in 0..d {
            xi[i] = 0.05 * s * (i as f64 + 1.0).sin();
            xi_dot[i] = 0.1 * s * (i as f64).cos();
        }
        xi[2] += 1.0;
        let out = c.update(k as f64 * 0.01, black_box(&xi), &xi_dot, &reference);
        sum += black_box(out.generalized_force[2]);
        if leak {
            black_box(vec![sum; 2]);
        }
    }
    sum
}

#[test]
fn updates_make_no_heap_allocation() {
    let tilted = RobotModel::new(&robots::hextilt_arm5()).expect("valid");
    let mut flat_d = robots::hextilt_arm5();
    for r in &mut flat_d.rotors {
        r.axis = Vector3::z_axis();
    }
    let flat = RobotModel::new(&flat_d).expect("valid");
    for (model, mode) in [
        (&tilted, ActuationMode::Generalized),
        (&tilted, ActuationMode::Rotors),
        (&flat, ActuationMode::Rotors),
    ] {
        for law in [LawKind::Ntstw, LawKind::Antstw, LawKind::Pd, LawKind::Tsm] {
            let mut cfg = ControllerConfig::new("c", law);
            cfg.actuation = mode;
            let mut c = build_robot_controller(&cfg, model, 0.01).expect("valid");
            let d = model.dof();
            run(c.as_mut(), d, 10, false);
            assert_eq!(
                count(|| {
                    black_box(run(c.as_mut(), d, 500, false));
                }),
                0,
                "{mode:?} {law:?}"
            );
            assert!(
                count(|| {
                    black_box(run(c.as_mut(), d, 500, true));
                }) >= 500,
                "the counter counts"
            );
        }
    }
}
