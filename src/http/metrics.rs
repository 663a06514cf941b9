//! Request counts and latency histograms per route, method and status, and the access log line.

use std::sync::Arc;
use std::time::Instant;

use axum::extract::{MatchedPath, Request, State};
use axum::middleware::Next;
use axum::response::Response;

use super::extract::Arrival;
use std::collections::HashMap;
use std::sync::RwLock;

use axum::http::Method;

use crate::service::metrics::{escape, header, sample, Counter, Histogram, LATENCY_BUCKETS};

/// One request series: a count and a latency histogram.
struct Series {
    count: Counter,
    latency: Histogram,
}

/// The series of one route template, by method and status.
type ByMethodStatus = HashMap<(Method, u16), Arc<Series>>;

/// Series by route template (`/v1/scenarios/{id}`, never the raw path, so the number of series
/// stays bounded; unknown paths are `unmatched`), then by method and status. Looking an existing
/// series up allocates nothing (a read lock, a `&str` key, then a `(Method, u16)` key).
#[derive(Default)]
pub struct HttpMetrics {
    series: RwLock<HashMap<String, ByMethodStatus>>,
}

impl HttpMetrics {
    pub fn record(&self, method: &Method, route: &str, status: u16, seconds: f64) {
        let key = (method.clone(), status);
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
                            escape(method.as_str()),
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
