//! The validated free space of a polygonal map: polygons, each an outer boundary with holes.
//!
//! Invariants of [`FreeSpace`]: at least one polygon; every ring has at least three vertices, no two
//! consecutive ones closer than the map tolerance (`1e-9` of the map's extent), and positive area; no
//! two non-adjacent edges (of one ring or of two rings) come closer than the tolerance, and adjacent
//! edges do not fold back onto each other; every hole lies inside its polygon's boundary and outside
//! its other holes; no polygon lies inside another's filled area. Coordinates are stored relative to
//! the centre of the map's bounding box ([`FreeSpace::origin`]); boundaries are counter-clockwise and
//! holes clockwise, so the free space lies left of every directed edge.

use geo::Area;
use rstar::{RTree, RTreeObject, AABB};

use super::convex::{bbox, closest_on_segment, segment_distance, signed_area, P2};
use super::walls::{Wall, WallIndex};
use crate::tolerance::{MAP_REL, POLYGON_REL, UNDERFLOW_REL};
use std::collections::HashSet;
use std::sync::Arc;

use super::grid::GridCells;

/// The smallest extent (m) of a map.
pub const MIN_EXTENT: f64 = 1e-6;
/// At most this many defects are reported for one map.
const MAX_DEFECTS: usize = 50;

/// A ring of a map: `ring == 0` is polygon `polygon`'s boundary, `ring == k ≥ 1` its hole `k − 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct RingId {
    pub polygon: usize,
    pub ring: usize,
}

impl RingId {
    pub fn is_hole(&self) -> bool {
        self.ring > 0
    }
}

/// What is wrong with a map; vertex and edge indices refer to the ring's point list as given to
/// [`FreeSpace::new`] (edge `k` runs from vertex `k` to vertex `k + 1`, cyclically).
#[derive(Debug, Clone, PartialEq)]
pub enum MapDefect {
    TooFewVertices {
        ring: RingId,
        count: usize,
    },
    /// Vertex `vertex` lies within the tolerance of vertex `previous` (its predecessor).
    RepeatedVertex {
        ring: RingId,
        vertex: usize,
        previous: usize,
    },
    ZeroArea {
        ring: RingId,
    },
    /// The ring folds back on itself at `vertex` (its two edges overlap).
    Spike {
        ring: RingId,
        vertex: usize,
    },
    /// Two non-adjacent edges of one ring cross or touch; `vertex` is the end point of the later edge
    /// nearest the contact.
    SelfIntersecting {
        ring: RingId,
        edges: (usize, usize),
        vertex: usize,
    },
    /// Edges of two rings cross or touch; `vertex` as for `SelfIntersecting`, on ring `b`.
    RingsIntersect {
        a: RingId,
        edge_a: usize,
        b: RingId,
        edge_b: usize,
        vertex: usize,
    },
    /// A hole lies outside its polygon's boundary.
    HoleOutside {
        ring: RingId,
    },
    /// A hole inside another hole of its polygon, or a polygon inside another polygon's filled area.
    Nested {
        ring: RingId,
        within: RingId,
    },
    /// The whole map is smaller than [`MIN_EXTENT`].
    TooSmallExtent {
        extent: f64,
    },
    /// No polygon, or a polygon without a boundary ring.
    Empty {
        polygon: Option<usize>,
    },
}

/// Where a point lies relative to a map.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Location {
    Free { polygon: usize },
    Hole { polygon: usize, hole: usize },
    Outside,
}

#[derive(Debug, Clone, PartialEq)]
pub struct FreeSpace {
    origin: P2,
    extent: f64,
    /// Per polygon, its rings in local coordinates: boundary (counter-clockwise) first, then holes
    /// (clockwise).
    polygons: Vec<Vec<Vec<P2>>>,
    area: f64,
    /// For a free space read from an occupancy grid, the grid's cells as read.
    grid: Option<Arc<GridCells>>,
}

impl FreeSpace {
    /// Validates polygons given as rings (`polygons[p][0]` the boundary, the rest holes) in world
    /// coordinates, either orientation, without a repeated closing point.
    pub fn new(polygons: Vec<Vec<Vec<P2>>>) -> Result<FreeSpace, Vec<MapDefect>> {
        if polygons.is_empty() {
            return Err(vec![MapDefect::Empty { polygon: None }]);
        }
        if let Some(p) = polygons.iter().position(Vec::is_empty) {
            return Err(vec![MapDefect::Empty { polygon: Some(p) }]);
        }
        let mut defects = Vec::new();
        let rings = || {
            polygons.iter().enumerate().flat_map(|(p, rs)| {
                rs.iter().enumerate().map(move |(r, pts)| {
                    (
                        RingId {
                            polygon: p,
                            ring: r,
                        },
                        pts,
                    )
                })
            })
        };
        for (id, pts) in rings() {
            if pts.len() < 3 {
                defects.push(MapDefect::TooFewVertices {
                    ring: id,
                    count: pts.len(),
                });
            }
        }
        if !defects.is_empty() {
            return Err(defects);
        }
        let all: Vec<P2> = rings().flat_map(|(_, pts)| pts.iter().copied()).collect();
        let (lo, hi) = bbox(&all);
        let extent = (hi - lo).norm();
        if extent.is_nan() || extent < MIN_EXTENT {
            return Err(vec![MapDefect::TooSmallExtent { extent }]);
        }
        let origin = (lo + hi) * 0.5;
        let tol = MAP_REL * extent;
        // local coordinates; values below spade's underflow guard are snapped to zero (far below tol)
        let snap = |v: f64| {
            if v.abs() < UNDERFLOW_REL * extent {
                0.0
            } else {
                v
            }
        };
        let mut local: Vec<Vec<Vec<P2>>> = polygons
            .iter()
            .map(|rs| {
                rs.iter()
                    .map(|pts| {
                        pts.iter()
                            .map(|p| P2::new(snap(p.x - origin.x), snap(p.y - origin.y)))
                            .collect()
                    })
                    .collect()
            })
            .collect();
        for (p, rs) in local.iter().enumerate() {
            for (r, pts) in rs.iter().enumerate() {
                let id = RingId {
                    polygon: p,
                    ring: r,
                };
                let n = pts.len();
                for i in 0..n {
                    let prev = (i + n - 1) % n;
                    if (pts[i] - pts[prev]).norm() <= tol {
                        defects.push(MapDefect::RepeatedVertex {
                            ring: id,
                            vertex: i,
                            previous: prev,
                        });
                    }
                }
                let (rlo, rhi) = bbox(pts);
                if signed_area(pts).abs() <= POLYGON_REL * (rhi - rlo).norm_squared() {
                    defects.push(MapDefect::ZeroArea { ring: id });
                }
            }
        }
        if !defects.is_empty() {
            defects.truncate(MAX_DEFECTS);
            return Err(defects);
        }
        edge_defects(&local, tol, &mut defects);
        if !defects.is_empty() {
            defects.truncate(MAX_DEFECTS);
            return Err(defects);
        }
        for rs in local.iter_mut() {
            for (r, pts) in rs.iter_mut().enumerate() {
                let ccw = signed_area(pts) > 0.0;
                if ccw == (r > 0) {
                    pts.reverse();
                }
            }
        }
        nesting_defects(&local, &mut defects);
        if !defects.is_empty() {
            defects.truncate(MAX_DEFECTS);
            return Err(defects);
        }
        let area = to_geo(&local).unsigned_area();
        Ok(FreeSpace {
            origin,
            extent,
            polygons: local,
            area,
            grid: None,
        })
    }

    /// The world position of the local origin (the centre of the map's bounding box).
    pub fn origin(&self) -> P2 {
        self.origin
    }

    /// The diagonal of the map's bounding box.
    pub fn extent(&self) -> f64 {
        self.extent
    }

    /// Distances below this count as zero.
    pub fn tolerance(&self) -> f64 {
        MAP_REL * self.extent
    }

    /// Rings in local coordinates, per polygon: boundary (counter-clockwise), then holes (clockwise).
    pub fn polygons(&self) -> &[Vec<Vec<P2>>] {
        &self.polygons
    }

    /// The area of the free space.
    pub fn area(&self) -> f64 {
        self.area
    }

    pub fn vertex_count(&self) -> usize {
        self.polygons.iter().flatten().map(Vec::len).sum()
    }

    /// The free space as a geo multipolygon in local coordinates.
    pub fn to_geo(&self) -> geo::MultiPolygon<f64> {
        to_geo(&self.polygons)
    }

    /// Every edge of every ring, in local coordinates.
    pub fn walls(&self) -> WallIndex {
        WallIndex::new(walls(&self.polygons))
    }

    /// The same free space, knowing the grid it was read from.
    pub(crate) fn with_grid(mut self, grid: Arc<GridCells>) -> FreeSpace {
        self.grid = Some(grid);
        self
    }

    /// The cells of the occupancy grid this free space was read from, if it was.
    pub fn grid(&self) -> Option<&GridCells> {
        self.grid.as_deref()
    }

    /// The map's extent as a world bounding box: of the whole grid for a free space read from an
    /// occupancy grid, else of every ring.
    pub fn bounds(&self) -> (P2, P2) {
        if let Some(g) = &self.grid {
            return g.bounds();
        }
        let all: Vec<P2> = self
            .polygons
            .iter()
            .flat_map(|rs| &rs[0])
            .copied()
            .collect();
        let (lo, hi) = bbox(&all);
        (lo + self.origin, hi + self.origin)
    }

    /// Which polygon and ring the ring index of a [`Wall`] of [`FreeSpace::walls`] is.
    pub fn ring_of(&self, wall_ring: usize) -> Option<RingId> {
        let mut k = wall_ring;
        for (p, rs) in self.polygons.iter().enumerate() {
            if k < rs.len() {
                return Some(RingId {
                    polygon: p,
                    ring: k,
                });
            }
            k -= rs.len();
        }
        None
    }

    /// The nearest wall to a world point in `walls` (this free space's [`FreeSpace::walls`]): its
    /// ring and its distance; `None` without walls.
    pub fn nearest_wall(&self, walls: &WallIndex, world: &P2) -> Option<(RingId, f64)> {
        let (w, d) = walls.nearest(&(world - self.origin)).next()?;
        self.ring_of(w.ring).map(|r| (r, d))
    }

    /// The world bounding box of a ring.
    pub fn ring_bounds(&self, ring: RingId) -> Option<(P2, P2)> {
        let pts = self.polygons.get(ring.polygon)?.get(ring.ring)?;
        let (lo, hi) = bbox(pts);
        Some((lo + self.origin, hi + self.origin))
    }

    /// Where a world point lies.
    pub fn locate(&self, world: &P2) -> Location {
        let p = world - self.origin;
        for (k, rs) in self.polygons.iter().enumerate() {
            if !in_ring(&p, &rs[0]) {
                continue;
            }
            for (h, hole) in rs[1..].iter().enumerate() {
                if in_ring(&p, hole) {
                    return Location::Hole {
                        polygon: k,
                        hole: h,
                    };
                }
            }
            return Location::Free { polygon: k };
        }
        Location::Outside
    }
}

/// `v` (m) rounded to [`MAP_PRECISION`](crate::tolerance::MAP_PRECISION), the nearest double to
/// that decimal (`0.45000000000000007` becomes `0.45`; `-0.0` becomes `0.0`); a value too large
/// to round exactly (|v| ≥ 10⁹ m, beyond any map's coordinates) is kept.
pub fn round_coordinate(v: f64) -> f64 {
    let scale = 1.0 / crate::tolerance::MAP_PRECISION;
    if v.abs() < 1e9 {
        (v * scale).round() / scale + 0.0
    } else {
        v
    }
}

/// A point with both coordinates rounded by [`round_coordinate`].
pub fn round_point(p: &P2) -> P2 {
    P2::new(round_coordinate(p.x), round_coordinate(p.y))
}

fn to_geo(polygons: &[Vec<Vec<P2>>]) -> geo::MultiPolygon<f64> {
    let ring =
        |pts: &Vec<P2>| geo::LineString::from(pts.iter().map(|p| (p.x, p.y)).collect::<Vec<_>>());
    geo::MultiPolygon(
        polygons
            .iter()
            .map(|rs| geo::Polygon::new(ring(&rs[0]), rs[1..].iter().map(ring).collect()))
            .collect(),
    )
}

fn walls(polygons: &[Vec<Vec<P2>>]) -> Vec<Wall> {
    let mut out = Vec::new();
    let mut ring = 0;
    for rs in polygons {
        for pts in rs {
            let n = pts.len();
            for k in 0..n {
                out.push(Wall {
                    a: pts[k],
                    b: pts[(k + 1) % n],
                    ring,
                    edge: k,
                });
            }
            ring += 1;
        }
    }
    out
}

/// Crossing-number test; the caller guarantees `p` is not within the tolerance of the ring.
fn in_ring(p: &P2, ring: &[P2]) -> bool {
    let n = ring.len();
    let mut inside = false;
    for i in 0..n {
        let (a, b) = (ring[i], ring[(i + 1) % n]);
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
            if x > p.x {
                inside = !inside;
            }
        }
    }
    inside
}

/// Crossings, touchings and fold-backs of edges. Candidate pairs come from a sort and sweep of the
/// edges' boxes along x (each pair once, no tree to build); a map whose boxes overlap along x far
/// more than along y (many long edges stacked above each other) would make the sweep quadratic,
/// so past a budget of candidates the pairs come from an R-tree of the boxes instead. The defects
/// found are reported in the order of their first edge.
fn edge_defects(polygons: &[Vec<Vec<P2>>], tol: f64, defects: &mut Vec<MapDefect>) {
    let ids: Vec<RingId> = polygons
        .iter()
        .enumerate()
        .flat_map(|(p, rs)| {
            (0..rs.len()).map(move |r| RingId {
                polygon: p,
                ring: r,
            })
        })
        .collect();
    let sizes: Vec<usize> = polygons.iter().flatten().map(Vec::len).collect();
    let walls = walls(polygons);
    let mut pair = |w: &Wall, v: &Wall, spikes: &mut HashSet<(usize, usize)>| {
        edge_pair_defect(w, v, &sizes, &ids, tol, spikes)
    };
    let found = match swept_pairs(&walls, tol, &mut pair) {
        Some(found) => found,
        None => indexed_pairs(walls, tol, &mut pair),
    };
    defects.extend(found.into_iter().map(|(_, _, d)| d));
}

/// A defect found for the pair whose first edge is `(ring, edge)`.
type Found = Vec<(usize, usize, MapDefect)>;

/// The sweep along x; `None` once it has looked at more candidates than about a hundred per edge.
fn swept_pairs(
    walls: &[Wall],
    tol: f64,
    pair: &mut impl FnMut(&Wall, &Wall, &mut HashSet<(usize, usize)>) -> Option<MapDefect>,
) -> Option<Found> {
    let boxes: Vec<(P2, P2)> = walls
        .iter()
        .map(|w| (w.a.inf(&w.b), w.a.sup(&w.b)))
        .collect();
    let mut order: Vec<usize> = (0..walls.len()).collect();
    order.sort_unstable_by(|&i, &j| boxes[i].0.x.total_cmp(&boxes[j].0.x).then(i.cmp(&j)));
    // the 400-pillar room (12 800 edges) looks at 755 000 candidates
    let mut budget = 128 * walls.len() + 1_000_000;
    let mut spikes = HashSet::new();
    let mut found = Vec::new();
    'sweep: for (k, &i) in order.iter().enumerate() {
        let (lo, hi) = boxes[i];
        for &j in &order[k + 1..] {
            let (vlo, vhi) = boxes[j];
            if vlo.x > hi.x + tol {
                break;
            }
            budget = budget.checked_sub(1)?;
            if vlo.y > hi.y + tol || lo.y > vhi.y + tol {
                continue;
            }
            // walls are in (ring, edge) order: `w` is the pair's first
            let (w, v) = (&walls[i.min(j)], &walls[i.max(j)]);
            if let Some(d) = pair(w, v, &mut spikes) {
                found.push((w.ring, w.edge, d));
                if found.len() >= MAX_DEFECTS {
                    break 'sweep;
                }
            }
        }
    }
    found.sort_by_key(|(ring, edge, _)| (*ring, *edge));
    Some(found)
}

/// The pairs from an R-tree of the edges' boxes: each edge against those after it that its box,
/// padded by `tol`, meets.
fn indexed_pairs(
    walls: Vec<Wall>,
    tol: f64,
    pair: &mut impl FnMut(&Wall, &Wall, &mut HashSet<(usize, usize)>) -> Option<MapDefect>,
) -> Found {
    let index = WallIndex::new(walls);
    let mut spikes = HashSet::new();
    let mut found = Vec::new();
    for w in index.iter() {
        let (lo, hi) = (w.a.inf(&w.b), w.a.sup(&w.b));
        let pad = P2::repeat(tol);
        for v in index.in_box(lo - pad, hi + pad) {
            if (v.ring, v.edge) <= (w.ring, w.edge) {
                continue;
            }
            if let Some(d) = pair(w, v, &mut spikes) {
                found.push((w.ring, w.edge, d));
                if found.len() >= MAX_DEFECTS {
                    found.sort_by_key(|(ring, edge, _)| (*ring, *edge));
                    return found;
                }
            }
        }
    }
    found.sort_by_key(|(ring, edge, _)| (*ring, *edge));
    found
}

/// What is wrong with two distinct edges whose boxes come within `tol`, if anything; `w` comes
/// before `v` in (ring, edge) order.
fn edge_pair_defect(
    w: &Wall,
    v: &Wall,
    sizes: &[usize],
    ids: &[RingId],
    tol: f64,
    spikes_seen: &mut HashSet<(usize, usize)>,
) -> Option<MapDefect> {
    let n = sizes[w.ring];
    if v.ring == w.ring && (v.edge == (w.edge + 1) % n || w.edge == (v.edge + 1) % n) {
        // adjacent: they share one vertex; a fold-back puts the far end of one on the other
        let (shared, first, other) = if v.edge == (w.edge + 1) % n {
            (v.edge, w, v)
        } else {
            (w.edge, v, w)
        };
        let folds = (closest_on_segment(&other.b, &first.a, &first.b) - other.b).norm() <= tol
            || (closest_on_segment(&first.a, &other.a, &other.b) - first.a).norm() <= tol;
        return (folds && spikes_seen.insert((w.ring, shared))).then(|| MapDefect::Spike {
            ring: ids[w.ring],
            vertex: shared,
        });
    }
    if segment_distance(&w.a, &w.b, &v.a, &v.b) > tol {
        return None;
    }
    let nv = sizes[v.ring];
    let vertex =
        if segment_distance(&v.a, &v.a, &w.a, &w.b) <= segment_distance(&v.b, &v.b, &w.a, &w.b) {
            v.edge
        } else {
            (v.edge + 1) % nv
        };
    Some(if v.ring == w.ring {
        MapDefect::SelfIntersecting {
            ring: ids[w.ring],
            edges: (w.edge, v.edge),
            vertex,
        }
    } else {
        MapDefect::RingsIntersect {
            a: ids[w.ring],
            edge_a: w.edge,
            b: ids[v.ring],
            edge_b: v.edge,
            vertex,
        }
    })
}

struct RingBox {
    id: RingId,
    lo: P2,
    hi: P2,
}

impl RTreeObject for RingBox {
    type Envelope = AABB<[f64; 2]>;
    fn envelope(&self) -> Self::Envelope {
        AABB::from_corners([self.lo.x, self.lo.y], [self.hi.x, self.hi.y])
    }
}

/// Holes outside their boundary, holes inside holes, polygons inside polygons. Rings do not touch
/// (checked before), so one vertex of a ring tells on which side of another ring it lies.
fn nesting_defects(polygons: &[Vec<Vec<P2>>], defects: &mut Vec<MapDefect>) {
    let ring = |id: RingId| &polygons[id.polygon][id.ring];
    let boxes: Vec<RingBox> = polygons
        .iter()
        .enumerate()
        .flat_map(|(p, rs)| {
            rs.iter().enumerate().map(move |(r, pts)| {
                let (lo, hi) = bbox(pts);
                RingBox {
                    id: RingId {
                        polygon: p,
                        ring: r,
                    },
                    lo,
                    hi,
                }
            })
        })
        .collect();
    let tree = RTree::bulk_load(boxes);
    for (p, rs) in polygons.iter().enumerate() {
        for r in 0..rs.len() {
            let id = RingId {
                polygon: p,
                ring: r,
            };
            let v = rs[r][0];
            if id.is_hole() && !in_ring(&v, &rs[0]) {
                defects.push(MapDefect::HoleOutside { ring: id });
                continue;
            }
            let at = AABB::from_point([v.x, v.y]);
            let mut around: Vec<RingId> = tree
                .locate_in_envelope_intersecting(&at)
                .map(|b| b.id)
                .filter(|q| *q != id && in_ring(&v, ring(*q)))
                .collect();
            around.sort();
            for q in around {
                let nested = if id.is_hole() {
                    // another hole of the same polygon around this hole
                    q.polygon == p && q.is_hole()
                } else if q.polygon != p && !q.is_hole() {
                    // inside another polygon's boundary: fine only inside one of its holes
                    !(1..polygons[q.polygon].len()).any(|h| in_ring(&v, &polygons[q.polygon][h]))
                } else {
                    false
                };
                if nested {
                    defects.push(MapDefect::Nested {
                        ring: id,
                        within: q,
                    });
                    break;
                }
            }
            if defects.len() >= MAX_DEFECTS {
                return;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ring(pts: &[(f64, f64)]) -> Vec<P2> {
        pts.iter().map(|&(x, y)| P2::new(x, y)).collect()
    }

    /// A comb of `n` teeth of length 100 stacked along y: `4n` edges, half of them long and
    /// horizontal, every pair of those overlapping along x.
    fn comb(n: usize) -> Vec<P2> {
        let mut pts = vec![P2::new(0.0, 0.0)];
        for k in 0..n {
            let y = 2.0 * k as f64;
            pts.extend([
                P2::new(100.0, y),
                P2::new(100.0, y + 1.0),
                P2::new(1.0, y + 1.0),
                P2::new(1.0, y + 2.0),
            ]);
        }
        pts.push(P2::new(0.0, 2.0 * n as f64));
        pts
    }

    #[test]
    fn edges_stacked_along_y_are_paired_through_the_index_not_by_an_endless_sweep() {
        let teeth = comb(2000);
        let polygons = vec![vec![teeth.clone()]];
        let edges = walls(&polygons);
        let mut none = |_: &Wall, _: &Wall, _: &mut HashSet<(usize, usize)>| None;
        assert!(
            swept_pairs(&edges, 1e-9, &mut none).is_none(),
            "the sweep gives up past its budget"
        );
        assert!(FreeSpace::new(polygons).is_ok(), "a comb is a valid map");
        // a tooth bent onto its neighbour is found by the index
        let mut bent = teeth;
        bent[2001] = P2::new(100.0, 1001.0 + 1.0);
        let defects = FreeSpace::new(vec![vec![bent]]).unwrap_err();
        assert!(
            defects.iter().any(|d| matches!(
                d,
                MapDefect::SelfIntersecting { .. } | MapDefect::Spike { .. }
            )),
            "{defects:?}"
        );
        // ordinary maps stay within the sweep's budget, a room of 400 round pillars among them
        let corridor = walls(&[corridor()]);
        assert!(swept_pairs(&corridor, 1e-9, &mut none).is_some());
        let mut room = vec![ring(&[(0.0, 0.0), (60.0, 0.0), (60.0, 60.0), (0.0, 60.0)])];
        for k in 0..400 {
            let (cx, cy) = (1.5 + 3.0 * (k / 20) as f64, 1.5 + 3.0 * (k % 20) as f64);
            room.push(
                (0..32)
                    .map(|i| {
                        let t = std::f64::consts::TAU * i as f64 / 32.0;
                        P2::new(cx + 0.5 * t.cos(), cy + 0.5 * t.sin())
                    })
                    .collect(),
            );
        }
        assert!(swept_pairs(&walls(&[room]), 1e-9, &mut none).is_some());
    }

    fn corridor() -> Vec<Vec<P2>> {
        vec![
            ring(&[(0.0, 0.0), (10.0, 0.0), (10.0, 4.0), (0.0, 4.0)]),
            ring(&[(4.0, 1.5), (6.0, 1.5), (6.0, 2.5), (4.0, 2.5)]),
        ]
    }

    #[test]
    fn corridor_with_pillar_is_valid() {
        let f = FreeSpace::new(vec![corridor()]).unwrap();
        assert!((f.area() - 38.0).abs() < 1e-12);
        assert_eq!(f.locate(&P2::new(1.0, 1.0)), Location::Free { polygon: 0 });
        assert_eq!(
            f.locate(&P2::new(5.0, 2.0)),
            Location::Hole {
                polygon: 0,
                hole: 0
            }
        );
        assert_eq!(f.locate(&P2::new(11.0, 2.0)), Location::Outside);
    }

    #[test]
    fn each_defect_is_found() {
        let bow = vec![ring(&[(0.0, 0.0), (3.0, 3.0), (3.0, 0.0), (0.0, 1.0)])];
        assert!(matches!(
            FreeSpace::new(vec![bow]).unwrap_err()[0],
            MapDefect::SelfIntersecting { .. }
        ));
        let mut outside = corridor();
        outside[1] = ring(&[(14.0, 1.5), (16.0, 1.5), (16.0, 2.5), (14.0, 2.5)]);
        assert_eq!(
            FreeSpace::new(vec![outside]).unwrap_err(),
            vec![MapDefect::HoleOutside {
                ring: RingId {
                    polygon: 0,
                    ring: 1
                }
            }]
        );
        let mut crossing = corridor();
        crossing[1] = ring(&[(8.0, 1.5), (12.0, 1.5), (12.0, 2.5), (8.0, 2.5)]);
        assert!(matches!(
            FreeSpace::new(vec![crossing]).unwrap_err()[0],
            MapDefect::RingsIntersect { .. }
        ));
        let flat = vec![ring(&[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)])];
        assert!(matches!(
            FreeSpace::new(vec![flat]).unwrap_err()[0],
            MapDefect::ZeroArea { .. } | MapDefect::Spike { .. }
        ));
        let mut nested = corridor();
        nested.push(ring(&[(4.5, 1.8), (5.5, 1.8), (5.5, 2.2), (4.5, 2.2)]));
        assert!(matches!(
            FreeSpace::new(vec![nested]).unwrap_err()[0],
            MapDefect::Nested { .. }
        ));
    }

    #[test]
    fn an_island_in_a_hole_is_valid_and_a_polygon_in_a_polygon_is_not() {
        let island = vec![ring(&[(4.5, 1.8), (5.5, 1.8), (5.5, 2.2), (4.5, 2.2)])];
        let f = FreeSpace::new(vec![corridor(), island.clone()]).unwrap();
        assert!((f.area() - 38.4).abs() < 1e-12);
        let inside = vec![ring(&[(0.5, 0.5), (1.5, 0.5), (1.5, 1.0), (0.5, 1.0)])];
        assert!(matches!(
            FreeSpace::new(vec![corridor(), inside]).unwrap_err()[0],
            MapDefect::Nested { .. }
        ));
    }
}
