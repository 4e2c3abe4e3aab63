//! Baselines beyond \[P\] (`control.md`, "Baselines"): a PD law with gravity compensation and
//! the first-order nonsingular terminal sliding mode law of \[P\] eq. (7).
//!
//! Both yield commanded accelerations and go through the same allocation as NTSTW and ANTSTW
//! ([`crate::allocation`]), so that every law meets the same actuation.

use crate::gains::SuperTwistingGains;
use crate::law::{ChannelCommand, Law};
use crate::sliding::{sign, SlidingSurface};
use nalgebra::SVector;

/// PD law on the commanded acceleration: `v = xi_d_ddot - K_p e - K_d e_dot`.
///
/// **Choice:** through the shared allocation it becomes `U = C xi_dot + G + B v`, a
/// computed-torque PD: gravity is compensated (as `control.md` asks) and so are, with the
/// nominal model, inertia and Coriolis forces. It differs from NTSTW by the feedback terms
/// only, which is the comparison a baseline is for. No sliding variable: `s = 0` in traces.
///
/// On `N` channels (\[P\]'s eight by default).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pd<const N: usize = 8> {
    /// Proportional gains `K_p` (s^-2).
    pub kp: SVector<f64, N>,
    /// Derivative gains `K_d` (s^-1).
    pub kd: SVector<f64, N>,
}

impl<const N: usize> Law<N> for Pd<N> {
    #[inline]
    fn channel(&mut self, i: usize, e: f64, e_dot: f64, xi_d_ddot: f64) -> ChannelCommand {
        ChannelCommand {
            v: xi_d_ddot - self.kp[i] * e - self.kd[i] * e_dot,
            s: 0.0,
        }
    }

    fn gains(&self) -> SuperTwistingGains<N> {
        SuperTwistingGains {
            beta: SVector::zeros(),
            alpha: SVector::zeros(),
        }
    }

    fn reset(&mut self) {}
}

/// First-order nonsingular terminal sliding mode, \[P\] eq. (7) with `U_dis = -k sign(S)`:
/// `v = xi_d_ddot - Lambda^-1 W^-1 sig(e_dot)^(2 - rho) - k sign(S)`, on the surface of
/// eq. (5) (the law of Feng, Yu & Man, Automatica 38 (2002) 2159-2167, \[P\]'s ref. \[23\]).
///
/// On `N` channels (\[P\]'s eight by default).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tsm<const N: usize = 8> {
    /// The surface of eq. (5).
    pub surface: SlidingSurface<N>,
    /// Switching gains `k_i` (unit of `e_i` per s^2).
    pub k: SVector<f64, N>,
}

impl<const N: usize> Law<N> for Tsm<N> {
    #[inline]
    fn channel(&mut self, i: usize, e: f64, e_dot: f64, xi_d_ddot: f64) -> ChannelCommand {
        let ev = self.surface.eval(i, e, e_dot);
        ChannelCommand {
            v: xi_d_ddot - ev.equivalent - self.k[i] * sign(ev.s),
            s: ev.s,
        }
    }

    fn gains(&self) -> SuperTwistingGains<N> {
        SuperTwistingGains {
            beta: SVector::zeros(),
            alpha: SVector::zeros(),
        }
    }

    fn reset(&mut self) {}
}
