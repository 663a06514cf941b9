//! The exact separation test of two tracks (method §9): on every interval between their merged
//! breakpoints the difference `Δp(t)` of two polynomial pieces is a polynomial, and
//! `q(t) = ‖Δp(t)‖²` has Bernstein coefficients of degree `2n` on the interval
//! (`spline::squared_norm`). The smallest coefficient is a lower bound of `q` on the
//! interval (Bernstein polynomials are non-negative and sum to one), the first and last are its
//! values at the ends, and de Casteljau's subdivision tightens the bound as the intervals shrink.
//! So the test never relies on samples: an interval is **clear** only when every coefficient is at
//! least `(D + slack)²`, and a **contact** is a time where a value is below `D²` — or an interval
//! narrower than [`SEPARATION_TIME`] that is neither (reported as a contact: not certified).

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use nalgebra::DVector;

use super::track::{Piece, Track};
use crate::cancel::{Cancel, Cancelled};
use crate::spline::{elevate, squared_norm, subdivide};
use crate::tolerance::{SEPARATION_REL, SEPARATION_TIME};

/// Why a separation test stopped before its answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Stop {
    #[error(transparent)]
    Cancelled(#[from] Cancelled),
    /// The test used its budget of subdivisions.
    #[error("the separation test used its budget of subdivisions")]
    OverBudget,
}

/// Subdivisions left to a computation, shared by every test it makes; polls the cancellation
/// token every [`POLL_SUBDIVISIONS`] of them.
#[derive(Debug)]
pub struct Work<'a> {
    left: u64,
    done: u64,
    cancel: &'a Cancel,
}

/// Subdivisions between two polls of the cancellation token.
pub const POLL_SUBDIVISIONS: u64 = 256;

impl<'a> Work<'a> {
    pub fn new(budget: u64, cancel: &'a Cancel) -> Work<'a> {
        Work {
            left: budget,
            done: 0,
            cancel,
        }
    }

    /// Subdivisions made so far.
    pub fn done(&self) -> u64 {
        self.done
    }

    fn step(&mut self) -> Result<(), Stop> {
        if self.left == 0 {
            return Err(Stop::OverBudget);
        }
        self.left -= 1;
        self.done += 1;
        if self.done.is_multiple_of(POLL_SUBDIVISIONS) {
            self.cancel.check()?;
        }
        Ok(())
    }
}

/// A time where two references come closer than the required distance (or where the test cannot
/// certify that they do not).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Shared-clock time (s); the test certified every earlier time of the tracks' common span.
    pub t: f64,
    /// `‖Δp(t)‖` (m).
    pub distance: f64,
}

/// The smallest distance of two tracks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Closest {
    /// The distance at `t` (m): the best point found.
    pub distance: f64,
    pub t: f64,
    /// A certified lower bound of `‖Δp‖` over the tracks' whole common span (m).
    pub lower_bound: f64,
}

/// `q = ‖Δp‖²` on `[a, b]` in Bernstein form (`b` infinite only for a constant `q`).
#[derive(Debug, Clone)]
struct Interval {
    a: f64,
    b: f64,
    q: DVector<f64>,
}

impl Interval {
    fn lower(&self) -> f64 {
        self.q.min()
    }

    fn first(&self) -> f64 {
        self.q[0]
    }

    fn last(&self) -> f64 {
        self.q[self.q.len() - 1]
    }

    fn narrow(&self) -> bool {
        self.q.len() == 1 || !self.b.is_finite() || self.b - self.a <= SEPARATION_TIME
    }

    fn halves(&self) -> (Interval, Interval) {
        let m = 0.5 * (self.a + self.b);
        let row = nalgebra::DMatrix::from_row_slice(1, self.q.len(), self.q.as_slice());
        let (l, r) = subdivide(&row, 0.5);
        (
            Interval {
                a: self.a,
                b: m,
                q: DVector::from_row_slice(l.as_slice()),
            },
            Interval {
                a: m,
                b: self.b,
                q: DVector::from_row_slice(r.as_slice()),
            },
        )
    }
}

/// The distance below which two positions are not told apart from `D`: [`SEPARATION_REL`] of
/// the tracks' coordinates' scale (at least 1 m), which bounds the rounding of their positions.
pub fn slack(x: &Track, y: &Track) -> f64 {
    let scale = x
        .pieces()
        .iter()
        .chain(y.pieces())
        .map(|p| p.points.amax())
        .fold(1.0, f64::max);
    SEPARATION_REL * scale
}

/// The squared distance between the bounding boxes of two pieces' control points: a lower
/// bound of `‖Δp‖²` while both are in force (each curve lies in the hull of its points).
fn box_gap2(a: &Piece, b: &Piece) -> f64 {
    let bounds = |p: &Piece, k: usize| {
        p.points
            .row(k)
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            })
    };
    (0..a.points.nrows().min(b.points.nrows()))
        .map(|k| {
            let ((a0, a1), (b0, b1)) = (bounds(a, k), bounds(b, k));
            let gap = (b0 - a1).max(a0 - b1).max(0.0);
            gap * gap
        })
        .sum()
}

/// The intervals between the merged breakpoints of the tracks' common span, in time order —
/// those whose pieces' bounding boxes come nearer than `√far`; and the smallest squared gap of
/// the boxes of those left out (infinite when none is).
fn intervals(x: &Track, y: &Track, far: f64) -> (Vec<Interval>, f64) {
    let (xs, ys) = (x.pieces(), y.pieces());
    let mut out = Vec::with_capacity(xs.len() + ys.len());
    let mut skipped = f64::INFINITY;
    let (mut i, mut j) = (0, 0);
    let mut t = x.start().max(y.start());
    let end = x.end().min(y.end());
    while i < xs.len() && j < ys.len() && t < end {
        let (px, py) = (&xs[i], &ys[j]);
        if px.t1 <= t {
            i += 1;
            continue;
        }
        if py.t1 <= t {
            j += 1;
            continue;
        }
        let next = px.t1.min(py.t1);
        let gap = if next > t { box_gap2(px, py) } else { 0.0 };
        if next > t && gap >= far {
            skipped = skipped.min(gap);
        } else if next > t {
            let (a, b) = if next.is_finite() {
                (px.on(t, next), py.on(t, next))
            } else {
                // both at rest for ever (only a piece at rest has an infinite end)
                (px.points.clone(), py.points.clone())
            };
            let n = (a.ncols() - 1).max(b.ncols() - 1);
            let delta = elevate(&a, n) - elevate(&b, n);
            out.push(Interval {
                a: t,
                b: next,
                q: squared_norm(&delta),
            });
        }
        t = next;
    }
    (out, skipped)
}

/// The first contact of `x` and `y` closer than `d` over their common span (see the module's
/// documentation), or `None`: the span is certified clear by `d` plus the [`slack`]. With
/// `earliest`, every time before the contact's is certified clear; without, the first value
/// found below `d²` ends the test.
pub fn first_contact(
    x: &Track,
    y: &Track,
    d: f64,
    earliest: bool,
    work: &mut Work<'_>,
) -> Result<Option<Contact>, Stop> {
    let clear = (d + slack(x, y)).powi(2);
    let below = d * d;
    // intervals whose boxes are that far apart are clear as they stand
    let (mut stack, _) = intervals(x, y, clear);
    stack.reverse();
    while let Some(iv) = stack.pop() {
        if iv.lower() >= clear {
            continue;
        }
        if iv.first() < below {
            return Ok(Some(contact(iv.a, iv.first())));
        }
        if iv.narrow() {
            return Ok(Some(contact(iv.a, iv.first())));
        }
        work.step()?;
        let (l, r) = iv.halves();
        if !earliest && l.last() < below {
            return Ok(Some(contact(l.b, l.last())));
        }
        stack.push(r);
        stack.push(l);
    }
    Ok(None)
}

fn contact(t: f64, q: f64) -> Contact {
    Contact {
        t,
        distance: q.max(0.0).sqrt(),
    }
}

/// An interval ordered by its lower bound, smallest first (for a max-heap).
struct ByLower(Interval);

impl PartialEq for ByLower {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for ByLower {}

impl PartialOrd for ByLower {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for ByLower {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .0
            .lower()
            .total_cmp(&self.0.lower())
            .then(other.0.a.total_cmp(&self.0.a))
    }
}

/// The smallest distance of `x` and `y` over their common span, by best-first subdivision: the
/// interval of the smallest lower bound is split until that bound is within the [`slack`] of the
/// best value found (or the budget is spent: the bound stays certified, only less tight).
pub fn closest(x: &Track, y: &Track, work: &mut Work<'_>) -> Result<Closest, Cancelled> {
    closest_within(x, y, f64::INFINITY, work)
}

/// As [`closest`], looking only where the tracks come nearer than `within` (m): farther, the
/// distance is not searched and `distance` may be infinite, while `lower_bound` stays certified
/// (at least `within` where nothing is nearer).
pub fn closest_within(
    x: &Track,
    y: &Track,
    within: f64,
    work: &mut Work<'_>,
) -> Result<Closest, Cancelled> {
    let tol = slack(x, y);
    let mut best = (f64::INFINITY, 0.0);
    let (ivs, skipped) = intervals(x, y, within * within);
    let mut floor = skipped;
    let mut heap = BinaryHeap::new();
    for iv in ivs {
        for (q, t) in [(iv.first(), iv.a), (iv.last(), iv.b)] {
            if q < best.0 && t.is_finite() {
                best = (q, t);
            }
        }
        heap.push(ByLower(iv));
    }
    let dist = |q: f64| q.max(0.0).sqrt();
    while let Some(ByLower(iv)) = heap.pop() {
        if dist(iv.lower()) >= dist(best.0) - tol {
            floor = floor.min(iv.lower());
            break;
        }
        if iv.narrow() {
            floor = floor.min(iv.lower());
            continue;
        }
        match work.step() {
            Ok(()) => {}
            Err(Stop::Cancelled(c)) => return Err(c),
            Err(Stop::OverBudget) => {
                floor = floor.min(iv.lower());
                break;
            }
        }
        let (l, r) = iv.halves();
        if l.last() < best.0 {
            best = (l.last(), l.b);
        }
        heap.push(ByLower(l));
        heap.push(ByLower(r));
    }
    // what is left in the heap has lower bounds at least the one the loop stopped at
    if let Some(ByLower(iv)) = heap.peek() {
        floor = floor.min(iv.lower());
    }
    let floor = floor.min(best.0);
    Ok(Closest {
        distance: dist(best.0),
        t: best.1,
        lower_bound: dist(floor),
    })
}

/// `‖x(t) − y(t)‖`, for tests and messages.
pub fn distance_at(x: &Track, y: &Track, t: f64) -> f64 {
    (x.at(t) - y.at(t)).norm()
}

/// The value at `s ∈ [0, 1]` of a scalar Bernstein polynomial (tests).
#[cfg(test)]
fn value(q: &DVector<f64>, s: f64) -> f64 {
    let row = nalgebra::DMatrix::from_row_slice(1, q.len(), q.as_slice());
    crate::spline::de_casteljau(&row, s)[0]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fleet::track::{Piece, Schedule};
    use crate::spline::Bezier;
    use nalgebra::DMatrix;

    fn cubic(p: [[f64; 2]; 4], t: f64) -> Bezier {
        let flat: Vec<f64> = p.iter().flatten().copied().collect();
        Bezier::new(DMatrix::from_column_slice(2, 4, &flat), t).unwrap()
    }

    fn straight(a: [f64; 2], b: [f64; 2], t: f64) -> Bezier {
        let at = |s: f64| [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])];
        cubic([a, at(1.0 / 3.0), at(2.0 / 3.0), b], t)
    }

    fn robot(segs: &[Bezier], delay: f64) -> Track {
        let durations: Vec<f64> = segs.iter().map(Bezier::duration).collect();
        let mut waits = vec![0.0; segs.len()];
        waits[0] = delay;
        Track::new(segs, &Schedule::from_waits(&waits, &durations))
    }

    #[test]
    fn the_squared_distance_of_an_interval_is_exact() {
        let x = robot(&[straight([0.0, 0.0], [4.0, 0.0], 4.0)], 0.5);
        let y = robot(
            &[cubic(
                [[4.0, 1.0], [3.0, -1.0], [1.0, 2.0], [0.0, 0.5]],
                3.0,
            )],
            0.0,
        );
        for iv in intervals(&x, &y, f64::INFINITY).0 {
            if !iv.b.is_finite() {
                continue;
            }
            for k in 0..=10 {
                let s = k as f64 / 10.0;
                let t = iv.a + s * (iv.b - iv.a);
                let direct = distance_at(&x, &y, t).powi(2);
                assert!((value(&iv.q, s) - direct).abs() < 1e-12, "{t}");
            }
        }
    }

    /// Two robots cross at right angles at 10 m/s and meet at t = 5.05, between two samples 0.1 s
    /// apart: sampled, the smallest distance seen is 0.71 m, far above the 0.3 m required (they
    /// are closer than that only for 0.042 s), but the exact test finds the contact.
    #[test]
    fn a_near_miss_between_samples_is_found() {
        // x along y = 0, y along x = 5.05, both at (5.05, 0) at t = 5.05
        let x = robot(&[straight([-45.45, 0.0], [54.55, 0.0], 10.0)], 0.0);
        let y = robot(&[straight([5.05, -50.5], [5.05, 49.5], 10.0)], 0.0);
        let d = 0.3;
        let sampled = (0..=200)
            .map(|k| distance_at(&x, &y, 0.1 * k as f64))
            .fold(f64::INFINITY, f64::min);
        assert!(sampled > d, "sampling at 0.1 s sees {sampled} m");
        let cancel = Cancel::never();
        let mut work = Work::new(100_000, &cancel);
        // the earliest contact: where the distance falls to d, at 5.05 − 0.3/(10√2) s
        let c = first_contact(&x, &y, d, true, &mut work).unwrap().unwrap();
        let begins = 5.05 - d / (10.0 * 2f64.sqrt());
        assert!(
            (c.t - begins).abs() < 1e-6 && (c.distance - d).abs() < 1e-5,
            "{c:?}"
        );
        // any contact: a value below d inside the encounter
        let c = first_contact(&x, &y, d, false, &mut work).unwrap().unwrap();
        assert!(c.distance < d && (c.t - 5.05).abs() < 0.03, "{c:?}");
        let near = closest(&x, &y, &mut work).unwrap();
        assert!(
            near.distance < 1e-6 && (near.t - 5.05).abs() < 1e-6,
            "{near:?}"
        );
        assert!(near.lower_bound <= near.distance);
    }

    /// On random pairs of cubic tracks with random delays, the exact test agrees with a dense
    /// independent check: a contact it reports is real, and a pair it certifies clear never comes
    /// closer than `d` at 10⁵ samples; its lower bound is never above the dense minimum.
    #[test]
    fn agrees_with_a_dense_check_on_random_pairs() {
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut rand = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let cancel = Cancel::never();
        let (mut clear, mut contacts) = (0, 0);
        for _ in 0..60 {
            let p: Vec<[f64; 2]> = (0..8).map(|_| [10.0 * rand(), 10.0 * rand()]).collect();
            let x = robot(
                &[cubic([p[0], p[1], p[2], p[3]], 2.0 + 8.0 * rand())],
                3.0 * rand(),
            );
            let y = robot(
                &[cubic([p[4], p[5], p[6], p[7]], 2.0 + 8.0 * rand())],
                3.0 * rand(),
            );
            let end = x.settled().max(y.settled());
            let dense = (0..=100_000)
                .map(|k| distance_at(&x, &y, end * k as f64 / 100_000.0))
                .fold(f64::INFINITY, f64::min);
            let d = 0.5 + 2.0 * rand();
            let mut work = Work::new(1_000_000, &cancel);
            match first_contact(&x, &y, d, true, &mut work).unwrap() {
                None => {
                    clear += 1;
                    assert!(dense >= d, "certified clear but {dense} < {d}");
                }
                Some(c) => {
                    contacts += 1;
                    let at = distance_at(&x, &y, c.t);
                    // a contact is a value below d, or a piece too narrow to tell within the slack
                    assert!(at < d + 1e-6, "{c:?} {at}");
                    assert!(dense < d + 1e-6);
                }
            }
            let near = closest(&x, &y, &mut work).unwrap();
            assert!(near.lower_bound <= dense + 1e-9, "{near:?} {dense}");
            assert!(near.distance <= dense + 1e-6, "{near:?} {dense}");
            assert!((distance_at(&x, &y, near.t) - near.distance).abs() < 1e-9);
        }
        assert!(
            clear > 5 && contacts > 5,
            "{clear} clear, {contacts} contacts"
        );
    }

    #[test]
    fn a_budget_and_a_cancelled_token_stop_the_test() {
        let x = robot(&[straight([0.0, 0.0], [10.0, 0.0], 10.0)], 0.0);
        let y = robot(&[straight([5.05, -5.05], [5.05, 4.95], 10.0)], 0.0);
        let cancel = Cancel::never();
        let mut work = Work::new(3, &cancel);
        assert_eq!(
            first_contact(&x, &y, 0.3, true, &mut work),
            Err(Stop::OverBudget)
        );
        let gone = Cancel::new(None);
        gone.cancel();
        let mut work = Work::new(u64::MAX, &gone);
        let far = Track::of(vec![Piece::rest(
            &DVector::from_vec(vec![100.0, 100.0]),
            0.0,
            f64::INFINITY,
        )]);
        // a clear answer needs no subdivision; a contact search polls the token
        assert_eq!(first_contact(&x, &far, 0.3, true, &mut work), Ok(None));
        let mut hits = 0;
        for _ in 0..POLL_SUBDIVISIONS {
            if first_contact(&x, &y, 0.3, true, &mut work).is_err() {
                hits += 1;
                break;
            }
        }
        assert_eq!(hits, 1);
    }
}
