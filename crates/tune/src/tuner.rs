//! A tuning stepped generation by generation: [`Tuner`].
//!
//! ```no_run
//! # use uam_tune::{Tuner, Tuning};
//! # fn main() -> Result<(), String> {
//! let tuning = Tuning::load("tuning/paper-payload-tradeoff.toml".as_ref())
//!     .map_err(|e| format!("{e:?}"))?;
//! let mut tuner = Tuner::new(&tuning, None)?;
//! while let Some(g) = tuner.step(&|| ())? {
//!     println!("generation {}: best {}", g.stats.generation, g.stats.best_so_far);
//!     // `g.checkpoint` continues the tuning from here: `Tuner::new(&tuning, Some(ck))`.
//! }
//! let tuned = tuning.finish(tuner.outcome().expect("every stage ran"));
//! # let _ = tuned;
//! # Ok(())
//! # }
//! ```

use crate::cmaes::{Cmaes, Stop};
use crate::minimize::{generation, Budget, GenerationStats};
use crate::score::Measurement;
use crate::tuning::{Checkpoint, HistoryRow, Outcome, StageResult, Tuning, TOL_X};

/// One finished generation.
#[derive(Debug, Clone)]
pub struct Generation {
    /// The stage it belongs to (0: the tuning, then the trade-off's weights).
    pub stage: usize,
    /// Number of stages.
    pub stages: usize,
    /// Its figures: generation number, evaluations, best, median, best so far, step size.
    pub stats: GenerationStats,
    /// The score of each candidate, in the order the optimizer drew them.
    pub scores: Vec<f64>,
    /// The stage's budget.
    pub budget: Budget,
    /// Population size.
    pub lambda: usize,
    /// The state after this generation: a [`Tuner`] built from it goes on exactly as this
    /// one does.
    pub checkpoint: Checkpoint,
}

/// A tuning in progress: every stage's optimizer, run one generation per [`Tuner::step`]
/// on the current rayon pool (the results do not depend on its size).
///
/// **Choice:** stepping, not a callback: the caller decides between two generations
/// whether to go on (a signal, a budget of its own), and a checkpoint of any generation
/// resumes to the same files as an uninterrupted run.
pub struct Tuner<'t> {
    tuning: &'t Tuning,
    /// The starting gains' measurement (the caps given as `max_factor`).
    reference: Measurement,
    stage: usize,
    finished: Vec<StageResult>,
    history: Vec<HistoryRow>,
    /// The running stage's optimizer (none between two stages).
    cma: Option<Cmaes>,
}

impl<'t> Tuner<'t> {
    /// A tuner at the start of `tuning`, or at the checkpoint `resume` (refused when it is
    /// another tuning's). Runs the starting gains on every case first (the reference of the
    /// caps).
    pub fn new(tuning: &'t Tuning, resume: Option<Checkpoint>) -> Result<Tuner<'t>, String> {
        if let Some(c) = &resume {
            tuning.check_checkpoint(c)?;
        }
        let reference = tuning.measure_base();
        let mut tuner = Tuner {
            tuning,
            reference,
            stage: 0,
            finished: Vec::new(),
            history: Vec::new(),
            cma: None,
        };
        if let Some(c) = resume {
            tuner.stage = c.stage;
            tuner.finished = c.finished;
            tuner.history = c.history;
            tuner.cma = Some(Cmaes::from_state(c.optimizer)?.with_tol_x(TOL_X));
        }
        Ok(tuner)
    }

    /// The tuning.
    pub fn tuning(&self) -> &'t Tuning {
        self.tuning
    }

    /// Evaluations done so far over every stage (a resumed tuner counts the checkpoint's).
    pub fn evaluations(&self) -> u64 {
        self.finished.iter().map(|s| s.evaluations).sum::<u64>()
            + self.cma.as_ref().map_or(0, |c| c.state().evaluations)
    }

    /// The stage running, and the generations it has run.
    pub fn position(&self) -> (usize, u64) {
        (
            self.stage,
            self.cma.as_ref().map_or(0, |c| c.state().generation),
        )
    }

    /// Whether every stage has ended.
    pub fn is_done(&self) -> bool {
        self.stage >= self.tuning.stages()
    }

    /// Runs the next generation (`tick` is called after each evaluation) and returns it;
    /// `None` once every stage has ended (its budget spent, or its optimizer stopped).
    pub fn step(&mut self, tick: &(dyn Fn() + Sync)) -> Result<Option<Generation>, String> {
        while !self.is_done() {
            if self.cma.is_none() {
                self.cma = Some(self.stage_optimizer()?);
            }
            let Some(cma) = self.cma.as_mut() else {
                continue;
            };
            if let Some(ended) = stage_end(cma, self.tuning.budget()) {
                self.end_stage(ended);
                continue;
            }
            return self.generation(tick).map(Some);
        }
        Ok(None)
    }

    /// The stages' results and every generation, once every stage has ended.
    pub fn outcome(&self) -> Option<Outcome> {
        self.is_done().then(|| Outcome {
            stages: self.finished.clone(),
            history: self.history.clone(),
        })
    }

    /// The optimizer of a stage that starts: the file's start for the tuning; for the
    /// trade-off's weights, the tuning's best with a smaller step (each weight moves along
    /// the front from there).
    fn stage_optimizer(&self) -> Result<Cmaes, String> {
        let t = self.tuning;
        let cma = match self.finished.first() {
            Some(main) if self.stage > 0 => {
                let u: Vec<f64> = t
                    .free
                    .iter()
                    .zip(&main.best)
                    .map(|(f, v)| f.bounds.coordinate(*v))
                    .collect();
                let mut settings = t.settings();
                settings.sigma0 = t
                    .file
                    .tradeoff
                    .as_ref()
                    .and_then(|tr| tr.sigma0)
                    .unwrap_or(settings.sigma0 / 4.0);
                Cmaes::new(&u, &settings)?
            }
            _ => Cmaes::new(&t.start_coordinates(), &t.settings())?,
        };
        Ok(cma.with_tol_x(TOL_X))
    }

    /// Records the running stage's result and moves to the next.
    fn end_stage(&mut self, ended: &str) {
        let t = self.tuning;
        let Some(cma) = self.cma.take() else {
            return;
        };
        let (best, best_f) = match cma.best() {
            Some((x, f)) => (t.values(x), f),
            None => (t.start_values(), f64::NAN),
        };
        let stage = self.stage;
        self.finished.push(StageResult {
            stage,
            weight: (stage > 0)
                .then(|| t.file.tradeoff.as_ref().map(|tr| tr.weights[stage - 1]))
                .flatten(),
            best,
            best_f,
            generations: cma.state().generation,
            evaluations: cma.state().evaluations,
            ended: ended.into(),
        });
        self.stage += 1;
    }

    /// One generation of the running stage.
    fn generation(&mut self, tick: &(dyn Fn() + Sync)) -> Result<Generation, String> {
        let t = self.tuning;
        let (stage, stages) = (self.stage, t.stages());
        let scoring = t.scoring(stage);
        let reference = &self.reference;
        let f = |u: &[f64]| {
            let cfg = t.config(&t.values(u));
            let m = t.measure_configs(std::slice::from_ref(&cfg)).remove(0);
            tick();
            t.score(&cfg, &m, reference, &scoring).total
        };
        let Some(cma) = self.cma.as_mut() else {
            return Err("no optimizer is running".into());
        };
        let (stats, scores) = generation(cma, f)?;
        let lambda = cma.lambda();
        let optimizer = cma.state().clone();
        self.history.push(HistoryRow {
            stage,
            generation: stats.generation,
            evaluations: stats.evaluations,
            best: stats.best,
            median: stats.median,
            best_so_far: stats.best_so_far,
            sigma: stats.sigma,
        });
        let checkpoint = Checkpoint {
            fingerprint: t.fingerprint.clone(),
            stage,
            optimizer,
            finished: self.finished.clone(),
            history: self.history.clone(),
        };
        Ok(Generation {
            stage,
            stages,
            stats,
            scores,
            budget: t.budget(),
            lambda,
            checkpoint,
        })
    }
}

/// Why a stage's optimizer ends before its next generation, if it does.
fn stage_end(cma: &Cmaes, budget: Budget) -> Option<&'static str> {
    match cma.stop() {
        Some(Stop::Converged) => return Some("converged"),
        Some(Stop::Degenerate) => return Some("degenerate"),
        None => {}
    }
    let st = cma.state();
    (!budget.allows(st.generation, st.evaluations, st.lambda)).then_some("budget")
}
