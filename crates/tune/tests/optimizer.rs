//! The CMA-ES on standard functions: it finds their minima, the same seed gives the same
//! result whatever the number of threads, and a run restored from a saved state ends where
//! an uninterrupted one does.

use uam_tune::{minimize, Bounded, Budget, Cmaes, CmaesState, Ended, Scale, Settings, Stop};

fn sphere(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

fn rosenbrock(x: &[f64]) -> f64 {
    x.windows(2)
        .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
        .sum()
}

fn settings(seed: u64, sigma0: f64) -> Settings {
    Settings {
        population: None,
        sigma0,
        seed,
    }
}

fn pool(n: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .unwrap()
}

fn run(f: fn(&[f64]) -> f64, x0: &[f64], s: &Settings, budget: Budget) -> (Cmaes, Ended, Vec<f64>) {
    let mut c = Cmaes::new(x0, s).unwrap();
    let mut bests = Vec::new();
    let ended = minimize(&mut c, budget, f, |_, g| {
        bests.push(g.best_so_far);
        true
    })
    .unwrap();
    (c, ended, bests)
}

#[test]
fn finds_the_minimum_of_the_sphere() {
    for seed in [1, 2, 3] {
        let (c, ended, bests) = run(
            sphere,
            &[3.0; 8],
            &settings(seed, 1.0),
            Budget {
                generations: None,
                evaluations: Some(20_000),
            },
        );
        let (x, f) = c.best().unwrap();
        assert!(f < 1e-12, "seed {seed}: f = {f} ({ended:?})");
        assert!(x.iter().all(|v| v.abs() < 1e-5), "{x:?}");
        // The best so far never rises.
        assert!(bests.windows(2).all(|w| w[1] <= w[0]));
        // Sphere in 8 dimensions: CMA-ES needs about 1000-2000 evaluations to 1e-12.
        assert!(c.state().evaluations < 4000, "{}", c.state().evaluations);
    }
}

#[test]
fn finds_the_minimum_of_rosenbrock() {
    for seed in [1, 2, 3] {
        let (c, ended, _) = run(
            rosenbrock,
            &[0.0; 6],
            &settings(seed, 0.5),
            Budget {
                generations: None,
                evaluations: Some(40_000),
            },
        );
        let (x, f) = c.best().unwrap();
        assert!(f < 1e-10, "seed {seed}: f = {f} ({ended:?})");
        assert!(x.iter().all(|v| (v - 1.0).abs() < 1e-4), "{x:?}");
        assert_eq!(ended, Ended::Optimizer(Stop::Converged));
        eprintln!(
            "rosenbrock seed {seed}: {} evaluations",
            c.state().evaluations
        );
    }
}

#[test]
fn bounded_by_reflection_it_reaches_a_minimum_on_the_bound() {
    // Minimum of (v - 5)^2 + (w - 0.3)^2 over v in [0.1, 2] (log) and w in [0, 1]: v = 2 on
    // the bound, w = 0.3 inside.
    let b = [
        Bounded {
            low: 0.1,
            high: 2.0,
            scale: Scale::Log,
        },
        Bounded {
            low: 0.0,
            high: 1.0,
            scale: Scale::Linear,
        },
    ];
    let f = |u: &[f64]| {
        let v = b[0].value(u[0]);
        let w = b[1].value(u[1]);
        (v - 5.0).powi(2) + (w - 0.3).powi(2)
    };
    let mut c = Cmaes::new(
        &[b[0].coordinate(0.5), b[1].coordinate(0.9)],
        &settings(4, 0.2),
    )
    .unwrap();
    minimize(
        &mut c,
        Budget {
            generations: Some(200),
            evaluations: None,
        },
        f,
        |_, _| true,
    )
    .unwrap();
    let (u, fbest) = c.best().unwrap();
    assert!(
        (b[0].value(u[0]) - 2.0).abs() < 1e-4,
        "{}",
        b[0].value(u[0])
    );
    assert!(
        (b[1].value(u[1]) - 0.3).abs() < 1e-4,
        "{}",
        b[1].value(u[1])
    );
    assert!((fbest - 9.0).abs() < 1e-6);
}

#[test]
fn same_seed_same_result_on_one_and_two_threads() {
    let budget = Budget {
        generations: Some(60),
        evaluations: None,
    };
    let go = |threads: usize, seed: u64| {
        pool(threads).install(|| {
            let (c, _, bests) = run(rosenbrock, &[0.0; 5], &settings(seed, 0.5), budget);
            (c.state().clone(), bests)
        })
    };
    let one = go(1, 11);
    let two = go(2, 11);
    assert_eq!(one, two);
    // And another seed gives another path.
    assert_ne!(go(2, 12).1, one.1);
}

#[test]
fn resumed_from_a_saved_state_it_ends_where_an_uninterrupted_run_does() {
    let budget = Budget {
        generations: Some(80),
        evaluations: None,
    };
    let s = settings(5, 0.5);
    let (whole, _, whole_bests) = run(rosenbrock, &[0.0; 4], &s, budget);

    // Stop after 30 generations, save the state as JSON, restore it, go on.
    let mut first = Cmaes::new(&[0.0; 4], &s).unwrap();
    let mut bests = Vec::new();
    let ended = minimize(&mut first, budget, rosenbrock, |c, g| {
        bests.push(g.best_so_far);
        c.state().generation < 30
    })
    .unwrap();
    assert_eq!(ended, Ended::Interrupted);
    let json = serde_json::to_string_pretty(first.state()).unwrap();
    let restored: CmaesState = serde_json::from_str(&json).unwrap();
    assert_eq!(&restored, first.state());
    let mut second = Cmaes::from_state(restored).unwrap();
    minimize(&mut second, budget, rosenbrock, |_, g| {
        bests.push(g.best_so_far);
        true
    })
    .unwrap();
    assert_eq!(second.state(), whole.state());
    assert_eq!(bests, whole_bests);
}

fn ellipsoid(x: &[f64]) -> f64 {
    let n = x.len() as f64;
    x.iter()
        .enumerate()
        .map(|(i, v)| 1e6f64.powf(i as f64 / (n - 1.0)) * v * v)
        .sum()
}

#[test]
fn learns_the_covariance_of_an_ill_conditioned_ellipsoid() {
    // Condition number 1e6: without covariance learning a step-size-only search needs
    // orders of magnitude more evaluations.
    let (c, ended, _) = run(
        ellipsoid,
        &[1.0; 6],
        &settings(7, 1.0),
        Budget {
            generations: None,
            evaluations: Some(6000),
        },
    );
    let f = c.best().unwrap().1;
    assert!(
        f < 1e-10,
        "f = {f} after {} evaluations ({ended:?})",
        c.state().evaluations
    );
    eprintln!("ellipsoid: {} evaluations", c.state().evaluations);
}
