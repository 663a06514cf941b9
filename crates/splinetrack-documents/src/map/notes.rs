//! What an answer echoes of the map it read: the extent, the free area, and warnings that say, in
//! words and with a stable code each, what a client may not have expected (a grid too small or too
//! large for a robot's map, an outline simplified, regions ignored, obstacles removed or merged).
//!
//! Computed here, in the documents layer, from what the core reports (the free space and the
//! grid's reading), once per map in [`super::validate_map`]: every answer that takes a map
//! (`/v1/decompose`, `/v1/plan`, `/v1/fleet/plan`) carries the same notes.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use splinetrack_core::geometry::{round_coordinate, round_point, FreeSpace};

use super::{GridNotesDoc, MapNotesDoc};

/// An occupancy grid whose longer side is shorter than this (m) gets `small_extent`: no robot
/// works in a room this small, and a `resolution` given in the wrong unit (or 30 times too small)
/// makes a real map this small.
pub const SMALL_EXTENT: f64 = 3.0;

/// An occupancy grid whose longer side is longer than this (m) gets `large_extent`: larger than
/// any building a fleet maps at once, as a `resolution` given in centimetres instead of metres
/// makes a real map.
pub const LARGE_EXTENT: f64 = 2000.0;

/// The bounding box of the map as read, in the map's frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ExtentDoc {
    /// `[x, y]` (m): the bounding box's lowest corner. Of the whole grid for an occupancy or MAPF
    /// grid (every cell, free or not), else of the polygons' boundaries.
    #[schema(value_type = Vec<f64>, min_items = 2, max_items = 2)]
    pub min: [f64; 2],
    /// `[x, y]` (m): the bounding box's highest corner.
    #[schema(value_type = Vec<f64>, min_items = 2, max_items = 2)]
    pub max: [f64; 2],
    /// `max[0] − min[0]` (m).
    pub width: f64,
    /// `max[1] − min[1]` (m).
    pub height: f64,
}

/// Something about the map that the answer's client may not have expected: a stable `code` for
/// programs, and a sentence with the numbers for people.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct MapWarningDoc {
    pub code: MapWarningCode,
    /// What was found, with its numbers, and what to check or change.
    pub message: String,
}

/// The kinds of map warning (docs/maps-and-planning.md, "What the answer says of the map").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum MapWarningCode {
    /// An occupancy grid whose longer side is under 3 m: is the resolution right?
    SmallExtent,
    /// An occupancy grid whose longer side is over 2 km: is the resolution right?
    LargeExtent,
    /// A grid's traced outline was simplified to fewer vertices (walls moved into free space by
    /// at most the tolerance).
    Simplified,
    /// A grid's simplified outline was not a valid map, so its traced outline is used.
    NotSimplified,
    /// Free regions of a grid not connected to the one used were left out.
    IgnoredRegions,
    /// Obstacles of a grid smaller than `min_area` were removed (taken as free).
    RemovedObstacles,
    /// Obstacles that touch or overlap each other or the boundary were merged.
    MergedObstacles,
    /// Free cells of a grid that touched the free space only at a corner were taken as not free.
    SeparatedCells,
}

/// An area (m²) for the notes, rounded to 10⁻⁶ m² as coordinates are to 10⁻⁶ m: the products of
/// a cell count and the resolution squared read `0.010000000000000002` otherwise.
pub(crate) fn round_area(a: f64) -> f64 {
    round_coordinate(a)
}

/// What kind of map the notes are of: which warnings apply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum MapKind {
    Polygons,
    OccupancyGrid,
    Mapf,
}

/// The notes completed with the extent, the free area and the warnings.
pub(crate) fn echo(mut notes: MapNotesDoc, space: &FreeSpace, kind: MapKind) -> MapNotesDoc {
    let (lo, hi) = space.bounds();
    let (lo, hi) = (round_point(&lo), round_point(&hi));
    let extent = ExtentDoc {
        min: [lo.x, lo.y],
        max: [hi.x, hi.y],
        width: round_coordinate(hi.x - lo.x),
        height: round_coordinate(hi.y - lo.y),
    };
    let mut warnings = Vec::new();
    let warn = |code, message: String| MapWarningDoc { code, message };
    if let (MapKind::OccupancyGrid, Some(g)) = (kind, &notes.grid) {
        let longer = extent.width.max(extent.height);
        let size = format!(
            "the map is {} m × {} m ({} × {} cells of {} m)",
            extent.width, extent.height, g.width, g.height, g.resolution
        );
        if longer < SMALL_EXTENT {
            warnings.push(warn(
                MapWarningCode::SmallExtent,
                format!(
                    "{size}: smaller than any robot's map (under {SMALL_EXTENT} m on its longer \
                     side). Is the resolution right? It is the side of a cell in metres, as \
                     map.yaml's `resolution`"
                ),
            ));
        } else if longer > LARGE_EXTENT {
            warnings.push(warn(
                MapWarningCode::LargeExtent,
                format!(
                    "{size}: larger than any building a fleet maps at once (over {LARGE_EXTENT} m \
                     on its longer side). Is the resolution right? It is the side of a cell in \
                     metres, as map.yaml's `resolution`"
                ),
            ));
        }
    }
    if let Some(g) = &notes.grid {
        grid_warnings(g, &mut warnings);
    }
    if !notes.merged.is_empty() {
        warnings.push(warn(
            MapWarningCode::MergedObstacles,
            format!(
                "{} group(s) of rings that touch or overlap were merged (map.merged names them): \
                 the free space is the boundary's area less the union of the holes",
                notes.merged.len()
            ),
        ));
    }
    notes.extent = Some(extent);
    notes.free_area = Some(round_area(space.area()));
    notes.warnings = warnings;
    notes
}

/// The warnings of a grid's reading.
fn grid_warnings(g: &GridNotesDoc, out: &mut Vec<MapWarningDoc>) {
    let mut warn = |code, message: String| out.push(MapWarningDoc { code, message });
    let default = if g.tolerance == g.resolution {
        ", the default of one cell"
    } else {
        ""
    };
    let (from, to) = g.simplification;
    if g.simplified && to < from {
        warn(
            MapWarningCode::Simplified,
            format!(
                "the free space's outline was simplified from {from} traced vertices to {to} \
                 (tolerance {} m{default}) because `tolerance` allows walls to move into free \
                 space by that much (never out of it); give `tolerance: 0` to keep the traced \
                 outline",
                g.tolerance
            ),
        );
    }
    if !g.simplified && g.tolerance > 0.0 {
        warn(
            MapWarningCode::NotSimplified,
            format!(
                "the outline simplified with tolerance {} m was not a valid map (a chord across a \
                 narrow gap), so the traced outline of {} vertices is used",
                g.tolerance, g.traced_vertices
            ),
        );
    }
    if g.ignored_count > 0 {
        let largest = g
            .ignored
            .first()
            .map(|r| {
                format!(
                    "; the largest: {} cells ({} m²) at [{}, {}]",
                    r.cells, r.area, r.at[0], r.at[1]
                )
            })
            .unwrap_or_default();
        warn(
            MapWarningCode::IgnoredRegions,
            format!(
                "{} free region(s) not connected to the one used were ignored{largest} \
                 (map.grid.ignored lists them)",
                g.ignored_count
            ),
        );
    }
    if g.removed_count > 0 {
        warn(
            MapWarningCode::RemovedObstacles,
            format!(
                "{} obstacle(s) smaller than `min_area` were removed and taken as free \
                 (map.grid.removed lists them)",
                g.removed_count
            ),
        );
    }
    if g.merged_count > 0 {
        warn(
            MapWarningCode::MergedObstacles,
            format!(
                "{} group(s) of obstacles that the simplification made touch were merged \
                 (map.grid.merged lists them)",
                g.merged_count
            ),
        );
    }
    if g.separated_cells > 0 {
        warn(
            MapWarningCode::SeparatedCells,
            format!(
                "{} free cell(s) that touched the free space only at a corner were taken as not \
                 free",
                g.separated_cells
            ),
        );
    }
}
