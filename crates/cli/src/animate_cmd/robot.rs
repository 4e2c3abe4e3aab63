//! `uam animate --robot ROBOT.toml --states STATES.csv [--inputs IN.csv]`: any robot's
//! flight as a GIF (`--out`) and as a self-contained page with the 3-D view (`--html`).

use super::{gif_options, write_gif, AnimateArgs};
use crate::outputs::{check_file_writable, WriteFailed};
use crate::{CliResult, Outcome};
use anyhow::{anyhow, bail};
use uam_model::robot::RobotModel;
use uam_report::viewer::{
    read_robot_inputs, read_robot_states, read_robot_trace_thrusts, thrust_at, RobotFlight,
    RobotView, ViewData,
};
use uam_report::HtmlPage;

/// Runs `uam animate --robot`.
pub fn run(a: &AnimateArgs) -> CliResult {
    let (Some(robot_path), Some(states_path)) = (&a.robot, &a.states) else {
        bail!(
            "give a scenario's result folder written by `uam run` (e.g. out/paper-payload), \
             or --robot ROBOT.toml with --states STATES.csv"
        );
    };
    if a.out.is_none() && a.html.is_none() {
        bail!("--robot: nothing to write: give --out FILE.gif and/or --html FILE.html");
    }
    super::parse_size(&a.size)?;
    let robot = uam_config::load_robot(robot_path).map_err(|e| anyhow!("{e}"))?;
    let d = &robot.description;
    let model = RobotModel::new(d).map_err(|e| {
        anyhow!(
            "{}: {}",
            robot_path.display(),
            e.iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join("; ")
        )
    })?;
    let states = read_robot_states(states_path, d).map_err(|e| anyhow!("{e}"))?;
    let thrust = match &a.inputs {
        Some(p) => {
            let inputs = read_robot_inputs(p, d).map_err(|e| anyhow!("{e}"))?;
            Some(thrust_at(&inputs, &states.t))
        }
        // A trace of `uam run` holds the thrusts too.
        None => read_robot_trace_thrusts(states_path, d).map_err(|e| anyhow!("{e}"))?,
    };
    let name = format!("{} ({})", d.name, file_name(states_path));
    let flight = RobotFlight {
        name: &name,
        t: &states.t,
        xi: &states.xi,
        thrust: thrust.as_deref(),
    };
    let view = RobotView::from_loaded(&robot);
    let title = format!("{}: {}", d.name, file_name(states_path));
    if let Some(out) = &a.out {
        let v = ViewData::for_robot(&title, view.clone(), &model, &flight, false);
        let opts = gif_options(a, &v)?;
        write_gif(&v, &opts, out)?;
    }
    if let Some(html) = &a.html {
        check_file_writable(html)?;
        let v = ViewData::for_robot(&title, view, &model, &flight, true);
        let page = robot_page(&title, &v, a);
        page.write(html).map_err(|e| {
            WriteFailed(format!(
                "writing {} failed: {e}\nnothing is left truncated",
                html.display()
            ))
        })?;
        println!(
            "wrote {} ({} frames of {} states)",
            html.display(),
            v.series[0].times.len(),
            states.t.len()
        );
    }
    Ok(Outcome::Success)
}

fn file_name(p: &std::path::Path) -> String {
    p.file_name()
        .map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into())
}

/// The page of a robot's flight: what was read, and the view.
fn robot_page(title: &str, v: &ViewData, a: &AnimateArgs) -> HtmlPage {
    let mut page = HtmlPage::new(title);
    let mut read = vec![
        format!(
            "robot: {}",
            a.robot
                .as_ref()
                .map_or(String::new(), |p| p.display().to_string())
        ),
        format!(
            "states: {}",
            a.states
                .as_ref()
                .map_or(String::new(), |p| p.display().to_string())
        ),
    ];
    match &a.inputs {
        Some(p) => read.push(format!("inputs: {} (the rotors' colours)", p.display())),
        None => read.push("inputs: none (the rotors are drawn grey)".into()),
    }
    page.list(&read);
    uam_report::viewer::add_robot_to_page(&mut page, v);
    page
}
