//! The two arithmetics of the model's hot path: plain IEEE operations, or fused
//! multiply-adds.
//!
//! The hot path (`Model::sums`, `Model::solve_body` and the table-driven `sin_cos`) is
//! written once, generic over an [`Arith`], and compiled twice: with [`Plain`] for every
//! x86-64 CPU, and with [`Fused`] inside a function built for AVX2 and FMA, which
//! `crate::dispatch` calls when the CPU has them. Each sum of products is written with the
//! helpers below in the order of the plain expression: [`Plain`] gives exactly that
//! expression (`a * b + c * d`, left to right), [`Fused`] fuses each product into the
//! addition that consumes it, as a compiler contracting `a * b + c` would. The two results
//! differ by rounding only.
//!
//! **Choice:** fusing is explicit (`f64::mul_add`) rather than a compiler flag, so that the
//! default build runs on any x86-64 CPU and the fused code is confined to the dispatched
//! copy. Outside that copy `f64::mul_add` would be a call into the C library (correct, but
//! slow): [`Fused`] is for the dispatched path and for tests.

use crate::lanes::Lane;

/// Multiply-add as the hot path does it; the provided helpers build the sums of products.
/// Every operation is over a [`Lane`]: one `f64`, or four in lanes, each lane computed as the
/// scalar would be.
pub(crate) trait Arith: Copy + 'static {
    /// `a * b + c`: two roundings ([`Plain`]) or one ([`Fused`]).
    fn mul_add<L: Lane>(a: L, b: L, c: L) -> L;

    /// `a * b + c * d`.
    #[inline(always)]
    fn dot2<L: Lane>(a: L, b: L, c: L, d: L) -> L {
        Self::mul_add(c, d, a * b)
    }

    /// `a * b - c * d` (a component of a cross product, a 2x2 determinant).
    #[inline(always)]
    fn diff<L: Lane>(a: L, b: L, c: L, d: L) -> L {
        Self::mul_add(a, b, -(c * d))
    }

    /// `a0 * b0 + a1 * b1 + a2 * b2`, summed left to right.
    #[inline(always)]
    fn dot3<L: Lane>(a: [L; 3], b: [L; 3]) -> L {
        Self::mul_add(a[2], b[2], Self::mul_add(a[1], b[1], a[0] * b[0]))
    }

    /// `m v` for a symmetric 3x3 `m` given by its lower triangle `[00, 10, 20, 11, 21, 22]`.
    #[inline(always)]
    fn sym_mul<L: Lane>(m: &[L; 6], v: [L; 3]) -> [L; 3] {
        [
            Self::dot3([m[0], m[1], m[2]], v),
            Self::dot3([m[1], m[3], m[4]], v),
            Self::dot3([m[2], m[4], m[5]], v),
        ]
    }

    /// The cross product `a x b`.
    #[inline(always)]
    fn cross<L: Lane>(a: [L; 3], b: [L; 3]) -> [L; 3] {
        [
            Self::diff(a[1], b[2], a[2], b[1]),
            Self::diff(a[2], b[0], a[0], b[2]),
            Self::diff(a[0], b[1], a[1], b[0]),
        ]
    }
}

/// Plain IEEE arithmetic: every product and sum rounded (the portable path).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Plain;

impl Arith for Plain {
    #[inline(always)]
    fn mul_add<L: Lane>(a: L, b: L, c: L) -> L {
        L::mul_add_plain(a, b, c)
    }
}

/// Fused multiply-add, one rounding per `a * b + c` (the path for CPUs with FMA).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Fused;

impl Arith for Fused {
    #[inline(always)]
    fn mul_add<L: Lane>(a: L, b: L, c: L) -> L {
        L::mul_add_fused(a, b, c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_is_the_written_expression_and_fused_rounds_once() {
        // 1 + 2^-30 squared is 1 + 2^-29 + 2^-60: the last term is lost by a rounded
        // product and kept by a fused one.
        let a = 1.0 + 2f64.powi(-30);
        let c = -(1.0 + 2f64.powi(-29));
        assert_eq!(Plain::mul_add(a, a, c), 0.0);
        assert_eq!(Fused::mul_add(a, a, c), 2f64.powi(-60));
        let (x, y) = ([0.3, -1.7, 2.9], [1.1, 0.4, -0.6]);
        assert_eq!(Plain::dot3(x, y), x[0] * y[0] + x[1] * y[1] + x[2] * y[2]);
        assert_eq!(
            Plain::dot2(x[0], y[0], x[1], y[1]),
            x[0] * y[0] + x[1] * y[1]
        );
        assert_eq!(
            Plain::diff(x[0], y[0], x[1], y[1]),
            x[0] * y[0] - x[1] * y[1]
        );
        let c = Plain::cross(x, y);
        assert_eq!(c[1], x[2] * y[0] - x[0] * y[2]);
        for (p, f) in c.iter().zip(Fused::cross(x, y)) {
            assert!((p - f).abs() <= 4.0 * f64::EPSILON * p.abs().max(1.0));
        }
    }
}
