//! Thinning keeps what the eye must see.

use uam_plot::decimate_minmax;

#[test]
fn spikes_survive_decimation() {
    let n = 60_000;
    let x: Vec<f64> = (0..n).map(|k| k as f64 * 1e-3).collect();
    let mut y: Vec<f64> = (0..n)
        .map(|k| 1e-3 * ((k * 7919 % 13) as f64 - 6.0))
        .collect();
    // Single-sample spikes, up and down, each in a pixel column of its own.
    let spikes = [
        (1234, 5.0),
        (20_001, -3.0),
        (33_333, 2.5),
        (59_998, -7.0),
        (0, 4.0),
    ];
    for &(k, v) in &spikes {
        y[k] = v;
    }
    let columns = 500;
    let lines = decimate_minmax(&x, &y, (0.0, 60.0), columns);
    assert_eq!(lines.len(), 1);
    let line = &lines[0];
    assert!(
        line.len() <= 4 * (columns + 1),
        "{} points kept",
        line.len()
    );
    assert!(line.len() >= columns, "{} points kept", line.len());
    for &(k, v) in &spikes {
        assert!(
            line.iter().any(|&(px, py)| px == x[k] && py == v),
            "spike at index {k} ({v}) lost"
        );
    }
    // Order is kept, and the first and last points too.
    assert!(line.windows(2).all(|w| w[0].0 <= w[1].0));
    assert_eq!(line[0], (x[0], y[0]));
    assert_eq!(*line.last().unwrap(), (x[n - 1], y[n - 1]));
    // Every column keeps its own extremes: the thinned line spans the same values.
    let ymax = y.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let ymin = y.iter().copied().fold(f64::INFINITY, f64::min);
    let kept_max = line.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    let kept_min = line.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    assert_eq!((kept_min, kept_max), (ymin, ymax));
}

#[test]
fn chattering_keeps_its_envelope_in_every_column() {
    // A square wave switching every sample: per column the band from -1 to +1 must remain.
    let n = 6000;
    let x: Vec<f64> = (0..n).map(|k| k as f64).collect();
    let y: Vec<f64> = (0..n)
        .map(|k| if k % 2 == 0 { 1.0 } else { -1.0 })
        .collect();
    let columns = 300;
    let line = &decimate_minmax(&x, &y, (0.0, n as f64), columns)[0];
    let width = n as f64 / columns as f64;
    for c in 0..columns {
        let in_col: Vec<f64> = line
            .iter()
            .filter(|p| (p.0 / width).floor() as usize == c)
            .map(|p| p.1)
            .collect();
        assert!(
            in_col.contains(&1.0) && in_col.contains(&-1.0),
            "column {c}: {in_col:?}"
        );
    }
}

#[test]
fn non_finite_points_break_the_line() {
    let x = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
    let y = [0.0, 1.0, f64::NAN, 3.0, f64::INFINITY, 5.0, 6.0];
    let lines = decimate_minmax(&x, &y, (0.0, 6.0), 1000);
    assert_eq!(
        lines,
        vec![
            vec![(0.0, 0.0), (1.0, 1.0)],
            vec![(3.0, 3.0)],
            vec![(5.0, 5.0), (6.0, 6.0)]
        ]
    );
    assert!(decimate_minmax(&[f64::NAN; 3], &[1.0; 3], (0.0, 1.0), 10).is_empty());
    assert!(decimate_minmax(&[], &[], (0.0, 1.0), 10).is_empty());
    // A zero-width range puts everything in one column: first, min, max, last.
    let lines = decimate_minmax(
        &[1.0, 1.0, 1.0, 1.0, 1.0],
        &[0.0, -2.0, 5.0, 1.0, 0.5],
        (1.0, 1.0),
        10,
    );
    assert_eq!(
        lines,
        vec![vec![(1.0, 0.0), (1.0, -2.0), (1.0, 5.0), (1.0, 0.5)]]
    );
}
