//! Replicas sharing one store: real `redis-server`s (one per test), real servers on free ports.
//! What one replica stored resolves on the others for every stored kind; a value someone else
//! wrote is verified and never served unless it proves itself; a store that goes away costs no
//! request its answer, and sharing resumes when it is back.

use std::sync::Arc;
use std::time::{Duration, Instant};

use redis::AsyncCommands;
use serde_json::{json, Value};
use splinetrack::config::{ServeConfig, StoreConfig};
use splinetrack::service::store::seal;
use splinetrack::service::store::StoreSettings;
use splinetrack::service::{CellSolver, Clarabel};
use splinetrack_core::synthesis::{solve_cell, CellProblem, CellSolution, SynthesisSettings};

use crate::helpers::redis::RedisServer;
use crate::helpers::{
    assert_series_exposed, config, documented_series, example, json_of, metric, problem_of,
    spawn_config, spawn_with, two_cells, TestApp,
};

fn with_store(url: String, secret: Option<&str>) -> ServeConfig {
    ServeConfig {
        store: Some(StoreConfig {
            url,
            password: None,
            settings: StoreSettings {
                secret: secret.map(|s| s.as_bytes().to_vec()),
                // a loaded test machine must not turn every call into a timeout
                timeout: Duration::from_secs(2),
                cooldown: Duration::from_millis(300),
                lock_wait: Duration::from_secs(5),
                ..StoreSettings::default()
            },
        }),
        ..config()
    }
}

async fn get_json(app: &TestApp, path: &str) -> (u16, Value) {
    json_of(app.get(path).await).await
}

/// Every key the service wrote to database `db`.
async fn keys(redis: &RedisServer, db: u8) -> Vec<String> {
    let mut c = redis.client(db).await;
    let mut keys: Vec<String> = c.keys("splinetrack:v1:*").await.unwrap();
    keys.sort();
    keys
}

/// The background writes of `app` are done once the store holds `n` values and the solve
/// locks are released (they are released in the background too).
async fn until_stored(redis: &RedisServer, db: u8, n: usize) {
    let until = Instant::now() + Duration::from_secs(20);
    loop {
        let (locks, values): (Vec<String>, Vec<String>) = keys(redis, db)
            .await
            .into_iter()
            .partition(|k| k.contains(":lock:"));
        if values.len() >= n && locks.is_empty() {
            return;
        }
        assert!(
            Instant::now() < until,
            "{} of {n} values stored, locks {locks:?}",
            values.len()
        );
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn three_replicas_share_every_stored_kind_and_a_restarted_one_knows_the_ids() {
    let Some(redis) = RedisServer::start("three_replicas_share_every_stored_kind") else {
        return;
    };
    let cfg = with_store(redis.url(1), Some("deployment-secret"));
    let a = spawn_config(cfg.clone()).await;
    let b = spawn_config(cfg.clone()).await;
    let c = spawn_config(cfg.clone()).await;

    // a scenario POSTed on A
    let (status, solved) = json_of(a.post("/v1/scenarios", &two_cells()).await).await;
    assert_eq!(status, 200, "{solved}");
    let id = solved["id"].as_str().unwrap().to_string();
    until_stored(&redis, 1, 3).await; // the document and its two certified cells

    // ... resolves on B and C for every route that reads a stored scenario
    for app in [&b, &c] {
        let (status, got) = get_json(app, &format!("/v1/scenarios/{id}")).await;
        assert_eq!(status, 200, "{got}");
        assert_eq!(got["id"], id);
        for (mine, theirs) in got["cells"]
            .as_array()
            .unwrap()
            .iter()
            .zip(solved["cells"].as_array().unwrap())
        {
            assert_eq!(mine["status"], theirs["status"]);
            assert_eq!(mine["gamma"], theirs["gamma"], "the same rate, to the bit");
            assert_eq!(mine["gain"], theirs["gain"]);
        }
    }
    assert_eq!(
        b.service.solver_calls(),
        0,
        "B solved nothing: the gains came checked"
    );
    assert_eq!(c.service.solver_calls(), 0);
    for path in [
        "controller",
        "controller.h",
        "trajectory?dt=0.1",
        "plot.svg",
    ] {
        let r = b.get(&format!("/v1/scenarios/{id}/{path}")).await;
        assert_eq!(r.status(), 200, "{path} on B");
    }
    let rollout = example("two-cells-rollout.json");
    let r = c
        .post(&format!("/v1/scenarios/{id}/rollouts"), &rollout["rollout"])
        .await;
    assert_eq!(r.status(), 200, "rollouts by id on C");

    // a plan made on B: its scenario resolves on C
    let (status, plan) = json_of(b.post("/v1/plan", &example("plan-corridor.json")).await).await;
    assert_eq!(status, 200, "{plan}");
    let plan_id = plan["result"]["id"].as_str().unwrap().to_string();
    // a fleet planned on C: its robots' scenarios resolve on A
    let (status, fleet) = json_of(
        c.post("/v1/fleet/plan", &example("fleet-crossing.json"))
            .await,
    )
    .await;
    assert_eq!(status, 200, "{fleet}");
    let robot_ids: Vec<String> = fleet["robots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["plan"]["result"]["id"].as_str().unwrap().to_string())
        .collect();
    let until = Instant::now() + Duration::from_secs(20);
    for (app, wanted) in [(&c, &plan_id), (&a, &robot_ids[0]), (&a, &robot_ids[1])] {
        loop {
            let (status, got) = get_json(app, &format!("/v1/scenarios/{wanted}")).await;
            if status == 200 {
                assert_eq!(&got["id"], wanted);
                break;
            }
            // the planner's background write may still be on its way
            assert_eq!(status, 404, "{got}");
            assert!(Instant::now() < until, "{wanted} never resolved");
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    // a replica restarted (a new process, empty caches) knows every id
    drop(b);
    let b2 = spawn_config(cfg).await;
    for wanted in [&id, &plan_id, &robot_ids[0]] {
        let (status, got) = get_json(&b2, &format!("/v1/scenarios/{wanted}")).await;
        assert_eq!(status, 200, "{got}");
    }
    let text = b2.metrics().await;
    assert!(
        metric(
            &text,
            "splinetrack_store_reads_total{kind=\"scenario\",outcome=\"hit\"}"
        )
        .unwrap()
            >= 3.0
    );
    assert_eq!(
        metric(&text, "splinetrack_store_rejected_total{kind=\"cell\"}"),
        Some(0.0)
    );
    let (_, ready) = get_json(&b2, "/readyz").await;
    assert_eq!(ready, json!({"status": "ready", "store": "up"}));
}

/// Overwrites every value in database `db` with `forge(key, old value)`.
async fn overwrite_all(
    redis: &RedisServer,
    db: u8,
    forge: impl Fn(&str, &[u8]) -> Vec<u8>,
) -> usize {
    let mut conn = redis.client(db).await;
    let mut n = 0;
    for key in keys(redis, db).await {
        if key.contains(":lock:") {
            continue; // a lock taken by a replica still at work is not a value
        }
        let old: Vec<u8> = conn.get(&key).await.unwrap();
        let _: () = conn.set(&key, forge(&key, &old)).await.unwrap();
        n += 1;
    }
    n
}

/// The body of a sealed value (what a writer of the store can read).
fn body(value: &[u8]) -> &[u8] {
    let at = value.iter().position(|&b| b == b'\n').unwrap();
    &value[at + 1..]
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn values_overwritten_in_the_store_are_never_served() {
    let Some(redis) = RedisServer::start("values_overwritten_in_the_store_are_never_served") else {
        return;
    };
    // the rate and the gain that the scenario's first cell really has
    let truth = |v: &Value| {
        (
            v["cells"][0]["gamma"].clone(),
            v["cells"][0]["gain"].clone(),
        )
    };
    let other = {
        let mut doc = two_cells();
        doc["segments"][0]["duration"] = json!(3.0);
        doc["segments"][1]["duration"] = json!(3.0);
        serde_json::to_vec(&doc).unwrap()
    };
    for (db, secret) in [(2u8, None), (3u8, Some("deployment-secret"))] {
        let cfg = with_store(redis.url(db), secret);
        let a = spawn_config(cfg.clone()).await;
        let (_, solved) = json_of(a.post("/v1/scenarios", &two_cells()).await).await;
        let id = solved["id"].as_str().unwrap().to_string();
        until_stored(&redis, db, 3).await;
        // plausible but false: another valid scenario's document under this id, and gains
        // changed so that their check fails (doubled, over the gain bound), each sealed as the
        // service seals without a secret (which a writer of the store can compute)
        let forged = overwrite_all(&redis, db, |key, old| {
            let fake = if key.contains(":scenario:") {
                other.clone()
            } else {
                let mut record: Value = serde_json::from_slice(body(old)).unwrap();
                for row in record["g"].as_array_mut().unwrap() {
                    for v in row.as_array_mut().unwrap() {
                        *v = json!(v.as_f64().unwrap() * 2.0);
                    }
                }
                serde_json::to_vec(&record).unwrap()
            };
            seal::seal(None, key, &fake)
        })
        .await;
        assert_eq!(forged, 3);
        let b = spawn_config(cfg.clone()).await;
        let (status, got) = get_json(&b, &format!("/v1/scenarios/{id}")).await;
        // the forged document does not hash to the id: not served, and nothing else is
        assert_eq!(status, 404, "{got}");
        // POSTed on B, the cells are solved again: the forged gains are not used
        let (status, again) = json_of(b.post("/v1/scenarios", &two_cells()).await).await;
        assert_eq!(status, 200);
        assert_eq!(truth(&again), truth(&solved));
        assert_eq!(
            b.service.solver_calls(),
            2,
            "both forged cells were solved again"
        );
        let text = b.metrics().await;
        assert_eq!(
            metric(&text, "splinetrack_store_rejected_total{kind=\"scenario\"}"),
            Some(1.0)
        );
        assert_eq!(
            metric(&text, "splinetrack_store_rejected_total{kind=\"cell\"}"),
            Some(2.0)
        );
        drop(b);

        if secret.is_some() {
            // with the deployment's secret, even a gain that would pass the check is refused
            // when it was not sealed with the secret: here the true values, sealed without it
            let resealed = overwrite_all(&redis, db, |key, old| {
                let mut conn_free = body(old).to_vec();
                if key.contains(":scenario:") {
                    conn_free = serde_json::to_vec(&two_cells()).unwrap();
                }
                seal::seal(None, key, &conn_free)
            })
            .await;
            assert_eq!(resealed, 3);
            let c = spawn_config(cfg).await;
            let (status, _) = get_json(&c, &format!("/v1/scenarios/{id}")).await;
            assert_eq!(status, 404);
            let text = c.metrics().await;
            assert_eq!(
                metric(&text, "splinetrack_store_rejected_total{kind=\"scenario\"}"),
                Some(1.0)
            );
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_store_that_goes_away_costs_no_answer_and_sharing_resumes_when_it_is_back() {
    let Some(mut redis) = RedisServer::start("a_store_that_goes_away") else {
        return;
    };
    let cfg = with_store(redis.url(0), None);
    let a = spawn_config(cfg.clone()).await;
    let b = spawn_config(cfg).await;
    let scenario = |d: f64| {
        let mut doc = two_cells();
        doc["segments"][1]["duration"] = json!(d);
        doc
    };
    let (_, first) = json_of(a.post("/v1/scenarios", &scenario(2.0)).await).await;
    let first_id = first["id"].as_str().unwrap().to_string();
    until_stored(&redis, 0, 3).await;
    assert_eq!(
        get_json(&b, &format!("/v1/scenarios/{first_id}")).await.0,
        200
    );

    redis.kill();
    // every request still answers, none with a 5xx: POSTs solve here, B serves what it holds,
    // and an id it does not hold is a 404 that says the store is unavailable
    let mut statuses = Vec::new();
    let mut posted = Vec::new();
    for k in 0..6 {
        let (status, v) = json_of(
            a.post("/v1/scenarios", &scenario(2.5 + k as f64 / 10.0))
                .await,
        )
        .await;
        statuses.push(status);
        posted.push(v["id"].as_str().unwrap().to_string());
        statuses.push(
            b.get(&format!("/v1/scenarios/{first_id}"))
                .await
                .status()
                .as_u16(),
        );
    }
    assert!(statuses.iter().all(|&s| s == 200), "{statuses:?}");
    let (status, code, _, problem) =
        problem_of(b.get(&format!("/v1/scenarios/{}", posted[0])).await).await;
    assert_eq!((status, code.as_str()), (404, "unknown_scenario"));
    assert!(
        problem["detail"].as_str().unwrap().contains("unavailable"),
        "{problem}"
    );
    // the replica stays ready, and says that the store is down (it pings it)
    let until = Instant::now() + Duration::from_secs(20);
    loop {
        let (status, ready) = get_json(&b, "/readyz").await;
        assert_eq!(status, 200);
        if ready["store"] == "down" {
            break;
        }
        assert!(Instant::now() < until, "{ready}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let text = a.metrics().await;
    assert_eq!(metric(&text, "splinetrack_store_breaker_open"), Some(1.0));
    let names = documented_series("deployment.md", "- **Metrics.**");
    assert_eq!(names.len(), 8, "{names:?}");
    assert_series_exposed(&text, &names);
    assert!(
        metric(&text, "splinetrack_store_calls_total{outcome=\"skipped\"}").unwrap() > 0.0,
        "the breaker stopped the calls"
    );

    // the store back (empty): what is posted now is shared again, without a restart
    redis.restart();
    let until = Instant::now() + Duration::from_secs(20);
    loop {
        // the scenario A solved while the store was away: POSTed again, A writes it now
        let (_, v) = json_of(a.post("/v1/scenarios", &scenario(2.5)).await).await;
        let id = v["id"].as_str().unwrap().to_string();
        assert_eq!(id, posted[0]);
        tokio::time::sleep(Duration::from_millis(50)).await;
        if get_json(&b, &format!("/v1/scenarios/{id}")).await.0 == 200 {
            break;
        }
        assert!(Instant::now() < until, "sharing did not resume");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    assert_eq!(get_json(&b, "/readyz").await.1["store"], "up");
}

/// The synthesis of a cell, slowly: long enough that two replicas asked for it at once overlap.
struct Slow;

impl CellSolver for Slow {
    fn solve(&self, problem: &CellProblem, settings: &SynthesisSettings) -> CellSolution {
        std::thread::sleep(Duration::from_millis(300));
        solve_cell(problem, settings)
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn replicas_asked_for_the_same_new_scenario_at_once_solve_each_cell_once() {
    let Some(redis) = RedisServer::start("replicas_solve_each_cell_once") else {
        return;
    };
    let cfg = with_store(redis.url(0), None);
    let a = Arc::new(spawn_with(cfg.clone(), Arc::new(Slow), None).await);
    let b = Arc::new(spawn_with(cfg, Arc::new(Slow), None).await);
    let doc = two_cells();
    let (ra, rb) = tokio::join!(a.post("/v1/scenarios", &doc), b.post("/v1/scenarios", &doc));
    let ((sa, va), (sb, vb)) = (json_of(ra).await, json_of(rb).await);
    assert_eq!((sa, sb), (200, 200));
    assert_eq!(va["cells"][0]["gamma"], vb["cells"][0]["gamma"]);
    assert_eq!(
        a.service.solver_calls() + b.service.solver_calls(),
        2,
        "two cells, each solved by one replica"
    );
    // sanity: the in-memory default is unchanged (no store, no sharing)
    let alone = spawn_with(config(), Arc::new(Clarabel), None).await;
    assert_eq!(
        get_json(&alone, "/readyz").await.1,
        json!({"status": "ready"})
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_value_too_large_to_be_ours_is_not_read_and_is_refused() {
    let Some(redis) = RedisServer::start("a_value_too_large_to_be_ours") else {
        return;
    };
    let cfg = with_store(redis.url(4), None);
    let a = spawn_config(cfg.clone()).await;
    let (_, solved) = json_of(a.post("/v1/scenarios", &two_cells()).await).await;
    let id = solved["id"].as_str().unwrap().to_string();
    until_stored(&redis, 4, 3).await;
    // a writer of the store puts 17 MiB under the scenario's key: more than any value of ours
    let key = keys(&redis, 4)
        .await
        .into_iter()
        .find(|k| k.contains(":scenario:"))
        .unwrap();
    let mut conn = redis.client(4).await;
    let _: () = conn.set(&key, vec![b'x'; 17 << 20]).await.unwrap();
    let b = spawn_config(cfg).await;
    let (status, got) = get_json(&b, &format!("/v1/scenarios/{id}")).await;
    assert_eq!(status, 404, "{got}");
    let text = b.metrics().await;
    assert_eq!(
        metric(&text, "splinetrack_store_rejected_total{kind=\"scenario\"}"),
        Some(1.0)
    );
    // and the value never crossed the connection: the backend reads its length, not its bytes
    use splinetrack::service::store::{redis::RedisBackend, Backend, Fetched};
    let backend = RedisBackend::connect(&redis.url(4), None, Duration::from_secs(2)).unwrap();
    let got = backend
        .get_many(&[key.clone(), "splinetrack:v1:none".into()], 1 << 20)
        .await
        .unwrap();
    assert_eq!(
        got,
        [Fetched::TooLarge { bytes: 17 << 20 }, Fetched::Missing]
    );
}
