//! method §6: rollouts of certified scenarios, as the CLI and the service run them.

use serde_json::{json, Value};
use splinetrack_core::rollout::simulate;
use splinetrack_core::scenario::Scenario;
use splinetrack_core::synthesis::{solve_scenario, Controller, Gain, SynthesisSettings};
use splinetrack_core::Limits;
use splinetrack_documents::{validate_rollout, AgentReport, RolloutDoc, RolloutReport};

use crate::helpers::{example, scenario_of as scenario};

pub(crate) fn certified(s: &Scenario) -> Vec<Controller> {
    solve_scenario(s, &SynthesisSettings::default())
        .controllers()
        .expect("every cell certified")
}

pub(crate) fn run_with(s: &Scenario, controllers: &[Controller], rollout: &Value) -> RolloutReport {
    let doc: RolloutDoc = serde_json::from_value(rollout.clone()).unwrap();
    let spec = validate_rollout(&doc, s, &Limits::default(), "").unwrap();
    RolloutReport::from(simulate(s, controllers, &spec))
}

/// Validates, synthesizes and simulates a `{"scenario", "rollout"}` document.
pub(crate) fn run(doc: &Value) -> RolloutReport {
    let s = scenario(&doc["scenario"]);
    run_with(&s, &certified(&s), &doc["rollout"])
}

pub(crate) fn with_rollout(mut doc: Value, rollout: Value) -> Value {
    doc["rollout"] = rollout;
    doc
}

fn assert_safe_and_arrived(r: &RolloutReport) {
    assert!(r.summary.agents > 0);
    assert_eq!(r.summary.agents, r.agents.len(), "{:?}", r.summary);
    assert_eq!(r.summary.collisions, 0, "{:?}", r.summary);
    assert_eq!(r.summary.arrived, r.summary.agents, "{:?}", r.summary);
    for (i, a) in r.agents.iter().enumerate() {
        assert!(a.error.is_none(), "agent {i}: {:?}", a.error);
        assert!(
            a.min_clearance >= 0.0 && !a.collided,
            "agent {i}: {}",
            a.min_clearance
        );
        assert_eq!(a.decay_bound_held, Some(true), "agent {i}");
        assert!(
            a.final_error < 1e-6,
            "agent {i}: final error {}",
            a.final_error
        );
    }
}

/// A path row's position.
fn pos(row: &[f64]) -> (f64, f64) {
    (row[1], row[2])
}

#[test]
fn worked_example_1_agents_never_collide_all_arrive_and_the_decay_bound_holds() {
    let r = run(&example("worked-example-1-rollout.json"));
    assert_eq!(r.agents.len(), 23);
    assert_safe_and_arrived(&r);
    // default horizon: T + 20 s = 24 s, 2400 steps sampled every 50: rows at 0, 0.5, …, 24
    for a in &r.agents {
        assert_eq!(a.path.len(), 49);
        assert_eq!(a.path[0], [&[0.0][..], &a.start[..]].concat());
        assert!((a.path[48][0] - 24.0).abs() < 1e-12);
        assert!(a.switches.is_empty());
    }
    // the agent that starts on the reference rides it and reaches the end at T = 4 s exactly
    let on = &r.agents[0];
    assert_eq!(on.arrival_time, Some(4.0));
    let (x, y) = pos(&on.path[4]); // t = 2 s: p(2) = (2, 1)
    assert!(
        (x - 2.0).abs() < 1e-12 && (y - 1.0).abs() < 1e-12,
        "{x} {y}"
    );
}

/// `min_clearance` is the minimum over every integration step, not over the sampled path: a sparse
/// path reports the clearance of a path sampled at every step. (Noise makes the agents dip toward
/// the walls at moments no sparse sample sees; both runs draw the same noise.)
#[test]
fn clearance_is_measured_at_every_step_not_only_at_samples() {
    let base = example("worked-example-1-rollout.json");
    let rollout = |every: u64| {
        json!({"agents": [{"start": [0.5, 0.6]}, {"start": [3.5, 1.4]}], "horizon": 6,
               "noise": {"std": 0.5, "seed": 3}, "sample_every": every})
    };
    let dense = run(&with_rollout(base.clone(), rollout(1)));
    let sparse = run(&with_rollout(base, rollout(1000)));
    // the cell is [0, 4] × [0, 2]
    let clearance = |path: &[Vec<f64>]| {
        path.iter()
            .map(|r| r[1].min(4.0 - r[1]).min(r[2]).min(2.0 - r[2]))
            .fold(f64::INFINITY, f64::min)
    };
    for (d, s) in dense.agents.iter().zip(&sparse.agents) {
        assert_eq!(s.path.len(), 2);
        let per_step = clearance(&d.path);
        assert!(
            (s.min_clearance - per_step).abs() < 1e-12,
            "{} vs {per_step}",
            s.min_clearance
        );
        assert_eq!(s.min_clearance, d.min_clearance);
        assert!(
            per_step < clearance(&s.path) - 1e-3,
            "the test needs a dip between samples"
        );
    }
}

#[test]
fn two_cells_switch_in_cell_order_at_the_end_of_the_first_segment() {
    let r = run(&example("two-cells-rollout.json"));
    assert_safe_and_arrived(&r);
    // [0.5, 0.6] starts on the reference: it switches at exactly T_0 = 4 s
    let on = &r.agents[0];
    assert_eq!(on.start_cell, Some(0));
    assert_eq!(on.switches.len(), 1);
    let sw = &on.switches[0];
    assert_eq!((sw.from, sw.to), (0, 1));
    assert!((sw.t - 4.0).abs() < 1e-12, "switch at {}", sw.t);
    assert!((on.arrival_time.unwrap() - 7.0).abs() < 1e-12);
    // in the overlap: cell 0 is the lowest index holding it; beyond x = 4 only cell 1 does
    assert_eq!(r.agents[2].start_cell, Some(0));
    assert_eq!(r.agents[3].start_cell, Some(1));
    assert!(r.agents[3].switches.is_empty());
    for (i, a) in r.agents.iter().enumerate() {
        let cells: Vec<usize> = a.switches.iter().flat_map(|s| [s.from, s.to]).collect();
        let expect: &[usize] = if a.start_cell == Some(0) {
            &[0, 1]
        } else {
            &[]
        };
        assert_eq!(cells, expect, "agent {i}: {:?}", a.switches);
        // segment 0 lasts 4 s and ends at (3.5, 1), well inside cell 1: with γ ≈ 10 every agent is
        // in cell 1 when its reference gets there, so none rests past T_0
        for s in &a.switches {
            assert!(s.t > 0.0 && s.t <= 4.0 + 1e-9, "agent {i}: {s:?}");
        }
    }
}

/// An agent whose closest point is the end of segment 0, but that lies outside cell 1, rests at the
/// switching point (under cell 0's certificate) and switches at the first step that finds it in
/// cell 1's shrunk region.
#[test]
fn an_agent_outside_the_next_cell_rests_at_the_switching_point_until_it_enters() {
    let doc = json!({
        "scenario": {
            "cells": [{"vertices": [[0, 0], [4, 0], [4, 2], [0, 2]]},
                      {"vertices": [[3.4, 0], [6, 0], [6, 2], [3.4, 2]]}],
            "segments": [
                {"control_points": [[0.5, 1.0], [2.0, 1.8], [3.9, 1.5], [3.5, 1.0]], "duration": 6.0},
                {"control_points": [[3.5, 1.0], [4.5, 0.5], [5.0, 1.5], [5.5, 1.0]], "duration": 3.0}]
        },
        "rollout": {"agents": [{"start": [2.8, 0.1]}], "horizon": 10, "sample_every": 1}
    });
    let r = run(&doc);
    assert_safe_and_arrived(&r);
    let a = &r.agents[0];
    assert_eq!(a.switches.len(), 1);
    let t_switch = a.switches[0].t;
    // it rested a while (G ≈ −10 I: x_1 − 3.5 goes from −0.7 m to −0.1 m in ln(7)/10 ≈ 0.195 s)
    assert!((t_switch - 0.2).abs() < 0.015, "switched at {t_switch}");
    // …and switched at the first sample (every step) with x ≥ 3.4
    let first_inside = a.path.iter().find(|row| row[1] >= 3.4).unwrap()[0];
    assert!(
        (first_inside - t_switch).abs() < 1e-12,
        "{first_inside} vs {t_switch}"
    );
    // while resting it approaches the switching point (3.5, 1) monotonically
    let dist = |row: &Vec<f64>| ((row[1] - 3.5).powi(2) + (row[2] - 1.0).powi(2)).sqrt();
    let before: Vec<f64> = a
        .path
        .iter()
        .take_while(|r| r[0] <= t_switch)
        .map(dist)
        .collect();
    assert!(before.windows(2).all(|w| w[1] < w[0]), "{before:?}");
}

#[test]
fn same_seeds_reproduce_the_report_and_other_seeds_change_it() {
    let base = example("worked-example-1-rollout.json");
    let noisy = |noise_seed: u64, random_seed: u64| {
        with_rollout(
            base.clone(),
            json!({"agents": [{"start": [0.5, 0.6]}, {"start": [2.0, 1.5]}],
                   "random_agents": {"count": 5, "seed": random_seed},
                   "noise": {"std": 0.5, "seed": noise_seed}, "sample_every": 20}),
        )
    };
    let a = run(&noisy(7, 1));
    assert_eq!(a, run(&noisy(7, 1)));
    let b = run(&noisy(8, 1));
    assert_eq!(a.agents[0].start, b.agents[0].start);
    assert_ne!(a.agents[0].path, b.agents[0].path);
    let c = run(&noisy(7, 2));
    assert_ne!(a.agents[2].start, c.agents[2].start);
    // agent i's noise is its own stream: agent 0 does not depend on who else is simulated
    let alone = run(&with_rollout(
        base.clone(),
        json!({"agents": [{"start": [0.5, 0.6]}], "noise": {"std": 0.5, "seed": 7},
               "sample_every": 20}),
    ));
    assert_eq!(alone.agents[0], a.agents[0]);
}

#[test]
fn noisy_rollout_runs_and_makes_no_decay_claim() {
    let doc = with_rollout(
        example("worked-example-1-rollout.json"),
        json!({"agents": [{"start": [0.5, 0.6]}, {"start": [2.0, 1.0]}],
               "random_agents": {"count": 10, "seed": 1},
               "noise": {"std": 0.5, "seed": 7}}),
    );
    let r = run(&doc);
    let quiet = run(&with_rollout(
        doc.clone(),
        json!({"agents": [{"start": [0.5, 0.6]}]}),
    ));
    assert_eq!(r.summary.agents, 12);
    for a in &r.agents {
        assert_eq!(a.decay_bound_held, None);
        // the noise floor: stationary RMS error ≲ 0.04 m for γ = 1.5, σ = 0.5, dt = 0.01
        assert!(a.final_error < 0.3, "{}", a.final_error);
        assert!(a.arrived, "{a:?}");
    }
    // the noise moves the agent off the exact path
    let dev = r.agents[0]
        .path
        .iter()
        .zip(&quiet.agents[0].path)
        .map(|(n, q)| (n[1] - q[1]).abs().max((n[2] - q[2]).abs()))
        .fold(0.0, f64::max);
    assert!(dev > 1e-3, "noise changed the path by only {dev}");
    // σ = 0 is no noise: the decay bound is checked again
    let zero = run(&with_rollout(
        doc,
        json!({"agents": [{"start": [2.0, 1.0]}], "noise": {"std": 0.0, "seed": 7}}),
    ));
    assert_eq!(zero.agents[0].decay_bound_held, Some(true));
}

#[test]
fn the_unicycle_look_ahead_point_follows_the_integrator_path() {
    let agents = json!([{"start": [0.5, 0.6], "heading": 0.0},
                        {"start": [0.1, 1.9], "heading": 3.0},
                        {"start": [3.9, 0.1], "heading": -1.5},
                        {"start": [2.0, 1.0], "heading": 1.57}]);
    let both = |name: &str| {
        let base = example(name);
        let rollout = json!({"agents": agents, "random_agents": {"count": 8, "seed": 5},
                             "horizon": 10, "sample_every": 1});
        let mut unicycle = rollout.clone();
        unicycle["model"] = json!({"kind": "unicycle", "lookahead": 0.2});
        (
            run(&with_rollout(base.clone(), rollout)),
            run(&with_rollout(base, unicycle)),
        )
    };
    // one cell (γ = 1.5), and two cells (γ ≈ 10, through a switch)
    for name in ["worked-example-1-rollout.json", "two-cells-rollout.json"] {
        let (integrator, unicycle) = both(name);
        assert_safe_and_arrived(&unicycle);
        for (i, (u, x)) in unicycle.agents.iter().zip(&integrator.agents).enumerate() {
            assert_eq!(u.path.len(), x.path.len());
            assert_eq!(u.saturated_steps, None);
            assert_eq!(u.switches.len(), x.switches.len());
            let worst = u
                .path
                .iter()
                .zip(&x.path)
                .map(|(ur, xr)| {
                    assert_eq!(ur.len(), 4); // t, q_x, q_y, θ
                    (ur[1] - xr[1]).hypot(ur[2] - xr[2])
                })
                .fold(0.0, f64::max);
            assert!(
                worst < 1e-6,
                "{name} agent {i}: look-ahead point off by {worst}"
            );
        }
    }
    let base = example("worked-example-1-rollout.json");
    let (_, unicycle) = both("worked-example-1-rollout.json");
    for (i, u) in unicycle.agents.iter().take(4).enumerate() {
        assert_eq!(u.path[0][3], agents[i]["heading"].as_f64().unwrap());
    }
    // the heading turns toward the motion: the robot first heading backwards (θ = 3) turns around
    let theta = |row: &Vec<f64>| row[3];
    let turned = unicycle.agents[1]
        .path
        .iter()
        .find(|r| r[0] >= 2.0)
        .map(theta)
        .unwrap();
    assert!(turned.cos() > 0.5, "still heading {turned}");
    // speed limits bite and are counted
    let limited = run(&with_rollout(
        base,
        json!({"agents": agents, "horizon": 10,
               "model": {"kind": "unicycle", "lookahead": 0.2, "max_speed": 0.5, "max_turn_rate": 2.0}}),
    ));
    let saturated: Vec<u64> = limited
        .agents
        .iter()
        .map(|a| a.saturated_steps.unwrap())
        .collect();
    assert!(saturated.iter().all(|&s| s > 0), "{saturated:?}");
}

#[test]
fn a_start_outside_every_cell_is_a_per_agent_error_and_others_still_run() {
    let doc = with_rollout(
        example("two-cells-rollout.json"),
        json!({"agents": [{"start": [-1.0, 1.0]}, {"start": [0.5, 0.6]},
                          {"start": [0.5, 0.6], "cell": 1}, {"start": [4.5, 1.0]}],
               "horizon": 10}),
    );
    let r = run(&doc);
    let code = |a: &AgentReport| a.error.as_ref().map(|e| e.code.clone());
    assert_eq!(code(&r.agents[0]).as_deref(), Some("outside_cells"));
    assert_eq!(code(&r.agents[2]).as_deref(), Some("start_outside_cell"));
    for a in [&r.agents[0], &r.agents[2]] {
        assert!(a.path.is_empty() && !a.arrived && !a.collided && a.start_cell.is_none());
    }
    assert!(r.agents[1].error.is_none() && r.agents[1].arrived);
    assert!(r.agents[3].error.is_none() && r.agents[3].arrived);
    assert_eq!(r.summary.agents, 2);
    assert_eq!(r.summary.arrived, 2);
    // the report is valid JSON (no NaN placeholders)
    let text = serde_json::to_string(&r).unwrap();
    let back: RolloutReport = serde_json::from_str(&text).unwrap();
    assert_eq!(back, r);
}

#[test]
fn agents_starting_off_the_reference_converge_to_the_final_point() {
    let doc = with_rollout(
        example("two-cells-rollout.json"),
        json!({"agents": [{"start": [0.05, 0.05]}, {"start": [0.05, 1.95]}, {"start": [3.95, 1.95]},
                          {"start": [5.95, 0.05]}],
               "random_agents": {"count": 30, "seed": 11}, "sample_every": 100}),
    );
    let r = run(&doc);
    assert_eq!(r.summary.agents, 34);
    assert_safe_and_arrived(&r);
    for a in &r.agents {
        let end = a.path.last().unwrap();
        assert!(
            (end[1] - 5.5).abs() < 1e-6 && (end[2] - 1.0).abs() < 1e-6,
            "{end:?}"
        );
        assert!(a.arrival_time.unwrap() <= 7.5, "{:?}", a.arrival_time);
    }
}

/// With `dt` not dividing `T_e` the step is split at the segment's end: the switch and the arrival
/// happen at exactly `T_0` and `T_0 + T_1`, the agent that starts on the reference stays on it through
/// the split steps, and the last path row is at the horizon.
#[test]
fn a_step_is_split_where_a_segment_ends() {
    let doc = with_rollout(
        example("two-cells-rollout.json"),
        json!({"agents": [{"start": [0.5, 0.6]}, {"start": [1.0, 1.8]}],
               "dt": 0.03, "horizon": 9.995, "sample_every": 1}),
    );
    let r = run(&doc);
    assert_safe_and_arrived(&r);
    let on = &r.agents[0];
    assert!((on.switches[0].t - 4.0).abs() < 1e-12, "{:?}", on.switches);
    assert!((on.arrival_time.unwrap() - 7.0).abs() < 1e-12);
    assert!((on.path.last().unwrap()[0] - 9.995).abs() < 1e-12);
    let s = scenario(&doc["scenario"]);
    let segs = s.segments();
    for row in &on.path {
        let t = row[0];
        let p = if t <= 4.0 {
            segs[0].eval(t)
        } else {
            segs[1].eval(t - 4.0)
        };
        let off = (row[1] - p[0]).hypot(row[2] - p[1]);
        assert!(off < 1e-12, "t = {t}: {off} off the reference");
    }
}

/// The checks can fail: an overstated rate breaks the decay bound, a weak uncertified gain leaves
/// the cell.
#[test]
fn the_decay_and_collision_checks_detect_violations() {
    let doc = example("worked-example-1-rollout.json");
    let s = scenario(&doc["scenario"]);
    let mut controllers = certified(&s);
    let rollout = json!({"agents": [{"start": [0.05, 1.95]}], "horizon": 10});
    controllers[0].gamma *= 1.5;
    let r = run_with(&s, &controllers, &rollout);
    assert_eq!(r.agents[0].decay_bound_held, Some(false));
    let g = nalgebra::DMatrix::from_diagonal_element(2, 2, -0.05);
    let weak = Controller {
        gain: Gain::from_g(g, s.dynamics(), 3),
        gamma: 0.05,
    };
    let r = run_with(&s, &[weak], &rollout);
    let a = &r.agents[0];
    assert!(a.collided && a.min_clearance < 0.0, "{}", a.min_clearance);
    assert_eq!(a.decay_bound_held, Some(true));
    assert_eq!(r.summary.collisions, 1);
    assert!(!a.arrived);
}

/// Every number of `got` within `tol` (relative to max(1, |expected|)) of `want`; everything else
/// equal, `got` may have members `want` has not. Returns the first difference, by JSON path.
fn first_difference(got: &Value, want: &Value, tol: f64, at: &str) -> Option<String> {
    match (got, want) {
        (Value::Number(a), Value::Number(b)) => {
            let (a, b) = (a.as_f64()?, b.as_f64()?);
            ((a - b).abs() > tol * b.abs().max(1.0)).then(|| format!("{at}: {a} vs {b}"))
        }
        (Value::Array(a), Value::Array(b)) if a.len() == b.len() => a
            .iter()
            .zip(b)
            .enumerate()
            .find_map(|(i, (a, b))| first_difference(a, b, tol, &format!("{at}/{i}"))),
        // the recorded keys (a report may say more than it did when it was recorded)
        (Value::Object(a), Value::Object(b)) => b.iter().find_map(|(k, w)| {
            a.get(k).map_or_else(
                || Some(format!("{at}/{k} missing")),
                |g| first_difference(g, w, tol, &format!("{at}/{k}")),
            )
        }),
        _ => (got != want).then(|| format!("{at}: {got} vs {want}")),
    }
}

/// The recorded reports (`tests/fixtures/rollouts`: the rollout examples, sampled every 50 steps,
/// and two unicycles, with noise and with speed limits) pin today's results to 10⁻¹²: same seeds,
/// same paths, same measurements. They were recorded by the simulator that runs on the controller
/// runtime; when the runtime replaced the simulator's own closed loop it was shown to reproduce
/// that loop's reports. `SPLINETRACK_RECORD_FIXTURES=1` writes the reports anew instead (for a
/// change that moves them on purpose; its commit says why).
#[test]
fn rollouts_reproduce_the_recorded_reports() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/rollouts");
    let mut inputs: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.to_string_lossy().ends_with(".input.json"))
        .collect();
    inputs.sort();
    assert_eq!(inputs.len(), 7, "{inputs:?}");
    let record = std::env::var("SPLINETRACK_RECORD_FIXTURES").is_ok_and(|v| v == "1");
    for input in inputs {
        let doc: Value = serde_json::from_str(&std::fs::read_to_string(&input).unwrap()).unwrap();
        let report = input
            .to_string_lossy()
            .replace(".input.json", ".report.json");
        let want: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        let got = serde_json::to_value(run(&doc)).unwrap();
        if record {
            let text = serde_json::to_string_pretty(&got).unwrap() + "\n";
            std::fs::write(&report, text).unwrap();
            continue;
        }
        assert_eq!(first_difference(&got, &want, 1e-12, ""), None, "{input:?}");
    }
    // a recording run compares nothing: it must not pass as a test
    assert!(
        !record,
        "fixtures recorded; run again without SPLINETRACK_RECORD_FIXTURES"
    );
}
