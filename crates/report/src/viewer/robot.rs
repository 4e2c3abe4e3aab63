//! The view of any robot (format `uam-view-2`): what is drawn of a [`RobotDescription`],
//! the frames of its states, and the points of a frame in W.
//!
//! # What is drawn
//! - **Links** as segments: from each link's origin (the origin of the joint that moves it;
//!   the base frame's origin for the base) to the origins of its child joints, and to the end
//!   effector on the end effector's link. The segments of the base (to the first joints) are
//!   drawn as the grey mount, the others in the run's colour; a ball marks every joint and
//!   the end effector.
//! - **Visuals:** the URDF's `box`, `cylinder` and `sphere` visuals, with their origins in
//!   their links' frames (meshes are not drawn).
//! - **Rotors** at their positions on the base, each a disc perpendicular to its axis, joined
//!   to the base origin by a body segment, filled with the colour of its thrust normalized
//!   by its own limits (`(u - u_min) / (u_max - u_min)`, grey when the thrust is not known),
//!   with an arrow along its axis as long as the thrust.
//!
//! # Channels of a frame
//! `base_x, base_y, base_z, base_qw, base_qx, base_qy, base_qz` (the base frame's origin in
//! W, m, and the unit quaternion of `R_WB`), the same seven `link{k}_*` for every other link
//! `k = 1 ... n` (its frame in W), `ee_x, ee_y, ee_z` (the end effector, m), `q1 ... qn`
//! (the joint coordinates, rad or m), `thrust1 ... thrustm` (N). Between frames the view interpolates every channel linearly and normalizes
//! the quaternions; consecutive quaternions of a link are kept on the same side
//! (`q . q_prev >= 0`) so that the interpolation turns the short way.
//!
//! \[P\]'s robot drawn this way ([`RobotDescription::paper`]) gives the points of the
//! format `uam-view-1` exactly: the base, the four rotors, joint 1 (the mount's end), joint
//! 2 and the end effector.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use uam_model::robot::{JointKind, RobotDescription, RobotModel};

use super::{ViewGeometry, ViewSeries};

/// A link of the view: its name and its parent link (`None` for the base).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViewLink {
    /// The link's name.
    pub name: String,
    /// Index of its parent link.
    pub parent: Option<usize>,
}

/// A joint of the view: its name and whether it slides (its coordinate in m) or turns (rad).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViewJoint {
    /// The joint's name.
    pub name: String,
    /// Whether it is prismatic.
    pub prismatic: bool,
}

/// A rotor of the view, in the base link's frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViewRotor {
    /// Position (m).
    pub position: [f64; 3],
    /// Thrust direction (unit).
    pub axis: [f64; 3],
    /// Thrust limits `[min, max]` (N): the ends of its colour scale.
    pub thrust: [f64; 2],
}

/// The shape of a visual.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
pub enum ViewShape {
    /// A box centred on its origin (edge lengths along x, y, z, m).
    Box {
        /// Edge lengths (m).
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

/// A visual shape fixed in a link's frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViewVisual {
    /// Index of the link.
    pub link: usize,
    /// The shape's origin in the link's frame (m).
    pub position: [f64; 3],
    /// The shape's rotation in the link's frame, row by row.
    pub rotation: [[f64; 3]; 3],
    /// The shape.
    pub shape: ViewShape,
}

/// What the view draws of a robot besides its frames (see the module documentation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotView {
    /// The robot's name.
    pub name: String,
    /// The links; `links[0]` is the base.
    pub links: Vec<ViewLink>,
    /// The joints, in coordinate order (joint `j` moves link `j + 1`).
    pub joints: Vec<ViewJoint>,
    /// The link of the end effector.
    pub end_effector_link: usize,
    /// The rotors, in input order.
    pub rotors: Vec<ViewRotor>,
    /// Radius of the drawn rotor discs (m).
    pub rotor_radius: f64,
    /// The visuals.
    pub visuals: Vec<ViewVisual>,
}

/// Radius of the rotor discs of a layout (m).
///
/// **Choice:** 0.45 times the smaller of the rotors' least distance from the base origin
/// and their least distance from each other divided by `sqrt 2`: \[P\]'s 0.45 `l` (its
/// neighbouring rotors are `l sqrt 2` apart), and discs that do not overlap in any layout
/// where the rotors are no closer than that; 0.1 m if that is not positive (a rotor at the
/// origin).
pub fn rotor_radius(positions: &[Vector3<f64>]) -> f64 {
    let mut d = f64::INFINITY;
    for (i, p) in positions.iter().enumerate() {
        d = d.min(p.norm());
        for q in &positions[i + 1..] {
            d = d.min((p - q).norm() / std::f64::consts::SQRT_2);
        }
    }
    let r = 0.45 * d;
    if r.is_finite() && r > 0.0 {
        r
    } else {
        0.1
    }
}

/// The URDF's box, cylinder and sphere visuals of a loaded robot file, in its links' frames
/// (body `i` of the URDF tree is link `i` of the description).
pub fn visuals(robot: &uam_config::LoadedRobot) -> Vec<ViewVisual> {
    use uam_config::urdf::UrdfShape;
    let mut visuals = Vec::new();
    for (link, body) in robot.tree.bodies.iter().enumerate() {
        for v in &body.visuals {
            let shape = match v.shape {
                UrdfShape::Box { size } => ViewShape::Box { size },
                UrdfShape::Cylinder { radius, length } => ViewShape::Cylinder { radius, length },
                UrdfShape::Sphere { radius } => ViewShape::Sphere { radius },
            };
            visuals.push(ViewVisual {
                link,
                position: v.origin.translation.vector.into(),
                rotation: rows3(v.origin.rotation.to_rotation_matrix().matrix()),
                shape,
            });
        }
    }
    visuals
}

fn rows3(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

impl RobotView {
    /// The view of a description with the given visuals (none for a description that is
    /// not read from a file).
    pub fn new(d: &RobotDescription, visuals: Vec<ViewVisual>) -> Self {
        let mut links: Vec<ViewLink> = d
            .links
            .iter()
            .map(|l| ViewLink {
                name: l.name.clone(),
                parent: None,
            })
            .collect();
        for j in &d.joints {
            if let Some(l) = links.get_mut(j.child) {
                l.parent = Some(j.parent);
            }
        }
        let positions: Vec<Vector3<f64>> = d.rotors.iter().map(|r| r.position).collect();
        Self {
            name: d.name.clone(),
            links,
            joints: d
                .joints
                .iter()
                .map(|j| ViewJoint {
                    name: j.name.clone(),
                    prismatic: j.kind == JointKind::Prismatic,
                })
                .collect(),
            end_effector_link: d.end_effector,
            rotors: d
                .rotors
                .iter()
                .map(|r| ViewRotor {
                    position: r.position.into(),
                    axis: r.axis.into_inner().into(),
                    thrust: [r.thrust_min, r.thrust_max],
                })
                .collect(),
            rotor_radius: rotor_radius(&positions),
            visuals,
        }
    }

    /// The view of a loaded robot file: its description and its URDF's visuals (body `i` of
    /// the URDF tree is link `i` of the description).
    pub fn from_loaded(robot: &uam_config::LoadedRobot) -> Self {
        Self::new(&robot.description, visuals(robot))
    }

    /// Number of channels of a frame: 7 per link, 3 for the end effector, 1 per joint and 1
    /// per rotor.
    pub fn n_channels(&self) -> usize {
        7 * self.links.len() + 3 + self.joints.len() + self.rotors.len()
    }

    /// The channels' names, in order (see the module documentation).
    pub fn channels(&self) -> Vec<String> {
        let mut c = Vec::with_capacity(self.n_channels());
        for k in 0..self.links.len() {
            let p = if k == 0 {
                "base".to_string()
            } else {
                format!("link{k}")
            };
            for s in ["x", "y", "z", "qw", "qx", "qy", "qz"] {
                c.push(format!("{p}_{s}"));
            }
        }
        c.extend(["ee_x", "ee_y", "ee_z"].map(String::from));
        c.extend((1..=self.joints.len()).map(|k| format!("q{k}")));
        c.extend((1..=self.rotors.len()).map(|k| format!("thrust{k}")));
        c
    }

    /// First channel of the end effector.
    pub fn ee_channel(&self) -> usize {
        7 * self.links.len()
    }

    /// First channel of the thrusts.
    pub fn thrust_channel(&self) -> usize {
        self.ee_channel() + 3 + self.joints.len()
    }

    /// The look of the whole view in the terms of [`ViewGeometry`]: the rotor radius and the
    /// thrust range over all rotors (the other fields are \[P\]'s and not used).
    pub fn look(&self) -> ViewGeometry {
        let lo = self
            .rotors
            .iter()
            .map(|r| r.thrust[0])
            .fold(f64::INFINITY, f64::min);
        let hi = self
            .rotors
            .iter()
            .map(|r| r.thrust[1])
            .fold(f64::NEG_INFINITY, f64::max);
        ViewGeometry {
            rotor_arm_length: 0.0,
            rotor_radius: self.rotor_radius,
            joint_offset: [0.0; 3],
            link_lengths: [0.0; 2],
            thrust_min: lo,
            thrust_max: hi,
        }
    }

    /// Whether every rotor has the same thrust limits.
    pub fn uniform_thrust_limits(&self) -> bool {
        self.rotors.windows(2).all(|w| w[0].thrust == w[1].thrust)
    }
}

/// The frame of one state `xi` (m, rad) with rotor thrusts `thrust` (N; NaN where unknown),
/// by the model's kinematics ([`RobotModel::link_poses`], [`RobotModel::end_effector_pose`]).
pub fn robot_frame(model: &RobotModel, xi: &[f64], thrust: &[f64]) -> Vec<f64> {
    let n_links = model.n_joints() + 1;
    let poses = model.link_poses(xi);
    let mut f = Vec::with_capacity(7 * n_links + 3 + thrust.len());
    for p in &poses[..n_links] {
        let t = p.translation.vector;
        let q = p.rotation.quaternion();
        f.extend_from_slice(&[t.x, t.y, t.z, q.w, q.i, q.j, q.k]);
    }
    let ee = model.end_effector_pose(xi).translation.vector;
    f.extend_from_slice(&[ee.x, ee.y, ee.z]);
    f.extend_from_slice(&xi[6..]);
    f.extend_from_slice(thrust);
    f
}

/// Turns each link's quaternion to the side of the previous frame's (`q` and `-q` are the
/// same rotation), so that interpolation between frames turns the short way.
pub fn keep_quaternions_continuous(frames: &mut [Vec<f64>], n_links: usize) {
    for k in 1..frames.len() {
        let (before, after) = frames.split_at_mut(k);
        let (prev, cur) = (&before[k - 1], &mut after[0]);
        for l in 0..n_links {
            let a = 7 * l + 3;
            let d: f64 = (0..4).map(|i| prev[a + i] * cur[a + i]).sum();
            if d < 0.0 {
                for v in &mut cur[a..a + 4] {
                    *v = -*v;
                }
            }
        }
    }
}

/// The points of a robot frame in W, as the view draws them.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotPoints {
    /// The origins of the links' frames (the base's first), m.
    pub links: Vec<[f64; 3]>,
    /// The links' rotations `R_WL` (from their normalized quaternions).
    pub rotations: Vec<Matrix3<f64>>,
    /// The end effector (m).
    pub ee: [f64; 3],
    /// The rotors' centres (m).
    pub rotors: Vec<[f64; 3]>,
    /// The rotors' axes in W (unit).
    pub axes: Vec<[f64; 3]>,
    /// The link segments `(from, to, mount)`: mount for the base's own segments.
    pub segments: Vec<([f64; 3], [f64; 3], bool)>,
}

impl RobotView {
    /// The points of frame `f` (see the module documentation).
    pub fn points(&self, f: &[f64]) -> RobotPoints {
        let nl = self.links.len();
        let mut links = Vec::with_capacity(nl);
        let mut rotations = Vec::with_capacity(nl);
        for l in 0..nl {
            let a = 7 * l;
            links.push([f[a], f[a + 1], f[a + 2]]);
            let q = Quaternion::new(f[a + 3], f[a + 4], f[a + 5], f[a + 6]);
            rotations.push(
                UnitQuaternion::from_quaternion(q)
                    .to_rotation_matrix()
                    .into_inner(),
            );
        }
        let e = self.ee_channel();
        let ee = [f[e], f[e + 1], f[e + 2]];
        let base = Vector3::from(links[0]);
        let rb = rotations[0];
        let rotors = self
            .rotors
            .iter()
            .map(|r| (base + rb * Vector3::from(r.position)).into())
            .collect();
        let axes = self
            .rotors
            .iter()
            .map(|r| (rb * Vector3::from(r.axis)).into())
            .collect();
        let mut segments = Vec::new();
        for (i, from) in links.iter().enumerate() {
            for (k, l) in self.links.iter().enumerate() {
                if l.parent == Some(i) {
                    segments.push((*from, links[k], i == 0));
                }
            }
            if self.end_effector_link == i {
                segments.push((*from, ee, i == 0));
            }
        }
        RobotPoints {
            links,
            rotations,
            ee,
            rotors,
            axes,
            segments,
        }
    }
}

impl RobotView {
    /// The pose in W of every visual of frame points `pts`: the centre of its shape (m) and
    /// its rotation `R_WV` (the link's rotation times the visual's own).
    pub fn visual_poses(&self, pts: &RobotPoints) -> Vec<(Vector3<f64>, Matrix3<f64>)> {
        self.visuals
            .iter()
            .filter_map(|v| {
                let (p, r) = (pts.links.get(v.link)?, pts.rotations.get(v.link)?);
                let rv = Matrix3::from_fn(|i, j| v.rotation[i][j]);
                Some((Vector3::from(*p) + r * Vector3::from(v.position), r * rv))
            })
            .collect()
    }
}

/// A robot's flight from its states: times (s), states `xi` (length `6 + n` each) and the
/// rotor thrusts in force at each state (N; `None` without inputs).
#[derive(Debug, Clone, PartialEq)]
pub struct RobotFlight<'a> {
    /// Name of the run (legend).
    pub name: &'a str,
    /// Times (s), increasing.
    pub t: &'a [f64],
    /// The states.
    pub xi: &'a [Vec<f64>],
    /// The thrusts at each state (N).
    pub thrust: Option<&'a [Vec<f64>]>,
}

impl ViewSeries {
    /// The frames of a robot's flight at every `every`-th state (and the last).
    pub fn from_robot(model: &RobotModel, run: &RobotFlight<'_>, every: usize) -> Self {
        let idx = super::rows(run.t.len(), every);
        let nan = vec![f64::NAN; model.n_rotors()];
        let mut frames: Vec<Vec<f64>> = idx
            .iter()
            .map(|&k| {
                let u = run.thrust.map_or(&nan[..], |u| &u[k][..]);
                robot_frame(model, &run.xi[k], u)
            })
            .collect();
        keep_quaternions_continuous(&mut frames, model.n_joints() + 1);
        let rgb = crate::palette_color(0);
        Self {
            name: run.name.to_string(),
            color: [rgb.0, rgb.1, rgb.2],
            status: "replayed".into(),
            times: idx.iter().map(|&k| run.t[k]).collect(),
            frames,
            payload: None,
        }
    }
}
