//! A planned fleet simulated together on the shared clock: every robot runs its plan's
//! controllers on the runtime's tracker (method §6, §8) with its schedule as its clock (rate 0
//! before its start delay and during its holds, 1 otherwise), and the distances of every pair of
//! controlled points are measured at every integration step.
//!
//! The clock's rate changes take effect at the first integration step at or after their time (as
//! in every rollout), so a simulated reference may lag its schedule by up to one step `dt`.

use super::{FleetPlan, FleetProblem, Schedule};
use crate::cancel::{Cancel, Cancelled};
use crate::rollout::{
    simulate_on, AgentOutcome, AgentStart, Clock, Model, Noise, RandomAgents, RateChange,
    RolloutSpec, StartRegion,
};
use crate::scenario::Scenario;
use crate::synthesis::Controller;

/// Where each robot starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FleetStart {
    /// On its reference's first point.
    Exact,
    /// Uniformly in the ball of its tube radius around it, from the seed (plus the robot's index).
    Tube { seed: u64 },
}

/// How a fleet is simulated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FleetRolloutSpec {
    pub dt: f64,
    /// Simulated time after the last robot's schedule ends (s).
    pub extra: f64,
    /// Each robot's noise, its seed plus the robot's index.
    pub noise: Option<Noise>,
    pub model: Model,
    pub start: FleetStart,
    /// Keep every k-th integration step in each robot's path (the first and the last kept);
    /// the pairs' distances are measured at every step whatever it is.
    pub sample_every: u64,
}

/// The smallest distance of a pair of robots over the rollout.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairDistance {
    /// Indices of the robots, `a < b`.
    pub a: usize,
    pub b: usize,
    /// `min_t ‖x_a − x_b‖ − c_a − c_b` over every step (m): below 0 the footprints touch. Only
    /// pairs of two simulated robots (a robot whose simulation failed has no path).
    pub min_distance: f64,
}

/// A simulated fleet.
#[derive(Debug, Clone, PartialEq)]
pub struct FleetRollout {
    /// In the order of the fleet's robots, each path sampled every `sample_every` steps.
    pub agents: Vec<AgentOutcome>,
    pub pairs: Vec<PairDistance>,
    /// Robots whose controlled point left its shrunk cell.
    pub wall_collisions: usize,
    /// Pairs whose footprints touched.
    pub robot_contacts: usize,
    pub arrived: usize,
}

/// A robot's clock: rate 0 until its start delay and during each hold.
fn clock(schedule: &Schedule) -> Clock {
    let mut changes = Vec::with_capacity(2 * schedule.holds.len() + 2);
    if schedule.start_delay > 0.0 {
        changes.push(RateChange { t: 0.0, rate: 0.0 });
        changes.push(RateChange {
            t: schedule.start_delay,
            rate: 1.0,
        });
    }
    for h in &schedule.holds {
        changes.push(RateChange { t: h.t, rate: 0.0 });
        changes.push(RateChange {
            t: h.t + h.duration,
            rate: 1.0,
        });
    }
    Clock {
        changes,
        governor: None,
    }
}

/// One robot of a fleet rollout: its scenario, the certified controllers of every cell of it, and
/// when it runs it on the shared clock.
#[derive(Debug, Clone, Copy)]
pub struct FleetRun<'a> {
    pub scenario: &'a Scenario,
    pub controllers: &'a [Controller],
    pub schedule: &'a Schedule,
}

impl FleetRun<'_> {
    /// When its schedule ends on the shared clock: its start delay, its holds and its segments.
    pub fn schedule_end(&self) -> f64 {
        self.schedule.start_delay
            + self.schedule.holds.iter().map(|h| h.duration).sum::<f64>()
            + self
                .scenario
                .segments()
                .iter()
                .map(|s| s.duration())
                .sum::<f64>()
    }
}

/// Simulates every robot of `plan` (planned for `problem`) under `spec`: [`simulate_runs`] on the
/// plan's certified controllers.
pub fn simulate_fleet(
    problem: &FleetProblem,
    plan: &FleetPlan,
    spec: &FleetRolloutSpec,
    cancel: &Cancel,
) -> Result<FleetRollout, Cancelled> {
    debug_assert_eq!(problem.robots().len(), plan.members.len());
    let controllers: Vec<Vec<Controller>> = plan
        .members
        .iter()
        // a fleet's routes are certified on every cell (plan_fleet refuses others)
        .map(|m| m.plan.solution.controllers().unwrap_or_default())
        .collect();
    let runs: Vec<FleetRun<'_>> = plan
        .members
        .iter()
        .zip(&controllers)
        .filter(|(_, c)| !c.is_empty())
        .map(|(m, c)| FleetRun {
            scenario: &m.plan.scenario,
            controllers: c,
            schedule: &m.schedule,
        })
        .collect();
    simulate_runs(&runs, spec, cancel)
}

/// Simulates every robot of `runs` together on the shared clock under `spec`, one thread,
/// polling `cancel` per robot, every [`crate::cancel::POLL_STEPS`] steps and per pair. The
/// simulated time is the latest [`FleetRun::schedule_end`] plus `spec.extra`. Every robot's
/// position is kept at every integration step (16 bytes each: the pairs' distances are measured
/// there), its path only every `spec.sample_every` steps: the caller bounds robots × steps.
pub fn simulate_runs(
    runs: &[FleetRun<'_>],
    spec: &FleetRolloutSpec,
    cancel: &Cancel,
) -> Result<FleetRollout, Cancelled> {
    let horizon = runs.iter().map(FleetRun::schedule_end).fold(0.0, f64::max) + spec.extra;
    let mut agents = Vec::with_capacity(runs.len());
    let mut index = Vec::with_capacity(runs.len());
    let mut positions: Vec<Vec<[f64; 2]>> = Vec::with_capacity(runs.len());
    for (i, run) in runs.iter().enumerate() {
        let first = run.scenario.segments()[0].first();
        let (listed, random) = match spec.start {
            FleetStart::Exact => (
                vec![AgentStart {
                    start: first,
                    cell: Some(0),
                    heading: 0.0,
                    pushes: Vec::new(),
                }],
                None,
            ),
            FleetStart::Tube { seed } => (
                Vec::new(),
                Some(RandomAgents {
                    count: 1,
                    seed: seed.wrapping_add(i as u64),
                    region: StartRegion::Tube,
                }),
            ),
        };
        let noise = spec.noise.map(|n| match n {
            Noise::Gaussian { std, seed } => Noise::Gaussian {
                std,
                seed: seed.wrapping_add(i as u64),
            },
            Noise::Uniform { bound, seed } => Noise::Uniform {
                bound,
                seed: seed.wrapping_add(i as u64),
            },
        });
        let rollout = RolloutSpec {
            agents: listed,
            random,
            dt: spec.dt,
            horizon,
            noise,
            model: spec.model,
            sample_every: 1,
            monitor: false,
            control: Default::default(),
            clock: clock(run.schedule),
        };
        let mut out = simulate_on(run.scenario, run.controllers, &rollout, 1, cancel)?;
        // one agent asked, one simulated
        if let Some(mut agent) = out.agents.pop() {
            positions.push(agent.path.iter().map(|p| [p[1], p[2]]).collect());
            thin(&mut agent.path, spec.sample_every);
            agents.push(agent);
            index.push(i);
        }
    }
    let mut pairs = Vec::with_capacity(runs.len() * runs.len().saturating_sub(1) / 2);
    for b in 0..agents.len() {
        for a in 0..b {
            cancel.check()?;
            if positions[a].is_empty() || positions[b].is_empty() {
                continue;
            }
            let (ia, ib) = (index[a], index[b]);
            let need = runs[ia].scenario.params().clearance + runs[ib].scenario.params().clearance;
            let min = positions[a]
                .iter()
                .zip(&positions[b])
                .map(|(p, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt() - need)
                .fold(f64::INFINITY, f64::min);
            pairs.push(PairDistance {
                a: ia,
                b: ib,
                min_distance: min,
            });
        }
    }
    Ok(FleetRollout {
        wall_collisions: agents.iter().filter(|a| a.collided).count(),
        robot_contacts: pairs.iter().filter(|p| p.min_distance < 0.0).count(),
        arrived: agents.iter().filter(|a| a.arrived).count(),
        agents,
        pairs,
    })
}

/// Keeps every `k`-th row of `path` and its last.
fn thin(path: &mut Vec<Vec<f64>>, k: u64) {
    let (k, n) = (k.max(1) as usize, path.len());
    let mut kept = 0;
    for j in 0..n {
        if j % k == 0 || j + 1 == n {
            path.swap(kept, j);
            kept += 1;
        }
    }
    path.truncate(kept);
    path.shrink_to_fit();
}
