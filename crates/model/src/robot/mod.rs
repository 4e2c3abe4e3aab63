//! General rigid-body physics of any aerial manipulator: a floating base carrying rotors and
//! a tree of revolute and prismatic joints, in \[P\]'s coordinates.
//!
//! - [`RobotDescription`] (with [`Link`], [`Joint`], [`JointKind`], [`Rotor`]): the typed
//!   description, plain data that a file loader fills in (`uam-config` reads robot files and
//!   URDFs); [`RobotDescription::validate`] gives every broken rule as an [`InvalidRobot`]
//!   (element, field, [`RobotRule`]); [`RobotDescription::paper`] is \[P\]'s robot.
//! - [`RobotModel`]: built once from a valid description, constant afterwards; every
//!   evaluation works on fixed-size storage on the stack (no heap). States are slices of
//!   length `6 + n`, results [`DofVector`] / [`DofMatrix`] (inline, fixed capacity).
//! - [`RobotModel::solve_position_ik`]: position-only inverse kinematics of the arm (a point
//!   in the base frame to joint angles; [`IkError`] when out of reach).
//! - [`RobotModelX4`]: four robots of one structure evaluated together (lockstep loops).
//! - [`spatial`]: the spatial vector algebra the algorithms are written in.
//!
//! # Coordinates and frames
//!
//! `xi = [x, y, z, phi, theta, psi, q_1 ... q_n]`: the origin of the base link's frame B in
//! the world frame W (z up, gravity `-g` along z), \[P\]'s ZYX Euler angles
//! `R_WB = Rz(psi) Ry(theta) Rx(phi)`, then the joints in depth-first order from the base.
//! Velocities `xi_dot` are the time derivatives. Link `j + 1` is the child of joint `j`; its
//! frame is the joint frame (`origin`, in the parent link's frame) turned about the joint's
//! `axis` by `q_j` (revolute, rad) or moved along it by `q_j` (prismatic, m). Rotors sit on
//! the base: thrust `u_k` (N) along `axis_k` at `position_k` (in B), reaction torque
//! `spin_k torque_ratio_k u_k` about `+axis_k`. The end effector is a frame fixed in one link
//! (`end_effector`, `end_effector_frame`); a payload is a point mass at its origin
//! ([`RobotModel::with_payload`]).
//!
//! # Equations and algorithms
//!
//! `M(xi) xi_ddot + C(xi, xi_dot) xi_dot + G(xi) + D q_dot = U + U_ext`, as \[P\] eq. (2)
//! with the joints' viscous damping `D`. All terms are computed in the base's body
//! velocities `nu = [w_B, v_B, q_dot] = J xi_dot`, `J = [[0, Q, 0], [R_WB^T, 0, 0], [0, 0, I]]`,
//! with the algorithms of Featherstone, "Rigid Body Dynamics Algorithms", Springer 2008, and
//! mapped back by `J`:
//!
//! - mass matrix: composite-rigid-body algorithm (sec. 6.2), `M = J^T M_nu J`;
//! - bias `C xi_dot` and gravity `G`: recursive Newton-Euler (sec. 5.3) with the base
//!   accelerating at `J_dot xi_dot` (resp. at `-g`, the fictitious gravity acceleration) and
//!   the joints at rest, `C xi_dot = J^T (M_nu J_dot xi_dot + h_nu)`, `G = J^T g_nu`;
//! - forward dynamics: articulated-body algorithm (sec. 7.3, floating base sec. 9.2),
//!   `xi_ddot = J^-1 (nu_dot - J_dot xi_dot)`; a singular mass matrix is the error
//!   [`crate::SingularMassMatrix`];
//! - inputs: the rotors' body wrench `(f_B, tau_B) = sum_k u_k (a_k, p_k x a_k + s_k c_k a_k)`
//!   ([`RobotModel::rotor_wrench`], its `6 x m` map [`RobotModel::rotor_wrench_map`]) and the
//!   joint torques give `U = [R_WB f_B; Q^T tau_B; tau]` ([`RobotModel::generalized_forces`]);
//! - kinematics: link poses, the end effector's pose, velocity and `6 x (6 + n)` Jacobian,
//!   kinetic energy `1/2 sum v_i . I_i v_i` (from the links' velocities, not from `M`),
//!   potential energy, centre of mass, linear and angular momentum.
//!
//! On \[P\]'s robot every quantity equals the closed form `crate::Model`'s to 1e-12;
//! [`RobotModel::from_params`] keeps the closed form as the forward dynamics' fast path.
//!
//! Capacity: [`MAX_JOINTS`] joints and [`MAX_ROTORS`] rotors ([`MAX_DOF`] coordinates);
//! [`RobotDescription::validate`] refuses more.

mod description;
mod dof;
mod ik;
mod joint;
pub(crate) mod lanes;
pub(crate) mod model;
pub mod spatial;

pub use description::{
    InvalidRobot, Joint, JointKind, Link, LinkQuantity, LinkVariationError, RobotDescription,
    RobotElement, RobotRule, Rotor, MAX_DOF, MAX_JOINTS, MAX_LINKS, MAX_ROTORS,
};
pub use dof::{DofMatrix, DofVector};
pub use ik::{IkError, IkOptions, IkSolution};
pub use lanes::{AppliedX4, RobotModelX4, SharedRobotModelX4, StructureMismatch};
pub use model::{BaseTrig, EndEffectorState, RobotInverseX4, RobotModel, RobotTerms, Wrench};
