//! `uam.RobotController`: one of the shipped laws (NTSTW, ANTSTW, PD, TSM) on the `6 + n`
//! channels of a robot file, built by `uam_control::build_robot_controller` from a
//! `[[controllers]]` table (TOML text) or keyword settings, gains by channel name, and stepped
//! from Python.

use crate::errors::{field_errors, value_error};
use crate::robot::{robot_model, PyRobot};
use numpy::ndarray::Array1;
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Mutex;
use uam_control::{
    build_robot_controller, channel_names, ControllerConfig, RobotCommand, RobotController,
    RobotReference,
};
use uam_model::robot::DofVector;

/// A controller of a robot: its law on the robot's channels (`x, y, z, phi, theta, psi`, then
/// the joints' names), the robot's model (or `nominal`'s) as its nominal model, run every
/// `period` (s).
#[pyclass(name = "RobotController", module = "uam")]
pub struct PyRobotController {
    inner: Mutex<Box<dyn RobotController>>,
    channels: Vec<String>,
    n_rotors: usize,
}

/// Reads one vector of `d` finite numbers.
fn vector(name: &str, v: Vec<f64>, d: usize) -> PyResult<DofVector> {
    if v.len() != d || !v.iter().all(|a| a.is_finite()) {
        return Err(value_error(format!(
            "{name} must be {d} finite numbers (one per channel), not {} entries",
            v.len()
        )));
    }
    Ok(DofVector::from_slice(&v))
}

#[pymethods]
impl PyRobotController {
    /// The controller of `robot` from `toml` (the keys of a `[[controllers]]` table: `name`,
    /// `law`, `actuation`, gains as one number, a list of `6 + n` or a table by channel name)
    /// and/or keyword `settings` (the same keys; they override the table's), run every
    /// `period` (s), with `nominal`'s model (default: `robot`'s) as its nominal model. Bad
    /// settings raise `uam.InputError` naming each field.
    #[new]
    #[pyo3(signature = (robot, toml = None, period = 0.01, nominal = None, **settings))]
    fn new(
        py: Python<'_>,
        robot: &PyRobot,
        toml: Option<&str>,
        period: f64,
        nominal: Option<&PyRobot>,
        settings: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<PyRobotController> {
        let mut table: serde_json::Map<String, serde_json::Value> = match toml {
            Some(text) => ::toml::from_str(text)
                .map_err(|e| value_error(format!("RobotController: toml: {e}")))?,
            None => serde_json::Map::new(),
        };
        if let Some(s) = settings {
            let text: String = py.import("json")?.call_method1("dumps", (s,))?.extract()?;
            let kw: serde_json::Map<String, serde_json::Value> = serde_json::from_str(&text)
                .map_err(|e| value_error(format!("RobotController: settings: {e}")))?;
            table.extend(kw);
        }
        if !table.contains_key("name") {
            if let Some(law) = table.get("law").cloned() {
                table.insert("name".into(), law);
            }
        }
        let cfg: ControllerConfig = serde_json::from_value(serde_json::Value::Object(table))
            .map_err(|e| value_error(format!("RobotController: {e}")))?;
        let plant = robot_model(robot, 0.0)?;
        let model = match nominal {
            Some(n) => robot_model(n, 0.0)?,
            None => plant.clone(),
        };
        if model.dof() != plant.dof() || model.n_rotors() != plant.n_rotors() {
            return Err(value_error(
                "RobotController: the nominal robot must have the robot's joints and rotors",
            ));
        }
        let inner = build_robot_controller(&cfg, &model, period)
            .map_err(|e| field_errors(py, "RobotController", &e.errors))?;
        Ok(PyRobotController {
            inner: Mutex::new(inner),
            channels: channel_names(&model),
            n_rotors: model.n_rotors(),
        })
    }

    /// The controller's name.
    #[getter]
    fn name(&self) -> String {
        self.lock().name().to_string()
    }

    /// Its channels: `x, y, z, phi, theta, psi`, then the joints' names.
    #[getter]
    fn channels(&self) -> Vec<String> {
        self.channels.clone()
    }

    /// One control step at `t` (s) from the measured `xi`, `xi_dot` and the reference
    /// `xi_d`, `xi_d_dot`, `xi_d_ddot` (`6 + n` each). Returns a dict: `command`
    /// (`"generalized"` or `"actuators"`), `u` (the generalized force `U`, N and N m),
    /// `thrusts` (`m`, N) and `torques` (`n`) commanded (in the generalized mode, those `U`
    /// would need, unsaturated), `sliding`, `error`, `reference` (the `xi_d` tracked),
    /// `beta`, `alpha` (`6 + n` each) and `saturated`.
    #[allow(clippy::too_many_arguments)]
    fn update<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        xi: Vec<f64>,
        xi_dot: Vec<f64>,
        xi_d: Vec<f64>,
        xi_d_dot: Vec<f64>,
        xi_d_ddot: Vec<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let d = self.channels.len();
        let xi = vector("xi", xi, d)?;
        let xi_dot = vector("xi_dot", xi_dot, d)?;
        let reference = RobotReference {
            xi: vector("xi_d", xi_d, d)?,
            xi_dot: vector("xi_d_dot", xi_d_dot, d)?,
            xi_ddot: vector("xi_d_ddot", xi_d_ddot, d)?,
        };
        if !t.is_finite() {
            return Err(value_error(format!("t = {t}: must be finite (s)")));
        }
        let out = self.lock().update(t, &xi, &xi_dot, &reference);
        let o = PyDict::new(py);
        let arr = |v: &[f64]| Array1::from(v.to_vec()).into_pyarray(py);
        let kind = match out.command {
            RobotCommand::Generalized(_) => "generalized",
            RobotCommand::Actuators(_) => "actuators",
        };
        o.set_item("command", kind)?;
        o.set_item("u", arr(&out.generalized_force))?;
        debug_assert_eq!(out.actuators.thrusts().len(), self.n_rotors);
        o.set_item("thrusts", arr(out.actuators.thrusts()))?;
        o.set_item("torques", arr(out.actuators.torques()))?;
        o.set_item("sliding", arr(&out.sliding))?;
        o.set_item("error", arr(&out.error))?;
        o.set_item("reference", arr(&out.reference))?;
        o.set_item("beta", arr(&out.beta))?;
        o.set_item("alpha", arr(&out.alpha))?;
        o.set_item("saturated", out.saturated)?;
        Ok(o)
    }

    /// Back to the initial internal state (integrals, adapted gains).
    fn reset(&self) {
        self.lock().reset();
    }

    fn __repr__(&self) -> String {
        format!(
            "RobotController(name={:?}, channels={})",
            self.lock().name(),
            self.channels.len()
        )
    }
}

impl PyRobotController {
    fn lock(&self) -> std::sync::MutexGuard<'_, Box<dyn RobotController>> {
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }
}
