//! Scenario files: what to simulate, with which controllers, and what to measure.
//!
//! A scenario is a TOML file (see `scenarios/*.toml` and the README). Everything but
//! `name` and `[[controllers]]` has a default; unknown keys are errors; every value is
//! checked before anything runs, and all problems are reported together with their line.
//! Paths inside a scenario are relative to the scenario file.

use crate::config::{parse_toml, read_text, ConfigError, Problem};
use crate::effects::EffectsConfig;
use crate::integrate::IntegratorKind;
use crate::metrics::{self, Metrics, MetricsConfig};
use crate::reference::ReferenceConfig;
use crate::run::{DivergenceLimits, InvalidRun, Payload, Run, RunResult};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use uam_control::{build_controller, Controller, ControllerConfig, InvalidController};
use uam_model::{FieldError, Model, Params, Vector8};

/// `[timing]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Timing {
    /// Controller period `T_s` (s), default 10 ms.
    #[serde(default = "default_period")]
    pub control_period: f64,
    /// Integrator of the plant, default RK4 at 1 ms.
    #[serde(default)]
    pub integrator: IntegratorKind,
}

fn default_period() -> f64 {
    0.01
}

impl Default for Timing {
    fn default() -> Self {
        Timing {
            control_period: default_period(),
            integrator: IntegratorKind::default(),
        }
    }
}

/// An event of a scenario (`[[events]]`, `kind = ...`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Event {
    /// A point mass fixed to the end effector from `time` on, unknown to the controllers.
    Payload {
        /// Time (s).
        time: f64,
        /// Mass (kg).
        mass: f64,
    },
}

/// `[initial]`: the initial state (default: rest at the origin).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// `xi(0)` (m, rad).
    #[serde(default)]
    pub xi: [f64; 8],
    /// `xi_dot(0)` (m/s, rad/s).
    #[serde(default)]
    pub xi_dot: [f64; 8],
}

/// `[outputs]`: which files to write.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Outputs {
    /// `trace.csv` per controller.
    #[serde(default = "yes")]
    pub trace: bool,
    /// Figures (PNG and SVG).
    #[serde(default = "yes")]
    pub figures: bool,
    /// `index.html`.
    #[serde(default = "yes")]
    pub html: bool,
}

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

/// A scenario file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Short name (the output folder).
    pub name: String,
    /// One or two sentences on what the scenario shows.
    #[serde(default)]
    pub description: String,
    /// Parameter file of the plant (default: the built-in default set, `params/default.toml`).
    #[serde(default)]
    pub plant_params: Option<PathBuf>,
    /// Parameter file of the controllers' nominal model (default: the plant's). A controller
    /// may name its own with `nominal_params`.
    #[serde(default)]
    pub nominal_params: Option<PathBuf>,
    /// Duration (s), default 60.
    #[serde(default = "default_duration")]
    pub duration: f64,
    /// Controller period and integrator.
    #[serde(default)]
    pub timing: Timing,
    /// The reference trajectory (default: [P]'s).
    #[serde(default)]
    pub reference: ReferenceConfig,
    /// Events (payload).
    #[serde(default)]
    pub events: Vec<Event>,
    /// Initial state.
    #[serde(default)]
    pub initial: Initial,
    /// Effects beyond [P] (all off by default).
    #[serde(default)]
    pub effects: EffectsConfig,
    /// When a run counts as diverged.
    #[serde(default)]
    pub limits: DivergenceLimits,
    /// The controllers to compare, each on the same plant and reference.
    pub controllers: Vec<ControllerConfig>,
    /// Metric windows and bands.
    #[serde(default)]
    pub metrics: MetricsConfig,
    /// Which outputs to write.
    #[serde(default)]
    pub outputs: Outputs,
    /// Names of controllers whose runs are expected to diverge (a finding the scenario
    /// shows, such as the `printed` gains): their divergence does not count as a failed
    /// run, and their completing does.
    #[serde(default)]
    pub expect_diverged: Vec<String>,
}

fn default_duration() -> f64 {
    60.0
}

pub use crate::run::MAX_CONTROL_PERIODS;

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

fn prefix(p: &str, errs: Vec<FieldError>) -> impl Iterator<Item = FieldError> + '_ {
    errs.into_iter().map(move |mut e| {
        e.field = if e.field.is_empty() {
            p.to_string()
        } else {
            format!("{p}.{}", e.field)
        };
        e
    })
}

impl ScenarioFile {
    /// Every broken rule of the scenario's own values (referenced files are checked when
    /// loaded).
    pub fn validate(&self) -> Vec<FieldError> {
        let mut out = Vec::new();
        let mut bad = |field: &str, value: String, rule: String| {
            out.push(FieldError {
                field: field.into(),
                value,
                rule,
            })
        };
        if self.name.trim().is_empty()
            || self.name.contains(['/', '\\'])
            || self.name == "."
            || self.name == ".."
        {
            bad(
                "name",
                format!("{:?}", self.name),
                "must be a non-empty name without path separators".into(),
            );
        }
        let d = self.duration;
        if !(d.is_finite() && d > 0.0) {
            bad(
                "duration",
                format!("{d}"),
                "must be a finite number > 0 (s)".into(),
            );
        }
        let ts = self.timing.control_period;
        if !(ts.is_finite() && ts > 0.0) {
            bad(
                "timing.control_period",
                format!("{ts}"),
                "must be a finite number > 0 (s)".into(),
            );
        }
        match self.timing.integrator {
            IntegratorKind::Rk4 { step } => {
                if !(step.is_finite() && step > 0.0) {
                    bad(
                        "timing.integrator.step",
                        format!("{step}"),
                        "must be a finite number > 0 (s)".into(),
                    );
                } else if ts.is_finite() && ts > 0.0 {
                    let r = ts / step;
                    if r < 1.0 - 1e-9 || (r - r.round()).abs() > 1e-6 * r {
                        bad(
                            "timing.control_period",
                            format!("{ts}"),
                            format!(
                                "must be a positive whole multiple of the integrator step {step} s"
                            ),
                        );
                    }
                }
            }
            IntegratorKind::DormandPrince45 {
                rtol,
                atol,
                max_step,
            } => {
                for (n, v) in [("rtol", rtol), ("atol", atol), ("max_step", max_step)] {
                    if !(v.is_finite() && v > 0.0) {
                        bad(
                            &format!("timing.integrator.{n}"),
                            format!("{v}"),
                            "must be a finite number > 0".into(),
                        );
                    }
                }
            }
        }
        if d.is_finite() && ts.is_finite() && ts > 0.0 && d > 0.0 {
            let r = d / ts;
            if (r - r.round()).abs() > 1e-6 * r.max(1.0) {
                bad(
                    "duration",
                    format!("{d}"),
                    format!("must be a whole number of control periods ({ts} s)"),
                );
            } else if r > MAX_CONTROL_PERIODS as f64 {
                bad(
                    "duration",
                    format!("{d}"),
                    format!(
                        "must be at most {MAX_CONTROL_PERIODS} control periods of {ts} s \
                         (the whole trace is kept in memory)"
                    ),
                );
            }
        }
        let mut payloads = 0;
        for (i, e) in self.events.iter().enumerate() {
            match e {
                Event::Payload { time, mass } => {
                    payloads += 1;
                    if payloads > 1 {
                        bad(
                            &format!("events[{i}]"),
                            "payload".into(),
                            "at most one payload event".into(),
                        );
                    }
                    if !(time.is_finite() && *time >= 0.0 && *time <= d) {
                        bad(
                            &format!("events[{i}].time"),
                            format!("{time}"),
                            format!("must lie inside the run, in [0, {d}] s"),
                        );
                    }
                    if !(mass.is_finite() && *mass >= 0.0) {
                        bad(
                            &format!("events[{i}].mass"),
                            format!("{mass}"),
                            "must be a finite number >= 0 (kg)".into(),
                        );
                    }
                }
            }
        }
        for (n, v) in [
            ("initial.xi", &self.initial.xi),
            ("initial.xi_dot", &self.initial.xi_dot),
        ] {
            if !v.iter().all(|x| x.is_finite()) {
                bad(n, format!("{v:?}"), "must be finite numbers".into());
            }
        }
        if !(self.limits.max_attitude > 0.0
            && self.limits.max_attitude < std::f64::consts::FRAC_PI_2)
        {
            bad(
                "limits.max_attitude",
                format!("{}", self.limits.max_attitude),
                "must be in (0, pi/2) rad".into(),
            );
        }
        if !(self.limits.max_position_error.is_finite() && self.limits.max_position_error > 0.0) {
            bad(
                "limits.max_position_error",
                format!("{}", self.limits.max_position_error),
                "must be a finite number > 0 (m)".into(),
            );
        }
        if self.controllers.is_empty() {
            bad(
                "controllers",
                "[]".into(),
                "needs at least one [[controllers]] table".into(),
            );
        }
        let mut names: Vec<&str> = Vec::new();
        for (i, c) in self.controllers.iter().enumerate() {
            let p = format!("controllers[{i}]");
            out.extend(prefix(&p, c.validate()));
            if names.contains(&c.name.as_str()) {
                out.push(FieldError {
                    field: format!("{p}.name"),
                    value: format!("{:?}", c.name),
                    rule: "controller names must be unique within a scenario".into(),
                });
            } else if let Some(other) = names
                .iter()
                .find(|n| folder_name(n) == folder_name(&c.name))
            {
                out.push(FieldError {
                    field: format!("{p}.name"),
                    value: format!("{:?}", c.name),
                    rule: format!(
                        "gives the same result folder `{}` as controller {other:?} (names are \
                         compared by their letters and digits, ignoring case)",
                        folder_name(&c.name)
                    ),
                });
            }
            names.push(&c.name);
        }
        for (i, n) in self.expect_diverged.iter().enumerate() {
            if !self.controllers.iter().any(|c| &c.name == n) {
                out.push(FieldError {
                    field: format!("expect_diverged[{i}]"),
                    value: format!("{n:?}"),
                    rule: "must name a controller of this scenario".into(),
                });
            }
        }
        out.extend(prefix("reference", self.reference.validate()));
        out.extend(prefix("effects", self.effects.validate(ts, d)));
        out.extend(prefix("metrics", self.metrics.validate(d)));
        out
    }
}

/// A scenario ready to run: the file's values with its parameter files loaded.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The file's values.
    pub file: ScenarioFile,
    /// Where it was read from (for messages), if from a file.
    pub path: Option<PathBuf>,
    /// The plant's parameters (before the mismatch of `[effects]`).
    pub plant_params: Params,
    /// Nominal parameters per controller.
    pub nominal_params: Vec<Params>,
}

impl ControllerRun {
    /// Whether the run ended as the scenario expects (completed, or diverged when listed in
    /// `expect_diverged`).
    pub fn as_expected(&self, scenario: &ScenarioFile) -> bool {
        let expect_div = scenario.expect_diverged.contains(&self.name);
        self.result.status.is_completed() != expect_div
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

fn resolve(base: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    }
}

impl Scenario {
    /// Reads, checks and loads a scenario file and the parameter files it names.
    pub fn load(path: &Path) -> Result<Scenario, Vec<ConfigError>> {
        let text = read_text(path).map_err(|e| vec![e])?;
        Self::from_text(path, &text)
    }

    /// As [`Scenario::load`], from text (`path` names it and anchors relative paths).
    pub fn from_text(path: &Path, text: &str) -> Result<Scenario, Vec<ConfigError>> {
        let file: ScenarioFile =
            parse_toml(path, text, ScenarioFile::validate).map_err(|e| vec![e])?;
        Self::with_params(path, Some(text), file)
    }

    /// Loads the parameter files a checked scenario names (relative to `path`'s folder);
    /// `text`, the scenario's source if any, locates a missing file's key in the messages.
    pub fn with_params(
        path: &Path,
        text: Option<&str>,
        file: ScenarioFile,
    ) -> Result<Scenario, Vec<ConfigError>> {
        let base = path.parent().unwrap_or(Path::new("."));
        let mut errors = Vec::new();
        let map = text.map(crate::config::SourceMap::new);
        let mut load = |p: &Option<PathBuf>, field: &str, fallback: &Params| -> Params {
            let Some(p) = p else {
                return fallback.clone();
            };
            let full = resolve(base, p);
            // A file that cannot be read (missing, not text) is an error of the scenario, at
            // the line of the key that names it; a file that reads but breaks a rule is an
            // error of that file, at its own lines.
            let result = match read_text(&full) {
                Ok(params_text) => parse_toml(&full, &params_text, Params::validate),
                Err(e) => {
                    let (line, column) = map.as_ref().map_or((0, 0), |m| m.locate(field));
                    Err(ConfigError {
                        file: path.to_path_buf(),
                        problems: vec![Problem {
                            line,
                            column,
                            field: field.into(),
                            message: if full == *p {
                                format!("parameter file {:?}: {}", p, e.problems[0].message)
                            } else {
                                format!(
                                    "parameter file {:?} (read as {:?}): {}",
                                    p, full, e.problems[0].message
                                )
                            },
                        }],
                    })
                }
            };
            result.unwrap_or_else(|e| {
                errors.push(e);
                fallback.clone()
            })
        };
        let plant_params = load(&file.plant_params, "plant_params", &Params::default());
        let nominal = load(&file.nominal_params, "nominal_params", &plant_params);
        let nominal_params = file
            .controllers
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let p = c.nominal_params.clone();
                load(&p, &format!("controllers[{i}].nominal_params"), &nominal)
            })
            .collect();
        if !errors.is_empty() {
            return Err(errors);
        }
        Ok(Scenario {
            file,
            path: Some(path.to_path_buf()),
            plant_params,
            nominal_params,
        })
    }

    /// The plant's model (with the mismatch of `[effects]`, without payload).
    pub fn plant_model(&self) -> Model {
        let p = match &self.file.effects.mismatch {
            Some(m) => m.apply(&self.plant_params),
            None => self.plant_params.clone(),
        };
        Model::new(&p)
    }

    /// The closed-loop run this scenario describes: its plant (with the mismatch), reference,
    /// timing, duration, payload event, effects, limits and initial state.
    pub fn run_spec(&self) -> Run {
        let f = &self.file;
        let payload = f
            .events
            .iter()
            .map(|e| match e {
                Event::Payload { time, mass } => Payload {
                    time: *time,
                    mass: *mass,
                },
            })
            .next();
        Run::new(self.plant_model())
            .shared_reference(Arc::from(f.reference.build()))
            .period(f.timing.control_period)
            .integrator(f.timing.integrator)
            .duration(f.duration)
            .payload_event(payload)
            .effects(f.effects.clone())
            .limits(f.limits)
            .initial(Vector8::from(f.initial.xi), Vector8::from(f.initial.xi_dot))
    }

    /// Builds controller `i` of the file with its nominal model.
    pub fn controller(&self, i: usize) -> Result<Box<dyn Controller>, RunError> {
        let cfg = self
            .file
            .controllers
            .get(i)
            .ok_or(RunError::NoSuchController(i))?;
        let nominal = self
            .nominal_params
            .get(i)
            .ok_or(RunError::NoSuchController(i))?;
        Ok(build_controller(
            cfg,
            nominal,
            self.file.timing.control_period,
        )?)
    }

    /// Runs controller `i` of the file and computes its metrics.
    pub fn run_controller(&self, i: usize) -> Result<ControllerRun, RunError> {
        let mut controller = self.controller(i)?;
        let mut run = self.run_with(controller.as_mut())?;
        run.config = Some(self.file.controllers[i].clone());
        Ok(run)
    }

    /// Runs any controller, a user's own included, in this scenario (the same plant,
    /// reference, effects, payload and timing as the file's controllers) and computes its
    /// metrics. The run is named after [`Controller::name`].
    pub fn run_with(&self, controller: &mut dyn Controller) -> Result<ControllerRun, RunError> {
        controller.reset();
        let result = self.run_spec().simulate(controller)?;
        let metrics = metrics::compute(
            &result.trace,
            result.status,
            self.file.timing.control_period,
            &self.file.metrics,
        );
        Ok(ControllerRun {
            name: controller.name().to_string(),
            config: None,
            result,
            metrics,
        })
    }

    /// Runs every controller (in parallel), in the order of the file.
    pub fn run_all(&self) -> Result<Vec<ControllerRun>, RunError> {
        (0..self.file.controllers.len())
            .into_par_iter()
            .map(|i| self.run_controller(i))
            .collect()
    }
}
