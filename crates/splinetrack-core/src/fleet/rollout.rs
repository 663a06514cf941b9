//! A planned fleet simulated together on the shared clock: every robot runs its plan's
//! controllers on the runtime's tracker (method §6, §8) with its schedule as its clock (rate 0
//! before its start delay and during its holds, 1 otherwise), and the distances of every pair of
//! controlled points are measured at every integration step.
//!
//! The clock's rate changes take effect at the first integration step at or after their time (as
//! in every rollout), so a simulated reference may lag its schedule by up to one step `dt`.

use super::{FleetPlan, FleetProblem};
use crate::cancel::{Cancel, Cancelled};
use crate::rollout::{
    simulate_on, AgentOutcome, AgentStart, Clock, Model, Noise, RandomAgents, RateChange,
    RolloutSpec, StartRegion,
};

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
}

/// The smallest distance of a pair of robots over the rollout.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairDistance {
    pub a: usize,
    pub b: usize,
    /// `min_t ‖x_a − x_b‖ − c_a − c_b` over every step (m): below 0 the footprints touch.
    pub min_distance: f64,
}

/// A simulated fleet.
#[derive(Debug, Clone, PartialEq)]
pub struct FleetRollout {
    /// In the order of the fleet's robots (every robot of a planned fleet), each sampled at
    /// every step.
    pub agents: Vec<AgentOutcome>,
    pub pairs: Vec<PairDistance>,
    /// Robots whose controlled point left its shrunk cell.
    pub wall_collisions: usize,
    /// Pairs whose footprints touched.
    pub robot_contacts: usize,
    pub arrived: usize,
}

/// A robot's clock: rate 0 until its start delay and during each hold.
fn clock(schedule: &super::Schedule) -> Clock {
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

/// Simulates every robot of `plan` (planned for `problem`) under `spec`, one thread, polling
/// `cancel` per robot and every [`crate::cancel::POLL_STEPS`] steps.
pub fn simulate_fleet(
    problem: &FleetProblem,
    plan: &FleetPlan,
    spec: &FleetRolloutSpec,
    cancel: &Cancel,
) -> Result<FleetRollout, Cancelled> {
    let horizon = plan
        .members
        .iter()
        .map(|m| {
            m.schedule.start_delay
                + m.schedule.holds.iter().map(|h| h.duration).sum::<f64>()
                + m.plan
                    .scenario
                    .segments()
                    .iter()
                    .map(|s| s.duration())
                    .sum::<f64>()
        })
        .fold(0.0, f64::max)
        + spec.extra;
    let mut agents = Vec::with_capacity(plan.members.len());
    let mut index = Vec::with_capacity(plan.members.len());
    for (i, m) in plan.members.iter().enumerate() {
        let Ok(controllers) = m.plan.solution.controllers() else {
            // a fleet's routes are certified on every cell (plan_fleet refuses others)
            continue;
        };
        let first = m.plan.scenario.segments()[0].first();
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
            clock: clock(&m.schedule),
        };
        let mut out = simulate_on(&m.plan.scenario, &controllers, &rollout, 1, cancel)?;
        if let Some(agent) = out.agents.pop() {
            agents.push(agent);
            index.push(i);
        }
    }
    let robots = problem.robots();
    let mut pairs = Vec::new();
    for b in 0..agents.len() {
        for a in 0..b {
            let (ia, ib) = (index[a], index[b]);
            let need = robots[ia].params.clearance + robots[ib].params.clearance;
            let min = agents[a]
                .path
                .iter()
                .zip(&agents[b].path)
                .map(|(p, q)| ((p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt() - need)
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
