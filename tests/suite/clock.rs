//! docs/method.md §8: the reference clock (rate changes, pauses, the governor), pushes, and
//! sampled control with latency, in rollouts run on the runtime's tracker.

use serde_json::{json, Value};
use splinetrack_documents::{AgentReport, RolloutReport};

use crate::helpers::example;
use crate::rollouts::run;

/// The tube example (ρ = 0.3, uniform noise at the certified bound 0.2) with the rollout `f`
/// changes.
fn tube(f: impl FnOnce(&mut Value)) -> RolloutReport {
    let mut doc = example("tube-two-cells-rollout.json");
    f(&mut doc["rollout"]);
    run(&doc)
}

fn position_at(a: &AgentReport, t: f64) -> [f64; 2] {
    let row = a
        .path
        .iter()
        .find(|r| (r[0] - t).abs() < 1e-9)
        .unwrap_or_else(|| panic!("no sample at t = {t}"));
    [row[1], row[2]]
}

/// Paused for 5 s mid-route under bounded noise, every agent that starts in its tube keeps it,
/// none collides, all arrive, 5 s later than without the pause; during the pause each agent holds
/// its place (within the noise's ultimate bound, β/γ ≤ ρ).
#[test]
fn a_paused_reference_keeps_every_agent_in_its_tube_and_in_place() {
    let plain = tube(|r| r["horizon"] = json!(17));
    let paused = tube(|r| {
        r["horizon"] = json!(17);
        r["sample_every"] = json!(50);
        r["rate_schedule"] = json!([{"t": 2, "rate": 0}, {"t": 7, "rate": 1}]);
    });
    let s = &paused.summary;
    assert_eq!(s.agents, 23);
    assert_eq!(s.started_in_tube, Some(23));
    assert_eq!(s.tube_held, Some(23), "{s:?}");
    assert_eq!((s.collisions, s.arrived), (0, 23), "{s:?}");
    for (a, b) in paused.agents.iter().zip(&plain.agents) {
        let (ta, tb) = (a.arrival_time.unwrap(), b.arrival_time.unwrap());
        assert!((ta - tb - 5.0).abs() < 0.5, "arrival {ta} against {tb}");
        let (p, q) = (position_at(a, 2.5), position_at(a, 7.0));
        let moved = (p[0] - q[0]).hypot(p[1] - q[1]);
        assert!(moved < 0.3, "moved {moved} m while paused");
        assert_eq!(a.time_outside_tube, Some(0.0));
    }
}

/// A unicycle whose wheels are limited to 1 m/s is pushed 1 m back along its route at t = 3:
/// outside its tube, where the certificate promises nothing. Without the governor the reference
/// runs on, the saturated robot chases it and grazes a wall; with it the clock waits, the robot
/// returns into its tube in well under a second, and arrives with its clearance intact.
#[test]
fn the_governor_brings_back_an_agent_pushed_outside_its_tube() {
    let pushed = |governor: bool| {
        let r = tube(|r| {
            r["agents"] = json!([{"start": [0.5, 1.0], "pushes": [{"t": 3, "by": [-1.0, 0.0]}]}]);
            r["random_agents"] = json!({"count": 0});
            r["model"] = json!({"kind": "unicycle", "lookahead": 0.1, "max_speed": 1.0, "max_turn_rate": 10});
            if governor {
                r["governor"] = json!({});
            }
        });
        r.agents[0].clone()
    };
    let (free, governed) = (pushed(false), pushed(true));
    for a in [&free, &governed] {
        assert_eq!(a.tube_held, Some(false), "the push leaves the tube");
        assert!(a.max_error > 0.9, "{}", a.max_error);
        assert!(a.arrived && !a.collided);
    }
    let (out_free, out_governed) = (
        free.time_outside_tube.unwrap(),
        governed.time_outside_tube.unwrap(),
    );
    eprintln!(
        "pushed 1 m back: outside the tube {out_governed:.3} s with the governor, {out_free:.3} s \
         without; least clearance {:.4} m and {:.4} m",
        governed.min_clearance, free.min_clearance
    );
    assert!(
        out_governed < 1.0 && out_free > 1.5,
        "{out_governed} s against {out_free} s"
    );
    assert!(governed.min_clearance > 0.3, "{}", governed.min_clearance);
    assert!(free.min_clearance < 0.05, "{}", free.min_clearance);
    assert!(governed.saturated_steps < free.saturated_steps);
}

/// Rate changes, pushes and the governor are refused where they cannot mean what they say.
#[test]
fn clock_options_that_cannot_apply_are_refused_with_pointers() {
    use splinetrack_core::Limits;
    use splinetrack_documents::{validate_rollout, RolloutDoc};
    let doc = example("two-cells-rollout.json");
    let s = crate::helpers::scenario_of(&doc["scenario"]);
    let refused = |rollout: Value| -> Vec<(String, String)> {
        let d: RolloutDoc = serde_json::from_value(rollout).unwrap();
        let err = validate_rollout(&d, &s, &Limits::default(), "/rollout").unwrap_err();
        err.errors()
            .iter()
            .map(|e| (e.code.as_str().to_string(), e.pointer.clone()))
            .collect()
    };
    let pair = |c: &str, p: &str| vec![(c.to_string(), p.to_string())];
    assert_eq!(
        refused(json!({"governor": {}})),
        pair("out_of_range", "/rollout/governor")
    );
    assert_eq!(
        refused(json!({"rate_schedule": [{"t": 1, "rate": 1.5}]})),
        pair("out_of_range", "/rollout/rate_schedule/0/rate")
    );
    assert_eq!(
        refused(json!({"rate_schedule": [{"t": 2, "rate": 0}, {"t": 1, "rate": 1}]})),
        pair("out_of_range", "/rollout/rate_schedule/1/t")
    );
    assert_eq!(
        refused(json!({"horizon": 5, "rate_schedule": [{"t": 6, "rate": 0}]})),
        pair("out_of_range", "/rollout/rate_schedule/0/t")
    );
    // horizon 5 s at dt 0.01 s: the last step starts at 4.99 s; called every 0.5 s, the controller
    // is last called at 4.5 s, so a rate change at 4.7 s never applies, but a push then does
    let sampled = json!({"dt": 0.01, "horizon": 5, "control_period": 0.5,
                         "rate_schedule": [{"t": 4.5, "rate": 0.5}, {"t": 4.7, "rate": 0}],
                         "agents": [{"start": [0.5, 1.0], "pushes": [{"t": 4.7, "by": [0.1, 0]}]}]});
    assert_eq!(
        refused(sampled),
        pair("out_of_range", "/rollout/rate_schedule/1/t")
    );
    assert_eq!(
        refused(json!({"agents": [{"start": [0.5, 1.0], "pushes": [{"t": 1, "by": [1, 2, 3]}]}]})),
        pair("dimension_mismatch", "/rollout/agents/0/pushes/0/by")
    );
    assert_eq!(
        refused(json!({"dt": 0.01, "control_period": 0.015})),
        pair("out_of_range", "/rollout/control_period")
    );
    assert_eq!(
        refused(json!({"latency": 0.02})),
        pair("out_of_range", "/rollout/latency")
    );
    assert_eq!(
        refused(json!({"control_period": 0.02, "latency": -0.01})),
        pair("negative", "/rollout/latency")
    );
    assert_eq!(
        refused(json!({"dt": 0.001, "control_period": 0.01, "latency": 2})),
        pair("too_large", "/rollout/latency")
    );
}

/// Sampled control: the command is computed every period and held. On the route from its first
/// point (no noise: the continuous loop tracks it exactly), the tracking error grows in
/// proportion to the period, and a latency adds to it; a period of one step is the closest to
/// continuous control. The decay bound, a continuous-time promise, is not claimed.
#[test]
fn a_control_period_and_a_latency_cost_tracking_error_in_proportion() {
    let on_route = |period: Option<f64>, latency: Option<f64>| {
        let r = tube(|r| {
            r["agents"] = json!([{"start": [0.5, 1.0]}]);
            r["random_agents"] = json!({"count": 0});
            r.as_object_mut().unwrap().remove("noise");
            if let Some(p) = period {
                r["control_period"] = json!(p);
            }
            if let Some(l) = latency {
                r["latency"] = json!(l);
            }
        });
        r.agents[0].clone()
    };
    let continuous = on_route(None, None);
    assert!(continuous.max_error < 1e-9 && continuous.decay_bound_held == Some(true));
    let errors: Vec<f64> = [0.01, 0.02, 0.05, 0.1]
        .iter()
        .map(|&h| {
            let a = on_route(Some(h), None);
            assert!(a.arrived && a.tube_held == Some(true) && a.decay_bound_held.is_none());
            a.max_error
        })
        .collect();
    for (e, h) in errors.iter().zip([0.01, 0.02, 0.05, 0.1]) {
        // about h · max‖p″‖ / (2γ)-ish: 0.13 h here, within a factor of two
        assert!(e / h > 0.065 && e / h < 0.26, "period {h}: max error {e}");
    }
    assert!(errors.windows(2).all(|w| w[0] < w[1]), "{errors:?}");
    let late = on_route(Some(0.02), Some(0.05));
    assert!(
        late.max_error > 5.0 * errors[1],
        "{} against {}",
        late.max_error,
        errors[1]
    );
}
