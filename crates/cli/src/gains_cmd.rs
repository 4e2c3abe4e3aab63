//! `uam gains check`: the admissibility condition of \[P\] eq. (17) for a gain set.

use crate::{CliResult, Outcome};
use anyhow::bail;
use clap::{Args, Subcommand, ValueEnum};
use uam_control::{GainReading, GainSet};
use uam_model::{idx, Vector8};

/// `uam gains ...`.
#[derive(Args, Debug)]
pub struct GainsArgs {
    #[command(subcommand)]
    command: GainsCommand,
}

#[derive(Subcommand, Debug)]
enum GainsCommand {
    /// For perturbation bounds sigma and gain bounds K_M per channel, print the smallest
    /// alpha that eq. (17) admits, alpha > (6 sigma + 4 (sigma / (K_M beta))^2) / (2 K_M),
    /// and whether the gain set meets it.
    Check(CheckArgs),
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum Reading {
    Swapped,
    Printed,
}

#[derive(Args, Debug)]
struct CheckArgs {
    /// Which reading of \[P\]'s printed gains (control.md).
    #[arg(long, value_enum, default_value_t = Reading::Swapped)]
    gains: Reading,
    /// Perturbation bound sigma_i of eq. (15): one value for every channel or eight,
    /// comma-separated.
    #[arg(long, value_delimiter = ',', required = true)]
    sigma: Vec<f64>,
    /// Gain bound K_Mi of eq. (14): one value or eight.
    #[arg(long = "k-m", value_delimiter = ',', required = true)]
    k_m: Vec<f64>,
    /// Explicit square-root gains beta (eight values), instead of the named set's.
    #[arg(long, value_delimiter = ',')]
    beta: Option<Vec<f64>>,
    /// Explicit integral gains alpha (eight values), instead of the named set's.
    #[arg(long, value_delimiter = ',')]
    alpha: Option<Vec<f64>>,
}

fn per_channel(name: &str, v: &[f64], allow_one: bool) -> anyhow::Result<Vector8> {
    let ok = |x: &f64| x.is_finite();
    if !v.iter().all(ok) {
        bail!("--{name}: every value must be a finite number, got {v:?}");
    }
    match v.len() {
        1 if allow_one => Ok(Vector8::from_element(v[0])),
        8 => Ok(Vector8::from_column_slice(v)),
        n => bail!(
            "--{name} takes {} values, not {n}",
            if allow_one { "1 or 8" } else { "8" }
        ),
    }
}

/// Runs `uam gains ...`.
pub fn run(a: &GainsArgs) -> CliResult {
    let GainsCommand::Check(c) = &a.command;
    let reading = match c.gains {
        Reading::Swapped => GainReading::Swapped,
        Reading::Printed => GainReading::Printed,
    };
    let mut set = GainSet::paper(reading);
    let sigma = per_channel("sigma", &c.sigma, true)?;
    let k_m = per_channel("k-m", &c.k_m, true)?;
    if sigma.iter().any(|s| *s < 0.0) {
        bail!("--sigma must be >= 0");
    }
    if k_m.iter().any(|k| *k <= 0.0) {
        bail!("--k-m must be > 0");
    }
    if let Some(b) = &c.beta {
        set.twisting.beta = per_channel("beta", b, false)?;
    }
    if let Some(al) = &c.alpha {
        set.twisting.alpha = per_channel("alpha", al, false)?;
    }
    let checks = set.admissibility(&sigma, &k_m);
    let label = if c.beta.is_some() || c.alpha.is_some() {
        "explicit gains".to_string()
    } else {
        format!("[P]'s gains, {} reading", reading.as_str())
    };
    println!("Eq. (17) of [P] for {label}:");
    println!("  alpha_i > (6 sigma_i + 4 (sigma_i / (K_Mi beta_i))^2) / (2 K_Mi), beta_i > 0\n");
    println!(
        "{:8} {:>10} {:>10} {:>10} {:>10} {:>14} {:>11}",
        "channel", "beta", "alpha", "sigma", "K_M", "smallest alpha", "admissible"
    );
    for i in 0..8 {
        println!(
            "{:8} {:>10} {:>10} {:>10} {:>10} {:>14.6} {:>11}",
            idx::NAMES[i],
            set.twisting.beta[i],
            set.twisting.alpha[i],
            sigma[i],
            k_m[i],
            checks[i].alpha_min,
            if checks[i].admissible { "yes" } else { "NO" }
        );
    }
    let n_ok = checks.iter().filter(|c| c.admissible).count();
    println!(
        "\nThe gain set {} eq. (17): {n_ok} of 8 channels admissible.",
        if n_ok == 8 { "meets" } else { "does not meet" }
    );
    Ok(Outcome::Success)
}
