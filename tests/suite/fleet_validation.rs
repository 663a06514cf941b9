//! A fleet's robots validated before any planning (`POST /v1/fleet/plan`): every start, goal and
//! id checked at once, each error with its code, its pointer and a message that says what is
//! wrong — the obstacle, the map's extent, the distance to the nearest wall and the margin.

use base64::Engine;
use serde_json::{json, Value};

use crate::helpers::*;

/// A robot of radius 0.35 m with a tube of 0.15 m: a route margin of 0.5 m.
fn params() -> Value {
    json!({"clearance": 0.35, "certificate": "tube", "tube_radius": 0.15, "max_speed": 2.0,
           "disturbance_bound": 0.05})
}

/// A 20 m × 10 m room with a 4 m × 2 m obstacle in its middle.
fn room() -> Value {
    json!({"boundary": [[0, 0], [20, 0], [20, 10], [0, 10]],
           "holes": [[[8, 4], [12, 4], [12, 6], [8, 6]]]})
}

fn request(map: Value, robots: Value) -> Value {
    json!({"map": map, "speed": 1.0, "parameters": params(), "robots": robots})
}

/// `(code, pointer, message)` of every error of a 422.
async fn refused(app: &TestApp, body: &Value) -> Vec<(String, String, String)> {
    let (status, code, _, p) = problem_of(app.post("/v1/fleet/plan", body).await).await;
    assert_eq!((status, code.as_str()), (422, "invalid_document"), "{p}");
    p["errors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            let s = |k: &str| e[k].as_str().unwrap().to_string();
            (s("code"), s("pointer"), s("message"))
        })
        .collect()
}

#[tokio::test]
async fn a_start_in_an_obstacle_and_a_goal_off_the_map_get_one_answer_naming_both() {
    let app = spawn().await;
    let body = request(
        room(),
        json!([{"id": "a", "start": [10, 5], "goal": [18, 8]},
               {"id": "b", "start": [2, 2], "goal": [30, 5]}]),
    );
    let errors = refused(&app, &body).await;
    let at: Vec<(&str, &str)> = errors
        .iter()
        .map(|(c, p, _)| (c.as_str(), p.as_str()))
        .collect();
    assert_eq!(
        at,
        [
            ("start_outside", "/robots/0/start"),
            ("goal_outside", "/robots/1/goal")
        ],
        "{errors:?}"
    );
    let (obstacle, off) = (&errors[0].2, &errors[1].2);
    assert!(obstacle.contains("inside an obstacle"), "{obstacle}");
    // which obstacle: its extent
    assert!(obstacle.contains("x ∈ [8, 12], y ∈ [4, 6]"), "{obstacle}");
    assert!(off.contains("off the map"), "{off}");
    assert!(off.contains("x ∈ [0, 20], y ∈ [0, 10]"), "{off}");
    assert!(off.contains("`b`"), "the robot is named: {off}");
}

#[tokio::test]
async fn a_start_too_close_to_a_wall_is_told_the_distance_and_the_margin() {
    let app = spawn().await;
    let body = request(
        room(),
        json!([{"id": "a", "start": [0.3, 8], "goal": [18, 8]},
               {"id": "b", "start": [2, 2], "goal": [7.8, 5]}]),
    );
    let errors = refused(&app, &body).await;
    assert_eq!(errors.len(), 2, "{errors:?}");
    let (code, pointer, m) = &errors[0];
    assert_eq!(
        (code.as_str(), pointer.as_str()),
        ("start_outside", "/robots/0/start")
    );
    assert!(m.contains("too close to a wall"), "{m}");
    assert!(m.contains("0.3 m from the nearest wall"), "{m}");
    assert!(m.contains("needs 0.5 m"), "{m}");
    // 0.2 m from the obstacle's wall: named as that obstacle
    let (code, pointer, m) = &errors[1];
    assert_eq!(
        (code.as_str(), pointer.as_str()),
        ("goal_outside", "/robots/1/goal")
    );
    assert!(m.contains("0.2 m from the nearest wall (obstacle"), "{m}");
}

#[tokio::test]
async fn a_hundred_robots_whose_last_goal_is_off_the_map_are_refused_at_that_goal_alone() {
    let app = spawn().await;
    // 100 positions at least 1 m apart and 0.5 m from the walls; robot k goes to the start of
    // robot 98 − k, the last off the map
    let at = |k: usize| json!([1.5 + 1.7 * (k % 10) as f64, 1.0 + 1.5 * (k / 10) as f64]);
    let robots: Vec<Value> = (0..100)
        .map(|k| {
            let goal = if k == 99 { json!([25, 3]) } else { at(98 - k) };
            json!({"id": format!("amr-{k:02}"), "start": at(k), "goal": goal})
        })
        .collect();
    let big = json!({"boundary": [[0, 0], [20, 0], [20, 16], [0, 16]]});
    let errors = refused(&app, &request(big, Value::Array(robots))).await;
    assert_eq!(errors.len(), 1, "{errors:?}");
    let (code, pointer, m) = &errors[0];
    assert_eq!(
        (code.as_str(), pointer.as_str()),
        ("goal_outside", "/robots/99/goal")
    );
    assert!(m.contains("off the map") && m.contains("`amr-99`"), "{m}");
}

#[tokio::test]
async fn control_characters_in_an_id_are_refused_at_the_id() {
    let app = spawn().await;
    let body = request(
        room(),
        json!([{"id": "amr\u{7}1", "start": [2, 2], "goal": [18, 8]},
               {"id": "line\nbreak", "start": [2, 8], "goal": [18, 2]},
               {"id": "zone A/amr-3", "start": [5, 5], "goal": [15, 5]}]),
    );
    let errors = refused(&app, &body).await;
    let at: Vec<(&str, &str)> = errors
        .iter()
        .map(|(c, p, _)| (c.as_str(), p.as_str()))
        .collect();
    assert_eq!(
        at,
        [
            ("out_of_range", "/robots/0/id"),
            ("out_of_range", "/robots/1/id")
        ],
        "{errors:?}"
    );
    for (_, _, m) in &errors {
        assert!(m.contains("control character"), "{m}");
        assert!(
            !m.chars().any(char::is_control),
            "no control character echoed: {m:?}"
        );
    }
}

/// A PGM of `w × h` cells, rows from the bottom, `v(i, j)` each cell's grey value.
fn pgm(w: usize, h: usize, v: impl Fn(usize, usize) -> u8) -> String {
    let mut out = format!("P5\n{w} {h}\n255\n").into_bytes();
    for row in 0..h {
        let j = h - 1 - row;
        out.extend((0..w).map(|i| v(i, j)));
    }
    base64::engine::general_purpose::STANDARD.encode(out)
}

#[tokio::test]
async fn on_a_grid_a_start_in_a_rack_is_inside_an_obstacle_not_outside_the_map() {
    let app = spawn().await;
    // 16 m × 6 m at 0.1 m: a rack against the bottom wall (x ∈ [4, 6], y ∈ [0, 3]), and a wall
    // at x ∈ [12, 12.2] closing off a smaller room to the east
    let image = pgm(160, 60, |i, j| match (i, j) {
        (40..60, 0..30) | (120..122, _) => 0,
        _ => 254,
    });
    let map = json!({"occupancy_grid": {"image": image, "resolution": 0.1, "origin": [0, 0, 0],
                                        "tolerance": 0}});
    let body = request(
        map,
        json!([{"id": "a", "start": [5, 1.5], "goal": [10, 4]},
               {"id": "b", "start": [1, 4], "goal": [14, 3]},
               {"id": "c", "start": [2, 1], "goal": [20, 3]}]),
    );
    let errors = refused(&app, &body).await;
    let at: Vec<(&str, &str)> = errors
        .iter()
        .map(|(c, p, _)| (c.as_str(), p.as_str()))
        .collect();
    assert_eq!(
        at,
        [
            ("start_outside", "/robots/0/start"),
            ("goal_outside", "/robots/1/goal"),
            ("goal_outside", "/robots/2/goal")
        ],
        "{errors:?}"
    );
    let rack = &errors[0].2;
    assert!(rack.contains("inside an obstacle"), "{rack}");
    assert!(!rack.contains("outside the map"), "{rack}");
    let other = &errors[1].2;
    assert!(
        other.contains("another free region than the one used"),
        "{other}"
    );
    let off = &errors[2].2;
    assert!(
        off.contains("x ∈ [0, 16], y ∈ [0, 6]"),
        "the grid's extent: {off}"
    );
}

#[tokio::test]
async fn a_single_plan_too_close_to_a_wall_is_told_the_distance() {
    let app = spawn().await;
    let body = json!({"map": room(), "start": [0.2, 8], "goal": [18, 8], "speed": 1.0,
                      "parameters": {"clearance": 0.35}});
    let (status, _, pointers, p) = problem_of(app.post("/v1/plan", &body).await).await;
    assert_eq!(status, 422, "{p}");
    assert_eq!(pointers, ["/start"], "{p}");
    let m = p["errors"][0]["message"].as_str().unwrap();
    assert_eq!(p["errors"][0]["code"], "start_outside", "{p}");
    assert!(m.contains("0.2 m from the nearest wall"), "{m}");
    assert!(m.contains("needs 0.35 m"), "{m}");
}
