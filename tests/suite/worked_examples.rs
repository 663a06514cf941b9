//! method §5: the worked examples, to 1e-6.

use splinetrack_core::synthesis::{solve_scenario, SynthesisSettings};
use splinetrack_core::Limits;
use splinetrack_documents::{CellStatus, ParametersDoc, ScenarioDoc};

fn load(name: &str) -> ScenarioDoc {
    crate::helpers::example_doc(name)
}

fn solve(doc: &ScenarioDoc) -> splinetrack_documents::SolveReport {
    let s = splinetrack_documents::validate_scenario(doc, &Limits::default(), "").unwrap();
    splinetrack_documents::SolveReport::from(&solve_scenario(&s, &SynthesisSettings::default()))
}

#[test]
fn example_1_the_x_input_bound_binds_at_gamma_1_5() {
    let r = solve(&load("worked-example-1.json"));
    let c = &r.cells[0];
    assert_eq!(c.status, CellStatus::Certified, "{c:?}");
    let gamma = c.gamma.unwrap();
    assert!((gamma - 1.5).abs() < 1e-6, "gamma {gamma}");
    assert!(
        c.binding.contains(&"max_input u0+".to_string()),
        "{:?}",
        c.binding
    );
    assert!(c.check.as_ref().unwrap().max_violation <= 1e-7);
}

#[test]
fn example_2_top_wall_binds_at_gamma_188_over_9() {
    let r = solve(&load("worked-example-2.json"));
    let c = &r.cells[0];
    assert_eq!(c.status, CellStatus::Certified, "{c:?}");
    let gamma = c.gamma.unwrap();
    assert!((gamma - 188.0 / 9.0).abs() < 1e-6, "gamma {gamma}");
    // the top wall of the CCW rectangle (0,0),(4,0),(4,2),(0,2) is wall 2
    assert!(c.binding.contains(&"wall 2".to_string()), "{:?}", c.binding);
}

#[test]
fn example_2_with_default_gain_is_infeasible_and_says_why() {
    let mut doc = load("worked-example-2.json");
    doc.parameters = Some(ParametersDoc::default());
    let r = solve(&doc);
    let c = &r.cells[0];
    assert_eq!(c.status, CellStatus::Infeasible, "{c:?}");
    let d = c.diagnosis.as_ref().unwrap();
    let k = d.required_max_gain.unwrap();
    assert!((k - 12.0).abs() < 1e-3, "needs gain {k}");
    assert!(d.blocking.contains(&"wall 2".to_string()), "{d:?}");
    let t = d.shortest_duration.unwrap();
    assert!(t >= 1.2 - 1e-6 && t - 1.2 < 1e-3, "shortest duration {t}");
}
