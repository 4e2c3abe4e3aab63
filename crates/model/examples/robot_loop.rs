//! Loops the general model's forward dynamics, for instruction counts under callgrind:
//!
//! ```text
//! cargo build --release -p uam-model --example robot_loop
//! valgrind --tool=callgrind target/release/examples/robot_loop hextilt 10000
//! ```
//!
//! The first argument picks the robot and the path: `hextilt` (the 11-coordinate hexarotor
//! with a five-joint arm of `tests/common`), `axes` (the same with the arm of the shipped
//! `hextilt-arm5` robot file's shape: joint frames translated only, coordinate axes, diagonal
//! inertias), `paper` (\[P\]'s robot through the general
//! model), `fast` (\[P\]'s robot through `RobotModel::from_params`, whose forward dynamics
//! is the closed form's) or `closed` (the closed form `Model` itself); the second the number
//! of evaluations; a third argument `general` runs the general robots on the forward
//! dynamics' general path (`RobotModel::on_general_path`). Divide the instructions of the program by the evaluations after
//! subtracting a run of 0 evaluations (the start-up).

#[path = "../tests/common/mod.rs"]
mod common;

use nalgebra::Vector4;
use std::hint::black_box;
use uam_model::robot::{RobotDescription, RobotModel};
use uam_model::{Mixer, Model, Params, Vector8};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let which = args.get(1).map(String::as_str).unwrap_or("hextilt");
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(10_000);
    let mut xi = [
        0.3, -1.2, 2.5, 0.21, -0.34, 0.77, 0.62, -0.48, 0.35, -0.7, 0.9,
    ];
    let xd = [0.4, -0.3, 0.2, 0.8, -0.6, 0.5, 1.2, -0.9, 0.7, -0.4, 1.1];
    let mut sum = 0.0;

    match which {
        "hextilt" | "axes" => {
            let d = if which == "axes" {
                common::hextilt_arm5_axes()
            } else {
                common::hextilt_arm5()
            };
            let mut model = RobotModel::new(&d).expect("valid");
            if args.get(3).map(String::as_str) == Some("general") {
                model = model.on_general_path();
            }
            let w = model.rotor_wrench(&[3.0, 3.2, 3.1, 2.9, 3.05, 3.15]);
            let tau = [0.01, -0.02, 0.005, 0.003, -0.004];
            let ext = [0.0; 11];
            for k in 0..n {
                xi[0] = k as f64 * 1e-6;
                let a = model.forward_dynamics_wrench(black_box(&xi), &xd, &w, &tau, &ext);
                sum += a.expect("solve")[7];
            }
        }
        "paper" | "closed" | "fast" => {
            let p = Params::default();
            let w = Mixer::new(&p).wrench(&Vector4::new(5.0, 5.3, 5.2, 5.1));
            let general = if which == "fast" {
                RobotModel::from_params(&p).expect("valid")
            } else {
                RobotModel::new(&RobotDescription::paper(&p)).expect("valid")
            };
            let wg = general.rotor_wrench(&[5.0, 5.3, 5.2, 5.1]);
            let closed = Model::new(&p);
            let (tau, ext) = ([0.01, -0.005], [0.0; 8]);
            for k in 0..n {
                xi[0] = k as f64 * 1e-6;
                if which != "closed" {
                    let a = general.forward_dynamics_wrench(
                        black_box(&xi[..8]),
                        &xd[..8],
                        &wg,
                        &tau,
                        &ext,
                    );
                    sum += a.expect("solve")[7];
                } else {
                    let x = Vector8::from_column_slice(&xi[..8]);
                    let v = Vector8::from_column_slice(&xd[..8]);
                    let a = closed.forward_dynamics_wrench(
                        black_box(&x),
                        &v,
                        &w,
                        tau,
                        &Vector8::zeros(),
                    );
                    sum += a.expect("solve")[7];
                }
            }
        }
        other => {
            eprintln!("unknown robot `{other}` (hextilt, axes, paper, fast, closed)");
            std::process::exit(2);
        }
    }
    println!("{which}: {n} evaluations, checksum {sum}");
}
