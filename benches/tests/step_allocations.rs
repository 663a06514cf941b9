//! `Tracker::step` allocates nothing (what the runtime promises, and what `benches/runtime.rs`
//! measures): a counting allocator over a replay of the whole figure-eight route.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use splinetrack_benches::{example_scenario, ClosedLoop};
use splinetrack_core::runtime::{Bundle, Tracker};
use splinetrack_core::synthesis::{solve_scenario, SynthesisSettings};

/// The system allocator, counting the allocations of each thread.
struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator unchanged; the count is a thread-local `Cell` with a
// const initializer and no destructor, so touching it never allocates or re-enters.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

#[test]
fn a_step_allocates_nothing_along_the_whole_route() {
    let scenario = example_scenario("figure-eight.json");
    let solution = solve_scenario(&scenario, &SynthesisSettings::default());
    let bundle = Bundle::from_solution(&scenario, &solution).expect("certified");
    let start = [-3.7, -2.9];
    let run = ClosedLoop::record(&bundle, &start, 0.01, 100_000);
    let mut tracker = Tracker::start(&bundle, &start, None).expect("in cell 0");
    let mut u = vec![0.0; bundle.inputs()];
    let mut switches = 0;
    let before = allocations();
    for k in 0..run.len() {
        let status = tracker
            .step(0.01, run.state(k), &mut u)
            .expect("a valid step");
        switches += usize::from(status.switched);
    }
    let after = allocations();
    assert_eq!(
        switches,
        bundle.legs().len() - 1,
        "the replay runs the route"
    );
    assert_eq!(after - before, 0, "allocations in {} steps", run.len());
}
