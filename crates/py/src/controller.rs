//! Controllers written in Python: any object with `update(t, xi, xi_dot, reference)` (and an
//! optional `reset()`), run by the Rust loop like the shipped laws.
//!
//! [`PyController`] implements [`Controller`]: every control period it takes the GIL, calls
//! `update` with numpy arrays and turns the returned array into a [`Command`]: six values
//! are four rotor thrusts (N) and two joint torques (N m), eight are a generalized force `U`
//! (N, N m) applied as it is (the idealized `generalized` mode of [P] eq. (9)).
//!
//! Failures never cross into Rust as panics: an exception in `update` (or a `Ctrl-C`, seen by
//! [`Python::check_signals`] every [`SIGNAL_EVERY`] calls), a result of the wrong type or
//! length, or a non-finite command is kept, a NaN command ends the run at once (the plant's
//! state stops being finite: the run diverges there), and the caller turns what was kept into
//! the Python exception or the divergence's reason.

use crate::errors::value_error;
use nalgebra::{Vector3, Vector4};
use numpy::{AllowTypeChange, PyArray1, PyArrayLike1, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use uam_control::{ActuatorLimits, Command, ControlOutput, Controller, ReferenceSample};
use uam_model::kinematics::{euler_rate_matrix, rotation_zyx};
use uam_model::{generalized_forces, BodyWrench, Inputs, Mixer, Params, Vector8};

/// Calls between two checks for a pending signal (`Ctrl-C`).
pub const SIGNAL_EVERY: u64 = 100;

/// The reference sample handed to a Python controller: `xi_d`, `xi_d_dot`, `xi_d_ddot`.
#[pyclass(frozen, name = "Reference", module = "uam")]
pub struct PyReference {
    /// `xi_d` (m, rad), shape `(8,)`.
    #[pyo3(get)]
    xi_d: Py<PyArray1<f64>>,
    /// `xi_d_dot` (m/s, rad/s), shape `(8,)`.
    #[pyo3(get)]
    xi_d_dot: Py<PyArray1<f64>>,
    /// `xi_d_ddot` (m/s^2, rad/s^2), shape `(8,)`.
    #[pyo3(get)]
    xi_d_ddot: Py<PyArray1<f64>>,
}

#[pymethods]
impl PyReference {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!(
            "Reference(xi_d={}, xi_d_dot={}, xi_d_ddot={})",
            self.xi_d.bind(py).repr()?,
            self.xi_d_dot.bind(py).repr()?,
            self.xi_d_ddot.bind(py).repr()?
        ))
    }
}

impl PyReference {
    /// The sample as numpy arrays.
    pub fn new(py: Python<'_>, r: &ReferenceSample) -> PyReference {
        PyReference {
            xi_d: PyArray1::from_slice(py, r.xi.as_slice()).unbind(),
            xi_d_dot: PyArray1::from_slice(py, r.xi_dot.as_slice()).unbind(),
            xi_d_ddot: PyArray1::from_slice(py, r.xi_ddot.as_slice()).unbind(),
        }
    }
}

/// What ended a Python controller's run early.
#[derive(Debug)]
pub enum Failure {
    /// An exception (from `update`, `reset`, a signal, or a result of the wrong shape), with
    /// the time already in its message.
    Raised(PyErr),
    /// A command with a non-finite entry, at time `t` (s).
    NonFinite {
        /// Time of the command (s).
        t: f64,
        /// Which entries, as text.
        what: String,
    },
}

/// How returned values become a command: the plant's rotor mixer and actuator limits.
#[derive(Debug, Clone, Copy)]
pub struct Actuation {
    mixer: Mixer,
    limits: ActuatorLimits,
}

/// A Python object driven as a [`Controller`].
pub struct PyController {
    name: String,
    obj: Py<PyAny>,
    actuation: Actuation,
    calls: u64,
    failure: Option<Failure>,
}

/// Adds `at t = ... s in update() of controller 'name'` to the message of `err` (the same
/// exception object, its type and traceback kept).
pub fn with_time(py: Python<'_>, err: PyErr, what: &str) -> PyErr {
    let value = err.value(py);
    let note = format!("({what})");
    let args = value.getattr("args").ok();
    let new_args: Option<Bound<'_, PyTuple>> = args.and_then(|a| {
        let a = a.cast_into::<PyTuple>().ok()?;
        let first = a.get_item(0).ok();
        let mut items: Vec<Bound<'_, PyAny>> = Vec::new();
        match first.as_ref().and_then(|f| f.extract::<String>().ok()) {
            Some(s) => {
                items.push(pyo3::types::PyString::new(py, &format!("{s} {note}")).into_any());
                items.extend(a.iter().skip(1));
            }
            None => {
                items.push(pyo3::types::PyString::new(py, &note).into_any());
                items.extend(a.iter());
            }
        }
        PyTuple::new(py, items).ok()
    });
    if let Some(t) = new_args {
        // An exception whose `args` cannot be set keeps its message.
        let _ = value.setattr("args", t);
    }
    err
}

pub(crate) fn nan_output() -> ControlOutput {
    let nan8 = Vector8::from_element(f64::NAN);
    ControlOutput {
        command: Command::Generalized(nan8),
        sliding: Vector8::zeros(),
        error: nan8,
        reference: nan8,
        generalized_force: nan8,
        actuators: Inputs::from_element(f64::NAN),
        beta: Vector8::zeros(),
        alpha: Vector8::zeros(),
        saturated: false,
    }
}

impl Actuation {
    /// The actuation of the plant `plant`.
    pub fn new(plant: &Params) -> Actuation {
        Actuation {
            mixer: Mixer::new(plant),
            limits: ActuatorLimits::new(plant),
        }
    }

    /// The actuator limits.
    pub fn limits(&self) -> &ActuatorLimits {
        &self.limits
    }

    /// The command of the returned values at the measured state `xi`, with the trace's
    /// columns (reference and error against `reference`; no sliding variables or gains);
    /// `Err(n)` for a number `n` of values that is not 6 or 8.
    pub fn output(
        &self,
        values: &[f64],
        xi: &Vector8,
        reference: &ReferenceSample,
    ) -> Result<ControlOutput, usize> {
        let error = xi - reference.xi;
        let mut out = ControlOutput {
            command: Command::Generalized(Vector8::zeros()),
            sliding: Vector8::zeros(),
            error,
            reference: reference.xi,
            generalized_force: Vector8::zeros(),
            actuators: Inputs::zeros(),
            beta: Vector8::zeros(),
            alpha: Vector8::zeros(),
            saturated: false,
        };
        match values.len() {
            6 => {
                // **Choice:** rotor thrusts and joint torques are held to the plant's limits,
                // as real actuators are; `saturated` records that a value was clipped.
                let l = &self.limits;
                let mut f = Inputs::from_column_slice(values);
                for i in 0..4 {
                    f[i] = f[i].clamp(l.thrust_min, l.thrust_max);
                }
                for j in 0..2 {
                    f[4 + j] = f[4 + j].clamp(-l.torque_limit[j], l.torque_limit[j]);
                }
                out.saturated = f.as_slice() != values;
                out.actuators = f;
                out.generalized_force = generalized_forces(&self.mixer, xi, &f);
                out.command = Command::Actuators(f);
            }
            8 => {
                // Applied as it is; the actuators reported are those this U needs (thrust
                // along the body's z axis, body torque Q^-T U, exact inverse mixer), and
                // `saturated` whether they lie outside the limits.
                let u = Vector8::from_column_slice(values);
                let r = rotation_zyx(xi[3], xi[4], xi[5]);
                let thrust = r.column(2).dot(&u.fixed_rows::<3>(0));
                let qt = euler_rate_matrix(xi[3], xi[4]).transpose();
                let torque = qt
                    .lu()
                    .solve(&Vector3::new(u[3], u[4], u[5]))
                    .unwrap_or_else(|| Vector3::from_element(f64::NAN));
                let rotors: Vector4<f64> = self.mixer.thrusts(&BodyWrench { thrust, torque });
                let f = Inputs::from_column_slice(&[
                    rotors[0], rotors[1], rotors[2], rotors[3], u[6], u[7],
                ]);
                out.saturated = !self.limits.contains(&f);
                out.actuators = f;
                out.generalized_force = u;
                out.command = Command::Generalized(u);
            }
            n => return Err(n),
        }
        Ok(out)
    }
}

impl PyController {
    /// Drives `obj` (checked to have a callable `update`), with the plant's parameters
    /// `plant` for the rotor mixer and the actuator limits.
    pub fn new(py: Python<'_>, name: &str, obj: Py<PyAny>, plant: &Params) -> PyResult<Self> {
        let update = obj.bind(py).getattr("update").ok();
        if !update.is_some_and(|u| u.is_callable()) {
            return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "controller '{name}' has no method update(t, xi, xi_dot, reference)"
            )));
        }
        Ok(PyController {
            name: name.to_string(),
            obj,
            actuation: Actuation::new(plant),
            calls: 0,
            failure: None,
        })
    }

    /// Calls the object's `reset()` if it has one.
    pub fn reset_object(&mut self, py: Python<'_>) -> PyResult<()> {
        let o = self.obj.bind(py);
        if o.hasattr("reset")? {
            o.call_method0("reset").map_err(|e| {
                with_time(py, e, &format!("in reset() of controller '{}'", self.name))
            })?;
        }
        Ok(())
    }

    /// What ended the run early, if anything (taken: asked once).
    pub fn take_failure(&mut self) -> Option<Failure> {
        self.failure.take()
    }

    /// Whether the run was ended early.
    pub fn failed(&self) -> bool {
        self.failure.is_some()
    }

    /// One call of `update` under the GIL.
    fn call(
        &mut self,
        py: Python<'_>,
        t: f64,
        xi: &Vector8,
        xi_dot: &Vector8,
        reference: &ReferenceSample,
    ) -> Result<ControlOutput, Failure> {
        let at = |what: &str| format!("at t = {t} s in {what} of controller '{}'", self.name);
        self.calls += 1;
        if self.calls.is_multiple_of(SIGNAL_EVERY) {
            py.check_signals()
                .map_err(|e| Failure::Raised(with_time(py, e, &at("the run"))))?;
        }
        let r = Bound::new(py, PyReference::new(py, reference))
            .map_err(|e| Failure::Raised(with_time(py, e, &at("update()"))))?;
        let result = self
            .obj
            .bind(py)
            .call_method1(
                "update",
                (
                    t,
                    PyArray1::from_slice(py, xi.as_slice()),
                    PyArray1::from_slice(py, xi_dot.as_slice()),
                    r,
                ),
            )
            .map_err(|e| Failure::Raised(with_time(py, e, &at("update()"))))?;
        let arr: PyArrayLike1<'_, f64, AllowTypeChange> = result.extract().map_err(|_| {
            let shape = result
                .cast::<numpy::PyUntypedArray>()
                .map(|a| crate::arrays::fmt_shape(a.shape()))
                .unwrap_or_else(|_| {
                    result
                        .get_type()
                        .name()
                        .map(|n| n.to_string())
                        .unwrap_or_default()
                });
            Failure::Raised(value_error(format!(
                "update() of controller '{}' at t = {t} s returned {shape}; it must return a \
                 1-D array of 6 or 8 numbers",
                self.name
            )))
        })?;
        let values: Vec<f64> = arr.as_array().iter().copied().collect();
        if let Some(bad) = values.iter().position(|v| !v.is_finite()) {
            return Err(Failure::NonFinite {
                t,
                what: format!("entry {bad} is {}", values[bad]),
            });
        }
        self.actuation.output(&values, xi, reference).map_err(|n| {
            Failure::Raised(value_error(format!(
                "update() of controller '{}' returned {n} values; it must return 6 (four rotor \
                 thrusts in N, two joint torques in N m) or 8 (a generalized force U) (at t = \
                 {t} s)",
                self.name
            )))
        })
    }
}

impl Controller for PyController {
    fn name(&self) -> &str {
        &self.name
    }

    fn update(
        &mut self,
        t: f64,
        xi: &Vector8,
        xi_dot: &Vector8,
        reference: &ReferenceSample,
    ) -> ControlOutput {
        if self.failure.is_some() {
            return nan_output();
        }
        match Python::attach(|py| self.call(py, t, xi, xi_dot, reference)) {
            Ok(out) => out,
            Err(f) => {
                self.failure = Some(f);
                nan_output()
            }
        }
    }

    fn reset(&mut self) {
        if let Err(e) = Python::attach(|py| self.reset_object(py)) {
            self.failure = Some(Failure::Raised(e));
        }
    }
}

/// A shipped law that a stop request (Ctrl-C seen by the thread that holds the GIL) ends
/// within one control period: from then on it commands NaN, so the run ends at once (as
/// diverged; `Scenario.run` then raises the `KeyboardInterrupt` and drops the run). Until
/// then it is the law itself, call for call: the results are those of the law alone.
pub(crate) struct StopWhen<'a> {
    /// The law.
    pub inner: Box<dyn Controller>,
    /// Set once a stop is requested.
    pub stop: &'a std::sync::atomic::AtomicBool,
}

impl Controller for StopWhen<'_> {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn update(
        &mut self,
        t: f64,
        xi: &Vector8,
        xi_dot: &Vector8,
        reference: &ReferenceSample,
    ) -> ControlOutput {
        if self.stop.load(std::sync::atomic::Ordering::Relaxed) {
            return nan_output();
        }
        self.inner.update(t, xi, xi_dot, reference)
    }

    fn reset(&mut self) {
        self.inner.reset();
    }
}
