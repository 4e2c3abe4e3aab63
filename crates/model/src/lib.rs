//! # uam-model
//!
//! The plant of `uam`: the 8-DOF Euler-Lagrange model of a quadrotor carrying a two-joint
//! (pitch-pitch) arm, [P] eqs. (1)-(3), with the frames, parameters and inputs fixed in
//! `shared/spec/model.md`.
//!
//! - [`Params`]: the immutable parameter set (data; `params/default.toml`).
//! - [`Model`]: the model built from it: [`Model::mass_matrix`] `B`,
//!   [`Model::coriolis_matrix`] `C` (Christoffel symbols, exact by automatic
//!   differentiation), [`Model::bias_forces`] `C xi_dot` (Newton-Euler form, the fast path),
//!   [`Model::gravity_vector`] `G`, [`Model::forward_dynamics`], energies and momenta.
//! - [`Mixer`] and [`generalized_forces`]: `U = Rbar_b N f` from rotor thrusts and joint torques.
//!
//! Units are SI throughout: m, rad, kg, s, N, N m.
//!
//! # References
//! - [P] Riache, Kidouche, Rezoug, "Adaptive robust nonsingular terminal sliding mode design
//!   controller for quadrotor aerial manipulator", TELKOMNIKA 17(3):1501-1512, 2019.
//! - [L] Lippiello, Ruggiero, "Cartesian impedance control of a UAV with a robotic arm",
//!   IFAC SYROCO 2012.
//! - Siciliano, Sciavicco, Villani, Oriolo, "Robotics: Modelling, Planning and Control",
//!   Springer 2009, ch. 7 (Lagrange formulation, Christoffel symbols, skew-symmetry of
//!   `B_dot - 2C`).

pub mod actuation;
mod arith;
// The only `unsafe` of the crate: calling the hot path's copy compiled for AVX2 and FMA.
#[allow(unsafe_code)]
mod dispatch;
pub mod dynamics;
pub mod field;
pub mod kinematics;
pub mod params;
pub mod real;
mod trig;
mod trig_table;

pub use actuation::{
    generalized_forces, generalized_forces_from_wrench, BodyWrench, Inputs, Mixer,
};
pub use dispatch::{hot_path, HotPath, NO_SIMD_VAR};
pub use dynamics::{
    idx, solve_mass_matrix, BodyStates, DynamicsTerms, Matrix8, Model, SingularMassMatrix, Vector8,
};
pub use field::FieldErrors;
pub use params::{slender_rod_inertia, FieldError, Params};
pub use real::{Dual, Real};
