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
use super::{deadline, json_bytes, to_json_within, validate_space_on_pool};
use crate::http::error::{ApiError, Problem};
use crate::http::examples::examples;
use crate::http::extract::{Arrival, Document};
use crate::http::responses::DocumentProblems;
use crate::http::state::AppState;
use crate::service::{validation_cost, Cost, Deadline};
use splinetrack_core::error::{ErrorCode, Invalid};
use splinetrack_core::fleet::{plan_fleet, FleetSettings};
use splinetrack_documents::{
    validate_fleet_request_within, validate_fleet_rollout, FleetInput, FleetPlanReport,
    FleetPlanRequestDoc, FleetRolloutReport, FleetRolloutRequestDoc,
};

pub fn router() -> Router<AppState> {
    Router::new()
        .route("/v1/fleet/plan", post(fleet_plan))
        .route("/v1/fleet/rollouts", post(fleet_rollouts))
}

/// Plan a fleet: a certified route per robot, and when each runs it.
///
/// Robots are planned by `priority` (highest first), then in request order, each alone with the
/// planner of `/v1/plan` and a tube certificate, then scheduled against those before it by the
/// smallest start delay and holds at its switching points such that the distance of their
/// references never falls below the sum of both robots' clearances and tube radii, tested exactly
/// on the polynomials (never by sampling alone). Where waiting cannot help — a robot before it
/// parked at its goal on its route — it is planned again around that robot (listed in its
/// `avoids`). A fleet that cannot be separated is refused, never answered with a negative margin.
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
        (status = 422, description = "An invalid request (`invalid_document`), each error with its pointer: `duplicate_id` (`/robots/i/id`), `too_close` (starts or goals closer than both robots' clearances and tube radii: `/robots/i/start`, `/robots/i/goal`), `tube_required` (`/parameters/certificate`), `start_outside` / `goal_outside` (`/robots/i/start`, `/robots/i/goal`: off the map, inside an obstacle, on a grid in an unknown cell or another free region than the largest, or nearer a wall than `clearance + tube_radius`; every robot checked before any planning), `out_of_range` (`/robots/i/id`: a character outside the id's set), `uncertified_route` (`/robots/i`), or `not_separable` (`/robots/i`: the pair, the time and the place where no start delay or hold keeps them apart).", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn fleet_plan(
    State(st): State<AppState>,
    Arrival(arrival): Arrival,
    Document(doc): Document<FleetPlanRequestDoc>,
) -> Result<Response, ApiError> {
    let deadline = deadline(&st, arrival);
    let input = validated_fleet(&st, doc, deadline).await?;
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

/// A fleet request validated before anything is queued (inline when small), with room in the
/// memory budget while its map is read: every robot is checked before any planning.
pub(crate) async fn validated_fleet(
    st: &AppState,
    doc: FleetPlanRequestDoc,
    deadline: Deadline,
) -> Result<FleetInput, ApiError> {
    let limits = st.settings.limits;
    validate_space_on_pool(st, doc, deadline, move |doc, cancel| {
        validate_fleet_request_within(doc, &limits, cancel)
    })
    .await
}

/// Simulate a planned fleet: every robot together on the shared clock, with its schedule.
///
/// Each robot's `plan.scenario` is solved again (from the cell cache when possible) and must be
/// certified on every cell; the robots run their controllers with their reference clocks paused
/// before their start delays and during their holds, under the same noise model, and the distance
/// of every pair is measured at every integration step.
#[utoipa::path(
    post,
    path = "/v1/fleet/rollouts",
    tag = "rollouts",
    request_body(content = FleetRolloutRequestDoc, content_type = "application/json",
        description = "`{\"fleet\": <the answer of /v1/fleet/plan>, \"rollout\": {model, noise, dt, horizon, start, seed, sample_every}}`; pointers in errors start with `/fleet` or `/rollout`.",
        examples(("fleet-crossing-rollout" = (
            summary = "The answer to examples/fleet-crossing.json, simulated",
            description = "Uniform noise at the fleet's disturbance bound, starts anywhere in each robot's tube; paths sampled every 200 steps (2 s) to keep the answer short.",
            value = json!(examples().fleet_rollout.request)
        )))),
    responses(
        (status = 200, description = "Every robot's rollout (as a `/v1/rollouts` agent, with its id), every pair's smallest distance less both footprints, and a summary.",
            body = FleetRolloutReport,
            examples(("fleet-crossing-rollout" = (
                summary = "The answer to the request example",
                description = "Computed by the core from the request example when this document was built; numbers are rounded to 6 decimals, so that the document is the same on every machine.",
                value = json!(examples().fleet_rollout.answer)
            )))),
        DocumentProblems,
        (status = 413, description = "More robots than the limits of fleets and of rollouts' agents (`too_large` at `/fleet/robots`), a robot's scenario over the scenario limits (`too_large` under `/fleet/robots/i/plan/scenario`), more robots × steps (× unicycle substeps) than the rollout limits or than the positions a fleet rollout keeps (`too_large` at `/rollout/horizon`), or an answer that could exceed the response limit (`too_large` at `/rollout/sample_every`).", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "An invalid request (`invalid_document`), each error with its pointer: a robot's scenario (`/fleet/robots/i/plan/scenario/…`: invalid, not 2-D, or other dynamics than the first robot's) or schedule (`/fleet/robots/i/schedule/…`: negative delays, holds out of order, at the last segment or not when the reference reaches the end of their segment), `duplicate_id`, `tube_required` for tube starts, a horizon before the last schedule ends; or `uncertified_route` (`/fleet/robots/i`) when a robot's scenario is not certified on every cell.", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn fleet_rollouts(
    State(st): State<AppState>,
    Arrival(arrival): Arrival,
    Document(doc): Document<FleetRolloutRequestDoc>,
) -> Result<Response, ApiError> {
    let deadline = deadline(&st, arrival);
    // every robot's scenario is validated, and solved, as POST /v1/scenarios takes one
    let limits = st.settings.scenario_limits;
    let cost: u64 = (doc.fleet.robots.iter())
        .map(|r| validation_cost(&r.plan.scenario))
        .fold(0, u64::saturating_add);
    let input = st
        .service
        .compute(Cost::Estimated(cost), deadline, move |_| {
            validate_fleet_rollout(&doc, &limits)
        })
        .await??;
    let bound = FleetRolloutReport::size_bound(&input);
    let limit = st.settings.max_response;
    if bound > limit as u64 {
        return Err(Invalid::one(
            ErrorCode::TooLarge,
            "/rollout/sample_every",
            format!(
                "the answer could take up to {bound} bytes, over the server's response limit of \
                 {limit} bytes: sample the paths less often (sample_every), or simulate fewer \
                 robots or a shorter horizon"
            ),
        )
        .into());
    }
    let mut solved = Vec::with_capacity(input.robots.len());
    for robot in &input.robots {
        solved.push(
            st.service
                .solve(robot.scenario.clone(), deadline)
                .await?
                .stored,
        );
    }
    let controllers = input.controllers(&solved.iter().map(|s| &s.solution).collect::<Vec<_>>())?;
    let span = tracing::Span::current();
    let cost = Cost::rollout(input.agent_steps());
    let report = st
        .service
        .compute(cost, deadline, move |cancel| {
            let _in_request = span.enter();
            input.simulate(&controllers, cancel)
        })
        .await??;
    let body = to_json_within(
        &st,
        &report,
        "/rollout/sample_every",
        "sample the paths less often",
    )?;
    Ok(json_bytes(body))
}
