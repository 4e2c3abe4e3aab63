//! Several scenario files run together (`uam run`): read and checked before anything runs,
//! and shortened for a quick look.

use crate::scenario::ScenarioFile;
use crate::source::{ConfigError, Problem, SourceMap};
use std::path::PathBuf;
use uam_sim::scenario::Scenario;

/// Scenarios that would write into the same result folder (the same `name`): an error at
/// the `name` of every one after the first.
fn shared_folders(scenarios: &[(PathBuf, Scenario)]) -> Vec<ConfigError> {
    let mut out = Vec::new();
    for (i, (path, s)) in scenarios.iter().enumerate() {
        let Some((first, _)) = scenarios[..i].iter().find(|(_, o)| o.name == s.name) else {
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
                    s.name,
                    first.display(),
                    s.name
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
    problems.extend(shared_folders(&scenarios));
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
    let mut bad = Vec::new();
    for (path, s) in scenarios {
        if let Err(e) = s.truncate(duration) {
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
