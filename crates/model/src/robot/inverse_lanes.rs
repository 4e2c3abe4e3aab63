//! Four robots' inverse dynamics evaluated together ([`RobotInverseX4`]): the computed
//! torque of the controllers of a lockstep group (four runs' controllers, each with its
//! nominal model), one Newton-Euler pass for the four.
//!
//! The pass is [`RobotModel::inverse_dynamics`]'s (Featherstone 2008, sec. 5.3: the base
//! accelerating at `nu_dot = J xi_ddot + J_dot xi_dot` plus the fictitious `-a_g`, the joints
//! at `q_ddot`, the forces mapped by `J^T`, plus `D q_dot`), written once more over a
//! [`Lane`] with every `nalgebra` operation of the one robot's pass written out entry by
//! entry in its order (`spatial::with`'s `*_plain` helpers): lane `l` performs exactly the
//! operations of `models[l]`'s own pass, in the same order, never fused; the results are
//! equal bit for bit (the tests check it on random trees).

use super::{RobotModel, State};
use crate::arith::Plain;
use crate::lanes::{F64x4, Lane};
use crate::robot::description::{JointKind, MAX_DOF, MAX_LINKS};
use crate::robot::dof::DofVector;
use crate::robot::lanes::{pack, pack3, pack33, StructureMismatch};
use crate::robot::spatial::{with, Force, Inertia, Motion, Transform};
use nalgebra::{Matrix3, Vector3};
use std::sync::Arc;

/// The per-model numbers the Newton-Euler pass reads, lane `l` model `l`'s.
#[derive(Debug, Clone)]
struct InverseConstants {
    /// The links' spatial inertias about their frames' origins, payload included.
    inertia: [Inertia<F64x4>; MAX_LINKS],
    /// `[O^T, -[a]x O^T, [a]x^2 O^T]` of each revolute joint.
    rot_terms: [[Matrix3<F64x4>; 3]; MAX_LINKS],
    /// Each joint's frame in its parent: rotation, its transpose, origin.
    origin_rot: [Matrix3<F64x4>; MAX_LINKS],
    origin_rot_t: [Matrix3<F64x4>; MAX_LINKS],
    origin_pos: [Vector3<F64x4>; MAX_LINKS],
    /// Each joint's axis (in its frame).
    axis: [Vector3<F64x4>; MAX_LINKS],
    /// Each joint's viscous damping.
    damping: [F64x4; MAX_LINKS],
    gravity: F64x4,
}

impl InverseConstants {
    fn new(models: [&RobotModel; 4]) -> InverseConstants {
        let inertia = std::array::from_fn(|i| {
            let k = models.map(|m| &m.inertia[i]);
            Inertia {
                mass: pack(|l| k[l].mass),
                h: pack3(k.map(|k| &k.h)),
                ibar: pack33(k.map(|k| &k.ibar)),
            }
        });
        InverseConstants {
            inertia,
            rot_terms: std::array::from_fn(|i| {
                std::array::from_fn(|t| pack33(models.map(|m| &m.rot_terms[i][t])))
            }),
            origin_rot: std::array::from_fn(|i| pack33(models.map(|m| &m.origin_rot[i]))),
            origin_rot_t: std::array::from_fn(|i| pack33(models.map(|m| &m.origin_rot_t[i]))),
            origin_pos: std::array::from_fn(|i| pack3(models.map(|m| &m.origin_pos[i]))),
            axis: std::array::from_fn(|i| pack3(models.map(|m| &m.axis[i]))),
            damping: std::array::from_fn(|i| pack(|l| models[l].damping[i])),
            gravity: pack(|l| models[l].gravity),
        }
    }
}

/// Four shared robot models of one tree (the same parents and joint kinds; their masses,
/// inertias, lengths and axes may differ) whose inverse dynamics evaluates four states
/// together ([`RobotInverseX4::inverse_dynamics`]): lane `l` is, bit for bit, what
/// `models[l]` gives alone. The models are held (none of them can change or go while it
/// lives) and [`RobotInverseX4::is_of`] tells whether four models are these very ones (by
/// address), so that a loop packs them again exactly when a lane's model changes.
///
/// **Choice:** on the copy built for AVX2 (`crate::dispatch`; plain arithmetic, as the one
/// robot's pass there) the four lanes run together in SIMD registers; on the portable copy
/// (no AVX2, or [`NO_SIMD_VAR`](crate::NO_SIMD_VAR) set) one after the other by each
/// model's own [`RobotModel::inverse_dynamics`]. The results are the same either way.
#[derive(Debug, Clone)]
pub struct RobotInverseX4 {
    models: [Arc<RobotModel>; 4],
    lanes: Box<InverseConstants>,
}

impl RobotInverseX4 {
    /// The four models side by side; [`StructureMismatch`] unless they have the same tree
    /// (numbers of joints, parents, joint kinds).
    pub fn new(models: [Arc<RobotModel>; 4]) -> Result<RobotInverseX4, StructureMismatch> {
        let m0 = &*models[0];
        let n = m0.n;
        let same = |m: &RobotModel| {
            m.n == n && m.parent[..=n] == m0.parent[..=n] && m.kind[..=n] == m0.kind[..=n]
        };
        if !models.iter().all(|m| same(m)) {
            return Err(StructureMismatch);
        }
        let lanes = Box::new(InverseConstants::new(models.each_ref().map(|m| &**m)));
        Ok(RobotInverseX4 { models, lanes })
    }

    /// Whether lane `l` of `models` is, for every `l`, this one's model `l` itself (the
    /// same allocation, not merely equal numbers).
    pub fn is_of(&self, models: [&RobotModel; 4]) -> bool {
        (0..4).all(|l| std::ptr::eq(&*self.models[l], models[l]))
    }

    /// The model of lane `l`.
    pub fn model(&self, l: usize) -> &RobotModel {
        &self.models[l]
    }

    /// [`RobotModel::inverse_dynamics`] of each lane: entry `l` is what `models[l]` gives
    /// for `(xi[l], xi_dot[l], xi_ddot[l])`, bit for bit.
    ///
    /// # Panics
    /// If a slice's length is not `6 + n` (as the one robot's call).
    pub fn inverse_dynamics(
        &self,
        xi: [&[f64]; 4],
        xi_dot: [&[f64]; 4],
        xi_ddot: [&[f64]; 4],
    ) -> [DofVector; 4] {
        for l in 0..4 {
            let m = &self.models[l];
            m.check(xi[l], "xi");
            m.check(xi_dot[l], "xi_dot");
            m.check(xi_ddot[l], "xi_ddot");
        }
        crate::dispatch::robot_inverse_x4(self, [xi, xi_dot, xi_ddot])
    }

    /// The lanes one after the other, each by its model's own pass.
    pub(crate) fn each(&self, [xi, xi_dot, xi_ddot]: [[&[f64]; 4]; 3]) -> [DofVector; 4] {
        std::array::from_fn(|l| self.models[l].inverse_by_links(xi[l], xi_dot[l], xi_ddot[l]))
    }

    /// The four lanes together (inputs checked), storage for exactly `n + 1` links.
    #[inline(always)]
    pub(crate) fn lanes(&self, args: [[&[f64]; 4]; 3]) -> [DofVector; 4] {
        macro_rules! by_links {
            ($($l:literal)*) => {
                match self.models[0].n + 1 {
                    $($l => self.lanes_of::<$l>(args),)*
                    _ => unreachable!("at most {} joints (validated)", MAX_LINKS - 1),
                }
            };
        }
        by_links!(1 2 3 4 5 6 7 8 9 10 11 12 13)
    }

    /// [`RobotInverseX4::lanes`] for `L = n + 1` links: the inputs in lanes, the pass of
    /// `RobotModel::inverse` over [`F64x4`], the lanes written out.
    #[inline(always)]
    fn lanes_of<const L: usize>(&self, [xi, xi_dot, xi_ddot]: [[&[f64]; 4]; 3]) -> [DofVector; 4] {
        let m0 = &*self.models[0];
        let d = m0.dof();
        let zero = F64x4([0.0; 4]);
        let (mut x, mut xd, mut xdd) = ([zero; MAX_DOF], [zero; MAX_DOF], [zero; MAX_DOF]);
        for i in 0..d {
            x[i] = F64x4([xi[0][i], xi[1][i], xi[2][i], xi[3][i]]);
            xd[i] = F64x4([xi_dot[0][i], xi_dot[1][i], xi_dot[2][i], xi_dot[3][i]]);
            xdd[i] = F64x4([xi_ddot[0][i], xi_ddot[1][i], xi_ddot[2][i], xi_ddot[3][i]]);
        }
        let u = inverse_pass::<F64x4, L>(m0, &*self.lanes, &x[..d], &xd[..d], &xdd[..d]);
        std::array::from_fn(|l| {
            let mut out = DofVector::zeros(d);
            for (o, v) in out.iter_mut().zip(&u[..d]) {
                *o = v.0[l];
            }
            out
        })
    }
}

/// `RobotModel::inverse`'s pass over the lanes `T` with the numbers `k` on `model`'s tree
/// (`n`, parents, joint kinds): the generalized force `U` in `xi`'s order (`6 + n` entries).
#[inline(always)]
fn inverse_pass<T: Lane + crate::Real, const L: usize>(
    model: &RobotModel,
    k: &impl LaneNumbers<T>,
    xi: &[T],
    xi_dot: &[T],
    xi_ddot: &[T],
) -> [T; MAX_DOF] {
    let n = model.n;
    let mut s = super::base_state::<Plain, T, L>(xi);
    for i in 1..(n + 1).min(L) {
        s.xf[i] = joint_transform(model, k, i, xi[5 + i]);
    }
    let (v0, jdot) = model.base_motion(&s, xi_dot);
    // `gravity_motion`: `R^T (0, 0, g)`.
    let z = T::zero();
    let g_lin = with::tr_mul_plain(&s.r, &Vector3::new(z, z, k.gravity()));
    let qa = with::mul_plain(&s.q, &Vector3::new(xi_ddot[3], xi_ddot[4], xi_ddot[5]));
    let ra = with::tr_mul_plain(&s.r, &Vector3::new(xi_ddot[0], xi_ddot[1], xi_ddot[2]));
    let a0 = Motion {
        ang: with::add3(&qa, &jdot.ang),
        lin: with::add3(&with::add3(&ra, &jdot.lin), &g_lin),
    };
    let mut out = [z; MAX_DOF];
    rnea::<T, L>(
        model,
        k,
        &s,
        (&v0, &a0),
        &xi_dot[6..],
        &xi_ddot[6..],
        &mut out,
    );
    // `to_xi_forces`: `[R f; Q^T n; tau]`, then the damping.
    let mut u = [z; MAX_DOF];
    let lin = with::mul_plain(&s.r, &Vector3::new(out[3], out[4], out[5]));
    let ang = with::tr_mul_plain(&s.q, &Vector3::new(out[0], out[1], out[2]));
    u[..3].copy_from_slice(&[lin.x, lin.y, lin.z]);
    u[3..6].copy_from_slice(&[ang.x, ang.y, ang.z]);
    u[6..6 + n].copy_from_slice(&out[6..6 + n]);
    for i in 1..=n {
        u[5 + i] += k.damping(i) * xi_dot[5 + i];
    }
    u
}

/// The lanes' numbers of [`InverseConstants`] by the number type (the pass is written once
/// over `T`; the tests run it over `f64` too, with lane 0's numbers).
pub(crate) trait LaneNumbers<T: Lane> {
    fn inertia(&self, i: usize) -> Inertia<T>;
    fn rot_terms(&self, i: usize) -> [Matrix3<T>; 3];
    fn origin_rot(&self, i: usize) -> Matrix3<T>;
    fn origin_rot_t(&self, i: usize) -> Matrix3<T>;
    fn origin_pos(&self, i: usize) -> Vector3<T>;
    fn axis(&self, i: usize) -> Vector3<T>;
    fn damping(&self, i: usize) -> T;
    fn gravity(&self) -> T;
}

impl LaneNumbers<F64x4> for InverseConstants {
    #[inline(always)]
    fn inertia(&self, i: usize) -> Inertia<F64x4> {
        self.inertia[i]
    }
    #[inline(always)]
    fn rot_terms(&self, i: usize) -> [Matrix3<F64x4>; 3] {
        self.rot_terms[i]
    }
    #[inline(always)]
    fn origin_rot(&self, i: usize) -> Matrix3<F64x4> {
        self.origin_rot[i]
    }
    #[inline(always)]
    fn origin_rot_t(&self, i: usize) -> Matrix3<F64x4> {
        self.origin_rot_t[i]
    }
    #[inline(always)]
    fn origin_pos(&self, i: usize) -> Vector3<F64x4> {
        self.origin_pos[i]
    }
    #[inline(always)]
    fn axis(&self, i: usize) -> Vector3<F64x4> {
        self.axis[i]
    }
    #[inline(always)]
    fn damping(&self, i: usize) -> F64x4 {
        self.damping[i]
    }
    #[inline(always)]
    fn gravity(&self) -> F64x4 {
        self.gravity
    }
}

/// `RobotModel::joint_transform` of link `i` at `qi` (plain arithmetic).
#[inline(always)]
fn joint_transform<T: Lane, K: LaneNumbers<T>>(
    model: &RobotModel,
    k: &K,
    i: usize,
    qi: T,
) -> Transform<T> {
    match model.kind[i] {
        JointKind::Revolute => {
            let (sq, cq) = crate::trig::sin_cos_with::<Plain, T>(qi);
            Transform {
                rot: rodrigues(&k.rot_terms(i), sq, cq),
                pos: k.origin_pos(i),
            }
        }
        JointKind::Prismatic => {
            let along = with::mul_plain(&k.origin_rot(i), &with::scale3(&k.axis(i), qi));
            Transform {
                rot: k.origin_rot_t(i),
                pos: with::add3(&k.origin_pos(i), &along),
            }
        }
    }
}

/// `E = P0 + sin q P1 + (1 - cos q) P2` of a revolute joint, entry by entry
/// `P2 (1 - c) + (P1 s + P0)` as `RobotModel::joint_transform` (plain arithmetic).
#[inline(always)]
fn rodrigues<T: Lane>([p0, p1, p2]: &[Matrix3<T>; 3], sq: T, cq: T) -> Matrix3<T> {
    let omc = T::one() - cq;
    let e = |r: usize, c: usize| p2[(r, c)] * omc + (p1[(r, c)] * sq + p0[(r, c)]);
    with::mat3([
        [e(0, 0), e(1, 0), e(2, 0)],
        [e(0, 1), e(1, 1), e(2, 1)],
        [e(0, 2), e(1, 2), e(2, 2)],
    ])
}

/// `S_i` of link `i`'s joint as a motion at `rate` (`RobotModel::subspace`: the other part
/// zeros).
#[inline(always)]
fn subspace<T: Lane, K: LaneNumbers<T>>(model: &RobotModel, k: &K, i: usize, rate: T) -> Motion<T> {
    let a = with::scale3(&k.axis(i), rate);
    match model.kind[i] {
        JointKind::Revolute => Motion {
            ang: a,
            lin: with::zero3(),
        },
        JointKind::Prismatic => Motion {
            ang: with::zero3(),
            lin: a,
        },
    }
}

/// `X m`: `(E w, E (v - r x w))`.
#[inline(always)]
fn apply_motion<T: Lane>(x: &Transform<T>, m: &Motion<T>) -> Motion<T> {
    let rw = with::cross_plain(&x.pos, &m.ang);
    Motion {
        ang: with::mul_plain(&x.rot, &m.ang),
        lin: with::mul_plain(&x.rot, &with::sub3(&m.lin, &rw)),
    }
}

/// `X^T f`: `(E^T n + r x E^T f, E^T f)`.
#[inline(always)]
fn inv_apply_force<T: Lane>(x: &Transform<T>, f: &Force<T>) -> Force<T> {
    let lin = with::tr_mul_plain(&x.rot, &f.lin);
    Force {
        ang: with::add3(
            &with::tr_mul_plain(&x.rot, &f.ang),
            &with::cross_plain(&x.pos, &lin),
        ),
        lin,
    }
}

/// `I m` (`Inertia::mul_motion`): `(Ibar w + h x v, v m - h x w)`.
#[inline(always)]
fn inertia_mul<T: Lane>(i: &Inertia<T>, m: &Motion<T>) -> Force<T> {
    Force {
        ang: with::add3(
            &with::mul_plain(&i.ibar, &m.ang),
            &with::cross_plain(&i.h, &m.lin),
        ),
        lin: with::sub3(
            &with::scale3(&m.lin, i.mass),
            &with::cross_plain(&i.h, &m.ang),
        ),
    }
}

/// `s x m` (`Motion::cross_motion`).
#[inline(always)]
fn cross_motion<T: Lane>(s: &Motion<T>, m: &Motion<T>) -> Motion<T> {
    Motion {
        ang: with::cross_plain(&s.ang, &m.ang),
        lin: with::add3(
            &with::cross_plain(&s.ang, &m.lin),
            &with::cross_plain(&s.lin, &m.ang),
        ),
    }
}

/// `s x* f` (`Motion::cross_force`).
#[inline(always)]
fn cross_force<T: Lane>(s: &Motion<T>, f: &Force<T>) -> Force<T> {
    Force {
        ang: with::add3(
            &with::cross_plain(&s.ang, &f.ang),
            &with::cross_plain(&s.lin, &f.lin),
        ),
        lin: with::cross_plain(&s.ang, &f.lin),
    }
}

/// `a + b` for forces.
#[inline(always)]
fn force_add<T: Lane>(a: &Force<T>, b: &Force<T>) -> Force<T> {
    Force {
        ang: with::add3(&a.ang, &b.ang),
        lin: with::add3(&a.lin, &b.lin),
    }
}

/// `a . b` as `nalgebra`'s `dot`: `(a_0 b_0 + a_1 b_1) + a_2 b_2`.
#[inline(always)]
fn dot_plain<T: Lane>(a: &Vector3<T>, b: &Vector3<T>) -> T {
    a.x * b.x + a.y * b.y + a.z * b.z
}

/// `RobotModel::rnea` with joint accelerations (over the lanes `T`): the generalized forces
/// in `nu`'s order `[n_B, f_B, tau]`, into `out`.
#[inline(always)]
fn rnea<T: Lane, const L: usize>(
    model: &RobotModel,
    k: &impl LaneNumbers<T>,
    s: &State<L, T>,
    (v0, a0): (&Motion<T>, &Motion<T>),
    qd: &[T],
    qdd: &[T],
    out: &mut [T; MAX_DOF],
) {
    let n = model.n;
    let mut v = [with::zero_motion::<T>(); L];
    let mut a = [with::zero_motion::<T>(); L];
    let mut f = [with::zero_force::<T>(); L];
    v[0] = *v0;
    a[0] = *a0;
    let i0 = k.inertia(0);
    f[0] = force_add(
        &inertia_mul(&i0, a0),
        &cross_force(v0, &inertia_mul(&i0, v0)),
    );
    for i in 1..=n {
        let p = model.parent[i];
        let vj = subspace(model, k, i, qd[i - 1]);
        v[i] = with::motion_add(&apply_motion(&s.xf[i], &v[p]), &vj);
        let ai = with::motion_add(&apply_motion(&s.xf[i], &a[p]), &cross_motion(&v[i], &vj));
        a[i] = with::motion_add(&ai, &subspace(model, k, i, qdd[i - 1]));
        let ii = k.inertia(i);
        f[i] = force_add(
            &inertia_mul(&ii, &a[i]),
            &cross_force(&v[i], &inertia_mul(&ii, &v[i])),
        );
    }
    for i in (1..=n).rev() {
        let ax = k.axis(i);
        out[5 + i] = match model.kind[i] {
            JointKind::Revolute => dot_plain(&ax, &f[i].ang),
            JointKind::Prismatic => dot_plain(&ax, &f[i].lin),
        };
        let fp = inv_apply_force(&s.xf[i], &f[i]);
        let p = model.parent[i];
        f[p] = force_add(&f[p], &fp);
    }
    let f0 = &f[0];
    out[..3].copy_from_slice(&[f0.ang.x, f0.ang.y, f0.ang.z]);
    out[3..6].copy_from_slice(&[f0.lin.x, f0.lin.y, f0.lin.z]);
}

/// Lane 0's numbers as one robot's (the pass over `f64`, for the tests).
#[cfg(test)]
impl LaneNumbers<f64> for RobotModel {
    fn inertia(&self, i: usize) -> Inertia {
        self.inertia[i]
    }
    fn rot_terms(&self, i: usize) -> [Matrix3<f64>; 3] {
        self.rot_terms[i]
    }
    fn origin_rot(&self, i: usize) -> Matrix3<f64> {
        self.origin_rot[i]
    }
    fn origin_rot_t(&self, i: usize) -> Matrix3<f64> {
        self.origin_rot_t[i]
    }
    fn origin_pos(&self, i: usize) -> Vector3<f64> {
        self.origin_pos[i]
    }
    fn axis(&self, i: usize) -> Vector3<f64> {
        self.axis[i]
    }
    fn damping(&self, i: usize) -> f64 {
        self.damping[i]
    }
    fn gravity(&self) -> f64 {
        self.gravity
    }
}

/// The integration tests' robots (as `super::super::lanes`' tests load them).
#[cfg(test)]
#[allow(clippy::duplicate_mod)]
#[path = "../../tests/common/mod.rs"]
mod test_robots;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::RobotDescription;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Four models of a tree: link masses scaled per lane and a payload per lane.
    fn four_models(d: &RobotDescription) -> [Arc<RobotModel>; 4] {
        std::array::from_fn(|l| {
            let mut dl = d.clone();
            for (i, link) in dl.links.iter_mut().enumerate() {
                link.mass *= 1.0 + 0.1 * l as f64 + 0.01 * i as f64;
            }
            Arc::new(
                RobotModel::new(&dl)
                    .expect("valid")
                    .with_payload(0.02 * l as f64),
            )
        })
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// Random states, rates and accelerations of `d` entries per lane (some entries zero,
    /// some negative zero, for the signs of the sums).
    fn cases(rng: &mut ChaCha8Rng, d: usize) -> [[Vec<f64>; 4]; 3] {
        let mut v = |s: f64| -> Vec<f64> {
            (0..d)
                .map(|_| match rng.random_range(0..10) {
                    0 => 0.0,
                    1 => -0.0,
                    _ => s * rng.random_range(-1.0..1.0),
                })
                .collect()
        };
        let xi = std::array::from_fn(|_| v(2.0));
        let xd = std::array::from_fn(|_| v(3.0));
        let xdd = std::array::from_fn(|_| v(5.0));
        [xi, xd, xdd]
    }

    fn check(x4: &RobotInverseX4, c: &[[Vec<f64>; 4]; 3], what: &str) {
        let args = c.each_ref().map(|v| v.each_ref().map(|v| &v[..]));
        let lanes = x4.lanes(args);
        let each = x4.each(args);
        let api = x4.inverse_dynamics(args[0], args[1], args[2]);
        for l in 0..4 {
            let m = x4.model(l);
            let alone = m.inverse_dynamics(args[0][l], args[1][l], args[2][l]);
            assert_eq!(bits(&lanes[l]), bits(&alone), "{what}: lanes, lane {l}");
            assert_eq!(bits(&each[l]), bits(&alone), "{what}: one by one, lane {l}");
            assert_eq!(bits(&api[l]), bits(&alone), "{what}: dispatched, lane {l}");
            assert_eq!(lanes[l].len(), m.dof());
        }
    }

    #[test]
    fn lanes_equal_their_models_bit_for_bit_on_random_trees() {
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        for seed in 0..40u64 {
            let n = (seed % 13) as usize;
            // General trees (rotated joint frames, prismatic joints) and axes-only ones.
            let d = if seed % 3 == 0 {
                test_robots::random_axes_robot(seed, n, 1 + (seed % 12) as usize, seed % 2 == 0)
            } else {
                test_robots::random_robot(seed, n, 1 + (seed % 12) as usize, seed % 2 == 0)
            };
            let x4 = RobotInverseX4::new(four_models(&d)).expect("one tree");
            for k in 0..3 {
                let c = cases(&mut rng, 6 + n);
                check(&x4, &c, &format!("seed {seed}, {n} joints, case {k}"));
            }
        }
        let x4 = RobotInverseX4::new(four_models(&test_robots::hextilt_arm5_axes())).expect("one");
        for k in 0..8 {
            let mut c = cases(&mut rng, x4.model(0).dof());
            if k == 3 {
                // Non-finite entries and an angle past the inline sine's range.
                c[0][1][4] = f64::NAN;
                c[1][2][8] = f64::INFINITY;
                c[0][3][7] = 1.0e5;
            }
            check(&x4, &c, &format!("hextilt-arm5, case {k}"));
        }
    }

    #[test]
    fn the_pass_over_f64_is_the_one_robots_pass() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for seed in 0..12u64 {
            let d = test_robots::random_robot(seed, (seed % 7) as usize, 4, true);
            let m = RobotModel::new(&d).expect("valid");
            let c = cases(&mut rng, m.dof());
            let u = macro_links(&m, &c[0][0], &c[1][0], &c[2][0]);
            let alone = m.inverse_by_links(&c[0][0], &c[1][0], &c[2][0]);
            assert_eq!(bits(&u[..m.dof()]), bits(&alone), "seed {seed}");
        }
    }

    fn macro_links(m: &RobotModel, xi: &[f64], xd: &[f64], xdd: &[f64]) -> [f64; MAX_DOF] {
        inverse_pass::<f64, MAX_LINKS>(m, m, xi, xd, xdd)
    }

    #[test]
    fn models_of_two_trees_are_refused_and_shared_lanes_know_their_models() {
        let d = test_robots::random_robot(3, 4, 4, true);
        let models = four_models(&d);
        let x4 = RobotInverseX4::new(models.clone()).expect("one tree");
        assert!(x4.is_of(models.each_ref().map(|m| &**m)));
        let copies = models.each_ref().map(|m| (**m).clone());
        assert!(!x4.is_of(copies.each_ref()));
        let other = Arc::new(RobotModel::new(&test_robots::random_robot(4, 5, 4, true)).unwrap());
        let mixed = [
            models[0].clone(),
            other,
            models[2].clone(),
            models[3].clone(),
        ];
        assert_eq!(RobotInverseX4::new(mixed).err(), Some(StructureMismatch));
    }
}
