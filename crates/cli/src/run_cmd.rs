//! `uam run`: run scenarios and write their results (figures, tables, traces, page).

use crate::outputs::{check_writable, WriteFailed};
use crate::{signals, CliResult, Outcome};
use anyhow::{anyhow, bail};
use clap::Args;
use std::path::{Path, PathBuf};
use std::time::Instant;
use uam_config::{load_any_scenarios, shorten_any_scenarios, AnyScenario, ConfigError};
use uam_report::robot_scenario::write_robot_scenario;
use uam_report::scenario::{write_scenarios, WrittenScenario};
use uam_report::text::{wrap, WIDTH};
use uam_sim::scenario::{ControllerRun, Scenario};
use uam_sim::{RobotControllerRun, RobotScenario};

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

fn bad_input(es: Vec<ConfigError>) -> anyhow::Error {
    let text: Vec<String> = es.iter().map(|p| p.to_string()).collect();
    anyhow!("bad input\n{}", text.join(""))
}

/// Runs `uam run`.
pub fn run(a: &RunArgs) -> CliResult {
    let files: Vec<PathBuf> = if a.scenarios.is_empty() {
        let dir = shipped_scenario_dir();
        PAPER_SCENARIOS.iter().map(|f| dir.join(f)).collect()
    } else {
        a.scenarios.clone()
    };
    let (scenarios, robots) = load(a, &files)?;
    if !robots.is_empty() {
        return run_robots(a, &scenarios, &robots);
    }
    signals::install();
    let start = Instant::now();
    // Every (scenario, controller) pair in one parallel batch; after a stop signal, no new
    // run starts.
    let per = Scenario::run_each(&scenarios, &signals::stop_requested)?;
    if let Some(outcome) = stopped_before_writing(&a.out) {
        return Ok(outcome);
    }
    let sim_time = start.elapsed();
    // A scenario's folder is written whole once started; after a stop signal no other
    // folder is started.
    let written =
        write_scenarios(&scenarios, &per, &a.out, &signals::stop_requested).map_err(|e| {
            WriteFailed(format!(
                "writing the results failed: {e}\nthe files written before are whole, none \
                 is truncated"
            ))
        })?;
    if let Some(sig) = signals::received() {
        if let Some(stopped) = stopped_while_writing(sig, &written) {
            eprintln!("{stopped}");
            return Ok(Outcome::Interrupted(sig));
        }
    }
    let written: Vec<WrittenScenario> = written.into_iter().flatten().collect();
    let failed = print_results(&scenarios, &per, &written, a.duration.is_some());
    let runs: usize = per.iter().map(Vec::len).sum();
    finish(a, runs, sim_time, start, &failed)
}

/// Every scenario file loaded and checked (and shortened with `--duration`), before
/// anything runs, and every result folder writable: \[P\]'s scenarios and the robot
/// scenarios, each in the order of the files.
fn load(a: &RunArgs, files: &[PathBuf]) -> anyhow::Result<(Vec<Scenario>, Vec<RobotScenario>)> {
    // Check every file before running anything.
    let mut scenarios = load_any_scenarios(files).map_err(bad_input)?;
    if let Some(d) = a.duration {
        if !(d.is_finite() && d > 0.0) {
            bail!("--duration must be a finite number > 0, not {d}");
        }
        shorten_any_scenarios(&mut scenarios, d)
            .map_err(|bad| anyhow!("bad input\n{}", bad.join("")))?;
    }
    // Every result folder can be written, before anything runs.
    for (_, s) in &scenarios {
        check_writable(&a.out.join(s.name()))?;
    }
    let (paper, robots): (Vec<_>, Vec<_>) = scenarios
        .into_iter()
        .map(|(_, s)| s)
        .partition(|s| matches!(s, AnyScenario::Paper(_)));
    let scenarios: Vec<Scenario> = paper
        .into_iter()
        .filter_map(|s| match s {
            AnyScenario::Paper(s) => Some(*s),
            AnyScenario::Robot(_) => None,
        })
        .collect();
    let robots: Vec<RobotScenario> = robots
        .into_iter()
        .filter_map(|s| match s {
            AnyScenario::Robot(s) => Some(*s),
            AnyScenario::Paper(_) => None,
        })
        .collect();
    Ok((scenarios, robots))
}

/// `uam run` of scenarios among which some fly a robot file's robot: \[P\]'s scenarios run as
/// [`run`] runs them, then each robot scenario's controllers (in parallel); every result
/// folder is written, and the tables printed in the order of the files of each kind.
fn run_robots(a: &RunArgs, scenarios: &[Scenario], robots: &[RobotScenario]) -> CliResult {
    signals::install();
    let start = Instant::now();
    let per = Scenario::run_each(scenarios, &signals::stop_requested)?;
    let mut robot_runs: Vec<Vec<RobotControllerRun>> = Vec::with_capacity(robots.len());
    for r in robots {
        if signals::stop_requested() {
            break;
        }
        robot_runs.push(r.run_all(uam_control::build_robot_controller)?);
    }
    if let Some(outcome) = stopped_before_writing(&a.out) {
        return Ok(outcome);
    }
    let sim_time = start.elapsed();
    let fail = |e: uam_report::ReportError| {
        WriteFailed(format!(
            "writing the results failed: {e}\nthe files written before are whole, none is \
             truncated"
        ))
    };
    let written = write_scenarios(scenarios, &per, &a.out, &|| false).map_err(fail)?;
    let written: Vec<WrittenScenario> = written.into_iter().flatten().collect();
    let mut failed = print_results(scenarios, &per, &written, a.duration.is_some());
    for (s, runs) in robots.iter().zip(&robot_runs) {
        let w = write_robot_scenario(s, runs, &a.out).map_err(fail)?;
        println!("\n== {} ({})", s.name, w.dir.display());
        print!("{}", w.terminal);
        for r in runs {
            if !r.as_expected(s) {
                failed.push(format!("{}: {}: {}", s.name, r.name, r.result.status));
            } else if !r.result.status.is_completed() {
                println!(
                    "  {}: {} (expected by the scenario)",
                    r.name, r.result.status
                );
            }
        }
    }
    let runs: usize =
        per.iter().map(Vec::len).sum::<usize>() + robot_runs.iter().map(Vec::len).sum::<usize>();
    finish(a, runs, sim_time, start, &failed)
}

/// The closing lines of `uam run`: how many runs, how long, where the tables are, and the
/// failed runs (exit 1 if any).
fn finish(
    a: &RunArgs,
    runs: usize,
    sim_time: std::time::Duration,
    start: Instant,
    failed: &[String],
) -> CliResult {
    println!(
        "\n{runs} runs simulated in {:.2} s, results written in {:.2} s in total.\n\
         Full tables in <scenario>/summary.md. Open {}/<scenario>/index.html.",
        sim_time.as_secs_f64(),
        start.elapsed().as_secs_f64(),
        a.out.display()
    );
    if failed.is_empty() {
        Ok(Outcome::Success)
    } else {
        for f in failed {
            eprintln!("{}", wrap(&format!("run failed: {f}"), WIDTH, "  "));
        }
        Ok(Outcome::RunFailed)
    }
}

/// After a stop signal that came before anything was written: says so (the folder `out`
/// as it was) and gives the interrupted outcome.
fn stopped_before_writing(out: &std::path::Path) -> Option<Outcome> {
    let sig = signals::received()?;
    eprintln!(
        "stopped by {} before the results were written: nothing was written\n(what {} \
         held is as it was)",
        sig.name(),
        out.display()
    );
    Some(Outcome::Interrupted(sig))
}

/// What a stop signal during the writing left, when it left a folder unwritten.
fn stopped_while_writing(
    sig: signals::Signal,
    written: &[Option<WrittenScenario>],
) -> Option<String> {
    let done: Vec<String> = written
        .iter()
        .flatten()
        .map(|w| w.dir.display().to_string())
        .collect();
    if done.len() == written.len() {
        return None;
    }
    Some(format!(
        "stopped by {} while writing the results: {} of {} result folders written whole\n({}), \
         the others not started",
        sig.name(),
        done.len(),
        written.len(),
        if done.is_empty() {
            "none".to_string()
        } else {
            done.join(", ")
        }
    ))
}

/// Prints each scenario's table and the runs that did not complete as expected or were
/// cut short; returns the runs that failed (`scenario: controller: status`).
fn print_results(
    scenarios: &[Scenario],
    per: &[Vec<ControllerRun>],
    written: &[WrittenScenario],
    shortened: bool,
) -> Vec<String> {
    let mut failed = Vec::new();
    for ((s, runs), w) in scenarios.iter().zip(per).zip(written) {
        println!("\n== {} ({})", s.name, w.dir.display());
        print!("{}", w.terminal);
        for r in runs {
            // A run shortened by --duration may end before an expected divergence: then
            // completing is no failure (diverging without being expected still is).
            let shortened_ok =
                shortened && r.result.status.is_completed() && s.expect_diverged.contains(&r.name);
            let line = if shortened_ok {
                format!(
                    "  {}: completed; the scenario expects a divergence, which --duration may \
                     have cut off",
                    r.name
                )
            } else if !r.as_expected(s) {
                failed.push(format!("{}: {}: {}", s.name, r.name, r.result.status));
                continue;
            } else if !r.result.status.is_completed() {
                // The note on a line of its own when the status fills the line.
                let status = format!("  {}: {}", r.name, r.result.status);
                let note = "(expected by the scenario)";
                if status.chars().count() + 1 + note.len() <= WIDTH {
                    format!("{status} {note}")
                } else {
                    format!("{}\n    {note}", wrap(&status, WIDTH, "    "))
                }
            } else {
                continue;
            };
            println!("{}", wrap(&line, WIDTH, "    "));
        }
    }
    failed
}
