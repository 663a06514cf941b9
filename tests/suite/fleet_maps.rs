//! Fleets on maps of other shapes than the warehouse: random obstacles, a maze, rooms joined by
//! doors (a MovingAI map of the repository's own), and a ROS-style grid at 5 cm — robots at
//! random free points (seeded), every route certified, the fleet separated by the exact test and
//! by a dense check of the answer rebuilt independently.

use base64::Engine;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};
use splinetrack_core::cancel::Cancel;
use splinetrack_core::fleet::{plan_fleet, FleetSettings};
use splinetrack_core::synthesis::{CellStatus, SolveEach};
use splinetrack_core::Limits;
use splinetrack_documents::{validate_fleet_request, FleetPlanReport, FleetPlanRequestDoc};

/// Clearance 0.25 m and a tube of 0.1 m: a reach of 0.35 m.
const REACH: f64 = 0.35;

/// A grid of `w × h` cells of `res` m, `blocked(i, j)` (row 0 at the bottom).
struct Grid {
    w: usize,
    h: usize,
    res: f64,
    blocked: Vec<bool>,
}

impl Grid {
    fn new(w: usize, h: usize, res: f64, blocked: impl Fn(usize, usize) -> bool) -> Grid {
        let mut cells = vec![false; w * h];
        for j in 0..h {
            for i in 0..w {
                // a wall all round
                cells[j * w + i] = i == 0 || j == 0 || i + 1 == w || j + 1 == h || blocked(i, j);
            }
        }
        Grid {
            w,
            h,
            res,
            blocked: cells,
        }
    }

    fn is_blocked(&self, i: usize, j: usize) -> bool {
        self.blocked[j * self.w + i]
    }

    fn map(&self) -> Value {
        let mut out = format!("P5\n{} {}\n255\n", self.w, self.h).into_bytes();
        for row in 0..self.h {
            let j = self.h - 1 - row;
            out.extend((0..self.w).map(|i| if self.is_blocked(i, j) { 0u8 } else { 254 }));
        }
        let image = base64::engine::general_purpose::STANDARD.encode(out);
        json!({"occupancy_grid": {"image": image, "resolution": self.res, "origin": [0, 0, 0],
                                  "tolerance": 0}})
    }

    /// Whether every cell within `r` of `(x, y)` is free.
    fn clear(&self, x: f64, y: f64, r: f64) -> bool {
        let k = (r / self.res).ceil() as isize + 1;
        let (ci, cj) = ((x / self.res) as isize, (y / self.res) as isize);
        for dj in -k..=k {
            for di in -k..=k {
                let (i, j) = (ci + di, cj + dj);
                if i < 0 || j < 0 || i as usize >= self.w || j as usize >= self.h {
                    return false;
                }
                // the distance from the point to the cell's square
                let (x0, y0) = (i as f64 * self.res, j as f64 * self.res);
                let dx = (x0 - x).max(x - x0 - self.res).max(0.0);
                let dy = (y0 - y).max(y - y0 - self.res).max(0.0);
                if dx.hypot(dy) < r && self.is_blocked(i as usize, j as usize) {
                    return false;
                }
            }
        }
        true
    }
}

/// `n` robots at random free points at least `REACH` + 0.15 m from every wall, starts apart and
/// goals apart by both reaches and 0.2 m.
fn robots(g: &Grid, n: usize, seed: u64) -> Value {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (wx, wy) = (g.w as f64 * g.res, g.h as f64 * g.res);
    let mut pick = |taken: &Vec<[f64; 2]>| loop {
        let p = [rng.random_range(0.0..wx), rng.random_range(0.0..wy)];
        let apart = taken
            .iter()
            .all(|q| (p[0] - q[0]).hypot(p[1] - q[1]) >= 2.0 * REACH + 0.2);
        if apart && g.clear(p[0], p[1], REACH + 0.15) {
            return p;
        }
    };
    let (mut starts, mut goals) = (Vec::new(), Vec::new());
    for _ in 0..n {
        let s = pick(&starts);
        starts.push(s);
        let t = pick(&goals);
        goals.push(t);
    }
    (0..n)
        .map(|k| json!({"id": format!("r{k}"), "start": starts[k], "goal": goals[k]}))
        .collect()
}

fn request(map: Value, robots: Value) -> Value {
    json!({"map": map, "speed": 1.0,
           "parameters": {"clearance": 0.25, "certificate": "tube", "tube_radius": 0.1,
                          "max_speed": 1.5, "disturbance_bound": 0.02},
           "robots": robots})
}

/// Plans the fleet and checks it: every cell certified, the margin's bound non-negative, and the
/// answer's references, rebuilt from its segments and schedules, never closer than both reaches
/// (sampled every 10 ms).
fn planned(name: &str, body: Value) -> Value {
    let doc: FleetPlanRequestDoc = serde_json::from_value(body).expect("a fleet request");
    let input = validate_fleet_request(&doc, &Limits::default())
        .unwrap_or_else(|e| panic!("{name}: refused before planning: {e}"));
    let plan = plan_fleet(
        &input.problem,
        &FleetSettings::default(),
        &SolveEach,
        &Cancel::never(),
    )
    .unwrap_or_else(|e| panic!("{name}: {e}"));
    for (k, m) in plan.members.iter().enumerate() {
        assert!(
            m.plan
                .solution
                .cells
                .iter()
                .all(|c| c.status == CellStatus::Certified),
            "{name}: robot {k} is not certified"
        );
        assert!(m.arrival >= m.alone - 1e-6, "{name}: robot {k}");
    }
    if let Some(s) = plan.separation {
        assert!(
            s.lower_bound >= 0.0 && s.min_margin >= s.lower_bound,
            "{name}: {s:?}"
        );
    }
    let answer = serde_json::to_value(FleetPlanReport::new(&input.problem, &plan)).unwrap();
    let dense = crate::fleet::dense_margin(&answer, REACH, 1e-2);
    assert!(dense >= -1e-9, "{name}: {dense}");
    answer
}

#[test]
fn fleets_on_random_obstacles_a_maze_rooms_and_a_fine_ros_grid_are_planned_and_separated() {
    // 24 m × 16 m at 0.2 m with 60 random square obstacles of 0.6 to 1.4 m
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let boxes: Vec<(usize, usize, usize)> = (0..60)
        .map(|_| {
            (
                rng.random_range(5..115),
                rng.random_range(5..75),
                rng.random_range(3..8),
            )
        })
        .collect();
    let random = Grid::new(120, 80, 0.2, |i, j| {
        boxes
            .iter()
            .any(|&(x, y, s)| (x..x + s).contains(&i) && (y..y + s).contains(&j))
    });
    planned(
        "random obstacles",
        request(random.map(), robots(&random, 8, 1)),
    );

    // a maze of 2 m corridors (walls 0.4 m) on a 10 × 7 lattice of 2.4 m, 24.4 m × 17.2 m at 0.2 m
    let cols = 10;
    let rows = 7;
    let mut open_east = vec![vec![false; rows]; cols];
    let mut open_north = vec![vec![false; rows]; cols];
    // a depth-first maze from a seeded generator, so the corridors form a tree
    let mut seen = vec![vec![false; rows]; cols];
    let mut stack = vec![(0usize, 0usize)];
    seen[0][0] = true;
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    while let Some(&(x, y)) = stack.last() {
        let mut next: Vec<(usize, usize)> = Vec::new();
        if x + 1 < cols && !seen[x + 1][y] {
            next.push((x + 1, y));
        }
        if x > 0 && !seen[x - 1][y] {
            next.push((x - 1, y));
        }
        if y + 1 < rows && !seen[x][y + 1] {
            next.push((x, y + 1));
        }
        if y > 0 && !seen[x][y - 1] {
            next.push((x, y - 1));
        }
        if next.is_empty() {
            stack.pop();
            continue;
        }
        let (nx, ny) = next[rng.random_range(0..next.len())];
        match (nx as isize - x as isize, ny as isize - y as isize) {
            (1, _) => open_east[x][y] = true,
            (-1, _) => open_east[nx][y] = true,
            (_, 1) => open_north[x][y] = true,
            _ => open_north[x][ny] = true,
        }
        seen[nx][ny] = true;
        stack.push((nx, ny));
    }
    let maze = Grid::new(cols * 12 + 2, rows * 12 + 2, 0.2, |i, j| {
        let (ci, cj) = ((i - 1) / 12, (j - 1) / 12);
        let (li, lj) = ((i - 1) % 12, (j - 1) % 12);
        if ci >= cols || cj >= rows {
            return true;
        }
        // the wall on the east (last 2 cells) unless open, the north likewise, and the corner post
        let east = li >= 10 && !(open_east[ci][cj] && lj < 10);
        let north = lj >= 10 && !(open_north[ci][cj] && li < 10);
        east || north
    });
    planned("maze", request(maze.map(), robots(&maze, 5, 2)));

    // rooms joined by doors: the repository's own MovingAI map, at 1 m per cell
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/mapf/rooms-24.map"
    ))
    .expect("tests/data/mapf/rooms-24.map");
    let lines: Vec<&str> = text.lines().skip(4).collect();
    let (w, h) = (lines[0].len(), lines.len());
    let cells = Grid::new(w, h, 1.0, |i, j| {
        !matches!(lines[h - 1 - j].as_bytes()[i], b'.' | b'G' | b'S')
    });
    let rooms = json!({"mapf": {"text": text, "cell_size": 1.0}});
    planned("rooms", request(rooms, robots(&cells, 6, 4)));

    // a ROS-style warehouse at 5 cm: 30 m × 16 m, racks 1 m deep and 8 m long, aisles 2 m
    let racks = Grid::new(600, 320, 0.05, |i, j| {
        let (x, y) = (i as f64 * 0.05, j as f64 * 0.05);
        let in_rack_row = (3.0..11.0).contains(&x) || (13.0..21.0).contains(&x);
        let band = ((y - 2.0) / 3.0).rem_euclid(1.0) * 3.0;
        in_rack_row && y > 2.0 && y < 14.0 && band < 1.0
    });
    planned("ROS warehouse", request(racks.map(), robots(&racks, 8, 3)));
}
