//! Writes `crates/model/src/trig_table.rs`: `sin` and `cos` of `j pi/256`, `j = 0..512`,
//! correctly rounded to `f64`, as bit patterns (the table of the model's inline `sin_cos`).
//!
//! ```text
//! cargo run -p uam-model --example gen_trig_table > crates/model/src/trig_table.rs
//! ```
//!
//! The values are computed in fixed point with 320 fractional bits (plain integer
//! arithmetic, no floating point and no C library): `pi` by Machin's formula
//! `pi = 16 atan(1/5) - 4 atan(1/239)`, then the Taylor series of `sin` and `cos` at
//! `i pi/256` for `i = 0..=64` (the first octant), the rest of the circle by the exact
//! symmetries. Each value is rounded to the nearest `f64` (ties to even) from its exact
//! binary expansion; the program stops if a value lies too close to a tie to decide.
//! The crate's tests check every entry against an independent double-double evaluation.

use std::cmp::Ordering;
use std::fmt::Write as _;

/// 64-bit limbs, least significant first; the top limb is the integer part.
const LIMBS: usize = 6;
/// Fractional limbs (320 bits).
const FRAC: usize = LIMBS - 1;

/// A non-negative fixed-point number `sum limb[i] 2^(64 (i - FRAC))`.
#[derive(Clone, Copy, PartialEq, Eq)]
struct Fixed([u64; LIMBS]);

impl Fixed {
    const ZERO: Fixed = Fixed([0; LIMBS]);

    fn int(v: u64) -> Fixed {
        let mut l = [0; LIMBS];
        l[FRAC] = v;
        Fixed(l)
    }

    fn is_zero(&self) -> bool {
        self.0.iter().all(|&l| l == 0)
    }

    fn add(&self, o: &Fixed) -> Fixed {
        let mut out = [0; LIMBS];
        let mut carry = 0u128;
        for i in 0..LIMBS {
            let s = self.0[i] as u128 + o.0[i] as u128 + carry;
            out[i] = s as u64;
            carry = s >> 64;
        }
        assert_eq!(carry, 0, "overflow");
        Fixed(out)
    }

    /// `self - o`, for `self >= o`.
    fn sub(&self, o: &Fixed) -> Fixed {
        assert!(self.cmp_mag(o) != Ordering::Less, "negative difference");
        let mut out = [0; LIMBS];
        let mut borrow = 0i128;
        for i in 0..LIMBS {
            let mut d = self.0[i] as i128 - o.0[i] as i128 - borrow;
            borrow = 0;
            if d < 0 {
                d += 1i128 << 64;
                borrow = 1;
            }
            out[i] = d as u64;
        }
        Fixed(out)
    }

    fn cmp_mag(&self, o: &Fixed) -> Ordering {
        for i in (0..LIMBS).rev() {
            match self.0[i].cmp(&o.0[i]) {
                Ordering::Equal => continue,
                other => return other,
            }
        }
        Ordering::Equal
    }

    fn mul_small(&self, k: u64) -> Fixed {
        let mut out = [0; LIMBS];
        let mut carry = 0u128;
        for i in 0..LIMBS {
            let p = self.0[i] as u128 * k as u128 + carry;
            out[i] = p as u64;
            carry = p >> 64;
        }
        assert_eq!(carry, 0, "overflow");
        Fixed(out)
    }

    /// `self / k`, truncated.
    fn div_small(&self, k: u64) -> Fixed {
        let mut out = [0; LIMBS];
        let mut rem = 0u128;
        for i in (0..LIMBS).rev() {
            let cur = (rem << 64) | self.0[i] as u128;
            out[i] = (cur / k as u128) as u64;
            rem = cur % k as u128;
        }
        Fixed(out)
    }

    /// `self * o`, truncated to the fixed point.
    fn mul(&self, o: &Fixed) -> Fixed {
        let mut wide = [0u128; 2 * LIMBS + 1];
        for i in 0..LIMBS {
            for j in 0..LIMBS {
                let p = self.0[i] as u128 * o.0[j] as u128;
                wide[i + j] += p & u64::MAX as u128;
                wide[i + j + 1] += p >> 64;
            }
        }
        // Normalize the carries, then drop the FRAC lowest limbs.
        let mut limbs = [0u64; 2 * LIMBS + 1];
        let mut carry = 0u128;
        for (k, w) in wide.iter().enumerate() {
            let s = w + carry;
            limbs[k] = s as u64;
            carry = s >> 64;
        }
        let mut out = [0; LIMBS];
        out.copy_from_slice(&limbs[FRAC..FRAC + LIMBS]);
        assert!(limbs[FRAC + LIMBS..].iter().all(|&l| l == 0), "overflow");
        Fixed(out)
    }

    /// Bit `b` counted from the least significant bit of the lowest limb.
    fn bit(&self, b: usize) -> bool {
        (self.0[b / 64] >> (b % 64)) & 1 == 1
    }

    /// The nearest `f64` (ties to even). Panics if the value is within `2^-300` (relative)
    /// of a tie, where the truncation errors of the computation could decide the rounding.
    fn to_f64(self) -> f64 {
        if self.is_zero() {
            return 0.0;
        }
        let top = (0..LIMBS * 64)
            .rev()
            .find(|&b| self.bit(b))
            .expect("nonzero");
        // Value = mantissa (53 bits from `top` down) * 2^(top - 52 - 64 FRAC) + rest.
        let low = top - 52;
        let mut mant: u64 = 0;
        for b in (low..=top).rev() {
            mant = (mant << 1) | self.bit(b) as u64;
        }
        // The bits below the mantissa: the first is the half, the others decide ties.
        let half = self.bit(low - 1);
        let below: Vec<bool> = (0..low - 1).rev().map(|b| self.bit(b)).collect();
        let guard = 20; // the last 20 of the 320 fractional bits carry the truncation errors
        let sure = &below[..below.len().saturating_sub(guard)];
        let rest_nonzero = below.iter().any(|&b| b);
        if half {
            assert!(
                sure.iter().any(|&b| b),
                "value within 2^-300 of a tie, cannot round it"
            );
        } else {
            assert!(
                !sure.iter().all(|&b| b),
                "value within 2^-300 of a tie, cannot round it"
            );
        }
        let round_up = half && (rest_nonzero || mant & 1 == 1);
        let mant = mant + round_up as u64;
        let exp = low as i32 - 64 * FRAC as i32;
        mant as f64 * 2f64.powi(exp)
    }
}

/// `atan(1/n)` by its series `sum (-1)^k / ((2k + 1) n^(2k + 1))`.
fn atan_inv(n: u64) -> Fixed {
    let mut power = Fixed::int(1).div_small(n); // 1 / n^(2k+1)
    let (mut pos, mut neg) = (Fixed::ZERO, Fixed::ZERO);
    let mut k = 0u64;
    while !power.is_zero() {
        let term = power.div_small(2 * k + 1);
        if k.is_multiple_of(2) {
            pos = pos.add(&term);
        } else {
            neg = neg.add(&term);
        }
        power = power.div_small(n * n);
        k += 1;
    }
    pos.sub(&neg)
}

/// `(sin x, cos x)` by their Taylor series, for `0 <= x <= 1`.
fn sin_cos(x: &Fixed) -> (Fixed, Fixed) {
    let x2 = x.mul(x);
    let series = |first: Fixed, start: u64| {
        let (mut pos, mut neg) = (Fixed::ZERO, Fixed::ZERO);
        let mut term = first; // x^n / n!
        let mut n = start;
        let mut k = 0u64;
        while !term.is_zero() {
            if k.is_multiple_of(2) {
                pos = pos.add(&term);
            } else {
                neg = neg.add(&term);
            }
            term = term.mul(&x2).div_small((n + 1) * (n + 2));
            n += 2;
            k += 1;
        }
        pos.sub(&neg)
    };
    (series(*x, 1), series(Fixed::int(1), 0))
}

fn main() {
    let pi = atan_inv(5).mul_small(16).sub(&atan_inv(239).mul_small(4));
    // First octant, i = 0..=64: x = i pi/256 <= pi/4.
    let octant: Vec<(f64, f64)> = (0..=64u64)
        .map(|i| {
            let (s, c) = sin_cos(&pi.mul_small(i).div_small(256));
            (s.to_f64(), c.to_f64())
        })
        .collect();
    // First quadrant by sin(pi/2 - t) = cos t, then the others as the model's table had
    // them: [sin, cos] of q pi/2 + t is [c, -s], [-s, -c], [-c, s] for q = 1, 2, 3.
    let quarter: Vec<[f64; 2]> = (0..128)
        .map(|j| {
            if j <= 64 {
                let (s, c) = octant[j];
                [s, c]
            } else {
                let (s, c) = octant[128 - j];
                [c, s]
            }
        })
        .collect();
    let mut src = String::new();
    src.push_str(
        "//! `[sin, cos]` of `j pi/256` for `j = 0..512`, correctly rounded, as `f64` bit patterns.\n\
         //!\n\
         //! Generated by `cargo run -p uam-model --example gen_trig_table` (fixed-point\n\
         //! arithmetic, no C library); do not edit. The tests of `trig` check every entry.\n\n",
    );
    src.push_str("/// `[sin, cos]` of `j pi/256` (bit patterns of `f64`), `j = 0..512`.\n");
    src.push_str("#[rustfmt::skip]\n");
    src.push_str("pub(crate) static TABLE: [[f64; 2]; 512] = [\n");
    for j in 0..512 {
        let [s, c] = quarter[j % 128];
        let [s, c] = match j / 128 {
            0 => [s, c],
            1 => [c, -s],
            2 => [-s, -c],
            _ => [-c, s],
        };
        writeln!(
            src,
            "    [f64::from_bits(0x{:016X}), f64::from_bits(0x{:016X})], // {j}",
            s.to_bits(),
            c.to_bits()
        )
        .expect("writing to a string");
    }
    src.push_str("];\n");
    print!("{src}");
}
