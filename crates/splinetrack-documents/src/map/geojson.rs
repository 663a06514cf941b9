//! Polygonal maps on the wire: a GeoJSON Polygon, MultiPolygon or Feature holding one, or
//! `{"boundary": ring, "holes": [ring, …]}`; and their validation into a [`FreeSpace`], every defect
//! with a JSON pointer into the map's coordinates.

use std::borrow::Cow;
use std::fmt;

use nalgebra::Vector2;
use serde::de::{self, DeserializeSeed, MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize};
use utoipa::openapi::schema::{
    AdditionalProperties, AnyOfBuilder, ArrayBuilder, ObjectBuilder, OneOfBuilder, Schema,
    SchemaFormat, Type,
};
use utoipa::openapi::{KnownFormat, Ref, RefOr};
use utoipa::ToSchema;

use crate::bounds::schema::{PolygonRings, Ring};
use crate::bounds::COORDINATE;
use crate::map::grid::OccupancyGridDoc;
use crate::mapf::MapfGridDoc;
use splinetrack_core::cancel::{Cancel, Cancelled};
use splinetrack_core::error::{ptr, ErrorCode as C, Errors, Invalid};
use splinetrack_core::geometry::{FreeSpace, MapDefect, MergeInto, Pick, RingId};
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

/// `{"mapf": {"text", "cell_size"}, "frame"?}`: a MAPF benchmark grid (MovingAI's `.map`, or the
/// 0/1 matrix form), its bottom-left corner at the origin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct MapfMapDoc {
    pub mapf: MapfGridDoc,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = frame_schema)]
    pub frame: Option<String>,
}

/// `{"occupancy_grid": {…}, "frame"?}`: a ROS map_server map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GridMapDoc {
    pub occupancy_grid: OccupancyGridDoc,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(schema_with = frame_schema)]
    pub frame: Option<String>,
}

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

/// A GeoJSON (RFC 7946) geometry or feature. Besides the members read here, `bbox`, and a
/// Feature's `properties` and `id`, are allowed and ignored; other members are refused.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "type")]
pub enum GeoJsonDoc {
    /// `coordinates`: the boundary ring, then the holes.
    Polygon {
        coordinates: Vec<Vec<Vec<f64>>>,
        #[serde(flatten)]
        meta: GeoJsonMeta,
    },
    /// `coordinates`: polygons, each as for `Polygon`.
    MultiPolygon {
        coordinates: Vec<Vec<Vec<Vec<f64>>>>,
        #[serde(flatten)]
        meta: GeoJsonMeta,
    },
    /// A feature whose geometry is a Polygon or a MultiPolygon.
    Feature {
        geometry: GeometryDoc,
        #[serde(flatten)]
        meta: GeoJsonMeta,
    },
}

/// The members of a GeoJSON map about its frame: `frame` (echoed) and the 2008 GeoJSON `crs`
/// (a geographic one is refused: coordinates are planar metres).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct GeoJsonMeta {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crs: Option<serde_json::Value>,
}

/// The geometry of a GeoJSON feature.
#[derive(Debug, Clone, PartialEq, Serialize)]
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

    /// The cost of validating the map: its vertices, or a grid's pixels as its image's bytes.
    pub fn validation_cost(&self) -> u64 {
        match self {
            MapDoc::Grid(g) => g.occupancy_grid.image.len() as u64,
            MapDoc::Mapf(g) => g.mapf.text.len() as u64,
            other => other.vertex_count() as u64,
        }
    }
}

// ---- reading: one pass over the members, in any order, each read through the caller's
// deserializer (strict, with path tracking), so that an error points at the member it concerns

/// The members a map object may have, over its three forms.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Member {
    Type,
    Coordinates,
    Geometry,
    Bbox,
    Properties,
    Id,
    Boundary,
    Holes,
    Frame,
    Crs,
    OccupancyGrid,
    Mapf,
}

const MAP_MEMBERS: &[&str] = &[
    "type",
    "coordinates",
    "geometry",
    "bbox",
    "properties",
    "id",
    "boundary",
    "holes",
    "frame",
    "crs",
    "occupancy_grid",
    "mapf",
];
const GEOMETRY_MEMBERS: &[&str] = &["type", "coordinates", "bbox"];

impl Member {
    const ALL: [Member; 12] = [
        Member::Type,
        Member::Coordinates,
        Member::Geometry,
        Member::Bbox,
        Member::Properties,
        Member::Id,
        Member::Boundary,
        Member::Holes,
        Member::Frame,
        Member::Crs,
        Member::OccupancyGrid,
        Member::Mapf,
    ];

    fn name(self) -> &'static str {
        match self {
            Member::Type => "type",
            Member::Coordinates => "coordinates",
            Member::Geometry => "geometry",
            Member::Bbox => "bbox",
            Member::Properties => "properties",
            Member::Id => "id",
            Member::Boundary => "boundary",
            Member::Holes => "holes",
            Member::Frame => "frame",
            Member::Crs => "crs",
            Member::OccupancyGrid => "occupancy_grid",
            Member::Mapf => "mapf",
        }
    }
}

/// Which objects a visitor reads: a map (any form), or a feature's geometry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Form {
    Map,
    Geometry,
}

impl Form {
    fn members(self) -> &'static [&'static str] {
        match self {
            Form::Map => MAP_MEMBERS,
            Form::Geometry => GEOMETRY_MEMBERS,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Polygon,
    MultiPolygon,
    Feature,
}

/// GeoJSON coordinates read before their type may be known (members come in any order): nested
/// lists of numbers, every number at the same depth, 3 for a Polygon (rings of positions of
/// numbers) and 4 for a MultiPolygon. Each shape error is found, and pointed at, where it is.
enum Nested {
    Number(f64),
    List(Vec<Nested>),
}

/// The depth of a Polygon's numbers; a MultiPolygon's are one deeper.
const POLYGON_DEPTH: usize = 3;

struct NestedSeed<'a> {
    level: usize,
    /// The depth of the numbers: the type's when known, else the first number's.
    depth: &'a std::cell::Cell<Option<usize>>,
}

impl<'de> DeserializeSeed<'de> for NestedSeed<'_> {
    type Value = Nested;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Nested, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for NestedSeed<'_> {
    type Value = Nested;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.depth.get() {
            Some(d) if self.level == d => f.write_str("a number (a coordinate)"),
            Some(_) => f.write_str("a list (GeoJSON coordinates nest lists down to [x, y])"),
            None if self.level < POLYGON_DEPTH => {
                f.write_str("a list (GeoJSON coordinates nest lists down to [x, y])")
            }
            None => f.write_str("a list or a number (GeoJSON coordinates)"),
        }
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Nested, E> {
        match self.depth.get() {
            Some(d) if d == self.level => Ok(Nested::Number(v)),
            None if (POLYGON_DEPTH..=POLYGON_DEPTH + 1).contains(&self.level) => {
                self.depth.set(Some(self.level));
                Ok(Nested::Number(v))
            }
            _ => Err(E::invalid_type(de::Unexpected::Float(v), &self)),
        }
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Nested, E> {
        self.visit_f64(v as f64)
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Nested, E> {
        self.visit_f64(v as f64)
    }

    fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<Nested, A::Error> {
        let deepest = self.depth.get().unwrap_or(POLYGON_DEPTH + 1);
        if self.level >= deepest {
            return Err(de::Error::invalid_type(de::Unexpected::Seq, &self));
        }
        let mut items = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(4096));
        while let Some(item) = seq.next_element_seed(NestedSeed {
            level: self.level + 1,
            depth: self.depth,
        })? {
            items.push(item);
        }
        Ok(Nested::List(items))
    }
}

/// Coordinates as read, with the depth of their numbers (`None`: no number, only empty lists).
struct Coordinates {
    lists: Vec<Nested>,
    depth: Option<usize>,
}

/// Reads `coordinates`, expecting the depth of `kind` when it is known.
struct CoordinatesSeed(Option<Kind>);

impl<'de> DeserializeSeed<'de> for CoordinatesSeed {
    type Value = Coordinates;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Coordinates, D::Error> {
        let depth = std::cell::Cell::new(match self.0 {
            Some(Kind::Polygon) => Some(POLYGON_DEPTH),
            Some(Kind::MultiPolygon) => Some(POLYGON_DEPTH + 1),
            _ => None,
        });
        let lists = match (NestedSeed {
            level: 0,
            depth: &depth,
        })
        .deserialize(d)?
        {
            Nested::List(lists) => lists,
            // a number at level 0 is refused by the seed
            Nested::Number(_) => Vec::new(),
        };
        Ok(Coordinates {
            lists,
            depth: depth.get(),
        })
    }
}

fn numbers(n: Nested) -> Vec<f64> {
    match n {
        Nested::List(items) => items
            .into_iter()
            .filter_map(|i| match i {
                Nested::Number(v) => Some(v),
                Nested::List(_) => None,
            })
            .collect(),
        Nested::Number(v) => vec![v],
    }
}

fn lists<T>(n: Nested, each: fn(Nested) -> T) -> Vec<T> {
    match n {
        Nested::List(items) => items.into_iter().map(each).collect(),
        Nested::Number(_) => Vec::new(),
    }
}

fn ring(n: Nested) -> Vec<Vec<f64>> {
    lists(n, numbers)
}

fn polygon(n: Nested) -> Vec<Vec<Vec<f64>>> {
    lists(n, ring)
}

/// A member's name, refused unless the form has it.
struct MemberSeed(Form);

impl<'de> DeserializeSeed<'de> for MemberSeed {
    type Value = Member;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Member, D::Error> {
        d.deserialize_identifier(self)
    }
}

impl Visitor<'_> for MemberSeed {
    type Value = Member;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a member of a map")
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Member, E> {
        let members = self.0.members();
        Member::ALL
            .into_iter()
            .find(|m| m.name() == v && members.contains(&v))
            .ok_or_else(|| E::unknown_field(v, members))
    }
}

/// The value of `type`.
struct KindSeed(Form);

impl<'de> DeserializeSeed<'de> for KindSeed {
    type Value = Kind;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Kind, D::Error> {
        d.deserialize_str(self)
    }
}

impl Visitor<'_> for KindSeed {
    type Value = Kind;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a GeoJSON type (a string)")
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Kind, E> {
        match (v, self.0) {
            ("Polygon", _) => Ok(Kind::Polygon),
            ("MultiPolygon", _) => Ok(Kind::MultiPolygon),
            ("Feature", Form::Map) => Ok(Kind::Feature),
            (other, Form::Map) => Err(E::custom(format!(
                "unsupported GeoJSON type `{other}`: a map is a Polygon, a MultiPolygon or a Feature holding one"
            ))),
            (other, Form::Geometry) => Err(E::custom(format!(
                "unsupported GeoJSON type `{other}`: a Feature's geometry must be a Polygon or a MultiPolygon"
            ))),
        }
    }
}

/// A GeoJSON feature's `id`: a string or a number.
struct IdSeed;

impl<'de> DeserializeSeed<'de> for IdSeed {
    type Value = ();

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_any(self)
    }
}

impl Visitor<'_> for IdSeed {
    type Value = ();

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a feature id (a string or a number)")
    }

    fn visit_str<E: de::Error>(self, _: &str) -> Result<(), E> {
        Ok(())
    }

    fn visit_u64<E: de::Error>(self, _: u64) -> Result<(), E> {
        Ok(())
    }

    fn visit_i64<E: de::Error>(self, _: i64) -> Result<(), E> {
        Ok(())
    }

    fn visit_f64<E: de::Error>(self, _: f64) -> Result<(), E> {
        Ok(())
    }
}

/// The members of one object, read in any order.
#[derive(Default)]
struct Members {
    kind: Option<Kind>,
    coordinates: Option<Coordinates>,
    geometry: Option<GeometryDoc>,
    boundary: Option<Vec<Vec<f64>>>,
    holes: Option<Vec<Vec<Vec<f64>>>>,
    frame: Option<String>,
    crs: Option<serde_json::Value>,
    grid: Option<OccupancyGridDoc>,
    mapf: Option<MapfGridDoc>,
    present: Vec<Member>,
}

struct MembersVisitor(Form);

impl<'de> Visitor<'de> for MembersVisitor {
    type Value = Members;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Form::Map => f.write_str(
                "a map: a GeoJSON Polygon, MultiPolygon or Feature holding one, or {\"boundary\": ring, \"holes\": [ring, …]}",
            ),
            Form::Geometry => f.write_str("a GeoJSON Polygon or MultiPolygon"),
        }
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Members, A::Error> {
        let mut m = Members::default();
        while let Some(member) = map.next_key_seed(MemberSeed(self.0))? {
            if m.present.contains(&member) {
                return Err(de::Error::duplicate_field(member.name()));
            }
            m.present.push(member);
            match member {
                Member::Type => m.kind = Some(map.next_value_seed(KindSeed(self.0))?),
                Member::Coordinates => {
                    m.coordinates = Some(map.next_value_seed(CoordinatesSeed(m.kind))?)
                }
                Member::Geometry => m.geometry = Some(map.next_value()?),
                Member::Bbox => {
                    map.next_value::<Vec<f64>>()?;
                }
                Member::Properties => {
                    map.next_value::<Option<serde_json::Map<String, serde_json::Value>>>()?;
                }
                Member::Id => map.next_value_seed(IdSeed)?,
                Member::Boundary => m.boundary = Some(map.next_value()?),
                Member::Holes => m.holes = Some(map.next_value()?),
                // null is no frame, as for every optional member
                Member::Frame => m.frame = map.next_value::<Option<String>>()?,
                // an object, or null for none: anything else is not of the document's shape
                Member::Crs => {
                    m.crs = map
                        .next_value::<Option<serde_json::Map<String, serde_json::Value>>>()?
                        .map(serde_json::Value::Object)
                }
                Member::OccupancyGrid => m.grid = Some(map.next_value()?),
                Member::Mapf => m.mapf = Some(map.next_value()?),
            }
        }
        Ok(m)
    }
}

impl Members {
    /// The one member of `allowed`'s complement that is present, as an error.
    fn refuse_others<E: de::Error>(&self, allowed: &[Member], form: &str) -> Result<(), E> {
        match self.present.iter().find(|m| !allowed.contains(m)) {
            Some(m) => Err(E::custom(format!(
                "`{}` is not a member of {form}",
                m.name()
            ))),
            None => Ok(()),
        }
    }

    /// The coordinates of a `kind` with numbers at `depth`.
    fn coordinates<E: de::Error>(
        c: Option<Coordinates>,
        kind: &str,
        depth: usize,
    ) -> Result<Vec<Nested>, E> {
        let c = c.ok_or_else(|| E::custom(format!("a GeoJSON {kind} needs `coordinates`")))?;
        match c.depth {
            Some(d) if d != depth => Err(E::custom(format!(
                "the coordinates of a GeoJSON {kind} nest {depth} levels of lists, these {d} \
                 (a Polygon's are rings of [x, y] positions, a MultiPolygon's polygons of them)"
            ))),
            _ => Ok(c.lists),
        }
    }

    fn geometry<E: de::Error>(self) -> Result<GeometryDoc, E> {
        const GEOMETRY: &[Member] = &[Member::Type, Member::Coordinates, Member::Bbox];
        match self.kind {
            Some(Kind::Polygon) => {
                self.refuse_others(GEOMETRY, "a GeoJSON Polygon")?;
                let c = Self::coordinates(self.coordinates, "Polygon", POLYGON_DEPTH)?;
                Ok(GeometryDoc::Polygon {
                    coordinates: c.into_iter().map(ring).collect(),
                })
            }
            Some(Kind::MultiPolygon) => {
                self.refuse_others(GEOMETRY, "a GeoJSON MultiPolygon")?;
                let c = Self::coordinates(self.coordinates, "MultiPolygon", POLYGON_DEPTH + 1)?;
                Ok(GeometryDoc::MultiPolygon {
                    coordinates: c.into_iter().map(polygon).collect(),
                })
            }
            _ => Err(E::custom("a GeoJSON geometry needs `type`")),
        }
    }

    fn geojson<E: de::Error>(mut self) -> Result<GeoJsonDoc, E> {
        let meta = GeoJsonMeta {
            frame: self.frame.take(),
            crs: self.crs.take(),
        };
        self.present
            .retain(|m| !matches!(m, Member::Frame | Member::Crs));
        match self.kind {
            Some(Kind::Feature) => {
                self.refuse_others(
                    &[
                        Member::Type,
                        Member::Geometry,
                        Member::Properties,
                        Member::Id,
                        Member::Bbox,
                    ],
                    "a GeoJSON Feature",
                )?;
                let geometry = self
                    .geometry
                    .ok_or_else(|| E::custom("a GeoJSON Feature needs a `geometry`"))?;
                Ok(GeoJsonDoc::Feature { geometry, meta })
            }
            _ => Ok(match self.geometry()? {
                GeometryDoc::Polygon { coordinates } => GeoJsonDoc::Polygon { coordinates, meta },
                GeometryDoc::MultiPolygon { coordinates } => {
                    GeoJsonDoc::MultiPolygon { coordinates, meta }
                }
            }),
        }
    }

    fn map<E: de::Error>(mut self) -> Result<MapDoc, E> {
        if self.kind.is_some() {
            return self.geojson().map(MapDoc::GeoJson);
        }
        if let Some(occupancy_grid) = self.grid.take() {
            self.refuse_others(
                &[Member::OccupancyGrid, Member::Frame],
                "a map of an occupancy grid (`occupancy_grid`, `frame`)",
            )?;
            return Ok(MapDoc::Grid(GridMapDoc {
                occupancy_grid,
                frame: self.frame,
            }));
        }
        if let Some(mapf) = self.mapf.take() {
            self.refuse_others(
                &[Member::Mapf, Member::Frame],
                "a map of a MAPF grid (`mapf`, `frame`)",
            )?;
            return Ok(MapDoc::Mapf(MapfMapDoc {
                mapf,
                frame: self.frame,
            }));
        }
        if self.boundary.is_none() {
            return Err(E::custom(
                "a map is a GeoJSON Polygon, MultiPolygon or Feature holding one (with `type`), {\"boundary\": ring, \"holes\": [ring, …]}, {\"occupancy_grid\": …}, or {\"mapf\": …}",
            ));
        }
        self.refuse_others(
            &[Member::Boundary, Member::Holes, Member::Frame],
            "a map of rings (`boundary`, `holes`, `frame`)",
        )?;
        Ok(MapDoc::Rings(RingsDoc {
            boundary: self.boundary.unwrap_or_default(),
            holes: self.holes.unwrap_or_default(),
            frame: self.frame,
        }))
    }
}

impl<'de> Deserialize<'de> for MapDoc {
    /// Reads the members in any order and chooses the form by them (`type`: GeoJSON, `boundary`:
    /// rings); an error names the member it concerns.
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_map(MembersVisitor(Form::Map))?.map()
    }
}

impl<'de> Deserialize<'de> for GeoJsonDoc {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let m = d.deserialize_map(MembersVisitor(Form::Map))?;
        m.refuse_others(
            &[
                Member::Type,
                Member::Coordinates,
                Member::Geometry,
                Member::Properties,
                Member::Id,
                Member::Bbox,
                Member::Frame,
                Member::Crs,
            ],
            "a GeoJSON object",
        )?;
        m.geojson()
    }
}

impl<'de> Deserialize<'de> for GeometryDoc {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_map(MembersVisitor(Form::Geometry))?
            .geometry()
    }
}

// ---- the schemas, by hand: a derived schema of a tagged enum has neither the allowed foreign
// members nor `additionalProperties: false`

fn kind_schema(name: &str) -> ObjectBuilder {
    ObjectBuilder::new()
        .schema_type(Type::String)
        .enum_values(Some([name]))
}

fn bbox_schema() -> ArrayBuilder {
    ArrayBuilder::new()
        .items(
            ObjectBuilder::new()
                .schema_type(Type::Number)
                .format(Some(SchemaFormat::KnownFormat(KnownFormat::Double))),
        )
        .description(Some("The bounding box (RFC 7946 §5); ignored."))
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

/// The name of [`free_object`]'s schema among the document's components.
pub const FREE_OBJECT: &str = "FreeObject";

/// Any JSON object: the schema behind GeoJSON's free-form members.
pub fn free_object() -> RefOr<Schema> {
    ObjectBuilder::new()
        .schema_type(Type::Object)
        .additional_properties(Some(AdditionalProperties::FreeForm(true)))
        .description(Some("Any JSON object."))
        .into()
}

/// A free-form object or null, as `anyOf` of the named [`free_object`] and `null`: client
/// generators refuse the equivalent `"type": ["object", "null"]` without properties.
fn nullable_free_object(description: &str) -> AnyOfBuilder {
    AnyOfBuilder::new()
        .item(Ref::from_schema_name(FREE_OBJECT))
        .item(ObjectBuilder::new().schema_type(Type::Null))
        .description(Some(description))
}

/// `frame` and `crs`, members of every GeoJSON map.
fn with_frame(o: ObjectBuilder) -> ObjectBuilder {
    o.property("frame", frame_schema()).property(
        "crs",
        nullable_free_object(
            "A 2008 GeoJSON named CRS (`{\"type\": \"name\", \"properties\": {\"name\": …}}`); \
             coordinates are planar metres, so a geographic one (CRS84, EPSG:4326, …) is refused \
             (`geographic_coordinates`), others are ignored; null is none.",
        ),
    )
}

fn polygon_schema() -> ObjectBuilder {
    ObjectBuilder::new()
        .schema_type(Type::Object)
        .description(Some("`coordinates`: the boundary ring, then the holes."))
        .property("type", kind_schema("Polygon"))
        .property("coordinates", Ref::from_schema_name("PolygonRings"))
        .property("bbox", bbox_schema())
        .required("type")
        .required("coordinates")
        .additional_properties(Some(AdditionalProperties::FreeForm(false)))
}

fn multi_polygon_schema() -> ObjectBuilder {
    ObjectBuilder::new()
        .schema_type(Type::Object)
        .description(Some("`coordinates`: polygons, each as for `Polygon`."))
        .property("type", kind_schema("MultiPolygon"))
        .property(
            "coordinates",
            ArrayBuilder::new()
                .items(Ref::from_schema_name("PolygonRings"))
                .min_items(Some(1))
                .max_items(Some(Limits::default().max_map_polygons)),
        )
        .property("bbox", bbox_schema())
        .required("type")
        .required("coordinates")
        .additional_properties(Some(AdditionalProperties::FreeForm(false)))
}

fn collect_rings(out: &mut Vec<(String, RefOr<Schema>)>) {
    out.push((
        "PolygonRings".into(),
        <PolygonRings as utoipa::PartialSchema>::schema(),
    ));
    <PolygonRings as ToSchema>::schemas(out);
}

impl utoipa::PartialSchema for GeometryDoc {
    fn schema() -> RefOr<Schema> {
        OneOfBuilder::new()
            .item(polygon_schema())
            .item(multi_polygon_schema())
            .description(Some("The geometry of a GeoJSON feature."))
            .into()
    }
}

impl ToSchema for GeometryDoc {
    fn name() -> Cow<'static, str> {
        Cow::Borrowed("GeometryDoc")
    }

    fn schemas(out: &mut Vec<(String, RefOr<Schema>)>) {
        collect_rings(out);
    }
}

impl utoipa::PartialSchema for GeoJsonDoc {
    fn schema() -> RefOr<Schema> {
        let feature = with_frame(ObjectBuilder::new())
            .schema_type(Type::Object)
            .description(Some(
                "A feature whose geometry is a Polygon or a MultiPolygon.",
            ))
            .property("type", kind_schema("Feature"))
            .property("geometry", Ref::from_schema_name("GeometryDoc"))
            .property("properties", nullable_free_object("Ignored."))
            .property(
                "id",
                ObjectBuilder::new()
                    .schema_type(utoipa::openapi::schema::SchemaType::from_iter([
                        Type::String,
                        Type::Number,
                    ]))
                    .description(Some("Ignored.")),
            )
            .property("bbox", bbox_schema())
            .required("type")
            .required("geometry")
            .additional_properties(Some(AdditionalProperties::FreeForm(false)));
        OneOfBuilder::new()
            .item(with_frame(polygon_schema()))
            .item(with_frame(multi_polygon_schema()))
            .item(feature)
            .description(Some(
                "A GeoJSON (RFC 7946) Polygon, MultiPolygon or Feature holding one; `bbox`, and a \
                 Feature's `properties` and `id`, are allowed and ignored, other members refused.",
            ))
            .into()
    }
}

impl ToSchema for GeoJsonDoc {
    fn name() -> Cow<'static, str> {
        Cow::Borrowed("GeoJsonDoc")
    }

    fn schemas(out: &mut Vec<(String, RefOr<Schema>)>) {
        out.push((FREE_OBJECT.into(), free_object()));
        out.push((
            "GeometryDoc".into(),
            <GeometryDoc as utoipa::PartialSchema>::schema(),
        ));
        collect_rings(out);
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

/// EPSG codes of geographic coordinate systems seen in GeoJSON files (WGS 84 and its 3-D form,
/// ETRS89, NAD83, NAD27, ED50, GDA94, GDA2020, CGCS2000, JGD2000, NZGD2000, SIRGAS 2000).
const GEOGRAPHIC_EPSG: &[&str] = &[
    "4326", "4979", "4258", "4937", "4269", "4267", "4230", "4283", "7844", "4490", "4612", "4167",
    "4674",
];

/// Whether a 2008 GeoJSON `crs` names a geographic system (longitude and latitude in degrees).
fn geographic_crs(crs: &serde_json::Value) -> Option<String> {
    let name = crs
        .pointer("/properties/name")
        .and_then(serde_json::Value::as_str)?;
    let upper = name.to_ascii_uppercase();
    let code = upper.rsplit([':', '/']).next().unwrap_or("");
    let geographic = ["CRS84", "CRS83", "CRS27"].contains(&code)
        || (upper.contains("EPSG") && GEOGRAPHIC_EPSG.contains(&code))
        || upper.contains("WGS84")
        || upper.contains("WGS 84");
    geographic.then(|| name.to_string())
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
                .and_then(|()| validate_polygons(doc, limits, base, frame)))
        }
    };
    Ok(read.map(|(space, grid)| MapInput {
        space,
        notes: MapNotesDoc {
            frame,
            merged: Vec::new(),
            grid: Some(grid),
        },
    }))
}

/// A polygonal map validated, holes that touch merged.
fn validate_polygons(
    doc: &MapDoc,
    limits: &Limits,
    base: &str,
    frame: Option<String>,
) -> Result<MapInput, Invalid> {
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
            errs.check()?;
        }
    }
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
            grid: None,
        },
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
