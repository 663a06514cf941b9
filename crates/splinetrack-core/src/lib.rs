//! splinetrack's functional core: certified per-cell tracking controllers for Bézier references in
//! convex cells, and everything around them that a robot's software may use as a library.
//!
//! - [`geometry`]: convex polytopes and polygons, polygonal maps and their decomposition into
//!   overlapping convex cells;
//! - [`spline`]: Bézier segments, their derivative hulls and reference states;
//! - [`dynamics`]: `ẋ = A x + B (u + w)` with `B` of full row rank;
//! - [`scenario`]: cells, segments, dynamics and parameters, built only by checked constructors;
//! - [`synthesis`]: per cell, the conic program of the certificate, solved with Clarabel
//!   ([`conic`]), its independent check and the diagnosis of infeasible cells;
//! - [`runtime`]: the certified controllers as a robot runs them: a bundle of everything the
//!   robot needs and a tracker that turns measurements into commands (the `splinetrack-runtime`
//!   crate, re-exported, with the bundle of a solved scenario);
//! - [`rollout`]: simulated agents of the switched closed loop, run on the runtime's tracker;
//! - [`planning`]: certified routes from a start to a goal;
//! - [`fleet`]: many robots' routes on one shared clock, scheduled so that their tube certificates
//!   keep them apart;
//! - [`render`]: deterministic SVG pictures;
//! - [`trajectory`]: the reference sampled in time, with the command of a differential-drive
//!   robot that follows it.
//!
//! No I/O, no wire format, no threads but those a caller asks for ([`parallel`]); errors are
//! domain values ([`error::Invalid`] for input that breaks a rule). The mathematics is documented in
//! the repository's `docs/method.md`; comments cite it by section (method §3).

#![forbid(unsafe_code)]

// Clarabel's BLAS and LAPACK symbols (`dgemm_`, `dsyevr_`, …) come from splinetrack-lapack unless
// the `openblas` feature links the system library instead; naming the crate is what links it.
#[cfg(not(feature = "openblas"))]
use splinetrack_lapack as _;

// The modules the runtime shares with the core live in the runtime crate, which a robot links
// without the solver; they keep their paths here.
pub use splinetrack_runtime::{dynamics, error, spline};

pub mod cancel;
pub mod conic;
pub mod fleet;
pub mod geometry;
pub mod limits;
pub mod parallel;
pub mod planning;
pub mod render;
pub mod rollout;
pub mod runtime;
pub mod scenario;
pub mod synthesis;
pub mod tolerance;
pub mod trajectory;

pub use limits::Limits;

#[cfg(test)]
mod testing;
