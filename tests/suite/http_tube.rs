//! Tube certificates over HTTP: the same documents through `/v1/scenarios` and `/v1/plan`, and
//! problem+json with code and pointer for every bad new field.

use crate::helpers::*;
use serde_json::json;

#[tokio::test]
async fn a_tube_scenario_is_solved_and_stored() {
    let app = spawn().await;
    let doc = example("worked-example-3.json");
    let (status, v) = json_of(app.post("/v1/scenarios", &doc).await).await;
    assert_eq!(status, 200, "{v}");
    assert_eq!(v["status"], "certified");
    let gamma = v["cells"][0]["gamma"].as_f64().unwrap();
    assert!((gamma - 1.25).abs() < 1e-6, "method §7 example 3: {gamma}");
    let id = v["id"].as_str().unwrap();
    let (status, stored) = json_of(app.get(&format!("/v1/scenarios/{id}")).await).await;
    assert_eq!(status, 200);
    assert_eq!(stored["cells"][0]["gamma"], v["cells"][0]["gamma"]);
    // the infeasible variant answers with its diagnosis, not an error
    let mut infeasible = doc.clone();
    infeasible["parameters"] = json!({"certificate": "tube", "tube_radius": 0.2,
                                      "max_speed": 1.2, "disturbance_bound": 0.1});
    let (status, v) = json_of(app.post("/v1/scenarios", &infeasible).await).await;
    assert_eq!(status, 200);
    assert_eq!(v["status"], "infeasible");
    let t = v["cells"][0]["diagnosis"]["shortest_duration"]
        .as_f64()
        .unwrap();
    assert!(
        (t - 3.0 * 2f64.sqrt() / (1.2 - 0.1 * 2f64.sqrt())).abs() < 1e-6,
        "{t}"
    );
    assert_statuses_declared(&app).await;
}

#[tokio::test]
async fn bad_tube_parameters_are_problems_with_pointers() {
    let app = spawn().await;
    let cases = [
        (
            json!({"certificate": "tube"}),
            422,
            "invalid_document",
            "/parameters/tube_radius",
        ),
        (
            json!({"tube_radius": 0.2}),
            422,
            "invalid_document",
            "/parameters/tube_radius",
        ),
        (
            json!({"certificate": "tube", "tube_radius": 0.2, "barrier_rate": 5}),
            422,
            "invalid_document",
            "/parameters/barrier_rate",
        ),
        (
            json!({"certificate": "tube", "tube_radius": -1}),
            422,
            "invalid_document",
            "/parameters/tube_radius",
        ),
        (
            json!({"max_speed": 0}),
            422,
            "invalid_document",
            "/parameters/max_speed",
        ),
        (
            json!({"certificate": "tube", "tube_radius": 0.6}),
            422,
            "invalid_document",
            "/segments/0/control_points/0",
        ),
        (
            json!({"certificate": "tubular", "tube_radius": 0.2}),
            400,
            "schema_mismatch",
            "/parameters/certificate",
        ),
        (
            json!({"max_speed": "fast"}),
            400,
            "schema_mismatch",
            "/parameters/max_speed",
        ),
    ];
    for (params, want_status, want_code, want_pointer) in cases {
        let mut doc = example("worked-example-3.json");
        doc["parameters"] = params.clone();
        let (status, code, pointers, body) =
            problem_of(app.post("/v1/scenarios", &doc).await).await;
        assert_eq!(status, want_status, "{params}: {body}");
        assert_eq!(code, want_code, "{params}: {body}");
        assert!(
            pointers.iter().any(|p| p == want_pointer),
            "{params}: {pointers:?} lacks {want_pointer}"
        );
    }
}

#[tokio::test]
async fn a_tube_plan_over_http_is_certified_at_speed() {
    let app = spawn().await;
    let map = example("map-warehouse.json")["map"].clone();
    let request = json!({
        "map": map, "start": [8.0, 5.6], "goal": [40.0, 13.6], "speed": 1.0,
        "parameters": {"clearance": 0.55, "certificate": "tube", "tube_radius": 0.15,
                       "max_speed": 1.5, "disturbance_bound": 0.05}
    });
    let (status, v) = json_of(app.post("/v1/plan", &request).await).await;
    assert_eq!(status, 200, "{v}");
    assert_eq!(v["result"]["status"], "certified");
    let params = &v["scenario"]["parameters"];
    assert_eq!(params["certificate"], "tube");
    assert_eq!(params["tube_radius"], 0.15);
    assert!(params.get("barrier_rate").is_none(), "{params}");
    // the planned scenario is a valid document of its own: solving it again gives its id
    let (status, again) = json_of(app.post("/v1/scenarios", &v["scenario"]).await).await;
    assert_eq!(status, 200, "{again}");
    assert_eq!(again["id"], v["result"]["id"]);
    assert_eq!(again["status"], "certified");
}
