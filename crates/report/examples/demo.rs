//! Renders demonstration figures and an HTML page to `/tmp/uam-demo` (or the directory given
//! as the first argument), with synthetic data shaped like the paper scenarios, and prints
//! how long the 8-panel figure took.
//!
//! `cargo run --release -p uam-report --example demo [DIR]`

use std::path::{Path, PathBuf};
use std::time::Instant;

use uam_report::{
    ensure_dir, markdown_table, render, render_envelope, render_histograms, render_paths_3d,
    Distribution, EnvelopeGroup, Figure, HtmlPage, Panel, ReportError, Series, Series3,
    SeriesStyle,
};

/// A small deterministic noise source (xorshift), so that the demo needs no dependency.
struct Noise(u64);

impl Noise {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

/// The reference of the paper scenarios: position (x, y, z) and joint angle.
fn reference(t: f64) -> [f64; 4] {
    if t < 40.0 {
        [
            0.5 * (0.5 * t).cos(),
            0.5 * (0.5 * t).sin(),
            4.0 - 16.0 / 3.0 * (-0.5 * t).exp() + 4.0 / 3.0 * (-2.0 * t).exp(),
            0.0,
        ]
    } else {
        let s = t - 40.0;
        [
            0.2,
            0.4576,
            4.0,
            1.05 - 1.4 * (-s).exp() + 0.35 * (-4.0 * s).exp(),
        ]
    }
}

/// A first-order lag of `u` with time constant `tau` (s), sampled every `dt`.
fn lag(u: &[f64], tau: f64, dt: f64) -> Vec<f64> {
    let a = dt / (tau + dt);
    let mut y = u[0];
    u.iter()
        .map(|&v| {
            y += a * (v - y);
            y
        })
        .collect()
}

/// The tracking error of one channel: name, unit, and the errors of the two controllers.
type ChannelErrors = (&'static str, &'static str, Vec<f64>, Vec<f64>);

/// The tracking panels of x, y, z and the joint angle at times `t` (sampled every `dt`)
/// against `refs`: the two controllers (lags of the reference, the second noisy) and the
/// reference; with the errors of each channel.
fn tracking_panels(
    t: &[f64],
    refs: &[[f64; 4]],
    dt: f64,
    noise: &mut Noise,
) -> (Vec<Panel>, Vec<ChannelErrors>) {
    let channel = |i: usize| -> Vec<f64> { refs.iter().map(|r| r[i]).collect() };
    let names = [
        ("x", "m"),
        ("y", "m"),
        ("z", "m"),
        ("\u{03b7}\u{2081}", "rad"),
    ];
    let mut panels = Vec::new();
    let mut errors = Vec::new();
    for (i, (name, unit)) in names.iter().enumerate() {
        let r = channel(i);
        let a = lag(&r, 0.12, dt);
        let b: Vec<f64> = lag(&r, 0.06, dt)
            .iter()
            .map(|v| v + 0.002 * noise.next())
            .collect();
        errors.push((
            *name,
            *unit,
            a.iter().zip(&r).map(|(a, r)| a - r).collect::<Vec<_>>(),
            b.iter().zip(&r).map(|(b, r)| b - r).collect::<Vec<_>>(),
        ));
        panels.push(
            Panel::new(
                format!("Tracking of {name}"),
                "t (s)",
                format!("{name} ({unit})"),
            )
            .with_series(Series::new("NTSTW", t.to_vec(), a, SeriesStyle::solid(0)))
            .with_series(Series::new("ANTSTW", t.to_vec(), b, SeriesStyle::solid(1)))
            .with_series(Series::new(
                "reference",
                t.to_vec(),
                r,
                SeriesStyle::dashed(6),
            )),
        );
    }
    (panels, errors)
}

/// The panel of three rotor thrusts at times `t`, with chattering, a spike at 50 s
/// (payload) and a data gap.
fn thrust_panel(t: &[f64], noise: &mut Noise) -> Panel {
    let mut thrust = |offset: f64, amp: f64| -> Vec<f64> {
        t.iter()
            .map(|&t| {
                let spike = if (50.0..50.05).contains(&t) { 1.5 } else { 0.0 };
                let gap = (30.0..30.5).contains(&t);
                if gap {
                    f64::NAN
                } else {
                    offset + 0.2 * (0.5 * t).sin() + amp * noise.next() + spike
                }
            })
            .collect()
    };
    let f1 = thrust(4.2, 0.25);
    let f2 = thrust(4.0, 0.05);
    let f3 = thrust(3.8, 0.12);
    Panel::new("Rotor thrusts (chattering)", "t (s)", "f (N)")
        .with_series(Series::new(
            "f\u{2081}",
            t.to_vec(),
            f1,
            SeriesStyle::solid(2),
        ))
        .with_series(Series::new(
            "f\u{2082}",
            t.to_vec(),
            f2,
            SeriesStyle::solid(3),
        ))
        .with_series(Series::new(
            "f\u{2083}",
            t.to_vec(),
            f3,
            SeriesStyle::solid(4),
        ))
}

/// The panels of the errors in x, y and z at times `t`, both controllers against zero.
fn error_panels(t: &[f64], errors: &[ChannelErrors]) -> Vec<Panel> {
    let mut panels = Vec::new();
    for (name, unit, ea, eb) in errors.iter().take(3) {
        let zero = vec![0.0; t.len()];
        panels.push(
            Panel::new(
                format!("Error in {name}"),
                "t (s)",
                format!("e_{name} ({unit})"),
            )
            .with_series(Series::new(
                "zero",
                t.to_vec(),
                zero,
                SeriesStyle::dashed(6).with_width(1),
            ))
            .with_series(Series::new(
                "NTSTW",
                t.to_vec(),
                ea.clone(),
                SeriesStyle::solid(0),
            ))
            .with_series(Series::new(
                "ANTSTW",
                t.to_vec(),
                eb.clone(),
                SeriesStyle::solid(1),
            )),
        );
    }
    panels
}

/// Renders `fig` to `stem` once to warm up (font registration, page cache), then times five
/// renders and prints the mean.
fn time_render(fig: &Figure, stem: &Path) -> Result<(), ReportError> {
    render(fig, stem)?;
    let runs = 5;
    let start = Instant::now();
    for _ in 0..runs {
        render(fig, stem)?;
    }
    let per = start.elapsed().as_secs_f64() / runs as f64;
    println!(
        "8 panels x 3 series x 6000 points -> PNG + SVG: {:.1} ms",
        per * 1e3
    );
    Ok(())
}

/// Renders `paths3d` in `dir`: the vehicle's path along `refs` and the end effector's.
fn render_paths(refs: &[[f64; 4]], dir: &Path) -> Result<(), ReportError> {
    let px: Vec<f64> = refs.iter().map(|r| r[0]).collect();
    let py: Vec<f64> = refs.iter().map(|r| r[1]).collect();
    let pz: Vec<f64> = refs.iter().map(|r| r[2]).collect();
    let ex: Vec<f64> = px
        .iter()
        .zip(refs)
        .map(|(x, r)| x + 0.12 * r[3].cos())
        .collect();
    let ez: Vec<f64> = pz
        .iter()
        .zip(refs)
        .map(|(z, r)| z - 0.2 + 0.12 * r[3].sin())
        .collect();
    render_paths_3d(
        "Paths in space (synthetic)",
        &[
            Series3::new(
                "vehicle p_WB",
                px.clone(),
                py.clone(),
                pz,
                SeriesStyle::solid(0),
            ),
            Series3::new("end effector p_WE", ex, py, ez, SeriesStyle::solid(1)),
        ],
        &dir.join("paths3d"),
    )?;
    Ok(())
}

/// Renders `rmse_hist` and `envelope` in `dir`: Monte Carlo distributions (one value left
/// non-finite) and envelopes of decaying errors at times `t`.
fn render_monte_carlo(t: &[f64], noise: &mut Noise, dir: &Path) -> Result<(), ReportError> {
    let mut sample = |mean: f64, sd: f64, n: usize| -> Vec<f64> {
        (0..n)
            .map(|_| mean + sd * (noise.next() + noise.next() + noise.next()) * 2.0)
            .collect()
    };
    let mut a = sample(0.021, 0.004, 200);
    a[7] = f64::NAN;
    let groups = [
        Distribution {
            label: "NTSTW".into(),
            values: a,
            color: 0,
        },
        Distribution {
            label: "ANTSTW".into(),
            values: sample(0.017, 0.003, 200),
            color: 1,
        },
    ];
    render_histograms(
        "Monte Carlo: position RMSE over 200 runs (synthetic)",
        "position RMSE (m)",
        &groups,
        &dir.join("rmse_hist"),
    )?;
    let env = |color: usize, gain: f64, noise: &mut Noise| EnvelopeGroup {
        label: if color == 0 { "NTSTW" } else { "ANTSTW" }.into(),
        x: t.to_vec(),
        runs: (0..50)
            .map(|_| {
                let k = gain * (1.0 + 0.3 * noise.next());
                let ph = noise.next();
                t.iter()
                    .map(|&t| k * (-0.3 * t).exp() * (2.0 * t + ph).cos() + 0.002 * noise.next())
                    .collect()
            })
            .collect(),
        color,
    };
    let env_groups = [env(0, 0.08, noise), env(1, 0.05, noise)];
    render_envelope(
        "Monte Carlo: error in x over 50 runs (synthetic)",
        "t (s)",
        "e_x (m)",
        &env_groups,
        &dir.join("envelope"),
    )?;
    Ok(())
}

/// Writes `index.html` (a summary table and the figures) and `summary.md` in `dir`.
fn write_page(dir: &Path) -> Result<(), ReportError> {
    let headers = ["controller", "RMSE x (m)", "RMSE z (m)", "chattering (N/s)"];
    let rows = vec![
        vec![
            "NTSTW".into(),
            "0.0213".into(),
            "0.0102".into(),
            "41.7".into(),
        ],
        vec![
            "ANTSTW <adaptive>".into(),
            "0.0171".into(),
            "0.0097".into(),
            "38.2".into(),
        ],
    ];
    let mut page = HtmlPage::new("uam-report demo");
    page.paragraph("Synthetic data shaped like the paper-free scenario; nothing here is a result.")
        .heading("Summary")
        .table(&headers, &rows)
        .heading("Figures");
    for (file, caption) in [
        ("tracking.png", "Tracking and errors, 8 panels."),
        ("zoom.png", "Fixed ranges: lines are clipped at the frame."),
        ("paths3d.png", "Paths of the vehicle and the end effector."),
        ("rmse_hist.png", "Distribution of the position RMSE."),
        ("envelope.png", "Median and 5-95 % band over runs."),
    ] {
        page.figure_png_file(dir.join(file), caption)?;
    }
    page.write(dir.join("index.html"))?;
    uam_report::write_atomic(
        dir.join("summary.md"),
        markdown_table(&headers, &rows).as_bytes(),
    )
}

fn main() -> Result<(), ReportError> {
    let dir = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/tmp/uam-demo"));
    ensure_dir(&dir)?;
    let dt = 0.01;
    let t: Vec<f64> = (0..6000).map(|k| k as f64 * dt).collect();
    let refs: Vec<[f64; 4]> = t.iter().map(|&t| reference(t)).collect();
    let mut noise = Noise(0x2545_f491_4f6c_dd1d);

    let (mut panels, errors) = tracking_panels(&t, &refs, dt, &mut noise);
    panels.push(thrust_panel(&t, &mut noise));
    panels.extend(error_panels(&t, &errors));
    let fig = Figure::new(
        "paper-free: NTSTW and ANTSTW (synthetic demo data)",
        panels,
        2,
    );
    // The 8 x 3 x 6000 figure, timed.
    time_render(&fig, &dir.join("tracking"))?;

    // A zoomed panel with fixed ranges (lines clipped at the frame).
    let mut zoom = fig.panels[4].clone();
    zoom.title = "Rotor thrusts, 49-51 s (fixed ranges)".into();
    zoom.x_range = Some((49.0, 51.0));
    zoom.y_range = Some((3.0, 5.5));
    render(&Figure::new("", vec![zoom], 1), &dir.join("zoom"))?;

    // 3-D paths: vehicle and end effector; Monte Carlo: distributions and envelopes.
    render_paths(&refs, &dir)?;
    render_monte_carlo(&t, &mut noise, &dir)?;
    write_page(&dir)?;
    println!("wrote {}", dir.display());
    Ok(())
}
