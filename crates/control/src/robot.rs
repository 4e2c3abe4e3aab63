//! Controllers for any robot: the laws on the `6 + n` coordinates
//! `[x, y, z, phi, theta, psi, q_1 ... q_n]` of a [`RobotModel`], one channel per coordinate,
//! the joints' channels named by their joints.
//!
//! This module holds what the simulation loop and a controller of any robot exchange:
//! the reference sample ([`RobotReference`]), the command ([`RobotCommand`]), what a trace
//! records of one step ([`RobotControlOutput`]) and the trait the loop calls
//! ([`RobotController`]).
//!
//! **Choice:** \[P\]'s robot keeps its own fixed-size path ([`crate::Controller`] on
//! [`uam_model::Vector8`]): its results are pinned byte for byte and its loop is the
//! benchmark of the project. A robot file, \[P\]'s own included, flies through this one.

use std::sync::Arc;
use uam_model::robot::{DofVector, RobotModel, MAX_JOINTS, MAX_ROTORS};

/// The names of the base's six channels, in the order of the coordinates.
pub const BASE_CHANNELS: [&str; 6] = ["x", "y", "z", "phi", "theta", "psi"];

/// The channel names of a robot: [`BASE_CHANNELS`], then its joints' names in the order of
/// its coordinates.
pub fn channel_names(model: &RobotModel) -> Vec<String> {
    let joints = model.description().joints.iter().map(|j| j.name.clone());
    BASE_CHANNELS
        .iter()
        .map(|s| s.to_string())
        .chain(joints)
        .collect()
}

/// Desired trajectory sample at time t, one entry per coordinate (length `6 + n`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotReference {
    /// `xi_d` (m, rad; joints in rad, or m for prismatic joints).
    pub xi: DofVector,
    /// `xi_d_dot` (m/s, rad/s).
    pub xi_dot: DofVector,
    /// `xi_d_ddot` (m/s^2, rad/s^2).
    pub xi_ddot: DofVector,
}

impl RobotReference {
    /// A constant reference at `xi` (zero rates).
    pub fn constant(xi: DofVector) -> RobotReference {
        let zeros = DofVector::zeros(xi.len());
        RobotReference {
            xi,
            xi_dot: zeros,
            xi_ddot: zeros,
        }
    }
}

/// Rotor thrusts (N) and joint torques (N m, or N for prismatic joints), stored inline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuators {
    n_rotors: usize,
    n_joints: usize,
    thrusts: [f64; MAX_ROTORS],
    torques: [f64; MAX_JOINTS],
}

impl Actuators {
    /// `n_rotors` zero thrusts and `n_joints` zero torques.
    ///
    /// # Panics
    /// If `n_rotors > MAX_ROTORS` or `n_joints > MAX_JOINTS`.
    pub fn zeros(n_rotors: usize, n_joints: usize) -> Actuators {
        assert!(n_rotors <= MAX_ROTORS && n_joints <= MAX_JOINTS);
        Actuators {
            n_rotors,
            n_joints,
            thrusts: [0.0; MAX_ROTORS],
            torques: [0.0; MAX_JOINTS],
        }
    }

    /// The thrusts, one per rotor in the order of the robot's rotors (N).
    pub fn thrusts(&self) -> &[f64] {
        &self.thrusts[..self.n_rotors]
    }

    /// The thrusts, mutable (N).
    pub fn thrusts_mut(&mut self) -> &mut [f64] {
        &mut self.thrusts[..self.n_rotors]
    }

    /// The joint torques, one per joint in the order of the coordinates (N m).
    pub fn torques(&self) -> &[f64] {
        &self.torques[..self.n_joints]
    }

    /// The joint torques, mutable (N m).
    pub fn torques_mut(&mut self) -> &mut [f64] {
        &mut self.torques[..self.n_joints]
    }
}

/// What a robot controller commands for the next period (zero-order hold).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RobotCommand {
    /// Rotor thrusts and joint torques.
    Actuators(Actuators),
    /// A generalized force `U` (N, N m; length `6 + n`) applied as it is.
    Generalized(DofVector),
}

/// Everything a trace records about one control step of a robot controller; every vector
/// has one entry per coordinate (length `6 + n`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotControlOutput {
    /// The command to hold over the next period.
    pub command: RobotCommand,
    /// The sliding variable `S` of \[P\] eq. (5) per channel (zeros for PD).
    pub sliding: DofVector,
    /// `e = xi - xi_d` as used (with the attitude set-points actually tracked).
    pub error: DofVector,
    /// The `xi_d` actually tracked (for parallel rotor axes, with the roll and pitch
    /// set-points that the translational channels ask for).
    pub reference: DofVector,
    /// The generalized force `U` the plant receives (N, N m).
    pub generalized_force: DofVector,
    /// Rotor thrusts and joint torques actually commanded (in the `generalized` mode those
    /// this `U` would need, unsaturated).
    pub actuators: Actuators,
    /// Current square-root gains `beta` (zeros for laws without them).
    pub beta: DofVector,
    /// Current integral gains `alpha` (zeros for laws without them).
    pub alpha: DofVector,
    /// Whether any actuator is at its limit.
    pub saturated: bool,
}

/// A controller of any robot, run by the simulation loop every period `T_s`.
pub trait RobotController: Send {
    /// Its name (as in the configuration).
    fn name(&self) -> &str;
    /// One control step at time t (s) from the measured coordinates and rates (length
    /// `6 + n`); called every `T_s`.
    fn update(
        &mut self,
        t: f64,
        xi: &DofVector,
        xi_dot: &DofVector,
        reference: &RobotReference,
    ) -> RobotControlOutput;
    /// Back to the initial internal state (integrals, adapted gains, filters).
    fn reset(&mut self);

    /// The nominal model whose inverse dynamics [`RobotController::begin_step`]'s steps
    /// need, if this controller's steps can be split there (`None` by default: they cannot).
    /// It must stay the same model while the controller lives (it is held in an [`Arc`]:
    /// a loop keeps it packed with others and checks it by address).
    fn split_model(&self) -> Option<&Arc<RobotModel>> {
        None
    }

    /// The first part of [`RobotController::update`] (same arguments), for loops that run
    /// several controllers' inverse dynamics together (a lockstep group's, in SIMD lanes):
    /// `true` when this step is the law's accelerations `v`, then the computed torque
    /// `U = ` [`RobotModel::inverse_dynamics`]`(xi, xi_dot, v)` of
    /// [`RobotController::split_model`], then the rest, the step begun in `step`; the
    /// caller then computes `U` at [`PendingStep::accelerations`] and calls
    /// [`RobotController::finish_step`]. `false` (nothing done: call `update`) for a step
    /// that is not of that form (the default). `update` is `begin_step`, that `U`,
    /// `finish_step`, bit for bit. (The step is filled in place: no copy of the output.)
    fn begin_step(
        &mut self,
        _t: f64,
        _xi: &DofVector,
        _xi_dot: &DofVector,
        _reference: &RobotReference,
        _step: &mut PendingStep,
    ) -> bool {
        false
    }

    /// The rest of a step that [`RobotController::begin_step`] began in `step`, from the
    /// same `xi` and the computed torque `u` at its accelerations: `step`'s output is then
    /// what `update` returns ([`PendingStep::output`]).
    ///
    /// # Panics
    /// Unless the step was begun by this controller's `begin_step`.
    fn finish_step(&mut self, _xi: &DofVector, _step: &mut PendingStep, _u: &DofVector) {
        panic!("finish_step of a controller whose steps are not split")
    }
}

/// A control step begun by [`RobotController::begin_step`]: the law's commanded
/// accelerations and the output filled so far (complete once finished).
#[derive(Debug, Clone, Copy)]
pub struct PendingStep {
    /// The commanded accelerations `v` (m/s^2, rad/s^2), length `6 + n`.
    pub(crate) v: DofVector,
    /// The output so far (errors, sliding variables, references).
    pub(crate) out: RobotControlOutput,
}

impl Default for PendingStep {
    /// An empty step (no coordinates), to be begun.
    fn default() -> PendingStep {
        let zeros = DofVector::zeros(0);
        PendingStep {
            v: zeros,
            out: RobotControlOutput {
                command: RobotCommand::Generalized(zeros),
                sliding: zeros,
                error: zeros,
                reference: zeros,
                generalized_force: zeros,
                actuators: Actuators::zeros(0, 0),
                beta: zeros,
                alpha: zeros,
                saturated: false,
            },
        }
    }
}

impl PendingStep {
    /// The accelerations at which the computed torque is wanted.
    pub fn accelerations(&self) -> &DofVector {
        &self.v
    }

    /// The step's output (complete once [`RobotController::finish_step`] has run).
    pub fn output(&self) -> &RobotControlOutput {
        &self.out
    }
}
