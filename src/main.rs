//! The `splinetrack` command: `solve`, `rollout`, `plot`, `trajectory`, `export`, `decompose`,
//! `plan`, `fleet`, `mapf`, and the service's `serve`, `openapi`, `healthcheck`.

use clap::{Parser, Subcommand};

use splinetrack::cli::{
    is_map_yaml, parse, print_json, print_text, read_document, read_input, read_map_yaml,
    read_mapf_request, CliError,
};
use splinetrack::config::ServeArgs;
use splinetrack_core::cancel::Cancel;
use splinetrack_core::fleet::{plan_fleet, FleetPlan, FleetSettings};
use splinetrack_core::geometry::{Decomposition, FreeSpace};
use splinetrack_core::planning::{Plan, PlanError, PlanProblem, PlanSettings, PlanSpace};
use splinetrack_core::render::{self, RenderError};
use splinetrack_core::rollout::{simulate, RolloutSpec};
use splinetrack_core::runtime::BundleError;
use splinetrack_core::scenario::Scenario;
use splinetrack_core::synthesis::{solve_scenario, ScenarioSolution, SolveEach, SynthesisSettings};
use splinetrack_core::Limits;
use splinetrack_documents::{
    controller_header, trajectory_csv, validate_decompose_request, validate_fleet_request,
    validate_fleet_rollout, validate_plan_request, validate_rollout, validate_scenario,
    validate_trajectory, ControllerDoc, DecomposeReport, DecomposeRequestDoc, FleetCosts,
    FleetInput, FleetPlanReport, FleetPlanRequestDoc, FleetRolloutReport, FleetRolloutRequestDoc,
    MapfFleetOptions, PlanReport, PlanRequestDoc, PlotKind, RolloutReport, RolloutRequestDoc,
    ScenarioDoc, SolveReport, TrajectoryDoc, TrajectoryFormat, TrajectoryQuery,
};

#[derive(Parser)]
#[command(
    name = "splinetrack",
    version,
    about = "Certified tracking controllers for Bézier references in convex cells"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Synthesize every cell of a scenario document and print the solve result.
    Solve {
        /// The scenario document (`-` for standard input).
        file: String,
    },
    /// Simulate agents: the file is `{"scenario": …, "rollout": …}`.
    Rollout { file: String },
    /// Draw as SVG on stdout: a scenario, a `{"scenario", "rollout"}` document with its agents, a
    /// decomposition request (`{"map"}`: the map and its cells), a plan request (`"start"` and
    /// `"goal"`: the planned route over its map) or a fleet request (`"robots"`: every robot's
    /// route, tube and schedule over the map).
    Plot { file: String },
    /// Serve the HTTP/JSON API (flags or SPLINETRACK_* environment variables; see --help).
    Serve(Box<ServeArgs>),
    /// Print the OpenAPI 3.1 document of the HTTP API (the one checked in at openapi/openapi.json).
    Openapi,
    /// Probe a running server (for container health checks): exit 0 when GET PATH answers 2xx.
    Healthcheck {
        /// The server's listen address (0.0.0.0 is probed on 127.0.0.1).
        #[arg(long, env = "SPLINETRACK_ADDR", default_value = splinetrack::config::DEFAULT_ADDR)]
        addr: std::net::SocketAddr,
        #[arg(long, default_value = "/readyz")]
        path: String,
        #[arg(long, default_value_t = 2000)]
        timeout_ms: u64,
    },
    /// Cut a map (`{"map": …}`, or a ROS map_server `map.yaml`) into overlapping convex cells;
    /// print the cells and their overlaps.
    Decompose { file: String },
    /// Plan a certified route (`{"map" | "cells", "start", "goal", "speed", …}`); print the route,
    /// its scenario, the solve result and the adjustments made.
    Plan {
        file: String,
        /// A ROS map_server `map.yaml` to plan on, instead of the request's `map`.
        #[arg(long)]
        map: Option<String>,
    },
    /// Plan a fleet (`{"map" | "cells", "speed", "parameters", "robots": [{"id", "start", "goal"}, …]}`):
    /// every robot's plan and schedule on the shared clock, and the separation they keep.
    Fleet { file: String },
    /// Plan a MAPF benchmark as a fleet: a MovingAI `.map` (or the 0/1 matrix form), its `.scen`
    /// (or the `x y gx gy` form), and the first N agents with distinct starts and distinct goals,
    /// each a robot from its start cell's centre to its goal cell's; planned as `fleet` plans.
    /// Prints the answer of `fleet`.
    Mapf {
        /// The map file.
        map: String,
        /// The scenario file.
        scen: String,
        /// How many agents (robots).
        #[arg(long)]
        agents: usize,
        /// The side of a cell (m).
        #[arg(long, default_value_t = 1.0)]
        cell_size: f64,
        /// Every robot's nominal speed (m/s).
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
        /// Every robot's clearance (m).
        #[arg(long, default_value_t = 0.25)]
        clearance: f64,
        /// Every robot's tube radius (m).
        #[arg(long, default_value_t = 0.1)]
        tube_radius: f64,
        /// Every robot's speed limit (m/s).
        #[arg(long, default_value_t = 1.5)]
        max_speed: f64,
        /// The disturbance bound.
        #[arg(long, default_value_t = 0.02)]
        disturbance: f64,
        /// Print a short table (robots, success, planning seconds, sum of costs, makespan, min
        /// margin) instead of the answer.
        #[arg(long)]
        summary: bool,
        /// Also write the fleet request document to this file (to POST to /v1/fleet/plan).
        #[arg(long)]
        request_out: Option<String>,
    },
    /// Simulate a planned fleet (`{"fleet": <the answer of fleet>, "rollout": {…}}`): every robot
    /// together on the shared clock with its schedule; print each robot's rollout, every pair's
    /// smallest distance and a summary (the answer of POST /v1/fleet/rollouts).
    FleetRollout {
        file: String,
        /// Print the rollout as an animated SVG (SMIL, no scripts) instead of JSON.
        #[arg(long)]
        svg: bool,
    },
    /// Export a scenario's certified controllers for a robot (on stdout): the controller bundle
    /// as JSON (the document of GET /v1/scenarios/{id}/controller) or a self-contained C99
    /// header (that of GET /v1/scenarios/{id}/controller.h). Every cell must be certified.
    Export {
        /// The scenario document (`-` for standard input).
        file: String,
        /// `json` or `c`.
        #[arg(long, default_value = "json", value_parser = ["json", "c"])]
        format: String,
    },
    /// Sample a scenario's reference in time (JSON or CSV on stdout): time, segment, position,
    /// velocity, acceleration, heading, and with --lookahead the command (v, ω) of a
    /// differential-drive robot whose look-ahead point follows the reference. Nothing is solved:
    /// the reference does not depend on the certificate.
    Trajectory {
        /// The scenario document (`-` for standard input).
        file: String,
        /// The sample step (s) [default: 0.1].
        #[arg(long, allow_negative_numbers = true)]
        dt: Option<f64>,
        /// `json` (one line) or `csv` (a header row, then one row per sample).
        #[arg(long, default_value = "json", value_parser = ["json", "csv"])]
        format: String,
        /// The robot's look-ahead distance ℓ (m); adds its columns (2-D scenarios only).
        #[arg(long, allow_negative_numbers = true)]
        lookahead: Option<f64>,
        /// The robot's initial heading θ₀ (rad) [default: the reference's initial heading].
        #[arg(long, allow_negative_numbers = true)]
        heading: Option<f64>,
    },
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Solve { file } => solve(&file),
        Command::Rollout { file } => rollout(&file),
        Command::Plot { file } => plot(&file),
        Command::Serve(args) => serve(&args),
        Command::Openapi => print_text(&splinetrack::http::openapi::document_json()),
        Command::Healthcheck {
            addr,
            path,
            timeout_ms,
        } => healthcheck(addr, &path, timeout_ms),
        Command::Decompose { file } => decompose(&file),
        Command::Plan { file, map } => plan(&file, map.as_deref()),
        Command::Fleet { file } => fleet(&file),
        Command::Mapf {
            map,
            scen,
            agents,
            cell_size,
            speed,
            clearance,
            tube_radius,
            max_speed,
            disturbance,
            summary,
            request_out,
        } => mapf(
            &map,
            &scen,
            agents,
            &MapfFleetOptions {
                cell_size,
                speed,
                clearance,
                tube_radius,
                max_speed,
                disturbance_bound: disturbance,
            },
            summary,
            request_out.as_deref(),
        ),
        Command::FleetRollout { file, svg } => fleet_rollout(&file, svg),
        Command::Export { file, format } => export(&file, &format),
        Command::Trajectory {
            file,
            dt,
            format,
            lookahead,
            heading,
        } => trajectory(
            &file,
            &TrajectoryQuery {
                dt,
                lookahead,
                heading,
            },
            if format == "csv" {
                TrajectoryFormat::Csv
            } else {
                TrajectoryFormat::Json
            },
        ),
    };
    if let Err(e) = result {
        eprintln!(
            "{}",
            serde_json::to_string_pretty(&e.to_json()).unwrap_or_else(|_| e.to_string())
        );
        std::process::exit(e.exit_code());
    }
}

/// `serve`'s exit status when the grace period ran out with requests in flight (0: every request
/// was answered; 2: the configuration is invalid or the address cannot be bound).
const EXIT_GRACE_EXPIRED: i32 = 3;

fn serve(args: &ServeArgs) -> Result<(), CliError> {
    return_large_blocks_to_the_system();
    let config = args
        .resolve()
        .map_err(|e| CliError::Refused(e.to_string()))?;
    match splinetrack::http::serve(config) {
        Ok(splinetrack::http::Stopped::Drained) => Ok(()),
        // the runtime is gone and every log line written: nothing is left to drop
        Ok(splinetrack::http::Stopped::GraceExpired { .. }) => {
            std::process::exit(EXIT_GRACE_EXPIRED)
        }
        Err(e) => Err(CliError::Refused(format!("cannot serve: {e}"))),
    }
}

/// Blocks of at least this many bytes are mapped on their own, and unmapped when freed.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const MMAP_THRESHOLD: libc::c_int = 128 * 1024;

/// Makes glibc's allocator give the memory of large requests back to the system. By default it
/// raises its mmap threshold each time a large block is freed, so that later large blocks (bodies,
/// decoded grids, answers) come from its heaps, which it seldom shrinks: after twenty 5.6 MB grids
/// the server kept 140–220 MiB of its 250 MiB peak. A fixed threshold of 128 KiB (glibc's
/// initial one) maps every large block on its own and unmaps it when freed. An operator's own
/// `GLIBC_TUNABLES` for malloc is left in charge.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn return_large_blocks_to_the_system() {
    let tuned = std::env::var("GLIBC_TUNABLES").is_ok_and(|t| t.contains("glibc.malloc."));
    if !tuned {
        // SAFETY: mallopt sets one parameter of glibc's allocator and has no other effect; it is
        // called once, before the runtime or any other thread starts.
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD);
        }
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn return_large_blocks_to_the_system() {}

fn healthcheck(addr: std::net::SocketAddr, path: &str, timeout_ms: u64) -> Result<(), CliError> {
    use splinetrack::http::probe::{get_status, probe_addr};
    let target = probe_addr(addr);
    match get_status(target, path, std::time::Duration::from_millis(timeout_ms)) {
        Ok(status) if (200..300).contains(&status) => Ok(()),
        Ok(status) => Err(CliError::Refused(format!(
            "{target}{path} answered {status}"
        ))),
        Err(e) => Err(CliError::Refused(format!("{target}{path}: {e}"))),
    }
}

fn solve(file: &str) -> Result<(), CliError> {
    let doc: ScenarioDoc = read_document(file)?;
    let scenario = validate_scenario(&doc, &Limits::default(), "")?;
    print_json(&SolveReport::from(&solve_scenario(
        &scenario,
        &SynthesisSettings::default(),
    )))
}

/// The bundle of a solved scenario document, in the format asked.
fn export(file: &str, format: &str) -> Result<(), CliError> {
    let doc: ScenarioDoc = read_document(file)?;
    let scenario = validate_scenario(&doc, &Limits::default(), "")?;
    let solution = solve_scenario(&scenario, &SynthesisSettings::default());
    let bundle = splinetrack_core::runtime::bundle(&scenario, &solution).map_err(|e| match e {
        BundleError::NotCertified { cells } => CliError::Refused(format!(
            "cells {cells:?} are not certified, so there is no controller to export; run \
             `splinetrack solve` for their diagnosis"
        )),
        other => CliError::Refused(other.to_string()),
    })?;
    match format {
        "c" => print_text(&controller_header(&bundle)),
        _ => print_json(&ControllerDoc::from(&bundle)),
    }
}

/// Validates both parts, synthesizes, and refuses scenarios with uncertified cells.
fn prepare(doc: &RolloutRequestDoc) -> Result<(Scenario, ScenarioSolution, RolloutSpec), CliError> {
    let limits = Limits::default();
    let scenario = validate_scenario(&doc.scenario, &limits, "/scenario")?;
    let spec = validate_rollout(&doc.rollout, &scenario, &limits, "/rollout")?;
    let solution = solve_scenario(&scenario, &SynthesisSettings::default());
    Ok((scenario, solution, spec))
}

fn rollout(file: &str) -> Result<(), CliError> {
    let doc: RolloutRequestDoc = read_document(file)?;
    let (scenario, solution, spec) = prepare(&doc)?;
    let controllers = solution.controllers().map_err(|cells| {
        CliError::Refused(format!(
            "cells {cells:?} are not certified; run `splinetrack solve` for their diagnosis"
        ))
    })?;
    print_json(&RolloutReport::from(simulate(
        &scenario,
        &controllers,
        &spec,
    )))
}

fn plot(file: &str) -> Result<(), CliError> {
    let bytes = read_input(file)?;
    let value: serde_json::Value = parse(file, &bytes)?;
    let svg = match PlotKind::of(&value) {
        PlotKind::Fleet => {
            let (input, planned) = plan_fleet_document(&parse(file, &bytes)?)?;
            render::plot_fleet(&input.problem, &planned)
        }
        PlotKind::Plan => {
            let doc: PlanRequestDoc = parse(file, &bytes)?;
            let problem = validate_plan_request(&doc, &Limits::default())?.problem;
            let plan = run_plan(&problem)?;
            let map = match &problem.space {
                PlanSpace::Map(space) => Some(space),
                PlanSpace::Cells(_) => None,
            };
            render::plot_plan(map, &plan, None)
        }
        PlotKind::Decomposition => {
            let doc: DecomposeRequestDoc = parse(file, &bytes)?;
            let space = validate_decompose_request(&doc, &Limits::default())?.space;
            render::plot_decomposition(&space, &run_decompose(&space)?)
        }
        PlotKind::Rollout => {
            let doc: RolloutRequestDoc = parse(file, &bytes)?;
            let (scenario, solution, spec) = prepare(&doc)?;
            render::check_drawable(&scenario).map_err(refused)?;
            let report = solution
                .controllers()
                .ok()
                .map(|c| simulate(&scenario, &c, &spec));
            render::plot(&scenario, Some(&solution), report.as_ref())
        }
        PlotKind::Scenario => {
            let doc: ScenarioDoc = parse(file, &bytes)?;
            let scenario = validate_scenario(&doc, &Limits::default(), "")?;
            render::check_drawable(&scenario).map_err(refused)?;
            let solution = solve_scenario(&scenario, &SynthesisSettings::default());
            render::plot(&scenario, Some(&solution), None)
        }
    }
    .map_err(refused)?;
    print_text(&svg)
}

fn refused(e: RenderError) -> CliError {
    CliError::Refused(e.to_string())
}

fn decompose(file: &str) -> Result<(), CliError> {
    let doc: DecomposeRequestDoc = if is_map_yaml(file) {
        DecomposeRequestDoc {
            map: read_map_yaml(file)?,
        }
    } else {
        read_document(file)?
    };
    let map = validate_decompose_request(&doc, &Limits::default())?;
    print_json(&DecomposeReport::from(&run_decompose(&map.space)?).with_map(map.notes))
}

fn run_decompose(space: &FreeSpace) -> Result<Decomposition, CliError> {
    splinetrack_core::geometry::decompose(space, &Default::default(), &Cancel::never()).map_err(
        |e| match e.too_large_at("/map") {
            Some(inv) => CliError::Invalid(inv),
            None => CliError::Refused(e.to_string()),
        },
    )
}

fn plan(file: &str, map: Option<&str>) -> Result<(), CliError> {
    let mut doc: PlanRequestDoc = read_document(file)?;
    if let Some(yaml) = map {
        if doc.map.is_some() || doc.cells.is_some() {
            return Err(CliError::Refused(format!(
                "{file} has its own `map` or `cells`: give --map only with a request without them"
            )));
        }
        doc.map = Some(read_map_yaml(yaml)?);
    }
    let input = validate_plan_request(&doc, &Limits::default())?;
    print_json(&PlanReport::from(&run_plan(&input.problem)?).with_map(input.notes))
}

fn run_plan(problem: &PlanProblem) -> Result<Plan, CliError> {
    splinetrack_core::planning::plan(problem, &PlanSettings::default()).map_err(plan_failure)
}

fn plan_failure(e: PlanError) -> CliError {
    match e {
        PlanError::Invalid(inv) => CliError::Invalid(inv),
        PlanError::Internal(why) => CliError::Refused(why),
        PlanError::Cancelled(c) => CliError::Refused(c.to_string()),
    }
}

/// A fleet request validated and planned, as `POST /v1/fleet/plan` plans it.
fn plan_fleet_document(doc: &FleetPlanRequestDoc) -> Result<(FleetInput, FleetPlan), CliError> {
    let input = validate_fleet_request(doc, &Limits::default())?;
    let planned = plan_validated_fleet(&input)?;
    Ok((input, planned))
}

/// The planning of [`plan_fleet_document`], once validated.
fn plan_validated_fleet(input: &FleetInput) -> Result<FleetPlan, CliError> {
    plan_fleet(
        &input.problem,
        &FleetSettings::default(),
        &SolveEach,
        &Cancel::never(),
    )
    .map_err(plan_failure)
}

/// `splinetrack mapf`: the MAPF files as a fleet request, planned as `fleet` plans it; the
/// answer, or with `summary` a short table (printed also when planning is refused, before the
/// refusal).
fn mapf(
    map: &str,
    scen: &str,
    agents: usize,
    options: &MapfFleetOptions,
    summary: bool,
    request_out: Option<&str>,
) -> Result<(), CliError> {
    let doc = read_mapf_request(map, scen, agents, options)?;
    if let Some(path) = request_out {
        let mut text = serde_json::to_string(&doc).map_err(|e| CliError::Refused(e.to_string()))?;
        text.push('\n');
        std::fs::write(path, text).map_err(|source| CliError::Io {
            path: path.to_string(),
            source,
        })?;
    }
    if !summary {
        let (input, planned) = plan_fleet_document(&doc)?;
        return print_json(&FleetPlanReport::new(&input.problem, &planned).with_map(input.notes));
    }
    let clock = std::time::Instant::now();
    let input = validate_fleet_request(&doc, &Limits::default())?;
    let validated = clock.elapsed().as_secs_f64();
    let clock = std::time::Instant::now();
    let planned = plan_validated_fleet(&input);
    let planning = clock.elapsed().as_secs_f64();
    let row = |k: &str, v: String| format!("{k:<20} {v}\n");
    let mut table = row("robots", doc.robots.len().to_string());
    match &planned {
        Ok(plan) => {
            let c = FleetCosts::of(plan);
            table += &row("success", "yes".into());
            table += &row("validation (s)", format!("{validated:.3}"));
            table += &row("planning (s)", format!("{planning:.3}"));
            table += &row(
                "sum of costs (s)",
                format!("{:.2} ({:.3} × alone)", c.sum_of_costs, c.sum_ratio()),
            );
            table += &row(
                "makespan (s)",
                format!("{:.2} ({:.3} × alone)", c.makespan, c.makespan_ratio()),
            );
            table += &row(
                "min margin (m)",
                c.min_margin.map_or("-".into(), |m| format!("{m:.3}")),
            );
        }
        Err(e) => {
            table += &row("success", format!("no: {}", refusal_code(e)));
            table += &row("validation (s)", format!("{validated:.3}"));
            table += &row("planning (s)", format!("{planning:.3}"));
        }
    }
    print_text(&table)?;
    planned.map(|_| ())
}

/// The code of a refusal: its first error's, or `refused`.
fn refusal_code(e: &CliError) -> String {
    match e {
        CliError::Invalid(inv) => inv
            .errors()
            .first()
            .map_or("invalid_document", |e| e.code.as_str())
            .to_string(),
        _ => "refused".into(),
    }
}

/// The answer of `POST /v1/fleet/plan` to the same document.
fn fleet(file: &str) -> Result<(), CliError> {
    let (input, planned) = plan_fleet_document(&read_document(file)?)?;
    print_json(&FleetPlanReport::new(&input.problem, &planned).with_map(input.notes))
}

/// The answer of `POST /v1/fleet/rollouts` to the same document (the scenarios solved here), or
/// with `svg` its animation.
fn fleet_rollout(file: &str, svg: bool) -> Result<(), CliError> {
    let doc: FleetRolloutRequestDoc = read_document(file)?;
    let input = validate_fleet_rollout(&doc, &Limits::default())?;
    let settings = SynthesisSettings::default();
    let solutions: Vec<ScenarioSolution> = (input.robots.iter())
        .map(|r| solve_scenario(&r.scenario, &settings))
        .collect();
    let controllers = input.controllers(&solutions.iter().collect::<Vec<_>>())?;
    let rollout = input
        .run(&controllers, &Cancel::never())
        .map_err(|c| CliError::Refused(c.to_string()))?;
    if svg {
        let picture = input
            .animate(&rollout)
            .map_err(|e| CliError::Refused(e.to_string()))?;
        return print_text(&picture);
    }
    print_json(&FleetRolloutReport::new(&input, rollout))
}

/// The same samples as `GET /v1/scenarios/{id}/trajectory` (or `trajectory.csv`) with the same
/// query: the same JSON (compact, with a final newline) or the same CSV.
fn trajectory(
    file: &str,
    query: &TrajectoryQuery,
    format: TrajectoryFormat,
) -> Result<(), CliError> {
    let doc: ScenarioDoc = read_document(file)?;
    let limits = Limits::default();
    let scenario = validate_scenario(&doc, &limits, "")?;
    let asked = validate_trajectory(query, &scenario, &limits)?;
    let tr = splinetrack_core::trajectory::sample(&scenario, asked.dt, &asked.options)?;
    let doc = TrajectoryDoc::from(tr);
    match format {
        TrajectoryFormat::Json => {
            let mut text =
                serde_json::to_string(&doc).map_err(|e| CliError::Refused(e.to_string()))?;
            text.push('\n');
            print_text(&text)
        }
        TrajectoryFormat::Csv => print_text(&trajectory_csv(&doc)),
    }
}
