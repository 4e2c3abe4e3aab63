//! # uam-sim
//!
//! Everything between the model and the outputs: integrators ([`integrate`]), the plant as
//! an ODE ([`plant`]), reference trajectories ([`reference`](mod@reference)), effects of real flights
//! ([`effects`]), the closed loop ([`run`]) and its [`trace`], metrics ([`metrics`]),
//! open-loop [`replay`] (on \[P\]'s closed form, or on any robot through
//! [`robot_plant`]), typed scenarios ([`scenario`]), Monte Carlo campaigns ([`campaign`])
//! and, with the feature `convergence`, convergence studies of the integrator settings
//! (module `convergence`). No file formats: `uam-config` reads files
//! into these types.
//!
//! ```
//! use uam_control::{build_controller, ControllerConfig, LawKind};
//! use uam_model::{Model, Params};
//! use uam_sim::{Paper, Run};
//!
//! // [P]'s reference flown by NTSTW for 5 s, with a 25 g payload at 2 s.
//! let params = Params::default();
//! let mut c = build_controller(&ControllerConfig::new("NTSTW", LawKind::Ntstw), &params, 0.01)?;
//! let run = Run::new(Model::new(&params)).reference(Paper).duration(5.0).payload(2.0, 0.025);
//! let result = run.simulate(c.as_mut())?;
//! assert!(result.status.is_completed());
//! assert_eq!(result.trace.len(), 501); // one row per control period, both ends
//!
//! // The same run stepped by hand, as an environment or a foreign controller would.
//! let mut c = build_controller(&ControllerConfig::new("NTSTW", LawKind::Ntstw), &params, 0.01)?;
//! let mut sim = run.start()?;
//! loop {
//!     let o = *sim.observation();
//!     let out = c.update(o.t, &o.xi, &o.xi_dot, &o.reference);
//!     if !sim.apply(&out) {
//!         break;
//!     }
//! }
//! assert_eq!(sim.finish().trace, result.trace);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # References
//! - \[P\] Riache, Kidouche, Rezoug, "Adaptive robust nonsingular terminal sliding mode design
//!   controller for quadrotor aerial manipulator", TELKOMNIKA 17(3):1501-1512, 2019.
//! - Dormand, Prince, "A family of embedded Runge-Kutta formulae", J. Comp. Appl. Math. 6
//!   (1980) 19-26.
//! - Hairer, Norsett, Wanner, "Solving Ordinary Differential Equations I", Springer 1993.

pub mod campaign;
#[cfg(feature = "convergence")]
pub mod convergence;
pub mod effects;
pub mod integrate;
pub mod metrics;
pub mod plant;
pub mod reference;
pub mod replay;
pub mod robot_effects;
mod robot_lockstep;
pub mod robot_plant;
pub mod robot_reference;
pub mod robot_run;
pub mod robot_scenario;
pub mod robot_trace;
pub mod run;
pub mod scenario;
pub mod trace;

pub use integrate::{rk4_step, IntegrationError, Integrator, IntegratorKind, OdeSystem};
pub use plant::{Plant, PlantInput, PlantState};
pub use reference::{Paper, ReferenceConfig, Trajectory};
pub use robot_effects::{RobotEffects, RobotNoise};
pub use robot_reference::{world_to_base, JointReference, RobotReferenceConfig, RobotTrajectory};
pub use robot_run::{RobotObservation, RobotRun, RobotRunResult, RobotSimulation};
pub use robot_scenario::{RobotControllerRun, RobotScenario, RobotScenarioController};
pub use robot_trace::RobotTrace;
pub use run::{
    check_timing, Divergence, DivergenceLimits, InvalidRun, Observation, Payload, Run, RunResult,
    RunStatus, Simulation, TimingNames, MAX_CONTROL_PERIODS,
};
pub use scenario::{ControllerRun, RunError, Scenario};
pub use trace::Trace;
