//! The ends of a planned route: the start as a large ring, the goal as a large diamond, each
//! labelled.

use super::frame::{Bounds, Frame};
use super::layer::{depth, Layer, LegendItem, LegendSection, Swatch};
use super::palette::{GOAL, START};
use super::svg::{points, Element, Svg};

/// Radius (px) of the start and goal markers.
const END_RADIUS: f64 = 7.0;

/// The start and goal of a route (m).
#[derive(Debug, Clone, PartialEq)]
pub struct EndsLayer {
    pub start: [f64; 2],
    pub goal: [f64; 2],
}

impl EndsLayer {
    pub fn new(start: [f64; 2], goal: [f64; 2]) -> Self {
        EndsLayer { start, goal }
    }
}

fn label(svg: &mut Svg, class: &str, x: f64, y: f64, text: &str) {
    svg.text(
        Element::new("text")
            .attr("class", class)
            .num("x", x + END_RADIUS + 3.0)
            .num("y", y - END_RADIUS)
            .attr("font-weight", "bold")
            .attr("fill", "#1a1a1a")
            .attr("stroke", "#ffffff")
            .attr("stroke-width", "3")
            .attr("paint-order", "stroke"),
        text,
    );
}

impl Layer for EndsLayer {
    fn bounds(&self) -> Bounds {
        Bounds::of([self.start, self.goal])
    }

    fn draw(&self, frame: &Frame, svg: &mut Svg) {
        svg.open(Element::new("g").attr("id", "route-ends"));
        let (sx, sy) = frame.point(self.start);
        svg.empty(
            Element::new("circle")
                .attr("class", "route-start")
                .num("cx", sx)
                .num("cy", sy)
                .num("r", END_RADIUS)
                .attr("fill", "#ffffff")
                .attr("stroke", START)
                .attr("stroke-width", "3"),
        );
        label(svg, "route-start-label", sx, sy, "start");
        let (gx, gy) = frame.point(self.goal);
        let r = END_RADIUS + 2.0;
        let pts = [(gx, gy - r), (gx + r, gy), (gx, gy + r), (gx - r, gy)];
        svg.empty(
            Element::new("polygon")
                .attr("class", "route-goal")
                .attr("points", points(&pts))
                .attr("fill", GOAL)
                .attr("stroke", "#ffffff")
                .attr("stroke-width", "1.5"),
        );
        label(svg, "route-goal-label", gx, gy, "goal");
        svg.close();
    }

    fn legend(&self) -> Option<LegendSection> {
        Some(LegendSection {
            title: "Route".to_string(),
            items: vec![
                LegendItem::new(
                    Swatch::Ring {
                        colour: START.to_string(),
                    },
                    "start",
                ),
                LegendItem::new(
                    Swatch::Diamond {
                        colour: GOAL.to_string(),
                    },
                    "goal",
                ),
            ],
        })
    }

    /// Above the reference curve.
    fn depth(&self) -> i32 {
        depth::ENDS
    }
}
