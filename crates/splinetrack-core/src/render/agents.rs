//! Simulated agents: each path (rows `[t, x, y]`, or `[t, x, y, θ]` for unicycles) coloured by the
//! agent's start cell, its start as a ring; paths that collided are drawn dashed in red.

use super::frame::{Bounds, Frame};
use super::layer::{depth, polyline, ring, Layer, LegendItem, LegendSection, Swatch, DASHES};
use super::palette::{cell_colour, ALERT, NEUTRAL};
use super::svg::{Element, Svg};
use crate::rollout::{AgentOutcome, RolloutOutcome};

/// Path points closer than this (px) to the previous one are merged.
const MIN_STEP_PX: f64 = 0.75;

/// One agent as drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentShape {
    pub path: Vec<[f64; 2]>,
    pub start: Option<[f64; 2]>,
    pub start_cell: Option<usize>,
    pub collided: bool,
}

impl AgentShape {
    /// The positions of a reported path; rows too short to hold a position are skipped.
    pub fn of(agent: &AgentOutcome) -> Self {
        let path: Vec<[f64; 2]> = agent
            .path
            .iter()
            .filter(|row| row.len() >= 3)
            .map(|row| [row[1], row[2]])
            .collect();
        let start = match agent.start.as_slice() {
            [x, y, ..] => Some([*x, *y]),
            _ => path.first().copied(),
        };
        AgentShape {
            path,
            start,
            start_cell: agent.start_cell,
            collided: agent.collided,
        }
    }

    fn colour(&self, cells: usize) -> &'static str {
        match self.start_cell {
            Some(c) if c < cells => cell_colour(c),
            _ => NEUTRAL,
        }
    }
}

/// The agents of a rollout over a scenario of `cells` cells.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentsLayer {
    agents: Vec<AgentShape>,
    cells: usize,
}

impl AgentsLayer {
    pub fn new(report: &RolloutOutcome, cells: usize) -> Self {
        AgentsLayer {
            agents: report.agents.iter().map(AgentShape::of).collect(),
            cells,
        }
    }
}

impl Layer for AgentsLayer {
    fn bounds(&self) -> Bounds {
        Bounds::of(
            self.agents
                .iter()
                .flat_map(|a| a.path.iter().copied().chain(a.start)),
        )
    }

    fn draw(&self, frame: &Frame, svg: &mut Svg) {
        svg.open(Element::new("g").attr("id", "agents"));
        for (i, agent) in self.agents.iter().enumerate() {
            let mut el = Element::new("polyline")
                .attr("class", "agent")
                .attr("id", format!("agent-{i}"));
            el = if agent.collided {
                el.attr("stroke", ALERT)
                    .attr("stroke-width", "1.5")
                    .attr("stroke-dasharray", DASHES)
            } else {
                el.attr("stroke", agent.colour(self.cells))
                    .attr("stroke-width", "1.2")
                    .attr("stroke-opacity", "0.85")
            };
            polyline(svg, el, &frame.polyline(&agent.path, MIN_STEP_PX));
        }
        for agent in &self.agents {
            if let Some(p) = agent.start {
                let (x, y) = frame.point(p);
                ring(svg, "agent-start", x, y, agent.colour(self.cells));
            }
        }
        svg.close();
    }

    fn legend(&self) -> Option<LegendSection> {
        let collided = self.agents.iter().filter(|a| a.collided).count();
        let mut items = vec![
            LegendItem::new(
                Swatch::Line {
                    colour: NEUTRAL.to_string(),
                    width: 1.2,
                    dashed: false,
                },
                format!("{} paths (start cell colour)", self.agents.len()),
            ),
            LegendItem::new(
                Swatch::Ring {
                    colour: NEUTRAL.to_string(),
                },
                "starts",
            ),
        ];
        if collided > 0 {
            items.push(LegendItem::new(
                Swatch::Line {
                    colour: ALERT.to_string(),
                    width: 1.5,
                    dashed: true,
                },
                format!("{collided} collided"),
            ));
        }
        Some(LegendSection {
            title: "Agents".to_string(),
            items,
        })
    }

    fn depth(&self) -> i32 {
        depth::PATHS
    }
}
