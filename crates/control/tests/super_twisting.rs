//! The super-twisting algorithm alone, \[P\] eq. (15) with `K_M = 1`:
//! `s_dot = -k1 sig(s)^(1/2) + z`, `z_dot = -k2 sign(s) + d`, `|d| <= sigma`, reaches
//! `(s, z) = (0, 0)` within the bound `2 V(0)^(1/2) / r` of \[P\] eqs. (19)-(22)
//! (Moreno & Osorio's Lyapunov function), for gains in the admissible set (17), under
//! several perturbations (none, a sine, and `+-sigma sign(s)`, `+-sigma sign(z)`).

use nalgebra::Matrix2;
use uam_control::min_admissible_alpha;
use uam_control::sliding::{sig, sign};

/// A perturbation `d(t, s, z)`.
type Disturbance = dyn Fn(f64, f64, f64) -> f64;

/// `P` of eq. (19), `Q` of eq. (21) and `r` of eq. (22) for `k1 = K_M beta`, `k2 = K_M alpha`.
fn lyapunov(k1: f64, k2: f64, sigma: f64) -> (Matrix2<f64>, f64) {
    let p = Matrix2::new(4.0 * k2 + k1 * k1, -k1, -k1, 2.0) * 0.5;
    let off = -(k1 + 2.0 * sigma / k1);
    let q = Matrix2::new(2.0 * k2 + k1 * k1 - 2.0 * sigma, off, off, 1.0) * (k1 / 2.0);
    let ep = p.symmetric_eigenvalues();
    let eq = q.symmetric_eigenvalues();
    let (pmin, pmax) = (ep.min(), ep.max());
    let qmin = eq.min();
    assert!(qmin > 0.0, "Q not positive definite: gains outside (17)");
    (p, pmin.sqrt() * qmin / pmax)
}

fn v0(p: &Matrix2<f64>, s: f64, z: f64) -> f64 {
    let zeta = nalgebra::Vector2::new(sig(s, 0.5), z);
    zeta.dot(&(p * zeta))
}

/// Integrates by forward Euler with step `dt = 1e-5` s up to `t_end`, or until the state has
/// stayed inside `|s| <= 1e-6`, `|z| <= 1e-3` for 2 s; returns the time after which it stays
/// inside, and checks eq. (22) integrated, `V(t)^(1/2) <= V(0)^(1/2) - r t / 2`, on the way.
fn reaching_time(
    k1: f64,
    k2: f64,
    (p, r): (&Matrix2<f64>, f64),
    (s0, z0): (f64, f64),
    d: &Disturbance,
    t_end: f64,
) -> f64 {
    let dt = 1e-5;
    let (mut s, mut z) = (s0, z0);
    let mut t_last_out = 0.0;
    let sqrt_v0 = v0(p, s0, z0).sqrt();
    let n = (t_end / dt) as usize;
    for k in 0..n {
        let t = k as f64 * dt;
        if s.abs() > 1e-6 || z.abs() > 1e-3 {
            t_last_out = t;
            let lyap = v0(p, s, z).sqrt();
            assert!(
                lyap <= (sqrt_v0 - 0.5 * r * t).max(0.0) + 1e-3,
                "eq. (22) violated at t = {t}: V^1/2 = {lyap}"
            );
        } else if t - t_last_out > 2.0 {
            break;
        }
        let ds = -k1 * sig(s, 0.5) + z;
        let dz = -k2 * sign(s) + d(t, s, z);
        s += dt * ds;
        z += dt * dz;
    }
    t_last_out
}

#[test]
fn reaches_zero_within_moreno_osorio_bound() {
    // (k1, k2, sigma): each admissible by (17).
    for (k1, k2, sigma) in [(1.5, 1.1, 0.2), (2.0, 3.0, 0.5), (1.0, 2.0, 0.3)] {
        assert!(k2 > min_admissible_alpha(sigma, 1.0, k1));
        let (p, r) = lyapunov(k1, k2, sigma);
        let disturbances: [(&str, Box<Disturbance>); 6] = [
            ("none", Box::new(|_, _, _| 0.0)),
            (
                "sine",
                Box::new(move |t: f64, _, _| sigma * (7.0 * t).sin()),
            ),
            ("+sign s", Box::new(move |_, s, _| sigma * sign(s))),
            ("-sign s", Box::new(move |_, s, _| -sigma * sign(s))),
            ("+sign z", Box::new(move |_, _, z| sigma * sign(z))),
            ("-sign z", Box::new(move |_, _, z| -sigma * sign(z))),
        ];
        for (s0, z0) in [(1.0, 0.0), (-0.5, 1.0), (0.2, -2.0), (3.0, 3.0)] {
            let bound = 2.0 * v0(&p, s0, z0).sqrt() / r;
            for (name, d) in &disturbances {
                let t = reaching_time(k1, k2, (&p, r), (s0, z0), d.as_ref(), 1.5 * bound + 1.0);
                println!(
                    "k1 {k1} k2 {k2} sigma {sigma} (s0, z0) ({s0}, {z0}) d {name}: t {t:.3} s, bound {bound:.3} s"
                );
                assert!(
                    t > 0.0 && t <= bound,
                    "{name}: reached at {t} s, bound {bound} s"
                );
                // Measured: 1.0 to 6.8 s against bounds of 100 to 300 s; the bound of [P] is
                // conservative by a factor of about 50 here.
            }
        }
    }
}
