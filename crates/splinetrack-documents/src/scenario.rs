//! The scenario document, and the document of a validated scenario.

use std::borrow::Cow;

use serde::{Deserialize, Serialize};
use utoipa::openapi::schema::{AdditionalProperties, ObjectBuilder, OneOfBuilder, Schema, Type};
use utoipa::openapi::{Ref, RefOr};
use utoipa::ToSchema;

use crate::bounds::schema::{
    Clearance, ControlPoints, Duration, Length, Magnitude, MatrixA, MatrixB, NoiseSize, Normals,
    Offsets, Vertices,
};
use crate::report::rows;
use crate::HalfspacesDoc;
use splinetrack_core::scenario::{Cell, Parameters, Scenario};

/// A free space of overlapping convex cells, one Bézier reference segment per cell, the robot's linear
/// dynamics and the synthesis parameters (docs/method.md §1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({
    "cells": [{"vertices": [[0,0],[4,0],[4,2],[0,2]]}],
    "segments": [{"control_points": [[0.5,0.6],[1.5,1.5],[2.5,0.5],[3.5,1.4]], "duration": 4.0}],
    "parameters": {"max_input": 6}
}))]
pub struct ScenarioDoc {
    /// `ẋ = A x + B (u + w)`; default the single integrator `A = 0`, `B = I`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamics: Option<DynamicsDoc>,
    /// Convex cells; consecutive cells must overlap.
    #[schema(min_items = 1, max_items = 10000)]
    pub cells: Vec<CellDoc>,
    /// Segment `e` lies in cell `e`; as many segments as cells.
    #[schema(min_items = 1, max_items = 10000)]
    pub segments: Vec<SegmentDoc>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parameters: Option<ParametersDoc>,
}

/// Linear dynamics `ẋ = A x + B (u + w)`, matrices as lists of rows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct DynamicsDoc {
    /// `d × d`; default zero.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<MatrixA>)]
    pub a: Option<Vec<Vec<f64>>>,
    /// `d × m`, full row rank `d`; default the identity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<MatrixB>)]
    pub b: Option<Vec<Vec<f64>>>,
}

/// A convex cell: exactly one of `vertices` (2-D, convex polygon, either orientation) or `halfspaces`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellDoc {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vertices: Option<Vec<Vec<f64>>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub halfspaces: Option<HalfspacesDoc>,
}

/// By hand: "exactly one of" is a `oneOf` of the two forms, which a derived schema cannot say.
impl utoipa::PartialSchema for CellDoc {
    fn schema() -> RefOr<Schema> {
        let form = |given: &str, other: &str, description: &str| {
            ObjectBuilder::new()
                .schema_type(Type::Object)
                .description(Some(description))
                .property(
                    given,
                    Ref::from_schema_name(if given == "vertices" {
                        "Vertices"
                    } else {
                        "HalfspacesDoc"
                    }),
                )
                .property(other, ObjectBuilder::new().schema_type(Type::Null))
                .required(given)
                .additional_properties(Some(AdditionalProperties::FreeForm(false)))
        };
        OneOfBuilder::new()
            .item(form(
                "vertices",
                "halfspaces",
                "A 2-D cell given by the vertices of a convex polygon, in either orientation.",
            ))
            .item(form(
                "halfspaces",
                "vertices",
                "A cell of any dimension given by its walls.",
            ))
            .description(Some(
                "A convex cell: exactly one of `vertices` (2-D, convex polygon, either \
                 orientation) or `halfspaces`.",
            ))
            .into()
    }
}

impl ToSchema for CellDoc {
    fn name() -> Cow<'static, str> {
        Cow::Borrowed("CellDoc")
    }

    fn schemas(out: &mut Vec<(String, RefOr<Schema>)>) {
        out.push((
            "Vertices".into(),
            <Vertices as utoipa::PartialSchema>::schema(),
        ));
        <Vertices as ToSchema>::schemas(out);
        out.push((
            "HalfspacesDoc".into(),
            <HalfspacesDoc as utoipa::PartialSchema>::schema(),
        ));
        <HalfspacesDoc as ToSchema>::schemas(out);
        // the components HalfspacesDoc's schema refers to by name: the wire type is the runtime's,
        // the ranges and limits of its members are the documents'
        out.push((
            "Normals".into(),
            <Normals as utoipa::PartialSchema>::schema(),
        ));
        <Normals as ToSchema>::schemas(out);
        out.push((
            "Offsets".into(),
            <Offsets as utoipa::PartialSchema>::schema(),
        ));
        <Offsets as ToSchema>::schemas(out);
    }
}

/// A Bézier reference segment of degree `n = control_points.len() − 1 ≥ 1`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SegmentDoc {
    #[schema(value_type = ControlPoints)]
    pub control_points: Vec<Vec<f64>>,
    /// Seconds, > 0.
    #[schema(value_type = Duration)]
    pub duration: f64,
}

/// Synthesis parameters (docs/method.md §1); every one optional.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ParametersDoc {
    /// k̄, bound on the spectral norm of `G` (s⁻¹); default 10.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Magnitude>)]
    pub max_gain: Option<f64>,
    /// α of the barrier condition `ḣ + α h ≥ 0` (s⁻¹); default 20.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Magnitude>)]
    pub barrier_rate: Option<f64>,
    /// r, metres the cells are shrunk by; default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Clearance>)]
    pub clearance: Option<f64>,
    /// w̄, ∞-norm bound on the input disturbance; default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<NoiseSize>)]
    pub disturbance_bound: Option<f64>,
    /// ū, ∞-norm bound on the input; default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Magnitude>)]
    pub max_input: Option<f64>,
    /// v̄, 2-norm bound on the input (a speed limit for the single integrator), with either
    /// certificate; default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Magnitude>, example = 1.5)]
    pub max_speed: Option<f64>,
    /// `cell` (default: every start in the cell, docs/method.md §3) or `tube` (starts within
    /// `tube_radius` of the reference, §7).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub certificate: Option<CertificateDoc>,
    /// ρ (m), the tube's radius: required for, and only allowed with, `"certificate": "tube"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Length>, example = 0.15)]
    pub tube_radius: Option<f64>,
}

/// Which certificate the cells' controllers are synthesized with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum CertificateDoc {
    /// Every start in the shrunk cell; a barrier per wall (docs/method.md §3).
    Cell,
    /// Starts within `tube_radius` of the reference; the error stays in that tube (docs/method.md §7).
    Tube,
}

/// The document of a validated scenario: it validates to the same scenario (the same id). Cells
/// given by vertices keep their vertex lists; others are written as their normalized half-spaces.
/// Every parameter is written; the dynamics only when they are not the single integrator.
impl From<&Scenario> for ScenarioDoc {
    fn from(s: &Scenario) -> Self {
        let dynamics = (!s.dynamics().is_single_integrator()).then(|| DynamicsDoc {
            a: Some(rows(s.dynamics().a())),
            b: Some(rows(s.dynamics().b())),
        });
        ScenarioDoc {
            dynamics,
            cells: s.cells().iter().map(CellDoc::from).collect(),
            segments: s
                .segments()
                .iter()
                .map(|seg| SegmentDoc {
                    control_points: rows(&seg.points().transpose()),
                    duration: seg.duration(),
                })
                .collect(),
            parameters: Some(ParametersDoc::from(s.params())),
        }
    }
}

impl From<&Cell> for CellDoc {
    fn from(c: &Cell) -> Self {
        match c.polygon() {
            Some(vs) => CellDoc {
                vertices: Some(vs.iter().map(|v| vec![v.x + 0.0, v.y + 0.0]).collect()),
                halfspaces: None,
            },
            None => CellDoc {
                vertices: None,
                halfspaces: Some(HalfspacesDoc {
                    normals: rows(c.region().normals()),
                    offsets: c.region().offsets().iter().map(|v| v + 0.0).collect(),
                }),
            },
        }
    }
}

impl From<&Parameters> for ParametersDoc {
    fn from(p: &Parameters) -> Self {
        let tube = p.certificate.tube_radius();
        ParametersDoc {
            max_gain: Some(p.max_gain),
            // a tube certificate refuses the barrier rate it does not use
            barrier_rate: tube.is_none().then_some(p.barrier_rate),
            clearance: Some(p.clearance),
            disturbance_bound: Some(p.disturbance_bound),
            max_input: p.max_input,
            max_speed: p.max_speed,
            certificate: tube.map(|_| CertificateDoc::Tube),
            tube_radius: tube,
        }
    }
}
