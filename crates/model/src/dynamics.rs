//! The Euler-Lagrange model, \[P\] eq. (2): `B(xi) xi_ddot + C(xi, xi_dot) xi_dot + G(xi) = U + U_ext`.
//!
//! Two independent formulations live here and are cross-checked by the tests:
//! - [`Model::mass_matrix`] and [`Model::coriolis_matrix`]: `B` as the sum over the bodies of
//!   `m J_P^T J_P + J_O^T R I R^T J_O`, and `C` from the Christoffel symbols of `B`, with the
//!   derivatives of `B` taken exactly by forward-mode automatic differentiation ([`Dual`]);
//! - [`Model::bias_forces`]: `C xi_dot` computed directly, Newton-Euler style, as
//!   `sum J_P^T m (J_P_dot xi_dot) + J_O^T (I (J_O_dot xi_dot) + w x I w)`. This is the fast path
//!   used by the simulation and the controllers (a few hundred flops, no allocation).

use crate::actuation::BodyWrench;
use crate::arith::Arith;
use crate::kinematics::{euler_rate_matrix, rotation_zyx, ArmGeometry, ArmPoint, ArmPoints, Jac35};
use crate::lanes::{F64x4, Lane};
use crate::params::{Mat3Rows, Params};
use crate::real::{Dual, Real};
use crate::trig::sin_cos_with;
use nalgebra::{
    ArrayStorage, Matrix2, Matrix3, Matrix3x2, Matrix5, SMatrix, SVector, Vector2, Vector3,
};

/// A vector of the 8 generalized coordinates (or velocities, forces), in the order
/// `[x, y, z, phi, theta, psi, eta1, eta2]` (\[P\] eq. (1)).
pub type Vector8 = SVector<f64, 8>;
/// An 8x8 matrix over the generalized coordinates.
pub type Matrix8 = SMatrix<f64, 8, 8>;

/// Indices of the coordinates in `xi`.
pub mod idx {
    /// x (m).
    pub const X: usize = 0;
    /// y (m).
    pub const Y: usize = 1;
    /// z (m).
    pub const Z: usize = 2;
    /// Roll phi (rad).
    pub const PHI: usize = 3;
    /// Pitch theta (rad).
    pub const THETA: usize = 4;
    /// Yaw psi (rad).
    pub const PSI: usize = 5;
    /// Joint 1 eta1 (rad).
    pub const ETA1: usize = 6;
    /// Joint 2 eta2 (rad).
    pub const ETA2: usize = 7;
    /// Names of the coordinates, in order.
    pub const NAMES: [&str; 8] = ["x", "y", "z", "phi", "theta", "psi", "eta1", "eta2"];
    /// Units of the coordinates, in order.
    pub const UNITS: [&str; 8] = ["m", "m", "m", "rad", "rad", "rad", "rad", "rad"];
}

/// A rigid body carried by the arm: mass, inertia about its centre of mass in its own frame.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ArmBody {
    mass: f64,
    inertia: Matrix3<f64>,
}

/// The immutable model of one vehicle: parameters, derived constants and the payload mass.
///
/// Build it once per run ([`Model::new`]); every evaluation is allocation-free.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    params: Params,
    geometry: ArmGeometry,
    base_mass: f64,
    base_inertia: Matrix3<f64>,
    links: [ArmBody; 2],
    payload_mass: f64,
    total_mass: f64,
    gravity: f64,
    /// The hot path's constants, as it reads them (taking them from the fields above there
    /// costs 4 % more instructions per run).
    hot: HotModel<f64>,
}

/// A link's inertia about its centre of mass, `I` (kg m^2), ready to be turned about `y`:
/// `Ry(a) I Ry(a)^T` in closed form, from the half sum and half difference of `I_xx`, `I_zz`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct LinkInertia<L: Lane = f64> {
    /// `(I_xx + I_zz) / 2`.
    h: L,
    /// `(I_xx - I_zz) / 2`.
    k: L,
    /// `I_yy`, unchanged by a turn about `y`.
    yy: L,
    /// `I_xy`.
    xy: L,
    /// `I_xz`.
    xz: L,
    /// `I_yz`.
    yz: L,
}

impl LinkInertia {
    /// From a symmetric inertia (its lower triangle is read).
    fn new(i: &Matrix3<f64>) -> LinkInertia {
        LinkInertia {
            h: 0.5 * (i[(0, 0)] + i[(2, 2)]),
            k: 0.5 * (i[(0, 0)] - i[(2, 2)]),
            yy: i[(1, 1)],
            xy: i[(1, 0)],
            xz: i[(2, 0)],
            yz: i[(2, 1)],
        }
    }

    /// The inertias of four links in lanes.
    fn lanes(l: [&LinkInertia; 4]) -> LinkInertia<F64x4> {
        LinkInertia {
            h: gather(l, |v| v.h),
            k: gather(l, |v| v.k),
            yy: gather(l, |v| v.yy),
            xy: gather(l, |v| v.xy),
            xz: gather(l, |v| v.xz),
            yz: gather(l, |v| v.yz),
        }
    }
}

impl<L: Lane> LinkInertia<L> {
    /// Lower triangle `[00, 10, 20, 11, 21, 22]` of `Ry(a) I Ry(a)^T` from `c = cos a`,
    /// `s = sin a`, with `cos 2a = c^2 - s^2`, `sin 2a = 2 c s`, in the arithmetic `K`.
    #[inline(always)]
    fn rotated<K: Arith>(&self, c: L, s: L) -> [L; 6] {
        let (c2a, s2a) = (K::diff(c, c, s, s), L::splat(2.0) * c * s);
        let t = K::dot2(self.k, c2a, self.xz, s2a);
        [
            self.h + t,
            K::dot2(c, self.xy, s, self.yz),
            K::diff(self.xz, c2a, self.k, s2a),
            self.yy,
            K::diff(c, self.yz, s, self.xy),
            self.h - t,
        ]
    }
}

/// Lane `i` from `of(values[i])`.
#[inline]
fn gather<T>(values: [&T; 4], of: impl Fn(&T) -> f64) -> F64x4 {
    F64x4(values.map(of))
}

/// Lane `i` of each entry from `of(values[i])`.
#[inline]
fn gather_n<T, const N: usize>(values: [&T; 4], of: impl Fn(&T) -> [f64; N]) -> [F64x4; N] {
    let v = values.map(of);
    std::array::from_fn(|k| F64x4([v[0][k], v[1][k], v[2][k], v[3][k]]))
}

/// Lower triangle `[00, 10, 20, 11, 21, 22]` of a symmetric 3x3 matrix.
fn lower(m: &Matrix3<f64>) -> [f64; 6] {
    [
        m[(0, 0)],
        m[(1, 0)],
        m[(2, 0)],
        m[(1, 1)],
        m[(2, 1)],
        m[(2, 2)],
    ]
}

/// The arm's mass moments about joint 1, payload included, for the closed-form sums of
/// [`Model::sums`]. Every point mass `m` of the arm sits at `p = p_0 + a d_1 + b d_2`
/// (`d_i` unit vectors along the links): link 1's centre of mass `(a, b) = (c_1, 0)`,
/// link 2's `(l_1, c_2)`, the end effector (payload) `(l_1, l_2)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct ArmMoments<L: Lane = f64> {
    /// `p_0`, joint 1 in B (m).
    p0: Vector3<L>,
    /// `M_a p0`, `B p0` (kg m).
    ma_p0: Vector3<L>,
    b_p0: Vector3<L>,
    /// `tr(P0) 1 - P0` with `P0 = M_a p0 p0^T`, lower triangle (kg m^2).
    p0p0_s: [L; 6],
    /// `M_a = sum m` (kg).
    ma: L,
    /// `A = sum m a` (kg m).
    a: L,
    /// `B = sum m b` (kg m).
    b: L,
    /// `S_aa = sum m a^2` (kg m^2).
    saa: L,
    /// `S_bb = sum m b^2` (kg m^2).
    sbb: L,
    /// `S_ab = sum m a b` (kg m^2).
    sab: L,
    /// `S_aa + S_bb`, `2 S_ab` (kg m^2).
    saa_sbb: L,
    sab2: L,
}

impl ArmMoments {
    /// The moments of four arms in lanes.
    fn lanes(m: [&ArmMoments; 4]) -> ArmMoments<F64x4> {
        let v3 = |f: fn(&ArmMoments) -> Vector3<f64>| {
            let [x, y, z] = gather_n(m, |v| f(v).into());
            Vector3::new(x, y, z)
        };
        ArmMoments {
            p0: v3(|v| v.p0),
            ma_p0: v3(|v| v.ma_p0),
            b_p0: v3(|v| v.b_p0),
            p0p0_s: gather_n(m, |v| v.p0p0_s),
            ma: gather(m, |v| v.ma),
            a: gather(m, |v| v.a),
            b: gather(m, |v| v.b),
            saa: gather(m, |v| v.saa),
            sbb: gather(m, |v| v.sbb),
            sab: gather(m, |v| v.sab),
            saa_sbb: gather(m, |v| v.saa_sbb),
            sab2: gather(m, |v| v.sab2),
        }
    }

    fn new(geometry: &ArmGeometry, link_masses: [f64; 2], payload: f64) -> ArmMoments {
        let [l1, l2] = geometry.lengths;
        let [c1, c2] = geometry.coms;
        let points = [
            (link_masses[0], c1, 0.0),
            (link_masses[1], l1, c2),
            (payload, l1, l2),
        ];
        let mut m = ArmMoments {
            p0: geometry.joint_offset,
            ..ArmMoments::default()
        };
        for (mass, a, b) in points {
            m.ma += mass;
            m.a += mass * a;
            m.b += mass * b;
            m.saa += mass * a * a;
            m.sbb += mass * b * b;
            m.sab += mass * a * b;
        }
        let p0p0 = m.p0 * m.p0.transpose() * m.ma;
        m.p0p0_s = lower(&(Matrix3::identity() * p0p0.trace() - p0p0));
        m.ma_p0 = m.p0 * m.ma;
        m.b_p0 = m.p0 * m.b;
        m.saa_sbb = m.saa + m.sbb;
        m.sab2 = 2.0 * m.sab;
        m
    }
}

/// `B`, `C xi_dot` and `G` at one state, computed together from one kinematics pass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynamicsTerms {
    /// Inertia matrix `B(xi)` (kg, kg m, kg m^2 by block).
    pub mass_matrix: Matrix8,
    /// Coriolis and centrifugal forces `C(xi, xi_dot) xi_dot` (N, N m).
    pub bias: Vector8,
    /// Gravity forces `G(xi)` (N, N m).
    pub gravity: Vector8,
}

/// The mass matrix `B` is singular, or not positive definite, at the state where it was
/// evaluated: the forward dynamics has no solution.
///
/// `B` of physical parameters (positive masses, positive definite inertias) is positive
/// definite at every state; this error comes from parameters that are not (a massless arm,
/// a zero inertia, a payload of negative mass) or from a state that is not finite.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("singular mass matrix (not positive definite)")]
pub struct SingularMassMatrix;

/// The sums over the bodies of one evaluation ([`Model::sums`]), in the base frame.
#[derive(Debug, Clone, Copy)]
struct Sums<L: Lane> {
    r_wb: Matrix3<L>,
    /// `[sin phi, cos phi, sin theta, cos theta]`.
    trig: [L; 4],
    w_in: Matrix3<L>,
    x_in: Matrix3x2<L>,
    y_in: Matrix2<L>,
    s: Vector3<L>,
    kr: Matrix3x2<L>,
    h_p: Vector3<L>,
    h_w: Vector3<L>,
    h_eta: Vector2<L>,
    g_eta: Vector2<L>,
    e_z_b: Vector3<L>,
}

/// `Q^-1` from `[sin phi, cos phi, sin theta, cos theta]`: Euler rates from the body rate,
/// `[[1, s_phi t_theta, c_phi t_theta], [0, c_phi, -s_phi], [0, s_phi / c_theta, c_phi / c_theta]]`.
#[inline(always)]
fn euler_rate_matrix_inverse<L: Lane>(t: [L; 4]) -> Matrix3<L> {
    let [sf, cf, st, ct] = t;
    let (tt, sec) = (st / ct, L::one() / ct);
    let (one, zero) = (L::one(), L::zero());
    Matrix3::new(
        one,
        sf * tt,
        cf * tt,
        zero,
        cf,
        -sf,
        zero,
        sf * sec,
        cf * sec,
    )
}

/// `m^T v`, summed as nalgebra's product `m.transpose() * v` sums (column by column:
/// `(m_0i v_0 + m_1i v_1) + m_2i v_2`, every product taken, zeros included), so that the
/// results are those of that product bit for bit; written out for lanes because nalgebra's
/// product is not `#[inline(always)]`: over lanes LLVM called it out of line, compiled for
/// SSE2. One `f64` keeps nalgebra's product (inlined there; the written-out sum took 1.5 %
/// more instructions in the scalar evaluation).
#[inline(always)]
fn transpose_mul<L: Lane>(m: &Matrix3<L>, v: &Vector3<L>) -> Vector3<L> {
    if L::SCALAR {
        return m.transpose() * v;
    }
    let col = |i: usize| m[(0, i)] * v.x + m[(1, i)] * v.y + m[(2, i)] * v.z;
    Vector3::new(col(0), col(1), col(2))
}

/// The vehicle's attitude at one state: sines and cosines of the Euler angles, `R_WB`, the
/// body rate `w_B = Q [phi_dot, theta_dot, psi_dot]` (rad/s) and the velocity-product part of
/// its derivative, `alpha = Q_dot [phi_dot, theta_dot, psi_dot]` (rad/s^2).
#[derive(Debug, Clone, Copy)]
struct Attitude<L: Lane> {
    sf: L,
    cf: L,
    st: L,
    ct: L,
    /// `cos theta sin phi`, `cos theta cos phi`.
    ctsf: L,
    ctcf: L,
    r_wb: Matrix3<L>,
    w: [L; 3],
    alpha: [L; 3],
}

/// `(sin, cos)` of the five angles of an evaluation: `phi`, `theta`, `psi`, `eta1` and
/// `eta1 + eta2`.
///
/// All five come first: each has a (cold) branch to the C library for huge arguments, and
/// values computed before them would be kept alive across it (more register spills).
#[inline(always)]
fn angle_sin_cos<K: Arith, L: Lane>(xi: &SVector<L, 8>) -> [(L, L); 5] {
    [
        sin_cos_with::<K, L>(xi[3]),
        sin_cos_with::<K, L>(xi[4]),
        sin_cos_with::<K, L>(xi[5]),
        sin_cos_with::<K, L>(xi[6]),
        sin_cos_with::<K, L>(xi[6] + xi[7]),
    ]
}

/// Attitude kinematics ([`Attitude`]) from the sines and cosines of [`angle_sin_cos`]:
/// `R_WB = Rz(psi) Ry(theta) Rx(phi)`, `w_B` and `alpha`.
#[inline(always)]
fn attitude_kinematics<K: Arith, L: Lane>(sc: &[(L, L); 5], xi_dot: &SVector<L, 8>) -> Attitude<L> {
    let [(sf, cf), (st, ct), (sp, cp), _, _] = *sc;
    // R_WB as `kinematics::rotation_zyx_sc` writes it.
    let (cpst, spst) = (cp * st, sp * st);
    let r_wb = Matrix3::new(
        cp * ct,
        K::diff(cpst, sf, sp, cf),
        K::dot2(cpst, cf, sp, sf),
        sp * ct,
        K::dot2(spst, sf, cp, cf),
        K::diff(spst, cf, cp, sf),
        -st,
        ct * sf,
        ct * cf,
    );
    let (ctsf, ctcf) = (ct * sf, ct * cf);
    let (fd, td, pd) = (xi_dot[3], xi_dot[4], xi_dot[5]);
    let w = [
        K::mul_add(-st, pd, fd),
        K::dot2(cf, td, ctsf, pd),
        K::diff(ctcf, pd, sf, td),
    ];
    let (sftd, cftd) = (sf * td, cf * td);
    let alpha = [
        -ct * td * pd,
        K::diff(K::diff(ctcf, fd, st, sftd), pd, sftd, fd),
        K::diff(-K::dot2(ctsf, fd, st, cftd), pd, cftd, fd),
    ];
    Attitude {
        sf,
        cf,
        st,
        ct,
        ctsf,
        ctcf,
        r_wb,
        w,
        alpha,
    }
}

/// The joints' angles and rates at one state: sines and cosines of `eta1`, `eta1 + eta2` and
/// `eta2`, their cross products, and the rates.
#[derive(Debug, Clone, Copy)]
struct ArmKinematics<L: Lane> {
    s1: L,
    c1: L,
    s12: L,
    c12: L,
    s2: L,
    c2: L,
    /// `sin eta1 sin(eta1 + eta2)`, `sin eta1 cos(eta1 + eta2)`, `cos eta1 sin(eta1 + eta2)`.
    s1s12: L,
    s1c12: L,
    c1s12: L,
    /// `eta1_dot`, `eta2_dot` (rad/s).
    e1: L,
    e2: L,
    /// Rate of link 2 about +y of B, `eta1_dot + eta2_dot` (rad/s).
    om2: L,
}

/// Arm kinematics ([`ArmKinematics`]) from the sines and cosines of [`angle_sin_cos`], with
/// `eta2`'s from the difference `(eta1 + eta2) - eta1`.
#[inline(always)]
fn arm_kinematics<L: Lane>(sc: &[(L, L); 5], xi_dot: &SVector<L, 8>) -> ArmKinematics<L> {
    let [_, _, _, (s1, c1), (s12, c12)] = *sc;
    let (c1c12, s1s12) = (c1 * c12, s1 * s12);
    let (s1c12, c1s12) = (s1 * c12, c1 * s12);
    let (e1, e2) = (xi_dot[6], xi_dot[7]);
    ArmKinematics {
        s1,
        c1,
        s12,
        c12,
        s2: c1s12 - s1c12,
        c2: c1c12 + s1s12,
        s1s12,
        s1c12,
        c1s12,
        e1,
        e2,
        om2: e1 + e2,
    }
}

/// The arm's inertia terms of [`Model::arm_inertia`], in the base frame.
#[derive(Debug, Clone, Copy)]
struct ArmInertia<L: Lane> {
    /// First moment `s = sum m p` (kg m).
    s: [L; 3],
    /// `kr = sum m jr` in the arm's plane: `[k0x, k0z, k1x, k1z]` (kg m).
    kr: [L; 4],
    /// The points' `sum m S^T S`, lower triangle (kg m^2).
    wp: [L; 6],
    /// The links' inertias in B, lower triangles (kg m^2).
    i1: [L; 6],
    i2: [L; 6],
    w_in: Matrix3<L>,
    x_in: Matrix3x2<L>,
    y_in: Matrix2<L>,
}

/// What the arm's points contribute to the bias forces ([`Model::point_bias_forces`]).
#[derive(Debug, Clone, Copy)]
struct PointBias<L: Lane> {
    /// `sum f_k`, in B (N).
    h_p: [L; 3],
    /// `sum p x f_k`, in B (N m).
    h_w: [L; 3],
    /// `sum jr^T f_k` for the two joints (N m).
    h_eta: [L; 2],
}

/// Bias torque of a rigid body of inertia `i` (lower triangle, in B) that turns with the
/// base and spins at `spin` (rad/s) about +y of B: `I alpha_k + w_k x I w_k` with
/// `w_k = w + spin e_y`, `alpha_k = alpha + w x spin e_y` (N m).
#[inline(always)]
fn rigid_body_torque<K: Arith, L: Lane>(i: &[L; 6], att: &Attitude<L>, spin: L) -> [L; 3] {
    let [wx, wy, wz] = att.w;
    let [ax, ay, az] = att.alpha;
    let k = [wx, wy + spin, wz];
    let l = K::sym_mul(i, k);
    let t = K::sym_mul(i, [K::mul_add(-wz, spin, ax), ay, K::mul_add(wx, spin, az)]);
    let kxl = K::cross(k, l);
    [t[0] + kxl[0], t[1] + kxl[1], t[2] + kxl[2]]
}

/// Right-hand sides of the equations divided by `R` and `Q^T` ([`Model::solve_body`]):
/// `rb = f_b - h_p - M g e_z^B` (N), `rw = tau_b - h_w - g s x e_z^B` (N m),
/// `re = tau_eta - h_eta - G_eta` (N m).
#[derive(Debug, Clone, Copy)]
struct RightHandSides<L: Lane> {
    rb: [L; 3],
    rw: [L; 3],
    re: [L; 2],
}

/// The 5x5 Schur complement about the centre of mass, `[[W', X'], [X'^T, Y']]`, and the
/// reduced right-hand sides `yw`, `ye` ([`schur_complement`]).
#[derive(Debug, Clone, Copy)]
struct Schur<L: Lane> {
    /// `W'`, lower triangle `[a, b, c, d, e, f]` = `[00, 10, 20, 11, 21, 22]` (kg m^2).
    w: [L; 6],
    /// Columns of `X'` (kg m^2).
    x0: [L; 3],
    x1: [L; 3],
    /// `Y'`: `[00, 01, 11]` (kg m^2).
    y: [L; 3],
    /// Reduced right-hand sides (N m).
    yw: [L; 3],
    ye: [L; 2],
}

/// Eliminates the base's linear acceleration `a_b` from the equations: the Schur complement
/// about the centre of mass, `W' = W + (s s^T - |s|^2 1) / M`, `X' = X - [s]x kr / M`,
/// `Y' = Y - kr^T kr / M`, and `yw = rw - s x rb / M`, `ye = re - kr^T rb / M`.
#[inline(always)]
fn schur_complement<K: Arith, L: Lane>(sm: &Sums<L>, inv_m: L, r: &RightHandSides<L>) -> Schur<L> {
    let (sx, sy, sz) = (sm.s.x, sm.s.y, sm.s.z);
    let (k0x, k0z, k1x, k1z) = (sm.kr[(0, 0)], sm.kr[(2, 0)], sm.kr[(0, 1)], sm.kr[(2, 1)]);
    let [rbx, _, rbz] = r.rb;
    let q = [sx * inv_m, sy * inv_m, sz * inv_m];
    let [qx, qy, qz] = q;
    let w = &sm.w_in;
    // W is symmetric up to rounding: read its lower triangle.
    let wl = [
        w[(0, 0)] - K::dot2(sy, qy, sz, qz),
        K::mul_add(sx, qy, w[(1, 0)]),
        K::mul_add(sx, qz, w[(2, 0)]),
        w[(1, 1)] - K::dot2(sx, qx, sz, qz),
        K::mul_add(sy, qz, w[(2, 1)]),
        w[(2, 2)] - K::dot2(sx, qx, sy, qy),
    ];
    // s x kr_j for kr_j = (kx, 0, kz): (sy kz, sz kx - sx kz, -sy kx).
    let x = &sm.x_in;
    let x0 = [
        K::mul_add(-qy, k0z, x[(0, 0)]),
        x[(1, 0)] - K::diff(qz, k0x, qx, k0z),
        K::mul_add(qy, k0x, x[(2, 0)]),
    ];
    let x1 = [
        K::mul_add(-qy, k1z, x[(0, 1)]),
        x[(1, 1)] - K::diff(qz, k1x, qx, k1z),
        K::mul_add(qy, k1x, x[(2, 1)]),
    ];
    let y = [
        K::mul_add(-K::dot2(k0x, k0x, k0z, k0z), inv_m, sm.y_in[(0, 0)]),
        K::mul_add(-K::dot2(k0x, k1x, k0z, k1z), inv_m, sm.y_in[(1, 0)]),
        K::mul_add(-K::dot2(k1x, k1x, k1z, k1z), inv_m, sm.y_in[(1, 1)]),
    ];
    let qxrb = K::cross(q, r.rb);
    let yw = [r.rw[0] - qxrb[0], r.rw[1] - qxrb[1], r.rw[2] - qxrb[2]];
    let ye = [
        K::mul_add(-K::dot2(k0x, rbx, k0z, rbz), inv_m, r.re[0]),
        K::mul_add(-K::dot2(k1x, rbx, k1z, rbz), inv_m, r.re[1]),
    ];
    Schur {
        w: wl,
        x0,
        x1,
        y,
        yw,
        ye,
    }
}

/// The adjugate `A = det(W') W'^-1` of the Schur complement's attitude block, by its lower
/// triangle `[00, 10, 20, 11, 21, 22]`, and `det(W')`; `None` unless `W'` is positive
/// definite (Sylvester's criterion: `W'_00`, the leading 2x2 minor and `det(W')` positive);
/// per lane, the mask of the lanes where it is.
#[inline(always)]
fn attitude_adjugate<K: Arith, L: Lane>(w: &[L; 6]) -> ([L; 6], L, L::Mask) {
    let [wa, wb, wc, wd, we, wf] = *w;
    let a00 = K::diff(wd, wf, we, we);
    let a01 = K::diff(wc, we, wb, wf);
    let a02 = K::diff(wb, we, wc, wd);
    let a11 = K::diff(wa, wf, wc, wc);
    let a12 = K::diff(wb, wc, wa, we);
    let a22 = K::diff(wa, wd, wb, wb);
    let det = K::dot3([wa, wb, wc], [a00, a01, a02]);
    let ok = L::and(L::and(wa.gt_zero(), a22.gt_zero()), det.gt_zero());
    ([a00, a01, a02, a11, a12, a22], det, ok)
}

/// The joints' accelerations from their 2x2 Schur complement times `det(W')`,
/// `S = det(W') Y' - X'^T A X'`: `eta_ddot = S^-1 (det(W') ye - (A X')^T yw)`, with the columns
/// `z_j = A x_j`. `None` unless `S` is positive definite (`S_00` and `det S` positive; with
/// `det(W') > 0` this is the definiteness of the true Schur complement); per lane, the mask
/// of the lanes where it is.
#[inline(always)]
fn joint_complement<K: Arith, L: Lane>(sc: &Schur<L>, adj: &[L; 6], det: L) -> ([L; 2], L::Mask) {
    let z0 = K::sym_mul(adj, sc.x0);
    let z1 = K::sym_mul(adj, sc.x1);
    let s00 = K::mul_add(det, sc.y[0], -K::dot3(sc.x0, z0));
    let s01 = K::mul_add(det, sc.y[1], -K::dot3(sc.x0, z1));
    let s11 = K::mul_add(det, sc.y[2], -K::dot3(sc.x1, z1));
    let det2 = K::diff(s00, s11, s01, s01);
    let ok = L::and(s00.gt_zero(), det2.gt_zero());
    if !L::any(ok) {
        return ([det2; 2], ok);
    }
    let inv_det2 = L::one() / det2;
    let r0 = K::mul_add(det, sc.ye[0], -K::dot3(z0, sc.yw));
    let r1 = K::mul_add(det, sc.ye[1], -K::dot3(z1, sc.yw));
    let e0 = K::diff(s11, r0, s01, r1) * inv_det2;
    let e1 = K::diff(s00, r1, s01, r0) * inv_det2;
    ([e0, e1], ok)
}

/// Solves the 5x5 system `S y = rhs` for a symmetric positive definite `S` given by its
/// lower triangle `l` (overwritten by the Cholesky factor). `None` if not positive definite.
#[inline]
fn cholesky5_solve(l: &mut [[f64; 5]; 5], y: &mut [f64; 5]) -> Option<()> {
    // Reciprocals of the diagonal of the factor: one division per column.
    let mut inv = [0.0f64; 5];
    for j in 0..5 {
        let mut dj = l[j][j];
        for k in 0..j {
            dj -= l[j][k] * l[j][k];
        }
        if dj <= 0.0 || dj.is_nan() {
            return None;
        }
        let ljj = dj.sqrt();
        l[j][j] = ljj;
        inv[j] = 1.0 / ljj;
        for i in (j + 1)..5 {
            let mut v = l[i][j];
            for k in 0..j {
                v -= l[i][k] * l[j][k];
            }
            l[i][j] = v * inv[j];
        }
    }
    for i in 0..5 {
        let mut v = y[i];
        for k in 0..i {
            v -= l[i][k] * y[k];
        }
        y[i] = v * inv[i];
    }
    for i in (0..5).rev() {
        let mut v = y[i];
        for k in (i + 1)..5 {
            v -= l[k][i] * y[k];
        }
        y[i] = v * inv[i];
    }
    Some(())
}

/// Positions and velocities of the bodies' centres of mass in W, for momentum, plots and
/// the 3-D view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyStates {
    /// `p_W` of base, link 1, link 2 centres of mass, and of the end effector (m).
    pub positions: [Vector3<f64>; 4],
    /// Their velocities in W (m/s).
    pub velocities: [Vector3<f64>; 4],
    /// Angular velocities in W of base, link 1 and link 2 (rad/s).
    pub angular_velocities: [Vector3<f64>; 3],
}

fn mat3(m: &Mat3Rows) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| m[i][j])
}

/// Splits `xi` into the five angles the mass matrix depends on.
#[inline]
fn angles(xi: &Vector8) -> [f64; 5] {
    [xi[3], xi[4], xi[5], xi[6], xi[7]]
}

/// The constants of the hot path, over a [`Lane`]: one model (`f64`), or four models in
/// lanes ([`ModelX4`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct HotModel<L: Lane> {
    arm: ArmMoments<L>,
    /// Lower triangle `[00, 10, 20, 11, 21, 22]` of the base inertia (kg m^2).
    base_inertia_s: [L; 6],
    /// The links' inertias in the form [`LinkInertia::rotated`] turns about `y`.
    links_rot: [LinkInertia<L>; 2],
    /// Gravitational acceleration (m/s^2).
    gravity: L,
    /// Total mass, payload included (kg), and its inverse (1/kg).
    total_mass: L,
    inv_total_mass: L,
}

impl<L: Lane> HotModel<L> {
    /// The sums over the bodies from which `B`, `C xi_dot` and `G` are assembled, in the base
    /// frame and in terms of the body rate `w_B` (one kinematics pass, each sine once), in the
    /// arithmetic `K` (plain or fused, see `crate::arith`).
    ///
    /// With `S = [p]x` and `Jb = [-S Q | jr]`, `Jo = [Q | e_y sel]` for each body:
    /// `D = [[Q^T W Q, Q^T X], [X^T Q, Y]]`, `K = [-[s]x Q | kr]`,
    /// `W = I_b + sum (m S^T S + I_k)`, `X = sum (m S jr + I_k e_y sel^T)`,
    /// `Y = sum (m jr^T jr + I_k,yy sel sel^T)`, `s = sum m p`, `kr = sum m jr`;
    /// forces `f` at the points and torques `tau` on the links enter as
    /// `Jb^T f = [Q^T (p x f); jr^T f]`, `Jo^T tau = [Q^T tau; sel tau_y]`.
    ///
    /// The sums over the three points (link centres of mass and the payload) are taken in
    /// closed form from the arm's mass moments ([`ArmMoments`]): every point is
    /// `p = p_0 + a d_1 + b d_2` with unit vectors `d_1`, `d_2` along the links in the x-z plane
    /// of B, so that `d_i x d_i' = e_y`, `d_1 . d_2' = -sin eta2`, `d_1' . d_2' = cos eta2` and
    /// `d_1 x d_2 = sin eta2 e_y` reduce each sum to a few products (`d' = e_y x d`).
    /// [`Model::mass_matrix_generic`] (the sum over bodies, written out) and the Christoffel
    /// symbols are the independent check of this in the tests.
    ///
    /// The steps, each written out in scalars (vectors in the arm's plane, x-z of B, have no
    /// y part, and the zeros are not multiplied; this is the simulation's hot path):
    /// [`angle_sin_cos`], [`attitude_kinematics`], [`arm_kinematics`], [`Model::arm_inertia`],
    /// [`Model::point_bias_forces`], [`rigid_body_torque`] for the base and the links, and
    /// the joints' gravity.
    #[inline(always)]
    fn sums<K: Arith>(&self, xi: &SVector<L, 8>, xi_dot: &SVector<L, 8>) -> Sums<L> {
        let sc = angle_sin_cos::<K, L>(xi);
        let arm = arm_kinematics(&sc, xi_dot);
        let att = attitude_kinematics::<K, L>(&sc, xi_dot);
        let inertia = self.arm_inertia::<K>(&arm);
        let bias = self.point_bias_forces::<K>(&att, &arm, &inertia);
        // Base and links as rigid bodies, spinning about +y of B with the joints.
        let tb = rigid_body_torque::<K, L>(&self.base_inertia_s, &att, L::zero());
        let t1 = rigid_body_torque::<K, L>(&inertia.i1, &att, arm.e1);
        let t2 = rigid_body_torque::<K, L>(&inertia.i2, &att, arm.om2);
        let h_w = Vector3::new(
            bias.h_w[0] + tb[0] + t1[0] + t2[0],
            bias.h_w[1] + tb[1] + t1[1] + t2[1],
            bias.h_w[2] + tb[2] + t1[2] + t2[2],
        );
        let h_eta = Vector2::new(bias.h_eta[0] + t1[1] + t2[1], bias.h_eta[1] + t2[1]);
        // G_eta = g kr^T e_z^B, e_z^B = R^T e_z = (-st, ct sf, ct cf).
        let [k0x, k0z, k1x, k1z] = inertia.kr;
        let g = self.gravity;
        let g_eta = Vector2::new(
            K::dot2(-k0x, att.st, k0z, att.ctcf) * g,
            K::dot2(-k1x, att.st, k1z, att.ctcf) * g,
        );
        let [sx, sy, sz] = inertia.s;
        Sums {
            r_wb: att.r_wb,
            trig: [att.sf, att.cf, att.st, att.ct],
            w_in: inertia.w_in,
            x_in: inertia.x_in,
            y_in: inertia.y_in,
            s: Vector3::new(sx, sy, sz),
            kr: Matrix3x2::new(k0x, k1x, L::zero(), L::zero(), k0z, k1z),
            h_p: Vector3::from(bias.h_p),
            h_w,
            h_eta,
            g_eta,
            e_z_b: Vector3::new(-att.st, att.ctsf, att.ctcf),
        }
    }

    /// The arm's inertia terms from its mass moments ([`ArmMoments`]): the first moments `s`
    /// and `kr`, the points' second moments (`m S^T S` summed, `V`), the links' inertias in B,
    /// and the blocks `W`, `X`, `Y` of [`Model::sums`].
    #[inline(always)]
    fn arm_inertia<K: Arith>(&self, arm: &ArmKinematics<L>) -> ArmInertia<L> {
        let am = &self.arm;
        let (p0x, p0y, p0z) = (am.p0.x, am.p0.y, am.p0.z);
        let ArmKinematics {
            s1,
            c1,
            s12,
            c12,
            c2,
            s1s12,
            s1c12,
            c1s12,
            ..
        } = *arm;
        // d1 = (-s1, 0, -c1), d2 = (-s12, 0, -c12) along the links; d' = e_y x d.
        // First moments: s = M_a p0 + u, u = A d1 + B d2; kr = [A d1' + B d2', B d2'] =
        // [e_y x u, e_y x B d2]. Planar vectors are written (x, z).
        let (ux, uz) = (-K::dot2(am.a, s1, am.b, s12), -K::dot2(am.a, c1, am.b, c12));
        let s = [am.ma_p0.x + ux, am.ma_p0.y, am.ma_p0.z + uz];
        let (k0x, k0z) = (uz, -ux);
        let (k1x, k1z) = (-am.b * c12, am.b * s12);
        // sum m jr^T jr (= tr V), and V = sum m v v^T of v = p - p0.
        let y00 = K::mul_add(am.sab2, c2, am.saa_sbb);
        let y01 = K::mul_add(am.sab, c2, am.sbb);
        let vxx = K::mul_add(am.sab2, s1s12, K::dot2(am.saa * s1, s1, am.sbb * s12, s12));
        let vzz = y00 - vxx;
        let vxz = K::mul_add(
            am.sab,
            s1c12 + c1s12,
            K::dot2(am.saa * s1, c1, am.sbb * s12, c12),
        );
        // P = sum m p p^T = M_a p0 p0^T + dP; the points' m S^T S = tr(P) 1 - P.
        let dxx = K::mul_add(L::splat(2.0) * p0x, ux, vxx);
        let dzz = K::mul_add(L::splat(2.0) * p0z, uz, vzz);
        let dxy = p0y * ux;
        let dxz = K::dot2(p0x, uz, p0z, ux) + vxz;
        let dyz = p0y * uz;
        let pc = &am.p0p0_s;
        let wp = [
            pc[0] + dzz,
            pc[1] - dxy,
            pc[2] - dxz,
            pc[3] + dxx + dzz,
            pc[4] - dyz,
            pc[5] + dxx,
        ];
        // Link inertias in B, Ry(a) I Ry(a)^T with a = eta1 and eta1 + eta2.
        let i1 = self.links_rot[0].rotated::<K>(c1, s1);
        let i2 = self.links_rot[1].rotated::<K>(c12, s12);
        let ib = &self.base_inertia_s;
        // W = I_b + points + links (the inertias' lower triangles [00, 10, 20, 11, 21, 22]).
        let w = |k: usize| ib[k] + wp[k] + i1[k] + i2[k];
        let w_in = Matrix3::new(w(0), w(1), w(2), w(1), w(3), w(4), w(2), w(4), w(5));
        // X = sum m p x jr + I_k e_y sel^T: p0 x kr_j + (y00, y01)_j e_y + link columns.
        let x_in = Matrix3x2::new(
            K::mul_add(p0y, k0z, i1[1]) + i2[1],
            K::mul_add(p0y, k1z, i2[1]),
            K::diff(p0z, k0x, p0x, k0z) + y00 + i1[3] + i2[3],
            K::diff(p0z, k1x, p0x, k1z) + y01 + i2[3],
            K::mul_add(-p0y, k0x, i1[4]) + i2[4],
            K::mul_add(-p0y, k1x, i2[4]),
        );
        let (i1yy, i2yy) = (i1[3], i2[3]);
        let y_in = Matrix2::new(y00 + i1yy + i2yy, y01 + i2yy, y01 + i2yy, am.sbb + i2yy);
        ArmInertia {
            s,
            kr: [k0x, k0z, k1x, k1z],
            wp,
            i1,
            i2,
            w_in,
            x_in,
            y_in,
        }
    }

    /// Bias forces of the arm's points, `f_k = m (w x (w x p) + 2 w x p_dot + alpha x p +
    /// p_ddot)` with `p_ddot` at `eta_ddot = 0`, and what they give in each equation: their
    /// sum `h_p`, their moment `sum p x f_k` about the base's origin, and the joints' shares
    /// `jr^T f`.
    #[inline(always)]
    fn point_bias_forces<K: Arith>(
        &self,
        att: &Attitude<L>,
        arm: &ArmKinematics<L>,
        inertia: &ArmInertia<L>,
    ) -> PointBias<L> {
        let am = &self.arm;
        let (p0x, p0y, p0z) = (am.p0.x, am.p0.y, am.p0.z);
        let ArmKinematics {
            s1,
            c1,
            s12,
            c12,
            s2,
            e1,
            e2,
            om2,
            ..
        } = *arm;
        let w = att.w;
        let (wx, wy, wz) = (w[0], w[1], w[2]);
        let alpha = att.alpha;
        let s = inertia.s;
        let [k0x, k0z, k1x, k1z] = inertia.kr;
        let wp = &inertia.wp;
        // Summed, p_dot gives ud = kr eta_dot and p_ddot gives -(A e1^2 d1 + B om2^2 d2).
        let (udx, udz) = (K::dot2(k0x, e1, k1x, e2), K::dot2(k0z, e1, k1z, e2));
        let (ae, bo) = (am.a * e1 * e1, am.b * om2 * om2);
        let (mrx, mrz) = (K::dot2(ae, s1, bo, s12), K::dot2(ae, c1, bo, c12));
        // h_p = sum f_k.
        let wxs = K::cross(w, s);
        let wxwxs = K::cross(w, wxs);
        let axs = K::cross(alpha, s);
        let h_p = [
            K::mul_add(L::splat(2.0) * wy, udz, wxwxs[0]) + axs[0] + mrx,
            wxwxs[1] + L::splat(2.0) * K::diff(wz, udx, wx, udz) + axs[1],
            K::mul_add(L::splat(-2.0) * wy, udx, wxwxs[2]) + axs[2] + mrz,
        ];
        // sum p x f_k = w x (W_pts w) + W_pts alpha + 2 (w sigma - ud (p0.w) - M2 w)
        //   + p0 x m_rdd - S_ab sin(eta2) (om2^2 - e1^2) e_y,
        // sigma = sum m p.p_dot, M2 w = sum m p_dot (v.w) with v = p - p0.
        let sigma = K::mul_add(-(am.sab * s2), e2, K::dot2(p0x, udx, p0z, udz));
        let p0w = K::dot3([p0x, p0y, p0z], w);
        let (dl1, dl2) = (-K::dot2(s1, wx, c1, wz), -K::dot2(s12, wx, c12, wz));
        let (m1, m2) = (
            e1 * K::dot2(am.saa, dl1, am.sab, dl2),
            om2 * K::dot2(am.sab, dl1, am.sbb, dl2),
        );
        let (m2wx, m2wz) = (-K::dot2(c1, m1, c12, m2), K::dot2(s1, m1, s12, m2));
        let wxwpw = K::cross(w, K::sym_mul(wp, w));
        let wpa = K::sym_mul(wp, alpha);
        let hx = K::mul_add(
            p0y,
            mrz,
            wxwpw[0] + wpa[0] + L::splat(2.0) * (K::diff(wx, sigma, udx, p0w) - m2wx),
        );
        let hy = K::mul_add(
            -(am.sab * s2),
            K::diff(om2, om2, e1, e1),
            K::mul_add(L::splat(2.0) * wy, sigma, wxwpw[1] + wpa[1]) + K::diff(p0z, mrx, p0x, mrz),
        );
        let hz = K::mul_add(
            -p0y,
            mrx,
            wxwpw[2] + wpa[2] + L::splat(2.0) * (K::diff(wz, sigma, udz, p0w) - m2wz),
        );
        // Joint 1 sees jr_0 = e_y x v: sum jr_0^T f = (sum v x f)_y = (sum p x f - p0 x h_p)_y.
        let h_eta0 = hy - K::diff(p0z, h_p[0], p0x, h_p[2]);
        // Joint 2 sees jr_1 = B d2' summed: sum jr_1^T f = d2' . F_b, F_b = sum b f_k, from
        // the b-weighted moments s_b = B p0 + S_ab d1 + S_bb d2, their rate and p_ddot.
        let sb = [
            K::mul_add(-am.sbb, s12, K::mul_add(-am.sab, s1, am.b_p0.x)),
            am.b_p0.y,
            K::mul_add(-am.sbb, c12, K::mul_add(-am.sab, c1, am.b_p0.z)),
        ];
        let (ua, ub) = (am.sab * e1, am.sbb * om2);
        let (ubx, ubz) = (-K::dot2(ua, c1, ub, c12), K::dot2(ua, s1, ub, s12));
        let (ra, rb) = (ua * e1, ub * om2);
        let (rbx, rbz) = (K::dot2(ra, s1, rb, s12), K::dot2(ra, c1, rb, c12));
        let wxwxsb = K::cross(w, K::cross(w, sb));
        let axsb = K::cross(alpha, sb);
        let fbx = K::mul_add(L::splat(2.0) * wy, ubz, wxwxsb[0]) + axsb[0] + rbx;
        let fbz = K::mul_add(L::splat(-2.0) * wy, ubx, wxwxsb[2]) + axsb[2] + rbz;
        let h_eta1 = K::dot2(-c12, fbx, s12, fbz);
        PointBias {
            h_p,
            h_w: [hx, hy, hz],
            h_eta: [h_eta0, h_eta1],
        }
    }

    /// [`Model::forward_dynamics_wrench`] over lanes, for the rotors' thrust (N) and torque
    /// (N m, in B), the joint torques `tau` (N m) and the external forces (N, N m); the
    /// mask is true in the lanes where `B` is positive definite. An external force or torque
    /// that is zero in a lane is not mapped there (as in the scalar evaluation, which skips it).
    #[inline(always)]
    pub(crate) fn forward_dynamics_wrench<K: Arith>(
        &self,
        xi: &SVector<L, 8>,
        xi_dot: &SVector<L, 8>,
        thrust: L,
        torque: Vector3<L>,
        tau: [L; 2],
        external: &SVector<L, 8>,
    ) -> (SVector<L, 8>, L::Mask) {
        let sm = self.sums::<K>(xi, xi_dot);
        let mut f_b = Vector3::new(L::zero(), L::zero(), thrust);
        let mut tau_b = torque;
        let ext_f = Vector3::new(external[0], external[1], external[2]);
        let ext_t = Vector3::new(external[3], external[4], external[5]);
        let nonzero = |v: &Vector3<L>| L::or(L::or(v.x.ne_zero(), v.y.ne_zero()), v.z.ne_zero());
        let select = |m, a: Vector3<L>, b: Vector3<L>| {
            Vector3::new(
                L::select(m, a.x, b.x),
                L::select(m, a.y, b.y),
                L::select(m, a.z, b.z),
            )
        };
        // The scalar evaluation skips what is zero; four lanes map both everywhere and keep
        // it where it is not zero (the branches cost more than the products there).
        let with_f = nonzero(&ext_f);
        if !L::SCALAR || L::any(with_f) {
            f_b = select(with_f, f_b + transpose_mul(&sm.r_wb, &ext_f), f_b);
        }
        let with_t = nonzero(&ext_t);
        if !L::SCALAR || L::any(with_t) {
            let q_inv = euler_rate_matrix_inverse(sm.trig);
            tau_b = select(with_t, tau_b + transpose_mul(&q_inv, &ext_t), tau_b);
        }
        self.solve_body::<K>(
            &sm,
            f_b,
            tau_b,
            Vector2::new(tau[0] + external[6], tau[1] + external[7]),
        )
    }

    /// Solves the equations of motion in the base frame (see
    /// [`Model::forward_dynamics_wrench`]) for the force `f_b` (N, in B), the torque `tau_b`
    /// (N m, in B) and the joint torques `tau_eta` (N m), in the arithmetic `K`.
    ///
    /// The steps: the right-hand sides, [`schur_complement`] (eliminates `a_b`),
    /// [`attitude_adjugate`] and [`joint_complement`] (the block elimination, with one
    /// division on the dependency chain), then [`HotModel::back_substitution`]. Positive
    /// definiteness is checked on both blocks by Sylvester's criterion, lane by lane: the
    /// mask returned is true in the lanes where `B` is positive definite (the others hold
    /// anything).
    #[inline(always)]
    fn solve_body<K: Arith>(
        &self,
        sm: &Sums<L>,
        f_b: Vector3<L>,
        tau_b: Vector3<L>,
        tau_eta: Vector2<L>,
    ) -> (SVector<L, 8>, L::Mask) {
        let failed = |ok| (SVector::from_element(L::splat(f64::NAN)), ok);
        let ok = self.total_mass.gt_zero();
        if !L::any(ok) {
            return failed(ok);
        }
        let inv_m = self.inv_total_mass;
        let rhs = self.right_hand_sides::<K>(sm, f_b, tau_b, tau_eta);
        let sc = schur_complement::<K, L>(sm, inv_m, &rhs);
        let (adj, det, ok_w) = attitude_adjugate::<K, L>(&sc.w);
        let ok = L::and(ok, ok_w);
        // Four lanes do not stop here when none is left (they do after the joints' block):
        // with this exit LLVM evaluated the joints' block lane by lane in scalar registers,
        // and four evaluations took 1.3x more instructions. A failed lane's values are
        // thrown away.
        if L::SCALAR && !L::any(ok) {
            return failed(ok);
        }
        let (eta_ddot, ok_s) = joint_complement::<K, L>(&sc, &adj, det);
        let ok = L::and(ok, ok_s);
        if !L::any(ok) {
            return failed(ok);
        }
        (
            self.back_substitution::<K>(sm, &rhs, &sc, &adj, det, eta_ddot),
            ok,
        )
    }

    /// The right-hand sides of [`Model::solve_body`] ([`RightHandSides`]).
    #[inline(always)]
    fn right_hand_sides<K: Arith>(
        &self,
        sm: &Sums<L>,
        f_b: Vector3<L>,
        tau_b: Vector3<L>,
        tau_eta: Vector2<L>,
    ) -> RightHandSides<L> {
        let g = self.gravity;
        let mg = self.total_mass * g;
        let ez = [sm.e_z_b.x, sm.e_z_b.y, sm.e_z_b.z];
        let sxe = K::cross([sm.s.x, sm.s.y, sm.s.z], ez);
        RightHandSides {
            rb: [
                K::mul_add(-ez[0], mg, f_b.x - sm.h_p.x),
                K::mul_add(-ez[1], mg, f_b.y - sm.h_p.y),
                K::mul_add(-ez[2], mg, f_b.z - sm.h_p.z),
            ],
            rw: [
                K::mul_add(-sxe[0], g, tau_b.x - sm.h_w.x),
                K::mul_add(-sxe[1], g, tau_b.y - sm.h_w.y),
                K::mul_add(-sxe[2], g, tau_b.z - sm.h_w.z),
            ],
            re: [
                tau_eta.x - sm.h_eta.x - sm.g_eta.x,
                tau_eta.y - sm.h_eta.y - sm.g_eta.y,
            ],
        }
    }

    /// Back substitution of [`Model::solve_body`]: the base's angular acceleration
    /// `u = A (yw - X' eta_ddot) / det(W')`, its linear one `a_b = (rb + s x u - kr eta_ddot)
    /// / M`, then `p_ddot = R a_b` and the Euler accelerations `Q^-1 u`.
    #[inline(always)]
    fn back_substitution<K: Arith>(
        &self,
        sm: &Sums<L>,
        rhs: &RightHandSides<L>,
        sc: &Schur<L>,
        adj: &[L; 6],
        det: L,
        [e0, e1]: [L; 2],
    ) -> SVector<L, 8> {
        let inv_m = self.inv_total_mass;
        let inv_det = L::one() / det; // off the chain: needed only here
        let (x0, x1, yw) = (&sc.x0, &sc.x1, &sc.yw);
        let t = K::sym_mul(
            adj,
            [
                K::mul_add(-x1[0], e1, K::mul_add(-x0[0], e0, yw[0])),
                K::mul_add(-x1[1], e1, K::mul_add(-x0[1], e0, yw[1])),
                K::mul_add(-x1[2], e1, K::mul_add(-x0[2], e0, yw[2])),
            ],
        );
        let u = [t[0] * inv_det, t[1] * inv_det, t[2] * inv_det];
        let [ux, uy, uz] = u;
        let (k0x, k0z, k1x, k1z) = (sm.kr[(0, 0)], sm.kr[(2, 0)], sm.kr[(0, 1)], sm.kr[(2, 1)]);
        let sxu = K::cross([sm.s.x, sm.s.y, sm.s.z], u);
        let [rbx, rby, rbz] = rhs.rb;
        let ab = [
            (rbx + sxu[0] - K::dot2(k0x, e0, k1x, e1)) * inv_m,
            (rby + sxu[1]) * inv_m,
            (rbz + sxu[2] - K::dot2(k0z, e0, k1z, e1)) * inv_m,
        ];
        let r = &sm.r_wb;
        let row = |i: usize| [r[(i, 0)], r[(i, 1)], r[(i, 2)]];
        let ap = [
            K::dot3(row(0), ab),
            K::dot3(row(1), ab),
            K::dot3(row(2), ab),
        ];
        // Euler accelerations Q^-1 u.
        let [sf, cf, st, ct] = sm.trig;
        let sec = L::one() / ct;
        let v = K::dot2(sf, uy, cf, uz) * sec;
        SVector::<L, 8>::from([
            ap[0],
            ap[1],
            ap[2],
            K::mul_add(st, v, ux),
            K::diff(cf, uy, sf, uz),
            v,
            e0,
            e1,
        ])
    }
}

impl Model {
    /// Builds the model of `params` with no payload. `params` is not validated here (a test
    /// may want massless links); files are validated when they are read.
    pub fn new(params: &Params) -> Model {
        let a = &params.arm;
        let links = [
            ArmBody {
                mass: a.link1.mass,
                inertia: mat3(&a.link1.inertia),
            },
            ArmBody {
                mass: a.link2.mass,
                inertia: mat3(&a.link2.inertia),
            },
        ];
        let mut m = Model {
            params: params.clone(),
            geometry: ArmGeometry {
                joint_offset: Vector3::from(a.joint_offset),
                lengths: [a.link1.length, a.link2.length],
                coms: [a.link1.com, a.link2.com],
            },
            base_mass: params.base.mass,
            base_inertia: mat3(&params.base.inertia),
            links,
            payload_mass: 0.0,
            total_mass: 0.0,
            gravity: params.gravity,
            hot: HotModel {
                arm: ArmMoments::default(),
                base_inertia_s: lower(&mat3(&params.base.inertia)),
                links_rot: [
                    LinkInertia::new(&links[0].inertia),
                    LinkInertia::new(&links[1].inertia),
                ],
                gravity: params.gravity,
                total_mass: 0.0,
                inv_total_mass: 0.0,
            },
        };
        m.set_payload(0.0);
        m
    }

    /// Sets the payload (kg) and what depends on it: the total mass, the arm's moments.
    fn set_payload(&mut self, mass: f64) {
        self.payload_mass = mass;
        self.total_mass = self.base_mass + self.links[0].mass + self.links[1].mass + mass;
        self.hot.total_mass = self.total_mass;
        self.hot.inv_total_mass = 1.0 / self.total_mass;
        self.hot.arm = ArmMoments::new(
            &self.geometry,
            [self.links[0].mass, self.links[1].mass],
            mass,
        );
    }

    /// The same vehicle with a point mass `mass` (kg) fixed at the end effector
    /// (`model.md`, "Payload").
    pub fn with_payload(&self, mass: f64) -> Model {
        let mut m = self.clone();
        m.set_payload(mass);
        m
    }

    /// The parameters the model was built from.
    pub fn params(&self) -> &Params {
        &self.params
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

    /// The arm's geometry.
    pub fn geometry(&self) -> &ArmGeometry {
        &self.geometry
    }

    /// Arm bodies with their kinematics: (mass, inertia in B or `None` for a point mass,
    /// point). The base is handled separately since its point is the origin.
    #[inline]
    fn arm_bodies<T: Real>(
        &self,
        pts: &ArmPoints<T>,
    ) -> [(f64, Option<Matrix3<f64>>, ArmPoint<T>); 3] {
        [
            (self.links[0].mass, Some(self.links[0].inertia), pts.link1),
            (self.links[1].mass, Some(self.links[1].inertia), pts.link2),
            (self.payload_mass, None, pts.end_effector),
        ]
    }

    /// `B(xi)` over any scalar: the sum over the bodies of `m J_P^T J_P + J_O^T I J_O`
    /// (model.md; equal to the block form of \[L\] eq. (14)). Only the five angles enter.
    ///
    /// With `J_P^B = [R^T | -[p]x Q | jr]` and `J_O^B = [0 | Q | e_y sel]` in B:
    /// `B = [[M I, R K], [(R K)^T, D]]`, `K = sum m_k Jb_k`,
    /// `D = sum m_k Jb_k^T Jb_k + sum Jo_k^T I_k^B Jo_k`.
    pub fn mass_matrix_generic<T: Real>(&self, a: [T; 5]) -> SMatrix<T, 8, 8> {
        let [phi, theta, psi, eta1, eta2] = a;
        let r_wb = rotation_zyx(phi, theta, psi);
        let q = euler_rate_matrix(phi, theta);
        let pts = self.geometry.points(eta1, eta2);
        let mut k = Jac35::<T>::zeros();
        let mut d = Matrix5::<T>::zeros();
        // Base: rotational part only, Q^T I_b Q in the attitude block.
        let ib = self.base_inertia.map(T::c);
        let qtiq = q.transpose() * ib * q;
        d.fixed_view_mut::<3, 3>(0, 0).copy_from(&qtiq);
        for (mass, inertia, pt) in self.arm_bodies(&pts) {
            if mass == 0.0 && inertia.is_none() {
                continue;
            }
            let m = T::c(mass);
            let jb = pt.translational_jacobian(&q);
            k += jb * m;
            d += jb.transpose() * jb * m;
            if let Some(i) = inertia {
                let i_b = pt.r_bk * i.map(T::c) * pt.r_bk.transpose();
                let jo = pt.rotational_jacobian(&q);
                d += jo.transpose() * i_b * jo;
            }
        }
        let rk = r_wb * k;
        let mut b = SMatrix::<T, 8, 8>::zeros();
        let mt = T::c(self.total_mass);
        for i in 0..3 {
            b[(i, i)] = mt;
        }
        b.fixed_view_mut::<3, 5>(0, 3).copy_from(&rk);
        b.fixed_view_mut::<5, 3>(3, 0).copy_from(&rk.transpose());
        b.fixed_view_mut::<5, 5>(3, 3).copy_from(&d);
        b
    }

    /// Inertia matrix `B(xi)`, \[P\] eq. (2): symmetric positive definite.
    pub fn mass_matrix(&self, xi: &Vector8) -> Matrix8 {
        self.mass_matrix_generic(angles(xi))
    }

    /// `d B / d xi_k` for every `k`, exact (forward-mode automatic differentiation).
    /// The entries for x, y, z are zero: `B` does not depend on position.
    pub fn mass_matrix_derivatives(&self, xi: &Vector8) -> [Matrix8; 8] {
        let a = angles(xi);
        let mut out = [Matrix8::zeros(); 8];
        for k in 0..5 {
            let ad: [Dual; 5] =
                std::array::from_fn(|j| Dual::new(a[j], if j == k { 1.0 } else { 0.0 }));
            out[3 + k] = self.mass_matrix_generic(ad).map(|v| v.eps);
        }
        out
    }

    /// Coriolis and centrifugal matrix `C(xi, xi_dot)` from the Christoffel symbols of `B`:
    /// `c_ij = sum_k 1/2 (d b_ij/d xi_k + d b_ik/d xi_j - d b_jk/d xi_i) xi_dot_k`.
    ///
    /// **Deviation from \[P\]:** \[P\] eq. (2) prints the last sign as `+`; that is a misprint
    /// (`model.md`). With `-`, `B_dot - 2C` is skew-symmetric.
    pub fn coriolis_matrix(&self, xi: &Vector8, xi_dot: &Vector8) -> Matrix8 {
        let db = self.mass_matrix_derivatives(xi);
        let mut c = Matrix8::zeros();
        for i in 0..8 {
            for j in 0..8 {
                let mut s = 0.0;
                for k in 0..8 {
                    s += 0.5 * (db[k][(i, j)] + db[j][(i, k)] - db[i][(j, k)]) * xi_dot[k];
                }
                c[(i, j)] = s;
            }
        }
        c
    }

    /// `B`, `C xi_dot` and `G` at one state, from one kinematics pass (the fast path; the
    /// controllers' model). Runs the fused copy where the CPU has FMA
    /// ([`hot_path`](crate::hot_path)).
    pub fn terms(&self, xi: &Vector8, xi_dot: &Vector8) -> DynamicsTerms {
        crate::dispatch::terms(self, xi, xi_dot)
    }

    /// [`Model::terms`] in the arithmetic `K` (the products of the assembly by `Q` are
    /// nalgebra's, unfused): [`HotModel::terms_parts`] in one `f64`.
    #[inline(always)]
    pub(crate) fn terms_with<K: Arith>(&self, xi: &Vector8, xi_dot: &Vector8) -> DynamicsTerms {
        let (mass_matrix, bias, gravity) = self.hot.terms_parts::<K>(xi, xi_dot);
        DynamicsTerms {
            mass_matrix,
            bias,
            gravity,
        }
    }

    /// Coriolis and centrifugal forces `C(xi, xi_dot) xi_dot` (N, N m), Newton-Euler form.
    pub fn bias_forces(&self, xi: &Vector8, xi_dot: &Vector8) -> Vector8 {
        self.terms(xi, xi_dot).bias
    }

    /// Gravity forces `G(xi) = (d u / d xi)^T` (N, N m), \[P\] eq. (2).
    pub fn gravity_vector(&self, xi: &Vector8) -> Vector8 {
        self.terms(xi, &Vector8::zeros()).gravity
    }

    /// Forward dynamics, \[P\] eq. (3): `xi_ddot = B^-1 (U + U_ext - C xi_dot - G)`, with
    /// `forces = U + U_ext`. Fails with [`SingularMassMatrix`] if `B` is not positive definite
    /// (it always is for physical parameters; a test model with massless links is singular).
    ///
    /// Solved in the base frame without forming `B`: see [`Model::forward_dynamics_wrench`].
    /// Runs the hot path's fused copy where the CPU has FMA ([`hot_path`](crate::hot_path)).
    pub fn forward_dynamics(
        &self,
        xi: &Vector8,
        xi_dot: &Vector8,
        forces: &Vector8,
    ) -> Result<Vector8, SingularMassMatrix> {
        crate::dispatch::forward_dynamics(self, xi, xi_dot, forces)
    }

    /// [`Model::forward_dynamics`] in the arithmetic `K`.
    #[inline(always)]
    pub(crate) fn forward_dynamics_with<K: Arith>(
        &self,
        xi: &Vector8,
        xi_dot: &Vector8,
        forces: &Vector8,
    ) -> Result<Vector8, SingularMassMatrix> {
        let hot = &self.hot;
        let sm = hot.sums::<K>(xi, xi_dot);
        let f_w = Vector3::new(forces[0], forces[1], forces[2]);
        let u_ang = Vector3::new(forces[3], forces[4], forces[5]);
        let f_b = sm.r_wb.transpose() * f_w;
        let tau_b = euler_rate_matrix_inverse(sm.trig).transpose() * u_ang;
        match hot.solve_body::<K>(&sm, f_b, tau_b, Vector2::new(forces[6], forces[7])) {
            (acc, true) => Ok(acc),
            (_, false) => Err(SingularMassMatrix),
        }
    }

    /// Forward dynamics for the rotors' body wrench, the joint torques `tau` (N m) and
    /// external generalized forces `external` (N, N m): `U = [R (0, 0, T); Q^T tau_B; tau]`.
    /// The same as [`Model::forward_dynamics`] with `U + U_ext`, without mapping the wrench
    /// through `R` and `Q^T` and back; the simulation's hot path. Fails with
    /// [`SingularMassMatrix`] if `B` is not positive definite.
    ///
    /// With `a_b = R^T p_ddot` and `u = Q phi_b_ddot`, the equations divided by `R` and `Q^T`
    /// read `[[M I, -[s]x, kr], [[s]x, W, X], [kr^T, X^T, Y]] [a_b; u; eta_ddot] = rhs`
    /// (the sums of `Model::sums`); `a_b` is eliminated and the 5x5 Schur complement
    /// (the inertia about the system's centre of mass in its attitude block) is solved by
    /// block elimination: its 3x3 attitude block by the adjugate, then the joints' 2x2 Schur
    /// complement. Runs the fused copy where the CPU has FMA ([`hot_path`](crate::hot_path)).
    #[inline]
    pub fn forward_dynamics_wrench(
        &self,
        xi: &Vector8,
        xi_dot: &Vector8,
        wrench: &BodyWrench,
        tau: [f64; 2],
        external: &Vector8,
    ) -> Result<Vector8, SingularMassMatrix> {
        crate::dispatch::forward_dynamics_wrench(self, xi, xi_dot, wrench, tau, external)
    }

    /// [`Model::forward_dynamics_wrench`] in the arithmetic `K`.
    #[inline(always)]
    pub(crate) fn forward_dynamics_wrench_with<K: Arith>(
        &self,
        xi: &Vector8,
        xi_dot: &Vector8,
        wrench: &BodyWrench,
        tau: [f64; 2],
        external: &Vector8,
    ) -> Result<Vector8, SingularMassMatrix> {
        let (acc, ok) = self.hot.forward_dynamics_wrench::<K>(
            xi,
            xi_dot,
            wrench.thrust,
            wrench.torque,
            tau,
            external,
        );
        if ok {
            Ok(acc)
        } else {
            Err(SingularMassMatrix)
        }
    }

    /// Kinetic energy `1/2 xi_dot^T B xi_dot` (J).
    pub fn kinetic_energy(&self, xi: &Vector8, xi_dot: &Vector8) -> f64 {
        0.5 * xi_dot.dot(&(self.mass_matrix(xi) * xi_dot))
    }

    /// Potential energy `u(xi) = sum m g z` of every body, payload included (J).
    pub fn potential_energy(&self, xi: &Vector8) -> f64 {
        let s = self.body_states(xi, &Vector8::zeros());
        let m = [
            self.base_mass,
            self.links[0].mass,
            self.links[1].mass,
            self.payload_mass,
        ];
        (0..4).map(|i| m[i] * self.gravity * s.positions[i].z).sum()
    }

    /// Centres of mass (and end effector) in W with their velocities.
    pub fn body_states(&self, xi: &Vector8, xi_dot: &Vector8) -> BodyStates {
        let r_wb = rotation_zyx(xi[3], xi[4], xi[5]);
        let q = euler_rate_matrix(xi[3], xi[4]);
        let pts = self.geometry.points(xi[6], xi[7]);
        let p_b = Vector3::new(xi[0], xi[1], xi[2]);
        let v_b = Vector3::new(xi_dot[0], xi_dot[1], xi_dot[2]);
        let qd = SVector::<f64, 5>::from_column_slice(&xi_dot.as_slice()[3..8]);
        let w_b = q * Vector3::new(xi_dot[3], xi_dot[4], xi_dot[5]);
        let pt = [pts.link1, pts.link2, pts.end_effector];
        let mut positions = [p_b; 4];
        let mut velocities = [v_b; 4];
        for i in 0..3 {
            positions[i + 1] = p_b + r_wb * pt[i].p_b;
            velocities[i + 1] = v_b + r_wb * (pt[i].translational_jacobian(&q) * qd);
        }
        let ang = |p: &ArmPoint<f64>| r_wb * (p.rotational_jacobian(&q) * qd);
        BodyStates {
            positions,
            velocities,
            angular_velocities: [r_wb * w_b, ang(&pts.link1), ang(&pts.link2)],
        }
    }

    /// Total linear momentum in W (kg m/s): `sum m v`.
    pub fn linear_momentum(&self, xi: &Vector8, xi_dot: &Vector8) -> Vector3<f64> {
        let s = self.body_states(xi, xi_dot);
        let m = [
            self.base_mass,
            self.links[0].mass,
            self.links[1].mass,
            self.payload_mass,
        ];
        (0..4).fold(Vector3::zeros(), |acc, i| acc + s.velocities[i] * m[i])
    }

    /// Centre of mass of the whole system in W (m).
    pub fn centre_of_mass(&self, xi: &Vector8) -> Vector3<f64> {
        let s = self.body_states(xi, &Vector8::zeros());
        let m = [
            self.base_mass,
            self.links[0].mass,
            self.links[1].mass,
            self.payload_mass,
        ];
        (0..4).fold(Vector3::zeros(), |acc, i| acc + s.positions[i] * m[i]) / self.total_mass
    }

    /// Angular momentum about the system's centre of mass, in W (kg m^2/s):
    /// `sum m (p - p_c) x v + R I_W w` over the bodies.
    pub fn angular_momentum(&self, xi: &Vector8, xi_dot: &Vector8) -> Vector3<f64> {
        let s = self.body_states(xi, xi_dot);
        let pc = self.centre_of_mass(xi);
        let m = [
            self.base_mass,
            self.links[0].mass,
            self.links[1].mass,
            self.payload_mass,
        ];
        let mut l = Vector3::zeros();
        for i in 0..4 {
            l += (s.positions[i] - pc).cross(&(s.velocities[i] * m[i]));
        }
        let r_wb = rotation_zyx(xi[3], xi[4], xi[5]);
        let pts = self.geometry.points(xi[6], xi[7]);
        let inertias_w = [
            r_wb * self.base_inertia * r_wb.transpose(),
            r_wb * pts.link1.r_bk * self.links[0].inertia * (r_wb * pts.link1.r_bk).transpose(),
            r_wb * pts.link2.r_bk * self.links[1].inertia * (r_wb * pts.link2.r_bk).transpose(),
        ];
        for i in 0..3 {
            l += inertias_w[i] * s.angular_velocities[i];
        }
        l
    }
}

/// [`DynamicsTerms`] of four lanes, entry by entry: the columns of `B`, `C xi_dot` and `G`.
pub(crate) struct TermsLanes {
    mass_matrix: [[F64x4; 8]; 8],
    bias: [F64x4; 8],
    gravity: [F64x4; 8],
}

/// Lane `j` of eight entries in lanes.
#[inline(always)]
fn lane_of(v: &[F64x4; 8], j: usize) -> [f64; 8] {
    [
        v[0].0[j], v[1].0[j], v[2].0[j], v[3].0[j], v[4].0[j], v[5].0[j], v[6].0[j], v[7].0[j],
    ]
}

/// The four [`DynamicsTerms`] of `t`, lane `j` of each entry.
///
/// **Choice:** called outside the AVX2 copy, on its result: inside it, LLVM took the lanes
/// apart with an encoding of `vmovq` that valgrind 3.19 cannot run (callgrind being the
/// measure of this path), and a zeroed buffer instead cost a `memset` of 2.5 kB per call.
#[inline]
pub(crate) fn terms_of_lanes(t: &TermsLanes) -> [DynamicsTerms; 4] {
    let b = &t.mass_matrix;
    let terms = |j: usize| DynamicsTerms {
        mass_matrix: Matrix8::from_array_storage(ArrayStorage([
            lane_of(&b[0], j),
            lane_of(&b[1], j),
            lane_of(&b[2], j),
            lane_of(&b[3], j),
            lane_of(&b[4], j),
            lane_of(&b[5], j),
            lane_of(&b[6], j),
            lane_of(&b[7], j),
        ])),
        bias: Vector8::from_array_storage(ArrayStorage([lane_of(&t.bias, j)])),
        gravity: Vector8::from_array_storage(ArrayStorage([lane_of(&t.gravity, j)])),
    };
    [terms(0), terms(1), terms(2), terms(3)]
}

/// `a b` of a 3x3 matrix and a 3xC one, each entry with nalgebra's products and sums in
/// their order, `c_ij = (a_i0 b_0j + a_i1 b_1j) + a_i2 b_2j` (nalgebra's static-size
/// products are one `a_ik b_kj` column step after the other): the same bits as `a * b` for
/// `f64`, and inlined, for lanes, where nalgebra's generic product was called out of line.
#[inline(always)]
pub(crate) fn mul3<L: Lane, const C: usize>(
    a: &Matrix3<L>,
    b: &SMatrix<L, 3, C>,
) -> SMatrix<L, 3, C> {
    // Column-major storage filled by loops: nalgebra's `from_fn` and `std::array::from_fn`
    // are called out of line for lanes (in SSE2, outside the AVX2 copy).
    let mut c = [[L::zero(); 3]; C];
    for (j, col) in c.iter_mut().enumerate() {
        for (i, v) in col.iter_mut().enumerate() {
            *v = a[(i, 0)] * b[(0, j)] + a[(i, 1)] * b[(1, j)] + a[(i, 2)] * b[(2, j)];
        }
    }
    SMatrix::from_array_storage(ArrayStorage(c))
}

impl<L: Lane> HotModel<L> {
    /// `B`, `C xi_dot` and `G` ([`Model::terms`]) assembled from [`HotModel::sums`]: with `f64`
    /// the scalar terms; with [`F64x4`] four of them, each lane the scalar operations in
    /// their order, so equal to the scalar terms bit for bit (the products are [`mul3`],
    /// nalgebra's order written out).
    #[inline(always)]
    fn terms_parts<K: Arith>(
        &self,
        xi: &SVector<L, 8>,
        xi_dot: &SVector<L, 8>,
    ) -> (SMatrix<L, 8, 8>, SVector<L, 8>, SVector<L, 8>) {
        let Sums {
            r_wb,
            trig,
            w_in,
            x_in,
            y_in,
            s,
            kr,
            h_p,
            h_w,
            h_eta,
            g_eta,
            e_z_b,
            ..
        } = self.sums::<K>(xi, xi_dot);
        let g = self.gravity;
        let [sf, cf, st, ct] = trig;
        let (z, o) = (L::zero(), L::one());
        // `euler_rate_matrix_sc` and `skew`, written for a lane.
        let q = Matrix3::new(o, z, -st, z, cf, sf * ct, z, -sf, cf * ct);
        let skew_s = Matrix3::new(z, -s.z, s.y, s.z, z, -s.x, -s.y, s.x, z);
        let qt = q.transpose();
        let d_ww = mul3(&mul3(&qt, &w_in), &q);
        let d_we = mul3(&qt, &x_in);
        let mut b = SMatrix::<L, 8, 8>::from_array_storage(ArrayStorage([[z; 8]; 8]));
        let mut bias = SVector::<L, 8>::from_array_storage(ArrayStorage([[z; 8]]));
        let mut grav = SVector::<L, 8>::from_array_storage(ArrayStorage([[z; 8]]));
        for i in 0..3 {
            b[(i, i)] = self.total_mass;
        }
        // Attitude block, symmetrized (W is symmetric only up to rounding).
        let half = L::splat(0.5);
        for i in 0..3 {
            for j in 0..3 {
                b[(3 + i, 3 + j)] = half * (d_ww[(i, j)] + d_ww[(j, i)]);
            }
        }
        b.fixed_view_mut::<3, 2>(3, 6).copy_from(&d_we);
        b.fixed_view_mut::<2, 3>(6, 3).copy_from(&d_we.transpose());
        b.fixed_view_mut::<2, 2>(6, 6).copy_from(&y_in);
        let rk_ang = -mul3(&mul3(&r_wb, &skew_s), &q);
        let rk_eta = mul3(&r_wb, &kr);
        b.fixed_view_mut::<3, 3>(0, 3).copy_from(&rk_ang);
        b.fixed_view_mut::<3, 2>(0, 6).copy_from(&rk_eta);
        b.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&rk_ang.transpose());
        b.fixed_view_mut::<2, 3>(6, 0)
            .copy_from(&rk_eta.transpose());
        bias.fixed_rows_mut::<3>(0).copy_from(&mul3(&r_wb, &h_p));
        bias.fixed_rows_mut::<3>(3).copy_from(&mul3(&qt, &h_w));
        bias.fixed_rows_mut::<2>(6).copy_from(&h_eta);
        grav[2] = self.total_mass * g;
        let [ax, ay, az] = [s.x, s.y, s.z];
        let [bx, by, bz] = [e_z_b.x, e_z_b.y, e_z_b.z];
        // `s x e_z^B` as nalgebra's `cross` computes it.
        let s_x_ez = Vector3::new(ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx);
        grav.fixed_rows_mut::<3>(3)
            .copy_from(&mul3(&qt, &s_x_ez).map(|v| v * g));
        grav.fixed_rows_mut::<2>(6).copy_from(&g_eta);
        (b, bias, grav)
    }
}

impl HotModel<f64> {
    /// The constants of four models in lanes.
    fn lanes(m: [&HotModel<f64>; 4]) -> HotModel<F64x4> {
        HotModel {
            arm: ArmMoments::lanes(m.map(|v| &v.arm)),
            base_inertia_s: gather_n(m, |v| v.base_inertia_s),
            links_rot: [
                LinkInertia::lanes(m.map(|v| &v.links_rot[0])),
                LinkInertia::lanes(m.map(|v| &v.links_rot[1])),
            ],
            gravity: gather(m, |v| v.gravity),
            total_mass: gather(m, |v| v.total_mass),
            inv_total_mass: gather(m, |v| v.inv_total_mass),
        }
    }
}

/// Four models side by side, to evaluate the forward dynamics of four states at once, one in
/// each SIMD lane ([`ModelX4::forward_dynamics_wrench`]); the models may differ (payload,
/// parameters).
///
/// **Choice:** the batch is of four, the `f64` lanes of an AVX2 register. Each lane computes
/// exactly what [`Model::forward_dynamics_wrench`] computes for it, in the same order and the
/// same arithmetic (the copy [`hot_path`](crate::hot_path) names), so that the results are
/// equal bit for bit (tested); a lane whose mass matrix is singular gets its error and leaves
/// the others alone. A caller with fewer than four states repeats one of them.
///
/// **Choice:** on the portable copy (no AVX2 and FMA, or [`NO_SIMD_VAR`](crate::NO_SIMD_VAR)
/// set) the four states are evaluated one after the other by the scalar code: the lanes in
/// SSE2 pairs take as many instructions as four scalar evaluations (callgrind, +3 %) and ran
/// 1.45x slower (criterion, same run); the lanes in AVX2 with FMA take 2.4x fewer.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelX4 {
    hot: HotModel<F64x4>,
    /// The four models' constants, for the portable copy.
    scalar: [HotModel<f64>; 4],
}

/// Four 8-vectors side by side, entry by entry: `v[i][j]` is entry `i` of the vector of lane
/// `j`, the layout of [`ModelX4::accelerations`] (coordinates `xi` in m and rad, their rates
/// `xi_dot` in m/s and rad/s, accelerations in m/s^2 and rad/s^2, external forces in N and
/// N m).
pub type Lanes8 = [[f64; 4]; 8];

/// The inputs of four forward-dynamics evaluations in lanes ([`ModelX4::accelerations`]):
/// entry `[..][j]` belongs to state `j`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LaneInputs {
    /// The rotors' total thrust along +z of B (N).
    pub thrust: [f64; 4],
    /// The rotors' torque in B, `torque[axis][j]` (N m).
    pub torque: [[f64; 4]; 3],
    /// The joint torques, `tau[joint][j]` (N m).
    pub tau: [[f64; 4]; 2],
    /// The external generalized forces `U_ext`, `external[i][j]` (N, N m).
    pub external: Lanes8,
}

impl LaneInputs {
    /// Sets lane `j` to a rotors' wrench, joint torques (N m) and external forces (N, N m).
    ///
    /// # Panics
    /// If `j` is not a lane (`j >= 4`).
    #[inline]
    pub fn set(&mut self, j: usize, wrench: &BodyWrench, tau: [f64; 2], external: &Vector8) {
        self.thrust[j] = wrench.thrust;
        for a in 0..3 {
            self.torque[a][j] = wrench.torque[a];
        }
        self.tau[0][j] = tau[0];
        self.tau[1][j] = tau[1];
        for i in 0..8 {
            self.external[i][j] = external[i];
        }
    }

    /// Copies lane `from` into lane `to`.
    ///
    /// # Panics
    /// If either is not a lane (`>= 4`).
    #[inline]
    pub fn copy_lane(&mut self, from: usize, to: usize) {
        self.thrust[to] = self.thrust[from];
        for a in 0..3 {
            self.torque[a][to] = self.torque[a][from];
        }
        for t in &mut self.tau {
            t[to] = t[from];
        }
        for e in &mut self.external {
            e[to] = e[from];
        }
    }
}

/// `[v[0], ..., v[3]]` entry by entry: lane `j` of entry `i` is `v[j][i]`.
#[inline(always)]
pub(crate) fn to_lanes(v: &[Vector8; 4]) -> Lanes8 {
    std::array::from_fn(|i| [v[0][i], v[1][i], v[2][i], v[3][i]])
}

/// A [`Lanes8`] as the hot path's vector of lanes.
#[inline(always)]
fn lane_vector(v: &Lanes8) -> SVector<F64x4, 8> {
    SVector::<F64x4, 8>::from_fn(|i, _| F64x4(v[i]))
}

impl ModelX4 {
    /// The four models' constants in lanes (model `j` in lane `j`).
    pub fn new(models: [&Model; 4]) -> ModelX4 {
        ModelX4 {
            hot: HotModel::lanes(models.map(|m| &m.hot)),
            scalar: models.map(|m| m.hot),
        }
    }

    /// [`ModelX4::accelerations`] on the portable copy: the four evaluations one after the
    /// other, each exactly [`Model::forward_dynamics_wrench_with`] in the arithmetic `K`.
    #[inline(always)]
    pub(crate) fn accelerations_each<K: Arith>(
        &self,
        xi: &Lanes8,
        xi_dot: &Lanes8,
        inputs: &LaneInputs,
        acc: &mut Lanes8,
    ) -> [bool; 4] {
        let lane = |v: &Lanes8, j: usize| Vector8::from_fn(|i, _| v[i][j]);
        std::array::from_fn(|j| {
            let (a, ok) = self.scalar[j].forward_dynamics_wrench::<K>(
                &lane(xi, j),
                &lane(xi_dot, j),
                inputs.thrust[j],
                Vector3::new(
                    inputs.torque[0][j],
                    inputs.torque[1][j],
                    inputs.torque[2][j],
                ),
                [inputs.tau[0][j], inputs.tau[1][j]],
                &lane(&inputs.external, j),
            );
            for i in 0..8 {
                acc[i][j] = if ok { a[i] } else { f64::NAN };
            }
            ok
        })
    }

    /// [`ModelX4::accelerations`] in the arithmetic `K` (in lanes: the dispatched path on
    /// x86-64 CPUs with AVX2 and FMA).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    #[inline(always)]
    pub(crate) fn accelerations_with<K: Arith>(
        &self,
        xi: &Lanes8,
        xi_dot: &Lanes8,
        inputs: &LaneInputs,
        acc: &mut Lanes8,
    ) -> [bool; 4] {
        let torque = Vector3::new(
            F64x4(inputs.torque[0]),
            F64x4(inputs.torque[1]),
            F64x4(inputs.torque[2]),
        );
        let (a, ok) = self.hot.forward_dynamics_wrench::<K>(
            &lane_vector(xi),
            &lane_vector(xi_dot),
            F64x4(inputs.thrust),
            torque,
            [F64x4(inputs.tau[0]), F64x4(inputs.tau[1])],
            &lane_vector(&inputs.external),
        );
        let nan = F64x4([f64::NAN; 4]);
        for i in 0..8 {
            acc[i] = F64x4::select(ok, a[i], nan).0;
        }
        ok.map(|m| m != 0)
    }

    /// [`Model::forward_dynamics_wrench`] of model `j` at state `j`, for the four `j` at once,
    /// with everything in lanes (entry `[i][j]` of state `j`, see [`Lanes8`] and
    /// [`LaneInputs`]), the layout of a caller that keeps four runs side by side: writes the
    /// accelerations `xi_ddot` (m/s^2, rad/s^2) into `acc` and returns, per lane, whether `B`
    /// was positive definite there (where it was not, that lane of `acc` is NaN and the
    /// others are unchanged by it). Each lane equals the scalar evaluation bit for bit. Runs
    /// the copy [`hot_path`](crate::hot_path) names.
    #[inline]
    pub fn accelerations(
        &self,
        xi: &Lanes8,
        xi_dot: &Lanes8,
        inputs: &LaneInputs,
        acc: &mut Lanes8,
    ) -> [bool; 4] {
        crate::dispatch::accelerations_x4(self, xi, xi_dot, inputs, acc)
    }

    /// [`Model::terms`] of model `j` at state `j` (`xi[i][j]`, `xi_dot[i][j]`, see [`Lanes8`]),
    /// for the four `j` at once: each equal to `Model::terms` of that model and state bit for
    /// bit. Runs the copy [`hot_path`](crate::hot_path) names (in lanes with fused
    /// multiply-adds, or the four scalar evaluations in turn).
    #[inline]
    pub fn terms(&self, xi: &Lanes8, xi_dot: &Lanes8) -> [DynamicsTerms; 4] {
        crate::dispatch::terms_x4(self, xi, xi_dot)
    }

    /// [`ModelX4::terms`] in the arithmetic `K`, in lanes: `B`, `C xi_dot`, `G` with the four
    /// lanes in each entry ([`terms_of_lanes`] takes lane `j` of each).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    #[inline(always)]
    pub(crate) fn terms_with<K: Arith>(&self, xi: &Lanes8, xi_dot: &Lanes8) -> TermsLanes {
        let (b, bias, grav) = self
            .hot
            .terms_parts::<K>(&lane_vector(xi), &lane_vector(xi_dot));
        TermsLanes {
            mass_matrix: b.data.0,
            bias: bias.data.0[0],
            gravity: grav.data.0[0],
        }
    }

    /// [`ModelX4::terms`] on the portable copy: the four scalar evaluations in turn.
    #[inline(always)]
    pub(crate) fn terms_each<K: Arith>(&self, xi: &Lanes8, xi_dot: &Lanes8) -> [DynamicsTerms; 4] {
        let lane = |v: &Lanes8, j: usize| Vector8::from_fn(|i, _| v[i][j]);
        std::array::from_fn(|j| {
            let (mass_matrix, bias, gravity) =
                self.scalar[j].terms_parts::<K>(&lane(xi, j), &lane(xi_dot, j));
            DynamicsTerms {
                mass_matrix,
                bias,
                gravity,
            }
        })
    }

    /// [`Model::forward_dynamics_wrench`] of model `j` at state `j`, for the four `j` at once
    /// (the wrenches `wrench[j]`, joint torques `tau[j]` (N m), external forces
    /// `external[j]` (N, N m)): the accelerations (m/s^2, rad/s^2), or the error of a lane
    /// whose `B` is not positive definite. The states one by one: it puts them in lanes and
    /// calls [`ModelX4::accelerations`].
    #[inline]
    pub fn forward_dynamics_wrench(
        &self,
        xi: &[Vector8; 4],
        xi_dot: &[Vector8; 4],
        wrench: &[BodyWrench; 4],
        tau: &[[f64; 2]; 4],
        external: &[Vector8; 4],
    ) -> [Result<Vector8, SingularMassMatrix>; 4] {
        let mut inputs = LaneInputs::default();
        for j in 0..4 {
            inputs.set(j, &wrench[j], tau[j], &external[j]);
        }
        let mut acc = [[0.0; 4]; 8];
        let ok = self.accelerations(&to_lanes(xi), &to_lanes(xi_dot), &inputs, &mut acc);
        std::array::from_fn(|j| {
            if ok[j] {
                Ok(Vector8::from_fn(|i, _| acc[i][j]))
            } else {
                Err(SingularMassMatrix)
            }
        })
    }
}

/// Solves `B a = r` for the structured inertia matrix `B = [[M I, K], [K^T, D]]` through the
/// 5x5 Schur complement `S = D - K^T K / M` (Cholesky, written out for the fixed size; only
/// the lower triangles of `B` and `S` are read). Fails with [`SingularMassMatrix`] if `M` or
/// a pivot of `S` is not positive (or is NaN), i.e. if `B` is not positive definite.
#[inline]
pub fn solve_mass_matrix(b: &Matrix8, r: &Vector8) -> Result<Vector8, SingularMassMatrix> {
    let m = b[(0, 0)];
    if m <= 0.0 || m.is_nan() {
        return Err(SingularMassMatrix);
    }
    let inv_m = 1.0 / m;
    // K is rows 0..3, columns 3..8 of B: column i of K is kc[i].
    let kc: [[f64; 3]; 5] = std::array::from_fn(|i| [b[(0, 3 + i)], b[(1, 3 + i)], b[(2, 3 + i)]]);
    let rp = [r[0], r[1], r[2]];
    let dot3 = |a: &[f64; 3], c: &[f64; 3]| a[0] * c[0] + a[1] * c[1] + a[2] * c[2];
    // Lower triangle of S and the reduced right-hand side r_q - K^T r_p / M.
    let mut l = [[0.0f64; 5]; 5];
    let mut y = [0.0f64; 5];
    for i in 0..5 {
        for j in 0..=i {
            l[i][j] = b[(3 + i, 3 + j)] - dot3(&kc[i], &kc[j]) * inv_m;
        }
        y[i] = r[3 + i] - dot3(&kc[i], &rp) * inv_m;
    }
    cholesky5_solve(&mut l, &mut y).ok_or(SingularMassMatrix)?;
    let mut a = Vector8::zeros();
    for c in 0..3 {
        let kq: f64 = (0..5).map(|i| kc[i][c] * y[i]).sum();
        a[c] = (rp[c] - kq) * inv_m;
    }
    for i in 0..5 {
        a[3 + i] = y[i];
    }
    Ok(a)
}
