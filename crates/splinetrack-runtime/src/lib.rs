//! splinetrack's controller runtime (method §8): the certified controllers of a solved scenario as
//! a robot runs them. This is the crate a robot's software links: it holds no solver, no
//! BLAS/LAPACK, no async runtime and no HTTP stack (its dependencies are `nalgebra` and
//! `thiserror`, and with the feature `json` serde and serde_json for the bundle's JSON document;
//! `tests/suite/layers.rs` keeps it so). The core
//! (`splinetrack-core`) synthesizes the controllers and re-exports this crate as
//! `splinetrack_core::runtime`, so that what is simulated is what a robot runs.
//!
//! A [`Bundle`] holds everything a robot needs and nothing it must recompute: the dynamics, the
//! certificate and its bounds, and per segment the Bézier reference, the gains `K_y, K_0, K_1`,
//! the certified rate γ, the least clock rate the certificate covers, and the cell (shrunk by the
//! clearance) to monitor. A [`Tracker`] runs it: built at the robot's measured start (the closest
//! point of the start cell's segment, method §6), it is called at the robot's own rate,
//!
//! ```text
//! loop {
//!     x = measure();
//!     status = tracker.step(dt, &x, &mut u)?;   // u = K_y x + K_0 p(τ) + K_1 s p′(τ); τ += s·dt
//!     apply(u);
//! }
//! ```
//!
//! and applies the switching and rest rules of method §6 to each measurement: when τ has reached
//! the end of segment `e`, the robot switches to segment `e + 1` at τ = 0 if it is in cell `e + 1`
//! (shrunk), else it rests at the switching point under cell `e`'s controller until it is; at
//! the end of the last segment it rests for good. [`Tracker::set_rate`] slows or pauses the
//! reference (`s ∈ [0, 1]`: blocked, waiting for another robot) within what the certificate
//! covers, and a [`Governor`] slows the clock of a tube certificate as the error nears the tube's
//! edge and pauses it outside.
//!
//! The core's simulator (`splinetrack_core::rollout`) runs its agents on this tracker, so what is
//! simulated is what a robot runs: the same start, clock, switching, rest and control law
//! ([`Law`]). The C export (`splinetrack export --format c`) repeats it operation for operation.
//!
//! # What a robot links, and how
//!
//! A robot gets its bundle from the service (`GET /v1/scenarios/{id}/controller`) or the CLI
//! (`splinetrack export --format json`). With the feature `json`, this crate reads that JSON
//! itself: `Bundle::from_json` (or `ControllerDoc` and `ControllerDoc::to_bundle`) checks
//! every part and every rule a tracker relies on, and points at the offending field; the service
//! writes the same type (`ControllerDoc::from` a bundle), so there is one wire format. Software
//! that decodes the JSON itself (any JSON library) builds [`BundleParts`] and calls
//! [`Bundle::from_parts`], which checks the same rules. Firmware without Rust includes the C
//! export instead.
//!
//! ```toml
//! [dependencies]
//! splinetrack-runtime = { path = "crates/splinetrack-runtime", features = ["json"] }
//! ```
//!
//! ```no_run
//! # #[cfg(feature = "json")]
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let json = std::fs::read_to_string("controller.json")?; // GET /v1/scenarios/{id}/controller
//! let bundle = splinetrack_runtime::Bundle::from_json(&json)?; // every rule checked, with pointers
//! # let x = [0.6, 0.9];
//! let mut tracker = splinetrack_runtime::Tracker::start(&bundle, &x, None)?; // x: where it is
//! let mut u = vec![0.0; bundle.inputs()];
//! let status = tracker.step(0.01, &x, &mut u)?; // then at the robot's rate, as above
//! # let _ = status;
//! # Ok(())
//! # }
//! # #[cfg(not(feature = "json"))]
//! # fn main() {}
//! ```
//!
//! Without `json` the crate builds no serde at all. The feature `openapi` (which implies `json`)
//! adds the document's OpenAPI schema, for the documents crate that serves it.
//!
//! The modules below are shared with the core, which re-exports them at its own paths: the
//! segments ([`spline`]), the dynamics ([`dynamics`]), the errors of bad input ([`error`]) and
//! the tolerances the runtime compares with ([`tolerance`]).

#![forbid(unsafe_code)]

mod bundle;
mod cell;
pub mod dynamics;
pub mod error;
#[cfg(feature = "json")]
mod json;
mod law;
pub mod spline;
#[cfg(test)]
mod tests;
pub mod tolerance;
mod tracker;
pub mod unicycle;

pub use bundle::{Bundle, BundleParts, Certificate, Leg, LegParts};
pub use cell::{Halfspaces, HalfspacesError};
#[cfg(feature = "json")]
pub use json::{
    CertificateKindDoc, ControllerDoc, ControllerDynamicsDoc, ControllerSegmentDoc, HalfspacesDoc,
    JsonError, CONTROLLER_VERSION,
};
pub use law::{Law, LawError};
pub use tracker::{Governor, Mode, StartError, Status, StepError, Tracker};
