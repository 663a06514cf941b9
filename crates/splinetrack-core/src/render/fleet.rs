//! The picture of a planned fleet: the map, every robot's route (its reference) and its tube of
//! radius ρ in the robot's own colour, its start and goal, and its schedule — the start delay
//! written at the start ("waits 1.50 s") and each hold marked at the switching point where it
//! happens ("holds 2.00 s at t = 5.25 s", shared-clock time). The subtitle gives the fleet's
//! separation: the smallest margin, its pair and time, and the certified lower bound.
//!
//! The legend lists at most [`MAX_LEGEND_ROBOTS`] robots by id (then how many more), so that a
//! fleet of a hundred robots keeps a legend of bounded height; every robot has its own colour
//! ([`robot_colour`]).

use super::figure::Figure;
use super::frame::{Bounds, Frame};
use super::layer::{depth, polyline, Layer, LegendItem, LegendSection, Swatch};
use super::map::MapLayer;
use super::palette::{robot_colour, AXIS, INK};
use super::reference::SegmentShape;
use super::svg::{format_number, points, Element, Svg};
use super::tube::{simplify, TubeLayer, FLATNESS_PX};
use super::{check_drawable, RenderError};
use crate::fleet::{FleetPlan, FleetProblem, Schedule};
use crate::planning::PlanSpace;
use crate::scenario::Scenario;
use crate::spline::Bezier;

/// The legend lists this many robots, then says how many more there are.
pub const MAX_LEGEND_ROBOTS: usize = 20;
/// Robot ids are cut to this many characters in the legend and the labels.
const MAX_LABEL_CHARS: usize = 24;
/// Route samples closer than this (px) to the previous one are merged.
const MIN_STEP_PX: f64 = 0.5;
/// Opacity of each robot's tube.
pub(super) const TUBE_OPACITY: f64 = 0.3;
/// Radius (px) of the start rings and half-diagonal of the goal diamonds.
const END_RADIUS: f64 = 5.5;
/// Half the side (px) of the hold squares.
const HOLD_HALF: f64 = 5.0;
const LABEL_SIZE: f64 = 10.0;

/// One robot of a fleet as drawn: its plan's segments (2-D), its radii and its schedule.
#[derive(Debug, Clone, PartialEq)]
pub struct FleetRobotShape {
    pub id: String,
    pub colour: String,
    pub segments: Vec<Bezier>,
    /// The reference sampled as in [`super::ReferenceLayer`], every segment after the other (m).
    pub route: Vec<[f64; 2]>,
    /// The tube radius ρ (m).
    pub tube_radius: f64,
    /// The footprint about the controlled point (m).
    pub clearance: f64,
    pub schedule: Schedule,
}

impl FleetRobotShape {
    /// Every robot of `plan`, planned for `problem`: ids and radii from the problem, segments and
    /// schedules from the plan.
    pub fn all(problem: &FleetProblem, plan: &FleetPlan) -> Result<Vec<Self>, RenderError> {
        let robots = problem.robots();
        if robots.len() != plan.members.len() {
            return Err(RenderError::FleetMismatch {
                robots: robots.len(),
                members: plan.members.len(),
            });
        }
        robots
            .iter()
            .zip(&plan.members)
            .enumerate()
            .map(|(i, (robot, member))| {
                let scenario = &member.plan.scenario;
                check_drawable(scenario)?;
                let segments = scenario.segments().to_vec();
                if segments.is_empty() {
                    return Err(RenderError::InvalidScenario(format!(
                        "the plan of robot `{}` has no segments",
                        robot.id
                    )));
                }
                let route = segments
                    .iter()
                    .flat_map(|s| SegmentShape::of(s).curve)
                    .collect();
                Ok(FleetRobotShape {
                    id: robot.id.clone(),
                    colour: robot_colour(i),
                    segments,
                    route,
                    tube_radius: robot.params.certificate.tube_radius().unwrap_or(0.0),
                    clearance: robot.params.clearance,
                    schedule: member.schedule.clone(),
                })
            })
            .collect()
    }

    /// Robot `i` of a fleet (for its colour), `id`, running `scenario` (2-D) on `schedule`.
    pub fn of_run(
        i: usize,
        id: &str,
        scenario: &Scenario,
        schedule: &Schedule,
    ) -> Result<Self, RenderError> {
        check_drawable(scenario)?;
        let segments = scenario.segments().to_vec();
        let route = segments
            .iter()
            .flat_map(|s| SegmentShape::of(s).curve)
            .collect();
        let params = scenario.params();
        Ok(FleetRobotShape {
            id: id.to_string(),
            colour: robot_colour(i),
            segments,
            route,
            tube_radius: params.certificate.tube_radius().unwrap_or(0.0),
            clearance: params.clearance,
            schedule: schedule.clone(),
        })
    }

    pub fn start(&self) -> [f64; 2] {
        self.segments
            .first()
            .map_or([0.0; 2], |s| [s.first()[0], s.first()[1]])
    }

    pub fn goal(&self) -> [f64; 2] {
        self.segments
            .last()
            .map_or([0.0; 2], |s| [s.last()[0], s.last()[1]])
    }

    /// The switching point at the end of `segment`.
    pub fn switching_point(&self, segment: usize) -> Option<[f64; 2]> {
        self.segments.get(segment).map(|s| {
            let p = s.last();
            [p[0], p[1]]
        })
    }

    /// The id as labels show it: at most 24 characters (longer ids are cut, with `…`).
    pub fn label(&self) -> String {
        short(&self.id)
    }

    /// "waits 1.50 s", when the robot has a start delay.
    pub fn delay_label(&self) -> Option<String> {
        (self.schedule.start_delay > 0.0)
            .then(|| format!("waits {:.2} s", self.schedule.start_delay))
    }
}

fn short(id: &str) -> String {
    if id.chars().count() > MAX_LABEL_CHARS {
        let mut s: String = id.chars().take(MAX_LABEL_CHARS - 1).collect();
        s.push('…');
        s
    } else {
        id.to_string()
    }
}

/// "holds 2.00 s at t = 5.25 s".
pub fn hold_label(duration: f64, t: f64) -> String {
    format!("holds {duration:.2} s at t = {t:.2} s")
}

/// Draws a planned fleet (see the module's documentation). 2-D plans only.
pub fn plot_fleet(problem: &FleetProblem, plan: &FleetPlan) -> Result<String, RenderError> {
    let robots = FleetRobotShape::all(problem, plan)?;
    let mut figure = Figure::new("splinetrack fleet", subtitle(&robots, plan));
    if let PlanSpace::Map(space) = problem.space() {
        figure.push(MapLayer::new(space));
    }
    figure.push(RoutesLayer::new(robots.clone(), false));
    figure.push(ScheduleLayer { robots });
    Ok(figure.render())
}

/// "8 robots · min margin 0.047 m (leader–follower, t = 12.25 s) · certified ≥ 0.047 m · 2
/// delayed, 1 hold".
fn subtitle(robots: &[FleetRobotShape], plan: &FleetPlan) -> String {
    let n = robots.len();
    let mut parts = vec![format!("{n} robot{}", if n == 1 { "" } else { "s" })];
    match plan.separation {
        Some(s) => {
            let name = |i: usize| {
                robots
                    .get(i)
                    .map_or(String::from("?"), FleetRobotShape::label)
            };
            parts.push(format!(
                "min margin {} m ({}–{}, t = {:.2} s)",
                format_number(s.min_margin, 3),
                name(s.pair.0),
                name(s.pair.1),
                s.t
            ));
            parts.push(format!("certified ≥ {} m", format_number(s.lower_bound, 3)));
        }
        None => parts.push("no pair to separate".to_string()),
    }
    let delayed = robots
        .iter()
        .filter(|r| r.schedule.start_delay > 0.0)
        .count();
    let holds: usize = robots.iter().map(|r| r.schedule.holds.len()).sum();
    parts.push(format!(
        "{delayed} delayed, {holds} hold{}",
        if holds == 1 { "" } else { "s" }
    ));
    parts.join(" · ")
}

/// Every robot's tube (a band of radius ρ in its colour, translucent) and its route over it.
/// `faint`: thinner, lighter routes and tubes, under a fleet's animation.
#[derive(Debug, Clone, PartialEq)]
pub struct RoutesLayer {
    robots: Vec<FleetRobotShape>,
    tubes: Vec<TubeLayer>,
    faint: bool,
}

impl RoutesLayer {
    pub fn new(robots: Vec<FleetRobotShape>, faint: bool) -> Self {
        let tubes = robots
            .iter()
            .map(|r| TubeLayer::around(&r.segments, r.tube_radius))
            .collect();
        RoutesLayer {
            robots,
            tubes,
            faint,
        }
    }

    /// Every robot's tube radius, when they are all the same.
    fn common_radius(&self) -> Option<f64> {
        let first = self.robots.first()?.tube_radius;
        self.robots
            .iter()
            .all(|r| r.tube_radius == first)
            .then_some(first)
    }
}

impl Layer for RoutesLayer {
    fn bounds(&self) -> Bounds {
        self.tubes
            .iter()
            .fold(Bounds::empty(), |b, t| b.union(t.bounds()))
    }

    fn draw(&self, frame: &Frame, svg: &mut Svg) {
        let scale = if self.faint { 0.5 } else { 1.0 };
        svg.open(Element::new("g").attr("id", "tubes"));
        for (i, (robot, tube)) in self.robots.iter().zip(&self.tubes).enumerate() {
            svg.open(
                Element::new("path")
                    .attr("class", "tube robot-tube")
                    .attr("id", format!("tube-{i}"))
                    .attr("d", tube.path_data(frame))
                    .attr("fill", &robot.colour)
                    .num("fill-opacity", TUBE_OPACITY * scale)
                    .attr("fill-rule", "nonzero")
                    .attr("stroke", "none"),
            );
            svg.text(
                Element::new("title"),
                &format!("{}: {}", robot.id, tube.label()),
            );
            svg.close();
        }
        svg.close();
        svg.open(Element::new("g").attr("id", "routes"));
        for (i, robot) in self.robots.iter().enumerate() {
            let mut el = Element::new("polyline")
                .attr("class", "route")
                .attr("id", format!("route-{i}"))
                .attr("stroke", &robot.colour)
                .num("stroke-width", 2.0 * scale);
            if self.faint {
                el = el.attr("stroke-opacity", "0.6");
            }
            let pts = simplify(&frame.polyline(&robot.route, MIN_STEP_PX), FLATNESS_PX);
            polyline(svg, el, &pts);
        }
        svg.close();
    }

    fn legend(&self) -> Option<LegendSection> {
        let common = self.common_radius();
        let title = match common {
            Some(rho) => format!("Robots (tube ρ = {} m)", format_number(rho, 3)),
            None => "Robots".to_string(),
        };
        let mut items: Vec<LegendItem> = self
            .robots
            .iter()
            .take(MAX_LEGEND_ROBOTS)
            .map(|r| {
                let label = match common {
                    Some(_) => r.label(),
                    None => format!("{} (ρ = {} m)", r.label(), format_number(r.tube_radius, 3)),
                };
                LegendItem::new(
                    Swatch::Line {
                        colour: r.colour.clone(),
                        width: 2.5,
                        dashed: false,
                    },
                    label,
                )
            })
            .collect();
        if self.robots.len() > MAX_LEGEND_ROBOTS {
            items.push(LegendItem::new(
                Swatch::Blank,
                format!("… and {} more", self.robots.len() - MAX_LEGEND_ROBOTS),
            ));
        }
        Some(LegendSection { title, items })
    }

    fn depth(&self) -> i32 {
        depth::TUBE
    }
}

/// Starts (rings, labelled with the robot's id and its start delay), goals (diamonds) and holds
/// (squares at their switching points, labelled), each in its robot's colour.
#[derive(Debug, Clone, PartialEq)]
pub struct ScheduleLayer {
    robots: Vec<FleetRobotShape>,
}

/// A text with a white halo, so that it reads over routes and tubes.
fn label(svg: &mut Svg, class: &str, x: f64, y: f64, text: &str) {
    svg.text(
        Element::new("text")
            .attr("class", class)
            .num("x", x)
            .num("y", y)
            .num("font-size", LABEL_SIZE)
            .attr("fill", INK)
            .attr("stroke", "#ffffff")
            .attr("stroke-width", "2.5")
            .attr("paint-order", "stroke"),
        text,
    );
}

impl Layer for ScheduleLayer {
    fn bounds(&self) -> Bounds {
        Bounds::of(self.robots.iter().flat_map(|r| [r.start(), r.goal()]))
    }

    fn draw(&self, frame: &Frame, svg: &mut Svg) {
        svg.open(Element::new("g").attr("id", "schedule"));
        for (i, r) in self.robots.iter().enumerate() {
            let (gx, gy) = frame.point(r.goal());
            let d = END_RADIUS + 1.5;
            svg.empty(
                Element::new("polygon")
                    .attr("class", "robot-goal")
                    .attr("id", format!("goal-{i}"))
                    .attr(
                        "points",
                        points(&[(gx, gy - d), (gx + d, gy), (gx, gy + d), (gx - d, gy)]),
                    )
                    .attr("fill", &r.colour)
                    .attr("stroke", "#ffffff")
                    .attr("stroke-width", "1.2"),
            );
        }
        for (i, r) in self.robots.iter().enumerate() {
            for h in &r.schedule.holds {
                let Some(p) = r.switching_point(h.segment) else {
                    continue;
                };
                let (x, y) = frame.point(p);
                svg.empty(
                    Element::new("rect")
                        .attr("class", "hold")
                        .attr("id", format!("hold-{i}-{}", h.segment))
                        .num("x", x - HOLD_HALF)
                        .num("y", y - HOLD_HALF)
                        .num("width", 2.0 * HOLD_HALF)
                        .num("height", 2.0 * HOLD_HALF)
                        .attr("fill", "#ffffff")
                        .attr("stroke", &r.colour)
                        .attr("stroke-width", "2.5"),
                );
                label(
                    svg,
                    "hold-label",
                    x + HOLD_HALF + 3.0,
                    y + 0.35 * LABEL_SIZE,
                    &hold_label(h.duration, h.t),
                );
            }
        }
        for (i, r) in self.robots.iter().enumerate() {
            let (sx, sy) = frame.point(r.start());
            svg.empty(
                Element::new("circle")
                    .attr("class", "robot-start")
                    .attr("id", format!("start-{i}"))
                    .num("cx", sx)
                    .num("cy", sy)
                    .num("r", END_RADIUS)
                    .attr("fill", "#ffffff")
                    .attr("stroke", &r.colour)
                    .attr("stroke-width", "2.5"),
            );
            // the id above the start and the delay below it, or the other way round for every
            // other robot, so that the labels of robots starting side by side do not run together
            let x = sx + END_RADIUS + 2.0;
            let (above, below) = (sy - END_RADIUS, sy + END_RADIUS + 0.7 * LABEL_SIZE);
            let (id_y, delay_y) = if i.is_multiple_of(2) {
                (above, below)
            } else {
                (below, above)
            };
            label(svg, "robot-label", x, id_y, &r.label());
            if let Some(text) = r.delay_label() {
                label(svg, "delay-label", x, delay_y, &text);
            }
        }
        svg.close();
    }

    fn legend(&self) -> Option<LegendSection> {
        let mut items = vec![
            LegendItem::new(
                Swatch::Ring {
                    colour: AXIS.to_string(),
                },
                "start (and its start delay)",
            ),
            LegendItem::new(
                Swatch::Diamond {
                    colour: AXIS.to_string(),
                },
                "goal",
            ),
        ];
        if self.robots.iter().any(|r| !r.schedule.holds.is_empty()) {
            items.push(LegendItem::new(
                Swatch::Square {
                    colour: AXIS.to_string(),
                },
                "hold at a switching point",
            ));
        }
        Some(LegendSection {
            title: "Schedule (shared clock)".to_string(),
            items,
        })
    }

    fn depth(&self) -> i32 {
        depth::ENDS
    }
}
