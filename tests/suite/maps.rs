//! Maps that fleets already have: obstacles touching each other or the wall (merged and
//! reported), frames (echoed; geographic coordinates refused), and ROS occupancy grids (read with
//! map_server's thresholds, every decomposition cell inside the grid's free cells, tested cell by
//! cell against the raster; bad grids refused with pointers).

use base64::Engine;
use serde_json::{json, Value};

use crate::helpers::*;
use splinetrack_core::cancel::Cancel;
use splinetrack_core::error::ErrorCode;
use splinetrack_core::geometry::{decompose, ConvexPolygon, P2};
use splinetrack_core::Limits;
use splinetrack_documents::{validate_decompose_request, DecomposeRequestDoc};

// ---- grids made here

/// A raster, top row first, of map_server grey values: 254 free, 0 occupied, 205 unknown.
#[derive(Clone)]
struct Raster {
    w: usize,
    h: usize,
    px: Vec<u8>,
}

const FREE: u8 = 254;
const WALL: u8 = 0;
const UNKNOWN: u8 = 205;

impl Raster {
    fn new(w: usize, h: usize, v: u8) -> Raster {
        Raster {
            w,
            h,
            px: vec![v; w * h],
        }
    }

    /// Fills cells `[i0, i1) × [j0, j1)`, rows `j` counted from the bottom (as the grid's y).
    fn fill(&mut self, i0: usize, j0: usize, i1: usize, j1: usize, v: u8) {
        for j in j0..j1 {
            for i in i0..i1 {
                let row = self.h - 1 - j;
                self.px[row * self.w + i] = v;
            }
        }
    }

    /// The value of cell `(i, j)`, `j` from the bottom.
    fn at(&self, i: usize, j: usize) -> u8 {
        self.px[(self.h - 1 - j) * self.w + i]
    }

    fn pgm(&self) -> Vec<u8> {
        let mut out = format!("P5\n# made in the test\n{} {}\n255\n", self.w, self.h).into_bytes();
        out.extend(&self.px);
        out
    }

    fn png(&self) -> Vec<u8> {
        let mut out = Vec::new();
        let mut e = png::Encoder::new(&mut out, self.w as u32, self.h as u32);
        e.set_color(png::ColorType::Grayscale);
        e.set_depth(png::BitDepth::Eight);
        let mut writer = e.write_header().unwrap();
        writer.write_image_data(&self.px).unwrap();
        writer.finish().unwrap();
        out
    }

    fn inverted(&self) -> Raster {
        Raster {
            px: self.px.iter().map(|v| 255 - v).collect(),
            ..self.clone()
        }
    }
}

fn b64(bytes: &[u8]) -> String {
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

fn grid_map(image: &[u8], resolution: f64, origin: [f64; 3]) -> Value {
    json!({"occupancy_grid": {"image": b64(image), "resolution": resolution, "origin": origin}})
}

/// A 20 m × 10 m warehouse at 0.1 m: an unknown border 5 cells wide, outer walls 2 cells thick,
/// four shelving racks (1 m deep, 6 m long) in a row with 2 m aisles, one pair touching.
fn warehouse() -> Raster {
    let (w, h) = (200, 100);
    let mut r = Raster::new(w, h, UNKNOWN);
    r.fill(5, 5, w - 5, h - 5, WALL);
    r.fill(7, 7, w - 7, h - 7, FREE);
    for x in [30usize, 60, 70, 110] {
        r.fill(x, 25, x + 10, 85, WALL);
    }
    r
}

/// Every decomposition cell lies in the grid's free cells: tested against each non-free pixel
/// (a square of side `res`, turned by `yaw` about `origin`) the cell's bounding box reaches,
/// skipping those that lie beyond one of the cell's edges and computing the overlap of the others.
fn assert_cells_in_raster(cells: &[ConvexPolygon], r: &Raster, res: f64, origin: [f64; 3]) {
    let (s, c) = origin[2].sin_cos();
    let world = |x: f64, y: f64| {
        let (u, v) = (x * res, y * res);
        P2::new(origin[0] + c * u - s * v, origin[1] + s * u + c * v)
    };
    let local = |p: &P2| {
        let (dx, dy) = (p.x - origin[0], p.y - origin[1]);
        ((c * dx + s * dy) / res, (-s * dx + c * dy) / res)
    };
    for (k, cell) in cells.iter().enumerate() {
        let (mut lo, mut hi) = ((f64::MAX, f64::MAX), (f64::MIN, f64::MIN));
        for v in cell.vertices() {
            let (x, y) = local(v);
            lo = (lo.0.min(x), lo.1.min(y));
            hi = (hi.0.max(x), hi.1.max(y));
        }
        let i0 = lo.0.floor().max(0.0) as usize;
        let j0 = lo.1.floor().max(0.0) as usize;
        let i1 = (hi.0.ceil() as usize).min(r.w);
        let j1 = (hi.1.ceil() as usize).min(r.h);
        assert!(
            lo.0 >= -1e-9
                && lo.1 >= -1e-9
                && hi.0 <= r.w as f64 + 1e-9
                && hi.1 <= r.h as f64 + 1e-9,
            "cell {k} leaves the grid"
        );
        // the cell's edges as half-planes `n · p ≤ c` (grid coordinates), to skip at once the
        // pixels that lie beyond one of them (the exact overlap is computed for the others)
        let local_vertices: Vec<(f64, f64)> = cell.vertices().iter().map(local).collect();
        let centre = local_vertices
            .iter()
            .fold((0.0, 0.0), |a, v| (a.0 + v.0, a.1 + v.1));
        let centre = (
            centre.0 / local_vertices.len() as f64,
            centre.1 / local_vertices.len() as f64,
        );
        let edges: Vec<((f64, f64), f64)> = (0..local_vertices.len())
            .map(|e| {
                let (a, b) = (
                    local_vertices[e],
                    local_vertices[(e + 1) % local_vertices.len()],
                );
                let mut n = (b.1 - a.1, a.0 - b.0);
                let len = n.0.hypot(n.1);
                n = (n.0 / len, n.1 / len);
                let mut c = n.0 * a.0 + n.1 * a.1;
                if n.0 * centre.0 + n.1 * centre.1 > c {
                    n = (-n.0, -n.1);
                    c = -c;
                }
                (n, c)
            })
            .collect();
        for j in j0..j1 {
            for i in i0..i1 {
                if r.at(i, j) == FREE {
                    continue;
                }
                let (i, j) = (i as f64, j as f64);
                let beyond = edges.iter().any(|&(n, c)| {
                    [(i, j), (i + 1.0, j), (i, j + 1.0), (i + 1.0, j + 1.0)]
                        .iter()
                        .all(|p| n.0 * p.0 + n.1 * p.1 >= c - 1e-9)
                });
                if beyond {
                    continue;
                }
                let square = ConvexPolygon::new(vec![
                    world(i, j),
                    world(i + 1.0, j),
                    world(i + 1.0, j + 1.0),
                    world(i, j + 1.0),
                ])
                .unwrap();
                let overlap = cell.intersection(&square).map_or(0.0, |p| p.area());
                assert!(
                    overlap <= 1e-9 * res * res,
                    "cell {k} covers {overlap} m² of the non-free cell ({i}, {j})"
                );
            }
        }
    }
}

fn cells_of(answer: &Value) -> Vec<ConvexPolygon> {
    answer["cells"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            ConvexPolygon::new(
                c["vertices"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| P2::new(v[0].as_f64().unwrap(), v[1].as_f64().unwrap()))
                    .collect(),
            )
            .unwrap()
        })
        .collect()
}

fn validate(
    map: Value,
) -> Result<splinetrack_documents::MapInput, splinetrack_core::error::Invalid> {
    validate_with(map, &Limits::default())
}

fn validate_with(
    map: Value,
    limits: &Limits,
) -> Result<splinetrack_documents::MapInput, splinetrack_core::error::Invalid> {
    let doc: DecomposeRequestDoc = serde_json::from_value(json!({ "map": map })).expect("parses");
    validate_decompose_request(&doc, limits)
}

fn refused(map: Value, code: ErrorCode, pointer: &str) {
    let errs = codes_and_pointers(validate(map));
    assert!(
        errs.contains(&(code, pointer.to_string())),
        "expected {code} at {pointer}, got {errs:?}"
    );
}

// ---- touching obstacles

#[tokio::test]
async fn racks_touching_each_other_and_the_wall_are_planned_around_with_the_merge_reported() {
    let app = spawn().await;
    let map = json!({
        "boundary": [[0, 0], [20, 0], [20, 10], [0, 10]],
        "holes": [
            [[4, 2], [6, 2], [6, 8], [4, 8]],
            [[6, 2], [8, 2], [8, 8], [6, 8]],   // shares an edge with the first
            [[12, -1], [14, -1], [14, 6], [12, 6]], // through the bottom wall
        ],
        "frame": "hall-3/map"
    });
    let (status, d) = json_of(app.post("/v1/decompose", &json!({ "map": map })).await).await;
    assert_eq!(status, 200, "{d}");
    assert_eq!(d["map"]["frame"], "hall-3/map");
    assert_eq!(
        d["map"]["merged"],
        json!([
            {"into": "boundary", "rings": ["/map/boundary", "/map/holes/2"]},
            {"into": "hole", "rings": ["/map/holes/0", "/map/holes/1"]},
        ]),
        "{}",
        d["map"]
    );
    let free = 200.0 - 24.0 - 12.0;
    assert!(
        (d["free_area"].as_f64().unwrap() - free).abs() < 1e-9,
        "{d}"
    );
    // no cell covers a rack
    let racks = [
        ConvexPolygon::rectangle(P2::new(4.0, 2.0), P2::new(8.0, 8.0)),
        ConvexPolygon::rectangle(P2::new(12.0, 0.0), P2::new(14.0, 6.0)),
    ];
    for c in cells_of(&d) {
        for r in &racks {
            assert!(c.intersection(r).map_or(0.0, |p| p.area()) < 1e-9);
        }
    }
    let req = json!({"map": map, "start": [1, 1], "goal": [19, 1], "speed": 1.0,
        "parameters": {"clearance": 0.1}});
    let (status, plan) = json_of(app.post("/v1/plan", &req).await).await;
    assert_eq!(status, 200, "{plan}");
    assert_eq!(plan["result"]["status"], "certified", "{}", plan["result"]);
    assert_eq!(plan["map"]["merged"], d["map"]["merged"]);
    assert_eq!(plan["map"]["frame"], "hall-3/map");
    // the same map in another frame is not answered from the plan cache of the first
    let mut other = req.clone();
    other["map"]["frame"] = json!("hall-4/map");
    let (_, again) = json_of(app.post("/v1/plan", &other).await).await;
    assert_eq!(again["map"]["frame"], "hall-4/map");
    assert_statuses_declared(&app).await;
}

#[test]
fn truly_invalid_rings_are_still_refused_with_pointers() {
    refused(
        json!({"boundary": [[0, 0], [4, 0], [4, 4], [2, -1], [0, 4]]}),
        ErrorCode::SelfIntersecting,
        "/map/boundary/3",
    );
    refused(
        json!({"boundary": [[0, 0], [10, 0], [10, 4], [0, 4]],
               "holes": [[[1, 1], [2, 2], [3, 3]]]}),
        ErrorCode::Degenerate,
        "/map/holes/0",
    );
}

// ---- frames

#[test]
fn geographic_coordinates_are_refused_and_frames_are_bounded() {
    let lon_lat = json!([[
        [13.4050, 52.5200],
        [13.40501, 52.5200],
        [13.40501, 52.52001],
        [13.4050, 52.52001],
        [13.4050, 52.5200]
    ]]);
    refused(
        json!({"type": "Polygon", "coordinates": lon_lat}),
        ErrorCode::GeographicCoordinates,
        "/map/coordinates",
    );
    let metres = json!([[[0, 0], [10, 0], [10, 4], [0, 4], [0, 0]]]);
    for name in [
        "urn:ogc:def:crs:OGC:1.3:CRS84",
        "EPSG:4326",
        "urn:ogc:def:crs:EPSG::4258",
    ] {
        refused(
            json!({"type": "Polygon", "coordinates": metres,
                   "crs": {"type": "name", "properties": {"name": name}}}),
            ErrorCode::GeographicCoordinates,
            "/map/crs",
        );
    }
    // a crs is an object, or null for none; of any other type it is not of the document's shape
    for crs in [json!([null, null]), json!("EPSG:4326"), json!(4326)] {
        let doc = json!({"map": {"type": "Polygon", "coordinates": metres, "crs": crs}});
        assert!(
            serde_json::from_value::<DecomposeRequestDoc>(doc).is_err(),
            "{crs}"
        );
    }
    assert!(validate(json!({"type": "Polygon", "coordinates": metres, "crs": null})).is_ok());
    // a null frame is no frame, in every form of map (the schema allows it)
    for map in [
        json!({"type": "Polygon", "coordinates": metres, "frame": null}),
        json!({"boundary": [[0, 0], [10, 0], [10, 4], [0, 4]], "frame": null}),
    ] {
        assert_eq!(validate(map).unwrap().notes.frame, None);
    }
    // a projected system is metres: accepted, and the frame echoed
    let utm = validate(
        json!({"type": "Polygon", "coordinates": metres, "frame": "utm33n",
        "crs": {"type": "name", "properties": {"name": "EPSG:32633"}}}),
    )
    .unwrap();
    assert_eq!(utm.notes.frame.as_deref(), Some("utm33n"));
    // a small map away from the lon/lat range is metres too
    assert!(
        validate(json!({"boundary": [[200, 0], [200.5, 0], [200.5, 0.5], [200, 0.5]]})).is_ok()
    );
    refused(
        json!({"boundary": [[0, 0], [1, 0], [1, 1]], "frame": "x".repeat(129)}),
        ErrorCode::OutOfRange,
        "/map/frame",
    );
}

// ---- occupancy grids

#[tokio::test]
async fn a_warehouse_grid_with_an_unknown_border_is_decomposed_inside_its_free_cells() {
    let app = spawn().await;
    let r = warehouse();
    let mut map = grid_map(&r.pgm(), 0.1, [-1.0, -0.5, 0.0]);
    map["frame"] = json!("warehouse");
    let (status, d) = json_of(app.post("/v1/decompose", &json!({ "map": map })).await).await;
    assert_eq!(status, 200, "{d}");
    let g = &d["map"]["grid"];
    assert_eq!(
        (g["width"].as_u64(), g["height"].as_u64()),
        (Some(200), Some(100))
    );
    assert_eq!(d["map"]["frame"], "warehouse");
    // racks at x = 60 and 70 cells touch (60..70, 70..80): three obstacles, one outline
    assert_eq!(g["traced_vertices"], 4 + 3 * 4, "{g}");
    assert_eq!(g["ignored_count"], 0);
    let free_cells = r.px.iter().filter(|v| **v == FREE).count() as f64;
    assert!(
        (d["free_area"].as_f64().unwrap() - free_cells * 0.01).abs() < 1e-6,
        "{d}"
    );
    assert_cells_in_raster(&cells_of(&d), &r, 0.1, [-1.0, -0.5, 0.0]);
    // the same grid as a PNG, and inverted with negate, reads the same
    let png = grid_map(&r.png(), 0.1, [-1.0, -0.5, 0.0]);
    let (_, p) = json_of(app.post("/v1/decompose", &json!({ "map": png })).await).await;
    assert_eq!(p["free_area"], d["free_area"]);
    let mut neg = grid_map(&r.inverted().pgm(), 0.1, [-1.0, -0.5, 0.0]);
    neg["occupancy_grid"]["negate"] = json!(true);
    let (_, n) = json_of(app.post("/v1/decompose", &json!({ "map": neg })).await).await;
    assert_eq!(n["free_area"], d["free_area"], "{n}");
    // the plan across the aisles is certified
    let req = json!({"map": map, "start": [0.5, 0.5], "goal": [17.0, 8.0], "speed": 1.0,
        "parameters": {"clearance": 0.1}});
    let (status, plan) = json_of(app.post("/v1/plan", &req).await).await;
    assert_eq!(status, 200, "{plan}");
    assert_eq!(plan["result"]["status"], "certified", "{}", plan["result"]);
    assert_eq!(plan["map"]["frame"], "warehouse");
    assert_statuses_declared(&app).await;
}

#[test]
fn a_rotated_origin_turns_the_grid_about_it() {
    let r = warehouse();
    let origin = [3.0, -2.0, 0.5];
    let m = validate(grid_map(&r.pgm(), 0.1, origin)).unwrap();
    let flat = validate(grid_map(&r.pgm(), 0.1, [0.0, 0.0, 0.0])).unwrap();
    assert!((m.space.area() - flat.space.area()).abs() < 1e-9 * flat.space.area());
    let d = decompose(&m.space, &Default::default(), &Cancel::never()).unwrap();
    assert_cells_in_raster(&d.cells, &r, 0.1, origin);
    // the grid's first free cell, (7, 7), lies where the rotation puts it
    let (s, c) = 0.5f64.sin_cos();
    let (u, v) = (0.75, 0.75);
    let p = P2::new(3.0 + c * u - s * v, -2.0 + s * u + c * v);
    assert!(matches!(
        m.space.locate(&p),
        splinetrack_core::geometry::Location::Free { .. }
    ));
}

#[test]
fn a_polygon_map_rasterized_and_read_back_decomposes_inside_the_original_free_space() {
    // a 12 m × 6 m room with a pillar, an L-shaped obstacle and a rack turned by 45°, at 0.05 m;
    // a cell is free when its square lies in the free space (meets no obstacle)
    let res = 0.05;
    let d45 = |x: f64, y: f64, r: f64| {
        ConvexPolygon::new(vec![
            P2::new(x + r, y),
            P2::new(x, y + r),
            P2::new(x - r, y),
            P2::new(x, y - r),
        ])
        .unwrap()
    };
    let holes = [
        ConvexPolygon::rectangle(P2::new(3.0, 2.0), P2::new(4.0, 3.5)),
        ConvexPolygon::rectangle(P2::new(7.0, 1.0), P2::new(7.5, 5.0)),
        ConvexPolygon::rectangle(P2::new(7.5, 4.5), P2::new(10.0, 5.0)),
        d45(10.0, 2.0, 0.8),
    ];
    let (w, h) = (240, 120);
    let mut r = Raster::new(w, h, FREE);
    for j in 0..h {
        for i in 0..w {
            let (x, y) = (i as f64 * res, j as f64 * res);
            let square = ConvexPolygon::rectangle(P2::new(x, y), P2::new(x + res, y + res));
            if holes
                .iter()
                .any(|o| o.intersection(&square).is_some_and(|p| p.area() > 1e-12))
            {
                r.fill(i, j, i + 1, j + 1, WALL);
            }
        }
    }
    let m = validate(grid_map(&r.pgm(), res, [0.0, 0.0, 0.0])).unwrap();
    // the rack's staircase outline is simplified, within one cell
    let g = m.notes.grid.as_ref().unwrap();
    assert!(g.simplified && g.vertices < g.traced_vertices / 2, "{g:?}");
    let d = decompose(&m.space, &Default::default(), &Cancel::never()).unwrap();
    assert_cells_in_raster(&d.cells, &r, res, [0.0, 0.0, 0.0]);
    let room = ConvexPolygon::rectangle(P2::zeros(), P2::new(12.0, 6.0));
    for (k, c) in d.cells.iter().enumerate() {
        assert!(room.contains_polygon(c, 1e-9), "cell {k} leaves the room");
        for o in &holes {
            assert!(
                c.intersection(o).map_or(0.0, |p| p.area()) < 1e-9,
                "cell {k} covers an obstacle"
            );
        }
    }
    // the free space lost to rasterizing and simplifying is a strip about a cell wide around the
    // turned rack
    let free = 72.0 - 1.5 - 2.0 - 1.25 - 1.28;
    assert!(
        d.free_area < free && d.free_area > free - 4.0 * 1.6 * std::f64::consts::SQRT_2 * res,
        "{}",
        d.free_area
    );
}

#[tokio::test]
async fn routes_planned_on_a_rasterized_map_are_certified() {
    let app = spawn().await;
    let res = 0.1;
    let mut r = Raster::new(100, 40, FREE);
    r.fill(40, 15, 60, 25, WALL); // the corridor's pillar, 2 m × 1 m
    let map = grid_map(&r.png(), res, [0.0, 0.0, 0.0]);
    let req = json!({"map": map, "start": [1.0, 1.0], "goal": [9.0, 3.0], "speed": 1.0,
        "parameters": {"clearance": 0.1}});
    let (status, plan) = json_of(app.post("/v1/plan", &req).await).await;
    assert_eq!(status, 200, "{plan}");
    assert_eq!(plan["result"]["status"], "certified", "{}", plan["result"]);
    let scenario = &plan["scenario"];
    let (status, solved) = json_of(app.post("/v1/scenarios", scenario).await).await;
    assert_eq!(status, 200, "{solved}");
    assert_eq!(solved["status"], "certified");
    // every cell of the route lies in the grid's free cells
    assert_cells_in_raster(&cells_of(scenario), &r, res, [0.0, 0.0, 0.0]);
}

#[test]
fn the_component_holding_the_start_or_the_largest_is_used_and_the_others_named() {
    // two rooms split by a wall, the left one larger, and an unknown pocket
    let mut r = Raster::new(60, 20, FREE);
    r.fill(35, 0, 37, 20, WALL);
    r.fill(5, 5, 8, 8, UNKNOWN);
    let m = validate(grid_map(&r.pgm(), 0.1, [0.0, 0.0, 0.0])).unwrap();
    let g = m.notes.grid.as_ref().unwrap();
    assert_eq!(g.ignored_count, 1);
    assert_eq!(g.ignored[0].cells, 23 * 20);
    assert!((m.space.area() - (35.0 * 20.0 - 9.0) * 0.01).abs() < 1e-9);
    // planning from the small room uses it
    let doc: splinetrack_documents::PlanRequestDoc = serde_json::from_value(json!({
        "map": grid_map(&r.pgm(), 0.1, [0.0, 0.0, 0.0]),
        "start": [5.0, 1.0], "goal": [5.5, 1.5], "speed": 1.0}))
    .unwrap();
    let p = splinetrack_documents::validate_plan_request(&doc, &Limits::default()).unwrap();
    let notes = p.notes.unwrap();
    assert_eq!(notes.grid.unwrap().ignored[0].cells, 35 * 20 - 9);
    // a start in the unknown pocket is refused at /start
    let doc: splinetrack_documents::PlanRequestDoc = serde_json::from_value(json!({
        "map": grid_map(&r.pgm(), 0.1, [0.0, 0.0, 0.0]),
        "start": [0.65, 0.65], "goal": [1.5, 1.5], "speed": 1.0}))
    .unwrap();
    let errs = codes_and_pointers(splinetrack_documents::validate_plan_request(
        &doc,
        &Limits::default(),
    ));
    assert_eq!(errs, vec![(ErrorCode::StartOutside, "/start".to_string())]);
    // a goal in the other room has no route; one in the wall is outside
    let plan_errs = |goal: [f64; 2]| {
        let doc: splinetrack_documents::PlanRequestDoc = serde_json::from_value(json!({
            "map": grid_map(&r.pgm(), 0.1, [0.0, 0.0, 0.0]),
            "start": [1.0, 1.0], "goal": goal, "speed": 1.0}))
        .unwrap();
        codes_and_pointers(splinetrack_documents::validate_plan_request(
            &doc,
            &Limits::default(),
        ))
    };
    assert_eq!(
        plan_errs([5.0, 1.0]),
        vec![(ErrorCode::NoRoute, "/goal".to_string())]
    );
    assert_eq!(
        plan_errs([3.55, 1.0]),
        vec![(ErrorCode::GoalOutside, "/goal".to_string())]
    );
}

#[test]
fn specks_are_removed_only_when_asked_and_listed() {
    let mut r = Raster::new(50, 50, FREE);
    r.fill(10, 10, 11, 11, WALL); // one-cell specks
    r.fill(30, 20, 31, 21, WALL);
    r.fill(20, 30, 30, 40, WALL); // a real obstacle, 1 m²
    let map = grid_map(&r.pgm(), 0.1, [0.0, 0.0, 0.0]);
    let kept = validate(map.clone()).unwrap();
    assert_eq!(kept.space.polygons()[0].len(), 4);
    assert_eq!(kept.notes.grid.as_ref().unwrap().removed_count, 0);
    let mut asked = map;
    asked["occupancy_grid"]["min_area"] = json!(0.05);
    let m = validate(asked).unwrap();
    let g = m.notes.grid.unwrap();
    assert_eq!(g.removed_count, 2);
    assert!(g
        .removed
        .iter()
        .all(|s| s.cells == 1 && (s.area - 0.01).abs() < 1e-12));
    assert_eq!(m.space.polygons()[0].len(), 2);
}

#[test]
fn bad_grids_are_refused_with_pointers() {
    let r = warehouse();
    let at = |m: &str| format!("/map/occupancy_grid/{m}");
    refused(
        json!({"occupancy_grid": {"image": b64(b"GIF89a......"), "resolution": 0.1, "origin": [0, 0, 0]}}),
        ErrorCode::InvalidImage,
        &at("image"),
    );
    refused(
        json!({"occupancy_grid": {"image": "not base64!", "resolution": 0.1, "origin": [0, 0, 0]}}),
        ErrorCode::InvalidImage,
        &at("image"),
    );
    let pgm = r.pgm();
    refused(
        grid_map(&pgm[..pgm.len() - 100], 0.1, [0.0, 0.0, 0.0]),
        ErrorCode::InvalidImage,
        &at("image"),
    );
    let png = r.png();
    refused(
        grid_map(&png[..png.len() / 2], 0.1, [0.0, 0.0, 0.0]),
        ErrorCode::InvalidImage,
        &at("image"),
    );
    refused(
        grid_map(&pgm, 0.0, [0.0, 0.0, 0.0]),
        ErrorCode::NonPositive,
        &at("resolution"),
    );
    refused(
        grid_map(&pgm, -0.1, [0.0, 0.0, 0.0]),
        ErrorCode::NonPositive,
        &at("resolution"),
    );
    let mut order = grid_map(&pgm, 0.1, [0.0, 0.0, 0.0]);
    order["occupancy_grid"]["free_thresh"] = json!(0.7);
    refused(order, ErrorCode::OutOfRange, &at("free_thresh"));
    let mut yaw = grid_map(&pgm, 0.1, [0.0, 0.0, 0.0]);
    yaw["occupancy_grid"]["origin"] = json!([0, 0]);
    refused(yaw, ErrorCode::DimensionMismatch, &at("origin"));
    refused(
        grid_map(&Raster::new(10, 10, WALL).pgm(), 0.1, [0.0, 0.0, 0.0]),
        ErrorCode::NoFreeSpace,
        &at("image"),
    );
    // sizes are bounded: pixels and bytes
    let small = Limits {
        max_grid_cells: 10_000,
        ..Limits::default()
    };
    let errs = codes_and_pointers(validate_with(grid_map(&pgm, 0.1, [0.0, 0.0, 0.0]), &small));
    assert_eq!(errs, vec![(ErrorCode::TooLarge, at("image"))]);
    let tiny = Limits {
        max_grid_image_bytes: 1000,
        ..Limits::default()
    };
    let errs = codes_and_pointers(validate_with(grid_map(&pgm, 0.1, [0.0, 0.0, 0.0]), &tiny));
    assert_eq!(errs, vec![(ErrorCode::TooLarge, at("image"))]);
}

#[tokio::test]
async fn bad_grids_get_problem_json_over_http() {
    let app = spawn().await;
    let body = json!({"map": {"occupancy_grid": {"image": b64(b"P5\n10 10\n255\n"),
        "resolution": 0.1, "origin": [0, 0, 0]}}});
    let (status, _, pointers, p) = problem_of(app.post("/v1/decompose", &body).await).await;
    assert_eq!(status, 422, "{p}");
    assert_eq!(p["errors"][0]["code"], "invalid_image", "{p}");
    assert_eq!(pointers, vec!["/map/occupancy_grid/image".to_string()]);
    // a start in an unknown cell
    let mut r = Raster::new(40, 40, FREE);
    r.fill(0, 0, 10, 10, UNKNOWN);
    let req = json!({"map": grid_map(&r.pgm(), 0.1, [0.0, 0.0, 0.0]),
        "start": [0.5, 0.5], "goal": [3.0, 3.0], "speed": 1.0});
    let (status, _, pointers, p) = problem_of(app.post("/v1/plan", &req).await).await;
    assert_eq!(status, 422, "{p}");
    assert_eq!(p["errors"][0]["code"], "start_outside", "{p}");
    assert!(
        p["errors"][0]["message"]
            .as_str()
            .unwrap_or_default()
            .contains("in an unknown cell"),
        "{p}"
    );
    assert_eq!(pointers, vec!["/start".to_string()]);
    assert_statuses_declared(&app).await;
}

#[test]
fn every_cell_of_the_2000_by_1000_hall_lies_in_its_free_cells() {
    use crate::helpers::grid_hall::{hall_pgm, hall_pixels, H, RES, W};
    let r = Raster {
        w: W,
        h: H,
        px: hall_pixels(),
    };
    let m = validate(grid_map(&hall_pgm(), RES, [0.0, 0.0, 0.0])).unwrap();
    let g = m.notes.grid.as_ref().unwrap();
    assert!(g.simplified && g.vertices < g.traced_vertices, "{g:?}");
    let d = decompose(&m.space, &Default::default(), &Cancel::never()).unwrap();
    assert!(d.cells.len() > 100, "{} cells", d.cells.len());
    assert_cells_in_raster(&d.cells, &r, RES, [0.0, 0.0, 0.0]);
}

#[test]
fn a_2000_by_1000_grid_is_accepted() {
    let mut r = Raster::new(2000, 1000, FREE);
    r.fill(0, 0, 2000, 4, WALL);
    for k in 0..8 {
        let x = 150 + 220 * k;
        r.fill(x, 100, x + 40, 900, WALL);
    }
    let m = validate(grid_map(&r.pgm(), 0.05, [0.0, 0.0, 0.0])).unwrap();
    let g = m.notes.grid.unwrap();
    assert_eq!((g.width, g.height), (2000, 1000));
    assert_eq!(m.space.polygons()[0].len(), 9);
}

#[test]
fn the_cli_reads_a_ros_map_yaml() {
    let dir = std::env::temp_dir().join(format!("splinetrack-maps-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut r = Raster::new(40, 20, FREE);
    r.fill(15, 5, 25, 15, WALL);
    std::fs::write(dir.join("hall.pgm"), r.inverted().pgm()).unwrap();
    std::fs::write(
        dir.join("map.yaml"),
        "image: hall.pgm\nresolution: 0.1\norigin: [-1.0, -1.0, 0.0]\nnegate: 1\n\
         occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n",
    )
    .unwrap();
    let d = cli_json(&[
        std::ffi::OsStr::new("decompose"),
        dir.join("map.yaml").as_os_str(),
    ]);
    assert!(
        (d["free_area"].as_f64().unwrap() - (8.0 - 1.0)).abs() < 1e-9,
        "{d}"
    );
    // plan --map map.yaml request.json
    std::fs::write(
        dir.join("request.json"),
        r#"{"start": [-0.5, -0.5], "goal": [2.5, 0.5], "speed": 1.0}"#,
    )
    .unwrap();
    let p = cli_json(&[
        std::ffi::OsStr::new("plan"),
        std::ffi::OsStr::new("--map"),
        dir.join("map.yaml").as_os_str(),
        dir.join("request.json").as_os_str(),
    ]);
    assert_eq!(p["result"]["status"], "certified", "{}", p["result"]);
    assert_eq!(p["map"]["grid"]["width"], 40);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn pgm_and_png_variants_read_as_map_server_reads_them() {
    // the same 4 × 3 picture, free on the left half, as P2 (ASCII), 16-bit P5 and RGBA PNG
    let free_left = |m: &splinetrack_documents::MapInput| {
        assert!((m.space.area() - 6.0).abs() < 1e-9, "{}", m.space.area());
    };
    let p2 = b"P2\n# ascii\n4 3\n15\n15 15 0 0\n15 15 0 0\n15 15 0 0\n";
    free_left(&validate(grid_map(p2, 1.0, [0.0, 0.0, 0.0])).unwrap());
    let mut p5 = b"P5\n4 3\n65535\n".to_vec();
    for _ in 0..3 {
        for v in [65535u16, 65535, 0, 0] {
            p5.extend(v.to_be_bytes());
        }
    }
    free_left(&validate(grid_map(&p5, 1.0, [0.0, 0.0, 0.0])).unwrap());
    // RGBA: the right half white but transparent, so unknown (not free)
    let mut rgba = Vec::new();
    for _ in 0..3 {
        for (v, a) in [(255u8, 255u8), (255, 255), (255, 0), (255, 0)] {
            rgba.extend([v, v, v, a]);
        }
    }
    let mut out = Vec::new();
    let mut e = png::Encoder::new(&mut out, 4, 3);
    e.set_color(png::ColorType::Rgba);
    e.set_depth(png::BitDepth::Eight);
    let mut writer = e.write_header().unwrap();
    writer.write_image_data(&rgba).unwrap();
    writer.finish().unwrap();
    free_left(&validate(grid_map(&out, 1.0, [0.0, 0.0, 0.0])).unwrap());
    // raw mode: values are occupancy percentages, above 100 unknown
    let raw = b"P5\n4 3\n255\n\x00\x00\x64\xff\x00\x00\x64\xff\x00\x00\x64\xff";
    let mut map = grid_map(raw, 1.0, [0.0, 0.0, 0.0]);
    map["occupancy_grid"]["mode"] = json!("raw");
    free_left(&validate(map).unwrap());
}

#[test]
fn pgm_pixels_above_the_maximum_value_are_refused_not_read_as_free() {
    let message = |map: Value| {
        let Err(e) = validate(map) else {
            panic!("accepted")
        };
        let found = e
            .errors()
            .iter()
            .find(|x| x.code == ErrorCode::InvalidImage && x.pointer == "/map/occupancy_grid/image")
            .unwrap_or_else(|| panic!("{:?}", e.errors()));
        found.message.clone()
    };
    // P5, maximum value 100: a 200 in the second row, third column, and a 101 after it
    let p5 = b"P5\n4 3\n100\n\x64\x64\x00\x00\x64\x64\xc8\x00\x64\x65\x00\x00";
    let m = message(grid_map(p5, 1.0, [0.0, 0.0, 0.0]));
    assert!(
        m.contains("column 2, row 1") && m.contains("is 200") && m.contains("2 pixel(s)"),
        "{m}"
    );
    // 16-bit P5 and P2 alike
    let mut wide = b"P5\n2 1\n1000\n".to_vec();
    for v in [1000u16, 1001] {
        wide.extend(v.to_be_bytes());
    }
    let m = message(grid_map(&wide, 1.0, [0.0, 0.0, 0.0]));
    assert!(m.contains("column 1, row 0") && m.contains("1001"), "{m}");
    let p2 = b"P2\n2 2\n15\n15 15\n16 0\n";
    let m = message(grid_map(p2, 1.0, [0.0, 0.0, 0.0]));
    assert!(m.contains("column 0, row 1") && m.contains("16"), "{m}");
}

#[test]
fn an_image_header_claiming_a_huge_grid_is_refused_before_anything_is_allocated() {
    let pgm = b"P5\n100000 100000\n255\n\x00";
    refused(
        grid_map(pgm, 0.1, [0.0, 0.0, 0.0]),
        ErrorCode::TooLarge,
        "/map/occupancy_grid/image",
    );
    // a valid PNG whose header is rewritten to claim 60000 × 60000 (its CRC fixed)
    let mut out = Raster::new(4, 3, FREE).png();
    out[16..20].copy_from_slice(&60000u32.to_be_bytes());
    out[20..24].copy_from_slice(&60000u32.to_be_bytes());
    let crc = crc32(&out[12..29]);
    out[29..33].copy_from_slice(&crc.to_be_bytes());
    refused(
        grid_map(&out, 0.1, [0.0, 0.0, 0.0]),
        ErrorCode::TooLarge,
        "/map/occupancy_grid/image",
    );
}

/// CRC-32 (ISO-HDLC, PNG's), bit by bit.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xedb8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

#[test]
fn reading_a_grid_stops_when_its_request_is_cancelled() {
    let doc: DecomposeRequestDoc = serde_json::from_value(
        json!({ "map": grid_map(&warehouse().pgm(), 0.1, [0.0, 0.0, 0.0]) }),
    )
    .unwrap();
    let cancel = Cancel::new(None);
    cancel.cancel();
    assert!(splinetrack_documents::validate_decompose_request_within(
        &doc,
        &Limits::default(),
        &cancel
    )
    .is_err());
    assert!(splinetrack_documents::validate_decompose_request_within(
        &doc,
        &Limits::default(),
        &Cancel::never()
    )
    .is_ok_and(|r| r.is_ok()));
}

/// A 6 m × 4 m room at 0.1 m with a U-shaped rack (its cavity 1 m wide, 0.3 m deep, open at
/// the top) and a box 0.1 m square in the cavity's mouth, apart from the rack.
fn u_rack_with_a_box() -> Raster {
    let mut r = Raster::new(60, 40, FREE);
    r.fill(10, 10, 24, 12, WALL); // the bottom
    r.fill(10, 12, 12, 15, WALL); // the arms
    r.fill(22, 12, 24, 15, WALL);
    r.fill(16, 13, 17, 14, WALL); // the box
    r
}

#[tokio::test]
async fn obstacles_that_simplification_makes_touch_are_reported_and_starts_it_covers_refused() {
    let app = spawn().await;
    let mut map = grid_map(&u_rack_with_a_box().pgm(), 0.1, [0.0, 0.0, 0.0]);
    // traced exactly: two obstacles apart, nothing merged
    map["occupancy_grid"]["tolerance"] = json!(0.0);
    let (status, d) = json_of(app.post("/v1/decompose", &json!({ "map": map })).await).await;
    assert_eq!(status, 200, "{d}");
    assert_eq!(d["map"]["grid"]["merged_count"], 0, "{}", d["map"]);
    // a tolerance of 3 cells closes the cavity over the box: one obstacle, the merge reported
    map["occupancy_grid"]["tolerance"] = json!(0.3);
    let (status, d) = json_of(app.post("/v1/decompose", &json!({ "map": map })).await).await;
    assert_eq!(status, 200, "{d}");
    let g = &d["map"]["grid"];
    assert_eq!(g["simplified"], true, "{g}");
    assert_eq!(g["merged_count"], 1, "{g}");
    assert_eq!(g["merged"][0]["into"], "hole", "{g}");
    assert_eq!(g["merged"][0]["obstacles"], 2, "{g}");
    let at: Vec<[f64; 2]> = serde_json::from_value(g["merged"][0]["at"].clone()).unwrap();
    assert!(
        at.iter()
            .any(|p| (p[0] - 1.65).abs() < 1e-9 && (p[1] - 1.35).abs() < 1e-9),
        "the box's centre is listed: {at:?}"
    );
    // a start in the cavity (a free cell, within the tolerance of the rack) is refused at /start
    let req = json!({"map": map, "start": [1.45, 1.25], "goal": [5.0, 3.0], "speed": 1.0});
    let (status, _, pointers, p) = problem_of(app.post("/v1/plan", &req).await).await;
    assert_eq!(status, 422, "{p}");
    assert_eq!(p["errors"][0]["code"], "start_outside", "{p}");
    assert_eq!(pointers, vec!["/start".to_string()]);
    assert!(
        p["errors"][0]["message"]
            .as_str()
            .unwrap_or_default()
            .contains("tolerance"),
        "{p}"
    );
}

#[tokio::test]
async fn a_grid_whose_free_space_exceeds_the_map_limits_is_refused_at_the_grid() {
    // 24 specks of one cell, apart from each other and the walls
    let mut r = Raster::new(30, 20, FREE);
    for j in 0..4 {
        for i in 0..6 {
            r.fill(3 + 4 * i, 3 + 4 * j, 4 + 4 * i, 4 + 4 * j, WALL);
        }
    }
    let limits = Limits {
        max_map_holes: 20,
        max_map_vertices: 1000,
        ..Limits::default()
    };
    let app = spawn_config(splinetrack::config::ServeConfig { limits, ..config() }).await;
    let map = grid_map(&r.pgm(), 0.1, [0.0, 0.0, 0.0]);
    let (status, code, pointers, p) =
        problem_of(app.post("/v1/decompose", &json!({ "map": map })).await).await;
    assert_eq!((status, code.as_str()), (413, "too_large"), "{p}");
    assert_eq!(pointers, vec!["/map/occupancy_grid".to_string()]);
    let message = p["errors"][0]["message"].as_str().unwrap_or_default();
    assert!(
        message.contains("24 holes")
            && message.contains("limit of 20")
            && message.contains("min_area"),
        "{p}"
    );
    // over the vertex limit too (4 + 24 · 4 vertices), on the plan endpoint
    let few = Limits {
        max_map_vertices: 99,
        ..Limits::default()
    };
    let errs = codes_and_pointers(validate_with(map.clone(), &few));
    assert_eq!(
        errs,
        vec![(ErrorCode::TooLarge, "/map/occupancy_grid".to_string())]
    );
    let req = json!({"map": map, "start": [0.1, 0.1], "goal": [2.5, 1.5], "speed": 1.0});
    let (status, _, pointers, p) = problem_of(app.post("/v1/plan", &req).await).await;
    assert_eq!(status, 413, "{p}");
    assert_eq!(pointers, vec!["/map/occupancy_grid".to_string()]);
    // removed as specks, the map is within the limits
    let mut asked = map;
    asked["occupancy_grid"]["min_area"] = json!(0.02);
    let (status, d) = json_of(app.post("/v1/decompose", &json!({ "map": asked })).await).await;
    assert_eq!(status, 200, "{d}");
    assert_eq!(d["map"]["grid"]["removed_count"], 24);
}

#[tokio::test]
async fn a_fleet_is_planned_on_an_occupancy_grid() {
    let app = spawn().await;
    // two rooms split by a wall; robots in the larger one
    let mut r = Raster::new(120, 50, FREE);
    r.fill(80, 0, 82, 50, WALL);
    r.fill(30, 15, 50, 35, WALL);
    let mut map = grid_map(&r.pgm(), 0.1, [0.0, 0.0, 0.0]);
    map["frame"] = json!("hall");
    let mut req = json!({"map": map, "speed": 1.0,
    "parameters": {"clearance": 0.2, "certificate": "tube", "tube_radius": 0.1,
        "max_speed": 2.0, "disturbance_bound": 0.05},
    "robots": [
        {"id": "a", "start": [1.0, 1.0], "goal": [7.0, 4.0]},
        {"id": "b", "start": [7.0, 1.0], "goal": [1.0, 4.0]}
    ]});
    let (status, f) = json_of(app.post("/v1/fleet/plan", &req).await).await;
    assert_eq!(status, 200, "{f}");
    assert_eq!(f["map"]["frame"], "hall", "{}", f["map"]);
    assert_eq!(f["map"]["grid"]["ignored_count"], 1, "{}", f["map"]);
    assert_eq!(f["robots"].as_array().map(Vec::len), Some(2), "{f}");
    // a robot starting in the other room is refused at its start
    req["robots"][1]["start"] = json!([10.0, 2.5]);
    let (status, _, pointers, p) = problem_of(app.post("/v1/fleet/plan", &req).await).await;
    assert_eq!(status, 422, "{p}");
    assert_eq!(pointers, vec!["/robots/1/start".to_string()], "{p}");
    // and one whose goal is there, at its goal
    req["robots"][1]["start"] = json!([7.0, 1.0]);
    req["robots"][1]["goal"] = json!([10.0, 2.5]);
    let (status, _, pointers, p) = problem_of(app.post("/v1/fleet/plan", &req).await).await;
    assert_eq!(status, 422, "{p}");
    assert_eq!(pointers, vec!["/robots/1/goal".to_string()], "{p}");
}

// ---- what the answers say of the map as read

/// Every number under `v` that is not a whole number of micrometres (more than 6 decimals), with
/// its pointer.
fn finer_than_a_micrometre(v: &Value, at: &str, out: &mut Vec<(String, f64)>) {
    match v {
        Value::Number(n) => {
            if let Some(x) = n.as_f64() {
                if (x * 1e6).round() / 1e6 != x {
                    out.push((at.to_string(), x));
                }
            }
        }
        Value::Array(a) => {
            for (k, x) in a.iter().enumerate() {
                finer_than_a_micrometre(x, &format!("{at}/{k}"), out);
            }
        }
        Value::Object(o) => {
            for (k, x) in o {
                finer_than_a_micrometre(x, &format!("{at}/{k}"), out);
            }
        }
        _ => {}
    }
}

#[tokio::test]
async fn a_grid_read_with_a_wrong_resolution_is_warned_of_and_its_extent_echoed() {
    let app = spawn().await;
    let r = warehouse(); // 200 × 100 cells, meant at 0.1 m: 20 m × 10 m
    let origin = [-1.0, -0.5, 0.0];
    let (status, d) = json_of(
        app.post(
            "/v1/decompose",
            &json!({ "map": grid_map(&r.pgm(), 0.1, origin) }),
        )
        .await,
    )
    .await;
    assert_eq!(status, 200, "{d}");
    let m = &d["map"];
    assert_eq!(
        m["extent"],
        json!({"min": [-1.0, -0.5], "max": [19.0, 9.5], "width": 20.0, "height": 10.0}),
        "{m}"
    );
    assert_eq!(m["grid"]["resolution"], 0.1, "{m}");
    assert_eq!(
        (m["grid"]["width"].as_u64(), m["grid"]["height"].as_u64()),
        (Some(200), Some(100))
    );
    let free = d["free_area"].as_f64().unwrap_or_default();
    assert!(
        (m["free_area"].as_f64().unwrap_or_default() - free).abs() <= 1e-6,
        "{m}"
    );
    assert_eq!(m["warnings"], json!([]), "{m}");
    // the same image with a resolution 30 times too small: 0.67 m × 0.33 m, and the answer says so
    let (status, small) = json_of(
        app.post(
            "/v1/decompose",
            &json!({ "map": grid_map(&r.pgm(), 0.1 / 30.0, origin) }),
        )
        .await,
    )
    .await;
    assert_eq!(status, 200, "{small}");
    let m = &small["map"];
    let w = &m["warnings"][0];
    assert_eq!(w["code"], "small_extent", "{m}");
    let message = w["message"].as_str().unwrap_or_default();
    assert!(
        message.contains("0.666667 m × 0.333333 m") && message.contains("resolution"),
        "{message}"
    );
    assert_eq!(m["extent"]["width"], 0.666667, "{m}");
    // a plan on it and a fleet on it echo the same notes
    let plan = json!({"map": grid_map(&r.pgm(), 0.1, origin), "start": [0.5, 0.5],
        "goal": [17.0, 8.0], "speed": 1.0, "parameters": {"clearance": 0.1}});
    let (status, p) = json_of(app.post("/v1/plan", &plan).await).await;
    assert_eq!(status, 200, "{p}");
    assert_eq!(p["map"]["extent"], d["map"]["extent"], "{}", p["map"]);
    assert_eq!(p["map"]["warnings"], json!([]), "{}", p["map"]);
    let fleet = json!({"map": grid_map(&r.pgm(), 0.1, origin), "speed": 1.0,
        "parameters": {"clearance": 0.2, "certificate": "tube", "tube_radius": 0.1,
            "max_speed": 2.0, "disturbance_bound": 0.05},
        "robots": [{"id": "a", "start": [0.5, 0.5], "goal": [17.0, 8.0]}]});
    let (status, f) = json_of(app.post("/v1/fleet/plan", &fleet).await).await;
    assert_eq!(status, 200, "{f}");
    assert_eq!(f["map"]["extent"], d["map"]["extent"], "{}", f["map"]);
    assert_eq!(f["map"]["grid"]["resolution"], 0.1, "{}", f["map"]);
}

#[tokio::test]
async fn a_simplified_outline_is_warned_of_with_its_vertex_counts() {
    let app = spawn().await;
    // a room of 6 m × 4 m at 0.05 m with a staircase wall across a corner
    let mut r = Raster::new(120, 80, FREE);
    for k in 0..40 {
        r.fill(80 + k, 0, 81 + k, 40 - k, WALL);
    }
    let map = grid_map(&r.pgm(), 0.05, [0.0, 0.0, 0.0]);
    let (status, d) = json_of(app.post("/v1/decompose", &json!({ "map": map })).await).await;
    assert_eq!(status, 200, "{d}");
    let g = &d["map"]["grid"];
    let (traced, used) = (g["traced_vertices"].as_u64(), g["vertices"].as_u64());
    assert!(used < traced, "{g}");
    let warnings = d["map"]["warnings"].as_array().cloned().unwrap_or_default();
    let w = warnings
        .iter()
        .find(|w| w["code"] == "simplified")
        .unwrap_or_else(|| panic!("no simplified warning: {warnings:?}"));
    let message = w["message"].as_str().unwrap_or_default();
    assert!(
        message.contains(&format!(
            "from {} traced vertices to {}",
            traced.unwrap_or(0),
            used.unwrap_or(0)
        )) && message.contains("tolerance 0.05 m, the default of one cell"),
        "{message}"
    );
    // kept as traced, nothing to warn of
    let mut exact = map;
    exact["occupancy_grid"]["tolerance"] = json!(0.0);
    let (_, e) = json_of(app.post("/v1/decompose", &json!({ "map": exact })).await).await;
    assert_eq!(e["map"]["warnings"], json!([]), "{}", e["map"]);
    // ignored regions and removed obstacles are warned of too
    let mut two = Raster::new(60, 40, FREE);
    two.fill(40, 0, 42, 40, WALL);
    two.fill(10, 10, 11, 11, WALL);
    let mut map = grid_map(&two.pgm(), 0.1, [0.0, 0.0, 0.0]);
    map["occupancy_grid"]["min_area"] = json!(0.02);
    let (_, t) = json_of(app.post("/v1/decompose", &json!({ "map": map })).await).await;
    let codes: Vec<&str> = t["map"]["warnings"]
        .as_array()
        .map(|ws| ws.iter().filter_map(|w| w["code"].as_str()).collect())
        .unwrap_or_default();
    assert_eq!(
        codes,
        ["ignored_regions", "removed_obstacles"],
        "{}",
        t["map"]
    );
}

#[tokio::test]
async fn coordinates_read_from_a_ros_grid_have_at_most_six_decimals_and_its_plan_certifies() {
    let app = spawn().await;
    // the warehouse at 0.05 m (10 m × 5 m) from an origin that is no multiple of the cell
    let r = warehouse();
    let origin = [-1.3, -0.7, 0.0];
    let map = grid_map(&r.pgm(), 0.05, origin);
    let (status, d) = json_of(app.post("/v1/decompose", &json!({ "map": map })).await).await;
    assert_eq!(status, 200, "{d}");
    let mut fine = Vec::new();
    finer_than_a_micrometre(&d["cells"], "/cells", &mut fine);
    finer_than_a_micrometre(&d["map"]["extent"], "/map/extent", &mut fine);
    assert!(
        fine.is_empty(),
        "{} coordinates: {:?}",
        fine.len(),
        &fine[..fine.len().min(10)]
    );
    // the rounded cells still lie in the grid's free cells
    assert_cells_in_raster(&cells_of(&d), &r, 0.05, origin);
    let req = json!({"map": map, "start": [0.0, 0.0], "goal": [7.5, 3.5], "speed": 1.0,
        "parameters": {"clearance": 0.05}});
    let (status, plan) = json_of(app.post("/v1/plan", &req).await).await;
    assert_eq!(status, 200, "{plan}");
    assert_eq!(plan["result"]["status"], "certified", "{}", plan["result"]);
    assert_cells_in_raster(&cells_of(&plan["scenario"]), &r, 0.05, origin);
}

#[tokio::test]
async fn a_decomposition_leaves_out_its_cells_when_asked_and_says_how_many() {
    let app = spawn().await;
    let map = grid_map(&warehouse().pgm(), 0.1, [0.0, 0.0, 0.0]);
    let body = json!({ "map": map });
    let (status, full) = json_of(app.post("/v1/decompose", &body).await).await;
    assert_eq!(status, 200, "{full}");
    assert!(full.get("omitted").is_none(), "{}", full["omitted"]);
    let cells = full["cells"].as_array().map_or(0, Vec::len);
    let overlaps = full["overlaps"].as_array().map_or(0, Vec::len);
    assert!(cells > 1 && overlaps > 0);
    let (status, lean) = json_of(app.post("/v1/decompose?omit=cells", &body).await).await;
    assert_eq!(status, 200, "{lean}");
    assert_eq!(lean["cells"], json!([]));
    assert_eq!(lean["overlaps"], full["overlaps"]);
    assert_eq!(
        lean["omitted"],
        json!([{"pointer": "/cells", "count": cells}])
    );
    assert_eq!(lean["map"], full["map"]);
    assert_eq!(lean["free_area"], full["free_area"]);
    let (status, bare) = json_of(app.post("/v1/decompose?omit=cells,overlaps", &body).await).await;
    assert_eq!(status, 200, "{bare}");
    assert_eq!(
        (&bare["cells"], &bare["overlaps"]),
        (&json!([]), &json!([]))
    );
    assert_eq!(
        bare["omitted"],
        json!([{"pointer": "/cells", "count": cells}, {"pointer": "/overlaps", "count": overlaps}])
    );
    // anything else is refused with its pointer, before the map is read
    for bad in ["polygons", "cells,", ""] {
        let (status, code, pointers, p) =
            problem_of(app.post(&format!("/v1/decompose?omit={bad}"), &body).await).await;
        assert_eq!(
            (status, code.as_str()),
            (422, "invalid_document"),
            "{bad}: {p}"
        );
        assert_eq!(pointers, vec!["/omit".to_string()], "{p}");
        assert_eq!(p["errors"][0]["code"], "out_of_range", "{p}");
    }
    // a parameter the route does not take is a 400, as on every route
    let (status, code, pointers, _) =
        problem_of(app.post("/v1/decompose?cells=omit", &body).await).await;
    assert_eq!((status, code.as_str()), (400, "invalid_query"));
    assert_eq!(pointers, vec!["/cells".to_string()]);
}
