//! Safe interval path planning (Phillips & Likhachev) for one robot on the fleet's roadmap, among
//! the robots planned before it (method §9).
//!
//! Every move of every robot is a straight segment of the roadmap run from rest to rest with the
//! profile [`PROFILE`] (a quintic Bézier whose position along the segment only grows), and every
//! wait is a rest. So the times at which another robot's piece comes within the required distance
//! `D` of a node are one interval per piece, found exactly from the segment and the profile's
//! inverse (rounded outwards); and a move of this robot meets another's piece only while it is
//! inside that piece's *capsule* (the points within `D` of its segment) during the piece — an
//! interval of departures per piece, again exact up to the outward rounding. The node's **safe
//! intervals** are the complement of its unsafe times; a search state is a node and one of its safe
//! intervals, reached at the earliest time found (A* on that time, with the shortest travel time
//! alone as heuristic). Waiting is allowed wherever a robot can stand — at every node, for as long
//! as its interval lasts — and the goal must be reached in its last interval, which never ends
//! (the robot parks there for ever).
//!
//! The test is conservative (a piece occupies its whole capsule for its whole duration), so a path
//! found is separated; the exact test of `separation` judges it all the same.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};

use crate::cancel::{Cancel, Cancelled};
use crate::geometry::P2;

use super::roadmap::{Edge, Roadmap};

/// The position along a move, from 0 to 1, as the control values of a quintic Bézier in the
/// move's own time: at rest at both ends (so moves and waits join C¹), never going back.
pub const PROFILE: [f64; 6] = [0.0, 0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0, 1.0];
/// The largest speed of [`PROFILE`]'s derivative control points, over `length / duration`: a move
/// of `L` in `T` has every velocity control point at most `HULL_SPEED · L / T`.
pub const HULL_SPEED: f64 = 5.0 / 3.0;
/// Samples of the profile's inverse.
const TABLE: usize = 2048;
/// States expanded between two polls of the cancellation token.
const POLL_STATES: u64 = 256;

/// [`PROFILE`] tabulated at `k / TABLE`, to invert it with outward rounding.
#[derive(Debug, Clone)]
pub struct Profile {
    table: Vec<f64>,
}

impl Default for Profile {
    fn default() -> Self {
        Profile::new()
    }
}

impl Profile {
    pub fn new() -> Profile {
        Profile {
            table: (0..=TABLE)
                .map(|k| profile_at(k as f64 / TABLE as f64))
                .collect(),
        }
    }

    /// A time fraction at or before the one where the position reaches `lambda`.
    fn before(&self, lambda: f64) -> f64 {
        // the last k with table[k] ≤ λ
        let k = self.table.partition_point(|&s| s <= lambda);
        (k.saturating_sub(1)) as f64 / TABLE as f64
    }

    /// A time fraction at or after the one where the position reaches `lambda`.
    fn after(&self, lambda: f64) -> f64 {
        // the first k with table[k] ≥ λ
        let k = self.table.partition_point(|&s| s < lambda);
        (k.min(TABLE)) as f64 / TABLE as f64
    }
}

/// The value of [`PROFILE`] at `s ∈ [0, 1]`.
pub fn profile_at(s: f64) -> f64 {
    let n = PROFILE.len() - 1;
    let mut b = PROFILE;
    for r in 1..=n {
        for i in 0..=n - r {
            b[i] = b[i] * (1.0 - s) + b[i + 1] * s;
        }
    }
    b[0]
}

/// A piece of a robot planned before: from `a` to `b` (equal: at rest) over `[t0, t1]`
/// (`t1` infinite only at rest), keeping `reach` about its reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Busy {
    pub a: P2,
    pub b: P2,
    pub t0: f64,
    pub t1: f64,
    pub reach: f64,
    pub rest: bool,
    /// The robot it belongs to.
    pub owner: usize,
}

/// The pieces of the robots planned so far, bucketed by the squares their capsules meet.
#[derive(Debug, Clone)]
pub struct Occupancy {
    pieces: Vec<Busy>,
    /// Whether a piece is in force (pieces of robots not planned yet can be switched off).
    live: Vec<bool>,
    size: f64,
    /// The largest reach of a robot that will query (the capsules' inflation).
    pad: f64,
    buckets: HashMap<(i64, i64), Vec<usize>>,
}

impl Occupancy {
    /// Buckets of side `size`; queries by robots of reach at most `pad`.
    pub fn new(size: f64, pad: f64) -> Occupancy {
        Occupancy {
            pieces: Vec::new(),
            live: Vec::new(),
            size,
            pad,
            buckets: HashMap::new(),
        }
    }

    fn key(&self, x: f64, y: f64) -> (i64, i64) {
        (
            (x / self.size).floor() as i64,
            (y / self.size).floor() as i64,
        )
    }

    /// Adds `piece`; its index.
    pub fn add(&mut self, piece: Busy) -> usize {
        let i = self.pieces.len();
        let r = piece.reach + self.pad;
        let (x0, y0) = self.key(piece.a.x.min(piece.b.x) - r, piece.a.y.min(piece.b.y) - r);
        let (x1, y1) = self.key(piece.a.x.max(piece.b.x) + r, piece.a.y.max(piece.b.y) + r);
        for x in x0..=x1 {
            for y in y0..=y1 {
                self.buckets.entry((x, y)).or_default().push(i);
            }
        }
        self.pieces.push(piece);
        self.live.push(true);
        i
    }

    pub fn set_live(&mut self, i: usize, live: bool) {
        if let Some(l) = self.live.get_mut(i) {
            *l = live;
        }
    }

    /// The owners of live pieces that come within `reach` (plus their own) of `p`, each once.
    pub fn owners_near(&self, p: &P2, reach: f64) -> Vec<usize> {
        let r = self.pad + reach;
        let mut seen = vec![0; self.pieces.len()];
        let mut owners: Vec<usize> = self
            .near(
                P2::new(p.x - r, p.y - r),
                P2::new(p.x + r, p.y + r),
                &mut seen,
                1,
            )
            .into_iter()
            .map(|i| &self.pieces[i])
            .filter(|b| {
                let d = b.b - b.a;
                disc_span(&b.a, &d, p, b.reach + reach).is_some()
            })
            .map(|b| b.owner)
            .collect();
        owners.sort_unstable();
        owners.dedup();
        owners
    }

    /// Live pieces whose capsule may come near the box `[lo, hi]`, each once.
    fn near(&self, lo: P2, hi: P2, seen: &mut Vec<u32>, stamp: u32) -> Vec<usize> {
        if seen.len() < self.pieces.len() {
            seen.resize(self.pieces.len(), 0);
        }
        let (x0, y0) = self.key(lo.x, lo.y);
        let (x1, y1) = self.key(hi.x, hi.y);
        let mut out = Vec::new();
        for x in x0..=x1 {
            for y in y0..=y1 {
                if let Some(list) = self.buckets.get(&(x, y)) {
                    for &i in list {
                        if self.live[i] && seen[i] != stamp {
                            seen[i] = stamp;
                            out.push(i);
                        }
                    }
                }
            }
        }
        out
    }
}

/// `[lo, hi]` of `λ ∈ [0, 1]` where `|a + λ d − q| ≤ r` (a quadratic), if any.
fn disc_span(a: &P2, d: &P2, q: &P2, r: f64) -> Option<(f64, f64)> {
    let f = a - q;
    let aa = d.norm_squared();
    let c = f.norm_squared() - r * r;
    if aa <= 0.0 {
        return (c <= 0.0).then_some((0.0, 1.0));
    }
    let b = 2.0 * d.dot(&f);
    let disc = b * b - 4.0 * aa * c;
    if disc < 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    let (l0, l1) = ((-b - sq) / (2.0 * aa), (-b + sq) / (2.0 * aa));
    clip01(l0, l1)
}

fn clip01(l0: f64, l1: f64) -> Option<(f64, f64)> {
    let (l0, l1) = (l0.max(0.0), l1.min(1.0));
    (l0 <= l1).then_some((l0, l1))
}

/// `[lo, hi]` of `λ ∈ [0, 1]` where `u + λ (v − u)` lies within `r` of the segment `[a, b]`.
fn capsule_span(u: &P2, v: &P2, a: &P2, b: &P2, r: f64) -> Option<(f64, f64)> {
    let d = v - u;
    let mut span: Option<(f64, f64)> = None;
    let mut join = |s: Option<(f64, f64)>| {
        if let Some((l0, l1)) = s {
            span = Some(span.map_or((l0, l1), |(a0, a1)| (a0.min(l0), a1.max(l1))));
        }
    };
    join(disc_span(u, &d, a, r));
    let e = b - a;
    let len2 = e.norm_squared();
    if len2 > 0.0 {
        join(disc_span(u, &d, b, r));
        // the band: 0 ≤ (x − a)·e ≤ |e|², |(x − a)·n| ≤ r, each linear in λ
        let n = P2::new(-e.y, e.x) / len2.sqrt();
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        let f = u - a;
        for (c0, c1, min, max) in [
            (f.dot(&e), d.dot(&e), 0.0, len2),
            (f.dot(&n), d.dot(&n), -r, r),
        ] {
            // min ≤ c0 + λ c1 ≤ max
            if c1.abs() <= 1e-300 {
                if c0 < min || c0 > max {
                    lo = 1.0;
                    hi = 0.0;
                }
                continue;
            }
            let (x, y) = ((min - c0) / c1, (max - c0) / c1);
            lo = lo.max(x.min(y));
            hi = hi.min(x.max(y));
        }
        if lo <= hi {
            join(Some((lo, hi)));
        }
    }
    span
}

/// Merges intervals into sorted, disjoint ones.
fn merge(mut v: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(v.len());
    for (a, b) in v {
        match out.last_mut() {
            Some(last) if a <= last.1 => last.1 = last.1.max(b),
            _ => out.push((a, b)),
        }
    }
    out
}

/// The complement in `[0, ∞)` of sorted disjoint intervals.
fn complement(busy: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut t = 0.0f64;
    for &(a, b) in busy {
        if a > t {
            out.push((t, a));
        }
        t = t.max(b);
    }
    if t.is_finite() {
        out.push((t, f64::INFINITY));
    }
    out
}

/// One robot's search problem.
pub struct Query<'a> {
    pub map: &'a Roadmap,
    /// The pieces to keep clear of (the robots planned before, and those waiting at their starts).
    pub occupancy: &'a [&'a Occupancy],
    pub profile: &'a Profile,
    /// The robot's start and goal, and their edges to the roadmap.
    pub start: P2,
    pub goal: P2,
    pub start_edges: &'a [Edge],
    pub goal_edges: &'a [Edge],
    /// This robot's reach; the distance kept from another piece is both reaches plus `slack`.
    pub reach: f64,
    pub slack: f64,
    /// The duration of a move of `length`.
    pub duration: &'a dyn Fn(f64) -> f64,
    /// The robot leaves its start no earlier than this (s; a delay the planner imposes so that
    /// a robot after it can get out of its way first).
    pub earliest_departure: f64,
    pub max_states: u64,
}

/// A path on the shared clock: the points visited, and per move its cell, departure and duration.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    pub points: Vec<P2>,
    /// Per move: the free-space cell it runs in, its departure time and its duration.
    pub moves: Vec<(usize, f64, f64)>,
}

impl Path {
    /// When the robot reaches its goal.
    pub fn arrival(&self) -> f64 {
        self.moves.last().map_or(0.0, |&(_, t, d)| t + d)
    }
}

/// Why no path was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoPath {
    /// Every state was explored: no path exists on the roadmap among the robots before.
    Exhausted,
    /// More states than the search's budget.
    OverBudget,
}

#[derive(Debug, Clone, Copy)]
struct State {
    node: usize,
    interval: usize,
    arrive: f64,
    /// The state it came from, the departure from there and the move's duration and cell.
    parent: Option<(usize, f64, f64, usize)>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Open {
    f: f64,
    g: f64,
    state: usize,
}

impl Eq for Open {}

impl Ord for Open {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .f
            .total_cmp(&self.f)
            .then_with(|| self.g.total_cmp(&other.g))
            .then_with(|| other.state.cmp(&self.state))
    }
}

impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// The search's working memory for one query.
struct Search<'q, 'a> {
    q: &'q Query<'a>,
    start: usize,
    goal: usize,
    /// Per node (the roadmap's, then start and goal), its safe intervals once computed.
    safe: HashMap<usize, Vec<(f64, f64)>>,
    /// Per directed move, its unsafe departure times once computed.
    unsafe_departures: HashMap<(usize, usize), Vec<(f64, f64)>>,
    /// Per occupancy, the stamp of the query that last saw each piece.
    seen: Vec<Vec<u32>>,
    stamp: u32,
}

impl Search<'_, '_> {
    fn point(&self, u: usize) -> P2 {
        if u == self.start {
            self.q.start
        } else if u == self.goal {
            self.q.goal
        } else {
            self.q.map.nodes()[u]
        }
    }

    /// The moves from `u`: the roadmap's, and those to the goal of the nodes it is attached to.
    fn edges(&self, u: usize) -> Vec<Edge> {
        if u == self.start {
            return self.q.start_edges.to_vec();
        }
        if u == self.goal {
            return self.q.goal_edges.to_vec();
        }
        let mut out: Vec<Edge> = self.q.map.edges(u).to_vec();
        for e in self.q.goal_edges.iter().filter(|e| e.to == u) {
            out.push(Edge {
                to: self.goal,
                ..*e
            });
        }
        for e in self.q.start_edges.iter().filter(|e| e.to == u) {
            out.push(Edge {
                to: self.start,
                ..*e
            });
        }
        out
    }

    fn next_stamp(&mut self) -> u32 {
        if self.stamp == u32::MAX {
            // a stamp seen before would hide pieces: start the marks afresh
            for seen in &mut self.seen {
                seen.iter_mut().for_each(|s| *s = 0);
            }
            self.stamp = 0;
        }
        self.stamp += 1;
        self.stamp
    }

    fn safe_intervals(&mut self, u: usize) -> &[(f64, f64)] {
        if !self.safe.contains_key(&u) {
            let p = self.point(u);
            let pad = self.q.reach + self.q.slack;
            let stamp = self.next_stamp();
            let mut busy = Vec::new();
            for (o, occ) in self.q.occupancy.iter().enumerate() {
                let r_all = occ.pad + pad;
                let near = occ.near(
                    P2::new(p.x - r_all, p.y - r_all),
                    P2::new(p.x + r_all, p.y + r_all),
                    &mut self.seen[o],
                    stamp,
                );
                for i in near {
                    let piece = &occ.pieces[i];
                    let r = piece.reach + pad;
                    if piece.rest {
                        if (piece.a - p).norm() <= r {
                            busy.push((piece.t0, piece.t1));
                        }
                        continue;
                    }
                    if let Some((l0, l1)) = disc_span(&piece.a, &(piece.b - piece.a), &p, r) {
                        let span = piece.t1 - piece.t0;
                        busy.push((
                            piece.t0 + span * self.q.profile.before(l0),
                            piece.t0 + span * self.q.profile.after(l1),
                        ));
                    }
                }
            }
            self.safe.insert(u, complement(&merge(busy)));
        }
        self.safe.get(&u).map_or(&[], Vec::as_slice)
    }

    fn departures(&mut self, u: usize, v: usize, duration: f64) -> &[(f64, f64)] {
        if !self.unsafe_departures.contains_key(&(u, v)) {
            let (pu, pv) = (self.point(u), self.point(v));
            let pad = self.q.reach + self.q.slack;
            let stamp = self.next_stamp();
            let mut busy = Vec::new();
            for (o, occ) in self.q.occupancy.iter().enumerate() {
                let r_all = occ.pad + pad;
                let lo = P2::new(pu.x.min(pv.x) - r_all, pu.y.min(pv.y) - r_all);
                let hi = P2::new(pu.x.max(pv.x) + r_all, pu.y.max(pv.y) + r_all);
                for i in occ.near(lo, hi, &mut self.seen[o], stamp) {
                    let piece = &occ.pieces[i];
                    let r = piece.reach + pad;
                    if let Some((l0, l1)) = capsule_span(&pu, &pv, &piece.a, &piece.b, r) {
                        let (s_in, s_out) = (self.q.profile.before(l0), self.q.profile.after(l1));
                        busy.push((piece.t0 - duration * s_out, piece.t1 - duration * s_in));
                    }
                }
            }
            self.unsafe_departures.insert((u, v), merge(busy));
        }
        self.unsafe_departures
            .get(&(u, v))
            .map_or(&[], Vec::as_slice)
    }
}

/// The earliest `t ≥ lo` outside the sorted disjoint intervals `busy` (closed).
fn earliest_outside(busy: &[(f64, f64)], lo: f64) -> f64 {
    let mut t = lo;
    let k = busy.partition_point(|&(_, b)| b < t);
    for &(a, b) in &busy[k..] {
        if a > t {
            break;
        }
        t = t.max(b);
    }
    t
}

/// The fastest path of `q` (its arrival at the goal is the earliest found), or why none.
/// `heuristic[u]` is a lower bound of the travel time from roadmap node `u` to the goal.
pub fn plan(
    q: &Query<'_>,
    heuristic: &dyn Fn(usize) -> f64,
    cancel: &Cancel,
) -> Result<Result<Path, NoPath>, Cancelled> {
    let n = q.map.len();
    let mut s = Search {
        q,
        start: n,
        goal: n + 1,
        safe: HashMap::new(),
        unsafe_departures: HashMap::new(),
        seen: vec![Vec::new(); q.occupancy.len()],
        stamp: 0,
    };
    let h = |u: usize| {
        // the start and the goal: 0, a lower bound
        if u >= n {
            0.0
        } else {
            heuristic(u)
        }
    };
    let mut states: Vec<State> = Vec::new();
    let mut best: HashMap<(usize, usize), f64> = HashMap::new();
    let mut open = BinaryHeap::new();
    // the robot is at its start from time 0: its first interval must begin then
    let first = s.safe_intervals(s.start).first().copied();
    match first {
        Some((a, _)) if a <= 0.0 => {}
        _ => return Ok(Err(NoPath::Exhausted)),
    }
    states.push(State {
        node: s.start,
        interval: 0,
        arrive: 0.0,
        parent: None,
    });
    open.push(Open {
        f: 0.0,
        g: 0.0,
        state: 0,
    });
    let mut expanded = 0u64;
    while let Some(Open { state: k, .. }) = open.pop() {
        let State {
            node: u,
            interval,
            arrive,
            ..
        } = states[k];
        if best.get(&(u, interval)).is_some_and(|&b| b < arrive) {
            continue;
        }
        expanded += 1;
        if expanded.is_multiple_of(POLL_STATES) {
            cancel.check()?;
        }
        if expanded > q.max_states {
            return Ok(Err(NoPath::OverBudget));
        }
        let end_u = s.safe_intervals(u).get(interval).map_or(0.0, |iv| iv.1);
        if u == s.goal && end_u.is_infinite() {
            return Ok(Ok(path(&s, &states, k)));
        }
        for e in s.edges(u) {
            let v = e.to;
            let duration = (q.duration)(e.length);
            let ivs: Vec<(f64, f64)> = s.safe_intervals(v).to_vec();
            let deps: Vec<(f64, f64)> = s.departures(u, v, duration).to_vec();
            for (j, &(a_v, b_v)) in ivs.iter().enumerate() {
                if b_v <= arrive + duration {
                    continue;
                }
                let mut lo = arrive.max(a_v - duration);
                if u == s.start {
                    lo = lo.max(q.earliest_departure);
                }
                let hi = end_u.min(b_v - duration);
                if lo > hi {
                    if a_v - duration > end_u {
                        break;
                    }
                    continue;
                }
                let t = earliest_outside(&deps, lo);
                // strictly inside both intervals: the ends are times of contact
                if t >= hi {
                    continue;
                }
                let at = t + duration;
                if best.get(&(v, j)).is_some_and(|&b| b <= at) {
                    continue;
                }
                best.insert((v, j), at);
                states.push(State {
                    node: v,
                    interval: j,
                    arrive: at,
                    parent: Some((k, t, duration, e.cell)),
                });
                open.push(Open {
                    f: at + h(v),
                    g: at,
                    state: states.len() - 1,
                });
            }
        }
    }
    Ok(Err(NoPath::Exhausted))
}

fn path(s: &Search<'_, '_>, states: &[State], mut k: usize) -> Path {
    let mut points = vec![s.point(states[k].node)];
    let mut moves = Vec::new();
    while let Some((parent, depart, duration, cell)) = states[k].parent {
        moves.push((cell, depart, duration));
        k = parent;
        points.push(s.point(states[k].node));
    }
    points.reverse();
    moves.reverse();
    Path { points, moves }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_profile_rises_from_rest_to_rest_and_inverts_outwards() {
        let p = Profile::new();
        assert_eq!(profile_at(0.0), 0.0);
        assert!((profile_at(1.0) - 1.0).abs() < 1e-15);
        for k in 0..100 {
            let s = k as f64 / 100.0;
            assert!(profile_at(s + 0.01) >= profile_at(s));
            let l = profile_at(s);
            assert!(p.before(l) <= s + 1e-12 && p.after(l) >= s - 1e-12, "{s}");
        }
        // the hull speed: the derivative control points are 5 Δ of the profile
        let hull = (0..5)
            .map(|i| 5.0 * (PROFILE[i + 1] - PROFILE[i]))
            .fold(0.0, f64::max);
        assert!((hull - HULL_SPEED).abs() < 1e-15);
    }

    #[test]
    fn capsule_spans_are_where_the_line_is_near_the_segment() {
        let (u, v) = (P2::new(0.0, 0.0), P2::new(10.0, 0.0));
        // a segment across the line at x = 5: within 1 of it for x ∈ [4, 6]
        let s = capsule_span(&u, &v, &P2::new(5.0, -3.0), &P2::new(5.0, 3.0), 1.0).unwrap();
        assert!(
            (s.0 - 0.4).abs() < 1e-12 && (s.1 - 0.6).abs() < 1e-12,
            "{s:?}"
        );
        // a point 0.5 above x = 2: within 1 for |x − 2| ≤ √0.75
        let s = capsule_span(&u, &v, &P2::new(2.0, 0.5), &P2::new(2.0, 0.5), 1.0).unwrap();
        assert!((s.0 - (2.0 - 0.75f64.sqrt()) / 10.0).abs() < 1e-12, "{s:?}");
        assert!(capsule_span(&u, &v, &P2::new(2.0, 1.5), &P2::new(8.0, 1.5), 1.0).is_none());
        // parallel and near: the whole overlap of the projections, widened by the discs
        let s = capsule_span(&u, &v, &P2::new(2.0, 0.5), &P2::new(4.0, 0.5), 1.0).unwrap();
        assert!(s.0 < 0.2 && s.1 > 0.4 && s.1 < 0.5, "{s:?}");
    }

    #[test]
    fn intervals_merge_and_complement() {
        let m = merge(vec![(3.0, 4.0), (1.0, 2.0), (1.5, 3.5)]);
        assert_eq!(m, vec![(1.0, 4.0)]);
        assert_eq!(complement(&m), vec![(0.0, 1.0), (4.0, f64::INFINITY)]);
        assert_eq!(complement(&[(0.0, f64::INFINITY)]), vec![]);
        assert_eq!(earliest_outside(&m, 0.5), 0.5);
        assert_eq!(earliest_outside(&m, 2.0), 4.0);
    }
}
