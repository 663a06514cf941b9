//! The numerical tolerances of the core, each named and documented once (in the manner of a
//! solver's settings): every comparison of floating-point results against a rule of the method,
//! and every precision a numerical search stops at, uses one of these, scaled as its
//! documentation says.
//!
//! "Relative" tolerances are multiplied by the data's scale (a cell's extent, the largest entry of
//! a matrix, the gain bound), so that results do not depend on units or on where a cell lies.

// The tolerances the runtime uses live in the runtime crate (a robot links them); they are the
// core's as well.
pub use splinetrack_runtime::tolerance::{
    ACTUATION_RANK_REL, CLOCK_END_REL, CLOSEST_TIME, NORMALS_RANK, POINT_REL, TUBE_REL,
    ZERO_NORMAL_REL,
};

// ---------------------------------------------------------------------------------------------
// Certificates (synthesis, the independent check, the diagnosis)
// ---------------------------------------------------------------------------------------------

/// The independent check of a certificate passes when every condition holds to this, relative to
/// the data's scale (method §3, §7).
pub const CHECK: f64 = 1e-7;

/// A rate `γ` at most this times `max_gain` is not positive: the cell is infeasible, not certified.
pub const ZERO_RATE_REL: f64 = 1e-9;

/// A constraint with at most this relative slack at an optimum is reported as binding (in a
/// solve result and in a diagnosis).
pub const BINDING: f64 = 1e-5;

/// A diagnosis names as blocking the binding constraints whose slack is within this fraction of
/// the tightest one's.
pub const BLOCKING_SPREAD: f64 = 1e-3;

/// A diagnostic gain norm above `max_gain · (1 + GAIN_EXCESS_REL)` means a larger gain bound
/// would help.
pub const GAIN_EXCESS_REL: f64 = 1e-6;

/// A convergence multiplier at most this relative to the data's scale means the rate itself is
/// not what blocks the cell.
pub const CONVERGENCE_REL: f64 = 1e-7;

/// Relative precision of the shortest-duration bisection of a cell certificate's diagnosis.
pub const DURATION_PRECISION: f64 = 1e-4;

/// Relative precision of the shortest-duration bisection of a tube certificate's diagnosis (its
/// program is smaller, and the planner slows segments to just above this duration).
pub const TUBE_DURATION_PRECISION: f64 = 1e-8;

/// Suggested values are rounded up in the third significant digit; a value this close (relative)
/// to a rounding step stays on it.
pub const ROUND_UP_GUARD: f64 = 1e-9;

// ---------------------------------------------------------------------------------------------
// Dynamics, cells and polygons
// ---------------------------------------------------------------------------------------------

/// Singular values below this relative to the scale count as zero (affine dimension of a
/// cell's vertices, rank of a wall matrix).
pub const RANK_REL: f64 = 1e-9;

/// A half-space cell whose largest inscribed ball has a radius at most this relative to its
/// scale has empty interior.
pub const INTERIOR_REL: f64 = 1e-9;

/// Three consecutive polygon vertices whose turn is at most this relative to the squared scale are
/// collinear; two edges closer than this relative to the scale touch; a ring whose area is at most
/// this relative to its squared diagonal has zero area.
pub const POLYGON_REL: f64 = 1e-12;

/// Cleaning a computed convex polygon drops vertices closer than this relative to its scale, and
/// turns flatter than this: larger than [`POLYGON_REL`], so that a cleaned polygon passes
/// validation.
pub const CLEAN_REL: f64 = 1e-10;

// ---------------------------------------------------------------------------------------------
// Maps and their decomposition
// ---------------------------------------------------------------------------------------------

/// Features of a map closer than this fraction of the map's extent touch.
pub const MAP_REL: f64 = 1e-9;

/// Local map coordinates below this fraction of the extent are snapped to zero (below the
/// triangulation's underflow guard, far below [`MAP_REL`]).
pub const UNDERFLOW_REL: f64 = 1e-30;

/// Coordinates derived from a map are rounded to this (m, 1 µm): an occupancy grid's outline and
/// obstacles as they are read (so that 9 × 0.05 is 0.45, not 0.45000000000000007), and the
/// vertices of the decomposition's cells, each rounding kept only where the cell still passes the
/// checks it passed unrounded ([`round_coordinate`](crate::geometry::map::round_coordinate)).
pub const MAP_PRECISION: f64 = 1e-6;

/// An occupancy grid's outline is rounded to [`MAP_PRECISION`] only when its cells are at least
/// this large (m): a thousand times the rounding, so that rounding cannot make rings touch.
pub const MIN_ROUNDED_RESOLUTION: f64 = 1e-3;

/// Grown cells are snapped to the map's corners within this fraction of the map's extent.
pub const CORNER_SNAP_REL: f64 = 1e-12;

/// Two cells overlap when their intersection's area exceeds this fraction of the smaller one's.
pub const OVERLAP_AREA_REL: f64 = 1e-10;

// ---------------------------------------------------------------------------------------------
// Planning
// ---------------------------------------------------------------------------------------------

/// A start, a goal or a split point counts as inside a cell to this relative to the cells' size.
pub const CONTAINS_REL: f64 = 1e-12;

/// A joint narrower than this fraction of its cells' size cannot hold a switching point.
pub const JOINT_WIDTH_REL: f64 = 1e-6;

/// A slowed cell-certificate segment gets this fraction more than its shortest certified duration
/// (the first time; a repeat takes at least four times its last margin, and once the plan
/// certifies the planner bisects slowed segments back down to within twice this).
pub const SLOWDOWN_MARGIN: f64 = 1e-3;

/// A slowed tube segment gets this fraction more than its shortest certified duration (bisected
/// to [`TUBE_DURATION_PRECISION`]): enough for the neighbours' re-solves to see it certified,
/// little enough to keep speed. As for [`SLOWDOWN_MARGIN`], repeats take larger margins and the
/// final bisection brings each slowed segment to within twice this of its shortest duration.
pub const TUBE_SLOWDOWN_MARGIN: f64 = 1e-6;

// ---------------------------------------------------------------------------------------------
// Splines and rollouts
// ---------------------------------------------------------------------------------------------

/// Two rollout times closer than this fraction of `dt` are the same instant.
pub const EVENT_REL: f64 = 1e-9;

/// A sample time this close (relative to the reference's duration) to a segment's start is that
/// start (trajectories).
pub const TRAJECTORY_TIME_REL: f64 = 1e-12;

/// A sampled velocity at most this times the reference's speed bound is zero: its heading is
/// not defined there (trajectories).
pub const ZERO_SPEED_REL: f64 = 1e-12;

/// A horizon within this fraction of a step of a whole number of steps takes that number.
pub const STEP_COUNT_REL: f64 = 1e-6;

/// An agent has arrived within this fraction of the scenario's scale of the final point (plus
/// the noise floor).
pub const ARRIVAL_REL: f64 = 1e-3;

/// The decay bound of a rollout holds with this relative slack...
pub const DECAY_REL: f64 = 1e-9;

/// ...and this absolute slack, as a fraction of the scenario's scale, for exactly stepped linear
/// agents...
pub const DECAY_ABS_EXACT: f64 = 1e-9;

/// ...and this for unicycles, which are integrated (RK4), not stepped exactly: their look-ahead
/// point carries that error.
pub const DECAY_ABS_UNICYCLE: f64 = 1e-7;

// ---------------------------------------------------------------------------------------------
// Fleets
// ---------------------------------------------------------------------------------------------

/// Two references are certified apart only by the required distance plus this fraction of their
/// coordinates' scale (at least 1 m): more than the rounding of their positions (method §9).
pub const SEPARATION_REL: f64 = 1e-9;

/// The separation test stops subdividing an interval this short (s): one it cannot certify
/// clear by then is a contact (method §9).
pub const SEPARATION_TIME: f64 = 1e-7;

// ---------------------------------------------------------------------------------------------
// Rendering
// ---------------------------------------------------------------------------------------------

/// An axis step this close (relative) to 1, 2 or 5 times a power of ten is taken as it.
pub const TICK_REL: f64 = 1e-9;
