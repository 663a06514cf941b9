//! Tests of the whole figure, read back through a strict XML parser: structure, geometry after the
//! world-to-picture transform (recovered from the axis ticks, not from the renderer's internals),
//! legend, agents, refusals and determinism.

mod fleet;
mod maps;
mod tube;
pub(super) mod xml;

use super::*;
use crate::rollout::{AgentOutcome, RolloutOutcome, RolloutSummary};
use crate::scenario::Parameters;
use crate::synthesis::{solve_scenario, SynthesisSettings};
use crate::testing::{halfspaces, polygon, scenario, CellSpec};
use xml::Node;

/// A rectangle given by vertices and one given by half-spaces, overlapping in `3 ≤ x ≤ 4`.
fn two_cells() -> Scenario {
    scenario(
        &[
            polygon(&[[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]]),
            halfspaces(
                &[&[1.0, 0.0], &[0.0, 1.0], &[-1.0, 0.0], &[0.0, -1.0]],
                &[7.0, 2.0, -3.0, 0.0],
            ),
        ],
        &[
            (&[&[0.5, 0.6], &[1.5, 1.5], &[2.5, 0.5], &[3.5, 1.0]], 4.0),
            (&[&[3.5, 1.0], &[4.5, 1.5], &[5.5, 0.5], &[6.5, 1.2]], 3.0),
        ],
        Parameters::default(),
    )
}

/// `n` unit-high boxes `[i, i + 1.5] × [0, 1]`, straight segments through their overlaps.
fn strip(n: usize) -> Scenario {
    let boxes: Vec<[[f64; 2]; 4]> = (0..n)
        .map(|i| {
            let (a, b) = (i as f64, i as f64 + 1.5);
            [[a, 0.0], [b, 0.0], [b, 1.0], [a, 1.0]]
        })
        .collect();
    let cells: Vec<CellSpec> = boxes.iter().map(|b| polygon(b)).collect();
    let points: Vec<[[f64; 2]; 2]> = (0..n)
        .map(|i| {
            let a = i as f64 + 0.25;
            [[a, 0.5], [a + 1.0, 0.5]]
        })
        .collect();
    let rows: Vec<[&[f64]; 2]> = points.iter().map(|p| [&p[0][..], &p[1][..]]).collect();
    let segments: Vec<(&[&[f64]], f64)> = rows.iter().map(|r| (&r[..], 1.0)).collect();
    scenario(&cells, &segments, Parameters::default())
}

fn worked_example(max_gain: Option<f64>) -> Scenario {
    let mut params = Parameters::default();
    if let Some(k) = max_gain {
        params.max_gain = k;
    }
    scenario(
        &[polygon(&[[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]])],
        &[(&[&[0.5, 1.0], &[1.5, 1.8], &[2.5, 1.8], &[3.5, 1.0]], 1.0)],
        params,
    )
}

fn quick_solve(s: &Scenario) -> ScenarioSolution {
    let settings = SynthesisSettings {
        diagnose: false,
        threads: 1,
        ..SynthesisSettings::default()
    };
    solve_scenario(s, &settings)
}

fn agent(start_cell: Option<usize>, path: Vec<Vec<f64>>, collided: bool) -> AgentOutcome {
    AgentOutcome {
        start: path.first().map(|r| r[1..3].to_vec()).unwrap_or_default(),
        start_cell,
        path,
        monitor: Vec::new(),
        min_clearance: 0.1,
        collided,
        arrived: !collided,
        arrival_time: None,
        final_error: 0.0,
        max_error: 0.0,
        started_in_tube: None,
        tube_held: None,
        time_outside_tube: None,
        switches: Vec::new(),
        decay_bound_held: None,
        saturated_steps: None,
        error: None,
    }
}

fn report(agents: Vec<AgentOutcome>) -> RolloutOutcome {
    let collisions = agents.iter().filter(|a| a.collided).count();
    RolloutOutcome {
        summary: RolloutSummary {
            agents: agents.len(),
            collisions,
            arrived: agents.len() - collisions,
            min_clearance: Some(0.1),
            max_error: Some(0.0),
            started_in_tube: None,
            tube_held: None,
        },
        agents,
    }
}

fn draw(s: &Scenario, sol: Option<&ScenarioSolution>, r: Option<&RolloutOutcome>) -> Node {
    let svg = plot(s, sol, r).expect("a 2-D scenario is drawn");
    xml::parse(&svg).unwrap_or_else(|e| panic!("not well-formed XML: {e}\n{svg}"))
}

/// The world-to-picture map, recovered from the tick marks and their numeric labels.
struct Axes {
    x: (f64, f64),
    y: (f64, f64),
}

impl Axes {
    fn read(svg: &Node) -> Axes {
        Axes {
            x: fit(svg, "x", "x1"),
            y: fit(svg, "y", "y1"),
        }
    }

    fn map(&self, p: [f64; 2]) -> (f64, f64) {
        (self.x.0 * p[0] + self.x.1, self.y.0 * p[1] + self.y.1)
    }
}

/// `(scale, offset)` with `px = scale · value + offset`, from the ticks of one axis.
fn fit(svg: &Node, axis: &str, coord: &str) -> (f64, f64) {
    let marks = svg.find_class(&format!("tick-{axis}"));
    let labels = svg.find_class(&format!("tick-label-{axis}"));
    assert!(marks.len() >= 2, "at least two {axis} ticks");
    assert_eq!(marks.len(), labels.len(), "one label per {axis} tick");
    let value = |n: &Node| -> f64 { n.text.parse().expect("a numeric tick label") };
    let (first, last) = (0, marks.len() - 1);
    let (v0, v1) = (value(labels[first]), value(labels[last]));
    let (p0, p1) = (marks[first].num(coord), marks[last].num(coord));
    let scale = (p1 - p0) / (v1 - v0);
    (scale, p0 - scale * v0)
}

fn close(a: (f64, f64), b: (f64, f64), tol: f64) -> bool {
    (a.0 - b.0).abs() <= tol && (a.1 - b.1).abs() <= tol
}

fn texts(svg: &Node, class: &str) -> Vec<String> {
    svg.find_class(class)
        .iter()
        .map(|n| n.text.clone())
        .collect()
}

#[test]
fn the_figure_is_a_well_formed_svg_document() {
    let svg = draw(&two_cells(), None, None);
    assert_eq!(svg.name, "svg");
    assert_eq!(svg.attr("xmlns"), Some("http://www.w3.org/2000/svg"));
    assert_eq!(svg.attr("version"), Some("1.1"));
    let (w, h) = (svg.num("width"), svg.num("height"));
    assert!(w > 200.0 && h > 100.0);
    assert_eq!(svg.attr("viewBox"), Some(format!("0 0 {w} {h}").as_str()));
    for n in svg.descendants() {
        assert!(
            !matches!(
                n.name.as_str(),
                "script" | "image" | "foreignObject" | "style"
            ),
            "<{}> is not plain, self-contained SVG",
            n.name
        );
    }
}

#[test]
fn every_cell_has_one_outline_in_its_own_colour() {
    let svg = draw(&strip(DISTINCT_COLOURS), None, None);
    let outlines = svg.find_class("cell");
    assert_eq!(outlines.len(), DISTINCT_COLOURS);
    let mut strokes: Vec<&str> = outlines.iter().filter_map(|n| n.attr("stroke")).collect();
    assert_eq!(strokes.len(), DISTINCT_COLOURS);
    strokes.sort_unstable();
    strokes.dedup();
    assert_eq!(strokes.len(), DISTINCT_COLOURS, "colours must be distinct");
    // beyond the palette the colours cycle
    let svg = draw(&strip(DISTINCT_COLOURS + 2), None, None);
    let stroke = |e: usize| {
        svg.find_id(&format!("cell-{e}"))
            .and_then(|n| n.attr("stroke"))
            .map(str::to_string)
    };
    assert_eq!(stroke(DISTINCT_COLOURS + 1), stroke(1));
}

#[test]
fn outlines_are_the_cells_vertices_after_the_transform() {
    let svg = draw(&two_cells(), None, None);
    let axes = Axes::read(&svg);
    let expect = |cell: &str, corners: [[f64; 2]; 4]| {
        let got = svg.find_id(cell).expect("an outline").points();
        assert_eq!(got.len(), 4, "{cell}: {got:?}");
        for c in corners {
            let want = axes.map(c);
            assert!(
                got.iter().any(|&g| close(g, want, 0.01)),
                "{cell}: corner {c:?} at {want:?} missing from {got:?}"
            );
        }
    };
    expect("cell-0", [[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]]);
    // given by half-spaces: drawn from the vertices of its region
    expect("cell-1", [[3.0, 0.0], [7.0, 0.0], [7.0, 2.0], [3.0, 2.0]]);
}

#[test]
fn reference_passes_through_every_segments_end_points() {
    let s = two_cells();
    let svg = draw(&s, None, None);
    let axes = Axes::read(&svg);
    for (e, seg) in s.segments().iter().enumerate() {
        let line = svg
            .find_id(&format!("reference-{e}"))
            .expect("a reference polyline per segment")
            .points();
        assert!(line.len() > 30, "sampled densely");
        let (p0, pn) = (seg.first(), seg.last());
        let first = line.first().copied().unwrap_or_default();
        let last = line.last().copied().unwrap_or_default();
        assert!(
            close(first, axes.map([p0[0], p0[1]]), 0.01),
            "segment {e} start"
        );
        assert!(
            close(last, axes.map([pn[0], pn[1]]), 0.01),
            "segment {e} end"
        );
        // and through the curve's midpoint
        let mid = seg.eval(0.5 * seg.duration());
        let want = axes.map([mid[0], mid[1]]);
        assert!(
            line.iter().any(|&q| close(q, want, 0.01)),
            "segment {e} middle"
        );
    }
    assert_eq!(svg.find_class("switching-point").len(), 1);
    assert_eq!(svg.find_class("end-point").len(), 1);
    // control points: all but the switching and end points, as dots in their cell's colour
    let dots = svg.find_class("control-point");
    assert_eq!(dots.len(), 3 + 2);
    assert_eq!(dots[0].attr("fill"), Some(cell_colour(0)));
    assert_eq!(dots[4].attr("fill"), Some(cell_colour(1)));
}

#[test]
fn axes_have_equal_aspect_and_labels_in_metres() {
    let svg = draw(&two_cells(), None, None);
    let axes = Axes::read(&svg);
    // y points up: the picture's y scale is the negative of its x scale
    assert!(axes.x.0 > 0.0);
    assert!(
        (axes.x.0 + axes.y.0).abs() <= 1e-3 * axes.x.0,
        "{:?}",
        (axes.x, axes.y)
    );
    let titles = texts(&svg, "axis-title");
    assert_eq!(titles, vec!["x (m)", "y (m)"]);
    let xs: Vec<f64> = texts(&svg, "tick-label-x")
        .iter()
        .map(|t| t.parse().expect("numeric"))
        .collect();
    assert!(xs.windows(2).all(|w| w[1] > w[0]));
    assert!(xs.first().is_some_and(|&x| x <= 0.0) && xs.last().is_some_and(|&x| x >= 7.0));
}

#[test]
fn the_legend_lists_every_cell_with_its_rate() {
    let s = strip(4);
    let labels = texts(&draw(&s, None, None), "legend-label");
    for e in 0..4 {
        let name = format!("cell {e}");
        assert_eq!(
            labels.iter().filter(|l| **l == name).count(),
            1,
            "{labels:?}"
        );
    }
    assert!(labels.iter().any(|l| l.starts_with("reference")));
    let titles = texts(&draw(&s, None, None), "legend-title");
    assert_eq!(titles, vec!["Cells", "Reference"]);

    // method §5 example 2 with max_gain 100: certified, γ* = 188/9
    let s = worked_example(Some(100.0));
    let labels = texts(&draw(&s, Some(&quick_solve(&s)), None), "legend-label");
    assert!(
        labels.iter().any(|l| l == "cell 0: γ = 20.889 s⁻¹"),
        "{labels:?}"
    );
}

#[test]
fn uncertified_cells_are_dashed() {
    let s = worked_example(None);
    let sol = quick_solve(&s);
    assert_eq!(sol.cells[0].status, CellStatus::Infeasible);
    let svg = draw(&s, Some(&sol), None);
    let outline = svg.find_id("cell-0").expect("an outline");
    assert!(outline.attr("stroke-dasharray").is_some());
    let labels = texts(&svg, "legend-label");
    assert!(
        labels.iter().any(|l| l == "cell 0: infeasible"),
        "{labels:?}"
    );

    let s = worked_example(Some(100.0));
    let svg = draw(&s, Some(&quick_solve(&s)), None);
    let outline = svg.find_id("cell-0").expect("an outline");
    assert_eq!(outline.attr("stroke-dasharray"), None);
}

#[test]
fn agents_are_drawn_in_their_start_cells_colour() {
    let s = two_cells();
    let straight = |x0: f64| -> Vec<Vec<f64>> {
        (0..50)
            .map(|k| vec![k as f64 * 0.1, x0 + k as f64 * 0.05, 1.0])
            .collect()
    };
    let r = report(vec![
        agent(Some(0), straight(0.5), false),
        agent(Some(1), straight(3.5), false),
        agent(None, straight(1.0), false),
        agent(Some(0), straight(0.8), true),
    ]);
    let svg = draw(&s, None, Some(&r));
    let paths = svg.find_class("agent");
    assert_eq!(paths.len(), 4);
    assert_eq!(paths[0].attr("stroke"), Some(cell_colour(0)));
    assert_eq!(paths[1].attr("stroke"), Some(cell_colour(1)));
    assert_eq!(paths[2].attr("stroke"), Some(palette::NEUTRAL));
    assert_eq!(paths[3].attr("stroke"), Some(palette::ALERT));
    assert_eq!(svg.find_class("agent-start").len(), 4);
    let axes = Axes::read(&svg);
    let pts = paths[1].points();
    assert!(close(pts[0], axes.map([3.5, 1.0]), 0.01));
    assert!(close(
        pts[pts.len() - 1],
        axes.map([3.5 + 49.0 * 0.05, 1.0]),
        0.01
    ));
    assert_eq!(
        texts(&svg, "legend-title"),
        vec!["Cells", "Reference", "Agents"]
    );
    assert!(texts(&svg, "legend-label")
        .iter()
        .any(|l| l == "1 collided"));

    let without = draw(&s, None, None);
    assert!(without.find_class("agent").is_empty());
}

#[test]
fn unicycle_paths_use_the_position_columns() {
    let s = two_cells();
    let path = vec![vec![0.0, 1.0, 1.0, 3.0], vec![1.0, 2.0, 1.5, -3.0]];
    let svg = draw(&s, None, Some(&report(vec![agent(Some(0), path, false)])));
    let axes = Axes::read(&svg);
    let pts = svg.find_class("agent")[0].points();
    assert_eq!(pts.len(), 2);
    assert!(close(pts[1], axes.map([2.0, 1.5]), 0.01));
}

#[test]
fn other_dimensions_are_refused() {
    let cube = scenario(
        &[halfspaces(
            &[
                &[1.0, 0.0, 0.0],
                &[-1.0, 0.0, 0.0],
                &[0.0, 1.0, 0.0],
                &[0.0, -1.0, 0.0],
                &[0.0, 0.0, 1.0],
                &[0.0, 0.0, -1.0],
            ],
            &[1.0, 0.0, 1.0, 0.0, 1.0, 0.0],
        )],
        &[(&[&[0.2, 0.2, 0.2], &[0.8, 0.8, 0.8]], 1.0)],
        Parameters::default(),
    );
    let err = plot(&cube, None, None).expect_err("3-D cannot be drawn");
    assert_eq!(err, RenderError::UnsupportedDimension { dim: 3 });
    assert!(err.to_string().contains("2-D"));
    assert_eq!(check_drawable(&cube), Err(err));
}

#[test]
fn a_solution_of_another_scenario_is_refused() {
    let other = quick_solve(&strip(2));
    assert!(matches!(
        plot(&two_cells(), Some(&other), None),
        Err(RenderError::SolutionMismatch { .. })
    ));
}

#[test]
fn output_is_deterministic_and_compact() {
    let s = two_cells();
    let r = report(vec![agent(
        Some(0),
        vec![vec![0.0, 0.5, 0.5], vec![1.0, 1.0 / 3.0, 2.0 / 3.0]],
        false,
    )]);
    let a = plot(&s, None, Some(&r)).expect("drawn");
    let b = plot(&s.clone(), None, Some(&r.clone())).expect("drawn");
    assert_eq!(a, b);
    // every number in every attribute has at most three decimals
    let svg = xml::parse(&a).expect("well-formed");
    for n in svg.descendants() {
        for (k, v) in &n.attrs {
            for token in v.split(|c: char| !(c.is_ascii_digit() || c == '.')) {
                if let Some((_, frac)) = token.split_once('.') {
                    assert!(frac.len() <= 3, "{k}=\"{v}\" on <{}>", n.name);
                }
            }
        }
    }
}

#[test]
fn long_legends_are_shortened() {
    let labels = texts(
        &draw(&strip(MAX_LEGEND_CELLS + 5), None, None),
        "legend-label",
    );
    assert!(labels.iter().any(|l| l == "cell 39"));
    assert!(!labels.iter().any(|l| l == "cell 40"));
    assert!(labels.iter().any(|l| l == "… and 5 more cells"));
}

/// A layer of another kind (as a map or a route will be), with text that needs escaping.
struct Note;

impl Layer for Note {
    fn bounds(&self) -> Bounds {
        Bounds::of([[0.0, 0.0], [2.0, 1.0]])
    }

    fn draw(&self, frame: &Frame, svg: &mut Svg) {
        let (x, y) = frame.point([1.0, 0.5]);
        svg.text(
            Element::new("text")
                .attr("class", "note")
                .num("x", x)
                .num("y", y),
            "a < b & c",
        );
    }

    fn legend(&self) -> Option<LegendSection> {
        Some(LegendSection {
            title: "<Holes & \"walls\">".to_string(),
            items: vec![LegendItem::new(Swatch::Blank, "it's 'quoted'")],
        })
    }
}

#[test]
fn custom_layers_join_the_figure_and_their_text_is_escaped() {
    let mut figure = Figure::new("title & <subtitle>", "d < 3");
    figure.push(Note);
    let svg = xml::parse(&figure.render()).expect("well-formed");
    assert_eq!(texts(&svg, "note"), vec!["a < b & c"]);
    assert_eq!(texts(&svg, "legend-title"), vec!["<Holes & \"walls\">"]);
    assert_eq!(texts(&svg, "legend-label"), vec!["it's 'quoted'"]);
    assert_eq!(texts(&svg, "figure-title"), vec!["title & <subtitle>"]);
}

/// The cells, reference and agents of [`two_cells`] as drawn before tube certificates could be
/// drawn (a cell certificate): features for other certificates must leave these bytes alone.
fn golden_figure() -> String {
    let s = two_cells();
    // arithmetic only (no libm), so that every platform computes the same bytes
    let arc = |x0: f64, y: f64| -> Vec<Vec<f64>> {
        (0..40)
            .map(|k| {
                let u = (k as f64 - 20.0) / 20.0;
                vec![
                    k as f64 * 0.1,
                    x0 + k as f64 * 0.07,
                    y + 0.3 * (1.0 - u * u),
                ]
            })
            .collect()
    };
    let r = report(vec![
        agent(Some(0), arc(0.5, 1.0), false),
        agent(Some(1), arc(3.5, 0.8), false),
        agent(Some(0), arc(0.8, 0.6), true),
    ]);
    plot(&s, None, Some(&r)).expect("drawn")
}

#[test]
fn cell_certificate_figures_are_byte_for_byte_as_recorded() {
    let svg = golden_figure();
    // to record a deliberate change: run once with SPLINETRACK_WRITE_GOLDEN=1, review the diff
    if std::env::var_os("SPLINETRACK_WRITE_GOLDEN").is_some() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/src/render/tests/golden/two-cells.svg"
        );
        std::fs::write(path, &svg).expect("the golden file is written");
    }
    assert_eq!(svg, include_str!("golden/two-cells.svg"));
}
