//! The same scenario run twice gives byte-identical result folders: traces,
//! metrics, summary, page, SVG and PNG figures, whatever the number of threads.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Every file under `dir` by its path relative to `dir`, with its bytes.
fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(base: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(base, &p, out);
            } else {
                out.insert(
                    p.strip_prefix(base).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// Runs `uam run <scenario> --out <out> --duration 2` with `threads` worker threads.
fn run(scenario: &Path, out: &Path, threads: usize) {
    let o = Command::new(env!("CARGO_BIN_EXE_uam"))
        .arg("run")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .args(["--duration", "2"])
        .env("RAYON_NUM_THREADS", threads.to_string())
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn assert_identical(scenario: &Path) {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    run(scenario, &a, 1);
    run(scenario, &b, 4);
    let (ta, tb) = (tree(&a), tree(&b));
    assert_eq!(
        ta.keys().collect::<Vec<_>>(),
        tb.keys().collect::<Vec<_>>(),
        "the same files"
    );
    for ext in ["csv", "json", "md", "html", "svg", "png"] {
        assert!(
            ta.keys().any(|p| p.extension().is_some_and(|e| e == ext)),
            "a .{ext} file is written: {:?}",
            ta.keys().collect::<Vec<_>>()
        );
    }
    for (p, bytes) in &ta {
        assert!(
            bytes == &tb[p],
            "{} differs between two runs of {}",
            p.display(),
            scenario.display()
        );
        assert!(
            !p.to_string_lossy().contains(".tmp-"),
            "temporary file left: {}",
            p.display()
        );
    }
}

#[test]
fn paper_scenario_twice_gives_identical_files() {
    assert_identical(&root().join("scenarios/paper-free.toml"));
}

#[test]
fn random_effects_are_reproducible_from_the_seed() {
    // Gusts, measurement noise and jitter draw from the scenario's seeded generator: the same
    // seed, the same bytes.
    let dir = tempfile::tempdir().unwrap();
    let params = root().join("params/default.toml").canonicalize().unwrap();
    let text = format!(
        r#"name = "seeded"
plant_params = {params:?}
duration = 2.0

[[events]]
kind = "payload"
time = 1.0
mass = 0.025

[effects]
seed = 7
jitter = 0.002
rotor_lag = 0.02
noise = {{ xi_std = [0.001, 0.001, 0.001, 0.0005, 0.0005, 0.0005, 0.001, 0.001] }}

[[effects.wind]]
kind = "gust"
sigma = [0.3, 0.3, 0.1]
correlation_time = 0.5

[[controllers]]
name = "ANTSTW"
law = "antstw"

[[controllers]]
name = "PD"
law = "pd"

[metrics]
windows = [{{ name = "payload", start = 1.0, end = 2.0 }}]
"#
    );
    let path = dir.path().join("seeded.toml");
    std::fs::write(&path, text).unwrap();
    assert_identical(&path);
}
