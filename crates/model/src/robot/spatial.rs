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
pub struct Motion {
    /// Angular part `w`.
    pub ang: Vector3<f64>,
    /// Linear part `v`: of the point at the frame's origin.
    pub lin: Vector3<f64>,
}

/// A spatial force vector `(n, f)` (N m, N, or momenta kg m^2/s, kg m/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Force {
    /// Moment about the frame's origin `n`.
    pub ang: Vector3<f64>,
    /// Force `f`.
    pub lin: Vector3<f64>,
}

/// A Plücker transform from frame A (the parent) to frame B (the child).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    /// `E`: takes A's coordinates to B's (`E = R_AB^T`, `R_AB` the rotation of B in A).
    pub rot: Matrix3<f64>,
    /// `r`: the origin of B in A's coordinates (m).
    pub pos: Vector3<f64>,
}

/// A rigid body's spatial inertia about the origin of a frame, in its coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertia {
    /// Mass `m` (kg).
    pub mass: f64,
    /// First moment `h = m c` (kg m), `c` the centre of mass.
    pub h: Vector3<f64>,
    /// Rotational inertia about the origin, `Ibar = I_c - m [c]x [c]x` (kg m^2).
    pub ibar: Matrix3<f64>,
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
pub struct ArticulatedInertia {
    /// Angular-angular block `A` (kg m^2).
    pub a: Matrix3<f64>,
    /// Angular-linear block `B` (kg m).
    pub b: Matrix3<f64>,
    /// Linear-linear block `C` (kg).
    pub c: Matrix3<f64>,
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
/// into the sum that consumes it). Sums of three products are summed left to right.
pub(crate) mod with {
    use super::{ArticulatedInertia, Force, Inertia, Motion};
    use crate::arith::Arith;
    use nalgebra::{Matrix3, Vector3};

    /// `a . b`.
    #[inline(always)]
    pub(crate) fn dot<A: Arith>(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
        A::dot3([a.x, a.y, a.z], [b.x, b.y, b.z])
    }

    /// `a x b`.
    #[inline(always)]
    pub(crate) fn cross<A: Arith>(a: &Vector3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
        Vector3::from(A::cross([a.x, a.y, a.z], [b.x, b.y, b.z]))
    }

    /// `a s + c`.
    #[inline(always)]
    pub(crate) fn axpy<A: Arith>(a: &Vector3<f64>, s: f64, c: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(
            A::mul_add(a.x, s, c.x),
            A::mul_add(a.y, s, c.y),
            A::mul_add(a.z, s, c.z),
        )
    }

    /// `m s + c` for motions.
    #[inline(always)]
    pub(crate) fn motion_axpy<A: Arith>(m: &Motion, s: f64, c: &Motion) -> Motion {
        Motion {
            ang: axpy::<A>(&m.ang, s, &c.ang),
            lin: axpy::<A>(&m.lin, s, &c.lin),
        }
    }

    /// `m v`.
    #[inline(always)]
    pub(crate) fn mv<A: Arith>(m: &Matrix3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
        let v = [v.x, v.y, v.z];
        Vector3::from_fn(|i, _| A::dot3([m[(i, 0)], m[(i, 1)], m[(i, 2)]], v))
    }

    /// `a b^T`.
    #[inline(always)]
    pub(crate) fn mmt<A: Arith>(a: &Matrix3<f64>, b: &Matrix3<f64>) -> Matrix3<f64> {
        Matrix3::from_fn(|i, j| {
            A::dot3(
                [a[(i, 0)], a[(i, 1)], a[(i, 2)]],
                [b[(j, 0)], b[(j, 1)], b[(j, 2)]],
            )
        })
    }

    /// `m + u w^T`; only the upper triangle computed and then mirrored when `sym` (`m` and
    /// `u w^T` symmetric).
    #[inline(always)]
    fn add_outer<A: Arith>(m: &mut Matrix3<f64>, u: &Vector3<f64>, w: &Vector3<f64>, sym: bool) {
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
    pub(crate) fn cross_motion<A: Arith>(s: &Motion, m: &Motion) -> Motion {
        let l1 = cross::<A>(&s.ang, &m.lin);
        let l2 = cross::<A>(&s.lin, &m.ang);
        Motion {
            ang: cross::<A>(&s.ang, &m.ang),
            lin: l1 + l2,
        }
    }

    /// `s x* f`.
    #[inline(always)]
    pub(crate) fn cross_force<A: Arith>(s: &Motion, f: &Force) -> Force {
        let a1 = cross::<A>(&s.ang, &f.ang);
        let a2 = cross::<A>(&s.lin, &f.lin);
        Force {
            ang: a1 + a2,
            lin: cross::<A>(&s.ang, &f.lin),
        }
    }

    /// `m . f`.
    #[inline(always)]
    pub(crate) fn power<A: Arith>(m: &Motion, f: &Force) -> f64 {
        A::mul_add(
            m.lin.z,
            f.lin.z,
            A::mul_add(
                m.lin.y,
                f.lin.y,
                A::mul_add(m.lin.x, f.lin.x, dot::<A>(&m.ang, &f.ang)),
            ),
        )
    }

    /// `I m` of a rigid inertia.
    #[inline(always)]
    pub(crate) fn inertia_mul<A: Arith>(i: &Inertia, m: &Motion) -> Force {
        Force {
            ang: mv::<A>(&i.ibar, &m.ang) + cross::<A>(&i.h, &m.lin),
            lin: m.lin * i.mass - cross::<A>(&i.h, &m.ang),
        }
    }

    /// The rigid inertia `i` of a frame at rotation `r` (its axes in the target's
    /// coordinates) and origin `o`, in the target's coordinates about its origin:
    /// `Ibar = R Ibar R^T - [o]x [h]x - [R h]x [o]x` with `h = R h + m o`.
    #[inline(always)]
    pub(crate) fn inertia_moved<A: Arith>(
        i: &Inertia,
        r: &Matrix3<f64>,
        o: &Vector3<f64>,
    ) -> Inertia {
        let h_rot = mv::<A>(r, &i.h);
        let t = mmt::<A>(&i.ibar, r);
        let h = axpy::<A>(o, i.mass, &h_rot);
        // [a]x [b]x = b a^T - (a . b) I, for (a, b) = (o, h) and (h_rot, o).
        let d = A::mul_add(
            h_rot.z,
            o.z,
            A::mul_add(h_rot.y, o.y, A::mul_add(h_rot.x, o.x, dot::<A>(o, &h))),
        );
        let mut ibar = Matrix3::zeros();
        for j in 0..3 {
            for k in 0..=j {
                let rt = A::dot3(
                    [r[(k, 0)], r[(k, 1)], r[(k, 2)]],
                    [t[(0, j)], t[(1, j)], t[(2, j)]],
                );
                let v = rt - A::mul_add(h[k], o[j], o[k] * h_rot[j]);
                let v = if k == j { v + d } else { v };
                ibar[(k, j)] = v;
                ibar[(j, k)] = v;
            }
        }
        Inertia {
            mass: i.mass,
            h,
            ibar,
        }
    }

    /// [`inertia_moved`] for an inertia whose `Ibar` is diagonal, `D`: `R D R^T` as the sum of
    /// `d_l r_l r_l^T` over the columns `r_l` of `R` (the other terms as there); `R h` by one
    /// column of `R` when `h_axis` is `Some(j)` (`h` along axis `j`, or zero).
    #[inline(always)]
    pub(crate) fn inertia_moved_diagonal<A: Arith>(
        i: &Inertia,
        h_axis: Option<usize>,
        r: &Matrix3<f64>,
        o: &Vector3<f64>,
    ) -> Inertia {
        let h_rot = match h_axis {
            Some(j) => Vector3::new(r[(0, j)] * i.h[j], r[(1, j)] * i.h[j], r[(2, j)] * i.h[j]),
            None => mv::<A>(r, &i.h),
        };
        let h = axpy::<A>(o, i.mass, &h_rot);
        let d = A::mul_add(
            h_rot.z,
            o.z,
            A::mul_add(h_rot.y, o.y, A::mul_add(h_rot.x, o.x, dot::<A>(o, &h))),
        );
        let dg = [i.ibar[(0, 0)], i.ibar[(1, 1)], i.ibar[(2, 2)]];
        let mut rd = [[0.0; 3]; 3];
        for (k, row) in rd.iter_mut().enumerate() {
            for l in 0..3 {
                row[l] = r[(k, l)] * dg[l];
            }
        }
        let mut ibar = Matrix3::zeros();
        for j in 0..3 {
            for k in 0..=j {
                let rt = A::dot3(rd[k], [r[(j, 0)], r[(j, 1)], r[(j, 2)]]);
                let v = rt - A::mul_add(h[k], o[j], o[k] * h_rot[j]);
                let v = if k == j { v + d } else { v };
                ibar[(k, j)] = v;
                ibar[(j, k)] = v;
            }
        }
        Inertia {
            mass: i.mass,
            h,
            ibar,
        }
    }

    /// `IA m + f`.
    #[inline(always)]
    pub(crate) fn articulated_mul_add<A: Arith>(
        ia: &ArticulatedInertia,
        m: &Motion,
        f: &Force,
    ) -> Force {
        let (w, v) = ([m.ang.x, m.ang.y, m.ang.z], [m.lin.x, m.lin.y, m.lin.z]);
        let row = |a: [f64; 3], b: [f64; 3], c: f64| {
            let x = A::mul_add(a[0], w[0], c);
            let x = A::mul_add(a[1], w[1], x);
            let x = A::mul_add(a[2], w[2], x);
            let x = A::mul_add(b[0], v[0], x);
            let x = A::mul_add(b[1], v[1], x);
            A::mul_add(b[2], v[2], x)
        };
        let r = |m: &Matrix3<f64>, k: usize| [m[(k, 0)], m[(k, 1)], m[(k, 2)]];
        let col = |m: &Matrix3<f64>, k: usize| [m[(0, k)], m[(1, k)], m[(2, k)]];
        // Angular rows: A w + B v; linear rows: B^T w + C v.
        Force {
            ang: Vector3::from_fn(|k, _| row(r(&ia.a, k), r(&ia.b, k), f.ang[k])),
            lin: Vector3::from_fn(|k, _| row(col(&ia.b, k), r(&ia.c, k), f.lin[k])),
        }
    }

    /// `IA - U U^T / d`, `k = 1 / d`.
    #[inline(always)]
    pub(crate) fn sub_rank_one<A: Arith>(ia: &mut ArticulatedInertia, u: &Force, k: f64) {
        let un = -(u.ang * k);
        let uf = -(u.lin * k);
        add_outer::<A>(&mut ia.a, &un, &u.ang, true);
        add_outer::<A>(&mut ia.b, &un, &u.lin, false);
        add_outer::<A>(&mut ia.c, &uf, &u.lin, true);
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
