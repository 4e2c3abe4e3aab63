//! `uam.Model`: the 8-DOF Euler-Lagrange model, [P] eqs. (1)-(3), on one state or a batch;
//! with `robot=`, the general rigid-body model of any robot ([`crate::robot`]).

use crate::arrays::{common_batch, map_rows, to_python, Rows};
use crate::errors::value_error;
use crate::params::PyParams;
use crate::robot::{
    input_error, robot_forward_dynamics, robot_generalized_force, robot_model, PyRobot, RobotCalls,
    RobotInputs,
};
use nalgebra::Vector4;
use pyo3::prelude::*;
use uam_model::robot::{RobotDescription, RobotModel};
use uam_model::{generalized_forces, Inputs, Matrix8, Mixer, Model, Params, Vector8};

/// The model of one vehicle: `B(xi) xi_ddot + C(xi, xi_dot) xi_dot + G(xi) = U`, [P] eq. (2).
///
/// Every method takes one state, shape `(8,)`, or a batch, shape `(N, 8)`, and returns
/// arrays of the matching shape (`(8, 8)` or `(N, 8, 8)` for matrices). Coordinates are
/// `xi = [x, y, z, phi, theta, psi, eta1, eta2]` (m, rad: position of the base in the world
/// frame, ZYX Euler angles, the two joint angles); `xi_dot` their rates. Batches are
/// computed in Rust, in parallel, without holding the GIL.
///
/// With `robot=` (a `uam.Robot`), the general rigid-body model of that robot: states
/// `(6 + n,)` or `(N, 6 + n)`, rotor thrusts `(m,)`, joint torques `(n,)`.
#[pyclass(frozen, name = "Model", module = "uam")]
pub struct PyModel {
    model: Model,
    mixer: Mixer,
    /// The general model, for `Model(robot=...)`; the closed form above is then unused.
    robot: Option<RobotModel>,
    robot_obj: Option<Py<PyRobot>>,
}

fn write_matrix(m: &Matrix8, out: &mut [f64]) {
    for i in 0..8 {
        for j in 0..8 {
            out[i * 8 + j] = m[(i, j)];
        }
    }
}

impl PyModel {
    /// The model of `params` with a `payload` (kg) at the end effector.
    pub fn build(params: &Params, payload: f64) -> PyModel {
        let base = Model::new(params);
        let model = if payload > 0.0 {
            base.with_payload(payload)
        } else {
            base
        };
        PyModel {
            model,
            mixer: Mixer::new(params),
            robot: None,
            robot_obj: None,
        }
    }

    /// The general model's calls, for `Model(robot=...)`.
    fn general(&self) -> Option<RobotCalls<'_>> {
        self.robot.as_ref().map(|model| RobotCalls { model })
    }

    /// The general model of this model: the robot's, or \[P\]'s robot of the parameters.
    fn general_model(&self) -> PyResult<std::borrow::Cow<'_, RobotModel>> {
        match &self.robot {
            Some(r) => Ok(std::borrow::Cow::Borrowed(r)),
            None => {
                let d = RobotDescription::paper(self.model.params());
                let r = RobotModel::new(&d)
                    .map_err(|_| input_error("the parameters make no valid robot"))?;
                Ok(std::borrow::Cow::Owned(
                    r.with_payload(self.model.payload_mass()),
                ))
            }
        }
    }

    /// The Rust model.
    pub fn model(&self) -> &Model {
        &self.model
    }
}

#[pymethods]
impl PyModel {
    /// The model of `params` (default: `Params.default()`) with a point mass `payload` (kg)
    /// fixed at the end effector.
    ///
    /// `Model(robot=Robot.load(path), payload=...)`: the general model of a robot instead.
    #[new]
    #[pyo3(signature = (params = None, payload = 0.0, robot = None))]
    fn new(
        params: Option<PyRef<'_, PyParams>>,
        payload: f64,
        robot: Option<Bound<'_, PyRobot>>,
    ) -> PyResult<PyModel> {
        if !(payload.is_finite() && payload >= 0.0) {
            let msg = format!("payload = {payload}: must be a finite number >= 0 (kg)");
            return Err(if robot.is_some() {
                input_error(msg)
            } else {
                value_error(msg)
            });
        }
        if let Some(r) = robot {
            if params.is_some() {
                return Err(input_error(
                    "Model: give either params (the closed-form model) or robot, not both",
                ));
            }
            let mut m = PyModel::build(&Params::default(), 0.0);
            m.robot = Some(robot_model(r.get(), payload)?);
            m.robot_obj = Some(r.unbind());
            return Ok(m);
        }
        let p = params.map_or_else(Params::default, |p| p.inner.clone());
        Ok(PyModel::build(&p, payload))
    }

    /// The parameters of the model (None for `Model(robot=...)`).
    #[getter]
    fn params(&self) -> Option<PyParams> {
        if self.robot.is_some() {
            return None;
        }
        Some(PyParams::new(self.model.params().clone()))
    }

    /// The robot of `Model(robot=...)` (None for the closed-form model of a parameter set).
    #[getter]
    fn robot(&self, py: Python<'_>) -> Option<Py<PyRobot>> {
        self.robot_obj.as_ref().map(|r| r.clone_ref(py))
    }

    /// Number of generalized coordinates (8, or `6 + n` for a robot).
    #[getter]
    fn dof(&self) -> usize {
        self.robot.as_ref().map_or(8, RobotModel::dof)
    }

    /// The payload at the end effector (kg).
    #[getter]
    fn payload(&self) -> f64 {
        match &self.robot {
            Some(r) => r.payload_mass(),
            None => self.model.payload_mass(),
        }
    }

    /// Total mass, payload included (kg).
    #[getter]
    fn total_mass(&self) -> f64 {
        match &self.robot {
            Some(r) => r.total_mass(),
            None => self.model.total_mass(),
        }
    }

    /// Inertia matrix `B(xi)` (symmetric positive definite), summed over the bodies.
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if let Some(g) = self.general() {
            return g.mass_matrix(py, xi);
        }
        let x = Rows::read("xi", xi, 8)?;
        let n = x.batch;
        let out = py.detach(|| {
            map_rows(n.unwrap_or(1), 64, |k, o| {
                write_matrix(&self.model.mass_matrix(&Vector8::from(x.row8(k))), o)
            })
        });
        to_python(py, n, &[8, 8], out)
    }

    /// Coriolis and centrifugal matrix `C(xi, xi_dot)`, from the Christoffel symbols of `B`
    /// (exact derivatives by automatic differentiation).
    fn coriolis<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        xi_dot: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if let Some(g) = self.general() {
            return g.coriolis(py, xi, xi_dot);
        }
        let x = Rows::read("xi", xi, 8)?;
        let v = Rows::read("xi_dot", xi_dot, 8)?;
        let n = common_batch(&[("xi", &x), ("xi_dot", &v)])?;
        let out = py.detach(|| {
            map_rows(n.unwrap_or(1), 64, |k, o| {
                let c = self
                    .model
                    .coriolis_matrix(&Vector8::from(x.row8(k)), &Vector8::from(v.row8(k)));
                write_matrix(&c, o)
            })
        });
        to_python(py, n, &[8, 8], out)
    }

    /// Coriolis and centrifugal forces `C(xi, xi_dot) xi_dot` (N, N m), computed directly
    /// (Newton-Euler form, the simulation's fast path).
    fn bias_forces<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        xi_dot: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if let Some(g) = self.general() {
            return g.vector2(py, xi, xi_dot, |m, x, v| m.bias_forces(x, v));
        }
        let x = Rows::read("xi", xi, 8)?;
        let v = Rows::read("xi_dot", xi_dot, 8)?;
        let n = common_batch(&[("xi", &x), ("xi_dot", &v)])?;
        let out = py.detach(|| {
            map_rows(n.unwrap_or(1), 8, |k, o| {
                let b = self
                    .model
                    .bias_forces(&Vector8::from(x.row8(k)), &Vector8::from(v.row8(k)));
                o.copy_from_slice(b.as_slice())
            })
        });
        to_python(py, n, &[8], out)
    }

    /// Gravity forces `G(xi)` (N, N m).
    fn gravity<'py>(&self, py: Python<'py>, xi: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        if let Some(g) = self.general() {
            return g.gravity(py, xi);
        }
        let x = Rows::read("xi", xi, 8)?;
        let n = x.batch;
        let out = py.detach(|| {
            map_rows(n.unwrap_or(1), 8, |k, o| {
                let g = self.model.gravity_vector(&Vector8::from(x.row8(k)));
                o.copy_from_slice(g.as_slice())
            })
        });
        to_python(py, n, &[8], out)
    }

    /// `(B, C xi_dot, G)` from one pass of the fast path: the terms the shipped controllers
    /// use, `U = C xi_dot + G + B v` (shapes `(8, 8)`, `(8,)`, `(8,)`, or with `N` first).
    fn terms<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        xi_dot: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        if let Some(g) = self.general() {
            return Ok((
                g.mass_matrix(py, xi)?,
                g.vector2(py, xi, xi_dot, |m, x, v| m.bias_forces(x, v))?,
                g.gravity(py, xi)?,
            ));
        }
        let x = Rows::read("xi", xi, 8)?;
        let v = Rows::read("xi_dot", xi_dot, 8)?;
        let n = common_batch(&[("xi", &x), ("xi_dot", &v)])?;
        let all = py.detach(|| {
            map_rows(n.unwrap_or(1), 80, |k, o| {
                let t = self
                    .model
                    .terms(&Vector8::from(x.row8(k)), &Vector8::from(v.row8(k)));
                write_matrix(&t.mass_matrix, &mut o[..64]);
                o[64..72].copy_from_slice(t.bias.as_slice());
                o[72..80].copy_from_slice(t.gravity.as_slice());
            })
        });
        let count = n.unwrap_or(1);
        let (mut b, mut c, mut g) = (
            Vec::with_capacity(count * 64),
            Vec::with_capacity(count * 8),
            Vec::with_capacity(count * 8),
        );
        for row in all.chunks(80) {
            b.extend_from_slice(&row[..64]);
            c.extend_from_slice(&row[64..72]);
            g.extend_from_slice(&row[72..80]);
        }
        Ok((
            to_python(py, n, &[8, 8], b)?,
            to_python(py, n, &[8], c)?,
            to_python(py, n, &[8], g)?,
        ))
    }

    /// Generalized accelerations `xi_ddot = B^-1 (U - C xi_dot - G)`, [P] eq. (3).
    ///
    /// The input is either the actuators, `thrusts` (4 rotor thrusts, N) and `torques` (2
    /// joint torques, N m; either may be left out for zeros), mapped through
    /// `U = Rbar_b N f` ([P] eq. (2)), or a generalized force `u` (8, N and N m). `external`
    /// (8) is added to `U` (wind, contact). No input at all is free fall. No limits are
    /// applied. A non-finite input gives NaN accelerations.
    #[pyo3(signature = (xi, xi_dot, thrusts = None, torques = None, u = None, external = None))]
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        xi_dot: &Bound<'py, PyAny>,
        thrusts: Option<&Bound<'py, PyAny>>,
        torques: Option<&Bound<'py, PyAny>>,
        u: Option<&Bound<'py, PyAny>>,
        external: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if let Some(r) = &self.robot {
            let inputs = RobotInputs::read(r, thrusts, torques, u, external)?;
            return robot_forward_dynamics(py, r, xi, xi_dot, &inputs);
        }
        if u.is_some() && (thrusts.is_some() || torques.is_some()) {
            return Err(value_error(
                "forward_dynamics: give either the actuators (thrusts, torques) or a \
                 generalized force u, not both",
            ));
        }
        let x = Rows::read("xi", xi, 8)?;
        let v = Rows::read("xi_dot", xi_dot, 8)?;
        let read = |name, a: Option<&Bound<'py, PyAny>>, w| match a {
            Some(a) => Rows::read(name, a, w),
            None => Ok(Rows::zeros(w)),
        };
        let generalized = u.is_some();
        let uu = read("u", u, 8)?;
        let th = read("thrusts", thrusts, 4)?;
        let tq = read("torques", torques, 2)?;
        let ext = read("external", external, 8)?;
        let n = common_batch(&[
            ("xi", &x),
            ("xi_dot", &v),
            ("u", &uu),
            ("thrusts", &th),
            ("torques", &tq),
            ("external", &ext),
        ])?;
        let singular = std::sync::atomic::AtomicUsize::new(usize::MAX);
        let out = py.detach(|| {
            map_rows(n.unwrap_or(1), 8, |k, o| {
                let (xk, vk, ek) = (
                    Vector8::from(x.row8(k)),
                    Vector8::from(v.row8(k)),
                    Vector8::from(ext.row8(k)),
                );
                let (acc, finite) = if generalized {
                    let uk = Vector8::from(uu.row8(k)) + ek;
                    let finite = all_finite(&[xk.as_slice(), vk.as_slice(), uk.as_slice()]);
                    (self.model.forward_dynamics(&xk, &vk, &uk), finite)
                } else {
                    let t = th.row(k);
                    let w = self.mixer.wrench(&Vector4::new(t[0], t[1], t[2], t[3]));
                    let q = tq.row(k);
                    let finite = all_finite(&[xk.as_slice(), vk.as_slice(), ek.as_slice(), t, q]);
                    (
                        self.model
                            .forward_dynamics_wrench(&xk, &vk, &w, [q[0], q[1]], &ek),
                        finite,
                    )
                };
                match acc {
                    Ok(a) if finite => o.copy_from_slice(a.as_slice()),
                    _ => {
                        o.fill(f64::NAN);
                        if finite {
                            singular.fetch_min(k, std::sync::atomic::Ordering::Relaxed);
                        }
                    }
                }
            })
        });
        let k = singular.into_inner();
        if k != usize::MAX {
            return Err(value_error(format!(
                "forward_dynamics: the mass matrix is not positive definite at {}",
                if n.is_some() {
                    format!("row {k}")
                } else {
                    "this state".into()
                }
            )));
        }
        to_python(py, n, &[8], out)
    }

    /// The generalized force `U = Rbar_b N f` (N, N m) of rotor `thrusts` (4, N) and joint
    /// `torques` (2, N m) at the state `xi`, [P] eq. (2).
    #[pyo3(signature = (xi, thrusts, torques = None))]
    fn generalized_force<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        thrusts: &Bound<'py, PyAny>,
        torques: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if let Some(r) = &self.robot {
            return robot_generalized_force(py, r, xi, thrusts, torques);
        }
        let x = Rows::read("xi", xi, 8)?;
        let th = Rows::read("thrusts", thrusts, 4)?;
        let tq = match torques {
            Some(t) => Rows::read("torques", t, 2)?,
            None => Rows::zeros(2),
        };
        let n = common_batch(&[("xi", &x), ("thrusts", &th), ("torques", &tq)])?;
        let out = py.detach(|| {
            map_rows(n.unwrap_or(1), 8, |k, o| {
                let (t, q) = (th.row(k), tq.row(k));
                let f = Inputs::from_column_slice(&[t[0], t[1], t[2], t[3], q[0], q[1]]);
                let u = generalized_forces(&self.mixer, &Vector8::from(x.row8(k)), &f);
                o.copy_from_slice(u.as_slice())
            })
        });
        to_python(py, n, &[8], out)
    }

    /// Position of the end effector in the world frame (m), shape `(3,)` or `(N, 3)`.
    fn end_effector<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if let Some(g) = self.general() {
            return g.end_effector(py, xi, false);
        }
        let x = Rows::read("xi", xi, 8)?;
        let n = x.batch;
        let out = py.detach(|| {
            map_rows(n.unwrap_or(1), 3, |k, o| {
                let s = self
                    .model
                    .body_states(&Vector8::from(x.row8(k)), &Vector8::zeros());
                o.copy_from_slice(s.positions[3].as_slice())
            })
        });
        to_python(py, n, &[3], out)
    }

    /// Total energy `1/2 xi_dot^T B xi_dot + u(xi)` (J): a float, or shape `(N,)`.
    fn energy<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        xi_dot: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.energies(py, xi, xi_dot, 2)
    }

    /// Kinetic energy `1/2 xi_dot^T B xi_dot` (J): a float, or shape `(N,)`.
    fn kinetic_energy<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        xi_dot: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.energies(py, xi, xi_dot, 0)
    }

    /// Potential energy `u(xi) = sum m g z` over the bodies (J): a float, or shape `(N,)`.
    fn potential_energy<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if let Some(g) = self.general() {
            return g.scalar2(py, xi, None, |m, x, _| m.potential_energy(x));
        }
        let zeros = numpy::PyArray1::<f64>::zeros(py, 8, false).into_any();
        let x = Rows::read("xi", xi, 8)?;
        let z = match x.batch {
            Some(n) => numpy::PyArray2::<f64>::zeros(py, [n, 8], false).into_any(),
            None => zeros,
        };
        self.energies(py, xi, &z, 1)
    }

    /// Pose of the end-effector frame in W as a homogeneous matrix `(4, 4)` (rotation and
    /// position, m), or `(N, 4, 4)`; for a parameter set, of \[P\]'s robot built from it.
    fn end_effector_pose<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let m = self.general_model()?;
        RobotCalls { model: &m }.end_effector(py, xi, true)
    }

    /// The end effector's Jacobian `(6, dof)`: the velocity of its origin (rows 0-2, m/s)
    /// and its angular velocity (rows 3-5, rad/s) in W are `J xi_dot`; or `(N, 6, dof)`.
    fn end_effector_jacobian<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let m = self.general_model()?;
        RobotCalls { model: &m }.end_effector_jacobian(py, xi)
    }

    /// The joints' viscous damping forces `D q_dot` (zero on the base's coordinates; the
    /// forward dynamics subtracts them), shape `(dof,)` or `(N, dof)`.
    fn damping_forces<'py>(
        &self,
        py: Python<'py>,
        xi_dot: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let m = self.general_model()?;
        RobotCalls { model: &m }.vector2(py, xi_dot, xi_dot, |m, _, v| m.damping_forces(v))
    }

    fn __repr__(&self) -> String {
        if let Some(r) = &self.robot {
            return format!(
                "Model(robot={:?}, dof={}, total_mass={} kg, payload={} kg)",
                r.description().name,
                r.dof(),
                r.total_mass(),
                r.payload_mass()
            );
        }
        format!(
            "Model(total_mass={} kg, payload={} kg)",
            self.model.total_mass(),
            self.model.payload_mass()
        )
    }
}

impl PyModel {
    /// Kinetic (`which` 0), potential (1) or total (2) energy.
    fn energies<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        xi_dot: &Bound<'py, PyAny>,
        which: u8,
    ) -> PyResult<Bound<'py, PyAny>> {
        if let Some(g) = self.general() {
            return g.scalar2(py, xi, Some(xi_dot), move |m, x, v| match which {
                0 => m.kinetic_energy(x, v),
                1 => m.potential_energy(x),
                _ => m.kinetic_energy(x, v) + m.potential_energy(x),
            });
        }
        let x = Rows::read("xi", xi, 8)?;
        let v = Rows::read("xi_dot", xi_dot, 8)?;
        let n = common_batch(&[("xi", &x), ("xi_dot", &v)])?;
        let out = py.detach(|| {
            map_rows(n.unwrap_or(1), 1, |k, o| {
                let (xk, vk) = (Vector8::from(x.row8(k)), Vector8::from(v.row8(k)));
                let t = if which != 1 {
                    self.model.kinetic_energy(&xk, &vk)
                } else {
                    0.0
                };
                let p = if which != 0 {
                    self.model.potential_energy(&xk)
                } else {
                    0.0
                };
                o[0] = t + p;
            })
        });
        to_python(py, n, &[], out)
    }
}

/// Whether every number of every slice is finite.
fn all_finite(parts: &[&[f64]]) -> bool {
    parts.iter().all(|p| p.iter().all(|a| a.is_finite()))
}
