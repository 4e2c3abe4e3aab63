//! The generation loop of the optimizer, with each generation's evaluations in parallel.

use crate::cmaes::{ranking, Cmaes, Stop};
use rayon::prelude::*;

/// When to stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Budget {
    /// Most generations (counted from the optimizer's first), if limited.
    pub generations: Option<u64>,
    /// Most evaluations: a generation is started only while the total stays within it.
    pub evaluations: Option<u64>,
}

impl Budget {
    /// Whether another generation of `lambda` evaluations fits after `generation` generations
    /// and `evaluations` evaluations.
    pub fn allows(&self, generation: u64, evaluations: u64, lambda: usize) -> bool {
        self.generations.is_none_or(|g| generation < g)
            && self
                .evaluations
                .is_none_or(|e| evaluations + lambda as u64 <= e)
    }
}

/// What one generation gave.
#[derive(Debug, Clone, PartialEq)]
pub struct GenerationStats {
    /// Its number (1 for the first).
    pub generation: u64,
    /// Evaluations so far.
    pub evaluations: u64,
    /// Best value of this generation.
    pub best: f64,
    /// Median value of this generation (NaN counted as the largest).
    pub median: f64,
    /// Best value so far.
    pub best_so_far: f64,
    /// Step size after the update.
    pub sigma: f64,
}

/// Why the loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ended {
    /// The budget is spent.
    Budget,
    /// The optimizer stopped ([`Stop`]).
    Optimizer(Stop),
    /// The callback asked to stop.
    Interrupted,
}

/// Median of a generation's values (NaN ranks last).
pub fn median(values: &[f64]) -> f64 {
    let order = ranking(values);
    let n = order.len();
    if n == 0 {
        return f64::NAN;
    }
    let at = |k: usize| values[order[k]];
    if n % 2 == 1 {
        at(n / 2)
    } else {
        0.5 * (at(n / 2 - 1) + at(n / 2))
    }
}

/// Runs one generation: draws the candidates, evaluates them with `f` in parallel on the
/// current rayon pool (the values kept in the candidates' order), updates the optimizer, and
/// returns the generation's figures and the candidates' values.
pub fn generation<F>(cma: &mut Cmaes, f: F) -> Result<(GenerationStats, Vec<f64>), String>
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    let xs = cma.ask();
    let values: Vec<f64> = xs.par_iter().map(|x| f(x)).collect();
    cma.tell(&xs, &values)?;
    let order = ranking(&values);
    let stats = GenerationStats {
        generation: cma.state().generation,
        evaluations: cma.state().evaluations,
        best: values[order[0]],
        median: median(&values),
        best_so_far: cma.best().map_or(f64::NAN, |b| b.1),
        sigma: cma.sigma(),
    };
    Ok((stats, values))
}

/// Runs generations until the budget is spent or the optimizer stops. Each generation's
/// candidates are evaluated by `f` in parallel on the current rayon pool, the values kept in
/// the candidates' order; `after` sees the optimizer after each update (to save a checkpoint)
/// and returns `false` to stop. The result does not depend on the number of threads.
pub fn minimize<F, A>(cma: &mut Cmaes, budget: Budget, f: F, mut after: A) -> Result<Ended, String>
where
    F: Fn(&[f64]) -> f64 + Sync,
    A: FnMut(&Cmaes, &GenerationStats) -> bool,
{
    loop {
        if let Some(s) = cma.stop() {
            return Ok(Ended::Optimizer(s));
        }
        let st = cma.state();
        if !budget.allows(st.generation, st.evaluations, st.lambda) {
            return Ok(Ended::Budget);
        }
        let (stats, _) = generation(cma, &f)?;
        if !after(cma, &stats) {
            return Ok(Ended::Interrupted);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn budget_counts_whole_generations() {
        let b = Budget {
            generations: Some(3),
            evaluations: Some(25),
        };
        assert!(b.allows(0, 0, 10));
        assert!(b.allows(1, 10, 10));
        assert!(!b.allows(2, 20, 10)); // 30 > 25
        assert!(!b.allows(3, 0, 1));
        assert!(Budget::default().allows(1000, 1000, 10));
    }

    #[test]
    fn median_of_odd_and_even() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert_eq!(median(&[f64::NAN, 1.0, 2.0]), 2.0);
    }
}
