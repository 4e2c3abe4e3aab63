//! Every shipped campaign (`campaigns/*.toml`) loads, and its first case runs for every
//! controller with the recorded fields filled in (the full 1000-case campaign is run by
//! `uam campaign`, not by the test suite).
use uam_config::CampaignPlan;
use uam_sim::campaign::RUN_METRICS;
use uam_test_support::repo;

#[test]
fn shipped_campaigns_load_and_run_one_case() {
    let dir = repo::path("campaigns");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).expect("campaigns folder") {
        let path = entry.expect("entry").path();
        let is_campaign = std::fs::read_to_string(&path)
            .map(|t| t.lines().any(|l| l.starts_with("base = ")))
            .unwrap_or(false);
        if path.extension().is_none_or(|e| e != "toml") || !is_campaign {
            continue; // base scenarios live beside the campaigns
        }
        let c = CampaignPlan::load(&path).unwrap_or_else(|e| panic!("{}: {e:?}", path.display()));
        assert!(c.file.runs >= 1);
        let records = c.run_cases(0..1, &|| {});
        assert_eq!(records.len(), c.controllers.len(), "{}", path.display());
        for r in &records {
            assert_eq!(r.run, 0);
            assert_eq!(r.values.len(), c.file.vary.len());
            assert_eq!(r.metrics.len(), c.runner().metric_columns().len());
            if c.robot.is_none() {
                assert_eq!(r.metrics.len(), RUN_METRICS.len());
            }
            assert!(
                ["completed", "diverged"].contains(&r.status.as_str()),
                "{}: {}",
                r.status,
                r.reason
            );
            assert!(!r.envelope.is_empty());
        }
        // The same case gives the same record when run again (per-case seeds); compared as
        // text so that the NaN of a diverged run's missing windows compares equal.
        let again = c.run_cases(0..1, &|| {});
        assert!(
            format!("{again:?}") == format!("{records:?}"),
            "{}: rerun differs",
            path.display()
        );
        seen += 1;
    }
    assert!(
        seen >= 2,
        "expected paper-robustness.toml and smoke.toml, saw {seen}"
    );
}

#[test]
fn paper_robustness_is_the_issue_s_campaign() {
    let path = repo::path("campaigns/paper-robustness.toml");
    let c = CampaignPlan::load(&path).expect("loads");
    assert!(c.file.runs >= 1000);
    for name in ["NTSTW", "ANTSTW", "PD", "TSM"] {
        assert!(c.controllers.iter().any(|n| n == name), "{name} missing");
    }
    let targets: Vec<&str> = c.file.vary.iter().map(|v| v.target.as_str()).collect();
    for t in [
        "events[0].mass",
        "events[0].time",
        "effects.mismatch.base_mass",
    ] {
        assert!(targets.contains(&t), "{t} not varied");
    }
}
