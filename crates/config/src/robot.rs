//! Robot files: a TOML file beside a URDF, describing any aerial manipulator (the format is
//! in `docs/robots.md`).
//!
//! ```toml
//! name = "hextilt-arm5"
//! urdf = "hextilt_flying_arm_5.urdf"    # relative to this file (absolute paths allowed)
//! base_link = "hextilt__base_link"       # default: the URDF's root link
//! end_effector = "flying_arm_5__gripper" # default: the last link of the chain
//! gravity = 9.81                         # m/s^2, along -z of W
//!
//! [[rotors]]
//! position = [0.390797, 0.029938, -0.042755] # m, in the base link's frame
//! axis = [0.173648, -0.564863, 0.806707]     # thrust direction (normalized on load)
//! spin = -1                                  # sign of the reaction torque about `axis`
//! torque_ratio = 0.016                       # reaction torque per newton of thrust (m)
//! thrust = [0.0855, 10.34]                   # N: the limits
//! time_constant = 0.0                        # s, first-order lag (optional)
//! ```
//!
//! The links, joints and inertias come from the URDF ([`crate::urdf`]); the rotors, which a
//! URDF cannot describe, from the `[[rotors]]` tables. [`RobotFile::load`] reads both and
//! gives the typed [`RobotDescription`] of `uam-model`; every problem is reported with the
//! file, line and column: of the robot file for its keys (including a URDF that is missing
//! or does not parse, at the `urdf` key), of the URDF for its elements.

use crate::source::{parse_toml_mapped, read_text, ConfigError, Problem, SourceMap};
use crate::urdf::{parse_urdf, UrdfTree};
use nalgebra::{Isometry3, Vector3};
use serde::{Deserialize, Serialize};
use std::path::{Component, Path, PathBuf};
use uam_field::{FieldError, FieldErrors};
use uam_model::robot::{
    InvalidRobot, Joint, JointKind, Link, RobotDescription, RobotElement, Rotor, MAX_JOINTS,
    MAX_ROTORS,
};

/// Gravity when the file gives none (m/s^2).
pub const DEFAULT_GRAVITY: f64 = 9.81;

fn default_gravity() -> f64 {
    DEFAULT_GRAVITY
}

/// One `[[rotors]]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotorEntry {
    /// Position of the rotor's centre in the base link's frame (m).
    pub position: [f64; 3],
    /// Thrust direction in the base link's frame (normalized on load).
    pub axis: [f64; 3],
    /// Sign of the rotor's reaction torque about `axis`: `+1` or `-1` (a lone rotor with
    /// `spin = +1` turns the body about `+axis`).
    pub spin: i64,
    /// Reaction torque per newton of thrust (m).
    pub torque_ratio: f64,
    /// Thrust limits `[min, max]` (N).
    pub thrust: [f64; 2],
    /// First-order lag of the thrust (s); 0 (the default) for none.
    #[serde(default)]
    pub time_constant: f64,
}

/// A robot file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    /// Short name of the robot.
    pub name: String,
    /// The URDF file: relative to the robot file's folder (it may not leave it), or absolute.
    pub urdf: PathBuf,
    /// The link whose frame is the base's; default: the URDF's root link.
    #[serde(default)]
    pub base_link: Option<String>,
    /// The link at whose origin payloads attach; default: the last link of the chain (the
    /// child of the last joint, or the last link fixed to it).
    #[serde(default)]
    pub end_effector: Option<String>,
    /// Gravitational acceleration along `-z` of W (m/s^2), default 9.81.
    #[serde(default = "default_gravity")]
    pub gravity: f64,
    /// The rotors, in the order of the inputs `u1 ... um`.
    #[serde(default)]
    pub rotors: Vec<RotorEntry>,
}

impl RobotFile {
    /// Every broken rule of the file's own keys (the URDF is checked when it is read).
    pub fn validate(&self) -> Vec<FieldError> {
        let mut e = FieldErrors::new();
        if self.name.trim().is_empty() {
            e.push("name", format!("{:?}", self.name), "must not be empty");
        }
        if let Err(why) = check_relative(&self.urdf) {
            e.push(
                "urdf",
                format!("{:?}", self.urdf.display().to_string()),
                why,
            );
        }
        e.non_negative("gravity", self.gravity, "m/s^2");
        if self.rotors.is_empty() {
            e.push(
                "rotors",
                "[]",
                "a robot needs at least one rotor: add a [[rotors]] table",
            );
        }
        if self.rotors.len() > MAX_ROTORS {
            e.push(
                format!("rotors[{MAX_ROTORS}]"),
                self.rotors.len(),
                format!("rotors: at most {MAX_ROTORS} (the model's capacity)"),
            );
        }
        for (i, r) in self.rotors.iter().enumerate() {
            validate_rotor(&mut e, &format!("rotors[{i}]"), r);
        }
        e.into_vec()
    }

    /// Reads and checks a robot file and its URDF; see [`load_robot`].
    pub fn load(path: &Path) -> Result<LoadedRobot, ConfigError> {
        load_robot(path)
    }
}

fn fmt3(v: &[f64; 3]) -> String {
    format!("[{}, {}, {}]", v[0], v[1], v[2])
}

fn validate_rotor(e: &mut FieldErrors, at: &str, r: &RotorEntry) {
    for k in 0..3 {
        if !r.position[k].is_finite() {
            e.push(
                format!("{at}.position[{k}]"),
                r.position[k],
                uam_field::rule::finite("m"),
            );
        }
    }
    let a = Vector3::from(r.axis);
    if !a.iter().all(|v| v.is_finite()) || a.norm() < 1e-9 {
        e.push(
            format!("{at}.axis"),
            fmt3(&r.axis),
            "must be a finite direction, not zero (it is normalized on load)",
        );
    }
    if r.spin != 1 && r.spin != -1 {
        e.push(format!("{at}.spin"), r.spin, "must be +1 or -1");
    }
    e.non_negative(format!("{at}.torque_ratio"), r.torque_ratio, "m");
    let [lo, hi] = r.thrust;
    if !lo.is_finite() {
        e.push(format!("{at}.thrust[0]"), lo, uam_field::rule::finite("N"));
    } else if !hi.is_finite() {
        e.push(format!("{at}.thrust[1]"), hi, uam_field::rule::finite("N"));
    } else if !(lo < hi) {
        e.push(
            format!("{at}.thrust"),
            format!("[{lo}, {hi}]"),
            "must be [min, max] with min < max (N): the limits are reversed or equal",
        );
    }
    e.non_negative(format!("{at}.time_constant"), r.time_constant, "s");
}

/// Whether a relative path stays within its folder: `Err` says why not. Absolute paths are
/// allowed (they name their file wherever it is).
pub fn check_relative(p: &Path) -> Result<(), String> {
    if p.as_os_str().is_empty() {
        return Err("must name a URDF file".into());
    }
    if p.is_absolute() {
        return Ok(());
    }
    let mut depth: i64 = 0;
    for c in p.components() {
        match c {
            Component::ParentDir => depth -= 1,
            Component::Normal(_) => depth += 1,
            Component::CurDir => {}
            Component::RootDir | Component::Prefix(_) => return Ok(()),
        }
        if depth < 0 {
            return Err(
                "a relative path may not leave the robot file's folder (`..` out of \
                        it); give an absolute path for a file elsewhere"
                    .into(),
            );
        }
    }
    Ok(())
}

/// A robot file with its URDF read: what [`RobotFile::load`] gives.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedRobot {
    /// The typed description of the robot (checked: [`RobotDescription::validate`] holds).
    pub description: RobotDescription,
    /// The robot file.
    pub path: PathBuf,
    /// Its keys, as written.
    pub file: RobotFile,
    /// The URDF file, as read (the path resolved against the robot file's folder).
    pub urdf_path: PathBuf,
    /// The URDF's bodies and joints, with the base frame at `base_link`.
    pub tree: UrdfTree,
    /// The end-effector link: its body (an index into the tree's bodies) and its frame in
    /// the body's frame.
    pub end_effector: (usize, Isometry3<f64>),
    /// The end-effector link's name.
    pub end_effector_link: String,
}

/// A problem of the robot file at the line of `field`.
fn at_field(path: &Path, map: &SourceMap, field: &str, message: String) -> ConfigError {
    let (line, column) = map.locate(field);
    ConfigError {
        file: path.to_path_buf(),
        problems: vec![Problem {
            line,
            column,
            field: field.into(),
            message,
        }],
    }
}

/// The default end effector: the last link of the chain that ends the depth-first order
/// (the deepest link of the last body, the last one fixed to it where there are several).
fn default_end_effector(tree: &UrdfTree) -> &str {
    let last_body = tree.bodies.len() - 1;
    tree.frames
        .iter()
        .rev()
        .find(|f| f.body == last_body)
        .map_or(tree.root(), |f| f.link.as_str())
}

/// Reads the text of a robot file whose URDF is read through `read_urdf(path)` (a file, or
/// a text given in a test); see [`load_robot`].
pub fn load_robot_text(
    path: &Path,
    text: &str,
    read_urdf: &dyn Fn(&Path) -> Result<String, ConfigError>,
) -> Result<LoadedRobot, ConfigError> {
    if let Some(robot) = loaded_before(path, text, read_urdf) {
        return Ok(robot);
    }
    let map = SourceMap::new(text);
    let file: RobotFile = parse_toml_mapped(path, text, &map, |_, _| {}, RobotFile::validate)?;
    let urdf_path = path.parent().unwrap_or(Path::new("")).join(&file.urdf);
    let urdf_text = read_urdf(&urdf_path).map_err(|e| {
        let why = e
            .problems
            .first()
            .map_or(String::new(), |p| p.message.clone());
        at_field(
            path,
            &map,
            "urdf",
            format!("URDF file {}: {why}", urdf_path.display()),
        )
    })?;
    let mut tree = parsed_urdf(&urdf_path, &urdf_text)?;
    if let Some(base) = &file.base_link {
        tree.rebase(base)
            .map_err(|why| at_field(path, &map, "base_link", why))?;
    }
    if tree.joints.len() > MAX_JOINTS {
        return Err(at_field(
            path,
            &map,
            "urdf",
            format!(
                "the URDF {} has {} moving joints: at most {MAX_JOINTS} (the model's capacity)",
                urdf_path.display(),
                tree.joints.len()
            ),
        ));
    }
    let ee_link = match &file.end_effector {
        Some(l) => l.clone(),
        None => default_end_effector(&tree).to_string(),
    };
    let Some(ee) = tree.frame(&ee_link) else {
        return Err(at_field(
            path,
            &map,
            "end_effector",
            format!(
                "no link `{ee_link}` in the URDF {} (its links: {})",
                urdf_path.display(),
                tree.link_names().join(", ")
            ),
        ));
    };
    let end_effector = (ee.body, ee.pose);
    let description = describe(&file, &tree, end_effector);
    if let Err(broken) = description.validate() {
        return Err(invalid_robot(path, &map, &urdf_path, &urdf_text, &broken));
    }
    let robot = LoadedRobot {
        description,
        path: path.to_path_buf(),
        file,
        urdf_path,
        tree,
        end_effector,
        end_effector_link: ee_link,
    };
    remember_loaded(path, text, &urdf_text, &robot);
    Ok(robot)
}

/// The robots loaded last, `(file, text, URDF text, robot)`: [`loaded_before`]'s memory.
type KeptRobot = (PathBuf, String, String, LoadedRobot);
static LOADED_ROBOTS: std::sync::Mutex<Vec<KeptRobot>> = std::sync::Mutex::new(Vec::new());

/// How many loaded robots [`load_robot_text`] keeps.
const KEPT_ROBOTS: usize = 8;

/// The robot [`load_robot_text`] loaded before from the same file, the same text and a URDF
/// that `read_urdf` reads again with the same text, if any (a campaign reads its robot once
/// per case).
///
/// **Choice:** a load depends on nothing but the file's name, its text and the URDF's text
/// (read at a path that the first two give), so the robot of an equal triple is the very
/// robot the load would give again; only robots are kept (an error is loaded, and
/// reported, each time), the last [`KEPT_ROBOTS`] of them.
fn loaded_before(
    path: &Path,
    text: &str,
    read_urdf: &dyn Fn(&Path) -> Result<String, ConfigError>,
) -> Option<LoadedRobot> {
    let (urdf_path, urdf_text) = {
        let kept = LOADED_ROBOTS.lock().ok()?;
        let (_, _, u, r) = kept.iter().find(|(f, t, _, _)| f == path && t == text)?;
        (r.urdf_path.clone(), u.clone())
    };
    let now = read_urdf(&urdf_path).ok()?;
    if now != urdf_text {
        return None;
    }
    let kept = LOADED_ROBOTS.lock().ok()?;
    kept.iter()
        .find(|(f, t, u, _)| f == path && t == text && *u == now)
        .map(|(_, _, _, r)| r.clone())
}

/// Keeps `robot`, loaded from `path`'s `text` with the URDF's `urdf_text`, for
/// [`loaded_before`].
fn remember_loaded(path: &Path, text: &str, urdf_text: &str, robot: &LoadedRobot) {
    if let Ok(mut kept) = LOADED_ROBOTS.lock() {
        kept.retain(|(f, t, _, _)| !(f == path && t == text));
        if kept.len() >= KEPT_ROBOTS {
            kept.remove(0);
        }
        kept.push((
            path.to_path_buf(),
            text.to_string(),
            urdf_text.to_string(),
            robot.clone(),
        ));
    }
}

/// Reads and checks a robot file and the URDF it names.
pub fn load_robot(path: &Path) -> Result<LoadedRobot, ConfigError> {
    let text = read_text(path)?;
    load_robot_text(path, &text, &|p| read_text(p))
}

/// The URDFs parsed last, `(file, text, tree)`: [`parsed_urdf`]'s memory.
static PARSED_URDFS: std::sync::Mutex<Vec<(PathBuf, String, UrdfTree)>> =
    std::sync::Mutex::new(Vec::new());

/// How many parsed URDFs [`parsed_urdf`] keeps.
const KEPT_URDFS: usize = 8;

/// [`parse_urdf`] of `text` read from `file`, remembered: the tree of the same file and the
/// same text again is the one parsed before (a campaign reads its robot once per case).
///
/// **Choice:** a parse depends on nothing but the file's name (in its messages) and its
/// text, so the tree of an equal pair is the very tree `parse_urdf` would give again; only
/// trees are kept (an error is parsed, and reported, each time), the last
/// [`KEPT_URDFS`] of them.
fn parsed_urdf(file: &Path, text: &str) -> Result<UrdfTree, ConfigError> {
    let hit = |kept: &Vec<(PathBuf, String, UrdfTree)>| {
        kept.iter()
            .find(|(f, t, _)| f == file && t == text)
            .map(|(_, _, tree)| tree.clone())
    };
    if let Some(tree) = PARSED_URDFS.lock().ok().and_then(|kept| hit(&kept)) {
        return Ok(tree);
    }
    let tree = parse_urdf(file, text)?;
    if let Ok(mut kept) = PARSED_URDFS.lock() {
        if hit(&kept).is_none() {
            if kept.len() >= KEPT_URDFS {
                kept.remove(0);
            }
            kept.push((file.to_path_buf(), text.to_string(), tree.clone()));
        }
    }
    Ok(tree)
}

/// The typed description of a robot file and its URDF tree.
fn describe(file: &RobotFile, tree: &UrdfTree, ee: (usize, Isometry3<f64>)) -> RobotDescription {
    use crate::urdf::UrdfJointKind as K;
    let links = tree
        .bodies
        .iter()
        .map(|b| Link {
            name: b.link.clone(),
            mass: b.mass.mass,
            com: b.mass.com,
            inertia: b.mass.inertia,
        })
        .collect();
    let joints = tree
        .joints
        .iter()
        .map(|j| Joint {
            name: j.name.clone(),
            kind: if j.kind == K::Prismatic {
                JointKind::Prismatic
            } else {
                JointKind::Revolute
            },
            parent: j.parent,
            child: j.child,
            origin: j.origin,
            axis: j.axis,
            effort: j.effort.is_finite().then_some(j.effort),
            damping: j.damping,
            limits: (j.lower.is_finite() && j.upper.is_finite()).then_some((j.lower, j.upper)),
        })
        .collect();
    let rotors = file
        .rotors
        .iter()
        .map(|r| Rotor {
            position: Vector3::from(r.position),
            axis: nalgebra::Unit::new_normalize(Vector3::from(r.axis)),
            spin: r.spin as f64,
            torque_ratio: r.torque_ratio,
            thrust_min: r.thrust[0],
            thrust_max: r.thrust[1],
            time_constant: r.time_constant,
        })
        .collect();
    RobotDescription {
        name: file.name.clone(),
        gravity: file.gravity,
        links,
        joints,
        rotors,
        end_effector: ee.0,
        end_effector_frame: ee.1,
    }
}

/// The rules of the model that a description broke (which the checks of the files should
/// have caught first): a link's or joint's at its element in the URDF, the others at their
/// keys of the robot file.
fn invalid_robot(
    path: &Path,
    map: &SourceMap,
    urdf_path: &Path,
    urdf_text: &str,
    broken: &[InvalidRobot],
) -> ConfigError {
    let mut in_robot = Vec::new();
    let mut in_urdf = Vec::new();
    for b in broken {
        let message = format!("{}: `{}`: {}", b.element, b.field, b.rule);
        match &b.element {
            RobotElement::Link { name, .. } => {
                let (line, column) = crate::urdf::locate_link(urdf_text, name);
                in_urdf.push(Problem {
                    line,
                    column,
                    field: String::new(),
                    message,
                });
            }
            RobotElement::Joint { name, .. } => {
                let (line, column) = crate::urdf::locate_joint(urdf_text, name);
                in_urdf.push(Problem {
                    line,
                    column,
                    field: String::new(),
                    message,
                });
            }
            RobotElement::Rotor { index } => {
                let field = format!("rotors[{index}]");
                let (line, column) = map.locate(&field);
                in_robot.push(Problem {
                    line,
                    column,
                    field,
                    message,
                });
            }
            _ => {
                let (line, column) = map.locate(b.field);
                in_robot.push(Problem {
                    line,
                    column,
                    field: b.field.to_string(),
                    message,
                });
            }
        }
    }
    if in_robot.is_empty() {
        ConfigError {
            file: urdf_path.to_path_buf(),
            problems: in_urdf,
        }
    } else {
        in_robot.extend(in_urdf);
        ConfigError {
            file: path.to_path_buf(),
            problems: in_robot,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A URDF of a base and one link on a revolute joint, the link of mass `mass` (kg).
    fn urdf(mass: f64) -> String {
        format!(
            "<robot name=\"r\"><link name=\"base\"><inertial><mass value=\"1.0\"/>\
             <inertia ixx=\"0.1\" iyy=\"0.1\" izz=\"0.1\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/>\
             </inertial></link><link name=\"arm\"><inertial><mass value=\"{mass}\"/>\
             <inertia ixx=\"0.01\" iyy=\"0.01\" izz=\"0.01\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/>\
             </inertial></link><joint name=\"j\" type=\"revolute\"><parent link=\"base\"/>\
             <child link=\"arm\"/><axis xyz=\"0 1 0\"/>\
             <limit effort=\"1\" lower=\"-1\" upper=\"1\" velocity=\"1\"/></joint></robot>"
        )
    }

    #[test]
    fn a_remembered_urdf_is_the_parse_of_its_very_file_and_text() {
        let (a, b) = (urdf(0.25), urdf(0.5));
        let file = Path::new("/nowhere/remembered.urdf");
        let first = parsed_urdf(file, &a).expect("valid");
        assert_eq!(first, parse_urdf(file, &a).expect("valid"));
        // Again: the same tree; another text of the same file, or another file: its own.
        assert_eq!(parsed_urdf(file, &a).expect("valid"), first);
        let other = parsed_urdf(file, &b).expect("valid");
        assert_eq!(other, parse_urdf(file, &b).expect("valid"));
        assert_ne!(other, first, "the link's mass differs");
        assert_eq!(parsed_urdf(file, &a).expect("valid"), first);
        let elsewhere = Path::new("/nowhere/other.urdf");
        assert_eq!(
            parsed_urdf(elsewhere, &a).expect("valid"),
            parse_urdf(elsewhere, &a).expect("valid")
        );
        // An error is the parse's own, each time (nothing remembered of it).
        let broken = "<robot name=\"r\"><link name=\"base\"/><joint/></robot>";
        let e = parsed_urdf(file, broken).expect_err("broken");
        assert_eq!(e, parse_urdf(file, broken).expect_err("broken"));
        assert_eq!(parsed_urdf(file, broken).expect_err("broken"), e);
    }

    #[test]
    fn a_remembered_robot_is_the_load_of_its_very_file_and_texts() {
        let toml = "name = \"r\"\nurdf = \"remembered.urdf\"\n[[rotors]]\n\
                    position = [0.0, 0.0, 0.1]\naxis = [0.0, 0.0, 1.0]\nspin = 1\n\
                    torque_ratio = 0.01\nthrust = [0.0, 30.0]\n";
        let path = Path::new("/nowhere/remembered-robot.toml");
        let urdf_path = Path::new("/nowhere/remembered.urdf");
        let urdf_text = std::cell::RefCell::new(urdf(0.25));
        let read = |p: &Path| -> Result<String, ConfigError> {
            assert_eq!(p, urdf_path);
            Ok(urdf_text.borrow().clone())
        };
        let first = load_robot_text(path, toml, &read).expect("valid");
        assert_eq!(first.description.links[1].mass, 0.25);
        assert_eq!(load_robot_text(path, toml, &read).expect("valid"), first);
        // The URDF's text changed: its own robot.
        *urdf_text.borrow_mut() = urdf(0.5);
        let heavier = load_robot_text(path, toml, &read).expect("valid");
        assert_eq!(heavier.description.links[1].mass, 0.5);
        assert_eq!(load_robot_text(path, toml, &read).expect("valid"), heavier);
        // A URDF that cannot be read any more: the load's own error, at the `urdf` key.
        let gone = |p: &Path| Err(ConfigError::whole_file(p, "file does not exist"));
        let e = load_robot_text(path, toml, &gone).expect_err("unreadable");
        assert_eq!(e.problems[0].field, "urdf");
        assert!(e.to_string().contains("does not exist"), "{e}");
    }
}
