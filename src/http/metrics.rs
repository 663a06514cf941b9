//! Request counts and latency histograms per route, method and status, and the access log line.

use std::sync::Arc;
use std::time::Instant;

use axum::extract::{MatchedPath, Request, State};
use axum::middleware::Next;
use axum::response::Response;

use super::extract::Arrival;
use crate::service::metrics::{escape, Counter, Family, Histogram, Labels, LATENCY_BUCKETS};

/// The labels of one request series. `route` is the route template (`/v1/scenarios/{id}`), never
/// the raw path, so the number of series stays bounded; unknown paths are `unmatched`.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct RouteKey {
    pub method: String,
    pub route: String,
    pub status: u16,
}

impl Labels for RouteKey {
    fn render(&self) -> String {
        format!(
            "method=\"{}\",route=\"{}\",status=\"{}\"",
            escape(&self.method),
            escape(&self.route),
            self.status
        )
    }
}

pub struct HttpMetrics {
    requests: Family<RouteKey, Counter>,
    latency: Family<RouteKey, Histogram>,
}

impl Default for HttpMetrics {
    fn default() -> Self {
        HttpMetrics {
            requests: Family::new(Counter::default),
            latency: Family::new(|| Histogram::new(LATENCY_BUCKETS)),
        }
    }
}

impl HttpMetrics {
    pub fn record(&self, key: &RouteKey, seconds: f64) {
        self.requests.get(key).inc();
        self.latency.get(key).observe(seconds);
    }

    pub fn encode(&self, out: &mut String) {
        self.requests.encode_counters(
            out,
            "splinetrack_http_requests_total",
            "HTTP requests by method, route template and status.",
        );
        self.latency.encode_histograms(
            out,
            "splinetrack_http_request_duration_seconds",
            "HTTP request latency (until the response head) by method, route template and status.",
        );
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
    let route = req
        .extensions()
        .get::<MatchedPath>()
        .map_or("unmatched", MatchedPath::as_str)
        .to_string();
    let method = req.method().as_str().to_string();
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
    metrics.record(
        &RouteKey {
            method,
            route,
            status,
        },
        seconds,
    );
    resp
}
