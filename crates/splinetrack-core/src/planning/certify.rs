//! Synthesis of a designed reference, and the adjustments that make uncertified cells certify.
//!
//! Each round builds the scenario, validates it (`validate_scenario`) and synthesizes the cells not
//! solved before (results are cached by the cell's key, so a round re-solves only what changed).
//! Every cell that is not certified is then adjusted, last first (so that splits do not renumber the
//! cells still to adjust):
//!
//! * **slowed**, when its diagnosis names a shortest certified duration `T*`: `T_e ← T*·(1 + 10⁻³)`
//!   and the speeds at both its switching points are divided by the same factor `λ`. The segment's
//!   control points do not move (its arms are `σ T / 3`), so it certifies as diagnosed; the
//!   neighbours keep C¹ with shorter arms at the shared points and are re-solved. Under an input
//!   bound or a disturbance bound, a slow-down of more than tenfold is a last resort: the segment
//!   is split instead while it can be (smaller cells are what those bounds need).
//! * **pulled inward**, when no duration certifies it (its hull is too close to a wall, or too
//!   large for the input bound): the speeds at its interior switching points are halved, which
//!   pulls `P₁` and `P₂` towards the switching points, deep inside the joints (twice at most).
//! * **split**, after that: the segment is split at `p(T/2)` by de Casteljau (exactly the same
//!   curve, two segments of `T/2`) and the cell is cut to a box around each half's control points,
//!   padded by half the width of the free-space cell: smaller cells and hulls at a fixed pad are
//!   what the input bound and the disturbance margin need (four times at most per segment).
//!
//! Rounds stop when every cell is certified, nothing could be adjusted, or after `max_rounds`.

use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};

use super::reference::Design;
use super::{PlanError, PlanProblem, PlanSettings};
use crate::geometry::{Halfplane, P2};
use crate::scenario::Scenario;
use crate::scenario::{Certificate, Parameters};
use crate::synthesis::{
    solve_cell, CellProblem, CellSolution, CellStatus, ScenarioSolution, SynthesisSettings,
};

const MAX_PULLS: u32 = 2;
const MAX_SPLITS: u32 = 4;
/// Slowing a segment by more than this factor is a last resort (a split is tried first).
const MAX_SLOWDOWN: f64 = 10.0;
/// A slowed tube segment gets this much more than its shortest certified duration (bisected to
/// 1e-8): enough for the neighbours' re-solves to see it certified, little enough to keep speed.
const TUBE_SLOWDOWN_MARGIN: f64 = 1e-6;

/// One change the planner made to certify a cell.
#[derive(Debug, Clone, PartialEq)]
pub struct Adjustment {
    /// Index of the scenario cell (segment) changed, at the time of the change.
    pub cell: usize,
    pub kind: AdjustmentKind,
    /// What changed, with numbers.
    pub detail: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AdjustmentKind {
    /// The segment's duration was raised to the shortest certified one (the speeds at its switching
    /// points lowered with it, keeping the reference C¹).
    Slowed,
    /// The segment's inner control points were pulled towards its switching points.
    PulledInward,
    /// The cell was cut in two across the middle of its segment, the segment split there.
    Split,
}

/// The certified (or best-effort) scenario, its synthesis and the adjustments made.
pub struct Certified {
    pub scenario: Scenario,
    pub solution: ScenarioSolution,
    pub adjustments: Vec<Adjustment>,
}

pub fn certify(
    design: &mut Design,
    problem: &PlanProblem,
    settings: &PlanSettings,
) -> Result<Certified, PlanError> {
    let mut cache: HashMap<String, CellSolution> = HashMap::new();
    let mut adjustments = Vec::new();
    let params = problem.params;
    let mut round = 0;
    loop {
        let scenario = design
            .to_scenario(&problem.dynamics, &params, &settings.limits)
            .map_err(|e| PlanError::Internal(format!("the planned scenario is not valid: {e}")))?;
        let solution = solve_cached(&scenario, &mut cache, &settings.synthesis);
        let failing: Vec<usize> = (0..solution.cells.len())
            .filter(|&e| solution.cells[e].status != CellStatus::Certified)
            .collect();
        let mut changed = false;
        if !failing.is_empty() && round < settings.max_rounds {
            for &e in failing.iter().rev() {
                if let Some(a) = adjust(design, e, &solution.cells[e], &params) {
                    adjustments.push(a);
                    changed = true;
                }
            }
        }
        if !changed {
            return Ok(Certified {
                scenario,
                solution,
                adjustments,
            });
        }
        round += 1;
    }
}

/// Every cell's solution, solving (in parallel) only those whose key is not cached.
fn solve_cached(
    scenario: &Scenario,
    cache: &mut HashMap<String, CellSolution>,
    settings: &SynthesisSettings,
) -> ScenarioSolution {
    let n = scenario.cells().len();
    let keys: Vec<String> = (0..n).map(|e| scenario.cell_key(e)).collect();
    let mut todo: Vec<usize> = Vec::new();
    for e in 0..n {
        if !cache.contains_key(&keys[e]) && !todo.iter().any(|&t| keys[t] == keys[e]) {
            todo.push(e);
        }
    }
    let next = AtomicUsize::new(0);
    let threads = settings.threads.clamp(1, todo.len().max(1));
    let solved: Vec<(usize, CellSolution)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let k = next.fetch_add(1, Ordering::Relaxed);
                        let Some(&e) = todo.get(k) else {
                            break done;
                        };
                        done.push((
                            e,
                            solve_cell(&CellProblem::from_scenario(scenario, e), settings),
                        ));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .filter_map(|w| w.join().ok())
            .flatten()
            .collect()
    });
    for (e, s) in solved {
        cache.insert(keys[e].clone(), s);
    }
    let cells = keys
        .iter()
        .map(|k| {
            cache
                .get(k)
                .cloned()
                .unwrap_or_else(|| CellSolution::failed(None))
        })
        .collect();
    ScenarioSolution {
        id: scenario.id().to_string(),
        cells,
    }
}

fn adjust(
    design: &mut Design,
    e: usize,
    sol: &CellSolution,
    params: &Parameters,
) -> Option<Adjustment> {
    let clearance = super::route_margin(params);
    let t = design.durations[e];
    let shortest = sol
        .diagnosis
        .as_ref()
        .and_then(|d| d.shortest_duration)
        .filter(|&s| s > t && sol.status == CellStatus::Infeasible);
    if let Certificate::Tube { .. } = params.certificate {
        // a tube's bounds cap γρ by the reference's own velocity: slowing is the one remedy (the
        // cell's size does not enter, so pulling and splitting do not help)
        return shortest.map(|s| slow(design, e, s * (1.0 + TUBE_SLOWDOWN_MARGIN), s));
    }
    // smaller cells help only the input bound and the disturbance margin (which grow with the
    // cell's size); against speed alone, slowing is the remedy
    let split_helps = params.max_input.is_some() || params.disturbance_bound > 0.0;
    if let Some(s) = shortest {
        // a segment slowed more than tenfold is better split, while it can be and it helps
        if s <= MAX_SLOWDOWN * t || design.splits[e] >= MAX_SPLITS || !split_helps {
            return Some(slow(design, e, s * (1.0 + 1e-3), s));
        }
        return split(design, e, clearance).or_else(|| Some(slow(design, e, s * (1.0 + 1e-3), s)));
    }
    let last = design.segments();
    let interior: Vec<usize> = [e, e + 1]
        .into_iter()
        .filter(|&i| i > 0 && i < last && design.speeds[i] > 0.0)
        .collect();
    if design.pulled[e] < MAX_PULLS && !interior.is_empty() {
        for &i in &interior {
            design.speeds[i] *= 0.5;
        }
        design.pulled[e] += 1;
        return Some(Adjustment {
            cell: e,
            kind: AdjustmentKind::PulledInward,
            detail: format!(
                "no duration certifies this segment; the speeds at its switching points were halved, \
                 pulling its inner control points towards them (pull {} of {MAX_PULLS})",
                design.pulled[e]
            ),
        });
    }
    if design.splits[e] < MAX_SPLITS {
        return split(design, e, clearance);
    }
    None
}

fn slow(design: &mut Design, e: usize, to: f64, shortest: f64) -> Adjustment {
    let from = design.durations[e];
    let lambda = to / from;
    design.durations[e] = to;
    let last = design.segments();
    for i in [e, e + 1] {
        if i > 0 && i < last {
            design.speeds[i] /= lambda;
        }
    }
    Adjustment {
        cell: e,
        kind: AdjustmentKind::Slowed,
        detail: format!(
            "duration {from:.4} s → {to:.4} s (the shortest certified is {shortest:.4} s); the speeds at its \
             switching points were divided by {lambda:.3} to keep the reference C¹"
        ),
    }
}

/// Splits segment `e` at `p(T/2)` into two halves (de Casteljau) and cell `e` into two smaller
/// cells: the cell cut to a box (in the frame of the velocity at the split) around each half's
/// control points, padded by the clearance plus half the width of the free-space cell's shrunk
/// copy. Both parts contain the split point well inside, so they overlap there; the cells shrink
/// with every split while the pad does not, which is what the input bound and the barriers need.
/// `None` when a part would have no room.
fn split(design: &mut Design, e: usize, clearance: f64) -> Option<Adjustment> {
    let p = design.control_points(e);
    let t = design.durations[e];
    let m = (p[0] + p[1] * 3.0 + p[2] * 3.0 + p[3]) / 8.0;
    let v = (p[3] + p[2] - p[1] - p[0]) * (0.75 / t);
    let (tangent, speed) = if v.norm() > 0.0 {
        (v.normalize(), v.norm())
    } else {
        let d = p[3] - p[0];
        (
            if d.norm() > 0.0 {
                d.normalize()
            } else {
                P2::new(1.0, 0.0)
            },
            0.0,
        )
    };
    let halves = [
        [
            p[0],
            (p[0] + p[1]) * 0.5,
            (p[0] + p[1] * 2.0 + p[2]) * 0.25,
            m,
        ],
        [
            m,
            (p[1] + p[2] * 2.0 + p[3]) * 0.25,
            (p[2] + p[3]) * 0.5,
            p[3],
        ],
    ];
    let pad = clearance + 0.5 * design.widths[e];
    let normal = P2::new(-tangent.y, tangent.x);
    let cell = &design.cells[e];
    let part = |half: &[P2; 4]| -> Option<crate::geometry::ConvexPolygon> {
        let mut c = Some(cell.clone());
        for dir in [tangent, -tangent, normal, -normal] {
            let reach = half
                .iter()
                .map(|q| dir.dot(q))
                .fold(f64::NEG_INFINITY, f64::max);
            c = c.and_then(|c| {
                c.clip(&Halfplane {
                    n: dir,
                    c: reach + pad,
                })
            });
        }
        c
    };
    let (left, right) = (part(&halves[0])?, part(&halves[1])?);
    let tol = 1e-12 * cell.diameter().max(1.0);
    for (part, half) in [(&left, &halves[0]), (&right, &halves[1])] {
        let shrunk = part.shrink(clearance)?;
        if !half.iter().all(|q| shrunk.contains(q, -tol)) {
            return None;
        }
    }
    let splits = design.splits[e] + 1;
    let (from_cell, pulled, width) = (design.route[e], design.pulled[e], design.widths[e]);
    design.route.insert(e + 1, from_cell);
    design.cells[e] = left;
    design.cells.insert(e + 1, right);
    design.given[e] = None;
    design.given.insert(e + 1, None);
    design.points.insert(e + 1, m);
    design.tangents.insert(e + 1, tangent);
    design.speeds.insert(e + 1, speed);
    design.durations[e] = 0.5 * t;
    design.durations.insert(e + 1, 0.5 * t);
    design.pulled.insert(e + 1, pulled);
    design.splits[e] = splits;
    design.splits.insert(e + 1, splits);
    design.widths.insert(e + 1, width);
    Some(Adjustment {
        cell: e,
        kind: AdjustmentKind::Split,
        detail: format!(
            "its cell was cut in two around the halves of its segment, split at p(T/2) = ({:.3}, {:.3}) \
             into two of {:.4} s (parts padded by {:.3} m around each half)",
            m.x,
            m.y,
            0.5 * t,
            pad
        ),
    })
}
