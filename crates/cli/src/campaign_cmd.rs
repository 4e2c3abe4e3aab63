//! `uam campaign`: Monte Carlo campaigns, in parallel, sharded, and merged.

use crate::{CliResult, Outcome};
use anyhow::{anyhow, bail, Context};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::time::Instant;
use uam_config::CampaignPlan;
use uam_report::campaign::{merge_campaigns, write_campaign_with_view, Manifest};

/// Arguments of `uam campaign`.
#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct CampaignArgs {
    #[command(subcommand)]
    command: Option<CampaignCommand>,
    /// The campaign file.
    file: Option<PathBuf>,
    /// Folder for the results.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Run only shard I of N (1-based), a contiguous slice of the cases, for spreading a
    /// campaign over machines; join the folders with `uam campaign merge`.
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// No figures or page (tables and CSV only).
    #[arg(long)]
    no_figures: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

#[derive(Subcommand, Debug)]
enum CampaignCommand {
    /// Join shard folders into the result of the whole campaign.
    Merge(MergeArgs),
}

#[derive(Args, Debug)]
struct MergeArgs {
    /// The shard folders (each holds campaign.json, runs.csv, envelope.csv).
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Folder for the merged result.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// No figures or page.
    #[arg(long)]
    no_figures: bool,
}

fn parse_shard(s: &str) -> anyhow::Result<(usize, usize)> {
    let (a, b) = s
        .split_once('/')
        .ok_or_else(|| anyhow!("--shard takes I/N, e.g. 2/4, not `{s}`"))?;
    let (i, n): (usize, usize) = (
        a.trim()
            .parse()
            .map_err(|_| anyhow!("--shard: `{a}` is not a whole number"))?,
        b.trim()
            .parse()
            .map_err(|_| anyhow!("--shard: `{b}` is not a whole number"))?,
    );
    if n == 0 || i == 0 || i > n {
        bail!("--shard {s}: needs 1 <= I <= N");
    }
    Ok((i, n))
}

/// Runs `uam campaign ...`.
pub fn run(a: &CampaignArgs) -> CliResult {
    if let Some(CampaignCommand::Merge(m)) = &a.command {
        let (manifest, records) = merge_campaigns(&m.dirs)?;
        let worst = uam_report::viewer::merge_worst(&m.dirs, &records, &manifest.controllers)?;
        let w = write_campaign_with_view(&manifest, &records, &m.out, !m.no_figures, Some(&worst))?;
        println!("merged {} folders: {} runs\n", m.dirs.len(), records.len());
        print!("{}", w.table);
        println!("\nresults in {}", w.dir.display());
        return Ok(Outcome::Success);
    }
    let Some(file) = &a.file else {
        bail!("give a campaign file (uam campaign FILE) or `uam campaign merge DIR...`");
    };
    let campaign = CampaignPlan::load(file).map_err(|es| {
        anyhow!(
            "bad input\n{}",
            es.iter().map(|e| e.to_string()).collect::<String>()
        )
    })?;
    let range = match &a.shard {
        Some(s) => {
            let (i, n) = parse_shard(s)?;
            campaign.shard_range(i, n)
        }
        None => 0..campaign.file.runs,
    };
    let n_jobs = range.len() * campaign.controllers.len();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.unwrap_or(0))
        .build()
        .context("starting worker threads")?;
    let bar = if a.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(n_jobs as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} elapsed, eta {eta}")
            .expect("valid template"),
    );
    let start = Instant::now();
    let records = pool.install(|| campaign.run_cases(range.clone(), &|| bar.inc(1)));
    bar.finish_and_clear();
    let elapsed = start.elapsed().as_secs_f64();
    let n_env = records.iter().map(|r| r.envelope.len()).max().unwrap_or(0);
    let manifest = Manifest {
        name: campaign.file.name.clone(),
        description: campaign.file.description.clone(),
        fingerprint: campaign.fingerprint.clone(),
        runs: campaign.file.runs,
        controllers: campaign.controllers.clone(),
        values: campaign.value_names(),
        envelope_times: campaign.envelope_times(n_env),
        cases: [range.start, range.end],
    };
    let worst = if a.no_figures {
        None
    } else {
        Some(uam_report::viewer::campaign_view(&campaign, &records)?)
    };
    let w = write_campaign_with_view(&manifest, &records, &a.out, !a.no_figures, worst.as_ref())?;
    println!(
        "{} runs ({} cases x {} controllers) in {:.1} s on {} threads\n",
        records.len(),
        range.len(),
        campaign.controllers.len(),
        elapsed,
        pool.current_num_threads()
    );
    print!("{}", w.table);
    println!("\nresults in {}", w.dir.display());
    // A diverged run is a result of the campaign, not a failure of the command.
    Ok(Outcome::Success)
}
