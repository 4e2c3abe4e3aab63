//! `uam tune`: CMA-ES over a controller's gains against a scenario or a campaign's cases,
//! with a checkpoint per generation, and the result folder.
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
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;
use uam_report::campaign::{write_campaign, Manifest, WrittenCampaign};
use uam_report::scenario::{summary_rows, write_scenario, WrittenScenario, SUMMARY_HEADERS};
use uam_report::{
    ensure_dir, format_f64, markdown_table, render, write_atomic, write_json_atomic, CsvFile,
    Figure, HtmlPage, Panel, Series, SeriesStyle,
};
use uam_tune::score::Measurement;
use uam_tune::tuning::{HistoryRow, Score, StageResult};
use uam_tune::{Checkpoint, Tuning};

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

fn fmt(v: f64) -> String {
    if v.is_nan() {
        "-".into()
    } else if v == 0.0 || (v.abs() >= 1e-3 && v.abs() < 1e5) {
        format!("{v:.4}")
    } else {
        format!("{v:.3e}")
    }
}

fn ratio(a: f64, b: f64) -> String {
    if a.is_finite() && b.is_finite() && b != 0.0 {
        format!("{:.3}", a / b)
    } else {
        "-".into()
    }
}

/// The rows comparing the starting and the tuned gains' scores.
fn score_rows(t: &Tuning, start: &Score, best: &Score) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    for (i, term) in t.file.objective.iter().enumerate() {
        let label = term
            .label
            .clone()
            .unwrap_or_else(|| term.metric.paths().join(" + "));
        rows.push(vec![
            format!(
                "objective: {label} ({:?}, weight {})",
                term.aggregate, term.weight
            )
            .to_lowercase(),
            fmt(start.terms[i]),
            fmt(best.terms[i]),
            ratio(best.terms[i], start.terms[i]),
        ]);
    }
    for (i, l) in t.file.constraints.limit.iter().enumerate() {
        let label = l
            .label
            .clone()
            .unwrap_or_else(|| l.metric.paths().join(" + "));
        rows.push(vec![
            format!("limit: {label}"),
            fmt(start.limits[i]),
            fmt(best.limits[i]),
            ratio(best.limits[i], start.limits[i]),
        ]);
    }
    rows.push(vec![
        "rotor TV (N/s)".into(),
        fmt(start.rotor_tv),
        fmt(best.rotor_tv),
        ratio(best.rotor_tv, start.rotor_tv),
    ]);
    rows.push(vec![
        "time at the limits (s)".into(),
        fmt(start.time_at_limit),
        fmt(best.time_at_limit),
        "".into(),
    ]);
    rows.push(vec![
        "diverged cases".into(),
        format!("{} of {}", start.diverged, start.cases),
        format!("{} of {}", best.diverged, best.cases),
        "".into(),
    ]);
    let pen = |s: &Score| {
        if s.penalties.is_empty() {
            "none".to_string()
        } else {
            s.penalties
                .iter()
                .map(|(n, p)| format!("{n} {}", fmt(*p)))
                .collect::<Vec<_>>()
                .join(", ")
        }
    };
    rows.push(vec!["penalties".into(), pen(start), pen(best), "".into()]);
    rows.push(vec![
        "score (objective + penalties)".into(),
        fmt(start.total),
        fmt(best.total),
        ratio(best.total, start.total),
    ]);
    rows
}

/// A small `+` at `(x, y)`: two short segments, `dx`, `dy` its half-sizes.
fn marker(label: &str, x: f64, y: f64, dx: f64, dy: f64, color: usize) -> Vec<Series> {
    vec![
        Series::new(
            label,
            vec![x - dx, x + dx],
            vec![y, y],
            SeriesStyle::solid(color).with_width(3),
        ),
        Series::new(
            "",
            vec![x, x],
            vec![y - dy, y + dy],
            SeriesStyle::solid(color).with_width(3),
        ),
    ]
}

struct TradeoffPoint {
    label: String,
    weight: Option<f64>,
    x: f64,
    y: f64,
    score: Score,
}

fn convergence_figure(t: &Tuning, history: &[HistoryRow], dir: &Path) -> anyhow::Result<()> {
    let main: Vec<&HistoryRow> = history.iter().filter(|h| h.stage == 0).collect();
    let ev: Vec<f64> = main.iter().map(|h| h.evaluations as f64).collect();
    let lg = |v: f64| if v > 0.0 { v.log10() } else { f64::NAN };
    let p1 = Panel::new(
        format!("{}: score against evaluations", t.file.name),
        "evaluations",
        "log10 score",
    )
    .with_series(Series::new(
        "best so far",
        ev.clone(),
        main.iter().map(|h| lg(h.best_so_far)).collect(),
        SeriesStyle::solid(0),
    ))
    .with_series(Series::new(
        "generation's median",
        ev.clone(),
        main.iter().map(|h| lg(h.median)).collect(),
        SeriesStyle::dashed(1),
    ))
    .with_series(Series::new(
        "generation's best",
        ev.clone(),
        main.iter().map(|h| lg(h.best)).collect(),
        SeriesStyle::solid(2).with_width(1),
    ));
    let p2 =
        Panel::new("Step size", "evaluations", "sigma (scaled units)").with_series(Series::new(
            "sigma",
            ev,
            main.iter().map(|h| h.sigma).collect(),
            SeriesStyle::solid(3),
        ));
    render(
        &Figure::new("Convergence of the CMA-ES", vec![p1, p2], 2),
        &dir.join("convergence"),
    )?;
    Ok(())
}

fn tradeoff_figure(
    t: &Tuning,
    points: &[TradeoffPoint],
    start: &TradeoffPoint,
    dir: &Path,
) -> anyhow::Result<()> {
    let Some(tr) = &t.file.tradeoff else {
        return Ok(());
    };
    let label = |k: usize| {
        let term = &t.file.objective[k];
        term.label
            .clone()
            .unwrap_or_else(|| term.metric.paths().join(" + "))
    };
    // Both axes in decades: the weights move the values over orders of magnitude.
    let lg = |v: f64| if v > 0.0 { v.log10() } else { f64::NAN };
    let shown = |p: &TradeoffPoint| (lg(p.x), lg(p.y));
    let all: Vec<(f64, f64)> = points
        .iter()
        .chain([start])
        .map(shown)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    let span = |v: Vec<f64>| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if hi > lo {
            hi - lo
        } else {
            1.0
        }
    };
    let dx = 0.012 * span(all.iter().map(|p| p.0).collect());
    let dy = 0.02 * span(all.iter().map(|p| p.1).collect());
    let mut front: Vec<(f64, f64)> = points
        .iter()
        .map(shown)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut panel = Panel::new(
        "One whole tuning per weight of the x term",
        format!("log10 {}", label(tr.term)),
        format!("log10 {}", label(tr.versus)),
    )
    .with_series(Series::new(
        "",
        front.iter().map(|p| p.0).collect(),
        front.iter().map(|p| p.1).collect(),
        SeriesStyle::dashed(7).with_width(1),
    ));
    for (i, p) in std::iter::once(start).chain(points).enumerate() {
        let (x, y) = shown(p);
        if x.is_finite() && y.is_finite() {
            for s in marker(&p.label, x, y, dx, dy, i) {
                panel = panel.with_series(s);
            }
        }
    }
    let mut fig = Figure::new(format!("{}: trade-off", t.file.name), vec![panel], 1);
    fig.panel_size = (800, 520);
    render(&fig, &dir.join("tradeoff"))?;
    Ok(())
}

fn write_history(
    history: &[HistoryRow],
    stages: &[StageResult],
    path: &Path,
) -> anyhow::Result<()> {
    let mut csv = CsvFile::new(
        path,
        &[
            "stage",
            "weight",
            "generation",
            "evaluations",
            "best",
            "median",
            "step_size",
            "generation_best",
        ],
    )?;
    for h in history {
        let w = stages
            .iter()
            .find(|s| s.stage == h.stage)
            .and_then(|s| s.weight)
            .map_or(String::new(), format_f64);
        csv.write_row(vec![
            h.stage.to_string(),
            w,
            h.generation.to_string(),
            h.evaluations.to_string(),
            format_f64(h.best_so_far),
            format_f64(h.median),
            format_f64(h.sigma),
            format_f64(h.best),
        ])?;
    }
    csv.finish()?;
    Ok(())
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

#[allow(clippy::too_many_lines)] // split by its owner's change to the tuner, not here
fn tune(a: &TuneArgs, writing: &mut bool) -> CliResult {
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
    let threads = pool.current_num_threads();

    let base_names = tuning
        .file
        .base
        .list()
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(" + ");
    let stages = tuning.stages();
    let budget = tuning.budget();
    let lambda = tuning
        .file
        .budget
        .population
        .unwrap_or_else(|| uam_tune::cmaes::default_population(tuning.free.len()));
    let per_stage = match (budget.generations, budget.evaluations) {
        (Some(g), Some(e)) => (g * lambda as u64).min(e / lambda as u64 * lambda as u64),
        (Some(g), None) => g * lambda as u64,
        (None, Some(e)) => e / lambda as u64 * lambda as u64,
        (None, None) => 0,
    };
    let n_cases = tuning.cases.len() as u64;
    let bar = if a.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(per_stage * stages as u64 + 1)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:30} {pos}/{len} evaluations, {elapsed}, eta {eta} {msg}",
        )
        .expect("valid template"),
    );
    if !a.quiet {
        println!(
            "tuning {} of {} on {} case{} ({} free values, population {lambda}, {} stage{}) on {threads} threads",
            tuning.start_config.name,
            base_names,
            n_cases,
            if n_cases == 1 { "" } else { "s" },
            tuning.free.len(),
            stages,
            if stages == 1 { "" } else { "s" },
        );
    }
    if let Some(ck) = &resume {
        let done: u64 =
            ck.finished.iter().map(|s| s.evaluations).sum::<u64>() + ck.optimizer.evaluations;
        bar.set_position(done);
        if !a.quiet {
            println!(
                "resuming from {} (stage {}, generation {})",
                ck_path.display(),
                ck.stage,
                ck.optimizer.generation
            );
        }
    }
    let start = Instant::now();
    let done = AtomicU64::new(0);
    let mut this_run = 0u64;
    let mut write_error: Option<anyhow::Error> = None;
    let outcome = pool.install(|| {
        tuning.run(
            resume,
            &|| {
                bar.inc(1);
                done.fetch_add(1, Ordering::Relaxed);
            },
            |ck, p| {
                if let Err(e) = write_json_atomic(&ck_path, ck) {
                    write_error = Some(e.into());
                    return false;
                }
                bar.set_message(format!(
                    "stage {}/{}, generation {}, best {:.5}, sigma {:.3}",
                    p.stage + 1,
                    p.stages,
                    p.stats.generation,
                    p.stats.best_so_far,
                    p.stats.sigma
                ));
                this_run += 1;
                // A stop signal ends the tuning at this generation's checkpoint.
                !signals::stop_requested() && a.stop_after.is_none_or(|n| this_run < n)
            },
        )
    });
    let tuning_time = start.elapsed().as_secs_f64();
    let done = done.load(Ordering::Relaxed);
    if let Some(e) = write_error {
        *writing = true;
        return Err(e.context(format!("writing {}", ck_path.display())));
    }
    let outcome = outcome.map_err(|e| anyhow!("the tuning could not go on: {e}"))?;
    let Some(outcome) = outcome else {
        bar.finish_and_clear();
        if let Some(sig) = signals::received() {
            eprintln!(
                "stopped by {} after {this_run} generations of this run; the checkpoint is {}\n\
                 continue with: {}",
                sig.name(),
                ck_path.display(),
                resume_command(a),
            );
            return Ok(Outcome::Interrupted(sig));
        }
        println!(
            "stopped after {this_run} generations; the checkpoint is {} (continue with --resume)",
            ck_path.display()
        );
        return Ok(Outcome::Success);
    };
    let evaluations: u64 = outcome.stages.iter().map(|s| s.evaluations).sum();
    let main = &outcome.stages[0];

    // The starting and the best gains, measured again (best rounded as best.toml writes it).
    let scoring = tuning.scoring(0);
    let best_values = tuning.rounded(&main.best);
    let mut configs = vec![tuning.start_config.clone(), tuning.config(&best_values)];
    for s in &outcome.stages[1..] {
        configs.push(tuning.config(&tuning.rounded(&s.best)));
    }
    let measured: Vec<Measurement> = pool.install(|| tuning.measure_configs(&configs));
    let reference = measured[0].clone();
    let start_score = tuning.score(&configs[0], &reference, &reference, &scoring);
    let best_score = tuning.score(&configs[1], &measured[1], &reference, &scoring);

    // best.toml, and every file after it.
    *writing = true;
    let tuned = tuning.tuned_config(&main.best);
    #[derive(serde::Serialize)]
    struct Block {
        controllers: [uam_config::ControllerEntry; 1],
    }
    let body = toml::to_string(&Block {
        controllers: [uam_config::ControllerEntry {
            nominal_params: tuning.start_nominal_params.clone(),
            config: tuned.clone(),
        }],
    })
    .context("writing best.toml")?;
    let free_list: Vec<String> = tuning.free.iter().map(|f| f.label()).collect();
    let best_toml = format!(
        "# `uam tune {}`: {} tuned on {} case(s) of {} ({} evaluations, score {} -> {}).\n\
         # Tuned: {}. Paste into a scenario's controllers.\n{body}",
        a.file.display(),
        tuning.start_config.name,
        n_cases,
        base_names,
        evaluations,
        fmt(start_score.total),
        fmt(best_score.total),
        free_list.join(", "),
    );
    write_atomic(dir.join("best.toml"), best_toml.as_bytes())?;
    write_history(&outcome.history, &outcome.stages, &dir.join("history.csv"))?;
    let fdir = dir.join("figures");
    ensure_dir(&fdir)?;
    convergence_figure(&tuning, &outcome.history, &fdir)?;

    // The trade-off.
    let mut tradeoff_rows = Vec::new();
    let mut tradeoff_md = String::new();
    if let Some(tr) = &tuning.file.tradeoff {
        // Each point scored as its own run scored it (its weight, its constraints).
        let point = |label: String, weight: Option<f64>, k: usize, stage: usize| {
            let score = tuning.score(
                &configs[k],
                &measured[k],
                &reference,
                &tuning.scoring(stage),
            );
            TradeoffPoint {
                label,
                weight,
                x: score.terms[tr.term],
                y: score.terms[tr.versus],
                score,
            }
        };
        let start_pt = point(
            format!("{} as in the base", tuning.start_config.name),
            None,
            0,
            0,
        );
        let main_pt = point(
            format!("tuned (weight {})", tuning.file.objective[tr.term].weight),
            Some(tuning.file.objective[tr.term].weight),
            1,
            0,
        );
        let mut pts = vec![main_pt];
        for (k, s) in outcome.stages[1..].iter().enumerate() {
            pts.push(point(
                format!("weight {}", s.weight.unwrap_or(f64::NAN)),
                s.weight,
                2 + k,
                s.stage,
            ));
        }
        tradeoff_figure(&tuning, &pts, &start_pt, &fdir)?;
        let mut csv = CsvFile::new(
            dir.join("tradeoff.csv"),
            &[
                "run",
                "weight",
                "term",
                "versus",
                "rotor_tv",
                "diverged",
                "penalties",
            ],
        )?;
        for p in std::iter::once(&start_pt).chain(&pts) {
            let pen: f64 = p.score.penalties.iter().fold(0.0, |s, x| s + x.1);
            let row = vec![
                p.label.clone(),
                p.weight.map_or(String::new(), format_f64),
                format_f64(p.x),
                format_f64(p.y),
                format_f64(p.score.rotor_tv),
                p.score.diverged.to_string(),
                format_f64(pen),
            ];
            csv.write_row(row.clone())?;
            tradeoff_rows.push(vec![
                p.label.clone(),
                fmt(p.x),
                fmt(p.y),
                fmt(p.score.rotor_tv),
                fmt(pen),
            ]);
        }
        csv.finish()?;
        tradeoff_md = markdown_table(
            &[
                "run",
                "term (x)",
                "versus (y)",
                "rotor TV (N/s)",
                "penalties",
            ],
            &tradeoff_rows,
        );
    }

    // The before/after comparison.
    let n_compare = tuning.comparison_runs() as u64;
    bar.set_length(bar.position() + n_compare);
    bar.set_message("comparing the starting and the tuned gains");
    let cmp_start = Instant::now();
    let cmp = pool.install(|| tuning.compare(&tuned, &|| bar.inc(1)));
    let cmp_time = cmp_start.elapsed().as_secs_f64();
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
    let mut written_sc: Vec<WrittenScenario> = Vec::new();
    for (sc, runs) in &cmp.scenarios {
        written_sc.push(write_scenario(sc, runs, &dir.join("scenario"))?);
    }
    let mut written_c: Option<WrittenCampaign> = None;
    if let Some((c, records)) = &cmp.campaign {
        let n_env = records.iter().map(|r| r.envelope.len()).max().unwrap_or(0);
        let manifest = Manifest {
            name: c.file.name.clone(),
            description: format!(
                "{} with the base's and the tuned gains of {} ({} cases, seed {}{}).",
                c.file.name,
                tuning.start_config.name,
                c.file.runs,
                c.file.seed,
                if cmp.held_out {
                    ", held out"
                } else {
                    ": the tuning's own cases, not held out"
                }
            ),
            fingerprint: c.fingerprint.clone(),
            runs: c.file.runs,
            controllers: c.controllers.clone(),
            values: c.value_names(),
            envelope_times: c.envelope_times(n_env),
            cases: [0, c.file.runs],
        };
        written_c = Some(write_campaign(
            &manifest,
            records,
            &dir.join("validation"),
            true,
        )?);
    }

    // summary.md and index.html.
    let free_rows: Vec<Vec<String>> = tuning
        .free
        .iter()
        .zip(&best_values)
        .map(|(f, b)| {
            vec![
                f.label(),
                format!("[{}, {}]", f.bounds.low, f.bounds.high),
                format!("{:?}", f.bounds.scale).to_lowercase(),
                fmt(f.start),
                fmt(*b),
            ]
        })
        .collect();
    let free_headers = ["value", "bounds", "scale", "search start", "tuned"];
    let score_headers = ["", "base gains", "tuned", "tuned / base"];
    let srows = score_rows(&tuning, &start_score, &best_score);
    let integrator = tuning
        .file
        .integrator
        .map_or("each case's own".to_string(), |k| format!("{k:?}"));
    let speed = done as f64 * n_cases as f64 / tuning_time.max(1e-9);
    let opt_line = format!(
        "CMA-ES, population {lambda}, seed {}, sigma0 {}: {} generations, {} evaluations \
         ({} runs of {} s each), ended by {}{}; {done} evaluations run by this invocation in {:.1} s \
         on {threads} threads ({:.1} runs/s).",
        tuning.file.budget.seed,
        tuning.file.budget.sigma0,
        main.generations,
        main.evaluations,
        main.evaluations * n_cases,
        tuning.cases[0].duration(),
        main.ended,
        if stages > 1 {
            format!("; all {stages} stages: {evaluations} evaluations")
        } else {
            String::new()
        },
        tuning_time,
        speed,
    );
    let mut md = format!(
        "# Tuning {}\n\n{}\n\nTuned: {} of `{}` on {} case{}; runs of the tuning with integrator {}.\n\n{}\n\n\
         ## Free values\n\n{}\n## Scores on the tuning's cases\n\n{}\n",
        tuning.file.name,
        tuning.file.description,
        tuning.start_config.name,
        base_names,
        n_cases,
        if n_cases == 1 { "" } else { "s" },
        integrator,
        opt_line,
        markdown_table(&free_headers, &free_rows),
        markdown_table(&score_headers, &srows),
    );
    for (w, (sc, _)) in written_sc.iter().zip(&cmp.scenarios) {
        md.push_str(&format!(
            "\n## The base's and the tuned gains on {} (its own integrator, {:?})\n\n{}\nFigures in `scenario/{}/`.\n",
            sc.name, sc.run.integrator_kind(), w.table, sc.name
        ));
    }
    let mut p95_line = String::new();
    if let Some(w) = &written_c {
        let k = uam_sim::campaign::RUN_METRICS
            .iter()
            .position(|m| *m == "joint_rmse_payload")
            .unwrap_or(5);
        let p95: Vec<f64> = w.summary.iter().map(|s| s.metrics[k].1.p95).collect();
        if p95.len() == 2 {
            p95_line = format!(
                "95th percentile of the joint RMSE after the payload: {} (base gains) -> {} (tuned), ratio {}.",
                fmt(p95[0]),
                fmt(p95[1]),
                ratio(p95[1], p95[0])
            );
        }
        md.push_str(&format!(
            "\n## {} cases ({})\n\n{}\n{p95_line}\nFigures in `validation/`. {:.1} s for the comparison.\n",
            if cmp.held_out { "Held-out" } else { "Tuning" },
            written_c
                .as_ref()
                .map(|w| w.dir.display().to_string())
                .unwrap_or_default(),
            w.table,
            cmp_time
        ));
    }
    if !tradeoff_md.is_empty() {
        md.push_str(&format!(
            "\n## Trade-off\n\nEach weight: a whole tuning with the weight of the x term changed{}.\n\n{}\n",
            tuning
                .file
                .tradeoff
                .as_ref()
                .filter(|t| !t.without.is_empty())
                .map(|t| format!(" and without {}", t.without.join(", ")))
                .unwrap_or_default(),
            tradeoff_md
        ));
    }
    md.push_str("\n## Tuned controller (best.toml)\n\n```toml\n");
    md.push_str(&body);
    md.push_str("```\n");
    write_atomic(dir.join("summary.md"), md.as_bytes())?;

    let mut page = HtmlPage::new(format!("uam tune: {}", tuning.file.name));
    page.paragraph(tuning.file.description.clone());
    page.paragraph(format!(
        "Tuned: {} of {} on {} case(s); tuning runs with integrator {}.",
        tuning.start_config.name, base_names, n_cases, integrator
    ));
    page.paragraph(opt_line.clone());
    page.heading("Free values");
    page.table(&free_headers, &free_rows);
    page.heading("Scores on the tuning's cases");
    page.table(&score_headers, &srows);
    page.figure_png_file(
        fdir.join("convergence.png"),
        "Best score so far, the generations' median and best, and the step size.",
    )?;
    if !tradeoff_rows.is_empty() {
        page.heading("Trade-off");
        page.table(
            &[
                "run",
                "term (x)",
                "versus (y)",
                "rotor TV (N/s)",
                "penalties",
            ],
            &tradeoff_rows,
        );
        page.figure_png_file(
            fdir.join("tradeoff.png"),
            "Each point is the best of a whole tuning with that weight; the other cross, the starting gains.",
        )?;
    }
    for (w, (sc, runs)) in written_sc.iter().zip(&cmp.scenarios) {
        page.heading(format!("The base's and the tuned gains on {}", sc.name));
        page.table(&SUMMARY_HEADERS, &summary_rows(runs));
        for (stem, cap) in [
            (
                "zoom",
                "Zoom on the payload response (the starting gains beside the tuned ones).",
            ),
            ("controls", "Rotor thrusts and joint torques."),
        ] {
            let png = w.dir.join("figures").join(format!("{stem}.png"));
            if png.is_file() {
                page.figure_png_file(png, cap)?;
            }
        }
    }
    if let Some(w) = &written_c {
        page.heading(if cmp.held_out {
            "Held-out cases"
        } else {
            "Tuning cases"
        });
        page.preformatted(w.table.clone());
        if !p95_line.is_empty() {
            page.paragraph(p95_line.clone());
        }
        let png = w.dir.join("figures").join("joint_rmse_payload.png");
        if png.is_file() {
            page.figure_png_file(png, "Joint RMSE after the payload over the cases.")?;
        }
    }
    page.heading("Tuned controller (best.toml)");
    page.preformatted(body.clone());
    page.write(dir.join("index.html"))?;

    println!(
        "{done} evaluations ({} runs) in {:.1} s on {threads} threads: {:.1} runs/s ({evaluations} in all)",
        done * n_cases,
        tuning_time,
        speed
    );
    println!("\n{}", markdown_table(&score_headers, &srows));
    if !a.quiet {
        for w in &written_sc {
            println!("{}", w.table);
        }
        if let Some(w) = &written_c {
            println!("{}", w.table);
        }
        if !p95_line.is_empty() {
            println!("{p95_line}");
        }
    }
    println!(
        "tuned gains in {}; results in {}",
        dir.join("best.toml").display(),
        dir.display()
    );
    Ok(Outcome::Success)
}
