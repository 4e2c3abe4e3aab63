//! `uam.Robot` (a robot file and its URDF, checked), `uam.Model(robot=...)` (the general
//! rigid-body model of `uam_model::robot` on `(6 + n,)` states and `(N, 6 + n)` batches) and
//! `uam.RobotSimulation` (open-loop RK4 flight of any robot from Python).

use crate::arrays::{common_batch, map_rows, to_python, Rows};
use crate::errors::config_errors;
use crate::params::PyParams;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use uam_model::robot::{DofMatrix, DofVector, JointKind, RobotDescription, RobotModel};
use uam_model::Params;

/// A `uam.InputError` with `message` (no file, an empty `problems` list).
///
/// **Choice:** every bad argument of the robot API (a shape, a value out of range) is a
/// `uam.InputError`, as bad files are; the closed-form `Model`'s shape errors stay plain
/// `ValueError`s as before (`InputError` is a `ValueError`, so both are caught alike).
pub fn input_error(message: impl Into<String>) -> PyErr {
    let err = crate::errors::InputError::new_err(message.into());
    Python::attach(|py| {
        let _ = err
            .value(py)
            .setattr("problems", pyo3::types::PyList::empty(py));
    });
    err
}

/// Reads rows of `width` numbers; a bad shape or type is a `uam.InputError`.
pub fn rows(name: &str, obj: &Bound<'_, PyAny>, width: usize) -> PyResult<Rows> {
    Rows::read(name, obj, width).map_err(|e| input_error(message(obj.py(), &e)))
}

/// The message of an exception (without its type's name).
fn message(py: Python<'_>, e: &PyErr) -> String {
    e.value(py).to_string()
}

fn batch(py: Python<'_>, args: &[(&str, &Rows)]) -> PyResult<Option<usize>> {
    common_batch(args).map_err(|e| input_error(message(py, &e)))
}

/// A robot: links, joints and rotors from a robot file and its URDF, checked on load.
///
/// Coordinates of its states: `xi = [x, y, z, phi, theta, psi, q_1 .. q_n]`, the base link
/// frame's origin in W (m), ZYX Euler angles (rad), then the joints in `joint_names`'
/// order (rad or m); inputs: the thrusts of `rotors` in their order (N) and the joint
/// torques in the joints' order (N m or N).
#[pyclass(frozen, name = "Robot", module = "uam")]
pub struct PyRobot {
    pub(crate) description: RobotDescription,
    path: Option<PathBuf>,
    end_effector_link: String,
}

impl PyRobot {
    /// The robot of a checked description (a scenario's plant), without a file.
    pub(crate) fn from_description(description: RobotDescription) -> PyRobot {
        let end_effector_link = PyRobot::ee_name(&description);
        PyRobot {
            description,
            path: None,
            end_effector_link,
        }
    }

    /// The description's end-effector link name.
    fn ee_name(d: &RobotDescription) -> String {
        d.links
            .get(d.end_effector)
            .map_or_else(String::new, |l| l.name.clone())
    }
}

#[pymethods]
impl PyRobot {
    /// Reads and checks a robot file (TOML) and the URDF it names; bad files raise
    /// `uam.InputError` with the file, line:col, key and what is wrong.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<PyRobot> {
        let loaded = py
            .detach(|| uam_config::load_robot(&path))
            .map_err(|e| config_errors(py, &[e]))?;
        Ok(PyRobot {
            description: loaded.description,
            path: Some(loaded.path),
            end_effector_link: loaded.end_effector_link,
        })
    }

    /// \[P\]'s robot (quadrotor, two-joint pitch arm) built from a parameter set (default:
    /// `Params.default()`), joints `eta1`, `eta2`: the same physics as `uam.Model(params)`.
    #[staticmethod]
    #[pyo3(signature = (params = None))]
    fn paper(params: Option<PyRef<'_, PyParams>>) -> PyRobot {
        let p = params.map_or_else(Params::default, |p| p.inner.clone());
        PyRobot::from_description(RobotDescription::paper(&p))
    }

    /// The robot's name.
    #[getter]
    fn name(&self) -> String {
        self.description.name.clone()
    }

    /// The robot file it was loaded from (None for `Robot.paper()`).
    #[getter]
    fn path(&self) -> Option<PathBuf> {
        self.path.clone()
    }

    /// Names of the joints, in coordinate order (depth-first from the base).
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.description
            .joints
            .iter()
            .map(|j| j.name.clone())
            .collect()
    }

    /// Names of the links (fixed joints merged): the base first, then each joint's child.
    #[getter]
    fn link_names(&self) -> Vec<String> {
        self.description
            .links
            .iter()
            .map(|l| l.name.clone())
            .collect()
    }

    /// The end-effector link's name (payloads attach at its frame's origin).
    #[getter]
    fn end_effector(&self) -> String {
        self.end_effector_link.clone()
    }

    /// Number of joints `n`.
    #[getter]
    fn n_joints(&self) -> usize {
        self.description.joints.len()
    }

    /// Number of rotors `m`.
    #[getter]
    fn n_rotors(&self) -> usize {
        self.description.rotors.len()
    }

    /// Number of generalized coordinates, `6 + n`.
    #[getter]
    fn dof(&self) -> usize {
        self.description.dof()
    }

    /// Gravitational acceleration along -z of W (m/s^2).
    #[getter]
    fn gravity(&self) -> f64 {
        self.description.gravity
    }

    /// Total mass of the links (kg).
    #[getter]
    fn total_mass(&self) -> f64 {
        self.description.links.iter().map(|l| l.mass).sum()
    }

    /// The rotors, in input order: dicts of `position` (m, base frame), `axis` (unit),
    /// `spin` (+1/-1), `torque_ratio` (m), `thrust_min`, `thrust_max` (N), `time_constant` (s).
    #[getter]
    fn rotors<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let mut out = Vec::new();
        for r in &self.description.rotors {
            let d = PyDict::new(py);
            d.set_item("position", r.position.as_slice().to_vec())?;
            d.set_item("axis", r.axis.as_slice().to_vec())?;
            d.set_item("spin", r.spin)?;
            d.set_item("torque_ratio", r.torque_ratio)?;
            d.set_item("thrust_min", r.thrust_min)?;
            d.set_item("thrust_max", r.thrust_max)?;
            d.set_item("time_constant", r.time_constant)?;
            out.push(d);
        }
        Ok(out)
    }

    /// The joints, in coordinate order: dicts of `name`, `kind` ("revolute" or
    /// "prismatic"), `parent` and `child` (link names), `axis` (in the joint frame),
    /// `effort` (N m or N; None: unlimited), `damping`, `limits` (None or (lower, upper)).
    #[getter]
    fn joints<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let links = &self.description.links;
        let mut out = Vec::new();
        for j in &self.description.joints {
            let d = PyDict::new(py);
            d.set_item("name", &j.name)?;
            let kind = match j.kind {
                JointKind::Revolute => "revolute",
                JointKind::Prismatic => "prismatic",
            };
            d.set_item("kind", kind)?;
            d.set_item("parent", links.get(j.parent).map(|l| l.name.clone()))?;
            d.set_item("child", links.get(j.child).map(|l| l.name.clone()))?;
            d.set_item("axis", j.axis.as_slice().to_vec())?;
            d.set_item("effort", j.effort)?;
            d.set_item("damping", j.damping)?;
            d.set_item("limits", j.limits)?;
            out.push(d);
        }
        Ok(out)
    }

    fn __repr__(&self) -> String {
        format!(
            "Robot(name={:?}, joints={}, rotors={})",
            self.description.name,
            self.description.joints.len(),
            self.description.rotors.len()
        )
    }
}

/// Builds the model of a robot with a payload (kg).
pub fn robot_model(robot: &PyRobot, payload: f64) -> PyResult<RobotModel> {
    let model = RobotModel::new(&robot.description).map_err(|errs| {
        let text: Vec<String> = errs.iter().map(|e| e.to_string()).collect();
        input_error(format!(
            "robot {}: {}",
            robot.description.name,
            text.join("; ")
        ))
    })?;
    Ok(if payload > 0.0 {
        model.with_payload(payload)
    } else {
        model
    })
}

/// The batched methods of `uam.Model` on a general robot.
pub struct RobotCalls<'a> {
    /// The model of the robot (payload included).
    pub model: &'a RobotModel,
}

impl RobotCalls<'_> {
    fn dof(&self) -> usize {
        self.model.dof()
    }

    /// `M(xi)`, `(dof, dof)` or `(N, dof, dof)`.
    pub fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let d = self.dof();
        let x = rows("xi", xi, d)?;
        let out = py.detach(|| {
            map_rows(x.batch.unwrap_or(1), d * d, |k, o| {
                write_dof_matrix(&self.model.mass_matrix(x.row(k)), o)
            })
        });
        to_python(py, x.batch, &[d, d], out)
    }

    /// `C(xi, xi_dot)` of the Christoffel symbols, `(dof, dof)` or `(N, dof, dof)`.
    pub fn coriolis<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        xi_dot: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let d = self.dof();
        let x = rows("xi", xi, d)?;
        let v = rows("xi_dot", xi_dot, d)?;
        let n = batch(py, &[("xi", &x), ("xi_dot", &v)])?;
        let out = py.detach(|| {
            map_rows(n.unwrap_or(1), d * d, |k, o| {
                write_dof_matrix(&self.model.coriolis_matrix(x.row(k), v.row(k)), o)
            })
        });
        to_python(py, n, &[d, d], out)
    }

    /// A vector function of `(xi, xi_dot)` on one state or a batch.
    pub fn vector2<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        xi_dot: &Bound<'py, PyAny>,
        f: impl Fn(&RobotModel, &[f64], &[f64]) -> DofVector + Sync,
    ) -> PyResult<Bound<'py, PyAny>> {
        let d = self.dof();
        let x = rows("xi", xi, d)?;
        let v = rows("xi_dot", xi_dot, d)?;
        let n = batch(py, &[("xi", &x), ("xi_dot", &v)])?;
        let out = py.detach(|| {
            map_rows(n.unwrap_or(1), d, |k, o| {
                o.copy_from_slice(&f(self.model, x.row(k), v.row(k)))
            })
        });
        to_python(py, n, &[d], out)
    }

    /// `G(xi)`, `(dof,)` or `(N, dof)`.
    pub fn gravity<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let d = self.dof();
        let x = rows("xi", xi, d)?;
        let out = py.detach(|| {
            map_rows(x.batch.unwrap_or(1), d, |k, o| {
                o.copy_from_slice(&self.model.gravity_vector(x.row(k)))
            })
        });
        to_python(py, x.batch, &[d], out)
    }

    /// A scalar function of `(xi, xi_dot)`: a float for one state, `(N,)` for a batch.
    pub fn scalar2<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        xi_dot: Option<&Bound<'py, PyAny>>,
        f: impl Fn(&RobotModel, &[f64], &[f64]) -> f64 + Sync,
    ) -> PyResult<Bound<'py, PyAny>> {
        let d = self.dof();
        let x = rows("xi", xi, d)?;
        let v = match xi_dot {
            Some(v) => rows("xi_dot", v, d)?,
            None => Rows::zeros(d),
        };
        let n = batch(py, &[("xi", &x), ("xi_dot", &v)])?;
        let out = py.detach(|| {
            map_rows(n.unwrap_or(1), 1, |k, o| {
                o[0] = f(self.model, x.row(k), v.row(k))
            })
        });
        to_python(py, n, &[], out)
    }

    /// The end effector: its position `(3,)` (`pose = false`) or its pose as a homogeneous
    /// matrix `(4, 4)` in W (`pose = true`); `(N, ...)` for a batch.
    pub fn end_effector<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
        pose: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let x = rows("xi", xi, self.dof())?;
        let width = if pose { 16 } else { 3 };
        let out = py.detach(|| {
            map_rows(x.batch.unwrap_or(1), width, |k, o| {
                let h = self.model.end_effector_pose(x.row(k)).to_homogeneous();
                if pose {
                    for i in 0..4 {
                        for j in 0..4 {
                            o[i * 4 + j] = h[(i, j)];
                        }
                    }
                } else {
                    o.copy_from_slice(&[h[(0, 3)], h[(1, 3)], h[(2, 3)]]);
                }
            })
        });
        let shape: &[usize] = if pose { &[4, 4] } else { &[3] };
        to_python(py, x.batch, shape, out)
    }

    /// The end effector's Jacobian `(6, 6 + n)` (velocity of its origin, then its angular
    /// velocity, in W); `(N, 6, 6 + n)` for a batch.
    pub fn end_effector_jacobian<'py>(
        &self,
        py: Python<'py>,
        xi: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let d = self.dof();
        let x = rows("xi", xi, d)?;
        let out = py.detach(|| {
            map_rows(x.batch.unwrap_or(1), 6 * d, |k, o| {
                let j = self.model.end_effector_jacobian(x.row(k));
                for r in 0..6 {
                    for c in 0..d {
                        o[r * d + c] = j[(r, c)];
                    }
                }
            })
        });
        to_python(py, x.batch, &[6, d], out)
    }
}

/// Inputs of forward dynamics and generalized forces on a robot: rotor thrusts and joint
/// torques, or a generalized force, plus an external generalized force.
pub struct RobotInputs {
    /// Rotor thrusts (N), width `m`.
    pub thrusts: Rows,
    /// Joint torques (N m or N), width `n`.
    pub torques: Rows,
    /// A generalized force instead of the actuators, width `6 + n`.
    pub u: Option<Rows>,
    /// External generalized forces added, width `6 + n`.
    pub external: Rows,
}

impl RobotInputs {
    /// Reads the arguments (left out: zeros); `u` excludes `thrusts` and `torques`.
    pub fn read(
        model: &RobotModel,
        thrusts: Option<&Bound<'_, PyAny>>,
        torques: Option<&Bound<'_, PyAny>>,
        u: Option<&Bound<'_, PyAny>>,
        external: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<RobotInputs> {
        if u.is_some() && (thrusts.is_some() || torques.is_some()) {
            return Err(input_error(
                "give either the actuators (thrusts, torques) or a generalized force u, not both",
            ));
        }
        let opt = |name, a: Option<&Bound<'_, PyAny>>, w| match a {
            Some(a) => rows(name, a, w),
            None => Ok(Rows::zeros(w)),
        };
        let d = model.dof();
        Ok(RobotInputs {
            thrusts: opt("thrusts", thrusts, model.n_rotors())?,
            torques: opt("torques", torques, model.n_joints())?,
            u: u.map(|a| rows("u", a, d)).transpose()?,
            external: opt("external", external, d)?,
        })
    }

    /// The arguments with their names (for the common batch).
    pub fn named(&self) -> Vec<(&str, &Rows)> {
        let mut v = vec![
            ("thrusts", &self.thrusts),
            ("torques", &self.torques),
            ("external", &self.external),
        ];
        if let Some(u) = &self.u {
            v.push(("u", u));
        }
        v
    }

    /// `U + U_ext` at row `k` of state `xi` (N, N m).
    pub fn forces(&self, model: &RobotModel, xi: &[f64], k: usize) -> DofVector {
        let mut f = match &self.u {
            Some(u) => DofVector::from_slice(u.row(k)),
            None => model.generalized_forces(xi, self.thrusts.row(k), self.torques.row(k)),
        };
        for (a, e) in f.iter_mut().zip(self.external.row(k)) {
            *a += e;
        }
        f
    }

    /// Whether every input of row `k` is finite.
    pub fn finite(&self, k: usize) -> bool {
        self.named()
            .iter()
            .all(|(_, r)| r.row(k).iter().all(|a| a.is_finite()))
    }
}

/// `xi_ddot` of a robot for the inputs; NaN rows where an input is not finite, an error
/// where the mass matrix is not positive definite.
pub fn robot_forward_dynamics<'py>(
    py: Python<'py>,
    model: &RobotModel,
    xi: &Bound<'py, PyAny>,
    xi_dot: &Bound<'py, PyAny>,
    inputs: &RobotInputs,
) -> PyResult<Bound<'py, PyAny>> {
    let d = model.dof();
    let x = rows("xi", xi, d)?;
    let v = rows("xi_dot", xi_dot, d)?;
    let mut named = vec![("xi", &x), ("xi_dot", &v)];
    named.extend(inputs.named());
    let n = batch(py, &named)?;
    let singular = std::sync::atomic::AtomicUsize::new(usize::MAX);
    let out = py.detach(|| {
        map_rows(n.unwrap_or(1), d, |k, o| {
            let (xk, vk) = (x.row(k), v.row(k));
            let finite = inputs.finite(k) && xk.iter().chain(vk).all(|a| a.is_finite());
            let acc = if finite {
                model.forward_dynamics(xk, vk, &inputs.forces(model, xk, k))
            } else {
                Err(uam_model::SingularMassMatrix)
            };
            match acc {
                Ok(a) => o.copy_from_slice(&a),
                Err(_) => {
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
        let at = if n.is_some() {
            format!("row {k}")
        } else {
            "this state".into()
        };
        return Err(input_error(format!(
            "forward_dynamics: the mass matrix is not positive definite at {at}"
        )));
    }
    to_python(py, n, &[d], out)
}

/// The generalized force of rotor thrusts and joint torques at `xi`.
pub fn robot_generalized_force<'py>(
    py: Python<'py>,
    model: &RobotModel,
    xi: &Bound<'py, PyAny>,
    thrusts: &Bound<'py, PyAny>,
    torques: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let d = model.dof();
    let x = rows("xi", xi, d)?;
    let inputs = RobotInputs::read(model, Some(thrusts), torques, None, None)?;
    let mut named = vec![("xi", &x)];
    named.extend(inputs.named());
    let n = batch(py, &named)?;
    let out = py.detach(|| {
        map_rows(n.unwrap_or(1), d, |k, o| {
            o.copy_from_slice(&inputs.forces(model, x.row(k), k))
        })
    });
    to_python(py, n, &[d], out)
}

/// A square matrix of the general model row by row into `o` (`dof * dof` values).
fn write_dof_matrix(m: &DofMatrix, o: &mut [f64]) {
    let d = m.nrows();
    for i in 0..d {
        o[i * d..(i + 1) * d].copy_from_slice(m.row(i));
    }
}
