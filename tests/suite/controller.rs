//! docs/method.md §8: the controller bundle, served, exported, and read back by a robot's
//! software into the runtime.

use serde_json::{json, Value};
use splinetrack_core::runtime::{Bundle, Tracker};
use splinetrack_documents::ControllerDoc;

use crate::helpers::*;
use crate::rollouts::certified;

/// The commands of trackers over `a` and `b` agree along the same measurements (a walk from the
/// start toward the end of the route with a detour).
fn same_commands(a: &Bundle, b: &Bundle, start: &[f64]) {
    let (mut ta, mut tb) = (
        Tracker::start(a, start, None).unwrap(),
        Tracker::start(b, start, None).unwrap(),
    );
    let mut x = start.to_vec();
    let (mut ua, mut ub) = (vec![0.0; a.inputs()], vec![0.0; b.inputs()]);
    for k in 0..3000 {
        let sa = ta.step(0.01, &x, &mut ua).unwrap();
        let sb = tb.step(0.01, &x, &mut ub).unwrap();
        assert_eq!((sa.mode, sa.segment), (sb.mode, sb.segment), "step {k}");
        for (p, q) in ua.iter().zip(&ub) {
            assert!(
                (p - q).abs() <= 1e-12 * p.abs().max(1.0),
                "step {k}: {ua:?} {ub:?}"
            );
        }
        for (xi, ui) in x.iter_mut().zip(&ua) {
            *xi += 0.01 * ui + if k % 100 == 50 { 0.05 } else { 0.0 };
        }
    }
}

#[tokio::test]
async fn the_controller_of_a_stored_scenario_is_served_and_reads_back_into_the_runtime() {
    let app = spawn().await;
    let doc = example("two-cells.json");
    let (status, v) = json_of(app.post("/v1/scenarios", &doc).await).await;
    assert_eq!(status, 200, "{v}");
    let id = v["id"].as_str().unwrap();
    let resp = app.get(&format!("/v1/scenarios/{id}/controller")).await;
    assert_eq!(resp.headers()["content-type"], "application/json");
    let (status, served) = json_of(resp).await;
    assert_eq!(status, 200, "{served}");
    assert_eq!(served["version"], 1);
    assert_eq!(served["scenario_id"], id);
    assert_eq!(served["segments"].as_array().unwrap().len(), 2);
    for (e, seg) in served["segments"].as_array().unwrap().iter().enumerate() {
        assert_eq!(seg["gamma"], v["cells"][e]["gamma"], "segment {e}");
        for field in [
            "control_points",
            "velocity_points",
            "k_y",
            "k_0",
            "k_1",
            "min_rate",
            "cell",
        ] {
            assert!(seg.get(field).is_some(), "segment {e} lacks {field}");
        }
    }
    // what the robot reads back runs as the library's own bundle does
    let read: ControllerDoc = serde_json::from_value(served.clone()).unwrap();
    let from_doc = read.to_bundle().unwrap();
    let s = scenario_of(&doc);
    let own = splinetrack_core::runtime::bundle_of_controllers(&s, &certified(&s)).unwrap();
    same_commands(&from_doc, &own, &[0.6, 0.9]);
    // the CLI exports the same document
    let exported = cli_json(&["export", "examples/two-cells.json"]);
    assert_eq!(exported, served);
    // and the C header, served and exported alike
    let resp = app.get(&format!("/v1/scenarios/{id}/controller.h")).await;
    assert_eq!(resp.status(), 200);
    assert_eq!(resp.headers()["content-type"], "text/x-c; charset=utf-8");
    let header = resp.text().await.unwrap();
    assert!(header.contains("int splinetrack_step(") && header.contains(id));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_splinetrack"))
        .args(["export", "--format", "c", "examples/two-cells.json"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(out.status.success());
    assert_eq!(String::from_utf8(out.stdout).unwrap(), header);
    assert_statuses_declared(&app).await;
}

#[tokio::test]
async fn an_uncertified_or_unknown_scenario_has_no_controller() {
    let app = spawn().await;
    // worked example 2 with the default gain bound: infeasible
    let mut doc = example("worked-example-2.json");
    doc["parameters"] = json!({});
    let (status, v) = json_of(app.post("/v1/scenarios", &doc).await).await;
    assert_eq!((status, v["status"].as_str()), (200, Some("infeasible")));
    let id = v["id"].as_str().unwrap();
    let (status, code, _, p) =
        problem_of(app.get(&format!("/v1/scenarios/{id}/controller")).await).await;
    assert_eq!((status, code.as_str()), (422, "not_certified"), "{p}");
    assert_eq!(p["cells"], json!([0]));
    let (status, code, _, p) =
        problem_of(app.get(&format!("/v1/scenarios/{id}/controller.h")).await).await;
    assert_eq!(
        (status, code.as_str(), &p["cells"]),
        (422, "not_certified", &json!([0]))
    );
    for path in ["controller", "controller.h"] {
        let unknown = format!("/v1/scenarios/{}/{path}", "0".repeat(64));
        let (status, code, _, p) = problem_of(app.get(&unknown).await).await;
        assert_eq!((status, code.as_str()), (404, "unknown_scenario"), "{p}");
    }
    // and the CLI says so, with the cells
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_splinetrack"))
        .args(["export", "-"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .and_then(|mut child| {
            use std::io::Write;
            child
                .stdin
                .take()
                .unwrap()
                .write_all(doc.to_string().as_bytes())?;
            child.wait_with_output()
        })
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("cells [0] are not certified"));
}

#[test]
fn a_bundle_document_that_does_not_fit_together_is_refused_with_pointers() {
    let s = scenario_of(&example("two-cells.json"));
    let bundle = splinetrack_core::runtime::bundle_of_controllers(&s, &certified(&s)).unwrap();
    let good = serde_json::to_value(ControllerDoc::from(&bundle)).unwrap();
    let refused = |edit: &dyn Fn(&mut Value)| -> Vec<String> {
        let mut v = good.clone();
        edit(&mut v);
        let doc: ControllerDoc = serde_json::from_value(v).unwrap();
        doc.to_bundle()
            .unwrap_err()
            .errors()
            .iter()
            .map(|e| e.pointer.clone())
            .collect()
    };
    assert_eq!(refused(&|v| v["version"] = json!(2)), ["/version"]);
    assert_eq!(
        refused(&|v| v["segments"][1]["velocity_points"][0][0] = json!(9.0)),
        ["/segments/1/velocity_points"]
    );
    assert_eq!(
        refused(&|v| v["segments"][0]["k_y"] = json!([[1.0, 0.0]])),
        ["/segments/0/k_y"]
    );
    assert_eq!(
        refused(&|v| v["segments"][0]["gamma"] = json!(-1.0)),
        ["/segments/0/gamma"]
    );
    assert_eq!(
        refused(&|v| v["tube_radius"] = json!(0.3)),
        ["/tube_radius"]
    );
    // the cell's members by their own pointers (a `/` in a member name would be `~1`)
    assert_eq!(
        refused(&|v| v["segments"][0]["cell"]["normals"][0] = json!([0.0, 0.0])),
        ["/segments/0/cell/normals"]
    );
    assert_eq!(
        refused(&|v| v["segments"][0]["cell"]["offsets"] = json!([1.0])),
        ["/segments/0/cell/offsets"]
    );
    assert_eq!(
        refused(&|v| v["dynamics"]["b"] = json!([[1.0, 0.0], [2.0, 0.0]])),
        ["/dynamics/b"]
    );
    // what would make a robot's tracker panic or command nonsense later
    assert_eq!(
        refused(&|v| {
            v["dim"] = json!(0);
            v["inputs"] = json!(0);
        }),
        ["/dim"]
    );
    assert_eq!(
        refused(&|v| v["segments"][0]["duration"] = json!(5e-324)),
        ["/segments/0/duration"]
    );
    // positive, with a finite inverse and velocity points that match, but the reference's
    // higher derivatives overflow (T² underflows): the tracker would command ∞
    assert_eq!(
        refused(&|v| {
            let t = 1e-200;
            let p = v["segments"][0]["control_points"].clone();
            let p = p.as_array().unwrap();
            let n = (p.len() - 1) as f64;
            let velocity: Vec<Value> = (p.windows(2))
                .map(|w| {
                    let (a, b) = (w[0].as_array().unwrap(), w[1].as_array().unwrap());
                    json!((a.iter().zip(b))
                        .map(|(a, b)| n / t * (b.as_f64().unwrap() - a.as_f64().unwrap()))
                        .collect::<Vec<f64>>())
                })
                .collect();
            v["segments"][0]["duration"] = json!(t);
            v["segments"][0]["velocity_points"] = json!(velocity);
        }),
        ["/segments/0/duration"]
    );
    assert_eq!(
        refused(&|v| v["segments"][0]["cell"] = json!({"normals": [[0.0, 1.0]], "offsets": [2.0]})),
        ["/segments/0/cell"]
    );
    assert_eq!(
        refused(&|v| v["segments"][0]["k_1"] = json!([[2.0, 0.0], [0.0, 1.0]])),
        ["/segments/0/k_1"]
    );
    assert_eq!(
        refused(&|v| v["segments"][0]["k_0"] = json!([[0.0, 0.0], [0.0, 0.0]])),
        ["/segments/0/k_0"]
    );
    assert_eq!(
        refused(&|v| v["segments"][0]["gamma"] = json!(1000.0)),
        ["/segments/0/gamma"]
    );
    assert_eq!(
        refused(&|v| v["segments"][0]["control_points"][1] = json!([1.5, 9.0])),
        ["/segments/0/velocity_points"]
    );
    // a control point outside its cell, with the velocity points that go with it
    assert_eq!(
        refused(&|v| {
            v["segments"][0]["control_points"][1] = json!([1.5, 9.0]);
            v["segments"][0]["velocity_points"] =
                json!([[0.75, 6.3], [0.75, -6.375], [0.75, 0.375]]);
        }),
        ["/segments/0/control_points/1"]
    );
    let degree = 16;
    assert_eq!(
        refused(&|v| {
            let line: Vec<Value> = (0..=degree)
                .map(|i| json!([0.5 + 3.0 * i as f64 / degree as f64, 1.0]))
                .collect();
            let velocity: Vec<Value> = (0..degree).map(|_| json!([0.75, 0.0])).collect();
            v["segments"][0]["control_points"] = json!(line);
            v["segments"][0]["velocity_points"] = json!(velocity);
        }),
        ["/segments/0/control_points"]
    );
}
