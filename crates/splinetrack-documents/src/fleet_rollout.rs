//! Fleet rollouts on the wire: `POST /v1/fleet/rollouts` and `splinetrack fleet-rollout` — every
//! robot of a planned fleet simulated together on the shared clock with its schedule, and the
//! distances the pairs kept.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::fleet::{FleetPlanReport, ScheduleDoc, MAX_ROBOT_ID};
use super::validate::{validate_rollout, validate_scenario};
use super::{AgentReport, ModelDoc, NoiseDoc, RandomAgentsDoc, RolloutDoc, StartRegionDoc};
use crate::bounds::schema::Duration;
use crate::bounds::{DURATION, TIME};
use splinetrack_core::cancel::{Cancel, Cancelled};
use splinetrack_core::error::{ptr, ErrorCode as C, Errors, Invalid};
use splinetrack_core::fleet::rollout::{
    simulate_runs, FleetRollout, FleetRolloutSpec, FleetRun, FleetStart,
};
use splinetrack_core::fleet::{Hold, Schedule};
use splinetrack_core::render::{animate_robots, FleetRobotShape, RenderError};
use splinetrack_core::rollout::{
    unicycle_substeps, Model, RolloutSpec, DEFAULT_DT, DEFAULT_EXTRA_HORIZON, DEFAULT_SAMPLE_EVERY,
};
use splinetrack_core::scenario::Scenario;
use splinetrack_core::synthesis::{Controller, ScenarioSolution};
use splinetrack_core::Limits;

/// `POST /v1/fleet/rollouts`, `splinetrack fleet-rollout`: a fleet as `/v1/fleet/plan` answered
/// it, and how to simulate it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FleetRolloutRequestDoc {
    /// The answer of `/v1/fleet/plan`. Of each robot the rollout reads its `id`, its
    /// `plan.scenario` (solved again, from the cache when possible: the gains run are those the
    /// service certifies now, not the copy in `plan.result`) and its `schedule`; the rest is
    /// checked for its shape only.
    pub fleet: FleetPlanReport,
    /// Default: exact starts, no noise, the integrator model.
    #[serde(default)]
    pub rollout: FleetRolloutDoc,
}

/// How the fleet is simulated.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({
    "model": {"kind": "integrator"},
    "noise": {"kind": "uniform", "bound": 0.05, "seed": 7},
    "start": "tube",
    "seed": 1
}))]
pub struct FleetRolloutDoc {
    /// Default `{"kind": "integrator"}`; a unicycle steered by its look-ahead point as in
    /// `/v1/rollouts`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelDoc>,
    /// Every robot's input noise, held over each step; robot `i` draws from `seed + i`. Uniform
    /// noise at the fleet's `disturbance_bound` is what the tube certificates cover.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<NoiseDoc>,
    /// Integration step (s); default 0.01; at most the horizon.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Duration>)]
    pub dt: Option<f64>,
    /// Simulated time on the shared clock (s); at least the end of the latest schedule; default
    /// that end plus 20 s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Duration>)]
    pub horizon: Option<f64>,
    /// `exact` (the default): every robot starts on its reference's first point; `tube`: each
    /// uniformly within its tube radius of it (robot `i` from `seed + i`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<FleetStartDoc>,
    /// The seed of the `tube` starts; default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Keep every k-th integration step in each robot's `path` (the first and last are always
    /// kept); default 10. The pairs' distances are measured at every step whatever it is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(format = "uint64", minimum = 1, maximum = 18446744073709551615_u64)]
    pub sample_every: Option<u64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum FleetStartDoc {
    /// On the reference's first point.
    Exact,
    /// Uniformly in the ball of the tube radius around it.
    Tube,
}

/// A simulated fleet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FleetRolloutReport {
    /// In the order of the fleet's robots.
    pub robots: Vec<FleetAgentReport>,
    /// Every pair, once.
    pub pairs: Vec<PairReport>,
    pub summary: FleetRolloutSummary,
}

/// One robot's rollout: its id and what a rollout agent reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FleetAgentReport {
    pub id: String,
    #[serde(flatten)]
    pub agent: AgentReport,
}

/// The closest two robots came.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PairReport {
    pub a: String,
    pub b: String,
    /// `min_t ‖x_a(t) − x_b(t)‖ − c_a − c_b` over every integration step (m): the distance of the
    /// controlled points less both footprints (clearances); below 0 the robots touched.
    pub min_distance: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FleetRolloutSummary {
    /// Robots whose controlled point left its cell shrunk by its clearance.
    pub wall_collisions: usize,
    /// Pairs with `min_distance < 0`.
    pub robot_contacts: usize,
    /// Robots that arrived at their goal.
    pub arrived: usize,
    /// The smallest `min_distance` of every pair (m); null for a single robot.
    pub min_distance: Option<f64>,
}

/// A validated fleet rollout: every robot's id, scenario and schedule, and the simulation.
#[derive(Debug, Clone)]
pub struct FleetRolloutInput {
    pub robots: Vec<FleetRolloutRobot>,
    pub spec: FleetRolloutSpec,
    /// Keep every k-th step of each path in the report.
    pub sample_every: u64,
    /// Integration steps per robot.
    pub steps: u64,
}

#[derive(Debug, Clone)]
pub struct FleetRolloutRobot {
    pub id: String,
    pub scenario: Scenario,
    pub schedule: Schedule,
}

/// A schedule read back, checked against the robot's segment durations: a start delay and hold
/// times of the shared clock (finite, not negative), positive hold durations, holds in the order
/// of their segments, none at the last segment's end, and each beginning when the reference
/// reaches the end of its segment (within 10⁻⁶ of the time that follows from the durations).
pub(crate) fn schedule(
    doc: &ScheduleDoc,
    durations: &[f64],
    at: &str,
    errs: &mut Errors,
) -> Option<Schedule> {
    let start_delay = TIME.check(
        doc.start_delay,
        "start_delay (s)",
        &ptr(at, "start_delay"),
        errs,
    );
    let hat = ptr(at, "holds");
    let mut holds = Vec::with_capacity(doc.holds.len());
    // the shared clock when the reference reaches each switching point; without a valid start
    // delay the holds' times cannot be checked (the delay's error says why)
    let mut clock = start_delay.unwrap_or(0.0);
    let mut next = 0;
    for (k, h) in doc.holds.iter().enumerate() {
        let at = ptr(&hat, k);
        let t = TIME.check(h.t, "a hold's t (s)", &ptr(&at, "t"), errs);
        let duration = DURATION.check(
            h.duration,
            "a hold's duration (s)",
            &ptr(&at, "duration"),
            errs,
        );
        if h.segment >= durations.len().saturating_sub(1) || h.segment < next {
            errs.push(
                C::OutOfRange,
                ptr(&at, "segment"),
                format!(
                    "a hold is at the end of a segment after the previous hold's and before the \
                     last of the robot's {} segments, got segment {}",
                    durations.len(),
                    h.segment
                ),
            );
            return None;
        }
        clock += durations[next..=h.segment].iter().sum::<f64>();
        next = h.segment + 1;
        if let (Some(t), Some(duration)) = (t, duration) {
            if start_delay.is_some() && (t - clock).abs() > 1e-6 * clock.max(1.0) {
                errs.push(
                    C::OutOfRange,
                    ptr(&at, "t"),
                    format!(
                        "the hold at the end of segment {} begins when the reference reaches it, \
                         at t = {clock} s (the start delay, the segments' durations and the holds \
                         before it), not at {t} s",
                        h.segment
                    ),
                );
            }
            // the time that follows from the durations (the given one is within 10⁻⁶ of it), so
            // that the holds are in time order on the clock
            holds.push(Hold {
                t: clock,
                duration,
                segment: h.segment,
            });
            clock += duration;
        }
    }
    match (start_delay, holds.len() == doc.holds.len()) {
        (Some(start_delay), true) if errs.is_empty() => Some(Schedule { start_delay, holds }),
        _ => None,
    }
}

/// Validates a fleet rollout: every robot's id (unique), scenario (2-D, the same dynamics for
/// every robot; a tube certificate for `tube` starts) and schedule, and the simulation's numbers
/// and work (robots × steps within the limits of `/v1/rollouts`).
pub fn validate_fleet_rollout(
    doc: &FleetRolloutRequestDoc,
    limits: &Limits,
) -> Result<FleetRolloutInput, Invalid> {
    let robots = fleet_robots(doc, limits)?;
    let mut errs = Errors::default();
    check_shared_dynamics(&robots, &mut errs);
    let r = &doc.rollout;
    let start = fleet_start(r, &robots, &mut errs);
    let end = latest_schedule_end(&robots);
    let horizon = r.horizon.unwrap_or(end + DEFAULT_EXTRA_HORIZON);
    let spec = single_rollout(r, &robots, horizon, limits, &mut errs);
    if r.horizon.is_some_and(|h| h < end) {
        errs.push(
            C::OutOfRange,
            "/rollout/horizon",
            format!(
                "the horizon {horizon} s ends before the latest schedule, at {end} s: a fleet \
                 rollout covers every robot's schedule"
            ),
        );
    }
    let dt = r.dt.unwrap_or(DEFAULT_DT);
    let steps = (horizon / dt).ceil();
    if spec.is_some() && steps * robots.len() as f64 > limits.max_path_samples as f64 {
        errs.push(
            C::TooLarge,
            "/rollout/horizon",
            format!(
                "{} robots × {steps} steps exceed the limit of {} positions: a fleet rollout \
                 measures every pair at every step, so it keeps every robot's position at every \
                 step; simulate a shorter horizon or a longer dt",
                robots.len(),
                limits.max_path_samples
            ),
        );
    }
    errs.check()?;
    let Some(spec) = spec else {
        return Err(Invalid::one(
            C::OutOfRange,
            "/rollout",
            "the rollout is inconsistent",
        ));
    };
    Ok(FleetRolloutInput {
        robots,
        spec: FleetRolloutSpec {
            dt,
            extra: horizon - end,
            noise: spec.noise,
            model: spec.model,
            start,
            sample_every: r.sample_every.unwrap_or(DEFAULT_SAMPLE_EVERY),
        },
        sample_every: r.sample_every.unwrap_or(DEFAULT_SAMPLE_EVERY),
        steps: steps as u64,
    })
}

/// The fleet's robots, each with its id (unique), its scenario (2-D) and its schedule; refused
/// at once when the count is out of range, and with every robot's errors otherwise.
fn fleet_robots(
    doc: &FleetRolloutRequestDoc,
    limits: &Limits,
) -> Result<Vec<FleetRolloutRobot>, Invalid> {
    let mut errs = Errors::default();
    let members = &doc.fleet.robots;
    let rat = "/fleet/robots";
    let most = limits.max_fleet_robots.min(limits.max_agents);
    if members.is_empty() || members.len() > most {
        return Err(Invalid::one(
            if members.is_empty() {
                C::TooSmall
            } else {
                C::TooLarge
            },
            rat,
            format!(
                "a fleet rollout simulates 1 to {most} robots (the limits of fleets and of \
                 rollouts' agents), this one {}",
                members.len()
            ),
        ));
    }
    let mut seen: HashMap<&str, usize> = HashMap::with_capacity(members.len());
    let mut robots = Vec::with_capacity(members.len());
    for (i, m) in members.iter().enumerate() {
        let at = ptr(rat, i);
        if let Some((code, why)) = splinetrack_core::fleet::validate::id_fault(&m.id) {
            errs.push(code, ptr(&at, "id"), why);
        }
        if let Some(j) = seen.insert(&m.id, i) {
            errs.push(
                C::DuplicateId,
                ptr(&at, "id"),
                format!(
                    "robot {i} has the id `{}` of robot {j}: ids are unique",
                    m.id
                ),
            );
        }
        let sat = ptr(&ptr(&at, "plan"), "scenario");
        let scenario = match validate_scenario(&m.plan.scenario, limits, &sat) {
            Ok(s) => s,
            Err(inv) => {
                errs.absorb(inv, "");
                continue;
            }
        };
        if scenario.dim() != 2 {
            errs.push(
                C::OutOfRange,
                ptr(&sat, "segments"),
                format!(
                    "a fleet's robots move in the plane, this one in d = {}",
                    scenario.dim()
                ),
            );
            continue;
        }
        let durations: Vec<f64> = scenario.segments().iter().map(|s| s.duration()).collect();
        if let Some(schedule) = schedule(&m.schedule, &durations, &ptr(&at, "schedule"), &mut errs)
        {
            robots.push(FleetRolloutRobot {
                id: m.id.clone(),
                scenario,
                schedule,
            });
        }
    }
    errs.check()?;
    if robots.len() != members.len() {
        return Err(Invalid::one(
            C::OutOfRange,
            rat,
            "the fleet is inconsistent",
        ));
    }
    Ok(robots)
}

/// Every robot has the first robot's dynamics: a fleet shares one model.
fn check_shared_dynamics(robots: &[FleetRolloutRobot], errs: &mut Errors) {
    let Some(first) = robots.first() else {
        return;
    };
    for (i, r) in robots.iter().enumerate().skip(1) {
        if r.scenario.dynamics() != first.scenario.dynamics() {
            errs.push(
                C::OutOfRange,
                format!("/fleet/robots/{i}/plan/scenario/dynamics"),
                format!(
                    "robot `{}` has other dynamics than robot `{}`: a fleet shares one model",
                    r.id, first.id
                ),
            );
        }
    }
}

/// How the robots start; a `tube` start needs every robot's tube certificate.
fn fleet_start(r: &FleetRolloutDoc, robots: &[FleetRolloutRobot], errs: &mut Errors) -> FleetStart {
    let start = match r.start {
        None | Some(FleetStartDoc::Exact) => FleetStart::Exact,
        Some(FleetStartDoc::Tube) => FleetStart::Tube {
            seed: r.seed.unwrap_or(0),
        },
    };
    if matches!(start, FleetStart::Tube { .. }) {
        for (i, robot) in robots.iter().enumerate() {
            if robot.scenario.params().certificate.tube_radius().is_none() {
                errs.push(
                    C::TubeRequired,
                    format!("/fleet/robots/{i}/plan/scenario/parameters/certificate"),
                    format!(
                        "robot `{}` has no tube certificate: \"start\": \"tube\" starts each \
                         robot within its tube radius of its reference",
                        robot.id
                    ),
                );
            }
        }
    }
    start
}

/// When the last robot's schedule ends: its delay, its holds and its route.
fn latest_schedule_end(robots: &[FleetRolloutRobot]) -> f64 {
    robots
        .iter()
        .map(|r| {
            r.schedule.start_delay
                + r.schedule.holds.iter().map(|h| h.duration).sum::<f64>()
                + r.scenario
                    .segments()
                    .iter()
                    .map(|s| s.duration())
                    .sum::<f64>()
        })
        .fold(0.0, f64::max)
}

/// The checks of `/v1/rollouts` on the numbers and the work: as many agents as robots, over the
/// heaviest robot's scenario (every robot has its dynamics), its errors under `/rollout`.
fn single_rollout(
    r: &FleetRolloutDoc,
    robots: &[FleetRolloutRobot],
    horizon: f64,
    limits: &Limits,
    errs: &mut Errors,
) -> Option<RolloutSpec> {
    // the robot whose unicycle needs the most substeps per step (the largest gain bound)
    let heaviest = robots
        .iter()
        .map(|r| &r.scenario)
        .max_by(|a, b| a.params().max_gain.total_cmp(&b.params().max_gain))?;
    let single = RolloutDoc {
        random_agents: Some(RandomAgentsDoc {
            count: robots.len(),
            seed: 0,
            region: Some(StartRegionDoc::Cells),
        }),
        dt: r.dt,
        horizon: Some(horizon),
        noise: r.noise.clone(),
        model: r.model.clone(),
        sample_every: r.sample_every,
        ..RolloutDoc::default()
    };
    match validate_rollout(&single, heaviest, limits, "/rollout") {
        Ok(spec) => Some(spec),
        Err(inv) => {
            errs.absorb(inv, "");
            None
        }
    }
}

impl FleetRolloutInput {
    /// The simulation's work, known before it runs: every robot's integration steps (times a
    /// unicycle's RK4 substeps) and every pair's distance at every step.
    pub fn agent_steps(&self) -> u64 {
        let n = self.robots.len() as u64;
        let robot_steps: u64 = (self.robots.iter())
            .map(|r| match self.spec.model {
                Model::Integrator => 1,
                Model::Unicycle { .. } => {
                    unicycle_substeps(self.spec.dt, r.scenario.params().max_gain)
                }
            })
            .fold(0, u64::saturating_add);
        robot_steps
            .saturating_add(n * n.saturating_sub(1) / 2)
            .saturating_mul(self.steps)
    }

    /// Every robot's controllers from its solution (`solutions[i]` of robot `i`'s scenario), or
    /// `uncertified_route` at `/fleet/robots/i` for the first robot not certified on every cell.
    pub fn controllers(
        &self,
        solutions: &[&ScenarioSolution],
    ) -> Result<Vec<Vec<Controller>>, Invalid> {
        (self.robots.iter().zip(solutions).enumerate())
            .map(|(i, (robot, solution))| {
                solution.controllers().map_err(|cells| {
                    Invalid::one(
                        C::UncertifiedRoute,
                        ptr("/fleet/robots", i),
                        format!(
                            "the scenario of robot `{}` is not certified on cells {cells:?}: only \
                             certified routes can be simulated",
                            robot.id
                        ),
                    )
                })
            })
            .collect()
    }

    /// Simulates the fleet with every robot's `controllers` (of [`FleetRolloutInput::controllers`])
    /// and reports it.
    pub fn simulate(
        &self,
        controllers: &[Vec<Controller>],
        cancel: &Cancel,
    ) -> Result<FleetRolloutReport, Cancelled> {
        self.run(controllers, cancel)
            .map(|out| FleetRolloutReport::new(self, out))
    }

    /// Simulates the fleet with every robot's `controllers`: the core's rollout, every step kept.
    pub fn run(
        &self,
        controllers: &[Vec<Controller>],
        cancel: &Cancel,
    ) -> Result<FleetRollout, Cancelled> {
        let runs: Vec<FleetRun<'_>> = (self.robots.iter())
            .zip(controllers)
            .map(|(r, c)| FleetRun {
                scenario: &r.scenario,
                controllers: c,
                schedule: &r.schedule,
            })
            .collect();
        simulate_runs(&runs, &self.spec, cancel)
    }

    /// The animated SVG of `rollout` (of [`FleetRolloutInput::run`]): every robot's route and
    /// tube, and the robots moving on them (no map: a fleet's answer does not hold it).
    pub fn animate(&self, rollout: &FleetRollout) -> Result<String, RenderError> {
        let shapes = (self.robots.iter().enumerate())
            .map(|(i, r)| FleetRobotShape::of_run(i, &r.id, &r.scenario, &r.schedule))
            .collect::<Result<Vec<_>, _>>()?;
        animate_robots(shapes, None, rollout)
    }
}

impl FleetRolloutReport {
    /// The report of `rollout` of `input`'s robots (their paths thinned by the rollout).
    pub fn new(input: &FleetRolloutInput, rollout: FleetRollout) -> FleetRolloutReport {
        let id = |i: usize| {
            input
                .robots
                .get(i)
                .map(|r| r.id.clone())
                .unwrap_or_default()
        };
        let pairs: Vec<PairReport> = rollout
            .pairs
            .iter()
            .map(|p| PairReport {
                a: id(p.a),
                b: id(p.b),
                min_distance: p.min_distance,
            })
            .collect();
        FleetRolloutReport {
            summary: FleetRolloutSummary {
                wall_collisions: rollout.wall_collisions,
                robot_contacts: rollout.robot_contacts,
                arrived: rollout.arrived,
                min_distance: pairs.iter().map(|p| p.min_distance).reduce(f64::min),
            },
            pairs,
            robots: rollout
                .agents
                .into_iter()
                .enumerate()
                .map(|(i, a)| FleetAgentReport {
                    id: id(i),
                    agent: AgentReport::from(a),
                })
                .collect(),
        }
    }

    /// An upper bound on the bytes of the report of `input`, known before it runs: every number
    /// at the longest JSON form of a double, each robot with its fixed fields, its switches (at
    /// most one per segment) and its path rows, each pair with its ids.
    pub fn size_bound(input: &FleetRolloutInput) -> u64 {
        const NUMBER: u64 = 25;
        const AGENT_FIELDS: u64 = 600;
        const SWITCH: u64 = 40 + 3 * NUMBER;
        let n = input.robots.len() as u64;
        let samples = input.steps / input.sample_every.max(1) + 2;
        // [t, x, y] (a unicycle's adds its heading)
        let row = 4 * NUMBER + 2;
        let id = (MAX_ROBOT_ID as u64) * 6 + 8;
        let robots: u64 = input
            .robots
            .iter()
            .map(|r| {
                AGENT_FIELDS
                    + id
                    + 2 * NUMBER
                    + (r.scenario.segments().len() as u64) * SWITCH
                    + samples * row
            })
            .sum();
        let pairs = n * n.saturating_sub(1) / 2 * (2 * id + NUMBER + 40);
        robots.saturating_add(pairs).saturating_add(1024)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fleet::HoldDoc;

    fn check(start_delay: f64, holds: &[(usize, f64, f64)]) -> Result<Schedule, Vec<String>> {
        let doc = ScheduleDoc {
            start_delay,
            holds: holds
                .iter()
                .map(|&(segment, t, duration)| HoldDoc {
                    t,
                    duration,
                    segment,
                })
                .collect(),
        };
        let mut errs = Errors::default();
        schedule(&doc, &[1.0, 2.0, 3.0], "/s", &mut errs).ok_or_else(|| {
            errs.into_invalid()
                .map(|inv| inv.errors().iter().map(|e| e.pointer.clone()).collect())
                .unwrap_or_default()
        })
    }

    #[test]
    fn a_hold_begins_when_the_reference_reaches_the_end_of_its_segment() {
        // 0.5 s at the start, segment 0 (1 s), a hold of 1 s, segment 1 (2 s), a hold
        let s = check(0.5, &[(0, 1.5, 1.0), (1, 4.5, 0.25)]).unwrap();
        assert_eq!(s.start_delay, 0.5);
        assert_eq!(
            s.holds.iter().map(|h| (h.segment, h.t)).collect::<Vec<_>>(),
            [(0, 1.5), (1, 4.5)]
        );
        // the second hold forgetting the first one's duration, or the start delay
        assert_eq!(
            check(0.5, &[(0, 1.5, 1.0), (1, 3.5, 0.25)]).unwrap_err(),
            ["/s/holds/1/t"]
        );
        assert_eq!(check(0.5, &[(0, 1.0, 1.0)]).unwrap_err(), ["/s/holds/0/t"]);
    }

    #[test]
    fn holds_out_of_order_at_the_last_segment_or_of_no_segment_are_refused() {
        for holds in [
            vec![(1, 3.0, 1.0), (0, 1.0, 1.0)],
            vec![(0, 1.0, 1.0), (0, 2.0, 1.0)],
            vec![(2, 6.0, 1.0)],
            vec![(usize::MAX, 1.0, 1.0)],
        ] {
            let err = check(0.0, &holds).unwrap_err();
            assert!(
                err.iter().any(|p| p.ends_with("/segment")),
                "{holds:?}: {err:?}"
            );
        }
        assert_eq!(
            check(-1.0, &[(0, 1.0, 1.0)]).unwrap_err(),
            ["/s/start_delay"],
            "no hold's time is checked against a start delay that is refused"
        );
        assert_eq!(
            check(0.0, &[(0, 1.0, 0.0)]).unwrap_err(),
            ["/s/holds/0/duration"]
        );
    }
}
