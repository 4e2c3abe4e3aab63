//! Fixtures shared by the tests of uam-control.

pub mod layouts;
