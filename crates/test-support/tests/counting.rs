//! The counter counts: exactly the allocations and reallocations of the thread that runs
//! the closure, nothing for code that does not allocate, nothing from other threads.

use std::hint::black_box;
use uam_test_support::alloc::count;

uam_test_support::count_allocations!();

#[test]
fn each_allocation_and_reallocation_counts_once() {
    assert_eq!(count(|| drop(black_box(Box::new(1u64)))), 1);
    assert_eq!(count(|| drop(black_box(vec![0u8; 1 << 20]))), 1);
    // `alloc_zeroed`.
    assert_eq!(count(|| drop(black_box(vec![0u64; 100]))), 1);
    let n = 1000;
    assert_eq!(
        count(|| {
            for k in 0..n {
                black_box(vec![k as u8; 16]);
            }
        }),
        n
    );
    // Reallocations: one per change of capacity of a growing vector.
    let mut v: Vec<u32> = Vec::with_capacity(1);
    v.push(0);
    let mut grew = 0;
    let n = count(|| {
        for k in 1..1024 {
            let c = v.capacity();
            v.push(black_box(k));
            grew += usize::from(v.capacity() != c);
        }
    });
    assert!(grew >= 8, "{grew}");
    assert_eq!(n, grew);
}

#[test]
fn code_that_does_not_allocate_counts_zero() {
    let mut buf = Vec::with_capacity(1000);
    let n = count(|| {
        let mut s = 0.0f64;
        for k in 0..1000 {
            s += black_box(k as f64).sqrt();
            buf.push(s);
        }
        black_box(s);
        buf.clear();
        // Freeing is not counted.
    });
    assert_eq!(n, 0);
    let v = vec![1u8; 10];
    assert_eq!(count(move || drop(black_box(v))), 0);
}

#[test]
fn other_threads_are_not_counted() {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering::Relaxed};
    use std::sync::Arc;
    let (stop, made) = (
        Arc::new(AtomicBool::new(false)),
        Arc::new(AtomicUsize::new(0)),
    );
    let busy = {
        let (stop, made) = (stop.clone(), made.clone());
        std::thread::spawn(move || {
            while !stop.load(Relaxed) {
                black_box(vec![1u8; 32]);
                made.fetch_add(1, Relaxed);
            }
        })
    };
    let mut seen = 0;
    let n = count(|| {
        // Wait (without allocating) while the other thread allocates 10,000 times.
        let start = made.load(Relaxed);
        while made.load(Relaxed) < start + 10_000 {
            std::hint::spin_loop();
        }
        seen = made.load(Relaxed) - start;
    });
    stop.store(true, Relaxed);
    busy.join().unwrap();
    assert!(seen >= 10_000);
    assert_eq!(n, 0, "while another thread allocated {seen} times");
}

#[test]
fn counts_nest() {
    let mut inner = 0;
    let outer = count(|| {
        black_box(vec![0u8; 8]);
        inner = count(|| {
            black_box(vec![0u8; 8]);
        });
    });
    // The inner count's probe allocation is part of the outer closure's work.
    assert_eq!((inner, outer), (1, 3));
}
