//! The effects of real flights on any robot ([`RobotEffects`]): \[P\]'s effects of
//! [`crate::effects`] (rotor lag, wind and gusts, measurement noise and bias, delay, jitter,
//! a seeded generator) sized by the robot: the noise per channel of its `6 + n` coordinates,
//! the lag on each of its `m` rotors, the wind a force on its base.
//!
//! One mechanism with \[P\]'s: the wind is [`Disturbances`] (the same models, drawn in the
//! same order, its force by [`Disturbances::held_force`] and
//! [`Disturbances::varying_force`]), the noise [`corrupt_channels`] (which \[P\]'s
//! [`crate::effects::corrupt`] is on eight channels), the rules those of
//! [`EffectsConfig::validate`](crate::effects::EffectsConfig::validate). The mismatch of a
//! robot is its plant's robot against the controllers' nominal model (a `nominal_robot`, or
//! a campaign's `robot.links.<link>.mass`), not a table of factors.

use crate::effects::{
    corrupt_channels, jitter_errors, rotor_lag_errors, wind_errors, ChannelNoise, Disturbances,
    WindConfig,
};
use crate::integrate::{IntegrationError, Integrator, OdeSystem};
use crate::robot_plant::{
    advance_robot, padded_derivative, RobotOde, RobotPlant, RobotState, ROBOT_STATE_CAPACITY,
};
use nalgebra::Vector3;
use rand_chacha::ChaCha8Rng;
use std::cell::Cell;
use uam_field::{FieldError, FieldErrors};
use uam_model::robot::{RobotModel, Wrench, MAX_DOF, MAX_JOINTS, MAX_ROTORS};

/// Noise and bias added to the state a robot's controllers see (not to the plant): one entry
/// per channel `x, y, z, phi, theta, psi`, then the joints in the robot's order.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotNoise {
    /// Standard deviation of the white noise on `xi` per channel (m, rad).
    pub xi_std: Vec<f64>,
    /// Standard deviation of the white noise on `xi_dot` per channel (m/s, rad/s).
    pub xi_dot_std: Vec<f64>,
    /// Constant bias on `xi` per channel (m, rad).
    pub xi_bias: Vec<f64>,
}

impl RobotNoise {
    /// No noise on `dof` channels (every entry 0).
    pub fn zeros(dof: usize) -> RobotNoise {
        RobotNoise {
            xi_std: vec![0.0; dof],
            xi_dot_std: vec![0.0; dof],
            xi_bias: vec![0.0; dof],
        }
    }

    /// The lists as [`corrupt_channels`] takes them.
    pub fn channels(&self) -> ChannelNoise<'_> {
        ChannelNoise {
            xi_std: &self.xi_std,
            xi_dot_std: &self.xi_dot_std,
            xi_bias: &self.xi_bias,
        }
    }

    /// Adds the noise to a measured state `(xi, xi_dot)` of the robot's `6 + n` channels,
    /// drawing from `rng` as \[P\]'s runs do ([`corrupt_channels`]).
    pub fn corrupt(&self, xi: &mut [f64], xi_dot: &mut [f64], rng: &mut ChaCha8Rng) {
        corrupt_channels(&self.channels(), xi, xi_dot, rng);
    }
}

/// The effects of a robot's run, all off by default: \[P\]'s `[effects]` table without its
/// mismatch factors (see the module's doc).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RobotEffects {
    /// First-order lag of every rotor's thrust, time constant (s); the joint torques act at
    /// once (as on \[P\]'s robot). Off when absent.
    pub rotor_lag: Option<f64>,
    /// External forces on the base, in W (N).
    pub wind: Vec<WindConfig>,
    /// Measurement noise and bias per channel.
    pub noise: Option<RobotNoise>,
    /// Apply each command one control period late (over the first period, the first).
    pub delay: bool,
    /// Largest random lateness of each command within its period (s), uniform in `[0, jitter]`.
    pub jitter: f64,
    /// Seed of the run's random generator (gusts, noise, jitter).
    pub seed: u64,
}

impl RobotEffects {
    /// Every broken rule, paths relative to the effects, in \[P\]'s order (rotor lag, wind,
    /// noise, jitter): \[P\]'s rules, and noise lists of the robot's `dof = 6 + n` entries.
    /// `period` and `duration` are the run's (s).
    pub fn validate(&self, dof: usize, period: f64, duration: f64) -> Vec<FieldError> {
        let mut e = FieldErrors::new();
        rotor_lag_errors(&mut e, self.rotor_lag);
        for (i, w) in self.wind.iter().enumerate() {
            wind_errors(&mut e, i, w, duration);
        }
        if let Some(n) = &self.noise {
            for (name, v, positive) in [
                ("xi_std", &n.xi_std, true),
                ("xi_dot_std", &n.xi_dot_std, true),
                ("xi_bias", &n.xi_bias, false),
            ] {
                let field = format!("noise.{name}");
                if v.len() != dof {
                    e.push(
                        field,
                        format!("{} entries", v.len()),
                        format!("must have 6 + n = {dof} entries"),
                    );
                } else if positive {
                    for (i, x) in v.iter().enumerate() {
                        e.non_negative(format!("{field}[{i}]"), *x, "");
                    }
                } else {
                    e.finite(&field, v);
                }
            }
        }
        jitter_errors(&mut e, self.jitter, period);
        e.into_vec()
    }

    /// Whether any effect is on (a run without any keeps the loop of a run without effects).
    pub fn is_empty(&self) -> bool {
        self.rotor_lag.is_none()
            && self.wind.is_empty()
            && self.noise.is_none()
            && !self.delay
            && self.jitter == 0.0
    }
}

/// The input on a robot's plant over an interval: rotor thrusts (clamped to their limits)
/// and joint torques (to their efforts), those thrusts behind a first-order lag, or a
/// generalized force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum RobotInput {
    /// Thrusts (N) and torques (N m or N), the first `m` and `n` entries.
    Actuators {
        thrusts: [f64; MAX_ROTORS],
        torques: [f64; MAX_JOINTS],
    },
    /// Thrusts from `start` (at `t0`, s) towards `target` (N) with time constant `tau` (s),
    /// solved exactly: `u(t) = target + (start - target) e^(-(t - t0) / tau)`; the torques
    /// act at once.
    Lagged {
        start: [f64; MAX_ROTORS],
        target: [f64; MAX_ROTORS],
        torques: [f64; MAX_JOINTS],
        t0: f64,
        tau: f64,
    },
    /// A generalized force `U` (N, N m; the first `6 + n` entries).
    Generalized([f64; MAX_DOF]),
}

impl RobotInput {
    /// The thrusts in force at `t` (s), if the input is made of actuators (\[P\]'s
    /// `PlantInput::actuators_at`, per rotor).
    #[inline]
    pub(crate) fn thrusts_at(&self, t: f64) -> Option<[f64; MAX_ROTORS]> {
        match self {
            RobotInput::Actuators { thrusts, .. } => Some(*thrusts),
            RobotInput::Generalized(_) => None,
            RobotInput::Lagged {
                start,
                target,
                t0,
                tau,
                ..
            } => {
                let a = (-(t - t0) / tau).exp();
                let mut f = *target;
                for i in 0..MAX_ROTORS {
                    f[i] = target[i] + (start[i] - target[i]) * a;
                }
                Some(f)
            }
        }
    }

    /// This input with its thrusts behind a lag of `tau` (s) from `start` (N) at `t0` (s);
    /// a generalized force stays as it is.
    pub(crate) fn lagged(self, start: Option<[f64; MAX_ROTORS]>, t0: f64, tau: f64) -> Self {
        match self {
            RobotInput::Actuators { thrusts, torques } => RobotInput::Lagged {
                start: start.unwrap_or(thrusts),
                target: thrusts,
                torques,
                t0,
                tau,
            },
            other => other,
        }
    }

    /// The input that goes on from `tb` (s): a lag restarted where it stands at `tb`.
    pub(crate) fn continued(self, tb: f64) -> Self {
        match self {
            RobotInput::Lagged {
                target,
                torques,
                tau,
                ..
            } => RobotInput::Lagged {
                start: self.thrusts_at(tb).unwrap_or(target),
                target,
                torques,
                t0: tb,
                tau,
            },
            other => other,
        }
    }
}

/// A robot's plant over one segment with effects that change within it: lagged thrusts, or
/// a force that varies in time (sinusoidal wind). Each evaluation is the [`RobotPlant`] of
/// the thrusts and the external force at that instant. **Choice:** a plant of the instant
/// per evaluation (its rotor wrench computed again, about `6 m` products) rather than a
/// second copy of the plant's forward dynamics; segments without such effects use one
/// [`RobotPlant`] for the whole segment, as a run without effects does.
pub(crate) struct SegmentPlant<'a> {
    pub(crate) model: &'a RobotModel,
    pub(crate) input: RobotInput,
    /// The force on the base held over the segment, in W (N).
    pub(crate) force: [f64; 3],
    pub(crate) varying: Option<&'a Disturbances>,
    pub(crate) singular: Cell<bool>,
}

impl SegmentPlant<'_> {
    /// The external generalized force at `t` (s): the base's force (held and varying) in its
    /// first three entries (the generalized force of a force at the base frame's origin).
    #[inline]
    fn external_at(&self, t: f64) -> [f64; MAX_DOF] {
        let mut f = self.force;
        if let Some(d) = self.varying {
            let v = d.varying_force(t);
            (0..3).for_each(|i| f[i] += v[i]);
        }
        let mut ext = [0.0; MAX_DOF];
        ext[..3].copy_from_slice(&f);
        ext
    }
}

impl<'a> SegmentPlant<'a> {
    /// The [`RobotPlant`] of the input and the external force at `t` (s): the one of
    /// [`SegmentPlant::inputs_into`]'s inputs.
    #[inline]
    fn plant_at(&self, t: f64) -> RobotPlant<'a> {
        let mut inputs = InstantInputs::ZERO;
        self.inputs_into(t, &mut inputs);
        RobotPlant::from_parts(self.model, inputs.wrench, &inputs.tau, &inputs.external)
    }

    /// The inputs of the plant at `t` (s) written into `out`, without building the plant:
    /// the rotor wrench of the thrusts in force then (none for a generalized force), the
    /// joint torques, and the external generalized force (the base's force, plus `U` for a
    /// generalized force). The very numbers [`SegmentPlant::plant_at`]'s plant holds, for
    /// loops that evaluate several plants together and keep their inputs in place
    /// (`crate::robot_lockstep`).
    #[inline]
    pub(crate) fn inputs_into(&self, t: f64, out: &mut InstantInputs) {
        let (m, d) = (self.model.n_rotors(), self.model.dof());
        out.external = self.external_at(t);
        match (&self.input, self.input.thrusts_at(t)) {
            (RobotInput::Generalized(u), _) => {
                (0..d).for_each(|i| out.external[i] += u[i]);
                out.wrench = self.model.rotor_wrench(&[0.0; MAX_ROTORS][..m]);
                out.tau = [0.0; MAX_JOINTS];
            }
            (
                RobotInput::Actuators { torques, .. } | RobotInput::Lagged { torques, .. },
                Some(thrusts),
            ) => {
                out.wrench = self.model.rotor_wrench(&thrusts[..m]);
                out.tau = *torques;
            }
            (_, None) => unreachable!("actuators always have thrusts"),
        }
    }
}

/// The inputs of a [`SegmentPlant`] at one instant ([`SegmentPlant::inputs_into`]): the
/// rotor wrench (N, N m, in B), the joint torques (N m or N; the first `n` entries read)
/// and the external generalized force (the first `6 + n` entries read).
#[derive(Debug, Clone, Copy)]
pub(crate) struct InstantInputs {
    wrench: Wrench,
    tau: [f64; MAX_JOINTS],
    external: [f64; MAX_DOF],
}

impl InstantInputs {
    /// No wrench, no torque, no external force.
    pub(crate) const ZERO: InstantInputs = InstantInputs {
        wrench: Wrench {
            force: Vector3::new(0.0, 0.0, 0.0),
            torque: Vector3::new(0.0, 0.0, 0.0),
        },
        tau: [0.0; MAX_JOINTS],
        external: [0.0; MAX_DOF],
    };

    /// The arguments of the forward dynamics of these inputs on `model` (theirs), as
    /// [`RobotPlant::held`] gives a plant's.
    #[inline]
    pub(crate) fn held<'p>(
        &'p self,
        model: &'p RobotModel,
    ) -> (&'p RobotModel, &'p Wrench, &'p [f64], &'p [f64]) {
        let (n, d) = (model.n_joints(), model.dof());
        (model, &self.wrench, &self.tau[..n], &self.external[..d])
    }
}

impl RobotOde for SegmentPlant<'_> {
    #[inline]
    fn dof(&self) -> usize {
        self.model.dof()
    }

    fn derivative_into(&self, t: f64, x: &[f64], out: &mut [f64]) {
        let plant = self.plant_at(t);
        plant.derivative_into(t, x, out);
        if plant.met_singular_mass_matrix() {
            self.singular.set(true);
        }
    }

    fn derivative_packed<const S: usize>(&self, t: f64, x: &[f64; S], out: &mut [f64; S]) {
        let plant = self.plant_at(t);
        plant.derivative_packed(t, x, out);
        if plant.met_singular_mass_matrix() {
            self.singular.set(true);
        }
    }
}

impl OdeSystem<ROBOT_STATE_CAPACITY> for SegmentPlant<'_> {
    fn derivative(&self, t: f64, x: &RobotState) -> RobotState {
        padded_derivative(self, t, x)
    }
}

/// The plant of one segment of a robot's run: one [`RobotPlant`] held over the segment, or
/// a [`SegmentPlant`] taken again at each evaluation.
pub(crate) enum SegmentOde<'a> {
    /// Inputs held over the segment.
    Held(RobotPlant<'a>),
    /// Inputs that change within it (lagged thrusts, a varying wind).
    Varying(SegmentPlant<'a>),
}

impl<'a> SegmentOde<'a> {
    /// The model of the segment.
    #[inline]
    pub(crate) fn model(&self) -> &'a RobotModel {
        match self {
            SegmentOde::Held(p) => p.held().0,
            SegmentOde::Varying(p) => p.model,
        }
    }

    /// Whether an evaluation met a singular mass matrix.
    #[inline]
    pub(crate) fn met_singular(&self) -> bool {
        match self {
            SegmentOde::Held(p) => p.met_singular_mass_matrix(),
            SegmentOde::Varying(p) => p.singular.get(),
        }
    }

    /// The plant of the instant `t` (s) of a segment whose inputs vary; `None` for held
    /// inputs (then [`SegmentOde::plant`] is the held plant).
    #[inline]
    pub(crate) fn varying_at(&self, t: f64) -> Option<RobotPlant<'a>> {
        match self {
            SegmentOde::Held(_) => None,
            SegmentOde::Varying(p) => Some(p.plant_at(t)),
        }
    }

    /// The plant evaluated: `at` (from [`SegmentOde::varying_at`]) or the held one.
    #[inline]
    pub(crate) fn plant<'s>(&'s self, at: Option<&'s RobotPlant<'a>>) -> &'s RobotPlant<'a> {
        match (self, at) {
            (_, Some(p)) | (SegmentOde::Held(p), None) => p,
            (SegmentOde::Varying(p), None) => unreachable!("{:?}: a varying plant", p.input),
        }
    }

    /// What an evaluation of `plant` (this segment's, [`SegmentOde::plant`]) at `x` whose
    /// forward dynamics failed leaves ([`RobotPlant::failed_at`]), recorded on the segment
    /// as its own evaluation records it.
    #[inline]
    pub(crate) fn failed_at(&self, plant: &RobotPlant<'_>, x: &[f64], acc: &mut [f64]) {
        plant.failed_at(x, acc);
        if let SegmentOde::Varying(p) = self {
            if plant.met_singular_mass_matrix() {
                p.singular.set(true);
            }
        }
    }

    /// [`advance_robot`] of the segment from `(t0, x0)` to `t1` (s).
    pub(crate) fn advance(
        &self,
        integ: &mut Integrator,
        t0: f64,
        x0: &RobotState,
        t1: f64,
    ) -> Result<RobotState, IntegrationError> {
        match self {
            SegmentOde::Held(p) => advance_robot(integ, p, t0, x0, t1),
            SegmentOde::Varying(p) => advance_robot(integ, p, t0, x0, t1),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_segment_plant_steps_in_place_as_the_generic_rk4_does() {
        use crate::integrate::{Integrator, IntegratorKind};
        use crate::robot_plant::{advance_robot, tests as plant};
        let model = plant::chain(2);
        let mut thrusts = [0.0; MAX_ROTORS];
        thrusts[..4].copy_from_slice(&plant::thrusts(&model));
        let held = RobotInput::Actuators {
            thrusts,
            torques: [0.02; MAX_JOINTS],
        };
        let mut start = thrusts;
        start[1] *= 0.8;
        let seg = SegmentPlant {
            model: &model,
            input: held.lagged(Some(start), 0.0, 0.05),
            force: [0.3, -0.2, 0.1],
            varying: None,
            singular: Cell::new(false),
        };
        let x0 = plant::moving_state(model.dof());
        let kind = IntegratorKind::Rk4 { step: 1e-3 };
        let (mut fast, mut generic) = (Integrator::new(kind), Integrator::new(kind));
        let a = advance_robot(&mut fast, &seg, 0.0, &x0, 0.0105).expect("finite");
        let b = generic.advance(&seg, 0.0, &x0, 0.0105, |_, _| {});
        assert_eq!(a, b.expect("finite"));
        assert_ne!(a, x0);
    }

    #[test]
    fn a_lag_goes_from_its_start_to_its_target_and_restarts_where_it_stands() {
        let mut target = [0.0; MAX_ROTORS];
        target[0] = 2.0;
        let mut start = [0.0; MAX_ROTORS];
        start[0] = 1.0;
        let held = RobotInput::Actuators {
            thrusts: target,
            torques: [0.0; MAX_JOINTS],
        };
        let lag = held.lagged(Some(start), 1.0, 0.1);
        let at = |i: RobotInput, t: f64| i.thrusts_at(t).expect("thrusts")[0];
        assert_eq!(at(lag, 1.0), 1.0);
        let e = 1.0 - (-1.0_f64).exp();
        assert!((at(lag, 1.1) - (1.0 + e)).abs() < 1e-15);
        let on = lag.continued(1.05);
        assert!((at(on, 1.1) - at(lag, 1.1)).abs() < 1e-15);
        // The first command: no earlier thrust, the lag starts at the command.
        assert_eq!(at(held.lagged(None, 0.0, 0.1), 0.5), 2.0);
    }

    #[test]
    fn noise_lists_of_the_wrong_length_or_negative_are_named() {
        let mut eff = RobotEffects {
            noise: Some(RobotNoise::zeros(9)),
            ..Default::default()
        };
        assert!(eff.validate(9, 0.01, 1.0).is_empty());
        let fields = |eff: &RobotEffects| -> Vec<String> {
            eff.validate(9, 0.01, 1.0)
                .into_iter()
                .map(|e| e.field)
                .collect()
        };
        eff.noise.as_mut().expect("noise").xi_std[7] = -1.0;
        eff.noise.as_mut().expect("noise").xi_bias = vec![0.0; 8];
        assert_eq!(fields(&eff), ["noise.xi_std[7]", "noise.xi_bias"]);
        eff.jitter = 0.02;
        eff.rotor_lag = Some(0.0);
        assert_eq!(
            fields(&eff),
            ["rotor_lag", "noise.xi_std[7]", "noise.xi_bias", "jitter"]
        );
    }
}
