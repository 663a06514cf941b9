//! `GET /viewer`: a page that loads a map or a scenario, plans or solves it through this API and
//! draws the cells, the route coloured by γ, the reference and its tube, and animated agents.
//! Its three files (`src/http/viewer/`) and the examples it offers are compiled into the binary:
//! it works offline, with nothing to build.

use axum::extract::rejection::PathRejection;
use axum::extract::Path;
use axum::http::{header, HeaderValue};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;

use crate::http::error::ApiError;
use crate::http::state::AppState;

const INDEX: &str = include_str!("../viewer/index.html");
const SCRIPT: &str = include_str!("../viewer/viewer.js");
const STYLE: &str = include_str!("../viewer/viewer.css");

/// The examples the page offers, by the name it asks for (`/viewer/examples/{name}.json`).
const EXAMPLES: &[(&str, &str)] = &[
    (
        "map-room-20-pillars.json",
        include_str!("../../../examples/map-room-20-pillars.json"),
    ),
    (
        "map-corridor.json",
        include_str!("../../../examples/map-corridor.json"),
    ),
    (
        "map-warehouse.json",
        include_str!("../../../examples/map-warehouse.json"),
    ),
    (
        "map-grid-corridor.json",
        include_str!("../../../examples/map-grid-corridor.json"),
    ),
    (
        "figure-eight.json",
        include_str!("../../../examples/figure-eight.json"),
    ),
    (
        "two-cells.json",
        include_str!("../../../examples/two-cells.json"),
    ),
    (
        "worked-example-1.json",
        include_str!("../../../examples/worked-example-1.json"),
    ),
];

pub fn router() -> Router<AppState> {
    Router::new()
        .route(
            "/viewer",
            get(|| async { asset(INDEX, "text/html; charset=utf-8") }),
        )
        .route(
            "/viewer/",
            get(|| async { asset(INDEX, "text/html; charset=utf-8") }),
        )
        .route(
            "/viewer/viewer.js",
            get(|| async { asset(SCRIPT, "text/javascript; charset=utf-8") }),
        )
        .route(
            "/viewer/viewer.css",
            get(|| async { asset(STYLE, "text/css; charset=utf-8") }),
        )
        .route("/viewer/examples/{name}", get(example))
}

/// A file of the page; revalidated on every load (`no-cache`), so a new binary's page is never
/// mixed with an old one's script.
fn asset(body: &'static str, media_type: &'static str) -> Response {
    let mut r = body.into_response();
    let h = r.headers_mut();
    h.insert(header::CONTENT_TYPE, HeaderValue::from_static(media_type));
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    h.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(
            "default-src 'self'; img-src 'self' blob: data:; style-src 'self'; script-src 'self'; \
             frame-ancestors 'none'; base-uri 'none'; form-action 'none'",
        ),
    );
    r
}

/// One of [`EXAMPLES`], or 404 `not_found`.
async fn example(name: Result<Path<String>, PathRejection>) -> Result<Response, ApiError> {
    let Ok(Path(name)) = name else {
        return Err(ApiError::NotFound);
    };
    EXAMPLES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, body)| asset(body, "application/json"))
        .ok_or(ApiError::NotFound)
}
