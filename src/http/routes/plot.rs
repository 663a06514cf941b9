//! Pictures: `GET /v1/scenarios/{id}/plot.svg` (a stored scenario, with random agents if asked)
//! and `POST /v1/plot` (any document `splinetrack plot` draws: a fleet, a plan, a decomposition,
//! a rollout — unicycles included — or a scenario).

use axum::extract::rejection::PathRejection;
use axum::extract::{Path, State};
use axum::http::{header, HeaderValue};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::Router;
use serde::Deserialize;
use utoipa::IntoParams;

use super::fleet::validated_fleet;
use super::planning::{plan_settings, validated_map, validated_plan};
use super::rollouts::check_report_size;
use super::scenarios::path_id;
use super::{deadline, stored, validate};
use crate::http::error::{ApiError, Problem};
use crate::http::extract::{parse, Arrival, JsonBody, Params};
use crate::http::responses::{DocumentProblems, Internal, Unavailable, UnknownScenario};
use crate::http::state::AppState;
use crate::service::Cost;
use splinetrack_core::error::{ErrorCode, Invalid};
use splinetrack_core::fleet::{plan_fleet, FleetSettings};
use splinetrack_core::geometry::decompose;
use splinetrack_core::planning::{plan_with, PlanSpace};
use splinetrack_core::render::{self, check_drawable, plot as render};
use splinetrack_core::rollout::simulate_on;
use splinetrack_documents::{
    validate_rollout, NoiseDoc, PlotKind, PlotRequestDoc, RandomAgentsDoc, RolloutDoc,
    RolloutRequestDoc, ScenarioDoc,
};

pub fn router() -> Router<AppState> {
    Router::new()
        .route("/v1/scenarios/{id}/plot.svg", get(plot))
        .route("/v1/plot", post(plot_document))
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
    query: Result<Params<PlotQuery>, ApiError>,
) -> Result<Response, ApiError> {
    let deadline = deadline(&st, arrival);
    let id = path_id(id)?;
    let Params(q) = query?;
    let s = stored(&st, &id, deadline).await?;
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
        check_report_size(&st, &s.scenario, &spec, "").map_err(|e| match e {
            ApiError::TooLarge(inv) => ApiError::TooLarge(query_pointers(inv)),
            e => e,
        })?;
        let controllers = s.solution.controllers().map_err(ApiError::NotCertified)?;
        Some((controllers, spec))
    } else {
        None
    };
    let job = s.clone();
    // heavy: the drawing (cells, paths) is not estimated, only a rollout would be
    let svg = st
        .service
        .compute(Cost::Unestimated, deadline, move |cancel| {
            let outcome = rollout
                .map(|(controllers, spec)| {
                    simulate_on(&job.scenario, &controllers, &spec, 1, cancel)
                })
                .transpose()?;
            render(&job.scenario, Some(&job.solution), outcome.as_ref()).map_err(ApiError::from)
        })
        .await??;
    svg_response(&st, svg)
}

/// The picture, or a 413 when it is over the response limit (its size is known once drawn).
fn svg_response(st: &AppState, svg: String) -> Result<Response, ApiError> {
    let limit = st.settings.max_response;
    if svg.len() > limit {
        return Err(Invalid::one(
            ErrorCode::TooLarge,
            "",
            format!(
                "the picture takes {} bytes, over the server's response limit of {limit} bytes: \
                 draw fewer agents, or a smaller map or scenario",
                svg.len()
            ),
        )
        .into());
    }
    let mut resp = svg.into_response();
    resp.headers_mut().insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("image/svg+xml"),
    );
    Ok(resp)
}

/// Draw a document as `splinetrack plot` does: a fleet request (every robot's route and tube in
/// its own colour over the map, its start delay and holds marked, the fleet's separation in the
/// subtitle), a plan request (the planned route over its map), a decomposition request (the map
/// and its cells), a rollout request (the scenario and its simulated agents, unicycles included)
/// or a scenario (its cells, reference and tube).
#[utoipa::path(
    post,
    path = "/v1/plot",
    tag = "planning",
    request_body(content = PlotRequestDoc, content_type = "application/json",
        description = "One of five documents, told apart by their keys in this order: `robots` (a fleet request, as `POST /v1/fleet/plan` takes it), `start` and `goal` (a plan request), `map` (a decomposition request), `scenario` (a rollout request), else a scenario. Pointers in errors are those of the document's own endpoint."),
    responses(
        (status = 200, description = "The picture.", content_type = "image/svg+xml", body = String),
        DocumentProblems,
        (status = 413, description = "Body over the configured limit (`payload_too_large`), or a size in the document over the service's limits (`too_large`: cells, walls, degree, dimension, agents, steps, path samples, map vertices, a fleet's robots over `limits.max_fleet_robots` at `/robots`, a fleet schedule that needs more search than its budget at `/robots/i`…), each in `errors` with its pointer; or a picture over the response limit (`too_large`).", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "An invalid document (`invalid_document`, with pointers), no plan (`start_outside`, `goal_outside`, `no_route`), a fleet refused as `POST /v1/fleet/plan` refuses it (`duplicate_id`, `too_close`, `tube_required`, `uncertified_route`, `not_separable`, each with its pointer), cells not certified while agents are asked (`not_certified`), or a scenario that cannot be drawn (`unsupported`).", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn plot_document(
    State(st): State<AppState>,
    Arrival(arrival): Arrival,
    JsonBody(bytes): JsonBody,
) -> Result<Response, ApiError> {
    let deadline = deadline(&st, arrival);
    let kind = PlotKind::of(&parse::<serde_json::Value>(&bytes)?);
    let limits = st.settings.limits;
    // a document with a map drops its body before it waits for the room to read a grid: the
    // body's own reservation must not stand in its way
    let svg = match kind {
        PlotKind::Fleet => {
            // validated and planned as `POST /v1/fleet/plan` does, so that a bad fleet is refused
            // with the same codes and pointers
            let doc = parse(&bytes)?;
            drop(bytes);
            let problem = validated_fleet(&st, doc, deadline).await?.problem;
            let settings = FleetSettings {
                plan: plan_settings(&st),
                ..FleetSettings::default()
            };
            let cells = st.service.worker_cells();
            st.service
                .compute(Cost::Unestimated, deadline, move |cancel| {
                    let fleet = plan_fleet(&problem, &settings, &cells, cancel)?;
                    render::plot_fleet(&problem, &fleet).map_err(ApiError::from)
                })
                .await??
        }
        PlotKind::Plan => {
            let settings = plan_settings(&st);
            let doc = parse(&bytes)?;
            drop(bytes);
            let problem = validated_plan(&st, doc, deadline).await?.problem;
            let cells = st.service.worker_cells();
            st.service
                .compute(Cost::Unestimated, deadline, move |cancel| {
                    let plan = plan_with(&problem, &settings, &cells, cancel)?;
                    let map = match &problem.space {
                        PlanSpace::Map(space) => Some(space),
                        PlanSpace::Cells(_) => None,
                    };
                    render::plot_plan(map, &plan, None).map_err(ApiError::from)
                })
                .await??
        }
        PlotKind::Decomposition => {
            let settings = st.settings.decompose;
            let doc = parse(&bytes)?;
            drop(bytes);
            let space = validated_map(&st, doc, deadline).await?.space;
            st.service
                .compute(Cost::Unestimated, deadline, move |cancel| {
                    let d = decompose(&space, &settings, cancel)?;
                    render::plot_decomposition(&space, &d).map_err(ApiError::from)
                })
                .await??
        }
        PlotKind::Rollout => {
            let RolloutRequestDoc { scenario, rollout } = parse(&bytes)?;
            let scenario = validate(&st, scenario, "/scenario", deadline).await?;
            check_drawable(&scenario)?;
            let spec = validate_rollout(&rollout, &scenario, &limits, "/rollout")?;
            check_report_size(&st, &scenario, &spec, "/rollout")?;
            let s = st.service.solve(scenario, deadline).await?.stored;
            let controllers = s.solution.controllers().map_err(ApiError::NotCertified)?;
            // heavy: the drawing (cells, paths) is not estimated, only the rollout is
            st.service
                .compute(Cost::Unestimated, deadline, move |cancel| {
                    let outcome = simulate_on(&s.scenario, &controllers, &spec, 1, cancel)?;
                    render(&s.scenario, Some(&s.solution), Some(&outcome)).map_err(ApiError::from)
                })
                .await??
        }
        PlotKind::Scenario => {
            let doc: ScenarioDoc = parse(&bytes)?;
            let scenario = validate(&st, doc, "", deadline).await?;
            check_drawable(&scenario)?;
            let s = st.service.solve(scenario, deadline).await?.stored;
            st.service
                .compute(Cost::Unestimated, deadline, move |_| {
                    render(&s.scenario, Some(&s.solution), None).map_err(ApiError::from)
                })
                .await??
        }
    };
    svg_response(&st, svg)
}

/// Re-points rollout-document errors at the query parameters they came from.
fn query_pointers(inv: Invalid) -> Invalid {
    inv.map_pointers(|p| match p {
        "/random_agents/count" | "/random_agents" | "/agents" | "/sample_every" => "/agents".into(),
        p if p.starts_with("/noise") => "/noise".into(),
        p => p.to_string(),
    })
}
