//! Synthesis speed: one cell (d = 2, cubic, 4 and 8 walls, with and without
//! `max_input`, and with a wall that caps the rate; the tube certificate and `max_speed`; the
//! same box in 3-D, whose conic programs have PSD cones and so call BLAS and LAPACK), the
//! figure-eight scenario, and as a baseline in the same run the unreduced LMI of method §4 for the
//! 4-wall cell (what the theorem of §3 saves).
//!
//! The default cells' rate is capped by the gain bound alone, so synthesis answers them in closed
//! form (`G = −k̄ I`, certified by the independent check) without a solve; the `max_input` and
//! `wall_binds` cells are solved by Clarabel. Every `_rebuild_baseline` is the path before kept
//! solvers and the closed form: a new solver for every program.

use criterion::{criterion_group, criterion_main, Criterion};
use serde_json::json;
use splinetrack_core::conic::{SolverLimits, SolverPath};
use splinetrack_core::scenario::Scenario;
use splinetrack_core::synthesis::crosscheck::unreduced_rate;
use splinetrack_core::synthesis::{solve_cell, solve_scenario, CellProblem, SynthesisSettings};
use splinetrack_core::Limits;
use splinetrack_documents::{validate_scenario, ScenarioDoc, SolveReport};

fn scenario(v: serde_json::Value) -> Scenario {
    let doc: ScenarioDoc = serde_json::from_value(v).expect("bench document");
    validate_scenario(&doc, &Limits::default(), "").expect("valid bench scenario")
}

/// The 4-wall rectangle or an 8-wall octagon about it.
fn cell_vertices(walls: usize) -> Vec<[f64; 2]> {
    if walls == 4 {
        vec![[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]]
    } else {
        (0..walls)
            .map(|k| {
                let a = std::f64::consts::TAU * (k as f64 + 0.5) / walls as f64;
                [2.0 + 2.4 * a.cos(), 1.0 + 1.3 * a.sin()]
            })
            .collect()
    }
}

/// A cell whose rate a wall caps (method §5's second example: a fast reference near the top wall,
/// `max_gain` 100), so that the program must be solved: `−k̄ I` does not meet the wall's barrier.
fn wall_binds(walls: usize) -> Scenario {
    scenario(json!({
        "cells": [{"vertices": cell_vertices(walls)}],
        "segments": [{"control_points": [[0.5, 1.0], [1.5, 1.8], [2.5, 1.8], [3.5, 1.0]], "duration": 1.0}],
        "parameters": {"max_gain": 100.0},
    }))
}

fn one_cell(walls: usize, max_input: bool) -> Scenario {
    let verts = cell_vertices(walls);
    // every variant certifies (a benchmark of infeasible solves would measure something else)
    let mut params = json!({});
    if max_input {
        params["max_input"] = json!(if walls == 4 { 6.0 } else { 12.0 });
    }
    scenario(json!({
        "cells": [{"vertices": verts}],
        "segments": [{"control_points": [[0.5, 0.6], [1.5, 1.5], [2.5, 0.5], [3.5, 1.4]], "duration": 4.0}],
        "parameters": params,
    }))
}

/// The 4-wall rectangle as a 3-D box (0 ≤ z ≤ 2) with the reference at z = 1: `max_input` caps
/// its rate, or with `wall: true` the top wall does (the fast reference of `wall_binds`), or the
/// tube certificate with `max_input`. Its conditions (1) and (2) are 3 × 3 and 6 × 6 PSD cones:
/// Clarabel's BLAS and LAPACK calls (the built-in ones, or OpenBLAS with `--features openblas`).
fn box_3d(kind: &str) -> Scenario {
    let (points, duration, params) = match kind {
        "max_input" => (
            json!([
                [0.5, 0.6, 1.0],
                [1.5, 1.5, 1.0],
                [2.5, 0.5, 1.0],
                [3.5, 1.4, 1.0]
            ]),
            4.0,
            json!({"max_input": 6.0}),
        ),
        "wall_binds" => (
            json!([
                [0.5, 1.0, 1.0],
                [1.5, 1.8, 1.0],
                [2.5, 1.8, 1.0],
                [3.5, 1.0, 1.0]
            ]),
            1.0,
            json!({"max_gain": 100.0}),
        ),
        _ => (
            json!([
                [0.5, 0.6, 1.0],
                [1.5, 1.5, 1.0],
                [2.5, 0.5, 1.0],
                [3.5, 1.4, 1.0]
            ]),
            4.0,
            json!({"certificate": "tube", "tube_radius": 0.2, "max_input": 1.0}),
        ),
    };
    scenario(json!({
        "cells": [{"halfspaces": {
            "normals": [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
            "offsets": [4, 0, 2, 0, 2, 0],
        }}],
        "segments": [{"control_points": points, "duration": duration}],
        "parameters": params,
    }))
}

fn bench(c: &mut Criterion) {
    for walls in [4, 8] {
        for max_input in [false, true] {
            let s = one_cell(walls, max_input);
            let p = CellProblem::from_scenario(&s, 0);
            let status = solve_cell(&p, &SynthesisSettings::default()).status;
            assert_eq!(
                status,
                splinetrack_core::synthesis::CellStatus::Certified,
                "{walls} walls, max_input {max_input}"
            );
        }
    }
    let settings = SynthesisSettings {
        diagnose: false,
        threads: 1,
        ..SynthesisSettings::default()
    };
    // the path before solvers were kept: a new Clarabel solver per program, equilibrated
    let rebuild = SynthesisSettings {
        solver: SolverLimits {
            path: SolverPath::Rebuild,
            ..settings.solver
        },
        ..settings
    };
    let mut group = c.benchmark_group("cell");
    for walls in [4, 8] {
        for max_input in [false, true] {
            let s = one_cell(walls, max_input);
            let p = CellProblem::from_scenario(&s, 0);
            let name = format!("{walls}_walls{}", if max_input { "_max_input" } else { "" });
            group.bench_function(&name, |b| b.iter(|| solve_cell(&p, &settings)));
            group.bench_function(format!("{name}_rebuild_baseline"), |b| {
                b.iter(|| solve_cell(&p, &rebuild))
            });
        }
    }
    for walls in [4, 8] {
        let s = wall_binds(walls);
        let p = CellProblem::from_scenario(&s, 0);
        let out = solve_cell(&p, &SynthesisSettings::default());
        assert_eq!(
            out.status,
            splinetrack_core::synthesis::CellStatus::Certified,
            "{walls} walls, a wall binding"
        );
        // a rate below k̄: the gain bound's closed form does not apply, the program is solved
        assert!(out.gamma.is_some_and(|g| g < 0.5 * s.params().max_gain));
        let name = format!("{walls}_walls_wall_binds");
        group.bench_function(&name, |b| b.iter(|| solve_cell(&p, &settings)));
        group.bench_function(format!("{name}_rebuild_baseline"), |b| {
            b.iter(|| solve_cell(&p, &rebuild))
        });
    }
    for kind in ["max_input", "wall_binds", "tube_max_input"] {
        let s = box_3d(kind);
        let p = CellProblem::from_scenario(&s, 0);
        let out = solve_cell(&p, &SynthesisSettings::default());
        assert_eq!(
            out.status,
            splinetrack_core::synthesis::CellStatus::Certified,
            "3-D box, {kind}"
        );
        // solved, not the closed form: a rate below k̄
        assert!(
            out.gamma.is_some_and(|g| g < 0.99 * s.params().max_gain),
            "3-D box, {kind}: {:?}",
            out.gamma
        );
        group.bench_function(format!("3d_box_{kind}"), |b| {
            b.iter(|| solve_cell(&p, &settings))
        });
    }
    let s = one_cell(4, false);
    let p = CellProblem::from_scenario(&s, 0);
    group.bench_function("4_walls_unreduced_lmi_baseline", |b| {
        b.iter(|| unreduced_rate(&p))
    });
    // worked example 3 (docs/method.md §7): the tube certificate of the 4-wall cell, with the
    // speed bound and a disturbance, beside the cell certificate with the same speed bound
    for (name, params) in [
        (
            "4_walls_tube_max_speed",
            json!({"certificate": "tube", "tube_radius": 0.2, "max_speed": 1.5, "disturbance_bound": 0.05}),
        ),
        (
            "4_walls_tube_max_input",
            json!({"certificate": "tube", "tube_radius": 0.2, "max_input": 1.0}),
        ),
        ("4_walls_cell_max_speed", json!({"max_speed": 8.0})),
    ] {
        let s = scenario(json!({
            "cells": [{"vertices": [[0, 0], [4, 0], [4, 2], [0, 2]]}],
            "segments": [{"control_points": [[0.5, 0.6], [1.5, 1.5], [2.5, 0.5], [3.5, 1.4]], "duration": 4.0}],
            "parameters": params,
        }));
        let p = CellProblem::from_scenario(&s, 0);
        let status = solve_cell(&p, &SynthesisSettings::default()).status;
        assert_eq!(
            status,
            splinetrack_core::synthesis::CellStatus::Certified,
            "{name}"
        );
        group.bench_function(name, |b| b.iter(|| solve_cell(&p, &settings)));
    }
    group.finish();

    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../examples/figure-eight.json");
    if let Ok(text) = std::fs::read_to_string(path) {
        let doc: ScenarioDoc = serde_json::from_str(&text).expect("figure-eight parses");
        // what every POST that misses the body memo pays before the cache lookup
        c.bench_function("figure_eight/parse_and_validate", |b| {
            b.iter(|| {
                let doc: ScenarioDoc = serde_json::from_str(&text).expect("figure-eight parses");
                validate_scenario(&doc, &Limits::default(), "").map(|s| s.id().len())
            })
        });
        let s = validate_scenario(&doc, &Limits::default(), "").expect("valid figure-eight");
        let all = SynthesisSettings {
            diagnose: false,
            ..SynthesisSettings::default()
        };
        let one = SynthesisSettings { threads: 1, ..all };
        let all_rebuild = SynthesisSettings {
            solver: SolverLimits {
                path: SolverPath::Rebuild,
                ..all.solver
            },
            ..all
        };
        c.bench_function("figure_eight/all_cores", |b| {
            b.iter(|| solve_scenario(&s, &all))
        });
        c.bench_function("figure_eight/all_cores_rebuild_baseline", |b| {
            b.iter(|| solve_scenario(&s, &all_rebuild))
        });
        c.bench_function("figure_eight/one_thread", |b| {
            b.iter(|| solve_scenario(&s, &one))
        });
        // a cold POST's work on one thread, without HTTP: parse, validate, synthesize every
        // cell, write the report (what the service does for a scenario none of whose cells it
        // has seen)
        c.bench_function("figure_eight/cold_post_work", |b| {
            b.iter(|| {
                let doc: ScenarioDoc = serde_json::from_str(&text).expect("figure-eight parses");
                let s = validate_scenario(&doc, &Limits::default(), "").expect("valid");
                let report = SolveReport::from(&solve_scenario(&s, &one));
                serde_json::to_vec(&report).map(|v| v.len())
            })
        });
    }
}

/// A straight corridor of `n` overlapping 5 m × 2 m cells, 4 m apart, one cubic segment of 4 s
/// per cell (the shape of `benches/corridor-100.json`, generated at any length).
fn corridor(n: usize) -> Scenario {
    let cells: Vec<_> = (0..n)
        .map(|e| {
            let x = 4.0 * e as f64;
            json!({"vertices": [[x, 0.0], [x + 5.0, 0.0], [x + 5.0, 2.0], [x, 2.0]]})
        })
        .collect();
    let segments: Vec<_> = (0..n)
        .map(|e| {
            let x = 4.0 * e as f64;
            json!({"control_points": [[x + 0.5, 1.0], [x + 1.8333, 1.4], [x + 3.1667, 0.6], [x + 4.5, 1.0]],
                   "duration": 4.0})
        })
        .collect();
    let doc: ScenarioDoc =
        serde_json::from_value(json!({"cells": cells, "segments": segments})).expect("corridor");
    validate_scenario(&doc, &Limits::default(), "").expect("a valid corridor")
}

/// Synthesis is linear in the number of cells: 100, 1 000 and 10 000 cells of a corridor on
/// both cores (the medians per cell should agree).
fn scale(c: &mut Criterion) {
    let settings = SynthesisSettings {
        diagnose: false,
        ..SynthesisSettings::default()
    };
    let mut group = c.benchmark_group("corridor");
    group.sample_size(10);
    for n in [100, 1_000, 10_000] {
        let s = corridor(n);
        let solved = solve_scenario(&s, &settings);
        assert_eq!(
            solved.status(),
            splinetrack_core::synthesis::ScenarioStatus::Certified,
            "{n} cells"
        );
        group.bench_function(format!("{n}_cells_all_cores"), |b| {
            b.iter(|| solve_scenario(&s, &settings))
        });
    }
    group.finish();
}

criterion_group!(benches, bench, scale);
criterion_main!(benches);
