//! Reading a URDF file into a tree of rigid bodies: the links of a robot file's `urdf`.
//!
//! The XML is parsed by the `urdf-rs` crate; this module checks what it read and reduces it
//! to the bodies that move:
//!
//! - **Joints.** `revolute`, `continuous` and `prismatic` joints each move one body;
//!   `fixed` joints are merged: the child link becomes part of its parent's body, its frame
//!   composed with the joint's origin, its mass and inertia added to the body's (below).
//!   `floating`, `planar` and `spherical` joints are refused, naming the joint.
//! - **Order.** Depth-first from the root link, the joints of a link in file order: body 0
//!   is the root's (the base), body `k + 1` is moved by joint `k`. Every joint keeps its URDF
//!   name.
//! - **Frames.** A joint's frame is its child link's frame; its `<origin>` places it in the
//!   parent body's frame (`xyz`, then `rpy` as `Rz(yaw) Ry(pitch) Rx(roll)`); its `<axis>`
//!   is in the joint frame (normalized here). Every link keeps its frame within its body
//!   ([`UrdfTree::frames`]), so that a merged link (a gripper) can still be the end
//!   effector.
//! - **Inertias.** `<inertial>`: mass, the centre of mass at `origin.xyz` and the inertia
//!   tensor about it in the frame rotated by `origin.rpy`, rotated into the link frame
//!   (`R I R^T`). A merged link's inertia is rotated into its body's frame and combined about
//!   the combined centre of mass by the parallel-axis theorem:
//!   `I = sum_i (I_i + m_i (|d_i|^2 E - d_i d_i^T))`, `d_i = c_i - c`.
//! - **Limits.** `<limit effort>` is the joint's actuator limit (N m, or N for a prismatic
//!   joint); `<dynamics damping>` the viscous damping (N m s/rad, N s/m); `<limit lower
//!   upper>` the joint range (a continuous joint has none). `friction`, `velocity`,
//!   `<mimic>`, `<safety_controller>` and `<calibration>` are not used.
//! - **Geometry** is for the view only: the `box`, `cylinder` and `sphere` visuals are kept
//!   with their origins in their body's frame ([`UrdfVisual`]); meshes are not read.
//!
//! **Choice:** a link without `<inertial>` (mass 0, zero inertia) is a massless frame: it
//! is allowed where a fixed joint merges it into a body that has mass (an end-effector
//! marker), not as a body of its own. A link with mass must have a positive definite inertia.

use crate::source::{ConfigError, Problem};
use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use std::path::Path;

/// Mass properties of a rigid body, in its frame.
#[derive(Debug, Clone, PartialEq)]
pub struct MassProps {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass (m).
    pub com: Vector3<f64>,
    /// Inertia about the centre of mass (kg m^2).
    pub inertia: Matrix3<f64>,
}

impl MassProps {
    /// No mass.
    pub fn zero() -> MassProps {
        MassProps {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }

    /// Whether it carries nothing (a massless frame).
    pub fn is_zero(&self) -> bool {
        self.mass == 0.0 && self.inertia.iter().all(|v| *v == 0.0)
    }

    /// These properties seen from a frame in which their own frame sits at `pose`.
    pub fn transformed(&self, pose: &Isometry3<f64>) -> MassProps {
        let r = pose.rotation.to_rotation_matrix();
        MassProps {
            mass: self.mass,
            com: (pose * nalgebra::Point3::from(self.com)).coords,
            inertia: r.matrix() * self.inertia * r.matrix().transpose(),
        }
    }

    /// The two bodies as one: masses added, inertias combined about the common centre of
    /// mass (parallel-axis theorem). A massless side leaves the other as it is (exactly).
    pub fn combined(&self, other: &MassProps) -> MassProps {
        if other.is_zero() {
            return self.clone();
        }
        if self.is_zero() {
            return other.clone();
        }
        let mass = self.mass + other.mass;
        let com = (self.com * self.mass + other.com * other.mass) / mass;
        let shift = |p: &MassProps| {
            let d = p.com - com;
            (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * p.mass
        };
        MassProps {
            mass,
            com,
            inertia: self.inertia + shift(self) + other.inertia + shift(other),
        }
    }
}

/// The kinds of joint that move a body.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UrdfJointKind {
    /// Rotation about the axis, within `[lower, upper]`.
    Revolute,
    /// Rotation about the axis, unlimited.
    Continuous,
    /// Translation along the axis, within `[lower, upper]`.
    Prismatic,
}

/// A joint that moves a body.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfJoint {
    /// Its URDF name.
    pub name: String,
    /// Its kind.
    pub kind: UrdfJointKind,
    /// The body it hangs from (an index into [`UrdfTree::bodies`], lower than `child`).
    pub parent: usize,
    /// The body it moves.
    pub child: usize,
    /// The joint frame at `q = 0`, in the parent body's frame.
    pub origin: Isometry3<f64>,
    /// Unit axis, in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// Actuator limit (N m, N); infinite when the file gives none (or 0: the value URDF
    /// readers give a missing `<limit>`).
    pub effort: f64,
    /// Viscous damping (N m s/rad, N s/m).
    pub damping: f64,
    /// Lower limit of the range (rad, m); `-inf` for a continuous joint.
    pub lower: f64,
    /// Upper limit of the range (rad, m); `+inf` for a continuous joint.
    pub upper: f64,
}

/// A visual shape of the view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum UrdfShape {
    /// A box of the given edge lengths (m), centred on its origin.
    Box {
        /// Edge lengths along x, y, z (m).
        size: [f64; 3],
    },
    /// A cylinder along z of its origin, centred on it.
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Length (m).
        length: f64,
    },
    /// A sphere centred on its origin.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
}

/// A visual shape and where it sits in its body's frame.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfVisual {
    /// The shape's frame, in the body's frame.
    pub origin: Isometry3<f64>,
    /// The shape.
    pub shape: UrdfShape,
}

/// A rigid body: a link moved by a joint (or the root) with the links fixed to it.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfBody {
    /// The name of its first link (the joint's child, or the root).
    pub link: String,
    /// Its mass properties, in its frame (that link's frame).
    pub mass: MassProps,
    /// Its visual shapes.
    pub visuals: Vec<UrdfVisual>,
}

/// Where a URDF link sits: its body and its frame in the body's frame.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfFrame {
    /// The link's name.
    pub link: String,
    /// Its body (an index into [`UrdfTree::bodies`]).
    pub body: usize,
    /// Its frame in the body's frame (the identity for the body's first link).
    pub pose: Isometry3<f64>,
}

/// A URDF file reduced to its moving bodies; see the module's documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfTree {
    /// The `<robot name>`.
    pub name: String,
    /// The bodies: 0 is the root's, `k + 1` the one moved by joint `k`.
    pub bodies: Vec<UrdfBody>,
    /// The moving joints, depth-first from the root.
    pub joints: Vec<UrdfJoint>,
    /// Every link, in depth-first order from the root.
    pub frames: Vec<UrdfFrame>,
}

impl UrdfTree {
    /// The names of the links, in depth-first order.
    pub fn link_names(&self) -> Vec<&str> {
        self.frames.iter().map(|f| f.link.as_str()).collect()
    }

    /// The frame of a link, if there is one of that name.
    pub fn frame(&self, link: &str) -> Option<&UrdfFrame> {
        self.frames.iter().find(|f| f.link == link)
    }

    /// The root link's name.
    pub fn root(&self) -> &str {
        &self.bodies[0].link
    }

    /// Takes `link`'s frame as the base body's frame: everything of body 0 (its mass, its
    /// visuals, the frames of its links and the origins of the joints that hang from it) is
    /// re-expressed in it. `link` must be the root or fixed to it (a base below a moving
    /// joint would turn the tree around, which is not supported); otherwise the error says
    /// why.
    pub fn rebase(&mut self, link: &str) -> Result<(), String> {
        let Some(frame) = self.frame(link) else {
            return Err(format!(
                "no link `{link}` in the URDF (its links: {})",
                self.link_names().join(", ")
            ));
        };
        if frame.body != 0 {
            return Err(format!(
                "link `{link}` moves with joint `{}`: the base must be the URDF's root link \
                 `{}` or a link fixed to it",
                self.joints[frame.body - 1].name,
                self.root()
            ));
        }
        if frame.pose == Isometry3::identity() {
            return Ok(());
        }
        let inv = frame.pose.inverse();
        let b = &mut self.bodies[0];
        b.mass = b.mass.transformed(&inv);
        for v in &mut b.visuals {
            v.origin = inv * v.origin;
        }
        b.link = link.to_string();
        for f in self.frames.iter_mut().filter(|f| f.body == 0) {
            f.pose = inv * f.pose;
        }
        for j in self.joints.iter_mut().filter(|j| j.parent == 0) {
            j.origin = inv * j.origin;
        }
        Ok(())
    }
}

/// The pose of a URDF `<origin>`: translation `xyz`, rotation `Rz(y) Ry(p) Rx(r)`.
pub fn pose(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

/// Where a problem of the URDF text is: an element of a kind and name.
#[derive(Debug, Clone, Copy)]
enum Elem<'a> {
    Link(&'a str),
    Joint(&'a str),
    Robot,
}

/// Line and column (1-based) of the opening `<tag` whose `name` attribute is `name`, or of
/// the first `<robot`; `(0, 0)` if not found.
fn locate(text: &str, elem: Elem<'_>) -> (usize, usize) {
    let (tag, name) = match elem {
        Elem::Link(n) => ("<link", Some(n)),
        Elem::Joint(n) => ("<joint", Some(n)),
        Elem::Robot => ("<robot", None),
    };
    let mut from = 0;
    while let Some(i) = text[from..].find(tag) {
        let at = from + i;
        from = at + tag.len();
        let rest = &text[from..];
        if !rest.starts_with(|c: char| c.is_whitespace() || c == '>' || c == '/') {
            continue;
        }
        let head = &rest[..rest.find('>').unwrap_or(rest.len())];
        let found = name.is_none_or(|n| {
            head.contains(&format!("name=\"{n}\"")) || head.contains(&format!("name='{n}'"))
        });
        if found {
            return crate::source::line_col(text, at);
        }
    }
    (0, 0)
}

/// Line and column (1-based) of the `<link>` element named `name` in a URDF text; `(0, 0)`
/// if not found.
pub fn locate_link(text: &str, name: &str) -> (usize, usize) {
    locate(text, Elem::Link(name))
}

/// Line and column (1-based) of the `<joint>` element named `name` in a URDF text; `(0, 0)`
/// if not found.
pub fn locate_joint(text: &str, name: &str) -> (usize, usize) {
    locate(text, Elem::Joint(name))
}

/// Problems found in a URDF, each at its element.
struct Problems<'a> {
    text: &'a str,
    list: Vec<Problem>,
}

impl<'a> Problems<'a> {
    fn push(&mut self, elem: Elem<'_>, message: String) {
        let (line, column) = locate(self.text, elem);
        let what = match elem {
            Elem::Link(n) => format!("link `{n}`: "),
            Elem::Joint(n) => format!("joint `{n}`: "),
            Elem::Robot => String::new(),
        };
        self.list.push(Problem {
            line,
            column,
            field: String::new(),
            message: format!("{what}{message}"),
        });
    }
}

fn finite3(v: &[f64; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Whether a symmetric 3x3 matrix is positive definite (its leading minors are positive).
fn positive_definite(m: &Matrix3<f64>) -> bool {
    let d1 = m[(0, 0)];
    let d2 = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
    let d3 = m.determinant();
    d1 > 0.0 && d2 > 0.0 && d3 > 0.0
}

/// The mass properties of one link, in the link's frame; `Err` with the broken rule.
fn link_mass(link: &urdf_rs::Link) -> Result<MassProps, String> {
    let i = &link.inertial;
    let t = &i.inertia;
    let m = i.mass.value;
    let entries = [t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz];
    if !finite3(&i.origin.xyz) || !finite3(&i.origin.rpy) {
        return Err("the inertial origin must be finite numbers".into());
    }
    if !m.is_finite() || !entries.iter().all(|v| v.is_finite()) {
        return Err("mass and inertia must be finite numbers".into());
    }
    let inertia = Matrix3::new(
        t.ixx, t.ixy, t.ixz, //
        t.ixy, t.iyy, t.iyz, //
        t.ixz, t.iyz, t.izz,
    );
    if m == 0.0 && entries.iter().all(|v| *v == 0.0) {
        return Ok(MassProps::zero());
    }
    if m <= 0.0 {
        return Err(format!("mass {m} must be > 0 (kg)"));
    }
    if !positive_definite(&inertia) {
        return Err(format!(
            "inertia (ixx {}, ixy {}, ixz {}, iyy {}, iyz {}, izz {}) must be positive \
             definite (kg m^2)",
            t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz
        ));
    }
    let own = MassProps {
        mass: m,
        com: Vector3::zeros(),
        inertia,
    };
    Ok(own.transformed(&pose(*i.origin.xyz, *i.origin.rpy)))
}

/// The shapes of the view among a link's visuals, in the link's frame.
fn link_visuals(link: &urdf_rs::Link) -> Vec<UrdfVisual> {
    let ok = |v: &[f64]| v.iter().all(|x| x.is_finite() && *x > 0.0);
    link.visual
        .iter()
        .filter(|v| finite3(&v.origin.xyz) && finite3(&v.origin.rpy))
        .filter_map(|v| {
            let shape = match &v.geometry {
                urdf_rs::Geometry::Box { size } if ok(&size[..]) => UrdfShape::Box { size: **size },
                urdf_rs::Geometry::Cylinder { radius, length } if ok(&[*radius, *length]) => {
                    UrdfShape::Cylinder {
                        radius: *radius,
                        length: *length,
                    }
                }
                urdf_rs::Geometry::Sphere { radius } if ok(&[*radius]) => {
                    UrdfShape::Sphere { radius: *radius }
                }
                _ => return None,
            };
            Some(UrdfVisual {
                origin: pose(*v.origin.xyz, *v.origin.rpy),
                shape,
            })
        })
        .collect()
}

/// The moving-joint data of `j`; `Err` with the broken rule.
fn moving_joint(j: &urdf_rs::Joint) -> Result<(UrdfJointKind, Unit<Vector3<f64>>), String> {
    let kind = match j.joint_type {
        urdf_rs::JointType::Revolute => UrdfJointKind::Revolute,
        urdf_rs::JointType::Continuous => UrdfJointKind::Continuous,
        urdf_rs::JointType::Prismatic => UrdfJointKind::Prismatic,
        ref other => {
            return Err(format!(
                "joint type `{}` is not supported (revolute, continuous, prismatic and fixed \
                 joints are)",
                format!("{other:?}").to_lowercase()
            ))
        }
    };
    let a = Vector3::from(*j.axis.xyz);
    if !a.iter().all(|v| v.is_finite()) || a.norm() < 1e-12 {
        return Err(format!(
            "axis ({} {} {}) must be finite and not zero",
            a.x, a.y, a.z
        ));
    }
    let l = &j.limit;
    if kind != UrdfJointKind::Continuous && (l.lower.is_nan() || l.upper.is_nan()) {
        return Err("limit lower and upper must be numbers".into());
    }
    if kind != UrdfJointKind::Continuous && l.lower > l.upper {
        return Err(format!(
            "limit lower {} is above upper {}",
            l.lower, l.upper
        ));
    }
    if !(l.effort >= 0.0) {
        return Err(format!("limit effort {} must be >= 0", l.effort));
    }
    let damping = j.dynamics.as_ref().map_or(0.0, |d| d.damping);
    if !(damping.is_finite() && damping >= 0.0) {
        return Err(format!(
            "dynamics damping {damping} must be a finite number >= 0"
        ));
    }
    Ok((kind, Unit::new_normalize(a)))
}

/// The tree's structure: for each link, the joints that hang from it (indices into
/// `robot.joints`, file order), and the root link. Records every problem found.
fn structure(robot: &urdf_rs::Robot, p: &mut Problems<'_>) -> Option<(Vec<Vec<usize>>, usize)> {
    let n = robot.links.len();
    let index = |name: &str| robot.links.iter().position(|l| l.name == name);
    let before = p.list.len();
    for (i, l) in robot.links.iter().enumerate() {
        if robot.links[..i].iter().any(|o| o.name == l.name) {
            p.push(Elem::Link(&l.name), "a second link of this name".into());
        }
    }
    let mut children = vec![Vec::new(); n];
    let mut parent_of: Vec<Option<usize>> = vec![None; n];
    for (k, j) in robot.joints.iter().enumerate() {
        if robot.joints[..k].iter().any(|o| o.name == j.name) {
            p.push(Elem::Joint(&j.name), "a second joint of this name".into());
        }
        let (Some(a), Some(b)) = (index(&j.parent.link), index(&j.child.link)) else {
            let missing = if index(&j.parent.link).is_none() {
                &j.parent.link
            } else {
                &j.child.link
            };
            p.push(
                Elem::Joint(&j.name),
                format!("no link `{missing}` in the file"),
            );
            continue;
        };
        if parent_of[b].is_some() {
            p.push(
                Elem::Joint(&j.name),
                format!("link `{}` is the child of a second joint", j.child.link),
            );
            continue;
        }
        parent_of[b] = Some(k);
        children[a].push(k);
    }
    if p.list.len() > before {
        return None;
    }
    let roots: Vec<usize> = (0..n).filter(|i| parent_of[*i].is_none()).collect();
    if roots.len() != 1 {
        let names: Vec<&str> = roots
            .iter()
            .map(|i| robot.links[*i].name.as_str())
            .collect();
        p.push(
            Elem::Robot,
            if names.is_empty() {
                "the joints form a loop: no root link".into()
            } else {
                format!(
                    "the links must form one tree, with one root; roots: {}",
                    names.join(", ")
                )
            },
        );
        return None;
    }
    Some((children, roots[0]))
}

/// State of the depth-first walk.
struct Walk<'r> {
    robot: &'r urdf_rs::Robot,
    children: Vec<Vec<usize>>,
    tree: UrdfTree,
    /// Each body's mass properties, as they accumulate.
    mass: Vec<MassProps>,
}

impl Walk<'_> {
    /// Visits link `l`, which sits at `at` in body `body`.
    fn visit(&mut self, l: usize, body: usize, at: Isometry3<f64>, p: &mut Problems<'_>) {
        let link = &self.robot.links[l];
        match link_mass(link) {
            Ok(m) => {
                let m = m.transformed(&at);
                self.mass[body] = self.mass[body].combined(&m);
            }
            Err(e) => p.push(Elem::Link(&link.name), e),
        }
        for mut v in link_visuals(link) {
            v.origin = at * v.origin;
            self.tree.bodies[body].visuals.push(v);
        }
        self.tree.frames.push(UrdfFrame {
            link: link.name.clone(),
            body,
            pose: at,
        });
        for k in self.children[l].clone() {
            let j = &self.robot.joints[k];
            let c = self
                .robot
                .links
                .iter()
                .position(|x| x.name == j.child.link)
                .unwrap_or(0);
            if !finite3(&j.origin.xyz) || !finite3(&j.origin.rpy) {
                p.push(Elem::Joint(&j.name), "origin must be finite numbers".into());
                continue;
            }
            let origin = at * pose(*j.origin.xyz, *j.origin.rpy);
            if j.joint_type == urdf_rs::JointType::Fixed {
                self.visit(c, body, origin, p);
                continue;
            }
            let (kind, axis) = match moving_joint(j) {
                Ok(x) => x,
                Err(e) => {
                    // Reported; the links below are still checked (as a body of their own).
                    p.push(Elem::Joint(&j.name), e);
                    (UrdfJointKind::Continuous, Vector3::z_axis())
                }
            };
            let l = &j.limit;
            let child = self.tree.bodies.len();
            self.tree.bodies.push(UrdfBody {
                link: j.child.link.clone(),
                mass: MassProps::zero(),
                visuals: Vec::new(),
            });
            self.mass.push(MassProps::zero());
            let continuous = kind == UrdfJointKind::Continuous;
            self.tree.joints.push(UrdfJoint {
                name: j.name.clone(),
                kind,
                parent: body,
                child,
                origin,
                axis,
                effort: if l.effort > 0.0 {
                    l.effort
                } else {
                    f64::INFINITY
                },
                damping: j.dynamics.as_ref().map_or(0.0, |d| d.damping),
                lower: if continuous {
                    f64::NEG_INFINITY
                } else {
                    l.lower
                },
                upper: if continuous { f64::INFINITY } else { l.upper },
            });
            self.visit(c, child, Isometry3::identity(), p);
        }
    }
}

/// Most links a URDF may have (the walk over the tree recurses once per link).
pub const MAX_LINKS: usize = 1000;

/// Deepest nesting of XML elements read (a URDF nests about five deep).
const MAX_NESTING: usize = 64;

/// An upper bound on the nesting depth of the XML elements of `text`: each `<name` opens
/// one, each `</` or `/>` closes one (`<?`, `<!` are skipped).
fn nesting_depth(text: &str) -> usize {
    let b = text.as_bytes();
    let (mut depth, mut deepest) = (0usize, 0usize);
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'<' {
            match b.get(i + 1) {
                Some(b'/') => depth = depth.saturating_sub(1),
                Some(b'?') | Some(b'!') => {}
                _ => {
                    depth += 1;
                    deepest = deepest.max(depth);
                    let end = text[i..].find('>').map_or(b.len(), |k| i + k);
                    if end > 0 && end < b.len() && b[end - 1] == b'/' {
                        depth -= 1;
                    }
                    i = end.max(i + 1);
                    continue;
                }
            }
        }
        i += 1;
    }
    deepest
}

/// The position of a message of the XML parser (`Line: N, Column: M`), if it gives one.
fn xml_position(message: &str) -> (usize, usize) {
    let num = |key: &str| {
        let at = message.find(key)? + key.len();
        let digits: String = message[at..]
            .chars()
            .skip_while(|c| c.is_whitespace())
            .take_while(|c| c.is_ascii_digit())
            .collect();
        digits.parse().ok()
    };
    match (num("Line:"), num("Column:")) {
        (Some(l), Some(c)) => (l, c),
        _ => (0, 0),
    }
}

/// Parses the text of a URDF file into its tree of moving bodies (see the module's
/// documentation). `file` names the file in the errors, which give the line and column of
/// the element at fault where the text has it.
pub fn parse_urdf(file: &Path, text: &str) -> Result<UrdfTree, ConfigError> {
    let fail = |list: Vec<Problem>| ConfigError {
        file: file.to_path_buf(),
        problems: list,
    };
    let robot = read_robot(text).map_err(|problem| fail(vec![problem]))?;
    let mut p = Problems {
        text,
        list: Vec::new(),
    };
    if robot.links.is_empty() {
        p.push(Elem::Robot, "the file has no <link>".into());
        return Err(fail(p.list));
    }
    if robot.links.len() > MAX_LINKS {
        p.push(
            Elem::Robot,
            format!("{} links: at most {MAX_LINKS} are read", robot.links.len()),
        );
        return Err(fail(p.list));
    }
    let Some((children, root)) = structure(&robot, &mut p) else {
        return Err(fail(p.list));
    };
    let tree = walk_tree(&robot, children, root, &mut p);
    if p.list.is_empty() {
        Ok(tree)
    } else {
        p.list.sort_by_key(|q| (q.line, q.column));
        Err(fail(p.list))
    }
}

/// The URDF's XML read by `urdf-rs`, or the one problem that stops it: elements nested too
/// deep (the parser and the walk recurse: their depth is bounded before they start), or the
/// parser's own error at its line and column.
fn read_robot(text: &str) -> Result<urdf_rs::Robot, Problem> {
    if nesting_depth(text) > MAX_NESTING {
        return Err(Problem {
            line: 0,
            column: 0,
            field: String::new(),
            message: format!("elements nested more than {MAX_NESTING} deep: not a URDF"),
        });
    }
    urdf_rs::read_from_string(text).map_err(|e| {
        let msg = e.to_string();
        let (line, column) = xml_position(&msg);
        Problem {
            line,
            column,
            field: String::new(),
            message: format!("does not parse as URDF: {msg}"),
        }
    })
}

/// Walks the links from `root`, merging fixed joints, and gives the tree with each body's
/// combined mass properties; a body without mass (no `<inertial>`, nor a link fixed to it
/// that has one) is a problem in `p`.
fn walk_tree(
    robot: &urdf_rs::Robot,
    children: Vec<Vec<usize>>,
    root: usize,
    p: &mut Problems<'_>,
) -> UrdfTree {
    let mut walk = Walk {
        robot,
        children,
        tree: UrdfTree {
            name: robot.name.clone(),
            bodies: vec![UrdfBody {
                link: robot.links[root].name.clone(),
                mass: MassProps::zero(),
                visuals: Vec::new(),
            }],
            joints: Vec::new(),
            frames: Vec::new(),
        },
        mass: vec![MassProps::zero()],
    };
    walk.visit(root, 0, Isometry3::identity(), p);
    let Walk { mut tree, mass, .. } = walk;
    if p.list.is_empty() {
        for (b, m) in mass.into_iter().enumerate() {
            if !(m.mass > 0.0) || !positive_definite(&m.inertia) {
                let link = tree.bodies[b].link.clone();
                p.push(
                    Elem::Link(&link),
                    "has no mass (no <inertial>, nor a link fixed to it that has one): a body \
                     needs a mass > 0 and a positive definite inertia"
                        .into(),
                );
            }
            tree.bodies[b].mass = m;
        }
    }
    tree
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parallel_axis_of_two_point_like_bodies() {
        let a = MassProps {
            mass: 1.0,
            com: Vector3::new(1.0, 0.0, 0.0),
            inertia: Matrix3::identity() * 0.1,
        };
        let b = MassProps {
            mass: 3.0,
            com: Vector3::new(-1.0, 0.0, 0.0),
            inertia: Matrix3::identity() * 0.2,
        };
        let c = a.combined(&b);
        assert_eq!(c.mass, 4.0);
        assert!((c.com - Vector3::new(-0.5, 0.0, 0.0)).norm() < 1e-15);
        // About the common com: distances 1.5 and 0.5, so 1 * 2.25 + 3 * 0.25 = 3 in yy, zz.
        let want = Matrix3::from_diagonal(&Vector3::new(0.3, 3.3, 3.3));
        assert!((c.inertia - want).amax() < 1e-14, "{}", c.inertia);
        assert_eq!(a.combined(&MassProps::zero()), a);
    }

    #[test]
    fn deep_nesting_and_huge_trees_are_refused_without_a_stack_overflow() {
        assert_eq!(
            nesting_depth("<robot><link name=\"a\"/><link><x/></link></robot>"),
            3
        );
        let deep = "<a>".repeat(100_000);
        let e = parse_urdf(Path::new("d.urdf"), &deep).unwrap_err();
        assert!(e.to_string().contains("nested more than"), "{e}");
        // A chain of 5000 fixed links.
        let mut t = String::from("<robot name=\"r\"><link name=\"l0\"/>");
        for k in 1..5000 {
            t += &format!(
                "<link name=\"l{k}\"/><joint name=\"j{k}\" type=\"fixed\"><parent link=\"l{}\"/>\
                 <child link=\"l{k}\"/></joint>",
                k - 1
            );
        }
        t += "</robot>";
        let e = parse_urdf(Path::new("c.urdf"), &t).unwrap_err();
        assert!(e.to_string().contains("at most 1000"), "{e}");
    }

    #[test]
    fn xml_errors_give_their_position() {
        assert_eq!(
            xml_position("Parse error; Line: 3, Column: 17, Reason: x"),
            (3, 17)
        );
        assert_eq!(xml_position("missing field `name`"), (0, 0));
    }

    #[test]
    fn elements_are_located_by_name() {
        let t = "<robot name=\"r\">\n  <link name=\"a\"/>\n  <link name='b'>\n</robot>";
        assert_eq!(locate(t, Elem::Link("b")), (3, 3));
        assert_eq!(locate(t, Elem::Link("a")), (2, 3));
        assert_eq!(locate(t, Elem::Robot), (1, 1));
        assert_eq!(locate(t, Elem::Joint("a")), (0, 0));
    }
}
