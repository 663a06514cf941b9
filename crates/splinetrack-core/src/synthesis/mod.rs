//! Per-cell controller synthesis (method §3): the reduced SDP assembled for Clarabel (`program`), the
//! independent check of a returned `G` (`check`), and the diagnosis of infeasible cells (`diagnosis`).
//!
//! A gain is called certified only after the check passed.

mod check;
mod constraints;
pub mod crosscheck;
mod diagnosis;
mod gain;
mod program;
mod solve;

pub use check::{check_gain, CheckOutcome, CHECK_TOLERANCE};
pub use constraints::Constraint;
pub use diagnosis::Diagnosis;
pub use gain::Gain;
pub use program::CellProblem;
pub use solve::{
    solve_cell, solve_scenario, CellSolution, CellStatus, Controller, ScenarioSolution,
    ScenarioStatus, SynthesisSettings,
};
