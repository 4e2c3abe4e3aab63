//! Open-loop replay of given inputs (`model.md`, "Open-loop replay format"): from rest at
//! the origin, each input row held from its time to the next row's (zero-order hold),
//! integrator steps split at those times and at the payload's attachment.

use crate::integrate::{IntegrationError, Integrator, IntegratorKind};
use crate::plant::{Plant, PlantInput, PlantState};
use uam_model::{Inputs, Mixer, Model};

/// One row of an inputs file: from time `t` (s) on, the inputs `f` (N, N m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputRow {
    /// Time from which the row holds (s).
    pub t: f64,
    /// `[u1, u2, u3, u4, tau1, tau2]` (N, N m).
    pub f: Inputs,
}

/// How to replay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplaySettings {
    /// RK4 step (s).
    pub dt: f64,
    /// End time (s); the last row's time when `None`.
    pub t_end: Option<f64>,
    /// Write every N-th integrator step (N >= 1).
    pub every: usize,
    /// Payload `(mass (kg), time (s))` fixed to the end effector from that time on.
    pub payload: Option<(f64, f64)>,
}

impl Default for ReplaySettings {
    fn default() -> Self {
        ReplaySettings {
            dt: 1e-3,
            t_end: None,
            every: 1,
            payload: None,
        }
    }
}

/// Settings that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct SettingsError(pub String);

/// Replays `rows` on `model`, calling `out(t, state)` at `t = 0` and after every `every`-th
/// step. Returns the final time and state, or the integration error (the samples written so
/// far are the trace up to it).
pub fn replay<F: FnMut(f64, &PlantState)>(
    model: &Model,
    rows: &[InputRow],
    settings: &ReplaySettings,
    out: F,
) -> Result<Result<(f64, PlantState), IntegrationError>, SettingsError> {
    replay_until(model, rows, settings, out, &|| false)
}

/// [`replay`] with a way to stop early: `should_stop()` is asked before each interval
/// between input rows (and the payload's time), and once it says `true` the replay ends
/// there, returning the time and state reached (before the end time).
#[allow(clippy::too_many_lines)] // not split yet (80-line rule): a later change splits it
pub fn replay_until<F: FnMut(f64, &PlantState)>(
    model: &Model,
    rows: &[InputRow],
    settings: &ReplaySettings,
    mut out: F,
    should_stop: &dyn Fn() -> bool,
) -> Result<Result<(f64, PlantState), IntegrationError>, SettingsError> {
    let first = rows
        .first()
        .ok_or_else(|| SettingsError("no input rows".into()))?;
    if first.t != 0.0 {
        return Err(SettingsError(format!(
            "the first row must have t = 0, not {}",
            first.t
        )));
    }
    if !(settings.dt.is_finite() && settings.dt > 0.0) {
        return Err(SettingsError(format!(
            "--dt must be > 0, not {}",
            settings.dt
        )));
    }
    if settings.every == 0 {
        return Err(SettingsError("--every must be at least 1".into()));
    }
    let t_end = settings.t_end.unwrap_or(rows[rows.len() - 1].t);
    if !(t_end.is_finite() && t_end >= 0.0) {
        return Err(SettingsError(format!("--t-end must be >= 0, not {t_end}")));
    }
    let with_payload;
    let mut payload_at = f64::INFINITY;
    if let Some((m, tp)) = settings.payload {
        if !(m.is_finite() && m >= 0.0) {
            return Err(SettingsError(format!(
                "--payload-mass must be >= 0, not {m}"
            )));
        }
        if !(tp.is_finite() && tp >= 0.0) {
            return Err(SettingsError(format!(
                "--payload-time must be >= 0, not {tp}"
            )));
        }
        payload_at = tp;
        with_payload = model.with_payload(m);
    } else {
        with_payload = model.clone();
    }
    // Breakpoints: row times, the payload time, the end.
    let mut cuts: Vec<f64> = rows
        .iter()
        .map(|r| r.t)
        .filter(|t| *t > 0.0 && *t < t_end)
        .collect();
    if payload_at > 0.0 && payload_at < t_end {
        cuts.push(payload_at);
    }
    cuts.push(t_end);
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();

    let mixer = Mixer::new(model.params());
    let mut integ = Integrator::new(IntegratorKind::Rk4 { step: settings.dt });
    let mut x = PlantState::zeros();
    let mut t = 0.0;
    let mut row = 0;
    let mut step = 0usize;
    out(0.0, &x);
    for &t1 in &cuts {
        if t1 <= t {
            continue;
        }
        if should_stop() {
            break;
        }
        while row + 1 < rows.len() && rows[row + 1].t <= t {
            row += 1;
        }
        let m = if t >= payload_at {
            &with_payload
        } else {
            model
        };
        let plant = Plant::new(
            m,
            mixer,
            PlantInput::Actuators(rows[row].f),
            Default::default(),
            None,
        );
        let r = integ.advance(&plant, t, &x, t1, |ts, xs| {
            step += 1;
            if step.is_multiple_of(settings.every) {
                out(ts, xs);
            }
        });
        match r {
            Ok(xn) => {
                x = xn;
                t = t1;
            }
            Err(e) => return Ok(Err(e)),
        }
    }
    Ok(Ok((t, x)))
}

/// Header of a states CSV.
pub const STATE_COLUMNS: [&str; 17] = [
    "t", "x", "y", "z", "phi", "theta", "psi", "eta1", "eta2", "vx", "vy", "vz", "dphi", "dtheta",
    "dpsi", "deta1", "deta2",
];

#[cfg(test)]
mod tests {
    use super::*;
    use uam_model::Params;

    #[test]
    fn hover_replay_stays_put_and_splits_steps_at_rows() {
        let model = Model::new(&Params::default());
        let u = model.total_mass() * model.gravity() / 4.0;
        let f = Inputs::from_column_slice(&[u, u, u, u, 0.0, 0.0]);
        let rows = [InputRow { t: 0.0, f }, InputRow { t: 0.0105, f }];
        let mut times = Vec::new();
        let r = replay(
            &model,
            &rows,
            &ReplaySettings {
                t_end: Some(0.02),
                ..Default::default()
            },
            |t, x| {
                times.push(t);
                assert!(x.norm() < 1e-12);
            },
        )
        .unwrap()
        .unwrap();
        assert_eq!(r.0, 0.02);
        // 0, 10 steps of 1 ms, a 0.5 ms step to 10.5 ms, then to 20 ms: 0.5 ms + 9 ms.
        assert!(times.iter().any(|t| (t - 0.0105).abs() < 1e-15));
        assert_eq!(*times.last().unwrap(), 0.02);
        assert_eq!(times.len(), 1 + 10 + 1 + 10);

        // Stopped after the first interval: it ends at the second row's time.
        let asked = std::cell::Cell::new(0);
        let r = replay_until(
            &model,
            &rows,
            &ReplaySettings {
                t_end: Some(0.02),
                ..Default::default()
            },
            |_, _| {},
            &|| {
                asked.set(asked.get() + 1);
                asked.get() > 1
            },
        )
        .unwrap()
        .unwrap();
        assert_eq!(r.0, 0.0105);
        assert_eq!(asked.get(), 2);
    }
}
