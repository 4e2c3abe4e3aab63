//! `uam convergence`: a convergence study of the integrator settings on scenarios and
//! campaigns (`uam_sim::convergence`), written to `convergence.csv` and `convergence.md`.

use crate::run_cmd::{shipped_scenario_dir, PAPER_SCENARIOS};
use crate::{CliResult, Outcome};
use anyhow::{anyhow, bail};
use clap::Args;
use std::path::{Path, PathBuf};
use uam_config::{format_f64, CampaignPlan, ConfigError, ScenarioFile};
use uam_report::{ensure_dir, markdown_table, write_atomic, CsvFile};
use uam_sim::convergence::{
    settings, study_campaign, study_scenario, Difference, Setting, Study, Tolerance,
    REFERENCE_SETTING,
};

/// Arguments of `uam convergence`.
#[derive(Args, Debug)]
pub struct ConvergenceArgs {
    /// Scenario or campaign files (a campaign file is one with a `base` key). Default: the
    /// paper's three scenarios and campaigns/paper-robustness.toml.
    pub files: Vec<PathBuf>,
    /// Cases of each campaign to run (its first ones).
    #[arg(long, default_value_t = 8)]
    pub cases: usize,
    /// Folder for convergence.csv and convergence.md.
    #[arg(long, default_value = "out/convergence")]
    pub out: PathBuf,
}

/// Whether `path` holds a campaign (a TOML table with a `base` key); anything else is read
/// as a scenario, whose loader reports what is wrong with it.
fn is_campaign(path: &Path) -> bool {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| t.parse::<toml::Table>().ok())
        .is_some_and(|t| t.contains_key("base"))
}

fn bad_input(es: Vec<ConfigError>) -> anyhow::Error {
    anyhow!(
        "bad input\n{}",
        es.iter().map(|e| e.to_string()).collect::<String>()
    )
}

/// What a study of one file needs before it runs.
enum Source {
    Scenario(Box<uam_sim::Scenario>),
    Campaign(Box<CampaignPlan>),
}

/// `rel 3.1e-5`, or `abs 4e-7` for a value near zero (where the absolute tolerance
/// applies), or `differs` for text or a missing value.
fn shown_diff(d: &Difference, tol: Tolerance) -> String {
    if !d.abs.is_finite() {
        return "differs".into();
    }
    match d.reference {
        uam_sim::convergence::Leaf::Number(r) if tol.rel * r.abs() >= tol.abs => {
            format!("rel {:.1e}", d.rel)
        }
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
    // Check every file before running anything.
    let mut sources = Vec::new();
    let mut problems = Vec::new();
    for f in &files {
        if is_campaign(f) {
            match CampaignPlan::load(f) {
                Ok(p) => sources.push(Source::Campaign(Box::new(p))),
                Err(es) => problems.extend(es),
            }
        } else {
            match ScenarioFile::load(f) {
                Ok(s) => sources.push(Source::Scenario(Box::new(s))),
                Err(es) => problems.extend(es),
            }
        }
    }
    if !problems.is_empty() {
        return Err(bad_input(problems));
    }
    // The output folder can be written, before any simulation.
    crate::outputs::check_writable(&a.out)?;
    let tol = Tolerance::default();
    let mut studies = Vec::new();
    for s in &sources {
        let st = match s {
            Source::Scenario(sc) => study_scenario(sc, &settings(sc.control_period()), tol)?,
            Source::Campaign(plan) => {
                let runner = plan.runner();
                let n = a.cases.min(plan.file.runs);
                // The control period of the base scenario (every case shares it).
                let ts = ScenarioFile::load(&plan.base_path)
                    .map_err(bad_input)?
                    .control_period();
                study_campaign(
                    &format!("{} (cases 0-{})", plan.file.name, n - 1),
                    &runner,
                    0..n,
                    |i, rng| plan.case(i, rng),
                    &settings(ts),
                    tol,
                )?
            }
        };
        println!(
            "\n== {}: {} runs per setting, against {}",
            st.source,
            st.settings[0].runs.len(),
            REFERENCE_SETTING.label()
        );
        print!("{}", markdown_table(&HEADERS, &table_rows(&st, false)));
        print!("{}", undetermined_note(&st, false));
        studies.push(st);
    }
    let pick_text = pick_sentence(&studies, tol);
    println!("\n{pick_text}");
    write_outputs(&a.out, &studies, tol, &pick_text).map_err(|e| {
        crate::outputs::WriteFailed(format!(
            "writing the results failed: {}\nthe files written before are whole, none is truncated",
            crate::message(&e)
        ))
    })?;
    println!(
        "Every metric in {}, the tables in {}.",
        a.out.join("convergence.csv").display(),
        a.out.join("convergence.md").display()
    );
    Ok(Outcome::Success)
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
    let runs: Vec<(String, usize)> = per_run
        .iter()
        .map(|(r, _)| (r.clone(), u.iter().filter(|(ur, _)| ur == r).count()))
        .filter(|(_, n)| *n > 0)
        .collect();
    let shown = if all { runs.len() } else { 6 };
    let list = |with_counts: bool| {
        let mut l: Vec<String> = runs
            .iter()
            .take(shown)
            .map(|(r, n)| {
                if with_counts {
                    format!("{r} ({n})")
                } else {
                    r.clone()
                }
            })
            .collect();
        if runs.len() > shown {
            l.push(format!("... ({} runs in all)", runs.len()));
        }
        l.join(", ")
    };
    if st.whole_runs {
        format!(
            "{} of the {} runs are not reproducible (a check moves one of their metrics out of \
             the tolerance) and left out: {}.\n",
            runs.len(),
            per_run.len(),
            list(false)
        )
    } else {
        format!(
            "{} of the {total} metrics are undetermined (a check moves them out of the \
             tolerance) and left out: {}.\n",
            u.len(),
            list(true)
        )
    }
}

/// The sentence naming the cheapest setting within tolerance everywhere.
fn pick_sentence(studies: &[Study], tol: Tolerance) -> String {
    let total = |setting: Setting| -> u64 {
        studies
            .iter()
            .flat_map(|s| s.summary())
            .filter(|r| r.setting == setting)
            .map(|r| r.evaluations)
            .sum()
    };
    let reference = total(REFERENCE_SETTING) as f64;
    // Candidates within tolerance on every file, cheapest first.
    let mut ok: Vec<(u64, Setting)> = studies
        .first()
        .map(|first| {
            first
                .settings
                .iter()
                .map(|s| s.setting)
                .filter(|s| !s.check && *s != REFERENCE_SETTING)
                .filter(|s| {
                    studies
                        .iter()
                        .all(|st| st.summary().iter().any(|r| r.setting == *s && r.within))
                })
                .map(|s| (total(s), s))
                .collect()
        })
        .unwrap_or_default();
    ok.sort_by_key(|(e, _)| *e);
    // The runs compared (reproducible runs of campaigns, every run of scenarios).
    let compared: usize = studies
        .iter()
        .map(|st| {
            let n = st.settings[0].runs.len();
            if st.whole_runs {
                n - st.runs_left_out().len()
            } else {
                n
            }
        })
        .sum();
    let head = format!(
        "Within {} % (relative, or {:e} absolute near zero) of {} on every compared metric \
         of every file",
        tol.rel * 100.0,
        tol.abs,
        REFERENCE_SETTING.label()
    );
    if ok.is_empty() {
        return format!("{head}: no cheaper setting.");
    }
    let list: Vec<String> = ok
        .iter()
        .map(|(e, s)| {
            format!(
                "{} ({:.2}x the evaluations)",
                s.label(),
                *e as f64 / reference
            )
        })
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

fn write_outputs(out: &Path, studies: &[Study], tol: Tolerance, pick: &str) -> anyhow::Result<()> {
    ensure_dir(out)?;
    let mut csv = CsvFile::new(
        out.join("convergence.csv"),
        &[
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
        ],
    )?;
    for st in studies {
        for (s, setting) in st.settings.iter().enumerate() {
            let diffs = st.differences(s);
            for (run, d) in diffs {
                let sample = setting
                    .runs
                    .iter()
                    .find(|r| r.run == run)
                    .expect("every difference belongs to a run");
                csv.write_row([
                    st.source.clone(),
                    setting.setting.label(),
                    run,
                    sample.evaluations.to_string(),
                    format!("{:.4}", sample.seconds),
                    d.metric.clone(),
                    d.reference.to_string(),
                    d.value.to_string(),
                    format_f64(d.abs),
                    format_f64(d.rel),
                    d.within().to_string(),
                ])?;
            }
        }
    }
    csv.finish()?;
    let mut md = String::from("# Convergence of the integrator settings\n\n");
    md.push_str(&format!(
        "Every metric of every run compared with {}: every leaf of `metrics.json` for a \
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
    ));
    for st in studies {
        md.push_str(&format!(
            "\n## {}\n\n{} runs per setting.\n\n",
            st.source,
            st.settings[0].runs.len()
        ));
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
                    shown_diff(d, tol)
                ));
            }
        }
    }
    md.push_str(&format!("\n{pick}\n"));
    write_atomic(out.join("convergence.md"), md.as_bytes())?;
    Ok(())
}
