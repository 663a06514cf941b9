//! Fleets planned end to end on small maps: the single-robot planner, the schedule search and
//! the separation report together.

use super::*;
use crate::scenario::Certificate;
use crate::synthesis::SolveEach;
use crate::testing::{fleet_robot as robot, map_space as map, plus_aisles as plus};

/// A main aisle 4 m wide along y ∈ [0, 4] and a side aisle 3 m wide up from x ∈ [8, 11].
fn tee() -> PlanSpace {
    map(vec![vec![
        (0.0, 0.0),
        (20.0, 0.0),
        (20.0, 4.0),
        (11.0, 4.0),
        (11.0, 12.0),
        (8.0, 12.0),
        (8.0, 4.0),
        (0.0, 4.0),
    ]])
}

fn fleet(space: PlanSpace, robots: Vec<FleetRobot>) -> Result<FleetPlan, PlanError> {
    let problem = FleetProblem::new(
        space,
        Dynamics::single_integrator(2),
        robots,
        &Limits::default(),
    )?;
    plan_fleet(
        &problem,
        &FleetSettings::default(),
        &SolveEach,
        &Cancel::never(),
    )
}

/// Both robots' tracks, and the smallest distance of their references without any schedule.
fn unscheduled_distance(plan: &FleetPlan, i: usize, j: usize) -> f64 {
    let track = |k: usize| {
        let segs = plan.members[k].plan.scenario.segments();
        Track::new(segs, &Schedule::from_waits(&[], &[]))
    };
    let cancel = Cancel::never();
    separation::closest(&track(i), &track(j), &mut Work::new(1_000_000, &cancel))
        .unwrap()
        .distance
}

fn margin_holds(plan: &FleetPlan) {
    let s = plan.separation.expect("two robots have a separation");
    assert!(
        s.lower_bound >= 0.0 && s.min_margin >= s.lower_bound,
        "{s:?}"
    );
}

#[test]
fn a_crossing_at_a_cross_aisle_is_solved_by_a_start_delay() {
    let plan = fleet(
        plus(),
        vec![
            robot("east", (5.0, 5.0), (19.0, 5.0)),
            robot("north", (10.0, 0.8), (10.0, 9.2)),
        ],
    )
    .unwrap();
    margin_holds(&plan);
    // the first robot is never delayed; the second needs it: on their plans alone they meet
    assert_eq!(plan.members[0].schedule.start_delay, 0.0);
    assert!(plan.members[0].schedule.holds.is_empty());
    assert!(unscheduled_distance(&plan, 0, 1) < 1.0);
    let s = &plan.members[1].schedule;
    assert!(s.start_delay > 0.0 || !s.holds.is_empty(), "{s:?}");
}

#[test]
fn a_head_on_encounter_waits_in_the_side_aisle() {
    let plan = fleet(
        tee(),
        vec![
            robot("through", (1.0, 2.0), (19.0, 2.0)),
            robot("joining", (9.5, 10.0), (2.0, 2.0)),
        ],
    )
    .unwrap();
    margin_holds(&plan);
    assert!(unscheduled_distance(&plan, 0, 1) < 1.0);
    let s = &plan.members[1].schedule;
    assert!(s.start_delay > 0.0 || !s.holds.is_empty(), "{s:?}");
}

#[test]
fn a_goal_on_another_route_is_passed_around_where_the_aisle_leaves_room() {
    // "first" parks at (10, 2), in the middle of the 4 m aisle that "second" must run through:
    // waiting cannot help, so "second" is routed around it
    let plan = fleet(
        tee(),
        vec![
            robot("first", (9.5, 10.0), (10.0, 2.0)),
            robot("second", (1.0, 2.0), (19.0, 2.0)),
        ],
    )
    .unwrap();
    assert!(plan.members[0].avoids.is_empty());
    assert_eq!(plan.members[1].avoids, ["first"]);
    let s = plan.separation.unwrap();
    assert!(
        s.lower_bound >= 0.0 && s.min_margin >= s.lower_bound,
        "{s:?}"
    );
}

#[test]
fn a_robot_that_cannot_leave_before_another_arrives_beside_it_is_refused_naming_both() {
    // "first" comes down to (10, 2), 0.8 m from where "second" waits to cross its path
    let err = fleet(
        tee(),
        vec![
            robot("first", (10.0, 3.2), (10.0, 2.0)),
            robot("second", (10.8, 2.0), (1.0, 2.0)),
        ],
    )
    .unwrap_err();
    let PlanError::Invalid(inv) = err else {
        panic!("{err:?}")
    };
    let e = &inv.errors()[0];
    assert_eq!(e.code, ErrorCode::NotSeparable, "{e:?}");
    assert_eq!(e.pointer, "/robots/1");
    for part in [
        "`second`",
        "`first`",
        "waiting at its start",
        "t = ",
        "(10.80, 2.00)",
    ] {
        assert!(e.message.contains(part), "{part}: {}", e.message);
    }
}

#[test]
fn bad_fleets_are_refused_with_pointers() {
    let mut cell = robot("c", (1.0, 1.0), (5.0, 1.0));
    cell.params.certificate = Certificate::Cell;
    let inv = FleetProblem::new(
        tee(),
        Dynamics::single_integrator(2),
        vec![
            robot("a", (1.0, 2.0), (19.0, 2.0)),
            robot("a", (3.0, 2.0), (19.5, 2.5)),
            robot("b", (1.5, 2.5), (15.0, 2.0)),
            cell,
        ],
        &Limits::default(),
    )
    .unwrap_err();
    let got: Vec<(ErrorCode, &str)> = inv
        .errors()
        .iter()
        .map(|e| (e.code, e.pointer.as_str()))
        .collect();
    assert!(
        got.contains(&(ErrorCode::DuplicateId, "/robots/1/id")),
        "{got:?}"
    );
    assert!(
        got.contains(&(ErrorCode::TooClose, "/robots/1/goal")),
        "{got:?}"
    );
    assert!(
        got.contains(&(ErrorCode::TooClose, "/robots/2/start")),
        "{got:?}"
    );
    assert!(
        got.contains(&(ErrorCode::TubeRequired, "/robots/3/parameters/certificate")),
        "{got:?}"
    );
    let many = vec![robot("x", (1.0, 2.0), (19.0, 2.0)); 3];
    let limits = Limits {
        max_fleet_robots: 2,
        ..Limits::default()
    };
    let inv = FleetProblem::new(tee(), Dynamics::single_integrator(2), many, &limits).unwrap_err();
    assert_eq!(inv.errors()[0].code, ErrorCode::TooLarge);
    // a start outside the map points into the robot
    let err = fleet(tee(), vec![robot("out", (30.0, 2.0), (19.0, 2.0))]).unwrap_err();
    let PlanError::Invalid(inv) = err else {
        panic!("{err:?}")
    };
    assert_eq!(inv.errors()[0].pointer, "/robots/0/start");
}

#[test]
fn a_cancelled_fleet_stops() {
    let problem = FleetProblem::new(
        plus(),
        Dynamics::single_integrator(2),
        vec![robot("a", (5.0, 5.0), (19.0, 5.0))],
        &Limits::default(),
    )
    .unwrap();
    let gone = Cancel::new(None);
    gone.cancel();
    let r = plan_fleet(&problem, &FleetSettings::default(), &SolveEach, &gone);
    assert!(matches!(r, Err(PlanError::Cancelled(_))), "{r:?}");
}

/// Simulated together with uniform noise at the disturbance bound and starts anywhere in their
/// tubes, the robots of a crossing and of a head-on encounter never touch each other or a wall,
/// every one holds its tube and arrives.
#[test]
fn simulated_fleets_under_noise_at_the_bound_keep_apart() {
    use crate::fleet::rollout::{simulate_fleet, FleetRolloutSpec, FleetStart};
    use crate::rollout::{Model, Noise};
    for (space, robots) in [
        (
            plus(),
            vec![
                robot("east", (5.0, 5.0), (19.0, 5.0)),
                robot("north", (10.0, 0.8), (10.0, 9.2)),
            ],
        ),
        (
            tee(),
            vec![
                robot("through", (1.0, 2.0), (19.0, 2.0)),
                robot("joining", (9.5, 10.0), (2.0, 2.0)),
            ],
        ),
    ] {
        let problem = FleetProblem::new(
            space,
            Dynamics::single_integrator(2),
            robots,
            &Limits::default(),
        )
        .unwrap();
        let plan = plan_fleet(
            &problem,
            &FleetSettings::default(),
            &SolveEach,
            &Cancel::never(),
        )
        .unwrap();
        for seed in 0..3 {
            let spec = FleetRolloutSpec {
                dt: 0.01,
                extra: 10.0,
                noise: Some(Noise::Uniform { bound: 0.05, seed }),
                model: Model::Integrator,
                start: FleetStart::Tube { seed: 100 + seed },
                sample_every: 1,
            };
            let r = simulate_fleet(&problem, &plan, &spec, &Cancel::never()).unwrap();
            assert_eq!(r.agents.len(), 2);
            assert_eq!(
                (r.wall_collisions, r.robot_contacts, r.arrived),
                (0, 0, 2),
                "{:?}",
                r.pairs
            );
            assert!(r.agents.iter().all(|a| a.tube_held == Some(true)));
            // the robots come close (their footprints within 0.6 m): the test is not vacuous
            assert!(r.pairs[0].min_distance < 0.6, "{:?}", r.pairs);
        }
    }
}

#[test]
fn robots_are_planned_by_priority_then_in_order() {
    let mut robots: Vec<FleetRobot> = [(0, 1.0), (2, 3.0), (1, 5.0), (2, 7.0)]
        .iter()
        .enumerate()
        .map(|(i, &(_, x))| robot(&format!("r{i}"), (x, 2.0), (x + 12.0, 2.0)))
        .collect();
    for (r, p) in robots.iter_mut().zip([0, 2, 1, 2]) {
        r.priority = p;
    }
    let problem = FleetProblem::new(
        tee(),
        Dynamics::single_integrator(2),
        robots,
        &Limits::default(),
    )
    .unwrap();
    assert_eq!(problem.order(), [1, 3, 2, 0]);
}
