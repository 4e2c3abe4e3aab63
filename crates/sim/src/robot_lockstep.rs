//! Runs of robots flown four at a time in lockstep ([`RobotRun::simulate_lockstep`]): the
//! robot counterpart of \[P\]'s [`crate::Run::simulate_lockstep`].
//!
//! Each run keeps its own controller, effects, events, generator and trace, and is advanced
//! period by period as [`RobotSimulation::apply`] advances it. Within a period, the runs
//! whose segments are the same instants and whose integrator is the same RK4 step fly
//! together: each RK4 stage evaluates their forward dynamics once, four states at a time,
//! through [`RobotModelX4`] (each lane bit for bit its model's), and every other operation
//! is [`advance_robot`](crate::robot_plant::advance_robot)'s, entry by entry, in its order. A run whose period differs (a
//! jittered switch, an impulse edge or a payload only it has, another step, Dormand-Prince,
//! another structure) or that is alone is advanced by itself, as today. Either way, each
//! run's trace, status and counts are those of [`RobotRun::simulate`], bit for bit.

use crate::campaign::LOCKSTEP;
use crate::integrate::{IntegrationError, IntegratorKind};
use crate::robot_effects::{InstantInputs, SegmentOde};
use crate::robot_plant::{RobotPlant, RobotState, ROBOT_STATE_CAPACITY};
use crate::robot_run::{RobotRun, RobotRunResult, RobotSimulation};
use crate::run::{Divergence, InvalidRun};
use std::borrow::Borrow;
use std::sync::Arc;
use uam_control::{computed_torque, PendingStep, RobotControlOutput, RobotController};
use uam_model::robot::{
    AppliedX4, DofVector, RobotInverseX4, RobotModel, RobotModelX4, SharedRobotModelX4, MAX_JOINTS,
};
use uam_model::F64x4;

/// How a period of a run ended: the next instant reached, or the divergence met.
type Advanced = Result<(), (f64, Divergence)>;

impl RobotRun {
    /// Runs each `(run, controller)` of `jobs` as [`RobotRun::simulate`] does and gives the
    /// same results, bit for bit; the jobs go in groups of four consecutive ones whose
    /// plants advance together where they can (see the module's doc). A run that ends
    /// (completes or diverges) leaves its group. Each period is the group's controllers'
    /// outputs applied by [`RobotSimulation::apply_lockstep`]. (Unlike `simulate`'s loop,
    /// this one allocates: small vectors per control period, of the group's runs.)
    pub fn simulate_lockstep(
        jobs: &mut [(&RobotRun, &mut dyn RobotController)],
    ) -> Vec<Result<RobotRunResult, InvalidRun>> {
        let mut results = Vec::with_capacity(jobs.len());
        for group in jobs.chunks_mut(LOCKSTEP) {
            let mut sims: Vec<Result<RobotSimulation, InvalidRun>> =
                group.iter().map(|(run, _)| run.start()).collect();
            let mut inverse = None;
            // Each run's step, reused from period to period (filled in place).
            let mut steps = [PendingStep::default(); LOCKSTEP];
            loop {
                let mut kinds = [Step::Idle; LOCKSTEP];
                for (k, (sim, (_, controller))) in sims.iter().zip(group.iter_mut()).enumerate() {
                    let Ok(sim) = sim else { continue };
                    if sim.finished {
                        continue;
                    }
                    let o = &sim.observation;
                    let (xi, xi_dot, r) = (&o.xi, &o.xi_dot, &o.reference);
                    // Each variant written in place (no output moved through a temporary).
                    if controller.begin_step(o.t, xi, xi_dot, r, &mut steps[k]) {
                        kinds[k] = Step::Begun;
                    } else {
                        kinds[k] = Step::Done(controller.update(o.t, xi, xi_dot, r));
                    }
                }
                computed_torques(&sims, group, &kinds, &mut steps, &mut inverse);
                // The outputs lent, not copied, to the period's application.
                let mut period: Vec<(&mut RobotSimulation, &RobotControlOutput)> =
                    Vec::with_capacity(LOCKSTEP);
                for ((sim, kind), step) in sims.iter_mut().zip(&kinds).zip(&steps) {
                    let Ok(sim) = sim else { continue };
                    match kind {
                        Step::Idle => {}
                        Step::Begun => period.push((sim, step.output())),
                        Step::Done(out) => period.push((sim, out)),
                    }
                }
                if period.is_empty() {
                    break;
                }
                RobotSimulation::apply_lockstep(&mut period);
            }
            results.extend(sims.into_iter().map(|s| s.map(RobotSimulation::finish)));
        }
        results
    }
}

/// A control step of a lockstep group's run: none (the run is over), begun
/// ([`RobotController::begin_step`]: its computed torque wanted) or done.
/// (The output held inline: four of them on the stack per period, no allocation.)
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy)]
enum Step {
    Idle,
    Begun,
    Done(RobotControlOutput),
}

/// Finishes the begun steps of the group's runs (`kinds[k]`, `steps[k]` run `k`'s): their
/// computed torques, two to four of them together in lanes ([`RobotInverseX4`], packed in
/// `held` once for the group's controllers' models and again only when one changes; lane
/// `l` bit for bit `l`'s own inverse dynamics, the lanes past the begun ones padding with
/// the last one), a step alone (or models of different trees) by its model's own; then
/// each controller's [`RobotController::finish_step`]. Each run's output is what its
/// controller's `update` gives, bit for bit.
fn computed_torques(
    sims: &[Result<RobotSimulation, InvalidRun>],
    group: &mut [(&RobotRun, &mut dyn RobotController)],
    kinds: &[Step; LOCKSTEP],
    steps: &mut [PendingStep; LOCKSTEP],
    held: &mut Option<RobotInverseX4>,
) {
    let mut idx = [0usize; LOCKSTEP];
    let mut m = 0;
    for (k, kind) in kinds.iter().enumerate() {
        if matches!(kind, Step::Begun) {
            idx[m] = k;
            m += 1;
        }
    }
    if m == 0 {
        return;
    }
    let observation = |k: usize| match &sims[k] {
        Ok(sim) => &sim.observation,
        Err(_) => unreachable!("a begun step is of a started run"),
    };
    const SPLIT: &str = "a controller that begins its steps has a model";
    let mut u: [Option<DofVector>; LOCKSTEP] = [None; LOCKSTEP];
    if m >= 2 {
        let lane = |l: usize| idx[l.min(m - 1)];
        let models: [&Arc<RobotModel>; 4] =
            std::array::from_fn(|l| group[lane(l)].1.split_model().expect(SPLIT));
        if !held.as_ref().is_some_and(|h| h.is_of(models.map(|m| &**m))) {
            *held = RobotInverseX4::new(models.map(Arc::clone)).ok();
        }
        if let Some(x4) = held.as_ref() {
            let res = x4.inverse_dynamics(
                std::array::from_fn(|l| &observation(lane(l)).xi[..]),
                std::array::from_fn(|l| &observation(lane(l)).xi_dot[..]),
                std::array::from_fn(|l| &steps[lane(l)].accelerations()[..]),
            );
            for l in 0..m {
                u[idx[l]] = Some(res[l]);
            }
        }
    }
    for &k in &idx[..m] {
        let o = observation(k);
        let controller = &mut *group[k].1;
        let step = &mut steps[k];
        let u = match u[k] {
            Some(u) => u,
            None => {
                let model = controller.split_model().expect(SPLIT);
                computed_torque(model, &o.xi, &o.xi_dot, step.accelerations())
            }
        };
        controller.finish_step(&o.xi, step, &u);
    }
}

impl RobotSimulation {
    /// Applies each `(simulation, output)` of `jobs` as [`RobotSimulation::apply`] does, one
    /// after the other, and gives the same results bit for bit; returns, per job, what
    /// `apply` returns (whether the run goes on). The jobs go in groups of four consecutive
    /// ones, each group's period as [`RobotRun::simulate_lockstep`] flies it: every output
    /// recorded, the periods of the simulations that go on advanced together where they
    /// share them (their forward dynamics in SIMD lanes, see the module's doc), then each
    /// concluded. The means of stepping many simulations whose commands come from elsewhere
    /// (a vector environment's actions) at a campaign's speed; \[P\]'s counterpart is
    /// [`crate::Simulation::apply_lockstep`]. (It allocates: one small vector per call.)
    ///
    /// The outputs may be owned or lent (`O` a [`RobotControlOutput`] or a reference to one).
    ///
    /// # Panics
    /// As [`RobotSimulation::apply`], if an output is not of its simulation's robot.
    pub fn apply_lockstep<O: Borrow<RobotControlOutput>>(
        jobs: &mut [(&mut RobotSimulation, O)],
    ) -> Vec<bool> {
        let mut goes_on = vec![false; jobs.len()];
        let mut live: Vec<&mut RobotSimulation> = Vec::with_capacity(LOCKSTEP);
        for (group, flags) in jobs.chunks_mut(LOCKSTEP).zip(goes_on.chunks_mut(LOCKSTEP)) {
            // Which job of the group each live simulation is.
            let mut which = [0usize; LOCKSTEP];
            for (j, (sim, out)) in group.iter_mut().enumerate() {
                if sim.record((*out).borrow()) {
                    which[live.len()] = j;
                    live.push(&mut **sim);
                }
            }
            if live.is_empty() {
                continue;
            }
            let advanced = advance_group(&mut live);
            for (l, (sim, a)) in live.drain(..).zip(advanced).enumerate() {
                flags[which[l]] = sim.conclude(a);
            }
        }
        goes_on
    }
}

/// The RK4 step of a run's integrator (s), if that is its integrator.
fn rk4_step(sim: &RobotSimulation) -> Option<f64> {
    match sim.integ.kind() {
        IntegratorKind::Rk4 { step } => Some(step),
        _ => None,
    }
}

/// Whether the planned periods of `a` and `b` can fly together: the same RK4 step, the same
/// number of coordinates and the same segments' instants.
fn shares(a: &RobotSimulation, b: &RobotSimulation) -> bool {
    let (Some(sa), Some(sb)) = (rk4_step(a), rk4_step(b)) else {
        return false;
    };
    sa == sb
        && a.model().dof() == b.model().dof()
        && a.segments.len() == b.segments.len()
        && a.segments
            .iter()
            .zip(&b.segments)
            .all(|(x, y)| x.0 == y.0 && x.1 == y.1)
}

/// Integrates the planned periods of the runs `sims` (at most four, see
/// [`RobotSimulation::record`]): each set of runs that [`shares`] its period flies together
/// ([`fly_together`]), a run alone by itself. Per run, what
/// [`RobotSimulation::apply`]'s integration gives.
fn advance_group(sims: &mut [&mut RobotSimulation]) -> [Advanced; 4] {
    let n = sims.len().min(LOCKSTEP);
    let mut out = [Ok(()); 4];
    let mut placed = [false; 4];
    for j in 0..n {
        if placed[j] {
            continue;
        }
        let mut lanes = [0usize; 4];
        let mut m = 0;
        for k in j..n {
            if !placed[k] && (k == j || shares(sims[j], sims[k])) {
                lanes[m] = k;
                m += 1;
                placed[k] = true;
            }
        }
        if m >= 2 {
            fly_together(sims, &lanes[..m], &mut out);
        } else {
            out[j] = sims[j].advance_planned();
        }
    }
    out
}

/// The planned periods of the runs `sims[lanes]` (two to four, which [`shares`] a period),
/// segment by segment together ([`lockstep_segment`]); a run that diverges leaves the
/// others; a segment's lanes of models that do not share a structure go one by one.
fn fly_together(sims: &mut [&mut RobotSimulation], lanes: &[usize], out: &mut [Advanced; 4]) {
    let Some(step) = rk4_step(sims[lanes[0]]) else {
        return;
    };
    let mut ends = [RobotState::zeros(); 4];
    let mut room = sims[lanes[0]]
        .stages
        .take()
        .unwrap_or_else(|| Box::new([F64x4::default(); STAGE_ROOM]));
    for s in 0..sims[lanes[0]].segments.len() {
        let mut idx = [0usize; 4];
        let mut m = 0;
        for &j in lanes {
            if out[j].is_ok() {
                idx[m] = j;
                m += 1;
            }
        }
        let outcome = match m {
            0 => break,
            1 => None,
            _ => {
                refresh_lanes(sims, &idx[..m], s);
                let pick = |l: usize| &*sims[idx[l.min(m - 1)]];
                pick(0).lanes.as_deref().map(|shared| {
                    // Each lane's plant built in place (an array of four calls rather than
                    // `std::array::from_fn`, which moves each plant through temporaries).
                    let ode = |l: usize| {
                        let (ta, tb, input) = &pick(l).segments[s];
                        pick(l).segment_ode(input, *ta, *tb)
                    };
                    let odes: [SegmentOde<'_>; 4] = [ode(0), ode(1), ode(2), ode(3)];
                    let starts: [&RobotState; 4] = std::array::from_fn(|l| &pick(l).x);
                    let (ta, tb, _) = pick(0).segments[s];
                    let x4 = shared.view();
                    let (res, steps) = lockstep_segment_with(
                        &x4,
                        &odes,
                        m,
                        starts,
                        (ta, tb),
                        step,
                        (&mut ends, &mut room),
                    );
                    (res, steps, odes.each_ref().map(SegmentOde::met_singular))
                })
            }
        };
        match outcome {
            Some((res, steps, singular)) => {
                for l in 0..m {
                    let sim = &mut *sims[idx[l]];
                    sim.integ.count_rk4_steps(steps[l]);
                    out[idx[l]] = sim.end_segment(res[l].map(|()| ends[l]), singular[l]);
                }
            }
            None => {
                for &j in &idx[..m] {
                    let (ta, tb, input) = sims[j].segments[s];
                    out[j] = sims[j].segment(&input, ta, tb);
                }
            }
        }
    }
    sims[lanes[0]].stages = Some(room);
}

/// Leaves in `sims[idx[0]].lanes` the lanes' numbers of the models of segment `s` of the
/// runs `sims[idx]` (lane `l` run `idx[l]`'s, the lanes past them padding with the last
/// one's, as [`fly_together`] fills them): the ones there if they are of these very models
/// ([`SharedRobotModelX4::is_of`]), else packed again; `None` if the models do not share a
/// structure. **Choice:** kept on the group's first live run, so that a group packs its
/// models once and again only when a lane's model changes (a payload attached, a run that
/// leaves the group and moves the padding), and a loop that calls [`advance_group`] on its
/// own runs needs no state of its own.
fn refresh_lanes(sims: &mut [&mut RobotSimulation], idx: &[usize], s: usize) {
    let m = idx.len();
    let fresh = {
        let model = |l: usize| {
            let sim = &*sims[idx[l.min(m - 1)]];
            sim.segment_model(sim.segments[s].0)
        };
        let models: [&Arc<RobotModel>; 4] = std::array::from_fn(model);
        let held = &sims[idx[0]].lanes;
        if held.as_ref().is_some_and(|h| h.is_of(models.map(|m| &**m))) {
            return;
        }
        SharedRobotModelX4::new(models.map(Arc::clone))
            .ok()
            .map(Box::new)
    };
    sims[idx[0]].lanes = fresh;
}

/// Per lane of [`lockstep_segment`]: what [`advance_robot`](crate::robot_plant::advance_robot) returns, and the RK4 steps
/// taken.
#[cfg(test)]
pub(crate) type LaneOutcome = ([Result<RobotState, IntegrationError>; 4], [u64; 4]);

/// Per lane of [`lockstep_segment_with`]: whether [`advance_robot`](crate::robot_plant::advance_robot) reaches the end
/// (its state then written out) or its error, and the RK4 steps taken.
pub(crate) type LaneEnds = ([Result<(), IntegrationError>; 4], [u64; 4]);

/// RK4 of step `step` (s) over `[t0, t1]` (s) of the segments' plants `odes` from the
/// states `starts`, the first `m` lanes (two to four) live and the others padding (their
/// results dropped): per live lane what [`advance_robot`](crate::robot_plant::advance_robot) gives for it alone, bit for bit
/// (the same steps, a shortened last one, a non-finite state an error at the instant it is
/// reached and that lane stopped there while the others go on), and its steps; the
/// evaluations' singular mass matrices recorded on `odes` as their own evaluations record
/// them. `None` if the models do not share a structure ([`RobotModelX4::new`]).
#[cfg(test)]
pub(crate) fn lockstep_segment(
    odes: &[SegmentOde<'_>; 4],
    m: usize,
    starts: &[RobotState; 4],
    span: (f64, f64),
    step: f64,
) -> Option<LaneOutcome> {
    let x4 = RobotModelX4::new(odes.each_ref().map(SegmentOde::model)).ok()?;
    let mut ends = [RobotState::zeros(); 4];
    let mut room = [F64x4::default(); STAGE_ROOM];
    let (res, steps) = lockstep_segment_with(
        &x4,
        odes,
        m,
        starts.each_ref(),
        span,
        step,
        (&mut ends, &mut room),
    );
    Some((std::array::from_fn(|l| res[l].map(|()| ends[l])), steps))
}

/// [`lockstep_segment`] with the lanes' models already side by side in `x4`, the states
/// reached written in `ends` (a lane's entry where it reaches the end; the others left as
/// they were).
///
/// # Panics
/// Unless lane `l` of `x4` is, for every `l`, the model of `odes[l]` itself (the same
/// allocation): numbers packed from other models are never used.
pub(crate) fn lockstep_segment_with(
    x4: &RobotModelX4<'_>,
    odes: &[SegmentOde<'_>; 4],
    m: usize,
    starts: [&RobotState; 4],
    (t0, t1): (f64, f64),
    step: f64,
    (ends, room): (&mut [RobotState; 4], &mut StageRoom),
) -> LaneEnds {
    for (l, ode) in odes.iter().enumerate() {
        assert!(
            std::ptr::eq(x4.model(l), ode.model()),
            "lane {l}: lanes' numbers of another model than the segment's"
        );
    }
    let mut active = [false; 4];
    active[..m.min(4)].fill(true);
    let varies = odes.iter().any(|o| matches!(o, SegmentOde::Varying(_)));
    let lanes = Lanes {
        x4,
        odes,
        active,
        src: [0, 1, 2, 3],
        varies,
        held: None,
    };
    macro_rules! by_dof {
        ($($d:literal)*) => {
            match odes[0].model().dof() {
                $($d => lanes.advance::<{ 2 * $d }>(starts, (t0, t1), step, (ends, room)),)*
                d => unreachable!("{d} coordinates: 6 + at most {MAX_JOINTS} joints"),
            }
        };
    }
    by_dof!(6 7 8 9 10 11 12 13 14 15 16 17 18)
}

/// The lanes of a lockstep segment: the plants' models side by side, the plants, which
/// lanes are live, and the lane each one reads its state and inputs from (its own while it
/// is live, the first live one's once it has stopped or for padding).
struct Lanes<'o, 'a> {
    x4: &'o RobotModelX4<'o>,
    odes: &'o [SegmentOde<'a>; 4],
    active: [bool; 4],
    src: [usize; 4],
    /// Whether some lane's inputs change within the segment (its plant taken per instant).
    varies: bool,
    /// Unless some lane [`varies`](Lanes::varies), the lanes' inputs held over the segment
    /// (lane `l` its [`Lanes::src`]'s plant's), packed once rather than per evaluation.
    held: Option<AppliedX4<'o>>,
}

/// Four lanes' states of `S` entries, entry by entry across the lanes (`x[i].0[l]` entry
/// `i` of lane `l`): the layout of [`RobotModelX4::forward_dynamics_packed_into`].
///
/// **Choice:** the lockstep loop keeps its states so from a segment's start to its end (the
/// states moved in and out once per segment), so that the forward dynamics in lanes reads
/// and writes them as they are and the stages' combinations are an entry of the four lanes
/// per operation.
type Packed<const S: usize> = [F64x4; S];

/// The storage of one RK4 step of four lanes of `S` entries: the states of the second,
/// third and fourth stages, and each stage's forward dynamics (in the second halves of
/// `rate`; the first halves of a stage's derivative, the rates `xi_dot`, are the second
/// halves of the state it was evaluated at); borrowed from a [`StageRoom`].
struct StagesX4<'r, const S: usize> {
    state: [&'r mut Packed<S>; 3],
    rate: [&'r mut Packed<S>; 4],
    /// Per lane, the inputs of the instant of a plant that varies (written at each
    /// evaluation, [`Lanes::eval`]).
    inputs: [InstantInputs; 4],
}

/// The number of entries of a [`StageRoom`]: seven arrays of up to
/// [`ROBOT_STATE_CAPACITY`] entries of four lanes.
const STAGE_ROOM: usize = 7 * ROBOT_STATE_CAPACITY;

/// The entries of the [`StagesX4`] of any robot. **Choice:** kept on the run that leads a
/// lockstep set (as its lanes' numbers are), so that a period's integration does not zero
/// its stages first: every entry of a stage is written before it is read.
pub(crate) type StageRoom = [F64x4; STAGE_ROOM];

impl<'r, const S: usize> StagesX4<'r, S> {
    /// The stages of `S` entries per lane in `room`.
    fn of(room: &'r mut StageRoom) -> StagesX4<'r, S> {
        let (arrays, _) = room.as_chunks_mut::<S>();
        let [s2, s3, s4, k1, k2, k3, k4, ..] = arrays else {
            unreachable!("room for 7 arrays of 4 lanes of at most 2 MAX_DOF entries")
        };
        StagesX4 {
            state: [s2, s3, s4],
            rate: [k1, k2, k3, k4],
            inputs: [InstantInputs::ZERO; 4],
        }
    }
}

/// A stage's state, entry by entry over the four lanes (`rk4_packed`'s): `next = x + k a`,
/// `k` the derivative at the state `at` (the first halves of `k` the second halves of
/// `at`, its second halves those of `rate`), on the model's copy for AVX2 where the CPU has
/// it ([`uam_model::robot_rk4_stage_x4`]: the same operations, the same bits).
#[inline(always)]
fn stage<const S: usize>(
    next: &mut Packed<S>,
    x: &Packed<S>,
    at: &Packed<S>,
    rate: &Packed<S>,
    a: f64,
) {
    uam_model::robot_rk4_stage_x4(next, x, at, rate, a);
}

/// The step's end, entry by entry over the four lanes (`rk4_packed`'s):
/// `x += (((k1 + k2 2) + k3 2) + k4) sixth`, its running sum of the stages taken in
/// `rk4_packed`'s order at the end (the same operations), `k1` the derivative at `x`
/// and `k2, k3, k4` at `states` (see [`stage`]: `rate` their forward dynamics); on the
/// model's copy for AVX2 where the CPU has it
/// ([`uam_model::robot_rk4_finish_x4`]). Per lane, whether its new state is finite
/// (`rk4_packed`'s test: the sum of `0 x_i` is zero exactly when every entry is finite).
#[inline(always)]
fn finish_step<const S: usize>(
    x: &mut Packed<S>,
    states: [&Packed<S>; 3],
    rate: [&Packed<S>; 4],
    sixth: f64,
) -> [bool; 4] {
    uam_model::robot_rk4_finish_x4(x, states, rate, sixth)
}

impl Lanes<'_, '_> {
    /// Points the lanes that are not live at the first live one: their entries of `x` are
    /// that lane's from now on (so that they evolve as it does, on the same inputs, and
    /// never meet numbers of their own that a live lane would not), and the held inputs are
    /// packed again.
    fn repoint<const S: usize>(&mut self, x: &mut Packed<S>) {
        let first = self.active.iter().position(|&a| a).unwrap_or(0);
        self.src = std::array::from_fn(|l| if self.active[l] { l } else { first });
        for e in x.iter_mut() {
            *e = F64x4(self.src.map(|j| e.0[j]));
        }
        if !self.varies {
            let held = self.src.map(|j| self.odes[j].plant(None).held());
            self.held = Some(self.x4.applied(
                held.map(|h| h.1),
                held.map(|h| h.2),
                held.map(|h| h.3),
            ));
        }
    }

    /// The loop of `advance_packed` (in `crate::robot_plant`) over the lanes of `S` packed
    /// entries, each lane's steps counted while it is live.
    fn advance<const S: usize>(
        mut self,
        starts: [&RobotState; 4],
        (t0, t1): (f64, f64),
        step: f64,
        (ends, room): (&mut [RobotState; 4], &mut StageRoom),
    ) -> LaneEnds {
        let starts = starts.map(|s| &s.as_slice()[..S]);
        let mut x: Packed<S> = std::array::from_fn(|i| F64x4(starts.map(|s| s[i])));
        self.repoint(&mut x);
        let mut st = StagesX4::<S>::of(room);
        let started = self.active;
        let mut results: [Result<(), IntegrationError>; 4] = [Ok(()); 4];
        let mut steps = [0u64; 4];
        let mut t = t0;
        while t1 - t > 1e-9 * step && self.active.contains(&true) {
            let h = if t1 - t < step * (1.0 + 1e-9) {
                t1 - t
            } else {
                step
            };
            let before = self.active;
            let finite = self.rk4::<S>(t, &mut x, h, &mut st);
            t = if t1 - (t + h) <= 1e-9 * step {
                t1
            } else {
                t + h
            };
            for l in 0..4 {
                if self.active[l] {
                    steps[l] += 1;
                    if !finite[l] {
                        self.active[l] = false;
                        results[l] = Err(IntegrationError::NonFinite { t });
                    }
                }
            }
            if self.active != before {
                self.repoint(&mut x);
            }
        }
        for l in 0..4 {
            if started[l] && results[l].is_ok() {
                let end = ends[l].as_mut_slice();
                for (e, v) in end[..S].iter_mut().zip(&x) {
                    *e = v.0[l];
                }
                end[S..].fill(0.0);
            }
        }
        (results, steps)
    }

    /// One classic RK4 step of size `h` (s) from `(t, x)` on every lane, `x` replaced by
    /// the new states: entry by entry the operations of `rk4_packed` (in
    /// `crate::robot_plant`) in its order. Per lane, whether its new state is finite.
    ///
    /// **Choice:** the stages' combinations run over the four lanes, the lanes that are not
    /// live too (their entries are never read again: such a lane evaluates its
    /// [`Lanes::src`]'s state, and its end is not written out), as straight-line vector
    /// code without a branch per lane; each stage's derivative is kept, and the running sum
    /// `((k1 + 2 k2) + 2 k3) + k4` taken once at the end, in its order.
    #[inline]
    fn rk4<const S: usize>(
        &self,
        t: f64,
        x: &mut Packed<S>,
        h: f64,
        st: &mut StagesX4<'_, S>,
    ) -> [bool; 4] {
        let half = 0.5 * h;
        let [s2, s3, s4] = &mut st.state;
        let [k1, k2, k3, k4] = &mut st.rate;
        let inputs = &mut st.inputs;
        self.eval(t, x, k1, inputs);
        stage(s2, x, x, k1, half);
        self.eval(t + 0.5 * h, s2, k2, inputs);
        stage(s3, x, s2, k2, half);
        self.eval(t + 0.5 * h, s3, k3, inputs);
        stage(s4, x, s3, k3, h);
        self.eval(t + h, s4, k4, inputs);
        finish_step(x, [s2, s3, s4], [k1, k2, k3, k4], h / 6.0)
    }

    /// The forward dynamics `f(t, x)` of every lane into the second halves of `out`
    /// (`S = 2 d` entries each; the first halves, the rates `xi_dot`
    /// that [`RobotPlant`]'s `derivative_of` copies there, are left alone: the stages'
    /// combinations read them from `x` itself), the four lanes evaluated together
    /// ([`RobotModelX4`]), NaN (and a singular mass matrix recorded) in a live lane where
    /// it failed. A lane that is not live evaluates the inputs of its [`Lanes::src`] (its
    /// entries of `x` are that lane's, [`Lanes::repoint`]).
    #[inline(always)]
    fn eval<const S: usize>(
        &self,
        t: f64,
        x: &Packed<S>,
        out: &mut Packed<S>,
        inputs: &mut [InstantInputs; 4],
    ) {
        if let Some(held) = &self.held {
            let res = self.eval_with(held, x, out);
            for l in 0..4 {
                if res[l].is_err() && self.active[l] {
                    let plant = self.odes[l].plant(None);
                    self.failed(l, plant, x, out);
                }
            }
            return;
        }
        // The inputs of the instant of each live lane whose plant varies, written in place
        // (no plant built and moved per lane and evaluation).
        for l in 0..4 {
            if let (true, SegmentOde::Varying(p)) = (self.active[l], &self.odes[l]) {
                p.inputs_into(t, &mut inputs[l]);
            }
        }
        let held = |l: usize| {
            let j = self.src[l];
            match &self.odes[j] {
                SegmentOde::Held(p) => p.held(),
                SegmentOde::Varying(p) => inputs[j].held(p.model),
            }
        };
        let held = [held(0), held(1), held(2), held(3)];
        let applied = self
            .x4
            .applied(held.map(|h| h.1), held.map(|h| h.2), held.map(|h| h.3));
        let res = self.eval_with(&applied, x, out);
        for l in 0..4 {
            if res[l].is_err() && self.active[l] {
                // The lane's plant of the instant (the same inputs), to record the failure
                // as its own evaluation does.
                let at = self.odes[l].varying_at(t);
                let plant = self.odes[l].plant(at.as_ref());
                self.failed(l, plant, x, out);
            }
        }
    }

    /// What lane `l`'s plant records of an evaluation at its entries of `x` that failed,
    /// and its NaN accelerations in its entries of the second half of `out`.
    #[cold]
    fn failed<const S: usize>(
        &self,
        l: usize,
        plant: &RobotPlant<'_>,
        x: &Packed<S>,
        out: &mut Packed<S>,
    ) {
        let d = S / 2;
        let lane: [f64; S] = std::array::from_fn(|i| x[i].0[l]);
        let mut acc = [0.0; S];
        self.odes[l].failed_at(plant, &lane, &mut acc[..d]);
        for (o, a) in out[d..].iter_mut().zip(&acc[..d]) {
            o.0[l] = *a;
        }
    }

    /// The forward dynamics of [`Lanes::eval`] under the inputs `applied`, the result per
    /// lane.
    #[inline(always)]
    fn eval_with<const S: usize>(
        &self,
        applied: &AppliedX4<'_>,
        x: &Packed<S>,
        out: &mut Packed<S>,
    ) -> [Result<(), uam_model::SingularMassMatrix>; 4] {
        let d = S / 2;
        let (xi, xi_dot) = x.split_at(d);
        self.x4
            .forward_dynamics_packed_into(xi, xi_dot, applied, &mut out[d..])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::Integrator;
    use crate::robot_effects::{RobotInput, SegmentPlant};
    use crate::robot_plant::tests as plant;
    use std::cell::Cell;
    use uam_model::robot::{RobotModel, MAX_DOF, MAX_ROTORS};

    /// The input of a plant of `model`: its hover-like thrusts, behind a lag of time
    /// constant `tau` (s) from 0.8 of them where given. A negative `tau` makes the thrusts
    /// grow as `e^(t / |tau|)`: the state overflows (a non-finite state) near
    /// `t = 709.8 |tau|`.
    fn input(model: &RobotModel, tau: Option<f64>) -> RobotInput {
        let mut thrusts = [0.0; MAX_ROTORS];
        let m = model.n_rotors();
        thrusts[..m].copy_from_slice(&plant::thrusts(model));
        let held = RobotInput::Actuators {
            thrusts,
            torques: [0.01; MAX_JOINTS],
        };
        match tau {
            Some(tau) => held.lagged(Some(thrusts.map(|u| 0.8 * u)), 0.0, tau),
            None => held,
        }
    }

    /// The segment's plant of `model` under `input` (held, or lagged: taken per evaluation),
    /// a constant force on the base where `force`.
    fn ode(model: &RobotModel, input: RobotInput, force: [f64; 3]) -> SegmentOde<'_> {
        match input {
            RobotInput::Actuators { thrusts, torques } => {
                let (m, n, d) = (model.n_rotors(), model.n_joints(), model.dof());
                let mut ext = [0.0; MAX_DOF];
                ext[..3].copy_from_slice(&force);
                SegmentOde::Held(
                    RobotPlant::new(model, &thrusts[..m], &torques[..n]).with_external(&ext[..d]),
                )
            }
            _ => SegmentOde::Varying(SegmentPlant {
                model,
                input,
                force,
                varying: None,
                singular: Cell::new(false),
            }),
        }
    }

    /// Lane by lane, [`lockstep_segment`] of the first `m` of four lanes (models of one
    /// structure, their masses unlike; held and lagged inputs; the `nan` lanes started on a
    /// NaN entry) against [`advance_robot`] of each lane alone: the same states to the bit,
    /// the same errors at the same instants, the same steps and singular flags.
    fn check(extra: usize, lanes: [(Option<f64>, bool); 4], m: usize, span: (f64, f64)) {
        let base = plant::chain(extra);
        let models: Vec<RobotModel> = (0..4).map(|l| base.with_payload(0.05 * l as f64)).collect();
        let d = base.dof();
        let inputs: Vec<RobotInput> = (0..4).map(|l| input(&models[l], lanes[l].0)).collect();
        let force = |l: usize| [0.1 * l as f64, -0.05, 0.02];
        let starts: [RobotState; 4] = std::array::from_fn(|l| {
            let mut x = plant::moving_state(d);
            x[l] += 0.01 * l as f64;
            if lanes[l].1 {
                x[d + 1] = f64::NAN;
            }
            x
        });
        let odes: [SegmentOde<'_>; 4] =
            std::array::from_fn(|l| ode(&models[l], inputs[l], force(l)));
        let (res, steps) = lockstep_segment(&odes, m, &starts, span, 1e-3).expect("one structure");
        let kind = IntegratorKind::Rk4 { step: 1e-3 };
        let mut ended = Vec::new();
        for l in 0..m {
            let alone = ode(&models[l], inputs[l], force(l));
            let mut integ = Integrator::new(kind);
            let a = alone.advance(&mut integ, span.0, &starts[l], span.1);
            assert_eq!(res[l], a, "extra {extra}, lane {l}");
            assert_eq!(steps[l], integ.steps(), "lane {l}");
            assert_eq!(odes[l].met_singular(), alone.met_singular(), "lane {l}");
            if let Ok(x) = a {
                assert_ne!(x, starts[l], "lane {l} moved");
            }
            ended.push(a.err());
        }
        // The lanes end where they should: those built to fail do, at different instants.
        for l in 0..m {
            let fails = lanes[l].1 || lanes[l].0.is_some_and(|tau| tau < 0.0);
            assert_eq!(ended[l].is_some(), fails, "lane {l}: {:?}", ended[l]);
        }
    }

    #[test]
    fn the_lockstep_segment_is_each_lane_alone_to_the_bit() {
        let held = (None, false);
        let lag = (Some(0.02), false);
        for extra in [0, 3] {
            // Four held lanes over whole steps and over a segment ending in a shortened step.
            check(extra, [held; 4], 4, (0.0, 0.01));
            check(extra, [held, lag, held, lag], 4, (0.25, 0.2603));
            // Two and three live lanes (the others padding).
            check(extra, [lag, held, held, held], 2, (0.0, 0.0105));
            check(extra, [held, lag, lag, held], 3, (0.1, 0.11));
        }
    }

    #[test]
    fn lanes_that_end_at_different_instants_leave_the_others_as_they_were() {
        let held = (None, false);
        // A lane with a NaN entry (ends at the first step), two whose thrusts overflow near
        // 0.142 s and 0.355 s, and one that goes to the end.
        let lanes = [
            (None, true),
            (Some(-2e-4), false),
            held,
            (Some(-5e-4), false),
        ];
        check(0, lanes, 4, (0.0, 0.5));
        check(
            2,
            [held, (Some(-2e-4), false), (None, true), held],
            3,
            (0.0, 0.2),
        );
        // The instants differ: the NaN lane at the first step, the others later, one after
        // the other, while the fourth goes on to the end.
        let base = plant::chain(0);
        let taus = [None, Some(-2e-4), None, Some(-5e-4)];
        let inputs = taus.map(|tau| input(&base, tau));
        let odes: [SegmentOde<'_>; 4] = std::array::from_fn(|l| ode(&base, inputs[l], [0.0; 3]));
        let mut starts = [plant::moving_state(base.dof()); 4];
        starts[0][3] = f64::NAN;
        let (res, steps) = lockstep_segment(&odes, 4, &starts, (0.0, 0.5), 1e-3).expect("one");
        let at = |l: usize| match res[l] {
            Err(IntegrationError::NonFinite { t }) => t,
            other => panic!("lane {l}: {other:?}"),
        };
        assert_eq!(at(0), 1e-3);
        assert!(at(0) < at(1) && at(1) < at(3) && at(3) < 0.5, "{res:?}");
        assert!(res[2].is_ok());
        assert_eq!(
            steps,
            [
                1,
                (at(1) * 1e3).round() as u64,
                500,
                (at(3) * 1e3).round() as u64
            ]
        );
    }

    #[test]
    fn models_of_two_structures_do_not_fly_together() {
        let (a, b) = (plant::chain(0), plant::chain(1));
        let odes: [SegmentOde<'_>; 4] = std::array::from_fn(|l| {
            let m = if l == 1 { &b } else { &a };
            ode(m, input(m, None), [0.0; 3])
        });
        let starts = [plant::moving_state(b.dof()); 4];
        assert!(lockstep_segment(&odes, 2, &starts, (0.0, 0.01), 1e-3).is_none());
    }
}
