//! A robot campaign's cases flown in lockstep groups of four (the default) give the very
//! records of the cases flown one by one (`Campaign::robot_lockstep(false)`), on one and on
//! two threads, for a number of runs that is not a multiple of four: the shipped robot
//! campaigns (`campaigns/quad-arm3-robustness.toml`: gusts, rotor lag, noise, link masses
//! the controllers do not know, payloads at other instants; the hextilt against the
//! parallel hexarotor; the throughput benchmark `bench/campaign/robot-hextilt.toml`), and a
//! campaign with every effect on (gusts, an impulse, lag, noise, delay, jitter, mismatch).
//! Compared as text: the records' NaN (a window a run lacks) compare equal so, and every
//! other number to the bit.

use std::path::{Path, PathBuf};
use uam_config::CampaignPlan;
use uam_test_support::repo;

/// The campaign file `src` with its `base` and `robot` made absolute (relative to
/// `src`'s folder, or to `base_dir` where given) and `runs` replaced, in `dir`.
fn shortened(dir: &Path, src: &Path, runs: usize, base: Option<&Path>) -> PathBuf {
    let text = std::fs::read_to_string(src).expect("campaign file");
    let mut doc: toml::Table = text.parse().expect("TOML");
    let folder = src.parent().expect("folder");
    for key in ["base", "robot"] {
        if let Some(p) = doc.get(key).and_then(|v| v.as_str()) {
            let full = folder.join(p);
            doc.insert(key.into(), full.to_string_lossy().into_owned().into());
        }
    }
    if let Some(b) = base {
        doc.insert("base".into(), b.to_string_lossy().into_owned().into());
    }
    doc.insert("runs".into(), (runs as i64).into());
    let out = dir.join(src.file_name().expect("name"));
    std::fs::write(&out, toml::to_string(&doc).expect("TOML")).expect("written");
    out
}

/// The records of every job of `plan`, in lockstep or one by one, on `threads` threads,
/// as text.
fn records(plan: &CampaignPlan, lockstep: bool, threads: usize) -> Vec<String> {
    let runner = plan.runner().robot_lockstep(lockstep);
    let jobs = runner.jobs(0..plan.file.runs);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    let recs = pool.install(|| plan.run_jobs_on(&runner, &jobs, &|_| {}, &|| false));
    assert_eq!(recs.len(), jobs.len());
    recs.iter().map(|r| format!("{r:?}")).collect()
}

/// Both paths, on one and two threads: the same records.
fn same_records(path: &Path) -> Vec<String> {
    let plan = CampaignPlan::load(path).unwrap_or_else(|e| panic!("{}: {e:?}", path.display()));
    assert!(plan.robot.is_some(), "{}: a robot campaign", path.display());
    let alone = records(&plan, false, 1);
    for (lockstep, threads) in [(true, 1), (true, 2), (false, 2)] {
        let got = records(&plan, lockstep, threads);
        for (j, (a, b)) in alone.iter().zip(&got).enumerate() {
            assert_eq!(
                a,
                b,
                "{}: job {j}, lockstep {lockstep}, {threads} threads",
                path.display()
            );
        }
    }
    alone
}

#[test]
fn shipped_robot_campaigns_give_the_same_records_in_lockstep() {
    let dir = tempfile::tempdir().expect("temp dir");
    for (file, runs) in [
        ("campaigns/quad-arm3-robustness.toml", 7),
        ("campaigns/hextilt-vs-parallel-hextilt.toml", 5),
        ("campaigns/hextilt-vs-parallel-parallel.toml", 3),
        ("bench/campaign/robot-hextilt.toml", 5),
    ] {
        let path = shortened(dir.path(), &repo::path(file), runs, None);
        let recs = same_records(&path);
        assert!(
            recs.iter().any(|r| r.contains("status: Completed")),
            "{file}: some run completes"
        );
    }
}

#[test]
fn every_effect_on_gives_the_same_records_in_lockstep() {
    let dir = tempfile::tempdir().expect("temp dir");
    // quad-arm3-base.toml (gusts, lag, noise) with delay and jitter too, 8 s.
    let src = repo::path("campaigns/quad-arm3-base.toml");
    let mut base: toml::Table = std::fs::read_to_string(&src)
        .expect("base")
        .parse()
        .expect("TOML");
    let robot = repo::path("campaigns").join(base["robot"].as_str().expect("robot"));
    base.insert("robot".into(), robot.to_string_lossy().into_owned().into());
    base.insert("duration".into(), 8.0.into());
    base["metrics"]["windows"][0]["end"] = 6.0.into();
    base["events"][0]["time"] = 5.0.into();
    let effects = base["effects"].as_table_mut().expect("effects");
    effects.insert("delay".into(), true.into());
    effects.insert("jitter".into(), 0.002.into());
    let wind = effects["wind"].as_array_mut().expect("wind");
    let mut blow = toml::Table::new();
    blow.insert("kind".into(), "impulse".into());
    blow.insert("time".into(), 3.2.into());
    blow.insert(
        "impulse".into(),
        toml::Value::try_from([0.2, -0.1, 0.0]).expect("list"),
    );
    blow.insert("duration".into(), 0.05.into());
    wind.push(blow.into());
    let base_path = dir.path().join("every-effect-base.toml");
    std::fs::write(&base_path, toml::to_string(&base).expect("TOML")).expect("written");
    let campaign = repo::path("campaigns/quad-arm3-robustness.toml");
    let path = shortened(dir.path(), &campaign, 6, Some(&base_path));
    // The payload's instant of the campaign (10-16 s) lies past 8 s: drawn at 3-7 s instead.
    let mut doc: toml::Table = std::fs::read_to_string(&path)
        .expect("campaign")
        .parse()
        .expect("TOML");
    for v in doc["vary"].as_array_mut().expect("vary") {
        if v["target"].as_str() == Some("events[0].time") {
            v["dist"]["low"] = 3.0.into();
            v["dist"]["high"] = 7.0.into();
        }
    }
    std::fs::write(&path, toml::to_string(&doc).expect("TOML")).expect("written");
    let recs = same_records(&path);
    assert_eq!(recs.len(), 12);
}
