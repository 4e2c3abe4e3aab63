//! Closed-loop check of the controllers without `uam-sim`: the plant of `uam-model`
//! integrated by a classical RK4 at 1 ms, the controller at 10 ms (zero-order hold), tracking
//! [P]'s reference of `scenarios.md` for 60 s with a perfect model (or with the 25 g payload
//! at 50 s when `payload` is given).
//!
//! `cargo run --release -p uam-control --example hover [-- <law> <actuation> <gains> [payload]]`
//! With no arguments it runs NTSTW, ANTSTW, PD and TSM in both modes with the swapped gains,
//! and NTSTW with the printed gains.

use uam_control::{
    build_controller, ActuationMode, Command, Controller, ControllerConfig, GainReading, LawKind,
    ReferenceSample,
};
use uam_model::{generalized_forces, idx, Mixer, Model, Params, Vector8};

/// [P]'s reference (`scenarios.md`): phase 1 before 40 s, phase 2 after.
fn reference(t: f64) -> ReferenceSample {
    let mut r = ReferenceSample::constant(Vector8::zeros());
    if t < 40.0 {
        let (s, c) = (0.5 * t).sin_cos();
        r.xi[0] = 0.5 * c;
        r.xi_dot[0] = -0.25 * s;
        r.xi_ddot[0] = -0.125 * c;
        r.xi[1] = 0.5 * s;
        r.xi_dot[1] = 0.25 * c;
        r.xi_ddot[1] = -0.125 * s;
        let (a, b) = ((-0.5 * t).exp(), (-2.0 * t).exp());
        r.xi[2] = 4.0 - 16.0 / 3.0 * a + 4.0 / 3.0 * b;
        r.xi_dot[2] = 8.0 / 3.0 * a - 8.0 / 3.0 * b;
        r.xi_ddot[2] = -4.0 / 3.0 * a + 16.0 / 3.0 * b;
    } else {
        r.xi[0] = 0.2;
        r.xi[1] = 0.4576;
        r.xi[2] = 4.0;
        let tau = t - 40.0;
        let (a, b) = ((-tau).exp(), (-4.0 * tau).exp());
        for j in [idx::ETA1, idx::ETA2] {
            r.xi[j] = 1.05 - 7.0 / 5.0 * a + 7.0 / 20.0 * b;
            r.xi_dot[j] = 7.0 / 5.0 * a - 7.0 / 5.0 * b;
            r.xi_ddot[j] = -7.0 / 5.0 * a + 28.0 / 5.0 * b;
        }
    }
    r
}

type State = nalgebra::SVector<f64, 16>;

fn derivative(model: &Model, mixer: &Mixer, x: &State, cmd: &Command) -> State {
    let xi: Vector8 = x.fixed_rows::<8>(0).into_owned();
    let xi_dot: Vector8 = x.fixed_rows::<8>(8).into_owned();
    let u = match cmd {
        Command::Actuators(f) => generalized_forces(mixer, &xi, f),
        Command::Generalized(u) => *u,
    };
    let acc = model
        .forward_dynamics(&xi, &xi_dot, &u)
        .unwrap_or(Vector8::from_element(f64::NAN));
    let mut d = State::zeros();
    d.fixed_rows_mut::<8>(0).copy_from(&xi_dot);
    d.fixed_rows_mut::<8>(8).copy_from(&acc);
    d
}

struct Summary {
    max_pos_after_10: f64,
    max_pos_10_40: f64,
    max_pos_45_60: f64,
    t_max: f64,
    max_abs_after_10: Vector8,
    rms_pos: f64,
    sat_time: f64,
    final_beta: Vector8,
    diverged_at: Option<f64>,
}

fn run(controller: &mut dyn Controller, payload: bool) -> Summary {
    let params = Params::default();
    let free = Model::new(&params);
    let loaded = free.with_payload(0.025);
    let mixer = Mixer::new(&params);
    let (ts, h, n_sub) = (0.01, 0.001, 10);
    let mut x = State::zeros();
    let mut s = Summary {
        max_pos_after_10: 0.0,
        max_pos_10_40: 0.0,
        max_pos_45_60: 0.0,
        t_max: 0.0,
        max_abs_after_10: Vector8::zeros(),
        rms_pos: 0.0,
        sat_time: 0.0,
        final_beta: Vector8::zeros(),
        diverged_at: None,
    };
    let steps = 6000;
    let mut sum_sq = 0.0;
    for k in 0..steps {
        let t = k as f64 * ts;
        let xi: Vector8 = x.fixed_rows::<8>(0).into_owned();
        let xi_dot: Vector8 = x.fixed_rows::<8>(8).into_owned();
        let r = reference(t);
        let out = controller.update(t, &xi, &xi_dot, &r);
        let e = xi - r.xi;
        let pos = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
        sum_sq += pos * pos;
        if t >= 10.0 {
            if pos > s.max_pos_after_10 {
                s.max_pos_after_10 = pos;
                s.t_max = t;
            }
            if t < 40.0 {
                s.max_pos_10_40 = s.max_pos_10_40.max(pos);
            }
            if t >= 45.0 {
                s.max_pos_45_60 = s.max_pos_45_60.max(pos);
            }
            for i in 0..8 {
                // roll/pitch: against the filtered reference actually tracked
                let ei = if i == idx::PHI || i == idx::THETA {
                    out.error[i]
                } else {
                    e[i]
                };
                s.max_abs_after_10[i] = s.max_abs_after_10[i].max(ei.abs());
            }
        }
        if out.saturated {
            s.sat_time += ts;
        }
        s.final_beta = out.beta;
        let model = if payload && t >= 50.0 { &loaded } else { &free };
        for _ in 0..n_sub {
            let k1 = derivative(model, &mixer, &x, &out.command);
            let k2 = derivative(model, &mixer, &(x + k1 * (0.5 * h)), &out.command);
            let k3 = derivative(model, &mixer, &(x + k2 * (0.5 * h)), &out.command);
            let k4 = derivative(model, &mixer, &(x + k3 * h), &out.command);
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        if !x.iter().all(|v| v.is_finite()) || x.fixed_rows::<3>(0).norm() > 100.0 {
            s.diverged_at = Some(t);
            break;
        }
    }
    s.rms_pos = (sum_sq / steps as f64).sqrt();
    s
}

fn parse_law(s: &str) -> LawKind {
    match s {
        "ntstw" => LawKind::Ntstw,
        "antstw" => LawKind::Antstw,
        "pd" => LawKind::Pd,
        "tsm" => LawKind::Tsm,
        _ => panic!("law: ntstw | antstw | pd | tsm"),
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut cases = Vec::new();
    if args.len() >= 3 {
        let mode = match args[1].as_str() {
            "rotors" => ActuationMode::Rotors,
            "generalized" => ActuationMode::Generalized,
            _ => panic!("actuation: rotors | generalized"),
        };
        let gains = match args[2].as_str() {
            "swapped" => GainReading::Swapped,
            "printed" => GainReading::Printed,
            _ => panic!("gains: swapped | printed"),
        };
        cases.push((parse_law(&args[0]), mode, gains));
    } else {
        for mode in [ActuationMode::Rotors, ActuationMode::Generalized] {
            for law in [LawKind::Ntstw, LawKind::Antstw, LawKind::Pd, LawKind::Tsm] {
                cases.push((law, mode, GainReading::Swapped));
            }
            cases.push((LawKind::Ntstw, mode, GainReading::Printed));
        }
    }
    let payload = args.iter().any(|a| a == "payload");
    let params = Params::default();
    println!(
        "{:<7} {:<12} {:<8} {:>10} {:>10} {:>8}  max |e_i| from 10 s on (x y z phi* theta* psi eta1 eta2; * filtered ref)",
        "law", "actuation", "gains", "max|p|>10s", "rms |p|", "sat (s)"
    );
    for (law, mode, gains) in cases {
        let mut cfg = ControllerConfig::new(law.as_str(), law);
        cfg.actuation = mode;
        cfg.gains = gains;
        let mut c = build_controller(&cfg, &params, 0.01);
        let s = run(c.as_mut(), payload);
        let per: Vec<String> = s
            .max_abs_after_10
            .iter()
            .map(|v| format!("{v:.2e}"))
            .collect();
        println!(
            "{:<7} {:<12} {:<8} {:>10.3e} {:>10.3e} {:>8.2}  {}{}",
            law.as_str(),
            mode.as_str(),
            gains.as_str(),
            s.max_pos_after_10,
            s.rms_pos,
            s.sat_time,
            per.join(" "),
            match s.diverged_at {
                Some(t) => format!("  DIVERGED at {t:.2} s"),
                None => String::new(),
            }
        );
        println!(
            "        |p| max over [10,40): {:.3e}, [45,60]: {:.3e}; overall max at t = {:.2} s",
            s.max_pos_10_40, s.max_pos_45_60, s.t_max
        );
        if law == LawKind::Antstw {
            println!("        final beta: {:?}", s.final_beta.as_slice());
        }
    }
}
