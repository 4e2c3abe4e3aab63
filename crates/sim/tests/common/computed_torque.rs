//! A controller of any robot of the tests' own (included by path by the tests of other
//! crates too): a computed-torque PD in generalized mode.

use uam_control::{Actuators, RobotCommand, RobotControlOutput, RobotController, RobotReference};
use uam_model::robot::{DofVector, RobotModel};

/// A computed-torque PD in generalized mode on the general model of a robot:
/// `U = M (xi_d_ddot - Kd e_dot - Kp e) + C xi_dot + G + D q_dot`.
pub struct ComputedTorque {
    /// The model it inverts.
    pub model: RobotModel,
    /// Proportional gain (1/s^2), every channel.
    pub kp: f64,
    /// Derivative gain (1/s), every channel.
    pub kd: f64,
}

impl RobotController for ComputedTorque {
    fn name(&self) -> &str {
        "CT"
    }
    fn update(
        &mut self,
        _t: f64,
        xi: &DofVector,
        xi_dot: &DofVector,
        r: &RobotReference,
    ) -> RobotControlOutput {
        let d = xi.len();
        let mut e = DofVector::zeros(d);
        let mut a = DofVector::zeros(d);
        for i in 0..d {
            e[i] = xi[i] - r.xi[i];
            a[i] = r.xi_ddot[i] - self.kd * (xi_dot[i] - r.xi_dot[i]) - self.kp * e[i];
        }
        let mut u = self.model.mass_matrix(xi).mul_vec(&a);
        let (b, g, dq) = (
            self.model.bias_forces(xi, xi_dot),
            self.model.gravity_vector(xi),
            self.model.damping_forces(xi_dot),
        );
        for i in 0..d {
            u[i] += b[i] + g[i] + dq[i];
        }
        let zeros = DofVector::zeros(d);
        RobotControlOutput {
            command: RobotCommand::Generalized(u),
            sliding: zeros,
            error: e,
            reference: r.xi,
            generalized_force: u,
            actuators: Actuators::zeros(self.model.n_rotors(), self.model.n_joints()),
            beta: zeros,
            alpha: zeros,
            saturated: false,
        }
    }
    fn reset(&mut self) {}
}
