//! The nonsingular terminal sliding variable, \[P\] eq. (5), and the signed powers it is made of.
//!
//! All functions are per channel and safe for every finite argument: `sig(0)^r = 0`, and the
//! equivalent-control term `|e_dot|^(2 - rho)` is computed without dividing by zero.

use nalgebra::SVector;

/// `sign(x)`: `1` for `x > 0`, `-1` for `x < 0`, `0` at `0` (and for NaN).
#[inline]
pub fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The signed power `sig(x)^r = |x|^r sign(x)` of \[P\] eqs. (5)-(9); `0` at `x = 0` for any
/// `r > 0`.
#[inline]
pub fn sig(x: f64, r: f64) -> f64 {
    if x == 0.0 {
        0.0
    } else {
        x.abs().powf(r).copysign(x)
    }
}

/// `sig(x)^(1/2) = |x|^(1/2) sign(x)` (a square root, no `powf`).
#[inline]
pub fn sig_half(x: f64) -> f64 {
    x.abs().sqrt().copysign(x)
}

/// `(sig(x)^rho, sig(x)^(2 - rho))` with one `powf`: with `a = |x|^(rho - 1)`,
/// `|x|^rho = |x| a` and `|x|^(2 - rho) = |x| / a`. Both are `0` at `x = 0`; `a > 0` for every
/// `x != 0` whose power does not underflow, and the quotient is then finite.
#[inline]
pub fn sig_pair(x: f64, rho: f64) -> (f64, f64) {
    sig_pair_with(x, rho - 1.0, 2.0 - rho)
}

/// [`sig_pair`] with the exponents `rho - 1` and `2 - rho` given (computed once per surface).
#[inline]
fn sig_pair_with(x: f64, rho_minus_1: f64, two_minus_rho: f64) -> (f64, f64) {
    let m = x.abs();
    if m == 0.0 {
        return (0.0, 0.0);
    }
    let a = m.powf(rho_minus_1);
    let low = if a > 0.0 {
        m / a
    } else {
        m.powf(two_minus_rho)
    };
    ((m * a).copysign(x), low.copysign(x))
}

/// The surface `S = e + W sig(e_dot)^rho` of \[P\] eq. (5), with `W = diag(w_i) > 0` and
/// `rho_i = p_i / q_i in (1, 2)` (`p_i`, `q_i` odd), on `N` channels (\[P\]'s eight by
/// default; a robot's controller uses `N = MAX_DOF` and its first `6 + n` channels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlidingSurface<const N: usize = 8> {
    w: SVector<f64, N>,
    rho: SVector<f64, N>,
    /// `1 / (rho_i w_i)`, the diagonal of `Lambda^-1 W^-1`.
    inv_rho_w: SVector<f64, N>,
    /// `rho_i - 1` and `2 - rho_i`, the exponents of [`sig_pair`].
    rho_minus_1: SVector<f64, N>,
    two_minus_rho: SVector<f64, N>,
}

/// One channel of the surface: its value and the equivalent-control term.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceEval {
    /// `s_i = e_i + w_i sig(e_dot_i)^rho_i`, \[P\] eq. (5) (unit of `e_i`).
    pub s: f64,
    /// `sig(e_dot_i)^(2 - rho_i) / (rho_i w_i)`, the `Lambda^-1 W^-1 |e_dot|^(2-rho) sign(e_dot)`
    /// term of \[P\] eq. (6) (unit of `e_i` per s^2).
    pub equivalent: f64,
}

impl<const N: usize> SlidingSurface<N> {
    /// The surface of `w` (`w_i` in s^rho_i, so that `w_i |e_dot_i|^rho_i` has the unit of
    /// `e_i`) with exponents `rho_i = p_i / q_i`.
    pub fn new(w: SVector<f64, N>, p: [u32; N], q: [u32; N]) -> SlidingSurface<N> {
        SlidingSurface::with_exponents(
            w,
            SVector::<f64, N>::from_fn(|i, _| p[i] as f64 / q[i] as f64),
        )
    }

    /// The surface of `w` with the exponents `rho` given directly.
    pub fn with_exponents(w: SVector<f64, N>, rho: SVector<f64, N>) -> SlidingSurface<N> {
        SlidingSurface {
            w,
            rho,
            inv_rho_w: SVector::<f64, N>::from_fn(|i, _| 1.0 / (rho[i] * w[i])),
            rho_minus_1: rho.map(|r| r - 1.0),
            two_minus_rho: rho.map(|r| 2.0 - r),
        }
    }

    /// The weights `w_i`.
    pub fn w(&self) -> &SVector<f64, N> {
        &self.w
    }

    /// The exponents `rho_i`.
    pub fn rho(&self) -> &SVector<f64, N> {
        &self.rho
    }

    /// Channel `i` at error `e` and error rate `e_dot`: \[P\] eqs. (5) and (6).
    ///
    /// Setting `S_dot = 0` with (11) gives the equivalent control of (6): the `e_dot` term of
    /// `S_dot` is cancelled by `e_ddot = -sig(e_dot)^(2-rho) / (rho w)`.
    #[inline]
    pub fn eval(&self, i: usize, e: f64, e_dot: f64) -> SurfaceEval {
        let (hi, lo) = sig_pair_with(e_dot, self.rho_minus_1[i], self.two_minus_rho[i]);
        SurfaceEval {
            s: e + self.w[i] * hi,
            equivalent: lo * self.inv_rho_w[i],
        }
    }

    /// `S` for all `N` channels, \[P\] eq. (5).
    pub fn value(&self, e: &SVector<f64, N>, e_dot: &SVector<f64, N>) -> SVector<f64, N> {
        SVector::<f64, N>::from_fn(|i, _| self.eval(i, e[i], e_dot[i]).s)
    }

    /// The super-twisting gain of \[P\] eq. (13), `w_i rho_i |e_dot_i|^(rho_i - 1)`: the factor
    /// between the commanded acceleration and `s_dot_i`. It vanishes at `e_dot_i = 0`, where
    /// Assumption 2 (`0 < K_m <= Gamma`) fails (`control.md`).
    pub fn twisting_gain(&self, i: usize, e_dot: f64) -> f64 {
        self.w[i] * self.rho[i] * e_dot.abs().powf(self.rho_minus_1[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use uam_model::Vector8;

    #[test]
    fn signed_powers() {
        assert_eq!(sig(0.0, 11.0 / 9.0), 0.0);
        assert_eq!(sig_half(0.0), 0.0);
        assert_eq!(sig_half(-4.0), -2.0);
        assert_relative_eq!(sig(-8.0, 1.0 / 3.0), -2.0, epsilon = 1e-12);
        for x in [-3.7, -1e-9, 1e-300, 0.4, 250.0] {
            let rho: f64 = 11.0 / 7.0;
            let (hi, lo) = sig_pair(x, rho);
            assert_relative_eq!(hi, sig(x, rho), max_relative = 1e-12);
            assert_relative_eq!(lo, sig(x, 2.0 - rho), max_relative = 1e-12);
        }
        assert_eq!(sig_pair(0.0, 1.5), (0.0, 0.0));
        assert_eq!(sign(0.0), 0.0);
        assert_eq!(sign(-2.0), -1.0);
    }

    #[test]
    fn equivalent_term_cancels_surface_rate() {
        // S_dot = e_dot + w rho |e_dot|^(rho-1) e_ddot = 0 for e_ddot = -equivalent.
        let s = SlidingSurface::new(Vector8::from_element(2.0), [11; 8], [9; 8]);
        for e_dot in [-0.7, 0.3, 2.0] {
            let ev = s.eval(0, 0.1, e_dot);
            let s_dot = e_dot + s.twisting_gain(0, e_dot) * (-ev.equivalent);
            assert!(s_dot.abs() < 1e-12, "{s_dot}");
        }
    }
}
