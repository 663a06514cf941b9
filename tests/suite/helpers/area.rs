//! The area of a union of convex polygons, computed independently of the library: in vertical slabs
//! between all vertex abscissae and edge crossings the union's height is linear in x, so the
//! midpoint rule is exact on each slab.

type Pt = [f64; 2];

fn crossing_x(a: Pt, b: Pt, c: Pt, d: Pt) -> Option<f64> {
    let cross = |o: Pt, p: Pt, q: Pt| (p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0]);
    let (d1, d2) = (cross(c, d, a), cross(c, d, b));
    let (d3, d4) = (cross(a, b, c), cross(a, b, d));
    if (d1 > 0.0) != (d2 > 0.0) && (d3 > 0.0) != (d4 > 0.0) && d1 != d2 {
        let t = d1 / (d1 - d2);
        Some(a[0] + t * (b[0] - a[0]))
    } else {
        None
    }
}

/// `[y_lo, y_hi]` of a convex polygon on the vertical line at `x`, if it meets it.
fn section(poly: &[Pt], x: f64) -> Option<(f64, f64)> {
    let n = poly.len();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a[0] <= x && x <= b[0]) || (b[0] <= x && x <= a[0]) {
            if a[0] == b[0] {
                lo = lo.min(a[1].min(b[1]));
                hi = hi.max(a[1].max(b[1]));
            } else {
                let y = a[1] + (x - a[0]) / (b[0] - a[0]) * (b[1] - a[1]);
                lo = lo.min(y);
                hi = hi.max(y);
            }
        }
    }
    (hi > lo).then_some((lo, hi))
}

pub fn union_area(polys: &[Vec<Pt>]) -> f64 {
    let mut xs: Vec<f64> = polys.iter().flatten().map(|p| p[0]).collect();
    let edges: Vec<(Pt, Pt)> = polys
        .iter()
        .flat_map(|p| (0..p.len()).map(move |i| (p[i], p[(i + 1) % p.len()])))
        .collect();
    for i in 0..edges.len() {
        for j in i + 1..edges.len() {
            if let Some(x) = crossing_x(edges[i].0, edges[i].1, edges[j].0, edges[j].1) {
                xs.push(x);
            }
        }
    }
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    let mut area = 0.0;
    for w in xs.windows(2) {
        let (x0, x1) = (w[0], w[1]);
        if x1 <= x0 {
            continue;
        }
        let xm = 0.5 * (x0 + x1);
        let mut ivs: Vec<(f64, f64)> = polys.iter().filter_map(|p| section(p, xm)).collect();
        ivs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut len = 0.0;
        let mut cur: Option<(f64, f64)> = None;
        for (lo, hi) in ivs {
            match cur {
                Some((clo, chi)) if lo <= chi => cur = Some((clo, chi.max(hi))),
                Some((clo, chi)) => {
                    len += chi - clo;
                    cur = Some((lo, hi));
                }
                None => cur = Some((lo, hi)),
            }
        }
        if let Some((clo, chi)) = cur {
            len += chi - clo;
        }
        area += len * (x1 - x0);
    }
    area
}
