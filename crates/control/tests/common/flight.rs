#![allow(dead_code)]
//! A small closed loop for the robot controllers' tests: the controller every 10 ms, its
//! command held, RK4 at 1 ms on the general model's forward dynamics.

use uam_control::{RobotCommand, RobotControlOutput, RobotController, RobotReference};
use uam_model::robot::{DofVector, RobotModel, Wrench};

/// Control period (s).
pub const TS: f64 = 0.01;
/// RK4 steps per control period.
pub const SUBSTEPS: usize = 10;

/// The accelerations of the held `command` at `(xi, xi_dot)`: a generalized force as it
/// is, or the rotors' body wrench (constant in B) and the joint torques.
fn accelerations(
    model: &RobotModel,
    xi: &DofVector,
    xi_dot: &DofVector,
    command: &RobotCommand,
) -> DofVector {
    match command {
        RobotCommand::Generalized(u) => model.forward_dynamics(xi, xi_dot, u),
        RobotCommand::Actuators(a) => {
            let w: Wrench = model.rotor_wrench(a.thrusts());
            let zeros = DofVector::zeros(xi.len());
            model.forward_dynamics_wrench(xi, xi_dot, &w, a.torques(), &zeros)
        }
    }
    .expect("solve")
}

/// One RK4 step of `h` (s) with `command` held.
pub fn rk4(
    model: &RobotModel,
    xi: &mut DofVector,
    xi_dot: &mut DofVector,
    command: &RobotCommand,
    h: f64,
) {
    let d = xi.len();
    let f = |x: &DofVector, v: &DofVector| accelerations(model, x, v, command);
    let add = |a: &DofVector, b: &DofVector, s: f64| {
        let mut out = *a;
        for i in 0..d {
            out[i] += s * b[i];
        }
        out
    };
    let (x0, v0) = (*xi, *xi_dot);
    let a1 = f(&x0, &v0);
    let (x1, v1) = (add(&x0, &v0, h / 2.0), add(&v0, &a1, h / 2.0));
    let a2 = f(&x1, &v1);
    let (x2, v2) = (add(&x0, &v1, h / 2.0), add(&v0, &a2, h / 2.0));
    let a3 = f(&x2, &v2);
    let (x3, v3) = (add(&x0, &v2, h), add(&v0, &a3, h));
    let a4 = f(&x3, &v3);
    for i in 0..d {
        xi[i] = x0[i] + h / 6.0 * (v0[i] + 2.0 * v1[i] + 2.0 * v2[i] + v3[i]);
        xi_dot[i] = v0[i] + h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
    }
}

/// Flies `controller` on `plant` for `seconds` from `xi` at rest, the reference at time `t`
/// from `reference(t)`; `visit(t, xi, output)` sees every control step (after the
/// controller's update, before the plant moves).
pub fn fly(
    controller: &mut dyn RobotController,
    plant: &RobotModel,
    mut xi: DofVector,
    seconds: f64,
    reference: impl Fn(f64) -> RobotReference,
    mut visit: impl FnMut(f64, &DofVector, &RobotControlOutput),
) -> DofVector {
    let mut xi_dot = DofVector::zeros(xi.len());
    let steps = (seconds / TS).round() as usize;
    for k in 0..steps {
        let t = k as f64 * TS;
        let out = controller.update(t, &xi, &xi_dot, &reference(t));
        visit(t, &xi, &out);
        for _ in 0..SUBSTEPS {
            rk4(
                plant,
                &mut xi,
                &mut xi_dot,
                &out.command,
                TS / SUBSTEPS as f64,
            );
        }
    }
    xi
}
