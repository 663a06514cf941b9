//! The examples of the OpenAPI document (src/http/examples.rs): each is a value of its schema's
//! Rust type, the requests are the files of `examples/`, and each answer is what the service
//! answers its request.

use std::collections::BTreeSet;

use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::Value;

use crate::helpers::{example, spawn};
use splinetrack::http::error::Problem;
use splinetrack::http::examples::{
    Examples, SAMPLE_EVERY, SOLVE_TIME_MS, TRAJECTORY_CSV_QUERY, TRAJECTORY_INVALID_QUERY,
    TRAJECTORY_TOO_LARGE_QUERY,
};
use splinetrack::http::openapi::document_json;
use splinetrack::http::routes::ops::{Health, Version};
use splinetrack_core::synthesis::{solve_scenario, SynthesisSettings};
use splinetrack_core::Limits;
use splinetrack_documents::{
    validate_scenario, DecomposeReport, DecomposeRequestDoc, FleetPlanReport, FleetPlanRequestDoc,
    PlanReport, PlanRequestDoc, RolloutDoc, RolloutReport, RolloutRequestDoc, ScenarioDoc,
    SolveReport,
};

/// The answer examples are rounded to 6 decimals.
const ROUNDING: f64 = 5e-7 + 1e-12;

fn document() -> Value {
    serde_json::from_str(&document_json()).expect("the document is JSON")
}

/// `T` parses `value`, and writes every member `value` has, equal (a misspelled or unknown
/// member is lost on the way, so it fails here even where `T` accepts unknown fields).
fn is_a<T: DeserializeOwned + Serialize>(value: &Value) -> Result<(), String> {
    let parsed = T::deserialize(value).map_err(|e| e.to_string())?;
    let written = serde_json::to_value(&parsed).map_err(|e| e.to_string())?;
    within(&written, value, 0.0, "").map_err(|e| format!("written back differently: {e}"))
}

/// Whether `value` is a value of the Rust type behind the component schema `schema`.
fn of_schema(schema: &str, value: &Value) -> Result<(), String> {
    match schema {
        "ScenarioDoc" => is_a::<ScenarioDoc>(value),
        "SolveReport" => is_a::<SolveReport>(value),
        "RolloutDoc" => is_a::<RolloutDoc>(value),
        "RolloutRequestDoc" => is_a::<RolloutRequestDoc>(value),
        "RolloutReport" => is_a::<RolloutReport>(value),
        "DecomposeRequestDoc" => is_a::<DecomposeRequestDoc>(value),
        "DecomposeReport" => is_a::<DecomposeReport>(value),
        "PlanRequestDoc" => is_a::<PlanRequestDoc>(value),
        "PlanReport" => is_a::<PlanReport>(value),
        "FleetPlanRequestDoc" => is_a::<FleetPlanRequestDoc>(value),
        "FleetPlanReport" => is_a::<FleetPlanReport>(value),
        "FleetRolloutRequestDoc" => is_a::<splinetrack_documents::FleetRolloutRequestDoc>(value),
        "FleetRolloutDoc" => is_a::<splinetrack_documents::FleetRolloutDoc>(value),
        "FleetRolloutReport" => is_a::<splinetrack_documents::FleetRolloutReport>(value),
        "TrajectoryDoc" => is_a::<splinetrack_documents::TrajectoryDoc>(value),
        "ControllerDoc" => is_a::<splinetrack_documents::ControllerDoc>(value),
        "ParametersDoc" => is_a::<splinetrack_documents::ParametersDoc>(value),
        "Problem" => is_a::<Problem>(value),
        "ProblemItem" => is_a::<splinetrack::http::error::ProblemItem>(value),
        "Health" => is_a::<Health>(value),
        "Version" => is_a::<Version>(value),
        "string" => value
            .is_string()
            .then_some(())
            .ok_or_else(|| "not a string".to_string()),
        other => Err(format!(
            "no Rust type is known for schema {other}: add it to this test"
        )),
    }
}

/// `expected`'s members are all in `actual`, equal but for numbers, which may differ by `tol`.
/// `solve_time_ms` is a measurement: only its presence is compared.
fn within(actual: &Value, expected: &Value, tol: f64, at: &str) -> Result<(), String> {
    match (actual, expected) {
        (Value::Object(a), Value::Object(e)) => {
            for (k, ev) in e {
                let here = format!("{at}/{k}");
                let av = a.get(k).ok_or_else(|| format!("{here} is missing"))?;
                if k != "solve_time_ms" {
                    within(av, ev, tol, &here)?;
                }
            }
            Ok(())
        }
        (Value::Array(a), Value::Array(e)) if a.len() == e.len() => a
            .iter()
            .zip(e)
            .enumerate()
            .try_for_each(|(i, (av, ev))| within(av, ev, tol, &format!("{at}/{i}"))),
        (Value::Number(a), Value::Number(e)) => {
            let (a, e) = (
                a.as_f64().unwrap_or(f64::NAN),
                e.as_f64().unwrap_or(f64::NAN),
            );
            if (a - e).abs() <= tol {
                Ok(())
            } else {
                Err(format!("{at}: {a} where the example has {e}"))
            }
        }
        (a, e) if a == e => Ok(()),
        (a, e) => Err(format!("{at}: {a} where the example has {e}")),
    }
}

/// Both ways: the same members, numbers within `tol`.
fn same(actual: &Value, expected: &Value, tol: f64) -> Result<(), String> {
    within(actual, expected, tol, "")?;
    within(expected, actual, tol, "").map_err(|e| format!("beyond the example: {e}"))
}

/// Every JSON pointer of a member named `example` or `examples` (not looking inside them).
fn example_members(v: &Value, at: &str, out: &mut BTreeSet<String>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let here = format!("{at}/{}", k.replace('~', "~0").replace('/', "~1"));
                if k == "example" || k == "examples" {
                    out.insert(here);
                } else {
                    example_members(x, &here, out);
                }
            }
        }
        Value::Array(xs) => {
            for (i, x) in xs.iter().enumerate() {
                example_members(x, &format!("{at}/{i}"), out);
            }
        }
        _ => {}
    }
}

fn schema_name(media: &Value) -> Option<&str> {
    media["schema"]["$ref"]
        .as_str()
        .and_then(|r| r.strip_prefix("#/components/schemas/"))
}

/// Every example of the document with where it is and its schema: those of request bodies and
/// responses (`example` and each of `examples`), of component schemas, and of their properties
/// (all of a schema's property examples together, as one value of the schema).
fn examples_of(doc: &Value) -> (Vec<(String, String, Value)>, BTreeSet<String>) {
    let esc = |s: &str| s.replace('~', "~0").replace('/', "~1");
    let mut found = Vec::new();
    let mut seen = BTreeSet::new();
    let mut media = |at: String, m: &Value, found: &mut Vec<(String, String, Value)>| {
        // a component's name, or an inline string schema (the C header's)
        let schema = match schema_name(m) {
            Some(name) => name,
            None if m["schema"]["type"] == "string" => "string",
            None => return,
        };
        if let Some(e) = m.get("example") {
            found.push((format!("{at}/example"), schema.to_string(), e.clone()));
            seen.insert(format!("{at}/example"));
        }
        if let Some(es) = m.get("examples").and_then(Value::as_object) {
            for (name, e) in es {
                found.push((
                    format!("{at}/examples/{name}"),
                    schema.to_string(),
                    e["value"].clone(),
                ));
            }
            seen.insert(format!("{at}/examples"));
        }
    };
    for (path, ops) in doc["paths"].as_object().expect("paths") {
        for (method, op) in ops.as_object().expect("operations") {
            let at = format!("/paths/{}/{method}", esc(path));
            if let Some(content) = op["requestBody"]["content"].as_object() {
                for (ct, m) in content {
                    media(
                        format!("{at}/requestBody/content/{}", esc(ct)),
                        m,
                        &mut found,
                    );
                }
            }
            for (status, r) in op["responses"].as_object().expect("responses") {
                if let Some(content) = r["content"].as_object() {
                    for (ct, m) in content {
                        media(
                            format!("{at}/responses/{status}/content/{}", esc(ct)),
                            m,
                            &mut found,
                        );
                    }
                }
            }
        }
    }
    for (name, schema) in doc["components"]["schemas"].as_object().expect("schemas") {
        let at = format!("/components/schemas/{name}");
        if let Some(e) = schema.get("example") {
            found.push((format!("{at}/example"), name.clone(), e.clone()));
            seen.insert(format!("{at}/example"));
        }
        let mut of_properties = serde_json::Map::new();
        for (p, s) in schema["properties"].as_object().into_iter().flatten() {
            if let Some(e) = s.get("example") {
                of_properties.insert(p.clone(), e.clone());
                seen.insert(format!("{at}/properties/{p}/example"));
            }
        }
        if !of_properties.is_empty() {
            found.push((
                format!("{at}/properties/*/example"),
                name.clone(),
                Value::Object(of_properties),
            ));
        }
    }
    (found, seen)
}

#[test]
fn every_example_of_the_openapi_document_is_a_value_of_its_schemas_rust_type() {
    let doc = document();
    let (found, seen) = examples_of(&doc);
    let mut everywhere = BTreeSet::new();
    example_members(&doc, "", &mut everywhere);
    assert_eq!(
        seen, everywhere,
        "examples in places this test does not check"
    );
    let failures: Vec<String> = found
        .iter()
        .filter_map(|(at, schema, v)| {
            of_schema(schema, v)
                .err()
                .map(|e| format!("{at} ({schema}): {e}"))
        })
        .collect();
    assert!(failures.is_empty(), "{failures:#?}");
    // the five document endpoints have a request and an answer example each
    assert!(found.len() >= 10 + 5, "{} examples", found.len());
}

/// The example named `name` of a media type.
fn named<'a>(content: &'a Value, name: &str) -> &'a Value {
    let v = &content["application/json"]["examples"][name]["value"];
    assert!(!v.is_null(), "no example {name}");
    v
}

#[test]
fn the_request_examples_are_the_files_of_examples() {
    let doc = document();
    let op = |path: &str| &doc["paths"][path]["post"]["requestBody"]["content"];
    assert_eq!(
        named(op("/v1/scenarios"), "worked-example-1"),
        &example("worked-example-1.json")
    );
    assert_eq!(
        named(op("/v1/decompose"), "map-corridor"),
        &example("map-corridor.json")
    );
    assert_eq!(
        named(op("/v1/plan"), "plan-corridor"),
        &example("plan-corridor.json")
    );
    assert_eq!(
        named(op("/v1/fleet/plan"), "fleet-crossing"),
        &example("fleet-crossing.json")
    );
    // the fleet rollout simulates the fleet example's answer, as the document shows it
    let fleet_answer = named(
        &doc["paths"]["/v1/fleet/plan"]["post"]["responses"]["200"]["content"],
        "fleet-crossing",
    );
    assert_eq!(
        &named(op("/v1/fleet/rollouts"), "fleet-crossing-rollout")["fleet"],
        fleet_answer
    );
    // the rollouts: the files' listed agents only, sampled coarsely
    let short = |mut rollout: Value| {
        let m = rollout.as_object_mut().unwrap();
        m.remove("random_agents");
        m.insert("sample_every".into(), SAMPLE_EVERY.into());
        rollout
    };
    let mut two = example("two-cells-rollout.json");
    two["rollout"] = short(two["rollout"].take());
    assert_eq!(named(op("/v1/rollouts"), "two-cells-rollout"), &two);
    assert_eq!(
        named(op("/v1/rollouts"), "tube-two-cells-robot-rollout"),
        &example("tube-two-cells-robot-rollout.json")
    );
    let one = example("worked-example-1-rollout.json");
    assert_eq!(one["scenario"], example("worked-example-1.json"));
    assert_eq!(
        named(
            op("/v1/scenarios/{id}/rollouts"),
            "worked-example-1-rollout"
        ),
        &short(one["rollout"].clone())
    );
}

#[test]
fn the_solve_example_is_a_fresh_solve_of_its_file() {
    let doc = document();
    let shown = named(
        &doc["paths"]["/v1/scenarios"]["post"]["responses"]["200"]["content"],
        "worked-example-1",
    );
    let file: ScenarioDoc = serde_json::from_value(example("worked-example-1.json")).unwrap();
    let scenario = validate_scenario(&file, &Limits::default(), "").unwrap();
    let fresh = SolveReport::from(&solve_scenario(&scenario, &SynthesisSettings::default()));
    let mut fresh = serde_json::to_value(&fresh).unwrap();
    for cell in fresh["cells"].as_array_mut().unwrap() {
        cell["cached"] = false.into();
    }
    same(&fresh, shown, ROUNDING).unwrap();
    // the measurement is replaced, and the description says so
    for cell in shown["cells"].as_array().unwrap() {
        assert_eq!(cell["solve_time_ms"], SOLVE_TIME_MS);
    }
    let description = doc["paths"]["/v1/scenarios"]["post"]["responses"]["200"]["content"]
        ["application/json"]["examples"]["worked-example-1"]["description"]
        .as_str()
        .unwrap();
    assert!(description.contains("solve_time_ms"), "{description}");
    assert!(shown["cells"][0]["gamma"].as_f64().unwrap() > 0.0);
}

#[test]
fn the_examples_are_the_same_every_time_they_are_built() {
    let (a, b) = (Examples::build().unwrap(), Examples::build().unwrap());
    assert_eq!(a, b);
    assert_eq!(&a, splinetrack::http::examples::examples());
}

#[tokio::test]
async fn the_answer_examples_are_what_the_service_answers_their_requests() {
    let app = spawn().await;
    let doc = document();
    let post = |path: &str| doc["paths"][path]["post"].clone();
    let exchange = |path: &str, name: &str| {
        let op = post(path);
        (
            named(&op["requestBody"]["content"], name).clone(),
            named(&op["responses"]["200"]["content"], name).clone(),
        )
    };
    let answer = |r: reqwest::Response| async move {
        assert_eq!(r.status(), 200);
        r.json::<Value>().await.unwrap()
    };

    let (request, shown) = exchange("/v1/scenarios", "worked-example-1");
    let solved = answer(app.post("/v1/scenarios", &request).await).await;
    same(&solved, &shown, ROUNDING).unwrap();

    let (request, shown) = exchange("/v1/scenarios/{id}/rollouts", "worked-example-1-rollout");
    let id = solved["id"].as_str().unwrap();
    let got = answer(
        app.post(&format!("/v1/scenarios/{id}/rollouts"), &request)
            .await,
    )
    .await;
    same(&got, &shown, ROUNDING).unwrap();

    for (path, name) in [
        ("/v1/rollouts", "two-cells-rollout"),
        ("/v1/rollouts", "tube-two-cells-robot-rollout"),
        ("/v1/decompose", "map-corridor"),
        ("/v1/plan", "plan-corridor"),
        ("/v1/fleet/plan", "fleet-crossing"),
        ("/v1/fleet/rollouts", "fleet-crossing-rollout"),
    ] {
        let (request, shown) = exchange(path, name);
        let got = answer(app.post(path, &request).await).await;
        same(&got, &shown, ROUNDING).unwrap_or_else(|e| panic!("{path}: {e}"));
    }

    // the GET examples over the stored scenario: the bundle, the header, the CSV and the refusals
    let shown = |path: &str, status: &str, ct: &str, name: &str| {
        let v = &doc["paths"][path]["get"]["responses"][status]["content"][ct]["examples"][name]
            ["value"];
        assert!(!v.is_null(), "no example {name} of {path} {status} {ct}");
        v.clone()
    };
    let get = |path: String| {
        let app = &app;
        async move {
            let r = app.get(&path).await;
            let status = r.status().as_u16();
            let ct = r.headers()["content-type"].to_str().unwrap().to_string();
            (status, ct, r.text().await.unwrap())
        }
    };
    let (status, _, body) = get(format!("/v1/scenarios/{id}/controller")).await;
    assert_eq!(status, 200, "{body}");
    let bundle: Value = serde_json::from_str(&body).unwrap();
    let example = shown(
        "/v1/scenarios/{id}/controller",
        "200",
        "application/json",
        "worked-example-1",
    );
    same(&bundle, &example, ROUNDING).unwrap();
    let (status, ct, header) = get(format!("/v1/scenarios/{id}/controller.h")).await;
    assert_eq!(
        (status, ct.starts_with("text/x-c")),
        (200, true),
        "{header}"
    );
    let example = shown(
        "/v1/scenarios/{id}/controller.h",
        "200",
        "text/x-c",
        "worked-example-1",
    );
    assert_eq!(Value::String(header), example, "the header");

    let trajectory = "/v1/scenarios/{id}/trajectory";
    let (status, ct, csv) = get(format!(
        "/v1/scenarios/{id}/trajectory.csv?{TRAJECTORY_CSV_QUERY}"
    ))
    .await;
    assert_eq!((status, ct.starts_with("text/csv")), (200, true), "{csv}");
    let example = shown(
        "/v1/scenarios/{id}/trajectory.csv",
        "200",
        "text/csv",
        "worked-example-1-csv",
    );
    same_csv(&csv, example.as_str().unwrap()).unwrap();
    for (query, status, name) in [
        (TRAJECTORY_TOO_LARGE_QUERY, 413, "too-many-samples"),
        (TRAJECTORY_INVALID_QUERY, 400, "dt-not-a-number"),
    ] {
        let (got, ct, body) = get(format!("/v1/scenarios/{id}/trajectory?{query}")).await;
        assert_eq!(
            (got, ct.as_str()),
            (status, "application/problem+json"),
            "{body}"
        );
        let example = shown(
            trajectory,
            &status.to_string(),
            "application/problem+json",
            name,
        );
        same(&serde_json::from_str(&body).unwrap(), &example, 0.0)
            .unwrap_or_else(|e| panic!("{query}: {e}"));
    }

    // an uncertified scenario: the controller in JSON and C are refused alike, as shown
    let examples = splinetrack::http::examples::examples();
    let refused = answer(
        app.post("/v1/scenarios", &examples.not_certified.request)
            .await,
    )
    .await;
    let uncertified = refused["id"].as_str().unwrap();
    for path in ["controller", "controller.h"] {
        let (status, ct, body) = get(format!("/v1/scenarios/{uncertified}/{path}")).await;
        assert_eq!(
            (status, ct.as_str()),
            (422, "application/problem+json"),
            "{body}"
        );
        let example = shown(
            &format!("/v1/scenarios/{{id}}/{path}"),
            "422",
            "application/problem+json",
            "not-certified",
        );
        same(&serde_json::from_str(&body).unwrap(), &example, 0.0)
            .unwrap_or_else(|e| panic!("{path}: {e}"));
        assert_eq!(example["cells"], serde_json::json!([0]), "{path}");
    }
}

/// Two CSV texts with the same header and rows, numbers within [`ROUNDING`].
fn same_csv(actual: &str, expected: &str) -> Result<(), String> {
    let (a, e): (Vec<&str>, Vec<&str>) = (actual.lines().collect(), expected.lines().collect());
    if a.len() != e.len() || a.first() != e.first() {
        return Err(format!(
            "{} lines, header {:?}; the example has {} lines, header {:?}",
            a.len(),
            a.first(),
            e.len(),
            e.first()
        ));
    }
    for (i, (ra, re)) in a.iter().zip(&e).enumerate().skip(1) {
        let (ca, ce): (Vec<&str>, Vec<&str>) = (ra.split(',').collect(), re.split(',').collect());
        if ca.len() != ce.len() {
            return Err(format!("line {i}: {ra} where the example has {re}"));
        }
        for (x, y) in ca.iter().zip(&ce) {
            let (x, y): (f64, f64) = (
                x.parse()
                    .map_err(|_| format!("line {i}: {x} is not a number"))?,
                y.parse()
                    .map_err(|_| format!("line {i}: {y} is not a number"))?,
            );
            if (x - y).abs() > ROUNDING {
                return Err(format!("line {i}: {ra} where the example has {re}"));
            }
        }
    }
    Ok(())
}
