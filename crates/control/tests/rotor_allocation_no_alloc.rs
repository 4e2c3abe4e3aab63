//! `RotorAllocator::allocate` does not touch the heap: 1000 allocations on the hextilt
//! layout and on a flat hexarotor, feasible and saturated wrenches, make zero heap
//! allocations (counted by `uam-test-support`'s counting allocator; the same loop with one
//! deliberate allocation per call counts at least 1000, so the count is live).

use nalgebra::Vector3;
use std::hint::black_box;
use uam_control::rotor_allocation::RotorAllocator;
use uam_test_support::alloc::count;

uam_test_support::count_allocations!();

fn column(p: [f64; 3], a: [f64; 3], spin: f64) -> [f64; 6] {
    let (p, a) = (Vector3::from(p), Vector3::from(a).normalize());
    let t = p.cross(&a) + a * (spin * 0.016);
    [a.x, a.y, a.z, t.x, t.y, t.z]
}

fn layouts() -> Vec<RotorAllocator> {
    let z = -0.042755;
    let hextilt = [
        column(
            [0.390797, 0.029938, z],
            [0.173648, -0.564863, 0.806707],
            -1.0,
        ),
        column(
            [0.221325, 0.323471, z],
            [-0.402361, 0.432815, 0.806707],
            1.0,
        ),
        column(
            [-0.221325, 0.323471, z],
            [0.402361, 0.432815, 0.806707],
            -1.0,
        ),
        column(
            [-0.390797, 0.029938, z],
            [-0.173648, -0.564863, 0.806707],
            1.0,
        ),
        column(
            [-0.169472, -0.353409, z],
            [-0.576009, 0.132048, 0.806707],
            -1.0,
        ),
        column(
            [0.169472, -0.353409, z],
            [0.576009, 0.132048, 0.806707],
            1.0,
        ),
    ];
    let hex: Vec<[f64; 6]> = (0..6)
        .map(|k| {
            let a = std::f64::consts::FRAC_PI_3 * f64::from(k);
            let s = if k % 2 == 0 { -1.0 } else { 1.0 };
            column([0.3 * a.cos(), 0.3 * a.sin(), 0.0], [0.0, 0.0, 1.0], s)
        })
        .collect();
    vec![
        RotorAllocator::new(&hextilt, &[(0.0854858, 10.3437818); 6]).unwrap(),
        RotorAllocator::new(&hex, &[(0.1, 8.0); 6]).unwrap(),
    ]
}

fn run(a: &RotorAllocator, calls: usize, leak: bool) -> f64 {
    let mut sum = 0.0;
    for i in 0..calls {
        let s = (i % 7) as f64;
        let w6 = [0.3 * s, -0.2, 20.0 + 3.0 * s, 0.5 * s, -0.4, 2.0 * s];
        let r = a.allocate(&w6[6 - a.n_outputs()..]);
        sum += black_box(r.thrusts()[0]);
        if leak {
            black_box(vec![sum; 2]);
        }
    }
    sum
}

#[test]
fn allocate_makes_no_heap_allocation() {
    for a in layouts() {
        run(&a, 10, false);
        let n = count(|| {
            black_box(run(&a, 1000, false));
        });
        assert_eq!(n, 0, "allocations in 1000 calls");
        let n = count(|| {
            black_box(run(&a, 1000, true));
        });
        assert!(n >= 1000, "the counter is live: {n}");
    }
}
