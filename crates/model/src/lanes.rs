//! The number types the model's hot path is written over: one `f64` (one evaluation), or
//! [`F64x4`], four `f64` side by side (four independent evaluations in SIMD lanes).
//!
//! The hot path (`HotModel::sums`, `HotModel::solve_body` and the table-driven `sin_cos`) is
//! generic over a [`Lane`] as well as over its arithmetic ([`crate::arith::Arith`]). With
//! `f64` it is the scalar evaluation; with [`F64x4`] every operation is applied to each of
//! the four lanes in turn, so that lane `i` of a batched evaluation performs exactly the
//! operations of the scalar evaluation of lane `i`, in the same order: the results are equal
//! bit for bit (the tests check it). The branches of the scalar code (the singular mass
//! matrix, arguments outside the sine table's range, external forces that are zero) become
//! lane masks: a lane that fails does not change the others.
//!
//! **Choice:** [`F64x4`] is a plain `[f64; 4]` with element-wise operations, not
//! `std::arch` intrinsics (which would need `unsafe` everywhere) nor `std::simd` (not stable).
//! Inside the copy compiled for AVX2 and FMA (`crate::dispatch`) LLVM turns the element-wise
//! loops into one `ymm` instruction each. The portable copy does not use [`F64x4`]: its
//! `ModelX4` evaluates the four states in turn with the scalar code (SSE2 pairs took as many
//! instructions and ran slower).

use crate::arith::Arith;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A number of the hot path: `f64`, or four of them in lanes ([`F64x4`]).
pub(crate) trait Lane:
    nalgebra::Scalar
    + Copy
    + num_traits::Zero
    + num_traits::One
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    /// One truth value per lane.
    type Mask: Copy;
    /// Whether this is one `f64` (the scalar evaluation). Four lanes skip some of its early
    /// exits and branches (where, taken, they made LLVM evaluate the lanes one by one in
    /// scalar registers), with the same results in every lane.
    const SCALAR: bool;
    /// Every lane `v`.
    fn splat(v: f64) -> Self;
    /// `a * b + c`, two roundings, per lane.
    fn mul_add_plain(a: Self, b: Self, c: Self) -> Self;
    /// `a * b + c`, one rounding, per lane.
    fn mul_add_fused(a: Self, b: Self, c: Self) -> Self;
    /// The square root, per lane.
    fn sqrt(self) -> Self;
    /// `self > 0` per lane (false for NaN).
    fn gt_zero(self) -> Self::Mask;
    /// `self != 0` per lane (true for NaN).
    fn ne_zero(self) -> Self::Mask;
    /// `|self| <= limit` per lane (false for NaN).
    fn abs_le(self, limit: f64) -> Self::Mask;
    /// Lane-wise and.
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// Lane-wise or.
    fn or(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// Whether every lane is true.
    fn all(m: Self::Mask) -> bool;
    /// Whether some lane is true.
    fn any(m: Self::Mask) -> bool;
    /// Per lane: `a` where `m` is true, `b` elsewhere.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// The sine table's `[sin, cos]` at the index in the low 9 bits of each lane's
    /// `rounded` (`crate::trig`).
    fn table(rounded: Self) -> (Self, Self);
    /// `(sin x, cos x)` where some lane is outside the inline reduction's range (`inside`
    /// false): those lanes from the C library, the others as the inline code gives them.
    fn sin_cos_outside<K: Arith>(x: Self, inside: Self::Mask) -> (Self, Self);
}

impl Lane for f64 {
    type Mask = bool;
    const SCALAR: bool = true;
    #[inline(always)]
    fn splat(v: f64) -> f64 {
        v
    }
    #[inline(always)]
    fn mul_add_plain(a: f64, b: f64, c: f64) -> f64 {
        a * b + c
    }
    #[inline(always)]
    fn mul_add_fused(a: f64, b: f64, c: f64) -> f64 {
        a.mul_add(b, c)
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn gt_zero(self) -> bool {
        self > 0.0
    }
    #[inline(always)]
    fn ne_zero(self) -> bool {
        self != 0.0
    }
    #[inline(always)]
    fn abs_le(self, limit: f64) -> bool {
        self.abs() <= limit
    }
    #[inline(always)]
    fn and(a: bool, b: bool) -> bool {
        a & b
    }
    #[inline(always)]
    fn or(a: bool, b: bool) -> bool {
        a | b
    }
    #[inline(always)]
    fn all(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn select(m: bool, a: f64, b: f64) -> f64 {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn table(rounded: f64) -> (f64, f64) {
        let [s, c] = crate::trig_table::TABLE[(rounded.to_bits() & 511) as usize];
        (s, c)
    }
    #[inline(always)]
    fn sin_cos_outside<K: Arith>(x: f64, _inside: bool) -> (f64, f64) {
        crate::trig::sin_cos_libm(x)
    }
}

/// Column `k` of the sine table (`crate::trig_table::TABLE`).
const fn table_column(k: usize) -> [f64; 512] {
    let mut c = [0.0; 512];
    let mut i = 0;
    while i < 512 {
        c[i] = crate::trig_table::TABLE[i][k];
        i += 1;
    }
    c
}

/// The sines of the table, for the lanes' loads.
static SIN_TABLE: [f64; 512] = table_column(0);
/// The cosines of the table.
static COS_TABLE: [f64; 512] = table_column(1);

/// Four `f64` in lanes, operated on element-wise (see the module documentation); lane `l`
/// is `.0[l]`. Public as the entry of the states that the robot lockstep loops keep entry by
/// entry across four runs ([`crate::robot::RobotModelX4::forward_dynamics_packed_into`]):
/// aligned to 32 bytes, so that an entry of the four lanes is one aligned vector load.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C, align(32))]
pub struct F64x4(pub [f64; 4]);

impl F64x4 {
    /// `f` of each lane.
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> F64x4 {
        let a = self.0;
        F64x4([f(a[0]), f(a[1]), f(a[2]), f(a[3])])
    }

    /// `f` of each pair of lanes.
    #[inline(always)]
    fn zip(self, o: F64x4, f: impl Fn(f64, f64) -> f64) -> F64x4 {
        let (a, b) = (self.0, o.0);
        F64x4([f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2]), f(a[3], b[3])])
    }

    /// `f` of each lane, as a mask: all bits set where true, none where false.
    #[inline(always)]
    fn test(self, f: impl Fn(f64) -> bool) -> [u64; 4] {
        let a = self.0;
        let m = |v: f64| u64::from(f(v)).wrapping_neg();
        [m(a[0]), m(a[1]), m(a[2]), m(a[3])]
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $tra:ident, $fa:ident, $op:tt) => {
        impl $tr for F64x4 {
            type Output = F64x4;
            #[inline(always)]
            fn $f(self, o: F64x4) -> F64x4 {
                self.zip(o, |a, b| a $op b)
            }
        }
        impl $tra for F64x4 {
            #[inline(always)]
            fn $fa(&mut self, o: F64x4) {
                *self = self.zip(o, |a, b| a $op b);
            }
        }
    };
}
lane_op!(Add, add, AddAssign, add_assign, +);
lane_op!(Sub, sub, SubAssign, sub_assign, -);
lane_op!(Mul, mul, MulAssign, mul_assign, *);

impl Div for F64x4 {
    type Output = F64x4;
    #[inline(always)]
    fn div(self, o: F64x4) -> F64x4 {
        self.zip(o, |a, b| a / b)
    }
}

impl Neg for F64x4 {
    type Output = F64x4;
    #[inline(always)]
    fn neg(self) -> F64x4 {
        self.map(|a| -a)
    }
}

impl num_traits::Zero for F64x4 {
    #[inline(always)]
    fn zero() -> F64x4 {
        F64x4([0.0; 4])
    }
    fn is_zero(&self) -> bool {
        self.0 == [0.0; 4]
    }
}

impl num_traits::One for F64x4 {
    #[inline(always)]
    fn one() -> F64x4 {
        F64x4([1.0; 4])
    }
}

impl Lane for F64x4 {
    type Mask = [u64; 4];
    const SCALAR: bool = false;
    #[inline(always)]
    fn splat(v: f64) -> F64x4 {
        F64x4([v; 4])
    }
    #[inline(always)]
    fn mul_add_plain(a: F64x4, b: F64x4, c: F64x4) -> F64x4 {
        a * b + c
    }
    #[inline(always)]
    fn mul_add_fused(a: F64x4, b: F64x4, c: F64x4) -> F64x4 {
        let (a, b, c) = (a.0, b.0, c.0);
        F64x4([
            a[0].mul_add(b[0], c[0]),
            a[1].mul_add(b[1], c[1]),
            a[2].mul_add(b[2], c[2]),
            a[3].mul_add(b[3], c[3]),
        ])
    }
    #[inline(always)]
    fn sqrt(self) -> F64x4 {
        self.map(f64::sqrt)
    }
    #[inline(always)]
    fn gt_zero(self) -> [u64; 4] {
        self.test(|a| a > 0.0)
    }
    #[inline(always)]
    fn ne_zero(self) -> [u64; 4] {
        self.test(|a| a != 0.0)
    }
    #[inline(always)]
    fn abs_le(self, limit: f64) -> [u64; 4] {
        self.test(|a| a.abs() <= limit)
    }
    #[inline(always)]
    fn and(a: [u64; 4], b: [u64; 4]) -> [u64; 4] {
        [a[0] & b[0], a[1] & b[1], a[2] & b[2], a[3] & b[3]]
    }
    #[inline(always)]
    fn or(a: [u64; 4], b: [u64; 4]) -> [u64; 4] {
        [a[0] | b[0], a[1] | b[1], a[2] | b[2], a[3] | b[3]]
    }
    #[inline(always)]
    fn all(m: [u64; 4]) -> bool {
        m[0] & m[1] & m[2] & m[3] != 0
    }
    #[inline(always)]
    fn any(m: [u64; 4]) -> bool {
        m[0] | m[1] | m[2] | m[3] != 0
    }
    #[inline(always)]
    fn select(m: [u64; 4], a: F64x4, b: F64x4) -> F64x4 {
        // A bitwise blend: the lanes' bits unchanged.
        let (a, b) = (a.0, b.0);
        F64x4(std::array::from_fn(|i| {
            f64::from_bits((a[i].to_bits() & m[i]) | (b[i].to_bits() & !m[i]))
        }))
    }
    #[inline(always)]
    fn table(rounded: F64x4) -> (F64x4, F64x4) {
        let j = rounded.0.map(|r| (r.to_bits() & 511) as usize);
        (
            F64x4(j.map(|j| SIN_TABLE[j])),
            F64x4(j.map(|j| COS_TABLE[j])),
        )
    }
    #[cold]
    #[inline(never)]
    fn sin_cos_outside<K: Arith>(x: F64x4, inside: [u64; 4]) -> (F64x4, F64x4) {
        // Each lane as the scalar evaluation does it: the same operations, the same bits.
        let sc: [(f64, f64); 4] = std::array::from_fn(|i| {
            if inside[i] != 0 {
                crate::trig::sin_cos_with::<K, f64>(x.0[i])
            } else {
                crate::trig::sin_cos_libm(x.0[i])
            }
        });
        (F64x4(sc.map(|v| v.0)), F64x4(sc.map(|v| v.1)))
    }
}

/// The kinematics' number type for lanes (`crate::kinematics`' rotations of sines and
/// cosines): the operations per lane; `sin` and `cos` by the C library, per lane (not on a
/// hot path: the model's own are `crate::trig`'s).
impl crate::Real for F64x4 {
    #[inline(always)]
    fn c(v: f64) -> F64x4 {
        F64x4([v; 4])
    }
    fn sin(self) -> F64x4 {
        self.map(f64::sin)
    }
    fn cos(self) -> F64x4 {
        self.map(f64::cos)
    }
}
