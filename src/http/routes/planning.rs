//! `/v1/decompose` and `/v1/plan`: a polygonal map cut into overlapping convex cells, and a
//! certified route across it.
//!
//! The request is validated first (inline for a small map, else as its own job), so that a bad
//! one is refused without waiting behind heavy work; the decomposition or the plan then runs as
//! one job on the worker pool, polling its cancellation token (the request's deadline, or its
//! client gone). A plan's cell solves go through the service's cell cache, single flight and
//! metrics; its scenario is stored under its id, and a repeated plan is answered from the plan
//! cache.

use axum::extract::State;
use axum::response::Response;
use axum::routing::post;
use axum::Router;

use std::sync::Arc;

use super::{deadline, json_bytes, to_json_within, validate_space_on_pool};
use crate::http::error::{ApiError, Problem};
use crate::http::examples::examples;
use crate::http::extract::{Arrival, Document, Params};
use crate::http::responses::DocumentProblems;
use crate::http::state::AppState;
use crate::service::{Cost, Deadline};
use splinetrack_core::geometry::decompose as decompose_space;
use splinetrack_core::planning::{plan_with, PlanSettings};
use splinetrack_documents::{
    validate_decompose_query, validate_decompose_request_within, validate_plan_request_within,
    DecomposeQuery, DecomposeReport, DecomposeRequestDoc, MapInput, PlanInput, PlanReport,
    PlanRequestDoc,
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
    params(DecomposeQuery),
    request_body(content = DecomposeRequestDoc, content_type = "application/json",
        description = "`{\"map\": …}`: a GeoJSON Polygon, MultiPolygon or Feature holding one, \
`{\"boundary\": ring, \"holes\": [ring, …]}`, or a ROS map_server occupancy grid \
`{\"occupancy_grid\": {\"image\": base64 PGM or PNG, \"resolution\", \"origin\": [x, y, yaw], …}}` \
(its largest free region is used). Coordinates are planar metres in the map's own frame (an optional \
`frame` is echoed in the answer; longitude/latitude are refused). Holes that touch or overlap each \
other or the boundary are merged, and the answer's `map.merged` lists them. Pointers in errors start \
with `/map`.",
        examples(("map-corridor" = (
            summary = "examples/map-corridor.json",
            description = "A 10 m × 4 m corridor with a 2 m × 1 m pillar.",
            value = json!(examples().decompose.request)
        )), ("map-grid-corridor" = (
            summary = "examples/map-grid-corridor.json",
            description = "The same corridor as a 40 × 16 occupancy grid (PGM) at 0.25 m, in frame `corridor`.",
            value = json!(examples().decompose_grid.request)
        )))),
    responses(
        (status = 200, description = "Convex cells (the scenario cell format) whose union is the free space, which of them overlap, the free area, and what became of the map (its extent, how a grid was read, warnings). With `omit`, the members left out are empty lists and `omitted` gives their counts.",
            body = DecomposeReport,
            examples(("map-corridor" = (
                summary = "The answer to examples/map-corridor.json",
                description = "Computed by the core from the request example when this document was built; numbers are rounded to 6 decimals, so that the document is the same on every machine.",
                value = json!(examples().decompose.answer)
            )), ("map-grid-corridor" = (
                summary = "The answer to examples/map-grid-corridor.json",
                description = "Computed by the core from the request example when this document was built; numbers are rounded to 6 decimals.",
                value = json!(examples().decompose_grid.answer)
            )))),
        DocumentProblems,
        (status = 422, description = "An `omit` naming anything but `cells` and `overlaps` (`out_of_range` at `/omit`), or an invalid map (`invalid_document`): self-intersecting rings, holes outside the boundary, zero area…, longitude/latitude (`geographic_coordinates`), a bad occupancy grid (`invalid_image`, `non_positive` resolution, thresholds `out_of_range`, `no_free_space`), a bad MAPF grid (`invalid_grid_text`, `dimension_mismatch`, `count_mismatch` at `/map/mapf/text`, each message naming its line), each with its pointer.", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn decompose(
    State(st): State<AppState>,
    Arrival(arrival): Arrival,
    query: Result<Params<DecomposeQuery>, ApiError>,
    Document(doc): Document<DecomposeRequestDoc>,
) -> Result<Response, ApiError> {
    let deadline = deadline(&st, arrival);
    let Params(query) = query?;
    let omit = validate_decompose_query(&query)?;
    let settings = st.settings.decompose;
    let span = tracing::Span::current();
    let MapInput { space, notes } = validated_map(&st, doc, deadline).await?;
    let report = st
        .service
        .compute(Cost::Unestimated, deadline, move |cancel| {
            let _in_request = span.enter();
            let d = decompose_space(&space, &settings, cancel)?;
            Ok::<_, ApiError>(DecomposeReport::from(&d).with_map(notes).omitting(omit))
        })
        .await??;
    let body = to_json_within(&st, &report, "/map", "simplify the map, or split it")?;
    Ok(json_bytes(body))
}

/// A decomposition request validated before anything is queued (inline when its map is small):
/// a bad map is refused at once, whatever the workers are doing.
pub(crate) async fn validated_map(
    st: &AppState,
    doc: DecomposeRequestDoc,
    deadline: Deadline,
) -> Result<MapInput, ApiError> {
    let limits = st.settings.limits;
    validate_space_on_pool(st, doc, deadline, move |doc, cancel| {
        validate_decompose_request_within(doc, &limits, cancel)
    })
    .await
}

/// A plan request validated before anything is queued, as [`validated_map`].
pub(crate) async fn validated_plan(
    st: &AppState,
    doc: PlanRequestDoc,
    deadline: Deadline,
) -> Result<PlanInput, ApiError> {
    let limits = st.settings.limits;
    validate_space_on_pool(st, doc, deadline, move |doc, cancel| {
        validate_plan_request_within(doc, &limits, cancel)
    })
    .await
}

/// What plans are made under: the server's limits, decomposition budgets and solver settings.
pub(crate) fn plan_settings(st: &AppState) -> PlanSettings {
    PlanSettings {
        decompose: st.settings.decompose,
        synthesis: st.service.synthesis_settings(),
        limits: st.settings.limits,
        ..PlanSettings::default()
    }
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
        description = "The decomposition request (or `cells` instead of `map`) with `start`, `goal`, `speed`, and optional `dynamics` and `parameters` as in scenarios. An occupancy grid's free region holding the start is used; the answer's `map` echoes the frame and lists merges and how a grid was read.",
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
        (status = 422, description = "An invalid request (`invalid_document`): an invalid map, speed, dynamics or parameters, or no plan: `start_outside`, `goal_outside` (in an obstacle, outside the map, or nearer a wall than the clearance; for an occupancy grid, a start in an unknown or occupied cell), `no_route` (disconnected); each with its pointer.", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn plan(
    State(st): State<AppState>,
    Arrival(arrival): Arrival,
    Document(doc): Document<PlanRequestDoc>,
) -> Result<Response, ApiError> {
    let deadline = deadline(&st, arrival);
    let settings = plan_settings(&st);
    let PlanInput { problem, notes } = validated_plan(&st, doc, deadline).await?;
    // the answer echoes what became of the map (its frame among it): part of the key
    let mut key = problem.key(&settings);
    if let Some(n) = &notes {
        key.push_str(&serde_json::to_string(n).unwrap_or_default());
    }
    if let Some(body) = st.service.planned(&key) {
        return Ok(json_bytes(axum::body::Bytes::from_owner(body)));
    }
    let cells = st.service.worker_cells();
    let span = tracing::Span::current();
    let plan = st
        .service
        .compute(Cost::Unestimated, deadline, move |cancel| {
            let _in_request = span.enter();
            plan_with(&problem, &settings, &cells, cancel)
        })
        .await??;
    let body: Arc<[u8]> = to_json_within(
        &st,
        &PlanReport::from(&plan).with_map(notes),
        "",
        "plan over a smaller map or fewer cells",
    )?
    .into();
    // its scenario is stored like a POSTed one: GET /v1/scenarios/{id} and its rollouts work
    let id = plan.scenario.id().to_string();
    st.service.store(plan.scenario, plan.solution);
    if plan.reproducible {
        st.service.remember_plan(key, id, body.clone());
    }
    Ok(json_bytes(axum::body::Bytes::from_owner(body)))
}
