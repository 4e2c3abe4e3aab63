//! `uam.Scenario` and `uam.RunResult`: scenario files run from Python, with the shipped laws
//! and controllers written in Python in the same loop.

use crate::controller::{Failure, PyController, StopWhen};
use crate::errors::{config_errors, value_error, watch_signals};
use numpy::ndarray::Array1;
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use uam_sim::scenario::{ControllerRun, RunError, Scenario};
use uam_sim::{RunStatus, Trace};

/// A scenario: plant, reference, timing, effects, events, limits, controllers and metrics, as
/// read from a TOML file (see the README, "Writing a scenario").
#[pyclass(frozen, name = "Scenario", module = "uam")]
pub struct PyScenario {
    /// The loaded scenario.
    pub inner: Arc<Scenario>,
}

/// The run of one controller of a scenario.
///
/// `trace` is a dict of numpy arrays named as the columns of `trace.csv`; `metrics` the
/// `metrics` object of `metrics.json` (as a dict); `status` is `"completed"` or `"diverged"`,
/// with `reason` and `diverged_at` (s) for a divergence.
#[pyclass(frozen, name = "RunResult", module = "uam")]
pub struct PyRunResult {
    scenario: Arc<Scenario>,
    run: ControllerRun,
    /// The reason of a divergence, when it is more precise than the status's (a non-finite
    /// command of a Python controller).
    reason: Option<String>,
    diverged_at: Option<f64>,
    trace: OnceLock<Py<PyDict>>,
    metrics: OnceLock<Py<PyAny>>,
}

/// The columns of a trace, in the order and with the names of `trace.csv`.
pub fn trace_dict<'py>(py: Python<'py>, t: &Trace) -> PyResult<Bound<'py, PyDict>> {
    let header = uam_report::scenario::trace_header();
    let d = PyDict::new(py);
    let mut names = header.iter();
    let mut put = |values: Vec<f64>| -> PyResult<()> {
        let name = names
            .next()
            .ok_or_else(|| value_error("internal: more trace columns than names"))?;
        d.set_item(name, Array1::from(values).into_pyarray(py))
    };
    put(t.t.clone())?;
    for rows in [
        &t.xi,
        &t.xi_dot,
        &t.reference,
        &t.error,
        &t.sliding,
        &t.generalized_force,
        &t.beta,
        &t.alpha,
    ] {
        for i in 0..8 {
            put(rows.iter().map(|r| r[i]).collect())?;
        }
    }
    for j in 0..6 {
        put(t.actuators.iter().map(|a| a[j]).collect())?;
    }
    put(t
        .saturated
        .iter()
        .map(|s| f64::from(u8::from(*s)))
        .collect())?;
    put(t.payload.clone())?;
    Ok(d)
}

/// A JSON value as Python objects (through the `json` module: the same dict as the file).
pub fn json_to_python<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).map_err(|e| value_error(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

impl PyRunResult {
    fn new(scenario: Arc<Scenario>, run: ControllerRun, reason: Option<String>) -> Self {
        let diverged_at = match run.result.status {
            RunStatus::Completed => None,
            RunStatus::Diverged { t, .. } => Some(t),
        };
        PyRunResult {
            scenario,
            run,
            reason,
            diverged_at,
            trace: OnceLock::new(),
            metrics: OnceLock::new(),
        }
    }
}

#[pymethods]
impl PyRunResult {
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

    /// Why the run diverged (`None` when it completed).
    #[getter]
    fn reason(&self) -> Option<String> {
        match (&self.reason, self.run.result.status) {
            (Some(r), _) => Some(r.clone()),
            (None, RunStatus::Completed) => None,
            (None, RunStatus::Diverged { why, .. }) => Some(why.to_string()),
        }
    }

    /// Time of the divergence (s), `None` when the run completed.
    #[getter]
    fn diverged_at(&self) -> Option<f64> {
        self.diverged_at
    }

    /// Whether the run ended as the scenario expects (completed, or diverged when the
    /// scenario lists it in `expect_diverged`).
    #[getter]
    fn as_expected(&self) -> bool {
        self.run.as_expected(&self.scenario)
    }

    /// The trace: a dict of numpy arrays, one per column of `trace.csv` (`t`, `x` .. `eta2`,
    /// `vx` .. `deta2`, `ref_*`, `e_*`, `s_*`, `U_*`, `beta_*`, `alpha_*`, `u1` .. `u4`,
    /// `tau1`, `tau2`, `saturated`, `payload_mass`), one row per control period.
    #[getter]
    fn trace(&self, py: Python<'_>) -> PyResult<Py<PyDict>> {
        if let Some(d) = self.trace.get() {
            return Ok(d.clone_ref(py));
        }
        let d = trace_dict(py, &self.run.result.trace)?.unbind();
        Ok(self.trace.get_or_init(|| d).clone_ref(py))
    }

    /// The metrics (the `metrics` object of `metrics.json`): windows, settling times,
    /// effort, chattering, time at the limits, final gains, status.
    #[getter]
    fn metrics(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        if let Some(m) = self.metrics.get() {
            return Ok(m.clone_ref(py));
        }
        let v = serde_json::to_value(&self.run.metrics).map_err(|e| value_error(e.to_string()))?;
        let m = json_to_python(py, &v)?.unbind();
        Ok(self.metrics.get_or_init(|| m).clone_ref(py))
    }

    /// The trace as a `pandas.DataFrame` (needs pandas).
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pd = py.import("pandas").map_err(|e| {
            pyo3::exceptions::PyImportError::new_err(format!(
                "to_pandas() needs pandas (pip install pandas): {e}"
            ))
        })?;
        pd.call_method1("DataFrame", (self.trace(py)?,))
    }

    /// Writes the result folder of this run, `out_dir/<scenario>/` (trace, metrics, figures,
    /// page), as `uam run` does; returns the folder. `uam.write_results` writes several
    /// runs of one scenario side by side.
    fn write(&self, py: Python<'_>, out_dir: PathBuf) -> PyResult<PathBuf> {
        write_runs(py, &self.scenario, &[&self.run], &out_dir)
    }

    fn __repr__(&self) -> String {
        match self.reason() {
            None => format!("RunResult({:?}, completed)", self.run.name),
            Some(r) => format!("RunResult({:?}, diverged: {r})", self.run.name),
        }
    }
}

fn write_runs(
    py: Python<'_>,
    scenario: &Scenario,
    runs: &[&ControllerRun],
    out: &Path,
) -> PyResult<PathBuf> {
    let runs: Vec<ControllerRun> = runs.iter().map(|r| (*r).clone()).collect();
    py.detach(|| uam_report::scenario::write_scenario(scenario, &runs, out))
        .map(|w| w.dir)
        .map_err(|e| pyo3::exceptions::PyOSError::new_err(e.to_string()))
}

/// Writes the result folder of several runs of one scenario side by side (the comparison
/// table and figures of `uam run`): `out_dir/<scenario>/`. Returns the folder.
#[pyfunction]
pub fn write_results(
    py: Python<'_>,
    results: Vec<PyRef<'_, PyRunResult>>,
    out_dir: PathBuf,
) -> PyResult<PathBuf> {
    let Some(first) = results.first() else {
        return Err(value_error("write_results: no results to write"));
    };
    let scenario = first.scenario.clone();
    if results.iter().any(|r| !Arc::ptr_eq(&r.scenario, &scenario)) {
        return Err(value_error(
            "write_results: the results must come from the same run of one scenario",
        ));
    }
    let runs: Vec<&ControllerRun> = results.iter().map(|r| &r.run).collect();
    write_runs(py, &scenario, &runs, &out_dir)
}

/// The controllers passed to `run`: `(name, object)` pairs.
fn python_controllers(
    py: Python<'_>,
    controllers: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<(String, Py<PyAny>)>> {
    let Some(c) = controllers else {
        return Ok(Vec::new());
    };
    let d = c.cast::<PyDict>().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err(
            "controllers must be a dict of name -> controller object (with update(t, xi, \
             xi_dot, reference))",
        )
    })?;
    let mut out = Vec::new();
    for (k, v) in d.iter() {
        let name: String = k.extract().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err("controller names must be strings")
        })?;
        out.push((name, v.unbind()));
    }
    let _ = py;
    Ok(out)
}

#[pymethods]
impl PyScenario {
    /// Reads and checks a scenario file and the parameter files it names. Raises
    /// `InputError` with the `file:line:col: field ...` text of every problem.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Py<PyAny>> {
        // A file that names a robot file is a `uam.RobotScenario`.
        if let Ok(text) = uam_config::read_text(&path) {
            if let Some(r) = crate::robot_scenario::PyRobotScenario::try_from_text(py, &path, &text)
            {
                return Ok(Py::new(py, r?)?.into_any());
            }
        }
        let sc = uam_config::ScenarioFile::load(&path)
            .map(|s| PyScenario { inner: Arc::new(s) })
            .map_err(|e| config_errors(py, &e))?;
        Ok(Py::new(py, sc)?.into_any())
    }

    /// Reads and checks a scenario from TOML text. `path` names it in messages and anchors
    /// its relative paths (default: `<scenario>` in the current folder).
    #[staticmethod]
    #[pyo3(signature = (text, path = None))]
    fn from_toml(py: Python<'_>, text: &str, path: Option<PathBuf>) -> PyResult<Py<PyAny>> {
        let path = path.unwrap_or_else(|| PathBuf::from("<scenario>"));
        if let Some(r) = crate::robot_scenario::PyRobotScenario::try_from_text(py, &path, text) {
            return Ok(Py::new(py, r?)?.into_any());
        }
        let sc = uam_config::ScenarioFile::from_text(&path, text)
            .map(|s| PyScenario { inner: Arc::new(s) })
            .map_err(|e| config_errors(py, &e))?;
        Ok(Py::new(py, sc)?.into_any())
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

    /// The seed of the scenario's `[effects]` (gusts, noise, jitter; 0 by default).
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.run.effects_config().seed
    }

    /// The names of the scenario's own controllers.
    #[getter]
    fn controllers(&self) -> Vec<String> {
        self.inner
            .controllers
            .iter()
            .map(|c| c.config.name.clone())
            .collect()
    }

    /// The plant's parameters (with the mismatch of `[effects]`, if any).
    #[getter]
    fn plant_params(&self) -> crate::params::PyParams {
        crate::params::PyParams::new(self.inner.run.plant().params().clone())
    }

    /// The nominal parameters of the scenario's first controller (the model a controller of
    /// yours would know: without the payload and the mismatch).
    #[getter]
    fn nominal_params(&self) -> crate::params::PyParams {
        crate::params::PyParams::new(
            self.inner
                .controllers
                .first()
                .map(|c| c.nominal.clone())
                .unwrap_or_else(|| self.inner.run.plant().params().clone()),
        )
    }

    /// Runs the scenario's controllers (unless `builtin=False`) and `controllers`, a dict of
    /// name -> object with `update(t, xi, xi_dot, reference)` returning 6 values (rotor
    /// thrusts, N; joint torques, N m) or 8 (a generalized force U), and optionally
    /// `reset()` (called before the run). Returns one `RunResult` per controller, the
    /// scenario's first, in order.
    ///
    /// The shipped laws run in parallel on `threads` threads (default: all cores) without
    /// the GIL; the Python controllers run on the calling thread, one after the other. An
    /// exception raised by a controller comes out of `run` as that exception, with the time
    /// added to its message; a result that is not 6 or 8 numbers raises `ValueError`; a
    /// non-finite command ends that run as diverged, with the reason. Ctrl-C raises
    /// `KeyboardInterrupt` within about 0.1 s (the loop looks for it every 50 ms; the runs
    /// in flight stop at their next control period, no other starts).
    #[pyo3(signature = (controllers = None, threads = None, builtin = true))]
    fn run(
        &self,
        py: Python<'_>,
        controllers: Option<&Bound<'_, PyAny>>,
        threads: Option<usize>,
        builtin: bool,
    ) -> PyResult<Vec<PyRunResult>> {
        let sc = self.inner.clone();
        let adapters = self.adapters(py, controllers, builtin)?;
        if threads == Some(0) {
            return Err(value_error("threads must be at least 1"));
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.unwrap_or(0))
            .build()
            .map_err(|e| value_error(format!("cannot start {threads:?} threads: {e}")))?;
        let n_builtin = if builtin { sc.controllers.len() } else { 0 };
        // Ctrl-C while the shipped laws run: no other run starts, and the runs in flight end
        // within a control period (their laws command NaN from then on).
        let stop = AtomicBool::new(false);
        let (shipped, python, interrupt) = py.detach(|| {
            std::thread::scope(|s| {
                let sc2 = &sc;
                let stop = &stop;
                let handle = s.spawn(move || {
                    pool.install(|| {
                        (0..n_builtin)
                            .into_par_iter()
                            .map(|i| {
                                if stop.load(Ordering::Relaxed) {
                                    return None;
                                }
                                // The law, stopped within a control period by Ctrl-C.
                                Some(sc2.controller(i).and_then(|inner| {
                                    let mut law = StopWhen { inner, stop };
                                    let mut run = sc2.run_with(&mut law)?;
                                    run.config = Some(sc2.controllers[i].config.clone());
                                    Ok(run)
                                }))
                            })
                            .collect::<Vec<_>>()
                    })
                });
                // The Python controllers on this thread, which takes the GIL for each call
                // (and sees Ctrl-C).
                // An exception (Ctrl-C among them) ends the call: the other controllers do not
                // run, and the shipped laws stop at their next period.
                let mut python: Vec<(Result<ControllerRun, RunError>, Option<Failure>)> =
                    Vec::new();
                for mut a in adapters {
                    // `run_with` calls the controller's reset() first.
                    let run = sc2.run_with(&mut a);
                    let failure = a.take_failure();
                    let raised = matches!(failure, Some(Failure::Raised(_)));
                    python.push((run, failure));
                    if raised {
                        stop.store(true, Ordering::Relaxed);
                        break;
                    }
                }
                let interrupt = watch_signals(|| !handle.is_finished(), stop, |_| {});
                (handle.join(), python, interrupt)
            })
        });
        let shipped = shipped.map_err(|_| {
            pyo3::exceptions::PyRuntimeError::new_err("a run of a shipped law panicked")
        })?;
        if let Some(e) = interrupt {
            return Err(e);
        }
        let mut out = Vec::new();
        for r in shipped.into_iter().flatten() {
            out.push(PyRunResult::new(sc.clone(), r.map_err(run_error)?, None));
        }
        for (run, failure) in python {
            let run = run.map_err(run_error)?;
            let reason = match failure {
                None => None,
                Some(Failure::Raised(e)) => return Err(e),
                Some(Failure::NonFinite { t, what }) => Some(format!(
                    "controller '{}' returned a non-finite command at t = {t} s ({what})",
                    run.name
                )),
            };
            let mut r = PyRunResult::new(sc.clone(), run, reason);
            if r.reason.is_some() {
                // The command's time, not the integrator's.
                r.diverged_at = r.reason.as_ref().and(failure_time(&r.run));
            }
            out.push(r);
        }
        Ok(out)
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario({:?}, {} s, controllers {:?})",
            self.inner.name,
            self.inner.duration(),
            self.controllers()
        )
    }
}

/// A scenario's run that could not start (a file's values are checked when it is read, so
/// this is a value changed since).
impl PyScenario {
    /// The Python controllers of `run`, each a `uam_control::Controller`; an error for a
    /// name whose result folder another controller (of the scenario, with `builtin`) has.
    fn adapters(
        &self,
        py: Python<'_>,
        controllers: Option<&Bound<'_, PyAny>>,
        builtin: bool,
    ) -> PyResult<Vec<PyController>> {
        let mine = python_controllers(py, controllers)?;
        let mut taken: Vec<String> = if builtin {
            self.controllers()
        } else {
            Vec::new()
        };
        let mut adapters = Vec::new();
        for (name, obj) in mine {
            let folder = uam_sim::scenario::folder_name(&name);
            if let Some(other) = taken
                .iter()
                .find(|n| uam_sim::scenario::folder_name(n) == folder)
            {
                return Err(value_error(format!(
                    "controller name {name:?} gives the same result folder `{folder}` as \
                     controller {other:?}"
                )));
            }
            taken.push(name.clone());
            adapters.push(PyController::new(
                py,
                &name,
                obj,
                self.inner.run.plant().params(),
            )?);
        }
        Ok(adapters)
    }
}

fn run_error(e: RunError) -> PyErr {
    value_error(e.to_string())
}

/// The time of the last trace row: the command that was not finite.
fn failure_time(run: &ControllerRun) -> Option<f64> {
    run.result.trace.t.last().copied()
}
