//! Small builders for the core's own tests: scenarios from literal numbers, through the same
//! checked constructors every caller uses.

use nalgebra::{DMatrix, DVector, Vector2};

use crate::dynamics::Dynamics;
use crate::limits::Limits;
use crate::scenario::{Cell, Parameters, Scenario};
use crate::spline::Bezier;

/// A cell as a test writes it.
pub enum CellSpec<'a> {
    Vertices(&'a [[f64; 2]]),
    Halfspaces(&'a [&'a [f64]], &'a [f64]),
}

pub fn polygon(v: &[[f64; 2]]) -> CellSpec<'_> {
    CellSpec::Vertices(v)
}

pub fn halfspaces<'a>(normals: &'a [&'a [f64]], offsets: &'a [f64]) -> CellSpec<'a> {
    CellSpec::Halfspaces(normals, offsets)
}

/// The scenario of `cells` and `segments` (control points, duration), single-integrator dynamics
/// of the cells' dimension. Panics on an invalid scenario: a test's fixture is wrong then.
pub fn scenario(cells: &[CellSpec], segments: &[(&[&[f64]], f64)], params: Parameters) -> Scenario {
    let limits = Limits::default();
    let cells: Vec<Cell> = cells
        .iter()
        .map(|c| match c {
            CellSpec::Vertices(v) => Cell::from_polygon(
                v.iter().map(|p| Vector2::new(p[0], p[1])).collect(),
                params.clearance,
                &limits,
            ),
            CellSpec::Halfspaces(n, g) => Cell::from_halfspaces(
                DMatrix::from_fn(n.len(), n[0].len(), |i, j| n[i][j]),
                DVector::from_column_slice(g),
                params.clearance,
                &limits,
            ),
        })
        .collect::<Result<_, _>>()
        .expect("valid test cells");
    let d = cells[0].dim();
    let segments: Vec<Bezier> = segments
        .iter()
        .map(|(pts, t)| Bezier::new(DMatrix::from_fn(d, pts.len(), |k, i| pts[i][k]), *t))
        .collect::<Result<_, _>>()
        .expect("valid test segments");
    Scenario::new(
        Dynamics::single_integrator(d),
        cells,
        segments,
        params,
        &limits,
    )
    .expect("a valid test scenario")
}

/// The runtime leg of a one-cell scenario (the 4 m × 2 m rectangle of the worked examples) with
/// the reference `points` over 4 s and the gain of error matrix `g` (rate `gamma`).
pub fn leg(g: DMatrix<f64>, points: &[&[f64]], gamma: f64) -> crate::runtime::Leg {
    let s = scenario(
        &[polygon(&[[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]])],
        &[(points, 4.0)],
        Parameters::default(),
    );
    let gain = crate::synthesis::Gain::from_g(g, s.dynamics(), points.len() - 1);
    let controller = crate::synthesis::Controller { gain, gamma };
    crate::runtime::bundle_of_controllers(&s, &[controller])
        .expect("one controller for one cell")
        .legs()[0]
        .clone()
}

/// The straight segment from `a` to `b` in `t` seconds (a degree-1 Bézier).
pub fn line(a: [f64; 2], b: [f64; 2], t: f64) -> Bezier {
    Bezier::new(
        DMatrix::from_column_slice(2, 2, &[a[0], a[1], b[0], b[1]]),
        t,
    )
    .expect("a valid test segment")
}

/// A map of one polygon given as rings of `(x, y)`: the boundary, then holes.
pub fn map_space(rings: Vec<Vec<(f64, f64)>>) -> crate::planning::PlanSpace {
    let rings = rings
        .into_iter()
        .map(|r| r.into_iter().map(|(x, y)| Vector2::new(x, y)).collect())
        .collect();
    crate::planning::PlanSpace::Map(
        crate::geometry::FreeSpace::new(vec![rings]).expect("a valid map"),
    )
}

/// Two aisles 3 m wide crossing at (10, 5).
pub fn plus_aisles() -> crate::planning::PlanSpace {
    map_space(vec![vec![
        (0.0, 3.5),
        (8.5, 3.5),
        (8.5, 0.0),
        (11.5, 0.0),
        (11.5, 3.5),
        (20.0, 3.5),
        (20.0, 6.5),
        (11.5, 6.5),
        (11.5, 10.0),
        (8.5, 10.0),
        (8.5, 6.5),
        (0.0, 6.5),
    ]])
}

/// The tube parameters of the fleet tests: a robot of radius 0.35 m, a tube of 0.15 m, 2 m/s.
pub fn tube_params() -> Parameters {
    Parameters {
        clearance: 0.35,
        max_speed: Some(2.0),
        disturbance_bound: 0.05,
        certificate: crate::scenario::Certificate::Tube { radius: 0.15 },
        ..Parameters::default()
    }
}

/// A robot of a fleet at 1 m/s with [`tube_params`] and priority 0.
pub fn fleet_robot(id: &str, start: (f64, f64), goal: (f64, f64)) -> crate::fleet::FleetRobot {
    crate::fleet::FleetRobot {
        id: id.into(),
        start: Vector2::new(start.0, start.1),
        goal: Vector2::new(goal.0, goal.1),
        speed: 1.0,
        params: tube_params(),
        priority: 0,
    }
}
