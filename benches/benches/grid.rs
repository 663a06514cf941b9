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

const W: usize = 2000;
const H: usize = 1000;
const RES: f64 = 0.05;

/// The hall as a PGM: grey 254 free, 0 occupied, 205 unknown beyond the walls.
fn hall() -> Vec<u8> {
    let mut px = vec![254u8; W * H];
    let mut set = |x: f64, y: f64, occupied: &dyn Fn(f64, f64) -> bool, r: f64| {
        // cells whose centre lies in the shape, within the box of radius r about (x, y)
        let (i0, i1) = (
            ((x - r) / RES).max(0.0) as usize,
            (((x + r) / RES) as usize).min(W),
        );
        let (j0, j1) = (
            ((y - r) / RES).max(0.0) as usize,
            (((y + r) / RES) as usize).min(H),
        );
        for j in j0..j1 {
            for i in i0..i1 {
                let (cx, cy) = ((i as f64 + 0.5) * RES, (j as f64 + 0.5) * RES);
                if occupied(cx - x, cy - y) {
                    px[(H - 1 - j) * W + i] = 0;
                }
            }
        }
    };
    // walls 20 cm thick
    let wall = |_: f64, _: f64| true;
    for k in 0..W / 4 {
        let x = (k * 4) as f64 * RES;
        set(x, 0.1, &wall, 0.1);
        set(x, 49.9, &wall, 0.1);
    }
    for k in 0..H / 4 {
        let y = (k * 4) as f64 * RES;
        set(0.1, y, &wall, 0.1);
        set(99.9, y, &wall, 0.1);
    }
    // racks 1.2 m deep and 8 m long, in rows with 3 m aisles; pairs back to back touch
    let rack = |dx: f64, dy: f64| dx.abs() <= 0.6 && dy.abs() <= 4.0;
    for col in 0..16 {
        let x = 6.0 + 5.5 * col as f64;
        for row in 0..4 {
            let y = 7.0 + 11.0 * row as f64;
            set(x, y, &rack, 4.5);
            set(x + 1.2, y, &rack, 4.5);
        }
    }
    // racks turned by 30° in the last bay, and round pillars along the middle
    let (s, c) = (std::f64::consts::PI / 6.0).sin_cos();
    let turned =
        |dx: f64, dy: f64| (c * dx + s * dy).abs() <= 0.6 && (-s * dx + c * dy).abs() <= 3.0;
    for k in 0..3 {
        set(95.0, 10.0 + 12.0 * k as f64, &turned, 3.5);
    }
    let pillar = |dx: f64, dy: f64| dx * dx + dy * dy <= 0.3 * 0.3;
    for k in 0..10 {
        set(4.0 + 9.0 * k as f64, 2.5, &pillar, 0.4);
    }
    let mut out = format!("P5\n{W} {H}\n255\n").into_bytes();
    out.extend(px);
    out
}

fn bench(c: &mut Criterion) {
    let image = base64::engine::general_purpose::STANDARD.encode(hall());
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
