//! Fleets planned end to end on small maps: the single-robot planner, the schedule search and
//! the separation report together.

use super::*;
use crate::scenario::Certificate;
use crate::synthesis::{CellStatus, SolveEach};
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

fn margin_holds(plan: &FleetPlan) {
    let s = plan.separation.expect("two robots have a separation");
    assert!(
        s.lower_bound >= 0.0 && s.min_margin >= s.lower_bound,
        "{s:?}"
    );
}

#[test]
fn a_crossing_at_a_cross_aisle_is_solved_by_waiting_or_stepping_aside() {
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
    // their routes cross: the second waits or steps aside, and they come close
    let second = &plan.members[1];
    assert!(second.arrival >= second.alone - 1e-9);
    assert!(
        plan.separation.unwrap().min_margin < 2.0,
        "{:?}",
        plan.separation
    );
}

#[test]
fn a_head_on_encounter_in_a_wide_aisle_is_passed_side_by_side() {
    let plan = fleet(
        tee(),
        vec![
            robot("through", (1.0, 2.0), (19.0, 2.0)),
            robot("joining", (9.5, 10.0), (2.0, 2.0)),
        ],
    )
    .unwrap();
    margin_holds(&plan);
    // the aisle is 4 m wide: they pass side by side, on lanes of the roadmap, and come close
    assert!(
        plan.separation.unwrap().min_margin < 1.5,
        "{:?}",
        plan.separation
    );
}

#[test]
fn a_goal_on_another_route_is_passed_around_where_the_aisle_leaves_room() {
    // "first" parks at (10, 2), in the middle of the 4 m aisle that "second" must run through:
    // "second" passes beside it, on another lane of the roadmap
    let plan = fleet(
        tee(),
        vec![
            robot("first", (9.5, 10.0), (10.0, 2.0)),
            robot("second", (1.0, 2.0), (19.0, 2.0)),
        ],
    )
    .unwrap();
    margin_holds(&plan);
    let goal = nalgebra::DVector::from_vec(vec![10.0, 2.0]);
    let track = Track::new(
        plan.members[1].plan.scenario.segments(),
        &plan.members[1].schedule,
    );
    let near = (0..=2000)
        .map(|k| (track.at(k as f64 * 0.05) - &goal).norm())
        .fold(f64::INFINITY, f64::min);
    assert!(near >= 1.0 - 1e-9, "{near}");
}

#[test]
fn a_robot_that_cannot_leave_before_another_arrives_beside_it_is_planned_first() {
    // "first" comes down to (10, 2), 0.8 m from where "second" waits to cross its path: in the
    // request's order "second" is blocked, so the order is revised and "second" goes first
    let plan = fleet(
        tee(),
        vec![
            robot("first", (10.0, 3.2), (10.0, 2.0)),
            robot("second", (10.8, 2.0), (1.0, 2.0)),
        ],
    )
    .unwrap();
    margin_holds(&plan);
    assert_eq!(plan.order, [1, 0]);
    assert!(plan.replans >= 1);
}

/// A hall 20 m long whose aisle is wide enough for two robots side by side (2.2 m for robots of
/// reach 0.5 m): two robots swapping its ends pass each other.
#[test]
fn two_robots_swapping_the_ends_of_a_two_lane_aisle_pass_each_other() {
    let hall = map(vec![vec![(0.0, 0.0), (20.0, 0.0), (20.0, 2.2), (0.0, 2.2)]]);
    let plan = fleet(
        hall,
        vec![
            robot("east", (1.0, 1.1), (19.0, 1.1)),
            robot("west", (19.0, 1.1), (1.0, 1.1)),
        ],
    )
    .unwrap();
    margin_holds(&plan);
    for m in &plan.members {
        assert!(m
            .plan
            .solution
            .cells
            .iter()
            .all(|c| c.status == CellStatus::Certified));
        // neither waits for the other to leave the hall: they pass, delayed by little
        assert!(m.arrival < 2.0 * m.alone, "{} vs {}", m.arrival, m.alone);
    }
}

/// A one-lane corridor 20 m long (1.2 m for robots of reach 0.5 m) with a bay 1.2 m wide whose
/// middle is `at` m from its west end.
fn corridor_with_bay_at(at: f64) -> PlanSpace {
    map(vec![vec![
        (0.0, 0.0),
        (20.0, 0.0),
        (20.0, 1.2),
        (at + 0.6, 1.2),
        (at + 0.6, 2.6),
        (at - 0.6, 2.6),
        (at - 0.6, 1.2),
        (0.0, 1.2),
    ]])
}

fn corridor_with_bay() -> PlanSpace {
    corridor_with_bay_at(6.0)
}

/// The robots swapping the ends of a one-lane corridor pass by one of them waiting in its bay;
/// without the bay they cannot, and the refusal names both and the corridor.
#[test]
fn a_one_lane_corridor_is_passed_by_waiting_in_its_bay_and_refused_without() {
    let with_bay = corridor_with_bay();
    let swap = || {
        vec![
            robot("east", (1.0, 0.6), (19.0, 0.6)),
            robot("west", (19.0, 0.6), (1.0, 0.6)),
        ]
    };
    let plan = fleet(with_bay, swap()).unwrap();
    margin_holds(&plan);
    // one of them goes into the bay (above the corridor's lane) and waits there
    let up = plan
        .members
        .iter()
        .any(|m| m.plan.scenario.segments().iter().any(|s| s.last()[1] > 1.5));
    assert!(up, "nobody used the bay");
    let without = map(vec![vec![(0.0, 0.0), (20.0, 0.0), (20.0, 1.2), (0.0, 1.2)]]);
    let err = fleet(without, swap()).unwrap_err();
    let PlanError::Invalid(inv) = err else {
        panic!("{err:?}")
    };
    let e = &inv.errors()[0];
    assert_eq!(e.code, ErrorCode::NotSeparable, "{e:?}");
    assert!(
        e.message.contains("`east`") && e.message.contains("`west`"),
        "{}",
        e.message
    );
    assert!(e.message.contains("y ∈ [0.00, 1.20]"), "{}", e.message);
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
    let mut still = robot("s", (1.0, 2.0), (19.0, 2.0));
    still.speed = 0.0;
    let inv = FleetProblem::new(
        tee(),
        Dynamics::single_integrator(2),
        vec![still],
        &Limits::default(),
    )
    .unwrap_err();
    assert_eq!(
        (inv.errors()[0].code, inv.errors()[0].pointer.as_str()),
        (ErrorCode::NonPositive, "/robots/0/speed")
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
            corridor_with_bay(),
            vec![
                robot("east", (1.0, 0.6), (19.0, 0.6)),
                robot("west", (19.0, 0.6), (1.0, 0.6)),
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
            // the robots come close (their footprints within 1 m): the test is not vacuous
            assert!(r.pairs[0].min_distance < 1.0, "{:?}", r.pairs);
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

#[test]
fn a_fleet_over_its_work_estimate_is_refused_before_any_search() {
    let problem = FleetProblem::new(
        tee(),
        Dynamics::single_integrator(2),
        vec![
            robot("a", (1.0, 2.0), (19.0, 2.0)),
            robot("b", (9.5, 10.0), (2.0, 2.0)),
        ],
        &Limits::default(),
    )
    .unwrap();
    let settings = FleetSettings {
        max_fleet_work: 10,
        ..FleetSettings::default()
    };
    let err = plan_fleet(&problem, &settings, &SolveEach, &Cancel::never()).unwrap_err();
    let PlanError::Invalid(inv) = err else {
        panic!("{err:?}")
    };
    let e = &inv.errors()[0];
    assert_eq!(
        (e.code, e.pointer.as_str()),
        (ErrorCode::TooLarge, "/robots")
    );
    assert!(e.message.contains("robot-nodes"), "{}", e.message);
}
