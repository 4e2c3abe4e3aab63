//! The laws on any robot's `6 + n` coordinates: one [`Law`] on [`MAX_DOF`] channels (the
//! robot's first `6 + n`), the nominal [`RobotModel`] and the robot's actuation.
//!
//! For every law, `U = M(xi) v + h(xi, xi_dot)` with `h = C(xi, xi_dot) xi_dot + G(xi) +
//! D q_dot` (the bias, gravity and joint damping of the nominal model, so that the nominal
//! forward dynamics gives `xi_ddot = v`): the general form of \[P\] eq. (9)'s
//! `U = C xi_dot + G + B v`. The actuation takes it from there:
//! - [`RobotActuation::Generalized`]: `U` applied as it is ([`RobotCommand::Generalized`]).

use crate::allocation::body_torque;
use crate::gains::SuperTwistingGains;
use crate::law::Law;
use crate::robot::{
    channel_names, Actuators, RobotCommand, RobotControlOutput, RobotController, RobotReference,
};
use nalgebra::{SMatrix, SVector, Vector3};
use uam_model::kinematics::rotation_zyx;
use uam_model::robot::{DofVector, RobotModel, MAX_DOF, MAX_JOINTS, MAX_ROTORS};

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
    Generalized(ActuatorMap),
}

/// A law with its nominal robot model and actuation: what
/// [`crate::build_robot_controller`] returns.
#[derive(Debug, Clone)]
pub struct RobotModelController<L: Law<MAX_DOF>> {
    name: String,
    model: RobotModel,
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
            model,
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

    /// The law on every channel `0..6 + n` against `r`: `(v, s, e)`.
    fn run_law(
        &mut self,
        xi: &DofVector,
        xi_dot: &DofVector,
        r: &RobotReference,
    ) -> (DofVector, DofVector, DofVector) {
        let d = self.model.dof();
        let (mut v, mut s, mut e) = (
            DofVector::zeros(d),
            DofVector::zeros(d),
            DofVector::zeros(d),
        );
        for i in 0..d {
            e[i] = xi[i] - r.xi[i];
            let c = self
                .law
                .channel(i, e[i], xi_dot[i] - r.xi_dot[i], r.xi_ddot[i]);
            v[i] = c.v;
            s[i] = c.s;
        }
        (v, s, e)
    }

    /// The current gains on the robot's channels.
    fn gains(&self) -> (DofVector, DofVector) {
        let d = self.model.dof();
        let SuperTwistingGains { beta, alpha } = self.law.gains();
        (
            DofVector::from_slice(&beta.as_slice()[..d]),
            DofVector::from_slice(&alpha.as_slice()[..d]),
        )
    }
}

/// `U = M v + C xi_dot + G + D q_dot` of the nominal `model` at the measured state.
pub fn computed_torque(model: &RobotModel, xi: &[f64], xi_dot: &[f64], v: &[f64]) -> DofVector {
    let m = model.mass_matrix(xi);
    let bias = model.bias_forces(xi, xi_dot);
    let gravity = model.gravity_vector(xi);
    let damping = model.damping_forces(xi_dot);
    let mut u = DofVector::zeros(model.dof());
    for i in 0..model.dof() {
        let mv: f64 = m.row(i).iter().zip(v).map(|(a, b)| a * b).sum();
        u[i] = bias[i] + gravity[i] + mv + damping[i];
    }
    u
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
        check_lengths(self.model.dof(), xi, xi_dot, reference);
        let (v, s, e) = self.run_law(xi, xi_dot, reference);
        let (beta, alpha) = self.gains();
        match &self.actuation {
            RobotActuation::Generalized(map) => {
                let u = computed_torque(&self.model, xi, xi_dot, &v);
                let (actuators, saturated) = map.needed(xi, &u);
                RobotControlOutput {
                    command: RobotCommand::Generalized(u),
                    sliding: s,
                    error: e,
                    reference: reference.xi,
                    generalized_force: u,
                    actuators,
                    beta,
                    alpha,
                    saturated,
                }
            }
        }
    }

    fn reset(&mut self) {
        self.law.reset();
    }
}
