//! `GET /v1/scenarios/{id}/controller` and `…/controller.h`: a stored scenario's certified
//! controllers as the bundle a robot runs (docs/method.md §8), in JSON or as a C99 header.

use axum::extract::rejection::PathRejection;
use axum::extract::{Path, State};
use axum::http::{header, HeaderValue};
use axum::response::Response;
use axum::routing::get;
use axum::Router;

use super::scenarios::path_id;
use super::{deadline, json_bytes, stored, to_json_within};
use crate::http::error::{ApiError, Problem};
use crate::http::examples::examples;
use crate::http::extract::Arrival;
use crate::http::responses::{Internal, Unavailable, UnknownScenario};
use crate::http::state::AppState;
use crate::service::{Cost, Stored};
use splinetrack_core::runtime::{Bundle, BundleError};
use splinetrack_documents::{controller_header as c_header, ControllerDoc};

/// The media type of the C header.
pub const TEXT_C: &str = "text/x-c; charset=utf-8";

pub fn router() -> Router<AppState> {
    Router::new()
        .route("/v1/scenarios/{id}/controller", get(controller))
        .route("/v1/scenarios/{id}/controller.h", get(controller_header))
}

/// The bundle of a stored scenario whose every cell is certified, or 422 `not_certified` naming
/// the cells that are not.
pub(crate) fn bundle_of(s: &Stored) -> Result<Bundle, ApiError> {
    splinetrack_core::runtime::bundle(&s.scenario, &s.solution).map_err(|e| match e {
        BundleError::NotCertified { cells } => ApiError::NotCertified(cells),
        BundleError::Unsupported { cell, why } => {
            tracing::error!(cell, why, "a certified gain the runtime cannot run");
            ApiError::Internal
        }
    })
}

/// The controller bundle of a stored scenario: versioned, self-contained, everything a robot
/// needs to run its certified controllers (the dynamics, the certificate and its bounds, and per
/// segment the control points, velocity control points, duration, gains `K_y`, `K_0`, `K_1`,
/// γ, the least clock rate the certificate covers and the shrunk cell to monitor). The runtime
/// of docs/method.md §8 reads it back; `splinetrack export --format json` writes the same
/// document.
#[utoipa::path(
    get,
    path = "/v1/scenarios/{id}/controller",
    tag = "scenarios",
    params(("id" = String, Path, description = "The scenario's id, as returned by POST /v1/scenarios")),
    responses(
        (status = 200, description = "The bundle.", body = ControllerDoc,
            examples(("worked-example-1" = (
                summary = "The bundle of examples/worked-example-1.json",
                description = "Computed by the core from examples/worked-example-1.json when this document was built; numbers are rounded to 6 decimals.",
                value = json!(examples().controller.answer)
            )))),
        (status = 400, description = "Malformed path (`invalid_path`).", body = Problem, content_type = "application/problem+json"),
        UnknownScenario,
        (status = 413, description = "A bundle over the server's response limit (`too_large`).", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Cells not certified (`not_certified`, naming them in `cells`): a robot can run only a route whose every cell is.", body = Problem, content_type = "application/problem+json",
            examples(("not-certified" = (
                summary = "examples/worked-example-2.json posted with no parameters",
                description = "What the service answered when this document was built for the scenario of examples/worked-example-2.json posted with `\"parameters\": {}`: its one cell is infeasible under the default gain bound.",
                value = json!(examples().not_certified.answer)
            )))),
        Internal,
        Unavailable,
    )
)]
pub async fn controller(
    State(st): State<AppState>,
    Arrival(arrival): Arrival,
    id: Result<Path<String>, PathRejection>,
) -> Result<Response, ApiError> {
    let deadline = deadline(&st, arrival);
    let id = path_id(id)?;
    let s = stored(&st, &id, deadline).await?;
    // on the worker pool, within the request's deadline: the work grows with the route
    let state = st.clone();
    let body = st
        .service
        .compute(Cost::Bounded, deadline, move |_| {
            let bundle = bundle_of(&s)?;
            to_json_within(
                &state,
                &ControllerDoc::from(&bundle),
                "",
                "the route has too many cells to export in one answer",
            )
        })
        .await??;
    Ok(json_bytes(body))
}

/// The same bundle as one self-contained C99 header for firmware: static const data, no heap,
/// only `<math.h>` and `<stddef.h>`, and the tracker as `static inline` functions
/// (`splinetrack_init`, `splinetrack_step`, `splinetrack_set_rate`, `splinetrack_set_governor`,
/// and for the 2-D single integrator `splinetrack_look_ahead` and `splinetrack_wheels`) that give
/// the commands of the runtime of docs/method.md §8. `splinetrack export --format c` writes the
/// same header.
#[utoipa::path(
    get,
    path = "/v1/scenarios/{id}/controller.h",
    tag = "scenarios",
    params(("id" = String, Path, description = "The scenario's id, as returned by POST /v1/scenarios")),
    responses(
        (status = 200, description = "The header (`text/x-c`).",
            content((String = "text/x-c", examples(("worked-example-1" = (
                summary = "The header of examples/worked-example-1.json",
                description = "Generated by the core from examples/worked-example-1.json when this document was built.",
                value = json!(examples().controller_header.answer)
            )))))),
        (status = 400, description = "Malformed path (`invalid_path`).", body = Problem, content_type = "application/problem+json"),
        UnknownScenario,
        (status = 413, description = "A header over the server's response limit (`too_large`).", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Cells not certified (`not_certified`, naming them in `cells`).", body = Problem, content_type = "application/problem+json",
            examples(("not-certified" = (
                summary = "examples/worked-example-2.json posted with no parameters",
                description = "The same answer as the JSON bundle's: the scenario of examples/worked-example-2.json posted with `\"parameters\": {}`, whose one cell is infeasible under the default gain bound.",
                value = json!(examples().not_certified.answer)
            )))),
        Internal,
        Unavailable,
    )
)]
pub async fn controller_header(
    State(st): State<AppState>,
    Arrival(arrival): Arrival,
    id: Result<Path<String>, PathRejection>,
) -> Result<Response, ApiError> {
    let deadline = deadline(&st, arrival);
    let id = path_id(id)?;
    let s = stored(&st, &id, deadline).await?;
    let text = st
        .service
        .compute(Cost::Bounded, deadline, move |_| {
            bundle_of(&s).map(|b| c_header(&b))
        })
        .await??;
    let limit = st.settings.max_response;
    if text.len() > limit {
        return Err(splinetrack_core::error::Invalid::one(
            splinetrack_core::error::ErrorCode::TooLarge,
            "",
            format!(
                "the header takes {} bytes, over the server's response limit of {limit} bytes: \
                 the route has too many cells to export in one answer",
                text.len()
            ),
        )
        .into());
    }
    let mut r = Response::new(text.into());
    r.headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static(TEXT_C));
    Ok(r)
}
