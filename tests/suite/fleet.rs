//! Fleets: `POST /v1/fleet/plan` and `splinetrack fleet` — every robot's plan and schedule, checked
//! here independently of the core: each robot's reference is rebuilt from the answer's documents
//! (its scenario's Bézier segments and its schedule, as docs/fleets.md defines them) and the fleet's
//! distances are checked densely.

use std::time::Duration;

use crate::helpers::*;
use serde_json::{json, Value};

/// The tube parameters of the examples: a robot of radius 0.35 m (clearance), a tube of 0.15 m.
fn params() -> Value {
    json!({"clearance": 0.35, "certificate": "tube", "tube_radius": 0.15, "max_speed": 2.0,
           "disturbance_bound": 0.05})
}

/// Two 3 m aisles crossing at (10, 5).
fn plus() -> Value {
    json!({"boundary": [[0, 3.5], [8.5, 3.5], [8.5, 0], [11.5, 0], [11.5, 3.5], [20, 3.5], [20, 6.5],
                        [11.5, 6.5], [11.5, 10], [8.5, 10], [8.5, 6.5], [0, 6.5]]})
}

/// A main aisle 4 m wide and a side aisle 3 m wide up from it.
fn tee() -> Value {
    json!({"boundary": [[0, 0], [20, 0], [20, 4], [11, 4], [11, 12], [8, 12], [8, 4], [0, 4]]})
}

fn request(map: Value, robots: Value) -> Value {
    json!({"map": map, "speed": 1.0, "parameters": params(), "robots": robots})
}

fn lerp(a: &[f64; 2], b: &[f64; 2], s: f64) -> [f64; 2] {
    [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]
}

/// A robot's reference on the shared clock, rebuilt from its answer: its plan's segments, delayed
/// by `start_delay` and paused by every hold (docs/fleets.md).
struct Reference {
    segments: Vec<(Vec<[f64; 2]>, f64)>,
    start_delay: f64,
    holds: Vec<(f64, f64)>,
}

impl Reference {
    fn of(robot: &Value) -> Reference {
        let segments = robot["plan"]["scenario"]["segments"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| {
                let pts = s["control_points"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
                    .collect();
                (pts, s["duration"].as_f64().unwrap())
            })
            .collect();
        let schedule = &robot["schedule"];
        Reference {
            segments,
            start_delay: schedule["start_delay"].as_f64().unwrap(),
            holds: schedule["holds"]
                .as_array()
                .unwrap()
                .iter()
                .map(|h| (h["t"].as_f64().unwrap(), h["duration"].as_f64().unwrap()))
                .collect(),
        }
    }

    /// The plan's reference at plan time `tau` (at rest at the goal after the end).
    fn planned(&self, mut tau: f64) -> [f64; 2] {
        for (pts, t) in &self.segments {
            if tau <= *t {
                let mut w = pts.clone();
                let s = (tau / t).clamp(0.0, 1.0);
                for level in 1..w.len() {
                    for i in 0..w.len() - level {
                        w[i] = lerp(&w[i], &w[i + 1], s);
                    }
                }
                return w[0];
            }
            tau -= t;
        }
        *self.segments.last().unwrap().0.last().unwrap()
    }

    /// At shared time `t`: the plan's reference at `t − start_delay − (hold time before t)`.
    fn at(&self, t: f64) -> [f64; 2] {
        let held: f64 = self.holds.iter().map(|&(h, d)| (t - h).clamp(0.0, d)).sum();
        self.planned((t - self.start_delay - held).max(0.0))
    }

    fn end(&self) -> f64 {
        self.start_delay
            + self.holds.iter().map(|h| h.1).sum::<f64>()
            + self.segments.iter().map(|s| s.1).sum::<f64>()
    }
}

/// The smallest `‖p_i − p_j‖ − (reach_i + reach_j)` over every pair, sampled every `dt` up to the
/// last robot's end (after which every robot is parked).
pub(crate) fn dense_margin(answer: &Value, reach: f64, dt: f64) -> f64 {
    let refs: Vec<Reference> = answer["robots"]
        .as_array()
        .unwrap()
        .iter()
        .map(Reference::of)
        .collect();
    let end = refs.iter().map(Reference::end).fold(0.0, f64::max);
    let steps = (end / dt).ceil() as usize + 1;
    let mut worst = f64::INFINITY;
    for k in 0..=steps {
        let t = (k as f64 * dt).min(end);
        let at: Vec<[f64; 2]> = refs.iter().map(|r| r.at(t)).collect();
        for j in 0..at.len() {
            for i in 0..j {
                let d = ((at[i][0] - at[j][0]).powi(2) + (at[i][1] - at[j][1]).powi(2)).sqrt();
                worst = worst.min(d - 2.0 * reach);
            }
        }
    }
    worst
}

fn separation(answer: &Value) -> (f64, f64) {
    let s = &answer["separation"];
    (
        s["min_margin"].as_f64().unwrap(),
        s["lower_bound"].as_f64().unwrap(),
    )
}

#[tokio::test]
async fn a_crossing_is_scheduled_and_keeps_its_certified_margin_at_every_moment() {
    let app = spawn().await;
    let (status, answer) = json_of(
        app.post("/v1/fleet/plan", &example("fleet-crossing.json"))
            .await,
    )
    .await;
    assert_eq!(status, 200, "{answer}");
    let (margin, lower) = separation(&answer);
    assert!(lower >= 0.0 && margin >= lower, "{answer}");
    // rebuilt independently from the documents and sampled every millisecond: never closer
    // than both reaches (0.5 m each), and never below the certified bound
    let dense = dense_margin(&answer, 0.5, 1e-3);
    assert!(dense >= lower - 1e-9, "{dense} < {lower}");
    assert!(
        dense <= margin + 1e-3,
        "the reported minimum is near the dense one: {dense}, {margin}"
    );
    // the first robot planned runs as if alone; the second pays for the crossing, if anything
    assert_eq!(answer["order"], json!(["east", "north"]));
    assert_eq!(answer["robots"][0]["delay"], 0.0);
    assert!(answer["robots"][1]["delay"].as_f64().unwrap() >= 0.0);
    assert_eq!(answer["separation"]["pair"], json!(["east", "north"]));
    // every route is certified, and stored like a plan's
    for r in answer["robots"].as_array().unwrap() {
        assert_eq!(r["plan"]["result"]["status"], "certified");
        let id = r["plan"]["result"]["id"].as_str().unwrap();
        let got = app.get(&format!("/v1/scenarios/{id}")).await;
        assert_eq!(got.status(), 200);
    }
    // fleet requests are counted and timed by route, as every request is
    let metrics = app.get("/metrics").await.text().await.unwrap();
    assert!(
        metrics.contains(r#"method="POST",route="/v1/fleet/plan",status="200""#),
        "{metrics}"
    );
}

/// `priority` decides who is planned first (and so never waits for the other): in request order
/// the crossing's first robot; with the higher priority the second. The answer keeps the
/// request's order.
#[tokio::test]
async fn priority_decides_who_waits() {
    let app = spawn().await;
    let mut body = example("fleet-crossing.json");
    let (status, plain) = json_of(app.post("/v1/fleet/plan", &body).await).await;
    assert_eq!(status, 200, "{plain}");
    assert_eq!(plain["order"], json!(["east", "north"]), "{plain}");
    assert_eq!(plain["robots"][0]["delay"], 0.0);
    body["robots"][1]["priority"] = json!(1);
    let (status, ranked) = json_of(app.post("/v1/fleet/plan", &body).await).await;
    assert_eq!(status, 200, "{ranked}");
    assert_eq!(ranked["robots"][0]["id"], plain["robots"][0]["id"]);
    assert_eq!(ranked["order"], json!(["north", "east"]), "{ranked}");
    assert_eq!(ranked["robots"][1]["delay"], 0.0);
    let (margin, lower) = separation(&ranked);
    assert!(lower >= 0.0 && margin >= lower);
    assert!(dense_margin(&ranked, 0.5, 1e-3) >= lower - 1e-9);
    // a priority is a whole number from 0
    body["robots"][1]["priority"] = json!(-1);
    let (status, problem) = json_of(app.post("/v1/fleet/plan", &body).await).await;
    assert_eq!(status, 400, "{problem}");
    assert_eq!(
        problem["errors"][0]["pointer"], "/robots/1/priority",
        "{problem}"
    );
}

#[tokio::test]
async fn the_cli_prints_what_the_service_answers() {
    let app = spawn().await;
    let (_, served) = json_of(
        app.post("/v1/fleet/plan", &example("fleet-crossing.json"))
            .await,
    )
    .await;
    let printed = cli_json(&["fleet", "examples/fleet-crossing.json"]);
    assert_eq!(printed["separation"], served["separation"]);
    for (a, b) in printed["robots"]
        .as_array()
        .unwrap()
        .iter()
        .zip(served["robots"].as_array().unwrap())
    {
        assert_eq!(a["id"], b["id"]);
        assert_eq!(a["schedule"], b["schedule"]);
        assert_eq!(a["plan"]["scenario"], b["plan"]["scenario"]);
    }
    // a bad document exits with status 2 and the service's codes
    let dir = std::env::temp_dir().join(format!("splinetrack-fleet-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("twins.json");
    let twins = request(
        plus(),
        json!([{"id": "a", "start": [2, 5], "goal": [18, 5]},
               {"id": "a", "start": [10, 1], "goal": [10, 9]}]),
    );
    std::fs::write(&path, twins.to_string()).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_splinetrack"))
        .args(["fleet", path.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err: Value = serde_json::from_slice(&out.stderr).unwrap();
    assert_eq!(err["errors"][0]["code"], "duplicate_id", "{err}");
    assert_eq!(err["errors"][0]["pointer"], "/robots/1/id", "{err}");
}

#[tokio::test]
async fn a_head_on_encounter_in_a_wide_aisle_is_passed_and_the_answer_reports_its_cost() {
    let app = spawn().await;
    let body = request(
        tee(),
        json!([{"id": "through", "start": [1, 2], "goal": [19, 2]},
               {"id": "joining", "start": [9.5, 10], "goal": [2, 2]}]),
    );
    let (status, answer) = json_of(app.post("/v1/fleet/plan", &body).await).await;
    assert_eq!(status, 200, "{answer}");
    let (_, lower) = separation(&answer);
    assert!(lower >= 0.0);
    assert!(dense_margin(&answer, 0.5, 1e-3) >= lower - 1e-9);
    assert_eq!(answer["order"], json!(["through", "joining"]));
    assert_eq!(answer["replans"], 0);
    // every robot's arrival is its time alone plus its delay, and the fleet's sums add up
    let q = &answer["quality"];
    let mut sum = 0.0;
    for r in answer["robots"].as_array().unwrap() {
        let (arrival, alone, delay) = (
            r["arrival"].as_f64().unwrap(),
            r["alone"].as_f64().unwrap(),
            r["delay"].as_f64().unwrap(),
        );
        assert!(
            alone > 0.0 && delay >= 0.0 && (arrival - alone - delay).abs() < 1e-9,
            "{r}"
        );
        sum += arrival;
    }
    assert!(
        (q["sum_of_costs"].as_f64().unwrap() - sum).abs() < 1e-9,
        "{q}"
    );
    assert!(
        q["sum_of_costs_ratio"].as_f64().unwrap() >= 1.0 - 1e-12,
        "{q}"
    );
}

/// A robot parked at its goal on another's route: the other passes beside it where the aisle
/// leaves room, and is refused, naming both and the corridor, where no order helps.
#[tokio::test]
async fn a_robot_parked_on_another_route_is_passed_beside_or_refused_naming_the_corridor() {
    let app = spawn().await;
    // in the tee, `first` parks in the middle of the 4 m main aisle: `second` passes beside it
    let body = request(
        tee(),
        json!([{"id": "first", "start": [9.5, 10], "goal": [10, 2]},
               {"id": "second", "start": [1, 2], "goal": [19, 2]}]),
    );
    let (status, answer) = json_of(app.post("/v1/fleet/plan", &body).await).await;
    assert_eq!(status, 200, "{answer}");
    let (_, lower) = separation(&answer);
    assert!(lower >= 0.0);
    assert!(dense_margin(&answer, 0.5, 1e-3) >= lower - 1e-9);
    // in a one-lane corridor where `first` waits at its start on the way of `second` and parks
    // on it too, no order helps: refused, naming both and the corridor
    let corridor = json!({"boundary": [[0, 0], [20, 0], [20, 1.6], [0, 1.6]]});
    let body = request(
        corridor,
        json!([{"id": "first", "start": [12, 0.8], "goal": [10, 0.8]},
               {"id": "second", "start": [1, 0.8], "goal": [19, 0.8]}]),
    );
    let (status, code, pointers, p) = problem_of(app.post("/v1/fleet/plan", &body).await).await;
    assert_eq!((status, code.as_str()), (422, "invalid_document"), "{p}");
    assert_eq!(pointers.len(), 1, "{p}");
    assert_eq!(p["errors"][0]["code"], "not_separable");
    let message = p["errors"][0]["message"].as_str().unwrap();
    for part in ["`second`", "`first`", "y ∈ [0.00, 1.60]"] {
        assert!(message.contains(part), "{part}: {message}");
    }
}

/// A request, its status, and `(code, pointer)` of errors it must have.
type Case = (Value, u16, Vec<(&'static str, &'static str)>);

#[tokio::test]
async fn bad_fleets_are_refused_with_pointers() {
    let app = spawn().await;
    let cases: Vec<Case> = vec![
        (
            request(
                plus(),
                json!([{"id": "a", "start": [2, 5], "goal": [18, 5]},
                       {"id": "a", "start": [10, 1], "goal": [10, 9]}]),
            ),
            422,
            vec![("duplicate_id", "/robots/1/id")],
        ),
        (
            request(
                plus(),
                json!([{"id": "a", "start": [2, 5], "goal": [18, 5]},
                       {"id": "b", "start": [2.6, 5], "goal": [18, 4.2]}]),
            ),
            422,
            vec![
                ("too_close", "/robots/1/start"),
                ("too_close", "/robots/1/goal"),
            ],
        ),
        (
            request(
                plus(),
                json!([{"id": "a", "start": [2, 1], "goal": [18, 5]}]),
            ),
            422,
            vec![("start_outside", "/robots/0/start")],
        ),
        (
            request(
                plus(),
                json!([{"id": "a", "start": [2, 5], "goal": [30, 5]}]),
            ),
            422,
            vec![("goal_outside", "/robots/0/goal")],
        ),
        (
            json!({"map": plus(), "speed": 1.0, "parameters": {"clearance": 0.35},
                   "robots": [{"id": "a", "start": [2, 5], "goal": [18, 5]},
                              {"id": "b", "start": [10, 1], "goal": [10, 9]}]}),
            422,
            vec![("tube_required", "/parameters/certificate")],
        ),
        (
            request(
                plus(),
                json!([{"id": "a", "start": [2, 5], "goal": [18, 5],
                        "parameters": {"tube_radius": -1}, "speed": 0}]),
            ),
            422,
            vec![
                ("non_positive", "/robots/0/speed"),
                ("non_positive", "/robots/0/parameters/tube_radius"),
            ],
        ),
        (
            request(
                plus(),
                json!([{"id": "", "start": [2, 5, 1], "goal": [18, 5]}]),
            ),
            422,
            vec![
                ("too_small", "/robots/0/id"),
                ("dimension_mismatch", "/robots/0/start"),
            ],
        ),
        (
            request(plus(), json!([])),
            422,
            vec![("too_small", "/robots")],
        ),
    ];
    for (body, want_status, want) in cases {
        let (status, _, _, p) = problem_of(app.post("/v1/fleet/plan", &body).await).await;
        assert_eq!(status, want_status, "{p}");
        let got: Vec<(String, String)> = p["errors"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| {
                (
                    e["code"].as_str().unwrap().to_string(),
                    e["pointer"].as_str().unwrap().to_string(),
                )
            })
            .collect();
        for (code, pointer) in want {
            assert!(
                got.iter().any(|(c, q)| c == code && q == pointer),
                "{code} at {pointer} not in {got:?}"
            );
        }
    }
    // more robots than the limit: 413
    let mut cfg = config();
    cfg.limits.max_fleet_robots = 1;
    let small = spawn_config(cfg).await;
    let body = request(
        plus(),
        json!([{"id": "a", "start": [2, 5], "goal": [18, 5]},
               {"id": "b", "start": [10, 1], "goal": [10, 9]}]),
    );
    let (status, code, pointers, _) = problem_of(small.post("/v1/fleet/plan", &body).await).await;
    assert_eq!((status, code.as_str()), (413, "too_large"));
    assert_eq!(pointers, ["/robots"]);
    // an unknown member is a schema mismatch
    let mut extra = request(
        plus(),
        json!([{"id": "a", "start": [2, 5], "goal": [18, 5]}]),
    );
    extra["robots"][0]["rank"] = json!(1);
    let (status, code, _, _) = problem_of(app.post("/v1/fleet/plan", &extra).await).await;
    assert_eq!((status, code.as_str()), (400, "schema_mismatch"));
    // every status answered is declared in the OpenAPI document for its route
    assert_statuses_declared(&app).await;
    assert_statuses_declared(&small).await;
}

#[tokio::test]
async fn a_fleet_past_its_deadline_stops() {
    let mut cfg = config();
    // the fleet below takes about 200 ms on a quiet 2-core machine (debug build): a tenth of
    // that is past the deadline on any machine
    cfg.deadline = Duration::from_millis(20);
    let app = spawn_config(cfg).await;
    // twelve robots across the 20-pillar room, each planned through its cells in turn
    let robots: Vec<Value> = (0..12)
        .map(|i| {
            let x = 1.0 + 2.4 * i as f64;
            json!({"id": format!("r{i}"), "start": [x, 1.0], "goal": [x + 1.0, 19.0]})
        })
        .collect();
    let body = json!({"map": maps::room_with_pillars(), "speed": 1.0, "parameters": params(),
                      "robots": robots});
    let (status, code, _, p) = problem_of(app.post("/v1/fleet/plan", &body).await).await;
    assert_eq!((status, code.as_str()), (503, "deadline_exceeded"), "{p}");
}

/// `examples/fleet-warehouse.json`: eight robots in the 50 m × 24 m warehouse (a follower behind
/// its leader in the bottom aisle, robots along three aisles in both directions, one joining an
/// aisle from the cross aisle, one running up the cross aisle across all of them): every route
/// certified, and the fleet separated at every moment.
#[tokio::test]
async fn eight_robots_in_the_warehouse_are_separated() {
    let app = spawn().await;
    let body = example("fleet-warehouse.json");
    assert_eq!(body["robots"].as_array().unwrap().len(), 8);
    let (status, answer) = json_of(app.post("/v1/fleet/plan", &body).await).await;
    assert_eq!(status, 200, "{answer}");
    for r in answer["robots"].as_array().unwrap() {
        assert_eq!(r["plan"]["result"]["status"], "certified", "{}", r["id"]);
    }
    let (margin, lower) = separation(&answer);
    assert!(lower >= 0.0 && margin >= lower);
    // clearance 0.55 + tube 0.15 for every robot
    let dense = dense_margin(&answer, 0.7, 5e-3);
    assert!(dense >= lower - 1e-9, "{dense} < {lower}");
    assert_eq!(answer["replans"], 0);
}

/// A start in the middle of the warehouse's top aisle, 1.8 m from every wall, lies within 0.7 m
/// of an edge of every cell the map is cut into (the aisle is cut lengthwise): a cell is grown
/// around it, and the robot is planned, alone and in the fleet.
#[tokio::test]
async fn a_start_in_a_wide_aisle_that_no_cell_holds_with_its_margin_gets_a_cell_of_its_own() {
    use splinetrack_core::cancel::Cancel;
    use splinetrack_core::geometry::{decompose, uncovered, P2};
    use splinetrack_documents::{validate_decompose_request, DecomposeRequestDoc};
    let mut body = example("fleet-warehouse.json");
    let start = [15.9, 22.0];
    // the cells of the map alone leave it uncovered with its margin (else this tests nothing)
    let doc: DecomposeRequestDoc = serde_json::from_value(json!({"map": body["map"]})).unwrap();
    let space = validate_decompose_request(&doc, &Default::default())
        .unwrap()
        .space;
    let cells = decompose(&space, &Default::default(), &Cancel::never())
        .unwrap()
        .cells;
    let p = P2::new(start[0], start[1]);
    assert_eq!(uncovered(&cells, &[(p, 0.7)]), [p]);
    assert!(
        uncovered(&cells, &[(p, 0.0)]).is_empty(),
        "it is in the free space"
    );
    body["robots"][7]["start"] = json!(start);
    let app = spawn().await;
    let (status, answer) = json_of(app.post("/v1/fleet/plan", &body).await).await;
    assert_eq!(status, 200, "{answer}");
    let robot = &answer["robots"][7];
    assert_eq!(robot["plan"]["result"]["status"], "certified", "{robot}");
    let first = &robot["plan"]["scenario"]["segments"][0]["control_points"][0];
    assert_eq!(first, &json!(start), "{robot}");
    let (margin, lower) = separation(&answer);
    assert!(lower >= 0.0 && margin >= lower);
    // alone, through POST /v1/plan
    let plan = json!({"map": body["map"], "start": start, "goal": body["robots"][7]["goal"],
                      "speed": body["speed"], "parameters": body["parameters"]});
    let (status, planned) = json_of(app.post("/v1/plan", &plan).await).await;
    assert_eq!(status, 200, "{planned}");
    assert_eq!(planned["result"]["status"], "certified", "{planned}");
}

/// The warehouse fleet simulated together through `POST /v1/fleet/rollouts`: uniform noise at the
/// disturbance bound, every robot starting anywhere in its tube — no wall collision, no contact
/// between robots, every robot in its tube at every step and arrived within it of its goal.
#[tokio::test]
async fn the_warehouse_fleet_simulated_under_noise_at_the_bound_never_touches() {
    let app = spawn().await;
    let (status, fleet) = json_of(
        app.post("/v1/fleet/plan", &example("fleet-warehouse.json"))
            .await,
    )
    .await;
    assert_eq!(status, 200, "{fleet}");
    let body = json!({"fleet": fleet, "rollout": {
        "noise": {"kind": "uniform", "bound": 0.05, "seed": 7}, "start": "tube", "seed": 11,
        "sample_every": 100}});
    let (status, r) = json_of(app.post("/v1/fleet/rollouts", &body).await).await;
    assert_eq!(status, 200, "{r}");
    assert_eq!(
        r["summary"].as_object().map(|s| (
            &s["wall_collisions"],
            &s["robot_contacts"],
            &s["arrived"]
        )),
        Some((&json!(0), &json!(0), &json!(8))),
        "{}",
        r["summary"]
    );
    let robots = r["robots"].as_array().unwrap();
    let ids: Vec<&Value> = robots.iter().map(|a| &a["id"]).collect();
    let planned: Vec<&Value> = fleet["robots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| &a["id"])
        .collect();
    assert_eq!(ids, planned);
    for a in robots {
        assert_eq!(a["started_in_tube"], true, "{}", a["id"]);
        assert_eq!(a["tube_held"], true, "{}", a["id"]);
        assert!(a["final_error"].as_f64().unwrap() <= 0.15, "{}", a["id"]);
        // the paths are thinned to every 100th step, the first and the last kept
        let path = a["path"].as_array().unwrap();
        let dt = path[1][0].as_f64().unwrap() - path[0][0].as_f64().unwrap();
        assert!((dt - 1.0).abs() < 1e-9, "{dt}");
    }
    // every pair once; none closer than both footprints
    let pairs = r["pairs"].as_array().unwrap();
    assert_eq!(pairs.len(), 28);
    let closest = pairs
        .iter()
        .map(|p| p["min_distance"].as_f64().unwrap())
        .fold(f64::INFINITY, f64::min);
    // they pass within a few footprints of each other: the test is not vacuous
    assert!((0.0..2.5).contains(&closest), "{closest}");
    assert_eq!(r["summary"]["min_distance"].as_f64(), Some(closest));
}

/// The rollout measures what happens: the crossing with its second robot given the first one's
/// plan and schedule puts the robots on each other, and the CLI prints what the service answers.
#[tokio::test]
async fn a_fleet_rollout_reports_the_contacts_of_a_fleet_that_is_not_separated() {
    let app = spawn().await;
    let (_, fleet) = json_of(
        app.post("/v1/fleet/plan", &example("fleet-crossing.json"))
            .await,
    )
    .await;
    let mut plain = fleet.clone();
    plain["robots"][1]["plan"] = fleet["robots"][0]["plan"].clone();
    plain["robots"][1]["schedule"] = fleet["robots"][0]["schedule"].clone();
    let mut outcome = Vec::new();
    for f in [&fleet, &plain] {
        let body = json!({"fleet": f, "rollout": {"sample_every": 1000}});
        let (status, r) = json_of(app.post("/v1/fleet/rollouts", &body).await).await;
        assert_eq!(status, 200, "{r}");
        outcome.push(r);
    }
    assert_eq!(outcome[0]["summary"]["robot_contacts"], 0);
    assert_eq!(outcome[1]["summary"]["robot_contacts"], 1);
    assert!(outcome[1]["pairs"][0]["min_distance"].as_f64().unwrap() < 0.0);
    assert_eq!(outcome[1]["pairs"][0]["a"], "east");
    assert_eq!(outcome[1]["pairs"][0]["b"], "north");
    // the same document through the CLI: the same answer (nothing here is random)
    let dir =
        std::env::temp_dir().join(format!("splinetrack-fleet-rollout-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("rollout.json");
    let body = json!({"fleet": fleet, "rollout": {"sample_every": 1000}});
    std::fs::write(&path, body.to_string()).unwrap();
    let printed = cli_json(&["fleet-rollout", path.to_str().unwrap()]);
    assert_eq!(printed, outcome[0]);
    // and its animation: SMIL, no script, the contact of the unscheduled fleet in its subtitle
    for (f, contacts) in [(&fleet, "0 robot contacts"), (&plain, "1 robot contact")] {
        std::fs::write(&path, json!({"fleet": f}).to_string()).unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_splinetrack"))
            .args(["fleet-rollout", path.to_str().unwrap(), "--svg"])
            .output()
            .unwrap();
        assert!(out.status.success());
        let svg = String::from_utf8(out.stdout).unwrap();
        assert!(
            svg.starts_with("<?xml") && svg.contains("<animate"),
            "{svg:.300}"
        );
        assert!(!svg.contains("<script"));
        assert!(svg.contains(contacts), "{contacts}: {svg:.600}");
    }
}

#[tokio::test]
async fn bad_fleet_rollouts_are_refused_with_pointers() {
    let app = spawn().await;
    let (_, fleet) = json_of(
        app.post("/v1/fleet/plan", &example("fleet-crossing.json"))
            .await,
    )
    .await;
    let mut cases: Vec<(Value, u16, &str, String)> = Vec::new();
    let mut twins = fleet.clone();
    twins["robots"][1]["id"] = twins["robots"][0]["id"].clone();
    cases.push((twins, 422, "duplicate_id", "/fleet/robots/1/id".into()));
    let mut early = fleet.clone();
    early["robots"][0]["schedule"]["start_delay"] = json!(-1.0);
    cases.push((
        early,
        422,
        "negative",
        "/fleet/robots/0/schedule/start_delay".into(),
    ));
    // a hold that does not begin when the reference reaches the end of its segment
    let mut held = fleet.clone();
    held["robots"][0]["schedule"]["holds"] = json!([{"t": 0.5, "duration": 1.0, "segment": 0}]);
    cases.push((
        held,
        422,
        "out_of_range",
        "/fleet/robots/0/schedule/holds/0/t".into(),
    ));
    let mut last = fleet.clone();
    let n = last["robots"][0]["plan"]["scenario"]["segments"]
        .as_array()
        .unwrap()
        .len();
    last["robots"][0]["schedule"]["holds"] = json!([{"t": 1.0, "duration": 1.0, "segment": n - 1}]);
    cases.push((
        last,
        422,
        "out_of_range",
        "/fleet/robots/0/schedule/holds/0/segment".into(),
    ));
    // a scenario that no longer certifies: its robot named
    let mut fast = fleet.clone();
    fast["robots"][0]["plan"]["scenario"]["segments"][0]["duration"] = json!(0.01);
    cases.push((fast, 422, "uncertified_route", "/fleet/robots/0".into()));
    // a segment index at the end of the integers
    let mut huge = fleet.clone();
    huge["robots"][0]["schedule"]["holds"] =
        json!([{"t": 1.0, "duration": 1.0, "segment": u64::MAX}]);
    cases.push((
        huge,
        422,
        "out_of_range",
        "/fleet/robots/0/schedule/holds/0/segment".into(),
    ));
    let mut unknown = fleet.clone();
    unknown["robots"][0]["schedule"]["pause"] = json!(1.0);
    cases.push((
        unknown,
        400,
        "schema_mismatch",
        "/fleet/robots/0/schedule/pause".into(),
    ));
    for (f, status, code, pointer) in cases {
        let body = json!({"fleet": f, "rollout": {}});
        let (got, problem) = json_of(app.post("/v1/fleet/rollouts", &body).await).await;
        assert_eq!(got, status, "{code}: {problem}");
        let errors = problem["errors"].as_array().unwrap();
        assert!(
            errors
                .iter()
                .any(|e| e["code"] == code && e["pointer"] == pointer.as_str()),
            "{code} at {pointer}: {problem}"
        );
    }
    // more robots × steps than the positions a fleet rollout keeps
    let body = json!({"fleet": fleet, "rollout": {"dt": 1e-4, "horizon": 6000.0}});
    let (got, problem) = json_of(app.post("/v1/fleet/rollouts", &body).await).await;
    assert_eq!(got, 413, "{problem}");
    assert_eq!(
        problem["errors"][0]["pointer"], "/rollout/horizon",
        "{problem}"
    );
    // a horizon that stops before the latest schedule ends, and tube starts without tubes
    let body = json!({"fleet": fleet, "rollout": {"horizon": 1.0}});
    let (got, problem) = json_of(app.post("/v1/fleet/rollouts", &body).await).await;
    assert_eq!(got, 422, "{problem}");
    assert_eq!(
        problem["errors"][0]["pointer"], "/rollout/horizon",
        "{problem}"
    );
    let mut cells = fleet.clone();
    let p = cells["robots"][0]["plan"]["scenario"]["parameters"]
        .as_object_mut()
        .unwrap();
    p.insert("certificate".into(), json!("cell"));
    p.remove("tube_radius");
    let body = json!({"fleet": cells, "rollout": {"start": "tube"}});
    let (got, problem) = json_of(app.post("/v1/fleet/rollouts", &body).await).await;
    assert_eq!(got, 422, "{problem}");
    assert!(
        problem["errors"]
            .as_array()
            .unwrap()
            .iter()
            .any(|e| e["code"] == "tube_required"
                && e["pointer"] == "/fleet/robots/0/plan/scenario/parameters/certificate"),
        "{problem}"
    );
}
