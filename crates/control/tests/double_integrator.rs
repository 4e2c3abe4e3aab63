//! One channel of NTSTW on an exact double integrator under zero-order hold.
//!
//! The plant is `x_ddot = u`, `u` held over `T_s = 10 ms` and integrated exactly
//! (`x += v T + u T^2 / 2`, `v += u T`). It is the x channel of the `generalized` mode with a
//! perfect model (`U = B v` with `B_xx = m` gives `x_ddot = v`), without the coupling. The law
//! tracks \[P\]'s `x_d = 0.5 cos(0.5 t)` from `x = 0` with the x-channel gains of \[P\]:
//! `w = 2`, `rho = 11/9`.

use uam_control::{Adaptation, GainReading, GainSet, Law, Ntstw};

const TS: f64 = 0.01;

struct Run {
    /// max |e| over [t0, t1)
    max_e: Vec<f64>,
    max_s: Vec<f64>,
}

/// Runs 60 s and returns max |e| and max |s| over consecutive 10 s windows.
fn run(reading: GainReading) -> Run {
    let g = GainSet::paper(reading);
    let mut law = Ntstw::new(g.surface(), g.twisting, Adaptation::Constant, TS);
    let (mut x, mut v) = (0.0_f64, 0.0_f64);
    let mut out = Run {
        max_e: vec![0.0; 6],
        max_s: vec![0.0; 6],
    };
    for k in 0..6000 {
        let t = k as f64 * TS;
        let (s, c) = (0.5 * t).sin_cos();
        let (xd, xd_dot, xd_ddot) = (0.5 * c, -0.25 * s, -0.125 * c);
        let cmd = law.channel(0, x - xd, v - xd_dot, xd_ddot);
        let w = k / 1000;
        out.max_e[w] = out.max_e[w].max((x - xd).abs());
        out.max_s[w] = out.max_s[w].max(cmd.s.abs());
        x += v * TS + 0.5 * cmd.v * TS * TS;
        v += cmd.v * TS;
    }
    out
}

/// Swapped reading (`beta = 2` on `sig(s)^(1/2)`, `alpha = 0.1` on the integral): measured
/// max |e| = 6.7e-7 m and max |s| = 2.6e-6 over every 10 s window from 10 s to 60 s (the first
/// window holds the initial error of 0.5 m). Bounds with a margin of about 10.
#[test]
fn swapped_gains_converge() {
    let r = run(GainReading::Swapped);
    println!(
        "swapped: max|e| per 10 s {:?}\n         max|s| {:?}",
        r.max_e, r.max_s
    );
    for w in 1..6 {
        assert!(r.max_e[w] < 1e-5, "window {w}: max |e| = {}", r.max_e[w]);
        assert!(r.max_s[w] < 2e-5, "window {w}: max |s| = {}", r.max_s[w]);
    }
}

/// Printed reading (`beta = 0.1`, `alpha = 2`): a lightly damped, growing oscillation.
/// Measured max |e| per 10 s window: 0.50, 0.33, 0.46, 0.67, 0.84, 1.09 m. The test asserts
/// that the last window stays above 0.5 m and that the amplitude grows (last window more than
/// twice the second).
#[test]
fn printed_gains_limit_cycle() {
    let r = run(GainReading::Printed);
    println!(
        "printed: max|e| per 10 s {:?}\n         max|s| {:?}",
        r.max_e, r.max_s
    );
    assert!(r.max_e[5] > 0.5, "amplitude {} in [50, 60] s", r.max_e[5]);
    assert!(
        r.max_e[5] > 2.0 * r.max_e[1],
        "no growth: {} in [10, 20] s, {} in [50, 60] s",
        r.max_e[1],
        r.max_e[5]
    );
    for w in 2..6 {
        assert!(
            r.max_e[w] > r.max_e[w - 1],
            "amplitude not growing: {:?}",
            r.max_e
        );
    }
}
