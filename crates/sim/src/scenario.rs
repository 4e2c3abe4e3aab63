//! Scenarios as typed values: one closed-loop run (plant, reference, timing, payload,
//! effects, limits, initial state) flown by several controllers, each with its own nominal
//! model, and what to measure and write. `uam-config` reads them from TOML files; code builds
//! them directly:
//!
//! ```
//! use uam_control::{ControllerConfig, LawKind};
//! use uam_model::{Model, Params};
//! use uam_sim::{Run, Scenario};
//!
//! let params = Params::default();
//! let scenario = Scenario::new("hover-pd", Run::new(Model::new(&params)).duration(1.0))
//!     .controller_config(ControllerConfig::new("PD", LawKind::Pd), params.clone());
//! let runs = scenario.run_all()?;
//! assert!(runs[0].result.status.is_completed());
//! # Ok::<(), uam_sim::RunError>(())
//! ```

use crate::metrics::{self, Metrics, MetricsConfig};
use crate::run::{InvalidRun, Run, RunResult};
use rayon::prelude::*;
use uam_control::{build_controller, Controller, ControllerConfig, InvalidController};
use uam_model::Params;

/// `[outputs]`: which files to write.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Outputs {
    /// `trace.csv` per controller.
    #[cfg_attr(feature = "serde", serde(default = "yes"))]
    pub trace: bool,
    /// Figures (PNG and SVG).
    #[cfg_attr(feature = "serde", serde(default = "yes"))]
    pub figures: bool,
    /// `index.html`.
    #[cfg_attr(feature = "serde", serde(default = "yes"))]
    pub html: bool,
}

#[cfg(feature = "serde")]
fn yes() -> bool {
    true
}

impl Default for Outputs {
    fn default() -> Self {
        Outputs {
            trace: true,
            figures: true,
            html: true,
        }
    }
}

/// A controller of a scenario: its settings and the parameters of its own (nominal) model.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioController {
    /// Its settings (law, gains, actuation).
    pub config: ControllerConfig,
    /// The parameters of its nominal model (the plant's unless a mismatch study says
    /// otherwise).
    pub nominal: Params,
}

/// A scenario ready to run.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Short name (the output folder).
    pub name: String,
    /// One or two sentences on what the scenario shows.
    pub description: String,
    /// The closed-loop run every controller flies.
    pub run: Run,
    /// The controllers to compare, each on the same run.
    pub controllers: Vec<ScenarioController>,
    /// Metric windows and bands.
    pub metrics: MetricsConfig,
    /// Which outputs to write.
    pub outputs: Outputs,
    /// Names of controllers whose runs are expected to diverge (a finding the scenario
    /// shows, such as the `printed` gains): their divergence does not count as a failed
    /// run, and their completing does.
    pub expect_diverged: Vec<String>,
    /// Remarks on how the scenario was read, for the summary (e.g. default metric windows
    /// dropped because they do not fit the duration).
    pub notes: Vec<String>,
}

/// The folder name of a controller's results: lowercase letters and digits, other runs of
/// characters as one dash (`uam-report` writes the results there; two names with the same
/// folder would overwrite each other's results, so validation refuses them).
pub fn folder_name(name: &str) -> String {
    let mut s = String::new();
    for c in name.chars() {
        if c.is_ascii_alphanumeric() {
            s.push(c.to_ascii_lowercase());
        } else if !s.ends_with('-') {
            s.push('-');
        }
    }
    let s = s.trim_matches('-');
    if s.is_empty() {
        "controller".into()
    } else {
        s.into()
    }
}

/// Why a scenario's run could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RunError {
    /// The scenario has no controller of that index.
    #[error("the scenario has no controller number {0}")]
    NoSuchController(usize),
    /// A controller's settings break a rule.
    #[error(transparent)]
    Controller(#[from] InvalidController),
    /// The run's description breaks a rule.
    #[error(transparent)]
    Run(#[from] InvalidRun),
}

/// The result of one controller in a scenario.
#[derive(Debug, Clone)]
pub struct ControllerRun {
    /// The controller's name.
    pub name: String,
    /// Its configuration, for a controller of the file (`None` for one built in code).
    pub config: Option<ControllerConfig>,
    /// The run.
    pub result: RunResult,
    /// Its metrics.
    pub metrics: Metrics,
}

impl ControllerRun {
    /// Whether the run ended as the scenario expects (completed, or diverged when listed in
    /// `expect_diverged`).
    pub fn as_expected(&self, scenario: &Scenario) -> bool {
        let expect_div = scenario.expect_diverged.contains(&self.name);
        self.result.status.is_completed() != expect_div
    }
}

impl Scenario {
    /// A scenario named `name` flying `run`, with no controller yet, the default metrics and
    /// every output.
    pub fn new(name: &str, run: Run) -> Scenario {
        Scenario {
            name: name.to_string(),
            description: String::new(),
            run,
            controllers: Vec::new(),
            metrics: MetricsConfig::default(),
            outputs: Outputs::default(),
            expect_diverged: Vec::new(),
            notes: Vec::new(),
        }
    }

    /// Adds a controller of settings `config` with its nominal model of `nominal`.
    pub fn controller_config(mut self, config: ControllerConfig, nominal: Params) -> Scenario {
        self.controllers
            .push(ScenarioController { config, nominal });
        self
    }

    /// The metric windows and bands.
    pub fn metrics(mut self, metrics: MetricsConfig) -> Scenario {
        self.metrics = metrics;
        self
    }

    /// Controller period `T_s` (s).
    pub fn control_period(&self) -> f64 {
        self.run.control_period()
    }

    /// Duration (s).
    pub fn duration(&self) -> f64 {
        self.run.run_duration()
    }

    /// Shortens the scenario to about `duration` (s), a whole number of control periods (at
    /// least one): events, impulses and metric windows beyond the new end are dropped (each
    /// said in [`Scenario::notes`]), then the run is checked again.
    pub fn truncate(&mut self, duration: f64) -> Result<(), InvalidRun> {
        let ts = self.control_period();
        let d = (duration / ts).round().max(1.0) * ts;
        self.run = self.run.clone().truncated(d);
        let before = self.metrics.windows.len();
        self.metrics.windows.retain(|w| w.end <= d);
        if self.metrics.windows.len() < before {
            self.notes.push(format!(
                "{} metric window(s) ending after the shortened duration {d} s dropped",
                before - self.metrics.windows.len()
            ));
        }
        self.run.check()
    }

    /// Builds controller `i` with its nominal model.
    pub fn controller(&self, i: usize) -> Result<Box<dyn Controller>, RunError> {
        let c = self
            .controllers
            .get(i)
            .ok_or(RunError::NoSuchController(i))?;
        Ok(build_controller(
            &c.config,
            &c.nominal,
            self.control_period(),
        )?)
    }

    /// Runs controller `i` of the file and computes its metrics.
    pub fn run_controller(&self, i: usize) -> Result<ControllerRun, RunError> {
        let mut controller = self.controller(i)?;
        let mut run = self.run_with(controller.as_mut())?;
        run.config = Some(self.controllers[i].config.clone());
        Ok(run)
    }

    /// Runs any controller, a user's own included, in this scenario (the same plant,
    /// reference, effects, payload and timing as the file's controllers) and computes its
    /// metrics. The run is named after [`Controller::name`].
    pub fn run_with(&self, controller: &mut dyn Controller) -> Result<ControllerRun, RunError> {
        controller.reset();
        let result = self.run.simulate(controller)?;
        Ok(self.controller_run(controller.name(), result))
    }

    /// The [`ControllerRun`] of `result`, a run of this scenario by the controller `name`:
    /// its metrics computed.
    pub(crate) fn controller_run(&self, name: &str, result: RunResult) -> ControllerRun {
        let metrics = metrics::compute(
            &result.trace,
            result.status,
            self.control_period(),
            &self.metrics,
        );
        ControllerRun {
            name: name.to_string(),
            config: None,
            result,
            metrics,
        }
    }

    /// Runs every controller (in parallel, and in lockstep where that pays: see
    /// [`Scenario::run_controllers`]), in the order of the file.
    pub fn run_all(&self) -> Result<Vec<ControllerRun>, RunError> {
        let jobs: Vec<(&Scenario, usize)> =
            (0..self.controllers.len()).map(|i| (self, i)).collect();
        Scenario::run_controllers(&jobs).into_iter().collect()
    }

    /// Every controller of every scenario, one run each as [`Scenario::run_controller`]
    /// (the same results bit for bit), all of them in one parallel batch on the current
    /// rayon pool; `should_stop` is asked before each run, and once it is true no new run
    /// starts (the scenarios then lack the runs not started). The runs of each scenario,
    /// in the order of its controllers.
    pub fn run_each(
        scenarios: &[Scenario],
        should_stop: &(dyn Fn() -> bool + Sync),
    ) -> Result<Vec<Vec<ControllerRun>>, RunError> {
        let jobs: Vec<(usize, usize)> = scenarios
            .iter()
            .enumerate()
            .flat_map(|(i, s)| (0..s.controllers.len()).map(move |c| (i, c)))
            .collect();
        let results: Vec<Option<((usize, usize), ControllerRun)>> = jobs
            .par_iter()
            .map(|&(i, c)| {
                if should_stop() {
                    return Ok(None);
                }
                Ok(Some(((i, c), scenarios[i].run_controller(c)?)))
            })
            .collect::<Result<_, RunError>>()?;
        let mut results: Vec<((usize, usize), ControllerRun)> =
            results.into_iter().flatten().collect();
        results.sort_by_key(|(k, _)| *k);
        let mut per: Vec<Vec<ControllerRun>> = scenarios.iter().map(|_| Vec::new()).collect();
        for ((i, _), r) in results {
            per[i].push(r);
        }
        Ok(per)
    }

    /// Runs controller `c` of scenario `sc` for every `(sc, c)` of `jobs`, as
    /// [`Scenario::run_controller`] does, and gives the same results bit for bit, in the
    /// order of `jobs`: in parallel on the current rayon pool, consecutive jobs in groups
    /// flown together by [`Run::simulate_lockstep`] (their forward dynamics in SIMD lanes),
    /// with the group size of a campaign ([`crate::campaign::lockstep_group`]). The means of
    /// many independent runs (a tuner's candidates, a scenario's controllers) at a
    /// campaign's speed. Every run's trace is kept: see [`Scenario::run_controllers_with`]
    /// to keep less.
    pub fn run_controllers(jobs: &[(&Scenario, usize)]) -> Vec<Result<ControllerRun, RunError>> {
        Scenario::run_controllers_with(jobs, |_, run| run)
    }

    /// [`Scenario::run_controllers`], each job's run (or error) handed to `reduce` with the
    /// job's index as soon as its group ends, and what `reduce` returns kept instead: a
    /// caller that needs a few numbers of each run holds at most a group's traces per
    /// thread, not every run's.
    pub fn run_controllers_with<T, F>(jobs: &[(&Scenario, usize)], reduce: F) -> Vec<T>
    where
        T: Send,
        F: Fn(usize, Result<ControllerRun, RunError>) -> T + Sync,
    {
        let size = crate::campaign::lockstep_group(jobs.len());
        let ran: Vec<Vec<T>> = jobs
            .par_chunks(size)
            .enumerate()
            .map(|(g, group)| {
                Scenario::run_group(group)
                    .into_iter()
                    .enumerate()
                    .map(|(j, run)| reduce(g * size + j, run))
                    .collect()
            })
            .collect();
        ran.into_iter().flatten().collect()
    }

    /// [`Scenario::run_controllers`] of one group, flown together.
    fn run_group(group: &[(&Scenario, usize)]) -> Vec<Result<ControllerRun, RunError>> {
        let mut built: Vec<Result<Box<dyn Controller>, RunError>> =
            group.iter().map(|(sc, c)| sc.controller(*c)).collect();
        let mut flown: Vec<(&Run, &mut dyn Controller)> = Vec::with_capacity(group.len());
        for ((sc, _), ctl) in group.iter().zip(built.iter_mut()) {
            if let Ok(ctl) = ctl {
                ctl.reset();
                flown.push((&sc.run, ctl.as_mut()));
            }
        }
        let mut results = Run::simulate_lockstep(&mut flown).into_iter();
        group
            .iter()
            .zip(built)
            .map(|(&(sc, c), ctl)| {
                let ctl = ctl?;
                // (`simulate_lockstep` gives one result per run it is given.)
                let result = results.next().unwrap_or_else(|| {
                    Err(InvalidRun::from(uam_field::FieldError::new(
                        "run",
                        sc.name.as_str(),
                        "was not flown",
                    )))
                })?;
                let mut run = sc.controller_run(ctl.name(), result);
                run.config = Some(sc.controllers[c].config.clone());
                Ok(run)
            })
            .collect()
    }
}
