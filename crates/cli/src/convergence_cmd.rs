//! `uam convergence`: a convergence study of the integrator settings on scenarios and
//! campaigns (`uam_sim::convergence`, read by `uam_config::convergence`), written to
//! `convergence.csv` and `convergence.md` by `uam_report::convergence`.

use crate::run_cmd::{shipped_scenario_dir, PAPER_SCENARIOS};
use crate::{CliResult, Outcome};
use anyhow::{anyhow, bail};
use clap::Args;
use std::path::PathBuf;
use uam_config::{load_convergence, ConfigError};
use uam_report::convergence::{conclusion_text, terminal_summary, write_convergence};
use uam_report::text::{wrap, WIDTH};

/// Arguments of `uam convergence`.
#[derive(Args, Debug)]
pub struct ConvergenceArgs {
    /// Scenario or campaign files (a campaign file is one with a `base` key). Default: the
    /// paper's three scenarios and campaigns/paper-robustness.toml.
    pub files: Vec<PathBuf>,
    /// Cases of each campaign to run (its first ones).
    #[arg(long, default_value_t = 8)]
    pub cases: usize,
    /// Run every campaign at the settings of its statistics rule only (the reference, RK4
    /// 0.5 ms, the reference from a moved initial state, RK4 2/2.5/5 ms, DP45 1e-6/1e-8)
    /// instead of every setting. Every campaign's statistics are judged either way.
    #[arg(long)]
    pub statistics: bool,
    /// Folder for convergence.csv and convergence.md.
    #[arg(long, default_value = "out/convergence")]
    pub out: PathBuf,
}

fn bad_input(es: Vec<ConfigError>) -> anyhow::Error {
    anyhow!(
        "bad input\n{}",
        es.iter().map(|e| e.to_string()).collect::<String>()
    )
}

/// Runs `uam convergence`.
pub fn run(a: &ConvergenceArgs) -> CliResult {
    let files: Vec<PathBuf> = if a.files.is_empty() {
        let dir = shipped_scenario_dir();
        let mut f: Vec<PathBuf> = PAPER_SCENARIOS.iter().map(|f| dir.join(f)).collect();
        f.push(dir.join("../campaigns/paper-robustness.toml"));
        f
    } else {
        a.files.clone()
    };
    if a.cases == 0 {
        bail!("--cases must be at least 1");
    }
    // Every file is checked, and the output folder, before any simulation.
    let mut study = load_convergence(&files, a.cases).map_err(bad_input)?;
    if a.statistics {
        study.statistics_only();
    }
    crate::outputs::check_writable(&a.out)?;
    let result = study.run(&mut |st| print!("{}", terminal_summary(st)))?;
    let conclusion = conclusion_text(&result.conclusion());
    println!("\n{}", wrap(&conclusion, WIDTH, ""));
    write_convergence(&a.out, &result).map_err(|e| {
        crate::outputs::WriteFailed(format!(
            "writing the results failed: {}\nthe files written before are whole, none is truncated",
            crate::message(&anyhow::Error::from(e))
        ))
    })?;
    let done = format!(
        "Every metric in {}, the tables in {}.",
        a.out.join("convergence.csv").display(),
        a.out.join("convergence.md").display()
    );
    println!("{}", wrap(&done, WIDTH, "  "));
    Ok(Outcome::Success)
}
