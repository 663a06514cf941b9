//! Documents into validated domain types ("parse, don't validate"): every rule of SPEC §1 and every
//! size limit, each failure with its code and pointer, all failures of a document together.

use nalgebra::{DMatrix, DVector, Vector2};

use super::{CellDoc, DynamicsDoc, Limits, ModelDoc, ParametersDoc, RolloutDoc, ScenarioDoc};
use crate::dynamics::Dynamics;
use crate::error::{ptr, ErrorCode as C, Errors, Invalid};
use crate::geometry::{validate_polygon, PolygonError, Polytope, PolytopeError};
use crate::rollout::{
    AgentStart, Model, Noise, RandomAgents, RolloutSpec, DEFAULT_DT, DEFAULT_EXTRA_HORIZON,
    DEFAULT_SAMPLE_EVERY,
};
use crate::scenario::{Cell, Parameters, Scenario};
use crate::spline::Bezier;

/// Relative tolerance for "a point lies in a cell" and "two points are equal".
const POINT_TOL: f64 = 1e-9;

/// Validates a scenario document. `base` is the JSON pointer of the document inside its request
/// (`""` at the top level, `"/scenario"` inside a rollout request).
pub fn validate_scenario(
    doc: &ScenarioDoc,
    limits: &Limits,
    base: &str,
) -> Result<Scenario, Invalid> {
    let mut errs = Errors::default();
    let cells_ptr = ptr(base, "cells");
    let segs_ptr = ptr(base, "segments");
    if doc.cells.is_empty() {
        errs.push(
            C::TooSmall,
            &cells_ptr,
            "a scenario needs at least one cell",
        );
    }
    if doc.cells.len() > limits.max_cells {
        errs.push(
            C::TooLarge,
            &cells_ptr,
            format!(
                "{} cells exceed the limit of {}",
                doc.cells.len(),
                limits.max_cells
            ),
        );
        return Err(Invalid(errs.into_vec()));
    }
    if doc.segments.len() != doc.cells.len() {
        errs.push(
            C::CountMismatch,
            &segs_ptr,
            format!(
                "{} segments for {} cells: segment e belongs to cell e, one each",
                doc.segments.len(),
                doc.cells.len()
            ),
        );
    }
    if doc.segments.len() > limits.max_cells {
        errs.push(
            C::TooLarge,
            &segs_ptr,
            format!(
                "{} segments exceed the limit of {}",
                doc.segments.len(),
                limits.max_cells
            ),
        );
        return Err(Invalid(errs.into_vec()));
    }
    let params = parameters(doc.parameters.as_ref(), &ptr(base, "parameters"), &mut errs);
    let Some(d) = dimension(doc, limits, base, &mut errs) else {
        return Err(Invalid(errs.into_vec()));
    };
    let dynamics = dynamics(
        doc.dynamics.as_ref(),
        d,
        limits,
        &ptr(base, "dynamics"),
        &mut errs,
    );
    let clearance = params.as_ref().map_or(0.0, |p| p.clearance);
    let cells: Vec<Option<Cell>> = doc
        .cells
        .iter()
        .enumerate()
        .map(|(e, c)| cell(c, d, clearance, limits, &ptr(&cells_ptr, e), &mut errs))
        .collect();
    let segments: Vec<Option<Bezier>> = doc
        .segments
        .iter()
        .enumerate()
        .map(|(e, s)| {
            segment(
                &s.control_points,
                s.duration,
                d,
                limits,
                &ptr(&segs_ptr, e),
                &mut errs,
            )
        })
        .collect();
    containment(&cells, &segments, clearance, &segs_ptr, &mut errs);
    if !errs.is_empty() {
        return Err(Invalid(errs.into_vec()));
    }
    // Every part is Some when no error was pushed.
    let cells: Option<Vec<Cell>> = cells.into_iter().collect();
    let segments: Option<Vec<Bezier>> = segments.into_iter().collect();
    match (dynamics, cells, segments, params) {
        (Some(dy), Some(c), Some(s), Some(p)) => Ok(Scenario::new(dy, c, s, p)),
        _ => Err(Invalid(vec![crate::error::FieldError {
            code: C::DimensionMismatch,
            pointer: base.to_string(),
            message: "the document is inconsistent".into(),
        }])),
    }
}

/// The dimension `d`, from the first cell that tells it; every other size is checked against it.
fn dimension(doc: &ScenarioDoc, limits: &Limits, base: &str, errs: &mut Errors) -> Option<usize> {
    let from_cell = doc
        .cells
        .iter()
        .find_map(|c| match (&c.vertices, &c.halfspaces) {
            (Some(_), None) => Some(2),
            (None, Some(h)) => h.normals.first().map(Vec::len),
            _ => None,
        });
    let from_segment = doc
        .segments
        .iter()
        .find_map(|s| s.control_points.first().map(Vec::len));
    let d = from_cell.or(from_segment);
    match d {
        None => {
            if !doc.cells.is_empty() {
                errs.push(
                    C::DimensionMismatch,
                    ptr(base, "cells"),
                    "no cell tells the dimension (give vertices or normals)",
                );
            }
            None
        }
        Some(0) => {
            errs.push(
                C::TooSmall,
                ptr(base, "cells"),
                "the dimension must be at least 1",
            );
            None
        }
        Some(d) if d > limits.max_dimension => {
            errs.push(
                C::TooLarge,
                ptr(base, "cells"),
                format!(
                    "dimension {d} exceeds the limit of {}",
                    limits.max_dimension
                ),
            );
            None
        }
        Some(d) => Some(d),
    }
}

pub(crate) fn parameters(
    doc: Option<&ParametersDoc>,
    base: &str,
    errs: &mut Errors,
) -> Option<Parameters> {
    let mut p = Parameters::default();
    let Some(doc) = doc else { return Some(p) };
    let before = errs.len();
    let mut check = |v: Option<f64>, name: &str, strictly: bool, target: &mut f64| {
        if let Some(v) = v {
            let at = ptr(base, name);
            if errs.finite(v, &at).is_none() {
                return;
            }
            if strictly && v <= 0.0 {
                errs.push(
                    C::NonPositive,
                    at,
                    format!("{name} must be positive, got {v}"),
                );
            } else if !strictly && v < 0.0 {
                errs.push(
                    C::Negative,
                    at,
                    format!("{name} must not be negative, got {v}"),
                );
            } else {
                *target = v;
            }
        }
    };
    check(doc.max_gain, "max_gain", true, &mut p.max_gain);
    check(doc.barrier_rate, "barrier_rate", true, &mut p.barrier_rate);
    check(doc.clearance, "clearance", false, &mut p.clearance);
    check(
        doc.disturbance_bound,
        "disturbance_bound",
        false,
        &mut p.disturbance_bound,
    );
    let mut u = 0.0;
    check(doc.max_input, "max_input", true, &mut u);
    if doc.max_input.is_some() {
        p.max_input = Some(u);
    }
    (errs.len() == before).then_some(p)
}

/// A list of rows as a matrix with `cols` columns (`None` if ragged or non-finite; errors pushed).
fn matrix(rows: &[Vec<f64>], cols: usize, at: &str, errs: &mut Errors) -> Option<DMatrix<f64>> {
    let mut ok = true;
    for (i, row) in rows.iter().enumerate() {
        if row.len() != cols {
            errs.push(
                C::DimensionMismatch,
                ptr(at, i),
                format!("row has {} entries, expected {cols}", row.len()),
            );
            ok = false;
            continue;
        }
        for (j, v) in row.iter().enumerate() {
            // the pointer is built only for a bad value: this loop is on every request's path
            if !v.is_finite() {
                ok &= errs.finite(*v, &ptr(&ptr(at, i), j)).is_some();
            }
        }
    }
    ok.then(|| DMatrix::from_fn(rows.len(), cols, |i, j| rows[i][j]))
}

pub(crate) fn dynamics(
    doc: Option<&DynamicsDoc>,
    d: usize,
    limits: &Limits,
    base: &str,
    errs: &mut Errors,
) -> Option<Dynamics> {
    let Some(doc) = doc else {
        return Some(Dynamics::single_integrator(d));
    };
    let a = match &doc.a {
        None => Some(DMatrix::zeros(d, d)),
        Some(rows) => {
            let at = ptr(base, "a");
            if rows.len() != d {
                errs.push(
                    C::DimensionMismatch,
                    &at,
                    format!("A has {} rows, expected d = {d}", rows.len()),
                );
                None
            } else {
                matrix(rows, d, &at, errs)
            }
        }
    };
    let b = match &doc.b {
        None => Some(DMatrix::identity(d, d)),
        Some(rows) => {
            let at = ptr(base, "b");
            let m = rows.first().map_or(0, Vec::len);
            if rows.len() != d {
                errs.push(
                    C::DimensionMismatch,
                    &at,
                    format!("B has {} rows, expected d = {d}", rows.len()),
                );
                None
            } else if m == 0 {
                errs.push(C::TooSmall, &at, "B needs at least one column (input)");
                None
            } else if m > limits.max_inputs {
                errs.push(
                    C::TooLarge,
                    &at,
                    format!("{m} inputs exceed the limit of {}", limits.max_inputs),
                );
                None
            } else {
                matrix(rows, m, &at, errs)
            }
        }
    };
    match Dynamics::new(a?, b?) {
        Ok(dy) => Some(dy),
        Err(e) => {
            errs.push(
                C::NotFullyActuated,
                ptr(base, "b"),
                format!(
                    "B has rank {} but the method needs rank d = {}: every position direction must be directly \
                     actuated (a system whose position is not, like a double integrator, has relative degree two)",
                    e.rank, e.dim
                ),
            );
            None
        }
    }
}

pub(crate) fn point(p: &[f64], d: usize, at: &str, errs: &mut Errors) -> Option<DVector<f64>> {
    if p.len() != d {
        errs.push(
            C::DimensionMismatch,
            at,
            format!("point has {} coordinates, expected d = {d}", p.len()),
        );
        return None;
    }
    let mut ok = true;
    for (k, v) in p.iter().enumerate() {
        if !v.is_finite() {
            ok &= errs.finite(*v, &ptr(at, k)).is_some();
        }
    }
    ok.then(|| DVector::from_column_slice(p))
}

pub(crate) fn cell(
    doc: &CellDoc,
    d: usize,
    clearance: f64,
    limits: &Limits,
    at: &str,
    errs: &mut Errors,
) -> Option<Cell> {
    let (region, polygon) = match (&doc.vertices, &doc.halfspaces) {
        (Some(vs), None) => {
            let vat = ptr(at, "vertices");
            if d != 2 {
                errs.push(
                    C::DimensionMismatch,
                    &vat,
                    format!("vertex lists describe 2-D cells; this scenario has d = {d}"),
                );
                return None;
            }
            if vs.len() > limits.max_walls_per_cell {
                errs.push(
                    C::TooLarge,
                    &vat,
                    format!(
                        "{} vertices exceed the limit of {} walls",
                        vs.len(),
                        limits.max_walls_per_cell
                    ),
                );
                return None;
            }
            let pts: Option<Vec<DVector<f64>>> = vs
                .iter()
                .enumerate()
                .map(|(i, v)| point(v, 2, &ptr(&vat, i), errs))
                .collect();
            let pts: Vec<Vector2<f64>> = pts?.iter().map(|p| Vector2::new(p[0], p[1])).collect();
            match validate_polygon(&pts) {
                Ok(orientation) => (Polytope::from_polygon(&pts, orientation), Some(pts)),
                Err(e) => {
                    let (code, at, msg) = match e {
                        PolygonError::TooFew { count } => (C::TooSmall, vat, format!("a polygon needs at least 3 vertices, got {count}")),
                        PolygonError::Repeated { vertex, first } => {
                            (C::RepeatedVertex, ptr(&vat, vertex), format!("vertex {vertex} repeats vertex {first}"))
                        }
                        PolygonError::Collinear { vertex } => (
                            C::Degenerate,
                            ptr(&vat, vertex),
                            format!("vertex {vertex} is collinear with its neighbours; drop it"),
                        ),
                        PolygonError::SelfIntersecting { edge_a, edge_b } => (
                            C::SelfIntersecting,
                            ptr(&vat, edge_b),
                            format!("edge {edge_a} and edge {edge_b} of the polygon cross or touch"),
                        ),
                        PolygonError::NonConvex { vertex } => (
                            C::NonConvex,
                            ptr(&vat, vertex),
                            format!("the polygon is not convex: it turns the other way at vertex {vertex}"),
                        ),
                    };
                    errs.push(code, at, msg);
                    return None;
                }
            }
        }
        (None, Some(h)) => {
            let hat = ptr(at, "halfspaces");
            let nat = ptr(&hat, "normals");
            let m = h.normals.len();
            if m > limits.max_walls_per_cell {
                errs.push(
                    C::TooLarge,
                    &nat,
                    format!(
                        "{m} walls exceed the limit of {}",
                        limits.max_walls_per_cell
                    ),
                );
                return None;
            }
            if h.offsets.len() != m {
                errs.push(
                    C::DimensionMismatch,
                    ptr(&hat, "offsets"),
                    format!("{} offsets for {m} normals", h.offsets.len()),
                );
            }
            let f = matrix(&h.normals, d, &nat, errs);
            let mut ok = true;
            for (i, v) in h.offsets.iter().enumerate() {
                ok &= errs.finite(*v, &ptr(&ptr(&hat, "offsets"), i)).is_some();
            }
            let f = f?;
            if !ok || h.offsets.len() != m {
                return None;
            }
            let region = match Polytope::from_halfspaces(f, DVector::from_column_slice(&h.offsets))
            {
                Ok(p) => p,
                Err(PolytopeError::ZeroNormal { wall }) => {
                    errs.push(
                        C::ZeroNormal,
                        ptr(&nat, wall),
                        "a wall normal must not be zero",
                    );
                    return None;
                }
                Err(e) => {
                    errs.push(C::EmptyCell, &hat, e.to_string());
                    return None;
                }
            };
            (region, None)
        }
        _ => {
            errs.push(
                C::AmbiguousCell,
                at,
                "a cell has exactly one of `vertices` and `halfspaces`",
            );
            return None;
        }
    };
    // Half-space cells may be unbounded; polygons never are.
    if polygon.is_none() {
        match region.is_bounded() {
            Ok(true) => {}
            Ok(false) => {
                errs.push(
                    C::UnboundedCell,
                    at,
                    "the cell is unbounded: its walls do not enclose a region",
                );
                return None;
            }
            Err(e) => {
                errs.push(
                    C::EmptyCell,
                    at,
                    format!("the cell could not be analysed ({e}); check that its walls enclose a bounded region"),
                );
                return None;
            }
        }
    }
    let shrunk = region.shrink(clearance);
    let subsets = shrunk.vertex_subsets();
    if subsets > limits.max_vertex_subsets {
        errs.push(
            C::TooLarge,
            at,
            format!(
                "{} walls in {d} dimensions need {subsets} wall subsets for vertex enumeration, over the limit of {}",
                shrunk.walls(),
                limits.max_vertex_subsets
            ),
        );
        return None;
    }
    let vertices = match (&polygon, clearance == 0.0) {
        (Some(given), true) => given
            .iter()
            .map(|v| DVector::from_column_slice(v.as_slice()))
            .collect(),
        _ => match shrunk.vertices(limits.max_vertex_subsets) {
            Ok(vs) => vs,
            Err(e) => {
                errs.push(
                    C::EmptyCell,
                    at,
                    format!("the cell could not be analysed ({e}); check that its walls enclose a bounded region"),
                );
                return None;
            }
        },
    };
    // A bounded polytope is empty without vertices and flat when they span less than d dimensions.
    if affine_dimension(&vertices, region.scale()) < d {
        // the inscribed radius (one LP) only on this error path, to say how far off the cell is
        let radius = region.chebyshev().map_or(0.0, |(_, r)| r);
        let message = if clearance > 0.0 && radius > 1e-9 * region.scale() {
            format!(
                "the cell is empty once shrunk by the clearance {clearance} m (its largest inscribed ball has radius {radius:.6} m)"
            )
        } else {
            "the cell is empty or flat: its walls enclose no interior".to_string()
        };
        errs.push(C::EmptyCell, at, message);
        return None;
    }
    Some(Cell {
        region,
        shrunk,
        shrunk_vertices: vertices,
        polygon,
    })
}

/// The dimension of the affine hull of `points` (0 for none or one point).
fn affine_dimension(points: &[DVector<f64>], scale: f64) -> usize {
    let Some(first) = points.first() else {
        return 0;
    };
    if points.len() == 1 {
        return 0;
    }
    let diffs = DMatrix::from_columns(&points[1..].iter().map(|p| p - first).collect::<Vec<_>>());
    diffs.svd(false, false).rank(1e-9 * scale)
}

fn segment(
    points: &[Vec<f64>],
    duration: f64,
    d: usize,
    limits: &Limits,
    at: &str,
    errs: &mut Errors,
) -> Option<Bezier> {
    let pat = ptr(at, "control_points");
    let dur = ptr(at, "duration");
    let duration_ok = match errs.finite(duration, &dur) {
        Some(t) if t > 0.0 => true,
        Some(t) => {
            errs.push(
                C::NonPositive,
                &dur,
                format!("duration must be positive, got {t} s"),
            );
            false
        }
        None => false,
    };
    if points.len() < 2 {
        errs.push(
            C::TooSmall,
            &pat,
            format!(
                "a segment needs at least 2 control points (degree ≥ 1), got {}",
                points.len()
            ),
        );
        return None;
    }
    if points.len() - 1 > limits.max_degree {
        errs.push(
            C::TooLarge,
            &pat,
            format!(
                "degree {} exceeds the limit of {}",
                points.len() - 1,
                limits.max_degree
            ),
        );
        return None;
    }
    let pts: Option<Vec<DVector<f64>>> = points
        .iter()
        .enumerate()
        .map(|(i, p)| point(p, d, &ptr(&pat, i), errs))
        .collect();
    let pts = pts?;
    duration_ok.then(|| Bezier::new(DMatrix::from_columns(&pts), duration))
}

/// Control points inside their shrunk cells, continuity, and switching points in the next shrunk cell.
fn containment(
    cells: &[Option<Cell>],
    segments: &[Option<Bezier>],
    clearance: f64,
    segs_ptr: &str,
    errs: &mut Errors,
) {
    for (e, (cell, seg)) in cells.iter().zip(segments).enumerate() {
        let (Some(cell), Some(seg)) = (cell, seg) else {
            continue;
        };
        let tol = POINT_TOL * cell.region.scale();
        let sat = ptr(segs_ptr, e);
        for i in 0..=seg.degree() {
            let p = seg.points().column(i).into_owned();
            let slack = cell.shrunk.min_slack(&p);
            if slack < -tol {
                errs.push(
                    C::OutsideCell,
                    ptr(&ptr(&sat, "control_points"), i),
                    format!("control point is {:.3} m outside cell {e} shrunk by the clearance {clearance} m", -slack),
                );
            }
        }
        if let (Some(Some(next_cell)), Some(Some(next))) = (cells.get(e + 1), segments.get(e + 1)) {
            let end = seg.last();
            let gap = (&end - next.first()).amax();
            if gap > tol {
                errs.push(
                    C::Discontinuous,
                    ptr(&ptr(&ptr(segs_ptr, e + 1), "control_points"), 0),
                    format!("the first control point of segment {} must equal the last of segment {e} (they differ by {gap:.3e})", e + 1),
                );
            }
            let slack = next_cell.shrunk.min_slack(&end);
            if slack < -tol {
                errs.push(
                    C::SwitchingPointOutside,
                    ptr(&ptr(&sat, "control_points"), seg.degree()),
                    format!(
                        "the switching point is {:.3} m outside cell {} shrunk by the clearance: it must lie in the overlap of cells {e} and {}",
                        -slack,
                        e + 1,
                        e + 1
                    ),
                );
            }
        }
    }
}

/// Validates a rollout document against a validated scenario. `base` as in [`validate_scenario`].
pub fn validate_rollout(
    doc: &RolloutDoc,
    scenario: &Scenario,
    limits: &Limits,
    base: &str,
) -> Result<RolloutSpec, Invalid> {
    let mut errs = Errors::default();
    let d = scenario.dim();
    let aat = ptr(base, "agents");
    let random = doc.random_agents.as_ref().map(|r| RandomAgents {
        count: r.count,
        seed: r.seed,
    });
    let total = doc
        .agents
        .len()
        .saturating_add(random.map_or(0, |r| r.count));
    if total > limits.max_agents {
        let at = if doc.agents.len() > limits.max_agents {
            aat.clone()
        } else {
            ptr(&ptr(base, "random_agents"), "count")
        };
        errs.push(
            C::TooLarge,
            at,
            format!("{total} agents exceed the limit of {}", limits.max_agents),
        );
        return Err(Invalid(errs.into_vec()));
    }
    let mut agents = Vec::with_capacity(doc.agents.len());
    for (k, a) in doc.agents.iter().enumerate() {
        let at = ptr(&aat, k);
        let start = point(&a.start, d, &ptr(&at, "start"), &mut errs);
        let heading = a
            .heading
            .map_or(Some(0.0), |h| errs.finite(h, &ptr(&at, "heading")));
        if let Some(c) = a.cell {
            if c >= scenario.cells().len() {
                errs.push(
                    C::UnknownCell,
                    ptr(&at, "cell"),
                    format!(
                        "cell {c} does not exist (the scenario has {})",
                        scenario.cells().len()
                    ),
                );
                continue;
            }
        }
        if let (Some(start), Some(heading)) = (start, heading) {
            agents.push(AgentStart {
                start,
                cell: a.cell,
                heading,
            });
        }
    }
    let positive = |v: f64, at: &str, errs: &mut Errors| -> Option<f64> {
        let v = errs.finite(v, at)?;
        if v <= 0.0 {
            errs.push(C::NonPositive, at, format!("must be positive, got {v}"));
            return None;
        }
        Some(v)
    };
    let dt = doc.dt.map_or(Some(DEFAULT_DT), |v| {
        positive(v, &ptr(base, "dt"), &mut errs)
    });
    let total_duration: f64 = scenario.segments().iter().map(Bezier::duration).sum();
    let horizon = doc
        .horizon
        .map_or(Some(total_duration + DEFAULT_EXTRA_HORIZON), |v| {
            positive(v, &ptr(base, "horizon"), &mut errs)
        });
    let sample_every = doc.sample_every.unwrap_or(DEFAULT_SAMPLE_EVERY);
    if sample_every == 0 {
        errs.push(
            C::NonPositive,
            ptr(base, "sample_every"),
            "sample_every must be at least 1",
        );
    }
    if let (Some(dt), Some(h)) = (dt, horizon) {
        let steps = (h / dt).ceil();
        if steps > limits.max_steps_per_agent as f64 {
            errs.push(
                C::TooLarge,
                ptr(base, "horizon"),
                format!(
                    "horizon / dt = {steps} steps per agent exceed the limit of {}",
                    limits.max_steps_per_agent
                ),
            );
        } else if sample_every > 0 {
            let samples = (steps / sample_every as f64 + 2.0) * total as f64;
            if samples > limits.max_path_samples as f64 {
                errs.push(
                    C::TooLarge,
                    ptr(base, "sample_every"),
                    format!(
                        "{samples} path samples exceed the limit of {}: sample less often",
                        limits.max_path_samples
                    ),
                );
            }
        }
        if dt > h {
            errs.push(
                C::OutOfRange,
                ptr(base, "dt"),
                format!("dt = {dt} s exceeds the horizon {h} s"),
            );
        }
    }
    let noise = doc.noise.as_ref().and_then(|n| {
        let at = ptr(&ptr(base, "noise"), "std");
        let std = errs.finite(n.std, &at)?;
        if std < 0.0 {
            errs.push(
                C::Negative,
                at,
                format!("noise std must not be negative, got {std}"),
            );
            return None;
        }
        Some(Noise { std, seed: n.seed })
    });
    let model = match &doc.model {
        None | Some(ModelDoc::Integrator) => Some(Model::Integrator),
        Some(ModelDoc::Unicycle {
            lookahead,
            max_speed,
            max_turn_rate,
        }) => {
            let mat = ptr(base, "model");
            if d != 2 || !scenario.dynamics().is_single_integrator() {
                errs.push(
                    C::OutOfRange,
                    ptr(&mat, "kind"),
                    "the unicycle model needs a 2-D scenario with single-integrator dynamics (its look-ahead point obeys q̇ = u)",
                );
            }
            let l = positive(*lookahead, &ptr(&mat, "lookahead"), &mut errs);
            let vmax = max_speed.map(|v| positive(v, &ptr(&mat, "max_speed"), &mut errs));
            let wmax = max_turn_rate.map(|v| positive(v, &ptr(&mat, "max_turn_rate"), &mut errs));
            match (l, vmax, wmax) {
                (Some(l), None | Some(Some(_)), None | Some(Some(_))) => Some(Model::Unicycle {
                    lookahead: l,
                    max_speed: vmax.flatten(),
                    max_turn_rate: wmax.flatten(),
                }),
                _ => None,
            }
        }
    };
    if !errs.is_empty() {
        return Err(Invalid(errs.into_vec()));
    }
    match (dt, horizon, model) {
        (Some(dt), Some(horizon), Some(model)) => Ok(RolloutSpec {
            agents,
            random,
            dt,
            horizon,
            noise,
            model,
            sample_every,
        }),
        _ => Err(Invalid(vec![crate::error::FieldError {
            code: C::OutOfRange,
            pointer: base.to_string(),
            message: "the rollout document is inconsistent".into(),
        }])),
    }
}
