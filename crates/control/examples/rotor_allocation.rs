//! The cost of one bounded allocation, for callgrind:
//! `valgrind --tool=callgrind target/release/examples/rotor_allocation LAYOUT CASE N`
//! with `LAYOUT` `hextilt` (the tilted hexarotor, fully actuated) or `hex` (a flat
//! hexarotor, parallel axes), `CASE` `feasible` or `saturated`, `N` allocations; the
//! instructions of `N = 1000` minus those of `N = 0`, over 1000, are the cost of one.

use nalgebra::Vector3;
use std::hint::black_box;
use uam_control::rotor_allocation::RotorAllocator;

fn column(p: [f64; 3], a: [f64; 3], spin: f64) -> [f64; 6] {
    let (p, a) = (Vector3::from(p), Vector3::from(a).normalize());
    let t = p.cross(&a) + a * (spin * 0.016);
    [a.x, a.y, a.z, t.x, t.y, t.z]
}

fn layout(name: &str) -> RotorAllocator {
    if name == "hextilt" {
        let z = -0.042755;
        let map = [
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
        RotorAllocator::new(&map, &[(0.0854858, 10.3437818); 6]).expect("hextilt")
    } else {
        let map: Vec<[f64; 6]> = (0..6)
            .map(|k| {
                let a = std::f64::consts::FRAC_PI_3 * f64::from(k);
                let s = if k % 2 == 0 { -1.0 } else { 1.0 };
                column([0.3 * a.cos(), 0.3 * a.sin(), 0.0], [0.0, 0.0, 1.0], s)
            })
            .collect();
        RotorAllocator::new(&map, &[(0.1, 8.0); 6]).expect("hex")
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let a = layout(args.get(1).map_or("hextilt", String::as_str));
    let saturated = args.get(2).is_some_and(|c| c == "saturated");
    let n: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(1000);
    // Hover-like wrenches that vary from call to call; saturated: torques beyond reach.
    let scale = if saturated { 20.0 } else { 1.0 };
    let (mut sum, mut iterations) = (0.0, 0);
    for i in 0..n {
        let s = (i % 11) as f64 / 10.0 - 0.5;
        let w = [
            0.2 * s,
            -0.1 * s,
            25.0 + s,
            scale * 0.3 * s,
            -scale * 0.2,
            scale * 0.05 * s,
        ];
        let r = a.allocate(black_box(&w[6 - a.n_outputs()..]));
        sum += r.thrusts()[0];
        iterations += r.iterations;
    }
    println!("{n} allocations, {iterations} active-set iterations, checksum {sum}");
}
