//! Inputs: the rotor mixer and the input map `U = Rbar_b N f` (\[P\] eq. (2), `model.md` "Inputs").

use crate::dynamics::Vector8;
use crate::kinematics::{euler_rate_matrix, rotation_zyx};
use crate::params::Params;
use nalgebra::{SVector, Vector3, Vector4};

/// The six physical inputs `f = [u1, u2, u3, u4, tau1, tau2]`: rotor thrusts (N, along +z
/// of B) and joint torques (N m).
pub type Inputs = SVector<f64, 6>;

/// The body wrench of the rotors: collective thrust `T` (N) and body torques
/// `tau_B = (tau_x, tau_y, tau_z)` (N m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyWrench {
    /// Collective thrust `T` along +z of B (N).
    pub thrust: f64,
    /// Torques about the axes of B (N m).
    pub torque: Vector3<f64>,
}

/// The "+" rotor layout of `model.md`: rotor 1 at `(+l, 0, 0)` (CCW), 2 at `(0, +l, 0)` (CW),
/// 3 at `(-l, 0, 0)` (CCW), 4 at `(0, -l, 0)` (CW).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mixer {
    /// Rotor arm length `l` (m).
    pub arm_length: f64,
    /// Yaw-moment-to-thrust ratio `c` (m).
    pub yaw_moment_ratio: f64,
}

impl Mixer {
    /// The mixer of a parameter set.
    pub fn new(p: &Params) -> Mixer {
        Mixer {
            arm_length: p.rotors.arm_length,
            yaw_moment_ratio: p.rotors.yaw_moment_ratio,
        }
    }

    /// Rotor thrusts to body wrench: `T = u1 + u2 + u3 + u4`, `tau_x = l (u2 - u4)`,
    /// `tau_y = l (u3 - u1)`, `tau_z = c (-u1 + u2 - u3 + u4)`.
    #[inline]
    pub fn wrench(&self, u: &Vector4<f64>) -> BodyWrench {
        let (l, c) = (self.arm_length, self.yaw_moment_ratio);
        BodyWrench {
            thrust: u.sum(),
            torque: Vector3::new(
                l * (u[1] - u[3]),
                l * (u[2] - u[0]),
                c * (-u[0] + u[1] - u[2] + u[3]),
            ),
        }
    }

    /// The exact inverse of [`Mixer::wrench`]: the rotor thrusts that produce `w`
    /// (no limits applied).
    pub fn thrusts(&self, w: &BodyWrench) -> Vector4<f64> {
        let (l, c) = (self.arm_length, self.yaw_moment_ratio);
        let t4 = w.thrust / 4.0;
        let (tx, ty, tz) = (
            w.torque.x / (2.0 * l),
            w.torque.y / (2.0 * l),
            w.torque.z / (4.0 * c),
        );
        Vector4::new(t4 - ty - tz, t4 + tx + tz, t4 + ty - tz, t4 - tx + tz)
    }
}

/// The input map `U = Rbar_b N f`, \[P\] eq. (2) with `Rbar_b = blockdiag(R_WB, Q^T, I_2)`:
/// `U = [R_WB (0, 0, T); Q^T tau_B; tau1; tau2]` (N, N m).
pub fn generalized_forces(mixer: &Mixer, xi: &Vector8, f: &Inputs) -> Vector8 {
    let w = mixer.wrench(&Vector4::new(f[0], f[1], f[2], f[3]));
    generalized_forces_from_wrench(xi, &w, f[4], f[5])
}

/// `U` from a body wrench and the joint torques (N m); see [`generalized_forces`].
pub fn generalized_forces_from_wrench(
    xi: &Vector8,
    w: &BodyWrench,
    tau1: f64,
    tau2: f64,
) -> Vector8 {
    let r = rotation_zyx(xi[3], xi[4], xi[5]);
    let q = euler_rate_matrix(xi[3], xi[4]);
    let force = r.column(2) * w.thrust;
    let tq = q.transpose() * w.torque;
    Vector8::from_column_slice(&[force.x, force.y, force.z, tq.x, tq.y, tq.z, tau1, tau2])
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn inverse_mixer_inverts_mixer() {
        let m = Mixer::new(&Params::default());
        let u = Vector4::new(4.0, 5.5, 6.1, 3.2);
        assert_relative_eq!(m.thrusts(&m.wrench(&u)), u, epsilon = 1e-12);
        let w = BodyWrench {
            thrust: 20.0,
            torque: Vector3::new(0.1, -0.2, 0.03),
        };
        let back = m.wrench(&m.thrusts(&w));
        assert_relative_eq!(back.thrust, w.thrust, epsilon = 1e-12);
        assert_relative_eq!(back.torque, w.torque, epsilon = 1e-12);
    }

    #[test]
    fn level_vehicle_maps_thrust_to_z() {
        let m = Mixer::new(&Params::default());
        let f = Inputs::from_column_slice(&[1.0, 1.0, 1.0, 1.0, 0.3, -0.2]);
        let u = generalized_forces(&m, &Vector8::zeros(), &f);
        assert_relative_eq!(
            u,
            Vector8::from_column_slice(&[0.0, 0.0, 4.0, 0.0, 0.0, 0.0, 0.3, -0.2])
        );
    }
}
