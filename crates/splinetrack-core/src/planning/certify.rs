//! Synthesis of a designed reference, and the adjustments that make uncertified cells certify.
//!
//! Each round builds the scenario (through its checked constructors) and synthesizes the cells not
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
use crate::cancel::{Cancel, Cancelled};
use crate::scenario::Scenario;
use crate::scenario::{Certificate, Parameters};
use crate::synthesis::{CellSolution, CellSource, CellStatus, ScenarioSolution, SynthesisSettings};
use crate::tolerance::{SLOWDOWN_MARGIN, TUBE_SLOWDOWN_MARGIN};

const MAX_PULLS: u32 = 2;
const MAX_SPLITS: u32 = 4;
/// Slowing a segment by more than this factor is a last resort (a split is tried first).
const MAX_SLOWDOWN: f64 = 10.0;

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
    /// No round met a numerical failure (which a solver's time limit on a busy machine may
    /// cause): the same problem is planned the same way again.
    pub reproducible: bool,
}

pub fn certify(
    design: &mut Design,
    problem: &PlanProblem,
    settings: &PlanSettings,
    source: &dyn CellSource,
    cancel: &Cancel,
) -> Result<Certified, PlanError> {
    let mut cache: HashMap<String, CellSolution> = HashMap::new();
    let mut adjustments = Vec::new();
    let params = problem.params;
    let mut round = 0;
    let mut reproducible = true;
    loop {
        let scenario = design
            .to_scenario(&problem.dynamics, &params, &settings.limits)
            .map_err(|e| {
                if e.is_too_large() {
                    // the route (or its splits) needs more cells, walls... than the limits allow
                    PlanError::Invalid(e)
                } else {
                    PlanError::Internal(format!("the planned scenario is not valid: {e}"))
                }
            })?;
        let solution = solve_cached(&scenario, &mut cache, &settings.synthesis, source, cancel)?;
        let failing: Vec<usize> = (0..solution.cells.len())
            .filter(|&e| solution.cells[e].status != CellStatus::Certified)
            .collect();
        reproducible &= failing
            .iter()
            .all(|&e| solution.cells[e].status != CellStatus::NumericalFailure);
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
                reproducible,
            });
        }
        round += 1;
    }
}

/// Every cell's solution, asking `source` (in parallel, polling `cancel` per cell) only for
/// those whose key is not in the plan's own cache.
fn solve_cached(
    scenario: &Scenario,
    cache: &mut HashMap<String, CellSolution>,
    settings: &SynthesisSettings,
    source: &dyn CellSource,
    cancel: &Cancel,
) -> Result<ScenarioSolution, Cancelled> {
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
                        if cancel.is_cancelled() {
                            break done;
                        }
                        done.push((e, source.cell(scenario, e, settings)));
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
    cancel.check()?;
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
    Ok(ScenarioSolution {
        id: scenario.id().to_string(),
        cells,
    })
}

fn adjust(
    design: &mut Design,
    e: usize,
    sol: &CellSolution,
    params: &Parameters,
) -> Option<Adjustment> {
    let clearance = super::route_margin(params);
    let t = design.duration(e);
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
        if s <= MAX_SLOWDOWN * t || design.splits(e) >= MAX_SPLITS || !split_helps {
            return Some(slow(design, e, s * (1.0 + SLOWDOWN_MARGIN), s));
        }
        return split(design, e, clearance)
            .or_else(|| Some(slow(design, e, s * (1.0 + SLOWDOWN_MARGIN), s)));
    }
    if design.pulled(e) < MAX_PULLS && design.pull_inward(e) {
        return Some(Adjustment {
            cell: e,
            kind: AdjustmentKind::PulledInward,
            detail: format!(
                "no duration certifies this segment; the speeds at its switching points were halved, \
                 pulling its inner control points towards them (pull {} of {MAX_PULLS})",
                design.pulled(e)
            ),
        });
    }
    if design.splits(e) < MAX_SPLITS {
        return split(design, e, clearance);
    }
    None
}

fn slow(design: &mut Design, e: usize, to: f64, shortest: f64) -> Adjustment {
    let from = design.duration(e);
    let lambda = design.slow(e, to);
    Adjustment {
        cell: e,
        kind: AdjustmentKind::Slowed,
        detail: format!(
            "duration {from:.4} s → {to:.4} s (the shortest certified is {shortest:.4} s); the speeds at its \
             switching points were divided by {lambda:.3} to keep the reference C¹"
        ),
    }
}

/// Splits segment `e` in two (see [`Design::split`]).
fn split(design: &mut Design, e: usize, clearance: f64) -> Option<Adjustment> {
    let done = design.split(e, clearance)?;
    Some(Adjustment {
        cell: e,
        kind: AdjustmentKind::Split,
        detail: format!(
            "its cell was cut in two around the halves of its segment, split at p(T/2) = ({:.3}, {:.3}) \
             into two of {:.4} s (parts padded by {:.3} m around each half)",
            done.at.x, done.at.y, done.half, done.pad
        ),
    })
}
