//! Pictures of the examples through the documents, as the CLI and the service draw them.

use splinetrack_core::render::plot;
use splinetrack_core::synthesis::{solve_scenario, CellStatus, SynthesisSettings};

use crate::helpers::{example, scenario_of};

/// Elements of the SVG whose `class` attribute is exactly `class`.
fn count_class(svg: &str, class: &str) -> usize {
    svg.matches(&format!("class=\"{class}\"")).count()
}

#[test]
fn the_figure_eight_example_is_certified_and_drawn() {
    let s = scenario_of(&example("figure-eight.json"));
    let settings = SynthesisSettings {
        diagnose: false,
        threads: 1,
        ..SynthesisSettings::default()
    };
    let sol = solve_scenario(&s, &settings);
    let statuses: Vec<CellStatus> = sol.cells.iter().map(|c| c.status).collect();
    assert_eq!(statuses, vec![CellStatus::Certified; 10]);
    let svg = plot(&s, Some(&sol), None).expect("a 2-D scenario is drawn");
    assert_eq!(count_class(&svg, "cell"), 10);
    assert_eq!(count_class(&svg, "reference"), 10);
    assert_eq!(count_class(&svg, "switching-point"), 9);
    let rates = svg
        .split("class=\"legend-label\"")
        .skip(1)
        .filter(|rest| {
            rest.split("</text>")
                .next()
                .is_some_and(|t| t.contains("γ = "))
        })
        .count();
    assert_eq!(rates, 10, "one rate per cell in the legend");
    // the closed track ends where it starts
    let (first, last) = (s.segments()[0].first(), s.segments()[9].last());
    assert_eq!(first, last);
}
