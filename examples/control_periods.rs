//! What control period and latency the certified controllers of the examples tolerate: every
//! rollout example run again with its controller sampled every `h` seconds (the command held in
//! between) and its measurements `latency` seconds old, against the same rollout in continuous
//! time (what the certificates assume).
//!
//! ```text
//! cargo run --release --example control_periods
//! ```
//!
//! Printed per example: the certificate's parameters (γ over its cells, `max_gain` k̄,
//! `max_speed` v̄), then per period and latency the collisions, the smallest clearance and the
//! largest tracking error over the agents, and for tube certificates how many agents held their
//! tube. The agents are those of the example; agents whose random start is far from the route
//! have large errors at the start whatever the period, so the table also gives, for the
//! agents that start on the route, the largest error after the start.

use std::process::ExitCode;

use serde_json::Value;
use splinetrack_core::rollout::{simulate, AgentStart, Control, RolloutSpec};
use splinetrack_core::synthesis::{solve_scenario, SynthesisSettings};
use splinetrack_core::Limits;
use splinetrack_documents::{validate_rollout, validate_scenario, RolloutDoc, ScenarioDoc};

const EXAMPLES: [&str; 3] = [
    "two-cells-rollout.json",
    "tube-two-cells-rollout.json",
    "figure-eight-rollout.json",
];
/// `(period, latency)` in seconds; `None` is continuous control.
const SETTINGS: [Option<(f64, f64)>; 9] = [
    None,
    Some((0.01, 0.0)),
    Some((0.02, 0.0)),
    Some((0.05, 0.0)),
    Some((0.1, 0.0)),
    Some((0.2, 0.0)),
    Some((0.5, 0.0)),
    Some((0.02, 0.02)),
    Some((0.02, 0.1)),
];

fn main() -> ExitCode {
    for name in EXAMPLES {
        if let Err(e) = table(name) {
            eprintln!("examples/{name}: {e}");
            return ExitCode::FAILURE;
        }
    }
    ExitCode::SUCCESS
}

fn table(name: &str) -> Result<(), String> {
    let path = format!("{}/examples/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).map_err(|e| e.to_string())?;
    let doc: Value = serde_json::from_str(&text).map_err(|e| e.to_string())?;
    let limits = Limits::default();
    let scenario_doc: ScenarioDoc =
        serde_json::from_value(doc["scenario"].clone()).map_err(|e| e.to_string())?;
    let scenario = validate_scenario(&scenario_doc, &limits, "").map_err(|e| e.to_string())?;
    let rollout: RolloutDoc =
        serde_json::from_value(doc["rollout"].clone()).map_err(|e| e.to_string())?;
    let base = validate_rollout(&rollout, &scenario, &limits, "").map_err(|e| e.to_string())?;
    let controllers = solve_scenario(&scenario, &SynthesisSettings::default())
        .controllers()
        .map_err(|cells| format!("cells {cells:?} are not certified"))?;
    let gammas = controllers.iter().map(|c| c.gamma);
    let (lo, hi) = gammas.fold((f64::INFINITY, 0.0f64), |(lo, hi), g| {
        (lo.min(g), hi.max(g))
    });
    let p = scenario.params();
    println!(
        "\n{name}: γ {lo:.2}–{hi:.2} s⁻¹, k̄ = {} s⁻¹, v̄ = {}, {} agents, dt = {} s",
        p.max_gain,
        p.max_speed
            .map_or("none".to_string(), |v| format!("{v} m/s")),
        base.agents.len() + base.random.map_or(0, |r| r.count),
        base.dt
    );
    println!("| period (s) | latency (s) | collisions | min clearance (m) | max error (m) | max error on the route (m) | tube held |");
    println!("|---|---|---|---|---|---|---|");
    // the agents that start on the route: the first control point of every segment
    let on_route: Vec<AgentStart> = scenario
        .segments()
        .iter()
        .map(|s| AgentStart {
            start: s.first(),
            cell: None,
            heading: 0.0,
            pushes: Vec::new(),
        })
        .take(2)
        .collect();
    for setting in SETTINGS {
        let control = match setting {
            None => Control::Continuous,
            Some((period, latency)) => Control::Sampled { period, latency },
        };
        let spec = RolloutSpec {
            control,
            ..base.clone()
        };
        let all = simulate(&scenario, &controllers, &spec);
        let route = simulate(
            &scenario,
            &controllers,
            &RolloutSpec {
                agents: on_route.clone(),
                random: None,
                noise: None,
                ..spec.clone()
            },
        );
        let s = &all.summary;
        let (period, latency) = setting
            .map_or(("continuous".to_string(), "0".to_string()), |(p, l)| {
                (p.to_string(), l.to_string())
            });
        println!(
            "| {period} | {latency} | {} | {} | {} | {} | {} |",
            s.collisions,
            metres(s.min_clearance, 3),
            metres(s.max_error, 3),
            metres(route.summary.max_error, 4),
            s.tube_held
                .map_or("—".to_string(), |h| format!("{h} of {}", s.agents)),
        );
    }
    Ok(())
}

/// A length for the table: fixed digits, or an exponent once the loop has diverged.
fn metres(v: Option<f64>, digits: usize) -> String {
    match v {
        Some(v) if v.abs() < 1e4 => format!("{v:.digits$}"),
        Some(v) => format!("{v:.1e} (diverged)"),
        None => "—".to_string(),
    }
}
