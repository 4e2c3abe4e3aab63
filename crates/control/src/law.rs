//! What every control law provides to the shared allocation ([`crate::allocation`]).
//!
//! A law is diagonal: each channel (eight for \[P\]'s robot, `6 + n` for a robot) gets a commanded acceleration `v_i` from its
//! own error `e_i = xi_i - xi_d_i`, error rate and reference acceleration. The allocation
//! turns `v` into a generalized force `U = C xi_dot + G + B v` and then into actuator
//! commands; it calls the law channel by channel because in the `rotors` mode the roll and
//! pitch references are only known after the translational channels have been computed.

use crate::gains::SuperTwistingGains;

/// The output of one channel of a law for one control step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelCommand {
    /// Commanded acceleration `v_i` (m/s^2 or rad/s^2).
    pub v: f64,
    /// The sliding variable `s_i` the law used (unit of `e_i`; `0` for laws without one).
    pub s: f64,
}

/// A diagonal control law that yields commanded accelerations, on `N` channels (\[P\]'s
/// eight by default; a robot's controller uses `N = MAX_DOF` and its first `6 + n`).
pub trait Law<const N: usize = 8>: Send {
    /// Channel `i` (order of `xi`) at error `e`, error rate `e_dot` and reference
    /// acceleration `xi_d_ddot`; advances the law's internal state of that channel (integral
    /// terms, adapted gains) by one control period. Called exactly once per channel and step.
    fn channel(&mut self, i: usize, e: f64, e_dot: f64, xi_d_ddot: f64) -> ChannelCommand;

    /// The current super-twisting gains (zeros for laws without them).
    fn gains(&self) -> SuperTwistingGains<N>;

    /// Back to the initial internal state.
    fn reset(&mut self);
}
