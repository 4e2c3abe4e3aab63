//! General rigid-body physics of any aerial manipulator: a floating base carrying rotors and
//! a tree of revolute and prismatic joints.
//!
//! - [`RobotDescription`] (with [`Link`], [`Joint`], [`Rotor`]): the typed description, plain
//!   data that a file loader fills in; [`RobotDescription::validate`] gives every broken rule
//!   as an [`InvalidRobot`]; [`RobotDescription::paper`] is \[P\]'s robot.
//!
//! Capacity: [`MAX_JOINTS`] joints and [`MAX_ROTORS`] rotors ([`MAX_DOF`] coordinates).

mod description;
mod dof;
mod model;
pub mod spatial;

pub use description::{
    InvalidRobot, Joint, JointKind, Link, RobotDescription, RobotElement, RobotRule, Rotor,
    MAX_DOF, MAX_JOINTS, MAX_LINKS, MAX_ROTORS,
};
pub use dof::{DofMatrix, DofVector};
pub use model::{EndEffectorState, RobotModel, RobotTerms, Wrench};
