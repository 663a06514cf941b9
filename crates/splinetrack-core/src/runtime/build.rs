//! The bundle of a solved scenario: the runtime's parts, from the synthesis.

use nalgebra::DMatrix;

use super::{Bundle, BundleParts, Halfspaces, Law, LawError, LegParts};
use crate::scenario::{Certificate, Scenario};
use crate::synthesis::{rate_floor, CellProblem, Controller, Gain, ScenarioSolution};
use crate::tolerance::POINT_REL;

/// Why a bundle cannot be built from a solved scenario.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BundleError {
    /// These cells have no certified controller.
    #[error("cells {cells:?} are not certified: every cell needs a certified controller")]
    NotCertified { cells: Vec<usize> },
    /// A controller the runtime cannot run (a gain of the wrong shape).
    #[error("cell {cell}: {why}")]
    Unsupported { cell: usize, why: String },
}

/// The bundle of a solved scenario, or the cells that are not certified.
pub fn bundle(scenario: &Scenario, solution: &ScenarioSolution) -> Result<Bundle, BundleError> {
    let controllers = solution
        .controllers()
        .map_err(|cells| BundleError::NotCertified { cells })?;
    bundle_of_controllers(scenario, &controllers)
}

/// The bundle of `scenario` with one certified controller per cell (fewer: the missing cells are
/// named as not certified). The least rate of each cell is computed here from its gain (see
/// [`Leg::min_rate`](super::Leg::min_rate)).
pub fn bundle_of_controllers(
    scenario: &Scenario,
    controllers: &[Controller],
) -> Result<Bundle, BundleError> {
    let cells = scenario.cells().len();
    if controllers.len() < cells {
        return Err(BundleError::NotCertified {
            cells: (controllers.len()..cells).collect(),
        });
    }
    let mut legs = Vec::with_capacity(cells);
    for (e, controller) in controllers.iter().take(cells).enumerate() {
        let unsupported = |why: String| BundleError::Unsupported { cell: e, why };
        let law = law(&controller.gain).map_err(|why| unsupported(why.0))?;
        let problem = CellProblem::from_scenario(scenario, e);
        let shrunk = scenario.cells()[e].shrunk();
        let cell =
            Halfspaces::from_unit_normals(shrunk.normals().clone(), shrunk.offsets().clone())
                .map_err(|why| unsupported(why.to_string()))?;
        legs.push(LegParts {
            segment: scenario.segments()[e].clone(),
            law,
            gamma: controller.gamma,
            min_rate: rate_floor(&problem, &controller.gain),
            cell,
        });
    }
    let params = scenario.params();
    let switch_tolerance = match params.certificate {
        Certificate::Cell => 0.0,
        // method §7: ‖e‖ = ρ puts the state on the next cell's boundary
        Certificate::Tube { .. } => POINT_REL * scenario.scale(),
    };
    // the parts of a scenario's checked constructors and of certified gains: the rules of
    // `Bundle::from_parts` hold by construction
    Ok(Bundle::from_parts_unchecked(BundleParts {
        scenario_id: scenario.id().to_string(),
        dynamics: scenario.dynamics().clone(),
        certificate: params.certificate,
        clearance: params.clearance,
        disturbance_bound: params.disturbance_bound,
        max_input: params.max_input,
        max_speed: params.max_speed,
        switch_tolerance,
        legs,
    }))
}

/// The law of a synthesized gain (its `K_q`, `q ≥ 2`, must vanish).
pub fn law(gain: &Gain) -> Result<Law, LawError> {
    let (m, d) = gain.k_y.shape();
    let zero = DMatrix::zeros(m, d);
    let k0 = gain.k_p.first().unwrap_or(&zero);
    let k1 = gain.k_p.get(1).unwrap_or(&zero);
    if let Some(q) = (2..gain.k_p.len()).find(|&q| gain.k_p[q].iter().any(|&v| v != 0.0)) {
        return Err(LawError(format!(
            "the gain K_{q} is not zero: the runtime runs the controllers of method §3, whose \
             gains beyond K_1 vanish"
        )));
    }
    Law::new(gain.k_y.clone(), k0.clone(), k1.clone())
}
