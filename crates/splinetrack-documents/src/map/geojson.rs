//! GeoJSON maps: the types, the one-pass reader of a map's members (every form's, in any order,
//! each through the caller's deserializer), and the hand-written schemas.

use std::borrow::Cow;
use std::fmt;

use serde::de::{self, DeserializeSeed, MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize};
use utoipa::openapi::schema::{
    AdditionalProperties, AnyOfBuilder, ArrayBuilder, ObjectBuilder, OneOfBuilder, Schema,
    SchemaFormat, Type,
};
use utoipa::openapi::{KnownFormat, Ref, RefOr};
use utoipa::ToSchema;

use super::{frame_schema, GridMapDoc, MapDoc, MapfMapDoc, RingsDoc};
use crate::bounds::schema::PolygonRings;
use crate::map::grid::OccupancyGridDoc;
use crate::mapf::MapfGridDoc;
use splinetrack_core::Limits;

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

/// EPSG codes of geographic coordinate systems seen in GeoJSON files (WGS 84 and its 3-D form,
/// ETRS89, NAD83, NAD27, ED50, GDA94, GDA2020, CGCS2000, JGD2000, NZGD2000, SIRGAS 2000).
const GEOGRAPHIC_EPSG: &[&str] = &[
    "4326", "4979", "4258", "4937", "4269", "4267", "4230", "4283", "7844", "4490", "4612", "4167",
    "4674",
];

/// Whether a 2008 GeoJSON `crs` names a geographic system (longitude and latitude in degrees).
pub(super) fn geographic_crs(crs: &serde_json::Value) -> Option<String> {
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
