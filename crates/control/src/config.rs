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
use crate::gains::{GainReading, GainSet, DEFAULT_MU};
use crate::ntstw::{Adaptation, Ntstw};
use crate::Controller;
use uam_field::{FieldError, FieldErrors};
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

/// A per-channel setting: one value for all eight channels, or a list of eight in the order
/// of `xi`.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(untagged))]
pub enum PerChannel<T> {
    /// The same value for every channel.
    All(T),
    /// One value per channel (must have 8 entries).
    Each(Vec<T>),
}

impl<T: Copy> PerChannel<T> {
    /// The eight values, or `None` if the list does not have 8 entries.
    pub fn values(&self) -> Option<[T; 8]> {
        match self {
            PerChannel::All(v) => Some([*v; 8]),
            PerChannel::Each(v) if v.len() == 8 => Some(std::array::from_fn(|i| v[i])),
            PerChannel::Each(_) => None,
        }
    }

    /// The path of entry `i` below `field`: `field[i]` for a list, `field` for one value.
    fn path(&self, field: &str, i: usize) -> String {
        match self {
            PerChannel::All(_) => field.to_string(),
            PerChannel::Each(_) => format!("{field}[{i}]"),
        }
    }
}

fn v8(a: [f64; 8]) -> Vector8 {
    Vector8::from_column_slice(&a)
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

/// The eight values of a per-channel field, or `None` (recorded in `e`) for a list that does
/// not have 8 entries.
fn values_of<T: Copy>(e: &mut FieldErrors, field: &str, pc: &PerChannel<T>) -> Option<[T; 8]> {
    let vals = pc.values();
    if let (None, PerChannel::Each(v)) = (&vals, pc) {
        e.push(field, format!("{} entries", v.len()), LENGTH_RULE);
    }
    vals
}

/// The entries written: one for a single value, eight for a list.
fn written<T>(pc: &PerChannel<T>) -> usize {
    if matches!(pc, PerChannel::All(_)) {
        1
    } else {
        8
    }
}

/// Checks a real per-channel field; returns its values when present and of the right length.
fn check_reals(
    e: &mut FieldErrors,
    field: &str,
    value: &Option<PerChannel<f64>>,
    bound: Bound,
) -> Option<[f64; 8]> {
    let pc = value.as_ref()?;
    let vals = values_of(e, field, pc)?;
    for (i, v) in vals.iter().enumerate().take(written(pc)) {
        match bound {
            Bound::Positive => e.positive(pc.path(field, i), *v, ""),
            Bound::NonNegative => e.non_negative(pc.path(field, i), *v, ""),
        };
    }
    Some(vals)
}

/// Checks an odd positive integer per-channel field.
fn check_odd(
    e: &mut FieldErrors,
    field: &str,
    value: &Option<PerChannel<i64>>,
) -> Option<[i64; 8]> {
    let pc = value.as_ref()?;
    let vals = values_of(e, field, pc)?;
    for (i, v) in vals.iter().enumerate().take(written(pc)) {
        if !(*v > 0 && v % 2 == 1) {
            e.push(pc.path(field, i), v, "must be an odd positive integer");
        }
    }
    Some(vals)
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

    /// The gain set in force: \[P\]'s gains in the named reading, with the explicit arrays laid
    /// over it (an override of the wrong length is ignored here; [`Self::validate`] reports it).
    pub fn gain_set(&self) -> GainSet {
        let mut g = GainSet::paper(self.gains);
        let real = |o: &Option<PerChannel<f64>>, d: &mut Vector8| {
            if let Some(v) = o.as_ref().and_then(|p| p.values()) {
                *d = v8(v);
            }
        };
        real(&self.w, &mut g.w);
        real(&self.alpha, &mut g.twisting.alpha);
        real(&self.beta, &mut g.twisting.beta);
        real(&self.delta1, &mut g.delta1);
        real(&self.delta2, &mut g.delta2);
        real(&self.omega1, &mut g.omega1);
        real(&self.omega2, &mut g.omega2);
        let int = |o: &Option<PerChannel<i64>>, d: &mut [u32; 8]| {
            if let Some(v) = o.as_ref().and_then(|p| p.values()) {
                *d = v.map(|x| x.clamp(1, u32::MAX as i64) as u32);
            }
        };
        int(&self.p, &mut g.p);
        int(&self.q, &mut g.q);
        g
    }

    /// The band `mu` in force (default 1e-3 on every channel).
    pub fn band(&self) -> Vector8 {
        self.mu
            .as_ref()
            .and_then(|p| p.values())
            .map(v8)
            .unwrap_or(Vector8::from_element(DEFAULT_MU))
    }

    /// The adaptation law in force (ANTSTW; `Constant` for the other laws).
    pub fn adaptation_law(&self) -> Adaptation {
        if self.law != LawKind::Antstw {
            return Adaptation::Constant;
        }
        let g = self.gain_set();
        let rates = g.rates(self.band());
        match self.adaptation.unwrap_or_default() {
            AdaptationKind::Paper => Adaptation::Paper(rates),
            AdaptationKind::Shtessel => {
                let floor = |o: &Option<PerChannel<f64>>, d: Vector8| {
                    o.as_ref().and_then(|p| p.values()).map(v8).unwrap_or(d)
                };
                Adaptation::Shtessel {
                    rates,
                    beta_floor: floor(&self.beta_floor, g.twisting.beta),
                    alpha_floor: floor(&self.alpha_floor, g.twisting.alpha),
                }
            }
        }
    }

    /// Every rule the settings must obey, all errors at once (empty when valid). Paths are
    /// relative to the table (the caller prefixes `controllers[i].`).
    pub fn validate(&self) -> Vec<FieldError> {
        let mut e = FieldErrors::new();
        if self.name.trim().is_empty() {
            e.push("name", format!("{:?}", self.name), "must not be empty");
        }
        self.surface_errors(&mut e);
        self.twisting_errors(&mut e);
        self.adaptation_errors(&mut e);
        self.floor_errors(&mut e);
        // Actuation.
        e.positive("filter_omega_n", self.filter_omega_n, "rad/s");
        if !(self.tilt_limit > 0.0 && self.tilt_limit < std::f64::consts::FRAC_PI_2) {
            e.push("tilt_limit", self.tilt_limit, "must lie in (0, pi/2) rad");
        }
        // Baselines.
        let law = self.law;
        for (f, v, used, by) in [
            ("kp", &self.kp, law == LawKind::Pd, "pd"),
            ("kd", &self.kd, law == LawKind::Pd, "pd"),
            ("k", &self.k, law == LawKind::Tsm, "tsm"),
        ] {
            check_reals(&mut e, f, v, Bound::Positive);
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
    fn surface_errors(&self, e: &mut FieldErrors) {
        let surface_law = matches!(self.law, LawKind::Ntstw | LawKind::Antstw | LawKind::Tsm);
        check_reals(e, "w", &self.w, Bound::Positive);
        let p = check_odd(e, "p", &self.p);
        let q = check_odd(e, "q", &self.q);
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
            self.rho_errors(e, p, q);
        }
    }

    /// `rho = p/q` in (1, 2) per channel, for the `p` and `q` that passed their own checks
    /// (the paper's where not set); a list given as one value for all channels is reported
    /// once.
    fn rho_errors(&self, e: &mut FieldErrors, p: Option<[i64; 8]>, q: Option<[i64; 8]>) {
        let g = GainSet::paper(self.gains);
        let p = p.unwrap_or(g.p.map(i64::from));
        let q = q.unwrap_or(g.q.map(i64::from));
        let mut reported = false;
        for i in 0..8 {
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
                    pc.path(field, i),
                    format!("p/q = {}/{}", p[i], q[i]),
                    format!("gives rho = {rho:.4}, which must lie in (1, 2)"),
                );
            }
        }
    }

    /// The super-twisting gains `alpha` and `beta` (eq. 9): positive, only for NTSTW and
    /// ANTSTW.
    fn twisting_errors(&self, e: &mut FieldErrors) {
        let twisting_law = matches!(self.law, LawKind::Ntstw | LawKind::Antstw);
        check_reals(e, "alpha", &self.alpha, Bound::Positive);
        check_reals(e, "beta", &self.beta, Bound::Positive);
        for (f, set) in [
            ("alpha", self.alpha.is_some()),
            ("beta", self.beta.is_some()),
        ] {
            if set && !twisting_law {
                self.not_for(e, f, "ntstw, antstw");
            }
        }
    }

    /// The adaptation's settings (eqs. 16-18): positive rates and bounds, `mu` not
    /// negative, only for ANTSTW.
    fn adaptation_errors(&self, e: &mut FieldErrors) {
        let adaptive = self.law == LawKind::Antstw;
        for (f, v, bound) in [
            ("delta1", &self.delta1, Bound::Positive),
            ("delta2", &self.delta2, Bound::Positive),
            ("omega1", &self.omega1, Bound::Positive),
            ("omega2", &self.omega2, Bound::Positive),
            ("mu", &self.mu, Bound::NonNegative),
        ] {
            check_reals(e, f, v, bound);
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
    fn floor_errors(&self, e: &mut FieldErrors) {
        let adaptive = self.law == LawKind::Antstw;
        let shtessel = adaptive && self.adaptation == Some(AdaptationKind::Shtessel);
        let g = self.gain_set();
        for (f, v, init) in [
            ("beta_floor", &self.beta_floor, g.twisting.beta),
            ("alpha_floor", &self.alpha_floor, g.twisting.alpha),
        ] {
            let before = e.len();
            let vals = check_reals(e, f, v, Bound::Positive);
            if v.is_some() && !shtessel {
                e.push(
                    f,
                    "(set)",
                    "is only used by law = \"antstw\" with adaptation = \"shtessel\"",
                );
            }
            if let (Some(vals), Some(pc), true) = (vals, v, e.len() == before) {
                for i in 0..8 {
                    if vals[i] > init[i] {
                        e.push(
                            pc.path(f, i),
                            vals[i],
                            format!(
                                "must not exceed the initial gain of channel {} ({})",
                                idx::NAMES[i],
                                init[i]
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
    let per = |o: &Option<PerChannel<f64>>, d: [f64; 8]| {
        v8(o.as_ref().and_then(|p| p.values()).unwrap_or(d))
    };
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
