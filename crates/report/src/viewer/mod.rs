//! The animated 3-D view of a flight: frame data from traces, the page's interactive view
//! (inline JavaScript on a canvas) and GIF animations of the same picture ([`gif`]).
//!
//! # What is drawn
//! Per controller, overlaid in its colour (the colours of the figures) and shown or hidden
//! by a check box: the vehicle's body (the "+" cross from the centre to the four rotors) and
//! the four rotor discs, each filled with the colour of its commanded thrust and carrying an
//! arrow along the body's z axis as long as the thrust; the mount from the body to joint 1,
//! the two arm links, the joints and the end effector; the payload (a ball at the end
//! effector) from the first control instant at which it is in force; the flown trail of the
//! base; the reference path of the base (dashed); the shadows of body and arm on the ground
//! (z = 0) with a drop line; a ground grid; in a corner the directions of the axes of W
//! (x red, y green, z blue; z is up).
//!
//! # Controls (page)
//! Play/pause, a time slider, the playback speed (0.25x to 8x), the camera (follow the
//! vehicle, the whole flight, or free after a pan), reset view, and one check box per
//! controller. On the canvas: drag to orbit, the wheel to zoom, shift-drag or right-drag to
//! pan, double-click to reset; with the canvas focused, space plays or pauses and the arrow
//! keys step by a frame (with shift by 1 s). Below the canvas a read-out gives, per
//! controller at the current time: its state (flying, or ended with the run's status), the
//! position error norm and its components (mm), the yaw and joint errors (deg), the four
//! thrusts (N) and the payload.
//!
//! The view keeps a read-only state for tests and scripts: the element `.uam-view` carries
//! `data-ready` (`true` once drawn), `data-time` (s), `data-payload-drawn`
//! (`true`/`false`), `data-playing` and `data-draws`; `window.uamViews[i].state()` returns the
//! time, speed, camera and, per controller, its status, end time, payload (time and mass),
//! the base and end-effector positions and whether its payload is drawn.
//!
//! # Data format (`uam-view-1`)
//! The page holds one `<script type="application/json" class="uam-view-data">` per view,
//! with `<` written `\u003c`:
//!
//! ```text
//! { "format": "uam-view-1", "title": "...",
//!   "channels": ["base_x", ..., "e_eta2"],          // CHANNELS, in this order
//!   "geometry": { "rotor_arm_length", "rotor_radius", "joint_offset", "link_lengths",
//!                 "thrust_min", "thrust_max" },     // m, N
//!   "style": { "azimuth_deg", "elevation_deg", "distance", "arrow_per_newton",
//!              "payload_radius", "payload_color", "grid_step", "thrust_colors" },
//!   "controllers": [ { "name", "color": "#rrggbb", "status",
//!       "t0", "dt", "t_last", "frames",              // frame k at t0 + k dt, the last at t_last
//!       "payload": { "time", "mass" } | null,        // s, kg
//!       "offset": [..], "scale": [..],               // one per channel
//!       "data": "<base64>" } ] }
//! ```
//!
//! `data` is the base64 of little-endian 16-bit signed integers `q`, frame after frame and,
//! within a frame, channel after channel; the value is `offset[j] + scale[j] * q`, and
//! `q = -32768` marks a value that was not finite. Offsets and scales are chosen per channel
//! from its range over the run, so a channel's rounding error is at most 1/65534 of its
//! range. Points are in the world frame W (m): the base origin, the four rotor centres,
//! joint 1, joint 2, the end effector, the base's reference; then the four commanded thrusts
//! (N) and the eight true tracking errors `xi - xi_d` (m, rad). The body axes follow from
//! the rotors (`x_B` along rotor 3 to 1, `y_B` along 4 to 2).
//!
//! **Choice:** frames are every `k`-th control instant of the trace (no resampling), `k`
//! chosen for about [`TARGET_FPS`] frames per second of flight, and larger when the page's
//! view would exceed [`PAGE_BUDGET_BYTES`]; the last instant of a run (where a diverged run
//! stopped) is always a frame. Between frames the view interpolates linearly.
//!
//! # Any robot (`uam-view-2`)
//! A robot file's robot is drawn by [`robot`]: links between joint origins, the URDF's
//! visuals, rotors along their axes; its page data carries a `robot` object and its own
//! channels ([`RobotView::channels`]), and the script draws both formats with one routine
//! (as the GIF renderer does).
//!
//! `view.json` in a scenario's result folder ([`ViewManifest`]) records the geometry and
//! the controllers with their folders, so that `uam animate` can draw the same view from the
//! folder's `trace.csv` files at their full rate.

mod campaign;
pub mod gif;
pub mod robot;
mod robot_csv;
mod trace_csv;

pub use campaign::{campaign_view, merge_worst, worst_cases, WorstCase, WorstCases, WORST_DIR};

pub use robot::{RobotFlight, RobotView};
pub use robot_csv::{
    read_robot_inputs, read_robot_states, read_robot_trace_thrusts, state_columns, thrust_at,
    RobotInputs, RobotStates,
};
pub use trace_csv::read_trace_csv;

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use uam_model::kinematics::{link_direction, rotation_zyx};
use uam_model::Params;
use uam_sim::trace::Trace;

use uam_sim::scenario::{ControllerRun, Scenario};

use crate::error::ReportError;
use crate::fsio::write_json_atomic;
use crate::html::HtmlPage;

/// The viewer's script, inlined into every page that has a view.
pub const VIEWER_JS: &str = include_str!("../../assets/viewer.js");

/// Frames per second of flight the page's view aims at.
pub const TARGET_FPS: f64 = 30.0;

/// The most a view may add to a page (bytes): script, style and data.
pub const PAGE_BUDGET_BYTES: usize = 1_000_000;

/// Name of the data format, written in the data and checked by the script.
pub const FORMAT: &str = "uam-view-1";

/// Name of the data format of a view of any robot ([`robot`]).
pub const FORMAT_ROBOT: &str = "uam-view-2";

/// Number of channels of a frame.
pub const N_CHANNELS: usize = 39;

/// The channels of a frame, in order (see the module documentation).
pub const CHANNELS: [&str; N_CHANNELS] = [
    "base_x", "base_y", "base_z", "rotor1_x", "rotor1_y", "rotor1_z", "rotor2_x", "rotor2_y",
    "rotor2_z", "rotor3_x", "rotor3_y", "rotor3_z", "rotor4_x", "rotor4_y", "rotor4_z", "joint1_x",
    "joint1_y", "joint1_z", "joint2_x", "joint2_y", "joint2_z", "ee_x", "ee_y", "ee_z", "thrust1",
    "thrust2", "thrust3", "thrust4", "ref_x", "ref_y", "ref_z", "e_x", "e_y", "e_z", "e_phi",
    "e_theta", "e_psi", "e_eta1", "e_eta2",
];

/// First channel of each group of [`CHANNELS`].
pub mod ch {
    /// Base origin `p_WB` (3 values, m).
    pub const BASE: usize = 0;
    /// Rotor centres 1 to 4 (4 x 3 values, m).
    pub const ROTORS: usize = 3;
    /// Joint 1 (3 values, m).
    pub const JOINT1: usize = 15;
    /// Joint 2 (3 values, m).
    pub const JOINT2: usize = 18;
    /// End effector (3 values, m).
    pub const EE: usize = 21;
    /// Commanded rotor thrusts (4 values, N).
    pub const THRUST: usize = 24;
    /// Reference of the base position (3 values, m).
    pub const REF: usize = 28;
    /// True tracking errors of the eight coordinates (m, rad).
    pub const ERR: usize = 31;
}

/// One frame: the values of [`CHANNELS`].
pub type Frame = [f64; N_CHANNELS];

/// A point of a frame, from its first channel (see [`ch`]).
pub fn point(f: &[f64], first: usize) -> [f64; 3] {
    [f[first], f[first + 1], f[first + 2]]
}

/// What the view needs of the vehicle's geometry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ViewGeometry {
    /// Distance from the base origin to each rotor centre, `l` (m).
    pub rotor_arm_length: f64,
    /// Radius of the drawn rotor discs (m); for display only.
    pub rotor_radius: f64,
    /// Joint 1 in the base frame B, `p_0^B` (m).
    pub joint_offset: [f64; 3],
    /// Lengths of link 1 and link 2 (m).
    pub link_lengths: [f64; 2],
    /// Lower thrust limit of a rotor (N), the low end of the thrust colours.
    pub thrust_min: f64,
    /// Upper thrust limit of a rotor (N), the high end of the thrust colours.
    pub thrust_max: f64,
}

impl ViewGeometry {
    /// The geometry of a parameter set (the plant's, with any mismatch applied).
    ///
    /// **Choice:** the rotor discs are drawn with a radius of 0.45 `l`, so that neighbouring
    /// discs of the "+" layout (`l sqrt 2` apart) never overlap; the model has no rotor size.
    pub fn from_params(p: &Params) -> Self {
        Self {
            rotor_arm_length: p.rotors.arm_length,
            rotor_radius: 0.45 * p.rotors.arm_length,
            joint_offset: p.arm.joint_offset,
            link_lengths: [p.arm.link1.length, p.arm.link2.length],
            thrust_min: p.rotors.thrust_min,
            thrust_max: p.rotors.thrust_max,
        }
    }

    /// The frame of one state: points in W from `xi` (m, rad) by the model's kinematics
    /// (`R_WB = Rz(psi) Ry(theta) Rx(phi)`, the links along `(-sin a, 0, -cos a)` in B with
    /// `a = eta1` and `eta1 + eta2`), the thrusts (N), the reference (its first three values,
    /// m) and the true errors `xi - xi_d`.
    pub fn frame(
        &self,
        xi: &[f64; 8],
        thrust: &[f64; 4],
        reference: &[f64; 8],
        error: &[f64; 8],
    ) -> Frame {
        let r = rotation_zyx(xi[3], xi[4], xi[5]);
        let p = Vector3::new(xi[0], xi[1], xi[2]);
        let w = |b: Vector3<f64>| p + r * b;
        let l = self.rotor_arm_length;
        let p0 = Vector3::from(self.joint_offset);
        let j2 = p0 + link_direction(xi[6]) * self.link_lengths[0];
        let ee = j2 + link_direction(xi[6] + xi[7]) * self.link_lengths[1];
        let pts = [
            p,
            w(Vector3::new(l, 0.0, 0.0)),
            w(Vector3::new(0.0, l, 0.0)),
            w(Vector3::new(-l, 0.0, 0.0)),
            w(Vector3::new(0.0, -l, 0.0)),
            w(p0),
            w(j2),
            w(ee),
        ];
        let mut f = [0.0; N_CHANNELS];
        for (i, q) in pts.iter().enumerate() {
            f[3 * i..3 * i + 3].copy_from_slice(q.as_slice());
        }
        f[ch::THRUST..ch::THRUST + 4].copy_from_slice(thrust);
        f[ch::REF..ch::REF + 3].copy_from_slice(&reference[..3]);
        f[ch::ERR..ch::ERR + 8].copy_from_slice(error);
        f
    }
}

/// How the view looks by default; shared by the page and the GIF renderer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViewStyle {
    /// Camera azimuth, from +x towards +y of W (deg).
    pub azimuth_deg: f64,
    /// Camera elevation above the x-y plane (deg).
    pub elevation_deg: f64,
    /// Camera distance from the vehicle it follows (m).
    pub distance: f64,
    /// Length of a thrust arrow per newton (m/N).
    pub arrow_per_newton: f64,
    /// Radius of the payload ball (m).
    pub payload_radius: f64,
    /// Colour of the payload.
    pub payload_color: String,
    /// Spacing of the ground grid (m).
    pub grid_step: f64,
    /// Colours of the thrust from its lower to its upper limit, in equal steps.
    pub thrust_colors: Vec<String>,
}

/// Number of thrust colours.
pub const THRUST_STEPS: usize = 16;

/// Colour `i` of [`THRUST_STEPS`]: blue through green and orange to red.
pub fn thrust_color(i: usize) -> [u8; 3] {
    const STOPS: [[f64; 3]; 4] = [
        [49.0, 104.0, 196.0],
        [44.0, 160.0, 44.0],
        [240.0, 140.0, 20.0],
        [214.0, 39.0, 40.0],
    ];
    let a = i.min(THRUST_STEPS - 1) as f64 / (THRUST_STEPS - 1) as f64 * 3.0;
    let k = (a.floor() as usize).min(2);
    let s = a - k as f64;
    std::array::from_fn(|c| (STOPS[k][c] * (1.0 - s) + STOPS[k + 1][c] * s).round() as u8)
}

/// `#rrggbb`.
pub fn hex(c: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// Colour of the payload ball.
pub const PAYLOAD_COLOR: [u8; 3] = [70, 70, 70];

impl Default for ViewStyle {
    /// **Choice:** the camera looks from -y (azimuth -70 deg, 20 deg above), 1.6 m from the
    /// vehicle: the arm turns about y of B, so its swing is seen nearly face on.
    fn default() -> Self {
        Self {
            azimuth_deg: -70.0,
            elevation_deg: 20.0,
            distance: 1.6,
            arrow_per_newton: 0.04,
            payload_radius: 0.025,
            payload_color: hex(PAYLOAD_COLOR),
            grid_step: 0.5,
            thrust_colors: (0..THRUST_STEPS).map(|i| hex(thrust_color(i))).collect(),
        }
    }
}

/// The payload mark of a controller: from which time it is drawn, and its mass.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PayloadMark {
    /// First control instant with the payload in force (s).
    pub time: f64,
    /// Its mass (kg).
    pub mass: f64,
}

/// One controller's run as the view shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewSeries {
    /// Name (legend, check box).
    pub name: String,
    /// Colour.
    pub color: [u8; 3],
    /// How the run ended, as text.
    pub status: String,
    /// Times of the frames (s), increasing.
    pub times: Vec<f64>,
    /// The frames: the values of the view's channels ([`CHANNELS`], or those of
    /// [`RobotView::channels`]).
    pub frames: Vec<Vec<f64>>,
    /// The payload, if the trace has one.
    pub payload: Option<PayloadMark>,
}

/// A controller's run to show.
#[derive(Debug, Clone, Copy)]
pub struct ViewRun<'a> {
    /// Name.
    pub name: &'a str,
    /// How it ended, as text (e.g. `RunStatus`'s display).
    pub status: &'a str,
    /// Its trace.
    pub trace: &'a Trace,
    /// Its place among the scenario's controllers, which picks its colour (as in the
    /// figures), also when only some controllers are shown.
    pub index: usize,
}

/// Rows `0, every, 2 every, ...` of `n`, and the last row.
fn rows(n: usize, every: usize) -> Vec<usize> {
    let mut r: Vec<usize> = (0..n).step_by(every.max(1)).collect();
    if n > 0 && r.last() != Some(&(n - 1)) {
        r.push(n - 1);
    }
    r
}

impl ViewSeries {
    /// The frames of `run` at every `every`-th row of its trace (and its last row).
    pub fn from_run(geom: &ViewGeometry, run: &ViewRun<'_>, color: [u8; 3], every: usize) -> Self {
        let tr = run.trace;
        let n = tr.len();
        let idx = rows(n, every);
        let frames = idx
            .iter()
            .map(|&k| {
                let a = &tr.actuators[k];
                let e: [f64; 8] = std::array::from_fn(|i| tr.xi[k][i] - tr.reference[k][i]);
                geom.frame(&tr.xi[k], &[a[0], a[1], a[2], a[3]], &tr.reference[k], &e)
                    .to_vec()
            })
            .collect();
        let payload = (0..n).find(|&k| tr.payload[k] > 0.0).map(|k| PayloadMark {
            time: tr.t[k],
            mass: tr.payload[k],
        });
        Self {
            name: run.name.to_string(),
            color,
            status: run.status.to_string(),
            times: idx.iter().map(|&k| tr.t[k]).collect(),
            frames,
            payload,
        }
    }

    /// Time of the first frame (s).
    pub fn start(&self) -> f64 {
        self.times.first().copied().unwrap_or(0.0)
    }

    /// Time of the last frame (s).
    pub fn end(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }

    /// The frame at `t`, interpolated linearly between frames and held before the first and
    /// after the last (`None` without frames).
    pub fn sample(&self, t: f64) -> Option<Vec<f64>> {
        let n = self.times.len();
        if n == 0 {
            return None;
        }
        if n == 1 || t <= self.times[0] {
            return Some(self.frames[0].clone());
        }
        if t >= self.times[n - 1] {
            return Some(self.frames[n - 1].clone());
        }
        let k = self.times.partition_point(|&x| x <= t).saturating_sub(1);
        let (ta, tb) = (self.times[k], self.times[k + 1]);
        let a = if tb > ta { (t - ta) / (tb - ta) } else { 0.0 };
        let (fa, fb) = (&self.frames[k], &self.frames[k + 1]);
        Some(
            fa.iter()
                .zip(fb)
                .map(|(x, y)| x * (1.0 - a) + y * a)
                .collect(),
        )
    }

    /// Whether the payload is drawn at `t`.
    pub fn payload_drawn(&self, t: f64) -> bool {
        self.payload.is_some_and(|p| p.mass > 0.0 && t >= p.time)
    }

    /// The series as one element of the page's `controllers` (see the module documentation).
    pub fn to_json_value(&self) -> serde_json::Value {
        let (offset, scale, q) = self.quantize();
        let mut bytes = Vec::with_capacity(q.len() * 2);
        for v in q {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        let n = self.times.len();
        let dt = if n >= 2 {
            self.times[1] - self.times[0]
        } else {
            0.0
        };
        serde_json::json!({
            "name": self.name,
            "color": hex(self.color),
            "status": self.status,
            "t0": self.start(),
            "dt": dt,
            "t_last": self.end(),
            "frames": n,
            "payload": self.payload,
            "offset": offset,
            "scale": scale,
            "data": crate::base64_encode(&bytes),
        })
    }

    /// Per channel `(offset, scale)` and the quantized values, frame-major (see the module
    /// documentation).
    pub fn quantize(&self) -> (Vec<f64>, Vec<f64>, Vec<i16>) {
        let nch = self.frames.first().map_or(N_CHANNELS, Vec::len);
        let mut offset = vec![0.0; nch];
        let mut scale = vec![1.0; nch];
        for j in 0..nch {
            let (lo, hi) = self
                .frames
                .iter()
                .map(|f| f[j])
                .filter(|v| v.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(v), hi.max(v))
                });
            if lo.is_finite() {
                offset[j] = 0.5 * (lo + hi);
                let half = 0.5 * (hi - lo);
                scale[j] = if half > 0.0 { half / 32767.0 } else { 1.0 };
            }
        }
        let mut q = Vec::with_capacity(self.frames.len() * nch);
        for f in &self.frames {
            for j in 0..nch {
                let v = f[j];
                q.push(if v.is_finite() {
                    ((v - offset[j]) / scale[j])
                        .round()
                        .clamp(-32767.0, 32767.0) as i16
                } else {
                    i16::MIN
                });
            }
        }
        (offset, scale, q)
    }
}

/// Everything a view shows: the geometry, the style and one series per controller.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewData {
    /// Title (used in the page's data and the GIF's legend).
    pub title: String,
    /// The vehicle's geometry.
    pub geometry: ViewGeometry,
    /// The look.
    pub style: ViewStyle,
    /// One per controller, in order.
    pub series: Vec<ViewSeries>,
    /// The robot of a view of any robot (format `uam-view-2`, [`robot`]); `None` for
    /// \[P\]'s robot drawn from its parameters (format `uam-view-1`, [`CHANNELS`]). With a
    /// robot, `geometry` gives only the look: the rotor radius and the thrust range of the
    /// colour bar ([`RobotView::look`]).
    pub robot: Option<RobotView>,
}

/// The rows kept of each run for a page: every `k`-th for about [`TARGET_FPS`] frames per
/// second of flight, `k` raised for all runs alike (by a quarter at a time) until the whole
/// view fits in [`PAGE_BUDGET_BYTES`].
fn page_strides(runs: &[ViewRun<'_>]) -> Vec<usize> {
    let lengths: Vec<(usize, &[f64])> = runs
        .iter()
        .map(|r| (r.trace.len(), &r.trace.t[..]))
        .collect();
    strides(&lengths, FRAME_BYTES)
}

/// The strides of [`page_strides`] for runs given by their lengths and times, with frames of
/// `frame_bytes` bytes each.
fn strides(runs: &[(usize, &[f64])], frame_bytes: usize) -> Vec<usize> {
    let period = |t: &[f64]| {
        if t.len() >= 2 && t[1] > t[0] {
            t[1] - t[0]
        } else {
            1.0 / TARGET_FPS
        }
    };
    let budget = PAGE_BUDGET_BYTES
        .saturating_sub(VIEWER_JS.len() + OVERHEAD_BYTES + SERIES_OVERHEAD_BYTES * runs.len());
    let mut frame_period = 1.0 / TARGET_FPS;
    loop {
        let every: Vec<usize> = runs
            .iter()
            .map(|(_, t)| ((frame_period / period(t)).round() as usize).max(1))
            .collect();
        let bytes: usize = runs
            .iter()
            .zip(&every)
            .map(|((n, _), &e)| rows(*n, e).len() * frame_bytes)
            .sum();
        // Each pass lengthens the period by a quarter, so a run of any length ends.
        if bytes <= budget || every.iter().zip(runs).all(|(&e, (n, _))| e >= *n) {
            return every;
        }
        frame_period *= 1.25;
    }
}

/// Bytes of one frame's data in the page (base64 of 2 bytes per channel).
const FRAME_BYTES: usize = N_CHANNELS * 2 * 4 / 3;

/// Bytes of one frame of `n` channels in the page.
const fn frame_bytes(n: usize) -> usize {
    n * 2 * 4 / 3
}

/// Room kept for the view's markup, style, names, offsets and scales (bytes).
const OVERHEAD_BYTES: usize = 16_000;

/// Room kept per controller for its offsets, scales and names (bytes).
const SERIES_OVERHEAD_BYTES: usize = 4_000;

/// The look of a robot's view: the default's, the camera's distance grown with the robot.
///
/// **Choice:** the camera's default distance is at least the default's, and 5 times the
/// robot's reach at rest (the farthest of its rotors, joints and end effector from the base
/// origin).
pub fn robot_style(view: &RobotView, model: &uam_model::robot::RobotModel) -> ViewStyle {
    let mut style = ViewStyle::default();
    let rest = robot::robot_frame(model, &vec![0.0; model.dof()], &[]);
    let pts = view.points(&rest);
    let reach = pts
        .links
        .iter()
        .chain(&pts.rotors)
        .chain(std::iter::once(&pts.ee))
        .map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt())
        .fold(0.0, f64::max);
    style.distance = style.distance.max(5.0 * reach);
    style
}

impl ViewData {
    /// The view of `runs` with every row of their traces (for GIFs).
    pub fn full_rate(title: &str, geometry: ViewGeometry, runs: &[ViewRun<'_>]) -> Self {
        Self::with_every(title, geometry, runs, &vec![1; runs.len()], None)
    }

    /// The view of `runs` for a page: about [`TARGET_FPS`] frames per second of flight,
    /// fewer if needed so that the whole view (script included) stays within
    /// [`PAGE_BUDGET_BYTES`].
    pub fn for_page(title: &str, geometry: ViewGeometry, runs: &[ViewRun<'_>]) -> Self {
        Self::with_every(title, geometry, runs, &page_strides(runs), None)
    }

    /// As [`ViewData::for_page`], each run drawn with its own vehicle's geometry (the cases
    /// of a campaign vary the links); `geometry` gives the look of the whole view (rotor
    /// discs, thrust colours, payload ball).
    pub fn for_page_each(
        title: &str,
        geometry: ViewGeometry,
        runs: &[ViewRun<'_>],
        geometries: &[ViewGeometry],
    ) -> Self {
        Self::with_every(title, geometry, runs, &page_strides(runs), Some(geometries))
    }

    fn with_every(
        title: &str,
        geometry: ViewGeometry,
        runs: &[ViewRun<'_>],
        every: &[usize],
        geometries: Option<&[ViewGeometry]>,
    ) -> Self {
        let series = runs
            .iter()
            .zip(every)
            .enumerate()
            .map(|(i, (r, &e))| {
                let rgb = crate::palette_color(r.index);
                let g = geometries.and_then(|g| g.get(i)).unwrap_or(&geometry);
                ViewSeries::from_run(g, r, [rgb.0, rgb.1, rgb.2], e)
            })
            .collect();
        Self {
            title: title.to_string(),
            geometry,
            style: ViewStyle::default(),
            series,
            robot: None,
        }
    }

    /// The view of a robot's flight (format `uam-view-2`): every state when `page` is
    /// false (for GIFs), else about [`TARGET_FPS`] frames per second of flight within
    /// [`PAGE_BUDGET_BYTES`], as [`ViewData::for_page`]; the camera of [`robot_style`].
    pub fn for_robot(
        title: &str,
        view: RobotView,
        model: &uam_model::robot::RobotModel,
        flight: &RobotFlight<'_>,
        page: bool,
    ) -> Self {
        let every = if page {
            strides(
                &[(flight.t.len(), flight.t)],
                frame_bytes(view.n_channels()),
            )[0]
        } else {
            1
        };
        let series = vec![ViewSeries::from_robot(model, flight, every)];
        Self {
            title: title.to_string(),
            geometry: view.look(),
            style: robot_style(&view, model),
            series,
            robot: Some(view),
        }
    }

    /// First and last time over all series (s).
    pub fn time_range(&self) -> (f64, f64) {
        let lo = self
            .series
            .iter()
            .map(ViewSeries::start)
            .fold(f64::INFINITY, f64::min);
        let hi = self
            .series
            .iter()
            .map(ViewSeries::end)
            .fold(f64::NEG_INFINITY, f64::max);
        (lo, hi)
    }

    /// The data as the page's JSON (format `uam-view-1`), safe inside a `<script>` element.
    pub fn to_json(&self) -> String {
        let controllers: Vec<serde_json::Value> =
            self.series.iter().map(ViewSeries::to_json_value).collect();
        match &self.robot {
            None => page_json(&self.title, &self.geometry, &self.style, controllers),
            Some(r) => robot_page_json(&self.title, r, &self.geometry, &self.style, controllers),
        }
    }

    /// The view's HTML: the element the script fills, its data and the script.
    pub fn html_block(&self) -> String {
        html_block_of(&self.to_json())
    }
}

/// The page's JSON of a view from its parts (see the module documentation).
pub fn page_json(
    title: &str,
    geometry: &ViewGeometry,
    style: &ViewStyle,
    controllers: Vec<serde_json::Value>,
) -> String {
    let v = serde_json::json!({
        "format": FORMAT,
        "title": title,
        "channels": CHANNELS.to_vec(),
        "geometry": geometry,
        "style": style,
        "controllers": controllers,
    });
    // Serialising a tree of JSON values cannot fail.
    let text = serde_json::to_string(&v).unwrap_or_default();
    text.replace('<', "\\u003c")
}

/// The page's JSON of a robot's view (format `uam-view-2`; see [`robot`]).
pub fn robot_page_json(
    title: &str,
    robot: &RobotView,
    look: &ViewGeometry,
    style: &ViewStyle,
    controllers: Vec<serde_json::Value>,
) -> String {
    let v = serde_json::json!({
        "format": FORMAT_ROBOT,
        "title": title,
        "channels": robot.channels(),
        "geometry": look,
        "style": style,
        "robot": robot,
        "controllers": controllers,
    });
    // Serialising a tree of JSON values cannot fail.
    let text = serde_json::to_string(&v).unwrap_or_default();
    text.replace('<', "\\u003c")
}

/// The view's HTML around its JSON (from [`page_json`]): the element the script fills, the
/// data and the script.
pub fn html_block_of(json: &str) -> String {
    let mut h = String::with_capacity(json.len() + VIEWER_JS.len() + 1024);
    let _ = write!(
        h,
        "<style>{VIEWER_CSS}</style>\n<div class=\"uam-view\" data-ready=\"false\">\n\
         <script type=\"application/json\" class=\"uam-view-data\">{json}</script>\n\
         <noscript><p>The 3-D view needs JavaScript.</p></noscript>\n</div>\n\
         <script>\n{VIEWER_JS}</script>\n"
    );
    h
}

/// The view of a scenario's runs for its page (the plant's geometry, mismatch applied).
pub fn scenario_view(scenario: &Scenario, runs: &[ControllerRun]) -> ViewData {
    let plant = scenario.run.plant();
    let status: Vec<String> = runs.iter().map(|r| r.result.status.to_string()).collect();
    let view_runs: Vec<ViewRun<'_>> = runs
        .iter()
        .zip(&status)
        .enumerate()
        .map(|(index, (r, s))| ViewRun {
            name: &r.name,
            status: s,
            trace: &r.result.trace,
            index,
        })
        .collect();
    ViewData::for_page(
        &scenario.name,
        ViewGeometry::from_params(plant.params()),
        &view_runs,
    )
}

/// The manifest of a scenario's result folder.
pub fn scenario_manifest(scenario: &Scenario, runs: &[ControllerRun]) -> ViewManifest {
    ViewManifest {
        format: FORMAT.to_string(),
        scenario: scenario.name.clone(),
        geometry: ViewGeometry::from_params(scenario.run.plant().params()),
        controllers: runs
            .iter()
            .map(|r| ManifestController {
                name: r.name.clone(),
                folder: crate::scenario::slug(&r.name),
                status: r.result.status.to_string(),
            })
            .collect(),
    }
}

/// Adds the section of the 3-D view to a page: a heading, a line on what it shows, the view.
pub fn add_to_page(page: &mut HtmlPage, view: &ViewData) {
    if view.series.iter().all(|s| s.frames.is_empty()) {
        return;
    }
    page.heading("Flight in 3-D");
    page.paragraph(
        "Every controller's vehicle in its colour: body, rotor discs coloured by their \
         commanded thrust with thrust arrows, the arm's two links and end effector, the \
         payload once attached, the flown trail and the dashed reference path. Drag to \
         orbit, scroll to zoom.",
    );
    page.trusted_html(view.html_block());
}

/// Adds the section of a robot's 3-D view ([`ViewData::for_robot`]) to a page: a heading, a
/// line on what it shows, the view.
pub fn add_robot_to_page(page: &mut HtmlPage, view: &ViewData) {
    let rotors = view.robot.as_ref().map_or(0, |r| r.rotors.len());
    page.heading("Flight in 3-D");
    page.paragraph(format!(
        "The robot's links between its joints' origins and to its end effector, its URDF's \
         box, cylinder and sphere visuals, and its {rotors} rotors along their axes, each \
         coloured by its thrust between its own limits (grey where not known) with a thrust \
         arrow; the flown trail of the base. Drag to orbit, scroll to zoom."
    ));
    page.trusted_html(view.html_block());
}

/// Style of the view's controls.
const VIEWER_CSS: &str = "\
.uam-view{margin:1em 0;}\
.uam-view-bar{display:flex;flex-wrap:wrap;gap:.6em;align-items:center;margin:.4em 0;}\
.uam-slider{flex:1 1 260px;}\
.uam-time{font-variant-numeric:tabular-nums;min-width:7em;}\
.uam-view-series{display:flex;flex-wrap:wrap;gap:1em;margin:.3em 0;font-size:.92em;}\
.uam-swatch{display:inline-block;width:.9em;height:.9em;margin:0 .3em;vertical-align:-.1em;}\
.uam-canvas{display:block;width:100%;border:1px solid #e4e4e4;cursor:grab;touch-action:none;}\
.uam-readout{font-size:.85em;font-variant-numeric:tabular-nums;}\
.uam-help{font-size:.85em;color:#555;}\
.uam-view-error{color:#b00020;}\
";

/// `view.json` of a scenario's result folder: what `uam animate` needs besides the traces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ViewManifest {
    /// Always [`FORMAT`].
    pub format: String,
    /// Scenario name.
    pub scenario: String,
    /// The plant's geometry (mismatch applied).
    pub geometry: ViewGeometry,
    /// The controllers, in the scenario's order.
    pub controllers: Vec<ManifestController>,
}

/// A controller in [`ViewManifest`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManifestController {
    /// Its name.
    pub name: String,
    /// Its folder in the result folder (holds `trace.csv`).
    pub folder: String,
    /// How its run ended, as text.
    pub status: String,
}

/// File name of the manifest.
pub const MANIFEST_FILE: &str = "view.json";

impl ViewManifest {
    /// Writes `dir/view.json` atomically.
    pub fn write(&self, dir: &Path) -> Result<(), ReportError> {
        write_json_atomic(dir.join(MANIFEST_FILE), self)
    }

    /// Reads `dir/view.json`.
    pub fn read(dir: &Path) -> Result<Self, ReportError> {
        let path = dir.join(MANIFEST_FILE);
        let text = std::fs::read_to_string(&path).map_err(|e| ReportError::io(&path, e))?;
        let m: Self = serde_json::from_str(&text).map_err(|e| ReportError::InvalidInput {
            path: path.clone(),
            message: format!("line {}, column {}: {e}", e.line(), e.column()),
        })?;
        if m.format != FORMAT {
            return Err(ReportError::InvalidInput {
                path,
                message: format!("format {:?} is not {FORMAT:?}", m.format),
            });
        }
        Ok(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_keep_the_last() {
        assert_eq!(rows(7, 3), vec![0, 3, 6]);
        assert_eq!(rows(8, 3), vec![0, 3, 6, 7]);
        assert_eq!(rows(1, 3), vec![0]);
        assert!(rows(0, 3).is_empty());
    }

    #[test]
    fn thrust_colors_run_from_blue_to_red() {
        assert_eq!(thrust_color(0), [49, 104, 196]);
        assert_eq!(thrust_color(THRUST_STEPS - 1), [214, 39, 40]);
        assert_eq!(thrust_color(5), [44, 160, 44]);
    }

    #[test]
    fn script_cannot_end_its_element() {
        assert!(!VIEWER_JS.to_ascii_lowercase().contains("</script"));
        assert!(!VIEWER_JS.contains("<!--"));
    }
}
