//! A loaded tuning: the cases, the free values, the scoring, and the run of the optimizer
//! over them with checkpoints.

use crate::cmaes::{CmaesState, Settings};
use crate::file::{
    gain_info, Aggregate, Cap, Combine, ControllerRef, GainShape, MetricRef, OneOrMany, TuneFile,
};
use crate::metric;
use crate::minimize::{Budget, GenerationStats};
use crate::robot_cases;
use crate::score::{aggregate, cap_penalty, combine, divergence_penalty, CaseOutcome, Measurement};
use crate::space::Bounded;
use crate::tuner::Tuner;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use uam_config::robot_scenario::names_robot;
use uam_config::{
    parse_toml, read_text, CampaignPlan, ConfigError, Problem, RobotScenarioFile, ScenarioFile,
    SourceMap,
};
use uam_control::config::{DEFAULT_PD_KD, DEFAULT_PD_KP, DEFAULT_TSM_K};
use uam_control::{
    build_robot_controller, channel_default, channel_names, ControllerConfig, PerChannel,
};
use uam_field::FieldError;
use uam_model::robot::MAX_DOF;
use uam_model::{idx, Vector8};
use uam_sim::campaign::{InvalidCase, RunRecord};
use uam_sim::metrics::Metrics;
use uam_sim::robot_trace::RobotTrace;
use uam_sim::run::InvalidRun;
use uam_sim::scenario::{ControllerRun, RunError, Scenario, ScenarioController};
use uam_sim::{IntegratorKind, RobotControllerRun, RobotScenario, RobotScenarioController};

/// One free value, resolved against the base controller.
#[derive(Debug, Clone, PartialEq)]
pub struct FreeValue {
    /// The setting's name (`beta`, ...).
    pub gain: String,
    /// The channels it sets (empty for a controller-wide setting), as indices in
    /// [`Tuning::channels`].
    pub channels: Vec<usize>,
    /// Their names.
    pub names: Vec<String>,
    /// Bounds and scale.
    pub bounds: Bounded,
    /// Starting value.
    pub start: f64,
    /// An odd integer (`p`, `q`): values are rounded to the nearest odd integer.
    pub integer: bool,
}

impl FreeValue {
    /// `beta[eta2]`, `alpha[x,y]`, `filter_omega_n`.
    pub fn label(&self) -> String {
        if self.channels.is_empty() {
            self.gain.clone()
        } else {
            format!("{}[{}]", self.gain, self.names.join(","))
        }
    }

    /// The value at optimizer coordinate `u` (rounded to an odd integer for `p`, `q`).
    pub fn value(&self, u: f64) -> f64 {
        let v = self.bounds.value(u);
        if self.integer {
            odd(v)
        } else {
            v
        }
    }
}

/// The nearest odd integer at least 1.
fn odd(v: f64) -> f64 {
    (2.0 * ((v - 1.0) / 2.0).round() + 1.0).max(1.0)
}

/// `v` to 4 significant digits (what `best.toml` writes).
pub fn round4(v: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let e = v.abs().log10().floor() as i32;
    let scale = 10f64.powi(3 - e);
    let r = (v * scale).round() / scale;
    // Print-and-parse gives the shortest decimal that is this number.
    format!("{r:.*}", (3 - e).max(0) as usize)
        .parse()
        .unwrap_or(r)
}

/// The `nominal_params` key of controller `i`'s `[[controllers]]` table in a base document,
/// as written.
fn nominal_params_key(doc: &toml::Table, i: usize) -> Option<PathBuf> {
    let table = doc.get("controllers")?.as_array()?.get(i)?;
    table.get("nominal_params")?.as_str().map(PathBuf::from)
}

/// Names of a base's controllers.
fn controllers_names(b: &Base) -> Vec<String> {
    match b {
        Base::Scenario(s) => s
            .controllers
            .iter()
            .map(|c| c.config.name.clone())
            .collect(),
        Base::Campaign(c) => c.controllers.clone(),
        Base::Robot(s) => s
            .controllers
            .iter()
            .map(|c| c.config.name.clone())
            .collect(),
    }
}

/// What the tuning runs against.
#[derive(Debug, Clone)]
pub enum Base {
    /// A scenario: its one run is the case.
    Scenario(Box<Scenario>),
    /// A campaign: its first cases (a robot's, when it is a campaign on a robot file).
    Campaign(Box<CampaignPlan>),
    /// A scenario of a robot file (`robot = ...`): its one run is the case. Beside it, a
    /// tuning's other bases are scenarios and campaigns of the same robot
    /// ([`crate::robot_cases`]).
    Robot(Box<RobotScenario>),
}

/// A tune file loaded and checked, with its cases.
#[derive(Debug, Clone)]
pub struct Tuning {
    /// The file's values.
    pub file: TuneFile,
    /// Where it was read from.
    pub path: PathBuf,
    /// Hash of the tune file's, the base's and the validation campaign's texts: a
    /// checkpoint must carry the same.
    pub fingerprint: String,
    /// The bases, as written.
    pub bases: Vec<Base>,
    /// The cases the candidates are scored on (with the tuning's integrator); empty for a
    /// tuning on a robot file's robot (its cases are in [`Tuning::robot_cases`]).
    pub cases: Vec<Scenario>,
    /// The cases of a tuning on a robot file's robot, with the tuning's integrator: each
    /// robot scenario base's run and each robot campaign base's first cases, in the bases'
    /// order.
    pub robot_cases: Vec<RobotScenario>,
    /// The tuned controller's channels by name: \[P\]'s eight, or the robot's `6 + n`
    /// (`x` ... `psi`, then the joints).
    pub channels: Vec<String>,
    /// The rotors' total-variation metrics (`chattering.u1.total_variation_per_s`, ...,
    /// one per rotor).
    pub rotor_paths: Vec<String>,
    /// The base of each case.
    pub case_base: Vec<usize>,
    /// Index of the tuned controller in each base's `[[controllers]]` (the first base's
    /// is tuned; in the others the controller of the same name is replaced by it).
    pub controllers: Vec<usize>,
    /// The tuned controller as the base has it (the starting gains).
    pub start_config: ControllerConfig,
    /// The parameter file of the tuned controller's nominal model as its table in the first
    /// base names it (`nominal_params`, relative to that base), if it names one: `best.toml`
    /// keeps it.
    pub start_nominal_params: Option<PathBuf>,
    /// The free values, in the file's order.
    pub free: Vec<FreeValue>,
    /// Every metric path the scoring reads, without repeats.
    pub metric_paths: Vec<String>,
    /// The validation campaign (seed and runs of `[validation]`), if any.
    pub validation: Option<CampaignPlan>,
}

/// The score of one candidate.
#[derive(Debug, Clone, PartialEq)]
pub struct Score {
    /// Objective plus penalties (what the optimizer minimizes).
    pub total: f64,
    /// Each objective term's aggregated value (unweighted).
    pub terms: Vec<f64>,
    /// Each `[[constraints.limit]]`'s aggregated value.
    pub limits: Vec<f64>,
    /// Rotor total variation (sum over the rotors, N/s), aggregated as its cap says (`max`
    /// when there is no cap).
    pub rotor_tv: f64,
    /// Time at the actuator limits (s), aggregated likewise.
    pub time_at_limit: f64,
    /// The penalties that apply, by name, and their values.
    pub penalties: Vec<(String, f64)>,
    /// Cases that diverged.
    pub diverged: usize,
    /// Cases.
    pub cases: usize,
    /// Why the candidate did not run, if it did not.
    pub invalid: Option<String>,
}

/// How a stage scores: the objective's weights and the constraints left out.
#[derive(Debug, Clone, PartialEq)]
pub struct Scoring {
    /// Weight of each objective term.
    pub weights: Vec<f64>,
    /// Constraints left out (`rotor_tv`, `time_at_limit`, `admissibility`).
    pub without: Vec<String>,
}

/// One row of the optimizer's history.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HistoryRow {
    /// Stage (0: the tuning; 1.. the trade-off's weights).
    pub stage: usize,
    /// Generation (1-based).
    pub generation: u64,
    /// Evaluations so far in the stage.
    pub evaluations: u64,
    /// Best value of the generation.
    #[serde(with = "crate::exact::real")]
    pub best: f64,
    /// Median value of the generation.
    #[serde(with = "crate::exact::real")]
    pub median: f64,
    /// Best value so far in the stage.
    #[serde(with = "crate::exact::real")]
    pub best_so_far: f64,
    /// Step size after the generation.
    #[serde(with = "crate::exact::real")]
    pub sigma: f64,
}

/// The result of one stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageResult {
    /// Stage (0: the tuning).
    pub stage: usize,
    /// The weight of the trade-off's term (none for stage 0).
    pub weight: Option<f64>,
    /// The best values of the free values, in order.
    #[serde(with = "crate::exact::reals")]
    pub best: Vec<f64>,
    /// Their score.
    #[serde(with = "crate::exact::real")]
    pub best_f: f64,
    /// Generations run.
    pub generations: u64,
    /// Evaluations run.
    pub evaluations: u64,
    /// Why it ended: `budget`, `converged`, `degenerate`.
    pub ended: String,
}

/// Everything needed to continue a tuning where it stopped (written after every
/// generation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// The tuning's fingerprint ([`Tuning::fingerprint`]).
    pub fingerprint: String,
    /// The stage running.
    pub stage: usize,
    /// The optimizer of that stage.
    pub optimizer: CmaesState,
    /// Finished stages.
    pub finished: Vec<StageResult>,
    /// Every generation so far, all stages.
    pub history: Vec<HistoryRow>,
}

/// What the callback of [`Tuning::run`] sees after each generation.
#[derive(Debug, Clone)]
pub struct Progress<'a> {
    /// The stage running (0: the tuning).
    pub stage: usize,
    /// Number of stages.
    pub stages: usize,
    /// The generation's figures.
    pub stats: &'a GenerationStats,
    /// The stage's budget.
    pub budget: Budget,
    /// Population size.
    pub lambda: usize,
}

/// The result of a whole tuning.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The stages' results (0: the tuning, then the trade-off's weights).
    pub stages: Vec<StageResult>,
    /// Every generation.
    pub history: Vec<HistoryRow>,
}

/// The before/after comparison of the starting and the tuned gains.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// On each scenario base at its own integrator: the base's gains' run, then the tuned
    /// gains'.
    pub scenarios: Vec<(Scenario, Vec<ControllerRun>)>,
    /// On a robot scenario base at its own integrator: the base's gains' run, then the tuned
    /// gains'.
    pub robots: Vec<(RobotScenario, Vec<RobotControllerRun>)>,
    /// On the validation cases (or, for a campaign base without `[validation]`, its tuning
    /// cases): the campaign run with the two controllers, and its records.
    pub campaign: Option<(CampaignPlan, Vec<RunRecord>)>,
    /// Whether the campaign's cases are held out (another seed than the tuning's).
    pub held_out: bool,
}

/// FNV-1a, 64 bits: a stable fingerprint of texts (not for security), as the campaigns'.
fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

fn resolve_path(dir: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        dir.join(p)
    }
}

/// The current values of a per-channel setting on the channels `names` (\[P\]'s eight as
/// [`current`] gives them, or a robot's with the defaults of [`channel_default`]), or the one
/// value of a scalar one.
fn current_on(cfg: &ControllerConfig, gain: &str, names: &[String]) -> Vec<f64> {
    if names.iter().map(String::as_str).eq(idx::NAMES) {
        return current(cfg, gain);
    }
    let n = names.len();
    let g: uam_control::GainSet<MAX_DOF> = cfg.gain_set_for(names);
    let take = |v: &[f64]| v[..n].to_vec();
    let or = |o: &Option<PerChannel<f64>>, d: Vec<f64>| {
        o.as_ref()
            .and_then(|p| p.resolve(gain, names, &d).ok())
            .unwrap_or(d)
    };
    let paper = |p: &[f64; 8]| (0..n).map(|i| channel_default(p, i)).collect::<Vec<f64>>();
    match gain {
        "w" => take(g.w.as_slice()),
        "p" => g.p[..n].iter().map(|x| *x as f64).collect(),
        "q" => g.q[..n].iter().map(|x| *x as f64).collect(),
        "alpha" => take(g.twisting.alpha.as_slice()),
        "beta" => take(g.twisting.beta.as_slice()),
        "delta1" => take(g.delta1.as_slice()),
        "delta2" => take(g.delta2.as_slice()),
        "omega1" => take(g.omega1.as_slice()),
        "omega2" => take(g.omega2.as_slice()),
        "mu" => take(cfg.band_for::<MAX_DOF, _>(names).as_slice()),
        "beta_floor" => or(&cfg.beta_floor, take(g.twisting.beta.as_slice())),
        "alpha_floor" => or(&cfg.alpha_floor, take(g.twisting.alpha.as_slice())),
        "kp" => or(&cfg.kp, paper(&DEFAULT_PD_KP)),
        "kd" => or(&cfg.kd, paper(&DEFAULT_PD_KD)),
        "k" => or(&cfg.k, paper(&DEFAULT_TSM_K)),
        _ => current(cfg, gain),
    }
}

/// The current 8 values of a per-channel setting, or the one value of a scalar one.
fn current(cfg: &ControllerConfig, gain: &str) -> Vec<f64> {
    let g = cfg.gain_set();
    let v8 = |v: Vector8| v.as_slice().to_vec();
    let or = |o: &Option<PerChannel<f64>>, d: Vec<f64>| {
        o.as_ref()
            .and_then(|p| p.values())
            .map(|a| a.to_vec())
            .unwrap_or(d)
    };
    match gain {
        "w" => v8(g.w),
        "p" => g.p.iter().map(|x| *x as f64).collect(),
        "q" => g.q.iter().map(|x| *x as f64).collect(),
        "alpha" => v8(g.twisting.alpha),
        "beta" => v8(g.twisting.beta),
        "delta1" => v8(g.delta1),
        "delta2" => v8(g.delta2),
        "omega1" => v8(g.omega1),
        "omega2" => v8(g.omega2),
        "mu" => v8(cfg.band()),
        "beta_floor" => or(&cfg.beta_floor, v8(g.twisting.beta)),
        "alpha_floor" => or(&cfg.alpha_floor, v8(g.twisting.alpha)),
        "kp" => or(&cfg.kp, DEFAULT_PD_KP.to_vec()),
        "kd" => or(&cfg.kd, DEFAULT_PD_KD.to_vec()),
        "k" => or(&cfg.k, DEFAULT_TSM_K.to_vec()),
        "filter_omega_n" => vec![cfg.filter_omega_n],
        "tilt_limit" => vec![cfg.tilt_limit],
        _ => Vec::new(),
    }
}

/// Writes a setting's values on the channels `names` into the configuration: as [`set`] on
/// \[P\]'s channels; on a robot's, a table by channel name (what `best.toml` shows).
fn set_on(cfg: &mut ControllerConfig, gain: &str, v: Vec<f64>, names: &[String]) {
    if names.iter().map(String::as_str).eq(idx::NAMES) || v.len() != names.len() {
        return set(cfg, gain, v);
    }
    let named = |v: &[f64]| {
        Some(PerChannel::Named(
            names.iter().cloned().zip(v.iter().copied()).collect(),
        ))
    };
    let ints = |v: &[f64]| {
        Some(PerChannel::Named(
            names
                .iter()
                .cloned()
                .zip(v.iter().map(|x| *x as i64))
                .collect(),
        ))
    };
    match gain {
        "w" => cfg.w = named(&v),
        "p" => cfg.p = ints(&v),
        "q" => cfg.q = ints(&v),
        "alpha" => cfg.alpha = named(&v),
        "beta" => cfg.beta = named(&v),
        "delta1" => cfg.delta1 = named(&v),
        "delta2" => cfg.delta2 = named(&v),
        "omega1" => cfg.omega1 = named(&v),
        "omega2" => cfg.omega2 = named(&v),
        "mu" => cfg.mu = named(&v),
        "beta_floor" => cfg.beta_floor = named(&v),
        "alpha_floor" => cfg.alpha_floor = named(&v),
        "kp" => cfg.kp = named(&v),
        "kd" => cfg.kd = named(&v),
        "k" => cfg.k = named(&v),
        _ => set(cfg, gain, v),
    }
}

/// Writes a setting's values into the configuration.
fn set(cfg: &mut ControllerConfig, gain: &str, v: Vec<f64>) {
    let each = |v: Vec<f64>| Some(PerChannel::Each(v));
    let ints = |v: &[f64]| Some(PerChannel::Each(v.iter().map(|x| *x as i64).collect()));
    match gain {
        "w" => cfg.w = each(v),
        "p" => cfg.p = ints(&v),
        "q" => cfg.q = ints(&v),
        "alpha" => cfg.alpha = each(v),
        "beta" => cfg.beta = each(v),
        "delta1" => cfg.delta1 = each(v),
        "delta2" => cfg.delta2 = each(v),
        "omega1" => cfg.omega1 = each(v),
        "omega2" => cfg.omega2 = each(v),
        "mu" => cfg.mu = each(v),
        "beta_floor" => cfg.beta_floor = each(v),
        "alpha_floor" => cfg.alpha_floor = each(v),
        "kp" => cfg.kp = each(v),
        "kd" => cfg.kd = each(v),
        "k" => cfg.k = each(v),
        "filter_omega_n" => cfg.filter_omega_n = v[0],
        "tilt_limit" => cfg.tilt_limit = v[0],
        _ => {}
    }
}

/// The total-variation metric of rotors `u1` ... `u<m>`.
fn rotor_paths(m: usize) -> Vec<String> {
    (1..=m)
        .map(|k| format!("chattering.u{k}.total_variation_per_s"))
        .collect()
}

const ROTOR_TV_PATHS: [&str; 4] = [
    "chattering.u1.total_variation_per_s",
    "chattering.u2.total_variation_per_s",
    "chattering.u3.total_variation_per_s",
    "chattering.u4.total_variation_per_s",
];
const TIME_AT_LIMIT_PATH: &str = "time_at_limit";

fn base_error(path: &Path, text: &str, field: &str, message: String) -> Vec<ConfigError> {
    let (line, column) = SourceMap::new(text).locate(field);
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

/// The metrics of a run of the robot scenario `sc` (on the channels `names`) as
/// `metrics.json` writes them, from a trace of zeros: every path a tune file may name.
fn robot_schema(sc: &RobotScenario, names: &[String]) -> serde_json::Value {
    let ts = sc.control_period();
    let n = (sc.duration() / ts).round() as usize + 1;
    let d = names.len();
    let m = sc.run.plant().n_rotors();
    let mut trace = RobotTrace::with_capacity(names.to_vec(), m, n);
    trace.t = (0..n).map(|k| k as f64 * ts).collect();
    for v in [
        &mut trace.xi,
        &mut trace.xi_dot,
        &mut trace.reference,
        &mut trace.error,
        &mut trace.sliding,
        &mut trace.generalized_force,
    ] {
        *v = vec![0.0; n * d];
    }
    trace.beta = vec![1.0; n * d];
    trace.alpha = vec![1.0; n * d];
    trace.thrusts = vec![1.0; n * m];
    trace.torques = vec![1.0; n * (d - 6)];
    trace.saturated = vec![false; n];
    trace.payload = vec![0.0; n];
    let m = uam_sim::metrics::compute_robot(
        &trace,
        uam_sim::run::RunStatus::Completed,
        ts,
        &sc.metrics,
    );
    metric::to_value(&m)
}

/// The bases of a tune file, read.
struct LoadedBases {
    bases: Vec<Base>,
    /// The first base's document (its `[[controllers]]` as written).
    first_doc: Option<toml::Table>,
    /// The bases' texts (a campaign's fingerprint), for the tuning's fingerprint.
    fingerprint_text: String,
}

/// Reads every base: a campaign has `runs`, a scenario does not.
fn load_bases(
    path: &Path,
    text: &str,
    file: &TuneFile,
    dir: &Path,
) -> Result<LoadedBases, Vec<ConfigError>> {
    let mut out = LoadedBases {
        bases: Vec::new(),
        first_doc: None,
        fingerprint_text: String::new(),
    };
    for (bi, bp) in file.base.list().iter().enumerate() {
        let field = file.base.path("base", bi);
        let base_path = resolve_path(dir, bp);
        let base_text = read_text(&base_path).map_err(|e| {
            base_error(
                path,
                text,
                &field,
                format!("{}: {}", base_path.display(), e.problems[0].message),
            )
        })?;
        let is_campaign = toml::from_str::<toml::Table>(&base_text)
            .map(|t| t.contains_key("runs"))
            .unwrap_or(false);
        if names_robot(&base_text) {
            let s = RobotScenarioFile::from_text(&base_path, &base_text)?;
            out.fingerprint_text.push_str(&base_text);
            if bi == 0 {
                out.first_doc = toml::from_str(&base_text).ok();
            }
            out.bases.push(Base::Robot(Box::new(s)));
        } else if is_campaign {
            let c = CampaignPlan::load(&base_path)?;
            out.fingerprint_text.push_str(&c.fingerprint);
            if bi == 0 {
                out.first_doc = Some(c.base.clone());
            }
            out.bases.push(Base::Campaign(Box::new(c)));
        } else {
            let s = ScenarioFile::from_text(&base_path, &base_text)?;
            out.fingerprint_text.push_str(&base_text);
            if bi == 0 {
                out.first_doc = toml::from_str(&base_text).ok();
            }
            out.bases.push(Base::Scenario(Box::new(s)));
        }
        out.fingerprint_text.push('\u{0}');
    }
    Ok(out)
}

/// The tuned controller's index in every base; `None` (the problem in `errs`) when a base
/// does not have it.
fn find_controllers(
    file: &TuneFile,
    bases: &[Base],
    errs: &mut Vec<FieldError>,
) -> Option<Vec<usize>> {
    let mut controllers = Vec::new();
    for (bi, base) in bases.iter().enumerate() {
        let names = controllers_names(base);
        let found = match &file.controller {
            ControllerRef::Index(i) if bi == 0 => (*i < names.len()).then_some(*i),
            ControllerRef::Index(i) => {
                // Another base: the controller of the first base's name.
                let first = &controllers_names(&bases[0])[*i];
                names.iter().position(|m| m == first)
            }
            ControllerRef::Name(n) => names.iter().position(|m| m == n),
        };
        let Some(k) = found else {
            let shown = match &file.controller {
                ControllerRef::Index(i) => i.to_string(),
                ControllerRef::Name(n) => format!("{n:?}"),
            };
            errs.push(FieldError::new(
                "controller",
                shown,
                format!(
                    "is not a controller of {}; it has {} (by name, or index 0 to {})",
                    file.base.list()[bi].display(),
                    names
                        .iter()
                        .map(|n| format!("{n:?}"))
                        .collect::<Vec<_>>()
                        .join(", "),
                    names.len().saturating_sub(1)
                ),
            ));
            return None;
        };
        controllers.push(k);
    }
    Some(controllers)
}

/// The cases of a tuning and the base of each: a scenario base's own scenario (`own`: [P]'s
/// scenario or a robot's), a campaign base's first `cases` cases, case `i` drawn by `draw`
/// exactly as `uam campaign` draws its run `i` (one mechanism for [P]'s bases and a robot's;
/// cases the campaign finds invalid are left out, as it leaves them out).
pub(crate) fn tuning_cases<S: Clone>(
    file: &TuneFile,
    bases: &[Base],
    errs: &mut Vec<FieldError>,
    own: impl Fn(&Base) -> Option<&S>,
    draw: impl Fn(&CampaignPlan, usize) -> Result<S, InvalidCase>,
) -> (Vec<S>, Vec<usize>) {
    let mut cases = Vec::new();
    let mut case_base = Vec::new();
    let mut any_campaign = false;
    for (bi, base) in bases.iter().enumerate() {
        if let Base::Campaign(c) = base {
            any_campaign = true;
            campaign_cases(file, bi, c, &draw, &mut cases, &mut case_base, errs);
        } else if let Some(s) = own(base) {
            cases.push(s.clone());
            case_base.push(bi);
        }
    }
    if let (Some(n), false) = (file.cases, any_campaign) {
        errs.push(FieldError::new(
            "cases",
            n.to_string(),
            "is for a campaign base; a scenario base has one case",
        ));
    }
    (cases, case_base)
}

/// [P]'s tuning cases ([`tuning_cases`]): its scenario bases, its campaigns' cases.
fn paper_tuning_cases(
    file: &TuneFile,
    bases: &[Base],
    errs: &mut Vec<FieldError>,
) -> (Vec<Scenario>, Vec<usize>) {
    fn own(b: &Base) -> Option<&Scenario> {
        match b {
            Base::Scenario(s) => Some(s),
            _ => None,
        }
    }
    tuning_cases(file, bases, errs, own, |c, i| {
        c.case(i, &mut c.runner().case_rng(i)).map(|k| k.scenario)
    })
}

/// The first `cases` cases of the campaign base `bi`, appended.
fn campaign_cases<S>(
    file: &TuneFile,
    bi: usize,
    c: &CampaignPlan,
    draw: &impl Fn(&CampaignPlan, usize) -> Result<S, InvalidCase>,
    cases: &mut Vec<S>,
    case_base: &mut Vec<usize>,
    errs: &mut Vec<FieldError>,
) {
    let n = file.cases.unwrap_or(c.file.runs);
    if n > c.file.runs {
        errs.push(FieldError::new(
            "cases",
            n.to_string(),
            format!(
                "{} has only {} cases",
                file.base.list()[bi].display(),
                c.file.runs
            ),
        ));
        return;
    }
    let mut why = None;
    let before = cases.len();
    for i in 0..n {
        match draw(c, i) {
            Ok(case) => {
                cases.push(case);
                case_base.push(bi);
            }
            Err(e) => why = Some(e.reason),
        }
    }
    if cases.len() == before {
        errs.push(FieldError::new(
            file.base.path("base", bi),
            format!("{:?}", file.base.list()[bi]),
            format!(
                "no case of the campaign is a valid scenario ({})",
                why.unwrap_or_default()
            ),
        ));
    }
}

/// The free values, resolved against the base controller `start`.
fn free_values(
    file: &TuneFile,
    start: &ControllerConfig,
    channels: &[String],
    errs: &mut Vec<FieldError>,
) -> Vec<FreeValue> {
    let law = start.law.as_str();
    let mut free = Vec::new();
    for (i, f) in file.free.iter().enumerate() {
        let Some((shape, laws, integer)) = gain_info(&f.gain) else {
            continue; // reported by validate
        };
        if !laws.contains(&law) {
            errs.push(FieldError::new(
                format!("free[{i}].gain"),
                format!("{:?}", f.gain),
                format!(
                    "is not used by the controller {:?} (law = \"{law}\"); it is a gain of {}",
                    start.name,
                    laws.join(", ")
                ),
            ));
            continue;
        }
        if f.gain.ends_with("_floor")
            && start.adaptation != Some(uam_control::AdaptationKind::Shtessel)
        {
            errs.push(FieldError::new(
                format!("free[{i}].gain"),
                format!("{:?}", f.gain),
                "is only used with adaptation = \"shtessel\"",
            ));
            continue;
        }
        if !free_channels_exist(i, f, channels, errs) {
            continue;
        }
        free.push(free_value(i, f, shape, integer, start, channels, errs));
    }
    free
}

/// The free value `f` (`free[i]`): its channels, bounds and start.
/// Whether every channel of `free[i]` is one of the base's `channels`; each that is not is
/// an error naming the channels there are.
fn free_channels_exist(
    i: usize,
    f: &crate::file::Free,
    channels: &[String],
    errs: &mut Vec<FieldError>,
) -> bool {
    let Some(ch) = &f.channel else {
        return true;
    };
    let paper = channels.iter().map(String::as_str).eq(idx::NAMES);
    let mut ok = true;
    for (k, c) in ch.list().iter().enumerate() {
        if c.resolve_in(channels).is_some() {
            continue;
        }
        ok = false;
        let field = match ch {
            crate::file::Channels::One(_) => format!("free[{i}].channel"),
            crate::file::Channels::Many(_) => format!("free[{i}].channel[{k}]"),
        };
        let message = if paper {
            format!(
                "is not a channel: an index 0-7 or one of {}",
                idx::NAMES.join(", ")
            )
        } else {
            format!(
                "is not a channel of the robot: an index 0-{} or one of {}",
                channels.len() - 1,
                channels.join(", ")
            )
        };
        errs.push(FieldError::new(field, c.shown(), message));
    }
    ok
}

fn free_value(
    i: usize,
    f: &crate::file::Free,
    shape: GainShape,
    integer: bool,
    start_config: &ControllerConfig,
    names: &[String],
    errs: &mut Vec<FieldError>,
) -> FreeValue {
    let channels: Vec<usize> = match shape {
        GainShape::Scalar => Vec::new(),
        GainShape::PerChannel => f
            .channel
            .as_ref()
            .map(|c| {
                c.list()
                    .iter()
                    .filter_map(|c| c.resolve_in(names))
                    .collect()
            })
            .unwrap_or_default(),
    };
    let cur = current_on(start_config, &f.gain, names);
    let start = f
        .start
        .unwrap_or_else(|| cur[channels.first().copied().unwrap_or(0)]);
    let bounds = Bounded {
        low: f.low,
        high: f.high,
        scale: f.scale,
    };
    if f.start.is_none() && !bounds.contains(start) {
        errs.push(FieldError::new(
            format!("free[{i}].low"),
            format!("[{}, {}]", f.low, f.high),
            format!("must contain the base controller's value {start} (or give `start`)"),
        ));
    }
    FreeValue {
        gain: f.gain.clone(),
        names: channels.iter().map(|c| names[*c].clone()).collect(),
        channels,
        bounds,
        start,
        integer,
    }
}

/// The integrator of the tuning's runs, set on every case by `set` (which gives the run's
/// check of it), its misfit reported from the first case: one mechanism for [P]'s cases and a
/// robot's.
pub(crate) fn set_integrator<S>(
    file: &TuneFile,
    cases: &mut [S],
    errs: &mut Vec<FieldError>,
    set: impl Fn(&mut S, IntegratorKind) -> Result<(), InvalidRun>,
) {
    let Some(kind) = file.integrator else {
        return;
    };
    let mut first = None;
    for s in cases.iter_mut() {
        let check = set(s, kind);
        first.get_or_insert(check);
    }
    if let Some(Err(e)) = first {
        errs.push(FieldError::new(
            "integrator",
            format!("{kind:?}"),
            format!(
                "does not fit the base: {} = {} {}",
                e.field, e.value, e.rule
            ),
        ));
    }
}

/// The metric paths of the objective, the limits and the caps, checked against the
/// metrics of a run of `first` (the first case).
fn metric_paths(
    file: &TuneFile,
    schema: &serde_json::Value,
    rotor_paths: &[String],
    errs: &mut Vec<FieldError>,
) -> Vec<String> {
    let mut metric_paths: Vec<String> = Vec::new();
    let mut check = |field: String, m: &MetricRef, errs: &mut Vec<FieldError>| {
        for (k, p) in m.paths().iter().enumerate() {
            let f = match m {
                MetricRef::One(_) => field.clone(),
                MetricRef::Many(_) => format!("{field}[{k}]"),
            };
            match metric::check(schema, p) {
                Ok(()) => {
                    if !metric_paths.iter().any(|q| q == p) {
                        metric_paths.push(p.to_string());
                    }
                }
                Err(why) => errs.push(FieldError::new(
                    f,
                    format!("{p:?}"),
                    format!("is not a metric: {why}"),
                )),
            }
        }
    };
    for (i, t) in file.objective.iter().enumerate() {
        check(format!("objective[{i}].metric"), &t.metric, errs);
    }
    for (i, l) in file.constraints.limit.iter().enumerate() {
        check(format!("constraints.limit[{i}].metric"), &l.metric, errs);
    }
    for p in rotor_paths
        .iter()
        .map(String::as_str)
        .chain([TIME_AT_LIMIT_PATH])
    {
        check("constraints".into(), &MetricRef::One(p.to_string()), errs);
    }
    metric_paths
}

/// The `[validation]` campaign (its seed and runs set), its fingerprint appended to
/// `fingerprint_text`.
fn validation_campaign(
    file: &TuneFile,
    dir: &Path,
    bases: &[Base],
    fingerprint_text: &mut String,
    errs: &mut Vec<FieldError>,
) -> Result<Option<CampaignPlan>, Vec<ConfigError>> {
    let Some(v) = &file.validation else {
        return Ok(None);
    };
    let Some(mut c) = validation_source(v, dir, bases, errs)? else {
        return Ok(None);
    };
    let first = bases.first().and_then(robot_cases::base_robot);
    let theirs = robot_cases::campaign_robot(&c);
    if let Some(why) = robot_cases::other_robot(first.as_ref(), theirs.as_ref(), "the campaign") {
        let field = if v.campaign.is_some() {
            "validation.campaign"
        } else {
            "validation"
        };
        let shown = v
            .campaign
            .as_ref()
            .map_or("(the first campaign base)".to_string(), |p| {
                format!("{p:?}")
            });
        errs.push(FieldError::new(field, shown, why));
        return Ok(None);
    }
    for b in bases {
        let Base::Campaign(b) = b else { continue };
        if b.fingerprint == c.fingerprint && v.seed == b.file.seed {
            errs.push(FieldError::new(
                "validation.seed",
                v.seed.to_string(),
                "is the seed of the tuning's cases: held-out cases need another seed",
            ));
        }
    }
    fingerprint_text.push('\u{0}');
    fingerprint_text.push_str(&c.fingerprint);
    c.file.seed = v.seed;
    c.file.runs = v.runs;
    Ok(Some(c))
}

/// The campaign the validation draws its cases from: its own file, or the first campaign
/// base.
fn validation_source(
    v: &crate::file::ValidationConfig,
    dir: &Path,
    bases: &[Base],
    errs: &mut Vec<FieldError>,
) -> Result<Option<CampaignPlan>, Vec<ConfigError>> {
    if let Some(p) = &v.campaign {
        let full = resolve_path(dir, p);
        if let Err(e) = read_text(&full) {
            errs.push(FieldError::new(
                "validation.campaign",
                format!("{p:?}"),
                format!("{}: {}", full.display(), e.problems[0].message),
            ));
            return Ok(None);
        }
        return CampaignPlan::load(&full).map(Some);
    }
    match bases.iter().find(|b| matches!(b, Base::Campaign(_))) {
        Some(Base::Campaign(c)) => Ok(Some((**c).clone())),
        _ => {
            errs.push(FieldError::new(
                "validation",
                "(no campaign)",
                "needs `campaign`: no base is a campaign, whose distributions would give the cases",
            ));
            Ok(None)
        }
    }
}

/// The starting gains must make a valid controller: the problem if they do not.
fn start_values_check(t: &Tuning) -> Vec<FieldError> {
    let cfg = t.config(&t.start_values());
    let bad = t.validate_config(&cfg);
    if bad.is_empty() {
        return Vec::new();
    }
    let list: Vec<String> = bad.iter().map(|e| e.to_string()).collect();
    vec![FieldError::new(
        "free",
        "(the start values)",
        format!("give an invalid controller: {}", list.join("; ")),
    )]
}

impl Tuning {
    /// Reads and checks a tune file, its base and its validation campaign: every problem
    /// with its file, line, column, field, value and rule.
    pub fn load(path: &Path) -> Result<Tuning, Vec<ConfigError>> {
        let text = read_text(path).map_err(|e| vec![e])?;
        Tuning::from_text(path, &text)
    }

    /// Reads and checks the tune file `text` as if it were the file `path` (its bases are
    /// found relative to `path`'s folder; errors name `path`).
    pub fn from_text(path: &Path, text: &str) -> Result<Tuning, Vec<ConfigError>> {
        let file: TuneFile = parse_toml(path, text, TuneFile::validate).map_err(|e| vec![e])?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let map = SourceMap::new(text);
        let located = |errs: Vec<FieldError>| {
            vec![ConfigError {
                file: path.to_path_buf(),
                problems: map.problems(&errs),
            }]
        };
        let loaded = load_bases(path, text, &file, dir)?;
        if loaded.bases.iter().any(robot_cases::is_robot) {
            let mut loaded = loaded;
            let mut errs = Vec::new();
            let validation = validation_campaign(
                &file,
                dir,
                &loaded.bases,
                &mut loaded.fingerprint_text,
                &mut errs,
            )?;
            return Tuning::from_robot(path, text, file, loaded, validation, errs).map_err(located);
        }
        let mut fingerprint_text = loaded.fingerprint_text;
        let bases = loaded.bases;
        let mut errs = Vec::new();
        let Some(controllers) = find_controllers(&file, &bases, &mut errs) else {
            return Err(located(errs));
        };
        let (mut cases, case_base) = paper_tuning_cases(&file, &bases, &mut errs);
        if cases.is_empty() {
            return Err(located(errs));
        }
        let start_config = cases[0].controllers[controllers[case_base[0]]]
            .config
            .clone();
        let start_nominal_params = loaded
            .first_doc
            .as_ref()
            .and_then(|doc| nominal_params_key(doc, controllers[0]));
        let channels: Vec<String> = idx::NAMES.iter().map(|n| n.to_string()).collect();
        let free = free_values(&file, &start_config, &channels, &mut errs);
        set_integrator(&file, &mut cases, &mut errs, |s, kind| {
            s.run = s.run.clone().integrator(kind);
            s.run.check()
        });
        let rotor_paths: Vec<String> = ROTOR_TV_PATHS.iter().map(|p| p.to_string()).collect();
        let schema = metric::schema(&cases[0]);
        let metric_paths = metric_paths(&file, &schema, &rotor_paths, &mut errs);
        let validation = validation_campaign(&file, dir, &bases, &mut fingerprint_text, &mut errs)?;
        if !errs.is_empty() {
            return Err(located(errs));
        }
        let fingerprint = format!(
            "{:016x}",
            fnv1a(format!("{text}\u{0}{fingerprint_text}").as_bytes())
        );
        let t = Tuning {
            file,
            path: path.to_path_buf(),
            fingerprint,
            bases,
            cases,
            robot_cases: Vec::new(),
            channels,
            rotor_paths,
            case_base,
            controllers,
            start_config,
            start_nominal_params,
            free,
            metric_paths,
            validation,
        };
        let bad = start_values_check(&t);
        if !bad.is_empty() {
            return Err(located(bad));
        }
        Ok(t)
    }

    /// A tune file whose bases are of a robot file's robot (robot scenarios, campaigns on
    /// that robot): the free values by the robot's channel names, the metrics of the robot's
    /// runs (`compute_robot`'s names), the cases as [`crate::robot_cases`] draws them.
    fn from_robot(
        path: &Path,
        text: &str,
        file: TuneFile,
        loaded: LoadedBases,
        validation: Option<CampaignPlan>,
        mut errs: Vec<FieldError>,
    ) -> Result<Tuning, Vec<FieldError>> {
        robot_cases::check_one_robot(&file, &loaded.bases, &mut errs);
        if !errs.is_empty() {
            return Err(errs);
        }
        let Some(controllers) = find_controllers(&file, &loaded.bases, &mut errs) else {
            return Err(errs);
        };
        let (mut cases, case_base) =
            robot_cases::robot_tuning_cases(&file, &loaded.bases, &mut errs);
        if cases.is_empty() {
            return Err(errs);
        }
        let tuned = &cases[0].controllers[controllers[case_base[0]]];
        let start_config = tuned.config.clone();
        let channels = channel_names(&tuned.nominal);
        let free = free_values(&file, &start_config, &channels, &mut errs);
        robot_cases::set_robot_integrator(&file, &mut cases, &mut errs);
        let rotor_paths = rotor_paths(cases[0].run.plant().n_rotors());
        let schema = robot_schema(&cases[0], &channels);
        let metric_paths = metric_paths(&file, &schema, &rotor_paths, &mut errs);
        if !errs.is_empty() {
            return Err(errs);
        }
        let start_nominal_params = loaded
            .first_doc
            .as_ref()
            .and_then(|doc| nominal_params_key(doc, controllers[0]));
        let fingerprint = format!(
            "{:016x}",
            fnv1a(format!("{text}\u{0}{}", loaded.fingerprint_text).as_bytes())
        );
        let t = Tuning {
            file,
            path: path.to_path_buf(),
            fingerprint,
            bases: loaded.bases,
            cases: Vec::new(),
            robot_cases: cases,
            channels,
            rotor_paths,
            case_base,
            controllers,
            start_config,
            start_nominal_params,
            free,
            metric_paths,
            validation,
        };
        let bad = start_values_check(&t);
        if !bad.is_empty() {
            return Err(bad);
        }
        Ok(t)
    }

    /// Duration of the first case (s).
    pub fn case_duration(&self) -> f64 {
        self.cases.first().map_or_else(
            || self.robot_cases.first().map_or(0.0, |c| c.duration()),
            |c| c.duration(),
        )
    }

    /// Number of cases each candidate runs.
    pub fn n_cases(&self) -> usize {
        self.cases.len() + self.robot_cases.len()
    }

    /// The broken rules of `cfg` on the tuned controller's channels.
    pub fn validate_config(&self, cfg: &ControllerConfig) -> Vec<FieldError> {
        if self.robot_cases.is_empty() {
            cfg.validate()
        } else {
            cfg.validate_for(&self.channels)
        }
    }

    /// The starting values of the free values.
    pub fn start_values(&self) -> Vec<f64> {
        self.free.iter().map(|f| f.start).collect()
    }

    /// The optimizer's starting coordinates.
    pub fn start_coordinates(&self) -> Vec<f64> {
        self.free
            .iter()
            .map(|f| f.bounds.coordinate(f.start))
            .collect()
    }

    /// The free values at optimizer coordinates `u`.
    pub fn values(&self, u: &[f64]) -> Vec<f64> {
        self.free.iter().zip(u).map(|(f, u)| f.value(*u)).collect()
    }

    /// `values` rounded as `best.toml` writes them (4 significant digits; odd integers for
    /// `p`, `q`), kept within the bounds.
    pub fn rounded(&self, values: &[f64]) -> Vec<f64> {
        self.free
            .iter()
            .zip(values)
            .map(|(f, v)| {
                if f.integer {
                    odd(*v)
                } else {
                    round4(*v).clamp(f.bounds.low, f.bounds.high)
                }
            })
            .collect()
    }

    /// The tuned controller's configuration with the free values `values` (in order) laid
    /// over the base controller's.
    pub fn config(&self, values: &[f64]) -> ControllerConfig {
        let mut cfg = self.start_config.clone();
        for (f, v) in self.free.iter().zip(values) {
            let mut cur = current_on(&cfg, &f.gain, &self.channels);
            if f.channels.is_empty() {
                cur[0] = *v;
            } else {
                for c in &f.channels {
                    cur[*c] = *v;
                }
            }
            set_on(&mut cfg, &f.gain, cur, &self.channels);
        }
        cfg
    }

    /// Case `k` with the controller `cfg` in place of the base's, and that controller's index.
    fn case_with(&self, cfg: &ControllerConfig, k: usize) -> (Scenario, usize) {
        let mut sc = self.cases[k].clone();
        let ci = self.controllers[self.case_base[k]];
        sc.controllers[ci].config = cfg.clone();
        (sc, ci)
    }

    /// The outcome of a run of case `sc` (at the tuning's integrator).
    fn outcome(&self, sc: &Scenario, run: Result<ControllerRun, RunError>) -> CaseOutcome {
        self.outcome_of(
            sc.duration(),
            run.as_ref()
                .map(|r| (&r.metrics, r.result.status.is_completed())),
        )
    }

    /// The outcome of a run of `duration` (s): its metrics and whether it completed.
    fn outcome_of(&self, duration: f64, run: Result<(&Metrics, bool), &RunError>) -> CaseOutcome {
        let Ok((metrics, completed)) = run else {
            // Settings the controller refuses were caught before; count it as a failure.
            return CaseOutcome {
                completed: false,
                reached: 0.0,
                duration,
                values: vec![f64::NAN; self.metric_paths.len()],
            };
        };
        let v = metric::to_value(metrics);
        CaseOutcome {
            completed,
            reached: metrics.duration,
            duration,
            values: self
                .metric_paths
                .iter()
                .map(|p| {
                    if completed {
                        metric::number(&v, p)
                    } else {
                        f64::NAN
                    }
                })
                .collect(),
        }
    }

    /// Runs every candidate (free values) on every case, in parallel over the pairs on the
    /// current rayon pool; the measurements come in the candidates' order.
    pub fn measure_all(&self, candidates: &[Vec<f64>]) -> Vec<Measurement> {
        let configs: Vec<ControllerConfig> = candidates.iter().map(|v| self.config(v)).collect();
        self.measure_configs(&configs)
    }

    /// Runs every configuration on every case (see [`Tuning::measure_all`]); a
    /// configuration that breaks a rule of the controller is [`Measurement::Invalid`].
    pub fn measure_configs(&self, configs: &[ControllerConfig]) -> Vec<Measurement> {
        let checked: Vec<Result<&ControllerConfig, String>> = configs
            .iter()
            .map(|cfg| {
                let bad = self.validate_config(cfg);
                if bad.is_empty() {
                    Ok(cfg)
                } else {
                    Err(bad
                        .iter()
                        .map(|e| e.to_string())
                        .collect::<Vec<_>>()
                        .join("; "))
                }
            })
            .collect();
        let n = self.n_cases();
        let jobs: Vec<(&ControllerConfig, usize)> = checked
            .iter()
            .filter_map(|c| c.as_ref().ok())
            .flat_map(|cfg| (0..n).map(move |k| (*cfg, k)))
            .collect();
        let outcomes = if self.robot_cases.is_empty() {
            self.paper_outcomes(&jobs)
        } else {
            self.robot_outcomes(&jobs)
        };
        let mut it = outcomes.into_iter();
        checked
            .into_iter()
            .map(|c| match c {
                Err(why) => Measurement::Invalid(why),
                Ok(_) => Measurement::Ran(it.by_ref().take(n).collect()),
            })
            .collect()
    }

    /// The outcomes of the jobs (configuration, case) on \[P\]'s robot.
    fn paper_outcomes(&self, jobs: &[(&ControllerConfig, usize)]) -> Vec<CaseOutcome> {
        // Flown as a campaign's runs are: in parallel, in lockstep groups (the same results).
        let cases: Vec<(Scenario, usize)> = jobs
            .par_iter()
            .map(|&(cfg, k)| self.case_with(cfg, k))
            .collect();
        let runs: Vec<(&Scenario, usize)> = cases.iter().map(|(sc, ci)| (sc, *ci)).collect();
        // Each run reduced to its outcome as its group ends: the traces do not pile up.
        Scenario::run_controllers_with(&runs, |i, run| self.outcome(&cases[i].0, run))
    }

    /// The outcomes of the jobs (configuration, case) on a robot scenario, in parallel.
    fn robot_outcomes(&self, jobs: &[(&ControllerConfig, usize)]) -> Vec<CaseOutcome> {
        jobs.par_iter()
            .map(|&(cfg, k)| {
                let mut sc = self.robot_cases[k].clone();
                let ci = self.controllers[self.case_base[k]];
                sc.controllers[ci].config = cfg.clone();
                let run = sc.run_controller(ci, build_robot_controller);
                self.outcome_of(
                    sc.duration(),
                    run.as_ref()
                        .map(|r| (&r.metrics, r.result.status.is_completed())),
                )
            })
            .collect()
    }

    /// The base controller's gains on every case: the reference of the caps given as
    /// `max_factor`.
    pub fn measure_base(&self) -> Measurement {
        self.measure_configs(std::slice::from_ref(&self.start_config))
            .remove(0)
    }

    /// Runs one candidate on every case.
    pub fn measure(&self, values: &[f64]) -> Measurement {
        self.measure_all(&[values.to_vec()]).remove(0)
    }

    /// The scoring of stage `stage` (0: the file's; then the trade-off's weights).
    pub fn scoring(&self, stage: usize) -> Scoring {
        let mut weights: Vec<f64> = self.file.objective.iter().map(|t| t.weight).collect();
        let mut without = Vec::new();
        if stage > 0 {
            if let Some(t) = &self.file.tradeoff {
                weights[t.term] = t.weights[stage - 1];
                without = t.without.clone();
            }
        }
        Scoring { weights, without }
    }

    /// Number of stages: 1, plus the trade-off's weights.
    pub fn stages(&self) -> usize {
        1 + self.file.tradeoff.as_ref().map_or(0, |t| t.weights.len())
    }

    fn path_index(&self, p: &str) -> usize {
        self.metric_paths
            .iter()
            .position(|q| q == p)
            .expect("every path was registered at load")
    }

    /// Per case, the combined value of a metric.
    fn per_case(
        &self,
        cases: &[CaseOutcome],
        m: &MetricRef,
        how: Combine,
        on: &Option<OneOrMany<usize>>,
    ) -> Vec<f64> {
        let ix: Vec<usize> = m.paths().iter().map(|p| self.path_index(p)).collect();
        let sel = |k: usize| {
            on.as_ref()
                .is_none_or(|o| o.list().contains(&&self.case_base[k]))
        };
        cases
            .iter()
            .enumerate()
            .filter(|(k, _)| sel(*k))
            .map(|(_, c)| {
                let v: Vec<f64> = ix.iter().map(|i| c.values[*i]).collect();
                combine(how, &v)
            })
            .collect()
    }

    fn rotor_tv(&self, cases: &[CaseOutcome], cap: Option<&Cap>) -> f64 {
        let m = MetricRef::Many(self.rotor_paths.clone());
        let (how, on) = cap.map_or((Aggregate::Max, None), |c| (c.aggregate, c.on.clone()));
        aggregate(how, &self.per_case(cases, &m, Combine::Sum, &on))
    }

    fn time_at_limit(&self, cases: &[CaseOutcome], cap: Option<&Cap>) -> f64 {
        let m = MetricRef::One(TIME_AT_LIMIT_PATH.into());
        let (how, on) = cap.map_or((Aggregate::Max, None), |c| (c.aggregate, c.on.clone()));
        aggregate(how, &self.per_case(cases, &m, Combine::Sum, &on))
    }

    /// Scores the measurement `m` of the controller `cfg`. `reference` is the starting
    /// gains' measurement (for the caps given as `max_factor`).
    pub fn score(
        &self,
        cfg: &ControllerConfig,
        m: &Measurement,
        reference: &Measurement,
        scoring: &Scoring,
    ) -> Score {
        let c = &self.file.constraints;
        let cases = match m {
            Measurement::Invalid(why) => return self.invalid_score(why),
            Measurement::Ran(cases) => cases,
        };
        let ref_cases: &[CaseOutcome] = match reference {
            Measurement::Ran(r) => r,
            Measurement::Invalid(_) => &[],
        };
        let mut total = 0.0;
        let terms: Vec<f64> = self
            .file
            .objective
            .iter()
            .map(|t| {
                aggregate(
                    t.aggregate,
                    &self.per_case(cases, &t.metric, t.combine, &t.on),
                )
            })
            .collect();
        for (v, w) in terms.iter().zip(&scoring.weights) {
            // No completed case: the divergence penalty speaks alone.
            if v.is_finite() && *w != 0.0 {
                total += w * v;
            }
        }
        let mut penalties = Vec::new();
        let diverged = cases.iter().filter(|c| !c.completed).count();
        let pd = divergence_penalty(cases, c.diverged);
        if diverged > 0 {
            penalties.push(("diverged".to_string(), pd));
        }
        let (rotor_tv, time_at_limit) =
            self.cap_penalties(cases, ref_cases, scoring, &mut penalties);
        let limits = self.limit_penalties(cases, ref_cases, &mut penalties);
        let used = |name: &str| !scoring.without.iter().any(|w| w == name);
        if let (Some(a), true) = (&c.admissibility, used("admissibility")) {
            let p = a.penalty * admissibility_shortfall(cfg, a);
            if p > 0.0 {
                penalties.push(("admissibility".into(), p));
            }
        }
        total += penalties.iter().map(|(_, p)| p).sum::<f64>();
        Score {
            total,
            terms,
            limits,
            rotor_tv,
            time_at_limit,
            penalties,
            diverged,
            cases: self.n_cases(),
            invalid: None,
        }
    }

    /// The score of a configuration that breaks a rule of the controller: worse than any
    /// candidate that runs (every case diverging at once).
    fn invalid_score(&self, why: &str) -> Score {
        let c = &self.file.constraints;
        Score {
            total: 2.0 * c.diverged.max(1.0) * 10.0,
            terms: vec![f64::NAN; self.file.objective.len()],
            limits: vec![f64::NAN; c.limit.len()],
            rotor_tv: f64::NAN,
            time_at_limit: f64::NAN,
            penalties: vec![("invalid".into(), 2.0 * c.diverged.max(1.0) * 10.0)],
            diverged: 0,
            cases: self.n_cases(),
            invalid: Some(why.to_string()),
        }
    }

    /// The caps on the rotors' activity and the time at the limits: their values, and
    /// their penalties appended (unless the scoring drops them).
    fn cap_penalties(
        &self,
        cases: &[CaseOutcome],
        ref_cases: &[CaseOutcome],
        scoring: &Scoring,
        penalties: &mut Vec<(String, f64)>,
    ) -> (f64, f64) {
        let c = &self.file.constraints;
        let used = |name: &str| !scoring.without.iter().any(|w| w == name);
        let rotor_tv = self.rotor_tv(cases, c.rotor_tv.as_ref());
        if let (Some(k), true) = (&c.rotor_tv, used("rotor_tv")) {
            let capv = cap_value(self.rotor_tv(ref_cases, Some(k)), k.max, k.max_factor);
            let p = cap_penalty(rotor_tv, capv, k.penalty);
            if p > 0.0 {
                penalties.push(("rotor_tv".into(), p));
            }
        }
        let time_at_limit = self.time_at_limit(cases, c.time_at_limit.as_ref());
        if let (Some(k), true) = (&c.time_at_limit, used("time_at_limit")) {
            let capv = cap_value(self.time_at_limit(ref_cases, Some(k)), k.max, k.max_factor);
            let p = cap_penalty(time_at_limit, capv, k.penalty);
            if p > 0.0 {
                penalties.push(("time_at_limit".into(), p));
            }
        }
        (rotor_tv, time_at_limit)
    }

    /// The limits' values, and their penalties appended.
    fn limit_penalties(
        &self,
        cases: &[CaseOutcome],
        ref_cases: &[CaseOutcome],
        penalties: &mut Vec<(String, f64)>,
    ) -> Vec<f64> {
        let mut limits = Vec::new();
        for (i, l) in self.file.constraints.limit.iter().enumerate() {
            let v = aggregate(
                l.aggregate,
                &self.per_case(cases, &l.metric, l.combine, &l.on),
            );
            let r = aggregate(
                l.aggregate,
                &self.per_case(ref_cases, &l.metric, l.combine, &l.on),
            );
            let p = cap_penalty(v, cap_value(r, l.max, l.max_factor), l.penalty);
            if p > 0.0 {
                penalties.push((format!("limit[{i}]"), p));
            }
            limits.push(v);
        }
        limits
    }
}

/// A cap: `max`, or `factor` (default 1) times the starting gains' value.
fn cap_value(value_ref: f64, max: Option<f64>, factor: Option<f64>) -> f64 {
    max.unwrap_or_else(|| factor.unwrap_or(1.0) * value_ref)
}

/// Sum over the channels of the relative shortfall of `alpha_i` below the smallest value
/// \[P\] eq. (17) admits, `max(0, 1 - alpha_i / alpha_min_i)` (1 when no `alpha` is admitted),
/// for the configuration's initial gains: the check of `uam gains check`.
pub fn admissibility_shortfall(
    cfg: &ControllerConfig,
    a: &crate::file::AdmissibilityPenalty,
) -> f64 {
    let (Some(sigma), Some(k_m)) = (a.sigma.values(), a.k_m.values()) else {
        return 0.0; // refused by validate
    };
    let g = cfg.gain_set();
    g.admissibility(&Vector8::from(sigma), &Vector8::from(k_m))
        .iter()
        .zip(g.twisting.alpha.iter())
        .map(|(adm, alpha)| {
            if adm.admissible {
                0.0
            } else if adm.alpha_min.is_finite() && adm.alpha_min > 0.0 {
                (1.0 - alpha / adm.alpha_min).clamp(0.0, 1.0)
            } else {
                1.0
            }
        })
        .sum()
}

/// Tolerance of the optimizer's convergence in scaled coordinates: below it, candidates
/// differ by less than a millionth of each free value's range.
pub const TOL_X: f64 = 1e-6;

impl Tuning {
    /// The optimizer's budget per stage.
    pub fn budget(&self) -> Budget {
        Budget {
            generations: self.file.budget.generations,
            evaluations: self.file.budget.evaluations,
        }
    }

    /// The optimizer's settings.
    pub fn settings(&self) -> Settings {
        Settings {
            population: self.file.budget.population,
            sigma0: self.file.budget.sigma0,
            seed: self.file.budget.seed,
        }
    }

    /// Checks that a checkpoint belongs to this tuning.
    pub fn check_checkpoint(&self, c: &Checkpoint) -> Result<(), String> {
        if c.fingerprint != self.fingerprint {
            return Err(format!(
                "the checkpoint was written by another tuning (fingerprint {}, this tune file and \
                 its base give {}): run without --resume to start again",
                c.fingerprint, self.fingerprint
            ));
        }
        if c.stage >= self.stages() || c.optimizer.dim != self.free.len() {
            return Err(format!(
                "the checkpoint does not fit this tuning (stage {}, {} free values)",
                c.stage, c.optimizer.dim
            ));
        }
        Ok(())
    }

    /// Runs the tuning, every stage, from the start or from `resume`, on a [`Tuner`]. After
    /// every generation `after` gets the checkpoint to save and the progress; it returns
    /// `false` to stop (the result is then `None`). `tick` is called after each evaluation.
    /// Evaluations run on the current rayon pool; the result does not depend on its size.
    pub fn run<A>(
        &self,
        resume: Option<Checkpoint>,
        tick: &(dyn Fn() + Sync),
        mut after: A,
    ) -> Result<Option<Outcome>, String>
    where
        A: FnMut(&Checkpoint, &Progress) -> bool,
    {
        let mut tuner = Tuner::new(self, resume)?;
        while let Some(g) = tuner.step(tick)? {
            let progress = Progress {
                stage: g.stage,
                stages: g.stages,
                stats: &g.stats,
                budget: g.budget,
                lambda: g.lambda,
            };
            if !after(&g.checkpoint, &progress) {
                return Ok(None);
            }
        }
        Ok(tuner.outcome())
    }

    /// The tuned controller of free values `values` (rounded as `best.toml` writes them),
    /// named after the base controller with ` tuned`.
    pub fn tuned_config(&self, values: &[f64]) -> ControllerConfig {
        let mut cfg = self.config(&self.rounded(values));
        cfg.name = format!("{} tuned", self.start_config.name);
        cfg
    }

    /// Runs the base's gains and `tuned` side by side: on each scenario base at its own
    /// integrator, and on the validation cases (or, without `[validation]`, on the tuning
    /// cases of the first campaign base). `tick` is called after each run.
    pub fn compare(&self, tuned: &ControllerConfig, tick: &(dyn Fn() + Sync)) -> Comparison {
        let pair = vec![self.start_config.clone(), tuned.clone()];
        let scenarios = self
            .bases
            .iter()
            .enumerate()
            .filter_map(|(bi, b)| match b {
                Base::Scenario(s) => Some((bi, s)),
                Base::Campaign(_) | Base::Robot(_) => None,
            })
            .map(|(bi, s)| {
                let mut sc = (**s).clone();
                let nominal = sc.controllers[self.controllers[bi]].nominal.clone();
                sc.controllers = pair
                    .iter()
                    .map(|config| ScenarioController {
                        config: config.clone(),
                        nominal: nominal.clone(),
                    })
                    .collect();
                sc.expect_diverged.clear();
                let runs: Vec<ControllerRun> = (0..2)
                    .into_par_iter()
                    .filter_map(|i| {
                        let r = sc.run_controller(i).ok();
                        tick();
                        r
                    })
                    .collect();
                (sc, runs)
            })
            .collect();
        let robots = self.compare_robots(&pair, tick);
        let (campaign, held_out) = self.comparison_campaign();
        let campaign = campaign.and_then(|mut c| {
            let v = toml::Value::try_from(&pair).ok()?;
            c.base.insert("controllers".into(), v);
            c.controllers = pair.iter().map(|p| p.name.clone()).collect();
            let records = c.run_cases(0..c.file.runs, tick);
            Some((c, records))
        });
        Comparison {
            scenarios,
            robots,
            campaign,
            held_out,
        }
    }

    /// The robot scenario bases at their own integrator, flown with the pair of controllers.
    fn compare_robots(
        &self,
        pair: &[ControllerConfig],
        tick: &(dyn Fn() + Sync),
    ) -> Vec<(RobotScenario, Vec<RobotControllerRun>)> {
        self.bases
            .iter()
            .enumerate()
            .filter_map(|(bi, b)| match b {
                Base::Robot(s) => Some((bi, s)),
                _ => None,
            })
            .map(|(bi, s)| {
                let mut sc = (**s).clone();
                let nominal = sc.controllers[self.controllers[bi]].nominal.clone();
                sc.controllers = pair
                    .iter()
                    .map(|config| RobotScenarioController {
                        config: config.clone(),
                        nominal: nominal.clone(),
                    })
                    .collect();
                sc.expect_diverged.clear();
                let runs: Vec<RobotControllerRun> = (0..2)
                    .into_par_iter()
                    .filter_map(|i| {
                        let r = sc.run_controller(i, build_robot_controller).ok();
                        tick();
                        r
                    })
                    .collect();
                (sc, runs)
            })
            .collect()
    }

    /// The campaign of the comparison and whether its cases are held out.
    fn comparison_campaign(&self) -> (Option<CampaignPlan>, bool) {
        if let Some(v) = &self.validation {
            return (Some(v.clone()), true);
        }
        let first = self.bases.iter().find_map(|b| match b {
            Base::Campaign(c) => Some(c),
            Base::Scenario(_) | Base::Robot(_) => None,
        });
        match first {
            Some(c) => {
                let mut c = (**c).clone();
                c.file.runs = self.file.cases.unwrap_or(c.file.runs).min(c.file.runs);
                (Some(c), false)
            }
            None => (None, false),
        }
    }

    /// Number of runs [`Tuning::compare`] makes.
    pub fn comparison_runs(&self) -> usize {
        let s = self
            .bases
            .iter()
            .filter(|b| matches!(b, Base::Scenario(_) | Base::Robot(_)))
            .count()
            * 2;
        s + self.comparison_campaign().0.map_or(0, |c| c.file.runs * 2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use uam_control::LawKind;

    #[test]
    fn rounding_keeps_four_digits_and_odd_integers() {
        assert_eq!(round4(1234.5678), 1235.0);
        assert_eq!(round4(0.000123456), 0.0001235);
        assert_eq!(round4(-2.51828), -2.518);
        assert_eq!(round4(0.0), 0.0);
        assert_eq!(odd(8.2), 9.0);
        assert_eq!(odd(7.9), 7.0);
        assert_eq!(odd(-3.0), 1.0);
    }

    #[test]
    fn admissibility_shortfall_is_eq_17_per_channel() {
        let cfg = ControllerConfig::new("N", LawKind::Ntstw);
        let a = crate::file::AdmissibilityPenalty {
            sigma: PerChannel::All(0.1),
            k_m: PerChannel::All(1.0),
            penalty: 1.0,
        };
        // [P]'s swapped gains: alpha_x = 0.1 against (0.6 + 4 (0.1 / 2)^2) / 2 = 0.305, as
        // `uam gains check` reports; the shortfalls summed over the failing channels.
        let g = cfg.gain_set();
        let adm = g.admissibility(&Vector8::from_element(0.1), &Vector8::from_element(1.0));
        let expected: f64 = (0..8)
            .filter(|i| !adm[*i].admissible)
            .map(|i| 1.0 - g.twisting.alpha[i] / adm[i].alpha_min)
            .sum();
        let s = admissibility_shortfall(&cfg, &a);
        assert!(s > 0.0 && (s - expected).abs() < 1e-12, "{s} vs {expected}");
        assert!((1.0 - 0.1 / 0.305) < s);
        // Large enough alphas: admissible, no shortfall.
        let mut ok = cfg.clone();
        ok.alpha = Some(PerChannel::All(10.0));
        assert_eq!(admissibility_shortfall(&ok, &a), 0.0);
    }

    #[test]
    fn the_tuned_controllers_nominal_file_is_read_as_written() {
        let doc: toml::Table = toml::from_str(
            "name = \"s\"\n[[controllers]]\nname = \"A\"\nlaw = \"pd\"\n\
             [[controllers]]\nname = \"B\"\nnominal_params = \"../params/n.toml\"\nlaw = \"pd\"\n",
        )
        .unwrap();
        assert_eq!(nominal_params_key(&doc, 0), None);
        assert_eq!(
            nominal_params_key(&doc, 1),
            Some(PathBuf::from("../params/n.toml"))
        );
        assert_eq!(nominal_params_key(&doc, 2), None);
    }
}
