//! The outcome of a finished tuning: the best gains measured again, their scores beside the
//! starting gains', the trade-off's points and the before/after comparison ([`Tuned`]).

use crate::score::Measurement;
use crate::tuning::{Comparison, HistoryRow, Outcome, Score, StageResult, Tuning};
use uam_control::ControllerConfig;

/// One point of the trade-off: a stage's best (or the starting gains) on the two terms.
#[derive(Debug, Clone)]
pub struct TradeoffPoint {
    /// What it is (`tuned (weight 1)`, `weight 0.3`, `<controller> as in the base`).
    pub label: String,
    /// The weight of the x term (none for the starting gains).
    pub weight: Option<f64>,
    /// The x term's value.
    pub x: f64,
    /// The y term's value.
    pub y: f64,
    /// The whole score, as its own stage scored it (its weight, its constraints).
    pub score: Score,
}

/// The trade-off's points.
#[derive(Debug, Clone)]
pub struct Tradeoff {
    /// The starting gains.
    pub start: TradeoffPoint,
    /// The tuning's best, then each weight's.
    pub points: Vec<TradeoffPoint>,
}

/// A finished tuning.
#[derive(Debug, Clone)]
pub struct Tuned {
    /// The stages' results (0: the tuning, then the trade-off's weights).
    pub stages: Vec<StageResult>,
    /// Every generation of every stage.
    pub history: Vec<HistoryRow>,
    /// The tuning's best free values, rounded as `best.toml` writes them.
    pub best_values: Vec<f64>,
    /// The tuned controller (`<name> tuned`, the best values set).
    pub tuned: ControllerConfig,
    /// The starting gains' score on the tuning's cases.
    pub start_score: Score,
    /// The tuned gains' score on the tuning's cases (rounded values, measured again).
    pub best_score: Score,
    /// With `[tradeoff]`: every stage's point.
    pub tradeoff: Option<Tradeoff>,
    /// Evaluations of every stage.
    pub evaluations: u64,
    /// The before/after comparison, once [`Tuned::compare`] has run it.
    pub comparison: Option<Comparison>,
}

impl Tuning {
    /// Measures the starting gains and every stage's best (rounded as `best.toml` writes
    /// them) again on the tuning's cases, on the current rayon pool, and scores them.
    pub fn finish(&self, outcome: Outcome) -> Tuned {
        let main = &outcome.stages[0];
        let scoring = self.scoring(0);
        let best_values = self.rounded(&main.best);
        let mut configs = vec![self.start_config.clone(), self.config(&best_values)];
        for s in &outcome.stages[1..] {
            configs.push(self.config(&self.rounded(&s.best)));
        }
        let measured: Vec<Measurement> = self.measure_configs(&configs);
        let reference = &measured[0];
        let start_score = self.score(&configs[0], reference, reference, &scoring);
        let best_score = self.score(&configs[1], &measured[1], reference, &scoring);
        let tradeoff = self.tradeoff_points(&outcome.stages, &configs, &measured);
        Tuned {
            evaluations: outcome.stages.iter().map(|s| s.evaluations).sum(),
            tuned: self.tuned_config(&main.best),
            best_values,
            start_score,
            best_score,
            tradeoff,
            stages: outcome.stages,
            history: outcome.history,
            comparison: None,
        }
    }

    /// The trade-off's points: `configs` and `measured` are the starting gains, then each
    /// stage's best.
    fn tradeoff_points(
        &self,
        stages: &[StageResult],
        configs: &[ControllerConfig],
        measured: &[Measurement],
    ) -> Option<Tradeoff> {
        let tr = self.file.tradeoff.as_ref()?;
        let reference = &measured[0];
        // Each point scored as its own run scored it (its weight, its constraints).
        let point = |label: String, weight: Option<f64>, k: usize, stage: usize| {
            let score = self.score(&configs[k], &measured[k], reference, &self.scoring(stage));
            TradeoffPoint {
                label,
                weight,
                x: score.terms[tr.term],
                y: score.terms[tr.versus],
                score,
            }
        };
        let start = point(
            format!("{} as in the base", self.start_config.name),
            None,
            0,
            0,
        );
        let w = self.file.objective[tr.term].weight;
        let mut points = vec![point(format!("tuned (weight {w})"), Some(w), 1, 0)];
        for (k, s) in stages[1..].iter().enumerate() {
            points.push(point(
                format!("weight {}", s.weight.unwrap_or(f64::NAN)),
                s.weight,
                2 + k,
                s.stage,
            ));
        }
        Some(Tradeoff { start, points })
    }
}

impl Tuned {
    /// The tuned free values by label (`beta[eta1]`, ...), rounded as `best.toml` writes
    /// them.
    pub fn best_gains(&self, tuning: &Tuning) -> Vec<(String, f64)> {
        tuning
            .free
            .iter()
            .zip(&self.best_values)
            .map(|(f, v)| (f.label(), *v))
            .collect()
    }

    /// The `[[controllers]]` block of the tuned controller, as `best.toml` holds it after
    /// its comment lines.
    pub fn controllers_toml(&self, tuning: &Tuning) -> Result<String, String> {
        #[derive(serde::Serialize)]
        struct Block {
            controllers: [uam_config::ControllerEntry; 1],
        }
        toml::to_string(&Block {
            controllers: [uam_config::ControllerEntry {
                nominal_params: tuning.start_nominal_params.clone(),
                config: self.tuned.clone(),
            }],
        })
        .map_err(|e| e.to_string())
    }

    /// Runs the before/after comparison ([`Tuning::compare`]) on the current rayon pool;
    /// `tick` is called after each run.
    pub fn compare(&mut self, tuning: &Tuning, tick: &(dyn Fn() + Sync)) -> &Comparison {
        self.comparison.insert(tuning.compare(&self.tuned, tick))
    }
}
