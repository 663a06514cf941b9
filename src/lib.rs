//! splinetrack, the service and the command line: the shell around the functional core.
//!
//! The layers, each a crate the compiler keeps apart:
//!
//! - `splinetrack-core` (`crates/splinetrack-core`): geometry, splines, dynamics, synthesis,
//!   rollouts, planning and rendering; domain types in, domain types out, no wire format;
//! - `splinetrack-documents` (`crates/splinetrack-documents`): the JSON documents (serde and
//!   OpenAPI schemas), their validation into the core's types and the answers made from its
//!   results;
//! - this crate: [`http`] parses, schedules on the [`service`]'s worker pool and translates
//!   errors; [`cli`] reads files and prints; [`config`] resolves flags, variables and files.
//!
//! The method is documented in `docs/method.md`.

#![forbid(unsafe_code)]

pub mod cli;
pub mod config;
pub mod http;
pub mod service;
