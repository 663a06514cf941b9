//! What the shared store holds, written and read back with verification: a value is used only
//! when it proves itself, whatever wrote it.
//!
//! - **A scenario** is its document ([`ScenarioDoc`]), under its id. Read back, it is validated
//!   under this replica's limits and must hash to the id it was asked for: a document under
//!   another id, or one that does not validate, is refused.
//! - **A cell** is the error matrix `G` of a certified gain, under the cell's key. Read back, the
//!   gain is rebuilt from `G` and the independent check of method §3 (§7 for tubes) is run on
//!   *the asking replica's own cell problem*; only a gain that passes is certified, with the rate,
//!   binding constraints and violation that this check computes (the stored bytes carry no rate to
//!   trust). Infeasible verdicts are not shared: one cannot be verified without solving again.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use splinetrack_core::scenario::Scenario;
use splinetrack_core::synthesis::{certify_gain, CellProblem, CellSolution, CellStatus};
use splinetrack_core::Limits;
use splinetrack_documents::{validate_scenario, ScenarioDoc};

/// A certified cell as stored: its error matrix, by rows, and how long its solve took.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CellRecord {
    g: Vec<Vec<f64>>,
    solve_time_ms: f64,
}

/// The stored form of `solution`: `None` unless it is certified.
pub fn encode_cell(solution: &CellSolution) -> Option<Vec<u8>> {
    if solution.status != CellStatus::Certified {
        return None;
    }
    let g = &solution.gain.as_ref()?.g;
    let record = CellRecord {
        g: g.row_iter().map(|r| r.iter().copied().collect()).collect(),
        solve_time_ms: solution.solve_time_ms,
    };
    serde_json::to_vec(&record).ok()
}

/// The certified solution of `problem` that `body` holds, or why it is refused.
pub fn decode_cell(problem: &CellProblem, body: &[u8]) -> Result<CellSolution, &'static str> {
    let record: CellRecord =
        serde_json::from_slice(body).map_err(|_| "a cell record that does not parse")?;
    let d = problem.dynamics.dim();
    if record.g.len() != d || record.g.iter().any(|r| r.len() != d) {
        return Err("a gain of another dimension");
    }
    if !(record.solve_time_ms.is_finite() && record.solve_time_ms >= 0.0) {
        return Err("a solve time that is not a finite duration");
    }
    let g = DMatrix::from_fn(d, d, |i, j| record.g[i][j]);
    let mut solution = certify_gain(problem, g).ok_or("a gain that fails the independent check")?;
    solution.solve_time_ms = record.solve_time_ms;
    Ok(solution)
}

/// The stored form of a scenario: its document.
pub fn encode_scenario(scenario: &Scenario) -> Option<Vec<u8>> {
    serde_json::to_vec(&ScenarioDoc::from(scenario)).ok()
}

/// The scenario `id` that `body` holds, validated under `limits`, or why it is refused.
pub fn decode_scenario(id: &str, body: &[u8], limits: &Limits) -> Result<Scenario, &'static str> {
    let doc: ScenarioDoc =
        serde_json::from_slice(body).map_err(|_| "a scenario record that does not parse")?;
    let scenario = validate_scenario(&doc, limits, "")
        .map_err(|_| "a scenario record that does not validate")?;
    if scenario.id() != id {
        return Err("a scenario whose content does not hash to its id");
    }
    Ok(scenario)
}

#[cfg(test)]
mod tests {
    use super::*;
    use splinetrack_core::synthesis::{solve_cell, SynthesisSettings};

    /// The repository's example of two overlapping cells.
    fn two_cells() -> Scenario {
        let text = include_str!("../../../examples/two-cells.json");
        let doc: ScenarioDoc = serde_json::from_str(text).unwrap();
        validate_scenario(&doc, &Limits::default(), "").unwrap()
    }

    #[test]
    fn a_scenario_comes_back_only_under_its_own_id() {
        let s = two_cells();
        let body = encode_scenario(&s).unwrap();
        let back = decode_scenario(s.id(), &body, &Limits::default()).unwrap();
        assert_eq!(back.id(), s.id());
        assert!(decode_scenario(&"0".repeat(64), &body, &Limits::default()).is_err());
        assert!(decode_scenario(s.id(), b"{}", &Limits::default()).is_err());
        let small = Limits {
            max_cells: 1,
            ..Limits::default()
        };
        assert!(
            decode_scenario(s.id(), &body, &small).is_err(),
            "over the limits"
        );
    }

    #[test]
    fn a_cell_comes_back_as_solved_and_a_changed_gain_does_not() {
        let s = two_cells();
        let p = CellProblem::from_scenario(&s, 0);
        let solved = solve_cell(&p, &SynthesisSettings::default());
        assert_eq!(solved.status, CellStatus::Certified);
        let body = encode_cell(&solved).unwrap();
        assert_eq!(decode_cell(&p, &body), Ok(solved.clone()));
        // doubled: over the gain bound; another shape; a NaN written as a string; not JSON
        let g = &solved.gain.as_ref().unwrap().g;
        let doubled = serde_json::json!({
            "g": g.row_iter().map(|r| r.iter().map(|v| 2.0 * v).collect::<Vec<_>>()).collect::<Vec<_>>(),
            "solve_time_ms": 1.0
        });
        assert!(decode_cell(&p, doubled.to_string().as_bytes()).is_err());
        let wrong = br#"{"g": [[-1.0]], "solve_time_ms": 1.0}"#;
        assert!(decode_cell(&p, wrong).is_err());
        let nan = br#"{"g": [["NaN", 0.0], [0.0, -1.0]], "solve_time_ms": 1.0}"#;
        assert!(decode_cell(&p, nan).is_err());
        assert!(decode_cell(&p, b"gain").is_err());
        let mut infeasible = solved.clone();
        infeasible.status = CellStatus::Infeasible;
        assert_eq!(
            encode_cell(&infeasible),
            None,
            "only certified cells are shared"
        );
    }
}
