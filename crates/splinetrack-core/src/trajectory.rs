//! Sampled trajectories of a scenario's reference (method §1, §6), for clients that want a
//! time-parametrized path rather than Bézier segments.
//!
//! **The reference as one function of time.** Segment `e` runs over the global times
//! `[t_e, t_e + T_e]`, `t_e = T_0 + … + T_{e−1}`, as `p_e(t − t_e)`; after the end
//! `T = Σ_e T_e` the reference rests at the last control point (velocity and acceleration 0).
//! A time within [`TRAJECTORY_TIME_REL`]` · T` of a segment's start is that start, and belongs to the
//! segment that starts there (at `τ = 0`), except the end `T` itself, which belongs to the last
//! segment at `τ = T_last`. [`Reference`] evaluates it at any time.
//!
//! **Samples** ([`sample`]) are taken at `t = k·dt` for every `k ≥ 0` with `k·dt < T` (up to the
//! same tolerance), then at `T`: the last sample is always the end, and a `k·dt` that is the end is
//! not repeated. Each has `t`, its segment and `τ`, the position `p`, the velocity `ṗ` and the
//! acceleration `p̈` (`d`-vectors; at a segment start, those of the segment that starts).
//!
//! **Heading** (2-D only): `atan2(ṗ_y, ṗ_x)` in `(−π, π]`. Where the velocity is zero (at most
//! [`ZERO_SPEED_REL`] times the reference's speed bound) it is the heading of the sample before;
//! at the first sample, the direction in which the reference first moves (that of its first
//! nonzero derivative at `t = 0`, the limit of `ṗ/‖ṗ‖` as `t → 0⁺`; 0 if it never moves).
//!
//! **The robot** (2-D, when a look-ahead distance `ℓ` is given): a differential-drive robot
//! whose look-ahead point `q = (x + ℓcosθ, y + ℓsinθ)` follows the reference exactly, `q(t) = p(t)`
//! (method §6, "Unicycle"). Its command is `[v, ω]ᵀ = M(θ) ṗ(t)`,
//! `M(θ) = [[cosθ, sinθ], [−sinθ/ℓ, cosθ/ℓ]]`, and its heading obeys `θ̇ = ω` from `θ₀` (default:
//! the reference's initial heading). `θ` is integrated with classical RK4 on a grid fixed per
//! segment, independent of `dt`: segment `e` (degree `n_e`) is split into
//! `N_e = max(SUBSTEPS_PER_DEGREE · n_e, ⌈s_e T_e / (MAX_TURN_PER_SUBSTEP · ℓ)⌉)` equal substeps,
//! where `s_e = max_i ‖D¹_{e,i}‖ ≥ max_τ ‖ṗ_e(τ)‖` (the hull of the velocity's control points), so
//! that the heading turns by at most [`MAX_TURN_PER_SUBSTEP`] per substep (`|θ̇| ≤ ‖ṗ‖/ℓ`) and the
//! polynomial velocity is resolved. A sample between two grid points is reached by one partial
//! RK4 step from the grid point before it, so `θ(t)` does not depend on `dt`. `θ` is reported
//! reduced into `(−π, π]`, with the body's axle centre `p − ℓ(cosθ, sinθ)`. The substeps are
//! bounded by [`MAX_HEADING_SUBSTEPS`] over the whole reference.

use std::f64::consts::{PI, TAU};

use nalgebra::DVector;

use crate::cancel::{Cancel, Cancelled, POLL_STEPS};
use crate::error::{ptr, ErrorCode, Errors, Invalid};
use crate::scenario::Scenario;
use crate::spline::Bezier;
use crate::tolerance::{TRAJECTORY_TIME_REL, ZERO_SPEED_REL};

/// The default sample step (s) of the CLI and the HTTP API.
pub const DEFAULT_DT: f64 = 0.1;

/// The default bound on the samples of one trajectory ([`crate::Limits::max_trajectory_samples`]).
pub const DEFAULT_MAX_SAMPLES: u64 = 50_000;

/// The robot's heading turns by at most this (rad) per RK4 substep: the local error is then
/// about `(ω h)⁵ / 120 ≈ 1e-12` rad.
pub const MAX_TURN_PER_SUBSTEP: f64 = 0.01;

/// Every segment gets at least this many RK4 substeps per degree of its curve.
pub const SUBSTEPS_PER_DEGREE: u64 = 16;

/// RK4 substeps of the robot's heading over the whole reference; more is refused (`too_large` at
/// `/lookahead`: the count grows like the reference's length over `ℓ`).
pub const MAX_HEADING_SUBSTEPS: u64 = 10_000_000;

/// Samples between two polls of the cancellation token.
const POLL_SAMPLES: usize = 1024;

/// What to sample besides the reference itself, and how much of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryOptions {
    /// ℓ (m): the look-ahead distance of the differential-drive robot whose command is sampled
    /// (2-D only); none: no robot.
    pub lookahead: Option<f64>,
    /// θ₀ (rad): the robot's initial heading, reduced into `(−π, π]`; none: the reference's
    /// initial heading. Only with `lookahead`.
    pub heading: Option<f64>,
    /// The most samples a trajectory may have (the end sample included).
    pub max_samples: u64,
}

impl Default for TrajectoryOptions {
    fn default() -> Self {
        TrajectoryOptions {
            lookahead: None,
            heading: None,
            max_samples: DEFAULT_MAX_SAMPLES,
        }
    }
}

/// The robot of a trajectory: its look-ahead distance and initial heading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Robot {
    /// ℓ (m).
    pub lookahead: f64,
    /// θ₀ (rad), in `(−π, π]`.
    pub initial_heading: f64,
}

/// The robot at one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotState {
    /// θ (rad), in `(−π, π]`.
    pub theta: f64,
    /// Forward speed `v = cosθ ṗ_x + sinθ ṗ_y` (m/s).
    pub v: f64,
    /// Turn rate `ω = (−sinθ ṗ_x + cosθ ṗ_y)/ℓ` (rad/s).
    pub omega: f64,
    /// The axle centre `p − ℓ(cosθ, sinθ)` (m).
    pub axle: [f64; 2],
}

/// The reference at one time.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Global time (s).
    pub t: f64,
    /// The segment (= cell) in force.
    pub segment: usize,
    /// Time into that segment (s), in `[0, T_e]`.
    pub tau: f64,
    pub position: DVector<f64>,
    pub velocity: DVector<f64>,
    pub acceleration: DVector<f64>,
    /// The heading of the velocity (rad, 2-D only).
    pub heading: Option<f64>,
    /// The robot, when a look-ahead distance was given.
    pub robot: Option<RobotState>,
}

/// A sampled reference.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// The sample step (s).
    pub dt: f64,
    /// The end `T` (s): the time of the last sample.
    pub duration: f64,
    /// The dimension `d` of positions.
    pub dim: usize,
    pub robot: Option<Robot>,
    pub samples: Vec<Sample>,
}

/// Why a trajectory was not made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrajectoryError {
    /// Bad options or too many samples; pointers name the options (`/dt`, `/lookahead`,
    /// `/heading`) or, for a reference whose derivatives overflow, the segment (`/segments/e`).
    #[error(transparent)]
    Invalid(#[from] Invalid),
    #[error(transparent)]
    Cancelled(#[from] Cancelled),
}

/// A scenario's reference as one function of time (see the module documentation).
#[derive(Debug, Clone)]
pub struct Reference<'a> {
    segments: &'a [Bezier],
    /// `t_e`, one per segment.
    starts: Vec<f64>,
    duration: f64,
}

impl<'a> Reference<'a> {
    /// The chain of `segments`, run one after the other; none for no segment.
    pub fn new(segments: &'a [Bezier]) -> Option<Reference<'a>> {
        if segments.is_empty() {
            return None;
        }
        let mut starts = Vec::with_capacity(segments.len());
        let mut t = 0.0;
        for s in segments {
            starts.push(t);
            t += s.duration();
        }
        Some(Reference {
            segments,
            starts,
            duration: t,
        })
    }

    /// The reference of a scenario (which has at least one segment).
    pub fn of(scenario: &'a Scenario) -> Option<Reference<'a>> {
        Reference::new(scenario.segments())
    }

    /// The end `T = Σ T_e` (s).
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// `t_e`, the global time at which segment `e` starts.
    pub fn start(&self, e: usize) -> f64 {
        self.starts[e]
    }

    /// The segment in force at `t` and the time into it: a start (to the tolerance) belongs to
    /// the segment that starts there, the end and later to the last segment at its end; `t < 0`
    /// is `0`.
    pub fn locate(&self, t: f64) -> (usize, f64) {
        let last = self.segments.len() - 1;
        let eps = TRAJECTORY_TIME_REL * self.duration;
        if t >= self.duration - eps {
            return (last, self.segments[last].duration());
        }
        // the first segment starting after t (beyond the tolerance), minus one
        let e = self
            .starts
            .partition_point(|&s| s <= t + eps)
            .saturating_sub(1);
        let tau = if (t - self.starts[e]).abs() <= eps {
            0.0
        } else {
            (t - self.starts[e]).clamp(0.0, self.segments[e].duration())
        };
        (e, tau)
    }

    /// `p⁽ᑫ⁾(t)`: at `t ≤ T` that of the segment in force ([`Reference::locate`]); after `T` the
    /// rest, the final point for `q = 0` and zero otherwise.
    pub fn derivative(&self, q: usize, t: f64) -> DVector<f64> {
        let last = &self.segments[self.segments.len() - 1];
        if t > self.duration {
            return if q == 0 {
                last.last()
            } else {
                DVector::zeros(last.dim())
            };
        }
        let (e, tau) = self.locate(t);
        self.segments[e].derivative(q, tau)
    }

    pub fn position(&self, t: f64) -> DVector<f64> {
        self.derivative(0, t)
    }

    pub fn velocity(&self, t: f64) -> DVector<f64> {
        self.derivative(1, t)
    }

    pub fn acceleration(&self, t: f64) -> DVector<f64> {
        self.derivative(2, t)
    }
}

/// Samples the reference of `scenario` every `dt` seconds (see the module documentation).
/// Errors: `dt` not finite and positive (`/dt`), more than `max_samples` samples (`too_large` at
/// `/dt`), a look-ahead distance not finite and positive or on a scenario that is not 2-D
/// (`/lookahead`), a heading not finite or without a look-ahead distance (`/heading`), too many
/// heading substeps (`too_large` at `/lookahead`).
pub fn sample(
    scenario: &Scenario,
    dt: f64,
    options: &TrajectoryOptions,
) -> Result<Trajectory, Invalid> {
    let plan = Plan::new(scenario, dt, options)?;
    Ok(
        match plan.run(scenario, &mut || Ok::<(), std::convert::Infallible>(())) {
            Ok(t) => t,
            Err(never) => match never {},
        },
    )
}

/// As [`sample`], polling `cancel` every few thousand samples and substeps.
pub fn sample_with(
    scenario: &Scenario,
    dt: f64,
    options: &TrajectoryOptions,
    cancel: &Cancel,
) -> Result<Trajectory, TrajectoryError> {
    let plan = Plan::new(scenario, dt, options)?;
    Ok(plan.run(scenario, &mut || cancel.check())?)
}

/// What [`sample`] would refuse, without sampling: the cheap checks a service makes before it
/// queues the work.
pub fn check(scenario: &Scenario, dt: f64, options: &TrajectoryOptions) -> Result<(), Invalid> {
    Plan::new(scenario, dt, options).map(|_| ())
}

/// The number of samples of a reference of `duration` seconds at `dt`, if it is at most `limit`
/// (else `None`): the `k ≥ 0` with `k·dt` before the end, and the end.
pub fn sample_count(duration: f64, dt: f64, limit: u64) -> Option<u64> {
    let end = duration - TRAJECTORY_TIME_REL * duration;
    let ratio = end / dt;
    if !(ratio.is_finite() && ratio < limit as f64) {
        return None;
    }
    // the number of k with k·dt < end, as the sampling loop counts them
    let mut k = ratio.ceil().max(1.0) as u64;
    while k > 1 && (k - 1) as f64 * dt >= end {
        k -= 1;
    }
    while (k as f64) * dt < end {
        k += 1;
    }
    let count = k + 1;
    (count <= limit).then_some(count)
}

/// Checked options, and the work they ask for.
struct Plan {
    dt: f64,
    count: u64,
    robot: Option<(f64, Option<f64>)>,
    /// `N_e` per segment, with a robot.
    substeps: Vec<u64>,
    /// `s_e` per segment.
    speed_bounds: Vec<f64>,
}

impl Plan {
    fn new(scenario: &Scenario, dt: f64, options: &TrajectoryOptions) -> Result<Plan, Invalid> {
        let mut errs = Errors::default();
        if let Some(dt) = errs.finite(dt, "/dt") {
            if dt <= 0.0 {
                errs.push(
                    ErrorCode::NonPositive,
                    "/dt",
                    format!("the sample step must be positive, got {dt} s"),
                );
            }
        }
        let d = scenario.dim();
        let lookahead = options.lookahead.and_then(|l| {
            let l = errs.finite(l, "/lookahead")?;
            if l <= 0.0 {
                errs.push(
                    ErrorCode::NonPositive,
                    "/lookahead",
                    format!("the look-ahead distance must be positive, got {l} m"),
                );
                return None;
            }
            if d != 2 {
                errs.push(
                    ErrorCode::OutOfRange,
                    "/lookahead",
                    format!("the differential-drive robot needs a 2-D scenario; this one is {d}-D"),
                );
                return None;
            }
            Some(l)
        });
        let heading = options.heading.and_then(|h| {
            let h = errs.finite(h, "/heading")?;
            if options.lookahead.is_none() {
                errs.push(
                    ErrorCode::OutOfRange,
                    "/heading",
                    "heading is the robot's initial heading: give a lookahead too",
                );
                return None;
            }
            Some(wrap(h))
        });
        errs.check()?;

        let segments = scenario.segments();
        let mut speed_bounds = Vec::with_capacity(segments.len());
        for (e, s) in segments.iter().enumerate() {
            let hull = |q: usize| {
                if q > s.degree() {
                    return 0.0;
                }
                s.derivative_points(q)
                    .column_iter()
                    .map(|c| c.norm())
                    .fold(0.0, f64::max)
            };
            let (speed, accel) = (hull(1), hull(2));
            if !(speed.is_finite() && accel.is_finite()) {
                return Err(Invalid::one(
                    ErrorCode::NonFinite,
                    ptr("/segments", e),
                    format!(
                        "segment {e}'s velocity or acceleration overflows a 64-bit float: \
                         its control points are too far apart for its duration"
                    ),
                ));
            }
            speed_bounds.push(speed);
        }
        let reference = Reference::of(scenario)
            .ok_or_else(|| Invalid::one(ErrorCode::TooSmall, "/segments", "no segment"))?;
        let duration = reference.duration();
        if !duration.is_finite() {
            return Err(Invalid::one(
                ErrorCode::NonFinite,
                "/segments",
                "the segments' durations add up beyond a 64-bit float",
            ));
        }
        let limit = options.max_samples;
        let Some(count) = sample_count(duration, dt, limit) else {
            let wanted = (duration / dt).ceil() + 1.0;
            let at_least = duration / (limit.max(2) - 1) as f64;
            return Err(Invalid::one(
                ErrorCode::TooLarge,
                "/dt",
                format!(
                    "the reference's {duration} s sampled every {dt} s take {wanted} samples, \
                     over the limit of {limit}: use a larger dt (at least {:.3e} s)",
                    at_least * (1.0 + 1e-3)
                ),
            ));
        };

        let mut substeps = Vec::new();
        if let Some(l) = lookahead {
            let mut total: f64 = 0.0;
            for (s, speed) in segments.iter().zip(&speed_bounds) {
                let by_turn = (speed * s.duration() / (MAX_TURN_PER_SUBSTEP * l)).ceil();
                let by_degree = (SUBSTEPS_PER_DEGREE * s.degree() as u64) as f64;
                let n = by_turn.max(by_degree).max(1.0);
                total += n;
                if total > MAX_HEADING_SUBSTEPS as f64 {
                    return Err(Invalid::one(
                        ErrorCode::TooLarge,
                        "/lookahead",
                        format!(
                            "integrating the robot's heading over this reference with \
                             ℓ = {l} m takes more than {MAX_HEADING_SUBSTEPS} RK4 substeps (about \
                             the reference's length over {MAX_TURN_PER_SUBSTEP} ℓ): use a \
                             larger lookahead"
                        ),
                    ));
                }
                substeps.push(n as u64);
            }
        }
        Ok(Plan {
            dt,
            count,
            robot: lookahead.map(|l| (l, heading)),
            substeps,
            speed_bounds,
        })
    }

    fn run<E>(
        &self,
        scenario: &Scenario,
        poll: &mut impl FnMut() -> Result<(), E>,
    ) -> Result<Trajectory, E> {
        let segments = scenario.segments();
        let d = scenario.dim();
        // `Plan::new` made the reference
        let Some(reference) = Reference::of(scenario) else {
            return Ok(Trajectory {
                dt: self.dt,
                duration: 0.0,
                dim: d,
                robot: None,
                samples: Vec::new(),
            });
        };
        let duration = reference.duration();
        let zero_speed = ZERO_SPEED_REL * self.speed_bounds.iter().copied().fold(0.0, f64::max);
        // that of the velocity at t = 0 (as the first sample's), else where the reference first
        // goes
        let start_heading = (d == 2).then(|| {
            let v = segments[0].derivative(1, 0.0);
            if v.norm() > zero_speed {
                wrap(v[1].atan2(v[0]))
            } else {
                initial_direction(segments).unwrap_or(0.0)
            }
        });
        let robot = self.robot.map(|(lookahead, heading)| Robot {
            lookahead,
            initial_heading: heading.or(start_heading).unwrap_or(0.0),
        });
        let mut integrator = robot.map(|r| HeadingIntegrator::new(segments, &self.substeps, r));
        let mut heading = start_heading;

        let count = self.count as usize;
        let mut samples = Vec::with_capacity(count);
        for k in 0..count {
            if k.is_multiple_of(POLL_SAMPLES) {
                poll()?;
            }
            let t = if k + 1 == count {
                duration
            } else {
                k as f64 * self.dt
            };
            let (e, tau) = reference.locate(t);
            let seg = &segments[e];
            let position = seg.eval(tau);
            let velocity = seg.derivative(1, tau);
            let acceleration = seg.derivative(2, tau);
            if d == 2 && velocity.norm() > zero_speed {
                heading = Some(wrap(velocity[1].atan2(velocity[0])));
            }
            let robot = match (&mut integrator, robot) {
                (Some(int), Some(r)) => {
                    let theta = int.heading_at(e, tau, poll)?;
                    let (s, c) = theta.sin_cos();
                    let (vx, vy) = (velocity[0], velocity[1]);
                    Some(RobotState {
                        theta: wrap(theta),
                        v: c * vx + s * vy,
                        omega: (c * vy - s * vx) / r.lookahead,
                        axle: [position[0] - r.lookahead * c, position[1] - r.lookahead * s],
                    })
                }
                _ => None,
            };
            samples.push(Sample {
                t,
                segment: e,
                tau,
                position,
                velocity,
                acceleration,
                heading,
                robot,
            });
        }
        Ok(Trajectory {
            dt: self.dt,
            duration,
            dim: d,
            robot,
            samples,
        })
    }
}

/// `a` reduced modulo 2π into `(−π, π]`.
pub fn wrap(a: f64) -> f64 {
    if a > -PI && a <= PI {
        return a;
    }
    let r = a.rem_euclid(TAU);
    if r > PI {
        r - TAU
    } else {
        r
    }
}

/// The direction (rad) in which a 2-D chain of segments first moves: that of the first nonzero
/// `Δ^q P_0` (so of `p⁽ᑫ⁾(0)`) of the first segment that moves; none if none does.
fn initial_direction(segments: &[Bezier]) -> Option<f64> {
    for s in segments {
        let p = s.points();
        let first = p.column(0);
        let scale = p
            .column_iter()
            .map(|c| (c - first).amax())
            .fold(0.0, f64::max);
        if scale == 0.0 {
            continue;
        }
        let mut diff = p.clone();
        for _ in 0..s.degree() {
            let cols = diff.ncols();
            diff = diff.columns(1, cols - 1) - diff.columns(0, cols - 1);
            let v = diff.column(0);
            if v.norm() > crate::tolerance::POINT_REL * scale {
                return Some(wrap(v[1].atan2(v[0])));
            }
        }
    }
    None
}

/// One segment's velocity, evaluated without allocating (de Casteljau on its control points).
struct Velocity {
    points: Vec<[f64; 2]>,
    duration: f64,
}

impl Velocity {
    fn new(s: &Bezier) -> Velocity {
        let d1 = s.derivative_points(1);
        Velocity {
            points: d1.column_iter().map(|c| [c[0], c[1]]).collect(),
            duration: s.duration(),
        }
    }

    fn at(&self, tau: f64, work: &mut Vec<[f64; 2]>) -> [f64; 2] {
        let s = (tau / self.duration).clamp(0.0, 1.0);
        work.clear();
        work.extend_from_slice(&self.points);
        let n = work.len();
        for level in 1..n {
            for i in 0..n - level {
                let next = work[i + 1];
                let w = &mut work[i];
                w[0] = (1.0 - s) * w[0] + s * next[0];
                w[1] = (1.0 - s) * w[1] + s * next[1];
            }
        }
        work[0]
    }
}

/// `θ̇ = (−sinθ ṗ_x + cosθ ṗ_y)/ℓ` integrated by RK4 over each segment's fixed grid.
struct HeadingIntegrator {
    velocities: Vec<Velocity>,
    substeps: Vec<u64>,
    lookahead: f64,
    /// The grid point reached: segment, substep index, θ (not reduced) there.
    segment: usize,
    step: u64,
    theta: f64,
    /// Substeps taken, for polling.
    taken: u64,
    work: Vec<[f64; 2]>,
}

impl HeadingIntegrator {
    fn new(segments: &[Bezier], substeps: &[u64], robot: Robot) -> HeadingIntegrator {
        HeadingIntegrator {
            velocities: segments.iter().map(Velocity::new).collect(),
            substeps: substeps.to_vec(),
            lookahead: robot.lookahead,
            segment: 0,
            step: 0,
            theta: robot.initial_heading,
            taken: 0,
            work: Vec::new(),
        }
    }

    fn h(&self, e: usize) -> f64 {
        self.velocities[e].duration / self.substeps[e] as f64
    }

    /// θ at `τ` into segment `e`, at or after every time asked before.
    fn heading_at<E>(
        &mut self,
        e: usize,
        tau: f64,
        poll: &mut impl FnMut() -> Result<(), E>,
    ) -> Result<f64, E> {
        while self.segment < e {
            let n = self.substeps[self.segment];
            self.steps_to(n, poll)?;
            self.segment += 1;
            self.step = 0;
        }
        let n = self.substeps[e];
        let h = self.h(e);
        let target = ((tau / h).floor().max(0.0) as u64).min(n);
        if target > self.step {
            self.steps_to(target, poll)?;
        }
        let rest = tau - self.step as f64 * h;
        Ok(if rest > 0.0 {
            self.rk4(e, self.step as f64 * h, self.theta, rest)
        } else {
            self.theta
        })
    }

    /// Full substeps in the current segment up to grid point `target`.
    fn steps_to<E>(
        &mut self,
        target: u64,
        poll: &mut impl FnMut() -> Result<(), E>,
    ) -> Result<(), E> {
        let e = self.segment;
        let h = self.h(e);
        while self.step < target {
            self.theta = self.rk4(e, self.step as f64 * h, self.theta, h);
            self.step += 1;
            self.taken += 1;
            if self.taken.is_multiple_of(POLL_STEPS) {
                poll()?;
            }
        }
        Ok(())
    }

    /// One classical RK4 step of size `h` from `θ` at `τ` into segment `e`.
    fn rk4(&mut self, e: usize, tau: f64, theta: f64, h: f64) -> f64 {
        let l = self.lookahead;
        let v = &self.velocities[e];
        let f = |p: [f64; 2], th: f64| {
            let (s, c) = th.sin_cos();
            (c * p[1] - s * p[0]) / l
        };
        let p0 = v.at(tau, &mut self.work);
        let pm = v.at(tau + 0.5 * h, &mut self.work);
        let p1 = v.at(tau + h, &mut self.work);
        let k1 = f(p0, theta);
        let k2 = f(pm, theta + 0.5 * h * k1);
        let k3 = f(pm, theta + 0.5 * h * k2);
        let k4 = f(p1, theta + h * k3);
        theta + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    }
}

#[cfg(test)]
mod tests;
