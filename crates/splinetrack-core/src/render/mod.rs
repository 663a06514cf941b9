//! Pictures: the paper's figure as plain SVG 1.1 (no scripts, no external fonts or images).
//!
//! A [`Figure`] is a stack of [`Layer`]s: each knows its extent in metres, draws itself through the
//! equal-aspect world-to-picture [`Frame`], and contributes a section to the legend. The figure
//! lays out the plot area, the grid, the axes (ticks and labels in metres) and the legend around
//! them. [`plot`] assembles the scenario figure from the layers of this module: the cells'
//! walls ([`CellsLayer`]), the agents' paths ([`AgentsLayer`]), the reference
//! ([`ReferenceLayer`]) and, for a tube certificate (method §7), the band of radius ρ around the
//! reference ([`TubeLayer`]; figures of cell certificates are drawn exactly as without it). The
//! pictures of maps and plans add a map's boundary and holes ([`MapLayer`]) and a route's start
//! and goal ([`EndsLayer`]): [`plot_decomposition`] draws a map with its convex cells,
//! [`plot_plan`] a planned route. [`plot_fleet`] draws a planned fleet (every robot's route and
//! tube in its own colour, its start delay and holds) and [`animate_fleet`] a fleet's rollout as
//! an animated SVG (SMIL only, no scripts).
//!
//! Output is deterministic: the same input gives byte-identical SVG, every number written with at
//! most three decimals.

mod agents;
mod animation;
mod cells;
mod figure;
mod fleet;
mod frame;
mod layer;
mod map;
mod palette;
mod plan;
mod reference;
mod route;
mod svg;
mod tube;

#[cfg(test)]
mod tests;

pub use agents::{AgentShape, AgentsLayer};
pub use animation::{
    animate_fleet, animate_robots, MAX_CLOCK_LABELS, MAX_KEYFRAMES, MAX_REFERENCE_KEYFRAMES,
    TOLERANCE_PX,
};
pub use cells::{outline, CellShape, CellsLayer, MAX_LEGEND_CELLS};
pub use figure::Figure;
pub use fleet::{
    hold_label, plot_fleet, FleetRobotShape, RoutesLayer, ScheduleLayer, MAX_LEGEND_ROBOTS,
};
pub use frame::{Bounds, Frame};
pub use layer::{depth, Layer, LegendItem, LegendSection, Swatch};
pub use map::{MapLayer, MapPolygon};
pub use palette::{cell_colour, robot_colour, DISTINCT_COLOURS};
pub use plan::{plot_decomposition, plot_plan};
pub use reference::{ReferenceLayer, SegmentShape};
pub use route::EndsLayer;
pub use svg::{escape, format_number, Element, Num, Svg};
pub use tube::TubeLayer;

use crate::rollout::RolloutOutcome;
use crate::scenario::Scenario;
use crate::synthesis::{CellStatus, ScenarioSolution};

/// Why a figure cannot be drawn.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RenderError {
    #[error("only 2-D scenarios can be drawn; this scenario has d = {dim}")]
    UnsupportedDimension { dim: usize },
    #[error("the solve result is for scenario {found}, not for the scenario drawn ({expected})")]
    SolutionMismatch { expected: String, found: String },
    #[error("the solve result has {found} cells; the scenario has {expected}")]
    CellCountMismatch { expected: usize, found: usize },
    #[error("the outline of cell {cell} cannot be drawn: {reason}")]
    Outline { cell: usize, reason: String },
    #[error("the plan's scenario is not valid: {0}")]
    InvalidScenario(String),
    #[error("the fleet has {robots} robots but its plan or rollout has {members}")]
    FleetMismatch { robots: usize, members: usize },
}

/// Whether [`plot`] can draw `scenario` (only 2-D scenarios can); callers may ask before doing
/// expensive work for a figure.
pub fn check_drawable(scenario: &Scenario) -> Result<(), RenderError> {
    match scenario.dim() {
        2 => Ok(()),
        dim => Err(RenderError::UnsupportedDimension { dim }),
    }
}

/// Draws every cell's walls in its own colour (dashed when `solution` says it is not certified),
/// the reference curve, the control points coloured by cell, for a tube certificate the tube of
/// radius ρ around the reference, and the agents' paths coloured by their start cell, with axes in
/// metres and a legend. 2-D scenarios only.
pub fn plot(
    scenario: &Scenario,
    solution: Option<&ScenarioSolution>,
    rollout: Option<&RolloutOutcome>,
) -> Result<String, RenderError> {
    check_drawable(scenario)?;
    if let Some(s) = solution {
        check_solution(scenario, s)?;
    }
    let mut figure = Figure::new(title(scenario), subtitle(scenario, solution, rollout));
    figure.push(CellsLayer::new(scenario, solution)?);
    figure.push(ReferenceLayer::new(scenario));
    if let Some(tube) = TubeLayer::new(scenario) {
        figure.push(tube);
    }
    if let Some(report) = rollout {
        figure.push(AgentsLayer::new(report, scenario.cells().len()));
    }
    Ok(figure.render())
}

fn check_solution(scenario: &Scenario, solution: &ScenarioSolution) -> Result<(), RenderError> {
    if solution.id != scenario.id() {
        return Err(RenderError::SolutionMismatch {
            expected: scenario.id().to_string(),
            found: solution.id.clone(),
        });
    }
    if solution.cells.len() != scenario.cells().len() {
        return Err(RenderError::CellCountMismatch {
            expected: scenario.cells().len(),
            found: solution.cells.len(),
        });
    }
    Ok(())
}

fn title(scenario: &Scenario) -> String {
    let id: String = scenario.id().chars().take(12).collect();
    format!("splinetrack scenario {id}")
}

fn subtitle(
    scenario: &Scenario,
    solution: Option<&ScenarioSolution>,
    rollout: Option<&RolloutOutcome>,
) -> String {
    let cells = scenario.cells().len();
    let mut parts = vec![format!("{cells} cell{}", if cells == 1 { "" } else { "s" })];
    if let Some(s) = solution {
        let certified = s
            .cells
            .iter()
            .filter(|c| c.status == CellStatus::Certified)
            .count();
        parts.push(format!("{certified} certified"));
    }
    if let Some(r) = rollout {
        parts.push(format!(
            "{} agents, {} arrived, {} collided",
            r.summary.agents, r.summary.arrived, r.summary.collisions
        ));
    }
    parts.join(" · ")
}
