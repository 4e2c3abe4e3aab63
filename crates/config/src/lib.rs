//! # uam-config
//!
//! Every file format of `uam`, and loading files into the typed objects of `uam-sim`:
//!
//! - [`source`]: reading TOML with errors located by file, line, column and field
//!   ([`ConfigError`], [`Problem`], [`SourceMap`]), and parameter files ([`load_params`]);
//! - [`params`]: the messages of the parameter rules ([`validate_params`]);
//! - [`scenario`]: scenario files ([`ScenarioFile`], their `[[controllers]]` tables
//!   [`ControllerEntry`]), their rules, and [`ScenarioFile::load`] into a
//!   [`uam_sim::Scenario`];
//! - [`campaign`]: campaign files ([`CampaignFile`]), variations at dotted paths of the base
//!   scenario, and [`CampaignPlan`], whose cases run on [`uam_sim::campaign::Campaign`];
//! - [`inputs`]: the inputs CSV of an open-loop replay;
//! - [`paper_robot`]: \[P\]'s robot as a robot file (`robots/paper.toml`, `robots/paper.urdf`);
//! - [`robot`]: robot files (TOML beside a URDF) into a [`uam_model::robot::RobotDescription`];
//! - [`robot_scenario`]: scenario files that name a robot file, into a
//!   [`uam_sim::RobotScenario`] ([`load_any`] reads a scenario of either kind);
//! - [`urdf`]: URDF files reduced to their moving bodies (fixed joints merged).
//!
//! ```
//! use std::path::Path;
//! use uam_config::ScenarioFile;
//!
//! let text = r#"
//! name = "short-hover"
//! duration = 2.0
//! reference = { kind = "paper" }
//! [[controllers]]
//! name = "NTSTW"
//! law = "ntstw"
//! "#;
//! let scenario = ScenarioFile::from_text(Path::new("short.toml"), text).expect("a valid file");
//! // [P]'s windows (40-45 s, 50-60 s) do not fit 2 s: they are dropped, and said so.
//! assert!(scenario.metrics.windows.is_empty());
//! assert_eq!(scenario.notes.len(), 2);
//! let runs = scenario.run_all()?;
//! assert!(runs[0].result.status.is_completed());
//! # Ok::<(), uam_sim::RunError>(())
//! ```

pub mod batch;
pub mod campaign;
pub mod convergence;
pub mod inputs;
pub mod paper_robot;
pub mod params;
pub mod robot;
pub mod robot_campaign;
pub mod robot_scenario;
pub mod scenario;
pub mod source;
pub mod urdf;

pub use batch::{load_any_scenarios, load_scenarios, shorten_any_scenarios, shorten_scenarios};
pub use campaign::{CampaignFile, CampaignPlan};
pub use convergence::load_convergence;
pub use params::validate_params;
pub use robot::{load_robot, LoadedRobot, RobotFile};
pub use robot_scenario::{load_any, AnyScenario, RobotScenarioFile};
pub use scenario::{ControllerEntry, ScenarioFile};
pub use source::{format_f64, load_params, parse_toml, read_text, ConfigError, Problem, SourceMap};
