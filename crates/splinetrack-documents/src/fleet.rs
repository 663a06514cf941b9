//! Fleets on the wire: `POST /v1/fleet/plan` and `splinetrack fleet` — many robots on one free
//! space, each with its own plan and a schedule on the shared clock, and the separation they keep.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::map::{MapDoc, MapNotesDoc};
use super::plan::plan_space;
use super::validate::{dynamics, parameters, point};
use super::{CellDoc, DynamicsDoc, ParametersDoc, PlanReport};
use crate::bounds::schema::{PlanSpeed, Position};
use crate::bounds::PLAN_SPEED;
use splinetrack_core::cancel::{Cancel, Cancelled};
use splinetrack_core::error::{ptr, ErrorCode as C, Errors, Invalid};
use splinetrack_core::fleet::{FleetPlan, FleetProblem, FleetRobot, Hold, Schedule};
use splinetrack_core::geometry::Pick;
use splinetrack_core::scenario::Parameters;
use splinetrack_core::Limits;

use splinetrack_core::fleet::validate::id_fault;
pub use splinetrack_core::fleet::validate::{MAX_ROBOT_ID, ROBOT_ID_PATTERN};

/// `POST /v1/fleet/plan`, `splinetrack fleet`: the free space (exactly one of `map` and `cells`),
/// the shared `speed` and `parameters` (a tube certificate), and the robots.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({
    "map": {"boundary": [[0,3.5],[8.5,3.5],[8.5,0],[11.5,0],[11.5,3.5],[20,3.5],[20,6.5],
                         [11.5,6.5],[11.5,10],[8.5,10],[8.5,6.5],[0,6.5]]},
    "speed": 1.0,
    "parameters": {"clearance": 0.35, "certificate": "tube", "tube_radius": 0.15,
                   "max_speed": 2.0, "disturbance_bound": 0.05},
    "robots": [{"id": "east", "start": [5, 5], "goal": [19, 5]},
               {"id": "north", "start": [10, 0.8], "goal": [10, 9.2]}]
}))]
pub struct FleetPlanRequestDoc {
    /// The free space as a map, as in `/v1/plan`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub map: Option<MapDoc>,
    /// The free space as convex cells, as in `/v1/plan`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(min_items = 1, max_items = 10000)]
    pub cells: Option<Vec<CellDoc>>,
    /// Every robot's nominal speed (m/s) unless it gives its own.
    #[schema(value_type = PlanSpeed)]
    pub speed: f64,
    /// As in `/v1/plan`; 2-D, the same for every robot.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamics: Option<DynamicsDoc>,
    /// Every robot's parameters unless it overrides them; with a robot's own, the tube
    /// certificate is required (`"certificate": "tube"` and `tube_radius`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parameters: Option<ParametersDoc>,
    /// Planned by `priority` (highest first), then in this order: each robot is scheduled
    /// against those planned before it.
    #[schema(min_items = 1, max_items = 500)]
    pub robots: Vec<FleetRobotDoc>,
}

/// One robot of a fleet request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FleetRobotDoc {
    /// Unique in the fleet: 1 to 128 characters, each an ASCII letter or digit, a space or one
    /// of `._:/#@-`, not beginning or ending with a space (no control characters).
    #[schema(
        min_length = 1,
        max_length = 128,
        pattern = "^[A-Za-z0-9._:/#@-]([A-Za-z0-9._:/#@ -]*[A-Za-z0-9._:/#@-])?$"
    )]
    pub id: String,
    #[schema(value_type = Position)]
    pub start: Vec<f64>,
    #[schema(value_type = Position)]
    pub goal: Vec<f64>,
    /// Its own nominal speed (m/s); default the fleet's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<PlanSpeed>)]
    pub speed: Option<f64>,
    /// Its own values of some parameters (its `clearance`, `tube_radius`, `max_speed`…); the
    /// others are the fleet's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parameters: Option<ParametersDoc>,
    /// Robots of higher priority are planned first, and never wait for those of lower; among
    /// equal priorities, the earlier in `robots` first. Default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 0, maximum = 4294967295_u64)]
    pub priority: Option<u32>,
}

/// A planned fleet: every robot's plan and schedule, and the separation they keep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FleetPlanReport {
    /// In the order of the request.
    pub robots: Vec<FleetMemberDoc>,
    /// The smallest margin over every pair and time; `null` for a single robot.
    pub separation: Option<SeparationDoc>,
    /// The ids in the order the robots were planned (by priority, then as revised when a robot
    /// found no path after the robots before it).
    pub order: Vec<String>,
    /// How often the fleet was planned again in a revised order.
    pub replans: usize,
    pub quality: QualityDoc,
    /// What became of the map (absent when `cells` were given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub map: Option<MapNotesDoc>,
}

/// The fleet's cost against its robots' plans alone (each on the same roadmap with no other
/// robot): a robot's cost is the time it reaches its goal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct QualityDoc {
    /// Σ of the robots' arrivals (s).
    pub sum_of_costs: f64,
    /// The last arrival (s).
    pub makespan: f64,
    /// Σ of the robots' travel times alone (s).
    pub sum_of_costs_alone: f64,
    /// The largest travel time alone (s).
    pub makespan_alone: f64,
    /// `sum_of_costs / sum_of_costs_alone` (1 when every robot runs as if alone).
    pub sum_of_costs_ratio: f64,
    /// `makespan / makespan_alone`.
    pub makespan_ratio: f64,
}

/// A validated fleet request: the problem, and what became of its map (if it had one).
#[derive(Debug, Clone)]
pub struct FleetInput {
    pub problem: FleetProblem,
    pub notes: Option<MapNotesDoc>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FleetMemberDoc {
    /// The robot's id, as in the request (its rules).
    #[schema(
        min_length = 1,
        max_length = 128,
        pattern = "^[A-Za-z0-9._:/#@-]([A-Za-z0-9._:/#@ -]*[A-Za-z0-9._:/#@-])?$"
    )]
    pub id: String,
    /// The robot's route, as `/v1/plan` answers it.
    pub plan: PlanReport,
    /// When it runs its plan on the shared clock.
    pub schedule: ScheduleDoc,
    /// When it reaches its goal on the shared clock (s).
    pub arrival: f64,
    /// Its travel time planned alone on the same roadmap (s).
    pub alone: f64,
    /// `arrival − alone` (s): what the other robots cost it (waits and detours).
    pub delay: f64,
}

/// The robot's reference at shared time `t` is its plan's reference at
/// `t − start_delay − (hold time before t)`: at its start before `start_delay`, and at its goal
/// for ever after its plan's end.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ScheduleDoc {
    /// Seconds it rests at its start first.
    #[schema(minimum = 0, maximum = 1e12)]
    pub start_delay: f64,
    /// Pauses of its reference at switching points, in time order.
    pub holds: Vec<HoldDoc>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct HoldDoc {
    /// The shared-clock time the hold begins (s): when the reference reaches the end of
    /// `segment`.
    #[schema(minimum = 0, maximum = 1e12)]
    pub t: f64,
    /// Seconds it holds, positive.
    #[schema(exclusive_minimum = 0, maximum = 1e12)]
    pub duration: f64,
    /// The segment (scenario cell) at whose end it holds.
    pub segment: usize,
}

/// `min_margin = ‖p_i(t) − p_j(t)‖ − (ρ_i + ρ_j + c_i + c_j)` at the closest pair and time found;
/// `lower_bound` is certified over every pair and every time, and is never negative.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SeparationDoc {
    /// m.
    pub min_margin: f64,
    /// m, ≤ `min_margin`.
    pub lower_bound: f64,
    /// The ids of the pair, in the request's order.
    #[schema(min_items = 2, max_items = 2)]
    pub pair: [String; 2],
    /// Shared-clock time (s).
    pub t: f64,
}

impl From<&Schedule> for ScheduleDoc {
    fn from(s: &Schedule) -> Self {
        ScheduleDoc {
            start_delay: s.start_delay,
            holds: s.holds.iter().map(HoldDoc::from).collect(),
        }
    }
}

impl From<&Hold> for HoldDoc {
    fn from(h: &Hold) -> Self {
        HoldDoc {
            t: h.t,
            duration: h.duration,
            segment: h.segment,
        }
    }
}

impl FleetPlanReport {
    /// The answer of `plan` for `problem`'s robots.
    pub fn new(problem: &FleetProblem, plan: &FleetPlan) -> FleetPlanReport {
        let ids: Vec<&str> = problem.robots().iter().map(|r| r.id.as_str()).collect();
        let id = |i: usize| ids.get(i).copied().unwrap_or_default().to_string();
        FleetPlanReport {
            robots: plan
                .members
                .iter()
                .enumerate()
                .map(|(i, m)| FleetMemberDoc {
                    id: id(i),
                    plan: PlanReport::from(&m.plan),
                    schedule: ScheduleDoc::from(&m.schedule),
                    arrival: m.arrival,
                    alone: m.alone,
                    delay: delay(m.arrival, m.alone),
                })
                .collect(),
            order: plan.order.iter().map(|&i| id(i)).collect(),
            replans: plan.replans,
            quality: QualityDoc::of(plan),
            separation: plan.separation.map(|s| SeparationDoc {
                min_margin: s.min_margin,
                lower_bound: s.lower_bound,
                pair: [id(s.pair.0), id(s.pair.1)],
                t: s.t,
            }),
            map: None,
        }
    }

    /// The answer with what became of the map, if one was given.
    pub fn with_map(mut self, notes: Option<MapNotesDoc>) -> Self {
        self.map = notes;
        self
    }
}

/// A planned fleet's costs as MAPF benchmarks count them: the sum of the robots' arrivals and the
/// makespan, on the shared clock and planned alone (the lower bounds they are compared to), and
/// the smallest margin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FleetCosts {
    pub robots: usize,
    /// Σ arrival (s).
    pub sum_of_costs: f64,
    /// max arrival (s).
    pub makespan: f64,
    /// Σ travel time alone (s).
    pub sum_alone: f64,
    /// max travel time alone (s).
    pub makespan_alone: f64,
    /// The fleet's smallest separation margin (m); `None` for one robot.
    pub min_margin: Option<f64>,
}

impl FleetCosts {
    pub fn of(plan: &FleetPlan) -> FleetCosts {
        let arrivals = plan.members.iter().map(|m| m.arrival);
        let alone = plan.members.iter().map(|m| m.alone);
        FleetCosts {
            robots: plan.members.len(),
            sum_of_costs: arrivals.clone().sum(),
            makespan: arrivals.fold(0.0, f64::max),
            sum_alone: alone.clone().sum(),
            makespan_alone: alone.fold(0.0, f64::max),
            min_margin: plan.separation.map(|s| s.min_margin),
        }
    }

    /// `sum_of_costs / sum_alone` (1: nobody waited; 1 for robots that do not move).
    pub fn sum_ratio(&self) -> f64 {
        ratio(self.sum_of_costs, self.sum_alone)
    }

    /// `makespan / makespan_alone`.
    pub fn makespan_ratio(&self) -> f64 {
        ratio(self.makespan, self.makespan_alone)
    }
}

fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 {
        a / b
    } else {
        1.0
    }
}

/// `arrival − alone`, 0 where the two differ only by the rounding of their sums (1e-9 relative).
fn delay(arrival: f64, alone: f64) -> f64 {
    let d = arrival - alone;
    if d <= 1e-9 * alone.abs().max(1.0) {
        0.0
    } else {
        d
    }
}

impl QualityDoc {
    fn of(plan: &FleetPlan) -> QualityDoc {
        let c = FleetCosts::of(plan);
        QualityDoc {
            sum_of_costs: c.sum_of_costs,
            makespan: c.makespan,
            sum_of_costs_alone: c.sum_alone,
            makespan_alone: c.makespan_alone,
            sum_of_costs_ratio: c.sum_ratio(),
            makespan_ratio: c.makespan_ratio(),
        }
    }
}

/// The robot's parameters: its own where it gives them, the fleet's otherwise.
fn merged(fleet: Option<&ParametersDoc>, own: &ParametersDoc) -> ParametersDoc {
    let base = fleet.cloned().unwrap_or_default();
    ParametersDoc {
        max_gain: own.max_gain.or(base.max_gain),
        barrier_rate: own.barrier_rate.or(base.barrier_rate),
        clearance: own.clearance.or(base.clearance),
        disturbance_bound: own.disturbance_bound.or(base.disturbance_bound),
        max_input: own.max_input.or(base.max_input),
        max_speed: own.max_speed.or(base.max_speed),
        certificate: own.certificate.or(base.certificate),
        tube_radius: own.tube_radius.or(base.tube_radius),
    }
}

/// Whether the robot's own parameters give `name` (so that an error about it points there).
fn gives(own: &ParametersDoc, name: &str) -> bool {
    match name {
        "max_gain" => own.max_gain.is_some(),
        "barrier_rate" => own.barrier_rate.is_some(),
        "clearance" => own.clearance.is_some(),
        "disturbance_bound" => own.disturbance_bound.is_some(),
        "max_input" => own.max_input.is_some(),
        "max_speed" => own.max_speed.is_some(),
        "certificate" => own.certificate.is_some(),
        "tube_radius" => own.tube_radius.is_some(),
        _ => false,
    }
}

/// Validates a fleet request: the free space, speeds, dynamics, every robot's parameters (its
/// own merged over the fleet's; errors point where the value was given), ids, and the rules of
/// [`FleetProblem::new`] (unique ids, tube certificates, starts and goals apart).
pub fn validate_fleet_request(
    doc: &FleetPlanRequestDoc,
    limits: &Limits,
) -> Result<FleetInput, Invalid> {
    validate_fleet_request_within(doc, limits, &Cancel::never())
        .unwrap_or_else(|c| Err(Invalid::one(C::OutOfRange, "", c.to_string())))
}

/// As [`validate_fleet_request`], polling `cancel` while reading an occupancy grid.
pub fn validate_fleet_request_within(
    doc: &FleetPlanRequestDoc,
    limits: &Limits,
    cancel: &Cancel,
) -> Result<Result<FleetInput, Invalid>, Cancelled> {
    match validate_fleet(doc, limits, cancel) {
        Ok(input) => Ok(Ok(input)),
        Err(Failed::Invalid(e)) => Ok(Err(e)),
        Err(Failed::Cancelled(c)) => Err(c),
    }
}

/// Why a fleet request was not validated.
enum Failed {
    Invalid(Invalid),
    Cancelled(Cancelled),
}

impl From<Invalid> for Failed {
    fn from(e: Invalid) -> Self {
        Failed::Invalid(e)
    }
}

/// The validation of [`validate_fleet_request_within`].
fn validate_fleet(
    doc: &FleetPlanRequestDoc,
    limits: &Limits,
    cancel: &Cancel,
) -> Result<FleetInput, Failed> {
    let mut errs = Errors::default();
    if doc.robots.len() > limits.max_fleet_robots {
        errs.push(
            C::TooLarge,
            "/robots",
            format!(
                "{} robots exceed the limit of {}",
                doc.robots.len(),
                limits.max_fleet_robots
            ),
        );
        errs.check()?;
    }
    let shared = parameters(doc.parameters.as_ref(), "/parameters", &mut errs);
    let dynamics = dynamics(doc.dynamics.as_ref(), 2, limits, "/dynamics", &mut errs);
    let speed = PLAN_SPEED.check(doc.speed, "speed (m/s)", "/speed", &mut errs);
    // of an occupancy grid, the largest free region (each robot's start and goal must lie in it)
    let (space, notes) = plan_space(
        doc.map.as_ref(),
        doc.cells.as_deref(),
        limits,
        Pick::Largest,
        cancel,
        &mut errs,
    )
    .map_err(Failed::Cancelled)?;
    let mut robots = Vec::with_capacity(doc.robots.len());
    for (i, r) in doc.robots.iter().enumerate() {
        let at = ptr("/robots", i);
        if let Some((code, why)) = id_fault(&r.id) {
            errs.push(code, ptr(&at, "id"), why);
        }
        let start = point(&r.start, 2, &ptr(&at, "start"), &mut errs);
        let goal = point(&r.goal, 2, &ptr(&at, "goal"), &mut errs);
        let own_speed = r
            .speed
            .and_then(|v| PLAN_SPEED.check(v, "speed (m/s)", &ptr(&at, "speed"), &mut errs));
        let params = robot_parameters(doc, r.parameters.as_ref(), shared, &at, &mut errs);
        if let (Some(s), Some(g), Some(params)) = (start, goal, params) {
            robots.push(FleetRobot {
                id: r.id.clone(),
                start: Vector2::new(s[0], s[1]),
                goal: Vector2::new(g[0], g[1]),
                speed: own_speed.or(speed).unwrap_or(1.0),
                params,
                priority: r.priority.unwrap_or(0),
            });
        }
    }
    match (errs.is_empty(), space, dynamics, speed) {
        (true, Some(space), Some(dynamics), Some(_)) if robots.len() == doc.robots.len() => {
            FleetProblem::new(space, dynamics, robots, limits)
                .map_err(|inv| certificate_once(doc, inv))
                .map(|problem| FleetInput { problem, notes })
                .map_err(Failed::Invalid)
        }
        _ => Err(Failed::Invalid(errs.into_invalid().unwrap_or_else(|| {
            Invalid::one(C::OutOfRange, "", "the fleet request is inconsistent")
        }))),
    }
}

/// A robot's parameters: the fleet's, or its own over the fleet's; an error in a member the robot
/// gives is reported at the robot (`at`), one in a member it takes from the fleet at `/parameters`.
fn robot_parameters(
    doc: &FleetPlanRequestDoc,
    own: Option<&ParametersDoc>,
    shared: Option<Parameters>,
    at: &str,
    errs: &mut Errors,
) -> Option<Parameters> {
    match (own, shared) {
        (None, p) => p,
        (Some(own), Some(_)) => {
            let mut mine = Errors::default();
            let p = parameters(Some(&merged(doc.parameters.as_ref(), own)), "", &mut mine);
            if let Some(inv) = mine.into_invalid() {
                let inv = inv.map_pointers(|p| {
                    let name = p.trim_start_matches('/');
                    if gives(own, name) {
                        format!("{at}/parameters{p}")
                    } else {
                        format!("/parameters{p}")
                    }
                });
                errs.absorb(inv, "");
            }
            p
        }
        // the fleet's own are wrong: reported once, at /parameters
        (Some(_), None) => None,
    }
}

/// The fleet problem's errors, each once: a robot without a tube certificate because the fleet
/// has none is told at `/parameters/certificate`.
fn certificate_once(doc: &FleetPlanRequestDoc, inv: Invalid) -> Invalid {
    let inv = inv.map_pointers(|p| match p.strip_suffix("/parameters/certificate") {
        Some(robot) => match robot
            .strip_prefix("/robots/")
            .and_then(|i| i.parse::<usize>().ok())
            .and_then(|i| doc.robots.get(i))
        {
            Some(r)
                if r.parameters
                    .as_ref()
                    .is_some_and(|o| gives(o, "certificate")) =>
            {
                p.to_string()
            }
            _ => "/parameters/certificate".to_string(),
        },
        None => p.to_string(),
    });
    let mut once = Errors::default();
    let mut seen = std::collections::HashSet::new();
    for e in inv.errors() {
        if seen.insert((e.code, e.pointer.clone())) {
            once.push(e.code, e.pointer.clone(), e.message.clone());
        }
    }
    once.into_invalid().unwrap_or(inv)
}

#[cfg(test)]
mod tests {
    use super::*;
    use utoipa::PartialSchema;

    #[test]
    fn the_id_schema_states_the_cores_rule() {
        for schema in [FleetRobotDoc::schema(), FleetMemberDoc::schema()] {
            let v = serde_json::to_value(schema).unwrap();
            let id = &v["properties"]["id"];
            assert_eq!(id["pattern"], ROBOT_ID_PATTERN, "{id}");
            assert_eq!(id["maxLength"], MAX_ROBOT_ID, "{id}");
        }
    }
}
