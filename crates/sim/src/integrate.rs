//! Integrators for `x_dot = f(t, x)`: fixed-step classical Runge-Kutta (RK4) and an adaptive
//! Dormand-Prince 5(4) with error control (Dormand & Prince, J. Comp. Appl. Math. 6 (1980)
//! 19-26; Hairer, Norsett, Wanner, "Solving ODEs I", sec. II.4-II.5).
//!
//! Both advance a state exactly to a given time (the last step is shortened), so that the
//! closed loop can hold its input over each control period and the replay can split steps
//! at the times of the input rows.

use nalgebra::SVector;

/// A first-order system `x_dot = f(t, x)` of fixed size `N`.
pub trait OdeSystem<const N: usize> {
    /// `f(t, x)`.
    fn derivative(&self, t: f64, x: &SVector<f64, N>) -> SVector<f64, N>;
}

/// One classical RK4 step of size `h` (s) from `(t, x)`.
#[inline]
pub fn rk4_step<S: OdeSystem<N> + ?Sized, const N: usize>(
    sys: &S,
    t: f64,
    x: &SVector<f64, N>,
    h: f64,
) -> SVector<f64, N> {
    let k1 = sys.derivative(t, x);
    let k2 = sys.derivative(t + 0.5 * h, &(x + k1 * (0.5 * h)));
    let k3 = sys.derivative(t + 0.5 * h, &(x + k2 * (0.5 * h)));
    let k4 = sys.derivative(t + h, &(x + k3 * h));
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
}

/// Which integrator to use, and its settings (a scenario's `[timing]`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)
)]
pub enum IntegratorKind {
    /// Fixed-step RK4.
    Rk4 {
        /// Step `h` (s).
        step: f64,
    },
    /// Adaptive Dormand-Prince 5(4).
    DormandPrince45 {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
        /// Largest step (s).
        max_step: f64,
    },
}

impl Default for IntegratorKind {
    fn default() -> Self {
        IntegratorKind::Rk4 { step: 1e-3 }
    }
}

/// Why integration stopped early.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum IntegrationError {
    /// The state stopped being finite.
    #[error("non-finite state at t = {t} s")]
    NonFinite {
        /// Time (s).
        t: f64,
    },
    /// The adaptive step fell below its floor.
    #[error("step size underflow at t = {t} s (h = {h} s)")]
    StepUnderflow {
        /// Time (s).
        t: f64,
        /// The step that was rejected (s).
        h: f64,
    },
}

impl IntegrationError {
    /// When integration stopped (s).
    pub fn time(&self) -> f64 {
        match *self {
            IntegrationError::NonFinite { t } | IntegrationError::StepUnderflow { t, .. } => t,
        }
    }
}

/// An integrator with the state it keeps between calls (the adaptive step size).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Integrator {
    kind: IntegratorKind,
    /// Step proposed for the next adaptive step (s).
    h_next: f64,
    /// Steps taken so far (accepted).
    steps: u64,
    /// Evaluations of `f` so far (rejected steps included).
    evaluations: u64,
}

// Dormand-Prince 5(4) tableau.
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
// Error coefficients: b - b_hat.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;

impl Integrator {
    /// A fresh integrator of the given kind.
    pub fn new(kind: IntegratorKind) -> Integrator {
        let h_next = match kind {
            IntegratorKind::Rk4 { step } => step,
            IntegratorKind::DormandPrince45 { max_step, .. } => max_step.min(1e-3),
        };
        Integrator {
            kind,
            h_next,
            steps: 0,
            evaluations: 0,
        }
    }

    /// Its kind and settings.
    pub fn kind(&self) -> IntegratorKind {
        self.kind
    }

    /// Accepted steps so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Evaluations of `f(t, x)` so far: 4 per RK4 step; for Dormand-Prince, 6 per step tried
    /// (rejected ones included) and 1 at the start of each [`Integrator::advance`] (the
    /// last stage of a step is the first of the next within one call). The cost measure of
    /// the convergence study.
    pub fn evaluations(&self) -> u64 {
        self.evaluations
    }

    /// Counts `n` RK4 steps taken outside [`Integrator::advance`] (runs advanced in
    /// lockstep, `crate::run`), as `advance` counts them: one step, four evaluations each.
    pub(crate) fn count_rk4_steps(&mut self, n: u64) {
        self.steps += n;
        self.evaluations += 4 * n;
    }

    /// Advances `x` from `t0` to exactly `t1`, calling `on_step(t, x)` after each accepted
    /// step. RK4 takes steps of `h`, the last one shortened to land on `t1` (a remainder
    /// below `1e-9 h` is absorbed into the previous step).
    pub fn advance<S, F, const N: usize>(
        &mut self,
        sys: &S,
        t0: f64,
        x0: &SVector<f64, N>,
        t1: f64,
        on_step: F,
    ) -> Result<SVector<f64, N>, IntegrationError>
    where
        S: OdeSystem<N> + ?Sized,
        F: FnMut(f64, &SVector<f64, N>),
    {
        match self.kind {
            IntegratorKind::Rk4 { step } => self.advance_rk4(sys, step, t0, x0, t1, on_step),
            IntegratorKind::DormandPrince45 {
                rtol,
                atol,
                max_step,
            } => self.advance_dp45(sys, (rtol, atol, max_step), t0, x0, t1, on_step),
        }
    }

    /// [`Integrator::advance`] by fixed-step RK4 of `step` (s): steps of `step`, the last
    /// one shortened to land on `t1` (a remainder below `1e-9 step` is absorbed into the
    /// previous step); a non-finite state is an error at the time it is reached.
    fn advance_rk4<S, F, const N: usize>(
        &mut self,
        sys: &S,
        step: f64,
        t0: f64,
        x0: &SVector<f64, N>,
        t1: f64,
        mut on_step: F,
    ) -> Result<SVector<f64, N>, IntegrationError>
    where
        S: OdeSystem<N> + ?Sized,
        F: FnMut(f64, &SVector<f64, N>),
    {
        let mut t = t0;
        let mut x = *x0;
        while t1 - t > 1e-9 * step {
            let h = if t1 - t < step * (1.0 + 1e-9) {
                t1 - t
            } else {
                step
            };
            x = rk4_step(sys, t, &x, h);
            self.evaluations += 4;
            // Land exactly on t1 at the end of the interval.
            t = if t1 - (t + h) <= 1e-9 * step {
                t1
            } else {
                t + h
            };
            self.steps += 1;
            if !x.iter().all(|v| v.is_finite()) {
                return Err(IntegrationError::NonFinite { t });
            }
            on_step(t, &x);
        }
        Ok(x)
    }

    /// [`Integrator::advance`] by adaptive Dormand-Prince 5(4) with tolerances
    /// `(rtol, atol, max_step)` (relative, absolute, largest step (s)): each step tried by
    /// [`dp45_trial`], accepted when its scaled error is at most 1, the next step size
    /// proposed from that error (factor in `[0.2, 5]`); a step below `1e-12 max(|t1|, 1)`
    /// is an error.
    fn advance_dp45<S, F, const N: usize>(
        &mut self,
        sys: &S,
        (rtol, atol, max_step): (f64, f64, f64),
        t0: f64,
        x0: &SVector<f64, N>,
        t1: f64,
        mut on_step: F,
    ) -> Result<SVector<f64, N>, IntegrationError>
    where
        S: OdeSystem<N> + ?Sized,
        F: FnMut(f64, &SVector<f64, N>),
    {
        let mut t = t0;
        let mut x = *x0;
        let mut k1 = sys.derivative(t, &x);
        self.evaluations += 1;
        let span = (t1 - t0).abs().max(1e-300);
        while t1 - t > 1e-12 * span {
            let mut h = self.h_next.min(max_step).min(t1 - t);
            if t1 - t - h < 1e-12 * span {
                h = t1 - t;
            }
            let h_min = 1e-12 * t1.abs().max(1.0);
            loop {
                if h < h_min {
                    return Err(IntegrationError::StepUnderflow { t, h });
                }
                let (x_new, k7, err) = dp45_trial(sys, t, &x, &k1, h, (rtol, atol));
                self.evaluations += 6;
                if !err.is_finite() {
                    h *= 0.2;
                    continue;
                }
                let fac = if err == 0.0 {
                    5.0
                } else {
                    (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
                };
                if err <= 1.0 {
                    let landed = t1 - (t + h) <= 1e-12 * span;
                    t = if landed { t1 } else { t + h };
                    x = x_new;
                    k1 = k7; // first-same-as-last
                    self.steps += 1;
                    // Keep the proposal of a full step even if this one was clipped.
                    if !landed || h >= self.h_next {
                        self.h_next = h * fac;
                    }
                    on_step(t, &x);
                    break;
                }
                h *= fac.min(1.0);
            }
        }
        Ok(x)
    }
}

/// One Dormand-Prince 5(4) step of size `h` (s) from `(t, x)` whose first stage is `k1`
/// (`f(t, x)`), with tolerances `(rtol, atol)`: the fifth-order state at `t + h`, its
/// derivative there (the next step's first stage) and the RMS over components of the
/// embedded error scaled by `atol + rtol max(|x_i|, |x_new_i|)`. Six evaluations of `f`.
fn dp45_trial<S, const N: usize>(
    sys: &S,
    t: f64,
    x: &SVector<f64, N>,
    k1: &SVector<f64, N>,
    h: f64,
    (rtol, atol): (f64, f64),
) -> (SVector<f64, N>, SVector<f64, N>, f64)
where
    S: OdeSystem<N> + ?Sized,
{
    let (x, k1) = (*x, *k1);
    let k2 = sys.derivative(t + h / 5.0, &(x + k1 * (h * A21)));
    let k3 = sys.derivative(t + 3.0 * h / 10.0, &(x + (k1 * A31 + k2 * A32) * h));
    let k4 = sys.derivative(
        t + 4.0 * h / 5.0,
        &(x + (k1 * A41 + k2 * A42 + k3 * A43) * h),
    );
    let k5 = sys.derivative(
        t + 8.0 * h / 9.0,
        &(x + (k1 * A51 + k2 * A52 + k3 * A53 + k4 * A54) * h),
    );
    let k6 = sys.derivative(
        t + h,
        &(x + (k1 * A61 + k2 * A62 + k3 * A63 + k4 * A64 + k5 * A65) * h),
    );
    let x_new = x + (k1 * B1 + k3 * B3 + k4 * B4 + k5 * B5 + k6 * B6) * h;
    let k7 = sys.derivative(t + h, &x_new);
    let err_v = (k1 * E1 + k3 * E3 + k4 * E4 + k5 * E5 + k6 * E6 + k7 * E7) * h;
    let mut err2 = 0.0;
    for i in 0..N {
        let sc = atol + rtol * x[i].abs().max(x_new[i].abs());
        err2 += (err_v[i] / sc).powi(2);
    }
    let err = (err2 / N as f64).sqrt();
    (x_new, k7, err)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    /// Harmonic oscillator `x'' = -w^2 x`, known solution.
    struct Oscillator(f64);
    impl OdeSystem<2> for Oscillator {
        fn derivative(&self, _t: f64, x: &Vector2<f64>) -> Vector2<f64> {
            Vector2::new(x[1], -self.0 * self.0 * x[0])
        }
    }

    fn error(kind: IntegratorKind) -> f64 {
        let w = 3.0;
        let mut integ = Integrator::new(kind);
        let x = integ
            .advance(&Oscillator(w), 0.0, &Vector2::new(1.0, 0.0), 2.0, |_, _| {})
            .unwrap();
        ((x[0] - (2.0 * w).cos()).powi(2) + (x[1] + w * (2.0 * w).sin()).powi(2)).sqrt()
    }

    #[test]
    fn rk4_has_order_four_on_oscillator() {
        let e1 = error(IntegratorKind::Rk4 { step: 0.02 });
        let e2 = error(IntegratorKind::Rk4 { step: 0.01 });
        let order = (e1 / e2).log2();
        assert!((order - 4.0).abs() < 0.1, "order {order}");
    }

    #[test]
    fn rk4_lands_exactly_on_end_time() {
        let mut integ = Integrator::new(IntegratorKind::Rk4 { step: 0.003 });
        let mut last = 0.0;
        let mut n = 0;
        integ
            .advance(
                &Oscillator(1.0),
                0.0,
                &Vector2::new(1.0, 0.0),
                0.01,
                |t, _| {
                    last = t;
                    n += 1;
                },
            )
            .unwrap();
        assert_eq!(last, 0.01);
        assert_eq!(n, 4); // 3 full steps and one of 1 ms
    }

    /// The oscillator, counting its evaluations.
    struct Counted(Oscillator, std::cell::Cell<u64>);
    impl OdeSystem<2> for Counted {
        fn derivative(&self, t: f64, x: &Vector2<f64>) -> Vector2<f64> {
            self.1.set(self.1.get() + 1);
            self.0.derivative(t, x)
        }
    }

    #[test]
    fn evaluations_are_counted_as_made() {
        for kind in [
            IntegratorKind::Rk4 { step: 0.003 },
            IntegratorKind::DormandPrince45 {
                rtol: 1e-9,
                atol: 1e-9,
                max_step: 0.1,
            },
        ] {
            let sys = Counted(Oscillator(3.0), std::cell::Cell::new(0));
            let mut integ = Integrator::new(kind);
            let mut x = Vector2::new(1.0, 0.0);
            // Several calls, as the closed loop makes them (one per control period).
            for k in 0..20 {
                let (t0, t1) = (k as f64 * 0.1, (k + 1) as f64 * 0.1);
                x = integ.advance(&sys, t0, &x, t1, |_, _| {}).unwrap();
            }
            assert_eq!(integ.evaluations(), sys.1.get(), "{kind:?}");
            assert!(integ.evaluations() >= 4 * integ.steps(), "{kind:?}");
        }
    }

    #[test]
    fn dormand_prince_meets_its_tolerance() {
        for tol in [1e-6, 1e-9] {
            let e = error(IntegratorKind::DormandPrince45 {
                rtol: tol,
                atol: tol,
                max_step: 0.1,
            });
            assert!(e < 50.0 * tol, "tol {tol}: error {e}");
            assert!(e > 0.0);
        }
    }
}
