//! The controller bundle as a document: what `GET /v1/scenarios/{id}/controller` and
//! `splinetrack export --format json` write, and what a robot's software reads back into the
//! runtime's [`Bundle`].
//!
//! The wire type and its reader are the runtime's (`splinetrack_runtime`, feature `openapi`),
//! re-exported here, so that a robot reads the JSON with the runtime alone and the service writes
//! the same type. [`validate_controller`] adds what needs the core or the documents' ranges.

pub use splinetrack_runtime::{
    CertificateKindDoc, ControllerDoc, ControllerDynamicsDoc, ControllerSegmentDoc, HalfspacesDoc,
    JsonError, CONTROLLER_VERSION,
};

use crate::bounds::DURATION;
use splinetrack_core::error::{ptr, ErrorCode as C, Errors, Invalid};
use splinetrack_core::geometry::Polytope;
use splinetrack_core::runtime::Bundle;
use splinetrack_core::Limits;

/// The bundle of a controller document, checked as [`ControllerDoc::to_bundle`] checks it (the
/// runtime's rules), and further: `dim` and `inputs` within `limits`, every duration in the
/// documents' range, and every cell bounded (a linear program, the core's; the runtime checks only
/// that its walls may bound it). Pointers into the document.
pub fn validate_controller(doc: &ControllerDoc, limits: &Limits) -> Result<Bundle, Invalid> {
    for (n, max, at) in [
        (doc.dim, limits.max_dimension, "/dim"),
        (doc.inputs, limits.max_inputs, "/inputs"),
    ] {
        if n == 0 || n > max {
            return Err(Invalid::one(
                C::OutOfRange,
                at,
                format!("{n} is not in [1, {max}]"),
            ));
        }
    }
    let mut errs = Errors::default();
    for (e, s) in doc.segments.iter().enumerate() {
        let at = ptr(&ptr("/segments", e), "duration");
        DURATION.check(s.duration, "duration", &at, &mut errs);
    }
    errs.check()?;
    let bundle = doc.to_bundle()?;
    for (e, leg) in bundle.legs().iter().enumerate() {
        let (f, g) = (leg.cell().normals(), leg.cell().offsets());
        let bounded = Polytope::from_halfspaces(f.clone(), g.clone())
            .ok()
            .and_then(|p| p.is_bounded().ok());
        if bounded != Some(true) {
            errs.push(
                C::UnboundedCell,
                ptr(&ptr("/segments", e), "cell"),
                format!(
                    "a cell of {} walls that is not bounded: its normals do not span ℝ^{} \
                     positively",
                    f.nrows(),
                    bundle.dim()
                ),
            );
        }
    }
    errs.finish(|| bundle)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bundle document of one straight leg through the box `[0, 4] × [0, 2]`, with the walls
    /// `walls` (normals, offsets) instead when given.
    fn doc(walls: Option<(&str, &str)>, duration: f64) -> ControllerDoc {
        let (normals, offsets) =
            walls.unwrap_or(("[[1, 0], [-1, 0], [0, 1], [0, -1]]", "[4, 0, 2, 0]"));
        let velocity = 4.0 / duration;
        ControllerDoc::from_json(&format!(
            r#"{{"version": 1, "scenario_id": "by-hand", "dim": 2, "inputs": 2,
            "dynamics": {{"a": [[0, 0], [0, 0]], "b": [[1, 0], [0, 1]]}},
            "certificate": "cell", "clearance": 0, "disturbance_bound": 0, "switch_tolerance": 0,
            "segments": [{{
                "duration": {duration}, "control_points": [[0, 1], [4, 1]],
                "velocity_points": [[{velocity}, 0]],
                "k_y": [[-2, 0], [0, -2]], "k_0": [[2, 0], [0, 2]], "k_1": [[1, 0], [0, 1]],
                "gamma": 2, "min_rate": 0,
                "cell": {{"normals": {normals}, "offsets": {offsets}}}
            }}]}}"#
        ))
        .unwrap()
    }

    fn pointers(r: Result<Bundle, Invalid>) -> Vec<String> {
        r.unwrap_err()
            .errors()
            .iter()
            .map(|e| e.pointer.clone())
            .collect()
    }

    #[test]
    fn the_service_checks_what_the_runtime_cannot_on_top_of_the_runtime_rules() {
        let limits = Limits::default();
        let good = doc(None, 4.0);
        assert_eq!(
            validate_controller(&good, &limits).unwrap(),
            good.to_bundle().unwrap()
        );
        // three walls whose normals span the plane but not positively: a half-strip, which
        // only a linear program tells from a bounded cell
        let strip = doc(Some(("[[1, 0], [-1, 0], [0, 1]]", "[4, 0, 2]")), 4.0);
        assert!(strip.to_bundle().is_ok());
        assert_eq!(
            pointers(validate_controller(&strip, &limits)),
            ["/segments/0/cell"]
        );
        // a duration beyond the documents' range
        let long = doc(None, 1e13);
        assert!(long.to_bundle().is_ok());
        assert_eq!(
            pointers(validate_controller(&long, &limits)),
            ["/segments/0/duration"]
        );
        // a dimension beyond the limits: refused before anything is read
        let mut wide = good.clone();
        wide.dim = limits.max_dimension + 1;
        assert_eq!(pointers(validate_controller(&wide, &limits)), ["/dim"]);
        // (the runtime alone reads every size against it, and refuses them)
        assert_eq!(pointers(wide.to_bundle())[0], "/dynamics/a");
    }
}
