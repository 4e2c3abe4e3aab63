//! `uam.Tuning`: a tune file run from Python with the `Tuner` of uam-tune (CMA-ES over a
//! controller's gains, a checkpoint per generation, an exact resume) and the result folder
//! of `uam tune` (uam-report).

use crate::errors::{config_errors, value_error, watch_signals};
use crate::scenario::json_to_python;
use numpy::IntoPyArray;
use pyo3::exceptions::{PyOSError, PyRuntimeError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;
use uam_report::campaign::summarize_named;
use uam_report::tune::{best_toml, write_tuning, TuneRun};
use uam_tune::{Checkpoint, Generation, Tuned, Tuner, Tuning};

/// A tune file, checked (its bases, free values, objective, budget).
#[pyclass(frozen, name = "Tuning", module = "uam")]
pub struct PyTuning {
    inner: Arc<Tuning>,
}

/// A finished tuning: the best gains, the history, the before/after comparison.
#[pyclass(frozen, name = "TuningResult", module = "uam")]
pub struct PyTuningResult {
    tuning: Arc<Tuning>,
    tuned: Tuned,
    run: TuneRun,
    /// The last generation's checkpoint (written as `checkpoint.json` by `write`).
    checkpoint: Option<Checkpoint>,
}

/// The checkpoint file in `dir`.
fn checkpoint_file(dir: &Path) -> PathBuf {
    dir.join("checkpoint.json")
}

/// The checkpoint in `dir` if there is one, checked against the tuning.
fn read_checkpoint(dir: &Path, t: &Tuning) -> PyResult<Option<Checkpoint>> {
    let path = checkpoint_file(dir);
    if !path.is_file() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path)
        .map_err(|e| PyOSError::new_err(format!("cannot read {}: {e}", path.display())))?;
    let ck: Checkpoint = serde_json::from_str(&text).map_err(|e| {
        value_error(format!(
            "{}:{}:{}: not a checkpoint of a tuning: {e}",
            path.display(),
            e.line(),
            e.column()
        ))
    })?;
    t.check_checkpoint(&ck)
        .map_err(|why| value_error(format!("{}: {why}", path.display())))?;
    Ok(Some(ck))
}

fn write_checkpoint(dir: &Path, ck: &Checkpoint) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    uam_report::write_json_atomic(checkpoint_file(dir), ck).map_err(|e| e.to_string())
}

/// What one generation tells `progress`.
fn generation_dict<'py>(py: Python<'py>, g: &Generation) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("stage", g.stage)?;
    d.set_item("stages", g.stages)?;
    d.set_item("generation", g.stats.generation)?;
    d.set_item("evaluations", g.stats.evaluations)?;
    d.set_item("best", g.stats.best)?;
    d.set_item("median", g.stats.median)?;
    d.set_item("best_so_far", g.stats.best_so_far)?;
    d.set_item("step_size", g.stats.sigma)?;
    d.set_item("scores", g.scores.clone().into_pyarray(py))?;
    Ok(d)
}

/// Runs `work` on a thread of its own without the GIL, looking for Ctrl-C meanwhile;
/// returns its result and the interrupt, if one came.
fn detached<T: Send>(
    py: Python<'_>,
    stop: &AtomicBool,
    work: impl FnOnce() -> T + Send,
) -> PyResult<(T, Option<PyErr>)> {
    let (out, interrupt) = py.detach(|| {
        std::thread::scope(|s| {
            let h = s.spawn(work);
            let interrupt = watch_signals(|| !h.is_finished(), stop, |_| {});
            (h.join(), interrupt)
        })
    });
    let out = out.map_err(|_| PyRuntimeError::new_err("the tuning panicked"))?;
    Ok((out, interrupt))
}

/// Steps the tuning to its end (from the checkpoint in `checkpoint` if there is one),
/// writing the checkpoint and calling `progress` after every generation; returns the
/// outcome and the last checkpoint.
fn search(
    py: Python<'_>,
    t: &Tuning,
    pool: &rayon::ThreadPool,
    stop: &AtomicBool,
    done: &AtomicU64,
    progress: &Option<Py<PyAny>>,
    checkpoint: &Option<PathBuf>,
) -> PyResult<(uam_tune::Outcome, Option<Checkpoint>)> {
    let could_not = |e: String| PyRuntimeError::new_err(format!("the tuning could not go on: {e}"));
    let tick = || {
        done.fetch_add(1, Ordering::Relaxed);
    };
    let resume = match checkpoint {
        Some(dir) => read_checkpoint(dir, t)?,
        None => None,
    };
    let mut last = resume.clone();
    let (tuner, interrupt) = detached(py, stop, || pool.install(|| Tuner::new(t, resume)))?;
    let mut tuner = tuner.map_err(value_error)?;
    if let Some(e) = interrupt {
        return Err(e);
    }
    loop {
        let (g, interrupt) = detached(py, stop, || pool.install(|| tuner.step(&tick)))?;
        let Some(g) = g.map_err(could_not)? else {
            break;
        };
        if let Some(dir) = checkpoint {
            write_checkpoint(dir, &g.checkpoint).map_err(PyOSError::new_err)?;
        }
        // A Ctrl-C during the generation, or an exception of `progress`, stops the tuning
        // here, at this generation's checkpoint.
        let called = match progress {
            Some(f) => f.call1(py, (generation_dict(py, &g)?,)).map(|_| ()),
            None => Ok(()),
        };
        last = Some(g.checkpoint);
        if let Some(e) = interrupt {
            return Err(e);
        }
        called?;
        py.check_signals()?;
    }
    let outcome = tuner
        .outcome()
        .ok_or_else(|| could_not("the search ended before its stages".into()))?;
    Ok((outcome, last))
}

#[pymethods]
impl PyTuning {
    /// Reads and checks a tune file. Raises `InputError` with the `file:line:col` text of
    /// every problem.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<PyTuning> {
        Tuning::load(&path)
            .map(|t| PyTuning { inner: Arc::new(t) })
            .map_err(|e| config_errors(py, &e))
    }

    /// Reads and checks a tune file from TOML text. `path` names it in messages and anchors
    /// its bases (default: `<tuning>` in the current folder).
    #[staticmethod]
    #[pyo3(signature = (text, path = None))]
    fn from_toml(py: Python<'_>, text: &str, path: Option<PathBuf>) -> PyResult<PyTuning> {
        let path = path.unwrap_or_else(|| PathBuf::from("<tuning>"));
        Tuning::from_text(&path, text)
            .map(|t| PyTuning { inner: Arc::new(t) })
            .map_err(|e| config_errors(py, &e))
    }

    /// The tuning's name (its result folder).
    #[getter]
    fn name(&self) -> &str {
        &self.inner.file.name
    }

    /// The free values' labels (`beta[eta1]`, ...), in order.
    #[getter]
    fn free(&self) -> Vec<String> {
        self.inner.free.iter().map(|f| f.label()).collect()
    }

    /// Number of stages: 1, plus the trade-off's weights.
    #[getter]
    fn stages(&self) -> usize {
        self.inner.stages()
    }

    /// Number of cases each candidate runs.
    #[getter]
    fn cases(&self) -> usize {
        self.inner.n_cases()
    }

    /// Runs the tuning on `threads` threads (default: all cores) without the GIL, then the
    /// before/after comparison; results do not depend on the number of threads.
    ///
    /// `progress(generation)` is called after every generation with a dict: `stage`,
    /// `stages`, `generation`, `evaluations`, `best`, `median`, `best_so_far`,
    /// `step_size`, `scores` (the candidates' scores). An exception it raises stops the
    /// tuning after that generation and is raised again.
    ///
    /// With `checkpoint = DIR`, the optimizer's state is written to `DIR/checkpoint.json`
    /// after every generation (the file of `uam tune`), and a run finds it there: a tuning
    /// stopped (Ctrl-C, an exception of `progress`, a killed interpreter) continues at its
    /// last finished generation and gives the uninterrupted tuning's result.
    ///
    /// Ctrl-C raises `KeyboardInterrupt` once the generation running has finished (and,
    /// with `checkpoint`, has been written).
    #[pyo3(signature = (threads = None, progress = None, checkpoint = None))]
    fn run(
        &self,
        py: Python<'_>,
        threads: Option<usize>,
        progress: Option<Py<PyAny>>,
        checkpoint: Option<PathBuf>,
    ) -> PyResult<PyTuningResult> {
        if threads == Some(0) {
            return Err(value_error("threads must be at least 1"));
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.unwrap_or(0))
            .build()
            .map_err(|e| value_error(format!("cannot start {threads:?} threads: {e}")))?;
        let t: &Tuning = &self.inner;
        let stop = AtomicBool::new(false);
        let done = AtomicU64::new(0);
        let start = Instant::now();
        let (outcome, last) = search(py, t, &pool, &stop, &done, &progress, &checkpoint)?;
        let seconds = start.elapsed().as_secs_f64();
        let cmp_start = Instant::now();
        let (tuned, interrupt) = detached(py, &stop, || {
            pool.install(|| {
                let mut tuned = t.finish(outcome);
                tuned.compare(t, &|| ());
                tuned
            })
        })?;
        if let Some(e) = interrupt {
            return Err(e);
        }
        let run = TuneRun {
            command_path: t.path.display().to_string(),
            threads: pool.current_num_threads(),
            evaluations_run: done.load(Ordering::Relaxed),
            seconds,
            comparison_seconds: cmp_start.elapsed().as_secs_f64(),
        };
        Ok(PyTuningResult {
            tuning: self.inner.clone(),
            tuned,
            run,
            checkpoint: last,
        })
    }
}

/// The history's columns, as `history.csv` holds them.
const HISTORY_COLUMNS: [&str; 8] = [
    "stage",
    "weight",
    "generation",
    "evaluations",
    "best",
    "median",
    "step_size",
    "generation_best",
];

#[pymethods]
impl PyTuningResult {
    /// The tuned free values by label (`beta[eta1]`: value), rounded as `best.toml` writes
    /// them.
    #[getter]
    fn best<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (label, v) in self.tuned.best_gains(&self.tuning) {
            d.set_item(label, v)?;
        }
        Ok(d)
    }

    /// The text of `best.toml` (its comment lines, then the tuned `[[controllers]]` block).
    #[getter]
    fn best_toml(&self) -> PyResult<String> {
        best_toml(&self.tuning, &self.tuned, &self.run.command_path)
            .map_err(|e| value_error(e.to_string()))
    }

    /// The tuned `[[controllers]]` block alone, as it goes into a scenario.
    #[getter]
    fn controllers_toml(&self) -> PyResult<String> {
        self.tuned
            .controllers_toml(&self.tuning)
            .map_err(value_error)
    }

    /// The starting and the tuned gains' scores (objective + penalties) on the tuning's
    /// cases.
    #[getter]
    fn scores(&self) -> (f64, f64) {
        (self.tuned.start_score.total, self.tuned.best_score.total)
    }

    /// Evaluations of every stage.
    #[getter]
    fn evaluations(&self) -> u64 {
        self.tuned.evaluations
    }

    /// Every generation of every stage, as numpy arrays by column (`history.csv`'s:
    /// `stage`, `weight` (NaN for stage 0), `generation`, `evaluations`, `best` (best so
    /// far), `median`, `step_size`, `generation_best`).
    #[getter]
    fn history<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let h = &self.tuned.history;
        let weight = |stage: usize| {
            self.tuned
                .stages
                .iter()
                .find(|s| s.stage == stage)
                .and_then(|s| s.weight)
                .unwrap_or(f64::NAN)
        };
        let cols: [Vec<f64>; 8] = [
            h.iter().map(|r| r.stage as f64).collect(),
            h.iter().map(|r| weight(r.stage)).collect(),
            h.iter().map(|r| r.generation as f64).collect(),
            h.iter().map(|r| r.evaluations as f64).collect(),
            h.iter().map(|r| r.best_so_far).collect(),
            h.iter().map(|r| r.median).collect(),
            h.iter().map(|r| r.sigma).collect(),
            h.iter().map(|r| r.best).collect(),
        ];
        let d = PyDict::new(py);
        for (name, col) in HISTORY_COLUMNS.iter().zip(cols) {
            d.set_item(name, col.into_pyarray(py))?;
        }
        Ok(d)
    }

    /// The history as a `pandas.DataFrame` (needs pandas).
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pd = py.import("pandas").map_err(|e| {
            pyo3::exceptions::PyImportError::new_err(format!(
                "to_pandas() needs pandas (pip install pandas): {e}"
            ))
        })?;
        pd.call_method1("DataFrame", (self.history(py)?,))
    }

    /// The before/after comparison: `held_out` (whether the campaign's cases are another
    /// seed's than the tuning's), `scenarios` (per scenario base, robot scenario bases too,
    /// one dict per controller:
    /// `scenario`, `controller`, `status`, `metrics`), `campaign` (one dict per controller,
    /// as `CampaignResult.summary`; None without a campaign).
    #[getter]
    fn comparison<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let Some(cmp) = &self.tuned.comparison else {
            return Ok(d);
        };
        d.set_item("held_out", cmp.held_out)?;
        let scenarios = PyList::empty(py);
        for (sc, runs) in &cmp.scenarios {
            for r in runs {
                let e = PyDict::new(py);
                e.set_item("scenario", &sc.name)?;
                e.set_item("controller", &r.name)?;
                e.set_item("status", format!("{:?}", r.result.status).to_lowercase())?;
                let m = serde_json::to_value(&r.metrics).map_err(|e| value_error(e.to_string()))?;
                e.set_item("metrics", json_to_python(py, &m)?)?;
                scenarios.append(e)?;
            }
        }
        // A robot scenario base: the same entries.
        for (sc, runs) in &cmp.robots {
            for r in runs {
                let e = PyDict::new(py);
                e.set_item("scenario", &sc.name)?;
                e.set_item("controller", &r.name)?;
                e.set_item("status", format!("{:?}", r.result.status).to_lowercase())?;
                let m = serde_json::to_value(&r.metrics).map_err(|e| value_error(e.to_string()))?;
                e.set_item("metrics", json_to_python(py, &m)?)?;
                scenarios.append(e)?;
            }
        }
        d.set_item("scenarios", scenarios)?;
        d.set_item("campaign", campaign_summary(py, cmp)?)?;
        Ok(d)
    }

    /// Writes the result folder of `uam tune` under `out_dir/<name>/` (best.toml,
    /// history.csv, checkpoint.json, the figures, the comparison's folders, summary.md,
    /// index.html); returns the folder. The files are those `uam tune` writes for the same
    /// tune file (but the timings in summary.md and index.html).
    fn write(&self, py: Python<'_>, out_dir: PathBuf) -> PyResult<PathBuf> {
        let dir = out_dir.join(&self.tuning.file.name);
        py.detach(|| {
            if let Some(ck) = &self.checkpoint {
                write_checkpoint(&dir, ck)?;
            }
            write_tuning(&dir, &self.tuning, &self.tuned, &self.run).map_err(|e| e.to_string())
        })
        .map_err(PyOSError::new_err)?;
        Ok(dir)
    }
}

/// The comparison campaign's summary, one dict per controller.
fn campaign_summary<'py>(
    py: Python<'py>,
    cmp: &uam_tune::Comparison,
) -> PyResult<Option<Bound<'py, PyList>>> {
    let Some((c, records)) = &cmp.campaign else {
        return Ok(None);
    };
    let list = PyList::empty(py);
    // Named by the campaign's own metrics (a robot's on a robot file's robot).
    let names: Vec<String> = c
        .runner()
        .metric_columns()
        .into_iter()
        .map(|m| m.name)
        .collect();
    for s in summarize_named(records, &c.controllers, &names) {
        let d = PyDict::new(py);
        d.set_item("controller", &s.controller)?;
        d.set_item("runs", s.runs)?;
        d.set_item("completed", s.completed)?;
        d.set_item("success_rate", s.success_rate)?;
        for (name, st) in &s.metrics {
            d.set_item(format!("{name}_median"), st.median)?;
            d.set_item(format!("{name}_p95"), st.p95)?;
        }
        list.append(d)?;
    }
    Ok(Some(list))
}
