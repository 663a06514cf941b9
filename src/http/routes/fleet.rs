//! `/v1/fleet/plan`: many robots on one map, each on its own certified route, scheduled on a
//! shared clock so that their tube certificates keep them apart.
//!
//! As `/v1/plan`: the request is validated before anything is queued, then the whole fleet —
//! every robot's plan, its schedule against those before it, and the separation report — runs as
//! one job on the worker pool within the request's deadline, polling its cancellation token. Cell
//! solves go through the service's cell cache; every robot's scenario is stored under its id, so
//! that its rollouts, controllers and pictures work as for a plan.

use axum::extract::State;
use axum::response::Response;
use axum::routing::post;
use axum::Router;

use super::planning::plan_settings;
use super::{deadline, json_bytes, to_json_within};
use crate::http::error::{ApiError, Problem};
use crate::http::examples::examples;
use crate::http::extract::{Arrival, Document};
use crate::http::responses::DocumentProblems;
use crate::http::state::AppState;
use crate::service::{cells_cost, Cost};
use splinetrack_core::fleet::{plan_fleet, FleetSettings};
use splinetrack_documents::{validate_fleet_request, FleetPlanReport, FleetPlanRequestDoc};

pub fn router() -> Router<AppState> {
    Router::new().route("/v1/fleet/plan", post(fleet_plan))
}

/// Plan a fleet: a certified route per robot, and when each runs it.
///
/// Robots are planned in request order, each alone with the planner of `/v1/plan` and a tube
/// certificate, then scheduled against those before it by the smallest start delay and holds at
/// its switching points such that the distance of their references never falls below the sum of
/// both robots' clearances and tube radii, tested exactly on the polynomials (never by sampling
/// alone). A fleet that cannot be separated is refused, never answered with a negative margin.
#[utoipa::path(
    post,
    path = "/v1/fleet/plan",
    tag = "planning",
    request_body(content = FleetPlanRequestDoc, content_type = "application/json",
        description = "The free space (`map` or `cells`), the fleet's `speed` and `parameters` (a tube certificate), and `robots` with their ids, starts, goals and optional own `speed` and `parameters`.",
        examples(("fleet-crossing" = (
            summary = "examples/fleet-crossing.json",
            description = "Two robots whose routes cross where two aisles meet.",
            value = json!(examples().fleet.request)
        )))),
    responses(
        (status = 200, description = "Every robot's plan (as `/v1/plan` answers it) and schedule, and the smallest separation margin with its pair and time and a certified lower bound (never negative).",
            body = FleetPlanReport,
            examples(("fleet-crossing" = (
                summary = "The answer to examples/fleet-crossing.json",
                description = "Computed by the core from the request example when this document was built; `solve_time_ms` is fixed at 1 (not measured) and numbers are rounded to 6 decimals, so that the document is the same on every machine.",
                value = json!(examples().fleet.answer)
            )))),
        DocumentProblems,
        (status = 413, description = "More robots than `limits.max_fleet_robots` (`too_large` at `/robots`), a schedule that needs more search than its budget (`too_large` at `/robots/i`), or an answer over the response limit.", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "An invalid request (`invalid_document`), each error with its pointer: `duplicate_id` (`/robots/i/id`), `too_close` (starts or goals closer than both robots' clearances and tube radii: `/robots/i/start`, `/robots/i/goal`), `tube_required` (`/parameters/certificate`), a start or goal outside the free space (`/robots/i/start`, `/robots/i/goal`), `uncertified_route` (`/robots/i`), or `not_separable` (`/robots/i`: the pair, the time and the place where no start delay or hold keeps them apart).", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn fleet_plan(
    State(st): State<AppState>,
    Arrival(arrival): Arrival,
    Document(doc): Document<FleetPlanRequestDoc>,
) -> Result<Response, ApiError> {
    let deadline = deadline(&st, arrival);
    let limits = st.settings.limits;
    let cost = match (&doc.map, &doc.cells) {
        (Some(map), _) => Cost::Estimated(map.validation_cost()),
        (None, Some(cells)) => Cost::Estimated(cells_cost(cells)),
        (None, None) => Cost::Estimated(0),
    };
    let input = st
        .service
        .compute(cost, deadline, move |_| {
            validate_fleet_request(&doc, &limits)
        })
        .await??;
    let (problem, notes) = (input.problem, input.notes);
    let settings = FleetSettings {
        plan: plan_settings(&st),
        ..FleetSettings::default()
    };
    let cells = st.service.worker_cells();
    let span = tracing::Span::current();
    let (problem, fleet) = st
        .service
        .compute(Cost::Unestimated, deadline, move |cancel| {
            let _in_request = span.enter();
            let fleet = plan_fleet(&problem, &settings, &cells, cancel)?;
            Ok::<_, ApiError>((problem, fleet))
        })
        .await??;
    let body = to_json_within(
        &st,
        &FleetPlanReport::new(&problem, &fleet).with_map(notes),
        "/robots",
        "plan fewer robots, or over a smaller map",
    )?;
    for m in fleet.members {
        st.service.store(m.plan.scenario, m.plan.solution);
    }
    Ok(json_bytes(body))
}
