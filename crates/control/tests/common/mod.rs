//! Fixtures shared by the tests of uam-control.

pub mod flight;
pub mod layouts;
