//! Your own controller, written as a user of the library would: a PID on the generalized
//! coordinates with gravity and Coriolis compensation (through the shared `rotors`
//! allocation, which forms `U = C xi_dot + G + B v` with the nominal model and turns it into
//! four rotor thrusts and two joint torques), flown on \[P\]'s paper scenario beside NTSTW,
//! with the usual result folder: `trace.csv` and `metrics.json` per controller, figures,
//! `summary.md` and `index.html`.
//!
//! ```sh
//! cargo run --release -p uam-cli --example custom_controller -- out/custom
//! ```

use std::path::{Path, PathBuf};
use uam_config::ScenarioFile;
use uam_control::config::{DEFAULT_FILTER_OMEGA_N, DEFAULT_TILT_LIMIT};
use uam_control::{
    ActuationMode, Allocation, ChannelCommand, Law, ModelController, SuperTwistingGains,
};
use uam_model::{Model, Vector8};
use uam_report::scenario::{write_scenario, WrittenScenario};
use uam_sim::ControllerRun;

/// A PID law per channel: `v_i = xi_d_ddot_i - kp_i e_i - kd_i e_dot_i - ki_i int e_i dt`,
/// with `e = xi - xi_d`. With the computed-torque allocation each channel is a double
/// integrator, so the closed loop is `s^3 + kd s^2 + kp s + ki`: stable when `kd kp > ki`.
pub struct Pid {
    /// Proportional gains (1/s^2).
    pub kp: [f64; 8],
    /// Integral gains (1/s^3).
    pub ki: [f64; 8],
    /// Derivative gains (1/s).
    pub kd: [f64; 8],
    /// Control period (s), the step of the integral.
    pub period: f64,
    integral: [f64; 8],
}

impl Pid {
    /// The PD gains of the shipped baseline with a small integral action.
    pub fn new(period: f64) -> Pid {
        Pid {
            kp: [2.25, 2.25, 2.25, 64.0, 64.0, 16.0, 16.0, 16.0],
            ki: [0.3, 0.3, 0.3, 8.0, 8.0, 2.0, 2.0, 2.0],
            kd: [3.0, 3.0, 3.0, 16.0, 16.0, 8.0, 8.0, 8.0],
            period,
            integral: [0.0; 8],
        }
    }
}

impl Law for Pid {
    fn channel(&mut self, i: usize, e: f64, e_dot: f64, xi_d_ddot: f64) -> ChannelCommand {
        self.integral[i] += e * self.period;
        ChannelCommand {
            v: xi_d_ddot - self.kp[i] * e - self.kd[i] * e_dot - self.ki[i] * self.integral[i],
            s: 0.0,
        }
    }

    fn gains(&self) -> SuperTwistingGains {
        SuperTwistingGains {
            beta: Vector8::zeros(),
            alpha: Vector8::zeros(),
        }
    }

    fn reset(&mut self) {
        self.integral = [0.0; 8];
    }
}

/// Flies NTSTW (from the scenario file) and the PID on `scenario_file`, shortened to
/// `duration` (s) if given, and writes the result folder under `out`.
pub fn run_example(
    scenario_file: &Path,
    duration: Option<f64>,
    out: &Path,
) -> Result<(Vec<ControllerRun>, WrittenScenario), Box<dyn std::error::Error>> {
    let mut scenario = ScenarioFile::load(scenario_file).map_err(|es| {
        es.iter()
            .map(|e| e.to_string())
            .collect::<Vec<_>>()
            .join("")
    })?;
    if let Some(d) = duration {
        scenario.truncate(d)?;
    }
    scenario.name = format!("{}-custom", scenario.name);
    // The PID uses the nominal model of the file's first controller.
    let nominal = scenario.controllers[0].nominal.clone();
    let ts = scenario.control_period();
    let allocation = Allocation::new(
        ActuationMode::Rotors,
        &nominal,
        DEFAULT_FILTER_OMEGA_N,
        DEFAULT_TILT_LIMIT,
        ts,
    );
    let mut pid = ModelController::new("PID", Model::new(&nominal), Pid::new(ts), allocation);
    let ntstw = scenario.run_controller(0)?;
    let mine = scenario.run_with(&mut pid)?;
    let runs = vec![ntstw, mine];
    let written = write_scenario(&scenario, &runs, out)?;
    Ok((runs, written))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .map_or_else(|| PathBuf::from("out/custom"), PathBuf::from);
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-free.toml");
    let (runs, written) = run_example(&file, None, &out)?;
    print!("{}", written.table);
    for r in &runs {
        println!("{}: {}", r.name, r.result.status);
    }
    println!("Open {}", written.dir.join("index.html").display());
    Ok(())
}
