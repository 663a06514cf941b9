//! What a rollout simulates, validated (method §6).

use nalgebra::DVector;

use crate::runtime::Governor;
use crate::tolerance::STEP_COUNT_REL;

/// Invariants: finite data; `dt > 0`; `horizon ≥ dt`; `sample_every ≥ 1`; starts of dimension `d`;
/// named cells exist; the unicycle only on a 2-D single integrator with `lookahead > 0`; noise
/// sizes ≥ 0; a tube region only with a tube certificate; the control period and the latency
/// whole multiples of `dt` (a latency only with a period); rate changes in time order with rates
/// in `[0, 1]`; pushes of dimension `d` in time order.
#[derive(Debug, Clone, PartialEq)]
pub struct RolloutSpec {
    pub agents: Vec<AgentStart>,
    /// `count` agents drawn uniformly over their region from `seed`.
    pub random: Option<RandomAgents>,
    pub dt: f64,
    pub horizon: f64,
    pub noise: Option<Noise>,
    pub model: Model,
    pub sample_every: u64,
    /// Beside each path sample, the tracker's error `‖x − p‖` and the clearance in the active
    /// cell ([`super::AgentOutcome::monitor`]).
    pub monitor: bool,
    /// Continuous control (the default) or a control period with a latency.
    pub control: Control,
    /// The reference clock: rate changes and the governor.
    pub clock: Clock,
}

impl RolloutSpec {
    /// The rollout's work in agent-steps, known before it runs: agents × integration steps, times
    /// a unicycle's RK4 substeps per step (`max_gain` is the scenario's gain bound `k̄`, which
    /// sets them). It is what `limits.max_agent_steps` bounds.
    pub fn agent_steps(&self, max_gain: f64) -> u64 {
        let agents = self.agents.len() as u64 + self.random.map_or(0, |r| r.count as u64);
        let substeps = match self.model {
            Model::Integrator => 1,
            Model::Unicycle { .. } => super::unicycle::least_substeps(self.dt, max_gain),
        };
        agents
            .saturating_mul(step_count(self.horizon, self.dt))
            .saturating_mul(substeps)
    }
}

/// The integration steps of a rollout of `horizon` seconds at `dt`: the horizon in whole steps,
/// rounded up (a quotient a hair above a whole number, from rounding, is that number), at least 1.
/// Step `k = 1, 2, …` starts at `(k − 1) dt`.
pub fn step_count(horizon: f64, dt: f64) -> u64 {
    ((horizon / dt) - STEP_COUNT_REL).ceil().max(1.0) as u64
}

/// How the controller is run in a rollout.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Control {
    /// Continuously, as the certificate assumes: the closed loop is stepped exactly.
    #[default]
    Continuous,
    /// Every `period` seconds the tracker computes the command from the state measured `latency`
    /// seconds earlier, and the command is held until the next period (zero-order hold), as on
    /// a robot. Both are whole multiples of the integration step.
    Sampled { period: f64, latency: f64 },
}

impl Control {
    /// Integration steps of `dt` between two calls of the tracker: 1 when continuous, else the
    /// period in whole steps (at least 1). Calls are at the starts of steps `1, 1 + p, 1 + 2p, …`.
    pub fn period_steps(&self, dt: f64) -> u64 {
        match self {
            Control::Continuous => 1,
            Control::Sampled { period, .. } => ((period / dt).round() as u64).max(1),
        }
    }
}

/// The reference clock of every agent: the requested rate changes at the given times (from 1 at
/// `t = 0`), and with a governor a tube certificate's clock slows near the tube's edge.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Clock {
    pub changes: Vec<RateChange>,
    pub governor: Option<Governor>,
}

impl Clock {
    /// The requested rate at time `t`: that of the last change at or before `t`, else 1 (a
    /// binary search: the changes are in time order).
    pub fn rate_at(&self, t: f64) -> f64 {
        match self.changes.partition_point(|c| c.t <= t) {
            0 => 1.0,
            i => self.changes[i - 1].rate,
        }
    }
}

/// From time `t` (s) the requested clock rate is `rate ∈ [0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateChange {
    pub t: f64,
    pub rate: f64,
}

/// At time `t` (s) the agent is displaced by `by` (m): a bump, or a localization jump.
#[derive(Debug, Clone, PartialEq)]
pub struct Push {
    pub t: f64,
    pub by: DVector<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct AgentStart {
    pub start: DVector<f64>,
    pub cell: Option<usize>,
    pub heading: f64,
    /// Displacements during the rollout, in time order; each happens at the first step boundary
    /// at or after its time.
    pub pushes: Vec<Push>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RandomAgents {
    pub count: usize,
    pub seed: u64,
    pub region: StartRegion,
}

/// Where random agents start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StartRegion {
    /// Uniform over the union of the cells' shrunk interiors (method §6).
    #[default]
    Cells,
    /// Uniform in the ball of radius ρ around the first segment's first control point (method §7;
    /// tube certificates only, validation refuses it otherwise).
    Tube,
}

/// Input noise, i.i.d. over the steps and held over each; agent `i` draws on stream `i` of `seed`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Noise {
    /// `w_k ~ N(0, σ² I_m)` (method §6), `std` = σ ≥ 0.
    Gaussian { std: f64, seed: u64 },
    /// `w_k` uniform in `[−w̄, w̄]^m` (method §7), `bound` = w̄ ≥ 0: the bounded disturbance
    /// `‖w‖∞ ≤ w̄` of the certificates.
    Uniform { bound: f64, seed: u64 },
}

impl Noise {
    pub fn seed(&self) -> u64 {
        match *self {
            Noise::Gaussian { seed, .. } | Noise::Uniform { seed, .. } => seed,
        }
    }

    /// σ or w̄: zero is no noise.
    pub fn size(&self) -> f64 {
        match *self {
            Noise::Gaussian { std, .. } => std,
            Noise::Uniform { bound, .. } => bound,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Model {
    Integrator,
    Unicycle {
        lookahead: f64,
        max_speed: Option<f64>,
        max_turn_rate: Option<f64>,
    },
}

/// Default integration step (s).
pub const DEFAULT_DT: f64 = 0.01;
/// Default `sample_every`.
pub const DEFAULT_SAMPLE_EVERY: u64 = 10;
/// Seconds simulated past the total duration by default.
pub const DEFAULT_EXTRA_HORIZON: f64 = 20.0;
