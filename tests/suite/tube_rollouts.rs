//! method §7, "Rollouts": agents drawn in the tube, uniform (bounded) noise, the per-agent tube
//! and error measurements, and the noise documents (old and new forms, bad values).

use nalgebra::{DMatrix, DVector};
use serde_json::{json, Value};
use splinetrack_core::error::ErrorCode;
use splinetrack_core::synthesis::{Controller, Gain};
use splinetrack_core::Limits;
use splinetrack_documents::{
    parse_document, validate_rollout, NoiseDoc, ParseFailureKind, RolloutDoc, RolloutReport,
    RolloutRequestDoc,
};

use crate::helpers::{example, scenario_of as scenario};
use crate::rollouts::{run, run_with, with_rollout};

/// `examples/tube-two-cells-rollout.json`: two cells, a tube of ρ = 0.3 m, `disturbance_bound`
/// 0.2 and `max_speed` 1.5 (γ = (1.5 − 0.75√2)/0.3 ≈ 1.46 in both cells, `β/γ` ≈ 0.19 m), random
/// agents in the tube and uniform noise at the bound.
fn tube_example() -> Value {
    example("tube-two-cells-rollout.json")
}

const RHO: f64 = 0.3;
/// The first control point of segment 0, the centre of the tube region.
const P00: [f64; 2] = [0.5, 1.0];

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn tube_starts_under_uniform_noise_at_the_bound_hold_their_tube_never_collide_and_arrive() {
    let doc = tube_example();
    assert_eq!(
        doc["rollout"]["noise"]["bound"],
        doc["scenario"]["parameters"]["disturbance_bound"]
    );
    let r = run(&doc);
    let s = scenario(&doc["scenario"]);
    let segment_0 = &s.segments()[0];
    assert_eq!(r.agents.len(), 23);
    assert_eq!(r.summary.agents, 23);
    assert_eq!(r.summary.collisions, 0, "{:?}", r.summary);
    assert_eq!(r.summary.arrived, 23, "{:?}", r.summary);
    assert_eq!(r.summary.started_in_tube, Some(23));
    assert_eq!(r.summary.tube_held, Some(23));
    let worst = r.summary.max_error.unwrap();
    assert!(worst <= RHO && worst > 0.5 * RHO, "{worst}");
    for (i, a) in r.agents.iter().enumerate() {
        assert!(a.error.is_none(), "agent {i}: {:?}", a.error);
        assert_eq!(a.start_cell, Some(0), "agent {i}");
        assert_eq!(a.started_in_tube, Some(true), "agent {i}");
        assert_eq!(
            a.tube_held,
            Some(true),
            "agent {i}: max error {}",
            a.max_error
        );
        assert!(
            a.max_error <= RHO * (1.0 + 1e-9),
            "agent {i}: {}",
            a.max_error
        );
        assert!(!a.collided && a.min_clearance >= 0.0, "agent {i}");
        assert!(
            a.arrived && a.final_error <= RHO,
            "agent {i}: {}",
            a.final_error
        );
        assert_eq!(a.decay_bound_held, None, "noise: no decay claim");
        // at τ = T_0 the agent is in cell 1 shrunk by r, and switches at once: T_0 − τ₀ after
        // its start at the closest point τ₀
        let tau0 = segment_0.closest_time(&DVector::from_column_slice(&a.start));
        assert_eq!(a.switches.len(), 1, "agent {i}: {:?}", a.switches);
        let t = a.switches[0].t;
        assert!(
            (t - (4.0 - tau0)).abs() < 1e-9,
            "agent {i}: switch at {t}, τ₀ = {tau0}"
        );
    }
    // the random agents are uniform in the ball of radius ρ around P_{0,0}: inside, and some
    // near its edge (a fifth of the ball's area lies beyond 0.9 ρ)
    let radii: Vec<f64> = r.agents[3..].iter().map(|a| dist(&a.start, &P00)).collect();
    assert!(radii.iter().all(|&d| d <= RHO), "{radii:?}");
    assert!(radii.iter().any(|&d| d > 0.9 * RHO), "{radii:?}");
    // the noise acted: a noiseless run of the same agents takes other paths
    let mut quiet = doc.clone();
    quiet["rollout"].as_object_mut().unwrap().remove("noise");
    let q = run(&quiet);
    assert_ne!(q.agents[0].path, r.agents[0].path);
    assert!(q.agents.iter().all(|a| a.decay_bound_held == Some(true)));
}

/// A unicycle whose limits are the certified `max_speed` v̄ and `v̄/ℓ` never saturates while it
/// stays in its tube (method §7, "Unicycle limits"): the noise moves the body and is not clipped
/// with the command.
#[test]
fn a_unicycle_in_its_tube_under_noise_holds_it_within_limits_of_max_speed() {
    let mut doc = tube_example();
    let lookahead = 0.1;
    doc["rollout"]["model"] = json!({"kind": "unicycle", "lookahead": lookahead,
                                     "max_speed": 1.5, "max_turn_rate": 1.5 / lookahead});
    let r = run(&doc);
    assert_eq!(r.summary.tube_held, Some(23), "{:?}", r.summary);
    assert_eq!(r.summary.collisions, 0);
    for (i, a) in r.agents.iter().enumerate() {
        assert_eq!(a.saturated_steps, Some(0), "agent {i}");
        assert!(a.arrived && a.final_error <= RHO, "agent {i}");
        assert_eq!(a.path[0].len(), 4, "rows [t, q_x, q_y, θ]");
    }
    // tighter limits do saturate, and are counted
    doc["rollout"]["model"]["max_speed"] = json!(0.8);
    let limited = run(&doc);
    assert!(limited
        .agents
        .iter()
        .all(|a| a.saturated_steps.unwrap() > 0));
}

#[test]
fn an_agent_outside_its_tube_is_simulated_and_reported_outside_its_certificate() {
    let doc = with_rollout(
        tube_example(),
        json!({"agents": [{"start": [0.2, 0.2]}, {"start": [0.5, 1.1]}], "horizon": 12}),
    );
    let r = run(&doc);
    let (out, inside) = (&r.agents[0], &r.agents[1]);
    let s = scenario(&doc["scenario"]);
    let x0 = DVector::from_vec(vec![0.2, 0.2]);
    let e0 = (s.segments()[0].eval(s.segments()[0].closest_time(&x0)) - &x0).norm();
    assert!(e0 > RHO, "the test needs a start outside the tube: {e0}");
    assert!(
        out.error.is_none() && !out.path.is_empty(),
        "it is simulated"
    );
    assert_eq!(out.start_cell, Some(0));
    assert_eq!(out.started_in_tube, Some(false));
    assert_eq!(out.tube_held, Some(false));
    assert!(
        (out.max_error - e0).abs() < 1e-12,
        "{} vs {e0}",
        out.max_error
    );
    assert_eq!(inside.started_in_tube, Some(true));
    assert_eq!(inside.tube_held, Some(true));
    assert!(inside.max_error <= 0.1 + 1e-12, "{}", inside.max_error);
    assert_eq!(r.summary.started_in_tube, Some(1));
    assert_eq!(r.summary.tube_held, Some(1));
    assert_eq!(r.summary.max_error, Some(out.max_error));
    // an unstable (uncertified) gain leaves the tube of an agent that starts in it
    let g = DMatrix::from_diagonal_element(2, 2, 0.5);
    let unstable: Vec<Controller> = (0..2)
        .map(|_| Controller {
            gain: Gain::from_g(g.clone(), s.dynamics(), 3),
            gamma: 0.5,
        })
        .collect();
    let r = run_with(
        &s,
        &unstable,
        &json!({"agents": [{"start": [0.5, 1.1]}], "horizon": 8}),
    );
    assert_eq!(r.agents[0].started_in_tube, Some(true));
    assert_eq!(r.agents[0].tube_held, Some(false));
    assert!(r.agents[0].max_error > RHO);
}

/// Cell certificates report `max_error` but no tube.
#[test]
fn a_cell_certificate_reports_the_largest_error_and_no_tube() {
    let r = run(&with_rollout(
        example("worked-example-1-rollout.json"),
        json!({"agents": [{"start": [0.5, 0.6]}, {"start": [0.05, 1.95]}], "horizon": 6}),
    ));
    // without noise the error only decays (‖e(t)‖ ≤ e^{−γt}‖e(0)‖): the largest is the first
    let on = &r.agents[0];
    assert!(on.max_error < 1e-12, "{}", on.max_error);
    let off = &r.agents[1];
    let s = scenario(&example("worked-example-1.json"));
    let x0 = DVector::from_vec(vec![0.05, 1.95]);
    let e0 = (s.segments()[0].eval(s.segments()[0].closest_time(&x0)) - &x0).norm();
    assert!(
        (off.max_error - e0).abs() < 1e-12,
        "{} vs {e0}",
        off.max_error
    );
    assert_eq!(r.summary.max_error, Some(off.max_error));
    for a in &r.agents {
        assert_eq!((a.started_in_tube, a.tube_held), (None, None));
    }
    assert_eq!(
        (r.summary.started_in_tube, r.summary.tube_held),
        (None, None)
    );
    let text = serde_json::to_value(&r).unwrap();
    assert!(
        text["agents"][0].get("tube_held").is_none(),
        "{}",
        text["agents"][0]
    );
}

#[test]
fn the_noise_form_without_kind_is_gaussian_and_gives_the_same_report_as_before() {
    let old: NoiseDoc = serde_json::from_value(json!({"std": 0.5, "seed": 7})).unwrap();
    let new: NoiseDoc =
        serde_json::from_value(json!({"kind": "gaussian", "std": 0.5, "seed": 7})).unwrap();
    assert_eq!(old, NoiseDoc::gaussian(0.5, 7));
    assert_eq!(old, new);
    let unseeded: NoiseDoc = serde_json::from_value(json!({"std": 0.5})).unwrap();
    assert_eq!(unseeded, NoiseDoc::gaussian(0.5, 0));
    let rollout = |noise: Value| {
        json!({"agents": [{"start": [2.0, 1.0]}], "random_agents": {"count": 1, "seed": 4},
               "noise": noise, "horizon": 2, "sample_every": 100})
    };
    let base = example("worked-example-1-rollout.json");
    let a = run(&with_rollout(
        base.clone(),
        rollout(json!({"std": 0.5, "seed": 7})),
    ));
    let b = run(&with_rollout(
        base,
        rollout(json!({"kind": "gaussian", "std": 0.5, "seed": 7})),
    ));
    assert_eq!(a, b);
    // the random start depends on the draws alone: pinned to the bit, so that a change of the
    // Gaussian draws (their seeding, order or distribution) shows here; the paths also depend on
    // the solver's gain (these are the second-order-cone formulation's, solved in the cell's
    // frame by a kept solver without equilibration: the gain's y entry is not unique, so
    // the solver's path picks it) and on the reference's arithmetic, so they are pinned to 1e-12 (a different draw
    // moves them by centimetres)
    assert_eq!(a.agents[1].start, [0.2792714188326735, 1.7569844031160864]);
    let close = |got: &[f64], want: &[f64]| {
        got.len() == want.len() && got.iter().zip(want).all(|(g, w)| (g - w).abs() <= 1e-12)
    };
    let want = [
        [0.0, 2.0, 1.0],
        [1.0, 2.7601082857670627, 1.0310528918712367],
        [2.0, 3.476756689527143, 1.403377649934954],
    ];
    assert_eq!(a.agents[0].path.len(), want.len());
    for (got, want) in a.agents[0].path.iter().zip(want) {
        assert!(close(got, &want), "{got:?} against {want:?}");
    }
    assert!((a.agents[0].final_error - 0.02348744347136835).abs() < 1e-12);
    assert!(close(
        &a.agents[1].path[2],
        &[2.0, 2.296770854826445, 1.0034860742258194]
    ));
    // written back, the noise says its kind, and reads back the same
    let text = serde_json::to_value(&old).unwrap();
    assert_eq!(text, json!({"kind": "gaussian", "std": 0.5, "seed": 7}));
    assert_eq!(serde_json::from_value::<NoiseDoc>(text).unwrap(), old);
}

/// With `G = 0` the controller feeds the reference's velocity forward only, so along the route
/// `e_{k+1} = e_k + dt · w_k` exactly: the path gives back every noise sample.
#[test]
fn uniform_noise_is_bounded_by_its_bound_reproducible_by_seed_and_uniform() {
    let doc = example("worked-example-1-rollout.json");
    let s = scenario(&doc["scenario"]);
    let feed_forward = [Controller {
        gain: Gain::from_g(DMatrix::zeros(2, 2), s.dynamics(), 3),
        gamma: 1e-9,
    }];
    let (bound, dt) = (0.05, 0.01);
    let rollout = |seed: u64| {
        json!({"agents": [{"start": [0.5, 0.6]}, {"start": [0.5, 0.6]}], "horizon": 3.5,
               "dt": dt, "sample_every": 1,
               "noise": {"kind": "uniform", "bound": bound, "seed": seed}})
    };
    let r = run_with(&s, &feed_forward, &rollout(3));
    let segment = &s.segments()[0];
    let samples: Vec<f64> = r.agents[0]
        .path
        .windows(2)
        .flat_map(|w| {
            let e = |row: &Vec<f64>| {
                let p = segment.eval(row[0]);
                [row[1] - p[0], row[2] - p[1]]
            };
            let (a, b) = (e(&w[0]), e(&w[1]));
            [(b[0] - a[0]) / dt, (b[1] - a[1]) / dt]
        })
        .collect();
    assert_eq!(samples.len(), 2 * 350);
    let largest = samples.iter().fold(0.0f64, |m, w| m.max(w.abs()));
    assert!(largest <= bound * (1.0 + 1e-9), "{largest}");
    assert!(largest > 0.98 * bound, "{largest}");
    let n = samples.len() as f64;
    let mean = samples.iter().sum::<f64>() / n;
    let var = samples.iter().map(|w| (w - mean).powi(2)).sum::<f64>() / n;
    // uniform on [−w̄, w̄]: mean 0, variance w̄²/3 (a Gaussian of the same σ would exceed w̄)
    assert!(mean.abs() < 0.1 * bound, "{mean}");
    assert!((var / (bound * bound / 3.0) - 1.0).abs() < 0.15, "{var}");
    // reproducible by seed, one stream per agent, another seed another path
    assert_eq!(r, run_with(&s, &feed_forward, &rollout(3)));
    assert_ne!(r.agents[0].path, r.agents[1].path);
    assert_ne!(
        r.agents[0].path,
        run_with(&s, &feed_forward, &rollout(4)).agents[0].path
    );
    // a bound of 0 is no noise: the decay bound is checked again
    let zero = run(&with_rollout(
        doc,
        json!({"agents": [{"start": [2.0, 1.0]}], "noise": {"kind": "uniform", "bound": 0}}),
    ));
    assert_eq!(zero.agents[0].decay_bound_held, Some(true));
}

fn rollout_errors(doc: &RolloutDoc, scenario_doc: &Value, base: &str) -> Vec<(ErrorCode, String)> {
    let s = scenario(scenario_doc);
    match validate_rollout(doc, &s, &Limits::default(), base) {
        Ok(_) => Vec::new(),
        Err(e) => e
            .errors()
            .iter()
            .map(|e| (e.code, e.pointer.clone()))
            .collect(),
    }
}

#[test]
fn the_tube_region_needs_a_tube_certificate() {
    let tube: RolloutDoc =
        serde_json::from_value(json!({"random_agents": {"count": 3, "region": "tube"}})).unwrap();
    let cells = example("worked-example-1.json");
    assert_eq!(
        rollout_errors(&tube, &cells, ""),
        [(ErrorCode::OutOfRange, "/random_agents/region".to_string())]
    );
    assert_eq!(
        rollout_errors(&tube, &cells, "/rollout"),
        [(
            ErrorCode::OutOfRange,
            "/rollout/random_agents/region".to_string()
        )]
    );
    assert!(rollout_errors(&tube, &tube_example()["scenario"], "").is_empty());
    // "cells" is the default, with either certificate
    let region_cells: RolloutDoc =
        serde_json::from_value(json!({"random_agents": {"count": 3, "region": "cells"}})).unwrap();
    assert!(rollout_errors(&region_cells, &cells, "").is_empty());
    assert!(rollout_errors(&region_cells, &tube_example()["scenario"], "").is_empty());
}

#[test]
fn bad_noise_values_are_refused_with_code_and_pointer() {
    let cells = example("worked-example-1.json");
    let with_noise = |noise: NoiseDoc| RolloutDoc {
        noise: Some(noise),
        ..RolloutDoc::default()
    };
    let cases = [
        (
            NoiseDoc::uniform(-0.1, 0),
            ErrorCode::Negative,
            "/rollout/noise/bound",
        ),
        (
            NoiseDoc::gaussian(-0.5, 0),
            ErrorCode::Negative,
            "/rollout/noise/std",
        ),
        (
            NoiseDoc::uniform(f64::NAN, 0),
            ErrorCode::NonFinite,
            "/rollout/noise/bound",
        ),
        (
            NoiseDoc::gaussian(f64::INFINITY, 0),
            ErrorCode::NonFinite,
            "/rollout/noise/std",
        ),
    ];
    for (noise, code, pointer) in cases {
        assert_eq!(
            rollout_errors(&with_noise(noise.clone()), &cells, "/rollout"),
            [(code, pointer.to_string())],
            "{noise:?}"
        );
    }
    // shapes that are no noise: unknown fields, mixed kinds, unknown kinds, missing sizes
    for noise in [
        json!({"kind": "uniform", "bound": 0.1, "sigma": 1}),
        json!({"std": 0.1, "bound": 0.1}),
        json!({"kind": "uniform", "std": 0.1}),
        json!({"kind": "gaussian", "bound": 0.1}),
        json!({"kind": "laplace", "std": 0.1}),
        json!({"kind": "uniform"}),
        json!({"seed": 3}),
    ] {
        let body = json!({"scenario": cells, "rollout": {"noise": noise}}).to_string();
        let failure = parse_document::<RolloutRequestDoc>(body.as_bytes())
            .expect_err(&format!("{noise} is refused"));
        assert_eq!(failure.kind, ParseFailureKind::SchemaMismatch, "{noise}");
        assert!(
            failure.pointer.starts_with("/rollout/noise"),
            "{noise}: {failure:?}"
        );
    }
}

/// The report of a tube rollout goes through JSON unchanged (the new fields included).
#[test]
fn a_tube_report_round_trips_through_json() {
    let r = run(&with_rollout(
        tube_example(),
        json!({"agents": [{"start": [0.5, 1.1]}], "horizon": 9, "sample_every": 100}),
    ));
    let v = serde_json::to_value(&r).unwrap();
    assert_eq!(v["agents"][0]["tube_held"], true);
    assert_eq!(v["agents"][0]["started_in_tube"], true);
    assert_eq!(v["summary"]["tube_held"], 1);
    let back: RolloutReport = serde_json::from_value(v).unwrap();
    assert_eq!(back, r);
}

/// The warehouse routes of docs/certificates.md, "Which certificate?" (robot radius 0.35 m, look-ahead
/// 0.2 m, ρ 0.15 m, `max_speed` 1.5, `disturbance_bound` 0.05): 20 unicycles per route with the
/// robot's real limits (1.5 m/s, 7.5 rad/s = v̄/ℓ), uniform noise at the bound and starts in the tube
/// never collide, never saturate, hold their tube and end within ρ of the goal.
#[test]
fn unicycles_on_the_warehouse_tube_routes_keep_every_promise() {
    use splinetrack_core::planning::{plan, PlanSettings};
    let map = example("map-warehouse.json")["map"].clone();
    let rho = 0.15;
    for (k, (start, goal)) in [
        ([2.0, 1.5], [48.0, 22.0]),
        ([8.0, 5.6], [40.0, 13.6]),
        ([44.0, 9.6], [6.0, 17.6]),
        ([2.0, 13.6], [48.0, 5.6]),
        ([3.0, 22.0], [47.0, 22.5]),
    ]
    .into_iter()
    .enumerate()
    {
        let request: splinetrack_documents::PlanRequestDoc = serde_json::from_value(json!({
            "map": map, "start": start, "goal": goal, "speed": 1.0,
            "parameters": {"clearance": 0.55, "certificate": "tube", "tube_radius": rho,
                           "max_speed": 1.5, "disturbance_bound": 0.05}
        }))
        .unwrap();
        let problem = splinetrack_documents::validate_plan_request(&request, &Limits::default())
            .unwrap()
            .problem;
        let planned = plan(&problem, &PlanSettings::default()).unwrap();
        let scenario_doc =
            serde_json::to_value(splinetrack_documents::ScenarioDoc::from(&planned.scenario))
                .unwrap();
        let r = run(&json!({
            "scenario": scenario_doc,
            "rollout": {
                "random_agents": {"count": 20, "seed": k, "region": "tube"},
                "noise": {"kind": "uniform", "bound": 0.05, "seed": 11 + k},
                "model": {"kind": "unicycle", "lookahead": 0.2, "max_speed": 1.5, "max_turn_rate": 7.5},
                "dt": 0.01,
                "sample_every": 100
            }
        }));
        let s = &r.summary;
        assert_eq!(s.agents, 20, "route {k}");
        assert_eq!(s.collisions, 0, "route {k}: {s:?}");
        assert_eq!(s.started_in_tube, Some(20), "route {k}: {s:?}");
        assert_eq!(s.tube_held, Some(20), "route {k}: {s:?}");
        for (i, a) in r.agents.iter().enumerate() {
            assert_eq!(a.saturated_steps, Some(0), "route {k} agent {i}");
            assert!(
                a.final_error <= rho,
                "route {k} agent {i}: {}",
                a.final_error
            );
        }
    }
}
