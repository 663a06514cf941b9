//! The fleet benchmark's hall: 100 m × 60 m, four blocks of thirteen rack rows (1.2 m deep) with
//! 2.8 m aisles between them, 4 m cross aisles between the blocks and along both end walls, a 4 m
//! aisle along the bottom wall and a 6.8 m one along the top; and up to 58 robots: four following
//! each other along each of the twelve aisles between rack rows (eastwards and westwards by turns),
//! and two running north side by side up each of the five cross aisles across all of them, from the
//! bottom aisle to the top one.
//!
//! ```text
//!  60 ┌────────────────────────────────────────────────────────┐ top aisle
//!     │    ═════════    ═════════    ═════════    ═════════     │ 13 rack rows per block
//!     │    ═════════ ↑  ═════════ ↑  ═════════ ↑  ═════════   ↑ │ ← → aisles between them
//!   4 │    ═════════    ═════════    ═════════    ═════════     │
//!   0 └────────────────────────────────────────────────────────┘ bottom aisle
//!     0    4       24   28      48   52      72   76      96  100
//! ```

use serde_json::{json, Value};

/// The rack blocks' x ranges.
const BLOCKS: [(f64, f64); 4] = [(4.0, 24.0), (28.0, 48.0), (52.0, 72.0), (76.0, 96.0)];
/// Rack rows: the first's bottom, the period, the depth, the count.
const ROW0: f64 = 4.0;
const PERIOD: f64 = 4.0;
const DEPTH: f64 = 1.2;
const ROWS: usize = 13;
/// The centres of the cross aisles (the two along the end walls included).
const CROSS: [f64; 5] = [2.0, 26.0, 50.0, 74.0, 98.0];

/// The hall's map.
pub fn hall_map() -> Value {
    let mut holes = Vec::new();
    for (x0, x1) in BLOCKS {
        for r in 0..ROWS {
            let y0 = ROW0 + PERIOD * r as f64;
            holes.push(json!([
                [x0, y0],
                [x1, y0],
                [x1, y0 + DEPTH],
                [x0, y0 + DEPTH]
            ]));
        }
    }
    json!({"boundary": [[0, 0], [100, 0], [100, 60], [0, 60]], "holes": holes})
}

/// A fleet request of the first `n` (at most 58) robots of the hall: three following each other
/// along each aisle between rack rows, then two up each cross aisle, then a fourth in each aisle.
pub fn hall_fleet(n: usize) -> Value {
    // the aisles between rack rows, centred 1.4 m above each row but the last; the k-th robot of
    // an aisle starts 1.6·k m behind its leader and stops 1.6·k m before the leader's goal
    let aisle = |a: usize, k: usize| {
        let y = ROW0 + PERIOD * a as f64 + DEPTH + 1.4;
        let back = 1.6 * k as f64;
        let (start, goal) = if a.is_multiple_of(2) {
            (9.8 - back, 95.0 - back)
        } else {
            (90.2 + back, 5.0 + back)
        };
        json!({"id": format!("aisle-{a}-{k}"), "start": [start, y], "goal": [goal, y]})
    };
    let mut robots = Vec::new();
    for a in 0..ROWS - 1 {
        robots.extend((0..3).map(|k| aisle(a, k)));
    }
    // north up every cross aisle, side by side, from the bottom aisle to the top one
    for (c, x) in CROSS.iter().enumerate() {
        for (k, dx) in [-1.0, 1.0].into_iter().enumerate() {
            robots.push(
                json!({"id": format!("cross-{c}-{k}"), "start": [x + dx, 1.5],
                               "goal": [x + dx, 58.5]}),
            );
        }
    }
    robots.extend((0..ROWS - 1).map(|a| aisle(a, 3)));
    robots.truncate(n);
    json!({
        "map": hall_map(),
        "speed": 1.0,
        "parameters": {"clearance": 0.55, "certificate": "tube", "tube_radius": 0.15,
                       "max_speed": 2.0, "disturbance_bound": 0.05},
        "robots": robots,
    })
}
