//! `RotorAllocator::allocate` does not touch the heap: 1000 allocations on the hextilt
//! layout and on a flat hexarotor, feasible and saturated wrenches, make zero heap
//! allocations (counted by `uam-test-support`'s counting allocator; the same loop with one
//! deliberate allocation per call counts at least 1000, so the count is live).

use std::hint::black_box;
use uam_control::rotor_allocation::RotorAllocator;
use uam_test_support::alloc::count;

uam_test_support::count_allocations!();

mod common;
use common::layouts::{flat_hex, hextilt};

fn layouts() -> Vec<RotorAllocator> {
    [hextilt(), flat_hex()]
        .iter()
        .map(|(map, limits)| RotorAllocator::new(map, limits).unwrap())
        .collect()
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
