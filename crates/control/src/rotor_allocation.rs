//! Bounded control allocation for any rotor layout: from a desired body wrench to rotor
//! thrusts within their limits, with priorities.
//!
//! A layout is the `6 x m` map `A` from the thrusts `u` (N) to the body wrench
//! `[f_B (N); tau_B (N m)]` in the base frame (one column per rotor,
//! `uam_model::robot::RobotModel::rotor_wrench_map`) and per-rotor limits
//! `u_min,k <= u_k <= u_max,k` (N). [`RotorAllocator::new`] classifies it by the rank of `A`
//! (singular value decomposition):
//!
//! - rank 6: [`LayoutKind::FullyActuated`] (such as a hexarotor with tilted rotors): the
//!   desired output is the whole wrench `[f_x, f_y, f_z, tau_x, tau_y, tau_z]`;
//! - rank 4 with every thrust axis parallel to one direction `d` (quad, hex, octo,
//!   coaxial): [`LayoutKind::Parallel`], under-actuated: the outputs are the collective
//!   thrust `T = d . f_B` (N) and the three torques `[T, tau_x, tau_y, tau_z]`;
//! - any other rank, or rank 4 with axes that are not parallel: the error
//!   [`LayoutError::UnsupportedRank`] naming the rank.
//!
//! # Algorithm
//!
//! **Choice:** lexicographic (prioritized) bounded least squares, one level after the other,
//! each level solved exactly: level `j` minimizes `|C_j u - w_j|^2` over the thrusts that are
//! within their limits *and* keep every earlier level's achieved outputs `C_i u` (`i < j`)
//! exactly as that level left them (the sequential least squares of Härkegård, "Efficient
//! active set algorithms for solving constrained least squares problems in aircraft control
//! allocation", IEEE CDC 2002, extended from two levels to several). The levels, highest
//! priority first:
//!
//! 1. the collective thrust (`f_z` for a fully actuated layout, `T` for a parallel one);
//! 2. the roll and pitch torques `tau_x, tau_y`;
//! 3. fully actuated only: the horizontal force `f_x, f_y`. **Choice:** after roll and pitch
//!    (the attitude must hold for any force in the base frame to mean anything) and before
//!    yaw (a yaw error only turns the base about its thrust axis, a horizontal force error
//!    lets it drift off its position);
//! 4. the yaw torque `tau_z`;
//! 5. for layouts with more rotors than outputs, among what is left, the least `|u|^2` (the
//!    pseudo-inverse solution when no limit is hit).
//!
//! Each level is in one unit (N or N m), so no weights mix forces and torques. This is the
//! priority of \[P\]'s quadrotor mixer ([`crate::allocation::saturating_thrusts`]: thrust, then
//! roll and pitch, then yaw) without its per-axis clipping: a level may use whatever the
//! levels below would have taken (a roll torque beyond the quadrotor mixer's headroom, paid
//! for by yaw).
//!
//! Each level is a convex quadratic program over a box and equalities, solved by a primal
//! active-set method (Nocedal & Wright, "Numerical Optimization", 2nd ed., sec. 16.5): a
//! working set of thrusts held at a bound; on the others the step to the minimum of the
//! level's objective within the null space of the earlier levels' rows, the least-norm
//! one; a step cut at the first bound it meets, which joins the working set; at a minimum the
//! multipliers of the bounds, and the thrust whose multiplier has the wrong sign leaves
//! the working set. The null spaces, least-norm steps and multipliers come from orthonormal
//! bases of the (at most six) rows involved, by Gram-Schmidt twice (`RowBasis`; **Choice:**
//! not an SVD, see there), so rank-deficient levels and dependent earlier rows need no
//! special case and the earlier levels' outputs stay as they were to rounding. Every iterate
//! stays within the limits (the start is the box projection of the unconstrained
//! pseudo-inverse solution), so the result always holds the limits; the iterations per
//! level are capped ([`MAX_ITERATIONS_PER_LEVEL`]), and a bound released only to block again
//! at once (the multipliers of a degenerate working set are not unique) is not released
//! again before the iterate moves. Storage is fixed-size (`nalgebra` static matrices of at
//! most [`MAX_ROTORS`] columns): an allocation never touches the heap.
//!
//! Feasible wrenches are realized to rounding on every layout of the tests, random ones with
//! nearly dependent columns included (`tests/rotor_allocation.rs`: 2000 per run; 10^5 passed
//! once).
//!
//! **Choice (solver):** the project's own active-set method, not an interior-point solver
//! such as `clarabel`: the result is exact (the active-set method finishes with the exact
//! minimizer of each level, up to rounding, rather than to an interior-point tolerance), it
//! needs no heap in the hot path, and the problems are tiny (at most 12 variables, 6 rows).
//! Its cost is measured with callgrind (`examples/rotor_allocation.rs`; figures in
//! `ARCHITECTURE.md`).

use nalgebra::{SMatrix, SVector, Vector3, SVD};
use uam_model::robot::{RobotDescription, RobotModel, MAX_ROTORS};

/// The iteration cap of one priority level of [`RotorAllocator::allocate`].
pub const MAX_ITERATIONS_PER_LEVEL: usize = 4 * MAX_ROTORS + 8;

/// Relative tolerance of the rank decisions: a singular value counts when it exceeds
/// `RANK_TOLERANCE` times the largest one.
pub const RANK_TOLERANCE: f64 = 1e-9;

/// Relative tolerance of the rank of the earlier levels' rows on the free thrusts.
/// **Choice:** far below [`RANK_TOLERANCE`]: only rows dependent to rounding count as
/// dependent, so that a step never moves along a direction that changes an earlier level's
/// output by more than rounding (a nearly dependent row stays a constraint).
const CONSTRAINT_TOLERANCE: f64 = 1e-13;

/// Relative residual below which the pseudo-inverse thrusts count as realizing the desired
/// outputs exactly ([`RotorAllocator::allocate`]'s fast path). **Choice:** a thousandth of
/// the saturation test's `1e-9`: on a well-conditioned layout the residual is rounding
/// (about `1e-16`); on a nearly degenerate one, whose pseudo-inverse (by an SVD) is less
/// accurate, the active-set levels refine it.
const FAST_PATH_TOLERANCE: f64 = 1e-12;

/// Largest magnitude of a desired output (N or N m): larger values are held to it, so that
/// no product overflows.
const OUTPUT_BOUND: f64 = 1e12;

type Rows = SMatrix<f64, 6, MAX_ROTORS>;
type Thrusts = SVector<f64, MAX_ROTORS>;
type Outputs = SVector<f64, 6>;

/// The class of a rotor layout.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LayoutKind {
    /// Rank 6: every wrench direction is actuated. Outputs `[f_x, f_y, f_z, tau_x, tau_y,
    /// tau_z]` (N, N m), in the base frame.
    FullyActuated,
    /// Rank 4, every thrust axis parallel to `axis` (unit, in the base frame; the first
    /// rotor's direction). Outputs `[T, tau_x, tau_y, tau_z]`: the collective thrust
    /// `T = axis . f_B` (N) and the torques (N m).
    Parallel {
        /// The common thrust direction (unit, base frame).
        axis: Vector3<f64>,
    },
}

/// Why a rotor layout cannot be allocated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LayoutError {
    /// No rotors, or more than [`MAX_ROTORS`].
    #[error("a layout needs 1 to {max} rotors, not {count}", max = MAX_ROTORS)]
    RotorCount {
        /// The number of rotors given.
        count: usize,
    },
    /// The map and the limits have different numbers of rotors.
    #[error("{columns} map columns but {limits} thrust limits")]
    LengthMismatch {
        /// Columns of the map.
        columns: usize,
        /// Limit pairs.
        limits: usize,
    },
    /// A map entry is not finite.
    #[error("rotor {rotor}: the wrench map is not finite")]
    NonFiniteMap {
        /// The rotor (index from 0).
        rotor: usize,
    },
    /// Limits that are not finite or with `thrust_min > thrust_max`.
    #[error("rotor {rotor}: thrust limits [{min}, {max}] N are not a finite interval")]
    BadLimits {
        /// The rotor (index from 0).
        rotor: usize,
        /// Its lowest thrust (N).
        min: f64,
        /// Its highest thrust (N).
        max: f64,
    },
    /// A rank other than 6, or rank 4 with thrust axes that are not all parallel.
    #[error(
        "the rotor wrench map has rank {rank}{}: only rank 6 (fully actuated) and rank 4 with \
         parallel thrust axes (collective thrust and three torques) can be allocated",
        if *parallel { "" } else { " (thrust axes not parallel)" }
    )]
    UnsupportedRank {
        /// The rank of the `6 x m` map.
        rank: usize,
        /// Whether every thrust axis is parallel to the first.
        parallel: bool,
        /// Its singular values, largest first (N per N, m).
        singular_values: [f64; 6],
    },
}

/// The thrusts an allocation found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Allocated {
    thrusts: [f64; MAX_ROTORS],
    m: usize,
    /// The outputs the thrusts realize, in the layout's output order (N, N m).
    pub achieved: [f64; 6],
    /// Whether any output differs from the desired one by more than the rounding tolerance
    /// (the wrench could not be realized within the limits).
    pub saturated: bool,
    /// Active-set iterations over all levels (a cost figure).
    pub iterations: usize,
}

impl Allocated {
    /// The rotor thrusts (N), one per rotor.
    pub fn thrusts(&self) -> &[f64] {
        &self.thrusts[..self.m]
    }
}

/// A layout ready to allocate: its output rows, limits and pseudo-inverse.
#[derive(Debug, Clone, PartialEq)]
pub struct RotorAllocator {
    kind: LayoutKind,
    m: usize,
    n_out: usize,
    rows: Rows,
    lo: Thrusts,
    hi: Thrusts,
    pinv: SMatrix<f64, MAX_ROTORS, 6>,
    singular_values: [f64; 6],
    rank: usize,
    /// The absolute singular-value tolerance (`RANK_TOLERANCE` times the largest).
    tol: f64,
    /// The priority levels: the output rows of each, in order.
    levels: &'static [&'static [usize]],
}

const FULL_LEVELS: &[&[usize]] = &[&[2], &[3, 4], &[0, 1], &[5]];
const PARALLEL_LEVELS: &[&[usize]] = &[&[0], &[1, 2], &[3]];

impl RotorAllocator {
    /// The allocator of the `6 x m` map `map` (one `[force; torque]` column per rotor, N per
    /// N and m) with the limits `limits[k] = (thrust_min, thrust_max)` (N), or why it cannot
    /// be built.
    pub fn new(map: &[[f64; 6]], limits: &[(f64, f64)]) -> Result<RotorAllocator, LayoutError> {
        let m = map.len();
        if m == 0 || m > MAX_ROTORS {
            return Err(LayoutError::RotorCount { count: m });
        }
        if limits.len() != m {
            return Err(LayoutError::LengthMismatch {
                columns: m,
                limits: limits.len(),
            });
        }
        let mut full = Rows::zeros();
        let (mut lo, mut hi) = (Thrusts::zeros(), Thrusts::zeros());
        for (k, (col, &(min, max))) in map.iter().zip(limits).enumerate() {
            if !col.iter().all(|v| v.is_finite()) {
                return Err(LayoutError::NonFiniteMap { rotor: k });
            }
            if !(min.is_finite() && max.is_finite() && min <= max) {
                return Err(LayoutError::BadLimits { rotor: k, min, max });
            }
            for r in 0..6 {
                full[(r, k)] = col[r];
            }
            (lo[k], hi[k]) = (min, max);
        }
        let singular_values = sorted_singular_values(&full);
        let tol = RANK_TOLERANCE * singular_values[0];
        let rank = singular_values.iter().filter(|&&s| s > tol).count();
        let axis = parallel_axis(map);
        let (kind, rows, n_out, levels) = match (rank, axis) {
            (6, _) => (LayoutKind::FullyActuated, full, 6, FULL_LEVELS),
            (4, Some(axis)) => {
                let mut rows = Rows::zeros();
                for k in 0..m {
                    rows[(0, k)] = axis.dot(&Vector3::new(map[k][0], map[k][1], map[k][2]));
                    for r in 0..3 {
                        rows[(1 + r, k)] = map[k][3 + r];
                    }
                }
                (LayoutKind::Parallel { axis }, rows, 4, PARALLEL_LEVELS)
            }
            _ => {
                return Err(LayoutError::UnsupportedRank {
                    rank,
                    parallel: axis.is_some(),
                    singular_values,
                })
            }
        };
        let pinv = pseudo_inverse(&rows, tol);
        Ok(RotorAllocator {
            kind,
            m,
            n_out,
            rows,
            lo,
            hi,
            pinv,
            singular_values,
            rank,
            tol,
            levels,
        })
    }

    /// The allocator of a robot's rotors: its model's wrench map and its description's
    /// thrust limits.
    pub fn for_robot(
        model: &RobotModel,
        description: &RobotDescription,
    ) -> Result<RotorAllocator, LayoutError> {
        let limits: Vec<(f64, f64)> = description
            .rotors
            .iter()
            .map(|r| (r.thrust_min, r.thrust_max))
            .collect();
        RotorAllocator::new(model.rotor_wrench_map(), &limits)
    }

    /// The layout's class.
    pub fn kind(&self) -> LayoutKind {
        self.kind
    }

    /// The rank of the `6 x m` wrench map.
    pub fn rank(&self) -> usize {
        self.rank
    }

    /// The singular values of the `6 x m` wrench map, largest first.
    pub fn singular_values(&self) -> [f64; 6] {
        self.singular_values
    }

    /// The number of rotors `m`.
    pub fn n_rotors(&self) -> usize {
        self.m
    }

    /// The number of outputs: 6 (fully actuated) or 4 (parallel).
    pub fn n_outputs(&self) -> usize {
        self.n_out
    }

    /// The outputs (N, N m; the layout's order) that the thrusts `u` (N) give.
    ///
    /// # Panics
    /// If `u.len() != m`.
    pub fn outputs(&self, u: &[f64]) -> [f64; 6] {
        assert_eq!(u.len(), self.m, "thrusts: length != number of rotors");
        let mut x = Thrusts::zeros();
        x.as_mut_slice()[..self.m].copy_from_slice(u);
        let y = self.rows * x;
        let mut out = [0.0; 6];
        out[..self.n_out].copy_from_slice(&y.as_slice()[..self.n_out]);
        out
    }

    /// The thrusts (N) within their limits that realize `desired` (the layout's outputs, see
    /// [`LayoutKind`]; N, N m) or, when no thrusts can, that realize it by priority (see the
    /// module's documentation). A non-finite desired output is taken as 0 (and reported
    /// as saturated); magnitudes are held to 1e12.
    ///
    /// **Fast path:** the layout's pseudo-inverse (computed once, in
    /// [`RotorAllocator::new`]) gives the least-norm thrusts that realize `desired` (the
    /// output rows have full rank). When they are within their limits (and realize it to
    /// rounding) they solve every level: each level's objective is zero there, and among the
    /// thrusts that realize every output they have the least `|u|^2`. The levels then do not
    /// run (`iterations` 0); otherwise they start from the box projection of those thrusts.
    /// The problem's solution is unique where the wrench is feasible, so both paths give it
    /// (`tests/rotor_allocation.rs` compares them with [`RotorAllocator::allocate_by_levels`]).
    ///
    /// # Panics
    /// If `desired.len() != self.n_outputs()`.
    pub fn allocate(&self, desired: &[f64]) -> Allocated {
        let (d, bad_input) = self.clean(desired);
        let mut u = self.pinv * d;
        if !bad_input {
            if let Some(y) = self.exact_within_limits(&d, &u) {
                return self.finish_with(&d, u, &y, false, 0);
            }
        }
        self.project(&mut u);
        let iterations = self.solve_levels(&d, &mut u);
        self.finish(&d, u, bad_input, iterations)
    }

    /// [`RotorAllocator::allocate`] always by the active-set levels, also where the
    /// pseudo-inverse thrusts are within their limits (the reference of its fast path).
    ///
    /// # Panics
    /// If `desired.len() != self.n_outputs()`.
    pub fn allocate_by_levels(&self, desired: &[f64]) -> Allocated {
        let (d, bad_input) = self.clean(desired);
        let mut u = self.pinv * d;
        self.project(&mut u);
        let iterations = self.solve_levels(&d, &mut u);
        self.finish(&d, u, bad_input, iterations)
    }

    /// The desired outputs with non-finite entries as 0 and magnitudes held to
    /// [`OUTPUT_BOUND`], and whether any was not finite.
    fn clean(&self, desired: &[f64]) -> (Outputs, bool) {
        assert_eq!(desired.len(), self.n_out, "desired: length != outputs");
        let mut d = Outputs::zeros();
        let mut bad_input = false;
        for (i, &v) in desired.iter().enumerate() {
            bad_input |= !v.is_finite();
            d[i] = if v.is_finite() {
                v.clamp(-OUTPUT_BOUND, OUTPUT_BOUND)
            } else {
                0.0
            };
        }
        (d, bad_input)
    }

    /// The outputs `y` of `u` if every thrust of `u` is within its limits and `u` realizes
    /// `d` to [`FAST_PATH_TOLERANCE`] (relative to the scale of [`RotorAllocator::finish`]'s
    /// test); `None` otherwise.
    fn exact_within_limits(&self, d: &Outputs, u: &Thrusts) -> Option<Outputs> {
        if !(0..self.m).all(|k| u[k] >= self.lo[k] && u[k] <= self.hi[k]) {
            return None;
        }
        let y = self.rows * u;
        let s = self.singular_values[0] * u.amax();
        (0..self.n_out)
            .all(|i| (y[i] - d[i]).abs() <= FAST_PATH_TOLERANCE * (1.0 + d[i].abs() + s))
            .then_some(y)
    }

    /// The priority levels from the feasible `u`; returns the iterations made.
    fn solve_levels(&self, d: &Outputs, u: &mut Thrusts) -> usize {
        let mut equalities = Rows::zeros();
        let mut iterations = 0;
        for level in self.levels {
            let mut c = Rows::zeros();
            let mut t = Outputs::zeros();
            for (i, &r) in level.iter().enumerate() {
                c.set_row(i, &self.rows.row(r));
                t[i] = d[r];
            }
            iterations += self.solve_level(Objective::Rows(&c, &t), &equalities, u);

            for &r in level.iter() {
                equalities.set_row(r, &self.rows.row(r));
            }
        }
        if self.m > self.n_out {
            iterations += self.solve_level(Objective::Norm, &equalities, u);
        }
        self.project(u);
        iterations
    }

    /// The result of the thrusts `u` (within their limits) for the desired outputs `d`.
    fn finish(&self, d: &Outputs, u: Thrusts, bad_input: bool, iterations: usize) -> Allocated {
        let y = self.rows * u;
        self.finish_with(d, u, &y, bad_input, iterations)
    }

    /// [`RotorAllocator::finish`] with the outputs `y = rows u` already formed.
    fn finish_with(
        &self,
        d: &Outputs,
        u: Thrusts,
        y: &Outputs,
        bad_input: bool,
        iterations: usize,
    ) -> Allocated {
        let mut achieved = [0.0; 6];
        let mut saturated = bad_input;
        let s = self.singular_values[0] * u.amax();
        for i in 0..self.n_out {
            achieved[i] = y[i];
            let scale = 1.0 + d[i].abs() + s;
            saturated |= (y[i] - d[i]).abs() > 1e-9 * scale;
        }
        let mut thrusts = [0.0; MAX_ROTORS];
        thrusts[..self.m].copy_from_slice(&u.as_slice()[..self.m]);
        Allocated {
            thrusts,
            m: self.m,
            achieved,
            saturated,
            iterations,
        }
    }

    /// `u` held to the limits (a NaN to the lower limit); the padding beyond `m` to 0.
    fn project(&self, u: &mut Thrusts) {
        for k in 0..MAX_ROTORS {
            u[k] = if k >= self.m {
                0.0
            } else if u[k].is_nan() {
                self.lo[k]
            } else {
                u[k].clamp(self.lo[k], self.hi[k])
            };
        }
    }

    /// The working set of `u`: `-1` at the lower limit, `+1` at the upper, `0` free; the
    /// padding and rotors with equal limits are fixed.
    fn working_set(&self, u: &Thrusts) -> [i8; MAX_ROTORS] {
        let mut w = [-1; MAX_ROTORS];
        for k in 0..self.m {
            w[k] = if u[k] <= self.lo[k] {
                -1
            } else if u[k] >= self.hi[k] {
                1
            } else {
                0
            };
        }
        w
    }

    /// One priority level by the primal active-set method, from the feasible `u`, keeping
    /// `equalities * u` as it is; returns the iterations made.
    ///
    /// **Choice (degenerate working sets):** when the earlier levels' rows are dependent on
    /// the free thrusts, their multipliers are not unique, and a bound whose multiplier has
    /// the wrong sign for the least-norm choice may be released only to block again at once
    /// (a zero step). Such a thrust is not released again until the iterate moves; with no
    /// other candidate the level is finished.
    fn solve_level(&self, objective: Objective<'_>, equalities: &Rows, u: &mut Thrusts) -> usize {
        let mut w = self.working_set(u);
        let e_tol = CONSTRAINT_TOLERANCE * self.singular_values[0];
        let move_tol = 1e-14 * (1.0 + self.hi.amax().max(-self.lo.min()));
        let mut stalled = [false; MAX_ROTORS];
        let mut released: Option<usize> = None;
        for it in 1..=MAX_ITERATIONS_PER_LEVEL {
            let mask = Thrusts::from_fn(|k, _| if w[k] == 0 { 1.0 } else { 0.0 });
            let basis = RowBasis::new(&masked(equalities, &mask), e_tol);
            let projector = basis.null_space_projector(&mask);
            let step = objective.step(&projector, u, self.tol);
            let (alpha, block) = self.ratio_test(u, &step, &w);

            *u += step * alpha;
            if (step * alpha).amax() > move_tol {
                stalled = [false; MAX_ROTORS];
            }
            if let Some(k) = block {
                u[k] = if step[k] < 0.0 {
                    self.lo[k]
                } else {
                    self.hi[k]
                };
                w[k] = if step[k] < 0.0 { -1 } else { 1 };
                if released == Some(k) && (step * alpha).amax() <= move_tol {
                    stalled[k] = true;
                }
                released = None;
                continue;
            }
            released = None;
            // At the minimum on the working set: the multipliers of the bounds.
            let g = objective.gradient(u);
            let nu = basis.multipliers(&(g.component_mul(&mask)));
            let q = g - equalities.transpose() * nu;
            let tol_q = 1e-10 * (1.0 + objective.scale());
            let mut worst = tol_q;
            for k in 0..self.m {
                let v = f64::from(w[k]) * q[k];
                if w[k] != 0 && self.lo[k] < self.hi[k] && !stalled[k] && v > worst {
                    (worst, released) = (v, Some(k));
                }
            }
            match released {
                Some(k) => w[k] = 0,
                None => return it,
            }
        }
        MAX_ITERATIONS_PER_LEVEL
    }

    /// The largest `alpha <= 1` that keeps `u + alpha step` within the limits, and the free
    /// thrust that meets its limit first (if `alpha < 1`).
    fn ratio_test(
        &self,
        u: &Thrusts,
        step: &Thrusts,
        w: &[i8; MAX_ROTORS],
    ) -> (f64, Option<usize>) {
        let mut alpha = 1.0;
        let mut block = None;
        for k in 0..self.m {
            if w[k] != 0 {
                continue;
            }
            let a = if step[k] < 0.0 {
                (self.lo[k] - u[k]) / step[k]
            } else if step[k] > 0.0 {
                (self.hi[k] - u[k]) / step[k]
            } else {
                continue;
            };
            if a < alpha {
                (alpha, block) = (a.max(0.0), Some(k));
            }
        }
        (alpha, block)
    }
}

/// The objective of one level.
#[derive(Clone, Copy)]
enum Objective<'a> {
    /// `|C u - t|^2` (the rows of `C` beyond its level's count are zero).
    Rows(&'a Rows, &'a Outputs),
    /// `|u|^2`.
    Norm,
}

impl Objective<'_> {
    /// The least-norm step `p = P y` to the minimum of the objective over `u + range(P)`.
    fn step(
        &self,
        projector: &SMatrix<f64, MAX_ROTORS, MAX_ROTORS>,
        u: &Thrusts,
        tol: f64,
    ) -> Thrusts {
        match self {
            Objective::Norm => -(projector * u),
            Objective::Rows(c, t) => {
                // The least-norm solution of `A y = r` in the least-squares sense, `A = C P`.
                let a = *c * projector;
                let r = *t - *c * u;
                projector * RowBasis::new(&a, tol).least_norm_solution(&r)
            }
        }
    }

    /// Half the gradient of the objective at `u`.
    fn gradient(&self, u: &Thrusts) -> Thrusts {
        match self {
            Objective::Norm => *u,
            Objective::Rows(c, t) => c.transpose() * (*c * u - *t),
        }
    }

    /// A scale of the gradient, for the multipliers' tolerance.
    fn scale(&self) -> f64 {
        match self {
            Objective::Norm => 1.0,
            Objective::Rows(c, t) => c.amax() * (1.0 + t.amax()),
        }
    }
}

/// `rows` with the columns where `mask` is 0 set to 0.
fn masked(rows: &Rows, mask: &Thrusts) -> Rows {
    let mut out = *rows;
    for k in 0..MAX_ROTORS {
        if mask[k] == 0.0 {
            out.column_mut(k).fill(0.0);
        }
    }
    out
}

/// An orthonormal basis of the space spanned by the rows of a `6 x MAX_ROTORS` matrix `A`,
/// by classical Gram-Schmidt with reorthogonalization (each row orthogonalized twice against
/// the basis so far): `A = R Q`, `Q` the `rank` orthonormal rows, `R` lower trapezoidal
/// (`6 x rank`). A row whose part orthogonal to the earlier ones is at most `tol` in norm
/// adds no basis row (it counts as dependent).
///
/// **Choice:** not an SVD. `nalgebra`'s SVD loses accuracy on matrices with a tiny
/// nonzero singular value (its convergence test uses an absolute epsilon): on nearly
/// degenerate rotor layouts the projector onto the earlier levels' null space built from it
/// moved their outputs by up to 1e-7, which left feasible wrenches realized only to about
/// 5e-5 after the later levels. Gram-Schmidt twice keeps the basis orthogonal to rounding
/// (Giraud, Langou, Rozloznik, "The loss of orthogonality in the Gram-Schmidt
/// orthogonalization process", Comput. Math. Appl. 50 (2005) 1069-1075) and its projector
/// keeps the earlier outputs to rounding.
struct RowBasis {
    q: SMatrix<f64, 6, MAX_ROTORS>,
    r: SMatrix<f64, 6, 6>,
    rank: usize,
}

impl RowBasis {
    fn new(a: &Rows, tol: f64) -> RowBasis {
        let mut q = SMatrix::<f64, 6, MAX_ROTORS>::zeros();
        let mut r = SMatrix::<f64, 6, 6>::zeros();
        let mut rank = 0;
        for i in 0..6 {
            let mut v = a.row(i).into_owned();
            if v.amax() == 0.0 {
                continue;
            }
            for _ in 0..2 {
                for j in 0..rank {
                    let c = q.row(j).dot(&v);
                    v -= q.row(j) * c;
                    r[(i, j)] += c;
                }
            }
            let norm = v.norm();
            if norm > tol && norm.is_finite() {
                q.set_row(rank, &(v / norm));
                r[(i, rank)] = norm;
                rank += 1;
            }
        }
        RowBasis { q, r, rank }
    }

    /// `diag(mask) - Q^T Q`: the orthogonal projector onto the free thrusts (`mask`) that
    /// leave every row unchanged (the rows are zero off the mask).
    fn null_space_projector(&self, mask: &Thrusts) -> SMatrix<f64, MAX_ROTORS, MAX_ROTORS> {
        let mut p = SMatrix::<f64, MAX_ROTORS, MAX_ROTORS>::from_diagonal(mask);
        for j in 0..self.rank {
            let v = self.q.row(j);
            p -= v.transpose() * v;
        }
        p
    }

    /// `z = (R^T R)^-1 x` on the `rank` basis coordinates (`R` has full column rank).
    fn gram_solve(&self, x: &SVector<f64, 6>) -> SVector<f64, 6> {
        let mut g = self.r.transpose() * self.r;
        for j in self.rank..6 {
            g[(j, j)] = 1.0;
        }
        let mut x = *x;
        for j in self.rank..6 {
            x[j] = 0.0;
        }
        nalgebra::Cholesky::new(g).map_or(SVector::zeros(), |c| c.solve(&x))
    }

    /// The least-norm least-squares solution `y` of `A y = b`: `y = Q^T z` with
    /// `R^T R z = R^T b`.
    fn least_norm_solution(&self, b: &Outputs) -> Thrusts {
        let z = self.gram_solve(&(self.r.transpose() * b));
        self.q.transpose() * z
    }

    /// The least-norm `nu` with `A^T nu = g` in the least-squares sense (`g` zero off the
    /// rows' support): `A^T = Q^T R^T`, so `R^T nu = Q g` and `nu = R (R^T R)^-1 Q g`.
    fn multipliers(&self, g: &Thrusts) -> Outputs {
        self.r * self.gram_solve(&(self.q * g))
    }
}

/// The singular values of a `6 x 12` matrix, largest first.
fn sorted_singular_values(a: &Rows) -> [f64; 6] {
    let mut s = [0.0; 6];
    if let Some(svd) = SVD::try_new(a.transpose(), false, false, f64::EPSILON, 0) {
        s.copy_from_slice(svd.singular_values.as_slice());
    }
    s.sort_by(|a, b| b.total_cmp(a));
    s
}

/// The pseudo-inverse of a `6 x m` wrench map (one `[force; torque]` column per rotor, at
/// most [`MAX_ROTORS`]; singular values below [`RANK_TOLERANCE`] times the largest dropped):
/// the least-squares, least-norm thrusts of a body wrench. Rows `m..` are zero.
///
/// # Panics
/// If the map has more than [`MAX_ROTORS`] columns.
pub fn wrench_map_pseudo_inverse(map: &[[f64; 6]]) -> SMatrix<f64, MAX_ROTORS, 6> {
    assert!(map.len() <= MAX_ROTORS, "{} rotors", map.len());
    let mut rows = Rows::zeros();
    for (k, col) in map.iter().enumerate() {
        for r in 0..6 {
            rows[(r, k)] = col[r];
        }
    }
    let tol = RANK_TOLERANCE * sorted_singular_values(&rows)[0];
    pseudo_inverse(&rows, tol)
}

/// The pseudo-inverse of `rows` (singular values below `tol` dropped).
fn pseudo_inverse(rows: &Rows, tol: f64) -> SMatrix<f64, MAX_ROTORS, 6> {
    let mut out = SMatrix::<f64, MAX_ROTORS, 6>::zeros();
    // rows^T = U S V^T, rows^+ = U S^+ V^T.
    let Some(svd) = SVD::try_new(rows.transpose(), true, true, f64::EPSILON, 0) else {
        return out;
    };
    let (u, v_t) = (
        svd.u.as_ref().expect("computed"),
        svd.v_t.as_ref().expect("computed"),
    );
    for (i, &s) in svd.singular_values.iter().enumerate() {
        if s > tol {
            out += u.column(i) * v_t.row(i) / s;
        }
    }
    out
}

/// The common direction of the force columns when every one is parallel to the first
/// (within `RANK_TOLERANCE`), the first's unit direction; `None` otherwise.
fn parallel_axis(map: &[[f64; 6]]) -> Option<Vector3<f64>> {
    let f = |k: usize| Vector3::new(map[k][0], map[k][1], map[k][2]);
    let axis = f(0).try_normalize(0.0)?;
    map.iter()
        .enumerate()
        .all(|(k, _)| {
            let fk = f(k);
            fk.cross(&axis).norm() <= RANK_TOLERANCE * fk.norm().max(1.0)
        })
        .then_some(axis)
}
