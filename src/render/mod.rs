//! Pictures: the paper's figure as plain SVG.

use crate::document::RolloutReport;
use crate::scenario::Scenario;
use crate::synthesis::ScenarioSolution;

/// Draws every cell's walls in its own colour, the reference curve, the control points coloured by
/// cell and the agents' paths coloured by start cell, with axes and a legend (2-D scenarios).
/// (Implementation in progress.)
pub fn plot(
    scenario: &Scenario,
    solution: Option<&ScenarioSolution>,
    rollout: Option<&RolloutReport>,
) -> String {
    let _ = (scenario, solution, rollout);
    unimplemented!("the SVG renderer is being implemented")
}
