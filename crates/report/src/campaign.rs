//! The result folder of a campaign, and reading it back to merge shards.
//!
//! ```text
//! out/<campaign>/
//!   campaign.json   name, fingerprint, total runs, which cases this folder holds
//!   runs.csv        one row per case and controller: sampled values, status, metrics
//!   envelope.csv    position error norm per case and controller, every envelope period
//!   summary.md  summary.json  index.html   (the page: with the worst cases in 3-D)
//!   worst/<controller>.json      the worst case of each controller, for the page's 3-D view
//!   figures/<metric>.{png,svg}   distributions per controller
//!   figures/envelope.{png,svg}   median and 5-95 % band of the position error over time
//!   journal.jsonl   only while the campaign runs, or after it was interrupted (`journal`)
//! ```
//! A merged folder is written by the same function from the records read back, so merging
//! shards gives the same files as one whole run (numbers are written so that they read back
//! exactly).

use crate::error::ReportError;
use crate::fsio::{ensure_dir, format_f64, write_atomic, write_json_atomic, CsvFile};
use crate::html::{markdown_table, HtmlPage};
use crate::plot::{render_envelope, render_histograms, Distribution, EnvelopeGroup};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use uam_plot::{quantile_sorted, sorted_finite};
use uam_sim::campaign::{
    paper_metric_columns, CaseStatus, MetricColumn, RunRecord, RUN_METRICS, RUN_METRIC_UNITS,
};

/// What `campaign.json` records.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Campaign name.
    pub name: String,
    /// Description.
    pub description: String,
    /// Fingerprint of the campaign and base scenario texts.
    pub fingerprint: String,
    /// Total number of cases of the campaign.
    pub runs: usize,
    /// Controllers, in order.
    pub controllers: Vec<String>,
    /// Names of the varied values.
    pub values: Vec<String>,
    /// Times of the envelope samples (s).
    pub envelope_times: Vec<f64>,
    /// The cases this folder holds: `[start, end)`.
    pub cases: [usize; 2],
    /// The per-run metrics of a campaign on a robot file's robot, in the columns of
    /// `runs.csv` (empty for \[P\]'s robot: [`RUN_METRICS`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub metrics: Vec<MetricInfo>,
}

/// One per-run metric of a campaign on a robot, as `campaign.json` records it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct MetricInfo {
    /// Name (the column of `runs.csv`).
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Whether `summary.md` shows it.
    pub summary: bool,
}

impl Manifest {
    /// The columns of its records' metrics: [`RUN_METRICS`] for \[P\]'s robot, those of
    /// `campaign.json` for a robot's.
    pub fn metric_columns(&self) -> Vec<MetricColumn> {
        if self.metrics.is_empty() {
            return paper_metric_columns();
        }
        self.metrics
            .iter()
            .map(|m| MetricColumn {
                name: m.name.clone(),
                unit: m.unit.clone(),
                summary: m.summary,
            })
            .collect()
    }

    /// The names of its records' metrics ([`Manifest::metric_columns`]), in their order.
    pub fn metric_names(&self) -> Vec<String> {
        self.metric_columns().into_iter().map(|c| c.name).collect()
    }

    /// The summary of `records` (runs of this campaign) per controller, over every metric of
    /// its records by name ([`Manifest::metric_names`]): what `summary.json` and
    /// `summary.md` hold, and what Python's `CampaignResult.summary` gives.
    pub fn summarize(&self, records: &[RunRecord]) -> Vec<ControllerSummary> {
        summarize_named(records, &self.controllers, &self.metric_names())
    }

    /// Indices of the metrics charted as distributions: \[P\]'s six, or a robot's
    /// position and tilt metrics and time at the limits.
    fn charted(&self) -> Vec<usize> {
        if self.metrics.is_empty() {
            return vec![0, 1, 3, 5, 6, 9];
        }
        self.metrics
            .iter()
            .enumerate()
            .filter(|(_, m)| {
                m.summary && (m.name.starts_with("pos_") || m.name.starts_with("tilt_max"))
                    || m.name == "time_at_limit"
            })
            .map(|(k, _)| k)
            .collect()
    }
}

impl Manifest {
    /// The manifest of `records`, the runs of the cases `cases` of `plan`: its envelope
    /// times as long as the longest run's envelope.
    pub fn of(
        plan: &uam_config::CampaignPlan,
        cases: std::ops::Range<usize>,
        records: &[RunRecord],
    ) -> Manifest {
        let n_env = records.iter().map(|r| r.envelope.len()).max().unwrap_or(0);
        Manifest {
            name: plan.file.name.clone(),
            description: plan.file.description.clone(),
            fingerprint: plan.fingerprint.clone(),
            runs: plan.file.runs,
            controllers: plan.controllers.clone(),
            values: plan.value_names(),
            envelope_times: plan.envelope_times(n_env),
            cases: [cases.start, cases.end],
            metrics: match plan.robot {
                Some(_) => plan
                    .runner()
                    .metric_columns()
                    .into_iter()
                    .map(|c| MetricInfo {
                        name: c.name,
                        unit: c.unit,
                        summary: c.summary,
                    })
                    .collect(),
                None => Vec::new(),
            },
        }
    }
}

fn header(m: &Manifest) -> Vec<String> {
    let mut h = vec!["run".to_string(), "controller".to_string()];
    h.extend(m.values.iter().cloned());
    h.push("status".into());
    h.push("reason".into());
    h.extend(m.metric_columns().into_iter().map(|c| c.name));
    h
}

/// The label of a metric column, with its unit.
fn column_label(c: &MetricColumn) -> String {
    format!("{} ({})", c.name, c.unit)
}

/// Human labels of the metrics with units.
pub fn metric_label(k: usize) -> String {
    format!("{} ({})", RUN_METRICS[k], RUN_METRIC_UNITS[k])
}

/// The summary for a terminal (within 100 columns for names of controllers up to 16
/// characters): runs, success rate, and the medians of the position error, the joints'
/// error after the payload and the rotors' total variation over the completed runs;
/// `summary.md` has every metric's median and 95th percentile.
///
/// For a campaign on a robot file's robot (its summaries name other metrics), the medians of
/// `pos_rmse`, `pos_max`, `tilt_max` and `time_at_limit`.
pub fn terminal_table(s: &[ControllerSummary]) -> String {
    let paper = s.first().is_none_or(|c| {
        c.metrics.len() == RUN_METRICS.len()
            && c.metrics.iter().zip(RUN_METRICS).all(|((n, _), r)| n == r)
    });
    let (shown, labels): (Vec<usize>, Vec<String>) = if paper {
        (
            [0, 5, 6].to_vec(),
            [0, 5, 6].iter().map(|k| metric_label(*k)).collect(),
        )
    } else {
        [
            ("pos_rmse", "m"),
            ("pos_max", "m"),
            ("tilt_max", "rad"),
            ("time_at_limit", "s"),
        ]
        .iter()
        .filter_map(|(n, u)| {
            let k = s[0].metrics.iter().position(|(m, _)| m == n)?;
            Some((k, format!("{n} ({u})")))
        })
        .unzip()
    };
    let mut headers = vec!["controller".to_string(), "runs".into(), "success".into()];
    headers.extend(labels);
    let rows: Vec<Vec<String>> = s
        .iter()
        .map(|c| {
            let mut r = vec![
                c.controller.clone(),
                c.runs.to_string(),
                format!("{:.1} %", 100.0 * c.success_rate),
            ];
            r.extend(shown.iter().map(|k| {
                let st = c.metrics[*k].1;
                if st.median.is_finite() {
                    format!("{:.4}", st.median)
                } else {
                    "-".into()
                }
            }));
            r
        })
        .collect();
    format!(
        "{}Medians over the completed runs; every metric's median and 95th percentile in \
         summary.md.\n",
        markdown_table(&headers, &rows)
    )
}

fn summary_table(
    s: &[ControllerSummary],
    cols: &[MetricColumn],
) -> (Vec<String>, Vec<Vec<String>>) {
    let shown: Vec<usize> = (0..cols.len()).filter(|k| cols[*k].summary).collect();
    let mut headers = vec!["controller".to_string(), "runs".into(), "success".into()];
    for &k in &shown {
        headers.push(format!("{} median / p95", column_label(&cols[k])));
    }
    let rows = s
        .iter()
        .map(|c| {
            let mut r = vec![
                c.controller.clone(),
                c.runs.to_string(),
                format!("{:.1} %", 100.0 * c.success_rate),
            ];
            for &k in &shown {
                let st = c.metrics[k].1;
                r.push(if st.median.is_finite() {
                    format!("{:.4} / {:.4}", st.median, st.p95)
                } else {
                    "-".into()
                });
            }
            r
        })
        .collect();
    (headers, rows)
}

/// What was written.
#[derive(Debug, Clone)]
pub struct WrittenCampaign {
    /// The folder.
    pub dir: PathBuf,
    /// The summary table (markdown).
    pub table: String,
    /// The summaries.
    pub summary: Vec<ControllerSummary>,
}

/// Writes a campaign's folder under `out/<name>/` from its records (sorted by case, then in
/// the order of the controllers). With `figures`, the distributions and the envelope too.
pub fn write_campaign(
    m: &Manifest,
    records: &[RunRecord],
    out: &Path,
    figures: bool,
) -> Result<WrittenCampaign, ReportError> {
    write_campaign_with_view(m, records, out, figures, None)
}

/// As [`write_campaign`]; with `figures`, also the worst case of each controller in 3-D
/// on the page and in `worst/` ([`crate::viewer::campaign_view`] runs them again,
/// [`crate::viewer::merge_worst`] takes them from the shards).
pub fn write_campaign_with_view(
    m: &Manifest,
    records: &[RunRecord],
    out: &Path,
    figures: bool,
    worst: Option<&crate::viewer::WorstCases>,
) -> Result<WrittenCampaign, ReportError> {
    let dir = out.join(&m.name);
    ensure_dir(&dir)?;
    write_json_atomic(dir.join("campaign.json"), m)?;
    write_runs_csv(&dir, m, records)?;
    write_envelope_csv(&dir, m, records)?;
    let cols = m.metric_columns();
    let summary = m.summarize(records);
    write_summary_json(&dir, m, &summary)?;
    let (headers, rows) = summary_table(&summary, &cols);
    let table = markdown_table(&headers, &rows);
    let md = format!(
        "# Campaign {}\n\n{}\n\nCases {}..{} of {}, varied: {}.\nMedians and 95th percentiles over the completed runs; success = completed runs.\n\n{}",
        m.name,
        m.description,
        m.cases[0],
        m.cases[1],
        m.runs,
        if m.values.is_empty() { "nothing".to_string() } else { m.values.join(", ") },
        table
    );
    write_atomic(dir.join("summary.md"), md.as_bytes())?;
    if figures {
        write_page(&dir, m, records, (&headers, &rows), worst)?;
    }
    Ok(WrittenCampaign {
        dir,
        table,
        summary,
    })
}

/// `runs.csv` in `dir`: one row per record (run, controller, sampled values, status,
/// reason, metrics), under [`header`].
fn write_runs_csv(dir: &Path, m: &Manifest, records: &[RunRecord]) -> Result<(), ReportError> {
    let mut csv = CsvFile::new(dir.join("runs.csv"), &header(m))?;
    for r in records {
        let mut row = vec![r.run.to_string(), r.controller.clone()];
        row.extend(r.values.iter().cloned());
        row.push(r.status.to_string());
        row.push(r.reason.clone());
        row.extend(r.metrics.iter().map(|v| format_f64(*v)));
        csv.write_row(row)?;
    }
    csv.finish()
}

/// `envelope.csv` in `dir`: one row per record (run, controller, then the position error
/// norm (m) at each of the manifest's envelope times, `NaN` past a run's end).
fn write_envelope_csv(dir: &Path, m: &Manifest, records: &[RunRecord]) -> Result<(), ReportError> {
    let mut eh = vec!["run".to_string(), "controller".to_string()];
    eh.extend(
        m.envelope_times
            .iter()
            .map(|t| format!("e_{}", format_f64(*t))),
    );
    let mut env = CsvFile::new(dir.join("envelope.csv"), &eh)?;
    for r in records {
        let mut row = vec![r.run.to_string(), r.controller.clone()];
        row.extend(
            (0..m.envelope_times.len())
                .map(|k| format_f64(r.envelope.get(k).copied().unwrap_or(f64::NAN))),
        );
        env.write_row(row)?;
    }
    env.finish()
}

/// `summary.json` in `dir`: per controller, the runs, completed runs, success rate and
/// each metric's median and 95th percentile.
fn write_summary_json(
    dir: &Path,
    m: &Manifest,
    summary: &[ControllerSummary],
) -> Result<(), ReportError> {
    let json = serde_json::json!({
        "campaign": m.name,
        "cases": m.cases,
        "runs_per_controller": m.cases[1] - m.cases[0],
        "note": "medians and 95th percentiles over the completed runs of each controller",
        "controllers": summary.iter().map(|c| serde_json::json!({
            "controller": c.controller,
            "runs": c.runs,
            "completed": c.completed,
            "success_rate": c.success_rate,
            "metrics": c.metrics.iter().map(|(n, s)| (n.clone(), serde_json::json!({"median": s.median, "p95": s.p95}))).collect::<serde_json::Map<_, _>>(),
        })).collect::<Vec<_>>(),
    });
    write_json_atomic(dir.join("summary.json"), &json)
}

/// The completed runs of controller `name` among `records`.
fn completed_of<'a>(
    records: &'a [RunRecord],
    name: &'a str,
) -> impl Iterator<Item = &'a RunRecord> {
    records
        .iter()
        .filter(move |r| r.controller == name && r.status == CaseStatus::Completed)
}

/// `index.html` in `dir` with its figures in `figures/`: the summary `table` (headers,
/// rows), the worst cases in 3-D (written to `worst/`) when given, the envelope of the
/// position error and the distribution of each charted metric.
fn write_page(
    dir: &Path,
    m: &Manifest,
    records: &[RunRecord],
    (headers, rows): (&[String], &[Vec<String>]),
    worst: Option<&crate::viewer::WorstCases>,
) -> Result<(), ReportError> {
    let fdir = dir.join("figures");
    ensure_dir(&fdir)?;
    let mut page = HtmlPage::new(format!("uam campaign: {}", m.name));
    page.heading(format!("Campaign {}", m.name));
    page.paragraph(m.description.clone());
    page.paragraph(format!(
        "Cases {}..{} of {}; every controller on the same cases. Varied: {}.",
        m.cases[0],
        m.cases[1],
        m.runs,
        m.values.join(", ")
    ));
    page.table(headers, rows);
    if let Some(w) = worst {
        w.write(dir)?;
        w.add_to_page(&mut page, &m.name);
    }
    add_envelope_figure(&mut page, &fdir, m, records)?;
    add_metric_figures(&mut page, &fdir, m, records)?;
    page.write(dir.join("index.html"))
}

/// Renders `envelope.{png,svg}` in `fdir` (median and 5-95 % band of the position error
/// norm over the completed runs, per controller) and adds it to `page`.
fn add_envelope_figure(
    page: &mut HtmlPage,
    fdir: &Path,
    m: &Manifest,
    records: &[RunRecord],
) -> Result<(), ReportError> {
    let groups: Vec<EnvelopeGroup> = m
        .controllers
        .iter()
        .enumerate()
        .map(|(c, name)| EnvelopeGroup {
            label: name.clone(),
            x: m.envelope_times.clone(),
            // Completed runs only: a diverging run's error grows without bound until it
            // stops, and would hide the others' band.
            runs: completed_of(records, name)
                .map(|r| r.envelope.clone())
                .collect(),
            color: c,
        })
        .collect();
    render_envelope(
        &format!(
            "{}: position error across completed runs (median, 5-95 %)",
            m.name
        ),
        "t (s)",
        "|e_p| (m)",
        &groups,
        &fdir.join("envelope"),
    )?;
    page.figure_png_file(
        fdir.join("envelope.png"),
        "Position error norm across the completed runs: median and 5-95 % band per controller.",
    )?;
    Ok(())
}

/// Renders `<metric>.{png,svg}` in `fdir` for each charted metric (its distribution over
/// the completed runs, per controller) and adds each to `page`.
fn add_metric_figures(
    page: &mut HtmlPage,
    fdir: &Path,
    m: &Manifest,
    records: &[RunRecord],
) -> Result<(), ReportError> {
    let cols = m.metric_columns();
    for k in m.charted() {
        let label = column_label(&cols[k]);
        let name = &cols[k].name;
        let d: Vec<Distribution> = m
            .controllers
            .iter()
            .enumerate()
            .map(|(c, name)| Distribution {
                label: name.clone(),
                values: completed_of(records, name).map(|r| r.metrics[k]).collect(),
                color: c,
            })
            .collect();
        let stem = fdir.join(name);
        render_histograms(&format!("{}: {name}", m.name), &label, &d, &stem)?;
        page.figure_png_file(
            fdir.join(format!("{name}.png")),
            format!("Distribution of {label} over the completed runs."),
        )?;
    }
    Ok(())
}

fn parse_f64(path: &Path, line: usize, s: &str) -> Result<f64, ReportError> {
    s.parse::<f64>()
        .map_err(|_| ReportError::invalid(path, format!("line {line}: `{s}` is not a number")))
}

/// The envelopes of `records` from a campaign folder's `envelope.csv` (`epath`): one row per
/// run, in the order of `runs.csv`.
fn read_envelope(epath: &Path, records: &mut [RunRecord]) -> Result<(), ReportError> {
    let mut rdr =
        csv::Reader::from_path(epath).map_err(|e| ReportError::invalid(epath, e.to_string()))?;
    let mut env_rows = 0;
    for (n, rec) in rdr.records().enumerate() {
        env_rows = n + 1;
        let rec = rec.map_err(|e| ReportError::invalid(epath, e.to_string()))?;
        let r = records
            .get_mut(n)
            .ok_or_else(|| ReportError::invalid(epath, "more rows than runs.csv"))?;
        if rec[0] != *r.run.to_string() || rec[1] != r.controller {
            return Err(ReportError::invalid(
                epath,
                format!("line {}: does not match runs.csv", n + 2),
            ));
        }
        r.envelope = (2..rec.len())
            .map(|k| parse_f64(epath, n + 2, &rec[k]))
            .collect::<Result<_, _>>()?;
    }
    if env_rows != records.len() {
        return Err(ReportError::invalid(
            epath,
            format!(
                "{env_rows} rows, fewer than the {} of runs.csv",
                records.len()
            ),
        ));
    }
    Ok(())
}

/// Reads a campaign folder back: its manifest and records.
pub fn read_campaign(dir: &Path) -> Result<(Manifest, Vec<RunRecord>), ReportError> {
    let mpath = dir.join("campaign.json");
    let text = std::fs::read_to_string(&mpath).map_err(|e| ReportError::io(&mpath, e))?;
    let m: Manifest = serde_json::from_str(&text)
        .map_err(|e| ReportError::invalid(&mpath, format!("not a campaign manifest: {e}")))?;
    let nv = m.values.len();
    let n_metrics = m.metric_columns().len();
    let rpath = dir.join("runs.csv");
    let mut rdr =
        csv::Reader::from_path(&rpath).map_err(|e| ReportError::invalid(&rpath, e.to_string()))?;
    let expect = header(&m);
    let got: Vec<String> = rdr
        .headers()
        .map_err(|e| ReportError::invalid(&rpath, e.to_string()))?
        .iter()
        .map(String::from)
        .collect();
    if got != expect {
        return Err(ReportError::invalid(
            &rpath,
            "header does not match campaign.json",
        ));
    }
    let mut records = Vec::new();
    for (n, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(|e| ReportError::invalid(&rpath, e.to_string()))?;
        let line = n + 2;
        let run = rec[0]
            .parse()
            .map_err(|_| ReportError::invalid(&rpath, format!("line {line}: bad run index")))?;
        let metrics = (0..n_metrics)
            .map(|k| parse_f64(&rpath, line, &rec[4 + nv + k]))
            .collect::<Result<Vec<_>, _>>()?;
        records.push(RunRecord {
            run,
            controller: rec[1].to_string(),
            values: (0..nv).map(|k| rec[2 + k].to_string()).collect(),
            status: rec[2 + nv]
                .parse()
                .map_err(|e: String| ReportError::invalid(&rpath, format!("line {line}: {e}")))?,
            reason: rec[3 + nv].to_string(),
            metrics,
            envelope: Vec::new(),
        });
    }
    // The rows must be the folder's cases, every controller on each, in order: a shard with
    // rows missing would otherwise merge into a whole that silently lacks them.
    let mut expected =
        (m.cases[0]..m.cases[1]).flat_map(|i| m.controllers.iter().map(move |c| (i, c)));
    if records.len() != m.cases[1].saturating_sub(m.cases[0]) * m.controllers.len()
        || records
            .iter()
            .any(|r| expected.next() != Some((r.run, &r.controller)))
    {
        return Err(ReportError::invalid(
            &rpath,
            format!(
                "{} rows, not one per case {}..{} and controller ({}) of campaign.json, in order",
                records.len(),
                m.cases[0],
                m.cases[1],
                m.controllers.join(", ")
            ),
        ));
    }
    read_envelope(&dir.join("envelope.csv"), &mut records)?;
    Ok((m, records))
}

/// Joins shard folders into one: checks they belong to the same campaign and cover every
/// case exactly once, then returns the manifest of the whole and the sorted records.
pub fn merge_campaigns(dirs: &[PathBuf]) -> Result<(Manifest, Vec<RunRecord>), ReportError> {
    let mut parts = Vec::new();
    for d in dirs {
        parts.push(read_campaign(d)?);
    }
    let Some((first, _)) = parts.first() else {
        return Err(ReportError::invalid(Path::new("."), "no folders to merge"));
    };
    let mut m = first.clone();
    for (i, (pm, _)) in parts.iter().enumerate() {
        if pm.fingerprint != m.fingerprint || pm.name != m.name || pm.runs != m.runs {
            return Err(ReportError::invalid(
                &dirs[i],
                format!(
                    "belongs to another campaign (name {}, fingerprint {}) than {} ({}, {})",
                    pm.name,
                    pm.fingerprint,
                    dirs[0].display(),
                    m.name,
                    m.fingerprint
                ),
            ));
        }
    }
    parts.sort_by_key(|(pm, _)| pm.cases[0]);
    let mut next = 0;
    for (k, (pm, _)) in parts.iter().enumerate() {
        if pm.cases[0] != next {
            return Err(ReportError::invalid(
                Path::new(&m.name),
                format!(
                    "shards do not cover the cases exactly once: expected one starting at case {next}, found {}..{} (part {})",
                    pm.cases[0], pm.cases[1], k + 1
                ),
            ));
        }
        next = pm.cases[1];
    }
    if next != m.runs {
        return Err(ReportError::invalid(
            Path::new(&m.name),
            format!(
                "shards cover cases 0..{next} of {}: some are missing",
                m.runs
            ),
        ));
    }
    m.cases = [0, m.runs];
    // A shard's envelope has as many samples as its longest run (none when every case of
    // the shard is invalid): the whole campaign's is the longest of them.
    if let Some((pm, _)) = parts.iter().max_by_key(|(pm, _)| pm.envelope_times.len()) {
        m.envelope_times = pm.envelope_times.clone();
    }
    let records = parts.into_iter().flat_map(|(_, r)| r).collect();
    Ok((m, records))
}

/// Summary statistics of one metric over the completed runs of one controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stat {
    /// Median (NaN when there is no value).
    pub median: f64,
    /// 95th percentile.
    pub p95: f64,
}

/// Per controller: success rate and the statistics of each metric.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerSummary {
    /// Controller name.
    pub controller: String,
    /// Runs.
    pub runs: usize,
    /// Completed runs.
    pub completed: usize,
    /// `completed / runs`.
    pub success_rate: f64,
    /// Statistics per metric over the completed runs (name, stat).
    pub metrics: Vec<(String, Stat)>,
}

/// Summaries per controller, in the order of `controllers`, of \[P\]'s [`RUN_METRICS`].
pub fn summarize(records: &[RunRecord], controllers: &[String]) -> Vec<ControllerSummary> {
    let names: Vec<String> = RUN_METRICS.iter().map(|s| s.to_string()).collect();
    summarize_named(records, controllers, &names)
}

/// Summaries per controller, in the order of `controllers`, of the records' metrics named
/// `names` (in their order).
pub fn summarize_named(
    records: &[RunRecord],
    controllers: &[String],
    names: &[String],
) -> Vec<ControllerSummary> {
    controllers
        .iter()
        .map(|c| {
            let mine: Vec<&RunRecord> = records.iter().filter(|r| &r.controller == c).collect();
            let done: Vec<&&RunRecord> = mine
                .iter()
                .filter(|r| r.status == CaseStatus::Completed)
                .collect();
            let metrics = names
                .iter()
                .enumerate()
                .map(|(k, name)| {
                    let values: Vec<f64> = done.iter().map(|r| r.metrics[k]).collect();
                    let v = sorted_finite(&values);
                    let q = |p: f64| quantile_sorted(&v, p).unwrap_or(f64::NAN);
                    (
                        name.to_string(),
                        Stat {
                            median: q(0.5),
                            p95: q(0.95),
                        },
                    )
                })
                .collect();
            ControllerSummary {
                controller: c.clone(),
                runs: mine.len(),
                completed: done.len(),
                success_rate: if mine.is_empty() {
                    0.0
                } else {
                    done.len() as f64 / mine.len() as f64
                },
                metrics,
            }
        })
        .collect()
}
