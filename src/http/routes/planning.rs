//! `/v1/decompose` and `/v1/plan`: a polygonal map cut into overlapping convex cells, and a
//! certified route across it.
//!
//! Both run as one job on the worker pool under the request's deadline: validating a large map,
//! decomposing it and planning (which synthesizes and re-solves cells) all take CPU time that
//! must not block the async runtime.

use axum::extract::State;
use axum::response::Response;
use axum::routing::post;
use axum::Router;

use super::{deadline, json};
use crate::http::error::{ApiError, Problem};
use crate::http::examples::examples;
use crate::http::extract::{Arrival, Document};
use crate::http::responses::DocumentProblems;
use crate::http::state::AppState;
use crate::service::Cost;
use splinetrack_core::geometry::{decompose as decompose_space, DecomposeSettings};
use splinetrack_core::planning::{plan as plan_route, PlanSettings};
use splinetrack_documents::{
    validate_decompose_request, validate_plan_request, DecomposeReport, DecomposeRequestDoc,
    PlanReport, PlanRequestDoc,
};

pub fn router() -> Router<AppState> {
    Router::new()
        .route("/v1/decompose", post(decompose))
        .route("/v1/plan", post(plan))
}

/// Cut a map's free space into overlapping convex cells.
#[utoipa::path(
    post,
    path = "/v1/decompose",
    tag = "planning",
    request_body(content = DecomposeRequestDoc, content_type = "application/json",
        description = "`{\"map\": …}`: a GeoJSON Polygon, MultiPolygon or Feature holding one, or \
`{\"boundary\": ring, \"holes\": [ring, …]}`. Pointers in errors start with `/map`.",
        examples(("map-corridor" = (
            summary = "examples/map-corridor.json",
            description = "A 10 m × 4 m corridor with a 2 m × 1 m pillar.",
            value = json!(examples().decompose.request)
        )))),
    responses(
        (status = 200, description = "Convex cells (the scenario cell format) whose union is the free space, which of them overlap, and the free area.",
            body = DecomposeReport,
            examples(("map-corridor" = (
                summary = "The answer to examples/map-corridor.json",
                description = "Computed by the core from the request example when this document was built; numbers are rounded to 6 decimals, so that the document is the same on every machine.",
                value = json!(examples().decompose.answer)
            )))),
        DocumentProblems,
        (status = 422, description = "An invalid map (`invalid_document`): self-intersecting rings, holes outside the boundary, zero area…, each with its pointer.", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn decompose(
    State(st): State<AppState>,
    Arrival(arrival): Arrival,
    Document(doc): Document<DecomposeRequestDoc>,
) -> Result<Response, ApiError> {
    let deadline = deadline(&st, arrival);
    let limits = st.settings.limits;
    let span = tracing::Span::current();
    let report = st
        .service
        .compute(Cost::Unestimated, deadline, move || {
            let _in_request = span.enter();
            let space = validate_decompose_request(&doc, &limits)?;
            let d = decompose_space(&space, &DecomposeSettings::default()).map_err(|e| {
                tracing::error!(error = %e, "a validated map did not decompose");
                ApiError::Internal
            })?;
            Ok::<_, ApiError>(DecomposeReport::from(&d))
        })
        .await
        .map_err(ApiError::from)??;
    Ok(json(&report))
}

/// Plan a certified route from a start to a goal across a map (or convex cells).
///
/// The route is a shortest chain of overlapping cells; each cell gets one cubic segment, and the
/// scenario is synthesized with the service's solver limits. Cells that do not certify are
/// adjusted (slowed, control points pulled inward, split) and `adjustments` says how.
#[utoipa::path(
    post,
    path = "/v1/plan",
    tag = "planning",
    request_body(content = PlanRequestDoc, content_type = "application/json",
        description = "The decomposition request (or `cells` instead of `map`) with `start`, `goal`, `speed`, and optional `dynamics` and `parameters` as in scenarios.",
        examples(("plan-corridor" = (
            summary = "examples/plan-corridor.json",
            description = "Across the corridor of examples/map-corridor.json, around its pillar, at 1 m/s with a clearance of 0.1 m.",
            value = json!(examples().plan.request)
        )))),
    responses(
        (status = 200, description = "The route (free-space cell per scenario cell), the scenario, its solve result, and the adjustments made.",
            body = PlanReport,
            examples(("plan-corridor" = (
                summary = "The answer to examples/plan-corridor.json",
                description = "Computed by the core from the request example when this document was built; `solve_time_ms` is fixed at 1 (not measured) and numbers are rounded to 6 decimals, so that the document is the same on every machine.",
                value = json!(examples().plan.answer)
            )))),
        DocumentProblems,
        (status = 422, description = "An invalid request (`invalid_document`): an invalid map, speed, dynamics or parameters, or no plan: `start_outside`, `goal_outside` (in an obstacle, outside the map, or nearer a wall than the clearance), `no_route` (disconnected); each with its pointer.", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn plan(
    State(st): State<AppState>,
    Arrival(arrival): Arrival,
    Document(doc): Document<PlanRequestDoc>,
) -> Result<Response, ApiError> {
    let deadline = deadline(&st, arrival);
    let limits = st.settings.limits;
    let settings = PlanSettings {
        synthesis: st.service.synthesis_settings(),
        limits,
        ..PlanSettings::default()
    };
    let span = tracing::Span::current();
    let report = st
        .service
        .compute(Cost::Unestimated, deadline, move || {
            let _in_request = span.enter();
            let problem = validate_plan_request(&doc, &limits)?;
            let plan = plan_route(&problem, &settings)?;
            Ok::<_, ApiError>(PlanReport::from(&plan))
        })
        .await
        .map_err(ApiError::from)??;
    Ok(json(&report))
}
