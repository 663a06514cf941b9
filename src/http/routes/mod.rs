//! One router per resource, merged by [`super::router`]; helpers the handlers share.

pub mod controller;
pub mod fleet;
pub mod ops;
pub mod planning;
pub mod plot;
pub mod rollouts;
pub mod scenarios;
pub mod trajectory;
pub mod viewer;

use std::time::Instant;

use axum::http::{header, HeaderValue};
use axum::response::{IntoResponse, Response};
use serde::Serialize;

use super::budget::{Reservation, BUDGET_WAIT};
use super::error::ApiError;
use super::state::AppState;
use crate::service::{cells_cost, validation_cost, Cost, Deadline, Lookup, Stored};
use splinetrack_core::cancel::{Cancel, Cancelled};
use splinetrack_core::error::{ErrorCode, Invalid};
use splinetrack_core::scenario::Scenario;
use splinetrack_documents::{
    validate_scenario, CellDoc, DecomposeRequestDoc, FleetPlanRequestDoc, MapDoc, PlanRequestDoc,
    ScenarioDoc,
};

/// Room in the memory budget (the one request bodies are received in) for reading `map`: a
/// grid's decoded image and cells, estimated from its document
/// ([`MapDoc::reading_memory`]), held until the reservation is dropped: the caller moves it
/// into the job that reads the map, so that it is held while the job holds the memory, queued
/// or running, whatever becomes of the request. It waits for the room as a body does (up to
/// 1 s, within the deadline), then answers 503 `overloaded`; a map that could never fit is a
/// 413.
async fn room_to_read(
    st: &AppState,
    map: &MapDoc,
    deadline: Deadline,
) -> Result<Reservation, ApiError> {
    let bytes = map.reading_memory(st.settings.limits.max_grid_cells);
    let budget = &st.budget;
    if bytes < READ_MEMORY_FREE {
        return Ok(budget.none());
    }
    let total = budget.total() as u64;
    if bytes > total {
        let at = match map {
            MapDoc::Mapf(_) => "/map/mapf/text",
            _ => "/map/occupancy_grid/image",
        };
        return Err(Invalid::one(
            ErrorCode::TooLarge,
            at,
            format!(
                "reading this grid takes about {bytes} bytes of memory, more than the server's \
                 budget of {total} bytes for request bodies and grids: send a smaller grid"
            ),
        )
        .into());
    }
    // a grid waits as long as a body would (its parsed document waits with it, outside the
    // budget), and never past its deadline
    let wait = deadline
        .at
        .saturating_duration_since(Instant::now())
        .min(BUDGET_WAIT);
    let bytes = usize::try_from(bytes).unwrap_or(usize::MAX);
    budget
        .wait_for(bytes, wait)
        .await
        .ok_or_else(|| ApiError::Overloaded {
            retry_after: std::time::Duration::from_secs(1),
            detail: format!(
                "the grids being read and the bodies being received use the server's memory \
                 budget ({total} bytes)"
            ),
        })
}

/// A request over a free space given as a map or as cells.
pub(crate) trait SpaceDoc {
    fn space(&self) -> (Option<&MapDoc>, Option<&[CellDoc]>);
}

impl SpaceDoc for DecomposeRequestDoc {
    fn space(&self) -> (Option<&MapDoc>, Option<&[CellDoc]>) {
        (Some(&self.map), None)
    }
}

impl SpaceDoc for PlanRequestDoc {
    fn space(&self) -> (Option<&MapDoc>, Option<&[CellDoc]>) {
        (self.map.as_ref(), self.cells.as_deref())
    }
}

impl SpaceDoc for FleetPlanRequestDoc {
    fn space(&self) -> (Option<&MapDoc>, Option<&[CellDoc]>) {
        (self.map.as_ref(), self.cells.as_deref())
    }
}

/// A request whose free space is a map or cells, validated before anything is queued: inline
/// when small, else on the pool at the cost of its map (its vertices, or a grid's cells) or its
/// cells, with room in the memory budget for reading a grid held by the validation job
/// ([`room_to_read`]). A bad request is refused at once, whatever the workers are doing.
pub(crate) async fn validate_space_on_pool<D: SpaceDoc + Send + 'static, T: Send + 'static>(
    st: &AppState,
    doc: D,
    deadline: Deadline,
    validate: impl FnOnce(&D, &Cancel) -> Result<Result<T, Invalid>, Cancelled> + Send + 'static,
) -> Result<T, ApiError> {
    let (map, cells) = doc.space();
    let cost = match (map, cells) {
        (Some(map), _) => Cost::Estimated(map.validation_cost()),
        (None, Some(cells)) => Cost::Estimated(cells_cost(cells)),
        (None, None) => Cost::Estimated(0),
    };
    let room = match map {
        Some(map) => Some(room_to_read(st, map, deadline).await?),
        None => None,
    };
    validate_on_pool(st, cost, deadline, move |cancel| {
        let _room = room; // held while the job holds the grid, queued or running
        validate(&doc, cancel)
    })
    .await
}

/// Reading a map that takes less memory than this reserves none (a small grid, rings).
const READ_MEMORY_FREE: u64 = 1 << 20;

/// The deadline past which the request gets 503 `deadline_exceeded`.
fn deadline(st: &AppState, arrival: Instant) -> Deadline {
    Deadline::after(arrival, st.settings.deadline)
}

/// A JSON response from bytes already serialized.
fn json_bytes(body: impl Into<axum::body::Body>) -> Response {
    let mut r = Response::new(body.into());
    r.headers_mut().insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("application/json"),
    );
    r
}

/// The shared serialized report of a stored scenario, every cell cached (no copy).
fn cached_json(stored: &Stored) -> Response {
    json_bytes(axum::body::Bytes::from_owner(stored.cached_body()))
}

/// A JSON response; a value that does not serialize is an internal error (logged).
fn json<T: Serialize>(value: &T) -> Response {
    match to_json(value) {
        Ok(body) => json_bytes(body),
        Err(e) => e.into_response(),
    }
}

/// The JSON of an answer whose size is known only once it is written (a decomposition, a plan):
/// over the response limit, a 413 `too_large` at `pointer` says what to make smaller.
fn to_json_within<T: Serialize>(
    st: &AppState,
    value: &T,
    pointer: &str,
    what: &str,
) -> Result<Vec<u8>, ApiError> {
    let body = to_json(value)?;
    let limit = st.settings.max_response;
    if body.len() > limit {
        return Err(Invalid::one(
            ErrorCode::TooLarge,
            pointer,
            format!(
                "the answer takes {} bytes, over the server's response limit of {limit} bytes: \
                 {what}",
                body.len()
            ),
        )
        .into());
    }
    Ok(body)
}

/// The JSON of a response body; a value that does not serialize is an internal error (logged).
fn to_json<T: Serialize>(value: &T) -> Result<Vec<u8>, ApiError> {
    serde_json::to_vec(value).map_err(|e| {
        tracing::error!(error = %e, "a response did not serialize");
        ApiError::Internal
    })
}

/// Validates a scenario document, inline when cheap, else on a worker (large half-space cells).
async fn validate(
    st: &AppState,
    doc: ScenarioDoc,
    base: &'static str,
    deadline: Deadline,
) -> Result<Scenario, ApiError> {
    let limits = st.settings.scenario_limits;
    let cost = validation_cost(&doc);
    st.service
        .compute(Cost::Estimated(cost), deadline, move |_| {
            validate_scenario(&doc, &limits, base)
        })
        .await
        .map_err(ApiError::from)?
        .map_err(ApiError::from)
}

/// The scenario stored under `id`, here or by another replica (the shared store), or 404
/// `unknown_scenario` (saying so when the shared store could not be asked).
async fn stored(
    st: &AppState,
    id: &str,
    deadline: Deadline,
) -> Result<std::sync::Arc<Stored>, ApiError> {
    match st.service.lookup(id, deadline).await? {
        Lookup::Found(s) => Ok(s),
        Lookup::Unknown => Err(ApiError::UnknownScenario {
            id: id.to_string(),
            store_unavailable: false,
        }),
        Lookup::StoreUnavailable => Err(ApiError::UnknownScenario {
            id: id.to_string(),
            store_unavailable: true,
        }),
    }
}

/// Validates a document on the worker pool, where a map's validation (a grid traced, a polygon
/// set decomposed) does its real work. `validate` is one of the documents crate's `…_within`
/// validators, which stop when cancelled. Its three ways to end badly become one [`ApiError`]:
/// the service's (queue full, deadline, a panic), the validator's cancellation at the deadline,
/// and the document's own errors.
pub(crate) async fn validate_on_pool<T: Send + 'static>(
    st: &AppState,
    cost: Cost,
    deadline: Deadline,
    validate: impl FnOnce(&Cancel) -> Result<Result<T, Invalid>, Cancelled> + Send + 'static,
) -> Result<T, ApiError> {
    let finished = st.service.compute(cost, deadline, validate).await?;
    let checked = finished?;
    Ok(checked?)
}
