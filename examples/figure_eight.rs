//! Generates the figure-eight example: ten overlapping convex cells forming a closed 8-shaped track
//! whose two diagonals cross in the middle, and one cubic Bézier segment per cell, C¹ across every
//! switching point (and across the closing point, back where it started).
//!
//! ```text
//! cargo run --example figure_eight > examples/figure-eight.json
//! cargo run --example figure_eight -- rollout > examples/figure-eight-rollout.json
//! cargo run --example figure_eight -- rollout-noise > examples/figure-eight-rollout-noise.json
//! cargo run --release --example figure_eight -- check      # validates, solves, prints every γ
//! cargo run --release -- plot examples/figure-eight-rollout.json > examples/figure-eight.svg
//! ```
//!
//! # Geometry
//!
//! The track's centre line is a closed polygon through ten waypoints `W_0 … W_9` (below), and cell
//! `e` is the rectangle of width `2 HALF_WIDTH` around the leg `W_e → W_{e+1}`, lengthened past both
//! ends so that consecutive cells overlap around the shared waypoint:
//!
//! ```text
//!      W7 ───────── W6          W2 ───────── W3          cells 1, 6 and 0, 5 are the halves of
//!      │   ╲     left  ╲       ╱  right    ╱   │          the two diagonals; all four overlap
//!      │     ╲   lobe   ╲  ╱     lobe   ╱      │          at the crossing W1 = W6 (the origin);
//!      │       ╲         ╳           ╱         │          the left lobe is run counter-clockwise,
//!      W8 ───────── W9 ╱    ╲ W5 ───────── W4  │          the right lobe clockwise.
//! ```
//!
//! (schematic; exact coordinates in [`waypoints`]). The switching point of cells `e` and `e+1` is
//! the waypoint `W_{e+1}` itself, which lies in the middle of both rectangles. A cell is lengthened
//! past a corner by `HALF_WIDTH · tan(φ/2)` (so that the outer corner of the turn is covered) plus
//! a margin, and past the straight crossing by `CROSSING_OVERLAP`.
//!
//! # Reference
//!
//! At every waypoint the reference has velocity `v_k t_k`: `t_k` the unit bisector of the two legs
//! and `v_k` a speed that is lower in sharper turns. Segment `e` is the cubic Hermite curve from
//! `W_e` to `W_{e+1}` with these end velocities, i.e. control points
//! `W_e, W_e + (T_e/3) v_e t_e, W_{e+1} − (T_e/3) v_{e+1} t_{e+1}, W_{e+1}`, which makes the
//! reference C¹ in time across every switch. Durations are leg length over `NOMINAL_SPEED`.

use std::process::ExitCode;

use splinetrack_core::synthesis::{solve_scenario, CellStatus, SynthesisSettings};
use splinetrack_core::Limits;
use splinetrack_documents::{
    validate_scenario, CellDoc, NoiseDoc, RandomAgentsDoc, RolloutDoc, RolloutRequestDoc,
    ScenarioDoc, SegmentDoc,
};

/// Half the width of the track (m).
const HALF_WIDTH: f64 = 1.0;
/// How far the two halves of a diagonal reach past the crossing into each other (m).
const CROSSING_OVERLAP: f64 = 1.2;
/// Extra length of a cell past a corner, beyond what covers the turn's outer corner (m).
const CORNER_MARGIN: f64 = 0.3;
/// Leg length over duration (m/s).
const NOMINAL_SPEED: f64 = 1.0;
/// Reference speed at a waypoint, by the leg's turning angle there (m/s).
const STRAIGHT_SPEED: f64 = 1.0;
const SHALLOW_TURN_SPEED: f64 = 0.9;
const SHARP_TURN_SPEED: f64 = 0.5;
/// Coordinates are rounded to this many decimals, so the document reads well.
const DECIMALS: i32 = 6;

type P = [f64; 2];

/// The centre line: the crossing at the origin, the right lobe run clockwise, the left lobe
/// counter-clockwise; leg `e` runs from `W_e` to `W_{e+1}` (indices mod 10).
fn waypoints() -> [P; 10] {
    let (a, b, c) = (4.0, 2.8, 8.0);
    [
        [-a, -b],   // W0: start, lower end of the rising diagonal
        [0.0, 0.0], // W1: the crossing (rising diagonal)
        [a, b],     // W2
        [c, b],     // W3
        [c, -b],    // W4
        [a, -b],    // W5
        [0.0, 0.0], // W6: the crossing (falling diagonal)
        [-a, b],    // W7
        [-c, b],    // W8
        [-c, -b],   // W9, then back to W0
    ]
}

fn sub(p: P, q: P) -> P {
    [p[0] - q[0], p[1] - q[1]]
}

fn add(p: P, q: P, s: f64) -> P {
    [p[0] + s * q[0], p[1] + s * q[1]]
}

fn norm(p: P) -> f64 {
    p[0].hypot(p[1])
}

fn unit(p: P) -> P {
    let n = norm(p);
    [p[0] / n, p[1] / n]
}

fn round(p: P) -> Vec<f64> {
    let s = 10f64.powi(DECIMALS);
    p.iter().map(|v| (v * s).round() / s + 0.0).collect()
}

/// The track: waypoints, leg directions and turning angles.
struct Track {
    w: [P; 10],
}

impl Track {
    fn n(&self) -> usize {
        self.w.len()
    }

    fn point(&self, k: usize) -> P {
        self.w[k % self.n()]
    }

    /// Unit direction of leg `e`.
    fn dir(&self, e: usize) -> P {
        unit(sub(self.point(e + 1), self.point(e)))
    }

    fn length(&self, e: usize) -> f64 {
        norm(sub(self.point(e + 1), self.point(e)))
    }

    /// The turning angle at waypoint `k` (between legs `k−1` and `k`), in radians.
    fn turn(&self, k: usize) -> f64 {
        let (a, b) = (self.dir(k + self.n() - 1), self.dir(k));
        (a[0] * b[1] - a[1] * b[0]).atan2(a[0] * b[0] + a[1] * b[1])
    }

    /// The reference velocity at waypoint `k`: the bisector of the legs, slower in sharp turns.
    fn velocity(&self, k: usize) -> P {
        let (a, b) = (self.dir(k + self.n() - 1), self.dir(k));
        let t = unit([a[0] + b[0], a[1] + b[1]]);
        let turn = self.turn(k).abs().to_degrees();
        let speed = if turn < 1.0 {
            STRAIGHT_SPEED
        } else if turn < 60.0 {
            SHALLOW_TURN_SPEED
        } else {
            SHARP_TURN_SPEED
        };
        [speed * t[0], speed * t[1]]
    }

    /// How far a cell reaches past waypoint `k`.
    fn overhang(&self, k: usize) -> f64 {
        let turn = self.turn(k).abs();
        if turn < 1f64.to_radians() {
            CROSSING_OVERLAP
        } else {
            HALF_WIDTH * (0.5 * turn).tan() + CORNER_MARGIN
        }
    }

    /// Cell `e`: the rectangle around leg `e`, counter-clockwise.
    fn cell(&self, e: usize) -> Vec<Vec<f64>> {
        let u = self.dir(e);
        let n = [-u[1], u[0]];
        let a = add(self.point(e), u, -self.overhang(e));
        let b = add(self.point(e + 1), u, self.overhang(e + 1));
        [
            add(a, n, -HALF_WIDTH),
            add(b, n, -HALF_WIDTH),
            add(b, n, HALF_WIDTH),
            add(a, n, HALF_WIDTH),
        ]
        .into_iter()
        .map(round)
        .collect()
    }

    /// Segment `e`: the cubic Hermite curve along leg `e`.
    fn segment(&self, e: usize) -> SegmentDoc {
        let duration = self.length(e) / NOMINAL_SPEED;
        let (p0, p3) = (self.point(e), self.point(e + 1));
        let p1 = add(p0, self.velocity(e), duration / 3.0);
        let p2 = add(p3, self.velocity(e + 1), -duration / 3.0);
        SegmentDoc {
            control_points: [p0, p1, p2, p3].into_iter().map(round).collect(),
            duration: (duration * 1e3).round() / 1e3,
        }
    }
}

fn scenario() -> ScenarioDoc {
    let track = Track { w: waypoints() };
    ScenarioDoc {
        dynamics: None,
        cells: (0..track.n())
            .map(|e| CellDoc {
                vertices: Some(track.cell(e)),
                halfspaces: None,
            })
            .collect(),
        segments: (0..track.n()).map(|e| track.segment(e)).collect(),
        parameters: None,
    }
}

fn rollout(noise: bool) -> RolloutRequestDoc {
    RolloutRequestDoc {
        scenario: scenario(),
        rollout: RolloutDoc {
            random_agents: Some(RandomAgentsDoc {
                count: 20,
                seed: 1,
                region: None,
            }),
            dt: Some(0.01),
            noise: noise.then_some(NoiseDoc::gaussian(0.5, 7)),
            sample_every: Some(10),
            ..RolloutDoc::default()
        },
    }
}

/// Validates and solves the scenario with the default parameters; prints every cell's γ.
fn check() -> Result<(), String> {
    let scenario = validate_scenario(&scenario(), &Limits::default(), "")
        .map_err(|e| format!("invalid scenario: {e}"))?;
    let solution = solve_scenario(&scenario, &SynthesisSettings::default());
    let mut certified = true;
    for (e, cell) in solution.cells.iter().enumerate() {
        let seg = &scenario.segments()[e];
        let region = scenario.cells()[e].region();
        let clearance = (0..=200)
            .map(|k| region.min_slack(&seg.eval(seg.duration() * k as f64 / 200.0)))
            .fold(f64::INFINITY, f64::min);
        println!(
            "cell {e}: {:?}, gamma = {}, T = {} s, reference >= {clearance:.3} m from the walls{}",
            cell.status,
            cell.gamma.map_or("-".to_string(), |g| format!("{g:.4}")),
            seg.duration(),
            cell.diagnosis
                .as_ref()
                .map_or(String::new(), |d| format!(", {}", d.message)),
        );
        certified &= cell.status == CellStatus::Certified;
    }
    if certified {
        Ok(())
    } else {
        Err("not every cell is certified".into())
    }
}

fn print<T: serde::Serialize>(doc: &T) -> Result<(), String> {
    let value = serde_json::to_value(doc).map_err(|e| e.to_string())?;
    println!("{}", layout(&value, 0));
    Ok(())
}

/// Widest JSON value written on one line.
const LINE: usize = 96;

/// Pretty JSON that keeps short values (points, segments' control points) on one line.
fn layout(value: &serde_json::Value, indent: usize) -> String {
    use serde_json::Value;
    let flat = value.to_string();
    if flat.len() + indent <= LINE {
        return flat.replace(",", ", ").replace("\":", "\": ");
    }
    let pad = " ".repeat(indent + 2);
    let (open, close, items): (&str, &str, Vec<String>) = match value {
        Value::Array(xs) => (
            "[",
            "]",
            xs.iter()
                .map(|x| format!("{pad}{}", layout(x, indent + 2)))
                .collect(),
        ),
        Value::Object(map) => (
            "{",
            "}",
            map.iter()
                .map(|(k, x)| {
                    let key = Value::String(k.clone()).to_string();
                    format!("{pad}{key}: {}", layout(x, indent + 2))
                })
                .collect(),
        ),
        _ => return flat,
    };
    format!(
        "{open}\n{}\n{}{close}",
        items.join(",\n"),
        " ".repeat(indent)
    )
}

fn main() -> ExitCode {
    let mode = std::env::args().nth(1).unwrap_or_default();
    let result = match mode.as_str() {
        "" | "scenario" => print(&scenario()),
        "rollout" => print(&rollout(false)),
        "rollout-noise" => print(&rollout(true)),
        "check" => check(),
        other => Err(format!(
            "unknown mode {other:?}: use scenario, rollout, rollout-noise or check"
        )),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::FAILURE
        }
    }
}
