//! Spatial vector algebra in Featherstone's notation ("Rigid Body Dynamics Algorithms",
//! Springer 2008, ch. 2): 6-D motion and force vectors written as an angular part and a
//! linear part, both in the coordinates of one frame, and the Plücker transforms between
//! frames.
//!
//! - [`Motion`] `(w, v)`: angular velocity (rad/s) and the velocity of the point at the
//!   frame's origin (m/s); accelerations alike.
//! - [`Force`] `(n, f)`: moment about the frame's origin (N m) and force (N); momenta alike.
//! - [`Transform`] `X` from frame A to frame B: rotation `E` (A's coordinates to B's) and the
//!   position `r` of B's origin in A; `X m = (E w, E (v - r x w))`.
//! - [`Inertia`]: a rigid body's spatial inertia about a frame's origin: mass `m`, first
//!   moment `h = m c` (kg m) and rotational inertia about the origin `Ibar = I_c - m [c]x^2`.

use nalgebra::{Matrix3, Vector3};

/// A spatial motion vector `(w, v)` (rad/s, m/s, or their rates).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Motion<T: nalgebra::Scalar = f64> {
    /// Angular part `w`.
    pub ang: Vector3<T>,
    /// Linear part `v`: of the point at the frame's origin.
    pub lin: Vector3<T>,
}

/// A spatial force vector `(n, f)` (N m, N, or momenta kg m^2/s, kg m/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Force<T: nalgebra::Scalar = f64> {
    /// Moment about the frame's origin `n`.
    pub ang: Vector3<T>,
    /// Force `f`.
    pub lin: Vector3<T>,
}

/// A Plücker transform from frame A (the parent) to frame B (the child).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform<T = f64> {
    /// `E`: takes A's coordinates to B's (`E = R_AB^T`, `R_AB` the rotation of B in A).
    pub rot: Matrix3<T>,
    /// `r`: the origin of B in A's coordinates (m).
    pub pos: Vector3<T>,
}

/// A rigid body's spatial inertia about the origin of a frame, in its coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertia<T = f64> {
    /// Mass `m` (kg).
    pub mass: T,
    /// First moment `h = m c` (kg m), `c` the centre of mass.
    pub h: Vector3<T>,
    /// Rotational inertia about the origin, `Ibar = I_c - m [c]x [c]x` (kg m^2).
    pub ibar: Matrix3<T>,
}

impl Motion {
    /// The zero motion.
    pub fn zero() -> Motion {
        Motion::default()
    }

    /// `self x m` (Featherstone's `crm`): the rate of a motion `m` carried by a frame moving
    /// at `self`.
    #[inline(always)]
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion {
            ang: self.ang.cross(&m.ang),
            lin: self.ang.cross(&m.lin) + self.lin.cross(&m.ang),
        }
    }

    /// `self x* f` (Featherstone's `crf`): the rate of a force `f` carried by a frame moving
    /// at `self`.
    #[inline(always)]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force {
            ang: self.ang.cross(&f.ang) + self.lin.cross(&f.lin),
            lin: self.ang.cross(&f.lin),
        }
    }

    /// `self s`.
    #[inline(always)]
    pub fn scaled(&self, s: f64) -> Motion {
        Motion {
            ang: self.ang * s,
            lin: self.lin * s,
        }
    }

    /// The power `m . f` of a force on a motion (W).
    #[inline(always)]
    pub fn dot(&self, f: &Force) -> f64 {
        self.ang.dot(&f.ang) + self.lin.dot(&f.lin)
    }
}

impl std::ops::Add for Motion {
    type Output = Motion;
    #[inline(always)]
    fn add(self, o: Motion) -> Motion {
        Motion {
            ang: self.ang + o.ang,
            lin: self.lin + o.lin,
        }
    }
}

impl std::ops::Add for Force {
    type Output = Force;
    #[inline(always)]
    fn add(self, o: Force) -> Force {
        Force {
            ang: self.ang + o.ang,
            lin: self.lin + o.lin,
        }
    }
}

impl std::ops::AddAssign for Force {
    #[inline(always)]
    fn add_assign(&mut self, o: Force) {
        self.ang += o.ang;
        self.lin += o.lin;
    }
}

impl std::ops::Sub for Force {
    type Output = Force;
    #[inline(always)]
    fn sub(self, o: Force) -> Force {
        Force {
            ang: self.ang - o.ang,
            lin: self.lin - o.lin,
        }
    }
}

impl Transform {
    /// The identity.
    pub fn identity() -> Transform {
        Transform {
            rot: Matrix3::identity(),
            pos: Vector3::zeros(),
        }
    }

    /// The transform to a frame B whose rotation in A is `r_ab` and whose origin in A is `p`.
    #[inline(always)]
    pub fn from_pose(r_ab: &Matrix3<f64>, p: &Vector3<f64>) -> Transform {
        Transform {
            rot: r_ab.transpose(),
            pos: *p,
        }
    }

    /// `X m`: a motion in A's coordinates to B's.
    #[inline(always)]
    pub fn apply_motion(&self, m: &Motion) -> Motion {
        Motion {
            ang: self.rot * m.ang,
            lin: self.rot * (m.lin - self.pos.cross(&m.ang)),
        }
    }

    /// `X^-1 m`: a motion in B's coordinates to A's.
    #[inline(always)]
    pub fn inv_apply_motion(&self, m: &Motion) -> Motion {
        let ang = self.rot.tr_mul(&m.ang);
        Motion {
            ang,
            lin: self.rot.tr_mul(&m.lin) + self.pos.cross(&ang),
        }
    }

    /// `X* f`: a force in A's coordinates to B's.
    #[inline(always)]
    pub fn apply_force(&self, f: &Force) -> Force {
        Force {
            ang: self.rot * (f.ang - self.pos.cross(&f.lin)),
            lin: self.rot * f.lin,
        }
    }

    /// `X^T f` (`= X*^-1 f`): a force in B's coordinates to A's.
    #[inline(always)]
    pub fn inv_apply_force(&self, f: &Force) -> Force {
        let lin = self.rot.tr_mul(&f.lin);
        Force {
            ang: self.rot.tr_mul(&f.ang) + self.pos.cross(&lin),
            lin,
        }
    }
}

/// `[a]x [b]x` for vectors `a`, `b`: `b a^T - (a . b) I`.
#[inline(always)]
fn skew_skew(a: &Vector3<f64>, b: &Vector3<f64>) -> Matrix3<f64> {
    let mut m = b * a.transpose();
    let d = a.dot(b);
    for i in 0..3 {
        m[(i, i)] -= d;
    }
    m
}

impl Inertia {
    /// A body of mass `mass` (kg) with centre of mass `com` (m) and inertia `i_c` about it
    /// (kg m^2), all in the frame's coordinates.
    pub fn from_body(mass: f64, com: &Vector3<f64>, i_c: &Matrix3<f64>) -> Inertia {
        Inertia {
            mass,
            h: com * mass,
            ibar: i_c - skew_skew(com, com) * mass,
        }
    }

    /// Zero mass.
    pub fn zero() -> Inertia {
        Inertia {
            mass: 0.0,
            h: Vector3::zeros(),
            ibar: Matrix3::zeros(),
        }
    }

    /// `I m`: the momentum of the body moving at `m`.
    #[inline(always)]
    pub fn mul_motion(&self, m: &Motion) -> Force {
        Force {
            ang: self.ibar * m.ang + self.h.cross(&m.lin),
            lin: m.lin * self.mass - self.h.cross(&m.ang),
        }
    }

    /// `X^T I X`: the inertia, given in B's coordinates, in A's (about A's origin).
    #[inline(always)]
    pub fn to_parent(&self, x: &Transform) -> Inertia {
        let e = &x.rot;
        let r = &x.pos;
        let h_rot = e.tr_mul(&self.h);
        let ibar_rot = sym_congruence(e, &self.ibar);
        let h = h_rot + r * self.mass;
        // Ibar_A = E^T Ibar E - [E^T h]x [r]x - [r]x [E^T h]x - m [r]x [r]x
        //        = E^T Ibar E - [r]x [h]x - [E^T h]x [r]x  (with h = E^T h + m r).
        let ibar = ibar_rot - skew_skew(r, &h) - skew_skew(&h_rot, r);
        Inertia {
            mass: self.mass,
            h,
            ibar,
        }
    }

    /// Adds a point mass `mass` (kg) at `p` (m).
    pub fn add_point_mass(&mut self, mass: f64, p: &Vector3<f64>) {
        self.mass += mass;
        self.h += p * mass;
        self.ibar -= skew_skew(p, p) * mass;
    }
}

impl std::ops::AddAssign for Inertia {
    #[inline(always)]
    fn add_assign(&mut self, o: Inertia) {
        self.mass += o.mass;
        self.h += o.h;
        self.ibar += o.ibar;
    }
}

/// An articulated-body inertia (Featherstone 2008, sec. 7.1): a symmetric 6x6 matrix
/// `[[A, B], [B^T, C]]` in 3x3 blocks, taking a motion `(w, v)` to the force
/// `(A w + B v, B^T w + C v)`. A rigid body's is `A = Ibar`, `B = [h]x`, `C = m 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArticulatedInertia<T = f64> {
    /// Angular-angular block `A` (kg m^2).
    pub a: Matrix3<T>,
    /// Angular-linear block `B` (kg m).
    pub b: Matrix3<T>,
    /// Linear-linear block `C` (kg).
    pub c: Matrix3<T>,
}

impl ArticulatedInertia {
    /// Zero.
    pub const ZERO: ArticulatedInertia = ArticulatedInertia {
        a: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        b: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        c: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// The rigid body's inertia as an articulated one.
    #[inline(always)]
    pub fn from_rigid(i: &Inertia) -> ArticulatedInertia {
        ArticulatedInertia {
            a: i.ibar,
            b: crate::kinematics::skew(&i.h),
            c: Matrix3::from_diagonal_element(i.mass),
        }
    }

    /// `IA m`.
    #[inline(always)]
    pub fn mul_motion(&self, m: &Motion) -> Force {
        Force {
            ang: self.a * m.ang + self.b * m.lin,
            lin: self.b.tr_mul(&m.ang) + self.c * m.lin,
        }
    }

    /// `self - U U^T / d` for `U = (un, uf)`.
    #[inline(always)]
    pub fn sub_rank_one(&mut self, u: &Force, inv_d: f64) {
        let (un, uf) = (u.ang * inv_d, u.lin);
        self.a -= un * u.ang.transpose();
        self.b -= un * uf.transpose();
        self.c -= (uf * inv_d) * uf.transpose();
    }

    /// `X^T IA X`: the inertia, given in B's coordinates, in A's. With
    /// `X = diag(E, E) [[1, 0], [-[r]x, 1]]` and `A' = E^T A E` (and so on):
    /// `C_A = C'`, `B_A = B' + [r]x C'`, `A_A = A' - B' [r]x - (B_A [r]x)^T`.
    #[inline(always)]
    pub fn to_parent(&self, x: &Transform) -> ArticulatedInertia {
        let e = &x.rot;
        let r = &x.pos;
        let a1 = sym_congruence(e, &self.a);
        let c1 = sym_congruence(e, &self.c);
        let b1 = e.tr_mul(&(self.b * e));
        let b2 = b1 + skew_mul(r, &c1);
        let a2 = a1 - mul_skew(&b1, r) - mul_skew(&b2, r).transpose();
        ArticulatedInertia {
            a: a2,
            b: b2,
            c: c1,
        }
    }

    /// `IA S` for a joint whose motion subspace is `(axis, 0)` (revolute) or `(0, axis)`
    /// (prismatic).
    #[inline(always)]
    pub fn mul_axis(&self, axis: &Vector3<f64>, revolute: bool) -> Force {
        if revolute {
            Force {
                ang: self.a * axis,
                lin: self.b.tr_mul(axis),
            }
        } else {
            Force {
                ang: self.b * axis,
                lin: self.c * axis,
            }
        }
    }
}

/// `E^T M E` for a symmetric `M` (the upper triangle computed, then mirrored).
#[inline(always)]
fn sym_congruence(e: &Matrix3<f64>, m: &Matrix3<f64>) -> Matrix3<f64> {
    let t = m * e;
    let mut out = Matrix3::zeros();
    for j in 0..3 {
        for i in 0..=j {
            let v = e[(0, i)] * t[(0, j)] + e[(1, i)] * t[(1, j)] + e[(2, i)] * t[(2, j)];
            out[(i, j)] = v;
            out[(j, i)] = v;
        }
    }
    out
}

/// `M [r]x`.
#[inline(always)]
fn mul_skew(m: &Matrix3<f64>, r: &Vector3<f64>) -> Matrix3<f64> {
    let (c0, c1, c2) = (m.column(0), m.column(1), m.column(2));
    Matrix3::from_columns(&[
        c1 * r.z - c2 * r.y,
        c2 * r.x - c0 * r.z,
        c0 * r.y - c1 * r.x,
    ])
}

/// `[r]x M`.
#[inline(always)]
fn skew_mul(r: &Vector3<f64>, m: &Matrix3<f64>) -> Matrix3<f64> {
    Matrix3::from_columns(&[
        r.cross(&m.column(0).into_owned()),
        r.cross(&m.column(1).into_owned()),
        r.cross(&m.column(2).into_owned()),
    ])
}

impl std::ops::AddAssign for ArticulatedInertia {
    #[inline(always)]
    fn add_assign(&mut self, o: ArticulatedInertia) {
        self.a += o.a;
        self.b += o.b;
        self.c += o.c;
    }
}

/// The articulated-body algorithm's operations over an arithmetic `A` ([`crate::arith::Plain`]: each
/// product and sum rounded, in the order written; [`crate::arith::Fused`]: each product fused
/// into the sum that consumes it) and a number type `T` ([`crate::lanes::Lane`]: one `f64`, or
/// four robots' numbers in SIMD lanes, each lane the operations of the `f64` evaluation in
/// their order). Sums of three products are summed left to right. Everything is written out
/// entry by entry for lanes (no `nalgebra` operator or constructor taking a closure: over
/// lanes those were called out of line, outside the copy built for AVX2), the same operations
/// as `nalgebra`'s (`m v` is `(m_i0 v_0 + m_i1 v_1) + m_i2 v_2`, `m^T v` alike by columns);
/// one `f64` keeps `nalgebra`'s operators (`if T::SCALAR`, decided at compile time: LLVM
/// vectorizes them better there, the written-out sums took 10 % more instructions).
pub(crate) mod with {
    use super::{ArticulatedInertia, Force, Inertia, Motion};
    use crate::arith::Arith;
    use crate::lanes::Lane;
    use nalgebra::{ArrayStorage, Matrix3, Vector3};

    /// The 3x3 matrix of the columns `c`.
    #[inline(always)]
    pub(crate) fn mat3<T: Lane>(c: [[T; 3]; 3]) -> Matrix3<T> {
        Matrix3::from_array_storage(ArrayStorage(c))
    }

    /// The zero 3x3 matrix.
    #[inline(always)]
    pub(crate) fn zeros3<T: Lane>() -> Matrix3<T> {
        mat3([[T::zero(); 3]; 3])
    }

    /// The 3x3 identity.
    #[inline(always)]
    pub(crate) fn identity3<T: Lane>() -> Matrix3<T> {
        let (z, o) = (T::zero(), T::one());
        mat3([[o, z, z], [z, o, z], [z, z, o]])
    }

    /// The zero 3-vector.
    #[inline(always)]
    pub(crate) fn zero3<T: Lane>() -> Vector3<T> {
        Vector3::new(T::zero(), T::zero(), T::zero())
    }

    /// The zero force (or motion, [`zero_motion`]).
    #[inline(always)]
    pub(crate) fn zero_force<T: Lane>() -> Force<T> {
        Force {
            ang: zero3(),
            lin: zero3(),
        }
    }

    /// The zero motion.
    #[inline(always)]
    pub(crate) fn zero_motion<T: Lane>() -> Motion<T> {
        Motion {
            ang: zero3(),
            lin: zero3(),
        }
    }

    /// `a + b`.
    #[inline(always)]
    pub(crate) fn add3<T: Lane>(a: &Vector3<T>, b: &Vector3<T>) -> Vector3<T> {
        if T::SCALAR {
            return a + b;
        }
        Vector3::new(a.x + b.x, a.y + b.y, a.z + b.z)
    }

    /// `a - b`.
    #[inline(always)]
    pub(crate) fn sub3<T: Lane>(a: &Vector3<T>, b: &Vector3<T>) -> Vector3<T> {
        if T::SCALAR {
            return a - b;
        }
        Vector3::new(a.x - b.x, a.y - b.y, a.z - b.z)
    }

    /// `a s`.
    #[inline(always)]
    pub(crate) fn scale3<T: Lane>(a: &Vector3<T>, s: T) -> Vector3<T> {
        if T::SCALAR {
            return a * s;
        }
        Vector3::new(a.x * s, a.y * s, a.z * s)
    }

    /// `a + b` for motions.
    #[inline(always)]
    pub(crate) fn motion_add<T: Lane>(a: &Motion<T>, b: &Motion<T>) -> Motion<T> {
        Motion {
            ang: add3(&a.ang, &b.ang),
            lin: add3(&a.lin, &b.lin),
        }
    }

    /// `m s`.
    #[inline(always)]
    pub(crate) fn scaled<T: Lane>(m: &Motion<T>, s: T) -> Motion<T> {
        Motion {
            ang: scale3(&m.ang, s),
            lin: scale3(&m.lin, s),
        }
    }

    /// `a - b` for forces.
    #[inline(always)]
    pub(crate) fn force_sub<T: Lane>(a: &Force<T>, b: &Force<T>) -> Force<T> {
        Force {
            ang: sub3(&a.ang, &b.ang),
            lin: sub3(&a.lin, &b.lin),
        }
    }

    /// `a + b` for 3x3 matrices, into `a`.
    #[inline(always)]
    fn mat_add_assign<T: Lane>(a: &mut Matrix3<T>, b: &Matrix3<T>) {
        if T::SCALAR {
            *a += b;
            return;
        }
        for j in 0..3 {
            for i in 0..3 {
                a[(i, j)] += b[(i, j)];
            }
        }
    }

    /// `a + b` for articulated inertias, into `a`.
    #[inline(always)]
    pub(crate) fn articulated_add_assign<T: Lane>(
        a: &mut ArticulatedInertia<T>,
        b: &ArticulatedInertia<T>,
    ) {
        mat_add_assign(&mut a.a, &b.a);
        mat_add_assign(&mut a.b, &b.b);
        mat_add_assign(&mut a.c, &b.c);
    }

    /// `a + b` for 3x3 matrices, as a value.
    #[inline(always)]
    fn mat_sum<T: Lane>(a: &Matrix3<T>, b: &Matrix3<T>) -> Matrix3<T> {
        if T::SCALAR {
            return a + b;
        }
        let e = |i: usize, j: usize| a[(i, j)] + b[(i, j)];
        mat3([
            [e(0, 0), e(1, 0), e(2, 0)],
            [e(0, 1), e(1, 1), e(2, 1)],
            [e(0, 2), e(1, 2), e(2, 2)],
        ])
    }

    /// `a + b` for articulated inertias, as a value (the entries' sums of
    /// [`articulated_add_assign`]).
    #[inline(always)]
    pub(crate) fn articulated_sum<T: Lane>(
        a: &ArticulatedInertia<T>,
        b: &ArticulatedInertia<T>,
    ) -> ArticulatedInertia<T> {
        ArticulatedInertia {
            a: mat_sum(&a.a, &b.a),
            b: mat_sum(&a.b, &b.b),
            c: mat_sum(&a.c, &b.c),
        }
    }

    /// The rigid body's inertia as an articulated one (`A = Ibar`, `B = [h]x`, `C = m 1`).
    #[inline(always)]
    pub(crate) fn articulated<T: Lane>(i: &Inertia<T>) -> ArticulatedInertia<T> {
        let (z, h, m) = (T::zero(), &i.h, i.mass);
        if T::SCALAR {
            return ArticulatedInertia {
                a: i.ibar,
                b: Matrix3::new(z, -h.z, h.y, h.z, z, -h.x, -h.y, h.x, z),
                c: Matrix3::from_diagonal_element(m),
            };
        }
        ArticulatedInertia {
            a: i.ibar,
            b: mat3([[z, h.z, -h.y], [-h.z, z, h.x], [h.y, -h.x, z]]),
            c: mat3([[m, z, z], [z, m, z], [z, z, m]]),
        }
    }

    /// `a x b`, as `nalgebra`'s `cross` (`a_y b_z - a_z b_y`, ...).
    #[inline(always)]
    pub(crate) fn cross_plain<T: Lane>(a: &Vector3<T>, b: &Vector3<T>) -> Vector3<T> {
        if T::SCALAR {
            return a.cross(b);
        }
        Vector3::new(
            a.y * b.z - a.z * b.y,
            a.z * b.x - a.x * b.z,
            a.x * b.y - a.y * b.x,
        )
    }

    /// `m v` as `nalgebra`'s product: `(m_i0 v_0 + m_i1 v_1) + m_i2 v_2`, never fused.
    #[inline(always)]
    pub(crate) fn mul_plain<T: Lane>(m: &Matrix3<T>, v: &Vector3<T>) -> Vector3<T> {
        if T::SCALAR {
            return m * v;
        }
        let row = |i: usize| m[(i, 0)] * v.x + m[(i, 1)] * v.y + m[(i, 2)] * v.z;
        Vector3::new(row(0), row(1), row(2))
    }

    /// `m^T v` as `nalgebra`'s `tr_mul`: `(m_0j v_0 + m_1j v_1) + m_2j v_2`, never fused.
    #[inline(always)]
    pub(crate) fn tr_mul_plain<T: Lane>(m: &Matrix3<T>, v: &Vector3<T>) -> Vector3<T> {
        if T::SCALAR {
            return m.tr_mul(v);
        }
        let col = |j: usize| m[(0, j)] * v.x + m[(1, j)] * v.y + m[(2, j)] * v.z;
        Vector3::new(col(0), col(1), col(2))
    }

    /// `a . b`.
    #[inline(always)]
    pub(crate) fn dot<A: Arith, T: Lane>(a: &Vector3<T>, b: &Vector3<T>) -> T {
        A::dot3([a.x, a.y, a.z], [b.x, b.y, b.z])
    }

    /// `a x b`.
    #[inline(always)]
    pub(crate) fn cross<A: Arith, T: Lane>(a: &Vector3<T>, b: &Vector3<T>) -> Vector3<T> {
        let [x, y, z] = A::cross([a.x, a.y, a.z], [b.x, b.y, b.z]);
        Vector3::new(x, y, z)
    }

    /// `a s + c`.
    #[inline(always)]
    pub(crate) fn axpy<A: Arith, T: Lane>(a: &Vector3<T>, s: T, c: &Vector3<T>) -> Vector3<T> {
        Vector3::new(
            A::mul_add(a.x, s, c.x),
            A::mul_add(a.y, s, c.y),
            A::mul_add(a.z, s, c.z),
        )
    }

    /// `m s + c` for motions.
    #[inline(always)]
    pub(crate) fn motion_axpy<A: Arith, T: Lane>(m: &Motion<T>, s: T, c: &Motion<T>) -> Motion<T> {
        Motion {
            ang: axpy::<A, T>(&m.ang, s, &c.ang),
            lin: axpy::<A, T>(&m.lin, s, &c.lin),
        }
    }

    /// Row `i` of `m`.
    #[inline(always)]
    fn row<T: Lane>(m: &Matrix3<T>, i: usize) -> [T; 3] {
        [m[(i, 0)], m[(i, 1)], m[(i, 2)]]
    }

    /// Column `j` of `m` (`j` below 3), each arm by constant indices: a matrix whose
    /// column is chosen at run time is then not kept in memory to be indexed.
    #[inline(always)]
    pub(crate) fn column<T: Lane>(m: &Matrix3<T>, j: usize) -> [T; 3] {
        let c = |j: usize| [m[(0, j)], m[(1, j)], m[(2, j)]];
        match j {
            0 => c(0),
            1 => c(1),
            2 => c(2),
            _ => unreachable!("a column of a 3x3 matrix"),
        }
    }

    /// `m v`.
    #[inline(always)]
    pub(crate) fn mv<A: Arith, T: Lane>(m: &Matrix3<T>, v: &Vector3<T>) -> Vector3<T> {
        let v = [v.x, v.y, v.z];
        if T::SCALAR {
            return Vector3::from_fn(|i, _| A::dot3(row(m, i), v));
        }
        Vector3::new(
            A::dot3(row(m, 0), v),
            A::dot3(row(m, 1), v),
            A::dot3(row(m, 2), v),
        )
    }

    /// `a b^T`.
    #[inline(always)]
    pub(crate) fn mmt<A: Arith, T: Lane>(a: &Matrix3<T>, b: &Matrix3<T>) -> Matrix3<T> {
        if T::SCALAR {
            return Matrix3::from_fn(|i, j| A::dot3(row(a, i), row(b, j)));
        }
        let mut c = [[T::zero(); 3]; 3];
        for (j, col) in c.iter_mut().enumerate() {
            for (i, v) in col.iter_mut().enumerate() {
                *v = A::dot3(row(a, i), row(b, j));
            }
        }
        mat3(c)
    }

    /// `m + u w^T`; only the upper triangle computed and then mirrored when `sym` (`m` and
    /// `u w^T` symmetric).
    #[inline(always)]
    fn add_outer<A: Arith, T: Lane>(m: &mut Matrix3<T>, u: &Vector3<T>, w: &Vector3<T>, sym: bool) {
        for j in 0..3 {
            for i in 0..3 {
                if !sym || i <= j {
                    m[(i, j)] = A::mul_add(u[i], w[j], m[(i, j)]);
                }
            }
        }
        if sym {
            (m[(1, 0)], m[(2, 0)], m[(2, 1)]) = (m[(0, 1)], m[(0, 2)], m[(1, 2)]);
        }
    }

    /// `self x m`.
    #[inline(always)]
    pub(crate) fn cross_motion<A: Arith, T: Lane>(s: &Motion<T>, m: &Motion<T>) -> Motion<T> {
        let l1 = cross::<A, T>(&s.ang, &m.lin);
        let l2 = cross::<A, T>(&s.lin, &m.ang);
        Motion {
            ang: cross::<A, T>(&s.ang, &m.ang),
            lin: add3(&l1, &l2),
        }
    }

    /// `s x* f`.
    #[inline(always)]
    pub(crate) fn cross_force<A: Arith, T: Lane>(s: &Motion<T>, f: &Force<T>) -> Force<T> {
        let a1 = cross::<A, T>(&s.ang, &f.ang);
        let a2 = cross::<A, T>(&s.lin, &f.lin);
        Force {
            ang: add3(&a1, &a2),
            lin: cross::<A, T>(&s.ang, &f.lin),
        }
    }

    /// `m . f`.
    #[inline(always)]
    pub(crate) fn power<A: Arith, T: Lane>(m: &Motion<T>, f: &Force<T>) -> T {
        A::mul_add(
            m.lin.z,
            f.lin.z,
            A::mul_add(
                m.lin.y,
                f.lin.y,
                A::mul_add(m.lin.x, f.lin.x, dot::<A, T>(&m.ang, &f.ang)),
            ),
        )
    }

    /// `I m` of a rigid inertia.
    #[inline(always)]
    pub(crate) fn inertia_mul<A: Arith, T: Lane>(i: &Inertia<T>, m: &Motion<T>) -> Force<T> {
        Force {
            ang: add3(&mv::<A, T>(&i.ibar, &m.ang), &cross::<A, T>(&i.h, &m.lin)),
            lin: sub3(&scale3(&m.lin, i.mass), &cross::<A, T>(&i.h, &m.ang)),
        }
    }

    /// `[a]x [b]x` terms of [`inertia_moved`]: `d = h_rot . o + o . h` and entry `(k, j)` of
    /// `R Ibar R^T` (`rt`) less `h o^T + o h_rot^T`, plus `d` on the diagonal; both
    /// triangles.
    #[inline(always)]
    fn moved_ibar<A: Arith, T: Lane>(
        rt: impl Fn(usize, usize) -> T,
        h: &Vector3<T>,
        h_rot: &Vector3<T>,
        o: &Vector3<T>,
    ) -> Matrix3<T> {
        // [a]x [b]x = b a^T - (a . b) I, for (a, b) = (o, h) and (h_rot, o).
        let d = A::mul_add(
            h_rot.z,
            o.z,
            A::mul_add(h_rot.y, o.y, A::mul_add(h_rot.x, o.x, dot::<A, T>(o, h))),
        );
        let e = |k: usize, j: usize| {
            let v = rt(k, j) - A::mul_add(h[k], o[j], o[k] * h_rot[j]);
            if k == j {
                v + d
            } else {
                v
            }
        };
        // The upper triangle as values by constant indices, mirrored (not a matrix in memory
        // written entry by entry).
        let (m00, m01, m11) = (e(0, 0), e(0, 1), e(1, 1));
        let (m02, m12, m22) = (e(0, 2), e(1, 2), e(2, 2));
        mat3([[m00, m01, m02], [m01, m11, m12], [m02, m12, m22]])
    }

    /// The rigid inertia `i` of a frame at rotation `r` (its axes in the target's
    /// coordinates) and origin `o`, in the target's coordinates about its origin:
    /// `Ibar = R Ibar R^T - [o]x [h]x - [R h]x [o]x` with `h = R h + m o`.
    #[inline(always)]
    pub(crate) fn inertia_moved<A: Arith, T: Lane>(
        i: &Inertia<T>,
        r: &Matrix3<T>,
        o: &Vector3<T>,
    ) -> Inertia<T> {
        let h_rot = mv::<A, T>(r, &i.h);
        let t = mmt::<A, T>(&i.ibar, r);
        let h = axpy::<A, T>(o, i.mass, &h_rot);
        let rt = |k: usize, j: usize| A::dot3(row(r, k), [t[(0, j)], t[(1, j)], t[(2, j)]]);
        Inertia {
            mass: i.mass,
            h,
            ibar: moved_ibar::<A, T>(rt, &h, &h_rot, o),
        }
    }

    /// [`inertia_moved`] for an inertia whose `Ibar` is diagonal, `D`: `R D R^T` as the sum of
    /// `d_l r_l r_l^T` over the columns `r_l` of `R` (the other terms as there); `R h` by one
    /// column of `R` when `h_axis` is `Some(j)` (`h` along axis `j`, or zero).
    #[inline(always)]
    pub(crate) fn inertia_moved_diagonal<A: Arith, T: Lane>(
        i: &Inertia<T>,
        h_axis: Option<usize>,
        r: &Matrix3<T>,
        o: &Vector3<T>,
    ) -> Inertia<T> {
        let h_rot = match h_axis {
            Some(j) if T::SCALAR => {
                Vector3::new(r[(0, j)] * i.h[j], r[(1, j)] * i.h[j], r[(2, j)] * i.h[j])
            }
            Some(j) => {
                // Lanes: by constant indices, each axis its own arm (`r` is then not kept in
                // memory to be indexed, and `h`'s entry is one load, not a load per lane
                // from an offset chosen at run time).
                let by = |c: [T; 3], hj: T| Vector3::new(c[0] * hj, c[1] * hj, c[2] * hj);
                match j {
                    0 => by(column(r, 0), i.h.x),
                    1 => by(column(r, 1), i.h.y),
                    _ => by(column(r, 2), i.h.z),
                }
            }
            None => mv::<A, T>(r, &i.h),
        };
        let h = axpy::<A, T>(o, i.mass, &h_rot);
        let dg = [i.ibar[(0, 0)], i.ibar[(1, 1)], i.ibar[(2, 2)]];
        let rd_row = |k: usize| [r[(k, 0)] * dg[0], r[(k, 1)] * dg[1], r[(k, 2)] * dg[2]];
        let rd = [rd_row(0), rd_row(1), rd_row(2)];
        let rt = |k: usize, j: usize| A::dot3(rd[k], row(r, j));
        Inertia {
            mass: i.mass,
            h,
            ibar: moved_ibar::<A, T>(rt, &h, &h_rot, o),
        }
    }

    /// `IA m + f`.
    #[inline(always)]
    pub(crate) fn articulated_mul_add<A: Arith, T: Lane>(
        ia: &ArticulatedInertia<T>,
        m: &Motion<T>,
        f: &Force<T>,
    ) -> Force<T> {
        let (w, v) = ([m.ang.x, m.ang.y, m.ang.z], [m.lin.x, m.lin.y, m.lin.z]);
        let sum = |a: [T; 3], b: [T; 3], c: T| {
            let x = A::mul_add(a[0], w[0], c);
            let x = A::mul_add(a[1], w[1], x);
            let x = A::mul_add(a[2], w[2], x);
            let x = A::mul_add(b[0], v[0], x);
            let x = A::mul_add(b[1], v[1], x);
            A::mul_add(b[2], v[2], x)
        };
        let col = |m: &Matrix3<T>, k: usize| [m[(0, k)], m[(1, k)], m[(2, k)]];
        // Angular rows: A w + B v; linear rows: B^T w + C v.
        let ang = |k: usize| sum(row(&ia.a, k), row(&ia.b, k), f.ang[k]);
        let lin = |k: usize| sum(col(&ia.b, k), row(&ia.c, k), f.lin[k]);
        if T::SCALAR {
            return Force {
                ang: Vector3::from_fn(|k, _| ang(k)),
                lin: Vector3::from_fn(|k, _| lin(k)),
            };
        }
        Force {
            ang: Vector3::new(ang(0), ang(1), ang(2)),
            lin: Vector3::new(lin(0), lin(1), lin(2)),
        }
    }

    /// `IA - U U^T / d`, `k = 1 / d`.
    #[inline(always)]
    pub(crate) fn sub_rank_one<A: Arith, T: Lane>(
        ia: &mut ArticulatedInertia<T>,
        u: &Force<T>,
        k: T,
    ) {
        let neg = |a: &Vector3<T>| Vector3::new(-(a.x * k), -(a.y * k), -(a.z * k));
        let (un, uf) = if T::SCALAR {
            (-(u.ang * k), -(u.lin * k))
        } else {
            (neg(&u.ang), neg(&u.lin))
        };
        add_outer::<A, T>(&mut ia.a, &un, &u.ang, true);
        add_outer::<A, T>(&mut ia.b, &un, &u.lin, false);
        add_outer::<A, T>(&mut ia.c, &uf, &u.lin, true);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::{Matrix6, Rotation3, Vector6};

    fn x_matrix(x: &Transform) -> Matrix6<f64> {
        let mut m = Matrix6::zeros();
        let rx = crate::kinematics::skew(&x.pos);
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&x.rot);
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&x.rot);
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-(x.rot * rx)));
        m
    }

    fn i_matrix(i: &Inertia) -> Matrix6<f64> {
        let mut m = Matrix6::zeros();
        let hx = crate::kinematics::skew(&i.h);
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&i.ibar);
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&hx);
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&hx.transpose());
        m.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(Matrix3::identity() * i.mass));
        m
    }

    fn v6(a: Vector3<f64>, b: Vector3<f64>) -> Vector6<f64> {
        Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
    }

    #[test]
    fn operations_match_their_6x6_matrices() {
        let r = Rotation3::from_euler_angles(0.3, -0.7, 1.1).into_inner();
        let x = Transform::from_pose(&r, &Vector3::new(0.2, -0.5, 0.9));
        let xm = x_matrix(&x);
        let m = Motion {
            ang: Vector3::new(0.3, 0.1, -0.4),
            lin: Vector3::new(-1.0, 0.5, 0.25),
        };
        let f = Force {
            ang: Vector3::new(0.7, -0.2, 0.1),
            lin: Vector3::new(0.4, 0.9, -0.6),
        };
        let xv = x.apply_motion(&m);
        assert_relative_eq!(v6(xv.ang, xv.lin), xm * v6(m.ang, m.lin), epsilon = 1e-14);
        let back = x.inv_apply_motion(&xv);
        assert_relative_eq!(v6(back.ang, back.lin), v6(m.ang, m.lin), epsilon = 1e-14);
        let xtf = x.inv_apply_force(&f);
        let xt = xm.transpose();
        assert_relative_eq!(v6(xtf.ang, xtf.lin), xt * v6(f.ang, f.lin), epsilon = 1e-14);
        let xf = x.apply_force(&xtf);
        assert_relative_eq!(v6(xf.ang, xf.lin), v6(f.ang, f.lin), epsilon = 1e-14);
        let i_c = Matrix3::new(0.3, 0.01, -0.02, 0.01, 0.2, 0.03, -0.02, 0.03, 0.25);
        let i = Inertia::from_body(1.7, &Vector3::new(0.1, -0.2, 0.05), &i_c);
        let im = i_matrix(&i);
        let p = i.mul_motion(&m);
        assert_relative_eq!(v6(p.ang, p.lin), im * v6(m.ang, m.lin), epsilon = 1e-14);
        let ip = i.to_parent(&x);
        assert_relative_eq!(i_matrix(&ip), xt * im * xm, epsilon = 1e-14);
        // An articulated inertia (any symmetric positive definite 6x6), after a rank-one
        // update as in the articulated-body algorithm.
        let mut ia = ArticulatedInertia::from_rigid(&i);
        let u = ia.mul_axis(&Vector3::new(0.6, 0.0, 0.8), true);
        ia.sub_rank_one(&u, 1.0 / 0.9e-1);
        let am = |a: &ArticulatedInertia| {
            let mut m = Matrix6::zeros();
            m.fixed_view_mut::<3, 3>(0, 0).copy_from(&a.a);
            m.fixed_view_mut::<3, 3>(0, 3).copy_from(&a.b);
            m.fixed_view_mut::<3, 3>(3, 0).copy_from(&a.b.transpose());
            m.fixed_view_mut::<3, 3>(3, 3).copy_from(&a.c);
            m
        };
        let want = xt * am(&ia) * xm;
        assert_relative_eq!(am(&ia.to_parent(&x)), want, epsilon = 1e-13);
        let p = ia.mul_motion(&m);
        assert_relative_eq!(
            v6(p.ang, p.lin),
            am(&ia) * v6(m.ang, m.lin),
            epsilon = 1e-14
        );
        // The power is invariant: (X m) . (X* f) = m . f.
        assert_relative_eq!(xv.dot(&x.apply_force(&f)), m.dot(&f), epsilon = 1e-14);
    }
}
