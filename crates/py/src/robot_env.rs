//! The stepping behind `uam.gym` on any robot file: `N` closed-loop runs of a robot
//! ([`uam_sim::robot_run::RobotSimulation`]), advanced one control period at a time by
//! actions, in parallel in Rust (rayon across the environments, no Python loop per
//! environment).
//!
//! With `d = 6 + n` coordinates, `m` rotors and `n` joints:
//!
//! **Observation** (`5 d + 1` numbers, what a controller of the loop sees: the state
//! measured through the scenario's noise and bias, the true state without them; in this
//! order): `xi` (d; m, rad), `xi_dot` (d; m/s, rad/s), the tracking errors `xi - xi_d` (d)
//! and `xi_dot - xi_d_dot` (d) against the reference, the reference's acceleration
//! `xi_d_ddot` (d), and the time as a fraction of the duration (1).
//!
//! **Action**, in `[-1, 1]` (clipped): `rotors` (`m + n`) maps each entry linearly onto a
//! rotor's thrust range `[thrust_min, thrust_max]` and a joint's effort `[-effort, effort]`;
//! `generalized` (`d`) onto a generalized force `U` within [`generalized_scale`].
//!
//! **Reward** (default): see [`robot_reward`], on the true state. **Termination**: the run
//! diverged (a non-finite state, roll or pitch beyond the limit, the base farther than the
//! bound from its reference: the true state); **truncation**: the duration is reached.
//!
//! **Effects**: an environment of a scenario file that names the robot
//! (`RobotEnvCore.from_scenario`) flies its `[effects]` as `uam run` does, in
//! [`RobotSimulation`] itself: the noise and bias on the observation, the wind and gusts on
//! the base, the rotor lag on the thrusts an action asks for, the delay (an action acts one
//! period late) and the jitter; an episode's random numbers come from its seed (`reset`'s
//! `seed`, else the scenario's). So an action sequence, the scenario's seed and its initial
//! state give the run of `uam run` whose controller output those actions. **Choice:** a
//! scenario of \[P\]'s format with `[effects]` is refused on a robot file (its noise lists
//! have \[P\]'s eight channels) rather than flown in part.
//!
//! **Reference**: the base's `x, y, z, psi` held at the initial pose, or a scenario's
//! reference; roll and pitch held at `tilt`; the joints held at the initial pose, or a held
//! pose or joint-space waypoints ([`JointReference`]); on a scenario file that names the
//! robot, that file's reference of the base and the joints.

use crate::arrays::Rows;
use crate::errors::value_error;
use crate::robot::PyRobot;
use crate::robot_scenario::PyRobotScenario;
use crate::scenario::PyScenario;
use numpy::ndarray::{Array1, Array2};
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use std::sync::Arc;
use uam_control::{
    channel_names, Actuators, LayoutKind, RobotCommand, RobotControlOutput, RobotReference,
    RotorAllocator,
};
use uam_model::robot::{DofVector, LinkQuantity, RobotModel};
use uam_sim::reference::ReferenceConfig;
use uam_sim::robot_reference::{
    JointReference, RobotReferenceConfig, RobotReferenceTrajectory, RobotTrajectory,
};
use uam_sim::robot_run::{RobotRun, RobotSimulation};
use uam_sim::scenario::Scenario;
use uam_sim::{Payload, RunStatus};

/// The largest generalized force an action of 1 asks for, per coordinate, from the rotor
/// table's wrench map `A` (column `k`: the body wrench per newton of rotor `k`) and limits:
/// the total of the rotors' `thrust_max` (N) for x, y and z; for the torques about the base's
/// axes `0.5 sum_k |A_(3+i),k| (thrust_max_k - thrust_min_k)` (N m: what opposite rotors give
/// when one goes from its least thrust to its most and its partner the other way); each
/// joint's effort (N m or N).
///
/// **Choice:** a linear map from `[-1, 1]` with these bounds, the same rule as \[P\]'s
/// environment (`4 u_max` for the forces, `l (u_max - u_min)` for roll and pitch and
/// `2 c (u_max - u_min)` for yaw on its quadrotor); the hover force is then an action well
/// inside `[-1, 1]` on z.
pub fn generalized_scale(model: &RobotModel) -> Vec<f64> {
    let desc = model.description();
    let map = model.rotor_wrench_map();
    let total: f64 = desc.rotors.iter().map(|r| r.thrust_max).sum();
    let mut s = vec![total; 3];
    for i in 3..6 {
        let sum: f64 = map
            .iter()
            .zip(&desc.rotors)
            .map(|(col, r)| col[i].abs() * (r.thrust_max - r.thrust_min))
            .sum();
        s.push(0.5 * sum);
    }
    s.extend(
        desc.joints
            .iter()
            .map(|j| j.effort.unwrap_or(f64::INFINITY)),
    );
    s
}

/// The default reward of one step, from the true coordinates `xi` at its end and the
/// reference `xi_d` there (m^2, rad^2):
/// `-(|p - p_d|^2 + 0.1 (psi - psi_d)^2 + w 0.1 ((phi - phi_d)^2 + (theta - theta_d)^2) +
/// 0.1 |q - q_d|^2)`, with `w = 1` for a fully actuated robot and `w = 0` for one whose
/// rotor axes are parallel.
///
/// **Choice:** \[P\]'s reward (position, yaw, joints at 0.1) with the attitude added where it
/// is a target: a fully actuated base holds its roll and pitch reference while it moves; an
/// under-actuated one tilts to move, so there (as in \[P\]'s reward) roll and pitch are the
/// means, not targets. On termination the reward is `-max_position_error^2`.
pub fn robot_reward(xi: &[f64], xi_d: &[f64], attitude_weight: f64) -> f64 {
    let e = |i: usize| xi[i] - xi_d[i];
    let joints: f64 = (6..xi.len()).map(|i| e(i) * e(i)).sum();
    -(e(0) * e(0) + e(1) * e(1) + e(2) * e(2))
        - 0.1 * e(5) * e(5)
        - 0.1 * attitude_weight * (e(3) * e(3) + e(4) * e(4))
        - 0.1 * joints
}

/// The reference of a robot environment: the joints and the tilt from a
/// [`RobotReferenceConfig`]; the base's `x, y, z, psi` from it too, or from a scenario's
/// reference.
struct EnvReference {
    own: RobotReferenceTrajectory,
    scenario: Option<Arc<Scenario>>,
}

impl RobotTrajectory for EnvReference {
    fn dof(&self) -> usize {
        self.own.dof()
    }

    fn sample(&self, t: f64) -> RobotReference {
        let mut r = self.own.sample(t);
        if let Some(sc) = &self.scenario {
            let b = sc.run.trajectory().sample(t);
            for i in [0, 1, 2, 5] {
                r.xi[i] = b.xi[i];
                r.xi_dot[i] = b.xi_dot[i];
                r.xi_ddot[i] = b.xi_ddot[i];
            }
        }
        r
    }
}

/// One environment's run.
struct Episode {
    sim: RobotSimulation,
    periods: usize,
}

/// What one step gives beside its observation (written into the batch's row).
struct StepOut {
    reward: f64,
    terminated: bool,
    truncated: bool,
}

/// A group's entries of a step's batch: its observations' rows, rewards, terminations and
/// truncations.
type GroupOut<'r> = (
    &'r mut [f64],
    (&'r mut [f64], (&'r mut [bool], &'r mut [bool])),
);

/// What `RobotEnvCore.step` returns: observations, rewards, terminations, truncations.
type Step<'py> = (
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
);

/// `N` environments on one robot: reset one by one, stepped all at once (in parallel,
/// without the GIL).
#[pyclass(name = "RobotEnvCore", module = "uam")]
pub struct PyRobotEnvCore {
    model: RobotModel,
    /// The template of every episode's run: timing, duration, limits, payload, reference.
    run: RobotRun,
    generalized: bool,
    /// Per action entry, the value of -1 and of +1.
    ranges: Vec<(f64, f64)>,
    attitude_weight: f64,
    allocator: RotorAllocator,
    initial: (Vec<f64>, Vec<f64>),
    envs: Vec<Option<Episode>>,
}

/// Whether `actuation` is the generalized mode (`"rotors"` or `"generalized"`), after
/// checking it and that there is at least one environment.
fn parse_actuation(actuation: &str, num_envs: usize) -> PyResult<bool> {
    if num_envs == 0 {
        return Err(value_error("num_envs must be at least 1"));
    }
    match actuation {
        "rotors" => Ok(false),
        "generalized" => Ok(true),
        other => Err(value_error(format!(
            "actuation = {other:?}: must be \"rotors\" or \"generalized\""
        ))),
    }
}

/// Reads a joint reference: a pose (`n` numbers) or `{"times": [...], "poses": [[...]]}`.
fn read_joint_reference(obj: &Bound<'_, PyAny>, n: usize) -> PyResult<JointReference> {
    let jr = if let Ok(d) = obj.cast::<PyDict>() {
        let get = |k: &str| {
            d.get_item(k)?
                .ok_or_else(|| value_error(format!("joint_reference: needs {k:?}")))
        };
        JointReference::Waypoints {
            times: get("times")?.extract()?,
            poses: get("poses")?.extract()?,
        }
    } else {
        JointReference::Hold(obj.extract().map_err(|e| {
            value_error(format!(
                "joint_reference must be a pose of {n} numbers or a dict of times and poses: {e}"
            ))
        })?)
    };
    let mut problems: Vec<String> = jr
        .validate()
        .into_iter()
        .map(|e| format!("joint_reference.{e}"))
        .collect();
    if jr.joints() != n {
        problems.push(format!(
            "joint_reference: {} joints, the robot has {n}",
            jr.joints()
        ));
    }
    if problems.is_empty() {
        Ok(jr)
    } else {
        Err(value_error(problems.join("; ")))
    }
}

impl PyRobotEnvCore {
    /// The environments of `run` (checked) on `model`, its plant: the action map, the
    /// allocator of the hover action, the reward's attitude weight.
    fn assemble(
        model: RobotModel,
        run: RobotRun,
        generalized: bool,
        num_envs: usize,
    ) -> PyResult<PyRobotEnvCore> {
        run.check()
            .map_err(|e| value_error(format!("robot environment: {e}")))?;
        let desc = model.description();
        let ranges = action_ranges(&model, generalized)?;
        let allocator = RotorAllocator::for_robot(&model, desc)
            .map_err(|e| value_error(format!("robot {:?}: {e}", desc.name)))?;
        let attitude_weight = match allocator.kind() {
            LayoutKind::FullyActuated => 1.0,
            LayoutKind::Parallel { .. } => 0.0,
        };
        let (xi0, xi_dot0) = run.initial_state();
        let initial = (xi0.to_vec(), xi_dot0.to_vec());
        Ok(PyRobotEnvCore {
            model,
            run,
            generalized,
            ranges,
            attitude_weight,
            allocator,
            initial,
            envs: (0..num_envs).map(|_| None).collect(),
        })
    }

    fn dof(&self) -> usize {
        self.model.dof()
    }

    fn obs_dim(&self) -> usize {
        5 * self.dof() + 1
    }

    fn action_dim(&self) -> usize {
        self.ranges.len()
    }

    /// The value of each action entry (clipped to `[-1, 1]`): thrusts and torques, or `U`.
    fn values(&self, a: &[f64], out: &mut [f64]) {
        for ((o, &(lo, hi)), &v) in out.iter_mut().zip(&self.ranges).zip(a) {
            *o = lo + 0.5 * (v.clamp(-1.0, 1.0) + 1.0) * (hi - lo);
        }
    }

    /// The control output of `action` at the simulation's current instant.
    fn output(&self, sim: &RobotSimulation, action: &[f64]) -> RobotControlOutput {
        let (d, m, n) = (self.dof(), self.model.n_rotors(), self.model.n_joints());
        let mut v = DofVector::zeros(self.action_dim());
        self.values(action, &mut v);
        let o = sim.observation();
        let mut act = Actuators::zeros(m, n);
        let (command, u) = if self.generalized {
            (RobotCommand::Generalized(v), v)
        } else {
            act.thrusts_mut().copy_from_slice(&v[..m]);
            act.torques_mut().copy_from_slice(&v[m..]);
            // The generalized force the actuators give at the true state (the trace's
            // `U_*`) is a function of the row's state and actuators: computed when the trace
            // is read ([`with_generalized_forces`]), not at every step. The errors below are
            // the observed ones, as a controller's are.
            (RobotCommand::Actuators(act), DofVector::zeros(d))
        };
        let mut error = DofVector::zeros(d);
        for ((e, x), r) in error.iter_mut().zip(&o.xi[..]).zip(&o.reference.xi[..]) {
            *e = x - r;
        }
        RobotControlOutput {
            command,
            sliding: DofVector::zeros(d),
            error,
            reference: o.reference.xi,
            generalized_force: u,
            actuators: act,
            beta: DofVector::zeros(d),
            alpha: DofVector::zeros(d),
            saturated: false,
        }
    }

    /// The observation of `sim` now (see the module's doc), written into `out`
    /// (`5 d + 1` entries).
    fn observe_into(&self, sim: &RobotSimulation, out: &mut [f64]) {
        let o = sim.observation();
        let r = &o.reference;
        let d = self.dof();
        let (xi, rest) = out.split_at_mut(d);
        let (xi_dot, rest) = rest.split_at_mut(d);
        let (e, rest) = rest.split_at_mut(d);
        let (e_dot, rest) = rest.split_at_mut(d);
        let (xi_ddot, time) = rest.split_at_mut(d);
        xi.copy_from_slice(&o.xi);
        xi_dot.copy_from_slice(&o.xi_dot);
        for ((e, x), r) in e.iter_mut().zip(&o.xi[..]).zip(&r.xi[..]) {
            *e = x - r;
        }
        for ((e, v), r) in e_dot.iter_mut().zip(&o.xi_dot[..]).zip(&r.xi_dot[..]) {
            *e = v - r;
        }
        xi_ddot.copy_from_slice(&r.xi_ddot);
        time[0] = o.t / self.run.run_duration();
    }

    /// The observation of `sim` now.
    fn observe(&self, sim: &RobotSimulation) -> Vec<f64> {
        let mut out = vec![0.0; self.obs_dim()];
        self.observe_into(sim, &mut out);
        out
    }

    /// What a step gives once the episode's simulation has applied the output (`goes_on`:
    /// what `RobotSimulation::apply` returned), its observation written into `obs`.
    fn outcome(&self, ep: &Episode, goes_on: bool, obs: &mut [f64]) -> StepOut {
        let terminated = !ep.sim.status().is_completed();
        let k = (ep.sim.time() / ep.sim.period()).round() as usize;
        let truncated = !terminated && (k >= ep.periods || !goes_on);
        let reward = if terminated {
            let b = self.run.divergence_limits().max_position_error;
            -b * b
        } else {
            // On the true state (the observation may be measured through noise); the
            // observation holds the reference sampled at the new instant.
            let (xi, _) = ep.sim.coordinates();
            robot_reward(xi, &ep.sim.observation().reference.xi, self.attitude_weight)
        };
        self.observe_into(&ep.sim, obs);
        StepOut {
            reward,
            terminated,
            truncated,
        }
    }

    /// Steps the group of environments `envs` (the batch's from `first` on) whose `stepped`
    /// is true with their rows of `a`, together ([`RobotSimulation::apply_lockstep`]), and
    /// writes each one's observation, reward, termination and truncation into its entries
    /// of `out`; one not stepped gets its current observation (zeros before its first
    /// reset), reward 0, neither ended.
    fn step_group(
        &self,
        first: usize,
        envs: &mut [Option<Episode>],
        (rows, (reward, (terminated, truncated))): GroupOut<'_>,
        a: &Rows,
        stepped: &(impl Fn(usize) -> bool + Sync),
    ) {
        let mut jobs: Vec<(&mut RobotSimulation, RobotControlOutput)> =
            Vec::with_capacity(envs.len());
        // (Every stepped environment has an episode: checked by `step`.)
        for (o, e) in envs.iter_mut().enumerate() {
            if let (true, Some(ep)) = (stepped(first + o), e.as_mut()) {
                let out = self.output(&ep.sim, a.row(first + o));
                jobs.push((&mut ep.sim, out));
            }
        }
        let mut goes_on = RobotSimulation::apply_lockstep(&mut jobs).into_iter();
        drop(jobs);
        let dim = self.obs_dim();
        for (o, (e, row)) in envs.iter().zip(rows.chunks_mut(dim)).enumerate() {
            match (stepped(first + o), e) {
                (true, Some(ep)) => {
                    let r = self.outcome(ep, goes_on.next().unwrap_or(false), row);
                    (reward[o], terminated[o], truncated[o]) =
                        (r.reward, r.terminated, r.truncated);
                }
                (_, Some(ep)) => self.observe_into(&ep.sim, row),
                (_, None) => {}
            }
        }
    }

    fn episode(&self, i: usize) -> PyResult<&Episode> {
        self.envs
            .get(i)
            .ok_or_else(|| value_error(format!("no environment {i}")))?
            .as_ref()
            .ok_or_else(|| value_error(format!("environment {i} has not been reset")))
    }

    /// The actuators that hold the initial pose at rest, `U = G(xi_0)`: the joints' torques
    /// from gravity, the rotors' thrusts from the allocator (the whole wrench for a fully
    /// actuated robot; collective thrust and torques for parallel axes).
    fn hover_actuators(&self) -> PyResult<(Vec<f64>, Vec<f64>)> {
        let xi = &self.initial.0;
        let g = self.model.gravity_vector(xi);
        let desired: Vec<f64> = match self.allocator.kind() {
            LayoutKind::FullyActuated => g[..6].to_vec(),
            LayoutKind::Parallel { .. } => vec![g[2], g[3], g[4], g[5]],
        };
        let out = self.allocator.allocate(&desired);
        if out.saturated {
            return Err(value_error(
                "hover: the rotors cannot hold the initial pose within their limits",
            ));
        }
        Ok((out.thrusts().to_vec(), g[6..].to_vec()))
    }

    /// The action of actuator values or of a generalized force (not clipped).
    fn action_of(&self, values: &[f64]) -> Vec<f64> {
        values
            .iter()
            .zip(&self.ranges)
            .map(|(&v, &(lo, hi))| 2.0 * (v - lo) / (hi - lo) - 1.0)
            .collect()
    }
}

#[pymethods]
impl PyRobotEnvCore {
    /// `num_envs` environments of `robot` with `actuation` `"rotors"` (`m + n` actions) or
    /// `"generalized"` (`6 + n`). `scenario` gives the timing, the duration, the divergence
    /// limits, the payload event and the base's initial pose; with `follow = True` its
    /// reference's `x, y, z, psi` too (else the initial pose is held). `joint_reference`: a
    /// pose or `{"times", "poses"}` (default: the joints held at `initial_joints`, zeros by
    /// default); `tilt`: roll and pitch held (rad; default: the initial ones).
    #[new]
    #[pyo3(signature = (robot, scenario, num_envs = 1, actuation = "rotors", follow = false,
                        joint_reference = None, tilt = None, initial_joints = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        robot: &PyRobot,
        scenario: &PyScenario,
        num_envs: usize,
        actuation: &str,
        follow: bool,
        joint_reference: Option<&Bound<'_, PyAny>>,
        tilt: Option<[f64; 2]>,
        initial_joints: Option<Vec<f64>>,
    ) -> PyResult<PyRobotEnvCore> {
        let generalized = parse_actuation(actuation, num_envs)?;
        let model = crate::robot::robot_model(robot, 0.0)?;
        let n = model.n_joints();
        let sc = Arc::clone(&scenario.inner);
        if *sc.run.effects_config() != uam_sim::effects::EffectsConfig::default() {
            return Err(value_error(format!(
                "scenario {:?}: its [effects] (noise, wind, rotor lag, delay, jitter, \
                 mismatch) are sized for [P]'s robot, not for robot {:?}; give a scenario \
                 file that names the robot (robot = \"...\"), whose [effects] name its \
                 channels, or a scenario without [effects]",
                sc.name,
                model.description().name
            )));
        }
        let joints = match joint_reference {
            Some(obj) => read_joint_reference(obj, n)?,
            None => JointReference::Hold(match &initial_joints {
                Some(q) => q.clone(),
                None => vec![0.0; n],
            }),
        };
        let (xi0, xi_dot0) = initial_pose(&sc, n, &joints, initial_joints)?;
        let tilt = tilt.unwrap_or([xi0[3], xi0[4]]);
        let own = RobotReferenceConfig {
            base: ReferenceConfig::Setpoint {
                position: [xi0[0], xi0[1], xi0[2]],
                yaw: xi0[5],
                joints: [0.0; 2],
            },
            tilt,
            joints,
        };
        let problems: Vec<String> = own.validate().iter().map(|e| e.to_string()).collect();
        if !problems.is_empty() {
            return Err(value_error(format!("reference: {}", problems.join("; "))));
        }
        let reference = EnvReference {
            own: own.build(),
            scenario: follow.then(|| Arc::clone(&sc)),
        };
        let base = &sc.run;
        let run = RobotRun::new(model.clone())
            .reference(reference)
            .period(base.control_period())
            .integrator(base.integrator_kind())
            .duration(base.run_duration())
            .payload_event(base.payload_at())
            .limits(base.divergence_limits())
            .initial(&xi0, &xi_dot0);
        PyRobotEnvCore::assemble(model, run, generalized, num_envs)
    }

    /// `num_envs` environments of a scenario file that names a robot (`uam.RobotScenario`),
    /// with `actuation` `"rotors"` or `"generalized"`: its plant (the file's `robot`), its
    /// reference (base and joints), timing, duration, limits, payload event, initial state
    /// and `[effects]` (noise and bias on what the agent observes, wind and gusts, rotor
    /// lag, delay, jitter, and the seed of their random numbers), as `uam run` flies them.
    /// `robot`, if given, must be the scenario's robot.
    #[staticmethod]
    #[pyo3(signature = (scenario, num_envs = 1, actuation = "rotors", robot = None))]
    fn from_scenario(
        scenario: &PyRobotScenario,
        num_envs: usize,
        actuation: &str,
        robot: Option<&PyRobot>,
    ) -> PyResult<PyRobotEnvCore> {
        let generalized = parse_actuation(actuation, num_envs)?;
        let sc = &scenario.inner;
        let run = sc.run.clone();
        if let Some(r) = robot {
            if r.description != *run.plant().description() {
                return Err(value_error(format!(
                    "scenario {:?} flies robot {:?} (its robot = ...), not the robot {:?} \
                     given as robot=; leave robot= out or give the scenario's robot",
                    sc.name,
                    run.plant().description().name,
                    r.description.name
                )));
            }
        }
        PyRobotEnvCore::assemble(run.plant().clone(), run, generalized, num_envs)
    }

    /// Number of environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// Numbers per action (`m + n` or `6 + n`).
    #[getter]
    fn action_size(&self) -> usize {
        self.action_dim()
    }

    /// Numbers per observation, `5 (6 + n) + 1`.
    #[getter]
    fn observation_size(&self) -> usize {
        self.obs_dim()
    }

    /// Control period `T_s` (s): one step.
    #[getter]
    fn period(&self) -> f64 {
        self.run.control_period()
    }

    /// Duration of an episode (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.run.run_duration()
    }

    /// The channel names `x, y, z, phi, theta, psi` and the joints' names.
    #[getter]
    fn channels(&self) -> Vec<String> {
        channel_names(&self.model)
    }

    /// Per action entry, the values of -1 and +1: `(thrust_min, thrust_max)` (N) per rotor
    /// and `(-effort, effort)` per joint, or `(-s, s)` of [`generalized_scale`] per coordinate.
    #[getter]
    fn action_ranges(&self) -> Vec<(f64, f64)> {
        self.ranges.clone()
    }

    /// Whether the scenario has effects (noise, wind, rotor lag, delay or jitter).
    #[getter]
    fn has_effects(&self) -> bool {
        !self.run.effects_config().is_empty()
    }

    /// The seed of the scenario's own `[effects]` (its `seed`, 0 by default).
    #[getter]
    fn scenario_seed(&self) -> u64 {
        self.run.effects_config().seed
    }

    /// Whether the robot's rotors span every force and torque (rank 6).
    #[getter]
    fn fully_actuated(&self) -> bool {
        matches!(self.allocator.kind(), LayoutKind::FullyActuated)
    }

    /// The action (not clipped) of rotor thrusts (N, `m`) and joint torques (`n`) in the
    /// `rotors` mode, or of a generalized force `u` (`6 + n`) in the `generalized` mode.
    #[pyo3(signature = (thrusts = None, torques = None, u = None))]
    fn action_of_actuators(
        &self,
        thrusts: Option<Vec<f64>>,
        torques: Option<Vec<f64>>,
        u: Option<Vec<f64>>,
    ) -> PyResult<Vec<f64>> {
        let (m, n, d) = (self.model.n_rotors(), self.model.n_joints(), self.dof());
        let values = if self.generalized {
            let u = u.ok_or_else(|| value_error("the generalized mode takes u (6 + n values)"))?;
            if u.len() != d || thrusts.is_some() || torques.is_some() {
                return Err(value_error(format!(
                    "the generalized mode takes u of {d} values only"
                )));
            }
            u
        } else {
            let t = thrusts.ok_or_else(|| value_error("the rotors mode takes thrusts"))?;
            let q = torques.unwrap_or_else(|| vec![0.0; n]);
            if t.len() != m || q.len() != n || u.is_some() {
                return Err(value_error(format!(
                    "the rotors mode takes {m} thrusts and {n} torques, got {} and {}",
                    t.len(),
                    q.len()
                )));
            }
            t.into_iter().chain(q).collect()
        };
        Ok(self.action_of(&values))
    }

    /// The values an action holds (clipped): `(thrusts, torques)` in the `rotors` mode, `U`
    /// in the `generalized` mode.
    fn actuators_of_action<'py>(
        &self,
        py: Python<'py>,
        action: Vec<f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if action.len() != self.action_dim() {
            return Err(value_error(format!(
                "the action has {} values, not {}",
                self.action_dim(),
                action.len()
            )));
        }
        let mut v = vec![0.0; action.len()];
        self.values(&action, &mut v);
        if self.generalized {
            return Ok(v.into_pyobject(py)?.into_any());
        }
        let m = self.model.n_rotors();
        Ok((v[..m].to_vec(), v[m..].to_vec())
            .into_pyobject(py)?
            .into_any())
    }

    /// The action that holds the initial pose at rest (see `hover_actuators`): rotor thrusts
    /// from the allocator and the joints' gravity torques, or `U = G(xi_0)`.
    fn hover_action(&self) -> PyResult<Vec<f64>> {
        if self.generalized {
            let g = self.model.gravity_vector(&self.initial.0);
            return Ok(self.action_of(&g));
        }
        let (t, q) = self.hover_actuators()?;
        let v: Vec<f64> = t.into_iter().chain(q).collect();
        Ok(self.action_of(&v))
    }

    /// Starts environment `i` anew from `xi`, `xi_dot` (`6 + n` each), with the payload
    /// `(time, mass)` (s, kg) at the end effector or none, the plant's links varied by
    /// `mismatch` (a dict of factors, see [`mismatched`]; default: the plant as given), and `seed` for the
    /// effects' random numbers (gusts, noise, jitter; default: the scenario's own `seed`).
    /// Returns the first observation.
    #[pyo3(signature = (i, xi, xi_dot, payload = None, seed = None, mismatch = None))]
    #[allow(clippy::too_many_arguments)]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        i: usize,
        xi: Vec<f64>,
        xi_dot: Vec<f64>,
        payload: Option<(f64, f64)>,
        seed: Option<u64>,
        mismatch: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if i >= self.envs.len() {
            return Err(value_error(format!("no environment {i}")));
        }
        let mut run = self
            .run
            .clone()
            .payload_event(payload.map(|(time, mass)| Payload { time, mass }))
            .initial(&xi, &xi_dot);
        if let Some(m) = mismatch.filter(|m| !m.is_empty()) {
            let factors = m
                .iter()
                .map(|(k, v)| Ok((k.extract::<String>()?, v.extract::<f64>()?)))
                .collect::<PyResult<Vec<(String, f64)>>>()
                .map_err(|e| value_error(format!("mismatch: {{\"<link>.mass\": factor}}: {e}")))?;
            let plant = mismatched(run.plant(), &factors)?;
            run = run.with_plant(plant);
        }
        if let Some(seed) = seed {
            let mut effects = run.effects_config().clone();
            effects.seed = seed;
            run = run.effects(effects);
        }
        let sim = run
            .start()
            .map_err(|e| value_error(format!("reset: {e}")))?;
        let ep = Episode {
            sim,
            periods: run.periods(),
        };
        let obs = self.observe(&ep.sim);
        self.envs[i] = Some(ep);
        Ok(Array1::from(obs).into_pyarray(py).into_any())
    }

    /// Steps every environment whose entry of `mask` is true (default: all) by one control
    /// period with its row of `actions` (shape `(N, A)`, in `[-1, 1]`). Returns
    /// `(obs (N, 5 (6 + n) + 1), reward (N,), terminated (N,), truncated (N,))`; rows not
    /// stepped hold the current observation (zeros before the first reset) and zeros.
    #[pyo3(signature = (actions, mask = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        mask: Option<Vec<bool>>,
    ) -> PyResult<Step<'py>> {
        let n = self.envs.len();
        let w = self.action_dim();
        let a = Rows::read("actions", actions, w)?;
        if a.batch.is_some_and(|b| b != n) || (a.batch.is_none() && n != 1) {
            return Err(value_error(format!(
                "actions must have shape ({n}, {w}), one row per environment"
            )));
        }
        if mask.as_ref().is_some_and(|m| m.len() != n) {
            return Err(value_error(format!("mask must have {n} entries")));
        }
        let stepped = |i: usize| mask.as_ref().is_none_or(|m| m[i]);
        for (i, e) in self.envs.iter().enumerate() {
            if stepped(i) && e.as_ref().is_none_or(|e| e.sim.is_finished()) {
                return Err(value_error(format!(
                    "environment {i} must be reset before it is stepped (it is new or its \
                     episode has ended)"
                )));
            }
        }
        let mut envs = std::mem::take(&mut self.envs);
        let this = &*self;
        let dim = this.obs_dim();
        // Consecutive environments are stepped together, their forward dynamics in SIMD
        // lanes (`RobotSimulation::apply_lockstep`; the same results as one by one), in
        // groups that keep every thread busy; each writes its observation into its row of
        // the batch's array.
        let group = uam_sim::campaign::lockstep_group(n);
        // The batch's arrays, each environment's entries written by its group in place.
        let mut obs = vec![0.0; n * dim];
        let mut reward = vec![0.0; n];
        let mut terminated = vec![false; n];
        let mut truncated = vec![false; n];
        let chunk = |((c, envs), out): ((usize, &mut [Option<Episode>]), GroupOut<'_>)| {
            this.step_group(c * group, envs, out, &a, &stepped);
        };
        py.detach(|| {
            if n >= 2 {
                let outs = reward.par_chunks_mut(group).zip(
                    terminated
                        .par_chunks_mut(group)
                        .zip(truncated.par_chunks_mut(group)),
                );
                let rows = obs.par_chunks_mut(group * dim).zip(outs);
                envs.par_chunks_mut(group)
                    .enumerate()
                    .zip(rows)
                    .for_each(chunk);
            } else {
                let outs = reward.chunks_mut(group).zip(
                    terminated
                        .chunks_mut(group)
                        .zip(truncated.chunks_mut(group)),
                );
                envs.chunks_mut(group)
                    .enumerate()
                    .zip(obs.chunks_mut(group * dim).zip(outs))
                    .for_each(chunk);
            }
        });
        self.envs = envs;
        let obs = Array2::from_shape_vec((n, dim), obs).map_err(|e| value_error(e.to_string()))?;
        Ok((
            obs.into_pyarray(py).into_any(),
            reward.into_pyarray(py).into_any(),
            terminated.into_pyarray(py).into_any(),
            truncated.into_pyarray(py).into_any(),
        ))
    }

    /// Environment `i`'s time (s), true state `[xi; xi_dot]` (`2 (6 + n)`), status
    /// (`"completed"` so far, or `"diverged"`) and the reason of a divergence.
    fn info<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        let ep = self.episode(i)?;
        let d = PyDict::new(py);
        d.set_item("t", ep.sim.time())?;
        let dof = self.dof();
        d.set_item(
            "state",
            Array1::from(ep.sim.state().as_slice()[..2 * dof].to_vec()).into_pyarray(py),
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
        if let RunStatus::Diverged { why, .. } = status {
            d.set_item("reason", why.to_string())?;
        }
        Ok(d)
    }

    /// Environment `i`'s trace so far (see [`robot_trace_dict`]).
    fn trace<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        let sim = &self.episode(i)?.sim;
        if self.generalized {
            return robot_trace_dict(py, sim.trace());
        }
        robot_trace_dict(py, &with_generalized_forces(sim))
    }

    /// The plant's links: `(name, mass)` (kg) in the robot's order, the base first.
    #[getter]
    fn links(&self) -> Vec<(String, f64)> {
        let d = self.run.plant().description();
        d.links.iter().map(|l| (l.name.clone(), l.mass)).collect()
    }

    /// The defaults of an episode: `{"xi": [6 + n], "xi_dot": [6 + n], "payload": (time,
    /// mass) or None}`.
    fn defaults<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("xi", self.initial.0.clone())?;
        d.set_item("xi_dot", self.initial.1.clone())?;
        d.set_item("payload", self.run.payload_at().map(|p| (p.time, p.mass)))?;
        Ok(d)
    }
}

/// The trace of `sim` (stepped by actuator actions, see [`PyRobotEnvCore::step`]) with its
/// generalized forces `U_*`: per row, those the row's rotor thrusts and joint torques give
/// at the row's true state `xi`, on the plant's model in force at the row's instant
/// (`RobotModel::generalized_forces`, the very computation a controller's output makes).
/// **Choice:** computed here, when the trace is read, rather than at every step (about a
/// tenth of a step's work outside the forward dynamics); the same numbers.
fn with_generalized_forces(sim: &RobotSimulation) -> uam_sim::robot_trace::RobotTrace {
    let mut t = sim.trace().clone();
    let (d, m, n) = (t.dof(), t.rotors, t.joints());
    for k in 0..t.len() {
        let xi = &t.xi[k * d..(k + 1) * d];
        let thrusts = &t.thrusts[k * m..(k + 1) * m];
        let torques = &t.torques[k * n..(k + 1) * n];
        let u = sim
            .model_at(t.t[k])
            .generalized_forces(xi, thrusts, torques);
        t.generalized_force[k * d..(k + 1) * d].copy_from_slice(&u);
    }
    t
}

/// The joints' pose of a joint reference at `t = 0`.
/// `plant` with its links varied by `factors`: each `("<link>.mass", f)` multiplies the
/// link's mass by `f` (its inertia in proportion), each `("<link>.inertia", f)` its inertia
/// alone ([`uam_model::robot::RobotDescription::vary_link`], the rule of a campaign's
/// `robot.links.<link>.*`); the controllers' and the actions' models are not changed.
/// **Choice:** factors, not masses in kg, as \[P\]'s environment's `mismatch` takes
/// factors, so that one number `f` means every link within `[1 - f, 1 + f]`. A massless link's
/// mass has nothing to scale: it is refused by name.
pub fn mismatched(plant: &RobotModel, factors: &[(String, f64)]) -> PyResult<RobotModel> {
    let mut d = plant.description().clone();
    for (key, f) in factors {
        let bad = |why: String| value_error(format!("mismatch `{key}` = {f}: {why}"));
        if !(f.is_finite() && *f > 0.0) {
            return Err(bad("a factor must be a finite number > 0".into()));
        }
        let Some((link, q)) = key.rsplit_once('.') else {
            return Err(bad("a key is `<link>.mass` or `<link>.inertia`".into()));
        };
        let quantity = LinkQuantity::parse(q).ok_or_else(|| {
            bad(format!(
                "a link's `{q}` cannot be varied (a key is `<link>.mass` or `<link>.inertia`)"
            ))
        })?;
        let current = d.links.iter().find(|l| l.name == link).map(|l| l.mass);
        let value = match (quantity, current) {
            (LinkQuantity::Mass, Some(0.0)) => {
                return Err(bad(format!("link `{link}` is massless: no mass to scale")))
            }
            (LinkQuantity::Mass, Some(m)) => f * m,
            _ => *f,
        };
        d.vary_link(link, quantity, value)
            .map_err(|e| bad(e.to_string()))?;
    }
    RobotModel::new(&d).map_err(|broken| {
        let why: Vec<String> = broken.iter().map(ToString::to_string).collect();
        value_error(format!(
            "mismatch: the varied robot is not valid: {}",
            why.join("; ")
        ))
    })
}

fn joints_at_start(j: &JointReference) -> Vec<f64> {
    match j {
        JointReference::Hold(q) => q.clone(),
        JointReference::Waypoints { poses, .. } => poses.first().cloned().unwrap_or_default(),
    }
}

/// The columns of a robot's trace as numpy arrays, named as \[P\]'s `trace.csv` with the
/// robot's channels: `t`; per channel `c` (`x` ... `psi`, then the joints' names) `c` and
/// `dc` (`xi`, `xi_dot`), `ref_c`, `e_c`, `s_c`, `U_c`, `beta_c`, `alpha_c`; the inputs
/// `u1 ... um`, `tau_<joint>`; `saturated` (0 or 1) and `payload_mass` (kg).
pub fn robot_trace_dict<'py>(
    py: Python<'py>,
    t: &uam_sim::robot_trace::RobotTrace,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let put =
        |name: String, values: Vec<f64>| d.set_item(name, Array1::from(values).into_pyarray(py));
    put("t".into(), t.t.clone())?;
    for (prefix, field) in [
        ("", &t.xi),
        ("d", &t.xi_dot),
        ("ref_", &t.reference),
        ("e_", &t.error),
        ("s_", &t.sliding),
        ("U_", &t.generalized_force),
        ("beta_", &t.beta),
        ("alpha_", &t.alpha),
    ] {
        for (i, c) in t.channels.iter().enumerate() {
            put(format!("{prefix}{c}"), t.column(field, i))?;
        }
    }
    for (j, name) in t.input_names().into_iter().enumerate() {
        put(name, (0..t.len()).map(|k| t.input(k, j)).collect())?;
    }
    put(
        "saturated".into(),
        t.saturated
            .iter()
            .map(|s| f64::from(u8::from(*s)))
            .collect(),
    )?;
    put("payload_mass".into(), t.payload.clone())?;
    Ok(d)
}

/// Per action entry, the values of -1 and +1: each rotor's thrust range and each joint's
/// `(-effort, effort)`, or `(-s, s)` of [`generalized_scale`]; a joint without an effort is
/// an error (an action in `[-1, 1]` could not map onto it).
fn action_ranges(model: &RobotModel, generalized: bool) -> PyResult<Vec<(f64, f64)>> {
    let desc = model.description();
    let ranges: Vec<(f64, f64)> = if generalized {
        generalized_scale(model).iter().map(|&s| (-s, s)).collect()
    } else {
        desc.rotors
            .iter()
            .map(|r| (r.thrust_min, r.thrust_max))
            .chain(desc.joints.iter().map(|j| {
                let e = j.effort.unwrap_or(f64::INFINITY);
                (-e, e)
            }))
            .collect()
    };
    if let Some(k) = ranges
        .iter()
        .position(|(lo, hi)| !(lo.is_finite() && hi.is_finite()))
    {
        let joint = &desc.joints[k - if generalized { 6 } else { desc.rotors.len() }];
        return Err(value_error(format!(
            "robot {:?}: joint {:?} has no effort limit, which an action in [-1, 1] maps \
                 onto; give it an effort in its URDF",
            desc.name, joint.name
        )));
    }
    Ok(ranges)
}

/// The initial `(xi, xi_dot)` of a robot environment: the scenario's base pose and rates,
/// the joints at `initial_joints` or at the joint reference's first pose, at rest.
fn initial_pose(
    sc: &Scenario,
    n: usize,
    joints: &JointReference,
    initial_joints: Option<Vec<f64>>,
) -> PyResult<(Vec<f64>, Vec<f64>)> {
    let (xi8, xi_dot8) = uam_sim::plant::split(&sc.run.initial_state());
    let mut xi0: Vec<f64> = xi8.as_slice()[..6].to_vec();
    let q0 = match initial_joints {
        Some(q) => q,
        None => joints_at_start(joints),
    };
    if q0.len() != n {
        return Err(value_error(format!(
            "initial_joints: {} entries, the robot has {n} joints",
            q0.len()
        )));
    }
    xi0.extend_from_slice(&q0);
    let mut xi_dot0: Vec<f64> = xi_dot8.as_slice()[..6].to_vec();
    xi_dot0.resize(6 + n, 0.0);
    Ok((xi0, xi_dot0))
}
