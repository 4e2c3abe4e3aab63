//! Scenario files of any robot: a scenario that names a robot file (`robot = "..."`) flies
//! that robot ([`uam_sim::RobotScenario`]); one without is \[P\]'s ([`ScenarioFile`], read as
//! it always was). The format is in `docs/scenarios.md` ("Scenarios of any robot"):
//!
//! ```toml
//! name = "reach"
//! robot = "../robots/hextilt-arm5.toml"  # relative to this file
//! # nominal_robot = "..."                # the controllers' model (default: the robot)
//! duration = 20.0
//!
//! [reference]
//! tilt = [0.0, 0.0]                      # roll, pitch held (rad); zero for parallel rotors
//! base = { kind = "setpoint", position = [0.0, 0.0, 1.5] }  # x, y, z, psi: [P]'s kinds
//!
//! [reference.joints]                     # by joint name; unnamed joints hold their start
//! kind = "waypoints"
//! points = [
//!   { t = 2.0, pose = { shoulder = 0.0 } },
//!   { t = 6.0, pose = { shoulder = 0.8, elbow = -0.6 } },
//! ]
//! # or end-effector positions, solved by the robot's inverse kinematics at load:
//! # kind = "end-effector"
//! # frame = "base"                      # or "world"
//! # points = [{ t = 2.0, position = [0.3, 0.0, -0.25] }]  # m
//!
//! [initial]
//! xi = { z = 1.5 }                       # by channel name; the rest 0
//!
//! [[events]]
//! kind = "payload"
//! time = 12.0
//! mass = 0.2
//!
//! [effects]                             # [P]'s effects, sized by the robot
//! seed = 7
//! rotor_lag = 0.03                       # s, on every rotor's thrust
//! wind = [{ kind = "gust", sigma = [0.5, 0.5, 0.2], correlation_time = 1.0 }]
//! noise = { xi_std = { x = 0.005, shoulder = 0.002 } }  # by channel name; the rest 0
//!
//! [[controllers]]
//! name = "NTSTW"
//! law = "ntstw"
//! ```
//!
//! Every problem is reported with the file, line and column: those of the file's own rules
//! together, then those that need the robot (a joint name it lacks, a tilt it cannot hold,
//! an end-effector position its arm cannot reach, a nominal robot of other joints, a
//! controller the laws of any robot refuse on its channels:
//! [`uam_control::build_robot_controller`], e.g. gains of the wrong length).

use crate::robot::load_robot;
use crate::scenario::{
    check_controllers, check_events, check_file_timing, check_limits, check_name,
    drop_unfitting_default_windows, payload_of, resolve, Event, ScenarioFile, Timing,
};
use crate::source::{parse_toml_mapped, read_text, ConfigError, Problem, SourceMap};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use uam_control::{build_robot_controller, channel_names, ControllerConfig, PerChannel};
use uam_field::{FieldError, FieldErrors};
use uam_model::robot::RobotModel;
use uam_sim::effects::WindConfig;
use uam_sim::metrics::MetricsConfig;
use uam_sim::reference::ReferenceConfig;
use uam_sim::scenario::{Outputs, Scenario};
use uam_sim::{
    world_to_base, DivergenceLimits, JointReference, RobotEffects, RobotNoise,
    RobotReferenceConfig, RobotRun, RobotScenario, RobotScenarioController,
};

/// `[reference]` of a robot scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotReferenceFile {
    /// The base's `x, y, z, psi`: any kind of \[P\]'s `[reference]` (its joint angles, which
    /// are \[P\]'s robot's, must stay zero).
    pub base: ReferenceConfig,
    /// Roll and pitch held (rad), default level: two numbers.
    #[serde(default = "level")]
    pub tilt: Vec<f64>,
    /// The joints, by name (default: every joint holds its initial angle).
    #[serde(default)]
    pub joints: JointReferenceFile,
}

/// `[reference.joints]`: poses are tables of joint name to angle (rad, or m for a prismatic
/// joint); a joint a pose does not name keeps its value of the pose before (the first pose:
/// its initial angle).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum JointReferenceFile {
    /// Every joint held.
    Hold {
        /// The angles held.
        #[serde(default)]
        pose: BTreeMap<String, f64>,
    },
    /// Rest-to-rest quintic segments between timed poses (before the first, if it is after
    /// `t = 0`, the initial pose is held; after the last, the last).
    Waypoints {
        /// The poses, times strictly increasing.
        points: Vec<JointWaypoint>,
    },
    /// End-effector positions, solved when the file is loaded by the robot's inverse
    /// kinematics ([`uam_model::robot::RobotModel::solve_position_ik`]: position only, each
    /// waypoint from the previous one's solution, the first from the initial pose, within
    /// the joints' limits) into joint waypoints, which the quintic segments of `waypoints`
    /// then move through.
    EndEffector {
        /// The frame of the positions: `base` (B, default) or `world` (W, turned into B at
        /// the pose the base's reference has at the waypoint's time).
        #[serde(default)]
        frame: TargetFrame,
        /// The positions, times strictly increasing.
        points: Vec<EndEffectorWaypoint>,
    },
}

/// The frame of `[reference.joints]` end-effector positions.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TargetFrame {
    /// The base frame B: the point moves with the base.
    #[default]
    Base,
    /// The world frame W, taken into B at the base's reference pose at the waypoint's time
    /// ([`uam_sim::world_to_base`]).
    World,
}

/// One position of `[reference.joints]` end-effector waypoints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EndEffectorWaypoint {
    /// Time at which the end effector is there (s).
    pub t: f64,
    /// The end effector's origin (m), three numbers in the waypoints' frame.
    pub position: Vec<f64>,
}

impl Default for JointReferenceFile {
    fn default() -> Self {
        JointReferenceFile::Hold {
            pose: BTreeMap::new(),
        }
    }
}

/// One pose of `[reference.joints]` waypoints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointWaypoint {
    /// Time at which the pose is reached (s).
    pub t: f64,
    /// Joint name to angle (rad or m).
    #[serde(default)]
    pub pose: BTreeMap<String, f64>,
}

/// `[initial]` of a robot scenario: channel name to value (default: rest at the origin).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotInitial {
    /// `xi(0)` by channel (`x` ... `psi`, the joints' names) (m, rad).
    #[serde(default)]
    pub xi: BTreeMap<String, f64>,
    /// `xi_dot(0)` by channel (m/s, rad/s).
    #[serde(default)]
    pub xi_dot: BTreeMap<String, f64>,
}

/// `[effects]` of a robot scenario: \[P\]'s keys and models (`docs/scenarios.md`, "Effects
/// beyond \[P\]"), the noise per channel by name; all off by default.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotEffectsFile {
    /// First-order lag of every rotor's thrust, time constant (s).
    #[serde(default)]
    pub rotor_lag: Option<f64>,
    /// External forces on the base (\[P\]'s kinds: constant, sinusoid, gust, impulse).
    #[serde(default)]
    pub wind: Vec<WindConfig>,
    /// Measurement noise and bias per channel.
    #[serde(default)]
    pub noise: Option<RobotNoiseFile>,
    /// Apply each command one control period late.
    #[serde(default)]
    pub delay: bool,
    /// Largest random lateness of each command within its period (s).
    #[serde(default)]
    pub jitter: f64,
    /// Not taken on a robot (an error that says what to use): \[P\]'s factors name \[P\]'s
    /// parameters; a robot's mismatch is its `nominal_robot` or a campaign's
    /// `robot.links.<link>.mass`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mismatch: Option<toml::Value>,
    /// Seed of the run's random generator (gusts, noise, jitter); a campaign draws one per
    /// case.
    #[serde(default)]
    pub seed: u64,
}

/// `[effects.noise]` of a robot scenario: each list one number for every channel, a list of
/// `6 + n` (in the order of `xi`), or a table keyed by channel name (`x` ... `psi`, the
/// joints' names), the channels not named 0.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotNoiseFile {
    /// Standard deviation of the white noise on `xi` (m, rad).
    #[serde(default)]
    pub xi_std: Option<PerChannel<f64>>,
    /// Standard deviation of the white noise on `xi_dot` (m/s, rad/s).
    #[serde(default)]
    pub xi_dot_std: Option<PerChannel<f64>>,
    /// Constant bias on `xi` (m, rad).
    #[serde(default)]
    pub xi_bias: Option<PerChannel<f64>>,
}

impl RobotEffectsFile {
    /// The rules that need no robot (those of [`RobotEffects::validate`] but the noise's),
    /// paths relative to `[effects]`; `period` and `duration` are the scenario's (s).
    fn validate(&self, period: f64, duration: f64) -> Vec<FieldError> {
        let mut errors = self.typed(None).validate(0, period, duration);
        if let Some(m) = &self.mismatch {
            errors.push(FieldError::new(
                "mismatch",
                m,
                "a robot scenario takes no mismatch factors: give the controllers' model as \
                 `nominal_robot`, or vary the plant's links in a campaign \
                 (`robot.links.<link>.mass`, `robot.links.<link>.inertia`)",
            ));
        }
        errors
    }

    /// The typed effects with the noise `noise` (resolved on the robot's channels).
    fn typed(&self, noise: Option<RobotNoise>) -> RobotEffects {
        RobotEffects {
            rotor_lag: self.rotor_lag,
            wind: self.wind.clone(),
            noise,
            delay: self.delay,
            jitter: self.jitter,
            seed: self.seed,
        }
    }

    /// The typed effects on a robot of channels `channels`: the noise by channel (a name
    /// that is none, a list of the wrong length, a negative standard deviation or a
    /// bias that is not finite are errors in `e`, at `effects.noise.*`).
    fn on_robot(&self, e: &mut FieldErrors, channels: &[String]) -> RobotEffects {
        let noise = self.noise.as_ref().map(|n| {
            let zeros = vec![0.0; channels.len()];
            let mut list = |name: &str, v: &Option<PerChannel<f64>>, std: bool| {
                let field = format!("effects.noise.{name}");
                let Some(v) = v else {
                    return zeros.clone();
                };
                let values = match v.resolve(&field, channels, &zeros) {
                    Ok(values) => values,
                    Err(errs) => {
                        errs.into_iter()
                            .for_each(|x| e.push(x.field, x.value, x.rule));
                        return zeros.clone();
                    }
                };
                for (i, x) in values.iter().enumerate() {
                    let at = match v {
                        PerChannel::All(_) => field.clone(),
                        PerChannel::Each(_) => format!("{field}[{i}]"),
                        PerChannel::Named(t) if t.contains_key(&channels[i]) => {
                            format!("{field}.{}", channels[i])
                        }
                        PerChannel::Named(_) => continue,
                    };
                    if std {
                        e.non_negative(at, *x, "");
                    } else {
                        e.finite_number(at, *x, "");
                    }
                }
                values
            };
            RobotNoise {
                xi_std: list("xi_std", &n.xi_std, true),
                xi_dot_std: list("xi_dot_std", &n.xi_dot_std, true),
                xi_bias: list("xi_bias", &n.xi_bias, false),
            }
        });
        self.typed(noise)
    }
}

/// A scenario file of a robot, as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotScenarioFile {
    /// Short name (the output folder).
    pub name: String,
    /// One or two sentences on what the scenario shows.
    #[serde(default)]
    pub description: String,
    /// The robot file of the plant, relative to the scenario file.
    pub robot: PathBuf,
    /// The robot file of the controllers' nominal model (default: the plant's robot); the
    /// same joints and rotors, other masses or geometry.
    #[serde(default)]
    pub nominal_robot: Option<PathBuf>,
    /// Duration (s), default 60.
    #[serde(default = "default_duration")]
    pub duration: f64,
    /// Controller period and integrator.
    #[serde(default)]
    pub timing: Timing,
    /// The reference.
    pub reference: RobotReferenceFile,
    /// Events (payload at the end effector).
    #[serde(default)]
    pub events: Vec<Event>,
    /// Initial state.
    #[serde(default)]
    pub initial: RobotInitial,
    /// When a run counts as diverged.
    #[serde(default)]
    pub limits: DivergenceLimits,
    /// The controllers to compare.
    pub controllers: Vec<ControllerConfig>,
    /// Metric windows and bands.
    #[serde(default)]
    pub metrics: MetricsConfig,
    /// Which outputs to write.
    #[serde(default)]
    pub outputs: Outputs,
    /// Names of controllers whose runs are expected to diverge.
    #[serde(default)]
    pub expect_diverged: Vec<String>,
    /// Effects of real flights (all off by default).
    #[serde(default, skip_serializing_if = "is_default")]
    pub effects: RobotEffectsFile,
}

fn is_default(e: &RobotEffectsFile) -> bool {
    *e == RobotEffectsFile::default()
}

fn default_duration() -> f64 {
    60.0
}

fn level() -> Vec<f64> {
    vec![0.0, 0.0]
}

/// A scenario of either kind, as [`load_any`] reads it.
#[derive(Debug, Clone)]
pub enum AnyScenario {
    /// \[P\]'s robot ([`ScenarioFile`]; boxed, as the other).
    Paper(Box<Scenario>),
    /// A robot file's robot ([`RobotScenarioFile`]; boxed: it holds two robot models).
    Robot(Box<RobotScenario>),
}

impl AnyScenario {
    /// Its name (the result folder).
    pub fn name(&self) -> &str {
        match self {
            AnyScenario::Paper(s) => &s.name,
            AnyScenario::Robot(s) => &s.name,
        }
    }
}

/// Whether a scenario's text names a robot file (a top-level key `robot`). A text that does
/// not parse is not: \[P\]'s reader reports its error.
pub fn names_robot(text: &str) -> bool {
    text.parse::<toml::Table>()
        .is_ok_and(|t| t.contains_key("robot"))
}

/// Reads, checks and loads a scenario file of either kind: with a `robot` key a robot
/// scenario, else \[P\]'s ([`ScenarioFile::load`], unchanged).
pub fn load_any(path: &Path) -> Result<AnyScenario, Vec<ConfigError>> {
    let text = read_text(path).map_err(|e| vec![e])?;
    if names_robot(&text) {
        RobotScenarioFile::from_text(path, &text).map(|s| AnyScenario::Robot(Box::new(s)))
    } else {
        ScenarioFile::from_text(path, &text).map(|s| AnyScenario::Paper(Box::new(s)))
    }
}

impl RobotScenarioFile {
    /// Every broken rule of the file's own values (those that need the robot are checked
    /// when it is loaded).
    pub fn validate(&self) -> Vec<FieldError> {
        let mut e = FieldErrors::new();
        check_name(&mut e, &self.name);
        check_file_timing(&mut e, &self.timing, self.duration);
        check_events(&mut e, &self.events, self.duration);
        check_limits(&mut e, &self.limits);
        let configs: Vec<&ControllerConfig> = self.controllers.iter().collect();
        check_controllers(&mut e, &configs, &self.expect_diverged, |_, _, _| {});
        let base = &self.reference.base;
        e.nested("reference.base", base.validate());
        let paper_joints = match base {
            ReferenceConfig::Setpoint { joints, .. } => joints.iter().any(|q| *q != 0.0),
            ReferenceConfig::Waypoints { points } => {
                points.iter().any(|p| p.joints.iter().any(|q| *q != 0.0))
            }
            _ => false,
        };
        if paper_joints {
            e.push(
                "reference.base",
                "joints",
                "the base reference takes x, y, z and yaw; give the robot's joints by name in \
                 [reference.joints]",
            );
        }
        let tilt = &self.reference.tilt;
        if tilt.len() != 2 {
            e.push(
                "reference.tilt",
                format!("{tilt:?}"),
                format!(
                    "must have 2 entries (roll, pitch in rad), not {}",
                    tilt.len()
                ),
            );
        } else if !tilt
            .iter()
            .all(|a| a.is_finite() && a.abs() < std::f64::consts::FRAC_PI_2)
        {
            e.push(
                "reference.tilt",
                format!("{tilt:?}"),
                "roll and pitch must be finite, in (-pi/2, pi/2) rad",
            );
        }
        check_joint_waypoints(&mut e, &self.reference.joints);
        e.nested("metrics", self.metrics.validate(self.duration));
        e.nested(
            "effects",
            self.effects
                .validate(self.timing.control_period, self.duration),
        );
        e.into_vec()
    }

    /// Reads, checks and loads a robot scenario file and the robot files it names.
    pub fn load(path: &Path) -> Result<RobotScenario, Vec<ConfigError>> {
        let text = read_text(path).map_err(|e| vec![e])?;
        RobotScenarioFile::from_text(path, &text)
    }

    /// As [`RobotScenarioFile::load`], from text (`path` names it and anchors relative
    /// paths).
    pub fn from_text(path: &Path, text: &str) -> Result<RobotScenario, Vec<ConfigError>> {
        let mut notes = Vec::new();
        let map = SourceMap::new(text);
        let file: RobotScenarioFile = parse_toml_mapped(
            path,
            text,
            &map,
            |f: &mut RobotScenarioFile, map: &SourceMap| {
                notes = drop_unfitting_default_windows(&mut f.metrics, f.duration, map);
            },
            RobotScenarioFile::validate,
        )
        .map_err(|e| vec![e])?;
        let plant = load_model(path, &map, &file.robot, "robot")?;
        let nominal = match &file.nominal_robot {
            Some(p) => {
                let m = load_model(path, &map, p, "nominal_robot")?;
                same_structure(&plant, &m)
                    .map_err(|why| vec![at_field(path, &map, "nominal_robot", why)])?;
                m
            }
            None => plant.clone(),
        };
        let mut sc = file.into_scenario(path, &map, plant, &nominal)?;
        sc.notes.extend(notes);
        Ok(sc)
    }

    /// The typed scenario of this (checked) file on `plant`, every controller's nominal
    /// model `nominal`; the problems that need the robot, located in `map`.
    fn into_scenario(
        self,
        path: &Path,
        map: &SourceMap,
        plant: RobotModel,
        nominal: &RobotModel,
    ) -> Result<RobotScenario, Vec<ConfigError>> {
        let mut e = FieldErrors::new();
        let channels = channel_names(&plant);
        let xi0 = by_channel(&mut e, "initial.xi", &self.initial.xi, &channels);
        let xi_dot0 = by_channel(&mut e, "initial.xi_dot", &self.initial.xi_dot, &channels);
        let tilt = [self.reference.tilt[0], self.reference.tilt[1]];
        let joints = match &self.reference.joints {
            JointReferenceFile::EndEffector { frame, points } => {
                let base = (&self.reference.base, tilt);
                end_effector_reference(&mut e, &plant, *frame, points, base, &xi0[6..])
            }
            file => joint_reference(&mut e, file, &channels, &xi0[6..]),
        };
        let effects = self.effects.on_robot(&mut e, &channels);
        if tilt != [0.0, 0.0] && !fully_actuated(&plant) {
            e.push(
                "reference.tilt",
                format!("{tilt:?}"),
                format!(
                    "robot `{}` cannot hold a tilted attitude: its rotor axes are parallel (it \
                     tilts to move); leave the tilt at [0.0, 0.0]",
                    plant.description().name
                ),
            );
        }
        // The controllers as the laws of any robot take them (gains by channel, of 6 + n
        // entries or keyed by channel name).
        for (i, c) in self.controllers.iter().enumerate() {
            if let Err(bad) = build_robot_controller(c, nominal, self.timing.control_period) {
                e.nested(&format!("controllers[{i}]"), bad.errors);
            }
        }
        let errors = e.into_vec();
        if !errors.is_empty() {
            return Err(vec![ConfigError {
                file: path.to_path_buf(),
                problems: map.problems(&errors),
            }]);
        }
        let reference = RobotReferenceConfig {
            base: self.reference.base.clone(),
            tilt,
            joints,
        };
        let run = RobotRun::new(plant)
            .shared_reference(Arc::new(reference.build()))
            .period(self.timing.control_period)
            .integrator(self.timing.integrator)
            .duration(self.duration)
            .payload_event(payload_of(&self.events))
            .limits(self.limits)
            .initial(&xi0, &xi_dot0)
            .effects(effects);
        Ok(RobotScenario {
            name: self.name,
            description: self.description,
            run,
            controllers: self
                .controllers
                .into_iter()
                .map(|config| RobotScenarioController {
                    config,
                    nominal: nominal.clone(),
                })
                .collect(),
            metrics: self.metrics,
            outputs: self.outputs,
            expect_diverged: self.expect_diverged,
            notes: Vec::new(),
        })
    }
}

/// The file's rules of `[reference.joints]` waypoints: at least one, times finite, `>= 0` and
/// strictly increasing, end-effector positions of three finite numbers.
fn check_joint_waypoints(e: &mut FieldErrors, joints: &JointReferenceFile) {
    let times: Vec<f64> = match joints {
        JointReferenceFile::Hold { .. } => return,
        JointReferenceFile::Waypoints { points } => points.iter().map(|p| p.t).collect(),
        JointReferenceFile::EndEffector { points, .. } => points.iter().map(|p| p.t).collect(),
    };
    if times.is_empty() {
        e.push(
            "reference.joints.points",
            "[]",
            "needs at least one waypoint",
        );
    }
    for (i, t) in times.iter().enumerate() {
        let at = format!("reference.joints.points[{i}].t");
        if !(t.is_finite() && *t >= 0.0) {
            e.push(at, t, "must be a finite time >= 0 (s)");
        } else if i > 0 && !(*t > times[i - 1]) {
            e.push(at, t, "waypoint times must increase strictly");
        }
    }
    if let JointReferenceFile::EndEffector { points, .. } = joints {
        for (i, p) in points.iter().enumerate() {
            let at = format!("reference.joints.points[{i}].position");
            if p.position.len() != 3 {
                e.push(
                    at,
                    format!("{:?}", p.position),
                    format!(
                        "must have 3 entries (x, y, z in m), not {}",
                        p.position.len()
                    ),
                );
            } else {
                e.finite(at, &p.position);
            }
        }
    }
}

/// Whether a robot can hold a tilted attitude: its rotors actuate every direction of the
/// base's wrench ([`uam_control::requires_level_attitude`] is false); a layout of parallel
/// axes (or one that cannot be allocated) cannot.
pub fn fully_actuated(model: &RobotModel) -> bool {
    uam_control::requires_level_attitude(model).is_ok_and(|level| !level)
}

/// A problem of the scenario file at the line of `field`.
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

/// The model of the robot file `p` (relative to the scenario at `path`) named at `field`:
/// a file that cannot be read is reported at the key; one that breaks its own rules, at its
/// own lines.
fn load_model(
    path: &Path,
    map: &SourceMap,
    p: &Path,
    field: &str,
) -> Result<RobotModel, Vec<ConfigError>> {
    let base = path.parent().unwrap_or(Path::new("."));
    let full = resolve(base, p);
    let robot = match load_robot(&full) {
        Ok(r) => r,
        Err(e) if e.file == full && e.problems.iter().all(|p| p.line == 0) => {
            let why = e
                .problems
                .first()
                .map_or(String::new(), |p| p.message.clone());
            return Err(vec![at_field(
                path,
                map,
                field,
                format!(
                    "robot file {} (read as {}): {why}",
                    p.display(),
                    full.display()
                ),
            )]);
        }
        Err(e) => return Err(vec![e]),
    };
    RobotModel::new(&robot.description).map_err(|broken| {
        let why: Vec<String> = broken.iter().map(ToString::to_string).collect();
        vec![at_field(
            path,
            map,
            field,
            format!("robot file {}: {}", p.display(), why.join("; ")),
        )]
    })
}

/// Why a nominal model cannot stand for the plant's robot: other joints or rotors.
fn same_structure(plant: &RobotModel, nominal: &RobotModel) -> Result<(), String> {
    let (a, b) = (channel_names(plant), channel_names(nominal));
    if a != b || plant.n_rotors() != nominal.n_rotors() {
        return Err(format!(
            "the nominal robot `{}` has the channels {} and {} rotors; the robot `{}` has {} and \
             {} rotors: a nominal model needs the same joints (names, order) and rotors",
            nominal.description().name,
            b.join(", "),
            nominal.n_rotors(),
            plant.description().name,
            a.join(", "),
            plant.n_rotors()
        ));
    }
    Ok(())
}

/// The list of `channels` in the error of a name that is not one of them.
fn unknown(what: &str, name: &str, names: &[String]) -> String {
    format!(
        "no {what} `{name}` in this robot: its {what}s are {}",
        names.join(", ")
    )
}

/// The values of `table` (channel name to value) in the order of `channels`, the others 0;
/// a name that is no channel is an error at `field.<name>`.
fn by_channel(
    e: &mut FieldErrors,
    field: &str,
    table: &BTreeMap<String, f64>,
    channels: &[String],
) -> Vec<f64> {
    let mut v = vec![0.0; channels.len()];
    for (name, x) in table {
        match channels.iter().position(|c| c == name) {
            Some(i) => v[i] = *x,
            None => e.push(
                format!("{field}.{name}"),
                x,
                unknown("channel", name, channels),
            ),
        }
        e.finite_number(format!("{field}.{name}"), *x, "");
    }
    v
}

/// The joints' reference that puts the end effector of `plant` at `points` (in `frame`; the
/// base's reference and tilt `base` for the world frame), by the robot's inverse kinematics
/// from the joint angles `start`; a target it cannot reach is an error at
/// `reference.joints.points[i].position` that says why (beyond the arm's reach by how much,
/// or the closest it comes), a robot without joints one at `reference.joints.kind`.
fn end_effector_reference(
    e: &mut FieldErrors,
    plant: &RobotModel,
    frame: TargetFrame,
    points: &[EndEffectorWaypoint],
    base: (&ReferenceConfig, [f64; 2]),
    start: &[f64],
) -> JointReference {
    let fallback = JointReference::Hold(start.to_vec());
    let name = &plant.description().name;
    if plant.n_joints() == 0 {
        e.push(
            "reference.joints.kind",
            "end-effector",
            format!(
                "needs an arm: robot `{name}` has no joints (give the base's reference \
                 instead)"
            ),
        );
        return fallback;
    }
    if points
        .iter()
        .any(|p| p.position.len() != 3 || p.position.iter().any(|x| !x.is_finite()))
    {
        return fallback; // reported by the file's rules
    }
    let times: Vec<f64> = points.iter().map(|p| p.t).collect();
    let targets: Vec<Vector3<f64>> = points
        .iter()
        .map(|p| {
            let v = Vector3::new(p.position[0], p.position[1], p.position[2]);
            match frame {
                TargetFrame::Base => v,
                TargetFrame::World => world_to_base(base.0, base.1, p.t, &v),
            }
        })
        .collect();
    match JointReference::end_effector(plant, start, &times, &targets) {
        Ok((joints, _)) => joints,
        Err((i, why)) => {
            e.push(
                format!("reference.joints.points[{i}].position"),
                format!("{:?}", points[i].position),
                format!("cannot be reached by the arm of robot `{name}`: {why}"),
            );
            fallback
        }
    }
}

/// The joints' reference of `file` on a robot of channels `channels` (the joints are those
/// after the base's six), starting from the joint angles `start`.
fn joint_reference(
    e: &mut FieldErrors,
    file: &JointReferenceFile,
    channels: &[String],
    start: &[f64],
) -> JointReference {
    let joints = &channels[6..];
    let mut pose_of = |field: &str, table: &BTreeMap<String, f64>, before: &[f64]| {
        let mut q = before.to_vec();
        for (name, x) in table {
            match joints.iter().position(|j| j == name) {
                Some(i) => q[i] = *x,
                None => e.push(format!("{field}.{name}"), x, unknown("joint", name, joints)),
            }
            e.finite_number(format!("{field}.{name}"), *x, "");
        }
        q
    };
    match file {
        JointReferenceFile::Hold { pose } => {
            JointReference::Hold(pose_of("reference.joints.pose", pose, start))
        }
        JointReferenceFile::EndEffector { .. } => unreachable!("solved by end_effector_reference"),
        JointReferenceFile::Waypoints { points } => {
            let mut times = Vec::new();
            let mut poses: Vec<Vec<f64>> = Vec::new();
            if points.first().is_some_and(|p| p.t > 0.0) {
                times.push(0.0);
                poses.push(start.to_vec());
            }
            for (i, p) in points.iter().enumerate() {
                let before = poses.last().cloned().unwrap_or_else(|| start.to_vec());
                let field = format!("reference.joints.points[{i}].pose");
                poses.push(pose_of(&field, &p.pose, &before));
                times.push(p.t);
            }
            JointReference::Waypoints { times, poses }
        }
    }
}
