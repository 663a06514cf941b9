//! Documents read exactly as their OpenAPI schema says, and numbers in their documented ranges:
//! objects only as objects, no unknown field in any object or variant, integers as JSON has them
//! (`3.0` is 3), every size limit and range in the schema, every number from outside checked
//! before it can overflow downstream (a 422 with its pointer, never a 500), headings reduced.

use std::collections::BTreeSet;
use std::fmt::Debug;

use serde::de::DeserializeOwned;
use serde_json::{json, Value};

use crate::helpers::{example, problem_of, spawn};
use crate::rollouts::{run, with_rollout};
use splinetrack_core::error::ErrorCode;
use splinetrack_core::Limits;
use splinetrack_documents::{
    parse_document, validate_plan_request, validate_rollout, validate_scenario,
    DecomposeRequestDoc, FleetPlanRequestDoc, ParseFailureKind, PlanRequestDoc, RolloutDoc,
    RolloutRequestDoc, ScenarioDoc, MAX_COORDINATE, MAX_DURATION, MAX_MAGNITUDE, MIN_DURATION,
    MIN_LENGTH, MIN_MAGNITUDE, MIN_PLAN_SPEED,
};

fn openapi() -> Value {
    let path = format!("{}/openapi/openapi.json", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

// ---- the walk: every object of every request document, found through the schema

/// A JSON pointer into the OpenAPI document (`#/components/schemas/…`) as a path in it.
fn at<'a>(doc: &'a Value, loc: &str) -> &'a Value {
    doc.pointer(loc.trim_start_matches('#'))
        .unwrap_or_else(|| panic!("no schema at {loc}"))
}

/// The schema at `loc`, through `$ref`s, and its location.
fn resolve(doc: &Value, loc: &str) -> String {
    let mut loc = loc.to_string();
    while let Some(r) = at(doc, &loc).get("$ref").and_then(Value::as_str) {
        loc = r.to_string();
    }
    loc
}

fn types(s: &Value) -> Vec<&str> {
    match &s["type"] {
        Value::String(t) => vec![t.as_str()],
        Value::Array(ts) => ts.iter().filter_map(Value::as_str).collect(),
        _ => Vec::new(),
    }
}

fn is_object_schema(s: &Value) -> bool {
    types(s).contains(&"object") || s.get("properties").is_some()
}

/// Whether `v` is, at first sight, of the schema at `loc` (the type, the required and allowed
/// members, and the members that are string enums: enough to choose a `oneOf` variant).
fn matches(doc: &Value, loc: &str, v: &Value) -> bool {
    let loc = resolve(doc, loc);
    let s = at(doc, &loc);
    if let Some(variants) = s.get("oneOf").and_then(Value::as_array) {
        return (0..variants.len()).any(|i| matches(doc, &format!("{loc}/oneOf/{i}"), v));
    }
    let ts = types(s);
    let ok = match v {
        Value::Null => ts.contains(&"null"),
        Value::Bool(_) => ts.contains(&"boolean"),
        Value::Number(_) => ts.contains(&"number") || ts.contains(&"integer"),
        Value::String(_) => ts.contains(&"string"),
        Value::Array(_) => ts.contains(&"array"),
        Value::Object(_) => is_object_schema(s),
    };
    if !ok {
        return false;
    }
    if let (Value::Object(m), Some(props)) = (v, s.get("properties").and_then(Value::as_object)) {
        let required = s["required"].as_array().cloned().unwrap_or_default();
        if !required.iter().all(|k| m.contains_key(k.as_str().unwrap())) {
            return false;
        }
        for (k, value) in m {
            let Some(p) = props.get(k) else { return false };
            if let Some(allowed) = p.get("enum").and_then(Value::as_array) {
                if !allowed.contains(value) {
                    return false;
                }
            }
        }
    }
    true
}

/// What the walk found in a document: its closed objects, integers and the object schemas seen.
#[derive(Default)]
struct Found {
    objects: Vec<String>,
    integers: Vec<String>,
    schemas: BTreeSet<String>,
}

fn walk(doc: &Value, loc: &str, v: &Value, pointer: &str, found: &mut Found) {
    let loc = resolve(doc, loc);
    let s = at(doc, &loc);
    if let Some(variants) = s.get("oneOf").and_then(Value::as_array) {
        let i = (0..variants.len())
            .find(|i| matches(doc, &format!("{loc}/oneOf/{i}"), v))
            .unwrap_or_else(|| panic!("{pointer} = {v} is none of the variants of {loc}"));
        return walk(doc, &format!("{loc}/oneOf/{i}"), v, pointer, found);
    }
    match v {
        Value::Object(m) => {
            if s.get("properties").is_none() {
                return; // a free-form object (a GeoJSON feature's `properties`)
            }
            found.schemas.insert(loc.clone());
            found.objects.push(pointer.to_string());
            for (k, value) in m {
                walk(
                    doc,
                    &format!("{loc}/properties/{k}"),
                    value,
                    &format!("{pointer}/{k}"),
                    found,
                );
            }
        }
        Value::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                walk(
                    doc,
                    &format!("{loc}/items"),
                    item,
                    &format!("{pointer}/{i}"),
                    found,
                );
            }
        }
        Value::Number(_) if types(s).contains(&"integer") => {
            found.integers.push(pointer.to_string());
        }
        _ => {}
    }
}

/// Every object schema with named members reachable from `loc`; each must be closed
/// (`additionalProperties: false`).
fn reachable(doc: &Value, loc: &str, seen: &mut BTreeSet<String>, objects: &mut BTreeSet<String>) {
    let loc = resolve(doc, loc);
    if !seen.insert(loc.clone()) {
        return;
    }
    let s = at(doc, &loc);
    if let Some(variants) = s.get("oneOf").and_then(Value::as_array) {
        for i in 0..variants.len() {
            reachable(doc, &format!("{loc}/oneOf/{i}"), seen, objects);
        }
    }
    if let Some(props) = s.get("properties").and_then(Value::as_object) {
        assert_eq!(
            s["additionalProperties"],
            json!(false),
            "{loc} does not refuse unknown members"
        );
        objects.insert(loc.clone());
        for k in props.keys() {
            reachable(doc, &format!("{loc}/properties/{k}"), seen, objects);
        }
    }
    if s.get("items").is_some() {
        reachable(doc, &format!("{loc}/items"), seen, objects);
    }
}

/// `v` with the value at `pointer` replaced by `f` of it.
fn with(v: &Value, pointer: &str, f: impl FnOnce(&Value) -> Value) -> Value {
    let mut out = v.clone();
    let slot = out.pointer_mut(pointer).unwrap();
    *slot = f(slot);
    out
}

fn refused<T: DeserializeOwned + Debug>(v: &Value, pointer: &str, what: &str) {
    match parse_document::<T>(v.to_string().as_bytes()) {
        Ok(t) => panic!("{what} was accepted: {v}\nread as {t:?}"),
        Err(f) => {
            assert_eq!(f.kind, ParseFailureKind::SchemaMismatch, "{what}: {f:?}");
            assert_eq!(f.pointer, pointer, "{what}: {f:?}");
        }
    }
}

/// Walks `docs` (documents of type `T`, the request body `schema`) and breaks each of their
/// objects and integers in turn: every object given as the array of its values, or with an
/// unknown member, is refused at its pointer; every integer written `k.0` reads as `k`, and
/// written `k.5` is refused at its pointer. Returns the object schemas seen.
fn break_each<T: DeserializeOwned + PartialEq + Debug>(
    doc: &Value,
    schema: &str,
    docs: &[Value],
) -> BTreeSet<String> {
    let mut seen = BTreeSet::new();
    for v in docs {
        let original: T = parse_document(v.to_string().as_bytes())
            .unwrap_or_else(|e| panic!("{schema}: the test document {v} parses: {e:?}"));
        let mut found = Found::default();
        walk(
            doc,
            &format!("#/components/schemas/{schema}"),
            v,
            "",
            &mut found,
        );
        for p in &found.objects {
            let as_array = with(v, p, |o| {
                Value::Array(o.as_object().unwrap().values().cloned().collect())
            });
            refused::<T>(
                &as_array,
                p,
                &format!("{schema}: the object at `{p}` as an array"),
            );
            let extended = with(v, p, |o| {
                let mut o = o.clone();
                o["zz_unknown"] = json!(1);
                o
            });
            refused::<T>(
                &extended,
                &format!("{p}/zz_unknown"),
                &format!("{schema}: an unknown member of the object at `{p}`"),
            );
        }
        for p in &found.integers {
            let k = v.pointer(p).unwrap().as_u64().unwrap();
            let float = with(v, p, |_| json!(k as f64));
            assert!(float.to_string().contains(".0"), "{float}");
            let read: T = parse_document(float.to_string().as_bytes())
                .unwrap_or_else(|e| panic!("{schema}: `{p}` written {}.0: {e:?}", k));
            assert_eq!(read, original, "{schema}: `{p}` written {k}.0");
            let fraction = with(v, p, |_| json!(k as f64 + 0.5));
            refused::<T>(&fraction, p, &format!("{schema}: `{p}` written {k}.5"));
        }
        seen.extend(found.schemas);
    }
    seen
}

/// Documents of every request type, between them holding every object of the schema (every
/// variant of every tagged type) and every integer field. Only their shape matters here.
fn documents() -> Vec<(&'static str, Vec<Value>)> {
    let parameters = json!({"max_gain": 10, "barrier_rate": 20, "clearance": 0.1,
        "disturbance_bound": 0.1, "max_input": 6, "max_speed": 2, "certificate": "tube",
        "tube_radius": 0.1});
    let mut scenario = example("two-cells.json");
    scenario["dynamics"] = json!({"a": [[0, 0], [0, 0]], "b": [[1, 0], [0, 1]]});
    scenario["parameters"] = parameters.clone();
    let rollouts = vec![
        json!({"agents": [{"start": [0.5, 0.6], "cell": 1, "heading": 1.0}],
               "random_agents": {"count": 2, "seed": 3, "region": "cells"},
               "dt": 0.01, "horizon": 5, "sample_every": 10,
               "noise": {"kind": "gaussian", "std": 0.1, "seed": 7},
               "model": {"kind": "unicycle", "lookahead": 0.2, "max_speed": 1, "max_turn_rate": 5}}),
        json!({"noise": {"kind": "uniform", "bound": 0.1, "seed": 7}, "model": {"kind": "integrator"}}),
        json!({"noise": {"std": 0.1, "seed": 2}}),
        json!({"agents": [{"start": [0.5, 0.6], "pushes": [{"t": 1, "by": [0.1, 0]}]}],
               "control_period": 0.02, "latency": 0.01,
               "rate_schedule": [{"t": 1, "rate": 0}, {"t": 2, "rate": 1}],
               "governor": {"slow_from": 0.5}}),
    ];
    let ring = json!([[0, 0], [10, 0], [10, 4], [0, 4], [0, 0]]);
    let hole = json!([[4, 1], [6, 1], [6, 2], [4, 2]]);
    let bbox = json!([0, 0, 10, 4]);
    let maps = [
        json!({"type": "Polygon", "coordinates": [ring, hole], "bbox": bbox}),
        json!({"type": "MultiPolygon", "coordinates": [[ring], [hole]], "bbox": bbox}),
        json!({"type": "Feature", "id": 7, "bbox": bbox, "properties": {"name": "hall"},
               "geometry": {"type": "Polygon", "coordinates": [ring], "bbox": bbox}}),
        json!({"type": "Feature", "id": "a", "properties": null,
               "geometry": {"type": "MultiPolygon", "coordinates": [[ring]], "bbox": bbox}}),
        json!({"boundary": ring, "holes": [hole], "frame": "hall"}),
        json!({"occupancy_grid": {"image": "UDUKMyAzCjI1NQr+/v7+/v7+/v4=", "resolution": 0.5, "origin": [0, 0, 0],
               "negate": false, "occupied_thresh": 0.65, "free_thresh": 0.196, "mode": "trinary",
               "tolerance": 0.5, "min_area": 0}, "frame": "hall"}),
        json!({"mapf": {"text": "type octile\nheight 4\nwidth 10\nmap\n..........\n..........\n..........\n..........\n",
                        "cell_size": 1.0, "tolerance": 0, "min_area": 0}, "frame": "hall"}),
    ];
    let plan = |space: (&str, Value)| {
        let mut p = json!({"start": [1, 1], "goal": [9, 3], "speed": 1,
            "dynamics": {"a": [[0, 0], [0, 0]], "b": [[1, 0], [0, 1]]}, "parameters": parameters});
        p[space.0] = space.1;
        p
    };
    vec![
        ("ScenarioDoc", vec![scenario.clone()]),
        ("RolloutDoc", rollouts.clone()),
        (
            "RolloutRequestDoc",
            rollouts
                .iter()
                .map(|r| json!({"scenario": scenario, "rollout": r}))
                .collect(),
        ),
        (
            "DecomposeRequestDoc",
            maps.iter().map(|m| json!({ "map": m })).collect(),
        ),
        (
            "PlanRequestDoc",
            vec![
                plan(("map", maps[4].clone())),
                plan(("cells", scenario["cells"].clone())),
            ],
        ),
        (
            "FleetPlanRequestDoc",
            vec![
                json!({"map": maps[4], "speed": 1, "parameters": parameters,
                       "dynamics": {"a": [[0, 0], [0, 0]], "b": [[1, 0], [0, 1]]},
                       "robots": [{"id": "a", "start": [1, 1], "goal": [9, 3], "speed": 0.5,
                                   "parameters": parameters}]}),
                json!({"cells": scenario["cells"], "speed": 1,
                       "robots": [{"id": "a", "start": [1, 1], "goal": [9, 3]}]}),
            ],
        ),
        (
            "FleetRolloutRequestDoc",
            vec![json!({
                "fleet": fleet_answer_with_every_member(),
                "rollout": {"model": {"kind": "unicycle", "lookahead": 0.2, "max_speed": 2,
                                      "max_turn_rate": 3},
                            "noise": {"kind": "uniform", "bound": 0.05, "seed": 1},
                            "dt": 0.01, "horizon": 40, "start": "tube", "seed": 2,
                            "sample_every": 10}
            })],
        ),
    ]
}

/// The fleet example's answer, with the members its plans could have and do not: a map's notes
/// (a merge, an occupancy grid's, with an ignored and a removed region, the extent and a warning)
/// and a cell's diagnosis.
fn fleet_answer_with_every_member() -> Value {
    let mut fleet = crate::helpers::cli_json(&["fleet", "examples/fleet-crossing.json"]);
    let region = json!({"cells": 3, "area": 0.75, "at": [1, 1]});
    let plan = &mut fleet["robots"][0]["plan"];
    plan["adjustments"] = json!([{"cell": 0, "kind": "slowed", "detail": "duration 1 s → 2 s"}]);
    plan["map"] = json!({
        "frame": "hall",
        "merged": [{"into": "hole", "rings": ["/map/holes/0", "/map/holes/1"]}],
        "grid": {"width": 40, "height": 16, "traced_vertices": 8, "vertices": 8,
                 "simplified": true, "tolerance": 0.25, "separated_cells": 0,
                 "ignored": [region], "ignored_count": 1, "removed": [region],
                 "removed_count": 1,
                 "merged": [{"into": "hole", "obstacles": 2, "at": [[1, 1], [2, 1]]}],
                 "merged_count": 1, "resolution": 0.25},
        "extent": {"min": [0, 0], "max": [10, 4], "width": 10, "height": 4},
        "free_area": 38.0,
        "warnings": [{"code": "ignored_regions", "message": "1 free region(s) … were ignored"}]
    });
    plan["result"]["cells"][0]["diagnosis"] = json!({
        "message": "slow down", "blocking": ["max_speed"], "required_max_gain": null,
        "shortest_duration": 5.0
    });
    fleet
}

#[test]
fn every_object_of_every_request_is_an_object_with_known_members_and_integers_are_json_integers() {
    let doc = openapi();
    // the request bodies of the operations, and every object schema they reach
    let mut bodies = BTreeSet::new();
    for (_, item) in doc["paths"].as_object().unwrap() {
        for (_, op) in item.as_object().unwrap() {
            if let Some(r) =
                op["requestBody"]["content"]["application/json"]["schema"]["$ref"].as_str()
            {
                bodies.insert(r.trim_start_matches("#/components/schemas/").to_string());
            }
        }
    }
    // `POST /v1/plot` takes any of five request documents (its schema is their `oneOf`): they
    // are walked as themselves
    let plot: BTreeSet<String> = doc["components"]["schemas"]["PlotRequestDoc"]["oneOf"]
        .as_array()
        .expect("the plot request is a oneOf")
        .iter()
        .map(|r| {
            r["$ref"]
                .as_str()
                .unwrap()
                .trim_start_matches("#/components/schemas/")
                .to_string()
        })
        .collect();
    assert!(plot.is_subset(&bodies) && plot.len() == 5, "{plot:?}");
    assert!(bodies.remove("PlotRequestDoc"));
    let docs = documents();
    let covered: BTreeSet<String> = docs.iter().map(|(n, _)| n.to_string()).collect();
    assert_eq!(bodies, covered, "a request body without test documents");
    let (mut reach, mut objects) = (BTreeSet::new(), BTreeSet::new());
    for b in &bodies {
        reachable(
            &doc,
            &format!("#/components/schemas/{b}"),
            &mut reach,
            &mut objects,
        );
    }
    let mut seen = BTreeSet::new();
    for (schema, vs) in &docs {
        seen.extend(match *schema {
            "ScenarioDoc" => break_each::<ScenarioDoc>(&doc, schema, vs),
            "RolloutDoc" => break_each::<RolloutDoc>(&doc, schema, vs),
            "RolloutRequestDoc" => break_each::<RolloutRequestDoc>(&doc, schema, vs),
            "DecomposeRequestDoc" => break_each::<DecomposeRequestDoc>(&doc, schema, vs),
            "PlanRequestDoc" => break_each::<PlanRequestDoc>(&doc, schema, vs),
            "FleetPlanRequestDoc" => break_each::<FleetPlanRequestDoc>(&doc, schema, vs),
            "FleetRolloutRequestDoc" => {
                break_each::<splinetrack_documents::FleetRolloutRequestDoc>(&doc, schema, vs)
            }
            other => panic!("no Rust type for {other}"),
        });
    }
    let missed: Vec<_> = objects.difference(&seen).collect();
    assert!(
        missed.is_empty(),
        "object schemas no test document holds: {missed:?}"
    );
    assert!(objects.len() >= 20, "{objects:?}");
}

// ---- the findings, one by one

#[tokio::test]
async fn an_object_given_as_an_array_is_refused_at_its_pointer() {
    let app = spawn().await;
    let mut doc = example("worked-example-1.json");
    doc["parameters"] = json!([100]);
    let (status, code, pointers, p) = problem_of(app.post("/v1/scenarios", &doc).await).await;
    assert_eq!((status, code.as_str()), (400, "schema_mismatch"), "{p}");
    assert_eq!(pointers, ["/parameters"], "{p}");
    let id = {
        let r = app
            .post("/v1/scenarios", &example("worked-example-1.json"))
            .await;
        let v: Value = r.json().await.unwrap();
        v["id"].as_str().unwrap().to_string()
    };
    let (status, code, pointers, p) = problem_of(
        app.post(&format!("/v1/scenarios/{id}/rollouts"), &json!([]))
            .await,
    )
    .await;
    assert_eq!((status, code.as_str()), (400, "schema_mismatch"), "{p}");
    assert_eq!(pointers, [""], "{p}");
    // an enum is a string, not the object serde would take for its variant
    doc["parameters"] = json!({"certificate": {"cell": null}});
    let (status, _, pointers, p) = problem_of(app.post("/v1/scenarios", &doc).await).await;
    assert_eq!(status, 400, "{p}");
    assert_eq!(pointers, ["/parameters/certificate"], "{p}");
}

#[test]
fn unknown_members_of_tagged_objects_are_refused() {
    let cells = example("worked-example-1.json");
    let parse = |rollout: Value| {
        let body = json!({"scenario": cells, "rollout": rollout}).to_string();
        parse_document::<RolloutRequestDoc>(body.as_bytes())
    };
    for (model, pointer) in [
        (
            json!({"kind": "integrator", "extra": 1}),
            "/rollout/model/extra",
        ),
        (
            json!({"kind": "unicycle", "lookahead": 0.2, "extra": 1}),
            "/rollout/model/extra",
        ),
        (
            json!({"kind": "integrator", "lookahead": 0.2}),
            "/rollout/model",
        ),
        (json!({"kind": "unicycle"}), "/rollout/model"),
        (json!(["unicycle", 0.2]), "/rollout/model"),
        // a member of the other kind is refused even as `null`
        (
            json!({"kind": "integrator", "lookahead": null}),
            "/rollout/model",
        ),
    ] {
        let f = parse(json!({"model": model})).expect_err(&model.to_string());
        assert_eq!(f.kind, ParseFailureKind::SchemaMismatch, "{model}");
        assert_eq!(f.pointer, pointer, "{model}: {f:?}");
    }
    for noise in [
        json!({"std": 0.1, "bound": null}),
        json!({"kind": "uniform", "bound": 0.1, "std": null}),
        json!({"kind": "uniform", "bound": null}),
    ] {
        let f = parse(json!({"noise": noise})).expect_err(&noise.to_string());
        assert_eq!(f.kind, ParseFailureKind::SchemaMismatch, "{noise}");
        assert_eq!(f.pointer, "/rollout/noise", "{noise}: {f:?}");
    }
    // `null` is the default, for `kind` as for every optional member
    parse(
        json!({"noise": {"kind": null, "std": 0.1}, "model": {"kind": "unicycle",
        "lookahead": 0.2, "max_speed": null}}),
    )
    .unwrap();
    let map =
        |m: Value| parse_document::<DecomposeRequestDoc>(json!({"map": m}).to_string().as_bytes());
    let ring = json!([[0, 0], [4, 0], [4, 2]]);
    for (m, pointer) in [
        (
            json!({"type": "Polygon", "coordinates": [ring], "name": "x"}),
            "/map/name",
        ),
        (
            json!({"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [ring], "crs": 1}}),
            "/map/geometry/crs",
        ),
        (
            json!({"type": "Polygon", "coordinates": [ring], "holes": []}),
            "/map",
        ),
        (json!({"boundary": ring, "properties": {}}), "/map"),
    ] {
        let f = map(m.clone()).expect_err(&m.to_string());
        assert_eq!(
            (f.kind, f.pointer.as_str()),
            (ParseFailureKind::SchemaMismatch, pointer),
            "{m}: {f:?}"
        );
    }
    // the members RFC 7946 gives a Feature are allowed (and ignored)
    map(
        json!({"type": "Feature", "id": 1, "bbox": [0, 0, 4, 2], "properties": {"a": [1]},
               "geometry": {"type": "Polygon", "coordinates": [ring]}}),
    )
    .unwrap();
}

#[test]
fn integral_floats_are_integers_and_fractions_are_refused_at_their_pointer() {
    let cells = example("two-cells.json");
    let rollout = json!({"agents": [{"start": [0.5, 0.6], "cell": 0.0}],
                         "random_agents": {"count": 2.0, "seed": 1e3},
                         "noise": {"std": 0.1, "seed": 7.0}, "sample_every": 10.0});
    let body = json!({"scenario": cells, "rollout": rollout}).to_string();
    let doc = parse_document::<RolloutRequestDoc>(body.as_bytes()).unwrap();
    assert_eq!(doc.rollout.agents[0].cell, Some(0));
    assert_eq!(doc.rollout.random_agents.as_ref().unwrap().count, 2);
    assert_eq!(doc.rollout.random_agents.as_ref().unwrap().seed, 1000);
    assert_eq!(doc.rollout.sample_every, Some(10));
    for (field, value, pointer) in [
        ("/rollout/sample_every", json!(2.5), "/rollout/sample_every"),
        (
            "/rollout/agents/0/cell",
            json!(0.5),
            "/rollout/agents/0/cell",
        ),
        (
            "/rollout/random_agents/count",
            json!(-1.0),
            "/rollout/random_agents/count",
        ),
        ("/rollout/noise/seed", json!(1e20), "/rollout/noise/seed"),
    ] {
        let mut v = json!({"scenario": cells, "rollout": rollout});
        *v.pointer_mut(field).unwrap() = value.clone();
        let f = parse_document::<RolloutRequestDoc>(v.to_string().as_bytes())
            .expect_err(&format!("{field} = {value}"));
        assert_eq!(
            (f.kind, f.pointer.as_str()),
            (ParseFailureKind::SchemaMismatch, pointer),
            "{f:?}"
        );
    }
}

#[test]
fn the_schema_carries_the_limits_and_ranges() {
    let doc = openapi();
    let s = &doc["components"]["schemas"];
    let l = Limits::default();
    let n = |v: usize| json!(v);
    for (pointer, want) in [
        ("/ScenarioDoc/properties/cells/minItems", n(1)),
        ("/ScenarioDoc/properties/cells/maxItems", n(l.max_cells)),
        ("/ScenarioDoc/properties/segments/minItems", n(1)),
        ("/ScenarioDoc/properties/segments/maxItems", n(l.max_cells)),
        ("/PlanRequestDoc/properties/cells/maxItems", n(l.max_cells)),
        (
            "/FleetPlanRequestDoc/properties/cells/maxItems",
            n(l.max_cells),
        ),
        (
            "/FleetPlanRequestDoc/properties/robots/maxItems",
            n(l.max_fleet_robots),
        ),
        ("/Vertices/minItems", n(3)),
        ("/Vertices/maxItems", n(l.max_walls_per_cell)),
        ("/Normals/maxItems", n(l.max_walls_per_cell)),
        ("/Offsets/maxItems", n(l.max_walls_per_cell)),
        ("/Normals/items/maxItems", n(l.max_dimension)),
        ("/ControlPoints/minItems", n(2)),
        ("/ControlPoints/maxItems", n(l.max_degree + 1)),
        ("/Point/minItems", n(1)),
        ("/Point/maxItems", n(l.max_dimension)),
        ("/Position/minItems", n(2)),
        ("/Position/maxItems", n(2)),
        ("/MatrixA/maxItems", n(l.max_dimension)),
        ("/MatrixB/items/maxItems", n(l.max_inputs)),
        ("/Ring/maxItems", n(l.max_map_vertices)),
        ("/PolygonRings/maxItems", n(l.max_map_holes + 1)),
        ("/RingsDoc/properties/holes/maxItems", n(l.max_map_holes)),
        (
            "/GeometryDoc/oneOf/1/properties/coordinates/maxItems",
            n(l.max_map_polygons),
        ),
        ("/RolloutDoc/properties/agents/maxItems", n(l.max_agents)),
        ("/RandomAgentsDoc/properties/count/maximum", n(l.max_agents)),
        ("/AgentDoc/properties/cell/maximum", n(l.max_cells - 1)),
        ("/RolloutDoc/properties/sample_every/minimum", n(1)),
        ("/Coordinate/minimum", json!(-MAX_COORDINATE)),
        ("/Coordinate/maximum", json!(MAX_COORDINATE)),
        ("/Duration/minimum", json!(MIN_DURATION)),
        ("/Duration/maximum", json!(MAX_DURATION)),
        ("/Magnitude/minimum", json!(MIN_MAGNITUDE)),
        ("/Magnitude/maximum", json!(MAX_MAGNITUDE)),
        ("/MatrixEntry/maximum", json!(MAX_MAGNITUDE)),
        ("/NoiseSize/minimum", json!(0.0)),
        ("/NoiseSize/maximum", json!(MAX_MAGNITUDE)),
        ("/Length/minimum", json!(MIN_LENGTH)),
        ("/Length/maximum", json!(MAX_COORDINATE)),
        ("/Clearance/maximum", json!(MAX_COORDINATE)),
        ("/PlanSpeed/minimum", json!(MIN_PLAN_SPEED)),
        ("/PlanSpeed/maximum", json!(MAX_MAGNITUDE)),
    ] {
        let got = s
            .pointer(pointer)
            .unwrap_or_else(|| panic!("{pointer} missing"));
        let same = match (got.as_f64(), want.as_f64()) {
            (Some(a), Some(b)) => a == b,
            _ => got == &want,
        };
        assert!(same, "{pointer}: {got} in the schema, {want} in the code");
    }
    // the query of a picture
    let plot = &doc["paths"]["/v1/scenarios/{id}/plot.svg"]["get"]["parameters"];
    let param = |name: &str| {
        plot.as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == name)
            .unwrap()["schema"]
            .clone()
    };
    assert_eq!(param("agents")["maximum"], n(l.max_agents));
    assert_eq!(param("noise")["maximum"].as_f64(), Some(MAX_MAGNITUDE));
    assert_eq!(param("noise")["minimum"].as_f64(), Some(0.0));
    assert_eq!(param("seed")["maximum"], json!(u64::MAX));
    // every number of a request is bounded where the schema names its range
    for (pointer, component) in [
        ("/SegmentDoc/properties/duration/$ref", "Duration"),
        ("/PlanRequestDoc/properties/speed/$ref", "PlanSpeed"),
        ("/PlanRequestDoc/properties/start/$ref", "Position"),
        ("/AgentDoc/properties/start/$ref", "Point"),
        (
            "/ParametersDoc/properties/max_gain/oneOf/1/$ref",
            "Magnitude",
        ),
        (
            "/ParametersDoc/properties/tube_radius/oneOf/1/$ref",
            "Length",
        ),
        ("/RolloutDoc/properties/dt/oneOf/1/$ref", "Duration"),
        ("/ModelDoc/oneOf/1/properties/lookahead/$ref", "Length"),
        ("/NoiseDoc/oneOf/0/properties/std/$ref", "NoiseSize"),
    ] {
        assert_eq!(
            s.pointer(pointer),
            Some(&json!(format!("#/components/schemas/{component}"))),
            "{pointer}"
        );
    }
}

/// Each number out of its range: a 422 code at its pointer, in every document that has it.
#[test]
fn numbers_out_of_their_range_are_refused_at_their_pointer() {
    let limits = Limits::default();
    let scenario_errors = |v: &Value| {
        let doc: ScenarioDoc = serde_json::from_value(v.clone()).unwrap();
        crate::helpers::codes_and_pointers(validate_scenario(&doc, &limits, ""))
    };
    let base = example("two-cells.json");
    let oor = ErrorCode::OutOfRange;
    let cases: Vec<(&str, Value, &str, ErrorCode)> = vec![
        (
            "/segments/0/duration",
            json!(1e-308),
            "/segments/0/duration",
            oor,
        ),
        (
            "/segments/0/duration",
            json!(1e308),
            "/segments/0/duration",
            oor,
        ),
        (
            "/segments/0/duration",
            json!(0.0),
            "/segments/0/duration",
            ErrorCode::NonPositive,
        ),
        (
            "/segments/0/control_points/1/0",
            json!(1e308),
            "/segments/0/control_points/1/0",
            oor,
        ),
        (
            "/cells/0/vertices/2/1",
            json!(-1e308),
            "/cells/0/vertices/2/1",
            oor,
        ),
        (
            "/cells/1/halfspaces/offsets/0",
            json!(1e308),
            "/cells/1/halfspaces/offsets/0",
            oor,
        ),
        (
            "/cells/1/halfspaces/normals/0/0",
            json!(1e308),
            "/cells/1/halfspaces/normals/0/0",
            oor,
        ),
        (
            "/cells/1/halfspaces/normals/0",
            json!([1e-300, 0]),
            "/cells/1/halfspaces/normals/0",
            ErrorCode::ZeroNormal,
        ),
        (
            "/parameters",
            json!({"max_gain": 1e-308}),
            "/parameters/max_gain",
            oor,
        ),
        (
            "/parameters",
            json!({"max_gain": 1e308}),
            "/parameters/max_gain",
            oor,
        ),
        (
            "/parameters",
            json!({"barrier_rate": 1e7}),
            "/parameters/barrier_rate",
            oor,
        ),
        (
            "/parameters",
            json!({"clearance": 1e8}),
            "/parameters/clearance",
            oor,
        ),
        (
            "/parameters",
            json!({"clearance": -1.0}),
            "/parameters/clearance",
            ErrorCode::Negative,
        ),
        (
            "/parameters",
            json!({"disturbance_bound": 1e300}),
            "/parameters/disturbance_bound",
            oor,
        ),
        (
            "/parameters",
            json!({"max_input": 1e-300}),
            "/parameters/max_input",
            oor,
        ),
        (
            "/parameters",
            json!({"max_speed": 1e300}),
            "/parameters/max_speed",
            oor,
        ),
        (
            "/parameters",
            json!({"certificate": "tube", "tube_radius": 1e-300}),
            "/parameters/tube_radius",
            oor,
        ),
        (
            "/parameters",
            json!({"certificate": "tube", "tube_radius": 1e300}),
            "/parameters/tube_radius",
            oor,
        ),
        (
            "/dynamics",
            json!({"a": [[1e300, 0], [0, 0]]}),
            "/dynamics/a/0/0",
            oor,
        ),
        (
            "/dynamics",
            json!({"b": [[1e-300, 0], [0, 1e-300]]}),
            "/dynamics/b",
            oor,
        ),
        (
            "/dynamics",
            json!({"b": [[1e300, 0], [0, 1]]}),
            "/dynamics/b/0/0",
            oor,
        ),
    ];
    for (field, value, pointer, code) in cases {
        let mut v = base.clone();
        match v.pointer_mut(field) {
            Some(slot) => *slot = value.clone(),
            None => v[&field[1..]] = value.clone(),
        }
        let errs = scenario_errors(&v);
        assert!(
            errs.contains(&(code, pointer.to_string())),
            "{field} = {value}: expected {code} at {pointer}, got {errs:?}"
        );
        assert!(
            errs.iter().all(|(c, _)| *c != ErrorCode::TooLarge),
            "{errs:?}"
        );
    }
    // rollouts
    let scenario = crate::helpers::scenario_of(&base);
    let rollout_errors = |r: Value| {
        let doc: RolloutDoc = serde_json::from_value(r).unwrap();
        crate::helpers::codes_and_pointers(validate_rollout(&doc, &scenario, &limits, ""))
    };
    for (r, pointer) in [
        (json!({"dt": 1e-308}), "/dt"),
        (json!({"horizon": 1e308}), "/horizon"),
        (
            json!({"agents": [{"start": [1e308, 0]}]}),
            "/agents/0/start/0",
        ),
        (json!({"noise": {"std": 1e300}}), "/noise/std"),
        (
            json!({"noise": {"kind": "uniform", "bound": 1e300}}),
            "/noise/bound",
        ),
        (
            json!({"model": {"kind": "unicycle", "lookahead": 1e-300}}),
            "/model/lookahead",
        ),
        (
            json!({"model": {"kind": "unicycle", "lookahead": 0.2, "max_speed": 1e300}}),
            "/model/max_speed",
        ),
        (
            json!({"model": {"kind": "unicycle", "lookahead": 0.2, "max_turn_rate": 1e-300}}),
            "/model/max_turn_rate",
        ),
    ] {
        let errs = rollout_errors(r.clone());
        assert!(
            errs.contains(&(oor, pointer.to_string())),
            "{r}: expected out_of_range at {pointer}, got {errs:?}"
        );
    }
    // plans
    let plan_errors = |field: &str, value: Value| {
        let mut v = example("plan-corridor.json");
        *v.pointer_mut(field).unwrap() = value;
        let doc: PlanRequestDoc = serde_json::from_value(v).unwrap();
        crate::helpers::codes_and_pointers(validate_plan_request(&doc, &limits))
    };
    for (field, value, pointer) in [
        ("/speed", json!(1e-308), "/speed"),
        ("/speed", json!(1e308), "/speed"),
        ("/speed", json!(MIN_PLAN_SPEED / 2.0), "/speed"),
        ("/start/0", json!(1e308), "/start/0"),
        ("/goal/1", json!(-1e308), "/goal/1"),
        (
            "/map/coordinates/0/1/0",
            json!(1e308),
            "/map/coordinates/0/1/0",
        ),
    ] {
        let errs = plan_errors(field, value.clone());
        assert!(
            errs.contains(&(oor, pointer.to_string())),
            "{field} = {value}: expected out_of_range at {pointer}, got {errs:?}"
        );
    }
}

/// What used to be a 500 is a 422 with its pointer: a plan's speed that made an infinite
/// duration, and coordinates whose squares overflow (a panic in the SVD of a cell's vertices).
#[tokio::test]
async fn extreme_numbers_are_422_not_500() {
    let app = spawn().await;
    for speed in [1e-308, 1e308] {
        let mut plan = example("plan-corridor.json");
        plan["speed"] = json!(speed);
        let (status, code, pointers, p) = problem_of(app.post("/v1/plan", &plan).await).await;
        assert_eq!((status, code.as_str()), (422, "invalid_document"), "{p}");
        assert_eq!(pointers, ["/speed"], "{p}");
        assert_eq!(p["errors"][0]["code"], "out_of_range", "{p}");
    }
    let far =
        json!({"vertices": [[-1e308, -1e308], [1e308, -1e308], [1e308, 1e308], [-1e308, 1e308]]});
    let mut scenario = example("worked-example-1.json");
    scenario["cells"][0] = far.clone();
    let (status, _, pointers, p) = problem_of(app.post("/v1/scenarios", &scenario).await).await;
    assert_eq!(status, 422, "{p}");
    assert!(
        pointers.contains(&"/cells/0/vertices/0/0".to_string()),
        "{p}"
    );
    let mut plan = example("plan-corridor.json");
    plan.as_object_mut().unwrap().remove("map");
    plan["cells"] = json!([far]);
    let (status, _, pointers, p) = problem_of(app.post("/v1/plan", &plan).await).await;
    assert_eq!(status, 422, "{p}");
    assert!(
        pointers.contains(&"/cells/0/vertices/0/0".to_string()),
        "{p}"
    );
    crate::helpers::assert_statuses_declared(&app).await;
}

/// Documents at the edges of the ranges are computed: certified or not, never a server error.
#[tokio::test]
async fn documents_at_the_edges_of_the_ranges_are_answered() {
    let app = spawn().await;
    let cell = |x0: f64, y0: f64, s: f64, duration: f64, degree: usize| {
        let points: Vec<[f64; 2]> = (0..=degree)
            .map(|i| {
                let t = i as f64 / degree as f64;
                [
                    x0 + s * (0.5 + 3.0 * t),
                    y0 + s * (1.0 + 0.3 * (7.0 * t).sin()),
                ]
            })
            .collect();
        json!({"cells": [{"vertices": [[x0, y0], [x0 + 4.0 * s, y0], [x0 + 4.0 * s, y0 + 2.0 * s], [x0, y0 + 2.0 * s]]}],
               "segments": [{"control_points": points, "duration": duration}]})
    };
    let m = MAX_COORDINATE;
    let mut docs = vec![
        cell(m - 5.0, -m, 1.0, 4.0, 3),
        cell(-m, -m, 0.4 * m, 4.0, 3),
        cell(0.0, 0.0, 1.0, MIN_DURATION, 15),
        cell(0.0, 0.0, 1.0, MAX_DURATION, 15),
        cell(-m, -m, 0.4 * m, MIN_DURATION, 15),
    ];
    for (k, v) in [
        (
            "parameters",
            json!({"max_gain": MAX_MAGNITUDE, "barrier_rate": MAX_MAGNITUDE}),
        ),
        (
            "parameters",
            json!({"max_gain": MIN_MAGNITUDE, "barrier_rate": MIN_MAGNITUDE}),
        ),
        (
            "parameters",
            json!({"max_input": MIN_MAGNITUDE, "max_speed": MIN_MAGNITUDE, "disturbance_bound": MAX_MAGNITUDE}),
        ),
        (
            "parameters",
            json!({"certificate": "tube", "tube_radius": MIN_LENGTH, "disturbance_bound": MAX_MAGNITUDE}),
        ),
        (
            "dynamics",
            json!({"a": [[MAX_MAGNITUDE, -MAX_MAGNITUDE], [MAX_MAGNITUDE, MAX_MAGNITUDE]],
                            "b": [[MIN_MAGNITUDE, 0], [0, MIN_MAGNITUDE]]}),
        ),
    ] {
        let mut d = cell(0.0, 0.0, 1.0, 4.0, 3);
        d[k] = v;
        docs.push(d);
    }
    for d in docs {
        let r = app.post("/v1/scenarios", &d).await;
        let status = r.status().as_u16();
        let body: Value = r.json().await.unwrap();
        assert_eq!(status, 200, "{d}: {body}");
        let start = d["segments"][0]["control_points"][0].clone();
        let rollout = json!({"scenario": d, "rollout": {"agents": [{"start": start}], "horizon": 30,
            "noise": {"kind": "uniform", "bound": MAX_MAGNITUDE, "seed": 1}, "sample_every": 1000}});
        let r = app.post("/v1/rollouts", &rollout).await;
        let status = r.status().as_u16();
        assert!(
            status < 500,
            "{rollout}: {status} {}",
            r.text().await.unwrap()
        );
    }
    for speed in [MIN_PLAN_SPEED, MAX_MAGNITUDE] {
        let mut plan = example("plan-corridor.json");
        plan["speed"] = json!(speed);
        let r = app.post("/v1/plan", &plan).await;
        let (status, answer) = (r.status().as_u16(), r.json::<Value>().await.unwrap());
        assert_eq!(status, 200, "{speed}: {answer}");
        // what was planned is a scenario the service takes back
        let r = app.post("/v1/scenarios", &answer["scenario"]).await;
        assert_eq!(r.status().as_u16(), 200, "{speed}");
    }
}

/// A heading is reduced to one turn: 1e308 rad behaves as the angle it is (it used to stay
/// 1e308, to which no turn adds anything: the robot drove straight and collided).
#[test]
fn a_heading_behaves_as_its_angle() {
    use std::f64::consts::{PI, TAU};
    let h = 1e308_f64;
    let r = h.rem_euclid(TAU);
    let reduced = if r >= PI { r - TAU } else { r };
    let rollout = |heading: f64| {
        run(&with_rollout(
            json!({"scenario": example("worked-example-1.json")}),
            json!({"agents": [{"start": [0.5, 0.6], "heading": heading}],
                   "model": {"kind": "unicycle", "lookahead": 0.2}, "horizon": 10, "sample_every": 10}),
        ))
    };
    let (huge, small) = (rollout(h), rollout(reduced));
    assert_eq!(huge.agents[0].path, small.agents[0].path);
    assert!(
        !huge.agents[0].collided && huge.agents[0].arrived,
        "{:?}",
        huge.summary
    );
}

/// The query of a picture is checked even when it asks for no agent (a bad `noise` used to be
/// ignored, and answered with a picture).
#[tokio::test]
async fn a_picture_refuses_a_bad_noise_without_agents() {
    let app = spawn().await;
    let r = app
        .post("/v1/scenarios", &example("worked-example-1.json"))
        .await;
    let id = r.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();
    for noise in ["-1", "1e300"] {
        let r = app
            .get(&format!("/v1/scenarios/{id}/plot.svg?noise={noise}"))
            .await;
        let (status, code, pointers, p) = problem_of(r).await;
        assert_eq!((status, code.as_str()), (422, "invalid_document"), "{p}");
        assert_eq!(pointers, ["/noise"], "{p}");
    }
    let r = app
        .get(&format!("/v1/scenarios/{id}/plot.svg?noise=0.5"))
        .await;
    assert_eq!(r.status().as_u16(), 200);
}
