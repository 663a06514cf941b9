//! The route: a shortest path through the overlap graph of the cells shrunk by the clearance.
//!
//! The graph's nodes are the *joints* — the non-empty intersections of two shrunk cells — each
//! represented by its centroid, plus the start and the goal. Two nodes are linked through a cell
//! they both lie in, with the length of the straight segment between them as weight; that segment
//! lies in the cell (it is convex), so every path is a polyline in the shrunk free space and its
//! weight is its true length. A* with the straight-line distance to the goal (admissible) finds the
//! shortest such path; the cells it passes through, in order, are the route.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};

use crate::geometry::{ConvexPolygon, P2};
use crate::tolerance::JOINT_WIDTH_REL;

#[derive(Debug, Clone)]
struct Joint {
    a: usize,
    b: usize,
    region: ConvexPolygon,
    point: P2,
}

/// Cells shrunk by the clearance and the joints between them.
#[derive(Debug, Clone)]
pub struct Graph {
    shrunk: Vec<Option<ConvexPolygon>>,
    joints: Vec<Joint>,
    by_pair: HashMap<(usize, usize), usize>,
    by_cell: Vec<Vec<usize>>,
}

/// Cells in order (consecutive ones distinct and joined) and the length of the polyline through
/// the joints' centroids.
#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    pub cells: Vec<usize>,
    pub length: f64,
}

impl Graph {
    /// `pairs`: the overlapping pairs of `cells` (`a < b`).
    pub fn new(cells: &[ConvexPolygon], pairs: &[(usize, usize)], clearance: f64) -> Graph {
        let shrunk: Vec<Option<ConvexPolygon>> =
            cells.iter().map(|c| c.shrink(clearance)).collect();
        let mut joints = Vec::new();
        let mut by_pair = HashMap::new();
        let mut by_cell = vec![Vec::new(); cells.len()];
        for &(a, b) in pairs {
            let (Some(sa), Some(sb)) = (&shrunk[a], &shrunk[b]) else {
                continue;
            };
            let Some(region) = sa.intersection(sb) else {
                continue;
            };
            let size = cells[a].diameter().max(cells[b].diameter());
            if region.width() <= JOINT_WIDTH_REL * size {
                continue;
            }
            let k = joints.len();
            by_pair.insert((a.min(b), a.max(b)), k);
            by_cell[a].push(k);
            by_cell[b].push(k);
            joints.push(Joint {
                a,
                b,
                point: region.centroid(),
                region,
            });
        }
        Graph {
            shrunk,
            joints,
            by_pair,
            by_cell,
        }
    }

    /// Cell `e` shrunk by the clearance (`None` when nothing is left of it).
    pub fn shrunk(&self, e: usize) -> Option<&ConvexPolygon> {
        self.shrunk.get(e).and_then(Option::as_ref)
    }

    /// The intersection of the shrunk cells `a` and `b`, if it can hold a switching point.
    pub fn joint(&self, a: usize, b: usize) -> Option<&ConvexPolygon> {
        self.by_pair
            .get(&(a.min(b), a.max(b)))
            .map(|&k| &self.joints[k].region)
    }

    /// Cells whose shrunk copy contains `p` (to `tol`).
    pub fn cells_containing(&self, p: &P2, tol: f64) -> Vec<usize> {
        (0..self.shrunk.len())
            .filter(|&e| self.shrunk(e).is_some_and(|c| c.contains(p, tol)))
            .collect()
    }

    /// Whether some path links a cell of `from` to a cell of `to` through joints.
    pub fn connected(&self, from: &[usize], to: &[usize]) -> bool {
        let mut seen = vec![false; self.shrunk.len()];
        let mut stack: Vec<usize> = from.to_vec();
        while let Some(c) = stack.pop() {
            if std::mem::replace(&mut seen[c], true) {
                continue;
            }
            if to.contains(&c) {
                return true;
            }
            for &k in &self.by_cell[c] {
                let j = &self.joints[k];
                stack.push(if j.a == c { j.b } else { j.a });
            }
        }
        false
    }

    /// The shortest route from `start` (in the cells `from`) to `goal` (in the cells `to`).
    pub fn search(&self, start: P2, goal: P2, from: &[usize], to: &[usize]) -> Option<Route> {
        let n = self.joints.len();
        let (s, g) = (n, n + 1);
        let point = |u: usize| match u {
            _ if u < n => self.joints[u].point,
            _ if u == s => start,
            _ => goal,
        };
        let mut is_goal_cell = vec![false; self.shrunk.len()];
        for &c in to {
            is_goal_cell[c] = true;
        }
        let mut dist = vec![f64::INFINITY; n + 2];
        let mut pred: Vec<Option<(usize, usize)>> = vec![None; n + 2];
        let mut done = vec![false; n + 2];
        let mut heap = BinaryHeap::new();
        dist[s] = 0.0;
        heap.push(Entry {
            f: (goal - start).norm(),
            node: s,
        });
        while let Some(Entry { node: u, .. }) = heap.pop() {
            if std::mem::replace(&mut done[u], true) {
                continue;
            }
            if u == g {
                break;
            }
            let cells: Vec<usize> = if u == s {
                from.to_vec()
            } else {
                vec![self.joints[u].a, self.joints[u].b]
            };
            let pu = point(u);
            for c in cells {
                let targets = self.by_cell[c]
                    .iter()
                    .copied()
                    .filter(|&v| v != u)
                    .chain(is_goal_cell[c].then_some(g));
                for v in targets {
                    let d = dist[u] + (point(v) - pu).norm();
                    if d < dist[v] {
                        dist[v] = d;
                        pred[v] = Some((u, c));
                        heap.push(Entry {
                            f: d + (goal - point(v)).norm(),
                            node: v,
                        });
                    }
                }
            }
        }
        if !dist[g].is_finite() {
            return None;
        }
        let mut cells = Vec::new();
        let mut v = g;
        while let Some((u, c)) = pred[v] {
            cells.push(c);
            v = u;
        }
        cells.reverse();
        // a path that passes a joint without changing cells gains nothing: drop the repeat
        cells.dedup();
        Some(Route {
            cells,
            length: dist[g],
        })
    }
}

/// A heap entry ordered so that the smallest `f` pops first.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Entry {
    f: f64,
    node: usize,
}

impl Eq for Entry {}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .f
            .total_cmp(&self.f)
            .then_with(|| other.node.cmp(&self.node))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> ConvexPolygon {
        ConvexPolygon::rectangle(P2::new(x0, y0), P2::new(x1, y1))
    }

    #[test]
    fn finds_the_shorter_of_two_ways_round() {
        // a ring of four rectangles around a 2 × 2 hole; the start at the left, the goal below right
        let cells = vec![
            rect(0.0, 0.0, 1.0, 4.0), // left
            rect(0.0, 3.0, 4.0, 4.0), // top
            rect(3.0, 0.0, 4.0, 4.0), // right
            rect(0.0, 0.0, 4.0, 1.0), // bottom
        ];
        let pairs = vec![(0, 1), (1, 2), (2, 3), (0, 3)];
        let g = Graph::new(&cells, &pairs, 0.1);
        let (start, goal) = (P2::new(0.5, 2.0), P2::new(3.5, 0.5));
        let from = g.cells_containing(&start, 0.0);
        let to = g.cells_containing(&goal, 0.0);
        let r = g.search(start, goal, &from, &to).unwrap();
        assert_eq!(r.cells.first(), Some(&0));
        assert!(
            r.cells.contains(&3) && !r.cells.contains(&1),
            "{:?}",
            r.cells
        );
        assert!(g.connected(&from, &to));
    }

    #[test]
    fn no_route_between_disjoint_cells() {
        let cells = vec![rect(0.0, 0.0, 1.0, 1.0), rect(2.0, 0.0, 3.0, 1.0)];
        let g = Graph::new(&cells, &[], 0.0);
        let (s, t) = (P2::new(0.5, 0.5), P2::new(2.5, 0.5));
        assert!(g.search(s, t, &[0], &[1]).is_none());
        assert!(!g.connected(&[0], &[1]));
    }
}
