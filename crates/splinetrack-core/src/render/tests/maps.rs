//! Pictures of maps, decompositions and planned routes, read back like the scenario figures.

use super::xml::{self, Node};
use super::{close, texts, Axes};
use crate::cancel::Cancel;
use crate::dynamics::Dynamics;
use crate::geometry::{decompose, FreeSpace, P2};
use crate::planning::{plan, Plan, PlanProblem, PlanSettings, PlanSpace};
use crate::render::{plot_decomposition, plot_plan, RenderError};
use crate::scenario::{Certificate, Parameters};

/// Offset of the test map from the origin: the free space stores its rings re-centred, the picture
/// must show them where they are.
const DX: f64 = 100.0;
const DY: f64 = -40.0;

fn ring(pts: &[(f64, f64)]) -> Vec<P2> {
    pts.iter().map(|&(x, y)| P2::new(x + DX, y + DY)).collect()
}

/// A 10 × 4 corridor with a 2 × 1 pillar in the middle, shifted by `(DX, DY)`.
fn corridor() -> FreeSpace {
    FreeSpace::new(vec![vec![
        ring(&[(0.0, 0.0), (10.0, 0.0), (10.0, 4.0), (0.0, 4.0)]),
        ring(&[(4.0, 1.5), (4.0, 2.5), (6.0, 2.5), (6.0, 1.5)]),
    ]])
    .expect("a valid corridor")
}

fn parse(svg: &str) -> Node {
    xml::parse(svg).unwrap_or_else(|e| panic!("not well-formed XML: {e}\n{svg}"))
}

fn planned() -> (FreeSpace, Plan) {
    planned_with(Parameters {
        clearance: 0.1,
        ..Parameters::default()
    })
}

fn planned_with(params: Parameters) -> (FreeSpace, Plan) {
    let space = corridor();
    let problem = PlanProblem {
        space: PlanSpace::Map(space.clone()),
        start: P2::new(DX + 1.0, DY + 1.0),
        goal: P2::new(DX + 9.0, DY + 3.0),
        speed: 1.0,
        params,
        dynamics: Dynamics::single_integrator(2),
    };
    let p = plan(&problem, &PlanSettings::default()).expect("a route");
    (space, p)
}

fn world_ring(pts: &[(f64, f64)]) -> Vec<[f64; 2]> {
    ring(pts).iter().map(|p| [p.x, p.y]).collect()
}

/// Every vertex of `expected` (m) is drawn at a vertex of `drawn` (px), and the counts agree.
fn same_polygon(axes: &Axes, drawn: &Node, expected: &[[f64; 2]]) {
    let pts = drawn.points();
    assert_eq!(pts.len(), expected.len(), "vertex count");
    for &v in expected {
        let want = axes.map(v);
        assert!(
            pts.iter().any(|&p| close(p, want, 0.01)),
            "vertex {v:?} (at {want:?} px) not among {pts:?}"
        );
    }
}

#[test]
fn a_decomposition_draws_the_map_where_it_is_and_one_outline_per_cell() {
    let space = corridor();
    let d = decompose(&space, &Default::default(), &Cancel::never()).expect("a decomposition");
    let svg = parse(&plot_decomposition(&space, &d).expect("drawn"));
    let axes = Axes::read(&svg);

    let holes = svg.find_class("map-hole");
    assert_eq!(holes.len(), 1);
    assert_eq!(holes[0].attr("fill"), Some(super::super::palette::OBSTACLE));
    same_polygon(
        &axes,
        holes[0],
        &world_ring(&[(4.0, 1.5), (4.0, 2.5), (6.0, 2.5), (6.0, 1.5)]),
    );
    let boundary = svg.find_class("map-boundary");
    assert_eq!(boundary.len(), 1);
    assert_eq!(boundary[0].attr("fill"), Some("none"));
    same_polygon(
        &axes,
        boundary[0],
        &world_ring(&[(0.0, 0.0), (10.0, 0.0), (10.0, 4.0), (0.0, 4.0)]),
    );

    let cells = svg.find_class("cell");
    assert_eq!(cells.len(), d.cells.len());
    for (i, cell) in d.cells.iter().enumerate() {
        let drawn = svg.find_id(&format!("cell-{i}")).expect("each cell drawn");
        let vs: Vec<[f64; 2]> = cell.vertices().iter().map(|v| [v.x, v.y]).collect();
        same_polygon(&axes, drawn, &vs);
    }

    let titles = texts(&svg, "legend-title");
    assert_eq!(titles, ["Map", "Cells"]);
    let labels = texts(&svg, "legend-label");
    assert!(labels.contains(&"1 obstacle".to_string()), "{labels:?}");
    assert!(labels.contains(&"cell 0".to_string()), "{labels:?}");
}

#[test]
fn the_map_is_drawn_over_the_cells_and_the_output_is_deterministic() {
    let space = corridor();
    let d = decompose(&space, &Default::default(), &Cancel::never()).expect("a decomposition");
    let first = plot_decomposition(&space, &d).expect("drawn");
    assert_eq!(first, plot_decomposition(&space, &d).expect("drawn"));
    let order: Vec<String> = parse(&first)
        .descendants()
        .iter()
        .filter_map(|n| n.attr("id").map(str::to_string))
        .filter(|id| id == "cells" || id == "map")
        .collect();
    assert_eq!(order, ["cells", "map"]);
}

#[test]
fn a_planned_route_passes_through_its_start_and_goal() {
    let (space, p) = planned();
    let svg_text = plot_plan(Some(&space), &p, None).expect("drawn");
    assert_eq!(svg_text, plot_plan(Some(&space), &p, None).expect("drawn"));
    let svg = parse(&svg_text);
    let axes = Axes::read(&svg);
    let (start, goal) = (
        axes.map([DX + 1.0, DY + 1.0]),
        axes.map([DX + 9.0, DY + 3.0]),
    );

    let curves = svg.find_class("reference");
    assert_eq!(curves.len(), p.route.len());
    let first = curves[0].points();
    let last = curves[curves.len() - 1].points();
    assert!(close(first[0], start, 0.01), "{:?} vs {start:?}", first[0]);
    assert!(
        close(last[last.len() - 1], goal, 0.01),
        "{:?} vs {goal:?}",
        last[last.len() - 1]
    );

    let s = svg.find_class("route-start");
    assert_eq!(s.len(), 1);
    assert!(close((s[0].num("cx"), s[0].num("cy")), start, 0.01));
    assert_eq!(svg.find_class("route-goal").len(), 1);
    assert_eq!(svg.find_class("map-hole").len(), 1);
    assert_eq!(svg.find_class("cell").len(), p.route.len());

    let titles = texts(&svg, "legend-title");
    assert_eq!(titles, ["Map", "Route cells", "Reference", "Route"]);
    let labels = texts(&svg, "legend-label");
    assert!(labels.contains(&"start".to_string()) && labels.contains(&"goal".to_string()));
    assert!(
        labels.iter().any(|l| l.starts_with("cell 0: γ = ")),
        "{labels:?}"
    );
}

#[test]
fn a_plan_whose_result_does_not_match_its_scenario_is_refused() {
    let (space, mut p) = planned();
    let n = p.solution.cells.len();
    p.solution.cells.pop();
    assert_eq!(
        plot_plan(Some(&space), &p, None),
        Err(RenderError::CellCountMismatch {
            expected: n,
            found: n - 1
        })
    );
}

#[test]
fn a_planned_route_with_a_tube_certificate_draws_its_tube() {
    let (space, p) = planned_with(Parameters {
        clearance: 0.1,
        certificate: Certificate::Tube { radius: 0.15 },
        ..Parameters::default()
    });
    let svg = parse(&plot_plan(Some(&space), &p, None).expect("drawn"));
    let bands = svg.find_class("tube");
    assert_eq!(bands.len(), 1);
    assert_eq!(
        bands[0].subpaths().len(),
        p.route.len(),
        "one outline per segment"
    );
    let titles = texts(&svg, "legend-title");
    assert_eq!(
        titles,
        ["Map", "Route cells", "Reference", "Certificate", "Route"]
    );
    let labels = texts(&svg, "legend-label");
    assert!(labels.iter().any(|l| l == "tube ρ = 0.15 m"), "{labels:?}");
    let order: Vec<&str> = svg
        .descendants()
        .iter()
        .filter_map(|n| n.attr("id"))
        .filter(|id| ["cells", "map", "tube", "reference"].contains(id))
        .collect();
    assert_eq!(order, ["cells", "map", "tube", "reference"]);

    let (space, p) = planned();
    let svg = parse(&plot_plan(Some(&space), &p, None).expect("drawn"));
    assert!(
        svg.find_class("tube").is_empty(),
        "a cell certificate has no tube"
    );
}
