//! Rollouts and pictures over HTTP: by id, stateless, and the SVG with random agents.

use crate::helpers::*;
use serde_json::{json, Value};

#[tokio::test]
async fn a_rollout_by_id_and_a_stateless_rollout_give_the_same_report() {
    let app = spawn().await;
    let file = example("worked-example-1-rollout.json");
    let (status, solved) = json_of(app.post("/v1/scenarios", &file["scenario"]).await).await;
    assert_eq!(status, 200);
    let id = solved["id"].as_str().unwrap();
    let (status, by_id) = json_of(
        app.post(&format!("/v1/scenarios/{id}/rollouts"), &file["rollout"])
            .await,
    )
    .await;
    assert_eq!(status, 200, "{by_id}");
    let agents = file["rollout"]["agents"].as_array().unwrap().len()
        + file["rollout"]["random_agents"]["count"].as_u64().unwrap() as usize;
    assert_eq!(by_id["summary"]["agents"], agents);
    assert_eq!(by_id["summary"]["collisions"], 0);
    let path = by_id["agents"][0]["path"].as_array().unwrap();
    assert_eq!(path[0].as_array().unwrap().len(), 3, "rows [t, x, y]");

    let (status, stateless) = json_of(app.post("/v1/rollouts", &file).await).await;
    assert_eq!(status, 200, "{stateless}");
    assert_eq!(stateless, by_id, "the same seeds give the same paths");
    assert_eq!(
        app.service.solver_calls(),
        1,
        "the stateless request used the cache"
    );
    assert_statuses_declared(&app).await;
}

#[tokio::test]
async fn the_stateless_rollout_of_the_figure_eight() {
    let app = spawn().await;
    let file = example("figure-eight-rollout.json");
    let (status, r) = json_of(app.post("/v1/rollouts", &file).await).await;
    assert_eq!(status, 200, "{r}");
    assert_eq!(r["summary"]["agents"], 20);
    assert_eq!(r["summary"]["collisions"], 0);
    // its scenario is now stored under its id
    let (_, solved) = json_of(app.post("/v1/scenarios", &file["scenario"]).await).await;
    assert!(solved["cells"]
        .as_array()
        .unwrap()
        .iter()
        .all(|c| c["cached"] == true));
}

#[tokio::test]
async fn the_picture_is_svg_and_draws_the_agents_asked_for() {
    let app = spawn().await;
    let (_, solved) = json_of(
        app.post("/v1/scenarios", &example("figure-eight.json"))
            .await,
    )
    .await;
    let id = solved["id"].as_str().unwrap();
    let svg_of = |q: &'static str| {
        let url = format!("/v1/scenarios/{id}/plot.svg{q}");
        let app = &app;
        async move {
            let r = app.get(&url).await;
            assert_eq!(r.status(), 200, "{url}");
            assert_eq!(r.headers()["content-type"], "image/svg+xml");
            r.text().await.unwrap()
        }
    };
    let bare = svg_of("").await;
    assert!(bare.contains("<svg"), "an SVG document");
    let with_agents = svg_of("?agents=5&seed=3").await;
    let noisy = svg_of("?agents=5&seed=3&noise=0.5").await;
    assert!(
        with_agents.len() > bare.len(),
        "the agents' paths are drawn"
    );
    assert_ne!(with_agents, noisy, "noise moves the paths");
    assert_eq!(
        with_agents,
        svg_of("?agents=5&seed=3").await,
        "seeded: reproducible"
    );
    let (s, c, pointers, _) = problem_of(
        app.get(&format!("/v1/scenarios/{id}/plot.svg?colour=red"))
            .await,
    )
    .await;
    assert_eq!((s, c.as_str()), (400, "invalid_query"));
    assert_eq!(pointers, vec!["/colour".to_string()]);
    assert_statuses_declared(&app).await;
}

/// A 3-D scenario: a cube cell and a straight segment inside it.
fn cube() -> Value {
    json!({
        "cells": [{"halfspaces": {
            "normals": [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
            "offsets": [1, 1, 1, 1, 1, 1]}}],
        "segments": [{"control_points": [[-0.5, 0, 0], [0.5, 0, 0]], "duration": 2.0}]
    })
}

#[tokio::test]
async fn a_scenario_that_cannot_be_drawn_is_a_422_not_a_500() {
    let app = spawn().await;
    let (status, solved) = json_of(app.post("/v1/scenarios", &cube()).await).await;
    assert_eq!(status, 200, "{solved}");
    assert_eq!(solved["status"], "certified", "{solved}");
    let id = solved["id"].as_str().unwrap();
    let (s, c, _, p) = problem_of(app.get(&format!("/v1/scenarios/{id}/plot.svg")).await).await;
    assert_eq!((s, c.as_str()), (422, "unsupported"), "{p}");
    assert!(p["detail"].as_str().unwrap().contains("2-D"), "{p}");
    let (s, c, _, _) = problem_of(
        app.get(&format!("/v1/scenarios/{id}/plot.svg?agents=3"))
            .await,
    )
    .await;
    assert_eq!((s, c.as_str()), (422, "unsupported"));
    // 3-D rollouts work
    let r = app
        .post(
            &format!("/v1/scenarios/{id}/rollouts"),
            &json!({"agents": [{"start": [0.2, 0.3, -0.4]}]}),
        )
        .await;
    let (s, v) = json_of(r).await;
    assert_eq!(s, 200, "{v}");
    assert_eq!(v["agents"][0]["path"][0].as_array().unwrap().len(), 4);
    assert_statuses_declared(&app).await;
}

/// A tube rollout (method §7): agents drawn in the tube under uniform noise at the disturbance
/// bound all hold their tube; the tube region over a cell certificate is a 422 pointing at it.
#[tokio::test]
async fn a_stateless_tube_rollout_reports_every_agent_in_its_tube() {
    let app = spawn().await;
    let file = example("tube-two-cells-rollout.json");
    let (status, r) = json_of(app.post("/v1/rollouts", &file).await).await;
    assert_eq!(status, 200, "{r}");
    let summary = &r["summary"];
    assert_eq!(summary["agents"], 23, "{summary}");
    assert_eq!(summary["started_in_tube"], 23, "{summary}");
    assert_eq!(summary["tube_held"], 23, "{summary}");
    assert_eq!(summary["collisions"], 0, "{summary}");
    assert!(summary["max_error"].as_f64().unwrap() <= 0.3, "{summary}");
    for a in r["agents"].as_array().unwrap() {
        assert_eq!(a["tube_held"], true, "{a}");
        assert_eq!(a["started_in_tube"], true, "{a}");
        assert_eq!(a["arrived"], true, "{a}");
    }
    // the same random agents over a cell certificate: refused, pointing into the request
    let mut cells = file.clone();
    cells["scenario"] = example("two-cells.json");
    let (s, code, pointers, p) = problem_of(app.post("/v1/rollouts", &cells).await).await;
    assert_eq!((s, code.as_str()), (422, "invalid_document"), "{p}");
    assert_eq!(pointers, ["/rollout/random_agents/region"], "{p}");
    assert_statuses_declared(&app).await;
}

/// `"monitor": true` adds, per path sample, the tracking error and the clearance: one row per
/// sample, within the agent's extremes over every step, the last row the arrival's error; without
/// it the answer has no such rows.
#[tokio::test]
async fn a_monitored_rollout_reports_error_and_clearance_beside_every_sample() {
    let app = spawn().await;
    let mut file = example("figure-eight-rollout.json");
    let (status, plain) = json_of(app.post("/v1/rollouts", &file).await).await;
    assert_eq!(status, 200, "{plain}");
    assert!(plain["agents"][0].get("monitor").is_none());
    file["rollout"]["monitor"] = json!(true);
    let (status, r) = json_of(app.post("/v1/rollouts", &file).await).await;
    assert_eq!(status, 200, "{r}");
    for (i, a) in r["agents"].as_array().unwrap().iter().enumerate() {
        let (path, monitor) = (
            a["path"].as_array().unwrap(),
            a["monitor"].as_array().unwrap(),
        );
        assert_eq!(path.len(), monitor.len(), "agent {i}");
        assert_eq!(a["path"], plain["agents"][i]["path"], "the same simulation");
        let rows: Vec<(f64, f64)> = monitor
            .iter()
            .map(|m| (m[0].as_f64().unwrap(), m[1].as_f64().unwrap()))
            .collect();
        let max_error = a["max_error"].as_f64().unwrap();
        let min_clearance = a["min_clearance"].as_f64().unwrap();
        assert!(
            rows.iter()
                .all(|&(e, c)| e >= 0.0 && e <= max_error + 1e-12 && c >= min_clearance - 1e-12),
            "agent {i}"
        );
        // the samples (every 10th step) catch most of the largest error, which is near the start
        let largest = rows.iter().map(|r| r.0).fold(0.0, f64::max);
        assert!(
            largest > 0.5 * max_error,
            "agent {i}: {largest} against {max_error}"
        );
        let last = rows.last().unwrap().0;
        assert!(
            (last - a["final_error"].as_f64().unwrap()).abs() < 1e-6,
            "agent {i}: {last}"
        );
    }
}
