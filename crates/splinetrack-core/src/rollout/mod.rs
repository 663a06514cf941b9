//! Simulated agents (method §6, §7): exact stepping of the switched closed loop, input noise,
//! unicycles.
//!
//! # What one agent does
//!
//! - **Start.** Its cell is the one it names, which must contain the start in its shrunk region
//!   (else the per-agent error `start_outside_cell`), or the lowest-index cell whose shrunk region
//!   contains it (else `outside_cells`). An agent that is not simulated keeps its place in the
//!   report with `error` set, an empty path, `min_clearance`, `final_error` and `max_error` 0
//!   (placeholders, not measurements) and `start_cell` null; the summary counts only simulated
//!   agents. (A random start that cannot be drawn, `sampling_failed`, has an empty `start`.) The
//!   reference starts at the closest point `τ₀ = argmin ‖p_e(τ) − x₀‖`, `x_p(0) = x_p(τ₀)`.
//!   Random agents start uniformly over the union of the shrunk cells, or (region `Tube`, tube
//!   certificates) uniformly in the ball of radius ρ around the first control point `P_{0,0}`:
//!   such a start follows the same rule, so it gets cell 0 (`P_{0,0}` lies in cell 0 shrunk by
//!   `r + ρ`) and `‖x₀ − p(τ₀)‖ ≤ ‖x₀ − P_{0,0}‖ ≤ ρ`.
//! - **Modes.** Tracking (τ advances) or at rest at the segment's end `(P_{e,n}, 0, …)`. When τ
//!   reaches `T_e` (the step is split there, so the event happens at exactly that time): on the last
//!   segment the agent rests for good; otherwise it switches to segment `e+1` at τ = 0 if its state is
//!   in `X_{e+1,r}` (clearance ≥ 0, boundary included), else it rests under cell `e`'s controller
//!   (certificate (4)) and switches at the end of the first step that finds it in `X_{e+1,r}`.
//!   With a tube certificate the test is `clearance ≥ −10⁻⁹ L` (`L` the scale below): an agent in
//!   its tube is within ρ of `P_{e,n}`, so in `X_{e+1,r}`, and `‖e‖ = ρ` puts it on the boundary,
//!   where rounding must not keep it waiting (method §7: it switches at once).
//!   Switch events `{t, from, to}` are recorded. (A switching point on the boundary of `X_{e+1,r}`
//!   can leave an agent that approaches it from outside resting there until the horizon: it is then
//!   reported as not arrived, never switched early into a cell whose certificate does not cover it.)
//! - **Stepping.** Between events the closed loop is linear in `z = (x, x_p)`; it is stepped with the
//!   exact matrix exponential of the system augmented with the held noise (module `linear`), precomputed
//!   once per cell for `dt` (the at-rest mode uses the same matrix: its reference is an equilibrium).
//!   Only split steps (at a segment's end, a short last step) compute an exponential on the fly.
//! - **Noise.** Gaussian `w_k ~ N(0, σ² I_m)` or uniform `w_k ∈ [−w̄, w̄]^m` (each component
//!   `w̄ (2U − 1)`, `U` uniform in `[0, 1)`, so `|w_k,j| ≤ w̄` exactly), i.i.d., held over step `k`
//!   (also across a split). Agent `i` (its place in the report) draws from ChaCha8 seeded with the
//!   noise seed on stream `i`, so reports are reproducible on every machine and independent of the
//!   thread count. A size of 0 is no noise.
//! - **Unicycle** (module `unicycle`): `start` is the look-ahead point `q₀` (so starts compare with
//!   integrator agents), `heading` is `θ₀`, the axle starts at `q₀ − ℓ(cosθ₀, sinθ₀)`. The robot is
//!   integrated with RK4; every measurement below is of `q`, and path rows are `[t, q_x, q_y, θ]`.
//!   The noise moves the body, `(ẋ, ẏ) = v_s (cosθ, sinθ) + w`, so `q̇ = M(θ)⁻¹ sat(M(θ) u) + w`.
//!   `saturated_steps` (only with a speed limit) counts the steps where `M(θ) u` exceeded a limit.
//!
//! # What is measured, after every integration step (and at every event)
//!
//! - `min_clearance = min_t min_i h_i(x(t))`, `h_i = g_i − r − f_iᵀx` over the walls of the **active**
//!   cell's shrunk region; `collided` means it went below zero, i.e. the agent left the shrunk cell
//!   whose certificate was in force (not necessarily the unshrunk one).
//! - `max_error = max_t ‖e(t)‖`, `e = x − p` while tracking and `e = x − P_{e,n}` at rest. With a
//!   tube certificate of radius ρ, `started_in_tube` is `‖e(0)‖ ≤ ρ (1 + 10⁻⁹)` (inside the
//!   certificate: nothing is promised otherwise) and `tube_held` is `‖e(t)‖ ≤ ρ (1 + 10⁻⁹)` at
//!   every step (so an agent that starts outside never holds it).
//! - `decay_bound_held` (only without noise): every mode or cell change at `t_s` starts an interval
//!   on which `‖e(t)‖ ≤ e^{−γ(t−t_s)} ‖e(t_s)‖ (1 + 10⁻⁹) + ε` must hold, γ the active cell's rate;
//!   ε is 10⁻⁹ (integrator) or 10⁻⁷ (unicycle, integration error) times the scenario's scale `L`
//!   (the diagonal of the shrunk cells' bounding box, at least 1 m).
//! - **Arrival**: the first time the agent, at rest at the final point, is within `10⁻³ L` of it,
//!   plus with Gaussian noise 3× a bound on the stationary RMS error `σ‖Γ‖_F / √(1 − e^{−2γ dt})` of
//!   the last cell, and with uniform noise the ultimate bound `β/γ` of the last cell (`β` the
//!   largest `‖B w‖₂` over `‖w‖∞ ≤ w̄`: `D⁺‖e‖ ≤ −γ‖e‖ + β` at rest). Without noise, and with
//!   uniform noise, the ball `‖e‖ ≤ tolerance` is invariant at rest, so the agent stays within it
//!   afterwards. `final_error` is `‖x − P_final‖` at the horizon.
//! - `path`: `[t, x_1, …, x_d]` at step 0, every `sample_every` steps, and the last step.

mod agent;
mod linear;
mod outcome;
mod spec;
mod start;
#[cfg(test)]
mod tests;
mod unicycle;

pub use outcome::*;
pub use spec::*;
pub use unicycle::least_substeps as unicycle_substeps;

use crate::cancel::{Cancel, Cancelled};
use crate::scenario::Scenario;
use crate::synthesis::Controller;
use agent::{failed, World};

/// Simulates every agent of `spec` (the explicit ones, then the random ones) on `scenario` with one
/// certified controller per cell, in parallel over the available cores. Never panics on validated
/// input: an agent that cannot be simulated gets a per-agent `error`.
pub fn simulate(
    scenario: &Scenario,
    controllers: &[Controller],
    spec: &RolloutSpec,
) -> RolloutOutcome {
    let never = Cancel::never();
    match simulate_on(
        scenario,
        controllers,
        spec,
        crate::parallel::default_threads(),
        &never,
    ) {
        Ok(outcome) => outcome,
        // a token that never fires does not cancel
        Err(Cancelled) => RolloutOutcome {
            agents: Vec::new(),
            summary: summarize(&[], false),
        },
    }
}

/// [`simulate`] on at most `threads` threads (the HTTP service runs each rollout on one of its
/// bounded workers, so it asks for one), polling `cancel` per agent and every
/// [`POLL_STEPS`](crate::cancel::POLL_STEPS) steps of each.
pub fn simulate_on(
    scenario: &Scenario,
    controllers: &[Controller],
    spec: &RolloutSpec,
    threads: usize,
    cancel: &Cancel,
) -> Result<RolloutOutcome, Cancelled> {
    let mut starts: Vec<Result<AgentStart, AgentError>> =
        spec.agents.iter().cloned().map(Ok).collect();
    if let Some(random) = spec.random {
        starts.extend(start::random_starts(scenario, random));
    }
    let agents = match World::new(scenario, controllers, spec) {
        Ok(world) => run_all(&world, &starts, threads, cancel)?,
        Err(error) => starts.iter().map(|s| not_simulated(s, &error)).collect(),
    };
    let tube = scenario.params().certificate.tube_radius().is_some();
    Ok(RolloutOutcome {
        summary: summarize(&agents, tube),
        agents,
    })
}

/// Agents on the available cores; each result goes to its agent's place, so the report does not
/// depend on the schedule.
fn run_all(
    world: &World,
    starts: &[Result<AgentStart, AgentError>],
    threads: usize,
    cancel: &Cancel,
) -> Result<Vec<AgentOutcome>, Cancelled> {
    let reports = crate::parallel::map_indexed(starts.len(), threads, |i| match &starts[i] {
        Ok(a) => world.run(i, a, cancel),
        Err(error) => Ok(failed(Vec::new(), error.clone())),
    });
    cancel.check()?;
    let crashed = AgentError::new(
        AgentErrorCode::SimulationFailed,
        "the simulation of this agent failed unexpectedly",
    );
    let diverged = agent::diverged();
    reports
        .into_iter()
        .zip(starts)
        .map(|(r, s)| match r {
            Some(Ok(r)) if is_finite(&r) => Ok(r),
            Some(Ok(_)) => Ok(not_simulated(s, &diverged)),
            Some(Err(Cancelled)) => Err(Cancelled),
            None => Ok(not_simulated(s, &crashed)),
        })
        .collect()
}

/// Every number of a report is finite: JSON has no NaN, and a serializer would write `null`.
fn is_finite(r: &AgentOutcome) -> bool {
    let numbers = [
        r.min_clearance,
        r.final_error,
        r.max_error,
        r.arrival_time.unwrap_or(0.0),
    ];
    numbers.iter().all(|v| v.is_finite())
        && r.path.iter().flatten().all(|v| v.is_finite())
        && r.switches.iter().all(|s| s.t.is_finite())
}

/// The report of an agent that was not simulated because of `error` (a random start that could not
/// be drawn keeps the reason it failed, and an empty `start`).
fn not_simulated(start: &Result<AgentStart, AgentError>, error: &AgentError) -> AgentOutcome {
    match start {
        Ok(a) => failed(a.start.as_slice().to_vec(), error.clone()),
        Err(own) => failed(Vec::new(), own.clone()),
    }
}

/// Counts over the simulated agents; the tube counts only for a tube certificate (`tube`).
fn summarize(agents: &[AgentOutcome], tube: bool) -> RolloutSummary {
    let simulated: Vec<&AgentOutcome> = agents.iter().filter(|a| a.error.is_none()).collect();
    let count = |flag: fn(&AgentOutcome) -> Option<bool>| {
        tube.then(|| simulated.iter().filter(|a| flag(a) == Some(true)).count())
    };
    RolloutSummary {
        agents: simulated.len(),
        collisions: simulated.iter().filter(|a| a.collided).count(),
        arrived: simulated.iter().filter(|a| a.arrived).count(),
        min_clearance: simulated.iter().map(|a| a.min_clearance).reduce(f64::min),
        max_error: simulated.iter().map(|a| a.max_error).reduce(f64::max),
        started_in_tube: count(|a| a.started_in_tube),
        tube_held: count(|a| a.tube_held),
    }
}

#[cfg(test)]
mod finiteness_tests {
    use super::*;

    #[test]
    fn a_report_with_a_non_finite_number_is_caught() {
        let err = AgentError::new(AgentErrorCode::SimulationFailed, "y");
        let mut r = failed(vec![0.0, 0.0], err);
        r.path = vec![vec![0.0, 1.0, 2.0]];
        assert!(is_finite(&r));
        r.path.push(vec![0.01, f64::NAN, 2.0]);
        assert!(!is_finite(&r));
        r.path.pop();
        r.final_error = f64::INFINITY;
        assert!(!is_finite(&r));
    }
}
