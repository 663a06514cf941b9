//! Documents into validated domain types ("parse, don't validate"): the shape of every document
//! (dimensions, sizes before allocation, every number finite and in its range of
//! [`crate::bounds`]) is checked here, every rule of the method by
//! the core's checked constructors ([`Cell`], [`Bezier`], [`Scenario::new`], …); each failure with
//! its code and pointer, all failures of a document together.

use nalgebra::{DMatrix, DVector, Vector2};

use super::{
    CellDoc, CertificateDoc, DynamicsDoc, HalfspacesDoc, ModelDoc, NoiseDoc, ParametersDoc,
    PushDoc, RolloutDoc, ScenarioDoc, StartRegionDoc,
};
use crate::bounds::{
    reduce_heading, Range, CLEARANCE, COORDINATE, DURATION, ENTRY, LENGTH, MAGNITUDE,
    MAX_COORDINATE, MIN_MAGNITUDE, NOISE, RATE, TIME,
};
use splinetrack_core::dynamics::Dynamics;
use splinetrack_core::error::{ptr, ErrorCode as C, Errors, FieldError, Invalid};
use splinetrack_core::rollout::{
    unicycle_substeps, AgentStart, Clock, Control, Model, Noise, Push, RandomAgents, RateChange,
    RolloutSpec, StartRegion, DEFAULT_DT, DEFAULT_EXTRA_HORIZON, DEFAULT_SAMPLE_EVERY,
};
use splinetrack_core::scenario::{check_containment, Cell, Certificate, Parameters, Scenario};
use splinetrack_core::spline::Bezier;
use splinetrack_core::Limits;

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
    // sizes first: nothing below allocates by a count the document chose before this
    for (count, at, what) in [
        (doc.cells.len(), &cells_ptr, "cells"),
        (doc.segments.len(), &segs_ptr, "segments"),
    ] {
        if count > limits.max_cells {
            errs.push(
                C::TooLarge,
                at,
                format!("{count} {what} exceed the limit of {}", limits.max_cells),
            );
        }
    }
    if let Some(e) = errs.into_invalid() {
        return Err(e);
    }
    let mut errs = Errors::default();
    let params = parameters(doc.parameters.as_ref(), &ptr(base, "parameters"), &mut errs);
    let Some(d) = dimension(doc, limits, base, &mut errs) else {
        return Err(scenario_errors(doc, errs, base));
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
    if !errs.is_empty() {
        // the rules between cells and segments, for the parts that are valid on their own
        let cell_refs: Vec<Option<&Cell>> = cells.iter().map(Option::as_ref).collect();
        let segment_refs: Vec<Option<&Bezier>> = segments.iter().map(Option::as_ref).collect();
        let rules = params.unwrap_or_default();
        if let Err(e) = check_containment(&cell_refs, &segment_refs, &rules) {
            errs.absorb(e, base);
        }
    }
    let cells: Option<Vec<Cell>> = cells.into_iter().collect();
    let segments: Option<Vec<Bezier>> = segments.into_iter().collect();
    match (dynamics, cells, segments, params) {
        (Some(dy), Some(c), Some(s), Some(p)) if errs.is_empty() => {
            Scenario::new(dy, c, s, p, limits).map_err(|e| e.within(base))
        }
        _ => Err(scenario_errors(doc, errs, base)),
    }
}

/// The errors found in the parts, with the count rules the scenario would check too (a
/// document with bad parts still hears that it has no cell or too few segments).
fn scenario_errors(doc: &ScenarioDoc, mut errs: Errors, base: &str) -> Invalid {
    if doc.cells.is_empty() {
        errs.push(
            C::TooSmall,
            ptr(base, "cells"),
            "a scenario needs at least one cell",
        );
    }
    if doc.segments.len() != doc.cells.len() {
        errs.push(
            C::CountMismatch,
            ptr(base, "segments"),
            format!(
                "{} segments for {} cells: segment e belongs to cell e, one each",
                doc.segments.len(),
                doc.cells.len()
            ),
        );
    }
    errs.into_invalid().unwrap_or_else(|| {
        Invalid::from(FieldError {
            code: C::DimensionMismatch,
            pointer: base.to_string(),
            message: "the document is inconsistent".into(),
        })
    })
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
    // each given number in its range (the default where it is out of range: errors are pushed)
    let mut bounded = |v: Option<f64>, name: &str, range: Range| -> Option<f64> {
        v.and_then(|v| range.check(v, name, &ptr(base, name), errs))
    };
    p.max_gain = bounded(doc.max_gain, "max_gain", MAGNITUDE).unwrap_or(p.max_gain);
    p.barrier_rate = bounded(doc.barrier_rate, "barrier_rate", MAGNITUDE).unwrap_or(p.barrier_rate);
    p.clearance = bounded(doc.clearance, "clearance", CLEARANCE).unwrap_or(p.clearance);
    p.disturbance_bound =
        bounded(doc.disturbance_bound, "disturbance_bound", NOISE).unwrap_or(p.disturbance_bound);
    p.max_input = bounded(doc.max_input, "max_input", MAGNITUDE);
    p.max_speed = bounded(doc.max_speed, "max_speed", MAGNITUDE);
    let tube_radius = bounded(doc.tube_radius, "tube_radius", LENGTH);
    match (doc.certificate, doc.tube_radius) {
        (None | Some(CertificateDoc::Cell), None) => {}
        (None | Some(CertificateDoc::Cell), Some(_)) => errs.push(
            C::OutOfRange,
            ptr(base, "tube_radius"),
            "tube_radius is only allowed with \"certificate\": \"tube\"",
        ),
        (Some(CertificateDoc::Tube), None) => errs.push(
            C::TooSmall,
            ptr(base, "tube_radius"),
            "a tube certificate needs tube_radius, the radius ρ (m) of the tube around the reference \
             within which the robot starts",
        ),
        (Some(CertificateDoc::Tube), Some(_)) => {
            p.certificate = Certificate::Tube {
                radius: tube_radius.unwrap_or(1.0),
            };
            if doc.barrier_rate.is_some() {
                errs.push(
                    C::OutOfRange,
                    ptr(base, "barrier_rate"),
                    "barrier_rate has no meaning for a tube certificate (it keeps the robot in its tube, \
                     not off each wall): leave it out",
                );
            }
        }
    }
    let valid = errs.take(p.validate(), base);
    (errs.len() == before)
        .then_some(p)
        .filter(|_| valid.is_some())
}

/// A list of rows as a matrix with `cols` columns, every entry in the range of matrix entries
/// (`None` if ragged or out of range; errors pushed).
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
            if !ENTRY.contains(*v) {
                ok &= ENTRY
                    .check(*v, "matrix entry", &ptr(&ptr(at, i), j), errs)
                    .is_some();
            }
        }
    }
    ok.then(|| DMatrix::from_fn(rows.len(), cols, |i, j| rows[i][j]))
}

/// The largest entry of `row` in magnitude, if at least [`MIN_MAGNITUDE`] (else an error at `at`:
/// a smaller scale would overflow what is computed from its inverse).
fn scale(
    row: impl Iterator<Item = f64>,
    what: &str,
    code: C,
    at: &str,
    errs: &mut Errors,
) -> Option<f64> {
    let m = row.fold(0.0_f64, |m, v| m.max(v.abs()));
    if m < MIN_MAGNITUDE {
        errs.push(
            code,
            at,
            format!("{what}: its largest entry in magnitude is {m:e}, below {MIN_MAGNITUDE:e}"),
        );
        return None;
    }
    Some(m)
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
                matrix(rows, m, &at, errs).filter(|b| {
                    scale(
                        b.iter().copied(),
                        "B is (nearly) zero",
                        C::OutOfRange,
                        &at,
                        errs,
                    )
                    .is_some()
                })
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
        if !COORDINATE.contains(*v) {
            ok &= COORDINATE
                .check(*v, "coordinate (m)", &ptr(at, k), errs)
                .is_some();
        }
    }
    ok.then(|| DVector::from_column_slice(p))
}

/// A cell document as a [`Cell`] of dimension `d` shrunk by `clearance`.
pub(crate) fn cell(
    doc: &CellDoc,
    d: usize,
    clearance: f64,
    limits: &Limits,
    at: &str,
    errs: &mut Errors,
) -> Option<Cell> {
    match (&doc.vertices, &doc.halfspaces) {
        (Some(vs), None) => polygon_cell(vs, d, clearance, limits, at, errs),
        (None, Some(h)) => halfspace_cell(h, d, clearance, limits, at, errs),
        _ => {
            errs.push(
                C::AmbiguousCell,
                at,
                "a cell has exactly one of `vertices` and `halfspaces`",
            );
            None
        }
    }
}

/// A cell given by its vertices (2-D only).
fn polygon_cell(
    vs: &[Vec<f64>],
    d: usize,
    clearance: f64,
    limits: &Limits,
    at: &str,
    errs: &mut Errors,
) -> Option<Cell> {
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
    errs.take(Cell::from_polygon(pts, clearance, limits), at)
}

/// A cell given by its walls `F x ≤ g`, every wall at most [`MAX_COORDINATE`] from the origin.
fn halfspace_cell(
    h: &HalfspacesDoc,
    d: usize,
    clearance: f64,
    limits: &Limits,
    at: &str,
    errs: &mut Errors,
) -> Option<Cell> {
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
    let oat = ptr(&hat, "offsets");
    let mut ok = true;
    for (i, v) in h.offsets.iter().enumerate() {
        ok &= errs.finite(*v, &ptr(&oat, i)).is_some();
    }
    let f = f?;
    if !ok || h.offsets.len() != m {
        return None;
    }
    // every wall at most MAX_COORDINATE from the origin (its offset over its normal's length)
    for (i, (row, g)) in f.row_iter().zip(&h.offsets).enumerate() {
        if scale(
            row.iter().copied(),
            "a wall normal must not be (nearly) zero",
            C::ZeroNormal,
            &ptr(&nat, i),
            errs,
        )
        .is_none()
        {
            ok = false;
            continue;
        }
        let distance = g / row.norm();
        if !COORDINATE.contains(distance) {
            errs.push(
                C::OutOfRange,
                ptr(&oat, i),
                format!(
                    "wall {i} lies {distance:e} m from the origin (its offset over its \
                     normal's length): at most {MAX_COORDINATE:e} m is supported"
                ),
            );
            ok = false;
        }
    }
    if !ok {
        return None;
    }
    let g = DVector::from_column_slice(&h.offsets);
    errs.take(Cell::from_halfspaces(f, g, clearance, limits), at)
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
    if points.len().saturating_sub(1) > limits.max_degree {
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
    let duration = DURATION.check(duration, "duration (s)", &ptr(at, "duration"), errs);
    let (pts, duration) = (pts?, duration?);
    let matrix = if pts.is_empty() {
        DMatrix::zeros(d, 0)
    } else {
        DMatrix::from_columns(&pts)
    };
    errs.take(Bezier::new(matrix, duration), at)
}

/// Validates a rollout document against a validated scenario. `base` as in [`validate_scenario`].
pub fn validate_rollout(
    doc: &RolloutDoc,
    scenario: &Scenario,
    limits: &Limits,
    base: &str,
) -> Result<RolloutSpec, Invalid> {
    let mut errs = Errors::default();
    let (random, total) = agent_count(doc, limits, base)?;
    check_tube_region(random, scenario, base, &mut errs);
    let agents = agent_starts(doc, scenario, base, &mut errs);
    let (dt, horizon, sample_every) = steps(doc, scenario, base, &mut errs);
    if let (Some(dt), Some(h)) = (dt, horizon) {
        let budget = StepBudget {
            dt,
            horizon: h,
            sample_every,
            agents: total,
        };
        check_step_budget(doc, scenario, limits, &budget, base, &mut errs);
    }
    let noise = noise(doc, base, &mut errs);
    let model = model(doc, scenario, base, &mut errs);
    let control = dt.and_then(|dt| control(doc, dt, base, &mut errs));
    let clock = clock(doc, scenario, base, &mut errs);
    if let (Some(h), Some(dt), Some(control)) = (horizon, dt, control) {
        check_late_events(doc, h, dt, &control, base, &mut errs);
    }
    if let Some(e) = errs.into_invalid() {
        return Err(e);
    }
    match (dt, horizon, model, control, clock) {
        (Some(dt), Some(horizon), Some(model), Some(control), Some(clock)) => Ok(RolloutSpec {
            agents,
            random,
            dt,
            horizon,
            noise,
            model,
            sample_every,
            monitor: doc.monitor.unwrap_or(false),
            control,
            clock,
        }),
        _ => Err(Invalid::one(
            C::OutOfRange,
            base,
            "the rollout document is inconsistent",
        )),
    }
}

/// The random agents asked for, and the total of agents (given and random), refused at once
/// (nothing else is worth checking) over the limit.
fn agent_count(
    doc: &RolloutDoc,
    limits: &Limits,
    base: &str,
) -> Result<(Option<RandomAgents>, usize), Invalid> {
    let random = doc.random_agents.as_ref().map(|r| RandomAgents {
        count: r.count,
        seed: r.seed,
        region: match r.region {
            None | Some(StartRegionDoc::Cells) => StartRegion::Cells,
            Some(StartRegionDoc::Tube) => StartRegion::Tube,
        },
    });
    let total = doc
        .agents
        .len()
        .saturating_add(random.map_or(0, |r| r.count));
    if total > limits.max_agents {
        let at = if doc.agents.len() > limits.max_agents {
            ptr(base, "agents")
        } else {
            ptr(&ptr(base, "random_agents"), "count")
        };
        return Err(Invalid::one(
            C::TooLarge,
            at,
            format!("{total} agents exceed the limit of {}", limits.max_agents),
        ));
    }
    Ok((random, total))
}

/// Random agents started in the tube need a tube certificate.
fn check_tube_region(
    random: Option<RandomAgents>,
    scenario: &Scenario,
    base: &str,
    errs: &mut Errors,
) {
    if random.is_some_and(|r| r.region == StartRegion::Tube)
        && scenario.params().certificate.tube_radius().is_none()
    {
        errs.push(
            C::OutOfRange,
            ptr(&ptr(base, "random_agents"), "region"),
            "the region \"tube\" needs a tube certificate (\"certificate\": \"tube\" and a \
             tube_radius in the scenario's parameters): a cell certificate has no tube to start in",
        );
    }
}

/// The agents given: start, heading, cell and pushes of each.
fn agent_starts(
    doc: &RolloutDoc,
    scenario: &Scenario,
    base: &str,
    errs: &mut Errors,
) -> Vec<AgentStart> {
    let d = scenario.dim();
    let aat = ptr(base, "agents");
    let mut agents = Vec::with_capacity(doc.agents.len());
    for (k, a) in doc.agents.iter().enumerate() {
        let at = ptr(&aat, k);
        let start = point(&a.start, d, &ptr(&at, "start"), errs);
        let heading = a.heading.map_or(Some(0.0), |h| {
            errs.finite(h, &ptr(&at, "heading")).map(reduce_heading)
        });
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
        let pushes = pushes(&a.pushes, d, &ptr(&at, "pushes"), errs);
        if let (Some(start), Some(heading), Some(pushes)) = (start, heading, pushes) {
            agents.push(AgentStart {
                start,
                cell: a.cell,
                heading,
                pushes,
            });
        }
    }
    agents
}

/// `dt`, `horizon` and `sample_every`, with their defaults.
fn steps(
    doc: &RolloutDoc,
    scenario: &Scenario,
    base: &str,
    errs: &mut Errors,
) -> (Option<f64>, Option<f64>, u64) {
    let dt = doc.dt.map_or(Some(DEFAULT_DT), |v| {
        DURATION.check(v, "dt", &ptr(base, "dt"), errs)
    });
    let total_duration: f64 = scenario.segments().iter().map(Bezier::duration).sum();
    let horizon = doc
        .horizon
        .map_or(Some(total_duration + DEFAULT_EXTRA_HORIZON), |v| {
            DURATION.check(v, "horizon", &ptr(base, "horizon"), errs)
        });
    let sample_every = doc.sample_every.unwrap_or(DEFAULT_SAMPLE_EVERY);
    if sample_every == 0 {
        errs.push(
            C::NonPositive,
            ptr(base, "sample_every"),
            "sample_every must be at least 1",
        );
    }
    (dt, horizon, sample_every)
}

/// The steps of a rollout, valid each, whose work the limits bound.
struct StepBudget {
    dt: f64,
    horizon: f64,
    sample_every: u64,
    agents: usize,
}

/// The work of the rollout against the limits (steps per agent, agent-steps, path samples), and
/// `dt` within the horizon.
fn check_step_budget(
    doc: &RolloutDoc,
    scenario: &Scenario,
    limits: &Limits,
    budget: &StepBudget,
    base: &str,
    errs: &mut Errors,
) {
    let StepBudget {
        dt,
        horizon: h,
        sample_every,
        agents: total,
    } = *budget;
    // a unicycle's step is RK4 substeps (as many as the closed loop's rate needs at least):
    // the work the agent-steps limit bounds
    let substeps = |dt: f64| match &doc.model {
        Some(ModelDoc::Unicycle { .. }) => unicycle_substeps(dt, scenario.params().max_gain) as f64,
        _ => 1.0,
    };
    // counted as the simulation counts them (RolloutSpec::agent_steps)
    let steps = splinetrack_core::rollout::step_count(h, dt) as f64;
    if steps > limits.max_steps_per_agent as f64 {
        errs.push(
            C::TooLarge,
            ptr(base, "horizon"),
            format!(
                "horizon / dt = {steps} steps per agent exceed the limit of {}",
                limits.max_steps_per_agent
            ),
        );
    } else if steps * total as f64 * substeps(dt) > limits.max_agent_steps as f64 {
        errs.push(
            C::TooLarge,
            ptr(base, "horizon"),
            format!(
                "{total} agents × {steps} steps{} = {} agent-steps exceed the limit of {}: \
                 simulate fewer agents, a shorter horizon or a longer dt",
                match substeps(dt) {
                    1.0 => String::new(),
                    k => format!(" × {k} unicycle substeps per step"),
                },
                steps * total as f64 * substeps(dt),
                limits.max_agent_steps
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

/// The rollout's noise, its size checked.
fn noise(doc: &RolloutDoc, base: &str, errs: &mut Errors) -> Option<Noise> {
    doc.noise.as_ref().and_then(|n| {
        let nat = ptr(base, "noise");
        let (size, field) = match *n {
            NoiseDoc::Gaussian { std, .. } => (std, "std"),
            NoiseDoc::Uniform { bound, .. } => (bound, "bound"),
        };
        let size = NOISE.check(size, &format!("noise {field}"), &ptr(&nat, field), errs)?;
        Some(match *n {
            NoiseDoc::Gaussian { seed, .. } => Noise::Gaussian { std: size, seed },
            NoiseDoc::Uniform { seed, .. } => Noise::Uniform { bound: size, seed },
        })
    })
}

/// The agents' model: the integrator, or a unicycle (2-D single-integrator scenarios only).
fn model(doc: &RolloutDoc, scenario: &Scenario, base: &str, errs: &mut Errors) -> Option<Model> {
    let Some(ModelDoc::Unicycle {
        lookahead,
        max_speed,
        max_turn_rate,
    }) = &doc.model
    else {
        return Some(Model::Integrator);
    };
    let mat = ptr(base, "model");
    if scenario.dim() != 2 || !scenario.dynamics().is_single_integrator() {
        errs.push(
            C::OutOfRange,
            ptr(&mat, "kind"),
            "the unicycle model needs a 2-D scenario with single-integrator dynamics (its look-ahead point obeys q̇ = u)",
        );
    }
    let l = LENGTH.check(*lookahead, "lookahead", &ptr(&mat, "lookahead"), errs);
    let vmax = max_speed.map(|v| MAGNITUDE.check(v, "max_speed", &ptr(&mat, "max_speed"), errs));
    let wmax = max_turn_rate
        .map(|v| MAGNITUDE.check(v, "max_turn_rate", &ptr(&mat, "max_turn_rate"), errs));
    match (l, vmax, wmax) {
        (Some(l), None | Some(Some(_)), None | Some(Some(_))) => Some(Model::Unicycle {
            lookahead: l,
            max_speed: vmax.flatten(),
            max_turn_rate: wmax.flatten(),
        }),
        _ => None,
    }
}

/// Refuses events that would never take effect: a push takes effect when a step starts, a rate
/// change when the tracker is next called (every step, or every control period), so one after
/// the last would never happen.
fn check_late_events(
    doc: &RolloutDoc,
    h: f64,
    dt: f64,
    control: &Control,
    base: &str,
    errs: &mut Errors,
) {
    let steps = splinetrack_core::rollout::step_count(h, dt) - 1;
    let period = control.period_steps(dt);
    let last_step = steps as f64 * dt;
    let last_call = (steps / period * period) as f64 * dt;
    let late = |t: f64, last: f64| t > last + splinetrack_core::tolerance::EVENT_REL * dt;
    let why = |t: f64, last: f64, what: &str| {
        format!(
            "t = {t} s is after the {what} ({last} s, of a {h} s horizon): it would never \
             take effect"
        )
    };
    for (i, c) in doc.rate_schedule.iter().enumerate() {
        if late(c.t, last_call) {
            errs.push(
                C::OutOfRange,
                ptr(&ptr(&ptr(base, "rate_schedule"), i), "t"),
                why(c.t, last_call, "last call of the controller"),
            );
        }
    }
    let aat = ptr(base, "agents");
    for (k, a) in doc.agents.iter().enumerate() {
        for (i, p) in a.pushes.iter().enumerate() {
            if late(p.t, last_step) {
                errs.push(
                    C::OutOfRange,
                    ptr(&ptr(&ptr(&ptr(&aat, k), "pushes"), i), "t"),
                    why(p.t, last_step, "start of the last integration step"),
                );
            }
        }
    }
}

/// The most steps a latency may span (the measurements a rollout keeps per agent).
const MAX_LATENCY_STEPS: f64 = 1000.0;
/// The most pushes of one agent, and rate changes of one rollout.
const MAX_PUSHES: usize = 100;
const MAX_RATE_CHANGES: usize = 1000;

/// `v / dt` when it is a whole number (to 10⁻⁹), else an error at `at`.
fn steps_of(v: f64, dt: f64, what: &str, at: &str, errs: &mut Errors) -> Option<f64> {
    let k = (v / dt).round();
    if (k * dt - v).abs() <= 1e-9 * v.max(dt) {
        return Some(k);
    }
    errs.push(
        C::OutOfRange,
        at,
        format!(
            "{what} = {v} s is not a whole multiple of dt = {dt} s: the rollout integrates in \
             steps of dt (for example {} s)",
            (k.max(1.0) * dt)
        ),
    );
    None
}

/// Continuous control, or a control period with a latency (both whole multiples of `dt`).
fn control(doc: &RolloutDoc, dt: f64, base: &str, errs: &mut Errors) -> Option<Control> {
    let (pat, lat) = (ptr(base, "control_period"), ptr(base, "latency"));
    let period = match doc.control_period {
        None => None,
        Some(v) => {
            let v = DURATION.check(v, "control_period", &pat, errs)?;
            steps_of(v, dt, "control_period", &pat, errs)?;
            Some(v)
        }
    };
    let latency = match doc.latency {
        None => 0.0,
        Some(v) => {
            let v = TIME.check(v, "latency", &lat, errs)?;
            let k = steps_of(v, dt, "latency", &lat, errs)?;
            if k > MAX_LATENCY_STEPS {
                errs.push(
                    C::TooLarge,
                    &lat,
                    format!(
                        "a latency of {k} steps exceeds the limit of {MAX_LATENCY_STEPS}: use a \
                         longer dt"
                    ),
                );
                return None;
            }
            v
        }
    };
    match period {
        Some(period) => Some(Control::Sampled { period, latency }),
        None if latency > 0.0 => {
            errs.push(
                C::OutOfRange,
                lat,
                "a latency needs a control_period: the command computed from an old measurement \
                 is held until the next one (set control_period, for example to dt)",
            );
            None
        }
        None => Some(Control::Continuous),
    }
}

/// The rate changes (in time order, rates in [0, 1]) and the governor (tube certificates only).
fn clock(doc: &RolloutDoc, scenario: &Scenario, base: &str, errs: &mut Errors) -> Option<Clock> {
    let sat = ptr(base, "rate_schedule");
    let mut ok = true;
    if doc.rate_schedule.len() > MAX_RATE_CHANGES {
        errs.push(
            C::TooLarge,
            &sat,
            format!(
                "{} rate changes exceed the limit of {MAX_RATE_CHANGES}",
                doc.rate_schedule.len()
            ),
        );
        return None;
    }
    let mut changes = Vec::with_capacity(doc.rate_schedule.len());
    let mut last = 0.0f64;
    for (i, c) in doc.rate_schedule.iter().enumerate() {
        let at = ptr(&sat, i);
        let t = TIME.check(c.t, "t", &ptr(&at, "t"), errs);
        let rate = RATE.check(c.rate, "rate", &ptr(&at, "rate"), errs);
        match (t, rate) {
            (Some(t), Some(rate)) if t >= last => {
                last = t;
                changes.push(RateChange { t, rate });
            }
            (Some(t), Some(_)) => {
                errs.push(
                    C::OutOfRange,
                    ptr(&at, "t"),
                    format!("t = {t} s comes before the previous change at {last} s: list the changes in time order"),
                );
                ok = false;
            }
            _ => ok = false,
        }
    }
    let governor = match &doc.governor {
        None => None,
        Some(g) => {
            let gat = ptr(base, "governor");
            if scenario.params().certificate.tube_radius().is_none() {
                errs.push(
                    C::OutOfRange,
                    &gat,
                    "the governor needs a tube certificate: it slows the clock as the error nears \
                     the tube's radius, and a cell certificate has no tube",
                );
                ok = false;
                None
            } else {
                let from = g.slow_from.unwrap_or(0.5);
                let at = ptr(&gat, "slow_from");
                match errs
                    .finite(from, &at)
                    .map(splinetrack_core::runtime::Governor::new)
                {
                    Some(Some(governor)) => Some(governor),
                    Some(None) => {
                        errs.push(
                            C::OutOfRange,
                            at,
                            format!("slow_from must lie in [0, 1), got {from}"),
                        );
                        ok = false;
                        None
                    }
                    None => {
                        ok = false;
                        None
                    }
                }
            }
        }
    };
    ok.then_some(Clock { changes, governor })
}

/// An agent's pushes: in time order, displacements of dimension `d`, at most [`MAX_PUSHES`].
fn pushes(docs: &[PushDoc], d: usize, at: &str, errs: &mut Errors) -> Option<Vec<Push>> {
    if docs.len() > MAX_PUSHES {
        errs.push(
            C::TooLarge,
            at,
            format!("{} pushes exceed the limit of {MAX_PUSHES}", docs.len()),
        );
        return None;
    }
    let mut out = Vec::with_capacity(docs.len());
    let mut last = 0.0f64;
    let mut ok = true;
    for (i, p) in docs.iter().enumerate() {
        let pat = ptr(at, i);
        let t = TIME.check(p.t, "t", &ptr(&pat, "t"), errs);
        let by = point(&p.by, d, &ptr(&pat, "by"), errs);
        match (t, by) {
            (Some(t), Some(by)) if t >= last => {
                last = t;
                out.push(Push { t, by });
            }
            (Some(t), Some(_)) => {
                errs.push(
                    C::OutOfRange,
                    ptr(&pat, "t"),
                    format!("t = {t} s comes before the previous push at {last} s: list the pushes in time order"),
                );
                ok = false;
            }
            _ => ok = false,
        }
    }
    ok.then_some(out)
}
