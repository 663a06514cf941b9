//! Operations: liveness, readiness, version, metrics.

use axum::extract::State;
use axum::http::{header, HeaderValue};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::{Json, Router};
use std::borrow::Cow;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::http::error::{ApiError, Problem};
use crate::http::state::AppState;
use crate::service::metrics;
use crate::service::store::StoreState;

pub fn router() -> Router<AppState> {
    Router::new()
        .route("/healthz", get(healthz))
        .route("/readyz", get(readyz))
        .route("/version", get(version))
        .route("/metrics", get(metrics))
}

// `Deserialize` (here and for `Version`) is for clients and tests: the service only writes them.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct Health {
    /// `ok`, `ready`, or (`/healthz`) `degraded`: alive, but every worker has been on one job
    /// for over a second, so new work waits or is refused.
    #[schema(example = "ok")]
    pub status: Cow<'static, str>,
    /// Why the status is `degraded`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detail: Option<String>,
    /// (`/readyz`, with a shared store) `up`, or `down` while this replica works alone: the store
    /// is optional, so the replica is ready either way.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(example = "up")]
    pub store: Option<Cow<'static, str>>,
}

/// `/healthz` says `degraded` once every worker has been on its current job this long.
pub const DEGRADED_AFTER: std::time::Duration = std::time::Duration::from_secs(1);

#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct Version {
    #[schema(example = "splinetrack")]
    pub name: Cow<'static, str>,
    #[schema(example = "0.1.0")]
    pub version: Cow<'static, str>,
    /// Part of every cell's cache key: results change only when it does.
    #[schema(example = "splinetrack-0.1.0/clarabel-0.11/formulation-3")]
    pub solver_version: Cow<'static, str>,
}

/// The process is alive; `degraded` when long jobs hold every worker (still 200: a restart would
/// not help, but a load balancer may prefer another instance).
#[utoipa::path(get, path = "/healthz", tag = "operations",
    responses((status = 200, description = "Alive: `ok`, or `degraded` with a `detail` when every worker has been on one job for over a second.", body = Health,
        example = json!({"status": "ok"}))))]
pub async fn healthz(State(st): State<AppState>) -> Json<Health> {
    match st.service.saturated_for() {
        Some(busy) if busy >= DEGRADED_AFTER => Json(Health {
            status: "degraded".into(),
            detail: Some(format!(
                "every worker has been on one job for {} ms; {} jobs are queued",
                busy.as_millis(),
                st.service.queued()
            )),
            store: None,
        }),
        _ => Json(Health {
            status: "ok".into(),
            detail: None,
            store: None,
        }),
    }
}

/// Ready for traffic; 503 `draining` once shutdown has begun. With a shared store, `store` says
/// whether it is `up` or `down` (then this replica works alone, and is still ready).
#[utoipa::path(get, path = "/readyz", tag = "operations",
    responses(
        (status = 200, description = "Ready; with a shared store, its state (`up`, or `down`: the replica works alone).", body = Health, example = json!({"status": "ready"})),
        (status = 503, description = "Shutting down (`draining`).", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn readyz(State(st): State<AppState>) -> Result<Json<Health>, ApiError> {
    if st.readiness.is_ready() {
        Ok(Json(Health {
            status: "ready".into(),
            detail: None,
            store: st.service.store_state().map(|s| match s {
                StoreState::Up => "up".into(),
                StoreState::Down => "down".into(),
            }),
        }))
    } else {
        Err(ApiError::Draining)
    }
}

/// The build's version and the solver version in cache keys.
#[utoipa::path(get, path = "/version", tag = "operations",
    responses((status = 200, description = "Versions.", body = Version)))]
pub async fn version() -> Json<Version> {
    Json(Version {
        name: env!("CARGO_PKG_NAME").into(),
        version: env!("CARGO_PKG_VERSION").into(),
        solver_version: splinetrack_core::scenario::SOLVER_VERSION.into(),
    })
}

/// Prometheus metrics (text format 0.0.4): requests and latency per route and status, solve times,
/// solver statuses, cache hits and misses, workers busy, jobs queued, requests shed.
#[utoipa::path(get, path = "/metrics", tag = "operations",
    responses((status = 200, description = "Prometheus text exposition.", content_type = "text/plain; version=0.0.4", body = String)))]
pub async fn metrics(State(st): State<AppState>) -> Response {
    let mut out = String::with_capacity(16 * 1024);
    metrics::encode(&st.registry, &mut out);
    let mut r = out.into_response();
    r.headers_mut().insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static(metrics::CONTENT_TYPE),
    );
    r
}
