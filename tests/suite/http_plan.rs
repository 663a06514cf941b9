//! Decomposition and planning over HTTP: `POST /v1/decompose`, `POST /v1/plan`, and their
//! pictures from `POST /v1/plot`.

use crate::helpers::*;
use serde_json::{json, Value};
use splinetrack::service::{Cost, Deadline};

fn vertices(cell: &Value) -> Vec<(f64, f64)> {
    cell["vertices"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| (v[0].as_f64().unwrap(), v[1].as_f64().unwrap()))
        .collect()
}

/// Twice the signed area; every turn counter-clockwise (convex, as the scenario format wants).
fn convex_area(vs: &[(f64, f64)]) -> f64 {
    let n = vs.len();
    assert!(n >= 3, "a cell has at least 3 vertices: {vs:?}");
    let mut twice = 0.0;
    for i in 0..n {
        let (a, b, c) = (vs[i], vs[(i + 1) % n], vs[(i + 2) % n]);
        let turn = (b.0 - a.0) * (c.1 - b.1) - (b.1 - a.1) * (c.0 - b.0);
        assert!(
            turn >= -1e-9,
            "a clockwise turn: not a convex ccw cell {vs:?}"
        );
        twice += a.0 * b.1 - b.0 * a.1;
    }
    twice / 2.0
}

#[tokio::test]
async fn decomposing_the_corridor_gives_convex_overlapping_cells_covering_it() {
    let app = spawn().await;
    let (status, d) = json_of(
        app.post("/v1/decompose", &example("map-corridor.json"))
            .await,
    )
    .await;
    assert_eq!(status, 200, "{d}");
    assert!(
        (d["free_area"].as_f64().unwrap() - 38.0).abs() < 1e-9,
        "{d}"
    );
    let cells = d["cells"].as_array().unwrap();
    assert!(cells.len() >= 2, "the pillar needs several cells: {d}");
    let mut total = 0.0;
    for c in cells {
        let vs = vertices(c);
        for &(x, y) in &vs {
            assert!(
                (-1e-9..=10.0 + 1e-9).contains(&x) && (-1e-9..=4.0 + 1e-9).contains(&y),
                "vertex outside the map: {vs:?}"
            );
            // no vertex strictly inside the pillar
            assert!(!(x > 4.0 + 1e-9 && x < 6.0 - 1e-9 && y > 1.5 + 1e-9 && y < 2.5 - 1e-9));
        }
        let area = convex_area(&vs);
        assert!(area > 0.0);
        total += area;
    }
    assert!(total >= 38.0 - 1e-9, "the cells cover the free area");
    let overlaps = d["overlaps"].as_array().unwrap();
    assert!(!overlaps.is_empty(), "{d}");
    for o in overlaps {
        let (a, b) = (o["a"].as_u64().unwrap(), o["b"].as_u64().unwrap());
        assert!(a < b && (b as usize) < cells.len(), "{o}");
        assert!(o["area"].as_f64().unwrap() > 0.0, "{o}");
    }
    // each cell is a valid scenario cell: a one-cell scenario holding at its centroid is accepted
    for c in cells {
        let vs = vertices(c);
        let n = vs.len() as f64;
        let (cx, cy) = vs
            .iter()
            .fold((0.0, 0.0), |s, v| (s.0 + v.0 / n, s.1 + v.1 / n));
        let scenario = json!({"cells": [c], "segments": [
            {"control_points": [[cx, cy], [cx, cy], [cx, cy], [cx, cy]], "duration": 1.0}]});
        let (status, solved) = json_of(app.post("/v1/scenarios", &scenario).await).await;
        assert_eq!(status, 200, "{c}: {solved}");
    }
    assert_statuses_declared(&app).await;
}

#[tokio::test]
async fn a_planned_route_is_certified_and_its_agents_never_collide() {
    let app = spawn().await;
    let req = example("plan-corridor.json");
    let (status, plan) = json_of(app.post("/v1/plan", &req).await).await;
    assert_eq!(status, 200, "{plan}");
    let route = plan["route"].as_array().unwrap();
    assert!(!route.is_empty(), "{plan}");
    assert!(plan["adjustments"].is_array(), "{plan}");
    assert_eq!(plan["result"]["status"], "certified", "{plan}");
    let scenario = &plan["scenario"];
    assert_eq!(scenario["cells"].as_array().unwrap().len(), route.len());
    assert_eq!(scenario["segments"].as_array().unwrap().len(), route.len());
    // the route follows the overlap graph of the decomposition
    let (_, d) = json_of(app.post("/v1/decompose", &json!({"map": req["map"]})).await).await;
    let overlaps: Vec<(u64, u64)> = d["overlaps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| (o["a"].as_u64().unwrap(), o["b"].as_u64().unwrap()))
        .collect();
    for w in route.windows(2) {
        let (a, b) = (w[0].as_u64().unwrap(), w[1].as_u64().unwrap());
        assert!(
            a == b || overlaps.contains(&(a.min(b), a.max(b))),
            "consecutive cells {a}, {b} do not overlap"
        );
    }
    // the scenario is one the service certifies too
    let (status, solved) = json_of(app.post("/v1/scenarios", scenario).await).await;
    assert_eq!(status, 200, "{solved}");
    assert_eq!(solved["status"], "certified", "{solved}");
    // random agents under its controllers stay inside
    let rollout = json!({
        "scenario": scenario,
        "rollout": {"random_agents": {"count": 10, "seed": 3}}
    });
    let (status, r) = json_of(app.post("/v1/rollouts", &rollout).await).await;
    assert_eq!(status, 200, "{r}");
    assert_eq!(r["summary"]["agents"], 10);
    assert_eq!(r["summary"]["collisions"], 0, "{}", r["summary"]);
    assert_statuses_declared(&app).await;
}

#[tokio::test]
async fn invalid_maps_get_422_with_pointers_into_the_map() {
    let app = spawn().await;
    // the boundary crosses itself (edge (4,4)-(2,-1) cuts edge (0,0)-(4,0)), with nonzero area
    let bow_tie = json!({"map": {"boundary": [[0, 0], [4, 0], [4, 4], [2, -1], [0, 4]]}});
    let (status, code, pointers, p) = problem_of(app.post("/v1/decompose", &bow_tie).await).await;
    assert_eq!((status, code.as_str()), (422, "invalid_document"), "{p}");
    assert!(pointers.iter().all(|q| q.starts_with("/map")), "{p}");
    assert!(
        p["errors"]
            .as_array()
            .unwrap()
            .iter()
            .any(|e| e["code"] == "self_intersecting"),
        "{p}"
    );
    // a hole outside the boundary
    let outside = json!({"map": {"boundary": [[0, 0], [4, 0], [4, 4], [0, 4]],
        "holes": [[[10, 10], [11, 10], [11, 11], [10, 11]]]}});
    let (status, _, pointers, p) = problem_of(app.post("/v1/decompose", &outside).await).await;
    assert_eq!(status, 422, "{p}");
    assert!(pointers.iter().any(|q| q.starts_with("/map/holes")), "{p}");
    // the same map in a plan request
    let mut plan = example("plan-corridor.json");
    plan["map"] = bow_tie["map"].clone();
    let (status, _, pointers, p) = problem_of(app.post("/v1/plan", &plan).await).await;
    assert_eq!(status, 422, "{p}");
    assert!(pointers.iter().any(|q| q.starts_with("/map")), "{p}");
    assert_statuses_declared(&app).await;
}

#[tokio::test]
async fn a_start_in_the_pillar_gets_start_outside() {
    let app = spawn().await;
    let mut req = example("plan-corridor.json");
    req["start"] = json!([5.0, 2.0]);
    let (status, code, pointers, p) = problem_of(app.post("/v1/plan", &req).await).await;
    assert_eq!((status, code.as_str()), (422, "invalid_document"), "{p}");
    assert_eq!(p["errors"][0]["code"], "start_outside", "{p}");
    assert_eq!(pointers, vec!["/start".to_string()], "{p}");
    // a non-positive speed is the document's fault too
    let mut slow = example("plan-corridor.json");
    slow["speed"] = json!(0.0);
    let (status, _, pointers, p) = problem_of(app.post("/v1/plan", &slow).await).await;
    assert_eq!(status, 422, "{p}");
    assert_eq!(pointers, vec!["/speed".to_string()], "{p}");
    assert_statuses_declared(&app).await;
}

#[tokio::test]
async fn malformed_wrong_shaped_and_oversized_bodies() {
    let mut config = config();
    config.body_limit = 4096;
    let app = spawn_config(config).await;
    for path in ["/v1/decompose", "/v1/plan", "/v1/fleet/plan"] {
        let r = app
            .post_raw(path, "application/json", b"{\"map\": [".to_vec())
            .await;
        let (status, code, _, p) = problem_of(r).await;
        assert_eq!(
            (status, code.as_str()),
            (400, "malformed_json"),
            "{path} {p}"
        );
        let r = app.post_raw(path, "text/plain", b"{}".to_vec()).await;
        let (status, code, _, _) = problem_of(r).await;
        assert_eq!((status, code.as_str()), (415, "unsupported_media_type"));
        let big = format!(
            "{{\"map\": {{\"boundary\": [{}]}}}}",
            "[0, 0],".repeat(1000)
        );
        let r = app
            .post_raw(path, "application/json", big.into_bytes())
            .await;
        let (status, code, _, _) = problem_of(r).await;
        assert_eq!(
            (status, code.as_str()),
            (413, "payload_too_large"),
            "{path}"
        );
    }
    let (status, code, pointers, p) =
        problem_of(app.post("/v1/decompose", &json!({"map": 5})).await).await;
    assert_eq!((status, code.as_str()), (400, "schema_mismatch"), "{p}");
    assert!(pointers.iter().all(|q| q.starts_with("/map")), "{p}");
    let mut req = example("plan-corridor.json");
    req["speed"] = json!("fast");
    let (status, code, pointers, p) = problem_of(app.post("/v1/plan", &req).await).await;
    assert_eq!((status, code.as_str()), (400, "schema_mismatch"), "{p}");
    assert_eq!(pointers, vec!["/speed".to_string()], "{p}");
    assert_statuses_declared(&app).await;
}

#[tokio::test]
async fn decomposition_and_planning_wait_on_the_pool_under_the_deadline() {
    let mut cfg = config();
    cfg.workers = 1;
    cfg.deadline = std::time::Duration::from_millis(300);
    let app = std::sync::Arc::new(spawn_config(cfg).await);
    // the only worker is held by a job the test releases: the requests' jobs queue behind it
    let hold = Gate::new();
    let holder = {
        let (app, job) = (app.clone(), hold.clone());
        let until = Deadline::after(
            std::time::Instant::now(),
            std::time::Duration::from_secs(120),
        );
        tokio::spawn(async move {
            app.service
                .compute(Cost::Unestimated, until, move |_| job.block())
                .await
        })
    };
    hold.started(1).await;
    for (path, body) in [
        ("/v1/decompose", example("map-corridor.json")),
        ("/v1/plan", example("plan-corridor.json")),
    ] {
        let (s, c, _, p) = problem_of(app.post(path, &body).await).await;
        assert_eq!((s, c.as_str()), (503, "deadline_exceeded"), "{path} {p}");
    }
    assert_eq!(app.service.queued(), 0, "their jobs were dropped");
    hold.open();
    holder.await.unwrap().unwrap();
    assert_statuses_declared(&app).await;
}

/// The SVG of a `POST /v1/plot`, after checking its status and media type.
async fn plot_of(app: &TestApp, doc: &Value) -> String {
    let r = app.post("/v1/plot", doc).await;
    assert_eq!(r.status(), 200);
    assert_eq!(r.headers()["content-type"], "image/svg+xml");
    r.text().await.unwrap()
}

#[tokio::test]
async fn the_plot_endpoint_draws_plans_decompositions_unicycle_rollouts_and_scenarios() {
    let app = spawn().await;
    // a plan over its map: the map's walls, the route's cells and the reference
    let plan = plot_of(&app, &example("plan-corridor.json")).await;
    let decomposition = plot_of(&app, &example("map-corridor.json")).await;
    for svg in [&plan, &decomposition] {
        assert!(
            svg.starts_with("<svg") || svg.starts_with("<?xml"),
            "{}",
            &svg[..80]
        );
    }
    assert!(plan.contains("splinetrack plan"), "the plan's title");
    assert!(
        decomposition.contains("splinetrack decomposition"),
        "the decomposition's title"
    );
    // unicycles: their paths are drawn
    let mut rollout = example("two-cells-rollout.json");
    rollout["rollout"]["model"] = json!({"kind": "unicycle", "lookahead": 0.1});
    rollout["rollout"]["sample_every"] = json!(10);
    let with_agents = plot_of(&app, &rollout).await;
    let scenario = plot_of(&app, &two_cells()).await;
    assert!(
        with_agents.len() > scenario.len(),
        "the agents' paths add to the scenario's picture"
    );
    // errors point into the document, as its own endpoint's do
    let mut bad = example("plan-corridor.json");
    bad["speed"] = json!(0);
    let (s, _, pointers, p) = problem_of(app.post("/v1/plot", &bad).await).await;
    assert_eq!(
        (s, pointers.as_slice()),
        (422, &["/speed".to_string()][..]),
        "{p}"
    );
    assert_statuses_declared(&app).await;
}
