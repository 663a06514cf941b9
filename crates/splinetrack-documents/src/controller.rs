//! The controller bundle as a document: what `GET /v1/scenarios/{id}/controller` and
//! `splinetrack export --format json` write, and what a robot's software reads back into the
//! runtime's `Bundle`.
//!
//! The wire type and its reader are the runtime's (`splinetrack_runtime`, feature `openapi`),
//! re-exported here, so that a robot reads the JSON with the runtime alone and the service writes
//! the same type. The reader checks every rule the runtime's tracker relies on; the service only
//! writes bundles of scenarios it validated and certified.

pub use splinetrack_runtime::{
    CertificateKindDoc, ControllerDoc, ControllerDynamicsDoc, ControllerSegmentDoc, HalfspacesDoc,
    JsonError, CONTROLLER_VERSION,
};
