//! The files of a convergence study (`uam_sim::convergence`): `convergence.csv`, every
//! metric of every run at every setting, and `convergence.md`, each source's summary table
//! and the conclusion; and the text `uam convergence` prints as each source ends.

use crate::error::ReportError;
use crate::fsio::{ensure_dir, format_f64, write_atomic, CsvFile};
use crate::html::markdown_table;
use crate::text::{wrap, WIDTH};
use std::path::Path;
use uam_sim::convergence::{
    CampaignStatistics, Conclusion, ConvergenceResult, Difference, Leaf, Study, Tolerance,
    REFERENCE_SETTING, RUNS_BEYOND_FACTOR, STATISTIC_REL,
};

/// The columns of `convergence.csv`.
pub const CSV_HEADERS: [&str; 11] = [
    "source",
    "integrator",
    "run",
    "evaluations",
    "seconds",
    "metric",
    "reference",
    "value",
    "abs_diff",
    "rel_diff",
    "within",
];

/// The columns of a summary table.
const HEADERS: [&str; 8] = [
    "integrator",
    "evaluations",
    "x ref",
    "time (s)",
    "x ref",
    "worst metric",
    "difference",
    "within",
];

/// `rel 3.1e-5`, or `abs 4e-7` for a value near zero (where the absolute tolerance
/// applies), or `differs` for text or a missing value.
pub fn shown_diff(d: &Difference, tol: Tolerance) -> String {
    if !d.abs.is_finite() {
        return "differs".into();
    }
    match d.reference {
        Leaf::Number(r) if tol.rel * r.abs() >= tol.abs => format!("rel {:.1e}", d.rel),
        _ => format!("abs {:.1e}", d.abs),
    }
}

/// The rows of a study's summary table; `with_run` adds the worst metric's run.
fn table_rows(st: &Study, with_run: bool) -> Vec<Vec<String>> {
    let sum = st.summary();
    let ref_evals = sum[0].evaluations.max(1) as f64;
    let ref_secs = sum[0].seconds.max(1e-12);
    sum.iter()
        .map(|r| {
            let (worst, diff) = match &r.worst {
                Some((run, d)) if d.score > 0.0 => (
                    if with_run {
                        format!("{run}: {}", d.metric)
                    } else {
                        d.metric.clone()
                    },
                    shown_diff(d, st.tolerance),
                ),
                _ => ("-".into(), "0".into()),
            };
            vec![
                r.setting.label(),
                r.evaluations.to_string(),
                format!("{:.2}", r.evaluations as f64 / ref_evals),
                format!("{:.2}", r.seconds),
                format!("{:.2}", r.seconds / ref_secs),
                worst,
                diff,
                if r.setting.check {
                    format!("check: {} differ", r.outside_all)
                } else if r.within {
                    "yes".into()
                } else {
                    format!("no ({} of {})", r.outside, r.compared)
                },
            ]
        })
        .collect()
}

/// The runs with a metric left out and how many of theirs, in the order of the runs.
fn runs_left_out(st: &Study) -> Vec<(String, usize)> {
    let u = st.undetermined();
    st.metrics_per_run()
        .iter()
        .map(|(r, _)| (r.clone(), u.iter().filter(|(ur, _)| ur == r).count()))
        .filter(|(_, n)| *n > 0)
        .collect()
}

/// What the checks leave out of the comparisons: metrics of a scenario, runs of a
/// campaign; `all` lists every run concerned, else the first few.
fn undetermined_note(st: &Study, all: bool) -> String {
    let u = st.undetermined();
    let per_run = st.metrics_per_run();
    let total: usize = per_run.iter().map(|(_, n)| n).sum();
    if u.is_empty() {
        return format!("Every one of the {total} metrics is determined (the checks agree).\n");
    }
    let runs = runs_left_out(st);
    let shown = if all { runs.len() } else { 6 };
    let mut list: Vec<String> = runs
        .iter()
        .take(shown)
        .map(|(r, n)| {
            if st.whole_runs {
                r.clone()
            } else {
                format!("{r} ({n})")
            }
        })
        .collect();
    if runs.len() > shown {
        list.push(format!("... ({} runs in all)", runs.len()));
    }
    let list = list.join(", ");
    if st.whole_runs {
        format!(
            "{} of the {} runs are not reproducible (a check moves one of their metrics out of \
             the tolerance) and left out: {list}.\n",
            runs.len(),
            per_run.len(),
        )
    } else {
        format!(
            "{} of the {total} metrics are undetermined (a check moves them out of the \
             tolerance) and left out: {list}.\n",
            u.len(),
        )
    }
}

/// The columns of a summary table on a terminal (which fits 100 columns): the costs as
/// ratios to the reference, no worst metric (`convergence.md` names it).
const TERMINAL_HEADERS: [&str; 5] = [
    "integrator",
    "x evaluations",
    "x time",
    "difference",
    "within",
];

/// What `uam convergence` prints as a source's study ends: its heading, its summary table
/// (integrator, cost ratios, difference, within) and what the checks leave out, within
/// [`WIDTH`] columns.
pub fn terminal_summary(st: &Study) -> String {
    let rows: Vec<Vec<String>> = table_rows(st, false)
        .into_iter()
        .map(|r| {
            let [label, _, evals, _, time, _, diff, within] =
                <[String; 8]>::try_from(r).unwrap_or_else(|_| unreachable!("8 columns"));
            vec![label, evals, time, diff, within]
        })
        .collect();
    let text = format!(
        "\n== {}: {} runs per setting, against {}\n{}{}",
        st.source,
        st.settings[0].runs.len(),
        REFERENCE_SETTING.label(),
        markdown_table(&TERMINAL_HEADERS, &rows),
        undetermined_note(st, false)
    );
    wrap(&text, WIDTH, "  ")
}

/// The sentence naming the settings within tolerance everywhere, cheapest first.
pub fn conclusion_text(c: &Conclusion) -> String {
    let tol = c.tolerance;
    let compared = c.compared_runs;
    let head = format!(
        "Within {} % (relative, or {:e} absolute near zero) of {} on every compared metric \
         of every file",
        tol.rel * 100.0,
        tol.abs,
        c.reference.label()
    );
    if c.cheaper.is_empty() {
        return format!("{head}: no cheaper setting.");
    }
    let list: Vec<String> = c
        .cheaper
        .iter()
        .map(|s| format!("{} ({:.2}x the evaluations)", s.setting.label(), s.ratio))
        .collect();
    // The rule of three: no failure in n runs bounds the failure rate by about 3/n (95 %),
    // a bound worth saying only from 4 runs on.
    let bound = if compared > 3 {
        format!(
            " A setting that fails in none of these {compared} runs may still fail in up to \
             about 3 in {compared} of such runs (95 %): check a choice on more cases before \
             shipping it."
        )
    } else {
        format!(
            " {compared} run{} compared: too few to bound how often the setting fails \
             elsewhere; check a choice on more cases before shipping it.",
            if compared == 1 { "" } else { "s" }
        )
    };
    format!(
        "{head}: {}.{bound} An evaluation of Dormand-Prince costs more than one of RK4 \
         (stages, error estimate): compare their wall times or instruction counts too.",
        list.join(", ")
    )
}

/// `convergence.csv`: every row of [`ConvergenceResult::rows`].
fn write_csv(path: &Path, result: &ConvergenceResult) -> Result<(), ReportError> {
    let mut csv = CsvFile::new(path, &CSV_HEADERS)?;
    for r in result.rows() {
        csv.write_row([
            r.source,
            r.integrator,
            r.run,
            r.evaluations.to_string(),
            format!("{:.4}", r.seconds),
            r.metric,
            r.reference.to_string(),
            r.value.to_string(),
            format_f64(r.abs_diff),
            format_f64(r.rel_diff),
            r.within.to_string(),
        ])?;
    }
    csv.finish()
}

/// The first paragraph of `convergence.md`: what is compared and how.
fn md_intro(tol: Tolerance) -> String {
    format!(
        "# Convergence of the integrator settings\n\n\
         Every metric of every run compared with {}: every leaf of `metrics.json` for a \
         scenario, what `runs.csv` reports (status, divergence time, per-run metrics) for a \
         campaign. A metric agrees when it is within {} % relative, or {:e} absolute for \
         values near zero; text must be equal. Six checks of the reference, solutions at \
         least as accurate (RK4 at 0.5 ms, DP45 at 1e-12, and RK4 at 1 ms from initial \
         coordinates moved by 1e-15 in four sign patterns), find the metrics the model does \
         not determine to that tolerance (a check and the reference disagree: round-off or \
         chaos decides them, not the integrator's accuracy); those are left out of the \
         comparison of every setting: the metric in a scenario, the whole run in a \
         campaign. Cost: evaluations of \
         the plant's forward dynamics (and the wall time, which depends on the machine's \
         load), over every run of the setting, with their ratios to the reference (`x ref`). \
         `within`: whether every determined metric agrees (else how many of how many do \
         not); for a check, how many metrics it moves out of the tolerance.\n",
        REFERENCE_SETTING.label(),
        tol.rel * 100.0,
        tol.abs,
    )
}

/// A source's section of `convergence.md`: its table, what the checks leave out, and the
/// largest differences of each setting outside the tolerance.
fn md_section(st: &Study) -> String {
    let mut md = format!(
        "\n## {}\n\n{} runs per setting.\n\n",
        st.source,
        st.settings[0].runs.len()
    );
    md.push_str(&markdown_table(&HEADERS, &table_rows(st, true)));
    md.push('\n');
    md.push_str(&undetermined_note(st, true));
    for (s, r) in st.summary().iter().enumerate() {
        if r.within {
            continue;
        }
        let mut outside: Vec<(String, Difference)> = st
            .compared(s)
            .into_iter()
            .filter(|(_, d)| !d.within())
            .collect();
        outside.sort_by(|a, b| b.1.score.total_cmp(&a.1.score));
        md.push_str(&format!(
            "\n{}: {} metrics outside the tolerance; the largest:\n\n",
            r.setting.label(),
            r.outside
        ));
        for (run, d) in outside.iter().take(5) {
            md.push_str(&format!(
                "- {run}: `{}` = {} against {} ({})\n",
                d.metric,
                d.value,
                d.reference,
                shown_diff(d, st.tolerance)
            ));
        }
    }
    md
}

/// The text of `convergence.md`.
pub fn convergence_markdown(result: &ConvergenceResult) -> String {
    let mut md = md_intro(result.tolerance);
    for st in &result.studies {
        md.push_str(&md_section(st));
    }
    md.push_str(&format!("\n{}\n", conclusion_text(&result.conclusion())));
    for cs in result.statistics() {
        md.push_str(&statistics_section(&cs));
    }
    md
}

/// The columns of `statistics.csv`.
pub const STATISTICS_HEADERS: [&str; 7] = [
    "source",
    "statistic",
    "setting",
    "kind",
    "value",
    "allowed",
    "within",
];

/// `statistics.csv`: per campaign, per statistic, its value at the reference, each check
/// and each candidate (with the move allowed and, for a candidate, whether it is within).
fn write_statistics_csv(path: &Path, stats: &[CampaignStatistics]) -> Result<(), ReportError> {
    let mut csv = CsvFile::new(path, &STATISTICS_HEADERS)?;
    for cs in stats {
        for r in cs.records() {
            csv.write_row([
                r.source.to_string(),
                r.statistic.to_string(),
                r.setting.to_string(),
                r.kind.as_str().to_string(),
                format_f64(r.value),
                format_f64(r.allowed),
                r.within.map_or(String::new(), |w| w.to_string()),
            ])?;
        }
    }
    csv.finish()
}

/// A campaign's statistics section of `convergence.md`: the verdict of each candidate and
/// the table of every statistic.
pub fn statistics_section(cs: &CampaignStatistics) -> String {
    let mut md = format!(
        "\n## {}: statistics\n\nWhat the campaign's summary reports (per controller the \
         success rate, the median and 95th percentile of each per-run metric over the \
         completed runs) at {}, at its checks ({}) and at each candidate. A candidate passes \
         when every statistic moves by at most max({} % relative, the largest move of a \
         check), and at most {RUNS_BEYOND_FACTOR}x the checks' {} runs have a metric beyond \
         the per-run tolerance. Per-run differences are reported, not judged.\n\n",
        cs.source,
        cs.reference.0,
        cs.checks.join("; "),
        STATISTIC_REL * 100.0,
        cs.checks_beyond,
    );
    let ref_evals = cs.reference.1.max(1) as f64;
    let headers = [
        "setting",
        "x ref evaluations",
        "statistics outside",
        "worst (move / allowed)",
        "runs beyond 0.1 %",
        "passes",
    ];
    let rows: Vec<Vec<String>> = cs
        .verdicts
        .iter()
        .map(|v| {
            let worst = v
                .worst
                .as_ref()
                .map_or("-".into(), |(n, s)| format!("{n} ({s:.2})"));
            vec![
                v.setting.clone(),
                format!("{:.3}", v.evaluations as f64 / ref_evals),
                format!("{} of {}", v.statistics_outside, cs.rows.len()),
                worst,
                format!(
                    "{} (limit {})",
                    v.runs_beyond,
                    RUNS_BEYOND_FACTOR * cs.checks_beyond
                ),
                if v.passes { "yes" } else { "no" }.into(),
            ]
        })
        .collect();
    md.push_str(&markdown_table(&headers, &rows));
    let passing: Vec<&str> = cs
        .verdicts
        .iter()
        .filter(|v| v.passes)
        .map(|v| v.setting.as_str())
        .collect();
    md.push_str(&format!(
        "\nPasses: {}.\n\n",
        if passing.is_empty() {
            "none".into()
        } else {
            passing.join(", ")
        }
    ));
    md.push_str(&statistics_table(cs));
    md
}

/// Every statistic at the reference, the checks and the candidates.
fn statistics_table(cs: &CampaignStatistics) -> String {
    let mut headers = vec!["statistic".to_string(), cs.reference.0.clone()];
    headers.extend(cs.checks.iter().cloned());
    headers.push("allowed".into());
    headers.extend(cs.candidates.iter().cloned());
    let rows: Vec<Vec<String>> = cs
        .rows
        .iter()
        .map(|r| {
            let mut row = vec![r.name.clone(), format!("{:.6}", r.reference)];
            row.extend(r.checks.iter().map(|v| format!("{v:.6}")));
            row.push(format!("{:.2e}", r.allowed));
            row.extend(
                r.candidates
                    .iter()
                    .zip(&r.within)
                    .map(|(v, w)| format!("{v:.6}{}", if *w { "" } else { " (out)" })),
            );
            row
        })
        .collect();
    markdown_table(&headers, &rows)
}

/// Writes `convergence.csv` and `convergence.md` into `out` (created if missing), each
/// atomically.
pub fn write_convergence(out: &Path, result: &ConvergenceResult) -> Result<(), ReportError> {
    ensure_dir(out)?;
    write_csv(&out.join("convergence.csv"), result)?;
    let stats = result.statistics();
    if !stats.is_empty() {
        write_statistics_csv(&out.join("statistics.csv"), &stats)?;
    }
    write_atomic(
        out.join("convergence.md"),
        convergence_markdown(result).as_bytes(),
    )
}
