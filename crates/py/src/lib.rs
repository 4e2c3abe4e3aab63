//! # uam-py
//!
//! The native part of the Python package `uam` (module `uam._uam`, built by maturin from
//! `python/`): the model, parameter sets, scenarios, campaigns, controllers written in
//! Python and the stepping behind the Gymnasium environments, on numpy arrays.
//!
//! - `uam.Params` (default, load, attributes, `replace`): [`params`];
//! - `uam.Model` (`B`, `C`, `G`, forward dynamics, end effector, energy) on one state or a
//!   batch computed in parallel without the GIL: [`model`];
//! - `uam.Robot` (a robot file and its URDF), `uam.Model(robot=...)` (the general rigid-body
//!   model on `(6 + n,)` states) and `uam.RobotSimulation` (open-loop RK4 flight): [`robot`],
//!   [`robot_sim`];
//! - `uam.Scenario` (load, run with the shipped laws and Python controllers) and
//!   `uam.RunResult` (trace, metrics, result folder): [`scenario`]; on a file that names a
//!   robot file, `uam.RobotScenario` and `uam.RobotRunResult` (traces by channel name):
//!   [`robot_scenario`];
//! - `uam.Campaign` (load, run in parallel with progress, runs table, summary, result
//!   folder): [`campaign`];
//! - `uam.Tuning` (load, run generation by generation with progress, Ctrl-C and a
//!   checkpoint to resume) and `uam.TuningResult` (best gains, history, comparison, result
//!   folder): [`tuning`];
//! - `uam.convergence` (a convergence study of the integrator settings, its rows and
//!   conclusion): [`convergence`];
//! - `uam.RobotController` (a shipped law on a robot's channels, gains by channel name):
//!   [`robot_controller`];
//! - a Python object with `update(t, xi, xi_dot, reference)` as a
//!   `uam_control::Controller`: [`controller`];
//! - the stepping of `uam.gym`'s environments, `N` runs advanced by actions in parallel:
//!   [`env`], and on any robot file, [`robot_env`];
//! - `uam.InputError` (a `ValueError` with the CLI's `file:line:col` text): [`errors`].
//!
//! Long calls release the GIL ([`pyo3::Python::detach`]). The workspace's
//! `unsafe_code = "forbid"` holds for this crate as for the others: PyO3's macros and the
//! safe APIs of PyO3 and rust-numpy need no unsafe code here, so the lint is not relaxed.
//!
//! # References
//! - [P] Riache, Kidouche, Rezoug, "Adaptive robust nonsingular terminal sliding mode design
//!   controller for quadrotor aerial manipulator", TELKOMNIKA 17(3):1501-1512, 2019.

// `[P]` in the docs is a citation key, not a link.
#![allow(rustdoc::broken_intra_doc_links)]

pub mod arrays;
pub mod campaign;
pub mod controller;
pub mod convergence;
pub mod env;
pub mod errors;
pub mod model;
pub mod params;
pub mod robot;
pub mod robot_controller;
pub mod robot_env;
pub mod robot_scenario;
pub mod robot_sim;
pub mod scenario;
pub mod tuning;

use pyo3::prelude::*;

/// The module `uam._uam`.
#[pymodule]
fn _uam(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("InputError", py.get_type::<errors::InputError>())?;
    m.add_class::<params::PyParams>()?;
    m.add_class::<params::PyParamsTable>()?;
    m.add_class::<model::PyModel>()?;
    m.add_class::<robot::PyRobot>()?;
    m.add_class::<robot_sim::PyRobotSimulation>()?;
    m.add_class::<scenario::PyScenario>()?;
    m.add_class::<scenario::PyRunResult>()?;
    m.add_class::<controller::PyReference>()?;
    m.add_class::<env::PyEnvCore>()?;
    m.add_class::<robot_env::PyRobotEnvCore>()?;
    m.add_class::<robot_controller::PyRobotController>()?;
    m.add_class::<robot_scenario::PyRobotScenario>()?;
    m.add_class::<robot_scenario::PyRobotRunResult>()?;
    m.add_class::<campaign::PyCampaign>()?;
    m.add_class::<campaign::PyCampaignResult>()?;
    m.add_class::<tuning::PyTuning>()?;
    m.add_class::<tuning::PyTuningResult>()?;
    m.add_class::<convergence::PyConvergenceResult>()?;
    m.add_function(wrap_pyfunction!(convergence::convergence, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::write_results, m)?)?;
    m.add_function(wrap_pyfunction!(params::_params_from_json, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
