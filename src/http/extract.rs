//! Extractors whose rejections are [`ApiError`]s: a JSON document with the pointer of the value a
//! parse error concerns, and the instant the request arrived (its deadline's origin).

use std::time::Instant;

use axum::body::{Body, Bytes};
use axum::extract::{FromRequest, FromRequestParts, Request};
use axum::http::{header, request::Parts, HeaderMap};
use http_body_util::BodyExt;
use serde::de::DeserializeOwned;

use super::budget::{BodyBudget, Reserved, BUDGET_WAIT};
use super::error::ApiError;
use super::state::AppState;
use splinetrack_documents::{parse_document, parse_query, ParseFailureKind};

/// A JSON request body parsed as `T`.
///
/// Rejections: those of [`JsonBody`]; 400 `malformed_json` when the bytes are not JSON, 400
/// `schema_mismatch` when the JSON is not a `T`; both with the JSON pointer of the failing value.
pub struct Document<T>(pub T);

impl<T: DeserializeOwned> FromRequest<AppState> for Document<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &AppState) -> Result<Self, Self::Rejection> {
        let JsonBody(bytes) = JsonBody::from_request(req, state).await?;
        parse(&bytes).map(Document)
    }
}

/// The raw bytes of a JSON request body, not parsed yet. They hold their room in the body budget
/// until dropped.
///
/// Rejections: 415 `unsupported_media_type` unless the content type is JSON (`application/json`
/// or `application/…+json`); those of [`read_body`].
pub struct JsonBody(pub Bytes);

impl FromRequest<AppState> for JsonBody {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &AppState) -> Result<Self, Self::Rejection> {
        if !is_json(req.headers().get(header::CONTENT_TYPE)) {
            return Err(ApiError::UnsupportedMediaType);
        }
        let s = &state.settings;
        let (parts, body) = req.into_parts();
        let limits = BodyLimits {
            limit: s.body_limit,
            timeout: s.body_timeout,
        };
        read_body(&parts.headers, body, limits, &state.budget)
            .await
            .map(JsonBody)
    }
}

/// What one body may be.
#[derive(Debug, Clone, Copy)]
pub struct BodyLimits {
    /// Largest body, in bytes.
    pub limit: usize,
    /// How long the whole body may take to arrive.
    pub timeout: std::time::Duration,
}

/// Reads a whole request body into memory within its limits and the server's body budget.
///
/// Rejections: 413 `payload_too_large` over the limit (at once when the declared length is);
/// 503 `overloaded` when the budget has no room for it within [`BUDGET_WAIT`]; 408
/// `request_timeout` when it does not arrive within the timeout; 400 `bad_request` when it
/// cannot be read (the client went away, bad chunked encoding).
pub async fn read_body(
    headers: &HeaderMap,
    body: Body,
    limits: BodyLimits,
    budget: &BodyBudget,
) -> Result<Bytes, ApiError> {
    let too_large = ApiError::PayloadTooLarge {
        limit: limits.limit,
    };
    let declared = declared_length(headers)?;
    if declared.is_some_and(|n| n > limits.limit as u64) {
        return Err(too_large);
    }
    let no_room = || ApiError::Overloaded {
        retry_after: std::time::Duration::from_secs(1),
        detail: format!(
            "the request bodies being received use the server's body budget ({} bytes)",
            budget.total()
        ),
    };
    let mut reservation = budget.none();
    let expected = declared.map_or(0, |n| n as usize);
    if !budget.grow(&mut reservation, expected, BUDGET_WAIT).await {
        return Err(no_room());
    }
    let deadline = tokio::time::Instant::now() + limits.timeout;
    let mut body = body;
    // one chunk is kept as it came; more are copied into one buffer of the declared size
    let mut first: Option<Bytes> = None;
    let mut buf: Vec<u8> = Vec::new();
    let mut len = 0usize;
    loop {
        let frame = match tokio::time::timeout_at(deadline, body.frame()).await {
            Err(_) => {
                return Err(ApiError::RequestTimeout {
                    part: "body",
                    after: limits.timeout,
                })
            }
            Ok(None) => break,
            Ok(Some(Err(e))) => {
                return Err(ApiError::BadRequest(format!(
                    "the body could not be read: {e}"
                )))
            }
            Ok(Some(Ok(frame))) => frame,
        };
        let Ok(data) = frame.into_data() else {
            continue; // trailers
        };
        if data.is_empty() {
            continue;
        }
        len += data.len();
        if len > limits.limit {
            return Err(too_large);
        }
        if len > reservation.bytes() {
            // chunked (or more than declared, which hyper refuses first): reserve in steps
            let step = (len - reservation.bytes()).max(CHUNKED_STEP);
            let step = step.min(limits.limit - reservation.bytes());
            let wait = deadline
                .saturating_duration_since(tokio::time::Instant::now())
                .min(BUDGET_WAIT);
            if !budget.grow(&mut reservation, step, wait).await {
                return Err(no_room());
            }
        }
        if first.is_none() && buf.is_empty() {
            first = Some(data);
        } else {
            if let Some(chunk) = first.take() {
                buf.reserve_exact(expected.max(len));
                buf.extend_from_slice(&chunk);
            }
            buf.extend_from_slice(&data);
        }
    }
    let bytes = first.unwrap_or_else(|| Bytes::from(buf));
    Ok(Reserved { bytes, reservation }.into_bytes())
}

/// How much of the budget a chunked body reserves at a time.
const CHUNKED_STEP: usize = 64 * 1024;

/// The `Content-Length`, if any; a malformed one is refused (hyper refuses most first).
fn declared_length(headers: &HeaderMap) -> Result<Option<u64>, ApiError> {
    match headers.get(header::CONTENT_LENGTH) {
        None => Ok(None),
        Some(v) => v
            .to_str()
            .ok()
            .and_then(|s| s.trim().parse::<u64>().ok())
            .map(Some)
            .ok_or_else(|| ApiError::BadRequest("the Content-Length is not a number".into())),
    }
}

/// Parses a body with the documents' one parser, telling malformed JSON from JSON of the wrong
/// shape.
pub fn parse<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    parse_document(bytes).map_err(|f| match f.kind {
        ParseFailureKind::MalformedJson => ApiError::MalformedJson {
            pointer: f.pointer,
            message: f.message,
        },
        ParseFailureKind::SchemaMismatch => ApiError::SchemaMismatch {
            pointer: f.pointer,
            message: f.message,
        },
    })
}

fn is_json(content_type: Option<&header::HeaderValue>) -> bool {
    let Some(ct) = content_type.and_then(|v| v.to_str().ok()) else {
        return false;
    };
    let essence = ct
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_ascii_lowercase();
    essence == "application/json"
        || (essence.starts_with("application/") && essence.ends_with("+json"))
}

/// A request's query parsed as `T`, every query-taking route's one conversion.
///
/// Rejection: 400 `invalid_query` with the pointer of the parameter at fault, as if the query
/// were the object of its parameters (`/dt` for `dt=abc`, `/speed` for a parameter `T` does not
/// take).
pub struct Params<T>(pub T);

impl<T: DeserializeOwned, S: Send + Sync> FromRequestParts<S> for Params<T> {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, _: &S) -> Result<Self, Self::Rejection> {
        parse_query(parts.uri.query().unwrap_or(""))
            .map(Params)
            .map_err(|f| ApiError::InvalidQuery {
                pointer: f.pointer,
                message: f.message,
            })
    }
}

/// When the request reached the service (set by the metrics middleware; now, if absent).
#[derive(Debug, Clone, Copy)]
pub struct Arrival(pub Instant);

impl<S: Send + Sync> FromRequestParts<S> for Arrival {
    type Rejection = std::convert::Infallible;

    async fn from_request_parts(parts: &mut Parts, _: &S) -> Result<Self, Self::Rejection> {
        Ok(parts
            .extensions
            .get::<Arrival>()
            .copied()
            .unwrap_or(Arrival(Instant::now())))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use splinetrack_documents::ScenarioDoc;

    #[test]
    fn malformed_and_mismatched_bodies_are_told_apart() {
        match parse::<ScenarioDoc>(b"{\"cells\": [") {
            Err(ApiError::MalformedJson { .. }) => {}
            other => panic!("{other:?}"),
        }
        match parse::<ScenarioDoc>(br#"{"cells": [], "segments": [{"duration": "x"}]}"#) {
            Err(ApiError::SchemaMismatch { pointer, .. }) => {
                assert_eq!(pointer, "/segments/0/duration")
            }
            other => panic!("{other:?}"),
        }
        match parse::<ScenarioDoc>(
            br#"{"cells": [], "segments": [], "parameters": {"max_gain": 1e999}}"#,
        ) {
            Err(ApiError::MalformedJson { pointer, .. }) => {
                assert_eq!(pointer, "/parameters/max_gain")
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn json_media_types() {
        let v = |s: &'static str| header::HeaderValue::from_static(s);
        assert!(is_json(Some(&v("application/json"))));
        assert!(is_json(Some(&v("Application/JSON; charset=utf-8"))));
        assert!(is_json(Some(&v("application/merge-patch+json"))));
        assert!(!is_json(Some(&v("text/plain"))));
        assert!(!is_json(None));
    }
}
