//! Request counts and latency histograms per route, method and status, the access log line, and
//! the connections' counts (open, closed by a limit) and the body budget in use.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Instant;

use axum::extract::{MatchedPath, Request, State};
use axum::middleware::Next;
use axum::response::Response;

use super::extract::Arrival;
use std::collections::HashMap;
use std::sync::RwLock;

use axum::http::Method;

use super::budget::BodyBudget;
use crate::service::metrics::{escape, header, sample, Counter, Histogram, LATENCY_BUCKETS};

/// One request series: a count and a latency histogram.
struct Series {
    count: Counter,
    latency: Histogram,
}

/// The series of one route template, by method and status.
type ByMethodStatus = HashMap<(&'static str, u16), Arc<Series>>;

/// Series by route template (`/v1/scenarios/{id}`, never the raw path, so the number of series
/// stays bounded; unknown paths are `unmatched`), then by method and status. Looking an existing
/// series up allocates nothing (a read lock, a `&str` key, then a `(&str, u16)` key).
pub struct HttpMetrics {
    series: RwLock<HashMap<String, ByMethodStatus>>,
    pub connections: ConnMetrics,
    pub body_budget: Arc<BodyBudget>,
}

/// What the connection layer counts (`super::server`).
#[derive(Debug, Default)]
pub struct ConnMetrics {
    pub open_normal: AtomicUsize,
    pub open_reserve: AtomicUsize,
    pub header_timeout: Counter,
    pub idle_timeout: Counter,
    pub write_timeout: Counter,
    pub evicted: Counter,
    pub refused: Counter,
    pub reserve_refused: Counter,
    pub accept_errors: Counter,
    /// Answers the connection layer made itself: 400, 414, 431.
    pub bad_request: Counter,
    pub uri_too_long: Counter,
    pub headers_too_large: Counter,
}

impl ConnMetrics {
    fn encode(&self, out: &mut String) {
        let name = "splinetrack_http_connections";
        header(
            out,
            name,
            "gauge",
            "Open connections by pool: normal, or the reserve kept for health checks.",
        );
        for (pool, n) in [
            ("normal", &self.open_normal),
            ("reserve", &self.open_reserve),
        ] {
            sample(
                out,
                name,
                &format!("pool=\"{pool}\""),
                n.load(Ordering::Relaxed),
            );
        }
        let name = "splinetrack_http_connections_closed_total";
        header(
            out,
            name,
            "counter",
            "Connections closed by a limit: head, idle or write timeout, evicted at the cap for a \
             new one, refused over the cap and the reserve, answered 503 on the reserve.",
        );
        for (reason, c) in [
            ("header_timeout", &self.header_timeout),
            ("idle_timeout", &self.idle_timeout),
            ("write_timeout", &self.write_timeout),
            ("evicted", &self.evicted),
            ("refused", &self.refused),
            ("reserve_refused", &self.reserve_refused),
        ] {
            sample(out, name, &format!("reason=\"{reason}\""), c.get());
        }
        let name = "splinetrack_http_protocol_errors_total";
        header(
            out,
            name,
            "counter",
            "Requests answered by the connection layer before routing: unparsable (400), target \
             too long (414), head too large (431).",
        );
        for (status, c) in [
            ("400", &self.bad_request),
            ("414", &self.uri_too_long),
            ("431", &self.headers_too_large),
        ] {
            sample(out, name, &format!("status=\"{status}\""), c.get());
        }
        let name = "splinetrack_http_accept_errors_total";
        header(
            out,
            name,
            "counter",
            "Failed accepts that made the listener back off (e.g. out of file descriptors).",
        );
        sample(out, name, "", self.accept_errors.get());
    }
}

impl HttpMetrics {
    pub fn new(body_budget: Arc<BodyBudget>) -> Self {
        HttpMetrics {
            series: RwLock::default(),
            connections: ConnMetrics::default(),
            body_budget,
        }
    }

    pub fn record(&self, method: &Method, route: &str, status: u16, seconds: f64) {
        let key = (method_label(method), status);
        let found = self
            .series
            .read()
            .unwrap_or_else(|p| p.into_inner())
            .get(route)
            .and_then(|m| m.get(&key).cloned());
        let series = match found {
            Some(s) => s,
            None => self
                .series
                .write()
                .unwrap_or_else(|p| p.into_inner())
                .entry(route.to_string())
                .or_default()
                .entry(key)
                .or_insert_with(|| {
                    Arc::new(Series {
                        count: Counter::default(),
                        latency: Histogram::new(LATENCY_BUCKETS),
                    })
                })
                .clone(),
        };
        series.count.inc();
        series.latency.observe(seconds);
    }

    /// Every series with its rendered labels, sorted so the output is stable.
    fn snapshot(&self) -> Vec<(String, Arc<Series>)> {
        let map = self.series.read().unwrap_or_else(|p| p.into_inner());
        let mut v: Vec<(String, Arc<Series>)> = map
            .iter()
            .flat_map(|(route, by)| {
                by.iter().map(move |((method, status), s)| {
                    (
                        format!(
                            "method=\"{}\",route=\"{}\",status=\"{status}\"",
                            method,
                            escape(route)
                        ),
                        s.clone(),
                    )
                })
            })
            .collect();
        v.sort_by(|a, b| a.0.cmp(&b.0));
        v
    }

    pub fn encode(&self, out: &mut String) {
        let all = self.snapshot();
        let name = "splinetrack_http_requests_total";
        header(
            out,
            name,
            "counter",
            "HTTP requests by method, route template and status.",
        );
        for (labels, s) in &all {
            sample(out, name, labels, s.count.get());
        }
        let name = "splinetrack_http_request_duration_seconds";
        header(
            out,
            name,
            "histogram",
            "HTTP request latency (until the response head) by method, route template and status.",
        );
        for (labels, s) in &all {
            s.latency.encode(out, name, labels);
        }
        self.connections.encode(out);
        let name = "splinetrack_http_body_budget_bytes";
        header(
            out,
            name,
            "gauge",
            "Bytes of request bodies held in memory now (`in_use`) and the budget (`limit`).",
        );
        sample(out, name, "state=\"in_use\"", self.body_budget.in_use());
        sample(out, name, "state=\"limit\"", self.body_budget.total());
    }
}

/// The label of `method`: the methods of RFC 9110 by name, any other token as `other`, so that
/// no request can add a series (a made-up method would otherwise be a label forever).
fn method_label(method: &Method) -> &'static str {
    match method.as_str() {
        "GET" => "GET",
        "HEAD" => "HEAD",
        "POST" => "POST",
        "PUT" => "PUT",
        "DELETE" => "DELETE",
        "PATCH" => "PATCH",
        "OPTIONS" => "OPTIONS",
        "TRACE" => "TRACE",
        "CONNECT" => "CONNECT",
        _ => "other",
    }
}

/// Middleware: stamps the arrival, counts the answer and writes the access log line.
pub async fn track(
    State(metrics): State<Arc<HttpMetrics>>,
    mut req: Request,
    next: Next,
) -> Response {
    let start = Instant::now();
    req.extensions_mut().insert(Arrival(start));
    let route = req.extensions().get::<MatchedPath>().cloned();
    let route = route.as_ref().map_or("unmatched", MatchedPath::as_str);
    let method = req.method().clone();
    let resp = next.run(req).await;
    let seconds = start.elapsed().as_secs_f64();
    let status = resp.status().as_u16();
    tracing::info!(
        target: "splinetrack::access",
        method = %method,
        route = %route,
        status,
        latency_ms = seconds * 1e3,
        "answered"
    );
    metrics.record(&method, route, status, seconds);
    resp
}
