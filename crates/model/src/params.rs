//! Physical parameters of the aerial manipulator (`model.md`, "Bodies" and "Inputs").
//!
//! [`Params`] is the immutable description of one vehicle. It is plain data: the shipped set
//! lives in `params/default.toml` (every value with its unit and source) and is also
//! available in code as [`Params::default`]. Reading files and locating errors in them is the
//! job of `uam-sim::config`; this module only checks values ([`Params::validate`]).

/// A 3x3 matrix written row by row, as in the TOML files.
pub type Mat3Rows = [[f64; 3]; 3];

/// The whole parameter set of the plant (or of a controller's nominal model).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Params {
    /// Gravitational acceleration, along -z of W (m/s^2).
    pub gravity: f64,
    /// The quadrotor body.
    pub base: BaseParams,
    /// The two-link arm.
    pub arm: ArmParams,
    /// Rotors, mixer and actuator limits.
    pub rotors: RotorParams,
    /// Joint actuator limits.
    pub joints: JointParams,
}

/// The quadrotor's rigid body.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct BaseParams {
    /// Mass (kg).
    pub mass: f64,
    /// Inertia about the centre of mass, in B (kg m^2).
    pub inertia: Mat3Rows,
}

/// One link of the arm.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct LinkParams {
    /// Mass (kg).
    pub mass: f64,
    /// Length from its joint to its far end (m).
    pub length: f64,
    /// Distance of the centre of mass from the joint, along the link (m).
    pub com: f64,
    /// Inertia about the link's centre of mass, in the link frame whose -z axis points
    /// along the link (kg m^2).
    pub inertia: Mat3Rows,
}

/// The pitch-pitch arm hanging under the vehicle.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct ArmParams {
    /// Position of joint 1 in B, `p_0^B` (m).
    pub joint_offset: [f64; 3],
    /// Link 1 (from joint 1 to joint 2).
    pub link1: LinkParams,
    /// Link 2 (from joint 2 to the end effector).
    pub link2: LinkParams,
}

/// The "+" rotor layout of `model.md`.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct RotorParams {
    /// Distance of each rotor from the centre of B, `l` (m).
    pub arm_length: f64,
    /// Yaw-moment-to-thrust ratio `c` (m).
    pub yaw_moment_ratio: f64,
    /// Lowest thrust of one rotor (N).
    pub thrust_min: f64,
    /// Highest thrust of one rotor (N).
    pub thrust_max: f64,
}

/// Joint actuators.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct JointParams {
    /// Largest magnitude of each joint torque (N m).
    pub torque_limit: [f64; 2],
}

/// A value that breaks a rule: found by `validate()` of the parameters, the controller
/// settings and the scenarios. `field` is the dotted path within its file.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldError {
    /// Dotted path of the field, e.g. `arm.link1.mass` or `base.inertia[1][2]`.
    pub field: String,
    /// The offending value, printed.
    pub value: String,
    /// The rule it breaks.
    pub rule: String,
}

impl std::fmt::Display for FieldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} = {}: {}", self.field, self.value, self.rule)
    }
}

/// Inertia of a slender rod about its centre of mass, in a frame whose z axis is the rod's
/// (kg m^2). **Choice** (`model.md`): `diag(m l^2/12, m l^2/12, 1e-6)`.
pub fn slender_rod_inertia(mass: f64, length: f64) -> Mat3Rows {
    let i = mass * length * length / 12.0;
    [[i, 0.0, 0.0], [0.0, i, 0.0], [0.0, 0.0, 1e-6]]
}

impl Default for Params {
    /// The default set of `model.md` (same values as `params/default.toml`).
    fn default() -> Self {
        Params {
            gravity: 9.81,
            base: BaseParams {
                mass: 2.0,
                inertia: [[0.0124, 0.0, 0.0], [0.0, 0.0124, 0.0], [0.0, 0.0, 0.0248]],
            },
            arm: ArmParams {
                joint_offset: [0.0, 0.0, -0.10],
                link1: LinkParams {
                    mass: 0.05,
                    length: 0.15,
                    com: 0.075,
                    // slender_rod_inertia(0.05, 0.15), written as in params/default.toml
                    inertia: [[9.375e-5, 0.0, 0.0], [0.0, 9.375e-5, 0.0], [0.0, 0.0, 1e-6]],
                },
                link2: LinkParams {
                    mass: 0.05,
                    length: 0.05,
                    com: 0.025,
                    // slender_rod_inertia(0.05, 0.05), written as in params/default.toml
                    inertia: [
                        [1.0416666666666667e-5, 0.0, 0.0],
                        [0.0, 1.0416666666666667e-5, 0.0],
                        [0.0, 0.0, 1e-6],
                    ],
                },
            },
            rotors: RotorParams {
                arm_length: 0.21,
                yaw_moment_ratio: 0.016,
                thrust_min: 0.0,
                thrust_max: 10.0,
            },
            joints: JointParams {
                torque_limit: [1.0, 1.0],
            },
        }
    }
}

fn fmt_mat(m: &Mat3Rows) -> String {
    format!("{m:?}")
}

/// Checks an inertia matrix: finite, symmetric, positive definite, triangle inequality of
/// the principal moments. `allow_zero` admits the all-zero matrix (a massless test body).
fn check_inertia(field: &str, m: &Mat3Rows, allow_zero: bool, out: &mut Vec<FieldError>) {
    let err = |rule: &str| FieldError {
        field: field.to_string(),
        value: fmt_mat(m),
        rule: rule.to_string(),
    };
    if m.iter().flatten().any(|v| !v.is_finite()) {
        out.push(err("every entry must be a finite number"));
        return;
    }
    if allow_zero && m.iter().flatten().all(|v| *v == 0.0) {
        return;
    }
    let scale = m.iter().flatten().fold(0.0_f64, |a, v| a.max(v.abs()));
    for i in 0..3 {
        for j in (i + 1)..3 {
            if (m[i][j] - m[j][i]).abs() > 1e-12 * scale.max(1e-300) {
                out.push(err("must be symmetric"));
                return;
            }
        }
    }
    if scale == 0.0 {
        out.push(err("must be positive definite"));
        return;
    }
    // Scaled to entries in [-1, 1]: the eigenvalue iteration then neither overflows nor
    // underflows, whatever the magnitude written (the signs and ratios checked below do not
    // depend on the scale).
    let mat = nalgebra::Matrix3::from_fn(|i, j| m[i][j] / scale);
    let eig = mat.symmetric_eigenvalues();
    if eig.iter().any(|l| *l <= 0.0) {
        out.push(err("must be positive definite"));
        return;
    }
    let (a, b, c) = (eig[0], eig[1], eig[2]);
    let tol = 1e-12 * (a + b + c);
    if a + b < c - tol || a + c < b - tol || b + c < a - tol {
        out.push(err(
            "principal moments must satisfy the triangle inequality (each at most the sum of the other two)",
        ));
    }
}

fn positive(field: &str, v: f64, out: &mut Vec<FieldError>) {
    if !(v.is_finite() && v > 0.0) {
        out.push(FieldError {
            field: field.into(),
            value: format!("{v}"),
            rule: "must be a finite number > 0".into(),
        });
    }
}

impl Params {
    /// Every rule the values must obey, all errors at once (empty when valid).
    pub fn validate(&self) -> Vec<FieldError> {
        let mut out = Vec::new();
        if !(self.gravity.is_finite() && self.gravity >= 0.0) {
            out.push(FieldError {
                field: "gravity".into(),
                value: format!("{}", self.gravity),
                rule: "must be a finite number >= 0".into(),
            });
        }
        positive("base.mass", self.base.mass, &mut out);
        check_inertia("base.inertia", &self.base.inertia, false, &mut out);
        for (i, v) in self.arm.joint_offset.iter().enumerate() {
            if !v.is_finite() {
                out.push(FieldError {
                    field: format!("arm.joint_offset[{i}]"),
                    value: format!("{v}"),
                    rule: "must be a finite number".into(),
                });
            }
        }
        for (name, link) in [("link1", &self.arm.link1), ("link2", &self.arm.link2)] {
            positive(&format!("arm.{name}.mass"), link.mass, &mut out);
            positive(&format!("arm.{name}.length"), link.length, &mut out);
            if !(link.com.is_finite() && link.com >= 0.0 && link.com <= link.length) {
                out.push(FieldError {
                    field: format!("arm.{name}.com"),
                    value: format!("{}", link.com),
                    rule: format!("must lie on the link, in [0, length = {}]", link.length),
                });
            }
            check_inertia(
                &format!("arm.{name}.inertia"),
                &link.inertia,
                false,
                &mut out,
            );
        }
        positive("rotors.arm_length", self.rotors.arm_length, &mut out);
        positive(
            "rotors.yaw_moment_ratio",
            self.rotors.yaw_moment_ratio,
            &mut out,
        );
        if !(self.rotors.thrust_min.is_finite() && self.rotors.thrust_min >= 0.0) {
            out.push(FieldError {
                field: "rotors.thrust_min".into(),
                value: format!("{}", self.rotors.thrust_min),
                rule: "must be a finite number >= 0".into(),
            });
        }
        if !(self.rotors.thrust_max.is_finite() && self.rotors.thrust_max > self.rotors.thrust_min)
        {
            out.push(FieldError {
                field: "rotors.thrust_max".into(),
                value: format!("{}", self.rotors.thrust_max),
                rule: format!(
                    "must be a finite number > thrust_min = {}",
                    self.rotors.thrust_min
                ),
            });
        }
        for (i, v) in self.joints.torque_limit.iter().enumerate() {
            positive(&format!("joints.torque_limit[{i}]"), *v, &mut out);
        }
        out
    }

    /// Total mass of the vehicle and arm, without payload (kg).
    pub fn total_mass(&self) -> f64 {
        self.base.mass + self.arm.link1.mass + self.arm.link2.mass
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_links_are_slender_rods() {
        let p = Params::default();
        for l in [&p.arm.link1, &p.arm.link2] {
            let rod = slender_rod_inertia(l.mass, l.length);
            for i in 0..3 {
                for j in 0..3 {
                    assert!((l.inertia[i][j] - rod[i][j]).abs() <= 1e-15 * rod[0][0]);
                }
            }
        }
    }

    #[test]
    fn default_is_valid() {
        assert!(Params::default().validate().is_empty());
    }

    #[test]
    fn bad_values_are_named() {
        let mut p = Params::default();
        p.arm.link1.mass = -1.0;
        p.base.inertia[0][1] = 0.001;
        p.arm.link2.inertia = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 3.0]];
        let errs = p.validate();
        let fields: Vec<_> = errs.iter().map(|e| e.field.as_str()).collect();
        assert_eq!(
            fields,
            ["base.inertia", "arm.link1.mass", "arm.link2.inertia"],
            "{errs:?}"
        );
        assert!(errs[0].rule.contains("symmetric"));
        assert!(errs[2].rule.contains("triangle"));
    }
}
