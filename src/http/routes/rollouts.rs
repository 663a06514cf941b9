//! Rollouts: agents simulated under a stored scenario's controllers, or statelessly in one request.

use std::sync::Arc;

use axum::extract::rejection::PathRejection;
use axum::extract::{Path, State};
use axum::response::Response;
use axum::routing::post;
use axum::Router;

use super::scenarios::path_id;
use super::{deadline, json, stored, validate};
use crate::http::error::{ApiError, Problem};
use crate::http::examples::examples;
use crate::http::extract::{Arrival, Document};
use crate::http::responses::DocumentProblems;
use crate::http::state::AppState;
use crate::service::{Cost, Deadline};
use splinetrack_core::error::{ptr, ErrorCode, Invalid};
use splinetrack_core::rollout::{simulate_on, RolloutSpec};
use splinetrack_core::scenario::Scenario;
use splinetrack_core::synthesis::ScenarioSolution;
use splinetrack_documents::{validate_rollout, RolloutDoc, RolloutReport, RolloutRequestDoc};

pub fn router() -> Router<AppState> {
    Router::new()
        .route("/v1/scenarios/{id}/rollouts", post(by_id))
        .route("/v1/rollouts", post(stateless))
}

/// Simulates on a worker; 422 `not_certified` when a cell has no controller, 413 `too_large`
/// when the report could exceed the server's response limit.
pub(crate) async fn run_rollout(
    st: &AppState,
    scenario: Arc<Scenario>,
    solution: &ScenarioSolution,
    spec: RolloutSpec,
    deadline: Deadline,
    base: &str,
) -> Result<RolloutReport, ApiError> {
    check_report_size(st, &scenario, &spec, base)?;
    let controllers = solution.controllers().map_err(ApiError::NotCertified)?;
    let cost = Cost::rollout(spec.agent_steps(scenario.params().max_gain));
    st.service
        .compute(cost, deadline, move |cancel| {
            simulate_on(&scenario, &controllers, &spec, 1, cancel).map(RolloutReport::from)
        })
        .await?
        .map_err(ApiError::from)
}

/// Refuses a rollout whose report could exceed the response limit, before it runs.
pub(crate) fn check_report_size(
    st: &AppState,
    scenario: &Scenario,
    spec: &RolloutSpec,
    base: &str,
) -> Result<(), ApiError> {
    let bound = RolloutReport::size_bound(spec, scenario.dim(), scenario.segments().len());
    let limit = st.settings.max_response;
    if bound <= limit as u64 {
        return Ok(());
    }
    Err(Invalid::one(
        ErrorCode::TooLarge,
        ptr(base, "sample_every"),
        format!(
            "the answer could take up to {bound} bytes, over the server's response limit of \
             {limit} bytes: sample the paths less often (sample_every), or simulate fewer \
             agents or a shorter horizon"
        ),
    )
    .into())
}

/// Simulate agents under the certified controllers of a stored scenario.
#[utoipa::path(
    post,
    path = "/v1/scenarios/{id}/rollouts",
    tag = "rollouts",
    params(("id" = String, Path, description = "The scenario's id, as returned by POST /v1/scenarios")),
    request_body(content = RolloutDoc, content_type = "application/json", description = "The rollout document (docs/method.md §6).",
        examples(("worked-example-1-rollout" = (
            summary = "The rollout of examples/worked-example-1-rollout.json, over examples/worked-example-1.json",
            description = "Its three listed agents (without the file's 20 random ones), their paths sampled every 500 steps (5 s) to keep the answer short.",
            value = json!(examples().rollout_by_id.request)
        )))),
    responses(
        (status = 200, description = "Every agent's path and what the certificate promised.", body = RolloutReport,
            examples(("worked-example-1-rollout" = (
                summary = "The answer to the request example",
                description = "Computed by the core from the request example when this document was built; numbers are rounded to 6 decimals, so that the document is the same on every machine.",
                value = json!(examples().rollout_by_id.answer)
            )))),
        DocumentProblems,
        // after DocumentProblems, replacing its 400: this path also has an id to get wrong
        (status = 400, description = "Malformed JSON (`malformed_json`), JSON not of the rollout document's shape (`schema_mismatch`), a body that could not be read (`bad_request`), or a malformed path (`invalid_path`). The first two give the JSON pointer of the failing value in `errors`.", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "Unknown or evicted scenario (`unknown_scenario`): POST it to /v1/scenarios again, or send scenario and rollout together to /v1/rollouts.", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid rollout (`invalid_document`), or cells not certified (`not_certified`, naming them in `cells`).", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn by_id(
    State(st): State<AppState>,
    Arrival(arrival): Arrival,
    id: Result<Path<String>, PathRejection>,
    Document(doc): Document<RolloutDoc>,
) -> Result<Response, ApiError> {
    let deadline = deadline(&st, arrival);
    let id = path_id(id)?;
    let s = stored(&st, &id, deadline).await?;
    let spec = validate_rollout(&doc, &s.scenario, &st.settings.limits, "")?;
    let report = run_rollout(&st, s.scenario.clone(), &s.solution, spec, deadline, "").await?;
    Ok(json(&report))
}

/// Solve a scenario (from the cache when possible) and simulate agents, in one stateless request.
#[utoipa::path(
    post,
    path = "/v1/rollouts",
    tag = "rollouts",
    request_body(content = RolloutRequestDoc, content_type = "application/json",
        description = "`{\"scenario\": …, \"rollout\": …}`; pointers in errors start with `/scenario` or `/rollout`.",
        examples(("two-cells-rollout" = (
            summary = "examples/two-cells-rollout.json",
            description = "Two overlapping cells, a vertex cell and a half-space cell; its four listed agents (without the file's 10 random ones), their paths sampled every 500 steps (5 s) to keep the answer short.",
            value = json!(examples().rollouts.request)
        )), ("tube-two-cells-robot-rollout" = (
            summary = "examples/tube-two-cells-robot-rollout.json",
            description = "A tube certificate run as a robot runs it: commands every 50 ms (`control_period`) from states measured 20 ms before (`latency`), the reference clock paused from 2 s to 3 s (`rate_schedule`), the governor slowing it near the tube's edge (`governor`), uniform noise, and the second agent pushed 0.35 m sideways at 6 s, out of its 0.3 m tube.",
            value = json!(examples().rollouts_on_a_robot.request)
        )))),
    responses(
        (status = 200, description = "Every agent's path and what the certificate promised.", body = RolloutReport,
            examples(("two-cells-rollout" = (
                summary = "The answer to the request example",
                description = "Computed by the core from the request example when this document was built; numbers are rounded to 6 decimals, so that the document is the same on every machine.",
                value = json!(examples().rollouts.answer)
            )), ("tube-two-cells-robot-rollout" = (
                summary = "The answer to examples/tube-two-cells-robot-rollout.json",
                description = "Computed by the core from the request example when this document was built; numbers are rounded to 6 decimals.",
                value = json!(examples().rollouts_on_a_robot.answer)
            )))),
        DocumentProblems,
        (status = 422, description = "Invalid scenario or rollout (`invalid_document`, pointers under `/scenario` or `/rollout`), or cells not certified (`not_certified`, naming them in `cells`).", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn stateless(
    State(st): State<AppState>,
    Arrival(arrival): Arrival,
    Document(doc): Document<RolloutRequestDoc>,
) -> Result<Response, ApiError> {
    let deadline = deadline(&st, arrival);
    let RolloutRequestDoc { scenario, rollout } = doc;
    let scenario = validate(&st, scenario, "/scenario", deadline).await?;
    let spec = validate_rollout(&rollout, &scenario, &st.settings.limits, "/rollout")?;
    check_report_size(&st, &scenario, &spec, "/rollout")?;
    let solved = st
        .service
        .solve(scenario, deadline)
        .await
        .map_err(ApiError::from)?;
    let s = solved.stored;
    let report = run_rollout(
        &st,
        s.scenario.clone(),
        &s.solution,
        spec,
        deadline,
        "/rollout",
    )
    .await?;
    Ok(json(&report))
}
