//! The campaign page's view: the worst case of each controller, run again from its case.
//!
//! Campaigns keep no traces. The worst case of each controller ([`worst_cases`]) is run
//! again from its index ([`CampaignPlan::case`] from the case's own generator: the same sampled values and seed, so the same
//! run bit for bit; it is checked against its record before it is shown), and its view
//! series is kept in `worst/<controller>.json` of the campaign's folder:
//!
//! ```text
//! { "format": "uam-view-1", "controller": "NTSTW", "case": 7, "status": "...",
//!   "values": ["events[0].mass = 0.08", ...], "geometry": { ... },  // the case's vehicle
//!   "series": { ... } }                          // one element of the page's `controllers`
//! ```
//!
//! `uam campaign merge` picks the worst case of the merged records and copies its file from
//! the shard that ran it, so a merged folder shows the same view as one whole run. The page
//! is built from these files' text in both cases.
//!
//! **Choice:** each series keeps about [`super::TARGET_FPS`] frames per second, fewer if
//! one controller's share of [`super::PAGE_BUDGET_BYTES`] would be exceeded; the share
//! depends only on the number of controllers, so shards and whole runs agree.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use uam_config::CampaignPlan;
use uam_sim::campaign::{CaseStatus, RunRecord};

use super::{
    html_block_of, page_json, ViewGeometry, ViewRun, ViewSeries, ViewStyle, FORMAT, FRAME_BYTES,
    OVERHEAD_BYTES, PAGE_BUDGET_BYTES, SERIES_OVERHEAD_BYTES, TARGET_FPS, VIEWER_JS,
};
use crate::error::ReportError;
use crate::fsio::write_atomic;
use crate::html::HtmlPage;

/// The worst record of each controller (`None` for a controller without a case that ran).
///
/// **Choice:** a diverged case is worse than any completed one; among cases of the same
/// status the larger position RMSE over the run (`pos_rmse`, NaN counted as the smallest) is
/// worse; a tie goes to the lower case index. Invalid cases (not run) are never picked.
pub fn worst_cases<'a>(
    records: &'a [RunRecord],
    controllers: &[String],
) -> Vec<Option<&'a RunRecord>> {
    let key = |r: &RunRecord| {
        let rmse = if r.metrics.first().is_some_and(|v| v.is_finite()) {
            r.metrics[0]
        } else {
            f64::NEG_INFINITY
        };
        (r.status == CaseStatus::Diverged, rmse)
    };
    controllers
        .iter()
        .map(|name| {
            let mut best: Option<&RunRecord> = None;
            for r in records
                .iter()
                .filter(|r| &r.controller == name && r.status != CaseStatus::Invalid)
            {
                let better = match best {
                    None => true,
                    Some(b) => {
                        let ((dr, er), (db, eb)) = (key(r), key(b));
                        (dr && !db) || (dr == db && (er > eb || (er == eb && r.run < b.run)))
                    }
                };
                if better {
                    best = Some(r);
                }
            }
            best
        })
        .collect()
}

/// The file of one worst case (`worst/<controller>.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorstCase {
    /// Always [`FORMAT`].
    pub format: String,
    /// The controller.
    pub controller: String,
    /// Index of the case.
    pub case: usize,
    /// How the run ended.
    pub status: String,
    /// The case's sampled values, `target = value`.
    pub values: Vec<String>,
    /// The case's vehicle.
    pub geometry: ViewGeometry,
    /// The series, as in the page's data.
    pub series: serde_json::Value,
}

/// The worst cases of a campaign folder, each with the text of its file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WorstCases {
    /// In the order of the controllers: the case and its file's text.
    pub cases: Vec<(WorstCase, String)>,
}

/// Folder of the worst-case files in a campaign's folder.
pub const WORST_DIR: &str = "worst";

fn worst_file(dir: &Path, controller: &str) -> PathBuf {
    dir.join(WORST_DIR)
        .join(format!("{}.json", crate::scenario::slug(controller)))
}

/// Every how many rows of `trace` a frame of the view is kept: [`TARGET_FPS`] frames per
/// second of flight (rows `control_period` (s) apart when the trace has fewer than two),
/// fewer when its frames would pass `share` bytes.
fn frame_step(trace: &uam_sim::trace::Trace, control_period: f64, share: usize) -> usize {
    let ts = if trace.t.len() >= 2 {
        trace.t[1] - trace.t[0]
    } else {
        control_period
    };
    let mut every = ((1.0 / (TARGET_FPS * ts)).round() as usize).max(1);
    while every < trace.len() && (trace.len() / every + 2) * FRAME_BYTES > share {
        every = every + every.div_ceil(4);
    }
    every
}

/// Runs the worst case of each controller of `records` again (on `campaign`) and keeps its
/// view. An error if a case does not run again to its record (the records are not this
/// campaign's).
pub fn campaign_view(
    campaign: &CampaignPlan,
    records: &[RunRecord],
) -> Result<WorstCases, ReportError> {
    let bad = |message: String| ReportError::InvalidInput {
        path: campaign.path.clone(),
        message,
    };
    let names = campaign.value_names();
    let n = campaign.controllers.len().max(1);
    let share = PAGE_BUDGET_BYTES
        .saturating_sub(VIEWER_JS.len() + OVERHEAD_BYTES + SERIES_OVERHEAD_BYTES * n)
        / n;
    let mut out = WorstCases::default();
    for (k, worst) in worst_cases(records, &campaign.controllers)
        .into_iter()
        .enumerate()
    {
        let Some(r) = worst else { continue };
        let mut rng = campaign.runner().case_rng(r.run);
        let sc = campaign
            .case(r.run, &mut rng)
            .map_err(|e| {
                bad(format!(
                    "case {} does not give a scenario: {}",
                    r.run, e.reason
                ))
            })?
            .scenario;
        let run = sc
            .run_controller(k)
            .map_err(|e| bad(format!("case {} of {}: {e}", r.run, r.controller)))?;
        let same_rmse = run
            .metrics
            .windows
            .get("full")
            .and_then(|w| w.get("position"))
            .is_some_and(|e| e.rmse.to_bits() == r.metrics[0].to_bits());
        if CaseStatus::of(&run.result.status) != r.status || !same_rmse {
            return Err(bad(format!(
                "case {} of {} ran again to another result ({}) than its record ({}): the \
                 records are not this campaign's",
                r.run, r.controller, run.result.status, r.status
            )));
        }
        let geometry = ViewGeometry::from_params(sc.run.plant().params());
        let trace = &run.result.trace;
        let every = frame_step(trace, sc.control_period(), share);
        let status = run.result.status.to_string();
        let name = format!("{} (case {})", r.controller, r.run);
        let rgb = crate::palette_color(k);
        let series = ViewSeries::from_run(
            &geometry,
            &ViewRun {
                name: &name,
                status: &status,
                trace,
                index: k,
            },
            [rgb.0, rgb.1, rgb.2],
            every,
        );
        let case = WorstCase {
            format: FORMAT.to_string(),
            controller: r.controller.clone(),
            case: r.run,
            status,
            values: names
                .iter()
                .zip(&r.values)
                .map(|(n, v)| format!("{n} = {v}"))
                .collect(),
            geometry,
            series: series.to_json_value(),
        };
        let text = serde_json::to_string(&case).unwrap_or_default();
        // Read back, so that a whole run and a merge build the page from the same text.
        let case = parse(&text, &campaign.path)?;
        out.cases.push((case, text));
    }
    Ok(out)
}

fn parse(text: &str, path: &Path) -> Result<WorstCase, ReportError> {
    let c: WorstCase = serde_json::from_str(text).map_err(|e| ReportError::InvalidInput {
        path: path.to_path_buf(),
        message: format!("line {}, column {}: {e}", e.line(), e.column()),
    })?;
    if c.format != FORMAT {
        return Err(ReportError::InvalidInput {
            path: path.to_path_buf(),
            message: format!("format {:?} is not {FORMAT:?}", c.format),
        });
    }
    Ok(c)
}

/// The worst cases of merged `records`, each copied from the shard folder (of `dirs`) that
/// holds its file. A controller whose case has no file (a shard written without figures)
/// is left out.
pub fn merge_worst(
    dirs: &[PathBuf],
    records: &[RunRecord],
    controllers: &[String],
) -> Result<WorstCases, ReportError> {
    let mut out = WorstCases::default();
    for r in worst_cases(records, controllers).into_iter().flatten() {
        for d in dirs {
            let path = worst_file(d, &r.controller);
            let Ok(text) = std::fs::read_to_string(&path) else {
                continue;
            };
            let case = parse(&text, &path)?;
            if case.case == r.run && case.controller == r.controller {
                out.cases.push((case, text));
                break;
            }
        }
    }
    Ok(out)
}

impl WorstCases {
    /// Writes `dir/worst/<controller>.json` (atomically), one per case.
    pub fn write(&self, dir: &Path) -> Result<(), ReportError> {
        if self.cases.is_empty() {
            return Ok(());
        }
        crate::fsio::ensure_dir(dir.join(WORST_DIR))?;
        for (c, text) in &self.cases {
            write_atomic(worst_file(dir, &c.controller), text.as_bytes())?;
        }
        Ok(())
    }

    /// Adds the section to a campaign's page: heading, how the cases were picked, the view.
    pub fn add_to_page(&self, page: &mut HtmlPage, title: &str) {
        let Some((first, _)) = self.cases.first() else {
            return;
        };
        page.heading("Worst cases in 3-D");
        page.paragraph(
            "The worst case of each controller (a diverged case if it has one, else the case \
             with the largest position RMSE), run again from its case's index and seed, each \
             with its own vehicle (the mismatch of its case). Drag to orbit, scroll to zoom.",
        );
        let items: Vec<String> = self
            .cases
            .iter()
            .map(|(c, _)| {
                format!(
                    "{}: case {}, {}; {}",
                    c.controller,
                    c.case,
                    c.status,
                    c.values.join(", ")
                )
            })
            .collect();
        page.list(&items);
        let series = self.cases.iter().map(|(c, _)| c.series.clone()).collect();
        let json = page_json(title, &first.geometry, &ViewStyle::default(), series);
        page.trusted_html(html_block_of(&json));
    }
}
