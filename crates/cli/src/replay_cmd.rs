//! `uam replay`: open-loop replay of an inputs CSV (`model.md`, last section), on \[P\]'s
//! robot (its closed-form model) or, with `--robot FILE`, on the robot of a robot file
//! (`docs/robots.md`).

use crate::outputs::{check_file_writable, WriteFailed};
use crate::{signals, CliResult, Outcome};
use anyhow::anyhow;
use clap::Args;
use std::path::{Path, PathBuf};
use uam_config::inputs::{read_inputs, read_robot_inputs};
use uam_config::load_robot;
use uam_model::robot::RobotModel;
use uam_model::{Model, Params};
use uam_report::CsvFile;
use uam_sim::replay::{
    replay_robot_until, replay_until, robot_state_columns, ReplaySettings, SettingsError,
    STATE_COLUMNS,
};
use uam_sim::IntegrationError;

/// Arguments of `uam replay`.
#[derive(Args, Debug)]
pub struct ReplayArgs {
    /// Inputs CSV with header `t,u1,u2,u3,u4,tau1,tau2` (s, N, N m), first row at t = 0;
    /// with --robot, `t,u1..um,tau1..taun` (one thrust per rotor, one torque per joint).
    #[arg(long)]
    inputs: PathBuf,
    /// States CSV to write (`t,x,...,deta2`; with --robot, the joints by their names).
    #[arg(long)]
    out: PathBuf,
    /// Parameter file (default: the built-in set, same as params/default.toml).
    #[arg(long, conflicts_with = "robot")]
    params: Option<PathBuf>,
    /// Robot file (TOML beside a URDF, docs/robots.md): replay that robot on the general
    /// rigid-body model instead of the paper's closed form.
    #[arg(long)]
    robot: Option<PathBuf>,
    /// RK4 step (s).
    #[arg(long, default_value_t = 0.001)]
    dt: f64,
    /// End time (s); default: the last row's time.
    #[arg(long)]
    t_end: Option<f64>,
    /// Write every N-th integrator step.
    #[arg(long, default_value_t = 1)]
    every: usize,
    /// Payload mass (kg) fixed to the end effector from --payload-time on.
    #[arg(long, requires = "payload_time")]
    payload_mass: Option<f64>,
    /// Time of the payload's attachment (s).
    #[arg(long, requires = "payload_mass")]
    payload_time: Option<f64>,
}

/// Runs `uam replay`.
pub fn run(a: &ReplayArgs) -> CliResult {
    let settings = ReplaySettings {
        dt: a.dt,
        t_end: a.t_end,
        every: a.every,
        payload: a.payload_mass.zip(a.payload_time),
    };
    if let Some(robot) = &a.robot {
        return run_robot(a, robot, &settings);
    }
    let params = match &a.params {
        Some(p) => uam_config::load_params(p).map_err(|e| anyhow!("{e}"))?,
        None => Params::default(),
    };
    let rows = read_inputs(&a.inputs).map_err(|e| anyhow!("{e}"))?;
    let model = Model::new(&params);
    write_replay(a, &STATE_COLUMNS, rows.len(), |sink| {
        replay_until(
            &model,
            &rows,
            &settings,
            |t, x| sink(t, x.as_slice()),
            &signals::stop_requested,
        )
    })
}

/// `uam replay --robot FILE`: the robot file's robot on the general model.
fn run_robot(a: &ReplayArgs, robot: &Path, settings: &ReplaySettings) -> CliResult {
    let loaded = load_robot(robot).map_err(|e| anyhow!("{e}"))?;
    let model = RobotModel::new(&loaded.description).map_err(|e| {
        let why: Vec<String> = e.iter().map(|x| x.to_string()).collect();
        anyhow!("{}: {}", robot.display(), why.join("; "))
    })?;
    let (m, n) = (model.n_rotors(), model.n_joints());
    let rows = read_robot_inputs(&a.inputs, m, n).map_err(|e| anyhow!("{e}"))?;
    let columns = robot_state_columns(&loaded.description);
    let d = model.dof();
    write_replay(a, &columns, rows.len(), |sink| {
        replay_robot_until(
            &model,
            &rows,
            settings,
            |t, x| sink(t, &x.as_slice()[..2 * d]),
            &signals::stop_requested,
        )
    })
}

/// The outcome of a replay: its end time and state, or where the integration failed; or
/// settings that cannot be used.
type Replayed<X> = Result<Result<(f64, X), IntegrationError>, SettingsError>;

/// Writes the states of a replay to `--out` under the header `columns`: `replay(sink)` runs
/// it, calling `sink(t, state)` for each sample. `n_rows` input rows were read.
fn write_replay<S: AsRef<str>, X>(
    a: &ReplayArgs,
    columns: &[S],
    n_rows: usize,
    replay: impl FnOnce(&mut dyn FnMut(f64, &[f64])) -> Replayed<X>,
) -> CliResult {
    check_file_writable(&a.out)?;
    signals::install();
    let mut csv = CsvFile::new(&a.out, columns)?;
    let mut write_err = None;
    let mut row = vec![0.0; columns.len()];
    let outcome = replay(&mut |t, x| {
        row[0] = t;
        row[1..].copy_from_slice(x);
        if write_err.is_none() {
            write_err = csv.write_f64_row(&row).err();
        }
    })
    .map_err(|e| anyhow!("{}: {e}", a.inputs.display()))?;
    if let Some(e) = write_err {
        return Err(e.into());
    }
    if let Some(sig) = signals::received() {
        let t = outcome.as_ref().map_or(f64::NAN, |(t, _)| *t);
        eprintln!(
            "stopped by {} at t = {t} s: {} was not written",
            sig.name(),
            a.out.display()
        );
        return Ok(Outcome::Interrupted(sig));
    }
    let n = csv.rows();
    csv.finish().map_err(|e| {
        WriteFailed(format!(
            "writing {} failed: {e}\nnothing is left truncated",
            a.out.display()
        ))
    })?;
    match outcome {
        Ok((t, _)) => {
            eprintln!(
                "replayed {n_rows} input rows to t = {t} s: {n} states written to {}",
                a.out.display()
            );
            Ok(Outcome::Success)
        }
        Err(e) => {
            eprintln!(
                "replay stopped: {e}; the {n} states up to it are in {}",
                a.out.display()
            );
            Ok(Outcome::RunFailed)
        }
    }
}
