//! The numerical tolerances of the runtime (and of the types it shares with the core: segments,
//! dynamics, cells), each named and documented once. The core's `tolerance` module re-exports
//! them beside its own.
//!
//! "Relative" tolerances are multiplied by the data's scale (a cell's extent, the largest entry of
//! a matrix), so that results do not depend on units or on where a cell lies.

/// A point lies in a cell, and two points are equal, to this relative to the cell's scale.
pub const POINT_REL: f64 = 1e-9;

/// Unit wall normals span fewer than `d` directions when a singular value is below this.
pub const NORMALS_RANK: f64 = 1e-10;

/// `B` lacks full row rank when a singular value is below this times its largest singular value
/// and its larger dimension.
pub const ACTUATION_RANK_REL: f64 = 1e-10;

/// A wall normal shorter than this relative to the largest entry of its row is zero.
pub const ZERO_NORMAL_REL: f64 = 1e-12;

/// The closest-point search on a segment stops when its bracket in `τ` is this narrow (s).
pub const CLOSEST_TIME: f64 = 1e-13;

/// The runtime's clock has reached a segment's end when it is within this fraction of the
/// segment's duration of it (a sum of many steps of `rate · dt` falls short of `T` by rounding).
pub const CLOCK_END_REL: f64 = 1e-12;

/// The tube holds while `‖e‖ ≤ ρ (1 + TUBE_REL)` (method §7).
pub const TUBE_REL: f64 = 1e-9;

/// A direction `y` (unit) with `F y ≤ UNBOUNDED_REL` for every unit normal of a cell counts as
/// unbounded: a cell whose walls meet at an angle this close to flat is refused, not trusted.
pub const UNBOUNDED_REL: f64 = 1e-12;
