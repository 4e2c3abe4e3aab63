//! Convergence studies: the same runs at several integrator settings, every metric compared
//! with the reference setting (RK4 at 1 ms), with what each setting costs.
//!
//! A sliding-mode controller switches on `sign(s)`: a difference of 1e-10 in the state can
//! flip one decision and move the state by about 1e-6 later on. States of runs at two
//! integrator settings therefore drift apart slowly, and the study compares *metrics* (the
//! numbers a result reports), not states:
//! - in a scenario, every numeric leaf of [`Metrics`] (its `metrics.json`, serialized and
//!   flattened into paths such as `windows.payload.eta2.rmse`);
//! - in a campaign, what its `runs.csv` reports of each run: the status, the time of a
//!   divergence (`diverged_at`) and the per-run metrics of its records ([`RUN_METRICS`], as
//!   `run.pos_rmse` ...; on a robot file's robot the campaign's
//!   [`Campaign::metric_columns`], as `run.arm_elbow_rmse` ..., see [`study_robot_campaign`]).
//!
//! A metric agrees when `|value - reference| <= max(rel |reference|, abs)` (the
//! [`Tolerance`], by default 0.1 % relative or 1e-6 absolute for values near zero); text
//! (a status) must be equal, and a metric present in one run and missing in the other (a
//! window a diverged run never reached) disagrees.
//!
//! **Choice:** some metrics are not determined by the model to that tolerance: a run that
//! chatters hard or is on its way to diverging amplifies any difference, and in \[P\]'s
//! noise-free scenarios the joints start exactly on their reference (`s = 0`), where the
//! super-twisting term `|s|^(1/2) sign(s)` turns a rounding error of 1e-16 into 1e-8 within
//! one period and round-off picks which of several chattering patterns the joints settle
//! in. The study therefore also runs six *checks* of the reference ([`checks`]), solutions
//! at least as accurate: RK4 at 0.5 ms, Dormand-Prince 5(4) at a tolerance of 1e-12, and
//! RK4 at 1 ms from initial coordinates moved by 1e-15 (m, rad) in four sign patterns, a
//! change far below the reference's own integration error. A metric of a run on which a
//! check and the reference disagree is *undetermined*: the model does not fix it to the
//! tolerance (round-off or chaos does, not the integrator's accuracy). It is listed and
//! counted, and left out of the comparison of every setting: in a scenario that metric, in
//! a campaign the whole run (one sample of the campaign, whose row of `runs.csv` is one
//! unit; a run that chatters towards divergence is sensitive in every metric, even where
//! six checks happen to agree). A setting agrees when every metric compared agrees.
//!
//! The cost of a setting is its number of evaluations of the plant's forward dynamics,
//! counted by the integrator (stable), beside its wall time (which depends on the machine's
//! load).
//!
//! ```
//! use uam_control::{ControllerConfig, LawKind};
//! use uam_model::{Model, Params};
//! use uam_sim::convergence::{settings, study_scenario, Tolerance};
//! use uam_sim::{Paper, Run, Scenario};
//!
//! let params = Params::default();
//! let run = Run::new(Model::new(&params)).reference(Paper).duration(2.0);
//! let scenario = Scenario::new("short", run)
//!     .controller_config(ControllerConfig::new("NTSTW", LawKind::Ntstw), params);
//! let study = study_scenario(&scenario, &settings(0.01), Tolerance::default())?;
//! let rows = study.summary();
//! assert_eq!(rows[0].evaluations, 4 * 2000); // RK4 at 1 ms over 2 s
//! assert!(rows[0].within); // the reference agrees with itself
//! # Ok::<(), uam_sim::RunError>(())
//! ```

use crate::campaign::{Campaign, Case, InvalidCase, RunRecord, RUN_METRICS};
use crate::integrate::IntegratorKind;
use crate::metrics::Metrics;
use crate::plant::split;
use crate::run::RunStatus;
use crate::scenario::{ControllerRun, RunError, Scenario};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::collections::{BTreeMap, BTreeSet};
use std::ops::Range;
use std::time::Instant;
use uam_model::Vector8;

mod plan;
mod robot;
mod statistics;
pub use plan::{
    CampaignCases, CaseBuilder, Cases, Cheaper, Conclusion, ConvergenceResult, ConvergenceStudy,
    RobotCaseBuilder, Row, StudySource,
};
pub use robot::{at_robot_setting, study_robot_campaign, study_robot_campaign_until};
pub use statistics::{
    campaign_statistics, CampaignStatistics, StatisticKind, StatisticRecord, StatisticRow,
    StatisticsVerdict, RUNS_BEYOND_FACTOR, STATISTIC_REL,
};

/// The reference integrator of every study: RK4 at 1 ms (the setting of \[P\]'s scenarios).
pub const REFERENCE: IntegratorKind = IntegratorKind::Rk4 { step: 1e-3 };

/// The finer step of the checks: RK4 at 0.5 ms.
pub const CHECK_STEP: IntegratorKind = IntegratorKind::Rk4 { step: 0.5e-3 };

/// The offset of the initial coordinates of the perturbed checks (m, rad).
pub const CHECK_OFFSET: f64 = 1e-15;

/// When a metric agrees with its reference value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// Relative tolerance (0.001 = 0.1 %).
    pub rel: f64,
    /// Absolute tolerance, for values near zero (in the metric's unit).
    pub abs: f64,
}

impl Default for Tolerance {
    /// 0.1 % relative, or 1e-6 absolute near zero.
    fn default() -> Self {
        Tolerance {
            rel: 1e-3,
            abs: 1e-6,
        }
    }
}

impl Tolerance {
    /// The allowed difference at a reference value `r`: `max(rel |r|, abs)`.
    pub fn allowed(&self, reference: f64) -> f64 {
        (self.rel * reference.abs()).max(self.abs)
    }
}

/// One setting of a study: an integrator, and an offset of the run's initial coordinates
/// (zero but for the perturbed checks).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setting {
    /// The integrator and its settings.
    pub kind: IntegratorKind,
    /// Added to the initial coordinates `xi(0)` (m, rad).
    pub offset: [f64; 8],
    /// Whether this is a check of the reference rather than a candidate.
    pub check: bool,
}

impl Setting {
    /// A candidate setting: `kind` from the run's own initial state.
    pub fn candidate(kind: IntegratorKind) -> Setting {
        Setting {
            kind,
            offset: [0.0; 8],
            check: false,
        }
    }

    /// `RK4 1 ms`, `DP45 tol 1e-8`, `RK4 1 ms, xi(0) + 1e-15 [+-+-+-+-]` (the signs of the
    /// offset per coordinate).
    pub fn label(&self) -> String {
        let size = self.offset.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if size == 0.0 {
            return label(&self.kind);
        }
        let signs: String = self
            .offset
            .iter()
            .map(|v| match v.partial_cmp(&0.0) {
                Some(std::cmp::Ordering::Greater) => '+',
                Some(std::cmp::Ordering::Less) => '-',
                _ => '0',
            })
            .collect();
        format!("{}, xi(0) + {size:e} [{signs}]", label(&self.kind))
    }
}

/// The reference setting.
pub const REFERENCE_SETTING: Setting = Setting {
    kind: REFERENCE,
    offset: [0.0; 8],
    check: false,
};

/// The accurate solutions that check the reference, for a control period `control_period`
/// (s): RK4 at 0.5 ms, Dormand-Prince 5(4) at `rtol = atol = 1e-12` (its largest step the
/// control period), and RK4 at 1 ms from `xi(0)` moved by [`CHECK_OFFSET`] in four sign
/// patterns (all `+`, all `-`, alternating either way, which give the two joints every
/// combination of signs).
pub fn checks(control_period: f64) -> [Setting; 6] {
    let check = |kind, signs: [f64; 2]| {
        let mut offset = [0.0; 8];
        for (i, o) in offset.iter_mut().enumerate() {
            *o = signs[i % 2] * CHECK_OFFSET;
        }
        Setting {
            kind,
            offset,
            check: true,
        }
    };
    let fine_dp = IntegratorKind::DormandPrince45 {
        rtol: 1e-12,
        atol: 1e-12,
        max_step: control_period,
    };
    [
        check(CHECK_STEP, [0.0, 0.0]),
        check(fine_dp, [0.0, 0.0]),
        check(REFERENCE, [1.0, 1.0]),
        check(REFERENCE, [-1.0, -1.0]),
        check(REFERENCE, [1.0, -1.0]),
        check(REFERENCE, [-1.0, 1.0]),
    ]
}

/// The settings of a study, for a control period `control_period` (s): the reference
/// ([`REFERENCE_SETTING`]), its [`checks`], then RK4 at 2, 2.5, 5 and 10 ms where the step
/// divides the control period (so that steps end on the control instants), then
/// Dormand-Prince 5(4) with `rtol = atol` at 1e-6, 1e-8 and 1e-10, its largest step the
/// control period.
///
/// **Choice:** these steps and tolerances; a step that does not divide the period would end
/// every period with a short step, costing a set of evaluations for little accuracy.
pub fn settings(control_period: f64) -> Vec<Setting> {
    let mut out = vec![REFERENCE_SETTING];
    out.extend(checks(control_period));
    for step in [2e-3, 2.5e-3, 5e-3, 10e-3] {
        let n = control_period / step;
        if n >= 1.0 - 1e-9 && (n - n.round()).abs() < 1e-9 {
            out.push(Setting::candidate(IntegratorKind::Rk4 { step }));
        }
    }
    for tol in [1e-6, 1e-8, 1e-10] {
        out.push(Setting::candidate(IntegratorKind::DormandPrince45 {
            rtol: tol,
            atol: tol,
            max_step: control_period,
        }));
    }
    out
}

/// The settings of a campaign judged by its statistics ([`campaign_statistics`]): the
/// reference, its checks RK4 at 0.5 ms and RK4 at 1 ms from `xi(0)` moved by
/// [`CHECK_OFFSET`] (all `+`), then RK4 at 2, 2.5 and 5 ms where the step divides the control
/// period `control_period` (s), and Dormand-Prince 5(4) at 1e-6 and 1e-8.
///
/// **Choice:** one perturbed check, not four, and no fine Dormand-Prince check: the rule
/// needs what a change far below the integration error moves, and each check costs a whole
/// campaign at the reference.
pub fn statistics_settings(control_period: f64) -> Vec<Setting> {
    let c = checks(control_period);
    settings(control_period)
        .into_iter()
        .filter(|s| {
            *s == REFERENCE_SETTING
                || *s == c[0]
                || *s == c[2]
                || match s.kind {
                    IntegratorKind::Rk4 { step } => !s.check && step < 9e-3 && step > 1.5e-3,
                    IntegratorKind::DormandPrince45 { rtol, .. } => !s.check && rtol > 1e-9,
                }
        })
        .collect()
}

/// A short name of an integrator: `RK4 1 ms`, `DP45 tol 1e-8`.
pub fn label(kind: &IntegratorKind) -> String {
    match *kind {
        IntegratorKind::Rk4 { step } => format!("RK4 {} ms", (step * 1e9).round() / 1e6),
        IntegratorKind::DormandPrince45 { rtol, atol, .. } if rtol == atol => {
            format!("DP45 tol {rtol:e}")
        }
        IntegratorKind::DormandPrince45 { rtol, atol, .. } => {
            format!("DP45 rtol {rtol:e} atol {atol:e}")
        }
    }
}

/// A leaf of a flattened metrics document.
#[derive(Debug, Clone, PartialEq)]
pub enum Leaf {
    /// A number.
    Number(f64),
    /// Text or a boolean (a status, a cause of divergence).
    Text(String),
    /// No value (a settling time never reached, a metric undefined for the run: NaN).
    Null,
}

impl std::fmt::Display for Leaf {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Leaf::Number(v) => write!(f, "{v}"),
            Leaf::Text(s) => write!(f, "{s}"),
            Leaf::Null => write!(f, "none"),
        }
    }
}

/// Metrics flattened into `path -> leaf`, paths in the order of their names.
pub type FlatMetrics = BTreeMap<String, Leaf>;

fn flatten_value(v: &serde_json::Value, path: &str, out: &mut FlatMetrics) {
    use serde_json::Value;
    let join = |key: &str| {
        if path.is_empty() {
            key.to_string()
        } else {
            format!("{path}.{key}")
        }
    };
    match v {
        Value::Null => {
            out.insert(path.to_string(), Leaf::Null);
        }
        Value::Bool(b) => {
            out.insert(path.to_string(), Leaf::Text(b.to_string()));
        }
        Value::Number(n) => {
            out.insert(
                path.to_string(),
                n.as_f64().map_or(Leaf::Null, Leaf::Number),
            );
        }
        Value::String(s) => {
            out.insert(path.to_string(), Leaf::Text(s.clone()));
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                flatten_value(x, &format!("{path}[{i}]"), out);
            }
        }
        Value::Object(m) => {
            for (k, x) in m {
                flatten_value(x, &join(k), out);
            }
        }
    }
}

/// Every leaf of a run's metrics by its path (`windows.payload.eta2.rmse`,
/// `settling_time.x`, `final_beta[3]`, `status.status`, ...). A non-finite number (which
/// JSON cannot hold) is [`Leaf::Null`].
pub fn flatten(metrics: &Metrics) -> FlatMetrics {
    let mut out = FlatMetrics::new();
    // Metrics holds only maps with string keys, numbers and text: serializing cannot fail.
    if let Ok(v) = serde_json::to_value(metrics) {
        flatten_value(&v, "", &mut out);
    }
    out
}

/// One metric of one run compared with the reference run.
#[derive(Debug, Clone, PartialEq)]
pub struct Difference {
    /// Path of the metric.
    pub metric: String,
    /// Its value in the reference run.
    pub reference: Leaf,
    /// Its value at the setting studied.
    pub value: Leaf,
    /// `|value - reference|` (the metric's unit); infinite when the two cannot be compared
    /// (text differs, one is missing).
    pub abs: f64,
    /// `|value - reference| / |reference|` (0 when both are 0, infinite for a difference
    /// from 0).
    pub rel: f64,
    /// The share of the tolerance used, `abs / max(rel_tol |reference|, abs_tol)`: at most 1
    /// when the metric agrees.
    pub score: f64,
}

impl Difference {
    /// Whether the metric agrees within the tolerance it was compared with.
    pub fn within(&self) -> bool {
        self.score <= 1.0
    }
}

/// Every metric of `value` against `reference` (the union of their paths).
pub fn compare(reference: &FlatMetrics, value: &FlatMetrics, tol: Tolerance) -> Vec<Difference> {
    let mut keys: Vec<&String> = reference.keys().chain(value.keys()).collect();
    keys.sort();
    keys.dedup();
    keys.into_iter()
        .map(|k| {
            let r = reference.get(k).cloned().unwrap_or(Leaf::Null);
            let v = value.get(k).cloned().unwrap_or(Leaf::Null);
            let (abs, rel, score) = match (&r, &v) {
                (Leaf::Number(a), Leaf::Number(b)) => {
                    let d = (b - a).abs();
                    let rel = if d == 0.0 { 0.0 } else { d / a.abs() };
                    (d, rel, d / tol.allowed(*a))
                }
                _ if r == v => (0.0, 0.0, 0.0),
                _ => (f64::INFINITY, f64::INFINITY, f64::INFINITY),
            };
            Difference {
                metric: k.clone(),
                reference: r,
                value: v,
                abs,
                rel,
                score,
            }
        })
        .collect()
}

/// One run at one setting, as the study keeps it.
#[derive(Debug, Clone)]
pub struct Sample {
    /// Which run: `NTSTW` in a scenario, `case 3 / TSM` in a campaign.
    pub run: String,
    /// Its metrics, flattened.
    pub metrics: FlatMetrics,
    /// Evaluations of the plant's forward dynamics.
    pub evaluations: u64,
    /// Wall time of the run (s), metrics included.
    pub seconds: f64,
}

/// The runs of one setting.
#[derive(Debug, Clone)]
pub struct SettingRuns {
    /// The setting.
    pub setting: Setting,
    /// The runs, in the same order at every setting.
    pub runs: Vec<Sample>,
}

/// A study: the same runs at several settings, the first the reference; the settings
/// marked `check` are its checks.
#[derive(Debug, Clone)]
pub struct Study {
    /// What was run: a scenario's or a campaign's name.
    pub source: String,
    /// The tolerance of the comparison.
    pub tolerance: Tolerance,
    /// Whether a run with an undetermined metric is left out as a whole (a campaign's runs,
    /// each one sample whose row of results is one unit) or only that metric (a scenario's
    /// runs, each metric reported on its own).
    pub whole_runs: bool,
    /// The settings, the reference first.
    pub settings: Vec<SettingRuns>,
}

/// How one setting of a study compares with the reference.
#[derive(Debug, Clone)]
pub struct SettingSummary {
    /// The setting.
    pub setting: Setting,
    /// Evaluations of the forward dynamics over every run.
    pub evaluations: u64,
    /// Wall time over every run (s).
    pub seconds: f64,
    /// Determined metrics compared (over every run).
    pub compared: usize,
    /// Of those, the metrics outside the tolerance.
    pub outside: usize,
    /// Metrics outside the tolerance, undetermined ones included.
    pub outside_all: usize,
    /// The determined metric that uses most of its tolerance, with its run.
    pub worst: Option<(String, Difference)>,
    /// Whether every determined metric of every run agrees.
    pub within: bool,
}

impl Study {
    /// Every metric of every run of setting `s` against the reference: `(run, difference)`,
    /// undetermined ones included.
    pub fn differences(&self, s: usize) -> Vec<(String, Difference)> {
        let reference = &self.settings[0];
        self.settings[s]
            .runs
            .iter()
            .zip(&reference.runs)
            .flat_map(|(v, r)| {
                compare(&r.metrics, &v.metrics, self.tolerance)
                    .into_iter()
                    .map(|d| (v.run.clone(), d))
            })
            .collect()
    }

    /// The `(run, metric)` pairs left out of the comparisons: those a check moves out of the
    /// tolerance, and with [`Study::whole_runs`] every metric of a run that has one.
    pub fn undetermined(&self) -> BTreeSet<(String, String)> {
        let mut out = BTreeSet::new();
        for (s, st) in self.settings.iter().enumerate().skip(1) {
            if !st.setting.check {
                continue;
            }
            for (run, d) in self.differences(s) {
                if !d.within() {
                    out.insert((run, d.metric));
                }
            }
        }
        if self.whole_runs {
            let runs: BTreeSet<String> = out.iter().map(|(r, _)| r.clone()).collect();
            for r in &self.settings[0].runs {
                if runs.contains(&r.run) {
                    out.extend(r.metrics.keys().map(|m| (r.run.clone(), m.clone())));
                }
            }
        }
        out
    }

    /// The runs with a metric left out of the comparisons.
    pub fn runs_left_out(&self) -> BTreeSet<String> {
        self.undetermined().into_iter().map(|(r, _)| r).collect()
    }

    /// The number of metrics of each run (in the order of the runs).
    pub fn metrics_per_run(&self) -> Vec<(String, usize)> {
        self.settings[0]
            .runs
            .iter()
            .map(|r| (r.run.clone(), r.metrics.len()))
            .collect()
    }

    /// The determined metrics of every run of setting `s` against the reference.
    pub fn compared(&self, s: usize) -> Vec<(String, Difference)> {
        let undetermined = self.undetermined();
        self.differences(s)
            .into_iter()
            .filter(|(run, d)| !undetermined.contains(&(run.clone(), d.metric.clone())))
            .collect()
    }

    /// One row per setting, in order.
    pub fn summary(&self) -> Vec<SettingSummary> {
        let undetermined = self.undetermined();
        (0..self.settings.len())
            .map(|s| {
                let all = self.differences(s);
                let outside_all = all.iter().filter(|(_, d)| !d.within()).count();
                let diffs: Vec<(String, Difference)> = all
                    .into_iter()
                    .filter(|(run, d)| !undetermined.contains(&(run.clone(), d.metric.clone())))
                    .collect();
                let outside = diffs.iter().filter(|(_, d)| !d.within()).count();
                let worst = diffs
                    .iter()
                    .max_by(|a, b| a.1.score.total_cmp(&b.1.score))
                    .cloned();
                let runs = &self.settings[s].runs;
                SettingSummary {
                    setting: self.settings[s].setting,
                    evaluations: runs.iter().map(|r| r.evaluations).sum(),
                    seconds: runs.iter().map(|r| r.seconds).sum(),
                    compared: diffs.len(),
                    outside,
                    outside_all,
                    worst,
                    within: outside == 0,
                }
            })
            .collect()
    }
}

/// The candidate setting (not a check) with the fewest evaluations (over every study) among
/// those within tolerance on the determined metrics of every study; the candidates are
/// those of the first study, looked up in the others. `None` if no study is given.
pub fn cheapest(studies: &[Study]) -> Option<Setting> {
    let first = studies.first()?;
    let summaries: Vec<Vec<SettingSummary>> = studies.iter().map(Study::summary).collect();
    let mut best: Option<(u64, Setting)> = None;
    for s in first.settings.iter().filter(|s| !s.setting.check) {
        let mut total = 0;
        let mut ok = true;
        for sum in &summaries {
            match sum.iter().find(|r| r.setting == s.setting) {
                Some(r) if r.within => total += r.evaluations,
                _ => ok = false,
            }
        }
        if ok && best.is_none_or(|(e, _)| total < e) {
            best = Some((total, s.setting));
        }
    }
    best.map(|(_, k)| k)
}

/// A copy of `scenario` at `setting`: its integrator, and its initial coordinates moved by
/// the setting's offset.
pub fn at_setting(scenario: &Scenario, setting: Setting) -> Scenario {
    let mut s = scenario.clone();
    let mut run = s.run.clone().integrator(setting.kind);
    if setting.offset.iter().any(|v| *v != 0.0) {
        let (xi, xi_dot) = split(&run.initial_state());
        run = run.initial(xi + Vector8::from(setting.offset), xi_dot);
    }
    s.run = run;
    s
}

/// The result of `f` and its wall time (s).
fn timed<R>(f: impl FnOnce() -> Result<R, RunError>) -> Result<(R, f64), RunError> {
    let start = Instant::now();
    let r = f()?;
    Ok((r, start.elapsed().as_secs_f64()))
}

/// Every controller of `scenario` at every setting (the first is the reference), in
/// parallel on the current rayon pool. Undetermined metrics are left out one by one.
pub fn study_scenario(
    scenario: &Scenario,
    settings: &[Setting],
    tolerance: Tolerance,
) -> Result<Study, RunError> {
    study_scenario_until(scenario, settings, tolerance, &|| false)
}

/// As [`study_scenario`], asking `should_stop` before each run: once it is true no new
/// run starts, and the study returned is incomplete (its caller, which stopped it, drops
/// it).
pub fn study_scenario_until(
    scenario: &Scenario,
    settings: &[Setting],
    tolerance: Tolerance,
    should_stop: &(dyn Fn() -> bool + Sync),
) -> Result<Study, RunError> {
    let variants: Vec<Scenario> = settings.iter().map(|k| at_setting(scenario, *k)).collect();
    let nc = scenario.controllers.len();
    let jobs: Vec<(usize, usize)> = (0..settings.len())
        .flat_map(|s| (0..nc).map(move |c| (s, c)))
        .collect();
    let samples: Vec<Option<Sample>> = jobs
        .par_iter()
        .map(|&(s, c)| {
            if should_stop() {
                return Ok(None);
            }
            let sc = &variants[s];
            let (r, seconds) = timed(|| sc.run_controller(c))?;
            Ok(Some(Sample {
                run: r.name.clone(),
                metrics: flatten(&r.metrics),
                evaluations: r.result.evaluations,
                seconds,
            }))
        })
        .collect::<Result<_, RunError>>()?;
    Ok(group(
        &scenario.name,
        settings,
        samples.into_iter().flatten().collect(),
        nc,
        tolerance,
        false,
    ))
}

fn group(
    source: &str,
    settings: &[Setting],
    samples: Vec<Sample>,
    per_setting: usize,
    tolerance: Tolerance,
    whole_runs: bool,
) -> Study {
    let mut it = samples.into_iter();
    let settings = settings
        .iter()
        .map(|k| SettingRuns {
            setting: *k,
            runs: it.by_ref().take(per_setting).collect(),
        })
        .collect();
    Study {
        source: source.to_string(),
        tolerance,
        whole_runs,
        settings,
    }
}

/// The cases `cases` of a campaign, every controller on each, at every setting (the first
/// is the reference), in parallel on the current rayon pool. `build` makes case `i` from
/// its generator as for [`Campaign::run_range_with`]; the case's scenario is then run at
/// each setting. What is compared is what the campaign reports of each run
/// ([`record_metrics`]); a run with an undetermined metric is left out as a whole. An
/// invalid case is kept as a run whose only metric is its reason.
pub fn study_campaign<B>(
    source: &str,
    campaign: &Campaign,
    cases: Range<usize>,
    build: B,
    settings: &[Setting],
    tolerance: Tolerance,
) -> Result<Study, RunError>
where
    B: Fn(usize, &mut ChaCha8Rng) -> Result<Case, InvalidCase> + Sync,
{
    study_campaign_until(source, campaign, cases, build, settings, tolerance, &|| {
        false
    })
}

/// As [`study_campaign`], asking `should_stop` before each run: once it is true no new run
/// starts, and the study returned is incomplete (its caller, which stopped it, drops it).
pub fn study_campaign_until<B>(
    source: &str,
    campaign: &Campaign,
    cases: Range<usize>,
    build: B,
    settings: &[Setting],
    tolerance: Tolerance,
    should_stop: &(dyn Fn() -> bool + Sync),
) -> Result<Study, RunError>
where
    B: Fn(usize, &mut ChaCha8Rng) -> Result<Case, InvalidCase> + Sync,
{
    let jobs = CampaignJobs {
        source,
        controllers: campaign.controllers().len(),
        cases,
        settings,
        tolerance,
    };
    jobs.study(
        &|setting, i, c| campaign_sample(campaign, &build, setting, i, c),
        should_stop,
    )
}

/// What one run of a campaign's study gives: controller `c` on case `i` at a setting.
type CampaignSampler<'a> = dyn Fn(Setting, usize, usize) -> Result<Sample, RunError> + Sync + 'a;

/// The jobs of a campaign's study: every controller on every case at every setting.
struct CampaignJobs<'a> {
    /// The source's name.
    source: &'a str,
    /// The number of controllers of each case.
    controllers: usize,
    /// The cases studied.
    cases: Range<usize>,
    /// The settings, the reference first.
    settings: &'a [Setting],
    /// The per-run tolerance.
    tolerance: Tolerance,
}

impl CampaignJobs<'_> {
    /// Every job run by `sample`, in parallel on the current rayon pool, `should_stop`
    /// asked before each: the study of the source, whose runs are whole units. The one loop
    /// of \[P\]'s campaigns and of robot campaigns.
    fn study(
        &self,
        sample: &CampaignSampler<'_>,
        should_stop: &(dyn Fn() -> bool + Sync),
    ) -> Result<Study, RunError> {
        let nc = self.controllers;
        let per_setting = self.cases.len() * nc;
        let jobs: Vec<(usize, usize, usize)> = (0..self.settings.len())
            .flat_map(|s| {
                self.cases
                    .clone()
                    .flat_map(move |i| (0..nc).map(move |c| (s, i, c)))
            })
            .collect();
        let samples: Vec<Option<Sample>> = jobs
            .par_iter()
            .map(|&(s, i, c)| {
                if should_stop() {
                    return Ok(None);
                }
                sample(self.settings[s], i, c).map(Some)
            })
            .collect::<Result<_, RunError>>()?;
        Ok(group(
            self.source,
            self.settings,
            samples.into_iter().flatten().collect(),
            per_setting,
            self.tolerance,
            true,
        ))
    }
}

/// The sample of case `i` / controller `name` that could not be built: its only metric is
/// the reason.
fn invalid_sample(i: usize, name: &str, reason: String) -> Sample {
    let mut metrics = FlatMetrics::new();
    metrics.insert("invalid".into(), Leaf::Text(reason));
    Sample {
        run: format!("case {i} / {name}"),
        metrics,
        evaluations: 0,
        seconds: 0.0,
    }
}

/// Controller `c` on case `i` of a campaign at `setting`.
fn campaign_sample<B>(
    campaign: &Campaign,
    build: &B,
    setting: Setting,
    i: usize,
    c: usize,
) -> Result<Sample, RunError>
where
    B: Fn(usize, &mut ChaCha8Rng) -> Result<Case, InvalidCase> + Sync,
{
    let name = &campaign.controllers()[c];
    let run = format!("case {i} / {name}");
    let mut case = match build(i, &mut campaign.case_rng(i)) {
        Ok(case) => case,
        Err(e) => return Ok(invalid_sample(i, name, e.reason)),
    };
    let sc = at_setting(&case.scenario, setting);
    let own = sc.controllers.len();
    let (r, seconds) = timed(|| {
        if c < own {
            sc.run_controller(c)
        } else {
            match case.custom.get_mut(c - own) {
                Some(ctl) => sc.run_with(ctl.as_mut()),
                None => Err(RunError::NoSuchController(c)),
            }
        }
    })?;
    let record = campaign.record(i, name, &sc, &r, case.values);
    Ok(Sample {
        run,
        metrics: record_metrics(&record, &r),
        evaluations: r.result.evaluations,
        seconds,
    })
}

/// What a campaign of \[P\]'s robot reports of a run, flattened: `status`, `diverged_at`
/// (s, when it diverged) and the per-run metrics as `run.<name>` (NaN as [`Leaf::Null`]).
pub fn record_metrics(record: &RunRecord, run: &ControllerRun) -> FlatMetrics {
    let names: Vec<String> = RUN_METRICS.iter().map(|n| n.to_string()).collect();
    flat_record(record, &names, &run.result.status)
}

/// A campaign's record of a run that ended with `status`, flattened as [`record_metrics`]
/// does, its metrics named `names` (the campaign's [`Campaign::metric_columns`]).
pub fn flat_record(record: &RunRecord, names: &[String], status: &RunStatus) -> FlatMetrics {
    let mut metrics = FlatMetrics::new();
    metrics.insert(
        "status".into(),
        Leaf::Text(record.status.as_str().to_string()),
    );
    if let RunStatus::Diverged { t, .. } = *status {
        metrics.insert("diverged_at".into(), Leaf::Number(t));
    }
    for (k, v) in names.iter().zip(&record.metrics) {
        let leaf = if v.is_finite() {
            Leaf::Number(*v)
        } else {
            Leaf::Null
        };
        metrics.insert(format!("run.{k}"), leaf);
    }
    metrics
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(pairs: &[(&str, Leaf)]) -> FlatMetrics {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect()
    }

    #[test]
    fn tolerance_is_relative_or_absolute_near_zero() {
        let tol = Tolerance::default();
        let r = flat(&[
            ("big", Leaf::Number(10.0)),
            ("small", Leaf::Number(1e-5)),
            ("zero", Leaf::Number(0.0)),
        ]);
        let ok = flat(&[
            ("big", Leaf::Number(10.009)),
            ("small", Leaf::Number(1.09e-5)),
            ("zero", Leaf::Number(-1e-6)),
        ]);
        assert!(compare(&r, &ok, tol).iter().all(|d| d.within()));
        let bad = flat(&[
            ("big", Leaf::Number(10.011)),
            ("small", Leaf::Number(1e-5 + 1.01e-6)),
            ("zero", Leaf::Number(2e-6)),
        ]);
        let d = compare(&r, &bad, tol);
        assert!(d.iter().all(|d| !d.within()), "{d:?}");
        assert!((d[0].rel - 1.1e-3).abs() < 1e-9, "{:?}", d[0]);
        assert_eq!(d[2].rel, f64::INFINITY);
    }

    #[test]
    fn text_and_missing_values_must_match() {
        let tol = Tolerance::default();
        let r = flat(&[("s", Leaf::Text("completed".into())), ("t", Leaf::Null)]);
        assert!(compare(&r, &r, tol).iter().all(|d| d.within()));
        let other = flat(&[
            ("s", Leaf::Text("diverged".into())),
            ("u", Leaf::Number(1.0)),
        ]);
        let d = compare(&r, &other, tol);
        // s differs; t is missing in `other` but Null in both; u is missing in `r`.
        assert_eq!(d.len(), 3);
        assert!(!d[0].within() && d[1].within() && !d[2].within(), "{d:?}");
    }

    #[test]
    fn settings_step_divides_the_period() {
        let s = settings(0.01);
        assert_eq!(s[0], REFERENCE_SETTING);
        assert!(s[1..7].iter().all(|c| c.check) && s[7..].iter().all(|c| !c.check));
        let steps: Vec<f64> = s
            .iter()
            .filter_map(|k| match k.kind {
                IntegratorKind::Rk4 { step } if !k.check => Some(step),
                _ => None,
            })
            .collect();
        assert_eq!(steps, vec![1e-3, 2e-3, 2.5e-3, 5e-3, 10e-3]);
        // 4 ms: of the coarser steps, only 2 ms divides it.
        let n_rk4 = settings(0.004)
            .iter()
            .filter(|k| !k.check && matches!(k.kind, IntegratorKind::Rk4 { .. }))
            .count();
        assert_eq!(n_rk4, 2);
        assert_eq!(s[1].label(), "RK4 0.5 ms");
        assert_eq!(s[2].label(), "DP45 tol 1e-12");
        assert_eq!(s[3].label(), "RK4 1 ms, xi(0) + 1e-15 [++++++++]");
        assert_eq!(s[6].label(), "RK4 1 ms, xi(0) + 1e-15 [-+-+-+-+]");
        assert_eq!(s[9].label(), "RK4 5 ms");
        assert_eq!(s[11].label(), "DP45 tol 1e-6");
    }

    fn sample(run: &str, m: f64, n: f64, evaluations: u64) -> Sample {
        Sample {
            run: run.into(),
            metrics: flat(&[("m", Leaf::Number(m)), ("n", Leaf::Number(n))]),
            evaluations,
            seconds: 0.0,
        }
    }

    /// Runs A and B, metrics m and n (all 1 in the reference): the check moves B.n to
    /// `check_bn`; the coarse setting gives A.m and B.n.
    fn study(check_bn: f64, coarse_am: f64, coarse_bn: f64) -> Study {
        let coarse = Setting::candidate(IntegratorKind::Rk4 { step: 5e-3 });
        let setting = |setting: Setting, am, bn| {
            let n = match setting.kind {
                IntegratorKind::Rk4 { step } => (0.04 / step) as u64,
                _ => 0,
            };
            SettingRuns {
                setting,
                runs: vec![sample("A", am, 1.0, n), sample("B", 1.0, bn, n)],
            }
        };
        let [c1, c2, c3, ..] = checks(0.01);
        Study {
            source: "s".into(),
            tolerance: Tolerance::default(),
            whole_runs: false,
            settings: vec![
                setting(REFERENCE_SETTING, 1.0, 1.0),
                setting(c1, 1.0, 1.0),
                setting(c2, 1.0, check_bn),
                setting(c3, 1.0, 1.0),
                setting(coarse, coarse_am, coarse_bn),
            ],
        }
    }

    #[test]
    fn metrics_a_check_moves_are_left_out() {
        let coarse = Setting::candidate(IntegratorKind::Rk4 { step: 5e-3 });
        // Every metric determined: the coarse setting's 2 % on B.n counts.
        let st = study(1.0005, 1.0, 1.02);
        assert!(st.undetermined().is_empty());
        let sum = st.summary();
        assert!(sum[1].within && !sum[4].within);
        assert_eq!((sum[4].outside, sum[4].compared), (1, 4));
        assert_eq!(cheapest(std::slice::from_ref(&st)), Some(REFERENCE_SETTING));
        // B.n undetermined (a check moves it by 1 %): the other three are compared.
        let st = study(1.01, 1.0005, 1.02);
        let expected: BTreeSet<(String, String)> = [("B".to_string(), "n".to_string())].into();
        assert_eq!(st.undetermined(), expected);
        let sum = st.summary();
        assert!(sum[4].within, "{:?}", sum[4]);
        assert_eq!((sum[4].compared, sum[4].outside_all), (3, 1));
        assert_eq!(cheapest(std::slice::from_ref(&st)), Some(coarse));
        // ... but a difference on a determined metric still counts,
        let st = study(1.01, 1.002, 1.0);
        assert!(!st.summary()[4].within);
        // and with whole runs left out, B.m is left out with B.n.
        let mut st = study(1.01, 1.0, 1.0);
        st.settings[4].runs[1]
            .metrics
            .insert("m".into(), Leaf::Number(2.0));
        assert!(!st.summary()[4].within);
        st.whole_runs = true;
        assert_eq!(st.runs_left_out().len(), 1);
        assert!(st.summary()[4].within);
        assert_eq!(st.summary()[4].compared, 2);
    }
}
