//! The metrics of `scenarios.md`, computed from a [`Trace`] sampled at the control period.
//!
//! Integrals use the rectangle rule at the control period `T_s` (the inputs are held over
//! each period, so for the effort and the inputs this is exact). Errors are the *true*
//! tracking errors `e = xi - xi_d` of the plant's state against the reference the controller
//! tracked ([`Trace::true_error`]; in the `rotors` mode, roll and pitch against the filtered
//! tilt set-points), not the errors the controller saw through measurement noise and bias;
//! "position" is the norm of the x, y, z errors.

use crate::robot_trace::RobotTrace;
use crate::run::RunStatus;
use crate::trace::Trace;
use std::collections::BTreeMap;
use uam_field::{FieldError, FieldErrors};
use uam_model::idx;

/// A time window over which metrics are taken again.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Window {
    /// Name, used as the key in `metrics.json`.
    pub name: String,
    /// Start (s).
    pub start: f64,
    /// End (s).
    pub end: f64,
}

/// The `[metrics]` table of a scenario.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct MetricsConfig {
    /// Windows beside the whole run (default: `transition` [40, 45] s, `payload` [50, 60] s).
    #[cfg_attr(feature = "serde", serde(default = "default_windows"))]
    pub windows: Vec<Window>,
    /// Settling band for positions (m).
    #[cfg_attr(feature = "serde", serde(default = "default_band_position"))]
    pub settling_band_position: f64,
    /// Settling band for angles (deg).
    #[cfg_attr(feature = "serde", serde(default = "default_band_angle"))]
    pub settling_band_angle_deg: f64,
    /// Cutoff of the chattering power share (Hz).
    #[cfg_attr(feature = "serde", serde(default = "default_cutoff"))]
    pub chatter_cutoff_hz: f64,
}

fn default_windows() -> Vec<Window> {
    vec![
        Window {
            name: "transition".into(),
            start: 40.0,
            end: 45.0,
        },
        Window {
            name: "payload".into(),
            start: 50.0,
            end: 60.0,
        },
    ]
}
fn default_band_position() -> f64 {
    0.02
}
fn default_band_angle() -> f64 {
    1.0
}
fn default_cutoff() -> f64 {
    5.0
}

impl Default for MetricsConfig {
    fn default() -> Self {
        MetricsConfig {
            windows: default_windows(),
            settling_band_position: default_band_position(),
            settling_band_angle_deg: default_band_angle(),
            chatter_cutoff_hz: default_cutoff(),
        }
    }
}

impl MetricsConfig {
    /// Every broken rule, paths relative to `[metrics]`; `duration` of the run (s).
    pub fn validate(&self, duration: f64) -> Vec<FieldError> {
        let mut e = FieldErrors::new();
        for (i, w) in self.windows.iter().enumerate() {
            if !(w.start.is_finite()
                && w.end.is_finite()
                && w.start >= 0.0
                && w.end > w.start
                && w.end <= duration)
            {
                e.push(
                    format!("windows[{i}]"),
                    format!("[{}, {}]", w.start, w.end),
                    format!("must satisfy 0 <= start < end <= duration = {duration} s"),
                );
            }
            if w.name.is_empty()
                || w.name == "full"
                || self.windows[..i].iter().any(|o| o.name == w.name)
            {
                e.push(
                    format!("windows[{i}].name"),
                    format!("{:?}", w.name),
                    "must be a non-empty name other than \"full\", unique",
                );
            }
        }
        for (name, v) in [
            ("settling_band_position", self.settling_band_position),
            ("settling_band_angle_deg", self.settling_band_angle_deg),
            ("chatter_cutoff_hz", self.chatter_cutoff_hz),
        ] {
            if !(v.is_finite() && v > 0.0) {
                e.push(name, format!("{v}"), "must be a finite number > 0");
            }
        }
        e.into_vec()
    }
}

/// Error metrics of one channel over one window.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ErrorMetrics {
    /// Root mean square error (m or rad).
    pub rmse: f64,
    /// Integral of `|e|` (m s or rad s).
    pub iae: f64,
    /// Integral of `t |e|` (m s^2 or rad s^2).
    pub itae: f64,
    /// Largest `|e|` (m or rad).
    pub max_abs: f64,
}

/// Chattering of one input.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Chattering {
    /// Total variation per second, `sum |f(k) - f(k-1)| / T` (N/s or N m/s).
    pub total_variation_per_s: f64,
    /// Share of the signal's power (mean removed) above the cutoff frequency.
    pub hf_power_share: f64,
}

/// Metrics over one window: per channel (`x` .. `eta2`) and `position`.
pub type WindowMetrics = BTreeMap<String, ErrorMetrics>;

/// Every metric of `scenarios.md` for one run.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Metrics {
    /// How the run ended.
    pub status: RunStatus,
    /// Time covered by the trace (s).
    pub duration: f64,
    /// Over the whole run, then each window, by name (`full`, `transition`, ...).
    pub windows: BTreeMap<String, WindowMetrics>,
    /// Settling time per channel and `position` (s): after it `|e|` stays in the band;
    /// `None` if it never settles.
    pub settling_time: BTreeMap<String, Option<f64>>,
    /// Control effort `integral |f_j|^2 dt` per input (N^2 s, N^2 m^2 s).
    pub effort: BTreeMap<String, f64>,
    /// Chattering per input.
    pub chattering: BTreeMap<String, Chattering>,
    /// Time with any actuator at its limit (s).
    pub time_at_limit: f64,
    /// Final gains `beta`, `alpha` per channel (the adapted ones for ANTSTW).
    pub final_beta: Vec<f64>,
    /// Final `alpha`.
    pub final_alpha: Vec<f64>,
}

/// Names of the six inputs.
pub const INPUT_NAMES: [&str; 6] = ["u1", "u2", "u3", "u4", "tau1", "tau2"];

fn error_metrics(t: &[f64], e: &[f64], dt: f64) -> ErrorMetrics {
    if e.is_empty() {
        return ErrorMetrics::default();
    }
    let mut m = ErrorMetrics::default();
    let mut sq = 0.0;
    for (ti, ei) in t.iter().zip(e) {
        let a = ei.abs();
        sq += a * a;
        m.iae += a * dt;
        m.itae += ti * a * dt;
        // `f64::max` without its NaN handling, which a compare and select gives here: a NaN
        // `a` keeps the maximum, as `max` does, and `max_abs` is never NaN or `-0`.
        m.max_abs = if a > m.max_abs { a } else { m.max_abs };
    }
    m.rmse = (sq / e.len() as f64).sqrt();
    m
}

/// Settling time: the first time after which `|e| <= band` for good.
fn settling(t: &[f64], e: &[f64], band: f64) -> Option<f64> {
    let last_out = e.iter().rposition(|v| !(v.abs() <= band));
    match last_out {
        None => t.first().copied(),
        Some(i) if i + 1 < t.len() => Some(t[i + 1]),
        Some(_) => None,
    }
}

/// What an iterative radix-2 FFT of one length needs beside the data: the pairs that the
/// bit-reversal permutation swaps, and the twiddle factors of every stage.
///
/// The twiddles of a stage of length `len` are the values `(c_k, s_k)`, `k < len / 2`, of the
/// recurrence `c_0 = 1`, `s_0 = 0`, `c_(k+1) = c_k cos(a) - s_k sin(a)`,
/// `s_(k+1) = c_k sin(a) + s_k cos(a)`, `a = -2 pi / len`: computed once here, rather than
/// again in every block of the stage, they are the same numbers, bit for bit.
#[derive(Debug, Clone)]
struct FftPlan {
    /// Length (a power of two).
    n: usize,
    /// Index pairs `(i, j)`, `i < j`, swapped by the bit-reversal permutation.
    swaps: Vec<(u32, u32)>,
    /// Real parts of the twiddles, stage of length `len` at `len / 2 - 1 .. len - 1`.
    tw_re: Vec<f64>,
    /// Imaginary parts, same layout.
    tw_im: Vec<f64>,
}

impl FftPlan {
    /// The plan for length `n`, a power of two.
    fn new(n: usize) -> FftPlan {
        debug_assert!(n.is_power_of_two());
        let mut swaps = Vec::new();
        let mut j = 0;
        for i in 1..n {
            let mut bit = n >> 1;
            while j & bit != 0 {
                j ^= bit;
                bit >>= 1;
            }
            j |= bit;
            if i < j {
                swaps.push((i as u32, j as u32));
            }
        }
        let mut tw_re = Vec::with_capacity(n.saturating_sub(1));
        let mut tw_im = Vec::with_capacity(n.saturating_sub(1));
        let mut len = 2;
        while len <= n {
            let ang = -2.0 * std::f64::consts::PI / len as f64;
            let (ws, wc) = ang.sin_cos();
            let (mut cr, mut ci) = (1.0, 0.0);
            for _ in 0..len / 2 {
                tw_re.push(cr);
                tw_im.push(ci);
                let ncr = cr * wc - ci * ws;
                ci = cr * ws + ci * wc;
                cr = ncr;
            }
            len <<= 1;
        }
        FftPlan {
            n,
            swaps,
            tw_re,
            tw_im,
        }
    }

    /// In-place FFT of `(re, im)`, both of length `n`.
    fn run(&self, re: &mut [f64], im: &mut [f64]) {
        let n = self.n;
        assert!(
            re.len() == n && im.len() == n,
            "buffers of the plan's length"
        );
        for &(i, j) in &self.swaps {
            re.swap(i as usize, j as usize);
            im.swap(i as usize, j as usize);
        }
        let mut len = 2;
        while len <= n {
            let half = len / 2;
            let (wr, wi) = (
                &self.tw_re[half - 1..len - 1],
                &self.tw_im[half - 1..len - 1],
            );
            match half {
                1 => stage_fixed::<1>(re, im, wr, wi),
                2 => stage_fixed::<2>(re, im, wr, wi),
                4 => stage_fixed::<4>(re, im, wr, wi),
                _ => {
                    for (re, im) in re.chunks_exact_mut(len).zip(im.chunks_exact_mut(len)) {
                        let (ra, rb) = re.split_at_mut(half);
                        let (ia, ib) = im.split_at_mut(half);
                        // On the AVX2 copy where the CPU has it: the same operations,
                        // the same bits, four butterflies per instruction.
                        uam_model::fft_butterflies(ra, rb, ia, ib, wr, wi);
                    }
                }
            }
            len <<= 1;
        }
    }
}

/// A stage of blocks of `2 H` points (`H` butterflies each, twiddles `wr`, `wi` of length
/// `H`), unrolled: the short first stages have many blocks of few butterflies.
#[inline]
fn stage_fixed<const H: usize>(re: &mut [f64], im: &mut [f64], wr: &[f64], wi: &[f64]) {
    let wr: &[f64; H] = wr.try_into().expect("H twiddles");
    let wi: &[f64; H] = wi.try_into().expect("H twiddles");
    for (re, im) in re.chunks_exact_mut(2 * H).zip(im.chunks_exact_mut(2 * H)) {
        let (ra, rb) = re.split_at_mut(H);
        let (ia, ib) = im.split_at_mut(H);
        for k in 0..H {
            let (cr, ci) = (wr[k], wi[k]);
            let (xr, xi) = (rb[k] * cr - ib[k] * ci, rb[k] * ci + ib[k] * cr);
            rb[k] = ra[k] - xr;
            ib[k] = ia[k] - xi;
            ra[k] += xr;
            ia[k] += xi;
        }
    }
}

/// Share of the power of `x` (sampled every `dt`, mean removed, zero-padded to a power of
/// two) above `cutoff` (Hz).
pub fn high_frequency_share(x: &[f64], dt: f64, cutoff: f64) -> f64 {
    high_frequency_shares(x, x, dt, cutoff).0
}

/// [`high_frequency_share`] of two signals of the same length at once, from one complex FFT
/// of `x + i y`: `X_k = (Z_k + conj Z_(n-k)) / 2`, `Y_k = (Z_k - conj Z_(n-k)) / 2i`.
pub fn high_frequency_shares(x: &[f64], y: &[f64], dt: f64, cutoff: f64) -> (f64, f64) {
    assert_eq!(x.len(), y.len(), "signals of the same length");
    if x.len() < 4 {
        return (0.0, 0.0);
    }
    Spectra::with(x.len().next_power_of_two(), |s| s.shares(x, y, dt, cutoff))
}

/// The buffers of [`high_frequency_shares`] with their plan, reused for several pairs of
/// signals of the same length.
struct Spectra {
    plan: FftPlan,
    re: Vec<f64>,
    im: Vec<f64>,
}

thread_local! {
    /// The last [`Spectra`] of this thread: the runs of a campaign all have the same length,
    /// so their plan is made once per thread.
    static SPECTRA: std::cell::RefCell<Option<Spectra>> = const { std::cell::RefCell::new(None) };
}

impl Spectra {
    fn new(n: usize) -> Spectra {
        Spectra {
            plan: FftPlan::new(n),
            re: vec![0.0; n],
            im: vec![0.0; n],
        }
    }

    /// Runs `f` on this thread's spectra of length `n` (a power of two), made if needed.
    fn with<R>(n: usize, f: impl FnOnce(&mut Spectra) -> R) -> R {
        SPECTRA.with(|cell| {
            let mut slot = cell.borrow_mut();
            match &mut *slot {
                Some(s) if s.plan.n == n => f(s),
                _ => f(slot.insert(Spectra::new(n))),
            }
        })
    }

    /// [`high_frequency_shares`] of the signals `x`, `y` of the same length `len`
    /// (`4 <= len <= n`).
    fn shares(&mut self, x: &[f64], y: &[f64], dt: f64, cutoff: f64) -> (f64, f64) {
        let n = self.plan.n;
        let len = x.len();
        let mx = x.iter().sum::<f64>() / len as f64;
        let my = y.iter().sum::<f64>() / len as f64;
        let (re, im) = (&mut self.re, &mut self.im);
        for ((r, i), (a, b)) in re.iter_mut().zip(im.iter_mut()).zip(x.iter().zip(y)) {
            *r = a - mx;
            *i = b - my;
        }
        re[len..].fill(0.0);
        im[len..].fill(0.0);
        self.plan.run(re, im);
        let (mut total, mut high) = ([0.0; 2], [0.0; 2]);
        let span = n as f64 * dt;
        for k in 1..=n / 2 {
            let (ar, ai, br, bi) = (re[k], im[k], re[n - k], im[n - k]);
            let px = 0.25 * ((ar + br).powi(2) + (ai - bi).powi(2));
            let py = 0.25 * ((ai + bi).powi(2) + (ar - br).powi(2));
            // The frequency of bin `k` (Hz).
            let f = k as f64 / span;
            total[0] += px;
            total[1] += py;
            if f > cutoff {
                high[0] += px;
                high[1] += py;
            }
        }
        let share = |i: usize| {
            if total[i] > 0.0 {
                high[i] / total[i]
            } else {
                0.0
            }
        };
        (share(0), share(1))
    }
}

/// Computes every metric of a run. `period` is the control period `T_s` (s).
pub fn compute(trace: &Trace, status: RunStatus, period: f64, cfg: &MetricsConfig) -> Metrics {
    let dt = period;
    let (windows, settling_time) = tracking_metrics(trace, dt, cfg);
    let (effort, chattering) = input_metrics(trace, dt, cfg);
    let n_applied = trace.saturated.len().saturating_sub(1);
    let time_at_limit = trace.saturated[..n_applied].iter().filter(|s| **s).count() as f64 * dt;
    Metrics {
        status,
        duration: trace.t.last().copied().unwrap_or(0.0),
        windows,
        settling_time,
        effort,
        chattering,
        time_at_limit,
        final_beta: trace.beta.last().map(|b| b.to_vec()).unwrap_or_default(),
        final_alpha: trace.alpha.last().map(|b| b.to_vec()).unwrap_or_default(),
    }
}

/// Computes every metric of a run of any robot, by the definitions of [`compute`]: per
/// channel by its name (`x` ... `psi`, then the joints' names) and `position` (the norm of
/// the x, y, z errors); effort and chattering per input (`u1 ... um`, `tau_<joint>`); the
/// time at a limit; the final gains. `period` is the control period `T_s` (s).
///
/// **Choice:** settling bands: [`MetricsConfig::settling_band_position`] for `x, y, z`,
/// [`MetricsConfig::settling_band_angle_deg`] for the angles and every joint (a prismatic
/// joint's band is then read in m).
pub fn compute_robot(
    trace: &RobotTrace,
    status: RunStatus,
    period: f64,
    cfg: &MetricsConfig,
) -> Metrics {
    robot_metrics(trace, status, period, cfg, Spectral::Compute)
}

/// Whether the inputs' power shares above the cutoff ([`Chattering::hf_power_share`]) are
/// computed (an FFT per pair of inputs) or skipped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Spectral {
    /// Computed.
    Compute,
    /// Not computed: every share is NaN.
    Skip,
}

/// [`compute_robot`] without the inputs' power spectra: every
/// [`Chattering::hf_power_share`] is NaN (not computed), every other metric the same, bit
/// for bit. What a campaign's record of a run takes
/// ([`crate::campaign::Campaign::robot_record`] reads no power share), without the FFTs
/// of a run (one per pair of inputs).
pub fn compute_robot_without_spectra(
    trace: &RobotTrace,
    status: RunStatus,
    period: f64,
    cfg: &MetricsConfig,
) -> Metrics {
    robot_metrics(trace, status, period, cfg, Spectral::Skip)
}

/// [`compute_robot`], the power shares computed or not (`spectra`).
fn robot_metrics(
    trace: &RobotTrace,
    status: RunStatus,
    period: f64,
    cfg: &MetricsConfig,
    spectra: Spectral,
) -> Metrics {
    let dt = period;
    let angle_band = cfg.settling_band_angle_deg.to_radians();
    let mut channels: Vec<(&str, f64)> = trace
        .channels
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let band = if i < 3 {
                cfg.settling_band_position
            } else {
                angle_band
            };
            (c.as_str(), band)
        })
        .collect();
    channels.push(("position", cfg.settling_band_position));
    let d = trace.dof();
    // Row `k` of the state and of the reference by one pass over each (no slice per entry).
    let width = trace.xi.len().checked_div(trace.len()).unwrap_or(0).max(1);
    let fill = |i: usize, col: &mut [f64]| {
        let rows = trace
            .xi
            .chunks_exact(width)
            .zip(trace.reference.chunks_exact(width));
        for (c, (x, r)) in col.iter_mut().zip(rows) {
            *c = if i < d {
                x[i] - r[i]
            } else {
                let e: [f64; 3] = std::array::from_fn(|j| x[j] - r[j]);
                (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt()
            };
        }
    };
    let (windows, settling_time) = tracking_metrics_of(&trace.t, &channels, fill, dt, cfg);
    let names = trace.input_names();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let column = |j: usize, col: &mut [f64]| trace.input_column(j, col);
    let (effort, chattering) = input_metrics_of(&trace.t, &names, column, dt, cfg, spectra);
    let n_applied = trace.saturated.len().saturating_sub(1);
    let time_at_limit = trace.saturated[..n_applied].iter().filter(|s| **s).count() as f64 * dt;
    let last = |field: &[f64]| {
        if trace.is_empty() {
            Vec::new()
        } else {
            trace.row(field, trace.len() - 1).to_vec()
        }
    };
    Metrics {
        status,
        duration: trace.t.last().copied().unwrap_or(0.0),
        windows,
        settling_time,
        effort,
        chattering,
        time_at_limit,
        final_beta: last(&trace.beta),
        final_alpha: last(&trace.alpha),
    }
}

/// The tracking metrics of every window the run reached (the whole run, `"full"`, and the
/// configured ones) and the settling time of each channel and of the position error norm,
/// from the true errors `xi - xi_d` of the trace; `dt` is the control period (s).
fn tracking_metrics(
    trace: &Trace,
    dt: f64,
    cfg: &MetricsConfig,
) -> (
    BTreeMap<String, WindowMetrics>,
    BTreeMap<String, Option<f64>>,
) {
    let angle_band = cfg.settling_band_angle_deg.to_radians();
    let channels: Vec<(&str, f64)> = (0..9)
        .map(|i| {
            if i < 8 {
                let band = if i < 3 {
                    cfg.settling_band_position
                } else {
                    angle_band
                };
                (idx::NAMES[i], band)
            } else {
                ("position", cfg.settling_band_position)
            }
        })
        .collect();
    tracking_metrics_of(
        &trace.t,
        &channels,
        |i, col| error_column(trace, i, col),
        dt,
        cfg,
    )
}

/// The tracking metrics of every window the run reached and the settling time of each
/// channel `channels[i] = (name, settling band)`, whose error column `i` `fill(i, col)`
/// writes (one value per time of `t`); `dt` is the control period (s). One computation for
/// \[P\]'s trace and any robot's.
pub(crate) fn tracking_metrics_of(
    t: &[f64],
    channels: &[(&str, f64)],
    fill: impl Fn(usize, &mut [f64]),
    dt: f64,
    cfg: &MetricsConfig,
) -> (
    BTreeMap<String, WindowMetrics>,
    BTreeMap<String, Option<f64>>,
) {
    let rows = t.len();
    let mut all = vec![Window {
        name: "full".into(),
        start: f64::NEG_INFINITY,
        end: f64::INFINITY,
    }];
    all.extend(cfg.windows.iter().cloned());
    // The row range of each window; `None` for a window the run never reached (it diverged
    // before).
    let ranges: Vec<Option<(usize, usize)>> = all
        .iter()
        .map(|w| {
            let a = t.partition_point(|t| *t < w.start - 1e-9);
            let b = t.partition_point(|t| *t <= w.end + 1e-9);
            (a < b).then_some((a, b))
        })
        .collect();
    let mut per_window: Vec<WindowMetrics> = vec![WindowMetrics::new(); all.len()];
    let mut settling_time = BTreeMap::new();
    // One column of true errors at a time.
    let mut col = vec![0.0; rows];
    for (i, &(name, band)) in channels.iter().enumerate() {
        fill(i, &mut col);
        for (wm, range) in per_window.iter_mut().zip(&ranges) {
            if let Some((a, b)) = *range {
                wm.insert(name.to_string(), error_metrics(&t[a..b], &col[a..b], dt));
            }
        }
        settling_time.insert(name.to_string(), settling(t, &col, band));
    }
    let mut windows = BTreeMap::new();
    for ((w, range), wm) in all.iter().zip(&ranges).zip(per_window) {
        if range.is_some() {
            windows.insert(w.name.clone(), wm);
        }
    }
    (windows, settling_time)
}

/// The true error of channel `i` (0-7) at every row of the trace into `col`, or for `i = 8`
/// the norm of the position error (m).
fn error_column(trace: &Trace, i: usize, col: &mut [f64]) {
    let truth = trace.xi.iter().zip(&trace.reference).take(col.len());
    if i < 8 {
        for (c, (x, r)) in col.iter_mut().zip(truth) {
            *c = x[i] - r[i];
        }
    } else {
        for (c, (x, r)) in col.iter_mut().zip(truth) {
            let e: [f64; 3] = std::array::from_fn(|j| x[j] - r[j]);
            *c = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
        }
    }
}

/// The control effort (the integral of each input squared over the applied commands) and
/// the chattering of each input (total variation per second, share of power above the
/// cutoff); `dt` is the control period (s).
fn input_metrics(
    trace: &Trace,
    dt: f64,
    cfg: &MetricsConfig,
) -> (BTreeMap<String, f64>, BTreeMap<String, Chattering>) {
    let column = |j: usize, col: &mut [f64]| {
        for (c, a) in col.iter_mut().zip(&trace.actuators) {
            *c = a[j];
        }
    };
    input_metrics_of(&trace.t, &INPUT_NAMES, column, dt, cfg, Spectral::Compute)
}

/// [`input_metrics`] of the inputs named `names`, whose column `j` (input `j` at every row,
/// one row per time of `t`) `column(j, col)` writes into `col`. One computation for \[P\]'s
/// trace and any robot's.
pub(crate) fn input_metrics_of(
    t: &[f64],
    names: &[&str],
    column: impl Fn(usize, &mut [f64]),
    dt: f64,
    cfg: &MetricsConfig,
    spectra: Spectral,
) -> (BTreeMap<String, f64>, BTreeMap<String, Chattering>) {
    let mut effort = BTreeMap::new();
    let mut chattering = BTreeMap::new();
    let span = (t.last().copied().unwrap_or(0.0) - t.first().copied().unwrap_or(0.0)).max(dt);
    let rows = t.len();
    // The last row is recorded but never applied.
    let applied = rows.saturating_sub(1);
    // The inputs two by two: their power spectra from one complex FFT for the pair (an odd
    // last input with itself), their columns written once for every metric.
    let (mut a, mut b) = (vec![0.0; rows], vec![0.0; rows]);
    let skip = spectra == Spectral::Skip;
    let mut each_pair = |mut spectra: Option<&mut Spectra>| {
        for j in (0..names.len()).step_by(2) {
            let j2 = (j + 1).min(names.len() - 1);
            column(j, &mut a);
            if j2 != j {
                column(j2, &mut b);
            }
            let other = if j2 == j { &a } else { &b };
            let (ha, hb) = match spectra.as_deref_mut() {
                Some(s) => s.shares(&a, other, dt, cfg.chatter_cutoff_hz),
                None if skip => (f64::NAN, f64::NAN),
                None => (0.0, 0.0),
            };
            for (name, col, hf) in [(names[j], &a, ha), (names[j2], other, hb)] {
                effort.insert(
                    name.to_string(),
                    col[..applied].iter().map(|v| v * v * dt).sum(),
                );
                let tv: f64 = col.windows(2).map(|w| (w[1] - w[0]).abs()).sum();
                chattering.insert(
                    name.to_string(),
                    Chattering {
                        total_variation_per_s: tv / span,
                        hf_power_share: hf,
                    },
                );
                if j2 == j {
                    break;
                }
            }
        }
    };
    if rows >= 4 && !skip {
        Spectra::with(rows.next_power_of_two(), |s| each_pair(Some(s)));
    } else {
        each_pair(None);
    }
    (effort, chattering)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_metrics_of_a_known_signal() {
        // e = 0.1 constant over 10 s at dt = 0.01
        let t: Vec<f64> = (0..1000).map(|k| k as f64 * 0.01).collect();
        let e = vec![-0.1; 1000];
        let m = error_metrics(&t, &e, 0.01);
        assert!((m.rmse - 0.1).abs() < 1e-12);
        assert!((m.iae - 1.0).abs() < 1e-9);
        assert!((m.itae - 0.1 * 0.01 * t.iter().sum::<f64>()).abs() < 1e-9);
        assert_eq!(m.max_abs, 0.1);
    }

    #[test]
    fn settling_time_is_the_last_exit() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        assert_eq!(settling(&t, &[1.0, 0.0, 1.0, 0.0, 0.0], 0.5), Some(3.0));
        assert_eq!(settling(&t, &[0.0; 5], 0.5), Some(0.0));
        assert_eq!(settling(&t, &[0.0, 0.0, 0.0, 0.0, 1.0], 0.5), None);
    }

    /// The FFT as it was first written, with the twiddles' recurrence run again in every
    /// block: the reference the plan must match bit for bit.
    fn fft_reference(re: &mut [f64], im: &mut [f64]) {
        let n = re.len();
        let mut j = 0;
        for i in 1..n {
            let mut bit = n >> 1;
            while j & bit != 0 {
                j ^= bit;
                bit >>= 1;
            }
            j |= bit;
            if i < j {
                re.swap(i, j);
                im.swap(i, j);
            }
        }
        let mut len = 2;
        while len <= n {
            let ang = -2.0 * std::f64::consts::PI / len as f64;
            let (ws, wc) = ang.sin_cos();
            for start in (0..n).step_by(len) {
                let (mut cr, mut ci) = (1.0, 0.0);
                for k in 0..len / 2 {
                    let (a, b) = (start + k, start + k + len / 2);
                    let (xr, xi) = (re[b] * cr - im[b] * ci, re[b] * ci + im[b] * cr);
                    re[b] = re[a] - xr;
                    im[b] = im[a] - xi;
                    re[a] += xr;
                    im[a] += xi;
                    let ncr = cr * wc - ci * ws;
                    ci = cr * ws + ci * wc;
                    cr = ncr;
                }
            }
            len <<= 1;
        }
    }

    #[test]
    fn planned_fft_is_the_reference_bit_for_bit() {
        for n in [1, 2, 4, 8, 64, 1024, 8192] {
            let plan = FftPlan::new(n);
            // A deterministic, irregular signal (no RNG needed).
            let re0: Vec<f64> = (0..n)
                .map(|k| ((k * 7919) % 1013) as f64 / 37.0 - 13.0)
                .collect();
            let im0: Vec<f64> = (0..n).map(|k| (k as f64 * 0.37).sin() * 1e3).collect();
            let (mut re, mut im) = (re0.clone(), im0.clone());
            let (mut rr, mut ri) = (re0, im0);
            plan.run(&mut re, &mut im);
            fft_reference(&mut rr, &mut ri);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&re), bits(&rr), "n = {n}");
            assert_eq!(bits(&im), bits(&ri), "n = {n}");
        }
    }

    #[test]
    fn hf_share_separates_tones() {
        let dt = 0.01;
        let low: Vec<f64> = (0..6000)
            .map(|k| (2.0 * std::f64::consts::PI * 1.0 * k as f64 * dt).sin())
            .collect();
        let high: Vec<f64> = (0..6000)
            .map(|k| (2.0 * std::f64::consts::PI * 20.0 * k as f64 * dt).sin())
            .collect();
        assert!(high_frequency_share(&low, dt, 5.0) < 0.01);
        assert!(high_frequency_share(&high, dt, 5.0) > 0.99);
        let mix: Vec<f64> = low.iter().zip(&high).map(|(a, b)| a + b).collect();
        let s = high_frequency_share(&mix, dt, 5.0);
        assert!((s - 0.5).abs() < 0.02, "{s}");
        // Two at once: each as if alone, in either order.
        let (a, b) = high_frequency_shares(&low, &high, dt, 5.0);
        assert!(a < 0.01 && b > 0.99, "{a} {b}");
        let (c, d) = high_frequency_shares(&mix, &low, dt, 5.0);
        assert!((c - s).abs() < 1e-12 && d < 0.01, "{c} {d}");
    }

    /// The power shares as they were first written (signals read through closures, the
    /// bin's frequency tested for each signal): the reference [`Spectra::shares`] must
    /// match bit for bit.
    fn shares_reference(x: &[f64], y: &[f64], dt: f64, cutoff: f64) -> (f64, f64) {
        let len = x.len();
        let n = len.next_power_of_two();
        let mx = (0..len).map(|i| x[i]).sum::<f64>() / len as f64;
        let my = (0..len).map(|i| y[i]).sum::<f64>() / len as f64;
        let (mut re, mut im) = (vec![0.0; n], vec![0.0; n]);
        for i in 0..len {
            re[i] = x[i] - mx;
            im[i] = y[i] - my;
        }
        fft_reference(&mut re, &mut im);
        let (mut total, mut high) = ([0.0; 2], [0.0; 2]);
        for k in 1..=n / 2 {
            let (ar, ai, br, bi) = (re[k], im[k], re[n - k], im[n - k]);
            let px = 0.25 * ((ar + br).powi(2) + (ai - bi).powi(2));
            let py = 0.25 * ((ai + bi).powi(2) + (ar - br).powi(2));
            let f = k as f64 / (n as f64 * dt);
            for (i, p) in [px, py].into_iter().enumerate() {
                total[i] += p;
                if f > cutoff {
                    high[i] += p;
                }
            }
        }
        let share = |i: usize| {
            if total[i] > 0.0 {
                high[i] / total[i]
            } else {
                0.0
            }
        };
        (share(0), share(1))
    }

    /// A trace of a robot of one joint and `m` rotors over `rows` periods of `dt`, of
    /// irregular but deterministic values.
    fn robot_trace(rows: usize, m: usize, dt: f64) -> RobotTrace {
        let channels: Vec<String> = ["x", "y", "z", "phi", "theta", "psi", "q"]
            .map(String::from)
            .to_vec();
        let d = channels.len();
        let mut tr = RobotTrace::with_capacity(channels, m, rows);
        let v = |k: usize, i: usize| ((k * 7919 + i * 104_729) % 1013) as f64 / 997.0 - 0.5;
        for k in 0..rows {
            tr.t.push(k as f64 * dt);
            for i in 0..d {
                tr.xi.push(v(k, i) * 0.1);
                tr.reference.push(v(k + 3, i) * 0.05);
                for f in [
                    &mut tr.xi_dot,
                    &mut tr.error,
                    &mut tr.sliding,
                    &mut tr.generalized_force,
                    &mut tr.beta,
                    &mut tr.alpha,
                ] {
                    f.push(v(k + 5, i));
                }
            }
            tr.thrusts
                .extend((0..m).map(|j| 2.0 + (k as f64 * (0.3 + j as f64)).sin()));
            tr.torques.push(0.01 * v(k, 9));
            tr.saturated.push(k % 7 == 0);
            tr.payload.push(0.0);
        }
        tr
    }

    #[test]
    fn robot_input_metrics_are_the_reference_bit_for_bit() {
        let dt = 0.01;
        for (rows, m) in [(600, 4), (601, 3), (3, 2), (0, 4)] {
            let tr = robot_trace(rows, m, dt);
            let cfg = MetricsConfig {
                windows: Vec::new(),
                ..MetricsConfig::default()
            };
            let got = compute_robot(&tr, RunStatus::Completed, dt, &cfg);
            let names = tr.input_names();
            let column = |j: usize| (0..rows).map(|k| tr.input(k, j)).collect::<Vec<f64>>();
            let span = (tr.t.last().copied().unwrap_or(0.0) - tr.t.first().copied().unwrap_or(0.0))
                .max(dt);
            for (j, name) in names.iter().enumerate() {
                let x = column(j);
                let effort: f64 = (0..rows.saturating_sub(1)).map(|k| x[k] * x[k] * dt).sum();
                let tv: f64 = (1..rows).map(|k| (x[k] - x[k - 1]).abs()).sum();
                // The inputs in pairs, an odd last one with itself.
                let other = column(if j % 2 == 0 {
                    (j + 1).min(names.len() - 1)
                } else {
                    j - 1
                });
                let hf = match (rows >= 4, j % 2 == 0) {
                    (false, _) => 0.0,
                    (true, true) => shares_reference(&x, &other, dt, cfg.chatter_cutoff_hz).0,
                    (true, false) => shares_reference(&other, &x, dt, cfg.chatter_cutoff_hz).1,
                };
                let c = got.chattering[name];
                assert_eq!(
                    got.effort[name].to_bits(),
                    effort.to_bits(),
                    "{name}, {rows} rows"
                );
                assert_eq!(
                    c.total_variation_per_s.to_bits(),
                    (tv / span).to_bits(),
                    "{name}, {rows} rows"
                );
                assert_eq!(
                    c.hf_power_share.to_bits(),
                    hf.to_bits(),
                    "{name}, {rows} rows"
                );
            }
        }
    }

    #[test]
    fn robot_metrics_without_spectra_are_the_others_bit_for_bit() {
        let dt = 0.01;
        let tr = robot_trace(3001, 6, dt);
        let cfg = MetricsConfig {
            windows: vec![Window {
                name: "late".into(),
                start: 10.0,
                end: 20.0,
            }],
            ..MetricsConfig::default()
        };
        let full = compute_robot(&tr, RunStatus::Completed, dt, &cfg);
        let mut lite = compute_robot_without_spectra(&tr, RunStatus::Completed, dt, &cfg);
        assert_eq!(lite.chattering.len(), 7);
        for (name, c) in lite.chattering.iter_mut() {
            assert!(c.hf_power_share.is_nan(), "{name}");
            assert!(full.chattering[name].hf_power_share > 0.0, "{name}");
            c.hf_power_share = full.chattering[name].hf_power_share;
        }
        assert_eq!(full, lite);
    }
}
