//! Pictures of the examples through the documents, as the CLI and the service draw them.

use serde_json::json;
use splinetrack_core::cancel::Cancel;
use splinetrack_core::fleet::{plan_fleet, FleetSettings};
use splinetrack_core::render::{plot, plot_fleet, robot_colour};
use splinetrack_core::synthesis::{solve_scenario, CellStatus, SolveEach, SynthesisSettings};
use splinetrack_core::Limits;
use splinetrack_documents::{validate_fleet_request, FleetPlanRequestDoc};

use crate::helpers::*;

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

/// The values of attribute `attr` of the elements of class `class`, in document order.
fn attrs_of_class(svg: &str, class: &str, attr: &str) -> Vec<String> {
    svg.split(&format!("class=\"{class}\""))
        .skip(1)
        .filter_map(|rest| {
            let tag = rest.split('>').next()?;
            let at = tag.find(&format!(" {attr}=\""))? + attr.len() + 3;
            Some(tag[at..].split('"').next()?.to_string())
        })
        .collect()
}

/// The texts of the elements of class `class`.
fn texts_of_class(svg: &str, class: &str) -> Vec<String> {
    svg.split(&format!("class=\"{class}\""))
        .skip(1)
        .filter_map(|rest| {
            let body = rest.split_once('>')?.1;
            Some(body.split('<').next()?.trim().to_string())
        })
        .collect()
}

/// `examples/fleet-warehouse.json` planned as `POST /v1/fleet/plan` plans it and drawn: eight
/// routes and tubes in eight colours, north's hold marked where it happens, and the picture is
/// the one committed.
#[test]
fn the_warehouse_fleet_is_drawn_as_committed() {
    let doc: FleetPlanRequestDoc = example_doc("fleet-warehouse.json");
    let problem = validate_fleet_request(&doc, &Limits::default())
        .expect("a valid fleet")
        .problem;
    let plan = plan_fleet(
        &problem,
        &FleetSettings::default(),
        &SolveEach,
        &Cancel::never(),
    )
    .expect("the warehouse fleet is planned");
    let svg = plot_fleet(&problem, &plan).expect("drawn");
    let colours: Vec<String> = (0..8).map(robot_colour).collect();
    assert_eq!(attrs_of_class(&svg, "route", "stroke"), colours);
    assert_eq!(attrs_of_class(&svg, "tube robot-tube", "fill"), colours);
    let holds: Vec<String> = plan
        .members
        .iter()
        .flat_map(|m| &m.schedule.holds)
        .map(|h| format!("holds {:.2} s at t = {:.2} s", h.duration, h.t))
        .collect();
    assert_eq!(texts_of_class(&svg, "hold-label"), holds);
    let delays = plan
        .members
        .iter()
        .filter(|m| m.schedule.start_delay > 0.0)
        .count();
    assert_eq!(texts_of_class(&svg, "delay-label").len(), delays);
    let ids: Vec<String> = doc.robots.iter().map(|r| r.id.clone()).collect();
    assert_eq!(texts_of_class(&svg, "robot-label"), ids);
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/fleet-warehouse.svg");
    let committed = std::fs::read_to_string(path).expect("examples/fleet-warehouse.svg");
    if let Err(why) = same_picture(&svg, &committed) {
        panic!(
            "examples/fleet-warehouse.svg is stale ({why}): cargo run -- plot \
             examples/fleet-warehouse.json > examples/fleet-warehouse.svg"
        );
    }
}

/// The committed animation of the warehouse fleet's rollout: one moving disc per robot, SMIL
/// only, and small.
#[test]
fn the_committed_rollout_animation_moves_every_robot_without_a_script() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/fleet-warehouse-rollout.svg"
    );
    let svg = std::fs::read_to_string(path).expect("examples/fleet-warehouse-rollout.svg");
    assert!(svg.starts_with("<?xml") && svg.trim_end().ends_with("</svg>"));
    assert!(!svg.contains("<script") && !svg.contains("javascript:"));
    assert_eq!(count_class(&svg, "robot"), 8, "one disc per robot");
    assert_eq!(count_class(&svg, "reference-point"), 8);
    assert_eq!(count_class(&svg, "contact"), 0, "no robot touched another");
    assert_eq!(count_class(&svg, "collision-path"), 0, "nor a wall");
    assert!(svg.contains("repeatCount=\"indefinite\""));
    assert!(svg.len() < 1_000_000, "{} bytes", svg.len());
}

/// `POST /v1/plot` and `splinetrack plot` draw a fleet request as the fleet's figure, and refuse a
/// bad one as `POST /v1/fleet/plan` does.
#[tokio::test]
async fn the_plot_endpoint_and_command_draw_a_fleet_and_refuse_a_bad_one() {
    let app = spawn().await;
    let body = example("fleet-crossing.json");
    let r = app.post("/v1/plot", &body).await;
    assert_eq!(r.status(), 200);
    assert_eq!(r.headers()["content-type"], "image/svg+xml");
    let served = r.text().await.unwrap();
    assert!(served.contains(">splinetrack fleet</text>"));
    assert_eq!(count_class(&served, "route"), 2);
    assert_eq!(count_class(&served, "tube robot-tube"), 2);
    // a hold label for each hold of the answer's schedules (none when nobody holds)
    let (_, fleet) = json_of(app.post("/v1/fleet/plan", &body).await).await;
    let holds: usize = fleet["robots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["schedule"]["holds"].as_array().unwrap().len())
        .sum();
    assert_eq!(
        texts_of_class(&served, "hold-label").len(),
        holds,
        "{served}"
    );
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_splinetrack"))
        .args(["plot", "examples/fleet-crossing.json"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the splinetrack binary runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        String::from_utf8_lossy(&out.stdout),
        served,
        "the same picture"
    );

    // refused with the fleet endpoint's codes and pointers
    let mut twins = body.clone();
    twins["robots"][1]["id"] = json!("east");
    for path in ["/v1/plot", "/v1/fleet/plan"] {
        let (status, code, pointers, p) = problem_of(app.post(path, &twins).await).await;
        assert_eq!(
            (status, code.as_str()),
            (422, "invalid_document"),
            "{path} {p}"
        );
        assert_eq!(pointers, ["/robots/1/id"], "{path}");
        assert_eq!(p["errors"][0]["code"], "duplicate_id", "{path}");
    }
    let mut outside = body.clone();
    outside["robots"][0]["goal"] = json!([30, 5]);
    let (status, _, pointers, p) = problem_of(app.post("/v1/plot", &outside).await).await;
    assert_eq!(status, 422, "{p}");
    assert_eq!(pointers, ["/robots/0/goal"]);
    assert_eq!(p["errors"][0]["code"], "goal_outside");
    let mut unknown = body.clone();
    unknown["robots"][0]["colour"] = json!("red");
    let (status, code, _, _) = problem_of(app.post("/v1/plot", &unknown).await).await;
    assert_eq!((status, code.as_str()), (400, "schema_mismatch"));
    let mut cfg = config();
    cfg.limits.max_fleet_robots = 1;
    let small = spawn_config(cfg).await;
    let (status, code, pointers, _) = problem_of(small.post("/v1/plot", &body).await).await;
    assert_eq!(
        (status, code.as_str(), pointers.as_slice()),
        (413, "too_large", &["/robots".to_string()][..])
    );
    assert_statuses_declared(&app).await;
    assert_statuses_declared(&small).await;
}
