//! A fleet's rollout as an animated SVG: the map, every robot's route and tube faintly, and every
//! robot as a disc of its clearance radius in its colour moving along its simulated path, its
//! reference point (on its schedule) as a small dot moving with it, and a clock. Plain SVG 1.1
//! with SMIL `<animate>` elements only — no script — that loops for ever. [`animate_fleet`] says
//! how its size is bounded.

use super::figure::Figure;
use super::fleet::{FleetRobotShape, RoutesLayer};
use super::frame::{nice_step, Bounds, Frame};
use super::layer::{depth, polyline, Layer, LegendItem, LegendSection, Swatch, DASHES};
use super::map::MapLayer;
use super::palette::{ALERT, AXIS, INK, NEUTRAL};
use super::svg::{format_number, Element, Num, Svg};
use super::RenderError;
use crate::fleet::rollout::FleetRollout;
use crate::fleet::{FleetPlan, FleetProblem, Track};
use crate::geometry::map::FreeSpace;
use crate::planning::PlanSpace;
use crate::rollout::AgentOutcome;

/// Keyframes of a robot's disc, at most.
pub const MAX_KEYFRAMES: usize = 400;
/// Keyframes of a robot's reference point, at most.
pub const MAX_REFERENCE_KEYFRAMES: usize = 200;
/// Linear interpolation between keyframes stays this close (px) to every sample, unless that
/// needs more than the keyframes allowed.
pub const TOLERANCE_PX: f64 = 0.5;
/// Labels of the clock, at most.
pub const MAX_CLOCK_LABELS: usize = 150;
/// Seconds the last frame stays before the animation starts again.
const END_PAUSE: f64 = 2.0;
/// Decimals of key times (fractions of the animation's duration).
const KEY_DECIMALS: usize = 5;
/// Radius (px) of the reference points and of the contact marks' centres.
const REFERENCE_RADIUS: f64 = 2.2;
/// Path points closer than this (px) to the previous one are merged (collided paths).
const MIN_STEP_PX: f64 = 0.75;

/// One robot's simulated path: shared-clock times and positions (m).
#[derive(Debug, Clone, PartialEq)]
struct Motion {
    times: Vec<f64>,
    path: Vec<[f64; 2]>,
}

impl Motion {
    /// The rows `[t, x, y, …]` of an agent, those too short or not finite skipped.
    fn of(agent: &AgentOutcome) -> Motion {
        let (times, path) = agent
            .path
            .iter()
            .filter(|r| r.len() >= 3 && r[..3].iter().all(|v| v.is_finite()))
            .map(|r| (r[0], [r[1], r[2]]))
            .unzip();
        Motion { times, path }
    }

    /// The reference of `track` at the same times.
    fn reference(track: &Track, times: &[f64]) -> Motion {
        Motion {
            times: times.to_vec(),
            path: times
                .iter()
                .map(|&t| {
                    let p = track.at(t);
                    [p[0], p[1]]
                })
                .collect(),
        }
    }
}

/// Indices of the samples kept (the first and the last always): Douglas–Peucker with the error of
/// a sample its distance (px) from the linear interpolation in time between its neighbours kept.
fn thin(times: &[f64], pts: &[(f64, f64)], tol: f64) -> Vec<usize> {
    let n = pts.len().min(times.len());
    if n <= 2 {
        return (0..n).collect();
    }
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[n - 1] = true;
    let mut stack = vec![(0, n - 1)];
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (ta, tb) = (times[a], times[b]);
        let (pa, pb) = (pts[a], pts[b]);
        let mut worst = (0.0, a);
        for k in a + 1..b {
            let s = if tb > ta {
                ((times[k] - ta) / (tb - ta)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (x, y) = (pa.0 + s * (pb.0 - pa.0), pa.1 + s * (pb.1 - pa.1));
            let e = (pts[k].0 - x).hypot(pts[k].1 - y);
            if e > worst.0 {
                worst = (e, k);
            }
        }
        if worst.0 > tol {
            keep[worst.1] = true;
            stack.push((a, worst.1));
            stack.push((worst.1, b));
        }
    }
    (0..n).filter(|&k| keep[k]).collect()
}

/// At most `max` (≥ 2) keyframes: [`thin`] at [`TOLERANCE_PX`], the tolerance doubled until few
/// enough remain.
fn keyframes(times: &[f64], pts: &[(f64, f64)], max: usize) -> Vec<usize> {
    let mut tol = TOLERANCE_PX;
    loop {
        let kept = thin(times, pts, tol);
        if kept.len() <= max.max(2) {
            return kept;
        }
        tol *= 2.0;
    }
}

fn key(v: f64) -> String {
    format_number(v, KEY_DECIMALS)
}

/// `<animate>` of `cx` and `cy` through the kept samples of `motion` (in px), on a loop of `dur`
/// seconds; the last position holds from the last sample to the end of the loop. At most `max`
/// keyframes.
fn animate_position(svg: &mut Svg, motion: &Motion, frame: &Frame, max: usize, dur: f64) {
    let px: Vec<(f64, f64)> = motion.path.iter().map(|&p| frame.point(p)).collect();
    // one keyframe is kept back for the pause at the end
    let kept = keyframes(&motion.times, &px, max.saturating_sub(1));
    if kept.len() < 2 || dur <= 0.0 {
        return;
    }
    let mut times: Vec<String> = kept
        .iter()
        .enumerate()
        .map(|(j, &k)| {
            if j == 0 {
                "0".to_string()
            } else {
                key((motion.times[k] / dur).clamp(0.0, 1.0))
            }
        })
        .collect();
    let mut xs: Vec<String> = kept.iter().map(|&k| Num(px[k].0).to_string()).collect();
    let mut ys: Vec<String> = kept.iter().map(|&k| Num(px[k].1).to_string()).collect();
    if times.last().is_some_and(|t| t != "1") {
        times.push("1".to_string());
        xs.push(xs[xs.len() - 1].clone());
        ys.push(ys[ys.len() - 1].clone());
    }
    let key_times = times.join(";");
    for (name, values) in [("cx", xs), ("cy", ys)] {
        svg.empty(
            Element::new("animate")
                .attr("attributeName", name)
                .attr("values", values.join(";"))
                .attr("keyTimes", &key_times)
                .attr("calcMode", "linear")
                .attr("dur", format!("{}s", format_number(dur, 3)))
                .attr("repeatCount", "indefinite"),
        );
    }
}

/// Where a pair came closest: both positions (m) and the time.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ContactMark {
    a: usize,
    b: usize,
    t: f64,
    at: [[f64; 2]; 2],
}

/// The robots moving, their reference points, the contacts and the clock.
struct MotionLayer {
    robots: Vec<FleetRobotShape>,
    motions: Vec<Motion>,
    references: Vec<Motion>,
    collided: Vec<bool>,
    contacts: Vec<ContactMark>,
    horizon: f64,
}

impl MotionLayer {
    fn dur(&self) -> f64 {
        self.horizon + END_PAUSE
    }

    fn draw_clock(&self, frame: &Frame, svg: &mut Svg) {
        let step = nice_step((self.horizon / (MAX_CLOCK_LABELS - 1) as f64).max(1.0));
        let count = ((self.horizon / step).floor() as usize + 1).min(MAX_CLOCK_LABELS);
        let dur = self.dur();
        let decimals = if step >= 1.0 { 0 } else { 1 };
        svg.open(Element::new("g").attr("id", "clock"));
        for k in 0..count {
            let (from, to) = (k as f64 * step / dur, (k + 1) as f64 * step / dur);
            let (values, times) = match (k, k + 1 == count) {
                (0, true) => ("visible".to_string(), "0".to_string()),
                (0, false) => ("visible;hidden".to_string(), format!("0;{}", key(to))),
                (_, true) => ("hidden;visible".to_string(), format!("0;{}", key(from))),
                _ => (
                    "hidden;visible;hidden".to_string(),
                    format!("0;{};{}", key(from), key(to)),
                ),
            };
            svg.open(
                Element::new("text")
                    .attr("class", "clock")
                    .num("x", frame.left() + 8.0)
                    .num("y", frame.top() + 18.0)
                    .num("font-size", 13.0)
                    .attr("font-weight", "bold")
                    .attr("fill", AXIS)
                    .attr("stroke", "#ffffff")
                    .attr("stroke-width", "3")
                    .attr("paint-order", "stroke")
                    .attr("visibility", if k == 0 { "visible" } else { "hidden" }),
            );
            svg.chars(&format!(
                "t = {} s",
                format_number(k as f64 * step, decimals)
            ));
            if count > 1 {
                svg.empty(
                    Element::new("animate")
                        .attr("attributeName", "visibility")
                        .attr("values", values)
                        .attr("keyTimes", times)
                        .attr("calcMode", "discrete")
                        .attr("dur", format!("{}s", format_number(dur, 3)))
                        .attr("repeatCount", "indefinite"),
                );
            }
            svg.close();
        }
        svg.close();
    }
}

impl Layer for MotionLayer {
    fn bounds(&self) -> Bounds {
        Bounds::of(self.motions.iter().flat_map(|m| m.path.iter().copied()))
    }

    fn draw(&self, frame: &Frame, svg: &mut Svg) {
        let dur = self.dur();
        svg.open(Element::new("g").attr("id", "collisions"));
        for (i, m) in self.motions.iter().enumerate() {
            if self.collided[i] {
                polyline(
                    svg,
                    Element::new("polyline")
                        .attr("class", "collision-path")
                        .attr("id", format!("collision-path-{i}"))
                        .attr("stroke", ALERT)
                        .attr("stroke-width", "1.5")
                        .attr("stroke-dasharray", DASHES),
                    &frame.polyline(&m.path, MIN_STEP_PX),
                );
            }
        }
        for c in &self.contacts {
            for (j, p) in c.at.iter().enumerate() {
                let (x, y) = frame.point(*p);
                let r = self.robots[if j == 0 { c.a } else { c.b }].clearance * frame.scale();
                svg.open(
                    Element::new("circle")
                        .attr("class", "contact")
                        .num("cx", x)
                        .num("cy", y)
                        .num("r", r)
                        .attr("fill", "none")
                        .attr("stroke", ALERT)
                        .attr("stroke-width", "2"),
                );
                svg.text(
                    Element::new("title"),
                    &format!(
                        "`{}` and `{}` touch at t = {:.2} s",
                        self.robots[c.a].id, self.robots[c.b].id, c.t
                    ),
                );
                svg.close();
            }
        }
        svg.close();
        svg.open(Element::new("g").attr("id", "robots"));
        for (i, (robot, m)) in self.robots.iter().zip(&self.motions).enumerate() {
            let Some(&first) = m.path.first() else {
                continue;
            };
            let (x, y) = frame.point(first);
            svg.open(
                Element::new("circle")
                    .attr("class", "robot")
                    .attr("id", format!("robot-{i}"))
                    .num("cx", x)
                    .num("cy", y)
                    .num("r", (robot.clearance * frame.scale()).max(1.5))
                    .attr("fill", &robot.colour)
                    .attr("fill-opacity", "0.85")
                    .attr("stroke", if self.collided[i] { ALERT } else { "#ffffff" })
                    .attr("stroke-width", "1.2"),
            );
            svg.text(Element::new("title"), &robot.id);
            animate_position(svg, m, frame, MAX_KEYFRAMES, dur);
            svg.close();
        }
        for (i, (robot, m)) in self.robots.iter().zip(&self.references).enumerate() {
            let Some(&first) = m.path.first() else {
                continue;
            };
            let (x, y) = frame.point(first);
            svg.open(
                Element::new("circle")
                    .attr("class", "reference-point")
                    .attr("id", format!("reference-point-{i}"))
                    .num("cx", x)
                    .num("cy", y)
                    .num("r", REFERENCE_RADIUS)
                    .attr("fill", INK)
                    .attr("stroke", &robot.colour)
                    .attr("stroke-width", "1"),
            );
            animate_position(svg, m, frame, MAX_REFERENCE_KEYFRAMES, dur);
            svg.close();
        }
        svg.close();
        self.draw_clock(frame, svg);
    }

    fn legend(&self) -> Option<LegendSection> {
        let walls = self.collided.iter().filter(|&&c| c).count();
        let mut items = vec![
            LegendItem::new(
                Swatch::Dot {
                    colour: NEUTRAL.to_string(),
                },
                "robot (disc of its clearance)",
            ),
            LegendItem::new(
                Swatch::Dot {
                    colour: INK.to_string(),
                },
                "its reference point",
            ),
        ];
        if walls > 0 {
            items.push(LegendItem::new(
                Swatch::Line {
                    colour: ALERT.to_string(),
                    width: 1.5,
                    dashed: true,
                },
                format!(
                    "{walls} wall collision{}",
                    if walls == 1 { "" } else { "s" }
                ),
            ));
        }
        if !self.contacts.is_empty() {
            items.push(LegendItem::new(
                Swatch::Ring {
                    colour: ALERT.to_string(),
                },
                format!(
                    "{} contact{} (closest moment)",
                    self.contacts.len(),
                    if self.contacts.len() == 1 { "" } else { "s" }
                ),
            ));
        }
        Some(LegendSection {
            title: "Rollout".to_string(),
            items,
        })
    }

    fn depth(&self) -> i32 {
        depth::ENDS
    }
}

/// The moment of pair `(a, b)`'s smallest distance between footprints, when it is below 0.
fn contact(
    a: usize,
    b: usize,
    motions: &[Motion],
    robots: &[FleetRobotShape],
) -> Option<ContactMark> {
    let (ma, mb) = (motions.get(a)?, motions.get(b)?);
    let need = robots.get(a)?.clearance + robots.get(b)?.clearance;
    let (k, gap) = ma
        .path
        .iter()
        .zip(&mb.path)
        .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]) - need)
        .enumerate()
        .fold(
            (0, f64::INFINITY),
            |best, (k, g)| {
                if g < best.1 {
                    (k, g)
                } else {
                    best
                }
            },
        );
    (gap < 0.0).then(|| ContactMark {
        a,
        b,
        t: ma.times[k],
        at: [ma.path[k], mb.path[k]],
    })
}

/// The rollout `rollout` of the fleet `plan` (planned for `problem`, simulated with
/// [`crate::fleet::rollout::simulate_fleet`]) as an animated SVG document, in real time
/// (one simulated second per second), pausing 2 s on the last frame and looping
/// for ever (`repeatCount="indefinite"`).
///
/// Drawn: the map, every robot's route and tube faintly in its colour (as [`super::plot_fleet`]
/// draws them), each robot as a disc of its clearance radius moving along its simulated path (the
/// rows `[t, x, y, …]` of its [`AgentOutcome::path`]), its reference point on its schedule as a
/// small dark dot, and a clock (`t = 12 s`, every second or a round step that keeps at most
/// [`MAX_CLOCK_LABELS`] labels). Robots that hit a wall are outlined red, their paths dashed red;
/// every pair whose footprints touched is marked by two red circles where they came closest.
///
/// SMIL only (`<animate>` of `cx`, `cy` and `visibility`), no script: the file shows in any
/// browser, also as an `<img>`. The same inputs give the same bytes.
///
/// Size: the simulated paths have a row per integration step (thousands per robot); the animation
/// keeps only the keyframes that linear interpolation in time needs to stay within
/// [`TOLERANCE_PX`] of every sample (Douglas–Peucker on the path as a function of time, exact
/// where the robot waits), doubling the tolerance until at most [`MAX_KEYFRAMES`] remain per robot
/// and [`MAX_REFERENCE_KEYFRAMES`] per reference point. A keyframe costs at most about 35 bytes
/// (two coordinates and two key times), so the moving parts of a fleet of 50 robots take at most
/// about 1 MB, whatever the horizon; the faint routes and tubes are as in [`super::plot_fleet`].
pub fn animate_fleet(
    problem: &FleetProblem,
    plan: &FleetPlan,
    rollout: &FleetRollout,
) -> Result<String, RenderError> {
    let space = match problem.space() {
        PlanSpace::Map(space) => Some(space),
        PlanSpace::Cells(_) => None,
    };
    animate_robots(FleetRobotShape::all(problem, plan)?, space, rollout)
}

/// As [`animate_fleet`], for robots given as their shapes (of [`FleetRobotShape::of_run`], say:
/// a fleet read back from its answer) over the map `space`, if there is one.
pub fn animate_robots(
    robots: Vec<FleetRobotShape>,
    space: Option<&FreeSpace>,
    rollout: &FleetRollout,
) -> Result<String, RenderError> {
    if rollout.agents.len() != robots.len() {
        return Err(RenderError::FleetMismatch {
            robots: robots.len(),
            members: rollout.agents.len(),
        });
    }
    let motions: Vec<Motion> = rollout.agents.iter().map(Motion::of).collect();
    let references = robots
        .iter()
        .zip(&motions)
        .map(|(r, m)| Motion::reference(&Track::new(&r.segments, &r.schedule), &m.times))
        .collect();
    let horizon = motions
        .iter()
        .filter_map(|m| m.times.last().copied())
        .fold(0.0, f64::max);
    let contacts = rollout
        .pairs
        .iter()
        .filter(|p| p.min_distance < 0.0)
        .filter_map(|p| contact(p.a, p.b, &motions, &robots))
        .collect();
    let subtitle = rollout_subtitle(&robots, rollout, horizon);
    let mut figure = Figure::new("splinetrack fleet rollout", subtitle);
    if let Some(space) = space {
        figure.push(MapLayer::new(space));
    }
    figure.push(RoutesLayer::new(robots.clone(), true));
    figure.push(MotionLayer {
        collided: rollout.agents.iter().map(|a| a.collided).collect(),
        robots,
        motions,
        references,
        contacts,
        horizon,
    });
    Ok(figure.render())
}

/// "8 robots · 8 arrived · 0 wall collisions · 0 contacts · closest 0.312 m (a–b) · 72.50 s,
/// looping".
fn rollout_subtitle(robots: &[FleetRobotShape], rollout: &FleetRollout, horizon: f64) -> String {
    let n = robots.len();
    let name = |i: usize| {
        robots
            .get(i)
            .map_or(String::from("?"), FleetRobotShape::label)
    };
    let mut parts = vec![
        format!("{n} robot{}", if n == 1 { "" } else { "s" }),
        format!("{} arrived", rollout.arrived),
        format!(
            "{} wall collision{}",
            rollout.wall_collisions,
            if rollout.wall_collisions == 1 {
                ""
            } else {
                "s"
            }
        ),
        format!(
            "{} robot contact{}",
            rollout.robot_contacts,
            if rollout.robot_contacts == 1 { "" } else { "s" }
        ),
    ];
    if let Some(p) = rollout
        .pairs
        .iter()
        .min_by(|a, b| a.min_distance.total_cmp(&b.min_distance))
    {
        parts.push(format!(
            "closest {} m ({}–{})",
            format_number(p.min_distance, 3),
            name(p.a),
            name(p.b)
        ));
    }
    parts.push(format!("{horizon:.1} s in real time, looping"));
    parts.join(" · ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinning_keeps_the_ends_and_the_corners_and_drops_the_straight_runs() {
        // at rest until t = 1, straight at constant speed to t = 3, at rest again
        let times: Vec<f64> = (0..=400).map(|k| k as f64 * 0.01).collect();
        let pts: Vec<(f64, f64)> = times
            .iter()
            .map(|&t| ((t.clamp(1.0, 3.0) - 1.0) * 50.0, 10.0))
            .collect();
        let kept = thin(&times, &pts, 0.5);
        assert_eq!(kept, vec![0, 100, 300, 400]);
        // a tolerance too fine for the budget is doubled until it fits
        let wavy: Vec<(f64, f64)> = times
            .iter()
            .map(|&t| (t * 30.0, 20.0 * (7.0 * t).sin()))
            .collect();
        assert!(thin(&times, &wavy, 0.01).len() > 50);
        let few = keyframes(&times, &wavy, 50);
        assert!(few.len() <= 50 && few.len() >= 10, "{}", few.len());
        assert_eq!((few[0], few[few.len() - 1]), (0, 400));
    }
}
