//! `uam convergence` end to end, through the real binary, on a 2 s scenario and a 3-case
//! campaign written here: exit 0, `convergence.csv` with every metric of every run at every
//! setting (the reference agreeing with itself exactly), `convergence.md` with a table per
//! file; bad input exits 2 before anything runs, naming the file.

mod support;

use support::{read_text, uam_fails, uam_ok};

const SCENARIO: &str = r#"
name = "short"
duration = 2.0
[reference]
kind = "paper"
[metrics]
windows = [{ name = "late", start = 1.0, end = 2.0 }]
[[controllers]]
name = "NTSTW"
law = "ntstw"
[[controllers]]
name = "PD"
law = "pd"
"#;

const BASE: &str = r#"
name = "short-base"
duration = 2.0
[reference]
kind = "paper"
[[events]]
kind = "payload"
time = 1.0
mass = 0.025
[effects]
seed = 1
wind = [{ kind = "gust", sigma = [0.3, 0.3, 0.15], correlation_time = 1.0 }]
[effects.noise]
xi_std = [0.005, 0.005, 0.005, 0.00175, 0.00175, 0.00175, 0.00175, 0.00175]
[metrics]
windows = []
[[controllers]]
name = "NTSTW"
law = "ntstw"
"#;

const CAMPAIGN: &str = r#"
name = "few"
base = "base.toml"
runs = 5
seed = 3
steady_from = 0.5
payload_window = 0.5
[[vary]]
target = "events[0].mass"
dist = { kind = "uniform", low = 0.0, high = 0.05 }
"#;

#[test]
fn convergence_writes_every_metric_of_every_setting() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("short.toml"), SCENARIO).unwrap();
    std::fs::write(d.join("base.toml"), BASE).unwrap();
    std::fs::write(d.join("few.toml"), CAMPAIGN).unwrap();
    let stdout = uam_ok(
        d,
        &[
            "convergence",
            "short.toml",
            "few.toml",
            "--cases",
            "3",
            "--out",
            "conv",
        ],
    );
    assert!(stdout.contains("== short: 2 runs per setting"), "{stdout}");
    assert!(
        stdout.contains("== few (cases 0-2): 3 runs per setting"),
        "{stdout}"
    );

    let mut csv = csv::Reader::from_path(d.join("conv/convergence.csv")).unwrap();
    let headers = csv.headers().unwrap().clone();
    let col = |name: &str| headers.iter().position(|h| h == name).unwrap();
    let (source, integ, run, metric) =
        (col("source"), col("integrator"), col("run"), col("metric"));
    let (reference, value, within) = (col("reference"), col("value"), col("within"));
    let rows: Vec<csv::StringRecord> = csv.records().map(|r| r.unwrap()).collect();
    let settings: std::collections::BTreeSet<&str> = rows.iter().map(|r| &r[integ]).collect();
    for s in [
        "RK4 1 ms",
        "RK4 0.5 ms",
        "DP45 tol 1e-12",
        "RK4 1 ms, xi(0) + 1e-15 [+-+-+-+-]",
        "RK4 2 ms",
        "RK4 2.5 ms",
        "RK4 5 ms",
        "RK4 10 ms",
        "DP45 tol 1e-6",
        "DP45 tol 1e-8",
        "DP45 tol 1e-10",
    ] {
        assert!(settings.contains(s), "{s} missing from {settings:?}");
    }
    // Every leaf of the scenario's metrics, for both controllers, at every setting.
    let scenario_rows = |s: &str| {
        rows.iter()
            .filter(|r| &r[source] == "short" && &r[integ] == s)
            .count()
    };
    let n_ref = scenario_rows("RK4 1 ms");
    assert!(n_ref > 2 * 100, "{n_ref} rows");
    assert_eq!(scenario_rows("DP45 tol 1e-8"), n_ref);
    assert!(rows
        .iter()
        .any(|r| &r[run] == "PD" && &r[metric] == "windows.late.eta2.rmse"));
    // The campaign's rows: what runs.csv reports of each run.
    assert!(rows
        .iter()
        .any(|r| &r[run] == "case 2 / NTSTW" && &r[metric] == "run.pos_rmse_payload"));
    // The reference against itself: equal, within.
    for r in rows.iter().filter(|r| &r[integ] == "RK4 1 ms") {
        assert_eq!(&r[reference], &r[value], "{r:?}");
        assert_eq!(&r[within], "true", "{r:?}");
    }

    let md = read_text(&d.join("conv/convergence.md"));
    assert!(
        md.starts_with("# Convergence of the integrator settings"),
        "{md}"
    );
    assert!(
        md.contains("## short") && md.contains("## few (cases 0-2)"),
        "{md}"
    );
    assert!(md.contains("| RK4 5 ms "), "{md}");
}

#[test]
fn convergence_bad_input_exits_2_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("bad.toml"), "name = \"x\"\nduration = -1.0\n").unwrap();
    let err = uam_fails(d, &["convergence", "bad.toml", "--out", "conv"], 2);
    assert!(err.contains("bad.toml"), "{err}");
    assert!(!d.join("conv").exists(), "nothing is written on bad input");
    std::fs::write(d.join("short.toml"), SCENARIO).unwrap();
    let err = uam_fails(d, &["convergence", "short.toml", "--cases", "0"], 2);
    assert!(err.contains("--cases"), "{err}");
}

/// A line of `convergence.csv` with its `seconds` field (the fifth, a wall time) replaced
/// by `S`; a comma inside a quoted field does not end it.
fn mask_seconds(line: &str) -> String {
    let (mut out, mut field, mut quoted) = (String::new(), 0, false);
    for ch in line.chars() {
        if ch == '"' {
            quoted = !quoted;
        }
        if ch == ',' && !quoted {
            field += 1;
            out.push(ch);
            if field == 4 {
                out.push('S');
            }
        } else if field != 4 || quoted {
            out.push(ch);
        }
    }
    out
}

/// The cells `columns` (1-based) of every row of a table replaced by `T` (the wall-time
/// columns of a summary table).
fn mask_times(text: &str, columns: &[usize]) -> String {
    text.lines()
        .map(|l| {
            if l.starts_with("| ") && !l.starts_with("| integrator") {
                let mut cells: Vec<&str> = l.split('|').collect();
                for c in columns {
                    cells[*c] = "T";
                }
                cells.join("|")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// FNV-1a (64 bits): a fingerprint of a text too long to keep as a snapshot.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// What `uam convergence` writes and prints is pinned, on the scenario and two cases of the
/// campaign above: `convergence.md` and the fingerprint of the 3614-line `convergence.csv`
/// are those of the command before the study became a library operation (only the wall
/// times differ from run to run); the terminal's text is the same but for its tables, which
/// fit 100 columns.
#[test]
fn convergence_output_is_pinned() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("short.toml"), SCENARIO).unwrap();
    std::fs::write(d.join("base.toml"), BASE).unwrap();
    std::fs::write(d.join("few.toml"), CAMPAIGN).unwrap();
    let args = [
        "convergence",
        "short.toml",
        "few.toml",
        "--cases",
        "2",
        "--out",
        "conv",
    ];
    let stdout = uam_ok(d, &args);
    let snapshots = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots");
    let expected = |f: &str| read_text(&snapshots.join("convergence").join(f));
    assert_eq!(
        mask_times(&stdout, &[3]),
        mask_times(&expected("stdout.txt"), &[3])
    );
    assert!(stdout.lines().all(|l| l.chars().count() <= 100), "{stdout}");
    let full = read_text(&d.join("conv/convergence.md"));
    // The campaign's statistics section follows the pinned text, which is unchanged.
    let (md, stats) = full
        .split_once("\n## few (cases 0-1): statistics")
        .expect("a statistics section for the campaign");
    assert!(stats.contains("Passes: "), "{stats}");
    assert!(d.join("conv/statistics.csv").is_file());
    let md = md.to_string();
    assert_eq!(
        mask_times(&md, &[4, 5]),
        mask_times(&expected("convergence.md"), &[4, 5])
    );
    let csv = read_text(&d.join("conv/convergence.csv"));
    let lines: Vec<&str> = csv.split('\n').collect();
    assert_eq!(lines.len(), 3614);
    let masked: Vec<String> = lines
        .iter()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                l.to_string()
            } else {
                mask_seconds(l)
            }
        })
        .collect();
    assert_eq!(fnv1a(masked.join("\n").as_bytes()), 0x0fa4_e44f_1b42_2bef);
}
