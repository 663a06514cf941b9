//! The boundary edges of a map ("walls") in an R-tree, for proximity queries during validation and
//! cell growth. Invariant: every wall has distinct end points.

use rstar::{PointDistance, RTree, RTreeObject, AABB};

use super::convex::{closest_on_segment, P2};

/// One edge of a ring: `ring` indexes the ring among all rings of the map, `edge` the edge in it
/// (from vertex `edge` to vertex `edge + 1`, cyclically).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall {
    pub a: P2,
    pub b: P2,
    pub ring: usize,
    pub edge: usize,
}

impl RTreeObject for Wall {
    type Envelope = AABB<[f64; 2]>;

    fn envelope(&self) -> Self::Envelope {
        AABB::from_corners([self.a.x, self.a.y], [self.b.x, self.b.y])
    }
}

impl PointDistance for Wall {
    fn distance_2(&self, point: &[f64; 2]) -> f64 {
        let p = P2::new(point[0], point[1]);
        (closest_on_segment(&p, &self.a, &self.b) - p).norm_squared()
    }
}

#[derive(Debug, Clone)]
pub struct WallIndex {
    tree: RTree<Wall>,
}

impl WallIndex {
    pub fn new(walls: Vec<Wall>) -> WallIndex {
        WallIndex {
            tree: RTree::bulk_load(walls),
        }
    }

    /// Walls in order of distance from `p`, with that distance.
    pub fn nearest(&self, p: &P2) -> impl Iterator<Item = (&Wall, f64)> {
        self.tree
            .nearest_neighbor_iter_with_distance_2(&[p.x, p.y])
            .map(|(w, d2)| (w, d2.sqrt()))
    }

    /// Distance from `p` to the nearest wall (∞ without walls).
    pub fn distance(&self, p: &P2) -> f64 {
        self.nearest(p).next().map_or(f64::INFINITY, |(_, d)| d)
    }

    /// Walls whose bounding boxes meet the box `[lo, hi]`.
    pub fn in_box(&self, lo: P2, hi: P2) -> impl Iterator<Item = &Wall> {
        self.tree
            .locate_in_envelope_intersecting(&AABB::from_corners([lo.x, lo.y], [hi.x, hi.y]))
    }

    pub fn iter(&self) -> impl Iterator<Item = &Wall> {
        self.tree.iter()
    }
}
