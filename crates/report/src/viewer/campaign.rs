//! The campaign page's view: the worst case of each controller, run again from its case.
//!
//! Campaigns keep no traces. The worst case of each controller ([`worst_cases`]) is run
//! again from its index (from the case's own generator: the same sampled values and seed,
//! so the same run bit for bit; it is checked against its record before it is shown), and
//! its view series is kept in `worst/<controller>.json` of the campaign's folder:
//!
//! ```text
//! { "format": "uam-view-1", "controller": "NTSTW", "case": 7, "status": "...",
//!   "values": ["events[0].mass = 0.08", ...], "geometry": { ... },  // the case's vehicle
//!   "series": { ... } }                          // one element of the page's `controllers`
//! ```
//!
//! On \[P\]'s robot the case is [`CampaignPlan::case`], drawn from the case's vehicle
//! ([`ViewGeometry::from_params`], format `uam-view-1`); its record is checked by its
//! position RMSE. On a robot file's robot the case is [`CampaignPlan::robot_case`], drawn
//! as any robot ([`super::robot`], format `uam-view-2`): the file also holds the
//! `robot` ([`RobotView`]: the case's plant with the robot file's visuals) and the `style`
//! (the camera of [`super::robot_style`]), `geometry` is its look ([`RobotView::look`]),
//! and the record is checked by its status and every metric of `runs.csv`.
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

use super::robot::{visuals, RobotFlight, RobotView, ViewVisual};
use super::{
    frame_bytes, html_block_of, page_json, robot_page_json, robot_style, PayloadMark, ViewGeometry,
    ViewRun, ViewSeries, ViewStyle, FORMAT, FORMAT_ROBOT, FRAME_BYTES, OVERHEAD_BYTES,
    PAGE_BUDGET_BYTES, SERIES_OVERHEAD_BYTES, TARGET_FPS, VIEWER_JS,
};
use crate::error::ReportError;
use crate::fsio::write_atomic;
use crate::html::HtmlPage;

/// The worst record of each controller (`None` for a controller without a case that ran).
///
/// **Choice:** a diverged case is worse than any completed one; among cases of the same
/// status the larger position RMSE over the run (`pos_rmse`, NaN counted as the smallest) is
/// worse; a tie goes to the lower case index. Invalid cases (not run) are never picked.
/// `pos_rmse` is the first metric of a record both on \[P\]'s robot and on a robot
/// file's (the base's position error there), so one rule picks both.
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
    /// The case's vehicle; on a robot file's robot the look of its view
    /// ([`RobotView::look`]).
    pub geometry: ViewGeometry,
    /// On a robot file's robot (format [`FORMAT_ROBOT`]): what is drawn of the case's plant.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot: Option<RobotView>,
    /// On a robot file's robot: the look of the view (the camera grown with the robot).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub style: Option<ViewStyle>,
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

/// Every how many rows of a trace at times `t` (s) a frame of the view is kept: [`TARGET_FPS`]
/// frames per second of flight (rows `control_period` (s) apart when the trace has fewer
/// than two), fewer when its frames of `frame` bytes would pass `share` bytes.
fn frame_step(t: &[f64], control_period: f64, share: usize, frame: usize) -> usize {
    let ts = if t.len() >= 2 {
        t[1] - t[0]
    } else {
        control_period
    };
    let n = t.len();
    let mut every = ((1.0 / (TARGET_FPS * ts)).round() as usize).max(1);
    while every < n && (n / every + 2) * frame > share {
        every = every + every.div_ceil(4);
    }
    every
}

/// A worst case run again: how it ended, what the view draws of it, its series.
struct Replay {
    status: String,
    geometry: ViewGeometry,
    robot: Option<(RobotView, ViewStyle)>,
    series: ViewSeries,
}

/// The error of a campaign's view: its file and what is wrong.
fn bad(campaign: &CampaignPlan, message: String) -> ReportError {
    ReportError::InvalidInput {
        path: campaign.path.clone(),
        message,
    }
}

/// The error of a case that ran again to `status` and not to its record `r`.
fn not_its_record(campaign: &CampaignPlan, r: &RunRecord, status: &str) -> ReportError {
    bad(
        campaign,
        format!(
            "case {} of {} ran again to another result ({status}) than its record ({}): the \
             records are not this campaign's",
            r.run, r.controller, r.status
        ),
    )
}

/// Runs the worst case of each controller of `records` again (on `campaign`, of \[P\]'s
/// robot or of a robot file's) and keeps its view. An error if a case does not run again to
/// its record (the records are not this campaign's).
pub fn campaign_view(
    campaign: &CampaignPlan,
    records: &[RunRecord],
) -> Result<WorstCases, ReportError> {
    let names = campaign.value_names();
    let n = campaign.controllers.len().max(1);
    let share = PAGE_BUDGET_BYTES
        .saturating_sub(VIEWER_JS.len() + OVERHEAD_BYTES + SERIES_OVERHEAD_BYTES * n)
        / n;
    let robot_visuals = match campaign.robot {
        Some(_) => Some(plant_visuals(campaign)?),
        None => None,
    };
    let mut out = WorstCases::default();
    for (k, worst) in worst_cases(records, &campaign.controllers)
        .into_iter()
        .enumerate()
    {
        let Some(r) = worst else { continue };
        let replay = match &robot_visuals {
            Some(v) => replay_robot(campaign, v, r, k, share)?,
            None => replay_paper(campaign, r, k, share)?,
        };
        let (robot, style) = replay.robot.unzip();
        let case = WorstCase {
            format: if robot.is_some() {
                FORMAT_ROBOT
            } else {
                FORMAT
            }
            .to_string(),
            controller: r.controller.clone(),
            case: r.run,
            status: replay.status,
            values: names
                .iter()
                .zip(&r.values)
                .map(|(n, v)| format!("{n} = {v}"))
                .collect(),
            geometry: replay.geometry,
            robot,
            style,
            series: replay.series.to_json_value(),
        };
        let text = serde_json::to_string(&case).unwrap_or_default();
        // Read back, so that a whole run and a merge build the page from the same text.
        let case = parse(&text, &campaign.path)?;
        out.cases.push((case, text));
    }
    Ok(out)
}

/// The name of a worst case's series in the view.
fn series_name(r: &RunRecord) -> String {
    format!("{} (case {})", r.controller, r.run)
}

/// Case `r` of \[P\]'s robot run again by controller `k`, checked by its status and
/// position RMSE.
fn replay_paper(
    campaign: &CampaignPlan,
    r: &RunRecord,
    k: usize,
    share: usize,
) -> Result<Replay, ReportError> {
    let mut rng = campaign.runner().case_rng(r.run);
    let sc = campaign
        .case(r.run, &mut rng)
        .map_err(|e| {
            bad(
                campaign,
                format!("case {} does not give a scenario: {}", r.run, e.reason),
            )
        })?
        .scenario;
    let run = sc
        .run_controller(k)
        .map_err(|e| bad(campaign, format!("case {} of {}: {e}", r.run, r.controller)))?;
    let same_rmse = run
        .metrics
        .windows
        .get("full")
        .and_then(|w| w.get("position"))
        .is_some_and(|e| e.rmse.to_bits() == r.metrics[0].to_bits());
    let status = run.result.status.to_string();
    if CaseStatus::of(&run.result.status) != r.status || !same_rmse {
        return Err(not_its_record(campaign, r, &status));
    }
    let geometry = ViewGeometry::from_params(sc.run.plant().params());
    let trace = &run.result.trace;
    let every = frame_step(&trace.t, sc.control_period(), share, FRAME_BYTES);
    let rgb = crate::palette_color(k);
    let series = ViewSeries::from_run(
        &geometry,
        &ViewRun {
            name: &series_name(r),
            status: &status,
            trace,
            index: k,
        },
        [rgb.0, rgb.1, rgb.2],
        every,
    );
    Ok(Replay {
        status,
        geometry,
        robot: None,
        series,
    })
}

/// The visuals of a robot campaign's plant: those of the robot file its base scenario
/// names (the campaign's `robot` written into it).
fn plant_visuals(campaign: &CampaignPlan) -> Result<Vec<ViewVisual>, ReportError> {
    let Some(p) = campaign.base.get("robot").and_then(|v| v.as_str()) else {
        return Err(bad(
            campaign,
            "the base scenario names no `robot` file".into(),
        ));
    };
    let dir = campaign.base_path.parent().unwrap_or(Path::new("."));
    let robot = uam_config::load_robot(&dir.join(p)).map_err(|e| bad(campaign, e.to_string()))?;
    Ok(visuals(&robot))
}

/// Whether two records' metrics are the same: bit for bit, or both not a number.
fn same_metrics(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()))
}

/// Case `r` of a robot file's robot run again by controller `k` (the campaign's own case
/// drawing and controllers), checked by its status and every metric of its record.
fn replay_robot(
    campaign: &CampaignPlan,
    visuals: &[ViewVisual],
    r: &RunRecord,
    k: usize,
    share: usize,
) -> Result<Replay, ReportError> {
    let runner = campaign.runner();
    let mut rng = runner.case_rng(r.run);
    let case = campaign.robot_case(r.run, &mut rng).map_err(|e| {
        bad(
            campaign,
            format!("case {} does not give a scenario: {}", r.run, e.reason),
        )
    })?;
    let sc = &case.scenario;
    let run = sc
        .run_controller(k, uam_control::build_robot_controller)
        .map_err(|e| bad(campaign, format!("case {} of {}: {e}", r.run, r.controller)))?;
    let again = runner.robot_record(r.run, &r.controller, sc, &run, case.values);
    let status = run.result.status.to_string();
    if again.status != r.status || !same_metrics(&again.metrics, &r.metrics) {
        return Err(not_its_record(campaign, r, &status));
    }
    let model = sc.run.plant();
    let view = RobotView::new(model.description(), visuals.to_vec());
    let tr = &run.result.trace;
    let every = frame_step(
        &tr.t,
        sc.control_period(),
        share,
        frame_bytes(view.n_channels()),
    );
    let rows =
        |f: &[f64]| -> Vec<Vec<f64>> { (0..tr.len()).map(|i| tr.row(f, i).to_vec()).collect() };
    let (xi, thrust) = (rows(&tr.xi), rows(&tr.thrusts));
    let name = series_name(r);
    let flight = RobotFlight {
        name: &name,
        t: &tr.t,
        xi: &xi,
        thrust: Some(&thrust),
    };
    let mut series = ViewSeries::from_robot(model, &flight, every);
    let rgb = crate::palette_color(k);
    series.color = [rgb.0, rgb.1, rgb.2];
    series.status.clone_from(&status);
    series.payload = (0..tr.len())
        .find(|&i| tr.payload[i] > 0.0)
        .map(|i| PayloadMark {
            time: tr.t[i],
            mass: tr.payload[i],
        });
    let style = robot_style(&view, model);
    Ok(Replay {
        status,
        geometry: view.look(),
        robot: Some((view, style)),
        series,
    })
}

fn parse(text: &str, path: &Path) -> Result<WorstCase, ReportError> {
    let c: WorstCase = serde_json::from_str(text).map_err(|e| ReportError::InvalidInput {
        path: path.to_path_buf(),
        message: format!("line {}, column {}: {e}", e.line(), e.column()),
    })?;
    let (format, what) = match (&c.robot, &c.style) {
        (None, None) => (FORMAT, "without `robot` and `style`"),
        (Some(_), Some(_)) => (FORMAT_ROBOT, "with `robot` and `style`"),
        _ => {
            return Err(ReportError::InvalidInput {
                path: path.to_path_buf(),
                message: "`robot` and `style` come together (format uam-view-2)".into(),
            })
        }
    };
    if c.format != format {
        return Err(ReportError::InvalidInput {
            path: path.to_path_buf(),
            message: format!(
                "format {:?} is not {format:?} (a worst case {what})",
                c.format
            ),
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
        page.paragraph(match &first.robot {
            None => "The worst case of each controller (a diverged case if it has one, else \
                     the case with the largest position RMSE), run again from its case's \
                     index and seed, each with its own vehicle (the mismatch of its case). \
                     Drag to orbit, scroll to zoom."
                .to_string(),
            Some(r) => format!(
                "The worst case of each controller (a diverged case if it has one, else the \
                 case with the largest position RMSE of the base), run again from its case's \
                 index and seed on its own plant: {}'s links between its joints' origins, \
                 its URDF's visuals and its {} rotors coloured by their thrusts, the payload \
                 once attached. Drag to orbit, scroll to zoom.",
                r.name,
                r.rotors.len()
            ),
        });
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
        let json = match (&first.robot, &first.style) {
            (Some(robot), Some(style)) => {
                robot_page_json(title, robot, &first.geometry, style, series)
            }
            _ => page_json(title, &first.geometry, &ViewStyle::default(), series),
        };
        page.trusted_html(html_block_of(&json));
    }
}
