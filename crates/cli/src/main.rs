//! `uam`: simulate and control an unmanned aerial manipulator (a quadrotor with a two-joint
//! arm), reproducing Riache, Kidouche & Rezoug (2019) and going beyond it.
//!
//! Exit codes: 0 success, 1 a run failed (diverged) or writing the results failed (a full
//! disk), 2 bad input (files, values, arguments, an output location that cannot be
//! written), 130 / 143 stopped by SIGINT / SIGTERM (`docs/exit-codes.md`).

mod animate_cmd;
mod campaign_cmd;
mod convergence_cmd;
mod gains_cmd;
pub mod outputs;
mod replay_cmd;
mod run_cmd;
pub mod signals;
mod tune_cmd;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Simulate and control an unmanned aerial manipulator (quadrotor + 2-joint arm).
#[derive(Parser)]
#[command(
    name = "uam",
    version,
    about = "Simulate and control an unmanned aerial manipulator (a quadrotor with a two-joint arm), \
             after Riache, Kidouche & Rezoug (2019). With no command: `uam run` on the paper's scenarios.",
    after_help = "Examples:\n  uam                                   the paper's three scenarios -> out/\n  \
                  uam run scenarios/paper-payload.toml --out results\n  \
                  uam campaign campaigns/paper-robustness.toml --shard 1/4\n  \
                  uam convergence scenarios/paper-payload.toml campaigns/smoke.toml\n  \
                  uam gains check --sigma 0.5 --k-m 1\n  \
                  uam animate out/paper-payload --controller ANTSTW --from 48 --to 56 --speed 1\n  \
                  uam tune tuning/paper-payload-antstw.toml --threads 2\n\n\
                  Exit codes: 0 success, 1 a run failed or the results could not be written, \
                  2 bad input (or an output location that cannot be written), 130 / 143 stopped \
                  by SIGINT / SIGTERM (a campaign then continues with --resume)."
)]
struct Cli {
    /// What to do; with none, `run` on the paper's scenarios.
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Run scenarios (default: the paper's three) and write figures, tables and traces.
    Run(run_cmd::RunArgs),
    /// Monte Carlo campaign over a base scenario (`campaign merge` joins shards).
    Campaign(campaign_cmd::CampaignArgs),
    /// Convergence study: scenarios and campaigns at RK4 1 ms and at coarser or adaptive
    /// integrator settings, every metric compared, with the cost of each setting.
    Convergence(convergence_cmd::ConvergenceArgs),
    /// Gain-set checks (\[P\] eq. (17)).
    Gains(gains_cmd::GainsArgs),
    /// Replay inputs open loop from rest at the origin and write the states (model.md).
    Replay(replay_cmd::ReplayArgs),
    /// A GIF of a result folder's flight: the 3-D view of its page, frame by frame.
    Animate(animate_cmd::AnimateArgs),
    /// Tune a controller's gains by CMA-ES against a scenario or a campaign's cases.
    Tune(tune_cmd::TuneArgs),
}

/// How a command ended, mapped to the process's exit code.
pub enum Outcome {
    /// Everything ran (exit 0).
    Success,
    /// A run failed, e.g. diverged (exit 1).
    RunFailed,
    /// Stopped by a signal before the work was done (exit 130 or 143).
    Interrupted(signals::Signal),
}

/// An error the user can act on: exit 1 when it is an [`outputs::WriteFailed`] (results that
/// could not be written, a full disk), else exit 2 (bad input, an unwritable output
/// location, or an unexpected error, with its chain).
pub type CliResult = anyhow::Result<Outcome>;

/// The message of an error and its causes, each said once: a cause whose text the message
/// already holds (an I/O error that prints its source) is not repeated.
fn message(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let c = cause.to_string();
        if !out.contains(&c) {
            if !out.is_empty() {
                out.push_str(": ");
            }
            out.push_str(&c);
        }
    }
    out
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        None => run_cmd::run(&run_cmd::RunArgs {
            out: "out".into(),
            ..Default::default()
        }),
        Some(Command::Run(a)) => run_cmd::run(&a),
        Some(Command::Replay(a)) => replay_cmd::run(&a),
        Some(Command::Gains(a)) => gains_cmd::run(&a),
        Some(Command::Campaign(a)) => campaign_cmd::run(&a),
        Some(Command::Animate(a)) => animate_cmd::run(&a),
        Some(Command::Tune(a)) => tune_cmd::run(&a),
        Some(Command::Convergence(a)) => convergence_cmd::run(&a),
    };
    match result {
        Ok(Outcome::Success) => ExitCode::from(0),
        Ok(Outcome::RunFailed) => ExitCode::from(1),
        Ok(Outcome::Interrupted(s)) => ExitCode::from(s.exit_code()),
        Err(e) => {
            eprintln!("error: {}", message(&e));
            if e.chain().any(|c| c.is::<outputs::WriteFailed>()) {
                ExitCode::from(1)
            } else {
                ExitCode::from(2)
            }
        }
    }
}
