//! The cost of one `RobotController::update` on the hextilt with its five-joint arm (11
//! coordinates, 6 rotors), for callgrind:
//! `valgrind --tool=callgrind target/release/examples/robot_controller MODE LAW N`
//! with `MODE` `generalized`, `rotors` (fully actuated: the body wrench through the
//! allocator) or `flat` (the same robot with parallel rotors: the tilt cascade), `LAW`
//! `ntstw`, `antstw`, `pd` or `tsm`, and `N` updates; the instructions of `N = 1000` minus
//! those of `N = 0`, over 1000, are the cost of one.

use nalgebra::Vector3;
use std::hint::black_box;
use uam_control::{
    build_robot_controller, ActuationMode, ControllerConfig, LawKind, RobotReference,
};
use uam_model::robot::{DofVector, RobotModel};

#[path = "../../model/tests/common/mod.rs"]
mod robots;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = args.get(1).map_or("rotors", String::as_str);
    let law = match args.get(2).map_or("ntstw", String::as_str) {
        "antstw" => LawKind::Antstw,
        "pd" => LawKind::Pd,
        "tsm" => LawKind::Tsm,
        _ => LawKind::Ntstw,
    };
    let n: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(1000);
    let mut d = robots::hextilt_arm5();
    if mode == "flat" {
        for r in &mut d.rotors {
            r.axis = Vector3::z_axis();
        }
    }
    let model = RobotModel::new(&d).expect("valid robot");
    let mut cfg = ControllerConfig::new("c", law);
    if mode == "generalized" {
        cfg.actuation = ActuationMode::Generalized;
    }
    let mut c = build_robot_controller(&cfg, &model, 0.01).expect("valid");
    let dof = model.dof();
    let mut target = DofVector::zeros(dof);
    target[2] = 1.0;
    let reference = RobotReference::constant(target);
    let mut sum = 0.0;
    // States near hover that vary from call to call.
    for k in 0..n {
        let s = (k % 11) as f64 / 10.0 - 0.5;
        let mut xi = DofVector::zeros(dof);
        let mut xi_dot = DofVector::zeros(dof);
        for i in 0..dof {
            xi[i] = 0.05 * s * (i as f64 + 1.0).sin();
            xi_dot[i] = 0.1 * s * (i as f64).cos();
        }
        xi[2] += 1.0;
        let out = c.update(k as f64 * 0.01, black_box(&xi), &xi_dot, &reference);
        sum += out.generalized_force[2];
    }
    println!("{mode} {law:?}: {n} updates, sum {sum}");
}
