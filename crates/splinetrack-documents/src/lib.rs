//! The JSON documents splinetrack reads and writes: the wire types shared by the CLI and the HTTP
//! service (serde, with their OpenAPI schemas), their validation into the core's domain types
//! (`validate_*`), the conversions of the core's results into answers, and the one parser both
//! front ends use ([`parse_document`]). Nothing here computes.

#![forbid(unsafe_code)]

mod bounds;
mod controller;
mod controller_c;
mod error;
mod fleet;
mod fleet_rollout;
mod map;
mod mapf;
mod parse;
mod plan;
mod plot;
mod report;
mod rollout;
mod scenario;
mod strict;
mod trajectory;
mod validate;

pub use bounds::{
    MAX_COORDINATE, MAX_DURATION, MAX_MAGNITUDE, MIN_DURATION, MIN_LENGTH, MIN_MAGNITUDE,
    MIN_PLAN_SPEED,
};
pub use controller::*;
pub use controller_c::controller_header;
pub use error::*;
pub use fleet::*;
pub use fleet_rollout::*;
pub use map::*;
pub use mapf::*;
pub use parse::{parse_document, parse_query, ParseFailure, ParseFailureKind, QueryFailure};
pub use plan::*;
pub use plot::{PlotKind, PlotRequestDoc};
pub use report::*;
pub use rollout::*;
pub use scenario::*;
pub use trajectory::*;
pub use validate::{validate_rollout, validate_scenario};
