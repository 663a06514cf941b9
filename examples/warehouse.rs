//! Generates the warehouse example: a 50 m × 24 m hall with two blocks of five rack rows, 2.8 m
//! aisles between the rows, a 4 m cross aisle between the blocks with a column between each pair
//! of rack ends, and two columns in the wide aisle along the top wall; plus plan requests for a
//! differential-drive robot (radius 0.35 m, look-ahead 0.2 m, speed limit 1.5 m/s) on five routes,
//! with the tube certificate and, for comparison, the cell certificate.
//!
//! ```text
//! cargo run --example warehouse > examples/map-warehouse.json
//! cargo run --example warehouse -- plan-tube 0 > examples/plan-warehouse-tube.json
//! cargo run --example warehouse -- plan-cell 0 > examples/plan-warehouse-cell.json
//! cargo run --release --example warehouse -- compare   # both certificates on every route
//! ```
//!
//! ```text
//!  24 ┌──────────────────────────────────────────────────┐
//!     │            ▪ (column)             ▪              │  top aisle (3.8 m)
//!  20 │   ══════════════════    ▪   ═════════════════    │  rack rows (1.2 m deep)
//!     │   ══════════════════    ▪   ═════════════════    │  aisles (2.8 m)
//!     │   ══════════════════    ▪   ═════════════════    │
//!     │   ══════════════════    ▪   ═════════════════    │
//!   3 │   ══════════════════    ▪   ═════════════════    │
//!   0 └──────────────────────────────────────────────────┘  bottom aisle (3 m)
//!     0  4                 22  26                   46  50
//! ```
//!
//! The robot is steered through its look-ahead point, so the clearance is body radius + ℓ =
//! 0.55 m; the tube radius 0.15 m covers its localization error; `max_speed` 1.5 m/s is its speed
//! limit through the look-ahead point (method §7) and `disturbance_bound` 0.05 m/s per axis the
//! wheel slip it must tolerate. The cell certificate has no speed bound of its own kind: it gets
//! the equivalent per-axis input bound `max_input = 1.5/√2 ≈ 1.06`.

use std::process::ExitCode;
use std::time::Instant;

use serde_json::{json, Value};
use splinetrack_core::planning::{plan, PlanSettings};
use splinetrack_core::synthesis::CellStatus;
use splinetrack_core::Limits;
use splinetrack_documents::{validate_plan_request, PlanRequestDoc};

/// Hall size (m).
const WIDTH: f64 = 50.0;
const HEIGHT: f64 = 24.0;
/// Rack blocks along x, and the rows' y ranges (1.2 m deep, 2.8 m aisles between).
const BLOCKS: [(f64, f64); 2] = [(4.0, 22.0), (26.0, 46.0)];
const ROWS: [(f64, f64); 5] = [
    (3.0, 4.2),
    (7.0, 8.2),
    (11.0, 12.2),
    (15.0, 16.2),
    (19.0, 20.2),
];
/// Half the side of a square column (m).
const COLUMN: f64 = 0.3;

/// Start and goal of each route, in aisles.
pub const ROUTES: [([f64; 2], [f64; 2]); 5] = [
    ([2.0, 1.5], [48.0, 22.0]),
    ([8.0, 5.6], [40.0, 13.6]),
    ([44.0, 9.6], [6.0, 17.6]),
    ([2.0, 13.6], [48.0, 5.6]),
    ([3.0, 22.0], [47.0, 22.5]),
];

fn square(cx: f64, cy: f64, h: f64) -> Value {
    json!([
        [cx - h, cy - h],
        [cx + h, cy - h],
        [cx + h, cy + h],
        [cx - h, cy + h]
    ])
}

fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Value {
    json!([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
}

/// The hall: the outer wall, the racks and the columns as holes.
pub fn map() -> Value {
    let mut holes = Vec::new();
    for (x0, x1) in BLOCKS {
        for (y0, y1) in ROWS {
            holes.push(rect(x0, y0, x1, y1));
        }
    }
    let cross = 0.5 * (BLOCKS[0].1 + BLOCKS[1].0);
    for (y0, y1) in ROWS {
        holes.push(square(cross, 0.5 * (y0 + y1), COLUMN));
    }
    for x in [13.0, 36.0] {
        holes.push(square(x, 22.2, COLUMN));
    }
    json!({"boundary": rect(0.0, 0.0, WIDTH, HEIGHT), "holes": holes})
}

/// The plan request of route `k` with the tube certificate (`tube`) or the cell certificate.
pub fn plan_request(k: usize, tube: bool) -> Value {
    let (start, goal) = ROUTES[k];
    let parameters = if tube {
        json!({"clearance": 0.55, "certificate": "tube", "tube_radius": 0.15,
               "max_speed": 1.5, "disturbance_bound": 0.05})
    } else {
        json!({"clearance": 0.55, "max_input": 1.5 / 2f64.sqrt(), "disturbance_bound": 0.05})
    };
    json!({"map": map(), "start": start, "goal": goal, "speed": 1.0, "parameters": parameters})
}

/// Plans every route with both certificates and prints, per route and certificate: the cells
/// certified, the reference's mean speed (arc length over duration), the adjustments made and the
/// planning time (one run, release build).
fn compare() -> Result<(), String> {
    println!("| route | certificate | certified cells | mean speed (m/s) | adjustments | planning time |");
    println!("|---|---|---|---|---|---|");
    for k in 0..ROUTES.len() {
        for tube in [true, false] {
            let doc: PlanRequestDoc =
                serde_json::from_value(plan_request(k, tube)).map_err(|e| e.to_string())?;
            let problem = validate_plan_request(&doc, &Limits::default())
                .map_err(|e| e.to_string())?
                .problem;
            let started = Instant::now();
            let p = plan(&problem, &PlanSettings::default()).map_err(|e| e.to_string())?;
            let elapsed = started.elapsed();
            let segments = p.scenario.segments();
            let length: f64 = segments
                .iter()
                .map(|s| {
                    let n = 200;
                    (0..n)
                        .map(|i| {
                            let t = s.duration();
                            let a = s.eval(t * i as f64 / n as f64);
                            let b = s.eval(t * (i + 1) as f64 / n as f64);
                            (b - a).norm()
                        })
                        .sum::<f64>()
                })
                .sum();
            let duration: f64 = segments.iter().map(|s| s.duration()).sum();
            let certified = p
                .solution
                .cells
                .iter()
                .filter(|c| c.status == CellStatus::Certified)
                .count();
            println!(
                "| {k} | {} | {certified} of {} | {:.3} | {} | {:.0} ms |",
                if tube { "tube" } else { "cell" },
                segments.len(),
                length / duration,
                p.adjustments.len(),
                elapsed.as_secs_f64() * 1e3
            );
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let route = |i: usize| {
        args.get(i)
            .and_then(|a| a.parse::<usize>().ok())
            .filter(|&k| k < ROUTES.len())
    };
    let out = match args.first().map(String::as_str) {
        None => json!({"map": map()}),
        Some("compare") => {
            return match compare() {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("{e}");
                    ExitCode::FAILURE
                }
            }
        }
        Some(kind @ ("plan-tube" | "plan-cell")) => match route(1) {
            Some(k) => plan_request(k, kind == "plan-tube"),
            None => {
                eprintln!(
                    "usage: warehouse [plan-tube|plan-cell ROUTE] (ROUTE 0..{})",
                    ROUTES.len() - 1
                );
                return ExitCode::from(2);
            }
        },
        Some(other) => {
            eprintln!("unknown argument {other}; usage: warehouse [compare | plan-tube ROUTE | plan-cell ROUTE]");
            return ExitCode::from(2);
        }
    };
    println!("{out}");
    ExitCode::SUCCESS
}
