//! # uam-control
//!
//! Control laws and actuator allocation for the aerial manipulator of `uam-model`, as fixed in
//! `docs/control.md`:
//!
//! - [`sliding`]: the nonsingular terminal sliding variable `S = e + W sig(e_dot)^rho`,
//!   \[P\] eq. (5), and the signed powers it needs.
//! - [`ntstw`]: NTSTW, \[P\] eq. (9), and ANTSTW, \[P\] eqs. (16)-(18), with the paper's adaptation
//!   and one that can also lower the gains (after Shtessel, Taleb & Plestan).
//! - [`baseline`]: PD with gravity compensation, and first-order terminal sliding mode
//!   (\[P\] eq. (7) with `U_dis = -k sign(S)`).
//! - [`gains`]: \[P\]'s gains in their two readings (`swapped`, `printed`) and the admissible set
//!   of \[P\] eq. (17).
//! - [`allocation`]: the one actuation path of every law, from commanded accelerations `v` to
//!   `U = C xi_dot + G + B v` and then to rotor thrusts and joint torques (`rotors` mode:
//!   thrust and tilt set-points, command filter, consistent realization, inverse mixer with
//!   saturation priority) or to `U` itself (`generalized` mode).
//! - [`rotor_allocation`]: bounded allocation for any rotor layout (its wrench map's rank:
//!   fully actuated or parallel thrust axes), exact prioritized bounded least squares.
//! - [`robot`]: what the loop and a controller of any robot (`6 + n` coordinates) exchange.
//! - [`robot_controller`]: the laws on a robot's `6 + n` coordinates with its nominal
//!   [`uam_model::robot::RobotModel`] ([`build_robot_controller`]).
//! - [`config`]: [`ControllerConfig`], the `[[controllers]]` tables of a scenario, with
//!   `validate()`, and [`build_controller`].
//!
//! The simulation loop calls [`Controller::update`] every period `T_s` with the measured state
//! and a [`ReferenceSample`], and holds the returned [`Command`] until the next call.
//!
//! ```
//! use uam_control::{build_controller, Command, ControllerConfig, LawKind, ReferenceSample};
//! use uam_model::{Params, Vector8};
//!
//! // NTSTW with [P]'s gains (the `swapped` reading), rotors actuation, every 10 ms.
//! let params = Params::default();
//! let mut ntstw = build_controller(&ControllerConfig::new("NTSTW", LawKind::Ntstw), &params, 0.01)?;
//! // At rest at the origin, asked to hold 1 m above it: the rotors push up.
//! let mut target = Vector8::zeros();
//! target[2] = 1.0;
//! let out = ntstw.update(0.0, &Vector8::zeros(), &Vector8::zeros(), &ReferenceSample::constant(target));
//! let Command::Actuators(f) = out.command else { unreachable!("rotors mode") };
//! let weight = params.total_mass() * params.gravity;
//! assert!(f.rows(0, 4).sum() > weight);
//! // Settings that break a rule are an error naming the field, not a panic.
//! let mut bad = ControllerConfig::new("bad", LawKind::Pd);
//! bad.tilt_limit = -1.0;
//! assert!(build_controller(&bad, &params, 0.01).is_err());
//! # Ok::<(), uam_control::InvalidController>(())
//! ```
//!
//! Units are SI throughout: m, rad, kg, s, N, N m.
//!
//! # References
//! - \[P\] Riache, Kidouche, Rezoug, "Adaptive robust nonsingular terminal sliding mode design
//!   controller for quadrotor aerial manipulator", TELKOMNIKA 17(3):1501-1512, 2019.
//! - \[L\] Lippiello, Ruggiero, "Cartesian impedance control of a UAV with a robotic arm",
//!   IFAC SYROCO 2012.
//! - Feng, Yu, Man, "Non-singular terminal sliding mode control of rigid manipulators",
//!   Automatica 38 (2002) 2159-2167 (\[P\]'s ref. \[23\]).
//! - Moreno, Osorio, "Strict Lyapunov functions for the super-twisting algorithm", IEEE TAC
//!   57(4) (2012) 1035-1040 (the Lyapunov function of \[P\] eqs. (19)-(22)).
//! - Shtessel, Taleb, Plestan, "A novel adaptive-gain supertwisting sliding mode controller:
//!   methodology and application", Automatica 48 (2012) 759-769.
//! - Farrell, Polycarpou, Sharma, Dong, "Command filtered backstepping", IEEE TAC 54(6) (2009)
//!   1391-1395 (the command filter of the `rotors` mode).

pub mod allocation;
pub mod baseline;
pub mod config;
pub mod controller;
pub mod gains;
pub mod law;
pub mod ntstw;
pub mod robot;
pub mod robot_controller;
pub mod rotor_allocation;
pub mod sliding;

pub use allocation::{
    saturating_thrusts, tilt_setpoint, ActuationMode, ActuatorLimits, Allocation, CommandFilter,
    TiltCascade, TrackedTilt,
};
pub use baseline::{Pd, Tsm};
pub use config::{
    build_controller, build_robot_controller, channel_default, AdaptationKind, ControllerConfig,
    InvalidController, LawKind, PerChannel,
};
pub use controller::ModelController;
pub use gains::{
    admissibility, min_admissible_alpha, Admissibility, GainReading, GainSet, SuperTwistingGains,
};
pub use law::{ChannelCommand, Law};
pub use ntstw::{Adaptation, AdaptationRates, Ntstw};
pub use robot::{
    channel_names, Actuators, PendingStep, RobotCommand, RobotControlOutput, RobotController,
    RobotReference, BASE_CHANNELS,
};
pub use robot_controller::{
    computed_torque, layout_kind, requires_level_attitude, ActuatorMap, RobotActuation,
    RobotModelController, RotorActuation, RotorActuationError,
};
pub use rotor_allocation::{
    wrench_map_pseudo_inverse, Allocated, LayoutError, LayoutKind, RotorAllocator,
};
pub use sliding::{sig, sign, SlidingSurface};

use uam_model::{DynamicsTerms, Inputs, Model, Vector8};

/// Desired trajectory sample at time t (8 channels in the order of xi).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceSample {
    /// `xi_d` (m, rad).
    pub xi: Vector8,
    /// `xi_d_dot` (m/s, rad/s).
    pub xi_dot: Vector8,
    /// `xi_d_ddot` (m/s^2, rad/s^2).
    pub xi_ddot: Vector8,
}

impl ReferenceSample {
    /// A constant reference at `xi` (zero rates).
    pub fn constant(xi: Vector8) -> ReferenceSample {
        ReferenceSample {
            xi,
            xi_dot: Vector8::zeros(),
            xi_ddot: Vector8::zeros(),
        }
    }
}

/// What the controller commands for the next period (zero-order hold).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// Rotor thrusts and joint torques `[u1..u4 (N), tau1, tau2 (N m)]`.
    Actuators(Inputs),
    /// A generalized force `U` (N, N m) applied as it is.
    Generalized(Vector8),
}

/// Everything a trace records about one control step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOutput {
    /// The command to hold over the next period.
    pub command: Command,
    /// The sliding variable `S` of \[P\] eq. (5) (zeros for PD).
    pub sliding: Vector8,
    /// `e = xi - xi_d` as used (in the `rotors` mode with the filtered `phi_d`, `theta_d`).
    pub error: Vector8,
    /// The `xi_d` actually tracked (in the `rotors` mode, with the filtered roll and pitch
    /// set-points).
    pub reference: Vector8,
    /// The generalized force `U` the plant receives (N, N m); in the `rotors` mode
    /// `Rbar_b N f` of the saturated `f`.
    pub generalized_force: Vector8,
    /// Rotor thrusts (N) and joint torques (N m) actually commanded; in the `generalized`
    /// mode those this `U` would need, unsaturated.
    pub actuators: Inputs,
    /// Current square-root gains `beta` (constant for NTSTW; zeros for laws without them).
    pub beta: Vector8,
    /// Current integral gains `alpha` (constant for NTSTW; zeros for laws without them).
    pub alpha: Vector8,
    /// Whether any actuator is at its limit (in the `generalized` mode: whether the
    /// actuators this `U` would need lie outside their limits).
    pub saturated: bool,
}

/// A controller the simulation loop runs every period `T_s`.
pub trait Controller: Send {
    /// Its name (as in the configuration).
    fn name(&self) -> &str;
    /// One control step at time t (s) from the measured state; called every T_s.
    fn update(
        &mut self,
        t: f64,
        xi: &Vector8,
        xi_dot: &Vector8,
        reference: &ReferenceSample,
    ) -> ControlOutput;
    /// Back to the initial internal state (integrals, adapted gains, filters).
    fn reset(&mut self);
    /// The nominal model whose terms `B`, `C xi_dot`, `G` ([`Model::terms`]) at the measured
    /// state every [`Controller::update`] computes: a caller that runs several controllers
    /// at once can compute them together ([`uam_model::ModelX4::terms`]) and pass them to
    /// [`Controller::update_with_terms`]. `None` (the default) for a controller without one.
    fn nominal_model(&self) -> Option<&Model> {
        None
    }
    /// [`Controller::update`] with the terms of its nominal model at `xi`, `xi_dot` given:
    /// `terms` must be `nominal_model().terms(xi, xi_dot)`, and the output is then
    /// `update`'s, bit for bit. The default ignores them.
    fn update_with_terms(
        &mut self,
        t: f64,
        xi: &Vector8,
        xi_dot: &Vector8,
        reference: &ReferenceSample,
        terms: &DynamicsTerms,
    ) -> ControlOutput {
        let _ = terms;
        self.update(t, xi, xi_dot, reference)
    }
}
