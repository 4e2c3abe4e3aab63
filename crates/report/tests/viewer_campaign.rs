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

/// The values of channel `j` in every frame of a series of the page's data (`offset[j] +
/// scale[j] q`, `q` the little-endian 16-bit integers of the base64 `data`).
fn channel(s: &serde_json::Value, j: usize) -> Vec<f64> {
    const ABC: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let data = s["data"].as_str().unwrap().as_bytes();
    let mut bytes = Vec::new();
    for chunk in data.chunks(4) {
        let v: Vec<u32> = chunk
            .iter()
            .filter(|&&c| c != b'=')
            .map(|c| ABC.iter().position(|a| a == c).unwrap() as u32)
            .collect();
        let n = v.iter().fold(0u32, |acc, x| (acc << 6) | x) << (6 * (4 - v.len()));
        bytes.extend(&n.to_be_bytes()[1..v.len()]);
    }
    let n = s["offset"].as_array().unwrap().len();
    let (o, k) = (
        s["offset"][j].as_f64().unwrap(),
        s["scale"][j].as_f64().unwrap(),
    );
    bytes
        .chunks(2)
        .map(|b| i16::from_le_bytes([b[0], b[1]]))
        .skip(j)
        .step_by(n)
        .map(|q| o + k * f64::from(q))
        .collect()
}

/// A robot campaign: the shipped quad-arm3 robustness campaign on 3 cases.
fn quad_arm3_campaign(dir: &Path) -> CampaignPlan {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../campaigns");
    let src = std::fs::read_to_string(root.join("quad-arm3-robustness.toml")).unwrap();
    let mut doc: toml::Table = src.parse().unwrap();
    let base = root.join(doc["base"].as_str().unwrap());
    doc.insert("base".into(), base.to_string_lossy().into_owned().into());
    doc.insert("runs".into(), 3.into());
    let path = dir.join("campaign.toml");
    std::fs::write(&path, toml::to_string(&doc).unwrap()).unwrap();
    CampaignPlan::load(&path).expect("loads")
}

#[test]
fn robot_campaign_shows_each_controllers_worst_case_on_the_robot_as_run_again() {
    let dir = tempfile::tempdir().unwrap();
    let c = quad_arm3_campaign(dir.path());
    let records = c.run_cases(0..c.file.runs, &|| {});
    let w = campaign_view(&c, &records).expect("runs again to its records");
    let worst = worst_cases(&records, &c.controllers);
    assert_eq!(w.cases.len(), 2);
    let x0 = c
        .value_names()
        .iter()
        .position(|n| n == "initial.xi.x")
        .unwrap();
    for ((case, text), r) in w.cases.iter().zip(&worst) {
        let r = r.expect("a worst case");
        // The largest base position RMSE of the controller's cases.
        for o in records.iter().filter(|o| o.controller == r.controller) {
            assert!(o.metrics[0] <= r.metrics[0]);
        }
        assert_eq!((&case.controller, case.case), (&r.controller, r.run));
        assert!(
            text.starts_with("{\"format\":\"uam-view-2\""),
            "{}",
            &text[..40]
        );
        let robot = case.robot.as_ref().expect("the robot's view");
        assert_eq!(robot.name, "quad-arm3");
        assert_eq!(robot.rotors.len(), 4);
        assert_eq!(robot.joints.len(), 3);
        assert!(!robot.visuals.is_empty(), "the URDF's visuals");
        let s = &case.series;
        assert_eq!(s["offset"].as_array().unwrap().len(), robot.n_channels());
        assert_eq!(s["status"], "completed");
        assert_eq!(s["t_last"].as_f64().unwrap(), 20.0);
        assert!((s["dt"].as_f64().unwrap() - 0.03).abs() < 1e-12);
        // Its own case: the base starts at the case's x, the payload of the case.
        let x: f64 = r.values[x0].parse().unwrap();
        let bx = channel(s, 0);
        assert_eq!(bx.len(), s["frames"].as_u64().unwrap() as usize);
        let step = s["scale"][0].as_f64().unwrap();
        assert!(
            (bx[0] - x).abs() <= step,
            "base x {} vs the case's {x}",
            bx[0]
        );
        let (mass, time): (f64, f64) = (r.values[0].parse().unwrap(), r.values[1].parse().unwrap());
        assert_eq!(s["payload"]["mass"].as_f64().unwrap(), mass);
        let tp = s["payload"]["time"].as_f64().unwrap();
        assert!(tp >= time && tp < time + 0.01 + 1e-9, "{tp} vs {time}");
        // The thrusts are the run's: within the rotors' limits, not all alike.
        let u: Vec<f64> = channel(s, robot.thrust_channel());
        let [lo, hi] = robot.rotors[0].thrust;
        assert!(u.iter().all(|&v| v >= lo - 1e-6 && v <= hi + 1e-6));
        assert!(u.iter().any(|&v| (v - u[0]).abs() > 1e-3));
    }
    let mut page = HtmlPage::new("t");
    w.add_to_page(&mut page, "quad-arm3-robustness");
    let html = page.to_html();
    assert_eq!(html.matches("class=\"uam-view\"").count(), 1);
    assert!(html.contains("\"format\":\"uam-view-2\""));
    assert!(html.contains("links between its joints"));
    assert!(html.contains("its 4 rotors coloured by their thrusts"));
    assert!(html.len() <= PAGE_BUDGET_BYTES, "{} bytes", html.len());

    // Any metric of the record other than the run's (here its last) is refused, naming
    // the case.
    let r = worst[1].unwrap();
    let mut wrong = records.clone();
    let k = wrong
        .iter()
        .position(|o| o.run == r.run && o.controller == r.controller)
        .unwrap();
    let last = wrong[k].metrics.len() - 1;
    wrong[k].metrics[last] = f64::from_bits(wrong[k].metrics[last].to_bits() + 1);
    let e = campaign_view(&c, &wrong).unwrap_err().to_string();
    let name = format!(
        "case {} of {} ran again to another result",
        r.run, r.controller
    );
    assert!(e.contains(&name), "{e}");
}
