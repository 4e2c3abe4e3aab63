//! Figure files: both pictures written atomically next to each other, exactly as drawn;
//! errors name the file; nothing written for a figure that cannot be drawn.

mod common;

use common::{assert_png, assert_svg, temp_files};
use uam_report::{
    render, render_envelope, render_histograms, render_paths_3d, Distribution, EnvelopeGroup,
    Figure, Panel, ReportError, Series, Series3, SeriesStyle,
};

fn small_figure() -> Figure {
    let t: Vec<f64> = (0..600).map(|k| k as f64 * 0.1).collect();
    let z: Vec<f64> = t.iter().map(|t| 4.0 * (1.0 - (-0.5 * t).exp())).collect();
    let panel = Panel::new("Altitude", "t (s)", "z (m)").with_series(Series::new(
        "z & co",
        t,
        z,
        SeriesStyle::solid(0),
    ));
    Figure::new("Tracking <paper-free>", vec![panel], 1)
}

#[test]
fn render_writes_exactly_the_drawing() {
    let dir = tempfile::tempdir().unwrap();
    let fig = small_figure();
    // A dot in the stem is not an extension: the suffixes are appended.
    let stem = dir.path().join("tracking.v1");
    render(&fig, &stem).unwrap();

    let png = assert_png(&dir.path().join("tracking.v1.png"), 5_000);
    let svg = assert_svg(&dir.path().join("tracking.v1.svg"));
    let drawn = uam_plot::render(&fig).unwrap();
    assert_eq!(png, drawn.png, "the PNG file differs from the drawing");
    assert_eq!(svg, drawn.svg, "the SVG file differs from the drawing");
    for label in ["Altitude", "z &amp; co", "Tracking &lt;paper-free&gt;"] {
        assert!(svg.contains(label), "the SVG lacks {label:?}");
    }
    assert!(temp_files(dir.path()).is_empty());
    // Exactly the two figure files, nothing else.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);

    // Drawing again replaces both files.
    render(&fig, &stem).unwrap();
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
}

#[test]
fn every_kind_of_figure_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let t: Vec<f64> = (0..300).map(|k| k as f64 * 0.01).collect();
    let path = Series3::new(
        "p",
        t.iter().map(|t| t.cos()).collect(),
        t.iter().map(|t| t.sin()).collect(),
        t.clone(),
        SeriesStyle::solid(0),
    );
    render_paths_3d("paths", &[path], &dir.path().join("p3")).unwrap();
    let groups = [Distribution {
        label: "NTSTW".into(),
        values: (0..50).map(f64::from).collect(),
        color: 0,
    }];
    render_histograms("RMSE", "RMSE (m)", &groups, &dir.path().join("hist")).unwrap();
    let env = [EnvelopeGroup {
        label: "ANTSTW".into(),
        x: t.clone(),
        runs: (0..5)
            .map(|r| t.iter().map(|t| (t + r as f64).sin()).collect())
            .collect(),
        color: 1,
    }];
    render_envelope("env", "t (s)", "e (m)", &env, &dir.path().join("env")).unwrap();
    for stem in ["p3", "hist", "env"] {
        assert_png(&dir.path().join(format!("{stem}.png")), 5_000);
        assert_svg(&dir.path().join(format!("{stem}.svg")));
    }
    assert!(temp_files(dir.path()).is_empty());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 6);
}

#[test]
fn errors_name_the_file_and_nothing_is_written() {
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
    match &err {
        ReportError::InvalidInput { path, message } => {
            assert_eq!(path, &dir.path().join("bad.png"));
            assert!(message.contains("short"), "{err}");
        }
        other => panic!("expected InvalidInput, got {other}"),
    }
    let err = render_histograms("", "", &[], &stem).unwrap_err();
    assert!(matches!(err, ReportError::InvalidInput { .. }), "{err}");
    let bad3 = Series3::new("p", vec![0.0], vec![], vec![0.0], SeriesStyle::solid(0));
    let err = render_paths_3d("", &[bad3], &stem).unwrap_err();
    assert!(err.to_string().contains("bad.png"), "{err}");
    // Nothing was written.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);

    // A missing directory is an I/O error naming the file.
    let err = render(&small_figure(), &dir.path().join("no/such/dir/fig")).unwrap_err();
    assert!(matches!(err, ReportError::Io { .. }), "{err}");
    assert!(err.to_string().contains("fig"), "{err}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}
