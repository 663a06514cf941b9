//! `/v1/scenarios`: solve a scenario, fetch a stored result.

use axum::extract::rejection::PathRejection;
use axum::extract::{Path, State};
use axum::http::{header, HeaderValue};
use axum::response::Response;
use axum::routing::{get, post};
use axum::Router;

use super::{cached_json, deadline, json, stored, validate};
use crate::http::error::{ApiError, Problem};
use crate::http::examples::examples;
use crate::http::extract::{parse, Arrival, JsonBody};
use crate::http::responses::{DocumentProblems, Internal, Unavailable, UnknownScenario};
use crate::http::state::AppState;
use crate::service::Solved;
use splinetrack_documents::{ScenarioDoc, SolveReport};

pub fn router() -> Router<AppState> {
    Router::new()
        .route("/v1/scenarios", post(solve))
        .route("/v1/scenarios/{id}", get(fetch))
}

/// The id of a path, or 400 `invalid_path`.
pub(crate) fn path_id(p: Result<Path<String>, PathRejection>) -> Result<String, ApiError> {
    p.map(|Path(id)| id)
        .map_err(|e| ApiError::InvalidPath(e.body_text()))
}

/// Synthesize a controller for every cell.
///
/// Cells already solved (in this scenario or any other with the same cell, segment, dynamics and
/// parameters) come from the cache, marked `"cached": true`; identical solves in flight are shared.
/// The same scenario, by content, always gets the same `id`.
#[utoipa::path(
    post,
    path = "/v1/scenarios",
    tag = "scenarios",
    request_body(
        content = ScenarioDoc,
        content_type = "application/json",
        description = "The scenario document (docs/method.md §1).",
        examples(("worked-example-1" = (
            summary = "examples/worked-example-1.json",
            description = "One 4 m × 2 m cell, one cubic segment of 4 s, inputs bounded by 6.",
            value = json!(examples().solve.request)
        )))
    ),
    responses(
        (status = 200, description = "Every cell synthesized (certified, infeasible with a diagnosis, or a numerical failure).",
            body = SolveReport,
            headers(("Content-Location" = String, description = "Where the result can be fetched again")),
            examples(("worked-example-1" = (
                summary = "The answer to examples/worked-example-1.json (the x-input bound binds)",
                description = "Computed by the core from the request example when this document was built; `solve_time_ms` is fixed at 1 (not measured) and numbers are rounded to 6 decimals, so that the document is the same on every machine.",
                value = json!(examples().solve.answer)
            )))),
        DocumentProblems,
        (status = 422, description = "The document breaks rules of docs/method.md §1 (`invalid_document`); every error with its pointer.", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn solve(
    State(st): State<AppState>,
    Arrival(arrival): Arrival,
    JsonBody(body): JsonBody,
) -> Result<Response, ApiError> {
    // A body validated before, byte for byte, whose result is stored: answer without parsing.
    if let Some(stored) = st
        .memo
        .id_of(&body)
        .and_then(|id| st.service.final_solution(&id))
    {
        return Ok(with_location(cached_json(&stored), &stored.solution.id));
    }
    let doc: ScenarioDoc = parse(&body)?;
    let deadline = deadline(&st, arrival);
    let scenario = validate(&st, doc, "", deadline).await?;
    st.memo.remember(body, scenario.id());
    let solved = st
        .service
        .solve(scenario, deadline)
        .await
        .map_err(ApiError::from)?;
    Ok(solved_response(&solved))
}

fn solved_response(solved: &Solved) -> Response {
    let resp = if solved.all_cached() {
        cached_json(&solved.stored)
    } else {
        json(&solved.stored.report(&solved.cached))
    };
    with_location(resp, &solved.stored.solution.id)
}

fn with_location(mut resp: Response, id: &str) -> Response {
    if let Ok(v) = HeaderValue::from_str(&format!("/v1/scenarios/{id}")) {
        resp.headers_mut().insert(header::CONTENT_LOCATION, v);
    }
    resp
}

/// The stored result of a scenario posted before (every cell `"cached": true`).
#[utoipa::path(
    get,
    path = "/v1/scenarios/{id}",
    tag = "scenarios",
    params(("id" = String, Path, description = "The scenario's id, as returned by POST /v1/scenarios")),
    responses(
        (status = 200, description = "The stored solve result.", body = SolveReport),
        (status = 400, description = "Malformed path (`invalid_path`).", body = Problem, content_type = "application/problem+json"),
        UnknownScenario,
        Internal,
        Unavailable,
    )
)]
pub async fn fetch(
    State(st): State<AppState>,
    Arrival(arrival): Arrival,
    id: Result<Path<String>, PathRejection>,
) -> Result<Response, ApiError> {
    let id = path_id(id)?;
    let s = stored(&st, &id, deadline(&st, arrival)).await?;
    Ok(cached_json(&s))
}
