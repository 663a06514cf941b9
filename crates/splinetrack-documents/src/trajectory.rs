//! Sampled trajectories on the wire (`GET /v1/scenarios/{id}/trajectory`, `splinetrack
//! trajectory`): the options a client gives ([`TrajectoryQuery`]) validated into the core's
//! ([`validate_trajectory`]), and the answer as a table ([`TrajectoryDoc`]): named columns with
//! their units and one row of numbers per sample, in JSON or as CSV ([`trajectory_csv`]).
//!
//! A table rather than an object per sample: the names are written once (an answer of 50 000
//! samples stays a few megabytes), the JSON and the CSV have the same columns in the same order,
//! and a plotting client takes a column by its index (`samples.map(r => r[i])`).

use std::fmt;

use serde::de::{SeqAccess, Visitor};
use serde::ser::SerializeSeq;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use utoipa::{IntoParams, ToSchema};

use splinetrack_core::error::Invalid;
use splinetrack_core::scenario::Scenario;
use splinetrack_core::trajectory::{self, Trajectory, TrajectoryOptions, DEFAULT_DT};
use splinetrack_core::Limits;

/// How a trajectory is written: chosen by the operation over HTTP (`…/trajectory` or
/// `…/trajectory.csv`), by `--format` on the command line.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum TrajectoryFormat {
    /// A [`TrajectoryDoc`] (`application/json`).
    #[default]
    Json,
    /// A header row of the column names, then one row per sample (`text/csv`).
    Csv,
}

/// What to sample: the query of `GET /v1/scenarios/{id}/trajectory` (and of `trajectory.csv`)
/// and the flags of `splinetrack trajectory`. Errors point at the parameter (`/dt`, `/lookahead`, `/heading`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryQuery {
    /// The sample step (s), finite and positive; default 0.1. Samples are taken at 0, dt, 2dt, …
    /// and at the reference's end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    /// ℓ (m), finite and positive: adds the columns of a differential-drive robot whose look-ahead
    /// point, ℓ ahead of its axle, follows the reference exactly (2-D scenarios only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lookahead: Option<f64>,
    /// θ₀ (rad), finite: that robot's initial heading, reduced into (−π, π]; default the
    /// reference's initial heading. Only with `lookahead`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading: Option<f64>,
}

/// A validated [`TrajectoryQuery`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryRequest {
    pub dt: f64,
    pub options: TrajectoryOptions,
}

/// Validates a query against the scenario it samples: the core's checks (`dt`, `lookahead`,
/// `heading`, the number of samples under `limits.max_trajectory_samples`), with pointers named
/// after the parameters.
pub fn validate_trajectory(
    query: &TrajectoryQuery,
    scenario: &Scenario,
    limits: &Limits,
) -> Result<TrajectoryRequest, Invalid> {
    let dt = query.dt.unwrap_or(DEFAULT_DT);
    let options = TrajectoryOptions {
        lookahead: query.lookahead,
        heading: query.heading,
        max_samples: limits.max_trajectory_samples,
    };
    trajectory::check(scenario, dt, &options)?;
    Ok(TrajectoryRequest { dt, options })
}

/// A scenario's reference sampled in time (docs/api.md, "Trajectories"). `samples` has one row per
/// sample, its numbers in the order of `columns`, each in the unit of `units` at the same index:
///
/// | column | unit | |
/// |---|---|---|
/// | `t` | s | time since the reference's start |
/// | `segment` | — | the segment (= cell) in force, an integer; a sample at a segment's start belongs to that segment, the last sample to the last segment |
/// | `tau` | s | time into that segment |
/// | `x`, `y` (`x`, `y`, `z` in 3-D, `x1` … `xd` above) | m | the position `p(t)` |
/// | `vx`, `vy`, … | m/s | the velocity `ṗ(t)` |
/// | `ax`, `ay`, … | m/s^2 | the acceleration `p̈(t)` |
/// | `heading` | rad | 2-D: `atan2(ṗ_y, ṗ_x)` in (−π, π]; where `ṗ = 0`, the heading before (at the start, the direction the reference first moves in) |
/// | `theta` | rad | with `lookahead`: the robot's heading θ, in (−π, π] |
/// | `v` | m/s | the robot's forward speed `cosθ ṗ_x + sinθ ṗ_y` |
/// | `omega` | rad/s | the robot's turn rate `(−sinθ ṗ_x + cosθ ṗ_y)/ℓ` |
/// | `axle_x`, `axle_y` | m | the robot's axle centre `p − ℓ(cosθ, sinθ)` |
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryDoc {
    /// The sample step (s).
    pub dt: f64,
    /// The reference's end (s), the sum of its segments' durations: the time of the last sample.
    pub duration: f64,
    /// ℓ (m), with a robot.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lookahead: Option<f64>,
    /// θ₀ (rad), the robot's heading at `t = 0`, with a robot.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_heading: Option<f64>,
    /// The name of each column, in order.
    pub columns: Vec<String>,
    /// The unit of each column (`""` for `segment`).
    pub units: Vec<String>,
    /// One row per sample, in time order: `[t, segment, tau, …]`.
    #[schema(value_type = Vec<Vec<f64>>)]
    pub samples: Vec<TrajectoryRow>,
}

/// One sample: `[t, segment, tau, values…]` on the wire, `segment` an integer.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryRow {
    pub t: f64,
    pub segment: usize,
    pub tau: f64,
    /// The columns after `tau`.
    pub values: Vec<f64>,
}

impl Serialize for TrajectoryRow {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(3 + self.values.len()))?;
        seq.serialize_element(&self.t)?;
        seq.serialize_element(&self.segment)?;
        seq.serialize_element(&self.tau)?;
        for v in &self.values {
            seq.serialize_element(v)?;
        }
        seq.end()
    }
}

impl<'de> Deserialize<'de> for TrajectoryRow {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Row;
        impl<'de> Visitor<'de> for Row {
            type Value = TrajectoryRow;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an array [t, segment, tau, …] of numbers")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<TrajectoryRow, A::Error> {
                let missing = || serde::de::Error::custom("a row has at least t, segment and tau");
                let t = seq.next_element()?.ok_or_else(missing)?;
                let segment = seq.next_element()?.ok_or_else(missing)?;
                let tau = seq.next_element()?.ok_or_else(missing)?;
                let mut values = Vec::new();
                while let Some(v) = seq.next_element()? {
                    values.push(v);
                }
                Ok(TrajectoryRow {
                    t,
                    segment,
                    tau,
                    values,
                })
            }
        }
        d.deserialize_seq(Row)
    }
}

/// The names of a dimension's axes: `x`, `y`, `z` up to 3-D, `x1` … `xd` above.
fn axes(d: usize) -> Vec<String> {
    if d <= 3 {
        ["x", "y", "z"][..d].iter().map(|a| a.to_string()).collect()
    } else {
        (1..=d).map(|i| format!("x{i}")).collect()
    }
}

/// The columns (name, unit) of a trajectory of dimension `d`, with a heading and a robot or not.
pub fn trajectory_columns(d: usize, heading: bool, robot: bool) -> Vec<(String, &'static str)> {
    let mut cols: Vec<(String, &'static str)> = vec![
        ("t".into(), "s"),
        ("segment".into(), ""),
        ("tau".into(), "s"),
    ];
    let axes = axes(d);
    cols.extend(axes.iter().map(|a| (a.clone(), "m")));
    cols.extend(axes.iter().map(|a| (format!("v{a}"), "m/s")));
    cols.extend(axes.iter().map(|a| (format!("a{a}"), "m/s^2")));
    if heading {
        cols.push(("heading".into(), "rad"));
    }
    if robot {
        cols.extend([
            ("theta".into(), "rad"),
            ("v".into(), "m/s"),
            ("omega".into(), "rad/s"),
            ("axle_x".into(), "m"),
            ("axle_y".into(), "m"),
        ]);
    }
    cols
}

impl From<&Trajectory> for TrajectoryDoc {
    fn from(tr: &Trajectory) -> Self {
        let heading = tr.samples.first().is_some_and(|s| s.heading.is_some());
        let cols = trajectory_columns(tr.dim, heading, tr.robot.is_some());
        let samples = tr
            .samples
            .iter()
            .map(|s| {
                let mut values = Vec::with_capacity(cols.len() - 3);
                values.extend(s.position.iter());
                values.extend(s.velocity.iter());
                values.extend(s.acceleration.iter());
                values.extend(s.heading);
                if let Some(r) = s.robot {
                    values.extend([r.theta, r.v, r.omega, r.axle[0], r.axle[1]]);
                }
                TrajectoryRow {
                    t: s.t,
                    segment: s.segment,
                    tau: s.tau,
                    values,
                }
            })
            .collect();
        TrajectoryDoc {
            dt: tr.dt,
            duration: tr.duration,
            lookahead: tr.robot.map(|r| r.lookahead),
            initial_heading: tr.robot.map(|r| r.initial_heading),
            columns: cols.iter().map(|(n, _)| n.clone()).collect(),
            units: cols.iter().map(|(_, u)| u.to_string()).collect(),
            samples,
        }
    }
}

impl From<Trajectory> for TrajectoryDoc {
    fn from(tr: Trajectory) -> Self {
        TrajectoryDoc::from(&tr)
    }
}

/// The trajectory as CSV (RFC 4180): a header row of the column names, then one row per
/// sample, numbers written as in the JSON (shortest round-trip form, `segment` an integer), lines
/// ended by `\n`.
pub fn trajectory_csv(doc: &TrajectoryDoc) -> String {
    let mut out = String::with_capacity(32 + doc.samples.len() * doc.columns.len() * 12);
    out.push_str(&doc.columns.join(","));
    out.push('\n');
    let mut buf = number::Buffer::default();
    for row in &doc.samples {
        out.push_str(buf.format(row.t));
        out.push(',');
        out.push_str(&row.segment.to_string());
        out.push(',');
        out.push_str(buf.format(row.tau));
        for v in &row.values {
            out.push(',');
            out.push_str(buf.format(*v));
        }
        out.push('\n');
    }
    out
}

/// Numbers as serde_json writes them (its shortest round-trip form), without a JSON value.
mod number {
    #[derive(Default)]
    pub struct Buffer(Vec<u8>);

    impl Buffer {
        pub fn format(&mut self, v: f64) -> &str {
            self.0.clear();
            // writing a float into a Vec cannot fail; a non-finite one is written `null`
            let _ = serde_json::to_writer(&mut self.0, &v);
            std::str::from_utf8(&self.0).unwrap_or("")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_are_named_by_dimension() {
        let names = |d, h, r| {
            trajectory_columns(d, h, r)
                .into_iter()
                .map(|(n, _)| n)
                .collect::<Vec<_>>()
                .join(",")
        };
        assert_eq!(
            names(2, true, true),
            "t,segment,tau,x,y,vx,vy,ax,ay,heading,theta,v,omega,axle_x,axle_y"
        );
        assert_eq!(
            names(3, false, false),
            "t,segment,tau,x,y,z,vx,vy,vz,ax,ay,az"
        );
        assert_eq!(
            names(4, false, false),
            "t,segment,tau,x1,x2,x3,x4,vx1,vx2,vx3,vx4,ax1,ax2,ax3,ax4"
        );
    }

    #[test]
    fn rows_are_flat_arrays_with_an_integer_segment() {
        let row = TrajectoryRow {
            t: 0.5,
            segment: 2,
            tau: 0.0,
            values: vec![1.0, -1e-7],
        };
        let text = serde_json::to_string(&row).unwrap();
        assert_eq!(text, "[0.5,2,0.0,1.0,-1e-7]");
        assert_eq!(serde_json::from_str::<TrajectoryRow>(&text).unwrap(), row);
        assert!(serde_json::from_str::<TrajectoryRow>("[0.5, 2]").is_err());
        assert!(serde_json::from_str::<TrajectoryRow>("[0.5, 2.5, 0]").is_err());
        let doc = TrajectoryDoc {
            dt: 0.5,
            duration: 0.5,
            lookahead: None,
            initial_heading: None,
            columns: vec![
                "t".into(),
                "segment".into(),
                "tau".into(),
                "x".into(),
                "vx".into(),
            ],
            units: vec![],
            samples: vec![row],
        };
        assert_eq!(
            trajectory_csv(&doc),
            "t,segment,tau,x,vx\n0.5,2,0.0,1.0,-1e-7\n"
        );
    }
}
