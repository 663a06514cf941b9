//! Scheduling one robot against the robots planned before it (method §9): the smallest start
//! delay and holds at its switching points such that its track keeps its required distance from
//! every earlier track at every moment, including their rests at their starts and goals.
//!
//! A depth-first search over the departures from switching points, in time order: from point `e`
//! (reached at `a_e`; point 0 is the start, reached at 0) the robot departs at the first
//! `a_e + k·wait_step` such that resting at the point until then and running segment `e` from
//! then are both certified clear; at the goal it must be clear to rest for ever. A point whose
//! rest is cut short by another robot, or a segment that is blocked even once every earlier robot
//! is parked (nothing changes after that, so no later departure helps), sends the search back to
//! a later departure from the point before. An arrival at a point inside a rest already explored
//! there (`[arrival, first contact)`) is dropped: every departure it offers was tried (the closed
//! set of safe-interval path planning). The first schedule found is returned: its waits are the
//! earliest in that order.

use nalgebra::DVector;

use super::separation::{first_contact, Contact, Stop, Work};
use super::track::{Piece, Schedule, Track};
use crate::spline::Bezier;

/// A robot planned before: its track and its reach (clearance plus tube radius).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Earlier<'a> {
    pub track: &'a Track,
    pub reach: f64,
}

/// Why no schedule was found: the conflict met the furthest along the route.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Blocked {
    /// Index into the earlier robots.
    pub other: usize,
    pub contact: Contact,
    /// Where the robot is at the contact.
    pub at: DVector<f64>,
    /// Running this segment (`Some`), or resting at this switching point (`None`).
    pub segment: Option<usize>,
    /// The switching point the robot departed from (or rests at).
    pub point: usize,
    /// The other robot is parked at its goal at the contact.
    pub parked: bool,
}

struct Frame {
    arrive: f64,
    k: u64,
    /// The wait chosen at this point, once the search went on from it.
    wait: f64,
    /// The first contact while resting at the point from `arrive` on (`None`: never).
    block: Option<(usize, Contact)>,
}

/// The search's own bounds.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Search {
    pub wait_step: f64,
    pub max_steps: u64,
}

/// The first contact of `piece` with any earlier track (the earliest, with `earliest`).
fn conflict(
    piece: Piece,
    reach: f64,
    earlier: &[Earlier<'_>],
    earliest: bool,
    work: &mut Work<'_>,
) -> Result<Option<(usize, Contact)>, Stop> {
    let mine = Track::of(vec![piece]);
    let mut first: Option<(usize, Contact)> = None;
    for (k, o) in earlier.iter().enumerate() {
        if let Some(c) = first_contact(&mine, o.track, reach + o.reach, earliest, work)? {
            if first.is_none_or(|(_, f)| c.t < f.t) {
                first = Some((k, c));
            }
            if !earliest {
                break;
            }
        }
    }
    Ok(first)
}

/// The schedule of a robot with `segments` (joined) and `reach` against `earlier`, or the
/// conflict that blocks it; `Stop::OverBudget` past `search.max_steps` departures tried.
pub(crate) fn search(
    segments: &[Bezier],
    reach: f64,
    earlier: &[Earlier<'_>],
    search: Search,
    work: &mut Work<'_>,
) -> Result<Result<Schedule, Blocked>, Stop> {
    let count = segments.len();
    let point = |e: usize| match segments.get(e) {
        Some(s) => s.first(),
        None => segments.last().map_or(DVector::zeros(2), Bezier::last),
    };
    let settled = earlier
        .iter()
        .map(|o| o.track.settled())
        .fold(0.0, f64::max);
    let rest_from = |e: usize, t: f64, work: &mut Work<'_>| {
        conflict(
            Piece::rest(&point(e), t, f64::INFINITY),
            reach,
            earlier,
            true,
            work,
        )
    };
    let mut furthest: Option<Blocked> = None;
    // the conflict furthest along the route; there, a parked robot (waiting cannot help) first
    let mut note = |b: Blocked| {
        if furthest
            .as_ref()
            .is_none_or(|f| b.point > f.point || (b.point == f.point && (b.parked || !f.parked)))
        {
            furthest = Some(b);
        }
    };
    let blocked = |(other, contact): (usize, Contact), segment, point: usize, at| Blocked {
        other,
        contact,
        at,
        segment,
        point,
        parked: contact.t >= earlier[other].track.settled(),
    };
    // per switching point, the rests `[arrival, first contact)` the search has explored from
    let mut visited: Vec<Vec<(f64, f64)>> = vec![Vec::new(); count + 1];
    let mut stack = vec![Frame {
        arrive: 0.0,
        k: 0,
        wait: 0.0,
        block: rest_from(0, 0.0, work)?,
    }];
    let mut steps = 0u64;
    while !stack.is_empty() {
        let e = stack.len() - 1;
        let f = &mut stack[e];
        if e == count {
            // at the goal: it must be clear to park for ever
            match f.block {
                None => {
                    let waits: Vec<f64> = stack[..count].iter().map(|f| f.wait).collect();
                    let durations: Vec<f64> = segments.iter().map(Bezier::duration).collect();
                    return Ok(Ok(Schedule::from_waits(&waits, &durations)));
                }
                Some(b) => {
                    note(blocked(b, None, e, point(e)));
                    stack.pop();
                    continue;
                }
            }
        }
        if f.k > 0 && f.arrive + (f.k - 1) as f64 * search.wait_step >= settled {
            // the last departure tried was once every earlier robot is parked: a later one sees
            // the same world
            stack.pop();
            continue;
        }
        let wait = f.k as f64 * search.wait_step;
        let depart = f.arrive + wait;
        f.k += 1;
        if let Some(b) = f.block.filter(|(_, c)| depart >= c.t) {
            // cannot rest here until then: an earlier departure from the point before may help
            note(blocked(b, None, e, point(e)));
            stack.pop();
            continue;
        }
        steps += 1;
        if steps > search.max_steps {
            return Err(Stop::OverBudget);
        }
        let seg = &segments[e];
        let piece = Piece::moving(seg, depart);
        match conflict(piece.clone(), reach, earlier, false, work)? {
            None => {
                f.wait = wait;
                let arrive = depart + seg.duration();
                // an arrival inside a rest already explored at the next point offers nothing new
                if visited[e + 1]
                    .iter()
                    .any(|&(a, b)| a <= arrive && arrive < b)
                {
                    continue;
                }
                let block = rest_from(e + 1, arrive, work)?;
                let until = block.map_or(f64::INFINITY, |(_, c)| c.t);
                visited[e + 1].push((arrive, until));
                stack.push(Frame {
                    arrive,
                    k: 0,
                    wait: 0.0,
                    block,
                });
            }
            Some(b) => note(blocked(b, Some(e), e, piece.at(b.1.t))),
        }
    }
    Ok(Err(furthest.unwrap_or(Blocked {
        other: 0,
        contact: Contact {
            t: 0.0,
            distance: 0.0,
        },
        at: point(0),
        segment: None,
        point: 0,
        parked: false,
    })))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cancel::Cancel;
    use crate::fleet::separation::{closest, distance_at};
    use crate::testing::line;

    const SEARCH: Search = Search {
        wait_step: 0.25,
        max_steps: 10_000,
    };

    /// A crosses B's path at the crossing (5, 0) at t = 5: B, coming from below, waits at its
    /// start until A has passed (its reach 0.5 each: they must keep 1 m apart).
    #[test]
    fn a_crossing_is_solved_by_a_start_delay() {
        let a = vec![
            line([0.0, 0.0], [5.0, 0.0], 5.0),
            line([5.0, 0.0], [10.0, 0.0], 5.0),
        ];
        let b = vec![
            line([5.0, -5.0], [5.0, 0.0], 5.0),
            line([5.0, 0.0], [5.0, 5.0], 5.0),
        ];
        let ta = Track::new(&a, &Schedule::from_waits(&[0.0, 0.0], &[5.0, 5.0]));
        let cancel = Cancel::never();
        let mut work = Work::new(10_000_000, &cancel);
        let earlier = [Earlier {
            track: &ta,
            reach: 0.5,
        }];
        let s = search(&b, 0.5, &earlier, SEARCH, &mut work)
            .unwrap()
            .unwrap();
        assert!(s.start_delay > 0.0 && s.start_delay <= 2.0, "{s:?}");
        let tb = Track::new(&b, &s);
        let near = closest(&ta, &tb, &mut work).unwrap();
        assert!(near.lower_bound >= 1.0, "{near:?}");
        // the smallest delay on the grid: a quarter second less collides
        let sooner = Schedule::from_waits(&[s.start_delay - 0.25, 0.0], &[5.0, 5.0]);
        let tb = Track::new(&b, &sooner);
        assert!(closest(&ta, &tb, &mut work).unwrap().distance < 1.0);
    }

    /// A parks at (5, 0), on B's only route: no delay helps, and the search says A is parked.
    #[test]
    fn a_robot_parked_on_the_route_blocks_for_good() {
        let a = vec![line([0.0, 0.0], [5.0, 0.0], 5.0)];
        let b = vec![line([5.0, -5.0], [5.0, 5.0], 10.0)];
        let ta = Track::new(&a, &Schedule::from_waits(&[0.0], &[5.0]));
        let cancel = Cancel::never();
        let mut work = Work::new(10_000_000, &cancel);
        let earlier = [Earlier {
            track: &ta,
            reach: 0.5,
        }];
        let blocked = search(&b, 0.5, &earlier, SEARCH, &mut work)
            .unwrap()
            .unwrap_err();
        assert!(blocked.parked, "{blocked:?}");
        assert_eq!(blocked.other, 0);
        let there = Track::of(vec![Piece::rest(&blocked.at, 0.0, f64::INFINITY)]);
        assert!(distance_at(&ta, &there, blocked.contact.t) < 1.0 + 1e-6);
    }

    /// B would cross A's path just as A passes: B runs its first segment, then holds at its
    /// switching point (the end of segment 0) until A has passed — the first schedule in the
    /// search's order (earliest departures first).
    #[test]
    fn a_hold_at_a_switching_point_waits_for_a_passing_robot() {
        // A passes (5, 0) at t = 4.5; B reaches (5, -3) at t = 3, then crosses y = 0 at t = 4.5
        let a = vec![line([0.5, 0.0], [12.5, 0.0], 12.0)];
        let b = vec![
            line([0.0, -3.0], [5.0, -3.0], 3.0),
            line([5.0, -3.0], [5.0, 3.0], 3.0),
        ];
        let ta = Track::new(&a, &Schedule::from_waits(&[0.0], &[12.0]));
        let cancel = Cancel::never();
        let mut work = Work::new(10_000_000, &cancel);
        let earlier = [Earlier {
            track: &ta,
            reach: 0.5,
        }];
        let s = search(&b, 0.5, &earlier, SEARCH, &mut work)
            .unwrap()
            .unwrap();
        let tb = Track::new(&b, &s);
        assert!(closest(&ta, &tb, &mut work).unwrap().lower_bound >= 1.0);
        // without the schedule they meet
        let plain = Track::new(&b, &Schedule::from_waits(&[0.0, 0.0], &[3.0, 3.0]));
        assert!(closest(&ta, &plain, &mut work).unwrap().distance < 1.0);
        assert!(s.start_delay == 0.0 && s.holds.len() == 1, "{s:?}");
        assert_eq!(s.holds[0].segment, 0);
        assert_eq!(s.holds[0].t, 3.0);
    }
}
