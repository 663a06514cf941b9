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

/// `text` as runs of number characters and runs of everything else.
fn tokens(text: &str) -> Vec<&str> {
    let number = |c: char| c.is_ascii_digit() || c == '.' || c == '-';
    let mut out = Vec::new();
    let mut start = 0;
    for (i, c) in text.char_indices().skip(1) {
        let prev = text[..i].chars().next_back().is_some_and(number);
        if number(c) != prev {
            out.push(&text[start..i]);
            start = i;
        }
    }
    out.push(&text[start..]);
    out
}

/// The same picture: the same text, and numbers that differ by at most a rounding step (the last
/// decimal may differ where another platform's sine or cosine rounds the other way).
fn same_picture(drawn: &str, committed: &str) -> Result<(), String> {
    let (a, b) = (tokens(drawn), tokens(committed));
    if a.len() != b.len() {
        return Err(format!("{} tokens drawn, {} committed", a.len(), b.len()));
    }
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        let close = match (x.parse::<f64>(), y.parse::<f64>()) {
            (Ok(u), Ok(v)) => (u - v).abs() <= 0.0015,
            _ => x == y,
        };
        if !close {
            return Err(format!("token {i}: drawn {x:?}, committed {y:?}"));
        }
    }
    Ok(())
}

#[test]
fn worked_example_3_is_drawn_with_its_tube_as_committed() {
    let s = scenario_of(&example("worked-example-3.json"));
    let sol = solve_scenario(&s, &SynthesisSettings::default());
    let svg = plot(&s, Some(&sol), None).expect("a 2-D scenario is drawn");
    assert_eq!(count_class(&svg, "tube"), 1);
    assert_eq!(count_class(&svg, "reference"), 1);
    assert!(svg.contains(">tube ρ = 0.2 m</text>"), "the legend names ρ");
    assert!(
        svg.contains(">cell 0: γ = 1.25 s⁻¹</text>"),
        "method §7, example 3"
    );
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/worked-example-3.svg");
    let committed = std::fs::read_to_string(path).expect("examples/worked-example-3.svg");
    if let Err(why) = same_picture(&svg, &committed) {
        panic!(
            "examples/worked-example-3.svg is stale ({why}): cargo run --release -- plot \
             examples/worked-example-3.json > examples/worked-example-3.svg"
        );
    }
}
