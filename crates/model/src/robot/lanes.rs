//! Four robots of one structure evaluated together ([`RobotModelX4`]), for the loops that
//! fly several runs in lockstep (campaign groups, vector environments).

use super::description::{MAX_DOF, MAX_JOINTS, MAX_LINKS};
use super::model::{any_nonzero, base_state, AxesStructure, Constants, RobotModel, Wrench};
use super::spatial::{with, ArticulatedInertia, Inertia};
use crate::arith::Arith;
use crate::lanes::F64x4;
use crate::robot::model::Applied;
use crate::SingularMassMatrix;
use nalgebra::{Matrix3, Vector3};
use std::borrow::Cow;
use std::sync::Arc;

/// Four robot models of one structure (the same tree, joints, joint axes and rotors; their
/// masses, inertias and lengths may differ), whose forward dynamics evaluates four states
/// together: lane `l` is, bit for bit, what `models[l]` gives alone.
///
/// **Choice:** robots on the forward dynamics' path for coordinate axes
/// ([`RobotModel::on_axes_path`]: every shipped robot file) whose four models branch alike
/// there (the same joint axes, offsets along the same axes, the same links' inertias
/// diagonal) evaluate the four lanes together in SIMD registers on the copy built for AVX2
/// and FMA (`crate::dispatch`): the same source as the one robot's evaluation (generic over
/// `crate::lanes::Lane`), each lane its model's operations in their order. Other robots,
/// models that branch differently, and the portable copy (no AVX2 and FMA, or
/// [`NO_SIMD_VAR`](crate::NO_SIMD_VAR) set) evaluate the lanes one after the other with each
/// model's own forward dynamics; the results are the same either way. Decided once, in
/// [`RobotModelX4::new`].
///
/// **Choice:** the packed numbers are owned by the value [`RobotModelX4::new`] gives, or
/// borrowed from a [`SharedRobotModelX4`] ([`SharedRobotModelX4::view`]): a loop that
/// evaluates the same four models over many segments packs them once.
#[derive(Debug, Clone)]
pub struct RobotModelX4<'a> {
    models: [&'a RobotModel; 4],
    /// The four models' numbers in lanes, when they run the path for coordinate axes with
    /// one structure.
    lanes: Option<Cow<'a, LaneConstants>>,
}

/// [`RobotModelX4`] of four shared models, built once and viewed as often as needed
/// ([`SharedRobotModelX4::view`]): the models are held (so none of them can change or go
/// while it lives) and [`SharedRobotModelX4::is_of`] tells whether four models are these
/// very ones (by address: the same allocations), so that a loop rebuilds it exactly when a
/// lane's model changes.
#[derive(Debug, Clone)]
pub struct SharedRobotModelX4 {
    models: [Arc<RobotModel>; 4],
    lanes: Option<LaneConstants>,
}

impl SharedRobotModelX4 {
    /// [`RobotModelX4::new`] of the four models, kept with them.
    pub fn new(models: [Arc<RobotModel>; 4]) -> Result<SharedRobotModelX4, StructureMismatch> {
        let lanes = RobotModelX4::new(models.each_ref().map(|m| &**m))?
            .lanes
            .map(Cow::into_owned);
        Ok(SharedRobotModelX4 { models, lanes })
    }

    /// Whether lane `l` of `models` is, for every `l`, this one's model `l` itself (the
    /// same allocation, not merely equal numbers).
    pub fn is_of(&self, models: [&RobotModel; 4]) -> bool {
        (0..4).all(|l| std::ptr::eq(&*self.models[l], models[l]))
    }

    /// The four models side by side, the packed numbers borrowed (nothing packed again).
    pub fn view(&self) -> RobotModelX4<'_> {
        RobotModelX4 {
            models: self.models.each_ref().map(|m| &**m),
            lanes: self.lanes.as_ref().map(Cow::Borrowed),
        }
    }
}

/// Four models that do not share one structure ([`RobotModelX4::new`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the four robot models do not share one structure (joints, axes, rotors)")]
pub struct StructureMismatch;

/// The per-model numbers of the path for coordinate axes, lane `l` model `l`'s, packed once
/// ([`RobotModelX4::new`]).
#[derive(Debug, Clone, Copy)]
struct LaneConstants {
    inertia: [Inertia<F64x4>; MAX_LINKS],
    articulated_base: ArticulatedInertia<F64x4>,
    damping: [F64x4; MAX_LINKS],
    origin_pos: [Vector3<F64x4>; MAX_LINKS],
    along: [F64x4; MAX_LINKS],
    gravity: F64x4,
}

impl Constants<F64x4> for LaneConstants {
    #[inline(always)]
    fn inertia(&self, i: usize) -> &Inertia<F64x4> {
        &self.inertia[i]
    }
    #[inline(always)]
    fn articulated_base(&self) -> &ArticulatedInertia<F64x4> {
        &self.articulated_base
    }
    #[inline(always)]
    fn damping(&self, i: usize) -> F64x4 {
        self.damping[i]
    }
    #[inline(always)]
    fn origin_pos(&self, i: usize) -> &Vector3<F64x4> {
        &self.origin_pos[i]
    }
    #[inline(always)]
    fn along(&self, i: usize, _d: f64) -> F64x4 {
        self.along[i]
    }
    #[inline(always)]
    fn gravity(&self) -> F64x4 {
        self.gravity
    }
}

/// Four numbers in lanes, lane `l` `f(l)`.
pub(super) fn pack(f: impl Fn(usize) -> f64) -> F64x4 {
    F64x4([f(0), f(1), f(2), f(3)])
}

/// Four vectors in lanes.
pub(super) fn pack3(v: [&Vector3<f64>; 4]) -> Vector3<F64x4> {
    Vector3::from_fn(|r, _| pack(|l| v[l][r]))
}

/// Four matrices in lanes.
pub(super) fn pack33(m: [&Matrix3<f64>; 4]) -> Matrix3<F64x4> {
    Matrix3::from_fn(|r, c| pack(|l| m[l][(r, c)]))
}

impl LaneConstants {
    /// The numbers of four models of one structure on the path for coordinate axes.
    fn new(models: [&RobotModel; 4]) -> LaneConstants {
        let link = |i: usize| models.map(|m| m.axes_link(i));
        let inertia = std::array::from_fn(|i| {
            let k = link(i);
            Inertia {
                mass: pack(|l| k[l].0.mass),
                h: pack3(k.map(|k| &k.0.h)),
                ibar: pack33(k.map(|k| &k.0.ibar)),
            }
        });
        LaneConstants {
            inertia,
            articulated_base: with::articulated(&inertia[0]),
            damping: std::array::from_fn(|i| pack(|l| link(i)[l].1)),
            origin_pos: std::array::from_fn(|i| pack3(link(i).map(|k| k.2))),
            along: std::array::from_fn(|i| pack(|l| link(i)[l].3)),
            gravity: pack(|l| models[l].gravity()),
        }
    }
}

impl<'a> RobotModelX4<'a> {
    /// The four models side by side; [`StructureMismatch`] unless they have the same
    /// numbers of joints and rotors. Whether the lanes are evaluated together is decided
    /// here ([`RobotModelX4::in_lanes`]).
    pub fn new(models: [&'a RobotModel; 4]) -> Result<RobotModelX4<'a>, StructureMismatch> {
        let n = models[0].n_joints();
        let m = models[0].n_rotors();
        if models
            .iter()
            .any(|r| r.n_joints() != n || r.n_rotors() != m)
        {
            return Err(StructureMismatch);
        }
        let structure: AxesStructure = models[0].axes_structure();
        let together = models
            .iter()
            .all(|r| r.on_axes_path() && r.axes_structure() == structure);
        let lanes = together.then(|| Cow::Owned(LaneConstants::new(models)));
        Ok(RobotModelX4 { models, lanes })
    }

    /// The model of lane `l`.
    pub fn model(&self, l: usize) -> &'a RobotModel {
        self.models[l]
    }

    /// Whether the four lanes are evaluated together, in SIMD lanes on the copy built for
    /// AVX2 and FMA (else one after the other; the results are the same).
    pub fn in_lanes(&self) -> bool {
        self.lanes.is_some()
    }

    /// The applied forces of four lanes (lane `l` a body wrench `wrench[l]`, joint torques
    /// `tau[l]` and external generalized forces `external[l]`, as for
    /// [`RobotModel::forward_dynamics_wrench_into`]) packed for
    /// [`RobotModelX4::forward_dynamics_packed_into`]: built once for as long as they hold
    /// (a segment of held inputs), not at each evaluation.
    ///
    /// # Panics
    /// If a length is not the robot's (as the scalar call).
    pub fn applied<'s>(
        &self,
        wrench: [&'s Wrench; 4],
        tau: [&'s [f64]; 4],
        external: [&'s [f64]; 4],
    ) -> AppliedX4<'s> {
        let (n, d) = (self.models[0].n_joints(), self.models[0].dof());
        let mut rhs = [F64x4([0.0; 4]); MAX_DOF];
        let mut on = [false; 4];
        for l in 0..4 {
            let (w, tau, ext) = (wrench[l], tau[l], external[l]);
            assert!(tau.len() == n, "tau: length {} != n = {n}", tau.len());
            assert!(
                ext.len() == d,
                "external: length {} != 6 + n = {d}",
                ext.len()
            );
            // With external forces, the lane's applied forces are taken through its state at
            // each evaluation; else they are the wrench and the joint torques as they are
            // (what `applied_in_nu` copies).
            on[l] = any_nonzero(ext);
            for k in 0..3 {
                rhs[k].0[l] = w.torque[k];
                rhs[3 + k].0[l] = w.force[k];
            }
            for (j, t) in tau.iter().enumerate() {
                rhs[6 + j].0[l] = *t;
            }
        }
        AppliedX4 {
            wrench,
            tau,
            external,
            rhs,
            external_on: on,
        }
    }

    /// The forward dynamics of the four lanes, their numbers entry by entry (`xi[i].0[l]`
    /// entry `i` of lane `l`, `d = 6 + n` entries each; the layout of the lockstep loops'
    /// states): `out[i].0[l]` is what `models[l]` writes in entry `i` for
    /// `(xi[..].0[l], xi_dot[..].0[l])` under `applied`'s lane `l`
    /// ([`RobotModel::forward_dynamics_wrench_into`]), bit for bit; the result per lane. On
    /// an error a lane's entries of `out` are unspecified.
    ///
    /// **Choice:** the states stay entry by entry across the lanes in the loops that fly
    /// four runs together, so that an evaluation in lanes reads and writes them as they are
    /// (no transposition of four states and accelerations per evaluation), and the applied
    /// forces are packed once per segment ([`RobotModelX4::applied`]).
    ///
    /// # Panics
    /// If a length is not `d`, or `applied` was packed for robots of another `d`.
    pub fn forward_dynamics_packed_into(
        &self,
        xi: &[F64x4],
        xi_dot: &[F64x4],
        applied: &AppliedX4,
        out: &mut [F64x4],
    ) -> [Result<(), SingularMassMatrix>; 4] {
        let d = self.models[0].dof();
        for (v, what) in [
            (xi.len(), "xi"),
            (xi_dot.len(), "xi_dot"),
            (out.len(), "out"),
        ] {
            assert!(v == d, "{what}: length {v} != 6 + n = {d}");
        }
        // Its external forces' length is the `6 + n` of the robots it was packed for.
        let packed = applied.external[0].len();
        assert!(
            packed == d,
            "applied: packed for 6 + n = {packed} coordinates, not {d}"
        );
        if self.lanes.is_some() {
            return crate::dispatch::robot_forward_x4(self, xi, xi_dot, applied, out);
        }
        self.each(xi, xi_dot, applied, out)
    }

    /// [`RobotModel::forward_dynamics_wrench_into`] of each lane: `out[l]` is what
    /// `models[l]` writes for `(xi[l], xi_dot[l], wrench[l], tau[l], external[l])`, bit for
    /// bit; the result per lane. On an error a lane's `out` is unspecified. (The lanes'
    /// numbers entry by entry, [`RobotModelX4::forward_dynamics_packed_into`], then the
    /// accelerations lane by lane.)
    ///
    /// # Panics
    /// If a length is not the robot's (as the scalar call).
    #[allow(clippy::too_many_arguments)]
    pub fn forward_dynamics_wrench_into(
        &self,
        xi: [&[f64]; 4],
        xi_dot: [&[f64]; 4],
        wrench: [&Wrench; 4],
        tau: [&[f64]; 4],
        external: [&[f64]; 4],
        mut out: [&mut [f64]; 4],
    ) -> [Result<(), SingularMassMatrix>; 4] {
        for (l, o) in out.iter().enumerate() {
            self.models[l].check_wrench_into(xi[l], xi_dot[l], tau[l], external[l], o);
        }
        let d = self.models[0].dof();
        let zero = F64x4([0.0; 4]);
        let (mut x, mut xd, mut acc) = ([zero; MAX_DOF], [zero; MAX_DOF], [zero; MAX_DOF]);
        for i in 0..d {
            for l in 0..4 {
                (x[i].0[l], xd[i].0[l]) = (xi[l][i], xi_dot[l][i]);
            }
        }
        let applied = self.applied(wrench, tau, external);
        let res = self.forward_dynamics_packed_into(&x[..d], &xd[..d], &applied, &mut acc[..d]);
        for (l, o) in out.iter_mut().enumerate() {
            for (o, a) in o.iter_mut().zip(&acc[..d]) {
                *o = a.0[l];
            }
        }
        res
    }

    /// The lanes one after the other, each by its model's own forward dynamics (the
    /// numbers of [`RobotModelX4::forward_dynamics_packed_into`], lengths checked).
    pub(crate) fn each(
        &self,
        xi: &[F64x4],
        xi_dot: &[F64x4],
        a: &AppliedX4,
        out: &mut [F64x4],
    ) -> [Result<(), SingularMassMatrix>; 4] {
        let d = self.models[0].dof();
        let mut res = [Ok(()); 4];
        for (l, r) in res.iter_mut().enumerate() {
            let (mut x, mut xd, mut o) = ([0.0; MAX_DOF], [0.0; MAX_DOF], [0.0; MAX_DOF]);
            for i in 0..d {
                (x[i], xd[i]) = (xi[i].0[l], xi_dot[i].0[l]);
            }
            *r = self.models[l].forward_dynamics_wrench_into(
                &x[..d],
                &xd[..d],
                a.wrench[l],
                a.tau[l],
                a.external[l],
                &mut o[..d],
            );
            for (out, o) in out[..d].iter_mut().zip(&o[..d]) {
                out.0[l] = *o;
            }
        }
        res
    }

    /// The four lanes together over the arithmetic `A` (inputs checked), or one after the
    /// other ([`RobotModelX4::each`]) unless the models run in lanes
    /// ([`RobotModelX4::in_lanes`]).
    #[inline(always)]
    pub(crate) fn forward_lanes<A: Arith>(
        &self,
        xi: &[F64x4],
        xi_dot: &[F64x4],
        applied: &AppliedX4,
        out: &mut [F64x4],
    ) -> [Result<(), SingularMassMatrix>; 4] {
        let Some(k) = self.lanes.as_ref() else {
            return self.each(xi, xi_dot, applied, out);
        };
        macro_rules! by_links {
            ($($l:literal)*) => {
                match self.models[0].n_joints() + 1 {
                    $($l => self.lanes_of::<A, $l, { $l + 5 }>(k, xi, xi_dot, applied, out),)*
                    _ => unreachable!("at most {MAX_JOINTS} joints (validated)"),
                }
            };
        }
        by_links!(1 2 3 4 5 6 7 8 9 10 11 12 13)
    }

    /// [`RobotModelX4::forward_lanes`] for `L = n + 1` links and `D = L + 5` coordinates:
    /// the articulated-body passes in lanes (`RobotModel::aba_axes_with`) on the states as
    /// they are, the applied forces as packed (lanes with external forces by their models,
    /// through their states, as their own evaluations compute them, in an array of `D`
    /// entries, not `MAX_DOF`: no `memset`), the accelerations written straight into `out`.
    /// **Choice:** nothing copied in or out: copies of the states into arrays of their own
    /// were three calls to `memcpy` per evaluation (about 11 M instructions per robot
    /// campaign case).
    #[inline(always)]
    fn lanes_of<A: Arith, const L: usize, const D: usize>(
        &self,
        k: &LaneConstants,
        xi: &[F64x4],
        xi_dot: &[F64x4],
        applied: &AppliedX4,
        out: &mut [F64x4],
    ) -> [Result<(), SingularMassMatrix>; 4] {
        debug_assert_eq!(D, L + 5);
        // Cut to their lengths once (checked by the caller): no bounds check per entry.
        let (xi, xi_dot, out) = (&xi[..D], &xi_dot[..D], &mut out[..D]);
        let s = base_state::<A, F64x4, 1>(xi);
        // The packed forces as they are, or a copy with the lanes' external forces taken in.
        let own: [F64x4; D];
        let rhs: &[F64x4] = if applied.external_on.contains(&true) {
            let mut with = [F64x4([0.0; 4]); D];
            with.copy_from_slice(&applied.rhs[..D]);
            for l in 0..4 {
                if applied.external_on[l] {
                    // External forces: through the lane's state, as its own evaluation.
                    let mut r = [0.0; MAX_DOF];
                    let (w, tau, ext) = (applied.wrench[l], applied.tau[l], applied.external[l]);
                    let a = Applied::Wrench(w, tau, ext);
                    self.models[l].applied_in_nu(&s.lane(l), &a, &mut r);
                    for i in 0..D {
                        with[i].0[l] = r[i];
                    }
                }
            }
            own = with;
            &own
        } else {
            &applied.rhs[..D]
        };
        let ok =
            self.models[0].aba_axes_with::<A, F64x4, LaneConstants, L>(k, &s, xi, xi_dot, rhs, out);
        // **Choice:** the lanes' mask through memory (`black_box`, no change of value): with
        // its four lanes stored together LLVM computes them together, one vector `and` per
        // pivot and finiteness test; read lane by lane straight away, it vectorized each
        // lane's chain of tests (17 for the hextilt-arm5) on its own, across the tests, with
        // shuffles. Measured with callgrind (`examples/robot_lanes.rs`): 1,676 -> 1,631
        // instructions per robot.
        let ok = std::hint::black_box(ok);
        ok.map(|m| {
            if m == 0 {
                Err(SingularMassMatrix)
            } else {
                Ok(())
            }
        })
    }
}

/// The applied forces of four lanes, packed once for the evaluations they hold for
/// ([`RobotModelX4::applied`]).
#[derive(Debug, Clone)]
pub struct AppliedX4<'s> {
    wrench: [&'s Wrench; 4],
    tau: [&'s [f64]; 4],
    external: [&'s [f64]; 4],
    /// Entry by entry across the lanes, the generalized forces (in the body-rate
    /// coordinates) of the lanes without external forces: the wrench's torque and force,
    /// then the joint torques, then zeros.
    rhs: [F64x4; MAX_DOF],
    /// Per lane, whether it has external forces (its applied forces then depend on the
    /// state: taken at each evaluation).
    external_on: [bool; 4],
}

/// The integration tests' robots (random trees, the hexarotor with a five-joint arm).
#[cfg(test)]
#[path = "../../tests/common/mod.rs"]
mod test_robots;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arith::{Fused, Plain};
    use crate::robot::{RobotDescription, MAX_DOF};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::test_robots as common;

    /// One lane's inputs: state, rates, wrench, joint torques, external forces.
    struct Case {
        xi: Vec<f64>,
        xd: Vec<f64>,
        w: Wrench,
        tau: Vec<f64>,
        ext: Vec<f64>,
    }

    /// A random case of `model` (external forces zero when `ext_zero`: the other branch of
    /// the applied forces).
    fn case(model: &RobotModel, rng: &mut ChaCha8Rng, ext_zero: bool) -> Case {
        let (d, n, m) = (model.dof(), model.n_joints(), model.n_rotors());
        let mut xi: Vec<f64> = (0..d).map(|_| rng.random_range(-2.0..2.0)).collect();
        xi[4] = rng.random_range(-1.2..1.2);
        let xd = (0..d).map(|_| rng.random_range(-3.0..3.0)).collect();
        let u: Vec<f64> = (0..m).map(|_| rng.random_range(0.0..10.0)).collect();
        let tau = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let ext = (0..d)
            .map(|_| {
                if ext_zero {
                    0.0
                } else {
                    rng.random_range(-1.0..1.0)
                }
            })
            .collect();
        Case {
            xi,
            xd,
            w: model.rotor_wrench(&u),
            tau,
            ext,
        }
    }

    /// The four cases' states entry by entry, and their applied forces packed.
    fn packed<'c>(x4: &RobotModelX4, c: &'c [Case; 4]) -> (Packed, Packed, AppliedX4<'c>) {
        let d = x4.model(0).dof();
        let (mut xi, mut xd) = ([F64x4([0.0; 4]); MAX_DOF], [F64x4([0.0; 4]); MAX_DOF]);
        for i in 0..d {
            for l in 0..4 {
                (xi[i].0[l], xd[i].0[l]) = (c[l].xi[i], c[l].xd[i]);
            }
        }
        let applied = x4.applied(
            std::array::from_fn(|l| &c[l].w),
            std::array::from_fn(|l| &c[l].tau[..]),
            std::array::from_fn(|l| &c[l].ext[..]),
        );
        (xi, xd, applied)
    }

    /// Entries of four lanes, entry by entry.
    type Packed = [F64x4; MAX_DOF];

    type Outcome = (Result<(), SingularMassMatrix>, Vec<u64>);

    /// The four lanes of `cases` by `run` (their numbers entry by entry), each lane's result
    /// and the bits of its accelerations (only the result on an error, as `out` is then
    /// unspecified).
    fn lanes_by(
        x4: &RobotModelX4,
        cases: &[Case; 4],
        run: impl FnOnce(
            &[F64x4],
            &[F64x4],
            &AppliedX4,
            &mut [F64x4],
        ) -> [Result<(), SingularMassMatrix>; 4],
    ) -> [Outcome; 4] {
        let d = x4.model(0).dof();
        let (xi, xd, applied) = packed(x4, cases);
        let mut out = [F64x4([0.0; 4]); MAX_DOF];
        let res = run(&xi[..d], &xd[..d], &applied, &mut out[..d]);
        std::array::from_fn(|l| {
            let bits = match res[l] {
                Ok(()) => out[..d].iter().map(|v| v.0[l].to_bits()).collect(),
                Err(_) => Vec::new(),
            };
            (res[l], bits)
        })
    }

    /// [`RobotModelX4::forward_dynamics_wrench_into`] of `cases` (lane by lane), as
    /// [`lanes_by`] gives it.
    fn api(x4: &RobotModelX4, c: &[Case; 4]) -> [Outcome; 4] {
        let d = x4.model(0).dof();
        let mut outs = [[0.0; MAX_DOF]; 4];
        let [o0, o1, o2, o3] = &mut outs;
        let res = x4.forward_dynamics_wrench_into(
            std::array::from_fn(|l| &c[l].xi[..]),
            std::array::from_fn(|l| &c[l].xd[..]),
            std::array::from_fn(|l| &c[l].w),
            std::array::from_fn(|l| &c[l].tau[..]),
            std::array::from_fn(|l| &c[l].ext[..]),
            [&mut o0[..d], &mut o1[..d], &mut o2[..d], &mut o3[..d]],
        );
        std::array::from_fn(|l| {
            let bits = match res[l] {
                Ok(()) => outs[l][..d].iter().map(|v| v.to_bits()).collect(),
                Err(_) => Vec::new(),
            };
            (res[l], bits)
        })
    }

    /// Lane `l` alone, by its model's own forward dynamics over the arithmetic `A` (as the
    /// copy of that arithmetic runs it).
    fn alone<A: Arith>(model: &RobotModel, c: &Case) -> Outcome {
        let d = model.dof();
        let mut out = vec![0.0; d];
        let applied = Applied::Wrench(&c.w, &c.tau, &c.ext);
        let r = model.forward_by_links::<A>(&c.xi, &c.xd, &applied, &mut out);
        let bits = match r {
            Ok(()) => out.iter().map(|v| v.to_bits()).collect(),
            Err(_) => Vec::new(),
        };
        (r, bits)
    }

    /// The lanes' body in both arithmetics (in lanes), the dispatched call and the lanes one
    /// by one against each model alone, bit for bit.
    fn check(x4: &RobotModelX4, cases: &[Case; 4], what: &str) {
        let d = x4.model(0).dof();
        let plain = lanes_by(x4, cases, |x, v, a, o| {
            x4.forward_lanes::<Plain>(x, v, a, o)
        });
        let fused = lanes_by(x4, cases, |x, v, a, o| {
            x4.forward_lanes::<Fused>(x, v, a, o)
        });
        let each = lanes_by(x4, cases, |x, v, a, o| x4.each(x, v, a, o));
        let packed = lanes_by(x4, cases, |x, v, a, o| {
            x4.forward_dynamics_packed_into(x, v, a, o)
        });
        let api = api(x4, cases);
        for l in 0..4 {
            let m = x4.model(l);
            if x4.in_lanes() {
                assert_eq!(
                    plain[l],
                    alone::<Plain>(m, &cases[l]),
                    "{what}: plain, lane {l}"
                );
                assert_eq!(
                    fused[l],
                    alone::<Fused>(m, &cases[l]),
                    "{what}: fused, lane {l}"
                );
            }
            let mut out = vec![0.0; d];
            let c = &cases[l];
            let r = m.forward_dynamics_wrench_into(&c.xi, &c.xd, &c.w, &c.tau, &c.ext, &mut out);
            let bits: Vec<u64> = match r {
                Ok(()) => out.iter().map(|v| v.to_bits()).collect(),
                Err(_) => Vec::new(),
            };
            assert_eq!(api[l], (r, bits.clone()), "{what}: dispatched, lane {l}");
            assert_eq!(packed[l], (r, bits.clone()), "{what}: packed, lane {l}");
            assert_eq!(each[l], (r, bits), "{what}: one by one, lane {l}");
        }
    }

    /// Four models of a random tree: link masses scaled per lane and a payload per lane.
    fn four_models(d: &RobotDescription) -> [RobotModel; 4] {
        std::array::from_fn(|l| {
            let mut dl = d.clone();
            for (i, link) in dl.links.iter_mut().enumerate() {
                link.mass *= 1.0 + 0.1 * l as f64 + 0.01 * i as f64;
            }
            let m = RobotModel::new(&dl).expect("valid");
            m.with_payload(0.05 + 0.1 * l as f64)
        })
    }

    fn refs(m: &[RobotModel; 4]) -> [&RobotModel; 4] {
        [&m[0], &m[1], &m[2], &m[3]]
    }

    #[test]
    fn shared_lanes_are_the_lanes_of_their_very_models() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let models = four_models(&common::hextilt_arm5_axes());
        let shared = models.clone().map(Arc::new);
        let x4 = SharedRobotModelX4::new(shared.clone()).expect("one structure");
        let view = x4.view();
        assert!(view.in_lanes());
        for k in 0..3 {
            let cases = std::array::from_fn(|l| case(&models[l], &mut rng, k == 1));
            check(&view, &cases, &format!("shared, case {k}"));
        }
        // The same allocations, in their lanes: these models. Equal numbers elsewhere, or
        // the lanes in another order: not.
        assert!(x4.is_of(shared.each_ref().map(|m| &**m)));
        assert!(!x4.is_of(refs(&models)));
        let [a, b, c, d] = shared.each_ref().map(|m| &**m);
        assert!(!x4.is_of([a, b, d, c]));
        // Models of two structures are refused as by `RobotModelX4::new`.
        let paper = RobotModel::new(&RobotDescription::paper(&crate::Params::default()));
        let paper = Arc::new(paper.expect("valid"));
        let mixed = [
            Arc::clone(&shared[0]),
            Arc::clone(&paper),
            paper.clone(),
            paper,
        ];
        assert_eq!(
            SharedRobotModelX4::new(mixed).err(),
            Some(StructureMismatch)
        );
    }

    #[test]
    fn lanes_equal_their_models_bit_for_bit_on_random_trees() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for seed in 0..40u64 {
            let n = (seed % 13) as usize;
            let d = common::random_axes_robot(seed, n, 1 + (seed % 12) as usize, seed % 2 == 0);
            let models = four_models(&d);
            let x4 = RobotModelX4::new(refs(&models)).expect("one structure");
            assert!(x4.in_lanes(), "seed {seed}: in lanes");
            for k in 0..3 {
                let cases = std::array::from_fn(|l| case(&models[l], &mut rng, (l + k) % 3 == 0));
                check(&x4, &cases, &format!("seed {seed}, {n} joints, case {k}"));
            }
        }
        let d = common::hextilt_arm5_axes();
        let models = four_models(&d);
        let x4 = RobotModelX4::new(refs(&models)).expect("one structure");
        assert!(x4.in_lanes());
        for k in 0..8 {
            let cases = std::array::from_fn(|l| case(&models[l], &mut rng, k % 2 == 0));
            check(&x4, &cases, &format!("hextilt-arm5, case {k}"));
        }
    }

    #[test]
    fn a_lane_that_fails_leaves_the_others() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let models = four_models(&common::hextilt_arm5_axes());
        let x4 = RobotModelX4::new(refs(&models)).expect("one structure");
        let fresh = |rng: &mut ChaCha8Rng| -> [Case; 4] {
            std::array::from_fn(|l| case(&models[l], rng, false))
        };
        // A NaN rate: that lane's result is an error, alone and in lanes.
        let mut cases = fresh(&mut rng);
        cases[2].xd[8] = f64::NAN;
        let c = &cases[2];
        let alone = models[2].forward_dynamics_wrench(&c.xi, &c.xd, &c.w, &c.tau, &c.ext);
        assert_eq!(alone.err(), Some(SingularMassMatrix));
        check(&x4, &cases, "NaN rate in lane 2");
        // A NaN angle, an infinite joint angle, an angle past the inline sine's range.
        let mut cases = fresh(&mut rng);
        cases[0].xi[4] = f64::NAN;
        cases[1].xi[7] = f64::INFINITY;
        cases[3].xi[3] = 1.0e5;
        check(&x4, &cases, "NaN, infinite and large angles");
        let res = lanes_by(&x4, &cases, |x, v, a, o| {
            x4.forward_lanes::<Plain>(x, v, a, o)
        });
        assert!(res[0].0.is_err() && res[1].0.is_err(), "{res:?}");
        assert!(res[2].0.is_ok() && res[3].0.is_ok(), "{res:?}");
        // A NaN in the base's position (which the forward dynamics does not read).
        let mut cases = fresh(&mut rng);
        cases[1].xi[0] = f64::NAN;
        check(&x4, &cases, "NaN position");
    }

    #[test]
    fn models_that_branch_differently_run_one_by_one() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut d = common::random_axes_robot(3, 6, 4, true);
        // A link (not the end effector's) with its centre of mass on an axis and a diagonal
        // inertia, in all four models.
        let j = if d.end_effector == 4 { 3 } else { 4 };
        d.links[j].com = nalgebra::Vector3::new(0.0, 0.0, 0.03);
        d.links[j].inertia =
            nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(2e-4, 3e-4, 2.5e-4));
        let models = four_models(&d);
        // A joint's axis flipped in one model.
        let mut flipped = d.clone();
        let a = flipped.joints[2].axis.into_inner();
        flipped.joints[2].axis = nalgebra::Unit::new_unchecked(-a);
        // A link whose centre of mass moves off its axis (its first moment's axis differs).
        let mut off = d.clone();
        off.links[j].com = nalgebra::Vector3::new(0.01, 0.02, -0.03);
        // A robot of the general path (rotated joint frames, prismatic joints).
        let general = RobotModel::new(&common::random_robot(3, 6, 4, true)).expect("valid");
        for (other, what) in [
            (RobotModel::new(&flipped).expect("valid"), "an axis flipped"),
            (RobotModel::new(&off).expect("valid"), "a centre of mass"),
            (models[0].on_general_path(), "the general path"),
            (general, "a general robot"),
        ] {
            let lanes = [&models[0], &models[1], &other, &models[3]];
            let x4 = RobotModelX4::new(lanes).expect("same numbers of joints and rotors");
            assert!(!x4.in_lanes(), "{what}");
            let lane_models = [&models[0], &models[1], &other, &models[3]];
            let cases = std::array::from_fn(|l| case(lane_models[l], &mut rng, false));
            check(&x4, &cases, what);
        }
        assert!(RobotModelX4::new(refs(&models)).expect("one").in_lanes());
        // [P]'s robot by the closed form.
        let p = crate::Params::default();
        let fast = RobotModel::from_params(&p).expect("valid");
        assert!(!RobotModelX4::new([&fast; 4]).expect("one").in_lanes());
    }

    #[test]
    fn each_lane_is_its_model_bit_for_bit() {
        let base =
            RobotModel::new(&RobotDescription::paper(&crate::Params::default())).expect("valid");
        let models = [0.0, 0.1, 0.25, 0.4].map(|m| base.with_payload(m));
        let lanes = RobotModelX4::new([&models[0], &models[1], &models[2], &models[3]])
            .expect("one structure");
        let d = base.dof();
        let state = |l: usize, k: usize| 0.1 * (l as f64 + 1.0) + 0.03 * k as f64;
        let xi: Vec<Vec<f64>> = (0..4)
            .map(|l| (0..d).map(|k| state(l, k)).collect())
            .collect();
        let xd: Vec<Vec<f64>> = (0..4)
            .map(|l| (0..d).map(|k| -state(l, k) * 0.7).collect())
            .collect();
        let w = Wrench {
            force: nalgebra::Vector3::new(0.3, -0.2, 20.0),
            torque: nalgebra::Vector3::new(0.01, 0.02, -0.03),
        };
        let tau = [0.1, -0.2];
        let ext = vec![0.05; d];
        let mut outs = vec![vec![0.0; d]; 4];
        let [o0, o1, o2, o3] = &mut outs[..] else {
            unreachable!()
        };
        let res = lanes.forward_dynamics_wrench_into(
            [&xi[0], &xi[1], &xi[2], &xi[3]],
            [&xd[0], &xd[1], &xd[2], &xd[3]],
            [&w; 4],
            [&tau; 4],
            [&ext[..]; 4],
            [o0, o1, o2, o3],
        );
        for l in 0..4 {
            assert_eq!(res[l], Ok(()));
            let alone = models[l]
                .forward_dynamics_wrench(&xi[l], &xd[l], &w, &tau, &ext)
                .expect("regular");
            assert_eq!(outs[l][..], alone[..], "lane {l}");
            assert!(l == 0 || outs[l] != outs[0], "the lanes' models differ");
        }
    }

    /// Forces packed for robots of another size are refused, not read past their joints.
    #[test]
    #[should_panic(expected = "applied: packed for 6 + n = 8 coordinates, not 11")]
    fn forces_packed_for_another_robot_are_refused() {
        let paper =
            RobotModel::new(&RobotDescription::paper(&crate::Params::default())).expect("valid");
        let small = RobotModelX4::new([&paper; 4]).expect("one structure");
        let w = Wrench {
            force: nalgebra::Vector3::new(0.0, 0.0, 20.0),
            torque: nalgebra::Vector3::zeros(),
        };
        let (tau, ext) = ([0.0; 2], [0.0; 8]);
        let applied = small.applied([&w; 4], [&tau[..]; 4], [&ext[..]; 4]);
        let models = four_models(&common::hextilt_arm5_axes());
        let x4 = RobotModelX4::new(refs(&models)).expect("one structure");
        let (x, mut out) = ([F64x4([0.1; 4]); 11], [F64x4([0.0; 4]); 11]);
        let _ = x4.forward_dynamics_packed_into(&x, &x, &applied, &mut out);
    }

    #[test]
    fn models_of_two_structures_are_refused() {
        let paper =
            RobotModel::new(&RobotDescription::paper(&crate::Params::default())).expect("valid");
        let mut d = RobotDescription::paper(&crate::Params::default());
        d.joints.pop();
        d.links.pop();
        d.end_effector = d.links.len() - 1;
        let short = RobotModel::new(&d).expect("a one-joint arm is valid");
        assert!(RobotModelX4::new([&paper; 4]).is_ok());
        assert_eq!(
            RobotModelX4::new([&paper, &paper, &paper, &short]).err(),
            Some(StructureMismatch)
        );
    }
}
