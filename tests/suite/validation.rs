//! One test per class of bad input: each gives its own stable code and a JSON pointer
//! to the offending field, and a document's errors are reported together.

use serde_json::{json, Value};
use splinetrack_core::error::ErrorCode;
use splinetrack_core::Limits;
use splinetrack_documents::{validate_scenario, ScenarioDoc};

/// `examples/two-cells.json`: a valid two-cell scenario that each test breaks in one way.
fn base() -> Value {
    crate::helpers::example("two-cells.json")
}

fn errors_of(v: Value) -> Vec<(ErrorCode, String)> {
    errors_with(v, &Limits::default())
}

fn errors_with(v: Value, limits: &Limits) -> Vec<(ErrorCode, String)> {
    let doc: ScenarioDoc = serde_json::from_value(v).expect("the test document parses");
    crate::helpers::codes_and_pointers(validate_scenario(&doc, limits, ""))
}

fn assert_error(v: Value, code: ErrorCode, pointer: &str) {
    let errs = errors_of(v);
    assert!(
        errs.iter().any(|(c, p)| *c == code && p == pointer),
        "expected {code} at {pointer}, got {errs:?}"
    );
}

#[test]
fn the_base_document_is_valid() {
    assert_eq!(errors_of(base()), vec![]);
}

#[test]
fn non_finite_numbers() {
    let mut doc: ScenarioDoc = serde_json::from_value(base()).unwrap();
    doc.segments[1].control_points[2][1] = f64::NAN;
    doc.segments[0].duration = f64::INFINITY;
    let errs = validate_scenario(&doc, &Limits::default(), "")
        .unwrap_err()
        .into_errors();
    let got: Vec<_> = errs.iter().map(|e| (e.code, e.pointer.as_str())).collect();
    assert!(
        got.contains(&(ErrorCode::NonFinite, "/segments/1/control_points/2/1")),
        "{got:?}"
    );
    assert!(
        got.contains(&(ErrorCode::NonFinite, "/segments/0/duration")),
        "{got:?}"
    );
}

#[test]
fn ragged_and_mismatched_dimensions() {
    let mut v = base();
    v["segments"][0]["control_points"][1] = json!([1.5, 1.5, 0.0]);
    assert_error(
        v,
        ErrorCode::DimensionMismatch,
        "/segments/0/control_points/1",
    );
    let mut v = base();
    v["cells"][1]["halfspaces"]["normals"][2] = json!([-1]);
    assert_error(
        v,
        ErrorCode::DimensionMismatch,
        "/cells/1/halfspaces/normals/2",
    );
    let mut v = base();
    v["cells"][1]["halfspaces"]["offsets"] = json!([6, 2, -3]);
    assert_error(
        v,
        ErrorCode::DimensionMismatch,
        "/cells/1/halfspaces/offsets",
    );
    let mut v = base();
    v["dynamics"] = json!({"a": [[0, 0, 0], [0, 0, 0]]});
    assert_error(v, ErrorCode::DimensionMismatch, "/dynamics/a/0");
    let mut v = base();
    v["segments"].as_array_mut().unwrap().pop();
    assert_error(v, ErrorCode::CountMismatch, "/segments");
}

#[test]
fn polygon_defects() {
    let mut v = base();
    v["cells"][0]["vertices"] = json!([[0, 0], [4, 0], [2, 1], [4, 2], [0, 2]]);
    assert_error(v, ErrorCode::NonConvex, "/cells/0/vertices/2");
    let mut v = base();
    v["cells"][0]["vertices"] = json!([[0, 0], [4, 2], [4, 0], [0, 2]]);
    assert_error(v, ErrorCode::SelfIntersecting, "/cells/0/vertices/2");
    let mut v = base();
    v["cells"][0]["vertices"] = json!([[0, 0], [4, 0], [4, 2], [4, 0], [0, 2]]);
    assert_error(v, ErrorCode::RepeatedVertex, "/cells/0/vertices/3");
    let mut v = base();
    v["cells"][0]["vertices"] = json!([[0, 0], [2, 0], [4, 0], [4, 2], [0, 2]]);
    assert_error(v, ErrorCode::Degenerate, "/cells/0/vertices/1");
    let mut v = base();
    v["cells"][0]["vertices"] = json!([[0, 0], [4, 0]]);
    assert_error(v, ErrorCode::TooSmall, "/cells/0/vertices");
}

#[test]
fn halfspace_cells_empty_unbounded_flat() {
    let mut v = base();
    v["cells"][1]["halfspaces"]["offsets"] = json!([2, 2, -3, 0]); // x ≤ 2 and x ≥ 3
    assert_error(v, ErrorCode::EmptyCell, "/cells/1");
    let mut v = base();
    v["cells"][1]["halfspaces"] =
        json!({"normals": [[0, 1], [-1, 0], [0, -1]], "offsets": [2, -3, 0]});
    assert_error(v, ErrorCode::UnboundedCell, "/cells/1");
    let mut v = base();
    v["cells"][1]["halfspaces"]["offsets"] = json!([6, 0, -3, 0]); // 0 ≤ y ≤ 0
    assert_error(v, ErrorCode::EmptyCell, "/cells/1");
    let mut v = base();
    v["cells"][1]["halfspaces"]["normals"][1] = json!([0, 0]);
    assert_error(v, ErrorCode::ZeroNormal, "/cells/1/halfspaces/normals/1");
    // shrunk away by the clearance
    let mut v = base();
    v["parameters"] = json!({"clearance": 1.0});
    assert_error(v, ErrorCode::EmptyCell, "/cells/0");
    let mut v = base();
    v["cells"][0] = json!({});
    assert_error(v, ErrorCode::AmbiguousCell, "/cells/0");
}

#[test]
fn b_without_full_row_rank_says_every_direction_must_be_actuated() {
    let mut v = base();
    v["dynamics"] = json!({"a": [[0, 1], [0, 0]], "b": [[0], [1]]});
    let doc: ScenarioDoc = serde_json::from_value(v).unwrap();
    let errs = validate_scenario(&doc, &Limits::default(), "")
        .unwrap_err()
        .into_errors();
    let e = errs
        .iter()
        .find(|e| e.code == ErrorCode::NotFullyActuated)
        .expect("rank error");
    assert_eq!(e.pointer, "/dynamics/b");
    assert!(
        e.message.contains("rank 1") && e.message.contains("actuated"),
        "{}",
        e.message
    );
}

#[test]
fn control_point_outside_its_shrunk_cell_says_by_how_much() {
    let mut v = base();
    v["segments"][0]["control_points"][1] = json!([1.5, 2.04]);
    let doc: ScenarioDoc = serde_json::from_value(v).unwrap();
    let errs = validate_scenario(&doc, &Limits::default(), "")
        .unwrap_err()
        .into_errors();
    assert_eq!(errs.len(), 1, "{errs:?}");
    assert_eq!(
        (errs[0].code, errs[0].pointer.as_str()),
        (ErrorCode::OutsideCell, "/segments/0/control_points/1")
    );
    assert!(
        errs[0].message.contains("0.040 m outside cell 0"),
        "{}",
        errs[0].message
    );
    // inside the cell but not inside the cell shrunk by the clearance
    let mut v = base();
    v["parameters"] = json!({"clearance": 0.55});
    assert_error(v, ErrorCode::OutsideCell, "/segments/0/control_points/0");
}

#[test]
fn switching_point_outside_the_next_cell() {
    let mut v = base();
    v["segments"][0]["control_points"][3] = json!([2.5, 1.0]);
    v["segments"][1]["control_points"][0] = json!([2.5, 1.0]);
    let errs = errors_of(v);
    assert!(
        errs.contains(&(
            ErrorCode::SwitchingPointOutside,
            "/segments/0/control_points/3".into()
        )),
        "{errs:?}"
    );
    // and the next segment's first point lies outside its own cell too
    assert!(
        errs.contains(&(
            ErrorCode::OutsideCell,
            "/segments/1/control_points/0".into()
        )),
        "{errs:?}"
    );
}

#[test]
fn discontinuous_segments() {
    let mut v = base();
    v["segments"][1]["control_points"][0] = json!([3.6, 1.0]);
    assert_error(v, ErrorCode::Discontinuous, "/segments/1/control_points/0");
}

#[test]
fn non_positive_durations_and_negative_parameters() {
    let mut v = base();
    v["segments"][1]["duration"] = json!(0.0);
    assert_error(v, ErrorCode::NonPositive, "/segments/1/duration");
    for (name, code) in [
        ("clearance", ErrorCode::Negative),
        ("disturbance_bound", ErrorCode::Negative),
        ("max_gain", ErrorCode::NonPositive),
        ("barrier_rate", ErrorCode::NonPositive),
        ("max_input", ErrorCode::NonPositive),
    ] {
        let mut v = base();
        v["parameters"] = json!({ name: -1.0 });
        assert_error(v, code, &format!("/parameters/{name}"));
    }
}

#[test]
fn sizes_over_the_limits() {
    let limits = Limits {
        max_cells: 1,
        max_walls_per_cell: 3,
        max_degree: 2,
        max_dimension: 1,
        ..Limits::default()
    };
    let errs = errors_with(base(), &limits);
    assert!(
        errs.contains(&(ErrorCode::TooLarge, "/cells".into())),
        "{errs:?}"
    );
    let limits = Limits {
        max_walls_per_cell: 3,
        ..Limits::default()
    };
    let errs = errors_with(base(), &limits);
    assert!(
        errs.contains(&(ErrorCode::TooLarge, "/cells/0/vertices".into())),
        "{errs:?}"
    );
    assert!(
        errs.contains(&(ErrorCode::TooLarge, "/cells/1/halfspaces/normals".into())),
        "{errs:?}"
    );
    let limits = Limits {
        max_degree: 2,
        ..Limits::default()
    };
    let errs = errors_with(base(), &limits);
    assert!(
        errs.contains(&(ErrorCode::TooLarge, "/segments/0/control_points".into())),
        "{errs:?}"
    );
    let limits = Limits {
        max_dimension: 1,
        ..Limits::default()
    };
    assert!(errors_with(base(), &limits).contains(&(ErrorCode::TooLarge, "/cells".into())));
    // the default limits: degree 16 is refused
    let mut v = base();
    v["segments"][0]["control_points"] = json!(vec![[1.0, 1.0]; 17]);
    assert_error(v, ErrorCode::TooLarge, "/segments/0/control_points");
}

#[test]
fn all_errors_of_a_document_are_reported_together() {
    let mut v = base();
    v["segments"][0]["duration"] = json!(-1.0);
    v["segments"][1]["control_points"][2] = json!([9.0, 1.0]);
    v["parameters"] = json!({"barrier_rate": 0});
    v["cells"][0]["vertices"] = json!([[0, 0], [4, 0], [4, 2], [4, 0], [0, 2]]);
    let errs = errors_of(v);
    let pointers: Vec<&str> = errs.iter().map(|(_, p)| p.as_str()).collect();
    for want in [
        "/segments/0/duration",
        "/segments/1/control_points/2",
        "/parameters/barrier_rate",
        "/cells/0/vertices/3",
    ] {
        assert!(pointers.contains(&want), "{want} missing from {pointers:?}");
    }
}

#[test]
fn unknown_fields_are_refused_not_dropped() {
    let mut v = base();
    v["parameters"] = json!({"max_gian": 5});
    assert!(serde_json::from_value::<ScenarioDoc>(v).is_err());
}

#[test]
fn the_id_ignores_key_order_negative_zero_and_written_defaults() {
    let id = |v: Value| {
        let doc: ScenarioDoc = serde_json::from_value(v).unwrap();
        validate_scenario(&doc, &Limits::default(), "")
            .unwrap()
            .id()
            .to_string()
    };
    let a = id(base());
    let text = r#"{"segments": [
            {"duration": 4.0, "control_points": [[0.5, 0.6], [1.5, 1.5], [2.5, 0.5], [3.5, 1.0]]},
            {"duration": 4, "control_points": [[3.5, 1.0], [4.5, 1.5], [5.0, 1.0], [5.5, 1.0]]}],
        "parameters": {"max_gain": 10, "barrier_rate": 20.0, "clearance": -0.0, "disturbance_bound": 0},
        "dynamics": {"a": [[0, -0.0], [0, 0]], "b": [[1, 0], [0, 1]]},
        "cells": [{"vertices": [[-0.0, 0], [4, 0], [4, 2], [0, 2]]},
            {"halfspaces": {"offsets": [6, 2, -3, 0], "normals": [[1, 0], [0, 1], [-1, 0], [0, -1]]}}]}"#;
    assert_eq!(a, id(serde_json::from_str(text).unwrap()));
    let mut changed = base();
    changed["segments"][0]["duration"] = json!(4.5);
    assert_ne!(a, id(changed));
    assert_eq!(a.len(), 64);
}
