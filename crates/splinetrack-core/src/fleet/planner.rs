//! Prioritized planning in space and time (method §9): the robots, in priority order, each
//! planned by safe interval path planning ([`super::sipp`]) on one roadmap over the free space's
//! cells ([`super::roadmap`]) among the robots planned before it, certified per cell with its tube
//! certificate, and judged by the exact separation test; a robot that finds no path is moved ahead
//! of the robots of its priority and the fleet is planned again.
//!
//! * **Waiting robots.** A robot not planned yet rests at its start until its own departure, which
//!   is not known yet: the robots before it first try to keep clear of every such start for ever,
//!   and only when that leaves them no path are they planned without (the robot at that start
//!   then finds, in its own search, that it must leave before they pass).
//! * **Timing.** Every move runs from rest to rest along [`sipp::PROFILE`], in `length · f`
//!   seconds: `f = HULL_SPEED / speed` makes the largest velocity control point the robot's
//!   nominal speed. When a move is not certified at that pace, the shortest certified duration
//!   of that move is found by bisection with the certificate as the oracle, `f` is raised to
//!   that pace for every robot of the same parameters, and the robot is planned again.

use std::collections::{BinaryHeap, HashMap};

use nalgebra::DMatrix;

use super::roadmap::{Edge, Roadmap};
use super::separation::{first_contact, Stop, Work};
use super::sipp::{self, Busy, NoPath, Occupancy, Profile, Query, HULL_SPEED, PROFILE};
use super::track::{Schedule, Track};
use super::{FleetMember, FleetPlan, FleetProblem, FleetSettings};
use crate::cancel::Cancel;
use crate::error::{ptr, ErrorCode, Errors, Invalid};
use crate::geometry::decompose::overlaps;
use crate::geometry::{decompose, decompose_around, uncovered, ConvexPolygon, P2};
use crate::planning::{Plan, PlanError, PlanSpace};
use crate::scenario::{Cell, Scenario};
use crate::spline::Bezier;
use crate::synthesis::{CellSolution, CellSource, CellStatus, ScenarioSolution};

/// Nodes of the roadmap this much farther apart than two robots at rest need.
const SPACING_MARGIN: f64 = 0.02;
/// A raised pace is this much slower than the shortest certified one.
const PACE_MARGIN: f64 = 1e-3;
/// A move's duration is doubled at most this often looking for a certified one.
const MAX_DOUBLINGS: u32 = 24;
/// Bisection of a move's duration stops at this relative width.
const DURATION_REL: f64 = 1e-6;
/// Rounds of raising the pace for one robot.
const MAX_PACE_ROUNDS: usize = 3;

/// The free space's convex cells, each as given (for cells given as such), and their
/// overlapping pairs.
struct FreeCells {
    cells: Vec<ConvexPolygon>,
    given: Option<Vec<Cell>>,
    pairs: Vec<(usize, usize)>,
}

/// The free space's cells; on a map, with a cell grown around each of the `ends` (a point and
/// the margin a robot keeps there) that no cell holds with that margin (see
/// [`crate::geometry::decompose_around`]).
fn free_cells(
    space: &PlanSpace,
    settings: &FleetSettings,
    ends: &[(P2, f64)],
    cancel: &Cancel,
) -> Result<FreeCells, PlanError> {
    let (cells, given, pointer) = match space {
        PlanSpace::Map(free) => {
            let settings = &settings.plan.decompose;
            let mut d = decompose(free, settings, cancel)
                .map_err(|e| PlanError::from_decompose(e, "/map"))?;
            let uncovered = uncovered(&d.cells, ends);
            if !uncovered.is_empty() {
                d = decompose_around(free, settings, &uncovered, cancel)
                    .map_err(|e| PlanError::from_decompose(e, "/map"))?;
            }
            (d.cells, None, "/map")
        }
        PlanSpace::Cells(cs) => (
            cs.iter().map(|c| c.polygon.clone()).collect(),
            Some(cs.iter().map(|c| c.cell.clone()).collect()),
            "/cells",
        ),
    };
    let pairs = overlaps(&cells, settings.plan.decompose.max_overlaps, cancel)
        .map_err(|e| PlanError::from_decompose(e, pointer))?
        .iter()
        .map(|o| (o.a, o.b))
        .collect();
    Ok(FreeCells {
        cells,
        given,
        pairs,
    })
}

/// One robot's part of the search: its attachment to the roadmap and its distances to its goal.
struct Robot {
    start_edges: Vec<Edge>,
    goal_edges: Vec<Edge>,
    /// Per roadmap node, the shortest length to the goal (infinite: unreachable).
    to_goal: Vec<f64>,
    /// The shortest length from start to goal on the roadmap.
    alone_length: f64,
}

/// Shortest lengths to `goal` over the roadmap and the goal's edges (Dijkstra).
fn lengths_to(map: &Roadmap, goal_edges: &[Edge]) -> Vec<f64> {
    let mut dist = vec![f64::INFINITY; map.len()];
    let mut heap = BinaryHeap::new();
    for e in goal_edges {
        if e.length < dist[e.to] {
            dist[e.to] = e.length;
            heap.push(Near(e.length, e.to));
        }
    }
    while let Some(Near(d, u)) = heap.pop() {
        if d > dist[u] {
            continue;
        }
        for e in map.edges(u) {
            let nd = d + e.length;
            if nd < dist[e.to] {
                dist[e.to] = nd;
                heap.push(Near(nd, e.to));
            }
        }
    }
    dist
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Near(f64, usize);

impl Eq for Near {}

impl Ord for Near {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        other
            .0
            .total_cmp(&self.0)
            .then_with(|| other.1.cmp(&self.1))
    }
}

impl PartialOrd for Near {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

/// Why one attempt at an order failed.
enum Failure {
    /// Robot `robot` found no path, or its path is not separated (`why`), because of the robots
    /// `by` (when known).
    Blocked {
        robot: usize,
        why: String,
        by: Vec<usize>,
    },
    /// A refusal that no order changes.
    Final(PlanError),
}

impl From<PlanError> for Failure {
    fn from(e: PlanError) -> Self {
        Failure::Final(e)
    }
}

impl From<crate::cancel::Cancelled> for Failure {
    fn from(c: crate::cancel::Cancelled) -> Self {
        Failure::Final(c.into())
    }
}

/// Everything fixed for the fleet: its cells, roadmap and robots' attachments.
struct Fleet<'a> {
    problem: &'a FleetProblem,
    settings: &'a FleetSettings,
    source: &'a dyn CellSource,
    cells: Vec<ConvexPolygon>,
    given: Option<Vec<Cell>>,
    map: Roadmap,
    robots: Vec<Robot>,
    profile: Profile,
    slack: f64,
    /// Per robot, seconds per metre of a move (raised when a move does not certify).
    pace: Vec<f64>,
    /// Scenario cells by free-space cell and clearance (bits), built once.
    scenario_cells: HashMap<(usize, u64), Cell>,
    /// Per robot, the earliest it may leave its start (s): 0 unless a robot after it could not
    /// get out of its way.
    delays: Vec<f64>,
}

pub(super) fn plan(
    problem: &FleetProblem,
    settings: &FleetSettings,
    source: &dyn CellSource,
    cancel: &Cancel,
) -> Result<FleetPlan, PlanError> {
    let mut fleet = Fleet::new(problem, settings, source, cancel)?;
    let robots = problem.robots();
    let mut order: Vec<usize> = problem.order().to_vec();
    let mut replans = 0usize;
    // the robots already moved ahead once
    let mut moved: Vec<usize> = Vec::new();
    loop {
        match fleet.attempt(&order, cancel) {
            Ok(members) => {
                let separation = super::report(robots, &tracks_of(&members), settings, cancel)?;
                if let Some(s) = separation.filter(|s| s.min_margin < 0.0) {
                    return Err(PlanError::Internal(format!(
                        "the planned fleet has a negative margin {} between robots {} and {} at t = {}",
                        s.min_margin, s.pair.0, s.pair.1, s.t
                    )));
                }
                return Ok(FleetPlan {
                    members,
                    separation,
                    order,
                    replans,
                });
            }
            Err(Failure::Final(e)) => return Err(e),
            Err(Failure::Blocked { robot, why, by }) => {
                let at = order.iter().position(|&r| r == robot).unwrap_or(0);
                let front = order
                    .iter()
                    .position(|&r| robots[r].priority == robots[robot].priority)
                    .unwrap_or(0);
                let movable = at != front && !moved.contains(&robot);
                let delayable = by
                    .iter()
                    .any(|&b| robots[b].priority == robots[robot].priority);
                if replans >= settings.max_replans || (!movable && !delayable) {
                    return Err(Invalid::one(
                        ErrorCode::NotSeparable,
                        ptr("/robots", robot),
                        format!(
                            "robot `{}` finds no separated path among the robots planned \
                             before it ({}), {}: give it another start or goal, a higher \
                             priority, or plan fewer robots",
                            robots[robot].id,
                            why,
                            if replans == 0 {
                                "and no other order or start delay is allowed (it is first of \
                                 its priority and its way is blocked by robots of a higher one)"
                                    .to_string()
                            } else {
                                format!(
                                    "and {replans} replans with revised orders and start delays \
                                     did not help"
                                )
                            }
                        ),
                    )
                    .into());
                }
                if movable {
                    // ahead of the robots of its priority
                    order.remove(at);
                    order.insert(front, robot);
                    moved.push(robot);
                } else {
                    // moved once already: the robots in its way leave later, so that it can get
                    // out of their way first (a bay, a side aisle)
                    // (only robots of its own priority: those of a higher one never wait for it)
                    let cap = fleet.longest_delay();
                    for &b in by
                        .iter()
                        .filter(|&&b| robots[b].priority == robots[robot].priority)
                    {
                        fleet.delays[b] = if fleet.delays[b] > 0.0 {
                            (2.0 * fleet.delays[b]).min(cap)
                        } else {
                            fleet.first_delay(b)
                        };
                    }
                }
                replans += 1;
            }
        }
    }
}

fn tracks_of(members: &[FleetMember]) -> Vec<Track> {
    members
        .iter()
        .map(|m| Track::new(m.plan.scenario.segments(), &m.schedule))
        .collect()
}

impl<'a> Fleet<'a> {
    fn new(
        problem: &'a FleetProblem,
        settings: &'a FleetSettings,
        source: &'a dyn CellSource,
        cancel: &Cancel,
    ) -> Result<Fleet<'a>, PlanError> {
        let FreeCells {
            cells,
            given,
            pairs,
        } = free_cells(
            problem.space(),
            settings,
            &(problem.robots().iter())
                .flat_map(|r| [(r.start, r.reach()), (r.goal, r.reach())])
                .collect::<Vec<_>>(),
            cancel,
        )?;
        let robots = problem.robots();
        let margin = robots.iter().map(|r| r.reach()).fold(0.0, f64::max);
        let spacing = 2.0 * margin * (1.0 + SPACING_MARGIN);
        let Some(map) = Roadmap::build(
            &cells,
            &pairs,
            margin,
            spacing,
            settings.max_roadmap_nodes,
            cancel,
        )?
        else {
            return Err(Invalid::one(
                ErrorCode::TooLarge,
                "/robots",
                format!(
                    "the roadmap of this free space at a spacing of {spacing:.3} m (twice the \
                     largest clearance plus tube radius) needs more than {} nodes: plan on a \
                     smaller map, or with larger robots",
                    settings.max_roadmap_nodes
                ),
            )
            .into());
        };
        // the work of the searches grows with robots × nodes: refused before any search
        let work = robots.len().saturating_mul(map.len());
        if work > settings.max_fleet_work {
            return Err(Invalid::one(
                ErrorCode::TooLarge,
                "/robots",
                format!(
                    "{} robots on a roadmap of {} nodes ({work} robot-nodes) exceed the limit of \
                     {} robot-nodes: plan fewer robots, or on a smaller map",
                    robots.len(),
                    map.len(),
                    settings.max_fleet_work
                ),
            )
            .into());
        }
        let mut errs = Errors::default();
        let mut attached = Vec::with_capacity(robots.len());
        for (j, r) in robots.iter().enumerate() {
            let at = ptr("/robots", j);
            let mut start_edges = map.attach(&r.start, r.reach());
            let goal_edges = map.attach(&r.goal, r.reach());
            for (edges, name, code) in [
                (&start_edges, "start", ErrorCode::StartOutside),
                (&goal_edges, "goal", ErrorCode::GoalOutside),
            ] {
                if edges.is_empty() {
                    errs.push(
                        code,
                        ptr(&at, name),
                        format!(
                            "the {name} of robot `{}` lies in no cell of the free space shrunk by \
                             its clearance plus tube radius ({:.3} m)",
                            r.id,
                            r.reach()
                        ),
                    );
                }
            }
            // straight from start to goal where one cell holds both and they are as near as
            // two neighbouring nodes (a longer straight move would hold a whole wide cell)
            let n = map.len();
            let starts: Vec<usize> = start_edges.iter().map(|e| e.cell).collect();
            for e in &goal_edges {
                if starts.contains(&e.cell) && !start_edges.iter().any(|s| s.to == n + 1) {
                    let length = (r.goal - r.start).norm();
                    if length > 0.0 && length <= map.link_reach() {
                        start_edges.push(Edge {
                            to: n + 1,
                            cell: e.cell,
                            length,
                        });
                    }
                }
            }
            let to_goal = lengths_to(&map, &goal_edges);
            let alone_length = start_edges
                .iter()
                .map(|e| e.length + if e.to == n + 1 { 0.0 } else { to_goal[e.to] })
                .fold(f64::INFINITY, f64::min);
            if !start_edges.is_empty() && !goal_edges.is_empty() && !alone_length.is_finite() {
                errs.push(
                    ErrorCode::NoRoute,
                    ptr(&at, "goal"),
                    format!(
                        "no route links the start of robot `{}` to its goal on the roadmap of \
                         the free space shrunk by {:.3} m: they lie in parts joined only by \
                         passages too narrow for it, or not at all",
                        r.id,
                        r.reach()
                    ),
                );
            }
            attached.push(Robot {
                start_edges,
                goal_edges,
                to_goal,
                alone_length,
            });
        }
        errs.check()?;
        let scale = cells.iter().map(|c| c.diameter()).fold(1.0, f64::max);
        let pace = robots.iter().map(|r| HULL_SPEED / r.speed).collect();
        Ok(Fleet {
            problem,
            settings,
            source,
            cells,
            given,
            map,
            robots: attached,
            profile: Profile::new(),
            slack: 1e-6 * scale,
            delays: vec![0.0; robots.len()],
            pace,
            scenario_cells: HashMap::new(),
        })
    }

    /// Plans every robot in `order`; the members by robot index.
    fn attempt(&mut self, order: &[usize], cancel: &Cancel) -> Result<Vec<FleetMember>, Failure> {
        let robots = self.problem.robots();
        let margin = self.map.margin();
        let bucket = (4.0 * self.map.spacing()).max(1e-3);
        let mut planned = Occupancy::new(bucket, margin);
        let mut waiting = Occupancy::new(bucket, margin);
        let starts: Vec<usize> = robots
            .iter()
            .enumerate()
            .map(|(k, r)| {
                waiting.add(Busy {
                    a: r.start,
                    b: r.start,
                    t0: 0.0,
                    t1: f64::INFINITY,
                    reach: r.reach(),
                    rest: true,
                    owner: k,
                })
            })
            .collect();
        let mut members: Vec<Option<FleetMember>> = vec![None; robots.len()];
        let mut tracks: Vec<(usize, Track)> = Vec::with_capacity(robots.len());
        let mut work = Work::new(self.settings.max_subdivisions, cancel);
        for &j in order {
            waiting.set_live(starts[j], false);
            let mut rounds = 0;
            let (plan, schedule, arrival) = loop {
                let path = match self.search(j, &[&planned, &waiting], cancel)? {
                    Ok(p) => p,
                    Err(NoPath::OverBudget) => return Err(self.over_budget(j).into()),
                    Err(NoPath::Exhausted) => match self.search(j, &[&planned], cancel)? {
                        Ok(p) => p,
                        Err(NoPath::OverBudget) => return Err(self.over_budget(j).into()),
                        Err(NoPath::Exhausted) => {
                            let (why, by) = self.blocked_why(j, &planned);
                            return Err(Failure::Blocked { robot: j, why, by });
                        }
                    },
                };
                let (plan, schedule) = self.certify(j, &path, cancel)?;
                match self.uncertified(&plan) {
                    None => break (plan, schedule, path.arrival()),
                    Some(e) if rounds < MAX_PACE_ROUNDS => {
                        self.raise_pace(j, &plan, e, cancel)?;
                        rounds += 1;
                    }
                    Some(e) => {
                        return Err(PlanError::Invalid(self.uncertified_refusal(j, &plan, e)).into())
                    }
                }
            };
            let track = Track::new(plan.scenario.segments(), &schedule);
            for (i, other) in &tracks {
                let need = robots[j].reach() + robots[*i].reach();
                match first_contact(&track, other, need, false, &mut work) {
                    Ok(None) => {}
                    Ok(Some(c)) => {
                        return Err(Failure::Blocked {
                            robot: j,
                            by: vec![*i],
                            why: format!(
                                "the exact separation test cannot certify it at least {need:.3} m \
                                 from robot `{}` at t = {:.3} s ({:.4} m there)",
                                robots[*i].id, c.t, c.distance
                            ),
                        })
                    }
                    Err(Stop::Cancelled(c)) => return Err(Failure::Final(c.into())),
                    Err(Stop::OverBudget) => return Err(self.over_budget(j).into()),
                }
            }
            for piece in busy_pieces(&plan, &schedule, robots[j].reach(), j) {
                planned.add(piece);
            }
            let alone = self.robots[j].alone_length * self.pace[j];
            tracks.push((j, track));
            members[j] = Some(FleetMember {
                plan,
                schedule,
                alone,
                arrival,
            });
        }
        members
            .into_iter()
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| Failure::Final(PlanError::Internal("the order missed a robot".into())))
    }

    /// Robot `j`'s shortest way alone, as roadmap nodes from its start to its goal.
    fn way_alone(&self, j: usize) -> Vec<usize> {
        let r = &self.robots[j];
        let n = self.map.len();
        let mut way = Vec::new();
        let mut at = r
            .start_edges
            .iter()
            .filter(|e| e.to < n)
            .min_by(|a, b| (a.length + r.to_goal[a.to]).total_cmp(&(b.length + r.to_goal[b.to])))
            .map(|e| e.to);
        while let Some(u) = at {
            if way.len() > n || !r.to_goal[u].is_finite() {
                break;
            }
            way.push(u);
            if r.goal_edges
                .iter()
                .any(|e| e.to == u && (e.length - r.to_goal[u]).abs() <= 1e-9 * (1.0 + e.length))
            {
                break;
            }
            at = self
                .map
                .edges(u)
                .iter()
                .filter(|e| r.to_goal[e.to] < r.to_goal[u])
                .min_by(|a, b| {
                    (a.length + r.to_goal[a.to]).total_cmp(&(b.length + r.to_goal[b.to]))
                })
                .map(|e| e.to);
        }
        way
    }

    /// Who is in robot `j`'s way, and where: the first cell of its shortest way alone that a
    /// robot planned before it uses, and those robots.
    fn blocked_why(&self, j: usize, planned: &Occupancy) -> (String, Vec<usize>) {
        let robots = self.problem.robots();
        let me = &robots[j];
        for u in self.way_alone(j) {
            let p = self.map.nodes()[u];
            let owners = planned.owners_near(&p, me.reach());
            if owners.is_empty() {
                continue;
            }
            let names: Vec<String> = owners
                .iter()
                .map(|&k| format!("`{}`", robots[k].id))
                .collect();
            let cell = self.map.cells_at(&p).first().copied();
            let place = match cell {
                Some(c) => {
                    let (lo, hi) = self.cells[c].bbox();
                    format!(
                        "cell {c} of the free space (x ∈ [{:.2}, {:.2}], y ∈ [{:.2}, {:.2}])",
                        lo.x, hi.x, lo.y, hi.y
                    )
                }
                None => format!("({:.2}, {:.2})", p.x, p.y),
            };
            return (
                format!(
                    "its shortest way runs through {place}, which robot(s) {} use, and no wait or \
                     other way on the roadmap gets it past them",
                    names.join(", ")
                ),
                owners,
            );
        }
        (
            "every path on the roadmap meets one of them, waiting included".into(),
            Vec::new(),
        )
    }

    /// The longest start delay worth imposing: every robot's time alone, one after the other.
    fn longest_delay(&self) -> f64 {
        self.robots
            .iter()
            .zip(&self.pace)
            .map(|(r, p)| r.alone_length * p)
            .filter(|t| t.is_finite())
            .sum::<f64>()
            .max(1.0)
    }

    /// The first start delay imposed on robot `j`: the time it takes for two moves between
    /// neighbouring nodes.
    fn first_delay(&self, j: usize) -> f64 {
        2.0 * self.map.link_reach() * self.pace[j]
    }

    fn over_budget(&self, j: usize) -> PlanError {
        let s = self.settings;
        Invalid::one(
            ErrorCode::TooLarge,
            ptr("/robots", j),
            format!(
                "planning robot `{}` among the robots before it needs more search than the \
                 limits ({} states of its search, {} subdivisions of the separation tests for \
                 the fleet): plan fewer robots, or on a smaller map",
                self.problem.robots()[j].id,
                s.max_search_states,
                s.max_subdivisions
            ),
        )
        .into()
    }

    fn search(
        &self,
        j: usize,
        occupancy: &[&Occupancy],
        cancel: &Cancel,
    ) -> Result<Result<sipp::Path, NoPath>, crate::cancel::Cancelled> {
        let r = &self.robots[j];
        let robot = &self.problem.robots()[j];
        let pace = self.pace[j];
        let duration = move |length: f64| length * pace;
        let to_goal = &r.to_goal;
        let heuristic = move |u: usize| to_goal.get(u).map_or(0.0, |d| d * pace);
        let q = Query {
            map: &self.map,
            occupancy,
            profile: &self.profile,
            start: robot.start,
            goal: robot.goal,
            start_edges: &r.start_edges,
            goal_edges: &r.goal_edges,
            reach: robot.reach(),
            slack: self.slack,
            duration: &duration,
            earliest_departure: self.delays[j],
            max_states: self.settings.max_search_states,
        };
        sipp::plan(&q, &heuristic, cancel)
    }

    fn scenario_cell(&mut self, c: usize, clearance: f64) -> Result<Cell, PlanError> {
        let key = (c, clearance.to_bits());
        if let Some(cell) = self.scenario_cells.get(&key) {
            return Ok(cell.clone());
        }
        let limits = &self.settings.plan.limits;
        let made = match &self.given {
            Some(given) => given[c].with_clearance(clearance, limits),
            None => Cell::from_polygon(
                self.cells[c]
                    .vertices()
                    .iter()
                    .map(|v| nalgebra::Vector2::new(v.x + 0.0, v.y + 0.0))
                    .collect(),
                clearance,
                limits,
            ),
        }
        .map_err(|e| {
            PlanError::Internal(format!("free-space cell {c} is not a valid cell: {e}"))
        })?;
        self.scenario_cells.insert(key, made.clone());
        Ok(made)
    }

    /// Robot `j`'s path as a scenario, synthesized, and its schedule.
    fn certify(
        &mut self,
        j: usize,
        path: &sipp::Path,
        cancel: &Cancel,
    ) -> Result<(Plan, Schedule), PlanError> {
        let robot = &self.problem.robots()[j];
        let params = robot.params;
        let mut cells = Vec::with_capacity(path.moves.len());
        let mut segments = Vec::with_capacity(path.moves.len());
        let mut waits = Vec::with_capacity(path.moves.len());
        let mut clock = 0.0;
        for (k, &(cell, depart, duration)) in path.moves.iter().enumerate() {
            cells.push(self.scenario_cell(cell, params.clearance)?);
            segments.push(segment(&path.points[k], &path.points[k + 1], duration)?);
            waits.push((depart - clock).max(0.0));
            clock = depart + duration;
        }
        let limits = &self.settings.plan.limits;
        let scenario = Scenario::new(
            self.problem.dynamics().clone(),
            cells,
            segments,
            params,
            limits,
        )
        .map_err(PlanError::from_planned_scenario)?;
        let solution = solve_all(&scenario, self.source, &self.settings.plan, cancel)?;
        let durations: Vec<f64> = path.moves.iter().map(|m| m.2).collect();
        let schedule = Schedule::from_waits(&waits, &durations);
        let reproducible = solution
            .cells
            .iter()
            .all(|c| c.status != CellStatus::NumericalFailure);
        Ok((
            Plan {
                route: path.moves.iter().map(|m| m.0).collect(),
                scenario,
                solution,
                adjustments: Vec::new(),
                reproducible,
            },
            schedule,
        ))
    }

    fn uncertified(&self, plan: &Plan) -> Option<usize> {
        plan.solution
            .cells
            .iter()
            .position(|c| c.status != CellStatus::Certified)
    }

    /// The shortest certified duration of segment `e` of `plan` (bracket, then bisection with
    /// the certificate as the oracle); the pace of every robot with robot `j`'s parameters and
    /// speed raised to it.
    fn raise_pace(
        &mut self,
        j: usize,
        plan: &Plan,
        e: usize,
        cancel: &Cancel,
    ) -> Result<(), Failure> {
        let seg = &plan.scenario.segments()[e];
        let (a, b) = (seg.first(), seg.last());
        let (a, b) = (P2::new(a[0], a[1]), P2::new(b[0], b[1]));
        let length = (b - a).norm();
        let cell = plan.scenario.cells()[e].clone();
        let certified = |t: f64| -> Result<bool, PlanError> {
            cancel.check()?;
            let sc = Scenario::new(
                self.problem.dynamics().clone(),
                vec![cell.clone()],
                vec![segment(&a, &b, t)?],
                *plan.scenario.params(),
                &self.settings.plan.limits,
            )
            .map_err(|e| PlanError::Internal(format!("a re-timed move is not valid: {e}")))?;
            Ok(self
                .source
                .cell(&sc, 0, &self.settings.plan.synthesis)
                .status
                == CellStatus::Certified)
        };
        let mut lo = seg.duration();
        let mut hi = lo;
        let mut found = false;
        for _ in 0..MAX_DOUBLINGS {
            hi *= 2.0;
            if certified(hi)? {
                found = true;
                break;
            }
            lo = hi;
        }
        if !found {
            return Err(Failure::Final(PlanError::Invalid(
                self.uncertified_refusal(j, plan, e),
            )));
        }
        while hi - lo > DURATION_REL * hi {
            let mid = 0.5 * (lo + hi);
            if certified(mid)? {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let pace = hi / length.max(f64::MIN_POSITIVE) * (1.0 + PACE_MARGIN);
        let robots = self.problem.robots();
        let me = &robots[j];
        for (k, r) in robots.iter().enumerate() {
            if r.params == me.params && r.speed == me.speed {
                self.pace[k] = self.pace[k].max(pace);
            }
        }
        Ok(())
    }

    fn uncertified_refusal(&self, j: usize, plan: &Plan, e: usize) -> Invalid {
        let robot = &self.problem.robots()[j];
        let why = plan.solution.cells[e]
            .diagnosis
            .as_ref()
            .map(|d| d.message.clone())
            .unwrap_or_else(|| "no diagnosis".into());
        Invalid::one(
            ErrorCode::UncertifiedRoute,
            ptr("/robots", j),
            format!(
                "no duration certifies move {e} of robot `{}` (from its cell {}) with its tube \
                 certificate: {why}",
                robot.id, plan.route[e]
            ),
        )
    }
}

/// A move from `a` to `b` in `duration` seconds along [`PROFILE`].
fn segment(a: &P2, b: &P2, duration: f64) -> Result<Bezier, PlanError> {
    let d = b - a;
    let points = DMatrix::from_fn(2, PROFILE.len(), |k, i| a[k] + d[k] * PROFILE[i] + 0.0);
    Bezier::new(points, duration)
        .map_err(|e| PlanError::Internal(format!("a planned move is not a valid segment: {e}")))
}

/// Every cell of `scenario` from `source`, in parallel.
fn solve_all(
    scenario: &Scenario,
    source: &dyn CellSource,
    settings: &crate::planning::PlanSettings,
    cancel: &Cancel,
) -> Result<ScenarioSolution, PlanError> {
    let n = scenario.cells().len();
    let cells = crate::parallel::map_indexed(n, settings.synthesis.threads, |e| {
        if cancel.is_cancelled() {
            return CellSolution::failed(None);
        }
        source.cell(scenario, e, &settings.synthesis)
    });
    cancel.check()?;
    Ok(ScenarioSolution {
        id: scenario.id().to_string(),
        cells: cells
            .into_iter()
            .map(|c| c.unwrap_or_else(|| CellSolution::failed(None)))
            .collect(),
    })
}

/// The pieces of a planned robot's track, for the robots after it.
fn busy_pieces(plan: &Plan, schedule: &Schedule, reach: f64, owner: usize) -> Vec<Busy> {
    let track = Track::new(plan.scenario.segments(), schedule);
    track
        .pieces()
        .iter()
        .map(|p| {
            let first = p.points.column(0);
            let last = p.points.column(p.points.ncols() - 1);
            Busy {
                a: P2::new(first[0], first[1]),
                b: P2::new(last[0], last[1]),
                t0: p.t0,
                t1: p.t1,
                reach,
                rest: p.is_rest(),
                owner,
            }
        })
        .collect()
}
