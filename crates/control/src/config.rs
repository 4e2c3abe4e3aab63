//! The settings of one controller: a `[[controllers]]` table of a scenario file, its checks and
//! the controller it builds.
//!
//! ```toml
//! [[controllers]]
//! name = "ANTSTW"
//! law = "antstw"          # "ntstw" | "antstw" | "pd" | "tsm"
//! gains = "swapped"       # [P]'s gains: "swapped" (default) | "printed"
//! actuation = "rotors"    # "rotors" (default) | "generalized"
//! # optional overrides, one number for all channels or 8 (order of xi):
//! mu = 1e-3
//! q = [9, 9, 7, 9, 9, 9, 9, 9]
//! ```

use crate::allocation::{ActuationMode, Allocation};
use crate::baseline::{Pd, Tsm};
use crate::controller::ModelController;
use crate::gains::{GainReading, GainSet, SuperTwistingGains, DEFAULT_MU};
use crate::ntstw::{Adaptation, Ntstw};
use crate::robot::RobotController;
use crate::robot_controller::{ActuatorMap, RobotActuation, RobotModelController, RotorActuation};
use crate::Controller;
use nalgebra::SVector;
use std::collections::BTreeMap;
use uam_field::{FieldError, FieldErrors};
use uam_model::robot::{RobotModel, MAX_DOF};
use uam_model::{idx, Model, Params, Vector8};

/// Which control law.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum LawKind {
    /// Nonsingular terminal super-twisting, \[P\] eq. (9).
    Ntstw,
    /// Adaptive NTSTW, \[P\] eqs. (16)-(18).
    Antstw,
    /// PD with gravity compensation (baseline).
    Pd,
    /// First-order nonsingular terminal sliding mode, \[P\] eq. (7) with `U_dis = -k sign(S)`.
    Tsm,
}

impl LawKind {
    /// The name used in configuration files.
    pub fn as_str(&self) -> &'static str {
        match self {
            LawKind::Ntstw => "ntstw",
            LawKind::Antstw => "antstw",
            LawKind::Pd => "pd",
            LawKind::Tsm => "tsm",
        }
    }
}

/// Which adaptation law ANTSTW uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum AdaptationKind {
    /// \[P\] eq. (18): the gains only ever rise (default).
    #[default]
    Paper,
    /// Rise outside the band, fall inside it down to a floor (after Shtessel, Taleb & Plestan
    /// 2012); see [`Adaptation::Shtessel`].
    Shtessel,
}

/// A per-channel setting: one value for all channels, a list with one value per channel in
/// the order of `xi`, or a table keyed by channel name (`beta = { x = 0.5, arm_j1 = 2.0 }`),
/// whose channels not named keep their defaults.
///
/// The channels are \[P\]'s eight (`x, y, z, phi, theta, psi, eta1, eta2`) or a robot's
/// `6 + n` ([`crate::channel_names`]); [`PerChannel::resolve`] reads a setting against them.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(untagged))]
pub enum PerChannel<T> {
    /// The same value for every channel.
    All(T),
    /// One value per channel (as many entries as channels).
    Each(Vec<T>),
    /// Values by channel name; the channels not named keep their defaults.
    Named(BTreeMap<String, T>),
}

impl<T: Copy> PerChannel<T> {
    /// The eight values on \[P\]'s channels, or `None` if a list does not have 8 entries or
    /// the setting is a table (which needs defaults: [`PerChannel::resolve`]).
    pub fn values(&self) -> Option<[T; 8]> {
        match self {
            PerChannel::All(v) => Some([*v; 8]),
            PerChannel::Each(v) if v.len() == 8 => Some(std::array::from_fn(|i| v[i])),
            PerChannel::Each(_) | PerChannel::Named(_) => None,
        }
    }
}

impl<T: Copy + std::fmt::Display> PerChannel<T> {
    /// The values on the channels `names`, with `defaults[i]` (one per channel) where a table
    /// does not name channel `i`; or the errors of field `field`: a list whose length is not
    /// the number of channels, a table key that names no channel.
    pub fn resolve<S: AsRef<str>>(
        &self,
        field: &str,
        names: &[S],
        defaults: &[T],
    ) -> Result<Vec<T>, Vec<FieldError>> {
        assert_eq!(names.len(), defaults.len(), "one default per channel");
        match self {
            PerChannel::All(v) => Ok(vec![*v; names.len()]),
            PerChannel::Each(v) if v.len() == names.len() => Ok(v.clone()),
            PerChannel::Each(v) => Err(vec![FieldError::new(
                field,
                format!("{} entries", v.len()),
                length_rule(names),
            )]),
            PerChannel::Named(table) => {
                let mut out = defaults.to_vec();
                let mut errors = Vec::new();
                for (key, v) in table {
                    match names.iter().position(|n| n.as_ref() == key) {
                        Some(i) => out[i] = *v,
                        None => errors.push(FieldError::new(
                            format!("{field}.{key}"),
                            v,
                            format!("no channel \"{key}\" (channels: {})", joined(names)),
                        )),
                    }
                }
                if errors.is_empty() {
                    Ok(out)
                } else {
                    Err(errors)
                }
            }
        }
    }

    /// The entries written, each with its path below `field` (`field` for one value,
    /// `field[i]` for a list, `field.name` for a table) and its channel; a table's keys that
    /// name no channel are left out.
    fn entries<S: AsRef<str>>(&self, field: &str, names: &[S]) -> Vec<(String, usize, T)> {
        match self {
            PerChannel::All(v) => vec![(field.to_string(), 0, *v)],
            PerChannel::Each(v) => v
                .iter()
                .enumerate()
                .map(|(i, x)| (format!("{field}[{i}]"), i, *x))
                .collect(),
            PerChannel::Named(table) => table
                .iter()
                .filter_map(|(k, x)| {
                    let i = names.iter().position(|n| n.as_ref() == k)?;
                    Some((format!("{field}.{k}"), i, *x))
                })
                .collect(),
        }
    }

    /// The path of channel `i`'s entry below `field`: `field` for one value, `field[i]` for a
    /// list, `field.<name>` for a table.
    fn path<S: AsRef<str>>(&self, field: &str, i: usize, names: &[S]) -> String {
        match self {
            PerChannel::All(_) => field.to_string(),
            PerChannel::Each(_) => format!("{field}[{i}]"),
            PerChannel::Named(_) => format!("{field}.{}", names[i].as_ref()),
        }
    }
}

/// The channel names joined by `", "`.
fn joined<S: AsRef<str>>(names: &[S]) -> String {
    names
        .iter()
        .map(|n| n.as_ref())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Whether `names` are \[P\]'s eight channels.
fn is_paper<S: AsRef<str>>(names: &[S]) -> bool {
    names.len() == 8 && names.iter().zip(idx::NAMES).all(|(a, b)| a.as_ref() == b)
}

/// The rule a list of the wrong length breaks.
fn length_rule<S: AsRef<str>>(names: &[S]) -> String {
    if is_paper(names) {
        LENGTH_RULE.to_string()
    } else {
        format!(
            "this robot has {} channels: give one number, a list of {} (in the order {}) or a \
             table by channel name",
            names.len(),
            names.len(),
            joined(names)
        )
    }
}

/// The default of channel `i` of a setting whose \[P\] values are `paper`: \[P\]'s value
/// for the six base channels; for joint `k` (`i = 5 + k`, from 1) \[P\]'s value of joint
/// channel `min(k, 2)`.
///
/// **Choice:** \[P\]'s two joints are a shoulder and an elbow; a robot's first joint gets
/// the shoulder's gains and every further joint the elbow's (lighter links nearer the tip).
/// \[P\]'s robot (two joints) gets exactly \[P\]'s gains.
pub fn channel_default<T: Copy>(paper: &[T; 8], i: usize) -> T {
    if i < 6 {
        paper[i]
    } else {
        paper[5 + (i - 5).min(2)]
    }
}

/// [`channel_default`] for the `len` channels `0..len`.
fn defaults<T: Copy>(paper: &[T; 8], len: usize) -> Vec<T> {
    (0..len).map(|i| channel_default(paper, i)).collect()
}

/// The first `values.len()` entries of a vector of `N`, the rest from [`channel_default`]
/// (never evaluated: padding beyond the robot's channels).
fn padded<const N: usize>(values: &[f64], paper: &[f64; 8]) -> SVector<f64, N> {
    SVector::<f64, N>::from_fn(|i, _| {
        values
            .get(i)
            .copied()
            .unwrap_or_else(|| channel_default(paper, i))
    })
}

/// [`padded`] for integers.
fn padded_int<const N: usize>(values: &[u32], paper: &[u32; 8]) -> [u32; N] {
    std::array::from_fn(|i| {
        values
            .get(i)
            .copied()
            .unwrap_or_else(|| channel_default(paper, i))
    })
}

/// Default tilt limit of the thrust axis (rad), about 34 deg.
///
/// **Choice:** \[P\] gives none. 0.6 rad leaves `cos(0.6) 4 u_max = 33 N` of vertical thrust
/// for a weight of 20.6 N and is far above the tilts \[P\]'s trajectory needs (below 0.02 rad).
pub const DEFAULT_TILT_LIMIT: f64 = 0.6;
/// Default natural frequency of the roll/pitch command filter (rad/s), `control.md`.
pub const DEFAULT_FILTER_OMEGA_N: f64 = 20.0;
/// Default PD proportional gains `K_p` (s^-2).
///
/// **Choice:** critically damped pairs (`K_d = 2 sqrt(K_p)`), natural frequencies 1.5 rad/s
/// for position, 8 rad/s for roll and pitch (well inside the 20 rad/s command filter), 4 rad/s
/// for yaw and the joints.
pub const DEFAULT_PD_KP: [f64; 8] = [2.25, 2.25, 2.25, 64.0, 64.0, 16.0, 16.0, 16.0];
/// Default PD derivative gains `K_d` (s^-1); see [`DEFAULT_PD_KP`].
pub const DEFAULT_PD_KD: [f64; 8] = [3.0, 3.0, 3.0, 16.0, 16.0, 8.0, 8.0, 8.0];
/// Default switching gains `k` of the first-order terminal sliding mode (m/s^2, rad/s^2).
///
/// **Choice:** \[P\] gives none; about the size of the swapped square-root gains, enough to
/// dominate the payload disturbance of \[P\] section 4.2.
pub const DEFAULT_TSM_K: [f64; 8] = [0.5, 0.5, 1.0, 2.0, 2.0, 2.0, 5.0, 5.0];

/// The settings of one controller (a `[[controllers]]` table). Everything but `name` and `law`
/// is optional; the per-channel arrays override the named gain set. The nominal model is not
/// part of them: [`build_controller`] takes its parameters (a scenario file may name their
/// file, which `uam-config` reads).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct ControllerConfig {
    /// Name shown in traces and figures.
    pub name: String,
    /// The control law.
    pub law: LawKind,
    /// Reading of \[P\]'s printed `alpha`, `beta` (default `swapped`).
    #[cfg_attr(feature = "serde", serde(default))]
    pub gains: GainReading,
    /// Surface weights `w_i` of eq. (5) (> 0).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub w: Option<PerChannel<f64>>,
    /// Numerators `p_i` of `rho_i = p_i / q_i` (odd, positive).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub p: Option<PerChannel<i64>>,
    /// Denominators `q_i` (odd, positive; `1 < p_i / q_i < 2`).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub q: Option<PerChannel<i64>>,
    /// Integral gains `alpha_i` (> 0; ANTSTW: initial values).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub alpha: Option<PerChannel<f64>>,
    /// Square-root gains `beta_i` (> 0; ANTSTW: initial values).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub beta: Option<PerChannel<f64>>,
    /// `delta_1i` of eq. (18) (> 0; ANTSTW only).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub delta1: Option<PerChannel<f64>>,
    /// `delta_2i` of eq. (18) (> 0; ANTSTW only).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub delta2: Option<PerChannel<f64>>,
    /// `omega_1i` of eq. (18) (> 0; ANTSTW only; default 0.01).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub omega1: Option<PerChannel<f64>>,
    /// `omega_2i` of eq. (18) (> 0; ANTSTW only; default 0.01).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub omega2: Option<PerChannel<f64>>,
    /// Band `mu_i` read as "`s_i = 0`" (>= 0; ANTSTW only; default 1e-3).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub mu: Option<PerChannel<f64>>,
    /// Adaptation law (ANTSTW only; default `paper`).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub adaptation: Option<AdaptationKind>,
    /// Lowest `beta_i` of the `shtessel` adaptation (> 0, at most the initial `beta_i`;
    /// default: the initial `beta_i`).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub beta_floor: Option<PerChannel<f64>>,
    /// Lowest `alpha_i` of the `shtessel` adaptation (> 0, at most the initial `alpha_i`;
    /// default: the initial `alpha_i`).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub alpha_floor: Option<PerChannel<f64>>,
    /// Actuation mode (default `rotors`).
    #[cfg_attr(feature = "serde", serde(default))]
    pub actuation: ActuationMode,
    /// Natural frequency of the roll/pitch command filter, rad/s (> 0; default 20).
    #[cfg_attr(feature = "serde", serde(default = "default_filter_omega_n"))]
    pub filter_omega_n: f64,
    /// Largest tilt of the thrust axis from vertical, rad (in (0, pi/2); default 0.6).
    #[cfg_attr(feature = "serde", serde(default = "default_tilt_limit"))]
    pub tilt_limit: f64,
    /// PD proportional gains, s^-2 (> 0; PD only; default [`DEFAULT_PD_KP`]).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub kp: Option<PerChannel<f64>>,
    /// PD derivative gains, s^-1 (> 0; PD only; default [`DEFAULT_PD_KD`]).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub kd: Option<PerChannel<f64>>,
    /// Switching gains of the first-order terminal sliding mode (> 0; TSM only; default
    /// [`DEFAULT_TSM_K`]).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub k: Option<PerChannel<f64>>,
}

#[cfg(feature = "serde")]
fn default_filter_omega_n() -> f64 {
    DEFAULT_FILTER_OMEGA_N
}

#[cfg(feature = "serde")]
fn default_tilt_limit() -> f64 {
    DEFAULT_TILT_LIMIT
}

#[derive(Clone, Copy, PartialEq)]
enum Bound {
    Positive,
    NonNegative,
}

const LENGTH_RULE: &str = "must be one number or a list of 8 (one per channel, in the order of xi)";

/// Checks a real per-channel field on the channels `names` (`defaults`: the values of the
/// channels a table does not name); returns its values when present and resolved.
fn check_reals(
    e: &mut FieldErrors,
    field: &str,
    value: &Option<PerChannel<f64>>,
    bound: Bound,
    names: &[&str],
    defaults: &[f64],
) -> Option<Vec<f64>> {
    let pc = value.as_ref()?;
    let vals = resolved_or_report(e, field, pc, names, defaults)?;
    for (path, _, v) in pc.entries(field, names) {
        match bound {
            Bound::Positive => e.positive(path, v, ""),
            Bound::NonNegative => e.non_negative(path, v, ""),
        };
    }
    Some(vals)
}

/// `pc` resolved on `names`, or `None` with its errors recorded in `e`.
fn resolved_or_report<T: Copy + std::fmt::Display>(
    e: &mut FieldErrors,
    field: &str,
    pc: &PerChannel<T>,
    names: &[&str],
    defaults: &[T],
) -> Option<Vec<T>> {
    match pc.resolve(field, names, defaults) {
        Ok(v) => Some(v),
        Err(errors) => {
            for err in errors {
                e.push(err.field, err.value, err.rule);
            }
            None
        }
    }
}

/// Checks an odd positive integer per-channel field (`defaults` as in [`check_reals`]).
fn check_odd(
    e: &mut FieldErrors,
    field: &str,
    value: &Option<PerChannel<i64>>,
    names: &[&str],
    defaults: &[i64],
) -> Option<Vec<i64>> {
    let pc = value.as_ref()?;
    let vals = resolved_or_report(e, field, pc, names, defaults)?;
    for (path, _, v) in pc.entries(field, names) {
        if !(v > 0 && v % 2 == 1) {
            e.push(path, v, "must be an odd positive integer");
        }
    }
    Some(vals)
}

/// The names as `&str`.
fn as_strs<S: AsRef<str>>(names: &[S]) -> Vec<&str> {
    names.iter().map(|n| n.as_ref()).collect()
}

impl ControllerConfig {
    /// A configuration with every optional setting at its default.
    pub fn new(name: &str, law: LawKind) -> ControllerConfig {
        ControllerConfig {
            name: name.to_string(),
            law,
            gains: GainReading::default(),
            w: None,
            p: None,
            q: None,
            alpha: None,
            beta: None,
            delta1: None,
            delta2: None,
            omega1: None,
            omega2: None,
            mu: None,
            adaptation: None,
            beta_floor: None,
            alpha_floor: None,
            actuation: ActuationMode::default(),
            filter_omega_n: DEFAULT_FILTER_OMEGA_N,
            tilt_limit: DEFAULT_TILT_LIMIT,
            kp: None,
            kd: None,
            k: None,
        }
    }

    /// The gain set in force on \[P\]'s robot: \[P\]'s gains in the named reading, with the
    /// explicit settings laid over it (a setting that does not resolve is ignored here;
    /// [`Self::validate`] reports it).
    pub fn gain_set(&self) -> GainSet {
        self.gain_set_for(&idx::NAMES)
    }

    /// The gain set in force on the channels `names` (at most `N`; \[P\]'s eight, or a
    /// robot's [`crate::channel_names`]): each channel's default from \[P\]'s gains in the
    /// named reading ([`channel_default`]), the explicit settings laid over it (a setting
    /// that does not resolve is ignored here; [`Self::validate_for`] reports it). Entries
    /// beyond the channels are padding, never evaluated.
    pub fn gain_set_for<const N: usize, S: AsRef<str>>(&self, names: &[S]) -> GainSet<N> {
        let names = as_strs(names);
        let paper = GainSet::paper(self.gains);
        let arr = |v: &Vector8| -> [f64; 8] { std::array::from_fn(|i| v[i]) };
        let real = |o: &Option<PerChannel<f64>>, d: &Vector8| -> SVector<f64, N> {
            padded(&resolved(o, "", &names, &arr(d)), &arr(d))
        };
        let int = |o: &Option<PerChannel<i64>>, d: &[u32; 8]| -> [u32; N] {
            let d64 = d.map(i64::from);
            let v: Vec<u32> = resolved(o, "", &names, &d64)
                .into_iter()
                .map(|x| x.clamp(1, u32::MAX as i64) as u32)
                .collect();
            padded_int(&v, d)
        };
        GainSet {
            w: real(&self.w, &paper.w),
            p: int(&self.p, &paper.p),
            q: int(&self.q, &paper.q),
            twisting: SuperTwistingGains {
                beta: real(&self.beta, &paper.twisting.beta),
                alpha: real(&self.alpha, &paper.twisting.alpha),
            },
            delta1: real(&self.delta1, &paper.delta1),
            delta2: real(&self.delta2, &paper.delta2),
            omega1: real(&self.omega1, &paper.omega1),
            omega2: real(&self.omega2, &paper.omega2),
        }
    }

    /// The band `mu` in force (default 1e-3 on every channel).
    pub fn band(&self) -> Vector8 {
        self.band_for(&idx::NAMES)
    }

    /// [`Self::band`] on the channels `names` (at most `N`).
    pub fn band_for<const N: usize, S: AsRef<str>>(&self, names: &[S]) -> SVector<f64, N> {
        self.per_channel_for(&self.mu, names, &[DEFAULT_MU; 8])
    }

    /// A real per-channel setting on the channels `names` (at most `N`), with the defaults
    /// [`channel_default`] of `paper` where it is not set or does not resolve.
    fn per_channel_for<const N: usize, S: AsRef<str>>(
        &self,
        value: &Option<PerChannel<f64>>,
        names: &[S],
        paper: &[f64; 8],
    ) -> SVector<f64, N> {
        let names = as_strs(names);
        padded(&resolved(value, "", &names, paper), paper)
    }

    /// The adaptation law in force (ANTSTW; `Constant` for the other laws).
    pub fn adaptation_law(&self) -> Adaptation {
        self.adaptation_law_for(&idx::NAMES)
    }

    /// [`Self::adaptation_law`] on the channels `names` (at most `N`).
    pub fn adaptation_law_for<const N: usize, S: AsRef<str>>(&self, names: &[S]) -> Adaptation<N> {
        if self.law != LawKind::Antstw {
            return Adaptation::Constant;
        }
        let g: GainSet<N> = self.gain_set_for(names);
        let rates = g.rates(self.band_for(names));
        match self.adaptation.unwrap_or_default() {
            AdaptationKind::Paper => Adaptation::Paper(rates),
            AdaptationKind::Shtessel => {
                let names = as_strs(names);
                let floor = |o: &Option<PerChannel<f64>>, d: SVector<f64, N>| {
                    let dv: Vec<f64> = d.iter().take(names.len()).copied().collect();
                    match o.as_ref().map(|pc| pc.resolve("", &names, &dv)) {
                        Some(Ok(v)) => {
                            SVector::<f64, N>::from_fn(|i, _| v.get(i).copied().unwrap_or(d[i]))
                        }
                        _ => d,
                    }
                };
                Adaptation::Shtessel {
                    rates,
                    beta_floor: floor(&self.beta_floor, g.twisting.beta),
                    alpha_floor: floor(&self.alpha_floor, g.twisting.alpha),
                }
            }
        }
    }

    /// Every rule the settings must obey on \[P\]'s robot, all errors at once (empty when
    /// valid). Paths are relative to the table (the caller prefixes `controllers[i].`).
    pub fn validate(&self) -> Vec<FieldError> {
        self.validate_for(&idx::NAMES)
    }

    /// Every rule the settings must obey on the channels `names` (\[P\]'s eight, or a
    /// robot's [`crate::channel_names`]): [`Self::validate`]'s rules, with lists of one
    /// entry per channel and tables keyed by these names.
    pub fn validate_for<S: AsRef<str>>(&self, names: &[S]) -> Vec<FieldError> {
        let names = as_strs(names);
        let names = names.as_slice();
        let mut e = FieldErrors::new();
        if self.name.trim().is_empty() {
            e.push("name", format!("{:?}", self.name), "must not be empty");
        }
        self.surface_errors(&mut e, names);
        self.twisting_errors(&mut e, names);
        self.adaptation_errors(&mut e, names);
        self.floor_errors(&mut e, names);
        // Actuation.
        e.positive("filter_omega_n", self.filter_omega_n, "rad/s");
        if !(self.tilt_limit > 0.0 && self.tilt_limit < std::f64::consts::FRAC_PI_2) {
            e.push("tilt_limit", self.tilt_limit, "must lie in (0, pi/2) rad");
        }
        // Baselines.
        let law = self.law;
        for (f, v, used, by, paper) in [
            ("kp", &self.kp, law == LawKind::Pd, "pd", &DEFAULT_PD_KP),
            ("kd", &self.kd, law == LawKind::Pd, "pd", &DEFAULT_PD_KD),
            ("k", &self.k, law == LawKind::Tsm, "tsm", &DEFAULT_TSM_K),
        ] {
            let d = defaults(paper, names.len());
            check_reals(&mut e, f, v, Bound::Positive, names, &d);
            if v.is_some() && !used {
                self.not_for(&mut e, f, by);
            }
        }
        e.into_vec()
    }

    /// The error of a field set for a law that does not use it (`used_by`: the laws that do).
    fn not_for(&self, e: &mut FieldErrors, field: &str, used_by: &str) {
        e.push(
            field,
            "(set)",
            format!(
                "is not used by law = \"{}\" (only by {used_by})",
                self.law.as_str()
            ),
        );
    }

    /// The sliding surface's settings (eq. 5): `w` positive, `p` and `q` odd with
    /// `1 < p/q < 2` per channel, and only for the laws with a surface.
    fn surface_errors(&self, e: &mut FieldErrors, names: &[&str]) {
        let surface_law = matches!(self.law, LawKind::Ntstw | LawKind::Antstw | LawKind::Tsm);
        let g = GainSet::paper(self.gains);
        let w_paper: [f64; 8] = std::array::from_fn(|i| g.w[i]);
        let (p_paper, q_paper) = (
            defaults(&g.p.map(i64::from), names.len()),
            defaults(&g.q.map(i64::from), names.len()),
        );
        let wd = defaults(&w_paper, names.len());
        check_reals(e, "w", &self.w, Bound::Positive, names, &wd);
        let p = check_odd(e, "p", &self.p, names, &p_paper);
        let q = check_odd(e, "q", &self.q, names, &q_paper);
        for (f, set) in [
            ("w", self.w.is_some()),
            ("p", self.p.is_some()),
            ("q", self.q.is_some()),
        ] {
            if set && !surface_law {
                self.not_for(e, f, "ntstw, antstw, tsm");
            }
        }
        let lists_ok = (self.p.is_none() || p.is_some()) && (self.q.is_none() || q.is_some());
        if (self.p.is_some() || self.q.is_some()) && lists_ok {
            let p = p.unwrap_or(p_paper);
            let q = q.unwrap_or(q_paper);
            self.rho_errors(e, &p, &q, names);
        }
    }

    /// `rho = p/q` in (1, 2) per channel, for the `p` and `q` that passed their own checks
    /// (the defaults where not set); a setting given as one value for all channels is
    /// reported once.
    fn rho_errors(&self, e: &mut FieldErrors, p: &[i64], q: &[i64], names: &[&str]) {
        let mut reported = false;
        for i in 0..names.len() {
            if p[i] <= 0 || q[i] <= 0 || p[i] % 2 == 0 || q[i] % 2 == 0 {
                continue; // already reported
            }
            let rho = p[i] as f64 / q[i] as f64;
            if !(rho > 1.0 && rho < 2.0) {
                let (field, pc) = match (&self.q, &self.p) {
                    (Some(pc), _) => ("q", pc),
                    (None, Some(pc)) => ("p", pc),
                    (None, None) => unreachable!(),
                };
                if reported && matches!(pc, PerChannel::All(_)) {
                    continue;
                }
                reported = true;
                e.push(
                    pc.path(field, i, names),
                    format!("p/q = {}/{}", p[i], q[i]),
                    format!("gives rho = {rho:.4}, which must lie in (1, 2)"),
                );
            }
        }
    }

    /// The super-twisting gains `alpha` and `beta` (eq. 9): positive, only for NTSTW and
    /// ANTSTW.
    fn twisting_errors(&self, e: &mut FieldErrors, names: &[&str]) {
        let twisting_law = matches!(self.law, LawKind::Ntstw | LawKind::Antstw);
        let g = GainSet::paper(self.gains);
        let ad = self.real_defaults(&g.twisting.alpha, names);
        let bd = self.real_defaults(&g.twisting.beta, names);
        check_reals(e, "alpha", &self.alpha, Bound::Positive, names, &ad);
        check_reals(e, "beta", &self.beta, Bound::Positive, names, &bd);
        for (f, set) in [
            ("alpha", self.alpha.is_some()),
            ("beta", self.beta.is_some()),
        ] {
            if set && !twisting_law {
                self.not_for(e, f, "ntstw, antstw");
            }
        }
    }

    /// The defaults on `names` of a setting whose \[P\] values are `paper`.
    fn real_defaults(&self, paper: &Vector8, names: &[&str]) -> Vec<f64> {
        defaults(&std::array::from_fn(|i| paper[i]), names.len())
    }

    /// The adaptation's settings (eqs. 16-18): positive rates and bounds, `mu` not
    /// negative, only for ANTSTW.
    fn adaptation_errors(&self, e: &mut FieldErrors, names: &[&str]) {
        let adaptive = self.law == LawKind::Antstw;
        let g = GainSet::paper(self.gains);
        for (f, v, bound, paper) in [
            ("delta1", &self.delta1, Bound::Positive, g.delta1),
            ("delta2", &self.delta2, Bound::Positive, g.delta2),
            ("omega1", &self.omega1, Bound::Positive, g.omega1),
            ("omega2", &self.omega2, Bound::Positive, g.omega2),
            (
                "mu",
                &self.mu,
                Bound::NonNegative,
                Vector8::from_element(DEFAULT_MU),
            ),
        ] {
            let d = self.real_defaults(&paper, names);
            check_reals(e, f, v, bound, names, &d);
            if v.is_some() && !adaptive {
                self.not_for(e, f, "antstw");
            }
        }
        if let Some(a) = self.adaptation {
            if !adaptive {
                e.push(
                    "adaptation",
                    format!("{a:?}").to_lowercase(),
                    format!(
                        "is not used by law = \"{}\" (only by antstw)",
                        self.law.as_str()
                    ),
                );
            }
        }
    }

    /// The floors of the gain-lowering adaptation: positive, not above the initial gains,
    /// only for ANTSTW with `adaptation = "shtessel"`.
    fn floor_errors(&self, e: &mut FieldErrors, names: &[&str]) {
        let adaptive = self.law == LawKind::Antstw;
        let shtessel = adaptive && self.adaptation == Some(AdaptationKind::Shtessel);
        let g: GainSet<MAX_DOF> = self.gain_set_for(names);
        for (f, v, init) in [
            ("beta_floor", &self.beta_floor, g.twisting.beta),
            ("alpha_floor", &self.alpha_floor, g.twisting.alpha),
        ] {
            let before = e.len();
            let init: Vec<f64> = init.iter().take(names.len()).copied().collect();
            let vals = check_reals(e, f, v, Bound::Positive, names, &init);
            if v.is_some() && !shtessel {
                e.push(
                    f,
                    "(set)",
                    "is only used by law = \"antstw\" with adaptation = \"shtessel\"",
                );
            }
            if let (Some(vals), Some(pc), true) = (vals, v, e.len() == before) {
                for i in 0..names.len() {
                    if vals[i] > init[i] {
                        e.push(
                            pc.path(f, i, names),
                            vals[i],
                            format!(
                                "must not exceed the initial gain of channel {} ({})",
                                names[i], init[i]
                            ),
                        );
                        if matches!(pc, PerChannel::All(_)) {
                            break;
                        }
                    }
                }
            }
        }
    }
}

/// `value` resolved on `names` with the defaults [`channel_default`] of `paper`; the
/// defaults where it is not set or does not resolve.
fn resolved<T: Copy + std::fmt::Display>(
    value: &Option<PerChannel<T>>,
    field: &str,
    names: &[&str],
    paper: &[T; 8],
) -> Vec<T> {
    let d = defaults(paper, names.len());
    match value.as_ref().map(|pc| pc.resolve(field, names, &d)) {
        Some(Ok(v)) => v,
        _ => d,
    }
}

/// A controller configuration that cannot be built: every rule it breaks.
#[derive(Debug, Clone, PartialEq)]
pub struct InvalidController {
    /// The broken rules, with paths relative to the controller's table.
    pub errors: Vec<FieldError>,
}

impl std::fmt::Display for InvalidController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "invalid controller settings: ")?;
        for (i, e) in self.errors.iter().enumerate() {
            if i > 0 {
                write!(f, "; ")?;
            }
            write!(f, "{e}")?;
        }
        Ok(())
    }
}

impl std::error::Error for InvalidController {}

/// Builds the controller of `cfg` with its own nominal model of `nominal` (no payload), run
/// every `period` (s); the settings are checked first ([`ControllerConfig::validate`]) and
/// every broken rule returned.
pub fn build_controller(
    cfg: &ControllerConfig,
    nominal: &Params,
    period: f64,
) -> Result<Box<dyn Controller>, InvalidController> {
    let mut e = FieldErrors::new();
    e.positive("period", period, "s");
    let mut errors = cfg.validate();
    errors.extend(e.into_vec());
    if !errors.is_empty() {
        return Err(InvalidController { errors });
    }
    let model = Model::new(nominal);
    let alloc = Allocation::new(
        cfg.actuation,
        nominal,
        cfg.filter_omega_n,
        cfg.tilt_limit,
        period,
    );
    let g = cfg.gain_set();
    let name = cfg.name.as_str();
    let per = |o: &Option<PerChannel<f64>>, d: [f64; 8]| cfg.per_channel_for(o, &idx::NAMES, &d);
    Ok(match cfg.law {
        LawKind::Ntstw | LawKind::Antstw => {
            let law = Ntstw::new(g.surface(), g.twisting, cfg.adaptation_law(), period);
            Box::new(ModelController::new(name, model, law, alloc))
        }
        LawKind::Pd => {
            let law = Pd {
                kp: per(&cfg.kp, DEFAULT_PD_KP),
                kd: per(&cfg.kd, DEFAULT_PD_KD),
            };
            Box::new(ModelController::new(name, model, law, alloc))
        }
        LawKind::Tsm => {
            let law = Tsm {
                surface: g.surface(),
                k: per(&cfg.k, DEFAULT_TSM_K),
            };
            Box::new(ModelController::new(name, model, law, alloc))
        }
    })
}

/// Builds the controller of `cfg` for any robot: the law on the `6 + n` channels of
/// `nominal` (named by [`crate::channel_names`]; outputs in that order), with `nominal` as
/// its model, run every `period` (s). The settings are checked on the robot's channels first
/// ([`ControllerConfig::validate_for`]: lists of `6 + n` entries, tables keyed by channel
/// name) and every broken rule returned.
///
/// `actuation = "generalized"` applies `U = M v + h` as it is ([`RobotActuation::Generalized`]);
/// `actuation = "rotors"` (the default) commands thrusts and joint torques by the layout's
/// class ([`RobotActuation::Rotors`]): a layout that cannot be allocated is an error of
/// field `actuation` naming its rank.
pub fn build_robot_controller(
    cfg: &ControllerConfig,
    nominal: &RobotModel,
    period: f64,
) -> Result<Box<dyn RobotController>, InvalidController> {
    let names = crate::robot::channel_names(nominal);
    let mut e = FieldErrors::new();
    e.positive("period", period, "s");
    let mut errors = cfg.validate_for(&names);
    errors.extend(e.into_vec());
    let actuation = match robot_actuation(cfg, nominal, period) {
        Ok(a) => Some(a),
        Err(err) => {
            errors.push(err);
            None
        }
    };
    let Some(actuation) = actuation.filter(|_| errors.is_empty()) else {
        return Err(InvalidController { errors });
    };
    let model = nominal.clone();
    let name = cfg.name.as_str();
    let g: GainSet<MAX_DOF> = cfg.gain_set_for(&names);
    let per = |o: &Option<PerChannel<f64>>, d: [f64; 8]| cfg.per_channel_for(o, &names, &d);
    Ok(match cfg.law {
        LawKind::Ntstw | LawKind::Antstw => {
            let law = Ntstw::new(
                g.surface(),
                g.twisting,
                cfg.adaptation_law_for(&names),
                period,
            );
            Box::new(RobotModelController::new(name, model, law, actuation))
        }
        LawKind::Pd => {
            let law = Pd {
                kp: per(&cfg.kp, DEFAULT_PD_KP),
                kd: per(&cfg.kd, DEFAULT_PD_KD),
            };
            Box::new(RobotModelController::new(name, model, law, actuation))
        }
        LawKind::Tsm => {
            let law = Tsm {
                surface: g.surface(),
                k: per(&cfg.k, DEFAULT_TSM_K),
            };
            Box::new(RobotModelController::new(name, model, law, actuation))
        }
    })
}

/// The actuation of `cfg` on the robot `nominal`, or the error of field `actuation`.
fn robot_actuation(
    cfg: &ControllerConfig,
    nominal: &RobotModel,
    period: f64,
) -> Result<RobotActuation, FieldError> {
    match cfg.actuation {
        ActuationMode::Generalized => Ok(RobotActuation::Generalized(Box::new(ActuatorMap::new(
            nominal,
        )))),
        ActuationMode::Rotors => {
            RotorActuation::new(nominal, cfg.filter_omega_n, cfg.tilt_limit, period)
                .map(|r| RobotActuation::Rotors(Box::new(r)))
                .map_err(|e| FieldError::new("actuation", "rotors", e.to_string()))
        }
    }
}
