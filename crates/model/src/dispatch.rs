//! Run-time choice of the hot path's code: the portable build, or a copy compiled for AVX2
//! and FMA with fused multiply-adds ([`crate::arith`]), where the CPU has them.
//!
//! The default build targets every x86-64 CPU (SSE2). The model's forward dynamics, about
//! 85 % of a simulation's time, is bound by the floating-point ports; on a CPU with FMA
//! (Intel Haswell, AMD Zen and later) its fused copy evaluates it about 1.3x faster (1.5x
//! fewer instructions), and a 60 s simulation runs about 1.15x faster (1.4x fewer
//! instructions; as measured on the development machine). The general robot model's forward
//! dynamics (`RobotModel::forward_by_links`, the articulated-body algorithm) has the same two
//! copies: 5.6 k instructions fused against 8.2 k portable on an 11-coordinate hexarotor.
//! Both copies come from the same generic source (`Model::forward_dynamics_with`,
//! `Model::forward_dynamics_wrench_with` and `Model::terms_with`, everything below them
//! `#[inline(always)]`); only the arithmetic differs, by rounding.
//!
//! The CPU is asked once (`is_x86_feature_detected!`), and the answer kept in an atomic:
//! a call costs one relaxed load and a predictable branch. Setting the environment
//! variable `UAM_NO_SIMD` (to anything but empty or `0`) before the first evaluation forces
//! the portable path, for comparisons and tests.
//!
//! This is the crate's only module with `unsafe` code: calling a function compiled with
//! `#[target_feature]` is `unsafe`, and sound only on a CPU that has the features.

use crate::actuation::BodyWrench;
use crate::arith::Plain;
use crate::dynamics::{
    terms_of_lanes, DynamicsTerms, LaneInputs, Lanes8, Model, ModelX4, SingularMassMatrix,
    TermsLanes, Vector8,
};
use crate::lanes::F64x4;
use crate::robot::model::Applied;
use crate::robot::{AppliedX4, DofVector, RobotInverseX4, RobotModel, RobotModelX4, Wrench};
use std::sync::atomic::{AtomicU8, Ordering};

/// Which copy of the hot path runs (see [`hot_path`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HotPath {
    /// Plain IEEE arithmetic, for every CPU (on x86-64, SSE2 only).
    Portable,
    /// AVX2 and fused multiply-adds (x86-64 CPUs that have them).
    Fma,
}

/// The environment variable that forces [`HotPath::Portable`] when set (not empty, not `0`).
pub const NO_SIMD_VAR: &str = "UAM_NO_SIMD";

/// Not asked yet, or the answer.
const UNKNOWN: u8 = 0;
const PORTABLE: u8 = 1;
const FMA: u8 = 2;

/// The cached answer of [`detect`].
static PATH: AtomicU8 = AtomicU8::new(UNKNOWN);

/// The copy of the hot path that this process runs: [`HotPath::Fma`] on an x86-64 CPU with
/// AVX2 and FMA unless [`NO_SIMD_VAR`] is set, [`HotPath::Portable`] otherwise. Decided at
/// the first call (of this or of a forward dynamics) and fixed for the process.
#[inline]
pub fn hot_path() -> HotPath {
    match PATH.load(Ordering::Relaxed) {
        FMA => HotPath::Fma,
        PORTABLE => HotPath::Portable,
        _ => detect(),
    }
}

/// Asks the CPU and the environment, once (a race between threads gives the same answer).
#[cold]
#[inline(never)]
fn detect() -> HotPath {
    let forced_off = std::env::var_os(NO_SIMD_VAR).is_some_and(|v| !v.is_empty() && v != "0");
    let path = if !forced_off && cpu_has_fma() {
        HotPath::Fma
    } else {
        HotPath::Portable
    };
    let code = match path {
        HotPath::Fma => FMA,
        HotPath::Portable => PORTABLE,
    };
    PATH.store(code, Ordering::Relaxed);
    path
}

/// Whether the CPU has what the fused copy is compiled for.
fn cpu_has_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// [`Model::forward_dynamics`] on the copy [`hot_path`] chose.
#[inline]
pub(crate) fn forward_dynamics(
    model: &Model,
    xi: &Vector8,
    xi_dot: &Vector8,
    forces: &Vector8,
) -> Result<Vector8, SingularMassMatrix> {
    #[cfg(target_arch = "x86_64")]
    if hot_path() == HotPath::Fma {
        // SAFETY: `hot_path` is `Fma` only when `is_x86_feature_detected!` found AVX2 and
        // FMA on this CPU, the features the function is compiled with.
        return unsafe { fma::forward_dynamics(model, xi, xi_dot, forces) };
    }
    model.forward_dynamics_with::<Plain>(xi, xi_dot, forces)
}

/// [`Model::forward_dynamics_wrench`] on the copy [`hot_path`] chose.
#[inline]
pub(crate) fn forward_dynamics_wrench(
    model: &Model,
    xi: &Vector8,
    xi_dot: &Vector8,
    wrench: &BodyWrench,
    tau: [f64; 2],
    external: &Vector8,
) -> Result<Vector8, SingularMassMatrix> {
    #[cfg(target_arch = "x86_64")]
    if hot_path() == HotPath::Fma {
        // SAFETY: as in `forward_dynamics`: the CPU has AVX2 and FMA.
        return unsafe { fma::forward_dynamics_wrench(model, xi, xi_dot, wrench, tau, external) };
    }
    model.forward_dynamics_wrench_with::<Plain>(xi, xi_dot, wrench, tau, external)
}

/// [`Model::terms`] on the copy [`hot_path`] chose.
#[inline]
pub(crate) fn terms(model: &Model, xi: &Vector8, xi_dot: &Vector8) -> DynamicsTerms {
    #[cfg(target_arch = "x86_64")]
    if hot_path() == HotPath::Fma {
        // SAFETY: as in `forward_dynamics`: the CPU has AVX2 and FMA.
        return unsafe { fma::terms(model, xi, xi_dot) };
    }
    model.terms_with::<Plain>(xi, xi_dot)
}

/// [`ModelX4::accelerations`] on the copy [`hot_path`] chose: four lanes in `ymm` registers
/// with fused multiply-adds, or, portable, the four scalar evaluations in turn.
#[inline]
pub(crate) fn accelerations_x4(
    model: &ModelX4,
    xi: &Lanes8,
    xi_dot: &Lanes8,
    inputs: &LaneInputs,
    acc: &mut Lanes8,
) -> [bool; 4] {
    #[cfg(target_arch = "x86_64")]
    if hot_path() == HotPath::Fma {
        // SAFETY: as in `forward_dynamics`: the CPU has AVX2 and FMA.
        return unsafe { fma::accelerations_x4(model, xi, xi_dot, inputs, acc) };
    }
    model.accelerations_each::<Plain>(xi, xi_dot, inputs, acc)
}

/// [`ModelX4::terms`] on the copy [`hot_path`] chose: four lanes in `ymm` registers with
/// fused multiply-adds, or, portable, the four scalar evaluations in turn.
#[inline]
pub(crate) fn terms_x4(model: &ModelX4, xi: &Lanes8, xi_dot: &Lanes8) -> [DynamicsTerms; 4] {
    #[cfg(target_arch = "x86_64")]
    if hot_path() == HotPath::Fma {
        // SAFETY: as in `forward_dynamics`: the CPU has AVX2 and FMA.
        let lanes = unsafe { fma::terms_x4(model, xi, xi_dot) };
        return terms_of_lanes(&lanes);
    }
    model.terms_each::<Plain>(xi, xi_dot)
}

/// [`RobotModel`]'s general forward dynamics (the articulated-body algorithm) on the copy
/// [`hot_path`] chose: plain arithmetic, or fused multiply-adds built for AVX2 and FMA
/// (the same generic source, `RobotModel::forward_by_links`).
#[inline]
pub(crate) fn robot_forward(
    model: &RobotModel,
    xi: &[f64],
    xi_dot: &[f64],
    applied: &Applied,
    out: &mut [f64],
) -> Result<(), SingularMassMatrix> {
    #[cfg(target_arch = "x86_64")]
    if hot_path() == HotPath::Fma {
        // SAFETY: as in `forward_dynamics`: the CPU has AVX2 and FMA.
        return unsafe { fma::robot_forward(model, xi, xi_dot, applied, out) };
    }
    robot_forward_plain(model, xi, xi_dot, applied, out)
}

/// [`robot_forward`]'s portable copy, a function of its own: inlined into the dispatch, its
/// stack frame (some kilobytes, probed page by page) was set up on every call of the fused
/// copy too.
#[inline(never)]
fn robot_forward_plain(
    model: &RobotModel,
    xi: &[f64],
    xi_dot: &[f64],
    applied: &Applied,
    out: &mut [f64],
) -> Result<(), SingularMassMatrix> {
    model.forward_by_links::<Plain>(xi, xi_dot, applied, out)
}

/// [`RobotModel::inverse_dynamics`]'s Newton-Euler pass on the copy [`hot_path`] chose:
/// in both copies plain arithmetic, the same operations in the same order (the compiler
/// fuses no product and sum), so the same bits; the copy for AVX2 has the wider registers
/// and three-operand instructions (fewer moves) where the CPU has them.
#[inline]
pub(crate) fn robot_inverse(
    model: &RobotModel,
    xi: &[f64],
    xi_dot: &[f64],
    xi_ddot: &[f64],
) -> DofVector {
    #[cfg(target_arch = "x86_64")]
    if hot_path() == HotPath::Fma {
        // SAFETY: as in `forward_dynamics`: the CPU has AVX2 (and FMA).
        return unsafe { fma::robot_inverse(model, xi, xi_dot, xi_ddot) };
    }
    robot_inverse_plain(model, xi, xi_dot, xi_ddot)
}

/// [`robot_inverse`]'s portable copy.
#[inline(never)]
fn robot_inverse_plain(
    model: &RobotModel,
    xi: &[f64],
    xi_dot: &[f64],
    xi_ddot: &[f64],
) -> DofVector {
    model.inverse_by_links(xi, xi_dot, xi_ddot)
}

/// [`RobotInverseX4::inverse_dynamics`] (inputs checked) on the copy [`hot_path`] chose:
/// on the copy built for AVX2 the four lanes together in `ymm` registers
/// (`RobotInverseX4::lanes`, plain arithmetic as [`robot_inverse`]), on the portable copy
/// one after the other by each model's own pass: the same bits.
#[inline]
pub(crate) fn robot_inverse_x4(x4: &RobotInverseX4, args: [[&[f64]; 4]; 3]) -> [DofVector; 4] {
    #[cfg(target_arch = "x86_64")]
    if hot_path() == HotPath::Fma {
        // SAFETY: as in `forward_dynamics`: the CPU has AVX2 (and FMA).
        return unsafe { fma::robot_inverse_x4(x4, args) };
    }
    robot_inverse_x4_plain(x4, args)
}

/// [`robot_inverse_x4`]'s portable copy.
#[inline(never)]
fn robot_inverse_x4_plain(x4: &RobotInverseX4, args: [[&[f64]; 4]; 3]) -> [DofVector; 4] {
    x4.each(args)
}

/// [`RobotModel::generalized_forces_from_wrench`] (after its checks) on the copy
/// [`hot_path`] chose, plain arithmetic in both as [`robot_inverse`]: the same bits.
#[inline]
pub(crate) fn robot_generalized_forces(
    model: &RobotModel,
    xi: &[f64],
    w: &Wrench,
    tau: &[f64],
) -> DofVector {
    #[cfg(target_arch = "x86_64")]
    if hot_path() == HotPath::Fma {
        // SAFETY: as in `forward_dynamics`: the CPU has AVX2 (and FMA).
        return unsafe { fma::robot_generalized_forces(model, xi, w, tau) };
    }
    robot_generalized_forces_plain(model, xi, w, tau)
}

/// [`robot_generalized_forces`]'s portable copy.
#[inline(never)]
fn robot_generalized_forces_plain(
    model: &RobotModel,
    xi: &[f64],
    w: &Wrench,
    tau: &[f64],
) -> DofVector {
    model.generalized_forces_unchecked(xi, w, tau)
}

/// [`RobotModelX4::forward_dynamics_wrench_into`] of four robots that run in lanes
/// ([`RobotModelX4::in_lanes`]), inputs checked: on the copy built for AVX2 and FMA the four
/// lanes together in `ymm` registers (`RobotModelX4::forward_lanes`), on the portable copy
/// one after the other by each model's own forward dynamics (as [`ModelX4`]'s portable copy).
#[inline]
pub(crate) fn robot_forward_x4(
    x4: &RobotModelX4,
    xi: &[F64x4],
    xi_dot: &[F64x4],
    applied: &AppliedX4,
    out: &mut [F64x4],
) -> [Result<(), SingularMassMatrix>; 4] {
    #[cfg(target_arch = "x86_64")]
    if hot_path() == HotPath::Fma {
        // SAFETY: as in `forward_dynamics`: the CPU has AVX2 and FMA.
        return unsafe { fma::robot_forward_x4(x4, xi, xi_dot, applied, out) };
    }
    x4.each(xi, xi_dot, applied, out)
}

/// A stage's state of an RK4 step of four robot states of `S = 2 d` entries, entry by entry
/// across the lanes (`x[i][l]` entry `i` of lane `l`: the robot lockstep loop's layout):
/// `next = x + k a` entry by entry, `k` the derivative at the state `at` (its first half the
/// second half of `at`, its second half that of `rate`), on the copy [`hot_path`] chose:
/// plain products and sums in both (never fused), the same bits; the copy for AVX2 an entry
/// of the four lanes per instruction.
#[inline]
pub fn robot_rk4_stage_x4<const S: usize>(
    next: &mut [F64x4; S],
    x: &[F64x4; S],
    at: &[F64x4; S],
    rate: &[F64x4; S],
    a: f64,
) {
    #[cfg(target_arch = "x86_64")]
    if hot_path() == HotPath::Fma {
        // SAFETY: as in `forward_dynamics`: the CPU has AVX2 (and FMA).
        return unsafe { fma::robot_rk4_stage_x4(next, x, at, rate, a) };
    }
    robot_rk4_stage_x4_plain(next, x, at, rate, a)
}

/// [`robot_rk4_stage_x4`]'s portable copy.
#[inline(never)]
fn robot_rk4_stage_x4_plain<const S: usize>(
    next: &mut [F64x4; S],
    x: &[F64x4; S],
    at: &[F64x4; S],
    rate: &[F64x4; S],
    a: f64,
) {
    robot_rk4_stage_x4_with(next, x, at, rate, a)
}

/// [`robot_rk4_stage_x4`]'s operations. (Each array its own argument: the compiler then
/// knows they do not overlap and runs the loops in vector registers without checks.)
#[inline(always)]
fn robot_rk4_stage_x4_with<const S: usize>(
    next: &mut [F64x4; S],
    x: &[F64x4; S],
    at: &[F64x4; S],
    rate: &[F64x4; S],
    a: f64,
) {
    let d = S / 2;
    let comb = |x: &F64x4, k: &F64x4| F64x4(std::array::from_fn(|l| x.0[l] + k.0[l] * a));
    for i in 0..d {
        next[i] = comb(&x[i], &at[d + i]);
    }
    for i in d..S {
        next[i] = comb(&x[i], &rate[i]);
    }
}

/// An RK4 step's end of four robot states of `S = 2 d` entries, entry by entry across the
/// lanes (the robot lockstep loop's layout, as in [`robot_rk4_stage_x4`]):
/// `x += (((k1 + k2 2) + k3 2) + k4) sixth` entry by entry, `k1` the
/// derivative at `x` and `k2, k3, k4` at `states` (as in [`robot_rk4_stage_x4`]: their
/// second halves those of `rate`), on the copy [`hot_path`] chose (plain arithmetic in
/// both: the same bits). Per lane, whether every entry of its new state is finite.
///
/// **Choice:** the test of the new states is a pass of its own after the sums (a function
/// of its own on each copy): within the sums' loop, the compiler gathered them across the
/// lanes, at about three times their instructions (measured when the states were stored
/// lane by lane; not measured again on the entry-by-entry layout).
#[inline]
pub fn robot_rk4_finish_x4<const S: usize>(
    x: &mut [F64x4; S],
    states: [&[F64x4; S]; 3],
    rate: [&[F64x4; S]; 4],
    sixth: f64,
) -> [bool; 4] {
    #[cfg(target_arch = "x86_64")]
    if hot_path() == HotPath::Fma {
        // SAFETY: as in `forward_dynamics`: the CPU has AVX2 (and FMA).
        return unsafe {
            fma::robot_rk4_finish_x4(x, states, rate, sixth);
            fma::robot_rk4_finish_x4_finite(x)
        };
    }
    robot_rk4_finish_x4_plain(x, states, rate, sixth);
    robot_rk4_finish_x4_finite_plain(x)
}

/// [`robot_rk4_finish_x4`]'s test of the new states, portable copy.
#[inline(never)]
fn robot_rk4_finish_x4_finite_plain<const S: usize>(x: &[F64x4; S]) -> [bool; 4] {
    robot_rk4_finish_x4_finite_with(x)
}

/// The exponent bits of an `f64`: all set exactly for the infinities and NaNs.
const EXPONENT: u64 = 0x7ff0_0000_0000_0000;

/// Per lane, whether every entry is finite ([`f64::is_finite`]): none has its exponent
/// bits all set (an integer `or` over the entries, which vectorizes, where a fold of
/// `is_finite` does not).
#[inline(always)]
fn robot_rk4_finish_x4_finite_with<const S: usize>(x: &[F64x4; S]) -> [bool; 4] {
    let bad = x.iter().fold([0u64; 4], |bad, v| {
        std::array::from_fn(|l| bad[l] | u64::from(v.0[l].to_bits() & EXPONENT == EXPONENT))
    });
    bad.map(|b| b == 0)
}

/// [`robot_rk4_finish_x4`]'s portable copy.
#[inline(never)]
fn robot_rk4_finish_x4_plain<const S: usize>(
    x: &mut [F64x4; S],
    states: [&[F64x4; S]; 3],
    rate: [&[F64x4; S]; 4],
    sixth: f64,
) {
    robot_rk4_finish_x4_with(x, states, rate, sixth)
}

/// [`robot_rk4_finish_x4`]'s operations, entry by entry (each over the four lanes): the
/// coordinates first, from the rates at the step's start, then the rates.
#[inline(always)]
fn robot_rk4_finish_x4_with<const S: usize>(
    x: &mut [F64x4; S],
    [s2, s3, s4]: [&[F64x4; S]; 3],
    [k1, k2, k3, k4]: [&[F64x4; S]; 4],
    sixth: f64,
) {
    let d = S / 2;
    let sum = |x: &F64x4, [k1, k2, k3, k4]: [&F64x4; 4]| {
        F64x4(std::array::from_fn(|l| {
            x.0[l] + (((k1.0[l] + k2.0[l] * 2.0) + k3.0[l] * 2.0) + k4.0[l]) * sixth
        }))
    };
    for i in 0..d {
        x[i] = sum(&x[i], [&x[d + i], &s2[d + i], &s3[d + i], &s4[d + i]]);
    }
    for i in d..S {
        x[i] = sum(&x[i], [&k1[i], &k2[i], &k3[i], &k4[i]]);
    }
}

/// One RK4 step of four states in lanes: the stages of a scalar RK4 step, entry by entry
/// the same IEEE operations in the same order (`x + k1 * (h / 2)`, `x + k2 * (h / 2)`,
/// `x + k3 * h`, `x + (k1 + k2 * 2 + k3 * 2 + k4) * (h / 6)`: products and sums, never fused),
/// on the copy [`hot_path`] chose.
///
/// `stages.xi[0]`, `stages.xi_dot[0]` hold the step's start and, on return, its end; the
/// result says per lane whether every entry of the end is finite;
/// `eval(s, xi, xi_dot, acc)` leaves in `acc` the accelerations at stage `s` (0 to 3, at
/// `t`, `t + h / 2`, `t + h / 2`, `t + h`) of the state `(xi, xi_dot)`, which it may change
/// (padding lanes) before it evaluates. The stages and their accelerations stay in `stages`
/// (stage `s`'s derivative is `(stages.xi_dot[s], stages.acc[s])`).
///
/// One call per step: the stages' sums and the update are inlined into it (on the AVX2
/// copy, four lanes per instruction) with `eval`.
#[inline]
pub fn lanes_rk4_step<E>(stages: &mut Rk4Lanes, h: f64, eval: E) -> [bool; 4]
where
    E: FnMut(usize, &mut Lanes8, &mut Lanes8, &mut Lanes8),
{
    #[cfg(target_arch = "x86_64")]
    if hot_path() == HotPath::Fma {
        // SAFETY: as in `forward_dynamics`: the CPU has AVX2 (and FMA).
        return unsafe { fma::lanes_rk4_step(stages, h, eval) };
    }
    rk4_step_plain(stages, h, eval)
}

/// [`lanes_rk4_step`] of the forward dynamics of `model` with the inputs `inputs` held over
/// the step, every lane a run of its own (no padding): each stage's accelerations are
/// [`ModelX4::accelerations`], called directly on the chosen copy (not through a closure
/// and the dispatch at each stage). Returns, per lane, whether the end is finite and
/// whether some stage met a singular mass matrix at a finite state (its accelerations then
/// NaN, as `accelerations` leaves them), the cases a caller tells apart.
#[inline]
pub fn lanes_rk4_step_of(
    model: &ModelX4,
    inputs: &LaneInputs,
    stages: &mut Rk4Lanes,
    h: f64,
) -> ([bool; 4], [bool; 4]) {
    #[cfg(target_arch = "x86_64")]
    if hot_path() == HotPath::Fma {
        // SAFETY: as in `forward_dynamics`: the CPU has AVX2 and FMA.
        return unsafe { fma::lanes_rk4_step_of(model, inputs, stages, h) };
    }
    rk4_step_of_plain(stages, h, |xi, xi_dot, acc| {
        model.accelerations_each::<Plain>(xi, xi_dot, inputs, acc)
    })
}

/// [`lanes_rk4_step_of`]'s operations, with `accelerations` the model's on the copy.
#[inline(always)]
fn rk4_step_of_plain<A>(
    stages: &mut Rk4Lanes,
    h: f64,
    mut accelerations: A,
) -> ([bool; 4], [bool; 4])
where
    A: FnMut(&Lanes8, &Lanes8, &mut Lanes8) -> [bool; 4],
{
    let mut singular = [false; 4];
    let finite = rk4_step_plain(stages, h, |_, xi, xi_dot, acc| {
        let ok = accelerations(xi, xi_dot, acc);
        if ok != [true; 4] {
            for j in 0..4 {
                singular[j] |= !ok[j] && lane_is_finite(xi, xi_dot, j);
            }
        }
    });
    (finite, singular)
}

/// Whether every entry of lane `j` of the state `(xi, xi_dot)` is finite.
#[inline]
fn lane_is_finite(xi: &Lanes8, xi_dot: &Lanes8, j: usize) -> bool {
    xi.iter().chain(xi_dot.iter()).all(|r| r[j].is_finite())
}

/// The stages of one RK4 step of four states in lanes ([`lanes_rk4_step`]): per stage `s`,
/// the state `(xi[s], xi_dot[s])` and its accelerations `acc[s]`; stage 0 is the step's start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rk4Lanes {
    /// The coordinates of each stage (m, rad).
    pub xi: [Lanes8; 4],
    /// Their rates (m/s, rad/s): the first half of each stage's derivative.
    pub xi_dot: [Lanes8; 4],
    /// The accelerations at each stage (m/s^2, rad/s^2): the second half.
    pub acc: [Lanes8; 4],
}

impl Rk4Lanes {
    /// Every stage at the start `(xi, xi_dot)`, accelerations zero.
    pub fn new(xi: &Lanes8, xi_dot: &Lanes8) -> Rk4Lanes {
        Rk4Lanes {
            xi: [*xi; 4],
            xi_dot: [*xi_dot; 4],
            acc: [[[0.0; 4]; 8]; 4],
        }
    }
}

/// [`lanes_rk4_step`]'s operations, inlined into each copy.
#[inline(always)]
fn rk4_step_plain<E>(stages: &mut Rk4Lanes, h: f64, mut eval: E) -> [bool; 4]
where
    E: FnMut(usize, &mut Lanes8, &mut Lanes8, &mut Lanes8),
{
    let Rk4Lanes { xi, xi_dot, acc } = stages;
    let [x0, x1, x2, x3] = xi;
    let [v0, v1, v2, v3] = xi_dot;
    let [a0, a1, a2, a3] = acc;
    eval(0, x0, v0, a0);
    plus_scaled_plain(x0, v0, 0.5 * h, x1);
    plus_scaled_plain(v0, a0, 0.5 * h, v1);
    eval(1, x1, v1, a1);
    plus_scaled_plain(x0, v1, 0.5 * h, x2);
    plus_scaled_plain(v0, a1, 0.5 * h, v2);
    eval(2, x2, v2, a2);
    plus_scaled_plain(x0, v2, h, x3);
    plus_scaled_plain(v0, a2, h, v3);
    eval(3, x3, v3, a3);
    let c = h / 6.0;
    // `xi` first, while `v0` still is the first derivative's rates.
    rk4_update_plain(x0, [v0, v1, v2, v3], c);
    rk4_update_plain(v0, [a0, a1, a2, a3], c);
    finite_lanes(x0, v0)
}

/// Per lane, whether every entry of the state `(xi, xi_dot)` is finite: `x - x` is `0` for
/// a finite `x` and NaN otherwise, and a sum of such terms is `0` only if every term is (all
/// lanes at once, where testing each entry of each lane takes four times as many
/// instructions).
#[inline(always)]
#[allow(clippy::eq_op)] // `x - x` on purpose: `0` exactly when `x` is finite.
fn finite_lanes(xi: &Lanes8, xi_dot: &Lanes8) -> [bool; 4] {
    let mut sum = [0.0_f64; 4];
    for r in xi {
        for j in 0..4 {
            sum[j] += r[j] - r[j];
        }
    }
    for r in xi_dot {
        for j in 0..4 {
            sum[j] += r[j] - r[j];
        }
    }
    sum.map(|s| s == 0.0)
}

/// An RK4 stage's state `out = x + k * c` entry by entry, every lane (a product, then a sum:
/// never fused), inlined into each copy.
#[inline(always)]
fn plus_scaled_plain(x: &Lanes8, k: &Lanes8, c: f64, out: &mut Lanes8) {
    for ((o, x), k) in out.iter_mut().zip(x).zip(k) {
        for j in 0..4 {
            o[j] = x[j] + k[j] * c;
        }
    }
}

/// The RK4 update `x += (k1 + k2 * 2 + k3 * 2 + k4) * c` entry by entry, every lane, in that
/// order (with `c = h / 6`, the operations of a scalar RK4 step), inlined into each copy.
#[inline(always)]
fn rk4_update_plain(x: &mut Lanes8, [k1, k2, k3, k4]: [&Lanes8; 4], c: f64) {
    for i in 0..8 {
        for j in 0..4 {
            x[i][j] += (k1[i][j] + k2[i][j] * 2.0 + k3[i][j] * 2.0 + k4[i][j]) * c;
        }
    }
}

/// The butterflies of one block of a radix-2 FFT stage, on the copy [`hot_path`] chose:
/// `x = w b`, `b = a - x`, `a = a + x` elementwise, with `a = ra + i ia`, `b = rb + i ib`,
/// `w = wr + i wi` (slices of one length; the shortest bounds the loop). Products and sums,
/// never fused, so both copies give the same bits; the AVX2 copy runs four butterflies per
/// instruction, the portable one two (SSE2).
///
/// Each copy is a function of its own with the slices as arguments, so that the compiler
/// knows that they do not overlap and vectorizes the loop (inlined into a caller's loop, it
/// runs one butterfly at a time).
#[inline]
pub fn fft_butterflies(
    ra: &mut [f64],
    rb: &mut [f64],
    ia: &mut [f64],
    ib: &mut [f64],
    wr: &[f64],
    wi: &[f64],
) {
    #[cfg(target_arch = "x86_64")]
    if hot_path() == HotPath::Fma {
        // SAFETY: as in `forward_dynamics`: the CPU has AVX2.
        return unsafe { fma::fft_butterflies(ra, rb, ia, ib, wr, wi) };
    }
    fft_butterflies_portable(ra, rb, ia, ib, wr, wi);
}

/// [`fft_butterflies`] on the portable copy.
#[inline(never)]
fn fft_butterflies_portable(
    ra: &mut [f64],
    rb: &mut [f64],
    ia: &mut [f64],
    ib: &mut [f64],
    wr: &[f64],
    wi: &[f64],
) {
    butterflies_plain(ra, rb, ia, ib, wr, wi);
}

/// [`fft_butterflies`]' operations, inlined into each copy.
#[inline(always)]
fn butterflies_plain(
    ra: &mut [f64],
    rb: &mut [f64],
    ia: &mut [f64],
    ib: &mut [f64],
    wr: &[f64],
    wi: &[f64],
) {
    let lanes = ra.iter_mut().zip(rb).zip(ia.iter_mut().zip(ib));
    for (((ra, rb), (ia, ib)), (&cr, &ci)) in lanes.zip(wr.iter().zip(wi)) {
        let (xr, xi) = (*rb * cr - *ib * ci, *rb * ci + *ib * cr);
        *rb = *ra - xr;
        *ib = *ia - xi;
        *ra += xr;
        *ia += xi;
    }
}

/// The fused copies, compiled for AVX2 and FMA: the generic code inlined into them is
/// generated with those features, and `f64::mul_add` becomes one instruction.
#[cfg(target_arch = "x86_64")]
mod fma {
    use super::*;
    use crate::arith::Fused;

    /// # Safety
    /// The CPU must have AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn forward_dynamics(
        model: &Model,
        xi: &Vector8,
        xi_dot: &Vector8,
        forces: &Vector8,
    ) -> Result<Vector8, SingularMassMatrix> {
        model.forward_dynamics_with::<Fused>(xi, xi_dot, forces)
    }

    /// # Safety
    /// The CPU must have AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn forward_dynamics_wrench(
        model: &Model,
        xi: &Vector8,
        xi_dot: &Vector8,
        wrench: &BodyWrench,
        tau: [f64; 2],
        external: &Vector8,
    ) -> Result<Vector8, SingularMassMatrix> {
        model.forward_dynamics_wrench_with::<Fused>(xi, xi_dot, wrench, tau, external)
    }

    /// # Safety
    /// The CPU must have AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn accelerations_x4(
        model: &ModelX4,
        xi: &Lanes8,
        xi_dot: &Lanes8,
        inputs: &LaneInputs,
        acc: &mut Lanes8,
    ) -> [bool; 4] {
        model.accelerations_with::<Fused>(xi, xi_dot, inputs, acc)
    }

    /// # Safety
    /// The CPU must have AVX2 and FMA. (The stages' sums are written as products and sums,
    /// which the compiler does not fuse; only the model's own `mul_add`s are fused.)
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn lanes_rk4_step_of(
        model: &ModelX4,
        inputs: &LaneInputs,
        stages: &mut Rk4Lanes,
        h: f64,
    ) -> ([bool; 4], [bool; 4]) {
        rk4_step_of_plain(stages, h, |xi, xi_dot, acc| {
            // SAFETY: this function's own features.
            unsafe { accelerations_x4(model, xi, xi_dot, inputs, acc) }
        })
    }

    /// # Safety
    /// The CPU must have AVX2. (FMA is not enabled: nothing here may be fused; `eval`
    /// calls the fused copies it needs through the dispatch.)
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn lanes_rk4_step<E>(stages: &mut Rk4Lanes, h: f64, eval: E) -> [bool; 4]
    where
        E: FnMut(usize, &mut Lanes8, &mut Lanes8, &mut Lanes8),
    {
        rk4_step_plain(stages, h, eval)
    }

    /// # Safety
    /// The CPU must have AVX2. (FMA is not enabled: nothing here may be fused.)
    #[target_feature(enable = "avx2")]
    #[inline(never)]
    pub(super) unsafe fn fft_butterflies(
        ra: &mut [f64],
        rb: &mut [f64],
        ia: &mut [f64],
        ib: &mut [f64],
        wr: &[f64],
        wi: &[f64],
    ) {
        butterflies_plain(ra, rb, ia, ib, wr, wi);
    }

    /// # Safety
    /// The CPU must have AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn terms(model: &Model, xi: &Vector8, xi_dot: &Vector8) -> DynamicsTerms {
        model.terms_with::<Fused>(xi, xi_dot)
    }

    /// # Safety
    /// The CPU must have AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn terms_x4(model: &ModelX4, xi: &Lanes8, xi_dot: &Lanes8) -> TermsLanes {
        model.terms_with::<Fused>(xi, xi_dot)
    }

    /// # Safety
    /// The CPU must have AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn robot_forward(
        model: &RobotModel,
        xi: &[f64],
        xi_dot: &[f64],
        applied: &Applied,
        out: &mut [f64],
    ) -> Result<(), SingularMassMatrix> {
        model.forward_by_links::<Fused>(xi, xi_dot, applied, out)
    }

    /// # Safety
    /// The CPU must have AVX2. (FMA is not enabled: the pass's plain products and sums are
    /// not fused, the bits are the portable copy's.)
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn robot_inverse(
        model: &RobotModel,
        xi: &[f64],
        xi_dot: &[f64],
        xi_ddot: &[f64],
    ) -> DofVector {
        model.inverse_by_links(xi, xi_dot, xi_ddot)
    }

    /// # Safety
    /// The CPU must have AVX2. (FMA is not enabled: plain products and sums.)
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn robot_rk4_stage_x4<const S: usize>(
        next: &mut [F64x4; S],
        x: &[F64x4; S],
        at: &[F64x4; S],
        rate: &[F64x4; S],
        a: f64,
    ) {
        robot_rk4_stage_x4_with(next, x, at, rate, a)
    }

    /// # Safety
    /// The CPU must have AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn robot_rk4_finish_x4_finite<const S: usize>(x: &[F64x4; S]) -> [bool; 4] {
        robot_rk4_finish_x4_finite_with(x)
    }

    /// # Safety
    /// The CPU must have AVX2. (FMA is not enabled: plain products and sums.)
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn robot_rk4_finish_x4<const S: usize>(
        x: &mut [F64x4; S],
        states: [&[F64x4; S]; 3],
        rate: [&[F64x4; S]; 4],
        sixth: f64,
    ) {
        robot_rk4_finish_x4_with(x, states, rate, sixth)
    }

    /// # Safety
    /// The CPU must have AVX2. (FMA is not enabled, as in [`robot_inverse`].)
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn robot_inverse_x4(
        x4: &RobotInverseX4,
        args: [[&[f64]; 4]; 3],
    ) -> [DofVector; 4] {
        x4.lanes(args)
    }

    /// # Safety
    /// The CPU must have AVX2. (FMA is not enabled, as in [`robot_inverse`].)
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn robot_generalized_forces(
        model: &RobotModel,
        xi: &[f64],
        w: &Wrench,
        tau: &[f64],
    ) -> DofVector {
        model.generalized_forces_unchecked(xi, w, tau)
    }

    /// # Safety
    /// The CPU must have AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn robot_forward_x4(
        x4: &RobotModelX4,
        xi: &[F64x4],
        xi_dot: &[F64x4],
        applied: &AppliedX4,
        out: &mut [F64x4],
    ) -> [Result<(), SingularMassMatrix>; 4] {
        x4.forward_lanes::<Fused>(xi, xi_dot, applied, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arith::Fused;
    use crate::dynamics::{to_lanes, ModelX4};
    use crate::params::Params;
    use nalgebra::Vector3;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Default parameters, and a set with full inertias and an off-axis joint so that every
    /// term of the hot path is nonzero.
    fn param_sets() -> [Params; 2] {
        let mut p = Params::default();
        p.arm.link1.inertia = [[2e-4, 1e-5, -2e-5], [1e-5, 3e-4, 4e-6], [-2e-5, 4e-6, 1e-4]];
        p.arm.link2.inertia = [
            [3e-5, -2e-6, 5e-6],
            [-2e-6, 2e-5, -3e-6],
            [5e-6, -3e-6, 1e-5],
        ];
        p.base.inertia = [
            [0.0124, 3e-4, -2e-4],
            [3e-4, 0.0131, 1e-4],
            [-2e-4, 1e-4, 0.0248],
        ];
        p.arm.joint_offset = [0.03, -0.02, -0.1];
        [Params::default(), p]
    }

    /// A random state (|theta| < 1.4, away from the Euler singularity), random inputs.
    fn random_case(rng: &mut ChaCha8Rng) -> (Vector8, Vector8, BodyWrench, [f64; 2], Vector8) {
        let pi = std::f64::consts::PI;
        let scale = [10.0, 10.0, 10.0, pi, 1.4, pi, pi, pi];
        let xi = Vector8::from_fn(|i, _| scale[i] * rng.random_range(-1.0..1.0));
        let xd = Vector8::from_fn(|_, _| rng.random_range(-3.0..3.0));
        let w = BodyWrench {
            thrust: rng.random_range(0.0..40.0),
            torque: Vector3::from_fn(|_, _| rng.random_range(-0.5..0.5)),
        };
        let tau = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
        let ext = Vector8::from_fn(|_, _| rng.random_range(-2.0..2.0));
        (xi, xd, w, tau, ext)
    }

    /// `|a - b|_inf <= tol |b|_inf`.
    fn close(a: &Vector8, b: &Vector8, tol: f64) -> bool {
        (a - b).amax() <= tol * b.amax()
    }

    /// The fused copy and the portable one agree to 1e-12 (relative to the largest
    /// acceleration, or entry of `B`, `C xi_dot`, `G`) at random states, through every entry
    /// point; and they do differ (the fused arithmetic is really in use).
    #[test]
    fn fused_and_portable_paths_agree_to_rounding() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut worst = 0.0f64;
        let mut differ = 0;
        for p in param_sets() {
            for payload in [0.0, 0.025, 0.1] {
                let m = Model::new(&p).with_payload(payload);
                for _ in 0..500 {
                    let (xi, xd, w, tau, ext) = random_case(&mut rng);
                    let plain = m
                        .forward_dynamics_wrench_with::<Plain>(&xi, &xd, &w, tau, &ext)
                        .expect("physical model");
                    let fused = m
                        .forward_dynamics_wrench_with::<Fused>(&xi, &xd, &w, tau, &ext)
                        .expect("physical model");
                    worst = worst.max((fused - plain).amax() / plain.amax());
                    differ += usize::from(fused != plain);
                    assert!(close(&fused, &plain, 1e-12), "{xi} {xd}\n{plain}\n{fused}");
                    let plain = m.forward_dynamics_with::<Plain>(&xi, &xd, &ext).unwrap();
                    let fused = m.forward_dynamics_with::<Fused>(&xi, &xd, &ext).unwrap();
                    assert!(close(&fused, &plain, 1e-12), "{xi} {xd}\n{plain}\n{fused}");
                    let plain = m.terms_with::<Plain>(&xi, &xd);
                    let fused = m.terms_with::<Fused>(&xi, &xd);
                    let b = plain.mass_matrix;
                    assert!((fused.mass_matrix - b).amax() <= 1e-12 * b.amax());
                    assert!(close(&fused.bias, &plain.bias, 1e-12));
                    assert!(close(&fused.gravity, &plain.gravity, 1e-12));
                }
            }
        }
        assert!(
            differ > 2000,
            "fused equals plain in {} of 3000 cases",
            3000 - differ
        );
        eprintln!("largest relative difference fused - plain: {worst:e}");
    }

    /// The general robot model's two copies of the forward dynamics (the articulated-body
    /// algorithm, plain and fused) agree to 1e-12 relative to the largest acceleration at
    /// random states and forces, on \[P\]'s robot with full inertias and on the same robot
    /// with its second joint prismatic; they do differ (the fused arithmetic is in use); and
    /// the dispatched entry point gives exactly the copy [`hot_path`] names.
    #[test]
    fn robot_forward_copies_agree_to_rounding() {
        use crate::robot::{DofVector, JointKind, RobotDescription};
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        let mut differ = 0;
        for p in param_sets() {
            let revolute = RobotDescription::paper(&p);
            let mut prismatic = revolute.clone();
            prismatic.joints[1].kind = JointKind::Prismatic;
            for d in [revolute, prismatic] {
                let m = RobotModel::new(&d).unwrap().with_payload(0.025);
                for _ in 0..200 {
                    let (xi, xd, _, _, ext) = random_case(&mut rng);
                    let (xi, xd, u) = (xi.as_slice(), xd.as_slice(), ext * 5.0);
                    let applied = Applied::Generalized(u.as_slice());
                    let (mut plain, mut fused) = (DofVector::zeros(8), DofVector::zeros(8));
                    m.forward_by_links::<Plain>(xi, xd, &applied, &mut plain)
                        .unwrap();
                    m.forward_by_links::<Fused>(xi, xd, &applied, &mut fused)
                        .unwrap();
                    let scale = plain.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                    let err = plain
                        .iter()
                        .zip(fused.iter())
                        .fold(0.0f64, |a, (p, f)| a.max((p - f).abs()));
                    assert!(err <= 1e-12 * scale, "{err:e} against {scale:e}");
                    differ += usize::from(plain != fused);
                    let got = m.forward_dynamics(xi, xd, u.as_slice()).unwrap();
                    let want = match hot_path() {
                        HotPath::Fma => fused,
                        HotPath::Portable => plain,
                    };
                    assert_eq!(got, want);
                }
            }
        }
        assert!(differ > 100, "the copies differ at {differ} of 800 states");
    }

    /// The robot inverse dynamics' two copies give the same bits (plain arithmetic in both:
    /// a fused product and sum in the AVX2 copy would move the controllers' commands), and
    /// the public entry point gives them, on \[P\]'s robot with a revolute and a prismatic
    /// second joint at random states.
    #[test]
    fn robot_inverse_copies_give_the_same_bits() {
        use crate::robot::{JointKind, RobotDescription};
        let mut rng = ChaCha8Rng::seed_from_u64(29);
        let bits = |v: &DofVector| v.iter().map(|x| x.to_bits()).collect::<Vec<u64>>();
        let mut compared = 0;
        for p in param_sets() {
            let revolute = RobotDescription::paper(&p);
            let mut prismatic = revolute.clone();
            prismatic.joints[1].kind = JointKind::Prismatic;
            for d in [revolute, prismatic] {
                let m = RobotModel::new(&d).unwrap().with_payload(0.025);
                for _ in 0..200 {
                    let (xi, xd, _, _, ext) = random_case(&mut rng);
                    let xdd = ext * 3.0;
                    let (xi, xd, xdd) = (xi.as_slice(), xd.as_slice(), xdd.as_slice());
                    let plain = robot_inverse_plain(&m, xi, xd, xdd);
                    assert!(plain.iter().all(|v| v.is_finite()));
                    assert_eq!(bits(&m.inverse_dynamics(xi, xd, xdd)), bits(&plain));
                    #[cfg(target_arch = "x86_64")]
                    if hot_path() == HotPath::Fma {
                        // SAFETY: `hot_path` found AVX2 and FMA.
                        let wide = unsafe { fma::robot_inverse(&m, xi, xd, xdd) };
                        assert_eq!(bits(&wide), bits(&plain));
                        compared += 1;
                    }
                }
            }
        }
        assert!(
            compared == 0 || compared == 800,
            "{compared} states compared"
        );
    }

    /// Whatever this CPU runs: the dispatched entry points (forward dynamics, `terms`) give
    /// exactly the copy
    /// [`hot_path`] names, and that copy solves `B xi_ddot = U - C xi_dot - G` of the
    /// independent formulations (`mass_matrix_generic`, Christoffel symbols, a general LU).
    #[test]
    fn the_dispatched_path_is_the_chosen_copy_and_solves_the_equations() {
        let path = hot_path();
        let forced_off = std::env::var_os(NO_SIMD_VAR).is_some_and(|v| !v.is_empty() && v != "0");
        assert_eq!(path == HotPath::Fma, cpu_has_fma() && !forced_off);
        eprintln!("hot path on this CPU: {path:?}");
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for p in param_sets() {
            let m = Model::new(&p).with_payload(0.025);
            for _ in 0..200 {
                let (xi, xd, w, tau, ext) = random_case(&mut rng);
                let got = m.forward_dynamics_wrench(&xi, &xd, &w, tau, &ext).unwrap();
                let copy = match path {
                    HotPath::Fma => {
                        m.forward_dynamics_wrench_with::<Fused>(&xi, &xd, &w, tau, &ext)
                    }
                    HotPath::Portable => {
                        m.forward_dynamics_wrench_with::<Plain>(&xi, &xd, &w, tau, &ext)
                    }
                };
                assert_eq!(Ok(got), copy);
                let terms = match path {
                    HotPath::Fma => m.terms_with::<Fused>(&xi, &xd),
                    HotPath::Portable => m.terms_with::<Plain>(&xi, &xd),
                };
                assert_eq!(m.terms(&xi, &xd), terms);
                let u = crate::generalized_forces_from_wrench(&xi, &w, tau[0], tau[1]) + ext;
                let got_u = m.forward_dynamics(&xi, &xd, &u).unwrap();
                let rhs = u - m.coriolis_matrix(&xi, &xd) * xd - m.gravity_vector(&xi);
                let lu = m.mass_matrix(&xi).lu().solve(&rhs).expect("B is regular");
                // cond(B) < 1e6 at these states: the solutions agree to 1e-9.
                assert!(close(&got, &lu, 1e-9), "{got}\n{lu}");
                assert!(close(&got_u, &lu, 1e-9), "{got_u}\n{lu}");
            }
        }
    }

    /// Models for the batch test: the two parameter sets with and without payload, a model
    /// with a massless arm (singular joints' block) and one without any inertia either
    /// (singular attitude block).
    fn batch_models() -> Vec<Model> {
        let [a, b] = param_sets();
        let mut massless = Params::default();
        massless.arm.link1.mass = 0.0;
        massless.arm.link2.mass = 0.0;
        massless.arm.link1.inertia = [[0.0; 3]; 3];
        massless.arm.link2.inertia = [[0.0; 3]; 3];
        let mut empty = massless.clone();
        empty.base.inertia = [[0.0; 3]; 3];
        vec![
            Model::new(&a),
            Model::new(&a).with_payload(0.025),
            Model::new(&b).with_payload(0.1),
            Model::new(&b),
            Model::new(&massless),
            Model::new(&empty),
        ]
    }

    /// `Ok` values equal bit for bit (the sign of zero included; NaN equals NaN, whatever its
    /// payload, which the hardware does not keep across the order of operands), errors equal.
    fn same_bits(
        a: &Result<Vector8, SingularMassMatrix>,
        b: &Result<Vector8, SingularMassMatrix>,
    ) -> bool {
        match (a, b) {
            (Ok(a), Ok(b)) => a
                .iter()
                .zip(b.iter())
                .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan())),
            (Err(_), Err(_)) => true,
            _ => false,
        }
    }

    /// Four lanes of `ModelX4` give, bit for bit, the scalar evaluation of each lane in the
    /// same arithmetic (plain lanes against the plain scalar, fused against fused, and the
    /// dispatched batch against the dispatched scalar): at random states, with four models
    /// that differ (parameters, payload), external forces that are zero in some lanes and
    /// not in others, angles outside the sine table's range, a state that is not finite,
    /// and singular models in some lanes, which must not change the others, or in all four. The portable
    /// batch (the scalar evaluations in turn) is checked too, and the states one by one
    /// ([`ModelX4::forward_dynamics_wrench`]) as well as in lanes ([`ModelX4::accelerations`]).
    #[test]
    #[allow(clippy::too_many_lines)] // a test (tests are exempt from the 80-line rule)
    fn batched_lanes_equal_the_scalar_evaluation_bit_for_bit() {
        let models = batch_models();
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        let (mut errors, mut oks, mut mixed) = (0, 0, 0);
        for round in 0..1500 {
            let pick: [usize; 4] = std::array::from_fn(|_| {
                // Mostly physical models; a singular one in about one lane in eight.
                if rng.random_range(0..8) == 0 {
                    rng.random_range(4..6)
                } else {
                    rng.random_range(0..4)
                }
            });
            // Now and then every lane singular: in the attitude block (where the lanes go on
            // to the joints' block), or in the joints' block.
            let pick = match round % 100 {
                17 => [5; 4],
                67 => [4; 4],
                _ => pick,
            };
            let lanes: [&Model; 4] = pick.map(|k| &models[k]);
            let x4 = ModelX4::new(lanes);
            let mut cases: [_; 4] = std::array::from_fn(|_| random_case(&mut rng));
            for (j, c) in cases.iter_mut().enumerate() {
                // Zero the external force or torque (or both) in some lanes.
                match (round + j) % 4 {
                    0 => c.4.fixed_rows_mut::<3>(0).fill(0.0),
                    1 => c.4.fixed_rows_mut::<3>(3).fill(0.0),
                    2 => c.4.fill(0.0),
                    _ => {}
                }
            }
            if round % 50 == 7 {
                cases[1].0[5] = 1.0e5; // yaw outside the table's range: the C library
            }
            if round % 50 == 11 {
                cases[2].1[3] = f64::NAN; // not finite
            }
            if round % 50 == 13 {
                cases[3].0[6] = -2.0e4; // joint angle outside the range
            }
            let xi = cases.map(|c| c.0);
            let xd = cases.map(|c| c.1);
            let w = cases.map(|c| c.2);
            let tau = cases.map(|c| c.3);
            let ext = cases.map(|c| c.4);
            // In lanes (entry by entry), as a lockstep caller holds them.
            let (xl, xdl) = (to_lanes(&xi), to_lanes(&xd));
            let mut inputs = LaneInputs::default();
            for j in 0..4 {
                inputs.set(j, &w[j], tau[j], &ext[j]);
            }
            // Per lane: the accelerations where B is positive definite, and there only (NaN
            // elsewhere).
            let results =
                |acc: &Lanes8, ok: [bool; 4]| -> [Result<Vector8, SingularMassMatrix>; 4] {
                    std::array::from_fn(|j| {
                        let a = Vector8::from_fn(|i, _| acc[i][j]);
                        if ok[j] {
                            Ok(a)
                        } else {
                            assert!(
                                a.iter().all(|v| v.is_nan()),
                                "round {round} lane {j}: {a:?}"
                            );
                            Err(SingularMassMatrix)
                        }
                    })
                };
            let mut acc = [[0.0; 4]; 8];
            let ok = x4.accelerations_with::<Plain>(&xl, &xdl, &inputs, &mut acc);
            let plain = results(&acc, ok);
            let ok = x4.accelerations_with::<Fused>(&xl, &xdl, &inputs, &mut acc);
            let fused = results(&acc, ok);
            let ok = x4.accelerations(&xl, &xdl, &inputs, &mut acc);
            let dispatched_lanes = results(&acc, ok);
            let dispatched = x4.forward_dynamics_wrench(&xi, &xd, &w, &tau, &ext);
            let ok = x4.accelerations_each::<Plain>(&xl, &xdl, &inputs, &mut acc);
            let each = results(&acc, ok);
            let n_err = plain.iter().filter(|r| r.is_err()).count();
            mixed += usize::from(n_err > 0 && n_err < 4);
            for j in 0..4 {
                let m = lanes[j];
                let sp =
                    m.forward_dynamics_wrench_with::<Plain>(&xi[j], &xd[j], &w[j], tau[j], &ext[j]);
                let sf =
                    m.forward_dynamics_wrench_with::<Fused>(&xi[j], &xd[j], &w[j], tau[j], &ext[j]);
                let sd = m.forward_dynamics_wrench(&xi[j], &xd[j], &w[j], tau[j], &ext[j]);
                assert!(
                    same_bits(&plain[j], &sp),
                    "round {round} lane {j}: {:?} {:?}",
                    plain[j],
                    sp
                );
                assert!(
                    same_bits(&fused[j], &sf),
                    "round {round} lane {j}: {:?} {:?}",
                    fused[j],
                    sf
                );
                assert!(same_bits(&dispatched[j], &sd), "round {round} lane {j}");
                assert!(
                    same_bits(&dispatched_lanes[j], &sd),
                    "round {round} lane {j}"
                );
                assert!(same_bits(&each[j], &sp), "round {round} lane {j}");
                errors += usize::from(sp.is_err());
                oks += usize::from(sp.is_ok());
            }
        }
        // The cases did cover both outcomes, and batches with both.
        assert!(
            errors > 300 && oks > 4000 && mixed > 200,
            "{errors} {oks} {mixed}"
        );
    }

    /// The assembly's written-out products are nalgebra's, bit for bit: random entries of
    /// mixed magnitudes and signs (where another order of the sums would round differently).
    #[test]
    fn written_out_products_are_nalgebra_s() {
        use nalgebra::{Matrix3, Matrix3x2};
        let mut rng = ChaCha8Rng::seed_from_u64(31);
        let mut entry = || rng.random_range(-1.0..1.0) * 10f64.powi(rng.random_range(-6..6));
        for _ in 0..2000 {
            let a = Matrix3::from_fn(|_, _| entry());
            let b = Matrix3::from_fn(|_, _| entry());
            let c = Matrix3x2::from_fn(|_, _| entry());
            let v = Vector3::from_fn(|_, _| entry());
            let bits = |m: &[f64]| m.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            let mul3 = crate::dynamics::mul3::<f64, 3>;
            assert_eq!(bits(mul3(&a, &b).as_slice()), bits((a * b).as_slice()));
            let m32 = crate::dynamics::mul3(&a, &c);
            assert_eq!(bits(m32.as_slice()), bits((a * c).as_slice()));
            let m31 = crate::dynamics::mul3(&a, &v);
            assert_eq!(bits(m31.as_slice()), bits((a * v).as_slice()));
        }
    }

    /// The controllers' terms in lanes (`ModelX4::terms`) are the scalar `Model::terms` of each
    /// lane bit for bit, on either copy and dispatched: four different models, random states,
    /// now and then an angle outside the sine table's range or a state that is not finite.
    #[test]
    fn batched_terms_equal_the_scalar_terms_bit_for_bit() {
        let models = batch_models();
        let mut rng = ChaCha8Rng::seed_from_u64(29);
        let bits = |t: &DynamicsTerms| -> Vec<u64> {
            let all = t
                .mass_matrix
                .iter()
                .chain(t.bias.iter())
                .chain(t.gravity.iter());
            // One NaN for every NaN (their payloads are not the point).
            all.map(|v| if v.is_nan() { 1 } else { v.to_bits() })
                .collect()
        };
        for round in 0..1000 {
            let pick: [usize; 4] = std::array::from_fn(|_| rng.random_range(0..models.len()));
            let lanes: [&Model; 4] = pick.map(|k| &models[k]);
            let x4 = ModelX4::new(lanes);
            let mut cases: [_; 4] = std::array::from_fn(|_| random_case(&mut rng));
            if round % 50 == 7 {
                cases[1].0[5] = 1.0e5;
            }
            if round % 50 == 11 {
                cases[2].1[3] = f64::NAN;
            }
            if round % 50 == 13 {
                cases[3].0[6] = -2.0e4;
            }
            let xi = cases.map(|c| c.0);
            let xd = cases.map(|c| c.1);
            let (xl, xdl) = (to_lanes(&xi), to_lanes(&xd));
            let plain = terms_of_lanes(&x4.terms_with::<Plain>(&xl, &xdl));
            let fused = terms_of_lanes(&x4.terms_with::<Fused>(&xl, &xdl));
            let each = x4.terms_each::<Plain>(&xl, &xdl);
            let dispatched = x4.terms(&xl, &xdl);
            for j in 0..4 {
                let m = lanes[j];
                let sp = m.terms_with::<Plain>(&xi[j], &xd[j]);
                let sf = m.terms_with::<Fused>(&xi[j], &xd[j]);
                let sd = m.terms(&xi[j], &xd[j]);
                assert_eq!(bits(&plain[j]), bits(&sp), "round {round} lane {j}");
                assert_eq!(bits(&fused[j]), bits(&sf), "round {round} lane {j}");
                assert_eq!(bits(&each[j]), bits(&sp), "round {round} lane {j}");
                assert_eq!(bits(&dispatched[j]), bits(&sd), "round {round} lane {j}");
            }
        }
    }

    /// One RK4 step in lanes gives, lane by lane, the bits of the scalar RK4 step's
    /// operations on either copy, with the stages' times and states passed to `eval`; and
    /// its finite flags name the lanes whose end has a non-finite entry.
    #[test]
    fn lanes_rk4_step_is_the_scalar_step_on_either_copy() {
        let mut rng = ChaCha8Rng::seed_from_u64(29);
        let mut lanes = || -> Lanes8 {
            std::array::from_fn(|_| {
                std::array::from_fn(|_| {
                    rng.random_range(-1.0..1.0) * 10f64.powi(rng.random_range(-6..6))
                })
            })
        };
        // A nonlinear derivative of mixed magnitudes, the same function per entry.
        let f = |x: f64, v: f64, t: f64| (x * 3.7).sin() * 1e3 - v * v * 0.25 + t;
        let (h, t) = (1e-3, 0.25);
        for round in 0..100 {
            let (mut xi, xi_dot) = (lanes(), lanes());
            if round % 10 == 0 {
                xi[round % 8][round % 4] = f64::NAN;
            }
            let mut times = Vec::new();
            let mut eval = |s: usize, x: &mut Lanes8, v: &mut Lanes8, a: &mut Lanes8| {
                times.push((s, [t, t + 0.5 * h, t + 0.5 * h, t + h][s]));
                for i in 0..8 {
                    for j in 0..4 {
                        a[i][j] = f(x[i][j], v[i][j], times.last().map_or(0.0, |p| p.1));
                    }
                }
            };
            let mut dispatched = Rk4Lanes::new(&xi, &xi_dot);
            let finite = lanes_rk4_step(&mut dispatched, h, &mut eval);
            let mut portable = Rk4Lanes::new(&xi, &xi_dot);
            let finite_portable = rk4_step_plain(&mut portable, h, &mut eval);
            assert_eq!(
                times.iter().map(|p| p.0).collect::<Vec<_>>(),
                [0, 1, 2, 3, 0, 1, 2, 3]
            );
            for j in 0..4 {
                let mut x = [0.0; 8];
                let mut v = [0.0; 8];
                for i in 0..8 {
                    (x[i], v[i]) = (xi[i][j], xi_dot[i][j]);
                }
                // The scalar step: k_s = (v_s, f(x_s, v_s, t_s)).
                let acc = |x: &[f64; 8], v: &[f64; 8], ts: f64| -> [f64; 8] {
                    std::array::from_fn(|i| f(x[i], v[i], ts))
                };
                let stage = |x: &[f64; 8], k: &[f64; 8], c: f64| -> [f64; 8] {
                    std::array::from_fn(|i| x[i] + k[i] * c)
                };
                let a1 = acc(&x, &v, t);
                let (x2, v2) = (stage(&x, &v, 0.5 * h), stage(&v, &a1, 0.5 * h));
                let a2 = acc(&x2, &v2, t + 0.5 * h);
                let (x3, v3) = (stage(&x, &v2, 0.5 * h), stage(&v, &a2, 0.5 * h));
                let a3 = acc(&x3, &v3, t + 0.5 * h);
                let (x4, v4) = (stage(&x, &v3, h), stage(&v, &a3, h));
                let a4 = acc(&x4, &v4, t + h);
                let c = h / 6.0;
                for i in 0..8 {
                    let xe = x[i] + (v[i] + v2[i] * 2.0 + v3[i] * 2.0 + v4[i]) * c;
                    let ve = v[i] + (a1[i] + a2[i] * 2.0 + a3[i] * 2.0 + a4[i]) * c;
                    for st in [&dispatched, &portable] {
                        assert_eq!(st.xi[0][i][j].to_bits(), xe.to_bits(), "round {round}");
                        assert_eq!(st.xi_dot[0][i][j].to_bits(), ve.to_bits(), "round {round}");
                    }
                }
                let end_finite = (0..8).all(|i| {
                    dispatched.xi[0][i][j].is_finite() && dispatched.xi_dot[0][i][j].is_finite()
                });
                assert_eq!(finite[j], end_finite);
                assert_eq!(finite_portable[j], end_finite);
            }
        }
    }

    /// The step with the model evaluated directly ([`lanes_rk4_step_of`]) gives the bits of
    /// [`lanes_rk4_step`] with [`ModelX4::accelerations`] as its evaluation, on random models
    /// (singular ones among them) and states (a NaN now and then), and flags as singular
    /// exactly the lanes where a stage met a singular mass matrix at a finite state.
    #[test]
    fn the_model_s_rk4_step_is_the_step_of_its_evaluations() {
        let models = batch_models();
        let mut rng = ChaCha8Rng::seed_from_u64(31);
        let mut flagged = 0;
        for round in 0..300 {
            let pick: [usize; 4] = std::array::from_fn(|_| {
                if rng.random_range(0..8) == 0 {
                    rng.random_range(4..6)
                } else {
                    rng.random_range(0..4)
                }
            });
            let x4 = ModelX4::new(pick.map(|k| &models[k]));
            let mut cases: [_; 4] = std::array::from_fn(|_| random_case(&mut rng));
            if round % 10 == 3 {
                cases[round % 4].1[2] = f64::NAN;
            }
            let (xl, xdl) = (to_lanes(&cases.map(|c| c.0)), to_lanes(&cases.map(|c| c.1)));
            let mut inputs = LaneInputs::default();
            for (j, c) in cases.iter().enumerate() {
                inputs.set(j, &c.2, c.3, &c.4);
            }
            let mut direct = Rk4Lanes::new(&xl, &xdl);
            let (finite, singular) = lanes_rk4_step_of(&x4, &inputs, &mut direct, 1e-3);
            let mut staged = Rk4Lanes::new(&xl, &xdl);
            let mut expected = [false; 4];
            let finite_staged = lanes_rk4_step(&mut staged, 1e-3, |_, xi, xi_dot, acc| {
                let ok = x4.accelerations(xi, xi_dot, &inputs, acc);
                for j in 0..4 {
                    let lane_finite =
                        (0..8).all(|i| xi[i][j].is_finite() && xi_dot[i][j].is_finite());
                    expected[j] |= !ok[j] && lane_finite;
                }
            });
            assert_eq!(finite, finite_staged, "round {round}");
            assert_eq!(singular, expected, "round {round}");
            flagged += singular.iter().filter(|s| **s).count();
            for s in 0..4 {
                for (a, b) in [
                    (&direct.xi[s], &staged.xi[s]),
                    (&direct.xi_dot[s], &staged.xi_dot[s]),
                    (&direct.acc[s], &staged.acc[s]),
                ] {
                    for i in 0..8 {
                        for j in 0..4 {
                            let same = a[i][j].to_bits() == b[i][j].to_bits()
                                || (a[i][j].is_nan() && b[i][j].is_nan());
                            assert!(same, "round {round} stage {s} [{i}][{j}]");
                        }
                    }
                }
            }
        }
        assert!(flagged > 10, "singular lanes met: {flagged}");
    }

    /// The lanes' RK4 sums give the bits of the scalar operations: random entries of mixed
    /// magnitudes (where a fused multiply-add would round differently). The AVX2 copy inlines
    /// the same helpers (`lanes_rk4_step_is_the_scalar_step_on_either_copy`).
    #[test]
    fn lanes_rk4_sums_are_the_scalar_operations() {
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        let mut lanes = || -> Lanes8 {
            std::array::from_fn(|_| {
                std::array::from_fn(|_| {
                    rng.random_range(-1.0..1.0) * 10f64.powi(rng.random_range(-8..8))
                })
            })
        };
        for _ in 0..200 {
            let (x, k1, k2, k3, k4) = (lanes(), lanes(), lanes(), lanes(), lanes());
            let c = 1e-3 / 6.0;
            let mut portable = [[0.0; 4]; 8];
            plus_scaled_plain(&x, &k1, 0.5e-3, &mut portable);
            let mut updated_portable = x;
            rk4_update_plain(&mut updated_portable, [&k1, &k2, &k3, &k4], c);
            for i in 0..8 {
                for j in 0..4 {
                    let scalar_stage = x[i][j] + k1[i][j] * 0.5e-3;
                    assert_eq!(portable[i][j].to_bits(), scalar_stage.to_bits());
                    let scalar =
                        x[i][j] + (k1[i][j] + k2[i][j] * 2.0 + k3[i][j] * 2.0 + k4[i][j]) * c;
                    assert_eq!(updated_portable[i][j].to_bits(), scalar.to_bits());
                }
            }
        }
    }

    /// The FFT's butterflies: both copies give the operations' bits, written out one by one
    /// (odd lengths too, so the vector loops' remainders are taken).
    #[test]
    fn fft_butterflies_are_the_scalar_operations_on_either_copy() {
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        for len in [1, 2, 3, 4, 5, 7, 8, 13, 64, 255] {
            let mut v = || -> Vec<f64> {
                (0..len)
                    .map(|_| rng.random_range(-1.0..1.0) * 10f64.powi(rng.random_range(-6..6)))
                    .collect()
            };
            let (ra, rb, ia, ib, wr, wi) = (v(), v(), v(), v(), v(), v());
            let (mut era, mut erb, mut eia, mut eib) =
                (ra.clone(), rb.clone(), ia.clone(), ib.clone());
            for k in 0..len {
                let (xr, xi) = (rb[k] * wr[k] - ib[k] * wi[k], rb[k] * wi[k] + ib[k] * wr[k]);
                erb[k] = ra[k] - xr;
                eib[k] = ia[k] - xi;
                era[k] = ra[k] + xr;
                eia[k] = ia[k] + xi;
            }
            let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            let mut copies: Vec<(&str, [Vec<f64>; 4])> = Vec::new();
            let mut p = [ra.clone(), rb.clone(), ia.clone(), ib.clone()];
            let [a, b, c, d] = &mut p;
            fft_butterflies_portable(a, b, c, d, &wr, &wi);
            copies.push(("portable", p));
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                let mut p = [ra.clone(), rb.clone(), ia.clone(), ib.clone()];
                let [a, b, c, d] = &mut p;
                // SAFETY: the CPU has AVX2.
                unsafe { fma::fft_butterflies(a, b, c, d, &wr, &wi) };
                copies.push(("avx2", p));
            }
            let mut p = [ra.clone(), rb.clone(), ia.clone(), ib.clone()];
            let [a, b, c, d] = &mut p;
            fft_butterflies(a, b, c, d, &wr, &wi);
            copies.push(("dispatched", p));
            for (name, [a, b, c, d]) in &copies {
                assert_eq!(bits(a), bits(&era), "{name}, length {len}");
                assert_eq!(bits(b), bits(&erb), "{name}, length {len}");
                assert_eq!(bits(c), bits(&eia), "{name}, length {len}");
                assert_eq!(bits(d), bits(&eib), "{name}, length {len}");
            }
        }
    }

    /// The robot lockstep loop's step end on either copy: the states of the sums, and per
    /// lane whether every entry is finite, as `f64::is_finite` over the lane says (an
    /// infinity, a NaN or an overflow of the sum in one lane only; the largest and the
    /// subnormal numbers finite).
    #[test]
    fn robot_step_ends_flag_the_lanes_that_are_not_finite_on_either_copy() {
        fn check<const S: usize>(rng: &mut ChaCha8Rng) {
            let mut arr = || -> [F64x4; S] {
                std::array::from_fn(|_| F64x4(std::array::from_fn(|_| rng.random_range(-2.0..2.0))))
            };
            let (x0, s2, s3, s4) = (arr(), arr(), arr(), arr());
            let (k1, k2, k3, k4) = (arr(), arr(), arr(), arr());
            let specials = [
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NAN,
                -f64::NAN,
                f64::MAX,
                f64::MIN_POSITIVE / 8.0,
                -0.0,
            ];
            for (c, &v) in specials.iter().enumerate() {
                for at in [0, S / 2 - 1, S / 2, S - 1] {
                    let l = c % 4;
                    // The special value in the state, or as a rate (the sum then overflows
                    // for the largest number: an infinity the sums make).
                    for in_rate in [false, true] {
                        let mut x = x0;
                        let mut k2 = k2;
                        if in_rate {
                            k2[at.max(S / 2)].0[l] = v;
                            x[at.min(S / 2 - 1)].0[l] = f64::MAX;
                        } else {
                            x[at].0[l] = v;
                        }
                        let mut want = x;
                        robot_rk4_finish_x4_with(
                            &mut want,
                            [&s2, &s3, &s4],
                            [&k1, &k2, &k3, &k4],
                            0.1,
                        );
                        let flags: [bool; 4] =
                            std::array::from_fn(|l| want.iter().all(|e| e.0[l].is_finite()));
                        let mut copies = Vec::new();
                        let mut p = x;
                        let got =
                            robot_rk4_finish_x4(&mut p, [&s2, &s3, &s4], [&k1, &k2, &k3, &k4], 0.1);
                        copies.push(("dispatched", p, got));
                        let mut p = x;
                        robot_rk4_finish_x4_plain(
                            &mut p,
                            [&s2, &s3, &s4],
                            [&k1, &k2, &k3, &k4],
                            0.1,
                        );
                        copies.push(("portable", p, robot_rk4_finish_x4_finite_plain(&p)));
                        #[cfg(target_arch = "x86_64")]
                        if std::arch::is_x86_feature_detected!("avx2") {
                            let mut p = x;
                            // SAFETY: the CPU has AVX2.
                            let got = unsafe {
                                fma::robot_rk4_finish_x4(
                                    &mut p,
                                    [&s2, &s3, &s4],
                                    [&k1, &k2, &k3, &k4],
                                    0.1,
                                );
                                fma::robot_rk4_finish_x4_finite(&p)
                            };
                            copies.push(("avx2", p, got));
                        }
                        let bits = |a: &[F64x4; S]| a.map(|e| e.0.map(f64::to_bits));
                        for (name, p, got) in &copies {
                            assert_eq!(bits(p), bits(&want), "{name}, S {S}, {v} at {at}");
                            assert_eq!(*got, flags, "{name}, S {S}, {v} at {at} of lane {l}");
                        }
                        assert!(flags.iter().filter(|f| !**f).count() <= 1);
                        if !v.is_finite() && !in_rate {
                            assert!(!flags[l], "{v} at {at} of lane {l}");
                        }
                    }
                }
            }
        }
        let mut rng = ChaCha8Rng::seed_from_u64(29);
        check::<12>(&mut rng);
        check::<22>(&mut rng);
        check::<36>(&mut rng);
    }
}
