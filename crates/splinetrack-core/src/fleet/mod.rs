//! Fleets: many robots on one free space, each on its own certified route, with a certified
//! separation between every two of them (method §9).
//!
//! With tube certificates (method §7) robot `i` stays within `ρ_i` of its reference `p_i(t)` at
//! every moment, whatever the disturbance within its bound, and at every clock rate in `[0, 1]` —
//! so also while its reference waits (rate 0). On a shared clock, if
//! `‖p_i(t) − p_j(t)‖ ≥ ρ_i + ρ_j + c_i + c_j` for every `t` (`c` = each robot's clearance, its
//! footprint about the controlled point), robots `i` and `j` never touch.
//!
//! 1. Every robot is checked before any planning ([`FleetProblem::new`]).
//! 2. One roadmap over the free space's cells ([`roadmap`]): nodes on the cells' joints and on
//!    lanes inside them, moves in one cell.
//! 3. Prioritized planning in space and time (module `planner`): by priority and then in request
//!    order, each robot by safe interval path planning ([`sipp`]) among the robots planned before
//!    it — their moves, their waits at their starts and their goals, where they park for ever —
//!    so that it waits or steps aside wherever it can stand; its path becomes its reference
//!    (one segment per move, at rest at every node) and its schedule (start delay and holds),
//!    certified per cell with its tube certificate and judged by the exact separation test
//!    ([`separation`]). A robot that finds no path is moved ahead of the robots of its priority
//!    and the fleet planned again.
//! 4. The smallest margin over all pairs is reported with a certified lower bound.

mod planner;
pub mod roadmap;
pub mod rollout;
pub mod separation;
pub mod sipp;
pub mod track;
pub mod validate;

use crate::cancel::{Cancel, Cancelled};
use crate::dynamics::Dynamics;
use crate::error::{ptr, ErrorCode, Errors, Invalid};
use crate::geometry::P2;
use crate::limits::Limits;
use crate::planning::{route_margin, Plan, PlanError, PlanProblem, PlanSettings, PlanSpace};
use crate::scenario::Parameters;
use crate::synthesis::CellSource;

pub use separation::{Closest, Contact, Stop, Work};
pub use track::{Hold, Piece, Schedule, Track};

/// One robot of a fleet: its own start, goal, nominal speed and parameters (a tube certificate).
#[derive(Debug, Clone, PartialEq)]
pub struct FleetRobot {
    pub id: String,
    pub start: P2,
    pub goal: P2,
    pub speed: f64,
    pub params: Parameters,
    /// Robots of higher priority are planned first (and so never wait for those of lower);
    /// among equal priorities, the earlier in the problem first, unless the planner revises that
    /// order (or delays a robot's start) for a robot that finds no path.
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
            if !(r.speed.is_finite() && r.speed > 0.0) {
                errs.push(
                    ErrorCode::NonPositive,
                    ptr(&at, "speed"),
                    format!(
                        "robot `{}` has speed {} m/s: a speed is positive and finite",
                        r.id, r.speed
                    ),
                );
            }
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

    pub fn dynamics(&self) -> &Dynamics {
        &self.dynamics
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
    /// Nodes of the fleet's roadmap.
    pub max_roadmap_nodes: usize,
    /// Robots × roadmap nodes: the estimate of the searches' work, checked before any search.
    pub max_fleet_work: usize,
    /// States one robot's search may expand.
    pub max_search_states: u64,
    /// Times the fleet may be planned again in a revised order.
    pub max_replans: usize,
    /// Subdivisions of the separation tests of the whole fleet's schedules.
    pub max_subdivisions: u64,
    /// Subdivisions of the closest-distance search of one pair, for the report.
    pub max_report_subdivisions: u64,
}

impl Default for FleetSettings {
    fn default() -> Self {
        FleetSettings {
            plan: PlanSettings::default(),
            max_roadmap_nodes: 200_000,
            max_fleet_work: 20_000_000,
            max_search_states: 2_000_000,
            max_replans: 32,
            max_subdivisions: 200_000_000,
            max_report_subdivisions: 20_000,
        }
    }
}

/// One robot's answer: its plan and when it runs it.
#[derive(Debug, Clone, PartialEq)]
pub struct FleetMember {
    /// One segment per move on the roadmap, at rest at both ends.
    pub plan: Plan,
    pub schedule: Schedule,
    /// Its travel time planned alone on the roadmap (s): the fastest path with no other robot.
    pub alone: f64,
    /// When it reaches its goal on the shared clock (s).
    pub arrival: f64,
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
    /// The robots (indices) in the order they were planned.
    pub order: Vec<usize>,
    /// How often the fleet was planned again in a revised order.
    pub replans: usize,
}

/// Plans every robot's route and schedule on one roadmap (module `planner`) and reports the
/// fleet's separation; polls `cancel` throughout.
pub fn plan_fleet(
    problem: &FleetProblem,
    settings: &FleetSettings,
    source: &dyn CellSource,
    cancel: &Cancel,
) -> Result<FleetPlan, PlanError> {
    planner::plan(problem, settings, source, cancel)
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
            let need = robots[i].reach() + robots[j].reach();
            // no nearer than the best margin so far: not searched (its bound stays certified)
            let within = need + best.map_or(f64::INFINITY, |b| b.min_margin.max(0.0));
            let c = separation::closest_within(&tracks[i], &tracks[j], within, &mut work)?;
            lower = lower.min(c.lower_bound - need);
            let margin = c.distance - need;
            if margin.is_finite() && best.is_none_or(|b| margin < b.min_margin) {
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

#[cfg(test)]
mod tests;
