//! Maps on the wire and their validation into a free space.

mod geojson;
pub(crate) mod grid;

pub use geojson::*;
pub use grid::*;
