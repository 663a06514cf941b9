//! The numerical tolerances of the core, each named and documented once (in the manner of a
//! solver's settings): every comparison of floating-point results against a rule of the method
//! uses one of these, scaled as its documentation says.
//!
//! "Relative" tolerances are multiplied by the data's scale (a cell's extent, the largest entry of
//! a matrix, the gain bound), so that results do not depend on units or on where a cell lies.

/// The independent check of a certificate passes when every condition holds to this, relative to
/// the data's scale (method §3, §7).
pub const CHECK: f64 = 1e-7;

/// A point lies in a cell, and two points are equal, to this relative to the cell's scale.
pub const POINT_REL: f64 = 1e-9;

/// Singular values below this relative to the scale count as zero (affine dimension of a
/// cell's vertices, rank of a wall matrix).
pub const RANK_REL: f64 = 1e-9;

/// A wall normal shorter than this relative to the largest entry of its row is zero.
pub const ZERO_NORMAL_REL: f64 = 1e-12;

/// A rate `γ` at most this times `max_gain` is not positive: the cell is infeasible, not certified.
pub const ZERO_RATE_REL: f64 = 1e-9;

/// A constraint with at most this relative slack at the optimum is reported as binding.
pub const BINDING: f64 = 1e-5;

/// Three consecutive polygon vertices whose turn is at most this relative to the squared scale are
/// collinear; two edges closer than this relative to the scale touch.
pub const POLYGON_REL: f64 = 1e-12;

/// Two rollout times closer than this fraction of `dt` are the same instant.
pub const EVENT_REL: f64 = 1e-9;
