//! The reference along a route: switching points, cubic control points and durations.
//!
//! * **Switching points.** Point `i` (between route cells `i − 1` and `i`) lies in the joint of the
//!   two cells shrunk by the clearance, itself shrunk by a margin `μᵢ` of half its width (area over
//!   perimeter, at most the inscribed radius, so something is left). It starts at that region's
//!   centroid and is then pulled, a few sweeps over the route, towards the straight line between its
//!   neighbours (nearest point of the region to that line): a short route that keeps off the walls.
//! * **Velocities.** At a switching point the reference moves along `tᵢ`, the direction from the
//!   previous point to the next (Catmull–Rom), at speed `σᵢ`: the nominal speed, lowered where the
//!   arms would leave their cells. It starts and ends at rest.
//! * **Control points.** Segment `e` runs from point `e` to point `e + 1` in time `T_e`:
//!   `P₀ = s_e`, `P₁ = s_e + σ_e T_e/3 · t_e`, `P₂ = s_{e+1} − σ_{e+1} T_e/3 · t_{e+1}`, `P₃ = s_{e+1}`.
//!   Both segments meeting at a point have the velocity `σᵢ tᵢ` there: the reference is C¹. Each arm
//!   stays in its cell shrunk by the clearance plus a margin `ν_e` (half the smallest `μ` of its
//!   switching points), so every control point lies inside its shrunk cell.
//! * **Durations.** `T_e` = the segment's arc length over the nominal speed (a few fixed-point
//!   sweeps, since the arms depend on `T_e`).

use super::route::{Graph, Route};
use nalgebra::{DMatrix, Vector2};

use crate::dynamics::Dynamics;
use crate::error::{ptr, Errors, Invalid};
use crate::geometry::{ConvexPolygon, Halfplane, P2};
use crate::limits::Limits;
use crate::scenario::{Cell, Parameters, Scenario};
use crate::spline::Bezier;
use crate::tolerance;

/// Sweeps of the switching-point pull and of the duration fixed point.
const PULL_SWEEPS: usize = 12;
const DURATION_SWEEPS: usize = 4;
/// No segment is shorter than this (s).
const MIN_DURATION: f64 = 1e-3;
/// No stretch of the route in one cell is cut into more pieces than this.
const MAX_PIECES: usize = 64;

/// The route's reference as the planner edits it. Invariants (private fields; only the methods
/// below change them): `points`, `tangents` and `speeds` have one entry more than the per-segment
/// vectors; `speeds[0]` and the last are zero; tangents are unit vectors (or zero where the speed
/// is zero); every control point lies in its cell shrunk by the route's margin.
#[derive(Debug, Clone)]
pub struct Design {
    /// The free-space cell each segment lies in.
    route: Vec<usize>,
    /// Each segment's cell (the free-space cell, or a part of it after a split).
    cells: Vec<ConvexPolygon>,
    /// The cell as given in the request (shrunk by no clearance), while the cell is unchanged.
    given: Vec<Option<Cell>>,
    points: Vec<P2>,
    tangents: Vec<P2>,
    speeds: Vec<f64>,
    durations: Vec<f64>,
    /// How often each segment was pulled inward and split (the adjustment policy reads them).
    pulled: Vec<u32>,
    splits: Vec<u32>,
    /// How often each segment was slowed, and the longest duration it was last seen uncertified
    /// at (0 when unknown): the timing search's bracket (module `certify`).
    slowed: Vec<u32>,
    failed_at: Vec<f64>,
    /// Width (area over perimeter) of the free-space cell shrunk by the clearance, per segment.
    widths: Vec<f64>,
}

impl Design {
    pub fn segments(&self) -> usize {
        self.durations.len()
    }

    /// `P₀..P₃` of segment `e`.
    pub fn control_points(&self, e: usize) -> [P2; 4] {
        let t = self.durations[e];
        let (a, b) = (self.points[e], self.points[e + 1]);
        [
            a,
            a + self.tangents[e] * (self.speeds[e] * t / 3.0),
            b - self.tangents[e + 1] * (self.speeds[e + 1] * t / 3.0),
            b,
        ]
    }

    /// The scenario of the reference, through the core's checked constructors under `limits`
    /// (`-0.0` written as `0.0`). A given cell keeps the form it was given in; a cell the planner
    /// made is a counter-clockwise polygon.
    pub fn to_scenario(
        &self,
        dynamics: &Dynamics,
        params: &Parameters,
        limits: &Limits,
    ) -> Result<Scenario, Invalid> {
        let mut errs = Errors::default();
        let mut cells = Vec::with_capacity(self.segments());
        let mut segments = Vec::with_capacity(self.segments());
        for e in 0..self.segments() {
            let cell = match &self.given[e] {
                Some(given) => given.with_clearance(params.clearance, limits),
                None => Cell::from_polygon(
                    self.cells[e]
                        .vertices()
                        .iter()
                        .map(|v| Vector2::new(v.x + 0.0, v.y + 0.0))
                        .collect(),
                    params.clearance,
                    limits,
                ),
            };
            let points = self.control_points(e);
            let segment = Bezier::new(
                DMatrix::from_fn(2, 4, |k, i| points[i][k] + 0.0),
                self.durations[e],
            );
            cells.extend(errs.take(cell, &ptr("/cells", e)));
            segments.extend(errs.take(segment, &ptr("/segments", e)));
        }
        errs.finish(|| ())?;
        Scenario::new(dynamics.clone(), cells, segments, *params, limits)
    }
}

/// Where a segment was split, each half's duration, and the pad of the two parts.
pub struct Split {
    pub at: P2,
    pub half: f64,
    pub pad: f64,
}

impl Design {
    /// Segment `e`'s duration.
    pub fn duration(&self, e: usize) -> f64 {
        self.durations[e]
    }

    /// How often segment `e` was pulled inward and split.
    pub fn pulled(&self, e: usize) -> u32 {
        self.pulled[e]
    }

    pub fn splits(&self, e: usize) -> u32 {
        self.splits[e]
    }

    /// How often segment `e` was slowed.
    pub fn slowed(&self, e: usize) -> u32 {
        self.slowed[e]
    }

    /// The longest duration segment `e` is known not to certify at (0 when none is known).
    pub fn failed_at(&self, e: usize) -> f64 {
        self.failed_at[e]
    }

    /// Records that segment `e` does not certify at `duration`.
    pub(super) fn note_failure(&mut self, e: usize, duration: f64) {
        self.failed_at[e] = duration;
    }

    /// For each segment, the free-space cell it lies in.
    pub fn into_route(self) -> Vec<usize> {
        self.route
    }

    /// Slows segment `e` to `to` seconds, dividing the speeds at its interior switching points by
    /// the same factor `λ` (returned): its control points stay, the neighbours' arms shorten, and
    /// the reference stays C¹.
    pub(super) fn slow(&mut self, e: usize, to: f64) -> f64 {
        self.slowed[e] += 1;
        self.retime(e, to)
    }

    /// Sets segment `e`'s duration to `to` (longer or shorter) as [`Design::slow`] does, without
    /// counting it as a slow-down: its control points stay, the speeds at its interior switching
    /// points are divided by `λ = to / T_e` (returned).
    pub(super) fn retime(&mut self, e: usize, to: f64) -> f64 {
        let lambda = to / self.durations[e];
        self.durations[e] = to;
        let last = self.segments();
        for i in [e, e + 1] {
            if i > 0 && i < last {
                self.speeds[i] /= lambda;
            }
        }
        lambda
    }

    /// Halves the speeds at segment `e`'s interior switching points that move, pulling its inner
    /// control points towards them; false when there is none.
    pub(super) fn pull_inward(&mut self, e: usize) -> bool {
        let last = self.segments();
        let interior: Vec<usize> = [e, e + 1]
            .into_iter()
            .filter(|&i| i > 0 && i < last && self.speeds[i] > 0.0)
            .collect();
        for &i in &interior {
            self.speeds[i] *= 0.5;
        }
        if !interior.is_empty() {
            self.pulled[e] += 1;
        }
        !interior.is_empty()
    }

    /// Splits segment `e` at `p(T/2)` into two halves (de Casteljau) and cell `e` into two smaller
    /// cells: the cell cut to a box (in the frame of the velocity at the split) around each half's
    /// control points, padded by the clearance plus half the width of the free-space cell's shrunk
    /// copy. Both parts contain the split point well inside, so they overlap there; the cells shrink
    /// with every split while the pad does not, which is what the input bound and the barriers need.
    /// `None` when a part would have no room.
    pub(super) fn split(&mut self, e: usize, clearance: f64) -> Option<Split> {
        let p = self.control_points(e);
        let t = self.durations[e];
        let m = (p[0] + p[1] * 3.0 + p[2] * 3.0 + p[3]) / 8.0;
        let v = (p[3] + p[2] - p[1] - p[0]) * (0.75 / t);
        let (tangent, speed) = if v.norm() > 0.0 {
            (v.normalize(), v.norm())
        } else {
            let d = p[3] - p[0];
            (
                if d.norm() > 0.0 {
                    d.normalize()
                } else {
                    P2::new(1.0, 0.0)
                },
                0.0,
            )
        };
        let halves = [
            [
                p[0],
                (p[0] + p[1]) * 0.5,
                (p[0] + p[1] * 2.0 + p[2]) * 0.25,
                m,
            ],
            [
                m,
                (p[1] + p[2] * 2.0 + p[3]) * 0.25,
                (p[2] + p[3]) * 0.5,
                p[3],
            ],
        ];
        let pad = clearance + 0.5 * self.widths[e];
        let normal = P2::new(-tangent.y, tangent.x);
        let cell = &self.cells[e];
        let part = |half: &[P2; 4]| -> Option<crate::geometry::ConvexPolygon> {
            let mut c = Some(cell.clone());
            for dir in [tangent, -tangent, normal, -normal] {
                let reach = half
                    .iter()
                    .map(|q| dir.dot(q))
                    .fold(f64::NEG_INFINITY, f64::max);
                c = c.and_then(|c| {
                    c.clip(&Halfplane {
                        n: dir,
                        c: reach + pad,
                    })
                });
            }
            c
        };
        let (left, right) = (part(&halves[0])?, part(&halves[1])?);
        let tol = tolerance::CONTAINS_REL * cell.diameter().max(1.0);
        for (part, half) in [(&left, &halves[0]), (&right, &halves[1])] {
            let shrunk = part.shrink(clearance)?;
            if !half.iter().all(|q| shrunk.contains(q, -tol)) {
                return None;
            }
        }
        let splits = self.splits[e] + 1;
        let (from_cell, pulled, width) = (self.route[e], self.pulled[e], self.widths[e]);
        self.route.insert(e + 1, from_cell);
        self.cells[e] = left;
        self.cells.insert(e + 1, right);
        self.given[e] = None;
        self.given.insert(e + 1, None);
        self.points.insert(e + 1, m);
        self.tangents.insert(e + 1, tangent);
        self.speeds.insert(e + 1, speed);
        self.durations[e] = 0.5 * t;
        self.durations.insert(e + 1, 0.5 * t);
        self.pulled.insert(e + 1, pulled);
        // each half is a new segment for the timing search: slowed as often, no failure known
        let slowed = self.slowed[e];
        self.slowed.insert(e + 1, slowed);
        self.failed_at[e] = 0.0;
        self.failed_at.insert(e + 1, 0.0);
        self.splits[e] = splits;
        self.splits.insert(e + 1, splits);
        self.widths.insert(e + 1, width);
        Some(Split {
            at: m,
            half: 0.5 * t,
            pad,
        })
    }
}

/// The free space a route runs through: its cells, the cells as given in the request (when it gave
/// cells), and the overlap graph of the cells shrunk by the route's margin.
pub struct Space<'a> {
    pub cells: &'a [ConvexPolygon],
    pub given: Option<&'a [Cell]>,
    pub graph: &'a Graph,
}

/// The reference for `route` from `start` to `goal` at the nominal `speed`, each cell's stretch cut
/// into pieces of at most `pieces` widths of the cell when given.
pub fn design(
    route: &Route,
    space: &Space<'_>,
    start: P2,
    goal: P2,
    speed: f64,
    pieces: Option<f64>,
) -> Design {
    let Space {
        cells,
        given,
        graph,
    } = *space;
    let k = route.cells.len();
    // switching regions: joints shrunk by their margin
    let mut margins = vec![0.0; k + 1];
    let mut regions: Vec<Option<ConvexPolygon>> = vec![None; k + 1];
    for i in 1..k {
        if let Some(j) = graph.joint(route.cells[i - 1], route.cells[i]) {
            let mu = 0.5 * j.width();
            let (region, mu) = match j.shrink(mu) {
                Some(r) => (r, mu),
                None => (j.clone(), 0.0),
            };
            margins[i] = mu;
            regions[i] = Some(region);
        }
    }
    let mut points = vec![start; k + 1];
    points[k] = goal;
    for i in 1..k {
        if let Some(r) = &regions[i] {
            points[i] = r.centroid();
        }
    }
    for _ in 0..PULL_SWEEPS {
        for i in 1..k {
            if let Some(r) = &regions[i] {
                points[i] = pull(r, &points[i - 1], &points[i + 1], &points[i]);
            }
        }
    }
    // short pieces: a cell's stretch of the route is cut into pieces of at most `pieces` times the
    // cell's width, so that the arms (a third of a piece at the nominal speed) fit at every corner
    // and the reference keeps its speed through it (what a tube's speed bound needs)
    let (route_cells, points, margins) = match pieces {
        Some(factor) => subdivide(&route.cells, points, margins, |c| {
            factor * graph.shrunk(c).map_or(0.0, ConvexPolygon::width)
        }),
        None => (route.cells.clone(), points, margins),
    };
    let k = route_cells.len();
    let mut tangents = vec![P2::zeros(); k + 1];
    for i in 1..k {
        let d = points[i + 1] - points[i - 1];
        let d = if d.norm() > 0.0 {
            d
        } else {
            points[i + 1] - points[i]
        };
        tangents[i] = if d.norm() > 0.0 {
            d.normalize()
        } else {
            P2::new(1.0, 0.0)
        };
    }
    // the polygons the arms must stay in: the shrunk cell, shrunk again by ν_e
    let arm_cells: Vec<Option<ConvexPolygon>> = (0..k)
        .map(|e| {
            let ends = [e, e + 1].into_iter().filter(|&i| i > 0 && i < k);
            let nu = 0.5 * ends.map(|i| margins[i]).fold(f64::INFINITY, f64::min);
            let shrunk = graph.shrunk(route_cells[e])?;
            if nu.is_finite() && nu > 0.0 {
                shrunk.shrink(nu).or_else(|| Some(shrunk.clone()))
            } else {
                Some(shrunk.clone())
            }
        })
        .collect();
    let mut design = Design {
        route: route_cells.clone(),
        cells: route_cells.iter().map(|&c| cells[c].clone()).collect(),
        given: route_cells
            .iter()
            .map(|&c| given.and_then(|d| d.get(c).cloned()))
            .collect(),
        points,
        tangents,
        speeds: vec![0.0; k + 1],
        durations: vec![0.0; k],
        pulled: vec![0; k],
        splits: vec![0; k],
        slowed: vec![0; k],
        failed_at: vec![0.0; k],
        widths: route_cells
            .iter()
            .map(|&c| graph.shrunk(c).map_or(0.0, ConvexPolygon::width))
            .collect(),
    };
    for e in 0..k {
        let chord = (design.points[e + 1] - design.points[e]).norm();
        design.durations[e] = duration(chord, speed);
    }
    for sweep in 0..=DURATION_SWEEPS {
        for i in 1..k {
            let back = arm_cells[i - 1]
                .as_ref()
                .map_or(0.0, |c| c.ray_exit(&design.points[i], &-design.tangents[i]));
            let ahead = arm_cells[i]
                .as_ref()
                .map_or(0.0, |c| c.ray_exit(&design.points[i], &design.tangents[i]));
            design.speeds[i] = speed
                .min(3.0 * back / design.durations[i - 1])
                .min(3.0 * ahead / design.durations[i])
                .max(0.0);
        }
        if sweep == DURATION_SWEEPS {
            break;
        }
        for e in 0..k {
            design.durations[e] = duration(arc_length(&design.control_points(e)), speed);
        }
    }
    design
}

/// Cuts each route segment (from switching point `e` to `e + 1`, in cell `cells[e]`) into equal
/// pieces no longer than `longest(cell)`, on the straight line between its switching points (it
/// lies in the convex shrunk cell). The new points are interior to one cell, so they get no joint
/// margin (`∞`, which the arms' margin ignores).
fn subdivide(
    cells: &[usize],
    points: Vec<P2>,
    margins: Vec<f64>,
    longest: impl Fn(usize) -> f64,
) -> (Vec<usize>, Vec<P2>, Vec<f64>) {
    let mut out_cells = Vec::with_capacity(cells.len());
    let mut out_points = vec![points[0]];
    let mut out_margins = vec![margins[0]];
    for (e, &c) in cells.iter().enumerate() {
        let (a, b) = (points[e], points[e + 1]);
        let limit = longest(c);
        let chord = (b - a).norm();
        let n = if limit > 0.0 {
            ((chord / limit).ceil() as usize).clamp(1, MAX_PIECES)
        } else {
            1
        };
        for j in 1..=n {
            out_cells.push(c);
            out_points.push(a + (b - a) * (j as f64 / n as f64));
            out_margins.push(if j == n {
                margins[e + 1]
            } else {
                f64::INFINITY
            });
        }
    }
    (out_cells, out_points, out_margins)
}

fn duration(length: f64, speed: f64) -> f64 {
    if length > 0.0 {
        (length / speed).max(MIN_DURATION)
    } else {
        1.0
    }
}

/// The point of `region` nearest the segment `a b`, preferring the one nearest `current`.
fn pull(region: &ConvexPolygon, a: &P2, b: &P2, current: &P2) -> P2 {
    let d = b - a;
    let len2 = d.norm_squared();
    if len2 <= 0.0 {
        return region.project(a);
    }
    let t = ((current - a).dot(&d) / len2).clamp(0.0, 1.0);
    if let Some((t0, t1)) = region.clip_segment(a, b, 0.0) {
        return a + d * t.clamp(t0, t1);
    }
    region.project(&(a + d * t))
}

/// Arc length of a cubic Bézier (8-point Gauss–Legendre on `|B'|`).
pub fn arc_length(p: &[P2; 4]) -> f64 {
    const NODES: [(f64, f64); 4] = [
        (0.183_434_642_495_649_8, 0.362_683_783_378_362),
        (0.525_532_409_916_329, 0.313_706_645_877_887_3),
        (0.796_666_477_413_626_7, 0.222_381_034_453_374_5),
        (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    ];
    let speed = |s: f64| {
        let u = 1.0 - s;
        ((p[1] - p[0]) * (3.0 * u * u)
            + (p[2] - p[1]) * (6.0 * u * s)
            + (p[3] - p[2]) * (3.0 * s * s))
            .norm()
    };
    NODES
        .iter()
        .map(|&(x, w)| w * (speed(0.5 * (1.0 - x)) + speed(0.5 * (1.0 + x))))
        .sum::<f64>()
        * 0.5
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arc_length_of_a_straight_cubic() {
        let p = [
            P2::new(0.0, 0.0),
            P2::new(1.0, 0.0),
            P2::new(2.0, 0.0),
            P2::new(3.0, 0.0),
        ];
        assert!((arc_length(&p) - 3.0).abs() < 1e-12);
    }
}
