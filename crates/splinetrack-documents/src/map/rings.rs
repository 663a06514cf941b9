//! Maps as rings (`{"boundary", "holes"}`, or a GeoJSON polygon's coordinates): each ring's
//! positions checked, the rings merged into a free space, and every defect reported with a JSON
//! pointer into the map's coordinates.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::geojson::geographic_crs;
use super::{
    frame_schema, GeoJsonDoc, GeometryDoc, MapDoc, MapInput, MapNotesDoc, MergedDoc, MergedInto,
};
use crate::bounds::schema::Ring;
use crate::bounds::COORDINATE;
use splinetrack_core::error::{ptr, ErrorCode as C, Errors, Invalid};
use splinetrack_core::geometry::{FreeSpace, MapDefect, MergeInto, RingId};
use splinetrack_core::Limits;

/// `{"boundary": ring, "holes": [ring, …]}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RingsDoc {
    #[schema(value_type = Ring)]
    pub boundary: Vec<Vec<f64>>,
    #[serde(default)]
    #[schema(value_type = Vec<Ring>, max_items = 10000)]
    pub holes: Vec<Vec<Vec<f64>>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = frame_schema)]
    pub frame: Option<String>,
}

/// One ring as given, and where it is.
struct RingSource<'a> {
    coordinates: &'a [Vec<f64>],
    pointer: String,
}

/// Polygons as lists of rings (boundary first), each ring with its pointer.
fn rings<'a>(doc: &'a MapDoc, base: &str) -> (Vec<Vec<RingSource<'a>>>, String) {
    let polygon = |rs: &'a [Vec<Vec<f64>>], at: String| -> Vec<RingSource<'a>> {
        rs.iter()
            .enumerate()
            .map(|(r, c)| RingSource {
                coordinates: c,
                pointer: ptr(&at, r),
            })
            .collect()
    };
    let multi = |ps: &'a [Vec<Vec<Vec<f64>>>], at: String| -> Vec<Vec<RingSource<'a>>> {
        ps.iter()
            .enumerate()
            .map(|(p, rs)| polygon(rs, ptr(&at, p)))
            .collect()
    };
    match doc {
        MapDoc::Rings(r) => {
            let mut out = vec![RingSource {
                coordinates: &r.boundary,
                pointer: ptr(base, "boundary"),
            }];
            let hat = ptr(base, "holes");
            out.extend(r.holes.iter().enumerate().map(|(h, c)| RingSource {
                coordinates: c,
                pointer: ptr(&hat, h),
            }));
            (vec![out], base.to_string())
        }
        MapDoc::GeoJson(GeoJsonDoc::Polygon { coordinates, .. }) => {
            let at = ptr(base, "coordinates");
            (vec![polygon(coordinates, at.clone())], at)
        }
        MapDoc::GeoJson(GeoJsonDoc::MultiPolygon { coordinates, .. }) => {
            let at = ptr(base, "coordinates");
            (multi(coordinates, at.clone()), at)
        }
        // validated by the grids' own paths
        MapDoc::Grid(_) | MapDoc::Mapf(_) => (Vec::new(), base.to_string()),
        MapDoc::GeoJson(GeoJsonDoc::Feature { geometry, .. }) => {
            let at = ptr(&ptr(base, "geometry"), "coordinates");
            match geometry {
                GeometryDoc::Polygon { coordinates } => {
                    (vec![polygon(coordinates, at.clone())], at)
                }
                GeometryDoc::MultiPolygon { coordinates } => (multi(coordinates, at.clone()), at),
            }
        }
    }
}

/// Refuses coordinates that look like longitude and latitude: all within [−180, 180] × [−90, 90]
/// and the whole map under 1 m across (a warehouse in degrees).
fn lon_lat(points: &[Vec<Vec<Vector2<f64>>>], at: &str, errs: &mut Errors) {
    let all: Vec<Vector2<f64>> = points.iter().flatten().flatten().copied().collect();
    if all.is_empty() {
        return;
    }
    let (lo, hi) = all.iter().fold(
        (
            Vector2::repeat(f64::INFINITY),
            Vector2::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), p| (lo.inf(p), hi.sup(p)),
    );
    let degrees = lo.x >= -180.0 && hi.x <= 180.0 && lo.y >= -90.0 && hi.y <= 90.0;
    let extent = (hi - lo).norm();
    if degrees && extent < 1.0 {
        errs.push(
            C::GeographicCoordinates,
            at,
            format!(
                "the map is {extent:.3e} m across with every position within longitude/latitude \
                 range: coordinates are planar metres in the map's own frame, so project \
                 longitude/latitude first (e.g. to UTM or a local tangent plane)"
            ),
        );
    }
}

/// A polygonal map validated, holes that touch merged.
pub(super) fn validate_polygons(
    doc: &MapDoc,
    limits: &Limits,
    base: &str,
    frame: Option<String>,
) -> Result<MapInput, Invalid> {
    check_crs(doc, base)?;
    let (polygons, list_at) = rings(doc, base);
    check_counts(&polygons, &list_at, limits)?;
    let (points, kept) = kept_positions(&polygons, &list_at)?;
    let mut errs = Errors::default();
    lon_lat(&points, &list_at, &mut errs);
    errs.check()?;
    let (space, merges) = FreeSpace::merging(points).map_err(|defects| {
        let mut errs = Errors::default();
        for d in defects {
            report(&d, &polygons, &kept, base, &mut errs);
        }
        errs.check().err().unwrap_or_else(|| {
            Invalid::one(C::OutOfRange, base, "the map is not a valid free space")
        })
    })?;
    let merged = merges
        .iter()
        .map(|m| MergedDoc {
            into: match m.into {
                MergeInto::Boundary => MergedInto::Boundary,
                MergeInto::Hole => MergedInto::Hole,
            },
            rings: m
                .rings
                .iter()
                .filter_map(|&r| polygons.get(m.polygon)?.get(r).map(|s| s.pointer.clone()))
                .collect(),
        })
        .collect();
    Ok(MapInput {
        space,
        notes: MapNotesDoc {
            frame,
            merged,
            ..MapNotesDoc::default()
        },
    })
}

/// Refuses a GeoJSON map whose 2008 `crs` is geographic.
fn check_crs(doc: &MapDoc, base: &str) -> Result<(), Invalid> {
    let mut errs = Errors::default();
    if let MapDoc::GeoJson(
        GeoJsonDoc::Polygon { meta, .. }
        | GeoJsonDoc::MultiPolygon { meta, .. }
        | GeoJsonDoc::Feature { meta, .. },
    ) = doc
    {
        if let Some(name) = meta.crs.as_ref().and_then(geographic_crs) {
            errs.push(
                C::GeographicCoordinates,
                ptr(base, "crs"),
                format!(
                    "the crs `{name}` is geographic (longitude/latitude in degrees): coordinates \
                     are planar metres in the map's own frame, so project them first (e.g. to UTM \
                     or a local tangent plane)"
                ),
            );
        }
    }
    errs.check()
}

/// At least one polygon; polygons, holes and vertices within the limits (all three told).
fn check_counts(
    polygons: &[Vec<RingSource<'_>>],
    list_at: &str,
    limits: &Limits,
) -> Result<(), Invalid> {
    let mut errs = Errors::default();
    if polygons.is_empty() {
        errs.push(C::TooSmall, list_at, "a map needs at least one polygon");
        errs.check()?;
    }
    if polygons.len() > limits.max_map_polygons {
        errs.push(
            C::TooLarge,
            list_at,
            format!(
                "{} polygons exceed the limit of {}",
                polygons.len(),
                limits.max_map_polygons
            ),
        );
    }
    let holes: usize = polygons.iter().map(|p| p.len().saturating_sub(1)).sum();
    if holes > limits.max_map_holes {
        errs.push(
            C::TooLarge,
            list_at,
            format!("{holes} holes exceed the limit of {}", limits.max_map_holes),
        );
    }
    let vertices: usize = polygons.iter().flatten().map(|r| r.coordinates.len()).sum();
    if vertices > limits.max_map_vertices {
        errs.push(
            C::TooLarge,
            list_at,
            format!(
                "{vertices} vertices exceed the limit of {}",
                limits.max_map_vertices
            ),
        );
    }
    errs.check()
}

/// Polygons as rings of positions, the boundary first.
type Polygons = Vec<Vec<Vec<Vector2<f64>>>>;

/// `kept[p][r][i]`: the index in ring `r` of polygon `p`, as given, of its i-th kept position.
type Kept = Vec<Vec<Vec<usize>>>;

/// Every polygon's positions, without exact repeats of their predecessor (GeoJSON's closing
/// position among them), and `kept[p][r][i]`, the index of the i-th kept position in the ring
/// as given.
fn kept_positions(
    polygons: &[Vec<RingSource<'_>>],
    list_at: &str,
) -> Result<(Polygons, Kept), Invalid> {
    let mut errs = Errors::default();
    let mut points: Polygons = Vec::with_capacity(polygons.len());
    let mut kept: Kept = Vec::with_capacity(polygons.len());
    for (p, rs) in polygons.iter().enumerate() {
        if rs.is_empty() {
            errs.push(
                C::TooSmall,
                ptr(list_at, p),
                "a polygon needs a boundary ring",
            );
        }
        let mut pp = Vec::with_capacity(rs.len());
        let mut pk = Vec::with_capacity(rs.len());
        for ring in rs {
            let (pts, idx) = positions(ring, &mut errs);
            pp.push(pts);
            pk.push(idx);
        }
        points.push(pp);
        kept.push(pk);
    }
    errs.check()?;
    Ok((points, kept))
}

fn positions(ring: &RingSource<'_>, errs: &mut Errors) -> (Vec<Vector2<f64>>, Vec<usize>) {
    let mut pts: Vec<Vector2<f64>> = Vec::with_capacity(ring.coordinates.len());
    let mut idx = Vec::with_capacity(ring.coordinates.len());
    // pointers are written only for a position that is refused: a map has up to 10⁵ of them
    let at = |i: usize| ptr(&ring.pointer, i);
    for (i, c) in ring.coordinates.iter().enumerate() {
        if c.len() != 2 {
            errs.push(
                C::DimensionMismatch,
                at(i),
                format!(
                    "a position is [x, y], got {} numbers (altitudes are not supported)",
                    c.len()
                ),
            );
            continue;
        }
        let (x, y) = (c[0], c[1]);
        if !(COORDINATE.contains(x) && COORDINATE.contains(y)) {
            let at = at(i);
            COORDINATE.check(x, "coordinate (m)", &ptr(&at, 0), errs);
            COORDINATE.check(y, "coordinate (m)", &ptr(&at, 1), errs);
            continue;
        }
        let v = Vector2::new(x, y);
        if pts.last() == Some(&v) {
            continue;
        }
        pts.push(v);
        idx.push(i);
    }
    if pts.len() > 1 && pts.first() == pts.last() {
        pts.pop();
        idx.pop();
    }
    (pts, idx)
}

fn describe(id: RingId, polygons: usize) -> String {
    let which = if id.ring == 0 {
        "the boundary".to_string()
    } else {
        format!("hole {}", id.ring - 1)
    };
    if polygons > 1 {
        format!("{which} of polygon {}", id.polygon)
    } else {
        which
    }
}

/// Where the defects of a map's rings are: each ring's pointer, and the index as given of each
/// position kept.
struct Located<'a, 'r> {
    polygons: &'a [Vec<RingSource<'r>>],
    kept: &'a [Vec<Vec<usize>>],
    base: &'a str,
}

impl Located<'_, '_> {
    fn ring_at(&self, id: RingId) -> String {
        self.polygons
            .get(id.polygon)
            .and_then(|rs| rs.get(id.ring))
            .map_or_else(|| self.base.to_string(), |r| r.pointer.clone())
    }

    /// The index as given of kept vertex `v`.
    fn source(&self, id: RingId, v: usize) -> usize {
        self.kept
            .get(id.polygon)
            .and_then(|rs| rs.get(id.ring))
            .and_then(|k| k.get(v))
            .copied()
            .unwrap_or(v)
    }

    fn vertex_at(&self, id: RingId, v: usize) -> String {
        ptr(&self.ring_at(id), self.source(id, v))
    }

    fn describe(&self, id: RingId) -> String {
        describe(id, self.polygons.len())
    }
}

/// One defect of the free space, pointed at in the map as given.
fn report(
    d: &MapDefect,
    polygons: &[Vec<RingSource<'_>>],
    kept: &[Vec<Vec<usize>>],
    base: &str,
    errs: &mut Errors,
) {
    let at = Located {
        polygons,
        kept,
        base,
    };
    match *d {
        MapDefect::TooFewVertices { .. }
        | MapDefect::RepeatedVertex { .. }
        | MapDefect::ZeroArea { .. }
        | MapDefect::Spike { .. }
        | MapDefect::SelfIntersecting { .. } => report_ring(d, &at, errs),
        MapDefect::RingsIntersect {
            a,
            edge_a,
            b,
            edge_b,
            vertex,
        } => errs.push(
            C::RingsIntersect,
            at.vertex_at(b, vertex),
            format!(
                "{} (edge from vertex {}) crosses or touches {} (edge from vertex {}); rings must keep apart",
                at.describe(b),
                at.source(b, edge_b),
                at.describe(a),
                at.source(a, edge_a)
            ),
        ),
        MapDefect::HoleOutside { ring } => errs.push(
            C::HoleOutside,
            at.ring_at(ring),
            format!(
                "{} lies outside {}",
                at.describe(ring),
                at.describe(RingId {
                    polygon: ring.polygon,
                    ring: 0
                })
            ),
        ),
        MapDefect::Nested { ring, within } => errs.push(
            C::OverlappingRings,
            at.ring_at(ring),
            if ring.is_hole() {
                format!(
                    "{} lies inside {}: merge them into one hole",
                    at.describe(ring),
                    at.describe(within)
                )
            } else {
                format!(
                    "polygon {} lies inside polygon {}: polygons of a map must not overlap",
                    ring.polygon, within.polygon
                )
            },
        ),
        MapDefect::Empty { polygon } => errs.push(
            C::TooSmall,
            polygon.map_or_else(
                || base.to_string(),
                |p| at.ring_at(RingId { polygon: p, ring: 0 }),
            ),
            "a map needs a polygon with a boundary ring",
        ),
        MapDefect::TooSmallExtent { extent } => errs.push(
            C::Degenerate,
            base,
            format!("the map is only {extent:.3e} m across"),
        ),
    }
}

/// A defect of one ring by itself; [`report`] passes the others on elsewhere.
fn report_ring(d: &MapDefect, at: &Located<'_, '_>, errs: &mut Errors) {
    match *d {
        MapDefect::TooFewVertices { ring, count } => errs.push(
            C::TooSmall,
            at.ring_at(ring),
            format!("a ring needs at least 3 distinct vertices, got {count}"),
        ),
        MapDefect::RepeatedVertex {
            ring,
            vertex,
            previous,
        } => errs.push(
            C::RepeatedVertex,
            at.vertex_at(ring, vertex),
            format!(
                "vertex {} (nearly) repeats vertex {} of {}",
                at.source(ring, vertex),
                at.source(ring, previous),
                at.describe(ring)
            ),
        ),
        MapDefect::ZeroArea { ring } => errs.push(
            C::Degenerate,
            at.ring_at(ring),
            format!("{} has zero area", at.describe(ring)),
        ),
        MapDefect::Spike { ring, vertex } => errs.push(
            C::Degenerate,
            at.vertex_at(ring, vertex),
            format!(
                "{} folds back on itself at vertex {} (its two edges there overlap)",
                at.describe(ring),
                at.source(ring, vertex)
            ),
        ),
        MapDefect::SelfIntersecting {
            ring,
            edges: (a, b),
            vertex,
        } => errs.push(
            C::SelfIntersecting,
            at.vertex_at(ring, vertex),
            format!(
                "{} crosses or touches itself: its edges from vertex {} and from vertex {} meet",
                at.describe(ring),
                at.source(ring, a),
                at.source(ring, b)
            ),
        ),
        // defects between rings, and of the map as a whole: `report`'s
        _ => {}
    }
}
