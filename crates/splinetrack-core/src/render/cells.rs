//! The cells' walls: one outlined, lightly filled polygon per cell in the cell's colour, dashed when
//! a solve result says the cell is not certified.

use super::frame::{Bounds, Frame};
use super::layer::{depth, Layer, LegendItem, LegendSection, Swatch, DASHES};
use super::palette::cell_colour;
use super::svg::{format_number, points, Element, Svg};
use super::RenderError;
use crate::geometry::{ConvexPolygon, PolytopeError};
use crate::scenario::{Cell, Scenario};
use crate::synthesis::CellStatus;
use crate::synthesis::ScenarioSolution;

/// Vertex enumeration budget for cells given by half-spaces: `C(256, 2)` wall pairs, the most a
/// valid 2-D cell can have, fits well within it.
const VERTEX_BUDGET: u64 = 1_000_000;

/// The legend lists at most this many cells, then says how many more there are.
pub const MAX_LEGEND_CELLS: usize = 40;

/// One cell as drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct CellShape {
    pub index: usize,
    /// Counter-clockwise vertices (m).
    pub vertices: Vec<[f64; 2]>,
    /// From a solve result, when one is drawn with the scenario.
    pub status: Option<CellStatus>,
    pub gamma: Option<f64>,
}

impl CellShape {
    /// Scenario cell `index` outlined, with its status and rate when a result is drawn too.
    pub fn of(
        index: usize,
        cell: &Cell,
        status: Option<CellStatus>,
        gamma: Option<f64>,
    ) -> Result<CellShape, RenderError> {
        let vertices = outline(cell).map_err(|reason| RenderError::Outline {
            cell: index,
            reason,
        })?;
        Ok(CellShape {
            index,
            vertices,
            status,
            gamma,
        })
    }

    fn colour(&self) -> &'static str {
        cell_colour(self.index)
    }

    /// Dashed when known not to be certified.
    fn dashed(&self) -> bool {
        matches!(
            self.status,
            Some(CellStatus::Infeasible | CellStatus::NumericalFailure)
        )
    }

    fn label(&self) -> String {
        let name = format!("cell {}", self.index);
        match (self.status, self.gamma) {
            (Some(CellStatus::Certified), Some(g)) => {
                format!("{name}: γ = {} s⁻¹", format_number(g, 3))
            }
            (Some(CellStatus::Certified), None) => format!("{name}: certified"),
            (Some(CellStatus::Infeasible), _) => format!("{name}: infeasible"),
            (Some(CellStatus::NumericalFailure), _) => format!("{name}: numerical failure"),
            (None, _) => name,
        }
    }
}

/// Every cell of a scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct CellsLayer {
    cells: Vec<CellShape>,
    legend_limit: usize,
}

impl CellsLayer {
    /// The cells of a 2-D scenario with the status of each from `solution` (already checked to
    /// belong to the scenario).
    pub fn new(
        scenario: &Scenario,
        solution: Option<&ScenarioSolution>,
    ) -> Result<Self, RenderError> {
        let cells = scenario
            .cells()
            .iter()
            .enumerate()
            .map(|(index, cell)| {
                let result = solution.and_then(|s| s.cells.get(index));
                CellShape::of(
                    index,
                    cell,
                    result.map(|r| r.status),
                    result.and_then(|r| r.gamma),
                )
            })
            .collect::<Result<Vec<_>, RenderError>>()?;
        Ok(CellsLayer::from_shapes(cells))
    }

    /// Cells already outlined (e.g. the convex cells of a decomposition).
    pub fn from_shapes(cells: Vec<CellShape>) -> Self {
        CellsLayer {
            cells,
            legend_limit: MAX_LEGEND_CELLS,
        }
    }

    /// The cells of a decomposition, numbered in order, without a status.
    pub fn from_polygons(polygons: &[ConvexPolygon]) -> Self {
        CellsLayer::from_shapes(
            polygons
                .iter()
                .enumerate()
                .map(|(index, p)| CellShape {
                    index,
                    vertices: p.vertices().iter().map(|v| [v.x, v.y]).collect(),
                    status: None,
                    gamma: None,
                })
                .collect(),
        )
    }

    /// Lists at most `limit` cells in the legend (at most [`MAX_LEGEND_CELLS`]), then how many
    /// more there are.
    pub fn legend_limit(mut self, limit: usize) -> Self {
        self.legend_limit = limit.min(MAX_LEGEND_CELLS);
        self
    }

    pub fn cells(&self) -> &[CellShape] {
        &self.cells
    }
}

/// The polygon of a 2-D cell: as given, else the vertices of its half-spaces ordered by angle
/// around their centroid (counter-clockwise, as the region is convex).
pub fn outline(cell: &Cell) -> Result<Vec<[f64; 2]>, String> {
    if let Some(polygon) = cell.polygon() {
        return Ok(polygon.iter().map(|v| [v.x, v.y]).collect());
    }
    if cell.region().dim() != 2 {
        return Err(format!("the cell is {}-dimensional", cell.region().dim()));
    }
    let vertices: Vec<[f64; 2]> = cell
        .region()
        .vertices(VERTEX_BUDGET)
        .map_err(|e| describe(&e))?
        .iter()
        .map(|v| [v[0], v[1]])
        .collect();
    if vertices.len() < 3 {
        return Err(format!("only {} vertices were found", vertices.len()));
    }
    Ok(by_angle(vertices))
}

fn describe(e: &PolytopeError) -> String {
    match e {
        PolytopeError::TooComplex { subsets, budget } => {
            format!("vertex enumeration needs {subsets} wall pairs, more than {budget}")
        }
        PolytopeError::Unbounded => "the cell is unbounded".to_string(),
        PolytopeError::Empty { .. } => "the cell is empty".to_string(),
        PolytopeError::ZeroNormal { wall } => format!("wall {wall} has a zero normal"),
        PolytopeError::Solver(why) => format!("vertex enumeration failed: {why}"),
    }
}

/// Points sorted counter-clockwise by their angle around the centroid.
fn by_angle(mut pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    let n = pts.len() as f64;
    let cx = pts.iter().map(|p| p[0]).sum::<f64>() / n;
    let cy = pts.iter().map(|p| p[1]).sum::<f64>() / n;
    let angle = |p: &[f64; 2]| (p[1] - cy).atan2(p[0] - cx);
    pts.sort_by(|a, b| angle(a).total_cmp(&angle(b)));
    pts
}

impl Layer for CellsLayer {
    fn bounds(&self) -> Bounds {
        Bounds::of(self.cells.iter().flat_map(|c| c.vertices.iter().copied()))
    }

    fn draw(&self, frame: &Frame, svg: &mut Svg) {
        svg.open(Element::new("g").attr("id", "cells"));
        for cell in &self.cells {
            let pts: Vec<(f64, f64)> = cell.vertices.iter().map(|&p| frame.point(p)).collect();
            let mut el = Element::new("polygon")
                .attr("class", "cell")
                .attr("id", format!("cell-{}", cell.index))
                .attr("points", points(&pts))
                .attr("fill", cell.colour())
                .attr("fill-opacity", "0.1")
                .attr("stroke", cell.colour())
                .attr("stroke-width", "2")
                .attr("stroke-linejoin", "round");
            if cell.dashed() {
                el = el.attr("stroke-dasharray", DASHES);
            }
            svg.open(el);
            svg.text(Element::new("title"), &cell.label());
            svg.close();
        }
        svg.close();
    }

    fn legend(&self) -> Option<LegendSection> {
        let mut items: Vec<LegendItem> = self
            .cells
            .iter()
            .take(self.legend_limit)
            .map(|c| {
                LegendItem::new(
                    Swatch::Region {
                        colour: c.colour().to_string(),
                        dashed: c.dashed(),
                    },
                    c.label(),
                )
            })
            .collect();
        if self.cells.len() > self.legend_limit {
            items.push(LegendItem::new(
                Swatch::Blank,
                format!("… and {} more cells", self.cells.len() - self.legend_limit),
            ));
        }
        if self.cells.iter().any(CellShape::dashed) {
            items.push(LegendItem::new(Swatch::Blank, "dashed: not certified"));
        }
        Some(LegendSection {
            title: "Cells".to_string(),
            items,
        })
    }

    fn depth(&self) -> i32 {
        depth::REGIONS
    }
}
