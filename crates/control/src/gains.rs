//! The gains of \[P\] section 4, their two readings, and the admissible set of \[P\] eq. (17).

use crate::ntstw::AdaptationRates;
use crate::sliding::SlidingSurface;
use nalgebra::SVector;
use uam_model::Vector8;

/// How to read the `alpha`, `beta` printed in \[P\] section 4 (`control.md`, "Gains").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum GainReading {
    /// `alpha` and `beta` exchanged: `beta = (2, 2, 2, 2, 2, 3, 4, 12)` multiplies
    /// `sig(S)^(1/2)`, `alpha = (0.1, 0.1, 0.1, 0.3, 0.3, 0.3, 4, 4)` the integral. The
    /// adaptive law (18) is Shtessel et al.'s, whose notation is the opposite of eq. (8), so
    /// the printed numbers may follow it. **Choice** (`control.md`): the default, and the
    /// reading of the paper scenarios; with the printed reading NTSTW does not track.
    #[default]
    Swapped,
    /// As eq. (8) names them: `beta = (0.1, 0.1, 0.1, 0.3, 0.3, 0.3, 4, 4)` multiplies
    /// `sig(S)^(1/2)`, `alpha = (2, 2, 2, 2, 2, 3, 4, 12)` the integral. Lightly damped: NTSTW
    /// falls into a growing limit cycle in x, y, z.
    Printed,
}

impl GainReading {
    /// `"swapped"` or `"printed"`, as in the configuration files.
    pub fn as_str(&self) -> &'static str {
        match self {
            GainReading::Swapped => "swapped",
            GainReading::Printed => "printed",
        }
    }
}

/// The two gains of the super-twisting term of \[P\] eq. (9), per channel:
/// `-beta sig(S)^(1/2) - alpha z` with `z_dot = sign(S)`. Named, so that the two same-typed
/// vectors cannot be swapped by position (the very swap behind \[P\]'s two readings).
/// On `N` channels (\[P\]'s eight by default).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SuperTwistingGains<const N: usize = 8> {
    /// Gain of `sig(S)^(1/2)` (unit of `e`^(1/2) per s^2; the initial value for ANTSTW).
    pub beta: SVector<f64, N>,
    /// Gain of the integral term `z` (unit of `e` per s^3; the initial value for ANTSTW).
    pub alpha: SVector<f64, N>,
}

impl<const N: usize> SuperTwistingGains<N> {
    /// Eq. (17) for every channel, for perturbation bounds `sigma` and gain bounds `k_m`.
    pub fn admissibility(
        &self,
        sigma: &SVector<f64, N>,
        k_m: &SVector<f64, N>,
    ) -> [Admissibility; N] {
        admissibility(self, sigma, k_m)
    }
}

/// A complete set of surface, super-twisting and adaptation gains, per channel (`N`
/// channels, \[P\]'s eight by default).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainSet<const N: usize = 8> {
    /// `w_i` of eq. (5).
    pub w: SVector<f64, N>,
    /// `p_i` (odd, positive).
    pub p: [u32; N],
    /// `q_i` (odd, positive), `rho_i = p_i / q_i in (1, 2)`.
    pub q: [u32; N],
    /// The super-twisting gains `beta`, `alpha` of eq. (9).
    pub twisting: SuperTwistingGains<N>,
    /// `delta_1i` of eq. (18).
    pub delta1: SVector<f64, N>,
    /// `delta_2i` of eq. (18).
    pub delta2: SVector<f64, N>,
    /// `omega_1i` of eq. (18).
    pub omega1: SVector<f64, N>,
    /// `omega_2i` of eq. (18).
    pub omega2: SVector<f64, N>,
}

fn v8(a: [f64; 8]) -> Vector8 {
    Vector8::from_column_slice(&a)
}

/// `alpha` as \[P\] section 4 prints it (NTSTW).
pub const PRINTED_ALPHA: [f64; 8] = [2.0, 2.0, 2.0, 2.0, 2.0, 3.0, 4.0, 12.0];
/// `beta` as \[P\] section 4 prints it (NTSTW).
pub const PRINTED_BETA: [f64; 8] = [0.1, 0.1, 0.1, 0.3, 0.3, 0.3, 4.0, 4.0];
/// `w` of \[P\] section 4.
pub const PAPER_W: [f64; 8] = [2.0, 2.0, 6.0, 0.9, 0.9, 3.0, 3.0, 4.0];
/// `p` of \[P\] section 4.
pub const PAPER_P: [u32; 8] = [11; 8];
/// `q` of \[P\] section 4.
pub const PAPER_Q: [u32; 8] = [9, 9, 7, 9, 9, 9, 9, 9];
/// `delta_1` of \[P\] section 4, completed to eight channels.
///
/// **Choice** (`control.md`): \[P\] prints seven values, `(0.1, 0.1, 1.5, 1.1, 1, 70, 15)`;
/// the missing one is read as pitch, equal to roll (1.1).
pub const PAPER_DELTA1: [f64; 8] = [0.1, 0.1, 1.5, 1.1, 1.1, 1.0, 70.0, 15.0];
/// `delta_2` of \[P\] section 4.
pub const PAPER_DELTA2: [f64; 8] = [0.1, 0.1, 1.0, 0.1, 0.1, 1.0, 10.0, 2.0];
/// `omega_1i = omega_2i` of \[P\] section 4.
pub const PAPER_OMEGA: f64 = 0.01;
/// Default band `mu_i` read as "`s_i = 0`" (`control.md`).
pub const DEFAULT_MU: f64 = 1e-3;

impl GainSet {
    /// The gains of \[P\] section 4 in the given reading.
    pub fn paper(reading: GainReading) -> GainSet {
        let (beta, alpha) = match reading {
            GainReading::Printed => (PRINTED_BETA, PRINTED_ALPHA),
            GainReading::Swapped => (PRINTED_ALPHA, PRINTED_BETA),
        };
        GainSet {
            w: v8(PAPER_W),
            p: PAPER_P,
            q: PAPER_Q,
            twisting: SuperTwistingGains {
                beta: v8(beta),
                alpha: v8(alpha),
            },
            delta1: v8(PAPER_DELTA1),
            delta2: v8(PAPER_DELTA2),
            omega1: Vector8::from_element(PAPER_OMEGA),
            omega2: Vector8::from_element(PAPER_OMEGA),
        }
    }
}

impl<const N: usize> GainSet<N> {
    /// The surface of eq. (5) with these `w`, `p`, `q`.
    pub fn surface(&self) -> SlidingSurface<N> {
        SlidingSurface::new(self.w, self.p, self.q)
    }

    /// The constants of eq. (18) with the band `mu`.
    pub fn rates(&self, mu: SVector<f64, N>) -> AdaptationRates<N> {
        AdaptationRates {
            delta1: self.delta1,
            delta2: self.delta2,
            omega1: self.omega1,
            omega2: self.omega2,
            mu,
        }
    }

    /// Eq. (17) for every channel, for perturbation bounds `sigma` and gain bounds `k_m`.
    pub fn admissibility(
        &self,
        sigma: &SVector<f64, N>,
        k_m: &SVector<f64, N>,
    ) -> [Admissibility; N] {
        admissibility(&self.twisting, sigma, k_m)
    }
}

/// The smallest integral gain eq. (17) admits:
/// `alpha > (6 sigma + 4 (sigma / (K_M beta))^2) / (2 K_M)`, for the perturbation bound
/// `sigma` (>= 0) of eq. (15), the gain bound `k_m` (`K_Mi` of eq. (14), > 0) and the
/// square-root gain `beta`. Infinite when `beta <= 0` or `k_m <= 0` (eq. (17) asks `beta > 0`).
///
/// It is the condition for `Q` of eq. (21) to be positive definite: with `k1 = K_M beta`,
/// `k2 = K_M alpha`, `det(Q) > 0` is `2 k2 - 6 sigma - 4 (sigma / k1)^2 > 0`.
pub fn min_admissible_alpha(sigma: f64, k_m: f64, beta: f64) -> f64 {
    if !(beta > 0.0 && k_m > 0.0) {
        return f64::INFINITY;
    }
    let r = sigma / (k_m * beta);
    (6.0 * sigma + 4.0 * r * r) / (2.0 * k_m)
}

/// One channel checked against eq. (17).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Admissibility {
    /// The bound of eq. (17) that `alpha_i` must exceed.
    pub alpha_min: f64,
    /// `beta_i > 0` and `alpha_i > alpha_min`.
    pub admissible: bool,
}

/// Eq. (17) for each channel of the super-twisting `gains`.
pub fn admissibility<const N: usize>(
    gains: &SuperTwistingGains<N>,
    sigma: &SVector<f64, N>,
    k_m: &SVector<f64, N>,
) -> [Admissibility; N] {
    let (beta, alpha) = (&gains.beta, &gains.alpha);
    std::array::from_fn(|i| {
        let alpha_min = min_admissible_alpha(sigma[i], k_m[i], beta[i]);
        Admissibility {
            alpha_min,
            admissible: beta[i] > 0.0 && alpha[i] > alpha_min,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn readings_swap_alpha_and_beta() {
        let p = GainSet::paper(GainReading::Printed);
        let s = GainSet::paper(GainReading::Swapped);
        assert_eq!(p.twisting.alpha, s.twisting.beta);
        assert_eq!(p.twisting.beta, s.twisting.alpha);
        assert_eq!(p.twisting.beta[0], 0.1);
        assert_eq!(s.twisting.beta[7], 12.0);
        assert_eq!(s.delta1[4], 1.1);
        assert_eq!(s.q[2], 7);
    }

    #[test]
    fn eq17_bound_is_det_q_positive() {
        let (sigma, km, beta) = (0.3, 1.7, 0.8);
        let a = min_admissible_alpha(sigma, km, beta);
        // Q of eq. (21) at alpha slightly above / below the bound.
        let det_q = |alpha: f64| {
            let (k1, k2) = (km * beta, km * alpha);
            let q11 = 2.0 * k2 + k1 * k1 - 2.0 * sigma;
            let q12 = -(k1 + 2.0 * sigma / k1);
            q11 - q12 * q12
        };
        assert!(det_q(a * (1.0 + 1e-9)) > 0.0);
        assert!(det_q(a * (1.0 - 1e-6)) < 0.0);
        assert_relative_eq!(det_q(a), 0.0, epsilon = 1e-12);
        assert_eq!(min_admissible_alpha(1.0, 1.0, 0.0), f64::INFINITY);
        assert_eq!(min_admissible_alpha(0.0, 2.0, 1.0), 0.0);
    }

    #[test]
    fn gain_set_check_flags_small_alpha() {
        let g = GainSet::paper(GainReading::Swapped);
        let sigma = Vector8::from_element(0.1);
        let km = Vector8::from_element(1.0);
        let adm = g.admissibility(&sigma, &km);
        // alpha_x = 0.1 < (0.6 + 4 (0.1/2)^2)/2 = 0.305: not admissible; alpha_eta1 = 4 is.
        assert!(!adm[0].admissible);
        assert_relative_eq!(adm[0].alpha_min, 0.305, epsilon = 1e-12);
        assert!(adm[6].admissible);
    }
}
