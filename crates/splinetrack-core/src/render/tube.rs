//! The tube of a tube certificate (method §7): every point within ρ of the reference, where an
//! agent that starts within ρ of its reference stays. Drawn as one light, translucent, neutral band
//! over the cells and under the agents' paths and the reference, so that a path leaving it shows.
//!
//! # How the band is drawn
//!
//! Each segment is sampled in picture coordinates: the reference's uniform samples, with intervals
//! halved while the curve midway is farther than [`FLATNESS_PX`] from the chord, then the samples
//! that lie within [`FLATNESS_PX`] of a chord between others dropped (Douglas–Peucker). The band of the
//! resulting polyline is the union of the discs of radius ρ around its points, and its outline is
//! written as one closed polygon per segment: the polyline offset by ρ on one side, going forward;
//! a half-disc cap around the end; the offset on the other side, going back; a half-disc cap around
//! the start. Where the polyline turns, both offsets turn about the vertex with it (an arc of
//! radius ρ, or one point on the bisector when the turn is small).
//!
//! Where the curve bends more tightly than ρ, crosses itself or meets the next segment at a
//! switching point, that outline crosses itself, and it is still exact under the nonzero fill rule:
//! the winding number of a point about one outline counts the pieces of the curve that come within
//! ρ of it (over each interval of the curve's parameter where the point is within ρ, the offset
//! points where its distance is least count +1, where it is greatest −1, and a cap +1 at an end of
//! the curve), so it is at least one exactly on the band. All outlines have the same orientation
//! and are subpaths of one `path`, which therefore fills the union of the segments' bands, once:
//! overlaps do not show darker. It has no stroke, since the self-crossing parts of the outline
//! would show.
//!
//! Arcs and caps are polygons whose sides stay within [`ARC_TOLERANCE_PX`] of their circle, and
//! samples closer than a quarter pixel are merged, so the drawn boundary is within a pixel of the
//! true ρ-offset of the curve (the tests measure it: about a quarter of one); coordinates have at
//! most three decimals, like all others. Alternatives considered: a stroke of width 2ρ with round
//! caps and joins covers the same set, but leaves the geometry to the viewer and gives a test no
//! boundary to measure; a union of one disc per sample needs far more points for the same accuracy.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI, TAU};

use super::frame::{Bounds, Frame};
use super::layer::{depth, Layer, LegendItem, LegendSection, Swatch};
use super::palette::TUBE;
use super::reference::SegmentShape;
use super::svg::{format_number, Element, Num, Svg};
use crate::scenario::Scenario;
use crate::spline::Bezier;

/// The centreline is refined until no chord is farther than this (px) from the curve midway.
pub(super) const FLATNESS_PX: f64 = 0.1;
/// Halvings of one uniform sample interval, at most.
const MAX_REFINEMENT: u32 = 12;
/// Consecutive centreline points closer than this (px) are merged.
const MIN_STEP_PX: f64 = 0.25;
/// The sides of the polygons of arcs and caps are at most this far (px) inside the circle.
pub const ARC_TOLERANCE_PX: f64 = 0.25;
/// Opacity of the band's fill.
const FILL_OPACITY: f64 = 0.22;

/// The band of radius ρ around the reference of a tube-certificate scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct TubeLayer {
    segments: Vec<Bezier>,
    radius: f64,
    bounds: Bounds,
}

impl TubeLayer {
    /// The tube of a 2-D scenario; `None` for a cell certificate, which has no tube.
    pub fn new(scenario: &Scenario) -> Option<Self> {
        let radius = scenario.params().certificate.tube_radius()?;
        Some(TubeLayer::around(scenario.segments(), radius))
    }

    /// The band of `radius` (m) around 2-D segments.
    pub fn around(segments: &[Bezier], radius: f64) -> Self {
        let bounds = Bounds::of(segments.iter().flat_map(|s| {
            SegmentShape::of(s)
                .curve
                .into_iter()
                .flat_map(|[x, y]| [[x - radius, y - radius], [x + radius, y + radius]])
        }));
        TubeLayer {
            segments: segments.to_vec(),
            radius,
            bounds,
        }
    }

    /// "tube ρ = 0.2 m": three decimals, more only when ρ is under a centimetre.
    pub fn label(&self) -> String {
        let rho = self.radius;
        let decimals = if rho >= 0.01 || rho <= 0.0 || !rho.is_finite() {
            3
        } else {
            ((1.0 - rho.log10()).floor() as usize + 1).min(9)
        };
        format!("tube ρ = {} m", format_number(rho, decimals))
    }

    /// The `d` attribute: one closed outline per segment, in picture coordinates.
    pub(super) fn path_data(&self, frame: &Frame) -> String {
        let r = self.radius * frame.scale();
        self.segments
            .iter()
            .map(|seg| {
                let pts = outline(&centreline(seg, frame), r);
                let mut d = String::new();
                for (i, (x, y)) in pts.iter().enumerate() {
                    d.push_str(match i {
                        0 => "M ",
                        1 => " L ",
                        _ => " ",
                    });
                    d.push_str(&format!("{},{}", Num(*x), Num(*y)));
                }
                d.push_str(" Z");
                d
            })
            .collect::<Vec<_>>()
            .join(" ")
    }
}

/// Segment `seg` in picture coordinates, within [`FLATNESS_PX`] of the curve, consecutive points at
/// least [`MIN_STEP_PX`] apart (the end points are kept exactly).
fn centreline(seg: &Bezier, frame: &Frame) -> Vec<(f64, f64)> {
    let at = |tau: f64| {
        let p = seg.eval(tau);
        frame.point([p[0], p[1]])
    };
    let n = SegmentShape::sample_count(seg);
    let t = seg.duration();
    let mut pts = vec![at(0.0)];
    let mut prev = (0.0, pts[0]);
    for k in 1..=n {
        let tau = t * k as f64 / n as f64;
        let next = (tau, at(tau));
        refine(&at, prev, next, MAX_REFINEMENT, &mut pts);
        prev = next;
    }
    let (first, end) = (pts[0], pts[pts.len() - 1]);
    let mut out = vec![first];
    for &p in &pts[1..pts.len() - 1] {
        if distance(out[out.len() - 1], p) >= MIN_STEP_PX {
            out.push(p);
        }
    }
    // the end point replaces close predecessors (but not the start: a tiny segment is one point)
    while out.len() > 1 && distance(out[out.len() - 1], end) < MIN_STEP_PX {
        out.pop();
    }
    if distance(out[out.len() - 1], end) >= MIN_STEP_PX {
        out.push(end);
    }
    simplify(&out, FLATNESS_PX)
}

/// The points of `q` that Douglas–Peucker keeps at tolerance `tol` (px): every dropped point is
/// within `tol` of the chord between the kept ones around it, so that the simplified polyline and
/// `q` are within `tol` of each other both ways (straight runs of a route become one chord, and
/// their band a few points instead of two per sample). The ends are kept.
pub(super) fn simplify(q: &[(f64, f64)], tol: f64) -> Vec<(f64, f64)> {
    if q.len() <= 2 {
        return q.to_vec();
    }
    let mut keep = vec![false; q.len()];
    keep[0] = true;
    keep[q.len() - 1] = true;
    let mut stack = vec![(0, q.len() - 1)];
    while let Some((a, b)) = stack.pop() {
        let worst = (a + 1..b)
            .map(|k| (off_chord(q[k], q[a], q[b]), k))
            .fold((0.0, a), |w, e| if e.0 > w.0 { e } else { w });
        if worst.0 > tol {
            keep[worst.1] = true;
            stack.push((a, worst.1));
            stack.push((worst.1, b));
        }
    }
    q.iter()
        .zip(keep)
        .filter_map(|(&p, k)| k.then_some(p))
        .collect()
}

/// Appends the points after `a` up to `b`, halving `[a, b]` while the curve midway is farther than
/// [`FLATNESS_PX`] from the chord.
fn refine(
    at: &impl Fn(f64) -> (f64, f64),
    a: (f64, (f64, f64)),
    b: (f64, (f64, f64)),
    depth: u32,
    out: &mut Vec<(f64, f64)>,
) {
    let mid = 0.5 * (a.0 + b.0);
    let m = (mid, at(mid));
    if depth > 0 && off_chord(m.1, a.1, b.1) > FLATNESS_PX {
        refine(at, a, m, depth - 1, out);
        refine(at, m, b, depth - 1, out);
    } else {
        out.push(b.1);
    }
}

fn distance(a: (f64, f64), b: (f64, f64)) -> f64 {
    (b.0 - a.0).hypot(b.1 - a.1)
}

/// The distance of `p` from the segment `[a, b]`.
fn off_chord(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let s = if len2 > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    distance(p, (a.0 + s * dx, a.1 + s * dy))
}

/// The angle step of polygons of circles of radius `r` (px): sides within [`ARC_TOLERANCE_PX`] of
/// the circle, and at most π/4 so that small discs stay round.
fn arc_step(r: f64) -> f64 {
    if r > ARC_TOLERANCE_PX {
        (2.0 * (1.0 - ARC_TOLERANCE_PX / r).acos()).min(FRAC_PI_4)
    } else {
        FRAC_PI_4
    }
}

fn polar(c: (f64, f64), r: f64, angle: f64) -> (f64, f64) {
    (c.0 + r * angle.cos(), c.1 + r * angle.sin())
}

/// The turn from direction `a` to direction `b`, in `[−π, π)`.
fn turn(a: f64, b: f64) -> f64 {
    (b - a + PI).rem_euclid(TAU) - PI
}

/// The offset point turning about `c` from angle `from` by `sweep`: the arc's ends and enough points
/// between them, or only the point midway when the turn is small.
fn arc(out: &mut Vec<(f64, f64)>, c: (f64, f64), r: f64, from: f64, sweep: f64, step: f64) {
    if sweep.abs() <= step {
        out.push(polar(c, r, from + 0.5 * sweep));
    } else {
        let k = (sweep.abs() / step).ceil() as usize;
        for j in 0..=k {
            out.push(polar(c, r, from + sweep * j as f64 / k as f64));
        }
    }
}

/// The points strictly inside the half circle about `c` from angle `from` by −π.
fn cap(out: &mut Vec<(f64, f64)>, c: (f64, f64), r: f64, from: f64, step: f64) {
    let k = (PI / step).ceil() as usize;
    for j in 1..k {
        out.push(polar(c, r, from - PI * j as f64 / k as f64));
    }
}

/// The closed outline (px) of the band of radius `r` (px) around the polyline `q`, whose consecutive
/// points are distinct: a polygon of the whole disc when `q` is one point.
fn outline(q: &[(f64, f64)], r: f64) -> Vec<(f64, f64)> {
    let step = arc_step(r);
    let mut out = Vec::new();
    let Some(&start) = q.first() else {
        return out;
    };
    if q.len() == 1 {
        let k = (TAU / step).ceil() as usize;
        out.extend((0..k).map(|j| polar(start, r, TAU * j as f64 / k as f64)));
        return out;
    }
    let dir: Vec<f64> = q
        .windows(2)
        .map(|w| (w[1].1 - w[0].1).atan2(w[1].0 - w[0].0))
        .collect();
    let last = q.len() - 1;
    out.push(polar(start, r, dir[0] + FRAC_PI_2));
    for k in 1..last {
        let sweep = turn(dir[k - 1], dir[k]);
        arc(&mut out, q[k], r, dir[k - 1] + FRAC_PI_2, sweep, step);
    }
    out.push(polar(q[last], r, dir[last - 1] + FRAC_PI_2));
    cap(&mut out, q[last], r, dir[last - 1] + FRAC_PI_2, step);
    out.push(polar(q[last], r, dir[last - 1] - FRAC_PI_2));
    for k in (1..last).rev() {
        let sweep = -turn(dir[k - 1], dir[k]);
        arc(&mut out, q[k], r, dir[k] - FRAC_PI_2, sweep, step);
    }
    out.push(polar(start, r, dir[0] - FRAC_PI_2));
    cap(&mut out, start, r, dir[0] - FRAC_PI_2, step);
    out
}

impl Layer for TubeLayer {
    fn bounds(&self) -> Bounds {
        self.bounds
    }

    fn draw(&self, frame: &Frame, svg: &mut Svg) {
        svg.open(Element::new("g").attr("id", "tube"));
        svg.open(
            Element::new("path")
                .attr("class", "tube")
                .attr("d", self.path_data(frame))
                .attr("fill", TUBE)
                .num("fill-opacity", FILL_OPACITY)
                .attr("fill-rule", "nonzero")
                .attr("stroke", "none"),
        );
        svg.text(Element::new("title"), &self.label());
        svg.close();
        svg.close();
    }

    fn legend(&self) -> Option<LegendSection> {
        Some(LegendSection {
            title: "Certificate".to_string(),
            items: vec![LegendItem::new(
                Swatch::Band {
                    colour: TUBE.to_string(),
                    opacity: FILL_OPACITY,
                },
                self.label(),
            )],
        })
    }

    fn depth(&self) -> i32 {
        depth::TUBE
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_keep_small_radii_visible() {
        let label = |rho: f64| TubeLayer::around(&[], rho).label();
        assert_eq!(label(0.15), "tube ρ = 0.15 m");
        assert_eq!(label(0.2), "tube ρ = 0.2 m");
        assert_eq!(label(1.23456), "tube ρ = 1.235 m");
        assert_eq!(label(0.005), "tube ρ = 0.005 m");
        assert_eq!(label(0.00042), "tube ρ = 0.00042 m");
    }

    #[test]
    fn a_straight_band_is_a_capsule() {
        let out = outline(&[(0.0, 0.0), (10.0, 0.0)], 2.0);
        for &(x, y) in &out {
            let d = if x < 0.0 {
                x.hypot(y)
            } else if x > 10.0 {
                (x - 10.0).hypot(y)
            } else {
                y.abs()
            };
            assert!((d - 2.0).abs() < 1e-9, "({x}, {y}) is {d} from the segment");
        }
        assert!(out.iter().any(|&(x, _)| (x + 2.0).abs() < 1e-9));
        assert!(out.iter().any(|&(x, _)| (x - 12.0).abs() < 1e-9));
        assert_eq!(outline(&[(1.0, 1.0)], 2.0).len(), 8);
    }
}
