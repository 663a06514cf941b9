//! What a rollout found, per agent and in summary: the domain result of [`super::simulate`].

use std::fmt;

/// One simulated (or refused) agent.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentOutcome {
    pub start: Vec<f64>,
    pub start_cell: Option<usize>,
    /// Rows `[t, x_1, …, x_d]` (unicycle: the look-ahead point, then the heading).
    pub path: Vec<Vec<f64>>,
    /// With [`super::RolloutSpec::monitor`], per row of `path`: `[‖x − p‖, clearance]` at that
    /// moment, `p` the reference in use and the clearance `min_i h_i(x)` over the active cell (m);
    /// empty otherwise.
    pub monitor: Vec<[f64; 2]>,
    /// `min_t min_i h_i(x(t))` over the active cell, at every integration step (m).
    pub min_clearance: f64,
    pub collided: bool,
    pub arrived: bool,
    pub arrival_time: Option<f64>,
    pub final_error: f64,
    /// The largest tracking error `‖x − p‖` over every integration step (m), `p` the reference in
    /// use (tracking, or at rest at a segment's end).
    pub max_error: f64,
    /// Tube certificates: whether `‖x₀ − p(τ₀)‖ ≤ ρ (1 + 10⁻⁹)`, i.e. the agent started inside
    /// its certificate; `None` for cell certificates.
    pub started_in_tube: Option<bool>,
    /// Tube certificates: whether `‖x − p‖ ≤ ρ (1 + 10⁻⁹)` at every integration step; `None` for
    /// cell certificates.
    pub tube_held: Option<bool>,
    /// Tube certificates: the time (s) with `‖x − p‖ > ρ (1 + 10⁻⁹)`, summed over the integration
    /// steps that end outside the tube; `None` for cell certificates.
    pub time_outside_tube: Option<f64>,
    pub switches: Vec<Switch>,
    /// Without noise: whether `‖e‖ ≤ e^{−γ(t−t_s)}‖e(t_s)‖` held on every interval; with noise: `None`.
    pub decay_bound_held: Option<bool>,
    /// Unicycle with speed limits: the steps on which `M(θ) u` exceeded a limit (`v` or `ω` clipped).
    pub saturated_steps: Option<u64>,
    /// Set when this agent could not be simulated.
    pub error: Option<AgentError>,
}

/// A change of cell at time `t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Switch {
    pub t: f64,
    pub from: usize,
    pub to: usize,
}

/// Why one agent was not simulated; the rollout's other agents are unaffected.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentError {
    pub code: AgentErrorCode,
    pub message: String,
}

/// The stable classes of per-agent errors; [`AgentErrorCode::as_str`] is part of the API.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AgentErrorCode {
    /// The start lies outside the shrunk cell the agent names (or that cell does not exist).
    StartOutsideCell,
    /// The start lies outside every shrunk cell.
    OutsideCells,
    /// No random start could be drawn.
    SamplingFailed,
    /// Some cell has no certified controller.
    NoController,
    /// The simulation of this agent failed unexpectedly (a bug).
    SimulationFailed,
    /// The simulated state left the floating-point range.
    SimulationDiverged,
}

impl AgentErrorCode {
    pub fn as_str(self) -> &'static str {
        match self {
            AgentErrorCode::StartOutsideCell => "start_outside_cell",
            AgentErrorCode::OutsideCells => "outside_cells",
            AgentErrorCode::SamplingFailed => "sampling_failed",
            AgentErrorCode::NoController => "no_controller",
            AgentErrorCode::SimulationFailed => "simulation_failed",
            AgentErrorCode::SimulationDiverged => "simulation_diverged",
        }
    }
}

impl fmt::Display for AgentErrorCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl AgentError {
    pub fn new(code: AgentErrorCode, message: impl Into<String>) -> Self {
        AgentError {
            code,
            message: message.into(),
        }
    }
}

/// Counts over the simulated agents.
#[derive(Debug, Clone, PartialEq)]
pub struct RolloutSummary {
    pub agents: usize,
    pub collisions: usize,
    pub arrived: usize,
    /// Over all simulated agents; `None` when none was simulated.
    pub min_clearance: Option<f64>,
    /// The largest `max_error` of the simulated agents; `None` when none was simulated.
    pub max_error: Option<f64>,
    /// Tube certificates: the simulated agents that started inside their tube; else `None`.
    pub started_in_tube: Option<usize>,
    /// Tube certificates: the simulated agents whose tube held at every step; else `None`.
    pub tube_held: Option<usize>,
}

/// Every agent in the order of the rollout (explicit agents, then random ones), and the summary.
#[derive(Debug, Clone, PartialEq)]
pub struct RolloutOutcome {
    pub agents: Vec<AgentOutcome>,
    pub summary: RolloutSummary,
}
