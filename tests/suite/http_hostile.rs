//! Hostile and careless clients against the real server, over raw TCP where a client library would
//! hide what matters: slow heads, stalled bodies, clients that never read, more connections than the
//! cap (and than the descriptor limit), oversized heads, early answers on kept-alive connections,
//! the body budget, and the exit status when the grace period runs out.
//!
//! The limits are set small through the configuration, and every wait is bounded.

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use serde_json::Value;
use tokio::io::{AsyncBufReadExt, AsyncRead, AsyncReadExt, AsyncWriteExt, BufReader};
use tokio::net::TcpStream;

use crate::helpers::{config, metric, spawn_config, spawn_with, TestApp};
use splinetrack::config::ServeConfig;
use splinetrack::service::Clarabel;

/// Fails the test if `fut` takes longer than `secs`.
async fn within<T>(secs: u64, what: &str, fut: impl std::future::Future<Output = T>) -> T {
    tokio::time::timeout(Duration::from_secs(secs), fut)
        .await
        .unwrap_or_else(|_| panic!("{what}: not within {secs} s"))
}

fn addr(app: &TestApp) -> SocketAddr {
    app.base.trim_start_matches("http://").parse().unwrap()
}

async fn connect(app: &TestApp) -> BufReader<TcpStream> {
    BufReader::new(TcpStream::connect(addr(app)).await.unwrap())
}

async fn send(conn: &mut BufReader<TcpStream>, bytes: &[u8]) {
    conn.get_mut().write_all(bytes).await.unwrap();
}

#[derive(Debug)]
struct Raw {
    status: u16,
    headers: Vec<(String, String)>,
    body: Vec<u8>,
}

impl Raw {
    fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }

    /// The problem document's `code`, after checking that it is one.
    fn problem_code(&self) -> String {
        assert_eq!(
            self.header("content-type"),
            Some("application/problem+json"),
            "{self:?}"
        );
        let p: Value = serde_json::from_slice(&self.body).unwrap();
        assert_eq!(p["status"], self.status, "{p}");
        p["code"].as_str().unwrap().to_string()
    }

    fn closes(&self) -> bool {
        self.header("connection")
            .is_some_and(|v| v.eq_ignore_ascii_case("close"))
    }
}

/// Reads one response with a `Content-Length` body.
async fn read_response<R: AsyncRead + Unpin>(r: &mut BufReader<R>) -> Raw {
    let mut line = String::new();
    r.read_line(&mut line).await.unwrap();
    assert!(line.starts_with("HTTP/1.1 "), "not a status line: {line:?}");
    let status = line[9..12].parse().unwrap();
    let mut headers = Vec::new();
    loop {
        line.clear();
        r.read_line(&mut line).await.unwrap();
        let l = line.trim_end();
        if l.is_empty() {
            break;
        }
        let (k, v) = l.split_once(':').unwrap();
        headers.push((k.trim().to_string(), v.trim().to_string()));
    }
    let len: usize = headers
        .iter()
        .find(|(k, _)| k.eq_ignore_ascii_case("content-length"))
        .map_or(0, |(_, v)| v.parse().unwrap());
    let mut body = vec![0; len];
    r.read_exact(&mut body).await.unwrap();
    Raw {
        status,
        headers,
        body,
    }
}

/// Reads until the server closes (EOF or reset); the bytes that came.
async fn read_to_close<R: AsyncRead + Unpin>(r: &mut R) -> Vec<u8> {
    let mut out = Vec::new();
    let mut buf = vec![0; 64 * 1024];
    loop {
        match r.read(&mut buf).await {
            Ok(0) | Err(_) => return out,
            Ok(n) => out.extend_from_slice(&buf[..n]),
        }
    }
}

async fn metric_of(app: &TestApp, series: &str) -> f64 {
    metric(&app.metrics().await, series).unwrap_or_else(|| panic!("no {series}"))
}

/// Waits for a metric to reach `want`.
async fn await_metric(app: &TestApp, series: &str, want: f64) {
    within(10, series, async {
        while metric_of(app, series).await < want {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    })
    .await;
}

/// A connection whose request declares a JSON body of `length` bytes and sends one: it holds
/// `length` bytes of the body budget (and a connection) until it is dropped.
async fn stalled_body(app: &TestApp, length: usize) -> BufReader<TcpStream> {
    let mut c = connect(app).await;
    let head = format!(
        "POST /v1/scenarios HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\
         Content-Length: {length}\r\n\r\n{{"
    );
    send(&mut c, head.as_bytes()).await;
    c
}

/// Waits until no body or grid holds any of the budget.
async fn until_budget_free(app: &TestApp) {
    within(10, "the budget freed", async {
        while metric_of(app, "splinetrack_http_body_budget_bytes{state=\"in_use\"}").await > 0.0 {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    })
    .await;
}

fn small(f: impl FnOnce(&mut ServeConfig)) -> ServeConfig {
    let mut c = config();
    f(&mut c);
    c
}

#[tokio::test]
async fn slow_heads_are_cut_off_at_the_header_timeout() {
    let app = spawn_config(small(|c| {
        c.connections.header_timeout = Duration::from_millis(400);
    }))
    .await;
    // a slow-headers client: one byte every 50 ms, never the blank line
    let conn = TcpStream::connect(addr(&app)).await.unwrap();
    let (read, mut write) = conn.into_split();
    let dripping = tokio::spawn(async move {
        let head = b"GET /healthz HTTP/1.1\r\nHost: x\r\nX-Slow: ";
        for byte in head.iter().chain(std::iter::repeat(&b'a')) {
            if write.write_all(&[*byte]).await.is_err() {
                return;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    });
    let start = Instant::now();
    let mut read = BufReader::new(read);
    let raw = within(10, "the 408", read_response(&mut read)).await;
    assert_eq!(raw.status, 408, "{raw:?}");
    assert_eq!(raw.problem_code(), "request_timeout");
    assert!(raw.closes(), "{raw:?}");
    within(10, "the close", read_to_close(&mut read)).await;
    assert!(
        start.elapsed() >= Duration::from_millis(350),
        "cut off after {:?}, before the timeout",
        start.elapsed()
    );
    dripping.abort();
    // a connection that sends nothing is closed without an answer
    let mut silent = connect(&app).await;
    let got = within(10, "the silent close", read_to_close(&mut silent)).await;
    assert!(got.is_empty(), "{}", String::from_utf8_lossy(&got));
    assert!(
        metric_of(
            &app,
            "splinetrack_http_connections_closed_total{reason=\"header_timeout\"}"
        )
        .await
            >= 2.0
    );
}

#[tokio::test]
async fn a_kept_alive_connection_is_closed_after_the_idle_timeout() {
    let app = spawn_config(small(|c| {
        c.connections.idle_timeout = Duration::from_millis(300);
    }))
    .await;
    let mut conn = connect(&app).await;
    for _ in 0..2 {
        send(&mut conn, b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n").await;
        let raw = within(10, "healthz", read_response(&mut conn)).await;
        assert_eq!(raw.status, 200);
    }
    let got = within(10, "the idle close", read_to_close(&mut conn)).await;
    assert!(got.is_empty());
    await_metric(
        &app,
        "splinetrack_http_connections_closed_total{reason=\"idle_timeout\"}",
        1.0,
    )
    .await;
}

#[tokio::test]
async fn a_stalled_body_gets_408_and_the_connection_closes() {
    let app = spawn_config(small(|c| {
        c.connections.body_timeout = Duration::from_millis(400);
    }))
    .await;
    let mut conn = connect(&app).await;
    send(
        &mut conn,
        b"POST /v1/scenarios HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\
          Content-Length: 1000\r\n\r\n{\"cells\": [",
    )
    .await;
    let raw = within(10, "the 408", read_response(&mut conn)).await;
    assert_eq!(raw.status, 408, "{raw:?}");
    assert_eq!(raw.problem_code(), "request_timeout");
    assert!(raw.closes(), "{raw:?}");
    within(10, "the close", read_to_close(&mut conn)).await;
    // the budget the body held is free again
    assert_eq!(
        metric_of(&app, "splinetrack_http_body_budget_bytes{state=\"in_use\"}").await,
        0.0
    );
}

#[tokio::test]
async fn a_client_that_does_not_read_is_dropped_after_the_write_timeout() {
    const BIG: usize = 64 << 20;
    let extra = axum::Router::new().route(
        "/test/big",
        axum::routing::get(|| async { vec![b'x'; BIG] }),
    );
    let cfg = small(|c| c.connections.write_timeout = Duration::from_millis(300));
    let app = spawn_with(cfg, std::sync::Arc::new(Clarabel), Some(extra)).await;
    let socket = tokio::net::TcpSocket::new_v4().unwrap();
    socket.set_recv_buffer_size(4096).unwrap();
    let mut conn = socket.connect(addr(&app)).await.unwrap();
    conn.write_all(b"GET /test/big HTTP/1.1\r\nHost: x\r\n\r\n")
        .await
        .unwrap();
    // never read: the server's writes stall, and it gives up
    await_metric(
        &app,
        "splinetrack_http_connections_closed_total{reason=\"write_timeout\"}",
        1.0,
    )
    .await;
    let got = within(10, "the rest", read_to_close(&mut conn)).await;
    assert!(
        got.len() < BIG,
        "the whole response ({} bytes) came after the write timeout",
        got.len()
    );
}

#[tokio::test]
async fn health_checks_answer_beyond_the_connection_cap() {
    let app = spawn_config(small(|c| {
        c.connections.max_connections = 4;
        c.connections.reserve_connections = 2;
        c.connections.header_timeout = Duration::from_secs(60);
        c.connections.body_timeout = Duration::from_secs(60);
    }))
    .await;
    // slow-headers clients, five times the cap: each new one takes the place of the oldest
    let mut slow = Vec::new();
    for _ in 0..20 {
        let mut c = connect(&app).await;
        send(&mut c, b"GET /healthz HTTP/1.1\r\nHost: x\r\n").await;
        slow.push(c);
    }
    let r = within(10, "healthz", app.client.get(app.url("/healthz")).send())
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let r = within(10, "version", app.client.get(app.url("/version")).send())
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    assert!(
        metric_of(
            &app,
            "splinetrack_http_connections_closed_total{reason=\"evicted\"}"
        )
        .await
            >= 16.0
    );
    // every connection of the cap with a request in flight (bodies that do not come)
    let mut busy = Vec::new();
    for _ in 0..4 {
        busy.push(stalled_body(&app, 1000).await);
    }
    // (time for the server to read those heads before new connections look for a quiet one)
    tokio::time::sleep(Duration::from_millis(100)).await;
    // until all four are in flight, a new connection still takes a quiet one's place
    let refused = within(10, "the cap full of requests", async {
        loop {
            let mut c = connect(&app).await;
            send(&mut c, b"GET /version HTTP/1.1\r\nHost: x\r\n\r\n").await;
            let raw = read_response(&mut c).await;
            if raw.status == 503 {
                return raw;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    })
    .await;
    assert_eq!(refused.problem_code(), "overloaded");
    assert_eq!(refused.header("retry-after"), Some("1"));
    assert!(refused.closes());
    // the reserve still answers health checks
    for path in ["/healthz", "/readyz"] {
        let mut c = connect(&app).await;
        send(
            &mut c,
            format!("GET {path} HTTP/1.1\r\nHost: x\r\n\r\n").as_bytes(),
        )
        .await;
        let raw = within(10, path, read_response(&mut c)).await;
        assert_eq!(raw.status, 200, "{path}: {raw:?}");
        assert!(raw.closes(), "a reserve connection serves one request");
    }
    drop(busy);
    drop(slow);
}

#[tokio::test]
async fn targets_and_heads_over_the_limits_are_refused() {
    let app = spawn_config(small(|c| {
        c.connections.uri_limit = 1024;
        c.connections.header_limit = 8192;
    }))
    .await;
    // a target over the limit in a head hyper parses: 414, and the connection goes on
    let mut conn = connect(&app).await;
    let long = format!(
        "GET /healthz?q={} HTTP/1.1\r\nHost: x\r\n\r\n",
        "a".repeat(2000)
    );
    send(&mut conn, long.as_bytes()).await;
    let raw = within(10, "414", read_response(&mut conn)).await;
    assert_eq!(
        (raw.status, raw.problem_code().as_str()),
        (414, "uri_too_long")
    );
    send(&mut conn, b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n").await;
    assert_eq!(
        within(10, "after 414", read_response(&mut conn))
            .await
            .status,
        200
    );
    // a head over the header limit that hyper still parses: the service's problem document, then
    // close
    let big_header = format!(
        "GET /healthz HTTP/1.1\r\nHost: x\r\nX-Big: {}\r\n\r\n",
        "b".repeat(20_000)
    );
    let mut conn = connect(&app).await;
    send(&mut conn, big_header.as_bytes()).await;
    let raw = within(10, "431", read_response(&mut conn)).await;
    assert_eq!(
        (raw.status, raw.problem_code().as_str()),
        (431, "headers_too_large"),
        "{raw:?}"
    );
    assert!(raw.closes(), "{raw:?}");
    within(10, "the close", read_to_close(&mut conn)).await;
    // heads hyper refuses to parse (over its buffer, whatever made it long, a target included;
    // more than 100 fields; not HTTP): hyper's own answer, with its status and an empty body,
    // then close (the server does not rewrite the bytes hyper writes; see docs/api.md)
    let huge_target = format!(
        "GET /healthz?q={} HTTP/1.1\r\nHost: x\r\n\r\n",
        "a".repeat(100_000)
    );
    let many_headers = format!(
        "GET /healthz HTTP/1.1\r\nHost: x\r\n{}\r\n",
        (0..120)
            .map(|i| format!("X-{i}: v\r\n"))
            .collect::<String>()
    );
    for (head, status) in [
        (huge_target.as_str(), 431),
        (many_headers.as_str(), 431),
        ("NOT HTTP AT ALL\r\n\r\n", 400),
    ] {
        let mut conn = connect(&app).await;
        // the server may answer (and stop reading) before the whole head is written
        let _ = conn.get_mut().write_all(head.as_bytes()).await;
        let raw = within(10, "hyper's answer", read_response(&mut conn)).await;
        assert_eq!(raw.status, status, "{raw:?}");
        assert!(raw.body.is_empty(), "{raw:?}");
        assert!(raw.closes(), "{raw:?}");
        let rest = within(10, "the close", read_to_close(&mut conn)).await;
        assert!(rest.is_empty(), "{}", String::from_utf8_lossy(&rest));
    }
    assert_eq!(
        metric_of(
            &app,
            "splinetrack_http_protocol_errors_total{status=\"431\"}"
        )
        .await,
        3.0
    );
    assert_eq!(
        metric_of(
            &app,
            "splinetrack_http_protocol_errors_total{status=\"400\"}"
        )
        .await,
        1.0
    );
}

#[tokio::test]
async fn a_kept_alive_connection_survives_an_answer_given_before_the_body() {
    let app = spawn_config(small(|c| {
        c.connections.body_timeout = Duration::from_secs(10);
    }))
    .await;
    // 415 before the body is read: the server reads the (small) body and keeps the connection
    let mut conn = connect(&app).await;
    for round in 0..3 {
        send(
            &mut conn,
            b"POST /v1/scenarios HTTP/1.1\r\nHost: x\r\nContent-Type: text/plain\r\n\
              Content-Length: 5000\r\n\r\n",
        )
        .await;
        // the body comes a little later, as it does over a real network
        tokio::time::sleep(Duration::from_millis(50)).await;
        send(&mut conn, &[b'x'; 5000]).await;
        let raw = within(10, "415", read_response(&mut conn)).await;
        assert_eq!(
            (raw.status, raw.problem_code().as_str()),
            (415, "unsupported_media_type"),
            "round {round}"
        );
        assert!(!raw.closes(), "round {round}: {raw:?}");
    }
    send(&mut conn, b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n").await;
    assert_eq!(
        within(10, "healthz", read_response(&mut conn)).await.status,
        200
    );

    // a body too large to read for nothing: closed deliberately, and the client still reads the
    // whole answer (no reset) while it sends its body
    let conn = TcpStream::connect(addr(&app)).await.unwrap();
    let (read, mut write) = conn.into_split();
    let writer = tokio::spawn(async move {
        let len = 2 << 20;
        let head = format!(
            "POST /v1/scenarios HTTP/1.1\r\nHost: x\r\nContent-Type: text/plain\r\n\
             Content-Length: {len}\r\n\r\n"
        );
        write.write_all(head.as_bytes()).await.unwrap();
        let _ = write.write_all(&vec![b'x'; len]).await;
    });
    let mut read = BufReader::new(read);
    let raw = within(10, "415 with close", read_response(&mut read)).await;
    assert_eq!(
        (raw.status, raw.problem_code().as_str()),
        (415, "unsupported_media_type")
    );
    assert!(raw.closes(), "{raw:?}");
    within(10, "the close", read_to_close(&mut read)).await;
    let _ = writer.await;

    // a client waiting for `100 Continue` gets the answer instead, and a close: whether it sends
    // its body next cannot be known
    let mut conn = connect(&app).await;
    send(
        &mut conn,
        b"POST /v1/scenarios HTTP/1.1\r\nHost: x\r\nContent-Type: text/plain\r\n\
          Content-Length: 5000\r\nExpect: 100-continue\r\n\r\n",
    )
    .await;
    let raw = within(10, "415 to 100-continue", read_response(&mut conn)).await;
    assert_eq!(raw.status, 415, "{raw:?}");
    assert!(raw.closes(), "{raw:?}");
}

#[tokio::test]
async fn the_body_budget_is_shared_by_every_connection() {
    let app = spawn_config(small(|c| {
        c.body_limit = 64 * 1024;
        c.connections.body_budget = 64 * 1024;
        c.connections.body_timeout = Duration::from_secs(30);
    }))
    .await;
    // one body of 60 000 declared bytes that does not come holds most of the budget
    let holder = stalled_body(&app, 60_000).await;
    await_metric(
        &app,
        "splinetrack_http_body_budget_bytes{state=\"in_use\"}",
        60000.0,
    )
    .await;
    // so a body of 10 000 bytes, under the body limit, waits, then gets 503 to retry later
    let body = format!("{{\"pad\": \"{}\"}}", " ".repeat(10_000));
    let post = || {
        app.client
            .post(app.url("/v1/scenarios"))
            .header("content-type", "application/json")
            .body(body.clone())
            .send()
    };
    let r = within(10, "503", post()).await.unwrap();
    assert_eq!(r.status(), 503);
    assert_eq!(r.headers()["retry-after"], "1");
    let p: Value = r.json().await.unwrap();
    assert_eq!(p["code"], "overloaded", "{p}");
    // one whose declared length is over the body limit can never fit: 413 at once
    let mut conn = connect(&app).await;
    send(
        &mut conn,
        b"POST /v1/scenarios HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\
          Content-Length: 70000\r\n\r\n",
    )
    .await;
    let raw = within(10, "413", read_response(&mut conn)).await;
    assert_eq!(
        (raw.status, raw.problem_code().as_str()),
        (413, "payload_too_large")
    );
    // the holder goes away: its room is free, and the same body is read (and refused as a
    // scenario, which it is not)
    drop(holder);
    until_budget_free(&app).await;
    let r = within(10, "400", post()).await.unwrap();
    assert_eq!(r.status(), 400);
}

/// A decomposition request of an `n × n` PGM grid: free inside a border of walls.
fn square_grid(n: usize) -> String {
    use base64::Engine;
    let mut image = format!("P5\n{n} {n}\n255\n").into_bytes();
    for y in 0..n {
        for x in 0..n {
            let wall = x < 2 || y < 2 || x >= n - 2 || y >= n - 2;
            image.push(if wall { 0 } else { 254 });
        }
    }
    let image = base64::engine::general_purpose::STANDARD.encode(image);
    serde_json::json!({"map": {"occupancy_grid": {"image": image, "resolution": 0.05,
        "origin": [0.0, 0.0, 0.0]}}})
    .to_string()
}

#[tokio::test]
async fn grids_being_read_share_the_memory_budget_with_bodies() {
    let app = spawn_config(small(|c| {
        c.body_limit = 1 << 20;
        c.connections.body_budget = 4 << 20;
        c.connections.body_timeout = Duration::from_secs(30);
        c.deadline = Duration::from_millis(1500);
    }))
    .await;
    let decompose = |body: String| {
        app.client
            .post(app.url("/v1/decompose"))
            .header("content-type", "application/json")
            .body(body)
            .send()
    };
    // reading 600 × 600 cells takes about 5.8 MB (16 bytes a cell): it can never fit in 4 MiB
    let r = within(10, "413", decompose(square_grid(600)))
        .await
        .unwrap();
    assert_eq!(r.status(), 413);
    let p: Value = r.json().await.unwrap();
    assert_eq!(p["code"], "too_large", "{p}");
    assert_eq!(
        p["errors"][0]["pointer"], "/map/occupancy_grid/image",
        "{p}"
    );
    assert!(
        p["detail"]
            .as_str()
            .unwrap()
            .contains("budget of 4194304 bytes"),
        "{p}"
    );
    // three bodies of 1 MiB that do not come hold 3 MiB: a 300 × 300 grid (about 1.5 MB to
    // read, its body 120 KB) is received, then waits for room (as long as a body would): 503
    let mut holders = Vec::new();
    for _ in 0..3 {
        holders.push(stalled_body(&app, 1 << 20).await);
    }
    await_metric(
        &app,
        "splinetrack_http_body_budget_bytes{state=\"in_use\"}",
        3.0 * 1048576.0,
    )
    .await;
    let waiting = tokio::spawn(decompose(square_grid(300)));
    // while it waits, a body that fits is read and answered: the grid holds no body back
    tokio::time::sleep(Duration::from_millis(200)).await;
    let small = app
        .client
        .post(app.url("/v1/scenarios"))
        .header("content-type", "application/json")
        .body(serde_json::to_vec(&crate::helpers::two_cells()).unwrap())
        .send();
    let r = within(10, "the small body's answer", small).await.unwrap();
    assert_eq!(r.status(), 200);
    assert!(!waiting.is_finished(), "the grid still waits");
    let r = within(10, "503", waiting).await.unwrap().unwrap();
    assert_eq!(r.status(), 503);
    assert_eq!(r.headers()["retry-after"], "1");
    let p: Value = r.json().await.unwrap();
    assert_eq!(p["code"], "overloaded", "{p}");
    assert!(
        p["detail"].as_str().unwrap().contains("grids being read"),
        "{p}"
    );
    // the holders go away: the same grid is read and cut
    drop(holders);
    until_budget_free(&app).await;
    let r = within(30, "200", decompose(square_grid(300)))
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let d: Value = r.json().await.unwrap();
    assert_eq!(d["map"]["grid"]["width"], 300, "{}", d["map"]);
}

/// `splinetrack serve` as a child process, its address read from its JSON log.
#[cfg(unix)]
struct Child {
    child: std::process::Child,
    addr: SocketAddr,
    logs: std::io::Lines<std::io::BufReader<std::process::ChildStdout>>,
    seen: Vec<Value>,
}

#[cfg(unix)]
impl Child {
    /// Runs the binary through `sh` so that `ulimit -n` can be set first.
    fn start(descriptor_limit: Option<u32>, args: &[&str]) -> Child {
        use std::io::BufRead;
        let mut script = String::new();
        if let Some(n) = descriptor_limit {
            script.push_str(&format!("ulimit -n {n} && "));
        }
        script.push_str("exec \"$0\" \"$@\"");
        let mut child = std::process::Command::new("sh")
            .arg("-c")
            .arg(script)
            .arg(env!("CARGO_BIN_EXE_splinetrack"))
            .args([
                "serve",
                "--addr",
                "127.0.0.1:0",
                "--log-format",
                "json",
                "--workers",
                "1",
            ])
            .args(args)
            .env("RUST_LOG", "info")
            .env("OPENBLAS_NUM_THREADS", "1")
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::inherit())
            .spawn()
            .expect("the binary starts");
        let mut logs = std::io::BufReader::new(child.stdout.take().unwrap()).lines();
        let mut seen = Vec::new();
        let addr = loop {
            let line = logs
                .next()
                .expect("the server logs before it exits")
                .unwrap();
            let v: Value = serde_json::from_str(&line).expect("a JSON log line");
            seen.push(v.clone());
            if v["fields"]["message"] == "listening" {
                break v["fields"]["addr"].as_str().unwrap().parse().unwrap();
            }
        };
        Child {
            child,
            addr,
            logs,
            seen,
        }
    }

    fn terminate(&mut self) {
        let killed = std::process::Command::new("sh")
            .args(["-c", &format!("kill -TERM {}", self.child.id())])
            .status()
            .unwrap();
        assert!(killed.success());
    }

    /// The exit status, within `secs`, and every log line.
    fn wait(&mut self, secs: u64) -> (std::process::ExitStatus, Vec<Value>) {
        let mut polls = 0..secs * 50;
        let status = loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                break s;
            }
            assert!(
                polls.next().is_some(),
                "the server did not exit within {secs} s"
            );
            std::thread::sleep(Duration::from_millis(20));
        };
        for line in self.logs.by_ref() {
            self.seen
                .push(serde_json::from_str(&line.unwrap()).unwrap());
        }
        (status, std::mem::take(&mut self.seen))
    }
}

/// A failing test does not leave its server running.
#[cfg(unix)]
impl Drop for Child {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// GETs `path` with a blocking socket; the whole response text.
#[cfg(unix)]
fn get_text(addr: SocketAddr, path: &str) -> String {
    use std::io::{Read, Write};
    let mut s = std::net::TcpStream::connect_timeout(&addr, Duration::from_secs(5)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut out = String::new();
    s.read_to_string(&mut out).unwrap();
    out
}

#[cfg(unix)]
#[test]
fn descriptor_exhaustion_does_not_stop_health_checks() {
    use splinetrack::http::probe::get_status;
    use std::io::Write;
    let mut server = Child::start(Some(128), &["--header-timeout-ms", "60000"]);
    // twice the descriptors the server has, each a connection that sends half a head
    let mut open = Vec::new();
    for _ in 0..256 {
        let mut s = std::net::TcpStream::connect(server.addr).unwrap();
        let _ = s.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n");
        open.push(s);
    }
    for path in ["/healthz", "/readyz"] {
        assert_eq!(
            get_status(server.addr, path, Duration::from_secs(5)).unwrap(),
            200,
            "{path}"
        );
    }
    drop(open);
    server.terminate();
    let (status, logs) = server.wait(30);
    assert!(status.success(), "exit status {status}");
    assert!(
        logs.iter().any(|v| v["fields"]["descriptor_limit"] == 128),
        "the cap was not lowered to the descriptor limit"
    );
    assert!(
        !logs
            .iter()
            .any(|v| v["fields"]["message"] == "accept failed; backing off"),
        "connections exhausted the descriptors"
    );
}

#[cfg(unix)]
#[test]
fn the_exit_status_is_3_when_the_grace_period_runs_out() {
    use std::io::Write;
    let mut server = Child::start(None, &["--grace-ms", "300", "--body-timeout-ms", "60000"]);
    // a request in flight that will not finish: its body never comes
    let mut stalled = std::net::TcpStream::connect(server.addr).unwrap();
    stalled
        .write_all(
            b"POST /v1/scenarios HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\
              Content-Length: 1000\r\n\r\n{",
        )
        .unwrap();
    let mut polls = 0..500; // 10 s
    while !get_text(server.addr, "/metrics")
        .contains("splinetrack_http_body_budget_bytes{state=\"in_use\"} 1000")
    {
        assert!(polls.next().is_some(), "the request never started");
        std::thread::sleep(Duration::from_millis(20));
    }
    server.terminate();
    let (status, logs) = server.wait(30);
    assert_eq!(status.code(), Some(3), "exit status {status}");
    assert!(logs.iter().any(|v| v["fields"]["message"]
        == "grace period over; exiting with requests in flight"
        && v["fields"]["in_flight"] == 1));
    drop(stalled);
}
