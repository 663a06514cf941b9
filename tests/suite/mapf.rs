//! MAPF benchmark grids: the map variant `{"mapf": {"text", "cell_size"}}` over HTTP, and
//! `splinetrack mapf MAP SCEN --agents N` on the repository's own files (tests/data/mapf/).

use crate::helpers::*;
use serde_json::{json, Value};
use splinetrack_core::Limits;
use splinetrack_documents::{validate_fleet_request, FleetPlanRequestDoc};

fn data(name: &str) -> String {
    format!("tests/data/mapf/{name}")
}

fn text(name: &str) -> String {
    let path = format!("{}/{}", env!("CARGO_MANIFEST_DIR"), data(name));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

#[tokio::test]
async fn a_mapf_grid_is_decomposed_with_its_cells_where_the_convention_puts_them() {
    let app = spawn().await;
    // the 0/1 matrix: 5 rows of 7, 5 blocked cells, every free cell connected
    let map = json!({"mapf": {"text": text("tiny-5x7.map"), "cell_size": 0.5}, "frame": "tiny"});
    let (status, d) = json_of(app.post("/v1/decompose", &json!({ "map": map })).await).await;
    assert_eq!(status, 200, "{d}");
    assert!(
        (d["free_area"].as_f64().unwrap() - 30.0 * 0.25).abs() < 1e-9,
        "{}",
        d["free_area"]
    );
    assert_eq!(d["map"]["frame"], "tiny");
    assert_eq!(d["map"]["grid"]["width"], 7);
    assert_eq!(d["map"]["grid"]["height"], 5);
    // blocked cell (column 3, row 0 of the file) is the top row: its centre (1.75, 2.25) is in
    // no cell; free cell (column 2, row 0) at (1.25, 2.25) is in one
    // in (or on) some counter-clockwise cell, up to `slack` (m)
    let covered = |p: [f64; 2], slack: f64| {
        d["cells"].as_array().unwrap().iter().any(|c| {
            let v: Vec<[f64; 2]> = serde_json::from_value(c["vertices"].clone()).unwrap();
            (0..v.len()).all(|i| {
                let (a, b) = (v[i], v[(i + 1) % v.len()]);
                let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
                (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= -slack * len
            })
        })
    };
    // a blocked cell's centre is half a cell (0.25 m) from the free space
    assert!(
        !covered([1.75, 2.25], 0.2),
        "a blocked cell of the top row is free"
    );
    assert!(covered([1.25, 2.25], 1e-9));
    // blocked cell (column 1, row 3) has its centre at (0.75, 0.75)
    assert!(!covered([0.75, 0.75], 0.2));
    assert!(covered([0.75, 1.25], 1e-9));
}

#[tokio::test]
async fn bad_mapf_grids_get_every_error_with_its_line_and_pointer() {
    let app = spawn().await;
    let bad = "type octile\nheight 3\nwidth 4\nmap\n..@\n.TX.\n";
    let (status, code, pointers, problem) = problem_of(
        app.post(
            "/v1/decompose",
            &json!({"map": {"mapf": {"text": bad, "cell_size": 1.0}}}),
        )
        .await,
    )
    .await;
    assert_eq!(
        (status, code.as_str()),
        (422, "invalid_document"),
        "{problem}"
    );
    assert_eq!(pointers, vec!["/map/mapf/text"; 3], "{problem}");
    let codes: Vec<&str> = problem["errors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["code"].as_str().unwrap())
        .collect();
    assert_eq!(
        codes,
        ["dimension_mismatch", "invalid_grid_text", "count_mismatch"]
    );
    assert!(
        problem["errors"][1]["message"]
            .as_str()
            .unwrap()
            .starts_with("line 6: column 2"),
        "{problem}"
    );
    // the numbers are checked before the text is read
    let (status, _, pointers, problem) = problem_of(
        app.post(
            "/v1/decompose",
            &json!({"map": {"mapf": {"text": bad, "cell_size": -1.0, "tolerance": -1}}}),
        )
        .await,
    )
    .await;
    assert_eq!(status, 422, "{problem}");
    assert_eq!(
        pointers,
        ["/map/mapf/cell_size", "/map/mapf/tolerance"],
        "{problem}"
    );
    // members are strict: a typo is pointed at
    let (status, _, pointers, problem) = problem_of(
        app.post(
            "/v1/decompose",
            &json!({"map": {"mapf": {"text": bad, "cellsize": 1.0}}}),
        )
        .await,
    )
    .await;
    assert!(status == 400 || status == 422, "{problem}");
    assert!(pointers[0].starts_with("/map"), "{problem}");
    // a mapf map takes no other map's members
    let (status, _, _, problem) = problem_of(
        app.post(
            "/v1/decompose",
            &json!({"map": {"mapf": {"text": bad, "cell_size": 1.0}, "holes": []}}),
        )
        .await,
    )
    .await;
    assert!(status == 400 || status == 422, "{problem}");
}

#[test]
fn the_cli_plans_three_agents_of_the_rooms_benchmark() {
    let dir = std::env::temp_dir().join(format!("splinetrack-mapf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let request = dir.join("request.json");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_splinetrack"))
        .args([
            "mapf",
            &data("rooms-24.map"),
            &data("rooms-24.scen"),
            "--agents",
            "3",
            "--summary",
            "--request-out",
            request.to_str().unwrap(),
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{table}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let row = |k: &str| {
        table
            .lines()
            .find(|l| l.starts_with(k))
            .unwrap_or_else(|| panic!("no `{k}` in\n{table}"))
            .to_string()
    };
    assert!(row("robots").ends_with(" 3"), "{table}");
    assert!(row("success").ends_with(" yes"), "{table}");
    for k in [
        "planning (s)",
        "sum of costs (s)",
        "makespan (s)",
        "min margin (m)",
    ] {
        row(k);
    }
    // the request written: the second agent repeats the first one's start, so a0, a2, a3, each
    // from its start cell's centre (column x, row y from the top of 24 rows at 1 m)
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(&request).unwrap()).unwrap();
    let ids: Vec<&str> = doc["robots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["id"].as_str().unwrap())
        .collect();
    assert_eq!(ids, ["a0", "a2", "a3"]);
    assert_eq!(doc["robots"][0]["start"], json!([2.5, 21.5]));
    assert_eq!(doc["robots"][0]["goal"], json!([21.5, 6.5]));
    assert_eq!(doc["parameters"]["certificate"], "tube");
    let doc: FleetPlanRequestDoc = serde_json::from_value(doc).unwrap();
    assert!(validate_fleet_request(&doc, &Limits::default()).is_ok());
}

#[test]
fn the_cli_names_the_file_and_line_of_a_bad_scenario() {
    let dir = std::env::temp_dir().join(format!("splinetrack-mapf-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scen = dir.join("bad.scen");
    // the `x y gx gy` form: line 3 has a start on a blocked cell (column 3, row 0)
    std::fs::write(&scen, "2\n0 0 6 4\n3 0 0 4\n").unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_splinetrack"))
        .args(["mapf", &data("tiny-5x7.map"), scen.to_str().unwrap()])
        .args(["--agents", "2"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err: Value = serde_json::from_slice(&out.stderr).unwrap();
    assert_eq!(err["code"], "invalid_file", "{err}");
    assert_eq!(err["errors"][0]["line"], 3, "{err}");
    assert_eq!(err["errors"][0]["code"], "start_outside", "{err}");
    assert_eq!(err["errors"][0]["file"], scen.to_str().unwrap(), "{err}");
}
