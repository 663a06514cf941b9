//! The one error type of the HTTP layer and its `application/problem+json` (RFC 9457) bodies.
//!
//! Every answer that is not a success goes through [`ApiError`]: each variant has one status and
//! one stable [`ProblemCode`]. A client's mistake is a 4xx; a 500 says nothing about internals (they
//! are logged, with the request id the client also got in `x-request-id`).

use std::borrow::Cow;
use std::time::Duration;

use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::service::ServiceError;
use splinetrack_core::cancel::Cancelled;
use splinetrack_core::error::{FieldError, Invalid};
use splinetrack_core::geometry::DecomposeError;
use splinetrack_core::planning::PlanError;
use splinetrack_core::render::RenderError;

/// The media type of problem documents.
pub const PROBLEM_JSON: &str = "application/problem+json";

/// Stable machine-readable classes of failure; the string form is part of the API.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ProblemCode {
    /// 400: the body is not JSON (syntax, encoding, or a number out of range such as `1e999`).
    MalformedJson,
    /// 400: the JSON does not have the document's shape (wrong type, missing or unknown field).
    SchemaMismatch,
    /// 400: a query parameter is malformed, unknown or repeated; `errors` points at it.
    InvalidQuery,
    /// 400: a path parameter is malformed.
    InvalidPath,
    /// 400: the request could not be read.
    BadRequest,
    /// 404: no route for this path.
    NotFound,
    /// 404: no scenario is stored under this id (never posted, or evicted): POST it again.
    UnknownScenario,
    /// 405: the path exists but not with this method (see `Allow`).
    MethodNotAllowed,
    /// 408: the request's head or body did not arrive within its timeout; the connection is
    /// closed.
    RequestTimeout,
    /// 413: the body exceeds the configured limit.
    PayloadTooLarge,
    /// 413: a size in the document exceeds a limit (cells, walls, degree, agents...); see `errors`.
    TooLarge,
    /// 414: the request target (path and query) is longer than the configured limit.
    UriTooLong,
    /// 415: the body must be `application/json`.
    UnsupportedMediaType,
    /// 422: the document breaks rules of docs/method.md §1 or §6; every error is in `errors`.
    InvalidDocument,
    /// 422: a rollout needs every cell certified; `cells` names those that are not.
    NotCertified,
    /// 422: the request is valid but cannot be served as asked (e.g. drawing a 3-D scenario).
    Unsupported,
    /// 431: the request head (request line and headers) is larger than the configured limit.
    HeadersTooLarge,
    /// 503: the server is at capacity (the solver queue is full, the request bodies being held
    /// use the whole body budget, or every connection is busy); retry after `Retry-After` seconds.
    Overloaded,
    /// 503: the request's deadline passed; its queued work was dropped.
    DeadlineExceeded,
    /// 503: the server is shutting down.
    Draining,
    /// 500: an internal error; details are in the server's log under the request id.
    Internal,
}

/// One thing wrong with a request, located by a JSON pointer (RFC 6901) into its body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ProblemItem {
    /// An `ErrorCode` for document rules, or the problem's own code.
    #[schema(example = "outside_cell")]
    pub code: String,
    #[schema(example = "/segments/0/control_points/2")]
    pub pointer: String,
    #[schema(example = "control point is 0.040 m outside cell 0 shrunk by the clearance")]
    pub message: String,
}

impl From<&FieldError> for ProblemItem {
    fn from(e: &FieldError) -> Self {
        ProblemItem {
            code: e.code.as_str().to_string(),
            pointer: e.pointer.clone(),
            message: e.message.clone(),
        }
    }
}

// `Deserialize` is for clients and tests (the service only writes problems): the strings the
// service writes are static, those read are owned.
/// A problem document (RFC 9457) with splinetrack's extension members.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
#[schema(example = json!({
    "type": "about:blank", "title": "Unprocessable Entity", "status": 422,
    "detail": "the document has 1 error(s)", "code": "invalid_document",
    "errors": [{"code": "non_positive", "pointer": "/segments/0/duration",
                "message": "duration must be positive, got -1"}]
}))]
pub struct Problem {
    /// Always `about:blank`: `code` tells the class.
    #[serde(rename = "type")]
    pub kind: Cow<'static, str>,
    /// The HTTP status phrase.
    pub title: Cow<'static, str>,
    pub status: u16,
    /// A sentence a person can act on.
    pub detail: String,
    pub code: ProblemCode,
    /// Every error of the document (validation and parse failures).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub errors: Vec<ProblemItem>,
    /// The cells that are not certified (`not_certified`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cells: Option<Vec<usize>>,
    /// Seconds to wait before retrying (`overloaded`), as in the `Retry-After` header.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub retry_after: Option<u64>,
}

/// Everything a handler, extractor or middleware can answer instead of a success.
#[derive(Debug, Clone, PartialEq)]
pub enum ApiError {
    MalformedJson {
        pointer: String,
        message: String,
    },
    SchemaMismatch {
        pointer: String,
        message: String,
    },
    /// The query is not the route's parameters; `pointer` names the parameter, as if the query
    /// were the object of its parameters (`/dt`).
    InvalidQuery {
        pointer: String,
        message: String,
    },
    InvalidPath(String),
    BadRequest(String),
    NotFound,
    /// No scenario under `id` here; `store_unavailable` when the shared store, which may hold it,
    /// could not be asked.
    UnknownScenario {
        id: String,
        store_unavailable: bool,
    },
    MethodNotAllowed,
    /// The head (`"head"`) or the body (`"body"`) did not arrive within `after`.
    RequestTimeout {
        part: &'static str,
        after: Duration,
    },
    PayloadTooLarge {
        limit: usize,
    },
    /// A document with a size over a limit (`Invalid::is_too_large`).
    TooLarge(Invalid),
    UriTooLong {
        limit: usize,
    },
    UnsupportedMediaType,
    HeadersTooLarge {
        limit: usize,
    },
    Invalid(Invalid),
    NotCertified(Vec<usize>),
    Unsupported(String),
    Overloaded {
        retry_after: Duration,
        detail: String,
    },
    DeadlineExceeded(Duration),
    /// A job stopped at its cancellation poll: its deadline passed while it ran.
    Cancelled,
    Draining,
    /// Logged where it is made; the client sees no detail.
    Internal,
}

impl ApiError {
    pub fn status(&self) -> StatusCode {
        match self {
            ApiError::MalformedJson { .. }
            | ApiError::SchemaMismatch { .. }
            | ApiError::InvalidQuery { .. }
            | ApiError::InvalidPath(_)
            | ApiError::BadRequest(_) => StatusCode::BAD_REQUEST,
            ApiError::NotFound | ApiError::UnknownScenario { .. } => StatusCode::NOT_FOUND,
            ApiError::MethodNotAllowed => StatusCode::METHOD_NOT_ALLOWED,
            ApiError::RequestTimeout { .. } => StatusCode::REQUEST_TIMEOUT,
            ApiError::UriTooLong { .. } => StatusCode::URI_TOO_LONG,
            ApiError::HeadersTooLarge { .. } => StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE,
            ApiError::PayloadTooLarge { .. } | ApiError::TooLarge(_) => {
                StatusCode::PAYLOAD_TOO_LARGE
            }
            ApiError::UnsupportedMediaType => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            ApiError::Invalid(_) | ApiError::NotCertified(_) | ApiError::Unsupported(_) => {
                StatusCode::UNPROCESSABLE_ENTITY
            }
            ApiError::Overloaded { .. }
            | ApiError::DeadlineExceeded(_)
            | ApiError::Cancelled
            | ApiError::Draining => StatusCode::SERVICE_UNAVAILABLE,
            ApiError::Internal => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }

    pub fn code(&self) -> ProblemCode {
        match self {
            ApiError::MalformedJson { .. } => ProblemCode::MalformedJson,
            ApiError::SchemaMismatch { .. } => ProblemCode::SchemaMismatch,
            ApiError::InvalidQuery { .. } => ProblemCode::InvalidQuery,
            ApiError::InvalidPath(_) => ProblemCode::InvalidPath,
            ApiError::BadRequest(_) => ProblemCode::BadRequest,
            ApiError::NotFound => ProblemCode::NotFound,
            ApiError::UnknownScenario { .. } => ProblemCode::UnknownScenario,
            ApiError::MethodNotAllowed => ProblemCode::MethodNotAllowed,
            ApiError::RequestTimeout { .. } => ProblemCode::RequestTimeout,
            ApiError::UriTooLong { .. } => ProblemCode::UriTooLong,
            ApiError::HeadersTooLarge { .. } => ProblemCode::HeadersTooLarge,
            ApiError::PayloadTooLarge { .. } => ProblemCode::PayloadTooLarge,
            ApiError::TooLarge(_) => ProblemCode::TooLarge,
            ApiError::UnsupportedMediaType => ProblemCode::UnsupportedMediaType,
            ApiError::Invalid(_) => ProblemCode::InvalidDocument,
            ApiError::NotCertified(_) => ProblemCode::NotCertified,
            ApiError::Unsupported(_) => ProblemCode::Unsupported,
            ApiError::Overloaded { .. } => ProblemCode::Overloaded,
            ApiError::DeadlineExceeded(_) | ApiError::Cancelled => ProblemCode::DeadlineExceeded,
            ApiError::Draining => ProblemCode::Draining,
            ApiError::Internal => ProblemCode::Internal,
        }
    }

    /// The problem document of this error.
    pub fn problem(&self) -> Problem {
        let status = self.status();
        let mut p = Problem {
            kind: Cow::Borrowed("about:blank"),
            title: Cow::Borrowed(status.canonical_reason().unwrap_or("Error")),
            status: status.as_u16(),
            detail: String::new(),
            code: self.code(),
            errors: Vec::new(),
            cells: None,
            retry_after: None,
        };
        let code = |c: ProblemCode| {
            serde_json::to_value(c)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default()
        };
        p.detail = match self {
            ApiError::MalformedJson { pointer, message } => {
                p.errors.push(ProblemItem {
                    code: code(ProblemCode::MalformedJson),
                    pointer: pointer.clone(),
                    message: message.clone(),
                });
                format!("the body is not valid JSON: {message}")
            }
            ApiError::SchemaMismatch { pointer, message } => {
                p.errors.push(ProblemItem {
                    code: code(ProblemCode::SchemaMismatch),
                    pointer: pointer.clone(),
                    message: message.clone(),
                });
                format!("the body does not have the document's shape at `{pointer}`: {message}")
            }
            ApiError::InvalidQuery { pointer, message } => {
                p.errors.push(ProblemItem {
                    code: code(ProblemCode::InvalidQuery),
                    pointer: pointer.clone(),
                    message: message.clone(),
                });
                match pointer.strip_prefix('/') {
                    Some(name) => format!("invalid query parameter `{name}`: {message}"),
                    None => format!("invalid query: {message}"),
                }
            }
            ApiError::InvalidPath(m) => format!("invalid path: {m}"),
            ApiError::BadRequest(m) => m.clone(),
            ApiError::NotFound => "no such route; see /openapi.json or /docs".into(),
            ApiError::UnknownScenario {
                id,
                store_unavailable: false,
            } => format!(
                "no scenario is stored under id `{id}`: it was never posted or has been evicted \
                 from the cache; POST the scenario document to /v1/scenarios again"
            ),
            ApiError::UnknownScenario {
                id,
                store_unavailable: true,
            } => format!(
                "no scenario under id `{id}` is held by this replica, and the store shared with \
                 the other replicas is unavailable, so it may be stored there: retry later, or \
                 POST the scenario document to /v1/scenarios again"
            ),
            ApiError::MethodNotAllowed => {
                "this path does not take this method; the Allow header lists those it takes".into()
            }
            ApiError::RequestTimeout { part, after } => format!(
                "the request's {part} did not arrive within {} ms; the connection is closed",
                after.as_millis()
            ),
            ApiError::UriTooLong { limit } => format!(
                "the request target (path and query) is longer than the limit of {limit} bytes"
            ),
            ApiError::HeadersTooLarge { limit } => format!(
                "the request head (request line and headers) is larger than the limit of \
                 {limit} bytes, or has more than 100 header fields"
            ),
            ApiError::PayloadTooLarge { limit } => {
                format!("the body exceeds the limit of {limit} bytes")
            }
            ApiError::TooLarge(inv) | ApiError::Invalid(inv) => {
                p.errors = inv.errors().iter().map(ProblemItem::from).collect();
                inv.to_string()
            }
            ApiError::UnsupportedMediaType => {
                "the body must be JSON sent with `Content-Type: application/json`".into()
            }
            ApiError::NotCertified(cells) => {
                p.cells = Some(cells.clone());
                format!(
                    "cells {cells:?} are not certified: agents can be simulated, and controllers \
                     exported, only for a route whose every cell is; POST the scenario to \
                     /v1/scenarios for each cell's diagnosis"
                )
            }
            ApiError::Unsupported(m) => m.clone(),
            ApiError::Overloaded {
                retry_after,
                detail,
            } => {
                p.retry_after = Some(retry_after.as_secs().max(1));
                format!("{detail}; retry later")
            }
            ApiError::DeadlineExceeded(d) => format!(
                "the request's deadline of {} ms passed; its queued work was dropped. \
                 Retry later, or ask for less work at once",
                d.as_millis()
            ),
            ApiError::Cancelled => "the request's deadline passed while its work ran; the work \
                 was stopped. Retry later, or ask for less work at once"
                .into(),
            ApiError::Draining => "the server is shutting down".into(),
            ApiError::Internal => {
                "an internal error occurred; it has been logged under this request's \
                 x-request-id"
                    .into()
            }
        };
        p
    }
}

/// Serializes a problem document into a response with its status.
pub fn problem_response(problem: &Problem) -> Response {
    let status = StatusCode::from_u16(problem.status).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR);
    // A problem holds strings, integers and lists only: it always serializes.
    let body = serde_json::to_vec(problem).unwrap_or_default();
    let mut resp = (status, body).into_response();
    resp.headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON));
    if let Some(s) = problem.retry_after {
        resp.headers_mut()
            .insert(header::RETRY_AFTER, HeaderValue::from(s));
    }
    resp
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let mut resp = problem_response(&self.problem());
        // the request was not read to its end: its connection cannot carry another request
        if matches!(self, ApiError::RequestTimeout { .. }) {
            resp.headers_mut()
                .insert(header::CONNECTION, HeaderValue::from_static("close"));
        }
        resp
    }
}

impl From<Invalid> for ApiError {
    fn from(inv: Invalid) -> Self {
        if inv.is_too_large() {
            ApiError::TooLarge(inv)
        } else {
            ApiError::Invalid(inv)
        }
    }
}

/// A figure the core refuses to draw: a dimension it cannot draw is the client's to change (422
/// `unsupported`); anything else means the service handed the renderer inconsistent data (500).
impl From<RenderError> for ApiError {
    fn from(e: RenderError) -> Self {
        match e {
            RenderError::UnsupportedDimension { .. } => ApiError::Unsupported(e.to_string()),
            other => {
                tracing::error!(error = %other, "the renderer refused the service's own data");
                ApiError::Internal
            }
        }
    }
}

/// A plan that cannot be made is the client's to change (start or goal outside, no route: 422); a
/// planner that fails on a valid request is a bug (500, logged).
impl From<PlanError> for ApiError {
    fn from(e: PlanError) -> Self {
        match e {
            PlanError::Invalid(inv) => ApiError::from(inv),
            PlanError::Internal(why) => {
                tracing::error!(why, "planning failed on a valid request");
                ApiError::Internal
            }
            PlanError::Cancelled(c) => c.into(),
        }
    }
}

/// A decomposition over its work or memory budget is the request's size (413 `too_large` at
/// `/map`); one that fails on a validated map is a bug (500, logged).
impl From<DecomposeError> for ApiError {
    fn from(e: DecomposeError) -> Self {
        if let Some(inv) = e.too_large_at("/map") {
            return ApiError::TooLarge(inv);
        }
        match e {
            DecomposeError::Cancelled(c) => c.into(),
            other => {
                tracing::error!(why = %other, "a validated map did not decompose");
                ApiError::Internal
            }
        }
    }
}

/// The service gives every job a cancellation token that fires at the request's deadline or
/// when its client went away; a job that stopped at a poll answers as a passed deadline.
impl From<Cancelled> for ApiError {
    fn from(_: Cancelled) -> Self {
        ApiError::Cancelled
    }
}

impl From<ServiceError> for ApiError {
    fn from(e: ServiceError) -> Self {
        match e {
            ServiceError::Overloaded { retry_after, .. }
            | ServiceError::Backlogged { retry_after, .. } => ApiError::Overloaded {
                retry_after,
                detail: e.to_string(),
            },
            ServiceError::DeadlineExceeded { budget } => ApiError::DeadlineExceeded(budget),
            ServiceError::JobFailed(why) => {
                tracing::error!(why, "a job failed");
                ApiError::Internal
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use splinetrack_core::error::ErrorCode;

    #[test]
    fn statuses_and_codes() {
        let inv = Invalid::one(ErrorCode::TooLarge, "/cells", "too many");
        let e = ApiError::from(inv);
        assert_eq!(e.status(), StatusCode::PAYLOAD_TOO_LARGE);
        let p = e.problem();
        assert_eq!(p.errors[0].code, "too_large");
        let o = ApiError::Overloaded {
            retry_after: Duration::from_secs(3),
            detail: "full".into(),
        };
        let r = o.into_response();
        assert_eq!(r.headers()[header::RETRY_AFTER], "3");
        assert_eq!(r.headers()[header::CONTENT_TYPE], PROBLEM_JSON);
        let internal = serde_json::to_value(ApiError::Internal.problem()).unwrap();
        assert_eq!(internal["code"], "internal");
        assert_eq!(internal["status"], 500);
    }
}
