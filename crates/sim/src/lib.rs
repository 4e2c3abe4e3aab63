//! # uam-sim
//!
//! Integrators, references, events, the closed loop, traces and metrics.
//!
//! # References
//! - [P] Riache, Kidouche, Rezoug, TELKOMNIKA 17(3):1501-1512, 2019.
//! - Dormand, Prince, "A family of embedded Runge-Kutta formulae", J. Comp. Appl. Math. 6
//!   (1980) 19-26.

pub mod integrate;
pub mod plant;

pub use config::{load_params, parse_toml, read_text, ConfigError, Problem, SourceMap};
pub use integrate::{rk4_step, IntegrationError, Integrator, IntegratorKind, OdeSystem};
pub use plant::{Plant, PlantInput, PlantState};
pub mod config;
pub mod replay;
