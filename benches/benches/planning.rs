//! Decomposition and planning speed: the 20-pillar room (target ≤ 50 ms each) from
//! `examples/`, a warehouse route with the tube certificate beside the cell certificate, and for
//! scale a room of 400 round pillars (12 800 vertices).

use criterion::{criterion_group, criterion_main, Criterion};
use serde_json::{json, Value};
use splinetrack_core::cancel::Cancel;
use splinetrack_core::geometry::decompose;
use splinetrack_core::planning::{plan, PlanSettings};
use splinetrack_core::Limits;
use splinetrack_documents::{
    validate_decompose_request, validate_plan_request, DecomposeRequestDoc, PlanRequestDoc,
};

use splinetrack_benches::example;

/// 60 × 60 m with 20 × 20 round pillars of 32 vertices.
fn big_room() -> Value {
    let mut holes = Vec::new();
    for i in 0..20 {
        for j in 0..20 {
            let (cx, cy) = (1.5 + 3.0 * i as f64, 1.5 + 3.0 * j as f64);
            let ring: Vec<[f64; 2]> = (0..32)
                .map(|k| {
                    let t = std::f64::consts::TAU * k as f64 / 32.0;
                    [cx + 0.5 * t.cos(), cy + 0.5 * t.sin()]
                })
                .collect();
            holes.push(ring);
        }
    }
    json!({"map": {"boundary": [[0, 0], [60, 0], [60, 60], [0, 60]], "holes": holes}})
}

fn bench(c: &mut Criterion) {
    let limits = Limits::default();
    let room: DecomposeRequestDoc =
        serde_json::from_value(example("map-room-20-pillars.json")).expect("decompose request");
    let space = validate_decompose_request(&room, &limits)
        .expect("valid map")
        .space;
    c.bench_function("decompose/room_20_pillars", |b| {
        b.iter(|| decompose(&space, &Default::default(), &Cancel::never()))
    });
    let request: PlanRequestDoc =
        serde_json::from_value(example("plan-room-20-pillars.json")).expect("plan request");
    let problem = validate_plan_request(&request, &limits)
        .expect("valid request")
        .problem;
    let settings = PlanSettings::default();
    c.bench_function("plan/room_20_pillars", |b| {
        b.iter(|| plan(&problem, &settings))
    });

    // the warehouse (examples/map-warehouse.json), route 1 (aisle to aisle across the cross aisle)
    // for the robot of docs/certificates.md, "Which certificate?": the tube certificate, and as the
    // baseline in the same run the cell certificate with the equivalent per-axis input bound
    let map = example("map-warehouse.json")["map"].clone();
    let mut group = c.benchmark_group("plan_warehouse");
    group.sample_size(10);
    for (name, parameters) in [
        (
            "tube",
            json!({"clearance": 0.55, "certificate": "tube", "tube_radius": 0.15,
                   "max_speed": 1.5, "disturbance_bound": 0.05}),
        ),
        (
            "cell_max_input_baseline",
            json!({"clearance": 0.55, "max_input": 1.5 / 2f64.sqrt(), "disturbance_bound": 0.05}),
        ),
    ] {
        let request: PlanRequestDoc = serde_json::from_value(json!({
            "map": map, "start": [8.0, 5.6], "goal": [40.0, 13.6], "speed": 1.0,
            "parameters": parameters
        }))
        .expect("warehouse plan request");
        let problem = validate_plan_request(&request, &limits)
            .expect("valid request")
            .problem;
        group.bench_function(name, |b| b.iter(|| plan(&problem, &settings)));
    }
    group.finish();

    let big: DecomposeRequestDoc = serde_json::from_value(big_room()).expect("big room");
    let big = validate_decompose_request(&big, &limits)
        .expect("valid big room")
        .space;
    let mut group = c.benchmark_group("scale");
    group.sample_size(10);
    group.bench_function("validate_map/400_round_pillars", |b| {
        b.iter(|| validate_decompose_request(&serde_json::from_value(big_room()).unwrap(), &limits))
    });
    group.bench_function("decompose/400_round_pillars", |b| {
        b.iter(|| decompose(&big, &Default::default(), &Cancel::never()))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
