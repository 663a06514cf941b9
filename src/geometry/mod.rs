//! Convex cells: half-space polytopes with unit-length wall normals, 2-D polygon validation, vertex
//! enumeration and the shrinking by a clearance. Pure geometry; knows nothing of controllers.

mod lp;
mod polygon;
mod polytope;

pub use lp::{maximize_linear, LpOutcome};
pub use polygon::{validate_polygon, Orientation, PolygonError};
pub use polytope::{Polytope, PolytopeError};
