//! The JSON documents splinetrack reads and writes: the wire types shared by the CLI and the HTTP
//! service, and their conversion into validated domain types (`validate`). Nothing here computes.

mod limits;
mod map;
mod plan;
mod report;
mod rollout;
mod scenario;
mod validate;

pub use limits::Limits;
pub use map::*;
pub use plan::*;
pub use report::*;
pub use rollout::*;
pub use scenario::*;
pub use validate::{validate_rollout, validate_scenario};
