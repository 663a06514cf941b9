//! Per-cell controller synthesis: the reduced SDP of method §3 assembled for Clarabel (`program`),
//! the tube certificate's program of §7 (`tube`), the independent check of a returned `G` (`check`),
//! and the diagnosis of infeasible cells (`diagnosis`).
//!
//! A gain is called certified only after the check passed.

mod check;
mod constraints;
pub mod crosscheck;
mod diagnosis;
mod gain;
mod program;
#[cfg(test)]
mod psd_answers;
mod solve;
mod tube;

pub use check::{check_gain, rate_floor, CheckOutcome, CHECK_TOLERANCE};
pub use constraints::Constraint;
pub use diagnosis::Diagnosis;
pub use gain::Gain;
pub use program::CellProblem;
pub use solve::{
    certify_gain, solve_cell, solve_scenario, CellSolution, CellSource, CellStatus, Controller,
    ScenarioSolution, ScenarioStatus, SolveEach, SynthesisSettings,
};
pub use tube::disturbance_speed;
