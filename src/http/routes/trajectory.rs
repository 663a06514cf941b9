//! `GET /v1/scenarios/{id}/trajectory` and `…/trajectory.csv`: a stored scenario's reference
//! sampled in time, as JSON or as CSV (one operation each, so that a generated client knows what
//! it reads), with the command of a differential-drive robot that follows it if asked.

use axum::extract::rejection::PathRejection;
use axum::extract::{Path, State};
use axum::http::{header, HeaderValue};
use axum::response::Response;
use axum::routing::get;
use axum::Router;
use std::time::Instant;

use super::scenarios::path_id;
use super::{deadline, json_bytes, stored, to_json};
use crate::http::error::{ApiError, Problem};
use crate::http::examples::examples;
use crate::http::extract::{Arrival, Params};
use crate::http::responses::{Internal, Unavailable, UnknownScenario};
use crate::http::state::AppState;
use crate::service::Cost;
use splinetrack_core::error::{ErrorCode, Invalid};
use splinetrack_core::trajectory::{sample_with, TrajectoryError};
use splinetrack_documents::{
    trajectory_csv, validate_trajectory, TrajectoryDoc, TrajectoryFormat, TrajectoryQuery,
};

/// The media type of a CSV answer.
pub const TEXT_CSV: &str = "text/csv; charset=utf-8";

pub fn router() -> Router<AppState> {
    Router::new()
        .route("/v1/scenarios/{id}/trajectory", get(trajectory))
        .route(
            "/v1/scenarios/{id}/trajectory.csv",
            get(trajectory_csv_table),
        )
}

/// Sample a stored scenario's reference every `dt` seconds: time, segment, position, velocity,
/// acceleration and (2-D) heading per sample, and with `lookahead` the heading, forward speed,
/// turn rate and axle of a differential-drive robot whose look-ahead point follows the reference
/// exactly. The reference does not depend on the certificate: any stored scenario can be sampled.
/// The same samples as CSV: `GET /v1/scenarios/{id}/trajectory.csv`.
#[utoipa::path(
    get,
    path = "/v1/scenarios/{id}/trajectory",
    tag = "scenarios",
    params(("id" = String, Path, description = "The scenario's id, as returned by POST /v1/scenarios"), TrajectoryQuery),
    responses(
        (status = 200, description = "The samples.", body = TrajectoryDoc,
            examples(("worked-example-1" = (
                summary = "examples/worked-example-1.json at dt=0.5&lookahead=0.2",
                description = "Computed by the core from examples/worked-example-1.json when this document was built, with the query `dt=0.5&lookahead=0.2`; numbers are rounded to 6 decimals.",
                value = json!(examples().trajectory.answer)
            )))),
        (status = 400, description = "Malformed path or query (`invalid_path`; `invalid_query`: a value that is not a number, an unknown or repeated parameter, with the parameter as pointer; `format` is one: the CSV is its own operation, `trajectory.csv`).", body = Problem, content_type = "application/problem+json",
            examples(("dt-not-a-number" = (
                summary = "examples/worked-example-1.json at dt=abc",
                description = "What the service answers the query `dt=abc`, made by its query parser when this document was built.",
                value = json!(examples().trajectory_invalid_query.answer)
            )))),
        UnknownScenario,
        (status = 413, description = "More samples than the limit (`too_large` at `/dt`, `limits.max_trajectory_samples`), an answer over the response limit (`too_large` at `/dt`), or a look-ahead distance so short that the robot's heading would take too many integration substeps (`too_large` at `/lookahead`).", body = Problem, content_type = "application/problem+json",
            examples(("too-many-samples" = (
                summary = "examples/worked-example-1.json at dt=0.00001",
                description = "What the service answers the query `dt=0.00001` under the default limits (its 4 s reference would take 400 001 samples), made by the core's check when this document was built.",
                value = json!(examples().trajectory_too_large.answer)
            )))),
        (status = 422, description = "Invalid query values (`invalid_document`, the parameter as pointer: `dt` not finite and positive at `/dt`, `lookahead` not finite and positive or on a scenario that is not 2-D at `/lookahead`, `heading` not finite or without `lookahead` at `/heading`).", body = Problem, content_type = "application/problem+json"),
        Internal,
        Unavailable,
    )
)]
pub async fn trajectory(
    State(st): State<AppState>,
    Arrival(arrival): Arrival,
    id: Result<Path<String>, PathRejection>,
    query: Result<Params<TrajectoryQuery>, ApiError>,
) -> Result<Response, ApiError> {
    let query = query.map_err(csv_moved)?;
    let body = sample(st, arrival, id, query, TrajectoryFormat::Json).await?;
    Ok(json_bytes(body))
}

/// A `format` parameter on the JSON operation is told where the CSV is.
fn csv_moved(e: ApiError) -> ApiError {
    match e {
        ApiError::InvalidQuery { pointer, .. } if pointer == "/format" => ApiError::InvalidQuery {
            pointer,
            message: "this operation answers JSON; the CSV of a trajectory is its own \
                      operation, GET /v1/scenarios/{id}/trajectory.csv, with the same parameters"
                .into(),
        },
        e => e,
    }
}

/// The samples of `GET /v1/scenarios/{id}/trajectory` with the same query, as CSV: a header row
/// of the column names (`TrajectoryDoc.columns`), then one row per sample.
#[utoipa::path(
    get,
    path = "/v1/scenarios/{id}/trajectory.csv",
    tag = "scenarios",
    operation_id = "trajectory_csv",
    params(("id" = String, Path, description = "The scenario's id, as returned by POST /v1/scenarios"), TrajectoryQuery),
    responses(
        (status = 200, description = "The samples as CSV.",
            content((String = "text/csv", examples(("worked-example-1-csv" = (
                summary = "examples/worked-example-1.json at dt=0.5",
                description = "Computed by the core from examples/worked-example-1.json when this document was built, with the query `dt=0.5`; numbers are rounded to 6 decimals.",
                value = json!(examples().trajectory_csv.answer)
            )))))),
        (status = 400, description = "Malformed path or query, as for `trajectory`.", body = Problem, content_type = "application/problem+json"),
        UnknownScenario,
        (status = 413, description = "Too many samples or too long an answer, as for `trajectory`.", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid query values, as for `trajectory`.", body = Problem, content_type = "application/problem+json"),
        Internal,
        Unavailable,
    )
)]
pub async fn trajectory_csv_table(
    State(st): State<AppState>,
    Arrival(arrival): Arrival,
    id: Result<Path<String>, PathRejection>,
    query: Result<Params<TrajectoryQuery>, ApiError>,
) -> Result<Response, ApiError> {
    let body = sample(st, arrival, id, query?, TrajectoryFormat::Csv).await?;
    let mut r = Response::new(body.into());
    r.headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static(TEXT_CSV));
    Ok(r)
}

/// The samples of a stored scenario, written in `format`, within the response limit.
async fn sample(
    st: AppState,
    arrival: Instant,
    id: Result<Path<String>, PathRejection>,
    Params(q): Params<TrajectoryQuery>,
    format: TrajectoryFormat,
) -> Result<Vec<u8>, ApiError> {
    let deadline = deadline(&st, arrival);
    let id = path_id(id)?;
    let s = stored(&st, &id, deadline).await?;
    // refused before anything is queued: cheap, and the same checks the sampling makes
    let request = validate_trajectory(&q, &s.scenario, &st.settings.limits)?;
    let limit = st.settings.max_response;
    st.service
        .compute(Cost::Bounded, deadline, move |cancel| {
            let tr = sample_with(&s.scenario, request.dt, &request.options, cancel).map_err(
                |e| match e {
                    TrajectoryError::Invalid(inv) => ApiError::from(inv),
                    TrajectoryError::Cancelled(c) => c.into(),
                },
            )?;
            let doc = TrajectoryDoc::from(tr);
            let body = match format {
                TrajectoryFormat::Json => to_json(&doc)?,
                TrajectoryFormat::Csv => trajectory_csv(&doc).into_bytes(),
            };
            within(body, limit, doc.samples.len())
        })
        .await?
}

/// The body, if it is within the response limit; else a 413 at `/dt`: fewer samples make it
/// smaller.
fn within(body: Vec<u8>, limit: usize, samples: usize) -> Result<Vec<u8>, ApiError> {
    if body.len() <= limit {
        return Ok(body);
    }
    Err(Invalid::one(
        ErrorCode::TooLarge,
        "/dt",
        format!(
            "the {samples} samples take {} bytes, over the server's response limit of {limit} \
             bytes: use a larger dt",
            body.len()
        ),
    )
    .into())
}
