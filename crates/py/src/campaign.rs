//! `uam.Campaign`: Monte Carlo campaigns (a base scenario and distributions over its values)
//! run from Python, with the runs table, the summary and the result folder of `uam campaign`.

use crate::errors::{config_errors, value_error};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use uam_config::CampaignPlan as Campaign;
use uam_report::campaign::{summarize, write_campaign, Manifest};
use uam_sim::campaign::{RunRecord, RUN_METRICS};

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

    /// Runs the cases `[start, end)` (default: all) of every controller, in parallel on
    /// `threads` threads (default: all cores) without the GIL; results do not depend on the
    /// number of threads. `progress` prints the count of finished runs to `sys.stderr`.
    #[pyo3(signature = (threads = None, progress = true, cases = None))]
    fn run(
        &self,
        py: Python<'_>,
        threads: Option<usize>,
        progress: bool,
        cases: Option<(usize, usize)>,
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
        let done = AtomicUsize::new(0);
        let start = Instant::now();
        let show = |py: Python<'_>, n: usize, end: &str| {
            if progress {
                let text = format!(
                    "\r{}: {n}/{total} runs, {:.0} s{end}",
                    c.file.name,
                    start.elapsed().as_secs_f64()
                );
                // Progress is best effort: a closed stderr does not stop the campaign.
                if let Ok(err) = py.import("sys").and_then(|s| s.getattr("stderr")) {
                    let _ = err.call_method1("write", (text,));
                    let _ = err.call_method0("flush");
                }
            }
        };
        let records = py.detach(|| {
            std::thread::scope(|s| {
                let h = s.spawn(|| {
                    pool.install(|| {
                        c.run_cases(range.clone(), &|| {
                            done.fetch_add(1, Ordering::Relaxed);
                        })
                    })
                });
                while !h.is_finished() {
                    std::thread::sleep(Duration::from_millis(250));
                    Python::attach(|py| show(py, done.load(Ordering::Relaxed), ""));
                }
                h.join()
            })
        });
        let records = records
            .map_err(|_| pyo3::exceptions::PyRuntimeError::new_err("a campaign run panicked"))?;
        show(py, total, "\n");
        let n_env = records.iter().map(|r| r.envelope.len()).max().unwrap_or(0);
        let manifest = Manifest {
            name: c.file.name.clone(),
            description: c.file.description.clone(),
            fingerprint: c.fingerprint.clone(),
            runs: c.file.runs,
            controllers: c.controllers.clone(),
            values: c.value_names(),
            envelope_times: c.envelope_times(n_env),
            cases: [range.start, range.end],
        };
        Ok(PyCampaignResult {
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
    /// `invalid`), `reason`, and the metrics (`pos_rmse` ... `time_at_limit`; NaN where
    /// undefined).
    #[getter]
    fn runs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for r in &self.records {
            let d = PyDict::new(py);
            d.set_item("run", r.run)?;
            d.set_item("controller", &r.controller)?;
            for (name, v) in self.manifest.values.iter().zip(&r.values) {
                d.set_item(name, v)?;
            }
            d.set_item("status", r.status.as_str())?;
            d.set_item("reason", &r.reason)?;
            for (name, v) in RUN_METRICS.iter().zip(&r.metrics) {
                d.set_item(*name, *v)?;
            }
            list.append(d)?;
        }
        Ok(list)
    }

    /// One dict per controller: `controller`, `runs`, `completed`, `success_rate`, and for
    /// every metric `<metric>_median` and `<metric>_p95` over the completed runs.
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for s in summarize(&self.records, &self.manifest.controllers) {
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
    #[pyo3(signature = (out_dir, figures = true))]
    fn write(&self, py: Python<'_>, out_dir: PathBuf, figures: bool) -> PyResult<PathBuf> {
        py.detach(|| write_campaign(&self.manifest, &self.records, &out_dir, figures))
            .map(|w| w.dir)
            .map_err(|e| pyo3::exceptions::PyOSError::new_err(e.to_string()))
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
