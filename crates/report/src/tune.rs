//! The result folder of a tuning ([`uam_tune::Tuned`]):
//!
//! ```text
//! <dir>/
//!   best.toml          the tuned [[controllers]] block, usable in a scenario as it is
//!   history.csv        stage, weight, generation, evaluations, best, median, step size
//!   tradeoff.csv       with [tradeoff]: each weight's best on the two terms
//!   summary.md  index.html
//!   figures/convergence.{png,svg}  figures/tradeoff.{png,svg}
//!   scenario/<name>/   a scenario base: starting and tuned gains at the base's integrator
//!   validation/<name>/ the validation cases: the same tables and figures as a campaign
//! ```
//!
//! Written in two parts, as a tuning ends: [`write_search`] (best.toml, history.csv, the
//! figures and the trade-off, from the search alone), then [`write_comparison`] (the
//! before/after runs' folders, summary.md and index.html). [`write_tuning`] writes both.
//! (`checkpoint.json`, which the tuning writes after every generation, is the caller's.)

use crate::campaign::{write_campaign, Manifest, WrittenCampaign};
use crate::scenario::{summary_rows, write_scenario, WrittenScenario, SUMMARY_HEADERS};
use crate::{
    ensure_dir, format_f64, markdown_table, render, write_atomic, CsvFile, Figure, HtmlPage, Panel,
    ReportError, Series, SeriesStyle,
};
use std::path::{Path, PathBuf};
use uam_tune::tuning::{Comparison, HistoryRow, Score, StageResult};
use uam_tune::{TradeoffPoint, Tuned, Tuning};

/// What one invocation of a tuning did (for summary.md and index.html).
#[derive(Debug, Clone)]
pub struct TuneRun {
    /// The tune file as the user named it (best.toml's first line: `uam tune <path>`).
    pub command_path: String,
    /// Worker threads.
    pub threads: usize,
    /// Evaluations this invocation ran (a resumed tuning: those after the checkpoint).
    pub evaluations_run: u64,
    /// Wall time of those evaluations (s).
    pub seconds: f64,
    /// Wall time of the before/after comparison (s).
    pub comparison_seconds: f64,
}

/// The tables of a written tuning, as its pages show them (for a terminal).
#[derive(Debug, Clone)]
pub struct WrittenTuning {
    /// The folder.
    pub dir: PathBuf,
    /// The scores of the starting and the tuned gains on the tuning's cases (Markdown).
    pub scores: String,
    /// Each scenario base's table of the two controllers' runs.
    pub scenarios: Vec<String>,
    /// The comparison campaign's table.
    pub campaign: Option<String>,
    /// The 95th percentile of the joint RMSE after the payload, base and tuned (empty
    /// without a campaign).
    pub p95_line: String,
}

const SCORE_HEADERS: [&str; 4] = ["", "base gains", "tuned", "tuned / base"];
const FREE_HEADERS: [&str; 5] = ["value", "bounds", "scale", "search start", "tuned"];
const TRADEOFF_HEADERS: [&str; 5] = [
    "run",
    "term (x)",
    "versus (y)",
    "rotor TV (N/s)",
    "penalties",
];

/// A value in a table: 4 decimals in `[1e-3, 1e5)` (and 0), else 4 significant digits in
/// scientific notation; NaN as `-`.
pub fn fmt(v: f64) -> String {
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

fn row(label: String, start: f64, best: f64) -> Vec<String> {
    vec![label, fmt(start), fmt(best), ratio(best, start)]
}

fn penalties(s: &Score) -> String {
    if s.penalties.is_empty() {
        "none".to_string()
    } else {
        s.penalties
            .iter()
            .map(|(n, p)| format!("{n} {}", fmt(*p)))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// The rows comparing the starting and the tuned gains' scores.
pub fn score_rows(t: &Tuning, start: &Score, best: &Score) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    for (i, term) in t.file.objective.iter().enumerate() {
        let label = term
            .label
            .clone()
            .unwrap_or_else(|| term.metric.paths().join(" + "));
        let label = format!(
            "objective: {label} ({:?}, weight {})",
            term.aggregate, term.weight
        );
        rows.push(row(label.to_lowercase(), start.terms[i], best.terms[i]));
    }
    for (i, l) in t.file.constraints.limit.iter().enumerate() {
        let label = l
            .label
            .clone()
            .unwrap_or_else(|| l.metric.paths().join(" + "));
        rows.push(row(
            format!("limit: {label}"),
            start.limits[i],
            best.limits[i],
        ));
    }
    rows.push(row("rotor TV (N/s)".into(), start.rotor_tv, best.rotor_tv));
    let mut at_limit = row(
        "time at the limits (s)".into(),
        start.time_at_limit,
        best.time_at_limit,
    );
    at_limit[3] = String::new();
    rows.push(at_limit);
    rows.push(vec![
        "diverged cases".into(),
        format!("{} of {}", start.diverged, start.cases),
        format!("{} of {}", best.diverged, best.cases),
        "".into(),
    ]);
    rows.push(vec![
        "penalties".into(),
        penalties(start),
        penalties(best),
        "".into(),
    ]);
    rows.push(row(
        "score (objective + penalties)".into(),
        start.total,
        best.total,
    ));
    rows
}

/// The bases, joined: `a.toml + b.toml`.
fn base_names(t: &Tuning) -> String {
    t.file
        .base
        .list()
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(" + ")
}

fn plural(n: u64) -> &'static str {
    if n == 1 {
        ""
    } else {
        "s"
    }
}

/// The text of `best.toml`: two comment lines, then the `[[controllers]]` block.
pub fn best_toml(t: &Tuning, tuned: &Tuned, command_path: &str) -> Result<String, ReportError> {
    let body = tuned
        .controllers_toml(t)
        .map_err(|e| ReportError::invalid("best.toml", e))?;
    let free_list: Vec<String> = t.free.iter().map(|f| f.label()).collect();
    Ok(format!(
        "# `uam tune {}`: {} tuned on {} case(s) of {} ({} evaluations, score {} -> {}).\n\
         # Tuned: {}. Paste into a scenario's controllers.\n{body}",
        command_path,
        t.start_config.name,
        t.n_cases(),
        base_names(t),
        tuned.evaluations,
        fmt(tuned.start_score.total),
        fmt(tuned.best_score.total),
        free_list.join(", "),
    ))
}

/// Writes `history.csv`: one row per generation of every stage.
pub fn write_history(
    history: &[HistoryRow],
    stages: &[StageResult],
    path: &Path,
) -> Result<(), ReportError> {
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
    csv.finish()
}

fn log10_or_nan(v: f64) -> f64 {
    if v > 0.0 {
        v.log10()
    } else {
        f64::NAN
    }
}

fn convergence_figure(t: &Tuning, history: &[HistoryRow], dir: &Path) -> Result<(), ReportError> {
    let main: Vec<&HistoryRow> = history.iter().filter(|h| h.stage == 0).collect();
    let ev: Vec<f64> = main.iter().map(|h| h.evaluations as f64).collect();
    let lg = log10_or_nan;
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
    )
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

/// A term's label in the figures.
fn term_label(t: &Tuning, k: usize) -> String {
    let term = &t.file.objective[k];
    term.label
        .clone()
        .unwrap_or_else(|| term.metric.paths().join(" + "))
}

/// Both axes in decades: the weights move the values over orders of magnitude.
fn shown(p: &TradeoffPoint) -> (f64, f64) {
    (log10_or_nan(p.x), log10_or_nan(p.y))
}

fn finite_points<'a>(points: impl Iterator<Item = &'a TradeoffPoint>) -> Vec<(f64, f64)> {
    points
        .map(shown)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect()
}

fn span(v: impl Iterator<Item = f64> + Clone) -> f64 {
    let lo = v.clone().fold(f64::INFINITY, f64::min);
    let hi = v.fold(f64::NEG_INFINITY, f64::max);
    if hi > lo {
        hi - lo
    } else {
        1.0
    }
}

fn tradeoff_figure(
    t: &Tuning,
    points: &[TradeoffPoint],
    start: &TradeoffPoint,
    dir: &Path,
) -> Result<(), ReportError> {
    let Some(tr) = &t.file.tradeoff else {
        return Ok(());
    };
    let all = finite_points(points.iter().chain([start]));
    let dx = 0.012 * span(all.iter().map(|p| p.0));
    let dy = 0.02 * span(all.iter().map(|p| p.1));
    let mut front = finite_points(points.iter());
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut panel = Panel::new(
        "One whole tuning per weight of the x term",
        format!("log10 {}", term_label(t, tr.term)),
        format!("log10 {}", term_label(t, tr.versus)),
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
    render(&fig, &dir.join("tradeoff"))
}

/// Writes the trade-off's figure and `tradeoff.csv`.
fn write_tradeoff(t: &Tuning, tuned: &Tuned, dir: &Path) -> Result<(), ReportError> {
    let Some(tr) = &tuned.tradeoff else {
        return Ok(());
    };
    tradeoff_figure(t, &tr.points, &tr.start, &dir.join("figures"))?;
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
    for p in std::iter::once(&tr.start).chain(&tr.points) {
        let pen: f64 = p.score.penalties.iter().fold(0.0, |s, x| s + x.1);
        csv.write_row(vec![
            p.label.clone(),
            p.weight.map_or(String::new(), format_f64),
            format_f64(p.x),
            format_f64(p.y),
            format_f64(p.score.rotor_tv),
            p.score.diverged.to_string(),
            format_f64(pen),
        ])?;
    }
    csv.finish()
}

/// Writes the search's files into `dir`: `best.toml`, `history.csv`, the convergence
/// figure and, with `[tradeoff]`, the trade-off's figure and `tradeoff.csv`. Every file is
/// whole or absent (atomic writes).
pub fn write_search(
    dir: &Path,
    t: &Tuning,
    tuned: &Tuned,
    command_path: &str,
) -> Result<(), ReportError> {
    ensure_dir(dir)?;
    write_atomic(
        dir.join("best.toml"),
        best_toml(t, tuned, command_path)?.as_bytes(),
    )?;
    write_history(&tuned.history, &tuned.stages, &dir.join("history.csv"))?;
    let fdir = dir.join("figures");
    ensure_dir(&fdir)?;
    convergence_figure(t, &tuned.history, &fdir)?;
    write_tradeoff(t, tuned, dir)
}

/// The tables of the trade-off (recomputed from the points: the same as `tradeoff.csv`'s).
fn tradeoff_rows(tuned: &Tuned) -> Vec<Vec<String>> {
    let Some(tr) = &tuned.tradeoff else {
        return Vec::new();
    };
    std::iter::once(&tr.start)
        .chain(&tr.points)
        .map(|p| {
            let pen: f64 = p.score.penalties.iter().fold(0.0, |s, x| s + x.1);
            vec![
                p.label.clone(),
                fmt(p.x),
                fmt(p.y),
                fmt(p.score.rotor_tv),
                fmt(pen),
            ]
        })
        .collect()
}

/// The comparison's result folders: `scenario/<name>/` per scenario base, `validation/`.
fn write_comparison_runs(
    dir: &Path,
    t: &Tuning,
    cmp: &Comparison,
) -> Result<(Vec<WrittenScenario>, Option<WrittenCampaign>), ReportError> {
    let mut written_sc = Vec::new();
    for (sc, runs) in &cmp.scenarios {
        written_sc.push(write_scenario(sc, runs, &dir.join("scenario"))?);
    }
    let Some((c, records)) = &cmp.campaign else {
        return Ok((written_sc, None));
    };
    // The campaign's own manifest (a robot's metric columns for a campaign on a robot), its
    // description saying whose gains and which cases.
    let manifest = Manifest {
        description: format!(
            "{} with the base's and the tuned gains of {} ({} cases, seed {}{}).",
            c.file.name,
            t.start_config.name,
            c.file.runs,
            c.file.seed,
            if cmp.held_out {
                ", held out"
            } else {
                ": the tuning's own cases, not held out"
            }
        ),
        ..Manifest::of(c, 0..c.file.runs, records)
    };
    let w = write_campaign(&manifest, records, &dir.join("validation"), true)?;
    Ok((written_sc, Some(w)))
}

/// The line on the optimizer: its settings, its generations, this invocation's speed.
fn optimizer_line(t: &Tuning, tuned: &Tuned, run: &TuneRun) -> String {
    let main = &tuned.stages[0];
    let stages = t.stages();
    let lambda = t
        .file
        .budget
        .population
        .unwrap_or_else(|| uam_tune::cmaes::default_population(t.free.len()));
    let done = run.evaluations_run;
    let speed = done as f64 * t.n_cases() as f64 / run.seconds.max(1e-9);
    format!(
        "CMA-ES, population {lambda}, seed {}, sigma0 {}: {} generations, {} evaluations \
         ({} runs of {} s each), ended by {}{}; {done} evaluations run by this invocation in {:.1} s \
         on {} threads ({:.1} runs/s).",
        t.file.budget.seed,
        t.file.budget.sigma0,
        main.generations,
        main.evaluations,
        main.evaluations * t.n_cases() as u64,
        t.case_duration(),
        main.ended,
        if stages > 1 {
            format!("; all {stages} stages: {} evaluations", tuned.evaluations)
        } else {
            String::new()
        },
        run.seconds,
        run.threads,
        speed,
    )
}

/// The rows of the free values: bounds, scale, start, tuned value.
fn free_rows(t: &Tuning, tuned: &Tuned) -> Vec<Vec<String>> {
    t.free
        .iter()
        .zip(&tuned.best_values)
        .map(|(f, b)| {
            vec![
                f.label(),
                format!("[{}, {}]", f.bounds.low, f.bounds.high),
                format!("{:?}", f.bounds.scale).to_lowercase(),
                fmt(f.start),
                fmt(*b),
            ]
        })
        .collect()
}

/// The metrics the tuning reads, the base's gains against the tuned ones, on a robot
/// scenario's two runs (a Markdown table).
pub fn robot_table(t: &Tuning, runs: &[uam_sim::RobotControllerRun]) -> String {
    let values: Vec<serde_json::Value> = runs
        .iter()
        .map(|r| uam_tune::metric::to_value(&r.metrics))
        .collect();
    let number = |k: usize, p: &str| {
        values
            .get(k)
            .map_or(f64::NAN, |v| uam_tune::metric::number(v, p))
    };
    let status = |k: usize| {
        runs.get(k)
            .map_or("not run".to_string(), |r| format!("{:?}", r.result.status))
    };
    let mut rows = vec![vec![
        "status".to_string(),
        status(0),
        status(1),
        String::new(),
    ]];
    for p in &t.metric_paths {
        rows.push(row(format!("`{p}`"), number(0, p), number(1, p)));
    }
    markdown_table(&["metric", "base gains", "tuned", "tuned / base"], &rows)
}

fn integrator_text(t: &Tuning) -> String {
    t.file
        .integrator
        .map_or("each case's own".to_string(), |k| format!("{k:?}"))
}

/// The 95th percentile of the joint RMSE after the payload, base and tuned gains.
fn p95_line(w: &WrittenCampaign) -> String {
    let k = uam_sim::campaign::RUN_METRICS
        .iter()
        .position(|m| *m == "joint_rmse_payload")
        .unwrap_or(5);
    let p95: Vec<f64> = w.summary.iter().map(|s| s.metrics[k].1.p95).collect();
    if p95.len() != 2 {
        return String::new();
    }
    format!(
        "95th percentile of the joint RMSE after the payload: {} (base gains) -> {} (tuned), ratio {}.",
        fmt(p95[0]),
        fmt(p95[1]),
        ratio(p95[1], p95[0])
    )
}

/// Everything the pages show.
struct Pages<'a> {
    t: &'a Tuning,
    cmp: &'a Comparison,
    body: String,
    opt_line: String,
    free_rows: Vec<Vec<String>>,
    score_rows: Vec<Vec<String>>,
    tradeoff_rows: Vec<Vec<String>>,
    scenarios: Vec<WrittenScenario>,
    campaign: Option<WrittenCampaign>,
    p95_line: String,
    comparison_seconds: f64,
}

fn summary_md(p: &Pages) -> String {
    let t = p.t;
    let n_cases = t.n_cases() as u64;
    let mut md = format!(
        "# Tuning {}\n\n{}\n\nTuned: {} of `{}` on {} case{}; runs of the tuning with integrator {}.\n\n{}\n\n\
         ## Free values\n\n{}\n## Scores on the tuning's cases\n\n{}\n",
        t.file.name,
        t.file.description,
        t.start_config.name,
        base_names(t),
        n_cases,
        plural(n_cases),
        integrator_text(t),
        p.opt_line,
        markdown_table(&FREE_HEADERS, &p.free_rows),
        markdown_table(&SCORE_HEADERS, &p.score_rows),
    );
    for (w, (sc, _)) in p.scenarios.iter().zip(&p.cmp.scenarios) {
        md.push_str(&format!(
            "\n## The base's and the tuned gains on {} (its own integrator, {:?})\n\n{}\nFigures in `scenario/{}/`.\n",
            sc.name, sc.run.integrator_kind(), w.table, sc.name
        ));
    }
    for (sc, runs) in &p.cmp.robots {
        md.push_str(&format!(
            "\n## The base's and the tuned gains on {} (its own integrator, {:?})\n\n{}",
            sc.name,
            sc.run.integrator_kind(),
            robot_table(t, runs)
        ));
    }
    if let Some(w) = &p.campaign {
        md.push_str(&format!(
            "\n## {} cases ({})\n\n{}\n{}\nFigures in `validation/`. {:.1} s for the comparison.\n",
            if p.cmp.held_out { "Held-out" } else { "Tuning" },
            w.dir.display(),
            w.table,
            p.p95_line,
            p.comparison_seconds
        ));
    }
    if !p.tradeoff_rows.is_empty() {
        md.push_str(&format!(
            "\n## Trade-off\n\nEach weight: a whole tuning with the weight of the x term changed{}.\n\n{}\n",
            t.file
                .tradeoff
                .as_ref()
                .filter(|tr| !tr.without.is_empty())
                .map(|tr| format!(" and without {}", tr.without.join(", ")))
                .unwrap_or_default(),
            markdown_table(&TRADEOFF_HEADERS, &p.tradeoff_rows)
        ));
    }
    md.push_str("\n## Tuned controller (best.toml)\n\n```toml\n");
    md.push_str(&p.body);
    md.push_str("```\n");
    md
}

fn index_html(p: &Pages, dir: &Path) -> Result<(), ReportError> {
    let t = p.t;
    let fdir = dir.join("figures");
    let mut page = HtmlPage::new(format!("uam tune: {}", t.file.name));
    page.paragraph(t.file.description.clone());
    page.paragraph(format!(
        "Tuned: {} of {} on {} case(s); tuning runs with integrator {}.",
        t.start_config.name,
        base_names(t),
        t.n_cases(),
        integrator_text(t)
    ));
    page.paragraph(p.opt_line.clone());
    page.heading("Free values");
    page.table(&FREE_HEADERS, &p.free_rows);
    page.heading("Scores on the tuning's cases");
    page.table(&SCORE_HEADERS, &p.score_rows);
    page.figure_png_file(
        fdir.join("convergence.png"),
        "Best score so far, the generations' median and best, and the step size.",
    )?;
    if !p.tradeoff_rows.is_empty() {
        page.heading("Trade-off");
        page.table(&TRADEOFF_HEADERS, &p.tradeoff_rows);
        page.figure_png_file(
            fdir.join("tradeoff.png"),
            "Each point is the best of a whole tuning with that weight; the other cross, the starting gains.",
        )?;
    }
    comparison_html(p, &mut page)?;
    page.heading("Tuned controller (best.toml)");
    page.preformatted(p.body.clone());
    page.write(dir.join("index.html"))
}

fn comparison_html(p: &Pages, page: &mut HtmlPage) -> Result<(), ReportError> {
    for (w, (sc, runs)) in p.scenarios.iter().zip(&p.cmp.scenarios) {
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
    for (sc, runs) in &p.cmp.robots {
        page.heading(format!("The base's and the tuned gains on {}", sc.name));
        page.preformatted(robot_table(p.t, runs));
    }
    if let Some(w) = &p.campaign {
        page.heading(if p.cmp.held_out {
            "Held-out cases"
        } else {
            "Tuning cases"
        });
        page.preformatted(w.table.clone());
        if !p.p95_line.is_empty() {
            page.paragraph(p.p95_line.clone());
        }
        let png = w.dir.join("figures").join("joint_rmse_payload.png");
        if png.is_file() {
            page.figure_png_file(png, "Joint RMSE after the payload over the cases.")?;
        }
    }
    Ok(())
}

/// Writes the comparison's files into `dir` (after [`write_search`]): `scenario/`,
/// `validation/`, `summary.md` and `index.html`. `tuned` must hold its comparison
/// ([`Tuned::compare`]).
pub fn write_comparison(
    dir: &Path,
    t: &Tuning,
    tuned: &Tuned,
    run: &TuneRun,
) -> Result<WrittenTuning, ReportError> {
    let Some(cmp) = &tuned.comparison else {
        return Err(ReportError::invalid(
            dir,
            "the tuning's before/after comparison has not run",
        ));
    };
    let (scenarios, campaign) = write_comparison_runs(dir, t, cmp)?;
    let pages = Pages {
        t,
        cmp,
        body: tuned
            .controllers_toml(t)
            .map_err(|e| ReportError::invalid(dir.join("best.toml"), e))?,
        opt_line: optimizer_line(t, tuned, run),
        free_rows: free_rows(t, tuned),
        score_rows: score_rows(t, &tuned.start_score, &tuned.best_score),
        tradeoff_rows: tradeoff_rows(tuned),
        // [P]'s joint RMSE after the payload; a robot's campaign has its own columns.
        p95_line: match (&cmp.campaign, &campaign) {
            (Some((c, _)), Some(w)) if c.robot.is_none() => p95_line(w),
            _ => String::new(),
        },
        scenarios,
        campaign,
        comparison_seconds: run.comparison_seconds,
    };
    write_atomic(dir.join("summary.md"), summary_md(&pages).as_bytes())?;
    index_html(&pages, dir)?;
    Ok(WrittenTuning {
        dir: dir.to_path_buf(),
        scores: markdown_table(&SCORE_HEADERS, &pages.score_rows),
        scenarios: pages
            .scenarios
            .iter()
            .map(|w| w.table.clone())
            .chain(
                pages
                    .cmp
                    .robots
                    .iter()
                    .map(|(sc, runs)| format!("{}:\n{}", sc.name, robot_table(t, runs))),
            )
            .collect(),
        campaign: pages.campaign.as_ref().map(|w| w.table.clone()),
        p95_line: pages.p95_line,
    })
}

/// Writes a finished tuning's whole folder: [`write_search`], then [`write_comparison`].
pub fn write_tuning(
    dir: &Path,
    t: &Tuning,
    tuned: &Tuned,
    run: &TuneRun,
) -> Result<WrittenTuning, ReportError> {
    write_search(dir, t, tuned, &run.command_path)?;
    write_comparison(dir, t, tuned, run)
}
