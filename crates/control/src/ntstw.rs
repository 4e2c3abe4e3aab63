//! The nonsingular terminal super-twisting laws: NTSTW, \[P\] eq. (9), and its adaptive form
//! ANTSTW, \[P\] eqs. (16)-(18), with a second adaptation law that can also lower the gains.

use crate::gains::SuperTwistingGains;
use crate::law::{ChannelCommand, Law};
use crate::sliding::{sig_half, sign, SlidingSurface};
use nalgebra::SVector;

/// How the super-twisting gains change with time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Adaptation<const N: usize = 8> {
    /// Constant gains: NTSTW, \[P\] eq. (9).
    Constant,
    /// \[P\] eq. (18): `beta_i_dot = omega_1i sqrt(delta_1i / 2)`,
    /// `alpha_i_dot = omega_2i sqrt(delta_2i / 2)` while `s_i != 0`, else `0`.
    ///
    /// **Choice** (`control.md`): "`s_i = 0`" is read as `|s_i| <= mu_i`, since a sampled
    /// `s_i` is never exactly zero; the gains are integrated by forward Euler over `T_s`.
    Paper(AdaptationRates<N>),
    /// **Beyond \[P\]:** the rise-and-fall structure of Shtessel, Taleb & Plestan (Automatica 48
    /// (2012) 759-769, eq. (26)): each gain rises at the rate of eq. (18) while
    /// `|s_i| > mu_i` and falls at the same rate inside the band, never below its floor.
    ///
    /// **Choice:** both gains adapt independently with \[P\]'s rates, rather than with
    /// Shtessel's coupling `beta = 2 eps alpha`, so that this law differs from \[P\]'s only by
    /// the decrease inside the band.
    Shtessel {
        /// Rates and band.
        rates: AdaptationRates<N>,
        /// Lowest `beta_i` (same unit as `beta_i`).
        beta_floor: SVector<f64, N>,
        /// Lowest `alpha_i` (same unit as `alpha_i`).
        alpha_floor: SVector<f64, N>,
    },
}

/// Constants of the adaptation law \[P\] eq. (18), per channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptationRates<const N: usize = 8> {
    /// `delta_1i` (> 0).
    pub delta1: SVector<f64, N>,
    /// `delta_2i` (> 0).
    pub delta2: SVector<f64, N>,
    /// `omega_1i` (> 0).
    pub omega1: SVector<f64, N>,
    /// `omega_2i` (> 0).
    pub omega2: SVector<f64, N>,
    /// The band `mu_i` read as "`s_i = 0`" (unit of `s_i`).
    pub mu: SVector<f64, N>,
}

impl<const N: usize> AdaptationRates<N> {
    /// `(beta_i_dot, alpha_i_dot)` outside the band: `omega sqrt(delta / 2)`.
    #[inline]
    pub fn rates(&self, i: usize) -> (f64, f64) {
        (
            self.omega1[i] * (0.5 * self.delta1[i]).sqrt(),
            self.omega2[i] * (0.5 * self.delta2[i]).sqrt(),
        )
    }
}

/// The NTSTW law of \[P\] eq. (9) and, with an [`Adaptation`] other than
/// [`Adaptation::Constant`], the ANTSTW law of \[P\] eqs. (16)-(18).
///
/// Commanded acceleration (so that `U = C xi_dot + G + B v` is eq. (9)):
/// `v = xi_d_ddot - Lambda^-1 W^-1 sig(e_dot)^(2 - rho) - beta sig(S)^(1/2) - alpha z`,
/// `z_dot = sign(S)`, `z(0) = 0` (the integral of eq. (8)).
///
/// **Choice** (`control.md`): the controller runs at the period `T_s`; `z` and the gains are
/// integrated by forward Euler (`v` of step `k` uses `z_k` and the gains of step `k`, then
/// `z_{k+1} = z_k + T_s sign(s_k)`).
///
/// On `N` channels: \[P\]'s eight by default; a robot's controller uses `N = MAX_DOF` and
/// its first `6 + n` channels (one code for both).
#[derive(Debug, Clone, PartialEq)]
pub struct Ntstw<const N: usize = 8> {
    surface: SlidingSurface<N>,
    adaptation: Adaptation<N>,
    period: f64,
    /// `T_s beta_i_dot`, `T_s alpha_i_dot` outside the band (precomputed from eq. (18)).
    step_beta: SVector<f64, N>,
    step_alpha: SVector<f64, N>,
    beta0: SVector<f64, N>,
    alpha0: SVector<f64, N>,
    beta: SVector<f64, N>,
    alpha: SVector<f64, N>,
    z: SVector<f64, N>,
}

impl<const N: usize> Ntstw<N> {
    /// A law on `surface` with the initial super-twisting `gains` (`beta` of `sig(S)^(1/2)`,
    /// `alpha` of the integral `z`), run every `period` (s).
    ///
    /// **Choice** (`control.md`): \[P\] does not give ANTSTW's initial gains; the caller passes
    /// the NTSTW gains, so that the two controllers differ only by the adaptation.
    pub fn new(
        surface: SlidingSurface<N>,
        gains: SuperTwistingGains<N>,
        adaptation: Adaptation<N>,
        period: f64,
    ) -> Ntstw<N> {
        let SuperTwistingGains { beta, alpha } = gains;
        let (step_beta, step_alpha) = match &adaptation {
            Adaptation::Constant => (SVector::zeros(), SVector::zeros()),
            Adaptation::Paper(r) | Adaptation::Shtessel { rates: r, .. } => {
                let (mut b, mut a) = (SVector::<f64, N>::zeros(), SVector::<f64, N>::zeros());
                for i in 0..N {
                    let (rb, ra) = r.rates(i);
                    b[i] = period * rb;
                    a[i] = period * ra;
                }
                (b, a)
            }
        };
        Ntstw {
            surface,
            adaptation,
            period,
            step_beta,
            step_alpha,
            beta0: beta,
            alpha0: alpha,
            beta,
            alpha,
            z: SVector::zeros(),
        }
    }

    /// The sliding surface.
    pub fn surface(&self) -> &SlidingSurface<N> {
        &self.surface
    }

    /// The adaptation law.
    pub fn adaptation(&self) -> &Adaptation<N> {
        &self.adaptation
    }

    /// The integral state `z = int sign(S) dt` (s).
    pub fn integral(&self) -> &SVector<f64, N> {
        &self.z
    }
}

impl<const N: usize> Law<N> for Ntstw<N> {
    #[inline]
    fn channel(&mut self, i: usize, e: f64, e_dot: f64, xi_d_ddot: f64) -> ChannelCommand {
        let ev = self.surface.eval(i, e, e_dot);
        let s = ev.s;
        let v = xi_d_ddot - ev.equivalent - self.beta[i] * sig_half(s) - self.alpha[i] * self.z[i];
        self.z[i] += self.period * sign(s);
        match &self.adaptation {
            Adaptation::Constant => {}
            Adaptation::Paper(r) => {
                if s.abs() > r.mu[i] {
                    self.beta[i] += self.step_beta[i];
                    self.alpha[i] += self.step_alpha[i];
                }
            }
            Adaptation::Shtessel {
                rates,
                beta_floor,
                alpha_floor,
            } => {
                let dir = if s.abs() > rates.mu[i] { 1.0 } else { -1.0 };
                self.beta[i] = (self.beta[i] + dir * self.step_beta[i]).max(beta_floor[i]);
                self.alpha[i] = (self.alpha[i] + dir * self.step_alpha[i]).max(alpha_floor[i]);
            }
        }
        ChannelCommand { v, s }
    }

    fn gains(&self) -> SuperTwistingGains<N> {
        SuperTwistingGains {
            beta: self.beta,
            alpha: self.alpha,
        }
    }

    fn reset(&mut self) {
        self.beta = self.beta0;
        self.alpha = self.alpha0;
        self.z = SVector::zeros();
    }
}
