//! `uam campaign` end to end, through the real binary, on a small campaign written here: a
//! 3 s base scenario (\[P\]'s trajectory, a payload, gusts, sensor noise, NTSTW and PD) and 8
//! cases varying the payload's mass and time and the base mass mismatch.
//!
//! - the result folder does not depend on `--threads`: every file byte-identical;
//! - `--shard 1/3`, `2/3`, `3/3` merged with `uam campaign merge` (given out of order) give
//!   the same folder as the whole run, byte for byte (CSV, JSON, Markdown, page, PNG, SVG),
//!   also when some shards hold only invalid cases;
//! - merge refuses missing, overlapping and foreign shards (exit 2, a message saying which);
//! - a case that diverges is a row with status `diverged` and its reason, and the campaign
//!   completes with exit 0;
//! - a bad campaign file exits 2 before running anything, naming the file, line, column and
//!   field.

mod support;

use std::collections::BTreeMap;
use std::path::Path;
use support::{assert_same_files, line_of, read_json, uam_fails, uam_ok};

/// The base scenario: \[P\]'s trajectory shortened to 3 s, with what the shipped robustness
/// campaign adds (gusts, noise, a mismatch to vary).
static BASE: std::sync::LazyLock<String> =
    std::sync::LazyLock::new(|| support::robust_base("small-base", 3.0, 1.5, ""));

/// The campaign: 8 cases, three varied values.
static CAMPAIGN: std::sync::LazyLock<String> =
    std::sync::LazyLock::new(|| support::small_campaign("small", 8, 3.0));

/// A folder with `base.toml` and `campaign.toml` (the given campaign text).
fn setup(campaign: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("base.toml"), BASE.as_str()).unwrap();
    std::fs::write(dir.path().join("campaign.toml"), campaign).unwrap();
    dir
}

/// Runs `uam campaign FILE --out OUT --quiet EXTRA...` in `dir`, which must exit 0.
fn campaign(dir: &Path, file: &str, out: &str, extra: &[&str]) {
    let mut args = vec!["campaign", file, "--out", out, "--quiet"];
    args.extend(extra);
    uam_ok(dir, &args);
}

/// The two folders hold the same files with the same bytes; `must` lists files that have
/// to be there.
fn assert_same_tree(a: &Path, b: &Path, must: &[&str]) {
    let ta = assert_same_files(a, b);
    for f in must {
        assert!(ta.contains_key(Path::new(f)), "{} has no {f}", a.display());
    }
}

const RESULTS: [&str; 9] = [
    "campaign.json",
    "runs.csv",
    "envelope.csv",
    "summary.json",
    "summary.md",
    "index.html",
    "figures/envelope.png",
    "figures/envelope.svg",
    "figures/pos_rmse.svg",
];

/// The rows of a `runs.csv` as maps from column name to value.
fn rows(path: &Path) -> Vec<BTreeMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            h.iter()
                .cloned()
                .zip(rec.iter().map(String::from))
                .collect()
        })
        .collect()
}

#[test]
fn results_do_not_depend_on_the_number_of_threads() {
    let d = setup(&CAMPAIGN);
    let p = d.path();
    campaign(p, "campaign.toml", "t1", &["--threads", "1"]);
    campaign(p, "campaign.toml", "t2", &["--threads", "2"]);
    assert_same_tree(&p.join("t1/small"), &p.join("t2/small"), &RESULTS);
    // Sanity: 8 cases x 2 controllers, in order of (case, controller), all completed.
    let r = rows(&p.join("t1/small/runs.csv"));
    assert_eq!(r.len(), 16);
    for (k, row) in r.iter().enumerate() {
        assert_eq!(row["run"], (k / 2).to_string());
        assert_eq!(row["controller"], ["NTSTW", "PD"][k % 2]);
        assert_eq!(row["status"], "completed", "{row:?}");
    }
    // The cases really differ.
    let masses: std::collections::BTreeSet<&String> =
        r.iter().map(|row| &row["events[0].mass"]).collect();
    assert_eq!(masses.len(), 8);
}

#[test]
fn merged_shards_equal_the_whole_run() {
    let d = setup(&CAMPAIGN);
    let p = d.path();
    campaign(p, "campaign.toml", "whole", &[]);
    for i in 1..=3 {
        campaign(
            p,
            "campaign.toml",
            &format!("s{i}"),
            &["--shard", &format!("{i}/3")],
        );
    }
    // The shards are slices: 0..2, 2..5, 5..8.
    for (i, n) in [(1, 2), (2, 3), (3, 3)] {
        assert_eq!(rows(&p.join(format!("s{i}/small/runs.csv"))).len(), 2 * n);
    }
    uam_ok(
        p,
        &[
            "campaign", "merge", "s3/small", "s1/small", "s2/small", "--out", "merged",
        ],
    );
    assert_same_tree(&p.join("whole/small"), &p.join("merged/small"), &RESULTS);
}

#[test]
fn merged_shards_equal_the_whole_run_when_a_shard_holds_only_invalid_cases() {
    // A payload at 5 s lies outside the 3 s run: those cases are `invalid`.
    let c = r#"name = "some-invalid"
base = "base.toml"
runs = 6
seed = 3
[[vary]]
target = "events[0].time"
dist = { kind = "choice", values = [1.0, 5.0] }
"#;
    let d = setup(c);
    let p = d.path();
    campaign(p, "campaign.toml", "whole", &[]);
    let mut dirs = Vec::new();
    for i in 1..=6 {
        campaign(
            p,
            "campaign.toml",
            &format!("s{i}"),
            &["--shard", &format!("{i}/6")],
        );
        dirs.push(format!("s{i}/some-invalid"));
    }
    let statuses = |dir: &str| -> Vec<String> {
        rows(&p.join(dir).join("runs.csv"))
            .into_iter()
            .map(|r| r["status"].clone())
            .collect()
    };
    let all_invalid: Vec<usize> = (0..6)
        .filter(|i| statuses(&dirs[*i]).iter().all(|s| s == "invalid"))
        .collect();
    let whole = statuses("whole/some-invalid");
    assert!(
        whole.contains(&"completed".to_string()) && !all_invalid.is_empty(),
        "the seed no longer gives both kinds of case: {whole:?}"
    );
    // An all-invalid shard first: its envelope has no samples at all.
    dirs.rotate_left(all_invalid[0]);
    let mut args = vec!["campaign", "merge"];
    args.extend(dirs.iter().map(|s| s.as_str()));
    args.extend(["--out", "merged"]);
    uam_ok(p, &args);
    assert_same_tree(
        &p.join("whole/some-invalid"),
        &p.join("merged/some-invalid"),
        &RESULTS,
    );
}

/// `uam campaign merge <dirs> --out bad` must exit 2 with a message containing `needle`
/// and write nothing.
fn refused(p: &Path, dirs: &[&str], needle: &str) {
    let mut args = vec!["campaign", "merge"];
    args.extend(dirs);
    args.extend(["--out", "bad"]);
    let err = uam_fails(p, &args, 2);
    assert!(
        err.contains(needle),
        "merge {dirs:?}: no `{needle}` in\n{err}"
    );
    assert!(!p.join("bad").exists(), "merge {dirs:?} wrote results");
}

#[test]
fn merge_refuses_missing_overlapping_and_foreign_shards() {
    let d = setup(&CAMPAIGN);
    let p = d.path();
    let run = |file: &str, out: &str, shard: &str| {
        campaign(p, file, out, &["--shard", shard, "--no-figures"])
    };
    for i in 1..=3 {
        run("campaign.toml", &format!("s{i}"), &format!("{i}/3"));
    }
    run("campaign.toml", "h1", "1/2"); // cases 0..4
    let other = CAMPAIGN.replace("seed = 5", "seed = 6");
    std::fs::write(p.join("other.toml"), other).unwrap();
    run("other.toml", "o3", "3/3");

    // Missing: 2..5.
    refused(
        p,
        &["s1/small", "s3/small"],
        "exactly once: expected one starting at case 2",
    );
    // Missing at the end: 5..8.
    refused(
        p,
        &["s1/small", "s2/small"],
        "shards cover cases 0..5 of 8: some are missing",
    );
    // Twice the same shard.
    refused(
        p,
        &["s1/small", "s2/small", "s2/small", "s3/small"],
        "do not cover the cases exactly once",
    );
    // Overlapping slices of different splits: 0..4 and 2..5.
    refused(
        p,
        &["h1/small", "s2/small", "s3/small"],
        "expected one starting at case 4, found 2..5",
    );
    // Another campaign (another seed: another fingerprint), with the same name.
    refused(
        p,
        &["s1/small", "s2/small", "o3/small"],
        "belongs to another campaign",
    );
    // Not a campaign folder at all.
    refused(p, &["s1/small", "nowhere"], "campaign.json");
    // Shard 2/3 (cases 2..5, 6 rows) whose runs.csv lost its last row, or whose
    // envelope.csv did.
    for (file, needle) in [
        ("runs.csv", "5 rows, not one per case 2..5"),
        ("envelope.csv", "5 rows, fewer than the 6 of runs.csv"),
    ] {
        let cut = p.join("cut");
        let _ = std::fs::remove_dir_all(&cut);
        std::fs::create_dir_all(&cut).unwrap();
        for f in ["campaign.json", "runs.csv", "envelope.csv"] {
            std::fs::copy(p.join("s2/small").join(f), cut.join(f)).unwrap();
        }
        let t = std::fs::read_to_string(cut.join(file)).unwrap();
        let mut lines: Vec<&str> = t.lines().collect();
        lines.pop();
        std::fs::write(cut.join(file), lines.join("\n") + "\n").unwrap();
        refused(p, &["s1/small", "cut", "s3/small"], needle);
    }
    // The complete set merges.
    uam_ok(
        p,
        &[
            "campaign",
            "merge",
            "s1/small",
            "s2/small",
            "s3/small",
            "--out",
            "good",
            "--no-figures",
        ],
    );
}

#[test]
fn a_diverging_case_is_a_result_and_the_campaign_completes() {
    // 20 kg at the end effector is far beyond the 40 N the rotors can give.
    let c = r#"name = "diverging"
base = "base.toml"
runs = 6
seed = 3
[[vary]]
target = "events[0].mass"
dist = { kind = "choice", values = [0.01, 20.0] }
[[vary]]
target = "events[0].time"
dist = { kind = "uniform", low = 0.2, high = 0.8 }
"#;
    let d = setup(c);
    let p = d.path();
    campaign(p, "campaign.toml", "out", &["--no-figures"]);
    let r = rows(&p.join("out/diverging/runs.csv"));
    assert_eq!(r.len(), 12);
    let mut diverged = 0;
    for row in &r {
        let heavy = row["events[0].mass"] == "20";
        let status = &row["status"];
        if heavy {
            assert_eq!(status, "diverged", "{row:?}");
            assert!(
                row["reason"].starts_with("diverged at t = ")
                    && row["reason"].contains("beyond the"),
                "{row:?}"
            );
            diverged += 1;
        } else {
            assert_eq!(status, "completed", "{row:?}");
            assert_eq!(row["reason"], "");
        }
    }
    assert!(
        diverged > 0 && diverged < 12,
        "the seed no longer gives both kinds"
    );
    // The summary counts completed runs only.
    let s = read_json(&p.join("out/diverging/summary.json"));
    for c in s["controllers"].as_array().unwrap() {
        let name = c["controller"].as_str().unwrap();
        let done = r
            .iter()
            .filter(|row| row["controller"] == name && row["status"] == "completed")
            .count();
        assert_eq!(c["runs"], 6);
        assert_eq!(c["completed"], done);
        let rate = c["success_rate"].as_f64().unwrap();
        assert!((rate - done as f64 / 6.0).abs() < 1e-12);
    }
    // The envelope of a diverged run stops (NaN) after its divergence; the others run to 3 s.
    let mut env = csv::Reader::from_path(p.join("out/diverging/envelope.csv")).unwrap();
    for (rec, row) in env.records().zip(&r) {
        let rec = rec.unwrap();
        let last = &rec[rec.len() - 1];
        if row["status"] == "diverged" {
            assert_eq!(last, "NaN", "{row:?}");
        } else {
            assert!(last.parse::<f64>().unwrap().is_finite(), "{row:?}");
        }
    }
}

/// `uam campaign bad.toml` with `file` as its text exits 2 and names `bad.toml:<line>:` and `field`.
fn rejected(file: &str, line: usize, field: &str, what: &str) {
    let d = setup(&CAMPAIGN);
    let p = d.path();
    std::fs::write(p.join("bad.toml"), file).unwrap();
    let err = uam_fails(p, &["campaign", "bad.toml", "--out", "out", "--quiet"], 2);
    let at = format!("bad.toml:{line}:");
    assert!(err.contains(&at), "no `{at}` in\n{err}");
    assert!(
        err.contains(&format!("field `{field}`")),
        "no field `{field}` in\n{err}"
    );
    assert!(err.contains(what), "no `{what}` in\n{err}");
    assert!(!p.join("out").exists(), "a bad campaign wrote results");
}

#[test]
fn bad_campaign_files_exit_2_naming_line_and_field() {
    // (edit from, to; text on the offending line; field named; what the message says)
    for (from, to, marker, field, what) in [
        (
            "seed = 5\n",
            "seed = 5\ncolour = \"red\"\n",
            "colour",
            "colour",
            "unknown field `colour`",
        ),
        (
            "events[0].time",
            "events[5].mass",
            "events[5].mass",
            "vary[1].target",
            "index 5 is beyond the array's 1 elements",
        ),
        (
            "effects.mismatch.base_mass",
            "effects.mismatch.base_mas",
            "base_mas\"",
            "vary[2].target",
            "unknown field `base_mas`",
        ),
        (
            "low = 0.5, high = 2.5",
            "low = 2.5, high = 0.5",
            "low = 2.5",
            "vary[1].dist",
            "low <= high",
        ),
    ] {
        let file = CAMPAIGN.replace(from, to);
        rejected(&file, line_of(&file, marker), field, what);
    }

    let bad_shard = setup(&CAMPAIGN);
    let err = uam_fails(
        bad_shard.path(),
        &[
            "campaign",
            "campaign.toml",
            "--shard",
            "4/3",
            "--out",
            "out",
            "--quiet",
        ],
        2,
    );
    assert!(err.contains("1 <= I <= N"));
}
