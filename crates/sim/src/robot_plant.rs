//! The general model of any robot ([`RobotModel`]) as a first-order system, with the rotor
//! thrusts and joint torques held over an interval: the plant of an open-loop replay on any
//! robot.

use crate::integrate::OdeSystem;
use nalgebra::SVector;
use std::cell::Cell;
use uam_model::robot::{RobotModel, Wrench, MAX_DOF, MAX_JOINTS};

/// Capacity of a [`RobotState`]: `2 MAX_DOF`.
pub const ROBOT_STATE_CAPACITY: usize = 2 * MAX_DOF;

/// The state of a robot of `d = 6 + n` coordinates: `[xi (d); xi_dot (d)]` packed in the
/// first `2 d` entries (m, rad; m/s, rad/s), the rest zero. **Choice:** one fixed size for
/// every robot, so that the integrators (generic over a fixed size) and the replay work on
/// the stack for any robot; the unused entries stay zero (their derivative is zero).
pub type RobotState = SVector<f64, ROBOT_STATE_CAPACITY>;

/// A robot driven by constant rotor thrusts and joint torques over an interval.
#[derive(Debug, Clone)]
pub struct RobotPlant<'a> {
    model: &'a RobotModel,
    wrench: Wrench,
    tau: [f64; MAX_JOINTS],
    /// External generalized forces `U_ext` (N, N m; the first `6 + n` entries).
    external: [f64; MAX_DOF],
    /// Set when an evaluation met a mass matrix that is not positive definite at a finite
    /// state (the derivative is then NaN, which ends the integration).
    singular: Cell<bool>,
}

impl<'a> RobotPlant<'a> {
    /// The plant of `model` under rotor thrusts `thrusts` (N, one per rotor) and joint torques
    /// `torques` (N m or N, one per joint).
    ///
    /// # Panics
    /// If the lengths are not the model's numbers of rotors and joints.
    pub fn new(model: &'a RobotModel, thrusts: &[f64], torques: &[f64]) -> RobotPlant<'a> {
        assert_eq!(torques.len(), model.n_joints(), "one torque per joint");
        let mut tau = [0.0; MAX_JOINTS];
        tau[..torques.len()].copy_from_slice(torques);
        RobotPlant {
            model,
            wrench: model.rotor_wrench(thrusts),
            tau,
            external: [0.0; MAX_DOF],
            singular: Cell::new(false),
        }
    }

    /// The same plant with external generalized forces `external` (N, N m, one per
    /// coordinate) held too. A generalized force `U` applied directly is this with no thrust
    /// and no torque.
    ///
    /// # Panics
    /// If `external` is not of the model's `6 + n` entries.
    pub fn with_external(mut self, external: &[f64]) -> RobotPlant<'a> {
        assert_eq!(external.len(), self.model.dof(), "one force per coordinate");
        self.external[..external.len()].copy_from_slice(external);
        self
    }

    /// Whether an evaluation met a singular mass matrix.
    pub fn met_singular_mass_matrix(&self) -> bool {
        self.singular.get()
    }
}

impl OdeSystem<ROBOT_STATE_CAPACITY> for RobotPlant<'_> {
    fn derivative(&self, _t: f64, x: &RobotState) -> RobotState {
        let d = self.model.dof();
        let n = self.model.n_joints();
        let (xi, xi_dot) = (&x.as_slice()[..d], &x.as_slice()[d..2 * d]);
        let acc = self.model.forward_dynamics_wrench(
            xi,
            xi_dot,
            &self.wrench,
            &self.tau[..n],
            &self.external[..d],
        );
        // Element by element: `d` is small, a call to `memcpy` per copy costs more.
        let mut out = RobotState::zeros();
        for k in 0..d {
            out[k] = xi_dot[k];
        }
        match acc {
            Ok(a) => {
                for k in 0..d {
                    out[d + k] = a[k];
                }
            }
            Err(_) => {
                // A state that is not finite is reported as such, not as a singular matrix.
                if x.iter().all(|v| v.is_finite()) {
                    self.singular.set(true);
                }
                out.as_mut_slice()[d..2 * d].fill(f64::NAN);
            }
        }
        out
    }
}
