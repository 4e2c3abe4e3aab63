//! `uam campaign`: Monte Carlo campaigns, in parallel, sharded, merged, journaled and
//! resumed.
//!
//! While a campaign runs, every finished run goes to `<out>/<name>/journal.jsonl`
//! ([`uam_report::journal`], run by [`uam_report::resume`]). The result folder is written
//! from all the records once every run is done, in the order of (case, controller), and the
//! journal is then removed, so that the folder holds exactly what an uninterrupted run
//! writes. A campaign stopped by a signal, a full disk or a crash continues with
//! `--resume`: the runs in the journal are not run again, and the folder it ends with is
//! byte-identical to an uninterrupted run's.

use crate::outputs::{check_writable, shell_word, Unwritable, WriteFailed};
use crate::{signals, CliResult, Outcome};
use anyhow::{anyhow, bail, Context};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::time::Instant;
use uam_config::CampaignPlan;
use uam_report::campaign::{
    merge_campaigns, terminal_table, write_campaign_with_view, Manifest, WrittenCampaign,
};
use uam_report::journal::{remove_journal, JournalHeader, JOURNAL_FILE};
use uam_report::resume::{self, End, OpenError, Start};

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
    /// Continue an interrupted run of this campaign from the journal in its result folder
    /// (`<out>/<name>/journal.jsonl`): the runs it holds are not run again, and the result
    /// is the same, byte for byte, as an uninterrupted run's. Without a journal, the
    /// campaign starts from the beginning (or, if the folder holds its complete result,
    /// nothing is done).
    #[arg(long)]
    resume: bool,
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

/// The command that continues this campaign: the same file, output, shard and figures, with
/// `--resume`.
fn resume_command(a: &CampaignArgs, file: &Path) -> String {
    let mut w = vec![
        "uam".to_string(),
        "campaign".into(),
        shell_word(&file.to_string_lossy()),
        "--out".into(),
        shell_word(&a.out.to_string_lossy()),
    ];
    if let Some(s) = &a.shard {
        w.push("--shard".into());
        w.push(shell_word(s));
    }
    if a.no_figures {
        w.push("--no-figures".into());
    }
    w.push("--resume".into());
    w.join(" ")
}

/// Runs `uam campaign ...`.
pub fn run(a: &CampaignArgs) -> CliResult {
    if let Some(CampaignCommand::Merge(m)) = &a.command {
        return merge(m);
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
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.unwrap_or(0))
        .build()
        .context("starting worker threads")?;
    // The output is checked, and the journal opened, before any run starts; the signals are
    // handled from before the journal exists, so that it is never left with its header alone.
    let dir = a.out.join(&campaign.file.name);
    check_writable(&dir)?;
    signals::install();
    let header = JournalHeader::of(&campaign, range.clone());
    let ctx = RunContext {
        journal_path: dir.join(JOURNAL_FILE),
        resume_cmd: resume_command(a, file),
        total: range.len() * campaign.controllers.len(),
    };
    let Some((journal, done)) = open_journal(a, &dir, &header, &ctx)? else {
        return Ok(Outcome::Success);
    };
    let n_done = done.len();
    let start = Instant::now();
    let bar = progress_bar(a.quiet, ctx.total, n_done);
    let end = pool.install(|| {
        resume::run(
            &campaign,
            range.clone(),
            journal,
            done,
            &|| bar.inc(1),
            &signals::stop_requested,
        )
    });
    bar.finish_and_clear();
    let elapsed = start.elapsed().as_secs_f64();
    let records = match finished(end, &ctx)? {
        Ok(records) => records,
        Err(stopped) => return Ok(stopped),
    };
    let w = write_results(a, &campaign, range.clone(), &records, &ctx)?;
    println!(
        "{} runs ({} cases x {} controllers) in {:.1} s on {} threads{}\n",
        records.len(),
        range.len(),
        campaign.controllers.len(),
        elapsed,
        pool.current_num_threads(),
        if n_done > 0 {
            format!(" ({n_done} of them from the journal)")
        } else {
            String::new()
        }
    );
    print!("{}", terminal_table(&w.summary));
    println!("\nresults in {}", w.dir.display());
    if let Some(sig) = signals::received() {
        println!(
            "({} came while the results were being written: they are complete)",
            sig.name()
        );
    }
    // A diverged run is a result of the campaign, not a failure of the command.
    Ok(Outcome::Success)
}

/// What the messages of a campaign's run name: its journal, the command that continues it,
/// its number of runs.
struct RunContext {
    journal_path: PathBuf,
    resume_cmd: String,
    total: usize,
}

/// The journal to run on and the runs it holds, or `None` when the folder holds the
/// campaign's complete result (nothing to do); an error for a journal in the way.
fn open_journal(
    a: &CampaignArgs,
    dir: &Path,
    header: &JournalHeader,
    ctx: &RunContext,
) -> anyhow::Result<
    Option<(
        uam_report::journal::Journal,
        Vec<uam_sim::campaign::RunRecord>,
    )>,
> {
    let opened = match resume::open(dir, header, a.resume) {
        Ok(Start::Complete) => {
            println!(
                "{} holds the complete result of this campaign: nothing to do",
                dir.display()
            );
            return Ok(None);
        }
        Ok(Start::Fresh(j)) => {
            if a.resume {
                eprintln!(
                    "no journal in {}: starting the campaign from the beginning",
                    dir.display()
                );
            }
            (j, Vec::new())
        }
        Ok(Start::Resumed {
            journal,
            done,
            torn,
        }) => {
            if let Some(t) = torn {
                eprintln!("{}: {t}", ctx.journal_path.display());
            }
            (journal, done)
        }
        Err(e) => return Err(open_error(e, a.resume, ctx)),
    };
    let n_done = opened.1.len();
    if a.resume && n_done > 0 {
        eprintln!(
            "resuming from {}: {n_done} of {} runs done, {} to run",
            ctx.journal_path.display(),
            ctx.total,
            ctx.total - n_done
        );
    }
    Ok(Some(opened))
}

/// A journal that cannot be used, as the command's error.
fn open_error(e: OpenError, resuming: bool, ctx: &RunContext) -> anyhow::Error {
    match e {
        e @ OpenError::InTheWay { .. } => anyhow!(
            "{e}: continue it with `{}`, or delete the file to start again",
            ctx.resume_cmd
        ),
        e @ OpenError::OtherCampaign { .. } => anyhow!("{e}; delete it to start this one"),
        OpenError::Damaged(e) if resuming => anyhow!("cannot resume: {e}"),
        OpenError::Damaged(e) => anyhow!(
            "{} is in the way: {e}; delete it to start the campaign again",
            ctx.journal_path.display()
        ),
        OpenError::Unwritable { path, reason } => Unwritable { path, reason }.into(),
        e @ (OpenError::Foreign { .. } | OpenError::Busy { .. }) => anyhow!("{e}"),
    }
}

/// The progress bar of `total` runs, `done` of them done (hidden with `--quiet`).
fn progress_bar(quiet: bool, total: usize, done: usize) -> ProgressBar {
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(total as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} elapsed, eta {eta}")
            .expect("valid template"),
    );
    bar.set_position(done as u64);
    bar.reset_eta();
    bar
}

/// The records of a campaign that ran to its end; `Err(outcome)` when a signal stopped it
/// (the runs kept in the journal); an error when the journal could not be written.
fn finished(
    end: End,
    ctx: &RunContext,
) -> anyhow::Result<Result<Vec<uam_sim::campaign::RunRecord>, Outcome>> {
    match end {
        End::Complete(records) => Ok(Ok(records)),
        End::JournalFailed { kept, error } => Err(WriteFailed(format!(
            "writing the journal failed: {error}\nthe {kept} of {} runs journaled before are \
             kept in {}; free some space, then continue with: {}",
            ctx.total,
            ctx.journal_path.display(),
            ctx.resume_cmd
        ))
        .into()),
        End::Stopped { kept } => {
            let sig = signals::received().unwrap_or(signals::Signal::Interrupt);
            eprintln!(
                "stopped by {}: {kept} of {} runs done, kept in {}\n(the runs in flight \
                 finished)\ncontinue with: {}",
                sig.name(),
                ctx.total,
                ctx.journal_path.display(),
                ctx.resume_cmd
            );
            Ok(Err(Outcome::Interrupted(sig)))
        }
    }
}

/// Writes the result folder of the campaign's `records` and removes the journal.
fn write_results(
    a: &CampaignArgs,
    campaign: &CampaignPlan,
    range: std::ops::Range<usize>,
    records: &[uam_sim::campaign::RunRecord],
    ctx: &RunContext,
) -> anyhow::Result<WrittenCampaign> {
    let manifest = Manifest::of(campaign, range, records);
    // The worst cases in 3-D, of [P]'s robot or of a robot file's.
    let worst = if a.no_figures {
        None
    } else {
        Some(uam_report::viewer::campaign_view(campaign, records)?)
    };
    let w = write_campaign_with_view(&manifest, records, &a.out, !a.no_figures, worst.as_ref())
        .map_err(|e| {
            WriteFailed(format!(
                "writing the results failed: {e}\nthe files written before are whole; every run \
                 is kept in {}: free some space, then finish with: {}",
                ctx.journal_path.display(),
                ctx.resume_cmd
            ))
        })?;
    if let Err(e) = remove_journal(&ctx.journal_path) {
        eprintln!("warning: the results are complete, but {e}");
    }
    Ok(w)
}

/// Runs `uam campaign merge ...`.
fn merge(m: &MergeArgs) -> CliResult {
    let (manifest, records) = merge_campaigns(&m.dirs)?;
    check_writable(&m.out.join(&manifest.name))?;
    // The worst cases in 3-D, copied from the shards that ran them.
    let worst = if m.no_figures {
        None
    } else {
        Some(uam_report::viewer::merge_worst(
            &m.dirs,
            &records,
            &manifest.controllers,
        )?)
    };
    let w = write_campaign_with_view(&manifest, &records, &m.out, !m.no_figures, worst.as_ref())
        .map_err(|e| {
            WriteFailed(format!(
                "writing the merged results failed: {e}\nthe files written before are whole; \
                 the shard folders are untouched"
            ))
        })?;
    println!("merged {} folders: {} runs\n", m.dirs.len(), records.len());
    print!("{}", terminal_table(&w.summary));
    println!("\nresults in {}", w.dir.display());
    Ok(Outcome::Success)
}
