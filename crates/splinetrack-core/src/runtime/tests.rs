//! The tracker's rules (method §6, §8), one at a time, on hand-made gains.

use nalgebra::DMatrix;

use super::*;
use crate::scenario::{Certificate, Parameters, Scenario};
use crate::synthesis::{check_gain, rate_floor, CellProblem, Constraint, Controller, Gain};
use crate::testing::{halfspaces, polygon, scenario};

/// Two overlapping 4 m × 2 m cells and a straight route through them, 4 s per segment.
fn two_cells(params: Parameters) -> Scenario {
    scenario(
        &[
            polygon(&[[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]]),
            polygon(&[[3.0, 0.0], [7.0, 0.0], [7.0, 2.0], [3.0, 2.0]]),
        ],
        &[
            (&[&[0.5, 1.0], &[2.0, 1.0], &[3.5, 1.0]], 4.0),
            (&[&[3.5, 1.0], &[5.0, 1.0], &[6.5, 1.0]], 4.0),
        ],
        params,
    )
}

/// `G = −γ I` in every cell.
fn bundle(s: &Scenario, gamma: f64) -> Bundle {
    let controllers: Vec<Controller> = s
        .segments()
        .iter()
        .map(|seg| Controller {
            gain: Gain::from_g(-DMatrix::identity(2, 2) * gamma, s.dynamics(), seg.degree()),
            gamma,
        })
        .collect();
    bundle_of_controllers(s, &controllers).unwrap()
}

fn step(tr: &mut Tracker, dt: f64, x: [f64; 2]) -> (Status, [f64; 2]) {
    let mut u = [0.0; 2];
    let st = tr.step(dt, &x, &mut u).unwrap();
    (st, u)
}

#[test]
fn the_tracker_starts_at_the_closest_point_and_commands_the_law() {
    let s = two_cells(Parameters::default());
    let b = bundle(&s, 2.0);
    let mut tr = Tracker::start(&b, &[2.0, 1.5], None).unwrap();
    assert_eq!(tr.segment(), 0);
    // the first segment runs along y = 1 at 0.75 m/s from x = 0.5: closest at τ = 2
    assert!((tr.tau() - 2.0).abs() < 1e-9, "{}", tr.tau());
    let (st, u) = step(&mut tr, 0.1, [2.0, 1.5]);
    assert_eq!((st.mode, st.segment, st.rate), (Mode::Tracking, 0, 1.0));
    assert!((st.error - 0.5).abs() < 1e-9 && st.in_tube.is_none());
    assert!((st.clearance - 0.5).abs() < 1e-12);
    // u = G (x − p) + ṗ = −2 (0, 0.5) + (0.75, 0)
    assert!(
        (u[0] - 0.75).abs() < 1e-9 && (u[1] + 1.0).abs() < 1e-9,
        "{u:?}"
    );
    assert!((tr.tau() - 2.1).abs() < 1e-9);
}

#[test]
fn the_rate_slows_and_pauses_the_clock_and_scales_the_feed_forward() {
    let s = two_cells(Parameters::default());
    let b = bundle(&s, 2.0);
    let mut tr = Tracker::start(&b, &[2.0, 1.0], None).unwrap();
    assert_eq!(tr.set_rate(0.5), 0.5);
    let (st, u) = step(&mut tr, 0.2, [2.0, 1.0]);
    assert_eq!(st.rate, 0.5);
    assert!((u[0] - 0.375).abs() < 1e-9 && u[1].abs() < 1e-9, "{u:?}");
    assert!((tr.tau() - 2.1).abs() < 1e-9);
    assert_eq!(tr.set_rate(f64::NAN), 0.0);
    let (st, u) = step(&mut tr, 5.0, [2.075, 1.0]);
    assert_eq!(st.rate, 0.0);
    assert!((tr.tau() - 2.1).abs() < 1e-9, "paused: {}", tr.tau());
    // paused at p = (2.075, 1): no feed-forward, the state is on the reference
    assert!(u[0].abs() < 1e-9 && u[1].abs() < 1e-9, "{u:?}");
    assert_eq!(tr.set_rate(7.0), 1.0);
}

#[test]
fn at_the_end_of_a_segment_it_switches_or_rests_until_the_next_cell_holds_the_robot() {
    let s = two_cells(Parameters::default());
    let b = bundle(&s, 2.0);
    let mut tr = Tracker::start(&b, &[0.5, 1.0], None).unwrap();
    // the clock stops at the end of the segment, whatever the step
    step(&mut tr, 10.0, [0.5, 1.0]);
    assert_eq!((tr.tau(), tr.mode()), (4.0, Mode::Tracking));
    // the robot lags behind, outside cell 1 (x < 3): it rests at the switching point (3.5, 1)
    let (st, u) = step(&mut tr, 0.1, [2.5, 1.0]);
    assert_eq!((st.mode, st.segment, st.switched), (Mode::AtRest, 0, false));
    assert!(
        (u[0] - 2.0).abs() < 1e-9 && u[1].abs() < 1e-9,
        "pulled to rest: {u:?}"
    );
    assert_eq!(st.rate, 0.0);
    // in cell 1 it switches to segment 1 at τ = 0 before the command
    let (st, u) = step(&mut tr, 0.1, [3.2, 1.0]);
    assert_eq!(
        (st.mode, st.segment, st.switched),
        (Mode::Tracking, 1, true)
    );
    assert_eq!(st.tau, 0.0);
    assert!((u[0] - (0.6 + 0.75)).abs() < 1e-9, "{u:?}");
    // the end of the last segment is the end of the route
    step(&mut tr, 10.0, [3.5, 1.0]);
    let (st, u) = step(&mut tr, 0.1, [6.5, 1.2]);
    assert_eq!((st.mode, st.segment), (Mode::Done, 1));
    assert_eq!(st.mode.code(), 2);
    assert!(u[0].abs() < 1e-9 && (u[1] + 0.4).abs() < 1e-9, "{u:?}");
}

#[test]
fn the_start_cell_is_the_named_one_or_the_first_that_holds_the_start() {
    let s = two_cells(Parameters::default());
    let b = bundle(&s, 2.0);
    assert_eq!(Tracker::start(&b, &[3.5, 1.0], None).unwrap().segment(), 0);
    assert_eq!(
        Tracker::start(&b, &[3.5, 1.0], Some(1)).unwrap().segment(),
        1
    );
    assert_eq!(Tracker::start(&b, &[5.0, 1.0], None).unwrap().segment(), 1);
    assert!(matches!(
        Tracker::start(&b, &[1.0, 1.0], Some(1)),
        Err(StartError::OutsideNamedCell(_))
    ));
    assert!(matches!(
        Tracker::start(&b, &[9.0, 1.0], None),
        Err(StartError::OutsideCells(_))
    ));
    assert!(matches!(
        Tracker::start(&b, &[1.0], None),
        Err(StartError::BadState(StepError::Dimension {
            expected: 2,
            got: 1
        }))
    ));
}

#[test]
fn bad_measurements_are_refused_without_changing_the_tracker() {
    let s = two_cells(Parameters::default());
    let b = bundle(&s, 2.0);
    let mut tr = Tracker::start(&b, &[1.0, 1.0], None).unwrap();
    let tau = tr.tau();
    let mut u = [0.0; 2];
    let mut short = [0.0; 1];
    assert_eq!(
        tr.step(0.1, &[f64::NAN, 1.0], &mut u),
        Err(StepError::NonFinite)
    );
    assert_eq!(tr.step(-0.1, &[1.0, 1.0], &mut u), Err(StepError::BadStep));
    assert_eq!(
        tr.step(f64::INFINITY, &[1.0, 1.0], &mut u),
        Err(StepError::BadStep)
    );
    assert_eq!(
        tr.step(0.1, &[1.0, 1.0], &mut short),
        Err(StepError::Dimension {
            expected: 2,
            got: 1
        })
    );
    assert_eq!(tr.tau(), tau);
    assert_eq!(
        [StepError::NonFinite.code(), StepError::BadStep.code()],
        [-2, -3]
    );
}

#[test]
fn the_governor_slows_near_the_tube_edge_and_pauses_outside_it() {
    let params = Parameters {
        certificate: Certificate::Tube { radius: 0.4 },
        ..Parameters::default()
    };
    let s = two_cells(params);
    let b = bundle(&s, 2.0);
    let g = Governor::default();
    assert_eq!(g.factor(0.1, 0.4, 0.0), 1.0);
    assert_eq!(g.factor(0.2, 0.4, 0.0), 1.0);
    assert!((g.factor(0.3, 0.4, 0.0) - 0.5).abs() < 1e-12);
    assert_eq!(g.factor(0.4, 0.4, 0.0), 0.0);
    assert_eq!(g.factor(1.0, 0.4, 0.0), 0.0);
    // where the disturbance alone can hold the error at 0.3, the clock slows only beyond it
    assert_eq!(g.factor(0.3, 0.4, 0.3), 1.0);
    assert!((g.factor(0.35, 0.4, 0.3) - 0.5).abs() < 1e-12);
    assert_eq!(g.factor(0.4, 0.4, 0.3), 0.0);
    // a settled error at the tube's edge: full speed inside, paused outside
    assert_eq!(g.factor(0.399, 0.4, 0.4), 1.0);
    assert_eq!(g.factor(0.4, 0.4, 0.4), 0.0);
    assert!(Governor::new(1.0).is_none() && Governor::new(-0.1).is_none());
    let mut tr = Tracker::start(&b, &[2.0, 1.0], None).unwrap();
    tr.set_governor(Some(g));
    let (st, _) = step(&mut tr, 0.1, [2.0, 1.3]);
    assert!(
        (st.rate - 0.5).abs() < 1e-9 && st.in_tube == Some(true),
        "{st:?}"
    );
    let tau = tr.tau();
    let (st, _) = step(&mut tr, 0.1, [2.0, 1.5]);
    assert_eq!((st.rate, st.in_tube), (0.0, Some(false)));
    assert_eq!(tr.tau(), tau, "paused outside the tube");
    // without the governor the clock runs on
    tr.set_governor(None);
    assert_eq!(step(&mut tr, 0.1, [2.0, 1.5]).0.rate, 1.0);
}

/// In a tube barely wider than the error the disturbance alone can hold (`β/γ = 0.35 m` in a
/// 0.4 m tube, γ = 2), the governor does not slow the clock below `β/γ`, though that is beyond
/// `slow_from · ρ = 0.2 m`: the robot under the largest covered disturbance keeps its speed.
#[test]
fn the_governor_does_not_slow_a_robot_the_disturbance_alone_holds_off_the_reference() {
    let params = Parameters {
        certificate: Certificate::Tube { radius: 0.4 },
        // single integrator, B = I: β = w̄ ‖(1, 1)‖₂ = 0.7
        disturbance_bound: 0.7 / 2f64.sqrt(),
        ..Parameters::default()
    };
    let s = two_cells(params);
    let b = bundle(&s, 2.0);
    assert!((b.disturbance_speed() / 2.0 - 0.35).abs() < 1e-12);
    let mut tr = Tracker::start(&b, &[2.0, 1.0], None).unwrap();
    tr.set_governor(Some(Governor::default()));
    let (st, _) = step(&mut tr, 0.1, [2.0, 1.34]);
    assert_eq!(st.rate, 1.0, "{st:?}");
    let mut p = [0.0; 2];
    let tau = tr.tau();
    tr.position_at(tau, &mut p);
    let (st, _) = step(&mut tr, 0.1, [p[0], 1.375]);
    assert!((st.rate - 0.5).abs() < 1e-6, "{st:?}");
}

/// A cell certificate covers a slower clock only down to its least rate: here the reference
/// leaves the top wall while the disturbance pushes toward it, so a paused reference near that
/// wall is not covered. At rates at or above `rate_floor` every wall condition holds (the
/// certificate at rate `s` is the one of the segment stretched to `T / s`); just below it the top
/// wall's fails. The tracker raises a lower request to the floor.
#[test]
fn a_cell_certificate_covers_the_rates_down_to_its_floor_and_the_tracker_keeps_to_them() {
    let params = Parameters {
        disturbance_bound: 0.5,
        ..Parameters::default()
    };
    let s = scenario(
        &[polygon(&[[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]])],
        &[(&[&[0.5, 1.9], &[3.5, 0.5]], 2.0)],
        params,
    );
    // γ = 4.5: each wall needs γ · (its least distance to a control point) ≥ its approach speed + w̄
    let gain = Gain::from_g(-DMatrix::identity(2, 2) * 4.5, s.dynamics(), 1);
    let problem = CellProblem::from_scenario(&s, 0);
    let c = check_gain(&problem, &gain);
    assert!(c.passed, "{:?}", c.slacks);
    let floor = rate_floor(&problem, &gain);
    // top wall: c = γ (max p_y − 2) + w̄ = 0.05 against V = −0.7 m/s: s ≥ 1/14
    assert!((floor - 1.0 / 14.0).abs() < 1e-9, "{floor}");
    let walls_hold = |rate: f64| {
        let mut stretched = problem.clone();
        stretched.segment = problem.segment.with_duration(2.0 / rate);
        check_gain(&stretched, &gain)
            .slacks
            .iter()
            .filter(|(c, _)| matches!(c, Constraint::Wall(_)))
            .all(|(_, slack)| *slack >= -1e-9)
    };
    assert!(walls_hold(1.0) && walls_hold(floor + 1e-6) && walls_hold(0.8));
    assert!(!walls_hold(floor - 1e-3));
    let controllers = [Controller { gain, gamma: 4.5 }];
    let b = bundle_of_controllers(&s, &controllers).unwrap();
    assert!((b.legs()[0].min_rate() - floor).abs() < 1e-15);
    let mut tr = Tracker::start(&b, &[0.5, 1.9], None).unwrap();
    tr.set_rate(0.0);
    assert!((step(&mut tr, 0.1, [0.5, 1.9]).0.rate - floor).abs() < 1e-15);
    // a tube certificate covers every rate
    let tube = two_cells(Parameters {
        certificate: Certificate::Tube { radius: 0.3 },
        ..Parameters::default()
    });
    assert!(bundle(&tube, 2.0)
        .legs()
        .iter()
        .all(|l| l.min_rate() == 0.0));
}

#[test]
fn a_bundle_needs_a_controller_for_every_cell() {
    let s = two_cells(Parameters::default());
    let one = [Controller {
        gain: Gain::from_g(-DMatrix::identity(2, 2), s.dynamics(), 2),
        gamma: 1.0,
    }];
    assert_eq!(
        bundle_of_controllers(&s, &one),
        Err(BundleError::NotCertified { cells: vec![1] })
    );
}

#[test]
fn a_bundle_rebuilt_from_its_parts_is_the_same_and_bad_parts_are_refused_with_pointers() {
    let s = two_cells(Parameters::default());
    let b = bundle(&s, 2.0);
    let parts = |b: &Bundle| BundleParts {
        scenario_id: b.scenario_id().to_string(),
        dynamics: b.dynamics().clone(),
        certificate: b.certificate(),
        clearance: b.clearance(),
        disturbance_bound: b.disturbance_bound(),
        max_input: b.max_input(),
        max_speed: b.max_speed(),
        switch_tolerance: b.switch_tolerance(),
        legs: b
            .legs()
            .iter()
            .map(|l| LegParts {
                segment: l.segment().clone(),
                law: l.law().clone(),
                gamma: l.gamma(),
                min_rate: l.min_rate(),
                cell: l.cell().clone(),
            })
            .collect(),
    };
    assert_eq!(Bundle::from_parts(parts(&b)).unwrap(), b);
    let mut bad = parts(&b);
    bad.legs[1].gamma = -1.0;
    bad.legs[0].min_rate = 1.5;
    bad.legs[1].segment = bad.legs[1]
        .segment
        .translated(&nalgebra::DVector::from_vec(vec![0.1, 0.0]));
    let err = Bundle::from_parts(bad).unwrap_err();
    let pointers: Vec<&str> = err.errors().iter().map(|e| e.pointer.as_str()).collect();
    assert_eq!(
        pointers,
        [
            "/segments/0/min_rate",
            "/segments/1/control_points/0",
            "/segments/1/gamma"
        ]
    );
}

/// A paused clock does not stop the rules of the segment's end: at `τ = T` with the rate at 0 the
/// robot still switches once it is in the next cell, and a step of `dt = 0` gives the command
/// without moving the clock.
#[test]
fn a_paused_clock_still_switches_at_the_segment_end_and_a_zero_step_moves_nothing() {
    let s = two_cells(Parameters::default());
    let b = bundle(&s, 2.0);
    let mut tr = Tracker::start(&b, &[0.5, 1.0], None).unwrap();
    step(&mut tr, 10.0, [3.5, 1.0]);
    assert_eq!(tr.tau(), 4.0);
    assert_eq!(tr.set_rate(0.0), 0.0);
    let (st, _) = step(&mut tr, 0.1, [3.5, 1.0]);
    assert_eq!(
        (st.mode, st.segment, st.switched),
        (Mode::Tracking, 1, true)
    );
    assert_eq!((st.rate, tr.tau()), (0.0, 0.0));
    tr.set_rate(1.0);
    let (st, u) = step(&mut tr, 0.0, [3.5, 1.0]);
    assert_eq!((st.rate, tr.tau()), (1.0, 0.0));
    // on the reference at its start: the command is the feed-forward only
    assert!((u[0] - 0.75).abs() < 1e-9 && u[1].abs() < 1e-9, "{u:?}");
}

/// The tracker in one dimension: two intervals overlapping in [3, 4], a route from 0.5 to 6.5.
#[test]
fn the_tracker_runs_a_one_dimensional_route() {
    let s = scenario(
        &[
            halfspaces(&[&[1.0], &[-1.0]], &[4.0, 0.0]),
            halfspaces(&[&[1.0], &[-1.0]], &[7.0, -3.0]),
        ],
        &[(&[&[0.5], &[3.5]], 3.0), (&[&[3.5], &[6.5]], 3.0)],
        Parameters::default(),
    );
    let controllers: Vec<Controller> = s
        .segments()
        .iter()
        .map(|seg| Controller {
            gain: Gain::from_g(-DMatrix::identity(1, 1) * 2.0, s.dynamics(), seg.degree()),
            gamma: 2.0,
        })
        .collect();
    let b = bundle_of_controllers(&s, &controllers).unwrap();
    let mut tr = Tracker::start(&b, &[2.0], None).unwrap();
    assert!((tr.tau() - 1.5).abs() < 1e-9, "{}", tr.tau());
    let mut u = [0.0];
    let st = tr.step(0.5, &[2.2], &mut u).unwrap();
    // u = −2 (2.2 − 2) + 1 m/s
    assert!(
        (u[0] - 0.6).abs() < 1e-9 && (st.clearance - 1.8).abs() < 1e-12,
        "{u:?} {st:?}"
    );
    tr.step(10.0, &[3.4], &mut u).unwrap();
    let st = tr.step(0.1, &[3.4], &mut u).unwrap();
    assert_eq!((st.segment, st.switched), (1, true));
    tr.step(10.0, &[6.5], &mut u).unwrap();
    let st = tr.step(0.1, &[6.5], &mut u).unwrap();
    assert_eq!(st.mode, Mode::Done);
    assert!(u[0].abs() < 1e-12);
}
