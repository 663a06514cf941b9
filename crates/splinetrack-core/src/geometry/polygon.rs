//! Validation of 2-D vertex lists as convex, simple polygons.

use nalgebra::Vector2;

/// Why a vertex list is not a convex simple polygon; `vertex` indexes the offending point.
#[derive(Debug, Clone, PartialEq)]
pub enum PolygonError {
    TooFew { count: usize },
    Repeated { vertex: usize, first: usize },
    Collinear { vertex: usize },
    SelfIntersecting { edge_a: usize, edge_b: usize },
    NonConvex { vertex: usize },
}

fn cross(o: Vector2<f64>, a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    super::convex::cross(&o, &a, &b)
}

/// Which way a polygon's vertex list turns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Orientation {
    CounterClockwise,
    Clockwise,
}

/// Checks that `pts` is a simple convex polygon with no repeated or collinear vertices, in either
/// orientation, and tells which.
pub fn validate_polygon(pts: &[Vector2<f64>]) -> Result<Orientation, PolygonError> {
    let n = pts.len();
    if n < 3 {
        return Err(PolygonError::TooFew { count: n });
    }
    let scale = pts.iter().map(|p| p.abs().max()).fold(1.0_f64, f64::max);
    let tol = crate::tolerance::POLYGON_REL * scale;
    for i in 0..n {
        for j in 0..i {
            if (pts[i] - pts[j]).abs().max() <= tol {
                return Err(PolygonError::Repeated {
                    vertex: i,
                    first: j,
                });
            }
        }
    }
    // Turn at every vertex: collinear turns are degenerate; mixed signs are non-convex or crossing.
    let turns: Vec<f64> = (0..n)
        .map(|i| {
            let (a, b, c) = (pts[(i + n - 1) % n], pts[i], pts[(i + 1) % n]);
            let t = cross(a, b, c);
            let norm = (b - a).norm() * (c - b).norm();
            t / norm
        })
        .collect();
    if let Some(i) = turns
        .iter()
        .position(|t| t.abs() <= crate::tolerance::POLYGON_REL)
    {
        return Err(PolygonError::Collinear { vertex: i });
    }
    if let Some((a, b)) = first_crossing(pts) {
        return Err(PolygonError::SelfIntersecting {
            edge_a: a,
            edge_b: b,
        });
    }
    let positive = turns.iter().filter(|t| **t > 0.0).count();
    if positive != 0 && positive != n {
        // The minority orientation marks the reflex vertices.
        let ccw = positive * 2 >= n;
        let vertex = turns.iter().position(|t| (*t > 0.0) != ccw).unwrap_or(0);
        return Err(PolygonError::NonConvex { vertex });
    }
    // A polygon whose turns all agree can still wind around more than once (a star): its edges cross,
    // which `first_crossing` found above, so here the winding is one.
    Ok(if positive == 0 {
        Orientation::Clockwise
    } else {
        Orientation::CounterClockwise
    })
}

/// The first pair of non-adjacent edges that touch or cross.
fn first_crossing(pts: &[Vector2<f64>]) -> Option<(usize, usize)> {
    let n = pts.len();
    for i in 0..n {
        let (a, b) = (pts[i], pts[(i + 1) % n]);
        for j in (i + 2)..n {
            if i == 0 && j == n - 1 {
                continue; // adjacent through the closing edge
            }
            let (c, d) = (pts[j], pts[(j + 1) % n]);
            if segments_touch(a, b, c, d) {
                return Some((i, j));
            }
        }
    }
    None
}

fn segments_touch(a: Vector2<f64>, b: Vector2<f64>, c: Vector2<f64>, d: Vector2<f64>) -> bool {
    if super::convex::proper_crossing(&a, &b, &c, &d).is_some() {
        return true;
    }
    let (d1, d2, d3, d4) = (
        cross(c, d, a),
        cross(c, d, b),
        cross(a, b, c),
        cross(a, b, d),
    );
    let on = |p: Vector2<f64>, q: Vector2<f64>, r: Vector2<f64>, o: f64| {
        o == 0.0
            && r.x >= p.x.min(q.x)
            && r.x <= p.x.max(q.x)
            && r.y >= p.y.min(q.y)
            && r.y <= p.y.max(q.y)
    };
    on(c, d, a, d1) || on(c, d, b, d2) || on(a, b, c, d3) || on(a, b, d, d4)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(p: &[(f64, f64)]) -> Vec<Vector2<f64>> {
        p.iter().map(|&(x, y)| Vector2::new(x, y)).collect()
    }

    #[test]
    fn accepts_both_orientations_and_tells_which() {
        let ccw = v(&[(0.0, 0.0), (4.0, 0.0), (4.0, 2.0), (0.0, 2.0)]);
        let mut cw = ccw.clone();
        cw.reverse();
        assert_eq!(validate_polygon(&ccw), Ok(Orientation::CounterClockwise));
        assert_eq!(validate_polygon(&cw), Ok(Orientation::Clockwise));
    }

    #[test]
    fn rejects_each_defect() {
        assert_eq!(
            validate_polygon(&v(&[(0.0, 0.0), (1.0, 0.0)])),
            Err(PolygonError::TooFew { count: 2 })
        );
        assert_eq!(
            validate_polygon(&v(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (1.0, 0.0)])),
            Err(PolygonError::Repeated {
                vertex: 3,
                first: 1
            })
        );
        assert_eq!(
            validate_polygon(&v(&[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (1.0, 1.0)])),
            Err(PolygonError::Collinear { vertex: 1 })
        );
        // a bow tie
        assert!(matches!(
            validate_polygon(&v(&[(0.0, 0.0), (2.0, 2.0), (2.0, 0.0), (0.0, 2.0)])),
            Err(PolygonError::SelfIntersecting { .. })
        ));
        // an L-shape (reflex vertex 3)
        assert_eq!(
            validate_polygon(&v(&[
                (0.0, 0.0),
                (2.0, 0.0),
                (2.0, 1.0),
                (1.0, 1.0),
                (1.0, 2.0),
                (0.0, 2.0)
            ])),
            Err(PolygonError::NonConvex { vertex: 3 })
        );
        // a pentagram: every turn agrees but the edges cross
        let star: Vec<(f64, f64)> = (0..5)
            .map(|k| {
                let a = std::f64::consts::PI * 2.0 * (2 * k) as f64 / 5.0;
                (a.cos(), a.sin())
            })
            .collect();
        assert!(matches!(
            validate_polygon(&v(&star)),
            Err(PolygonError::SelfIntersecting { .. })
        ));
    }
}
