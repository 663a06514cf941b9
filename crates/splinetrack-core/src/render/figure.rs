//! A figure: a title, layers drawn in an equal-aspect plot area with a grid, axes in metres, and a
//! legend to the right that collects every layer's section.

use super::frame::{nice_step, step_decimals, ticks, Bounds, Frame};
use super::layer::{diamond, dot, ring, square, Layer, LegendItem, LegendSection, Swatch, DASHES};
use super::palette::{AXIS, GRID};
use super::svg::{format_number, Element, Svg};

/// The plot area is at most this large (px); the world box fills it in one direction.
const MAX_PLOT_WIDTH: f64 = 760.0;
const MAX_PLOT_HEIGHT: f64 = 560.0;
/// Margins around the plot area (px): room for the title, the tick labels and the axis titles.
const MARGIN_LEFT: f64 = 64.0;
const MARGIN_TOP: f64 = 52.0;
const MARGIN_BOTTOM: f64 = 52.0;
const MARGIN_RIGHT: f64 = 16.0;
/// The world box is padded by this fraction of its larger extent.
const WORLD_PADDING: f64 = 0.04;
/// Grid lines are at least this far apart (px).
const MIN_TICK_SPACING: f64 = 60.0;
const TICK_LENGTH: f64 = 5.0;
const FONT_SIZE: f64 = 12.0;
/// Legend geometry (px).
const LEGEND_GAP: f64 = 28.0;
const LEGEND_ROW: f64 = 18.0;
const LEGEND_SECTION_GAP: f64 = 8.0;
const LEGEND_SWATCH: f64 = 24.0;
const LEGEND_MIN_WIDTH: f64 = 150.0;
/// A generous estimate of the width of one character at [`FONT_SIZE`], to size the legend.
const CHAR_WIDTH: f64 = 6.8;

/// Layers with a title, rendered as one SVG document.
pub struct Figure<'a> {
    title: String,
    subtitle: String,
    layers: Vec<Box<dyn Layer + 'a>>,
}

impl<'a> Figure<'a> {
    pub fn new(title: impl Into<String>, subtitle: impl Into<String>) -> Self {
        Figure {
            title: title.into(),
            subtitle: subtitle.into(),
            layers: Vec::new(),
        }
    }

    /// Adds a layer; the legend lists the layers in the order they are added.
    pub fn push(&mut self, layer: impl Layer + 'a) {
        self.layers.push(Box::new(layer));
    }

    /// The SVG document: same figure, same bytes.
    pub fn render(&self) -> String {
        let world = self
            .layers
            .iter()
            .fold(Bounds::empty(), |b, l| b.union(l.bounds()))
            .padded(WORLD_PADDING);
        let frame = Frame::fit(
            world,
            MAX_PLOT_WIDTH,
            MAX_PLOT_HEIGHT,
            MARGIN_LEFT,
            MARGIN_TOP,
        );
        let sections: Vec<LegendSection> = self.layers.iter().filter_map(|l| l.legend()).collect();
        let legend = LegendBox::new(&sections, &frame);
        let width = legend.left + legend.width + MARGIN_RIGHT;
        let height = MARGIN_TOP + frame.height().max(legend.height) + MARGIN_BOTTOM;

        let mut svg = Svg::new();
        svg.open(
            Element::new("svg")
                .attr("xmlns", "http://www.w3.org/2000/svg")
                .attr("version", "1.1")
                .num("width", width.ceil())
                .num("height", height.ceil())
                .attr("viewBox", format!("0 0 {} {}", width.ceil(), height.ceil()))
                .attr("font-family", "sans-serif")
                .num("font-size", FONT_SIZE),
        );
        svg.text(Element::new("title"), &self.title);
        svg.text(Element::new("desc"), &self.subtitle);
        svg.empty(
            Element::new("rect")
                .attr("width", "100%")
                .attr("height", "100%")
                .attr("fill", "#ffffff"),
        );
        self.draw_titles(&mut svg);
        draw_grid(&frame, &mut svg);
        self.draw_layers(&frame, &mut svg);
        draw_axes(&frame, &mut svg);
        legend.draw(&sections, &mut svg);
        svg.finish()
    }

    fn draw_titles(&self, svg: &mut Svg) {
        svg.text(
            Element::new("text")
                .attr("class", "figure-title")
                .num("x", MARGIN_LEFT)
                .num("y", 20.0)
                .num("font-size", 15.0)
                .attr("font-weight", "bold")
                .attr("fill", AXIS),
            &self.title,
        );
        svg.text(
            Element::new("text")
                .attr("class", "figure-subtitle")
                .num("x", MARGIN_LEFT)
                .num("y", 38.0)
                .attr("fill", AXIS),
            &self.subtitle,
        );
    }

    /// The layers by depth (stable: equal depths keep their order), clipped to the plot area.
    fn draw_layers(&self, frame: &Frame, svg: &mut Svg) {
        svg.open(Element::new("defs"));
        svg.open(Element::new("clipPath").attr("id", "plot-area"));
        svg.empty(plot_rect(frame));
        svg.close();
        svg.close();
        let mut order: Vec<&dyn Layer> = self.layers.iter().map(|l| l.as_ref()).collect();
        order.sort_by_key(|l| l.depth());
        svg.open(
            Element::new("g")
                .attr("id", "plot")
                .attr("clip-path", "url(#plot-area)"),
        );
        for layer in order {
            layer.draw(frame, svg);
        }
        svg.close();
    }
}

fn plot_rect(frame: &Frame) -> Element {
    Element::new("rect")
        .num("x", frame.left())
        .num("y", frame.top())
        .num("width", frame.width())
        .num("height", frame.height())
}

/// The tick step (m), the same on both axes: round, and at least [`MIN_TICK_SPACING`] px apart.
fn tick_step(frame: &Frame) -> f64 {
    nice_step(MIN_TICK_SPACING / frame.scale())
}

fn x_ticks(frame: &Frame) -> Vec<f64> {
    let w = frame.world();
    ticks(w.min()[0], w.max()[0], tick_step(frame))
}

fn y_ticks(frame: &Frame) -> Vec<f64> {
    let w = frame.world();
    ticks(w.min()[1], w.max()[1], tick_step(frame))
}

fn draw_grid(frame: &Frame, svg: &mut Svg) {
    svg.open(
        Element::new("g")
            .attr("id", "grid")
            .attr("stroke", GRID)
            .attr("stroke-width", "1"),
    );
    let (top, bottom) = (frame.top(), frame.top() + frame.height());
    let (left, right) = (frame.left(), frame.left() + frame.width());
    for x in x_ticks(frame) {
        svg.empty(line(frame.x(x), top, frame.x(x), bottom));
    }
    for y in y_ticks(frame) {
        svg.empty(line(left, frame.y(y), right, frame.y(y)));
    }
    svg.close();
}

/// The frame of the plot area, ticks outside it, numeric labels (m) and the axis titles.
fn draw_axes(frame: &Frame, svg: &mut Svg) {
    let decimals = step_decimals(tick_step(frame));
    let bottom = frame.top() + frame.height();
    let left = frame.left();
    svg.open(Element::new("g").attr("id", "axes").attr("fill", AXIS));
    svg.empty(
        plot_rect(frame)
            .attr("fill", "none")
            .attr("stroke", AXIS)
            .attr("stroke-width", "1"),
    );
    for x in x_ticks(frame) {
        let px = frame.x(x);
        svg.empty(
            line(px, bottom, px, bottom + TICK_LENGTH)
                .attr("class", "tick-x")
                .attr("stroke", AXIS),
        );
        svg.text(
            Element::new("text")
                .attr("class", "tick-label-x")
                .num("x", px)
                .num("y", bottom + TICK_LENGTH + FONT_SIZE + 2.0)
                .attr("text-anchor", "middle"),
            &format_number(x, decimals),
        );
    }
    for y in y_ticks(frame) {
        let py = frame.y(y);
        svg.empty(
            line(left, py, left - TICK_LENGTH, py)
                .attr("class", "tick-y")
                .attr("stroke", AXIS),
        );
        svg.text(
            Element::new("text")
                .attr("class", "tick-label-y")
                .num("x", left - TICK_LENGTH - 3.0)
                .num("y", py + 0.35 * FONT_SIZE)
                .attr("text-anchor", "end"),
            &format_number(y, decimals),
        );
    }
    svg.text(
        Element::new("text")
            .attr("class", "axis-title")
            .num("x", left + 0.5 * frame.width())
            .num("y", bottom + TICK_LENGTH + 2.0 * FONT_SIZE + 14.0)
            .attr("text-anchor", "middle"),
        "x (m)",
    );
    let (yx, yy) = (16.0, frame.top() + 0.5 * frame.height());
    svg.text(
        Element::new("text")
            .attr("class", "axis-title")
            .num("x", yx)
            .num("y", yy)
            .attr("text-anchor", "middle")
            .attr(
                "transform",
                format!(
                    "rotate(-90 {} {})",
                    format_number(yx, 3),
                    format_number(yy, 3)
                ),
            ),
        "y (m)",
    );
    svg.close();
}

fn line(x1: f64, y1: f64, x2: f64, y2: f64) -> Element {
    Element::new("line")
        .num("x1", x1)
        .num("y1", y1)
        .num("x2", x2)
        .num("y2", y2)
}

/// Where the legend goes and how large it is.
struct LegendBox {
    left: f64,
    top: f64,
    width: f64,
    height: f64,
}

impl LegendBox {
    fn new(sections: &[LegendSection], frame: &Frame) -> Self {
        let longest = sections
            .iter()
            .flat_map(|s| {
                std::iter::once(s.title.chars().count() as f64)
                    .chain(s.items.iter().map(|i| i.label.chars().count() as f64 + 5.0))
            })
            .fold(0.0, f64::max);
        let rows: usize = sections.iter().map(|s| 1 + s.items.len()).sum();
        LegendBox {
            left: frame.left() + frame.width() + LEGEND_GAP,
            top: frame.top(),
            width: (longest * CHAR_WIDTH).max(LEGEND_MIN_WIDTH),
            height: rows as f64 * LEGEND_ROW
                + sections.len().saturating_sub(1) as f64 * LEGEND_SECTION_GAP,
        }
    }

    fn draw(&self, sections: &[LegendSection], svg: &mut Svg) {
        svg.open(Element::new("g").attr("id", "legend").attr("fill", AXIS));
        let mut y = self.top;
        for section in sections {
            svg.text(
                Element::new("text")
                    .attr("class", "legend-title")
                    .num("x", self.left)
                    .num("y", y + FONT_SIZE)
                    .attr("font-weight", "bold"),
                &section.title,
            );
            y += LEGEND_ROW;
            for item in &section.items {
                self.draw_item(item, y + 0.5 * LEGEND_ROW - 2.0, svg);
                y += LEGEND_ROW;
            }
            y += LEGEND_SECTION_GAP;
        }
        svg.close();
    }

    /// One row; `mid` is the vertical middle of the swatch (px).
    fn draw_item(&self, item: &LegendItem, mid: f64, svg: &mut Svg) {
        let (x0, cx) = (self.left, self.left + 0.5 * LEGEND_SWATCH);
        match &item.swatch {
            Swatch::Region { colour, dashed } => {
                let mut el = Element::new("rect")
                    .num("x", x0 + 2.0)
                    .num("y", mid - 6.0)
                    .num("width", LEGEND_SWATCH - 4.0)
                    .num("height", 12.0)
                    .attr("fill", colour)
                    .attr("fill-opacity", "0.1")
                    .attr("stroke", colour)
                    .attr("stroke-width", "2");
                if *dashed {
                    el = el.attr("stroke-dasharray", "4 2");
                }
                svg.empty(el);
            }
            Swatch::Band { colour, opacity } => svg.empty(
                Element::new("rect")
                    .num("x", x0)
                    .num("y", mid - 6.0)
                    .num("width", LEGEND_SWATCH)
                    .num("height", 12.0)
                    .num("rx", 6.0)
                    .attr("fill", colour)
                    .num("fill-opacity", *opacity),
            ),
            Swatch::Filled { colour } => svg.empty(
                Element::new("rect")
                    .num("x", x0 + 2.0)
                    .num("y", mid - 6.0)
                    .num("width", LEGEND_SWATCH - 4.0)
                    .num("height", 12.0)
                    .attr("fill", colour)
                    .attr("stroke", AXIS)
                    .attr("stroke-width", "1"),
            ),
            Swatch::Line {
                colour,
                width,
                dashed,
            } => {
                let mut el = line(x0, mid, x0 + LEGEND_SWATCH, mid)
                    .attr("stroke", colour)
                    .num("stroke-width", *width);
                if *dashed {
                    el = el.attr("stroke-dasharray", DASHES);
                }
                svg.empty(el);
            }
            Swatch::Dot { colour } => dot(svg, "legend-swatch", cx, mid, colour),
            Swatch::Square { colour } => square(svg, "legend-swatch", cx, mid, colour),
            Swatch::Ring { colour } => ring(svg, "legend-swatch", cx, mid, colour),
            Swatch::Diamond { colour } => diamond(svg, "legend-swatch", cx, mid, colour),
            Swatch::Blank => {}
        }
        svg.text(
            Element::new("text")
                .attr("class", "legend-label")
                .num("x", x0 + LEGEND_SWATCH + 8.0)
                .num("y", mid + 0.35 * FONT_SIZE),
            &item.label,
        );
    }
}
