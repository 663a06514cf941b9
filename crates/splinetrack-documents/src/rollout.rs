use std::borrow::Cow;
use std::fmt;

use serde::{Deserialize, Serialize};
use utoipa::openapi::schema::{
    AdditionalProperties, ObjectBuilder, OneOfBuilder, Schema, SchemaFormat, Type,
};
use utoipa::openapi::{Ref, RefOr};
use utoipa::ToSchema;

use super::ScenarioDoc;
use crate::bounds::schema::{described, Duration, Length, Magnitude, NoiseSize, Point};

/// Simulated agents over a synthesized scenario (docs/method.md §6, §7).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({
    "agents": [{"start": [1.0, 0.5]}],
    "random_agents": {"count": 20, "seed": 1},
    "noise": {"std": 0.5, "seed": 7},
    "sample_every": 10
}))]
pub struct RolloutDoc {
    /// Agents with given starts.
    #[serde(default)]
    #[schema(max_items = 1000)]
    pub agents: Vec<AgentDoc>,
    /// Agents drawn at random: uniformly over the cells' shrunk interiors, or in the tube.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub random_agents: Option<RandomAgentsDoc>,
    /// Integration step (s); default 0.01; at most the horizon.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Duration>)]
    pub dt: Option<f64>,
    /// Simulated time (s); default the total duration plus 20 s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Duration>)]
    pub horizon: Option<f64>,
    /// Input noise held over each step: Gaussian (the default kind) or uniform.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<NoiseDoc>,
    /// Default `{"kind": "integrator"}`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelDoc>,
    /// Keep every k-th integration step in `path` (the first and last are always kept); default 10.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(format = "uint64", minimum = 1, maximum = 18446744073709551615_u64)]
    pub sample_every: Option<u64>,
    /// Beside each agent's `path`, its `monitor` rows: per sample, the tracking error `‖x − p‖`
    /// and the clearance in the active cell (m). Default false.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub monitor: Option<bool>,
    /// Run the controller as a robot does, every `control_period` seconds with the command held in
    /// between (zero-order hold), instead of continuously as the certificate assumes; a whole
    /// multiple of `dt`. Default: continuous. The certificate's guarantees are continuous-time:
    /// this shows what a period costs in clearance and error.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Duration>)]
    pub control_period: Option<f64>,
    /// The command is computed from the state measured this long before (s, a whole multiple of
    /// `dt`, at most 1000 steps); needs `control_period`. Default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<f64>, minimum = 0)]
    pub latency: Option<f64>,
    /// Changes of the requested reference clock rate: from `t` (s) the rate is `rate` ∈ [0, 1]
    /// (1 before the first change; 0 pauses the reference), in time order, at most 1000. Each
    /// takes effect at the first integration step that starts at or after its time. A cell
    /// certificate raises a rate below the least one it covers to that rate.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    #[schema(max_items = 1000)]
    pub rate_schedule: Vec<RateChangeDoc>,
    /// The governor of a tube certificate (tube certificates only): the reference clock slows as
    /// the tracking error approaches the tube radius and pauses outside the tube.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub governor: Option<GovernorDoc>,
}

/// From time `t` the requested clock rate is `rate`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RateChangeDoc {
    /// Time (s), ≥ 0.
    #[schema(minimum = 0)]
    pub t: f64,
    /// The rate, in [0, 1].
    #[schema(minimum = 0, maximum = 1)]
    pub rate: f64,
}

/// The clock runs at the requested rate while `‖e‖ ≤ slow_from · ρ`, slows linearly to 0 at
/// `‖e‖ = ρ`, and is paused beyond.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct GovernorDoc {
    /// The fraction of the tube radius where slowing starts, in [0, 1); default 0.5.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(minimum = 0, exclusive_maximum = 1)]
    pub slow_from: Option<f64>,
}

/// At time `t` the agent is displaced by `by`: a bump, or a jump of its localization.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PushDoc {
    /// Time (s), ≥ 0; the push happens at the first integration step boundary at or after it.
    #[schema(minimum = 0)]
    pub t: f64,
    /// The displacement (m), of the scenario's dimension (a unicycle's body moves, its heading
    /// stays).
    #[schema(value_type = Point)]
    pub by: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AgentDoc {
    #[schema(value_type = Point)]
    pub start: Vec<f64>,
    /// The start cell; default the lowest-index cell whose shrunk interior holds `start`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(maximum = 9999)]
    pub cell: Option<usize>,
    /// Initial heading (rad) of a unicycle; default 0. Reduced to `[−π, π)` (a heading in
    /// `[−π, π]` is kept as given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading: Option<f64>,
    /// Displacements during the rollout, in time order, at most 100.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    #[schema(max_items = 100)]
    pub pushes: Vec<PushDoc>,
}

/// `count` agents with random starts (and, for a unicycle, headings uniform in `[−π, π)`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RandomAgentsDoc {
    #[schema(maximum = 1000)]
    pub count: usize,
    #[serde(default)]
    #[schema(format = "uint64", maximum = 18446744073709551615_u64)]
    pub seed: u64,
    /// Where they start; default `cells`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub region: Option<StartRegionDoc>,
}

/// Where random agents start (docs/method.md §6, §7).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum StartRegionDoc {
    /// Uniformly over the union of the cells shrunk by the clearance.
    Cells,
    /// Uniformly in the ball of radius `tube_radius` around the first segment's first control point
    /// (for a unicycle, of its look-ahead point): inside the tube certificate. Tube certificates
    /// only.
    Tube,
}

/// Input noise `w_k`, i.i.d. over the steps and held over each (docs/method.md §6, §7), seeded:
/// the same seed gives the same report. `{"std", "seed"}` without `kind` is Gaussian.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", try_from = "NoiseFields")]
pub enum NoiseDoc {
    /// `w_k ~ N(0, σ² I_m)`, the noise of the paper's experiment: unbounded, so no certificate
    /// covers it with certainty.
    Gaussian {
        /// σ ≥ 0; 0 is no noise.
        std: f64,
        seed: u64,
    },
    /// `w_k` uniform in `[−w̄, w̄]^m`: the bounded disturbance `‖w‖∞ ≤ w̄` the certificates
    /// speak of (`disturbance_bound`).
    Uniform {
        /// w̄ ≥ 0; 0 is no noise.
        bound: f64,
        seed: u64,
    },
}

impl NoiseDoc {
    /// Gaussian noise of standard deviation `std`.
    pub fn gaussian(std: f64, seed: u64) -> Self {
        NoiseDoc::Gaussian { std, seed }
    }

    /// Uniform noise in `[−bound, bound]` per input.
    pub fn uniform(bound: f64, seed: u64) -> Self {
        NoiseDoc::Uniform { bound, seed }
    }
}

/// The fields a noise object may have; [`NoiseDoc`] says which go together.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct NoiseFields {
    /// `null` is the default kind, as every optional member's `null` is its default.
    #[serde(default)]
    kind: Option<NoiseKind>,
    #[serde(default, deserialize_with = "present")]
    std: Option<Option<f64>>,
    #[serde(default, deserialize_with = "present")]
    bound: Option<Option<f64>>,
    #[serde(default)]
    seed: u64,
}

/// A member that may be given as `null`: `None` when absent, `Some(None)` when `null` (a member
/// of the other kind is refused even as `null`).
fn present<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<Option<f64>>, D::Error> {
    Option::<f64>::deserialize(d).map(Some)
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
enum NoiseKind {
    Gaussian,
    Uniform,
}

/// Why the fields of a noise object do not make a noise.
#[derive(Debug)]
pub struct NoiseShapeError(&'static str);

impl fmt::Display for NoiseShapeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.0)
    }
}

impl TryFrom<NoiseFields> for NoiseDoc {
    type Error = NoiseShapeError;

    fn try_from(n: NoiseFields) -> Result<Self, Self::Error> {
        match (n.kind.unwrap_or(NoiseKind::Gaussian), n.std, n.bound) {
            (NoiseKind::Gaussian, Some(Some(std)), None) => Ok(NoiseDoc::gaussian(std, n.seed)),
            (NoiseKind::Uniform, None, Some(Some(bound))) => Ok(NoiseDoc::uniform(bound, n.seed)),
            (NoiseKind::Gaussian, _, Some(_)) => Err(NoiseShapeError(
                "Gaussian noise has `std`, not `bound` (uniform noise needs \"kind\": \"uniform\")",
            )),
            (NoiseKind::Gaussian, _, None) => Err(NoiseShapeError(
                "Gaussian noise (the kind when `kind` is left out) needs `std`, its standard deviation",
            )),
            (NoiseKind::Uniform, Some(_), _) => Err(NoiseShapeError(
                "uniform noise has `bound`, not `std`",
            )),
            (NoiseKind::Uniform, None, _) => Err(NoiseShapeError(
                "uniform noise needs `bound`, the largest magnitude of each input's noise",
            )),
        }
    }
}

/// By hand: `kind` is optional for the Gaussian form (the form without `kind` came first), which a
/// derived schema of a tagged enum cannot say.
impl utoipa::PartialSchema for NoiseDoc {
    fn schema() -> RefOr<Schema> {
        let number = |description: &str| described("NoiseSize", description);
        let seed = || {
            ObjectBuilder::new()
                .schema_type(Type::Integer)
                .format(Some(SchemaFormat::Custom("uint64".into())))
                .minimum(Some(0))
                .maximum(Some(u64::MAX))
                .description(Some(
                    "Seed of the noise; default 0. Agent i draws on its own stream.",
                ))
        };
        let kind = |name: &str| {
            ObjectBuilder::new()
                .schema_type(Type::String)
                .enum_values(Some([name]))
        };
        let gaussian = ObjectBuilder::new()
            .schema_type(Type::Object)
            .description(Some(
                "`w_k ~ N(0, σ² I_m)`, the noise of the paper's experiment: unbounded, so no \
                 certificate covers it with certainty. The default kind: `kind` may be left out.",
            ))
            .property(
                "kind",
                ObjectBuilder::new()
                    .schema_type(utoipa::openapi::schema::SchemaType::from_iter([
                        Type::String,
                        Type::Null,
                    ]))
                    .enum_values(Some([
                        serde_json::json!("gaussian"),
                        serde_json::Value::Null,
                    ])),
            )
            .property("std", number("σ ≥ 0; 0 is no noise."))
            .property("seed", seed())
            .required("std")
            .additional_properties(Some(AdditionalProperties::FreeForm(false)));
        let uniform = ObjectBuilder::new()
            .schema_type(Type::Object)
            .description(Some(
                "`w_k` uniform in `[−w̄, w̄]^m`: the bounded disturbance `‖w‖∞ ≤ w̄` the \
                 certificates speak of (`disturbance_bound`).",
            ))
            .property("kind", kind("uniform"))
            .property("bound", number("w̄ ≥ 0; 0 is no noise."))
            .property("seed", seed())
            .required("kind")
            .required("bound")
            .additional_properties(Some(AdditionalProperties::FreeForm(false)));
        OneOfBuilder::new()
            .item(gaussian)
            .item(uniform)
            .description(Some(
                "Input noise `w_k`, i.i.d. over the steps and held over each (docs/method.md §6, \
                 §7), seeded: the same seed gives the same report.",
            ))
            .into()
    }
}

impl ToSchema for NoiseDoc {
    fn name() -> Cow<'static, str> {
        Cow::Borrowed("NoiseDoc")
    }

    fn schemas(out: &mut Vec<(String, RefOr<Schema>)>) {
        out.push((
            "NoiseSize".into(),
            <NoiseSize as utoipa::PartialSchema>::schema(),
        ));
    }
}

/// The simulated robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", try_from = "ModelFields")]
pub enum ModelDoc {
    /// The scenario's linear dynamics.
    Integrator,
    /// A differential-drive robot steered through its look-ahead point (2-D single integrator only).
    Unicycle {
        /// ℓ, metres ahead of the axle centre, > 0.
        lookahead: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        max_speed: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        max_turn_rate: Option<f64>,
    },
}

/// The fields a model object may have; [`ModelDoc`] says which go with which kind.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFields {
    kind: ModelKind,
    #[serde(default, deserialize_with = "present")]
    lookahead: Option<Option<f64>>,
    #[serde(default, deserialize_with = "present")]
    max_speed: Option<Option<f64>>,
    #[serde(default, deserialize_with = "present")]
    max_turn_rate: Option<Option<f64>>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
enum ModelKind {
    Integrator,
    Unicycle,
}

/// Why the fields of a model object do not make a model.
#[derive(Debug)]
pub struct ModelShapeError(String);

impl fmt::Display for ModelShapeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl TryFrom<ModelFields> for ModelDoc {
    type Error = ModelShapeError;

    fn try_from(m: ModelFields) -> Result<Self, Self::Error> {
        match m.kind {
            ModelKind::Integrator => {
                let given = [
                    ("lookahead", m.lookahead.is_some()),
                    ("max_speed", m.max_speed.is_some()),
                    ("max_turn_rate", m.max_turn_rate.is_some()),
                ];
                match given.iter().find(|(_, is)| *is) {
                    Some((name, _)) => Err(ModelShapeError(format!(
                        "`{name}` is a field of the unicycle model: the integrator has no fields \
                         but `kind`"
                    ))),
                    None => Ok(ModelDoc::Integrator),
                }
            }
            ModelKind::Unicycle => match m.lookahead {
                Some(Some(lookahead)) => Ok(ModelDoc::Unicycle {
                    lookahead,
                    max_speed: m.max_speed.flatten(),
                    max_turn_rate: m.max_turn_rate.flatten(),
                }),
                None | Some(None) => Err(ModelShapeError(
                    "the unicycle model needs `lookahead`, the distance (m) of its look-ahead \
                     point ahead of the axle centre"
                        .into(),
                )),
            },
        }
    }
}

/// By hand: a derived schema of a tagged enum says nothing of unknown fields.
impl utoipa::PartialSchema for ModelDoc {
    fn schema() -> RefOr<Schema> {
        let kind = |name: &str| {
            ObjectBuilder::new()
                .schema_type(Type::String)
                .enum_values(Some([name]))
        };
        let magnitude = |description: &str| {
            OneOfBuilder::new()
                .item(ObjectBuilder::new().schema_type(Type::Null))
                .item(Ref::from_schema_name("Magnitude"))
                .description(Some(description))
        };
        let integrator = ObjectBuilder::new()
            .schema_type(Type::Object)
            .description(Some("The scenario's linear dynamics."))
            .property("kind", kind("integrator"))
            .required("kind")
            .additional_properties(Some(AdditionalProperties::FreeForm(false)));
        let unicycle = ObjectBuilder::new()
            .schema_type(Type::Object)
            .description(Some(
                "A differential-drive robot steered through its look-ahead point (2-D single \
                 integrator only).",
            ))
            .property("kind", kind("unicycle"))
            .property(
                "lookahead",
                described("Length", "ℓ, metres ahead of the axle centre."),
            )
            .property(
                "max_speed",
                magnitude("The largest forward speed |v| (m/s); default none."),
            )
            .property(
                "max_turn_rate",
                magnitude("The largest turn rate |ω| (rad/s); default none."),
            )
            .required("kind")
            .required("lookahead")
            .additional_properties(Some(AdditionalProperties::FreeForm(false)));
        OneOfBuilder::new()
            .item(integrator)
            .item(unicycle)
            .description(Some("The simulated robot."))
            .into()
    }
}

impl ToSchema for ModelDoc {
    fn name() -> Cow<'static, str> {
        Cow::Borrowed("ModelDoc")
    }

    fn schemas(out: &mut Vec<(String, RefOr<Schema>)>) {
        out.push(("Length".into(), <Length as utoipa::PartialSchema>::schema()));
        out.push((
            "Magnitude".into(),
            <Magnitude as utoipa::PartialSchema>::schema(),
        ));
    }
}

/// A scenario and a rollout in one document, so that any replica can answer without state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct RolloutRequestDoc {
    pub scenario: ScenarioDoc,
    pub rollout: RolloutDoc,
}
