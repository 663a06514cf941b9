//! Obstacles that touch or overlap, merged: a map whose holes touch or overlap each other or
//! their boundary (shelving racks against each other or against a wall) describes a valid free
//! space all the same — the boundary's area less the union of the holes — and is validated as that.
//!
//! The union and difference are geo's boolean operations (i_overlay: exact integer arithmetic on
//! the coordinates snapped to a grid of about 2⁻³⁰ of the map's extent). Only the polygons whose
//! rings touch are rebuilt, and of those only the rings that took part in a merge change: a ring
//! that comes out of the union as it went in is kept as given, bit for bit.

use geo::{Area, BooleanOps, BoundingRect, Intersects};

use super::convex::{signed_area, P2};
use super::map::{FreeSpace, Location, MapDefect};
use crate::cancel::{Cancel, Cancelled};
use crate::tolerance::MAP_REL;

/// A map merged into a free space and the merges made, or the defects that refuse it.
pub type MergeResult = Result<(FreeSpace, Vec<Merge>), Vec<MapDefect>>;

/// What a merge made of a polygon's rings (indices into the polygon's ring list as given: 0 is
/// the boundary, `k ≥ 1` hole `k − 1`).
#[derive(Debug, Clone, PartialEq)]
pub struct Merge {
    /// The polygon, as given.
    pub polygon: usize,
    /// The rings merged, as given, sorted (0, the boundary, first when `into` is the boundary).
    pub rings: Vec<usize>,
    pub into: MergeInto,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MergeInto {
    /// Holes that touch or overlap the boundary became part of it (the free space's outline).
    Boundary,
    /// Holes that touch or overlap each other became one hole.
    Hole,
}

/// A defect that merging removes: two rings of one polygon that touch or cross, or a hole inside
/// another hole of its polygon.
fn mergeable(d: &MapDefect) -> Option<usize> {
    match d {
        MapDefect::RingsIntersect { a, b, .. } if a.polygon == b.polygon => Some(a.polygon),
        MapDefect::Nested { ring, within } if ring.is_hole() && within.is_hole() => {
            (ring.polygon == within.polygon).then_some(ring.polygon)
        }
        _ => None,
    }
}

impl FreeSpace {
    /// As [`FreeSpace::new`], but holes that touch or overlap each other or their polygon's
    /// boundary are merged first (and listed); every other defect is refused as by `new`, with
    /// indices into `polygons` as given. A merge that does not make the map valid (rings that come
    /// closer than the tolerance without touching) is refused with the defects of the map as given.
    pub fn merging(polygons: Vec<Vec<Vec<P2>>>) -> Result<(FreeSpace, Vec<Merge>), Vec<MapDefect>> {
        // `Cancel::never` does not fire: the outer error is not reached
        FreeSpace::merging_polled(polygons, &Cancel::never()).unwrap_or_else(|_| Err(Vec::new()))
    }

    /// As [`FreeSpace::merging`], polling `cancel` before each validation of the map and before
    /// each polygon's union (a grid's traced free space can have many thousand rings).
    pub fn merging_polled(
        polygons: Vec<Vec<Vec<P2>>>,
        cancel: &Cancel,
    ) -> Result<MergeResult, Cancelled> {
        cancel.check()?;
        let first = match FreeSpace::new(polygons.clone()) {
            Ok(f) => return Ok(Ok((f, Vec::new()))),
            Err(defects) => defects,
        };
        let mut todo: Vec<usize> = Vec::with_capacity(first.len());
        for d in &first {
            match mergeable(d) {
                Some(p) => todo.push(p),
                None => return Ok(Err(first)),
            }
        }
        // the defects of one validation are capped: polygons are merged until none is left
        let mut merged_polygons: Vec<Option<Vec<Vec<Vec<P2>>>>> = vec![None; polygons.len()];
        let mut merges = Vec::new();
        loop {
            todo.sort_unstable();
            todo.dedup();
            for &p in &todo {
                if merged_polygons[p].is_some() {
                    // merged already, and still touching: refuse the map as given
                    return Ok(Err(first));
                }
                cancel.check()?;
                let (pieces, m) = merge_polygon(p, &polygons[p]);
                merged_polygons[p] = Some(pieces);
                merges.extend(m);
            }
            let rebuilt: Vec<Vec<Vec<P2>>> = polygons
                .iter()
                .zip(&merged_polygons)
                .flat_map(|(given, merged)| match merged {
                    Some(pieces) => pieces.clone(),
                    None => vec![given.clone()],
                })
                .collect();
            cancel.check()?;
            match FreeSpace::new(rebuilt) {
                Ok(f) => {
                    merges.sort_by(|a, b| (a.polygon, &a.rings).cmp(&(b.polygon, &b.rings)));
                    return Ok(Ok((f, merges)));
                }
                Err(defects) => {
                    // the indices of a rebuilt map are not those given: map polygons back
                    let back = back_indices(&polygons, &merged_polygons);
                    todo.clear();
                    for d in &defects {
                        match mergeable(d) {
                            Some(p) if merged_polygons[back[p]].is_none() => todo.push(back[p]),
                            _ => return Ok(Err(first)),
                        }
                    }
                }
            }
        }
    }
}

/// Sides of the polygon that stands for a disc in [`FreeSpace::without_discs`].
pub const DISC_SIDES: usize = 16;

/// The circumradius of that polygon over the disc's radius: `1 / cos(π / DISC_SIDES)`.
pub fn disc_cover() -> f64 {
    1.0 / (std::f64::consts::PI / DISC_SIDES as f64).cos()
}

impl FreeSpace {
    /// The free space less the discs `(centre, radius)` (world coordinates): each disc becomes a
    /// hole of the polygon that holds its centre, the regular [`DISC_SIDES`]-gon circumscribed
    /// about it (so it covers the disc), merged as [`FreeSpace::merging`] merges touching holes: a
    /// disc across an aisle cuts the polygon in two. Discs whose centres lie outside the free
    /// space are skipped. Errors as [`FreeSpace::merging`].
    pub fn without_discs(&self, discs: &[(P2, f64)]) -> Result<FreeSpace, Vec<MapDefect>> {
        let origin = self.origin();
        let mut polygons: Vec<Vec<Vec<P2>>> = self
            .polygons()
            .iter()
            .map(|rs| {
                rs.iter()
                    .map(|r| r.iter().map(|p| p + origin).collect())
                    .collect()
            })
            .collect();
        let outer = disc_cover();
        for &(c, r) in discs {
            let Location::Free { polygon } = self.locate(&c) else {
                continue;
            };
            let gon: Vec<P2> = (0..DISC_SIDES)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / DISC_SIDES as f64;
                    c + P2::new(a.cos(), a.sin()) * (r * outer)
                })
                .collect();
            polygons[polygon].push(gon);
        }
        FreeSpace::merging(polygons).map(|(f, _)| f)
    }
}

/// For each polygon of the rebuilt map, the polygon given that it came from.
fn back_indices(given: &[Vec<Vec<P2>>], merged: &[Option<Vec<Vec<Vec<P2>>>>]) -> Vec<usize> {
    given
        .iter()
        .zip(merged)
        .enumerate()
        .flat_map(|(p, (_, m))| std::iter::repeat_n(p, m.as_ref().map_or(1, Vec::len)))
        .collect()
}

fn to_ring(pts: &[P2], ccw: bool) -> geo::LineString<f64> {
    let mut v: Vec<(f64, f64)> = pts.iter().map(|p| (p.x, p.y)).collect();
    if (signed_area(pts) > 0.0) != ccw {
        v.reverse();
    }
    geo::LineString::from(v)
}

fn from_ring(ls: &geo::LineString<f64>) -> Vec<P2> {
    let mut pts: Vec<P2> = ls.0.iter().map(|c| P2::new(c.x, c.y)).collect();
    if pts.len() > 1 && pts.first() == pts.last() {
        pts.pop();
    }
    pts
}

/// A ring as given whose union came out the same (box and area equal within the tolerance):
/// kept as given.
fn same_ring(given: &[P2], out: &geo::LineString<f64>, tol: f64) -> bool {
    let g = geo::Polygon::new(to_ring(given, true), vec![]);
    let o = geo::Polygon::new(out.clone(), vec![]);
    let (Some(a), Some(b)) = (g.bounding_rect(), o.bounding_rect()) else {
        return false;
    };
    let close =
        |u: geo::Coord<f64>, v: geo::Coord<f64>| (u.x - v.x).abs().max((u.y - v.y).abs()) <= tol;
    close(a.min(), b.min())
        && close(a.max(), b.max())
        && (g.unsigned_area() - o.unsigned_area()).abs() <= tol * (a.width() + a.height())
}

/// One polygon's free space, its boundary less the union of its holes, as polygons (boundary
/// first, then holes), and the merges that made it.
fn merge_polygon(p: usize, rings: &[Vec<P2>]) -> (Vec<Vec<Vec<P2>>>, Vec<Merge>) {
    let all: Vec<P2> = rings.iter().flatten().copied().collect();
    let (lo, hi) = super::convex::bbox(&all);
    let tol = MAP_REL * (hi - lo).norm() * 16.0;
    let boundary = geo::Polygon::new(to_ring(&rings[0], true), vec![]);
    let holes: Vec<geo::Polygon<f64>> = rings[1..]
        .iter()
        .map(|h| geo::Polygon::new(to_ring(h, true), vec![]))
        .collect();
    // the holes' boxes, to find the holes an output ring came from without testing every pair
    let boxes = rstar::RTree::bulk_load(
        holes
            .iter()
            .enumerate()
            .filter_map(|(h, poly)| {
                let r = poly.bounding_rect()?;
                Some(rstar::primitives::GeomWithData::new(
                    rstar::primitives::Rectangle::from_corners(
                        [r.min().x, r.min().y],
                        [r.max().x, r.max().y],
                    ),
                    h,
                ))
            })
            .collect(),
    );
    let blobs = geo::unary_union(&holes);
    let free = boundary.difference(&blobs);
    let mut out = Vec::with_capacity(free.0.len());
    let mut merges = Vec::new();
    let mut absorbed = vec![false; holes.len()];
    let boundary_kept = free.0.len() == 1 && same_ring(&rings[0], free.0[0].exterior(), tol);
    for piece in &free.0 {
        let mut rs = vec![if boundary_kept {
            rings[0].clone()
        } else {
            from_ring(piece.exterior())
        }];
        for interior in piece.interiors() {
            let hole = geo::Polygon::new(interior.clone(), vec![]);
            // (a ring always has a box; without one, no hole is named as its source)
            let mut contributors: Vec<usize> = hole
                .bounding_rect()
                .map(|r| {
                    let envelope = rstar::AABB::from_corners(
                        [r.min().x - tol, r.min().y - tol],
                        [r.max().x + tol, r.max().y + tol],
                    );
                    boxes
                        .locate_in_envelope_intersecting(&envelope)
                        .map(|b| b.data)
                        .filter(|&h| holes[h].intersects(&hole))
                        .collect()
                })
                .unwrap_or_default();
            contributors.sort_unstable();
            for &h in &contributors {
                absorbed[h] = true;
            }
            match contributors.as_slice() {
                [h] if same_ring(&rings[h + 1], interior, tol) => rs.push(rings[h + 1].clone()),
                _ => {
                    if contributors.len() > 1 {
                        merges.push(Merge {
                            polygon: p,
                            rings: contributors.iter().map(|h| h + 1).collect(),
                            into: MergeInto::Hole,
                        });
                    }
                    rs.push(from_ring(interior));
                }
            }
        }
        out.push(rs);
    }
    let into_boundary: Vec<usize> = (0..holes.len())
        .filter(|&h| !absorbed[h])
        .map(|h| h + 1)
        .collect();
    if !into_boundary.is_empty() {
        merges.push(Merge {
            polygon: p,
            rings: std::iter::once(0).chain(into_boundary).collect(),
            into: MergeInto::Boundary,
        });
    }
    (out, merges)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<P2> {
        vec![
            P2::new(x0, y0),
            P2::new(x1, y0),
            P2::new(x1, y1),
            P2::new(x0, y1),
        ]
    }

    #[test]
    fn valid_maps_are_kept_as_given() {
        let rings = vec![rect(0.0, 0.0, 10.0, 4.0), rect(4.0, 1.5, 6.0, 2.5)];
        let (f, merges) = FreeSpace::merging(vec![rings.clone()]).unwrap();
        assert!(merges.is_empty());
        assert_eq!(f, FreeSpace::new(vec![rings]).unwrap());
    }

    #[test]
    fn racks_touching_each_other_become_one_hole_and_others_stay_as_given() {
        let rings = vec![
            rect(0.0, 0.0, 10.0, 10.0),
            rect(2.0, 2.0, 4.0, 3.0),
            rect(4.0, 2.0, 6.0, 3.0), // shares an edge with the first
            rect(3.0, 2.5, 5.0, 4.0), // overlaps both
            rect(7.0, 7.0, 8.0, 8.0), // alone
        ];
        let (f, merges) = FreeSpace::merging(vec![rings.clone()]).unwrap();
        assert_eq!(
            merges,
            vec![Merge {
                polygon: 0,
                rings: vec![1, 2, 3],
                into: MergeInto::Hole
            }]
        );
        let union = 2.0 + 2.0 + 3.0 - 0.5 - 0.5;
        assert!(
            (f.area() - (100.0 - union - 1.0)).abs() < 1e-9,
            "{}",
            f.area()
        );
        assert_eq!(f.polygons()[0].len(), 3);
        // the lone rack is kept bit for bit (in local coordinates, clockwise)
        let o = f.origin();
        let lone: Vec<P2> = f.polygons()[0]
            .iter()
            .find(|r| r.len() == 4 && (r[0] + o).x >= 7.0)
            .unwrap()
            .iter()
            .map(|p| p + o)
            .collect();
        for v in &rings[4] {
            assert!(lone.iter().any(|w| w == v), "{v} moved");
        }
    }

    #[test]
    fn racks_against_the_wall_become_part_of_the_boundary() {
        let rings = vec![
            rect(0.0, 0.0, 10.0, 4.0),
            rect(0.0, 1.0, 2.0, 2.0),  // against the left wall
            rect(9.0, 3.0, 11.0, 5.0), // across the top-right corner
            rect(5.0, 1.0, 6.0, 2.0),  // alone
        ];
        let (f, merges) = FreeSpace::merging(vec![rings]).unwrap();
        assert_eq!(
            merges,
            vec![Merge {
                polygon: 0,
                rings: vec![0, 1, 2],
                into: MergeInto::Boundary
            }]
        );
        assert!((f.area() - (40.0 - 2.0 - 1.0 - 1.0)).abs() < 1e-9);
    }

    #[test]
    fn a_thousand_racks_back_to_back_are_merged_in_pairs() {
        let mut rings = vec![rect(0.0, 0.0, 200.0, 110.0)];
        for i in 0..25 {
            for j in 0..20 {
                let (x, y) = (2.0 + 8.0 * i as f64, 2.0 + 5.0 * j as f64);
                rings.push(rect(x, y, x + 1.0, y + 3.0));
                rings.push(rect(x + 1.0, y, x + 2.0, y + 3.0));
            }
        }
        let (f, merges) = FreeSpace::merging(vec![rings]).unwrap();
        assert_eq!(merges.len(), 500);
        assert!(merges.iter().all(|m| m.into == MergeInto::Hole
            && m.rings.len() == 2
            && m.rings[1] == m.rings[0] + 1));
        assert_eq!(f.polygons()[0].len(), 501);
        assert!((f.area() - (200.0 * 110.0 - 1000.0 * 3.0)).abs() < 1e-6);
    }

    #[test]
    fn crossing_boundaries_are_still_refused() {
        let bow = vec![vec![
            P2::new(0.0, 0.0),
            P2::new(3.0, 3.0),
            P2::new(3.0, 0.0),
            P2::new(0.0, 1.0),
        ]];
        assert!(matches!(
            FreeSpace::merging(vec![bow]).unwrap_err()[0],
            MapDefect::SelfIntersecting { .. }
        ));
        // two polygons that overlap are not obstacles to merge
        let a = vec![rect(0.0, 0.0, 2.0, 2.0)];
        let b = vec![rect(1.0, 1.0, 3.0, 3.0)];
        assert!(FreeSpace::merging(vec![a, b]).is_err());
    }
}
