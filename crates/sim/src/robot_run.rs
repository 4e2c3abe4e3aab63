//! The closed loop on any robot: a [`RobotController`] sampled every `T_s` with zero-order
//! hold on the general model of a robot ([`RobotModel`]), integrated between control instants
//! by the integrators of [`crate::integrate`] on [`RobotPlant`] (RK4 stepped in place on the
//! robot's packed state, [`crate::robot_plant::advance_robot`], the same state to the bit as
//! the generic RK4 of the open-loop replay of any robot), a payload fixed at the end effector at a time, and the checks that end a
//! diverging run with a status and its trace so far ([`RunStatus`], as [`crate::Run`] has).
//!
//! One control step, at `t_k = k T_s`:
//! 1. the controller reads the state and the reference `xi_d(t_k)` ([`RobotObservation`]);
//! 2. its output is recorded in the [`RobotTrace`];
//! 3. its command is held over `[t_k, t_k+1)`: rotor thrusts clamped to each rotor's limits
//!    and joint torques to each joint's effort by the plant (as \[P\]'s plant saturates its
//!    inputs), or a generalized force `U` applied as it is; the integrator's steps are split
//!    at the payload's attachment;
//! 4. the new state is checked: non-finite, roll or pitch beyond the limit, or the base
//!    farther than the bound from its reference end the run as diverged.
//!
//! With [`RobotEffects`] (\[P\]'s effects sized by the robot, [`crate::robot_effects`]) the
//! controller reads the state through the noise, the command is held one period late
//! (`delay`) or from `t_k + jitter_k`, the rotor thrusts follow their lag, and the wind acts
//! on the base; the steps are split at impulse edges and at a jittered command's switch, as
//! \[P\]'s run does, and the random draws come in \[P\]'s order from one generator seeded
//! with `seed` (the gusts of the whole run first, then the noise and the jitter period by
//! period), so that \[P\]'s robot flown through this loop meets the same draws.
//!
//! No allocation per period or per integrator step: the trace is reserved when the run
//! starts, the plant and the integrator's stages live on the stack.

use crate::effects::Disturbances;
use crate::integrate::{IntegrationError, Integrator, IntegratorKind};
use crate::reference::ReferenceConfig;
use crate::robot_effects::{RobotEffects, RobotInput, SegmentOde, SegmentPlant};
use crate::robot_plant::{RobotPlant, RobotState};
use crate::robot_reference::{JointReference, RobotReferenceConfig, RobotTrajectory};
use crate::robot_trace::RobotTrace;
use crate::run::TimingNames;
use crate::run::{
    check_timing, period_cuts, Divergence, DivergenceLimits, InvalidRun, Payload, RunStatus,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::cell::Cell;
use std::sync::Arc;
use uam_control::{
    channel_names, RobotCommand, RobotControlOutput, RobotController, RobotReference,
};
use uam_field::FieldErrors;
use uam_model::robot::{
    DofVector, RobotModel, SharedRobotModelX4, MAX_DOF, MAX_JOINTS, MAX_ROTORS,
};

/// A closed-loop run of any robot, built step by step as [`crate::Run`] is: the plant, the
/// reference, the timing, the payload event, the divergence checks and the initial state.
/// Everything but the plant has a default: hold the origin with the joints at zero,
/// `T_s = 10 ms`, RK4 at 1 ms, 60 s, no payload, the default limits, at rest at the origin.
#[derive(Clone)]
pub struct RobotRun {
    plant: RobotModel,
    reference: Arc<dyn RobotTrajectory>,
    period: f64,
    integrator: IntegratorKind,
    duration: f64,
    payload: Option<Payload>,
    limits: DivergenceLimits,
    initial: (Vec<f64>, Vec<f64>),
    effects: RobotEffects,
}

impl std::fmt::Debug for RobotRun {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RobotRun")
            .field("robot", &self.plant.description().name)
            .field("period", &self.period)
            .field("integrator", &self.integrator)
            .field("duration", &self.duration)
            .field("payload", &self.payload)
            .field("limits", &self.limits)
            .field("initial", &self.initial)
            .field("effects", &self.effects)
            .finish_non_exhaustive()
    }
}

impl RobotRun {
    /// A run of `plant` with every other setting at its default (see [`RobotRun`]).
    pub fn new(plant: RobotModel) -> RobotRun {
        let n = plant.n_joints();
        let hold = RobotReferenceConfig {
            base: ReferenceConfig::Setpoint {
                position: [0.0; 3],
                yaw: 0.0,
                joints: [0.0; 2],
            },
            tilt: [0.0; 2],
            joints: JointReference::Hold(vec![0.0; n]),
        };
        let d = plant.dof();
        RobotRun {
            plant,
            reference: Arc::new(hold.build()),
            period: 0.01,
            integrator: IntegratorKind::default(),
            duration: 60.0,
            payload: None,
            limits: DivergenceLimits::default(),
            initial: (vec![0.0; d], vec![0.0; d]),
            effects: RobotEffects::default(),
        }
    }

    /// The same run on another plant of the same coordinates: a mismatch study's plant
    /// (the controllers keep their nominal models).
    pub fn with_plant(mut self, plant: RobotModel) -> RobotRun {
        self.plant = plant;
        self
    }

    /// The reference trajectory (of the plant's `6 + n` coordinates).
    pub fn reference(mut self, reference: impl RobotTrajectory + 'static) -> RobotRun {
        self.reference = Arc::new(reference);
        self
    }

    /// The reference trajectory, shared.
    pub fn shared_reference(mut self, reference: Arc<dyn RobotTrajectory>) -> RobotRun {
        self.reference = reference;
        self
    }

    /// Controller period `T_s` (s); commands are held over it (zero-order hold).
    pub fn period(mut self, period: f64) -> RobotRun {
        self.period = period;
        self
    }

    /// Integrator of the plant.
    pub fn integrator(mut self, integrator: IntegratorKind) -> RobotRun {
        self.integrator = integrator;
        self
    }

    /// Duration (s).
    pub fn duration(mut self, duration: f64) -> RobotRun {
        self.duration = duration;
        self
    }

    /// A payload of `mass` (kg) fixed to the end effector from `time` (s) on.
    pub fn payload(mut self, time: f64, mass: f64) -> RobotRun {
        self.payload = Some(Payload { time, mass });
        self
    }

    /// The payload event, or none.
    pub fn payload_event(mut self, payload: Option<Payload>) -> RobotRun {
        self.payload = payload;
        self
    }

    /// When the run counts as diverged.
    pub fn limits(mut self, limits: DivergenceLimits) -> RobotRun {
        self.limits = limits;
        self
    }

    /// Initial coordinates `xi` (m, rad) and rates `xi_dot` (m/s, rad/s), `6 + n` each.
    pub fn initial(mut self, xi: &[f64], xi_dot: &[f64]) -> RobotRun {
        self.initial = (xi.to_vec(), xi_dot.to_vec());
        self
    }

    /// Effects of real flights (rotor lag, wind, noise, delay, jitter, seed), sized by the
    /// robot: noise lists of `6 + n` entries.
    pub fn effects(mut self, effects: RobotEffects) -> RobotRun {
        self.effects = effects;
        self
    }

    /// The effects.
    pub fn effects_config(&self) -> &RobotEffects {
        &self.effects
    }

    /// The plant's model (without the payload).
    pub fn plant(&self) -> &RobotModel {
        &self.plant
    }

    /// The reference trajectory.
    pub fn trajectory(&self) -> &dyn RobotTrajectory {
        self.reference.as_ref()
    }

    /// Controller period `T_s` (s).
    pub fn control_period(&self) -> f64 {
        self.period
    }

    /// The integrator's settings.
    pub fn integrator_kind(&self) -> IntegratorKind {
        self.integrator
    }

    /// Duration (s).
    pub fn run_duration(&self) -> f64 {
        self.duration
    }

    /// The payload event, if any.
    pub fn payload_at(&self) -> Option<Payload> {
        self.payload
    }

    /// The divergence checks.
    pub fn divergence_limits(&self) -> DivergenceLimits {
        self.limits
    }

    /// The initial `(xi, xi_dot)`.
    pub fn initial_state(&self) -> (&[f64], &[f64]) {
        (&self.initial.0, &self.initial.1)
    }

    /// The number of control periods, `duration / T_s` rounded.
    pub fn periods(&self) -> usize {
        (self.duration / self.period).round() as usize
    }

    /// The same run cut at `duration` (s): a payload event after the new end is dropped.
    pub fn truncated(mut self, duration: f64) -> RobotRun {
        self.duration = duration;
        if self.payload.is_some_and(|p| p.time > duration) {
            self.payload = None;
        }
        // As [P]'s runs: impulses that start at or after the new end are dropped.
        self.effects.wind.retain(|w| match w {
            crate::effects::WindConfig::Impulse { time, .. } => *time < duration,
            _ => true,
        });
        self
    }

    /// Checks what the loop relies on: the timing rules of [`check_timing`], a finite payload
    /// of non-negative mass, a finite initial state of `6 + n` entries, a reference of
    /// `6 + n` coordinates, and the rules of the effects ([`RobotEffects::validate`], at
    /// `effects.*`). The first broken rule is the error.
    pub fn check(&self) -> Result<(), InvalidRun> {
        let d = self.plant.dof();
        let mut e = FieldErrors::new();
        check_timing(
            &mut e,
            &TimingNames::RUN,
            self.period,
            self.integrator,
            self.duration,
        );
        if let Some(p) = self.payload {
            e.finite_number("payload.time", p.time, "s");
            e.non_negative("payload.mass", p.mass, "kg");
        }
        for (field, v) in [
            ("initial.xi", &self.initial.0),
            ("initial.xi_dot", &self.initial.1),
        ] {
            if v.len() != d {
                e.push(field, v.len(), format!("must have 6 + n = {d} entries"));
            } else {
                e.finite(field, v);
            }
        }
        if self.reference.dof() != d {
            e.push(
                "reference",
                format!("{} coordinates", self.reference.dof()),
                format!("must have the robot's 6 + n = {d} coordinates"),
            );
        }
        e.nested(
            "effects",
            self.effects.validate(d, self.period, self.duration),
        );
        match e.into_vec().into_iter().next() {
            Some(first) => Err(first.into()),
            None => Ok(()),
        }
    }

    /// Runs `controller` from the initial state (after [`RobotRun::check`]).
    pub fn simulate(
        &self,
        controller: &mut dyn RobotController,
    ) -> Result<RobotRunResult, InvalidRun> {
        let mut sim = self.start()?;
        while sim.step(controller) {}
        Ok(sim.finish())
    }

    /// A stepper at `t = 0` (after [`RobotRun::check`]), for loops that drive the controller
    /// themselves.
    pub fn start(&self) -> Result<RobotSimulation, InvalidRun> {
        self.check()?;
        Ok(RobotSimulation::new(self))
    }
}

/// What a controller sees at a control instant `t_k = k T_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotObservation {
    /// The control instant (s).
    pub t: f64,
    /// The coordinates `xi` (m, rad).
    pub xi: DofVector,
    /// Their rates `xi_dot` (m/s, rad/s).
    pub xi_dot: DofVector,
    /// The reference at `t`.
    pub reference: RobotReference,
}

/// The outcome of a run of a robot.
#[derive(Debug, Clone)]
pub struct RobotRunResult {
    /// How it ended.
    pub status: RunStatus,
    /// The trace up to the end (or up to the divergence).
    pub trace: RobotTrace,
    /// Integrator steps taken.
    pub steps: u64,
    /// Evaluations of the plant's forward dynamics by the integrator.
    pub evaluations: u64,
}

/// A closed-loop run of a robot in progress, advanced one control period at a time: read
/// [`RobotSimulation::observation`], compute a [`RobotControlOutput`],
/// [`RobotSimulation::apply`] it. [`RobotRun::simulate`] is this loop with a
/// [`RobotController`].
pub struct RobotSimulation {
    /// The plant's model, and the one with the payload from its instant (s) on: shared, so
    /// that a lockstep loop can hold them with the lanes' numbers packed from them
    /// ([`SharedRobotModelX4`]); never changed once the run starts.
    plant: Arc<RobotModel>,
    with_payload: Option<(f64, Arc<RobotModel>)>,
    reference: Arc<dyn RobotTrajectory>,
    period: f64,
    n: usize,
    k: usize,
    limits: DivergenceLimits,
    pub(crate) integ: Integrator,
    trace: RobotTrace,
    pub(crate) x: RobotState,
    status: RunStatus,
    pub(crate) finished: bool,
    pub(crate) observation: RobotObservation,
    /// Thrust limits `(min, max)` per rotor (N).
    thrust_limits: [(f64, f64); MAX_ROTORS],
    /// Effort per joint (N m or N; infinite where unlimited).
    effort: [f64; MAX_JOINTS],
    effects: RobotEffects,
    rng: ChaCha8Rng,
    disturbances: Disturbances,
    /// The input in force before the new command.
    held: Option<RobotInput>,
    /// The command of the period before (with `delay`).
    delayed: Option<RobotInput>,
    /// The rotors' thrusts reached, with a lag (N).
    rotors: Option<[f64; MAX_ROTORS]>,
    /// The ends of the period's segments.
    cuts: Vec<f64>,
    /// The period's segments `(ta, tb, input)` (s, s), planned before they are integrated.
    pub(crate) segments: Vec<(f64, f64, RobotInput)>,
    /// The lanes' numbers of the last lockstep group this run led (see
    /// `crate::robot_lockstep`), kept while its lanes' models stay the same.
    pub(crate) lanes: Option<Box<SharedRobotModelX4>>,
    /// The stages of the lockstep sets this run leads (`crate::robot_lockstep`), kept from
    /// one period to the next.
    pub(crate) stages: Option<Box<crate::robot_lockstep::StageRoom>>,
}

impl RobotSimulation {
    fn new(run: &RobotRun) -> RobotSimulation {
        let n = run.periods();
        let d = run.plant.dof();
        let desc = run.plant.description();
        let mut thrust_limits = [(0.0, 0.0); MAX_ROTORS];
        for (l, r) in thrust_limits.iter_mut().zip(&desc.rotors) {
            *l = (r.thrust_min, r.thrust_max);
        }
        let mut effort = [f64::INFINITY; MAX_JOINTS];
        for (e, j) in effort.iter_mut().zip(&desc.joints) {
            *e = j.effort.unwrap_or(f64::INFINITY);
        }
        let mut x = RobotState::zeros();
        x.as_mut_slice()[..d].copy_from_slice(&run.initial.0);
        x.as_mut_slice()[d..2 * d].copy_from_slice(&run.initial.1);
        let trace =
            RobotTrace::with_capacity(channel_names(&run.plant), run.plant.n_rotors(), n + 1);
        // [P]'s order: the generator of the seed, the gusts of the whole run drawn first.
        let mut rng = ChaCha8Rng::seed_from_u64(run.effects.seed);
        let disturbances = Disturbances::new(&run.effects.wind, run.period, n, &mut rng);
        let cuts = Vec::with_capacity(3 + disturbances.breakpoints().count());
        let segments = Vec::with_capacity(cuts.capacity());
        let mut sim = RobotSimulation {
            with_payload: run
                .payload
                .map(|p| (p.time, Arc::new(run.plant.with_payload(p.mass)))),
            plant: Arc::new(run.plant.clone()),
            reference: Arc::clone(&run.reference),
            period: run.period,
            n,
            k: 0,
            limits: run.limits,
            integ: Integrator::new(run.integrator),
            trace,
            x,
            status: RunStatus::Completed,
            finished: false,
            observation: RobotObservation {
                t: 0.0,
                xi: DofVector::zeros(d),
                xi_dot: DofVector::zeros(d),
                reference: run.reference.sample(0.0),
            },
            thrust_limits,
            effort,
            effects: run.effects.clone(),
            rng,
            disturbances,
            held: None,
            delayed: None,
            rotors: None,
            cuts,
            segments,
            lanes: None,
            stages: None,
        };
        let r = sim.observation.reference;
        sim.observe(r);
        sim
    }

    fn dof(&self) -> usize {
        self.plant.dof()
    }

    /// The state now as `(xi, xi_dot)`.
    fn split(&self) -> (&[f64], &[f64]) {
        let d = self.dof();
        let s = self.x.as_slice();
        (&s[..d], &s[d..2 * d])
    }

    /// Measures the state at the current instant (through the noise, if any) against the
    /// reference `r` sampled there.
    fn observe(&mut self, reference: RobotReference) {
        let (xi, xi_dot) = self.split();
        let (mut xi, mut xi_dot) = (DofVector::from_slice(xi), DofVector::from_slice(xi_dot));
        if let Some(noise) = &self.effects.noise {
            noise.corrupt(xi.as_mut_slice(), xi_dot.as_mut_slice(), &mut self.rng);
        }
        self.observation = RobotObservation {
            t: self.time(),
            xi,
            xi_dot,
            reference,
        };
    }

    /// The current control instant `t_k` (s).
    pub fn time(&self) -> f64 {
        self.k as f64 * self.period
    }

    /// The control period `T_s` (s).
    pub fn period(&self) -> f64 {
        self.period
    }

    /// What the controller sees now.
    pub fn observation(&self) -> &RobotObservation {
        &self.observation
    }

    /// The true plant state `[xi; xi_dot]` now (packed, see [`RobotState`]).
    pub fn state(&self) -> RobotState {
        self.x
    }

    /// The true plant state now as `(xi, xi_dot)` (m, rad; m/s, rad/s), borrowed: what
    /// [`RobotSimulation::state`] holds, without a copy.
    pub fn coordinates(&self) -> (&[f64], &[f64]) {
        self.split()
    }

    /// The plant's model in force now (with the payload once attached).
    pub fn model(&self) -> &RobotModel {
        self.model_at(self.time())
    }

    /// The plant's model in force at the control instant `t` (s): with the payload from its
    /// instant on (a trace's row of time `t` was recorded under it).
    pub fn model_at(&self, t: f64) -> &RobotModel {
        match &self.with_payload {
            Some((tp, m)) if t >= *tp => m,
            _ => &self.plant,
        }
    }

    /// Whether the run has ended (completed or diverged).
    pub fn is_finished(&self) -> bool {
        self.finished
    }

    /// How the run stands: `Completed` until a check fails.
    pub fn status(&self) -> RunStatus {
        self.status
    }

    /// The trace so far.
    pub fn trace(&self) -> &RobotTrace {
        &self.trace
    }

    /// Asks `controller` for its output at the current instant and applies it; returns
    /// whether the run goes on.
    pub fn step(&mut self, controller: &mut dyn RobotController) -> bool {
        if self.finished {
            return false;
        }
        let o = self.observation;
        let out = controller.update(o.t, &o.xi, &o.xi_dot, &o.reference);
        self.apply(&out)
    }

    /// The command as the plant holds it: thrusts clamped to the rotors' limits, torques to
    /// the joints' efforts; and whether any was clamped.
    ///
    /// # Panics
    /// If the command is not of this robot's sizes (a controller of another robot).
    fn hold(&self, command: &RobotCommand) -> (RobotInput, bool) {
        let (m, n, d) = (self.plant.n_rotors(), self.plant.n_joints(), self.dof());
        match command {
            RobotCommand::Actuators(a) => {
                assert!(
                    a.thrusts().len() == m && a.torques().len() == n,
                    "a command of {} thrusts and {} torques for a robot of {m} rotors and {n} \
                     joints",
                    a.thrusts().len(),
                    a.torques().len()
                );
                let mut thrusts = [0.0; MAX_ROTORS];
                let mut torques = [0.0; MAX_JOINTS];
                let mut clamped = false;
                for (i, &u) in a.thrusts().iter().enumerate() {
                    let (lo, hi) = self.thrust_limits[i];
                    thrusts[i] = u.clamp(lo, hi);
                    clamped |= thrusts[i] != u;
                }
                for (j, &tau) in a.torques().iter().enumerate() {
                    let e = self.effort[j];
                    torques[j] = tau.clamp(-e, e);
                    clamped |= torques[j] != tau;
                }
                (RobotInput::Actuators { thrusts, torques }, clamped)
            }
            RobotCommand::Generalized(u) => {
                assert_eq!(
                    u.len(),
                    d,
                    "a generalized force of {} entries for {d} coordinates",
                    u.len()
                );
                let mut f = [0.0; MAX_DOF];
                f[..d].copy_from_slice(u);
                (RobotInput::Generalized(f), false)
            }
        }
    }

    /// Records `out` at the current instant and, unless this was the last instant, holds its
    /// command while the plant is integrated to the next one, then checks the new state.
    /// Returns whether the run goes on (false once it has completed or diverged; further
    /// calls then do nothing).
    ///
    /// # Panics
    /// If `out` is not of this robot's sizes.
    pub fn apply(&mut self, out: &RobotControlOutput) -> bool {
        if !self.record(out) {
            return false;
        }
        let advanced = self.advance_planned();
        self.conclude(advanced)
    }

    /// The first half of [`RobotSimulation::apply`]: records `out` at the current instant
    /// and, unless the run has ended (or ends at this last instant), plans the period under
    /// its command ([`RobotSimulation::plan`]). Returns whether the period is to be
    /// integrated (its segments in `self.segments`, then [`RobotSimulation::conclude`]).
    pub(crate) fn record(&mut self, out: &RobotControlOutput) -> bool {
        if self.finished {
            return false;
        }
        let (held, clamped) = self.hold(&out.command);
        let payload_now = self.model().payload_mass();
        let t = self.observation.t;
        let d = self.dof();
        let s = self.x.as_slice();
        self.trace.push(
            t,
            (&s[..d], &s[d..2 * d]),
            out,
            out.saturated || clamped,
            payload_now,
        );
        if self.k == self.n {
            self.finished = true;
            return false;
        }
        self.plan(held);
        true
    }

    /// The second half of [`RobotSimulation::apply`], once the period's segments are
    /// integrated (`advanced`): the next instant, its checks and observation, or the
    /// divergence met on the way. Returns whether the run goes on.
    pub(crate) fn conclude(&mut self, advanced: Result<(), (f64, Divergence)>) -> bool {
        match advanced {
            Ok(()) => {
                self.k += 1;
                let r = self.reference.sample(self.time());
                if let Some(why) = self.check_state(&r) {
                    self.status = RunStatus::Diverged {
                        t: self.time(),
                        why,
                    };
                    self.finished = true;
                    return false;
                }
                self.observe(r);
                true
            }
            Err((t, why)) => {
                self.status = RunStatus::Diverged { t, why };
                self.finished = true;
                false
            }
        }
    }

    /// Plans holding `command` over `[t_k, t_k+1]` (with the effects: from the period after,
    /// or from its jittered switch): the period's segments `(ta, tb, input)` in
    /// `self.segments`, in order. The inputs do not depend on the state, so the plan is
    /// made before any segment is integrated (a lag's thrusts and the input in force carried
    /// from one segment to the next as the integration would).
    fn plan(&mut self, command: RobotInput) {
        let (command, switch) = self.plan_period(command);
        self.segments.clear();
        let mut ta = self.time();
        for i in 0..self.cuts.len() {
            let tb = self.cuts[i];
            if tb <= ta {
                continue;
            }
            let input = match self.held {
                Some(h) if ta < switch => h,
                _ => match self.effects.rotor_lag {
                    Some(tau) => command.lagged(self.rotors, ta, tau),
                    None => command,
                },
            };
            self.segments.push((ta, tb, input));
            if let RobotInput::Lagged { .. } = input {
                self.rotors = input.thrusts_at(tb);
            }
            self.held = Some(input.continued(tb));
            ta = tb;
        }
    }

    /// Integrates the planned segments one by one; the first divergence ends the period.
    pub(crate) fn advance_planned(&mut self) -> Result<(), (f64, Divergence)> {
        for i in 0..self.segments.len() {
            let (ta, tb, input) = self.segments[i];
            self.segment(&input, ta, tb)?;
        }
        Ok(())
    }

    /// \[P\]'s plan of a period: the command in force over it (the one of the period before
    /// with `delay`) and the instant it takes over (`t_k`, or later with jitter); leaves the
    /// segments' ends inside `(t_k, t_k+1]` in `self.cuts`, in order (at the switch, the
    /// payload's attachment, the impulses' edges).
    fn plan_period(&mut self, command: RobotInput) -> (RobotInput, f64) {
        let t = self.time();
        let t1 = (self.k + 1) as f64 * self.period;
        let command = if self.effects.delay {
            self.delayed.replace(command).unwrap_or(command)
        } else {
            command
        };
        let switch = period_cuts(
            &mut self.cuts,
            &mut self.rng,
            (self.effects.jitter, self.held.is_some()),
            (t, t1),
            self.with_payload.as_ref().map(|(tp, _)| *tp),
            self.disturbances.breakpoints(),
        );
        (command, switch)
    }

    /// The plant of the segment `[ta, tb]` (s) under `input`: one [`RobotPlant`] for the
    /// segment, or, where the thrusts lag or the wind varies within it, a [`SegmentPlant`].
    pub(crate) fn segment_ode(&self, input: &RobotInput, ta: f64, tb: f64) -> SegmentOde<'_> {
        let model: &RobotModel = self.segment_model(ta);
        let (m, n, d) = (model.n_rotors(), model.n_joints(), model.dof());
        let d_ = &self.disturbances;
        let force = d_.held_force(self.k, 0.5 * (ta + tb));
        let varying = d_.has_varying().then_some(d_);
        let constant = |u: &[f64]| {
            let mut ext = [0.0; MAX_DOF];
            ext[..d].copy_from_slice(u);
            if !d_.is_empty() {
                (0..3).for_each(|i| ext[i] += force[i]);
            }
            ext
        };
        match input {
            RobotInput::Actuators { thrusts, torques } if varying.is_none() => {
                let mut plant = RobotPlant::new(model, &thrusts[..m], &torques[..n]);
                if !d_.is_empty() {
                    plant = plant.with_external(&constant(&[0.0; MAX_DOF][..d])[..d]);
                }
                SegmentOde::Held(plant)
            }
            RobotInput::Generalized(f) if varying.is_none() => SegmentOde::Held(
                RobotPlant::new(model, &[0.0; MAX_ROTORS][..m], &[0.0; MAX_JOINTS][..n])
                    .with_external(&constant(&f[..d])[..d]),
            ),
            _ => SegmentOde::Varying(SegmentPlant {
                model,
                input: *input,
                force,
                varying,
                singular: Cell::new(false),
            }),
        }
    }

    /// The model of a segment that starts at `ta` (s): the one with the payload from its
    /// instant on. [`RobotSimulation::segment_ode`]'s model is this very one.
    pub(crate) fn segment_model(&self, ta: f64) -> &Arc<RobotModel> {
        match &self.with_payload {
            Some((tp, m)) if ta >= *tp => m,
            _ => &self.plant,
        }
    }

    /// Integrates the segment `[ta, tb]` (s) under `input` ([`RobotSimulation::segment_ode`]).
    pub(crate) fn segment(
        &mut self,
        input: &RobotInput,
        ta: f64,
        tb: f64,
    ) -> Result<(), (f64, Divergence)> {
        let mut integ = self.integ;
        let ode = self.segment_ode(input, ta, tb);
        let advanced = ode.advance(&mut integ, ta, &self.x, tb);
        let singular = ode.met_singular();
        self.integ = integ;
        self.end_segment(advanced, singular)
    }

    /// The state after a segment integrated to `advanced` (`singular`: whether an evaluation
    /// met a singular mass matrix), or the divergence that ended it.
    pub(crate) fn end_segment(
        &mut self,
        advanced: Result<RobotState, IntegrationError>,
        singular: bool,
    ) -> Result<(), (f64, Divergence)> {
        match advanced {
            Ok(x) => {
                self.x = x;
                Ok(())
            }
            Err(e) => Err(match e {
                _ if singular => (e.time(), Divergence::SingularMassMatrix),
                IntegrationError::NonFinite { t } => (t, Divergence::NonFinite),
                IntegrationError::StepUnderflow { t, .. } => (t, Divergence::StepUnderflow),
            }),
        }
    }

    /// The divergence checks at the new instant, against the reference `r` there.
    fn check_state(&self, r: &RobotReference) -> Option<Divergence> {
        let (xi, xi_dot) = self.split();
        let pos_err =
            ((xi[0] - r.xi[0]).powi(2) + (xi[1] - r.xi[1]).powi(2) + (xi[2] - r.xi[2]).powi(2))
                .sqrt();
        let tilt = xi[3].abs().max(xi[4].abs());
        if !xi.iter().chain(xi_dot).all(|v| v.is_finite()) {
            Some(Divergence::NonFinite)
        } else if tilt > self.limits.max_attitude {
            Some(Divergence::Attitude { angle: tilt })
        } else if pos_err > self.limits.max_position_error {
            Some(Divergence::PositionError { error: pos_err })
        } else {
            None
        }
    }

    /// The run's outcome: its status, the trace so far and the integrator's step and
    /// evaluation counts.
    pub fn finish(self) -> RobotRunResult {
        RobotRunResult {
            status: self.status,
            trace: self.trace,
            steps: self.integ.steps(),
            evaluations: self.integ.evaluations(),
        }
    }
}
