//! The result folder of a scenario: for every controller `trace.csv` and `metrics.json`; for
//! the scenario `summary.md`, the figures (PNG and SVG) and a self-contained `index.html`.
//!
//! ```text
//! out/<scenario>/
//!   summary.md  index.html
//!   figures/tracking.{png,svg}   all eight coordinates against the reference ([P] fig. 3)
//!   figures/errors.{png,svg}     tracking errors ([P] fig. 4)
//!   figures/zoom.{png,svg}       the payload response (or the 40 s transition) ([P] fig. 5)
//!   figures/controls.{png,svg}   rotor thrusts and joint torques ([P] fig. 6)
//!   figures/gains.{png,svg}      the (adapted) gains over time
//!   figures/paths3d.{png,svg}    the vehicle's and the end effector's paths
//!   view.json                    geometry and controllers for `uam animate` (crate::viewer)
//!   <controller>/trace.csv  <controller>/metrics.json
//! ```
//!
//! `index.html` holds the animated 3-D view of every controller's flight ([`crate::viewer`]).

use crate::error::ReportError;
use crate::fsio::{ensure_dir, write_atomic, write_json_atomic, CsvFile};
use crate::html::{markdown_table, HtmlPage};
use crate::plot::{render, render_paths_3d, Figure, Panel, Series, Series3, SeriesStyle};
use std::path::{Path, PathBuf};
use uam_model::{idx, Vector8};
use uam_sim::metrics::{Metrics, INPUT_NAMES};
use uam_sim::replay::STATE_COLUMNS;
use uam_sim::scenario::{ControllerRun, Scenario};
use uam_sim::trace::Trace;
use uam_sim::RunStatus;

/// A folder-safe name: lowercase letters, digits and dashes (the rule of
/// [`uam_sim::scenario::folder_name`], which validation uses to refuse collisions).
pub fn slug(name: &str) -> String {
    uam_sim::scenario::folder_name(name)
}

/// Header of `trace.csv`: `t`, `xi` (as in the replay format), `xi_dot` (`vx` .. `deta2`),
/// then `ref_` (the reference tracked), `e_` (the error the controller saw, through any
/// measurement noise), `s_`, `U_`, `beta_`, `alpha_` per coordinate, the six inputs,
/// `saturated` (0/1) and `payload_mass`.
pub fn trace_header() -> Vec<String> {
    let mut h: Vec<String> = STATE_COLUMNS.iter().map(|c| c.to_string()).collect();
    for g in ["ref_", "e_", "s_", "U_", "beta_", "alpha_"] {
        h.extend(idx::NAMES.iter().map(|n| format!("{g}{n}")));
    }
    h.extend(INPUT_NAMES.iter().map(|n| n.to_string()));
    h.push("saturated".into());
    h.push("payload_mass".into());
    h
}

/// Writes a trace as CSV: time, `xi`, `xi_dot` (`d` prefix), reference, errors, sliding
/// variables, generalized force `U`, gains, actuators, saturation flag, payload mass.
pub fn write_trace_csv(trace: &Trace, path: &Path) -> Result<(), ReportError> {
    let header = trace_header();
    let mut csv = CsvFile::new(path, &header)?;
    let mut row = Vec::with_capacity(header.len());
    for k in 0..trace.len() {
        row.clear();
        row.push(trace.t[k]);
        for g in [
            &trace.xi[k],
            &trace.xi_dot[k],
            &trace.reference[k],
            &trace.error[k],
            &trace.sliding[k],
            &trace.generalized_force[k],
            &trace.beta[k],
            &trace.alpha[k],
        ] {
            row.extend_from_slice(g);
        }
        row.extend_from_slice(&trace.actuators[k]);
        row.push(if trace.saturated[k] { 1.0 } else { 0.0 });
        row.push(trace.payload[k]);
        csv.write_f64_row(&row)?;
    }
    csv.finish()
}

/// Units of the coordinates for axis labels.
fn unit(i: usize) -> &'static str {
    if i < 3 {
        "m"
    } else {
        "rad"
    }
}

const INPUT_UNITS: [&str; 6] = ["N", "N", "N", "N", "N m", "N m"];

fn col8(rows: &[[f64; 8]], i: usize) -> Vec<f64> {
    rows.iter().map(|r| r[i]).collect()
}

/// The figures of \[P\]'s section 4 for the runs of one scenario.
pub struct ScenarioFigures<'a> {
    /// The scenario.
    pub scenario: &'a Scenario,
    /// Its runs, in the order of its controllers.
    pub runs: &'a [ControllerRun],
}

impl ScenarioFigures<'_> {
    fn labelled(&self) -> String {
        self.scenario.name.clone()
    }

    /// Tracking of all eight coordinates against the reference.
    pub fn tracking(&self) -> Figure {
        let mut panels = Vec::new();
        for i in 0..8 {
            let mut p = Panel::new(
                idx::NAMES[i].to_string(),
                "t (s)",
                format!("{} ({})", idx::NAMES[i], unit(i)),
            );
            if let Some(r0) = self.runs.first() {
                p.series.push(Series::new(
                    if i == 3 || i == 4 {
                        format!("reference ({})", r0.name)
                    } else {
                        "reference".into()
                    },
                    r0.result.trace.t.clone(),
                    col8(&r0.result.trace.reference, i),
                    SeriesStyle::dashed(6).with_width(2),
                ));
            }
            for (c, r) in self.runs.iter().enumerate() {
                p.series.push(Series::new(
                    r.name.clone(),
                    r.result.trace.t.clone(),
                    col8(&r.result.trace.xi, i),
                    SeriesStyle::solid(c),
                ));
            }
            panels.push(p);
        }
        Figure::new(
            format!("{}: tracking of the eight coordinates", self.labelled()),
            panels,
            2,
        )
    }

    fn error_panels(&self, range: Option<(f64, f64)>, channels: &[usize]) -> Vec<Panel> {
        channels
            .iter()
            .map(|&i| {
                let mut p = Panel::new(
                    format!("e_{}", idx::NAMES[i]),
                    "t (s)",
                    format!("e_{} ({})", idx::NAMES[i], unit(i)),
                );
                p.x_range = range;
                for (c, r) in self.runs.iter().enumerate() {
                    p.series.push(Series::new(
                        r.name.clone(),
                        r.result.trace.t.clone(),
                        col8(&r.result.trace.true_error(), i),
                        SeriesStyle::solid(c),
                    ));
                }
                p
            })
            .collect()
    }

    /// Tracking errors of all eight coordinates.
    pub fn errors(&self) -> Figure {
        Figure::new(
            format!("{}: tracking errors e = xi - xi_d", self.labelled()),
            self.error_panels(None, &[0, 1, 2, 3, 4, 5, 6, 7]),
            2,
        )
    }

    /// A zoom on the payload response, or on the 40 s transition without payload.
    pub fn zoom(&self) -> Figure {
        let duration = self.scenario.duration();
        let (title, range) = match self.scenario.run.payload_at().map(|p| (p.time, p.mass)) {
            Some((tp, m)) => (
                format!(
                    "{}: response to the {m} kg payload at {tp} s",
                    self.labelled()
                ),
                ((tp - 2.0).max(0.0), (tp + 10.0).min(duration)),
            ),
            None => (
                format!("{}: the transition at 40 s", self.labelled()),
                (38.0_f64.min(duration * 0.6), (48.0_f64).min(duration)),
            ),
        };
        let mut panels = self.error_panels(Some(range), &[0, 1, 2, 6, 7]);
        // Position error norm.
        let mut p = Panel::new("|e_p|", "t (s)", "|e_p| (m)");
        p.x_range = Some(range);
        for (c, r) in self.runs.iter().enumerate() {
            let y = r
                .result
                .trace
                .true_error()
                .iter()
                .map(|e| (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt())
                .collect();
            p.series.push(Series::new(
                r.name.clone(),
                r.result.trace.t.clone(),
                y,
                SeriesStyle::solid(c),
            ));
        }
        panels.push(p);
        Figure::new(title, panels, 2)
    }

    /// Rotor thrusts and joint torques.
    pub fn controls(&self) -> Figure {
        let panels = (0..6)
            .map(|j| {
                let mut p = Panel::new(
                    INPUT_NAMES[j],
                    "t (s)",
                    format!("{} ({})", INPUT_NAMES[j], INPUT_UNITS[j]),
                );
                for (c, r) in self.runs.iter().enumerate() {
                    p.series.push(Series::new(
                        r.name.clone(),
                        r.result.trace.t.clone(),
                        r.result.trace.actuators.iter().map(|a| a[j]).collect(),
                        SeriesStyle::solid(c).with_width(1),
                    ));
                }
                p
            })
            .collect();
        Figure::new(format!("{}: control signals", self.labelled()), panels, 2)
    }

    /// The super-twisting gains over time, per channel (solid: beta, dashed: alpha).
    pub fn gains(&self) -> Figure {
        let panels = (0..8)
            .map(|i| {
                let mut p = Panel::new(format!("gains of {}", idx::NAMES[i]), "t (s)", "gain (-)");
                for (c, r) in self.runs.iter().enumerate() {
                    p.series.push(Series::new(
                        format!("beta ({})", r.name),
                        r.result.trace.t.clone(),
                        col8(&r.result.trace.beta, i),
                        SeriesStyle::solid(c),
                    ));
                    p.series.push(Series::new(
                        format!("alpha ({})", r.name),
                        r.result.trace.t.clone(),
                        col8(&r.result.trace.alpha, i),
                        SeriesStyle::dashed(c),
                    ));
                }
                p
            })
            .collect();
        Figure::new(
            format!(
                "{}: super-twisting gains (adapted for ANTSTW)",
                self.labelled()
            ),
            panels,
            2,
        )
    }

    /// Paths of the vehicle and its end effector in space.
    pub fn paths(&self) -> Vec<Series3> {
        let mut out = Vec::new();
        if let Some(r0) = self.runs.first() {
            let t = &r0.result.trace;
            out.push(Series3::new(
                "reference",
                t.reference.iter().map(|r| r[0]).collect(),
                t.reference.iter().map(|r| r[1]).collect(),
                t.reference.iter().map(|r| r[2]).collect(),
                SeriesStyle::dashed(6),
            ));
        }
        let model = self.scenario.run.plant();
        for (c, r) in self.runs.iter().enumerate() {
            let t = &r.result.trace;
            out.push(Series3::new(
                format!("{} base", r.name),
                t.xi.iter().map(|x| x[0]).collect(),
                t.xi.iter().map(|x| x[1]).collect(),
                t.xi.iter().map(|x| x[2]).collect(),
                SeriesStyle::solid(c),
            ));
            let ee: Vec<_> =
                t.xi.iter()
                    .map(|x| {
                        model
                            .body_states(&Vector8::from(*x), &Vector8::zeros())
                            .positions[3]
                    })
                    .collect();
            out.push(Series3::new(
                format!("{} end effector", r.name),
                ee.iter().map(|p| p.x).collect(),
                ee.iter().map(|p| p.y).collect(),
                ee.iter().map(|p| p.z).collect(),
                SeriesStyle::dashed(c).with_width(1),
            ));
        }
        out
    }
}

/// One row of the comparison table: the main metrics of one controller.
pub fn summary_row(name: &str, cfg_label: &str, m: &Metrics) -> Vec<String> {
    let w = |win: &str, ch: &str| m.windows.get(win).and_then(|w| w.get(ch)).copied();
    let fmt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4}"));
    let rotors_tv: f64 = ["u1", "u2", "u3", "u4"]
        .iter()
        .map(|u| m.chattering[*u].total_variation_per_s)
        .sum();
    let hf: f64 = ["u1", "u2", "u3", "u4"]
        .iter()
        .map(|u| m.chattering[*u].hf_power_share)
        .sum::<f64>()
        / 4.0;
    let joints_rmse = |win: &str| {
        let a = w(win, "eta1").map(|v| v.rmse);
        let b = w(win, "eta2").map(|v| v.rmse);
        a.zip(b).map(|(a, b)| ((a * a + b * b) / 2.0).sqrt())
    };
    vec![
        name.to_string(),
        cfg_label.to_string(),
        m.status.to_string(),
        fmt(w("full", "position").map(|v| v.rmse)),
        fmt(w("transition", "position").map(|v| v.max_abs)),
        fmt(w("payload", "position").map(|v| v.rmse)),
        fmt(w("payload", "position").map(|v| v.max_abs)),
        fmt(joints_rmse("full")),
        fmt(joints_rmse("payload")),
        format!("{rotors_tv:.2}"),
        format!("{hf:.4}"),
        format!("{:.2}", m.time_at_limit),
    ]
}

/// Headers of [`summary_row`].
pub const SUMMARY_HEADERS: [&str; 12] = [
    "controller",
    "law / gains / actuation",
    "status",
    "pos RMSE (m)",
    "pos max |e| 40-45 s (m)",
    "pos RMSE 50-60 s (m)",
    "pos max |e| 50-60 s (m)",
    "joint RMSE (rad)",
    "joint RMSE 50-60 s (rad)",
    "rotor TV (N/s)",
    "rotor power > cutoff (-)",
    "at limit (s)",
];

/// A short label of a controller's configuration (`law / gains / actuation`), or `custom`
/// for a controller built in code.
pub fn config_label(r: &ControllerRun) -> String {
    let Some(c) = &r.config else {
        return "custom".to_string();
    };
    let text = |v: serde_json::Result<serde_json::Value>| {
        v.ok()
            .and_then(|v| v.as_str().map(String::from))
            .unwrap_or_default()
    };
    format!(
        "{} / {} / {}",
        text(serde_json::to_value(c.law)),
        text(serde_json::to_value(c.gains)),
        text(serde_json::to_value(c.actuation)),
    )
}

/// The rows of the comparison table.
pub fn summary_rows(runs: &[ControllerRun]) -> Vec<Vec<String>> {
    runs.iter()
        .map(|r| summary_row(&r.name, &config_label(r), &r.metrics))
        .collect()
}

/// Headers of [`terminal_row`].
pub const TERMINAL_HEADERS: [&str; 5] = [
    "controller",
    "status",
    "pos RMSE (m)",
    "joint RMSE (rad)",
    "rotor TV (N/s)",
];

/// The row of the short table a terminal shows (under 100 columns): the controller, how its
/// run ended and three headline metrics over the whole run (the full table, with the reason
/// of a divergence, is in `summary.md` and `index.html`).
pub fn terminal_row(name: &str, m: &Metrics) -> Vec<String> {
    let full = |ch: &str| {
        m.windows
            .get("full")
            .and_then(|w| w.get(ch))
            .map(|v| v.rmse)
    };
    let fmt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4}"));
    let joints = full("eta1")
        .zip(full("eta2"))
        .map(|(a, b)| ((a * a + b * b) / 2.0).sqrt());
    let tv: f64 = ["u1", "u2", "u3", "u4"]
        .iter()
        .filter_map(|u| m.chattering.get(*u))
        .map(|c| c.total_variation_per_s)
        .sum();
    let status = match m.status {
        RunStatus::Completed => "completed".to_string(),
        RunStatus::Diverged { t, .. } => format!("diverged at {t:.2} s"),
    };
    let mut name = name.to_string();
    if name.chars().count() > 24 {
        name = name.chars().take(23).collect::<String>() + "~";
    }
    vec![
        name,
        status,
        fmt(full("position")),
        fmt(joints),
        format!("{tv:.2}"),
    ]
}

/// What was written for a scenario.
#[derive(Debug, Clone)]
pub struct WrittenScenario {
    /// The scenario's folder.
    pub dir: PathBuf,
    /// The comparison table (markdown), as in `summary.md`.
    pub table: String,
    /// The short table for a terminal ([`terminal_row`]), under 100 columns.
    pub terminal: String,
}

/// The result folders of several scenarios (`runs[i]` the runs of `scenarios[i]`) under
/// `out`, in parallel on the current rayon pool, each as [`write_scenario`]: a folder is
/// written whole once started; `should_stop` is asked before each, and once it is true no
/// other folder starts (`None` for the folders not written).
pub fn write_scenarios(
    scenarios: &[Scenario],
    runs: &[Vec<ControllerRun>],
    out: &Path,
    should_stop: &(dyn Fn() -> bool + Sync),
) -> Result<Vec<Option<WrittenScenario>>, ReportError> {
    use rayon::prelude::*;
    scenarios
        .par_iter()
        .zip(runs.par_iter())
        .map(|(s, runs)| {
            if should_stop() {
                return Ok(None);
            }
            write_scenario(s, runs, out).map(Some)
        })
        .collect()
}

/// The figures of a scenario's runs in `dir/figures/` (PNG and SVG): their stems and
/// captions, in the order of the page.
fn write_figures(
    scenario: &Scenario,
    runs: &[ControllerRun],
    dir: &Path,
) -> Result<Vec<(&'static str, &'static str)>, ReportError> {
    let f = scenario;
    let mut figs: Vec<(&'static str, &'static str)> = Vec::new();
    let fdir = dir.join("figures");
    ensure_dir(&fdir)?;
    let sf = ScenarioFigures { scenario, runs };
    let list: Vec<(&str, &str, Figure)> = vec![
        (
            "tracking",
            "Tracking of the eight coordinates against the reference ([P] fig. 3).",
            sf.tracking(),
        ),
        ("errors", "Tracking errors ([P] fig. 4).", sf.errors()),
        (
            "zoom",
            "Zoom on the payload response, or on the 40 s transition ([P] fig. 5).",
            sf.zoom(),
        ),
        (
            "controls",
            "Rotor thrusts and joint torques ([P] fig. 6).",
            sf.controls(),
        ),
        (
            "gains",
            "Super-twisting gains over time: beta solid, alpha dashed.",
            sf.gains(),
        ),
    ];
    for (stem, cap, fig) in &list {
        render(fig, &fdir.join(stem))?;
        figs.push((stem, cap));
    }
    render_paths_3d(
        &format!("{}: paths of the vehicle and end effector (m)", f.name),
        &sf.paths(),
        &fdir.join("paths3d"),
    )?;
    figs.push((
        "paths3d",
        "Paths of the vehicle's base and of the end effector in space.",
    ));
    Ok(figs)
}

/// Writes the whole result folder of a scenario under `out/<name>/`.
pub fn write_scenario(
    scenario: &Scenario,
    runs: &[ControllerRun],
    out: &Path,
) -> Result<WrittenScenario, ReportError> {
    let f = scenario;
    let dir = out.join(&f.name);
    ensure_dir(&dir)?;
    for r in runs {
        let cdir = dir.join(slug(&r.name));
        ensure_dir(&cdir)?;
        if f.outputs.trace {
            write_trace_csv(&r.result.trace, &cdir.join("trace.csv"))?;
        }
        let json = serde_json::json!({
            "scenario": f.name,
            "controller": r.name,
            "config": r.config,
            "control_period": f.control_period(),
            "metrics": r.metrics,
        });
        write_json_atomic(cdir.join("metrics.json"), &json)?;
    }
    crate::viewer::scenario_manifest(scenario, runs).write(&dir)?;
    let rows = summary_rows(runs);
    let table = markdown_table(&SUMMARY_HEADERS, &rows);
    let mut md = format!("# {}\n\n{}\n\n", f.name, f.description);
    for note in &f.notes {
        md.push_str(&format!("Note: {note}.\n\n"));
    }
    md.push_str(&format!(
        "Duration {} s, control period {} s, integrator {:?}.\n\n",
        f.duration(),
        f.control_period(),
        f.run.integrator_kind()
    ));
    md.push_str(&table);
    md.push_str(
        "\nErrors are the controllers' `e = xi - xi_d` (in the rotors mode roll and pitch against \
         the filtered tilt set-points). Rotor TV: total variation per second summed over the four \
         rotors; power > cutoff: mean share of the rotor signals' power above the chattering cutoff. \
         Every metric is in each controller's `metrics.json`.\n",
    );
    write_atomic(dir.join("summary.md"), md.as_bytes())?;

    let figs = if f.outputs.figures {
        write_figures(scenario, runs, &dir)?
    } else {
        Vec::new()
    };
    if f.outputs.html {
        let mut page = HtmlPage::new(format!("uam: {}", f.name));
        page.heading(format!("Scenario {}", f.name));
        page.paragraph(f.description.clone());
        page.table(&SUMMARY_HEADERS, &rows);
        crate::viewer::add_to_page(&mut page, &crate::viewer::scenario_view(scenario, runs));
        for (stem, cap) in &figs {
            page.figure_png_file(dir.join("figures").join(format!("{stem}.png")), *cap)?;
        }
        page.write(dir.join("index.html"))?;
    }
    let short: Vec<Vec<String>> = runs
        .iter()
        .map(|r| terminal_row(&r.name, &r.metrics))
        .collect();
    let terminal = markdown_table(&TERMINAL_HEADERS, &short);
    Ok(WrittenScenario {
        dir,
        table,
        terminal,
    })
}
