//! The integrator of the shipped files, and why.
//!
//! [P]'s scenarios (`scenarios/*.toml`) stay at RK4 1 ms: they are read run by run, and no
//! cheaper setting reproduces every metric the model determines. The shipped campaigns
//! (`campaigns/*.toml`), the vector environment's default scenario and the search of [P]'s
//! tune files (`tuning/*.toml`) are read by their statistics, and use [`CHOSEN`], the
//! cheapest setting that passes the statistics rule of `uam convergence`
//! (docs/convergence.md) on the 1000-case robustness campaign with every effect on and on
//! the shipped tunings' cases: every statistic of the summary (per controller the success
//! rate, the median and the 95th percentile of each per-run metric) within
//! `max(0.5 %, the checks' move)` of RK4 1 ms, and at most twice the checks' runs beyond
//! 0.1 %. No cheaper candidate passes: [`CHOSEN`] is the reference itself;
//! [`counterexamples`] holds, for each candidate, a statistic of the robustness campaign it
//! moves beyond its allowance, and [`tuning_counterexamples`] one of the tunings' cases
//! (the next cheaper setting, RK4 at 2 ms, first in both).
//!
//! The robot campaigns take the same setting by the same rule, judged on a 1000-case robot
//! campaign (`bench/campaign/robot-hextilt.toml`): no cheaper candidate passes there either
//! ([`robot_counterexamples`]), though RK4 at 2 ms passes on the 100 cases of each shipped
//! robot campaign ([`robot_campaigns_pass_at_2_ms_on_their_own_100_cases_only`]).
//!
//! The study's output is committed (`bench/convergence/results/*/statistics.csv`, written by
//! `bench/convergence/run`); the tests read it and judge every statistic again from its
//! values, not from the file's verdicts.

use std::collections::BTreeMap;
use std::path::Path;
use uam_config::{CampaignPlan, ScenarioFile};
use uam_sim::convergence::{label, REFERENCE};
use uam_sim::IntegratorKind;
use uam_test_support::repo;

/// The setting of the shipped campaigns, the vector environment and the tunings' search:
/// the reference, as no cheaper candidate passes.
const CHOSEN: IntegratorKind = REFERENCE;

fn dp45(tol: f64) -> IntegratorKind {
    IntegratorKind::DormandPrince45 {
        rtol: tol,
        atol: tol,
        max_step: 0.01,
    }
}

/// Each candidate of the statistics rule, cheapest last by evaluations of the forward
/// dynamics (RK4 2 ms 0.50x, RK4 2.5 ms 0.40x, Dormand-Prince 1e-8 0.40x, RK4 5 ms 0.20x,
/// Dormand-Prince 1e-6 0.19x), with a statistic of the robustness campaign it moves beyond
/// its allowance: the name, the reference's value and the candidate's (4 significant
/// digits). The 95th percentile of ANTSTW's joint RMSE after the payload is where the
/// campaign's distribution is thin (runs that lose the arm): RK4 at 2 ms moves it by 4.4 %
/// where either check moves it by less than 1e-10.
fn counterexamples() -> Vec<(IntegratorKind, &'static str, f64, f64)> {
    vec![
        (
            IntegratorKind::Rk4 { step: 2e-3 },
            "ANTSTW joint_rmse_payload p95",
            1.995,
            1.908,
        ),
        (
            IntegratorKind::Rk4 { step: 2.5e-3 },
            "ANTSTW joint_rmse_payload p95",
            1.995,
            1.918,
        ),
        (dp45(1e-8), "ANTSTW joint_rmse_payload p95", 1.995, 1.918),
        (
            IntegratorKind::Rk4 { step: 5e-3 },
            "NTSTW pos_max_steady median",
            0.1184,
            0.1169,
        ),
        (dp45(1e-6), "NTSTW joint_rmse_payload p95", 3.682, 3.727),
    ]
}

/// Each candidate with a statistic of the shipped tunings' cases it moves beyond its
/// allowance (`bench/convergence/results/tuned/`, the gains of
/// `scenarios/paper-payload-tuned.toml`): the source (`tuned-cases`: the 8 robustness cases
/// the tunings score on; `tuned-validation`: their 100 held-out cases), the name, the
/// reference's value and the candidate's (4 significant digits). RK4 at 2 ms passes on the
/// held-out cases but not on the 8 scored ones: NTSTW-tuned's median joint RMSE after the
/// payload moves by 8.4 %, where RK4 at 0.5 ms moves it by 3.5 % (the median of 8 runs is
/// the mean of two of them, and these two are among the runs the checks move).
fn tuning_counterexamples() -> Vec<(IntegratorKind, &'static str, &'static str, f64, f64)> {
    vec![
        (
            IntegratorKind::Rk4 { step: 2e-3 },
            "tuned-cases",
            "NTSTW tuned joint_rmse_payload median",
            0.03369,
            0.03085,
        ),
        (
            IntegratorKind::Rk4 { step: 2.5e-3 },
            "tuned-cases",
            "NTSTW tuned pos_max_payload p95",
            0.04437,
            0.04580,
        ),
        (
            dp45(1e-8),
            "tuned-cases",
            "NTSTW tuned pos_max_payload p95",
            0.04437,
            0.04392,
        ),
        (
            IntegratorKind::Rk4 { step: 5e-3 },
            "tuned-validation",
            "ANTSTW tuned joint_rmse median",
            0.03466,
            0.03597,
        ),
        (
            dp45(1e-6),
            "tuned-validation",
            "ANTSTW tuned joint_rmse_payload median",
            0.03087,
            0.03012,
        ),
    ]
}

/// Each candidate with a statistic of the 1000-case robot campaign
/// (`bench/convergence/results/robot-hextilt/`: `scenarios/hextilt-arm5-reach.toml` flown by
/// NTSTW on hextilt-arm5's rotors, the links' masses +-20 %, a payload at the gripper) it
/// moves beyond its allowance: the name, the reference's value and the candidate's (4
/// significant digits). Every run of this campaign is chaotic at 0.1 % (both checks move
/// all 1000), so the checks' allowances are wide; the medians of the base's small errors
/// still move more at every cheaper setting (RK4 at 2 ms: the median x RMSE by 2.1 %, 3.7
/// times its allowance).
fn robot_counterexamples() -> Vec<(IntegratorKind, &'static str, f64, f64)> {
    vec![
        (
            IntegratorKind::Rk4 { step: 2e-3 },
            "NTSTW x_rmse median",
            1.400e-5,
            1.371e-5,
        ),
        (
            IntegratorKind::Rk4 { step: 2.5e-3 },
            "NTSTW pos_rmse_payload median",
            0.001688,
            0.001770,
        ),
        (
            dp45(1e-8),
            "NTSTW arm_shoulder_rmse median",
            0.02182,
            0.02149,
        ),
        (
            IntegratorKind::Rk4 { step: 5e-3 },
            "NTSTW x_rmse median",
            1.400e-5,
            1.447e-5,
        ),
        (dp45(1e-6), "NTSTW x_rmse median", 1.400e-5, 1.416e-5),
    ]
}

/// One statistic of a campaign: its value at the reference, at each check and at each
/// candidate (by the setting's label), from `statistics.csv`.
#[derive(Debug, Default)]
struct Statistic {
    reference: f64,
    checks: Vec<f64>,
    candidates: BTreeMap<String, (f64, bool)>,
    allowed: f64,
}

/// The statistics of `statistics.csv` by source and name.
fn read_statistics(path: &Path) -> BTreeMap<(String, String), Statistic> {
    let mut out: BTreeMap<(String, String), Statistic> = BTreeMap::new();
    let mut csv =
        csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let headers = csv.headers().expect("a header").clone();
    assert_eq!(
        headers.iter().collect::<Vec<_>>(),
        [
            "source",
            "statistic",
            "setting",
            "kind",
            "value",
            "allowed",
            "within"
        ]
    );
    for row in csv.records() {
        let row = row.expect("a row");
        let value: f64 = row[4].parse().expect("a number");
        let s = out
            .entry((row[0].to_string(), row[1].to_string()))
            .or_default();
        s.allowed = row[5].parse().expect("a number");
        match &row[3] {
            "reference" => s.reference = value,
            "check" => s.checks.push(value),
            "candidate" => {
                s.candidates
                    .insert(row[2].to_string(), (value, &row[6] == "true"));
            }
            k => panic!("unknown kind {k}"),
        }
    }
    out
}

/// `|a - b|`, 0 when both are NaN (no completed run at either) and infinite when one is.
fn moved(a: f64, b: f64) -> f64 {
    match (a.is_nan(), b.is_nan()) {
        (true, true) => 0.0,
        (false, false) => (a - b).abs(),
        _ => f64::INFINITY,
    }
}

/// The statistics of `setting` beyond their allowance, judged again from the values: the
/// allowance is `max(0.5 % |reference|, the largest move of a check)`. Also checks that the
/// file's allowance and verdicts say the same.
fn outside(
    stats: &BTreeMap<(String, String), Statistic>,
    setting: &str,
) -> Vec<(String, String, f64, f64)> {
    let mut out = Vec::new();
    for ((source, name), s) in stats {
        let check_move = s
            .checks
            .iter()
            .map(|c| moved(*c, s.reference))
            .fold(0.0, f64::max);
        let allowed = (5e-3 * s.reference.abs()).max(check_move);
        assert!(
            moved(allowed, s.allowed) <= 1e-12 * allowed.abs().max(1e-300),
            "{name}: allowed {} in the file, {allowed} from its values",
            s.allowed
        );
        let (value, within) = s.candidates[setting];
        let ok = moved(value, s.reference) <= allowed;
        assert_eq!(
            ok, within,
            "{name} at {setting}: the file's verdict differs"
        );
        if !ok {
            out.push((source.clone(), name.clone(), s.reference, value));
        }
    }
    out
}

fn results(study: &str) -> BTreeMap<(String, String), Statistic> {
    read_statistics(&repo::path(format!(
        "bench/convergence/results/{study}/statistics.csv"
    )))
}

#[test]
fn paper_scenarios_stay_at_rk4_1_ms() {
    for f in [
        "paper-free.toml",
        "paper-payload.toml",
        "paper-printed.toml",
        "paper-payload-tuned.toml",
    ] {
        let sc = ScenarioFile::load(&repo::path("scenarios").join(f)).expect("loads");
        assert_eq!(sc.run.integrator_kind(), REFERENCE, "{f}");
    }
}

#[test]
fn shipped_campaigns_and_the_vector_env_use_the_chosen_setting() {
    let mut campaigns = 0;
    for dir in ["campaigns", "bench/campaign"] {
        for entry in std::fs::read_dir(repo::path(dir)).expect("a folder") {
            let path = entry.expect("an entry").path();
            if path.extension().is_none_or(|e| e != "toml") {
                continue;
            }
            if uam_config::convergence::is_campaign(&path) {
                let plan = CampaignPlan::load(&path).expect("loads");
                let mut rng = plan.runner().case_rng(0);
                let kind = if plan.robot.is_some() {
                    let case = plan.robot_case(0, &mut rng).expect("valid");
                    case.scenario.run.integrator_kind()
                } else {
                    let case = plan.case(0, &mut rng).expect("valid");
                    case.scenario.run.integrator_kind()
                };
                assert_eq!(kind, CHOSEN, "{}", path.display());
                campaigns += 1;
            } else {
                let kind = match uam_config::load_any(&path).expect("loads") {
                    uam_config::AnyScenario::Paper(sc) => sc.run.integrator_kind(),
                    uam_config::AnyScenario::Robot(sc) => sc.run.integrator_kind(),
                };
                assert_eq!(kind, CHOSEN, "{}", path.display());
            }
        }
    }
    assert!(
        campaigns >= 3,
        "paper-robustness, smoke and the benchmark's"
    );
    let mut tunings = 0;
    for entry in std::fs::read_dir(repo::path("tuning")).expect("tuning/") {
        let path = entry.expect("an entry").path();
        let text = std::fs::read_to_string(&path).expect("reads");
        let table: toml::Table = text.parse().expect("TOML");
        // A tuning without its own setting (the robot tunings) flies its base scenario's,
        // which the loop above pins; [P]'s tunings search at their own, the chosen one.
        let Some(integrator) = table.get("integrator") else {
            continue;
        };
        let kind: IntegratorKind = integrator.clone().try_into().expect("an integrator");
        assert_eq!(kind, CHOSEN, "{}", path.display());
        tunings += 1;
    }
    assert_eq!(tunings, 3, "[P]'s three tunings");
    // The default scenario of `uam.gym` (the vector environment's), a TOML text in Python.
    let gym = repo::path("python/uam/gym/__init__.py");
    let text = std::fs::read_to_string(&gym).expect("reads");
    let start = text
        .find("DEFAULT_SCENARIO = \"\"\"")
        .expect("the default scenario")
        + 22;
    let end = start + text[start..].find("\"\"\"").expect("its end");
    let sc = ScenarioFile::from_text(&gym, &text[start..end]).expect("loads");
    assert_eq!(
        sc.run.integrator_kind(),
        CHOSEN,
        "uam.gym's default scenario"
    );
}

/// Each `(setting, source, statistic, reference, value)` of `list` is among the statistics
/// of `stats` (from a source whose name starts with `source`) that the setting moves beyond
/// their allowance, and `list` names every candidate of the study: nothing cheaper passes.
fn assert_counterexamples(
    stats: &BTreeMap<(String, String), Statistic>,
    list: &[(IntegratorKind, &str, &str, f64, f64)],
) {
    let close = |a: f64, b: f64| (a - b).abs() <= 5e-4 * b.abs();
    for (kind, source, name, reference, value) in list {
        let setting = label(kind);
        let bad = outside(stats, &setting);
        assert!(
            bad.iter().any(|(s, n, r, v)| s.starts_with(source)
                && n == name
                && close(*r, *reference)
                && close(*v, *value)),
            "{setting}: expected {source} {name} {reference} -> {value} among {bad:?}"
        );
    }
    let candidates: std::collections::BTreeSet<String> = stats
        .values()
        .flat_map(|s| s.candidates.keys().cloned())
        .collect();
    let listed: std::collections::BTreeSet<String> = list.iter().map(|(k, ..)| label(k)).collect();
    assert_eq!(candidates, listed);
    // The next cheaper setting after the chosen one comes first.
    assert_eq!(list[0].0, IntegratorKind::Rk4 { step: 2e-3 });
}

/// A list of `(setting, statistic, reference, value)` of one source, for
/// [`assert_counterexamples`].
fn of_any_source(
    list: Vec<(IntegratorKind, &'static str, f64, f64)>,
) -> Vec<(IntegratorKind, &'static str, &'static str, f64, f64)> {
    list.into_iter()
        .map(|(k, n, r, v)| (k, "", n, r, v))
        .collect()
}

#[test]
fn every_cheaper_candidate_moves_a_statistic_beyond_its_allowance() {
    let robustness = results("robustness");
    assert_eq!(
        robustness.len(),
        4 * 21,
        "4 controllers: a success rate, 10 medians and 10 p95 each"
    );
    assert_counterexamples(&robustness, &of_any_source(counterexamples()));
    // And on the tunings' cases, which the tune files' search (at CHOSEN) reads.
    let tuned = results("tuned");
    assert_eq!(tuned.len(), 2 * 2 * 21, "2 sources of 2 tuned controllers");
    assert_counterexamples(&tuned, &tuning_counterexamples());
    assert_eq!(label(&CHOSEN), label(&REFERENCE));
}

#[test]
fn the_robot_campaign_has_no_cheaper_setting_either() {
    let robot = results("robot-hextilt");
    assert_eq!(
        robot.len(),
        75,
        "1 controller: a success rate, 37 medians and 37 p95"
    );
    assert_counterexamples(&robot, &of_any_source(robot_counterexamples()));
}

/// The shipped robot campaigns' own cases (`bench/convergence/results/robot-shipped/`: the
/// 100 cases of quad-arm3-robustness and of both hextilt-vs-parallel files) do not move a
/// statistic beyond its allowance at RK4 2 ms: what keeps them at RK4 1 ms is the 1000-case
/// robot campaign above, as [P]'s campaigns are kept by the 1000-case robustness campaign.
/// (The runs-beyond-0.1 % count is not re-judged here; `convergence.md` gives it: 0, 74
/// and 23 runs against limits of 0, 200 and 200.)
#[test]
fn robot_campaigns_pass_at_2_ms_on_their_own_100_cases_only() {
    let shipped = results("robot-shipped");
    let sources: std::collections::BTreeSet<&str> =
        shipped.keys().map(|(s, _)| s.as_str()).collect();
    assert_eq!(sources.len(), 3, "{sources:?}");
    let at_2 = outside(&shipped, &label(&IntegratorKind::Rk4 { step: 2e-3 }));
    assert!(at_2.is_empty(), "{at_2:?}");
    let at_5 = outside(&shipped, &label(&IntegratorKind::Rk4 { step: 5e-3 }));
    assert!(
        !at_5.is_empty(),
        "RK4 at 5 ms moves statistics of the shipped campaigns"
    );
}
