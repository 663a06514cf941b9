//! Polygonal maps on the wire: a GeoJSON Polygon, MultiPolygon or Feature holding one, or
//! `{"boundary": ring, "holes": [ring, …]}`; and their validation into a [`FreeSpace`], every defect
//! with a JSON pointer into the map's coordinates.
//!
//! By job: the map document and its dispatch here; reading GeoJSON (and every form's members, in
//! one pass) and the hand-written schemas in `geojson.rs`; rings, their checks and the reporting
//! of their defects in `rings.rs`; occupancy grids, and the grid forms of a map, in `grid.rs`.

mod geojson;
pub(crate) mod grid;
mod notes;
mod rings;

pub use geojson::*;
pub use grid::*;
pub use notes::{ExtentDoc, MapWarningCode, MapWarningDoc, LARGE_EXTENT, SMALL_EXTENT};
pub use rings::*;

use notes::MapKind;

use serde::{Deserialize, Serialize};
use utoipa::openapi::schema::{ObjectBuilder, Type};
use utoipa::ToSchema;

use splinetrack_core::cancel::{Cancel, Cancelled};
use splinetrack_core::error::{ptr, ErrorCode as C, Errors, Invalid};
use splinetrack_core::geometry::{FreeSpace, Pick};
use splinetrack_core::Limits;

/// A 2-D free space: polygons with holes (obstacles), an occupancy grid, or a MAPF benchmark grid. Coordinates are planar
/// metres in the map's own frame (named by the optional `frame`, echoed in the answer); rings are
/// lists of `[x, y]` positions in either orientation; a closing position equal to the first may be
/// given (GeoJSON) or not. Holes that touch or overlap each other or the boundary are merged.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
#[serde(untagged)]
pub enum MapDoc {
    GeoJson(GeoJsonDoc),
    Rings(RingsDoc),
    Grid(GridMapDoc),
    Mapf(MapfMapDoc),
}

impl MapDoc {
    /// Positions over all rings, as given (closing positions included): the size validation and
    /// decomposition work scale with.
    pub fn vertex_count(&self) -> usize {
        let rings = |rs: &[Vec<Vec<f64>>]| rs.iter().map(Vec::len).sum::<usize>();
        let polygons = |ps: &[Vec<Vec<Vec<f64>>>]| ps.iter().map(|p| rings(p)).sum::<usize>();
        match self {
            MapDoc::Rings(r) => r.boundary.len() + rings(&r.holes),
            MapDoc::GeoJson(GeoJsonDoc::Polygon { coordinates, .. })
            | MapDoc::GeoJson(GeoJsonDoc::Feature {
                geometry: GeometryDoc::Polygon { coordinates },
                ..
            }) => rings(coordinates),
            MapDoc::GeoJson(GeoJsonDoc::MultiPolygon { coordinates, .. })
            | MapDoc::GeoJson(GeoJsonDoc::Feature {
                geometry: GeometryDoc::MultiPolygon { coordinates },
                ..
            }) => polygons(coordinates),
            // a grid's work is in its cells, bounded by its own limits
            MapDoc::Grid(_) | MapDoc::Mapf(_) => 0,
        }
    }

    /// The name of the map's frame, as given.
    pub fn frame(&self) -> Option<&str> {
        match self {
            MapDoc::Rings(r) => r.frame.as_deref(),
            MapDoc::Grid(g) => g.frame.as_deref(),
            MapDoc::Mapf(g) => g.frame.as_deref(),
            MapDoc::GeoJson(
                GeoJsonDoc::Polygon { meta, .. }
                | GeoJsonDoc::MultiPolygon { meta, .. }
                | GeoJsonDoc::Feature { meta, .. },
            ) => meta.frame.as_deref(),
        }
    }

    /// The cost of validating the map: its vertices, or a grid's cells (those its header
    /// declares: a small compressed image may hold millions) or its image's bytes, the larger.
    pub fn validation_cost(&self) -> u64 {
        match self {
            MapDoc::Grid(g) => {
                let grid = &g.occupancy_grid;
                (grid.image.len() as u64).max(grid.declared_cells().unwrap_or(0))
            }
            MapDoc::Mapf(g) => g.mapf.text.len() as u64,
            other => other.vertex_count() as u64,
        }
    }

    /// The memory that reading the map takes beyond its document, known before it is read: a
    /// grid's decoded image and cells ([`OccupancyGridDoc::reading_memory`]); a MAPF grid's cells
    /// (at most one a character of its text); nothing much for rings and GeoJSON, whose
    /// vertices are their document's.
    pub fn reading_memory(&self, max_cells: usize) -> u64 {
        match self {
            MapDoc::Grid(g) => g.occupancy_grid.reading_memory(max_cells),
            MapDoc::Mapf(g) => {
                (g.mapf.text.len().min(max_cells) as u64).saturating_mul(grid::GRID_BYTES_PER_CELL)
            }
            _ => 0,
        }
    }
}
/// The schema of `frame`, one for every form of map: a name, or null for none.
fn frame_schema() -> ObjectBuilder {
    ObjectBuilder::new()
        .schema_type(utoipa::openapi::schema::SchemaType::from_iter([
            Type::String,
            Type::Null,
        ]))
        .min_length(Some(1))
        .max_length(Some(MAX_FRAME_CHARS))
        .description(Some(
            "The name of the map's frame (1 to 128 characters, no control characters), echoed in \
             the answer; null or absent for none.",
        ))
}

/// A validated map: its free space, and what the answer says of it.
#[derive(Debug, Clone, PartialEq)]
pub struct MapInput {
    pub space: FreeSpace,
    pub notes: MapNotesDoc,
}

/// What became of a map on its way to a free space; in every answer that takes a map.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct MapNotesDoc {
    /// The map's `frame`, as given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame: Option<String>,
    /// Holes that touched or overlapped each other or their boundary, and what they were merged
    /// into (the free space is the boundary's area less the union of the holes).
    #[serde(default)]
    pub merged: Vec<MergedDoc>,
    /// How an occupancy grid or a MAPF grid was read.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grid: Option<crate::map::grid::GridNotesDoc>,
    /// The map's bounding box as read (coordinates rounded to 1 µm).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extent: Option<ExtentDoc>,
    /// The area of the free space used (m², rounded to 10⁻⁶ m²).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub free_area: Option<f64>,
    /// What the client may not have expected of the map, each with a stable `code`: a grid too
    /// small or too large for a robot's map (is the resolution right?), an outline simplified,
    /// free regions ignored, obstacles removed or merged, cells separated at corners. Empty when
    /// the map was read as given.
    #[serde(default)]
    pub warnings: Vec<MapWarningDoc>,
}

/// Rings of the map as given that became one hole, or part of the boundary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct MergedDoc {
    pub into: MergedInto,
    /// Pointers to the rings merged (the boundary's first when `into` is `boundary`).
    pub rings: Vec<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum MergedInto {
    /// Holes touching or overlapping the boundary became part of the free space's outline.
    Boundary,
    /// Holes touching or overlapping each other became one hole.
    Hole,
}

/// The longest `frame` (characters).
pub const MAX_FRAME_CHARS: usize = 128;

/// The frame's name, checked: non-empty, at most [`MAX_FRAME_CHARS`], no control characters.
fn frame(doc: &MapDoc, at: &str, errs: &mut Errors) -> Option<String> {
    let f = doc.frame()?;
    let n = f.chars().count();
    if n == 0 || n > MAX_FRAME_CHARS || f.chars().any(char::is_control) {
        errs.push(
            C::OutOfRange,
            at,
            format!(
                "a frame is a name of 1 to {MAX_FRAME_CHARS} characters without control characters, got {n}"
            ),
        );
        return None;
    }
    Some(f.to_string())
}

/// Validates a map; `base` is its JSON pointer in the request (e.g. `/map`). A grid's free
/// component is chosen by `pick`; a plan's start or goal not in it is refused under `request`
/// (the pointer of the request holding them, `""`).
/// Polls `cancel` while reading a grid (a polygonal map's validation is bounded by its limits).
pub fn validate_map(
    doc: &MapDoc,
    limits: &Limits,
    base: &str,
    pick: Pick,
    request: &str,
    cancel: &Cancel,
) -> Result<Result<MapInput, Invalid>, Cancelled> {
    let mut errs = Errors::default();
    let frame = frame(doc, &ptr(base, "frame"), &mut errs);
    let kind = match doc {
        MapDoc::Grid(_) => MapKind::OccupancyGrid,
        MapDoc::Mapf(_) => MapKind::Mapf,
        _ => MapKind::Polygons,
    };
    let read = match doc {
        MapDoc::Grid(g) => {
            if let Err(e) = errs.check() {
                return Ok(Err(e));
            }
            crate::map::grid::validate_grid(
                &g.occupancy_grid,
                limits,
                &ptr(base, "occupancy_grid"),
                pick,
                request,
                cancel,
            )?
        }
        MapDoc::Mapf(g) => {
            if let Err(e) = errs.check() {
                return Ok(Err(e));
            }
            crate::mapf::validate_mapf(&g.mapf, limits, &ptr(base, "mapf"), pick, request, cancel)?
        }
        _ => {
            return Ok(errs
                .check()
                .and_then(|()| validate_polygons(doc, limits, base, frame))
                .map(|m| MapInput {
                    notes: notes::echo(m.notes, &m.space, kind),
                    space: m.space,
                }))
        }
    };
    Ok(read.map(|(space, grid)| {
        let notes = MapNotesDoc {
            frame,
            grid: Some(grid),
            ..MapNotesDoc::default()
        };
        MapInput {
            notes: notes::echo(notes, &space, kind),
            space,
        }
    }))
}
