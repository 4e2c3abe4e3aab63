//! A compact (mu/mu_w, lambda)-CMA-ES: rank-one and rank-mu updates of the covariance,
//! cumulative step-size adaptation, an eigendecomposition per generation. After Hansen,
//! "The CMA Evolution Strategy: A Tutorial" (2016), with positive recombination weights.
//!
//! The optimizer is driven by ask and tell: [`Cmaes::ask`] gives a generation's candidates,
//! the caller evaluates them (in any order, on any number of threads) and hands the values
//! back in the candidates' order to [`Cmaes::tell`]. Nothing in it depends on how the
//! evaluations were scheduled:
//! - the candidates of generation `g` are drawn sequentially from one ChaCha8 generator
//!   seeded from `(seed, g)`, so asking twice gives the same candidates;
//! - the ranking sorts by value with ties broken by index (NaN ranks last).
//!
//! The whole state is a [`CmaesState`] (serializable, exact through JSON): restoring it with
//! [`Cmaes::from_state`] continues to the same result as an uninterrupted run. The strategy
//! constants and the eigendecomposition are derived from it again, by the same code.
//!
//! The search space is unbounded; bounds are the caller's mapping (see [`crate::space`]).

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// How to start the optimizer.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Population size `lambda` (at least 2); `None` for the default `4 + floor(3 ln n)`.
    pub population: Option<usize>,
    /// Initial step size `sigma_0` (> 0), in the units of the search space.
    pub sigma0: f64,
    /// Seed of the candidates.
    pub seed: u64,
}

/// The default population size for `n` dimensions, `4 + floor(3 ln n)`.
pub fn default_population(n: usize) -> usize {
    4 + (3.0 * (n.max(1) as f64).ln()).floor() as usize
}

/// The complete state of the optimizer between two generations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CmaesState {
    /// Dimension `n`.
    pub dim: usize,
    /// Population size `lambda`.
    pub lambda: usize,
    /// Seed of the candidates (generation `g` draws from a generator seeded by `(seed, g)`).
    pub seed: u64,
    /// Generations told so far.
    pub generation: u64,
    /// Evaluations told so far.
    pub evaluations: u64,
    /// Mean of the search distribution `m`.
    #[serde(with = "crate::exact::reals")]
    pub mean: Vec<f64>,
    /// Step size `sigma`.
    #[serde(with = "crate::exact::real")]
    pub sigma: f64,
    /// Covariance matrix `C`, row by row (`n * n`).
    #[serde(with = "crate::exact::reals")]
    pub cov: Vec<f64>,
    /// Evolution path of the covariance `p_c`.
    #[serde(with = "crate::exact::reals")]
    pub pc: Vec<f64>,
    /// Evolution path of the step size `p_sigma`.
    #[serde(with = "crate::exact::reals")]
    pub ps: Vec<f64>,
    /// Best candidate told so far (empty before the first generation).
    #[serde(with = "crate::exact::reals")]
    pub best_x: Vec<f64>,
    /// Its value (`inf` before the first generation).
    #[serde(with = "crate::exact::real")]
    pub best_f: f64,
}

/// Strategy constants of Hansen's tutorial, table 1, for `n` and `lambda`.
#[derive(Debug, Clone)]
struct Strategy {
    mu: usize,
    weights: Vec<f64>,
    mueff: f64,
    cc: f64,
    cs: f64,
    c1: f64,
    cmu: f64,
    damps: f64,
    chi_n: f64,
}

impl Strategy {
    fn new(n: usize, lambda: usize) -> Strategy {
        let nf = n as f64;
        let mu = lambda / 2;
        let raw: Vec<f64> = (1..=mu)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - (i as f64).ln())
            .collect();
        let sum: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / sum).collect();
        let mueff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let cc = (4.0 + mueff / nf) / (nf + 4.0 + 2.0 * mueff / nf);
        let cs = (mueff + 2.0) / (nf + mueff + 5.0);
        let c1 = 2.0 / ((nf + 1.3).powi(2) + mueff);
        let cmu = (1.0 - c1).min(2.0 * (mueff - 2.0 + 1.0 / mueff) / ((nf + 2.0).powi(2) + mueff));
        let damps = 1.0 + 2.0 * (((mueff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + cs;
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        Strategy {
            mu,
            weights,
            mueff,
            cc,
            cs,
            c1,
            cmu,
            damps,
            chi_n,
        }
    }
}

/// Why the optimizer cannot go on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// The search distribution has shrunk below the tolerance (`sigma * sqrt(max eig C)`).
    Converged,
    /// The covariance or step size stopped being finite or positive, or `C` became too
    /// ill-conditioned (largest over smallest eigenvalue above 1e14).
    Degenerate,
}

/// The optimizer: its state and what is derived from it.
#[derive(Debug, Clone)]
pub struct Cmaes {
    state: CmaesState,
    strategy: Strategy,
    /// Eigenvectors of `C`, column by column.
    b: DMatrix<f64>,
    /// Square roots of the eigenvalues of `C`.
    d: DVector<f64>,
    /// Tolerance on `sigma * max(d)` below which the search counts as converged.
    tol_x: f64,
}

/// Ranks values ascending, NaN last, ties by index.
pub fn ranking(values: &[f64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..values.len()).collect();
    let key = |v: f64| if v.is_nan() { f64::INFINITY } else { v };
    order.sort_by(|&a, &b| key(values[a]).total_cmp(&key(values[b])).then(a.cmp(&b)));
    order
}

fn generation_rng(seed: u64, generation: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(uam_sim::campaign::run_seed(seed, generation as usize))
}

impl Cmaes {
    /// Default tolerance of [`Stop::Converged`].
    pub const DEFAULT_TOL_X: f64 = 1e-12;

    /// A fresh optimizer around `x0` with covariance `I`. Errors: an empty or non-finite
    /// `x0`, a step size that is not finite and positive, a population below 2.
    pub fn new(x0: &[f64], settings: &Settings) -> Result<Cmaes, String> {
        let n = x0.len();
        if n == 0 {
            return Err("nothing to optimize: the dimension is 0".into());
        }
        if !x0.iter().all(|v| v.is_finite()) {
            return Err(format!("the start {x0:?} is not finite"));
        }
        if !(settings.sigma0.is_finite() && settings.sigma0 > 0.0) {
            return Err(format!(
                "the step size {} must be finite and > 0",
                settings.sigma0
            ));
        }
        let lambda = settings.population.unwrap_or_else(|| default_population(n));
        if lambda < 2 {
            return Err(format!("the population {lambda} must be at least 2"));
        }
        let mut cov = vec![0.0; n * n];
        for i in 0..n {
            cov[i * n + i] = 1.0;
        }
        Cmaes::from_state(CmaesState {
            dim: n,
            lambda,
            seed: settings.seed,
            generation: 0,
            evaluations: 0,
            mean: x0.to_vec(),
            sigma: settings.sigma0,
            cov,
            pc: vec![0.0; n],
            ps: vec![0.0; n],
            best_x: Vec::new(),
            best_f: f64::INFINITY,
        })
    }

    /// The optimizer of a saved state (checked for consistent sizes).
    pub fn from_state(state: CmaesState) -> Result<Cmaes, String> {
        let n = state.dim;
        if n == 0
            || state.lambda < 2
            || state.mean.len() != n
            || state.cov.len() != n * n
            || state.pc.len() != n
            || state.ps.len() != n
            || !(state.best_x.is_empty() || state.best_x.len() == n)
        {
            return Err(format!(
                "inconsistent optimizer state: dimension {n}, population {}, mean {}, \
                 covariance {}, paths {} and {}, best {}",
                state.lambda,
                state.mean.len(),
                state.cov.len(),
                state.pc.len(),
                state.ps.len(),
                state.best_x.len()
            ));
        }
        let strategy = Strategy::new(n, state.lambda);
        let mut c = Cmaes {
            state,
            strategy,
            b: DMatrix::identity(n, n),
            d: DVector::from_element(n, 1.0),
            tol_x: Self::DEFAULT_TOL_X,
        };
        c.decompose();
        Ok(c)
    }

    /// The same optimizer with another convergence tolerance on `sigma * sqrt(max eig C)`.
    pub fn with_tol_x(mut self, tol_x: f64) -> Cmaes {
        self.tol_x = tol_x;
        self
    }

    /// The state (to save a checkpoint).
    pub fn state(&self) -> &CmaesState {
        &self.state
    }

    /// Population size `lambda`.
    pub fn lambda(&self) -> usize {
        self.state.lambda
    }

    /// Number of parents `mu`.
    pub fn mu(&self) -> usize {
        self.strategy.mu
    }

    /// Variance-effective selection mass `mu_eff`.
    pub fn mueff(&self) -> f64 {
        self.strategy.mueff
    }

    /// Mean of the search distribution.
    pub fn mean(&self) -> &[f64] {
        &self.state.mean
    }

    /// Step size `sigma`.
    pub fn sigma(&self) -> f64 {
        self.state.sigma
    }

    /// Standard deviation of the search distribution along each coordinate,
    /// `sigma sqrt(C_ii)`.
    pub fn std_devs(&self) -> Vec<f64> {
        let n = self.state.dim;
        (0..n)
            .map(|i| self.state.sigma * self.state.cov[i * n + i].max(0.0).sqrt())
            .collect()
    }

    /// Best candidate told so far and its value (`None` before the first generation).
    pub fn best(&self) -> Option<(&[f64], f64)> {
        (!self.state.best_x.is_empty()).then_some((&self.state.best_x[..], self.state.best_f))
    }

    /// Whether the optimizer cannot go on, and why.
    pub fn stop(&self) -> Option<Stop> {
        let dmax = self.d.max();
        let dmin = self.d.min();
        if !(self.state.sigma.is_finite() && self.state.sigma > 0.0 && dmin > 0.0)
            || dmax * dmax > 1e14 * dmin * dmin
        {
            return Some(Stop::Degenerate);
        }
        (self.state.sigma * dmax < self.tol_x).then_some(Stop::Converged)
    }

    /// Recomputes `B` and `D` from `C` (symmetrized first).
    fn decompose(&mut self) {
        let n = self.state.dim;
        let c = DMatrix::from_fn(n, n, |i, j| {
            0.5 * (self.state.cov[i * n + j] + self.state.cov[j * n + i])
        });
        if !c.iter().all(|v| v.is_finite()) {
            self.d = DVector::from_element(n, f64::NAN);
            return;
        }
        let eig = SymmetricEigen::new(c);
        self.b = eig.eigenvectors;
        // Rounding can leave an eigenvalue slightly negative: floor it, so that `D` stays
        // real (the conditioning check of `stop` then ends the run).
        self.d = eig.eigenvalues.map(|l| l.max(f64::MIN_POSITIVE).sqrt());
    }

    /// The candidates of the next generation: `lambda` points `m + sigma B D z`, `z` drawn
    /// from a generator seeded by the seed and the generation's number.
    pub fn ask(&self) -> Vec<Vec<f64>> {
        let n = self.state.dim;
        let mut rng = generation_rng(self.state.seed, self.state.generation);
        (0..self.state.lambda)
            .map(|_| {
                let z = DVector::from_fn(n, |_, _| StandardNormal.sample(&mut rng));
                let y = &self.b * z.component_mul(&self.d);
                (0..n)
                    .map(|i| self.state.mean[i] + self.state.sigma * y[i])
                    .collect()
            })
            .collect()
    }

    /// Updates the distribution from the candidates of [`Cmaes::ask`] and their values, in
    /// the same order. Errors if the sizes do not match.
    pub fn tell(&mut self, xs: &[Vec<f64>], values: &[f64]) -> Result<(), String> {
        let n = self.state.dim;
        if xs.len() != self.state.lambda
            || values.len() != xs.len()
            || xs.iter().any(|x| x.len() != n)
        {
            return Err(format!(
                "tell: expected {} candidates of dimension {n} and as many values, got {} and {}",
                self.state.lambda,
                xs.len(),
                values.len()
            ));
        }
        let order = ranking(values);
        let best = order[0];
        if values[best] < self.state.best_f || self.state.best_x.is_empty() {
            self.state.best_f = values[best];
            self.state.best_x = xs[best].clone();
        }
        let s = &self.strategy;
        let st = &mut self.state;
        let mean = DVector::from_column_slice(&st.mean);
        let sigma = st.sigma;
        let ys: Vec<DVector<f64>> = order[..s.mu]
            .iter()
            .map(|&k| (DVector::from_column_slice(&xs[k]) - &mean) / sigma)
            .collect();
        let mut yw = DVector::zeros(n);
        for (w, y) in s.weights.iter().zip(&ys) {
            yw.axpy(*w, y, 1.0);
        }
        let new_mean = &mean + sigma * &yw;
        // C^(-1/2) y_w = B D^-1 B^T y_w.
        let inv_sqrt_c_yw = &self.b * (self.b.transpose() * &yw).component_div(&self.d);
        let mut ps = DVector::from_column_slice(&st.ps);
        ps = (1.0 - s.cs) * ps + (s.cs * (2.0 - s.cs) * s.mueff).sqrt() * inv_sqrt_c_yw;
        let gen = st.generation + 1;
        let ps_norm = ps.norm();
        let hsig_lhs = ps_norm / (1.0 - (1.0 - s.cs).powf(2.0 * gen as f64)).sqrt() / s.chi_n;
        let hsig = hsig_lhs < 1.4 + 2.0 / (n as f64 + 1.0);
        let mut pc = DVector::from_column_slice(&st.pc);
        pc *= 1.0 - s.cc;
        if hsig {
            pc += (s.cc * (2.0 - s.cc) * s.mueff).sqrt() * &yw;
        }
        let c_old = DMatrix::from_row_slice(n, n, &st.cov);
        let delta_h = if hsig { 0.0 } else { s.cc * (2.0 - s.cc) };
        let mut c = c_old * (1.0 - s.c1 - s.cmu + s.c1 * delta_h);
        c.ger(s.c1, &pc, &pc, 1.0);
        for (w, y) in s.weights.iter().zip(&ys) {
            c.ger(s.cmu * w, y, y, 1.0);
        }
        st.sigma = sigma * ((s.cs / s.damps) * (ps_norm / s.chi_n - 1.0)).exp();
        st.mean = new_mean.as_slice().to_vec();
        st.ps = ps.as_slice().to_vec();
        st.pc = pc.as_slice().to_vec();
        st.cov = (0..n * n).map(|k| c[(k / n, k % n)]).collect();
        st.generation = gen;
        st.evaluations += xs.len() as u64;
        self.decompose();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constants_match_the_tutorial_for_n_10() {
        // Hansen (2016), table 1 with lambda = 4 + floor(3 ln 10) = 10, mu = 5.
        let s = Strategy::new(10, default_population(10));
        assert_eq!(default_population(10), 10);
        assert_eq!(s.mu, 5);
        assert!((s.weights.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert!(s.weights.windows(2).all(|w| w[0] > w[1]));
        assert!((s.mueff - 3.1672).abs() < 1e-3, "{}", s.mueff);
        assert!(s.c1 + s.cmu <= 1.0);
        assert!((s.chi_n - 3.0847).abs() < 1e-3, "{}", s.chi_n);
    }

    #[test]
    fn ranking_puts_nan_last_and_keeps_ties_in_order() {
        assert_eq!(
            ranking(&[2.0, f64::NAN, 1.0, 2.0, -1.0]),
            vec![4, 2, 0, 3, 1]
        );
    }

    #[test]
    fn asking_twice_gives_the_same_generation() {
        let c = Cmaes::new(
            &[1.0, 2.0, 3.0],
            &Settings {
                population: None,
                sigma0: 0.5,
                seed: 9,
            },
        )
        .unwrap();
        assert_eq!(c.ask(), c.ask());
        assert_eq!(c.ask().len(), default_population(3));
    }

    #[test]
    fn bad_settings_are_refused() {
        let s = |sigma0, population| Settings {
            population,
            sigma0,
            seed: 0,
        };
        assert!(Cmaes::new(&[], &s(1.0, None)).is_err());
        assert!(Cmaes::new(&[f64::NAN], &s(1.0, None)).is_err());
        assert!(Cmaes::new(&[0.0], &s(0.0, None)).is_err());
        assert!(Cmaes::new(&[0.0], &s(1.0, Some(1))).is_err());
        let mut c = Cmaes::new(&[0.0, 0.0], &s(1.0, Some(4))).unwrap();
        assert!(c.tell(&c.ask()[..3], &[1.0, 2.0, 3.0]).is_err());
    }
}
