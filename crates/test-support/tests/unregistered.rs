//! A binary without `count_allocations!()` cannot count: `count` panics instead of
//! returning a zero that would prove nothing.

#[test]
#[should_panic(expected = "count_allocations!()")]
fn counting_without_the_allocator_panics() {
    uam_test_support::alloc::count(|| {});
}
