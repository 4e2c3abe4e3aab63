//! The cost of one bounded allocation, for callgrind:
//! `valgrind --tool=callgrind target/release/examples/rotor_allocation LAYOUT CASE N`
//! with `LAYOUT` `hextilt` (the tilted hexarotor, fully actuated) or `hex` (a flat
//! hexarotor, parallel axes), `CASE` `feasible` or `saturated`, `N` allocations; the
//! instructions of `N = 1000` minus those of `N = 0`, over 1000, are the cost of one.

use std::hint::black_box;
use uam_control::rotor_allocation::RotorAllocator;

#[path = "../tests/common/layouts.rs"]
mod layouts;

fn layout(name: &str) -> RotorAllocator {
    let (map, limits) = if name == "hextilt" {
        layouts::hextilt()
    } else {
        layouts::flat_hex()
    };
    RotorAllocator::new(&map, &limits).expect("layout")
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
