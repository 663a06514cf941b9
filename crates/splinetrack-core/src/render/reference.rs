//! The reference: each Bézier segment sampled densely, its control polygon and control points in its
//! cell's colour, the switching points and the end point.

use super::frame::{Bounds, Frame};
use super::layer::{
    depth, diamond, dot, polyline, square, Layer, LegendItem, LegendSection, Swatch,
};
use super::palette::{cell_colour, INK, NEUTRAL};
use super::svg::{format_number, Element, Svg};
use crate::scenario::Scenario;
use crate::spline::Bezier;

/// Curve samples per unit of degree (at least [`MIN_SAMPLES`] per segment).
const SAMPLES_PER_DEGREE: usize = 24;
const MIN_SAMPLES: usize = 32;
/// Curve samples closer than this (px) to the previous one are merged (tiny segments of large
/// scenarios stay small in the file).
const MIN_STEP_PX: f64 = 0.5;

/// One segment as drawn: the sampled curve (first and last samples are the end control points
/// exactly) and the control points, in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentShape {
    pub curve: Vec<[f64; 2]>,
    pub control_points: Vec<[f64; 2]>,
}

impl SegmentShape {
    /// The number `N` of sample intervals of a segment.
    pub fn sample_count(seg: &Bezier) -> usize {
        (SAMPLES_PER_DEGREE * seg.degree()).max(MIN_SAMPLES)
    }

    /// Samples `p(τ)` at `τ = kT/N`, `k = 0..=N`.
    pub fn of(seg: &Bezier) -> Self {
        let n = SegmentShape::sample_count(seg);
        let t = seg.duration();
        let curve = (0..=n)
            .map(|k| {
                let p = seg.eval(t * k as f64 / n as f64);
                [p[0], p[1]]
            })
            .collect();
        let control_points = seg.points().column_iter().map(|c| [c[0], c[1]]).collect();
        SegmentShape {
            curve,
            control_points,
        }
    }
}

/// The whole reference of a scenario: segment `e` belongs to cell `e`.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceLayer {
    segments: Vec<SegmentShape>,
    total_duration: f64,
}

impl ReferenceLayer {
    /// The segments of a 2-D scenario.
    pub fn new(scenario: &Scenario) -> Self {
        let segs = scenario.segments();
        ReferenceLayer {
            segments: segs.iter().map(SegmentShape::of).collect(),
            total_duration: segs.iter().map(Bezier::duration).sum(),
        }
    }

    fn draw_control_polygons(&self, frame: &Frame, svg: &mut Svg) {
        svg.open(Element::new("g").attr("id", "control-polygons"));
        for (e, seg) in self.segments.iter().enumerate() {
            let pts: Vec<(f64, f64)> = seg.control_points.iter().map(|&p| frame.point(p)).collect();
            polyline(
                svg,
                Element::new("polyline")
                    .attr("class", "control-polygon")
                    .attr("stroke", cell_colour(e))
                    .attr("stroke-width", "0.8")
                    .attr("stroke-dasharray", "2 2"),
                &pts,
            );
        }
        svg.close();
    }

    fn draw_curves(&self, frame: &Frame, svg: &mut Svg) {
        svg.open(Element::new("g").attr("id", "reference"));
        for (e, seg) in self.segments.iter().enumerate() {
            polyline(
                svg,
                Element::new("polyline")
                    .attr("class", "reference")
                    .attr("id", format!("reference-{e}"))
                    .attr("stroke", INK)
                    .attr("stroke-width", "2"),
                &frame.polyline(&seg.curve, MIN_STEP_PX),
            );
        }
        svg.close();
    }

    /// Interior control points (and the very first) as dots in the cell's colour; switching points
    /// (shared by two cells) as squares; the end point as a diamond.
    fn draw_points(&self, frame: &Frame, svg: &mut Svg) {
        svg.open(Element::new("g").attr("id", "control-points"));
        let last = self.segments.len().saturating_sub(1);
        for (e, seg) in self.segments.iter().enumerate() {
            let n = seg.control_points.len().saturating_sub(1);
            let first = if e == 0 { 0 } else { 1 };
            for &p in seg.control_points.iter().take(n).skip(first) {
                let (x, y) = frame.point(p);
                dot(svg, "control-point", x, y, cell_colour(e));
            }
        }
        for (e, seg) in self.segments.iter().enumerate() {
            if let Some(&p) = seg.control_points.last() {
                let (x, y) = frame.point(p);
                if e < last {
                    square(svg, "switching-point", x, y, INK);
                } else {
                    diamond(svg, "end-point", x, y, INK);
                }
            }
        }
        svg.close();
    }
}

impl Layer for ReferenceLayer {
    fn bounds(&self) -> Bounds {
        Bounds::of(
            self.segments
                .iter()
                .flat_map(|s| s.curve.iter().chain(&s.control_points).copied()),
        )
    }

    fn draw(&self, frame: &Frame, svg: &mut Svg) {
        self.draw_control_polygons(frame, svg);
        self.draw_curves(frame, svg);
        self.draw_points(frame, svg);
    }

    fn legend(&self) -> Option<LegendSection> {
        let mut items = vec![
            LegendItem::new(
                Swatch::Line {
                    colour: INK.to_string(),
                    width: 2.0,
                    dashed: false,
                },
                format!(
                    "reference p(τ), {} s",
                    format_number(self.total_duration, 2)
                ),
            ),
            LegendItem::new(
                Swatch::Dot {
                    colour: NEUTRAL.to_string(),
                },
                "control points (cell colour)",
            ),
        ];
        if self.segments.len() > 1 {
            items.push(LegendItem::new(
                Swatch::Square {
                    colour: INK.to_string(),
                },
                "switching points",
            ));
        }
        items.push(LegendItem::new(
            Swatch::Diamond {
                colour: INK.to_string(),
            },
            "end point",
        ));
        Some(LegendSection {
            title: "Reference".to_string(),
            items,
        })
    }

    fn depth(&self) -> i32 {
        depth::REFERENCE
    }
}
