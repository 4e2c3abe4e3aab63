//! The stepping behind `uam.gym`: `N` closed-loop runs of one scenario, advanced one control
//! period at a time by actions, in parallel in Rust ([`uam_sim::Simulation`]), consecutive
//! environments together in SIMD lanes ([`uam_sim::Simulation::apply_lockstep`]).
//!
//! **Observation** (41 numbers, measured through the scenario's noise and bias, in this
//! order): `xi` (8; m, rad), `xi_dot` (8; m/s, rad/s), the tracking errors `xi - xi_d` (8)
//! and `xi_dot - xi_d_dot` (8) against the scenario's reference, the reference's
//! acceleration `xi_d_ddot` (8), and the time as a fraction of the duration (1).
//!
//! **Action**, in `[-1, 1]` (clipped): `rotors` (6) maps each entry linearly onto a rotor
//! thrust in `[thrust_min, thrust_max]` and a joint torque in `[-limit, limit]` of the plant;
//! `generalized` (8) onto a generalized force `U` within [`generalized_scale`].
//!
//! **Reward** (default): see [`tracking_reward`]. **Termination**: the run diverged (its
//! checks: a non-finite state, attitude or position error beyond the scenario's limits);
//! **truncation**: the scenario's duration is reached.

use crate::controller::Actuation;
use crate::errors::value_error;
use crate::scenario::{trace_dict, PyScenario};
use numpy::ndarray::{Array1, Array2};
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use std::sync::Arc;
use uam_control::{ControlOutput, ReferenceSample};
use uam_model::{Model, Params, Vector8};
use uam_sim::effects::Mismatch;
use uam_sim::plant::split;
use uam_sim::scenario::Scenario;
use uam_sim::{Payload, Run, Simulation, Trajectory};

/// Numbers in an observation.
pub const OBS_DIM: usize = 41;

/// The largest generalized force an action of 1 asks for, per coordinate: `4 u_max` (N)
/// for x, y, z; `l (u_max - u_min)` (N m) for roll and pitch, `2 c (u_max - u_min)` (N m) for
/// yaw (what the rotors can give at most); the joint torque limits (N m).
///
/// **Choice:** a linear map from `[-1, 1]` with these bounds; the hover force is then an
/// action of about 0.5 on z.
pub fn generalized_scale(p: &Params) -> [f64; 8] {
    let r = &p.rotors;
    let span = r.thrust_max - r.thrust_min;
    [
        4.0 * r.thrust_max,
        4.0 * r.thrust_max,
        4.0 * r.thrust_max,
        r.arm_length * span,
        r.arm_length * span,
        2.0 * r.yaw_moment_ratio * span,
        p.joints.torque_limit[0],
        p.joints.torque_limit[1],
    ]
}

/// The default reward of one step, from the true state `xi` at its end and the reference
/// `xi_d` there: `-(|p - p_d|^2 + 0.1 (psi - psi_d)^2 + 0.1 |eta - eta_d|^2)` (m^2, rad^2).
///
/// **Choice:** roll and pitch are left out (in the `rotors` mode they are the means of
/// moving, not targets); on termination the reward is `-max_position_error^2`, the worst
/// position term a run that goes on can have.
pub fn tracking_reward(xi: &Vector8, xi_d: &Vector8) -> f64 {
    let e = xi - xi_d;
    -(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
        - 0.1 * e[5] * e[5]
        - 0.1 * (e[6] * e[6] + e[7] * e[7])
}

/// The scenario's reference, shared by every episode.
struct ScenarioReference(Arc<Scenario>);

impl Trajectory for ScenarioReference {
    fn sample(&self, t: f64) -> ReferenceSample {
        self.0.run.trajectory().sample(t)
    }
}

/// One environment's run.
struct Episode {
    sim: Simulation,
    /// Control periods of the run.
    periods: usize,
    duration: f64,
}

/// What one step gives.
#[derive(Clone, Copy)]
struct StepOut {
    obs: [f64; OBS_DIM],
    reward: f64,
    terminated: bool,
    truncated: bool,
}

fn observe(sim: &Simulation, duration: f64) -> [f64; OBS_DIM] {
    let o = sim.observation();
    let r: &ReferenceSample = &o.reference;
    let mut out = [0.0; OBS_DIM];
    for i in 0..8 {
        out[i] = o.xi[i];
        out[8 + i] = o.xi_dot[i];
        out[16 + i] = o.xi[i] - r.xi[i];
        out[24 + i] = o.xi_dot[i] - r.xi_dot[i];
        out[32 + i] = r.xi_ddot[i];
    }
    out[40] = o.t / duration;
    out
}

/// What `EnvCore.step` returns: observations, rewards, terminations, truncations.
type Step<'py> = (
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
);

/// `N` environments on one scenario: reset one by one with the episode's randomized values,
/// stepped all at once (in parallel, without the GIL).
#[pyclass(name = "EnvCore", module = "uam")]
pub struct PyEnvCore {
    scenario: Arc<Scenario>,
    reference: Arc<dyn Trajectory>,
    generalized: bool,
    actuation: Actuation,
    scale: [f64; 8],
    envs: Vec<Option<Episode>>,
}

impl PyEnvCore {
    fn action_dim(&self) -> usize {
        if self.generalized {
            8
        } else {
            6
        }
    }

    /// The command values of an action (clipped to `[-1, 1]`).
    fn values(&self, a: &[f64], out: &mut [f64; 8]) {
        let l = self.actuation.limits();
        let c = |v: f64| v.clamp(-1.0, 1.0);
        if self.generalized {
            for i in 0..8 {
                out[i] = c(a[i]) * self.scale[i];
            }
        } else {
            for i in 0..4 {
                out[i] = l.thrust_min + 0.5 * (c(a[i]) + 1.0) * (l.thrust_max - l.thrust_min);
            }
            for j in 0..2 {
                out[4 + j] = c(a[4 + j]) * l.torque_limit[j];
            }
        }
    }

    /// The control output of `action` for the episode's current instant.
    fn output(&self, ep: &Episode, action: &[f64]) -> ControlOutput {
        let mut v = [0.0; 8];
        self.values(action, &mut v);
        let n = self.action_dim();
        let o = ep.sim.observation();
        self.actuation
            .output(&v[..n], &o.xi, &o.reference)
            .expect("an action has 6 or 8 values")
    }

    /// What a step gives once the episode's simulation has applied the output (`goes_on`:
    /// what `Simulation::apply` returned).
    fn outcome(&self, ep: &Episode, goes_on: bool) -> StepOut {
        let terminated = !ep.sim.status().is_completed();
        let k = (ep.sim.time() / ep.sim.period()).round() as usize;
        let truncated = !terminated && (k >= ep.periods || !goes_on);
        let reward = if terminated {
            let b = self.scenario.run.divergence_limits().max_position_error;
            -b * b
        } else {
            // The observation holds the reference sampled at the new instant.
            let (xi, _) = split(&ep.sim.state());
            tracking_reward(&xi, &ep.sim.observation().reference.xi)
        };
        StepOut {
            obs: observe(&ep.sim, ep.duration),
            reward,
            terminated,
            truncated,
        }
    }

    fn episode(&self, i: usize) -> PyResult<&Episode> {
        self.envs
            .get(i)
            .ok_or_else(|| value_error(format!("no environment {i}")))?
            .as_ref()
            .ok_or_else(|| value_error(format!("environment {i} has not been reset")))
    }
}

#[pymethods]
impl PyEnvCore {
    /// `num_envs` environments on `scenario` with `actuation` `"rotors"` (6 actions) or
    /// `"generalized"` (8).
    #[new]
    #[pyo3(signature = (scenario, num_envs = 1, actuation = "rotors"))]
    fn new(scenario: &PyScenario, num_envs: usize, actuation: &str) -> PyResult<PyEnvCore> {
        let generalized = match actuation {
            "rotors" => false,
            "generalized" => true,
            other => {
                return Err(value_error(format!(
                    "actuation = {other:?}: must be \"rotors\" or \"generalized\""
                )))
            }
        };
        if num_envs == 0 {
            return Err(value_error("num_envs must be at least 1"));
        }
        let sc = scenario.inner.clone();
        let reference: Arc<dyn Trajectory> = Arc::new(ScenarioReference(Arc::clone(&sc)));
        let plant = sc.run.plant().params().clone();
        Ok(PyEnvCore {
            actuation: Actuation::new(&plant),
            scale: generalized_scale(&plant),
            scenario: sc,
            reference,
            generalized,
            envs: (0..num_envs).map(|_| None).collect(),
        })
    }

    /// Number of environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// Numbers per action (6 or 8).
    #[getter]
    fn action_size(&self) -> usize {
        self.action_dim()
    }

    /// Numbers per observation.
    #[getter]
    fn observation_size(&self) -> usize {
        OBS_DIM
    }

    /// Control period `T_s` (s): one step.
    #[getter]
    fn period(&self) -> f64 {
        self.scenario.control_period()
    }

    /// Starts environment `i` anew from `xi`, `xi_dot` (8 each), with the payload
    /// `(time, mass)` (s, kg) or none, the plant's `mismatch` factors (a dict of
    /// `base_mass`, `link_mass`, `inertia`, `link_length`, `arm_offset`; replaces the
    /// scenario's plant, which has the scenario's own mismatch if any), and `seed` for the effects' random numbers (noise,
    /// gusts, jitter). Returns the first observation.
    #[pyo3(signature = (i, xi, xi_dot, payload = None, mismatch = None, seed = 0))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        i: usize,
        xi: [f64; 8],
        xi_dot: [f64; 8],
        payload: Option<(f64, f64)>,
        mismatch: Option<&Bound<'py, PyDict>>,
        seed: u64,
    ) -> PyResult<Bound<'py, PyAny>> {
        if i >= self.envs.len() {
            return Err(value_error(format!("no environment {i}")));
        }
        let base = &self.scenario.run;
        let mismatch: Option<Mismatch> = match mismatch {
            Some(d) => {
                let text: String = py.import("json")?.call_method1("dumps", (d,))?.extract()?;
                Some(serde_json::from_str(&text).map_err(|e| {
                    value_error(format!("mismatch: {e} (factors: base_mass, link_mass, inertia, link_length, arm_offset)"))
                })?)
            }
            None => None,
        };
        // The scenario's plant already has the scenario's own mismatch.
        let plant = base.plant().params();
        let params = match &mismatch {
            Some(m) => m.apply(plant),
            None => plant.clone(),
        };
        let errors = uam_config::validate_params(&params);
        if !errors.is_empty() {
            return Err(crate::errors::field_errors(py, "mismatch", &errors));
        }
        let mut effects = base.effects_config().clone();
        if mismatch.is_some() {
            effects.mismatch = mismatch;
        }
        effects.seed = seed;
        let run = Run::new(Model::new(&params))
            .shared_reference(Arc::clone(&self.reference))
            .period(base.control_period())
            .integrator(base.integrator_kind())
            .duration(base.run_duration())
            .payload_event(payload.map(|(time, mass)| Payload { time, mass }))
            .effects(effects)
            .limits(base.divergence_limits())
            .initial(Vector8::from(xi), Vector8::from(xi_dot));
        let sim = run
            .start()
            .map_err(|e| value_error(format!("reset: {e}")))?;
        let ep = Episode {
            sim,
            periods: run.periods(),
            duration: base.run_duration(),
        };
        let obs = observe(&ep.sim, ep.duration);
        self.envs[i] = Some(ep);
        Ok(Array1::from(obs.to_vec()).into_pyarray(py).into_any())
    }

    /// Steps every environment whose entry of `mask` is true (default: all) by one control
    /// period with its row of `actions` (shape `(N, A)`, in `[-1, 1]`). Returns
    /// `(obs (N, 41), reward (N,), terminated (N,), truncated (N,))`; rows not stepped hold
    /// the current observation (zeros before the first reset) and zeros.
    #[pyo3(signature = (actions, mask = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        mask: Option<Vec<bool>>,
    ) -> PyResult<Step<'py>> {
        let n = self.envs.len();
        let w = self.action_dim();
        let a = crate::arrays::Rows::read("actions", actions, w)?;
        if a.batch.is_some_and(|b| b != n) || (a.batch.is_none() && n != 1) {
            return Err(value_error(format!(
                "actions must have shape ({n}, {w}), one row per environment"
            )));
        }
        if mask.as_ref().is_some_and(|m| m.len() != n) {
            return Err(value_error(format!("mask must have {n} entries")));
        }
        for (i, e) in self.envs.iter().enumerate() {
            let stepped = mask.as_ref().is_none_or(|m| m[i]);
            if stepped && e.as_ref().is_none_or(|e| e.sim.is_finished()) {
                return Err(value_error(format!(
                    "environment {i} must be reset before it is stepped (it is new or its \
                     episode has ended)"
                )));
            }
        }
        let mut envs = std::mem::take(&mut self.envs);
        let this = &*self;
        // Consecutive environments are stepped together, their forward dynamics in SIMD
        // lanes (`Simulation::apply_lockstep`; the same results as one by one), in groups
        // that keep every thread busy.
        let group = uam_sim::campaign::lockstep_group(n);
        let results: Vec<StepOut> = py.detach(|| {
            let stepped = |i: usize| mask.as_ref().is_none_or(|m| m[i]);
            let chunk = |(c, envs): (usize, &mut [Option<Episode>])| -> Vec<StepOut> {
                let first = c * group;
                let mut jobs: Vec<(&mut Simulation, ControlOutput)> = Vec::with_capacity(group);
                // (Every stepped environment has an episode: checked above.)
                for (o, e) in envs.iter_mut().enumerate() {
                    if let (true, Some(ep)) = (stepped(first + o), e.as_mut()) {
                        let out = this.output(ep, a.row(first + o));
                        jobs.push((&mut ep.sim, out));
                    }
                }
                let mut goes_on = Simulation::apply_lockstep(&mut jobs).into_iter();
                drop(jobs);
                envs.iter()
                    .enumerate()
                    .map(|(o, e)| match (stepped(first + o), e) {
                        (true, Some(ep)) => this.outcome(ep, goes_on.next().unwrap_or(false)),
                        // Not stepped: the current observation (zeros before the first reset).
                        (_, e) => StepOut {
                            obs: e
                                .as_ref()
                                .map_or([0.0; OBS_DIM], |ep| observe(&ep.sim, ep.duration)),
                            reward: 0.0,
                            terminated: false,
                            truncated: false,
                        },
                    })
                    .collect()
            };
            let per_chunk: Vec<Vec<StepOut>> = if n >= 4 {
                envs.par_chunks_mut(group).enumerate().map(chunk).collect()
            } else {
                envs.chunks_mut(group).enumerate().map(chunk).collect()
            };
            per_chunk.into_iter().flatten().collect()
        });
        self.envs = envs;
        let mut obs = Vec::with_capacity(n * OBS_DIM);
        for r in &results {
            obs.extend_from_slice(&r.obs);
        }
        let obs =
            Array2::from_shape_vec((n, OBS_DIM), obs).map_err(|e| value_error(e.to_string()))?;
        Ok((
            obs.into_pyarray(py).into_any(),
            Array1::from_iter(results.iter().map(|r| r.reward))
                .into_pyarray(py)
                .into_any(),
            Array1::from_iter(results.iter().map(|r| r.terminated))
                .into_pyarray(py)
                .into_any(),
            Array1::from_iter(results.iter().map(|r| r.truncated))
                .into_pyarray(py)
                .into_any(),
        ))
    }

    /// Environment `i`'s time (s), true state `[xi; xi_dot]` (16), status (`"completed"` so
    /// far, or `"diverged"`) and the reason of a divergence.
    fn info<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        let ep = self.episode(i)?;
        let d = PyDict::new(py);
        d.set_item("t", ep.sim.time())?;
        d.set_item(
            "state",
            Array1::from(ep.sim.state().as_slice().to_vec()).into_pyarray(py),
        )?;
        let status = ep.sim.status();
        d.set_item(
            "status",
            if status.is_completed() {
                "completed"
            } else {
                "diverged"
            },
        )?;
        if let uam_sim::RunStatus::Diverged { why, .. } = status {
            d.set_item("reason", why.to_string())?;
        }
        Ok(d)
    }

    /// Environment `i`'s trace so far (a dict of numpy arrays named as the columns of
    /// `trace.csv`).
    fn trace<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        trace_dict(py, self.episode(i)?.sim.trace())
    }

    /// The scenario's defaults of an episode: `{"xi": [8], "xi_dot": [8], "payload":
    /// (time, mass) or None}`.
    fn defaults<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let run = &self.scenario.run;
        let (xi, xi_dot) = split(&run.initial_state());
        let d = PyDict::new(py);
        d.set_item("xi", xi.as_slice().to_vec())?;
        d.set_item("xi_dot", xi_dot.as_slice().to_vec())?;
        d.set_item("payload", run.payload_at().map(|p| (p.time, p.mass)))?;
        Ok(d)
    }
}
