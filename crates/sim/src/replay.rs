//! Open-loop replay of given inputs (`model.md`, "Open-loop replay format"): from rest at
//! the origin, each input row held from its time to the next row's (zero-order hold),
//! integrator steps split at those times and at the payload's attachment. \[P\]'s robot
//! replays on its closed-form model ([`replay`]); any robot on the general model
//! ([`replay_robot_until`]); both through one [`Schedule`].

use crate::integrate::{IntegrationError, Integrator, IntegratorKind, OdeSystem};
use crate::plant::{Plant, PlantInput, PlantState};
use crate::robot_plant::{RobotPlant, RobotState};
use nalgebra::SVector;
use uam_model::robot::{RobotDescription, RobotModel};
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
pub fn replay_until<F: FnMut(f64, &PlantState)>(
    model: &Model,
    rows: &[InputRow],
    settings: &ReplaySettings,
    out: F,
    should_stop: &dyn Fn() -> bool,
) -> Result<Result<(f64, PlantState), IntegrationError>, SettingsError> {
    let times: Vec<f64> = rows.iter().map(|r| r.t).collect();
    let schedule = Schedule::new(&times, settings)?;
    let with_payload = match schedule.payload_mass {
        Some(m) => model.with_payload(m),
        None => model.clone(),
    };
    let mixer = Mixer::new(model.params());
    schedule.run(
        PlantState::zeros(),
        |row, payload| {
            let m = if payload { &with_payload } else { model };
            Plant::new(
                m,
                mixer,
                PlantInput::Actuators(rows[row].f),
                Default::default(),
                None,
            )
        },
        out,
        should_stop,
    )
}

/// When a replay integrates what: its checked settings, the times at which the integrator
/// stops (the rows' times, the payload's, the end) and the payload. One schedule for every
/// model: \[P\]'s closed form ([`replay_until`]) and any robot ([`replay_robot_until`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    times: Vec<f64>,
    cuts: Vec<f64>,
    dt: f64,
    every: usize,
    payload_at: f64,
    /// The payload's mass (kg), if there is one.
    pub payload_mass: Option<f64>,
}

impl Schedule {
    /// The schedule of rows starting at `times` (s) under `settings`, or why the settings
    /// cannot be used.
    pub fn new(times: &[f64], settings: &ReplaySettings) -> Result<Schedule, SettingsError> {
        let first = times
            .first()
            .ok_or_else(|| SettingsError("no input rows".into()))?;
        if *first != 0.0 {
            return Err(SettingsError(format!(
                "the first row must have t = 0, not {first}"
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
        let t_end = settings.t_end.unwrap_or(times[times.len() - 1]);
        if !(t_end.is_finite() && t_end >= 0.0) {
            return Err(SettingsError(format!("--t-end must be >= 0, not {t_end}")));
        }
        let mut payload_at = f64::INFINITY;
        let mut payload_mass = None;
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
            payload_mass = Some(m);
        }
        // Breakpoints: row times, the payload time, the end.
        let mut cuts: Vec<f64> = times
            .iter()
            .copied()
            .filter(|t| *t > 0.0 && *t < t_end)
            .collect();
        if payload_at > 0.0 && payload_at < t_end {
            cuts.push(payload_at);
        }
        cuts.push(t_end);
        cuts.sort_by(f64::total_cmp);
        cuts.dedup();
        Ok(Schedule {
            times: times.to_vec(),
            cuts,
            dt: settings.dt,
            every: settings.every,
            payload_at,
            payload_mass,
        })
    }

    /// Integrates from `x0` at `t = 0` by RK4, interval by interval: `plant(row, payload)`
    /// is the system over an interval in which input row `row` holds (`payload`: whether the
    /// payload is attached). Calls `out(t, x)` at `t = 0` and after every `every`-th step.
    pub fn run<S, P, F, const N: usize>(
        &self,
        x0: SVector<f64, N>,
        mut plant: P,
        mut out: F,
        should_stop: &dyn Fn() -> bool,
    ) -> Result<Result<(f64, SVector<f64, N>), IntegrationError>, SettingsError>
    where
        S: OdeSystem<N>,
        P: FnMut(usize, bool) -> S,
        F: FnMut(f64, &SVector<f64, N>),
    {
        let mut integ = Integrator::new(IntegratorKind::Rk4 { step: self.dt });
        let mut x = x0;
        let mut t = 0.0;
        let mut row = 0;
        let mut step = 0usize;
        out(0.0, &x);
        for &t1 in &self.cuts {
            if t1 <= t {
                continue;
            }
            if should_stop() {
                break;
            }
            while row + 1 < self.times.len() && self.times[row + 1] <= t {
                row += 1;
            }
            let sys = plant(row, t >= self.payload_at);
            let r = integ.advance(&sys, t, &x, t1, |ts, xs| {
                step += 1;
                if step.is_multiple_of(self.every) {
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
}

/// One row of an inputs file of any robot: from time `t` on, the rotor thrusts `u1 ... um`
/// (N) then the joint torques `tau1 ... taun` (N m, N), in `f`.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotInputRow {
    /// Time from which the row holds (s).
    pub t: f64,
    /// `[u1 ... um, tau1 ... taun]` (N, N m).
    pub f: Vec<f64>,
}

/// Open-loop replay on any robot: as [`replay_until`] (from rest at the origin, each row held
/// to the next, steps split at the rows' times and the payload's), on the general model.
/// The state is [`RobotState`]: `[xi, xi_dot]` packed in its first `2 (6 + n)` entries.
///
/// # Panics
/// If a row's `f` is not `m + n` long.
pub fn replay_robot_until<F: FnMut(f64, &RobotState)>(
    model: &RobotModel,
    rows: &[RobotInputRow],
    settings: &ReplaySettings,
    out: F,
    should_stop: &dyn Fn() -> bool,
) -> Result<Result<(f64, RobotState), IntegrationError>, SettingsError> {
    let m = model.n_rotors();
    let width = m + model.n_joints();
    assert!(
        rows.iter().all(|r| r.f.len() == width),
        "input rows: {width} values (thrusts, torques) each"
    );
    let times: Vec<f64> = rows.iter().map(|r| r.t).collect();
    let schedule = Schedule::new(&times, settings)?;
    let with_payload = match schedule.payload_mass {
        Some(mass) => model.with_payload(mass),
        None => model.clone(),
    };
    schedule.run(
        RobotState::zeros(),
        |row, payload| {
            let md = if payload { &with_payload } else { model };
            let f = &rows[row].f;
            RobotPlant::new(md, &f[..m], &f[m..])
        },
        out,
        should_stop,
    )
}

/// The header of a states CSV of a robot: `t, x, y, z, phi, theta, psi`, the joints' names,
/// then the rates `vx, vy, vz, dphi, dtheta, dpsi` and `d<joint name>` for each joint. For
/// \[P\]'s robot (joints `eta1`, `eta2`) it is [`STATE_COLUMNS`].
pub fn robot_state_columns(description: &RobotDescription) -> Vec<String> {
    let mut c: Vec<String> = STATE_COLUMNS[..7].iter().map(|s| s.to_string()).collect();
    c.extend(description.joints.iter().map(|j| j.name.clone()));
    c.extend(STATE_COLUMNS[9..15].iter().map(|s| s.to_string()));
    c.extend(description.joints.iter().map(|j| format!("d{}", j.name)));
    c
}

/// The header of an inputs CSV of a robot: `t, u1 ... um, tau1 ... taun`.
pub fn robot_input_columns(description: &RobotDescription) -> Vec<String> {
    let mut c = vec!["t".to_string()];
    c.extend((1..=description.rotors.len()).map(|k| format!("u{k}")));
    c.extend((1..=description.joints.len()).map(|k| format!("tau{k}")));
    c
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
