//! What splinetrack answers: solve results and rollout results on the wire, and their
//! conversions from the core's outcomes.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use splinetrack_core::rollout::{
    AgentError, AgentOutcome, RolloutOutcome, RolloutSpec, RolloutSummary as Summary, Switch,
};
use splinetrack_core::synthesis::{self, CellSolution, ScenarioSolution};

/// The outcome of synthesizing every cell of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SolveReport {
    /// Hex SHA-256 of the canonical validated scenario.
    pub id: String,
    pub status: ScenarioStatus,
    pub cells: Vec<CellReport>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ScenarioStatus {
    /// Every cell certified.
    Certified,
    /// Some cells certified, some not.
    Partial,
    /// No cell certified.
    Infeasible,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum CellStatus {
    /// Solved with γ > 0 and the independent check of docs/method.md §3 passed.
    Certified,
    /// The solver proved infeasibility, or the best rate is γ ≤ 0.
    Infeasible,
    /// The solver stopped without a usable answer, or its answer failed the check.
    NumericalFailure,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CellReport {
    pub index: usize,
    pub status: CellStatus,
    /// The certified convergence rate (s⁻¹): `−λ_max(sym G)`.
    pub gamma: Option<f64>,
    pub gain: Option<GainDoc>,
    /// Constraints active at the optimum, e.g. `wall 2`, `wall 0 at rest`, `max_input u0+`, `max_gain`.
    pub binding: Vec<String>,
    pub check: Option<CheckDoc>,
    pub diagnosis: Option<DiagnosisDoc>,
    pub solve_time_ms: f64,
    /// Whether this cell's result came from the cache (HTTP only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cached: Option<bool>,
}

/// `u = K_y x + Σ_q K_p[q] p^{(q)}(τ)`; the error dynamics are `ė = G e + B w`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GainDoc {
    /// `d × d`.
    pub g: Vec<Vec<f64>>,
    /// `m × d`.
    pub k_y: Vec<Vec<f64>>,
    /// `n + 1` matrices `m × d`, on the reference and its derivatives.
    pub k_p: Vec<Vec<Vec<f64>>>,
}

/// The independent re-check of docs/method.md §3, recomputed from `G` alone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CheckDoc {
    /// Largest violation of (1)–(5), relative to the data's scale (≤ 1e-7 to pass; negative is slack).
    pub max_violation: f64,
}

/// Why a cell is not certified, and what would fix it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct DiagnosisDoc {
    /// A sentence a person can act on.
    pub message: String,
    /// The constraints that block certification.
    pub blocking: Vec<String>,
    /// The smallest `max_gain` that would certify this cell with everything else unchanged (none: no gain suffices).
    pub required_max_gain: Option<f64>,
    /// The shortest duration of this segment that is certified with the given parameters (none: no duration).
    pub shortest_duration: Option<f64>,
    /// Tube certificates: the smallest tube radius (m) that certifies this cell, when a larger
    /// radius helps (only the gain bound caps the rate) and the cell's control points admit it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub required_tube_radius: Option<f64>,
}

/// Simulated agents and what the certificate promised.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RolloutReport {
    pub agents: Vec<AgentReport>,
    pub summary: RolloutSummary,
}

impl RolloutReport {
    /// An upper bound on the bytes of the report of `spec` over a scenario of dimension `dim`
    /// with `segments` segments, known before it runs: every number is counted at the longest
    /// JSON form of a double (24 characters and a separator), each agent with its fixed fields,
    /// its switches (at most one per segment) and its path samples.
    pub fn size_bound(spec: &RolloutSpec, dim: usize, segments: usize) -> u64 {
        const NUMBER: u64 = 25;
        const AGENT_FIELDS: u64 = 600;
        const SWITCH: u64 = 40 + 3 * NUMBER;
        let agents = spec.agents.len() as u64 + spec.random.map_or(0, |r| r.count as u64);
        let steps = (spec.horizon / spec.dt).ceil().max(1.0) as u64;
        let samples = steps / spec.sample_every.max(1) + 2;
        // a row is [t, x_1, …, x_d] (a unicycle's adds its heading), in brackets; a monitor row
        // [error, clearance] beside it when asked
        let monitor = if spec.monitor { 2 * NUMBER + 3 } else { 0 };
        let row = (dim as u64).saturating_add(2).saturating_mul(NUMBER) + 2 + monitor;
        let agent = AGENT_FIELDS
            .saturating_add((dim as u64).saturating_mul(NUMBER))
            .saturating_add((segments as u64).saturating_mul(SWITCH))
            .saturating_add(samples.saturating_mul(row));
        agents.saturating_mul(agent).saturating_add(1024)
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct AgentReport {
    pub start: Vec<f64>,
    pub start_cell: Option<usize>,
    /// Rows `[t, x_1, …, x_d]` (unicycle: the look-ahead point, then the heading).
    pub path: Vec<Vec<f64>>,
    /// With `"monitor": true`, per row of `path`: `[‖x − p‖, clearance]` at that moment, `p` the
    /// reference in use, the clearance `min_i h_i(x)` over the active cell (m). Absent otherwise.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub monitor: Vec<[f64; 2]>,
    /// `min_t min_i h_i(x(t))` over the active cell, at every integration step (m).
    pub min_clearance: f64,
    pub collided: bool,
    pub arrived: bool,
    pub arrival_time: Option<f64>,
    pub final_error: f64,
    /// The largest tracking error `‖x − p‖` (m) over every integration step, `p` the reference in
    /// use (while tracking; at rest, the segment's end point). 0 when not simulated.
    pub max_error: f64,
    /// Tube certificates only: whether the start was within `tube_radius` of the point where its
    /// reference starts, the closest point of its segment (`‖x₀ − p(τ₀)‖ ≤ ρ (1 + 10⁻⁹)`). If
    /// not, the agent is simulated but outside its certificate: nothing is promised for it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub started_in_tube: Option<bool>,
    /// Tube certificates only: whether `‖x − p‖ ≤ ρ (1 + 10⁻⁹)` held at every integration step
    /// (what the certificate promises for a start in the tube and noise within `disturbance_bound`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tube_held: Option<bool>,
    /// Tube certificates only: the time (s) the agent spent outside its tube, summed over the
    /// integration steps that ended with `‖x − p‖ > ρ (1 + 10⁻⁹)` (after a push, say, or under
    /// noise beyond `disturbance_bound`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_outside_tube: Option<f64>,
    pub switches: Vec<SwitchDoc>,
    /// Without noise: whether `‖e(τ)‖ ≤ e^{−γτ}‖e(τ_s)‖` held on every segment; with noise: null.
    pub decay_bound_held: Option<bool>,
    /// Unicycle with speed limits: the steps on which the commanded `(v, ω) = M(θ) u` exceeded a
    /// limit (and was clipped).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub saturated_steps: Option<u64>,
    /// Set when this agent could not be simulated (e.g. its start lies outside every cell).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<AgentErrorDoc>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct AgentErrorDoc {
    pub code: String,
    pub message: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SwitchDoc {
    pub t: f64,
    pub from: usize,
    pub to: usize,
}

/// Counts over the simulated agents (agents with an `error` are not counted).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RolloutSummary {
    pub agents: usize,
    pub collisions: usize,
    pub arrived: usize,
    /// Over all simulated agents; null when none was simulated.
    pub min_clearance: Option<f64>,
    /// The largest `max_error` of the simulated agents (m); null when none was simulated.
    pub max_error: Option<f64>,
    /// Tube certificates only: how many agents started inside their tube.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub started_in_tube: Option<usize>,
    /// Tube certificates only: how many agents stayed in their tube at every step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tube_held: Option<usize>,
}

impl From<synthesis::ScenarioStatus> for ScenarioStatus {
    fn from(s: synthesis::ScenarioStatus) -> Self {
        match s {
            synthesis::ScenarioStatus::Certified => ScenarioStatus::Certified,
            synthesis::ScenarioStatus::Partial => ScenarioStatus::Partial,
            synthesis::ScenarioStatus::Infeasible => ScenarioStatus::Infeasible,
        }
    }
}

impl From<synthesis::CellStatus> for CellStatus {
    fn from(s: synthesis::CellStatus) -> Self {
        match s {
            synthesis::CellStatus::Certified => CellStatus::Certified,
            synthesis::CellStatus::Infeasible => CellStatus::Infeasible,
            synthesis::CellStatus::NumericalFailure => CellStatus::NumericalFailure,
        }
    }
}

impl From<&ScenarioSolution> for SolveReport {
    fn from(s: &ScenarioSolution) -> Self {
        SolveReport {
            id: s.id.clone(),
            status: s.status().into(),
            cells: s
                .cells
                .iter()
                .enumerate()
                .map(|(e, c)| CellReport::new(e, c))
                .collect(),
        }
    }
}

/// A matrix as a list of rows (`-0.0` written as `0.0`).
pub(crate) fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    m.row_iter()
        .map(|r| r.iter().map(|v| v + 0.0).collect())
        .collect()
}

impl CellReport {
    /// The report of cell `index`'s solution (`cached` unset: only the service knows it).
    pub fn new(index: usize, c: &CellSolution) -> Self {
        CellReport {
            index,
            status: c.status.into(),
            gamma: c.gamma,
            gain: c.gain.as_ref().map(|g| GainDoc {
                g: rows(&g.g),
                k_y: rows(&g.k_y),
                k_p: g.k_p.iter().map(rows).collect(),
            }),
            binding: c.binding.iter().map(ToString::to_string).collect(),
            check: c.max_violation.map(|v| CheckDoc { max_violation: v }),
            diagnosis: c.diagnosis.as_ref().map(|d| DiagnosisDoc {
                message: d.message.clone(),
                blocking: d.blocking.iter().map(ToString::to_string).collect(),
                required_max_gain: d.required_max_gain,
                shortest_duration: d.shortest_duration,
                required_tube_radius: d.required_tube_radius,
            }),
            solve_time_ms: c.solve_time_ms,
            cached: None,
        }
    }
}

impl From<RolloutOutcome> for RolloutReport {
    fn from(r: RolloutOutcome) -> Self {
        RolloutReport {
            agents: r.agents.into_iter().map(AgentReport::from).collect(),
            summary: r.summary.into(),
        }
    }
}

impl From<AgentOutcome> for AgentReport {
    fn from(a: AgentOutcome) -> Self {
        AgentReport {
            start: a.start,
            start_cell: a.start_cell,
            path: a.path,
            monitor: a.monitor,
            min_clearance: a.min_clearance,
            collided: a.collided,
            arrived: a.arrived,
            arrival_time: a.arrival_time,
            final_error: a.final_error,
            max_error: a.max_error,
            started_in_tube: a.started_in_tube,
            tube_held: a.tube_held,
            time_outside_tube: a.time_outside_tube,
            switches: a.switches.iter().map(SwitchDoc::from).collect(),
            decay_bound_held: a.decay_bound_held,
            saturated_steps: a.saturated_steps,
            error: a.error.map(AgentErrorDoc::from),
        }
    }
}

impl From<&Switch> for SwitchDoc {
    fn from(s: &Switch) -> Self {
        SwitchDoc {
            t: s.t,
            from: s.from,
            to: s.to,
        }
    }
}

impl From<AgentError> for AgentErrorDoc {
    fn from(e: AgentError) -> Self {
        AgentErrorDoc {
            code: e.code.as_str().to_string(),
            message: e.message,
        }
    }
}

impl From<Summary> for RolloutSummary {
    fn from(s: Summary) -> Self {
        RolloutSummary {
            agents: s.agents,
            collisions: s.collisions,
            arrived: s.arrived,
            min_clearance: s.min_clearance,
            max_error: s.max_error,
            started_in_tube: s.started_in_tube,
            tube_held: s.tube_held,
        }
    }
}
