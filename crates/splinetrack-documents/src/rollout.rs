use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::ScenarioDoc;

/// Simulated agents over a synthesized scenario (docs/method.md §6).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({
    "agents": [{"start": [1.0, 0.5]}],
    "random_agents": {"count": 20, "seed": 1},
    "noise": {"std": 0.5, "seed": 7},
    "sample_every": 10
}))]
pub struct RolloutDoc {
    /// Agents with given starts.
    #[serde(default)]
    pub agents: Vec<AgentDoc>,
    /// Agents drawn uniformly over the cells' shrunk interiors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub random_agents: Option<RandomAgentsDoc>,
    /// Integration step (s); default 0.01.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    /// Simulated time (s); default the total duration plus 20 s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub horizon: Option<f64>,
    /// Gaussian input noise held over each step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<NoiseDoc>,
    /// Default `{"kind": "integrator"}`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelDoc>,
    /// Keep every k-th integration step in `path` (the first and last are always kept); default 10.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_every: Option<u64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AgentDoc {
    pub start: Vec<f64>,
    /// The start cell; default the lowest-index cell whose shrunk interior holds `start`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cell: Option<usize>,
    /// Initial heading (rad) of a unicycle; default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RandomAgentsDoc {
    pub count: usize,
    #[serde(default)]
    pub seed: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct NoiseDoc {
    /// σ of `w_k ~ N(0, σ² I)`.
    pub std: f64,
    #[serde(default)]
    pub seed: u64,
}

/// The simulated robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ModelDoc {
    /// The scenario's linear dynamics.
    Integrator,
    /// A differential-drive robot steered through its look-ahead point (2-D single integrator only).
    Unicycle {
        /// ℓ, metres ahead of the axle centre, > 0.
        lookahead: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        max_speed: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        max_turn_rate: Option<f64>,
    },
}

/// A scenario and a rollout in one document, so that any replica can answer without state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RolloutRequestDoc {
    pub scenario: ScenarioDoc,
    pub rollout: RolloutDoc,
}
