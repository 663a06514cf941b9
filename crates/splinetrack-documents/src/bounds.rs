//! The ranges of the numbers a document may hold, each stated once: validation refuses a number
//! outside its range (`out_of_range`, or `non_positive`/`negative` below zero) with its pointer,
//! and the OpenAPI schema carries the same range (`minimum`, `maximum`), so that generated clients
//! know it.
//!
//! The ranges are wide (far beyond any robot) but keep every quantity computed from them finite:
//! squares of coordinates, derivatives of a degree-15 segment over its duration, gains over rates.

use std::borrow::Cow;

use utoipa::openapi::schema::{ArrayBuilder, ObjectBuilder, Schema, SchemaFormat, Type};
use utoipa::openapi::{KnownFormat, Ref, RefOr};

use splinetrack_core::error::{ErrorCode as C, Errors};
use splinetrack_core::Limits;

/// Coordinates (m) of every position from outside: cell vertices, map positions, control points,
/// starts and goals; also the distance of a half-space wall from the origin, the clearance, a
/// tube's radius and a unicycle's look-ahead. 10⁷ m holds UTM coordinates (northings < 10⁷ m).
pub const MAX_COORDINATE: f64 = 1e7;

/// The smallest positive length (m): a tube's radius, a unicycle's look-ahead.
pub const MIN_LENGTH: f64 = 1e-6;

/// Durations (s): a segment's duration, a rollout's step `dt` and horizon.
pub const MIN_DURATION: f64 = 1e-6;
pub const MAX_DURATION: f64 = 1e12;

/// Rates (s⁻¹), gains and input magnitudes: `max_gain`, `barrier_rate`, `max_input`, `max_speed`,
/// a unicycle's speed and turn-rate limits, and the largest entry of `A`, `B` and of a wall
/// normal. Positive ones are at least [`MIN_MAGNITUDE`].
pub const MAX_MAGNITUDE: f64 = 1e6;
pub const MIN_MAGNITUDE: f64 = 1e-6;

/// A plan's nominal speed (m/s): each planned segment lasts its length over it (at least 1 ms),
/// and a cell's diameter is at most 3·10⁷ m within the coordinates' range, so that a planned
/// scenario's durations lie far inside [`MIN_DURATION`, `MAX_DURATION`] (3·10¹⁰ s at the slowest).
pub const MIN_PLAN_SPEED: f64 = 1e-3;

/// The range of one kind of number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Range {
    /// `min ≤ v ≤ max` with `min > 0`; `v ≤ 0` is `non_positive`.
    Positive { min: f64, max: f64 },
    /// `0 ≤ v ≤ max`; `v < 0` is `negative`.
    NonNegative { max: f64 },
    /// `|v| ≤ max`.
    Symmetric { max: f64 },
}

pub(crate) const COORDINATE: Range = Range::Symmetric {
    max: MAX_COORDINATE,
};
pub(crate) const LENGTH: Range = Range::Positive {
    min: MIN_LENGTH,
    max: MAX_COORDINATE,
};
pub(crate) const CLEARANCE: Range = Range::NonNegative {
    max: MAX_COORDINATE,
};
pub(crate) const DURATION: Range = Range::Positive {
    min: MIN_DURATION,
    max: MAX_DURATION,
};
pub(crate) const MAGNITUDE: Range = Range::Positive {
    min: MIN_MAGNITUDE,
    max: MAX_MAGNITUDE,
};
/// Times (s) from the start of a rollout.
pub(crate) const TIME: Range = Range::NonNegative { max: MAX_DURATION };
/// Clock rates.
pub(crate) const RATE: Range = Range::NonNegative { max: 1.0 };
/// Disturbance bounds and noise sizes: 0 is none.
pub(crate) const NOISE: Range = Range::NonNegative { max: MAX_MAGNITUDE };
pub(crate) const ENTRY: Range = Range::Symmetric { max: MAX_MAGNITUDE };
pub(crate) const PLAN_SPEED: Range = Range::Positive {
    min: MIN_PLAN_SPEED,
    max: MAX_MAGNITUDE,
};

impl Range {
    /// `Some(v)` when `v` is finite and in range; otherwise `None`, the error pushed at `at`
    /// (`what` names the quantity in the message).
    pub(crate) fn check(self, v: f64, what: &str, at: &str, errs: &mut Errors) -> Option<f64> {
        let v = errs.finite(v, at)?;
        let (code, why) = match self {
            Range::Positive { min, .. } if v <= 0.0 => (
                C::NonPositive,
                format!("must be positive (at least {min:e}), got {v}"),
            ),
            Range::Positive { min, max } if v < min || v > max => (
                C::OutOfRange,
                format!("must lie in [{min:e}, {max:e}], got {v:e}"),
            ),
            Range::NonNegative { .. } if v < 0.0 => {
                (C::Negative, format!("must not be negative, got {v}"))
            }
            Range::NonNegative { max } if v > max => (
                C::OutOfRange,
                format!("must lie in [0, {max:e}], got {v:e}"),
            ),
            Range::Symmetric { max } if v.abs() > max => (
                C::OutOfRange,
                format!("must lie in [−{max:e}, {max:e}], got {v:e}"),
            ),
            _ => return Some(v),
        };
        errs.push(code, at, format!("{what} {why}"));
        None
    }

    /// A cheap test for the loops over every coordinate of a document: true when [`Range::check`]
    /// would pass.
    pub(crate) fn contains(self, v: f64) -> bool {
        match self {
            Range::Positive { min, max } => (min..=max).contains(&v),
            Range::NonNegative { max } => (0.0..=max).contains(&v),
            Range::Symmetric { max } => (-max..=max).contains(&v),
        }
    }

    fn schema(self) -> ObjectBuilder {
        let (min, max) = match self {
            Range::Positive { min, max } => (min, max),
            Range::NonNegative { max } => (0.0, max),
            Range::Symmetric { max } => (-max, max),
        };
        ObjectBuilder::new()
            .schema_type(Type::Number)
            .format(Some(SchemaFormat::KnownFormat(KnownFormat::Double)))
            .minimum(Some(min))
            .maximum(Some(max))
    }
}

/// Reduces a heading (rad) to `[−π, π)`; headings already in `[−π, π]` are kept as given.
pub(crate) fn reduce_heading(h: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    if (-PI..=PI).contains(&h) {
        return h;
    }
    let r = h.rem_euclid(TAU);
    if r >= PI {
        r - TAU
    } else {
        r
    }
}

/// Component schemas of the bounded numbers and lists of the documents, used by the wire types
/// through `#[schema(value_type = …)]`: each is the range of [`Range`] or the size limit of
/// [`Limits::default`] it names.
pub(crate) mod schema {
    use super::*;

    fn reference(name: &str) -> RefOr<Schema> {
        RefOr::Ref(Ref::from_schema_name(name))
    }

    /// A reference to the component `name`, with the description of the place that uses it.
    pub(crate) fn described(name: &str, description: &str) -> RefOr<Schema> {
        let mut r = Ref::from_schema_name(name);
        r.description = description.to_string();
        RefOr::Ref(r)
    }

    fn array(items: RefOr<Schema>, min: usize, max: usize) -> ArrayBuilder {
        ArrayBuilder::new()
            .items(items)
            .min_items(Some(min))
            .max_items(Some(max))
    }

    /// A marker type whose schema is a component of its own name.
    macro_rules! component {
        ($(#[$doc:meta])* $name:ident, $schema:expr, [$($dep:ident),*]) => {
            $(#[$doc])*
            pub(crate) struct $name;

            impl utoipa::PartialSchema for $name {
                fn schema() -> RefOr<Schema> {
                    $schema.into()
                }
            }

            impl utoipa::ToSchema for $name {
                fn name() -> Cow<'static, str> {
                    Cow::Borrowed(stringify!($name))
                }

                #[allow(unused_variables)]
                fn schemas(out: &mut Vec<(String, RefOr<Schema>)>) {
                    $(
                        out.push((stringify!($dep).to_string(), <$dep as utoipa::PartialSchema>::schema()));
                        <$dep as utoipa::ToSchema>::schemas(out);
                    )*
                }
            }
        };
    }

    fn limits() -> Limits {
        Limits::default()
    }

    component!(
        /// A coordinate (m).
        Coordinate,
        COORDINATE
            .schema()
            .description(Some(format!("A coordinate (m), |x| ≤ {MAX_COORDINATE:e}."))),
        []
    );
    component!(
        /// `[x, y]`.
        Position,
        array(reference("Coordinate"), 2, 2).description(Some("A 2-D position `[x, y]` (m).")),
        [Coordinate]
    );
    component!(
        /// A point of the scenario's dimension `d`.
        Point,
        array(reference("Coordinate"), 1, limits().max_dimension).description(Some(
            "A point of the scenario's dimension d (m): d coordinates, as many as every other point."
        )),
        [Coordinate]
    );
    component!(
        /// A convex polygon's vertices.
        Vertices,
        array(reference("Position"), 3, limits().max_walls_per_cell).description(Some(
            "The vertices of a convex polygon, in either orientation, each once."
        )),
        [Position]
    );
    component!(
        /// A ring of a map.
        Ring,
        array(reference("Position"), 3, limits().max_map_vertices).description(Some(
            format!("A ring: at least three distinct positions, in either orientation; a closing \
             position equal to the first may be given (GeoJSON) or not. A map has at most \
             {} positions over all its rings.", limits().max_map_vertices)
        )),
        [Position]
    );
    component!(
        /// A polygon of a map: its boundary ring, then its holes.
        PolygonRings,
        array(reference("Ring"), 1, limits().max_map_holes + 1)
            .description(Some("A polygon: its boundary ring, then its holes (obstacles).")),
        [Ring]
    );
    component!(
        /// The control points of a segment.
        ControlPoints,
        array(reference("Point"), 2, limits().max_degree + 1).description(Some(
            format!("The n + 1 control points of a Bézier segment of degree n (1 ≤ n ≤ {}).", limits().max_degree)
        )),
        [Point]
    );
    component!(
        /// An entry of `A`, `B` or of a wall normal.
        MatrixEntry,
        ENTRY
            .schema()
            .description(Some(format!("A matrix entry, |a| ≤ {MAX_MAGNITUDE:e}."))),
        []
    );
    component!(
        /// `A`: `d × d`.
        MatrixA,
        array(
            array(reference("MatrixEntry"), 1, limits().max_dimension).into(),
            1,
            limits().max_dimension
        )
        .description(Some("`d × d`, as a list of rows.")),
        [MatrixEntry]
    );
    component!(
        /// `B`: `d × m`.
        MatrixB,
        array(
            array(reference("MatrixEntry"), 1, limits().max_inputs).into(),
            1,
            limits().max_dimension
        )
        .description(Some(
            format!("`d × m`, as a list of rows, of rank d; its largest entry in magnitude is at least {MIN_MAGNITUDE:e}.")
        )),
        [MatrixEntry]
    );
    component!(
        /// The wall normals of a half-space cell.
        Normals,
        array(
            array(reference("MatrixEntry"), 1, limits().max_dimension).into(),
            2,
            limits().max_walls_per_cell
        )
        .description(Some(
            format!("One row per wall, d entries each; the largest entry of a row in magnitude is at \
             least {MIN_MAGNITUDE:e} (rows are normalized).")
        )),
        [MatrixEntry]
    );
    component!(
        /// The wall offsets of a half-space cell.
        Offsets,
        array(
            ObjectBuilder::new()
                .schema_type(Type::Number)
                .format(Some(SchemaFormat::KnownFormat(KnownFormat::Double)))
                .into(),
            2,
            limits().max_walls_per_cell
        )
        .description(Some(
            format!("One per wall; each over the length of its normal (the wall's distance from the \
             origin) at most {MAX_COORDINATE:e} m in magnitude.")
        )),
        []
    );
    component!(
        /// A duration (s).
        Duration,
        DURATION
            .schema()
            .description(Some(format!("A duration (s), in [{MIN_DURATION:e}, {MAX_DURATION:e}]."))),
        []
    );
    component!(
        /// A rate, gain or input magnitude.
        Magnitude,
        MAGNITUDE.schema().description(Some(
            format!("A rate (s⁻¹), gain or input magnitude, in [{MIN_MAGNITUDE:e}, {MAX_MAGNITUDE:e}].")
        )),
        []
    );
    component!(
        /// A disturbance bound or noise size.
        NoiseSize,
        NOISE
            .schema()
            .description(Some(format!("A disturbance or noise size, in [0, {MAX_MAGNITUDE:e}]; 0 is none."))),
        []
    );
    component!(
        /// A positive length (m).
        Length,
        LENGTH
            .schema()
            .description(Some(format!("A length (m), in [{MIN_LENGTH:e}, {MAX_COORDINATE:e}]."))),
        []
    );
    component!(
        /// A clearance (m).
        Clearance,
        CLEARANCE
            .schema()
            .description(Some(format!("A clearance (m), in [0, {MAX_COORDINATE:e}]."))),
        []
    );
    component!(
        /// A plan's speed (m/s).
        PlanSpeed,
        PLAN_SPEED
            .schema()
            .description(Some(format!("A nominal speed (m/s), in [{MIN_PLAN_SPEED:e}, {MAX_MAGNITUDE:e}]."))),
        []
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_range_refuses_with_its_code() {
        let mut errs = Errors::default();
        assert_eq!(DURATION.check(1.0, "duration", "/d", &mut errs), Some(1.0));
        assert_eq!(DURATION.check(0.0, "duration", "/d", &mut errs), None);
        assert_eq!(DURATION.check(1e-308, "duration", "/d", &mut errs), None);
        assert_eq!(DURATION.check(1e308, "duration", "/d", &mut errs), None);
        assert_eq!(NOISE.check(-1.0, "std", "/s", &mut errs), None);
        assert_eq!(NOISE.check(0.0, "std", "/s", &mut errs), Some(0.0));
        assert_eq!(COORDINATE.check(-1e8, "x", "/x", &mut errs), None);
        assert_eq!(COORDINATE.check(f64::NAN, "x", "/x", &mut errs), None);
        let codes: Vec<_> = errs
            .into_invalid()
            .unwrap()
            .into_errors()
            .into_iter()
            .map(|e| e.code)
            .collect();
        assert_eq!(
            codes,
            [
                C::NonPositive,
                C::OutOfRange,
                C::OutOfRange,
                C::Negative,
                C::OutOfRange,
                C::NonFinite
            ]
        );
        for r in [
            COORDINATE, LENGTH, CLEARANCE, DURATION, MAGNITUDE, NOISE, ENTRY,
        ] {
            for v in [-1e9, -1.0, 0.0, 1e-7, 1.0, 1e6, 1e9] {
                let mut errs = Errors::default();
                assert_eq!(r.contains(v), r.check(v, "v", "", &mut errs).is_some());
            }
        }
    }

    #[test]
    fn headings_are_reduced_to_one_turn() {
        use std::f64::consts::PI;
        assert_eq!(reduce_heading(1.0), 1.0);
        assert_eq!(reduce_heading(-PI), -PI);
        assert_eq!(reduce_heading(PI), PI);
        assert!((reduce_heading(1.0 + 4.0 * PI) - 1.0).abs() < 1e-12);
        assert!((reduce_heading(-1.0 - 4.0 * PI) + 1.0).abs() < 1e-12);
        let h = reduce_heading(1e308);
        assert!((-PI..PI).contains(&h), "{h}");
    }
}
