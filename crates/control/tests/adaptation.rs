//! The adaptation laws of ANTSTW: \[P\] eq. (18) raises the gains only while `|s_i| > mu_i`
//! and holds them inside the band; the Shtessel-style law also lowers them inside the band,
//! never below its floor.

use approx::assert_relative_eq;
use uam_control::{
    build_controller, Adaptation, AdaptationKind, ControllerConfig, GainReading, GainSet, Law,
    LawKind, Ntstw, PerChannel, ReferenceSample, SuperTwistingGains,
};
use uam_model::{Params, Vector8};

const TS: f64 = 0.01;
const MU: f64 = 1e-3;

fn law(adaptation: impl Fn(&GainSet) -> Adaptation) -> (Ntstw, GainSet) {
    let g = GainSet::paper(GainReading::Swapped);
    let a = adaptation(&g);
    (Ntstw::new(g.surface(), g.twisting, a, TS), g)
}

/// Rates of eq. (18) for channel i: `omega sqrt(delta / 2)`.
fn rates(g: &GainSet, i: usize) -> (f64, f64) {
    (
        g.omega1[i] * (g.delta1[i] / 2.0).sqrt(),
        g.omega2[i] * (g.delta2[i] / 2.0).sqrt(),
    )
}

/// With `e_dot = 0`, `s = e`: `e = 0.5` is outside the band, `e = 0.5 mu` inside.
#[test]
fn paper_law_rises_outside_band_only() {
    let (mut law, g) = law(|g| Adaptation::Paper(g.rates(Vector8::from_element(MU))));
    for i in 0..8 {
        let (rb, ra) = rates(&g, i);
        let (mut beta, mut alpha) = (g.twisting.beta[i], g.twisting.alpha[i]);
        // Outside, inside, outside (negative s), inside (negative s), exactly on the band edge.
        for (e, outside) in [
            (0.5, true),
            (0.5 * MU, false),
            (-0.2, true),
            (-0.9 * MU, false),
            (MU, false),
            (0.0, false),
        ] {
            for _ in 0..10 {
                let c = law.channel(i, e, 0.0, 0.0);
                assert_eq!(c.s, e);
                if outside {
                    beta += TS * rb;
                    alpha += TS * ra;
                }
                let SuperTwistingGains { beta: b, alpha: a } = law.gains();
                assert_relative_eq!(b[i], beta, epsilon = 1e-12);
                assert_relative_eq!(a[i], alpha, epsilon = 1e-12);
            }
        }
        assert!(beta > g.twisting.beta[i] && alpha > g.twisting.alpha[i]);
    }
    // Only the channels that were driven changed; reset restores the initial gains.
    law.reset();
    assert_eq!(law.gains(), g.twisting);
    assert_eq!(*law.integral(), Vector8::zeros());
}

#[test]
fn shtessel_law_falls_inside_band_down_to_floor() {
    let floor_factor = 0.9;
    let (mut law, g) = law(|g| Adaptation::Shtessel {
        rates: g.rates(Vector8::from_element(MU)),
        beta_floor: g.twisting.beta * floor_factor,
        alpha_floor: g.twisting.alpha * floor_factor,
    });
    for i in 0..8 {
        let (rb, ra) = rates(&g, i);
        // 100 steps outside: up by 100 Ts rate.
        for _ in 0..100 {
            law.channel(i, 0.3, 0.0, 0.0);
        }
        let SuperTwistingGains { beta: b, alpha: a } = law.gains();
        assert_relative_eq!(b[i], g.twisting.beta[i] + 100.0 * TS * rb, epsilon = 1e-12);
        assert_relative_eq!(a[i], g.twisting.alpha[i] + 100.0 * TS * ra, epsilon = 1e-12);
        // 50 steps inside: down by 50 Ts rate.
        for _ in 0..50 {
            law.channel(i, 0.2 * MU, 0.0, 0.0);
        }
        let SuperTwistingGains { beta: b, alpha: a } = law.gains();
        assert_relative_eq!(b[i], g.twisting.beta[i] + 50.0 * TS * rb, epsilon = 1e-12);
        assert_relative_eq!(a[i], g.twisting.alpha[i] + 50.0 * TS * ra, epsilon = 1e-12);
        // Long inside: below the initial gain, but never below the floor.
        let mut went_below_initial = false;
        for _ in 0..200_000 {
            law.channel(i, -0.2 * MU, 0.0, 0.0);
            let SuperTwistingGains { beta: b, alpha: a } = law.gains();
            assert!(b[i] >= floor_factor * g.twisting.beta[i] - 1e-15);
            assert!(a[i] >= floor_factor * g.twisting.alpha[i] - 1e-15);
            went_below_initial |= b[i] < g.twisting.beta[i] && a[i] < g.twisting.alpha[i];
        }
        let SuperTwistingGains { beta: b, alpha: a } = law.gains();
        assert!(went_below_initial);
        assert_relative_eq!(b[i], floor_factor * g.twisting.beta[i], epsilon = 1e-15);
        assert_relative_eq!(a[i], floor_factor * g.twisting.alpha[i], epsilon = 1e-15);
    }
}

/// Through the configuration and the whole controller: an ANTSTW at rest on its reference has
/// `|s| = 0` on every channel and keeps its gains; an NTSTW never changes them.
#[test]
fn controller_reports_adapted_gains() {
    let params = Params::default();
    let mut cfg = ControllerConfig::new("A", LawKind::Antstw);
    cfg.adaptation = Some(AdaptationKind::Paper);
    cfg.mu = Some(PerChannel::All(MU));
    let mut c = build_controller(&cfg, &params, TS).expect("valid controller settings");
    let g = GainSet::paper(GainReading::Swapped);
    let at_rest = ReferenceSample::constant(Vector8::zeros());
    let out = c.update(0.0, &Vector8::zeros(), &Vector8::zeros(), &at_rest);
    assert_eq!((out.beta, out.alpha), (g.twisting.beta, g.twisting.alpha));
    // 1 m off in z: s_z = 1 > mu, so beta_z rises from the next step on.
    let mut xi = Vector8::zeros();
    xi[2] = 1.0;
    c.update(0.01, &xi, &Vector8::zeros(), &at_rest);
    let out = c.update(0.02, &xi, &Vector8::zeros(), &at_rest);
    assert!(out.beta[2] > g.twisting.beta[2] && out.alpha[2] > g.twisting.alpha[2]);
    assert_eq!(out.beta[0], g.twisting.beta[0]);
    c.reset();
    let out = c.update(0.0, &Vector8::zeros(), &Vector8::zeros(), &at_rest);
    assert_eq!((out.beta, out.alpha), (g.twisting.beta, g.twisting.alpha));

    let mut c = build_controller(&ControllerConfig::new("N", LawKind::Ntstw), &params, TS)
        .expect("valid controller settings");
    for k in 0..10 {
        let out = c.update(k as f64 * TS, &xi, &Vector8::zeros(), &at_rest);
        assert_eq!((out.beta, out.alpha), (g.twisting.beta, g.twisting.alpha));
    }
}
