//! Request counts and latency histograms per route, method and status, the access log line, and
//! the connections' counts (open, closed by a limit) and the body budget in use.
//!
//! Every label is typed and bounded: methods are the nine of HTTP or `other`, routes are the
//! router's templates or `unmatched`, statuses are the ones the server answers; so no request
//! adds a series.

use std::collections::HashSet;
use std::sync::{Arc, OnceLock, RwLock};
use std::time::Instant;

use axum::extract::{MatchedPath, Request, State};
use axum::http::Method;
use axum::middleware::Next;
use axum::response::Response;

use super::budget::BodyBudget;
use super::extract::Arrival;
use crate::service::metrics::{
    counter_family, gauges, histogram_family, latency_histogram, Collector, Counter,
    DescriptorEncoder, EncodeLabelSet, Family, Gauge, HistogramFamily, Registry,
};

/// A request's method: the methods of RFC 9110 by name, any other token as `other`, so that no
/// request can add a series (a made-up method would otherwise be a label forever).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MethodLabel {
    Get,
    Head,
    Post,
    Put,
    Delete,
    Patch,
    Options,
    Trace,
    Connect,
    Other,
}

impl MethodLabel {
    pub fn of(method: &Method) -> MethodLabel {
        match method.as_str() {
            "GET" => MethodLabel::Get,
            "HEAD" => MethodLabel::Head,
            "POST" => MethodLabel::Post,
            "PUT" => MethodLabel::Put,
            "DELETE" => MethodLabel::Delete,
            "PATCH" => MethodLabel::Patch,
            "OPTIONS" => MethodLabel::Options,
            "TRACE" => MethodLabel::Trace,
            "CONNECT" => MethodLabel::Connect,
            _ => MethodLabel::Other,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            MethodLabel::Get => "GET",
            MethodLabel::Head => "HEAD",
            MethodLabel::Post => "POST",
            MethodLabel::Put => "PUT",
            MethodLabel::Delete => "DELETE",
            MethodLabel::Patch => "PATCH",
            MethodLabel::Options => "OPTIONS",
            MethodLabel::Trace => "TRACE",
            MethodLabel::Connect => "CONNECT",
            MethodLabel::Other => "other",
        }
    }
}

/// A route template (`/v1/scenarios/{id}`, never the raw path), or `unmatched`. Made only from
/// the router's [`MatchedPath`], so the values are the router's templates: bounded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct RouteLabel(&'static str);

impl RouteLabel {
    pub const UNMATCHED: RouteLabel = RouteLabel("unmatched");

    pub fn of(matched: Option<&MatchedPath>) -> RouteLabel {
        matched.map_or(Self::UNMATCHED, |m| RouteLabel(intern(m.as_str())))
    }

    pub fn name(self) -> &'static str {
        self.0
    }
}

/// The one `&'static str` of a route template. Each template is kept once per process (the
/// router's templates are a fixed set), so looking one up allocates nothing after its first
/// request.
fn intern(template: &str) -> &'static str {
    static TEMPLATES: OnceLock<RwLock<HashSet<&'static str>>> = OnceLock::new();
    let templates = TEMPLATES.get_or_init(RwLock::default);
    if let Some(t) = templates
        .read()
        .unwrap_or_else(|p| p.into_inner())
        .get(template)
    {
        return t;
    }
    let mut w = templates.write().unwrap_or_else(|p| p.into_inner());
    if let Some(t) = w.get(template) {
        return t;
    }
    let t: &'static str = Box::leak(template.into());
    w.insert(t);
    t
}

/// Which pool of connections a connection is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ConnPool {
    Normal,
    /// Kept for health checks.
    Reserve,
}

impl ConnPool {
    pub fn name(self) -> &'static str {
        match self {
            ConnPool::Normal => "normal",
            ConnPool::Reserve => "reserve",
        }
    }
}

/// Why the connection layer closed a connection.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CloseReason {
    HeaderTimeout,
    IdleTimeout,
    WriteTimeout,
    Evicted,
    Refused,
    ReserveRefused,
}

impl CloseReason {
    const ALL: [CloseReason; 6] = [
        CloseReason::HeaderTimeout,
        CloseReason::IdleTimeout,
        CloseReason::WriteTimeout,
        CloseReason::Evicted,
        CloseReason::Refused,
        CloseReason::ReserveRefused,
    ];

    pub fn name(self) -> &'static str {
        match self {
            CloseReason::HeaderTimeout => "header_timeout",
            CloseReason::IdleTimeout => "idle_timeout",
            CloseReason::WriteTimeout => "write_timeout",
            CloseReason::Evicted => "evicted",
            CloseReason::Refused => "refused",
            CloseReason::ReserveRefused => "reserve_refused",
        }
    }
}

/// The body budget's two numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BudgetState {
    InUse,
    Limit,
}

impl BudgetState {
    pub fn name(self) -> &'static str {
        match self {
            BudgetState::InUse => "in_use",
            BudgetState::Limit => "limit",
        }
    }
}

crate::label_value!(MethodLabel, RouteLabel, ConnPool, CloseReason, BudgetState);

/// The labels of a request's series, in this order.
#[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
pub struct RequestLabels {
    pub method: MethodLabel,
    pub route: RouteLabel,
    pub status: u16,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
pub struct PoolLabels {
    pub pool: ConnPool,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
pub struct CloseLabels {
    pub reason: CloseReason,
}

/// A status the connection layer answered itself (400, 414, 431).
#[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
pub struct ProtocolLabels {
    pub status: u16,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash, EncodeLabelSet)]
pub struct BudgetLabels {
    pub state: BudgetState,
}

/// Request counts and latencies by method, route template and status, and the connections'.
pub struct HttpMetrics {
    requests: Family<RequestLabels, Counter>,
    latency: HistogramFamily<RequestLabels>,
    pub connections: ConnMetrics,
    pub body_budget: Arc<BodyBudget>,
}

/// What the connection layer counts (`super::server`): families, and handles into them.
#[derive(Debug)]
pub struct ConnMetrics {
    open: Family<PoolLabels, Gauge>,
    pub open_normal: Gauge,
    pub open_reserve: Gauge,
    closed: Family<CloseLabels, Counter>,
    pub header_timeout: Counter,
    pub idle_timeout: Counter,
    pub write_timeout: Counter,
    pub evicted: Counter,
    pub refused: Counter,
    pub reserve_refused: Counter,
    pub accept_errors: Counter,
    /// Answers the connection layer made itself: 400, 414, 431.
    protocol: Family<ProtocolLabels, Counter>,
    pub bad_request: Counter,
    pub uri_too_long: Counter,
    pub headers_too_large: Counter,
}

impl Default for ConnMetrics {
    fn default() -> Self {
        let open: Family<PoolLabels, Gauge> = Family::default();
        let closed = counter_family(CloseReason::ALL.map(|reason| CloseLabels { reason }));
        let protocol = counter_family([400, 414, 431].map(|status| ProtocolLabels { status }));
        let pool = |pool| open.get_or_create_owned(&PoolLabels { pool });
        let close = |reason| closed.get_or_create_owned(&CloseLabels { reason });
        let status = |status| protocol.get_or_create_owned(&ProtocolLabels { status });
        ConnMetrics {
            open_normal: pool(ConnPool::Normal),
            open_reserve: pool(ConnPool::Reserve),
            header_timeout: close(CloseReason::HeaderTimeout),
            idle_timeout: close(CloseReason::IdleTimeout),
            write_timeout: close(CloseReason::WriteTimeout),
            evicted: close(CloseReason::Evicted),
            refused: close(CloseReason::Refused),
            reserve_refused: close(CloseReason::ReserveRefused),
            accept_errors: Counter::default(),
            bad_request: status(400),
            uri_too_long: status(414),
            headers_too_large: status(431),
            open,
            closed,
            protocol,
        }
    }
}

impl ConnMetrics {
    fn register(&self, registry: &mut Registry) {
        registry.register(
            "splinetrack_http_connections",
            "Open connections by pool: normal, or the reserve kept for health checks",
            self.open.clone(),
        );
        registry.register(
            "splinetrack_http_connections_closed",
            "Connections closed by a limit: head, idle or write timeout, evicted at the cap for a \
             new one, refused over the cap and the reserve, answered 503 on the reserve",
            self.closed.clone(),
        );
        registry.register(
            "splinetrack_http_protocol_errors",
            "Requests answered by the connection layer before routing: unparsable (400), target \
             too long (414), head too large (431)",
            self.protocol.clone(),
        );
        registry.register(
            "splinetrack_http_accept_errors",
            "Failed accepts that made the listener back off (e.g. out of file descriptors)",
            self.accept_errors.clone(),
        );
    }
}

impl HttpMetrics {
    pub fn new(body_budget: Arc<BodyBudget>) -> Self {
        HttpMetrics {
            requests: Family::default(),
            latency: histogram_family(latency_histogram),
            connections: ConnMetrics::default(),
            body_budget,
        }
    }

    /// Counts one answered request.
    pub fn record(&self, method: &Method, route: RouteLabel, status: u16, seconds: f64) {
        let labels = RequestLabels {
            method: MethodLabel::of(method),
            route,
            status,
        };
        self.requests.get_or_create(&labels).inc();
        self.latency.get_or_create(&labels).observe(seconds);
    }

    /// Registers the HTTP series in `registry`, once.
    pub fn register(&self, registry: &mut Registry) {
        registry.register(
            "splinetrack_http_requests",
            "HTTP requests by method, route template and status",
            self.requests.clone(),
        );
        registry.register(
            "splinetrack_http_request_duration_seconds",
            "HTTP request latency (until the response head) by method, route template and status",
            self.latency.clone(),
        );
        self.connections.register(registry);
        registry.register_collector(Box::new(BudgetGauge(self.body_budget.clone())));
    }
}

/// `splinetrack_http_body_budget_bytes`, read at scrape time.
struct BudgetGauge(Arc<BodyBudget>);

impl std::fmt::Debug for BudgetGauge {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("BudgetGauge")
    }
}

impl Collector for BudgetGauge {
    fn encode(&self, mut encoder: DescriptorEncoder) -> Result<(), std::fmt::Error> {
        gauges::family(
            &mut encoder,
            "splinetrack_http_body_budget_bytes",
            "Bytes of request bodies held in memory now (`in_use`) and the budget (`limit`).",
            [
                (
                    BudgetLabels {
                        state: BudgetState::InUse,
                    },
                    self.0.in_use() as u64,
                ),
                (
                    BudgetLabels {
                        state: BudgetState::Limit,
                    },
                    self.0.total() as u64,
                ),
            ],
        )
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
    let route = RouteLabel::of(req.extensions().get::<MatchedPath>());
    let method = req.method().clone();
    let resp = next.run(req).await;
    let seconds = start.elapsed().as_secs_f64();
    let status = resp.status().as_u16();
    tracing::info!(
        target: "splinetrack::access",
        method = %method,
        route = route.name(),
        status,
        latency_ms = seconds * 1e3,
        "answered"
    );
    metrics.record(&method, route, status, seconds);
    resp
}
