//! The band of a tube certificate, read back like the rest: only for tube certificates, its
//! boundary at distance ρ from the reference (within a pixel, the pixel recovered from the axes),
//! between the cells and the paths, named in the legend.

use super::xml::Node;
use super::{agent, draw, report, texts, two_cells, Axes};
use crate::scenario::{Certificate, Parameters, Scenario};
use crate::spline::Bezier;
use crate::testing::{polygon, scenario};

fn tube(rho: f64) -> Parameters {
    Parameters {
        certificate: Certificate::Tube { radius: rho },
        ..Parameters::default()
    }
}

/// A hairpin whose tip (radius of curvature 0.25 m) is tighter than a tube of 0.5 m, then a sharp
/// corner at the switching point: where the band's outline crosses itself.
fn hairpin(params: Parameters) -> Scenario {
    scenario(
        &[
            polygon(&[[0.0, 0.0], [6.0, 0.0], [6.0, 4.0], [0.0, 4.0]]),
            polygon(&[[0.0, 2.0], [6.0, 2.0], [6.0, 5.0], [0.0, 5.0]]),
        ],
        &[
            (&[&[1.0, 1.0], &[5.0, 2.0], &[1.0, 3.0]], 2.0),
            (&[&[1.0, 3.0], &[2.5, 4.2], &[4.5, 4.2]], 2.0),
        ],
        params,
    )
}

/// The reference, sampled far more densely than a pixel (m).
fn dense(segments: &[Bezier]) -> Vec<Vec<[f64; 2]>> {
    segments
        .iter()
        .map(|s| {
            (0..=1000)
                .map(|k| {
                    let p = s.eval(s.duration() * k as f64 / 1000.0);
                    [p[0], p[1]]
                })
                .collect()
        })
        .collect()
}

/// The distance (m) of `p` from the densely sampled reference.
fn distance(curve: &[Vec<[f64; 2]>], p: [f64; 2]) -> f64 {
    let mut best = f64::INFINITY;
    for seg in curve {
        for w in seg.windows(2) {
            let (a, b) = (w[0], w[1]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len2 = dx * dx + dy * dy;
            let s = if len2 > 0.0 {
                (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            best = best.min((p[0] - a[0] - s * dx).hypot(p[1] - a[1] - s * dy));
        }
    }
    best
}

/// The winding number of `p` about every subpath (px), as the nonzero fill rule counts it.
fn winding(subpaths: &[Vec<(f64, f64)>], p: (f64, f64)) -> i32 {
    let mut w = 0;
    for poly in subpaths {
        for (i, &a) in poly.iter().enumerate() {
            let b = poly[(i + 1) % poly.len()];
            let side = (b.0 - a.0) * (p.1 - a.1) - (p.0 - a.0) * (b.1 - a.1);
            if a.1 <= p.1 && b.1 > p.1 && side > 0.0 {
                w += 1;
            } else if a.1 > p.1 && b.1 <= p.1 && side < 0.0 {
                w -= 1;
            }
        }
    }
    w
}

impl Axes {
    /// Picture coordinates back to metres.
    fn unmap(&self, q: (f64, f64)) -> [f64; 2] {
        [(q.0 - self.x.1) / self.x.0, (q.1 - self.y.1) / self.y.0]
    }

    /// One pixel, in metres.
    fn pixel(&self) -> f64 {
        1.0 / self.x.0.abs()
    }
}

fn band(svg: &Node) -> &Node {
    let bands = svg.find_class("tube");
    assert_eq!(bands.len(), 1, "one band");
    bands[0]
}

#[test]
fn only_tube_certificates_draw_a_tube() {
    for s in [two_cells(), hairpin(Parameters::default())] {
        let svg = draw(&s, None, None);
        assert!(svg.find_class("tube").is_empty());
        assert!(svg.find_id("tube").is_none());
        assert_eq!(texts(&svg, "legend-title"), vec!["Cells", "Reference"]);
        assert!(!texts(&svg, "legend-label").iter().any(|l| l.contains('ρ')));
    }
    let svg = draw(&hairpin(tube(0.5)), None, None);
    let path = band(&svg);
    assert_eq!(path.name, "path");
    assert_eq!(path.attr("fill-rule"), Some("nonzero"));
    assert_eq!(path.attr("stroke"), Some("none"));
    let opacity = path.num("fill-opacity");
    assert!(opacity > 0.0 && opacity < 0.5, "light and translucent");
    assert_eq!(path.subpaths().len(), 2, "one outline per segment");
}

#[test]
fn the_tube_boundary_is_at_distance_rho_from_the_reference() {
    let rho = 0.5;
    let s = hairpin(tube(rho));
    let svg = draw(&s, None, None);
    let axes = Axes::read(&svg);
    let (px, tol) = (axes.pixel(), axes.pixel());
    let curve = dense(s.segments());
    let outlines = band(&svg).subpaths();
    // nothing of the outline is farther than ρ
    for q in outlines.iter().flatten() {
        let d = distance(&curve, axes.unmap(*q));
        assert!(
            d <= rho + tol,
            "outline point {q:?} is {d} m from the reference"
        );
    }
    // the filled set is the ρ-neighbourhood, up to a pixel, on a grid of 3 px over the band
    let (lo, hi) = ([0.3, 0.3], [5.7, 4.9]);
    let step = 3.0 * px;
    let (nx, ny) = (
        ((hi[0] - lo[0]) / step) as usize,
        ((hi[1] - lo[1]) / step) as usize,
    );
    let inside = |p: [f64; 2]| winding(&outlines, axes.map(p)) != 0;
    let mut boundary = 0;
    for j in 0..=ny {
        let y = lo[1] + j as f64 * step;
        let mut prev: Option<([f64; 2], bool)> = None;
        for i in 0..=nx {
            let p = [lo[0] + i as f64 * step, y];
            let (d, filled) = (distance(&curve, p), inside(p));
            if d < rho - tol {
                assert!(filled, "{p:?} is {d} m from the reference but not filled");
            }
            if d > rho + tol {
                assert!(!filled, "{p:?} is {d} m from the reference but filled");
            }
            // where the fill changes, bisect to the boundary: it is at distance ρ
            if let Some((a, was)) = prev.filter(|&(_, was)| was != filled) {
                let (mut a, mut b) = (a, p);
                for _ in 0..30 {
                    let m = [0.5 * (a[0] + b[0]), y];
                    if inside(m) == was {
                        a = m;
                    } else {
                        b = m;
                    }
                }
                let d = distance(&curve, a);
                assert!(
                    (d - rho).abs() <= tol,
                    "boundary point {a:?} is {d} m from the reference, not ρ = {rho} (1 px = {px} m)"
                );
                boundary += 1;
            }
            prev = Some((p, filled));
        }
    }
    assert!(
        boundary > 100,
        "the grid crosses the boundary often: {boundary}"
    );
    for p in curve.iter().flat_map(|seg| seg.iter().step_by(25)) {
        assert!(inside(*p), "the reference at {p:?} is filled");
    }
}

#[test]
fn the_legend_names_rho() {
    let svg = draw(&hairpin(tube(0.15)), None, None);
    assert_eq!(
        texts(&svg, "legend-title"),
        vec!["Cells", "Reference", "Certificate"]
    );
    let labels = texts(&svg, "legend-label");
    assert!(labels.iter().any(|l| l == "tube ρ = 0.15 m"), "{labels:?}");
    let title = band(&svg).children.iter().find(|c| c.name == "title");
    assert_eq!(title.map(|t| t.text.as_str()), Some("tube ρ = 0.15 m"));
}

#[test]
fn the_tube_lies_over_the_cells_and_under_the_paths_and_the_reference() {
    let s = hairpin(tube(0.5));
    let path = (0..30)
        .map(|k| vec![k as f64 * 0.1, 1.0 + k as f64 * 0.05, 1.1])
        .collect();
    let svg = draw(&s, None, Some(&report(vec![agent(Some(0), path, false)])));
    let order: Vec<&str> = svg
        .descendants()
        .iter()
        .filter_map(|n| n.attr("id"))
        .filter(|id| ["cells", "tube", "agents", "reference"].contains(id))
        .collect();
    assert_eq!(order, vec!["cells", "tube", "agents", "reference"]);
    assert_eq!(
        texts(&svg, "legend-title"),
        vec!["Cells", "Reference", "Certificate", "Agents"]
    );
}

#[test]
fn the_tube_is_deterministic_and_compact() {
    let s = hairpin(tube(0.5));
    let (a, b) = (
        super::plot(&s, None, None).expect("drawn"),
        super::plot(&s.clone(), None, None).expect("drawn"),
    );
    assert_eq!(a, b);
    let svg = super::xml::parse(&a).expect("well-formed");
    let d = band(&svg).attr("d").unwrap_or("");
    for token in d.split(|c: char| !(c.is_ascii_digit() || c == '.')) {
        if let Some((_, frac)) = token.split_once('.') {
            assert!(frac.len() <= 3, "{token} in the band's outline");
        }
    }
    assert!(d.len() < 40_000, "{} bytes for two segments", d.len());
}
