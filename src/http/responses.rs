//! The problem responses that OpenAPI operations share, declared once.
//!
//! Each type here only declares responses for `#[utoipa::path(responses(...))]`; the handlers
//! answer these statuses through [`ApiError`](super::error::ApiError). A status whose meaning
//! differs between endpoints (each endpoint's 422, the 404 of rollouts by id) stays in that
//! endpoint's own annotation. An entry listed after a group replaces the group's response for the
//! same status (utoipa inserts responses in order into one map).
//!
//! - [`DocumentProblems`]: every endpoint that reads a JSON document (400, 408, 413, 415, 500,
//!   503);
//! - [`UnknownScenario`] (404), [`Internal`] (500) and [`Unavailable`] (503) for the others.

use std::collections::BTreeMap;

use utoipa::openapi::response::Response;
use utoipa::openapi::RefOr;
use utoipa::IntoResponses;

use super::error::Problem;

/// The problems of reading a JSON request body: 400, 408, 413 and 415.
#[derive(IntoResponses)]
pub enum BodyProblems {
    /// 400 `malformed_json`, `schema_mismatch`, `bad_request`.
    #[response(
        status = 400,
        content_type = "application/problem+json",
        description = "Malformed JSON (`malformed_json`: bad syntax or encoding, or a number out \
of range such as `1e999`), JSON not of the document's shape (`schema_mismatch`: a wrong type, a \
missing or unknown field), or a body that could not be read (`bad_request`). The first two \
give the JSON pointer of the failing value in `errors`."
    )]
    BadRequest(Problem),
    /// 408 `request_timeout`.
    #[response(
        status = 408,
        content_type = "application/problem+json",
        description = "The body did not arrive within the body timeout (`request_timeout`); the \
connection is closed."
    )]
    RequestTimeout(Problem),
    /// 413 `payload_too_large`, `too_large`.
    #[response(
        status = 413,
        content_type = "application/problem+json",
        description = "Body over the configured limit (`payload_too_large`), or a size in the \
document over the service's limits (`too_large`: cells, walls, degree, dimension, agents, steps, \
path samples, map vertices…), each in `errors` with its pointer."
    )]
    PayloadTooLarge(Problem),
    /// 415 `unsupported_media_type`.
    #[response(
        status = 415,
        content_type = "application/problem+json",
        description = "Not sent as JSON (`unsupported_media_type`): the content type must be \
`application/json` or `application/…+json`."
    )]
    UnsupportedMediaType(Problem),
}

/// 500 `internal`.
#[derive(IntoResponses)]
#[response(
    status = 500,
    content_type = "application/problem+json",
    description = "Internal error (`internal`): no details; the server's log has them under the \
response's `x-request-id`."
)]
pub struct Internal(pub Problem);

/// 503 `overloaded` (with `Retry-After`) or `deadline_exceeded`.
#[derive(IntoResponses)]
#[response(
    status = 503,
    content_type = "application/problem+json",
    description = "Queue full, or the request bodies being received use the whole body budget \
(`overloaded`, with `Retry-After` and `retry_after`), or the request's deadline passed and its \
queued work was dropped (`deadline_exceeded`).",
    headers(("Retry-After" = u64, description = "Seconds to wait (`overloaded`)"))
)]
pub struct Unavailable(pub Problem);

/// 404 `unknown_scenario`.
#[derive(IntoResponses)]
#[response(
    status = 404,
    content_type = "application/problem+json",
    description = "Unknown or evicted scenario (`unknown_scenario`): POST the scenario document \
to /v1/scenarios again. With a shared store that is unavailable, the detail says so: the scenario \
may be stored there, and a retry may find it."
)]
pub struct UnknownScenario(pub Problem);

/// What every endpoint that reads a JSON document can answer besides its own 422 (and 404):
/// [`BodyProblems`], [`Internal`] and [`Unavailable`].
pub struct DocumentProblems;

impl IntoResponses for DocumentProblems {
    fn responses() -> BTreeMap<String, RefOr<Response>> {
        let mut all = BodyProblems::responses();
        all.extend(Internal::responses());
        all.extend(Unavailable::responses());
        all
    }
}
