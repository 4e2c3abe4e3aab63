//! # uam-test-support
//!
//! Helpers shared by the tests of several crates of the workspace (a dev-dependency only;
//! never published):
//!
//! - [`alloc`]: how many heap allocations a piece of code makes, for the tests that prove a
//!   hot path does not allocate. A test binary registers the counting allocator with
//!   [`count_allocations!`], then asserts on [`alloc::count`].
//! - [`layouts`]: rotor tables (the hextilt platform's).
//! - [`repo`]: paths into the repository (its root, its shipped files), for tests that read
//!   the files the project ships.

pub mod alloc;
pub mod layouts;
pub mod repo;

/// Registers [`alloc::CountingAllocator`] as the global allocator of the test binary it is
/// written in (once, at the top level of the test file), so that [`alloc::count`] can count.
/// A binary without it cannot count, and [`alloc::count`] panics there.
///
/// ```
/// uam_test_support::count_allocations!();
///
/// fn main() {
///     let n = uam_test_support::alloc::count(|| {
///         std::hint::black_box(vec![1u8; 16]);
///     });
///     assert_eq!(n, 1);
/// }
/// ```
#[macro_export]
macro_rules! count_allocations {
    () => {
        #[global_allocator]
        static UAM_TEST_SUPPORT_COUNTING_ALLOCATOR: $crate::alloc::CountingAllocator =
            $crate::alloc::CountingAllocator::new();
    };
}
