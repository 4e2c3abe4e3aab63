//! Figures: both pictures drawn, labels present, awkward data survived, bad input refused,
//! speed.
// Tests are exempt from the workspace's 80-line rule: a test reads as one sequence of steps.
#![allow(clippy::too_many_lines)]

mod common;

use common::{assert_png, assert_svg};
use uam_plot::{
    render, render_envelope, render_histograms, render_paths_3d, Distribution, EnvelopeGroup,
    Figure, Panel, PlotError, Series, Series3, SeriesStyle,
};

fn time_axis(n: usize) -> Vec<f64> {
    (0..n).map(|k| k as f64 * 0.01).collect()
}

#[test]
fn render_draws_png_and_svg_with_labels() {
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
    let drawn = render(&fig).unwrap();
    assert_eq!(drawn.size, fig.pixel_size());
    assert_png(&drawn.png, 10_000, drawn.size);
    assert_svg(&drawn.svg);
    let svg = &drawn.svg;
    assert!(svg.contains(&format!(
        "width=\"{}\" height=\"{}\"",
        drawn.size.0, drawn.size.1
    )));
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
    // Drawing is deterministic: the same figure gives the same bytes.
    assert_eq!(render(&fig).unwrap(), drawn);
}

#[test]
fn awkward_series_do_not_panic() {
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
    let drawn = render(&fig).unwrap();
    assert_png(&drawn.png, 5_000, fig.pixel_size());
    assert_svg(&drawn.svg);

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
    let drawn = render_histograms("degenerate", "RMSE (m)", &groups).unwrap();
    assert_png(&drawn.png, 5_000, drawn.size);
    assert_svg(&drawn.svg);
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
    let drawn = render_envelope("envelope", "t (s)", "e (m)", &env).unwrap();
    assert_png(&drawn.png, 5_000, drawn.size);
    let drawn = render_paths_3d(
        "nothing finite",
        &[Series3::new(
            "nan",
            vec![f64::NAN],
            vec![0.0],
            vec![0.0],
            SeriesStyle::solid(0),
        )],
    )
    .unwrap();
    assert_png(&drawn.png, 5_000, drawn.size);
    let drawn = render_paths_3d("no paths", &[]).unwrap();
    assert_svg(&drawn.svg);
}

#[test]
fn inconsistent_figures_are_errors() {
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
    let err = render(&bad_len).unwrap_err();
    assert!(matches!(err, PlotError::InvalidInput { .. }), "{err}");
    assert!(err.to_string().contains("short"), "{err}");
    assert!(err.to_string().contains("panel 1"), "{err}");
    let invalid =
        |r: Result<uam_plot::Rendered, PlotError>| matches!(r, Err(PlotError::InvalidInput { .. }));

    let mut zero_cols = Figure::new("", vec![Panel::new("p", "", "")], 1);
    zero_cols.columns = 0;
    assert!(invalid(render(&zero_cols)));

    let bad_range = Figure::new(
        "",
        vec![Panel {
            x_range: Some((1.0, 1.0)),
            ..Panel::new("p", "", "")
        }],
        1,
    );
    assert!(invalid(render(&bad_range)));
    assert!(invalid(render(&Figure::new("", vec![], 1))));
    let mut tiny = Figure::new("", vec![Panel::new("p", "", "")], 1);
    tiny.panel_size = (10, 10);
    assert!(invalid(render(&tiny)));
    assert!(invalid(render_histograms("", "", &[])));
    let bad3 = Series3::new("p", vec![0.0], vec![], vec![0.0], SeriesStyle::solid(0));
    let err = render_paths_3d("", &[bad3]).unwrap_err();
    assert!(err.to_string().contains("0 y"), "{err}");
}

#[test]
fn distributions_and_paths_carry_their_labels() {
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
    let svg = render_histograms("RMSE", "position RMSE (m)", &groups)
        .unwrap()
        .svg;
    assert_svg(&svg);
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
    let drawn = render_paths_3d("paths", &[p]).unwrap();
    assert_png(&drawn.png, 10_000, drawn.size);
    let svg = drawn.svg;
    assert_svg(&svg);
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
    let svg = render_envelope("env", "t (s)", "e_x (m)", &env)
        .unwrap()
        .svg;
    assert_svg(&svg);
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

/// 8 panels x 3 series x 6000 points draw as a valid PNG, and the SVG holds the decimated
/// series, not every point (speed itself is measured by benchmarks, not here).
#[test]
fn big_figure_is_decimated_for_drawing() {
    let fig = big_figure();
    let drawn = render(&fig).unwrap();
    assert_png(&drawn.png, 50_000, fig.pixel_size());
    let raw_points = 8 * 3 * 6000;
    // An undecimated polyline needs at least two numbers of a few characters per point.
    assert!(
        drawn.svg.len() < raw_points * 8,
        "SVG of {} bytes for {raw_points} points: not decimated",
        drawn.svg.len()
    );
}
