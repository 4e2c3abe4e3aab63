//! `N` simulations of a robot scenario stepped together by
//! `RobotSimulation::apply_lockstep` (as the robot vector environment steps its
//! environments, on one thread), every period under the command its first controller gives
//! at the start (held: the hover of a scenario that starts at its reference), with no output:
//! for callgrind's instruction counts of the lockstep loop per environment step
//! (`--toggle-collect='*apply_lockstep*'`, or two values of `STEPS`).
//!
//! `cargo run --release -p uam-config --example lockstep_cost -- SCENARIO.toml N STEPS [RK4_STEP]`
//! (`RK4_STEP` in s; default the scenario's integrator).

use uam_sim::integrate::IntegratorKind;
use uam_sim::robot_run::RobotSimulation;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 4 {
        eprintln!("usage: lockstep_cost SCENARIO.toml N STEPS [RK4_STEP]");
        std::process::exit(2);
    }
    let sc = match uam_config::load_any(std::path::Path::new(&args[1])) {
        Ok(uam_config::AnyScenario::Robot(s)) => s,
        _ => {
            eprintln!("error: {}: not a robot scenario that loads", args[1]);
            std::process::exit(2);
        }
    };
    let n: usize = args[2].parse().expect("N: a whole number");
    let steps: usize = args[3].parse().expect("STEPS: a whole number");
    let mut run = sc.run.clone();
    if let Some(h) = args.get(4) {
        let step = h.parse().expect("RK4_STEP: a number (s)");
        run = run.integrator(IntegratorKind::Rk4 { step });
    }
    let mut controller = sc
        .controller(0, uam_control::build_robot_controller)
        .expect("the first controller builds");
    let mut sims: Vec<RobotSimulation> = (0..n).map(|_| run.start().expect("starts")).collect();
    let o = *sims[0].observation();
    let out = controller.update(o.t, &o.xi, &o.xi_dot, &o.reference);
    let mut live = 0;
    for _ in 0..steps {
        let mut jobs: Vec<(&mut RobotSimulation, uam_control::RobotControlOutput)> = sims
            .iter_mut()
            .filter(|s| !s.is_finished())
            .map(|s| (s, out))
            .collect();
        live = RobotSimulation::apply_lockstep(&mut jobs)
            .into_iter()
            .filter(|g| *g)
            .count();
    }
    println!("{live} of {n} go on at t = {} s", sims[0].time());
}
