//! Test maps as documents: a corridor with a pillar, a U-turn, a room with 20 pillars and a maze.

use serde_json::{json, Value};

fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<[f64; 2]> {
    vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
}

/// A square of half-size `h` around `(cx, cy)` turned by `angle`.
fn pillar(cx: f64, cy: f64, h: f64, angle: f64) -> Vec<[f64; 2]> {
    (0..4)
        .map(|k| {
            let t = angle + std::f64::consts::FRAC_PI_2 * k as f64 + std::f64::consts::FRAC_PI_4;
            let r = h * std::f64::consts::SQRT_2;
            [cx + r * t.cos(), cy + r * t.sin()]
        })
        .collect()
}

/// 10 × 4 m with a 2 × 1 m pillar in the middle (as examples/map-corridor.json), as
/// `{boundary, holes}`.
pub fn corridor() -> Value {
    json!({"boundary": rect(0.0, 0.0, 10.0, 4.0), "holes": [rect(4.0, 1.5, 6.0, 2.5)]})
}

/// The same corridor as a closed GeoJSON Polygon (hole clockwise, as RFC 7946 asks).
pub fn corridor_geojson() -> Value {
    json!({"type": "Polygon", "coordinates": [
        [[0,0],[10,0],[10,4],[0,4],[0,0]],
        [[4,1.5],[4,2.5],[6,2.5],[6,1.5],[4,1.5]]
    ]})
}

/// A U-shaped corridor 1.5 m wide: out along the bottom, up the right end, back along the top.
pub fn u_turn() -> Value {
    json!({"boundary": [[0,0],[10,0],[10,6],[0,6],[0,4.5],[8,4.5],[8,1.5],[0,1.5]], "holes": []})
}

/// A 30 × 20 m room with 20 pillars (1.2 m squares, every other one turned by 30°).
pub fn room_with_pillars() -> Value {
    let mut holes = Vec::new();
    for (i, x) in [3.0, 9.0, 15.0, 21.0, 27.0].into_iter().enumerate() {
        for (j, y) in [3.5, 7.5, 12.5, 16.5].into_iter().enumerate() {
            let angle = if (i + j) % 2 == 0 {
                0.0
            } else {
                std::f64::consts::PI / 6.0
            };
            holes.push(pillar(x, y, 0.6, angle));
        }
    }
    json!({"boundary": rect(0.0, 0.0, 30.0, 20.0), "holes": holes})
}

/// A 16 × 12 m serpentine maze: three 0.4 m walls from alternate sides (part of the boundary)
/// and a block in each of its four corridors.
pub fn maze() -> Value {
    json!({"boundary": [
        [0,0],[3.8,0],[3.8,9],[4.2,9],[4.2,0],[11.8,0],[11.8,9],[12.2,9],[12.2,0],[16,0],
        [16,12],[8.2,12],[8.2,3],[7.8,3],[7.8,12],[0,12]
    ], "holes": [
        rect(1.5, 4.0, 2.5, 5.0), rect(5.5, 6.0, 6.5, 7.0), rect(9.5, 5.0, 10.5, 6.0), rect(13.5, 4.0, 14.5, 5.0)
    ]})
}

/// Every test map with a start and a goal across it.
pub fn all() -> Vec<(&'static str, Value, [f64; 2], [f64; 2])> {
    vec![
        ("corridor", corridor(), [1.0, 1.0], [9.0, 3.0]),
        ("u_turn", u_turn(), [1.0, 0.75], [1.0, 5.25]),
        ("room", room_with_pillars(), [1.0, 1.0], [29.0, 19.0]),
        ("maze", maze(), [1.0, 1.0], [15.0, 1.0]),
    ]
}
