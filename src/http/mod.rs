//! The HTTP shell: axum routes over the [`crate::service`] layer, problem documents for every
//! failure, request ids, metrics, connection limits, graceful shutdown.
//!
//! Connections are served by [`server`] (hyper's HTTP/1.1 server under the connection limits,
//! see [`conn`]). Layers of the router, outermost first: request id (honour `x-request-id` or
//! make one) → its echo on the response → the tracing span carrying it → metrics and the access
//! log → problem documents for any bare error response (axum's own included) → the panic catcher
//! (a handler's panic becomes an opaque 500) → the body limit → the routes.

pub mod budget;
pub mod conn;
pub mod error;
pub mod examples;
pub mod extract;
pub mod memo;
pub mod metrics;
pub mod openapi;
pub mod probe;
pub mod responses;
pub mod routes;
pub mod server;
pub mod state;

use std::future::Future;
use std::net::SocketAddr;
use std::sync::Arc;

use axum::body::Body;
use axum::extract::{DefaultBodyLimit, Request};
use axum::http::{header, HeaderValue, StatusCode};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::Router;
use tokio::net::TcpListener;
use tower::util::MapRequestLayer;
use tower::ServiceBuilder;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::set_header::SetResponseHeaderLayer;
use tower_http::trace::TraceLayer;

use crate::config::{LogFormat, ServeConfig, StoreConfig};
use crate::service::metrics::Registry;
use crate::service::store::redis::RedisBackend;
use crate::service::store::SharedStore;
use crate::service::{panic_message, CellSolver, Clarabel, Service};
use budget::BodyBudget;
use error::{problem_response, ApiError, Problem, PROBLEM_JSON};
use metrics::HttpMetrics;
pub use server::Stopped;
use state::{AppState, HttpSettings, Readiness};

/// Every route, with its layers, for `state`. `extra` routes (tests) get the same layers.
pub fn router(state: AppState, extra: Option<Router<AppState>>) -> Router {
    let mut routes = Router::new()
        .merge(routes::scenarios::router())
        .merge(routes::rollouts::router())
        .merge(routes::plot::router())
        .merge(routes::planning::router())
        .merge(routes::fleet::router())
        .merge(routes::trajectory::router())
        .merge(routes::controller::router())
        .merge(routes::viewer::router())
        .merge(routes::ops::router())
        .merge(openapi::router());
    if let Some(extra) = extra {
        routes = routes.merge(extra);
    }
    let routes = routes
        .fallback(|| async { ApiError::NotFound })
        // after every route is in: it applies to the routes present
        .method_not_allowed_fallback(|| async { ApiError::MethodNotAllowed });
    let body_limit = state.settings.body_limit;
    routes
        .layer(
            ServiceBuilder::new()
                .layer(SetResponseHeaderLayer::if_not_present(
                    header::X_CONTENT_TYPE_OPTIONS,
                    HeaderValue::from_static("nosniff"),
                ))
                .layer(SetResponseHeaderLayer::if_not_present(
                    header::CONTENT_SECURITY_POLICY,
                    content_security_policy,
                ))
                .layer(MapRequestLayer::new(drop_unsafe_request_id))
                .layer(SetRequestIdLayer::x_request_id(MakeRequestUuid))
                .layer(PropagateRequestIdLayer::x_request_id())
                .layer(TraceLayer::new_for_http().make_span_with(request_span))
                .layer(middleware::from_fn_with_state(
                    state.metrics.clone(),
                    metrics::track,
                ))
                .layer(middleware::from_fn(problems_for_bare_errors))
                .layer(CatchPanicLayer::custom(panic_response))
                .layer(DefaultBodyLimit::max(body_limit)),
        )
        .with_state(state)
}

/// The request ids taken as sent: 1 to 128 of `A-Z a-z 0-9 . _ : -`. Any other is replaced by a
/// generated one (it would be echoed and logged: spaces, quotes or `key=value` forge log lines).
fn is_safe_request_id(id: &[u8]) -> bool {
    (1..=128).contains(&id.len())
        && id
            .iter()
            .all(|&b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b':' | b'-'))
}

/// Removes an `x-request-id` that [`is_safe_request_id`] refuses (or that is sent more than
/// once), so that the next layer makes one.
fn drop_unsafe_request_id(mut req: Request) -> Request {
    let ids = req.headers().get_all("x-request-id");
    let mut it = ids.iter();
    let safe = match (it.next(), it.next()) {
        (Some(id), None) => is_safe_request_id(id.as_bytes()),
        (None, _) => true,
        _ => false,
    };
    if !safe {
        req.headers_mut().remove("x-request-id");
    }
    req
}

/// The Content-Security-Policy of SVG answers: no script, no fetch, the inline styles it has.
const SVG_CSP: &str = "default-src 'none'; style-src 'unsafe-inline'";
/// The Content-Security-Policy of HTML pages that set none of their own: the Swagger UI at
/// `/docs` (its own files, its inline styles and `data:` icons, requests to this origin only for
/// "try it out"). The viewer sets a stricter one itself.
const HTML_CSP: &str =
    "default-src 'self'; img-src 'self' data:; style-src 'self' 'unsafe-inline'; \
     script-src 'self'; connect-src 'self'; frame-ancestors 'none'; base-uri 'none'; \
     form-action 'self'";

/// The policy for a response that has none: by its media type, SVG pictures and HTML pages (a
/// policy applies to documents, not to the scripts and styles they load).
fn content_security_policy<B>(resp: &axum::http::Response<B>) -> Option<HeaderValue> {
    let media = resp.headers().get(header::CONTENT_TYPE)?.as_bytes();
    if media.starts_with(b"image/svg+xml") {
        Some(HeaderValue::from_static(SVG_CSP))
    } else if media.starts_with(b"text/html") {
        Some(HeaderValue::from_static(HTML_CSP))
    } else {
        None
    }
}

fn request_span(req: &Request<Body>) -> tracing::Span {
    let id = req
        .headers()
        .get("x-request-id")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("-");
    tracing::info_span!(
        "request",
        request_id = %id,
        method = %req.method(),
        // quoted and escaped: a path is the client's string
        path = ?req.uri().path(),
    )
}

/// A handler panicked: log it (inside the request's span) and answer an opaque 500.
fn panic_response(err: Box<dyn std::any::Any + Send + 'static>) -> Response {
    tracing::error!(panic = %panic_message(&*err), "a handler panicked");
    ApiError::Internal.into_response()
}

/// Turns any error response that is not already a problem document (axum's rejections and
/// defaults, Swagger UI's 404s) into one with the same status and headers.
async fn problems_for_bare_errors(req: Request, next: Next) -> Response {
    let resp = next.run(req).await;
    let status = resp.status();
    if !(status.is_client_error() || status.is_server_error()) {
        return resp;
    }
    let is_problem = resp
        .headers()
        .get(header::CONTENT_TYPE)
        .is_some_and(|v| v.as_bytes().starts_with(PROBLEM_JSON.as_bytes()));
    if is_problem {
        return resp;
    }
    let (mut parts, _) = resp.into_parts();
    let api = match status {
        StatusCode::NOT_FOUND => ApiError::NotFound,
        StatusCode::METHOD_NOT_ALLOWED => ApiError::MethodNotAllowed,
        StatusCode::UNSUPPORTED_MEDIA_TYPE => ApiError::UnsupportedMediaType,
        s if s.is_server_error() => {
            tracing::error!(status = %s, "a bare server error was answered");
            ApiError::Internal
        }
        s => ApiError::BadRequest(format!(
            "the request was refused ({})",
            s.canonical_reason().unwrap_or("client error")
        )),
    };
    let mut problem: Problem = api.problem();
    problem.status = status.as_u16();
    problem.title = status.canonical_reason().unwrap_or("Error").into();
    let (_, body) = problem_response(&problem).into_parts();
    parts.headers.remove(header::CONTENT_LENGTH);
    parts
        .headers
        .insert(header::CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON));
    Response::from_parts(parts, body)
}

/// The running server's handles, before it serves.
pub struct Application {
    listener: TcpListener,
    router: Router,
    state: AppState,
    config: ServeConfig,
}

impl Application {
    /// Binds the listener (port 0: any free port) and builds the service with the real solver.
    pub async fn build(config: ServeConfig) -> std::io::Result<Application> {
        Self::build_with(config, Arc::new(Clarabel), None).await
    }

    /// As [`build`](Self::build), with another cell solver and extra routes (for tests).
    pub async fn build_with(
        config: ServeConfig,
        solver: Arc<dyn CellSolver>,
        extra: Option<Router<AppState>>,
    ) -> std::io::Result<Application> {
        let listener = TcpListener::bind(config.addr).await?;
        let shared = match &config.store {
            Some(store) => {
                let shared = Arc::new(connect_store(store)?);
                SharedStore::monitor(&shared, store.settings.cooldown.min(STORE_PING));
                Some(shared)
            }
            None => None,
        };
        let service = Service::new(config.service(), solver, shared)?;
        let budget = Arc::new(BodyBudget::new(config.connections.body_budget));
        let metrics = Arc::new(HttpMetrics::new(budget.clone()));
        let memo = Arc::new(memo::BodyMemo::new(config.cache_entries));
        let mut registry = Registry::default();
        metrics.register(&mut registry);
        service.register_metrics(&mut registry);
        memo.register_metrics(&mut registry);
        let state = AppState {
            service,
            settings: Arc::new(HttpSettings {
                limits: config.limits,
                scenario_limits: config.scenario_limits(),
                decompose: config.decompose,
                deadline: config.deadline,
                body_limit: config.body_limit,
                max_response: config.max_response,
                body_timeout: config.connections.body_timeout,
            }),
            readiness: Readiness::new(),
            metrics,
            registry: Arc::new(registry),
            memo,
            budget,
        };
        let router = router(state.clone(), extra);
        Ok(Application {
            listener,
            router,
            state,
            config,
        })
    }

    /// The address actually bound.
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.listener.local_addr()
    }

    pub fn port(&self) -> u16 {
        self.local_addr().map_or(0, |a| a.port())
    }

    pub fn service(&self) -> Service {
        self.state.service.clone()
    }

    pub fn readiness(&self) -> Readiness {
        self.state.readiness.clone()
    }

    /// Serves until `shutdown` resolves; then readiness goes false, requests are still accepted
    /// for the drain period, new connections stop, and in-flight requests get the grace period to
    /// finish. Returns once every connection closed or the grace period ran out.
    pub async fn run_until(self, shutdown: impl Future<Output = ()> + Send + 'static) {
        self.serve_until(shutdown).await;
    }

    /// As [`run_until`](Self::run_until), telling whether requests were still in flight when the
    /// grace period ran out.
    pub async fn serve_until(self, shutdown: impl Future<Output = ()> + Send + 'static) -> Stopped {
        let Application {
            listener,
            router,
            state,
            config,
        } = self;
        let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
        let readiness = state.readiness.clone();
        let drain = config.drain;
        tokio::spawn(async move {
            shutdown.await;
            readiness.set_draining();
            tracing::info!(
                drain_ms = drain.as_millis() as u64,
                "shutdown requested: not ready"
            );
            tokio::time::sleep(drain).await;
            // (once true, the receivers see it whether or not the sender is still there)
            let _ = stop_tx.send(true);
        });
        let server = Arc::new(server::Server::new(conn::ServiceContext {
            router,
            limits: config.connections,
            metrics: state.metrics.clone(),
        }));
        let grace = config.grace;
        let stopped = server.run(listener, stop_rx, grace).await;
        match stopped {
            Stopped::Drained => tracing::info!("every request in flight was answered"),
            Stopped::GraceExpired { in_flight } => tracing::warn!(
                grace_ms = grace.as_millis() as u64,
                in_flight,
                "grace period over; exiting with requests in flight"
            ),
        }
        state.service.close();
        stopped
    }

    /// Serves until SIGINT or SIGTERM.
    pub async fn run_until_signalled(self) -> Stopped {
        self.serve_until(shutdown_signal()).await
    }
}

/// How often the shared store is pinged at most (its breaker's cooldown, when shorter).
const STORE_PING: std::time::Duration = std::time::Duration::from_secs(1);

/// The shared store of `config` (on the async runtime). It connects lazily: a store that is down
/// at start is reported by `/readyz`, not an error; a URL that is not Redis's is.
fn connect_store(config: &StoreConfig) -> std::io::Result<SharedStore> {
    let backend = RedisBackend::connect(
        &config.url,
        config.password.as_ref().map(|p| p.0.as_str()),
        config.settings.timeout,
    )
    .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))?;
    let store = SharedStore::new(Arc::new(backend), config.settings.clone());
    tracing::info!(
        store = %store.describe(),
        sealed_with_secret = config.settings.secret.is_some(),
        "sharing results through the store"
    );
    Ok(store)
}

/// Resolves on SIGINT (Ctrl-C) or, on Unix, SIGTERM.
pub async fn shutdown_signal() {
    let ctrl_c = async {
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => {},
        () = term => {},
    }
}

/// Installs the global tracing subscriber: `RUST_LOG` (default `info`), text or JSON lines.
pub fn init_tracing(format: LogFormat) {
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    let ansi = std::io::IsTerminal::is_terminal(&std::io::stdout());
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_ansi(ansi);
    let _ = match format {
        LogFormat::Text => builder.try_init(),
        LogFormat::Json => builder
            .json()
            .with_current_span(true)
            .with_span_list(false)
            .try_init(),
    };
}

/// Panics are logged through tracing only (as one JSON line with `--log-format json`), never
/// as the default hook's text on stderr; the request's span, when there is one, says which.
/// The catchers (the HTTP layer's, the workers') then answer or go on.
pub fn log_panics_through_tracing() {
    std::panic::set_hook(Box::new(|info| {
        let location = info
            .location()
            .map(|l| format!("{}:{}", l.file(), l.line()))
            .unwrap_or_default();
        tracing::error!(
            panic = %panic_message(info.payload()),
            location,
            "a thread panicked"
        );
    }));
}

/// `splinetrack serve`: builds the runtime and serves until a signal.
pub fn serve(config: ServeConfig) -> std::io::Result<Stopped> {
    init_tracing(config.log_format);
    log_panics_through_tracing();
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_name("splinetrack-io")
        .build()?;
    runtime.block_on(async move {
        let app = Application::build(config.clone()).await?;
        tracing::info!(
            addr = %app.local_addr()?,
            workers = config.workers,
            queue = config.queue,
            deadline_ms = config.deadline.as_millis() as u64,
            cache_entries = config.cache_entries,
            body_limit = config.body_limit,
            max_connections = config.connections.max_connections,
            "listening"
        );
        let stopped = app.run_until_signalled().await;
        tracing::info!("stopped");
        Ok(stopped)
    })
}
