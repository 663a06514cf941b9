//! A MAPF benchmark (a MovingAI `.map` or 0/1 matrix and its scenario) planned as a fleet, one row
//! per number of agents:
//!
//! ```text
//! cargo run --release -p splinetrack-benches --bin mapf -- MAP SCEN --agents 10,25,50 \
//!     [--runs K] [--cell-size 1] [--speed 1] [--clearance 0.25] [--tube-radius 0.1] \
//!     [--max-speed 1.5] [--disturbance 0.02]
//! ```
//!
//! Each run takes the whole path of `splinetrack mapf`: the files read into a fleet request
//! (`read`), the request validated (`validate`: its grid traced into a free space, the robots
//! checked), the fleet planned (`plan`: every robot's decomposition, route and synthesis, its
//! schedule, and the separation report, which the planner does not time apart yet), and the
//! answer written (`answer`). `decompose` is one decomposition of the free space, timed apart
//! (each robot's plan decomposes it). Times are the medians over `--runs` runs (default 1).
//!
//! A robot's cost is its arrival on the shared clock (start delay, holds and its plan's segment
//! durations); `soc` and `makespan` are given with their ratios to the robots' plans alone.

use std::time::Instant;

use splinetrack_core::cancel::Cancel;
use splinetrack_core::error::Invalid;
use splinetrack_core::fleet::{plan_fleet, FleetSettings};
use splinetrack_core::planning::PlanError;
use splinetrack_core::synthesis::SolveEach;
use splinetrack_core::Limits;
use splinetrack_documents::{
    mapf_fleet_request, parse_mapf_map, parse_mapf_scenario, pick_agents, validate_fleet_request,
    FleetCosts, FleetPlanReport, MapfFleetOptions, TextError,
};

struct Args {
    map: String,
    scen: String,
    agents: Vec<usize>,
    runs: usize,
    options: MapfFleetOptions,
}

const USAGE: &str = "mapf MAP SCEN --agents N[,N…] [--runs K] [--cell-size S] [--speed V] \
[--clearance C] [--tube-radius R] [--max-speed V] [--disturbance W]";

fn args() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let mut files = Vec::new();
    let mut agents = Vec::new();
    let mut runs = 1;
    let mut o = MapfFleetOptions::default();
    while let Some(a) = it.next() {
        let mut value = |name: &str| -> Result<f64, String> {
            it.next()
                .and_then(|v| v.parse().ok())
                .ok_or_else(|| format!("{name} takes a number"))
        };
        match a.as_str() {
            "--agents" => {
                let list = it.next().ok_or("--agents takes a list")?;
                for n in list.split(',') {
                    agents.push(n.trim().parse().map_err(|_| format!("--agents: `{n}`"))?);
                }
            }
            "--runs" => runs = value("--runs")?.max(1.0) as usize,
            "--cell-size" => o.cell_size = value("--cell-size")?,
            "--speed" => o.speed = value("--speed")?,
            "--clearance" => o.clearance = value("--clearance")?,
            "--tube-radius" => o.tube_radius = value("--tube-radius")?,
            "--max-speed" => o.max_speed = value("--max-speed")?,
            "--disturbance" => o.disturbance_bound = value("--disturbance")?,
            "-h" | "--help" => return Err(USAGE.into()),
            f if !f.starts_with("--") => files.push(f.to_string()),
            other => return Err(format!("unknown flag {other}\n{USAGE}")),
        }
    }
    let [map, scen] = <[String; 2]>::try_from(files).map_err(|_| USAGE.to_string())?;
    if agents.is_empty() {
        return Err(USAGE.into());
    }
    Ok(Args {
        map,
        scen,
        agents,
        runs,
        options: o,
    })
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

fn lines(path: &str, errors: &[TextError]) -> String {
    errors
        .iter()
        .map(|e| format!("{path}:{}: {}", e.line, e.message))
        .collect::<Vec<_>>()
        .join("\n")
}

fn code(e: &Invalid) -> String {
    e.errors()
        .first()
        .map_or("invalid", |e| e.code.as_str())
        .to_string()
}

/// One run: its times (s) and how it ended.
struct Run {
    read: f64,
    validate: f64,
    decompose: f64,
    plan: f64,
    answer: f64,
    outcome: Result<FleetCosts, String>,
}

fn run(a: &Args, n: usize) -> Result<Run, String> {
    let clock = Instant::now();
    let text = std::fs::read_to_string(&a.map).map_err(|e| format!("{}: {e}", a.map))?;
    let scen = std::fs::read_to_string(&a.scen).map_err(|e| format!("{}: {e}", a.scen))?;
    let limits = Limits::default();
    let grid = parse_mapf_map(&text, limits.max_grid_cells).map_err(|e| lines(&a.map, &e))?;
    let scenario = parse_mapf_scenario(&scen).map_err(|e| lines(&a.scen, &e))?;
    let picked = pick_agents(&scenario, &grid, n).map_err(|e| lines(&a.scen, &e))?;
    let doc = mapf_fleet_request(&text, &grid, &scenario, &picked, &a.options);
    let read = clock.elapsed().as_secs_f64();
    let clock = Instant::now();
    // the robot limit is the validator's: above it the refusal is this row's outcome
    let mut out = Run {
        read,
        validate: 0.0,
        decompose: f64::NAN,
        plan: f64::NAN,
        answer: f64::NAN,
        outcome: Err(String::new()),
    };
    let input = match validate_fleet_request(&doc, &limits) {
        Ok(input) => input,
        Err(e) => {
            out.validate = clock.elapsed().as_secs_f64();
            out.outcome = Err(code(&e));
            return Ok(out);
        }
    };
    out.validate = clock.elapsed().as_secs_f64();
    if let splinetrack_core::planning::PlanSpace::Map(space) = input.problem.space() {
        let clock = Instant::now();
        let d = splinetrack_core::geometry::decompose(space, &Default::default(), &Cancel::never());
        out.decompose = clock.elapsed().as_secs_f64();
        if let Err(e) = d {
            out.outcome = Err(format!("decompose: {e}"));
            return Ok(out);
        }
    }
    let clock = Instant::now();
    let planned = plan_fleet(
        &input.problem,
        &FleetSettings::default(),
        &SolveEach,
        &Cancel::never(),
    );
    out.plan = clock.elapsed().as_secs_f64();
    match planned {
        Ok(plan) => {
            let clock = Instant::now();
            let answer = FleetPlanReport::new(&input.problem, &plan).with_map(input.notes);
            let bytes = serde_json::to_vec(&answer).map_err(|e| e.to_string())?;
            out.answer = clock.elapsed().as_secs_f64();
            std::hint::black_box(bytes);
            out.outcome = Ok(FleetCosts::of(&plan));
        }
        Err(PlanError::Invalid(e)) => out.outcome = Err(code(&e)),
        Err(PlanError::Internal(why)) => out.outcome = Err(format!("internal: {why}")),
        Err(PlanError::Cancelled(_)) => out.outcome = Err("cancelled".into()),
    }
    Ok(out)
}

fn main() {
    let a = match args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    println!(
        "{:>5} {:>16} {:>9} {:>10} {:>7} {:>9} {:>7} {:>8} {:>8} {:>9} {:>10} {:>8}",
        "N",
        "success",
        "plan_s",
        "soc_s",
        "soc/al",
        "mksp_s",
        "mk/al",
        "margin",
        "read_ms",
        "valid_ms",
        "decomp_ms",
        "ans_ms"
    );
    for &n in &a.agents {
        let runs: Vec<Run> = match (0..a.runs).map(|_| run(&a, n)).collect() {
            Ok(r) => r,
            // the files cannot give N agents (or cannot be read): said, and the next N tried
            Err(e) => {
                println!("{n:>5} {:>16}", "not_run");
                eprintln!("N = {n}: {e}");
                continue;
            }
        };
        let med = |f: fn(&Run) -> f64| median(runs.iter().map(f).collect());
        let ms = |v: f64| {
            if v.is_nan() {
                "-".to_string()
            } else {
                format!("{:.1}", v * 1e3)
            }
        };
        let (success, costs) = match &runs[runs.len() - 1].outcome {
            Ok(c) => ("yes".to_string(), Some(*c)),
            Err(code) => (code.clone(), None),
        };
        let num =
            |v: Option<f64>, digits: usize| v.map_or("-".to_string(), |v| format!("{v:.digits$}"));
        let plan = med(|r| r.plan);
        println!(
            "{:>5} {:>16} {:>9} {:>10} {:>7} {:>9} {:>7} {:>8} {:>8} {:>9} {:>10} {:>8}",
            n,
            success,
            if plan.is_nan() {
                "-".into()
            } else {
                format!("{plan:.3}")
            },
            num(costs.map(|c| c.sum_of_costs), 2),
            num(costs.map(|c| c.sum_ratio()), 3),
            num(costs.map(|c| c.makespan), 2),
            num(costs.map(|c| c.makespan_ratio()), 3),
            num(costs.and_then(|c| c.min_margin), 3),
            ms(med(|r| r.read)),
            ms(med(|r| r.validate)),
            ms(med(|r| r.decompose)),
            ms(med(|r| r.answer)),
        );
    }
}
