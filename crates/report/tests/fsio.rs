//! Atomic writing of files: complete or absent, never half-written, nothing left behind.

mod common;

use common::temp_files;
use serde::{Deserialize, Serialize};
use uam_report::{
    format_f64, write_atomic, write_atomic_with, write_csv_atomic, write_json_atomic, CsvFile,
    ReportError,
};

#[test]
fn write_atomic_creates_and_replaces() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("metrics.txt");
    write_atomic(&path, b"a long first version of the file\n").unwrap();
    assert_eq!(
        std::fs::read(&path).unwrap(),
        b"a long first version of the file\n"
    );
    // A shorter replacement leaves no tail of the old content.
    write_atomic(&path, b"short\n").unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), b"short\n");
    write_atomic(&path, b"").unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), b"");
    assert!(
        temp_files(dir.path()).is_empty(),
        "{:?}",
        temp_files(dir.path())
    );
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn a_failed_write_leaves_the_old_file_and_no_temporary() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("figure.png");
    write_atomic(&path, b"old").unwrap();
    let err = write_atomic_with(&path, |tmp| {
        // The producer writes half a file, then fails.
        std::fs::write(tmp, b"half").unwrap();
        Err(ReportError::Font {
            message: "simulated failure".into(),
        })
    })
    .unwrap_err();
    assert!(err.to_string().contains("simulated failure"));
    assert_eq!(std::fs::read(&path).unwrap(), b"old");
    assert!(
        temp_files(dir.path()).is_empty(),
        "{:?}",
        temp_files(dir.path())
    );

    // The temporary path handed to a producer keeps the extension of the target.
    write_atomic_with(&path, |tmp| {
        assert_eq!(tmp.extension().unwrap(), "png");
        assert_eq!(tmp.parent(), path.parent());
        std::fs::write(tmp, b"new").map_err(|e| ReportError::Io {
            path: tmp.into(),
            source: e,
        })
    })
    .unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), b"new");
    assert!(temp_files(dir.path()).is_empty());
}

#[test]
fn errors_name_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("missing-dir").join("out.json");
    let err = write_atomic(&path, b"x").unwrap_err();
    assert!(matches!(err, ReportError::Io { .. }));
    assert!(err.to_string().contains("out.json"), "{err}");
    // A path without a file name cannot be written atomically.
    assert!(matches!(
        write_atomic("/", b"x"),
        Err(ReportError::InvalidInput { .. })
    ));
}

#[derive(Serialize, Deserialize, Debug, PartialEq)]
struct Row {
    controller: String,
    rmse_m: f64,
    settled: bool,
}

#[test]
fn json_and_csv_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let rows = vec![
        Row {
            controller: "NTSTW".into(),
            rmse_m: 0.0213,
            settled: true,
        },
        Row {
            controller: "ANTSTW, \"adaptive\"".into(),
            rmse_m: 1e-7,
            settled: false,
        },
    ];
    let json = dir.path().join("metrics.json");
    write_json_atomic(&json, &rows).unwrap();
    let text = std::fs::read_to_string(&json).unwrap();
    assert!(text.ends_with('\n'));
    let back: Vec<Row> = serde_json::from_str(&text).unwrap();
    assert_eq!(back, rows);

    let csv_path = dir.path().join("metrics.csv");
    write_csv_atomic(&csv_path, &rows).unwrap();
    let mut reader = csv::Reader::from_path(&csv_path).unwrap();
    let back: Vec<Row> = reader.deserialize().map(|r| r.unwrap()).collect();
    assert_eq!(back, rows);
    assert!(temp_files(dir.path()).is_empty());
}

#[test]
fn csv_file_builds_in_memory_and_checks_widths() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trace.csv");
    let mut csv = CsvFile::new(&path, &["t_s", "x_m", "note"]).unwrap();
    csv.write_f64_row(&[0.0, 0.5, f64::NAN]).unwrap();
    csv.write_row(["0.01", "0.49", "a, b"]).unwrap();
    let err = csv.write_f64_row(&[1.0]).unwrap_err();
    assert!(err.to_string().contains("trace.csv"), "{err}");
    assert!(err.to_string().contains("1 fields"), "{err}");
    assert_eq!(csv.rows(), 2);
    // Nothing on disk before `finish`.
    assert!(!path.exists());
    csv.finish().unwrap();
    assert_eq!(
        std::fs::read_to_string(&path).unwrap(),
        "t_s,x_m,note\n0,0.5,NaN\n0.01,0.49,\"a, b\"\n"
    );
}

#[test]
fn numbers_read_back_exactly() {
    for v in [
        0.0,
        -0.0,
        1.0,
        0.1,
        1.0 / 3.0,
        1e-7,
        6.02e23,
        -1e300,
        5e-324,
        f64::MAX,
        123456.789,
    ] {
        let s = format_f64(v);
        assert_eq!(
            s.parse::<f64>().unwrap().to_bits(),
            v.to_bits(),
            "{v} -> {s}"
        );
        assert!(s.len() <= 24, "{v} -> {s}");
    }
    assert_eq!(format_f64(f64::NAN), "NaN");
    assert_eq!(format_f64(f64::INFINITY), "inf");
    assert_eq!(format_f64(f64::NEG_INFINITY), "-inf");
    assert_eq!(format_f64(0.25), "0.25");
    assert_eq!(format_f64(1e-7), "1e-7");
}
