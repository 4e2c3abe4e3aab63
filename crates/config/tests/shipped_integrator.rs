//! The integrator of the shipped scenarios and campaigns, and why: RK4 at 1 ms, because no
//! cheaper setting of the convergence study (`uam convergence`, `uam_sim::convergence`)
//! keeps the robustness campaign's per-run results within 0.1 % (or 1e-6 absolute near
//! zero) of it. For each cheaper candidate the test runs a case of the shipped campaign
//! (every effect on) where the candidate moves a per-run metric of `runs.csv` beyond the
//! tolerance while all six checks of the reference (RK4 at 0.5 ms, Dormand-Prince at 1e-12,
//! the reference from initial coordinates moved by 1e-15 in four sign patterns) reproduce
//! every metric of that run: a failure of the candidate's accuracy, not round-off or chaos.
//! (The cases were found by the study on 32 cases and by whole 1000-case campaigns at each
//! setting; README, "Choosing the integrator".)

use uam_config::{CampaignPlan, ScenarioFile};
use uam_sim::campaign::Campaign;
use uam_sim::convergence::{
    checks, study_campaign, Difference, Setting, Tolerance, REFERENCE, REFERENCE_SETTING,
};
use uam_sim::IntegratorKind;
use uam_test_support::repo;

fn dp45(tol: f64) -> IntegratorKind {
    IntegratorKind::DormandPrince45 {
        rtol: tol,
        atol: tol,
        max_step: 0.01,
    }
}

/// The candidates cheaper than RK4 at 1 ms (fewer evaluations, fewer instructions), each
/// with a case of `campaigns/paper-robustness.toml` and a controller where it fails by
/// several times the tolerance (3 to 30 times) while the checks stay below a hundredth of
/// it. (Dormand-Prince at 1e-10 takes fewer evaluations than the reference but more
/// instructions: it is no candidate.)
fn counterexamples() -> Vec<(IntegratorKind, usize, &'static str)> {
    vec![
        (IntegratorKind::Rk4 { step: 2e-3 }, 8, "NTSTW"),
        (IntegratorKind::Rk4 { step: 2.5e-3 }, 8, "NTSTW"),
        (IntegratorKind::Rk4 { step: 5e-3 }, 8, "NTSTW"),
        (IntegratorKind::Rk4 { step: 10e-3 }, 8, "NTSTW"),
        (dp45(1e-6), 8, "NTSTW"),
        (dp45(1e-8), 248, "ANTSTW"),
    ]
}

#[test]
fn paper_scenarios_and_shipped_campaigns_use_rk4_at_1_ms() {
    for f in [
        "paper-free.toml",
        "paper-payload.toml",
        "paper-printed.toml",
    ] {
        let sc = ScenarioFile::load(&repo::path("scenarios").join(f)).expect("loads");
        assert_eq!(sc.run.integrator_kind(), REFERENCE, "{f}");
    }
    for f in ["smoke.toml", "paper-robustness.toml"] {
        let plan = CampaignPlan::load(&repo::path("campaigns").join(f)).expect("loads");
        let case = plan.case(0, &mut plan.runner().case_rng(0)).expect("valid");
        assert_eq!(case.scenario.run.integrator_kind(), REFERENCE, "{f}");
    }
}

#[test]
fn every_cheaper_setting_changes_a_reproducible_robustness_run() {
    let plan = CampaignPlan::load(&repo::path("campaigns/paper-robustness.toml")).expect("loads");
    // NTSTW and ANTSTW, the first two controllers of the base scenario, on the same cases.
    assert_eq!(plan.controllers[..2], ["NTSTW", "ANTSTW"]);
    let runner = Campaign::new(
        plan.file.runs,
        plan.file.seed,
        vec!["NTSTW".into(), "ANTSTW".into()],
    );
    let all = counterexamples();
    let mut cases: Vec<usize> = all.iter().map(|(_, i, _)| *i).collect();
    cases.sort();
    cases.dedup();
    for case in cases {
        let candidates: Vec<&(IntegratorKind, usize, &str)> =
            all.iter().filter(|(_, i, _)| *i == case).collect();
        let mut settings = vec![REFERENCE_SETTING];
        settings.extend(checks(0.01));
        settings.extend(candidates.iter().map(|(k, _, _)| Setting::candidate(*k)));
        let study = study_campaign(
            "paper-robustness",
            &runner,
            case..case + 1,
            |i, rng| plan.case(i, rng),
            &settings,
            Tolerance::default(),
        )
        .expect("runs");
        for (kind, _, controller) in candidates {
            let run = format!("case {case} / {controller}");
            assert!(
                !study.runs_left_out().contains(&run),
                "{run}: a check of the reference does not reproduce it"
            );
            let s = study
                .settings
                .iter()
                .position(|s| s.setting == Setting::candidate(*kind))
                .expect("the candidate was run");
            let outside: Vec<Difference> = study
                .differences(s)
                .into_iter()
                .filter(|(r, d)| *r == run && !d.within())
                .map(|(_, d)| d)
                .collect();
            assert!(
                !outside.is_empty(),
                "{kind:?} reproduces every metric of {run}: it may now be the cheaper \
                 setting; run `uam convergence` and consider shipping it"
            );
            // Fewer evaluations of the forward dynamics than the reference.
            let sum = study.summary();
            assert!(sum[s].evaluations < sum[0].evaluations, "{kind:?}");
        }
    }
}
