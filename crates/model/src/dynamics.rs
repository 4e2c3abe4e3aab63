//! The Euler-Lagrange model, [P] eq. (2): `B(xi) xi_ddot + C(xi, xi_dot) xi_dot + G(xi) = U + U_ext`.
//!
//! Two independent formulations live here and are cross-checked by the tests:
//! - [`Model::mass_matrix`] and [`Model::coriolis_matrix`]: `B` as the sum over the bodies of
//!   `m J_P^T J_P + J_O^T R I R^T J_O`, and `C` from the Christoffel symbols of `B`, with the
//!   derivatives of `B` taken exactly by forward-mode automatic differentiation ([`Dual`]);
//! - [`Model::bias_forces`]: `C xi_dot` computed directly, Newton-Euler style, as
//!   `sum J_P^T m (J_P_dot xi_dot) + J_O^T (I (J_O_dot xi_dot) + w x I w)`. This is the fast path
//!   used by the simulation and the controllers (a few hundred flops, no allocation).

use crate::kinematics::{
    euler_rate_matrix, euler_rate_matrix_dot, rotation_zyx, ArmGeometry, ArmPoint, ArmPoints, Jac35,
};
use crate::params::{Mat3Rows, Params};
use crate::real::{Dual, Real};
use nalgebra::{Matrix3, Matrix5, SMatrix, SVector, Vector3};

/// A vector of the 8 generalized coordinates (or velocities, forces), in the order
/// `[x, y, z, phi, theta, psi, eta1, eta2]` ([P] eq. (1)).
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
        };
        m.total_mass = m.base_mass + links[0].mass + links[1].mass;
        m
    }

    /// The same vehicle with a point mass `mass` (kg) fixed at the end effector
    /// (`model.md`, "Payload").
    pub fn with_payload(&self, mass: f64) -> Model {
        let mut m = self.clone();
        m.payload_mass = mass;
        m.total_mass = self.base_mass + self.links[0].mass + self.links[1].mass + mass;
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
    /// (model.md; equal to the block form of [L] eq. (14)). Only the five angles enter.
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

    /// Inertia matrix `B(xi)`, [P] eq. (2): symmetric positive definite.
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
    /// **Deviation from [P]:** [P] eq. (2) prints the last sign as `+`; that is a misprint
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

    /// `B`, `C xi_dot` and `G` at one state, from one kinematics pass (the fast path).
    pub fn terms(&self, xi: &Vector8, xi_dot: &Vector8) -> DynamicsTerms {
        let (phi, theta, psi) = (xi[3], xi[4], xi[5]);
        let r_wb = rotation_zyx(phi, theta, psi);
        let q = euler_rate_matrix(phi, theta);
        let pts = self.geometry.points(xi[6], xi[7]);
        let rates = Vector3::new(xi_dot[3], xi_dot[4], xi_dot[5]);
        let eta_dot = nalgebra::Vector2::new(xi_dot[6], xi_dot[7]);
        let w = q * rates; // w_B
        let qdot_rates = euler_rate_matrix_dot(phi, theta, rates.x, rates.y) * rates;
        let e_z_b = r_wb.transpose().column(2).into_owned(); // R^T e_z: world up in B
        let g = self.gravity;

        let mut k = Jac35::<f64>::zeros();
        let mut d = Matrix5::<f64>::zeros();
        let mut h_p = Vector3::zeros(); // translational bias force, in B
        let mut h_r = SVector::<f64, 5>::zeros();
        let mut g_r = SVector::<f64, 5>::zeros();

        // Base body: rotational inertia only.
        let ib = self.base_inertia;
        d.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(q.transpose() * ib * q));
        let tau_b = ib * qdot_rates + w.cross(&(ib * w));
        h_r.fixed_rows_mut::<3>(0)
            .copy_from(&(q.transpose() * tau_b));

        let [d1, d2] = pts.d;
        let (l1, l2) = (self.geometry.lengths[0], self.geometry.lengths[1]);
        let (c1, c2) = (self.geometry.coms[0], self.geometry.coms[1]);
        let s1 = eta_dot.x;
        let s2 = eta_dot.x + eta_dot.y;
        // Second-derivative (velocity-product) terms of p_b(eta): d'' = -d.
        let rdd = [
            -d1 * (c1 * s1 * s1),
            -d1 * (l1 * s1 * s1) - d2 * (c2 * s2 * s2),
            -d1 * (l1 * s1 * s1) - d2 * (l2 * s2 * s2),
        ];
        for (n, (mass, inertia, pt)) in self.arm_bodies(&pts).into_iter().enumerate() {
            if mass == 0.0 && inertia.is_none() {
                continue;
            }
            let jb = pt.translational_jacobian(&q);
            k += jb * mass;
            d += jb.transpose() * jb * mass;
            // Bias acceleration of the point, in B:
            // w x (w x p) + 2 w x p_dot + (Q_dot rates) x p + p_ddot|_{eta_ddot = 0}.
            let p_dot = pt.jr * eta_dot;
            let a = w.cross(&(w.cross(&pt.p_b)))
                + w.cross(&p_dot) * 2.0
                + qdot_rates.cross(&pt.p_b)
                + rdd[n];
            let f = a * mass;
            h_p += f;
            h_r += jb.transpose() * f;
            g_r += jb.transpose() * (e_z_b * (mass * g));
            if let Some(i) = inertia {
                let i_b = pt.r_bk * i * pt.r_bk.transpose();
                let jo = pt.rotational_jacobian(&q);
                d += jo.transpose() * i_b * jo;
                let spin = Vector3::new(0.0, pt.sel[0] * eta_dot.x + pt.sel[1] * eta_dot.y, 0.0);
                let wk = w + spin;
                let alpha = w.cross(&spin) + qdot_rates;
                let tau = i_b * alpha + wk.cross(&(i_b * wk));
                h_r += jo.transpose() * tau;
            }
        }

        let rk = r_wb * k;
        let mut b = Matrix8::zeros();
        let mut bias = Vector8::zeros();
        let mut grav = Vector8::zeros();
        for i in 0..3 {
            b[(i, i)] = self.total_mass;
        }
        b.fixed_view_mut::<3, 5>(0, 3).copy_from(&rk);
        b.fixed_view_mut::<5, 3>(3, 0).copy_from(&rk.transpose());
        b.fixed_view_mut::<5, 5>(3, 3).copy_from(&d);
        bias.fixed_rows_mut::<3>(0).copy_from(&(r_wb * h_p));
        bias.fixed_rows_mut::<5>(3).copy_from(&h_r);
        grav[2] = self.total_mass * g;
        grav.fixed_rows_mut::<5>(3).copy_from(&g_r);
        DynamicsTerms {
            mass_matrix: b,
            bias,
            gravity: grav,
        }
    }

    /// Coriolis and centrifugal forces `C(xi, xi_dot) xi_dot` (N, N m), Newton-Euler form.
    pub fn bias_forces(&self, xi: &Vector8, xi_dot: &Vector8) -> Vector8 {
        self.terms(xi, xi_dot).bias
    }

    /// Gravity forces `G(xi) = (d u / d xi)^T` (N, N m), [P] eq. (2).
    pub fn gravity_vector(&self, xi: &Vector8) -> Vector8 {
        self.terms(xi, &Vector8::zeros()).gravity
    }

    /// Forward dynamics, [P] eq. (3): `xi_ddot = B^-1 (U + U_ext - C xi_dot - G)`, with
    /// `forces = U + U_ext`. Returns `None` if `B` is not positive definite (it always is for
    /// physical parameters; a test model with massless links is singular).
    ///
    /// The solve uses the structure `B = [[M I, K], [K^T, D]]`: the Schur complement
    /// `D - K^T K / M` (5x5) is factored by Cholesky.
    pub fn forward_dynamics(
        &self,
        xi: &Vector8,
        xi_dot: &Vector8,
        forces: &Vector8,
    ) -> Option<Vector8> {
        let t = self.terms(xi, xi_dot);
        solve_mass_matrix(&t.mass_matrix, &(forces - t.bias - t.gravity))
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

/// Solves `B a = r` for the structured inertia matrix `B = [[M I, K], [K^T, D]]` through the
/// 5x5 Schur complement `D - K^T K / M` (Cholesky). `None` if it is not positive definite.
#[inline]
pub fn solve_mass_matrix(b: &Matrix8, r: &Vector8) -> Option<Vector8> {
    let m = b[(0, 0)];
    if !(m > 0.0) {
        return None;
    }
    let k = b.fixed_view::<3, 5>(0, 3);
    let d = b.fixed_view::<5, 5>(3, 3);
    let rp = r.fixed_rows::<3>(0);
    let rq = r.fixed_rows::<5>(3);
    let s = d - k.transpose() * k / m;
    let chol = s.cholesky()?;
    let aq = chol.solve(&(rq - k.transpose() * rp / m));
    let ap = (rp - k * aq) / m;
    let mut a = Vector8::zeros();
    a.fixed_rows_mut::<3>(0).copy_from(&ap);
    a.fixed_rows_mut::<5>(3).copy_from(&aq);
    Some(a)
}
