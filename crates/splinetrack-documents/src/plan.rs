//! Decomposition and planning on the wire: requests, answers, and the validation of requests into
//! the core's types. A handler needs only `parse → validate_* → core → answer`:
//!
//! ```no_run
//! # use splinetrack_documents::*;
//! # use splinetrack_core::cancel::Cancel;
//! # use splinetrack_core::planning::{plan, PlanError, PlanSettings};
//! # use splinetrack_core::Limits;
//! # fn handlers(decompose_body: &str, plan_body: &str) -> Result<(), Box<dyn std::error::Error>> {
//! let limits = Limits::default();
//! // POST /v1/decompose
//! let doc: DecomposeRequestDoc = serde_json::from_str(decompose_body)?;
//! let map = validate_decompose_request(&doc, &limits)?; // Invalid: 422 (413 when too large)
//! // over a work or memory budget: 413; failure: 500
//! let cells = splinetrack_core::geometry::decompose(&map.space, &Default::default(), &Cancel::never())?;
//! let answer = DecomposeReport::from(&cells).with_map(map.notes); // frame, merges, grid
//! // POST /v1/plan
//! let doc: PlanRequestDoc = serde_json::from_str(plan_body)?;
//! let input = validate_plan_request(&doc, &limits)?; // Invalid: 422 (413 when too large)
//! let answer: PlanReport = match plan(&input.problem, &PlanSettings::default()) {
//!     Ok(p) => PlanReport::from(&p).with_map(input.notes),
//!     Err(PlanError::Invalid(e)) => return Err(e.into()), // start/goal outside, no route: 422
//!     Err(PlanError::Internal(why)) => return Err(why.into()), // 500
//!     Err(PlanError::Cancelled(c)) => return Err(c.into()), // its deadline passed: 503
//! };
//! # let _ = answer; Ok(()) }
//! ```

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};

use super::map::{validate_map, MapDoc, MapInput, MapNotesDoc};
use super::validate::{cell, dynamics, parameters, point};
use super::{CellDoc, DynamicsDoc, ParametersDoc, ScenarioDoc, SolveReport};
use crate::bounds::schema::{PlanSpeed, Position};
use crate::bounds::PLAN_SPEED;
use splinetrack_core::cancel::{Cancel, Cancelled};
use splinetrack_core::error::{ptr, ErrorCode as C, Errors, Invalid};
use splinetrack_core::geometry::{ConvexPolygon, Decomposition, Pick};
use splinetrack_core::planning::{self, Adjustment, Plan, PlanCell, PlanProblem, PlanSpace};
use splinetrack_core::Limits;

/// `POST /v1/decompose`, `splinetrack decompose`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"map": {"type": "Polygon", "coordinates": [
    [[0,0],[10,0],[10,4],[0,4],[0,0]], [[4,1.5],[6,1.5],[6,2.5],[4,2.5],[4,1.5]]]}}))]
pub struct DecomposeRequestDoc {
    pub map: MapDoc,
}

/// Convex cells whose union is the free space, and which of them overlap.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct DecomposeReport {
    /// Convex polygons (counter-clockwise vertex lists), as in scenarios.
    pub cells: Vec<CellDoc>,
    /// Pairs of cells whose intersection has positive area, `a < b`, sorted.
    pub overlaps: Vec<OverlapDoc>,
    /// The area of the free space (m²), which the cells' union equals.
    pub free_area: f64,
    /// What became of the map: its frame, merged obstacles, how a grid was read, its extent,
    /// free area and warnings.
    #[serde(default)]
    pub map: MapNotesDoc,
    /// What the query's `omit` left out of this answer (its list then empty), with how many
    /// items it had; absent when nothing was left out.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub omitted: Vec<OmittedDoc>,
}

/// A member of the answer left out on request, and how many items it had.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct OmittedDoc {
    /// The JSON pointer of the member left out (its value is then an empty list): `/cells` or
    /// `/overlaps`.
    pub pointer: String,
    /// How many items it had.
    pub count: usize,
}

/// The query of `POST /v1/decompose`: parts of the answer to leave out. Errors point at the
/// parameter (`/omit`).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct DecomposeQuery {
    /// A comma-separated list of the answer's heavy members to leave out: `cells` (the cell
    /// polygons) and `overlaps` (the pairs of overlapping cells); a large map's answer is mostly
    /// these. Each is then an empty list, and the answer's `omitted` says how many items it had. Default: nothing left out.
    /// Any other value is refused (422 `out_of_range` at `/omit`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[param(pattern = "^(cells|overlaps)(,(cells|overlaps))*$")]
    pub omit: Option<String>,
}

/// What a [`DecomposeQuery`] leaves out, validated.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Omit {
    pub cells: bool,
    pub overlaps: bool,
}

/// Validates a decomposition's query: every name in `omit` must be `cells` or `overlaps`.
pub fn validate_decompose_query(q: &DecomposeQuery) -> Result<Omit, Invalid> {
    let mut omit = Omit::default();
    let Some(list) = &q.omit else {
        return Ok(omit);
    };
    for name in list.split(',') {
        match name {
            "cells" => omit.cells = true,
            "overlaps" => omit.overlaps = true,
            other => {
                return Err(Invalid::one(
                    C::OutOfRange,
                    "/omit",
                    format!(
                        "omit is a comma-separated list of `cells` and `overlaps`, got {other:?}"
                    ),
                ))
            }
        }
    }
    Ok(omit)
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct OverlapDoc {
    pub a: usize,
    pub b: usize,
    /// Area of the intersection (m²).
    pub area: f64,
}

/// `POST /v1/plan`, `splinetrack plan`: exactly one of `map` and `cells`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({
    "map": {"boundary": [[0,0],[10,0],[10,4],[0,4]], "holes": [[[4,1.5],[6,1.5],[6,2.5],[4,2.5]]]},
    "start": [1.0, 1.0], "goal": [9.0, 3.0], "speed": 1.0,
    "parameters": {"clearance": 0.1}
}))]
pub struct PlanRequestDoc {
    /// The free space as a map; it is decomposed as by `decompose`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub map: Option<MapDoc>,
    /// The free space as convex cells (2-D, as in scenarios); overlapping cells are connected.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(min_items = 1, max_items = 10000)]
    pub cells: Option<Vec<CellDoc>>,
    #[schema(value_type = Position)]
    pub start: Vec<f64>,
    #[schema(value_type = Position)]
    pub goal: Vec<f64>,
    /// Nominal speed (m/s) along the route: each segment's duration is its length over it (at
    /// least 1 ms).
    #[schema(value_type = PlanSpeed)]
    pub speed: f64,
    /// As in scenarios; 2-D.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamics: Option<DynamicsDoc>,
    /// As in scenarios; `clearance` also keeps the route away from walls.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parameters: Option<ParametersDoc>,
}

/// A planned, synthesized route.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PlanReport {
    /// For each cell of `scenario`, the index of the free-space cell it is (or, when split, lies in).
    pub route: Vec<usize>,
    /// Cells of the route, one cubic segment each, ready for `solve`, `rollout` and `plot`.
    pub scenario: ScenarioDoc,
    /// The synthesis of `scenario`.
    pub result: SolveReport,
    /// What the planner changed to certify cells, in order.
    pub adjustments: Vec<AdjustmentDoc>,
    /// What became of the map (absent when `cells` were given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub map: Option<MapNotesDoc>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AdjustmentDoc {
    /// Index of the scenario cell (segment) changed, at the time of the change.
    pub cell: usize,
    pub kind: AdjustmentKind,
    /// What changed, with numbers.
    pub detail: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum AdjustmentKind {
    /// The segment's duration was raised to the shortest certified one (the speeds at its switching
    /// points lowered with it, keeping the reference C¹).
    Slowed,
    /// The segment's inner control points were pulled towards its switching points.
    PulledInward,
    /// The cell was cut in two across the middle of its segment, the segment split there.
    Split,
}

impl From<&Plan> for PlanReport {
    fn from(p: &Plan) -> Self {
        PlanReport {
            route: p.route.clone(),
            scenario: ScenarioDoc::from(&p.scenario),
            result: SolveReport::from(&p.solution),
            adjustments: p.adjustments.iter().map(AdjustmentDoc::from).collect(),
            map: None,
        }
    }
}

impl From<&Adjustment> for AdjustmentDoc {
    fn from(a: &Adjustment) -> Self {
        AdjustmentDoc {
            cell: a.cell,
            kind: match a.kind {
                planning::AdjustmentKind::Slowed => AdjustmentKind::Slowed,
                planning::AdjustmentKind::PulledInward => AdjustmentKind::PulledInward,
                planning::AdjustmentKind::Split => AdjustmentKind::Split,
            },
            detail: a.detail.clone(),
        }
    }
}

impl From<&Decomposition> for DecomposeReport {
    fn from(d: &Decomposition) -> Self {
        DecomposeReport {
            cells: d.cells.iter().map(cell_doc).collect(),
            overlaps: d
                .overlaps
                .iter()
                .map(|o| OverlapDoc {
                    a: o.a,
                    b: o.b,
                    area: o.area,
                })
                .collect(),
            free_area: d.free_area,
            map: MapNotesDoc::default(),
            omitted: Vec::new(),
        }
    }
}

impl DecomposeReport {
    /// The answer with what became of the map.
    pub fn with_map(mut self, notes: MapNotesDoc) -> Self {
        self.map = notes;
        self
    }

    /// The answer without what `omit` leaves out, each part's count in `omitted`.
    pub fn omitting(mut self, omit: Omit) -> Self {
        if omit.cells {
            self.omitted.push(OmittedDoc {
                pointer: "/cells".into(),
                count: self.cells.len(),
            });
            self.cells = Vec::new();
        }
        if omit.overlaps {
            self.omitted.push(OmittedDoc {
                pointer: "/overlaps".into(),
                count: self.overlaps.len(),
            });
            self.overlaps = Vec::new();
        }
        self
    }
}

impl PlanReport {
    /// The answer with what became of the map, if one was given.
    pub fn with_map(mut self, notes: Option<MapNotesDoc>) -> Self {
        self.map = notes;
        self
    }
}

/// A validated plan request: the problem, and what became of its map (if it had one).
#[derive(Debug, Clone, PartialEq)]
pub struct PlanInput {
    pub problem: PlanProblem,
    pub notes: Option<MapNotesDoc>,
}

/// A convex polygon as a scenario cell (`-0.0` written as `0.0`).
pub fn cell_doc(c: &ConvexPolygon) -> CellDoc {
    CellDoc {
        vertices: Some(
            c.vertices()
                .iter()
                .map(|v| vec![v.x + 0.0, v.y + 0.0])
                .collect(),
        ),
        halfspaces: None,
    }
}

/// Validates a decomposition request (an occupancy grid's largest free component is used).
pub fn validate_decompose_request(
    doc: &DecomposeRequestDoc,
    limits: &Limits,
) -> Result<MapInput, Invalid> {
    uncancelled(validate_decompose_request_within(
        doc,
        limits,
        &Cancel::never(),
    ))
}

/// As [`validate_decompose_request`], polling `cancel` while reading an occupancy grid.
pub fn validate_decompose_request_within(
    doc: &DecomposeRequestDoc,
    limits: &Limits,
    cancel: &Cancel,
) -> Result<Result<MapInput, Invalid>, Cancelled> {
    validate_map(&doc.map, limits, "/map", Pick::Largest, "", cancel)
}

/// The validation under a token that never fires.
fn uncancelled<T>(r: Result<Result<T, Invalid>, Cancelled>) -> Result<T, Invalid> {
    r.unwrap_or_else(|c| Err(Invalid::one(C::OutOfRange, "", c.to_string())))
}

/// Validates a planning request: the free space, start, goal, speed, dynamics (2-D) and parameters.
/// Whether start and goal lie in the free space is the planner's to say (it needs the cells),
/// except on an occupancy grid, whose free region is the one holding the start.
pub fn validate_plan_request(doc: &PlanRequestDoc, limits: &Limits) -> Result<PlanInput, Invalid> {
    uncancelled(validate_plan_request_within(doc, limits, &Cancel::never()))
}

/// As [`validate_plan_request`], polling `cancel` while reading an occupancy grid.
pub fn validate_plan_request_within(
    doc: &PlanRequestDoc,
    limits: &Limits,
    cancel: &Cancel,
) -> Result<Result<PlanInput, Invalid>, Cancelled> {
    let mut errs = Errors::default();
    let params = parameters(doc.parameters.as_ref(), "/parameters", &mut errs);
    let dynamics = dynamics(doc.dynamics.as_ref(), 2, limits, "/dynamics", &mut errs);
    let start = point(&doc.start, 2, "/start", &mut errs);
    let goal = point(&doc.goal, 2, "/goal", &mut errs);
    let speed = PLAN_SPEED.check(doc.speed, "speed (m/s)", "/speed", &mut errs);
    // an occupancy grid's free component is the one holding the start
    let pick = start.as_ref().map_or(Pick::Largest, |s| {
        Pick::Holding(
            Vector2::new(s[0], s[1]),
            goal.as_ref().map(|g| Vector2::new(g[0], g[1])),
        )
    });
    let (space, notes) = plan_space(
        doc.map.as_ref(),
        doc.cells.as_deref(),
        limits,
        pick,
        cancel,
        &mut errs,
    )?;
    Ok(
        match (errs.is_empty(), space, start, goal, speed, params, dynamics) {
            (true, Some(space), Some(s), Some(g), Some(speed), Some(params), Some(dynamics)) => {
                Ok(PlanInput {
                    problem: PlanProblem {
                        space,
                        start: Vector2::new(s[0], s[1]),
                        goal: Vector2::new(g[0], g[1]),
                        speed,
                        params,
                        dynamics,
                    },
                    notes,
                })
            }
            _ => Err(errs.into_invalid().unwrap_or_else(|| {
                Invalid::one(C::OutOfRange, "", "the plan request is inconsistent")
            })),
        },
    )
}

/// The free space of a request with exactly one of `map` and `cells` (errors pushed; pointers
/// start with `/map` or `/cells`), and what became of its map: of an occupancy grid, the free
/// region `pick` names is used, and reading it polls `cancel`.
pub(crate) fn plan_space(
    map: Option<&MapDoc>,
    cells: Option<&[CellDoc]>,
    limits: &Limits,
    pick: Pick,
    cancel: &Cancel,
    errs: &mut Errors,
) -> Result<(Option<PlanSpace>, Option<MapNotesDoc>), Cancelled> {
    Ok(match (map, cells) {
        (Some(map), None) => match validate_map(map, limits, "/map", pick, "", cancel)? {
            Ok(m) => (Some(PlanSpace::Map(m.space)), Some(m.notes)),
            Err(e) => {
                errs.absorb(e, "");
                (None, None)
            }
        },
        (None, Some(cells)) => (plan_cells(cells, limits, errs).map(PlanSpace::Cells), None),
        _ => {
            errs.push(
                C::AmbiguousFreeSpace,
                "",
                "a plan request has exactly one of `map` and `cells`",
            );
            (None, None)
        }
    })
}

fn plan_cells(docs: &[CellDoc], limits: &Limits, errs: &mut Errors) -> Option<Vec<PlanCell>> {
    if docs.is_empty() {
        errs.push(C::TooSmall, "/cells", "a plan needs at least one cell");
        return None;
    }
    if docs.len() > limits.max_cells {
        errs.push(
            C::TooLarge,
            "/cells",
            format!(
                "{} cells exceed the limit of {}",
                docs.len(),
                limits.max_cells
            ),
        );
        return None;
    }
    let mut out = Vec::with_capacity(docs.len());
    for (e, doc) in docs.iter().enumerate() {
        let at = ptr("/cells", e);
        let Some(c) = cell(doc, 2, 0.0, limits, &at, errs) else {
            continue;
        };
        let pts: Vec<Vector2<f64>> = match c.polygon() {
            Some(ccw) => ccw.to_vec(),
            None => around_centroid(
                c.shrunk_vertices()
                    .iter()
                    .map(|v| Vector2::new(v[0], v[1]))
                    .collect(),
            ),
        };
        match ConvexPolygon::new(pts) {
            Some(polygon) => out.push(PlanCell { polygon, cell: c }),
            None => errs.push(C::Degenerate, at, "the cell has (nearly) no area"),
        }
    }
    (out.len() == docs.len()).then_some(out)
}

/// The vertices of a convex polygon in counter-clockwise order.
fn around_centroid(mut pts: Vec<Vector2<f64>>) -> Vec<Vector2<f64>> {
    let c = pts.iter().sum::<Vector2<f64>>() / pts.len().max(1) as f64;
    pts.sort_by(|a, b| {
        (a.y - c.y)
            .atan2(a.x - c.x)
            .total_cmp(&(b.y - c.y).atan2(b.x - c.x))
    });
    pts
}
