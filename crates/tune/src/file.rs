//! The tune file: what to tune, against what, how to score it, and the budget.
//!
//! ```toml
//! name = "hover-pd"                      # output folder
//! description = "..."
//! base = "../scenarios/paper-payload.toml"   # a scenario (its run is the case), a campaign
//!                                        # (its cases), or a list of them (all their cases),
//!                                        # all of [P]'s robot or all of one robot file's
//! controller = "ANTSTW"                  # by name, or index (0-based) in the (first) base
//! cases = 8                              # campaign bases: their first 8 cases (default: all)
//! integrator = { kind = "rk4", step = 0.001 }  # for the tuning's runs (default: the base's)
//!
//! [[free]]                               # one value, bounded, on a log or linear scale
//! gain = "beta"                          # w p q alpha beta delta1 delta2 omega1 omega2 mu
//! channel = ["eta1"]                     # beta_floor alpha_floor kp kd k (per channel, by
//! low = 1.0                              # index or name x ... eta2; a list sets them all
//! high = 100.0                           # to one value) or filter_omega_n, tilt_limit
//! scale = "log"                          # "log" (default) | "linear"
//! start = 4.0                            # default: the base controller's value
//!
//! [[objective]]                          # sum of weight * aggregate over the cases
//! metric = ["windows.payload.eta1.rmse", "windows.payload.eta2.rmse"]  # paths in metrics.json
//! combine = "rms"                        # of the listed paths, per case: sum | rms | max | mean
//! aggregate = "mean"                     # over the cases: mean | median | p95 | max
//! weight = 1.0
//! on = 0                                 # only the cases of base 0 (default: every case)
//!
//! [constraints]                          # penalties added to the objective
//! diverged = 1000.0                      # per diverged case (scaled by the time it had left)
//! rotor_tv = { max_factor = 1.5, penalty = 100.0 }   # or max = 15.0 (N/s)
//! time_at_limit = { max = 0.0, penalty = 10.0 }       # s
//! admissibility = { sigma = 0.5, k_m = 1.0, penalty = 100.0 }  # [P] eq. (17)
//! [[constraints.limit]]                  # any metric, capped
//! metric = "windows.transition.position.max_abs"
//! max_factor = 1.1
//!
//! [budget]
//! generations = 40                       # and/or evaluations = 500
//! population = 12                        # default 4 + floor(3 ln n)
//! seed = 1
//! sigma0 = 0.2                           # initial step, as a fraction of each scaled range
//!
//! [validation]                           # held-out cases: a campaign's distributions
//! campaign = "../campaigns/paper-robustness.toml"  # default: the base, if a campaign
//! runs = 100
//! seed = 7                               # another seed than the tuning's cases
//!
//! [tradeoff]                             # the tuning again for other weights of one term,
//!                                        # each from the tuning's best
//! term = 1                               # index of the [[objective]] term whose weight varies
//! versus = 0                             # the term plotted against it
//! weights = [0.0, 0.01, 0.1]
//! without = ["rotor_tv"]                 # constraints left out of these runs
//! sigma0 = 0.05                          # their initial step (default budget.sigma0 / 4)
//! ```

use crate::space::Scale;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use uam_control::PerChannel;
use uam_field::FieldError;
use uam_model::idx;
use uam_sim::integrate::IntegratorKind;

/// One value or a list of them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum OneOrMany<T> {
    /// One value.
    One(T),
    /// A list.
    Many(Vec<T>),
}

impl<T> OneOrMany<T> {
    /// The values.
    pub fn list(&self) -> Vec<&T> {
        match self {
            OneOrMany::One(v) => vec![v],
            OneOrMany::Many(v) => v.iter().collect(),
        }
    }

    /// The path of entry `k` below `field`.
    pub fn path(&self, field: &str, k: usize) -> String {
        match self {
            OneOrMany::One(_) => field.to_string(),
            OneOrMany::Many(_) => format!("{field}[{k}]"),
        }
    }
}

/// Which controller of the base: by name or by index.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ControllerRef {
    /// Index in the base's `[[controllers]]` (0-based).
    Index(usize),
    /// Name.
    Name(String),
}

/// A channel of `xi`: index 0-7 or name `x` ... `eta2`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ChannelRef {
    /// Index in `xi` (0-based).
    Index(i64),
    /// Name, one of `x y z phi theta psi eta1 eta2`.
    Name(String),
}

impl ChannelRef {
    /// The index, if the channel exists.
    pub fn resolve(&self) -> Option<usize> {
        match self {
            ChannelRef::Index(i) => (0..8).contains(i).then_some(*i as usize),
            ChannelRef::Name(n) => idx::NAMES.iter().position(|m| m == n),
        }
    }

    /// The index among the channels `names` (\[P\]'s eight, or a robot's `6 + n`), if it is
    /// one of them.
    pub fn resolve_in<S: AsRef<str>>(&self, names: &[S]) -> Option<usize> {
        match self {
            ChannelRef::Index(i) => (0..names.len() as i64).contains(i).then_some(*i as usize),
            ChannelRef::Name(n) => names.iter().position(|m| m.as_ref() == n),
        }
    }

    /// What identifies the channel before the base is known (a name of \[P\]'s channels for
    /// an index 0-7, else the name or index as written), for the checks of repeats.
    fn key(&self) -> String {
        match self {
            ChannelRef::Index(i) if (0..8).contains(i) => idx::NAMES[*i as usize].to_string(),
            ChannelRef::Index(i) => i.to_string(),
            ChannelRef::Name(n) => n.clone(),
        }
    }

    /// As written (an index, or a quoted name).
    pub fn shown(&self) -> String {
        match self {
            ChannelRef::Index(i) => i.to_string(),
            ChannelRef::Name(n) => format!("{n:?}"),
        }
    }
}

/// One channel or several set to the same value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Channels {
    /// One channel.
    One(ChannelRef),
    /// Several channels sharing one value.
    Many(Vec<ChannelRef>),
}

impl Channels {
    /// The listed channels.
    pub fn list(&self) -> Vec<&ChannelRef> {
        match self {
            Channels::One(c) => vec![c],
            Channels::Many(v) => v.iter().collect(),
        }
    }
}

/// A free value of the controller (`[[free]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Free {
    /// The setting's name in `[[controllers]]` (see [`GAINS`]).
    pub gain: String,
    /// The channel(s) of a per-channel setting.
    #[serde(default)]
    pub channel: Option<Channels>,
    /// Lower bound.
    pub low: f64,
    /// Upper bound.
    pub high: f64,
    /// Scale between the bounds (default `log`).
    #[serde(default)]
    pub scale: Scale,
    /// Starting value (default: the base controller's value; of the first channel listed).
    #[serde(default)]
    pub start: Option<f64>,
}

/// One path into `metrics.json` or several combined.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum MetricRef {
    /// One path, e.g. `windows.payload.eta2.rmse`.
    One(String),
    /// Several paths, combined per case by [`Combine`].
    Many(Vec<String>),
}

impl MetricRef {
    /// The paths.
    pub fn paths(&self) -> Vec<&str> {
        match self {
            MetricRef::One(p) => vec![p.as_str()],
            MetricRef::Many(v) => v.iter().map(String::as_str).collect(),
        }
    }
}

/// How the listed paths of a metric make one number per case.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Combine {
    /// Their sum (default).
    #[default]
    Sum,
    /// `sqrt(mean of squares)`: e.g. the joint RMSE of both joints.
    Rms,
    /// The largest.
    Max,
    /// The mean.
    Mean,
}

/// How the cases' values make one number.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Aggregate {
    /// Mean (default for objective terms).
    #[default]
    Mean,
    /// Median.
    Median,
    /// 95th percentile (linear interpolation, as a campaign's summary).
    P95,
    /// Largest (default for caps).
    Max,
}

/// A term of the objective (`[[objective]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Term {
    /// The metric: one path of `metrics.json` or a list.
    pub metric: MetricRef,
    /// How a list of paths is combined per case.
    #[serde(default)]
    pub combine: Combine,
    /// Over the cases.
    #[serde(default)]
    pub aggregate: Aggregate,
    /// Weight (finite).
    #[serde(default = "one")]
    pub weight: f64,
    /// Label in tables and figures (default: the metric's path).
    #[serde(default)]
    pub label: Option<String>,
    /// The bases whose cases count (indices into `base`; default: every case).
    #[serde(default)]
    pub on: Option<OneOrMany<usize>>,
}

fn one() -> f64 {
    1.0
}

fn default_cap_aggregate() -> Aggregate {
    Aggregate::Max
}

fn default_penalty() -> f64 {
    100.0
}

/// A cap on a fixed metric (rotor total variation, time at the limits).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cap {
    /// Cap in the metric's unit.
    #[serde(default)]
    pub max: Option<f64>,
    /// Cap as a multiple of the starting gains' value.
    #[serde(default)]
    pub max_factor: Option<f64>,
    /// Over the cases (default `max`).
    #[serde(default = "default_cap_aggregate")]
    pub aggregate: Aggregate,
    /// Penalty per unit of relative excess `(value - cap) / cap` (per unit of the metric
    /// when the cap is 0). Default 100.
    #[serde(default = "default_penalty")]
    pub penalty: f64,
    /// The bases whose cases count (indices into `base`; default: every case).
    #[serde(default)]
    pub on: Option<OneOrMany<usize>>,
}

/// A cap on any metric (`[[constraints.limit]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limit {
    /// The metric.
    pub metric: MetricRef,
    /// How a list of paths is combined per case.
    #[serde(default)]
    pub combine: Combine,
    /// Cap in the metric's unit.
    #[serde(default)]
    pub max: Option<f64>,
    /// Cap as a multiple of the starting gains' value.
    #[serde(default)]
    pub max_factor: Option<f64>,
    /// Over the cases (default `max`).
    #[serde(default = "default_cap_aggregate")]
    pub aggregate: Aggregate,
    /// Penalty per unit of relative excess (default 100).
    #[serde(default = "default_penalty")]
    pub penalty: f64,
    /// Label (default: the metric's path).
    #[serde(default)]
    pub label: Option<String>,
    /// The bases whose cases count (indices into `base`; default: every case).
    #[serde(default)]
    pub on: Option<OneOrMany<usize>>,
}

/// The admissibility condition of \[P\] eq. (17) as a penalty.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdmissibilityPenalty {
    /// Perturbation bounds `sigma_i` of eq. (15) (>= 0).
    pub sigma: PerChannel<f64>,
    /// Gain bounds `K_Mi` of eq. (14) (> 0).
    pub k_m: PerChannel<f64>,
    /// Penalty per unit of relative shortfall `1 - alpha_i / alpha_min_i`, summed over the
    /// channels (default 100).
    #[serde(default = "default_penalty")]
    pub penalty: f64,
}

fn default_diverged() -> f64 {
    1000.0
}

/// `[constraints]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Constraints {
    /// Penalty of a diverged case: `diverged (2 - t / duration)`, averaged over the cases
    /// (default 1000; should exceed any value of the objective).
    #[serde(default = "default_diverged")]
    pub diverged: f64,
    /// Cap on the rotor total variation (sum over the four rotors, N/s).
    #[serde(default)]
    pub rotor_tv: Option<Cap>,
    /// Cap on the time with an actuator at its limit (s).
    #[serde(default)]
    pub time_at_limit: Option<Cap>,
    /// \[P\] eq. (17) on the (initial) `beta`, `alpha`.
    #[serde(default)]
    pub admissibility: Option<AdmissibilityPenalty>,
    /// Caps on any metric.
    #[serde(default)]
    pub limit: Vec<Limit>,
}

impl Default for Constraints {
    fn default() -> Self {
        Constraints {
            diverged: default_diverged(),
            rotor_tv: None,
            time_at_limit: None,
            admissibility: None,
            limit: Vec::new(),
        }
    }
}

fn default_sigma0() -> f64 {
    0.2
}

/// `[budget]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BudgetConfig {
    /// Most generations.
    #[serde(default)]
    pub generations: Option<u64>,
    /// Most evaluations (whole generations only).
    #[serde(default)]
    pub evaluations: Option<u64>,
    /// Population size (default `4 + floor(3 ln n)`, at least 2).
    #[serde(default)]
    pub population: Option<usize>,
    /// Seed of the optimizer.
    #[serde(default)]
    pub seed: u64,
    /// Initial step size as a fraction of each free value's scaled range (in (0, 1]).
    #[serde(default = "default_sigma0")]
    pub sigma0: f64,
}

/// `[validation]`: the held-out cases.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ValidationConfig {
    /// A campaign file whose distributions give the cases (default: the base, if it is a
    /// campaign).
    #[serde(default)]
    pub campaign: Option<PathBuf>,
    /// Number of cases (>= 1).
    pub runs: usize,
    /// Their seed.
    pub seed: u64,
}

/// `[tradeoff]`: the tuning again with other weights of one term, each run starting from the
/// tuning's best (same budget, population and seed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TradeoffConfig {
    /// Index of the `[[objective]]` term whose weight varies.
    pub term: usize,
    /// Index of the term plotted against it.
    pub versus: usize,
    /// The weights (finite, >= 0, at least one).
    pub weights: Vec<f64>,
    /// Constraints left out of these runs: `rotor_tv`, `time_at_limit`, `admissibility`.
    #[serde(default)]
    pub without: Vec<String>,
    /// Initial step size of these runs (default: a quarter of `budget.sigma0`: each run
    /// searches near the tuning's best).
    #[serde(default)]
    pub sigma0: Option<f64>,
}

/// A tune file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TuneFile {
    /// Short name (the output folder).
    pub name: String,
    /// What the tuning is for.
    #[serde(default)]
    pub description: String,
    /// A scenario or campaign file, relative to the tune file, or a list of them (their
    /// cases together).
    pub base: OneOrMany<PathBuf>,
    /// The controller to tune.
    pub controller: ControllerRef,
    /// Campaign bases: how many of their cases (the first ones) to tune against.
    #[serde(default)]
    pub cases: Option<usize>,
    /// Integrator for the tuning's runs (default: each case's own); the validation uses
    /// the base's.
    #[serde(default)]
    pub integrator: Option<IntegratorKind>,
    /// The free values.
    pub free: Vec<Free>,
    /// The objective's terms.
    pub objective: Vec<Term>,
    /// Penalties.
    #[serde(default)]
    pub constraints: Constraints,
    /// Budget, population, seed.
    pub budget: BudgetConfig,
    /// Held-out cases.
    #[serde(default)]
    pub validation: Option<ValidationConfig>,
    /// The trade-off sweep.
    #[serde(default)]
    pub tradeoff: Option<TradeoffConfig>,
}

/// Whether a setting is one number per channel or one for the controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GainShape {
    /// Eight values, one per channel.
    PerChannel,
    /// One value.
    Scalar,
}

/// Every setting that may be free: name, shape, the laws that use it, and whether it is an
/// integer (odd, as `p` and `q`).
pub const GAINS: [(&str, GainShape, &[&str], bool); 17] = [
    (
        "w",
        GainShape::PerChannel,
        &["ntstw", "antstw", "tsm"],
        false,
    ),
    (
        "p",
        GainShape::PerChannel,
        &["ntstw", "antstw", "tsm"],
        true,
    ),
    (
        "q",
        GainShape::PerChannel,
        &["ntstw", "antstw", "tsm"],
        true,
    ),
    ("alpha", GainShape::PerChannel, &["ntstw", "antstw"], false),
    ("beta", GainShape::PerChannel, &["ntstw", "antstw"], false),
    ("delta1", GainShape::PerChannel, &["antstw"], false),
    ("delta2", GainShape::PerChannel, &["antstw"], false),
    ("omega1", GainShape::PerChannel, &["antstw"], false),
    ("omega2", GainShape::PerChannel, &["antstw"], false),
    ("mu", GainShape::PerChannel, &["antstw"], false),
    ("beta_floor", GainShape::PerChannel, &["antstw"], false),
    ("alpha_floor", GainShape::PerChannel, &["antstw"], false),
    ("kp", GainShape::PerChannel, &["pd"], false),
    ("kd", GainShape::PerChannel, &["pd"], false),
    ("k", GainShape::PerChannel, &["tsm"], false),
    (
        "filter_omega_n",
        GainShape::Scalar,
        &["ntstw", "antstw", "pd", "tsm"],
        false,
    ),
    (
        "tilt_limit",
        GainShape::Scalar,
        &["ntstw", "antstw", "pd", "tsm"],
        false,
    ),
];

/// The entry of [`GAINS`] of a name.
pub fn gain_info(name: &str) -> Option<(GainShape, &'static [&'static str], bool)> {
    GAINS.iter().find(|g| g.0 == name).map(|g| (g.1, g.2, g.3))
}

/// Names of the constraints a trade-off may leave out.
pub const DROPPABLE: [&str; 3] = ["rotor_tv", "time_at_limit", "admissibility"];

fn check_metric(field: &str, m: &MetricRef, out: &mut Vec<FieldError>) {
    let paths = m.paths();
    if paths.is_empty() {
        out.push(FieldError::new(
            field,
            "[]",
            "must name at least one metric path",
        ));
    }
    for (k, p) in paths.iter().enumerate() {
        if p.trim().is_empty() {
            let f = match m {
                MetricRef::One(_) => field.to_string(),
                MetricRef::Many(_) => format!("{field}[{k}]"),
            };
            out.push(FieldError::new(
                f,
                format!("{p:?}"),
                "must be a path into metrics.json, like `windows.payload.eta2.rmse`",
            ));
        }
    }
}

fn check_cap(
    field: &str,
    max: Option<f64>,
    max_factor: Option<f64>,
    penalty: f64,
    out: &mut Vec<FieldError>,
) {
    match (max, max_factor) {
        (Some(_), Some(_)) => out.push(FieldError::new(
            field,
            "max and max_factor",
            "give one of `max` (in the metric's unit) and `max_factor` (times the starting gains' value), not both",
        )),
        (None, None) => out.push(FieldError::new(
            field,
            "(neither)",
            "needs `max` (in the metric's unit) or `max_factor` (times the starting gains' value)",
        )),
        _ => {}
    }
    if let Some(m) = max {
        if !(m.is_finite() && m >= 0.0) {
            out.push(FieldError::new(
                format!("{field}.max"),
                m.to_string(),
                "must be a finite number >= 0",
            ));
        }
    }
    if let Some(m) = max_factor {
        if !(m.is_finite() && m > 0.0) {
            out.push(FieldError::new(
                format!("{field}.max_factor"),
                m.to_string(),
                "must be a finite number > 0",
            ));
        }
    }
    if !(penalty.is_finite() && penalty >= 0.0) {
        out.push(FieldError::new(
            format!("{field}.penalty"),
            penalty.to_string(),
            "must be a finite number >= 0",
        ));
    }
}

fn check_per_channel(field: &str, v: &PerChannel<f64>, positive: bool, out: &mut Vec<FieldError>) {
    let Some(vals) = v.values() else {
        if let PerChannel::Each(l) = v {
            out.push(FieldError::new(
                field,
                format!("{} entries", l.len()),
                "must be one number or a list of 8 (one per channel, in the order of xi)",
            ));
        }
        return;
    };
    for (i, x) in vals.iter().enumerate() {
        let ok = x.is_finite() && if positive { *x > 0.0 } else { *x >= 0.0 };
        if !ok {
            let f = match v {
                PerChannel::All(_) => field.to_string(),
                // `values()` is `None` for a table: only lists reach this arm.
                PerChannel::Each(_) | PerChannel::Named(_) => format!("{field}[{i}]"),
            };
            out.push(FieldError::new(
                f,
                x.to_string(),
                if positive {
                    "must be a finite number > 0"
                } else {
                    "must be a finite number >= 0"
                },
            ));
            if matches!(v, PerChannel::All(_)) {
                break;
            }
        }
    }
}

/// `free[i]`'s bounds and start.
fn check_free_bounds(i: usize, f: &Free, integer: bool, out: &mut Vec<FieldError>) {
    let at = |k: &str| format!("free[{i}].{k}");
    let b = crate::space::Bounded {
        low: f.low,
        high: f.high,
        scale: f.scale,
    };
    if !(f.low.is_finite()) {
        out.push(FieldError::new(
            at("low"),
            f.low.to_string(),
            "must be a finite number",
        ));
    } else if !(f.high.is_finite()) {
        out.push(FieldError::new(
            at("high"),
            f.high.to_string(),
            "must be a finite number",
        ));
    } else if !(f.low < f.high) {
        out.push(FieldError::new(
            at("high"),
            f.high.to_string(),
            format!("must be above low = {} (bounds reversed or equal)", f.low),
        ));
    } else if b.check().is_err() {
        out.push(FieldError::new(
            at("low"),
            f.low.to_string(),
            "must be > 0 on a log scale (use scale = \"linear\" for a range that reaches 0)",
        ));
    }
    if integer && f.low < 1.0 && f.low.is_finite() && f.low < f.high {
        out.push(FieldError::new(
            at("low"),
            f.low.to_string(),
            format!("must be >= 1: `{}` is an odd positive integer", f.gain),
        ));
    }
    if let Some(s) = f.start {
        if !(s.is_finite() && s >= f.low && s <= f.high) {
            out.push(FieldError::new(
                at("start"),
                s.to_string(),
                format!("must lie within [low, high] = [{}, {}]", f.low, f.high),
            ));
        }
    }
}

impl TuneFile {
    /// Every broken rule of the file's own values (the base and the metric paths are checked
    /// when loaded, see [`crate::Tuning::load`]).
    pub fn validate(&self) -> Vec<FieldError> {
        let mut out = Vec::new();
        if self.name.trim().is_empty() {
            out.push(FieldError::new(
                "name",
                format!("{:?}", self.name),
                "must not be empty",
            ));
        }
        if self.cases == Some(0) {
            out.push(FieldError::new("cases", "0", "must be at least 1"));
        }
        if let Some(IntegratorKind::Rk4 { step }) = self.integrator {
            if !(step.is_finite() && step > 0.0) {
                out.push(FieldError::new(
                    "integrator.step",
                    step.to_string(),
                    "must be a finite number > 0 (s)",
                ));
            }
        }
        if self.free.is_empty() {
            out.push(FieldError::new(
                "free",
                "[]",
                "needs at least one [[free]] value to tune",
            ));
        }
        for (i, f) in self.free.iter().enumerate() {
            self.check_free(i, f, &mut out);
        }
        if self.objective.is_empty() {
            out.push(FieldError::new(
                "objective",
                "[]",
                "needs at least one [[objective]] term",
            ));
        }
        self.check_bases_of_terms(&mut out);
        for (i, t) in self.objective.iter().enumerate() {
            check_metric(&format!("objective[{i}].metric"), &t.metric, &mut out);
            if !t.weight.is_finite() {
                out.push(FieldError::new(
                    format!("objective[{i}].weight"),
                    t.weight.to_string(),
                    "must be a finite number",
                ));
            }
        }
        self.check_constraints(&mut out);
        self.check_budget(&mut out);
        if let Some(v) = &self.validation {
            if v.runs == 0 {
                out.push(FieldError::new(
                    "validation.runs",
                    "0",
                    "must be at least 1",
                ));
            }
        }
        self.check_tradeoff(&mut out);
        out
    }

    /// `free[i]`: a gain that can be tuned, its channels, bounds and start.
    fn check_free(&self, i: usize, f: &Free, out: &mut Vec<FieldError>) {
        let at = |k: &str| format!("free[{i}].{k}");
        let Some((shape, _, integer)) = gain_info(&f.gain) else {
            let names: Vec<&str> = GAINS.iter().map(|g| g.0).collect();
            out.push(FieldError::new(
                at("gain"),
                format!("{:?}", f.gain),
                format!(
                    "is not a gain that can be tuned; one of {}",
                    names.join(", ")
                ),
            ));
            return;
        };
        self.check_free_channels(i, f, shape, out);
        check_free_bounds(i, f, integer, out);
    }

    /// `free[i]`'s channels: given for a gain per channel only, valid, not listed twice,
    /// not free twice.
    fn check_free_channels(&self, i: usize, f: &Free, shape: GainShape, out: &mut Vec<FieldError>) {
        let at = |k: &str| format!("free[{i}].{k}");
        match (shape, &f.channel) {
            (GainShape::PerChannel, None) => out.push(FieldError::new(
                at("gain"),
                format!("{:?}", f.gain),
                "is one value per channel: give `channel` (an index 0-7, a name x ... eta2, or a list)",
            )),
            (GainShape::Scalar, Some(_)) => out.push(FieldError::new(
                at("channel"),
                "(set)",
                format!("`{}` is one value for the controller: it has no channel", f.gain),
            )),
            (GainShape::PerChannel, Some(ch)) => {
                let list = ch.list();
                if list.is_empty() {
                    out.push(FieldError::new(at("channel"), "[]", "must name at least one channel"));
                }
                for (k, c) in list.iter().enumerate() {
                    let field = match ch {
                        Channels::One(_) => at("channel"),
                        Channels::Many(_) => format!("free[{i}].channel[{k}]"),
                    };
                    // Whether the channel exists is checked against the base's channels
                    // when the base is read (a robot's joints have their own names).
                    if list[..k].iter().any(|o| o.key() == c.key()) {
                        out.push(FieldError::new(field, c.shown(), "is listed twice"));
                    }
                }
                // The same gain and channel free twice.
                for (j, g) in self.free[..i].iter().enumerate() {
                    if g.gain != f.gain {
                        continue;
                    }
                    let theirs: Vec<String> = g
                        .channel
                        .as_ref()
                        .map(|c| c.list().iter().map(|c| c.key()).collect())
                        .unwrap_or_default();
                    if list.iter().any(|c| theirs.contains(&c.key())) {
                        out.push(FieldError::new(
                            at("channel"),
                            ch.list().iter().map(|c| c.shown()).collect::<Vec<_>>().join(", "),
                            format!("is already free in free[{j}] (gain `{}`)", f.gain),
                        ));
                    }
                }
            }
            (GainShape::Scalar, None) => {
                if let Some(j) = self.free[..i].iter().position(|g| g.gain == f.gain) {
                    out.push(FieldError::new(
                        at("gain"),
                        format!("{:?}", f.gain),
                        format!("is already free in free[{j}]"),
                    ));
                }
            }
        }
    }

    /// The `on` lists (base indices) of the terms, limits and caps.
    fn check_bases_of_terms(&self, out: &mut Vec<FieldError>) {
        let n_bases = self.base.list().len();
        let check_on = |field: String, on: &Option<OneOrMany<usize>>, out: &mut Vec<FieldError>| {
            if let Some(on) = on {
                let l = on.list();
                if l.is_empty() {
                    out.push(FieldError::new(
                        field.clone(),
                        "[]",
                        "must name at least one base",
                    ));
                }
                for (k, b) in l.iter().enumerate() {
                    if **b >= n_bases {
                        out.push(FieldError::new(
                            on.path(&field, k),
                            b.to_string(),
                            format!(
                                "must be the index of a base, 0 to {} (the file has {n_bases})",
                                n_bases.saturating_sub(1)
                            ),
                        ));
                    }
                }
            }
        };
        if n_bases == 0 {
            out.push(FieldError::new(
                "base",
                "[]",
                "must name at least one scenario or campaign file",
            ));
        }
        for (i, t) in self.objective.iter().enumerate() {
            check_on(format!("objective[{i}].on"), &t.on, out);
        }
        for (i, l) in self.constraints.limit.iter().enumerate() {
            check_on(format!("constraints.limit[{i}].on"), &l.on, out);
        }
        for (name, cap) in [
            ("rotor_tv", &self.constraints.rotor_tv),
            ("time_at_limit", &self.constraints.time_at_limit),
        ] {
            if let Some(c) = cap {
                check_on(format!("constraints.{name}.on"), &c.on, out);
            }
        }
    }

    /// The constraints: divergence penalty, caps, admissibility, limits.
    fn check_constraints(&self, out: &mut Vec<FieldError>) {
        let c = &self.constraints;
        if !(c.diverged.is_finite() && c.diverged >= 0.0) {
            out.push(FieldError::new(
                "constraints.diverged",
                c.diverged.to_string(),
                "must be a finite number >= 0",
            ));
        }
        for (name, cap) in [
            ("rotor_tv", &c.rotor_tv),
            ("time_at_limit", &c.time_at_limit),
        ] {
            if let Some(cap) = cap {
                check_cap(
                    &format!("constraints.{name}"),
                    cap.max,
                    cap.max_factor,
                    cap.penalty,
                    out,
                );
            }
        }
        if let Some(a) = &c.admissibility {
            check_per_channel("constraints.admissibility.sigma", &a.sigma, false, out);
            check_per_channel("constraints.admissibility.k_m", &a.k_m, true, out);
            if !(a.penalty.is_finite() && a.penalty >= 0.0) {
                out.push(FieldError::new(
                    "constraints.admissibility.penalty",
                    a.penalty.to_string(),
                    "must be a finite number >= 0",
                ));
            }
        }
        for (i, l) in c.limit.iter().enumerate() {
            let field = format!("constraints.limit[{i}]");
            check_metric(&format!("{field}.metric"), &l.metric, out);
            check_cap(&field, l.max, l.max_factor, l.penalty, out);
        }
    }

    /// The budget: a limit, a population, the initial step size.
    fn check_budget(&self, out: &mut Vec<FieldError>) {
        let b = &self.budget;
        if b.generations.is_none() && b.evaluations.is_none() {
            out.push(FieldError::new(
                "budget",
                "(no limit)",
                "needs `generations` or `evaluations` (or both)",
            ));
        }
        if b.generations == Some(0) {
            out.push(FieldError::new(
                "budget.generations",
                "0",
                "must be at least 1",
            ));
        }
        if let Some(e) = b.evaluations {
            let lambda = b
                .population
                .unwrap_or_else(|| crate::cmaes::default_population(self.free.len().max(1)));
            if e == 0 {
                out.push(FieldError::new(
                    "budget.evaluations",
                    "0",
                    "must be at least 1",
                ));
            } else if e < lambda as u64 {
                out.push(FieldError::new(
                    "budget.evaluations",
                    e.to_string(),
                    format!("must allow one generation of {lambda} evaluations (the population)"),
                ));
            }
        }
        if let Some(p) = b.population {
            if p < 2 {
                out.push(FieldError::new(
                    "budget.population",
                    p.to_string(),
                    "must be at least 2",
                ));
            }
        }
        if !(b.sigma0.is_finite() && b.sigma0 > 0.0 && b.sigma0 <= 1.0) {
            out.push(FieldError::new(
                "budget.sigma0",
                b.sigma0.to_string(),
                "must lie in (0, 1] (a fraction of each scaled range)",
            ));
        }
    }

    /// The trade-off: two terms, weights, step size, the penalties dropped.
    fn check_tradeoff(&self, out: &mut Vec<FieldError>) {
        let Some(t) = &self.tradeoff else {
            return;
        };
        let n = self.objective.len();
        for (k, v) in [("term", t.term), ("versus", t.versus)] {
            if v >= n {
                out.push(FieldError::new(
                    format!("tradeoff.{k}"),
                    v.to_string(),
                    format!(
                        "must be the index of an [[objective]] term, 0 to {}",
                        n.saturating_sub(1)
                    ),
                ));
            }
        }
        if t.term == t.versus && t.term < n {
            out.push(FieldError::new(
                "tradeoff.versus",
                t.versus.to_string(),
                "must be another term than `term`",
            ));
        }
        if t.weights.is_empty() {
            out.push(FieldError::new(
                "tradeoff.weights",
                "[]",
                "needs at least one weight",
            ));
        }
        for (k, w) in t.weights.iter().enumerate() {
            if !(w.is_finite() && *w >= 0.0) {
                out.push(FieldError::new(
                    format!("tradeoff.weights[{k}]"),
                    w.to_string(),
                    "must be a finite number >= 0",
                ));
            }
        }
        if let Some(s) = t.sigma0 {
            if !(s.is_finite() && s > 0.0 && s <= 1.0) {
                out.push(FieldError::new(
                    "tradeoff.sigma0",
                    s.to_string(),
                    "must lie in (0, 1] (a fraction of each scaled range)",
                ));
            }
        }
        for (k, w) in t.without.iter().enumerate() {
            if !DROPPABLE.contains(&w.as_str()) {
                out.push(FieldError::new(
                    format!("tradeoff.without[{k}]"),
                    format!("{w:?}"),
                    format!("must be one of {}", DROPPABLE.join(", ")),
                ));
            }
        }
    }
}
