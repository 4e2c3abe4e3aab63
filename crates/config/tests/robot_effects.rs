//! `[effects]` of robot scenario files, through the file and the robot loop:
//!
//! - the noise by channel name: over many control instants, what the controllers see minus
//!   the true state has the file's mean (the bias) and standard deviation per channel, and
//!   the channels the file does not name are seen exactly;
//! - \[P\]'s robot as a robot file (`robots/paper.toml`) with gusts, a sinusoid, an impulse,
//!   noise, rotor lag, delay and jitter flies as \[P\]'s scenario file with the same effects
//!   (the same controller on both loops): the strongest check of the wind's force on the
//!   base, the lag and the draws' order;
//! - a run is reproduced by its seed, and another seed gives another flight.

// Tests are exempt from the 80-line rule.
#![allow(clippy::too_many_lines)]

use uam_config::{RobotScenarioFile, ScenarioFile};
use uam_control::{
    build_controller, build_robot_controller, ActuationMode, ControllerConfig, LawKind,
};
use uam_model::Params;
use uam_sim::RobotScenario;

#[path = "../../sim/tests/common/wrapped.rs"]
mod wrapped;
use wrapped::Wrapped;

fn robot_file(name: &str) -> String {
    uam_test_support::repo::path(format!("robots/{name}"))
        .display()
        .to_string()
}

fn load(text: &str) -> RobotScenario {
    let path = uam_test_support::repo::path("scenarios/test.toml");
    RobotScenarioFile::from_text(&path, text).unwrap_or_else(|es| {
        let m: Vec<String> = es.iter().map(|e| e.to_string()).collect();
        panic!("{}", m.join(""))
    })
}

#[test]
fn noise_by_channel_name_has_the_file_s_mean_and_standard_deviation() {
    let text = format!(
        r#"name = "noise"
robot = "{}"
duration = 40.0
[initial]
xi = {{ z = 1.5 }}
[reference]
base = {{ kind = "setpoint", position = [0.0, 0.0, 1.5] }}
[effects]
seed = 5
[effects.noise]
xi_std = {{ x = 0.01, psi = 0.002, shoulder_pitch = 0.004 }}
xi_dot_std = {{ z = 0.03, elbow_pitch = 0.02 }}
xi_bias = {{ x = 0.005, turret_yaw = -0.01 }}
[[controllers]]
name = "PD"
law = "pd"
actuation = "generalized"
"#,
        robot_file("quad-arm3.toml")
    );
    let sc = load(&text);
    let channels = uam_control::channel_names(sc.run.plant());
    let at = |name: &str| channels.iter().position(|c| c == name).expect("channel");
    let mut c = build_robot_controller(&sc.controllers[0].config, &sc.controllers[0].nominal, 0.01)
        .expect("valid");
    let mut sim = sc.run.start().expect("valid");
    let d = channels.len();
    let (mut dx, mut dv): (Vec<Vec<f64>>, Vec<Vec<f64>>) = (vec![vec![]; d], vec![vec![]; d]);
    loop {
        let o = *sim.observation();
        let s = sim.state();
        for i in 0..d {
            dx[i].push(o.xi[i] - s[i]);
            dv[i].push(o.xi_dot[i] - s[d + i]);
        }
        if !sim.step(c.as_mut()) {
            break;
        }
    }
    assert!(sim.status().is_completed(), "{:?}", sim.status());
    let n = dx[0].len();
    assert_eq!(n, 4001);
    let stats = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64;
        (m, var.sqrt())
    };
    let mut expect_x = vec![(0.0, 0.0); d];
    expect_x[at("x")] = (0.005, 0.01);
    expect_x[at("psi")] = (0.0, 0.002);
    expect_x[at("shoulder_pitch")] = (0.0, 0.004);
    expect_x[at("turret_yaw")] = (-0.01, 0.0);
    let mut expect_v = vec![(0.0, 0.0); d];
    expect_v[at("z")] = (0.0, 0.03);
    expect_v[at("elbow_pitch")] = (0.0, 0.02);
    for (what, diffs, expect) in [("xi", &dx, &expect_x), ("xi_dot", &dv, &expect_v)] {
        for i in 0..d {
            let (m, s) = stats(&diffs[i]);
            let (bias, std) = expect[i];
            let ch = &channels[i];
            if std == 0.0 {
                // Not named: seen exactly (plus its bias); the rounding of `x + b - x` only.
                assert!(
                    diffs[i].iter().all(|e| (e - bias).abs() < 1e-12),
                    "{what} {ch}"
                );
                continue;
            }
            // Mean within 5 standard errors, deviation within 5 of its standard errors.
            let se = std / (n as f64).sqrt();
            assert!(
                (m - bias).abs() < 5.0 * se,
                "{what} {ch}: mean {m} vs {bias}"
            );
            let se_s = std / (2.0 * n as f64).sqrt();
            assert!(
                (s - std).abs() < 5.0 * se_s,
                "{what} {ch}: std {s} vs {std}"
            );
        }
    }
}

/// The effects of both files: \[P\]'s arrays (`paper = true`) or the robot's tables by name.
fn effects_text(paper: bool) -> String {
    let noise = if paper {
        "xi_std = [0.004, 0.005, 0.003, 0.0017, 0.0018, 0.0019, 0.002, 0.0]\n\
         xi_dot_std = [0.02, 0.0, 0.019, 0.0, 0.0, 0.0089, 0.0, 0.011]\n\
         xi_bias = [0.001, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -0.001]\n"
    } else {
        "xi_std = { x = 0.004, y = 0.005, z = 0.003, phi = 0.0017, theta = 0.0018, psi = 0.0019, \
         eta1 = 0.002 }\n\
         xi_dot_std = { x = 0.02, z = 0.019, psi = 0.0089, eta2 = 0.011 }\n\
         xi_bias = { x = 0.001, eta2 = -0.001 }\n"
    };
    format!(
        r#"[effects]
seed = 23
rotor_lag = 0.025
delay = true
jitter = 0.003
wind = [
  {{ kind = "gust", sigma = [0.3, 0.4, 0.15], correlation_time = 0.8 }},
  {{ kind = "sinusoid", amplitude = [0.1, -0.2, 0.05], frequency = 0.4, phase = 0.3 }},
  {{ kind = "impulse", time = 6.123, impulse = [0.3, 0.2, -0.1], duration = 0.05 }},
]
[effects.noise]
{noise}"#
    )
}

#[test]
fn paper_toml_with_effects_flies_as_paper_s_scenario_with_the_same_effects() {
    let common = |robot: bool| {
        format!(
            r#"name = "cross"
{}duration = 12.0
[timing]
control_period = 0.01
integrator = {{ kind = "rk4", step = 0.001 }}
[initial]
xi = {}
[reference]
{}
[[events]]
kind = "payload"
time = 9.0
mass = 0.02
[[controllers]]
name = "NTSTW"
law = "ntstw"
{}
"#,
            if robot {
                format!("robot = \"{}\"\n", robot_file("paper.toml"))
            } else {
                String::new()
            },
            if robot {
                "{ z = 1.0 }"
            } else {
                "[0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]"
            },
            if robot {
                "base = { kind = \"setpoint\", position = [0.2, -0.1, 1.2] }"
            } else {
                "kind = \"setpoint\"\nposition = [0.2, -0.1, 1.2]"
            },
            effects_text(!robot)
        )
    };
    let path = uam_test_support::repo::path("scenarios/test.toml");
    let paper = ScenarioFile::from_text(&path, &common(false)).unwrap_or_else(|es| {
        let m: Vec<String> = es.iter().map(|e| e.to_string()).collect();
        panic!("{}", m.join(""))
    });
    let robot = load(&common(true));
    let controller = || {
        let mut c = ControllerConfig::new("NTSTW", LawKind::Ntstw);
        c.actuation = ActuationMode::Rotors;
        build_controller(&c, &Params::default(), 0.01).expect("valid")
    };
    let a = paper.run.simulate(controller().as_mut()).expect("valid");
    let b = robot
        .run
        .simulate(&mut Wrapped(controller()))
        .expect("valid");
    assert!(a.status.is_completed() && b.status.is_completed());
    assert_eq!(a.trace.len(), b.trace.len());
    let mut worst = 0.0_f64;
    for k in 0..a.trace.len() {
        for i in 0..8 {
            worst = worst.max((a.trace.xi[k][i] - b.trace.row(&b.trace.xi, k)[i]).abs());
            worst = worst.max((a.trace.error[k][i] - b.trace.row(&b.trace.error, k)[i]).abs());
        }
    }
    // The general model of the robot file against [P]'s closed form: rounding, grown over
    // the flight.
    assert!(worst < 1e-8, "the loops differ by {worst:e}");
    assert_eq!(a.steps, b.steps);
}

#[test]
fn a_seed_reproduces_a_run_and_another_seed_gives_another() {
    let text = |seed: u64| {
        format!(
            r#"name = "seed"
robot = "{}"
duration = 5.0
[initial]
xi = {{ z = 1.5 }}
[reference]
base = {{ kind = "setpoint", position = [0.0, 0.0, 1.5] }}
[effects]
seed = {seed}
rotor_lag = 0.02
jitter = 0.002
wind = [{{ kind = "gust", sigma = [0.3, 0.3, 0.1], correlation_time = 1.0 }}]
noise = {{ xi_std = 0.001, xi_dot_std = 0.01 }}
[[controllers]]
name = "PD"
law = "pd"
actuation = "rotors"
"#,
            robot_file("hextilt-arm5.toml")
        )
    };
    let run = |seed: u64| {
        let sc = load(&text(seed));
        let c = &sc.controllers[0];
        let mut ctl = build_robot_controller(&c.config, &c.nominal, 0.01).expect("valid");
        let r = sc.run.simulate(ctl.as_mut()).expect("valid");
        assert!(r.status.is_completed());
        r.trace.xi
    };
    let (a, b, c) = (run(9), run(9), run(10));
    assert_eq!(a, b, "the same seed, the same flight, bit for bit");
    let diff = a
        .iter()
        .zip(&c)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(diff > 1e-5, "another seed: another flight ({diff:e})");
}
