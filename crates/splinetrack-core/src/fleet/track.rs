//! A robot's reference on the fleet's shared clock: its plan's segments re-timed by a
//! [`Schedule`], as pieces of Bernstein polynomials between breakpoints.

use nalgebra::{DMatrix, DVector};

use crate::spline::{de_casteljau, Bezier};

/// A pause of a robot's reference at the end of one of its segments (a switching point): its
/// clock runs at rate 0, which a tube certificate covers (method §7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hold {
    /// The shared-clock time the hold begins (s): when the robot reaches the end of `segment`.
    pub t: f64,
    /// How long it holds (s), positive.
    pub duration: f64,
    /// The segment at whose end it holds (never the last: after it the robot is parked anyway).
    pub segment: usize,
}

/// When a robot runs its plan on the shared clock: its reference at shared time `t` is its plan's
/// reference at `t − start_delay − (hold time before t)`; before `start_delay` it rests at its
/// start, after its plan's end it rests at its goal for ever (it is parked).
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    /// Seconds the robot rests at its start before its reference starts.
    pub start_delay: f64,
    /// In the order of their segments (and so of their times).
    pub holds: Vec<Hold>,
}

impl Schedule {
    /// The schedule that departs from switching point `e` (`e = 0`: the start) `waits[e]` seconds
    /// after reaching it, for the plan's segment durations `durations`.
    pub fn from_waits(waits: &[f64], durations: &[f64]) -> Schedule {
        let start_delay = waits.first().copied().unwrap_or(0.0);
        let mut t = start_delay;
        let mut holds = Vec::new();
        for (e, d) in durations.iter().enumerate() {
            t += d;
            if let Some(&w) = waits.get(e + 1).filter(|&&w| w > 0.0) {
                if e + 1 < durations.len() {
                    holds.push(Hold {
                        t,
                        duration: w,
                        segment: e,
                    });
                    t += w;
                }
            }
        }
        Schedule { start_delay, holds }
    }

    /// The seconds the robot waits at each switching point: `[start_delay, after segment 0, …]`,
    /// one per segment.
    fn waits(&self, segments: usize) -> Vec<f64> {
        let mut w = vec![0.0; segments.max(1)];
        w[0] = self.start_delay;
        for h in &self.holds {
            if h.segment + 1 < w.len() {
                w[h.segment + 1] += h.duration;
            }
        }
        w
    }
}

/// One piece of a track: on `[t0, t1]` the position is the Bernstein polynomial with coefficients
/// `points` (2 rows, one column per coefficient; one column: at rest) in `(t − t0)/(t1 − t0)`.
/// `t1` is infinite only for a piece at rest.
#[derive(Debug, Clone, PartialEq)]
pub struct Piece {
    pub t0: f64,
    pub t1: f64,
    pub points: DMatrix<f64>,
}

impl Piece {
    /// At rest at `p` over `[t0, t1]`.
    pub fn rest(p: &DVector<f64>, t0: f64, t1: f64) -> Piece {
        Piece {
            t0,
            t1,
            points: DMatrix::from_column_slice(p.len(), 1, p.as_slice()),
        }
    }

    /// A segment's curve run from `t0`.
    pub fn moving(seg: &Bezier, t0: f64) -> Piece {
        Piece {
            t0,
            t1: t0 + seg.duration(),
            points: seg.points().clone(),
        }
    }

    pub fn is_rest(&self) -> bool {
        self.points.ncols() == 1
    }

    /// The position at `t` (clamped into the piece).
    pub fn at(&self, t: f64) -> DVector<f64> {
        if self.is_rest() || self.t1 <= self.t0 {
            return self.points.column(0).into_owned();
        }
        de_casteljau(
            &self.points,
            ((t - self.t0) / (self.t1 - self.t0)).clamp(0.0, 1.0),
        )
    }

    /// The coefficients of this piece's position on `[a, b] ⊆ [t0, t1]` (finite), in
    /// `(t − a)/(b − a)`.
    pub(crate) fn on(&self, a: f64, b: f64) -> DMatrix<f64> {
        if self.is_rest() {
            return self.points.clone();
        }
        let span = self.t1 - self.t0;
        let s0 = ((a - self.t0) / span).clamp(0.0, 1.0);
        let s1 = ((b - self.t0) / span).clamp(0.0, 1.0);
        crate::spline::restrict(&self.points, s0, s1)
    }
}

/// A robot's reference on the shared clock, from time 0 for ever: contiguous pieces, the last at
/// rest at the goal with an infinite end.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    pieces: Vec<Piece>,
}

impl Track {
    /// The plan's `segments` (joined, 2-D) run on `schedule`.
    pub fn new(segments: &[Bezier], schedule: &Schedule) -> Track {
        let waits = schedule.waits(segments.len());
        let mut pieces = Vec::with_capacity(2 * segments.len() + 2);
        let mut t = 0.0;
        for (e, seg) in segments.iter().enumerate() {
            if waits[e] > 0.0 {
                pieces.push(Piece::rest(&seg.first(), t, t + waits[e]));
                t += waits[e];
            }
            pieces.push(Piece::moving(seg, t));
            t += seg.duration();
        }
        if let Some(last) = segments.last() {
            pieces.push(Piece::rest(&last.last(), t, f64::INFINITY));
        }
        Track { pieces }
    }

    /// A track made of the given contiguous pieces (a part of a robot's track, for a search).
    pub fn of(pieces: Vec<Piece>) -> Track {
        Track { pieces }
    }

    pub fn pieces(&self) -> &[Piece] {
        &self.pieces
    }

    /// When the track starts (0 for a robot's track).
    pub fn start(&self) -> f64 {
        self.pieces.first().map_or(0.0, |p| p.t0)
    }

    /// When it ends (infinite for a robot's track, which ends parked).
    pub fn end(&self) -> f64 {
        self.pieces.last().map_or(0.0, |p| p.t1)
    }

    /// When its last motion ends: from then on it rests (its last piece's start).
    pub fn settled(&self) -> f64 {
        match self.pieces.last() {
            Some(p) if p.is_rest() => p.t0,
            Some(p) => p.t1,
            None => 0.0,
        }
    }

    /// The piece in force at `t` (the later one at a breakpoint), if `t` is on the track.
    pub fn piece_at(&self, t: f64) -> Option<&Piece> {
        let i = self.pieces.partition_point(|p| p.t1 <= t);
        self.pieces
            .get(i)
            .filter(|p| p.t0 <= t)
            .or_else(|| self.pieces.last().filter(|p| p.t1 == t))
    }

    /// The position at `t`, clamped to the track's span.
    pub fn at(&self, t: f64) -> DVector<f64> {
        match self.piece_at(t) {
            Some(p) => p.at(t),
            None if t < self.start() => self.pieces.first().map_or(DVector::zeros(2), |p| p.at(t)),
            None => self.pieces.last().map_or(DVector::zeros(2), |p| p.at(t)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::line;

    #[test]
    fn a_schedule_delays_holds_and_parks_the_reference() {
        let segs = [
            line([0.0, 0.0], [2.0, 0.0], 2.0),
            line([2.0, 0.0], [2.0, 3.0], 3.0),
        ];
        let s = Schedule::from_waits(&[1.5, 2.0], &[2.0, 3.0]);
        assert_eq!(s.start_delay, 1.5);
        assert_eq!(
            s.holds,
            vec![Hold {
                t: 3.5,
                duration: 2.0,
                segment: 0
            }]
        );
        let tr = Track::new(&segs, &s);
        let at = |t: f64| tr.at(t);
        assert_eq!(at(0.0), DVector::from_vec(vec![0.0, 0.0]));
        assert_eq!(at(1.5), DVector::from_vec(vec![0.0, 0.0]));
        assert!((at(2.5) - DVector::from_vec(vec![1.0, 0.0])).norm() < 1e-15);
        // held at the switching point for 2 s
        assert!((at(4.0) - DVector::from_vec(vec![2.0, 0.0])).norm() < 1e-15);
        assert!((at(5.5) - DVector::from_vec(vec![2.0, 0.0])).norm() < 1e-15);
        // then t − delay − held = 7 − 1.5 − 2 = 3.5 s into the plan: 1.5 s into segment 1
        assert!((at(7.0) - DVector::from_vec(vec![2.0, 1.5])).norm() < 1e-12);
        assert_eq!(tr.settled(), 8.5);
        assert!((at(1e9) - DVector::from_vec(vec![2.0, 3.0])).norm() < 1e-15);
        assert!(tr.end().is_infinite());
        // the waits come back from the holds
        assert_eq!(s.waits(2), vec![1.5, 2.0]);
    }
}
