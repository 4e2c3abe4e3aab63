//! Convergence studies of campaigns on any robot: the cases of a robot campaign (built as
//! [`Campaign::run_robot_jobs_with`] builds them) at every setting, each run's record made
//! by the campaign's own [`Campaign::robot_record`] and compared under the robot's metric
//! names ([`Campaign::metric_columns`], `run.arm_elbow_rmse` ...). The same jobs, the same
//! comparison and the same statistics rule as \[P\]'s campaigns.

use super::{flat_record, invalid_sample, timed, CampaignJobs, Sample, Setting, Study, Tolerance};
use crate::campaign::{Campaign, InvalidCase, RobotCase};
use crate::robot_scenario::{RobotControllerFactory, RobotScenario};
use crate::scenario::RunError;
use rand_chacha::ChaCha8Rng;
use std::ops::Range;

/// A copy of the robot scenario `scenario` at `setting`: its integrator, and its initial
/// coordinates moved by the setting's offset, coordinate `k` of the `6 + n` by
/// `offset[k % 8]` (the checks' sign patterns repeat every two coordinates, so they hold on
/// any number of joints).
pub fn at_robot_setting(scenario: &RobotScenario, setting: Setting) -> RobotScenario {
    let mut s = scenario.clone();
    let mut run = s.run.clone().integrator(setting.kind);
    if setting.offset.iter().any(|v| *v != 0.0) {
        let (xi, xi_dot) = run.initial_state();
        let xi: Vec<f64> = xi
            .iter()
            .enumerate()
            .map(|(k, v)| v + setting.offset[k % setting.offset.len()])
            .collect();
        let xi_dot = xi_dot.to_vec();
        run = run.initial(&xi, &xi_dot);
    }
    s.run = run;
    s
}

/// The cases `cases` of a campaign on a robot (`campaign` after
/// [`Campaign::robot_metrics`]), every controller on each (built by `factory` with its
/// nominal model), at every setting (the first is the reference), in parallel on the
/// current rayon pool. `build` makes case `i` from its generator as for
/// [`Campaign::run_robot_jobs_with`]; what is compared is the campaign's record of each run
/// ([`flat_record`] under [`Campaign::metric_columns`]); a run with an undetermined metric
/// is left out as a whole, as in [`super::study_campaign`].
pub fn study_robot_campaign<B>(
    source: &str,
    campaign: &Campaign,
    cases: Range<usize>,
    build: B,
    factory: RobotControllerFactory,
    settings: &[Setting],
    tolerance: Tolerance,
) -> Result<Study, RunError>
where
    B: Fn(usize, &mut ChaCha8Rng) -> Result<RobotCase, InvalidCase> + Sync,
{
    study_robot_campaign_until(
        source,
        campaign,
        (cases, build, factory),
        settings,
        tolerance,
        &|| false,
    )
}

/// As [`study_robot_campaign`] (the cases, their builder and the controllers' factory as
/// one argument), asking `should_stop` before each run: once it is true no new run starts,
/// and the study returned is incomplete (its caller, which stopped it, drops it).
pub fn study_robot_campaign_until<B>(
    source: &str,
    campaign: &Campaign,
    (cases, build, factory): (Range<usize>, B, RobotControllerFactory),
    settings: &[Setting],
    tolerance: Tolerance,
    should_stop: &(dyn Fn() -> bool + Sync),
) -> Result<Study, RunError>
where
    B: Fn(usize, &mut ChaCha8Rng) -> Result<RobotCase, InvalidCase> + Sync,
{
    let names: Vec<String> = campaign
        .metric_columns()
        .into_iter()
        .map(|c| c.name)
        .collect();
    let jobs = CampaignJobs {
        source,
        controllers: campaign.controllers().len(),
        cases,
        settings,
        tolerance,
    };
    jobs.study(
        &|setting, i, c| {
            let name = &campaign.controllers()[c];
            let case = match build(i, &mut campaign.case_rng(i)) {
                Ok(case) => case,
                Err(e) => return Ok(invalid_sample(i, name, e.reason)),
            };
            let sc = at_robot_setting(&case.scenario, setting);
            let (r, seconds) = timed(|| sc.run_controller(c, factory))?;
            let record = campaign.robot_record(i, name, &sc, &r, case.values);
            Ok(Sample {
                run: format!("case {i} / {name}"),
                metrics: flat_record(&record, &names, &r.result.status),
                evaluations: r.result.evaluations,
                seconds,
            })
        },
        should_stop,
    )
}
