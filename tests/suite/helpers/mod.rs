//! What the tests share: the real server started on port 0 and a reqwest client for it,
//! deterministic slow solvers, the example loaders, and the random and map fixtures (the grid hall
//! is shared with the grid benchmark).

pub mod area;
pub mod grid_hall;
pub mod maps;
pub mod random;
pub mod redis;

use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use serde_json::{json, Value};
use splinetrack::config::ServeConfig;
use splinetrack::http::state::{AppState, Readiness};
use splinetrack::http::Application;
use splinetrack::service::{CellSolver, Clarabel, Service};
use splinetrack_core::synthesis::{solve_cell, CellProblem, CellSolution, SynthesisSettings};
use tokio::sync::{oneshot, watch};

pub struct TestApp {
    pub base: String,
    pub client: reqwest::Client,
    pub service: Service,
    pub readiness: Readiness,
    shutdown: Option<oneshot::Sender<()>>,
    pub server: Option<tokio::task::JoinHandle<()>>,
}

/// A configuration for tests: any free port, small sizes, a long deadline (a loaded machine must
/// not turn a test into a deadline test).
pub fn config() -> ServeConfig {
    ServeConfig {
        addr: "127.0.0.1:0".parse().unwrap(),
        workers: 2,
        queue: 64,
        cache_entries: 64,
        deadline: Duration::from_secs(120),
        grace: Duration::from_secs(120),
        ..ServeConfig::default()
    }
}

pub async fn spawn() -> TestApp {
    spawn_with(config(), Arc::new(Clarabel), None).await
}

pub async fn spawn_config(config: ServeConfig) -> TestApp {
    spawn_with(config, Arc::new(Clarabel), None).await
}

/// The real server with the [`Gate`]'s solver: every cell solve waits until the test opens it.
pub async fn spawn_gated(config: ServeConfig) -> (Arc<TestApp>, Arc<Gate>) {
    let gate = Gate::new();
    let app = Arc::new(spawn_with(config, gate.solver(), None).await);
    (app, gate)
}

/// With `TEST_LOG` set, the service's logs go to the test harness's captured output (shown for
/// failing tests); without it, nowhere.
fn init_test_log() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        if std::env::var_os("TEST_LOG").is_some() {
            let filter = tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
            let _ = tracing_subscriber::fmt()
                .with_env_filter(filter)
                .with_test_writer()
                .try_init();
        }
    });
}

pub async fn spawn_with(
    config: ServeConfig,
    solver: Arc<dyn CellSolver>,
    extra: Option<axum::Router<AppState>>,
) -> TestApp {
    init_test_log();
    let app = Application::build_with(config, solver, extra)
        .await
        .expect("the app builds");
    let base = format!("http://127.0.0.1:{}", app.port());
    let service = app.service();
    let readiness = app.readiness();
    let (tx, rx) = oneshot::channel::<()>();
    let server = tokio::spawn(app.run_until(async move {
        let _ = rx.await;
    }));
    TestApp {
        base,
        client: client(),
        service,
        readiness,
        shutdown: Some(tx),
        server: Some(server),
    }
}

/// Runs the `splinetrack` binary with `args` from the repository's root, requires that it
/// succeeded (showing its stderr if not), and reads what it printed as JSON.
pub fn cli_json<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> Value {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_splinetrack"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the splinetrack binary runs");
    assert!(
        out.status.success(),
        "splinetrack {:?}: {}",
        args.iter()
            .map(|a| a.as_ref().to_owned())
            .collect::<Vec<_>>(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("the command prints JSON")
}

pub fn client() -> reqwest::Client {
    reqwest::Client::builder()
        .no_proxy()
        .build()
        .expect("a client")
}

impl TestApp {
    pub fn url(&self, path: &str) -> String {
        format!("{}{}", self.base, path)
    }

    pub async fn post(&self, path: &str, body: &Value) -> reqwest::Response {
        self.client
            .post(self.url(path))
            .json(body)
            .send()
            .await
            .expect("the request is answered")
    }

    pub async fn post_raw(
        &self,
        path: &str,
        content_type: &str,
        body: Vec<u8>,
    ) -> reqwest::Response {
        self.client
            .post(self.url(path))
            .header("content-type", content_type)
            .body(body)
            .send()
            .await
            .expect("the request is answered")
    }

    pub async fn get(&self, path: &str) -> reqwest::Response {
        self.client
            .get(self.url(path))
            .send()
            .await
            .expect("the request is answered")
    }

    /// Starts the shutdown sequence (as SIGTERM would).
    pub fn begin_shutdown(&mut self) {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
    }

    pub async fn metrics(&self) -> String {
        self.get("/metrics").await.text().await.unwrap()
    }
}

/// The value of one sample line `name{labels} value` of a Prometheus text document.
pub fn metric(text: &str, series: &str) -> Option<f64> {
    text.lines()
        .find_map(|l| l.strip_prefix(series)?.strip_prefix(' ')?.parse().ok())
}

/// The status and the JSON body of an answer.
pub async fn json_of(r: reqwest::Response) -> (u16, Value) {
    let status = r.status().as_u16();
    let text = r.text().await.unwrap();
    let v = serde_json::from_str(&text).unwrap_or_else(|_| panic!("not JSON ({status}): {text}"));
    (status, v)
}

/// A problem document's status, code and pointers, after checking its media type.
pub async fn problem_of(r: reqwest::Response) -> (u16, String, Vec<String>, Value) {
    let ct = r
        .headers()
        .get("content-type")
        .map(|v| v.to_str().unwrap().to_string())
        .unwrap_or_default();
    assert_eq!(ct, "application/problem+json", "a problem's media type");
    let (status, v) = json_of(r).await;
    assert_eq!(v["status"], status, "{v}");
    let pointers = v["errors"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|e| e["pointer"].as_str().unwrap().to_string())
                .collect()
        })
        .unwrap_or_default();
    (status, v["code"].as_str().unwrap().to_string(), pointers, v)
}

/// The `(code, pointer)` of every error of a validation (none when it passed).
pub fn codes_and_pointers<T>(
    result: Result<T, splinetrack_core::error::Invalid>,
) -> Vec<(splinetrack_core::error::ErrorCode, String)> {
    match result {
        Ok(_) => Vec::new(),
        Err(e) => e
            .into_errors()
            .into_iter()
            .map(|f| (f.code, f.pointer))
            .collect(),
    }
}

/// `examples/NAME` as JSON.
pub fn example(name: &str) -> Value {
    let path = format!("{}/examples/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// `examples/NAME` as a document of type `T`.
pub fn example_doc<T: serde::de::DeserializeOwned>(name: &str) -> T {
    serde_json::from_value(example(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// A scenario document (as JSON), validated under the default limits.
pub fn scenario_of(doc: &Value) -> splinetrack_core::scenario::Scenario {
    let doc: splinetrack_documents::ScenarioDoc =
        serde_json::from_value(doc.clone()).expect("a scenario document");
    splinetrack_documents::validate_scenario(&doc, &splinetrack_core::Limits::default(), "")
        .expect("a valid scenario")
}

/// `examples/worked-example-1.json` with its duration changed: a different scenario of one cell.
pub fn one_cell(duration: f64) -> Value {
    let mut v = example("worked-example-1.json");
    v["segments"][0]["duration"] = json!(duration);
    v
}

/// `examples/two-cells.json`: two overlapping cells (also the validation tests' base document).
pub fn two_cells() -> Value {
    example("two-cells.json")
}

/// A solver that announces each call and then waits until the test opens its gate: jobs take as
/// long as the test wants, without sleeps.
pub struct Gate {
    open: Mutex<bool>,
    opened: Condvar,
    started_tx: watch::Sender<usize>,
    pub started: watch::Receiver<usize>,
}

impl Gate {
    pub fn new() -> Arc<Gate> {
        let (started_tx, started) = watch::channel(0);
        Arc::new(Gate {
            open: Mutex::new(false),
            opened: Condvar::new(),
            started_tx,
            started,
        })
    }

    pub fn open(&self) {
        *self.open.lock().unwrap() = true;
        self.opened.notify_all();
    }

    /// Waits until `n` solves have started.
    pub async fn started(&self, n: usize) {
        let mut rx = self.started.clone();
        rx.wait_for(|&k| k >= n).await.unwrap();
    }

    /// Announces a start, then blocks until the gate opens (for jobs of the test's own).
    pub fn block(&self) {
        self.started_tx.send_modify(|k| *k += 1);
        let mut open = self.open.lock().unwrap();
        while !*open {
            open = self.opened.wait(open).unwrap();
        }
    }

    pub fn solver(self: &Arc<Self>) -> Arc<dyn CellSolver> {
        let gate = self.clone();
        Arc::new(
            move |p: &CellProblem, s: &SynthesisSettings| -> CellSolution {
                gate.block();
                solve_cell(p, s)
            },
        )
    }
}

/// Polls `cond` until it holds (a wait for a state, not a timing assertion); panics after ~2 min.
pub async fn until(what: &str, mut cond: impl FnMut() -> bool) {
    for _ in 0..24_000 {
        if cond() {
            return;
        }
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    panic!("gave up waiting for: {what}");
}

/// Every `(method, route, status)` the server counted in its metrics is declared in its OpenAPI
/// document (Swagger UI's static files and unmatched routes aside; 405s are for undeclared methods).
pub async fn assert_statuses_declared(app: &TestApp) {
    let doc: Value = app.get("/openapi.json").await.json().await.unwrap();
    let text = app.metrics().await;
    let mut checked = 0;
    for line in text.lines() {
        let Some(rest) = line.strip_prefix("splinetrack_http_requests_total{") else {
            continue;
        };
        let labels = &rest[..rest.rfind("} ").unwrap()];
        let get = |k: &str| {
            let start = labels.find(&format!("{k}=\"")).unwrap() + k.len() + 2;
            let end = start + labels[start..].find('"').unwrap();
            labels[start..end].to_string()
        };
        let (method, route, status) = (get("method").to_lowercase(), get("route"), get("status"));
        if route == "unmatched" || route.starts_with("/docs") {
            continue;
        }
        if status == "405" {
            assert!(
                doc["paths"][&route][&method].is_null(),
                "405 for a declared operation {method} {route}"
            );
            continue;
        }
        let op = &doc["paths"][&route][&method];
        assert!(
            !op.is_null(),
            "{method} {route} is not in the OpenAPI document"
        );
        assert!(
            !op["responses"][&status].is_null(),
            "{method} {route} answered {status}, which its OpenAPI operation does not declare"
        );
        checked += 1;
    }
    assert!(checked > 0, "no request was counted");
}

/// The names of the series a list of docs/api.md or docs/deployment.md documents: each
/// `splinetrack_…` in backticks after `after`, until the list's end (a blank line), with
/// `{a,b}` alternatives expanded and `{label}` selectors dropped.
pub fn documented_series(doc: &str, after: &str) -> Vec<String> {
    let path = format!("{}/docs/{doc}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    let start = text
        .find(after)
        .unwrap_or_else(|| panic!("{after} not in {path}"));
    let list = &text[start..];
    let list = &list[..list.find("\n\n").unwrap_or(list.len())];
    let mut names = Vec::new();
    for quoted in list.split('`').skip(1).step_by(2) {
        let Some(name) = quoted.strip_prefix("splinetrack_") else {
            continue;
        };
        let name = format!("splinetrack_{name}");
        match (name.find('{'), name.find('}')) {
            // `prefix_{a,b}_suffix`: alternatives; `name{label}`: a selector
            (Some(open), Some(close)) if close + 1 < name.len() => {
                for alt in name[open + 1..close].split(',') {
                    names.push(format!("{}{alt}{}", &name[..open], &name[close + 1..]));
                }
            }
            (Some(open), _) => names.push(name[..open].to_string()),
            _ => names.push(name),
        }
    }
    names
}

/// Each of `names` is in the metrics `text`, with the type its name says (`_total`: a counter,
/// `_seconds`: a histogram, else a gauge).
pub fn assert_series_exposed(text: &str, names: &[String]) {
    for name in names {
        let kind = text
            .lines()
            .find_map(|l| l.strip_prefix(&format!("# TYPE {name} ")))
            .unwrap_or_else(|| panic!("{name} is documented but not in /metrics:\n{text}"));
        let expected = if name.ends_with("_total") {
            "counter"
        } else if name.ends_with("_seconds") {
            "histogram"
        } else {
            "gauge"
        };
        assert_eq!(kind, expected, "{name}");
    }
}
