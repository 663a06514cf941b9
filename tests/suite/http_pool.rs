//! The worker pool behind the API: single flight, overload, deadlines, disconnects, panics and a
//! graceful shutdown. Slow jobs are made with a gate the test opens (no sleeps as synchronization);
//! waits are for states ("two solves started"), never timing assertions.

use std::sync::Arc;
use std::time::Duration;

use crate::helpers::*;
use axum::routing::get;
use serde_json::json;
use splinetrack::service::{Cost, Deadline, ServiceError};
use splinetrack_core::synthesis::{solve_cell, CellProblem, CellSolution, SynthesisSettings};

#[tokio::test]
async fn concurrent_identical_posts_solve_once() {
    let (app, gate) = spawn_gated(config()).await;
    let doc = example("worked-example-1.json");
    let first = {
        let (app, doc) = (app.clone(), doc.clone());
        tokio::spawn(async move { json_of(app.post("/v1/scenarios", &doc).await).await })
    };
    gate.started(1).await;
    let others: Vec<_> = (0..7)
        .map(|_| {
            let (app, doc) = (app.clone(), doc.clone());
            tokio::spawn(async move { json_of(app.post("/v1/scenarios", &doc).await).await })
        })
        .collect();
    let svc = app.service.clone();
    until("seven requests joined the flight", || {
        svc.flight_joins() == 7
    })
    .await;
    gate.open();
    let mut ids = Vec::new();
    for h in std::iter::once(first).chain(others) {
        let (status, v) = h.await.unwrap();
        assert_eq!(status, 200, "{v}");
        assert_eq!(
            v["cells"][0]["cached"], false,
            "a joined flight is not a cache hit"
        );
        ids.push(v["id"].clone());
    }
    assert!(ids.windows(2).all(|w| w[0] == w[1]));
    assert_eq!(app.service.solver_calls(), 1);
    let m = app.metrics().await;
    assert_eq!(
        metric(&m, "splinetrack_single_flight_joins_total"),
        Some(7.0)
    );
}

#[tokio::test]
async fn concurrent_identical_posts_with_the_real_solver_solve_once() {
    let app = Arc::new(spawn().await);
    let doc = two_cells();
    let handles: Vec<_> = (0..12)
        .map(|_| {
            let (app, doc) = (app.clone(), doc.clone());
            tokio::spawn(async move { app.post("/v1/scenarios", &doc).await.status() })
        })
        .collect();
    for h in handles {
        assert_eq!(h.await.unwrap(), 200);
    }
    assert_eq!(app.service.solver_calls(), 2, "two cells, each solved once");
}

#[tokio::test]
async fn an_overload_is_answered_at_once_with_503_and_retry_after() {
    let mut cfg = config();
    cfg.workers = 1;
    cfg.reserve_workers = 0; // one thread in all: the queue alone
    cfg.queue = 1;
    let (app, gate) = spawn_gated(cfg).await;
    // a request with more jobs than the queue holds can never fit: too large, not overloaded
    let r = app.post("/v1/scenarios", &two_cells()).await;
    assert!(r.headers().get("retry-after").is_none());
    let (s, c, pointers, p) = problem_of(r).await;
    assert_eq!((s, c.as_str()), (413, "too_large"), "{p}");
    assert_eq!(pointers[0], "/cells", "{p}");
    assert_eq!(app.service.solver_calls(), 0);

    let busy = {
        let app = app.clone();
        tokio::spawn(async move { app.post("/v1/scenarios", &one_cell(4.0)).await.status() })
    };
    gate.started(1).await; // the only worker is busy
    let queued = {
        let app = app.clone();
        tokio::spawn(async move { app.post("/v1/scenarios", &one_cell(5.0)).await.status() })
    };
    let svc = app.service.clone();
    until("the second job is queued", || svc.queued() == 1).await;
    let r = app.post("/v1/scenarios", &one_cell(6.0)).await;
    let retry: u64 = r.headers()["retry-after"]
        .to_str()
        .unwrap()
        .parse()
        .unwrap();
    assert!(retry >= 1);
    let (s, c, _, p) = problem_of(r).await;
    assert_eq!((s, c.as_str()), (503, "overloaded"));
    assert_eq!(p["retry_after"], retry);
    // health and cached answers do not queue
    assert_eq!(app.get("/healthz").await.status(), 200);
    gate.open();
    assert_eq!(busy.await.unwrap(), 200);
    assert_eq!(queued.await.unwrap(), 200);
    assert_eq!(
        app.post("/v1/scenarios", &one_cell(6.0)).await.status(),
        200
    );
    let m = app.metrics().await;
    assert_eq!(
        metric(&m, "splinetrack_requests_shed_total{reason=\"queue_full\"}"),
        Some(1.0),
        "the request that can never fit was refused, not shed"
    );
    assert_statuses_declared(&app).await;
}

#[tokio::test]
async fn past_the_deadline_a_request_gets_503_and_its_queued_jobs_are_dropped() {
    let mut cfg = config();
    cfg.workers = 1;
    cfg.reserve_workers = 0; // one thread in all: the queue alone
    cfg.deadline = Duration::from_millis(300);
    let (app, gate) = spawn_gated(cfg).await;
    // two requests of one cell each, one worker blocked by the gate: neither can finish in time
    let a = {
        let app = app.clone();
        tokio::spawn(
            async move { problem_of(app.post("/v1/scenarios", &one_cell(4.0)).await).await },
        )
    };
    let b = {
        let app = app.clone();
        tokio::spawn(
            async move { problem_of(app.post("/v1/scenarios", &one_cell(5.0)).await).await },
        )
    };
    for h in [a, b] {
        let (s, c, _, p) = h.await.unwrap();
        assert_eq!((s, c.as_str()), (503, "deadline_exceeded"), "{p}");
    }
    // at most one job ran (one worker); the other was queued and has been dropped
    assert_eq!(app.service.queued(), 0);
    let m = app.metrics().await;
    assert!(
        metric(&m, "splinetrack_jobs_dropped_total").unwrap() >= 1.0,
        "{m}"
    );
    assert_eq!(
        metric(&m, "splinetrack_requests_shed_total{reason=\"deadline\"}"),
        Some(2.0)
    );
    gate.open();
    let svc = app.service.clone();
    until("the worker is idle", || {
        svc.busy() == 0 && svc.queued() == 0
    })
    .await;
    assert!(app.service.solver_calls() <= 1, "a dropped job never ran");
    assert_statuses_declared(&app).await;
}

#[tokio::test]
async fn a_client_that_goes_away_does_not_cancel_a_solve_another_waits_for() {
    let (app, gate) = spawn_gated(config()).await;
    let doc = example("worked-example-1.json");
    let leaver = {
        let (app, doc) = (app.clone(), doc.clone());
        tokio::spawn(async move { app.post("/v1/scenarios", &doc).await.status() })
    };
    gate.started(1).await;
    let stayer = {
        let (app, doc) = (app.clone(), doc.clone());
        tokio::spawn(async move { json_of(app.post("/v1/scenarios", &doc).await).await })
    };
    let svc = app.service.clone();
    until("the second request joined", || svc.flight_joins() == 1).await;
    leaver.abort(); // drops its connection
    let _ = leaver.await;
    gate.open();
    let (s, v) = stayer.await.unwrap();
    assert_eq!(s, 200, "{v}");
    assert_eq!(app.service.solver_calls(), 1);
}

#[tokio::test]
async fn a_queued_solve_nobody_waits_for_any_more_is_dropped() {
    let mut cfg = config();
    cfg.workers = 1;
    cfg.reserve_workers = 0; // one thread in all: the queue alone
    let (app, gate) = spawn_gated(cfg).await;
    let busy = {
        let app = app.clone();
        tokio::spawn(async move { app.post("/v1/scenarios", &one_cell(4.0)).await.status() })
    };
    gate.started(1).await;
    let leaver = {
        let app = app.clone();
        tokio::spawn(async move { app.post("/v1/scenarios", &one_cell(5.0)).await.status() })
    };
    let svc = app.service.clone();
    until("the second job is queued", || svc.queued() == 1).await;
    leaver.abort();
    let _ = leaver.await;
    until("the abandoned job left the queue", || svc.queued() == 0).await;
    gate.open();
    assert_eq!(busy.await.unwrap(), 200);
    until("the worker is idle", || svc.busy() == 0).await;
    assert_eq!(
        app.service.solver_calls(),
        1,
        "the abandoned solve never ran"
    );
}

#[tokio::test]
async fn a_panic_in_a_worker_or_a_handler_is_an_opaque_500_and_the_server_goes_on() {
    // the solver panics on one particular duration
    let solver = Arc::new(|p: &CellProblem, s: &SynthesisSettings| -> CellSolution {
        if (p.segment.duration() - 13.0).abs() < 1e-12 {
            panic!("secret internal detail");
        }
        solve_cell(p, s)
    });
    let extra = axum::Router::new().route(
        "/test/panic",
        get(|| async {
            if std::hint::black_box(true) {
                panic!("another secret");
            }
            "unreachable"
        }),
    );
    let app = spawn_with(config(), solver, Some(extra)).await;
    let (s, c, _, p) = problem_of(app.post("/v1/scenarios", &one_cell(13.0)).await).await;
    assert_eq!((s, c.as_str()), (500, "internal"));
    assert!(!p.to_string().contains("secret"), "{p}");
    let (s, c, _, p) = problem_of(app.get("/test/panic").await).await;
    assert_eq!((s, c.as_str()), (500, "internal"));
    assert!(!p.to_string().contains("secret"), "{p}");
    // the server and its workers go on; the failed solve was not cached
    assert_eq!(
        app.post("/v1/scenarios", &one_cell(4.0)).await.status(),
        200
    );
    assert_eq!(app.get("/healthz").await.status(), 200);
    let (s, _, _, _) = problem_of(app.post("/v1/scenarios", &one_cell(13.0)).await).await;
    assert_eq!(s, 500);
    assert_eq!(app.service.solver_calls(), 3);
    let m = app.metrics().await;
    assert_eq!(
        metric(&m, "splinetrack_solver_status_total{status=\"panicked\"}"),
        Some(2.0)
    );
}

#[tokio::test]
async fn a_graceful_shutdown_lets_the_request_in_flight_finish() {
    let gate = Gate::new();
    let mut app = spawn_with(config(), gate.solver(), None).await;
    let client = app.client.clone();
    let url = app.url("/v1/scenarios");
    let in_flight = tokio::spawn(async move {
        let r = client
            .post(url)
            .json(&example("worked-example-1.json"))
            .send()
            .await
            .expect("answered despite the shutdown");
        json_of(r).await
    });
    gate.started(1).await;
    app.begin_shutdown();
    let readiness = app.readiness.clone();
    until("readiness went false", || !readiness.is_ready()).await;
    let server = app.server.take().unwrap();
    assert!(
        !server.is_finished(),
        "the server waits for the request in flight"
    );
    gate.open();
    let (s, v) = in_flight.await.unwrap();
    assert_eq!(s, 200, "{v}");
    assert_eq!(v["status"], "certified");
    tokio::time::timeout(Duration::from_secs(120), server)
        .await
        .expect("the server stops once the request finished")
        .unwrap();
    // and it no longer accepts connections
    assert!(crate::helpers::client()
        .get(app.url("/healthz"))
        .send()
        .await
        .is_err());
}

#[tokio::test]
async fn a_rollout_or_a_picture_past_the_deadline_is_a_503_too() {
    let mut cfg = config();
    cfg.workers = 1;
    // no reserve thread: a one-agent rollout is cheap, and would not wait for the worker
    cfg.reserve_workers = 0;
    cfg.deadline = Duration::from_millis(300);
    let app = Arc::new(spawn_config(cfg).await);
    // a stored scenario: one cell, solved well within the deadline... unless the machine is very
    // busy, so retry the solve until it is stored (a cached answer needs no worker)
    let mut id = None;
    for _ in 0..100 {
        let r = app.post("/v1/scenarios", &one_cell(4.0)).await;
        if r.status() == 200 {
            id = Some(json_of(r).await.1["id"].as_str().unwrap().to_string());
            break;
        }
    }
    let id = id.expect("the scenario was stored");
    // the only worker is held by a job the test releases; rollout and picture jobs queue behind it
    let hold = Gate::new();
    let holder = {
        let (app, job) = (app.clone(), hold.clone());
        let until = Deadline::after(std::time::Instant::now(), Duration::from_secs(120));
        tokio::spawn(async move {
            app.service
                .compute(Cost::Unestimated, until, move |_| job.block())
                .await
        })
    };
    hold.started(1).await;
    let r = app
        .post(
            &format!("/v1/scenarios/{id}/rollouts"),
            &json!({"agents": [{"start": [1.0, 0.5]}]}),
        )
        .await;
    let (s, c, _, _) = problem_of(r).await;
    assert_eq!((s, c.as_str()), (503, "deadline_exceeded"));
    let (s, c, _, _) = problem_of(app.get(&format!("/v1/scenarios/{id}/plot.svg")).await).await;
    assert_eq!((s, c.as_str()), (503, "deadline_exceeded"));
    assert_eq!(app.service.queued(), 0, "their jobs were dropped");
    hold.open();
    holder.await.unwrap().unwrap();
    assert_statuses_declared(&app).await;
}

#[tokio::test]
async fn cheap_requests_are_answered_while_heavy_work_holds_every_worker() {
    let mut cfg = config();
    cfg.workers = 1;
    cfg.reserve_workers = 1;
    let app = Arc::new(spawn_config(cfg).await);
    // the only general worker is held by a heavy job the test releases; a second heavy job waits
    let hold = Gate::new();
    let by = Deadline::after(std::time::Instant::now(), Duration::from_secs(120));
    let holder = {
        let (app, job) = (app.clone(), hold.clone());
        tokio::spawn(async move {
            app.service
                .compute(Cost::Unestimated, by, move |_| job.block())
                .await
        })
    };
    hold.started(1).await;
    let waiting = {
        let app = app.clone();
        tokio::spawn(async move { app.service.compute(Cost::Unestimated, by, |_| 7).await })
    };
    let svc = app.service.clone();
    until("the second heavy job is queued", || svc.queued() == 1).await;
    // a two-cell scenario, its trajectory and its controller: cheap, on the reserve thread
    let (status, solved) = json_of(app.post("/v1/scenarios", &two_cells()).await).await;
    assert_eq!(status, 200, "{solved}");
    assert_eq!(solved["status"], "certified", "{solved}");
    let id = solved["id"].as_str().unwrap();
    for path in ["trajectory?dt=0.5", "trajectory.csv?dt=0.5", "controller"] {
        let r = app.get(&format!("/v1/scenarios/{id}/{path}")).await;
        assert_eq!(r.status(), 200, "{path}");
    }
    // a rollout of one agent (a few hundred agent-steps) is cheap by its estimate
    let (status, rolled) = json_of(
        app.post(
            &format!("/v1/scenarios/{id}/rollouts"),
            &json!({"agents": [{"start": [1.0, 0.5]}]}),
        )
        .await,
    )
    .await;
    assert_eq!(status, 200, "{rolled}");
    assert_eq!(
        rolled["agents"].as_array().map(Vec::len),
        Some(1),
        "{rolled}"
    );
    let m = app.metrics().await;
    let lane = |name: &str, lane: &str| metric(&m, &format!("{name}{{lane=\"{lane}\"}}"));
    assert_eq!(
        lane("splinetrack_lane_jobs_queued", "heavy"),
        Some(1.0),
        "{m}"
    );
    assert_eq!(
        lane("splinetrack_lane_jobs_running", "heavy"),
        Some(1.0),
        "{m}"
    );
    assert!(
        lane("splinetrack_lane_jobs_started_total", "cheap") >= Some(6.0),
        "{m}"
    );
    assert_eq!(metric(&m, "splinetrack_reserve_workers"), Some(1.0), "{m}");
    // the heavy work was not refused: it waits for its turn
    hold.open();
    holder.await.unwrap().unwrap();
    assert_eq!(waiting.await.unwrap().unwrap(), 7);
    assert_statuses_declared(&app).await;
}

#[tokio::test]
async fn work_that_cannot_start_before_its_deadline_is_refused_at_once_not_queued() {
    let mut cfg = config();
    cfg.workers = 1;
    cfg.reserve_workers = 0;
    let app = Arc::new(spawn_config(cfg).await);
    let after = |ms| Deadline::after(std::time::Instant::now(), Duration::from_millis(ms));
    // the heavy lane learns its jobs' time: 200 ms
    app.service
        .compute(Cost::Unestimated, after(10_000), |_| {
            std::thread::sleep(Duration::from_millis(200))
        })
        .await
        .unwrap();
    // the only worker is held
    let hold = Gate::new();
    let holder = {
        let (app, job) = (app.clone(), hold.clone());
        tokio::spawn(async move {
            app.service
                .compute(Cost::Unestimated, after(120_000), move |_| job.block())
                .await
        })
    };
    hold.started(1).await;
    // the held job and this one are about 400 ms of work for one thread: a request with 300 ms
    // left is refused at once, with nothing queued, and told when to come back
    let refused = app
        .service
        .compute(Cost::Unestimated, after(300), |_| 1)
        .await;
    match refused {
        Err(ServiceError::Backlogged {
            lane,
            backlog,
            left,
            retry_after,
        }) => {
            assert_eq!(lane.name(), "heavy");
            assert!(backlog > left, "{backlog:?} {left:?}");
            assert!(backlog >= Duration::from_millis(390), "{backlog:?}");
            assert!(retry_after >= Duration::from_secs(1), "{retry_after:?}");
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(app.service.queued(), 0, "nothing was queued");
    let m = app.metrics().await;
    assert_eq!(
        metric(&m, "splinetrack_requests_shed_total{reason=\"backlog\"}"),
        Some(1.0),
        "{m}"
    );
    // one with time for it waits for its turn, and runs once the worker is free
    let waiting = {
        let app = app.clone();
        tokio::spawn(async move {
            app.service
                .compute(Cost::Unestimated, after(5_000), |_| 2)
                .await
        })
    };
    let svc = app.service.clone();
    until("the job with time for it is queued", || svc.queued() == 1).await;
    hold.open();
    holder.await.unwrap().unwrap();
    assert_eq!(waiting.await.unwrap().unwrap(), 2);
}

#[tokio::test]
async fn a_small_compressed_grid_of_many_cells_is_read_on_a_worker_not_inline() {
    use base64::Engine;
    let app = spawn_config(config()).await;
    // 1000 × 1000 free cells in a PNG of a few KB: its cost is its cells, not its bytes
    let mut image = Vec::new();
    {
        let mut e = png::Encoder::new(&mut image, 1000, 1000);
        e.set_color(png::ColorType::Grayscale);
        let mut w = e.write_header().unwrap();
        w.write_image_data(&vec![254u8; 1_000_000]).unwrap();
    }
    assert!(image.len() < 20_000, "{} bytes", image.len());
    let doc = json!({"map": {"occupancy_grid": {
        "image": base64::engine::general_purpose::STANDARD.encode(&image),
        "resolution": 0.05, "origin": [0.0, 0.0, 0.0]}}});
    let (status, v) = json_of(app.post("/v1/decompose", &doc).await).await;
    assert_eq!(status, 200, "{v}");
    let m = app.metrics().await;
    // the grid's reading and its decomposition, both on a worker (the reading of a million
    // cells in the cheap lane), none inline on the async runtime's threads
    let started = |lane: &str| {
        metric(
            &m,
            &format!("splinetrack_lane_jobs_started_total{{lane=\"{lane}\"}}"),
        )
        .unwrap_or(0.0)
    };
    assert_eq!(started("cheap") + started("heavy"), 2.0, "{m}");
}
