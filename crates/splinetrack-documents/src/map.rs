//! Polygonal maps on the wire: a GeoJSON Polygon, MultiPolygon or Feature holding one, or
//! `{"boundary": ring, "holes": [ring, …]}`; and their validation into a [`FreeSpace`], every defect
//! with a JSON pointer into the map's coordinates.

use nalgebra::Vector2;
use serde::de::Error as _;
use serde::{Deserialize, Deserializer, Serialize};
use utoipa::ToSchema;

use splinetrack_core::error::{ptr, ErrorCode as C, Errors, Invalid};
use splinetrack_core::geometry::{FreeSpace, MapDefect, RingId};
use splinetrack_core::Limits;

/// Coordinates beyond this magnitude (m) are refused.
pub const MAX_COORDINATE: f64 = 1e12;

/// A 2-D free space: polygons with holes (obstacles). Rings are lists of `[x, y]` positions in
/// either orientation; a closing position equal to the first may be given (GeoJSON) or not.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
#[serde(untagged)]
pub enum MapDoc {
    GeoJson(GeoJsonDoc),
    Rings(RingsDoc),
}

/// `{"boundary": ring, "holes": [ring, …]}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RingsDoc {
    pub boundary: Vec<Vec<f64>>,
    #[serde(default)]
    pub holes: Vec<Vec<Vec<f64>>>,
}

/// A GeoJSON (RFC 7946) geometry or feature; other members (`bbox`, `properties`, …) are ignored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(tag = "type")]
pub enum GeoJsonDoc {
    /// `coordinates`: the boundary ring, then the holes.
    Polygon { coordinates: Vec<Vec<Vec<f64>>> },
    /// `coordinates`: polygons, each as for `Polygon`.
    MultiPolygon {
        coordinates: Vec<Vec<Vec<Vec<f64>>>>,
    },
    /// A feature whose geometry is a Polygon or a MultiPolygon.
    Feature { geometry: GeometryDoc },
}

/// The geometry of a GeoJSON feature.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(tag = "type")]
pub enum GeometryDoc {
    Polygon {
        coordinates: Vec<Vec<Vec<f64>>>,
    },
    MultiPolygon {
        coordinates: Vec<Vec<Vec<Vec<f64>>>>,
    },
}

impl MapDoc {
    /// Positions over all rings, as given (closing positions included): the size validation and
    /// decomposition work scale with.
    pub fn vertex_count(&self) -> usize {
        let rings = |rs: &[Vec<Vec<f64>>]| rs.iter().map(Vec::len).sum::<usize>();
        let polygons = |ps: &[Vec<Vec<Vec<f64>>>]| ps.iter().map(|p| rings(p)).sum::<usize>();
        match self {
            MapDoc::Rings(r) => r.boundary.len() + rings(&r.holes),
            MapDoc::GeoJson(GeoJsonDoc::Polygon { coordinates })
            | MapDoc::GeoJson(GeoJsonDoc::Feature {
                geometry: GeometryDoc::Polygon { coordinates },
            }) => rings(coordinates),
            MapDoc::GeoJson(GeoJsonDoc::MultiPolygon { coordinates })
            | MapDoc::GeoJson(GeoJsonDoc::Feature {
                geometry: GeometryDoc::MultiPolygon { coordinates },
            }) => polygons(coordinates),
        }
    }
}

impl<'de> Deserialize<'de> for MapDoc {
    /// Chooses the form by its keys (`type`: GeoJSON, `boundary`: rings) and reads the chosen form
    /// with path tracking, so that an error names the field it concerns (`at coordinates[0][3]: …`)
    /// rather than "no variant matched".
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = serde_json::Value::deserialize(d)?;
        if v.get("type").is_some() {
            geojson(&v, "")
                .map(MapDoc::GeoJson)
                .map_err(D::Error::custom)
        } else if v.get("boundary").is_some() {
            read(&v, "").map(MapDoc::Rings).map_err(D::Error::custom)
        } else {
            Err(D::Error::custom(
                "a map is a GeoJSON Polygon, MultiPolygon or Feature holding one, or {\"boundary\": ring, \"holes\": [ring, …]}",
            ))
        }
    }
}

#[derive(Deserialize)]
struct Coordinates<T> {
    coordinates: T,
}

/// `T` from `v`, an error saying where (`prefix` names `v`'s place, e.g. `geometry.`).
fn read<T: serde::de::DeserializeOwned>(v: &serde_json::Value, prefix: &str) -> Result<T, String> {
    serde_path_to_error::deserialize(v).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        if path == "." {
            format!("{inner}")
        } else {
            format!("at {prefix}{path}: {inner}")
        }
    })
}

fn geojson(v: &serde_json::Value, prefix: &str) -> Result<GeoJsonDoc, String> {
    match v.get("type").and_then(serde_json::Value::as_str) {
        Some("Polygon") => read::<Coordinates<_>>(v, prefix)
            .map(|c| GeoJsonDoc::Polygon { coordinates: c.coordinates }),
        Some("MultiPolygon") => read::<Coordinates<_>>(v, prefix)
            .map(|c| GeoJsonDoc::MultiPolygon { coordinates: c.coordinates }),
        Some("Feature") if prefix.is_empty() => {
            let g = v.get("geometry").ok_or("a GeoJSON Feature needs a `geometry`")?;
            Ok(GeoJsonDoc::Feature {
                geometry: match geojson(g, "geometry.")? {
                    GeoJsonDoc::Polygon { coordinates } => GeometryDoc::Polygon { coordinates },
                    GeoJsonDoc::MultiPolygon { coordinates } => {
                        GeometryDoc::MultiPolygon { coordinates }
                    }
                    GeoJsonDoc::Feature { .. } => {
                        return Err("a Feature's geometry must be a Polygon or a MultiPolygon".into())
                    }
                },
            })
        }
        Some(other) => Err(format!(
            "at {prefix}type: unsupported GeoJSON type `{other}`: a map is a Polygon, a MultiPolygon or a Feature holding one"
        )),
        None => Err(format!("at {prefix}type: a GeoJSON type is a string")),
    }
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
        MapDoc::GeoJson(GeoJsonDoc::Polygon { coordinates }) => {
            let at = ptr(base, "coordinates");
            (vec![polygon(coordinates, at.clone())], at)
        }
        MapDoc::GeoJson(GeoJsonDoc::MultiPolygon { coordinates }) => {
            let at = ptr(base, "coordinates");
            (multi(coordinates, at.clone()), at)
        }
        MapDoc::GeoJson(GeoJsonDoc::Feature { geometry }) => {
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

/// Validates a map; `base` is its JSON pointer in the request (e.g. `/map`).
pub fn validate_map(doc: &MapDoc, limits: &Limits, base: &str) -> Result<FreeSpace, Invalid> {
    let mut errs = Errors::default();
    let (polygons, list_at) = rings(doc, base);
    if polygons.is_empty() {
        errs.push(C::TooSmall, &list_at, "a map needs at least one polygon");
        errs.check()?;
    }
    if polygons.len() > limits.max_map_polygons {
        errs.push(
            C::TooLarge,
            &list_at,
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
            &list_at,
            format!("{holes} holes exceed the limit of {}", limits.max_map_holes),
        );
    }
    let vertices: usize = polygons.iter().flatten().map(|r| r.coordinates.len()).sum();
    if vertices > limits.max_map_vertices {
        errs.push(
            C::TooLarge,
            &list_at,
            format!(
                "{vertices} vertices exceed the limit of {}",
                limits.max_map_vertices
            ),
        );
    }
    errs.check()?;
    // positions, without exact repeats of their predecessor (GeoJSON's closing position among them);
    // `kept[p][r][i]` is the index of the i-th kept position in the ring as given
    let mut points: Vec<Vec<Vec<Vector2<f64>>>> = Vec::with_capacity(polygons.len());
    let mut kept: Vec<Vec<Vec<usize>>> = Vec::with_capacity(polygons.len());
    for (p, rs) in polygons.iter().enumerate() {
        if rs.is_empty() {
            errs.push(
                C::TooSmall,
                ptr(&list_at, p),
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
    FreeSpace::new(points).map_err(|defects| {
        let mut errs = Errors::default();
        for d in defects {
            report(&d, &polygons, &kept, base, &mut errs);
        }
        errs.check().err().unwrap_or_else(|| {
            Invalid::one(C::OutOfRange, base, "the map is not a valid free space")
        })
    })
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
        if !(x.is_finite() && y.is_finite()) {
            for (k, v) in [x, y].into_iter().enumerate() {
                errs.finite(v, &ptr(&at(i), k));
            }
            continue;
        }
        if x.abs() > MAX_COORDINATE || y.abs() > MAX_COORDINATE {
            errs.push(
                C::OutOfRange,
                at(i),
                format!("coordinates beyond ±{MAX_COORDINATE:e} m are not supported"),
            );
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

fn report(
    d: &MapDefect,
    polygons: &[Vec<RingSource<'_>>],
    kept: &[Vec<Vec<usize>>],
    base: &str,
    errs: &mut Errors,
) {
    let n = polygons.len();
    let ring_at = |id: RingId| {
        polygons
            .get(id.polygon)
            .and_then(|rs| rs.get(id.ring))
            .map_or_else(|| base.to_string(), |r| r.pointer.clone())
    };
    let source = |id: RingId, v: usize| {
        kept.get(id.polygon)
            .and_then(|rs| rs.get(id.ring))
            .and_then(|k| k.get(v))
            .copied()
            .unwrap_or(v)
    };
    let vertex_at = |id: RingId, v: usize| ptr(&ring_at(id), source(id, v));
    match *d {
        MapDefect::TooFewVertices { ring, count } => errs.push(
            C::TooSmall,
            ring_at(ring),
            format!("a ring needs at least 3 distinct vertices, got {count}"),
        ),
        MapDefect::RepeatedVertex {
            ring,
            vertex,
            previous,
        } => errs.push(
            C::RepeatedVertex,
            vertex_at(ring, vertex),
            format!(
                "vertex {} (nearly) repeats vertex {} of {}",
                source(ring, vertex),
                source(ring, previous),
                describe(ring, n)
            ),
        ),
        MapDefect::ZeroArea { ring } => errs.push(
            C::Degenerate,
            ring_at(ring),
            format!("{} has zero area", describe(ring, n)),
        ),
        MapDefect::Spike { ring, vertex } => errs.push(
            C::Degenerate,
            vertex_at(ring, vertex),
            format!(
                "{} folds back on itself at vertex {} (its two edges there overlap)",
                describe(ring, n),
                source(ring, vertex)
            ),
        ),
        MapDefect::SelfIntersecting {
            ring,
            edges: (a, b),
            vertex,
        } => errs.push(
            C::SelfIntersecting,
            vertex_at(ring, vertex),
            format!(
                "{} crosses or touches itself: its edges from vertex {} and from vertex {} meet",
                describe(ring, n),
                source(ring, a),
                source(ring, b)
            ),
        ),
        MapDefect::RingsIntersect {
            a,
            edge_a,
            b,
            edge_b,
            vertex,
        } => errs.push(
            C::RingsIntersect,
            vertex_at(b, vertex),
            format!(
                "{} (edge from vertex {}) crosses or touches {} (edge from vertex {}); rings must keep apart",
                describe(b, n),
                source(b, edge_b),
                describe(a, n),
                source(a, edge_a)
            ),
        ),
        MapDefect::HoleOutside { ring } => errs.push(
            C::HoleOutside,
            ring_at(ring),
            format!(
                "{} lies outside {}",
                describe(ring, n),
                describe(
                    RingId {
                        polygon: ring.polygon,
                        ring: 0
                    },
                    n
                )
            ),
        ),
        MapDefect::Nested { ring, within } => errs.push(
            C::OverlappingRings,
            ring_at(ring),
            if ring.is_hole() {
                format!(
                    "{} lies inside {}: merge them into one hole",
                    describe(ring, n),
                    describe(within, n)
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
            polygon.map_or_else(|| base.to_string(), |p| ring_at(RingId { polygon: p, ring: 0 })),
            "a map needs a polygon with a boundary ring",
        ),
        MapDefect::TooSmallExtent { extent } => errs.push(
            C::Degenerate,
            base,
            format!("the map is only {extent:.3e} m across"),
        ),
    }
}
