//! `uam animate`: a GIF of a scenario's flight, the picture of its page's 3-D view, from the
//! result folder `uam run` wrote (its `view.json` and the controllers' `trace.csv`); or, with
//! `--robot`, the flight of any robot from its states file (and its inputs, for the rotors'
//! colours) as a GIF (`--out`) and as a self-contained page with the 3-D view (`--html`).

use crate::outputs::{check_file_writable, WriteFailed};
use crate::{CliResult, Outcome};
use anyhow::bail;
use clap::Args;
use std::path::{Path, PathBuf};
use uam_report::viewer::gif::{render_gif, GifOptions, SIZE_LIMITS};
use uam_report::viewer::{read_trace_csv, ViewData, ViewManifest, ViewRun, MANIFEST_FILE};
use uam_report::write_atomic;
use uam_sim::trace::Trace;

/// Arguments of `uam animate`.
#[derive(Args, Debug)]
pub struct AnimateArgs {
    /// A scenario's result folder written by `uam run` (e.g. out/paper-payload); not with
    /// --robot.
    #[arg(required_unless_present = "robot", conflicts_with = "robot")]
    pub result_dir: Option<PathBuf>,
    /// A robot file (TOML beside its URDF): draw this robot's flight from --states.
    #[arg(
        long,
        value_name = "ROBOT.toml",
        requires = "states",
        conflicts_with = "controllers"
    )]
    pub robot: Option<PathBuf>,
    /// The robot's states (header `t,x,y,z,phi,theta,psi,<joints>,vx,...,d<joints>`, as an
    /// open-loop replay of the robot writes them).
    #[arg(long, value_name = "STATES.csv", requires = "robot")]
    pub states: Option<PathBuf>,
    /// The robot's inputs (header `t,u1..um,tau1..taun`), which colour the rotors by thrust.
    #[arg(long, value_name = "IN.csv", requires = "robot")]
    pub inputs: Option<PathBuf>,
    /// With --robot: also write the 3-D view as a self-contained HTML page.
    #[arg(long, value_name = "FILE.html", requires = "robot")]
    pub html: Option<PathBuf>,
    /// Show only this controller (repeat for several; default: all, overlaid).
    #[arg(long = "controller", value_name = "NAME")]
    pub controllers: Vec<String>,
    /// The GIF to write (default: RESULT_DIR/animation.gif; with --robot, no GIF without it).
    #[arg(long, value_name = "FILE.gif")]
    pub out: Option<PathBuf>,
    /// Frames per second of the animation (1 to 50).
    #[arg(long, default_value_t = 20.0)]
    pub fps: f64,
    /// Seconds of flight per second of animation.
    #[arg(long, default_value_t = 2.0)]
    pub speed: f64,
    /// First time shown (s; default: the start of the run).
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    pub from: Option<f64>,
    /// Last time shown (s; default: the end of the longest run).
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    pub to: Option<f64>,
    /// Picture size in pixels, WIDTHxHEIGHT.
    #[arg(long, default_value = "640x480", value_name = "WxH")]
    pub size: String,
}

fn parse_size(s: &str) -> anyhow::Result<(u32, u32)> {
    let (lo, hi) = SIZE_LIMITS;
    let bad = || {
        anyhow::anyhow!(
            "--size {s:?}: expected WIDTHxHEIGHT in pixels, each {lo} to {hi}, e.g. 640x480"
        )
    };
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let w: u32 = w.trim().parse().map_err(|_| bad())?;
    let h: u32 = h.trim().parse().map_err(|_| bad())?;
    if !(lo..=hi).contains(&w) || !(lo..=hi).contains(&h) {
        return Err(bad());
    }
    Ok((w, h))
}

/// Every controller asked for (`--controller`) is one of the folder's.
fn check_controllers(wanted: &[String], dir: &Path, manifest: &ViewManifest) -> anyhow::Result<()> {
    let names: Vec<&str> = manifest
        .controllers
        .iter()
        .map(|c| c.name.as_str())
        .collect();
    for want in wanted {
        if !names.contains(&want.as_str()) {
            bail!(
                "--controller {want:?}: {} has no such controller; it has {}",
                dir.display(),
                names
                    .iter()
                    .map(|n| format!("{n:?}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
    }
    Ok(())
}

/// The traces of the controllers' folders `folders` of the result folder `dir`.
fn read_traces(dir: &Path, folders: &[&str]) -> anyhow::Result<Vec<Trace>> {
    let mut traces = Vec::new();
    for folder in folders {
        let path = dir.join(folder).join("trace.csv");
        if !path.is_file() {
            bail!(
                "{} does not exist: the scenario was run without traces (`[outputs] trace = \
                 false`)",
                path.display()
            );
        }
        let trace = read_trace_csv(&path)?;
        if trace.is_empty() {
            bail!("{}: the trace has no rows", path.display());
        }
        traces.push(trace);
    }
    Ok(traces)
}

/// Runs `uam animate`.
pub fn run(a: &AnimateArgs) -> CliResult {
    let Some(dir) = &a.result_dir else {
        return robot::run(a);
    };
    if !dir.is_dir() {
        bail!(
            "result folder {} does not exist (or is not a folder): give a scenario's folder \
             written by `uam run`, e.g. out/paper-payload",
            dir.display()
        );
    }
    parse_size(&a.size)?;
    if !dir.join(MANIFEST_FILE).is_file() {
        bail!(
            "{} has no {MANIFEST_FILE}: it is not a scenario's result folder written by \
             `uam run` (a campaign's folder, or one written by an older uam?)",
            dir.display()
        );
    }
    let manifest = ViewManifest::read(dir)?;
    check_controllers(&a.controllers, dir, &manifest)?;
    let chosen: Vec<(usize, _)> = manifest
        .controllers
        .iter()
        .enumerate()
        .filter(|(_, c)| a.controllers.is_empty() || a.controllers.contains(&c.name))
        .collect();
    let folders: Vec<&str> = chosen.iter().map(|(_, c)| c.folder.as_str()).collect();
    let traces = read_traces(dir, &folders)?;
    let runs: Vec<ViewRun<'_>> = chosen
        .iter()
        .zip(&traces)
        .map(|((index, c), t)| ViewRun {
            name: &c.name,
            status: &c.status,
            trace: t,
            index: *index,
        })
        .collect();
    let view = ViewData::full_rate(&manifest.scenario, manifest.geometry.clone(), &runs);
    let opts = gif_options(a, &view)?;
    let out = a.out.clone().unwrap_or_else(|| dir.join("animation.gif"));
    write_gif(&view, &opts, &out)?;
    Ok(Outcome::Success)
}

/// The GIF options of `a` for a view, checked.
fn gif_options(a: &AnimateArgs, view: &ViewData) -> anyhow::Result<GifOptions> {
    let size = parse_size(&a.size)?;
    let (start, end) = view.time_range();
    let opts = GifOptions {
        width: size.0,
        height: size.1,
        fps: a.fps,
        speed: a.speed,
        from: a.from.unwrap_or(start),
        to: a.to.unwrap_or(end),
    };
    if let Err(m) = opts.check((start, end)) {
        bail!("{m}");
    }
    Ok(opts)
}

/// Renders and writes the GIF (atomically), and says what was written.
fn write_gif(view: &ViewData, opts: &GifOptions, out: &std::path::Path) -> anyhow::Result<()> {
    check_file_writable(out)?;
    let bytes = render_gif(view, opts, out)?;
    write_atomic(out, &bytes).map_err(|e| {
        WriteFailed(format!(
            "writing {} failed: {e}\nnothing is left truncated",
            out.display()
        ))
    })?;
    println!(
        "wrote {} ({} frames of {}x{} px, {} s to {} s of flight at {}x, {} frames per second, {} KB)",
        out.display(),
        opts.frame_times().len(),
        opts.width,
        opts.height,
        opts.from,
        opts.to,
        opts.speed,
        opts.fps,
        bytes.len().div_ceil(1024)
    );
    Ok(())
}

mod robot;
