//! `uam.Params`: the parameter set of the vehicle (the plant, or a controller's nominal model).

use crate::arrays::{fmt_shape, Rows};
use crate::errors::{config_errors, field_errors, value_error};
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyAttributeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use uam_model::Params;

/// The leaves of a parameter set, as dotted paths (the keys of the TOML file).
pub const LEAVES: [&str; 17] = [
    "gravity",
    "base.mass",
    "base.inertia",
    "arm.joint_offset",
    "arm.link1.mass",
    "arm.link1.length",
    "arm.link1.com",
    "arm.link1.inertia",
    "arm.link2.mass",
    "arm.link2.length",
    "arm.link2.com",
    "arm.link2.inertia",
    "rotors.arm_length",
    "rotors.yaw_moment_ratio",
    "rotors.thrust_min",
    "rotors.thrust_max",
    "joints.torque_limit",
];

/// The tables of a parameter set.
const SECTIONS: [&str; 6] = ["base", "arm", "arm.link1", "arm.link2", "rotors", "joints"];

/// One leaf of a parameter set, to read or write.
enum Leaf<'a> {
    Scalar(&'a mut f64),
    Vector(&'a mut [f64]),
    Matrix(&'a mut [[f64; 3]; 3]),
}

fn leaf_mut<'a>(p: &'a mut Params, path: &str) -> Option<Leaf<'a>> {
    use Leaf::*;
    Some(match path {
        "gravity" => Scalar(&mut p.gravity),
        "base.mass" => Scalar(&mut p.base.mass),
        "base.inertia" => Matrix(&mut p.base.inertia),
        "arm.joint_offset" => Vector(&mut p.arm.joint_offset),
        "arm.link1.mass" => Scalar(&mut p.arm.link1.mass),
        "arm.link1.length" => Scalar(&mut p.arm.link1.length),
        "arm.link1.com" => Scalar(&mut p.arm.link1.com),
        "arm.link1.inertia" => Matrix(&mut p.arm.link1.inertia),
        "arm.link2.mass" => Scalar(&mut p.arm.link2.mass),
        "arm.link2.length" => Scalar(&mut p.arm.link2.length),
        "arm.link2.com" => Scalar(&mut p.arm.link2.com),
        "arm.link2.inertia" => Matrix(&mut p.arm.link2.inertia),
        "rotors.arm_length" => Scalar(&mut p.rotors.arm_length),
        "rotors.yaw_moment_ratio" => Scalar(&mut p.rotors.yaw_moment_ratio),
        "rotors.thrust_min" => Scalar(&mut p.rotors.thrust_min),
        "rotors.thrust_max" => Scalar(&mut p.rotors.thrust_max),
        "joints.torque_limit" => Vector(&mut p.joints.torque_limit),
        _ => return None,
    })
}

/// The dotted path of `name`: itself, or the leaf or table whose dots are written as `_`
/// (`base_mass` for `base.mass`; unambiguous for this set of keys).
fn resolve(name: &str) -> Option<&'static str> {
    LEAVES
        .iter()
        .chain(SECTIONS.iter())
        .find(|p| **p == name || p.replace('.', "_") == name)
        .copied()
}

/// The value of a leaf: a float, or a numpy array of shape `(n,)` or `(3, 3)`.
fn leaf_value<'py>(py: Python<'py>, p: &Params, path: &str) -> Option<Bound<'py, PyAny>> {
    let mut p = p.clone();
    Some(match leaf_mut(&mut p, path)? {
        Leaf::Scalar(v) => pyo3::types::PyFloat::new(py, *v).into_any(),
        Leaf::Vector(v) => PyArray1::from_slice(py, v).into_any(),
        Leaf::Matrix(m) => {
            let rows: Vec<Vec<f64>> = m.iter().map(|r| r.to_vec()).collect();
            // A 3x3 list always forms an array.
            PyArray2::from_vec2(py, &rows).ok()?.into_any()
        }
    })
}

/// Sets the leaf `path` of `p` to the Python value `v` (type and shape checked; the rules of
/// the values are checked afterwards by [`uam_config::validate_params`]).
fn set_leaf(p: &mut Params, path: &str, v: &Bound<'_, PyAny>) -> PyResult<()> {
    let bad = |what: &str| value_error(format!("Params.replace: {path} must be {what}"));
    match leaf_mut(p, path).ok_or_else(|| bad("a leaf"))? {
        Leaf::Scalar(x) => *x = v.extract::<f64>().map_err(|_| bad("a number"))?,
        Leaf::Vector(x) => {
            let n = x.len();
            let r = Rows::read(path, v, n)?;
            if r.batch.is_some() {
                return Err(bad(&format!("{n} numbers")));
            }
            x.copy_from_slice(r.row(0));
        }
        Leaf::Matrix(m) => {
            let a: PyArrayLikeDyn<'_, f64, AllowTypeChange> = v
                .extract()
                .map_err(|_| bad("a 3x3 matrix of numbers (rows)"))?;
            if a.shape() != [3, 3] {
                return Err(bad(&format!(
                    "a 3x3 matrix of numbers (rows), not of shape {}",
                    fmt_shape(a.shape())
                )));
            }
            let view = a.as_array();
            for i in 0..3 {
                for j in 0..3 {
                    m[i][j] = view[[i, j]];
                }
            }
        }
    }
    Ok(())
}

/// Applies `changes` (names as in [`resolve`], a table's name with a dict) under `prefix`.
fn apply(p: &mut Params, prefix: &str, changes: &Bound<'_, PyDict>) -> PyResult<()> {
    for (k, v) in changes.iter() {
        let key: String = k
            .extract()
            .map_err(|_| value_error("Params.replace: keys must be strings"))?;
        let name = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        let Some(path) = resolve(&name) else {
            return Err(crate::errors::InputError::new_err(format!(
                "Params.replace: unknown parameter `{name}`; the parameters are {} (dots may \
                 be written as `_`, a table may be given as a dict)",
                LEAVES.join(", ")
            )));
        };
        if SECTIONS.contains(&path) {
            let d = v.cast::<PyDict>().map_err(|_| {
                value_error(format!(
                    "Params.replace: `{path}` is a table: give a dict of its fields"
                ))
            })?;
            apply(p, path, d)?;
        } else {
            set_leaf(p, path, &v)?;
        }
    }
    Ok(())
}

/// The nested dict of a parameter set (tables as dicts, vectors and matrices as lists).
fn to_dict<'py>(py: Python<'py>, p: &Params, prefix: &str) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let children = LEAVES.iter().chain(SECTIONS.iter()).filter(|path| {
        let rest = if prefix.is_empty() {
            Some(**path)
        } else {
            path.strip_prefix(prefix).and_then(|r| r.strip_prefix('.'))
        };
        rest.is_some_and(|r| !r.contains('.'))
    });
    for path in children {
        let key = path.rsplit('.').next().unwrap_or(path);
        if SECTIONS.contains(path) {
            d.set_item(key, to_dict(py, p, path)?)?;
        } else {
            let mut q = p.clone();
            match leaf_mut(&mut q, path) {
                Some(Leaf::Scalar(v)) => d.set_item(key, *v)?,
                Some(Leaf::Vector(v)) => d.set_item(key, v.to_vec())?,
                Some(Leaf::Matrix(m)) => d.set_item(key, m.map(|r| r.to_vec()).to_vec())?,
                None => {}
            }
        }
    }
    Ok(d)
}

/// The parameter set of the vehicle: masses, inertias, lengths, rotor and joint limits (SI
/// units), as in `params/default.toml`.
///
/// Immutable. Fields read as attributes, by table (`params.base.mass`,
/// `params.arm.link1.length`) or flat (`params.base_mass`); vectors and matrices come as
/// numpy arrays. `replace(**changes)` gives a modified, checked copy.
#[pyclass(frozen, name = "Params", module = "uam")]
#[derive(Clone)]
pub struct PyParams {
    /// The parameter set.
    pub inner: Params,
}

/// A table of a parameter set (`params.base`, `params.arm.link1`), read-only.
#[pyclass(frozen, name = "ParamsTable", module = "uam")]
pub struct PyParamsTable {
    params: Params,
    prefix: &'static str,
}

fn lookup<'py>(
    py: Python<'py>,
    p: &Params,
    prefix: &str,
    name: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let full = if prefix.is_empty() {
        name.to_string()
    } else {
        format!("{prefix}.{name}")
    };
    match resolve(&full) {
        Some(path) if SECTIONS.contains(&path) => Ok(Bound::new(
            py,
            PyParamsTable {
                params: p.clone(),
                prefix: path,
            },
        )?
        .into_any()),
        Some(path) => leaf_value(py, p, path)
            .ok_or_else(|| PyAttributeError::new_err(format!("no parameter `{full}`"))),
        None => Err(PyAttributeError::new_err(format!(
            "no parameter `{full}`; the parameters are {}",
            LEAVES.join(", ")
        ))),
    }
}

fn names(prefix: &str) -> Vec<String> {
    LEAVES
        .iter()
        .chain(SECTIONS.iter())
        .filter_map(|p| {
            let rest = if prefix.is_empty() {
                Some(*p)
            } else {
                p.strip_prefix(prefix).and_then(|r| r.strip_prefix('.'))
            }?;
            (!rest.contains('.')).then(|| rest.to_string())
        })
        .collect()
}

#[pymethods]
impl PyParamsTable {
    fn __getattr__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        lookup(py, &self.params, self.prefix, name)
    }

    fn __dir__(&self) -> Vec<String> {
        names(self.prefix)
    }

    /// The table as a nested dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        to_dict(py, &self.params, self.prefix)
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let d = to_dict(py, &self.params, self.prefix)?;
        Ok(format!("ParamsTable({}: {})", self.prefix, d.repr()?))
    }
}

impl PyParams {
    /// Wraps a parameter set.
    pub fn new(inner: Params) -> PyParams {
        PyParams { inner }
    }
}

#[pymethods]
impl PyParams {
    /// The default set (the same values as `params/default.toml`).
    #[new]
    fn py_new() -> PyParams {
        PyParams::new(Params::default())
    }

    /// The default set (the same values as `params/default.toml`).
    #[staticmethod]
    fn default() -> PyParams {
        PyParams::new(Params::default())
    }

    /// Reads and checks a parameter file (TOML). Raises `InputError` naming the file, line,
    /// column and field of every problem.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<PyParams> {
        uam_config::load_params(&path)
            .map(PyParams::new)
            .map_err(|e| config_errors(py, &[e]))
    }

    /// Reads and checks a parameter set from TOML text; `path` names it in messages.
    #[staticmethod]
    #[pyo3(signature = (text, path = None))]
    fn from_toml(py: Python<'_>, text: &str, path: Option<PathBuf>) -> PyResult<PyParams> {
        let path = path.unwrap_or_else(|| PathBuf::from("<params>"));
        uam_config::parse_toml(&path, text, uam_config::validate_params)
            .map(PyParams::new)
            .map_err(|e| config_errors(py, &[e]))
    }

    /// A copy with some values changed, checked like a file: `replace(base_mass=2.2)`,
    /// `replace(**{"arm.link1.length": 0.2})`, `replace(rotors={"thrust_max": 12.0})`.
    /// Raises `InputError` for an unknown name or a value that breaks a rule.
    #[pyo3(signature = (**changes))]
    fn replace(&self, py: Python<'_>, changes: Option<&Bound<'_, PyDict>>) -> PyResult<PyParams> {
        let mut p = self.inner.clone();
        if let Some(c) = changes {
            apply(&mut p, "", c)?;
        }
        let errors = uam_config::validate_params(&p);
        if errors.is_empty() {
            Ok(PyParams::new(p))
        } else {
            Err(field_errors(py, "Params.replace", &errors))
        }
    }

    /// The dotted names of every value (`base.mass`, `arm.link1.inertia`, ...).
    #[staticmethod]
    fn fields() -> Vec<&'static str> {
        LEAVES.to_vec()
    }

    /// The set as a nested dict (as the TOML file's tables).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        to_dict(py, &self.inner, "")
    }

    /// Total mass of the vehicle and arm, without payload (kg).
    #[getter]
    fn total_mass(&self) -> f64 {
        self.inner.total_mass()
    }

    fn __getattr__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        lookup(py, &self.inner, "", name)
    }

    fn __dir__(&self) -> Vec<String> {
        let mut n = names("");
        n.extend(
            [
                "replace",
                "to_dict",
                "fields",
                "total_mass",
                "load",
                "from_toml",
                "default",
            ]
            .map(String::from),
        );
        n
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyParams>()
            .is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let d = to_dict(py, &self.inner, "")?;
        Ok(format!("Params({})", d.repr()?))
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        // Pickled as its TOML-equivalent JSON (every value round-trips exactly).
        let json = serde_json::to_string(&self.inner)
            .map_err(|e| value_error(format!("cannot serialize the parameters: {e}")))?;
        let f = py.import("uam")?.getattr("_params_from_json")?;
        Ok((f, (json,)))
    }
}

/// Rebuilds a pickled `Params` (see `Params.__reduce__`).
#[pyfunction]
pub fn _params_from_json(json: String) -> PyResult<PyParams> {
    let p: Params = serde_json::from_str(&json)
        .map_err(|e| value_error(format!("not a pickled Params: {e}")))?;
    Ok(PyParams::new(p))
}
