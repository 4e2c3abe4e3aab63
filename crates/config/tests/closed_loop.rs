//! Closed-loop tests built on the simulation loop (`uam_sim::run::simulate` through
//! [`Scenario`]):
//!
//! - with the `swapped` reading of \[P\]'s gains and a perfect model (nominal = plant, no
//!   payload, no effects) \[P\]'s trajectory is tracked: from 10 s on, the position error norm
//!   stays below 5 cm in the `rotors` mode, and every channel's error below 1e-2 (m or rad)
//!   in the `generalized` mode, for NTSTW and ANTSTW (except during [`TRANSITION`], the 2 s
//!   after the reference's velocity jump at 40 s, where x reaches 2.3 cm: bound 3 cm there);
//! - the payload is unknown to the controllers and changes the plant from its time on, not
//!   before: traces with and without it are bit-identical up to the attachment and differ
//!   after it; `trace.payload` is 0 before `t_p` and `m_p` from it on; a controller built
//!   afresh from the nominal parameters and fed the recorded states and references
//!   reproduces every recorded output bit for bit, with and without the payload in the
//!   plant (so the controller in the loop saw nothing but its inputs), while one built from a
//!   nominal model heavier by 25 g does not (so the replay can tell);
//! - the same scenario run twice (with every seeded effect on) gives identical traces, and
//!   running controllers in parallel gives the same traces as running them one by one;
//! - a 60 s trace holds at most 10 MB.
//!
//! Errors are recomputed here from the plant's `xi` and \[P\]'s reference, not taken from the
//! controller's own `error` column (in the `rotors` mode that one is against the filtered
//! tilt set-points).

use std::path::Path;
use uam_config::ScenarioFile;
use uam_control::{build_controller, Controller, ReferenceSample};
use uam_model::Vector8;
use uam_sim::reference::{Paper, Trajectory};
use uam_sim::scenario::{ControllerRun, Scenario};
use uam_sim::trace::Trace;

/// A scenario from TOML text (anchored at a made-up path: no file is read).
fn scenario(text: &str) -> Scenario {
    match ScenarioFile::from_text(Path::new("closed_loop_test.toml"), text) {
        Ok(s) => s,
        Err(es) => {
            let msgs: Vec<String> = es.iter().map(|e| e.to_string()).collect();
            panic!("test scenario does not load:\n{}", msgs.join(""))
        }
    }
}

/// NTSTW and ANTSTW at \[P\]'s swapped gains in the given actuation mode, on a perfect model,
/// \[P\]'s trajectory for 60 s.
fn perfect_model(actuation: &str) -> Scenario {
    scenario(&format!(
        r#"
name = "perfect-{actuation}"
duration = 60.0
[timing]
control_period = 0.01
integrator = {{ kind = "rk4", step = 0.001 }}
[reference]
kind = "paper"
[[controllers]]
name = "NTSTW"
law = "ntstw"
gains = "swapped"
actuation = "{actuation}"
[[controllers]]
name = "ANTSTW"
law = "antstw"
gains = "swapped"
actuation = "{actuation}"
"#
    ))
}

/// \[P\]'s trajectory for `duration` s, NTSTW and ANTSTW (swapped, rotors), with an optional
/// payload `(time, mass)`.
fn paper_with_payload(duration: f64, payload: Option<(f64, f64)>) -> Scenario {
    let events = match payload {
        Some((t, m)) => format!("[[events]]\nkind = \"payload\"\ntime = {t:?}\nmass = {m:?}\n"),
        None => String::new(),
    };
    scenario(&format!(
        r#"
name = "payload-test"
duration = {duration:?}
[reference]
kind = "paper"
{events}
[metrics]
windows = []
[[controllers]]
name = "NTSTW"
law = "ntstw"
gains = "swapped"
[[controllers]]
name = "ANTSTW"
law = "antstw"
gains = "swapped"
"#
    ))
}

/// Plant error `xi - xi_d` of row `k` against \[P\]'s reference (not the controller's view).
fn plant_error(tr: &Trace, k: usize) -> [f64; 8] {
    let r = Paper.sample(tr.t[k]);
    std::array::from_fn(|i| tr.xi[k][i] - r.xi[i])
}

fn completed(run: &ControllerRun) {
    assert!(
        run.result.status.is_completed(),
        "{}: {}",
        run.name,
        run.result.status
    );
    assert_eq!(
        run.result.trace.len(),
        6001,
        "{}: rows of a 60 s run",
        run.name
    );
}

const SETTLE: f64 = 10.0;
const CHANNELS: [&str; 8] = ["x", "y", "z", "phi", "theta", "psi", "eta1", "eta2"];

#[test]
fn rotors_mode_tracks_paper_trajectory_within_5_cm_after_10_s() {
    let sc = perfect_model("rotors");
    for run in sc.run_all().expect("the scenario runs") {
        completed(&run);
        let tr = &run.result.trace;
        let (mut worst, mut at) = (0.0_f64, 0.0);
        for k in 0..tr.len() {
            if tr.t[k] < SETTLE - 1e-9 {
                continue;
            }
            let e = plant_error(tr, k);
            let n = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
            if n > worst {
                (worst, at) = (n, tr.t[k]);
            }
        }
        println!(
            "rotors, {}: max |e_p| after {SETTLE} s = {worst:.4e} m at t = {at} s",
            run.name
        );
        assert!(
            worst < 0.05,
            "rotors, {}: position error {worst} m at t = {at} s (bound 0.05 m from {SETTLE} s on)",
            run.name
        );
    }
}

/// \[P\]'s x and y references jump in velocity at 40 s (by 0.23 and 0.10 m/s, `scenarios.md`):
/// no law tracks a velocity step without a position transient. With \[P\]'s gains the x error
/// peaks at 2.3 cm in the `generalized` mode (2.3 cm is what NTSTW's deceleration of about
/// 1.3 m/s^2 at that velocity error gives) and is back below 1e-2 m by 41.1 s. The 1e-2 bound
/// is therefore checked on `[10, 40)` and `[42, 60]`, and this window has a bound of its own.
const TRANSITION: (f64, f64) = (40.0, 42.0);
/// Bound on every channel's error inside [`TRANSITION`] in the `generalized` mode (m, rad).
const TRANSITION_BOUND: f64 = 3e-2;

#[test]
fn generalized_mode_tracks_every_channel_within_1e_2_after_10_s() {
    let sc = perfect_model("generalized");
    for run in sc.run_all().expect("the scenario runs") {
        completed(&run);
        let tr = &run.result.trace;
        // Worst |e_i| and its time, outside and inside the transition window.
        let mut worst = [[(0.0_f64, 0.0_f64); 8]; 2];
        for k in 0..tr.len() {
            let t = tr.t[k];
            if t < SETTLE - 1e-9 {
                continue;
            }
            let w = usize::from(t >= TRANSITION.0 - 1e-9 && t < TRANSITION.1 - 1e-9);
            let e = plant_error(tr, k);
            for i in 0..8 {
                if e[i].abs() > worst[w][i].0 {
                    worst[w][i] = (e[i].abs(), t);
                }
            }
        }
        let mut bad = Vec::new();
        for (w, bound, label) in [
            (0, 1e-2, format!("[{SETTLE}, 60] s outside {TRANSITION:?}")),
            (1, TRANSITION_BOUND, format!("{TRANSITION:?} s")),
        ] {
            let report: Vec<String> = (0..8)
                .map(|i| {
                    format!(
                        "{} {:.3e} (t = {:.2})",
                        CHANNELS[i], worst[w][i].0, worst[w][i].1
                    )
                })
                .collect();
            println!(
                "generalized, {}, {label}: max |e_i|: {}",
                run.name,
                report.join(", ")
            );
            for i in 0..8 {
                if worst[w][i].0.is_nan() || worst[w][i].0 >= bound {
                    bad.push(format!("{label}: {} beyond {bound}", report[i]));
                }
            }
        }
        assert!(bad.is_empty(), "generalized, {}: {bad:#?}", run.name);
    }
}

/// Whether row `k` of `a` and row `j` of `b` hold the same bits in every column but
/// `payload`; the name of the first column that differs otherwise.
fn row_diff(a: &Trace, k: usize, b: &Trace, j: usize) -> Option<&'static str> {
    fn same<const N: usize>(x: &[f64; N], y: &[f64; N]) -> bool {
        x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits())
    }
    let cols: [(&'static str, bool); 11] = [
        ("t", a.t[k].to_bits() == b.t[j].to_bits()),
        ("xi", same(&a.xi[k], &b.xi[j])),
        ("xi_dot", same(&a.xi_dot[k], &b.xi_dot[j])),
        ("reference", same(&a.reference[k], &b.reference[j])),
        ("error", same(&a.error[k], &b.error[j])),
        ("sliding", same(&a.sliding[k], &b.sliding[j])),
        ("actuators", same(&a.actuators[k], &b.actuators[j])),
        (
            "generalized_force",
            same(&a.generalized_force[k], &b.generalized_force[j]),
        ),
        ("beta", same(&a.beta[k], &b.beta[j])),
        ("alpha", same(&a.alpha[k], &b.alpha[j])),
        ("saturated", a.saturated[k] == b.saturated[j]),
    ];
    cols.iter().find(|(_, ok)| !ok).map(|(n, _)| *n)
}

/// Asserts two traces are identical bit for bit, payload column included.
fn assert_identical(a: &Trace, b: &Trace, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for k in 0..a.len() {
        if let Some(col) = row_diff(a, k, b, k) {
            panic!("{what}: row {k} (t = {}) differs in `{col}`", a.t[k]);
        }
        assert_eq!(
            a.payload[k].to_bits(),
            b.payload[k].to_bits(),
            "{what}: row {k} payload"
        );
    }
}

/// Payload at `tp` (on the control grid, or between control instants and integrator steps):
/// identical before, different after, and the payload column switches at `tp`.
fn check_payload_changes_plant_from_its_time(tp: f64) {
    let m = 0.025;
    let duration = 8.0;
    let without = paper_with_payload(duration, None)
        .run_all()
        .expect("the scenario runs");
    let with = paper_with_payload(duration, Some((tp, m)))
        .run_all()
        .expect("the scenario runs");
    for (a, b) in without.iter().zip(&with) {
        let (ta, tb) = (&a.result.trace, &b.result.trace);
        assert!(a.result.status.is_completed() && b.result.status.is_completed());
        assert_eq!(ta.len(), tb.len());
        let mut first_diff = None;
        for k in 0..ta.len() {
            let t = ta.t[k];
            // (c) the payload column.
            let expect = if t >= tp { m } else { 0.0 };
            assert_eq!(tb.payload[k], expect, "{}: payload at t = {t}", b.name);
            assert_eq!(ta.payload[k], 0.0, "{}: no payload at t = {t}", a.name);
            // (a) up to the attachment: bit-identical (the state at a control instant
            // t <= tp was integrated entirely before tp).
            let diff = row_diff(ta, k, tb, k);
            if t <= tp {
                assert!(
                    diff.is_none(),
                    "{}: payload at {tp} s changes `{}` at t = {t} s, before it is attached",
                    a.name,
                    diff.unwrap_or_default()
                );
            } else if first_diff.is_none() && diff.is_some() {
                first_diff = Some((t, diff.unwrap_or_default()));
            }
        }
        // ... and from the first control instant after it, the plant's state differs.
        let k1 = ta.t.partition_point(|t| *t <= tp);
        assert!(
            ta.xi[k1] != tb.xi[k1] || ta.xi_dot[k1] != tb.xi_dot[k1],
            "{}: the payload at {tp} s does not change the state at t = {} s",
            a.name,
            ta.t[k1]
        );
        let (t1, col) = first_diff.expect("traces differ after the payload");
        println!(
            "{} (payload at {tp} s): first difference at t = {t1} s in `{col}`",
            a.name
        );
        // And the difference is more than rounding: the payload pulls the arm down.
        let last = ta.len() - 1;
        let d_eta2 = (ta.xi[last][7] - tb.xi[last][7]).abs();
        assert!(
            d_eta2 > 1e-4,
            "{}: eta2 at the end differs by only {d_eta2} rad with and without the payload",
            a.name
        );
    }
}

#[test]
fn payload_changes_plant_from_its_time_on_grid() {
    check_payload_changes_plant_from_its_time(5.0);
}

#[test]
fn payload_changes_plant_from_its_time_between_steps() {
    // Neither a control instant (10 ms) nor an integrator step (1 ms): the step is split.
    check_payload_changes_plant_from_its_time(5.0037);
}

/// Steps a fresh controller of `sc`'s controller `i` (built from `nominal`) on the states and
/// references `run` recorded; returns the first row whose output differs from the record,
/// with the field's name.
fn replay_outputs(
    sc: &Scenario,
    i: usize,
    nominal: &uam_model::Params,
    run: &ControllerRun,
) -> Option<(usize, &'static str)> {
    let cfg = &sc.controllers[i].config;
    let mut c: Box<dyn Controller> =
        build_controller(cfg, nominal, sc.control_period()).expect("valid controller settings");
    let reference = sc.run.trajectory();
    let tr = &run.result.trace;
    for k in 0..tr.len() {
        let xi = Vector8::from(tr.xi[k]);
        let xi_dot = Vector8::from(tr.xi_dot[k]);
        let r: ReferenceSample = reference.sample(tr.t[k]);
        let out = c.update(tr.t[k], &xi, &xi_dot, &r);
        let v8 = |v: &Vector8| -> [u64; 8] { std::array::from_fn(|i| v[i].to_bits()) };
        let a8 = |a: &[f64; 8]| -> [u64; 8] { std::array::from_fn(|i| a[i].to_bits()) };
        let fields: [(&'static str, bool); 8] = [
            (
                "actuators",
                (0..6).all(|j| out.actuators[j].to_bits() == tr.actuators[k][j].to_bits()),
            ),
            (
                "generalized_force",
                v8(&out.generalized_force) == a8(&tr.generalized_force[k]),
            ),
            ("sliding", v8(&out.sliding) == a8(&tr.sliding[k])),
            ("error", v8(&out.error) == a8(&tr.error[k])),
            ("reference", v8(&out.reference) == a8(&tr.reference[k])),
            ("beta", v8(&out.beta) == a8(&tr.beta[k])),
            ("alpha", v8(&out.alpha) == a8(&tr.alpha[k])),
            ("saturated", out.saturated == tr.saturated[k]),
        ];
        if let Some((name, _)) = fields.iter().find(|(_, ok)| !ok) {
            return Some((k, name));
        }
    }
    None
}

#[test]
fn controllers_never_see_the_payload() {
    let tp = 2.0;
    let duration = 6.0;
    for payload in [None, Some((tp, 0.025))] {
        let sc = paper_with_payload(duration, payload);
        let runs = sc.run_all().expect("the scenario runs");
        for (i, run) in runs.iter().enumerate() {
            assert!(run.result.status.is_completed());
            // A controller built afresh from the nominal parameters, stepped on the recorded
            // states and references, gives the recorded outputs bit for bit: before and
            // after the payload, so nothing in the loop told the controller about it.
            let nominal = &sc.controllers[i].nominal;
            assert_eq!(
                nominal,
                sc.run.plant().params(),
                "nominal = plant's parameters (the payload is not a parameter)"
            );
            if let Some((k, field)) = replay_outputs(&sc, i, nominal, run) {
                panic!(
                    "{} (payload {payload:?}): replayed `{field}` differs at t = {} s",
                    run.name, run.result.trace.t[k]
                );
            }
            // The replay can tell: a nominal model whose second link is heavier by the
            // payload's 25 g does not reproduce the outputs.
            let mut heavier = nominal.clone();
            heavier.arm.link2.mass += 0.025;
            let diff = replay_outputs(&sc, i, &heavier, run);
            assert!(
                diff.is_some(),
                "{}: a controller with a 25 g heavier nominal link reproduces the trace",
                run.name
            );
        }
    }
}

#[test]
fn same_scenario_twice_gives_identical_traces() {
    // Every seeded effect on, and a payload, so that the generator's use is covered too.
    let sc = scenario(
        r#"
name = "determinism"
duration = 10.0
[reference]
kind = "paper"
[[events]]
kind = "payload"
time = 6.0
mass = 0.025
[effects]
seed = 7
rotor_lag = 0.02
jitter = 0.002
wind = [{ kind = "gust", sigma = [0.2, 0.2, 0.1], correlation_time = 0.5 }]
noise = { xi_std = [1e-3, 1e-3, 1e-3, 1e-4, 1e-4, 1e-4, 1e-4, 1e-4] }
[metrics]
windows = []
[[controllers]]
name = "NTSTW"
law = "ntstw"
[[controllers]]
name = "ANTSTW"
law = "antstw"
"#,
    );
    let first = sc.run_all().expect("the scenario runs");
    let second = sc.run_all().expect("the scenario runs");
    for i in 0..first.len() {
        let one_by_one = sc.run_controller(i).expect("the scenario runs");
        let what = &first[i].name;
        assert!(first[i].result.status.is_completed(), "{what}");
        assert_identical(
            &first[i].result.trace,
            &second[i].result.trace,
            &format!("{what}: run twice"),
        );
        assert_identical(
            &first[i].result.trace,
            &one_by_one.result.trace,
            &format!("{what}: parallel vs alone"),
        );
        assert_eq!(first[i].result.steps, second[i].result.steps);
        assert_eq!(first[i].metrics, second[i].metrics, "{what}: metrics");
    }
    // The seed matters (so the effects were really drawn from it).
    let mut other = sc.clone();
    let mut effects = other.run.effects_config().clone();
    effects.seed = 8;
    other.run = other.run.clone().effects(effects);
    let third = other.run_controller(0).expect("the scenario runs");
    assert!(
        third.result.trace.xi != first[0].result.trace.xi,
        "another seed gives the same trace"
    );
}

#[test]
fn trace_of_60_s_holds_at_most_10_mb() {
    let sc = paper_with_payload(60.0, Some((50.0, 0.025)));
    let run = sc.run_controller(1).expect("the scenario runs");
    completed(&run);
    let tr = &run.result.trace;
    let f = std::mem::size_of::<f64>();
    let a8 = std::mem::size_of::<[f64; 8]>();
    let a6 = std::mem::size_of::<[f64; 6]>();
    // Every column's reserved bytes, counted from its own capacity.
    let counted = tr.t.capacity() * f
        + [
            &tr.xi,
            &tr.xi_dot,
            &tr.reference,
            &tr.error,
            &tr.sliding,
            &tr.generalized_force,
            &tr.beta,
            &tr.alpha,
        ]
        .iter()
        .map(|c| c.capacity() * a8)
        .sum::<usize>()
        + tr.actuators.capacity() * a6
        + tr.saturated.capacity() * std::mem::size_of::<bool>()
        + tr.payload.capacity() * f;
    let reported = tr.heap_bytes();
    println!(
        "60 s trace: {} rows, {counted} bytes counted per column, heap_bytes() = {reported}",
        tr.len()
    );
    assert!(counted <= 10_000_000, "{counted} bytes");
    assert!(reported <= 10_000_000, "heap_bytes() = {reported}");
    assert!(
        reported >= counted,
        "heap_bytes() = {reported} under-reports the {counted} bytes of the columns"
    );
}
