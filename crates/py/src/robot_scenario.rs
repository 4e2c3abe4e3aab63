//! `uam.RobotScenario` and `uam.RobotRunResult`: scenario files that name a robot file
//! (`robot = "..."`), run from Python with the shipped laws on the robot's channels.
//! `uam.Scenario.load` and `uam.Scenario.from_toml` return one for such a file.

use crate::errors::{config_errors, value_error};
use crate::robot_env::robot_trace_dict;
use crate::scenario::json_to_python;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::Path;
use std::sync::Arc;
use uam_control::channel_names;
use uam_sim::{RobotControllerRun, RobotScenario, RunStatus};

/// A scenario of a robot file: its robot, reference, timing, events, limits, controllers and
/// metrics, checked on load.
#[pyclass(frozen, name = "RobotScenario", module = "uam")]
pub struct PyRobotScenario {
    /// The loaded scenario.
    pub inner: Arc<RobotScenario>,
}

/// The run of one controller of a robot scenario: `name`, `status` (`"completed"` or
/// `"diverged"`, with `reason` and `diverged_at` (s)), `trace` (a dict of numpy arrays named
/// by the robot's channels: `x`, `dx`, `ref_x`, `e_x`, `U_x`, ..., the joints by name, `u1`
/// ... `um`, `tau_<joint>`, `saturated`, `payload_mass`) and `metrics` (a dict).
#[pyclass(frozen, name = "RobotRunResult", module = "uam")]
pub struct PyRobotRunResult {
    run: RobotControllerRun,
}

impl PyRobotScenario {
    /// A robot scenario of `path` and `text`, if the text names a robot file.
    pub fn try_from_text(
        py: Python<'_>,
        path: &Path,
        text: &str,
    ) -> Option<PyResult<PyRobotScenario>> {
        if !uam_config::robot_scenario::names_robot(text) {
            return None;
        }
        Some(
            uam_config::RobotScenarioFile::from_text(path, text)
                .map(|s| PyRobotScenario { inner: Arc::new(s) })
                .map_err(|e| config_errors(py, &e)),
        )
    }
}

#[pymethods]
impl PyRobotScenario {
    /// Reads and checks a robot scenario file (`uam.Scenario.load` reads either kind).
    #[staticmethod]
    fn load(py: Python<'_>, path: std::path::PathBuf) -> PyResult<PyRobotScenario> {
        uam_config::RobotScenarioFile::load(&path)
            .map(|s| PyRobotScenario { inner: Arc::new(s) })
            .map_err(|e| config_errors(py, &e))
    }

    /// The scenario's name (its result folder).
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// Its description.
    #[getter]
    fn description(&self) -> &str {
        &self.inner.description
    }

    /// Duration (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration()
    }

    /// Controller period `T_s` (s).
    #[getter]
    fn control_period(&self) -> f64 {
        self.inner.control_period()
    }

    /// The robot's name.
    #[getter]
    fn robot_name(&self) -> String {
        self.inner.run.plant().description().name.clone()
    }

    /// The robot the scenario flies (its plant, the file's `robot`) as a `uam.Robot`.
    #[getter]
    fn robot(&self) -> crate::robot::PyRobot {
        crate::robot::PyRobot::from_description(self.inner.run.plant().description().clone())
    }

    /// The seed of the scenario's `[effects]` (gusts, noise, jitter; 0 by default).
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.run.effects_config().seed
    }

    /// The channels: `x, y, z, phi, theta, psi`, then the joints' names.
    #[getter]
    fn channels(&self) -> Vec<String> {
        channel_names(self.inner.run.plant())
    }

    /// The controllers' names, in file order.
    #[getter]
    fn controllers(&self) -> Vec<String> {
        self.inner
            .controllers
            .iter()
            .map(|c| c.config.name.clone())
            .collect()
    }

    /// Runs every controller of the file (in parallel, without the GIL); returns one
    /// `RobotRunResult` per controller, in file order.
    fn run(&self, py: Python<'_>) -> PyResult<Vec<PyRobotRunResult>> {
        let sc = Arc::clone(&self.inner);
        let runs = py
            .detach(|| sc.run_all(uam_control::build_robot_controller))
            .map_err(|e| value_error(format!("scenario {:?}: {e}", sc.name)))?;
        Ok(runs
            .into_iter()
            .map(|run| PyRobotRunResult { run })
            .collect())
    }

    fn __repr__(&self) -> String {
        format!(
            "RobotScenario(name={:?}, robot={:?}, controllers={:?})",
            self.inner.name,
            self.robot_name(),
            self.controllers()
        )
    }
}

#[pymethods]
impl PyRobotRunResult {
    /// The controller's name.
    #[getter]
    fn name(&self) -> &str {
        &self.run.name
    }

    /// `"completed"` or `"diverged"`.
    #[getter]
    fn status(&self) -> &'static str {
        if self.run.result.status.is_completed() {
            "completed"
        } else {
            "diverged"
        }
    }

    /// Why the run diverged (None if it completed).
    #[getter]
    fn reason(&self) -> Option<String> {
        match self.run.result.status {
            RunStatus::Diverged { why, .. } => Some(why.to_string()),
            RunStatus::Completed => None,
        }
    }

    /// When it diverged (s; None if it completed).
    #[getter]
    fn diverged_at(&self) -> Option<f64> {
        match self.run.result.status {
            RunStatus::Diverged { t, .. } => Some(t),
            RunStatus::Completed => None,
        }
    }

    /// The trace: a dict of numpy arrays named by the robot's channels.
    #[getter]
    fn trace<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        robot_trace_dict(py, &self.run.result.trace)
    }

    /// The metrics (a dict, per channel by name).
    #[getter]
    fn metrics(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let v = serde_json::to_value(&self.run.metrics).map_err(|e| value_error(e.to_string()))?;
        Ok(json_to_python(py, &v)?.unbind())
    }

    fn __repr__(&self) -> String {
        format!(
            "RobotRunResult(name={:?}, status={:?}, rows={})",
            self.run.name,
            self.status(),
            self.run.result.trace.len()
        )
    }
}
