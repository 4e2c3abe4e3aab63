//! `sin` and `cos` of one angle together, inlined, for the model's hot path.
//!
//! The five `sin_cos` of every model evaluation were an eighth of a simulation's time as
//! calls into the C library, and their long polynomial chains delayed everything after them.
//! This is the table-driven scheme of the fast C libraries:
//! - reduction `x = k pi/256 + r`, `|r| <= pi/512`, with `pi/256` split in three parts of
//!   33 significant bits each (Cody-Waite), so that `k * PI256_1` and `k * PI256_2` are exact
//!   for `|k| < 2^20`;
//! - a table of `sin` and `cos` at the 512 points `j pi/256` of the circle, correctly rounded
//!   and committed as constants (`trig_table.rs`, written by
//!   `cargo run -p uam-model --example gen_trig_table` in integer arithmetic), so that the
//!   results do not depend on the platform's C library;
//! - short Taylor polynomials for `sin r` and `cos r - 1` (truncation below `1e-22`), and the
//!   addition formulas written as the table value plus a small correction.
//!
//! The polynomials and the correction are written in the hot path's arithmetic
//! ([`Arith`]): plain, or fused multiply-adds in the FMA path.
//!
//! Accuracy for `|x| <= 8192`: the results agree with the C library's within 2 ulp in both
//! arithmetics (the tests check this on a dense grid and at random arguments). Outside that range, and for
//! infinite or NaN arguments, it defers to [`f64::sin_cos`].

use crate::arith::Arith;
use crate::lanes::Lane;

/// Largest `|x|` handled by the inline reduction (`|k| < 2^20` keeps `k * PI256_1` exact).
const REDUCTION_LIMIT: f64 = 8192.0;

/// `256 / pi`.
const STEPS_PER_RAD: f64 = 256.0 / std::f64::consts::PI;
/// First 33 bits of `pi/256`: fdlibm's `pio2_1` (`1.57079632673412561417`), the first 33
/// bits of `pi/2`, divided by 128 exactly.
const PI256_1: f64 = f64::from_bits(0x3FF9_21FB_5440_0000) / 128.0;
/// The next 33 bits of `pi/256` (fdlibm's `pio2_2`, `6.07710050630396597660e-11`, / 128).
const PI256_2: f64 = f64::from_bits(0x3DD0_B461_1A60_0000) / 128.0;
/// The next 33 bits (fdlibm's `pio2_3`, `2.02226624871116645580e-21`, / 128); the rest,
/// `7e-34`, is below what matters at `|k| < 2^20`.
const PI256_3: f64 = f64::from_bits(0x3BA3_198A_2E00_0000) / 128.0;
/// `1.5 * 2^52`: adding and subtracting it rounds to the nearest integer (ties to even).
const ROUNDER: f64 = 6_755_399_441_055_744.0;

// Taylor coefficients of sin r = r + r^3 (S3 + r^2 (S5 + r^2 S7)) and
// cos r - 1 = r^2 (-1/2 + r^2 (C4 + r^2 C6)); at |r| <= pi/512 the next terms are < 1e-22.
const S3: f64 = -1.0 / 6.0;
const S5: f64 = 1.0 / 120.0;
const S7: f64 = -1.0 / 5040.0;
const C4: f64 = 1.0 / 24.0;
const C6: f64 = -1.0 / 720.0;

/// Arguments outside the table's range: the C library (rare, kept out of the hot code).
#[cold]
#[inline(never)]
pub(crate) fn sin_cos_libm(x: f64) -> (f64, f64) {
    x.sin_cos()
}

/// `(sin x, cos x)` for an angle `x` (rad) in each lane of `L`, in the arithmetic `K` of the
/// hot path (plain, or fused in the FMA path). See the module documentation for accuracy.
/// Lanes outside the inline reduction's range go to the C library one by one
/// ([`Lane::sin_cos_outside`]); every other lane gets what its scalar evaluation gives.
#[inline(always)]
pub(crate) fn sin_cos_with<K: Arith, L: Lane>(x: L) -> (L, L) {
    let inside = x.abs_le(REDUCTION_LIMIT);
    // One `f64` branches to the C library first; four lanes after the inline code (fewer
    // values live across the branch), which the lanes outside the range then replace.
    if L::SCALAR && !L::all(inside) {
        return L::sin_cos_outside::<K>(x, inside);
    }
    // k = round(x 256/pi), exact since |x 256/pi| < 2^51; the low bits of the rounded sum
    // are k itself in two's complement (the sum's ulp is 1), which gives the table index.
    let rounded = x * L::splat(STEPS_PER_RAD) + L::splat(ROUNDER);
    let k = rounded - L::splat(ROUNDER);
    let (sj, cj) = L::table(rounded);
    // Each k * PI256_i is exact, so fusing the products changes nothing here.
    let r = ((x - k * L::splat(PI256_1)) - k * L::splat(PI256_2)) - k * L::splat(PI256_3);
    let z = r * r;
    let c = L::splat;
    let sin_r = K::mul_add(r * z, K::mul_add(z, K::mul_add(z, c(S7), c(S5)), c(S3)), r);
    let cos_r_m1 = z * K::mul_add(z, K::mul_add(z, c(C6), c(C4)), c(-0.5));
    let sc = (
        sj + K::dot2(sj, cos_r_m1, cj, sin_r),
        cj + K::diff(cj, cos_r_m1, sj, sin_r),
    );
    if !L::SCALAR && !L::all(inside) {
        return L::sin_cos_outside::<K>(x, inside);
    }
    sc
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arith::{Fused, Plain};
    use crate::trig_table::TABLE;
    use proptest::prelude::*;

    /// The plain evaluation.
    fn sin_cos(x: f64) -> (f64, f64) {
        sin_cos_with::<Plain, f64>(x)
    }

    /// Distance in units in the last place of the reference (measured against the ulp of
    /// 2^-30 below |ref| = 2^-30, where the value is the angle itself to that precision).
    fn ulps(got: f64, reference: f64) -> f64 {
        let scale = reference.abs().max(2f64.powi(-30));
        let ulp = f64::EPSILON * 2f64.powi(scale.log2().floor() as i32);
        (got - reference).abs() / ulp
    }

    /// The larger of the distances (ulps) of the plain and the fused evaluation from the C
    /// library, for `sin` and `cos`.
    fn check(x: f64) -> (f64, f64) {
        let (s, c) = sin_cos(x);
        let (sf, cf) = sin_cos_with::<Fused, f64>(x);
        let (rs, rc) = (x.sin(), x.cos());
        (ulps(s, rs).max(ulps(sf, rs)), ulps(c, rc).max(ulps(cf, rc)))
    }

    #[test]
    fn agrees_with_the_c_library_on_a_dense_grid() {
        let mut worst = (0.0f64, 0.0f64);
        let n = 400_000;
        for i in 0..=n {
            let x = -10.0 + 20.0 * i as f64 / n as f64;
            let (es, ec) = check(x);
            worst = (worst.0.max(es), worst.1.max(ec));
        }
        assert!(worst.0 <= 2.0 && worst.1 <= 2.0, "worst ulps {worst:?}");
    }

    #[test]
    fn the_three_parts_sum_to_pi_over_256() {
        // Each part has at most 33 significant bits (so k * part is exact for |k| < 2^20)...
        for p in [PI256_1, PI256_2, PI256_3] {
            assert_eq!(
                p.to_bits() & ((1u64 << 20) - 1),
                0,
                "{p:e} has more than 33 bits"
            );
        }
        // ...and together they are pi/256 (to far below an ulp of it).
        let sum = PI256_1 + (PI256_2 + PI256_3);
        assert_eq!(sum, std::f64::consts::PI / 256.0);
    }

    #[test]
    fn table_is_exact_to_an_ulp() {
        for (j, [s, c]) in TABLE.iter().enumerate() {
            let t = j as f64 * std::f64::consts::PI / 256.0;
            // fl(j pi/256) differs from j pi/256 by at most half an ulp of t.
            let slack = 0.5 * f64::EPSILON * t.max(1.0);
            assert!(
                (s - t.sin()).abs() <= slack + f64::EPSILON,
                "sin at j = {j}"
            );
            assert!(
                (c - t.cos()).abs() <= slack + f64::EPSILON,
                "cos at j = {j}"
            );
        }
    }

    #[test]
    fn exact_at_special_points_and_defers_outside_its_range() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        let (s, c) = sin_cos(-0.0);
        assert!(s == 0.0 && c == 1.0);
        for x in [
            std::f64::consts::FRAC_PI_2,
            std::f64::consts::PI,
            -std::f64::consts::FRAC_PI_2,
            3.0 * std::f64::consts::FRAC_PI_4,
            1e-300,
            std::f64::consts::PI / 512.0,
            REDUCTION_LIMIT,
            -REDUCTION_LIMIT,
        ] {
            let (es, ec) = check(x);
            assert!(es <= 2.0 && ec <= 2.0, "x = {x}: {es} {ec} ulps");
        }
        assert_eq!(sin_cos(1e7), 1e7f64.sin_cos());
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sin_cos(f64::INFINITY);
        assert!(s.is_nan() && c.is_nan());
    }

    /// Double-double numbers `hi + lo` (`|lo| <= ulp(hi) / 2`), about 106 bits: enough to
    /// decide the rounding of the table's entries. Exact products by `f64::mul_add`.
    #[derive(Debug, Clone, Copy)]
    struct Dd(f64, f64);

    impl Dd {
        fn from(v: f64) -> Dd {
            Dd(v, 0.0)
        }
        /// Knuth's two-sum, then renormalized.
        fn add(self, o: Dd) -> Dd {
            let s = self.0 + o.0;
            let bb = s - self.0;
            let e = (self.0 - (s - bb)) + (o.0 - bb);
            let e = e + self.1 + o.1;
            let hi = s + e;
            Dd(hi, e - (hi - s))
        }
        fn neg(self) -> Dd {
            Dd(-self.0, -self.1)
        }
        fn mul(self, o: Dd) -> Dd {
            let p = self.0 * o.0;
            let e = self.0.mul_add(o.0, -p) + (self.0 * o.1 + self.1 * o.0);
            let hi = p + e;
            Dd(hi, e - (hi - p))
        }
        /// Division by a small integer `n` (exact in f64): long division in two steps.
        fn div(self, n: f64) -> Dd {
            let q1 = self.0 / n;
            let r = self.add(Dd(q1, 0.0).mul(Dd::from(n)).neg());
            let q2 = (r.0 + r.1) / n;
            Dd::from(q1).add(Dd::from(q2))
        }
    }

    /// `pi` in three parts: the f64 nearest to it, then the nearest to the remainders
    /// (the constants of the QD library).
    const PI_PARTS: [f64; 3] = [
        std::f64::consts::PI,
        1.224_646_799_147_353_2e-16,
        -2.994_769_809_718_339_7e-33,
    ];

    /// `i pi/256` in double-double (`i pi_k` is exact or rounded once, below 1e-32).
    fn angle(i: u32) -> Dd {
        let i = f64::from(i);
        let p = |k: usize| {
            Dd(
                i * PI_PARTS[k],
                (i).mul_add(PI_PARTS[k], -(i * PI_PARTS[k])),
            )
        };
        p(0).add(p(1)).add(p(2)).div(256.0)
    }

    /// `(sin x, cos x)` of a double-double `0 <= x <= pi/4` by Taylor series, the terms
    /// summed from the smallest up.
    fn dd_sin_cos(x: Dd) -> (Dd, Dd) {
        let x2 = x.mul(x);
        let series = |first: Dd, start: u32| {
            let mut terms = vec![first];
            let mut n = start;
            while terms.last().is_some_and(|t| t.0.abs() > 1e-40) {
                let next = terms[terms.len() - 1]
                    .mul(x2)
                    .div(f64::from((n + 1) * (n + 2)))
                    .neg();
                terms.push(next);
                n += 2;
            }
            terms.iter().rev().fold(Dd::from(0.0), |acc, t| acc.add(*t))
        };
        (series(x, 1), series(Dd::from(1.0), 0))
    }

    /// Checks that `got` is the f64 nearest to `v`: within half the spacing of the floats
    /// around it, widened by `1e-30 |v|` for a value that close to a tie (the
    /// double-double's own error). Returns the distance in units of that spacing.
    fn rounding_error(got: f64, v: Dd) -> f64 {
        if v.0 == 0.0 {
            assert_eq!(got, 0.0);
            return 0.0;
        }
        let d = Dd::from(got).add(v.neg());
        let d = d.0 + d.1;
        // Spacing on the side of v: below a power of two it halves.
        let mut spacing = f64::EPSILON * 2f64.powi(got.abs().log2().floor() as i32);
        if got.abs().log2().fract() == 0.0 && v.0.abs() < got.abs() {
            spacing *= 0.5;
        }
        assert!(
            d.abs() <= 0.5 * spacing + 1e-30 * v.0.abs(),
            "{got:e} is not the nearest f64 to {:e} + {:e}",
            v.0,
            v.1
        );
        d.abs() / spacing
    }

    #[test]
    fn the_parts_of_pi_are_its_expansion() {
        // sin(fl(pi)) = sin(pi - fl(pi)) to 1e-48: the first remainder, correctly rounded.
        assert_eq!(PI_PARTS[0].sin(), PI_PARTS[1]);
        // The double-double pi agrees with the reduction constants of sin_cos (pi/256 in
        // three parts of 33 bits) to their own precision.
        let pi = Dd::from(PI_PARTS[0])
            .add(Dd::from(PI_PARTS[1]))
            .add(Dd::from(PI_PARTS[2]));
        let mine = Dd::from(PI256_1)
            .add(Dd::from(PI256_2))
            .add(Dd::from(PI256_3))
            .mul(Dd::from(256.0));
        let d = pi.add(mine.neg());
        assert!((d.0 + d.1).abs() < 1e-30, "{d:?}");
        // And sin^2 + cos^2 = 1 in double-double at a few angles.
        for i in [1, 17, 64] {
            let (s, c) = dd_sin_cos(angle(i));
            let one = s.mul(s).add(c.mul(c)).add(Dd::from(-1.0));
            assert!((one.0 + one.1).abs() < 1e-30, "i = {i}: {one:?}");
        }
    }

    #[test]
    fn table_is_correctly_rounded() {
        let mut worst = 0.0f64;
        for (j, [s, c]) in TABLE.iter().enumerate() {
            // j pi/256 = q pi/2 + i pi/256 with i < 128; then the octant symmetry.
            let (q, i) = (j / 128, (j % 128) as u32);
            let (si, ci) = if i <= 64 {
                dd_sin_cos(angle(i))
            } else {
                let (s, c) = dd_sin_cos(angle(128 - i));
                (c, s)
            };
            let (rs, rc) = match q {
                0 => (si, ci),
                1 => (ci, si.neg()),
                2 => (si.neg(), ci.neg()),
                _ => (ci.neg(), si),
            };
            worst = worst
                .max(rounding_error(*s, rs))
                .max(rounding_error(*c, rc));
        }
        assert!(worst <= 0.5 + 1e-9, "worst {worst}");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4000))]
        #[test]
        fn agrees_with_the_c_library_at_random(x in -REDUCTION_LIMIT..REDUCTION_LIMIT) {
            let (es, ec) = check(x);
            prop_assert!(es <= 2.0 && ec <= 2.0, "x = {}: {} {} ulps", x, es, ec);
        }

        #[test]
        fn agrees_with_the_c_library_at_small_angles(x in -1.0f64..1.0) {
            let (es, ec) = check(x);
            prop_assert!(es <= 2.0 && ec <= 2.0, "x = {}: {} {} ulps", x, es, ec);
        }
    }
}
