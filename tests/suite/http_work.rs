//! Bounded work against the real server: jobs stop at their deadline or when their client goes
//! away, work that can never fit is refused as too large (not as a temporary overload), invalid
//! requests are refused before they queue, and plans are first-class results (stored, cached,
//! solved through the cell cache).

use std::f64::consts::TAU;
use std::sync::Arc;
use std::time::Duration;

use serde_json::{json, Value};

use splinetrack::config::ServeConfig;

use crate::helpers::{
    config, example, json_of, metric, problem_of, spawn, spawn_config, spawn_gated, until,
};

/// The figure-eight with `agents` random unicycles over `horizon` seconds at `dt`.
fn heavy_rollout(agents: usize, dt: f64, horizon: f64) -> Value {
    json!({
        "scenario": example("figure-eight.json"),
        "rollout": {"random_agents": {"count": agents, "seed": 1}, "model": {"kind": "unicycle", "lookahead": 0.1},
                    "dt": dt, "horizon": horizon, "sample_every": 100000}
    })
}

/// A server with one worker whose limits admit [`endless_rollout`].
fn one_worker_for_endless_work() -> ServeConfig {
    let mut cfg = config();
    cfg.workers = 1;
    cfg.limits.max_steps_per_agent = 1 << 40;
    cfg.limits.max_agent_steps = 1 << 50;
    cfg
}

/// 1000 unicycles for 10⁸ steps each: days of work on one worker, so that a worker freed while
/// a test waits (at most two minutes) proves the job was stopped, on a machine however loaded.
fn endless_rollout() -> Value {
    json!({
        "scenario": example("figure-eight.json"),
        "rollout": {"random_agents": {"count": 1000, "seed": 1}, "model": {"kind": "unicycle", "lookahead": 0.1},
                    "dt": 1e-3, "horizon": 1e5, "sample_every": 1_000_000_000u64}
    })
}

#[tokio::test]
async fn a_rollout_past_its_deadline_stops_and_frees_its_worker() {
    let mut cfg = one_worker_for_endless_work();
    cfg.deadline = Duration::from_millis(300);
    let app = spawn_config(cfg).await;
    let r = app.post("/v1/rollouts", &endless_rollout()).await;
    let (s, code, _, p) = problem_of(r).await;
    assert_eq!((s, code.as_str()), (503, "deadline_exceeded"), "{p}");
    let svc = app.service.clone();
    // polled every 4096 steps of one agent: the job stops, it does not run its days
    until("the rollout's worker is free again", || svc.busy() == 0).await;
}

#[tokio::test]
async fn a_rollout_whose_client_went_away_stops() {
    let app = Arc::new(spawn_config(one_worker_for_endless_work()).await);
    let body = endless_rollout();
    let request = {
        let app = app.clone();
        tokio::spawn(async move { app.post("/v1/rollouts", &body).await })
    };
    let svc = app.service.clone();
    until("the rollout runs", || svc.busy() == 1).await;
    request.abort();
    until("the rollout's worker is free again", || svc.busy() == 0).await;
}

#[tokio::test]
async fn a_small_rollout_request_for_a_huge_amount_of_work_is_too_large() {
    let app = spawn().await;
    // 1000 unicycles at dt 1e-4 over 100 s: 10⁹ agent-steps, minutes of work
    let r = app
        .post("/v1/rollouts", &heavy_rollout(1000, 1e-4, 100.0))
        .await;
    let (s, code, pointers, p) = problem_of(r).await;
    assert_eq!((s, code.as_str()), (413, "too_large"), "{p}");
    assert_eq!(pointers, ["/rollout/horizon"], "{p}");
    assert!(p["errors"][0]["message"]
        .as_str()
        .unwrap()
        .contains("agent-steps"));
    assert_eq!(app.service.solver_calls(), 0, "refused before any work");
}

#[tokio::test]
async fn a_rollout_whose_answer_would_be_huge_is_refused_before_it_runs() {
    let app = spawn().await;
    // every step of 200 agents over 60 s sampled: ~70 MB of paths
    let body = json!({
        "scenario": example("figure-eight.json"),
        "rollout": {"random_agents": {"count": 200, "seed": 1}, "dt": 0.01, "horizon": 60.0, "sample_every": 1}
    });
    let r = app.post("/v1/rollouts", &body).await;
    let (s, code, pointers, p) = problem_of(r).await;
    assert_eq!((s, code.as_str()), (413, "too_large"), "{p}");
    assert_eq!(pointers, ["/rollout/sample_every"], "{p}");
    assert_eq!(app.service.solver_calls(), 0, "refused before the solve");
    // sampled less often, the same rollout is answered, and within the limit
    let mut body = body;
    body["rollout"]["sample_every"] = json!(100);
    let r = app.post("/v1/rollouts", &body).await;
    assert_eq!(r.status(), 200);
    assert!(r.bytes().await.unwrap().len() < 16 << 20);
}

/// A star-shaped room whose `n` spikes are all seen from its centre.
fn star(n: usize) -> Value {
    let ring: Vec<[f64; 2]> = (0..n)
        .map(|k| {
            let t = TAU * k as f64 / n as f64;
            let r = if k % 2 == 0 { 100.0 } else { 10.0 };
            [r * t.cos(), r * t.sin()]
        })
        .collect();
    json!({"map": {"boundary": ring, "holes": []}})
}

#[tokio::test]
async fn a_star_shaped_map_is_too_much_work_for_the_decomposition() {
    let app = spawn().await;
    // 4000 spikes: ~10⁷ wall tests and millions of overlapping pairs, were it decomposed; a 413,
    // not the 503 of the (default, 30 s) deadline: refused by its estimate, not by the clock
    let r = app.post("/v1/decompose", &star(8000)).await;
    let (s, code, pointers, p) = problem_of(r).await;
    assert_eq!((s, code.as_str()), (413, "too_large"), "{p}");
    assert_eq!(pointers, ["/map"], "{p}");
    // a small star decomposes
    assert_eq!(app.post("/v1/decompose", &star(16)).await.status(), 200);
}

#[tokio::test]
async fn a_plan_over_thousands_of_identical_cells_is_refused_at_once() {
    let app = spawn().await;
    let cell = json!({"vertices": [[0, 0], [10, 0], [10, 10], [0, 10]]});
    let body = json!({"cells": vec![cell; 2000], "start": [1, 1], "goal": [9, 9], "speed": 1.0});
    let r = app.post("/v1/plan", &body).await;
    let (s, code, pointers, p) = problem_of(r).await;
    assert_eq!((s, code.as_str()), (413, "too_large"), "{p}");
    assert_eq!(pointers, ["/cells"], "{p}");
    assert_eq!(
        app.service.solver_calls(),
        0,
        "refused before any cell was solved"
    );
}

#[tokio::test]
async fn an_invalid_plan_is_refused_while_the_workers_are_busy() {
    let mut cfg = config();
    cfg.workers = 1;
    let (app, gate) = spawn_gated(cfg).await;
    let busy = {
        let app = app.clone();
        tokio::spawn(async move { app.post("/v1/plan", &example("plan-corridor.json")).await })
    };
    gate.started(1).await; // the only worker is inside the plan
    let mut bad = example("plan-corridor.json");
    bad["speed"] = json!(-1.0);
    let r = app.post("/v1/plan", &bad).await;
    let (s, _, pointers, p) = problem_of(r).await;
    assert_eq!(
        (s, pointers.as_slice()),
        (422, &["/speed".to_string()][..]),
        "{p}"
    );
    let mut bad_map = example("map-corridor.json");
    bad_map["map"]["coordinates"][0][2] = json!([10, -4]);
    let r = app.post("/v1/decompose", &bad_map).await;
    assert_eq!(r.status(), 422);
    gate.open();
    assert_eq!(busy.await.unwrap().status(), 200);
}

#[tokio::test]
async fn a_plan_is_stored_cached_and_solved_through_the_cell_cache() {
    let app = spawn().await;
    let request = example("plan-corridor.json");
    let (s, planned) = json_of(app.post("/v1/plan", &request).await).await;
    assert_eq!(s, 200, "{planned}");
    let solves = app.service.solver_calls();
    assert!(
        solves > 0,
        "the plan's cells were solved by the service's solver"
    );
    // its scenario is stored: fetched and rolled out by id, without solving again
    let id = planned["result"]["id"].as_str().unwrap();
    let (s, got) = json_of(app.get(&format!("/v1/scenarios/{id}")).await).await;
    assert_eq!(s, 200, "{got}");
    assert_eq!(got["status"], planned["result"]["status"]);
    let rollout = json!({"random_agents": {"count": 3, "seed": 2}, "sample_every": 1000});
    let (s, rolled) = json_of(
        app.post(&format!("/v1/scenarios/{id}/rollouts"), &rollout)
            .await,
    )
    .await;
    assert_eq!(s, 200, "{rolled}");
    assert_eq!(rolled["summary"]["collisions"], 0);
    // the same plan again: the same answer from the plan cache, no solve
    let (s, again) = json_of(app.post("/v1/plan", &request).await).await;
    assert_eq!(s, 200);
    assert_eq!(again, planned);
    assert_eq!(app.service.solver_calls(), solves);
    let m = app.metrics().await;
    assert_eq!(
        metric(&m, "splinetrack_cache_hits_total{cache=\"plan\"}"),
        Some(1.0)
    );
    // POSTing the plan's scenario finds every cell in the cell cache
    let (s, solved) = json_of(app.post("/v1/scenarios", &planned["scenario"]).await).await;
    assert_eq!(s, 200, "{solved}");
    assert_eq!(solved["id"], planned["result"]["id"]);
    assert_eq!(app.service.solver_calls(), solves);
}

#[tokio::test]
async fn healthz_says_degraded_while_long_jobs_hold_every_worker() {
    let mut cfg = config();
    cfg.workers = 1;
    // no reserve thread: the one cell's solve takes the one worker (a reserve thread would take
    // it and leave the worker free, which is not degraded)
    cfg.reserve_workers = 0;
    let (app, gate) = spawn_gated(cfg).await;
    let health = |app: Arc<crate::helpers::TestApp>| async move {
        let (s, v) = json_of(app.get("/healthz").await).await;
        assert_eq!(s, 200, "alive either way");
        v
    };
    assert_eq!(health(app.clone()).await["status"], "ok");
    let busy = {
        let app = app.clone();
        tokio::spawn(async move {
            app.post("/v1/scenarios", &example("worked-example-1.json"))
                .await
        })
    };
    gate.started(1).await;
    let mut degraded = Value::Null;
    for _ in 0..600 {
        degraded = health(app.clone()).await;
        if degraded["status"] == "degraded" {
            break;
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    assert_eq!(degraded["status"], "degraded", "{degraded}");
    assert!(degraded["detail"]
        .as_str()
        .unwrap()
        .contains("every worker"));
    gate.open();
    assert_eq!(busy.await.unwrap().status(), 200);
    let svc = app.service.clone();
    until("the worker is free", || svc.busy() == 0).await;
    assert_eq!(health(app.clone()).await["status"], "ok");
}

#[tokio::test]
async fn answers_over_the_response_limit_are_refused_with_the_limit_named() {
    let mut cfg = config();
    cfg.max_response = 2000;
    let app = spawn_config(cfg).await;
    // a decomposition's and a plan's size are known once written
    for (path, doc, pointer) in [
        ("/v1/decompose", example("map-room-20-pillars.json"), "/map"),
        ("/v1/plan", example("plan-room-20-pillars.json"), ""),
        ("/v1/fleet/plan", example("fleet-crossing.json"), "/robots"),
    ] {
        let (s, code, pointers, p) = problem_of(app.post(path, &doc).await).await;
        assert_eq!((s, code.as_str()), (413, "too_large"), "{path}: {p}");
        assert_eq!(pointers, [pointer], "{p}");
        assert!(
            p["errors"][0]["message"]
                .as_str()
                .unwrap()
                .contains("2000 bytes"),
            "{p}"
        );
    }
    // a picture's agents are bounded before they are simulated
    let (_, v) = json_of(
        app.post("/v1/scenarios", &example("figure-eight.json"))
            .await,
    )
    .await;
    let id = v["id"].as_str().unwrap();
    let r = app
        .get(&format!("/v1/scenarios/{id}/plot.svg?agents=50"))
        .await;
    let (s, _, pointers, p) = problem_of(r).await;
    assert_eq!(
        (s, pointers.as_slice()),
        (413, &["/agents".to_string()][..]),
        "{p}"
    );
}

#[tokio::test]
async fn a_unicycle_rollout_at_extreme_speeds_stops_at_its_deadline_too() {
    let mut cfg = one_worker_for_endless_work();
    cfg.deadline = Duration::from_millis(300);
    let app = spawn_config(cfg).await;
    // a look-ahead of 1 µm: up to 4096 RK4 substeps per step, polled by substeps, not steps;
    // 100 agents over 10⁴ s of them are days of work
    let body = json!({
        "scenario": example("figure-eight.json"),
        "rollout": {"random_agents": {"count": 100, "seed": 1},
                    "model": {"kind": "unicycle", "lookahead": 1e-6},
                    "horizon": 1e4, "sample_every": 1_000_000_000u64}
    });
    let (s, code, _, p) = problem_of(app.post("/v1/rollouts", &body).await).await;
    assert_eq!((s, code.as_str()), (503, "deadline_exceeded"), "{p}");
    let svc = app.service.clone();
    until("the rollout's worker is free again", || svc.busy() == 0).await;
}

#[tokio::test]
async fn a_plan_is_not_bound_by_the_queue_and_a_cached_plan_keeps_its_scenario() {
    // a queue of one job: a scenario of two cells is too large to solve, but a plan solves its
    // cells inside its own job, and its route has several
    let mut cfg = config();
    cfg.queue = 1;
    cfg.cache_entries = 1;
    let app = spawn_config(cfg).await;
    let (s, planned) = json_of(app.post("/v1/plan", &example("plan-corridor.json")).await).await;
    assert_eq!(s, 200, "{planned}");
    assert!(planned["scenario"]["cells"].as_array().unwrap().len() > 1);
    // another scenario evicts the plan's from the one-entry scenario cache
    let id = planned["result"]["id"].as_str().unwrap().to_string();
    assert_eq!(
        app.post("/v1/scenarios", &example("worked-example-1.json"))
            .await
            .status(),
        200
    );
    assert_eq!(app.get(&format!("/v1/scenarios/{id}")).await.status(), 404);
    // the same plan again is planned again (its cached answer would name a scenario that is
    // gone), and its scenario can be fetched
    let (s, again) = json_of(app.post("/v1/plan", &example("plan-corridor.json")).await).await;
    assert_eq!(s, 200);
    assert_eq!(again["result"]["id"], planned["result"]["id"]);
    assert_eq!(app.get(&format!("/v1/scenarios/{id}")).await.status(), 200);
}

#[tokio::test]
async fn a_unicycle_rollout_counts_its_substeps_against_the_agent_steps_limit() {
    let app = spawn().await;
    // with a gain bound of 10⁵ every step of a unicycle takes 4096 RK4 substeps
    let mut scenario = example("figure-eight.json");
    scenario["parameters"]["max_gain"] = json!(1e5);
    let body = json!({
        "scenario": scenario,
        "rollout": {"random_agents": {"count": 10, "seed": 1},
                    "model": {"kind": "unicycle", "lookahead": 0.1}, "sample_every": 100000}
    });
    let (s, code, pointers, p) = problem_of(app.post("/v1/rollouts", &body).await).await;
    assert_eq!((s, code.as_str()), (413, "too_large"), "{p}");
    assert_eq!(pointers, ["/rollout/horizon"], "{p}");
    assert!(
        p["errors"][0]["message"]
            .as_str()
            .unwrap()
            .contains("4096 unicycle substeps"),
        "{p}"
    );
    // as integrators, the same agents are well within the limit
    let mut body = body;
    body["rollout"]["model"] = json!({"kind": "integrator"});
    assert_eq!(app.post("/v1/rollouts", &body).await.status(), 200);
}
