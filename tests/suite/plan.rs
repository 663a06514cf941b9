//! Planning certified routes: routes over the test maps validate and certify,
//! consecutive cells overlap, the reference is C¹ with its control points inside; cells instead of
//! a map; adjustments; and the errors when there is no route.

use crate::helpers::maps;
use serde_json::{json, Value};
use splinetrack_core::cancel::Cancel;
use splinetrack_core::error::ErrorCode;
use splinetrack_core::geometry::decompose;
use splinetrack_core::planning::{plan, PlanError, PlanSettings};
use splinetrack_core::Limits;
use splinetrack_documents::{
    validate_decompose_request, validate_plan_request, validate_scenario, AdjustmentKind,
    CellStatus, DecomposeReport, DecomposeRequestDoc, PlanReport, PlanRequestDoc, ScenarioStatus,
};

fn request(v: Value) -> PlanRequestDoc {
    serde_json::from_value(v).expect("plan request parses")
}

fn run(v: Value) -> Result<PlanReport, PlanError> {
    let problem = validate_plan_request(&request(v), &Limits::default())?.problem;
    plan(&problem, &PlanSettings::default()).map(|p| PlanReport::from(&p))
}

fn errors(v: Value) -> Vec<(ErrorCode, String, String)> {
    match run(v) {
        Ok(_) => panic!("planned"),
        Err(PlanError::Invalid(e)) => e
            .into_errors()
            .into_iter()
            .map(|f| (f.code, f.pointer, f.message))
            .collect(),
        Err(e) => panic!("{e}"),
    }
}

fn decomposition(map: &Value) -> DecomposeReport {
    let doc: DecomposeRequestDoc = serde_json::from_value(json!({ "map": map })).unwrap();
    let space = validate_decompose_request(&doc, &Limits::default())
        .unwrap()
        .space;
    DecomposeReport::from(&decompose(&space, &Default::default(), &Cancel::never()).unwrap())
}

fn pt(v: &[f64]) -> [f64; 2] {
    [v[0], v[1]]
}

/// The properties every plan must have.
fn check(name: &str, map: &Value, start: [f64; 2], goal: [f64; 2], report: &PlanReport) {
    let s = &report.scenario;
    let n = s.cells.len();
    assert!(n >= 1);
    assert_eq!(report.route.len(), n);
    assert_eq!(s.segments.len(), n);
    assert_eq!(report.result.cells.len(), n);
    // it validates (control points inside their shrunk cells, switching points in the overlaps,
    // continuity), and the planner's id is the scenario's
    let scenario =
        validate_scenario(s, &Limits::default(), "").unwrap_or_else(|e| panic!("{name}: {e}"));
    assert_eq!(report.result.id, scenario.id());
    // from the start to the goal
    assert_eq!(pt(&s.segments[0].control_points[0]), start);
    assert_eq!(pt(&s.segments[n - 1].control_points[3]), goal);
    // C¹: equal velocities at every switching point; at rest at both ends
    for e in 0..n {
        let c = &s.segments[e].control_points;
        assert_eq!(c.len(), 4, "{name}: cubic segments");
        assert!(s.segments[e].duration > 0.0);
    }
    let vel = |e: usize, end: bool| -> [f64; 2] {
        let c = &s.segments[e].control_points;
        let t = s.segments[e].duration;
        let (a, b) = if end { (&c[2], &c[3]) } else { (&c[0], &c[1]) };
        [3.0 * (b[0] - a[0]) / t, 3.0 * (b[1] - a[1]) / t]
    };
    for e in 0..n - 1 {
        let (a, b) = (vel(e, true), vel(e + 1, false));
        let scale = 1.0 + a[0].abs().max(a[1].abs());
        assert!(
            (a[0] - b[0]).abs() <= 1e-9 * scale && (a[1] - b[1]).abs() <= 1e-9 * scale,
            "{name}: velocity jumps at switching point {e}: {a:?} vs {b:?}"
        );
    }
    assert_eq!(vel(0, false), [0.0, 0.0]);
    assert_eq!(vel(n - 1, true), [0.0, 0.0]);
    // consecutive route cells overlap in the decomposition (or are parts of one cell)
    let d = decomposition(map);
    for w in report.route.windows(2) {
        let (a, b) = (w[0].min(w[1]), w[0].max(w[1]));
        assert!(
            a == b
                || d.overlaps
                    .iter()
                    .any(|o| o.a == a && o.b == b && o.area > 0.0),
            "{name}: route cells {a} and {b} do not overlap"
        );
    }
}

#[test]
fn planned_routes_over_every_test_map_validate_and_certify() {
    for (name, map, start, goal) in maps::all() {
        let report = run(json!({
            "map": map, "start": start, "goal": goal, "speed": 1.0,
            "parameters": {"clearance": 0.1}
        }))
        .unwrap_or_else(|e| panic!("{name}: {e}"));
        check(name, &map, start, goal, &report);
        assert_eq!(
            report.result.status,
            ScenarioStatus::Certified,
            "{name}: {:?}",
            report
                .result
                .cells
                .iter()
                .map(|c| &c.diagnosis)
                .collect::<Vec<_>>()
        );
    }
}

#[test]
fn the_route_takes_the_shorter_way_round_the_pillar() {
    // from the bottom left to the bottom right: below the pillar, not above it
    let report = run(
        json!({"map": maps::corridor(), "start": [1.0, 0.5], "goal": [9.0, 0.5], "speed": 1.0}),
    )
    .unwrap();
    for seg in &report.scenario.segments {
        for p in &seg.control_points {
            assert!(p[1] < 2.0, "the route goes above the pillar: {p:?}");
        }
    }
    // and the U-turn goes round through its three arms
    let report = run(
        json!({"map": maps::u_turn(), "start": [1.0, 0.75], "goal": [1.0, 5.25], "speed": 1.0}),
    )
    .unwrap();
    assert_eq!(report.route.len(), 3);
}

#[test]
fn cells_instead_of_a_map_give_the_same_route() {
    let map = maps::maze();
    let d = decomposition(&map);
    let with_map =
        run(json!({"map": map, "start": [1.0, 1.0], "goal": [15.0, 1.0], "speed": 1.0})).unwrap();
    let with_cells =
        run(json!({"cells": d.cells, "start": [1.0, 1.0], "goal": [15.0, 1.0], "speed": 1.0}))
            .unwrap();
    assert_eq!(with_map.route, with_cells.route);
    assert_eq!(with_map.scenario, with_cells.scenario);
    // half-space cells work too, and are passed through as given
    let report = run(json!({
        "cells": [
            {"halfspaces": {"normals": [[1,0],[0,1],[-1,0],[0,-1]], "offsets": [4,2,0,0]}},
            {"vertices": [[3,0],[8,0],[8,2],[3,2]]}
        ],
        "start": [0.5, 1.0], "goal": [7.5, 1.0], "speed": 1.0
    }))
    .unwrap();
    assert_eq!(report.route, vec![0, 1]);
    assert!(report.scenario.cells[0].halfspaces.is_some());
    assert_eq!(report.result.status, ScenarioStatus::Certified);
}

#[test]
fn a_fast_plan_is_slowed_until_certified() {
    let map = maps::u_turn();
    let report =
        run(json!({"map": map, "start": [1.0, 0.75], "goal": [1.0, 5.25], "speed": 6.0})).unwrap();
    check("u_turn fast", &map, [1.0, 0.75], [1.0, 5.25], &report);
    assert_eq!(report.result.status, ScenarioStatus::Certified);
    assert!(
        report
            .adjustments
            .iter()
            .any(|a| a.kind == AdjustmentKind::Slowed),
        "{:?}",
        report.adjustments
    );
}

#[test]
fn a_tight_input_bound_with_disturbances_splits_cells() {
    let map = maps::u_turn();
    let report = run(json!({
        "map": map, "start": [1.0, 0.75], "goal": [1.0, 5.25], "speed": 1.0,
        "parameters": {"clearance": 0.1, "max_input": 2.0, "disturbance_bound": 0.1}
    }))
    .unwrap();
    check("u_turn tight", &map, [1.0, 0.75], [1.0, 5.25], &report);
    assert!(
        report
            .adjustments
            .iter()
            .any(|a| a.kind == AdjustmentKind::Split),
        "{:?}",
        report.adjustments
    );
    // the split cells lie in the free-space cells they came from
    let d = decomposition(&map);
    for (e, &c) in report.route.iter().enumerate() {
        let outer = &d.cells[c];
        let inner = &report.scenario.cells[e];
        let poly = |c: &splinetrack_documents::CellDoc| {
            splinetrack_core::geometry::ConvexPolygon::new(
                c.vertices
                    .as_ref()
                    .unwrap()
                    .iter()
                    .map(|v| nalgebra::Vector2::new(v[0], v[1]))
                    .collect(),
            )
            .unwrap()
        };
        assert!(poly(outer).contains_polygon(&poly(inner), 1e-9));
    }
    let certified = report
        .result
        .cells
        .iter()
        .filter(|c| c.status == CellStatus::Certified)
        .count();
    assert!(
        certified * 2 >= report.result.cells.len(),
        "{certified} of {}",
        report.result.cells.len()
    );
}

#[test]
fn start_or_goal_outside_the_free_space() {
    let errs = errors(
        json!({"map": maps::corridor(), "start": [5.0, 2.0], "goal": [12.0, 1.0], "speed": 1.0}),
    );
    assert_eq!(errs.len(), 2, "{errs:?}");
    assert_eq!(
        (errs[0].0, errs[0].1.as_str()),
        (ErrorCode::StartOutside, "/start")
    );
    assert!(errs[0].2.contains("hole 0"), "{}", errs[0].2);
    assert_eq!(
        (errs[1].0, errs[1].1.as_str()),
        (ErrorCode::GoalOutside, "/goal")
    );
    assert!(errs[1].2.contains("outside the map"), "{}", errs[1].2);
    // in the free space but within the clearance of a wall
    let errs = errors(
        json!({"map": maps::corridor(), "start": [0.05, 1.0], "goal": [9.0, 1.0], "speed": 1.0, "parameters": {"clearance": 0.1}}),
    );
    assert_eq!(errs[0].0, ErrorCode::StartOutside);
    assert!(errs[0].2.contains("clearance"), "{}", errs[0].2);
}

#[test]
fn no_route_between_disconnected_parts() {
    let two_rooms = json!({"type": "MultiPolygon", "coordinates": [
        [[[0,0],[4,0],[4,4],[0,4],[0,0]]],
        [[[6,0],[10,0],[10,4],[6,4],[6,0]]]
    ]});
    let errs =
        errors(json!({"map": two_rooms, "start": [1.0, 1.0], "goal": [9.0, 1.0], "speed": 1.0}));
    assert_eq!(
        (errs[0].0, errs[0].1.as_str()),
        (ErrorCode::NoRoute, "/goal")
    );
    assert!(errs[0].2.contains("polygon"), "{}", errs[0].2);
    // a passage narrower than twice the clearance: 0.4 m wide gaps beside a pillar, clearance 0.25
    let narrow = json!({"boundary": [[0,0],[10,0],[10,4],[0,4]], "holes": [[[4,0.4],[6,0.4],[6,3.6],[4,3.6]]]});
    let errs = errors(
        json!({"map": narrow, "start": [1.0, 2.0], "goal": [9.0, 2.0], "speed": 1.0, "parameters": {"clearance": 0.25}}),
    );
    assert_eq!(errs[0].0, ErrorCode::NoRoute);
    assert!(errs[0].2.contains("clearance"), "{}", errs[0].2);
    // disjoint cells
    let errs = errors(json!({"cells": [
        {"vertices": [[0,0],[1,0],[1,1],[0,1]]}, {"vertices": [[2,0],[3,0],[3,1],[2,1]]}],
        "start": [0.5, 0.5], "goal": [2.5, 0.5], "speed": 1.0}));
    assert_eq!(errs[0].0, ErrorCode::NoRoute);
}

#[test]
fn bad_requests_say_where() {
    let validate = |v: Value| -> Vec<(ErrorCode, String)> {
        validate_plan_request(&request(v), &Limits::default())
            .err()
            .map(|e| {
                e.into_errors()
                    .into_iter()
                    .map(|f| (f.code, f.pointer))
                    .collect()
            })
            .unwrap_or_default()
    };
    let errs = validate(json!({"start": [1.0, 1.0], "goal": [2.0, 2.0], "speed": 1.0}));
    assert_eq!(errs, vec![(ErrorCode::AmbiguousFreeSpace, String::new())]);
    let errs = validate(json!({
        "map": {"boundary": [[0,0],[4,4],[4,0],[0,1]]},
        "start": [1.0], "goal": [2.0, 2.0], "speed": 0.0,
        "dynamics": {"a": [[0,0,0],[0,0,0],[0,0,0]]},
        "parameters": {"clearance": -1}
    }));
    for (code, at) in [
        (ErrorCode::SelfIntersecting, "/map/boundary/3"),
        (ErrorCode::DimensionMismatch, "/start"),
        (ErrorCode::NonPositive, "/speed"),
        (ErrorCode::DimensionMismatch, "/dynamics/a"),
        (ErrorCode::Negative, "/parameters/clearance"),
    ] {
        assert!(
            errs.contains(&(code, at.to_string())),
            "{code} at {at}: {errs:?}"
        );
    }
    let errs = validate(
        json!({"cells": [{"vertices": [[0,0],[2,0],[1,1],[1,-1]]}], "start": [0.5, 0.5], "goal": [1.0, 0.2], "speed": 1.0}),
    );
    assert!(errs[0].1.starts_with("/cells/0/vertices/"), "{errs:?}");
}

#[test]
fn planning_is_deterministic() {
    let v = json!({"map": maps::room_with_pillars(), "start": [1.0, 1.0], "goal": [29.0, 19.0], "speed": 1.0});
    let a = run(v.clone()).unwrap();
    let b = run(v).unwrap();
    assert_eq!(a.route, b.route);
    assert_eq!(a.scenario, b.scenario);
    assert_eq!(a.result.id, b.result.id);
}

#[test]
fn rollouts_of_planned_routes_never_collide_and_arrive() {
    use splinetrack_core::rollout::{simulate, AgentStart, Model, RolloutSpec};
    use splinetrack_core::synthesis::{solve_scenario, SynthesisSettings};
    for (name, map, start, goal) in maps::all() {
        let report = run(json!({
            "map": map, "start": start, "goal": goal, "speed": 1.0,
            "parameters": {"clearance": 0.1}
        }))
        .unwrap();
        let scenario = validate_scenario(&report.scenario, &Limits::default(), "").unwrap();
        let solution = solve_scenario(&scenario, &SynthesisSettings::default());
        let controllers = solution.controllers().expect("every cell certified");
        let total: f64 = report.scenario.segments.iter().map(|s| s.duration).sum();
        let spec = RolloutSpec {
            agents: vec![AgentStart {
                start: nalgebra::DVector::from_column_slice(&start),
                cell: Some(0),
                heading: 0.0,
                pushes: Vec::new(),
            }],
            random: None,
            dt: 0.01,
            horizon: total + 20.0,
            noise: None,
            model: Model::Integrator,
            sample_every: 10,
            monitor: false,
            control: Default::default(),
            clock: Default::default(),
        };
        let out = simulate(&scenario, &controllers, &spec);
        assert_eq!(out.summary.collisions, 0, "{name}");
        assert_eq!(out.summary.arrived, 1, "{name}");
        let last = out.agents[0].path.last().unwrap();
        assert!(
            (last[1] - goal[0]).abs() < 1e-3 && (last[2] - goal[1]).abs() < 1e-3,
            "{name}: {last:?}"
        );
    }
}

#[test]
fn the_documents_have_openapi_schemas() {
    use splinetrack_documents::{
        AdjustmentDoc, DecomposeReport, DecomposeRequestDoc, MapDoc, OverlapDoc, PlanReport,
        PlanRequestDoc,
    };
    use utoipa::OpenApi;
    #[derive(OpenApi)]
    #[openapi(components(schemas(
        MapDoc,
        DecomposeRequestDoc,
        DecomposeReport,
        OverlapDoc,
        PlanRequestDoc,
        PlanReport,
        AdjustmentDoc
    )))]
    struct Api;
    let json = Api::openapi().to_json().expect("serializes");
    for name in [
        "MapDoc",
        "GeoJsonDoc",
        "RingsDoc",
        "PlanRequestDoc",
        "AdjustmentKind",
    ] {
        assert!(json.contains(&format!("\"{name}\"")), "{name} missing");
    }
}

#[test]
fn plans_between_random_points_of_random_rooms_validate() {
    use rand::{Rng, SeedableRng};
    let mut planned = 0;
    for seed in 0..12u64 {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let n = rng.random_range(6..24);
        let mut angles: Vec<f64> = (0..n)
            .map(|k| (k as f64 + rng.random_range(0.1..0.9)) * std::f64::consts::TAU / n as f64)
            .collect();
        angles.sort_by(f64::total_cmp);
        let boundary: Vec<[f64; 2]> = angles
            .iter()
            .map(|a| {
                let r = rng.random_range(5.0..10.0);
                [r * a.cos(), r * a.sin()]
            })
            .collect();
        let map =
            json!({"boundary": boundary, "holes": [[[-0.5,-0.5],[0.5,-0.5],[0.5,0.5],[-0.5,0.5]]]});
        let mut point = || {
            let (a, r) = (
                rng.random_range(0.0..std::f64::consts::TAU),
                rng.random_range(1.0..4.5),
            );
            [r * a.cos(), r * a.sin()]
        };
        let (start, goal) = (point(), point());
        match run(
            json!({"map": map, "start": start, "goal": goal, "speed": 1.0, "parameters": {"clearance": 0.05}}),
        ) {
            Ok(report) => {
                planned += 1;
                check(&format!("seed {seed}"), &map, start, goal, &report);
            }
            Err(PlanError::Invalid(e)) => {
                // only a start or goal too close to a wall (or the pillar) may be refused
                assert!(
                    e.errors().iter().all(|f| matches!(
                        f.code,
                        ErrorCode::StartOutside | ErrorCode::GoalOutside
                    )),
                    "seed {seed}: {e}"
                );
            }
            Err(e) => panic!("seed {seed}: {e}"),
        }
    }
    assert!(planned >= 8, "only {planned} plans");
}

/// Arc length of a cubic Bézier, sampled finely (a test's independent measure).
fn arc_length(c: &[Vec<f64>]) -> f64 {
    let at = |s: f64| {
        let u = 1.0 - s;
        let w = [u * u * u, 3.0 * u * u * s, 3.0 * u * s * s, s * s * s];
        let x: f64 = (0..4).map(|i| w[i] * c[i][0]).sum();
        let y: f64 = (0..4).map(|i| w[i] * c[i][1]).sum();
        (x, y)
    };
    let n = 400;
    (0..n)
        .map(|i| {
            let (a, b) = (at(i as f64 / n as f64), at((i + 1) as f64 / n as f64));
            ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt()
        })
        .sum()
}

/// The warehouse of `examples/map-warehouse.json` (two blocks of rack rows, 2.8 m aisles, a cross
/// aisle with columns) and a robot of radius 0.35 m steered through a look-ahead point 0.2 m ahead:
/// with the tube certificate every route certifies at nearly its nominal speed.
#[test]
fn tube_routes_through_the_warehouse_keep_their_nominal_speed() {
    let map = crate::helpers::example("map-warehouse.json")["map"].clone();
    let routes = [
        ([2.0, 1.5], [48.0, 22.0]),
        ([8.0, 5.6], [40.0, 13.6]),
        ([44.0, 9.6], [6.0, 17.6]),
        ([2.0, 13.6], [48.0, 5.6]),
        ([3.0, 22.0], [47.0, 22.5]),
    ];
    for (k, (start, goal)) in routes.into_iter().enumerate() {
        let report = run(json!({
            "map": map, "start": start, "goal": goal, "speed": 1.0,
            "parameters": {"clearance": 0.55, "certificate": "tube", "tube_radius": 0.15,
                           "max_speed": 1.5, "disturbance_bound": 0.05}
        }))
        .unwrap_or_else(|e| panic!("route {k}: {e}"));
        let name = format!("warehouse route {k}");
        check(&name, &map, start, goal, &report);
        assert_eq!(report.result.status, ScenarioStatus::Certified, "{name}");
        let segments = &report.scenario.segments;
        let length: f64 = segments.iter().map(|s| arc_length(&s.control_points)).sum();
        let duration: f64 = segments.iter().map(|s| s.duration).sum();
        let mean = length / duration;
        assert!(mean >= 0.8, "{name}: mean reference speed {mean:.3} m/s");
        // every adjustment a tube gets is a slow-down, and few are needed
        assert!(
            report
                .adjustments
                .iter()
                .all(|a| a.kind == AdjustmentKind::Slowed),
            "{name}: {:?}",
            report.adjustments
        );
        assert!(
            report.adjustments.len() <= 10,
            "{name}: {} adjustments",
            report.adjustments.len()
        );
    }
}
