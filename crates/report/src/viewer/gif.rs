//! GIF animations of the view: the page's picture, drawn frame by frame in Rust.
//!
//! Each frame is drawn with plotters' bitmap backend (the bundled font for the text) by the
//! same rules as the page's script: the same camera (following the first controller's
//! vehicle from the default angle of [`ViewStyle`](super::ViewStyle)), the same primitives
//! sorted back to front, the same colours. Colours map to one fixed palette (the view's
//! own colours exactly, everything else to the nearest of a 6x6x6 colour cube), and every
//! frame after the first stores only the rectangle that changed, with unchanged pixels
//! transparent, which keeps the files small.
//!
//! Frame `k` shows the flight at `from + k speed / fps` for `k = 0 ..= floor((to - from)
//! fps / speed)` and lasts `round(100 / fps)` hundredths of a second (GIF's unit).

use std::collections::HashMap;
use std::path::Path;

use plotters::prelude::*;

use super::{ch, point, thrust_color, Frame, ViewData, ViewSeries, PAYLOAD_COLOR, THRUST_STEPS};
use crate::error::ReportError;

/// What a GIF shows and how.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GifOptions {
    /// Width of the picture (px).
    pub width: u32,
    /// Height of the picture (px).
    pub height: u32,
    /// Frames per second of the animation.
    pub fps: f64,
    /// Seconds of flight per second of animation.
    pub speed: f64,
    /// First time shown (s).
    pub from: f64,
    /// Last time shown (s).
    pub to: f64,
}

/// Smallest and largest picture side (px).
pub const SIZE_LIMITS: (u32, u32) = (64, 4096);

/// Highest frame rate: GIF's delays are hundredths of a second, and players treat delays
/// below 2 as 10.
pub const MAX_FPS: f64 = 50.0;

/// Most frames of one GIF.
pub const MAX_FRAMES: usize = 5000;

impl GifOptions {
    /// The times of the frames (s).
    pub fn frame_times(&self) -> Vec<f64> {
        let step = self.speed / self.fps;
        let n = ((self.to - self.from) / step + 1e-9).floor().max(0.0) as usize;
        (0..=n).map(|k| self.from + k as f64 * step).collect()
    }

    /// Delay of each frame (hundredths of a second).
    pub fn delay_cs(&self) -> u16 {
        (100.0 / self.fps).round().clamp(2.0, 65535.0) as u16
    }

    /// What is wrong with these options for a view covering `range` (s), if anything.
    pub fn check(&self, range: (f64, f64)) -> Result<(), String> {
        let (lo, hi) = SIZE_LIMITS;
        if !(lo..=hi).contains(&self.width) || !(lo..=hi).contains(&self.height) {
            return Err(format!(
                "size {}x{} px: each side must be {lo} to {hi} px",
                self.width, self.height
            ));
        }
        if !(self.fps.is_finite() && self.fps >= 1.0 && self.fps <= MAX_FPS) {
            return Err(format!(
                "--fps {}: must be 1 to {MAX_FPS} frames per second",
                self.fps
            ));
        }
        if !(self.speed.is_finite() && self.speed > 0.0 && self.speed <= 1000.0) {
            return Err(format!(
                "--speed {}: must be above 0 and at most 1000",
                self.speed
            ));
        }
        let eps = 1e-9 * (1.0 + range.1.abs());
        for (name, v) in [("--from", self.from), ("--to", self.to)] {
            if !(v.is_finite() && v >= range.0 - eps && v <= range.1 + eps) {
                return Err(format!(
                    "{name} {v} s is outside the run: the traces cover {} s to {} s",
                    range.0, range.1
                ));
            }
        }
        if !(self.from < self.to) {
            return Err(format!(
                "--from {} s is not before --to {} s",
                self.from, self.to
            ));
        }
        let n = self.frame_times().len();
        if n > MAX_FRAMES {
            return Err(format!(
                "{n} frames ({} s of flight at {}x, {} frames per second) is more than \
                 {MAX_FRAMES}: shorten --from/--to, raise --speed or lower --fps",
                self.to - self.from,
                self.speed,
                self.fps
            ));
        }
        Ok(())
    }
}

type Rgb = [u8; 3];

const BG: Rgb = [251, 251, 253];
const GRID: Rgb = [221, 225, 230];
const SHADOW: Rgb = [201, 205, 211];
const REFERENCE: Rgb = [138, 143, 152];
const BODY: Rgb = [51, 55, 61];
const MOUNT: Rgb = [125, 133, 144];
const JOINT: Rgb = [43, 43, 43];
const TEXT: Rgb = [27, 27, 27];
const AXES: [Rgb; 3] = [[213, 94, 0], [0, 158, 115], [0, 114, 178]];
const NEAR: f64 = 0.05;
const FOV: f64 = std::f64::consts::PI / 4.0;

type V3 = [f64; 3];

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn mul(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn unit(a: V3) -> V3 {
    let n = dot(a, a).sqrt();
    if n > 0.0 {
        mul(a, 1.0 / n)
    } else {
        [0.0, 0.0, 1.0]
    }
}
fn finite(p: V3) -> bool {
    p.iter().all(|v| v.is_finite())
}

/// The page's camera: orbiting `target` at `dist` (m), azimuth from +x towards +y, elevation
/// up, a vertical field of view of 45 deg.
struct Camera {
    eye: V3,
    fwd: V3,
    right: V3,
    up: V3,
    focal: f64,
    w: f64,
    h: f64,
}

impl Camera {
    fn new(target: V3, az: f64, el: f64, dist: f64, w: f64, h: f64) -> Self {
        let (sa, ca) = az.sin_cos();
        let (se, ce) = el.sin_cos();
        Self {
            eye: add(target, [dist * ce * ca, dist * ce * sa, dist * se]),
            fwd: [-ce * ca, -ce * sa, -se],
            right: [-sa, ca, 0.0],
            up: [-se * ca, -se * sa, ce],
            focal: 0.5 * h / (FOV / 2.0).tan(),
            w,
            h,
        }
    }
    fn to_cam(&self, p: V3) -> V3 {
        let d = sub(p, self.eye);
        [dot(d, self.right), dot(d, self.up), dot(d, self.fwd)]
    }
    fn to_screen(&self, c: V3) -> (f64, f64) {
        (
            self.w / 2.0 + self.focal * c[0] / c[2],
            self.h / 2.0 - self.focal * c[1] / c[2],
        )
    }
    fn point(&self, p: V3) -> Option<(f64, f64, f64)> {
        if !finite(p) {
            return None;
        }
        let c = self.to_cam(p);
        (c[2] >= NEAR).then(|| {
            let (x, y) = self.to_screen(c);
            (x, y, c[2])
        })
    }
    fn segment(&self, a: V3, b: V3) -> Option<((f64, f64), (f64, f64))> {
        if !finite(a) || !finite(b) {
            return None;
        }
        let (mut ca, mut cb) = (self.to_cam(a), self.to_cam(b));
        if ca[2] < NEAR && cb[2] < NEAR {
            return None;
        }
        if ca[2] < NEAR || cb[2] < NEAR {
            let s = (NEAR - ca[2]) / (cb[2] - ca[2]);
            let c = [
                ca[0] + s * (cb[0] - ca[0]),
                ca[1] + s * (cb[1] - ca[1]),
                NEAR,
            ];
            if ca[2] < NEAR {
                ca = c;
            } else {
                cb = c;
            }
        }
        Some((self.to_screen(ca), self.to_screen(cb)))
    }
    fn depth(&self, p: V3) -> f64 {
        self.to_cam(p)[2]
    }
    /// A width of `wm` metres at `p`, in pixels, between 1 and 14.
    fn width(&self, wm: f64, p: V3) -> f64 {
        let z = self.depth(p);
        if z > NEAR {
            (wm * self.focal / z).clamp(1.0, 14.0)
        } else {
            1.0
        }
    }
}

/// What is drawn, in screen coordinates.
enum Prim {
    Line {
        a: (f64, f64),
        b: (f64, f64),
        color: Rgb,
        width: f64,
        round: bool,
    },
    Disc {
        pts: Vec<(f64, f64)>,
        fill: Rgb,
        stroke: Rgb,
    },
    Ball {
        c: (f64, f64),
        r: f64,
        fill: Rgb,
        stroke: Option<Rgb>,
    },
    Triangle {
        pts: [(f64, f64); 3],
        color: Rgb,
    },
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

fn ip(p: (f64, f64)) -> (i32, i32) {
    let cl = |v: f64| v.round().clamp(-1e6, 1e6) as i32;
    (cl(p.0), cl(p.1))
}

fn draw_prim(area: &Area<'_>, p: &Prim) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    match p {
        Prim::Line {
            a,
            b,
            color,
            width,
            round,
        } => {
            let w = width.round().max(1.0) as u32;
            let style = ShapeStyle {
                color: rgb(*color).to_rgba(),
                filled: false,
                stroke_width: w,
            };
            area.draw(&PathElement::new(vec![ip(*a), ip(*b)], style))
                .map_err(e)?;
            if *round && w > 2 {
                for q in [a, b] {
                    area.draw(&Circle::new(ip(*q), (w / 2) as i32, rgb(*color).filled()))
                        .map_err(e)?;
                }
            }
        }
        Prim::Disc { pts, fill, stroke } => {
            let v: Vec<(i32, i32)> = pts.iter().map(|&q| ip(q)).collect();
            area.draw(&Polygon::new(v.clone(), rgb(*fill).mix(0.55).filled()))
                .map_err(e)?;
            let mut closed = v;
            closed.push(closed[0]);
            area.draw(&PathElement::new(closed, rgb(*stroke).stroke_width(1)))
                .map_err(e)?;
        }
        Prim::Ball { c, r, fill, stroke } => {
            let r = r.round().max(2.0) as i32;
            area.draw(&Circle::new(ip(*c), r, rgb(*fill).filled()))
                .map_err(e)?;
            if let Some(s) = stroke {
                area.draw(&Circle::new(ip(*c), r, rgb(*s).stroke_width(1)))
                    .map_err(e)?;
            }
        }
        Prim::Triangle { pts, color } => {
            area.draw(&Polygon::new(
                pts.iter().map(|&q| ip(q)).collect::<Vec<_>>(),
                rgb(*color).filled(),
            ))
            .map_err(e)?;
        }
    }
    Ok(())
}

fn thrust_rgb(view: &ViewData, u: f64) -> Rgb {
    let g = &view.geometry;
    let a = (u - g.thrust_min) / (g.thrust_max - g.thrust_min).max(1e-9);
    let a = if a.is_finite() { a } else { 0.0 };
    thrust_color(((a * THRUST_STEPS as f64).floor().max(0.0) as usize).min(THRUST_STEPS - 1))
}

/// The primitives of one vehicle with their depths (the page's `vehicle`).
#[allow(clippy::too_many_lines)] // not split yet (80-line rule): a later change splits it
fn vehicle(view: &ViewData, cam: &Camera, s: &ViewSeries, f: &Frame, t: f64) -> Vec<(f64, Prim)> {
    let mut out = Vec::new();
    let base = point(f, ch::BASE);
    if !finite(base) {
        return out;
    }
    let g = &view.geometry;
    let st = &view.style;
    let rotors: Vec<V3> = (0..4).map(|i| point(f, ch::ROTORS + 3 * i)).collect();
    let xb = unit(sub(rotors[0], rotors[2]));
    let yb = unit(sub(rotors[1], rotors[3]));
    let zb = unit(cross(xb, yb));
    let (j1, j2, ee) = (point(f, ch::JOINT1), point(f, ch::JOINT2), point(f, ch::EE));
    let seg = |out: &mut Vec<(f64, Prim)>, a: V3, b: V3, color: Rgb, wm: f64| {
        let m = mul(add(a, b), 0.5);
        if let Some((pa, pb)) = cam.segment(a, b) {
            out.push((
                cam.depth(m),
                Prim::Line {
                    a: pa,
                    b: pb,
                    color,
                    width: cam.width(wm, m),
                    round: true,
                },
            ));
        }
    };
    let ball = |out: &mut Vec<(f64, Prim)>, p: V3, rm: f64, fill: Rgb, stroke: Option<Rgb>| {
        if let Some((x, y, z)) = cam.point(p) {
            out.push((
                z - rm,
                Prim::Ball {
                    c: (x, y),
                    r: (rm * cam.focal / z).max(1.5),
                    fill,
                    stroke,
                },
            ));
        }
    };
    seg(&mut out, base, j1, MOUNT, 0.010);
    seg(&mut out, j1, j2, s.color, 0.012);
    seg(&mut out, j2, ee, s.color, 0.012);
    ball(&mut out, j1, 0.012, JOINT, None);
    ball(&mut out, j2, 0.012, JOINT, None);
    ball(&mut out, ee, 0.009, JOINT, None);
    if s.payload_drawn(t) {
        let c = add(
            ee,
            mul(sub(ee, j2), st.payload_radius / g.link_lengths[1].max(1e-9)),
        );
        ball(
            &mut out,
            c,
            st.payload_radius,
            PAYLOAD_COLOR,
            Some([0, 0, 0]),
        );
    }
    for (i, &r) in rotors.iter().enumerate() {
        seg(&mut out, base, r, BODY, 0.014);
        let u = f[ch::THRUST + i];
        let col = thrust_rgb(view, u);
        let pts: Option<Vec<(f64, f64)>> = (0..24)
            .map(|k| {
                let a = 2.0 * std::f64::consts::PI * k as f64 / 24.0;
                let p = add(
                    r,
                    add(
                        mul(xb, g.rotor_radius * a.cos()),
                        mul(yb, g.rotor_radius * a.sin()),
                    ),
                );
                cam.point(p).map(|(x, y, _)| (x, y))
            })
            .collect();
        if let Some(pts) = pts {
            out.push((
                cam.depth(r),
                Prim::Disc {
                    pts,
                    fill: col,
                    stroke: s.color,
                },
            ));
        }
        if u.is_finite() && u > 0.0 {
            let tip = add(r, mul(zb, u * st.arrow_per_newton));
            if let Some((a, b)) = cam.segment(r, tip) {
                let d = cam.depth(tip) - 0.01;
                out.push((
                    d,
                    Prim::Line {
                        a,
                        b,
                        color: col,
                        width: 2.5,
                        round: false,
                    },
                ));
                let (dx, dy) = (b.0 - a.0, b.1 - a.1);
                let n = (dx * dx + dy * dy).sqrt();
                if n >= 4.0 {
                    let (ux, uy) = (dx / n, dy / n);
                    let hl = (9.0_f64).min(0.4 * n);
                    out.push((
                        d,
                        Prim::Triangle {
                            pts: [
                                b,
                                (b.0 - hl * ux - 0.5 * hl * uy, b.1 - hl * uy + 0.5 * hl * ux),
                                (b.0 - hl * ux + 0.5 * hl * uy, b.1 - hl * uy - 0.5 * hl * ux),
                            ],
                            color: col,
                        },
                    ));
                }
            }
        }
    }
    ball(&mut out, base, 0.035, s.color, Some([27, 27, 27]));
    out
}

fn dashed(
    out: &mut Vec<Prim>,
    cam: &Camera,
    pts: &[V3],
    color: Rgb,
    width: f64,
    dash: Option<(f64, f64)>,
) {
    let mut phase = 0.0;
    for w in pts.windows(2) {
        let Some((a, b)) = cam.segment(w[0], w[1]) else {
            continue;
        };
        match dash {
            None => out.push(Prim::Line {
                a,
                b,
                color,
                width,
                round: false,
            }),
            Some((on, off)) => {
                let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
                let mut s = 0.0;
                while s < len {
                    let period = on + off;
                    let in_on = phase % period < on;
                    let left = if in_on {
                        on - phase % period
                    } else {
                        period - phase % period
                    };
                    let e = (s + left).min(len);
                    if in_on && len > 0.0 {
                        let p = |u: f64| (a.0 + (b.0 - a.0) * u / len, a.1 + (b.1 - a.1) * u / len);
                        out.push(Prim::Line {
                            a: p(s),
                            b: p(e),
                            color,
                            width,
                            round: false,
                        });
                    }
                    phase += e - s;
                    s = e;
                }
            }
        }
    }
}

/// Scene bounds over the base and reference positions, the ground included (m).
fn bounds(view: &ViewData) -> (V3, V3) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for s in &view.series {
        for f in &s.frames {
            for p in [point(f, ch::BASE), point(f, ch::REF)] {
                if finite(p) {
                    for i in 0..3 {
                        lo[i] = lo[i].min(p[i]);
                        hi[i] = hi[i].max(p[i]);
                    }
                }
            }
        }
    }
    if !lo[0].is_finite() {
        return ([-1.0, -1.0, 0.0], [1.0, 1.0, 1.0]);
    }
    lo[2] = lo[2].min(0.0);
    (lo, hi)
}

/// Draws the view at time `t` into an RGB buffer of `w x h` pixels; `speed` (the playback
/// speed) is shown beside the time.
#[allow(clippy::too_many_lines)] // not split yet (80-line rule): a later change splits it
pub fn draw_frame(view: &ViewData, t: f64, speed: f64, w: u32, h: u32) -> Result<Vec<u8>, String> {
    crate::ensure_font().map_err(|e| e.to_string())?;
    let st = &view.style;
    let frames: Vec<Option<Frame>> = view.series.iter().map(|s| s.sample(t)).collect();
    let target = frames
        .first()
        .copied()
        .flatten()
        .map(|f| point(&f, ch::BASE))
        .filter(|p| finite(*p))
        .unwrap_or([0.0; 3]);
    let cam = Camera::new(
        target,
        st.azimuth_deg.to_radians(),
        st.elevation_deg.to_radians(),
        st.distance,
        f64::from(w),
        f64::from(h),
    );
    let mut flat: Vec<Prim> = Vec::new();
    // Ground grid.
    let (lo, hi) = bounds(view);
    let step = st.grid_step;
    let (x0, x1) = (
        ((lo[0] - 1.0) / step).floor() * step,
        ((hi[0] + 1.0) / step).ceil() * step,
    );
    let (y0, y1) = (
        ((lo[1] - 1.0) / step).floor() * step,
        ((hi[1] + 1.0) / step).ceil() * step,
    );
    let mut x = x0;
    while x <= x1 + 1e-9 {
        dashed(
            &mut flat,
            &cam,
            &[[x, y0, 0.0], [x, y1, 0.0]],
            GRID,
            1.0,
            None,
        );
        x += step;
    }
    let mut y = y0;
    while y <= y1 + 1e-9 {
        dashed(
            &mut flat,
            &cam,
            &[[x0, y, 0.0], [x1, y, 0.0]],
            GRID,
            1.0,
            None,
        );
        y += step;
    }
    // Shadows.
    let ground = |p: V3| [p[0], p[1], 0.0];
    for f in frames.iter().flatten() {
        let b = point(f, ch::BASE);
        for i in 0..4 {
            let r = point(f, ch::ROTORS + 3 * i);
            dashed(&mut flat, &cam, &[ground(b), ground(r)], SHADOW, 2.0, None);
        }
        let (j1, j2, ee) = (point(f, ch::JOINT1), point(f, ch::JOINT2), point(f, ch::EE));
        dashed(
            &mut flat,
            &cam,
            &[ground(j1), ground(j2)],
            SHADOW,
            2.0,
            None,
        );
        dashed(
            &mut flat,
            &cam,
            &[ground(j2), ground(ee)],
            SHADOW,
            2.0,
            None,
        );
        dashed(
            &mut flat,
            &cam,
            &[b, ground(b)],
            SHADOW,
            1.0,
            Some((4.0, 4.0)),
        );
    }
    // The reference of the first controller, and the trails.
    if let Some(s) = view.series.first() {
        let pts: Vec<V3> = s.frames.iter().map(|f| point(f, ch::REF)).collect();
        dashed(&mut flat, &cam, &pts, REFERENCE, 1.5, Some((6.0, 4.0)));
    }
    for (s, f) in view.series.iter().zip(&frames) {
        let Some(f) = f else { continue };
        let mut pts: Vec<V3> = s
            .times
            .iter()
            .zip(&s.frames)
            .take_while(|(tk, _)| **tk <= t)
            .map(|(_, f)| point(f, ch::BASE))
            .collect();
        pts.push(point(f, ch::BASE));
        dashed(&mut flat, &cam, &pts, s.color, 1.0, None);
    }
    let mut prims: Vec<(f64, Prim)> = Vec::new();
    for (s, f) in view.series.iter().zip(&frames) {
        if let Some(f) = f {
            prims.extend(vehicle(view, &cam, s, f, t));
        }
    }
    prims.sort_by(|a, b| b.0.total_cmp(&a.0));

    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let area = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        area.fill(&rgb(BG)).map_err(|e| e.to_string())?;
        for p in flat.iter().chain(prims.iter().map(|(_, p)| p)) {
            draw_prim(&area, p)?;
        }
        overlay(&area, view, &cam, t, speed, w, h)?;
        area.present().map_err(|e| e.to_string())?;
    }
    Ok(buf)
}

fn overlay(
    area: &Area<'_>,
    view: &ViewData,
    cam: &Camera,
    t: f64,
    speed: f64,
    w: u32,
    h: u32,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<_>| e.to_string();
    let font = |c: Rgb| ("sans-serif", 15).into_font().color(&rgb(c));
    area.draw(&Text::new(
        format!("t = {t:.2} s   {speed}x"),
        (10, 8),
        font(TEXT),
    ))
    .map_err(err)?;
    let mut y = 30;
    for s in &view.series {
        area.draw(&Rectangle::new(
            [(10, y + 2), (22, y + 14)],
            rgb(s.color).filled(),
        ))
        .map_err(err)?;
        let mut note = String::new();
        if t > s.end() {
            note = format!("  (run ended at {:.2} s: {})", s.end(), s.status);
        }
        if s.payload_drawn(t) {
            if let Some(p) = s.payload {
                note.push_str(&format!("  payload {:.3} kg", p.mass));
            }
        }
        area.draw(&Text::new(format!("{}{note}", s.name), (28, y), font(TEXT)))
            .map_err(err)?;
        y += 20;
    }
    let (x0, yb) = (10, h as i32 - 26);
    for i in 0..THRUST_STEPS {
        let x = x0 + 10 * i as i32;
        area.draw(&Rectangle::new(
            [(x, yb), (x + 10, yb + 10)],
            rgb(thrust_color(i)).filled(),
        ))
        .map_err(err)?;
    }
    let g = &view.geometry;
    area.draw(&Text::new(
        format!("rotor thrust {} to {} N", g.thrust_min, g.thrust_max),
        (x0, yb - 21),
        font(TEXT),
    ))
    .map_err(err)?;
    let (ox, oy, l) = (w as f64 - 45.0, h as f64 - 45.0, 28.0);
    for (i, (name, c)) in ["x", "y", "z"].iter().zip(AXES).enumerate() {
        let mut axis = [0.0; 3];
        axis[i] = 1.0;
        let (dx, dy) = (dot(axis, cam.right), dot(axis, cam.up));
        area.draw(&PathElement::new(
            vec![ip((ox, oy)), ip((ox + l * dx, oy - l * dy))],
            rgb(c).stroke_width(2),
        ))
        .map_err(err)?;
        area.draw(&Text::new(
            name.to_string(),
            ip((ox + (l + 8.0) * dx - 4.0, oy - (l + 8.0) * dy - 8.0)),
            font(c),
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// The fixed palette: the view's colours exactly, then a 6x6x6 cube; index 255 is left for
/// transparency.
fn palette(view: &ViewData) -> Vec<Rgb> {
    let mut p: Vec<Rgb> = vec![
        BG,
        GRID,
        SHADOW,
        REFERENCE,
        BODY,
        MOUNT,
        JOINT,
        TEXT,
        [0, 0, 0],
        PAYLOAD_COLOR,
    ];
    p.extend(AXES);
    p.extend(view.series.iter().map(|s| s.color));
    p.extend((0..THRUST_STEPS).map(thrust_color));
    p.dedup();
    let mut seen = std::collections::HashSet::new();
    p.retain(|c| seen.insert(*c));
    p.truncate(255 - 216);
    for r in 0..6u8 {
        for g in 0..6u8 {
            for b in 0..6u8 {
                p.push([r * 51, g * 51, b * 51]);
            }
        }
    }
    p.truncate(255);
    p
}

struct Quantizer {
    palette: Vec<Rgb>,
    cache: HashMap<Rgb, u8>,
}

impl Quantizer {
    fn index(&mut self, c: Rgb) -> u8 {
        if let Some(&i) = self.cache.get(&c) {
            return i;
        }
        let d = |p: &Rgb| -> i32 {
            (0..3)
                .map(|k| (i32::from(p[k]) - i32::from(c[k])).pow(2))
                .sum()
        };
        let (i, _) = self
            .palette
            .iter()
            .enumerate()
            .min_by_key(|(_, p)| d(p))
            .unwrap_or((0, &BG));
        let i = i as u8;
        self.cache.insert(c, i);
        i
    }
}

/// Index of the transparent colour.
const TRANSPARENT: u8 = 255;

/// The GIF of `view` with `opts` (already checked with [`GifOptions::check`]); `path` only
/// names the file in errors.
pub fn render_gif(view: &ViewData, opts: &GifOptions, path: &Path) -> Result<Vec<u8>, ReportError> {
    let err = |message: String| ReportError::Plot {
        path: path.to_path_buf(),
        message,
    };
    opts.check(view.time_range())
        .map_err(|m| ReportError::InvalidInput {
            path: path.to_path_buf(),
            message: m,
        })?;
    let (w, h) = (opts.width, opts.height);
    let pal = palette(view);
    let mut q = Quantizer {
        palette: pal.clone(),
        cache: HashMap::new(),
    };
    let mut flat: Vec<u8> = pal.iter().flatten().copied().collect();
    flat.resize(256 * 3, 0);
    let mut out = Vec::new();
    {
        let mut enc = ::gif::Encoder::new(&mut out, w as u16, h as u16, &flat)
            .map_err(|e| err(e.to_string()))?;
        enc.set_repeat(::gif::Repeat::Infinite)
            .map_err(|e| err(e.to_string()))?;
        let mut prev: Option<Vec<u8>> = None;
        for t in opts.frame_times() {
            let rgb = draw_frame(view, t, opts.speed, w, h).map_err(err)?;
            let idx: Vec<u8> = rgb
                .chunks_exact(3)
                .map(|c| q.index([c[0], c[1], c[2]]))
                .collect();
            let frame = sub_frame(
                prev.as_deref(),
                &idx,
                w as usize,
                h as usize,
                opts.delay_cs(),
            );
            enc.write_frame(&frame).map_err(|e| err(e.to_string()))?;
            prev = Some(idx);
        }
    }
    Ok(out)
}

/// The frame that turns `prev` into `cur`: the changed rectangle, unchanged pixels in it
/// transparent (the whole picture for the first frame).
fn sub_frame(
    prev: Option<&[u8]>,
    cur: &[u8],
    w: usize,
    h: usize,
    delay: u16,
) -> ::gif::Frame<'static> {
    let (x0, y0, x1, y1, pixels, transparent) = match prev {
        None => (0, 0, w, h, cur.to_vec(), None),
        Some(prev) => {
            let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
            for y in 0..h {
                for x in 0..w {
                    if prev[y * w + x] != cur[y * w + x] {
                        x0 = x0.min(x);
                        x1 = x1.max(x + 1);
                        y0 = y0.min(y);
                        y1 = y1.max(y + 1);
                    }
                }
            }
            if x1 == 0 {
                (0, 0, 1, 1, vec![TRANSPARENT], Some(TRANSPARENT))
            } else {
                let mut px = Vec::with_capacity((x1 - x0) * (y1 - y0));
                for y in y0..y1 {
                    for x in x0..x1 {
                        let (a, b) = (prev[y * w + x], cur[y * w + x]);
                        px.push(if a == b { TRANSPARENT } else { b });
                    }
                }
                (x0, y0, x1, y1, px, Some(TRANSPARENT))
            }
        }
    };
    let mut f =
        ::gif::Frame::from_indexed_pixels((x1 - x0) as u16, (y1 - y0) as u16, pixels, transparent);
    f.left = x0 as u16;
    f.top = y0 as u16;
    f.delay = delay;
    f.dispose = ::gif::DisposalMethod::Keep;
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_times_follow_fps_speed_and_range() {
        let o = GifOptions {
            width: 100,
            height: 80,
            fps: 20.0,
            speed: 2.0,
            from: 48.0,
            to: 56.0,
        };
        let t = o.frame_times();
        assert_eq!(t.len(), 81);
        assert_eq!(t[0], 48.0);
        assert!((t[80] - 56.0).abs() < 1e-9);
        assert!((t[1] - t[0] - 0.1).abs() < 1e-12);
        assert_eq!(o.delay_cs(), 5);
        let o4 = GifOptions { speed: 4.0, ..o };
        assert_eq!(o4.frame_times().len(), 41);
    }

    #[test]
    fn options_outside_the_run_are_refused() {
        let o = GifOptions {
            width: 100,
            height: 80,
            fps: 20.0,
            speed: 2.0,
            from: 48.0,
            to: 56.0,
        };
        assert!(o.check((0.0, 60.0)).is_ok());
        let e = GifOptions { to: 70.0, ..o }.check((0.0, 60.0)).unwrap_err();
        assert!(e.contains("--to 70 s is outside the run"), "{e}");
        let e = GifOptions { from: -1.0, ..o }
            .check((0.0, 60.0))
            .unwrap_err();
        assert!(e.contains("--from -1 s is outside"), "{e}");
        let e = GifOptions {
            from: 50.0,
            to: 50.0,
            ..o
        }
        .check((0.0, 60.0))
        .unwrap_err();
        assert!(e.contains("not before"), "{e}");
        assert!(GifOptions { fps: 0.0, ..o }.check((0.0, 60.0)).is_err());
        assert!(GifOptions { fps: 60.0, ..o }.check((0.0, 60.0)).is_err());
        assert!(GifOptions { speed: -1.0, ..o }.check((0.0, 60.0)).is_err());
        assert!(GifOptions { width: 10, ..o }.check((0.0, 60.0)).is_err());
        let e = GifOptions {
            from: 0.0,
            to: 60.0,
            speed: 0.01,
            ..o
        }
        .check((0.0, 60.0))
        .unwrap_err();
        assert!(e.contains("more than"), "{e}");
    }

    #[test]
    fn unchanged_pixels_are_transparent_in_a_sub_frame() {
        let prev = vec![1u8; 12];
        let mut cur = prev.clone();
        cur[5] = 2; // (1, 1) in a 4 x 3 picture
        cur[7] = 3; // (3, 1)
        let f = sub_frame(Some(&prev), &cur, 4, 3, 5);
        assert_eq!((f.left, f.top, f.width, f.height), (1, 1, 3, 1));
        assert_eq!(&f.buffer[..], &[2, TRANSPARENT, 3]);
        let same = sub_frame(Some(&prev), &prev, 4, 3, 5);
        assert_eq!((same.width, same.height), (1, 1));
    }
}
