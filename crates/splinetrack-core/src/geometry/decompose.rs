//! Decomposition of a validated free space into overlapping convex cells.
//!
//! 1. **Triangulate** the free space: a constrained Delaunay triangulation of all rings (spade),
//!    whose faces are classified inside/outside by parity across constraint edges.
//! 2. **Partition** (Hertel–Mehlhorn): merge triangles across diagonals, longest first, while both
//!    end points of the diagonal stay convex and the piece has at most `max_piece_vertices`
//!    vertices. The pieces are convex, interior-disjoint, and their union is the free space.
//! 3. **Grow** each piece into a larger convex region of the free space, in the manner of IRIS: walls
//!    are visited nearest first from the piece's centroid; a wall that still crosses the region's
//!    interior is cut off by a line separating it from the piece (through the wall's nearest point,
//!    perpendicular to the shortest connection; along the wall or a piece edge where they touch).
//!    The region always contains its piece, so the cells' union is still the free space, and its
//!    interior meets no wall, so it lies in the free space. A sample of the pieces is grown first,
//!    and a map whose estimated work is far over the budget is refused before the rest.
//! 4. **Bridge** pieces that share a diagonal but whose grown cells overlap too thinly (width, area
//!    over perimeter, below `bridge_ratio` times the distance from the diagonal's midpoint to the
//!    nearest wall): an extra cell grown from a small octagon around that midpoint overlaps both.
//! 5. **Prune** cells contained in other cells, and compute the overlap graph.
//!
//! Every cell is convex, counter-clockwise, without repeated or collinear vertices (it passes
//! [`super::validate_polygon`]) and has at most `max_cell_vertices` vertices.

use std::collections::HashMap;

use geo::kernels::{Kernel, Orientation, RobustKernel};
use rstar::{RTree, RTreeObject, AABB};
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

use super::convex::{bbox, clean, closest_between_segments, ConvexPolygon, Halfplane, P2};
use super::map::FreeSpace;
use super::walls::{Wall, WallIndex};
use crate::cancel::{Cancel, Cancelled};
use crate::error::{ErrorCode, Invalid};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecomposeSettings {
    /// Largest piece of the convex partition (vertices, collinear ones included).
    pub max_piece_vertices: usize,
    /// Largest cell (walls); grown cells with more are cut back towards their piece.
    pub max_cell_vertices: usize,
    /// Neighbouring cells whose overlap is narrower than this fraction of the local free width get a
    /// bridging cell.
    pub bridge_ratio: f64,
    /// Work budget: wall tests while growing cells (each cell tests the walls nearest its seed
    /// until they are out of its reach). A map most of whose walls are seen from one place (a
    /// spiky star) needs a number quadratic in its vertices, and is refused beyond this.
    pub max_wall_tests: u64,
    /// Memory budget: pairs of overlapping cells (cells that all meet at one place overlap
    /// pairwise). Also bounds the answer, which lists them.
    pub max_overlaps: usize,
}

impl Default for DecomposeSettings {
    fn default() -> Self {
        DecomposeSettings {
            max_piece_vertices: 12,
            max_cell_vertices: 24,
            bridge_ratio: 0.25,
            max_wall_tests: 20_000_000,
            max_overlaps: 100_000,
        }
    }
}

/// Two cells whose intersection has positive area (`a < b`), and that area.
#[derive(Debug, Clone, PartialEq)]
pub struct Overlap {
    pub a: usize,
    pub b: usize,
    pub area: f64,
}

/// Convex cells in world coordinates, their overlaps (sorted by `(a, b)`), and the free area.
#[derive(Debug, Clone, PartialEq)]
pub struct Decomposition {
    pub cells: Vec<ConvexPolygon>,
    pub overlaps: Vec<Overlap>,
    pub free_area: f64,
}

/// Why a decomposition has no result.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DecomposeError {
    /// The triangulation or partition could not be computed (not expected for a validated map).
    #[error("the decomposition failed: {0}")]
    Failed(String),
    /// Growing the cells needs more wall tests than the budget
    /// ([`DecomposeSettings::max_wall_tests`]).
    #[error(
        "cutting this map into convex cells needs more than {limit} wall tests (many walls are \
         seen from one place, as in a star-shaped room); simplify the map or split it"
    )]
    TooMuchWork { limit: u64 },
    /// Growing a sample of the pieces showed that growing them all would need far more wall tests
    /// than the budget: refused before the rest of the work.
    #[error(
        "cutting this map into convex cells needs about {estimate} wall tests (measured on \
         {sampled} of its {pieces} pieces), more than the limit of {limit} (many walls are seen \
         from one place, as in a field of small obstacles or a star-shaped room); simplify the \
         map or split it"
    )]
    TooMuchWorkEstimated {
        estimate: u64,
        sampled: usize,
        pieces: usize,
        limit: u64,
    },
    /// The cells overlap in more pairs than the budget ([`DecomposeSettings::max_overlaps`]).
    #[error(
        "the cells overlap in more than {limit} pairs (many cells meet at one place); simplify \
         the map, or give fewer, less overlapping cells"
    )]
    TooManyOverlaps { limit: usize },
    #[error(transparent)]
    Cancelled(#[from] Cancelled),
}

impl DecomposeError {
    /// A budget exceeded (work, estimated or spent, or overlaps) is the request's size: a 413
    /// `too_large` at `pointer`, the map's, with this error's message; `None` for the others.
    pub fn too_large_at(&self, pointer: &str) -> Option<Invalid> {
        match self {
            DecomposeError::TooMuchWork { .. }
            | DecomposeError::TooMuchWorkEstimated { .. }
            | DecomposeError::TooManyOverlaps { .. } => {
                Some(Invalid::one(ErrorCode::TooLarge, pointer, self.to_string()))
            }
            DecomposeError::Failed(_) | DecomposeError::Cancelled(_) => None,
        }
    }
}

/// Cuts the free space into overlapping convex cells (triangulation, convex partition, cells grown
/// from the pieces, bridges across thin joints). Polls `cancel` per piece, per joint and per cell.
pub fn decompose(
    space: &FreeSpace,
    settings: &DecomposeSettings,
    cancel: &Cancel,
) -> Result<Decomposition, DecomposeError> {
    decompose_around(space, settings, &[], cancel)
}

/// [`decompose`], with one more cell grown around each of `points` (world coordinates, in the
/// free space): from an octagon around the point, half as wide as its distance to the nearest
/// wall, against the walls nearest it. The cells grown from the partition's pieces can leave a
/// point of a wide aisle near the edge of every one of them; a cell grown from the point itself
/// holds it as far from its walls as they allow. A point outside the free space, or within a
/// few tolerances of a wall, gets no cell.
pub fn decompose_around(
    space: &FreeSpace,
    settings: &DecomposeSettings,
    points: &[P2],
    cancel: &Cancel,
) -> Result<Decomposition, DecomposeError> {
    let mesh = triangulate(space)?;
    cancel.check()?;
    let partition = partition(&mesh, settings.max_piece_vertices.max(3));
    let walls = space.walls();
    let tol = space.tolerance();
    let (lo, hi) = bbox(&mesh.points);
    let pad = P2::repeat(0.01 * space.extent());
    let grower = Grower {
        walls: &walls,
        frame: ConvexPolygon::rectangle(lo - pad, hi + pad),
        tol,
        cap: settings
            .max_cell_vertices
            .max(settings.max_piece_vertices)
            .max(3),
        extent: space.extent(),
        budget: std::cell::Cell::new(settings.max_wall_tests),
        limit: settings.max_wall_tests,
    };
    let pieces: Vec<Vec<P2>> = partition
        .pieces
        .iter()
        .map(|p| p.iter().map(|&v| mesh.points[v]).collect())
        .collect();
    let cells = grow_all(&grower, &pieces, cancel)?;
    // bridges across thin joints
    let mut bridges = Vec::new();
    for &((a, b), (u, v)) in &partition.joints {
        cancel.check()?;
        let (Some(ca), Some(cb)) = (&cells[a], &cells[b]) else {
            continue;
        };
        let m = (mesh.points[u] + mesh.points[v]) * 0.5;
        let rho = walls.distance(&m);
        let width = ca.intersection(cb).map_or(0.0, |o| o.width());
        if width < settings.bridge_ratio * rho && rho > 10.0 * tol {
            bridges.push(grower.grow(&octagon(m, 0.5 * rho))?);
        }
    }
    // cells around the points asked for, grown as the bridges are
    let inside = (!points.is_empty()).then(|| space.to_geo());
    for (p, inside) in points
        .iter()
        .zip(std::iter::repeat(inside.as_ref()).flatten())
    {
        cancel.check()?;
        let m = p - space.origin();
        let rho = walls.distance(&m);
        if rho <= 10.0 * tol || !geo::Contains::contains(inside, &geo::Point::new(m.x, m.y)) {
            continue;
        }
        bridges.push(grower.grow(&octagon(m, 0.5 * rho))?);
    }
    // in world coordinates; a grown cell that does not survive the move falls back to its piece,
    // so that the pieces' cover of the free space is kept
    let origin = space.origin();
    let snap = |c: &ConvexPolygon| {
        snap_to_corners(
            c,
            &walls,
            crate::tolerance::CORNER_SNAP_REL * space.extent(),
        )
    };
    let rounding = Rounding {
        walls: &walls,
        origin,
        tol,
    };
    let mut world: Vec<ConvexPolygon> = Vec::with_capacity(cells.len() + bridges.len());
    for (piece, cell) in pieces.iter().zip(&cells) {
        cancel.check()?;
        let piece = clean(piece.clone(), space.extent()).and_then(|p| to_world(&p, &origin));
        let moved = cell
            .as_ref()
            .and_then(|c| to_world(&snap(c), &origin))
            .or_else(|| piece.clone());
        world.extend(moved.map(|c| rounding.round(c, piece.as_ref())));
    }
    for c in bridges.iter().flatten() {
        cancel.check()?;
        world.extend(to_world(&snap(c), &origin).map(|c| rounding.round(c, None)));
    }
    cancel.check()?;
    let cells = prune_contained(world, tol, cancel)?;
    let overlaps = overlaps(&cells, settings.max_overlaps, cancel)?;
    Ok(Decomposition {
        cells,
        overlaps,
        free_area: space.area(),
    })
}

/// The points of `ends` that no cell of `cells` holds with their margin.
pub fn uncovered(cells: &[ConvexPolygon], ends: &[(P2, f64)]) -> Vec<P2> {
    let scale = cells.iter().map(|c| c.diameter()).fold(1.0, f64::max);
    let tol = crate::tolerance::CONTAINS_REL * scale;
    ends.iter()
        .filter(|(p, margin)| {
            !cells
                .iter()
                .any(|c| c.shrink(*margin).is_some_and(|s| s.contains(p, tol)))
        })
        .map(|&(p, _)| p)
        .collect()
}

/// The regular octagon of circumradius `r` around `m` (counter-clockwise): a seed to grow from.
fn octagon(m: P2, r: f64) -> Vec<P2> {
    (0..8)
        .map(|k| {
            let t = std::f64::consts::TAU * (k as f64 + 0.5) / 8.0;
            m + P2::new(t.cos(), t.sin()) * r
        })
        .collect()
}

/// Pieces grown first to estimate the work of growing them all.
const SAMPLED_PIECES: usize = 32;
/// The estimate refuses a map only when it exceeds the budget by this factor: a sample can be
/// off, and the budget still stops the growth where the estimate was too low.
const ESTIMATE_MARGIN: u64 = 2;

/// Every piece grown into a cell (or `None` where growth fails), in order. A sample of evenly
/// spaced pieces is grown first: when the wall tests they took, scaled to all pieces, exceed
/// the budget by [`ESTIMATE_MARGIN`], the map is refused before the rest is grown (a field of
/// thousands of small obstacles takes seconds to exhaust the budget, and a moment to estimate).
fn grow_all(
    grower: &Grower<'_>,
    pieces: &[Vec<P2>],
    cancel: &Cancel,
) -> Result<Vec<Option<ConvexPolygon>>, DecomposeError> {
    let n = pieces.len();
    let mut cells: Vec<Option<Option<ConvexPolygon>>> = vec![None; n];
    if n > 2 * SAMPLED_PIECES {
        for k in 0..SAMPLED_PIECES {
            cancel.check()?;
            let i = (2 * k + 1) * n / (2 * SAMPLED_PIECES);
            cells[i] = Some(grower.grow(&pieces[i])?);
        }
        let used = grower.limit - grower.budget.get();
        let estimate = used.saturating_mul(n as u64) / SAMPLED_PIECES as u64;
        if estimate > grower.limit.saturating_mul(ESTIMATE_MARGIN) {
            return Err(DecomposeError::TooMuchWorkEstimated {
                estimate,
                sampled: SAMPLED_PIECES,
                pieces: n,
                limit: grower.limit,
            });
        }
    }
    let mut out = Vec::with_capacity(n);
    for (p, cell) in pieces.iter().zip(cells) {
        cancel.check()?;
        out.push(match cell {
            Some(grown) => grown,
            None => grower.grow(p)?,
        });
    }
    Ok(out)
}

/// Moves every vertex within `eps` of a map vertex onto it: a grown cell's corners at the map's
/// corners come from intersecting lines, off by rounding (e.g. `-4e-16` for `0`).
fn snap_to_corners(c: &ConvexPolygon, walls: &WallIndex, eps: f64) -> ConvexPolygon {
    let pts: Vec<P2> = c
        .vertices()
        .iter()
        .map(|v| {
            walls
                .nearest(v)
                .next()
                .and_then(|(w, _)| [w.a, w.b].into_iter().find(|p| (p - v).norm() <= eps))
                .unwrap_or(*v)
        })
        .collect();
    clean(pts, c.diameter()).unwrap_or_else(|| c.clone())
}

/// Translates to world coordinates and cleans again at the world scale, so that the cell passes
/// `validate_polygon` there.
fn to_world(c: &ConvexPolygon, origin: &P2) -> Option<ConvexPolygon> {
    let pts: Vec<P2> = c.vertices().iter().map(|v| v + origin).collect();
    let magnitude = pts.iter().map(|p| p.abs().max()).fold(0.0, f64::max);
    let poly = clean(pts, c.diameter().max(0.1 * magnitude))?;
    super::validate_polygon(poly.vertices()).ok()?;
    Some(poly)
}

/// Rounds cells' vertices (world) to [`MAP_PRECISION`](crate::tolerance::MAP_PRECISION), keeping
/// each cell what the decomposition promises: a rounded vertex is kept only when the cell still
/// passes `validate_polygon`, no wall enters it deeper than the map's tolerance, and it still
/// contains its piece (to that tolerance), so that the cells' union stays the free space.
/// Rounding happens before anything is planned or certified in the cells.
struct Rounding<'a> {
    /// In local coordinates.
    walls: &'a WallIndex,
    origin: P2,
    tol: f64,
}

impl Rounding<'_> {
    /// `cell` with as many vertices rounded as pass the checks: all at once when they do, else
    /// one by one (a vertex on a slanted wall, or whose rounding would uncover a corner of the
    /// piece, keeps its exact value).
    fn round(&self, cell: ConvexPolygon, piece: Option<&ConvexPolygon>) -> ConvexPolygon {
        let exact = cell.vertices().to_vec();
        let all: Vec<P2> = exact.iter().map(super::map::round_point).collect();
        if all == exact {
            return cell;
        }
        if let Some(c) = self.accept(&all, &exact, piece) {
            return c;
        }
        let mut best = cell;
        let mut pts = exact;
        for i in 0..pts.len() {
            let r = super::map::round_point(&pts[i]);
            if r == pts[i] {
                continue;
            }
            let mut next = pts.clone();
            next[i] = r;
            if let Some(c) = self.accept(&next, &pts, piece) {
                pts = next;
                best = c;
            }
        }
        best
    }

    /// `pts` as a cell, when it passes the checks against the walls that `pts` and `before`
    /// (the vertices it was moved from) could differ by.
    fn accept(
        &self,
        pts: &[P2],
        before: &[P2],
        piece: Option<&ConvexPolygon>,
    ) -> Option<ConvexPolygon> {
        let magnitude = pts.iter().map(|p| p.abs().max()).fold(0.0, f64::max);
        let scale = super::convex::diameter(pts).max(0.1 * magnitude);
        let poly = clean(pts.to_vec(), scale)?;
        super::validate_polygon(poly.vertices()).ok()?;
        if piece.is_some_and(|p| !poly.contains_polygon(p, self.tol)) {
            return None;
        }
        // the cells differ only near the vertices moved: the walls in the box of both
        let moved: Vec<P2> = pts
            .iter()
            .zip(before)
            .enumerate()
            .filter(|(_, (a, b))| a != b)
            .flat_map(|(i, (a, b))| {
                let n = pts.len();
                [*a, *b, before[(i + n - 1) % n], before[(i + 1) % n]]
            })
            .collect();
        let (lo, hi) = bbox(&moved);
        let pad = P2::repeat(self.tol);
        let entered = self
            .walls
            .in_box(lo - self.origin - pad, hi - self.origin + pad)
            .any(|w| {
                let (a, b) = (w.a + self.origin, w.b + self.origin);
                poly.clip_segment(&a, &b, self.tol)
                    .is_some_and(|(t0, t1)| (t1 - t0) * (b - a).norm() > self.tol)
            });
        (!entered).then_some(poly)
    }
}

/// Triangles of the free space (counter-clockwise vertex indices into `points`).
struct Mesh {
    points: Vec<P2>,
    triangles: Vec<[usize; 3]>,
}

fn triangulate(space: &FreeSpace) -> Result<Mesh, DecomposeError> {
    let mut points = Vec::with_capacity(space.vertex_count());
    let mut edges = Vec::with_capacity(space.vertex_count());
    for ring in space.polygons().iter().flatten() {
        let base = points.len();
        let n = ring.len();
        points.extend_from_slice(ring);
        edges.extend((0..n).map(|k| [base + k, base + (k + 1) % n]));
    }
    let vertices: Vec<Point2<f64>> = points.iter().map(|p| Point2::new(p.x, p.y)).collect();
    let mut conflicts = 0usize;
    let cdt =
        ConstrainedDelaunayTriangulation::<Point2<f64>>::try_bulk_load_cdt(vertices, edges, |_| {
            conflicts += 1
        })
        .map_err(|e| DecomposeError::Failed(format!("triangulation: {e}")))?;
    if conflicts > 0 || cdt.num_vertices() != points.len() {
        return Err(DecomposeError::Failed(format!(
            "triangulation: {conflicts} crossing edges, {} of {} vertices",
            cdt.num_vertices(),
            points.len()
        )));
    }
    let points: Vec<P2> = cdt
        .vertices()
        .map(|v| {
            let p = v.position();
            P2::new(p.x, p.y)
        })
        .collect();
    // inside/outside by parity of constraint edges crossed from the outer face
    let mut state: Vec<Option<bool>> = vec![None; cdt.num_all_faces()];
    let mut stack = Vec::new();
    for face in cdt.inner_faces() {
        for e in face.adjacent_edges() {
            if e.rev().face().is_outer() && state[face.fix().index()].is_none() {
                state[face.fix().index()] = Some(e.is_constraint_edge());
                stack.push(face.fix());
            }
        }
    }
    while let Some(f) = stack.pop() {
        let face = cdt.face(f);
        let s = state[f.index()].unwrap_or(false);
        for e in face.adjacent_edges() {
            if let Some(nb) = e.rev().face().as_inner() {
                let k = nb.fix().index();
                if state[k].is_none() {
                    state[k] = Some(s ^ e.is_constraint_edge());
                    stack.push(nb.fix());
                }
            }
        }
    }
    let triangles = cdt
        .inner_faces()
        .filter(|f| state[f.fix().index()] == Some(true))
        .map(|f| f.vertices().map(|v| v.fix().index()))
        .collect();
    Ok(Mesh { points, triangles })
}

/// Convex pieces (counter-clockwise vertex indices) and, per pair of pieces that share a diagonal,
/// that diagonal (the longest one if several collinear ones).
struct Partition {
    pieces: Vec<Vec<usize>>,
    joints: Vec<((usize, usize), (usize, usize))>,
}

fn partition(mesh: &Mesh, cap: usize) -> Partition {
    let pt = |v: usize| geo::Coord {
        x: mesh.points[v].x,
        y: mesh.points[v].y,
    };
    let mut pieces: Vec<Option<Vec<usize>>> =
        mesh.triangles.iter().map(|t| Some(t.to_vec())).collect();
    let mut owner: HashMap<(usize, usize), usize> = HashMap::new();
    for (k, t) in mesh.triangles.iter().enumerate() {
        for i in 0..3 {
            owner.insert((t[i], t[(i + 1) % 3]), k);
        }
    }
    let length = |(u, v): (usize, usize)| (mesh.points[u] - mesh.points[v]).norm();
    let mut diagonals: Vec<(usize, usize)> = owner
        .keys()
        .filter(|&&(u, v)| u < v && owner.contains_key(&(v, u)))
        .copied()
        .collect();
    diagonals.sort_by(|x, y| length(*y).total_cmp(&length(*x)).then(x.cmp(y)));
    for &(u, v) in &diagonals {
        let (Some(&a), Some(&b)) = (owner.get(&(u, v)), owner.get(&(v, u))) else {
            continue;
        };
        if a == b {
            continue;
        }
        let (Some(pa), Some(pb)) = (&pieces[a], &pieces[b]) else {
            continue;
        };
        if pa.len() + pb.len() - 2 > cap {
            continue;
        }
        // pa = [.., u, v, ..] rotated to [v, a1, .., u]; pb = [.., v, u, ..] rotated to [u, b1, .., v]
        let Some(i) = (0..pa.len()).find(|&i| pa[i] == u && pa[(i + 1) % pa.len()] == v) else {
            continue;
        };
        let Some(j) = (0..pb.len()).find(|&j| pb[j] == v && pb[(j + 1) % pb.len()] == u) else {
            continue;
        };
        let ra: Vec<usize> = (0..pa.len()).map(|k| pa[(i + 1 + k) % pa.len()]).collect();
        let rb: Vec<usize> = (0..pb.len()).map(|k| pb[(j + 1 + k) % pb.len()]).collect();
        let (a_before_u, a_after_v) = (ra[ra.len() - 2], ra[1]);
        let (b_after_u, b_before_v) = (rb[1], rb[rb.len() - 2]);
        let convex = |p: usize, q: usize, r: usize| {
            RobustKernel::orient2d(pt(p), pt(q), pt(r)) != Orientation::Clockwise
        };
        if !convex(a_before_u, u, b_after_u) || !convex(b_before_v, v, a_after_v) {
            continue;
        }
        let mut merged = ra;
        merged.extend_from_slice(&rb[1..rb.len() - 1]);
        for k in 0..merged.len() {
            owner.insert((merged[k], merged[(k + 1) % merged.len()]), a);
        }
        owner.remove(&(u, v));
        owner.remove(&(v, u));
        pieces[a] = Some(merged);
        pieces[b] = None;
    }
    // renumber the surviving pieces and collect the joints between them
    let mut index = vec![usize::MAX; pieces.len()];
    let mut out = Vec::new();
    for (k, p) in pieces.into_iter().enumerate() {
        if let Some(p) = p {
            index[k] = out.len();
            out.push(p);
        }
    }
    let mut joints: HashMap<(usize, usize), (usize, usize)> = HashMap::new();
    for (&(u, v), &a) in &owner {
        if u > v {
            continue;
        }
        let Some(&b) = owner.get(&(v, u)) else {
            continue;
        };
        let (a, b) = (index[a], index[b]);
        if a == b || a == usize::MAX || b == usize::MAX {
            continue;
        }
        let key = (a.min(b), a.max(b));
        let entry = joints.entry(key).or_insert((u, v));
        if length((u, v)) > length(*entry) {
            *entry = (u, v);
        }
    }
    let mut joints: Vec<_> = joints.into_iter().collect();
    joints.sort();
    Partition {
        pieces: out,
        joints,
    }
}

/// Grows convex seeds inside the free space (local coordinates).
struct Grower<'a> {
    walls: &'a WallIndex,
    /// A rectangle around the whole map: the region every growth starts from.
    frame: ConvexPolygon,
    tol: f64,
    cap: usize,
    extent: f64,
    /// Wall tests left, of `limit` ([`DecomposeSettings::max_wall_tests`]).
    budget: std::cell::Cell<u64>,
    limit: u64,
}

impl Grower<'_> {
    /// A convex region of the free space containing `seed` (a convex counter-clockwise point list
    /// inside the free space), with at most `cap` vertices; the cleaned seed when growth fails.
    fn grow(&self, seed: &[P2]) -> Result<Option<ConvexPolygon>, DecomposeError> {
        let Some(base) = clean(seed.to_vec(), self.extent) else {
            return Ok(None);
        };
        let grown = self
            .grow_region(base.vertices())?
            .unwrap_or_else(|| base.clone());
        Ok(Some(self.cut_back(base, grown)))
    }

    /// `grown` when it has at most `cap` vertices, else `grown` cut back towards `base`.
    fn cut_back(&self, base: ConvexPolygon, grown: ConvexPolygon) -> ConvexPolygon {
        if grown.len() <= self.cap {
            return grown;
        }
        // too many walls: cut back to the seed dilated by a shrinking margin
        let mut delta = 0.25 * base.diameter();
        for _ in 0..12 {
            let mut cut = Some(grown.clone());
            for h in base.halfplanes() {
                cut = cut.and_then(|c| c.clip(&h.shifted(-delta)));
            }
            if let Some(c) = cut.filter(|c| c.len() <= self.cap) {
                return c;
            }
            delta *= 0.25;
        }
        // a piece has at most `max_piece_vertices <= cap` vertices
        base
    }

    /// The seed grown against the walls nearest it; `None` when a wall enters the seed.
    fn grow_region(&self, seed: &[P2]) -> Result<Option<ConvexPolygon>, DecomposeError> {
        let c = seed.iter().sum::<P2>() / seed.len() as f64;
        let mut region = self.frame.clone();
        let mut reach = reach(&region, &c);
        for (w, d) in self.walls.nearest(&c) {
            if d > reach + self.tol {
                break;
            }
            let left = self.budget.get();
            if left == 0 {
                return Err(DecomposeError::TooMuchWork { limit: self.limit });
            }
            self.budget.set(left - 1);
            let (lo, hi) = region.bbox();
            let outside = w.a.x.max(w.b.x) < lo.x
                || w.a.x.min(w.b.x) > hi.x
                || w.a.y.max(w.b.y) < lo.y
                || w.a.y.min(w.b.y) > hi.y;
            let crosses = !outside
                && region
                    .clip_segment(&w.a, &w.b, self.tol)
                    .is_some_and(|(t0, t1)| t1 > t0);
            if !crosses {
                continue;
            }
            let Some(h) = separate(seed, w, self.tol) else {
                return Ok(None);
            };
            let Some(clipped) = region.clip(&h) else {
                return Ok(None);
            };
            region = clipped;
            reach = self::reach(&region, &c);
        }
        Ok(Some(region))
    }
}

fn reach(region: &ConvexPolygon, c: &P2) -> f64 {
    region
        .vertices()
        .iter()
        .map(|v| (v - c).norm())
        .fold(0.0, f64::max)
}

/// A half-plane containing the convex `seed` whose complement holds the wall (to `tol`): through
/// the wall's point nearest the seed and perpendicular to the shortest connection, or, where they
/// touch, along the wall or along a seed edge at the contact. `None` if the wall enters the seed.
fn separate(seed: &[P2], w: &Wall, tol: f64) -> Option<Halfplane> {
    let n = seed.len();
    let mut best = (f64::INFINITY, P2::zeros(), P2::zeros());
    for i in 0..n {
        let (p, q) = closest_between_segments(&seed[i], &seed[(i + 1) % n], &w.a, &w.b);
        let d = (p - q).norm();
        if d < best.0 {
            best = (d, p, q);
        }
    }
    let (d, p, q) = best;
    // the line with normal `nrm` through the wall's nearest point, or further out if the seed
    // reaches beyond it (rounding), if the wall still lies beyond it
    let support = |nrm: P2| -> Option<Halfplane> {
        let reach = seed
            .iter()
            .map(|v| nrm.dot(v))
            .fold(f64::NEG_INFINITY, f64::max);
        let c = nrm.dot(&q).max(reach);
        (nrm.dot(&w.a).min(nrm.dot(&w.b)) >= c - tol).then_some(Halfplane { n: nrm, c })
    };
    if d > tol {
        if let Some(h) = support((q - p) / d) {
            return Some(h);
        }
    }
    // touching: along the wall, or along a seed edge at the contact, the one closest to the wall's
    // direction
    let dir = (w.b - w.a).normalize();
    let along = P2::new(dir.y, -dir.x);
    if let Some(h) = support(along).or_else(|| support(-along)) {
        return Some(h);
    }
    let mut edges: Vec<Halfplane> = (0..n)
        .filter_map(|i| {
            let (a, b) = (seed[i], seed[(i + 1) % n]);
            let near = (super::convex::closest_on_segment(&q, &a, &b) - q).norm() <= tol.max(d);
            if near {
                Halfplane::left_of(a, b).and_then(|h| support(h.n))
            } else {
                None
            }
        })
        .collect();
    edges.sort_by(|x, y| x.n.dot(&dir).abs().total_cmp(&y.n.dot(&dir).abs()));
    edges.into_iter().next()
}

struct CellBox {
    index: usize,
    lo: P2,
    hi: P2,
}

impl RTreeObject for CellBox {
    type Envelope = AABB<[f64; 2]>;
    fn envelope(&self) -> Self::Envelope {
        AABB::from_corners([self.lo.x, self.lo.y], [self.hi.x, self.hi.y])
    }
}

fn boxes(cells: &[ConvexPolygon]) -> RTree<CellBox> {
    RTree::bulk_load(
        cells
            .iter()
            .enumerate()
            .map(|(index, c)| {
                let (lo, hi) = c.bbox();
                CellBox { index, lo, hi }
            })
            .collect(),
    )
}

/// Drops every cell that another (kept) cell contains; keeps the order of the rest.
fn prune_contained(
    cells: Vec<ConvexPolygon>,
    tol: f64,
    cancel: &Cancel,
) -> Result<Vec<ConvexPolygon>, Cancelled> {
    let tree = boxes(&cells);
    let mut order: Vec<usize> = (0..cells.len()).collect();
    order.sort_by(|&x, &y| cells[x].area().total_cmp(&cells[y].area()).then(x.cmp(&y)));
    let mut removed = vec![false; cells.len()];
    for &i in &order {
        cancel.check()?;
        let (lo, hi) = cells[i].bbox();
        let env = AABB::from_corners([lo.x, lo.y], [hi.x, hi.y]);
        let inside = tree.locate_in_envelope_intersecting(&env).any(|b| {
            let boxed = b.lo.x <= lo.x + tol
                && b.lo.y <= lo.y + tol
                && b.hi.x >= hi.x - tol
                && b.hi.y >= hi.y - tol;
            boxed
                && b.index != i
                && !removed[b.index]
                && cells[b.index].contains_polygon(&cells[i], tol)
        });
        removed[i] = inside;
    }
    Ok(cells
        .into_iter()
        .zip(removed)
        .filter_map(|(c, r)| (!r).then_some(c))
        .collect())
}

/// Overlaps with an area above [`OVERLAP_AREA_REL`](crate::tolerance::OVERLAP_AREA_REL) of the
/// smaller cell's; more than `max` of them are refused. Polls `cancel` per cell.
pub fn overlaps(
    cells: &[ConvexPolygon],
    max: usize,
    cancel: &Cancel,
) -> Result<Vec<Overlap>, DecomposeError> {
    let tree = boxes(cells);
    let mut out = Vec::new();
    for (a, ca) in cells.iter().enumerate() {
        cancel.check()?;
        let (lo, hi) = ca.bbox();
        let env = AABB::from_corners([lo.x, lo.y], [hi.x, hi.y]);
        let mut near: Vec<usize> = tree
            .locate_in_envelope_intersecting(&env)
            .map(|b| b.index)
            .filter(|&b| b > a)
            .collect();
        near.sort_unstable();
        for b in near {
            if let Some(region) = ca.intersection(&cells[b]) {
                let area = region.area();
                if area > crate::tolerance::OVERLAP_AREA_REL * ca.area().min(cells[b].area()) {
                    if out.len() == max {
                        return Err(DecomposeError::TooManyOverlaps { limit: max });
                    }
                    out.push(Overlap { a, b, area });
                }
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ring(pts: &[(f64, f64)]) -> Vec<P2> {
        pts.iter().map(|&(x, y)| P2::new(x, y)).collect()
    }

    #[test]
    fn a_square_is_one_cell() {
        let f = FreeSpace::new(vec![vec![ring(&[
            (0.0, 0.0),
            (2.0, 0.0),
            (2.0, 2.0),
            (0.0, 2.0),
        ])]])
        .unwrap();
        let d = decompose(&f, &DecomposeSettings::default(), &Cancel::never()).unwrap();
        assert_eq!(d.cells.len(), 1);
        assert!((d.cells[0].area() - 4.0).abs() < 1e-12);
        assert!(d.overlaps.is_empty());
    }

    #[test]
    fn a_corridor_with_a_pillar_has_overlapping_convex_cells() {
        let f = FreeSpace::new(vec![vec![
            ring(&[(0.0, 0.0), (10.0, 0.0), (10.0, 4.0), (0.0, 4.0)]),
            ring(&[(4.0, 1.5), (6.0, 1.5), (6.0, 2.5), (4.0, 2.5)]),
        ]])
        .unwrap();
        let d = decompose(&f, &DecomposeSettings::default(), &Cancel::never()).unwrap();
        assert!(d.cells.len() >= 4, "{} cells", d.cells.len());
        for c in &d.cells {
            assert!(crate::geometry::validate_polygon(c.vertices()).is_ok());
        }
        assert!(!d.overlaps.is_empty());
        assert!((d.free_area - 38.0).abs() < 1e-12);
    }

    /// A room of `n × n` small square pillars, 2 m apart: from almost anywhere most pillars are
    /// in sight, so growing each piece tests most walls.
    fn pillar_field(n: usize) -> FreeSpace {
        let side = 2.0 * n as f64;
        let mut rings = vec![ring(&[(0.0, 0.0), (side, 0.0), (side, side), (0.0, side)])];
        for i in 0..n {
            for j in 0..n {
                let (x, y) = (2.0 * i as f64 + 1.0, 2.0 * j as f64 + 1.0);
                rings.push(ring(&[
                    (x, y),
                    (x + 0.1, y),
                    (x + 0.1, y + 0.1),
                    (x, y + 0.1),
                ]));
            }
        }
        FreeSpace::new(vec![rings]).unwrap()
    }

    #[test]
    fn a_map_far_over_the_work_budget_is_refused_on_an_estimate_from_a_sample() {
        let f = pillar_field(12);
        let limit = 20_000;
        let settings = DecomposeSettings {
            max_wall_tests: limit,
            ..DecomposeSettings::default()
        };
        match decompose(&f, &settings, &Cancel::never()) {
            Err(DecomposeError::TooMuchWorkEstimated {
                estimate,
                sampled,
                pieces,
                limit: l,
            }) => {
                assert_eq!((sampled, l), (SAMPLED_PIECES, limit));
                assert!(pieces > 2 * SAMPLED_PIECES, "{pieces} pieces");
                assert!(estimate > ESTIMATE_MARGIN * limit, "{estimate}");
            }
            other => panic!("{other:?}"),
        }
        // within its budget the same map is cut, and its cells cover the free space (the sampled
        // pieces' cells are kept, not lost)
        let d = decompose(&f, &DecomposeSettings::default(), &Cancel::never()).unwrap();
        let covered: f64 = d.cells.iter().map(ConvexPolygon::area).sum();
        assert!(covered >= d.free_area, "{covered} < {}", d.free_area);
        assert!((d.free_area - (24.0 * 24.0 - 144.0 * 0.01)).abs() < 1e-9);
    }

    #[test]
    fn a_map_just_over_its_budget_is_not_refused_on_the_estimate_but_by_the_budget() {
        // the estimate refuses only far over the budget (a sample can be off); just over it,
        // the growth runs and the budget stops it
        let f = pillar_field(12);
        let cut = |limit| {
            decompose(
                &f,
                &DecomposeSettings {
                    max_wall_tests: limit,
                    ..DecomposeSettings::default()
                },
                &Cancel::never(),
            )
        };
        let Err(DecomposeError::TooMuchWorkEstimated { estimate, .. }) = cut(20_000) else {
            panic!("refused on the estimate");
        };
        let got = cut(estimate * 2 / 3);
        assert!(
            matches!(got, Err(DecomposeError::TooMuchWork { .. })),
            "{got:?}"
        );
    }
}
