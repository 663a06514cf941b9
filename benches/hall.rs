//! The fleet benchmark's hall: 100 m × 60 m, four blocks of thirteen rack rows (1.2 m deep) with
//! 2.8 m aisles between them, 4 m cross aisles between the blocks and along both end walls, a 4 m
//! aisle along the bottom wall and a 6.8 m one along the top; and up to 51 robots: three following
//! each other along each of the twelve aisles between rack rows (eastwards and westwards by turns),
//! and three running north up each of the five cross aisles across all of them, from the bottom
//! aisle to the top one.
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

/// A fleet request of the first `n` (at most 51) robots of the hall, aisle robots first.
pub fn hall_fleet(n: usize) -> Value {
    let mut robots = Vec::new();
    // the aisles between rack rows, centred 1.4 m above each row but the last
    for a in 0..ROWS - 1 {
        let y = ROW0 + PERIOD * a as f64 + DEPTH + 1.4;
        for k in 0..3 {
            let (start, goal) = if a % 2 == 0 {
                (8.2 - 1.6 * k as f64, 95.0 - 1.6 * k as f64)
            } else {
                (91.8 + 1.6 * k as f64, 5.0 + 1.6 * k as f64)
            };
            robots.push(json!({"id": format!("aisle-{a}-{k}"), "start": [start, y],
                               "goal": [goal, y]}));
        }
    }
    // north up every cross aisle, from the bottom aisle to the top one
    for (c, x) in CROSS.iter().enumerate() {
        let x = x.clamp(3.0, 97.0);
        for (k, (dx, y0, y1)) in [(-1.0, 1.5, 58.5), (1.0, 1.5, 58.5), (0.0, 3.0, 56.5)]
            .into_iter()
            .enumerate()
        {
            robots.push(
                json!({"id": format!("cross-{c}-{k}"), "start": [x + dx, y0],
                               "goal": [x + dx, y1]}),
            );
        }
    }
    robots.truncate(n);
    json!({
        "map": hall_map(),
        "speed": 1.0,
        "parameters": {"clearance": 0.55, "certificate": "tube", "tube_radius": 0.15,
                       "max_speed": 2.0, "disturbance_bound": 0.05},
        "robots": robots,
    })
}
