//! Each effect of `uam_sim::effects` shown quantitatively, against what physics or the
//! effect's own definition predicts:
//!
//! - **rotor lag**: `PlantInput::Lagged` reaches 63.2 % of a thrust step after one time
//!   constant; in a run, a collective thrust step through the lag gives the vertical speed of
//!   a first-order thrust, `a (t - tau (1 - e^(-t/tau)))`, and the thrust read back from the
//!   trace is at 63 % of the step one `tau` after it (100 % at once without the lag);
//! - **constant wind** `F` on the base: with PD and NTSTW holding a point, the thrust axis
//!   settles at `tan(tilt) = |F| / (m g)` (force balance), PD's position offset is
//!   `F / (m K_p)` and NTSTW's integral action takes it to zero;
//! - **sinusoidal wind**: with a gravity-compensating generalized force the total linear
//!   momentum is exactly the integral of the force; in closed loop (PD) the position
//!   responds at the forcing frequency with the amplitude of the PD loop's transfer function;
//! - **gusts**: the sampled Gauss-Markov force has the configured `sigma` per axis and the
//!   correlation `exp(-k dt / tau)`, axes uncorrelated; the same seed gives the same gusts,
//!   another seed other gusts;
//! - **impulse**: the free vehicle at hover thrust gains the linear momentum `J` (its centre
//!   of mass the speed `J / m`), spread over the impulse's duration, also when the impulse
//!   starts between control instants;
//! - **noise and bias**: the controller sees `xi + bias + noise` (recorded inside the loop),
//!   with the configured standard deviations, white; a position bias `b` makes the true
//!   steady position `-b`;
//! - **delay**: the plant's trace with `delay` is the trace without, one period later;
//! - **jitter**: a command's lateness, read back from the vertical speed after a thrust
//!   step, lies in `[0, jitter)`, is the same for the same seed and spreads over the range
//!   across seeds;
//! - **mismatch**: `Mismatch::apply` scales exactly the fields it names; a scenario's plant
//!   is the scaled model while the controllers keep the nominal one (NTSTW's steady thrust
//!   equals the plant's weight, not the nominal weight).

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use uam_config::ScenarioFile;
use uam_control::{
    build_controller, Command, ControlOutput, Controller, ControllerConfig, LawKind,
    ReferenceSample,
};
use uam_model::kinematics::rotation_zyx;
use uam_model::{Inputs, Model, Params, Vector8};
use uam_sim::effects::{Disturbances, EffectsConfig, Mismatch, NoiseConfig, WindConfig};
use uam_sim::reference::Setpoint;
use uam_sim::run::{DivergenceLimits, Run, RunResult};
use uam_sim::scenario::Scenario;
use uam_sim::{IntegratorKind, PlantInput};

const TS: f64 = 0.01;

/// Commands a schedule of actuator inputs, open loop, whatever it is shown.
struct Scripted<F: Fn(f64) -> Command + Send> {
    schedule: F,
}

impl<F: Fn(f64) -> Command + Send> Controller for Scripted<F> {
    fn name(&self) -> &str {
        "scripted"
    }
    fn update(
        &mut self,
        t: f64,
        xi: &Vector8,
        _xi_dot: &Vector8,
        r: &ReferenceSample,
    ) -> ControlOutput {
        let command = (self.schedule)(t);
        ControlOutput {
            command,
            sliding: Vector8::zeros(),
            error: xi - r.xi,
            reference: r.xi,
            generalized_force: Vector8::zeros(),
            actuators: match command {
                Command::Actuators(f) => f,
                Command::Generalized(_) => Inputs::zeros(),
            },
            beta: Vector8::zeros(),
            alpha: Vector8::zeros(),
            saturated: false,
        }
    }
    fn reset(&mut self) {}
}

/// A real controller that also records the state it is shown.
struct Recording {
    inner: Box<dyn Controller>,
    seen: Vec<(Vector8, Vector8)>,
}

impl Controller for Recording {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn update(
        &mut self,
        t: f64,
        xi: &Vector8,
        xi_dot: &Vector8,
        r: &ReferenceSample,
    ) -> ControlOutput {
        self.seen.push((*xi, *xi_dot));
        self.inner.update(t, xi, xi_dot, r)
    }
    fn reset(&mut self) {
        self.inner.reset()
    }
}

/// Runs `ctl` on `plant` from rest at the origin, holding the origin as reference, RK4 at
/// 1 ms, `T_s = 10 ms`.
fn run(
    plant: &Model,
    effects: &EffectsConfig,
    duration: f64,
    ctl: &mut dyn Controller,
) -> RunResult {
    let r = Run::new(plant.clone())
        .reference(Setpoint(Vector8::zeros()))
        .period(TS)
        .integrator(IntegratorKind::Rk4 { step: 1e-3 })
        .duration(duration)
        .effects(effects.clone())
        .limits(DivergenceLimits::default())
        .initial(Vector8::zeros(), Vector8::zeros())
        .simulate(ctl)
        .expect("a valid run");
    assert!(
        r.status.is_completed(),
        "run did not complete: {}",
        r.status
    );
    r
}

fn model() -> Model {
    Model::new(&Params::default())
}

/// Each rotor's thrust at hover (N): the arm hangs straight down, so equal thrusts hold the
/// whole vehicle at rest.
fn hover(m: &Model) -> f64 {
    m.total_mass() * m.gravity() / 4.0
}

/// Hover thrust, plus `extra` per rotor (N) from `t_step` (s) on.
fn thrust_step(m: &Model, extra: f64, t_step: f64) -> impl Fn(f64) -> Command + Send {
    let h = hover(m);
    move |t| {
        let u = if t >= t_step - 1e-9 { h + extra } else { h };
        Command::Actuators(Inputs::from_column_slice(&[u, u, u, u, 0.0, 0.0]))
    }
}

fn scenario(text: &str) -> Scenario {
    ScenarioFile::from_text(Path::new("effects_test.toml"), text).unwrap_or_else(|es| {
        let m: Vec<String> = es.iter().map(|e| e.to_string()).collect();
        panic!("test scenario does not load:\n{}", m.join(""))
    })
}

/// A point-hold scenario at the origin with PD and NTSTW and the given `[effects]` body.
fn hold(duration: f64, effects: &str) -> Scenario {
    scenario(&format!(
        r#"
name = "hold"
duration = {duration:.1}
[reference]
kind = "setpoint"
position = [0.0, 0.0, 0.0]
[metrics]
windows = []
[effects]
{effects}
[[controllers]]
name = "PD"
law = "pd"
[[controllers]]
name = "NTSTW"
law = "ntstw"
"#
    ))
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn std_dev(v: &[f64]) -> f64 {
    let m = mean(v);
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

/// Sample autocorrelation at `lag`.
fn autocorr(v: &[f64], lag: usize) -> f64 {
    let m = mean(v);
    let var: f64 = v.iter().map(|x| (x - m).powi(2)).sum();
    let cov: f64 = (0..v.len() - lag)
        .map(|i| (v[i] - m) * (v[i + lag] - m))
        .sum();
    cov / var
}

// ---------------------------------------------------------------- rotor lag

#[test]
fn lagged_input_reaches_63_percent_after_one_time_constant() {
    let tau = 0.03;
    let start = Inputs::from_column_slice(&[5.0, 5.0, 5.0, 5.0, 0.1, -0.1]);
    let target = Inputs::from_column_slice(&[7.0, 3.0, 6.0, 5.5, 0.3, 0.2]);
    let input = PlantInput::Lagged {
        start,
        target,
        t0: 2.0,
        tau,
    };
    let frac = |t: f64, i: usize| {
        let f = input.actuators_at(t).expect("actuator input");
        (f[i] - start[i]) / (target[i] - start[i])
    };
    for i in 0..4 {
        assert!(frac(2.0, i).abs() < 1e-12, "rotor {i} jumps at t0");
        let f1 = frac(2.0 + tau, i);
        println!("rotor {i}: {:.4} of the step after one tau", f1);
        assert!((f1 - (1.0 - (-1.0f64).exp())).abs() < 1e-12);
        assert!((frac(2.0 + 3.0 * tau, i) - (1.0 - (-3.0f64).exp())).abs() < 1e-12);
    }
    // Joint torques are not lagged.
    let f = input.actuators_at(2.0).expect("actuator input");
    assert_eq!((f[4], f[5]), (target[4], target[5]));
}

/// Vertical speed after a collective thrust step of `4 extra` (N) at `t_step`, with the
/// given lag.
fn step_response(lag: Option<f64>, extra: f64, t_step: f64, duration: f64) -> RunResult {
    let m = model();
    let eff = EffectsConfig {
        rotor_lag: lag,
        ..Default::default()
    };
    run(
        &m,
        &eff,
        duration,
        &mut Scripted {
            schedule: thrust_step(&m, extra, t_step),
        },
    )
}

#[test]
fn rotor_lag_gives_a_first_order_thrust_response() {
    let (tau, extra, t_step) = (0.05, 0.25, 0.5);
    let m = model();
    let a = 4.0 * extra / m.total_mass(); // m/s^2 once the thrust has risen
    let lagged = step_response(Some(tau), extra, t_step, 1.2);
    let direct = step_response(None, extra, t_step, 1.2);
    let k_step = (t_step / TS).round() as usize;
    let mut worst: f64 = 0.0;
    for (k, t) in lagged.trace.t.iter().enumerate() {
        let s = (t - t_step).max(0.0);
        let expect = a * (s - tau * (1.0 - (-s / tau).exp()));
        worst = worst.max((lagged.trace.xi_dot[k][2] - expect).abs());
        // The vehicle stays level and the arm hanging: a pure vertical motion.
        for i in [0, 1, 3, 4, 5, 6, 7] {
            assert!(lagged.trace.xi[k][i].abs() < 1e-9, "channel {i} moved");
        }
    }
    println!("largest deviation of z_dot from the first-order response: {worst:.2e} m/s");
    assert!(worst < 1e-8 * a, "z_dot deviates by {worst}");
    // The thrust at t_step + tau, read back from the trace by a central difference of
    // z_dot (which averages over +-T_s: 1 - e^-1 sinh(h/tau) tau/h = 0.630 for h = T_s).
    let kt = k_step + (tau / TS).round() as usize;
    let thrust_frac = |r: &RunResult, k: usize| {
        (r.trace.xi_dot[k + 1][2] - r.trace.xi_dot[k - 1][2]) / (2.0 * TS) / a
    };
    let f_lag = thrust_frac(&lagged, kt);
    let f_direct = thrust_frac(&direct, kt);
    // The velocity lost to the lag, as a share of its final value a tau: exactly 1 - e^-1
    // at one time constant.
    let lost = |k: usize| (direct.trace.xi_dot[k][2] - lagged.trace.xi_dot[k][2]) / (a * tau);
    println!(
        "thrust one tau after the step: {:.4} of the step with the lag, {:.4} without; \
         velocity deficit {:.4} of a tau (1 - e^-1 = 0.6321)",
        f_lag,
        f_direct,
        lost(kt)
    );
    assert!((f_lag - 0.632).abs() < 0.01, "thrust fraction {f_lag}");
    assert!((f_direct - 1.0).abs() < 1e-6, "without lag: {f_direct}");
    assert!((lost(kt) - (1.0 - (-1.0f64).exp())).abs() < 1e-6);
    assert!((lost(lagged.trace.len() - 1) - 1.0).abs() < 1e-5);
}

// ---------------------------------------------------------------- wind

/// Mean over the last `secs` of the run of `f(k)`.
fn tail_mean(tr: &uam_sim::Trace, secs: f64, f: impl Fn(usize) -> f64) -> f64 {
    let n = tr.len();
    let m = (secs / TS) as usize;
    (n - m..n).map(f).sum::<f64>() / m as f64
}

#[test]
fn constant_wind_tilts_the_thrust_by_atan_f_over_mg() {
    let f = [0.6, -0.4];
    let sc = hold(
        30.0,
        &format!(
            "wind = [{{ kind = \"constant\", force = [{}, {}, 0.0] }}]",
            f[0], f[1]
        ),
    );
    let m = sc.run.plant().clone();
    let mg = m.total_mass() * m.gravity();
    for (i, name) in [(0, "PD"), (1, "NTSTW")] {
        let r = sc.run_controller(i).expect("the scenario runs");
        assert!(
            r.result.status.is_completed(),
            "{name}: {}",
            r.result.status
        );
        let tr = &r.result.trace;
        let axis = |k: usize| {
            let x = tr.xi[k];
            rotation_zyx(x[3], x[4], x[5]) * Vector3::z()
        };
        // Force balance: T R e3 + F - m g e3 = 0, so R e3 ~ (-F_x, -F_y, m g).
        let ax = tail_mean(tr, 5.0, |k| axis(k)[0] / axis(k)[2]);
        let ay = tail_mean(tr, 5.0, |k| axis(k)[1] / axis(k)[2]);
        let ex = tail_mean(tr, 5.0, |k| tr.xi[k][0]);
        let ey = tail_mean(tr, 5.0, |k| tr.xi[k][1]);
        println!(
            "{name}: thrust axis x/z = {ax:.5} (-F_x/mg = {:.5}), y/z = {ay:.5} (-F_y/mg = {:.5}); \
             steady position ({ex:.4}, {ey:.4}) m",
            -f[0] / mg,
            -f[1] / mg
        );
        assert!(
            (ax + f[0] / mg).abs() < 0.02 * f[0].abs() / mg,
            "{name}: x tilt"
        );
        assert!(
            (ay + f[1] / mg).abs() < 0.02 * f[1].abs() / mg,
            "{name}: y tilt"
        );
        if name == "PD" {
            // No integral action: the position loop keeps the offset whose command balances
            // F, e = F / (m K_p) if only the position channels were involved. The rotors
            // allocation reads the wind-balanced thrust as an acceleration (its nominal model
            // knows no wind) and feeds it to the roll and joint channels, whose own steady
            // errors (no integral either) add some tilt demand: the offset comes out larger,
            // same sign, within 25 %.
            let kp = uam_control::config::DEFAULT_PD_KP[0];
            let (px, py) = (f[0] / (m.total_mass() * kp), f[1] / (m.total_mass() * kp));
            println!(
                "PD: F/(m K_p) = ({px:.4}, {py:.4}) m, measured / predicted = ({:.3}, {:.3})",
                ex / px,
                ey / py
            );
            assert!((1.0..1.25).contains(&(ex / px)), "PD x offset {ex} vs {px}");
            assert!((1.0..1.25).contains(&(ey / py)), "PD y offset {ey} vs {py}");
        } else {
            // The super-twisting integral term absorbs the constant force.
            assert!(ex.hypot(ey) < 2e-3, "NTSTW keeps an offset ({ex}, {ey})");
        }
    }
}

/// Linear momentum of the plant along its trace.
fn momenta(m: &Model, r: &RunResult) -> Vec<Vector3<f64>> {
    (0..r.trace.len())
        .map(|k| {
            m.linear_momentum(
                &Vector8::from(r.trace.xi[k]),
                &Vector8::from(r.trace.xi_dot[k]),
            )
        })
        .collect()
}

/// A generalized force that cancels the weight exactly, whatever the configuration: its
/// translational part is `(0, 0, m g)` (the rotations and joints get none). Total linear
/// momentum then changes only by the external force: `p_dot = U_ext[0..3]`.
fn weightless(m: &Model) -> impl Fn(f64) -> Command + Send {
    let mut u = Vector8::zeros();
    u[2] = m.total_mass() * m.gravity();
    move |_| Command::Generalized(u)
}

#[test]
fn sinusoidal_wind_momentum_is_the_integral_of_the_force() {
    let m = model();
    let (amp, fr, ph) = ([0.4, -0.2, 0.3], 0.7, 0.5);
    let eff = EffectsConfig {
        wind: vec![WindConfig::Sinusoid {
            amplitude: amp,
            frequency: fr,
            phase: ph,
        }],
        ..Default::default()
    };
    let r = run(
        &m,
        &eff,
        3.0,
        &mut Scripted {
            schedule: weightless(&m),
        },
    );
    let w = 2.0 * std::f64::consts::PI * fr;
    let mut worst: f64 = 0.0;
    for (k, p) in momenta(&m, &r).iter().enumerate() {
        let t = r.trace.t[k];
        for i in 0..3 {
            let expect = amp[i] / w * (ph.cos() - (w * t + ph).cos());
            worst = worst.max((p[i] - expect).abs());
        }
    }
    println!("sinusoid: largest |p - integral of F| = {worst:.2e} N s");
    assert!(worst < 1e-9, "momentum deviates by {worst}");
}

/// Amplitude of the component of `v` at `f` (Hz), sampled every `TS`.
fn amplitude_at(v: &[f64], f: f64) -> f64 {
    let w = 2.0 * std::f64::consts::PI * f * TS;
    let (mut c, mut s) = (0.0, 0.0);
    for (k, x) in v.iter().enumerate() {
        c += x * (w * k as f64).cos();
        s += x * (w * k as f64).sin();
    }
    2.0 * c.hypot(s) / v.len() as f64
}

#[test]
fn sinusoidal_wind_moves_the_vehicle_at_the_forcing_frequency() {
    let (amp, fr) = (0.5, 0.4);
    let sc = hold(
        30.0,
        &format!(
            "wind = [{{ kind = \"sinusoid\", amplitude = [{amp}, 0.0, 0.0], frequency = {fr} }}]"
        ),
    );
    let r = sc.run_controller(0).expect("the scenario runs"); // PD
    assert!(r.result.status.is_completed());
    // The last 20 s: 8 whole periods of the forcing.
    let x: Vec<f64> = r.result.trace.xi[1000..3000].iter().map(|s| s[0]).collect();
    let at = |f: f64| amplitude_at(&x, f);
    let (a1, a_half, a2, a3) = (at(fr), at(0.5 * fr), at(2.0 * fr), at(3.0 * fr));
    // PD loop x/F = 1 / (m (K_p - w^2 + j K_d w)) (attitude loop taken as instantaneous).
    let m = sc.run.plant().clone().total_mass();
    let w = 2.0 * std::f64::consts::PI * fr;
    let (kp, kd) = (
        uam_control::config::DEFAULT_PD_KP[0],
        uam_control::config::DEFAULT_PD_KD[0],
    );
    // Same caveat as for the constant wind: the roll, pitch and joint loops add to it.
    let predicted = amp / (m * (kp - w * w).hypot(kd * w));
    println!(
        "x amplitude at f = {fr} Hz: {a1:.5} m (PD loop predicts {predicted:.5}); \
         at f/2: {a_half:.2e}, 2f: {a2:.2e}, 3f: {a3:.2e}; y peak {:.2e}",
        r.result.trace.xi[1000..]
            .iter()
            .map(|s| s[1].abs())
            .fold(0.0, f64::max)
    );
    assert!(
        a1 > 20.0 * a_half.max(a2).max(a3),
        "no clear line at the forcing frequency"
    );
    assert!(
        (1.0..1.3).contains(&(a1 / predicted)),
        "amplitude {a1} vs {predicted}"
    );
}

// ---------------------------------------------------------------- gusts

fn gusts(sigma: [f64; 3], tau: f64, n: usize, seed: u64) -> Vec<[f64; 3]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let d = Disturbances::new(
        &[WindConfig::Gust {
            sigma,
            correlation_time: tau,
        }],
        TS,
        n,
        &mut rng,
    );
    (0..=n)
        .map(|k| {
            let f = d.held(k, 0.0);
            [f[0], f[1], f[2]]
        })
        .collect()
}

#[test]
fn gusts_have_the_configured_sigma_and_correlation_time() {
    let (sigma, tau, n) = ([0.3, 0.2, 0.1], 0.5, 400_000);
    let g = gusts(sigma, tau, n, 11);
    let a = (-TS / tau).exp();
    // Effective number of independent samples of an AR(1) series: n (1 - a) / (1 + a).
    let n_eff = n as f64 * (1.0 - a) / (1.0 + a);
    let axes: Vec<Vec<f64>> = (0..3).map(|i| g.iter().map(|s| s[i]).collect()).collect();
    for i in 0..3 {
        let v = &axes[i];
        let (m, s) = (mean(v), std_dev(v));
        let r1 = autocorr(v, 1);
        let lag_tau = (tau / TS).round() as usize;
        let r_tau = autocorr(v, lag_tau);
        println!(
            "axis {i}: mean {m:+.4} N, std {s:.4} N (sigma {}), r(dt) {r1:.5} (exp(-dt/tau) \
             {a:.5}), r(tau) {r_tau:.3} (e^-1 = 0.368)",
            sigma[i]
        );
        // Standard errors: mean sigma / sqrt(n_eff), std sigma / sqrt(2 n_eff).
        assert!(m.abs() < 4.0 * sigma[i] / n_eff.sqrt(), "axis {i} mean {m}");
        assert!(
            (s / sigma[i] - 1.0).abs() < 4.0 / (2.0 * n_eff).sqrt(),
            "axis {i} std {s}"
        );
        assert!(
            (r1 - a).abs() < 4.0 * ((1.0 - a * a) / n as f64).sqrt(),
            "axis {i} r1 {r1}"
        );
        assert!(
            (r_tau - (-1.0f64).exp()).abs() < 0.05,
            "axis {i} r(tau) {r_tau}"
        );
    }
    // Axes are independent.
    let norm: Vec<Vec<f64>> = (0..3)
        .map(|i| axes[i].iter().map(|x| x / sigma[i]).collect())
        .collect();
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        let c = mean(
            &(0..=n)
                .map(|k| norm[i][k] * norm[j][k])
                .collect::<Vec<f64>>(),
        );
        println!("corr(axis {i}, axis {j}) = {c:+.4}");
        assert!(
            c.abs() < 4.0 / n_eff.sqrt(),
            "axes {i}, {j} correlated: {c}"
        );
    }
}

#[test]
fn gusts_are_reproducible_with_the_seed() {
    let (sigma, tau) = ([0.3, 0.3, 0.15], 1.0);
    assert_eq!(gusts(sigma, tau, 1000, 5), gusts(sigma, tau, 1000, 5));
    let (a, b) = (gusts(sigma, tau, 1000, 5), gusts(sigma, tau, 1000, 6));
    assert!(
        a.iter().zip(&b).all(|(x, y)| x != y),
        "seeds 5 and 6 share samples"
    );
    // Through a run: the plant's trace is fixed by `effects.seed`.
    let m = model();
    let trace = |seed: u64| {
        let eff = EffectsConfig {
            wind: vec![WindConfig::Gust {
                sigma,
                correlation_time: tau,
            }],
            seed,
            ..Default::default()
        };
        run(
            &m,
            &eff,
            1.0,
            &mut Scripted {
                schedule: thrust_step(&m, 0.0, 0.0),
            },
        )
        .trace
    };
    let (t5, t5b, t6) = (trace(5), trace(5), trace(6));
    assert_eq!(t5.xi, t5b.xi);
    assert_ne!(t5.xi, t6.xi);
    // The gusts really push: after 1 s the vehicle has moved by about sigma t^2 / (2 m).
    let d = t5.xi.last().map(|x| x[0].hypot(x[1])).unwrap_or(0.0);
    println!("gusts moved the open-loop vehicle {d:.4} m in 1 s");
    assert!(d > 1e-3);
}

// ---------------------------------------------------------------- impulse

#[test]
fn impulse_changes_the_momentum_of_the_free_vehicle_by_j() {
    let m = model();
    let j = [0.03, -0.02, 0.01]; // N s
    let (t0, dur) = (0.503, 0.01); // starts and ends between control instants
    let eff = EffectsConfig {
        wind: vec![WindConfig::Impulse {
            time: t0,
            impulse: j,
            duration: dur,
        }],
        ..Default::default()
    };
    // At hover thrust (rotors: the base may tilt a little after the push) and with a
    // weight-cancelling generalized force (exact momentum balance).
    for (what, tol, r) in [
        (
            "hover thrust",
            0.01,
            run(
                &m,
                &eff,
                0.6,
                &mut Scripted {
                    schedule: thrust_step(&m, 0.0, 0.0),
                },
            ),
        ),
        (
            "weightless",
            1e-9,
            run(
                &m,
                &eff,
                0.6,
                &mut Scripted {
                    schedule: weightless(&m),
                },
            ),
        ),
    ] {
        let p = momenta(&m, &r);
        let at = |t: f64| p[(t / TS).round() as usize];
        let jn = Vector3::from(j).norm();
        // Before: nothing; 0.7 of the impulse by 0.51 s (7 ms of 10); all of it after.
        assert!(at(0.50).norm() < 1e-12, "{what}: moved before the impulse");
        let mid = at(0.51) - Vector3::from(j) * ((0.51 - t0) / dur);
        let after = at(0.52) - Vector3::from(j);
        let v = at(0.52) / m.total_mass();
        println!(
            "{what}: centre-of-mass speed after the impulse ({:.5}, {:.5}, {:.5}) m/s, J/m = \
             ({:.5}, {:.5}, {:.5}); |p - J| = {:.2e}, mid-impulse |p - 0.7 J| = {:.2e} N s",
            v[0],
            v[1],
            v[2],
            j[0] / m.total_mass(),
            j[1] / m.total_mass(),
            j[2] / m.total_mass(),
            after.norm(),
            mid.norm()
        );
        assert!(after.norm() < tol * jn, "{what}: momentum after {after}");
        assert!(mid.norm() < tol * jn, "{what}: momentum mid-impulse {mid}");
    }
}

// ---------------------------------------------------------------- noise and bias

fn recording(name: &str, law: LawKind) -> Recording {
    Recording {
        inner: build_controller(&ControllerConfig::new(name, law), &Params::default(), TS)
            .expect("valid controller settings"),
        seen: Vec::new(),
    }
}

#[test]
fn controller_sees_state_plus_bias_plus_noise() {
    let m = model();
    let noise = NoiseConfig {
        xi_std: [0.005, 0.004, 0.003, 0.002, 0.002, 0.001, 0.002, 0.002],
        xi_dot_std: [0.02, 0.02, 0.01, 0.009, 0.009, 0.008, 0.01, 0.01],
        xi_bias: [0.05, -0.02, 0.03, 0.0, 0.0, 0.01, -0.02, 0.02],
    };
    let eff = EffectsConfig {
        noise: Some(noise.clone()),
        seed: 3,
        ..Default::default()
    };
    let mut ctl = recording("PD", LawKind::Pd);
    let r = run(&m, &eff, 20.0, &mut ctl);
    let n = r.trace.len();
    assert_eq!(ctl.seen.len(), n);
    for i in 0..8 {
        let dxi: Vec<f64> = (0..n)
            .map(|k| ctl.seen[k].0[i] - r.trace.xi[k][i])
            .collect();
        let dv: Vec<f64> = (0..n)
            .map(|k| ctl.seen[k].1[i] - r.trace.xi_dot[k][i])
            .collect();
        let (mx, sx, rx) = (mean(&dxi), std_dev(&dxi), autocorr(&dxi, 1));
        let (mv, sv, rv) = (mean(&dv), std_dev(&dv), autocorr(&dv, 1));
        if i < 3 {
            println!(
                "channel {i}: seen - true xi: mean {mx:+.5} (bias {:+.3}), std {sx:.5} ({}), \
                 r1 {rx:+.3}; xi_dot: mean {mv:+.5}, std {sv:.5} ({}), r1 {rv:+.3}",
                noise.xi_bias[i], noise.xi_std[i], noise.xi_dot_std[i]
            );
        }
        let se = 4.0 / (n as f64).sqrt();
        assert!(
            (mx - noise.xi_bias[i]).abs() < se * noise.xi_std[i],
            "xi[{i}] mean {mx}"
        );
        assert!(
            (sx / noise.xi_std[i] - 1.0).abs() < 0.05,
            "xi[{i}] std {sx}"
        );
        assert!(rx.abs() < se, "xi[{i}] noise not white: {rx}");
        assert!(mv.abs() < se * noise.xi_dot_std[i], "xi_dot[{i}] mean {mv}");
        assert!(
            (sv / noise.xi_dot_std[i] - 1.0).abs() < 0.05,
            "xi_dot[{i}] std {sv}"
        );
        assert!(rv.abs() < se, "xi_dot[{i}] noise not white: {rv}");
    }
}

#[test]
fn position_bias_offsets_the_true_position_by_minus_b() {
    let b = [0.05, -0.03, 0.02];
    let sc = hold(
        20.0,
        &format!(
            "noise = {{ xi_bias = [{}, {}, {}, 0.0, 0.0, 0.0, 0.0, 0.0] }}",
            b[0], b[1], b[2]
        ),
    );
    for (i, name) in [(0, "PD"), (1, "NTSTW")] {
        let r = sc.run_controller(i).expect("the scenario runs");
        assert!(r.result.status.is_completed());
        let tr = &r.result.trace;
        let p: Vec<f64> = (0..3)
            .map(|c| tail_mean(tr, 3.0, |k| tr.xi[k][c]))
            .collect();
        println!(
            "{name}: steady true position ({:+.5}, {:+.5}, {:+.5}) m with bias ({}, {}, {})",
            p[0], p[1], p[2], b[0], b[1], b[2]
        );
        for c in 0..3 {
            assert!(
                (p[c] + b[c]).abs() < 1e-3,
                "{name}: axis {c} at {} not {}",
                p[c],
                -b[c]
            );
        }
    }
}

// ---------------------------------------------------------------- delay and jitter

#[test]
fn delay_applies_each_command_one_period_late() {
    let m = model();
    let plain = EffectsConfig::default();
    let delayed = EffectsConfig {
        delay: true,
        ..Default::default()
    };
    // A command that changes every period after 0.2 s (thrust and a pitching moment).
    let h = hover(&m);
    let schedule = move |t: f64| {
        let s = if t < 0.2 - 1e-9 {
            0.0
        } else {
            0.3 * (7.0 * t).sin()
        };
        Command::Actuators(Inputs::from_column_slice(&[
            h + s,
            h,
            h - 0.5 * s,
            h,
            0.01 * s,
            0.0,
        ]))
    };
    let a = run(&m, &plain, 1.0, &mut Scripted { schedule });
    let b = run(&m, &delayed, 1.0, &mut Scripted { schedule });
    let n = a.trace.len();
    let mut worst: f64 = 0.0;
    let mut differ: f64 = 0.0;
    for k in 0..n - 1 {
        for i in 0..8 {
            worst = worst.max((b.trace.xi[k + 1][i] - a.trace.xi[k][i]).abs());
            worst = worst.max((b.trace.xi_dot[k + 1][i] - a.trace.xi_dot[k][i]).abs());
            differ = differ.max((b.trace.xi[k][i] - a.trace.xi[k][i]).abs());
        }
    }
    println!(
        "delay: |x_delayed(t + T_s) - x(t)| <= {worst:.2e}; |x_delayed(t) - x(t)| up to {differ:.2e}"
    );
    assert!(
        worst < 1e-10,
        "delayed trace is not the trace one period later: {worst}"
    );
    assert!(differ > 1e-4, "the delay changed nothing");
}

/// The lateness of the thrust step at `t_step`, read from the vertical speed at the end:
/// `z_dot = a (t - t_step - lateness)`.
fn step_lateness(jitter: f64, seed: u64) -> (f64, RunResult) {
    let m = model();
    let (extra, t_step, dur) = (0.25, 0.3, 0.5);
    let eff = EffectsConfig {
        jitter,
        seed,
        ..Default::default()
    };
    let r = run(
        &m,
        &eff,
        dur,
        &mut Scripted {
            schedule: thrust_step(&m, extra, t_step),
        },
    );
    let a = 4.0 * extra / m.total_mass();
    let v = r.trace.xi_dot.last().expect("a trace")[2];
    (dur - t_step - v / a, r)
}

#[test]
fn jitter_delays_commands_within_its_bound_reproducibly() {
    let jitter = 0.006;
    let (l0, _) = step_lateness(0.0, 1);
    assert!(l0.abs() < 1e-9, "no jitter, yet the step is {l0} s late");
    let lateness: Vec<f64> = (0..24).map(|s| step_lateness(jitter, s).0).collect();
    let (lo, hi) = lateness
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(*x), b.max(*x)));
    println!(
        "jitter {jitter} s: lateness of a step over 24 seeds in [{lo:.5}, {hi:.5}] s, mean \
         {:.5} s (uniform: {:.5})",
        mean(&lateness),
        jitter / 2.0
    );
    assert!(lo >= -1e-9 && hi < jitter, "lateness outside [0, {jitter})");
    assert!(
        hi - lo > 0.5 * jitter,
        "lateness does not spread over the range"
    );
    assert!((mean(&lateness) - jitter / 2.0).abs() < 0.3 * jitter);
    let (again, ra) = step_lateness(jitter, 7);
    let (_, rb) = step_lateness(jitter, 7);
    assert_eq!(again, lateness[7]);
    assert_eq!(ra.trace.xi, rb.trace.xi);
}

// ---------------------------------------------------------------- mismatch

#[test]
fn mismatch_scales_exactly_the_named_fields() {
    let nominal = Params::default();
    let f = Mismatch {
        base_mass: 1.1,
        link_mass: 0.9,
        inertia: 1.25,
        link_length: 0.8,
        arm_offset: 1.3,
    };
    let p = f.apply(&nominal);
    // What should change, changed by exactly its factor...
    let mut expect = nominal.clone();
    expect.base.mass *= 1.1;
    for r in expect.base.inertia.iter_mut() {
        r.iter_mut().for_each(|v| *v *= 1.25);
    }
    for l in [&mut expect.arm.link1, &mut expect.arm.link2] {
        l.mass *= 0.9;
        l.length *= 0.8;
        l.com *= 0.8;
        for r in l.inertia.iter_mut() {
            r.iter_mut().for_each(|v| *v *= 1.25);
        }
    }
    expect.arm.joint_offset.iter_mut().for_each(|v| *v *= 1.3);
    // ... and nothing else (gravity, rotors, joint limits) did.
    assert_eq!(p, expect);
    assert_ne!(p, nominal);
    // One factor at a time touches only its own fields.
    let only = |m: Mismatch| m.apply(&nominal);
    let one = Mismatch::default();
    assert_eq!(only(one.clone()), nominal);
    let q = only(Mismatch {
        base_mass: 1.2,
        ..one.clone()
    });
    assert_eq!(q.base.mass, nominal.base.mass * 1.2);
    assert_eq!(
        Params {
            base: uam_model::params::BaseParams {
                mass: nominal.base.mass,
                ..q.base.clone()
            },
            ..q.clone()
        },
        nominal
    );
    let q = only(Mismatch {
        arm_offset: 2.0,
        ..one
    });
    assert_eq!(
        q.arm.joint_offset,
        [0.0, 0.0, 2.0 * nominal.arm.joint_offset[2]]
    );
    assert_eq!(q.arm.link1, nominal.arm.link1);
    assert_eq!(q.base, nominal.base);
}

#[test]
fn mismatched_plant_needs_its_own_weight_in_thrust() {
    let sc = hold(15.0, "mismatch = { base_mass = 1.2, link_mass = 1.5 }");
    let plant = sc.run.plant().clone();
    let nominal = Model::new(&sc.controllers[1].nominal);
    let (wp, wn) = (
        plant.total_mass() * plant.gravity(),
        nominal.total_mass() * nominal.gravity(),
    );
    assert!((plant.total_mass() - (2.0 * 1.2 + 0.1 * 1.5)).abs() < 1e-12);
    assert!((nominal.total_mass() - 2.1).abs() < 1e-12);
    let r = sc.run_controller(1).expect("the scenario runs"); // NTSTW
    assert!(r.result.status.is_completed());
    let tr = &r.result.trace;
    let thrust = tail_mean(tr, 3.0, |k| tr.actuators[k][..4].iter().sum());
    println!("NTSTW steady thrust {thrust:.4} N: plant weight {wp:.4} N, nominal weight {wn:.4} N");
    assert!(
        (thrust - wp).abs() < 0.002 * wp,
        "thrust {thrust} vs plant weight {wp}"
    );
}
