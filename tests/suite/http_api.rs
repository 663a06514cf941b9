//! The HTTP API over a real server on port 0: every endpoint, the cache, every class of bad input
//! with its status, code and pointer, and the OpenAPI document.

use crate::helpers::*;
use serde_json::{json, Value};
use splinetrack::config::ServeConfig;
use splinetrack_core::Limits;

#[tokio::test]
async fn a_scenario_is_solved_once_then_served_from_the_cache() {
    let app = spawn().await;
    let doc = example("worked-example-1.json");
    let r = app.post("/v1/scenarios", &doc).await;
    assert_eq!(r.status(), 200);
    let location = r.headers()["content-location"]
        .to_str()
        .unwrap()
        .to_string();
    let (_, first) = json_of(r).await;
    let id = first["id"].as_str().unwrap().to_string();
    assert_eq!(id.len(), 64, "a hex SHA-256: {id}");
    assert_eq!(location, format!("/v1/scenarios/{id}"));
    assert_eq!(first["status"], "certified");
    assert_eq!(first["cells"][0]["cached"], false);
    let gamma = first["cells"][0]["gamma"].as_f64().unwrap();
    assert!((gamma - 1.5).abs() < 1e-6, "method §5 example 1: {gamma}");
    assert_eq!(app.service.solver_calls(), 1);

    let (status, again) = json_of(app.post("/v1/scenarios", &doc).await).await;
    assert_eq!(status, 200);
    assert_eq!(again["id"], first["id"]);
    assert_eq!(again["cells"][0]["cached"], true);
    assert_eq!(again["cells"][0]["gain"], first["cells"][0]["gain"]);
    assert_eq!(app.service.solver_calls(), 1, "the repeat was not solved");

    let (status, stored) = json_of(app.get(&location).await).await;
    assert_eq!(status, 200);
    assert_eq!(stored["id"], first["id"]);
    assert_eq!(stored["cells"][0]["cached"], true);

    let m = app.metrics().await;
    assert_eq!(metric(&m, "splinetrack_cell_solves_total"), Some(1.0));
    assert_eq!(
        metric(&m, "splinetrack_solver_status_total{status=\"certified\"}"),
        Some(1.0)
    );
    assert!(metric(&m, "splinetrack_cache_hits_total{cache=\"scenario\"}").unwrap() >= 2.0);
    assert_eq!(
        metric(&m, "splinetrack_body_memo_hits_total"),
        Some(1.0),
        "the repeat's exact body was remembered"
    );
    assert_statuses_declared(&app).await;
}

#[tokio::test]
async fn the_same_content_gets_the_same_id_whatever_its_spelling() {
    let app = spawn().await;
    let a = example("worked-example-1.json");
    // key order, -0.0 for 0.0 and written defaults do not change the id
    let b: Value = serde_json::from_str(
        r#"{"parameters": {"max_input": 6, "max_gain": 10, "clearance": -0.0},
            "segments": [{"duration": 4.0, "control_points": [[0.5, 0.6], [1.5, 1.5], [2.5, 0.5], [3.5, 1.4]]}],
            "cells": [{"vertices": [[0, 0], [4, 0], [4, 2], [0, 2]]}]}"#,
    )
    .unwrap();
    let (_, ra) = json_of(app.post("/v1/scenarios", &a).await).await;
    let (_, rb) = json_of(app.post("/v1/scenarios", &b).await).await;
    assert_eq!(ra["id"], rb["id"]);
    assert_eq!(rb["cells"][0]["cached"], true);
    assert_eq!(app.service.solver_calls(), 1);
}

#[tokio::test]
async fn scenarios_that_share_a_cell_share_its_solve() {
    let app = spawn().await;
    let a = two_cells();
    let (status, ra) = json_of(app.post("/v1/scenarios", &a).await).await;
    assert_eq!(status, 200, "{ra}");
    assert_eq!(app.service.solver_calls(), 2);
    let mut b = a.clone();
    b["segments"][1]["duration"] = json!(5.0);
    let (_, rb) = json_of(app.post("/v1/scenarios", &b).await).await;
    assert_ne!(ra["id"], rb["id"]);
    assert_eq!(rb["cells"][0]["cached"], true);
    assert_eq!(rb["cells"][1]["cached"], false);
    assert_eq!(app.service.solver_calls(), 3);
}

#[tokio::test]
async fn an_unknown_or_evicted_scenario_is_a_404_that_says_to_post_again() {
    let mut cfg = config();
    cfg.cache_entries = 1;
    let app = spawn_config(cfg).await;
    let (status, code, _, p) = problem_of(app.get("/v1/scenarios/0123abc").await).await;
    assert_eq!((status, code.as_str()), (404, "unknown_scenario"));
    assert!(p["detail"].as_str().unwrap().contains("POST"), "{p}");
    // a cache of one entry: the second scenario evicts the first
    let (_, first) = json_of(app.post("/v1/scenarios", &one_cell(4.0)).await).await;
    let (_, _second) = json_of(app.post("/v1/scenarios", &one_cell(5.0)).await).await;
    let id = first["id"].as_str().unwrap();
    let (status, code, _, _) = problem_of(app.get(&format!("/v1/scenarios/{id}")).await).await;
    assert_eq!((status, code.as_str()), (404, "unknown_scenario"));
    for path in [
        format!("/v1/scenarios/{id}/plot.svg"),
        format!("/v1/scenarios/{id}/plot.svg?agents=3"),
    ] {
        let (status, code, _, _) = problem_of(app.get(&path).await).await;
        assert_eq!((status, code.as_str()), (404, "unknown_scenario"), "{path}");
    }
    let r = app
        .post(&format!("/v1/scenarios/{id}/rollouts"), &json!({}))
        .await;
    let (status, code, _, _) = problem_of(r).await;
    assert_eq!((status, code.as_str()), (404, "unknown_scenario"));
    assert_statuses_declared(&app).await;
}

/// `examples/worked-example-2.json` with the default gain bound: its one cell is infeasible.
fn infeasible() -> Value {
    let mut v = example("worked-example-2.json");
    v["parameters"] = json!({});
    v
}

#[tokio::test]
async fn rollouts_over_uncertified_cells_are_refused_naming_the_cells() {
    let app = spawn().await;
    let (status, r) = json_of(app.post("/v1/scenarios", &infeasible()).await).await;
    assert_eq!(status, 200);
    assert_eq!(r["status"], "infeasible");
    assert!(r["cells"][0]["diagnosis"]["message"].is_string(), "{r}");
    let id = r["id"].as_str().unwrap();
    let rollout = json!({"agents": [{"start": [1.0, 1.0]}]});
    let (status, code, _, p) = problem_of(
        app.post(&format!("/v1/scenarios/{id}/rollouts"), &rollout)
            .await,
    )
    .await;
    assert_eq!((status, code.as_str()), (422, "not_certified"));
    assert_eq!(p["cells"], json!([0]));
    let (status, code, _, p) = problem_of(
        app.post(
            "/v1/rollouts",
            &json!({"scenario": infeasible(), "rollout": rollout}),
        )
        .await,
    )
    .await;
    assert_eq!((status, code.as_str()), (422, "not_certified"));
    assert_eq!(p["cells"], json!([0]));
    let (status, code, _, _) = problem_of(
        app.get(&format!("/v1/scenarios/{id}/plot.svg?agents=2"))
            .await,
    )
    .await;
    assert_eq!((status, code.as_str()), (422, "not_certified"));
    assert_statuses_declared(&app).await;
}

#[tokio::test]
async fn invalid_rollouts_get_422_with_pointers_into_their_request() {
    let app = spawn().await;
    let (_, r) = json_of(
        app.post("/v1/scenarios", &example("worked-example-1.json"))
            .await,
    )
    .await;
    let id = r["id"].as_str().unwrap();
    let bad = json!({"agents": [{"start": [1.0, 0.5], "cell": 7}, {"start": [1.0]}], "dt": -1});
    let (status, code, pointers, _) = problem_of(
        app.post(&format!("/v1/scenarios/{id}/rollouts"), &bad)
            .await,
    )
    .await;
    assert_eq!((status, code.as_str()), (422, "invalid_document"));
    for want in ["/agents/0/cell", "/agents/1/start", "/dt"] {
        assert!(
            pointers.contains(&want.to_string()),
            "{want} in {pointers:?}"
        );
    }
    let both = json!({"scenario": example("worked-example-1.json"), "rollout": bad});
    let (status, _, pointers, _) = problem_of(app.post("/v1/rollouts", &both).await).await;
    assert_eq!(status, 422);
    assert!(
        pointers.contains(&"/rollout/agents/0/cell".to_string()),
        "{pointers:?}"
    );
    let mut bad_scenario = example("worked-example-1.json");
    bad_scenario["segments"][0]["duration"] = json!(0);
    let (status, _, pointers, _) = problem_of(
        app.post(
            "/v1/rollouts",
            &json!({"scenario": bad_scenario, "rollout": {}}),
        )
        .await,
    )
    .await;
    assert_eq!(status, 422);
    assert_eq!(pointers, vec!["/scenario/segments/0/duration".to_string()]);
    // too many agents is a size limit: 413
    let many = json!({"random_agents": {"count": 1_000_000}});
    let (status, code, pointers, _) = problem_of(
        app.post(&format!("/v1/scenarios/{id}/rollouts"), &many)
            .await,
    )
    .await;
    assert_eq!((status, code.as_str()), (413, "too_large"));
    assert_eq!(pointers, vec!["/random_agents/count".to_string()]);
    // the plot's query: malformed, then invalid values pointed at the parameter
    let (status, code, pointers, _) = problem_of(
        app.get(&format!("/v1/scenarios/{id}/plot.svg?agents=many"))
            .await,
    )
    .await;
    assert_eq!((status, code.as_str()), (400, "invalid_query"));
    assert_eq!(pointers, vec!["/agents".to_string()]);
    let (status, code, pointers, _) = problem_of(
        app.get(&format!("/v1/scenarios/{id}/plot.svg?agents=2&noise=-1"))
            .await,
    )
    .await;
    assert_eq!((status, code.as_str()), (422, "invalid_document"));
    assert_eq!(pointers, vec!["/noise".to_string()]);
    let (status, code, pointers, _) = problem_of(
        app.get(&format!("/v1/scenarios/{id}/plot.svg?agents=2&noise=inf"))
            .await,
    )
    .await;
    assert_eq!((status, code.as_str()), (422, "invalid_document"));
    assert_eq!(pointers, vec!["/noise".to_string()]);
    assert_statuses_declared(&app).await;
}

/// Posts `doc` and checks the status, the problem code and that some error has `code` at `pointer`.
async fn expect(app: &TestApp, doc: &Value, status: u16, code: &str, item: (&str, &str)) {
    let (s, c, _, p) = problem_of(app.post("/v1/scenarios", doc).await).await;
    assert_eq!((s, c.as_str()), (status, code), "{p}");
    let found = p["errors"]
        .as_array()
        .unwrap()
        .iter()
        .any(|e| e["code"] == item.0 && e["pointer"] == item.1);
    assert!(found, "expected {} at {} in {p}", item.0, item.1);
}

#[tokio::test]
async fn every_bad_input_class_of_the_core_gets_its_status_code_and_pointer() {
    let app = spawn().await;
    let base = two_cells();
    let with = |f: &dyn Fn(&mut Value)| {
        let mut v = base.clone();
        f(&mut v);
        v
    };
    let cases: Vec<(Value, &str, &str)> = vec![
        (
            with(&|v| v["cells"][0]["vertices"] = json!([[0, 0], [4, 0], [2, 1], [4, 2], [0, 2]])),
            "non_convex",
            "/cells/0/vertices/2",
        ),
        (
            with(&|v| v["cells"][0]["vertices"] = json!([[0, 0], [4, 2], [4, 0], [0, 2]])),
            "self_intersecting",
            "/cells/0/vertices/2",
        ),
        (
            with(&|v| v["cells"][0]["vertices"] = json!([[0, 0], [4, 0], [4, 2], [4, 0], [0, 2]])),
            "repeated_vertex",
            "/cells/0/vertices/3",
        ),
        (
            with(&|v| v["cells"][0]["vertices"] = json!([[0, 0], [2, 0], [4, 0], [4, 2], [0, 2]])),
            "degenerate",
            "/cells/0/vertices/1",
        ),
        (
            with(&|v| v["cells"][0]["vertices"] = json!([[0, 0], [4, 0]])),
            "too_small",
            "/cells/0/vertices",
        ),
        (
            with(&|v| v["cells"][1]["halfspaces"]["offsets"] = json!([2, 2, -3, 0])),
            "empty_cell",
            "/cells/1",
        ),
        (
            with(&|v| {
                v["cells"][1]["halfspaces"] =
                    json!({"normals": [[0, 1], [-1, 0], [0, -1]], "offsets": [2, -3, 0]})
            }),
            "unbounded_cell",
            "/cells/1",
        ),
        (
            with(&|v| v["cells"][1]["halfspaces"]["normals"][1] = json!([0, 0])),
            "zero_normal",
            "/cells/1/halfspaces/normals/1",
        ),
        (
            with(&|v| v["cells"][0] = json!({})),
            "ambiguous_cell",
            "/cells/0",
        ),
        (
            with(&|v| v["dynamics"] = json!({"b": [[1], [0]]})),
            "not_fully_actuated",
            "/dynamics/b",
        ),
        (
            with(&|v| v["dynamics"] = json!({"a": [[0, 0, 0], [0, 0, 0]]})),
            "dimension_mismatch",
            "/dynamics/a/0",
        ),
        (
            with(&|v| v["segments"][0]["control_points"][1] = json!([1.5, 1.5, 0.0])),
            "dimension_mismatch",
            "/segments/0/control_points/1",
        ),
        (
            with(&|v| v["segments"][0]["control_points"][1] = json!([1.5, 2.5])),
            "outside_cell",
            "/segments/0/control_points/1",
        ),
        (
            with(&|v| v["segments"][1]["control_points"][0] = json!([3.6, 1.0])),
            "discontinuous",
            "/segments/1/control_points/0",
        ),
        (
            with(&|v| v["segments"][1]["duration"] = json!(0.0)),
            "non_positive",
            "/segments/1/duration",
        ),
        (
            with(&|v| v["parameters"] = json!({"clearance": -1.0})),
            "negative",
            "/parameters/clearance",
        ),
        (
            with(&|v| v["parameters"] = json!({"max_gain": -1.0})),
            "non_positive",
            "/parameters/max_gain",
        ),
        (
            with(&|v| {
                v["segments"].as_array_mut().unwrap().pop();
            }),
            "count_mismatch",
            "/segments",
        ),
    ];
    for (doc, code, pointer) in &cases {
        expect(&app, doc, 422, "invalid_document", (code, pointer)).await;
    }
    // the switching point outside the next cell
    let mut v = base.clone();
    v["segments"][0]["control_points"][3] = json!([2.5, 1.0]);
    v["segments"][1]["control_points"][0] = json!([2.5, 1.0]);
    let (s, _, pointers, p) = problem_of(app.post("/v1/scenarios", &v).await).await;
    assert_eq!(s, 422);
    assert!(
        p["errors"]
            .as_array()
            .unwrap()
            .iter()
            .any(|e| e["code"] == "switching_point_outside"),
        "{p} {pointers:?}"
    );
    // a size over the core's limits is a 413
    let degree_16 = with(&|v| v["segments"][0]["control_points"] = json!(vec![[1.0, 1.0]; 17]));
    expect(
        &app,
        &degree_16,
        413,
        "too_large",
        ("too_large", "/segments/0/control_points"),
    )
    .await;
    // every error of a document at once
    let many = with(&|v| {
        v["segments"][0]["duration"] = json!(-1.0);
        v["parameters"] = json!({"barrier_rate": 0});
        v["cells"][0]["vertices"] = json!([[0, 0], [4, 0], [4, 2], [4, 0], [0, 2]]);
    });
    let (s, _, pointers, _) = problem_of(app.post("/v1/scenarios", &many).await).await;
    assert_eq!(s, 422);
    for want in [
        "/segments/0/duration",
        "/parameters/barrier_rate",
        "/cells/0/vertices/3",
    ] {
        assert!(
            pointers.contains(&want.to_string()),
            "{want} in {pointers:?}"
        );
    }
    assert_eq!(
        app.service.solver_calls(),
        0,
        "nothing invalid reached the solver"
    );
    assert_statuses_declared(&app).await;
}

#[tokio::test]
async fn bodies_that_are_not_documents_get_400_413_or_415() {
    let mut cfg = config();
    cfg.body_limit = 4096;
    let app = spawn_config(cfg).await;
    let post =
        |ct: &'static str, body: &'static str| app.post_raw("/v1/scenarios", ct, body.into());
    let json_ct = "application/json";
    // not JSON at all
    let (s, c, _, _) = problem_of(post(json_ct, "{\"cells\": [").await).await;
    assert_eq!((s, c.as_str()), (400, "malformed_json"));
    // a number JSON's grammar allows but f64 cannot hold: the only way to send a non-finite value
    let (s, c, pointers, _) = problem_of(
        post(
            json_ct,
            r#"{"cells": [], "segments": [], "parameters": {"max_gain": 1e999}}"#,
        )
        .await,
    )
    .await;
    assert_eq!((s, c.as_str()), (400, "malformed_json"));
    assert_eq!(pointers, vec!["/parameters/max_gain".to_string()]);
    // JSON of the wrong shape: wrong type, unknown field, missing field
    for (body, pointer) in [
        (
            r#"{"cells": [], "segments": [{"control_points": [], "duration": "4"}]}"#,
            "/segments/0/duration",
        ),
        (
            r#"{"cells": [], "segments": [], "parameters": {"max_gian": 5}}"#,
            "/parameters/max_gian",
        ),
        (r#"{"cells": []}"#, ""),
    ] {
        let (s, c, pointers, p) = problem_of(post(json_ct, body).await).await;
        assert_eq!((s, c.as_str()), (400, "schema_mismatch"), "{p}");
        assert_eq!(pointers, vec![pointer.to_string()], "{p}");
    }
    let (s, c, _, _) = problem_of(
        app.post_raw("/v1/scenarios", json_ct, vec![0xff, 0xfe, b'{'])
            .await,
    )
    .await;
    assert_eq!((s, c.as_str()), (400, "malformed_json"));
    // media types
    let (s, c, _, _) = problem_of(post("text/plain", "{}").await).await;
    assert_eq!((s, c.as_str()), (415, "unsupported_media_type"));
    let r = app
        .client
        .post(app.url("/v1/scenarios"))
        .body("{}")
        .send()
        .await
        .unwrap();
    let (s, c, _, _) = problem_of(r).await;
    assert_eq!((s, c.as_str()), (415, "unsupported_media_type"));
    // over the body limit
    let big = format!(
        "{{\"cells\": [], \"segments\": [], \"pad\": \"{}\"}}",
        "x".repeat(8192)
    );
    let (s, c, _, _) = problem_of(
        app.post_raw("/v1/scenarios", json_ct, big.into_bytes())
            .await,
    )
    .await;
    assert_eq!((s, c.as_str()), (413, "payload_too_large"));
    assert_statuses_declared(&app).await;
}

#[tokio::test]
async fn configured_structural_limits_are_413() {
    let cfg = ServeConfig {
        limits: Limits {
            max_cells: 1,
            ..Limits::default()
        },
        ..config()
    };
    let app = spawn_config(cfg).await;
    expect(
        &app,
        &two_cells(),
        413,
        "too_large",
        ("too_large", "/cells"),
    )
    .await;
}

#[tokio::test]
async fn routes_methods_and_paths_outside_the_api_are_problems_too() {
    let app = spawn().await;
    let (s, c, _, _) = problem_of(app.get("/v2/nothing").await).await;
    assert_eq!((s, c.as_str()), (404, "not_found"));
    let r = app
        .client
        .delete(app.url("/v1/scenarios"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.headers()["allow"], "POST");
    let (s, c, _, _) = problem_of(r).await;
    assert_eq!((s, c.as_str()), (405, "method_not_allowed"));
    let r = app.client.put(app.url("/healthz")).send().await.unwrap();
    let (s, c, _, _) = problem_of(r).await;
    assert_eq!((s, c.as_str()), (405, "method_not_allowed"));
    let (s, c, _, _) = problem_of(app.get("/docs/no-such-file.js").await).await;
    assert_eq!((s, c.as_str()), (404, "not_found"));
    assert_statuses_declared(&app).await;
}

#[tokio::test]
async fn operations_endpoints() {
    let app = spawn().await;
    let (s, v) = json_of(app.get("/healthz").await).await;
    assert_eq!((s, v), (200, json!({"status": "ok"})));
    let (s, v) = json_of(app.get("/readyz").await).await;
    assert_eq!((s, v), (200, json!({"status": "ready"})));
    let (s, v) = json_of(app.get("/version").await).await;
    assert_eq!(s, 200);
    assert_eq!(v["version"], env!("CARGO_PKG_VERSION"));
    assert!(v["solver_version"].as_str().unwrap().contains("clarabel"));

    let r = app.get("/metrics").await;
    assert_eq!(r.status(), 200);
    assert!(r.headers()["content-type"]
        .to_str()
        .unwrap()
        .starts_with("text/plain; version=0.0.4"));
    let m = r.text().await.unwrap();
    for name in [
        "splinetrack_http_requests_total",
        "splinetrack_http_request_duration_seconds_bucket",
        "splinetrack_cell_solve_duration_seconds_bucket",
        "splinetrack_solver_status_total",
        "splinetrack_cache_hits_total",
        "splinetrack_cache_misses_total",
        "splinetrack_workers_busy",
        "splinetrack_jobs_queued",
        "splinetrack_requests_shed_total",
    ] {
        assert!(m.contains(name), "{name} missing from /metrics");
    }
    assert!(
        m.contains(
            "splinetrack_http_requests_total{method=\"GET\",route=\"/version\",status=\"200\"} 1"
        ),
        "{m}"
    );
    assert_eq!(metric(&m, "splinetrack_workers"), Some(2.0));

    // request ids: honoured and echoed, or made
    let r = app
        .client
        .get(app.url("/healthz"))
        .header("x-request-id", "trace-me-42")
        .send()
        .await
        .unwrap();
    assert_eq!(r.headers()["x-request-id"], "trace-me-42");
    let r = app.get("/healthz").await;
    assert!(!r.headers()["x-request-id"].to_str().unwrap().is_empty());
    // and problems carry them too
    let r = app
        .client
        .get(app.url("/nope"))
        .header("x-request-id", "lost-1")
        .send()
        .await
        .unwrap();
    assert_eq!(r.headers()["x-request-id"], "lost-1");
    // ... but not one that would forge a log line, nor one too long: those are replaced
    for hostile in [
        "a b".to_string(),
        "x\" status=200".to_string(),
        "k=v".to_string(),
        "é".to_string(),
        "a".repeat(129),
    ] {
        let r = app
            .client
            .get(app.url("/healthz"))
            .header("x-request-id", hostile.as_bytes())
            .send()
            .await
            .unwrap();
        let echoed = r.headers()["x-request-id"].to_str().unwrap().to_string();
        assert_ne!(echoed, hostile);
        assert!(
            (1..=128).contains(&echoed.len())
                && echoed
                    .bytes()
                    .all(|b| b.is_ascii_alphanumeric() || b"._:-".contains(&b)),
            "{echoed}"
        );
    }
    let longest = "A-z0.9_:".repeat(16);
    let r = app
        .client
        .get(app.url("/healthz"))
        .header("x-request-id", &longest)
        .send()
        .await
        .unwrap();
    assert_eq!(r.headers()["x-request-id"], longest.as_str());

    // not ready while draining
    app.readiness.set_draining();
    let (s, c, _, _) = problem_of(app.get("/readyz").await).await;
    assert_eq!((s, c.as_str()), (503, "draining"));
    let (s, _) = json_of(app.get("/healthz").await).await;
    assert_eq!(s, 200, "still alive while draining");
    assert_statuses_declared(&app).await;
}

#[tokio::test]
async fn the_openapi_document_is_served_checked_in_and_shown() {
    let app = spawn().await;
    let r = app.get("/openapi.json").await;
    assert_eq!(r.status(), 200);
    let served = r.text().await.unwrap();
    let generated = splinetrack::http::openapi::document_json();
    assert_eq!(served, generated);
    let path = format!("{}/openapi/openapi.json", env!("CARGO_MANIFEST_DIR"));
    let checked_in = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        checked_in == generated,
        "openapi/openapi.json is out of date: run `cargo run -- openapi > openapi/openapi.json`"
    );
    let doc: Value = serde_json::from_str(&served).unwrap();
    assert_eq!(doc["openapi"], "3.1.0");
    for (path, method) in [
        ("/v1/scenarios", "post"),
        ("/v1/scenarios/{id}", "get"),
        ("/v1/scenarios/{id}/rollouts", "post"),
        ("/v1/rollouts", "post"),
        ("/v1/scenarios/{id}/plot.svg", "get"),
        ("/v1/decompose", "post"),
        ("/v1/plan", "post"),
        ("/v1/fleet/plan", "post"),
        ("/healthz", "get"),
        ("/readyz", "get"),
        ("/version", "get"),
        ("/metrics", "get"),
        ("/openapi.json", "get"),
    ] {
        assert!(!doc["paths"][path][method].is_null(), "{method} {path}");
    }
    // the shared problem responses (src/http/responses.rs) reach every document endpoint, and an
    // endpoint's own entry listed after them replaces theirs
    for path in [
        "/v1/scenarios",
        "/v1/scenarios/{id}/rollouts",
        "/v1/rollouts",
        "/v1/decompose",
        "/v1/plan",
        "/v1/fleet/plan",
    ] {
        let responses = &doc["paths"][path]["post"]["responses"];
        for status in ["400", "413", "415", "422", "500", "503"] {
            let r = &responses[status];
            assert_eq!(
                r["content"]["application/problem+json"]["schema"]["$ref"],
                "#/components/schemas/Problem",
                "{status} of POST {path}"
            );
        }
        assert!(
            !responses["503"]["headers"]["Retry-After"].is_null(),
            "{path}"
        );
    }
    let by_id = &doc["paths"]["/v1/scenarios/{id}/rollouts"]["post"]["responses"];
    assert!(by_id["400"]["description"]
        .as_str()
        .is_some_and(|d| d.contains("invalid_path") && d.contains("malformed_json")));
    assert!(by_id["404"]["description"]
        .as_str()
        .is_some_and(|d| d.contains("/v1/rollouts")));
    let post = &doc["paths"]["/v1/scenarios"]["post"];
    // the examples themselves: tests/suite/openapi_examples.rs
    assert!(!post["requestBody"]["content"]["application/json"]["examples"].is_null());
    assert!(!post["responses"]["200"]["content"]["application/json"]["examples"].is_null());
    for schema in [
        "ScenarioDoc",
        "SolveReport",
        "RolloutDoc",
        "RolloutReport",
        "Problem",
        "ProblemCode",
        "DecomposeRequestDoc",
        "DecomposeReport",
        "PlanRequestDoc",
        "PlanReport",
    ] {
        assert!(
            !doc["components"]["schemas"][schema].is_null(),
            "schema {schema}"
        );
    }
    let r = app.get("/docs/").await;
    assert_eq!(r.status(), 200);
    let html = r.text().await.unwrap();
    assert!(html.contains("swagger"), "Swagger UI's page");
    let r = app.get("/docs/swagger-initializer.js").await;
    assert_eq!(r.status(), 200);
    assert!(r.text().await.unwrap().contains("/openapi.json"));
}

#[tokio::test]
async fn the_healthcheck_and_openapi_subcommands() {
    let app = spawn().await;
    let addr = app.base.trim_start_matches("http://").to_string();
    let run = |args: Vec<String>| {
        tokio::task::spawn_blocking(move || {
            std::process::Command::new(env!("CARGO_BIN_EXE_splinetrack"))
                .args(args)
                .env_remove("SPLINETRACK_ADDR")
                .output()
                .unwrap()
        })
    };
    let ok = run(vec!["healthcheck".into(), "--addr".into(), addr.clone()])
        .await
        .unwrap();
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    app.readiness.set_draining();
    let draining = run(vec!["healthcheck".into(), "--addr".into(), addr.clone()])
        .await
        .unwrap();
    assert!(!draining.status.success(), "not ready while draining");
    let alive = run(vec![
        "healthcheck".into(),
        "--addr".into(),
        addr,
        "--path".into(),
        "/healthz".into(),
    ])
    .await
    .unwrap();
    assert!(alive.status.success());
    let printed = run(vec!["openapi".into()]).await.unwrap();
    assert_eq!(
        String::from_utf8(printed.stdout).unwrap(),
        splinetrack::http::openapi::document_json()
    );
}

#[tokio::test]
async fn every_answer_says_nosniff_and_svg_and_the_docs_have_a_content_security_policy() {
    let app = spawn().await;
    let (status, solved) = json_of(app.post("/v1/scenarios", &two_cells()).await).await;
    assert_eq!(status, 200);
    let id = solved["id"].as_str().unwrap();
    let svg = app.get(&format!("/v1/scenarios/{id}/plot.svg")).await;
    assert_eq!(svg.headers()["content-type"], "image/svg+xml");
    assert_eq!(
        svg.headers()["content-security-policy"],
        "default-src 'none'; style-src 'unsafe-inline'"
    );
    let docs = app.get("/docs/").await;
    assert_eq!(docs.status(), 200);
    let csp = docs.headers()["content-security-policy"].to_str().unwrap();
    assert!(
        csp.starts_with("default-src 'self'") && csp.contains("script-src 'self'"),
        "{csp}"
    );
    let viewer = app.get("/viewer").await;
    assert!(viewer.headers()["content-security-policy"]
        .to_str()
        .unwrap()
        .contains("script-src 'self'"));
    for r in [
        svg,
        docs,
        viewer,
        app.get("/healthz").await,
        app.get("/nope").await,
        app.get("/openapi.json").await,
        app.get(&format!("/v1/scenarios/{id}/controller.h")).await,
        app.get(&format!("/v1/scenarios/{id}/trajectory.csv?dt=0.5"))
            .await,
        app.post("/v1/scenarios", &json!({"cells": 1})).await,
    ] {
        assert_eq!(
            r.headers()["x-content-type-options"],
            "nosniff",
            "{}",
            r.url()
        );
    }
}

#[tokio::test]
async fn made_up_methods_add_no_metric_series() {
    let app = spawn().await;
    let before = app.metrics().await.len();
    for k in 0..300 {
        let method = reqwest::Method::from_bytes(format!("JUNK{k}").as_bytes()).unwrap();
        let r = app
            .client
            .request(method, app.url("/v1/scenarios"))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 405);
    }
    let text = app.metrics().await;
    assert!(!text.contains("JUNK"));
    assert!(text.contains("method=\"other\",route=\"/v1/scenarios\",status=\"405\""));
    assert!(
        text.len() < before + 64 * 1024,
        "/metrics grew from {before} to {} bytes",
        text.len()
    );
}

#[tokio::test]
async fn every_documented_series_is_exposed_with_its_type() {
    let names = documented_series("api.md", "`/metrics` exposes:");
    assert!(names.len() >= 30, "{names:?}");
    let app = spawn().await;
    let r = app.post("/v1/scenarios", &two_cells()).await;
    assert_eq!(r.status(), 200);
    let text = app.metrics().await;
    assert_series_exposed(&text, &names);
    // the text format 0.0.4, not OpenMetrics: no `# EOF`, counters' HELP under their name
    assert!(!text.contains("# EOF"));
    assert!(text.contains("# HELP splinetrack_cell_solves_total "));
}
