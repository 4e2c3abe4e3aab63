//! `uam.Campaign`: Monte Carlo campaigns (a base scenario and distributions over its values)
//! run from Python, with the runs table, the summary and the result folder of `uam campaign`.

use crate::errors::{config_errors, value_error, watch_signals};
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Instant;
use uam_config::CampaignPlan as Campaign;
use uam_report::campaign::{read_campaign, write_campaign_with_view, Manifest};
use uam_report::journal::{remove_journal, JournalHeader, JOURNAL_FILE};
use uam_report::resume::{self, End, OpenError, Start};
use uam_sim::campaign::{MetricColumn, RunRecord};

/// A campaign file, checked (its base scenario and every variation).
#[pyclass(frozen, name = "Campaign", module = "uam")]
pub struct PyCampaign {
    inner: Arc<Campaign>,
}

/// The runs of a campaign: `runs` (one dict per run: case, controller, sampled values,
/// status, reason, metrics), `summary` (one dict per controller: success rate, median and
/// 95th percentile of every metric over the completed runs), `write(out_dir)`.
#[pyclass(frozen, name = "CampaignResult", module = "uam")]
pub struct PyCampaignResult {
    plan: Arc<Campaign>,
    manifest: Manifest,
    records: Vec<RunRecord>,
    /// Wall time of the runs (s).
    #[pyo3(get)]
    elapsed: f64,
}

#[pymethods]
impl PyCampaign {
    /// Reads and checks a campaign file. Raises `InputError` with the `file:line:col`
    /// text of every problem.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<PyCampaign> {
        Campaign::load(&path)
            .map(|c| PyCampaign { inner: Arc::new(c) })
            .map_err(|e| config_errors(py, &e))
    }

    /// The campaign's name (its result folder).
    #[getter]
    fn name(&self) -> &str {
        &self.inner.file.name
    }

    /// Number of cases.
    #[getter]
    fn cases(&self) -> usize {
        self.inner.file.runs
    }

    /// The controllers run on every case.
    #[getter]
    fn controllers(&self) -> Vec<String> {
        self.inner.controllers.clone()
    }

    /// The per-run metrics its runs report, in the columns of `runs.csv`: \[P\]'s
    /// (`pos_rmse` ... `time_at_limit`), or on a robot file's robot the robot's own (per
    /// window, then per channel by name: `arm_elbow_rmse`, ...).
    #[getter]
    fn metrics(&self) -> Vec<String> {
        names(&self.inner.runner().metric_columns())
    }

    /// The unit of each metric of `metrics`, by name.
    #[getter]
    fn units<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        units(py, &self.inner.runner().metric_columns())
    }

    /// On a robot file's robot, its channels (`x` ... `psi`, then the joints by name);
    /// `None` on \[P\]'s robot.
    #[getter]
    fn channels(&self) -> Option<Vec<String>> {
        self.inner.robot.as_ref().map(|r| r.channels.clone())
    }

    /// Runs the cases `[start, end)` (default: all) of every controller, in parallel on
    /// `threads` threads (default: all cores) without the GIL; results do not depend on the
    /// number of threads. `progress` prints the count of finished runs to `sys.stderr`.
    ///
    /// With `journal = out_dir`, every finished run goes to `out_dir/<campaign>/journal.jsonl`
    /// as it ends, the journal of `uam campaign --out out_dir`: a run interrupted (Ctrl-C, a
    /// killed interpreter) continues where it stopped when run again with the same
    /// `journal`, from Python or with `uam campaign FILE --out out_dir --resume`, and gives
    /// the same runs as an uninterrupted one; `write(out_dir)` then removes the journal.
    ///
    /// Ctrl-C raises `KeyboardInterrupt` within half a second: no new run starts, the runs in
    /// flight finish (and are journaled), the interpreter goes on.
    #[pyo3(signature = (threads = None, progress = true, cases = None, journal = None))]
    fn run(
        &self,
        py: Python<'_>,
        threads: Option<usize>,
        progress: bool,
        cases: Option<(usize, usize)>,
        journal: Option<PathBuf>,
    ) -> PyResult<PyCampaignResult> {
        let c = self.inner.clone();
        let range = match cases {
            Some((a, b)) if a < b && b <= c.file.runs => a..b,
            Some((a, b)) => {
                return Err(value_error(format!(
                    "cases = ({a}, {b}): must satisfy 0 <= start < end <= {}",
                    c.file.runs
                )))
            }
            None => 0..c.file.runs,
        };
        if threads == Some(0) {
            return Err(value_error("threads must be at least 1"));
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.unwrap_or(0))
            .build()
            .map_err(|e| value_error(format!("cannot start {threads:?} threads: {e}")))?;
        let total = range.len() * c.controllers.len();
        // The journal's runs, and the journal to continue.
        let opened = match &journal {
            Some(out) => match open_journal(py, &c, out, range.clone())? {
                Opened::Complete(result) => return Ok(*result),
                Opened::Journal(j, done) => Some((j, done)),
            },
            None => None,
        };
        let n_before = opened.as_ref().map_or(0, |(_, done)| done.len());
        let done = AtomicUsize::new(n_before);
        let stop = AtomicBool::new(false);
        let start = Instant::now();
        let show = |py: Python<'_>, n: usize, end: &str| {
            if progress {
                let text = format!(
                    "\r{}: {n}/{total} runs, {:.0} s{end}",
                    c.file.name,
                    start.elapsed().as_secs_f64()
                );
                to_stderr(py, &text);
            }
        };
        let (outcome, interrupt) = py.detach(|| {
            std::thread::scope(|s| {
                let h =
                    s.spawn(|| pool.install(|| run_cases(&c, range.clone(), opened, &done, &stop)));
                // Progress every 5 polls (250 ms); Ctrl-C stops the dispatch of new runs.
                let mut polls = 0u32;
                let interrupt = watch_signals(
                    || !h.is_finished(),
                    &stop,
                    |py| {
                        polls += 1;
                        if polls.is_multiple_of(5) {
                            show(py, done.load(Ordering::Relaxed), "");
                        }
                    },
                );
                (h.join(), interrupt)
            })
        });
        let outcome = outcome
            .map_err(|_| pyo3::exceptions::PyRuntimeError::new_err("a campaign run panicked"))?;
        let journal_file = journal
            .as_ref()
            .map(|o| o.join(&c.file.name).join(JOURNAL_FILE));
        let ended = Ended {
            name: &c.file.name,
            done: done.load(Ordering::Relaxed),
            total,
            journal_file,
        };
        let records = ended.records(py, outcome, interrupt)?;
        show(py, total, "\n");
        let manifest = Manifest::of(&c, range, &records);
        Ok(PyCampaignResult {
            plan: c.clone(),
            manifest,
            records,
            elapsed: start.elapsed().as_secs_f64(),
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Campaign({:?}, {} cases, controllers {:?})",
            self.inner.file.name, self.inner.file.runs, self.inner.controllers
        )
    }
}

#[pymethods]
impl PyCampaignResult {
    /// One dict per run, in order of (case, controller): `run`, `controller`, the sampled
    /// values by target name (as TOML text), `status` (`completed`, `diverged` or
    /// `invalid`), `reason`, and the metrics of `metrics` by name (NaN where undefined).
    #[getter]
    fn runs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        let metrics = self.manifest.metric_names();
        for r in &self.records {
            let d = PyDict::new(py);
            d.set_item("run", r.run)?;
            d.set_item("controller", &r.controller)?;
            for (name, v) in self.manifest.values.iter().zip(&r.values) {
                d.set_item(name, v)?;
            }
            d.set_item("status", r.status.as_str())?;
            d.set_item("reason", &r.reason)?;
            for (name, v) in metrics.iter().zip(&r.metrics) {
                d.set_item(name, *v)?;
            }
            list.append(d)?;
        }
        Ok(list)
    }

    /// The per-run metrics of `runs`, in the columns of `runs.csv` (see `Campaign.metrics`).
    #[getter]
    fn metrics(&self) -> Vec<String> {
        self.manifest.metric_names()
    }

    /// The unit of each metric of `metrics`, by name.
    #[getter]
    fn units<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        units(py, &self.manifest.metric_columns())
    }

    /// The runs as columns: a dict of `run` (int64 array), `controller` and `status`
    /// (lists of text) and every metric of `metrics` by name (a float64 array, NaN where
    /// undefined), each in the order of `runs`.
    #[getter]
    fn arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let runs: Vec<i64> = self.records.iter().map(|r| r.run as i64).collect();
        d.set_item("run", runs.into_pyarray(py))?;
        let text = |f: &dyn Fn(&RunRecord) -> String| -> Vec<String> {
            self.records.iter().map(f).collect()
        };
        d.set_item("controller", text(&|r| r.controller.clone()))?;
        d.set_item("status", text(&|r| r.status.as_str().to_string()))?;
        for (k, name) in self.manifest.metric_names().iter().enumerate() {
            let col: Vec<f64> = self
                .records
                .iter()
                .map(|r| r.metrics.get(k).copied().unwrap_or(f64::NAN))
                .collect();
            d.set_item(name, col.into_pyarray(py))?;
        }
        Ok(d)
    }

    /// One dict per controller: `controller`, `runs`, `completed`, `success_rate`, and for
    /// every metric of `metrics` `<metric>_median` and `<metric>_p95` over the completed
    /// runs: the numbers of `summary.json` (the same function writes it).
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for s in self.manifest.summarize(&self.records) {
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
        Ok(list)
    }

    /// The runs as a `pandas.DataFrame` (needs pandas).
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pd = py.import("pandas").map_err(|e| {
            pyo3::exceptions::PyImportError::new_err(format!(
                "to_pandas() needs pandas (pip install pandas): {e}"
            ))
        })?;
        pd.call_method1("DataFrame", (self.runs(py)?,))
    }

    /// Writes the result folder of `uam campaign` under `out_dir/<campaign>/` (runs.csv,
    /// envelope.csv, campaign.json, the summary, and with `figures` the figures and page);
    /// returns the folder.
    /// The files are those `uam campaign` writes for the same runs (with `figures`, the
    /// pages with the worst cases' 3-D view). A journal of this campaign in that folder
    /// (from `run(journal=out_dir)`) is removed once the folder is written.
    #[pyo3(signature = (out_dir, figures = true))]
    fn write(&self, py: Python<'_>, out_dir: PathBuf, figures: bool) -> PyResult<PathBuf> {
        let dir = py
            .detach(|| {
                let worst = if figures {
                    Some(uam_report::viewer::campaign_view(
                        &self.plan,
                        &self.records,
                    )?)
                } else {
                    None
                };
                let w = write_campaign_with_view(
                    &self.manifest,
                    &self.records,
                    &out_dir,
                    figures,
                    worst.as_ref(),
                )?;
                let journal = w.dir.join(JOURNAL_FILE);
                let header =
                    JournalHeader::of(&self.plan, self.manifest.cases[0]..self.manifest.cases[1]);
                // Only this campaign's journal, of these cases.
                if let Ok(contents) = uam_report::journal::read_journal(&journal) {
                    if contents.header.mismatch(&header).is_none() {
                        remove_journal(&journal)?;
                    }
                }
                Ok::<_, uam_report::ReportError>(w.dir)
            })
            .map_err(|e| pyo3::exceptions::PyOSError::new_err(e.to_string()))?;
        Ok(dir)
    }

    fn __repr__(&self) -> String {
        format!(
            "CampaignResult({:?}, {} runs in {:.1} s)",
            self.manifest.name,
            self.records.len(),
            self.elapsed
        )
    }
}

/// A journal opened for a run from Python: the result when the folder holds it whole, else
/// the journal and the runs it holds.
enum Opened {
    Complete(Box<PyCampaignResult>),
    Journal(uam_report::journal::Journal, Vec<RunRecord>),
}

/// Opens (or creates) the journal of the cases `range` of `c` in `out/<campaign>/`.
fn open_journal(
    py: Python<'_>,
    c: &Arc<Campaign>,
    out: &std::path::Path,
    range: std::ops::Range<usize>,
) -> PyResult<Opened> {
    let dir = out.join(&c.file.name);
    std::fs::create_dir_all(&dir).map_err(|e| {
        pyo3::exceptions::PyOSError::new_err(format!("cannot write to {}: {e}", dir.display()))
    })?;
    let header = JournalHeader::of(c, range);
    Ok(
        match resume::open(&dir, &header, true).map_err(open_error)? {
            Start::Complete => {
                // The folder holds this campaign's complete result: nothing to run.
                let (manifest, records) = read_campaign(&dir)
                    .map_err(|e| pyo3::exceptions::PyOSError::new_err(e.to_string()))?;
                Opened::Complete(Box::new(PyCampaignResult {
                    plan: c.clone(),
                    manifest,
                    records,
                    elapsed: 0.0,
                }))
            }
            Start::Fresh(j) => Opened::Journal(j, Vec::new()),
            Start::Resumed {
                journal,
                done,
                torn,
            } => {
                if let Some(t) = torn {
                    warn(py, &format!("{}: {t}", dir.join(JOURNAL_FILE).display()));
                }
                Opened::Journal(journal, done)
            }
        },
    )
}

/// Runs the cases `range` of `c` on the current rayon pool, on the journal `opened` if
/// any: `done` counts the finished runs, `stop` stops the dispatch of new ones.
fn run_cases(
    c: &Campaign,
    range: std::ops::Range<usize>,
    opened: Option<(uam_report::journal::Journal, Vec<RunRecord>)>,
    done: &AtomicUsize,
    stop: &AtomicBool,
) -> Ran {
    let tick = || {
        done.fetch_add(1, Ordering::Relaxed);
    };
    let should_stop = || stop.load(Ordering::Relaxed);
    match opened {
        Some((j, d)) => Ran::Journaled(resume::run(c, range, j, d, &tick, &should_stop)),
        None => {
            let jobs = c.runner().jobs(range);
            let records = c.run_jobs(&jobs, &|_| tick(), &should_stop);
            if records.len() < jobs.len() {
                Ran::Stopped
            } else {
                Ran::All(records)
            }
        }
    }
}

/// How a run from Python ended, for its messages.
struct Ended<'a> {
    /// The campaign's name.
    name: &'a str,
    /// Runs finished.
    done: usize,
    /// Runs in all.
    total: usize,
    /// The journal, if any.
    journal_file: Option<PathBuf>,
}

impl Ended<'_> {
    /// The records of a run that ended; the error to raise for one stopped by Ctrl-C (also
    /// when it came while the last runs ended: raised all the same; with a journal the runs
    /// are kept and the next call finds them done) or whose journal could not be written.
    fn records(
        &self,
        py: Python<'_>,
        outcome: Ran,
        interrupt: Option<PyErr>,
    ) -> PyResult<Vec<RunRecord>> {
        let total = self.total;
        let interrupted = interrupt.is_some();
        let stopped = || {
            let n = self.done;
            let kept = match &self.journal_file {
                Some(p) => format!(
                    "; the {n} finished runs are kept in {} (run again with the same journal to \
                     continue)",
                    p.display()
                ),
                None => String::new(),
            };
            warn(
                py,
                &format!(
                    "campaign {} stopped: {n} of {total} runs done{kept}",
                    self.name
                ),
            );
            interrupt.unwrap_or_else(|| {
                pyo3::exceptions::PyKeyboardInterrupt::new_err("the campaign was stopped")
            })
        };
        match outcome {
            Ran::Journaled(End::JournalFailed { kept, error }) => {
                Err(pyo3::exceptions::PyOSError::new_err(format!(
                    "writing the journal failed: {error}; the {kept} of {total} runs journaled \
                     before are kept in {}",
                    self.journal_file
                        .as_ref()
                        .map_or(String::new(), |p| p.display().to_string())
                )))
            }
            _ if interrupted => Err(stopped()),
            Ran::Stopped | Ran::Journaled(End::Stopped { .. }) => Err(stopped()),
            Ran::All(records) | Ran::Journaled(End::Complete(records)) => Ok(records),
        }
    }
}

/// How a campaign's runs ended: all run, journaled, or stopped (without a journal).
enum Ran {
    All(Vec<RunRecord>),
    Journaled(End),
    Stopped,
}

/// A journal that cannot be used, as the Python error: `ValueError` for a journal of
/// another campaign (or damaged), `OSError` for one that cannot be written.
fn open_error(e: OpenError) -> PyErr {
    match e {
        OpenError::Unwritable { .. } | OpenError::Busy { .. } => {
            pyo3::exceptions::PyOSError::new_err(e.to_string())
        }
        OpenError::OtherCampaign { .. } | OpenError::Foreign { .. } => {
            value_error(format!("{e}; delete it to start this campaign"))
        }
        OpenError::Damaged(_) | OpenError::InTheWay { .. } => value_error(e.to_string()),
    }
}

/// A line on `sys.stderr` (best effort).
fn warn(py: Python<'_>, text: &str) {
    to_stderr(py, &format!("{text}\n"));
}

/// `text` written to `sys.stderr` and flushed. Best effort: a closed stderr does not stop
/// the campaign.
fn to_stderr(py: Python<'_>, text: &str) {
    if let Ok(err) = py.import("sys").and_then(|s| s.getattr("stderr")) {
        let _ = err.call_method1("write", (text,));
        let _ = err.call_method0("flush");
    }
}

/// The names of `columns`.
fn names(columns: &[MetricColumn]) -> Vec<String> {
    columns.iter().map(|c| c.name.clone()).collect()
}

/// A dict of the unit of each of `columns` by its name, in their order.
fn units<'py>(py: Python<'py>, columns: &[MetricColumn]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for c in columns {
        d.set_item(&c.name, &c.unit)?;
    }
    Ok(d)
}
