//! `uam.convergence(paths, cases=8)`: a convergence study of the integrator settings on
//! scenario and campaign files (`uam_sim::convergence`), with the rows of `uam
//! convergence`'s `convergence.csv`, its conclusion and each campaign's statistics (the rows
//! of `statistics.csv` and the verdicts of its rule).

use crate::errors::{config_errors, value_error, watch_signals};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use uam_config::load_convergence;
use uam_report::convergence::{conclusion_text, convergence_markdown};
use uam_sim::convergence::{ConvergenceResult, Leaf};

/// The study's result: `rows` (one dict per metric of a run at a setting, the columns of
/// `convergence.csv`), `conclusion` (a dict: the settings within tolerance, cheapest
/// first, the runs compared, the text), `statistics` (one dict per statistic of a campaign
/// at a setting, the columns of `statistics.csv`), `verdicts` (each campaign candidate's
/// verdict on its statistics), `markdown` (the text of `convergence.md`).
#[pyclass(frozen, name = "ConvergenceResult", module = "uam")]
pub struct PyConvergenceResult {
    result: ConvergenceResult,
}

/// A metric's value: a float, a text (a status), or `None` (no value).
fn leaf<'py>(py: Python<'py>, l: &Leaf) -> PyResult<Bound<'py, PyAny>> {
    Ok(match l {
        Leaf::Number(v) => v.into_pyobject(py)?.into_any(),
        Leaf::Text(s) => s.into_pyobject(py)?.into_any(),
        Leaf::Null => py.None().into_bound(py),
    })
}

#[pymethods]
impl PyConvergenceResult {
    /// One dict per metric of every run at every setting, in the order of
    /// `convergence.csv`: `source`, `integrator`, `run`, `evaluations`, `seconds`,
    /// `metric`, `reference`, `value` (float, str or None), `abs_diff`, `rel_diff`,
    /// `within`.
    #[getter]
    fn rows<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for r in self.result.rows() {
            let d = PyDict::new(py);
            d.set_item("source", r.source)?;
            d.set_item("integrator", r.integrator)?;
            d.set_item("run", r.run)?;
            d.set_item("evaluations", r.evaluations)?;
            d.set_item("seconds", r.seconds)?;
            d.set_item("metric", r.metric)?;
            d.set_item("reference", leaf(py, &r.reference)?)?;
            d.set_item("value", leaf(py, &r.value)?)?;
            d.set_item("abs_diff", r.abs_diff)?;
            d.set_item("rel_diff", r.rel_diff)?;
            d.set_item("within", r.within)?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// `cheaper` (a list of dicts `integrator`, `evaluations`, `ratio`: the settings within
    /// tolerance on every compared metric of every file, cheapest first), `compared_runs`,
    /// `reference` (the reference setting), `rel_tol`, `abs_tol` and `text` (the
    /// conclusion as `uam convergence` prints it).
    #[getter]
    fn conclusion<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.result.conclusion();
        let d = PyDict::new(py);
        let cheaper = PyList::empty(py);
        for s in &c.cheaper {
            let e = PyDict::new(py);
            e.set_item("integrator", s.setting.label())?;
            e.set_item("evaluations", s.evaluations)?;
            e.set_item("ratio", s.ratio)?;
            cheaper.append(e)?;
        }
        d.set_item("cheaper", cheaper)?;
        d.set_item("compared_runs", c.compared_runs)?;
        d.set_item("reference", c.reference.label())?;
        d.set_item("rel_tol", c.tolerance.rel)?;
        d.set_item("abs_tol", c.tolerance.abs)?;
        d.set_item("text", conclusion_text(&c))?;
        Ok(d)
    }

    /// One dict per statistic of every campaign at every setting, in the order of
    /// `statistics.csv`: `source`, `statistic`, `setting`, `kind` (`reference`, `check` or
    /// `candidate`), `value`, `allowed` (the move allowed from the reference) and `within`
    /// (a candidate's verdict on it; `None` for the reference and the checks).
    #[getter]
    fn statistics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for cs in self.result.statistics() {
            for r in cs.records() {
                let d = PyDict::new(py);
                d.set_item("source", r.source)?;
                d.set_item("statistic", r.statistic)?;
                d.set_item("setting", r.setting)?;
                d.set_item("kind", r.kind.as_str())?;
                d.set_item("value", r.value)?;
                d.set_item("allowed", r.allowed)?;
                d.set_item("within", r.within)?;
                list.append(d)?;
            }
        }
        Ok(list)
    }

    /// One dict per candidate of every campaign, the verdict of its statistics rule:
    /// `source`, `setting`, `evaluations`, `statistics_outside`, `worst` (the statistic
    /// that uses most of its allowed move) and `worst_share` (its move over the move
    /// allowed), `runs_beyond` (runs with a metric beyond the per-run tolerance),
    /// `checks_beyond` (the checks' count), `passes`.
    #[getter]
    fn verdicts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for cs in self.result.statistics() {
            for v in &cs.verdicts {
                let d = PyDict::new(py);
                d.set_item("source", &cs.source)?;
                d.set_item("setting", &v.setting)?;
                d.set_item("evaluations", v.evaluations)?;
                d.set_item("statistics_outside", v.statistics_outside)?;
                d.set_item("worst", v.worst.as_ref().map(|w| w.0.as_str()))?;
                d.set_item("worst_share", v.worst.as_ref().map(|w| w.1))?;
                d.set_item("runs_beyond", v.runs_beyond)?;
                d.set_item("checks_beyond", cs.checks_beyond)?;
                d.set_item("passes", v.passes)?;
                list.append(d)?;
            }
        }
        Ok(list)
    }

    /// The text of `convergence.md`: every source's table and the conclusion.
    #[getter]
    fn markdown(&self) -> String {
        convergence_markdown(&self.result)
    }

    /// The rows as a `pandas.DataFrame` (needs pandas); `table="statistics"` gives the
    /// campaigns' statistics instead, `table="verdicts"` their verdicts.
    #[pyo3(signature = (table = "rows"))]
    fn to_pandas<'py>(&self, py: Python<'py>, table: &str) -> PyResult<Bound<'py, PyAny>> {
        let data = match table {
            "rows" => self.rows(py)?,
            "statistics" => self.statistics(py)?,
            "verdicts" => self.verdicts(py)?,
            other => {
                return Err(value_error(format!(
                    "table must be \"rows\", \"statistics\" or \"verdicts\", not {other:?}"
                )))
            }
        };
        let pd = py.import("pandas").map_err(|e| {
            pyo3::exceptions::PyImportError::new_err(format!(
                "to_pandas() needs pandas (pip install pandas): {e}"
            ))
        })?;
        pd.call_method1("DataFrame", (data,))
    }

    fn __repr__(&self) -> String {
        format!(
            "ConvergenceResult({} sources, {} rows)",
            self.result.studies.len(),
            self.result.rows().len()
        )
    }
}

/// A convergence study of scenario and campaign files (a campaign file is one with a
/// `base` key, of which the first `cases` cases are studied): every run at RK4 1 ms, its
/// checks and coarser or adaptive settings, every metric compared, as `uam convergence`.
///
/// With `statistics=True` every campaign runs at the settings of its statistics rule only
/// (as `uam convergence --statistics`); its statistics are judged either way.
///
/// Runs in parallel on `threads` threads (default: all cores) without the GIL. Raises
/// `InputError` for files that cannot be used (before anything runs). Ctrl-C raises
/// `KeyboardInterrupt` within about 0.1 s of the runs in flight ending (no new run
/// starts).
#[pyfunction]
#[pyo3(signature = (paths, cases = 8, threads = None, statistics = false))]
pub fn convergence(
    py: Python<'_>,
    paths: Vec<PathBuf>,
    cases: usize,
    threads: Option<usize>,
    statistics: bool,
) -> PyResult<PyConvergenceResult> {
    if cases == 0 {
        return Err(value_error("cases must be at least 1"));
    }
    if paths.is_empty() {
        return Err(value_error("give at least one scenario or campaign file"));
    }
    if threads == Some(0) {
        return Err(value_error("threads must be at least 1"));
    }
    let mut study = load_convergence(&paths, cases).map_err(|es| config_errors(py, &es))?;
    if statistics {
        study.statistics_only();
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| value_error(format!("cannot start {threads:?} threads: {e}")))?;
    let stop = AtomicBool::new(false);
    let (outcome, interrupt) = py.detach(|| {
        std::thread::scope(|s| {
            let h = s.spawn(|| {
                pool.install(|| study.run_until(&mut |_| {}, &|| stop.load(Ordering::Relaxed)))
            });
            let interrupt = watch_signals(|| !h.is_finished(), &stop, |_| {});
            (h.join(), interrupt)
        })
    });
    let outcome = outcome
        .map_err(|_| pyo3::exceptions::PyRuntimeError::new_err("a convergence run panicked"))?;
    if let Some(e) = interrupt {
        return Err(e);
    }
    match outcome.map_err(|e| value_error(e.to_string()))? {
        Some(result) => Ok(PyConvergenceResult { result }),
        None => Err(pyo3::exceptions::PyKeyboardInterrupt::new_err(
            "the convergence study was stopped",
        )),
    }
}
