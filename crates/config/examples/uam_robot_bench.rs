//! The uam side of `bench/pinocchio`: the general model's forward dynamics, mass matrix
//! and bias of a robot file, timed.
//!
//! `cargo run --release -p uam-config --example uam_robot_bench -- ROBOT.toml N REPS WHAT`
//! with `WHAT` one of `fd` (`RobotModel::forward_dynamics` for a given generalized force, as
//! `pinocchio::aba` takes one), `mass` (`mass_matrix`), `bias` (`bias_forces`). Each
//! evaluation takes the next of 64 random states (seed fixed). Prints `name ns` per
//! repetition; with `REPS = 0` it runs `N` evaluations once, untimed (for callgrind's
//! instruction counts, two values of `N`).

use std::hint::black_box;
use std::path::Path;
use std::time::Instant;
use uam_model::robot::RobotModel;

/// A small linear congruential generator: the same states on every run.
struct Lcg(u64);

impl Lcg {
    /// Uniform in `[-1, 1)`.
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 5 {
        eprintln!("usage: uam_robot_bench ROBOT.toml N REPS fd|mass|bias");
        std::process::exit(2);
    }
    let robot = match uam_config::load_robot(Path::new(&args[1])) {
        Ok(r) => r,
        Err(e) => {
            eprint!("{e}");
            std::process::exit(2);
        }
    };
    let (Ok(n), Ok(reps)) = (args[2].parse::<u64>(), args[3].parse::<u32>()) else {
        eprintln!("error: N and REPS must be whole numbers");
        std::process::exit(2);
    };
    let model = RobotModel::new(&robot.description).expect("a loaded robot is valid");
    let d = model.dof();
    let mut rng = Lcg(7);
    let states: Vec<[Vec<f64>; 3]> = (0..64)
        .map(|_| {
            // Roll and pitch within +-1 rad, away from the Euler singularity.
            let xi: Vec<f64> = (0..d).map(|_| rng.next()).collect();
            let xd: Vec<f64> = (0..d).map(|_| 2.0 * rng.next()).collect();
            let f: Vec<f64> = (0..d).map(|_| rng.next()).collect();
            [xi, xd, f]
        })
        .collect();
    let what = args[4].as_str();
    let name = match what {
        "fd" => "uam_forward_dynamics",
        "mass" => "uam_mass_matrix",
        "bias" => "uam_bias",
        _ => {
            eprintln!("error: WHAT must be fd, mass or bias, not {what}");
            std::process::exit(2);
        }
    };
    let mut sum = 0.0;
    let mut eval = |k: u64| {
        let [xi, xd, f] = &states[(k % 64) as usize];
        let (xi, xd, f) = (black_box(xi), black_box(xd), black_box(f));
        sum += match what {
            "fd" => model.forward_dynamics(xi, xd, f).map_or(f64::NAN, |a| a[0]),
            "mass" => model.mass_matrix(xi)[(0, 0)],
            _ => model.bias_forces(xi, xd)[0],
        };
    };
    if reps == 0 {
        (0..n).for_each(&mut eval);
    } else {
        (0..n / 10 + 1).for_each(&mut eval);
        for _ in 0..reps {
            let t0 = Instant::now();
            (0..n).for_each(&mut eval);
            println!("{name} {:.3}", t0.elapsed().as_secs_f64() * 1e9 / n as f64);
        }
    }
    eprintln!("checksum {sum}");
}
