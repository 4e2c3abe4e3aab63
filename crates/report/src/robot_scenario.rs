//! The result folder of a scenario of any robot, with the robot's own names: for every
//! controller `trace.csv`, `metrics.csv` and `metrics.json`; for the scenario `summary.md`,
//! the figures (PNG and SVG) and `index.html`.
//!
//! ```text
//! out/<scenario>/
//!   summary.md  index.html
//!   figures/position.{png,svg}   x, y, z against the reference
//!   figures/attitude.{png,svg}   phi, theta, psi against the reference
//!   figures/joints.{png,svg}     every joint, by name, against the reference
//!   figures/errors.{png,svg}     the position error norm and every channel's error
//!   figures/thrusts.{png,svg}    every rotor's thrust u1 ... um
//!   figures/torques.{png,svg}    every joint's torque, by joint name
//!   <controller>/trace.csv  <controller>/metrics.csv  <controller>/metrics.json
//! ```
//!
//! `trace.csv` begins with the columns of a robot's states file
//! (`t,x,y,z,phi,theta,psi,<joints>,vx,vy,vz,dphi,dtheta,dpsi,d<joints>`), so that
//! `uam animate --robot ROBOT.toml --states <controller>/trace.csv` draws the flight; then
//! `ref_<channel>`, `e_<channel>`, `s_<channel>`, `U_<channel>`, `beta_<channel>`,
//! `alpha_<channel>`, the thrusts `u1 ... um`, the torques `tau_<joint>`, `saturated` (0/1)
//! and `payload_mass`.

use crate::error::ReportError;
use crate::fsio::{ensure_dir, write_atomic, write_json_atomic, CsvFile};
use crate::html::{markdown_table, HtmlPage};
use crate::plot::{render, Figure, Panel, Series, SeriesStyle};
use crate::scenario::{slug, WrittenScenario, TERMINAL_HEADERS};
use std::path::Path;
use uam_model::robot::{JointKind, RobotDescription};
use uam_sim::metrics::Metrics;
use uam_sim::replay::robot_state_columns;
use uam_sim::{RobotControllerRun, RobotScenario, RobotTrace, RunStatus};

/// The channels' groups of `trace.csv` after the states, by prefix, in order.
const GROUPS: [&str; 6] = ["ref_", "e_", "s_", "U_", "beta_", "alpha_"];

/// Header of a robot's `trace.csv` (see the module documentation).
pub fn robot_trace_header(d: &RobotDescription, trace: &RobotTrace) -> Vec<String> {
    let mut h = robot_state_columns(d);
    for g in GROUPS {
        h.extend(trace.channels.iter().map(|c| format!("{g}{c}")));
    }
    h.extend(trace.input_names());
    h.push("saturated".into());
    h.push("payload_mass".into());
    h
}

/// Writes a robot's trace as CSV (header [`robot_trace_header`]).
pub fn write_robot_trace_csv(
    d: &RobotDescription,
    trace: &RobotTrace,
    path: &Path,
) -> Result<(), ReportError> {
    let header = robot_trace_header(d, trace);
    let mut csv = CsvFile::new(path, &header)?;
    let mut row = Vec::with_capacity(header.len());
    let inputs = trace.input_names().len();
    for k in 0..trace.len() {
        row.clear();
        row.push(trace.t[k]);
        for g in [
            &trace.xi,
            &trace.xi_dot,
            &trace.reference,
            &trace.error,
            &trace.sliding,
            &trace.generalized_force,
            &trace.beta,
            &trace.alpha,
        ] {
            row.extend_from_slice(trace.row(g, k));
        }
        row.extend((0..inputs).map(|j| trace.input(k, j)));
        row.push(if trace.saturated[k] { 1.0 } else { 0.0 });
        row.push(trace.payload[k]);
        csv.write_f64_row(&row)?;
    }
    csv.finish()
}

/// Writes a controller's metrics per channel as CSV: one row per window and channel
/// (`position` after the channels), its RMSE, IAE, ITAE, largest error and settling time
/// (empty if it never settles), then one row per input with its effort and chattering.
pub fn write_robot_metrics_csv(
    trace: &RobotTrace,
    m: &Metrics,
    path: &Path,
) -> Result<(), ReportError> {
    let header = [
        "window",
        "channel",
        "rmse",
        "iae",
        "itae",
        "max_abs",
        "settling_time_s",
        "effort",
        "total_variation_per_s",
        "hf_power_share",
    ];
    let mut csv = CsvFile::new(path, &header)?;
    let mut channels: Vec<&str> = trace.channels.iter().map(String::as_str).collect();
    channels.push("position");
    for (w, wm) in &m.windows {
        for c in &channels {
            let Some(e) = wm.get(*c) else { continue };
            let settle = m
                .settling_time
                .get(*c)
                .copied()
                .flatten()
                .filter(|_| w == "full")
                .map_or(String::new(), |t| format!("{t}"));
            csv.write_row([
                w.clone(),
                c.to_string(),
                format!("{}", e.rmse),
                format!("{}", e.iae),
                format!("{}", e.itae),
                format!("{}", e.max_abs),
                settle,
                String::new(),
                String::new(),
                String::new(),
            ])?;
        }
    }
    for name in trace.input_names() {
        let ch = m.chattering.get(&name).copied().unwrap_or_default();
        csv.write_row([
            "full".to_string(),
            name.clone(),
            String::new(),
            String::new(),
            String::new(),
            String::new(),
            String::new(),
            format!("{}", m.effort.get(&name).copied().unwrap_or(0.0)),
            format!("{}", ch.total_variation_per_s),
            format!("{}", ch.hf_power_share),
        ])?;
    }
    csv.finish()
}

/// The unit of channel `i` of a robot (`m` or `rad`; a prismatic joint's in m).
fn unit(d: &RobotDescription, i: usize) -> &'static str {
    let prismatic = i >= 6 && d.joints[i - 6].kind == JointKind::Prismatic;
    if i < 3 || prismatic {
        "m"
    } else {
        "rad"
    }
}

/// The figures of a robot scenario's runs.
pub struct RobotFigures<'a> {
    /// The scenario.
    pub scenario: &'a RobotScenario,
    /// Its runs, in the order of its controllers.
    pub runs: &'a [RobotControllerRun],
}

impl RobotFigures<'_> {
    fn description(&self) -> &RobotDescription {
        self.scenario.run.plant().description()
    }

    /// Channels `channels` against the reference (of the first run), one panel each.
    fn tracking(&self, title: &str, channels: &[usize]) -> Figure {
        let d = self.description();
        let panels = channels
            .iter()
            .map(|&i| {
                let name = self.channel(i);
                let mut p = Panel::new(name.clone(), "t (s)", format!("{name} ({})", unit(d, i)));
                if let Some(r0) = self.runs.first() {
                    let t = &r0.result.trace;
                    p.series.push(Series::new(
                        "reference",
                        t.t.clone(),
                        t.column(&t.reference, i),
                        SeriesStyle::dashed(6).with_width(2),
                    ));
                }
                for (c, r) in self.runs.iter().enumerate() {
                    let t = &r.result.trace;
                    p.series.push(Series::new(
                        r.name.clone(),
                        t.t.clone(),
                        t.column(&t.xi, i),
                        SeriesStyle::solid(c),
                    ));
                }
                p
            })
            .collect();
        Figure::new(format!("{}: {title}", self.scenario.name), panels, 2)
    }

    fn channel(&self, i: usize) -> String {
        const BASE: [&str; 6] = ["x", "y", "z", "phi", "theta", "psi"];
        match BASE.get(i) {
            Some(b) => b.to_string(),
            None => self.description().joints[i - 6].name.clone(),
        }
    }

    /// x, y, z against the reference.
    pub fn position(&self) -> Figure {
        self.tracking("position of the base", &[0, 1, 2])
    }

    /// phi, theta, psi against the reference.
    pub fn attitude(&self) -> Figure {
        self.tracking("attitude of the base", &[3, 4, 5])
    }

    /// Every joint against the reference.
    pub fn joints(&self) -> Figure {
        let n = self.description().joints.len();
        let joints: Vec<usize> = (6..6 + n).collect();
        self.tracking("joints", &joints)
    }

    /// The position error norm and every channel's true error.
    pub fn errors(&self) -> Figure {
        let d = self.description();
        let dof = d.dof();
        let mut panels = Vec::new();
        let mut p = Panel::new("|e_p|", "t (s)", "|e_p| (m)");
        for (c, r) in self.runs.iter().enumerate() {
            let t = &r.result.trace;
            let e: Vec<Vec<f64>> = (0..3).map(|i| t.true_error(i)).collect();
            let y = (0..t.len())
                .map(|k| (e[0][k].powi(2) + e[1][k].powi(2) + e[2][k].powi(2)).sqrt())
                .collect();
            p.series.push(Series::new(
                r.name.clone(),
                t.t.clone(),
                y,
                SeriesStyle::solid(c),
            ));
        }
        panels.push(p);
        for i in 0..dof {
            let name = self.channel(i);
            let mut p = Panel::new(
                format!("e_{name}"),
                "t (s)",
                format!("e_{name} ({})", unit(d, i)),
            );
            for (c, r) in self.runs.iter().enumerate() {
                let t = &r.result.trace;
                p.series.push(Series::new(
                    r.name.clone(),
                    t.t.clone(),
                    t.true_error(i),
                    SeriesStyle::solid(c),
                ));
            }
            panels.push(p);
        }
        Figure::new(
            format!("{}: tracking errors e = xi - xi_d", self.scenario.name),
            panels,
            2,
        )
    }

    /// Inputs `from .. to` of the traces' inputs, one panel each.
    fn inputs(&self, title: &str, range: std::ops::Range<usize>, units: &str) -> Figure {
        let names = self
            .runs
            .first()
            .map(|r| r.result.trace.input_names())
            .unwrap_or_default();
        let panels = range
            .map(|j| {
                let mut p =
                    Panel::new(names[j].clone(), "t (s)", format!("{} ({units})", names[j]));
                for (c, r) in self.runs.iter().enumerate() {
                    let t = &r.result.trace;
                    let y = (0..t.len()).map(|k| t.input(k, j)).collect();
                    p.series.push(Series::new(
                        r.name.clone(),
                        t.t.clone(),
                        y,
                        SeriesStyle::solid(c).with_width(1),
                    ));
                }
                p
            })
            .collect();
        Figure::new(format!("{}: {title}", self.scenario.name), panels, 2)
    }

    /// Every rotor's thrust.
    pub fn thrusts(&self) -> Figure {
        let m = self.description().rotors.len();
        self.inputs("rotor thrusts", 0..m, "N")
    }

    /// Every joint's torque.
    pub fn torques(&self) -> Figure {
        let d = self.description();
        let (m, n) = (d.rotors.len(), d.joints.len());
        self.inputs("joint torques", m..m + n, "N m")
    }
}

/// The RMS over the joints' channels of their RMSE in window `w`, if every joint has one.
fn joints_rmse(m: &Metrics, trace: &RobotTrace, w: &str) -> Option<f64> {
    let win = m.windows.get(w)?;
    let joints = &trace.channels[6..];
    if joints.is_empty() {
        return None;
    }
    let sq: Option<f64> = joints
        .iter()
        .map(|j| win.get(j).map(|e| e.rmse * e.rmse))
        .sum();
    sq.map(|s| (s / joints.len() as f64).sqrt())
}

/// The rotors' total variation per second, summed (N/s).
fn rotors_tv(m: &Metrics, trace: &RobotTrace) -> f64 {
    (1..=trace.rotors)
        .filter_map(|k| m.chattering.get(&format!("u{k}")))
        .map(|c| c.total_variation_per_s)
        .sum()
}

/// The rows of a robot scenario's comparison table: per controller its status, the position
/// error (RMSE and largest over the run, RMSE in each window), the joints' RMSE, the rotors'
/// total variation and the time at a limit.
fn summary_rows(
    scenario: &RobotScenario,
    runs: &[RobotControllerRun],
) -> (Vec<String>, Vec<Vec<String>>) {
    let fmt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4}"));
    let mut headers: Vec<String> = [
        "controller",
        "law",
        "status",
        "pos RMSE (m)",
        "pos max |e| (m)",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for w in &scenario.metrics.windows {
        headers.push(format!("pos RMSE {} (m)", w.name));
    }
    headers.extend(
        ["joint RMSE (rad)", "rotor TV (N/s)", "at limit (s)"]
            .iter()
            .map(|s| s.to_string()),
    );
    let rows = runs
        .iter()
        .map(|r| {
            let m = &r.metrics;
            let t = &r.result.trace;
            let pos = |w: &str| m.windows.get(w).and_then(|w| w.get("position")).copied();
            let law = r.config.as_ref().map_or("custom".to_string(), |c| {
                serde_json::to_value(c.law)
                    .ok()
                    .and_then(|v| v.as_str().map(String::from))
                    .unwrap_or_default()
            });
            let mut row = vec![
                r.name.clone(),
                law,
                m.status.to_string(),
                fmt(pos("full").map(|e| e.rmse)),
                fmt(pos("full").map(|e| e.max_abs)),
            ];
            for w in &scenario.metrics.windows {
                row.push(fmt(pos(&w.name).map(|e| e.rmse)));
            }
            row.push(fmt(joints_rmse(m, t, "full")));
            row.push(format!("{:.2}", rotors_tv(m, t)));
            row.push(format!("{:.2}", m.time_at_limit));
            row
        })
        .collect();
    (headers, rows)
}

/// The per-channel table: each channel's RMSE and largest error over the run, per controller.
fn channel_rows(runs: &[RobotControllerRun]) -> (Vec<String>, Vec<Vec<String>>) {
    let mut headers = vec!["channel".to_string()];
    for r in runs {
        headers.push(format!("RMSE {}", r.name));
        headers.push(format!("max |e| {}", r.name));
    }
    let Some(r0) = runs.first() else {
        return (headers, Vec::new());
    };
    let rows = r0
        .result
        .trace
        .channels
        .iter()
        .map(|c| {
            let mut row = vec![c.clone()];
            for r in runs {
                let e = r.metrics.windows.get("full").and_then(|w| w.get(c));
                row.push(e.map_or("-".into(), |e| format!("{:.4}", e.rmse)));
                row.push(e.map_or("-".into(), |e| format!("{:.4}", e.max_abs)));
            }
            row
        })
        .collect();
    (headers, rows)
}

/// The short row a terminal shows (the columns of [`TERMINAL_HEADERS`]).
fn terminal_row(r: &RobotControllerRun) -> Vec<String> {
    let m = &r.metrics;
    let t = &r.result.trace;
    let fmt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4}"));
    let status = match m.status {
        RunStatus::Completed => "completed".to_string(),
        RunStatus::Diverged { t, .. } => format!("diverged at {t:.2} s"),
    };
    let mut name = r.name.clone();
    if name.chars().count() > 24 {
        name = name.chars().take(23).collect::<String>() + "~";
    }
    let pos = m
        .windows
        .get("full")
        .and_then(|w| w.get("position"))
        .map(|e| e.rmse);
    vec![
        name,
        status,
        fmt(pos),
        fmt(joints_rmse(m, t, "full")),
        format!("{:.2}", rotors_tv(m, t)),
    ]
}

/// The figures of a robot scenario in `dir/figures/`: their stems and captions.
fn write_figures(
    scenario: &RobotScenario,
    runs: &[RobotControllerRun],
    dir: &Path,
) -> Result<Vec<(&'static str, &'static str)>, ReportError> {
    let fdir = dir.join("figures");
    ensure_dir(&fdir)?;
    let f = RobotFigures { scenario, runs };
    let n = scenario.run.plant().n_joints();
    let mut list: Vec<(&'static str, &'static str, Figure)> = vec![
        (
            "position",
            "Position of the base against the reference.",
            f.position(),
        ),
        (
            "attitude",
            "Attitude of the base (roll, pitch, yaw) against the reference.",
            f.attitude(),
        ),
    ];
    if n > 0 {
        list.push((
            "joints",
            "Every joint against its reference, by name.",
            f.joints(),
        ));
    }
    list.push((
        "errors",
        "Position error norm and every channel's error.",
        f.errors(),
    ));
    list.push(("thrusts", "Rotor thrusts u1 ... um.", f.thrusts()));
    if n > 0 {
        list.push(("torques", "Joint torques, by joint name.", f.torques()));
    }
    let mut figs = Vec::new();
    for (stem, cap, fig) in &list {
        render(fig, &fdir.join(stem))?;
        figs.push((*stem, *cap));
    }
    Ok(figs)
}

/// Writes the whole result folder of a robot scenario under `out/<name>/`.
pub fn write_robot_scenario(
    scenario: &RobotScenario,
    runs: &[RobotControllerRun],
    out: &Path,
) -> Result<WrittenScenario, ReportError> {
    let f = scenario;
    let dir = out.join(&f.name);
    ensure_dir(&dir)?;
    let desc = f.run.plant().description();
    for r in runs {
        let cdir = dir.join(slug(&r.name));
        ensure_dir(&cdir)?;
        if f.outputs.trace {
            write_robot_trace_csv(desc, &r.result.trace, &cdir.join("trace.csv"))?;
        }
        write_robot_metrics_csv(&r.result.trace, &r.metrics, &cdir.join("metrics.csv"))?;
        let json = serde_json::json!({
            "scenario": f.name,
            "robot": desc.name,
            "channels": r.result.trace.channels,
            "controller": r.name,
            "config": r.config,
            "control_period": f.control_period(),
            "metrics": r.metrics,
        });
        write_json_atomic(cdir.join("metrics.json"), &json)?;
    }
    let (headers, rows) = summary_rows(f, runs);
    let table = markdown_table(&headers, &rows);
    let (ch_headers, ch_rows) = channel_rows(runs);
    let mut md = format!("# {}\n\n{}\n\n", f.name, f.description);
    for note in &f.notes {
        md.push_str(&format!("Note: {note}.\n\n"));
    }
    md.push_str(&format!(
        "Robot `{}` ({} rotors, joints {}). Duration {} s, control period {} s, integrator {:?}.\n\n",
        desc.name,
        desc.rotors.len(),
        desc.joints.iter().map(|j| j.name.as_str()).collect::<Vec<_>>().join(", "),
        f.duration(),
        f.control_period(),
        f.run.integrator_kind()
    ));
    md.push_str(&table);
    md.push_str("\nPer channel over the whole run (m, rad):\n\n");
    md.push_str(&markdown_table(&ch_headers, &ch_rows));
    md.push_str(
        "\nErrors are the true `e = xi - xi_d` of the plant against the reference the controller \
         tracked. Joint RMSE: the RMS over the joints. Rotor TV: total variation per second \
         summed over the rotors. Every metric per channel is in each controller's \
         `metrics.csv` and `metrics.json`.\n",
    );
    write_atomic(dir.join("summary.md"), md.as_bytes())?;
    let figs = if f.outputs.figures {
        write_figures(f, runs, &dir)?
    } else {
        Vec::new()
    };
    if f.outputs.html {
        let mut page = HtmlPage::new(format!("uam: {}", f.name));
        page.heading(format!("Scenario {} (robot {})", f.name, desc.name));
        page.paragraph(f.description.clone());
        page.table(&headers, &rows);
        page.table(&ch_headers, &ch_rows);
        for (stem, cap) in &figs {
            page.figure_png_file(dir.join("figures").join(format!("{stem}.png")), *cap)?;
        }
        page.write(dir.join("index.html"))?;
    }
    let short: Vec<Vec<String>> = runs.iter().map(terminal_row).collect();
    Ok(WrittenScenario {
        dir,
        table,
        terminal: markdown_table(&TERMINAL_HEADERS, &short),
    })
}
