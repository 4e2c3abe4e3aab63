//! Scenarios of any robot as typed values: one closed-loop run ([`RobotRun`]) flown by
//! several controllers, each with its own nominal model, and what to measure and write; the
//! robot counterpart of [`crate::Scenario`]. `uam-config` reads them from scenario files that
//! name a robot file.

use crate::metrics::{self, Metrics, MetricsConfig};
use crate::robot_run::{RobotRun, RobotRunResult};
use crate::robot_trace::RobotTrace;
use crate::run::{InvalidRun, RunStatus};
use crate::scenario::{Outputs, RunError};
use rayon::prelude::*;
use uam_control::{ControllerConfig, InvalidController, RobotController};
use uam_model::robot::RobotModel;

/// What builds a controller of a robot: its settings, its nominal model and the control
/// period (s).
pub type RobotControllerFactory =
    fn(&ControllerConfig, &RobotModel, f64) -> Result<Box<dyn RobotController>, InvalidController>;

/// A controller of a robot scenario: its settings and its nominal model.
#[derive(Debug, Clone)]
pub struct RobotScenarioController {
    /// Its settings (law, gains by channel).
    pub config: ControllerConfig,
    /// Its nominal model (the plant's robot unless a mismatch study says otherwise), without
    /// the payload.
    pub nominal: RobotModel,
}

/// A scenario of a robot, ready to run.
#[derive(Debug, Clone)]
pub struct RobotScenario {
    /// Short name (the output folder).
    pub name: String,
    /// One or two sentences on what the scenario shows.
    pub description: String,
    /// The closed-loop run every controller flies.
    pub run: RobotRun,
    /// The controllers to compare, each on the same run.
    pub controllers: Vec<RobotScenarioController>,
    /// Metric windows and bands.
    pub metrics: MetricsConfig,
    /// Which outputs to write.
    pub outputs: Outputs,
    /// Names of controllers whose runs are expected to diverge.
    pub expect_diverged: Vec<String>,
    /// Remarks on how the scenario was read, for the summary.
    pub notes: Vec<String>,
}

/// The result of one controller in a robot scenario.
#[derive(Debug, Clone)]
pub struct RobotControllerRun {
    /// The controller's name.
    pub name: String,
    /// Its configuration, for a controller of the file (`None` for one built in code).
    pub config: Option<ControllerConfig>,
    /// The run.
    pub result: RobotRunResult,
    /// Its metrics ([`metrics::compute_robot`]).
    pub metrics: Metrics,
}

impl RobotControllerRun {
    /// Whether the run ended as the scenario expects (completed, or diverged when listed in
    /// `expect_diverged`).
    pub fn as_expected(&self, scenario: &RobotScenario) -> bool {
        let expect_div = scenario.expect_diverged.contains(&self.name);
        self.result.status.is_completed() != expect_div
    }
}

impl RobotScenario {
    /// A scenario named `name` flying `run`, with no controller yet, the default metrics and
    /// every output.
    pub fn new(name: &str, run: RobotRun) -> RobotScenario {
        RobotScenario {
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

    /// Adds a controller of settings `config` with its nominal model `nominal`.
    pub fn controller_config(mut self, config: ControllerConfig, nominal: RobotModel) -> Self {
        self.controllers
            .push(RobotScenarioController { config, nominal });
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
    /// least one), as [`crate::Scenario::truncate`] does.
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

    /// Builds controller `i` with its nominal model by `build`.
    pub fn controller(
        &self,
        i: usize,
        build: RobotControllerFactory,
    ) -> Result<Box<dyn RobotController>, RunError> {
        let c = self
            .controllers
            .get(i)
            .ok_or(RunError::NoSuchController(i))?;
        Ok(build(&c.config, &c.nominal, self.control_period())?)
    }

    /// Runs controller `i` of the scenario (built by `build`) and computes its metrics.
    pub fn run_controller(
        &self,
        i: usize,
        build: RobotControllerFactory,
    ) -> Result<RobotControllerRun, RunError> {
        let mut controller = self.controller(i, build)?;
        let mut run = self.run_with(controller.as_mut())?;
        run.config = Some(self.controllers[i].config.clone());
        Ok(run)
    }

    /// Runs any controller of this robot in this scenario and computes its metrics; the run
    /// is named after [`RobotController::name`].
    pub fn run_with(
        &self,
        controller: &mut dyn RobotController,
    ) -> Result<RobotControllerRun, RunError> {
        controller.reset();
        let result = self.run.simulate(controller)?;
        Ok(self.controller_run(controller.name(), result))
    }

    /// The run `result` of the controller named `name` in this scenario, with its metrics
    /// ([`metrics::compute_robot`]).
    pub fn controller_run(&self, name: &str, result: RobotRunResult) -> RobotControllerRun {
        self.controller_run_with(name, result, metrics::compute_robot)
    }

    /// [`RobotScenario::controller_run`] with the metrics a campaign's record of the run
    /// takes ([`metrics::compute_robot_without_spectra`]: the inputs' power shares are
    /// NaN, not computed; every other metric the same).
    pub fn controller_run_for_record(
        &self,
        name: &str,
        result: RobotRunResult,
    ) -> RobotControllerRun {
        self.controller_run_with(name, result, metrics::compute_robot_without_spectra)
    }

    /// The run `result` of `name` with the metrics that `compute` gives of its trace.
    fn controller_run_with(
        &self,
        name: &str,
        result: RobotRunResult,
        compute: fn(&RobotTrace, RunStatus, f64, &MetricsConfig) -> Metrics,
    ) -> RobotControllerRun {
        let metrics = compute(
            &result.trace,
            result.status,
            self.control_period(),
            &self.metrics,
        );
        RobotControllerRun {
            name: name.to_string(),
            config: None,
            result,
            metrics,
        }
    }

    /// Runs every controller (in parallel on the current rayon pool), in the order of the
    /// scenario.
    pub fn run_all(
        &self,
        build: RobotControllerFactory,
    ) -> Result<Vec<RobotControllerRun>, RunError> {
        (0..self.controllers.len())
            .into_par_iter()
            .map(|i| self.run_controller(i, build))
            .collect()
    }
}
