//! Convex polygons in the plane as the decomposition and the planner use them: half-plane clipping,
//! intersection, shrinking, areas, containment and nearest points.
//!
//! Invariants of [`ConvexPolygon`]: at least three vertices, counter-clockwise, every turn strictly
//! to the left (relative to the polygon's size, so no repeated or collinear vertices): it passes
//! [`super::validate_polygon`].

use nalgebra::Vector2;

use crate::tolerance::CLEAN_REL;

pub type P2 = Vector2<f64>;

/// `{x : n·x ≤ c}` with `‖n‖ = 1`, so `c − n·x` is the distance to the line (positive inside).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Halfplane {
    pub n: P2,
    pub c: f64,
}

impl Halfplane {
    /// The half-plane left of the directed line through `a` and `b` (`None` when they coincide).
    pub fn left_of(a: P2, b: P2) -> Option<Halfplane> {
        let e = b - a;
        let len = e.norm();
        if len.is_nan() || len <= 0.0 {
            return None;
        }
        let n = P2::new(e.y, -e.x) / len;
        Some(Halfplane { n, c: n.dot(&a) })
    }

    pub fn slack(&self, p: &P2) -> f64 {
        self.c - self.n.dot(p)
    }

    /// The same half-plane with its line moved inward by `r`.
    pub fn shifted(&self, r: f64) -> Halfplane {
        Halfplane {
            n: self.n,
            c: self.c - r,
        }
    }
}

/// `2 × signed area` of the triangle `o, a, b`: positive when `b` lies left of `o → a`.
pub fn cross(o: &P2, a: &P2, b: &P2) -> f64 {
    (a - o).perp(&(b - o))
}

/// Signed area of a closed point list (positive when counter-clockwise).
pub fn signed_area(pts: &[P2]) -> f64 {
    let n = pts.len();
    let mut s = 0.0;
    for i in 0..n {
        s += pts[i].perp(&pts[(i + 1) % n]);
    }
    0.5 * s
}

/// Sutherland–Hodgman step: the part of a convex point list inside `h`.
pub fn clip(pts: &[P2], h: &Halfplane) -> Vec<P2> {
    let n = pts.len();
    let mut out = Vec::with_capacity(n + 1);
    for i in 0..n {
        let (a, b) = (pts[i], pts[(i + 1) % n]);
        let (sa, sb) = (h.slack(&a), h.slack(&b));
        if sa >= 0.0 {
            out.push(a);
        }
        if (sa >= 0.0) != (sb >= 0.0) {
            let t = sa / (sa - sb);
            out.push(a + (b - a) * t);
        }
    }
    out
}

/// Drops near-repeated and near-collinear vertices of a convex counter-clockwise point list until
/// every turn is strictly left; `None` when fewer than three vertices or no area remain.
/// `scale` is the length against which "near" is measured.
pub fn clean(mut pts: Vec<P2>, scale: f64) -> Option<ConvexPolygon> {
    let dup = CLEAN_REL * scale;
    loop {
        let n = pts.len();
        if n < 3 {
            return None;
        }
        let mut removed = false;
        // repeated vertices first, then the flattest turn, one at a time
        if let Some(i) = (0..n).find(|&i| (pts[i] - pts[(i + 1) % n]).norm() <= dup) {
            pts.remove((i + 1) % n);
            continue;
        }
        let mut flattest: Option<(usize, f64)> = None;
        for i in 0..n {
            let (a, b, c) = (pts[(i + n - 1) % n], pts[i], pts[(i + 1) % n]);
            let t = cross(&a, &b, &c) / ((b - a).norm() * (c - b).norm());
            if t <= CLEAN_REL && flattest.is_none_or(|(_, f)| t < f) {
                flattest = Some((i, t));
            }
        }
        if let Some((i, _)) = flattest {
            pts.remove(i);
            removed = true;
        }
        if !removed {
            break;
        }
    }
    if signed_area(&pts) <= CLEAN_REL * scale * scale {
        return None;
    }
    Some(ConvexPolygon { vertices: pts })
}

#[derive(Debug, Clone, PartialEq)]
pub struct ConvexPolygon {
    vertices: Vec<P2>,
}

impl ConvexPolygon {
    /// From vertices in either orientation that form a convex polygon (checked by [`clean`]
    /// afterwards: near-collinear vertices are dropped). `None` when degenerate or not convex.
    pub fn new(mut pts: Vec<P2>) -> Option<ConvexPolygon> {
        if signed_area(&pts) < 0.0 {
            pts.reverse();
        }
        let scale = diameter(&pts);
        let poly = clean(pts, scale)?;
        let n = poly.vertices.len();
        let convex = (0..n).all(|i| {
            cross(
                &poly.vertices[i],
                &poly.vertices[(i + 1) % n],
                &poly.vertices[(i + 2) % n],
            ) > 0.0
        });
        convex.then_some(poly)
    }

    /// An axis-aligned rectangle.
    pub fn rectangle(min: P2, max: P2) -> ConvexPolygon {
        ConvexPolygon {
            vertices: vec![min, P2::new(max.x, min.y), max, P2::new(min.x, max.y)],
        }
    }

    pub fn vertices(&self) -> &[P2] {
        &self.vertices
    }

    pub fn len(&self) -> usize {
        self.vertices.len()
    }

    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty()
    }

    /// The walls, wall `k` on the edge from vertex `k` to `k + 1`.
    pub fn halfplanes(&self) -> impl Iterator<Item = Halfplane> + '_ {
        let n = self.vertices.len();
        (0..n).filter_map(move |k| Halfplane::left_of(self.vertices[k], self.vertices[(k + 1) % n]))
    }

    pub fn area(&self) -> f64 {
        signed_area(&self.vertices)
    }

    pub fn perimeter(&self) -> f64 {
        let n = self.vertices.len();
        (0..n)
            .map(|i| (self.vertices[(i + 1) % n] - self.vertices[i]).norm())
            .sum()
    }

    /// `area / perimeter`: a lower bound on the inscribed radius of a convex polygon (which is at
    /// most twice this); cheap, and exact enough to size margins.
    pub fn width(&self) -> f64 {
        self.area() / self.perimeter()
    }

    pub fn centroid(&self) -> P2 {
        let n = self.vertices.len();
        let o = self.vertices[0];
        let (mut c, mut a) = (P2::zeros(), 0.0);
        for i in 1..n - 1 {
            let (p, q) = (self.vertices[i], self.vertices[i + 1]);
            let w = cross(&o, &p, &q);
            c += (o + p + q) * (w / 3.0);
            a += w;
        }
        if a > 0.0 {
            c / a
        } else {
            o
        }
    }

    pub fn bbox(&self) -> (P2, P2) {
        bbox(&self.vertices)
    }

    /// The largest distance between two vertices.
    pub fn diameter(&self) -> f64 {
        diameter(&self.vertices)
    }

    /// `min_k (c_k − n_k·p)`: distance to the nearest wall line, negative outside.
    pub fn min_slack(&self, p: &P2) -> f64 {
        self.halfplanes()
            .map(|h| h.slack(p))
            .fold(f64::INFINITY, f64::min)
    }

    pub fn contains(&self, p: &P2, tol: f64) -> bool {
        self.min_slack(p) >= -tol
    }

    /// True when every vertex of `other` lies in `self` (to `tol`).
    pub fn contains_polygon(&self, other: &ConvexPolygon, tol: f64) -> bool {
        other.vertices.iter().all(|v| self.contains(v, tol))
    }

    /// The part inside `h`, cleaned (`None` when nothing with area remains).
    pub fn clip(&self, h: &Halfplane) -> Option<ConvexPolygon> {
        clean(clip(&self.vertices, h), self.diameter())
    }

    /// `self ∩ other` (`None` when it has no area).
    pub fn intersection(&self, other: &ConvexPolygon) -> Option<ConvexPolygon> {
        let scale = self.diameter().max(other.diameter());
        let mut pts = self.vertices.clone();
        for h in other.halfplanes() {
            pts = clip(&pts, &h);
            if pts.len() < 3 {
                return None;
            }
        }
        clean(pts, scale)
    }

    /// Every wall moved inward by `r ≥ 0` (`None` when nothing with area remains).
    pub fn shrink(&self, r: f64) -> Option<ConvexPolygon> {
        if r <= 0.0 {
            return Some(self.clone());
        }
        let mut pts = self.vertices.clone();
        for h in self.halfplanes() {
            pts = clip(&pts, &h.shifted(r));
            if pts.len() < 3 {
                return None;
            }
        }
        clean(pts, self.diameter())
    }

    /// The nearest point of the polygon to `p` (`p` itself when inside).
    pub fn project(&self, p: &P2) -> P2 {
        if self.min_slack(p) >= 0.0 {
            return *p;
        }
        let n = self.vertices.len();
        let mut best = (f64::INFINITY, *p);
        for i in 0..n {
            let q = closest_on_segment(p, &self.vertices[i], &self.vertices[(i + 1) % n]);
            let d = (q - p).norm_squared();
            if d < best.0 {
                best = (d, q);
            }
        }
        best.1
    }

    /// For `p` inside: the largest `t ≥ 0` with `p + t·dir` still inside (∞ for a zero `dir`).
    pub fn ray_exit(&self, p: &P2, dir: &P2) -> f64 {
        let mut t = f64::INFINITY;
        for h in self.halfplanes() {
            let rate = h.n.dot(dir);
            if rate > 0.0 {
                t = t.min((h.slack(p) / rate).max(0.0));
            }
        }
        t
    }

    /// The parameter interval `[t0, t1] ⊂ [0, 1]` of the segment `a + t (b − a)` inside the polygon
    /// shrunk by `inset`, if it is not empty.
    pub fn clip_segment(&self, a: &P2, b: &P2, inset: f64) -> Option<(f64, f64)> {
        let d = b - a;
        let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
        for h in self.halfplanes() {
            let s = h.slack(a) - inset;
            let rate = h.n.dot(&d);
            if rate.abs() <= f64::MIN_POSITIVE {
                if s < 0.0 {
                    return None;
                }
            } else if rate > 0.0 {
                t1 = t1.min(s / rate);
            } else {
                t0 = t0.max(s / rate);
            }
            if t0 > t1 {
                return None;
            }
        }
        Some((t0, t1))
    }

    pub fn translated(&self, by: &P2) -> ConvexPolygon {
        ConvexPolygon {
            vertices: self.vertices.iter().map(|v| v + by).collect(),
        }
    }
}

pub fn bbox(pts: &[P2]) -> (P2, P2) {
    let mut lo = P2::repeat(f64::INFINITY);
    let mut hi = P2::repeat(f64::NEG_INFINITY);
    for p in pts {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (lo, hi)
}

pub(crate) fn diameter(pts: &[P2]) -> f64 {
    let (lo, hi) = bbox(pts);
    (hi - lo).norm().max(f64::MIN_POSITIVE)
}

/// The point of the segment `a b` nearest to `p`.
pub fn closest_on_segment(p: &P2, a: &P2, b: &P2) -> P2 {
    let d = b - a;
    let len2 = d.norm_squared();
    if len2 <= 0.0 {
        return *a;
    }
    let t = ((p - a).dot(&d) / len2).clamp(0.0, 1.0);
    a + d * t
}

/// The nearest pair of points `(on ab, on cd)` of two segments.
pub fn closest_between_segments(a: &P2, b: &P2, c: &P2, d: &P2) -> (P2, P2) {
    if let Some(x) = proper_crossing(a, b, c, d) {
        return (x, x);
    }
    let candidates = [
        (*a, closest_on_segment(a, c, d)),
        (*b, closest_on_segment(b, c, d)),
        (closest_on_segment(c, a, b), *c),
        (closest_on_segment(d, a, b), *d),
    ];
    let mut best = candidates[0];
    for cand in &candidates[1..] {
        if (cand.0 - cand.1).norm_squared() < (best.0 - best.1).norm_squared() {
            best = *cand;
        }
    }
    best
}

/// Distance between two segments.
pub fn segment_distance(a: &P2, b: &P2, c: &P2, d: &P2) -> f64 {
    let (p, q) = closest_between_segments(a, b, c, d);
    (p - q).norm()
}

/// The crossing point when the open segments cross transversally.
pub(super) fn proper_crossing(a: &P2, b: &P2, c: &P2, d: &P2) -> Option<P2> {
    let d1 = cross(c, d, a);
    let d2 = cross(c, d, b);
    let d3 = cross(a, b, c);
    let d4 = cross(a, b, d);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        let t = d1 / (d1 - d2);
        Some(a + (b - a) * t)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sq() -> ConvexPolygon {
        ConvexPolygon::rectangle(P2::new(0.0, 0.0), P2::new(2.0, 2.0))
    }

    #[test]
    fn area_centroid_and_width_of_a_square() {
        let s = sq();
        assert!((s.area() - 4.0).abs() < 1e-12);
        assert!((s.centroid() - P2::new(1.0, 1.0)).norm() < 1e-12);
        assert!((s.width() - 0.5).abs() < 1e-12);
    }

    #[test]
    fn intersection_and_shrink() {
        let a = sq();
        let b = ConvexPolygon::rectangle(P2::new(1.0, 1.0), P2::new(3.0, 3.0));
        let i = a.intersection(&b).unwrap();
        assert!((i.area() - 1.0).abs() < 1e-12);
        let s = a.shrink(0.5).unwrap();
        assert!((s.area() - 1.0).abs() < 1e-12);
        assert!(a.shrink(1.0).is_none());
        let far = ConvexPolygon::rectangle(P2::new(5.0, 5.0), P2::new(6.0, 6.0));
        assert!(a.intersection(&far).is_none());
    }

    #[test]
    fn clean_drops_collinear_and_repeated_vertices() {
        let pts = vec![
            P2::new(0.0, 0.0),
            P2::new(1.0, 0.0),
            P2::new(2.0, 0.0),
            P2::new(2.0, 2.0),
            P2::new(2.0, 2.0),
            P2::new(0.0, 2.0),
        ];
        let p = clean(pts, 2.0).unwrap();
        assert_eq!(p.len(), 4);
        assert!(crate::geometry::validate_polygon(p.vertices()).is_ok());
    }

    #[test]
    fn projection_ray_exit_and_segment_clip() {
        let s = sq();
        assert_eq!(s.project(&P2::new(3.0, 1.0)), P2::new(2.0, 1.0));
        assert_eq!(s.project(&P2::new(1.0, 1.0)), P2::new(1.0, 1.0));
        assert!((s.ray_exit(&P2::new(1.0, 1.0), &P2::new(1.0, 0.0)) - 1.0).abs() < 1e-12);
        let (t0, t1) = s
            .clip_segment(&P2::new(-1.0, 1.0), &P2::new(3.0, 1.0), 0.0)
            .unwrap();
        assert!((t0 - 0.25).abs() < 1e-12 && (t1 - 0.75).abs() < 1e-12);
        assert!(s
            .clip_segment(&P2::new(-1.0, 3.0), &P2::new(3.0, 3.0), 0.0)
            .is_none());
    }

    #[test]
    fn segment_distances() {
        let (a, b) = (P2::new(0.0, 0.0), P2::new(2.0, 0.0));
        assert!(
            (segment_distance(&a, &b, &P2::new(1.0, 1.0), &P2::new(1.0, 3.0)) - 1.0).abs() < 1e-12
        );
        assert_eq!(
            segment_distance(&a, &b, &P2::new(1.0, -1.0), &P2::new(1.0, 1.0)),
            0.0
        );
    }
}
