//! Draws the animation of a fleet's rollout: the fleet request FILE (default
//! `examples/fleet-warehouse.json`) planned as `POST /v1/fleet/plan` plans it, simulated together
//! with uniform noise at each robot's disturbance bound and every robot starting anywhere in its
//! tube (seeds 7 and 11), and written as an animated SVG (SMIL, no script) on standard output.
//!
//! ```text
//! cargo run --release --example fleet_rollout > examples/fleet-warehouse-rollout.svg
//! cargo run --release --example fleet_rollout -- examples/fleet-crossing.json > crossing.svg
//! ```
//!
//! The summary of the rollout (collisions, contacts, arrivals, the closest pair) goes to standard
//! error.

use std::process::ExitCode;

use splinetrack_core::cancel::Cancel;
use splinetrack_core::fleet::rollout::{simulate_fleet, FleetRolloutSpec, FleetStart};
use splinetrack_core::fleet::{plan_fleet, FleetSettings};
use splinetrack_core::render::animate_fleet;
use splinetrack_core::rollout::{Model, Noise};
use splinetrack_core::synthesis::SolveEach;
use splinetrack_core::Limits;
use splinetrack_documents::{validate_fleet_request, FleetPlanRequestDoc};

fn run(file: &str) -> Result<String, String> {
    let text = std::fs::read_to_string(file).map_err(|e| format!("{file}: {e}"))?;
    let doc: FleetPlanRequestDoc =
        serde_json::from_str(&text).map_err(|e| format!("{file}: {e}"))?;
    let problem = validate_fleet_request(&doc, &Limits::default())
        .map_err(|e| format!("{file}: {e:?}"))?
        .problem;
    let plan = plan_fleet(
        &problem,
        &FleetSettings::default(),
        &SolveEach,
        &Cancel::never(),
    )
    .map_err(|e| format!("{file}: {e:?}"))?;
    // every robot's own bound (the fleet's, unless it gives its own): the largest is used for all
    let bound = problem
        .robots()
        .iter()
        .map(|r| r.params.disturbance_bound)
        .fold(0.0, f64::max);
    let spec = FleetRolloutSpec {
        dt: 0.01,
        extra: 3.0,
        noise: Some(Noise::Uniform { bound, seed: 7 }),
        model: Model::Integrator,
        start: FleetStart::Tube { seed: 11 },
        sample_every: 1,
    };
    let rollout =
        simulate_fleet(&problem, &plan, &spec, &Cancel::never()).map_err(|e| e.to_string())?;
    let closest = rollout
        .pairs
        .iter()
        .map(|p| p.min_distance)
        .fold(f64::INFINITY, f64::min);
    eprintln!(
        "{} robots, uniform noise at {bound} m/s: {} wall collisions, {} robot contacts, {} \
         arrived; closest footprints {closest:.3} m apart",
        rollout.agents.len(),
        rollout.wall_collisions,
        rollout.robot_contacts,
        rollout.arrived
    );
    animate_fleet(&problem, &plan, &rollout).map_err(|e| e.to_string())
}

fn main() -> ExitCode {
    let file = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "examples/fleet-warehouse.json".to_string());
    match run(&file) {
        Ok(svg) => {
            print!("{svg}");
            ExitCode::SUCCESS
        }
        Err(why) => {
            eprintln!("{why}");
            ExitCode::FAILURE
        }
    }
}
