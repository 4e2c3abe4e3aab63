//! Scenario files: what to simulate, with which controllers, and what to measure.
//!
//! A scenario is a TOML file (see `scenarios/*.toml` and the README). Everything but
//! `name` and `[[controllers]]` has a default; unknown keys are errors; every value is
//! checked before anything runs, and all problems are reported together with their line.
//! Paths inside a scenario are relative to the scenario file.

use crate::params::validate_params;
use crate::source::{parse_toml, parse_toml_prepared, read_text, ConfigError, Problem, SourceMap};
use serde::de::value::MapAccessDeserializer;
use serde::de::{DeserializeSeed, IntoDeserializer, MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use uam_control::ControllerConfig;
use uam_field::{FieldError, FieldErrors};
use uam_model::{Model, Params, Vector8};
use uam_sim::effects::EffectsConfig;
use uam_sim::metrics::MetricsConfig;
use uam_sim::reference::ReferenceConfig;
use uam_sim::scenario::{folder_name, Outputs, ScenarioController};
use uam_sim::{
    check_timing, DivergenceLimits, IntegratorKind, Payload, Run, Scenario, TimingNames,
};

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
    pub controllers: Vec<ControllerEntry>,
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

/// A `[[controllers]]` table as written: the controller's settings, and under the key
/// `nominal_params` the parameter file of its nominal model.
///
/// **Choice:** the file's name lives here, in the file format, not in `uam-control`'s
/// [`ControllerConfig`] (the control crate holds no paths): the key is taken out of the table
/// while serde reads it and the other keys go to `ControllerConfig`'s own `Deserialize`, so
/// that the table keeps its syntax, and every error its position (`file:line:column`, the
/// key's or the value's span in the text) and its wording. The file is read when the
/// scenario loads ([`ScenarioFile::with_params`]; a file that cannot be read is reported at
/// the key, `controllers[i].nominal_params`); the typed scenario holds the parameters read
/// ([`ScenarioController::nominal`]). `uam tune`'s `best.toml` (a serialized
/// `ControllerConfig`) is a `[[controllers]]` table without the key.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerEntry {
    /// Parameter file of this controller's nominal model, relative to the scenario file
    /// (default: the scenario's `nominal_params`, else the plant's).
    pub nominal_params: Option<PathBuf>,
    /// The controller's settings (every other key of the table).
    pub config: ControllerConfig,
}

/// The key of a `[[controllers]]` table that [`ControllerEntry`] keeps for itself.
const NOMINAL_KEY: &str = "nominal_params";

impl From<ControllerConfig> for ControllerEntry {
    fn from(config: ControllerConfig) -> ControllerEntry {
        ControllerEntry {
            nominal_params: None,
            config,
        }
    }
}

impl Serialize for ControllerEntry {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        #[derive(Serialize)]
        struct Table<'a> {
            #[serde(skip_serializing_if = "Option::is_none")]
            nominal_params: Option<&'a PathBuf>,
            #[serde(flatten)]
            config: &'a ControllerConfig,
        }
        Table {
            nominal_params: self.nominal_params.as_ref(),
            config: &self.config,
        }
        .serialize(s)
    }
}

impl<'de> Deserialize<'de> for ControllerEntry {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<ControllerEntry, D::Error> {
        struct Entry;
        impl<'de> Visitor<'de> for Entry {
            type Value = ControllerEntry;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a [[controllers]] table")
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<ControllerEntry, A::Error> {
                let mut nominal_params = None;
                let config = ControllerConfig::deserialize(MapAccessDeserializer::new(Split {
                    inner: map,
                    nominal: &mut nominal_params,
                }))?;
                Ok(ControllerEntry {
                    nominal_params,
                    config,
                })
            }
        }
        d.deserialize_map(Entry)
    }
}

/// The entries of a `[[controllers]]` table without [`NOMINAL_KEY`], whose value it stores.
struct Split<'a, A> {
    inner: A,
    nominal: &'a mut Option<PathBuf>,
}

/// Reads a key through the table's own access (so that an unknown key is reported at its
/// span): [`NOMINAL_KEY`] gives the seed back, any other key goes to the seed.
struct Peek<K>(K);

impl<'de, K: DeserializeSeed<'de>> DeserializeSeed<'de> for Peek<K> {
    type Value = Result<K::Value, K>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        let key = String::deserialize(d)?;
        if key == NOMINAL_KEY {
            return Ok(Err(self.0));
        }
        let de: serde::de::value::StringDeserializer<D::Error> = key.into_deserializer();
        self.0.deserialize(de).map(Ok).map_err(|e| {
            // `ControllerConfig`'s list of the keys it expects lacks this one: put it back
            // where the table has always listed it, after `name`.
            let m = e.to_string();
            match m.split_once("expected one of `name`, ") {
                Some((a, b)) if m.starts_with("unknown field") => serde::de::Error::custom(
                    format!("{a}expected one of `name`, `{NOMINAL_KEY}`, {b}"),
                ),
                _ => e,
            }
        })
    }
}

impl<'de, A: MapAccess<'de>> MapAccess<'de> for Split<'_, A> {
    type Error = A::Error;
    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, A::Error> {
        let mut seed = seed;
        loop {
            match self.inner.next_key_seed(Peek(seed))? {
                None => return Ok(None),
                Some(Ok(key)) => return Ok(Some(key)),
                Some(Err(back)) => {
                    seed = back;
                    *self.nominal = Some(self.inner.next_value()?);
                }
            }
        }
    }
    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, A::Error> {
        self.inner.next_value_seed(seed)
    }
}

impl ScenarioFile {
    /// Every broken rule of the scenario's own values (referenced files are checked when
    /// loaded).
    pub fn validate(&self) -> Vec<FieldError> {
        let mut e = FieldErrors::new();
        self.check_name(&mut e);
        self.check_timing(&mut e);
        self.check_events(&mut e);
        self.check_initial_and_limits(&mut e);
        self.check_controllers(&mut e);
        let (ts, d) = (self.timing.control_period, self.duration);
        e.nested("reference", self.reference.validate());
        e.nested("effects", self.effects.validate(ts, d));
        e.nested("metrics", self.metrics.validate(d));
        e.into_vec()
    }

    /// The name names a folder: no separators, not `.` or `..`.
    fn check_name(&self, e: &mut FieldErrors) {
        check_name(e, &self.name);
    }

    /// Duration, control period and integrator: the timing rules of the loop
    /// ([`check_timing`]), at the file's keys.
    fn check_timing(&self, e: &mut FieldErrors) {
        check_file_timing(e, &self.timing, self.duration);
    }

    /// At most one payload, inside the run, of non-negative mass.
    fn check_events(&self, e: &mut FieldErrors) {
        check_events(e, &self.events, self.duration);
    }

    /// A finite initial state; divergence limits inside their ranges.
    fn check_initial_and_limits(&self, e: &mut FieldErrors) {
        e.finite("initial.xi", &self.initial.xi);
        e.finite("initial.xi_dot", &self.initial.xi_dot);
        check_limits(e, &self.limits);
    }

    /// At least one controller, each valid, with a name (and result folder) of its own;
    /// `expect_diverged` names controllers of the scenario.
    fn check_controllers(&self, e: &mut FieldErrors) {
        let configs: Vec<&ControllerConfig> = self.controllers.iter().map(|c| &c.config).collect();
        check_controllers(e, &configs, &self.expect_diverged, |p, c, e| {
            e.nested(p, c.validate());
        });
    }
}

/// The name names a folder: no separators, not `.` or `..`.
pub(crate) fn check_name(e: &mut FieldErrors, n: &str) {
    if n.trim().is_empty() || n.contains(['/', '\\']) || n == "." || n == ".." {
        e.push(
            "name",
            format!("{n:?}"),
            "must be a non-empty name without path separators",
        );
    }
}

/// Duration, control period and integrator of a scenario file: the timing rules of the loop
/// ([`check_timing`]), at the file's keys.
pub(crate) fn check_file_timing(e: &mut FieldErrors, t: &Timing, duration: f64) {
    const FILE: TimingNames = TimingNames {
        period: "timing.control_period",
        duration: "duration",
        integrator: "timing.integrator",
    };
    check_timing(e, &FILE, t.control_period, t.integrator, duration);
}

/// At most one payload, inside the run of `d` (s), of non-negative mass.
pub(crate) fn check_events(e: &mut FieldErrors, events: &[Event], d: f64) {
    let mut payloads = 0;
    for (i, ev) in events.iter().enumerate() {
        match ev {
            Event::Payload { time, mass } => {
                payloads += 1;
                if payloads > 1 {
                    e.push(
                        format!("events[{i}]"),
                        "payload",
                        "at most one payload event",
                    );
                }
                if !(time.is_finite() && *time >= 0.0 && *time <= d) {
                    e.push(
                        format!("events[{i}].time"),
                        time,
                        format!("must lie inside the run, in [0, {d}] s"),
                    );
                }
                e.non_negative(format!("events[{i}].mass"), *mass, "kg");
            }
        }
    }
}

/// The payload event of `events`, if any.
pub(crate) fn payload_of(events: &[Event]) -> Option<Payload> {
    events
        .iter()
        .map(|e| match e {
            Event::Payload { time, mass } => Payload {
                time: *time,
                mass: *mass,
            },
        })
        .next()
}

/// Divergence limits inside their ranges.
pub(crate) fn check_limits(e: &mut FieldErrors, limits: &DivergenceLimits) {
    let a = limits.max_attitude;
    if !(a > 0.0 && a < std::f64::consts::FRAC_PI_2) {
        e.push("limits.max_attitude", a, "must be in (0, pi/2) rad");
    }
    e.positive("limits.max_position_error", limits.max_position_error, "m");
}

/// At least one controller, each checked by `each(path, config, e)`, with a name (and result
/// folder) of its own; `expect_diverged` names controllers of the scenario.
pub(crate) fn check_controllers(
    e: &mut FieldErrors,
    configs: &[&ControllerConfig],
    expect_diverged: &[String],
    each: impl Fn(&str, &ControllerConfig, &mut FieldErrors),
) {
    if configs.is_empty() {
        e.push(
            "controllers",
            "[]",
            "needs at least one [[controllers]] table",
        );
    }
    let mut names: Vec<&str> = Vec::new();
    for (i, c) in configs.iter().enumerate() {
        let p = format!("controllers[{i}]");
        each(&p, c, e);
        if names.contains(&c.name.as_str()) {
            e.push(
                format!("{p}.name"),
                format!("{:?}", c.name),
                "controller names must be unique within a scenario",
            );
        } else if let Some(other) = names
            .iter()
            .find(|n| folder_name(n) == folder_name(&c.name))
        {
            e.push(
                format!("{p}.name"),
                format!("{:?}", c.name),
                format!(
                    "gives the same result folder `{}` as controller {other:?} (names are \
                     compared by their letters and digits, ignoring case)",
                    folder_name(&c.name)
                ),
            );
        }
        names.push(&c.name);
    }
    for (i, n) in expect_diverged.iter().enumerate() {
        if !configs.iter().any(|c| &c.name == n) {
            e.push(
                format!("expect_diverged[{i}]"),
                format!("{n:?}"),
                "must name a controller of this scenario",
            );
        }
    }
}

/// The metric windows a file leaves at their defaults (`transition` 40-45 s, `payload`
/// 50-60 s) are dropped where they do not fit the duration `d` (s), so that a short scenario
/// needs no `[metrics]` table; windows the file names are checked as written. Returns a note
/// per dropped window.
pub(crate) fn drop_unfitting_default_windows(
    metrics: &mut MetricsConfig,
    d: f64,
    map: &SourceMap,
) -> Vec<String> {
    if map.contains("metrics.windows") {
        return Vec::new();
    }
    let mut notes = Vec::new();
    metrics.windows.retain(|w| {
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

pub(crate) fn resolve(base: &Path, p: &Path) -> PathBuf {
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
                Ok(params_text) => parse_toml(&full, &params_text, validate_params),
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

    /// The metric windows a file leaves at their defaults are dropped where they do not fit
    /// the duration ([`drop_unfitting_default_windows`]).
    fn drop_unfitting_default_windows(&mut self, map: &SourceMap) -> Vec<String> {
        drop_unfitting_default_windows(&mut self.metrics, self.duration, map)
    }

    /// The typed scenario of this (checked) file, with the plant's parameters and each
    /// controller's nominal parameters (in the order of `controllers`).
    pub fn into_scenario(self, plant_params: &Params, nominal_params: Vec<Params>) -> Scenario {
        let plant = match &self.effects.mismatch {
            Some(m) => m.apply(plant_params),
            None => plant_params.clone(),
        };
        let payload = payload_of(&self.events);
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
                .map(|(entry, nominal)| ScenarioController {
                    config: entry.config,
                    nominal,
                })
                .collect(),
            metrics: self.metrics,
            outputs: self.outputs,
            expect_diverged: self.expect_diverged,
            notes: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str = "name = \"t\"\n# 60 s\n\n[[controllers]]\nname = \"A\"\n";

    fn parse(text: &str) -> Result<ScenarioFile, ConfigError> {
        parse_toml(Path::new("t.toml"), text, ScenarioFile::validate)
    }

    #[test]
    fn nominal_params_is_kept_beside_the_settings() {
        let text = format!("{HEAD}nominal_params = \"n.toml\"\nlaw = \"pd\"\nkp = 2.0\n");
        let file = parse(&text).expect("valid");
        let c = &file.controllers[0];
        assert_eq!(c.nominal_params.as_deref(), Some(Path::new("n.toml")));
        let mut want = ControllerConfig::new("A", uam_control::LawKind::Pd);
        want.kp = Some(uam_control::PerChannel::All(2.0));
        assert_eq!(c.config, want);
        // Written back, the table reads the same (a campaign writes its controllers so).
        let value = toml::Value::try_from(&file.controllers).unwrap();
        let back: Vec<ControllerEntry> = value.try_into().unwrap();
        assert_eq!(back, file.controllers);
        // Without the key: none.
        let file = parse(&format!("{HEAD}law = \"pd\"\n")).expect("valid");
        assert_eq!(file.controllers[0].nominal_params, None);
    }

    #[test]
    fn a_serialized_controller_config_is_a_controllers_table() {
        // What `uam tune` writes into best.toml.
        #[derive(Serialize)]
        struct Block {
            controllers: [ControllerConfig; 1],
        }
        let mut tuned = ControllerConfig::new("N tuned", uam_control::LawKind::Antstw);
        tuned.beta = Some(uam_control::PerChannel::Each(vec![0.5; 8]));
        let body = toml::to_string(&Block {
            controllers: [tuned.clone()],
        })
        .unwrap();
        let file = parse(&format!("name = \"t\"\n{body}")).expect("valid");
        assert_eq!(file.controllers[0].config, tuned);
        assert_eq!(file.controllers[0].nominal_params, None);
    }

    #[test]
    fn errors_in_the_table_keep_their_position_and_wording() {
        // An unknown key: at its line, with the keys the table takes (nominal_params too).
        let text = format!("{HEAD}law = \"pd\"\nnominal_param = \"n.toml\"\n");
        let e = parse(&text).unwrap_err();
        let p = &e.problems[0];
        assert_eq!((p.line, p.column), (7, 1), "{e}");
        assert_eq!(p.field, "controllers[0].nominal_param", "{e}");
        assert!(
            p.message.starts_with(
                "unknown field `nominal_param`, expected one of `name`, `nominal_params`, `law`,"
            ),
            "{e}"
        );
        // A value of the wrong type, for the key kept aside and for one of the settings.
        let e = parse(&format!("{HEAD}law = \"pd\"\nnominal_params = 3\n")).unwrap_err();
        let p = &e.problems[0];
        assert_eq!((p.line, p.column), (7, 18), "{e}");
        assert_eq!(p.field, "controllers[0].nominal_params", "{e}");
        let e = parse(&format!("{HEAD}nominal_params = \"n.toml\"\nlaw = 3\n")).unwrap_err();
        let p = &e.problems[0];
        assert_eq!((p.line, p.column), (7, 7), "{e}");
        assert_eq!(p.field, "controllers[0].law", "{e}");
        // A rule of the settings, after the key kept aside: located as before.
        let text = format!("{HEAD}nominal_params = \"n.toml\"\nlaw = \"pd\"\ntilt_limit = 2.0\n");
        let e = parse(&text).unwrap_err();
        let p = &e.problems[0];
        assert_eq!(
            (p.line, p.field.as_str()),
            (8, "controllers[0].tilt_limit"),
            "{e}"
        );
        // A missing key is still named.
        let e = parse("name = \"t\"\n[[controllers]]\nnominal_params = \"n.toml\"\nlaw = \"pd\"\n")
            .unwrap_err();
        assert_eq!(e.problems[0].field, "controllers[0].name", "{e}");
    }

    #[test]
    fn timing_rules_are_the_loops_at_the_files_keys() {
        let text = "name = \"t\"\nduration = 60.005\n[timing]\ncontrol_period = 0.0125\n\
                    [[controllers]]\nname = \"A\"\nlaw = \"pd\"\n";
        let e = parse(text).unwrap_err();
        let fields: Vec<&str> = e.problems.iter().map(|p| p.field.as_str()).collect();
        assert_eq!(fields, ["duration", "timing.control_period"], "{e}");
        assert!(e.problems[1]
            .message
            .contains("whole multiple of the integrator step"));
        // The typed run refuses the same, under the builder's names.
        let run = Run::new(Model::new(&Params::default()))
            .period(0.0125)
            .duration(60.005);
        assert_eq!(run.check().unwrap_err().field, "period");
        let run = run.period(0.01);
        let e = run.check().unwrap_err();
        assert_eq!(e.field, "duration");
        assert!(e.rule.contains("whole number of control periods"), "{e}");
    }
}
