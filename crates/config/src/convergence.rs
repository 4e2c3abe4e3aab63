//! The files of a convergence study: scenario and campaign files, read into a
//! [`ConvergenceStudy`] of `uam_sim::convergence`.

use crate::campaign::CampaignPlan;
use crate::robot_scenario::{load_any, AnyScenario};
use crate::scenario::ScenarioFile;
use crate::source::ConfigError;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use uam_sim::convergence::{CampaignCases, Cases, ConvergenceStudy, StudySource};

/// Whether `path` holds a campaign (a TOML table with a `base` key); anything else is read
/// as a scenario, whose loader reports what is wrong with it.
pub fn is_campaign(path: &Path) -> bool {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| t.parse::<toml::Table>().ok())
        .is_some_and(|t| t.contains_key("base"))
}

/// The first `cases` cases of a campaign file's plan (all of them if it has fewer): of
/// \[P\]'s robot, or of a robot file's robot (its cases and controllers as
/// [`CampaignPlan::run_jobs`] makes them).
fn campaign_source(plan: CampaignPlan, cases: usize) -> Result<StudySource, Vec<ConfigError>> {
    let n = cases.min(plan.file.runs);
    // The control period of the base scenario (every case shares it).
    let control_period = match load_any(&plan.base_path)? {
        AnyScenario::Paper(s) => s.control_period(),
        AnyScenario::Robot(s) => s.control_period(),
    };
    let plan = Arc::new(plan);
    let builder = Arc::clone(&plan);
    let build = if plan.robot.is_some() {
        Cases::Robot(
            Box::new(move |i, rng| builder.robot_case(i, rng)),
            uam_control::build_robot_controller,
        )
    } else {
        Cases::Paper(Box::new(move |i, rng| builder.case(i, rng)))
    };
    Ok(StudySource::Campaign(Box::new(CampaignCases {
        name: plan.file.name.clone(),
        campaign: plan.runner(),
        cases: 0..n,
        control_period,
        build,
    })))
}

/// A study of `files`, in order: each a scenario, or a campaign file (one with a `base`
/// key) of which the first `cases` cases are studied. Every file is read before anything
/// runs; the errors are those of every file that cannot be used.
pub fn load_convergence(
    files: &[PathBuf],
    cases: usize,
) -> Result<ConvergenceStudy, Vec<ConfigError>> {
    let mut sources = Vec::new();
    let mut problems = Vec::new();
    for f in files {
        let source = if is_campaign(f) {
            CampaignPlan::load(f).and_then(|p| campaign_source(p, cases))
        } else {
            ScenarioFile::load(f).map(|s| StudySource::Scenario(Box::new(s)))
        };
        match source {
            Ok(s) => sources.push(s),
            Err(es) => problems.extend(es),
        }
    }
    if problems.is_empty() {
        Ok(ConvergenceStudy::new(sources))
    } else {
        Err(problems)
    }
}
