//! `GET /v1/scenarios/{id}/plot.svg`: the paper's figure, with random agents if asked.

use axum::extract::rejection::{PathRejection, QueryRejection};
use axum::extract::{Path, Query, State};
use axum::http::{header, HeaderValue};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use serde::Deserialize;
use utoipa::IntoParams;

use super::scenarios::path_id;
use super::{deadline, stored};
use crate::http::error::{ApiError, Problem};
use crate::http::extract::Arrival;
use crate::http::responses::{Internal, Unavailable, UnknownScenario};
use crate::http::state::AppState;
use crate::service::Cost;
use splinetrack_core::error::Invalid;
use splinetrack_core::render::{check_drawable, plot as render};
use splinetrack_core::rollout::simulate_on;
use splinetrack_documents::{validate_rollout, NoiseDoc, RandomAgentsDoc, RolloutDoc};

pub fn router() -> Router<AppState> {
    Router::new().route("/v1/scenarios/{id}/plot.svg", get(plot))
}

/// Agents to draw. Errors point into the query as if it were the object `{agents, seed, noise}`.
#[derive(Debug, Clone, Default, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct PlotQuery {
    /// Random agents drawn uniformly over the cells' shrunk interiors, simulated and drawn (default 0).
    #[serde(default)]
    #[param(maximum = 1000)]
    pub agents: usize,
    /// Seed of the random starts and of the noise (default 0).
    #[serde(default)]
    #[param(format = "uint64", maximum = 18446744073709551615_u64)]
    pub seed: u64,
    /// σ of the input noise held over each step (default none).
    #[serde(default)]
    #[param(minimum = 0.0, maximum = 1e6)]
    pub noise: Option<f64>,
}

/// Draw a stored scenario: every cell's walls, the reference, the control points, for a tube
/// certificate the tube of radius ρ around the reference, and the paths of `agents` random agents
/// (with input noise `noise`).
#[utoipa::path(
    get,
    path = "/v1/scenarios/{id}/plot.svg",
    tag = "scenarios",
    params(("id" = String, Path, description = "The scenario's id, as returned by POST /v1/scenarios"), PlotQuery),
    responses(
        (status = 200, description = "The picture.", content_type = "image/svg+xml", body = String),
        (status = 400, description = "Malformed path or query (`invalid_path`, `invalid_query`).", body = Problem, content_type = "application/problem+json"),
        UnknownScenario,
        (status = 413, description = "Too many agents (`too_large` at `/agents`), or more integration steps or path samples than the limits allow for the scenario's default horizon (`too_large`).", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid query values (`invalid_document`), cells not certified while agents are asked (`not_certified`), or a scenario that cannot be drawn (`unsupported`).", body = Problem, content_type = "application/problem+json"),
        Internal,
        Unavailable,
    )
)]
pub async fn plot(
    State(st): State<AppState>,
    Arrival(arrival): Arrival,
    id: Result<Path<String>, PathRejection>,
    query: Result<Query<PlotQuery>, QueryRejection>,
) -> Result<Response, ApiError> {
    let deadline = deadline(&st, arrival);
    let id = path_id(id)?;
    let Query(q) = query.map_err(|e| ApiError::InvalidQuery(e.body_text()))?;
    let s = stored(&st, &id)?;
    // refuse what cannot be drawn before simulating agents for it
    check_drawable(&s.scenario).map_err(|e| ApiError::Unsupported(e.to_string()))?;
    // the query is checked even when it asks for no agent (a bad `noise` is refused either way)
    let doc = RolloutDoc {
        random_agents: Some(RandomAgentsDoc {
            count: q.agents,
            seed: q.seed,
            region: None,
        }),
        noise: q.noise.map(|std| NoiseDoc::gaussian(std, q.seed)),
        ..RolloutDoc::default()
    };
    let spec = validate_rollout(&doc, &s.scenario, &st.settings.limits, "")
        .map_err(|inv| ApiError::from(query_pointers(inv)))?;
    let rollout = if q.agents > 0 {
        let controllers = s.solution.controllers().map_err(ApiError::NotCertified)?;
        Some((controllers, spec))
    } else {
        None
    };
    let job = s.clone();
    let svg = st
        .service
        .compute(Cost::Unestimated, deadline, move || {
            let outcome = rollout
                .map(|(controllers, spec)| simulate_on(&job.scenario, &controllers, &spec, 1));
            render(&job.scenario, Some(&job.solution), outcome.as_ref())
        })
        .await
        .map_err(ApiError::from)??;
    let mut resp = svg.into_response();
    resp.headers_mut().insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("image/svg+xml"),
    );
    Ok(resp)
}

/// Re-points rollout-document errors at the query parameters they came from.
fn query_pointers(inv: Invalid) -> Invalid {
    inv.map_pointers(|p| match p {
        "/random_agents/count" | "/random_agents" | "/agents" => "/agents".into(),
        p if p.starts_with("/noise") => "/noise".into(),
        p => p.to_string(),
    })
}
