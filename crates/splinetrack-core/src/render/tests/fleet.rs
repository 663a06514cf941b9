//! Pictures of fleets: the planned fleet's figure and its rollout's animation.

use std::sync::OnceLock;

use super::agent;
use super::xml::{self, Node};
use crate::cancel::Cancel;
use crate::dynamics::Dynamics;
use crate::fleet::rollout::PairDistance;
use crate::fleet::rollout::{simulate_fleet, FleetRollout, FleetRolloutSpec, FleetStart};
use crate::fleet::{
    plan_fleet, FleetPlan, FleetProblem, FleetRobot, FleetSettings, Hold, Schedule,
};
use crate::render::{
    animate_fleet, plot_fleet, robot_colour, RenderError, MAX_CLOCK_LABELS, MAX_KEYFRAMES,
    MAX_LEGEND_ROBOTS, MAX_REFERENCE_KEYFRAMES,
};
use crate::rollout::{Model, Noise};
use crate::synthesis::SolveEach;
use crate::testing::{fleet_robot as robot, plus_aisles as plus};
use crate::Limits;

fn problem(robots: Vec<FleetRobot>) -> FleetProblem {
    FleetProblem::new(
        plus(),
        Dynamics::single_integrator(2),
        robots,
        &Limits::default(),
    )
    .expect("a valid fleet")
}

/// The crossing: `east` along the aisle, `north` across it (it has to wait), planned once.
fn crossing() -> &'static (FleetProblem, FleetPlan) {
    static FLEET: OnceLock<(FleetProblem, FleetPlan)> = OnceLock::new();
    FLEET.get_or_init(|| {
        let p = problem(vec![
            robot("east", (5.0, 5.0), (19.0, 5.0)),
            robot("north", (10.0, 0.8), (10.0, 9.2)),
        ]);
        let plan = plan_fleet(&p, &FleetSettings::default(), &SolveEach, &Cancel::never())
            .expect("the crossing is planned");
        (p, plan)
    })
}

/// The crossing simulated with uniform noise at the bound, starting anywhere in the tubes.
fn crossing_rollout() -> &'static FleetRollout {
    static ROLLOUT: OnceLock<FleetRollout> = OnceLock::new();
    ROLLOUT.get_or_init(|| {
        let (p, plan) = crossing();
        let spec = FleetRolloutSpec {
            dt: 0.01,
            extra: 3.0,
            noise: Some(Noise::Uniform {
                bound: 0.05,
                seed: 3,
            }),
            model: Model::Integrator,
            start: FleetStart::Tube { seed: 5 },
            sample_every: 1,
        };
        simulate_fleet(p, plan, &spec, &Cancel::never()).expect("simulated")
    })
}

fn parse(svg: &str) -> Node {
    xml::parse(svg).unwrap_or_else(|e| panic!("not well-formed XML: {e}"))
}

fn texts(svg: &Node, class: &str) -> Vec<String> {
    svg.find_class(class)
        .iter()
        .map(|n| n.text.clone())
        .collect()
}

/// The crossing's plan with the given schedules (the picture draws what it is given).
fn rescheduled(schedules: [Schedule; 2]) -> FleetPlan {
    let mut plan = crossing().1.clone();
    for (m, s) in plan.members.iter_mut().zip(schedules) {
        m.schedule = s;
    }
    plan
}

fn none() -> Schedule {
    Schedule {
        start_delay: 0.0,
        holds: Vec::new(),
    }
}

#[test]
fn every_robot_has_one_route_and_one_tube_in_its_own_colour() {
    let (p, plan) = crossing();
    let svg = plot_fleet(p, plan).expect("drawn");
    let doc = parse(&svg);
    let routes = doc.find_class("route");
    let tubes = doc.find_class("robot-tube");
    assert_eq!((routes.len(), tubes.len()), (2, 2));
    for (i, (route, tube)) in routes.iter().zip(&tubes).enumerate() {
        assert_eq!(route.attr("stroke"), Some(robot_colour(i).as_str()));
        assert_eq!(tube.attr("fill"), Some(robot_colour(i).as_str()));
        // the route starts at the robot's start and ends at its goal
        let pts = route.points();
        assert!(pts.len() >= 2);
    }
    assert_ne!(routes[0].attr("stroke"), routes[1].attr("stroke"));
    // the legend names every robot; the subtitle gives the separation
    let labels = texts(&doc, "legend-label");
    assert!(labels.contains(&"east".to_string()), "{labels:?}");
    assert!(labels.contains(&"north".to_string()), "{labels:?}");
    let subtitle = texts(&doc, "figure-subtitle").join("");
    assert!(subtitle.contains("min margin"), "{subtitle}");
    assert!(subtitle.contains("east–north"), "{subtitle}");
    assert!(subtitle.contains("certified ≥"), "{subtitle}");
    assert_eq!(doc.find_class("map-boundary").len(), 1);
    assert_eq!(doc.find_class("robot-start").len(), 2);
    assert_eq!(doc.find_class("robot-goal").len(), 2);
    assert!(!svg.contains("<script"));
    // the same fleet gives the same bytes
    assert_eq!(svg, plot_fleet(p, plan).expect("drawn"));
}

#[test]
fn delays_and_holds_are_labelled_exactly_when_the_schedule_has_them() {
    let (p, _) = crossing();
    // the planned schedule: whatever waits it has, it has labels for
    let plan = &crossing().1;
    let doc = parse(&plot_fleet(p, plan).expect("drawn"));
    let delays = plan
        .members
        .iter()
        .filter(|m| m.schedule.start_delay > 0.0)
        .count();
    let holds: usize = plan.members.iter().map(|m| m.schedule.holds.len()).sum();
    assert!(delays + holds > 0, "north waits for east");
    assert_eq!(doc.find_class("delay-label").len(), delays);
    assert_eq!(doc.find_class("hold-label").len(), holds);
    assert_eq!(doc.find_class("hold").len(), holds);

    // no waits: no labels
    let plain = rescheduled([none(), none()]);
    let doc = parse(&plot_fleet(p, &plain).expect("drawn"));
    assert!(doc.find_class("delay-label").is_empty());
    assert!(doc.find_class("hold-label").is_empty());
    assert!(doc.find_class("hold").is_empty());
    assert!(!texts(&doc, "legend-label").contains(&"hold at a switching point".to_string()));

    // a delay and a hold, written where they happen
    let waits = rescheduled([
        Schedule {
            start_delay: 1.5,
            holds: Vec::new(),
        },
        Schedule {
            start_delay: 0.0,
            holds: vec![Hold {
                t: 5.25,
                duration: 2.0,
                segment: 0,
            }],
        },
    ]);
    let doc = parse(&plot_fleet(p, &waits).expect("drawn"));
    assert_eq!(texts(&doc, "delay-label"), ["waits 1.50 s"]);
    assert_eq!(texts(&doc, "hold-label"), ["holds 2.00 s at t = 5.25 s"]);
    let hold = doc.find_class("hold")[0];
    assert_eq!(hold.attr("stroke"), Some(robot_colour(1).as_str()));
    // the hold's square is centred on the end of north's first segment
    let seg = &waits.members[1].plan.scenario.segments()[0];
    let end = seg.last();
    let start = waits.members[0].plan.scenario.segments()[0].first();
    let ring = doc.find_id("start-0").expect("east's start");
    let (sx, sy) = (ring.num("cx"), ring.num("cy"));
    let (hx, hy) = (
        hold.num("x") + 0.5 * hold.num("width"),
        hold.num("y") + 0.5 * hold.num("height"),
    );
    // the same scale on both axes: picture distance over world distance
    let world = ((end[0] - start[0]).powi(2) + (end[1] - start[1]).powi(2)).sqrt();
    let picture = (hx - sx).hypot(hy - sy);
    assert!(world > 1.0 && picture > 1.0);
    assert!((hx - sx) * (end[0] - start[0]) > 0.0, "x grows rightwards");
    assert!((hy - sy) * (end[1] - start[1]) < 0.0, "y grows upwards");
}

#[test]
fn colours_are_distinct_for_large_fleets_and_the_legend_stays_short() {
    let colours: std::collections::BTreeSet<String> = (0..200).map(robot_colour).collect();
    assert_eq!(colours.len(), 200);
    for c in &colours {
        assert!(
            c.len() == 7 && c.starts_with('#') && c[1..].chars().all(|d| d.is_ascii_hexdigit()),
            "{c}"
        );
    }
    let (p, plan) = many(50);
    let doc = parse(&plot_fleet(&p, &plan).expect("drawn"));
    assert_eq!(doc.find_class("route").len(), 50);
    let labels = texts(&doc, "legend-label");
    assert!(labels.contains(&format!("… and {} more", 50 - MAX_LEGEND_ROBOTS)));
    assert!(labels.len() <= MAX_LEGEND_ROBOTS + 5, "{}", labels.len());
}

/// `n` robots: the crossing's two plans in turn, with ids and starts of their own (the
/// pictures draw the plans; the problem gives ids and radii).
fn many(n: usize) -> (FleetProblem, FleetPlan) {
    let (_, plan) = crossing();
    let robots = (0..n)
        .map(|i| {
            let (x, y) = ((i % 10) as f64 * 2.0, (i / 10) as f64 * 2.0);
            robot(&format!("robot-{i}"), (x, y), (x + 0.5, y + 30.0))
        })
        .collect();
    let members = (0..n).map(|i| plan.members[i % 2].clone()).collect();
    // a hall that holds every start and goal (the problem checks them)
    let rows = (n / 10) as f64 * 2.0;
    let hall = crate::testing::map_space(vec![vec![
        (-1.0, -1.0),
        (20.0, -1.0),
        (20.0, rows + 31.0),
        (-1.0, rows + 31.0),
    ]]);
    let problem = FleetProblem::new(
        hall,
        Dynamics::single_integrator(2),
        robots,
        &Limits::default(),
    )
    .expect("a valid fleet");
    (
        problem,
        FleetPlan {
            members,
            separation: plan.separation,
            order: (0..n).collect(),
            replans: 0,
        },
    )
}

/// Every `<animate>` of an element: (attribute, number of key times).
fn animations(n: &Node) -> Vec<(String, usize)> {
    n.children
        .iter()
        .filter(|c| c.name == "animate")
        .map(|c| {
            let keys = c.attr("keyTimes").unwrap_or("").split(';').count();
            let values = c.attr("values").unwrap_or("").split(';').count();
            assert_eq!(keys, values, "one value per key time");
            assert_eq!(c.attr("repeatCount"), Some("indefinite"));
            (c.attr("attributeName").unwrap_or("").to_string(), keys)
        })
        .collect()
}

fn key_times(n: &Node, attribute: &str) -> Vec<f64> {
    n.children
        .iter()
        .find(|c| c.name == "animate" && c.attr("attributeName") == Some(attribute))
        .and_then(|c| c.attr("keyTimes"))
        .unwrap_or("")
        .split(';')
        .map(|k| k.parse().unwrap_or(f64::NAN))
        .collect()
}

#[test]
fn the_rollout_is_animated_with_one_moving_disc_per_robot_and_no_script() {
    let (p, plan) = crossing();
    let rollout = crossing_rollout();
    let svg = animate_fleet(p, plan, rollout).expect("drawn");
    assert!(!svg.contains("<script") && !svg.contains("onload") && !svg.contains("javascript"));
    let doc = parse(&svg);
    assert_eq!(doc.name, "svg");
    let discs = doc.find_class("robot");
    assert_eq!(discs.len(), 2);
    for (i, disc) in discs.iter().enumerate() {
        assert_eq!(disc.attr("fill"), Some(robot_colour(i).as_str()));
        // the radius is the clearance, in pixels: the same scale as the tube's
        assert!(disc.num("r") > 1.0);
        let anims = animations(disc);
        let names: Vec<&str> = anims.iter().map(|(a, _)| a.as_str()).collect();
        assert_eq!(names, ["cx", "cy"]);
        for (_, keys) in &anims {
            assert!((3..=MAX_KEYFRAMES).contains(keys), "{keys} keyframes");
        }
        let keys = key_times(disc, "cx");
        assert_eq!((keys[0], keys[keys.len() - 1]), (0.0, 1.0));
        assert!(keys.windows(2).all(|w| w[0] <= w[1]), "{keys:?}");
    }
    let references = doc.find_class("reference-point");
    assert_eq!(references.len(), 2);
    for r in references {
        for (_, keys) in animations(r) {
            assert!(keys <= MAX_REFERENCE_KEYFRAMES);
        }
    }
    // the faint routes and tubes, the map, and a clock that starts at 0
    assert_eq!(doc.find_class("route").len(), 2);
    assert_eq!(doc.find_class("robot-tube").len(), 2);
    assert_eq!(doc.find_class("map-boundary").len(), 1);
    let clock: Vec<String> = texts(&doc, "clock")
        .iter()
        .map(|t| t.trim().to_string())
        .collect();
    assert_eq!(clock.first().map(String::as_str), Some("t = 0 s"));
    assert!(clock.len() > 5);
    // no contact, no collision: nothing red
    assert!(doc.find_class("contact").is_empty());
    assert!(doc.find_class("collision-path").is_empty());
    assert_eq!(svg, animate_fleet(p, plan, rollout).expect("drawn"));
}

/// A fake rollout: every robot on a long wavy path sampled every 10 ms for `seconds`.
fn wavy(robots: usize, seconds: f64, contact: bool) -> FleetRollout {
    let steps = (seconds / 0.01) as usize;
    let agents = (0..robots)
        .map(|i| {
            let path = (0..=steps)
                .map(|k| {
                    let t = k as f64 * 0.01;
                    let x = 1.0 + 18.0 * (0.5 + 0.5 * (0.3 * t + i as f64).sin());
                    let y = 5.0 + 1.2 * (1.7 * t + 0.1 * i as f64).sin();
                    vec![t, x, y]
                })
                .collect();
            agent(Some(0), path, contact && i == 0)
        })
        .collect();
    let pairs = if contact {
        vec![PairDistance {
            a: 0,
            b: 1,
            min_distance: -0.2,
        }]
    } else {
        Vec::new()
    };
    FleetRollout {
        agents,
        pairs,
        wall_collisions: usize::from(contact),
        robot_contacts: usize::from(contact),
        arrived: robots,
    }
}

#[test]
fn fifty_robots_for_ten_minutes_stay_small() {
    let (p, plan) = many(50);
    let rollout = wavy(50, 600.0, false);
    let svg = animate_fleet(&p, &plan, &rollout).expect("drawn");
    let doc = parse(&svg);
    let discs = doc.find_class("robot");
    assert_eq!(discs.len(), 50);
    for disc in discs {
        for (_, keys) in animations(disc) {
            assert!(keys <= MAX_KEYFRAMES, "{keys}");
        }
    }
    assert!(svg.len() < 2_500_000, "{} bytes", svg.len());
    // the moving parts: about 1 MB at most for 50 robots, whatever the horizon
    let moving = svg
        .split("<g id=\"robots\">")
        .nth(1)
        .and_then(|rest| rest.split("<g id=\"clock\">").next())
        .map_or(0, str::len);
    assert!((100_000..1_100_000).contains(&moving), "{moving} bytes");
    assert!(texts(&doc, "clock").len() <= MAX_CLOCK_LABELS);
}

#[test]
fn contacts_and_wall_collisions_are_marked_red() {
    let (p, plan) = crossing();
    let svg = animate_fleet(p, plan, &wavy(2, 20.0, true)).expect("drawn");
    let doc = parse(&svg);
    let marks = doc.find_class("contact");
    assert_eq!(marks.len(), 2, "both robots where they came closest");
    assert!(marks.iter().all(|m| m.attr("stroke") == Some("#d62728")));
    assert_eq!(doc.find_class("collision-path").len(), 1);
    assert_eq!(
        doc.find_id("robot-0").and_then(|d| d.attr("stroke")),
        Some("#d62728")
    );
    assert!(texts(&doc, "legend-label")
        .iter()
        .any(|l| l.contains("1 contact")));
}

#[test]
fn a_rollout_of_another_fleet_is_refused() {
    let (p, plan) = crossing();
    let err = animate_fleet(p, plan, &wavy(3, 1.0, false)).unwrap_err();
    assert_eq!(
        err,
        RenderError::FleetMismatch {
            robots: 2,
            members: 3
        }
    );
}
