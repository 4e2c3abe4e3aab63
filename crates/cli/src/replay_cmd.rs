//! `uam replay`: open-loop replay of an inputs CSV (`model.md`, last section).

use crate::outputs::{check_file_writable, WriteFailed};
use crate::{signals, CliResult, Outcome};
use anyhow::anyhow;
use clap::Args;
use std::path::PathBuf;
use uam_config::inputs::read_inputs;
use uam_model::{Model, Params};
use uam_report::CsvFile;
use uam_sim::replay::{replay_until, ReplaySettings, STATE_COLUMNS};

/// Arguments of `uam replay`.
#[derive(Args, Debug)]
pub struct ReplayArgs {
    /// Inputs CSV with header `t,u1,u2,u3,u4,tau1,tau2` (s, N, N m), first row at t = 0.
    #[arg(long)]
    inputs: PathBuf,
    /// States CSV to write (`t,x,...,deta2`).
    #[arg(long)]
    out: PathBuf,
    /// Parameter file (default: the built-in set, same as params/default.toml).
    #[arg(long)]
    params: Option<PathBuf>,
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
    let params = match &a.params {
        Some(p) => uam_config::load_params(p).map_err(|e| anyhow!("{e}"))?,
        None => Params::default(),
    };
    let rows = read_inputs(&a.inputs).map_err(|e| anyhow!("{e}"))?;
    let settings = ReplaySettings {
        dt: a.dt,
        t_end: a.t_end,
        every: a.every,
        payload: a.payload_mass.zip(a.payload_time),
    };
    let model = Model::new(&params);
    check_file_writable(&a.out)?;
    signals::install();
    let mut csv = CsvFile::new(&a.out, &STATE_COLUMNS)?;
    let mut write_err = None;
    let mut row = [0.0; 17];
    let outcome = replay_until(
        &model,
        &rows,
        &settings,
        |t, x| {
            row[0] = t;
            row[1..].copy_from_slice(x.as_slice());
            if write_err.is_none() {
                write_err = csv.write_f64_row(&row).err();
            }
        },
        &signals::stop_requested,
    )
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
                "replayed {} input rows to t = {t} s: {n} states written to {}",
                rows.len(),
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
