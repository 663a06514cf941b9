//! Every robot of a fleet checked before any planning ([`super::FleetProblem::new`]), each error
//! with its pointer, all of them at once:
//!
//! - its id: 1 to [`MAX_ROBOT_ID`] characters of [`ROBOT_ID_CHARACTERS`] ([`id_fault`]);
//! - its start and its goal: on the map (else `start_outside` / `goal_outside` naming the map's
//!   extent), not inside an obstacle (saying which), on an occupancy grid in the free region used
//!   (not another one, nor an unknown cell), and at least its route margin (clearance plus tube
//!   radius, [`crate::planning::route_margin`]) from every wall (saying how far the nearest is);
//!   for a free space given as convex cells, in some cell shrunk by that margin;
//! - on a map of several polygons, its start and goal in the same one (`no_route`).
//!
//! Each query is one nearest-wall search in the map's wall index (or one pass over the cells'
//! boxes), so a fleet of 100 robots is checked in milliseconds, before the seconds its planning
//! takes.

use crate::error::{ptr, ErrorCode, Errors};
use crate::geometry::walls::WallIndex;
use crate::geometry::{CellKind, FreeSpace, GridCells, Location, RingId, P2};
use crate::planning::{PlanCell, PlanSpace};
use crate::tolerance::POINT_REL;

use super::FleetRobot;

/// The longest robot id (characters).
pub const MAX_ROBOT_ID: usize = 128;

/// The characters of a robot id, besides ASCII letters and digits (a space not first or last).
pub const ROBOT_ID_CHARACTERS: &str = "._:/#@- ";

/// A robot id as a regular expression (the OpenAPI document's `pattern`): ASCII letters, digits
/// and `._:/#@-`, with spaces inside.
pub const ROBOT_ID_PATTERN: &str = "^[A-Za-z0-9._:/#@-]([A-Za-z0-9._:/#@ -]*[A-Za-z0-9._:/#@-])?$";

fn id_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || ROBOT_ID_CHARACTERS.contains(c)
}

/// What is wrong with a robot id, if anything: `too_small` (empty), `too_large` (over
/// [`MAX_ROBOT_ID`] characters) or `out_of_range` (a character outside [`ROBOT_ID_CHARACTERS`],
/// ASCII letters and digits — a control character among them —, or a space first or last).
pub fn id_fault(id: &str) -> Option<(ErrorCode, String)> {
    const RULE: &str = "an id is 1 to 128 ASCII letters, digits, spaces and `._:/#@-`, not \
                        beginning or ending with a space";
    let n = id.chars().count();
    if n == 0 || n > MAX_ROBOT_ID {
        return Some((
            if n == 0 {
                ErrorCode::TooSmall
            } else {
                ErrorCode::TooLarge
            },
            format!("an id has 1 to {MAX_ROBOT_ID} characters, this one {n}"),
        ));
    }
    if let Some((k, c)) = id.chars().enumerate().find(|(_, c)| !id_char(*c)) {
        let what = if c.is_control() {
            format!("the control character U+{:04X}", u32::from(c))
        } else {
            format!("{c:?} (U+{:04X})", u32::from(c))
        };
        return Some((
            ErrorCode::OutOfRange,
            format!(
                "the id \"{}\" has {what} at character {k}: {RULE}",
                id.escape_debug()
            ),
        ));
    }
    if id.starts_with(' ') || id.ends_with(' ') {
        return Some((
            ErrorCode::OutOfRange,
            format!(
                "the id \"{id}\" {} with a space: {RULE}",
                if id.starts_with(' ') {
                    "begins"
                } else {
                    "ends"
                }
            ),
        ));
    }
    None
}

/// A free space prepared for many questions "may a robot rest here?": a map's wall index, or the
/// cells' boxes.
pub(crate) struct Probe<'a> {
    space: &'a PlanSpace,
    walls: Option<WallIndex>,
    boxes: Vec<(P2, P2)>,
}

impl<'a> Probe<'a> {
    pub(crate) fn new(space: &'a PlanSpace) -> Probe<'a> {
        match space {
            PlanSpace::Map(f) => Probe {
                space,
                walls: Some(f.walls()),
                boxes: Vec::new(),
            },
            PlanSpace::Cells(cells) => Probe {
                space,
                walls: None,
                boxes: cells.iter().map(|c| c.polygon.bbox()).collect(),
            },
        }
    }

    /// Why a robot that keeps `margin` from every wall cannot rest at the world point `p` (the
    /// end of a sentence whose subject is the point, "lies inside an obstacle…"); `None` when it
    /// can.
    pub(crate) fn fault(&self, p: &P2, margin: f64) -> Option<String> {
        match (self.space, &self.walls) {
            (PlanSpace::Map(f), Some(walls)) => map_fault(f, walls, p, margin),
            (PlanSpace::Cells(cells), _) => cells_fault(cells, &self.boxes, p, margin),
            // a map's probe has its walls
            (PlanSpace::Map(f), None) => map_fault(f, &f.walls(), p, margin),
        }
    }

    /// The distance from `p` to the nearest wall of a map (`None` for cells, or without walls).
    pub(crate) fn wall_distance(&self, p: &P2) -> Option<f64> {
        match (self.space, &self.walls) {
            (PlanSpace::Map(f), Some(walls)) => f.nearest_wall(walls, p).map(|(_, d)| d),
            _ => None,
        }
    }
}

/// A number for a message: at most three decimals, no trailing zeros.
fn num(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    match s {
        "-0" => "0".to_string(),
        s => s.to_string(),
    }
}

/// A box as `x ∈ [a, b], y ∈ [c, d]`.
fn span((lo, hi): (P2, P2)) -> String {
    format!(
        "x ∈ [{}, {}], y ∈ [{}, {}]",
        num(lo.x),
        num(hi.x),
        num(lo.y),
        num(hi.y)
    )
}

/// A wall's ring, for a message.
fn ring_name(f: &FreeSpace, ring: RingId) -> String {
    let of = if f.polygons().len() > 1 {
        format!(" of polygon {}", ring.polygon)
    } else {
        String::new()
    };
    match (ring.is_hole(), f.ring_bounds(ring)) {
        (false, _) if f.grid().is_some() => "the outline of the free region".to_string(),
        (false, _) => format!("the boundary{of}"),
        (true, Some(b)) => format!("obstacle hole {}{of}, {}", ring.ring - 1, span(b)),
        (true, None) => format!("obstacle hole {}{of}", ring.ring - 1),
    }
}

fn map_fault(f: &FreeSpace, walls: &WallIndex, p: &P2, margin: f64) -> Option<String> {
    let tol = f.tolerance();
    let near = f.nearest_wall(walls, p);
    // the crossing test is not defined on a wall
    if let Some((ring, d)) = near.filter(|(_, d)| *d <= tol) {
        return Some(format!(
            "lies on a wall ({}, {d:.1e} m away): a robot needs {} m (its clearance plus its tube \
             radius) from every wall",
            ring_name(f, ring),
            num(margin)
        ));
    }
    match f.locate(p) {
        Location::Free { .. } => {
            let (ring, d) = near?;
            (d < margin - tol).then(|| {
                format!(
                    "is too close to a wall for the clearance: {} m from the nearest wall ({}), \
                     and a robot needs {} m (its clearance plus its tube radius) from every wall",
                    num(d),
                    ring_name(f, ring),
                    num(margin)
                )
            })
        }
        loc => Some(match f.grid() {
            Some(g) => grid_fault(f, g, p, &loc)?,
            None => match loc {
                Location::Hole { polygon, hole } => {
                    let ring = RingId {
                        polygon,
                        ring: hole + 1,
                    };
                    format!("lies inside an obstacle: {}", ring_name(f, ring))
                }
                _ => {
                    let (lo, hi) = f.bounds();
                    let inside_box = lo.x <= p.x && p.x <= hi.x && lo.y <= p.y && p.y <= hi.y;
                    if inside_box {
                        format!(
                            "lies outside the map: within its extent ({}) but outside its boundary",
                            span((lo, hi))
                        )
                    } else {
                        format!(
                            "lies off the map, outside the map's extent {}",
                            span((lo, hi))
                        )
                    }
                }
            },
        }),
    }
}

/// Where a point that is not in a grid's free space lies instead, by the grid's cells.
fn grid_fault(f: &FreeSpace, g: &GridCells, p: &P2, loc: &Location) -> Option<String> {
    let Some(((i, j), kind)) = g.at(p) else {
        return Some(format!(
            "lies off the map, outside the occupancy grid's extent {}",
            span(g.bounds())
        ));
    };
    let traced = match *loc {
        Location::Hole { polygon, hole } => f
            .ring_bounds(RingId {
                polygon,
                ring: hole + 1,
            })
            .map(|b| format!(" (the obstacle spans {})", span(b)))
            .unwrap_or_default(),
        _ => String::new(),
    };
    let used = if g.largest() {
        format!(
            "the grid's largest free region, {} m², in which every start and goal must lie",
            num(g.used_area())
        )
    } else {
        format!("the free region of the start, {} m²", num(g.used_area()))
    };
    Some(match kind {
        CellKind::Occupied => format!(
            "lies inside an obstacle: cell ({i}, {j}) of the occupancy grid is occupied{traced}"
        ),
        CellKind::Unknown => format!(
            "lies in an unknown cell ({i}, {j}) of the occupancy grid (neither free nor occupied; \
             unknown is not free){traced}"
        ),
        CellKind::OtherRegion => format!(
            "lies in another free region than the one used: cell ({i}, {j}) is free but not \
             connected to the free region planned in ({used})"
        ),
        CellKind::Corner => format!(
            "lies in free cell ({i}, {j}), which touches the free space only at a corner and so is \
             taken as not free"
        ),
        CellKind::Used => format!(
            "lies in free cell ({i}, {j}) within the simplification's tolerance of a wall, outside \
             the free space used: move it away from the wall, or give a smaller `tolerance` (0 \
             keeps the traced outline)"
        ),
    })
}

fn cells_fault(cells: &[PlanCell], boxes: &[(P2, P2)], p: &P2, margin: f64) -> Option<String> {
    let scale = cells
        .iter()
        .map(|c| c.polygon.diameter())
        .fold(1.0, f64::max);
    let tol = POINT_REL * scale;
    let mut best: Option<(usize, f64)> = None;
    for (e, (c, (lo, hi))) in cells.iter().zip(boxes).enumerate() {
        if p.x < lo.x - tol || p.x > hi.x + tol || p.y < lo.y - tol || p.y > hi.y + tol {
            continue;
        }
        let slack = c.polygon.min_slack(p);
        if slack >= margin - tol {
            return None;
        }
        if best.is_none_or(|(_, s)| slack > s) {
            best = Some((e, slack));
        }
    }
    match best.filter(|(_, s)| *s >= -tol) {
        Some((e, s)) => Some(format!(
            "is too close to a wall for the clearance: it lies in cell {e}, but only {} m from its \
             nearest wall, and in no cell shrunk by {} m (the clearance plus the tube radius)",
            num(s.max(0.0)),
            num(margin)
        )),
        None => {
            let (lo, hi) = boxes.iter().fold(
                (P2::repeat(f64::INFINITY), P2::repeat(f64::NEG_INFINITY)),
                |(lo, hi), (a, b)| (lo.inf(a), hi.sup(b)),
            );
            Some(format!(
                "lies in no cell: it is off the free space the cells cover, whose extent is {}",
                span((lo, hi))
            ))
        }
    }
}

/// Every robot's id, start and goal, as the module's documentation says; the errors pushed to
/// `errs`.
pub(super) fn robots(space: &PlanSpace, robots: &[FleetRobot], errs: &mut Errors) {
    let probe = Probe::new(space);
    for (i, r) in robots.iter().enumerate() {
        let at = ptr("/robots", i);
        if let Some((code, why)) = id_fault(&r.id) {
            errs.push(code, ptr(&at, "id"), why);
        }
        let id = r.id.escape_debug();
        let margin = r.reach();
        let mut fine = true;
        for (name, p, code) in [
            ("start", r.start, ErrorCode::StartOutside),
            ("goal", r.goal, ErrorCode::GoalOutside),
        ] {
            if let Some(why) = probe.fault(&p, margin) {
                fine = false;
                errs.push(
                    code,
                    ptr(&at, name),
                    format!("the {name} ({}, {}) of robot `{id}` {why}", p.x, p.y),
                );
            }
        }
        if let (true, PlanSpace::Map(f)) = (fine, space) {
            if let (Location::Free { polygon: a }, Location::Free { polygon: b }) =
                (f.locate(&r.start), f.locate(&r.goal))
            {
                if a != b {
                    errs.push(
                        ErrorCode::NoRoute,
                        ptr(&at, "goal"),
                        format!(
                            "the start of robot `{id}` lies in polygon {a} of the map and its goal \
                             in polygon {b}: they are not connected"
                        ),
                    );
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Dynamics;
    use crate::fleet::FleetProblem;
    use crate::geometry::{GridPose, GridReading, GridSettings, OccupancyGrid, Pick};
    use crate::testing::{fleet_robot as robot, map_space};
    use crate::Limits;

    fn problem(space: PlanSpace, robots: Vec<FleetRobot>) -> Vec<(ErrorCode, String, String)> {
        match FleetProblem::new(
            space,
            Dynamics::single_integrator(2),
            robots,
            &Limits::default(),
        ) {
            Ok(_) => Vec::new(),
            Err(inv) => inv
                .into_errors()
                .into_iter()
                .map(|e| (e.code, e.pointer, e.message))
                .collect(),
        }
    }

    /// A 20 m × 10 m room with a 4 m × 2 m obstacle in its middle.
    fn room() -> PlanSpace {
        let rings = vec![
            vec![(0.0, 0.0), (20.0, 0.0), (20.0, 10.0), (0.0, 10.0)],
            vec![(8.0, 4.0), (12.0, 4.0), (12.0, 6.0), (8.0, 6.0)],
        ];
        map_space(rings)
    }

    #[test]
    fn a_hundred_robots_whose_last_goal_is_off_the_map_are_refused_by_the_problem_itself() {
        // no plan can be asked for without a problem: the refusal comes before any planning
        // 100 positions at least 1 m apart (both robots' reaches) and 0.5 m from the walls;
        // robot k goes to the start of robot 98 − k, the last off the map
        let at = |k: usize| (1.5 + 1.7 * (k % 10) as f64, 1.0 + 1.5 * (k / 10) as f64);
        let robots: Vec<FleetRobot> = (0..100)
            .map(|k| {
                let goal = if k == 99 { (25.0, 3.0) } else { at(98 - k) };
                robot(&format!("amr-{k:02}"), at(k), goal)
            })
            .collect();
        let open = map_space(vec![vec![
            (0.0, 0.0),
            (20.0, 0.0),
            (20.0, 16.0),
            (0.0, 16.0),
        ]]);
        let errors = problem(open, robots);
        assert_eq!(errors.len(), 1, "{errors:?}");
        let (code, pointer, m) = &errors[0];
        assert_eq!(
            (*code, pointer.as_str()),
            (ErrorCode::GoalOutside, "/robots/99/goal")
        );
        assert!(
            m.contains("off the map") && m.contains("x ∈ [0, 20], y ∈ [0, 16]"),
            "{m}"
        );
    }

    #[test]
    fn every_bad_start_and_goal_is_reported_at_once_saying_what_is_wrong() {
        let errors = problem(
            room(),
            vec![
                robot("in", (10.0, 5.0), (18.0, 8.0)),
                robot("off", (2.0, 2.0), (30.0, 5.0)),
                robot("near", (0.3, 8.0), (7.8, 5.0)),
            ],
        );
        let at: Vec<(ErrorCode, &str)> = errors.iter().map(|(c, p, _)| (*c, p.as_str())).collect();
        assert_eq!(
            at,
            [
                (ErrorCode::StartOutside, "/robots/0/start"),
                (ErrorCode::GoalOutside, "/robots/1/goal"),
                (ErrorCode::StartOutside, "/robots/2/start"),
                (ErrorCode::GoalOutside, "/robots/2/goal"),
            ],
            "{errors:?}"
        );
        assert!(errors[0]
            .2
            .contains("inside an obstacle: obstacle hole 0, x ∈ [8, 12]"));
        assert!(errors[2]
            .2
            .contains("0.3 m from the nearest wall (the boundary)"));
        assert!(errors[2].2.contains("needs 0.5 m"));
        assert!(errors[3]
            .2
            .contains("0.2 m from the nearest wall (obstacle hole 0"));
    }

    #[test]
    fn cells_given_as_such_need_the_point_in_a_cell_shrunk_by_the_margin() {
        let square = |x0: f64| {
            let polygon =
                crate::geometry::ConvexPolygon::rectangle(P2::new(x0, 0.0), P2::new(x0 + 4.0, 4.0));
            let cell = crate::scenario::Cell::from_polygon(
                polygon.vertices().to_vec(),
                0.0,
                &Limits::default(),
            )
            .unwrap();
            PlanCell { polygon, cell }
        };
        let space = PlanSpace::Cells(vec![square(0.0), square(3.0)]);
        let probe = Probe::new(&space);
        // in the overlap, 1 m from the walls of both cells
        assert_eq!(probe.fault(&P2::new(3.5, 1.0), 0.5), None);
        let near = probe.fault(&P2::new(1.0, 0.2), 0.5).unwrap();
        assert!(near.contains("only 0.2 m from its nearest wall"), "{near}");
        let off = probe.fault(&P2::new(9.0, 2.0), 0.5).unwrap();
        assert!(
            off.contains("in no cell") && off.contains("x ∈ [0, 7], y ∈ [0, 4]"),
            "{off}"
        );
    }

    #[test]
    fn a_start_in_a_rack_of_a_grid_is_inside_an_obstacle() {
        // 16 m × 6 m at 0.1 m: a rack against the bottom wall, a wall closing off a room east
        let (w, h) = (160, 60);
        let mut grey = vec![254u8; w * h];
        for j in 0..h {
            for i in 0..w {
                if (40..60).contains(&i) && j < 30 || (120..122).contains(&i) {
                    grey[(h - 1 - j) * w + i] = 0;
                }
                if (80..90).contains(&i) && (40..50).contains(&j) {
                    grey[(h - 1 - j) * w + i] = 205;
                }
            }
        }
        let pose = GridPose {
            resolution: 0.1,
            origin: P2::zeros(),
            yaw: 0.0,
        };
        let grid = OccupancyGrid::new(w, h, &grey, None, &GridReading::default(), pose).unwrap();
        let settings = GridSettings {
            tolerance: 0.0,
            min_area: 0.0,
            pick: Pick::Largest,
            max_vertices: 10_000,
            max_holes: 100,
        };
        let space = grid
            .free_space(&settings, &crate::cancel::Cancel::never())
            .unwrap()
            .space;
        // the cause of "outside the map": the rack touches the grid's edge, so it is no hole of
        // the free region used but lies outside its outline
        assert_eq!(space.locate(&P2::new(5.0, 1.5)), Location::Outside);
        let space = PlanSpace::Map(space);
        let probe = Probe::new(&space);
        let fault = |x: f64, y: f64| probe.fault(&P2::new(x, y), 0.5).unwrap_or_default();
        assert!(
            fault(5.0, 1.5).contains("inside an obstacle"),
            "{}",
            fault(5.0, 1.5)
        );
        assert!(fault(14.0, 3.0).contains("another free region than the one used"));
        assert!(
            fault(8.5, 4.5).contains("unknown cell (85, 45)"),
            "{}",
            fault(8.5, 4.5)
        );
        assert!(fault(20.0, 3.0).contains("x ∈ [0, 16], y ∈ [0, 6]"));
        assert!(fault(2.0, 0.3).contains("0.3 m from the nearest wall"));
        assert_eq!(probe.fault(&P2::new(2.0, 1.0), 0.5), None);
    }

    #[test]
    fn ids_are_printable_from_a_documented_set() {
        for ok in ["a", "amr-07", "zone A/robot_1", "r:2.b#3@x"] {
            assert_eq!(id_fault(ok), None, "{ok}");
        }
        let code = |id: &str| id_fault(id).map(|(c, _)| c);
        assert_eq!(code(""), Some(ErrorCode::TooSmall));
        assert_eq!(code(&"a".repeat(129)), Some(ErrorCode::TooLarge));
        assert_eq!(code(&"a".repeat(128)), None);
        for bad in [
            "bell\u{7}",
            "new\nline",
            "tab\t",
            " lead",
            "trail ",
            "é",
            "a\"b",
        ] {
            assert_eq!(code(bad), Some(ErrorCode::OutOfRange), "{bad:?}");
        }
        let (_, m) = id_fault("ro\u{1b}bot").unwrap();
        assert!(m.contains("control character U+001B"), "{m}");
        assert!(
            !m.contains('\u{1b}'),
            "the message does not echo the control character"
        );
    }

    #[test]
    fn numbers_in_messages_are_short() {
        assert_eq!(num(161.0), "161");
        assert_eq!(num(0.30000000000000004), "0.3");
        assert_eq!(num(-0.0001), "0");
        assert_eq!(num(2.5), "2.5");
    }
}
