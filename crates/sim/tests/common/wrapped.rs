//! \[P\]'s fixed-size controllers behind the interface of any robot (its 8 coordinates as
//! `6 + 2`): the tests fly \[P\]'s robot through the robot loop with \[P\]'s own controller
//! and compare with \[P\]'s loop. Shared by uam-sim's and uam-config's tests (the latter
//! include this file by its path).

use uam_control::{
    Actuators, Command, Controller, ReferenceSample, RobotCommand, RobotControlOutput,
    RobotController, RobotReference,
};
use uam_model::robot::DofVector;
use uam_model::Vector8;

pub fn v8(v: &[f64]) -> Vector8 {
    Vector8::from_column_slice(v)
}

pub fn dv(v: &Vector8) -> DofVector {
    DofVector::from_slice(v.as_slice())
}

/// \[P\]'s controller behind the interface of any robot (its 8 coordinates as `6 + 2`).
pub struct Wrapped(pub Box<dyn Controller>);

impl RobotController for Wrapped {
    fn name(&self) -> &str {
        self.0.name()
    }
    fn update(
        &mut self,
        t: f64,
        xi: &DofVector,
        xi_dot: &DofVector,
        r: &RobotReference,
    ) -> RobotControlOutput {
        let rs = ReferenceSample {
            xi: v8(&r.xi),
            xi_dot: v8(&r.xi_dot),
            xi_ddot: v8(&r.xi_ddot),
        };
        let o = self.0.update(t, &v8(xi), &v8(xi_dot), &rs);
        let actuators = |f: &[f64]| {
            let mut a = Actuators::zeros(4, 2);
            a.thrusts_mut().copy_from_slice(&f[..4]);
            a.torques_mut().copy_from_slice(&f[4..6]);
            a
        };
        RobotControlOutput {
            command: match o.command {
                Command::Actuators(f) => RobotCommand::Actuators(actuators(f.as_slice())),
                Command::Generalized(u) => RobotCommand::Generalized(dv(&u)),
            },
            sliding: dv(&o.sliding),
            error: dv(&o.error),
            reference: dv(&o.reference),
            generalized_force: dv(&o.generalized_force),
            actuators: actuators(o.actuators.as_slice()),
            beta: dv(&o.beta),
            alpha: dv(&o.alpha),
            saturated: o.saturated,
        }
    }
    fn reset(&mut self) {
        self.0.reset();
    }
}
