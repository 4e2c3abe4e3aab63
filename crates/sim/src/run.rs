//! The closed loop: a controller sampled every `T_s` with zero-order hold on the plant,
//! integrated between control instants; events (payload), effects (lag, wind, noise, delay,
//! jitter) and the checks that end a diverging run with a status and its trace so far.
//!
//! One control step, at `t_k = k T_s`:
//! 1. the controller reads the (possibly corrupted) state and the reference `xi_d(t_k)`;
//! 2. its output is recorded in the [`Trace`];
//! 3. its command is held over `[t_k, t_k+1)` (applied late by one period with `delay`, or
//!    from `t_k + jitter_k`), and the plant is integrated across it, steps split at the
//!    payload's attachment and at impulse edges;
//! 4. the new state is checked: non-finite, attitude beyond the limit near the Euler
//!    singularity, or position error beyond a bound end the run as diverged.

use crate::effects::{corrupt, Disturbances, EffectsConfig};
use crate::integrate::{IntegrationError, Integrator, IntegratorKind};
use crate::plant::{join, split, Plant, PlantInput, PlantState};
use crate::reference::Trajectory;
use crate::trace::Trace;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use uam_control::{Command, Controller};
use uam_model::{Mixer, Model, Vector8};

/// When a run counts as diverged.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DivergenceLimits {
    /// Largest `|phi|`, `|theta|` (rad); ZYX Euler angles are singular at pi/2.
    #[serde(default = "default_attitude")]
    pub max_attitude: f64,
    /// Largest distance of the base from its reference (m).
    #[serde(default = "default_position_error")]
    pub max_position_error: f64,
}

fn default_attitude() -> f64 {
    1.4
}
fn default_position_error() -> f64 {
    10.0
}

impl Default for DivergenceLimits {
    fn default() -> Self {
        DivergenceLimits {
            max_attitude: default_attitude(),
            max_position_error: default_position_error(),
        }
    }
}

/// Why a run diverged.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "reason", rename_all = "kebab-case")]
pub enum Divergence {
    /// The state stopped being finite.
    NonFinite,
    /// Roll or pitch beyond [`DivergenceLimits::max_attitude`].
    Attitude {
        /// The angle reached (rad).
        angle: f64,
    },
    /// Position error beyond [`DivergenceLimits::max_position_error`].
    PositionError {
        /// The error reached (m).
        error: f64,
    },
    /// The adaptive integrator's step fell below its floor.
    StepUnderflow,
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Divergence::NonFinite => write!(f, "non-finite state"),
            Divergence::Attitude { angle } => write!(f, "attitude {angle:.3} rad beyond the limit"),
            Divergence::PositionError { error } => {
                write!(f, "position error {error:.3} m beyond the bound")
            }
            Divergence::StepUnderflow => write!(f, "integrator step underflow"),
        }
    }
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "status", rename_all = "kebab-case")]
pub enum RunStatus {
    /// Ran to the end.
    Completed,
    /// Stopped early.
    Diverged {
        /// Time of the check that failed (s).
        t: f64,
        /// Why.
        #[serde(flatten)]
        why: Divergence,
    },
}

impl RunStatus {
    /// Whether the run completed.
    pub fn is_completed(&self) -> bool {
        matches!(self, RunStatus::Completed)
    }
}

impl std::fmt::Display for RunStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunStatus::Completed => write!(f, "completed"),
            RunStatus::Diverged { t, why } => write!(f, "diverged at t = {t:.3} s: {why}"),
        }
    }
}

/// A payload fixed to the end effector from `time` on (`model.md`, "Payload").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Payload {
    /// Time of attachment (s).
    pub time: f64,
    /// Mass (kg).
    pub mass: f64,
}

/// Everything a closed-loop run needs besides its controller.
pub struct RunSpec<'a> {
    /// The plant (its parameters may differ from the controller's nominal ones).
    pub plant: &'a Model,
    /// The reference.
    pub reference: &'a dyn Trajectory,
    /// Controller period `T_s` (s).
    pub period: f64,
    /// Integrator of the plant.
    pub integrator: IntegratorKind,
    /// Duration (s).
    pub duration: f64,
    /// Payload event, if any.
    pub payload: Option<Payload>,
    /// Effects beyond [P].
    pub effects: &'a EffectsConfig,
    /// Divergence checks.
    pub limits: DivergenceLimits,
    /// Initial state `[xi; xi_dot]`.
    pub initial: PlantState,
}

/// The outcome of a run.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// How it ended.
    pub status: RunStatus,
    /// The trace up to the end (or up to the divergence).
    pub trace: Trace,
    /// Integrator steps taken.
    pub steps: u64,
}

/// Runs `controller` on `spec` from its initial state.
pub fn simulate(spec: &RunSpec<'_>, controller: &mut dyn Controller) -> RunResult {
    let n = (spec.duration / spec.period).round() as usize;
    let eff = spec.effects;
    let mut rng = ChaCha8Rng::seed_from_u64(eff.seed);
    let disturbances = Disturbances::new(&eff.wind, spec.period, n, &mut rng);
    let with_payload = spec
        .payload
        .map(|p| (p.time, spec.plant.with_payload(p.mass)));
    let mixer = Mixer::new(spec.plant.params());
    let mut integ = Integrator::new(spec.integrator);
    let mut trace = Trace::with_capacity(n + 1);
    let mut x = spec.initial;
    let mut status = RunStatus::Completed;
    let mut held: Option<PlantInput> = None; // the input in force before the new command
    let mut delayed: Option<Command> = None;
    let mut rotors = None; // actual rotor thrusts, with a lag
    let mut cuts: Vec<f64> = Vec::with_capacity(8);
    // The reference at the next control instant, sampled once for the divergence check and
    // reused by the next step.
    let mut next_reference = None;
    for k in 0..=n {
        let t = k as f64 * spec.period;
        let (xi, xi_dot) = split(&x);
        let (mut mxi, mut mxi_dot) = (xi, xi_dot);
        if let Some(noise) = &eff.noise {
            corrupt(noise, &mut mxi, &mut mxi_dot, &mut rng);
        }
        let reference = next_reference
            .take()
            .unwrap_or_else(|| spec.reference.sample(t));
        let out = controller.update(t, &mxi, &mxi_dot, &reference);
        let payload_now = match &with_payload {
            Some((tp, m)) if t >= *tp => m.payload_mass(),
            _ => 0.0,
        };
        trace.push(t, &xi, &xi_dot, &out, payload_now);
        if k == n {
            break;
        }
        let command = if eff.delay {
            delayed.replace(out.command).unwrap_or(out.command)
        } else {
            out.command
        };
        let t1 = (k + 1) as f64 * spec.period;
        let switch = if eff.jitter > 0.0 && held.is_some() {
            t + rng.random_range(0.0..eff.jitter)
        } else {
            t
        };
        // Segment boundaries inside [t, t1].
        cuts.clear();
        cuts.push(switch);
        if let Some((tp, _)) = &with_payload {
            cuts.push(*tp);
        }
        cuts.extend(disturbances.breakpoints());
        cuts.retain(|c| *c > t && *c < t1);
        cuts.push(t1);
        cuts.sort_by(f64::total_cmp);
        let mut ta = t;
        let mut failed = None;
        for &tb in cuts.iter() {
            if tb <= ta {
                continue;
            }
            let model = match &with_payload {
                Some((tp, m)) if ta >= *tp => m,
                _ => spec.plant,
            };
            let input = if ta < switch {
                held.expect("a held input exists when the switch is late")
            } else {
                let target = command;
                match (target, eff.rotor_lag) {
                    (Command::Actuators(f), Some(tau)) => {
                        let start = rotors.unwrap_or(f);
                        PlantInput::Lagged {
                            start,
                            target: f,
                            t0: ta,
                            tau,
                        }
                    }
                    (Command::Actuators(f), None) => PlantInput::Actuators(f),
                    (Command::Generalized(u), _) => PlantInput::Generalized(u),
                }
            };
            let plant = Plant {
                model,
                mixer,
                input,
                external: disturbances.held(k, 0.5 * (ta + tb)),
                varying: if disturbances.has_varying() {
                    Some(&disturbances)
                } else {
                    None
                },
            };
            match integ.advance(&plant, ta, &x, tb, |_, _| {}) {
                Ok(xn) => x = xn,
                Err(e) => {
                    failed = Some(match e {
                        IntegrationError::NonFinite { t } => (t, Divergence::NonFinite),
                        IntegrationError::StepUnderflow { t, .. } => (t, Divergence::StepUnderflow),
                    });
                    break;
                }
            }
            // The lagged thrusts reached at tb become the start of the next segment.
            if let PlantInput::Lagged { .. } = input {
                rotors = input.actuators_at(tb);
            }
            held = Some(match input {
                PlantInput::Lagged { target, tau, .. } => PlantInput::Lagged {
                    start: input.actuators_at(tb).unwrap_or(target),
                    target,
                    t0: tb,
                    tau,
                },
                other => other,
            });
            ta = tb;
        }
        if let Some((tf, why)) = failed {
            status = RunStatus::Diverged { t: tf, why };
            break;
        }
        let (xi, _) = split(&x);
        let r = spec.reference.sample(t1);
        next_reference = Some(r);
        let pos_err =
            ((xi[0] - r.xi[0]).powi(2) + (xi[1] - r.xi[1]).powi(2) + (xi[2] - r.xi[2]).powi(2))
                .sqrt();
        let tilt = xi[3].abs().max(xi[4].abs());
        let why = if !x.iter().all(|v| v.is_finite()) {
            Some(Divergence::NonFinite)
        } else if tilt > spec.limits.max_attitude {
            Some(Divergence::Attitude { angle: tilt })
        } else if pos_err > spec.limits.max_position_error {
            Some(Divergence::PositionError { error: pos_err })
        } else {
            None
        };
        if let Some(why) = why {
            status = RunStatus::Diverged { t: t1, why };
            break;
        }
    }
    RunResult {
        status,
        trace,
        steps: integ.steps(),
    }
}

/// The state at rest at `xi` (m, rad).
pub fn at_rest(xi: &Vector8) -> PlantState {
    join(xi, &Vector8::zeros())
}
