//! Pictures of the decomposition and planning core: a map with the convex cells of its
//! decomposition, and a planned route over its map with the route's cells, reference, start and goal.

use super::cells::{CellShape, CellsLayer};
use super::figure::Figure;
use super::layer::{Layer, LegendSection};
use super::map::MapLayer;
use super::reference::ReferenceLayer;
use super::route::EndsLayer;
use super::svg::format_number;
use super::tube::TubeLayer;
use super::{check_drawable, AgentsLayer, Frame, RenderError};
use crate::geometry::{Decomposition, FreeSpace};
use crate::planning::Plan;
use crate::rollout::RolloutOutcome;
use crate::synthesis::CellStatus;

/// A decomposition lists its cells in the legend only while there are this few.
const DECOMPOSITION_LEGEND_CELLS: usize = 12;

/// The map's boundary and holes under the decomposition's cells, each cell outlined in its palette
/// colour with a faint fill (overlaps show darker).
pub fn plot_decomposition(
    space: &FreeSpace,
    decomposition: &Decomposition,
) -> Result<String, RenderError> {
    let cells = decomposition.cells.len();
    let mut figure = Figure::new(
        "splinetrack decomposition",
        format!(
            "{cells} convex cell{} · {} overlaps · free area {} m²",
            if cells == 1 { "" } else { "s" },
            decomposition.overlaps.len(),
            format_number(decomposition.free_area, 2)
        ),
    );
    figure.push(MapLayer::new(space));
    figure.push(
        CellsLayer::from_polygons(&decomposition.cells).legend_limit(DECOMPOSITION_LEGEND_CELLS),
    );
    Ok(figure.render())
}

/// A planned route: the map (when the plan was made on one), the route's cells coloured as in
/// [`super::plot`] with the status of each from the plan's solve result, the reference (with its
/// tube for a tube certificate), the start and goal, and the agents of `rollout` (of the plan's
/// scenario) when given.
pub fn plot_plan(
    space: Option<&FreeSpace>,
    plan: &Plan,
    rollout: Option<&RolloutOutcome>,
) -> Result<String, RenderError> {
    let scenario = &plan.scenario;
    check_drawable(scenario)?;
    if plan.solution.cells.len() != scenario.cells().len() {
        return Err(RenderError::CellCountMismatch {
            expected: scenario.cells().len(),
            found: plan.solution.cells.len(),
        });
    }
    let shapes = scenario
        .cells()
        .iter()
        .zip(&plan.solution.cells)
        .enumerate()
        .map(|(index, (cell, result))| {
            CellShape::of(index, cell, Some(result.status), result.gamma)
        })
        .collect::<Result<Vec<_>, RenderError>>()?;
    let segments = scenario.segments();
    let (Some(first), Some(last)) = (segments.first(), segments.last()) else {
        return Err(RenderError::InvalidScenario(
            "the plan has no segments".into(),
        ));
    };
    let (p0, p1) = (first.eval(0.0), last.eval(last.duration()));
    let certified = plan
        .solution
        .cells
        .iter()
        .filter(|c| c.status == CellStatus::Certified)
        .count();
    let mut parts = vec![
        format!(
            "route through {} cells, {certified} certified",
            shapes.len()
        ),
        format!("{} adjustments", plan.adjustments.len()),
    ];
    if let Some(r) = rollout {
        parts.push(format!(
            "{} agents, {} arrived, {} collided",
            r.summary.agents, r.summary.arrived, r.summary.collisions
        ));
    }
    let mut figure = Figure::new("splinetrack planned route", parts.join(" · "));
    if let Some(space) = space {
        figure.push(MapLayer::new(space));
    }
    figure.push(RouteCells(CellsLayer::from_shapes(shapes)));
    figure.push(ReferenceLayer::new(scenario));
    if let Some(tube) = TubeLayer::new(scenario) {
        figure.push(tube);
    }
    if let Some(report) = rollout {
        figure.push(AgentsLayer::new(report, scenario.cells().len()));
    }
    figure.push(EndsLayer::new([p0[0], p0[1]], [p1[0], p1[1]]));
    Ok(figure.render())
}

/// The cells layer, titled for a route.
struct RouteCells(CellsLayer);

impl Layer for RouteCells {
    fn bounds(&self) -> super::Bounds {
        self.0.bounds()
    }

    fn draw(&self, frame: &Frame, svg: &mut super::Svg) {
        self.0.draw(frame, svg);
    }

    fn legend(&self) -> Option<LegendSection> {
        self.0.legend().map(|s| LegendSection {
            title: "Route cells".to_string(),
            ..s
        })
    }

    fn depth(&self) -> i32 {
        self.0.depth()
    }
}
