//! What a rollout simulates, validated (method §6).

use nalgebra::DVector;

/// Invariants: finite data; `dt > 0`; `horizon ≥ dt`; `sample_every ≥ 1`; starts of dimension `d`;
/// named cells exist; the unicycle only on a 2-D single integrator with `lookahead > 0`.
#[derive(Debug, Clone, PartialEq)]
pub struct RolloutSpec {
    pub agents: Vec<AgentStart>,
    /// `count` agents drawn uniformly over the cells' shrunk interiors from `seed`.
    pub random: Option<RandomAgents>,
    pub dt: f64,
    pub horizon: f64,
    pub noise: Option<Noise>,
    pub model: Model,
    pub sample_every: u64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct AgentStart {
    pub start: DVector<f64>,
    pub cell: Option<usize>,
    pub heading: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RandomAgents {
    pub count: usize,
    pub seed: u64,
}

/// `w_k ~ N(0, σ² I_m)` i.i.d., held over each step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise {
    pub std: f64,
    pub seed: u64,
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
