//! Helpers of the tests.

pub mod computed_torque;
pub mod winds;
pub mod wrapped;
