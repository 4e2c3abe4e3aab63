//! The laws on any robot's `6 + n` coordinates: one [`Law`] on [`MAX_DOF`] channels (the
//! robot's first `6 + n`), the nominal [`RobotModel`] and the robot's actuation.
//!
//! For every law, `U = M(xi) v + h(xi, xi_dot)` with `h = C(xi, xi_dot) xi_dot + G(xi) +
//! D q_dot` (the bias, gravity and joint damping of the nominal model, so that the nominal
//! forward dynamics gives `xi_ddot = v`): the general form of \[P\] eq. (9)'s
//! `U = C xi_dot + G + B v`. The actuation takes it from there:
//! - [`RobotActuation::Generalized`]: `U` applied as it is ([`RobotCommand::Generalized`]).
//! - [`RobotActuation::Rotors`]: rotor thrusts and joint torques ([`RobotCommand::Actuators`])
//!   by the layout's class ([`RotorAllocator`]): a fully actuated layout (rank 6) realizes
//!   the body wrench of `U` directly, every channel tracking its own reference (a horizontal
//!   force without tilting; the attitude follows its reference, level by default); a layout
//!   with parallel thrust axes (rank 4) runs \[P\]'s cascade generalized to `m` rotors: x and
//!   y set the thrust direction, whose roll and pitch set-points go through the command
//!   filters of [`TiltCascade`]. Thrusts come from the prioritized bounded allocation
//!   ([`RotorAllocator::allocate`]), joint torques from `U` within their efforts.

use crate::allocation::{body_torque, body_torque_sc, TiltCascade};
use crate::gains::SuperTwistingGains;
use crate::law::Law;
use crate::robot::{
    channel_names, Actuators, PendingStep, RobotCommand, RobotControlOutput, RobotController,
    RobotReference,
};
use crate::rotor_allocation::{LayoutError, LayoutKind, RotorAllocator};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use std::sync::Arc;
use uam_model::kinematics::rotation_zyx;
use uam_model::robot::{BaseTrig, DofVector, RobotModel, MAX_DOF, MAX_JOINTS, MAX_ROTORS};

/// The least-squares map from a body wrench to thrusts and the actuator limits of a robot:
/// what the `generalized` actuation reports as the actuators `U` would need.
#[derive(Debug, Clone, PartialEq)]
pub struct ActuatorMap {
    /// The pseudo-inverse of the `6 x m` rotor wrench map (N per N, per N m).
    pinv: SMatrix<f64, MAX_ROTORS, 6>,
    m: usize,
    n: usize,
    /// Thrust limits per rotor (N).
    thrust_min: [f64; MAX_ROTORS],
    thrust_max: [f64; MAX_ROTORS],
    /// Largest joint torque magnitude per joint (N m or N; infinite when unlimited).
    effort: [f64; MAX_JOINTS],
}

impl ActuatorMap {
    /// The map of `model`'s rotors and joints.
    pub fn new(model: &RobotModel) -> ActuatorMap {
        let d = model.description();
        let (mut thrust_min, mut thrust_max) = ([0.0; MAX_ROTORS], [0.0; MAX_ROTORS]);
        for (k, r) in d.rotors.iter().enumerate() {
            (thrust_min[k], thrust_max[k]) = (r.thrust_min, r.thrust_max);
        }
        let mut effort = [f64::INFINITY; MAX_JOINTS];
        for (j, jt) in d.joints.iter().enumerate() {
            effort[j] = jt.effort.unwrap_or(f64::INFINITY);
        }
        ActuatorMap {
            pinv: crate::rotor_allocation::wrench_map_pseudo_inverse(model.rotor_wrench_map()),
            m: model.n_rotors(),
            n: model.n_joints(),
            thrust_min,
            thrust_max,
            effort,
        }
    }

    /// The thrusts and joint torques that give the generalized force `u` at `xi`, the
    /// thrusts in the least-squares sense (the body wrench `[R^T U_t; Q^-T U_r]` through the
    /// pseudo-inverse of the wrench map), unsaturated; and whether any lies outside its limits.
    pub fn needed(&self, xi: &[f64], u: &[f64]) -> (Actuators, bool) {
        let r = rotation_zyx(xi[3], xi[4], xi[5]);
        let f_b = r.tr_mul(&Vector3::new(u[0], u[1], u[2]));
        let tau_b = body_torque(xi[3], xi[4], &Vector3::new(u[3], u[4], u[5]));
        let w = SVector::<f64, 6>::new(f_b.x, f_b.y, f_b.z, tau_b.x, tau_b.y, tau_b.z);
        let thrusts = self.pinv * w;
        let mut out = Actuators::zeros(self.m, self.n);
        let mut outside = false;
        for (k, t) in out.thrusts_mut().iter_mut().enumerate() {
            *t = thrusts[k];
            outside |= !(*t >= self.thrust_min[k] && *t <= self.thrust_max[k]);
        }
        for (j, t) in out.torques_mut().iter_mut().enumerate() {
            *t = u[6 + j];
            outside |= !(t.abs() <= self.effort[j]);
        }
        (out, outside)
    }
}

/// How a robot controller's generalized force reaches the plant.
#[derive(Debug, Clone, PartialEq)]
pub enum RobotActuation {
    /// The idealized mode: the `6 + n` vector `U` applied as it is; every channel tracks its
    /// reference (roll and pitch included: the loop gives a level attitude by default).
    /// The reported actuators are those `U` would need ([`ActuatorMap::needed`]).
    Generalized(Box<ActuatorMap>),
    /// The physical mode: rotor thrusts within their limits and joint torques within their
    /// efforts, by the layout's class ([`RotorActuation`]).
    Rotors(Box<RotorActuation>),
}

/// The class of a robot's rotor layout ([`RotorAllocator::for_robot`]), or why it cannot
/// be allocated (a rank other than 6 or 4 with parallel axes).
pub fn layout_kind(model: &RobotModel) -> Result<LayoutKind, LayoutError> {
    RotorAllocator::for_robot(model, model.description()).map(|a| a.kind())
}

/// Whether the robot must keep a level attitude in the `rotors` actuation: its thrust axes
/// are parallel (under-actuated), so roll and pitch serve the horizontal position and a
/// reference that asks to hold a roll or pitch cannot be followed. `false` for a fully
/// actuated layout; the layout's error for one that cannot be allocated.
pub fn requires_level_attitude(model: &RobotModel) -> Result<bool, LayoutError> {
    layout_kind(model).map(|k| matches!(k, LayoutKind::Parallel { .. }))
}

/// The `rotors` actuation of a robot: its allocator, joint efforts, and for parallel thrust
/// axes the tilt cascade and the limits of the collective thrust.
#[derive(Debug, Clone, PartialEq)]
pub struct RotorActuation {
    allocator: RotorAllocator,
    /// Largest joint torque magnitude per joint (N m or N; infinite when unlimited).
    effort: [f64; MAX_JOINTS],
    cascade: TiltCascade,
    /// Parallel axes: the lowest and highest collective thrust `T` (N).
    collective: (f64, f64),
}

/// Why the `rotors` actuation cannot be built for a robot.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RotorActuationError {
    /// The layout cannot be allocated (its rank).
    #[error("{0}")]
    Layout(#[from] LayoutError),
    /// Parallel thrust axes that are not `+z` of the base frame.
    #[error(
        "the rotors' common thrust axis is ({:.4}, {:.4}, {:.4}) in the base frame: the tilt \
         cascade of parallel axes needs them along +z (0, 0, 1)",
        .0[0], .0[1], .0[2]
    )]
    AxisNotUp([f64; 3]),
}

impl RotorActuation {
    /// The actuation of `model`'s rotors, with the tilt cascade's command filters
    /// `omega_n` (rad/s) and tilt limit (rad) for parallel axes, every `period` (s).
    ///
    /// **Choice:** parallel thrust axes must be `+z` of the base (every such layout of a
    /// multirotor): with another common axis the level attitude would not hover.
    pub fn new(
        model: &RobotModel,
        omega_n: f64,
        tilt_limit: f64,
        period: f64,
    ) -> Result<RotorActuation, RotorActuationError> {
        let allocator = RotorAllocator::for_robot(model, model.description())?;
        let mut collective = (0.0, 0.0);
        if let LayoutKind::Parallel { axis } = allocator.kind() {
            if (axis - Vector3::z()).norm() > 1e-9 {
                return Err(RotorActuationError::AxisNotUp([axis.x, axis.y, axis.z]));
            }
            for (col, r) in model
                .rotor_wrench_map()
                .iter()
                .zip(&model.description().rotors)
            {
                let c = axis.dot(&Vector3::new(col[0], col[1], col[2]));
                let (a, b) = (c * r.thrust_min, c * r.thrust_max);
                collective.0 += a.min(b);
                collective.1 += a.max(b);
            }
        }
        let mut effort = [f64::INFINITY; MAX_JOINTS];
        for (j, jt) in model.description().joints.iter().enumerate() {
            effort[j] = jt.effort.unwrap_or(f64::INFINITY);
        }
        Ok(RotorActuation {
            allocator,
            effort,
            cascade: TiltCascade::new(omega_n, tilt_limit, period),
            collective,
        })
    }

    /// The layout's class.
    pub fn kind(&self) -> LayoutKind {
        self.allocator.kind()
    }

    /// The allocator.
    pub fn allocator(&self) -> &RotorAllocator {
        &self.allocator
    }

    /// Joint torques `u[6..]` held to the efforts; whether any was held.
    fn joint_torques(&self, u: &[f64], out: &mut Actuators) -> bool {
        let mut held = false;
        for (j, t) in out.torques_mut().iter_mut().enumerate() {
            let lim = self.effort[j];
            let c = u[6 + j].clamp(-lim, lim);
            let c = if c.is_nan() { 0.0 } else { c };
            held |= c != u[6 + j];
            *t = c;
        }
        held
    }
}

/// A law with its nominal robot model and actuation: what
/// [`crate::build_robot_controller`] returns.
#[derive(Debug, Clone)]
pub struct RobotModelController<L: Law<MAX_DOF>> {
    name: String,
    /// Shared, so that a lockstep loop can hold it packed with others
    /// ([`RobotController::split_model`]); never changed.
    model: Arc<RobotModel>,
    names: Vec<String>,
    law: L,
    actuation: RobotActuation,
}

impl<L: Law<MAX_DOF>> RobotModelController<L> {
    /// A controller named `name` running `law` on the nominal `model`'s `6 + n` channels
    /// through `actuation`.
    pub fn new(
        name: &str,
        model: RobotModel,
        law: L,
        actuation: RobotActuation,
    ) -> RobotModelController<L> {
        RobotModelController {
            name: name.to_string(),
            names: channel_names(&model),
            model: Arc::new(model),
            law,
            actuation,
        }
    }

    /// The law.
    pub fn law(&self) -> &L {
        &self.law
    }

    /// The nominal model.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The channel names (in the order of the coordinates).
    pub fn channel_names(&self) -> &[String] {
        &self.names
    }

    /// The actuation.
    pub fn actuation(&self) -> &RobotActuation {
        &self.actuation
    }
}

/// `law` on every channel `0..d` against `r` but roll and pitch when `skip_tilt` (their
/// references come from the tilt cascade): the commanded accelerations into `v`, the errors
/// and sliding variables into `out`'s (whose entries of the skipped channels stay as they
/// were: zero).
fn run_law<L: Law<MAX_DOF>>(
    law: &mut L,
    d: usize,
    (xi, xi_dot): (&DofVector, &DofVector),
    r: &RobotReference,
    skip_tilt: bool,
    v: &mut DofVector,
    out: &mut RobotControlOutput,
) {
    let (xi, xi_dot) = (&xi[..d], &xi_dot[..d]);
    let (r_xi, r_xi_dot, r_xi_ddot) = (&r.xi[..d], &r.xi_dot[..d], &r.xi_ddot[..d]);
    let (v, s, e) = (&mut v[..d], &mut out.sliding[..d], &mut out.error[..d]);
    for i in 0..d {
        let ei = xi[i] - r_xi[i];
        e[i] = ei;
        if skip_tilt && (i == 3 || i == 4) {
            continue;
        }
        let c = law.channel(i, ei, xi_dot[i] - r_xi_dot[i], r_xi_ddot[i]);
        v[i] = c.v;
        s[i] = c.s;
    }
}

/// `U = M v + C xi_dot + G + D q_dot` of the nominal `model` at the measured state, by its
/// inverse dynamics ([`RobotModel::inverse_dynamics`]: one Newton-Euler pass, the sum of the
/// four terms to rounding).
pub fn computed_torque(model: &RobotModel, xi: &[f64], xi_dot: &[f64], v: &[f64]) -> DofVector {
    model.inverse_dynamics(xi, xi_dot, v)
}

/// The body wrench `[R^T U_t; Q^-T U_r]` (N, N m; in B) whose generalized force is the base
/// part of `u`, at the attitude of sines and cosines `trig` with rotation `r = R_WB`.
fn body_wrench(r: &Matrix3<f64>, trig: &BaseTrig, u: &[f64]) -> [f64; 6] {
    let f = r.tr_mul(&Vector3::new(u[0], u[1], u[2]));
    let t = body_torque_sc(trig.phi, trig.theta, &Vector3::new(u[3], u[4], u[5]));
    [f.x, f.y, f.z, t.x, t.y, t.z]
}

/// The thrusts of `desired` (the layout's outputs) and the joint torques of `u` into `out`'s
/// actuators and command, the generalized force they apply at the attitude of `trig` into
/// `out`'s; whether any limit was hit. `out.actuators` has the robot's counts.
fn realize(
    model: &RobotModel,
    rotors: &RotorActuation,
    trig: &BaseTrig,
    (desired, u): (&[f64], &[f64]),
    out: &mut RobotControlOutput,
) -> bool {
    let alloc = rotors.allocator.allocate(desired);
    let actuators = &mut out.actuators;
    actuators.thrusts_mut().copy_from_slice(alloc.thrusts());
    let held = rotors.joint_torques(u, actuators);
    out.generalized_force =
        model.generalized_forces_at(trig, actuators.thrusts(), actuators.torques());
    out.command = RobotCommand::Actuators(*actuators);
    alloc.saturated || held
}

/// The fully actuated `rotors` step: the body wrench of `U` through the allocator, into
/// `out`; whether any limit was hit. The sines and cosines of the attitude are computed
/// once for the body wrench and the generalized force.
fn full_step(
    model: &RobotModel,
    rotors: &RotorActuation,
    xi: &[f64],
    u: &[f64],
    out: &mut RobotControlOutput,
) -> bool {
    let trig = BaseTrig::of(xi);
    let w = body_wrench(&trig.rotation(), &trig, u);
    realize(model, rotors, &trig, (&w, u), out)
}

/// The parallel-axes `rotors` step, \[P\]'s cascade generalized to any robot (`control.md`):
/// 1. the channels with direct references (all but roll and pitch) gave `v` ([`run_law`]);
/// 2. `F = h_t + M_t v` (N, in W), with the roll and pitch entries of `v` taken as zero
///    (they are computed later in this one, from the set-points of `F`);
/// 3. `T = F . R_WB e_z`, held to the collective limits, and the set-points `phi_d`,
///    `theta_d` that point `e_z` along `F` for `psi_d`, within the tilt limit;
/// 4. roll and pitch track the filtered set-points ([`TiltCascade::track`]);
/// 5. consistent realization: `a_t = (R_WB e_z T - h_t - M_tr v_r) / m`,
///    `U_r = h_r + M_rt a_t + M_rr v_r` (`M_tt = m I`, `m` the total mass);
/// 6. `[T, Q^-T U_r[phi, theta, psi]]` through the allocator, joint torques `U_r[q]`.
///
/// **Choice (deviation from \[P\]'s cascade):** \[P\]'s step 2 adds `M_t,tilt` times the
/// previous step's roll and pitch accelerations. That closes a loop through one period:
/// the tilt set-point moves by about `(M_t,tilt / m) v_tilt / g`, and the tracked filter's
/// acceleration by `omega_n^2` times the set-point, a gain of `omega_n^2 c / g` per period
/// with `c = M_t,tilt / m` (m) the offset of the centre of mass below the base's origin
/// (the hanging arm). Above 1 the loop alternates in sign every period and grows: with the
/// 20 rad/s filter, `c > 2.45 cm`; `robots/quad-arm3.toml` has 8.5 cm (gain 3.5),
/// `robots/hex-arm5-parallel.toml` 6.9 cm (2.8), \[P\]'s robot 1.07 cm (0.44). Without the
/// term the set-point is that of the translational demand alone; step 5 still realizes
/// the roll and pitch accelerations consistently, and at rest nothing changes. On \[P\]'s
/// robot the two cascades agree from reset and differ afterwards by that term.
///
/// **Choice:** the terms of steps 2 and 5 come from three passes of the nominal model's
/// inverse dynamics ([`RobotModel::inverse_dynamics`], linear in the accelerations:
/// `h + M a`): `F` at `v` with roll and pitch zero, `h_t + M_tr v_r` at `[0; v_r]`, and
/// `U_r` at `[a_t; v_r]`; the same as forming `M`, `C xi_dot`, `G` and `D q_dot` apart, to
/// rounding, at a fraction of the cost.
#[allow(clippy::too_many_arguments)]
fn cascade_step<L: Law<MAX_DOF>>(
    law: &mut L,
    model: &RobotModel,
    rotors: &mut RotorActuation,
    xi: &DofVector,
    xi_dot: &DofVector,
    reference: &RobotReference,
    v: &mut DofVector,
    out: &mut RobotControlOutput,
) -> bool {
    // The set-point's force leaves out the roll and pitch accelerations (see above):
    // `F = h_t + M_t v` is the translational part of the inverse dynamics at that `v`.
    [v[3], v[4]] = [0.0, 0.0];
    let id = |a: &DofVector| model.inverse_dynamics(xi, xi_dot, a);
    let f = id(v);
    let force = Vector3::new(f[0], f[1], f[2]);
    let trig = BaseTrig::of(xi);
    let r = trig.rotation();
    let e_z = r.column(2).into_owned();
    let thrust_raw = force.dot(&e_z);
    let (t_min, t_max) = rotors.collective;
    let thrust = thrust_raw.clamp(t_min, t_max);
    let thrust = if thrust.is_nan() { t_min } else { thrust };
    let (phi_sp, theta_sp) = rotors.cascade.setpoint(&force, reference.xi[5]);
    rotors.cascade.start(xi[3], xi[4]);
    for (k, (ch, sp)) in [(3, phi_sp), (4, theta_sp)].into_iter().enumerate() {
        let t = rotors.cascade.track(law, k, ch, sp, (xi[ch], xi_dot[ch]));
        out.reference[ch] = t.reference;
        out.error[ch] = t.error;
        v[ch] = t.command.v;
        out.sliding[ch] = t.command.s;
    }
    // a_t from the thrust the rotors give: `h_t + M_tr v_r` is the translational part of
    // the inverse dynamics with no translational acceleration (`M_tt = m I`).
    let mut a = *v;
    a[..3].fill(0.0);
    let rest = id(&a);
    let total = model.total_mass();
    for i in 0..3 {
        a[i] = (e_z[i] * thrust - rest[i]) / total;
    }
    // U_r = h_r + M_rt a_t + M_rr v_r: the rest of the inverse dynamics at `[a_t; v_r]`.
    let mut u = id(&a);
    u[..3].fill(0.0);
    let tau = body_torque_sc(trig.phi, trig.theta, &Vector3::new(u[3], u[4], u[5]));
    let held = realize(
        model,
        rotors,
        &trig,
        (&[thrust, tau.x, tau.y, tau.z], &u),
        out,
    );
    held | (thrust != thrust_raw)
}

/// Panics unless every vector has `d` entries (a programming error of the loop).
fn check_lengths(d: usize, xi: &DofVector, xi_dot: &DofVector, r: &RobotReference) {
    for (what, len) in [
        ("xi", xi.len()),
        ("xi_dot", xi_dot.len()),
        ("reference.xi", r.xi.len()),
        ("reference.xi_dot", r.xi_dot.len()),
        ("reference.xi_ddot", r.xi_ddot.len()),
    ] {
        assert_eq!(len, d, "{what}: length {len} != 6 + n = {d}");
    }
}

impl<L: Law<MAX_DOF>> RobotModelController<L> {
    /// Whether the actuation runs the tilt cascade (rotors with parallel thrust axes).
    fn parallel(&self) -> bool {
        matches!(
            &self.actuation,
            RobotActuation::Rotors(r) if matches!(r.kind(), LayoutKind::Parallel { .. })
        )
    }

    /// The step's output before the law: every field zero but the reference (filled in
    /// place afterwards, every field once).
    #[inline(always)]
    fn blank(&self, d: usize, reference: &RobotReference) -> RobotControlOutput {
        let zeros = DofVector::zeros(d);
        RobotControlOutput {
            command: RobotCommand::Generalized(zeros),
            sliding: zeros,
            error: zeros,
            reference: reference.xi,
            generalized_force: zeros,
            actuators: Actuators::zeros(self.model.n_rotors(), self.model.n_joints()),
            beta: zeros,
            alpha: zeros,
            saturated: false,
        }
    }

    /// The law on every channel (no tilt cascade): the commanded accelerations `v` and the
    /// output so far, into `step`.
    #[inline(always)]
    fn begin(
        &mut self,
        d: usize,
        states: (&DofVector, &DofVector),
        reference: &RobotReference,
        step: &mut PendingStep,
    ) {
        step.out = self.blank(d, reference);
        step.v = DofVector::zeros(d);
        let (v, out) = (&mut step.v, &mut step.out);
        run_law(&mut self.law, d, states, reference, false, v, out);
    }

    /// The actuation of the computed torque `u` of a step begun by
    /// [`RobotModelController::begin`], and the law's gains, into its output.
    #[inline(always)]
    fn finish(&mut self, xi: &DofVector, step: &mut PendingStep, u: &DofVector) {
        let out = &mut step.out;
        let u = *u;
        out.saturated = match &mut self.actuation {
            RobotActuation::Generalized(map) => {
                let (actuators, saturated) = map.needed(xi, &u);
                out.command = RobotCommand::Generalized(u);
                out.generalized_force = u;
                out.actuators = actuators;
                saturated
            }
            RobotActuation::Rotors(rotors) => full_step(&self.model, rotors, xi, &u, out),
        };
        self.gains_into(out);
    }

    /// The law's current gains into `out`.
    #[inline(always)]
    fn gains_into(&self, out: &mut RobotControlOutput) {
        let d = self.model.dof();
        let SuperTwistingGains { beta, alpha } = self.law.gains();
        out.beta.copy_from_slice(&beta.as_slice()[..d]);
        out.alpha.copy_from_slice(&alpha.as_slice()[..d]);
    }
}

impl<L: Law<MAX_DOF>> RobotController for RobotModelController<L> {
    fn name(&self) -> &str {
        &self.name
    }

    fn update(
        &mut self,
        _t: f64,
        xi: &DofVector,
        xi_dot: &DofVector,
        reference: &RobotReference,
    ) -> RobotControlOutput {
        let d = self.model.dof();
        check_lengths(d, xi, xi_dot, reference);
        let states = (xi, xi_dot);
        if !self.parallel() {
            let mut step = PendingStep::default();
            self.begin(d, states, reference, &mut step);
            let u = computed_torque(&self.model, xi, xi_dot, &step.v);
            self.finish(xi, &mut step, &u);
            return step.out;
        }
        let mut out = self.blank(d, reference);
        let mut v = DofVector::zeros(d);
        run_law(&mut self.law, d, states, reference, true, &mut v, &mut out);
        let RobotActuation::Rotors(rotors) = &mut self.actuation else {
            unreachable!("the cascade is of the rotors' actuation")
        };
        out.saturated = cascade_step(
            &mut self.law,
            &self.model,
            rotors,
            xi,
            xi_dot,
            reference,
            &mut v,
            &mut out,
        );
        self.gains_into(&mut out);
        out
    }

    fn reset(&mut self) {
        self.law.reset();
        if let RobotActuation::Rotors(r) = &mut self.actuation {
            r.cascade.reset();
        }
    }

    fn split_model(&self) -> Option<&Arc<RobotModel>> {
        Some(&self.model)
    }

    fn begin_step(
        &mut self,
        _t: f64,
        xi: &DofVector,
        xi_dot: &DofVector,
        reference: &RobotReference,
        step: &mut PendingStep,
    ) -> bool {
        let d = self.model.dof();
        check_lengths(d, xi, xi_dot, reference);
        if self.parallel() {
            return false;
        }
        self.begin(d, (xi, xi_dot), reference, step);
        true
    }

    fn finish_step(&mut self, xi: &DofVector, step: &mut PendingStep, u: &DofVector) {
        self.finish(xi, step, u);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baseline::Pd;
    use uam_model::robot::RobotDescription;
    use uam_model::Params;

    /// The cascade's steps 2 and 5 with `M`, `C xi_dot`, `G` and `D q_dot` formed apart: the
    /// formulation [`cascade_step`] replaces, kept here as its independent check.
    #[allow(clippy::too_many_arguments)]
    fn cascade_by_terms<L: Law<MAX_DOF>>(
        law: &mut L,
        model: &RobotModel,
        rotors: &mut RotorActuation,
        xi: &DofVector,
        xi_dot: &DofVector,
        reference: &RobotReference,
        v: &mut DofVector,
        out: &mut RobotControlOutput,
    ) -> bool {
        let d = model.dof();
        let m = model.mass_matrix(xi);
        let (bias, gravity) = (model.bias_forces(xi, xi_dot), model.gravity_vector(xi));
        let damping = model.damping_forces(xi_dot);
        let h: Vec<f64> = (0..d).map(|i| bias[i] + gravity[i] + damping[i]).collect();
        [v[3], v[4]] = [0.0, 0.0];
        let row = |i: usize, v: &DofVector| -> f64 { (0..d).map(|j| m[(i, j)] * v[j]).sum() };
        let force = Vector3::from_fn(|i, _| h[i] + row(i, v));
        let e_z = rotation_zyx(xi[3], xi[4], xi[5]).column(2).into_owned();
        let (t_min, t_max) = rotors.collective;
        let thrust = force.dot(&e_z).clamp(t_min, t_max);
        let (phi_sp, theta_sp) = rotors.cascade.setpoint(&force, reference.xi[5]);
        rotors.cascade.start(xi[3], xi[4]);
        for (k, (ch, sp)) in [(3, phi_sp), (4, theta_sp)].into_iter().enumerate() {
            let t = rotors.cascade.track(law, k, ch, sp, (xi[ch], xi_dot[ch]));
            out.reference[ch] = t.reference;
            v[ch] = t.command.v;
        }
        let coupling = |i: usize| -> f64 { (3..d).map(|j| m[(i, j)] * v[j]).sum() };
        let a_t = Vector3::from_fn(|i, _| (e_z[i] * thrust - h[i] - coupling(i)) / m[(0, 0)]);
        let mut u = DofVector::zeros(d);
        for i in 3..d {
            u[i] = h[i] + (0..3).map(|j| m[(i, j)] * a_t[j]).sum::<f64>() + coupling(i);
        }
        let tau = body_torque(xi[3], xi[4], &Vector3::new(u[3], u[4], u[5]));
        realize(
            model,
            rotors,
            &BaseTrig::of(xi),
            (&[thrust, tau.x, tau.y, tau.z], &u),
            out,
        )
    }

    fn close(a: &[f64], b: &[f64], what: &str) {
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            let scale = x.abs().max(y.abs()).max(1.0);
            assert!((x - y).abs() <= 1e-10 * scale, "{what}[{i}]: {x} vs {y}");
        }
    }

    #[test]
    fn the_cascade_by_inverse_dynamics_is_the_cascade_by_terms_to_rounding() {
        // [P]'s robot on the general algorithms, with a heavier arm (its centre of mass
        // farther below the base), parallel thrust axes: the cascade.
        let mut desc = RobotDescription::paper(&Params::default());
        for l in desc.links.iter_mut().skip(1) {
            l.mass *= 4.0;
        }
        let model = RobotModel::new(&desc).expect("valid");
        let d = model.dof();
        let mk = || RotorActuation::new(&model, 20.0, 0.5, 0.01).expect("parallel +z axes");
        let (mut ra, mut rb) = (mk(), mk());
        let law = Pd::<MAX_DOF> {
            kp: SVector::repeat(9.0),
            kd: SVector::repeat(6.0),
        };
        let (mut la, mut lb) = (law, law);
        for k in 0..40 {
            let w = |i: usize, s: f64| s * (0.7 * (i + 3 * k) as f64 + 0.2).sin();
            let xi = DofVector::from_slice(&(0..d).map(|i| w(i, 0.2)).collect::<Vec<_>>());
            let xi_dot = DofVector::from_slice(&(0..d).map(|i| w(i + 5, 0.5)).collect::<Vec<_>>());
            let mut r = RobotReference::constant(DofVector::zeros(d));
            (r.xi[0], r.xi[2], r.xi[5], r.xi[6]) = (0.3, 1.0, 0.2, 0.4);
            let zeros = DofVector::zeros(d);
            let blank = RobotControlOutput {
                command: RobotCommand::Generalized(zeros),
                sliding: zeros,
                error: zeros,
                reference: r.xi,
                generalized_force: zeros,
                actuators: Actuators::zeros(model.n_rotors(), model.n_joints()),
                beta: zeros,
                alpha: zeros,
                saturated: false,
            };
            let (mut a, mut b, mut va, mut vb) = (blank, blank, zeros, zeros);
            run_law(&mut la, d, (&xi, &xi_dot), &r, true, &mut va, &mut a);
            run_law(&mut lb, d, (&xi, &xi_dot), &r, true, &mut vb, &mut b);
            cascade_step(&mut la, &model, &mut ra, &xi, &xi_dot, &r, &mut va, &mut a);
            cascade_by_terms(&mut lb, &model, &mut rb, &xi, &xi_dot, &r, &mut vb, &mut b);
            close(&a.generalized_force, &b.generalized_force, "U");
            close(a.actuators.thrusts(), b.actuators.thrusts(), "thrusts");
            close(a.actuators.torques(), b.actuators.torques(), "torques");
            close(&va, &vb, "v");
            close(&a.reference, &b.reference, "tracked");
            assert!(a.actuators.thrusts().iter().any(|t| *t != 0.0));
        }
    }
}
