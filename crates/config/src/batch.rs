//! Several scenario files run together (`uam run`): read and checked before anything runs,
//! and shortened for a quick look.

use crate::robot_scenario::{load_any, AnyScenario};
use crate::scenario::ScenarioFile;
use crate::source::{ConfigError, Problem, SourceMap};
use std::path::PathBuf;
use uam_sim::scenario::Scenario;

/// Scenarios that would write into the same result folder (the same `name`): an error at
/// the `name` of every one after the first.
fn shared_folders(scenarios: &[(PathBuf, &str)]) -> Vec<ConfigError> {
    let mut out = Vec::new();
    for (i, (path, name)) in scenarios.iter().enumerate() {
        let Some((first, _)) = scenarios[..i].iter().find(|(_, o)| o == name) else {
            continue;
        };
        let path = path.clone();
        let (line, column) = std::fs::read_to_string(&path)
            .map(|t| SourceMap::new(&t).locate("name"))
            .unwrap_or((0, 0));
        out.push(ConfigError {
            file: path,
            problems: vec![Problem {
                line,
                column,
                field: "name".into(),
                message: format!(
                    "value {:?} is also the name of {}: both would write the result folder {}",
                    name,
                    first.display(),
                    name
                ),
            }],
        });
    }
    out
}

/// Every file of `files` loaded, with its path: the errors of every file that cannot be
/// used, and of every scenario that would write into the folder of an earlier one.
pub fn load_scenarios(files: &[PathBuf]) -> Result<Vec<(PathBuf, Scenario)>, Vec<ConfigError>> {
    let mut scenarios = Vec::new();
    let mut problems = Vec::new();
    for f in files {
        match ScenarioFile::load(f) {
            Ok(s) => scenarios.push((f.clone(), s)),
            Err(es) => problems.extend(es),
        }
    }
    let names: Vec<(PathBuf, &str)> = scenarios
        .iter()
        .map(|(p, s)| (p.clone(), s.name.as_str()))
        .collect();
    problems.extend(shared_folders(&names));
    if problems.is_empty() {
        Ok(scenarios)
    } else {
        Err(problems)
    }
}

/// As [`load_scenarios`], for scenarios of either kind ([`load_any`]): \[P\]'s and robot
/// files' robots.
pub fn load_any_scenarios(
    files: &[PathBuf],
) -> Result<Vec<(PathBuf, AnyScenario)>, Vec<ConfigError>> {
    let mut scenarios = Vec::new();
    let mut problems = Vec::new();
    for f in files {
        match load_any(f) {
            Ok(s) => scenarios.push((f.clone(), s)),
            Err(es) => problems.extend(es),
        }
    }
    let names: Vec<(PathBuf, &str)> = scenarios
        .iter()
        .map(|(p, s)| (p.clone(), s.name()))
        .collect();
    problems.extend(shared_folders(&names));
    if problems.is_empty() {
        Ok(scenarios)
    } else {
        Err(problems)
    }
}

/// Every scenario shortened to `duration` (s) ([`Scenario::truncate`]); the errors, one
/// line each (`  <file>: with --duration <d>: field ...`), of those it breaks (a duration
/// beyond the trace's limit). `duration` must be finite and positive.
pub fn shorten_scenarios(
    scenarios: &mut [(PathBuf, Scenario)],
    duration: f64,
) -> Result<(), Vec<String>> {
    shorten_each(
        scenarios
            .iter_mut()
            .map(|(p, s)| (&*p, s.truncate(duration))),
        duration,
    )
}

/// As [`shorten_scenarios`], for scenarios of either kind.
pub fn shorten_any_scenarios(
    scenarios: &mut [(PathBuf, AnyScenario)],
    duration: f64,
) -> Result<(), Vec<String>> {
    let each = scenarios.iter_mut().map(|(p, s)| {
        let r = match s {
            AnyScenario::Paper(s) => s.truncate(duration),
            AnyScenario::Robot(s) => s.truncate(duration),
        };
        (&*p, r)
    });
    shorten_each(each, duration)
}

/// The error lines of the scenarios (by path) that shortening to `duration` broke.
fn shorten_each<'a>(
    results: impl Iterator<Item = (&'a PathBuf, Result<(), uam_sim::InvalidRun>)>,
    duration: f64,
) -> Result<(), Vec<String>> {
    let mut bad = Vec::new();
    for (path, r) in results {
        if let Err(e) = r {
            bad.push(format!(
                "  {}: with --duration {duration}: field `{}`: value {} {}\n",
                path.display(),
                e.field,
                e.value,
                e.rule
            ));
        }
    }
    if bad.is_empty() {
        Ok(())
    } else {
        Err(bad)
    }
}
