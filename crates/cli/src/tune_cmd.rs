//! `uam tune`: CMA-ES over a controller's gains against a scenario or a campaign's cases,
//! with a checkpoint per generation, and the result folder. The command parses its
//! arguments, steps a [`Tuner`] (uam-tune) while it prints the progress and watches for
//! signals, and has the folder written by `uam_report::tune`.
//!
//! ```text
//! out/<name>/
//!   best.toml          the tuned [[controllers]] block, usable in a scenario as it is
//!   history.csv        stage, generation, evaluations, best, median, step size
//!   checkpoint.json    the optimizer's state after the last generation (for --resume)
//!   tradeoff.csv       with [tradeoff]: each weight's best on the two terms
//!   summary.md  index.html
//!   figures/convergence.{png,svg}  figures/tradeoff.{png,svg}
//!   scenario/<name>/   a scenario base: starting and tuned gains at the base's integrator
//!   validation/<name>/ the validation cases: the same tables and figures as a campaign
//! ```

use crate::outputs::{check_writable, shell_word, WriteFailed};
use crate::{signals, CliResult, Outcome};
use anyhow::{anyhow, bail, Context};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::ThreadPool;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;
use uam_report::tune::{write_comparison, write_search, TuneRun, WrittenTuning};
use uam_report::write_json_atomic;
use uam_tune::{Checkpoint, Tuned, Tuner, Tuning};

/// Arguments of `uam tune`.
#[derive(Args, Debug)]
pub struct TuneArgs {
    /// The tune file.
    file: PathBuf,
    /// Folder for the results (the tuning writes `<out>/<name>/`).
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Continue from `<out>/<name>/checkpoint.json` (written after every generation); the
    /// result is the one an uninterrupted tuning gives.
    #[arg(long)]
    resume: bool,
    /// No progress bar, and only the final lines.
    #[arg(long)]
    quiet: bool,
    /// Stop after this many generations of this invocation, leaving the checkpoint (to
    /// test --resume).
    #[arg(long, hide = true)]
    stop_after: Option<u64>,
}

/// The command that continues this tuning from its checkpoint.
fn resume_command(a: &TuneArgs) -> String {
    format!(
        "uam tune {} --out {} --resume",
        shell_word(&a.file.to_string_lossy()),
        shell_word(&a.out.to_string_lossy())
    )
}

fn read_checkpoint(path: &Path, tuning: &Tuning) -> anyhow::Result<Checkpoint> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        anyhow!(
            "bad input\n  {}: --resume: no checkpoint to resume from ({e}); run without --resume",
            path.display()
        )
    })?;
    let ck: Checkpoint = serde_json::from_str(&text).map_err(|e| {
        anyhow!(
            "bad input\n  {}:{}:{}: not a checkpoint of `uam tune`: {e}",
            path.display(),
            e.line(),
            e.column()
        )
    })?;
    if let Err(why) = tuning.check_checkpoint(&ck) {
        // The field at fault: the fingerprint, or (same tuning, another shape) the
        // optimizer's state; where it is (the file's first line when it is absent).
        let (field, value) = if ck.fingerprint != tuning.fingerprint {
            ("fingerprint", format!("{:?}", ck.fingerprint))
        } else {
            ("optimizer", format!("of stage {}", ck.stage))
        };
        let at = text.find(&format!("\"{field}\"")).unwrap_or(0);
        let (line, col) = uam_config::SourceMap::new(&text).line_col(at);
        bail!(
            "bad input\n  {}:{line}:{col}: field `{field}`: value {value} {why}\n  (tune file {})",
            path.display(),
            tuning.path.display()
        );
    }
    Ok(ck)
}

/// Runs `uam tune`. An error once results are being written (the checkpoint, `best.toml`,
/// the pages) is a [`WriteFailed`] (exit 1: a full disk), one before is bad input (exit 2).
pub fn run(a: &TuneArgs) -> CliResult {
    let mut writing = false;
    tune(a, &mut writing).map_err(|e| {
        if writing {
            WriteFailed(format!(
                "writing the results failed: {}\nthe files written before are whole, none is \
                 truncated; the checkpoint of the last generation is kept",
                crate::message(&e)
            ))
            .into()
        } else {
            e
        }
    })
}

/// A tuning loaded, its folder and where its search starts.
struct Setup {
    tuning: Tuning,
    dir: PathBuf,
    ck_path: PathBuf,
    resume: Option<Checkpoint>,
    pool: ThreadPool,
}

/// Loads the tune file and the checkpoint to resume, checks the folder, starts the threads.
fn setup(a: &TuneArgs) -> anyhow::Result<Setup> {
    let tuning = Tuning::load(&a.file).map_err(|es| {
        anyhow!(
            "bad input\n{}",
            es.iter().map(|e| e.to_string()).collect::<String>()
        )
    })?;
    let dir = a.out.join(&tuning.file.name);
    let ck_path = dir.join("checkpoint.json");
    let resume = if a.resume {
        Some(read_checkpoint(&ck_path, &tuning)?)
    } else {
        // An interrupted tuning's checkpoint (no best.toml yet) is not overwritten silently.
        if ck_path.is_file() && !dir.join("best.toml").exists() {
            bail!(
                "bad input\n  {} holds the checkpoint of an interrupted tuning: continue it with \
                 `{}`, or delete it to start again",
                ck_path.display(),
                resume_command(a),
            );
        }
        None
    };
    // The result folder can be written, before any simulation.
    check_writable(&dir)?;
    signals::install();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.unwrap_or(0))
        .build()
        .context("starting worker threads")?;
    Ok(Setup {
        tuning,
        dir,
        ck_path,
        resume,
        pool,
    })
}

fn base_names(t: &Tuning) -> String {
    t.file
        .base
        .list()
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(" + ")
}

/// The progress bar over every stage's evaluations (hidden with `--quiet`).
fn progress_bar(a: &TuneArgs, t: &Tuning, lambda: u64) -> ProgressBar {
    let budget = t.budget();
    let per_stage = match (budget.generations, budget.evaluations) {
        (Some(g), Some(e)) => (g * lambda).min(e / lambda * lambda),
        (Some(g), None) => g * lambda,
        (None, Some(e)) => e / lambda * lambda,
        (None, None) => 0,
    };
    let bar = if a.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(per_stage * t.stages() as u64 + 1)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:30} {pos}/{len} evaluations, {elapsed}, eta {eta} {msg}",
        )
        .expect("valid template"),
    );
    bar
}

/// The first lines: what is tuned, and where a resumed tuning goes on.
fn print_start(a: &TuneArgs, s: &Setup, lambda: u64, bar: &ProgressBar) {
    let t = &s.tuning;
    let (n_cases, stages) = (t.n_cases(), t.stages());
    if !a.quiet {
        println!(
            "tuning {} of {} on {} case{} ({} free values, population {lambda}, {} stage{}) on {} threads",
            t.start_config.name,
            base_names(t),
            n_cases,
            if n_cases == 1 { "" } else { "s" },
            t.free.len(),
            stages,
            if stages == 1 { "" } else { "s" },
            s.pool.current_num_threads(),
        );
    }
    if let Some(ck) = &s.resume {
        let done: u64 =
            ck.finished.iter().map(|s| s.evaluations).sum::<u64>() + ck.optimizer.evaluations;
        bar.set_position(done);
        if !a.quiet {
            println!(
                "resuming from {} (stage {}, generation {})",
                s.ck_path.display(),
                ck.stage,
                ck.optimizer.generation
            );
        }
    }
}

/// How the search ended.
enum Search {
    /// Every stage ran.
    Done(uam_tune::Outcome),
    /// Stopped at a checkpoint: the command's outcome.
    Stopped(Outcome),
}

/// Steps the tuner to its end, writing the checkpoint after every generation; stops at it
/// on a signal or after `--stop-after` generations.
fn search(
    a: &TuneArgs,
    s: &mut Setup,
    bar: &ProgressBar,
    done: &AtomicU64,
    writing: &mut bool,
) -> anyhow::Result<Search> {
    let could_not = |e: String| anyhow!("the tuning could not go on: {e}");
    let tick = || {
        bar.inc(1);
        done.fetch_add(1, Ordering::Relaxed);
    };
    let (tuning, pool) = (&s.tuning, &s.pool);
    let mut tuner = pool
        .install(|| Tuner::new(tuning, s.resume.take()))
        .map_err(could_not)?;
    let mut this_run = 0u64;
    while let Some(g) = pool.install(|| tuner.step(&tick)).map_err(could_not)? {
        if let Err(e) = write_json_atomic(&s.ck_path, &g.checkpoint) {
            *writing = true;
            return Err(anyhow::Error::from(e).context(format!("writing {}", s.ck_path.display())));
        }
        bar.set_message(format!(
            "stage {}/{}, generation {}, best {:.5}, sigma {:.3}",
            g.stage + 1,
            g.stages,
            g.stats.generation,
            g.stats.best_so_far,
            g.stats.sigma
        ));
        this_run += 1;
        // A stop signal ends the tuning at this generation's checkpoint.
        if signals::stop_requested() || a.stop_after.is_some_and(|n| this_run >= n) {
            bar.finish_and_clear();
            return Ok(Search::Stopped(stopped(a, &s.ck_path, this_run)));
        }
    }
    let outcome = tuner
        .outcome()
        .ok_or_else(|| could_not("the search ended before its stages".into()))?;
    Ok(Search::Done(outcome))
}

/// Says where a stopped tuning's checkpoint is, and how to go on.
fn stopped(a: &TuneArgs, ck_path: &Path, this_run: u64) -> Outcome {
    if let Some(sig) = signals::received() {
        eprintln!(
            "stopped by {} after {this_run} generations of this run; the checkpoint is {}\n\
             continue with: {}",
            sig.name(),
            ck_path.display(),
            resume_command(a),
        );
        return Outcome::Interrupted(sig);
    }
    println!(
        "stopped after {this_run} generations; the checkpoint is {} (continue with --resume)",
        ck_path.display()
    );
    Outcome::Success
}

fn tune(a: &TuneArgs, writing: &mut bool) -> CliResult {
    let mut s = setup(a)?;
    let lambda = s
        .tuning
        .file
        .budget
        .population
        .unwrap_or_else(|| uam_tune::cmaes::default_population(s.tuning.free.len()))
        as u64;
    let bar = progress_bar(a, &s.tuning, lambda);
    print_start(a, &s, lambda, &bar);
    let start = Instant::now();
    let done = AtomicU64::new(0);
    let searched = search(a, &mut s, &bar, &done, writing)?;
    let seconds = start.elapsed().as_secs_f64();
    let outcome = match searched {
        Search::Done(outcome) => outcome,
        Search::Stopped(outcome) => return Ok(outcome),
    };
    let (tuning, dir) = (&s.tuning, &s.dir);
    // The starting and the best gains, measured again (best rounded as best.toml writes it).
    let mut tuned = s.pool.install(|| tuning.finish(outcome));
    // best.toml, and every file after it.
    *writing = true;
    write_search(dir, tuning, &tuned, &a.file.display().to_string())?;

    // The before/after comparison.
    bar.set_length(bar.position() + tuning.comparison_runs() as u64);
    bar.set_message("comparing the starting and the tuned gains");
    let cmp_start = Instant::now();
    s.pool.install(|| tuned.compare(tuning, &|| bar.inc(1)));
    let comparison_seconds = cmp_start.elapsed().as_secs_f64();
    bar.finish_and_clear();
    if let Some(sig) = signals::received() {
        // best.toml, history.csv and the figures above are whole (atomic writes); the
        // comparison pages are not started.
        eprintln!(
            "stopped by {} during the before/after comparison: best.toml and history.csv in {} \
             are whole, the comparison was not written\n\
             write it with: {} (the search itself is done)",
            sig.name(),
            dir.display(),
            resume_command(a),
        );
        return Ok(Outcome::Interrupted(sig));
    }
    let run = TuneRun {
        command_path: a.file.display().to_string(),
        threads: s.pool.current_num_threads(),
        evaluations_run: done.load(Ordering::Relaxed),
        seconds,
        comparison_seconds,
    };
    let written = write_comparison(dir, tuning, &tuned, &run)?;
    print_end(a, tuning, &tuned, &run, &written);
    Ok(Outcome::Success)
}

/// The last lines: the speed, the scores, the comparison's tables, where the files are.
fn print_end(a: &TuneArgs, t: &Tuning, tuned: &Tuned, run: &TuneRun, w: &WrittenTuning) {
    let (done, n_cases) = (run.evaluations_run, t.n_cases() as u64);
    println!(
        "{done} evaluations ({} runs) in {:.1} s on {} threads: {:.1} runs/s ({} in all)",
        done * n_cases,
        run.seconds,
        run.threads,
        done as f64 * n_cases as f64 / run.seconds.max(1e-9),
        tuned.evaluations
    );
    println!("\n{}", w.scores);
    if !a.quiet {
        for table in &w.scenarios {
            println!("{table}");
        }
        if let Some(table) = &w.campaign {
            println!("{table}");
        }
        if !w.p95_line.is_empty() {
            println!("{}", w.p95_line);
        }
    }
    println!(
        "tuned gains in {}; results in {}",
        w.dir.join("best.toml").display(),
        w.dir.display()
    );
}
