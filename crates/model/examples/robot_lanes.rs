//! Loops the forward dynamics of four robots in lanes (`RobotModelX4`) against the same
//! evaluations one robot at a time, for instruction counts under callgrind:
//!
//! ```text
//! cargo build --release -p uam-model --example robot_lanes
//! valgrind --tool=callgrind target/release/examples/robot_lanes lanes 10000
//! valgrind --tool=callgrind target/release/examples/robot_lanes scalar 10000
//! ```
//!
//! The robot is the 11-coordinate hexarotor with the five-joint arm of the shipped
//! `hextilt-arm5` robot file's shape (`tests/common`: joint frames translated only,
//! coordinate axes, diagonal inertias), four models with different link masses and
//! payloads. The first argument is `lanes` (four states per call of
//! `RobotModelX4::forward_dynamics_packed_into`, the lockstep loops' call: the states entry
//! by entry across the lanes, the applied forces packed once) or `scalar` (the four states by each
//! model's `RobotModel::forward_dynamics_wrench_into`); the second the number of rounds
//! (four evaluations each). Instructions per evaluation: the program's instructions less a
//! run of 0 rounds (the start-up), divided by four times the rounds.

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;
use uam_model::robot::{RobotModel, RobotModelX4};
use uam_model::F64x4;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let lanes = args.get(1).map(String::as_str) != Some("scalar");
    let rounds: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(10_000);
    let d = common::hextilt_arm5_axes();
    let models: Vec<RobotModel> = (0..4)
        .map(|l| {
            let mut dl = d.clone();
            for link in &mut dl.links {
                link.mass *= 1.0 + 0.05 * l as f64;
            }
            RobotModel::new(&dl)
                .expect("valid")
                .with_payload(0.1 * (l + 1) as f64)
        })
        .collect();
    let x4 =
        RobotModelX4::new([&models[0], &models[1], &models[2], &models[3]]).expect("one structure");
    assert!(x4.in_lanes(), "the four models run in lanes");
    let mut xi = [[
        0.3, -1.2, 2.5, 0.21, -0.34, 0.77, 0.62, -0.48, 0.35, -0.7, 0.9,
    ]; 4];
    for (l, x) in xi.iter_mut().enumerate() {
        x[6] += 0.1 * l as f64;
    }
    let xd = [0.4, -0.3, 0.2, 0.8, -0.6, 0.5, 1.2, -0.9, 0.7, -0.4, 1.1];
    let w = models[0].rotor_wrench(&[3.0, 3.2, 3.1, 2.9, 3.05, 3.15]);
    let tau = [0.01, -0.02, 0.005, 0.003, -0.004];
    let ext = [0.0; 11];
    let mut out = [[0.0; 11]; 4];
    let mut x: [F64x4; 11] = std::array::from_fn(|i| F64x4(xi.map(|x| x[i])));
    let xd4: [F64x4; 11] = xd.map(|v| F64x4([v; 4]));
    let mut acc = [F64x4::default(); 11];
    let applied = x4.applied([&w; 4], [&tau; 4], [&ext; 4]);
    let mut sum = 0.0;
    for k in 0..rounds {
        if lanes {
            // The lockstep loops' layout: entry by entry across the lanes (kept so from one
            // evaluation to the next), the applied forces packed once (per segment there).
            x[0] = F64x4([k as f64 * 1e-6; 4]);
            let res = x4.forward_dynamics_packed_into(black_box(&x), &xd4, &applied, &mut acc);
            assert!(res.iter().all(Result::is_ok));
            sum += acc[7].0.iter().sum::<f64>();
        } else {
            for (l, o) in out.iter_mut().enumerate() {
                xi[l][0] = k as f64 * 1e-6;
                models[l]
                    .forward_dynamics_wrench_into(black_box(&xi[l]), &xd, &w, &tau, &ext, o)
                    .expect("solve");
            }
            sum += out.iter().map(|o| o[7]).sum::<f64>();
        }
    }
    println!("{sum}");
}
