//! Monte Carlo campaigns in code: N cases, each a [`Scenario`] (and any controllers built in
//! code) made by a function of the case's index and its own seeded generator, every
//! controller flown on every case, in parallel; one [`RunRecord`] per (case, controller)
//! with the campaign's per-run metrics and the tracking-error envelope.
//!
//! Reproducibility: case `i` draws from `ChaCha8Rng::seed_from_u64(run_seed(seed, i))`,
//! whatever the number of threads or the shard that runs it, and records come in the order
//! of (case, controller). `uam-config` builds its TOML campaigns on this runner.
//!
//! ```
//! use rand::Rng;
//! use uam_control::{ControllerConfig, LawKind};
//! use uam_model::{Model, Params};
//! use uam_sim::campaign::{Campaign, Case, CaseStatus};
//! use uam_sim::{Run, Scenario};
//!
//! let campaign = Campaign::new(4, 7, vec!["PD".into()]);
//! let records = campaign.run_with(|_i, rng| {
//!     let mass = rng.random_range(0.0..0.05); // kg, at 0.5 s
//!     let params = Params::default();
//!     let run = Run::new(Model::new(&params)).duration(1.0).payload(0.5, mass);
//!     let scenario = Scenario::new("sweep", run)
//!         .controller_config(ControllerConfig::new("PD", LawKind::Pd), params);
//!     Ok(Case::new(scenario, vec![format!("{mass}")]))
//! });
//! assert_eq!(records.len(), 4);
//! assert!(records.iter().all(|r| r.status == CaseStatus::Completed));
//! ```

use crate::robot_run::RobotRun;
use crate::robot_scenario::{RobotControllerFactory, RobotControllerRun, RobotScenario};
use crate::run::RunStatus;
use crate::scenario::{ControllerRun, RunError, Scenario};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// How many jobs of a campaign run together in lockstep ([`crate::Run::simulate_lockstep`]):
/// the four `f64` lanes of an AVX2 register.
pub const LOCKSTEP: usize = 4;

/// How many consecutive jobs of `jobs` fly together on the current rayon pool: up to
/// [`LOCKSTEP`] where the forward dynamics has SIMD lanes (the AVX2+FMA copy), as many as
/// keep every thread busy (`ceil(jobs / threads)`); one on the portable copy, where a group
/// would only run its jobs one after the other and take parallelism away.
///
/// **Choice:** groups never smaller than needed to fill the threads: 8 jobs on 8 threads run
/// one per thread rather than two groups of four on two threads.
pub fn lockstep_group(jobs: usize) -> usize {
    if uam_model::hot_path() != uam_model::HotPath::Fma {
        return 1;
    }
    jobs.div_ceil(rayon::current_num_threads().max(1))
        .clamp(1, LOCKSTEP)
}
use std::ops::Range;
use uam_control::{Controller, RobotController};

/// SplitMix64 finalizer: decorrelates the seeds of neighbouring runs.
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E3779B97F4A7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
    z ^ (z >> 31)
}

/// Seed of case `i` of a campaign of seed `seed`.
pub fn run_seed(seed: u64, i: usize) -> u64 {
    splitmix64(seed ^ splitmix64(i as u64))
}

/// Names of the per-run metrics, in the columns of `runs.csv`.
pub const RUN_METRICS: [&str; 10] = [
    "pos_rmse",
    "pos_max_steady",
    "pos_rmse_payload",
    "pos_max_payload",
    "joint_rmse",
    "joint_rmse_payload",
    "rotor_tv",
    "hf_share",
    "effort_rotors",
    "time_at_limit",
];

/// Units of [`RUN_METRICS`].
pub const RUN_METRIC_UNITS: [&str; 10] =
    ["m", "m", "m", "m", "rad", "rad", "N/s", "-", "N^2 s", "s"];

/// How one run of a campaign ended. The details (the time and cause of a divergence, the
/// rule an invalid case breaks) are in [`RunRecord::reason`], as text: records are also read
/// back from `runs.csv` (shards, merges), where only the text is kept.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum CaseStatus {
    /// Ran to the end.
    Completed,
    /// Stopped early (see the reason).
    Diverged,
    /// The sampled case breaks a rule and was not run.
    Invalid,
}

impl CaseStatus {
    /// `completed`, `diverged` or `invalid`, as in `runs.csv`.
    pub fn as_str(&self) -> &'static str {
        match self {
            CaseStatus::Completed => "completed",
            CaseStatus::Diverged => "diverged",
            CaseStatus::Invalid => "invalid",
        }
    }

    /// The status of a run.
    pub fn of(status: &RunStatus) -> CaseStatus {
        match status {
            RunStatus::Completed => CaseStatus::Completed,
            RunStatus::Diverged { .. } => CaseStatus::Diverged,
        }
    }
}

impl std::str::FromStr for CaseStatus {
    type Err = String;
    fn from_str(s: &str) -> Result<CaseStatus, String> {
        match s {
            "completed" => Ok(CaseStatus::Completed),
            "diverged" => Ok(CaseStatus::Diverged),
            "invalid" => Ok(CaseStatus::Invalid),
            other => Err(format!(
                "unknown status {other:?} (completed, diverged or invalid)"
            )),
        }
    }
}

impl std::fmt::Display for CaseStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One run of a campaign: one case, one controller.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRecord {
    /// Index of the case (0-based).
    pub run: usize,
    /// Controller name.
    pub controller: String,
    /// The sampled values, in the order of the variations, as TOML text.
    pub values: Vec<String>,
    /// How the run ended.
    pub status: CaseStatus,
    /// Why it did not complete (empty when it did).
    pub reason: String,
    /// The values of [`RUN_METRICS`] (NaN where undefined, e.g. no payload).
    pub metrics: Vec<f64>,
    /// Position error norm every `envelope_period` (m); NaN after a divergence.
    pub envelope: Vec<f64>,
}

/// One case of a campaign: the scenario its controllers fly, the controllers built in code
/// that fly it after the scenario's own, and the sampled values shown in `runs.csv`.
pub struct Case {
    /// The scenario of this case (its controllers come first).
    pub scenario: Scenario,
    /// Controllers built in code, flown after the scenario's, in this order.
    pub custom: Vec<Box<dyn Controller>>,
    /// The sampled values, as text, in the order of the campaign's varied quantities.
    pub values: Vec<String>,
}

impl Case {
    /// A case of `scenario` with the sampled `values`, no controller built in code.
    pub fn new(scenario: Scenario, values: Vec<String>) -> Case {
        Case {
            scenario,
            custom: Vec::new(),
            values,
        }
    }

    /// Adds a controller built in code.
    pub fn with_controller(mut self, controller: Box<dyn Controller>) -> Case {
        self.custom.push(controller);
        self
    }
}

/// A case that could not be built (its sampled values break a rule): it is recorded as
/// [`CaseStatus::Invalid`] for every controller.
#[derive(Debug, Clone, PartialEq)]
pub struct InvalidCase {
    /// The sampled values, as text.
    pub values: Vec<String>,
    /// Why the case is invalid.
    pub reason: String,
}

/// A Monte Carlo campaign of `runs` cases flown by the named controllers.
#[derive(Debug, Clone, PartialEq)]
pub struct Campaign {
    runs: usize,
    seed: u64,
    controllers: Vec<String>,
    envelope_period: f64,
    /// For a campaign of a robot: its channels and the metric windows beside the whole run,
    /// which name its metrics ([`robot_metric_columns`]); `None` for \[P\]'s
    /// ([`RUN_METRICS`]).
    robot: Option<(Vec<String>, Vec<String>)>,
    /// Whether a robot's cases fly in lockstep groups ([`Campaign::robot_lockstep`]).
    robot_lockstep: bool,
}

impl Campaign {
    /// `runs` cases of seed `seed`, each flown by `controllers` (the names of the case's
    /// controllers in order: the scenario's, then those built in code). The envelope is
    /// sampled every 0.25 s.
    pub fn new(runs: usize, seed: u64, controllers: Vec<String>) -> Campaign {
        Campaign {
            runs,
            seed,
            controllers,
            envelope_period: 0.25,
            robot: None,
            robot_lockstep: true,
        }
    }

    /// A campaign of a robot of channels `channels` (`x` ... `psi`, then the joints), its
    /// metrics taken over the whole run and the windows named `windows`
    /// ([`robot_metric_columns`]); its cases run by [`Campaign::run_robot_jobs_with`].
    pub fn robot_metrics(mut self, channels: &[String], windows: &[String]) -> Campaign {
        self.robot = Some((channels.to_vec(), windows.to_vec()));
        self
    }

    /// The columns of its records' metrics: [`RUN_METRICS`] for \[P\]'s robot, a robot's
    /// [`robot_metric_columns`] after [`Campaign::robot_metrics`].
    pub fn metric_columns(&self) -> Vec<MetricColumn> {
        match &self.robot {
            Some((channels, windows)) => robot_metric_columns(channels, windows),
            None => paper_metric_columns(),
        }
    }

    /// Sampling period of the tracking-error envelope (s).
    pub fn envelope_period(mut self, period: f64) -> Campaign {
        self.envelope_period = period;
        self
    }

    /// Number of cases.
    pub fn runs(&self) -> usize {
        self.runs
    }

    /// The controllers' names.
    pub fn controllers(&self) -> &[String] {
        &self.controllers
    }

    /// The generator of case `i`.
    pub fn case_rng(&self, i: usize) -> ChaCha8Rng {
        ChaCha8Rng::seed_from_u64(run_seed(self.seed, i))
    }

    /// Cases of shard `k` of `n` (1-based `k`, `1 <= k <= n`): a contiguous slice of
    /// `0..runs` (empty for a `k` or `n` out of range).
    pub fn shard_range(&self, k: usize, n: usize) -> Range<usize> {
        if n == 0 || k == 0 || k > n {
            return 0..0;
        }
        let r = self.runs;
        ((k - 1) * r / n)..(k * r / n)
    }

    /// Every case, every controller on each, in parallel on the current rayon pool.
    pub fn run_with<B>(&self, build: B) -> Vec<RunRecord>
    where
        B: Fn(usize, &mut ChaCha8Rng) -> Result<Case, InvalidCase> + Sync,
    {
        self.run_range_with(0..self.runs, build, &|| {})
    }

    /// The cases `range`, every controller on each, in parallel on the current rayon pool;
    /// `build(i, rng)` makes case `i` from its own generator (it is called once per run, so
    /// it must give the same case for the same `i`). `progress` is called once per finished
    /// run. Records come in order of (case, controller), whatever the number of threads.
    pub fn run_range_with<B>(
        &self,
        range: Range<usize>,
        build: B,
        progress: &(dyn Fn() + Sync),
    ) -> Vec<RunRecord>
    where
        B: Fn(usize, &mut ChaCha8Rng) -> Result<Case, InvalidCase> + Sync,
    {
        self.run_jobs_with(&self.jobs(range), build, &|_| progress(), &|| false)
    }

    /// The jobs of the cases `range`: `(case, controller index)` for every controller of
    /// every case, in order of (case, controller).
    pub fn jobs(&self, range: Range<usize>) -> Vec<(usize, usize)> {
        let nc = self.controllers.len();
        range.flat_map(|i| (0..nc).map(move |c| (i, c))).collect()
    }

    /// The given jobs (`(case, controller index)` with the index below the number of
    /// controllers, see [`Campaign::jobs`]) in parallel on
    /// the current rayon pool, with a way to stop early. The jobs run in groups of up to
    /// [`LOCKSTEP`] consecutive jobs, advanced together ([`Run::simulate_lockstep`](crate::Run::simulate_lockstep))
    /// (see [`lockstep_group`] for the size); `should_stop()` is asked before each group starts, and once it says `true` no further
    /// group starts; the groups already running finish. `on_record` is called with each
    /// finished run's record, on the worker thread that ran it, as soon as its group is done
    /// (to journal it, or to count progress). Returns the
    /// records of the jobs that ran, in the order of `jobs`; a job that was not started
    /// because of `should_stop` has no record. A record does not depend on the other jobs,
    /// the number of threads or the order in which jobs run, so a campaign run in parts
    /// (jobs skipped here and run later) gives the same records as one run whole.
    ///
    /// A run in progress is not interrupted: a caller that must react faster than one run
    /// lasts (an interactive session) keeps its own flag and gives up on the result.
    ///
    /// ```
    /// use std::sync::atomic::{AtomicBool, Ordering};
    /// use uam_control::{ControllerConfig, LawKind};
    /// use uam_model::{Model, Params};
    /// use uam_sim::campaign::{Campaign, Case};
    /// use uam_sim::{Run, Scenario};
    ///
    /// let campaign = Campaign::new(6, 1, vec!["PD".into()]);
    /// let stop = AtomicBool::new(false); // set by a signal handler, say
    /// let build = |_i: usize, _rng: &mut _| {
    ///     let params = Params::default();
    ///     let run = Run::new(Model::new(&params)).duration(0.2);
    ///     let sc = Scenario::new("hover", run)
    ///         .controller_config(ControllerConfig::new("PD", LawKind::Pd), params);
    ///     Ok(Case::new(sc, vec![]))
    /// };
    /// // Stop after the first record: with one thread, exactly one group runs (of four jobs
    /// // on the AVX2+FMA path, of one on the portable path).
    /// let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    /// let first = pool.install(|| {
    ///     campaign.run_jobs_with(
    ///         &campaign.jobs(0..6),
    ///         build,
    ///         &|_| stop.store(true, Ordering::SeqCst),
    ///         &|| stop.load(Ordering::SeqCst),
    ///     )
    /// });
    /// assert_eq!(first.len(), pool.install(|| uam_sim::campaign::lockstep_group(6)));
    /// // The rest later: the same records as a whole run.
    /// let rest: Vec<_> = campaign.jobs(0..6).into_iter().filter(|&(i, _)| first.iter().all(|r| r.run != i)).collect();
    /// let mut all = first;
    /// all.extend(campaign.run_jobs_with(&rest, build, &|_| {}, &|| false));
    /// all.sort_by_key(|r| r.run);
    /// // (compared as text: the metrics without a payload are NaN, which is not == NaN)
    /// assert_eq!(format!("{all:?}"), format!("{:?}", campaign.run_with(build)));
    /// ```
    pub fn run_jobs_with<B>(
        &self,
        jobs: &[(usize, usize)],
        build: B,
        on_record: &(dyn Fn(&RunRecord) + Sync),
        should_stop: &(dyn Fn() -> bool + Sync),
    ) -> Vec<RunRecord>
    where
        B: Fn(usize, &mut ChaCha8Rng) -> Result<Case, InvalidCase> + Sync,
    {
        run_groups(
            jobs,
            lockstep_group(jobs.len()),
            &|group| self.run_group(group, &build),
            on_record,
            should_stop,
        )
    }

    /// The records of the jobs `group` (at most [`LOCKSTEP`]), run together by
    /// [`Run::simulate_lockstep`](crate::Run::simulate_lockstep): the same records as
    /// the jobs run one by one (`Scenario::run_controller`, then [`Campaign::record`]).
    fn run_group<B>(&self, group: &[(usize, usize)], build: &B) -> Vec<RunRecord>
    where
        B: Fn(usize, &mut ChaCha8Rng) -> Result<Case, InvalidCase> + Sync,
    {
        // Each job's case and controller, or its record if it cannot run.
        let mut cases: Vec<Result<Case, RunRecord>> = Vec::with_capacity(group.len());
        let mut built: Vec<Option<Box<dyn Controller>>> = Vec::with_capacity(group.len());
        for &(i, c) in group {
            let mut rng = self.case_rng(i);
            let case = match build(i, &mut rng) {
                Ok(case) => case,
                Err(e) => {
                    cases.push(Err(self.invalid(i, c, e.values, e.reason)));
                    built.push(None);
                    continue;
                }
            };
            let own = case.scenario.controllers.len();
            if c < own {
                match case.scenario.controller(c) {
                    Ok(ctl) => built.push(Some(ctl)),
                    Err(e) => {
                        cases.push(Err(self.invalid(i, c, case.values, e.to_string())));
                        built.push(None);
                        continue;
                    }
                }
            } else if c - own < case.custom.len() {
                built.push(None);
            } else {
                let e = RunError::NoSuchController(c);
                cases.push(Err(self.invalid(i, c, case.values, e.to_string())));
                built.push(None);
                continue;
            }
            cases.push(Ok(case));
        }
        // The runnable jobs' runs and controllers, flown together.
        let mut jobs: Vec<(&crate::Run, &mut dyn Controller)> = Vec::with_capacity(group.len());
        let mut names: Vec<String> = Vec::with_capacity(group.len());
        for ((case, ctl), &(_, c)) in cases.iter_mut().zip(built.iter_mut()).zip(group) {
            let Ok(case) = case else { continue };
            let own = case.scenario.controllers.len();
            let controller: &mut dyn Controller = match ctl {
                Some(ctl) => ctl.as_mut(),
                None => case.custom[c - own].as_mut(),
            };
            controller.reset();
            names.push(controller.name().to_string());
            jobs.push((&case.scenario.run, controller));
        }
        let mut results = crate::Run::simulate_lockstep(&mut jobs).into_iter();
        drop(jobs);
        let mut names = names.into_iter();
        cases
            .into_iter()
            .zip(group)
            .map(|(case, &(i, c))| match case {
                Err(record) => record,
                Ok(case) => {
                    let name = names.next().unwrap_or_default();
                    let sc = &case.scenario;
                    match results.next() {
                        Some(Ok(result)) => {
                            let mut r = sc.controller_run(&name, result);
                            if c < sc.controllers.len() {
                                r.config = Some(sc.controllers[c].config.clone());
                            }
                            self.record(i, &self.controllers[c], sc, &r, case.values)
                        }
                        Some(Err(e)) => {
                            self.invalid(i, c, case.values, RunError::from(e).to_string())
                        }
                        None => self.invalid(i, c, case.values, "not run".into()),
                    }
                }
            })
            .collect()
    }

    /// The record of job `(i, c)` that could not run, for `reason`.
    fn invalid(&self, i: usize, c: usize, values: Vec<String>, reason: String) -> RunRecord {
        RunRecord {
            run: i,
            controller: self.controllers[c].clone(),
            values,
            status: CaseStatus::Invalid,
            reason,
            metrics: vec![f64::NAN; self.metric_columns().len()],
            envelope: Vec::new(),
        }
    }

    /// The record of one finished run `r` of case `i` on `sc`.
    pub fn record(
        &self,
        i: usize,
        controller: &str,
        sc: &Scenario,
        r: &ControllerRun,
        values: Vec<String>,
    ) -> RunRecord {
        let m = &r.metrics;
        let win = |w: &str, ch: &str, max: bool| {
            m.windows
                .get(w)
                .and_then(|x| x.get(ch))
                .map_or(f64::NAN, |e| if max { e.max_abs } else { e.rmse })
        };
        let joint = |w: &str| {
            let a = win(w, "eta1", false);
            let b = win(w, "eta2", false);
            ((a * a + b * b) / 2.0).sqrt()
        };
        let rotors = ["u1", "u2", "u3", "u4"];
        let metrics = vec![
            win("full", "position", false),
            win("steady", "position", true),
            win("payload", "position", false),
            win("payload", "position", true),
            joint("full"),
            joint("payload"),
            rotors
                .iter()
                .map(|u| m.chattering[*u].total_variation_per_s)
                .sum(),
            rotors
                .iter()
                .map(|u| m.chattering[*u].hf_power_share)
                .sum::<f64>()
                / 4.0,
            rotors.iter().map(|u| m.effort[*u]).sum(),
            m.time_at_limit,
        ];
        let trace = &r.result.trace;
        // True position error (not what the controller saw through noise or bias), at the
        // envelope's rows only.
        let envelope = self.envelope(sc.control_period(), sc.duration(), |row| {
            let (x, r) = (trace.xi.get(row)?, trace.reference.get(row)?);
            Some(std::array::from_fn(|i| x[i] - r[i]))
        });
        finished(i, controller, values, &r.result.status, metrics, envelope)
    }

    /// The envelope of a run of control period `period` (s) and `duration` (s): the norm of
    /// `error(row)` (m) at every row the envelope samples, NaN past the run's end (`None`).
    fn envelope(
        &self,
        period: f64,
        duration: f64,
        error: impl Fn(usize) -> Option<[f64; 3]>,
    ) -> Vec<f64> {
        let every = (self.envelope_period / period).round().max(1.0) as usize;
        let n_env = (duration / (every as f64 * period)).round() as usize + 1;
        (0..n_env)
            .map(|k| match error(k * every) {
                Some(e) => (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt(),
                None => f64::NAN,
            })
            .collect()
    }

    /// Times of the envelope samples (s) of a scenario of control period `period` (s).
    pub fn envelope_times(&self, period: f64, n: usize) -> Vec<f64> {
        let every = (self.envelope_period / period).round().max(1.0);
        (0..n).map(|k| k as f64 * every * period).collect()
    }
}

/// What runs one group of jobs into their records.
type GroupRunner<'a> = dyn Fn(&[(usize, usize)]) -> Vec<RunRecord> + Sync + 'a;

/// The given jobs in groups of `size` consecutive jobs, the groups in parallel on the
/// current rayon pool, each run by `run_group`; `should_stop()` asked before each group
/// starts, `on_record` called with each record of a finished group. The one loop of
/// [`Campaign::run_jobs_with`] and [`Campaign::run_robot_jobs_with`].
fn run_groups(
    jobs: &[(usize, usize)],
    size: usize,
    run_group: &GroupRunner<'_>,
    on_record: &(dyn Fn(&RunRecord) + Sync),
    should_stop: &(dyn Fn() -> bool + Sync),
) -> Vec<RunRecord> {
    let ran: Vec<Vec<RunRecord>> = jobs
        .par_chunks(size.max(1))
        .map(|group| {
            if should_stop() {
                return Vec::new();
            }
            let records = run_group(group);
            for r in &records {
                on_record(r);
            }
            records
        })
        .collect();
    ran.into_iter().flatten().collect()
}

/// One per-run metric of a campaign's records: its name (the column of `runs.csv`), its
/// unit, and whether the summary tables show it (the others are in `runs.csv` and
/// `summary.json`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MetricColumn {
    /// Name.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Whether `summary.md` shows it.
    pub summary: bool,
}

impl MetricColumn {
    fn new(name: impl Into<String>, unit: &str, summary: bool) -> MetricColumn {
        MetricColumn {
            name: name.into(),
            unit: unit.to_string(),
            summary,
        }
    }
}

/// \[P\]'s columns: [`RUN_METRICS`] and their units; the summary shows all but `joint_rmse`,
/// `hf_share` and `effort_rotors`.
pub fn paper_metric_columns() -> Vec<MetricColumn> {
    RUN_METRICS
        .iter()
        .zip(RUN_METRIC_UNITS)
        .enumerate()
        .map(|(k, (n, u))| MetricColumn::new(*n, u, [0, 1, 2, 3, 5, 6, 9].contains(&k)))
        .collect()
}

/// The metrics of a campaign on a robot of channels `channels` (`x, y, z, phi, theta, psi`,
/// then the joints by name), in the columns of `runs.csv`:
/// - for the whole run and each window of `windows` (suffix `_<window>`, none for the whole
///   run): `pos_rmse` and `pos_max`, the RMS and the largest norm of the base's position
///   error (m), and `tilt_max`, the largest roll or pitch error (rad: the attitude's
///   excursion from the held tilt);
/// - `time_at_limit` (s, any actuator at a limit or the allocation saturated),
///   `effort_rotors` (N^2 s, the sum of the thrusts' efforts) and `rotor_tv` (N/s, the sum
///   of the thrusts' total variations per second);
/// - per channel by name, over the whole run: `<channel>_rmse` and `<channel>_max` (m for
///   `x, y, z`, rad for the others; m for a prismatic joint).
///
/// The summary shows the whole run's, every window's but `steady`'s, and `time_at_limit`.
pub fn robot_metric_columns(channels: &[String], windows: &[String]) -> Vec<MetricColumn> {
    let mut cols = Vec::new();
    for w in std::iter::once("").chain(windows.iter().map(String::as_str)) {
        let (sfx, shown) = match w {
            "" => (String::new(), true),
            "steady" => ("_steady".to_string(), false),
            w => (format!("_{w}"), true),
        };
        cols.push(MetricColumn::new(format!("pos_rmse{sfx}"), "m", shown));
        cols.push(MetricColumn::new(format!("pos_max{sfx}"), "m", shown));
        cols.push(MetricColumn::new(format!("tilt_max{sfx}"), "rad", shown));
    }
    cols.push(MetricColumn::new("time_at_limit", "s", true));
    cols.push(MetricColumn::new("effort_rotors", "N^2 s", false));
    cols.push(MetricColumn::new("rotor_tv", "N/s", false));
    for (i, c) in channels.iter().enumerate() {
        let unit = if i < 3 { "m" } else { "rad" };
        cols.push(MetricColumn::new(format!("{c}_rmse"), unit, false));
        cols.push(MetricColumn::new(format!("{c}_max"), unit, false));
    }
    cols
}

/// One case of a campaign on any robot: the robot scenario its controllers fly and the
/// sampled values shown in `runs.csv`.
pub struct RobotCase {
    /// The scenario of this case.
    pub scenario: RobotScenario,
    /// The sampled values, as text, in the order of the campaign's varied quantities.
    pub values: Vec<String>,
}

impl Campaign {
    /// As [`Campaign::run_jobs_with`], for cases of a robot: `build(i, rng)` makes case `i`
    /// from its own generator, `factory` builds each controller of the case's scenario with
    /// its nominal model. The same seeding, order, parallelism, stopping and journaling; the
    /// jobs run in groups of up to [`LOCKSTEP`] consecutive jobs ([`lockstep_group`]) flown
    /// together by [`RobotRun::simulate_lockstep`], or one by one after
    /// [`Campaign::robot_lockstep`]`(false)`: the same records either way. The records'
    /// metrics are [`Campaign::metric_columns`] (call [`Campaign::robot_metrics`] first).
    pub fn run_robot_jobs_with<B>(
        &self,
        jobs: &[(usize, usize)],
        build: B,
        factory: RobotControllerFactory,
        on_record: &(dyn Fn(&RunRecord) + Sync),
        should_stop: &(dyn Fn() -> bool + Sync),
    ) -> Vec<RunRecord>
    where
        B: Fn(usize, &mut ChaCha8Rng) -> Result<RobotCase, InvalidCase> + Sync,
    {
        let one = |&(i, c): &(usize, usize)| {
            let mut rng = self.case_rng(i);
            let case = match build(i, &mut rng) {
                Ok(case) => case,
                Err(e) => return self.invalid(i, c, e.values, e.reason),
            };
            let sc = &case.scenario;
            // As `RobotScenario::run_controller`, with the metrics the record takes.
            let run = sc.controller(c, factory).and_then(|mut ctl| {
                ctl.reset();
                let result = sc.run.simulate(ctl.as_mut())?;
                let mut r = sc.controller_run_for_record(ctl.name(), result);
                r.config = Some(sc.controllers[c].config.clone());
                Ok(r)
            });
            match run {
                Ok(r) => self.robot_record(i, &self.controllers[c], sc, &r, case.values),
                Err(e) => self.invalid(i, c, case.values, e.to_string()),
            }
        };
        if !self.robot_lockstep {
            return run_groups(
                jobs,
                1,
                &|group| group.iter().map(one).collect(),
                on_record,
                should_stop,
            );
        }
        run_groups(
            jobs,
            lockstep_group(jobs.len()),
            &|group| self.run_robot_group(group, &build, factory),
            on_record,
            should_stop,
        )
    }

    /// The records of the robot jobs `group` (at most [`LOCKSTEP`]), flown together by
    /// [`RobotRun::simulate_lockstep`]: the same records as the jobs run one by one
    /// ([`RobotScenario::run_controller`], then [`Campaign::robot_record`]).
    fn run_robot_group<B>(
        &self,
        group: &[(usize, usize)],
        build: &B,
        factory: RobotControllerFactory,
    ) -> Vec<RunRecord>
    where
        B: Fn(usize, &mut ChaCha8Rng) -> Result<RobotCase, InvalidCase> + Sync,
    {
        // Each job's case and controller, or its record if it cannot run.
        type Job = Result<(RobotCase, Box<dyn RobotController>), RunRecord>;
        let mut cases: Vec<Job> = Vec::with_capacity(group.len());
        for &(i, c) in group {
            cases.push(match build(i, &mut self.case_rng(i)) {
                Err(e) => Err(self.invalid(i, c, e.values, e.reason)),
                Ok(case) => match case.scenario.controller(c, factory) {
                    Ok(ctl) => Ok((case, ctl)),
                    Err(e) => Err(self.invalid(i, c, case.values, e.to_string())),
                },
            });
        }
        let mut jobs: Vec<(&RobotRun, &mut dyn RobotController)> = cases
            .iter_mut()
            .filter_map(|job| job.as_mut().ok())
            .map(|(case, ctl)| {
                ctl.reset();
                let ctl: &mut dyn RobotController = ctl.as_mut();
                (&case.scenario.run, ctl)
            })
            .collect();
        let mut results = RobotRun::simulate_lockstep(&mut jobs).into_iter();
        drop(jobs);
        let mut records = Vec::with_capacity(group.len());
        for (job, &(i, c)) in cases.into_iter().zip(group) {
            let (case, ctl) = match job {
                Ok(job) => job,
                Err(record) => {
                    records.push(record);
                    continue;
                }
            };
            let sc = &case.scenario;
            records.push(match results.next() {
                Some(Ok(result)) => {
                    let mut r = sc.controller_run_for_record(ctl.name(), result);
                    r.config = Some(sc.controllers[c].config.clone());
                    self.robot_record(i, &self.controllers[c], sc, &r, case.values)
                }
                Some(Err(e)) => self.invalid(i, c, case.values, RunError::from(e).to_string()),
                None => self.invalid(i, c, case.values, "not run".into()),
            });
        }
        records
    }

    /// Whether the cases of a robot fly in lockstep groups (`true`, the default) or one by
    /// one ([`Campaign::run_robot_jobs_with`]); the records are the same.
    pub fn robot_lockstep(mut self, on: bool) -> Campaign {
        self.robot_lockstep = on;
        self
    }

    /// The record of one finished run `r` of case `i` of a robot scenario `sc`: the metrics
    /// of [`robot_metric_columns`] (NaN for a window the case lacks) and the envelope of the
    /// base's position error norm, as [`Campaign::record`] has.
    pub fn robot_record(
        &self,
        i: usize,
        controller: &str,
        sc: &RobotScenario,
        r: &RobotControllerRun,
        values: Vec<String>,
    ) -> RunRecord {
        let m = &r.metrics;
        let trace = &r.result.trace;
        let windows: &[String] = self.robot.as_ref().map_or(&[], |(_, w)| w.as_slice());
        let err = |w: &str, ch: &str| m.windows.get(w).and_then(|x| x.get(ch)).copied();
        let rms = |w: &str, ch: &str| err(w, ch).map_or(f64::NAN, |e| e.rmse);
        let max = |w: &str, ch: &str| err(w, ch).map_or(f64::NAN, |e| e.max_abs);
        let mut metrics = Vec::new();
        for w in std::iter::once("full").chain(windows.iter().map(String::as_str)) {
            metrics.push(rms(w, "position"));
            metrics.push(max(w, "position"));
            metrics.push(max(w, "phi").max(max(w, "theta")));
        }
        metrics.push(m.time_at_limit);
        let rotors: Vec<String> = (1..=trace.rotors).map(|k| format!("u{k}")).collect();
        let sum = |f: &dyn Fn(&str) -> f64| rotors.iter().map(|u| f(u)).sum::<f64>();
        metrics.push(sum(&|u| m.effort.get(u).copied().unwrap_or(f64::NAN)));
        metrics.push(sum(&|u| {
            m.chattering
                .get(u)
                .map_or(f64::NAN, |c| c.total_variation_per_s)
        }));
        for c in &trace.channels {
            metrics.push(rms("full", c));
            metrics.push(max("full", c));
        }
        let envelope = self.envelope(sc.control_period(), sc.duration(), |row| {
            (row < trace.len()).then(|| {
                let (x, r) = (trace.row(&trace.xi, row), trace.row(&trace.reference, row));
                std::array::from_fn(|i| x[i] - r[i])
            })
        });
        finished(i, controller, values, &r.result.status, metrics, envelope)
    }
}

/// The record of a run of case `i` that ran to its end or diverged (`status`).
fn finished(
    i: usize,
    controller: &str,
    values: Vec<String>,
    status: &RunStatus,
    metrics: Vec<f64>,
    envelope: Vec<f64>,
) -> RunRecord {
    let reason = match *status {
        RunStatus::Completed => String::new(),
        s @ RunStatus::Diverged { .. } => s.to_string(),
    };
    RunRecord {
        run: i,
        controller: controller.to_string(),
        values,
        status: CaseStatus::of(status),
        reason,
        metrics,
        envelope,
    }
}
