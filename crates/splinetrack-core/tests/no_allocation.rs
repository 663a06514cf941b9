//! The tracker's step allocates nothing (method §8): counted by a global allocator of this test
//! binary's own (on the test's thread only: the harness allocates on its own), over thousands of
//! steps through a pause, a switch and the end of the route.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell as Counter;

use nalgebra::{DMatrix, Vector2};
use splinetrack_core::dynamics::Dynamics;
use splinetrack_core::runtime::{bundle_of_controllers, Governor, Mode, Tracker};
use splinetrack_core::scenario::{Cell, Certificate, Parameters, Scenario};
use splinetrack_core::spline::Bezier;
use splinetrack_core::synthesis::{Controller, Gain};
use splinetrack_core::Limits;

struct Counting;

thread_local! {
    static ALLOCATIONS: Counter<usize> = const { Counter::new(0) };
}

fn allocations() -> usize {
    ALLOCATIONS.with(Counter::get)
}

// SAFETY: every call is forwarded unchanged to the system allocator; only a counter is added.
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

fn rectangle(x0: f64, x1: f64, params: &Parameters) -> Cell {
    let v = vec![
        Vector2::new(x0, 0.0),
        Vector2::new(x1, 0.0),
        Vector2::new(x1, 2.0),
        Vector2::new(x0, 2.0),
    ];
    Cell::from_polygon(v, params.clearance, &Limits::default()).unwrap()
}

fn cubic(points: [[f64; 2]; 4]) -> Bezier {
    let flat: Vec<f64> = points.iter().flatten().copied().collect();
    Bezier::new(DMatrix::from_column_slice(2, 4, &flat), 4.0).unwrap()
}

#[test]
fn a_step_allocates_nothing() {
    let params = Parameters {
        certificate: Certificate::Tube { radius: 0.3 },
        ..Parameters::default()
    };
    let scenario = Scenario::new(
        Dynamics::single_integrator(2),
        vec![rectangle(0.0, 4.0, &params), rectangle(3.0, 7.0, &params)],
        vec![
            cubic([[0.5, 1.0], [1.5, 1.5], [2.5, 0.5], [3.5, 1.0]]),
            cubic([[3.5, 1.0], [4.5, 1.5], [5.5, 0.5], [6.5, 1.0]]),
        ],
        params,
        &Limits::default(),
    )
    .unwrap();
    let controllers: Vec<Controller> = (0..2)
        .map(|_| Controller {
            gain: Gain::from_g(-DMatrix::identity(2, 2) * 3.0, scenario.dynamics(), 3),
            gamma: 3.0,
        })
        .collect();
    let bundle = bundle_of_controllers(&scenario, &controllers).unwrap();
    let mut tracker = Tracker::start(&bundle, &[0.5, 1.1], None).unwrap();
    tracker.set_governor(Some(Governor::default()));
    let (mut x, mut u, mut vw) = ([0.5, 1.1], [0.0; 2], [0.0; 2]);
    let mut modes = Vec::with_capacity(4);
    let before = allocations();
    for k in 0..20_000 {
        let status = tracker.step(0.001, &x, &mut u).unwrap();
        tracker.set_rate(if (3000..4000).contains(&k) { 0.0 } else { 1.0 });
        if modes.last() != Some(&status.mode) && modes.len() < modes.capacity() {
            modes.push(status.mode);
        }
        x[0] += 0.001 * u[0];
        x[1] += 0.001 * u[1];
        let pose = [x[0] - 0.1, x[1], 0.0];
        tracker.step_unicycle(0.0, &pose, 0.1, &mut vw).unwrap();
    }
    let after = allocations();
    assert_eq!(after - before, 0, "allocations in 40 000 steps");
    assert_eq!(tracker.segment(), 1, "switched");
    assert_eq!(modes, [Mode::Tracking, Mode::Done]);
}
