//! An occupancy grid the size fleets keep: a 100 m × 50 m hall at 5 cm (2000 × 1000 cells) with
//! rows of shelving racks, a few racks turned by 30° (staircase outlines for the simplification)
//! and round pillars; read (base64, PGM), classified, traced, simplified and decomposed, target
//! ≤ 1 s median. The vertices before and after simplification are printed.

use base64::Engine;
use criterion::{criterion_group, criterion_main, Criterion};
use serde_json::json;
use splinetrack_core::cancel::Cancel;
use splinetrack_core::geometry::decompose;
use splinetrack_core::Limits;
use splinetrack_documents::{validate_decompose_request, DecomposeRequestDoc};

// the hall, shared with the test suite's cell-by-cell check of its decomposition
#[path = "../../tests/suite/helpers/grid_hall.rs"]
mod grid_hall;
use grid_hall::{hall_pgm, RES};

fn bench(c: &mut Criterion) {
    let image = base64::engine::general_purpose::STANDARD.encode(hall_pgm());
    let request = json!({"map": {"occupancy_grid": {
        "image": image, "resolution": RES, "origin": [0.0, 0.0, 0.0]}}});
    let limits = Limits::default();
    let read = || -> DecomposeRequestDoc {
        serde_json::from_value(request.clone()).expect("a decomposition request")
    };
    let once = validate_decompose_request(&read(), &limits).expect("a valid grid");
    let g = once.notes.grid.as_ref().expect("grid notes");
    let d = decompose(&once.space, &Default::default(), &Cancel::never()).expect("decomposes");
    println!(
        "grid/hall_2000x1000: {} vertices traced, {} after simplification (tolerance {} m), {} cells",
        g.traced_vertices,
        g.vertices,
        g.tolerance,
        d.cells.len()
    );
    let mut group = c.benchmark_group("grid");
    group.sample_size(10);
    let doc = read();
    group.bench_function("hall_2000x1000/read_trace_simplify", |b| {
        b.iter(|| validate_decompose_request(&doc, &limits).expect("valid"))
    });
    group.bench_function("hall_2000x1000/read_trace_simplify_decompose", |b| {
        b.iter(|| {
            let m = validate_decompose_request(&doc, &limits).expect("valid");
            decompose(&m.space, &Default::default(), &Cancel::never()).expect("decomposes")
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
