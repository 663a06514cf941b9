//! The fleet's roadmap (method §9): places where a robot can stand, and straight moves between
//! them that stay inside one convex cell of the free space.
//!
//! * **Nodes.** Every joint of two cells shrunk by the roadmap's margin (its centroid), then a
//!   lattice in every shrunk cell, aligned with its longest edge, at the roadmap's spacing (at
//!   least the distance two robots at rest must keep, so that neighbouring nodes can hold two
//!   robots): lanes along a wide cell, one row along the middle of a narrow one. A point closer
//!   than half the spacing to a node already placed is dropped.
//! * **Edges.** Two nodes inside one shrunk cell, at most `REACH_SPACINGS` (1.5) spacings apart, are
//!   linked through that cell; the straight segment between them lies in it (it is convex), so a
//!   reference along it keeps the margin from every wall. A node with no neighbour so near is
//!   linked to the nearest node of each of its cells.
//! * **Robots' own points.** A start or goal is attached per robot ([`Roadmap::attach`]) to the
//!   nodes of every cell that, shrunk by that robot's own margin, contains it.

use std::collections::HashMap;

use crate::cancel::{Cancel, Cancelled};
use crate::geometry::{ConvexPolygon, P2};

/// Nodes of one cell this many spacings apart (or nearer) are linked.
const REACH_SPACINGS: f64 = 1.5;
/// A lattice point nearer than this many spacings to a node is not added.
const MIN_GAP_SPACINGS: f64 = 0.5;
/// The cancellation token is polled once per this many cells.
const POLL_CELLS: usize = 64;

/// A move from one node to another inside one cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edge {
    pub to: usize,
    /// The free-space cell it lies in.
    pub cell: usize,
    pub length: f64,
}

/// Points hashed into square buckets for neighbourhood queries.
#[derive(Debug, Clone, Default)]
struct Buckets {
    size: f64,
    map: HashMap<(i64, i64), Vec<usize>>,
}

impl Buckets {
    fn new(size: f64) -> Buckets {
        Buckets {
            size,
            map: HashMap::new(),
        }
    }

    fn key(&self, p: &P2) -> (i64, i64) {
        (
            (p.x / self.size).floor() as i64,
            (p.y / self.size).floor() as i64,
        )
    }

    fn insert(&mut self, p: &P2, i: usize) {
        self.map.entry(self.key(p)).or_default().push(i);
    }

    /// Indices in the buckets that meet the square of half-side `r` about `p`.
    fn near<'a>(&'a self, p: &P2, r: f64) -> impl Iterator<Item = usize> + 'a {
        let (x0, y0) = self.key(&P2::new(p.x - r, p.y - r));
        let (x1, y1) = self.key(&P2::new(p.x + r, p.y + r));
        (x0..=x1)
            .flat_map(move |x| (y0..=y1).map(move |y| (x, y)))
            .filter_map(|k| self.map.get(&k))
            .flatten()
            .copied()
    }
}

/// The roadmap over a free space's cells for robots that keep `margin` from every wall.
#[derive(Debug, Clone)]
pub struct Roadmap {
    cells: Vec<ConvexPolygon>,
    shrunk: Vec<Option<ConvexPolygon>>,
    nodes: Vec<P2>,
    adjacent: Vec<Vec<Edge>>,
    /// Per cell, the nodes inside it (shrunk).
    members: Vec<Vec<usize>>,
    buckets: Buckets,
    spacing: f64,
    margin: f64,
}

impl Roadmap {
    /// The roadmap of `cells` (overlapping in `pairs`, `a < b`) for robots that keep `margin`
    /// from every wall and `spacing` from each other at rest; `Err` once `cancel` fires, or
    /// `Ok(None)` when it would exceed `max_nodes` nodes.
    pub fn build(
        cells: &[ConvexPolygon],
        pairs: &[(usize, usize)],
        margin: f64,
        spacing: f64,
        max_nodes: usize,
        cancel: &Cancel,
    ) -> Result<Option<Roadmap>, Cancelled> {
        let scale = cells.iter().map(|c| c.diameter()).fold(1.0, f64::max);
        // a hair more than the margin, so that every node is inside the robots' own shrunk
        // cells after rounding
        let inset = margin + 1e-9 * scale;
        let shrunk: Vec<Option<ConvexPolygon>> = cells.iter().map(|c| c.shrink(inset)).collect();
        let mut map = Roadmap {
            cells: cells.to_vec(),
            shrunk,
            nodes: Vec::new(),
            adjacent: Vec::new(),
            members: vec![Vec::new(); cells.len()],
            buckets: Buckets::new(spacing),
            spacing,
            margin,
        };
        let gap = MIN_GAP_SPACINGS * spacing;
        for &(a, b) in pairs {
            if let (Some(sa), Some(sb)) = (&map.shrunk[a], &map.shrunk[b]) {
                if let Some(joint) = sa.intersection(sb) {
                    map.place(joint.centroid(), gap, &[a, b]);
                }
            }
        }
        for c in 0..cells.len() {
            if c % POLL_CELLS == 0 {
                cancel.check()?;
            }
            let Some(poly) = map.shrunk[c].clone() else {
                continue;
            };
            let mut placed = false;
            let Some(points) = lattice(&poly, spacing, max_nodes.saturating_sub(map.nodes.len()))
            else {
                return Ok(None);
            };
            for p in points {
                placed |= map.place(p, gap, &[c]);
                if map.nodes.len() > max_nodes {
                    return Ok(None);
                }
            }
            if !placed {
                map.place(poly.centroid(), 0.0, &[c]);
            }
        }
        map.adjacent = vec![Vec::new(); map.nodes.len()];
        let tol = 1e-9 * scale;
        for c in 0..cells.len() {
            if c % POLL_CELLS == 0 {
                cancel.check()?;
            }
            let Some(poly) = map.shrunk[c].clone() else {
                continue;
            };
            let (lo, hi) = poly.bbox();
            let mid = (lo + hi) / 2.0;
            let half = (hi - lo).amax() / 2.0 + tol;
            let mut inside: Vec<usize> = map
                .buckets
                .near(&mid, half)
                .filter(|&i| poly.contains(&map.nodes[i], tol))
                .collect();
            inside.sort_unstable();
            map.members[c] = inside;
        }
        for c in 0..cells.len() {
            if c % POLL_CELLS == 0 {
                cancel.check()?;
            }
            map.link_cell(c);
        }
        Ok(Some(map))
    }

    /// Adds `p` unless a node lies within `gap` of it inside every shrunk cell of `cells` (a
    /// node that would not serve those cells does not replace it); whether it was added.
    fn place(&mut self, p: P2, gap: f64, cells: &[usize]) -> bool {
        let scale = 1e-9 * self.spacing.max(1.0);
        let serves = |q: &P2| {
            cells.iter().all(|&c| {
                self.shrunk[c]
                    .as_ref()
                    .is_some_and(|s| s.contains(q, scale))
            })
        };
        if gap > 0.0
            && self
                .buckets
                .near(&p, gap)
                .any(|i| (self.nodes[i] - p).norm() < gap && serves(&self.nodes[i]))
        {
            return false;
        }
        let i = self.nodes.len();
        self.nodes.push(p);
        self.buckets.insert(&p, i);
        true
    }

    /// Links the nodes of cell `c` that are near each other, and each to its nearest.
    fn link_cell(&mut self, c: usize) {
        let reach = REACH_SPACINGS * self.spacing;
        let inside = self.members[c].clone();
        for (k, &u) in inside.iter().enumerate() {
            let mut nearest: Option<(usize, f64)> = None;
            let mut linked = false;
            for &v in &inside[k + 1..] {
                let d = (self.nodes[v] - self.nodes[u]).norm();
                if d <= reach {
                    self.link(u, v, c, d);
                    linked = true;
                }
            }
            for &v in &inside {
                let d = (self.nodes[v] - self.nodes[u]).norm();
                if v != u && nearest.is_none_or(|(_, b)| d < b) {
                    nearest = Some((v, d));
                }
                linked |= v != u && d <= reach;
            }
            if let (false, Some((v, d))) = (linked, nearest) {
                self.link(u, v, c, d);
            }
        }
    }

    fn link(&mut self, u: usize, v: usize, cell: usize, length: f64) {
        // two nodes all but at one place (a cell's centroid on a joint's) are not a move
        if length <= 1e-9 * self.spacing.max(1.0) || self.adjacent[u].iter().any(|e| e.to == v) {
            return;
        }
        self.adjacent[u].push(Edge {
            to: v,
            cell,
            length,
        });
        self.adjacent[v].push(Edge {
            to: u,
            cell,
            length,
        });
    }

    pub fn nodes(&self) -> &[P2] {
        &self.nodes
    }

    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Every directed edge counted once per direction.
    pub fn edge_count(&self) -> usize {
        self.adjacent.iter().map(Vec::len).sum()
    }

    pub fn edges(&self, u: usize) -> &[Edge] {
        self.adjacent.get(u).map_or(&[], Vec::as_slice)
    }

    pub fn cells(&self) -> &[ConvexPolygon] {
        &self.cells
    }

    /// How far apart two nodes of one cell may be and still be linked.
    pub fn link_reach(&self) -> f64 {
        REACH_SPACINGS * self.spacing
    }

    pub fn spacing(&self) -> f64 {
        self.spacing
    }

    pub fn margin(&self) -> f64 {
        self.margin
    }

    /// The edges from a robot's own point `p` (a start or goal) to the roadmap: to the nodes of
    /// every cell that, shrunk by the robot's `margin` (at most the roadmap's), contains `p` —
    /// those near it, or the nearest. Empty when no such cell holds `p`.
    pub fn attach(&self, p: &P2, margin: f64) -> Vec<Edge> {
        let scale = self.cells.iter().map(|c| c.diameter()).fold(1.0, f64::max);
        let tol = crate::tolerance::CONTAINS_REL * scale;
        let reach = REACH_SPACINGS * self.spacing;
        let mut out: Vec<Edge> = Vec::new();
        for (c, cell) in self.cells.iter().enumerate() {
            let (lo, hi) = cell.bbox();
            if p.x < lo.x - tol || p.y < lo.y - tol || p.x > hi.x + tol || p.y > hi.y + tol {
                continue;
            }
            if !cell.shrink(margin).is_some_and(|s| s.contains(p, tol)) {
                continue;
            }
            let mut nearest: Option<Edge> = None;
            let mut linked = false;
            for &v in &self.members[c] {
                let length = (self.nodes[v] - p).norm();
                if length <= 1e-9 * scale {
                    continue;
                }
                let e = Edge {
                    to: v,
                    cell: c,
                    length,
                };
                if length <= reach && !out.iter().any(|o| o.to == v) {
                    out.push(e);
                    linked = true;
                }
                if nearest.is_none_or(|n| length < n.length) {
                    nearest = Some(e);
                }
            }
            if let (false, Some(e)) = (linked, nearest) {
                if !out.iter().any(|o| o.to == e.to) {
                    out.push(e);
                }
            }
        }
        out
    }

    /// The cells (indices) whose roadmap-shrunk copy contains `p`.
    pub fn cells_at(&self, p: &P2) -> Vec<usize> {
        let scale = self.cells.iter().map(|c| c.diameter()).fold(1.0, f64::max);
        let tol = crate::tolerance::CONTAINS_REL * scale;
        (0..self.cells.len())
            .filter(|&c| self.shrunk[c].as_ref().is_some_and(|s| s.contains(p, tol)))
            .collect()
    }
}

/// Points of a lattice of `spacing` inside `poly`, aligned with its longest edge and spread from
/// edge to edge along both axes (one row or column where it is narrower than `spacing`); `None`
/// when its box would hold more than `most` points (counted before any is made).
fn lattice(poly: &ConvexPolygon, spacing: f64, most: usize) -> Option<Vec<P2>> {
    let v = poly.vertices();
    let n = v.len();
    let Some(k) = (0..n).max_by(|&a, &b| {
        let la = (v[(a + 1) % n] - v[a]).norm();
        let lb = (v[(b + 1) % n] - v[b]).norm();
        la.total_cmp(&lb)
    }) else {
        return Some(Vec::new());
    };
    let dir = v[(k + 1) % n] - v[k];
    let Some(u) = dir.try_normalize(0.0) else {
        return Some(Vec::new());
    };
    let w = P2::new(-u.y, u.x);
    let (mut u0, mut u1, mut w0, mut w1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in v {
        let (a, b) = (p.dot(&u), p.dot(&w));
        u0 = u0.min(a);
        u1 = u1.max(a);
        w0 = w0.min(b);
        w1 = w1.max(b);
    }
    let scale = poly.diameter().max(1.0);
    // a hair inside the polygon, so that the rows at its edges are inside after rounding
    let inset = 1e-7 * scale;
    let axis = |lo: f64, hi: f64| -> Vec<f64> {
        let width = hi - lo - 2.0 * inset;
        if width < spacing {
            return vec![(lo + hi) / 2.0];
        }
        // from edge to edge, no two nearer than the spacing: lanes side by side wherever two fit
        let count = (width / spacing).floor() as usize + 1;
        let step = width / (count - 1) as f64;
        (0..count).map(|i| lo + inset + i as f64 * step).collect()
    };
    let count = |lo: f64, hi: f64| ((hi - lo) / spacing).max(0.0).floor() + 1.0;
    // (a NaN count, of a degenerate cell, is refused too)
    let points = count(u0, u1) * count(w0, w1);
    if points.is_nan() || points > most as f64 {
        return None;
    }
    let mut out = Vec::new();
    for b in axis(w0, w1) {
        for a in axis(u0, u1) {
            let p = u * a + w * b;
            if poly.contains(&p, 0.0) {
                out.push(p);
            }
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> ConvexPolygon {
        ConvexPolygon::rectangle(P2::new(x0, y0), P2::new(x1, y1))
    }

    /// Two crossing aisles 1 m wide: one row of nodes along each, joined at the crossing, every
    /// node at least the margin from the walls, every edge inside its cell.
    #[test]
    fn crossing_aisles_give_rows_joined_at_the_crossing() {
        let cells = vec![rect(0.0, 4.5, 10.0, 5.5), rect(4.5, 0.0, 5.5, 10.0)];
        let map = Roadmap::build(&cells, &[(0, 1)], 0.35, 0.75, 10_000, &Cancel::never())
            .unwrap()
            .unwrap();
        assert!(map.len() > 20, "{}", map.len());
        for p in map.nodes() {
            let inside = cells
                .iter()
                .any(|c| c.shrink(0.35).unwrap().contains(p, 1e-9));
            assert!(inside, "{p:?}");
        }
        for u in 0..map.len() {
            for e in map.edges(u) {
                let s = cells[e.cell].shrink(0.35).unwrap();
                assert!(s.contains(&map.nodes()[u], 1e-9) && s.contains(&map.nodes()[e.to], 1e-9));
            }
        }
        // connected: every node reaches node 0
        let mut seen = vec![false; map.len()];
        let mut stack = vec![0];
        while let Some(u) = stack.pop() {
            if std::mem::replace(&mut seen[u], true) {
                continue;
            }
            stack.extend(map.edges(u).iter().map(|e| e.to));
        }
        assert!(seen.iter().all(|&s| s));
        // a start in the aisle attaches to its neighbours
        let at = map.attach(&P2::new(1.0, 5.0), 0.35);
        assert!(!at.is_empty() && at.iter().all(|e| e.length <= 1.5 * 0.75 + 1e-9));
        assert!(map.attach(&P2::new(1.0, 4.6), 0.35).is_empty());
    }

    /// A wide hall gets lanes: nodes side by side across it.
    #[test]
    fn a_wide_cell_gets_lanes() {
        let map = Roadmap::build(
            &[rect(0.0, 0.0, 10.0, 4.0)],
            &[],
            0.35,
            0.75,
            10_000,
            &Cancel::never(),
        )
        .unwrap()
        .unwrap();
        let mut rows: Vec<i64> = map
            .nodes()
            .iter()
            .map(|p| (p.y * 1000.0).round() as i64)
            .collect();
        rows.sort_unstable();
        rows.dedup();
        assert!(rows.len() >= 4, "{rows:?}");
        // a lattice far over the limit is refused before any of its points is made (a spacing of
        // 20 µm over 10 m × 4 m would be 10¹¹ points)
        assert!(Roadmap::build(
            &[rect(0.0, 0.0, 10.0, 4.0)],
            &[],
            1e-5,
            2e-5,
            10_000,
            &Cancel::never()
        )
        .unwrap()
        .is_none());
        assert!(Roadmap::build(
            &[rect(0.0, 0.0, 10.0, 4.0)],
            &[],
            0.35,
            0.75,
            10,
            &Cancel::never()
        )
        .unwrap()
        .is_none());
    }
}
