//! `sin` and `cos` of one angle together, inlined, for the model's hot path.
//!
//! The five `sin_cos` of every model evaluation were an eighth of a simulation's time as
//! calls into the C library, and their long polynomial chains delayed everything after them.
//! This is the table-driven scheme of the fast C libraries:
//! - reduction `x = k pi/256 + r`, `|r| <= pi/512`, with `pi/256` split in three parts of
//!   33 significant bits each (Cody-Waite), so that `k * PI256_1` and `k * PI256_2` are exact
//!   for `|k| < 2^20`;
//! - a table of `sin` and `cos` at the 512 points `j pi/256` of the circle (built once, to
//!   within an ulp, from the C library with the rounding of `j pi/256` corrected);
//! - short Taylor polynomials for `sin r` and `cos r - 1` (truncation below `1e-22`), and the
//!   addition formulas written as the table value plus a small correction.
//!
//! Accuracy for `|x| <= 8192`: the results agree with the C library's within 2 ulp (the
//! tests check this on a dense grid and at random arguments). Outside that range, and for
//! infinite or NaN arguments, it defers to [`f64::sin_cos`].

use std::sync::LazyLock;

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

/// `[sin, cos]` of `j pi/256` for `j = 0..512`.
static TABLE: LazyLock<[[f64; 2]; 512]> = LazyLock::new(build_table);

fn build_table() -> [[f64; 2]; 512] {
    // First quadrant from the C library at theta = fl(j pi/256), corrected by the rounding
    // delta = j pi/256 - theta (|delta| < 1e-16, so first order is exact to 1e-33).
    let mut quarter = [[0.0f64; 2]; 128];
    for (i, e) in quarter.iter_mut().enumerate() {
        let j = i as f64;
        let hi = j * PI256_1; // exact
        let lo = j * PI256_2 + j * PI256_3;
        let theta = hi + lo;
        let delta = (hi - theta) + lo;
        let (s, c) = theta.sin_cos();
        *e = [s + delta * c, c - delta * s];
    }
    // The other quadrants by the exact symmetries sin(q pi/2 + t), cos(q pi/2 + t).
    let mut t = [[0.0f64; 2]; 512];
    for (j, e) in t.iter_mut().enumerate() {
        let [s, c] = quarter[j % 128];
        *e = match j / 128 {
            0 => [s, c],
            1 => [c, -s],
            2 => [-s, -c],
            _ => [-c, s],
        };
    }
    t
}

/// Arguments outside the table's range: the C library (rare, kept out of the hot code).
#[cold]
#[inline(never)]
fn sin_cos_libm(x: f64) -> (f64, f64) {
    x.sin_cos()
}

/// `(sin x, cos x)` for an angle `x` (rad). See the module documentation for accuracy.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if !(x.abs() <= REDUCTION_LIMIT) {
        return sin_cos_libm(x);
    }
    // k = round(x 256/pi), exact since |x 256/pi| < 2^51; the low bits of the rounded sum
    // are k itself in two's complement (the sum's ulp is 1), which gives the table index.
    let rounded = x * STEPS_PER_RAD + ROUNDER;
    let k = rounded - ROUNDER;
    let index = (rounded.to_bits() & 511) as usize;
    let r = ((x - k * PI256_1) - k * PI256_2) - k * PI256_3;
    let z = r * r;
    let sin_r = r + (r * z) * (S3 + z * (S5 + z * S7));
    let cos_r_m1 = z * (-0.5 + z * (C4 + z * C6));
    let [sj, cj] = TABLE[index];
    (
        sj + (sj * cos_r_m1 + cj * sin_r),
        cj + (cj * cos_r_m1 - sj * sin_r),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Distance in units in the last place of the reference (measured against the ulp of
    /// 2^-30 below |ref| = 2^-30, where the value is the angle itself to that precision).
    fn ulps(got: f64, reference: f64) -> f64 {
        let scale = reference.abs().max(2f64.powi(-30));
        let ulp = f64::EPSILON * 2f64.powi(scale.log2().floor() as i32);
        (got - reference).abs() / ulp
    }

    fn check(x: f64) -> (f64, f64) {
        let (s, c) = sin_cos(x);
        (ulps(s, x.sin()), ulps(c, x.cos()))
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
