//! Synthesis of a designed reference, and the adjustments that make uncertified cells certify.
//!
//! Each round builds the scenario (through its checked constructors) and synthesizes the cells not
//! solved before (results are cached by the cell's key, so a round re-solves only what changed).
//! Every cell that is not certified is then adjusted, last first (so that splits do not renumber the
//! cells still to adjust):
//!
//! * **slowed**, when its diagnosis names a shortest certified duration `T*`: `T_e ← T*·(1 + m)`
//!   and the speeds at both its switching points are divided by the same factor `λ`. The segment's
//!   control points do not move (its arms are `σ T / 3`), so it certifies as diagnosed; the
//!   neighbours keep C¹ with shorter arms at the shared points and are re-solved. A neighbour that
//!   is slowed in turn shortens this segment's arms, so it may fail again just short of its new
//!   shortest duration: each repeat takes a margin `m` four times the last (from 10⁻³ for a cell
//!   certificate, 10⁻⁶ for a tube, at most 1), so that the durations, which only grow, reach a
//!   timing that certifies in a few rounds instead of creeping towards it. Under an input bound or a
//!   disturbance bound, a slow-down of more than tenfold is a last resort: the segment is split
//!   instead while it can be (smaller cells are what those bounds need).
//! * **pulled inward**, when no duration certifies it (its hull is too close to a wall, or too
//!   large for the input bound): the speeds at its interior switching points are halved, which
//!   pulls `P₁` and `P₂` towards the switching points, deep inside the joints (twice at most).
//! * **split**, after that: the segment is split at `p(T/2)` by de Casteljau (exactly the same
//!   curve, two segments of `T/2`) and the cell is cut to a box around each half's control points,
//!   padded by half the width of the free-space cell: smaller cells and hulls at a fixed pad are
//!   what the input bound and the disturbance margin need (four times at most per segment).
//!
//! Rounds stop when every cell is certified, nothing could be adjusted, or after `max_rounds`;
//! rounds in which every cell left is one a slow-down certifies go on for up to 16 more. A tube
//! plan is therefore partial only where no duration certifies a segment, and that cell's diagnosis
//! in the answer says which bound blocks it.
//!
//! Once every cell is certified, the timing is tightened: each segment slowed more than once is
//! bisected between the longest duration it was seen to fail at and its own (certified), with the
//! certificate itself as the oracle (the candidate's scenario solved through the same
//! [`CellSource`], the segment and both neighbours re-solved); a candidate is kept only when every
//! cell still certifies, so the bracket is monotone and every step keeps a certified plan. Each
//! segment ends within twice the margin of the shortest duration that certifies it with its
//! neighbours as they are.

use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};

use super::reference::Design;
use super::{PlanError, PlanProblem, PlanSettings};
use crate::cancel::{Cancel, Cancelled};
use crate::scenario::Scenario;
use crate::scenario::{Certificate, Parameters};
use crate::synthesis::{CellSolution, CellSource, CellStatus, ScenarioSolution, SynthesisSettings};
use crate::tolerance::{
    DURATION_PRECISION, SLOWDOWN_MARGIN, TUBE_DURATION_PRECISION, TUBE_SLOWDOWN_MARGIN,
};

const MAX_PULLS: u32 = 2;
const MAX_SPLITS: u32 = 4;
/// Slowing a segment by more than this factor is a last resort (a split is tried first).
const MAX_SLOWDOWN: f64 = 10.0;
/// Each slow-down of a segment slowed before takes this many times the previous one's margin
/// above the shortest certified duration (the bracket's upper end grows geometrically)...
const MARGIN_GROWTH: f64 = 4.0;
/// ... up to this margin (the duration at most doubled past the shortest certified one).
const MAX_MARGIN: f64 = 1.0;
/// Passes of the bisection that brings slowed segments down once every cell certifies.
const TIGHTEN_PASSES: usize = 16;
/// Candidates per segment and pass of that bisection (widening steps and halvings).
const TIGHTEN_STEPS: usize = 64;
/// Rounds past `max_rounds` while every cell that is not certified is one a slow-down certifies.
const MAX_TIMING_ROUNDS: usize = 16;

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
            .map_err(PlanError::from_planned_scenario)?;
        let solution = solve_cached(&scenario, &mut cache, &settings.synthesis, source, cancel)?;
        let failing: Vec<usize> = (0..solution.cells.len())
            .filter(|&e| solution.cells[e].status != CellStatus::Certified)
            .collect();
        reproducible &= failing
            .iter()
            .all(|&e| solution.cells[e].status != CellStatus::NumericalFailure);
        let mut changed = false;
        // past `max_rounds`, rounds go on while only slow-downs are left to make: durations then
        // only grow, each repeat by a margin `MARGIN_GROWTH` times the last, so they end
        let timing_only = failing
            .iter()
            .all(|&e| shortest(design, e, &solution.cells[e]).is_some());
        let rounds_left = round < settings.max_rounds
            || (timing_only && round < settings.max_rounds + MAX_TIMING_ROUNDS);
        if !failing.is_empty() && rounds_left {
            for &e in failing.iter().rev() {
                if let Some(a) = adjust(design, e, &solution.cells[e], &params) {
                    adjustments.push(a);
                    changed = true;
                }
            }
        }
        if !changed {
            let (scenario, solution) = if failing.is_empty() {
                let mut done = Done {
                    scenario,
                    solution,
                    cache: &mut cache,
                };
                tighten(
                    design,
                    problem,
                    settings,
                    source,
                    cancel,
                    &mut done,
                    &mut adjustments,
                )?;
                (done.scenario, done.solution)
            } else {
                (scenario, solution)
            };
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
    let shortest = shortest(design, e, sol);
    if let Certificate::Tube { .. } = params.certificate {
        // a tube's bounds cap γρ by the reference's own velocity: slowing is the one remedy (the
        // cell's size does not enter, so pulling and splitting do not help)
        return shortest.map(|s| slow(design, e, s, params));
    }
    // smaller cells help only the input bound and the disturbance margin (which grow with the
    // cell's size); against speed alone, slowing is the remedy
    let split_helps = params.max_input.is_some() || params.disturbance_bound > 0.0;
    if let Some(s) = shortest {
        // a segment slowed more than tenfold is better split, while it can be and it helps
        if s <= MAX_SLOWDOWN * t || design.splits(e) >= MAX_SPLITS || !split_helps {
            return Some(slow(design, e, s, params));
        }
        return split(design, e, clearance).or_else(|| Some(slow(design, e, s, params)));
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

/// The shortest certified duration segment `e`'s diagnosis names, when it is longer than the
/// segment's (what a slow-down certifies).
fn shortest(design: &Design, e: usize, sol: &CellSolution) -> Option<f64> {
    let t = design.duration(e);
    sol.diagnosis
        .as_ref()
        .and_then(|d| d.shortest_duration)
        .filter(|&s| s > t && sol.status == CellStatus::Infeasible)
}

/// The margin of a first slow-down above the shortest certified duration, and the relative
/// precision of the diagnosis' bisection that found it, per certificate.
fn margin_and_precision(params: &Parameters) -> (f64, f64) {
    match params.certificate {
        Certificate::Tube { .. } => (TUBE_SLOWDOWN_MARGIN, TUBE_DURATION_PRECISION),
        Certificate::Cell => (SLOWDOWN_MARGIN, DURATION_PRECISION),
    }
}

/// Slows segment `e`, whose shortest certified duration is `shortest`, to `shortest · (1 + m)`:
/// `m` the certificate's margin times `MARGIN_GROWTH` per earlier slow-down of the segment (the
/// neighbours' slow-downs shortened its arms since, so it did not certify as diagnosed). The
/// bracket's lower end is recorded: the bisection's last duration that failed.
fn slow(design: &mut Design, e: usize, shortest: f64, params: &Parameters) -> Adjustment {
    let (base, precision) = margin_and_precision(params);
    let from = design.duration(e);
    let repeats = design.slowed(e);
    // a repeat: at least as far above the new shortest duration as that lies above the duration
    // that failed (the creep of the last round, again), and at least the grown margin
    let grown = base * MARGIN_GROWTH.powi(repeats.min(32) as i32);
    let creep = if repeats > 0 {
        (shortest - from) / shortest
    } else {
        0.0
    };
    let margin = grown.max(creep).min(MAX_MARGIN);
    let to = shortest * (1.0 + margin);
    design.note_failure(e, from.max(shortest * (1.0 - precision)));
    let lambda = design.slow(e, to);
    let again = if repeats > 0 {
        format!(
            "; slowed {} times, since its neighbours' slow-downs shortened its arms: {margin:.1e} above it",
            repeats + 1
        )
    } else {
        String::new()
    };
    Adjustment {
        cell: e,
        kind: AdjustmentKind::Slowed,
        detail: format!(
            "duration {from:.4} s → {to:.4} s (the shortest certified is {shortest:.4} s{again}); the \
             speeds at its switching points were divided by {lambda:.3} to keep the reference C¹"
        ),
    }
}

/// The plan's current scenario and solution, and the cache of cell solutions.
struct Done<'a> {
    scenario: Scenario,
    solution: ScenarioSolution,
    cache: &'a mut HashMap<String, CellSolution>,
}

/// Once every cell is certified: each slowed segment is brought down to the shortest duration
/// that certifies with its neighbours as they now are, by a bracket and bisection on its duration
/// with the certificate itself as the oracle: a candidate's scenario is built and solved through
/// `source` (only the segment and its two neighbours change) and taken only when every cell is
/// still certified, so the upper end always certifies and the plan with it. The lower end is found
/// by widening steps below the duration (each four times the last) and is raised by every candidate
/// that fails; when the segment itself fails, its diagnosis' shortest duration is the next
/// candidate. A segment brought down lengthens its neighbours' arms again, which may let them come
/// down too: the passes repeat (at most `TIGHTEN_PASSES`) until none moves, so the durations only
/// fall and the search cannot cycle.
fn tighten(
    design: &mut Design,
    problem: &PlanProblem,
    settings: &PlanSettings,
    source: &dyn CellSource,
    cancel: &Cancel,
    done: &mut Done<'_>,
    adjustments: &mut Vec<Adjustment>,
) -> Result<(), PlanError> {
    let (margin, precision) = margin_and_precision(&problem.params);
    let n = design.segments();
    let starts: Vec<f64> = (0..n).map(|e| design.duration(e)).collect();
    let mut floors = vec![0.0; n];
    for _ in 0..TIGHTEN_PASSES {
        let mut any = false;
        for (e, floor) in floors.iter_mut().enumerate() {
            if design.slowed(e) == 0 {
                continue;
            }
            let (mut lo, mut hi) = (0.0, design.duration(e));
            let mut widen = 4.0 * margin;
            let mut hint: Option<f64> = None;
            for _ in 0..TIGHTEN_STEPS {
                if lo > 0.0 && hi - lo <= 2.0 * margin * hi {
                    break;
                }
                let at = match hint.take() {
                    Some(h) if h > lo && h < hi => h,
                    _ if lo > 0.0 => 0.5 * (lo + hi),
                    _ => hi * (1.0 - widen),
                };
                let mut candidate = design.clone();
                candidate.retime(e, at);
                let scenario =
                    candidate.to_scenario(&problem.dynamics, &problem.params, &settings.limits);
                let Ok(scenario) = scenario else {
                    lo = at;
                    continue;
                };
                let solution =
                    solve_cached(&scenario, done.cache, &settings.synthesis, source, cancel)?;
                if solution
                    .cells
                    .iter()
                    .all(|c| c.status == CellStatus::Certified)
                {
                    *design = candidate;
                    done.scenario = scenario;
                    done.solution = solution;
                    hi = at;
                    any = true;
                    widen = (4.0 * widen).min(0.5);
                } else {
                    lo = at;
                    // the segment's own shortest duration, when it is what failed: no shorter
                    // duration certifies it with these neighbours
                    if let Some(s) = shortest(&candidate, e, &solution.cells[e]) {
                        lo = lo.max(s * (1.0 - precision));
                        hint = Some(s * (1.0 + margin));
                    }
                }
            }
            *floor = lo;
        }
        if !any {
            break;
        }
    }
    for e in 0..n {
        let (from, to) = (starts[e], design.duration(e));
        if to < from {
            design.note_failure(e, floors[e]);
            adjustments.push(Adjustment {
                cell: e,
                kind: AdjustmentKind::Slowed,
                detail: format!(
                    "duration {from:.4} s → {to:.4} s: the shortest that certifies it with its \
                     neighbours as they are now (to {:.0e}, by bisection: {:.4} s does not); the \
                     speeds at its switching points were multiplied by {:.5}",
                    2.0 * margin,
                    floors[e],
                    from / to
                ),
            });
        }
    }
    Ok(())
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Dynamics;
    use crate::geometry::{GridPose, GridReading, GridSettings, OccupancyGrid, Pick, P2};
    use crate::planning::{plan, PlanSpace};
    use crate::synthesis::{CellStatus, ScenarioStatus};
    use crate::Limits;

    /// A Nav2-style warehouse grid read as ROS map_server reads it: a 15 m × 9 m hall at `res`
    /// metres per pixel, walls 15 cm thick, six columns of racks 1 m deep in two blocks, 1.2 m
    /// aisles between them and a 1.2 m cross aisle.
    fn warehouse_grid(res: f64) -> PlanSpace {
        let (wm, hm) = (15.0, 9.0);
        let (w, h) = ((wm / res).round() as usize, (hm / res).round() as usize);
        let occupied = |x: f64, y: f64| {
            if x < 0.15 || y < 0.15 || x > wm - 0.15 || y > hm - 0.15 {
                return true;
            }
            (0..6).any(|k| {
                let x0 = 1.5 + 2.2 * k as f64;
                x >= x0 && x <= x0 + 1.0 && ((1.5..=4.0).contains(&y) || (5.2..=7.5).contains(&y))
            })
        };
        let mut px = vec![254u8; w * h];
        for j in 0..h {
            for i in 0..w {
                if occupied((i as f64 + 0.5) * res, (j as f64 + 0.5) * res) {
                    px[(h - 1 - j) * w + i] = 0;
                }
            }
        }
        let pose = GridPose {
            resolution: res,
            origin: P2::new(0.0, 0.0),
            yaw: 0.0,
        };
        let grid = OccupancyGrid::new(w, h, &px, None, &GridReading::default(), pose)
            .expect("a valid grid");
        let limits = Limits::default();
        let settings = GridSettings {
            tolerance: res,
            min_area: 0.0,
            pick: Pick::Largest,
            max_vertices: limits.max_map_vertices,
            max_holes: limits.max_map_holes,
        };
        let space = grid
            .free_space(&settings, &Cancel::never())
            .expect("free space");
        PlanSpace::Map(space.space)
    }

    fn problem(space: PlanSpace, start: P2, goal: P2, speed: f64) -> PlanProblem {
        PlanProblem {
            space,
            start,
            goal,
            speed,
            params: Parameters {
                clearance: 0.25,
                max_speed: Some(1.5),
                disturbance_bound: 0.02,
                certificate: Certificate::Tube { radius: 0.1 },
                ..Parameters::default()
            },
            dynamics: Dynamics::single_integrator(2),
        }
    }

    /// `s` with segment `e` `factor` times as long, its control points kept and its neighbours'
    /// arms at the shared switching points scaled by `1 / factor` (C¹, as the planner retimes).
    fn retimed(s: &Scenario, e: usize, factor: f64) -> Scenario {
        let mut segments = s.segments().to_vec();
        let n = segments.len();
        let scaled = |b: &crate::spline::Bezier, arm: usize, end: usize| {
            let mut p = b.points().clone();
            let d = (p.column(arm) - p.column(end)) / factor;
            p.set_column(arm, &(p.column(end) + d));
            crate::spline::Bezier::new(p, b.duration()).expect("a segment")
        };
        segments[e] = s.segments()[e].with_duration(s.segments()[e].duration() * factor);
        if e > 0 {
            segments[e - 1] = scaled(&s.segments()[e - 1], 2, 3);
        }
        if e + 1 < n {
            segments[e + 1] = scaled(&s.segments()[e + 1], 1, 0);
        }
        Scenario::new(
            s.dynamics().clone(),
            s.cells().to_vec(),
            segments,
            *s.params(),
            &Limits::default(),
        )
        .expect("a valid scenario")
    }

    /// The reported case: a straight run along the bottom aisle of a 3 cm warehouse grid, cut into
    /// three tube pieces. Each piece's slow-down shortens its neighbours' arms, and the planner
    /// before this one crept towards the shortest certified timing (durations 1.684116 s where
    /// 1.684182 s was needed after 16 rounds) and returned a partial plan, though the same route
    /// certifies at 0.9 m/s. Now it certifies, and at the shortest timing: no slowed segment can
    /// be made 0.1 % shorter (its neighbours' arms retimed with it) and keep every cell certified.
    #[test]
    fn coupled_slow_downs_reach_the_shortest_certified_timing() {
        let space = warehouse_grid(0.03);
        let (start, goal) = (P2::new(0.7, 0.7), P2::new(4.3, 0.7));
        let slower = plan(
            &problem(space.clone(), start, goal, 0.9),
            &PlanSettings::default(),
        )
        .expect("a plan");
        assert_eq!(slower.solution.status(), ScenarioStatus::Certified);
        let p = plan(&problem(space, start, goal, 1.0), &PlanSettings::default()).expect("a plan");
        assert_eq!(
            p.solution.status(),
            ScenarioStatus::Certified,
            "{:?}",
            p.adjustments
        );
        let n = p.scenario.segments().len();
        assert_eq!(n, 3, "the route is three pieces");
        // the coupling was met: a segment was slowed again after its neighbours were
        assert!(
            p.adjustments
                .iter()
                .any(|a| a.detail.contains("slowed 2 times")),
            "{:?}",
            p.adjustments
        );
        for e in 0..n {
            let s = retimed(&p.scenario, e, 1.0 - 1e-3);
            let solution = crate::synthesis::solve_scenario(&s, &SynthesisSettings::default());
            let around = e.saturating_sub(1)..(e + 2).min(n);
            assert!(
                around
                    .clone()
                    .any(|k| solution.cells[k].status != CellStatus::Certified),
                "segment {e} certifies 0.1 % shorter: {:?}",
                p.scenario
                    .segments()
                    .iter()
                    .map(|s| s.duration())
                    .collect::<Vec<_>>()
            );
        }
    }

    /// Under a speed bound below the disturbance's own speed β no duration certifies a tube
    /// segment ((T1) and (T3) need β + feed-forward ≤ v̄): the plan makes no adjustment, and each
    /// cell's diagnosis says that no duration helps and names the speed bound as what blocks it.
    #[test]
    fn a_plan_is_partial_only_where_no_duration_certifies() {
        let mut p = problem(
            crate::testing::plus_aisles(),
            P2::new(1.0, 5.0),
            P2::new(10.0, 9.0),
            1.0,
        );
        p.params.max_speed = Some(0.025);
        p.params.disturbance_bound = 0.02;
        let plan = plan(&p, &PlanSettings::default()).expect("a route");
        assert_ne!(plan.solution.status(), ScenarioStatus::Certified);
        assert!(plan.adjustments.is_empty(), "{:?}", plan.adjustments);
        for (e, c) in plan.solution.cells.iter().enumerate() {
            assert_eq!(c.status, CellStatus::Infeasible, "cell {e}");
            let d = c.diagnosis.as_ref().expect("a diagnosis");
            assert_eq!(d.shortest_duration, None, "cell {e}");
            assert!(
                d.blocking.contains(&crate::synthesis::Constraint::MaxSpeed),
                "cell {e}: {:?}",
                d.blocking
            );
            assert!(d.message.contains("no duration certifies"), "{}", d.message);
        }
    }
}
