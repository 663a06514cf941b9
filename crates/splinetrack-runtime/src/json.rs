//! The bundle as a JSON document (feature `json`): the wire type of
//! `GET /v1/scenarios/{id}/controller` and `splinetrack export --format json`, and its checked
//! reader into a [`Bundle`]. The service writes this type and a robot reads it, so there is one
//! wire type, here; the documents crate re-exports it (with its OpenAPI schema, feature
//! `openapi`).
//!
//! [`Bundle::from_json`] reads a document: a value of the wrong JSON type, a missing or an unknown
//! field is a [`JsonError::Json`] with the pointer of that value, and a document that breaks a rule
//! of the bundle is a [`JsonError::Invalid`] with the pointer of every offending field.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::bundle::{Bundle, BundleParts, Certificate, LegParts};
use crate::cell::{Halfspaces, HalfspacesError};
use crate::dynamics::Dynamics;
use crate::error::{ptr, ErrorCode as C, Errors, Invalid};
use crate::law::Law;
use crate::spline::Bezier;

/// The version of the bundle format this build writes and reads.
pub const CONTROLLER_VERSION: u32 = 1;

/// Everything a robot needs to run a certified route, and nothing it must recompute
/// (docs/method.md §8). Matrices are lists of rows; points are `[x_1, …, x_d]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ControllerDoc {
    /// The format's version, 1.
    pub version: u32,
    /// The scenario it was built from.
    pub scenario_id: String,
    /// Position dimension `d`.
    pub dim: usize,
    /// Inputs `m`.
    pub inputs: usize,
    /// `ẋ = A x + B (u + w)`: `a` is `d × d`, `b` is `d × m`.
    pub dynamics: ControllerDynamicsDoc,
    /// `cell` (every start in the cell) or `tube` (starts within `tube_radius` of the reference).
    pub certificate: CertificateKindDoc,
    /// ρ (m), tube certificates only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tube_radius: Option<f64>,
    /// `r` (m): the cells below are already shrunk by it.
    pub clearance: f64,
    /// `w̄`: the ∞-norm bound on the input disturbance the certificate covers.
    pub disturbance_bound: f64,
    /// `ū`: the certified ∞-norm bound on `u`, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_input: Option<f64>,
    /// `v̄`: the certified 2-norm bound on `u`, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_speed: Option<f64>,
    /// The switching rule: at the end of segment `e` the robot switches to `e + 1` when its
    /// clearance in cell `e + 1` is at least `−switch_tolerance` (m), else it rests at the
    /// switching point until it is.
    pub switch_tolerance: f64,
    /// One per cell, in route order.
    pub segments: Vec<ControllerSegmentDoc>,
}

/// The robot's dynamics `ẋ = A x + B u`, matrices as lists of rows, as the scenario gave them
/// (its defaults filled in).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ControllerDynamicsDoc {
    /// `A`, `d × d` (`d` the state's dimension, that of the cells): zero for a single integrator.
    pub a: Vec<Vec<f64>>,
    /// `B`, `d × m` (`m` the command's dimension), full row rank `d`: the identity for a single
    /// integrator. The controller does not need `A` and `B`; they are here for a plant model and
    /// to check the robot is the one the gains were certified for.
    pub b: Vec<Vec<f64>>,
}

/// Which certificate the gains carry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum CertificateKindDoc {
    Cell,
    Tube,
}

/// One segment of the route and its cell's certified controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ControllerSegmentDoc {
    /// `T_e` (s).
    pub duration: f64,
    /// `P_{e,0..n}`: `p(τ) = Σ_i P_i b_{i,n}(τ / T)`.
    pub control_points: Vec<Vec<f64>>,
    /// `D^(1) = n/T · ΔP`: the control points of the velocity `p′(τ)`.
    pub velocity_points: Vec<Vec<f64>>,
    /// `K_y`, `m × d`.
    pub k_y: Vec<Vec<f64>>,
    /// `K_0`, `m × d`.
    pub k_0: Vec<Vec<f64>>,
    /// `K_1`, `m × d`: `u = K_y x + K_0 p(τ) + K_1 s p′(τ)`, `s` the clock's rate.
    pub k_1: Vec<Vec<f64>>,
    /// γ (s⁻¹): the certified decay rate of the tracking error.
    pub gamma: f64,
    /// The least clock rate the certificate covers while tracking (0 for tube certificates).
    pub min_rate: f64,
    /// The cell shrunk by the clearance, `{x : F x ≤ g}` with unit normals: the robot is covered by
    /// this segment's certificate only inside it.
    pub cell: HalfspacesDoc,
}

/// `{y : normals · y ≤ offsets}`; rows need not be unit length (they are normalized).
///
/// Also the half-space form of a scenario's cell (the documents crate's `CellDoc`). Its OpenAPI
/// schema (feature `openapi`) refers to the components `Normals` and `Offsets`, which carry the
/// documents' ranges and limits: the documents crate registers them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HalfspacesDoc {
    pub normals: Vec<Vec<f64>>,
    pub offsets: Vec<f64>,
}

#[cfg(feature = "openapi")]
mod schema {
    use std::borrow::Cow;

    use utoipa::openapi::schema::{AdditionalProperties, ObjectBuilder, Schema, Type};
    use utoipa::openapi::{Ref, RefOr};

    use super::HalfspacesDoc;

    /// By hand: its members are the components `Normals` and `Offsets`, whose ranges are the
    /// documents' (see [`HalfspacesDoc`]); nothing else is collected with it.
    impl utoipa::PartialSchema for HalfspacesDoc {
        fn schema() -> RefOr<Schema> {
            ObjectBuilder::new()
                .schema_type(Type::Object)
                .description(Some(
                    "`{y : normals · y ≤ offsets}`; rows need not be unit length (they are \
                     normalized).",
                ))
                .property("normals", Ref::from_schema_name("Normals"))
                .required("normals")
                .property("offsets", Ref::from_schema_name("Offsets"))
                .required("offsets")
                .additional_properties(Some(AdditionalProperties::FreeForm(false)))
                .into()
        }
    }

    impl utoipa::ToSchema for HalfspacesDoc {
        fn name() -> Cow<'static, str> {
            Cow::Borrowed("HalfspacesDoc")
        }
    }
}

/// Why JSON is not a bundle.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JsonError {
    /// Not JSON, or JSON not of the document's shape (a wrong type, a missing or unknown field):
    /// the JSON pointer (RFC 6901) of the value it concerns (empty for the document itself).
    #[error("{message} (at `{pointer}`)")]
    Json { pointer: String, message: String },
    /// A document that breaks a rule of the bundle, with the pointer of every offending field.
    #[error(transparent)]
    Invalid(#[from] Invalid),
}

impl Bundle {
    /// The bundle of a JSON document (what the service serves at
    /// `GET /v1/scenarios/{id}/controller`): read, then checked by [`ControllerDoc::to_bundle`].
    pub fn from_json(json: &str) -> Result<Bundle, JsonError> {
        Ok(ControllerDoc::from_json(json)?.to_bundle()?)
    }

    /// This bundle as its JSON document, compact.
    pub fn to_json(&self) -> String {
        ControllerDoc::from(self).to_json()
    }
}

impl ControllerDoc {
    /// The document of JSON text, unchecked (see [`ControllerDoc::to_bundle`]); the whole text
    /// (characters after the document are an error).
    pub fn from_json(json: &str) -> Result<ControllerDoc, JsonError> {
        let mut de = serde_json::Deserializer::from_str(json);
        let doc: ControllerDoc =
            serde_path_to_error::deserialize(&mut de).map_err(|e| JsonError::Json {
                pointer: pointer_of(e.path()),
                message: e.into_inner().to_string(),
            })?;
        de.end().map_err(|e| JsonError::Json {
            pointer: String::new(),
            message: e.to_string(),
        })?;
        Ok(doc)
    }

    /// The document as compact JSON.
    pub fn to_json(&self) -> String {
        // a document of strings, numbers and lists: serde_json cannot fail on it
        serde_json::to_string(self).unwrap_or_default()
    }
}

/// The JSON pointer of a path serde_path_to_error tracked.
fn pointer_of(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    path.iter().fold(String::new(), |out, seg| match seg {
        Segment::Seq { index } => ptr(&out, index),
        Segment::Map { key } => ptr(&out, key),
        Segment::Enum { variant } => ptr(&out, variant),
        Segment::Unknown => out,
    })
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}

fn columns(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    m.column_iter()
        .map(|c| c.iter().copied().collect())
        .collect()
}

impl From<&Bundle> for ControllerDoc {
    fn from(b: &Bundle) -> Self {
        let segments = b
            .legs()
            .iter()
            .map(|leg| {
                let law = leg.law();
                let velocity = leg.derivative_points(1).map(columns).unwrap_or_default();
                ControllerSegmentDoc {
                    duration: leg.duration(),
                    control_points: columns(leg.segment().points()),
                    velocity_points: velocity,
                    k_y: rows(&law.k_y()),
                    k_0: rows(&law.k_0()),
                    k_1: rows(&law.k_1()),
                    gamma: leg.gamma(),
                    min_rate: leg.min_rate(),
                    cell: HalfspacesDoc {
                        normals: rows(leg.cell().normals()),
                        offsets: leg.cell().offsets().iter().copied().collect(),
                    },
                }
            })
            .collect();
        ControllerDoc {
            version: CONTROLLER_VERSION,
            scenario_id: b.scenario_id().to_string(),
            dim: b.dim(),
            inputs: b.inputs(),
            dynamics: ControllerDynamicsDoc {
                a: rows(b.dynamics().a()),
                b: rows(b.dynamics().b()),
            },
            certificate: match b.certificate() {
                Certificate::Cell => CertificateKindDoc::Cell,
                Certificate::Tube { .. } => CertificateKindDoc::Tube,
            },
            tube_radius: b.tube_radius(),
            clearance: b.clearance(),
            disturbance_bound: b.disturbance_bound(),
            max_input: b.max_input(),
            max_speed: b.max_speed(),
            switch_tolerance: b.switch_tolerance(),
            segments,
        }
    }
}

/// `rows × cols` from a list of rows, or an error at `at`.
fn matrix(
    v: &[Vec<f64>],
    rows: usize,
    cols: usize,
    at: &str,
    errs: &mut Errors,
) -> Option<DMatrix<f64>> {
    if v.len() != rows || v.iter().any(|r| r.len() != cols) {
        errs.push(
            C::DimensionMismatch,
            at,
            format!("must be {rows} × {cols} (a list of {rows} rows of {cols} numbers)"),
        );
        return None;
    }
    let mut ok = true;
    for (i, r) in v.iter().enumerate() {
        for (j, x) in r.iter().enumerate() {
            ok &= errs.finite(*x, &ptr(&ptr(at, i), j)).is_some();
        }
    }
    ok.then(|| DMatrix::from_fn(rows, cols, |i, j| v[i][j]))
}

/// Points as the columns of a `d × n` matrix, or an error at `at`.
fn points(v: &[Vec<f64>], d: usize, at: &str, errs: &mut Errors) -> Option<DMatrix<f64>> {
    let m = matrix(v, v.len(), d, at, errs)?;
    Some(m.transpose())
}

impl ControllerDoc {
    /// The runtime's bundle of this document, every part checked: the version, `dim` and `inputs`
    /// at least 1 and every size against them, finite numbers, durations whose inverse is finite,
    /// `velocity_points` equal to those the control points give (to 10⁻⁹ relative), and then
    /// every rule of [`Bundle::from_parts`] (every cell bounded, the reference's derivatives
    /// finite, …); with pointers into the document.
    pub fn to_bundle(&self) -> Result<Bundle, Invalid> {
        self.check_sizes()?;
        let mut errs = Errors::default();
        let dynamics = self.bundle_dynamics(&mut errs);
        let certificate = self.bundle_certificate(&mut errs);
        let mut legs = Vec::with_capacity(self.segments.len());
        for (e, s) in self.segments.iter().enumerate() {
            if let Some(leg) = s.leg(self.dim, self.inputs, &format!("/segments/{e}"), &mut errs) {
                legs.push(leg);
            }
        }
        errs.check()?;
        match (dynamics, certificate) {
            (Some(dynamics), Some(certificate)) => Bundle::from_parts(BundleParts {
                scenario_id: self.scenario_id.clone(),
                dynamics,
                certificate,
                clearance: self.clearance,
                disturbance_bound: self.disturbance_bound,
                max_input: self.max_input,
                max_speed: self.max_speed,
                switch_tolerance: self.switch_tolerance,
                legs,
            }),
            _ => Err(Invalid::one(
                C::OutOfRange,
                "",
                "the bundle is inconsistent",
            )),
        }
    }

    /// The version, and `dim` and `inputs` at least 1: refused at once, since every other size is
    /// checked against them.
    fn check_sizes(&self) -> Result<(), Invalid> {
        if self.version != CONTROLLER_VERSION {
            return Err(Invalid::one(
                C::OutOfRange,
                "/version",
                format!(
                    "version {} is not the version this build reads ({CONTROLLER_VERSION})",
                    self.version
                ),
            ));
        }
        for (n, at) in [(self.dim, "/dim"), (self.inputs, "/inputs")] {
            if n == 0 {
                return Err(Invalid::one(C::TooSmall, at, "must be at least 1"));
            }
        }
        Ok(())
    }

    /// `A` and `B`, their sizes checked, `B` of full rank.
    fn bundle_dynamics(&self, errs: &mut Errors) -> Option<Dynamics> {
        let (d, m) = (self.dim, self.inputs);
        let a = matrix(&self.dynamics.a, d, d, "/dynamics/a", errs);
        let b = matrix(&self.dynamics.b, d, m, "/dynamics/b", errs);
        match (a, b) {
            (Some(a), Some(b)) => match Dynamics::new(a, b) {
                Ok(dynamics) => Some(dynamics),
                Err(e) => {
                    errs.push(
                        C::NotFullyActuated,
                        "/dynamics/b",
                        format!("B has rank {} < d = {}", e.rank, e.dim),
                    );
                    None
                }
            },
            _ => None,
        }
    }

    /// The certificate's kind, with a radius exactly when it is a tube.
    fn bundle_certificate(&self, errs: &mut Errors) -> Option<Certificate> {
        match (self.certificate, self.tube_radius) {
            (CertificateKindDoc::Cell, None) => Some(Certificate::Cell),
            (CertificateKindDoc::Tube, Some(radius)) => Some(Certificate::Tube { radius }),
            (CertificateKindDoc::Cell, Some(_)) => {
                errs.push(
                    C::OutOfRange,
                    "/tube_radius",
                    "a cell certificate has no tube radius",
                );
                None
            }
            (CertificateKindDoc::Tube, None) => {
                errs.push(
                    C::OutOfRange,
                    "/tube_radius",
                    "a tube certificate needs its radius",
                );
                None
            }
        }
    }
}

impl ControllerSegmentDoc {
    /// The runtime's leg of this segment (at `base`, e.g. `/segments/0`): its reference, law and
    /// cell checked.
    fn leg(&self, d: usize, m: usize, base: &str, errs: &mut Errors) -> Option<LegParts> {
        let at = |field: &str| ptr(base, field);
        // what the tracker divides by: positive, and its inverse finite (the rule of
        // `Bundle::from_parts`, checked here first so that the velocity points are not compared
        // with infinite ones)
        let t = errs.finite(self.duration, &at("duration"))?;
        if t <= 0.0 {
            errs.push(
                C::NonPositive,
                at("duration"),
                format!("a duration is positive, got {t} s"),
            );
            return None;
        }
        if !(1.0 / t).is_finite() {
            errs.push(
                C::OutOfRange,
                at("duration"),
                format!("the duration {t:e} s is too short: its inverse is not finite"),
            );
            return None;
        }
        let segment = self.reference(d, base, errs);
        let law = match (
            matrix(&self.k_y, m, d, &at("k_y"), errs),
            matrix(&self.k_0, m, d, &at("k_0"), errs),
            matrix(&self.k_1, m, d, &at("k_1"), errs),
        ) {
            (Some(k_y), Some(k_0), Some(k_1)) => Law::new(k_y, k_0, k_1).ok(),
            _ => None,
        };
        let cell = cell_walls(&self.cell, d, base, errs);
        Some(LegParts {
            segment: segment?,
            law: law?,
            gamma: self.gamma,
            min_rate: self.min_rate,
            cell: cell?,
        })
    }

    /// The reference segment, and its velocity points equal to those its control points give.
    fn reference(&self, d: usize, base: &str, errs: &mut Errors) -> Option<Bezier> {
        let at = |field: &str| ptr(base, field);
        let segment = points(&self.control_points, d, &at("control_points"), errs).and_then(|p| {
            match Bezier::new(p, self.duration) {
                Ok(segment) => Some(segment),
                Err(inv) => {
                    errs.absorb(inv, base);
                    None
                }
            }
        });
        let velocity = points(&self.velocity_points, d, &at("velocity_points"), errs);
        if let (Some(segment), Some(velocity)) = (&segment, &velocity) {
            let derived = segment.derivative_points(1);
            let scale = derived.amax().max(1.0);
            if derived.shape() != velocity.shape() || (&derived - velocity).amax() > 1e-9 * scale {
                errs.push(
                    C::OutOfRange,
                    at("velocity_points"),
                    "the velocity points are not those of the control points and duration \
                     (n/T times their differences)",
                );
            }
        }
        segment
    }
}

/// A leg's cell as the runtime's unit-normal walls (normalized as the core normalizes its cells):
/// sizes and numbers checked; `base` is the segment's pointer. That the walls may bound the cell
/// is [`Bundle::from_parts`]'s check.
fn cell_walls(doc: &HalfspacesDoc, d: usize, base: &str, errs: &mut Errors) -> Option<Halfspaces> {
    let cell = ptr(base, "cell");
    let at = |field: &str| ptr(&cell, field);
    let normals = doc.normals.len();
    let f = matrix(&doc.normals, normals, d, &at("normals"), errs)?;
    if doc.offsets.len() != normals || doc.offsets.iter().any(|v| !v.is_finite()) {
        errs.push(
            C::DimensionMismatch,
            at("offsets"),
            format!("{normals} finite offsets, one per normal"),
        );
        return None;
    }
    match Halfspaces::new(f, DVector::from_column_slice(&doc.offsets)) {
        Ok(h) => Some(h),
        Err(e @ HalfspacesError::Mismatch { .. }) => {
            errs.push(C::DimensionMismatch, at("offsets"), e.to_string());
            None
        }
        Err(e) => {
            errs.push(C::ZeroNormal, at("normals"), e.to_string());
            None
        }
    }
}
