//! splinetrack: certified per-cell tracking controllers for Bézier references in convex cells.
//!
//! The functional core (geometry, splines, dynamics, synthesis, planning, rollouts, rendering) knows nothing of
//! HTTP; `document` holds the JSON wire types and their validation into domain types.
//! The mathematics is `SPEC.md`'s.

pub mod cli;
pub mod config;
pub mod conic;
pub mod document;
pub mod dynamics;
pub mod error;
pub mod geometry;
pub mod http;
pub mod parallel;
pub mod planning;
pub mod render;
pub mod rollout;
pub mod scenario;
pub mod service;
pub mod spline;
pub mod synthesis;
