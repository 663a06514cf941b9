//! Sampled trajectories: `GET /v1/scenarios/{id}/trajectory` over a real server, in JSON and CSV,
//! the same as `splinetrack trajectory`; bad queries with the parameter as pointer; the limits.

use serde_json::{json, Value};

use crate::helpers::*;
use splinetrack::http::examples::{examples, TRAJECTORY_QUERY};
use splinetrack_core::spline::Bezier;

/// Posts `doc` and returns its id.
async fn stored_id(app: &TestApp, doc: &Value) -> String {
    let (status, r) = json_of(app.post("/v1/scenarios", doc).await).await;
    assert_eq!(status, 200, "{r}");
    r["id"].as_str().unwrap().to_string()
}

/// `splinetrack trajectory` on `doc` (written to a temporary file) with `args`.
async fn cli(doc: &Value, args: &[&str]) -> std::process::Output {
    let dir = std::env::temp_dir().join(format!(
        "splinetrack-trajectory-{}-{}",
        std::process::id(),
        rand_suffix()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("scenario.json");
    std::fs::write(&file, serde_json::to_vec(doc).unwrap()).unwrap();
    let mut all = vec!["trajectory".to_string(), file.display().to_string()];
    all.extend(args.iter().map(|a| a.to_string()));
    let out = tokio::task::spawn_blocking(move || {
        std::process::Command::new(env!("CARGO_BIN_EXE_splinetrack"))
            .args(all)
            .output()
            .unwrap()
    })
    .await
    .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    out
}

fn rand_suffix() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    NEXT.fetch_add(1, Ordering::Relaxed)
}

fn column(doc: &Value, name: &str) -> usize {
    doc["columns"]
        .as_array()
        .unwrap()
        .iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

#[tokio::test]
async fn the_service_and_the_cli_sample_the_same_trajectory_in_json_and_csv() {
    let app = spawn().await;
    let doc = two_cells();
    let id = stored_id(&app, &doc).await;
    let query = "dt=0.25&lookahead=0.2&heading=-1";
    let r = app
        .get(&format!("/v1/scenarios/{id}/trajectory?{query}"))
        .await;
    assert_eq!(r.status(), 200);
    assert_eq!(r.headers()["content-type"], "application/json");
    let served: Value = r.json().await.unwrap();

    // the columns, their units, and the samples: 0, 0.25, …, 7.75 and the end 8
    let columns: Vec<&str> = served["columns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    assert_eq!(
        columns.join(","),
        "t,segment,tau,x,y,vx,vy,ax,ay,heading,theta,v,omega,axle_x,axle_y"
    );
    assert_eq!(served["units"][column(&served, "omega")], "rad/s");
    assert_eq!(served["units"][column(&served, "ax")], "m/s^2");
    assert_eq!(served["dt"], 0.25);
    assert_eq!(served["duration"], 8.0);
    assert_eq!(served["lookahead"], 0.2);
    assert_eq!(served["initial_heading"], -1.0);
    let rows = served["samples"].as_array().unwrap();
    assert_eq!(rows.len(), 33);
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row.as_array().unwrap().len(), columns.len());
        assert_eq!(row[0], k as f64 * 0.25, "t of sample {k}");
    }
    // the boundary at 4 s belongs to the second segment, at τ = 0; the end to the second at τ = 4
    assert_eq!((&rows[15][1], &rows[15][2]), (&json!(0), &json!(3.75)));
    assert_eq!((&rows[16][1], &rows[16][2]), (&json!(1), &json!(0.0)));
    assert_eq!((&rows[32][1], &rows[32][2]), (&json!(1), &json!(4.0)));
    // positions are the segments' own
    let scenario = scenario_of(&doc);
    let segs: &[Bezier] = scenario.segments();
    for row in rows {
        let (e, tau) = (row[1].as_u64().unwrap() as usize, row[2].as_f64().unwrap());
        let p = segs[e].eval(tau);
        assert_eq!(
            (row[3].as_f64().unwrap(), row[4].as_f64().unwrap()),
            (p[0], p[1])
        );
    }
    assert_eq!(rows[0][column(&served, "theta")], -1.0);

    // the CLI prints the same document
    let out = cli(
        &doc,
        &["--dt", "0.25", "--lookahead", "0.2", "--heading", "-1"],
    )
    .await;
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let printed: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(printed, served);

    // CSV: the same columns and numbers, a header row, one row per sample; the CLI's is the same
    let r = app
        .get(&format!("/v1/scenarios/{id}/trajectory.csv?{query}"))
        .await;
    assert_eq!(r.status(), 200);
    let ct = r.headers()["content-type"].to_str().unwrap().to_string();
    assert!(ct.starts_with("text/csv"), "{ct}");
    let csv = r.text().await.unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 1 + rows.len());
    assert_eq!(lines[0], columns.join(","));
    for (line, row) in lines[1..].iter().zip(rows) {
        let numbers: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let json: Vec<f64> = row
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert_eq!(numbers, json, "{line}");
    }
    assert!(lines[17].starts_with("4.0,1,0.0,"), "{}", lines[17]);
    let out = cli(
        &doc,
        &[
            "--dt",
            "0.25",
            "--lookahead",
            "0.2",
            "--heading",
            "-1",
            "--format",
            "csv",
        ],
    )
    .await;
    assert!(out.status.success());
    assert_eq!(String::from_utf8(out.stdout).unwrap(), csv);

    // without a look-ahead distance: no robot columns; the default step is 0.1 s
    let (status, plain) = json_of(app.get(&format!("/v1/scenarios/{id}/trajectory")).await).await;
    assert_eq!(status, 200);
    assert_eq!(plain["dt"], 0.1);
    assert_eq!(plain["samples"].as_array().unwrap().len(), 81);
    assert_eq!(plain["columns"].as_array().unwrap().len(), 10);
    assert!(plain.get("lookahead").is_none());
    assert_statuses_declared(&app).await;
}

#[tokio::test]
async fn an_uncertified_scenario_is_sampled_all_the_same() {
    let app = spawn().await;
    let mut doc = example("worked-example-2.json");
    doc["parameters"] = json!({});
    let (_, r) = json_of(app.post("/v1/scenarios", &doc).await).await;
    assert_eq!(r["status"], "infeasible");
    let id = r["id"].as_str().unwrap();
    let (status, tr) = json_of(
        app.get(&format!("/v1/scenarios/{id}/trajectory?dt=0.5"))
            .await,
    )
    .await;
    assert_eq!(status, 200, "{tr}");
    assert_eq!(tr["samples"].as_array().unwrap().len(), 3);
}

#[tokio::test]
async fn bad_queries_get_400_or_422_with_the_parameter_as_pointer() {
    let app = spawn().await;
    let id = stored_id(&app, &example("worked-example-1.json")).await;
    let path = |q: &str| format!("/v1/scenarios/{id}/trajectory?{q}");
    for (q, pointer) in [
        ("dt=abc", "/dt"),
        ("format=xml", "/format"),
        ("dt=", "/dt"),
        ("dt=0.5&speed=2", "/speed"),
        ("dt=0.5&dt=0.25", "/dt"),
        ("lookahead=far", "/lookahead"),
    ] {
        let (status, code, pointers, p) = problem_of(app.get(&path(q)).await).await;
        assert_eq!((status, code.as_str()), (400, "invalid_query"), "{q}: {p}");
        assert_eq!(pointers, vec![pointer.to_string()], "{q}: {p}");
        assert_eq!(p["errors"][0]["code"], "invalid_query", "{q}: {p}");
    }
    // the parameter's name is in the sentence too
    let (_, _, _, p) = problem_of(app.get(&path("dt=0.5&speed=2")).await).await;
    assert!(p["detail"].as_str().unwrap().contains("`speed`"), "{p}");
    // `format` on the JSON operation is told where the CSV is; the CSV's takes no `format` either
    let (_, _, _, p) = problem_of(app.get(&path("dt=0.5&format=csv")).await).await;
    let message = p["errors"][0]["message"].as_str().unwrap();
    assert!(message.contains("/trajectory.csv"), "{p}");
    let csv = format!("/v1/scenarios/{id}/trajectory.csv?dt=0.5&format=csv");
    let (status, code, pointers, p) = problem_of(app.get(&csv).await).await;
    assert_eq!((status, code.as_str()), (400, "invalid_query"), "{p}");
    assert_eq!(pointers, vec!["/format".to_string()], "{p}");
    for (q, code, pointer) in [
        ("dt=0", "non_positive", "/dt"),
        ("dt=-0.5", "non_positive", "/dt"),
        ("dt=inf", "non_finite", "/dt"),
        ("dt=NaN", "non_finite", "/dt"),
        ("lookahead=0", "non_positive", "/lookahead"),
        ("lookahead=-1", "non_positive", "/lookahead"),
        ("lookahead=0.1&heading=inf", "non_finite", "/heading"),
        ("heading=1", "out_of_range", "/heading"),
    ] {
        let (status, problem, pointers, p) = problem_of(app.get(&path(q)).await).await;
        assert_eq!((status, problem.as_str()), (422, "invalid_document"), "{q}");
        assert_eq!(pointers, vec![pointer.to_string()], "{q}");
        assert_eq!(p["errors"][0]["code"], code, "{q}");
    }
    // every error at once
    let (_, _, pointers, _) = problem_of(app.get(&path("dt=-1&heading=2")).await).await;
    assert_eq!(pointers, vec!["/dt".to_string(), "/heading".to_string()]);
    // unknown scenario, as for the other routes by id
    let (status, code, _, _) =
        problem_of(app.get("/v1/scenarios/0123abc/trajectory?dt=0.1").await).await;
    assert_eq!((status, code.as_str()), (404, "unknown_scenario"));
    // the CLI says the same
    let out = cli(&example("worked-example-1.json"), &["--dt", "-1"]).await;
    assert_eq!(out.status.code(), Some(2));
    let err: Value = serde_json::from_slice(&out.stderr).unwrap();
    assert_eq!(err["code"], "invalid_document");
    assert_eq!(err["errors"][0]["pointer"], "/dt");
    assert_statuses_declared(&app).await;
}

#[tokio::test]
async fn too_many_samples_or_bytes_are_a_413_at_dt() {
    let app = spawn().await;
    let id = stored_id(&app, &example("worked-example-1.json")).await;
    let (status, code, pointers, p) = problem_of(
        app.get(&format!("/v1/scenarios/{id}/trajectory?dt=1e-6"))
            .await,
    )
    .await;
    assert_eq!((status, code.as_str()), (413, "too_large"));
    assert_eq!(pointers, vec!["/dt".to_string()]);
    let message = p["errors"][0]["message"].as_str().unwrap();
    assert!(message.contains("limit of 50000"), "{message}");
    // a look-ahead far too short for the reference's length
    let (status, code, pointers, _) = problem_of(
        app.get(&format!(
            "/v1/scenarios/{id}/trajectory?dt=1&lookahead=1e-9"
        ))
        .await,
    )
    .await;
    assert_eq!((status, code.as_str()), (413, "too_large"));
    assert_eq!(pointers, vec!["/lookahead".to_string()]);
    assert_statuses_declared(&app).await;

    // the limit is the configuration's, and so is the response limit
    let mut cfg = config();
    cfg.limits.max_trajectory_samples = 10;
    cfg.max_response = 2_200;
    let small = spawn_config(cfg).await;
    let id = stored_id(&small, &example("worked-example-1.json")).await;
    let small = &small;
    let get = |q: &str| {
        let path = format!("/v1/scenarios/{id}/trajectory?{q}");
        async move { small.get(&path).await }
    };
    let (status, _, pointers, p) = problem_of(get("dt=0.4").await).await;
    assert_eq!((status, pointers), (413, vec!["/dt".to_string()]));
    assert!(p["errors"][0]["message"]
        .as_str()
        .unwrap()
        .contains("limit of 10"));
    // 10 samples, within the limit, but over 2 200 bytes with the robot's columns (about 2 300)
    let (status, _, pointers, p) = problem_of(get("dt=0.45&lookahead=0.2").await).await;
    assert_eq!((status, pointers), (413, vec!["/dt".to_string()]));
    assert!(
        p["errors"][0]["message"]
            .as_str()
            .unwrap()
            .contains("response limit"),
        "{p}"
    );
    let r = small
        .get(&format!(
            "/v1/scenarios/{id}/trajectory.csv?dt=0.45&lookahead=0.2"
        ))
        .await;
    assert_eq!(
        r.status(),
        200,
        "the CSV (about 2 100 bytes) is smaller than the JSON"
    );
    let (status, ok) = json_of(get("dt=0.45").await).await;
    assert_eq!(status, 200);
    assert_eq!(ok["samples"].as_array().unwrap().len(), 10);
    assert_statuses_declared(small).await;
}

#[tokio::test]
async fn the_openapi_example_is_what_the_service_answers() {
    let app = spawn().await;
    let id = stored_id(&app, &example("worked-example-1.json")).await;
    let query: Value = serde_json::from_str(TRAJECTORY_QUERY).unwrap();
    assert_eq!(examples().trajectory.request, query);
    let q: Vec<String> = query
        .as_object()
        .unwrap()
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect();
    let (status, got) = json_of(
        app.get(&format!("/v1/scenarios/{id}/trajectory?{}", q.join("&")))
            .await,
    )
    .await;
    assert_eq!(status, 200);
    let doc: Value = serde_json::from_str(&splinetrack::http::openapi::document_json()).unwrap();
    let shown = &doc["paths"]["/v1/scenarios/{id}/trajectory"]["get"]["responses"]["200"]
        ["content"]["application/json"]["examples"]["worked-example-1"]["value"];
    assert_eq!(shown, &examples().trajectory.answer);
    assert_eq!(got["columns"], shown["columns"]);
    let (a, b) = (
        got["samples"].as_array().unwrap(),
        shown["samples"].as_array().unwrap(),
    );
    assert_eq!(a.len(), 9);
    assert_eq!(a.len(), b.len());
    for (ra, rb) in a.iter().zip(b) {
        for (x, y) in ra.as_array().unwrap().iter().zip(rb.as_array().unwrap()) {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!(
                (x - y).abs() <= 5e-7 + 1e-12,
                "{x} where the example has {y}"
            );
        }
    }
}
