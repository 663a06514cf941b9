//! What a figure is made of: layers that know their extent, draw themselves through a [`Frame`] and
//! describe themselves in the legend. New pictures (a map's boundary and holes, a planned route) are
//! new layers; the figure's layout, axes and legend do not change.

use super::frame::{Bounds, Frame};
use super::svg::{Element, Svg};

/// Drawing order of the layers of this crate (lower first, underneath).
pub mod depth {
    /// Filled regions: maps, cells.
    pub const REGIONS: i32 = 0;
    /// A map's boundary and obstacles, over the cells' light fills.
    pub const MAP: i32 = 5;
    /// The band of a tube certificate: over the cells' fills, under the paths and the reference.
    pub const TUBE: i32 = 7;
    /// Simulated paths.
    pub const PATHS: i32 = 10;
    /// Reference curves and routes.
    pub const REFERENCE: i32 = 20;
    /// Start and goal markers of a route.
    pub const ENDS: i32 = 30;
}

/// One thing drawn in the plot area, in world coordinates (m).
pub trait Layer {
    /// The world box this layer needs visible (empty if it draws nothing).
    fn bounds(&self) -> Bounds;

    /// Draws the layer; `frame` maps metres into the plot area.
    fn draw(&self, frame: &Frame, svg: &mut Svg);

    /// The layer's part of the legend.
    fn legend(&self) -> Option<LegendSection> {
        None
    }

    /// Drawing order: lower first. Layers of equal depth are drawn in the order they were added;
    /// the legend always follows that order.
    fn depth(&self) -> i32 {
        depth::REGIONS
    }
}

/// A titled group of legend rows.
#[derive(Debug, Clone, PartialEq)]
pub struct LegendSection {
    pub title: String,
    pub items: Vec<LegendItem>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct LegendItem {
    pub swatch: Swatch,
    pub label: String,
}

impl LegendItem {
    pub fn new(swatch: Swatch, label: impl Into<String>) -> Self {
        LegendItem {
            swatch,
            label: label.into(),
        }
    }
}

/// The small picture in front of a legend label; drawn with the same functions as the plot.
#[derive(Debug, Clone, PartialEq)]
pub enum Swatch {
    /// An outlined, lightly filled region.
    Region { colour: String, dashed: bool },
    Line {
        colour: String,
        width: f64,
        dashed: bool,
    },
    /// A translucent band without outline (a tube certificate's tube).
    Band { colour: String, opacity: f64 },
    /// A solidly filled region (obstacles).
    Filled { colour: String },
    /// A filled dot (control points).
    Dot { colour: String },
    /// A hollow square (switching points).
    Square { colour: String },
    /// A hollow circle (start points).
    Ring { colour: String },
    /// A filled diamond (end points).
    Diamond { colour: String },
    /// No picture (e.g. "… and 12 more").
    Blank,
}

/// Dash pattern of uncertified cells and dashed lines.
pub const DASHES: &str = "7 4";

/// Radius (px) of point markers.
pub const MARKER_RADIUS: f64 = 3.5;

/// A filled dot at `(x, y)` px.
pub fn dot(svg: &mut Svg, class: &str, x: f64, y: f64, colour: &str) {
    svg.empty(
        Element::new("circle")
            .attr("class", class)
            .num("cx", x)
            .num("cy", y)
            .num("r", MARKER_RADIUS)
            .attr("fill", colour)
            .attr("stroke", "#ffffff")
            .attr("stroke-width", "0.8"),
    );
}

/// A hollow circle at `(x, y)` px.
pub fn ring(svg: &mut Svg, class: &str, x: f64, y: f64, colour: &str) {
    svg.empty(
        Element::new("circle")
            .attr("class", class)
            .num("cx", x)
            .num("cy", y)
            .num("r", MARKER_RADIUS)
            .attr("fill", "#ffffff")
            .attr("stroke", colour)
            .attr("stroke-width", "1.5"),
    );
}

/// A hollow square centred at `(x, y)` px.
pub fn square(svg: &mut Svg, class: &str, x: f64, y: f64, colour: &str) {
    let r = MARKER_RADIUS + 0.5;
    svg.empty(
        Element::new("rect")
            .attr("class", class)
            .num("x", x - r)
            .num("y", y - r)
            .num("width", 2.0 * r)
            .num("height", 2.0 * r)
            .attr("fill", "#ffffff")
            .attr("stroke", colour)
            .attr("stroke-width", "1.5"),
    );
}

/// A filled diamond centred at `(x, y)` px.
pub fn diamond(svg: &mut Svg, class: &str, x: f64, y: f64, colour: &str) {
    let r = MARKER_RADIUS + 2.0;
    let pts = [(x, y - r), (x + r, y), (x, y + r), (x - r, y)];
    svg.empty(
        Element::new("polygon")
            .attr("class", class)
            .attr("points", super::svg::points(&pts))
            .attr("fill", colour)
            .attr("stroke", "#ffffff")
            .attr("stroke-width", "0.8"),
    );
}

/// A polyline through `pts` (px); nothing when fewer than two points.
pub fn polyline(svg: &mut Svg, el: Element, pts: &[(f64, f64)]) {
    if pts.len() >= 2 {
        svg.empty(
            el.attr("points", super::svg::points(pts))
                .attr("fill", "none")
                .attr("stroke-linejoin", "round")
                .attr("stroke-linecap", "round"),
        );
    }
}
