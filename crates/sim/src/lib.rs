//! # uam-sim
//!
//! Everything between the model and the outputs: integrators ([`integrate`]), the plant as
//! an ODE ([`plant`]), reference trajectories ([`reference`](mod@reference)), effects of real flights
//! ([`effects`]), the closed loop ([`run`]) and its [`trace`], metrics ([`metrics`]),
//! open-loop [`replay`], typed scenarios ([`scenario`]) and Monte Carlo campaigns
//! ([`campaign`]). No file formats: `uam-config` reads files into these types.
//!
//! # References
//! - \[P\] Riache, Kidouche, Rezoug, "Adaptive robust nonsingular terminal sliding mode design
//!   controller for quadrotor aerial manipulator", TELKOMNIKA 17(3):1501-1512, 2019.
//! - Dormand, Prince, "A family of embedded Runge-Kutta formulae", J. Comp. Appl. Math. 6
//!   (1980) 19-26.
//! - Hairer, Norsett, Wanner, "Solving Ordinary Differential Equations I", Springer 1993.

pub mod campaign;
pub mod effects;
pub mod integrate;
pub mod metrics;
pub mod plant;
pub mod reference;
pub mod replay;
pub mod run;
pub mod scenario;
pub mod trace;

pub use integrate::{rk4_step, IntegrationError, Integrator, IntegratorKind, OdeSystem};
pub use plant::{Plant, PlantInput, PlantState};
pub use reference::{Paper, ReferenceConfig, Trajectory};
pub use run::{
    Divergence, DivergenceLimits, InvalidRun, Observation, Payload, Run, RunResult, RunStatus,
    Simulation, MAX_CONTROL_PERIODS,
};
pub use scenario::{ControllerRun, RunError, Scenario};
pub use trace::Trace;
