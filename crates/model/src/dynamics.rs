//! The Euler-Lagrange model, [P] eq. (2): `B(xi) xi_ddot + C(xi, xi_dot) xi_dot + G(xi) = U + U_ext`.
//!
//! Two independent formulations live here and are cross-checked by the tests:
//! - [`Model::mass_matrix`] and [`Model::coriolis_matrix`]: `B` as the sum over the bodies of
//!   `m J_P^T J_P + J_O^T R I R^T J_O`, and `C` from the Christoffel symbols of `B`, with the
//!   derivatives of `B` taken exactly by forward-mode automatic differentiation ([`Dual`]);
//! - [`Model::bias_forces`]: `C xi_dot` computed directly, Newton-Euler style, as
//!   `sum J_P^T m (J_P_dot xi_dot) + J_O^T (I (J_O_dot xi_dot) + w x I w)`. This is the fast path
//!   used by the simulation and the controllers (a few hundred flops, no allocation).

use crate::actuation::BodyWrench;
use crate::kinematics::{
    euler_rate_matrix, euler_rate_matrix_dot_sc, euler_rate_matrix_sc, rotation_zyx,
    rotation_zyx_sc, skew, ArmGeometry, ArmPoint, ArmPoints, Jac35,
};
use crate::params::{Mat3Rows, Params};
use crate::real::{Dual, Real};
use nalgebra::{Matrix2, Matrix3, Matrix3x2, Matrix5, SMatrix, SVector, Vector2, Vector3};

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

/// The sums over the bodies of one evaluation ([`Model::sums`]), in the base frame.
#[derive(Debug, Clone, Copy)]
struct Sums {
    r_wb: Matrix3<f64>,
    q: Matrix3<f64>,
    /// `[sin phi, cos phi, sin theta, cos theta]`.
    trig: [f64; 4],
    w_in: Matrix3<f64>,
    x_in: Matrix3x2<f64>,
    y_in: Matrix2<f64>,
    s: Vector3<f64>,
    kr: Matrix3x2<f64>,
    h_p: Vector3<f64>,
    h_w: Vector3<f64>,
    h_eta: Vector2<f64>,
    g_eta: Vector2<f64>,
    e_z_b: Vector3<f64>,
}

/// `Ry(a) I Ry(a)^T` for a symmetric `I`, from `c = cos a`, `s = sin a` (closed form).
#[inline]
fn rotate_about_y(i: &Matrix3<f64>, c: f64, s: f64) -> Matrix3<f64> {
    let (a, b, g) = (i[(0, 0)], i[(1, 1)], i[(2, 2)]);
    let (d, e, f) = (i[(0, 1)], i[(0, 2)], i[(1, 2)]);
    let (cc, ss, cs) = (c * c, s * s, c * s);
    let m00 = cc * a + 2.0 * cs * e + ss * g;
    let m02 = cs * (g - a) + (cc - ss) * e;
    let m22 = ss * a - 2.0 * cs * e + cc * g;
    let m01 = c * d + s * f;
    let m12 = -s * d + c * f;
    Matrix3::new(m00, m01, m02, m01, b, m12, m02, m12, m22)
}

/// `Q^-1` from `[sin phi, cos phi, sin theta, cos theta]`: Euler rates from the body rate,
/// `[[1, s_phi t_theta, c_phi t_theta], [0, c_phi, -s_phi], [0, s_phi / c_theta, c_phi / c_theta]]`.
#[inline]
fn euler_rate_matrix_inverse(t: [f64; 4]) -> Matrix3<f64> {
    let [sf, cf, st, ct] = t;
    let (tt, sec) = (st / ct, 1.0 / ct);
    Matrix3::new(1.0, sf * tt, cf * tt, 0.0, cf, -sf, 0.0, sf * sec, cf * sec)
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

    /// The sums over the bodies from which `B`, `C xi_dot` and `G` are assembled, in the base
    /// frame and in terms of the body rate `w_B` (one kinematics pass, each sine once).
    ///
    /// With `S = [p]x` and `Jb = [-S Q | jr]`, `Jo = [Q | e_y sel]` for each body:
    /// `D = [[Q^T W Q, Q^T X], [X^T Q, Y]]`, `K = [-[s]x Q | kr]`,
    /// `W = I_b + sum (m S^T S + I_k)`, `X = sum (m S jr + I_k e_y sel^T)`,
    /// `Y = sum (m jr^T jr + I_k,yy sel sel^T)`, `s = sum m p`, `kr = sum m jr`;
    /// forces `f` at the points and torques `tau` on the links enter as
    /// `Jb^T f = [Q^T (p x f); jr^T f]`, `Jo^T tau = [Q^T tau; sel tau_y]`.
    #[inline]
    fn sums(&self, xi: &Vector8, xi_dot: &Vector8) -> Sums {
        let (sf, cf) = xi[3].sin_cos();
        let (st, ct) = xi[4].sin_cos();
        let (sp, cp) = xi[5].sin_cos();
        let (s1, c1) = xi[6].sin_cos();
        let (s12, c12) = (xi[6] + xi[7]).sin_cos();
        let r_wb = rotation_zyx_sc(sf, cf, st, ct, sp, cp);
        let q = euler_rate_matrix_sc(sf, cf, st, ct);
        let pts = self.geometry.points_sc(s1, c1, s12, c12);
        let rates = Vector3::new(xi_dot[3], xi_dot[4], xi_dot[5]);
        let eta_dot = nalgebra::Vector2::new(xi_dot[6], xi_dot[7]);
        let w = q * rates; // w_B
        let qdot_rates = euler_rate_matrix_dot_sc(sf, cf, st, ct, rates.x, rates.y) * rates;
        let e_z_b = Vector3::new(-st, ct * sf, ct * cf); // R^T e_z: world up in B
        let g = self.gravity;
        let ib = self.base_inertia;
        let mut w_in = ib;
        let mut x_in = Matrix3x2::<f64>::zeros();
        let mut y_in = Matrix2::<f64>::zeros();
        let mut s = Vector3::zeros();
        let mut kr = Matrix3x2::<f64>::zeros();
        let mut h_w = ib * qdot_rates + w.cross(&(ib * w)); // bias torques, in B
        let mut h_eta = Vector2::zeros();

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
        let [link1, link2] = self.links;
        // Point masses: link 1, link 2 and the payload at the end effector (skipped when 0).
        let bodies = [
            (link1.mass, &pts.link1, rdd[0]),
            (link2.mass, &pts.link2, rdd[1]),
            (self.payload_mass, &pts.end_effector, rdd[2]),
        ];
        // sum m p_ddot of the points, for the translational bias below.
        let mut m_rdd = Vector3::zeros();
        for (mass, pt, rdd_k) in bodies {
            if mass == 0.0 {
                continue;
            }
            let p = pt.p_b;
            let (j0, j1) = (pt.jr.column(0).into_owned(), pt.jr.column(1).into_owned());
            s += p * mass;
            kr += pt.jr * mass;
            // m S^T S = m (|p|^2 1 - p p^T); m S jr = m [p x jr_1, p x jr_2].
            let pp = p.norm_squared();
            for i in 0..3 {
                w_in[(i, i)] += mass * pp;
                for j in 0..3 {
                    w_in[(i, j)] -= mass * p[i] * p[j];
                }
            }
            let (x0, x1) = (p.cross(&j0) * mass, p.cross(&j1) * mass);
            for i in 0..3 {
                x_in[(i, 0)] += x0[i];
                x_in[(i, 1)] += x1[i];
            }
            let (y00, y01, y11) = (j0.dot(&j0) * mass, j0.dot(&j1) * mass, j1.dot(&j1) * mass);
            y_in[(0, 0)] += y00;
            y_in[(0, 1)] += y01;
            y_in[(1, 0)] += y01;
            y_in[(1, 1)] += y11;
            // Bias acceleration of the point, in B:
            // w x (w x p) + 2 w x p_dot + (Q_dot rates) x p + p_ddot|_{eta_ddot = 0}.
            let p_dot = j0 * eta_dot.x + j1 * eta_dot.y;
            let f =
                (w.cross(&(w.cross(&p))) + w.cross(&p_dot) * 2.0 + qdot_rates.cross(&p) + rdd_k)
                    * mass;
            m_rdd += rdd_k * mass;
            h_w += p.cross(&f);
            h_eta += Vector2::new(j0.dot(&f), j1.dot(&f));
        }
        // The translational bias and the joints' gravity are linear in the points: from the
        // sums, `h_p = w x (w x s) + 2 w x (kr eta_dot) + (Q_dot rates) x s + sum m p_ddot`,
        // `G_eta = g kr^T e_z^B`.
        let h_p =
            w.cross(&(w.cross(&s))) + w.cross(&(kr * eta_dot)) * 2.0 + qdot_rates.cross(&s) + m_rdd;
        let g_eta = kr.transpose() * e_z_b * g;
        // Rigid links: rotational inertia, turning with the joints about +y of B.
        for (link, pt) in [(&link1, &pts.link1), (&link2, &pts.link2)] {
            let i_b = rotate_about_y(&link.inertia, pt.r_bk[(0, 0)], pt.r_bk[(0, 2)]);
            let sel = Vector2::new(pt.sel[0], pt.sel[1]);
            w_in += i_b;
            x_in += i_b.column(1) * sel.transpose();
            y_in += sel * sel.transpose() * i_b[(1, 1)];
            let spin = Vector3::new(0.0, sel.x * eta_dot.x + sel.y * eta_dot.y, 0.0);
            let wk = w + spin;
            let alpha = w.cross(&spin) + qdot_rates;
            let tau = i_b * alpha + wk.cross(&(i_b * wk));
            h_w += tau;
            h_eta += sel * tau.y;
        }

        Sums {
            r_wb,
            q,
            trig: [sf, cf, st, ct],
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
        }
    }

    /// `B`, `C xi_dot` and `G` at one state, from one kinematics pass (the fast path).
    pub fn terms(&self, xi: &Vector8, xi_dot: &Vector8) -> DynamicsTerms {
        let Sums {
            r_wb,
            q,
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
        } = self.sums(xi, xi_dot);
        let g = self.gravity;
        let qt = q.transpose();
        let d_ww = qt * w_in * q;
        let d_we = qt * x_in;
        let mut b = Matrix8::zeros();
        let mut bias = Vector8::zeros();
        let mut grav = Vector8::zeros();
        for i in 0..3 {
            b[(i, i)] = self.total_mass;
        }
        // Attitude block, symmetrized (W is symmetric only up to rounding).
        for i in 0..3 {
            for j in 0..3 {
                b[(3 + i, 3 + j)] = 0.5 * (d_ww[(i, j)] + d_ww[(j, i)]);
            }
        }
        b.fixed_view_mut::<3, 2>(3, 6).copy_from(&d_we);
        b.fixed_view_mut::<2, 3>(6, 3).copy_from(&d_we.transpose());
        b.fixed_view_mut::<2, 2>(6, 6).copy_from(&y_in);
        let rk_ang = -(r_wb * skew(&s) * q);
        let rk_eta = r_wb * kr;
        b.fixed_view_mut::<3, 3>(0, 3).copy_from(&rk_ang);
        b.fixed_view_mut::<3, 2>(0, 6).copy_from(&rk_eta);
        b.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&rk_ang.transpose());
        b.fixed_view_mut::<2, 3>(6, 0)
            .copy_from(&rk_eta.transpose());
        bias.fixed_rows_mut::<3>(0).copy_from(&(r_wb * h_p));
        bias.fixed_rows_mut::<3>(3).copy_from(&(qt * h_w));
        bias.fixed_rows_mut::<2>(6).copy_from(&h_eta);
        grav[2] = self.total_mass * g;
        grav.fixed_rows_mut::<3>(3)
            .copy_from(&(qt * s.cross(&e_z_b) * g));
        grav.fixed_rows_mut::<2>(6).copy_from(&g_eta);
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
    /// Solved in the base frame without forming `B`: see [`Model::forward_dynamics_wrench`].
    pub fn forward_dynamics(
        &self,
        xi: &Vector8,
        xi_dot: &Vector8,
        forces: &Vector8,
    ) -> Option<Vector8> {
        let sm = self.sums(xi, xi_dot);
        let f_w = Vector3::new(forces[0], forces[1], forces[2]);
        let u_ang = Vector3::new(forces[3], forces[4], forces[5]);
        let f_b = sm.r_wb.transpose() * f_w;
        let tau_b = euler_rate_matrix_inverse(sm.trig).transpose() * u_ang;
        self.solve_body(&sm, f_b, tau_b, Vector2::new(forces[6], forces[7]))
    }

    /// Forward dynamics for the rotors' body wrench, the joint torques `tau` (N m) and
    /// external generalized forces `external` (N, N m): `U = [R (0, 0, T); Q^T tau_B; tau]`.
    /// The same as [`Model::forward_dynamics`] with `U + U_ext`, without mapping the wrench
    /// through `R` and `Q^T` and back.
    ///
    /// With `a_b = R^T p_ddot` and `u = Q phi_b_ddot`, the equations divided by `R` and `Q^T`
    /// read `[[M I, -[s]x, kr], [[s]x, W, X], [kr^T, X^T, Y]] [a_b; u; eta_ddot] = rhs`
    /// (the sums of [`Model::terms`]); `a_b` is eliminated and the 5x5 Schur complement
    /// (the inertia about the system's centre of mass in its attitude block) is solved by
    /// Cholesky.
    pub fn forward_dynamics_wrench(
        &self,
        xi: &Vector8,
        xi_dot: &Vector8,
        wrench: &BodyWrench,
        tau: [f64; 2],
        external: &Vector8,
    ) -> Option<Vector8> {
        let sm = self.sums(xi, xi_dot);
        let mut f_b = Vector3::new(0.0, 0.0, wrench.thrust);
        let mut tau_b = wrench.torque;
        let ext_f = Vector3::new(external[0], external[1], external[2]);
        let ext_t = Vector3::new(external[3], external[4], external[5]);
        if ext_f != Vector3::zeros() {
            f_b += sm.r_wb.transpose() * ext_f;
        }
        if ext_t != Vector3::zeros() {
            tau_b += euler_rate_matrix_inverse(sm.trig).transpose() * ext_t;
        }
        self.solve_body(
            &sm,
            f_b,
            tau_b,
            Vector2::new(tau[0] + external[6], tau[1] + external[7]),
        )
    }

    /// Solves the equations of motion in the base frame (see
    /// [`Model::forward_dynamics_wrench`]) for the force `f_b` (N, in B), the torque `tau_b`
    /// (N m, in B) and the joint torques `tau_eta` (N m).
    #[inline]
    fn solve_body(
        &self,
        sm: &Sums,
        f_b: Vector3<f64>,
        tau_b: Vector3<f64>,
        tau_eta: Vector2<f64>,
    ) -> Option<Vector8> {
        let m = self.total_mass;
        if m <= 0.0 || m.is_nan() {
            return None;
        }
        let inv_m = 1.0 / m;
        let g = self.gravity;
        let s = sm.s;
        // Right-hand sides.
        let rb = f_b - sm.h_p - sm.e_z_b * (m * g);
        let rw = tau_b - sm.h_w - s.cross(&sm.e_z_b) * g;
        let re = tau_eta - sm.h_eta - sm.g_eta;
        // Schur complement S = [[W + (s s^T - |s|^2 I)/M, X - [s]x kr / M], [., Y - kr^T kr / M]].
        let ss = s.norm_squared();
        let sxk = [
            s.cross(&sm.kr.column(0).into_owned()),
            s.cross(&sm.kr.column(1).into_owned()),
        ];
        let mut l = [[0.0f64; 5]; 5];
        for i in 0..3 {
            for j in 0..=i {
                let wij = 0.5 * (sm.w_in[(i, j)] + sm.w_in[(j, i)]);
                l[i][j] = wij + (s[i] * s[j] - if i == j { ss } else { 0.0 }) * inv_m;
            }
        }
        for a in 0..2 {
            for j in 0..3 {
                l[3 + a][j] = sm.x_in[(j, a)] - sxk[a][j] * inv_m;
            }
            for b in 0..=a {
                let kk = sm.kr.column(a).dot(&sm.kr.column(b));
                l[3 + a][3 + b] = sm.y_in[(a, b)] - kk * inv_m;
            }
        }
        let sxr = s.cross(&rb);
        let mut y = [
            rw.x - sxr.x * inv_m,
            rw.y - sxr.y * inv_m,
            rw.z - sxr.z * inv_m,
            re.x - sm.kr.column(0).dot(&rb) * inv_m,
            re.y - sm.kr.column(1).dot(&rb) * inv_m,
        ];
        cholesky5_solve(&mut l, &mut y)?;
        let u = Vector3::new(y[0], y[1], y[2]);
        let eta_dd = Vector2::new(y[3], y[4]);
        let a_b = (rb + s.cross(&u) - sm.kr * eta_dd) * inv_m;
        let a_p = sm.r_wb * a_b;
        let phi_dd = euler_rate_matrix_inverse(sm.trig) * u;
        Some(Vector8::from_column_slice(&[
            a_p.x, a_p.y, a_p.z, phi_dd.x, phi_dd.y, phi_dd.z, eta_dd.x, eta_dd.y,
        ]))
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
/// 5x5 Schur complement `S = D - K^T K / M` (Cholesky, written out for the fixed size; only
/// the lower triangles of `B` and `S` are read). `None` if `M` or a pivot of `S` is not
/// positive (or is NaN), i.e. if `B` is not positive definite.
#[inline]
pub fn solve_mass_matrix(b: &Matrix8, r: &Vector8) -> Option<Vector8> {
    let m = b[(0, 0)];
    if m <= 0.0 || m.is_nan() {
        return None;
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
    cholesky5_solve(&mut l, &mut y)?;
    let mut a = Vector8::zeros();
    for c in 0..3 {
        let kq: f64 = (0..5).map(|i| kc[i][c] * y[i]).sum();
        a[c] = (rp[c] - kq) * inv_m;
    }
    for i in 0..5 {
        a[3 + i] = y[i];
    }
    Some(a)
}
