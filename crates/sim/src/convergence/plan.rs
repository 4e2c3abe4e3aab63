//! A whole convergence study as one operation: scenarios and cases of campaigns, each
//! studied at every setting, then the table of every metric ([`ConvergenceResult::rows`])
//! and the conclusion ([`ConvergenceResult::conclusion`]): the candidate settings within
//! tolerance on every source, cheapest first.

use super::{
    campaign_statistics, settings, statistics_settings, study_campaign_until,
    study_robot_campaign_until, study_scenario_until, CampaignStatistics, Leaf, Setting,
    SettingSummary, Study, Tolerance, REFERENCE_SETTING,
};
use crate::campaign::{Campaign, Case, InvalidCase, RobotCase};
use crate::robot_scenario::RobotControllerFactory;
use crate::scenario::{RunError, Scenario};
use rand_chacha::ChaCha8Rng;
use std::ops::Range;

/// Builds case `i` of a campaign from its generator (as for
/// [`Campaign::run_range_with`]).
pub type CaseBuilder =
    Box<dyn Fn(usize, &mut ChaCha8Rng) -> Result<Case, InvalidCase> + Send + Sync>;

/// Builds case `i` of a campaign on a robot from its generator (as for
/// [`Campaign::run_robot_jobs_with`]).
pub type RobotCaseBuilder =
    Box<dyn Fn(usize, &mut ChaCha8Rng) -> Result<RobotCase, InvalidCase> + Send + Sync>;

/// How a campaign source makes its cases: of \[P\]'s robot, or of a robot file's robot with
/// the factory of its controllers.
pub enum Cases {
    /// Cases of \[P\]'s robot.
    Paper(CaseBuilder),
    /// Cases of a robot file's robot; the campaign's runner names its metrics
    /// ([`Campaign::robot_metrics`]).
    Robot(RobotCaseBuilder, RobotControllerFactory),
}

/// The first cases of a campaign, as one source of a study.
pub struct CampaignCases {
    /// The campaign's name.
    pub name: String,
    /// The runner: seeds, controllers, envelope.
    pub campaign: Campaign,
    /// The cases studied.
    pub cases: Range<usize>,
    /// The control period of its base scenario (s), which every case shares.
    pub control_period: f64,
    /// Makes a case from its generator.
    pub build: Cases,
}

impl CampaignCases {
    /// `paper-robustness (cases 0-7)`: the name of the source in the tables.
    pub fn source(&self) -> String {
        format!(
            "{} (cases {}-{})",
            self.name,
            self.cases.start,
            self.cases.end.saturating_sub(1)
        )
    }
}

/// One source of a study: a scenario (every controller of it), or cases of a campaign.
pub enum StudySource {
    /// A scenario; undetermined metrics are left out one by one.
    Scenario(Box<Scenario>),
    /// Cases of a campaign; a run with an undetermined metric is left out as a whole.
    Campaign(Box<CampaignCases>),
}

impl StudySource {
    /// Studies this source at the [`settings`] of its control period, in parallel on the
    /// current rayon pool; `should_stop` is asked before each run.
    pub fn study(
        &self,
        tolerance: Tolerance,
        should_stop: &(dyn Fn() -> bool + Sync),
    ) -> Result<Study, RunError> {
        self.study_with(None, tolerance, should_stop)
    }

    /// As [`StudySource::study`]; a campaign at `campaign_settings` when given (the
    /// reference first) instead of the [`settings`] of its control period.
    pub fn study_with(
        &self,
        campaign_settings: Option<&[Setting]>,
        tolerance: Tolerance,
        should_stop: &(dyn Fn() -> bool + Sync),
    ) -> Result<Study, RunError> {
        match self {
            StudySource::Scenario(sc) => {
                study_scenario_until(sc, &settings(sc.control_period()), tolerance, should_stop)
            }
            StudySource::Campaign(c) => {
                let at = campaign_settings
                    .map_or_else(|| settings(c.control_period), <[Setting]>::to_vec);
                let (source, cases) = (c.source(), c.cases.clone());
                match &c.build {
                    Cases::Paper(build) => study_campaign_until(
                        &source,
                        &c.campaign,
                        cases,
                        build,
                        &at,
                        tolerance,
                        should_stop,
                    ),
                    Cases::Robot(build, factory) => study_robot_campaign_until(
                        &source,
                        &c.campaign,
                        (cases, build, *factory),
                        &at,
                        tolerance,
                        should_stop,
                    ),
                }
            }
        }
    }
}

/// A convergence study of several sources, compared with one [`Tolerance`].
pub struct ConvergenceStudy {
    /// The sources, studied in order.
    pub sources: Vec<StudySource>,
    /// When a metric agrees with its reference value.
    pub tolerance: Tolerance,
    /// The settings of every campaign source (the reference first, then checks and
    /// candidates), instead of the [`settings`] of its control period; scenarios always run
    /// at their [`settings`].
    pub campaign_settings: Option<Vec<Setting>>,
}

impl ConvergenceStudy {
    /// A study of `sources` at the default tolerance.
    pub fn new(sources: Vec<StudySource>) -> ConvergenceStudy {
        ConvergenceStudy {
            sources,
            tolerance: Tolerance::default(),
            campaign_settings: None,
        }
    }

    /// Runs every campaign at the settings of its statistics rule only
    /// ([`statistics_settings`] of the first campaign's control period) instead of every
    /// setting; scenarios still run at all their settings.
    pub fn statistics_only(&mut self) {
        self.campaign_settings = self.sources.iter().find_map(|s| match s {
            StudySource::Campaign(c) => Some(statistics_settings(c.control_period)),
            StudySource::Scenario(_) => None,
        });
    }

    /// Runs every source in order (each in parallel on the current rayon pool), calling
    /// `each` with each source's study as it ends.
    pub fn run(&self, each: &mut dyn FnMut(&Study)) -> Result<ConvergenceResult, RunError> {
        match self.run_until(each, &|| false)? {
            Some(r) => Ok(r),
            None => unreachable!("a study that is never stopped ends"),
        }
    }

    /// As [`ConvergenceStudy::run`], asking `should_stop` before each run: once it is true
    /// no new run starts and the study ends with `None` when the runs in flight have.
    pub fn run_until(
        &self,
        each: &mut dyn FnMut(&Study),
        should_stop: &(dyn Fn() -> bool + Sync),
    ) -> Result<Option<ConvergenceResult>, RunError> {
        let mut studies = Vec::new();
        for s in &self.sources {
            let st = s.study_with(
                self.campaign_settings.as_deref(),
                self.tolerance,
                should_stop,
            )?;
            if should_stop() {
                return Ok(None);
            }
            each(&st);
            studies.push(st);
        }
        Ok(Some(ConvergenceResult {
            tolerance: self.tolerance,
            studies,
        }))
    }
}

/// What a convergence study found: every source's [`Study`].
#[derive(Debug, Clone)]
pub struct ConvergenceResult {
    /// The tolerance of the comparisons.
    pub tolerance: Tolerance,
    /// One study per source, in order.
    pub studies: Vec<Study>,
}

/// One metric of one run at one setting against the reference: a row of
/// `convergence.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The source: a scenario's name, or a campaign's with its cases.
    pub source: String,
    /// The setting's label ([`Setting::label`]).
    pub integrator: String,
    /// The run: a controller's name, or `case 3 / TSM`.
    pub run: String,
    /// Evaluations of the forward dynamics in the run.
    pub evaluations: u64,
    /// Wall time of the run (s).
    pub seconds: f64,
    /// The metric's path.
    pub metric: String,
    /// Its value in the reference run.
    pub reference: Leaf,
    /// Its value at the setting.
    pub value: Leaf,
    /// `|value - reference|` (the metric's unit; infinite when they cannot be compared).
    pub abs_diff: f64,
    /// `|value - reference| / |reference|`.
    pub rel_diff: f64,
    /// Whether it agrees within the tolerance.
    pub within: bool,
}

/// A candidate setting within tolerance on every source.
#[derive(Debug, Clone, PartialEq)]
pub struct Cheaper {
    /// The setting.
    pub setting: Setting,
    /// Its evaluations over every run of every source.
    pub evaluations: u64,
    /// Its evaluations over the reference's.
    pub ratio: f64,
}

/// The conclusion of a study: which settings can replace the reference.
#[derive(Debug, Clone)]
pub struct Conclusion {
    /// The tolerance of the comparisons.
    pub tolerance: Tolerance,
    /// The reference setting.
    pub reference: Setting,
    /// The candidates (not the reference, no check) within tolerance on every compared
    /// metric of every source, cheapest first; the candidates are the first source's.
    pub cheaper: Vec<Cheaper>,
    /// The runs compared: every run of a scenario, the reproducible runs of a campaign.
    pub compared_runs: usize,
    /// Per source: its name, its runs per setting and its summary, setting by setting.
    pub sources: Vec<(String, usize, Vec<SettingSummary>)>,
}

impl ConvergenceResult {
    /// Every metric of every run at every setting, source by source, setting by setting:
    /// the rows of `convergence.csv`.
    pub fn rows(&self) -> Vec<Row> {
        let mut out = Vec::new();
        for st in &self.studies {
            for (s, setting) in st.settings.iter().enumerate() {
                let label = setting.setting.label();
                for (run, d) in st.differences(s) {
                    // Every difference belongs to a run of its setting.
                    let Some(sample) = setting.runs.iter().find(|r| r.run == run) else {
                        continue;
                    };
                    out.push(Row {
                        source: st.source.clone(),
                        integrator: label.clone(),
                        run,
                        evaluations: sample.evaluations,
                        seconds: sample.seconds,
                        within: d.within(),
                        metric: d.metric,
                        reference: d.reference,
                        value: d.value,
                        abs_diff: d.abs,
                        rel_diff: d.rel,
                    });
                }
            }
        }
        out
    }

    /// Evaluations of `setting` over every source.
    fn total(&self, setting: Setting) -> u64 {
        self.studies
            .iter()
            .flat_map(|s| s.summary())
            .filter(|r| r.setting == setting)
            .map(|r| r.evaluations)
            .sum()
    }

    /// The candidates within tolerance everywhere, cheapest first (see [`Conclusion`]).
    fn cheaper(&self) -> Vec<Cheaper> {
        let reference = self.total(REFERENCE_SETTING) as f64;
        let summaries: Vec<_> = self.studies.iter().map(Study::summary).collect();
        let mut ok: Vec<Cheaper> = self
            .studies
            .first()
            .map(|first| {
                first
                    .settings
                    .iter()
                    .map(|s| s.setting)
                    .filter(|s| !s.check && *s != REFERENCE_SETTING)
                    .filter(|s| {
                        summaries
                            .iter()
                            .all(|sum| sum.iter().any(|r| r.setting == *s && r.within))
                    })
                    .map(|s| {
                        let evaluations = self.total(s);
                        Cheaper {
                            setting: s,
                            evaluations,
                            ratio: evaluations as f64 / reference,
                        }
                    })
                    .collect()
            })
            .unwrap_or_default();
        ok.sort_by_key(|c| c.evaluations);
        ok
    }

    /// Each campaign source's statistics and verdicts (see [`campaign_statistics`]), in the
    /// order of the sources; scenario sources have none.
    pub fn statistics(&self) -> Vec<CampaignStatistics> {
        self.studies
            .iter()
            .filter_map(campaign_statistics)
            .collect()
    }

    /// The conclusion: the settings that can replace the reference, and each source's
    /// summary.
    pub fn conclusion(&self) -> Conclusion {
        let compared_runs = self
            .studies
            .iter()
            .map(|st| {
                let n = st.settings[0].runs.len();
                if st.whole_runs {
                    n - st.runs_left_out().len()
                } else {
                    n
                }
            })
            .sum();
        Conclusion {
            tolerance: self.tolerance,
            reference: REFERENCE_SETTING,
            cheaper: self.cheaper(),
            compared_runs,
            sources: self
                .studies
                .iter()
                .map(|st| (st.source.clone(), st.settings[0].runs.len(), st.summary()))
                .collect(),
        }
    }
}
