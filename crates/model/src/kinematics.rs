//! Body kinematics (`model.md`, "Frames and coordinates" and "Arm geometry").
//!
//! Everything is written over a generic scalar [`Real`] so that the same code gives values
//! (`f64`) and exact derivatives ([`crate::Dual`]).

use crate::real::Real;
use nalgebra::{Matrix3, SMatrix, Vector3};

/// 3x5 Jacobian with respect to `(phi_dot, theta_dot, psi_dot, eta1_dot, eta2_dot)`.
pub type Jac35<T> = SMatrix<T, 3, 5>;

/// `R_WB = Rz(psi) Ry(theta) Rx(phi)` (ZYX Euler angles).
pub fn rotation_zyx<T: Real>(phi: T, theta: T, psi: T) -> Matrix3<T> {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = psi.sin_cos();
    rotation_zyx_sc(sf, cf, st, ct, sp, cp)
}

/// [`rotation_zyx`] from the sines and cosines of `phi`, `theta`, `psi`.
#[inline]
pub(crate) fn rotation_zyx_sc<T: Real>(sf: T, cf: T, st: T, ct: T, sp: T, cp: T) -> Matrix3<T> {
    Matrix3::new(
        cp * ct,
        cp * st * sf - sp * cf,
        cp * st * cf + sp * sf,
        sp * ct,
        sp * st * sf + cp * cf,
        sp * st * cf - cp * sf,
        -st,
        ct * sf,
        ct * cf,
    )
}

/// `Ry(a)`, rotation about +y.
pub fn rotation_y<T: Real>(a: T) -> Matrix3<T> {
    let (s, c) = a.sin_cos();
    rotation_y_sc(s, c)
}

/// [`rotation_y`] from the sine and cosine of the angle.
#[inline]
pub(crate) fn rotation_y_sc<T: Real>(s: T, c: T) -> Matrix3<T> {
    let z = T::zero();
    let o = T::one();
    Matrix3::new(c, z, s, z, o, z, -s, z, c)
}

/// `Q` with `w_B = Q * [phi_dot, theta_dot, psi_dot]` (`model.md`):
/// `[[1, 0, -s_theta], [0, c_phi, s_phi c_theta], [0, -s_phi, c_phi c_theta]]`.
pub fn euler_rate_matrix<T: Real>(phi: T, theta: T) -> Matrix3<T> {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    euler_rate_matrix_sc(sf, cf, st, ct)
}

/// [`euler_rate_matrix`] from the sines and cosines of `phi`, `theta`.
#[inline]
pub(crate) fn euler_rate_matrix_sc<T: Real>(sf: T, cf: T, st: T, ct: T) -> Matrix3<T> {
    let z = T::zero();
    let o = T::one();
    Matrix3::new(o, z, -st, z, cf, sf * ct, z, -sf, cf * ct)
}

/// `[v]x`, the matrix of the cross product `v x .`.
pub fn skew<T: Real>(v: &Vector3<T>) -> Matrix3<T> {
    let z = T::zero();
    Matrix3::new(z, -v.z, v.y, v.z, z, -v.x, -v.y, v.x, z)
}

/// Unit vector along a link whose frame is `Ry(a)`: `Ry(a) (0, 0, -1) = (-sin a, 0, -cos a)`.
#[inline]
pub fn link_direction<T: Real>(a: T) -> Vector3<T> {
    Vector3::new(-a.sin(), T::zero(), -a.cos())
}

/// Derivative of [`link_direction`] with respect to `a`: `e_y x d = (-cos a, 0, sin a)`.
#[inline]
pub fn link_direction_prime<T: Real>(a: T) -> Vector3<T> {
    Vector3::new(-a.cos(), T::zero(), a.sin())
}

/// A point or body carried by the arm, described in the base frame B.
#[derive(Debug, Clone, Copy)]
pub struct ArmPoint<T: Real> {
    /// Position in B (m).
    pub p_b: Vector3<T>,
    /// `d p_b / d eta` (m/rad), 3x2.
    pub jr: SMatrix<T, 3, 2>,
    /// Rotation of the body's frame in B, `R_Bk`.
    pub r_bk: Matrix3<T>,
    /// Which joint rates the body turns with about +y of B: `[1, 0]` for link 1,
    /// `[1, 1]` for link 2 and the end effector.
    pub sel: [f64; 2],
}

impl<T: Real> ArmPoint<T> {
    /// Body-frame translational Jacobian `[-[p]x Q | jr]` (3x5): the velocity of the point
    /// relative to the base origin, in B, is `jb * (phi_b_dot, eta_dot)`.
    pub fn translational_jacobian(&self, q: &Matrix3<T>) -> Jac35<T> {
        let a = -(skew(&self.p_b) * q);
        let mut j = Jac35::<T>::zeros();
        j.fixed_view_mut::<3, 3>(0, 0).copy_from(&a);
        j.fixed_view_mut::<3, 2>(0, 3).copy_from(&self.jr);
        j
    }

    /// Body-frame rotational Jacobian `[Q | e_y sel]` (3x5): the body's angular velocity in B.
    pub fn rotational_jacobian(&self, q: &Matrix3<T>) -> Jac35<T> {
        let mut j = Jac35::<T>::zeros();
        j.fixed_view_mut::<3, 3>(0, 0).copy_from(q);
        j[(1, 3)] = T::c(self.sel[0]);
        j[(1, 4)] = T::c(self.sel[1]);
        j
    }
}

/// Geometry of the arm needed by the kinematics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmGeometry {
    /// `p_0^B`, joint 1 in B (m).
    pub joint_offset: Vector3<f64>,
    /// Link lengths `l_1, l_2` (m).
    pub lengths: [f64; 2],
    /// Centre-of-mass distances from each joint along its link (m).
    pub coms: [f64; 2],
}

/// The three points the arm carries: link 1's and link 2's centres of mass and the end
/// effector (where the payload sits).
#[derive(Debug, Clone, Copy)]
pub struct ArmPoints<T: Real> {
    /// Centre of mass of link 1.
    pub link1: ArmPoint<T>,
    /// Centre of mass of link 2.
    pub link2: ArmPoint<T>,
    /// End effector, the far end of link 2.
    pub end_effector: ArmPoint<T>,
}

impl ArmGeometry {
    /// Positions, Jacobians and frames of the arm's points for joint angles `eta1, eta2`.
    pub fn points<T: Real>(&self, eta1: T, eta2: T) -> ArmPoints<T> {
        let (s1, c1) = eta1.sin_cos();
        let (s12, c12) = (eta1 + eta2).sin_cos();
        let z = T::zero();
        // link_direction(a) = (-sin a, 0, -cos a), its derivative (-cos a, 0, sin a).
        let d1 = Vector3::new(-s1, z, -c1);
        let d2 = Vector3::new(-s12, z, -c12);
        let d1p = Vector3::new(-c1, z, s1);
        let d2p = Vector3::new(-c12, z, s12);
        let p0 = self.joint_offset.map(T::c);
        let (l1, l2) = (T::c(self.lengths[0]), T::c(self.lengths[1]));
        let (m1, m2) = (T::c(self.coms[0]), T::c(self.coms[1]));
        let r1 = rotation_y_sc(s1, c1);
        let r2 = rotation_y_sc(s12, c12);
        let joint2 = p0 + d1 * l1;
        let jr = |a: Vector3<T>, b: Vector3<T>| SMatrix::<T, 3, 2>::from_columns(&[a, b]);
        ArmPoints {
            link1: ArmPoint {
                p_b: p0 + d1 * m1,
                jr: jr(d1p * m1, Vector3::zeros()),
                r_bk: r1,
                sel: [1.0, 0.0],
            },
            link2: ArmPoint {
                p_b: joint2 + d2 * m2,
                jr: jr(d1p * l1 + d2p * m2, d2p * m2),
                r_bk: r2,
                sel: [1.0, 1.0],
            },
            end_effector: ArmPoint {
                p_b: joint2 + d2 * l2,
                jr: jr(d1p * l1 + d2p * l2, d2p * l2),
                r_bk: r2,
                sel: [1.0, 1.0],
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn rotation_is_orthonormal_and_matches_product() {
        let (f, t, p) = (0.3, -0.4, 1.1);
        let r = rotation_zyx(f, t, p);
        assert_relative_eq!(r.transpose() * r, Matrix3::identity(), epsilon = 1e-14);
        let rx = nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), f);
        let ry = nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), t);
        let rz = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), p);
        assert_relative_eq!(r, (rz * ry * rx).into_inner(), epsilon = 1e-14);
        assert_relative_eq!(rotation_y(t), ry.into_inner(), epsilon = 1e-14);
    }

    #[test]
    fn q_maps_euler_rates_to_body_rate() {
        // w_B^ from R^T R_dot, with R_dot by central differences along a rate direction.
        let (f, t, p) = (0.2, 0.5, -0.7);
        let rates = Vector3::new(0.3, -0.8, 0.6);
        let h = 1e-6;
        let r = |s: f64| rotation_zyx(f + s * rates.x, t + s * rates.y, p + s * rates.z);
        let rdot = (r(h) - r(-h)) / (2.0 * h);
        let w_hat = r(0.0).transpose() * rdot;
        let w = Vector3::new(w_hat[(2, 1)], w_hat[(0, 2)], w_hat[(1, 0)]);
        assert_relative_eq!(w, euler_rate_matrix(f, t) * rates, epsilon = 1e-8);
    }

    #[test]
    fn arm_points_down_and_back() {
        let g = ArmGeometry {
            joint_offset: Vector3::new(0.0, 0.0, -0.1),
            lengths: [0.15, 0.05],
            coms: [0.075, 0.025],
        };
        let p = g.points(0.0, 0.0);
        assert_relative_eq!(
            p.end_effector.p_b,
            Vector3::new(0.0, 0.0, -0.3),
            epsilon = 1e-15
        );
        let p = g.points(std::f64::consts::FRAC_PI_2, 0.0);
        assert_relative_eq!(
            p.end_effector.p_b,
            Vector3::new(-0.2, 0.0, -0.1),
            epsilon = 1e-15
        );
    }
}
