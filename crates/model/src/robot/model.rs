//! [`RobotModel`]: the equations of motion of a [`RobotDescription`] in the coordinates
//! `xi = [x, y, z, phi, theta, psi, q_1 ... q_n]`.
//!
//! # Equations
//!
//! `M(xi) xi_ddot + C(xi, xi_dot) xi_dot + G(xi) + D q_dot = U + U_ext`, the same form and
//! coordinates as \[P\] eq. (2) (`D` the joints' viscous damping).
//!
//! # Algorithms
//!
//! Everything is computed in the base's body velocities `nu = [w_B, v_B, q_dot]` (angular
//! velocity of the base and velocity of its frame's origin, both in B), with spatial vectors
//! (Featherstone, "Rigid Body Dynamics Algorithms", Springer 2008; [`super::spatial`]), and
//! mapped to `xi` at the end by `nu = J xi_dot`, `J = [[0, Q, 0], [R_WB^T, 0, 0], [0, 0, I]]`
//! (`w_B = Q [phi_dot, theta_dot, psi_dot]`, `v_B = R_WB^T p_dot`). In body coordinates the
//! base is a 6-DOF joint with motion subspace `I` and no velocity-product term, so the
//! spatial acceleration of the base is `nu_dot = J xi_ddot + J_dot xi_dot` with
//! `J_dot xi_dot = (Q_dot phi_b_dot, -w_B x v_B)`.
//!
//! - Mass matrix: the composite-rigid-body algorithm (Featherstone 2008, sec. 6.2 and
//!   sec. 9.3 for the floating base) gives `M_nu`; `M = J^T M_nu J`.
//! - Bias and gravity: the recursive Newton-Euler algorithm (sec. 5.3): with the base's
//!   acceleration `J_dot xi_dot` and joint accelerations zero it gives
//!   `M_nu J_dot xi_dot + h_nu`, so `C xi_dot = J^T (M_nu J_dot xi_dot + h_nu)`; gravity is the
//!   same pass at rest with the base accelerating at `-g` (sec. 5.3, "fictitious
//!   acceleration"), `G = J^T g_nu`.
//! - Forward dynamics: the articulated-body algorithm (sec. 7.3; floating base sec. 9.2),
//!   written in the coordinates of B (the inertial frame coinciding with B at the instant):
//!   the links' poses, motion subspaces `S_i` and rigid inertias moved into B outwards with
//!   the velocities, articulated inertias and bias forces summed inwards (no 6x6 transform
//!   per joint), the base's 6x6 articulated inertia solved by Cholesky, accelerations
//!   outwards (`S_i_dot = v_i x S_i`); gravity enters as the base's fictitious acceleration.
//!   It gives `y = nu_dot - J_dot xi_dot` and `xi_ddot = J^-1 y = [R_WB y_v; Q^-1 y_w;
//!   q_ddot]`. Its storage is sized for exactly the robot's `n + 1` links (one copy of the
//!   code per `n`, chosen by `n` at each call). **Choice:** measured with callgrind on an
//!   11-coordinate hexarotor with a five-joint arm, per evaluation: composite-rigid-body mass
//!   matrix, Newton-Euler and Cholesky of `M` 12.5 k instructions; the articulated-body
//!   algorithm in each link's coordinates 11.8 k; in B's coordinates 8.3 k (kept). Its cost
//!   grows as `n`, not `n^3`. The tests check it against `M`, `C xi_dot`, `G` of the other two
//!   algorithms. It is written once, generic over the arithmetic (`spatial::with`), and runs
//!   on the crate's run-time dispatch (`crate::dispatch`): a copy built for AVX2 and FMA with
//!   fused multiply-adds where the CPU has them (5.6 k instructions on that hexarotor; 4.9 k
//!   since the base's 6x6 solve is written out, `solve6`,
//!   measured in a run of `scenarios/hextilt-arm5-reach.toml`), the portable copy otherwise
//!   (8.2 k before that); the two agree to 1e-12. A robot whose every joint is revolute
//!   about a coordinate axis of a joint frame translated only (the usual URDF form, as the
//!   shipped robot files) runs a copy of it (`aba_axes`, chosen once when the model is built)
//!   with each link's pose in B by an elementary rotation of two columns of its parent's,
//!   the joint axis a column, offsets along an axis by one column and diagonal rotational
//!   inertias by three outer products (a first moment along an axis by one column): 4.5 k
//!   instructions per evaluation in that run (the general path 5.0 k); the tests compare the
//!   two paths on random robots to 1e-12.
//! - \[P\]'s robot built by [`RobotModel::from_params`] runs the closed form `Model`'s forward
//!   dynamics instead (about 1.5 k instructions against 4.3 k).
//! - Inputs: rotor `k`'s thrust `u_k` is the force `u_k a_k` at `p_k` and the torque
//!   `spin_k c_k u_k a_k` on the base; the body wrench `(f_B, tau_B)` and the joint torques
//!   map to `U = J^T (tau_B, f_B, tau) = [R_WB f_B; Q^T tau_B; tau]`, as \[P\]'s
//!   `U = Rbar_b N f`.
//!
//! Storage is fixed-size (at most [`MAX_JOINTS`] joints, [`MAX_ROTORS`] rotors): no
//! evaluation touches the heap.

use super::description::{
    InvalidRobot, JointKind, RobotDescription, MAX_DOF, MAX_JOINTS, MAX_LINKS, MAX_ROTORS,
};
use super::dof::{DofMatrix, DofVector};
use super::joint::{self, JointAxis, Offset};
use super::spatial::{with, ArticulatedInertia, Force, Inertia, Motion, Transform};
use crate::actuation::BodyWrench;
use crate::arith::{Arith, Plain};
use crate::dynamics::{Model, SingularMassMatrix, Vector8};
use crate::kinematics::{
    euler_rate_matrix, euler_rate_matrix_sc, rotation_zyx, rotation_zyx_sc, skew,
};
use crate::lanes::Lane;
use crate::params::Params;
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// Four robots' inverse dynamics in lanes (the controllers' computed torque of a lockstep
/// group): a child of this module, for the model's numbers.
#[path = "inverse_lanes.rs"]
mod inverse_lanes;
pub use inverse_lanes::RobotInverseX4;

/// A wrench on the base: a force and a torque about the base frame's origin, both in B.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Wrench {
    /// Force, in B (N).
    pub force: Vector3<f64>,
    /// Torque about the origin of B, in B (N m).
    pub torque: Vector3<f64>,
}

/// `M`, `C xi_dot` and `G` at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotTerms {
    /// Mass matrix `M(xi)`, `(6 + n) x (6 + n)`.
    pub mass_matrix: DofMatrix,
    /// Coriolis and centrifugal forces `C(xi, xi_dot) xi_dot` (N, N m).
    pub bias: DofVector,
    /// Gravity forces `G(xi)` (N, N m).
    pub gravity: DofVector,
}

/// The end effector's pose and velocity in W.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EndEffectorState {
    /// Pose of the end-effector frame in W (m, rotation).
    pub pose: Isometry3<f64>,
    /// Velocity of its origin in W (m/s).
    pub velocity: Vector3<f64>,
    /// Its angular velocity in W (rad/s).
    pub angular_velocity: Vector3<f64>,
}

/// The model of one robot, built once from a valid description ([`RobotModel::new`]):
/// constants in fixed-size arrays; every evaluation works on the stack.
///
/// **API:** states, velocities and generalized forces are slices `&[f64]` of length
/// [`RobotModel::dof`] `= 6 + n` in the order of `xi`; joint torques slices of length `n`,
/// rotor thrusts of length `m`; results are [`DofVector`]s and [`DofMatrix`]es (inline,
/// fixed capacity). A slice of the wrong length is a programming error and panics.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    description: RobotDescription,
    n: usize,
    parent: [usize; MAX_LINKS],
    /// Joint frame of link `i`'s joint in its parent link (rotation, position).
    origin_rot: [Matrix3<f64>; MAX_LINKS],
    origin_pos: [Vector3<f64>; MAX_LINKS],
    /// `origin_rot` transposed.
    origin_rot_t: [Matrix3<f64>; MAX_LINKS],
    /// `[O^T, -[a]x O^T, [a]x^2 O^T]` (`O` = `origin_rot`, `a` the axis): the revolute joint's
    /// `E(q)` is `P0 + sin q P1 + (1 - cos q) P2` (Rodrigues).
    rot_terms: [[Matrix3<f64>; 3]; MAX_LINKS],
    kind: [JointKind; MAX_LINKS],
    axis: [Vector3<f64>; MAX_LINKS],
    damping: [f64; MAX_LINKS],
    /// The links' spatial inertias about their frames' origins, payload included.
    inertia: [Inertia; MAX_LINKS],
    /// Without payload.
    inertia_bare: [Inertia; MAX_LINKS],
    /// `inertia` as articulated inertias.
    articulated: [ArticulatedInertia; MAX_LINKS],
    /// Body wrench per newton of each rotor's thrust: `[force; torque]` in B.
    rotor_wrench: [[f64; 6]; MAX_ROTORS],
    ee_link: usize,
    ee_rot: Matrix3<f64>,
    ee_pos: Vector3<f64>,
    gravity: f64,
    payload_mass: f64,
    total_mass: f64,
    /// How each joint turns its link and where its frame sits (the forward dynamics' paths).
    joint_axis: [JointAxis; MAX_LINKS],
    offset: [Offset; MAX_LINKS],
    /// Whether link `i`'s rotational inertia about its frame's origin (payload included) is
    /// diagonal.
    ibar_diagonal: [bool; MAX_LINKS],
    /// `Some(j)` if link `i`'s first moment `h` (payload included) is along axis `j` of its
    /// frame (or zero).
    h_axis: [Option<usize>; MAX_LINKS],
    /// Whether every joint is revolute about a coordinate axis of a joint frame translated
    /// only (the forward dynamics' `aba_axes`).
    axes_only: bool,
    /// \[P\]'s closed form, the forward dynamics' fast path of a model built by
    /// [`RobotModel::from_params`].
    closed: Option<Model>,
}

/// What the forward dynamics' path for coordinate axes branches on
/// ([`RobotModel::axes_structure`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct AxesStructure {
    n: usize,
    parent: [usize; MAX_LINKS],
    kind: [JointKind; MAX_LINKS],
    joint_axis: [JointAxis; MAX_LINKS],
    offset_axis: [Option<usize>; MAX_LINKS],
    ibar_diagonal: [bool; MAX_LINKS],
    h_axis: [Option<usize>; MAX_LINKS],
}

/// The kinematics of one state: base quantities and the links' transforms, in one robot's
/// numbers (`T = f64`) or four robots' in lanes ([`crate::lanes::F64x4`]: the base only).
pub(super) struct State<const L: usize = MAX_LINKS, T = f64> {
    /// `R_WB`.
    pub(super) r: Matrix3<T>,
    /// `Q` (`w_B = Q phi_b_dot`).
    pub(super) q: Matrix3<T>,
    /// `[sin phi, cos phi, sin theta, cos theta]`.
    pub(super) trig: [T; 4],
    /// `X_i`: parent link of `i` to link `i` (`L` links; `L = n + 1` on the hot path).
    xf: [Transform<T>; L],
}

/// The per-model numbers the forward dynamics' path for coordinate axes reads (`aba_axes`
/// and its passes), in one robot's numbers (the [`RobotModel`] itself) or four robots' in
/// lanes (`super::lanes`, packed once); the structure (tree, joints, axes, which inertias
/// are diagonal) is the [`RobotModel`]'s the passes run on.
pub(super) trait Constants<T: Lane> {
    /// Link `i`'s spatial inertia about its frame's origin, payload included.
    fn inertia(&self, i: usize) -> &Inertia<T>;
    /// The base's as an articulated inertia.
    fn articulated_base(&self) -> &ArticulatedInertia<T>;
    /// Joint `i`'s viscous damping (N m s/rad).
    fn damping(&self, i: usize) -> T;
    /// Joint `i`'s frame origin in its parent (m).
    fn origin_pos(&self, i: usize) -> &Vector3<T>;
    /// Joint `i`'s offset along an axis, `d` of [`Offset::Along`] for this structure (m).
    fn along(&self, i: usize, d: f64) -> T;
    /// Gravitational acceleration (m/s^2).
    fn gravity(&self) -> T;
}

impl Constants<f64> for RobotModel {
    #[inline(always)]
    fn inertia(&self, i: usize) -> &Inertia {
        &self.inertia[i]
    }
    #[inline(always)]
    fn articulated_base(&self) -> &ArticulatedInertia {
        &self.articulated[0]
    }
    #[inline(always)]
    fn damping(&self, i: usize) -> f64 {
        self.damping[i]
    }
    #[inline(always)]
    fn origin_pos(&self, i: usize) -> &Vector3<f64> {
        &self.origin_pos[i]
    }
    #[inline(always)]
    fn along(&self, _i: usize, d: f64) -> f64 {
        d
    }
    #[inline(always)]
    fn gravity(&self) -> f64 {
        self.gravity
    }
}

impl RobotModel {
    /// Builds the model of a description, which must be valid
    /// ([`RobotDescription::validate`]; its errors are returned).
    pub fn new(d: &RobotDescription) -> Result<RobotModel, Vec<InvalidRobot>> {
        d.validate()?;
        let n = d.joints.len();
        let mut m = RobotModel {
            description: d.clone(),
            n,
            parent: [0; MAX_LINKS],
            origin_rot: [Matrix3::identity(); MAX_LINKS],
            origin_pos: [Vector3::zeros(); MAX_LINKS],
            origin_rot_t: [Matrix3::identity(); MAX_LINKS],
            rot_terms: [[Matrix3::zeros(); 3]; MAX_LINKS],
            kind: [JointKind::Revolute; MAX_LINKS],
            axis: [Vector3::zeros(); MAX_LINKS],
            damping: [0.0; MAX_LINKS],
            inertia: [Inertia::zero(); MAX_LINKS],
            inertia_bare: [Inertia::zero(); MAX_LINKS],
            articulated: [ArticulatedInertia::from_rigid(&Inertia::zero()); MAX_LINKS],
            rotor_wrench: [[0.0; 6]; MAX_ROTORS],
            ee_link: d.end_effector,
            ee_rot: d
                .end_effector_frame
                .rotation
                .to_rotation_matrix()
                .into_inner(),
            ee_pos: d.end_effector_frame.translation.vector,
            gravity: d.gravity,
            payload_mass: 0.0,
            total_mass: 0.0,
            joint_axis: [JointAxis::General; MAX_LINKS],
            offset: [Offset::General; MAX_LINKS],
            ibar_diagonal: [false; MAX_LINKS],
            h_axis: [None; MAX_LINKS],
            axes_only: false,
            closed: None,
        };
        (m.joint_axis, m.offset) = joint::classify(d);
        m.axes_only = m.joint_axis[1..=n]
            .iter()
            .all(|a| matches!(a, JointAxis::Coordinate { rotated: false, .. }));
        for (i, l) in d.links.iter().enumerate() {
            m.inertia_bare[i] = Inertia::from_body(l.mass, &l.com, &l.inertia);
        }
        for (j, jt) in d.joints.iter().enumerate() {
            let i = j + 1;
            m.parent[i] = jt.parent;
            m.origin_rot[i] = jt.origin.rotation.to_rotation_matrix().into_inner();
            m.origin_pos[i] = jt.origin.translation.vector;
            m.origin_rot_t[i] = m.origin_rot[i].transpose();
            let k = skew(jt.axis.as_ref());
            let ot = m.origin_rot_t[i];
            m.rot_terms[i] = [ot, -(k * ot), k * k * ot];
            m.kind[i] = jt.kind;
            m.axis[i] = jt.axis.into_inner();
            m.damping[i] = jt.damping;
        }
        for (k, r) in d.rotors.iter().enumerate() {
            let a = r.axis.into_inner();
            let t = r.position.cross(&a) + a * (r.spin * r.torque_ratio);
            m.rotor_wrench[k] = [a.x, a.y, a.z, t.x, t.y, t.z];
        }
        m.set_payload(0.0);
        Ok(m)
    }

    fn set_payload(&mut self, mass: f64) {
        self.payload_mass = mass;
        self.inertia = self.inertia_bare;
        self.inertia[self.ee_link].add_point_mass(mass, &self.ee_pos);
        self.total_mass = self.inertia[..=self.n].iter().map(|i| i.mass).sum();
        self.articulated = self.inertia.map(|i| ArticulatedInertia::from_rigid(&i));
        self.ibar_diagonal = self.inertia.map(|i| joint::diagonal(&i));
        self.h_axis = self.inertia.map(|i| joint::along_axis(&i.h));
        if let Some(c) = &mut self.closed {
            *c = c.with_payload(mass);
        }
    }

    /// \[P\]'s robot of the parameter set `params` ([`RobotDescription::paper`]), whose forward
    /// dynamics runs the closed form [`Model`] (the fast path: about a third of the general
    /// algorithm's instructions; the two agree to 1e-12). Everything else is the general
    /// model's. **Choice:** the path is chosen here, once, when the model is built;
    /// [`RobotModel::new`] of the same description runs the general algorithm.
    ///
    /// # Errors
    /// The description's broken rules, as [`RobotModel::new`] (parameters that
    /// [`Params::validate`](crate::Params::validate) refuses are refused here too).
    pub fn from_params(params: &Params) -> Result<RobotModel, Vec<InvalidRobot>> {
        let mut m = RobotModel::new(&RobotDescription::paper(params))?;
        m.closed = Some(Model::new(params));
        Ok(m)
    }

    /// The same model with every joint and link on the forward dynamics' general path (no
    /// elementary rotations, offsets along an axis or diagonal inertias taken as such): the
    /// reference the tests compare the special paths with. The results agree to rounding.
    #[doc(hidden)]
    pub fn on_general_path(&self) -> RobotModel {
        let mut m = self.clone();
        m.joint_axis = [JointAxis::General; MAX_LINKS];
        m.offset = [Offset::General; MAX_LINKS];
        m.ibar_diagonal = [false; MAX_LINKS];
        m.h_axis = [None; MAX_LINKS];
        m.axes_only = false;
        m.closed = None;
        m
    }

    /// Whether the forward dynamics runs the path for joints about coordinate axes (every
    /// joint revolute about `+-e_k` of a joint frame translated only).
    #[doc(hidden)]
    pub fn on_axes_path(&self) -> bool {
        self.axes_only && self.closed.is_none()
    }

    /// What the forward dynamics' path for coordinate axes branches on: the tree, the joints'
    /// kinds and axes, the offsets' axes, which inertias are diagonal and along which axis
    /// their first moments lie. Models with equal structures run that path in lanes
    /// (`super::lanes`).
    pub(super) fn axes_structure(&self) -> AxesStructure {
        AxesStructure {
            n: self.n,
            parent: self.parent,
            kind: self.kind,
            joint_axis: self.joint_axis,
            offset_axis: self.offset.map(|o| match o {
                Offset::Along(j, _) => Some(j),
                Offset::General => None,
            }),
            ibar_diagonal: self.ibar_diagonal,
            h_axis: self.h_axis,
        }
    }

    /// Link `i`'s numbers on the path for coordinate axes: its spatial inertia (payload
    /// included), its joint's damping, frame origin and offset along an axis (`d` of
    /// [`Offset::Along`], zero for [`Offset::General`]).
    pub(super) fn axes_link(&self, i: usize) -> (&Inertia, f64, &Vector3<f64>, f64) {
        let along = match self.offset[i] {
            Offset::Along(_, d) => d,
            Offset::General => 0.0,
        };
        (
            &self.inertia[i],
            self.damping[i],
            &self.origin_pos[i],
            along,
        )
    }

    /// The applied forces in `nu`'s order at the base state `s` (the forward dynamics' own
    /// `applied_nu`), for the lanes (`super::lanes`).
    #[inline(always)]
    pub(super) fn applied_in_nu(&self, s: &State<1>, applied: &Applied, rhs: &mut [f64; MAX_DOF]) {
        self.applied_nu(s, applied, self.n, rhs);
    }

    /// The length checks of [`RobotModel::forward_dynamics_wrench_into`] (panics as there).
    #[inline(always)]
    pub(super) fn check_wrench_into(
        &self,
        xi: &[f64],
        xi_dot: &[f64],
        tau: &[f64],
        external: &[f64],
        out: &[f64],
    ) {
        self.check_wrench_inputs(xi, xi_dot, tau, external);
        self.check(out, "out");
    }

    /// Whether the forward dynamics runs \[P\]'s closed form ([`RobotModel::from_params`]).
    pub fn is_closed_form(&self) -> bool {
        self.closed.is_some()
    }

    /// The same robot with a point mass `mass` (kg) fixed at the end effector's origin
    /// (replacing any payload before).
    pub fn with_payload(&self, mass: f64) -> RobotModel {
        let mut m = self.clone();
        m.set_payload(mass);
        m
    }

    /// The description the model was built from.
    pub fn description(&self) -> &RobotDescription {
        &self.description
    }

    /// Number of generalized coordinates, `6 + n`.
    #[inline]
    pub fn dof(&self) -> usize {
        6 + self.n
    }

    /// Number of joints `n`.
    #[inline]
    pub fn n_joints(&self) -> usize {
        self.n
    }

    /// Number of rotors `m`.
    #[inline]
    pub fn n_rotors(&self) -> usize {
        self.description.rotors.len()
    }

    /// Payload mass at the end effector (kg).
    pub fn payload_mass(&self) -> f64 {
        self.payload_mass
    }

    /// Total mass, payload included (kg).
    pub fn total_mass(&self) -> f64 {
        self.total_mass
    }

    /// Gravitational acceleration (m/s^2).
    pub fn gravity(&self) -> f64 {
        self.gravity
    }

    #[inline(always)]
    #[track_caller]
    fn check(&self, v: &[f64], what: &str) {
        if v.len() != self.dof() {
            wrong_length(what, v.len(), self.dof());
        }
    }

    /// `S_i` of link `i`'s joint as a motion per unit rate.
    #[inline(always)]
    fn subspace(&self, i: usize, rate: f64) -> Motion {
        match self.kind[i] {
            JointKind::Revolute => Motion {
                ang: self.axis[i] * rate,
                lin: Vector3::zeros(),
            },
            JointKind::Prismatic => Motion {
                ang: Vector3::zeros(),
                lin: self.axis[i] * rate,
            },
        }
    }

    /// `S_i^T f`.
    #[inline(always)]
    fn project(&self, i: usize, f: &Force) -> f64 {
        match self.kind[i] {
            JointKind::Revolute => self.axis[i].dot(&f.ang),
            JointKind::Prismatic => self.axis[i].dot(&f.lin),
        }
    }

    /// Base rotation, `Q` and the links' transforms at `xi`.
    #[inline(always)]
    fn state<const L: usize>(&self, xi: &[f64]) -> State<L> {
        self.state_with::<Plain, L>(xi)
    }

    /// [`RobotModel::state`] over the arithmetic `A`.
    #[inline(always)]
    fn state_with<A: Arith, const L: usize>(&self, xi: &[f64]) -> State<L> {
        let mut s = base_state::<A, f64, L>(xi);
        for i in 1..(self.n + 1).min(L) {
            s.xf[i] = self.joint_transform::<A>(i, xi[5 + i]);
        }
        s
    }

    /// `X_i` of link `i`'s joint at coordinate `qi` (rad or m), over the arithmetic `A`.
    #[inline(always)]
    fn joint_transform<A: Arith>(&self, i: usize, qi: f64) -> Transform {
        match self.kind[i] {
            JointKind::Revolute => {
                // E = (O Rot(a, q))^T = O^T - s [a]x O^T + (1 - c) [a]x^2 O^T.
                let (sq, cq) = crate::trig::sin_cos_with::<A, f64>(qi);
                let [p0, p1, p2] = &self.rot_terms[i];
                let omc = 1.0 - cq;
                Transform {
                    rot: Matrix3::from_fn(|r, c| {
                        A::mul_add(p2[(r, c)], omc, A::mul_add(p1[(r, c)], sq, p0[(r, c)]))
                    }),
                    pos: self.origin_pos[i],
                }
            }
            JointKind::Prismatic => Transform {
                rot: self.origin_rot_t[i],
                pos: self.origin_pos[i] + self.origin_rot[i] * (self.axis[i] * qi),
            },
        }
    }

    /// The base's body velocity `(w_B, v_B)` and `J_dot xi_dot`.
    #[inline(always)]
    fn base_motion<T: Lane, const L: usize>(
        &self,
        s: &State<L, T>,
        xi_dot: &[T],
    ) -> (Motion<T>, Motion<T>) {
        let pd = Vector3::new(xi_dot[0], xi_dot[1], xi_dot[2]);
        let (fd, td, sd) = (xi_dot[3], xi_dot[4], xi_dot[5]);
        let w = with::mul_plain(&s.q, &Vector3::new(fd, td, sd));
        let v = with::tr_mul_plain(&s.r, &pd);
        let [sf, cf, st, ct] = s.trig;
        let qdot_ed = Vector3::new(
            -ct * td * sd,
            -sf * fd * td + (cf * ct * fd - sf * st * td) * sd,
            -cf * fd * td - (sf * ct * fd + cf * st * td) * sd,
        );
        let wv = with::cross_plain(&w, &v);
        (
            Motion { ang: w, lin: v },
            Motion {
                ang: qdot_ed,
                lin: Vector3::new(-wv.x, -wv.y, -wv.z),
            },
        )
    }

    /// Recursive Newton-Euler with the base at `v0`, `a0` (body coordinates), joint rates
    /// `qd` (`xi_dot[6..]`) and joint accelerations `qdd` (zero when `None`): the
    /// generalized forces in `nu`'s order `[n_B, f_B, tau]`, into `out`.
    #[inline(always)]
    fn rnea<const L: usize, const NV: usize>(
        &self,
        s: &State<L>,
        (v0, a0): (&Motion, &Motion),
        qd: &[f64],
        qdd: Option<&[f64]>,
        out: &mut [f64; NV],
    ) {
        let mut v = [Motion::zero(); L];
        let mut a = [Motion::zero(); L];
        let mut f = [Force::default(); L];
        v[0] = *v0;
        a[0] = *a0;
        f[0] = self.inertia[0].mul_motion(a0) + v0.cross_force(&self.inertia[0].mul_motion(v0));
        for i in 1..=self.n {
            let p = self.parent[i];
            let vj = self.subspace(i, qd[i - 1]);
            v[i] = s.xf[i].apply_motion(&v[p]) + vj;
            a[i] = s.xf[i].apply_motion(&a[p]) + v[i].cross_motion(&vj);
            if let Some(qdd) = qdd {
                a[i] = a[i] + self.subspace(i, qdd[i - 1]);
            }
            let ii = &self.inertia[i];
            f[i] = ii.mul_motion(&a[i]) + v[i].cross_force(&ii.mul_motion(&v[i]));
        }
        for i in (1..=self.n).rev() {
            out[5 + i] = self.project(i, &f[i]);
            let fp = s.xf[i].inv_apply_force(&f[i]);
            f[self.parent[i]] += fp;
        }
        out[..3].copy_from_slice(f[0].ang.as_slice());
        out[3..6].copy_from_slice(f[0].lin.as_slice());
    }

    /// Composite-rigid-body algorithm: `M_nu` (order `[w_B, v_B, q_dot]`), both triangles.
    #[inline(always)]
    fn crba<const L: usize, const NV: usize>(&self, s: &State<L>, mm: &mut [[f64; NV]; NV]) {
        let mut ic: [Inertia; L] = std::array::from_fn(|i| self.inertia[i]);
        for i in (1..=self.n).rev() {
            let t = ic[i].to_parent(&s.xf[i]);
            ic[self.parent[i]] += t;
        }
        let b = &ic[0];
        let hx = skew(&b.h);
        for r in 0..3 {
            for c in 0..3 {
                mm[r][c] = b.ibar[(r, c)];
                mm[r][3 + c] = hx[(r, c)];
                mm[3 + c][r] = hx[(r, c)];
                mm[3 + r][3 + c] = if r == c { b.mass } else { 0.0 };
            }
        }
        for i in 1..=self.n {
            let row = 5 + i;
            let mut f = ic[i].mul_motion(&self.subspace(i, 1.0));
            mm[row][row] = self.project(i, &f);
            let mut j = i;
            while self.parent[j] != 0 {
                f = s.xf[j].inv_apply_force(&f);
                j = self.parent[j];
                let v = self.project(j, &f);
                mm[5 + j][row] = v;
                mm[row][5 + j] = v;
            }
            f = s.xf[j].inv_apply_force(&f);
            for k in 0..3 {
                mm[k][row] = f.ang[k];
                mm[row][k] = f.ang[k];
                mm[3 + k][row] = f.lin[k];
                mm[row][3 + k] = f.lin[k];
            }
        }
    }

    /// `J^T F` for `F` in `nu`'s order: `[R f; Q^T n; tau]`.
    #[inline(always)]
    fn to_xi_forces<const L: usize>(&self, s: &State<L>, f: &[f64; MAX_DOF]) -> DofVector {
        let mut out = DofVector::zeros(self.dof());
        let lin = s.r * Vector3::new(f[3], f[4], f[5]);
        let ang = s.q.tr_mul(&Vector3::new(f[0], f[1], f[2]));
        out[..3].copy_from_slice(lin.as_slice());
        out[3..6].copy_from_slice(ang.as_slice());
        out[6..].copy_from_slice(&f[6..self.dof()]);
        out
    }

    /// `J^-T U` in `nu`'s order: `[Q^-T U_ang; R^T U_lin; U_q]`, added to `out`.
    #[inline(always)]
    fn add_nu_forces<const L: usize>(&self, s: &State<L>, u: &[f64], out: &mut [f64; MAX_DOF]) {
        let lin = s.r.tr_mul(&Vector3::new(u[0], u[1], u[2]));
        let ang = q_inverse(s.trig).tr_mul(&Vector3::new(u[3], u[4], u[5]));
        for k in 0..3 {
            out[k] += ang[k];
            out[3 + k] += lin[k];
        }
        for k in 6..self.dof() {
            out[k] += u[k];
        }
    }

    /// Mass matrix `M(xi)` (kg, kg m, kg m^2 by block): symmetric positive definite.
    ///
    /// # Panics
    /// If `xi.len() != 6 + n` (as every method taking states).
    pub fn mass_matrix(&self, xi: &[f64]) -> DofMatrix {
        self.check(xi, "xi");
        let s: State = self.state(xi);
        let mut mm = [[0.0; MAX_DOF]; MAX_DOF];
        self.crba(&s, &mut mm);
        self.to_xi_matrix(&s, &mm)
    }

    /// `J^T M_nu J`.
    fn to_xi_matrix(&self, s: &State, mm: &[[f64; MAX_DOF]; MAX_DOF]) -> DofMatrix {
        let nv = self.dof();
        // A = M_nu J, column blocks: [M_nu[:, v] R^T, M_nu[:, w] Q, M_nu[:, q]].
        let mut a = [[0.0; MAX_DOF]; MAX_DOF];
        for (r, row) in mm.iter().enumerate().take(nv) {
            let w = Vector3::new(row[0], row[1], row[2]);
            let v = Vector3::new(row[3], row[4], row[5]);
            let cv = s.r * v;
            let cw = s.q.tr_mul(&w);
            a[r][..3].copy_from_slice(cv.as_slice());
            a[r][3..6].copy_from_slice(cw.as_slice());
            a[r][6..nv].copy_from_slice(&row[6..nv]);
        }
        let mut out = DofMatrix::zeros(nv, nv);
        for c in 0..nv {
            let w = Vector3::new(a[0][c], a[1][c], a[2][c]);
            let v = Vector3::new(a[3][c], a[4][c], a[5][c]);
            let rv = s.r * v;
            let qw = s.q.tr_mul(&w);
            for k in 0..3 {
                out[(k, c)] = rv[k];
                out[(3 + k, c)] = qw[k];
            }
            for r in 6..nv {
                out[(r, c)] = a[r][c];
            }
        }
        out
    }

    /// Coriolis and centrifugal forces `C(xi, xi_dot) xi_dot` (N, N m).
    pub fn bias_forces(&self, xi: &[f64], xi_dot: &[f64]) -> DofVector {
        self.check(xi, "xi");
        self.check(xi_dot, "xi_dot");
        let s: State = self.state(xi);
        let (v0, a0) = self.base_motion(&s, xi_dot);
        let mut out = [0.0; MAX_DOF];
        self.rnea(&s, (&v0, &a0), &xi_dot[6..], None, &mut out);
        self.to_xi_forces(&s, &out)
    }

    /// Inverse dynamics: the generalized force `U = M(xi) xi_ddot + C(xi, xi_dot) xi_dot +
    /// G(xi) + D q_dot` (N, N m) that gives the accelerations `xi_ddot` without external
    /// forces, by one recursive Newton-Euler pass (Featherstone 2008, sec. 5.3): the base
    /// accelerating at `nu_dot = J xi_ddot + J_dot xi_dot` plus the fictitious `-a_g`, the
    /// joints at `q_ddot`, mapped by `J^T`. Equal to the sum of [`RobotModel::mass_matrix`]
    /// times `xi_ddot`, [`RobotModel::bias_forces`], [`RobotModel::gravity_vector`] and
    /// [`RobotModel::damping_forces`] to rounding, at a fraction of their cost (the
    /// computed torque of the controllers).
    ///
    /// # Panics
    /// If a slice's length is not `6 + n`.
    pub fn inverse_dynamics(&self, xi: &[f64], xi_dot: &[f64], xi_ddot: &[f64]) -> DofVector {
        self.check(xi, "xi");
        self.check(xi_dot, "xi_dot");
        self.check(xi_ddot, "xi_ddot");
        crate::dispatch::robot_inverse(self, xi, xi_dot, xi_ddot)
    }

    /// [`RobotModel::inverse_dynamics`] with storage for exactly `n + 1` links (one copy per
    /// `n`), compiled into each copy of [`crate::dispatch`]'s (plain arithmetic in both:
    /// the same bits).
    #[inline(always)]
    pub(crate) fn inverse_by_links(
        &self,
        xi: &[f64],
        xi_dot: &[f64],
        xi_ddot: &[f64],
    ) -> DofVector {
        macro_rules! by_links {
            ($($l:literal)*) => {
                match self.n + 1 {
                    $($l => self.inverse::<$l>(xi, xi_dot, xi_ddot),)*
                    _ => unreachable!("at most {MAX_JOINTS} joints (validated)"),
                }
            };
        }
        by_links!(1 2 3 4 5 6 7 8 9 10 11 12 13)
    }

    /// [`RobotModel::inverse_dynamics`] for `L = n + 1` links.
    #[inline(always)]
    fn inverse<const L: usize>(&self, xi: &[f64], xi_dot: &[f64], xi_ddot: &[f64]) -> DofVector {
        let s = self.state::<L>(xi);
        let (v0, jdot) = self.base_motion(&s, xi_dot);
        let g = self.gravity_motion(&s);
        let a0 = Motion {
            ang: s.q * Vector3::new(xi_ddot[3], xi_ddot[4], xi_ddot[5]) + jdot.ang,
            lin: s
                .r
                .tr_mul(&Vector3::new(xi_ddot[0], xi_ddot[1], xi_ddot[2]))
                + jdot.lin
                + g.lin,
        };
        let mut out = [0.0; MAX_DOF];
        self.rnea(&s, (&v0, &a0), &xi_dot[6..], Some(&xi_ddot[6..]), &mut out);
        let mut u = self.to_xi_forces(&s, &out);
        for i in 1..=self.n {
            u[5 + i] += self.damping[i] * xi_dot[5 + i];
        }
        u
    }

    /// The Coriolis and centrifugal matrix `C(xi, xi_dot)` of the Christoffel symbols of the
    /// mass matrix, `c_ij = sum_k Gamma_ijk xi_dot_k` with `Gamma_ijk = 1/2 (d m_ij/d xi_k +
    /// d m_ik/d xi_j - d m_jk/d xi_i)`, the `C` for which `M_dot - 2C` is skew-symmetric
    /// (N s, N m s: per unit rate).
    ///
    /// **Choice:** computed from the bias by polarization, with no derivative of `M`. The bias
    /// is the quadratic form `Gamma(xi_dot, xi_dot)` of the symmetric bilinear form
    /// `Gamma(a, b)_i = sum_jk Gamma_ijk a_j b_k`, which the quadratic form determines:
    /// column `j` of `C` is `Gamma(e_j, xi_dot) = 1/2 (b(e_j + xi_dot) - b(e_j) - b(xi_dot))`,
    /// `b` the bias at `xi` (`6 + n` evaluations of [`RobotModel::bias_forces`] plus one).
    /// Exact but for rounding; for \[P\]'s robot the closed form's `coriolis_matrix` (by
    /// automatic differentiation of `B`) is the independent check.
    pub fn coriolis_matrix(&self, xi: &[f64], xi_dot: &[f64]) -> DofMatrix {
        self.check(xi, "xi");
        self.check(xi_dot, "xi_dot");
        let d = self.dof();
        let b_v = self.bias_forces(xi, xi_dot);
        let mut out = DofMatrix::zeros(d, d);
        let mut a = DofVector::from_slice(xi_dot);
        for j in 0..d {
            let b_e = self.bias_forces(xi, &unit(d, j));
            a[j] += 1.0;
            let b_sum = self.bias_forces(xi, &a);
            a[j] = xi_dot[j];
            for i in 0..d {
                out[(i, j)] = 0.5 * (b_sum[i] - b_e[i] - b_v[i]);
            }
        }
        out
    }

    /// Gravity forces `G(xi)`, the gradient of the potential energy (N, N m).
    pub fn gravity_vector(&self, xi: &[f64]) -> DofVector {
        self.check(xi, "xi");
        let s: State = self.state(xi);
        let mut out = [0.0; MAX_DOF];
        let zeros = [0.0; MAX_JOINTS];
        self.rnea(
            &s,
            (&Motion::zero(), &self.gravity_motion(&s)),
            &zeros,
            None,
            &mut out,
        );
        self.to_xi_forces(&s, &out)
    }

    /// `-a_g` in B: the base's fictitious upward acceleration `R^T (0, 0, g)`.
    #[inline(always)]
    fn gravity_motion<const L: usize>(&self, s: &State<L>) -> Motion {
        Motion {
            ang: Vector3::zeros(),
            lin: s.r.tr_mul(&Vector3::new(0.0, 0.0, self.gravity)),
        }
    }

    /// The joints' viscous damping forces `D q_dot` (zero on the base's coordinates).
    pub fn damping_forces(&self, xi_dot: &[f64]) -> DofVector {
        self.check(xi_dot, "xi_dot");
        let mut out = DofVector::zeros(self.dof());
        for i in 1..=self.n {
            out[5 + i] = self.damping[i] * xi_dot[5 + i];
        }
        out
    }

    /// `M`, `C xi_dot` and `G` at one state.
    pub fn terms(&self, xi: &[f64], xi_dot: &[f64]) -> RobotTerms {
        RobotTerms {
            mass_matrix: self.mass_matrix(xi),
            bias: self.bias_forces(xi, xi_dot),
            gravity: self.gravity_vector(xi),
        }
    }

    /// The body wrench of each rotor per newton of thrust, `[force; torque]` in B (torque
    /// about B's origin): the columns of the `6 x m` map from thrusts to the body wrench.
    pub fn rotor_wrench_map(&self) -> &[[f64; 6]] {
        &self.rotor_wrench[..self.n_rotors()]
    }

    /// The body wrench of the rotor thrusts `u` (N; length `m`).
    ///
    /// # Panics
    /// If `u.len() != m`.
    pub fn rotor_wrench(&self, u: &[f64]) -> Wrench {
        assert_eq!(
            u.len(),
            self.n_rotors(),
            "thrusts: length != number of rotors"
        );
        let mut w = [0.0; 6];
        for (col, uk) in self.rotor_wrench.iter().zip(u) {
            for r in 0..6 {
                w[r] += col[r] * uk;
            }
        }
        Wrench {
            force: Vector3::new(w[0], w[1], w[2]),
            torque: Vector3::new(w[3], w[4], w[5]),
        }
    }

    /// Generalized forces `U = [R f_B; Q^T tau_B; tau]` of a body wrench and the joint
    /// torques `tau` (N m or N; length `n`).
    ///
    /// # Panics
    /// If `tau.len() != n` or `xi.len() != 6 + n`.
    pub fn generalized_forces_from_wrench(&self, xi: &[f64], w: &Wrench, tau: &[f64]) -> DofVector {
        self.check(xi, "xi");
        assert_eq!(tau.len(), self.n, "tau: length != number of joints");
        crate::dispatch::robot_generalized_forces(self, xi, w, tau)
    }

    /// [`RobotModel::generalized_forces_from_wrench`] after its checks, compiled into each
    /// copy of [`crate::dispatch`]'s (plain arithmetic in both: the same bits).
    #[inline(always)]
    pub(crate) fn generalized_forces_unchecked(
        &self,
        xi: &[f64],
        w: &Wrench,
        tau: &[f64],
    ) -> DofVector {
        let s = self.state_base_only(xi);
        let mut f = [0.0; MAX_DOF];
        f[..3].copy_from_slice(w.torque.as_slice());
        f[3..6].copy_from_slice(w.force.as_slice());
        f[6..6 + self.n].copy_from_slice(tau);
        self.to_xi_forces(&s, &f)
    }

    /// Generalized forces `U` of rotor thrusts `u` (N, length `m`) and joint torques `tau`
    /// (length `n`): \[P\]'s `U = Rbar_b N f` for any robot.
    pub fn generalized_forces(&self, xi: &[f64], u: &[f64], tau: &[f64]) -> DofVector {
        self.generalized_forces_from_wrench(xi, &self.rotor_wrench(u), tau)
    }

    /// [`RobotModel::generalized_forces`] at the attitude whose sines and cosines `trig`
    /// holds ([`BaseTrig::of`] the same `xi`: the same bits), for a caller that has them.
    ///
    /// # Panics
    /// If `u.len() != m` or `tau.len() != n`.
    pub fn generalized_forces_at(&self, trig: &BaseTrig, u: &[f64], tau: &[f64]) -> DofVector {
        assert_eq!(tau.len(), self.n, "tau: length != number of joints");
        let w = self.rotor_wrench(u);
        let s = trig.state();
        let mut f = [0.0; MAX_DOF];
        f[..3].copy_from_slice(w.torque.as_slice());
        f[3..6].copy_from_slice(w.force.as_slice());
        f[6..6 + self.n].copy_from_slice(tau);
        self.to_xi_forces(&s, &f)
    }

    /// A [`State`] without the links' transforms (for maps of the base only): the same
    /// `R_WB` and `Q` as `rotation_zyx` and `euler_rate_matrix`, each sine and cosine
    /// computed once.
    #[inline(always)]
    fn state_base_only(&self, xi: &[f64]) -> State<1> {
        BaseTrig::of(xi).state()
    }

    /// Forward dynamics: `xi_ddot = M^-1 (U + U_ext - C xi_dot - G - D q_dot)`, with
    /// `forces = U + U_ext` (N, N m). Fails with [`SingularMassMatrix`] if `M` is not
    /// positive definite (a state that is not finite).
    pub fn forward_dynamics(
        &self,
        xi: &[f64],
        xi_dot: &[f64],
        forces: &[f64],
    ) -> Result<DofVector, SingularMassMatrix> {
        self.check(xi, "xi");
        self.check(xi_dot, "xi_dot");
        self.check(forces, "forces");
        if let Some(c) = &self.closed {
            let v8 = |v: &[f64]| Vector8::from_column_slice(v);
            let a = c.forward_dynamics(&v8(xi), &v8(xi_dot), &v8(forces))?;
            return Ok(DofVector::from_slice(a.as_slice()));
        }
        let mut out = DofVector::zeros(self.dof());
        crate::dispatch::robot_forward(self, xi, xi_dot, &Applied::Generalized(forces), &mut out)?;
        Ok(out)
    }

    /// Forward dynamics for a body wrench on the base `wrench` (the rotors', in B), joint
    /// torques `tau` (length `n`) and external generalized forces `external` (length
    /// `6 + n`): the same as [`RobotModel::forward_dynamics`] with
    /// `U + U_ext = [R f_B; Q^T tau_B; tau] + external`, as the closed form's
    /// `Model::forward_dynamics_wrench` (whose wrench is a thrust along z of B). An external
    /// wrench on the base, in B about its origin, adds to `wrench`; external forces in `xi`'s
    /// coordinates (wind, disturbances) go in `external`.
    pub fn forward_dynamics_wrench(
        &self,
        xi: &[f64],
        xi_dot: &[f64],
        wrench: &Wrench,
        tau: &[f64],
        external: &[f64],
    ) -> Result<DofVector, SingularMassMatrix> {
        if let Some(c) = &self.closed {
            self.check_wrench_inputs(xi, xi_dot, tau, external);
            return closed_form_wrench(c, xi, xi_dot, wrench, tau, external);
        }
        let mut out = DofVector::zeros(self.dof());
        self.forward_dynamics_wrench_into(xi, xi_dot, wrench, tau, external, &mut out)?;
        Ok(out)
    }

    /// [`RobotModel::forward_dynamics_wrench`] written into the caller's `out` (length
    /// `6 + n`: m/s^2, rad/s^2), without a result to copy: the same accelerations, bit for
    /// bit. On an error `out`'s entries are unspecified.
    ///
    /// # Panics
    /// If a length is not the robot's (as [`RobotModel::forward_dynamics_wrench`], and
    /// `out.len() != 6 + n`).
    #[inline(always)]
    pub fn forward_dynamics_wrench_into(
        &self,
        xi: &[f64],
        xi_dot: &[f64],
        wrench: &Wrench,
        tau: &[f64],
        external: &[f64],
        out: &mut [f64],
    ) -> Result<(), SingularMassMatrix> {
        self.check_wrench_inputs(xi, xi_dot, tau, external);
        self.check(out, "out");
        if let Some(c) = &self.closed {
            out.copy_from_slice(&closed_form_wrench(c, xi, xi_dot, wrench, tau, external)?);
            return Ok(());
        }
        let applied = Applied::Wrench(wrench, tau, external);
        crate::dispatch::robot_forward(self, xi, xi_dot, &applied, out)
    }

    /// The length checks of [`RobotModel::forward_dynamics_wrench`]'s inputs.
    #[inline(always)]
    fn check_wrench_inputs(&self, xi: &[f64], xi_dot: &[f64], tau: &[f64], external: &[f64]) {
        self.check(xi, "xi");
        self.check(xi_dot, "xi_dot");
        self.check(external, "external");
        if tau.len() != self.n {
            wrong_joint_count(tau.len(), self.n);
        }
    }

    /// The forward dynamics with storage for exactly `n + 1` links (one copy per `n`),
    /// compiled into each copy of [`crate::dispatch`]'s hot path.
    #[inline(always)]
    pub(crate) fn forward_by_links<A: Arith>(
        &self,
        xi: &[f64],
        xi_dot: &[f64],
        applied: &Applied,
        out: &mut [f64],
    ) -> Result<(), SingularMassMatrix> {
        macro_rules! by_links {
            ($($l:literal)*) => {
                match self.n + 1 {
                    $($l => self.forward::<A, $l>(xi, xi_dot, applied, out),)*
                    _ => unreachable!("at most {MAX_JOINTS} joints (validated)"),
                }
            };
        }
        by_links!(1 2 3 4 5 6 7 8 9 10 11 12 13)
    }

    /// [`RobotModel::forward_dynamics`] for `L = n + 1` links.
    #[inline(always)]
    fn forward<A: Arith, const L: usize>(
        &self,
        xi: &[f64],
        xi_dot: &[f64],
        applied: &Applied,
        out: &mut [f64],
    ) -> Result<(), SingularMassMatrix> {
        // `L - 1` joints: the lengths of the applied forces known when compiled.
        if self.axes_only {
            let s = self.state_with::<A, 1>(xi);
            let mut rhs = [0.0; MAX_DOF];
            self.applied_nu(&s, applied, L - 1, &mut rhs);
            self.aba_axes::<A, L>(&s, xi, xi_dot, &rhs, out)
        } else {
            let s = self.state_with::<A, L>(xi);
            let mut rhs = [0.0; MAX_DOF];
            self.applied_nu(&s, applied, L - 1, &mut rhs);
            self.aba::<A, L>(&s, xi_dot, &rhs, out)
        }
    }

    /// The applied forces in `nu`'s order (base torque and force in B, joint forces), for
    /// `n = self.n` joints (a constant of the caller's copy, so that the copies and the test
    /// of `external` are straight-line code).
    #[inline(always)]
    fn applied_nu<const L: usize>(
        &self,
        s: &State<L>,
        applied: &Applied,
        n: usize,
        rhs: &mut [f64; MAX_DOF],
    ) {
        debug_assert_eq!(n, self.n);
        match applied {
            Applied::Generalized(forces) => self.add_nu_forces(s, forces, rhs),
            Applied::Wrench(wrench, tau, external) => {
                rhs[..3].copy_from_slice(wrench.torque.as_slice());
                rhs[3..6].copy_from_slice(wrench.force.as_slice());
                rhs[6..6 + n].copy_from_slice(&tau[..n]);
                if any_nonzero(&external[..6 + n]) {
                    self.add_nu_forces(s, external, rhs);
                }
            }
        }
    }

    /// Link `i`'s rotation `r` and origin `o` in B and its joint's axis `a` in B, from its
    /// parent's rotation `rp` and origin `pp` in B and the joint's angle `q`, for a revolute
    /// joint about `sign e_k` of a joint frame translated only: `r = rp Rot(sign e_k, q)`
    /// (columns `k1`, `k2` of `rp` turned), `a = sign` times column `k` of `rp`, and an offset
    /// along a coordinate axis by one column ([`Offset`]); the offsets' lengths from `k`.
    #[inline(always)]
    fn link_in_b<A: Arith, T: Lane, K: Constants<T>>(
        &self,
        k: &K,
        i: usize,
        q: T,
        rp: &Matrix3<T>,
        pp: &Vector3<T>,
    ) -> (Matrix3<T>, Vector3<T>, Vector3<T>) {
        let JointAxis::Coordinate { k: ax, sign, .. } = self.joint_axis[i] else {
            unreachable!("only on robots whose joints are all about coordinate axes")
        };
        let (sq, cq) = crate::trig::sin_cos_with::<A, T>(q);
        let sign = T::splat(sign);
        let sq = sq * sign;
        let r = match ax {
            0 => turn::<A, T, 1, 2>(rp, sq, cq),
            1 => turn::<A, T, 2, 0>(rp, sq, cq),
            _ => turn::<A, T, 0, 1>(rp, sq, cq),
        };
        let a = Vector3::new(rp[(0, ax)] * sign, rp[(1, ax)] * sign, rp[(2, ax)] * sign);
        let o = match self.offset[i] {
            Offset::Along(j, d) => {
                let col = Vector3::new(rp[(0, j)], rp[(1, j)], rp[(2, j)]);
                with::axpy::<A, T>(&col, k.along(i, d), pp)
            }
            Offset::General => with::add3(pp, &with::mv::<A, T>(rp, k.origin_pos(i))),
        };
        (r, o, a)
    }

    /// The articulated-body algorithm (Featherstone 2008, sec. 7.3, with the floating base
    /// of sec. 9.2), every spatial quantity in the coordinates of the base frame B (the
    /// inertial frame that coincides with B at this instant; Featherstone's algorithm in one
    /// fixed frame, whose motion subspaces `S_i` move with their links, `S_i_dot = v_i x S_i`):
    /// the base's and joints' accelerations under the applied forces `rhs` (`nu`'s order: base
    /// torque and force in B, joint forces), then `xi_ddot = J^-1 y`,
    /// `y = nu_dot - J_dot xi_dot`. Gravity enters as the base's fictitious acceleration: the
    /// algorithm solves for `a - a_g`. **Choice:** B's coordinates rather than each link's
    /// own: the articulated inertias then add without a 6x6 transform per joint (each rigid
    /// link's inertia is moved into B once instead).
    #[inline(always)]
    fn aba<A: Arith, const L: usize>(
        &self,
        s: &State<L>,
        xi_dot: &[f64],
        rhs: &[f64; MAX_DOF],
        out: &mut [f64],
    ) -> Result<(), SingularMassMatrix> {
        let (v0, jdot) = self.base_motion(s, xi_dot);
        let base_rhs = Force {
            ang: Vector3::new(rhs[0], rhs[1], rhs[2]),
            lin: Vector3::new(rhs[3], rhs[4], rhs[5]),
        };
        // Poses of the links in B and velocities (read by the links' children), and each
        // link's terms, written once each (`None` first: only the tags are set).
        let mut frames: [Option<Frame<f64>>; L] = [None; L];
        let mut links: [Option<LinkTerms<f64>>; L] = [None; L];
        let i0 = with::inertia_mul::<A, f64>(&self.inertia[0], &v0);
        frames[0] = Some(Frame {
            r: Matrix3::identity(),
            o: Vector3::zeros(),
            v: v0,
        });
        let base_pa = with::cross_force::<A, f64>(&v0, &i0) - base_rhs;
        links[0] = Some(LinkTerms {
            s: Motion::zero(),
            c: Motion::zero(),
            ia: self.articulated[0],
            pa: base_pa,
        });
        for i in 1..L {
            let x = &s.xf[i];
            let fp = slot(&frames[self.parent[i]]);
            let r = with::mmt::<A, f64>(&fp.r, &x.rot);
            let o = fp.o + with::mv::<A, f64>(&fp.r, &x.pos);
            let a = with::mv::<A, f64>(&r, &self.axis[i]);
            let si = self.subspace_in_b::<A, f64>(i, &a, &o);
            let qd = xi_dot[5 + i];
            let vj = si.scaled(qd);
            let vi = with::motion_axpy::<A, f64>(&si, qd, &fp.v);
            let ii = with::inertia_moved::<A, f64>(&self.inertia[i], &r, &o);
            links[i] = Some(LinkTerms {
                s: si,
                c: with::cross_motion::<A, f64>(&vi, &vj),
                ia: ArticulatedInertia::from_rigid(&ii),
                pa: with::cross_force::<A, f64>(&vi, &with::inertia_mul::<A, f64>(&ii, &vi)),
            });
            frames[i] = Some(Frame { r, o, v: vi });
        }
        let ok = self.inward_and_accelerations::<A, f64, Self, L, _>(
            self, s, xi_dot, rhs, &jdot, base_pa, &mut links, out,
        );
        if ok {
            Ok(())
        } else {
            Err(SingularMassMatrix)
        }
    }

    /// [`RobotModel::aba`] for a robot whose every joint is revolute about a coordinate axis
    /// of a joint frame translated only ([`JointAxis::Coordinate`], not rotated): the same
    /// algorithm, each link's pose in B by an elementary rotation of two columns of its
    /// parent's, its axis a column of it, a joint offset along a coordinate axis by one
    /// column, a diagonal `Ibar` by three outer products. The two agree to rounding (the
    /// tests compare them on random robots). **Choice:** a copy of the outward pass rather
    /// than a branch per joint in one: measured with callgrind, the branches cost the
    /// general robots more than they saved.
    #[inline(always)]
    fn aba_axes<A: Arith, const L: usize>(
        &self,
        s: &State<1>,
        xi: &[f64],
        xi_dot: &[f64],
        rhs: &[f64; MAX_DOF],
        out: &mut [f64],
    ) -> Result<(), SingularMassMatrix> {
        if self.aba_axes_with::<A, f64, Self, L>(self, s, xi, xi_dot, rhs, out) {
            Ok(())
        } else {
            Err(SingularMassMatrix)
        }
    }

    /// [`RobotModel::aba_axes`] in the numbers `T` with the constants `k` (one robot's, or
    /// four robots' of this structure in lanes: each lane the operations of its robot's
    /// evaluation in their order): whether each lane's articulated inertias were positive
    /// definite and its result finite (where not, `out`'s lane is unspecified). Branches are
    /// on the structure only; the positive-definite tests are lane masks.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn aba_axes_with<A: Arith, T: Lane, K: Constants<T>, const L: usize>(
        &self,
        k: &K,
        s: &State<1, T>,
        xi: &[T],
        xi_dot: &[T],
        rhs: &[T],
        out: &mut [T],
    ) -> T::Mask {
        // The applied forces cut to `nu`'s length once (no bounds check per entry).
        let rhs = &rhs[..L + 5];
        let (v0, jdot) = self.base_motion(s, xi_dot);
        let base_rhs = Force {
            ang: Vector3::new(rhs[0], rhs[1], rhs[2]),
            lin: Vector3::new(rhs[3], rhs[4], rhs[5]),
        };
        // Poses of the links in B and velocities (read by the links' children), and each
        // link's terms, written once each (`None` first: only the tags are set, not arrays of
        // zeros or of copies of the base's inertia).
        let mut frames: [Option<Frame<T>>; L] = [None; L];
        let mut links: [Option<LinkTerms<T>>; L] = [None; L];
        let i0 = with::inertia_mul::<A, T>(k.inertia(0), &v0);
        frames[0] = Some(Frame {
            r: with::identity3(),
            o: with::zero3(),
            v: v0,
        });
        let base_pa = with::force_sub(&with::cross_force::<A, T>(&v0, &i0), &base_rhs);
        if T::SCALAR {
            links[0] = Some(LinkTerms {
                s: with::zero_motion(),
                c: with::zero_motion(),
                ia: *k.articulated_base(),
                pa: base_pa,
            });
        }
        for i in 1..L {
            let fp = slot(&frames[self.parent[i]]);
            let (r, o, a) = self.link_in_b::<A, T, K>(k, i, xi[5 + i], &fp.r, &fp.o);
            let si = self.subspace_in_b::<A, T>(i, &a, &o);
            let qd = xi_dot[5 + i];
            let vj = with::scaled(&si, qd);
            let vi = with::motion_axpy::<A, T>(&si, qd, &fp.v);
            let ii = if self.ibar_diagonal[i] {
                with::inertia_moved_diagonal::<A, T>(k.inertia(i), self.h_axis[i], &r, &o)
            } else {
                with::inertia_moved::<A, T>(k.inertia(i), &r, &o)
            };
            let c = with::cross_motion::<A, T>(&vi, &vj);
            let hi = with::inertia_mul::<A, T>(&ii, &vi);
            links[i] = Some(LinkTerms {
                s: si,
                c,
                pa: with::cross_force::<A, T>(&vi, &hi),
                ia: with::articulated(&ii),
            });
            frames[i] = Some(Frame { r, o, v: vi });
        }
        self.inward_and_accelerations::<A, T, K, L, 1>(
            k, s, xi_dot, rhs, &jdot, base_pa, &mut links, out,
        )
    }

    /// Joint `i`'s motion subspace in B from its axis `a` and its origin `o` in B (m):
    /// `[a; o x a]` for a revolute joint, `[0; a]` for a prismatic one.
    #[inline(always)]
    fn subspace_in_b<A: Arith, T: Lane>(
        &self,
        i: usize,
        a: &Vector3<T>,
        o: &Vector3<T>,
    ) -> Motion<T> {
        match self.kind[i] {
            JointKind::Revolute => Motion {
                ang: *a,
                lin: with::cross::<A, T>(o, a),
            },
            JointKind::Prismatic => Motion {
                ang: with::zero3(),
                lin: *a,
            },
        }
    }

    /// The articulated-body algorithm's inward pass (each joint's articulated inertia and bias
    /// force folded into its parent's) and its outward pass of accelerations, after
    /// [`RobotModel::aba`]'s or [`RobotModel::aba_axes`]'s outward pass of poses, motion
    /// subspaces, velocity products, rigid inertias and bias forces (`links`, and the base's
    /// bias force `base_pa`): one copy of both
    /// passes for the two. Whether each lane's joint and base inertias were positive definite
    /// and its base acceleration finite (one `f64` returns at the first failure; lanes go on,
    /// the failed lanes' numbers unused).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn inward_and_accelerations<
        A: Arith,
        T: Lane,
        K: Constants<T>,
        const L: usize,
        const S: usize,
    >(
        &self,
        k: &K,
        s: &State<S, T>,
        xi_dot: &[T],
        rhs: &[T],
        jdot: &Motion<T>,
        mut base_pa: Force<T>,
        links: &mut [Option<LinkTerms<T>>; L],
        out: &mut [T],
    ) -> T::Mask {
        // Four lanes' base terms apart ([`fold_into`]); one `f64`'s in its slot (measured
        // with callgrind: the base apart cost the scalar code some 100 instructions).
        let mut base_ia: Option<ArticulatedInertia<T>> = None;
        let mut u = [T::zero(); L];
        let mut inv_d = [T::zero(); L];
        // One `f64` keeps `U_i` and the links' accelerations in arrays of their own; four
        // lanes in the places of terms not read after them (`LinkTerms`): measured with
        // callgrind, each way is the fewer instructions for its numbers.
        let mut uv = [with::zero_force::<T>(); L];
        // Four lanes test their pivots after the pass (`dv`), not in it: a lane mask carried
        // through the loop had the pass computed in halves of the lanes.
        let mut dv = [T::one(); L];
        let mut ok = T::gt_zero(T::one());
        for i in (1..L).rev() {
            let p = self.parent[i];
            // The parent (`p < i`) and the link, borrowed apart: the link's articulated
            // inertia updated in place (it is not read again).
            let (parent, li) = parent_and_link(links, i, p);
            let ui = with::articulated_mul_add::<A, T>(&li.ia, &li.s, &with::zero_force());
            let d = with::power::<A, T>(&li.s, &ui);
            if T::SCALAR {
                ok = T::and(ok, d.gt_zero());
                if !T::all(ok) {
                    return ok;
                }
            } else {
                dv[i] = d;
            }
            let kd = T::one() / d;
            let qd = xi_dot[5 + i];
            u[i] = A::mul_add(-k.damping(i), qd, rhs[5 + i]) - with::power::<A, T>(&li.s, &li.pa);
            // The folded inertia as a value (not written back into the link's slot: it is
            // read twice here and never again).
            let mut ia = li.ia;
            with::sub_rank_one::<A, T>(&mut ia, &ui, kd);
            let pa_i = with::articulated_mul_add::<A, T>(&ia, &li.c, &li.pa);
            let uk = u[i] * kd;
            let f = Force {
                ang: with::axpy::<A, T>(&ui.ang, uk, &pa_i.ang),
                lin: with::axpy::<A, T>(&ui.lin, uk, &pa_i.lin),
            };
            fold_into(k, parent, (&mut base_ia, &mut base_pa), &ia, &f);
            if T::SCALAR {
                uv[i] = ui;
            } else {
                // The link's bias force is not read again: its place keeps `U_i`.
                li.pa = ui;
            }
            inv_d[i] = kd;
        }
        if !T::SCALAR {
            for d in &dv[1..] {
                ok = T::and(ok, d.gt_zero());
            }
        }
        let (a0, ok0) = if T::SCALAR {
            let l0 = slot(&links[0]);
            solve6::<A, T>(&l0.ia, &l0.pa)
        } else {
            solve6::<A, T>(base_ia.as_ref().unwrap_or(k.articulated_base()), &base_pa)
        };
        let ok = T::and(ok, ok0);
        if T::SCALAR && !T::all(ok) {
            return ok;
        }
        let mut a = [with::zero_motion::<T>(); L];
        if T::SCALAR {
            a[0] = a0;
        }
        let (base, joints) = out.split_at_mut(6);
        let joints = &mut joints[..L - 1];
        for i in 1..L {
            let p = self.parent[i];
            let ap = match p {
                _ if T::SCALAR => a[p],
                0 => a0,
                _ => slot(&links[p]).c,
            };
            let li = slot_mut(&mut links[i]);
            let ai = with::motion_add(&ap, &li.c);
            let ui = if T::SCALAR { &uv[i] } else { &li.pa };
            let qdd = (u[i] - with::power::<A, T>(&ai, ui)) * inv_d[i];
            joints[i - 1] = qdd;
            let a_i = with::motion_axpy::<A, T>(&li.s, qdd, &ai);
            if T::SCALAR {
                a[i] = a_i;
            } else {
                // The velocity product is not read again: its place keeps the acceleration.
                li.c = a_i;
            }
        }
        base_xi_ddot(k, s, &a0, jdot, base);
        ok
    }
}

/// One link's terms of the articulated-body algorithm, from its outward pass: its motion
/// subspace `S_i` and velocity product `c_i = v_i x v_J` in B, its articulated inertia
/// (the rigid one, then folded) and its bias force (the same). **Choice:** the inward pass
/// leaves `U_i = IA_i S_i` in `pa` and the accelerations' pass the link's acceleration in
/// `c` (each in the place of a term not read after it), rather than in arrays of their own
/// zeroed first. Four lanes leave the base's slot empty (its terms apart: no copy of its
/// constant inertia, no zeros written for its unread subspace and velocity product).
#[derive(Clone, Copy)]
pub(super) struct LinkTerms<T: nalgebra::Scalar> {
    s: Motion<T>,
    c: Motion<T>,
    ia: ArticulatedInertia<T>,
    pa: Force<T>,
}

/// A link's pose in B (rotation `r`, origin `o`, m) and its velocity `v`, from the
/// outward pass (read by its children).
#[derive(Clone, Copy)]
struct Frame<T: nalgebra::Scalar> {
    r: Matrix3<T>,
    o: Vector3<T>,
    v: Motion<T>,
}

/// Link `i`'s parent `p < i` (`None` for four lanes' base, which has no slot: its terms
/// are apart) and link `i`, borrowed apart.
#[inline(always)]
fn parent_and_link<T: Lane, const L: usize>(
    links: &mut [Option<LinkTerms<T>>; L],
    i: usize,
    p: usize,
) -> (Option<&mut LinkTerms<T>>, &mut LinkTerms<T>) {
    let (head, tail) = links.split_at_mut(i);
    if T::SCALAR {
        (Some(slot_mut(&mut head[p])), slot_mut(&mut tail[0]))
    } else {
        (head[p].as_mut(), slot_mut(&mut tail[0]))
    }
}

/// A link's folded articulated inertia `ia` and bias force `f` added into its parent's
/// terms (`parent`), or into the base's terms apart (`None`: four lanes' base), whose
/// inertia is the constants' until a first child is folded into it.
#[inline(always)]
fn fold_into<T: Lane, K: Constants<T>>(
    k: &K,
    parent: Option<&mut LinkTerms<T>>,
    base: (&mut Option<ArticulatedInertia<T>>, &mut Force<T>),
    ia: &ArticulatedInertia<T>,
    f: &Force<T>,
) {
    let (base_ia, base_pa) = base;
    let (ppa, pia) = match parent {
        Some(q) => (&mut q.pa, Some(&mut q.ia)),
        None => (base_pa, None),
    };
    ppa.ang = with::add3(&ppa.ang, &f.ang);
    ppa.lin = with::add3(&ppa.lin, &f.lin);
    match (pia, base_ia) {
        (Some(q), _) => with::articulated_add_assign(q, ia),
        (None, Some(b)) => with::articulated_add_assign(b, ia),
        (None, b) => *b = Some(with::articulated_sum(k.articulated_base(), ia)),
    }
}

/// The value of a slot the passes have written (links in order, parents first).
#[inline(always)]
fn slot<V>(s: &Option<V>) -> &V {
    match s {
        Some(v) => v,
        None => unreachable!("a link's slot is written before it is read"),
    }
}

/// [`slot`], to update.
#[inline(always)]
fn slot_mut<V>(s: &mut Option<V>) -> &mut V {
    match s {
        Some(v) => v,
        None => unreachable!("a link's slot is written before it is read"),
    }
}

/// The base's `xi_ddot = [R_WB y_v; Q^-1 y_w]` from the algorithm's `a0` (which solves
/// for `a - a_g`, `a_g = -R^T (0, 0, g)` in B), `y = a0 + a_g - J_dot xi_dot`.
#[inline(always)]
fn base_xi_ddot<T: Lane, K: Constants<T>, const L: usize>(
    k: &K,
    s: &State<L, T>,
    a0: &Motion<T>,
    jdot: &Motion<T>,
    out: &mut [T],
) {
    let z = T::zero();
    let g = with::tr_mul_plain(&s.r, &Vector3::new(z, z, k.gravity()));
    let y_w = with::sub3(&a0.ang, &jdot.ang);
    let y_v = with::sub3(&with::sub3(&a0.lin, &g), &jdot.lin);
    let pdd = with::mul_plain(&s.r, &y_v);
    let edd = with::mul_plain(&q_inverse(s.trig), &y_w);
    out[..3].copy_from_slice(&[pdd.x, pdd.y, pdd.z]);
    out[3..6].copy_from_slice(&[edd.x, edd.y, edd.z]);
}

impl State<1, crate::lanes::F64x4> {
    /// Lane `l`'s state, as one robot's (written out: `nalgebra`'s `map` ran out of line).
    #[inline(always)]
    pub(super) fn lane(&self, l: usize) -> State<1> {
        let (mut r, mut q) = ([[0.0; 3]; 3], [[0.0; 3]; 3]);
        for j in 0..3 {
            for i in 0..3 {
                r[j][i] = self.r[(i, j)].0[l];
                q[j][i] = self.q[(i, j)].0[l];
            }
        }
        let t = &self.trig;
        State {
            r: with::mat3(r),
            q: with::mat3(q),
            trig: [t[0].0[l], t[1].0[l], t[2].0[l], t[3].0[l]],
            xf: [Transform {
                rot: with::identity3(),
                pos: with::zero3(),
            }],
        }
    }
}

/// The base's rotation `R_WB`, `Q` and the sines and cosines of its angles at `xi` (in the
/// numbers `T`, over the arithmetic `A`), the links' transforms the identity.
#[inline(always)]
pub(super) fn base_state<A: Arith, T: Lane + crate::Real, const L: usize>(xi: &[T]) -> State<L, T> {
    // The crate's inline table-driven `(sin x, cos x)` (within 2 ulp of the C library's; it
    // defers to the C library for `|x| > 8192`).
    let (sf, cf) = crate::trig::sin_cos_with::<A, T>(xi[3]);
    let (st, ct) = crate::trig::sin_cos_with::<A, T>(xi[4]);
    let (sp, cp) = crate::trig::sin_cos_with::<A, T>(xi[5]);
    State {
        r: rotation_zyx_sc(sf, cf, st, ct, sp, cp),
        q: euler_rate_matrix_sc(sf, cf, st, ct),
        trig: [sf, cf, st, ct],
        xf: [Transform {
            rot: with::identity3(),
            pos: with::zero3(),
        }; L],
    }
}

/// The sines and cosines of a base attitude's Euler angles `phi`, `theta`, `psi` (each by
/// `f64::sin_cos`, as `rotation_zyx`): computed once for the maps of one step that need them
/// ([`BaseTrig::rotation`], [`RobotModel::generalized_forces_at`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseTrig {
    /// `(sin phi, cos phi)`.
    pub phi: (f64, f64),
    /// `(sin theta, cos theta)`.
    pub theta: (f64, f64),
    /// `(sin psi, cos psi)`.
    pub psi: (f64, f64),
}

impl BaseTrig {
    /// The sines and cosines of `xi[3..6]`.
    ///
    /// # Panics
    /// If `xi.len() < 6`.
    #[inline]
    pub fn of(xi: &[f64]) -> BaseTrig {
        BaseTrig {
            phi: xi[3].sin_cos(),
            theta: xi[4].sin_cos(),
            psi: xi[5].sin_cos(),
        }
    }

    /// `R_WB`: the same bits as `rotation_zyx(phi, theta, psi)`.
    #[inline]
    pub fn rotation(&self) -> Matrix3<f64> {
        let ((sf, cf), (st, ct), (sp, cp)) = (self.phi, self.theta, self.psi);
        rotation_zyx_sc(sf, cf, st, ct, sp, cp)
    }

    /// The base's [`State`] without the links' transforms.
    #[inline(always)]
    fn state(&self) -> State<1> {
        let ((sf, cf), (st, ct)) = (self.phi, self.theta);
        State {
            r: self.rotation(),
            q: euler_rate_matrix_sc(sf, cf, st, ct),
            trig: [sf, cf, st, ct],
            xf: [Transform::identity(); 1],
        }
    }
}

/// Whether any entry of `v` is not zero (`-0` is zero, NaN is not): the OR of the entries'
/// bits but the sign, with no branch per entry.
#[inline(always)]
pub(super) fn any_nonzero(v: &[f64]) -> bool {
    v.iter().fold(0u64, |acc, e| acc | (e.to_bits() << 1)) != 0
}

/// The panic of a slice whose length is not `6 + n` (out of the callers' hot paths: their
/// check is one compare and a jump).
#[cold]
#[inline(never)]
#[track_caller]
fn wrong_length(what: &str, len: usize, dof: usize) -> ! {
    panic!("{what}: length {len} != 6 + n = {dof}")
}

/// The panic of joint torques whose length is not `n`.
#[cold]
#[inline(never)]
#[track_caller]
fn wrong_joint_count(len: usize, n: usize) -> ! {
    panic!("tau: length {len} != number of joints {n}")
}

/// `m Rot(e_k, q)` from `(sin q, cos q)`, `(k, K1, K2)` a cyclic order of `(0, 1, 2)`:
/// column `k` of `m` as it is, columns `K1` and `K2` turned.
#[inline(always)]
fn turn<A: Arith, T: Lane, const K1: usize, const K2: usize>(
    m: &Matrix3<T>,
    sq: T,
    cq: T,
) -> Matrix3<T> {
    let mut r = *m;
    for row in 0..3 {
        let (x1, x2) = (m[(row, K1)], m[(row, K2)]);
        r[(row, K1)] = A::mul_add(x2, sq, x1 * cq);
        r[(row, K2)] = A::mul_add(x2, cq, -(x1 * sq));
    }
    r
}

/// `a = -IA^-1 p` for the base's articulated inertia `IA = [[A, B], [B^T, C]]`, by its
/// Cholesky factor in 3x3 blocks, `L = [[L_A, 0], [W, L_S]]` with `L_A L_A^T = A`,
/// `W = B^T L_A^-T` and `L_S L_S^T = C - W W^T`, and two block triangular solves, written
/// out over the arithmetic `A`; with whether (per lane) `IA` is positive definite and the
/// result finite (where not, the result is unspecified). **Choice:** not `nalgebra`'s
/// `Cholesky` (the same factorization, to rounding): written out, without its generic loops
/// and storage moves, it costs a fraction.
#[inline(always)]
fn solve6<A: Arith, T: Lane>(ia: &ArticulatedInertia<T>, p: &Force<T>) -> (Motion<T>, T::Mask) {
    // Plain loops over arrays (no closures handed to generic constructors, which are not
    // inlined into the copy built for FMA and would call a software `fma`).
    let (la, ok) = Chol3::new::<A>(&ia.a);
    if T::SCALAR && !T::all(ok) {
        return (with::zero_motion(), ok);
    }
    // W^T = L_A^-1 B, column by column: w[r] is row r of W (column r of W^T).
    let mut w = [[T::zero(); 3]; 3];
    for (r, wr) in w.iter_mut().enumerate() {
        *wr = la.forward::<A>([ia.b[(0, r)], ia.b[(1, r)], ia.b[(2, r)]]);
    }
    let mut s = with::zeros3::<T>();
    for i in 0..3 {
        for j in 0..3 {
            s[(i, j)] = A::mul_add(
                -w[i][2],
                w[j][2],
                A::mul_add(
                    -w[i][1],
                    w[j][1],
                    A::mul_add(-w[i][0], w[j][0], ia.c[(i, j)]),
                ),
            );
        }
    }
    let (ls, ok_s) = Chol3::new::<A>(&s);
    let ok = T::and(ok, ok_s);
    if T::SCALAR && !T::all(ok) {
        return (with::zero_motion(), ok);
    }
    let y1 = la.forward::<A>([-p.ang.x, -p.ang.y, -p.ang.z]);
    let b = [-p.lin.x, -p.lin.y, -p.lin.z];
    let mut b2 = [T::zero(); 3];
    for i in 0..3 {
        b2[i] = A::mul_add(
            -w[i][2],
            y1[2],
            A::mul_add(-w[i][1], y1[1], A::mul_add(-w[i][0], y1[0], b[i])),
        );
    }
    let x2 = ls.backward::<A>(ls.forward::<A>(b2));
    let mut r1 = [T::zero(); 3];
    for i in 0..3 {
        r1[i] = A::mul_add(
            -w[2][i],
            x2[2],
            A::mul_add(-w[1][i], x2[1], A::mul_add(-w[0][i], x2[0], y1[i])),
        );
    }
    let x1 = la.backward::<A>(r1);
    let fin = |v: [T; 3]| {
        let m = |k: usize| v[k].abs_le(f64::MAX);
        T::and(T::and(m(0), m(1)), m(2))
    };
    let finite = T::and(ok, T::and(fin(x1), fin(x2)));
    let a = Motion {
        ang: Vector3::new(x1[0], x1[1], x1[2]),
        lin: Vector3::new(x2[0], x2[1], x2[2]),
    };
    (a, finite)
}

/// `sqrt(x)`, and whether `x > 0` (per lane).
#[inline(always)]
fn root<T: Lane>(x: T) -> (T, T::Mask) {
    (x.sqrt(), x.gt_zero())
}

/// The Cholesky factor `L` (lower) of a symmetric positive definite 3x3 matrix, with the
/// reciprocals of its diagonal.
struct Chol3<T: Lane> {
    l: [[T; 3]; 3],
    inv: [T; 3],
}

impl<T: Lane> Chol3<T> {
    /// The factor of `m` (its lower triangle read), and whether (per lane) `m` is positive
    /// definite (where not, the factor is unspecified).
    #[inline(always)]
    fn new<A: Arith>(m: &Matrix3<T>) -> (Chol3<T>, T::Mask) {
        let z = T::zero();
        let fail = |ok| {
            let c = Chol3 {
                l: [[z; 3]; 3],
                inv: [z; 3],
            };
            (c, ok)
        };
        let (l00, ok) = root(m[(0, 0)]);
        if T::SCALAR && !T::all(ok) {
            return fail(ok);
        }
        let i0 = T::one() / l00;
        let (l10, l20) = (m[(1, 0)] * i0, m[(2, 0)] * i0);
        let (l11, ok1) = root(A::mul_add(-l10, l10, m[(1, 1)]));
        let ok = T::and(ok, ok1);
        if T::SCALAR && !T::all(ok) {
            return fail(ok);
        }
        let i1 = T::one() / l11;
        let l21 = A::mul_add(-l20, l10, m[(2, 1)]) * i1;
        let (l22, ok2) = root(A::mul_add(-l21, l21, A::mul_add(-l20, l20, m[(2, 2)])));
        let ok = T::and(ok, ok2);
        if T::SCALAR && !T::all(ok) {
            return fail(ok);
        }
        let c = Chol3 {
            l: [[l00, z, z], [l10, l11, z], [l20, l21, l22]],
            inv: [i0, i1, T::one() / l22],
        };
        (c, ok)
    }

    /// `L^-1 b`.
    #[inline(always)]
    fn forward<A: Arith>(&self, b: [T; 3]) -> [T; 3] {
        let (l, k) = (&self.l, &self.inv);
        let y0 = b[0] * k[0];
        let y1 = A::mul_add(-l[1][0], y0, b[1]) * k[1];
        let y2 = A::mul_add(-l[2][1], y1, A::mul_add(-l[2][0], y0, b[2])) * k[2];
        [y0, y1, y2]
    }

    /// `L^-T y`.
    #[inline(always)]
    fn backward<A: Arith>(&self, y: [T; 3]) -> [T; 3] {
        let (l, k) = (&self.l, &self.inv);
        let x2 = y[2] * k[2];
        let x1 = A::mul_add(-l[2][1], x2, y[1]) * k[1];
        let x0 = A::mul_add(-l[1][0], x1, A::mul_add(-l[2][0], x2, y[0])) * k[0];
        [x0, x1, x2]
    }
}

/// [`RobotModel::forward_dynamics_wrench`] by the closed form: its hot path for a thrust
/// along z of B, else its generalized forces.
fn closed_form_wrench(
    c: &Model,
    xi: &[f64],
    xi_dot: &[f64],
    wrench: &Wrench,
    tau: &[f64],
    external: &[f64],
) -> Result<DofVector, SingularMassMatrix> {
    let v8 = |v: &[f64]| Vector8::from_column_slice(v);
    let (x, v, ext) = (v8(xi), v8(xi_dot), v8(external));
    let a = if wrench.force.x == 0.0 && wrench.force.y == 0.0 {
        let w = BodyWrench {
            thrust: wrench.force.z,
            torque: wrench.torque,
        };
        c.forward_dynamics_wrench(&x, &v, &w, [tau[0], tau[1]], &ext)?
    } else {
        let r = rotation_zyx(xi[3], xi[4], xi[5]);
        let q = euler_rate_matrix(xi[3], xi[4]);
        let (f, t) = (r * wrench.force, q.tr_mul(&wrench.torque));
        let u = Vector8::from_column_slice(&[f.x, f.y, f.z, t.x, t.y, t.z, tau[0], tau[1]]);
        c.forward_dynamics(&x, &v, &(u + ext))?
    };
    Ok(DofVector::from_slice(a.as_slice()))
}

/// The applied forces of a forward dynamics.
pub(crate) enum Applied<'a> {
    /// Generalized forces `U + U_ext`.
    Generalized(&'a [f64]),
    /// A body wrench, joint torques and external generalized forces.
    Wrench(&'a Wrench, &'a [f64], &'a [f64]),
}

/// `Q^-1` from `[sin phi, cos phi, sin theta, cos theta]` (singular at `cos theta = 0`).
#[inline(always)]
fn q_inverse<T: Lane>(t: [T; 4]) -> Matrix3<T> {
    let [sf, cf, st, ct] = t;
    let (o, z) = (T::one(), T::zero());
    let (tt, sec) = (st / ct, o / ct);
    with::mat3([[o, z, z], [sf * tt, cf, sf * sec], [cf * tt, -sf, cf * sec]])
}

/// Poses, velocities and the quantities built from them.
impl RobotModel {
    /// The pose in W of every link's frame (`links[i]` at index `i`; entries past the last
    /// link are the identity).
    pub fn link_poses(&self, xi: &[f64]) -> [Isometry3<f64>; MAX_LINKS] {
        self.check(xi, "xi");
        let s: State = self.state(xi);
        let (rw, pw) = self.world_frames(&s, xi);
        std::array::from_fn(|i| {
            Isometry3::from_parts(
                Translation3::from(pw[i]),
                UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rw[i])),
            )
        })
    }

    /// Rotations and origins in W of the links' frames.
    fn world_frames(
        &self,
        s: &State,
        xi: &[f64],
    ) -> ([Matrix3<f64>; MAX_LINKS], [Vector3<f64>; MAX_LINKS]) {
        let mut rw = [Matrix3::identity(); MAX_LINKS];
        let mut pw = [Vector3::zeros(); MAX_LINKS];
        rw[0] = s.r;
        pw[0] = Vector3::new(xi[0], xi[1], xi[2]);
        for i in 1..=self.n {
            let p = self.parent[i];
            pw[i] = pw[p] + rw[p] * s.xf[i].pos;
            rw[i] = rw[p] * s.xf[i].rot.transpose();
        }
        (rw, pw)
    }

    /// The links' spatial velocities in their own frames.
    fn link_velocities(&self, s: &State, xi_dot: &[f64]) -> [Motion; MAX_LINKS] {
        let (v0, _) = self.base_motion(s, xi_dot);
        let mut v = [Motion::zero(); MAX_LINKS];
        v[0] = v0;
        for i in 1..=self.n {
            v[i] = s.xf[i].apply_motion(&v[self.parent[i]]) + self.subspace(i, xi_dot[5 + i]);
        }
        v
    }

    /// Kinetic energy `1/2 sum v_i . I_i v_i` over the links (J); equals
    /// `1/2 xi_dot^T M xi_dot`.
    pub fn kinetic_energy(&self, xi: &[f64], xi_dot: &[f64]) -> f64 {
        self.check(xi, "xi");
        self.check(xi_dot, "xi_dot");
        let s: State = self.state(xi);
        let v = self.link_velocities(&s, xi_dot);
        (0..=self.n)
            .map(|i| 0.5 * v[i].dot(&self.inertia[i].mul_motion(&v[i])))
            .sum()
    }

    /// Potential energy `sum m g z_c` over the links and the payload (J).
    pub fn potential_energy(&self, xi: &[f64]) -> f64 {
        self.centre_of_mass(xi).z * self.total_mass * self.gravity
    }

    /// Centre of mass of the whole robot, payload included, in W (m).
    pub fn centre_of_mass(&self, xi: &[f64]) -> Vector3<f64> {
        self.check(xi, "xi");
        let s: State = self.state(xi);
        let (rw, pw) = self.world_frames(&s, xi);
        let mut sum = Vector3::zeros();
        for i in 0..=self.n {
            sum += pw[i] * self.inertia[i].mass + rw[i] * self.inertia[i].h;
        }
        sum / self.total_mass
    }

    /// The total spatial momentum in W about W's origin: (angular, linear).
    fn momentum_w(&self, xi: &[f64], xi_dot: &[f64]) -> (Vector3<f64>, Vector3<f64>) {
        self.check(xi, "xi");
        self.check(xi_dot, "xi_dot");
        let s: State = self.state(xi);
        let (rw, pw) = self.world_frames(&s, xi);
        let v = self.link_velocities(&s, xi_dot);
        let (mut ang, mut lin) = (Vector3::zeros(), Vector3::zeros());
        for i in 0..=self.n {
            let h = self.inertia[i].mul_motion(&v[i]);
            let l = rw[i] * h.lin;
            lin += l;
            ang += rw[i] * h.ang + pw[i].cross(&l);
        }
        (ang, lin)
    }

    /// Total linear momentum in W (kg m/s).
    pub fn linear_momentum(&self, xi: &[f64], xi_dot: &[f64]) -> Vector3<f64> {
        self.momentum_w(xi, xi_dot).1
    }

    /// Angular momentum about the robot's centre of mass, in W (kg m^2/s).
    pub fn angular_momentum(&self, xi: &[f64], xi_dot: &[f64]) -> Vector3<f64> {
        let (ang, lin) = self.momentum_w(xi, xi_dot);
        ang - self.centre_of_mass(xi).cross(&lin)
    }

    /// Pose of the end-effector frame in W.
    pub fn end_effector_pose(&self, xi: &[f64]) -> Isometry3<f64> {
        self.check(xi, "xi");
        let s: State = self.state(xi);
        let (rw, pw) = self.world_frames(&s, xi);
        let (r, p) = self.ee_frame(&rw, &pw);
        Isometry3::from_parts(
            Translation3::from(p),
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)),
        )
    }

    fn ee_frame(
        &self,
        rw: &[Matrix3<f64>; MAX_LINKS],
        pw: &[Vector3<f64>; MAX_LINKS],
    ) -> (Matrix3<f64>, Vector3<f64>) {
        let l = self.ee_link;
        (rw[l] * self.ee_rot, pw[l] + rw[l] * self.ee_pos)
    }

    /// The end effector's Jacobian `(6 x (6 + n))`: `[v; w] = J xi_dot`, the velocity of the
    /// end effector's origin (rows 0-2, m/s) and its angular velocity (rows 3-5, rad/s), in W.
    pub fn end_effector_jacobian(&self, xi: &[f64]) -> DofMatrix {
        self.check(xi, "xi");
        let s: State = self.state(xi);
        let (rw, pw) = self.world_frames(&s, xi);
        let (_, pe) = self.ee_frame(&rw, &pw);
        let mut j = DofMatrix::zeros(6, self.dof());
        let rq = s.r * s.q;
        let d = pe - pw[0];
        let lin = -(skew(&d) * rq);
        for r in 0..3 {
            j[(r, r)] = 1.0;
            for c in 0..3 {
                j[(r, 3 + c)] = lin[(r, c)];
                j[(3 + r, 3 + c)] = rq[(r, c)];
            }
        }
        let mut i = self.ee_link;
        while i != 0 {
            let a = rw[i] * self.axis[i];
            let (v, w) = match self.kind[i] {
                JointKind::Revolute => (a.cross(&(pe - pw[i])), a),
                JointKind::Prismatic => (a, Vector3::zeros()),
            };
            for r in 0..3 {
                j[(r, 5 + i)] = v[r];
                j[(3 + r, 5 + i)] = w[r];
            }
            i = self.parent[i];
        }
        j
    }

    /// The end effector's pose and velocity in W.
    pub fn end_effector_state(&self, xi: &[f64], xi_dot: &[f64]) -> EndEffectorState {
        self.check(xi_dot, "xi_dot");
        let j = self.end_effector_jacobian(xi);
        let v = j.mul_vec(xi_dot);
        EndEffectorState {
            pose: self.end_effector_pose(xi),
            velocity: Vector3::new(v[0], v[1], v[2]),
            angular_velocity: Vector3::new(v[3], v[4], v[5]),
        }
    }
}

/// The unit vector `e_j` of length `d`.
fn unit(d: usize, j: usize) -> DofVector {
    let mut e = DofVector::zeros(d);
    e[j] = 1.0;
    e
}
