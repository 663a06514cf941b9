//! Fleets: many robots on one free space, each on its own certified route, with a certified
//! separation between every two of them (method §9).
//!
//! With tube certificates (method §7) robot `i` stays within `ρ_i` of its reference `p_i(t)` at
//! every moment, whatever the disturbance within its bound, and at every clock rate in `[0, 1]` —
//! so also while its reference waits (rate 0). On a shared clock, if
//! `‖p_i(t) − p_j(t)‖ ≥ ρ_i + ρ_j + c_i + c_j` for every `t` (`c` = each robot's clearance, its
//! footprint about the controlled point), robots `i` and `j` never touch.
//!
//! 1. Prioritized planning, by priority and then in request order: each robot's route is planned alone with the
//!    single-robot planner ([`crate::planning`]), and must be certified on every cell;
//! 2. it is scheduled against the robots before it (module `schedule`): the smallest start delay
//!    and holds at its switching points such that its [`Track`] keeps its distance from theirs,
//!    tested exactly ([`separation`]);
//! 3. the smallest margin over all pairs is reported with a certified lower bound.
//!
//! Where waiting cannot help — an earlier robot parked at its goal on the route — the robot is
//! planned again on the map less a disc about that goal (of the parked robot's `c + ρ`; the
//! planner keeps the reference the robot's own `c + ρ` from it), and scheduled again; the robots
//! it goes around are listed in its answer. A robot that still cannot be scheduled is refused
//! with `not_separable`, naming the pair and the place.

pub mod rollout;
pub(crate) mod schedule;
pub mod separation;
pub mod track;
pub mod validate;

use nalgebra::DVector;

use crate::cancel::{Cancel, Cancelled};
use crate::dynamics::Dynamics;
use crate::error::{ptr, ErrorCode, Errors, Invalid};
use crate::geometry::P2;
use crate::limits::Limits;
use crate::planning::{
    plan_with, route_margin, Plan, PlanError, PlanProblem, PlanSettings, PlanSpace,
};
use crate::scenario::Parameters;
use crate::synthesis::{CellSource, CellStatus};

pub use separation::{Closest, Contact, Stop, Work};
pub use track::{Hold, Piece, Schedule, Track};

use schedule::{Blocked, Earlier, Search};

/// One robot of a fleet: its own start, goal, nominal speed and parameters (a tube certificate).
#[derive(Debug, Clone, PartialEq)]
pub struct FleetRobot {
    pub id: String,
    pub start: P2,
    pub goal: P2,
    pub speed: f64,
    pub params: Parameters,
    /// Robots of higher priority are planned first (and so never wait for those of lower);
    /// among equal priorities, the earlier in the problem first.
    pub priority: u32,
}

impl FleetRobot {
    /// How far the robot may be from its reference's point and still be inside its footprint:
    /// its clearance plus its tube radius (`c + ρ`).
    pub fn reach(&self) -> f64 {
        route_margin(&self.params)
    }
}

/// A fleet planning problem. Invariants ([`FleetProblem::new`]): at least one and at most
/// `max_fleet_robots` robots, unique ids, tube certificates, and every two robots' starts (and
/// goals) at least their required distance apart.
#[derive(Debug, Clone, PartialEq)]
pub struct FleetProblem {
    space: PlanSpace,
    dynamics: Dynamics,
    robots: Vec<FleetRobot>,
    /// The indices of `robots` in planning order: by priority, highest first, then in order.
    order: Vec<usize>,
}

impl FleetProblem {
    /// Errors point at `/robots`, `/robots/i/id`, `/robots/i/start`, `/robots/i/goal` and
    /// `/robots/i/parameters/certificate`.
    pub fn new(
        space: PlanSpace,
        dynamics: Dynamics,
        robots: Vec<FleetRobot>,
        limits: &Limits,
    ) -> Result<FleetProblem, Invalid> {
        let mut errs = Errors::default();
        if robots.is_empty() {
            errs.push(
                ErrorCode::TooSmall,
                "/robots",
                "a fleet needs at least one robot",
            );
        }
        if robots.len() > limits.max_fleet_robots {
            errs.push(
                ErrorCode::TooLarge,
                "/robots",
                format!(
                    "{} robots exceed the limit of {}",
                    robots.len(),
                    limits.max_fleet_robots
                ),
            );
        }
        errs.check()?;
        validate::robots(&space, &robots, &mut errs);
        for (j, r) in robots.iter().enumerate() {
            let at = ptr("/robots", j);
            if r.params.certificate.tube_radius().is_none() {
                errs.push(
                    ErrorCode::TubeRequired,
                    ptr(&ptr(&at, "parameters"), "certificate"),
                    format!(
                        "robot `{}` has no tube certificate: a fleet's separation needs every robot \
                         within its tube_radius of its reference at every moment",
                        r.id
                    ),
                );
            }
            for (i, q) in robots[..j].iter().enumerate() {
                if q.id == r.id {
                    errs.push(
                        ErrorCode::DuplicateId,
                        ptr(&at, "id"),
                        format!(
                            "robot {j} has the id `{}` of robot {i}: ids are unique",
                            r.id
                        ),
                    );
                }
                let need = q.reach() + r.reach();
                for (name, a, b) in [("start", q.start, r.start), ("goal", q.goal, r.goal)] {
                    let gap = (a - b).norm();
                    if gap < need {
                        errs.push(
                            ErrorCode::TooClose,
                            ptr(&at, name),
                            format!(
                                "the {name} of robot `{}` is {gap:.3} m from the {name} of robot `{}`: \
                                 at rest they need at least {need:.3} m (both clearances and tube radii)",
                                r.id, q.id
                            ),
                        );
                    }
                }
            }
        }
        let mut order: Vec<usize> = (0..robots.len()).collect();
        // stable: equal priorities keep the problem's order
        order.sort_by_key(|&i| std::cmp::Reverse(robots[i].priority));
        errs.finish(|| FleetProblem {
            space,
            dynamics,
            robots,
            order,
        })
    }

    pub fn robots(&self) -> &[FleetRobot] {
        &self.robots
    }

    /// The indices of [`FleetProblem::robots`] in the order they are planned: by priority,
    /// highest first, and among equal priorities in the problem's order.
    pub fn order(&self) -> &[usize] {
        &self.order
    }

    pub fn space(&self) -> &PlanSpace {
        &self.space
    }

    /// Whether routes can be planned around parked robots: on a map (cells given as such are
    /// kept as given).
    pub fn can_avoid(&self) -> bool {
        matches!(self.space, PlanSpace::Map(_))
    }

    /// Whether robot `i` cannot be routed around robot `k` parked at its goal: `i`'s start or goal
    /// lies in the disc it would be kept out of.
    fn in_the_way(&self, i: usize, k: usize) -> bool {
        let (me, other) = (&self.robots[i], &self.robots[k]);
        // the disc is kept out as the polygon circumscribed about it
        let r = me.reach() + other.reach() * crate::geometry::merge::disc_cover();
        (me.start - other.goal).norm() < r || (me.goal - other.goal).norm() < r
    }

    /// Robot `i`'s single-robot planning problem, on the free space less a disc of radius `c + ρ`
    /// about the goal of every robot of `avoids` (on a map only: the planner keeps the reference
    /// `c + ρ` of robot `i` from it, so both reaches from the parked robot's point).
    ///
    /// `Err` names why the map less the discs is no free space (a disc that leaves a polygon
    /// empty, rings that come closer than the tolerance without touching).
    pub fn plan_problem_avoiding(&self, i: usize, avoids: &[usize]) -> Result<PlanProblem, String> {
        let mut problem = self
            .plan_problem(i)
            .ok_or_else(|| format!("robot {i} is not in the fleet"))?;
        if let (PlanSpace::Map(space), false) = (&self.space, avoids.is_empty()) {
            let discs: Vec<(P2, f64)> = avoids
                .iter()
                .filter_map(|&k| self.robots.get(k).map(|r| (r.goal, r.reach())))
                .collect();
            let less = space.without_discs(&discs).map_err(|defects| {
                defects
                    .iter()
                    .map(|d| format!("{d:?}"))
                    .collect::<Vec<_>>()
                    .join("; ")
            })?;
            problem.space = PlanSpace::Map(less);
        }
        Ok(problem)
    }

    /// Robot `i`'s single-robot planning problem.
    pub fn plan_problem(&self, i: usize) -> Option<PlanProblem> {
        self.robots.get(i).map(|r| PlanProblem {
            space: self.space.clone(),
            start: r.start,
            goal: r.goal,
            speed: r.speed,
            params: r.params,
            dynamics: self.dynamics.clone(),
        })
    }
}

/// What a fleet is planned under.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FleetSettings {
    pub plan: PlanSettings,
    /// Start delays and holds are whole multiples of this (s).
    pub wait_step: f64,
    /// Departures the schedule search of one robot may try.
    pub max_search_steps: u64,
    /// Subdivisions of the separation tests of the whole fleet's schedules.
    pub max_subdivisions: u64,
    /// Subdivisions of the closest-distance search of one pair, for the report.
    pub max_report_subdivisions: u64,
}

impl Default for FleetSettings {
    fn default() -> Self {
        FleetSettings {
            plan: PlanSettings::default(),
            wait_step: 0.25,
            max_search_steps: 20_000,
            max_subdivisions: 20_000_000,
            max_report_subdivisions: 20_000,
        }
    }
}

/// One robot's answer: its plan and when it runs it.
#[derive(Debug, Clone, PartialEq)]
pub struct FleetMember {
    /// Planned on the fleet's free space less a disc about the goal of each robot of `avoids`.
    pub plan: Plan,
    pub schedule: Schedule,
    /// The ids of the robots parked at their goals on this robot's shortest route, which waiting
    /// could not get past: its route goes around them (empty: the route is the one planned alone).
    pub avoids: Vec<String>,
}

/// The smallest margin `‖p_i − p_j‖ − (ρ_i + ρ_j + c_i + c_j)` over every pair and time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Separation {
    /// At the best point found (m).
    pub min_margin: f64,
    /// A certified lower bound of the margin over every pair and every time (m), at least 0.
    pub lower_bound: f64,
    /// The pair of `min_margin` (indices, the earlier first).
    pub pair: (usize, usize),
    /// Its time on the shared clock (s).
    pub t: f64,
}

/// A planned fleet.
#[derive(Debug, Clone, PartialEq)]
pub struct FleetPlan {
    /// In the order of the problem's robots.
    pub members: Vec<FleetMember>,
    /// `None` for a single robot.
    pub separation: Option<Separation>,
}

/// Plans every robot's route, schedules each against those before it and reports the fleet's
/// separation; polls `cancel` in every plan and every [`separation::POLL_SUBDIVISIONS`]
/// subdivisions.
pub fn plan_fleet(
    problem: &FleetProblem,
    settings: &FleetSettings,
    source: &dyn CellSource,
    cancel: &Cancel,
) -> Result<FleetPlan, PlanError> {
    let robots = problem.robots();
    // by robot index; filled in planning order
    let mut members: Vec<Option<FleetMember>> = vec![None; robots.len()];
    let mut tracks: Vec<Option<Track>> = vec![None; robots.len()];
    // the indices planned so far, in planning order
    let mut planned: Vec<usize> = Vec::with_capacity(robots.len());
    let mut work = Work::new(settings.max_subdivisions, cancel);
    let search = Search {
        wait_step: settings.wait_step,
        max_steps: settings.max_search_steps,
    };
    for &j in problem.order() {
        let robot = &robots[j];
        let at = ptr("/robots", j);
        // robots parked at their goals on this robot's route, which it is routed around
        let mut avoids: Vec<usize> = Vec::new();
        let (plan, schedule) = loop {
            let names = || {
                avoids
                    .iter()
                    .map(|&i| format!("`{}`", robots[i].id))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            // waiting cannot help; `why` says why no detour does either
            let blocked = |why: &str| {
                Invalid::one(
                    ErrorCode::NotSeparable,
                    at.clone(),
                    format!(
                        "robot `{}` cannot get past robot(s) {} parked at their goals on its \
                         route: waiting cannot help, and {why}; give them goals off that \
                         route, or plan `{}` first (a higher priority)",
                        robot.id,
                        names(),
                        robot.id
                    ),
                )
            };
            let single = match problem.plan_problem_avoiding(j, &avoids) {
                Ok(single) => single,
                Err(why) => {
                    return Err(blocked(&format!(
                        "the map less a disc about their goals is not a free space ({why})"
                    ))
                    .into())
                }
            };
            let plan = match plan_with(&single, &settings.plan, source, cancel) {
                Ok(plan) => plan,
                // no way around the parked robots: say who blocks the way (a refusal for size
                // stays what it is)
                Err(PlanError::Invalid(inv))
                    if !avoids.is_empty()
                        && inv.errors().iter().all(|e| e.code != ErrorCode::TooLarge) =>
                {
                    return Err(blocked(
                        "there is no route around them that keeps both robots' clearances and \
                         tube radii",
                    )
                    .into());
                }
                Err(PlanError::Invalid(inv)) => {
                    return Err(PlanError::Invalid(inv.map_pointers(|p| {
                        if p.starts_with("/start") || p.starts_with("/goal") {
                            format!("{at}{p}")
                        } else {
                            p.to_string()
                        }
                    })))
                }
                Err(e) => return Err(e),
            };
            let failed: Vec<usize> = (plan.solution.cells.iter().enumerate())
                .filter(|(_, c)| c.status != CellStatus::Certified)
                .map(|(e, _)| e)
                .collect();
            if !failed.is_empty() {
                return Err(Invalid::one(
                    ErrorCode::UncertifiedRoute,
                    at,
                    format!(
                        "the route of robot `{}` is not certified on cells {failed:?} of its {}: \
                         the fleet's separation holds only where every robot's tube certificate \
                         does (a lower speed or a smaller tube_radius may help)",
                        robot.id,
                        plan.solution.cells.len()
                    ),
                )
                .into());
            }
            let earlier: Vec<Earlier<'_>> = planned
                .iter()
                .filter_map(|&i| {
                    tracks[i].as_ref().map(|track| Earlier {
                        track,
                        reach: robots[i].reach(),
                    })
                })
                .collect();
            let segments = plan.scenario.segments();
            match schedule::search(segments, robot.reach(), &earlier, search, &mut work) {
                Ok(Ok(s)) => break (plan, s),
                Ok(Err(blocked)) => {
                    // `blocked.other` counts the robots planned before this one
                    let Some(&other) = planned.get(blocked.other) else {
                        return Err(PlanError::Internal(format!(
                            "robot {j} was blocked by robot {} of the {} planned before it",
                            blocked.other,
                            planned.len()
                        )));
                    };
                    if blocked.parked
                        && problem.can_avoid()
                        && !avoids.contains(&other)
                        && !problem.in_the_way(j, other)
                    {
                        // waiting cannot help: around it
                        avoids.push(other);
                        continue;
                    }
                    let there = tracks[other]
                        .as_ref()
                        .map(|t| t.at(blocked.contact.t))
                        .unwrap_or_else(|| blocked.at.clone());
                    let need = robot.reach() + robots[other].reach();
                    let why = if !problem.can_avoid() {
                        "routes are planned around parked robots only on a map, not over cells \
                         given as such"
                            .to_string()
                    } else if avoids.contains(&other) {
                        "the route around it still comes that close".to_string()
                    } else {
                        format!(
                            "the start or goal of `{}` is within {need:.3} m of that goal, so no \
                             route around it helps either",
                            robot.id
                        )
                    };
                    return Err(Invalid::one(
                        ErrorCode::NotSeparable,
                        at,
                        refusal(robot, &robots[other], &there, &blocked, &why),
                    )
                    .into());
                }
                Err(Stop::Cancelled(c)) => return Err(c.into()),
                Err(Stop::OverBudget) => {
                    return Err(Invalid::one(
                        ErrorCode::TooLarge,
                        at,
                        format!(
                            "scheduling robot `{}` against the {} robot(s) before it needs more \
                             search than the limit ({} departures, {} subdivisions for the \
                             fleet): plan fewer robots, or shorter routes",
                            robot.id,
                            planned.len(),
                            settings.max_search_steps,
                            settings.max_subdivisions
                        ),
                    )
                    .into())
                }
            }
        };
        let segments = plan.scenario.segments();
        let avoids = avoids.iter().map(|&i| robots[i].id.clone()).collect();
        tracks[j] = Some(Track::new(segments, &schedule));
        members[j] = Some(FleetMember {
            plan,
            schedule,
            avoids,
        });
        planned.push(j);
    }
    let (Some(tracks), Some(members)) = (
        tracks.into_iter().collect::<Option<Vec<Track>>>(),
        members.into_iter().collect::<Option<Vec<FleetMember>>>(),
    ) else {
        return Err(PlanError::Internal(
            "the planning order missed a robot".to_string(),
        ));
    };
    let separation = report(robots, &tracks, settings, cancel)?;
    if let Some(s) = separation.filter(|s| s.min_margin < 0.0) {
        // every piece of every schedule was certified clear: a negative value is a bug
        return Err(PlanError::Internal(format!(
            "the scheduled fleet has a negative margin {} between robots {} and {} at t = {}",
            s.min_margin, s.pair.0, s.pair.1, s.t
        )));
    }
    Ok(FleetPlan {
        members,
        separation,
    })
}

/// The smallest margin over every pair, with a certified lower bound.
fn report(
    robots: &[FleetRobot],
    tracks: &[Track],
    settings: &FleetSettings,
    cancel: &Cancel,
) -> Result<Option<Separation>, Cancelled> {
    let mut best: Option<Separation> = None;
    let mut lower = f64::INFINITY;
    for j in 0..tracks.len() {
        for i in 0..j {
            let mut work = Work::new(settings.max_report_subdivisions, cancel);
            let c = separation::closest(&tracks[i], &tracks[j], &mut work)?;
            let need = robots[i].reach() + robots[j].reach();
            lower = lower.min(c.lower_bound - need);
            let margin = c.distance - need;
            if best.is_none_or(|b| margin < b.min_margin) {
                best = Some(Separation {
                    min_margin: margin,
                    lower_bound: 0.0,
                    pair: (i, j),
                    t: c.t,
                });
            }
        }
    }
    // every piece of every schedule was certified at least the required distance (plus the
    // slack) from every other robot's: the bound is at least 0 even where the report's own search
    // stopped at its budget with a looser one
    Ok(best.map(|b| Separation {
        lower_bound: lower.max(0.0).min(b.min_margin),
        ..b
    }))
}

/// The sentence of a `not_separable` refusal of robot `me` after robot `other` (at `there` at the
/// contact's time): who, where, when, and why neither waiting nor a route around helps
/// (`why`, for a robot parked in the way).
fn refusal(
    me: &FleetRobot,
    other: &FleetRobot,
    there: &DVector<f64>,
    b: &Blocked,
    why: &str,
) -> String {
    let need = me.reach() + other.reach();
    let doing = match b.segment {
        Some(e) => format!("on its segment {e}"),
        None if b.point == 0 => "waiting at its start".to_string(),
        None => format!("holding at its switching point {}", b.point),
    };
    let place = format!(
        "at t = {:.2} s robot `{}` ({doing}, at ({:.2}, {:.2})) and robot `{}` (at ({:.2}, {:.2})) \
         come closer than the {need:.3} m they need (both robots' clearances and tube radii)",
        b.contact.t, me.id, b.at[0], b.at[1], other.id, there[0], there[1]
    );
    if !b.parked {
        return format!(
            "robot `{}` cannot be scheduled after robot `{}` by start delays and holds at its \
             switching points: {place}",
            me.id, other.id
        );
    }
    format!(
        "robot `{}` cannot be scheduled after robot `{}`: {place}. Robot `{}` is parked at its \
         goal there, on the route of robot `{}`, so waiting cannot help, and {why}: give `{}` a \
         goal off that route, or plan `{}` first (a higher priority)",
        me.id, other.id, other.id, me.id, other.id, me.id
    )
}

#[cfg(test)]
mod tests;
