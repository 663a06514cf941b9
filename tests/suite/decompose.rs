//! Decomposition of polygonal maps: every cell convex and inside the free space, the
//! cells' union equal to the free space (area to 1e-9 relative), the overlap graph right and
//! connected, every cell a valid scenario cell; and invalid maps refused with code and pointer.

use crate::helpers::area::union_area;
use crate::helpers::maps;
use geo::{Area, BooleanOps, Validation};
use serde_json::{json, Value};
use splinetrack_core::cancel::Cancel;
use splinetrack_core::error::ErrorCode;
use splinetrack_core::geometry::{
    decompose, validate_polygon, ConvexPolygon, FreeSpace, Location, P2,
};
use splinetrack_core::Limits;
use splinetrack_documents::{
    validate_decompose_request, validate_scenario, DecomposeReport, DecomposeRequestDoc,
    ScenarioDoc,
};

fn space(map: Value) -> FreeSpace {
    let doc: DecomposeRequestDoc = serde_json::from_value(json!({ "map": map })).expect("parses");
    validate_decompose_request(&doc, &Limits::default())
        .expect("valid map")
        .space
}

fn errors(map: Value) -> Vec<(ErrorCode, String)> {
    errors_with(map, &Limits::default())
}

fn errors_with(map: Value, limits: &Limits) -> Vec<(ErrorCode, String)> {
    let doc: DecomposeRequestDoc = serde_json::from_value(json!({ "map": map })).expect("parses");
    crate::helpers::codes_and_pointers(validate_decompose_request(&doc, limits))
}

fn assert_error(map: Value, code: ErrorCode, pointer: &str) {
    let errs = errors(map);
    assert!(
        errs.contains(&(code, pointer.to_string())),
        "expected {code} at {pointer}, got {errs:?}"
    );
}

fn world_geo(f: &FreeSpace) -> geo::MultiPolygon<f64> {
    use geo::Translate;
    let o = f.origin();
    f.to_geo().translate(o.x, o.y)
}

fn geo_polygon(c: &ConvexPolygon) -> geo::Polygon<f64> {
    geo::Polygon::new(
        geo::LineString::from(c.vertices().iter().map(|v| (v.x, v.y)).collect::<Vec<_>>()),
        vec![],
    )
}

/// A decomposition of `f` checked: cells convex and simple, inside the free space (no wall enters
/// one), their union the free space, and the overlap graph exactly the pairs that share area.
fn check(name: &str, f: &FreeSpace) {
    let d = decompose(f, &Default::default(), &Cancel::never()).expect("decomposes");
    let free = world_geo(f);
    assert!(free.is_valid(), "{name}: geo's validation disagrees");
    assert!((d.free_area - free.unsigned_area()).abs() <= 1e-12 * d.free_area);
    assert!(!d.cells.is_empty());
    for (k, c) in d.cells.iter().enumerate() {
        // convex, simple, no repeated or collinear vertices
        validate_polygon(c.vertices()).unwrap_or_else(|e| panic!("{name}: cell {k}: {e:?}"));
        // inside the free space: its centroid is, and no wall enters it deeper than the tolerance
        assert!(
            matches!(f.locate(&c.centroid()), Location::Free { .. }),
            "{name}: cell {k}'s centroid is not in the free space"
        );
        let tol = 1e-9 * f.extent();
        for w in f.walls().iter() {
            let (a, b) = (w.a + f.origin(), w.b + f.origin());
            let enters = c
                .clip_segment(&a, &b, tol)
                .is_some_and(|(t0, t1)| (t1 - t0) * (b - a).norm() > tol);
            assert!(!enters, "{name}: wall {a:?}–{b:?} enters cell {k}");
        }
        // and geo's boolean difference agrees (to its precision: it snaps to a grid)
        let outside = geo_polygon(c).difference(&free).unsigned_area();
        assert!(
            outside <= 1e-6 * c.area(),
            "{name}: cell {k} sticks out of the free space by {outside:e} m²"
        );
    }
    // the union is the free space
    let polys: Vec<Vec<[f64; 2]>> = d
        .cells
        .iter()
        .map(|c| c.vertices().iter().map(|v| [v.x, v.y]).collect())
        .collect();
    let union = union_area(&polys);
    let rel = (union - d.free_area).abs() / d.free_area;
    assert!(
        rel <= 1e-9,
        "{name}: union {union} vs free area {} (relative {rel:e})",
        d.free_area
    );
    // the overlap graph: exactly the pairs that intersect with area, with their areas
    for a in 0..d.cells.len() {
        for b in a + 1..d.cells.len() {
            let inter = d.cells[a]
                .intersection(&d.cells[b])
                .map_or(0.0, |i| i.area());
            let listed = d.overlaps.iter().find(|o| o.a == a && o.b == b);
            match listed {
                Some(o) => assert!((o.area - inter).abs() <= 1e-9 * inter, "{name}: {a}-{b}"),
                None => assert!(
                    inter <= 1e-9 * d.cells[a].area().min(d.cells[b].area()),
                    "{name}: cells {a} and {b} overlap by {inter} but are not listed"
                ),
            }
        }
    }
    // connected through positive-area overlaps, one component per polygon (a hole merged into
    // the boundary may cut a polygon in two)
    let mut seen = vec![false; d.cells.len()];
    let mut components = 0;
    for first in 0..d.cells.len() {
        if seen[first] {
            continue;
        }
        components += 1;
        let mut stack = vec![first];
        while let Some(c) = stack.pop() {
            if std::mem::replace(&mut seen[c], true) {
                continue;
            }
            for o in &d.overlaps {
                if o.a == c {
                    stack.push(o.b);
                } else if o.b == c {
                    stack.push(o.a);
                }
            }
        }
    }
    assert_eq!(
        components,
        f.polygons().len(),
        "{name}: the overlap graph has a component per polygon"
    );
    // every cell is a valid scenario cell
    let report = DecomposeReport::from(&d);
    for (k, cell) in report.cells.iter().enumerate() {
        let c = d.cells[k].centroid();
        let doc: ScenarioDoc = serde_json::from_value(json!({
            "cells": [cell],
            "segments": [{"control_points": [[c.x, c.y], [c.x, c.y]], "duration": 1.0}],
        }))
        .expect("scenario document");
        validate_scenario(&doc, &Limits::default(), "")
            .unwrap_or_else(|e| panic!("{name}: cell {k} is not a valid scenario cell: {e}"));
    }
}

#[test]
fn the_union_area_helper_is_right() {
    let a = vec![[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]];
    let b = vec![[1.0, 1.0], [3.0, 1.0], [3.0, 3.0], [1.0, 3.0]];
    assert!((union_area(&[a, b]) - 7.0).abs() < 1e-12);
}

#[test]
fn corridor_with_a_pillar() {
    check("corridor", &space(maps::corridor()));
}

#[test]
fn u_turn() {
    check("u_turn", &space(maps::u_turn()));
}

#[test]
fn room_with_twenty_pillars() {
    check("room", &space(maps::room_with_pillars()));
}

#[test]
fn maze() {
    check("maze", &space(maps::maze()));
}

#[test]
fn a_corridor_around_a_pillar_is_a_few_large_cells() {
    let d = decompose(
        &space(maps::corridor()),
        &Default::default(),
        &Cancel::never(),
    )
    .unwrap();
    assert!(d.cells.len() <= 6, "{} cells", d.cells.len());
    // the four strips around the pillar: every cell is at least 4 × 1.5 m
    assert!(d.cells.iter().all(|c| c.area() >= 6.0 - 1e-9));
    // the U-turn is its three arms
    let d = decompose(
        &space(maps::u_turn()),
        &Default::default(),
        &Cancel::never(),
    )
    .unwrap();
    assert_eq!(d.cells.len(), 3);
}

#[test]
fn every_map_form_gives_the_same_cells() {
    let rings = decompose(
        &space(maps::corridor()),
        &Default::default(),
        &Cancel::never(),
    )
    .unwrap();
    let geojson = decompose(
        &space(maps::corridor_geojson()),
        &Default::default(),
        &Cancel::never(),
    )
    .unwrap();
    let feature = decompose(
        &space(json!({"type": "Feature", "properties": {"name": "corridor"}, "geometry": maps::corridor_geojson()})),
        &Default::default(),
        &Cancel::never(),
    )
    .unwrap();
    let area = |d: &splinetrack_core::geometry::Decomposition| -> Vec<f64> {
        d.cells.iter().map(|c| (c.area() * 1e9).round()).collect()
    };
    assert_eq!(area(&rings), area(&geojson));
    assert_eq!(area(&rings), area(&feature));
    assert_eq!(
        rings,
        decompose(
            &space(maps::corridor()),
            &Default::default(),
            &Cancel::never()
        )
        .unwrap()
    );
}

#[test]
fn a_multipolygon_and_an_island_in_a_hole() {
    let mp = json!({"type": "MultiPolygon", "coordinates": [
        [[[0,0],[4,0],[4,4],[0,4],[0,0]], [[1,1],[1,3],[3,3],[3,1],[1,1]]],
        [[[1.5,1.5],[2.5,1.5],[2.5,2.5],[1.5,2.5],[1.5,1.5]]],
        [[[10,0],[12,0],[12,2],[10,2],[10,0]]]
    ]});
    let f = space(mp);
    assert!((f.area() - (16.0 - 4.0 + 1.0 + 4.0)).abs() < 1e-12);
    let d = decompose(&f, &Default::default(), &Cancel::never()).unwrap();
    let polys: Vec<Vec<[f64; 2]>> = d
        .cells
        .iter()
        .map(|c| c.vertices().iter().map(|v| [v.x, v.y]).collect())
        .collect();
    assert!((union_area(&polys) - d.free_area).abs() <= 1e-9 * d.free_area);
    let free = world_geo(&f);
    for c in &d.cells {
        assert!(geo_polygon(c).difference(&free).unsigned_area() <= 1e-6 * c.area());
    }
}

#[test]
fn a_large_round_room_keeps_cells_small_enough() {
    // 2000-gon: the cells must respect the wall limit of scenarios
    let n = 2000;
    let ring: Vec<[f64; 2]> = (0..n)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / n as f64;
            [20.0 * t.cos(), 20.0 * t.sin()]
        })
        .collect();
    let f = space(json!({"boundary": ring, "holes": [[[-1,-1],[1,-1],[1,1],[-1,1]]]}));
    let d = decompose(&f, &Default::default(), &Cancel::never()).unwrap();
    let settings = splinetrack_core::geometry::DecomposeSettings::default();
    assert!(d
        .cells
        .iter()
        .all(|c| c.len() <= settings.max_cell_vertices));
    let polys: Vec<Vec<[f64; 2]>> = d
        .cells
        .iter()
        .map(|c| c.vertices().iter().map(|v| [v.x, v.y]).collect())
        .collect();
    let rel = (union_area(&polys) - d.free_area).abs() / d.free_area;
    assert!(rel <= 1e-9, "relative {rel:e}");
}

#[test]
fn far_from_the_origin() {
    // the same corridor at UTM-like coordinates
    let shift = |ring: &[[f64; 2]]| -> Vec<[f64; 2]> {
        ring.iter()
            .map(|p| [p[0] + 512_345.0, p[1] + 5_123_456.0])
            .collect()
    };
    let f = space(json!({
        "boundary": shift(&[[0.0,0.0],[10.0,0.0],[10.0,4.0],[0.0,4.0]]),
        "holes": [shift(&[[4.0,1.5],[6.0,1.5],[6.0,2.5],[4.0,2.5]])]
    }));
    let d = decompose(&f, &Default::default(), &Cancel::never()).unwrap();
    for c in &d.cells {
        validate_polygon(c.vertices()).unwrap();
    }
    assert!((d.free_area - 38.0).abs() < 1e-6);
}

// ---- invalid maps: each class its code and pointer

#[test]
fn a_self_intersecting_boundary() {
    assert_error(
        json!({"boundary": [[0,0],[4,4],[4,0],[0,1]]}),
        ErrorCode::SelfIntersecting,
        "/map/boundary/3",
    );
    // GeoJSON: the pointer runs into `coordinates`
    assert_error(
        json!({"type": "Polygon", "coordinates": [[[0,0],[4,4],[4,0],[0,1],[0,0]]]}),
        ErrorCode::SelfIntersecting,
        "/map/coordinates/0/3",
    );
}

#[test]
fn a_hole_outside_the_boundary() {
    assert_error(
        json!({"boundary": [[0,0],[10,0],[10,4],[0,4]], "holes": [[[14,1],[16,1],[16,2],[14,2]]]}),
        ErrorCode::HoleOutside,
        "/map/holes/0",
    );
}

#[test]
fn a_hole_crossing_the_boundary_is_merged_into_it_one_touching_at_a_point_refused() {
    let doc: DecomposeRequestDoc = serde_json::from_value(json!({"map":
        {"boundary": [[0,0],[10,0],[10,4],[0,4]], "holes": [[[8,1],[12,1],[12,2],[8,2]]]}}))
    .unwrap();
    let m = validate_decompose_request(&doc, &Limits::default()).unwrap();
    assert!((m.space.area() - (40.0 - 2.0)).abs() < 1e-9);
    assert_eq!(
        serde_json::to_value(&m.notes.merged).unwrap(),
        json!([{"into": "boundary", "rings": ["/map/boundary", "/map/holes/0"]}])
    );
    check("merged into the boundary", &m.space);
    // touching at a vertex only: the merged outline would touch itself at that point, which is
    // not a valid free space, so the map is refused with the pointer as before
    let errs = errors(
        json!({"boundary": [[0,0],[10,0],[10,4],[0,4]], "holes": [[[10,2],[9,3],[8,2],[9,1]]]}),
    );
    assert!(
        errs.iter()
            .any(|(c, p)| *c == ErrorCode::RingsIntersect && p.starts_with("/map/holes/0")),
        "{errs:?}"
    );
}

#[test]
fn overlapping_holes_are_merged_and_overlapping_polygons_refused() {
    // a hole inside another is merged into it, and the answer says so
    let doc: DecomposeRequestDoc = serde_json::from_value(json!({"map": {
        "boundary": [[0,0],[10,0],[10,4],[0,4]], "holes": [
            [[2,1],[8,1],[8,3],[2,3]], [[3,1.5],[4,1.5],[4,2.5],[3,2.5]]]}}))
    .unwrap();
    let m = validate_decompose_request(&doc, &Limits::default()).unwrap();
    assert!((m.space.area() - (40.0 - 12.0)).abs() < 1e-9);
    assert_eq!(
        serde_json::to_value(&m.notes.merged).unwrap(),
        json!([{"into": "hole", "rings": ["/map/holes/0", "/map/holes/1"]}])
    );
    assert_error(
        json!({"type": "MultiPolygon", "coordinates": [
            [[[0,0],[10,0],[10,4],[0,4],[0,0]]],
            [[[1,1],[2,1],[2,2],[1,2],[1,1]]]]}),
        ErrorCode::OverlappingRings,
        "/map/coordinates/1/0",
    );
}

#[test]
fn zero_area_spikes_repeats_and_too_few_vertices() {
    assert_error(
        json!({"boundary": [[0,0],[1,1],[2,2]]}),
        ErrorCode::Degenerate,
        "/map/boundary",
    );
    // a spike: out to (12, 2) and back along the same line
    let errs =
        errors(json!({"boundary": [[0,0],[10,0],[10,2],[12,2],[10,2.0000000000001],[10,4],[0,4]]}));
    assert!(
        errs.iter()
            .any(|(c, _)| *c == ErrorCode::Degenerate || *c == ErrorCode::RepeatedVertex),
        "{errs:?}"
    );
    assert_error(
        json!({"boundary": [[0,0],[10,0],[10,4],[12,2],[10,4],[0,4]]}),
        ErrorCode::Degenerate,
        "/map/boundary/3",
    );
    assert_error(
        json!({"boundary": [[0,0],[10,0],[10,1e-12],[10,4],[0,4]]}),
        ErrorCode::RepeatedVertex,
        "/map/boundary/2",
    );
    assert_error(
        json!({"boundary": [[0,0],[10,0],[0,0]]}),
        ErrorCode::TooSmall,
        "/map/boundary",
    );
    // exact repeats and the closing position are dropped silently
    assert!(errors(json!({"boundary": [[0,0],[10,0],[10,0],[10,4],[0,4],[0,0]]})).is_empty());
}

#[test]
fn bad_numbers_and_positions() {
    let doc = DecomposeRequestDoc {
        map: serde_json::from_value(json!({"boundary": [[0,0],[10,0],[10,4],[0,4]]})).unwrap(),
    };
    let mut bad = doc.clone();
    if let splinetrack_documents::MapDoc::Rings(r) = &mut bad.map {
        r.boundary[1][0] = f64::NAN;
    }
    let errs = validate_decompose_request(&bad, &Limits::default()).unwrap_err();
    assert_eq!(errs.errors()[0].code, ErrorCode::NonFinite);
    assert_eq!(errs.errors()[0].pointer, "/map/boundary/1/0");
    assert_error(
        json!({"boundary": [[0,0,1],[10,0],[10,4],[0,4]]}),
        ErrorCode::DimensionMismatch,
        "/map/boundary/0",
    );
    assert_error(
        json!({"boundary": [[0,0],[1e13,0],[10,4],[0,4]]}),
        ErrorCode::OutOfRange,
        "/map/boundary/1/0",
    );
    assert_error(
        json!({"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [[[0,0],[4,4],[4,0],[0,1]]]}}),
        ErrorCode::SelfIntersecting,
        "/map/geometry/coordinates/0/3",
    );
}

#[test]
fn sizes_over_the_limits() {
    let limits = Limits {
        max_map_vertices: 6,
        max_map_holes: 0,
        ..Limits::default()
    };
    let errs = errors_with(maps::corridor(), &limits);
    assert!(
        errs.contains(&(ErrorCode::TooLarge, "/map".into())),
        "{errs:?}"
    );
    assert_eq!(errs.len(), 2);
}

#[test]
fn malformed_maps_name_what_is_wrong() {
    let parse = |v: Value| {
        splinetrack_documents::parse_document::<DecomposeRequestDoc>(v.to_string().as_bytes())
            .unwrap_err()
    };
    let e = splinetrack_documents::parse_document::<DecomposeRequestDoc>(
        br#"{"map": {"type": "Point", "coordinates": [0, 0]}}"#,
    )
    .unwrap_err();
    assert_eq!(e.pointer, "/map/type");
    assert!(e.message.contains("Point"), "{}", e.message);
    let e = parse(json!({"map": {"rings": []}}));
    assert_eq!(e.pointer, "/map/rings");
    let e = parse(json!({"map": {}}));
    assert!(e.message.contains("GeoJSON"), "{}", e.message);
    // (`json!` writes keys in order: `coordinates` comes before `type`)
    let e = parse(json!({"map": {"type": "Polygon", "coordinates": [[[0, "a"]]]}}));
    assert_eq!(e.pointer, "/map/coordinates/0/0/1");
    let e = parse(
        json!({"map": {"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [[[0, "a"]]]}}}),
    );
    assert_eq!(e.pointer, "/map/geometry/coordinates/0/0/1");
    let e = parse(json!({"map": {"type": "Polygon", "coordinates": [[0, 0]]}}));
    assert_eq!(e.pointer, "/map/coordinates/0/0");
    // the depth of the numbers and the type disagree: where, when the type came first; else the map
    let first = |body: &str| {
        splinetrack_documents::parse_document::<DecomposeRequestDoc>(body.as_bytes()).unwrap_err()
    };
    let e =
        first(r#"{"map": {"type": "MultiPolygon", "coordinates": [[[0, 0], [1, 0], [1, 1]]]}}"#);
    assert_eq!(e.pointer, "/map/coordinates/0/0/0");
    let e =
        first(r#"{"map": {"coordinates": [[[0, 0], [1, 0], [1, 1]]], "type": "MultiPolygon"}}"#);
    assert_eq!(e.pointer, "/map");
    assert!(e.message.contains("MultiPolygon"), "{}", e.message);
    let e = parse(json!({"map": {"boundary": [[0, 0]], "extra": 1}}));
    assert_eq!(e.pointer, "/map/extra");
    assert!(e.message.contains("extra"), "{}", e.message);
}

#[test]
fn all_errors_of_a_map_are_reported_together() {
    let errs = errors(json!({"boundary": [[0,0],[10,0],[10,4],[0,4]], "holes": [
        [[14,1],[16,1],[16,2],[14,2]], [[20,1],[21,1],[21,2],[20,2]]]}));
    assert_eq!(errs.len(), 2, "{errs:?}");
    let _ = P2::zeros();
}

// ---- random maps: never a panic; every valid one decomposes with the properties above

fn star(rng: &mut impl rand::Rng, cx: f64, cy: f64, r: f64, n: usize) -> Vec<[f64; 2]> {
    let mut angles: Vec<f64> = (0..n)
        .map(|k| (k as f64 + rng.random_range(0.1..0.9)) * std::f64::consts::TAU / n as f64)
        .collect();
    angles.sort_by(f64::total_cmp);
    angles
        .iter()
        .map(|a| {
            let rr = r * rng.random_range(0.4..1.0);
            [cx + rr * a.cos(), cy + rr * a.sin()]
        })
        .collect()
}

#[test]
fn random_star_rooms_with_random_obstacles() {
    use rand::{Rng, SeedableRng};
    let mut valid = 0;
    for seed in 0..40u64 {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let n = rng.random_range(5..40);
        let boundary = star(&mut rng, 0.0, 0.0, 10.0, n);
        let holes: Vec<Vec<[f64; 2]>> = (0..rng.random_range(0..8))
            .map(|_| {
                let (x, y) = (rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0));
                let k = rng.random_range(3..9);
                let r = rng.random_range(0.3..1.5);
                star(&mut rng, x, y, r, k)
            })
            .collect();
        let map = json!({"boundary": boundary, "holes": holes});
        let doc: DecomposeRequestDoc = serde_json::from_value(json!({ "map": map })).unwrap();
        match validate_decompose_request(&doc, &Limits::default()).map(|m| m.space) {
            Ok(f) => {
                valid += 1;
                check(&format!("seed {seed}"), &f);
            }
            Err(e) => assert!(!e.errors().is_empty()),
        }
    }
    assert!(valid >= 10, "only {valid} valid random maps");
}

#[test]
fn random_point_soups_are_refused_or_decomposed_never_a_panic() {
    use rand::{Rng, SeedableRng};
    let (mut decomposed, mut refused) = (0, 0);
    for seed in 0..200u64 {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let ring: Vec<[f64; 2]> = (0..rng.random_range(3..9))
            .map(|_| {
                [
                    rng.random_range(0.0..4.0_f64).round(),
                    rng.random_range(0.0..4.0_f64).round(),
                ]
            })
            .collect();
        let hole: Vec<[f64; 2]> = (0..rng.random_range(0..5))
            .map(|_| {
                [
                    rng.random_range(0.0..4.0_f64).round(),
                    rng.random_range(0.0..4.0_f64).round(),
                ]
            })
            .collect();
        let holes = if hole.is_empty() { vec![] } else { vec![hole] };
        let doc: DecomposeRequestDoc =
            serde_json::from_value(json!({"map": {"boundary": ring, "holes": holes}})).unwrap();
        match validate_decompose_request(&doc, &Limits::default()).map(|m| m.space) {
            Ok(f) => {
                check(&format!("soup {seed}"), &f);
                decomposed += 1;
            }
            Err(e) => {
                assert!(!e.errors().is_empty(), "soup {seed}: a refusal says why");
                refused += 1;
            }
        }
    }
    // both branches are exercised, so the test checks decompositions and refusals alike
    assert!(
        decomposed >= 10,
        "only {decomposed} of 200 soups decomposed"
    );
    assert!(refused >= 20, "only {refused} of 200 soups refused");
}
