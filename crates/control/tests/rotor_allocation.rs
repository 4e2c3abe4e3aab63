//! The bounded allocation of `uam_control::rotor_allocation` on three layouts ([P]'s
//! quadrotor, a flat hexarotor, the hextilt platform's tilted hexarotor) and on random ones:
//! classification by rank, exact realization when the wrench is feasible, the priority at
//! saturation checked against a brute-force search over a fine grid of thrusts, equality
//! with [P]'s inverse mixer where no limit is hit, and limits always held.

use nalgebra::{DMatrix, DVector, Vector3, Vector4};
use proptest::prelude::*;
use uam_control::rotor_allocation::{LayoutError, LayoutKind, RotorAllocator};
use uam_control::saturating_thrusts;
use uam_model::robot::{RobotDescription, RobotModel};
use uam_model::{BodyWrench, Mixer, Params};

mod common;
use common::layouts::{flat_hex, hextilt, wrench_map, RotorSpec};

/// [P]'s quadrotor, from its general robot model.
fn paper_quad() -> (RotorAllocator, Params) {
    let p = Params::default();
    let model = RobotModel::from_params(&p).expect("paper robot");
    let desc = RobotDescription::paper(&p);
    (
        RotorAllocator::for_robot(&model, &desc).expect("quad layout"),
        p,
    )
}

/// A layout: each rotor's wrench per unit thrust and its thrust limits (N).
type Layout = (Vec<[f64; 6]>, Vec<(f64, f64)>);

/// [P]'s quadrotor, the flat hexarotor and the hextilt.
fn three_layouts() -> [Layout; 3] {
    let p = Params::default();
    let quad_map = RobotModel::from_params(&p)
        .unwrap()
        .rotor_wrench_map()
        .to_vec();
    let r = &p.rotors;
    [
        (quad_map, vec![(r.thrust_min, r.thrust_max); 4]),
        flat_hex(),
        hextilt(),
    ]
}

fn within(u: &[f64], limits: &[(f64, f64)]) -> bool {
    u.iter()
        .zip(limits)
        .all(|(v, (lo, hi))| v.is_finite() && v >= lo && v <= hi)
}

/// The outputs of `u` through the full map.
fn apply(map: &[[f64; 6]], u: &[f64]) -> [f64; 6] {
    let mut w = [0.0; 6];
    for (col, uk) in map.iter().zip(u) {
        for r in 0..6 {
            w[r] += col[r] * uk;
        }
    }
    w
}

#[test]
fn hextilt_is_fully_actuated_with_the_published_singular_values() {
    let (map, limits) = hextilt();
    let a = RotorAllocator::new(&map, &limits).expect("hextilt");
    assert_eq!(a.kind(), LayoutKind::FullyActuated);
    assert_eq!(a.rank(), 6);
    let expected = [1.98, 1.04, 1.04, 0.59, 0.51, 0.51];
    for (s, e) in a.singular_values().iter().zip(expected) {
        assert!((s - e).abs() < 0.006, "{:?}", a.singular_values());
    }
}

#[test]
fn parallel_layouts_are_rank_4_and_others_are_refused_with_their_rank() {
    let (quad, _) = paper_quad();
    assert_eq!(quad.rank(), 4);
    assert!(matches!(quad.kind(), LayoutKind::Parallel { axis } if axis == Vector3::z()));
    let (map, limits) = flat_hex();
    let hex = RotorAllocator::new(&map, &limits).expect("hex");
    assert_eq!((hex.rank(), hex.n_outputs()), (4, 4));
    // Coaxial pairs on a quadrotor's arms: still parallel, rank 4.
    let coax: Vec<RotorSpec> = (0..8)
        .map(|k| {
            let a = std::f64::consts::FRAC_PI_2 * (k / 2) as f64;
            let z = if k % 2 == 0 { 0.05 } else { -0.05 };
            let s = if k % 2 == 0 { 1.0 } else { -1.0 };
            (
                [0.25 * a.cos(), 0.25 * a.sin(), z],
                [0.0, 0.0, 1.0],
                s,
                0.02,
            )
        })
        .collect();
    let c = RotorAllocator::new(&wrench_map(&coax), &[(0.0, 5.0); 8]).expect("coaxial");
    assert_eq!(c.rank(), 4);
    // Three rotors: rank 3.
    let err = RotorAllocator::new(&map[..3], &limits[..3]).unwrap_err();
    assert!(
        matches!(err, LayoutError::UnsupportedRank { rank: 3, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("rank 3"));
    // Four tilted rotors: rank 4, axes not parallel.
    let (tilt, tl) = hextilt();
    let err = RotorAllocator::new(&tilt[..4], &tl[..4]).unwrap_err();
    assert!(
        matches!(
            err,
            LayoutError::UnsupportedRank {
                rank: 4,
                parallel: false,
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("not parallel"), "{err}");
    // Five tilted rotors: rank 5.
    let err = RotorAllocator::new(&tilt[..5], &tl[..5]).unwrap_err();
    assert!(
        matches!(err, LayoutError::UnsupportedRank { rank: 5, .. }),
        "{err}"
    );
    // Bad limits and counts.
    assert!(matches!(
        RotorAllocator::new(&map, &[(1.0, 0.5); 6]),
        Err(LayoutError::BadLimits { rotor: 0, .. })
    ));
    assert!(matches!(
        RotorAllocator::new(&[], &[]),
        Err(LayoutError::RotorCount { count: 0 })
    ));
}

/// Feasible wrenches (those of random thrusts within the limits) are realized exactly.
#[test]
fn feasible_wrenches_are_realized_exactly() {
    let layouts = three_layouts();
    let mut seed = 12345_u64;
    let mut rand = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for (map, limits) in layouts {
        let a = RotorAllocator::new(&map, &limits).unwrap();
        for _ in 0..200 {
            let u: Vec<f64> = limits
                .iter()
                .map(|(lo, hi)| lo + (hi - lo) * rand())
                .collect();
            let want = a.outputs(&u);
            let got = a.allocate(&want[..a.n_outputs()]);
            assert!(within(got.thrusts(), &limits));
            let back = a.outputs(got.thrusts());
            for i in 0..a.n_outputs() {
                assert!((back[i] - want[i]).abs() < 1e-12, "{back:?} != {want:?}");
            }
            assert!(!got.saturated);
            if a.n_outputs() == 6 {
                let w = apply(&map, got.thrusts());
                for i in 0..6 {
                    assert!((w[i] - want[i]).abs() < 1e-12);
                }
            }
        }
    }
}

/// On [P]'s quadrotor, where no limit is hit, the thrusts equal the inverse mixer's (and
/// today's saturating mixer's).
#[test]
fn quadrotor_matches_the_inverse_mixer_where_no_limit_is_hit() {
    let (a, p) = paper_quad();
    let mixer = Mixer::new(&p);
    let r = &p.rotors;
    for (t, tx, ty, tz) in [
        (20.0, 0.1, -0.2, 0.03),
        (12.0, -0.3, 0.25, -0.05),
        (30.0, 0.0, 0.0, 0.0),
    ] {
        let w = BodyWrench {
            thrust: t,
            torque: Vector3::new(tx, ty, tz),
        };
        let want = mixer.thrusts(&w);
        assert!(want.iter().all(|&u| u > r.thrust_min && u < r.thrust_max));
        let got = a.allocate(&[t, tx, ty, tz]);
        for k in 0..4 {
            assert!((got.thrusts()[k] - want[k]).abs() < 1e-12);
        }
        let (today, clipped) = saturating_thrusts(&mixer, r.thrust_min, r.thrust_max, &w);
        assert!(!clipped);
        assert!((Vector4::from_column_slice(got.thrusts()) - today).amax() < 1e-12);
    }
}

/// When yaw cannot be met, the thrust and the roll and pitch torques are still exact and
/// the yaw torque is as large as it can be in its direction.
#[test]
fn yaw_gives_way_first() {
    for (map, limits) in [flat_hex(), hextilt()] {
        let a = RotorAllocator::new(&map, &limits).unwrap();
        let n = a.n_outputs();
        let mut want = vec![0.0; n];
        // Hover-like thrust, some roll and pitch torque, an impossible yaw torque.
        let (thrust_row, roll, pitch, yaw) = if n == 6 { (2, 3, 4, 5) } else { (0, 1, 2, 3) };
        want[thrust_row] = 25.0;
        want[roll] = 0.4;
        want[pitch] = -0.3;
        want[yaw] = 50.0;
        let got = a.allocate(&want);
        assert!(got.saturated);
        assert!(within(got.thrusts(), &limits));
        let y = got.achieved;
        for i in [thrust_row, roll, pitch] {
            assert!((y[i] - want[i]).abs() < 1e-9, "{i}: {y:?}");
        }
        if n == 6 {
            assert!(y[0].abs() < 1e-9 && y[1].abs() < 1e-9, "{y:?}");
        }
        assert!(y[yaw] > 0.1, "{y:?}");
        // No thrusts that keep the higher levels give more yaw: brute force over the null
        // space of the higher levels' rows.
        let higher: Vec<usize> = (0..n).filter(|&i| i != yaw).collect();
        let best = null_space_best(&a, &limits, got.thrusts(), &higher, yaw);
        assert!(y[yaw] >= best - 1e-9, "{} < brute force {best}", y[yaw]);
        assert!(
            best - y[yaw] < 0.02 * best.abs().max(0.01),
            "{} vs {best}",
            y[yaw]
        );
    }
}

/// The largest output `target` over the thrusts `u* + N z` within the limits, `N` a basis
/// of the null space of the outputs `rows` (which therefore stay as `u*` gives them), `z` on
/// a fine grid.
fn null_space_best(
    a: &RotorAllocator,
    limits: &[(f64, f64)],
    u_star: &[f64],
    rows: &[usize],
    target: usize,
) -> f64 {
    let m = a.n_rotors();
    let r = DMatrix::from_fn(rows.len(), m, |i, k| {
        let mut e = vec![0.0; m];
        e[k] = 1.0;
        a.outputs(&e)[rows[i]]
    });
    let svd = nalgebra::linalg::SVD::new(r.transpose() * &r, true, true);
    let v = svd.u.unwrap();
    let null: Vec<DVector<f64>> = (0..m)
        .filter(|&i| svd.singular_values[i] < 1e-10)
        .map(|i| v.column(i).into_owned())
        .collect();
    let dim = null.len();
    let span = limits.iter().map(|(lo, hi)| hi - lo).fold(0.0, f64::max) * (m as f64).sqrt();
    let steps: usize = match dim {
        1 => 200_000,
        2 => 1000,
        _ => 60,
    };
    let mut best = f64::NEG_INFINITY;
    let mut idx = vec![0usize; dim];
    let mut u = DVector::zeros(m);
    'grid: loop {
        u.copy_from_slice(u_star);
        for (d, n) in null.iter().enumerate() {
            u += n * (span * (2.0 * idx[d] as f64 / steps as f64 - 1.0));
        }
        if within(u.as_slice(), limits) {
            best = best.max(a.outputs(u.as_slice())[target]);
        }
        for d in 0..dim {
            idx[d] += 1;
            if idx[d] <= steps {
                continue 'grid;
            }
            idx[d] = 0;
        }
        break;
    }
    best
}

/// Brute force over thrusts on a grid: among grid points that hold the collective thrust
/// row (all its entries equal, so the last thrust is solved from the others) at `want`, and
/// whose `second` outputs are within 1e-9 of `want` when `third` is given (else the least
/// `second` residual is returned), the largest `third` output. Returns the least squared
/// residual of `second` when `third` is `None`.
fn grid_best(
    a: &RotorAllocator,
    limits: &[(f64, f64)],
    want: &[f64],
    first: &[usize],
    second: &[usize],
    third: Option<usize>,
) -> f64 {
    let m = a.n_rotors();
    let (lo, hi) = limits[0];
    let row = a.outputs(&{
        let mut e = vec![0.0; m];
        e[0] = 1.0;
        e
    })[first[0]];
    let total = want[first[0]] / row;
    let steps: usize = if m == 4 { 400 } else { 24 };
    let mut best = if third.is_some() {
        f64::NEG_INFINITY
    } else {
        f64::INFINITY
    };
    let mut idx = vec![0usize; m - 1];
    let mut u = vec![0.0; m];
    'grid: loop {
        for k in 0..m - 1 {
            u[k] = lo + (hi - lo) * idx[k] as f64 / steps as f64;
        }
        u[m - 1] = total - u[..m - 1].iter().sum::<f64>();
        if u[m - 1] >= lo && u[m - 1] <= hi {
            let y = a.outputs(&u);
            let r2: f64 = second.iter().map(|&i| (y[i] - want[i]).powi(2)).sum();
            match third {
                None => best = best.min(r2),
                Some(t) => {
                    if r2.sqrt() < 1e-6 {
                        best = best.max(y[t]);
                    }
                }
            }
        }
        for k in 0..m - 1 {
            idx[k] += 1;
            if idx[k] <= steps {
                continue 'grid;
            }
            idx[k] = 0;
        }
        break;
    }
    best
}

/// A layout, its limits and a desired output.
type Case = (RotorAllocator, Vec<(f64, f64)>, Vec<f64>);

/// At roll and pitch saturation the thrust is exact and the roll and pitch residual is the
/// least over a fine grid of the thrusts that give that thrust.
#[test]
fn roll_pitch_saturation_against_brute_force() {
    let (quad, p) = paper_quad();
    let r = &p.rotors;
    let cases: Vec<Case> = vec![
        (
            quad,
            vec![(r.thrust_min, r.thrust_max); 4],
            vec![4.0 * r.thrust_max * 0.8, 3.0, -1.5, 0.2],
        ),
        {
            let (m, l) = flat_hex();
            (
                RotorAllocator::new(&m, &l).unwrap(),
                l,
                vec![30.0, 6.0, 4.0, 0.1],
            )
        },
        {
            let (m, l) = hextilt();
            (
                RotorAllocator::new(&m, &l).unwrap(),
                l,
                vec![0.5, -0.3, 30.0, 8.0, 6.0, 0.1],
            )
        },
    ];
    for (a, limits, want) in cases {
        let n = a.n_outputs();
        let (thrust_row, rp) = if n == 6 { (2, [3, 4]) } else { (0, [1, 2]) };
        let got = a.allocate(&want);
        assert!(got.saturated, "{want:?}: {:?}", got.achieved);
        assert!(within(got.thrusts(), &limits));
        let y = got.achieved;
        assert!(
            (y[thrust_row] - want[thrust_row]).abs() < 1e-9,
            "{y:?} it {}",
            got.iterations
        );
        let r2: f64 = rp.iter().map(|&i| (y[i] - want[i]).powi(2)).sum();
        let grid = grid_best(&a, &limits, &want, &[thrust_row], &rp, None);
        assert!(r2 <= grid + 1e-12, "allocation {r2} worse than grid {grid}");
        // The grid comes close to it (the search is fine enough to mean something).
        assert!(grid - r2 < 0.05 * grid.max(1e-3), "grid {grid} vs {r2}");
    }
}

/// Beyond the collective thrust's range: the thrust is held at its end, every rotor at the
/// same limit (the only thrusts that give it).
#[test]
fn thrust_saturation_holds_the_collective_thrust_at_its_end() {
    let (quad, p) = paper_quad();
    let r = &p.rotors;
    let got = quad.allocate(&[1e4, 0.5, -0.5, 0.1]);
    assert!(got.saturated);
    assert!(got.thrusts().iter().all(|&u| u == r.thrust_max));
    let got = quad.allocate(&[-5.0, 0.5, -0.5, 0.1]);
    assert!(got.thrusts().iter().all(|&u| u == r.thrust_min));
    let (m, l) = hextilt();
    let a = RotorAllocator::new(&m, &l).unwrap();
    let got = a.allocate(&[0.0, 0.0, 1e3, 0.0, 0.0, 0.0]);
    assert!(got.thrusts().iter().all(|&u| u == l[0].1));
}

/// With more rotors than outputs and no limit hit: the least-norm (pseudo-inverse) thrusts.
#[test]
fn redundant_layouts_give_the_pseudo_inverse_thrusts() {
    let (map, limits) = flat_hex();
    let a = RotorAllocator::new(&map, &limits).unwrap();
    let want = [25.0, 0.3, -0.2, 0.05];
    let got = a.allocate(&want);
    let rows = DMatrix::from_fn(4, 6, |i, k| if i == 0 { map[k][2] } else { map[k][2 + i] });
    let pinv = rows.pseudo_inverse(1e-12).unwrap();
    let u = pinv * DVector::from_column_slice(&want);
    for k in 0..6 {
        assert!((got.thrusts()[k] - u[k]).abs() < 1e-12);
    }
}

#[test]
fn non_finite_or_huge_wrenches_give_finite_thrusts_within_limits() {
    let (m, l) = hextilt();
    let a = RotorAllocator::new(&m, &l).unwrap();
    for want in [
        [f64::NAN, 0.0, 20.0, 0.0, 0.0, 0.0],
        [f64::INFINITY, f64::NEG_INFINITY, 1e300, -1e300, 1e-300, 0.0],
    ] {
        let got = a.allocate(&want);
        assert!(
            got.saturated && within(got.thrusts(), &l),
            "{:?}",
            got.thrusts()
        );
    }
}

/// A random layout: `m` rotors at random positions, axes tilted by up to `tilt` (rad) from
/// +z (or all +z), random spins and limits.
fn layout() -> impl Strategy<Value = (Vec<[f64; 6]>, Vec<(f64, f64)>)> {
    (4usize..=12, any::<bool>()).prop_flat_map(|(m, parallel)| {
        let rotor = (
            prop::array::uniform3(-0.5f64..0.5),
            prop::array::uniform2(-0.8f64..0.8),
            any::<bool>(),
            0.0f64..0.05,
            0.0f64..2.0,
            0.1f64..10.0,
        );
        prop::collection::vec(rotor, m).prop_map(move |rs| {
            let specs: Vec<RotorSpec> = rs
                .iter()
                .map(|&(p, t, s, c, _, _)| {
                    let a = if parallel {
                        [0.0, 0.0, 1.0]
                    } else {
                        [t[0], t[1], 1.0]
                    };
                    (p, a, if s { 1.0 } else { -1.0 }, c)
                })
                .collect();
            let limits = rs.iter().map(|&(.., lo, span)| (lo, lo + span)).collect();
            (wrench_map(&specs), limits)
        })
    })
}

/// The condition number of the `6 x m` wrench map `map` (columns per rotor) on its `rank`
/// largest singular values (6, or 4 for parallel axes).
fn condition(map: &[[f64; 6]], rank: usize) -> f64 {
    let rows = DMatrix::from_fn(6, map.len(), |i, k| map[k][i]);
    let mut sv: Vec<f64> = rows
        .svd(false, false)
        .singular_values
        .iter()
        .copied()
        .collect();
    sv.sort_by(|a, b| b.total_cmp(a));
    sv[0] / sv[rank - 1]
}

/// The wrenches a random-layout property asks of `a`: `w` (any, often infeasible) and the
/// outputs of thrusts within `limits` at the fractions `mix` (feasible).
fn wants(a: &RotorAllocator, limits: &[(f64, f64)], w: &[f64; 6], mix: &[f64]) -> [Vec<f64>; 2] {
    let n = a.n_outputs();
    let u: Vec<f64> = limits
        .iter()
        .zip(mix)
        .map(|((lo, hi), t)| lo + (hi - lo) * t)
        .collect();
    [w[..n].to_vec(), a.outputs(&u)[..n].to_vec()]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]
    #[test]
    fn random_layouts_never_panic_and_hold_limits(
        (map, limits) in layout(),
        w in prop::array::uniform6(-200.0f64..200.0),
        mix in prop::collection::vec(0.0f64..1.0, 12),
    ) {
        let Ok(a) = RotorAllocator::new(&map, &limits) else { return Ok(()) };
        for want in &wants(&a, &limits, &w, &mix) {
            let got = a.allocate(want);
            prop_assert!(within(got.thrusts(), &limits), "{:?}", got.thrusts());
            prop_assert!(got.achieved.iter().all(|v| v.is_finite()));
        }
    }

    /// The fast path gives the levels' solution on random layouts too, feasible wrenches
    /// and any others, to rounding: `1e-12` of the largest thrust, or on a nearly
    /// degenerate layout `32 eps cond` of it (the two solve the same system by different
    /// factorizations; their difference grows with its condition number).
    #[test]
    fn random_layouts_fast_path_equals_the_levels(
        (map, limits) in layout(),
        w in prop::array::uniform6(-200.0f64..200.0),
        mix in prop::collection::vec(0.0f64..1.0, 12),
    ) {
        let Ok(a) = RotorAllocator::new(&map, &limits) else { return Ok(()) };
        let rel = 1e-12f64.max(32.0 * f64::EPSILON * condition(&map, a.n_outputs()));
        for want in &wants(&a, &limits, &w, &mix) {
            let (got, reference) = (a.allocate(want), a.allocate_by_levels(want));
            let scale = 1.0 + reference.thrusts().iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (x, y) in got.thrusts().iter().zip(reference.thrusts()) {
                prop_assert!((x - y).abs() <= rel * scale, "{want:?}: {x} != {y} (it {})", got.iterations);
            }
        }
    }

    /// Any wrench that thrusts within the limits give is realized to rounding, on random
    /// layouts with nearly dependent columns too (they once failed by up to 5e-5, when the
    /// projectors came from an SVD that lost accuracy on a tiny singular value).
    #[test]
    fn random_layouts_realize_feasible_wrenches(
        (map, limits) in layout(),
        mix in prop::collection::vec(0.0f64..1.0, 12),
    ) {
        let Ok(a) = RotorAllocator::new(&map, &limits) else { return Ok(()) };
        let n = a.n_outputs();
        let u: Vec<f64> = limits.iter().zip(&mix).map(|((lo, hi), t)| lo + (hi - lo) * t).collect();
        let want = a.outputs(&u);
        let got = a.allocate(&want[..n]);
        prop_assert!(within(got.thrusts(), &limits));
        let back = a.outputs(got.thrusts());
        for i in 0..n {
            prop_assert!((back[i] - want[i]).abs() < 1e-9 * (1.0 + want[i].abs()), "{back:?} {want:?} it {}", got.iterations);
        }
    }
}

/// The fast path of `allocate` (the pseudo-inverse thrusts when they are within their
/// limits) gives the active-set levels' solution (`allocate_by_levels`) to 1e-12, on random
/// feasible wrenches (the fast path) and on wrenches beyond reach (the levels in both), on
/// [P]'s quadrotor, the flat hexarotor and the hextilt; and the fast path is taken.
#[test]
fn fast_path_equals_the_levels() {
    let layouts = three_layouts();
    let mut seed = 987_u64;
    let mut rand = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for (map, limits) in layouts {
        let a = RotorAllocator::new(&map, &limits).unwrap();
        let n = a.n_outputs();
        let (mut fast, mut saturated) = (0, 0);
        for case in 0..400 {
            let u: Vec<f64> = limits
                .iter()
                .map(|(lo, hi)| lo + (hi - lo) * rand())
                .collect();
            let mut want = a.outputs(&u);
            if case % 2 == 1 {
                // Beyond reach: the torques (and forces) scaled up.
                let s = 1.0 + 5.0 * rand();
                want.iter_mut().skip(1).for_each(|w| *w *= s);
            }
            let got = a.allocate(&want[..n]);
            let reference = a.allocate_by_levels(&want[..n]);
            fast += usize::from(got.iterations == 0);
            saturated += usize::from(reference.saturated);
            assert_eq!(got.saturated, reference.saturated, "{want:?}");
            for (x, y) in got.thrusts().iter().zip(reference.thrusts()) {
                assert!(
                    (x - y).abs() <= 1e-12 * (1.0 + y.abs()),
                    "{want:?}: {x} != {y}"
                );
            }
        }
        assert!(fast >= 200, "fast path taken {fast} times of 400");
        assert!(saturated >= 50, "only {saturated} saturated of 400");
    }
}
