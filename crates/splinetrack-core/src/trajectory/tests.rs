use std::f64::consts::PI;

use super::*;
use crate::cancel::Cancel;
use crate::error::ErrorCode;
use crate::scenario::Parameters;
use crate::testing::{halfspaces, polygon, scenario};

/// Two cubic segments (3 s and 3 s) joined with a continuous velocity (1, 0) m/s.
fn smooth() -> Scenario {
    scenario(
        &[
            polygon(&[[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]]),
            polygon(&[[3.0, 0.0], [7.0, 0.0], [7.0, 2.0], [3.0, 2.0]]),
        ],
        &[
            (&[&[0.5, 0.5], &[1.5, 0.5], &[2.5, 1.5], &[3.5, 1.5]], 3.0),
            (&[&[3.5, 1.5], &[4.5, 1.5], &[5.5, 0.5], &[6.5, 0.5]], 3.0),
        ],
        Parameters::default(),
    )
}

/// Three segments of 2 s, 0.3 s and 2.7 s whose velocity jumps at the joins.
fn kinked() -> Scenario {
    scenario(
        &[
            polygon(&[[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]]),
            polygon(&[[3.0, 0.0], [7.0, 0.0], [7.0, 2.0], [3.0, 2.0]]),
            polygon(&[[3.0, 0.0], [7.0, 0.0], [7.0, 4.0], [3.0, 4.0]]),
        ],
        &[
            (&[&[0.5, 0.5], &[2.0, 1.8], &[3.5, 1.0]], 2.0),
            (&[&[3.5, 1.0], &[4.0, 0.5]], 0.3),
            (&[&[4.0, 0.5], &[6.0, 1.0], &[6.5, 3.0], &[4.0, 3.5]], 2.7),
        ],
        Parameters::default(),
    )
}

fn opts() -> TrajectoryOptions {
    TrajectoryOptions::default()
}

fn with_robot(l: f64) -> TrajectoryOptions {
    TrajectoryOptions {
        lookahead: Some(l),
        ..opts()
    }
}

#[test]
fn positions_are_the_segments_at_the_sample_times() {
    let sc = kinked();
    let segs = sc.segments();
    for dt in [0.1, 0.07, 0.03, 1.0 / 3.0, 0.5, 10.0] {
        let tr = sample(&sc, dt, &opts()).unwrap();
        assert_eq!(tr.duration, 5.0);
        assert_eq!(tr.dim, 2);
        let n = tr.samples.len();
        for (k, s) in tr.samples.iter().enumerate() {
            let want_t = if k + 1 == n { 5.0 } else { k as f64 * dt };
            assert_eq!(s.t, want_t, "dt {dt} sample {k}");
            let start: f64 = segs[..s.segment].iter().map(Bezier::duration).sum();
            assert!((start + s.tau - s.t).abs() < 1e-12, "{s:?}");
            assert!(s.tau >= 0.0 && s.tau <= segs[s.segment].duration());
            assert_eq!(s.position, segs[s.segment].eval(s.tau));
            assert_eq!(s.velocity, segs[s.segment].derivative(1, s.tau));
            assert_eq!(s.acceleration, segs[s.segment].derivative(2, s.tau));
            assert!(s.robot.is_none());
        }
        // every k·dt before the end, then the end once
        let before_end = (0..).take_while(|&k| (k as f64) * dt < 5.0 - 1e-9).count();
        assert_eq!(n, before_end + 1, "dt {dt}");
        assert!(tr.samples[n - 2].t < 5.0 - 1e-9);
    }
}

#[test]
fn a_sample_at_a_boundary_belongs_to_the_next_segment_and_the_end_to_the_last() {
    let sc = kinked();
    // 2.0 and 2.3 are segment starts; at dt = 0.1 the 23rd sample is 2.3000000000000003
    let tr = sample(&sc, 0.1, &opts()).unwrap();
    assert_eq!(tr.samples.len(), 51);
    let at = |t: f64| tr.samples.iter().find(|s| (s.t - t).abs() < 1e-9).unwrap();
    let (b1, b2) = (at(2.0), at(2.3));
    assert_eq!((b1.segment, b1.tau), (1, 0.0));
    assert_eq!((b2.segment, b2.tau), (2, 0.0));
    assert_eq!(b2.position, sc.segments()[2].first());
    // the velocity jumps there: the sample has the next segment's
    assert_eq!(b1.velocity, sc.segments()[1].derivative(1, 0.0));
    assert_ne!(b1.velocity, sc.segments()[0].derivative(1, 2.0));
    let before = at(1.9);
    assert_eq!(before.segment, 0);
    let end = tr.samples.last().unwrap();
    assert_eq!((end.t, end.segment, end.tau), (5.0, 2, 2.7));
    assert_eq!(end.position, sc.segments()[2].last());
    // the end velocity is the last segment's (its left limit), not the rest's zero
    assert_eq!(end.velocity, sc.segments()[2].derivative(1, 2.7));
    assert!(end.velocity.norm() > 1.0);
    // one sample per segment start, whatever dt: a start reached within rounding snaps to it
    for dt in [0.1, 0.05, 0.02, 0.01, 0.001] {
        let tr = sample(&sc, dt, &opts()).unwrap();
        for e in 1..3 {
            let start = Reference::of(&sc).unwrap().start(e);
            let near: Vec<&Sample> = tr
                .samples
                .iter()
                .filter(|s| (s.t - start).abs() < 1e-9)
                .collect();
            assert_eq!(near.len(), 1, "dt {dt}, segment {e}");
            assert_eq!((near[0].segment, near[0].tau), (e, 0.0), "dt {dt}");
        }
    }
}

#[test]
fn after_the_end_the_reference_rests_at_the_final_point() {
    let sc = kinked();
    let r = Reference::of(&sc).unwrap();
    assert_eq!(r.duration(), 5.0);
    let last = sc.segments()[2].last();
    for t in [5.0 + 1e-9, 6.0, 1e6] {
        assert_eq!(r.position(t), last);
        assert_eq!(r.velocity(t), DVector::zeros(2));
        assert_eq!(r.acceleration(t), DVector::zeros(2));
    }
    assert_eq!(r.position(5.0), last);
    assert_eq!(r.velocity(5.0), sc.segments()[2].derivative(1, 2.7));
    assert_eq!(r.locate(5.0), (2, 2.7));
    assert_eq!(r.locate(7.0), (2, 2.7));
    assert_eq!(r.locate(-1.0), (0, 0.0));
    assert_eq!(r.locate(2.0), (1, 0.0));
    assert_eq!(r.locate(2.0 - 1e-15), (1, 0.0));
    let (e, tau) = r.locate(2.15);
    assert_eq!(e, 1);
    assert!((tau - 0.15).abs() < 1e-12);
}

#[test]
fn velocity_and_acceleration_match_finite_differences() {
    let sc = kinked();
    let r = Reference::of(&sc).unwrap();
    let tr = sample(&sc, 0.01, &opts()).unwrap();
    let h = 1e-5;
    let mut checked = 0;
    for s in &tr.samples {
        // away from the joins, where the derivatives jump
        if [0.0, 2.0, 2.3, 5.0]
            .iter()
            .any(|b| (s.t - b).abs() < 2.0 * h)
        {
            continue;
        }
        let fd = (r.position(s.t + h) - r.position(s.t - h)) / (2.0 * h);
        assert!((&fd - &s.velocity).norm() < 1e-8, "t = {}", s.t);
        let fd2 = (r.velocity(s.t + h) - r.velocity(s.t - h)) / (2.0 * h);
        assert!((&fd2 - &s.acceleration).norm() < 1e-6, "t = {}", s.t);
        checked += 1;
    }
    assert!(checked > 480, "{checked}");
    // and the samples themselves: central differences over dt are O(dt²) from the velocity
    for w in tr.samples.windows(3) {
        if w[0].segment != w[2].segment || w[2].t - w[0].t > 0.02 + 1e-12 {
            continue;
        }
        let fd = (&w[2].position - &w[0].position) / (w[2].t - w[0].t);
        let bound = 1e-4 * (1.0 + w[1].acceleration.norm());
        assert!((fd - &w[1].velocity).norm() < bound, "t = {}", w[1].t);
    }
}

#[test]
fn the_heading_is_that_of_the_velocity_and_holds_where_it_stops() {
    // the first segment starts at rest (P0 = P1) and stops at its end (P2 = P3), the second
    // starts at rest: at t = 0 the heading is where the curve first goes (P2 − P0), at the stop
    // the heading before it
    let sc = scenario(
        &[
            polygon(&[[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]]),
            polygon(&[[2.0, 0.0], [6.0, 0.0], [6.0, 4.0], [2.0, 4.0]]),
        ],
        &[
            (&[&[1.0, 1.0], &[1.0, 1.0], &[3.0, 3.0], &[3.0, 3.0]], 2.0),
            (&[&[3.0, 3.0], &[3.0, 3.0], &[5.0, 2.0]], 2.0),
        ],
        Parameters::default(),
    );
    let tr = sample(&sc, 0.5, &opts()).unwrap();
    let s0 = &tr.samples[0];
    assert_eq!(s0.velocity.norm(), 0.0);
    assert!((s0.heading.unwrap() - PI / 4.0).abs() < 1e-15);
    // and the robot starts along it by default
    let robot = sample(&sc, 0.5, &with_robot(0.1)).unwrap().robot.unwrap();
    assert_eq!(Some(robot.initial_heading), s0.heading);
    for s in &tr.samples[1..4] {
        assert!((s.heading.unwrap() - PI / 4.0).abs() < 1e-12, "{s:?}");
    }
    let stop = &tr.samples[4];
    assert_eq!((stop.segment, stop.tau), (1, 0.0));
    assert_eq!(stop.velocity.norm(), 0.0);
    assert_eq!(stop.heading, tr.samples[3].heading);
    let after = &tr.samples[5];
    let want = after.velocity[1].atan2(after.velocity[0]);
    assert!((after.heading.unwrap() - want).abs() < 1e-15);
    assert!(want < 0.0, "it turns back down: {want}");

    // a heading of π is π, not −π; a reference that never moves heads along x
    let west = scenario(
        &[polygon(&[[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]])],
        &[(&[&[3.0, 1.0], &[1.0, 1.0]], 2.0)],
        Parameters::default(),
    );
    let tr = sample(&west, 1.0, &opts()).unwrap();
    assert!(tr.samples.iter().all(|s| s.heading == Some(PI)));
    let still = scenario(
        &[polygon(&[[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]])],
        &[(&[&[1.0, 1.0], &[1.0, 1.0]], 2.0)],
        Parameters::default(),
    );
    let tr = sample(&still, 1.0, &with_robot(0.1)).unwrap();
    assert!(tr.samples.iter().all(|s| s.heading == Some(0.0)));
    let robot = tr.samples[2].robot.unwrap();
    assert_eq!((robot.theta, robot.v, robot.omega), (0.0, 0.0, 0.0));
}

#[test]
fn three_dimensional_references_have_no_heading() {
    let cube: &[&[f64]] = &[
        &[1.0, 0.0, 0.0],
        &[-1.0, 0.0, 0.0],
        &[0.0, 1.0, 0.0],
        &[0.0, -1.0, 0.0],
        &[0.0, 0.0, 1.0],
        &[0.0, 0.0, -1.0],
    ];
    let sc = scenario(
        &[halfspaces(cube, &[2.0, 0.0, 2.0, 0.0, 2.0, 0.0])],
        &[(&[&[0.5, 0.5, 0.5], &[1.5, 1.0, 1.5]], 1.0)],
        Parameters::default(),
    );
    let tr = sample(&sc, 0.25, &opts()).unwrap();
    assert_eq!(tr.dim, 3);
    assert_eq!(tr.samples.len(), 5);
    assert!(tr.samples.iter().all(|s| s.heading.is_none()));
    assert_eq!(tr.samples[2].position.len(), 3);
    let err = sample(&sc, 0.25, &with_robot(0.1)).unwrap_err();
    assert_eq!(
        codes(err),
        vec![(ErrorCode::OutOfRange, "/lookahead".into())]
    );
}

/// The body `(x, y, θ)` driven open loop by the sampled `(v, ω)` (`ẋ = v cosθ, ẏ = v sinθ,
/// θ̇ = ω`), integrated by RK4 with the samples at `t`, `t + h/2` and `t + h` as its stages: its
/// look-ahead point stays on the reference and its heading is the sampled θ.
#[test]
fn the_look_ahead_point_driven_by_the_sampled_command_stays_on_the_reference() {
    let sc = smooth();
    let l = 0.2;
    let fine = 0.005;
    let tr = sample(&sc, fine, &with_robot(l)).unwrap();
    let robot = tr.robot.unwrap();
    assert_eq!(robot.lookahead, l);
    // the default θ₀ is the reference's initial heading: along P1 − P0 = +x
    assert_eq!(robot.initial_heading, 0.0);
    assert_eq!(tr.samples[0].heading, Some(robot.initial_heading));
    let s = &tr.samples;
    assert_eq!(s.len(), 1201);
    let first = s[0].robot.unwrap();
    let (mut x, mut y, mut th) = (first.axle[0], first.axle[1], first.theta);
    assert!((x + l - 0.5).abs() < 1e-15 && (y - 0.5).abs() < 1e-15);
    let cmd = |k: usize| {
        let r = s[k].robot.unwrap();
        (r.v, r.omega)
    };
    let f = |th: f64, (v, w): (f64, f64)| [v * th.cos(), v * th.sin(), w];
    let mut worst: f64 = 0.0;
    let mut turned: f64 = 0.0;
    for k in (0..s.len() - 2).step_by(2) {
        let h = s[k + 2].t - s[k].t;
        let (c0, cm, c1) = (cmd(k), cmd(k + 1), cmd(k + 2));
        let k1 = f(th, c0);
        let k2 = f(th + 0.5 * h * k1[2], cm);
        let k3 = f(th + 0.5 * h * k2[2], cm);
        let k4 = f(th + h * k3[2], c1);
        let step = |i: usize| h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        x += step(0);
        y += step(1);
        th += step(2);
        let q = [x + l * th.cos(), y + l * th.sin()];
        let p = &s[k + 2].position;
        worst = worst.max(((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt());
        let sampled = s[k + 2].robot.unwrap();
        assert!(wrap(th - sampled.theta).abs() < 1e-8, "t = {}", s[k + 2].t);
        assert!((x - sampled.axle[0]).abs() < 1e-8 && (y - sampled.axle[1]).abs() < 1e-8);
        turned = turned.max(wrap(th).abs());
    }
    assert!(
        worst < 1e-8,
        "the look-ahead point left the reference by {worst} m"
    );
    assert!(turned > 0.4, "the robot turned: {turned} rad");
}

/// A given initial heading is reduced and used: a robot facing backwards first reverses, then
/// turns around behind its look-ahead point, and ends heading as the default robot does.
#[test]
fn a_robot_started_facing_backwards_reverses_then_turns_around() {
    let sc = smooth();
    let l = 0.2;
    let tr = sample(
        &sc,
        0.5,
        &TrajectoryOptions {
            heading: Some(3.0 * PI),
            ..with_robot(l)
        },
    )
    .unwrap();
    let robot = tr.robot.unwrap();
    assert!((robot.initial_heading - PI).abs() < 1e-15);
    let s0 = tr.samples[0].robot.unwrap();
    assert_eq!(s0.theta, robot.initial_heading);
    // facing backwards, the robot drives its look-ahead point at ṗ(0) = (1, 0) by reversing
    assert!(
        (s0.v + 1.0).abs() < 1e-12 && s0.omega.abs() < 1e-12,
        "{s0:?}"
    );
    let default = sample(&sc, 0.5, &with_robot(l)).unwrap();
    let end = |t: &Trajectory| t.samples.last().unwrap().robot.unwrap().theta;
    assert!(
        wrap(end(&tr) - end(&default)).abs() < 1e-3,
        "both end heading along the path"
    );
    assert!(tr.samples[1].robot.unwrap().theta.abs() > 1.0);
    let wrapped = sample(
        &sc,
        0.5,
        &TrajectoryOptions {
            heading: Some(-PI),
            ..with_robot(l)
        },
    )
    .unwrap();
    assert_eq!(wrapped.robot.unwrap().initial_heading, PI);
}

#[test]
fn the_robots_heading_does_not_depend_on_the_sample_step() {
    let sc = kinked();
    let a = sample(&sc, 0.1, &with_robot(0.15)).unwrap();
    let b = sample(&sc, 0.05, &with_robot(0.15)).unwrap();
    let c = sample(&sc, 0.37, &with_robot(0.15)).unwrap();
    for s in &a.samples {
        let twin = b.samples.iter().find(|o| o.t == s.t).unwrap();
        let (x, y) = (s.robot.unwrap(), twin.robot.unwrap());
        assert!((x.theta - y.theta).abs() < 1e-13, "t = {}", s.t);
        assert_eq!((x.v, x.omega), (y.v, y.omega));
    }
    let (ea, ec) = (a.samples.last().unwrap(), c.samples.last().unwrap());
    assert!((ea.robot.unwrap().theta - ec.robot.unwrap().theta).abs() < 1e-13);
    // and it is the robot's command at that heading
    for s in &a.samples {
        let r = s.robot.unwrap();
        let (sn, cs) = r.theta.sin_cos();
        assert!((r.v - (cs * s.velocity[0] + sn * s.velocity[1])).abs() < 1e-12);
        assert!((r.omega - (cs * s.velocity[1] - sn * s.velocity[0]) / 0.15).abs() < 1e-10);
        assert!(r.theta > -PI && r.theta <= PI);
    }
}

fn codes(e: Invalid) -> Vec<(ErrorCode, String)> {
    e.into_errors()
        .into_iter()
        .map(|f| (f.code, f.pointer))
        .collect()
}

#[test]
fn bad_options_are_refused_with_their_pointers() {
    let sc = smooth();
    let bad = |dt: f64, o: TrajectoryOptions| codes(sample(&sc, dt, &o).unwrap_err());
    assert_eq!(
        bad(0.0, opts()),
        vec![(ErrorCode::NonPositive, "/dt".into())]
    );
    assert_eq!(
        bad(-1.0, opts()),
        vec![(ErrorCode::NonPositive, "/dt".into())]
    );
    assert_eq!(
        bad(f64::NAN, opts()),
        vec![(ErrorCode::NonFinite, "/dt".into())]
    );
    assert_eq!(
        bad(f64::INFINITY, opts()),
        vec![(ErrorCode::NonFinite, "/dt".into())]
    );
    assert_eq!(
        bad(0.1, with_robot(0.0)),
        vec![(ErrorCode::NonPositive, "/lookahead".into())]
    );
    assert_eq!(
        bad(0.1, with_robot(f64::INFINITY)),
        vec![(ErrorCode::NonFinite, "/lookahead".into())]
    );
    let heading = |h: f64, l: Option<f64>| TrajectoryOptions {
        heading: Some(h),
        lookahead: l,
        ..opts()
    };
    assert_eq!(
        bad(0.1, heading(f64::NAN, Some(0.1))),
        vec![(ErrorCode::NonFinite, "/heading".into())]
    );
    assert_eq!(
        bad(0.1, heading(1.0, None)),
        vec![(ErrorCode::OutOfRange, "/heading".into())]
    );
    // all of them at once
    assert_eq!(
        bad(-1.0, heading(f64::NAN, Some(-2.0))).len(),
        3,
        "every error is listed"
    );
    assert!(check(&sc, 0.1, &with_robot(0.1)).is_ok());
}

#[test]
fn too_many_samples_are_refused_at_dt_naming_the_limit() {
    let sc = smooth();
    let small = TrajectoryOptions {
        max_samples: 61,
        ..opts()
    };
    // 6 s at 0.1 s: 60 steps and the end, exactly the limit
    assert_eq!(sample(&sc, 0.1, &small).unwrap().samples.len(), 61);
    let err = sample(&sc, 0.099, &small).unwrap_err();
    let e = &err.errors()[0];
    assert_eq!((e.code, e.pointer.as_str()), (ErrorCode::TooLarge, "/dt"));
    assert!(e.message.contains("limit of 61"), "{}", e.message);
    assert!(err.is_too_large());
    // absurd steps do not overflow the count
    for dt in [1e-300, f64::MIN_POSITIVE, 5e-324] {
        let err = sample(&sc, dt, &opts()).unwrap_err();
        assert_eq!(codes(err), vec![(ErrorCode::TooLarge, "/dt".into())]);
    }
    assert_eq!(sample_count(6.0, 0.1, 61), Some(61));
    assert_eq!(sample_count(6.0, 0.1, 60), None);
    assert_eq!(sample_count(6.0, 100.0, 2), Some(2));
    assert_eq!(sample_count(6.0, 0.25, u64::MAX), Some(25));
}

#[test]
fn a_look_ahead_too_short_for_the_reference_is_refused_at_lookahead() {
    let sc = smooth();
    let err = sample(&sc, 0.1, &with_robot(1e-9)).unwrap_err();
    let e = &err.errors()[0];
    assert_eq!(
        (e.code, e.pointer.as_str()),
        (ErrorCode::TooLarge, "/lookahead")
    );
    assert!(e.message.contains("larger lookahead"), "{}", e.message);
}

#[test]
fn sampling_stops_when_cancelled() {
    let sc = smooth();
    let cancel = Cancel::new(None);
    cancel.cancel();
    assert_eq!(
        sample_with(&sc, 0.1, &with_robot(0.2), &cancel),
        Err(TrajectoryError::Cancelled(Cancelled))
    );
    let ok = sample_with(&sc, 0.1, &with_robot(0.2), &Cancel::never()).unwrap();
    assert_eq!(ok, sample(&sc, 0.1, &with_robot(0.2)).unwrap());
    assert!(matches!(
        sample_with(&sc, 0.0, &opts(), &Cancel::never()),
        Err(TrajectoryError::Invalid(_))
    ));
}

#[test]
fn wrap_reduces_into_the_half_open_interval() {
    assert_eq!(wrap(PI), PI);
    assert_eq!(wrap(-PI), PI);
    assert!((wrap(3.0 * PI) - PI).abs() < 1e-15);
    assert!((wrap(2.0 * PI + 0.5) - 0.5).abs() < 1e-15);
    assert!((wrap(-0.5) + 0.5).abs() < 1e-15);
    assert_eq!(wrap(0.0), 0.0);
    assert_eq!(wrap(-1e-300), -1e-300);
}
