//! Figures: files written, labels present, awkward data survived, bad input refused, speed.

mod common;

use std::time::Instant;

use common::{assert_png, assert_svg, temp_files};
use uam_report::{
    render, render_envelope, render_histograms, render_paths_3d, Distribution, EnvelopeGroup,
    Figure, Panel, ReportError, Series, Series3, SeriesStyle,
};

fn time_axis(n: usize) -> Vec<f64> {
    (0..n).map(|k| k as f64 * 0.01).collect()
}

#[test]
fn render_writes_png_and_svg_with_labels() {
    let dir = tempfile::tempdir().unwrap();
    let t = time_axis(6000);
    let x: Vec<f64> = t.iter().map(|t| 0.5 * (0.5 * t).cos()).collect();
    let xd: Vec<f64> = t.iter().map(|t| 0.5 * (0.5 * t - 0.05).cos()).collect();
    let e: Vec<f64> = x.iter().zip(&xd).map(|(a, b)| a - b).collect();
    let fig = Figure::new(
        "Tracking <paper-free>",
        vec![
            Panel::new("Position x", "t (s)", "x (m)")
                .with_series(Series::new(
                    "measured x",
                    t.clone(),
                    x,
                    SeriesStyle::solid(0),
                ))
                .with_series(Series::new(
                    "reference x_d",
                    t.clone(),
                    xd,
                    SeriesStyle::dashed(6),
                )),
            Panel::new("Error", "time t (s)", "e_x (m)").with_series(Series::new(
                "error & co",
                t,
                e,
                SeriesStyle::solid(1),
            )),
        ],
        2,
    );
    let stem = dir.path().join("tracking");
    render(&fig, &stem).unwrap();

    assert_png(&dir.path().join("tracking.png"), 10_000);
    let svg = assert_svg(&dir.path().join("tracking.svg"));
    for label in [
        "measured x",
        "reference x_d",
        "t (s)",
        "time t (s)",
        "x (m)",
        "e_x (m)",
        "Position x",
        "error &amp; co",
        "Tracking &lt;paper-free&gt;",
    ] {
        assert!(svg.contains(label), "the SVG lacks {label:?}");
    }
    assert!(temp_files(dir.path()).is_empty());
    // Exactly the two figure files, nothing else.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
}

#[test]
fn awkward_series_do_not_panic() {
    let dir = tempfile::tempdir().unwrap();
    let t = time_axis(500);
    let nan = vec![f64::NAN; 500];
    let constant = vec![3.0; 500];
    let mut holes: Vec<f64> = t.iter().map(|t| t.sin()).collect();
    for k in (0..500).step_by(7) {
        holes[k] = f64::NAN;
    }
    holes[100] = f64::INFINITY;
    holes[200] = f64::NEG_INFINITY;
    let isolated: Vec<f64> = (0..500)
        .map(|k| if k % 2 == 0 { k as f64 } else { f64::NAN })
        .collect();
    let huge = vec![1e300, -1e300, 1e300];
    let panels = vec![
        Panel::new("NaN only", "t (s)", "y (-)").with_series(Series::new(
            "nan",
            t.clone(),
            nan.clone(),
            SeriesStyle::solid(0),
        )),
        Panel::new("empty", "t (s)", "y (-)").with_series(Series::new(
            "empty",
            vec![],
            vec![],
            SeriesStyle::solid(1),
        )),
        Panel::new("no series at all", "", ""),
        Panel::new("constant", "t (s)", "y (-)").with_series(Series::new(
            "three",
            t.clone(),
            constant.clone(),
            SeriesStyle::dashed(2),
        )),
        Panel::new("constant zero, one point", "t (s)", "y (-)").with_series(Series::new(
            "zero",
            vec![1.0],
            vec![0.0],
            SeriesStyle::solid(3),
        )),
        Panel::new("holes and infinities", "t (s)", "y (-)")
            .with_series(Series::new(
                "holes",
                t.clone(),
                holes,
                SeriesStyle::solid(4),
            ))
            .with_series(Series::new(
                "isolated points",
                t.clone(),
                isolated,
                SeriesStyle::solid(5),
            )),
        Panel::new("huge", "i (-)", "y (-)").with_series(Series::new(
            "huge",
            vec![0.0, 1.0, 2.0],
            huge,
            SeriesStyle::solid(6),
        )),
        Panel {
            x_range: Some((1.0, 2.0)),
            y_range: Some((-0.5, 0.5)),
            ..Panel::new("fixed ranges, data mostly outside", "t (s)", "y (-)")
                .with_series(Series::new("c", t.clone(), constant, SeriesStyle::solid(7)))
                .with_series(Series::new(
                    "sin",
                    t.clone(),
                    t.iter().map(|t| (9.0 * t).sin()).collect(),
                    SeriesStyle::solid(0),
                ))
        },
        Panel::new("x all NaN", "t (s)", "y (-)").with_series(Series::new(
            "nan x",
            nan,
            t,
            SeriesStyle::solid(1),
        )),
    ];
    let fig = Figure::new("awkward", panels, 3);
    render(&fig, &dir.path().join("awkward")).unwrap();
    assert_png(&dir.path().join("awkward.png"), 5_000);
    assert_svg(&dir.path().join("awkward.svg"));

    // Distribution figures with empty, NaN-only and constant groups.
    let groups = [
        Distribution {
            label: "empty".into(),
            values: vec![],
            color: 0,
        },
        Distribution {
            label: "nan only".into(),
            values: vec![f64::NAN; 4],
            color: 1,
        },
        Distribution {
            label: "constant".into(),
            values: vec![0.02; 30],
            color: 2,
        },
    ];
    render_histograms("degenerate", "RMSE (m)", &groups, &dir.path().join("hist")).unwrap();
    assert_png(&dir.path().join("hist.png"), 5_000);
    let env = [EnvelopeGroup {
        label: "short runs".into(),
        x: time_axis(100),
        runs: vec![
            vec![],
            vec![f64::NAN; 100],
            (0..50).map(f64::from).collect(),
        ],
        color: 0,
    }];
    render_envelope("envelope", "t (s)", "e (m)", &env, &dir.path().join("env")).unwrap();
    assert_png(&dir.path().join("env.png"), 5_000);
    render_paths_3d(
        "nothing finite",
        &[Series3::new(
            "nan",
            vec![f64::NAN],
            vec![0.0],
            vec![0.0],
            SeriesStyle::solid(0),
        )],
        &dir.path().join("p3"),
    )
    .unwrap();
    render_paths_3d("no paths", &[], &dir.path().join("p3b")).unwrap();
    assert_png(&dir.path().join("p3.png"), 5_000);
    assert!(temp_files(dir.path()).is_empty());
}

#[test]
fn inconsistent_figures_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("bad");
    let bad_len = Figure::new(
        "",
        vec![Panel::new("p", "t (s)", "y").with_series(Series::new(
            "short",
            vec![0.0, 1.0],
            vec![0.0],
            SeriesStyle::solid(0),
        ))],
        1,
    );
    let err = render(&bad_len, &stem).unwrap_err();
    assert!(matches!(err, ReportError::InvalidInput { .. }), "{err}");
    assert!(err.to_string().contains("short"), "{err}");

    let mut zero_cols = Figure::new("", vec![Panel::new("p", "", "")], 1);
    zero_cols.columns = 0;
    assert!(render(&zero_cols, &stem).is_err());

    let bad_range = Figure::new(
        "",
        vec![Panel {
            x_range: Some((1.0, 1.0)),
            ..Panel::new("p", "", "")
        }],
        1,
    );
    assert!(render(&bad_range, &stem).is_err());
    assert!(render(&Figure::new("", vec![], 1), &stem).is_err());
    assert!(render_histograms("", "", &[], &stem).is_err());
    let bad3 = Series3::new("p", vec![0.0], vec![], vec![0.0], SeriesStyle::solid(0));
    assert!(render_paths_3d("", &[bad3], &stem).is_err());
    // Nothing was written.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);

    // A missing directory is an I/O error naming the file.
    let err = render(
        &Figure::new("", vec![Panel::new("p", "", "")], 1),
        &dir.path().join("no/such/dir/fig"),
    )
    .unwrap_err();
    assert!(err.to_string().contains("fig"), "{err}");
}

#[test]
fn distributions_and_paths_carry_their_labels() {
    let dir = tempfile::tempdir().unwrap();
    let values = |m: f64| {
        (0..100)
            .map(|k| m + 0.001 * ((k * 37 % 100) as f64))
            .collect()
    };
    let groups = [
        Distribution {
            label: "NTSTW".into(),
            values: values(0.02),
            color: 0,
        },
        Distribution {
            label: "ANTSTW".into(),
            values: values(0.017),
            color: 1,
        },
    ];
    render_histograms("RMSE", "position RMSE (m)", &groups, &dir.path().join("h")).unwrap();
    let svg = assert_svg(&dir.path().join("h.svg"));
    for s in [
        "NTSTW (n = 100)",
        "ANTSTW (n = 100)",
        "position RMSE (m)",
        "runs",
    ] {
        assert!(svg.contains(s), "histogram SVG lacks {s:?}");
    }

    let t = time_axis(3000);
    let p = Series3::new(
        "vehicle p_WB",
        t.iter().map(|t| t.cos()).collect(),
        t.iter().map(|t| t.sin()).collect(),
        t.iter().map(|t| 0.1 * t).collect(),
        SeriesStyle::solid(0),
    );
    render_paths_3d("paths", &[p], &dir.path().join("p")).unwrap();
    assert_png(&dir.path().join("p.png"), 10_000);
    let svg = assert_svg(&dir.path().join("p.svg"));
    for s in ["vehicle p_WB", "x (m)", "y (m)", "z (m)", "start", "end"] {
        assert!(svg.contains(s), "3-D SVG lacks {s:?}");
    }

    let env = [EnvelopeGroup {
        label: "ANTSTW".into(),
        x: t.clone(),
        runs: (0..20)
            .map(|r| t.iter().map(|t| (t + r as f64 * 0.01).sin()).collect())
            .collect(),
        color: 1,
    }];
    render_envelope("env", "t (s)", "e_x (m)", &env, &dir.path().join("e")).unwrap();
    let svg = assert_svg(&dir.path().join("e.svg"));
    for s in [
        "ANTSTW: median (20 runs)",
        "ANTSTW: 5\u{2013}95 %",
        "e_x (m)",
    ] {
        assert!(svg.contains(s), "envelope SVG lacks {s:?}");
    }
    // The band is drawn as a translucent polygon.
    assert!(svg.contains("<polygon"), "no band polygon");
}

/// The figure of the performance target: 8 panels x 3 series x 6000 points.
fn big_figure() -> Figure {
    let t = time_axis(6000);
    let panels = (0..8)
        .map(|p| {
            let mut panel = Panel::new(format!("panel {p}"), "t (s)", "y (m)");
            for s in 0..3 {
                let y = t
                    .iter()
                    .enumerate()
                    .map(|(k, t)| {
                        (t * (1.0 + s as f64)).sin() + 0.05 * (((k * 7919) % 101) as f64 / 101.0)
                    })
                    .collect();
                panel.series.push(Series::new(
                    format!("s{s}"),
                    t.clone(),
                    y,
                    SeriesStyle::solid(s),
                ));
            }
            panel
        })
        .collect();
    Figure::new("8 x 3 x 6000", panels, 2)
}

#[test]
fn big_figure_renders_fast() {
    let dir = tempfile::tempdir().unwrap();
    let fig = big_figure();
    let stem = dir.path().join("big");
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let start = Instant::now();
        render(&fig, &stem).unwrap();
        best = best.min(start.elapsed().as_secs_f64());
    }
    assert_png(&dir.path().join("big.png"), 50_000);
    eprintln!(
        "8 x 3 x 6000 points to PNG + SVG: best of 3 {:.1} ms",
        best * 1e3
    );
    if !cfg!(debug_assertions) {
        assert!(
            best < 0.3,
            "took {best:.3} s, the target is well under 0.3 s"
        );
    }
}
