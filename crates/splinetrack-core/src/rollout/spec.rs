//! What a rollout simulates, validated (method §6).

use nalgebra::DVector;

/// Invariants: finite data; `dt > 0`; `horizon ≥ dt`; `sample_every ≥ 1`; starts of dimension `d`;
/// named cells exist; the unicycle only on a 2-D single integrator with `lookahead > 0`; noise
/// sizes ≥ 0; a tube region only with a tube certificate.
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
