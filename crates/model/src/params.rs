//! Physical parameters of the aerial manipulator (`model.md`, "Bodies" and "Inputs").
//!
//! [`Params`] is the immutable description of one vehicle. It is plain data: the shipped set
//! lives in `params/default.toml` (every value with its unit and source) and is also
//! available in code as [`Params::default`]. Reading files, locating errors in them and wording
//! the errors is the job of `uam-config`; this module only checks values
//! ([`Params::validate`]), each broken rule a typed [`InvalidParam`].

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

/// One value of [`Params`], named by its place in the set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Param {
    /// `gravity` (m/s^2).
    Gravity,
    /// `base.mass` (kg).
    BaseMass,
    /// `base.inertia` (kg m^2).
    BaseInertia,
    /// `arm.joint_offset[i]` (m).
    JointOffset(usize),
    /// `arm.link{n}.mass` of link `n` (1 or 2) (kg).
    LinkMass(usize),
    /// `arm.link{n}.length` (m).
    LinkLength(usize),
    /// `arm.link{n}.com` (m).
    LinkCom(usize),
    /// `arm.link{n}.inertia` (kg m^2).
    LinkInertia(usize),
    /// `rotors.arm_length` (m).
    RotorArmLength,
    /// `rotors.yaw_moment_ratio` (m).
    YawMomentRatio,
    /// `rotors.thrust_min` (N).
    ThrustMin,
    /// `rotors.thrust_max` (N).
    ThrustMax,
    /// `joints.torque_limit[i]` (N m).
    TorqueLimit(usize),
}

impl Param {
    /// The dotted path of the value in [`Params`] (as in the parameter files), e.g.
    /// `arm.link1.mass`.
    pub fn path(&self) -> String {
        match self {
            Param::Gravity => "gravity".into(),
            Param::BaseMass => "base.mass".into(),
            Param::BaseInertia => "base.inertia".into(),
            Param::JointOffset(i) => format!("arm.joint_offset[{i}]"),
            Param::LinkMass(n) => format!("arm.link{n}.mass"),
            Param::LinkLength(n) => format!("arm.link{n}.length"),
            Param::LinkCom(n) => format!("arm.link{n}.com"),
            Param::LinkInertia(n) => format!("arm.link{n}.inertia"),
            Param::RotorArmLength => "rotors.arm_length".into(),
            Param::YawMomentRatio => "rotors.yaw_moment_ratio".into(),
            Param::ThrustMin => "rotors.thrust_min".into(),
            Param::ThrustMax => "rotors.thrust_max".into(),
            Param::TorqueLimit(i) => format!("joints.torque_limit[{i}]"),
        }
    }

    /// The SI unit of the value (`kg`, `m`, `kg m^2`, ...).
    pub fn unit(&self) -> &'static str {
        match self {
            Param::Gravity => "m/s^2",
            Param::BaseMass | Param::LinkMass(_) => "kg",
            Param::BaseInertia | Param::LinkInertia(_) => "kg m^2",
            Param::JointOffset(_)
            | Param::LinkLength(_)
            | Param::LinkCom(_)
            | Param::RotorArmLength
            | Param::YawMomentRatio => "m",
            Param::ThrustMin | Param::ThrustMax => "N",
            Param::TorqueLimit(_) => "N m",
        }
    }
}

/// The value of a parameter that breaks a rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParamValue {
    /// A number.
    Scalar(f64),
    /// An inertia matrix, row by row (kg m^2).
    Matrix(Mat3Rows),
}

impl std::fmt::Display for ParamValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ParamValue::Scalar(v) => write!(f, "{v}"),
            ParamValue::Matrix(m) => write!(f, "{m:?}"),
        }
    }
}

/// A rule of the physics that a parameter breaks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParamRule {
    /// Must be finite and > 0.
    Positive,
    /// Must be finite and >= 0.
    NonNegative,
    /// Must be finite.
    Finite,
    /// A centre of mass must lie on its link, in `[0, length]` (m).
    OnLink {
        /// The link's length (m).
        length: f64,
    },
    /// The highest thrust must be finite and above the lowest (N).
    AboveThrustMin {
        /// The lowest thrust (N).
        thrust_min: f64,
    },
    /// Every entry of an inertia matrix must be finite.
    InertiaFinite,
    /// An inertia matrix must be symmetric.
    InertiaSymmetric,
    /// An inertia matrix must be positive definite.
    InertiaPositiveDefinite,
    /// The principal moments must satisfy the triangle inequality (each at most the sum of
    /// the other two), as those of any rigid body do.
    InertiaTriangle,
}

/// A parameter that breaks a rule of the physics: which one, its value, which rule. The
/// messages for it are worded by `uam-config` (files, `file:line:column`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InvalidParam {
    /// The parameter.
    pub param: Param,
    /// Its value.
    pub value: ParamValue,
    /// The rule it breaks.
    pub rule: ParamRule,
}

/// Checks an inertia matrix: finite, symmetric, positive definite, triangle inequality of
/// the principal moments. `allow_zero` admits the all-zero matrix (a massless test body).
fn check_inertia(param: Param, m: &Mat3Rows, allow_zero: bool, out: &mut Vec<InvalidParam>) {
    let mut err = |rule: ParamRule| {
        out.push(InvalidParam {
            param,
            value: ParamValue::Matrix(*m),
            rule,
        })
    };
    if m.iter().flatten().any(|v| !v.is_finite()) {
        err(ParamRule::InertiaFinite);
        return;
    }
    if allow_zero && m.iter().flatten().all(|v| *v == 0.0) {
        return;
    }
    let scale = m.iter().flatten().fold(0.0_f64, |a, v| a.max(v.abs()));
    for i in 0..3 {
        for j in (i + 1)..3 {
            if (m[i][j] - m[j][i]).abs() > 1e-12 * scale.max(1e-300) {
                err(ParamRule::InertiaSymmetric);
                return;
            }
        }
    }
    if scale == 0.0 {
        err(ParamRule::InertiaPositiveDefinite);
        return;
    }
    // Scaled to entries in [-1, 1]: the eigenvalue iteration then neither overflows nor
    // underflows, whatever the magnitude written (the signs and ratios checked below do not
    // depend on the scale).
    let mat = nalgebra::Matrix3::from_fn(|i, j| m[i][j] / scale);
    let eig = mat.symmetric_eigenvalues();
    if eig.iter().any(|l| *l <= 0.0) {
        err(ParamRule::InertiaPositiveDefinite);
        return;
    }
    let (a, b, c) = (eig[0], eig[1], eig[2]);
    let tol = 1e-12 * (a + b + c);
    if a + b < c - tol || a + c < b - tol || b + c < a - tol {
        err(ParamRule::InertiaTriangle);
    }
}

/// Records that `param` of value `v` breaks `rule` unless `ok`.
fn check(out: &mut Vec<InvalidParam>, param: Param, v: f64, rule: ParamRule, ok: bool) {
    if !ok {
        out.push(InvalidParam {
            param,
            value: ParamValue::Scalar(v),
            rule,
        });
    }
}

fn positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

fn non_negative(v: f64) -> bool {
    v.is_finite() && v >= 0.0
}

impl Params {
    /// Every rule of the physics the values must obey, all broken ones at once (empty when
    /// valid), in the order of the set.
    pub fn validate(&self) -> Vec<InvalidParam> {
        use ParamRule::{Finite, NonNegative, Positive};
        let mut out = Vec::new();
        let o = &mut out;
        let g = self.gravity;
        check(o, Param::Gravity, g, NonNegative, non_negative(g));
        let m = self.base.mass;
        check(o, Param::BaseMass, m, Positive, positive(m));
        check_inertia(Param::BaseInertia, &self.base.inertia, false, o);
        for (i, v) in self.arm.joint_offset.iter().enumerate() {
            check(o, Param::JointOffset(i), *v, Finite, v.is_finite());
        }
        for (n, link) in [(1, &self.arm.link1), (2, &self.arm.link2)] {
            let (m, l, c) = (link.mass, link.length, link.com);
            check(o, Param::LinkMass(n), m, Positive, positive(m));
            check(o, Param::LinkLength(n), l, Positive, positive(l));
            let on_link = c.is_finite() && c >= 0.0 && c <= l;
            check(
                o,
                Param::LinkCom(n),
                c,
                ParamRule::OnLink { length: l },
                on_link,
            );
            check_inertia(Param::LinkInertia(n), &link.inertia, false, o);
        }
        let r = &self.rotors;
        let (l, c) = (r.arm_length, r.yaw_moment_ratio);
        check(o, Param::RotorArmLength, l, Positive, positive(l));
        check(o, Param::YawMomentRatio, c, Positive, positive(c));
        let (lo, hi) = (r.thrust_min, r.thrust_max);
        check(o, Param::ThrustMin, lo, NonNegative, non_negative(lo));
        let above = ParamRule::AboveThrustMin { thrust_min: lo };
        check(o, Param::ThrustMax, hi, above, hi.is_finite() && hi > lo);
        for (i, v) in self.joints.torque_limit.iter().enumerate() {
            check(o, Param::TorqueLimit(i), *v, Positive, positive(*v));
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
        let fields: Vec<_> = errs.iter().map(|e| e.param.path()).collect();
        assert_eq!(
            fields,
            ["base.inertia", "arm.link1.mass", "arm.link2.inertia"],
            "{errs:?}"
        );
        assert_eq!(errs[0].rule, ParamRule::InertiaSymmetric);
        assert_eq!(errs[1].value, ParamValue::Scalar(-1.0));
        assert_eq!(errs[1].param.unit(), "kg");
        assert_eq!(errs[2].rule, ParamRule::InertiaTriangle);
    }
}
