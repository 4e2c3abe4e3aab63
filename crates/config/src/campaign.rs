//! Monte Carlo campaigns: a base scenario, distributions over any of its values, N cases,
//! every controller on the same N cases.
//!
//! One mechanism for every varied quantity: a variation names a dotted path into the base
//! scenario's TOML (`events[0].mass`, `effects.mismatch.base_mass`, `effects.wind[1].sigma[0]`,
//! `initial.xi[2]`, `effects.rotor_lag`, ...), and each case is the base document with the
//! sampled values written at those paths, then read and checked like any scenario file.
//!
//! Reproducibility: case `i` draws from `ChaCha8Rng::seed_from_u64(run_seed(seed, i))`,
//! whatever the number of threads or the shard that runs it; its `effects.seed` (gusts,
//! noise, jitter) is drawn from the same generator unless a variation sets it.

use crate::robot_campaign::{check_link_targets, robot_files_text, RobotCampaign};
use crate::robot_scenario::{names_robot, RobotScenarioFile};
use crate::scenario::{ControllerEntry, Event, ScenarioFile};
use crate::source::{parse_toml, read_text, ConfigError, Problem, SourceMap};
use rand::{Rng, RngCore};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use uam_field::{FieldError, FieldErrors};
use uam_sim::campaign::{Campaign, Case, InvalidCase, RobotCase, RunRecord};
use uam_sim::metrics::Window;
use uam_sim::Scenario;

/// A distribution of one varied value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Distribution {
    /// Uniform on `[low, high]`.
    Uniform {
        /// Lower end.
        low: f64,
        /// Upper end.
        high: f64,
    },
    /// Normal `N(mean, std^2)`, clipped to `[min, max]` when given.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        std: f64,
        /// Lower clip.
        #[serde(default)]
        min: Option<f64>,
        /// Upper clip.
        #[serde(default)]
        max: Option<f64>,
    },
    /// One of the given values (numbers, strings, booleans, tables...), equally likely.
    Choice {
        /// The values.
        values: Vec<toml::Value>,
    },
}

impl Distribution {
    fn sample(&self, rng: &mut ChaCha8Rng) -> toml::Value {
        match self {
            Distribution::Uniform { low, high } => {
                let u: f64 = rng.random();
                toml::Value::Float(low + (high - low) * u)
            }
            Distribution::Normal {
                mean,
                std,
                min,
                max,
            } => {
                let w: f64 = rng.sample(StandardNormal);
                let mut v = mean + std * w;
                if let Some(a) = min {
                    v = v.max(*a);
                }
                if let Some(b) = max {
                    v = v.min(*b);
                }
                toml::Value::Float(v)
            }
            Distribution::Choice { values } => {
                let k = rng.random_range(0..values.len());
                values[k].clone()
            }
        }
    }

    /// A representative value (for checking the target at load time).
    fn typical(&self) -> toml::Value {
        match self {
            Distribution::Uniform { low, high } => toml::Value::Float(0.5 * (low + high)),
            Distribution::Normal { mean, .. } => toml::Value::Float(*mean),
            Distribution::Choice { values } => {
                values.first().cloned().unwrap_or(toml::Value::Float(0.0))
            }
        }
    }

    fn validate(&self) -> Vec<FieldError> {
        let mut e = FieldErrors::new();
        match self {
            Distribution::Uniform { low, high } => {
                if !(low.is_finite() && high.is_finite() && low <= high) {
                    e.push(
                        "dist",
                        format!("[{low}, {high}]"),
                        "uniform needs finite low <= high",
                    );
                }
            }
            Distribution::Normal {
                mean,
                std,
                min,
                max,
            } => {
                if !(mean.is_finite() && std.is_finite() && *std >= 0.0) {
                    e.push(
                        "dist.std",
                        format!("{std}"),
                        "normal needs a finite mean and std >= 0",
                    );
                }
                if let (Some(a), Some(b)) = (min, max) {
                    if !(a <= b) {
                        e.push("dist.min", format!("{a}"), "must be <= max");
                    }
                }
            }
            Distribution::Choice { values } => {
                if values.is_empty() {
                    e.push("dist.values", "[]", "choice needs at least one value");
                }
            }
        }
        e.into_vec()
    }
}

/// One varied value: where, and how it is distributed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variation {
    /// Dotted path into the base scenario, e.g. `events[0].mass`.
    pub target: String,
    /// Its distribution.
    pub dist: Distribution,
}

/// A campaign file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignFile {
    /// Short name (the output folder).
    pub name: String,
    /// What the campaign asks.
    #[serde(default)]
    pub description: String,
    /// The base scenario, relative to the campaign file.
    pub base: PathBuf,
    /// A robot file, relative to the campaign file, that replaces the base scenario's plant
    /// robot (and is the controllers' nominal model unless the base names a
    /// `nominal_robot`): one scenario flown on two robots by two campaigns.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot: Option<PathBuf>,
    /// Number of cases; every controller runs every case.
    pub runs: usize,
    /// Campaign seed.
    #[serde(default)]
    pub seed: u64,
    /// Controllers to compare (default: the base scenario's).
    #[serde(default)]
    pub controllers: Option<Vec<ControllerEntry>>,
    /// The varied values.
    #[serde(default)]
    pub vary: Vec<Variation>,
    /// Sampling period of the tracking-error envelope (s).
    #[serde(default = "default_envelope_period")]
    pub envelope_period: f64,
    /// Length of the window after the payload's attachment (s) for the `*_payload` metrics.
    #[serde(default = "default_payload_window")]
    pub payload_window: f64,
    /// Start of the `steady` window (s), after the take-off transient.
    #[serde(default = "default_steady_from")]
    pub steady_from: f64,
}

fn default_envelope_period() -> f64 {
    0.25
}
fn default_payload_window() -> f64 {
    10.0
}
fn default_steady_from() -> f64 {
    10.0
}

/// A path segment of a variation's target.
enum Seg {
    Key(String),
    Index(usize),
}

fn parse_target(t: &str) -> Option<Vec<Seg>> {
    let mut out = Vec::new();
    for part in t.split('.') {
        let (key, mut rest) = match part.find('[') {
            Some(b) => (&part[..b], &part[b..]),
            None => (part, ""),
        };
        if key.is_empty()
            || !key
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return None;
        }
        out.push(Seg::Key(key.to_string()));
        while !rest.is_empty() {
            let inner = rest.strip_prefix('[')?;
            let end = inner.find(']')?;
            out.push(Seg::Index(inner[..end].parse().ok()?));
            rest = &inner[end + 1..];
        }
    }
    Some(out)
}

/// Writes `value` at `target` in `doc`, creating missing tables on the way (not array
/// elements). Errors say what is missing.
pub fn set_path(doc: &mut toml::Table, target: &str, value: toml::Value) -> Result<(), String> {
    let segs = parse_target(target)
        .ok_or_else(|| format!("`{target}` is not a dotted path like `a.b[0].c`"))?;
    let mut table: Option<&mut toml::Table> = Some(doc);
    let mut cur: Option<&mut toml::Value> = None;
    for (n, seg) in segs.iter().enumerate() {
        let last = n + 1 == segs.len();
        match seg {
            Seg::Key(k) => {
                let t = match (table.take(), cur.take()) {
                    (Some(t), _) => t,
                    (None, Some(v)) => v.as_table_mut().ok_or_else(|| {
                        format!("`{target}`: the part before `{k}` is not a table")
                    })?,
                    (None, None) => unreachable!("one of them is always set"),
                };
                if last {
                    t.insert(k.clone(), value);
                    return Ok(());
                }
                if !t.contains_key(k) {
                    if matches!(segs[n + 1], Seg::Index(_)) {
                        return Err(format!("`{target}`: the base scenario has no array `{k}`"));
                    }
                    t.insert(k.clone(), toml::Value::Table(toml::Table::new()));
                }
                cur = t.get_mut(k);
            }
            Seg::Index(i) => {
                let v = cur.take().expect("an index always follows a key");
                let a = v.as_array_mut().ok_or_else(|| {
                    format!("`{target}`: [{i}] applied to something that is not an array")
                })?;
                let len = a.len();
                let el = a.get_mut(*i).ok_or_else(|| {
                    format!("`{target}`: index {i} is beyond the array's {len} elements")
                })?;
                if last {
                    *el = value;
                    return Ok(());
                }
                cur = Some(el);
            }
        }
    }
    Ok(())
}

/// A campaign file read and checked, with its base scenario: ready to run.
#[derive(Debug, Clone)]
pub struct CampaignPlan {
    /// The file's values.
    pub file: CampaignFile,
    /// Where the campaign file is.
    pub path: PathBuf,
    /// Path of the base scenario.
    pub base_path: PathBuf,
    /// The base scenario as a TOML table (with the campaign's controllers, if any).
    pub base: toml::Table,
    /// Names of the controllers, in order.
    pub controllers: Vec<String>,
    /// Hash of the campaign's and the base scenario's text and of the parameter files they
    /// name: shards must agree on it, and a journal is resumed only by the same campaign.
    pub fingerprint: String,
    /// For a campaign on a robot file's robot, what its records are named after; `None`
    /// for \[P\]'s robot.
    pub robot: Option<RobotCampaign>,
}

/// FNV-1a, 64 bits: a stable fingerprint of texts (not for security).
pub(crate) fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

/// The parameter files a campaign's cases read, relative to the base scenario's folder:
/// `plant_params`, `nominal_params` and every controller's `nominal_params` of the base
/// document (with the campaign's controllers), then the string values of variations whose
/// target ends in `params` (a choice among parameter files), in that order.
fn param_files(base: &toml::Table, vary: &[Variation]) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = Vec::new();
    let mut add = |v: Option<&toml::Value>| {
        if let Some(s) = v.and_then(|v| v.as_str()) {
            out.push(PathBuf::from(s));
        }
    };
    add(base.get("plant_params"));
    add(base.get("nominal_params"));
    if let Some(cs) = base.get("controllers").and_then(|c| c.as_array()) {
        for c in cs {
            add(c.get("nominal_params"));
        }
    }
    for v in vary {
        if v.target.ends_with("params") {
            if let Distribution::Choice { values } = &v.dist {
                for x in values {
                    add(Some(x));
                }
            }
        }
    }
    out
}

/// The campaign's fingerprint: FNV-1a over the campaign's text, the base scenario's and the
/// text of every parameter file they name ([`param_files`]; a file that cannot be read
/// counts as its error message). **Choice:** the files' contents count, not where they are,
/// so that the same checkout in two places (two machines running shards) agrees.
fn fingerprint(
    text: &str,
    base_text: &str,
    base: &toml::Table,
    base_path: &Path,
    vary: &[Variation],
) -> String {
    let mut all = format!("{text}\u{0}{base_text}");
    let dir = base_path.parent().unwrap_or(Path::new("."));
    for p in param_files(base, vary) {
        let full = if p.is_absolute() { p } else { dir.join(p) };
        all.push('\u{0}');
        match std::fs::read_to_string(&full) {
            Ok(t) => all.push_str(&t),
            Err(e) => all.push_str(&format!("unreadable: {}", e.kind())),
        }
    }
    format!("{:016x}", fnv1a(all.as_bytes()))
}

/// A problem in a campaign file, located like any config error.
fn campaign_error(path: &Path, text: &str, errs: Vec<FieldError>) -> ConfigError {
    let map = SourceMap::new(text);
    ConfigError {
        file: path.to_path_buf(),
        problems: map.problems(&errs),
    }
}

fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Float(f) => crate::format_f64(*f),
        other => other.to_string(),
    }
}

/// A problem of the campaign file at `path` (its text mapped by `map`) at `field`.
fn at_field(path: &Path, map: &SourceMap, field: &str, message: String) -> Vec<ConfigError> {
    let (line, column) = map.locate(field);
    vec![ConfigError {
        file: path.to_path_buf(),
        problems: vec![Problem {
            line,
            column,
            field: field.into(),
            message,
        }],
    }]
}

/// The base robot scenario of a campaign: as written, or (with the campaign's `robot`) on
/// that robot, written into `base`; a base that cannot fly the campaign's robot is an error
/// at the campaign's `robot` key (`at`).
fn robot_base(
    path: &Path,
    file: &CampaignFile,
    base_path: &Path,
    base_text: &str,
    base: &mut toml::Table,
    at: &dyn Fn(&str, String) -> Vec<ConfigError>,
) -> Result<uam_sim::RobotScenario, Vec<ConfigError>> {
    let Some(r) = &file.robot else {
        return RobotScenarioFile::from_text(base_path, base_text);
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    let full = crate::scenario::resolve(dir, r);
    let full = std::path::absolute(&full).unwrap_or(full);
    base.insert("robot".into(), full.to_string_lossy().into_owned().into());
    let doc = toml::to_string(&base).map_err(|e| at("robot", e.to_string()))?;
    // The base on its own first (its problems at its own lines), then on the robot.
    RobotScenarioFile::from_text(base_path, base_text)?;
    RobotScenarioFile::from_text(base_path, &doc).map_err(|es| {
        let why: Vec<String> = es
            .iter()
            .flat_map(|e| e.problems.iter())
            .map(|p| format!("{}: {}", p.field, p.message))
            .collect();
        at(
            "robot",
            format!(
                "the base scenario {} cannot fly robot {}: {}",
                base_path.display(),
                r.display(),
                why.join("; ")
            ),
        )
    })
}

/// The error of variation `i` whose typical value does not give a valid scenario.
fn target_error(i: usize, v: &Variation, why: &str) -> FieldError {
    FieldError {
        field: format!("vary[{i}].target"),
        value: format!("{:?} = {}", v.target, value_text(&v.dist.typical())),
        rule: format!("does not give a valid scenario: {why}"),
    }
}

/// Writes the campaign's controllers (if it names any) into the base document; their
/// names, or `None` when the base's own fly.
fn insert_controllers(
    base: &mut toml::Table,
    file: &CampaignFile,
    path: &Path,
) -> Result<Option<Vec<String>>, Vec<ConfigError>> {
    let Some(cs) = &file.controllers else {
        return Ok(None);
    };
    let v = toml::Value::try_from(cs)
        .map_err(|e| vec![ConfigError::whole_file(path, e.to_string())])?;
    base.insert("controllers".into(), v);
    Ok(Some(cs.iter().map(|c| c.config.name.clone()).collect()))
}

impl CampaignFile {
    /// Rules of the campaign's own values.
    pub fn validate(&self) -> Vec<FieldError> {
        let mut e = FieldErrors::new();
        if self.name.trim().is_empty() || self.name.contains(['/', '\\']) {
            e.push(
                "name",
                format!("{:?}", self.name),
                "must be a non-empty name without path separators",
            );
        }
        if self.runs == 0 {
            e.push("runs", "0", "must be at least 1");
        }
        for (name, v) in [
            ("envelope_period", self.envelope_period),
            ("payload_window", self.payload_window),
        ] {
            if !(v.is_finite() && v > 0.0) {
                e.push(name, format!("{v}"), "must be a finite number > 0 (s)");
            }
        }
        if !(self.steady_from.is_finite() && self.steady_from >= 0.0) {
            e.push(
                "steady_from",
                format!("{}", self.steady_from),
                "must be a finite number >= 0 (s)",
            );
        }
        if let Some(cs) = &self.controllers {
            if cs.is_empty() {
                e.push("controllers", "[]", "needs at least one controller");
            }
            // Each controller's settings are checked when the base is read, on its robot's
            // channels ([P]'s eight, or a robot file's by name): `controller_problems`.
        }
        for (i, v) in self.vary.iter().enumerate() {
            if parse_target(&v.target).is_none() {
                e.push(
                    format!("vary[{i}].target"),
                    format!("{:?}", v.target),
                    "must be a dotted path into the base scenario, like `events[0].mass`",
                );
            }
            e.nested(&format!("vary[{i}]"), v.dist.validate());
            if self.vary[..i].iter().any(|o| o.target == v.target) {
                e.push(
                    format!("vary[{i}].target"),
                    format!("{:?}", v.target),
                    "each target may be varied once",
                );
            }
        }
        e.into_vec()
    }
}

/// Builds the scenario of one case from the base document and sampled values.
fn case_scenario(
    base: &toml::Table,
    base_path: &Path,
    values: &[(String, toml::Value)],
    payload_window: f64,
    steady_from: f64,
) -> Result<Scenario, String> {
    let mut doc = base.clone();
    for (t, v) in values {
        set_path(&mut doc, t, v.clone())?;
    }
    let file: ScenarioFile = toml::Value::Table(doc)
        .try_into()
        .map_err(|e: toml::de::Error| e.message().trim().to_string())?;
    let errs = file.validate();
    if !errs.is_empty() {
        let list: Vec<String> = errs.iter().map(|e| e.to_string()).collect();
        return Err(list.join("; "));
    }
    let events = file.events.clone();
    let mut sc = file.with_params(base_path, None).map_err(|es| {
        es.iter()
            .map(|e| e.to_string().trim().to_string())
            .collect::<Vec<_>>()
            .join("; ")
    })?;
    // The campaign's windows: after the take-off, and after the payload of this case.
    let d = sc.duration();
    let mut windows = vec![Window {
        name: "steady".into(),
        start: steady_from.min(d * 0.5),
        end: d,
    }];
    if let Some(tp) = events
        .iter()
        .map(|e| match e {
            Event::Payload { time, .. } => *time,
        })
        .next()
    {
        if tp < d {
            windows.push(Window {
                name: "payload".into(),
                start: tp,
                end: (tp + payload_window).min(d),
            });
        }
    }
    sc.metrics.windows = windows;
    Ok(sc)
}

/// The problems of the campaign's own `[[controllers]]` on the channels of the base's robot
/// (`None`: \[P\]'s eight; else a robot file's, `x` ... `psi` and its joints by name), as
/// errors at `controllers[i]` of the campaign file.
fn controller_problems(file: &CampaignFile, channels: Option<&[String]>) -> Vec<FieldError> {
    let mut e = FieldErrors::new();
    for (i, c) in file.controllers.iter().flatten().enumerate() {
        let errs = match channels {
            None => c.config.validate(),
            Some(names) => c.config.validate_for(names),
        };
        e.nested(&format!("controllers[{i}]"), errs);
    }
    e.into_vec()
}

impl CampaignPlan {
    /// Reads and checks a campaign file and its base scenario; also checks every variation
    /// once with a typical value, so that a bad target is reported before anything runs.
    pub fn load(path: &Path) -> Result<CampaignPlan, Vec<ConfigError>> {
        let text = read_text(path).map_err(|e| vec![e])?;
        let file: CampaignFile =
            parse_toml(path, &text, CampaignFile::validate).map_err(|e| vec![e])?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let base_path = if file.base.is_absolute() {
            file.base.clone()
        } else {
            dir.join(&file.base)
        };
        let base_text = read_text(&base_path).map_err(|e| {
            let (line, column) = SourceMap::new(&text).locate("base");
            vec![ConfigError {
                file: path.to_path_buf(),
                problems: vec![Problem {
                    line,
                    column,
                    field: "base".into(),
                    message: format!("{}: {}", base_path.display(), e.problems[0].message),
                }],
            }]
        })?;
        if file.robot.is_some() || names_robot(&base_text) {
            return CampaignPlan::load_robot(path, &text, file, base_path, &base_text);
        }
        let bad = controller_problems(&file, None);
        if !bad.is_empty() {
            return Err(vec![campaign_error(path, &text, bad)]);
        }
        // The base must be a valid scenario on its own.
        let base_sc = ScenarioFile::from_text(&base_path, &base_text)?;
        let mut base: toml::Table = toml::from_str(&base_text)
            .map_err(|e| vec![ConfigError::whole_file(&base_path, e.message().to_string())])?;
        let controllers = match insert_controllers(&mut base, &file, path)? {
            Some(names) => names,
            None => base_sc
                .controllers
                .iter()
                .map(|c| c.config.name.clone())
                .collect(),
        };
        let mut errs = Vec::new();
        for (i, v) in file.vary.iter().enumerate() {
            let vals = vec![(v.target.clone(), v.dist.typical())];
            if let Err(why) = case_scenario(
                &base,
                &base_path,
                &vals,
                file.payload_window,
                file.steady_from,
            ) {
                errs.push(target_error(i, v, &why));
            }
        }
        if !errs.is_empty() {
            return Err(vec![campaign_error(path, &text, errs)]);
        }
        let fingerprint = fingerprint(&text, &base_text, &base, &base_path, &file.vary);
        Ok(CampaignPlan {
            file,
            path: path.to_path_buf(),
            base_path,
            base,
            controllers,
            fingerprint,
            robot: None,
        })
    }

    /// [`CampaignPlan::load`] of a campaign on a robot file's robot: the base scenario
    /// (with the campaign's `robot` in place of its own) must load as a robot scenario; the
    /// variations on links must name the plant's links.
    fn load_robot(
        path: &Path,
        text: &str,
        file: CampaignFile,
        base_path: PathBuf,
        base_text: &str,
    ) -> Result<CampaignPlan, Vec<ConfigError>> {
        let mut base: toml::Table = toml::from_str(base_text)
            .map_err(|e| vec![ConfigError::whole_file(&base_path, e.message().to_string())])?;
        let map = SourceMap::new(text);
        let at = |field: &str, message: String| at_field(path, &map, field, message);
        let base_sc = robot_base(path, &file, &base_path, base_text, &mut base, &at)?;
        let channels = uam_control::channel_names(base_sc.run.plant());
        let bad = controller_problems(&file, Some(&channels));
        if !bad.is_empty() {
            return Err(vec![campaign_error(path, text, bad)]);
        }
        let controllers = match insert_controllers(&mut base, &file, path)? {
            Some(names) => names,
            None => base_sc
                .controllers
                .iter()
                .map(|c| c.config.name.clone())
                .collect(),
        };
        let robot = RobotCampaign::of(&base_sc, &base).map_err(|why| at("base", why))?;
        let targets: Vec<String> = file.vary.iter().map(|v| v.target.clone()).collect();
        let plant_name = base_sc.run.plant().description().name.clone();
        let mut errs = check_link_targets(&targets, &plant_name, &robot.links);
        for (i, v) in file.vary.iter().enumerate() {
            if errs.iter().any(|e| e.field == format!("vary[{i}].target")) {
                continue;
            }
            let vals = vec![(v.target.clone(), v.dist.typical())];
            let f = &file;
            if let Err(why) =
                robot.case_scenario(&base, &base_path, &vals, f.payload_window, f.steady_from)
            {
                errs.push(target_error(i, v, &why));
            }
        }
        if !errs.is_empty() {
            return Err(vec![campaign_error(path, text, errs)]);
        }
        let robots = robot_files_text(&base, &base_path);
        let fingerprint = fingerprint(
            &format!("{text}\u{0}{robots}"),
            base_text,
            &base,
            &base_path,
            &file.vary,
        );
        Ok(CampaignPlan {
            file,
            path: path.to_path_buf(),
            base_path,
            base,
            controllers,
            fingerprint,
            robot: Some(robot),
        })
    }

    /// The sampled values of case `i`, and the seed of its effects.
    pub fn sample(&self, i: usize) -> Vec<(String, toml::Value)> {
        self.sample_with(&mut self.runner().case_rng(i))
    }

    /// The sampled values drawn from a case's generator, and the seed of its effects.
    fn sample_with(&self, rng: &mut ChaCha8Rng) -> Vec<(String, toml::Value)> {
        let rng = &mut *rng;
        let mut values: Vec<(String, toml::Value)> = self
            .file
            .vary
            .iter()
            .map(|v| (v.target.clone(), v.dist.sample(rng)))
            .collect();
        if !self.file.vary.iter().any(|v| v.target == "effects.seed") {
            // A TOML integer is an i64: keep the seed in its range.
            let s = (rng.next_u64() >> 1) as i64;
            values.push(("effects.seed".into(), toml::Value::Integer(s)));
        }
        values
    }

    /// The typed campaign this file describes (cases, seed, controllers, envelope; a
    /// robot's metrics for a campaign on a robot).
    pub fn runner(&self) -> Campaign {
        let c = Campaign::new(self.file.runs, self.file.seed, self.controllers.clone())
            .envelope_period(self.file.envelope_period);
        match &self.robot {
            Some(r) => c.robot_metrics(&r.channels, &r.windows),
            None => c,
        }
    }

    /// Case `i` drawn from its generator `rng`: the base scenario with the sampled values
    /// written at their paths, read and checked like any scenario file.
    pub fn case(&self, i: usize, rng: &mut ChaCha8Rng) -> Result<Case, InvalidCase> {
        let _ = i;
        let values = self.sample_with(rng);
        if self.robot.is_some() {
            return Err(InvalidCase {
                values: Vec::new(),
                reason: "a campaign on a robot file's robot: its cases are robot cases \
                         (CampaignPlan::robot_case)"
                    .into(),
            });
        }
        let shown: Vec<String> = values
            .iter()
            .take(self.file.vary.len())
            .map(|(_, v)| value_text(v))
            .collect();
        let f = &self.file;
        match case_scenario(
            &self.base,
            &self.base_path,
            &values,
            f.payload_window,
            f.steady_from,
        ) {
            Ok(sc) => Ok(Case::new(sc, shown)),
            Err(reason) => Err(InvalidCase {
                values: shown,
                reason,
            }),
        }
    }

    /// Case `i` of a campaign on a robot, drawn from its generator `rng`: the base
    /// scenario with the sampled values written at their paths (and on the plant's links),
    /// read and checked like any robot scenario file.
    pub fn robot_case(&self, i: usize, rng: &mut ChaCha8Rng) -> Result<RobotCase, InvalidCase> {
        let _ = i;
        let values = self.sample_with(rng);
        let shown: Vec<String> = values
            .iter()
            .take(self.file.vary.len())
            .map(|(_, v)| value_text(v))
            .collect();
        let Some(robot) = &self.robot else {
            return Err(InvalidCase {
                values: shown,
                reason: "a campaign on [P]'s robot: its cases are CampaignPlan::case".into(),
            });
        };
        let f = &self.file;
        robot
            .case_scenario(
                &self.base,
                &self.base_path,
                &values,
                f.payload_window,
                f.steady_from,
            )
            .map(|scenario| RobotCase {
                scenario,
                values: shown.clone(),
            })
            .map_err(|reason| InvalidCase {
                values: shown,
                reason,
            })
    }

    /// The runs of the cases `range`, every controller on each, in parallel on the current
    /// rayon pool ([`Campaign::run_range_with`]). `progress` is called once per finished
    /// run. Records come in order of (case, controller), whatever the number of threads.
    pub fn run_cases(
        &self,
        range: std::ops::Range<usize>,
        progress: &(dyn Fn() + Sync),
    ) -> Vec<RunRecord> {
        if self.robot.is_some() {
            let jobs = self.runner().jobs(range);
            return self.run_jobs(&jobs, &|_| progress(), &|| false);
        }
        self.runner()
            .run_range_with(range, |i, rng| self.case(i, rng), progress)
    }

    /// The given `(case, controller index)` jobs, in parallel on the current rayon pool,
    /// stopping early once `should_stop()` says so ([`Campaign::run_jobs_with`]: the jobs
    /// running finish, no other starts). `on_record` gets each finished run's record as it
    /// is done. Returns the records of the jobs that ran, in the order of `jobs`.
    pub fn run_jobs(
        &self,
        jobs: &[(usize, usize)],
        on_record: &(dyn Fn(&RunRecord) + Sync),
        should_stop: &(dyn Fn() -> bool + Sync),
    ) -> Vec<RunRecord> {
        self.run_jobs_on(&self.runner(), jobs, on_record, should_stop)
    }

    /// [`CampaignPlan::run_jobs`] by `runner`, this campaign's [`CampaignPlan::runner`]
    /// with settings that do not change a record (a robot's cases flown one by one,
    /// [`Campaign::robot_lockstep`]).
    pub fn run_jobs_on(
        &self,
        runner: &Campaign,
        jobs: &[(usize, usize)],
        on_record: &(dyn Fn(&RunRecord) + Sync),
        should_stop: &(dyn Fn() -> bool + Sync),
    ) -> Vec<RunRecord> {
        if self.robot.is_some() {
            return runner.run_robot_jobs_with(
                jobs,
                |i, rng| self.robot_case(i, rng),
                uam_control::build_robot_controller,
                on_record,
                should_stop,
            );
        }
        runner.run_jobs_with(jobs, |i, rng| self.case(i, rng), on_record, should_stop)
    }

    /// Cases of shard `k` of `n` (1-based `k`): a contiguous slice of `0..runs`.
    pub fn shard_range(&self, k: usize, n: usize) -> std::ops::Range<usize> {
        self.runner().shard_range(k, n)
    }

    /// Names of the varied values (the columns of `runs.csv` after `run, controller`).
    pub fn value_names(&self) -> Vec<String> {
        self.file.vary.iter().map(|v| v.target.clone()).collect()
    }

    /// Times of the envelope samples (s).
    pub fn envelope_times(&self, n: usize) -> Vec<f64> {
        let ts = self
            .base
            .get("timing")
            .and_then(|t| t.get("control_period"))
            .and_then(|v| v.as_float())
            .unwrap_or(0.01);
        let every = (self.file.envelope_period / ts).round().max(1.0);
        (0..n).map(|k| k as f64 * every * ts).collect()
    }
}
