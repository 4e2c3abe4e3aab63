//! `uam campaign`: Monte Carlo campaigns, in parallel, sharded, merged, journaled and
//! resumed.
//!
//! While a campaign runs, every finished run goes to `<out>/<name>/journal.jsonl`
//! ([`uam_report::journal`]). The result folder is written from all the records once every
//! run is done, in the order of (case, controller), and the journal is then removed, so
//! that the folder holds exactly what an uninterrupted run writes. A campaign stopped by a
//! signal, a full disk or a crash continues with `--resume`: the runs in the journal are
//! not run again, and the folder it ends with is byte-identical to an uninterrupted run's.

use crate::outputs::{check_writable, shell_word, Unwritable, WriteFailed};
use crate::{signals, CliResult, Outcome};
use anyhow::{anyhow, bail, Context};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Instant;
use uam_config::CampaignPlan;
use uam_report::campaign::{merge_campaigns, read_campaign, write_campaign_with_view, Manifest};
use uam_report::journal::{read_journal, remove_journal, Journal, JournalHeader, JOURNAL_FILE};
use uam_sim::campaign::RunRecord;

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

/// How the campaign starts: from nothing, from a journal, or not at all (already done).
enum Start {
    Fresh(Journal),
    Resumed(Journal, Vec<RunRecord>),
    Complete,
}

/// Opens the journal of the campaign `header` at `path` (in the result folder `dir`),
/// creating it or, with `resume`, continuing it. Refused with exit 2: a journal there
/// without `--resume` (it would be lost), a journal of another campaign or shard, a damaged
/// one. A torn last line is cut off, said so on standard error.
fn open_journal(
    path: &Path,
    header: &JournalHeader,
    resume: bool,
    dir: &Path,
    resume_cmd: &str,
) -> anyhow::Result<Start> {
    let unwritable = |e: uam_report::ReportError| Unwritable {
        path: path.to_path_buf(),
        reason: match e {
            uam_report::ReportError::Io { source, .. } => source.to_string(),
            other => other.to_string(),
        },
    };
    if path.exists() {
        let contents = match read_journal(path) {
            Ok(c) => c,
            Err(e) if resume => bail!("cannot resume: {e}"),
            Err(e) => bail!(
                "{} is in the way: {e}; delete it to start the campaign again",
                path.display()
            ),
        };
        if let Some(why) = contents.header.mismatch(header) {
            if resume {
                bail!("cannot resume from {}: {why}", path.display());
            }
            bail!(
                "{} holds the journal of an interrupted run of another campaign: {why}; \
                 delete it to start this one",
                path.display()
            );
        }
        if !resume {
            bail!(
                "{} holds the {} finished runs of an interrupted run of this campaign: \
                 continue it with `{resume_cmd}`, or delete the file to start again",
                path.display(),
                contents.records.len()
            );
        }
        if let Some(t) = &contents.torn {
            eprintln!(
                "{}: line {} is cut short ({} bytes, a write interrupted by a crash): dropped, \
                 its run is done again",
                path.display(),
                t.line,
                t.bytes
            );
        }
        let journal = Journal::resume(path, &contents).map_err(unwritable)?;
        return Ok(Start::Resumed(journal, contents.records));
    }
    if resume {
        let complete = read_campaign(dir).is_ok_and(|(m, _)| {
            m.name == header.name
                && m.fingerprint == header.fingerprint
                && m.runs == header.runs
                && m.cases == header.cases
                && m.controllers == header.controllers
        });
        if complete {
            return Ok(Start::Complete);
        }
        eprintln!(
            "no journal in {}: starting the campaign from the beginning",
            dir.display()
        );
    }
    let journal = Journal::create(path, header).map_err(unwritable)?;
    Ok(Start::Fresh(journal))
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
    // The output is checked, and the journal opened, before any run starts.
    let dir = a.out.join(&campaign.file.name);
    check_writable(&dir)?;
    let header = JournalHeader::new(
        &campaign.file.name,
        &campaign.fingerprint,
        campaign.file.runs,
        [range.start, range.end],
        &campaign.controllers,
        &campaign.value_names(),
    );
    let journal_path = dir.join(JOURNAL_FILE);
    let resume_cmd = resume_command(a, file);
    let (journal, done) = match open_journal(&journal_path, &header, a.resume, &dir, &resume_cmd)? {
        Start::Complete => {
            println!(
                "{} holds the complete result of this campaign: nothing to do",
                dir.display()
            );
            return Ok(Outcome::Success);
        }
        Start::Fresh(j) => (j, Vec::new()),
        Start::Resumed(j, done) => (j, done),
    };
    let controller_index = |name: &str| {
        campaign
            .controllers
            .iter()
            .position(|c| c == name)
            .expect("the journal's controllers are the campaign's")
    };
    let finished: HashSet<(usize, usize)> = done
        .iter()
        .map(|r| (r.run, controller_index(&r.controller)))
        .collect();
    let all_jobs = campaign.runner().jobs(range.clone());
    let jobs: Vec<(usize, usize)> = all_jobs
        .iter()
        .copied()
        .filter(|j| !finished.contains(j))
        .collect();
    if a.resume && !done.is_empty() {
        eprintln!(
            "resuming from {}: {} of {} runs done, {} to run",
            journal_path.display(),
            done.len(),
            all_jobs.len(),
            jobs.len()
        );
    }
    signals::install();

    let bar = if a.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(all_jobs.len() as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} elapsed, eta {eta}")
            .expect("valid template"),
    );
    bar.set_position(done.len() as u64);
    bar.reset_eta();
    let start = Instant::now();
    // Records go to the journal from one writer thread, so that the workers never wait for
    // the disk. A record is written (one write, one fsync) as soon as it comes, with what
    // else is queued; records that come within SYNC_GAP of the last sync are gathered and
    // written together once it has passed. **Choice:** a gap of 10 ms: runs of a few
    // milliseconds would otherwise wake the writer once each, which on a loaded machine costs
    // the workers their turn on the CPU (measured: +50 % wall time for 2.5 ms runs on one
    // thread, +10-20 % with the gap; nothing measurable for runs of 50 ms).
    const SYNC_GAP: std::time::Duration = std::time::Duration::from_millis(10);
    let journal_failed = AtomicBool::new(false);
    let (new_records, journaled, journal_result) = std::thread::scope(|s| {
        let (tx, rx) = mpsc::channel::<RunRecord>();
        let failed = &journal_failed;
        let writer = s.spawn(move || {
            let mut journal = journal;
            let mut written = 0usize;
            let mut last_sync: Option<Instant> = None;
            while let Ok(first) = rx.recv() {
                if let Some(wait) = last_sync.and_then(|t| SYNC_GAP.checked_sub(t.elapsed())) {
                    std::thread::sleep(wait);
                }
                let mut batch = vec![first];
                batch.extend(rx.try_iter());
                last_sync = Some(Instant::now());
                if let Err(e) = journal.append(&batch) {
                    failed.store(true, Ordering::SeqCst);
                    return (written, Err(e));
                }
                written += batch.len();
            }
            (written, Ok(()))
        });
        let records = pool.install(|| {
            campaign.run_jobs(
                &jobs,
                &|r| {
                    let _ = tx.send(r.clone());
                    bar.inc(1);
                },
                &|| signals::stop_requested() || failed.load(Ordering::Relaxed),
            )
        });
        drop(tx);
        let (written, result) = writer.join().expect("the journal writer does not panic");
        (records, written, result)
    });
    bar.finish_and_clear();
    let elapsed = start.elapsed().as_secs_f64();
    let kept = done.len() + journaled;
    if let Err(e) = journal_result {
        return Err(WriteFailed(format!(
            "writing the journal failed: {e}\nthe {kept} of {} runs journaled before are kept in \
             {}; free some space, then continue with: {resume_cmd}",
            all_jobs.len(),
            journal_path.display()
        ))
        .into());
    }
    if done.len() + new_records.len() < all_jobs.len() {
        let sig = signals::received().expect("only a signal stops the runs early");
        eprintln!(
            "stopped by {}: {kept} of {} runs done, kept in {} (the runs in flight finished)\n\
             continue with: {resume_cmd}",
            sig.name(),
            all_jobs.len(),
            journal_path.display()
        );
        return Ok(Outcome::Interrupted(sig));
    }
    let n_new = new_records.len();
    let mut records = done;
    records.extend(new_records);
    records.sort_by_key(|r| (r.run, controller_index(&r.controller)));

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
    let w = write_campaign_with_view(&manifest, &records, &a.out, !a.no_figures, worst.as_ref())
        .map_err(|e| {
            WriteFailed(format!(
                "writing the results failed: {e}\nthe files written before are whole; every run \
                 is kept in {}: free some space, then finish with: {resume_cmd}",
                journal_path.display()
            ))
        })?;
    if let Err(e) = remove_journal(&journal_path) {
        eprintln!("warning: the results are complete, but {e}");
    }
    println!(
        "{} runs ({} cases x {} controllers) in {:.1} s on {} threads{}\n",
        records.len(),
        range.len(),
        campaign.controllers.len(),
        elapsed,
        pool.current_num_threads(),
        if n_new < records.len() {
            format!(" ({} of them from the journal)", records.len() - n_new)
        } else {
            String::new()
        }
    );
    print!("{}", w.table);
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

/// Runs `uam campaign merge ...`.
fn merge(m: &MergeArgs) -> CliResult {
    let (manifest, records) = merge_campaigns(&m.dirs)?;
    check_writable(&m.out.join(&manifest.name))?;
    let worst = uam_report::viewer::merge_worst(&m.dirs, &records, &manifest.controllers)?;
    let w = write_campaign_with_view(&manifest, &records, &m.out, !m.no_figures, Some(&worst))
        .map_err(|e| {
            WriteFailed(format!(
                "writing the merged results failed: {e}\nthe files written before are whole; \
                 the shard folders are untouched"
            ))
        })?;
    println!("merged {} folders: {} runs\n", m.dirs.len(), records.len());
    print!("{}", w.table);
    println!("\nresults in {}", w.dir.display());
    Ok(Outcome::Success)
}
