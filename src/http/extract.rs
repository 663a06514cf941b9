//! Extractors whose rejections are [`ApiError`]s: a JSON document with the pointer of the value a
//! parse error concerns, and the instant the request arrived (its deadline's origin).

use std::time::Instant;

use axum::body::Bytes;
use axum::extract::{FromRequest, FromRequestParts, Request};
use axum::http::{header, request::Parts, StatusCode};
use axum::response::IntoResponse;
use serde::de::DeserializeOwned;

use super::error::ApiError;
use super::state::AppState;
use splinetrack_documents::{parse_document, ParseFailureKind};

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

/// The raw bytes of a JSON request body, not parsed yet.
///
/// Rejections: 415 `unsupported_media_type` unless the content type is JSON (`application/json`
/// or `application/…+json`); 413 `payload_too_large` over the body limit.
pub struct JsonBody(pub Bytes);

impl FromRequest<AppState> for JsonBody {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &AppState) -> Result<Self, Self::Rejection> {
        if !is_json(req.headers().get(header::CONTENT_TYPE)) {
            return Err(ApiError::UnsupportedMediaType);
        }
        let bytes = Bytes::from_request(req, state).await.map_err(|rejection| {
            let resp = rejection.into_response();
            if resp.status() == StatusCode::PAYLOAD_TOO_LARGE {
                ApiError::PayloadTooLarge {
                    limit: state.settings.body_limit,
                }
            } else {
                ApiError::BadRequest(format!("the body could not be read ({})", resp.status()))
            }
        })?;
        Ok(JsonBody(bytes))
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
