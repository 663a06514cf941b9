//! The request and answer examples of the OpenAPI document, made from the checked-in files of
//! `examples/` and from the core's answers to them.
//!
//! Requests are the files as they are, except two rollouts, which keep only the agents they
//! list (no `random_agents`) and sample their paths every [`SAMPLE_EVERY`] steps, so that their
//! answers stay a few lines per agent, and the uncertified scenario, which is a file without its
//! parameters. The refusals shown (a scenario not certified, a trajectory query refused) are the
//! problem documents the service makes of the core's and the query parser's answers. Answers are computed when the document is first built, the
//! way the service computes them (its default limits and solver settings, one thread), then made
//! the same on every run and machine, so that `openapi/openapi.json` stays byte-stable:
//!
//! - `solve_time_ms` is set to [`SOLVE_TIME_MS`] instead of the time measured;
//! - every non-integer number is rounded to 6 decimals: the conic solver's last digits (and its
//!   round-off, such as a `max_violation` of 1e-11) follow the BLAS build and the CPU. A value
//!   within such a difference of a rounding boundary would still differ; the checked-in document's
//!   test would show it.
//!
//! The work is small (four scenarios of one and two cells, a corridor decomposed and planned
//! across, nine agents). Measured once on 2 cores with a release build, before the uncertified
//! scenario and the robot rollout were added, `splinetrack openapi` took 10–14 ms against 4–8 ms
//! for `splinetrack --version`; with them, on the same machine busy with other builds (load 2.4),
//! 90–100 ms against 10 ms, of which the uncertified scenario's solve and diagnosis (a search for
//! its shortest feasible duration) take about 20 ms as `splinetrack solve` of that document.
//! [`examples`] builds them once per process all the same (the tests start many servers). Tests
//! hold every example to its schema's Rust type and every answer to what the running service
//! answers its request.

use splinetrack_core::cancel::Cancel;
use std::sync::LazyLock;

use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::Value;

use crate::http::error::ApiError;
use splinetrack_core::fleet::{plan_fleet, FleetSettings};
use splinetrack_core::geometry::{decompose, DecomposeSettings};
use splinetrack_core::planning::{plan, PlanSettings};
use splinetrack_core::rollout::simulate_on;
use splinetrack_core::scenario::Scenario;
use splinetrack_core::synthesis::{solve_scenario, ScenarioSolution, SolveEach, SynthesisSettings};
use splinetrack_core::trajectory;
use splinetrack_core::Limits;
use splinetrack_documents::{
    parse_query, trajectory_csv, validate_decompose_request, validate_fleet_request,
    validate_fleet_rollout, validate_plan_request, validate_rollout, validate_scenario,
    validate_trajectory, DecomposeReport, DecomposeRequestDoc, FleetPlanReport,
    FleetPlanRequestDoc, FleetRolloutRequestDoc, PlanReport, PlanRequestDoc, RolloutDoc,
    RolloutReport, RolloutRequestDoc, ScenarioDoc, SolveReport, TrajectoryDoc, TrajectoryQuery,
};

/// The `solve_time_ms` of every cell in the answer examples (not a measurement).
pub const SOLVE_TIME_MS: f64 = 1.0;

/// The rollout examples' `sample_every`: a path row every 5 s of simulated time at `dt` = 0.01.
pub const SAMPLE_EVERY: u64 = 500;

/// Decimals kept in the answer examples.
const DECIMALS: i32 = 6;

/// The files the examples come from, by name in `examples/`.
const FILES: &[(&str, &str)] = &[
    (
        "worked-example-1.json",
        include_str!("../../examples/worked-example-1.json"),
    ),
    (
        "worked-example-1-rollout.json",
        include_str!("../../examples/worked-example-1-rollout.json"),
    ),
    (
        "two-cells-rollout.json",
        include_str!("../../examples/two-cells-rollout.json"),
    ),
    (
        "map-grid-corridor.json",
        include_str!("../../examples/map-grid-corridor.json"),
    ),
    (
        "map-corridor.json",
        include_str!("../../examples/map-corridor.json"),
    ),
    (
        "plan-corridor.json",
        include_str!("../../examples/plan-corridor.json"),
    ),
    (
        "fleet-crossing.json",
        include_str!("../../examples/fleet-crossing.json"),
    ),
    (
        "worked-example-2.json",
        include_str!("../../examples/worked-example-2.json"),
    ),
    (
        "tube-two-cells-robot-rollout.json",
        include_str!("../../examples/tube-two-cells-robot-rollout.json"),
    ),
];

/// A request example and the answer to it.
#[derive(Debug, Clone, PartialEq)]
pub struct Exchange {
    pub request: Value,
    pub answer: Value,
}

/// Every example of the document.
#[derive(Debug, Clone, PartialEq)]
pub struct Examples {
    /// POST /v1/scenarios: `examples/worked-example-1.json`.
    pub solve: Exchange,
    /// POST /v1/scenarios/{id}/rollouts, over the scenario of [`Examples::solve`]: the `rollout`
    /// of `examples/worked-example-1-rollout.json`, shortened.
    pub rollout_by_id: Exchange,
    /// POST /v1/rollouts: `examples/two-cells-rollout.json`, shortened.
    pub rollouts: Exchange,
    /// POST /v1/rollouts: `examples/tube-two-cells-robot-rollout.json` as it is: a tube
    /// certificate run as a robot runs it (a control period, a latency, a paused clock, the
    /// governor, a push).
    pub rollouts_on_a_robot: Exchange,
    /// POST /v1/decompose: `examples/map-corridor.json`.
    pub decompose: Exchange,
    /// POST /v1/decompose: `examples/map-grid-corridor.json`, the corridor as an occupancy grid.
    pub decompose_grid: Exchange,
    /// POST /v1/plan: `examples/plan-corridor.json`.
    pub plan: Exchange,
    /// POST /v1/fleet/plan: `examples/fleet-crossing.json`.
    pub fleet: Exchange,
    /// POST /v1/fleet/rollouts: the answer of [`Examples::fleet`], simulated with uniform noise
    /// at its disturbance bound from starts in the tubes ([`FLEET_ROLLOUT`]).
    pub fleet_rollout: Exchange,
    /// GET /v1/scenarios/{id}/trajectory over the scenario of [`Examples::solve`]: the request is
    /// the query [`TRAJECTORY_QUERY`] as an object.
    pub trajectory: Exchange,
    /// The same with the query [`TRAJECTORY_CSV_QUERY`] (the request, as a string): the CSV, its
    /// numbers rounded as the JSON answers' are.
    pub trajectory_csv: Exchange,
    /// The same with the query [`TRAJECTORY_TOO_LARGE_QUERY`]: the 413 `too_large` at `/dt`.
    pub trajectory_too_large: Exchange,
    /// The same with the query [`TRAJECTORY_INVALID_QUERY`]: the 400 `invalid_query` at `/dt`.
    pub trajectory_invalid_query: Exchange,
    /// GET /v1/scenarios/{id}/controller over the scenario of [`Examples::solve`] (no request).
    pub controller: Exchange,
    /// GET /v1/scenarios/{id}/controller (and `.h`) over [`NOT_CERTIFIED_FILE`] posted with no
    /// parameters (the request): the 422 `not_certified` naming its cell.
    pub not_certified: Exchange,
    /// GET /v1/scenarios/{id}/controller.h over the same scenario: the header, as a string.
    pub controller_header: Exchange,
}

/// Why the examples could not be made: a checked-in file that no longer parses, validates or
/// certifies (a bug of the repository, which the tests catch).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("examples/{file}: {why}")]
pub struct ExampleError {
    pub file: &'static str,
    pub why: String,
}

/// The examples, built on first use. Should they fail to build, each example says why instead
/// (and the failure is logged): the service still starts, and its tests fail.
pub fn examples() -> &'static Examples {
    static EXAMPLES: LazyLock<Examples> = LazyLock::new(|| {
        Examples::build().unwrap_or_else(|e| {
            tracing::error!(error = %e, "the OpenAPI examples could not be built");
            let broken = Exchange {
                request: Value::String(format!("example unavailable: {e}")),
                answer: Value::String(format!("example unavailable: {e}")),
            };
            Examples {
                solve: broken.clone(),
                rollout_by_id: broken.clone(),
                rollouts: broken.clone(),
                rollouts_on_a_robot: broken.clone(),
                decompose: broken.clone(),
                decompose_grid: broken.clone(),
                plan: broken.clone(),
                fleet: broken.clone(),
                fleet_rollout: broken.clone(),
                trajectory: broken.clone(),
                trajectory_csv: broken.clone(),
                trajectory_too_large: broken.clone(),
                trajectory_invalid_query: broken.clone(),
                controller: broken.clone(),
                not_certified: broken.clone(),
                controller_header: broken,
            }
        })
    });
    &EXAMPLES
}

impl Examples {
    /// Reads the files and computes every answer (a few milliseconds; see the module docs).
    pub fn build() -> Result<Examples, ExampleError> {
        let limits = Limits::default();
        let synthesis = SynthesisSettings {
            threads: 1,
            ..SynthesisSettings::default()
        };
        let (solve, stored) = solve_example(&limits, &synthesis)?;
        let fleet = fleet_example(&limits, &synthesis)?;
        let fleet_rollout = fleet_rollout_example(&limits, &synthesis, &fleet)?;
        Ok(Examples {
            solve,
            rollout_by_id: rollout_by_id_example(&stored, &limits)?,
            rollouts: rollouts_example(&limits, &synthesis)?,
            rollouts_on_a_robot: rollouts_on_a_robot_example(&limits, &synthesis)?,
            decompose: decompose_example(&limits, "map-corridor.json")?,
            decompose_grid: decompose_example(&limits, "map-grid-corridor.json")?,
            plan: plan_example(&limits, &synthesis)?,
            fleet,
            fleet_rollout,
            trajectory: trajectory_example(&stored, &limits)?,
            trajectory_csv: trajectory_csv_example(&stored, &limits)?,
            trajectory_too_large: trajectory_refused_example(
                &stored,
                &limits,
                TRAJECTORY_TOO_LARGE_QUERY,
            )?,
            trajectory_invalid_query: trajectory_refused_example(
                &stored,
                &limits,
                TRAJECTORY_INVALID_QUERY,
            )?,
            controller: controller_example(&stored)?,
            not_certified: not_certified_example(&limits, &synthesis)?,
            controller_header: controller_header_example(&stored)?,
        })
    }
}

/// A scenario as the service stores it after a solve: its document, validated, and solved.
struct Solved {
    doc: ScenarioDoc,
    scenario: Scenario,
    solution: ScenarioSolution,
}

fn solve_example(
    limits: &Limits,
    synthesis: &SynthesisSettings,
) -> Result<(Exchange, Solved), ExampleError> {
    let file = "worked-example-1.json";
    let request = json_of(file)?;
    let doc: ScenarioDoc = typed(file, &request)?;
    let scenario = validate_scenario(&doc, limits, "").map_err(fail(file))?;
    let solution = solve_scenario(&scenario, synthesis);
    let mut report = SolveReport::from(&solution);
    for cell in &mut report.cells {
        cell.solve_time_ms = SOLVE_TIME_MS;
        // what a first POST answers
        cell.cached = Some(false);
    }
    let exchange = Exchange {
        request,
        answer: answer(file, &report)?,
    };
    let solved = Solved {
        doc,
        scenario,
        solution,
    };
    Ok((exchange, solved))
}

/// The rollout of `worked-example-1-rollout.json` over the scenario of [`solve_example`] (the
/// file's own scenario, which must be the same).
fn rollout_by_id_example(stored: &Solved, limits: &Limits) -> Result<Exchange, ExampleError> {
    let file = "worked-example-1-rollout.json";
    let raw = json_of(file)?;
    let both: RolloutRequestDoc = typed(file, &raw)?;
    if both.scenario != stored.doc {
        return Err(fail(file)(
            "its scenario is no longer that of worked-example-1.json",
        ));
    }
    let request = shortened(file, raw["rollout"].clone())?;
    let rollout: RolloutDoc = typed(file, &request)?;
    let report = run_rollout(
        file,
        (&stored.scenario, &stored.solution),
        &rollout,
        "",
        limits,
    )?;
    Ok(Exchange {
        request,
        answer: answer(file, &report)?,
    })
}

fn rollouts_example(
    limits: &Limits,
    synthesis: &SynthesisSettings,
) -> Result<Exchange, ExampleError> {
    let file = "two-cells-rollout.json";
    let mut request = json_of(file)?;
    let part = request
        .get_mut("rollout")
        .ok_or_else(|| fail(file)("no `rollout`"))?;
    *part = shortened(file, part.take())?;
    rollout_exchange(file, request, limits, synthesis)
}

/// `tube-two-cells-robot-rollout.json`, whole: its agents are few and listed, its paths sampled
/// coarsely already.
fn rollouts_on_a_robot_example(
    limits: &Limits,
    synthesis: &SynthesisSettings,
) -> Result<Exchange, ExampleError> {
    let file = "tube-two-cells-robot-rollout.json";
    rollout_exchange(file, json_of(file)?, limits, synthesis)
}

/// A `POST /v1/rollouts` request (scenario and rollout) and the service's answer to it.
fn rollout_exchange(
    file: &'static str,
    request: Value,
    limits: &Limits,
    synthesis: &SynthesisSettings,
) -> Result<Exchange, ExampleError> {
    let both: RolloutRequestDoc = typed(file, &request)?;
    let scenario = validate_scenario(&both.scenario, limits, "/scenario").map_err(fail(file))?;
    let solution = solve_scenario(&scenario, synthesis);
    let report = run_rollout(
        file,
        (&scenario, &solution),
        &both.rollout,
        "/rollout",
        limits,
    )?;
    Ok(Exchange {
        request,
        answer: answer(file, &report)?,
    })
}

fn decompose_example(limits: &Limits, file: &'static str) -> Result<Exchange, ExampleError> {
    let request = json_of(file)?;
    let doc: DecomposeRequestDoc = typed(file, &request)?;
    let map = validate_decompose_request(&doc, limits).map_err(fail(file))?;
    let cells = decompose(&map.space, &DecomposeSettings::default(), &Cancel::never())
        .map_err(fail(file))?;
    Ok(Exchange {
        request,
        answer: answer(file, &DecomposeReport::from(&cells).with_map(map.notes))?,
    })
}

fn plan_example(limits: &Limits, synthesis: &SynthesisSettings) -> Result<Exchange, ExampleError> {
    let file = "plan-corridor.json";
    let request = json_of(file)?;
    let doc: PlanRequestDoc = typed(file, &request)?;
    let input = validate_plan_request(&doc, limits).map_err(fail(file))?;
    let settings = PlanSettings {
        synthesis: *synthesis,
        limits: *limits,
        ..PlanSettings::default()
    };
    let planned = plan(&input.problem, &settings).map_err(fail(file))?;
    let mut report = PlanReport::from(&planned).with_map(input.notes);
    for cell in &mut report.result.cells {
        cell.solve_time_ms = SOLVE_TIME_MS;
    }
    Ok(Exchange {
        request,
        answer: answer(file, &report)?,
    })
}

fn fleet_example(limits: &Limits, synthesis: &SynthesisSettings) -> Result<Exchange, ExampleError> {
    let file = "fleet-crossing.json";
    let request = json_of(file)?;
    let doc: FleetPlanRequestDoc = typed(file, &request)?;
    let input = validate_fleet_request(&doc, limits).map_err(fail(file))?;
    let problem = input.problem;
    let settings = FleetSettings {
        plan: PlanSettings {
            synthesis: *synthesis,
            limits: *limits,
            ..PlanSettings::default()
        },
        ..FleetSettings::default()
    };
    let fleet =
        plan_fleet(&problem, &settings, &SolveEach, &Cancel::never()).map_err(fail(file))?;
    let mut report = FleetPlanReport::new(&problem, &fleet).with_map(input.notes);
    for robot in &mut report.robots {
        for cell in &mut robot.plan.result.cells {
            cell.solve_time_ms = SOLVE_TIME_MS;
        }
    }
    Ok(Exchange {
        request,
        answer: answer(file, &report)?,
    })
}

/// The fleet rollout example's `rollout`: uniform noise at the example's disturbance bound
/// (0.05), starts in the tubes, paths sampled every 200 steps (2 s).
pub const FLEET_ROLLOUT: &str = r#"{"noise": {"kind": "uniform", "bound": 0.05, "seed": 7}, "start": "tube", "seed": 1, "sample_every": 200}"#;

/// The answer of [`fleet_example`] (as the document shows it) simulated under [`FLEET_ROLLOUT`].
fn fleet_rollout_example(
    limits: &Limits,
    synthesis: &SynthesisSettings,
    fleet: &Exchange,
) -> Result<Exchange, ExampleError> {
    let file = "fleet-crossing.json";
    let rollout: Value = serde_json::from_str(FLEET_ROLLOUT).map_err(fail(file))?;
    let request = serde_json::json!({"fleet": fleet.answer, "rollout": rollout});
    let doc: FleetRolloutRequestDoc = typed(file, &request)?;
    let input = validate_fleet_rollout(&doc, limits).map_err(fail(file))?;
    let solutions: Vec<ScenarioSolution> = (input.robots.iter())
        .map(|r| solve_scenario(&r.scenario, synthesis))
        .collect();
    let controllers = input
        .controllers(&solutions.iter().collect::<Vec<_>>())
        .map_err(fail(file))?;
    let report = input
        .simulate(&controllers, &Cancel::never())
        .map_err(fail(file))?;
    Ok(Exchange {
        request,
        answer: answer(file, &report)?,
    })
}

/// The trajectory example's query: `dt=0.5&lookahead=0.2` (nine samples of the 4 s segment).
pub const TRAJECTORY_QUERY: &str = r#"{"dt": 0.5, "lookahead": 0.2}"#;

/// The trajectory of the scenario of [`solve_example`] under [`TRAJECTORY_QUERY`].
fn trajectory_example(stored: &Solved, limits: &Limits) -> Result<Exchange, ExampleError> {
    let file = "worked-example-1.json";
    let request: Value = serde_json::from_str(TRAJECTORY_QUERY).map_err(fail(file))?;
    let query: TrajectoryQuery = typed(file, &request)?;
    let asked = validate_trajectory(&query, &stored.scenario, limits).map_err(fail(file))?;
    let tr = trajectory::sample(&stored.scenario, asked.dt, &asked.options).map_err(fail(file))?;
    Ok(Exchange {
        request,
        answer: answer(file, &TrajectoryDoc::from(tr))?,
    })
}

/// The CSV example's query (`trajectory.csv`): the samples of [`TRAJECTORY_QUERY`]'s step, without
/// the robot.
pub const TRAJECTORY_CSV_QUERY: &str = "dt=0.5";

/// A query with more samples than the default limit (4 s every 10 µs: 400 001 > 50 000).
pub const TRAJECTORY_TOO_LARGE_QUERY: &str = "dt=0.00001";

/// A query whose `dt` is not a number.
pub const TRAJECTORY_INVALID_QUERY: &str = "dt=abc";

/// The trajectory of the scenario of [`solve_example`] as CSV under [`TRAJECTORY_CSV_QUERY`], its
/// numbers rounded to [`DECIMALS`] as the JSON examples' are (the CSV writes them as JSON does).
fn trajectory_csv_example(stored: &Solved, limits: &Limits) -> Result<Exchange, ExampleError> {
    let file = "worked-example-1.json";
    let query: TrajectoryQuery =
        parse_query(TRAJECTORY_CSV_QUERY).map_err(|f| fail(file)(f.message))?;
    let asked = validate_trajectory(&query, &stored.scenario, limits).map_err(fail(file))?;
    let tr = trajectory::sample(&stored.scenario, asked.dt, &asked.options).map_err(fail(file))?;
    let rounded: TrajectoryDoc = typed(file, &answer(file, &TrajectoryDoc::from(tr))?)?;
    Ok(Exchange {
        request: Value::String(TRAJECTORY_CSV_QUERY.into()),
        answer: Value::String(trajectory_csv(&rounded)),
    })
}

/// The problem the trajectory route answers `query` with over the scenario of [`solve_example`],
/// made the way the route makes it: the query parsed, then validated against the scenario.
fn trajectory_refused_example(
    stored: &Solved,
    limits: &Limits,
    query: &'static str,
) -> Result<Exchange, ExampleError> {
    let file = "worked-example-1.json";
    let refusal = match parse_query::<TrajectoryQuery>(query) {
        Err(f) => ApiError::InvalidQuery {
            pointer: f.pointer,
            message: f.message,
        },
        Ok(q) => match validate_trajectory(&q, &stored.scenario, limits) {
            Err(inv) => ApiError::from(inv),
            Ok(_) => return Err(fail(file)(format!("the query {query} is not refused"))),
        },
    };
    Ok(Exchange {
        request: Value::String(query.into()),
        answer: answer(file, &refusal.problem())?,
    })
}

/// The scenario of the `not_certified` example: its file with no `parameters`, whose default gain
/// bound leaves its one cell infeasible.
pub const NOT_CERTIFIED_FILE: &str = "worked-example-2.json";

/// The problem the controller routes answer for [`NOT_CERTIFIED_FILE`] without its parameters.
fn not_certified_example(
    limits: &Limits,
    synthesis: &SynthesisSettings,
) -> Result<Exchange, ExampleError> {
    let file = NOT_CERTIFIED_FILE;
    let mut request = json_of(file)?;
    let fields = request
        .as_object_mut()
        .ok_or_else(|| fail(file)("not an object"))?;
    fields.insert("parameters".into(), Value::Object(Default::default()));
    let doc: ScenarioDoc = typed(file, &request)?;
    let scenario = validate_scenario(&doc, limits, "").map_err(fail(file))?;
    let solution = solve_scenario(&scenario, synthesis);
    let refusal = match splinetrack_core::runtime::bundle(&scenario, &solution) {
        Err(splinetrack_core::runtime::BundleError::NotCertified { cells }) => {
            ApiError::NotCertified(cells)
        }
        Err(e) => return Err(fail(file)(e)),
        Ok(_) => return Err(fail(file)("certified without its parameters")),
    };
    Ok(Exchange {
        request,
        answer: answer(file, &refusal.problem())?,
    })
}

/// The controller bundle of the scenario of [`solve_example`].
fn controller_example(stored: &Solved) -> Result<Exchange, ExampleError> {
    let file = "worked-example-1.json";
    let bundle = splinetrack_core::runtime::bundle(&stored.scenario, &stored.solution)
        .map_err(fail(file))?;
    Ok(Exchange {
        request: Value::Null,
        answer: answer(file, &splinetrack_documents::ControllerDoc::from(&bundle))?,
    })
}

/// The C header of the scenario of [`solve_example`].
fn controller_header_example(stored: &Solved) -> Result<Exchange, ExampleError> {
    let file = "worked-example-1.json";
    let bundle = splinetrack_core::runtime::bundle(&stored.scenario, &stored.solution)
        .map_err(fail(file))?;
    Ok(Exchange {
        request: Value::Null,
        answer: Value::String(splinetrack_documents::controller_header(&bundle)),
    })
}

fn fail<E: std::fmt::Display>(file: &'static str) -> impl Fn(E) -> ExampleError {
    move |e| ExampleError {
        file,
        why: e.to_string(),
    }
}

/// The file's JSON, as checked in.
fn json_of(file: &'static str) -> Result<Value, ExampleError> {
    let text = FILES
        .iter()
        .find(|(name, _)| *name == file)
        .map(|(_, text)| *text)
        .ok_or_else(|| fail(file)("not among the files of src/http/examples.rs"))?;
    serde_json::from_str(text).map_err(fail(file))
}

fn typed<T: DeserializeOwned>(file: &'static str, value: &Value) -> Result<T, ExampleError> {
    T::deserialize(value).map_err(fail(file))
}

/// A rollout document with only its listed agents, sampled every [`SAMPLE_EVERY`] steps.
fn shortened(file: &'static str, mut rollout: Value) -> Result<Value, ExampleError> {
    let fields = rollout
        .as_object_mut()
        .ok_or_else(|| fail(file)("the rollout is not an object"))?;
    fields.remove("random_agents");
    fields.insert("sample_every".into(), SAMPLE_EVERY.into());
    Ok(rollout)
}

/// Validates a rollout (pointers under `base`) and simulates it on one thread, as the service does.
fn run_rollout(
    file: &'static str,
    (scenario, solution): (&Scenario, &ScenarioSolution),
    doc: &RolloutDoc,
    base: &str,
    limits: &Limits,
) -> Result<RolloutReport, ExampleError> {
    let spec = validate_rollout(doc, scenario, limits, base).map_err(fail(file))?;
    let controllers = solution
        .controllers()
        .map_err(|cells| fail(file)(format!("cells {cells:?} are not certified")))?;
    let outcome =
        simulate_on(scenario, &controllers, &spec, 1, &Cancel::never()).map_err(fail(file))?;
    Ok(RolloutReport::from(outcome))
}

/// An answer as the document shows it: serialized, non-integers rounded to [`DECIMALS`].
fn answer<T: Serialize>(file: &'static str, report: &T) -> Result<Value, ExampleError> {
    let mut value = serde_json::to_value(report).map_err(fail(file))?;
    round(&mut value);
    Ok(value)
}

fn round(value: &mut Value) {
    match value {
        Value::Number(n) if n.is_f64() => {
            if let Some(x) = n.as_f64() {
                let scale = 10f64.powi(DECIMALS);
                // `+ 0.0` writes -0.0 as 0.0
                let r = (x * scale).round() / scale + 0.0;
                if r.is_finite() {
                    *value = Value::from(r);
                }
            }
        }
        Value::Array(items) => items.iter_mut().for_each(round),
        Value::Object(fields) => fields.values_mut().for_each(round),
        _ => {}
    }
}
