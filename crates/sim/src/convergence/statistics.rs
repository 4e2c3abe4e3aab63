//! A campaign judged by its statistics: what its summary reports (per controller the success
//! rate, and the median and 95th percentile of each per-run metric over the completed runs),
//! computed at the reference, at each candidate setting and at the reference's checks.
//!
//! A candidate passes when every statistic moves from the reference by no more than
//! `max(0.5 % |reference|, what the checks move it by)`, and its number of runs with a
//! metric beyond the per-run tolerance (0.1 %) is at most twice the checks' count. The
//! per-run differences are reported, not judged: a sliding-mode loop is chaotic, and a
//! change far below the integration error (the checks) moves some runs beyond 0.1 %.
//!
//! **Choice:** the checks of this rule are those that move the reference by less than its
//! own integration error in a way a user could not tell apart: RK4 at 0.5 ms and the runs
//! from the initial coordinates moved by 1e-15 ([`super::checks`]); the checks' count of
//! runs is the number of runs that any of them moves beyond 0.1 %. A statistic that is NaN
//! at the reference (no completed run) must be NaN at the candidate too.

use super::{Leaf, Study, CHECK_STEP};
use std::collections::BTreeSet;
use uam_stats::{quantile_sorted, sorted_finite};

/// The relative tolerance of a statistic (0.005 = 0.5 %).
pub const STATISTIC_REL: f64 = 5e-3;

/// The multiple of the checks' count of runs beyond the per-run tolerance that a candidate
/// may have.
pub const RUNS_BEYOND_FACTOR: usize = 2;

/// One statistic of a campaign's summary at every setting.
#[derive(Debug, Clone, PartialEq)]
pub struct StatisticRow {
    /// `NTSTW success`, `NTSTW pos_rmse median`, `NTSTW pos_rmse p95`.
    pub name: String,
    /// Its value at the reference (a fraction for a success rate, the metric's unit else).
    pub reference: f64,
    /// Its value at each check, in the order of [`CampaignStatistics::checks`].
    pub checks: Vec<f64>,
    /// The largest move of a check from the reference.
    pub check_move: f64,
    /// The move allowed: `max(0.5 % |reference|, check_move)`.
    pub allowed: f64,
    /// Its value at each candidate, in the order of [`CampaignStatistics::candidates`].
    pub candidates: Vec<f64>,
    /// Whether each candidate's value is within `allowed` of the reference.
    pub within: Vec<bool>,
}

/// The verdict of one candidate on a campaign's statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct StatisticsVerdict {
    /// The candidate's label.
    pub setting: String,
    /// Its evaluations of the forward dynamics over every run.
    pub evaluations: u64,
    /// Statistics beyond their allowed move.
    pub statistics_outside: usize,
    /// The statistic that uses most of its allowed move: name and `|move| / allowed`.
    pub worst: Option<(String, f64)>,
    /// Runs with a metric beyond the per-run tolerance.
    pub runs_beyond: usize,
    /// Whether the candidate passes: no statistic outside, and at most
    /// [`RUNS_BEYOND_FACTOR`] times the checks' runs beyond.
    pub passes: bool,
}

/// A campaign's statistics at every setting of its study, and the verdict of each
/// candidate.
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignStatistics {
    /// The source's name.
    pub source: String,
    /// The reference's label and evaluations.
    pub reference: (String, u64),
    /// The labels of the checks used.
    pub checks: Vec<String>,
    /// The labels of the candidates.
    pub candidates: Vec<String>,
    /// One row per statistic: per controller its success, then each metric's median and p95.
    pub rows: Vec<StatisticRow>,
    /// Runs that a check moves beyond the per-run tolerance (any of the checks).
    pub checks_beyond: usize,
    /// One verdict per candidate.
    pub verdicts: Vec<StatisticsVerdict>,
}

/// What a value of a [`StatisticRecord`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StatisticKind {
    /// The reference's value.
    Reference,
    /// A check's value.
    Check,
    /// A candidate's value.
    Candidate,
}

impl StatisticKind {
    /// `reference`, `check` or `candidate`.
    pub fn as_str(self) -> &'static str {
        match self {
            StatisticKind::Reference => "reference",
            StatisticKind::Check => "check",
            StatisticKind::Candidate => "candidate",
        }
    }
}

/// One statistic at one setting: a line of `statistics.csv` (and a row of the Python
/// result's `statistics`).
#[derive(Debug, Clone, PartialEq)]
pub struct StatisticRecord<'a> {
    /// The campaign's name.
    pub source: &'a str,
    /// The statistic (`NTSTW pos_rmse median`).
    pub statistic: &'a str,
    /// The setting's label.
    pub setting: &'a str,
    /// Whether it is the reference, a check or a candidate.
    pub kind: StatisticKind,
    /// Its value (a fraction for a success rate, the metric's unit else).
    pub value: f64,
    /// The move allowed from the reference.
    pub allowed: f64,
    /// For a candidate, whether it is within `allowed` of the reference.
    pub within: Option<bool>,
}

impl CampaignStatistics {
    /// Every statistic at the reference, then at each check, then at each candidate, one
    /// statistic after the other.
    pub fn records(&self) -> Vec<StatisticRecord<'_>> {
        let mut out = Vec::new();
        for r in &self.rows {
            let mut at = vec![(
                &self.reference.0,
                StatisticKind::Reference,
                r.reference,
                None,
            )];
            at.extend(
                (self.checks.iter().zip(&r.checks))
                    .map(|(l, v)| (l, StatisticKind::Check, *v, None)),
            );
            at.extend(
                (self.candidates.iter().zip(&r.candidates).zip(&r.within))
                    .map(|((l, v), w)| (l, StatisticKind::Candidate, *v, Some(*w))),
            );
            out.extend(
                at.into_iter()
                    .map(|(setting, kind, value, within)| StatisticRecord {
                        source: &self.source,
                        statistic: &r.name,
                        setting,
                        kind,
                        value,
                        allowed: r.allowed,
                        within,
                    }),
            );
        }
        out
    }
}

/// The statistics of the runs of one setting, in the order of [`statistic_names`].
fn statistics_of(study: &Study, s: usize, controllers: &[String], metrics: &[String]) -> Vec<f64> {
    let runs = &study.settings[s].runs;
    let mut out = Vec::new();
    for c in controllers {
        let suffix = format!(" / {c}");
        let mine: Vec<_> = runs.iter().filter(|r| r.run.ends_with(&suffix)).collect();
        let done: Vec<_> = mine
            .iter()
            .filter(|r| r.metrics.get("status") == Some(&Leaf::Text("completed".into())))
            .collect();
        out.push(if mine.is_empty() {
            0.0
        } else {
            done.len() as f64 / mine.len() as f64
        });
        for m in metrics {
            let values: Vec<f64> = done
                .iter()
                .map(|r| match r.metrics.get(m) {
                    Some(Leaf::Number(v)) => *v,
                    _ => f64::NAN,
                })
                .collect();
            let v = sorted_finite(&values);
            for p in [0.5, 0.95] {
                out.push(quantile_sorted(&v, p).unwrap_or(f64::NAN));
            }
        }
    }
    out
}

/// `(controllers, metric paths)` of a campaign study, in the order of its runs and of the
/// metrics' names (`run.pos_rmse` ...).
fn layout(study: &Study) -> (Vec<String>, Vec<String>) {
    let mut controllers: Vec<String> = Vec::new();
    let mut metrics: BTreeSet<String> = BTreeSet::new();
    for r in &study.settings[0].runs {
        if let Some((_, c)) = r.run.split_once(" / ") {
            if !controllers.iter().any(|x| x == c) {
                controllers.push(c.to_string());
            }
        }
        metrics.extend(r.metrics.keys().filter(|k| k.starts_with("run.")).cloned());
    }
    (controllers, metrics.into_iter().collect())
}

fn statistic_names(controllers: &[String], metrics: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    for c in controllers {
        out.push(format!("{c} success"));
        for m in metrics {
            let m = m.strip_prefix("run.").unwrap_or(m);
            out.push(format!("{c} {m} median"));
            out.push(format!("{c} {m} p95"));
        }
    }
    out
}

/// `|a - b|`, 0 when both are NaN and infinite when one is.
fn moved(a: f64, b: f64) -> f64 {
    match (a.is_nan(), b.is_nan()) {
        (true, true) => 0.0,
        (false, false) => (a - b).abs(),
        _ => f64::INFINITY,
    }
}

/// The runs of setting `s` with a metric beyond the study's per-run tolerance.
fn runs_beyond(study: &Study, s: usize) -> BTreeSet<String> {
    study
        .differences(s)
        .into_iter()
        .filter(|(_, d)| !d.within())
        .map(|(r, _)| r)
        .collect()
}

/// The statistics of a campaign's study (one whose runs are whole units,
/// [`Study::whole_runs`]) and each candidate's verdict; `None` for a scenario's study.
pub fn campaign_statistics(study: &Study) -> Option<CampaignStatistics> {
    if !study.whole_runs || study.settings.is_empty() {
        return None;
    }
    let (controllers, metrics) = layout(study);
    let names = statistic_names(&controllers, &metrics);
    let stats = |s| statistics_of(study, s, &controllers, &metrics);
    let is_check = |k: &super::Setting| {
        k.check && (k.kind == CHECK_STEP || k.offset.iter().any(|v| *v != 0.0))
    };
    let check_ix: Vec<usize> = (1..study.settings.len())
        .filter(|s| is_check(&study.settings[*s].setting))
        .collect();
    let cand_ix: Vec<usize> = (1..study.settings.len())
        .filter(|s| !study.settings[*s].setting.check)
        .collect();
    let reference = stats(0);
    let check_vals: Vec<Vec<f64>> = check_ix.iter().map(|s| stats(*s)).collect();
    let cand_vals: Vec<Vec<f64>> = cand_ix.iter().map(|s| stats(*s)).collect();
    let rows: Vec<StatisticRow> = names
        .into_iter()
        .enumerate()
        .map(|(i, name)| {
            let r = reference[i];
            let checks: Vec<f64> = check_vals.iter().map(|v| v[i]).collect();
            let check_move = checks.iter().map(|c| moved(*c, r)).fold(0.0, f64::max);
            let allowed = (STATISTIC_REL * r.abs()).max(check_move);
            let candidates: Vec<f64> = cand_vals.iter().map(|v| v[i]).collect();
            let within = candidates.iter().map(|c| moved(*c, r) <= allowed).collect();
            StatisticRow {
                name,
                reference: r,
                checks,
                check_move,
                allowed,
                candidates,
                within,
            }
        })
        .collect();
    let checks_beyond = check_ix
        .iter()
        .flat_map(|s| runs_beyond(study, *s))
        .collect::<BTreeSet<_>>()
        .len();
    let verdicts = cand_ix
        .iter()
        .enumerate()
        .map(|(j, s)| verdict(study, *s, j, &rows, checks_beyond))
        .collect();
    let label = |s: &usize| study.settings[*s].setting.label();
    Some(CampaignStatistics {
        source: study.source.clone(),
        reference: (label(&0), evaluations(study, 0)),
        checks: check_ix.iter().map(label).collect(),
        candidates: cand_ix.iter().map(label).collect(),
        rows,
        checks_beyond,
        verdicts,
    })
}

fn evaluations(study: &Study, s: usize) -> u64 {
    study.settings[s].runs.iter().map(|r| r.evaluations).sum()
}

/// The verdict of the candidate `j` (setting `s` of the study).
fn verdict(
    study: &Study,
    s: usize,
    j: usize,
    rows: &[StatisticRow],
    checks_beyond: usize,
) -> StatisticsVerdict {
    let statistics_outside = rows.iter().filter(|r| !r.within[j]).count();
    let worst = rows
        .iter()
        .map(|r| {
            let m = moved(r.candidates[j], r.reference);
            let share = if m == 0.0 { 0.0 } else { m / r.allowed };
            (r.name.clone(), share)
        })
        .max_by(|a, b| a.1.total_cmp(&b.1));
    let runs_beyond = runs_beyond(study, s).len();
    StatisticsVerdict {
        setting: study.settings[s].setting.label(),
        evaluations: evaluations(study, s),
        statistics_outside,
        worst,
        runs_beyond,
        passes: statistics_outside == 0 && runs_beyond <= RUNS_BEYOND_FACTOR * checks_beyond,
    }
}

#[cfg(test)]
mod tests {
    use super::super::{
        checks, FlatMetrics, IntegratorKind, Sample, Setting, SettingRuns, Tolerance,
        REFERENCE_SETTING,
    };
    use super::*;

    fn runs(values: &[(f64, &str)]) -> Vec<Sample> {
        values
            .iter()
            .enumerate()
            .map(|(i, (m, status))| {
                let mut metrics = FlatMetrics::new();
                metrics.insert("status".into(), Leaf::Text((*status).into()));
                metrics.insert("run.m".into(), Leaf::Number(*m));
                Sample {
                    run: format!("case {i} / A"),
                    metrics,
                    evaluations: 10,
                    seconds: 0.0,
                }
            })
            .collect()
    }

    /// Three runs of controller A (metric m 1, 2, 3 at the reference); the check moves the
    /// third run by 0.05 % and the second by 0.2 % (beyond 0.1 %: the checks' count is 1).
    fn study(candidates: &[&[(f64, &str)]]) -> Study {
        let [fine, _, moved, ..] = checks(0.01);
        let mut settings = vec![
            SettingRuns {
                setting: REFERENCE_SETTING,
                runs: runs(&[(1.0, "completed"), (2.0, "completed"), (3.0, "completed")]),
            },
            SettingRuns {
                setting: fine,
                runs: runs(&[
                    (1.0, "completed"),
                    (2.004, "completed"),
                    (3.0015, "completed"),
                ]),
            },
            SettingRuns {
                setting: moved,
                runs: runs(&[(1.0, "completed"), (2.0, "completed"), (3.0, "completed")]),
            },
        ];
        for (i, c) in candidates.iter().enumerate() {
            settings.push(SettingRuns {
                setting: Setting::candidate(IntegratorKind::Rk4 {
                    step: 2e-3 * (i + 1) as f64,
                }),
                runs: runs(c),
            });
        }
        Study {
            source: "c".into(),
            tolerance: Tolerance::default(),
            whole_runs: true,
            settings,
        }
    }

    #[test]
    fn statistics_are_judged_against_the_larger_of_half_a_percent_and_the_checks() {
        let st = study(&[
            // Median 2.009 (0.45 %): within; two runs beyond 0.1 % = twice the checks' one.
            &[
                (1.0, "completed"),
                (2.009, "completed"),
                (3.009, "completed"),
            ],
            // Median 2.011 (0.55 %): outside 0.5 %, and the checks moved it by 0.2 % only.
            &[(1.0, "completed"), (2.011, "completed"), (3.0, "completed")],
            // Every statistic within, but three runs beyond 0.1 % (> 2 x 1).
            &[
                (1.002, "completed"),
                (2.003, "completed"),
                (3.004, "completed"),
            ],
            // One run diverged: the success rate moves from 1 to 2/3.
            &[(1.0, "completed"), (2.0, "completed"), (3.0, "diverged")],
        ]);
        let cs = campaign_statistics(&st).expect("a campaign study");
        let names: Vec<&str> = cs.rows.iter().map(|r| r.name.as_str()).collect();
        assert_eq!(names, ["A success", "A m median", "A m p95"]);
        assert_eq!(cs.checks_beyond, 1);
        let median = &cs.rows[1];
        assert_eq!(median.reference, 2.0);
        assert!((median.check_move - 0.004).abs() < 1e-12, "{median:?}");
        assert!((median.allowed - 0.01).abs() < 1e-12, "{median:?}");
        // p95 of 1, 2, 3 (type 7): 2.9.
        assert!((cs.rows[2].reference - 2.9).abs() < 1e-12);
        let passes: Vec<bool> = cs.verdicts.iter().map(|v| v.passes).collect();
        assert_eq!(passes, [true, false, false, false]);
        assert_eq!(cs.verdicts[0].runs_beyond, 2);
        assert_eq!(cs.verdicts[1].statistics_outside, 1);
        assert_eq!(cs.verdicts[2].statistics_outside, 0);
        assert_eq!(cs.verdicts[2].runs_beyond, 3);
        assert!(!cs.rows[0].within[3]);
        // A scenario's study is not judged by statistics.
        let mut scenario = st.clone();
        scenario.whole_runs = false;
        assert!(campaign_statistics(&scenario).is_none());
    }
}
