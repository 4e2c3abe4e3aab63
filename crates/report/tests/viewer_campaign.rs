//! The campaign page's view: the worst case of each controller, run again from its case.

use std::path::Path;

use uam_config::CampaignPlan;
use uam_report::viewer::{campaign_view, worst_cases, PAGE_BUDGET_BYTES};
use uam_report::HtmlPage;
use uam_sim::campaign::{CaseStatus, RunRecord};

fn record(run: usize, controller: &str, status: CaseStatus, rmse: f64) -> RunRecord {
    RunRecord {
        run,
        controller: controller.into(),
        values: Vec::new(),
        status,
        reason: String::new(),
        metrics: vec![rmse; 10],
        envelope: Vec::new(),
    }
}

#[test]
fn worst_is_diverged_first_then_the_largest_position_rmse() {
    use CaseStatus::*;
    let recs = vec![
        record(0, "A", Completed, 0.3),
        record(1, "A", Diverged, 0.1),
        record(2, "A", Diverged, 0.2),
        record(3, "A", Invalid, f64::NAN),
        record(0, "B", Completed, 0.3),
        record(1, "B", Completed, 0.5),
        record(2, "B", Completed, 0.5),
        record(3, "B", Completed, f64::NAN),
        record(0, "C", Invalid, f64::NAN),
    ];
    let names = ["A", "B", "C", "D"].map(String::from);
    let w: Vec<Option<usize>> = worst_cases(&recs, &names)
        .iter()
        .map(|r| r.map(|r| r.run))
        .collect();
    // A: the diverged case with the larger RMSE; B: the larger RMSE, the lower index of
    // the tie; C: only invalid cases; D: no case.
    assert_eq!(w, vec![Some(2), Some(1), None, None]);
}

#[test]
fn smoke_campaign_shows_each_controllers_worst_case_as_run_again() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../campaigns/smoke.toml");
    let c = CampaignPlan::load(&path).expect("loads");
    let records = c.run_cases(0..c.file.runs, &|| {});
    let w = campaign_view(&c, &records).expect("runs again to its records");
    let worst = worst_cases(&records, &c.controllers);
    assert_eq!(w.cases.len(), c.controllers.len());
    for (((case, text), r), name) in w.cases.iter().zip(&worst).zip(&c.controllers) {
        let r = r.expect("a worst case");
        assert_eq!(&case.controller, name);
        assert_eq!(case.case, r.run);
        let s = &case.series;
        assert_eq!(s["name"], format!("{name} (case {})", r.run));
        let status = s["status"].as_str().unwrap();
        assert_eq!(
            status.starts_with("diverged"),
            r.status == CaseStatus::Diverged
        );
        let t_last = s["t_last"].as_f64().unwrap();
        if r.status == CaseStatus::Diverged {
            // The record's reason is the run's status.
            assert_eq!(status, r.reason);
        } else {
            assert_eq!(t_last, 60.0);
        }
        // About 30 frames per second: every third control instant.
        assert!((s["dt"].as_f64().unwrap() - 0.03).abs() < 1e-12);
        // The payload of its own case (mass and time are the first two varied values).
        let (mass, time): (f64, f64) = (r.values[0].parse().unwrap(), r.values[1].parse().unwrap());
        if s["payload"].is_null() {
            assert!(t_last < time + 0.01, "{name}: no payload drawn");
        } else {
            assert_eq!(s["payload"]["mass"].as_f64().unwrap(), mass);
            let tp = s["payload"]["time"].as_f64().unwrap();
            assert!(tp >= time && tp < time + 0.01 + 1e-9, "{tp} vs {time}");
        }
        assert!(case.values[0].starts_with("events[0].mass = "));
        assert!(text.starts_with("{\"format\":\"uam-view-1\""));
    }
    // The page's section stays within the budget.
    let mut page = HtmlPage::new("t");
    w.add_to_page(&mut page, "smoke");
    let html = page.to_html();
    assert_eq!(html.matches("class=\"uam-view\"").count(), 1);
    assert!(html.len() <= PAGE_BUDGET_BYTES, "{} bytes", html.len());

    // Records that are not this campaign's are refused, not shown.
    let mut wrong = records.clone();
    for r in &mut wrong {
        r.metrics[0] *= 1.5;
    }
    let e = campaign_view(&c, &wrong).unwrap_err().to_string();
    assert!(e.contains("ran again to another result"), "{e}");
}
