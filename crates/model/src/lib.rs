//! # uam-model
//!
//! The plant of `uam`: the 8-DOF Euler-Lagrange model of a quadrotor carrying a two-joint
//! (pitch-pitch) arm, \[P\] eqs. (1)-(3), with the frames, parameters and inputs of the
//! project's model specification (`model.md`; the values in `params/default.toml`).
//!
//! - [`Params`]: the immutable parameter set (data; `params/default.toml`).
//! - [`Model`]: the model built from it: [`Model::mass_matrix`] `B`,
//!   [`Model::coriolis_matrix`] `C` (Christoffel symbols, exact by automatic
//!   differentiation), [`Model::bias_forces`] `C xi_dot` (Newton-Euler form, the fast path),
//!   [`Model::gravity_vector`] `G`, [`Model::forward_dynamics`], energies and momenta.
//! - [`Mixer`] and [`generalized_forces`]: `U = Rbar_b N f` from rotor thrusts and joint torques.
//! - [`ModelX4`]: four models side by side, whose forward dynamics evaluates four states at
//!   once in SIMD lanes, each lane bit for bit what [`Model`] gives.
//! - [`SingularMassMatrix`]: the error of a forward dynamics whose `B` is not positive
//!   definite (parameters that are not physical); [`InvalidParam`]: a parameter that breaks a
//!   rule of the physics ([`Params::validate`]; `uam-config` words the messages).
//! - [`robot`]: general rigid-body physics of any aerial manipulator (a floating base with
//!   rotors and a tree of up to 12 revolute and prismatic joints, in the same coordinates):
//!   [`robot::RobotDescription`], [`robot::RobotModel`] (composite-rigid-body, recursive
//!   Newton-Euler and articulated-body algorithms); on \[P\]'s robot it equals [`Model`].
//! - [`hot_path`]: which copy of the forward dynamics runs, the portable one or the one for
//!   CPUs with AVX2 and FMA (chosen at run time; [`NO_SIMD_VAR`] forces the portable one).
//!
//! Units are SI throughout: m, rad, kg, s, N, N m. With the `serde` feature the parameter
//! types implement `Serialize` and `Deserialize` (unknown fields are errors).
//!
//! # Example
//!
//! The default vehicle hovering: `B` is symmetric and positive definite, and with the arm
//! hanging straight down the rotors' thrust `M g` holds everything at rest.
//!
//! ```
//! use uam_model::{generalized_forces, Inputs, Mixer, Model, Params, Vector8};
//!
//! let params = Params::default();
//! let model = Model::new(&params);
//! let xi = Vector8::from_column_slice(&[0.5, -0.2, 1.0, 0.1, -0.05, 0.3, 0.4, -0.2]);
//! let b = model.mass_matrix(&xi);
//! assert!((b - b.transpose()).amax() <= 1e-15 * b.amax());
//! assert!(b.cholesky().is_some(), "B is positive definite");
//!
//! // Hover: level, arm down, at rest; each rotor carries a quarter of M g.
//! let rest = Vector8::zeros();
//! let thrust = model.total_mass() * model.gravity() / 4.0;
//! let f = Inputs::from_column_slice(&[thrust, thrust, thrust, thrust, 0.0, 0.0]);
//! let u = generalized_forces(&Mixer::new(&params), &rest, &f);
//! let xi_ddot = model.forward_dynamics(&rest, &rest, &u)?;
//! assert!(xi_ddot.amax() < 1e-12, "{xi_ddot}");
//!
//! // A quarter more thrust: straight up at g / 4.
//! let up = model.forward_dynamics(&rest, &rest, &(u * 1.25))?;
//! assert!((up[2] - model.gravity() / 4.0).abs() < 1e-12);
//! # Ok::<(), uam_model::SingularMassMatrix>(())
//! ```
//!
//! # References
//! - \[P\] Riache, Kidouche, Rezoug, "Adaptive robust nonsingular terminal sliding mode design
//!   controller for quadrotor aerial manipulator", TELKOMNIKA 17(3):1501-1512, 2019.
//! - \[L\] Lippiello, Ruggiero, "Cartesian impedance control of a UAV with a robotic arm",
//!   IFAC SYROCO 2012.
//! - Siciliano, Sciavicco, Villani, Oriolo, "Robotics: Modelling, Planning and Control",
//!   Springer 2009, ch. 7 (Lagrange formulation, Christoffel symbols, skew-symmetry of
//!   `B_dot - 2C`).

#![deny(missing_docs)]

/// The crate by its name, for the unit tests that share the integration tests' robots
/// (`tests/common`).
#[cfg(test)]
extern crate self as uam_model;

pub mod actuation;
mod arith;
mod lanes;
// The only `unsafe` of the crate: calling the hot path's copy compiled for AVX2 and FMA.
#[allow(unsafe_code)]
mod dispatch;
pub mod dynamics;
pub mod kinematics;
pub mod params;
pub mod real;
pub mod robot;
mod trig;
mod trig_table;

pub use actuation::{
    generalized_forces, generalized_forces_from_wrench, BodyWrench, Inputs, Mixer,
};
pub use dispatch::{
    fft_butterflies, hot_path, lanes_rk4_step, lanes_rk4_step_of, robot_rk4_finish_x4,
    robot_rk4_stage_x4, HotPath, Rk4Lanes, NO_SIMD_VAR,
};
pub use dynamics::{
    idx, solve_mass_matrix, BodyStates, DynamicsTerms, LaneInputs, Lanes8, Matrix8, Model, ModelX4,
    SingularMassMatrix, Vector8,
};
pub use lanes::F64x4;
pub use params::{slender_rod_inertia, InvalidParam, Param, ParamRule, ParamValue, Params};
pub use real::{Dual, Real};
