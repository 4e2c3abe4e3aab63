//! Counting the heap allocations of the current thread.
//!
//! [`CountingAllocator`] hands every request to [`System`](std::alloc::System) and counts, per thread, each
//! allocation (`alloc`, `alloc_zeroed`) and each reallocation (`realloc`); deallocations
//! are not counted. [`count`] runs a closure and returns how many the current thread made
//! meanwhile. A test binary registers the allocator with
//! [`count_allocations!`](crate::count_allocations).
//!
//! **Choice:** one counter per thread, always on, read before and after the closure. The
//! test harness runs each test on a thread of its own while its main thread and the other
//! tests allocate as they please: only the thread that runs the closure is counted, so the
//! count is exact (no jitter to allow for) and tests may run in parallel. Threads the
//! closure spawns are not counted.

use std::cell::Cell;

thread_local! {
    /// Allocations and reallocations made by this thread so far. A `const` initializer and
    /// a type without destructor: reading it never allocates, and it stays readable while
    /// the thread ends.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

/// Counts one allocation of the current thread.
#[inline]
fn record() {
    // `try_with` so that the allocator never panics, whatever the thread's state.
    let _ = ALLOCATIONS.try_with(|n| n.set(n.get().wrapping_add(1)));
}

/// Allocations and reallocations made by the current thread so far.
fn so_far() -> usize {
    ALLOCATIONS.with(Cell::get)
}

/// The counting global allocator: [`System`](std::alloc::System) plus a per-thread count of allocations and
/// reallocations. Registered by [`count_allocations!`](crate::count_allocations).
#[derive(Debug, Default, Clone, Copy)]
pub struct CountingAllocator;

impl CountingAllocator {
    /// The allocator (a `const fn`, for the `static` that registers it).
    pub const fn new() -> CountingAllocator {
        CountingAllocator
    }
}

/// The only `unsafe` code of the workspace's tests: the `GlobalAlloc` implementation, each
/// method passing its request on to `System` unchanged.
#[allow(unsafe_code)]
mod global {
    use super::{record, CountingAllocator};
    use std::alloc::{GlobalAlloc, Layout, System};

    // SAFETY: every method forwards its arguments unchanged to `System`, which implements
    // `GlobalAlloc` soundly; the extra work (`record`) touches only a thread-local counter,
    // neither allocates nor panics, and does not affect the memory handed out.
    unsafe impl GlobalAlloc for CountingAllocator {
        unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
            record();
            // SAFETY: the caller upholds `GlobalAlloc::alloc`'s contract (a layout of
            // non-zero size); `System.alloc` has the same one.
            unsafe { System.alloc(layout) }
        }

        unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
            record();
            // SAFETY: as for `alloc`: the caller's contract is `System.alloc_zeroed`'s.
            unsafe { System.alloc_zeroed(layout) }
        }

        unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
            // SAFETY: `ptr` was allocated by this allocator, that is by `System`, with
            // `layout` (the caller's contract), which is what `System.dealloc` requires.
            unsafe { System.dealloc(ptr, layout) }
        }

        unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
            record();
            // SAFETY: `ptr` was allocated by `System` with `layout`, and `new_size` is
            // non-zero and fits `isize` once rounded (the caller's contract), which is what
            // `System.realloc` requires.
            unsafe { System.realloc(ptr, layout, new_size) }
        }
    }
}

/// Heap allocations (allocations and reallocations) that the current thread makes while
/// running `f`. Deallocations and other threads' allocations are not counted.
///
/// ```
/// uam_test_support::count_allocations!();
///
/// fn main() {
///     use uam_test_support::alloc::count;
///     assert_eq!(count(|| assert_eq!(std::hint::black_box(2) + 2, 4)), 0);
///     let mut v: Vec<u64> = Vec::with_capacity(1);
///     // The first push fits, the second one reallocates.
///     assert_eq!(count(|| { v.push(1); v.push(2); }), 1);
///     assert_eq!(count(|| drop(std::hint::black_box(vec![0u8; 64]))), 1);
/// }
/// ```
///
/// # Panics
/// When this binary's global allocator is not [`CountingAllocator`] (the test file lacks
/// `uam_test_support::count_allocations!();`): a probe allocation made first is not seen,
/// and a count of zero would prove nothing.
pub fn count(f: impl FnOnce()) -> usize {
    let before = so_far();
    drop(std::hint::black_box(Box::new(0u8)));
    let probed = so_far().wrapping_sub(before);
    assert!(
        probed == 1,
        "cannot count heap allocations: a probe allocation counted {probed}, not 1 (is \
         `uam_test_support::count_allocations!();` in this test binary?)"
    );
    let before = so_far();
    f();
    so_far().wrapping_sub(before)
}
