//! Simulated agents (SPEC §6): exact stepping of the switched closed loop, input noise, unicycles.

mod spec;

pub use spec::*;

use crate::document::RolloutReport;
use crate::scenario::Scenario;
use crate::synthesis::Controller;

/// Simulates every agent of `spec` on `scenario` with one certified controller per cell.
/// (Implementation in progress: see the rollout module's issue.)
pub fn simulate(
    scenario: &Scenario,
    controllers: &[Controller],
    spec: &RolloutSpec,
) -> RolloutReport {
    let _ = (scenario, controllers, spec);
    unimplemented!("rollouts are being implemented")
}
