//! The occupancy grid the size fleets keep, shared by the grid benchmark (`benches/benches/grid.rs`
//! includes this file) and the test that checks its decomposition cell by cell: a 100 m × 50 m
//! hall at 5 cm (2000 × 1000 cells) with rows of shelving racks, a few racks turned by 30°
//! (staircase outlines for the simplification) and round pillars. Only `std`, so that both crates
//! can include it.

pub const W: usize = 2000;
pub const H: usize = 1000;
/// The side of a cell (m).
pub const RES: f64 = 0.05;

/// The hall's pixels, top row first: grey 254 free, 0 occupied. The outer walls (20 cm) reach
/// the image's edges: no cell is unknown.
pub fn hall_pixels() -> Vec<u8> {
    let mut px = vec![254u8; W * H];
    let mut set = |x: f64, y: f64, occupied: &dyn Fn(f64, f64) -> bool, r: f64| {
        // cells whose centre lies in the shape, within the box of radius r about (x, y)
        let (i0, i1) = (
            ((x - r) / RES).max(0.0) as usize,
            (((x + r) / RES) as usize).min(W),
        );
        let (j0, j1) = (
            ((y - r) / RES).max(0.0) as usize,
            (((y + r) / RES) as usize).min(H),
        );
        for j in j0..j1 {
            for i in i0..i1 {
                let (cx, cy) = ((i as f64 + 0.5) * RES, (j as f64 + 0.5) * RES);
                if occupied(cx - x, cy - y) {
                    px[(H - 1 - j) * W + i] = 0;
                }
            }
        }
    };
    // walls 20 cm thick
    let wall = |_: f64, _: f64| true;
    for k in 0..W / 4 {
        let x = (k * 4) as f64 * RES;
        set(x, 0.1, &wall, 0.1);
        set(x, 49.9, &wall, 0.1);
    }
    for k in 0..H / 4 {
        let y = (k * 4) as f64 * RES;
        set(0.1, y, &wall, 0.1);
        set(99.9, y, &wall, 0.1);
    }
    // racks 1.2 m deep and 8 m long, in rows with 3 m aisles; pairs back to back touch
    let rack = |dx: f64, dy: f64| dx.abs() <= 0.6 && dy.abs() <= 4.0;
    for col in 0..16 {
        let x = 6.0 + 5.5 * col as f64;
        for row in 0..4 {
            let y = 7.0 + 11.0 * row as f64;
            set(x, y, &rack, 4.5);
            set(x + 1.2, y, &rack, 4.5);
        }
    }
    // racks turned by 30° in the last bay, and round pillars along the middle
    let (s, c) = (std::f64::consts::PI / 6.0).sin_cos();
    let turned =
        |dx: f64, dy: f64| (c * dx + s * dy).abs() <= 0.6 && (-s * dx + c * dy).abs() <= 3.0;
    for k in 0..3 {
        set(95.0, 10.0 + 12.0 * k as f64, &turned, 3.5);
    }
    let pillar = |dx: f64, dy: f64| dx * dx + dy * dy <= 0.3 * 0.3;
    for k in 0..10 {
        set(4.0 + 9.0 * k as f64, 2.5, &pillar, 0.4);
    }
    px
}

/// The hall as a binary PGM.
pub fn hall_pgm() -> Vec<u8> {
    let mut out = format!("P5\n{W} {H}\n255\n").into_bytes();
    out.extend(hall_pixels());
    out
}
