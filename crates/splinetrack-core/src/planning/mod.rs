//! Planning a certified route: from a free space (a map, decomposed, or convex cells), a start, a
//! goal and a nominal speed to a scenario whose every cell is (as far as adjustments reach)
//! certified.
//!
//! 1. the overlap graph of the cells shrunk by the clearance, and a shortest route through it
//!    ([`route`]);
//! 2. switching points, cubic control points and durations along it ([`mod@reference`]);
//! 3. synthesis, and adjustments of the cells that do not certify (module `certify`).
//!
//! Pure: no I/O; errors are [`Invalid`] (start or goal outside, no route) or internal.

mod certify;
pub mod reference;
pub mod route;

use crate::cancel::{Cancel, Cancelled};
use crate::dynamics::Dynamics;
use crate::error::{ErrorCode, Errors, Invalid};
use crate::geometry::decompose::overlaps;
use crate::geometry::{
    decompose, decompose_around, uncovered, ConvexPolygon, DecomposeError, DecomposeSettings,
    FreeSpace, Location, P2,
};
use crate::limits::Limits;
use crate::scenario::{CanonicalHasher, Cell, Parameters, Scenario};
use crate::synthesis::{CellSource, ScenarioSolution, SolveEach, SynthesisSettings};

pub use certify::{Adjustment, AdjustmentKind};

use route::Graph;

/// With a tube certificate the route is cut into pieces of at most this many widths (area over
/// perimeter) of their cells: short enough that the reference keeps its nominal speed through
/// corners (its arms fit), which a tube's speed and input bounds need (method §7).
const TUBE_PIECE_WIDTHS: f64 = 5.0;

/// A convex cell given in a plan request: its polygon, and the cell as given (shrunk by no
/// clearance), which the planned scenario keeps while the planner does not cut it.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanCell {
    pub polygon: ConvexPolygon,
    pub cell: Cell,
}

#[derive(Debug, Clone, PartialEq)]
pub enum PlanSpace {
    Map(FreeSpace),
    Cells(Vec<PlanCell>),
}

/// A planning problem. Invariants: finite start and goal; `speed > 0`; `params` valid; 2-D
/// `dynamics`.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanProblem {
    pub space: PlanSpace,
    pub start: P2,
    pub goal: P2,
    pub speed: f64,
    pub params: Parameters,
    pub dynamics: Dynamics,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanSettings {
    pub decompose: DecomposeSettings,
    pub synthesis: SynthesisSettings,
    /// Rounds of adjustments after the first synthesis.
    pub max_rounds: usize,
    /// The limits every planned scenario is built under.
    pub limits: Limits,
}

impl Default for PlanSettings {
    fn default() -> Self {
        PlanSettings {
            decompose: DecomposeSettings::default(),
            synthesis: SynthesisSettings::default(),
            max_rounds: 16,
            limits: Limits::default(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The request cannot be planned (start or goal outside, no route): a 422.
    #[error("{0}")]
    Invalid(#[from] Invalid),
    /// A step that cannot fail on valid input did (a bug): a 500.
    #[error("planning failed: {0}")]
    Internal(String),
    /// The plan's [`Cancel`] fired.
    #[error(transparent)]
    Cancelled(#[from] Cancelled),
}

/// Changes whenever the planner's output for a problem may change (a plan key includes it).
const PLANNER_VERSION: &str = "planner-2";

impl PlanProblem {
    /// Hex SHA-256 of everything the plan depends on — the free space, start, goal, speed,
    /// parameters, dynamics, the settings and the planner's and solver's versions — so that equal
    /// keys give equal plans.
    pub fn key(&self, settings: &PlanSettings) -> String {
        let mut h = CanonicalHasher::new("plan");
        h.bytes(PLANNER_VERSION.as_bytes());
        h.bytes(crate::scenario::SOLVER_VERSION.as_bytes());
        match &self.space {
            PlanSpace::Map(space) => {
                h.bytes(b"map");
                h.f64(space.origin().x);
                h.f64(space.origin().y);
                h.usize(space.polygons().len());
                for rings in space.polygons() {
                    h.usize(rings.len());
                    for ring in rings {
                        h.usize(ring.len());
                        for p in ring {
                            h.f64(p.x);
                            h.f64(p.y);
                        }
                    }
                }
            }
            PlanSpace::Cells(cells) => {
                h.bytes(b"cells");
                h.usize(cells.len());
                for c in cells {
                    h.usize(c.polygon.vertices().len());
                    for p in c.polygon.vertices() {
                        h.f64(p.x);
                        h.f64(p.y);
                    }
                    h.matrix(c.cell.region().normals());
                    for v in c.cell.region().offsets().iter() {
                        h.f64(*v);
                    }
                }
            }
        }
        for v in [
            self.start.x,
            self.start.y,
            self.goal.x,
            self.goal.y,
            self.speed,
        ] {
            h.f64(v);
        }
        h.params(&self.params);
        h.dynamics(&self.dynamics);
        let d = &settings.decompose;
        for n in [
            d.max_piece_vertices,
            d.max_cell_vertices,
            d.max_overlaps,
            settings.max_rounds,
        ] {
            h.usize(n);
        }
        h.f64(d.bridge_ratio);
        h.bytes(&d.max_wall_tests.to_le_bytes());
        let s = &settings.synthesis;
        h.usize(s.solver.max_iter as usize);
        h.f64(s.solver.time_limit_s);
        h.usize(usize::from(s.diagnose));
        h.finish()
    }
}

impl PlanError {
    /// A planned scenario refused by its checked constructors: over the limits (the route needs
    /// more cells, walls… than they allow) is the request's size, anything else a bug.
    pub(crate) fn from_planned_scenario(e: Invalid) -> PlanError {
        if e.is_too_large() {
            PlanError::Invalid(e)
        } else {
            PlanError::Internal(format!("the planned scenario is not valid: {e}"))
        }
    }

    /// A decomposition's failure in a plan whose free space is at `pointer`: a budget exceeded is
    /// the request's size (`too_large`), not a bug.
    pub(crate) fn from_decompose(e: DecomposeError, pointer: &str) -> PlanError {
        if let Some(inv) = e.too_large_at(pointer) {
            return inv.into();
        }
        match e {
            DecomposeError::Cancelled(c) => PlanError::Cancelled(c),
            other => PlanError::Internal(other.to_string()),
        }
    }
}

/// A planned route: the answer of `plan`.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// For each cell of `scenario`, the free-space cell it is (or, when split, lies in).
    pub route: Vec<usize>,
    pub scenario: Scenario,
    pub solution: ScenarioSolution,
    /// What the planner changed to certify cells, in order.
    pub adjustments: Vec<Adjustment>,
    /// No round of synthesis met a numerical failure: planning the same problem again gives
    /// this plan (a cache may keep it).
    pub reproducible: bool,
}

/// Plans a certified route, solving every cell itself ([`SolveEach`]) and never cancelled.
pub fn plan(problem: &PlanProblem, settings: &PlanSettings) -> Result<Plan, PlanError> {
    plan_with(problem, settings, &SolveEach, &Cancel::never())
}

/// Plans a certified route with the cell solutions of `source`, polling `cancel` per
/// decomposition step, per round of adjustments and per cell solve.
pub fn plan_with(
    problem: &PlanProblem,
    settings: &PlanSettings,
    source: &dyn CellSource,
    cancel: &Cancel,
) -> Result<Plan, PlanError> {
    let (cells, given): (Vec<ConvexPolygon>, Option<Vec<Cell>>) = match &problem.space {
        PlanSpace::Map(space) => {
            let mut d = decompose(space, &settings.decompose, cancel)
                .map_err(|e| PlanError::from_decompose(e, "/map"))?;
            // a start or goal that no cell holds with the route's margin gets a cell of its own
            let margin = route_margin(&problem.params);
            let ends = [(problem.start, margin), (problem.goal, margin)];
            let uncovered = uncovered(&d.cells, &ends);
            if !uncovered.is_empty() {
                d = decompose_around(space, &settings.decompose, &uncovered, cancel)
                    .map_err(|e| PlanError::from_decompose(e, "/map"))?;
            }
            (d.cells, None)
        }
        PlanSpace::Cells(cs) => (
            cs.iter().map(|c| c.polygon.clone()).collect(),
            Some(cs.iter().map(|c| c.cell.clone()).collect()),
        ),
    };
    let pointer = match problem.space {
        PlanSpace::Map(_) => "/map",
        PlanSpace::Cells(_) => "/cells",
    };
    let pairs: Vec<(usize, usize)> = overlaps(&cells, settings.decompose.max_overlaps, cancel)
        .map_err(|e| PlanError::from_decompose(e, pointer))?
        .iter()
        .map(|o| (o.a, o.b))
        .collect();
    // the reference keeps this far from the walls: the clearance, and a tube's radius around it
    let clearance = route_margin(&problem.params);
    let graph = Graph::new(&cells, &pairs, clearance);
    let scale = cells.iter().map(|c| c.diameter()).fold(1.0, f64::max);
    let tol = crate::tolerance::CONTAINS_REL * scale;
    let from = graph.cells_containing(&problem.start, tol);
    let to = graph.cells_containing(&problem.goal, tol);
    let mut errors = Errors::default();
    for (cells_at, p, code, pointer, what) in [
        (
            &from,
            problem.start,
            ErrorCode::StartOutside,
            "/start",
            "start",
        ),
        (&to, problem.goal, ErrorCode::GoalOutside, "/goal", "goal"),
    ] {
        if cells_at.is_empty() {
            errors.push(
                code,
                pointer,
                outside_message(what, &p, &problem.space, clearance),
            );
        }
    }
    errors.finish(|| ())?;
    let Some(route) = graph.search(problem.start, problem.goal, &from, &to) else {
        return Err(Invalid::one(
            ErrorCode::NoRoute,
            "/goal",
            no_route_message(problem, &cells, &pairs, &from, &to),
        )
        .into());
    };
    let space = reference::Space {
        cells: &cells,
        given: given.as_deref(),
        graph: &graph,
    };
    let mut design = reference::design(
        &route,
        &space,
        problem.start,
        problem.goal,
        problem.speed,
        problem
            .params
            .certificate
            .tube_radius()
            .map(|_| TUBE_PIECE_WIDTHS),
    );
    cancel.check()?;
    let done = certify::certify(&mut design, problem, settings, source, cancel)?;
    Ok(Plan {
        route: design.into_route(),
        scenario: done.scenario,
        solution: done.solution,
        adjustments: done.adjustments,
        reproducible: done.reproducible,
    })
}

/// How far the reference keeps from every wall: the clearance `r`, plus the tube radius `ρ` for a
/// tube certificate (whose control points must lie in the cells shrunk by `r + ρ`, method §7).
pub fn route_margin(params: &Parameters) -> f64 {
    params.clearance + params.certificate.tube_radius().unwrap_or(0.0)
}

fn outside_message(what: &str, p: &P2, space: &PlanSpace, clearance: f64) -> String {
    let at = format!("the {what} ({}, {})", p.x, p.y);
    let probe = crate::fleet::validate::Probe::new(space);
    if let Some(why) = probe.fault(p, clearance) {
        return format!("{at} {why}");
    }
    // at least the margin from every wall, yet in no cell shrunk by it
    match (space, probe.wall_distance(p)) {
        (PlanSpace::Map(_), Some(d)) => format!(
            "{at} lies in the free space {d:.3} m from the nearest wall, but in no convex cell of \
             the map's decomposition shrunk by {clearance} m (the clearance, plus the tube radius \
             for a tube certificate): move it a little further from the narrow place it is in"
        ),
        _ => format!(
            "{at} lies in no cell shrunk by {clearance} m (the clearance, plus the tube radius for \
             a tube certificate)"
        ),
    }
}

fn no_route_message(
    problem: &PlanProblem,
    cells: &[ConvexPolygon],
    pairs: &[(usize, usize)],
    from: &[usize],
    to: &[usize],
) -> String {
    if let PlanSpace::Map(f) = &problem.space {
        if let (Location::Free { polygon: a }, Location::Free { polygon: b }) =
            (f.locate(&problem.start), f.locate(&problem.goal))
        {
            if a != b {
                return format!(
                    "the start lies in polygon {a} of the map and the goal in polygon {b}: they are not connected"
                );
            }
        }
    }
    let margin = route_margin(&problem.params);
    if margin > 0.0 && Graph::new(cells, pairs, 0.0).connected(from, to) {
        return format!(
            "the start and the goal are connected only through passages narrower than twice {margin} m \
             (the clearance, plus the tube radius for a tube certificate)"
        );
    }
    "no chain of overlapping cells links the start to the goal: they lie in disconnected parts of the free space".into()
}
