//! Errors of input that breaks a rule of the method: each names a stable code, the place of the
//! offending value as a JSON pointer (RFC 6901) relative to what was being built, and a sentence a
//! person can act on. All errors of one input are collected.
//!
//! The checked constructors of the runtime and the core ([`crate::spline::Bezier`],
//! [`crate::Bundle::from_parts`], the core's cells and scenarios, …) point into their own arguments (`/segments/3/control_points/2`); a caller that built those
//! arguments from a larger document prefixes its own path with [`Invalid::within`].

use std::fmt;

/// The stable machine-readable classes of bad input. The string form (`as_str`) is part of the API.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ErrorCode {
    /// A number is NaN or infinite.
    NonFinite,
    /// Rows of a matrix or points of a list have inconsistent lengths, or sizes do not match `d`/`m`.
    DimensionMismatch,
    /// A size exceeds a configured limit (cells, walls, degree, dimension, agents, steps...).
    TooLarge,
    /// A required list is empty or a size is too small (fewer than three polygon vertices, ...).
    TooSmall,
    /// `B` does not have full row rank: some position direction is not actuated.
    NotFullyActuated,
    /// A polygon's vertex list is not convex.
    NonConvex,
    /// A polygon's vertex list crosses itself.
    SelfIntersecting,
    /// A polygon repeats a vertex.
    RepeatedVertex,
    /// A polygon has three collinear consecutive vertices or zero area.
    Degenerate,
    /// A half-space cell is empty or has empty interior (it is flat).
    EmptyCell,
    /// A half-space cell is unbounded.
    UnboundedCell,
    /// A wall normal is (numerically) zero.
    ZeroNormal,
    /// A control point lies outside its cell shrunk by the clearance.
    OutsideCell,
    /// A control point lies closer to a wall of its cell than the clearance plus the tube radius.
    TubeOutsideCell,
    /// A switching point lies outside the next cell shrunk by the clearance.
    SwitchingPointOutside,
    /// The last control point of a segment differs from the first of the next.
    Discontinuous,
    /// A duration, step or similar quantity is zero or negative.
    NonPositive,
    /// A parameter that must be non-negative is negative.
    Negative,
    /// The number of segments differs from the number of cells.
    CountMismatch,
    /// A reference to a cell index that does not exist.
    UnknownCell,
    /// A cell has both or neither of `vertices` and `halfspaces`.
    AmbiguousCell,
    /// A value outside its allowed range (e.g. a probability, a look-ahead distance).
    OutOfRange,
    /// Two rings of a map cross or touch (or come closer than the map's tolerance).
    RingsIntersect,
    /// A hole of a map lies outside its polygon's boundary.
    HoleOutside,
    /// A hole lies inside another hole, or a polygon inside another polygon's area.
    OverlappingRings,
    /// A plan request has both or neither of `map` and `cells`.
    AmbiguousFreeSpace,
    /// A plan's start lies outside the free space (or closer to a wall than the clearance).
    StartOutside,
    /// A plan's goal lies outside the free space (or closer to a wall than the clearance).
    GoalOutside,
    /// No route connects a plan's start and goal.
    NoRoute,
    /// Two robots of a fleet have the same id.
    DuplicateId,
    /// Two robots of a fleet start (or end) closer than their required distance: they cannot be
    /// separated even at rest.
    TooClose,
    /// A fleet's robot has no tube certificate: its separation needs one.
    TubeRequired,
    /// A fleet's robot's route is not certified on every cell.
    UncertifiedRoute,
    /// A fleet's robot cannot keep its distance from a robot planned before it.
    NotSeparable,
    /// A map's coordinates are (or are declared) longitude and latitude, not planar metres.
    GeographicCoordinates,
    /// An occupancy grid's image is not a PGM or PNG image, or is truncated or corrupt.
    InvalidImage,
    /// An occupancy grid has no free cell (or none left once specks are removed).
    NoFreeSpace,
    /// A MAPF grid's or scenario's text is malformed: a bad header, a character that is not a
    /// cell, a field that is not a number.
    InvalidGridText,
}

impl ErrorCode {
    /// Every code, in the order of the table above.
    pub const ALL: [ErrorCode; 38] = [
        ErrorCode::NonFinite,
        ErrorCode::DimensionMismatch,
        ErrorCode::TooLarge,
        ErrorCode::TooSmall,
        ErrorCode::NotFullyActuated,
        ErrorCode::NonConvex,
        ErrorCode::SelfIntersecting,
        ErrorCode::RepeatedVertex,
        ErrorCode::Degenerate,
        ErrorCode::EmptyCell,
        ErrorCode::UnboundedCell,
        ErrorCode::ZeroNormal,
        ErrorCode::OutsideCell,
        ErrorCode::TubeOutsideCell,
        ErrorCode::SwitchingPointOutside,
        ErrorCode::Discontinuous,
        ErrorCode::NonPositive,
        ErrorCode::Negative,
        ErrorCode::CountMismatch,
        ErrorCode::UnknownCell,
        ErrorCode::AmbiguousCell,
        ErrorCode::OutOfRange,
        ErrorCode::RingsIntersect,
        ErrorCode::HoleOutside,
        ErrorCode::OverlappingRings,
        ErrorCode::AmbiguousFreeSpace,
        ErrorCode::StartOutside,
        ErrorCode::GoalOutside,
        ErrorCode::NoRoute,
        ErrorCode::DuplicateId,
        ErrorCode::TooClose,
        ErrorCode::TubeRequired,
        ErrorCode::UncertifiedRoute,
        ErrorCode::NotSeparable,
        ErrorCode::GeographicCoordinates,
        ErrorCode::InvalidImage,
        ErrorCode::NoFreeSpace,
        ErrorCode::InvalidGridText,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            ErrorCode::NonFinite => "non_finite",
            ErrorCode::DimensionMismatch => "dimension_mismatch",
            ErrorCode::TooLarge => "too_large",
            ErrorCode::TooSmall => "too_small",
            ErrorCode::NotFullyActuated => "not_fully_actuated",
            ErrorCode::NonConvex => "non_convex",
            ErrorCode::SelfIntersecting => "self_intersecting",
            ErrorCode::RepeatedVertex => "repeated_vertex",
            ErrorCode::Degenerate => "degenerate",
            ErrorCode::EmptyCell => "empty_cell",
            ErrorCode::UnboundedCell => "unbounded_cell",
            ErrorCode::ZeroNormal => "zero_normal",
            ErrorCode::OutsideCell => "outside_cell",
            ErrorCode::TubeOutsideCell => "tube_outside_cell",
            ErrorCode::SwitchingPointOutside => "switching_point_outside",
            ErrorCode::Discontinuous => "discontinuous",
            ErrorCode::NonPositive => "non_positive",
            ErrorCode::Negative => "negative",
            ErrorCode::CountMismatch => "count_mismatch",
            ErrorCode::UnknownCell => "unknown_cell",
            ErrorCode::AmbiguousCell => "ambiguous_cell",
            ErrorCode::OutOfRange => "out_of_range",
            ErrorCode::RingsIntersect => "rings_intersect",
            ErrorCode::HoleOutside => "hole_outside",
            ErrorCode::OverlappingRings => "overlapping_rings",
            ErrorCode::AmbiguousFreeSpace => "ambiguous_free_space",
            ErrorCode::StartOutside => "start_outside",
            ErrorCode::GoalOutside => "goal_outside",
            ErrorCode::NoRoute => "no_route",
            ErrorCode::DuplicateId => "duplicate_id",
            ErrorCode::TooClose => "too_close",
            ErrorCode::TubeRequired => "tube_required",
            ErrorCode::UncertifiedRoute => "uncertified_route",
            ErrorCode::NotSeparable => "not_separable",
            ErrorCode::GeographicCoordinates => "geographic_coordinates",
            ErrorCode::InvalidImage => "invalid_image",
            ErrorCode::NoFreeSpace => "no_free_space",
            ErrorCode::InvalidGridText => "invalid_grid_text",
        }
    }
}

impl fmt::Display for ErrorCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One thing wrong with an input.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldError {
    pub code: ErrorCode,
    /// JSON pointer (RFC 6901) to the offending value, e.g. `/segments/3/control_points/2`.
    pub pointer: String,
    pub message: String,
}

impl fmt::Display for FieldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} at {}: {}", self.code, self.pointer, self.message)
    }
}

/// Every error found in an input; never empty (the field is private: build it with
/// [`Invalid::one`], [`Errors::finish`] or from a [`FieldError`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the document has {} error(s); first: {}", .0.len(), .0[0])]
pub struct Invalid(Vec<FieldError>);

impl Invalid {
    /// A single error.
    pub fn one(code: ErrorCode, pointer: impl Into<String>, message: impl Into<String>) -> Self {
        Invalid(vec![FieldError {
            code,
            pointer: pointer.into(),
            message: message.into(),
        }])
    }

    pub fn errors(&self) -> &[FieldError] {
        &self.0
    }

    pub fn into_errors(self) -> Vec<FieldError> {
        self.0
    }

    /// The same errors with `base` put before every pointer: the errors of a part, seen from the
    /// whole (`within("/cells/2")` turns `/vertices/1` into `/cells/2/vertices/1`).
    pub fn within(mut self, base: &str) -> Self {
        if !base.is_empty() {
            for e in &mut self.0 {
                e.pointer.insert_str(0, base);
            }
        }
        self
    }

    /// The same errors with every pointer rewritten by `f` (for a caller whose input was not the
    /// document the pointers name, e.g. query parameters).
    pub fn map_pointers(mut self, f: impl Fn(&str) -> String) -> Self {
        for e in &mut self.0 {
            e.pointer = f(&e.pointer);
        }
        self
    }

    /// True when any error is a size limit, which HTTP reports as 413 rather than 422.
    pub fn is_too_large(&self) -> bool {
        self.0.iter().any(|e| e.code == ErrorCode::TooLarge)
    }
}

impl From<FieldError> for Invalid {
    fn from(e: FieldError) -> Self {
        Invalid(vec![e])
    }
}

/// Collects errors while walking a document; `Pointer` helps build RFC 6901 paths.
#[derive(Debug, Default)]
pub struct Errors(Vec<FieldError>);

impl Errors {
    pub fn push(
        &mut self,
        code: ErrorCode,
        pointer: impl Into<String>,
        message: impl Into<String>,
    ) {
        self.0.push(FieldError {
            code,
            pointer: pointer.into(),
            message: message.into(),
        });
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Adds the errors of a part, each pointer prefixed with `base` (see [`Invalid::within`]).
    pub fn absorb(&mut self, part: Invalid, base: &str) {
        self.0.extend(part.within(base).0);
    }

    /// `Some(value)` of a part's result; its errors, prefixed with `base`, otherwise.
    pub fn take<T>(&mut self, part: Result<T, Invalid>, base: &str) -> Option<T> {
        match part {
            Ok(v) => Some(v),
            Err(e) => {
                self.absorb(e, base);
                None
            }
        }
    }

    /// Checks a float is finite; returns it if so.
    pub fn finite(&mut self, v: f64, pointer: &str) -> Option<f64> {
        if v.is_finite() {
            Some(v)
        } else {
            self.push(
                ErrorCode::NonFinite,
                pointer,
                format!("{v} is not a finite number"),
            );
            None
        }
    }

    /// `Ok(value)` when no error was pushed, else all of them.
    pub fn finish<T>(self, value: impl FnOnce() -> T) -> Result<T, Invalid> {
        if self.0.is_empty() {
            Ok(value())
        } else {
            Err(Invalid(self.0))
        }
    }

    /// `Err` with every error pushed so far (leaving none), `Ok` when there are none: a stage
    /// boundary, `errs.check()?`, after which later checks may assume what earlier ones ensured.
    pub fn check(&mut self) -> Result<(), Invalid> {
        match std::mem::take(&mut self.0) {
            v if v.is_empty() => Ok(()),
            v => Err(Invalid(v)),
        }
    }

    /// All errors pushed so far, as an [`Invalid`] (`None` when there are none).
    pub fn into_invalid(self) -> Option<Invalid> {
        (!self.0.is_empty()).then_some(Invalid(self.0))
    }
}

/// Appends one segment to a JSON pointer, escaped per RFC 6901: `ptr("/segments", 3)` is
/// `/segments/3`. One allocation: pointers are built on every request's validation path.
pub fn ptr(base: &str, segment: impl fmt::Display) -> String {
    struct Escaped<'a>(&'a mut String);
    impl fmt::Write for Escaped<'_> {
        fn write_str(&mut self, s: &str) -> fmt::Result {
            for ch in s.chars() {
                match ch {
                    '~' => self.0.push_str("~0"),
                    '/' => self.0.push_str("~1"),
                    c => self.0.push(c),
                }
            }
            Ok(())
        }
    }
    let mut out = String::with_capacity(base.len() + 12);
    out.push_str(base);
    out.push('/');
    // writing into a String cannot fail
    let _ = fmt::Write::write_fmt(&mut Escaped(&mut out), format_args!("{segment}"));
    out
}

#[cfg(test)]
mod tests {
    use super::ptr;

    #[test]
    fn pointers_escape_tilde_and_slash() {
        assert_eq!(ptr("", "cells"), "/cells");
        assert_eq!(ptr("/cells", 3), "/cells/3");
        assert_eq!(ptr("/a", "b/c~d"), "/a/b~1c~0d");
    }
}
