//! Gain design for `uam`: a bounded CMA-ES ([`cmaes`], [`space`], [`minimize()`]) and the tuning
//! of one controller's gains against a scenario or a campaign's cases.

pub mod cmaes;
pub mod exact;
pub mod minimize;
pub mod space;

pub use cmaes::{Cmaes, CmaesState, Settings, Stop};
pub use minimize::{minimize, Budget, Ended, GenerationStats};
pub use space::{Bounded, Scale};
pub mod file;
pub mod metric;
pub mod robot_cases;
pub mod score;
pub mod tuned;
pub mod tuner;
pub mod tuning;

pub use tuned::{Tradeoff, TradeoffPoint, Tuned};
pub use tuner::{Generation, Tuner};
pub use tuning::{Checkpoint, Comparison, Outcome, Tuning};
