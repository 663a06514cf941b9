//! The controller runtime (method §8), which lives in its own crate, `splinetrack-runtime`, so that
//! a robot links it without the solver: everything of it is re-exported here ([`Bundle`],
//! [`Tracker`], [`Law`], [`Governor`], [`unicycle`], …; see that crate's documentation for the
//! robot's loop). What needs the synthesis is here: the bundle of a solved scenario
//! ([`bundle`], [`bundle_of_controllers`]) and the law of a synthesized gain ([`law`]).
//!
//! The simulator ([`crate::rollout`]) runs its agents on the runtime's tracker, so what is
//! simulated is what a robot runs: the same start, clock, switching, rest and control law.

mod build;
#[cfg(test)]
mod tests;

pub use build::{bundle, bundle_of_controllers, law, BundleError};
pub use splinetrack_runtime::{
    unicycle, Bundle, BundleParts, Governor, Halfspaces, HalfspacesError, Law, LawError, Leg,
    LegParts, Mode, StartError, Status, StepError, Tracker,
};
