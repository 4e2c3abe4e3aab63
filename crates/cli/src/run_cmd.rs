//! `uam run`: run scenarios and write their results (figures, tables, traces, page).

use crate::outputs::{check_writable, WriteFailed};
use crate::{signals, CliResult, Outcome};
use anyhow::bail;
use clap::Args;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;
use uam_config::{ConfigError, Problem, ScenarioFile, SourceMap};
use uam_report::scenario::write_scenario;
use uam_sim::scenario::{ControllerRun, Scenario};

/// The scenarios `uam run` runs when given none: \[P\]'s section 4.
pub const PAPER_SCENARIOS: [&str; 3] = [
    "paper-free.toml",
    "paper-payload.toml",
    "paper-printed.toml",
];

/// Arguments of `uam run`.
#[derive(Args, Debug, Default)]
pub struct RunArgs {
    /// Scenario files (default: the shipped scenarios/paper-free.toml, paper-payload.toml and
    /// paper-printed.toml).
    pub scenarios: Vec<PathBuf>,
    /// Folder for the results, one folder per scenario.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Override the duration of every scenario (s), e.g. for a quick look.
    #[arg(long)]
    pub duration: Option<f64>,
}

/// Where the shipped scenarios are: `./scenarios` if it holds them, else the folder of the
/// source tree the binary was built from.
pub fn shipped_scenario_dir() -> PathBuf {
    let local = PathBuf::from("scenarios");
    if local.join(PAPER_SCENARIOS[0]).is_file() {
        return local;
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios")
}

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

/// Runs `uam run`.
pub fn run(a: &RunArgs) -> CliResult {
    let files: Vec<PathBuf> = if a.scenarios.is_empty() {
        let dir = shipped_scenario_dir();
        PAPER_SCENARIOS.iter().map(|f| dir.join(f)).collect()
    } else {
        a.scenarios.clone()
    };
    // Check every file before running anything.
    let mut scenarios = Vec::new();
    let mut problems = Vec::new();
    for f in &files {
        match ScenarioFile::load(f) {
            Ok(s) => scenarios.push((f.clone(), s)),
            Err(es) => problems.extend(es),
        }
    }
    problems.extend(shared_folders(&scenarios));
    if !problems.is_empty() {
        let text: Vec<String> = problems.iter().map(|p| p.to_string()).collect();
        bail!("bad input\n{}", text.join(""));
    }
    if let Some(d) = a.duration {
        if !(d.is_finite() && d > 0.0) {
            bail!("--duration must be a finite number > 0, not {d}");
        }
        let mut bad = Vec::new();
        for (path, s) in &mut scenarios {
            // What the shortened scenario breaks (a duration beyond the trace's limit).
            if let Err(e) = s.truncate(d) {
                bad.push(format!(
                    "  {}: with --duration {d}: field `{}`: value {} {}\n",
                    path.display(),
                    e.field,
                    e.value,
                    e.rule
                ));
            }
        }
        if !bad.is_empty() {
            bail!("bad input\n{}", bad.join(""));
        }
    }
    let scenarios: Vec<Scenario> = scenarios.into_iter().map(|(_, s)| s).collect();
    // Every result folder can be written, before anything runs.
    for s in &scenarios {
        check_writable(&a.out.join(&s.name))?;
    }
    signals::install();
    let start = Instant::now();
    // Every (scenario, controller) pair in one parallel batch; after a stop signal, no new
    // run starts.
    let jobs: Vec<(usize, usize)> = scenarios
        .iter()
        .enumerate()
        .flat_map(|(i, s)| (0..s.controllers.len()).map(move |c| (i, c)))
        .collect();
    let results: Vec<Option<((usize, usize), ControllerRun)>> = jobs
        .par_iter()
        .map(|&(i, c)| {
            if signals::stop_requested() {
                return Ok(None);
            }
            Ok(Some(((i, c), scenarios[i].run_controller(c)?)))
        })
        .collect::<Result<_, uam_sim::RunError>>()?;
    if let Some(sig) = signals::received() {
        eprintln!(
            "stopped by {} before the results were written: nothing was written (what {} held \
             is as it was)",
            sig.name(),
            a.out.display()
        );
        return Ok(Outcome::Interrupted(sig));
    }
    let mut results: Vec<((usize, usize), ControllerRun)> = results.into_iter().flatten().collect();
    results.sort_by_key(|(k, _)| *k);
    let mut per: Vec<Vec<ControllerRun>> = scenarios.iter().map(|_| Vec::new()).collect();
    for ((i, _), r) in results {
        per[i].push(r);
    }
    let sim_time = start.elapsed();
    // A scenario's folder is written whole once started; after a stop signal no other
    // folder is started.
    let written: Vec<_> = scenarios
        .par_iter()
        .zip(per.par_iter())
        .map(|(s, runs)| {
            if signals::stop_requested() {
                return Ok(None);
            }
            write_scenario(s, runs, &a.out).map(Some)
        })
        .collect::<Result<_, _>>()
        .map_err(|e| {
            WriteFailed(format!(
                "writing the results failed: {e}\nthe files written before are whole, none \
                 is truncated"
            ))
        })?;
    if let Some(sig) = signals::received() {
        let done: Vec<String> = written
            .iter()
            .flatten()
            .map(|w| w.dir.display().to_string())
            .collect();
        if done.len() < scenarios.len() {
            eprintln!(
                "stopped by {} while writing the results: {} of {} result folders written \
                 whole ({}), the others not started",
                sig.name(),
                done.len(),
                scenarios.len(),
                if done.is_empty() {
                    "none".to_string()
                } else {
                    done.join(", ")
                }
            );
            return Ok(Outcome::Interrupted(sig));
        }
    }
    let written: Vec<_> = written.into_iter().flatten().collect();
    let mut failed = Vec::new();
    for ((s, runs), w) in scenarios.iter().zip(&per).zip(&written) {
        println!("\n== {} ({})", s.name, w.dir.display());
        print!("{}", w.terminal);
        for r in runs {
            // A run shortened by --duration may end before an expected divergence: then
            // completing is no failure (diverging without being expected still is).
            let shortened_ok = a.duration.is_some()
                && r.result.status.is_completed()
                && s.expect_diverged.contains(&r.name);
            if shortened_ok {
                println!(
                    "  {}: completed; the scenario expects a divergence, which --duration may have cut off",
                    r.name
                );
            } else if !r.as_expected(s) {
                failed.push(format!("{}: {}: {}", s.name, r.name, r.result.status));
            } else if !r.result.status.is_completed() {
                println!(
                    "  {}: {} (expected by the scenario)",
                    r.name, r.result.status
                );
            }
        }
    }
    println!(
        "\n{} runs simulated in {:.2} s, results written in {:.2} s in total.\n\
         Full tables in <scenario>/summary.md. Open {}/<scenario>/index.html.",
        jobs.len(),
        sim_time.as_secs_f64(),
        start.elapsed().as_secs_f64(),
        a.out.display()
    );
    if failed.is_empty() {
        Ok(Outcome::Success)
    } else {
        for f in &failed {
            eprintln!("run failed: {f}");
        }
        Ok(Outcome::RunFailed)
    }
}
