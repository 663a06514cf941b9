//! Convex cells: half-space polytopes with unit-length wall normals, 2-D polygon validation, vertex
//! enumeration and the shrinking by a clearance; polygonal maps (`map`) and their decomposition
//! into overlapping convex cells (`decompose`). Pure geometry; knows nothing of controllers.

pub mod convex;
pub mod decompose;
pub mod grid;
mod lp;
pub mod map;
pub mod merge;
mod polygon;
mod polytope;
pub mod walls;

pub use convex::{ConvexPolygon, Halfplane, P2};
pub use decompose::{
    decompose, decompose_around, uncovered, DecomposeError, DecomposeSettings, Decomposition,
    Overlap,
};
pub use grid::{
    CellKind, GridCells, GridError, GridMode, GridPose, GridReading, GridSettings, GridSpace,
    ObstacleMerge, Occupancy, OccupancyGrid, Pick, Region,
};
pub use lp::{maximize_linear, LpOutcome};
pub use map::{round_coordinate, round_point, FreeSpace, Location, MapDefect, RingId};
pub use merge::{Merge, MergeInto};
pub use polygon::{validate_polygon, Orientation, PolygonError};
pub use polytope::{binomial, Polytope, PolytopeError};
