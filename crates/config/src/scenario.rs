//! Scenario files: what to simulate, with which controllers, and what to measure.
//!
//! A scenario is a TOML file (see `scenarios/*.toml` and the README). Everything but
//! `name` and `[[controllers]]` has a default; unknown keys are errors; every value is
//! checked before anything runs, and all problems are reported together with their line.
//! Paths inside a scenario are relative to the scenario file.

use crate::source::{parse_toml, parse_toml_prepared, read_text, ConfigError, Problem, SourceMap};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use uam_control::ControllerConfig;
use uam_model::{FieldError, Model, Params, Vector8};
use uam_sim::effects::EffectsConfig;
use uam_sim::metrics::MetricsConfig;
use uam_sim::reference::ReferenceConfig;
use uam_sim::scenario::{folder_name, Outputs, ScenarioController};
use uam_sim::{DivergenceLimits, IntegratorKind, Payload, Run, Scenario, MAX_CONTROL_PERIODS};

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
    /// The reference trajectory (default: \[P\]'s).
    #[serde(default)]
    pub reference: ReferenceConfig,
    /// Events (payload).
    #[serde(default)]
    pub events: Vec<Event>,
    /// Initial state.
    #[serde(default)]
    pub initial: Initial,
    /// Effects beyond \[P\] (all off by default).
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

fn resolve(base: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    }
}

impl ScenarioFile {
    /// Reads, checks and loads a scenario file and the parameter files it names.
    pub fn load(path: &Path) -> Result<Scenario, Vec<ConfigError>> {
        let text = read_text(path).map_err(|e| vec![e])?;
        ScenarioFile::from_text(path, &text)
    }

    /// As [`ScenarioFile::load`], from text (`path` names it and anchors relative paths).
    pub fn from_text(path: &Path, text: &str) -> Result<Scenario, Vec<ConfigError>> {
        let mut notes = Vec::new();
        let file: ScenarioFile = parse_toml_prepared(
            path,
            text,
            |f: &mut ScenarioFile, map: &SourceMap| {
                notes = f.drop_unfitting_default_windows(map);
            },
            ScenarioFile::validate,
        )
        .map_err(|e| vec![e])?;
        let mut sc = file.with_params(path, Some(text))?;
        sc.notes.extend(notes);
        Ok(sc)
    }

    /// Loads the parameter files a checked scenario names (relative to `path`'s folder);
    /// `text`, the scenario's source if any, locates a missing file's key in the messages.
    pub fn with_params(
        self,
        path: &Path,
        text: Option<&str>,
    ) -> Result<Scenario, Vec<ConfigError>> {
        let file = self;
        let base = path.parent().unwrap_or(Path::new("."));
        let mut errors = Vec::new();
        let map = text.map(SourceMap::new);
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
        Ok(file.into_scenario(&plant_params, nominal_params))
    }

    /// The metric windows a file leaves at their defaults (`transition` 40-45 s, `payload`
    /// 50-60 s) are dropped where they do not fit the duration, so that a short scenario
    /// needs no `[metrics]` table; windows the file names are checked as written. Returns a
    /// note per dropped window.
    fn drop_unfitting_default_windows(&mut self, map: &SourceMap) -> Vec<String> {
        if map.contains("metrics.windows") {
            return Vec::new();
        }
        let d = self.duration;
        let mut notes = Vec::new();
        self.metrics.windows.retain(|w| {
            let fits = w.end <= d;
            if !fits {
                notes.push(format!(
                    "default metric window `{}` ({}-{} s) dropped: it does not fit the duration of {d} s",
                    w.name, w.start, w.end
                ));
            }
            fits
        });
        notes
    }

    /// The typed scenario of this (checked) file, with the plant's parameters and each
    /// controller's nominal parameters (in the order of `controllers`).
    pub fn into_scenario(self, plant_params: &Params, nominal_params: Vec<Params>) -> Scenario {
        let plant = match &self.effects.mismatch {
            Some(m) => m.apply(plant_params),
            None => plant_params.clone(),
        };
        let payload = self
            .events
            .iter()
            .map(|e| match e {
                Event::Payload { time, mass } => Payload {
                    time: *time,
                    mass: *mass,
                },
            })
            .next();
        let run = Run::new(Model::new(&plant))
            .shared_reference(Arc::from(self.reference.build()))
            .period(self.timing.control_period)
            .integrator(self.timing.integrator)
            .duration(self.duration)
            .payload_event(payload)
            .effects(self.effects.clone())
            .limits(self.limits)
            .initial(
                Vector8::from(self.initial.xi),
                Vector8::from(self.initial.xi_dot),
            );
        Scenario {
            name: self.name,
            description: self.description,
            run,
            controllers: self
                .controllers
                .into_iter()
                .zip(nominal_params)
                .map(|(config, nominal)| ScenarioController { config, nominal })
                .collect(),
            metrics: self.metrics,
            outputs: self.outputs,
            expect_diverged: self.expect_diverged,
            notes: Vec::new(),
        }
    }
}
