//! One agent's journey: the modes and events of method §6 and what is measured along the way.

use nalgebra::DVector;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use std::collections::VecDeque;

use super::linear::{ClosedLoop, OpenLoop};
use super::outcome::{AgentError, AgentErrorCode, AgentOutcome, Switch};
use super::spec::{step_count, AgentStart, Clock, Control, Model, Noise, Push, RolloutSpec};
use super::unicycle::Unicycle;
use crate::cancel::{Cancel, Cancelled, POLL_STEPS};
use crate::runtime::{bundle_of_controllers, Bundle, Mode, StartError, Status, Tracker};
use crate::scenario::Scenario;
use crate::synthesis::{disturbance_speed, Controller};
use crate::tolerance::{
    ARRIVAL_REL, DECAY_ABS_EXACT, DECAY_ABS_UNICYCLE, DECAY_REL, EVENT_REL, TUBE_REL,
};

/// How the held noise of a step is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Draw {
    /// `σ · N(0, 1)` per component.
    Gaussian(f64),
    /// `w̄ (2U − 1)` per component, `U` uniform in `[0, 1)`: `|w_j| ≤ w̄` exactly.
    Uniform(f64),
}

/// Everything agents share: the scenario, its controllers as the runtime's bundle, one
/// discretized closed loop per cell, and the rollout's settings. Built once per rollout.
pub(super) struct World<'a> {
    scenario: &'a Scenario,
    bundle: Bundle,
    loops: Vec<ClosedLoop>,
    dt: f64,
    horizon: f64,
    steps: u64,
    sample_every: u64,
    monitor: bool,
    /// How noise is drawn and its seed, only for a positive size.
    noise: Option<(Draw, u64)>,
    model: Model,
    max_gain: f64,
    goal: DVector<f64>,
    arrival_tolerance: f64,
    decay_abs: f64,
    /// ρ of a tube certificate.
    tube_radius: Option<f64>,
    clock: Clock,
    /// With a control period: its length and the latency in steps, and the plant's open loop.
    sampled: Option<Sampling>,
}

/// A control period of `period` steps, commands from the state `latency` steps old, the plant
/// integrated exactly under the held command.
struct Sampling {
    period: u64,
    latency: usize,
    plant: OpenLoop,
}

impl<'a> World<'a> {
    /// Needs one controller per cell (anything else is refused before a rollout starts).
    pub fn new(
        scenario: &'a Scenario,
        controllers: &[Controller],
        spec: &RolloutSpec,
    ) -> Result<World<'a>, AgentError> {
        let cells = scenario.cells().len();
        let goal = scenario.segments().last().map(|s| s.last());
        let no_controller = || AgentError {
            code: AgentErrorCode::NoController,
            message: format!(
                "{} controllers for {cells} cells: every cell needs a certified controller",
                controllers.len()
            ),
        };
        let (Some(goal), true) = (goal, controllers.len() == cells) else {
            return Err(no_controller());
        };
        let bundle = bundle_of_controllers(scenario, controllers).map_err(|_| no_controller())?;
        let loops: Vec<ClosedLoop> = bundle
            .legs()
            .iter()
            .map(|leg| ClosedLoop::new(scenario.dynamics(), leg, spec.dt))
            .collect();
        let noise = spec.noise.filter(|n| n.size() > 0.0).map(|n| match n {
            Noise::Gaussian { std, seed } => (Draw::Gaussian(std), seed),
            Noise::Uniform { bound, seed } => (Draw::Uniform(bound), seed),
        });
        let scale = scenario.scale();
        let arrival_tolerance = ARRIVAL_REL * scale
            + noise.map_or(0.0, |(draw, _)| {
                loops.last().map_or(0.0, |lp| match draw {
                    Draw::Gaussian(std) => 3.0 * noise_floor(lp, std, spec.dt),
                    Draw::Uniform(bound) => {
                        disturbance_speed(scenario.dynamics(), bound) / lp.gamma
                    }
                })
            });
        let tube_radius = scenario.params().certificate.tube_radius();
        let decay_abs = match spec.model {
            Model::Integrator => DECAY_ABS_EXACT,
            Model::Unicycle { .. } => DECAY_ABS_UNICYCLE,
        } * scale;
        let sampled = match spec.control {
            Control::Continuous => None,
            Control::Sampled { latency, .. } => Some(Sampling {
                period: spec.control.period_steps(spec.dt),
                latency: (latency / spec.dt).round() as usize,
                plant: OpenLoop::new(scenario.dynamics(), spec.dt),
            }),
        };
        Ok(World {
            scenario,
            bundle,
            loops,
            clock: spec.clock.clone(),
            sampled,
            dt: spec.dt,
            horizon: spec.horizon,
            steps: step_count(spec.horizon, spec.dt),
            sample_every: spec.sample_every.max(1),
            monitor: spec.monitor,
            noise,
            model: spec.model,
            max_gain: scenario.params().max_gain,
            goal,
            arrival_tolerance,
            decay_abs,
            tube_radius,
        })
    }

    /// Simulates agent `index` (its noise stream) from `start`, or says why it cannot; polls
    /// `cancel` every [`POLL_STEPS`] steps.
    pub fn run(
        &self,
        index: usize,
        start: &AgentStart,
        cancel: &Cancel,
    ) -> Result<AgentOutcome, Cancelled> {
        cancel.check()?;
        Ok(
            match Tracker::start(&self.bundle, start.start.as_slice(), start.cell) {
                Ok(tracker) => {
                    let mut agent = Agent::new(self, index, start, tracker);
                    agent.run(cancel)?;
                    if agent.diverged {
                        failed(start.start.as_slice().to_vec(), diverged())
                    } else {
                        agent.report(start)
                    }
                }
                Err(error) => failed(start.start.as_slice().to_vec(), start_error(error)),
            },
        )
    }
}

/// The report of an agent that was not simulated: no path, clearance and error 0 (meaningless; the
/// summary ignores it), and the reason.
pub(super) fn failed(start: Vec<f64>, error: AgentError) -> AgentOutcome {
    AgentOutcome {
        start,
        start_cell: None,
        path: Vec::new(),
        monitor: Vec::new(),
        min_clearance: 0.0,
        collided: false,
        arrived: false,
        arrival_time: None,
        final_error: 0.0,
        max_error: 0.0,
        started_in_tube: None,
        tube_held: None,
        time_outside_tube: None,
        switches: Vec::new(),
        decay_bound_held: None,
        saturated_steps: None,
        error: Some(error),
    }
}

/// The per-agent error of an agent whose state left the floating-point range.
pub(super) fn diverged() -> AgentError {
    AgentError::new(
        AgentErrorCode::SimulationDiverged,
        "the simulated state left the floating-point range (are the dynamics' entries enormous?)",
    )
}

/// The per-agent error of a start the tracker refuses.
fn start_error(error: StartError) -> AgentError {
    let code = match error {
        StartError::OutsideNamedCell(_) => AgentErrorCode::StartOutsideCell,
        StartError::OutsideCells(_) => AgentErrorCode::OutsideCells,
        // validation gives every start the scenario's dimension, finite
        StartError::BadState(_) => AgentErrorCode::SimulationFailed,
    };
    AgentError {
        code,
        message: error.to_string(),
    }
}

/// A bound on the stationary RMS tracking error under held noise `σ`: with `e⁺ = Φ_e e + Γ w`,
/// `‖Φ_e‖ ≤ e^{−γ dt}`, `E‖e⁺‖² ≤ e^{−2γ dt} E‖e‖² + σ²‖Γ‖²_F`.
fn noise_floor(lp: &ClosedLoop, std: f64, dt: f64) -> f64 {
    let contraction = 1.0 - (-2.0 * lp.gamma * dt).exp();
    std * lp.full.gamma_x.norm() / contraction.max(f64::MIN_POSITIVE).sqrt()
}

/// `‖e(t)‖ ≤ e^{−γ(t−t_s)} ‖e(t_s)‖` on the current interval (a mode or cell change starts one).
#[derive(Debug, Clone, Copy)]
struct DecayCheck {
    held: bool,
    t_s: f64,
    e_s: f64,
    gamma: f64,
}

struct Agent<'w, 'a> {
    world: &'w World<'a>,
    /// The runtime's tracker: start, clock, switching and rest rules, the reference in use.
    tracker: Tracker<'w>,
    start_cell: usize,
    t: f64,
    /// `(x, x_p)`: the controlled point (the unicycle's look-ahead point) and the reference in use,
    /// as the tracker gives it.
    z: DVector<f64>,
    tmp: DVector<f64>,
    unicycle: Option<Unicycle>,
    rng: Option<(ChaCha8Rng, Draw)>,
    w: DVector<f64>,
    min_clearance: f64,
    /// `max_t ‖e(t)‖`.
    max_error: f64,
    /// `‖e(0)‖`.
    initial_error: f64,
    /// `‖e‖ ≤ ρ (1 + 10⁻⁹)` so far (tube certificates).
    tube_held: bool,
    /// Time in steps that ended outside the tube (tube certificates).
    time_outside_tube: f64,
    decay: Option<DecayCheck>,
    arrival_time: Option<f64>,
    switches: Vec<Switch>,
    path: Vec<Vec<f64>>,
    /// `[‖e‖, clearance]` per path sample, when the spec asks.
    monitor: Vec<[f64; 2]>,
    saturated_steps: u64,
    pushes: Vec<Push>,
    /// Pushes applied so far.
    pushed: usize,
    /// With a control period: the held command and what it was computed from.
    held: Option<Held>,
    /// The state left the floating-point range: the agent stops and reports it.
    diverged: bool,
}

/// The command held over a control period, the tracker's status when it was computed and when,
/// and the measured states of the latency window (newest first).
struct Held {
    u: Vec<f64>,
    wheels: [f64; 2],
    status: Status,
    since: f64,
    /// The axle pose `(x, y, θ)` of a unicycle, else the position.
    history: VecDeque<Vec<f64>>,
    /// The reference position at the current time.
    reference: Vec<f64>,
}

impl<'w, 'a> Agent<'w, 'a> {
    fn new(
        world: &'w World<'a>,
        index: usize,
        start: &AgentStart,
        mut tracker: Tracker<'w>,
    ) -> Self {
        let x0 = &start.start;
        let cell = tracker.segment();
        tracker.set_governor(world.clock.governor);
        let mut z = DVector::zeros(state_len(world, cell));
        z.rows_mut(0, x0.len()).copy_from(x0);
        let unicycle = match world.model {
            Model::Integrator => None,
            Model::Unicycle {
                lookahead,
                max_speed,
                max_turn_rate,
            } => Some(Unicycle::new(
                x0.as_slice(),
                start.heading,
                lookahead,
                max_speed,
                max_turn_rate,
                world.max_gain,
            )),
        };
        let rng = world.noise.map(|(draw, seed)| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(index as u64);
            (rng, draw)
        });
        let capacity = (world.steps / world.sample_every + 2) as usize;
        let mut agent = Agent {
            world,
            tracker,
            start_cell: cell,
            t: 0.0,
            tmp: DVector::zeros(z.len()),
            z,
            unicycle,
            rng,
            w: DVector::zeros(world.scenario.dynamics().inputs()),
            min_clearance: f64::INFINITY,
            max_error: 0.0,
            initial_error: 0.0,
            tube_held: true,
            time_outside_tube: 0.0,
            // without noise and with continuous control the decay bound is checked, from t = 0
            decay: (world.noise.is_none() && world.sampled.is_none()).then_some(DecayCheck {
                held: true,
                t_s: 0.0,
                e_s: 0.0,
                gamma: 0.0,
            }),
            arrival_time: None,
            switches: Vec::new(),
            path: Vec::with_capacity(capacity),
            monitor: Vec::with_capacity(if world.monitor { capacity } else { 0 }),
            saturated_steps: 0,
            pushes: start.pushes.clone(),
            pushed: 0,
            held: world.sampled.as_ref().map(|s| Held {
                u: vec![0.0; world.scenario.dynamics().inputs()],
                wheels: [0.0; 2],
                status: Status {
                    mode: Mode::Tracking,
                    segment: cell,
                    tau: 0.0,
                    rate: 0.0,
                    error: 0.0,
                    clearance: 0.0,
                    in_tube: None,
                    switched: false,
                },
                since: 0.0,
                history: VecDeque::with_capacity(s.latency + 1),
                reference: vec![0.0; world.scenario.dim()],
            }),
            diverged: false,
        };
        agent.sync_reference();
        agent.new_interval();
        agent.initial_error = agent.tracking_error();
        agent
    }

    fn d(&self) -> usize {
        self.world.scenario.dim()
    }

    fn seg(&self) -> usize {
        self.tracker.segment()
    }

    fn run(&mut self, cancel: &Cancel) -> Result<(), Cancelled> {
        let world = self.world;
        self.observe();
        self.sample();
        // polled every POLL_STEPS steps, or every POLL_STEPS RK4 substeps of a unicycle (which takes
        // up to 4096 of them per step at extreme speeds)
        let mut work = 0;
        for k in 1..=world.steps {
            work += 1 + self.unicycle.as_mut().map_or(0, Unicycle::take_substeps);
            if work >= POLL_STEPS {
                work = 0;
                cancel.check()?;
            }
            let end = if k == world.steps {
                world.horizon
            } else {
                k as f64 * world.dt
            };
            self.before_step();
            let begin = self.t;
            match &world.sampled {
                None => self.step(end),
                Some(sampling) => self.step_sampled(sampling, k, end),
            }
            if self.diverged {
                return Ok(());
            }
            if self.unicycle.as_mut().is_some_and(Unicycle::take_saturated) {
                self.saturated_steps += 1;
            }
            self.observe();
            if let Some(rho) = world.tube_radius {
                if !in_tube(self.tracking_error(), rho) {
                    self.time_outside_tube += self.t - begin;
                }
            }
            if world.sampled.is_none() && self.tracker.mode() == Mode::AtRest {
                self.measure();
            }
            if k % world.sample_every == 0 || k == world.steps {
                self.sample();
            }
        }
        Ok(())
    }

    /// At a step's start: the clock's requested rate, and the pushes due (each moves the agent and
    /// starts a new interval of the decay bound).
    fn before_step(&mut self) {
        let due = self.t + EVENT_REL * self.world.dt;
        self.tracker.set_rate(self.world.clock.rate_at(due));
        while let Some(push) = self.pushes.get(self.pushed).filter(|p| p.t <= due) {
            let by = push.by.clone();
            self.pushed += 1;
            let d = self.d();
            for k in 0..d {
                self.z[k] += by[k];
            }
            if let Some(robot) = &mut self.unicycle {
                robot.displace([by[0], by[1]]);
            }
            self.new_interval();
            self.observe();
        }
    }

    /// One step under sampled control: at the start of every control period the tracker computes
    /// the command from the state measured `latency` earlier (and applies its rules to it); the
    /// plant is integrated exactly under the held command.
    fn step_sampled(&mut self, sampling: &Sampling, k: u64, end: f64) {
        self.draw_noise();
        let Some(mut held) = self.held.take() else {
            return;
        };
        // the newest measurement in front, reusing the oldest's buffer once the window is full
        let mut now = if held.history.len() > sampling.latency {
            held.history.pop_back().unwrap_or_default()
        } else {
            Vec::new()
        };
        self.measurement(&mut now);
        held.history.push_front(now);
        if (k - 1).is_multiple_of(sampling.period) {
            let measured = held.history.back().cloned().unwrap_or_default();
            let period = sampling.period as f64 * self.world.dt;
            let from = self.seg();
            let before = self.tracker.mode();
            let status = match (&self.unicycle, self.world.model) {
                (Some(_), Model::Unicycle { lookahead, .. }) => {
                    self.tracker
                        .step_unicycle(period, &measured, lookahead, &mut held.wheels)
                }
                _ => self.tracker.step(period, &measured, &mut held.u),
            };
            if status.is_err() {
                self.diverged = true;
            }
            if let Ok(status) = status {
                if status.switched {
                    self.switches.push(Switch {
                        t: self.t,
                        from,
                        to: status.segment,
                    });
                }
                held.status = status;
                held.since = self.t;
                if status.switched || status.mode != before {
                    self.place_reference(&mut held);
                    self.new_interval();
                    self.observe();
                }
            }
        }
        let h = end - self.t;
        let w = self.rng.as_ref().map(|_| &self.w);
        match &mut self.unicycle {
            Some(robot) => {
                robot.drive(held.wheels, w, h);
                let q = robot.look_ahead();
                self.z[0] = q[0];
                self.z[1] = q[1];
            }
            None => {
                let d = self.d();
                let x = sampling
                    .plant
                    .step(&self.z.rows(0, d).into_owned(), &held.u, w, h);
                self.z.rows_mut(0, d).copy_from(&x);
            }
        }
        self.t = end;
        self.place_reference(&mut held);
        self.held = Some(held);
    }

    /// Under sampled control, the reference position at the current time into `z`: where the
    /// tracker's clock has run since the last command, at that command's rate (the rest point at
    /// rest).
    fn place_reference(&mut self, held: &mut Held) {
        let d = self.d();
        let st = held.status;
        match st.mode {
            Mode::Tracking => {
                let tau = st.tau + st.rate * (self.t - held.since);
                self.tracker.position_at(tau, &mut held.reference);
            }
            Mode::AtRest | Mode::Done => {
                let points = self.world.bundle.legs()[st.segment].segment().points();
                for (k, v) in held.reference.iter_mut().enumerate() {
                    *v = points[(k, points.ncols() - 1)];
                }
            }
        }
        self.z.rows_mut(d, d).copy_from_slice(&held.reference);
    }

    /// What a robot's sensors give, into `out`: the axle pose of a unicycle, else the position.
    fn measurement(&self, out: &mut Vec<f64>) {
        out.clear();
        match &self.unicycle {
            Some(robot) => out.extend_from_slice(&robot.pose()),
            None => out.extend_from_slice(self.position()),
        }
    }

    /// One integration step from `t` to `end`, split where the segment ends; on return `t = end`.
    fn step(&mut self, end: f64) {
        self.draw_noise();
        // the measurement at the step's start: events already happened; it sets the rate
        self.measure();
        if self.diverged {
            return;
        }
        let dt = self.world.dt;
        let eps = EVENT_REL * dt;
        let mut left = end - self.t;
        let mut full = (left - dt).abs() <= eps;
        loop {
            let to_end = self.tracker.time_to_segment_end();
            if to_end <= left + eps {
                // the segment ends within this step (at its end, if within eps of it)
                let at_step_end = (left - to_end).abs() <= eps;
                let piece = if at_step_end { left } else { to_end.max(0.0) };
                self.advance(piece, full && at_step_end);
                self.tracker.end_segment();
                self.sync_reference();
                left -= piece;
                self.t = if at_step_end { end } else { self.t + piece };
                self.observe();
                self.measure();
                if self.diverged || at_step_end || left <= eps {
                    self.t = end;
                    return;
                }
                // an event at the step's start (τ₀ = T_e) leaves the whole step to the cached Φ
                full &= piece <= 0.0;
                continue;
            }
            self.advance(left, full);
            self.t = end;
            return;
        }
    }

    /// The tracker's measurement of the current state: it applies the switching and rest rules
    /// (recorded here: a switch, or the start of a rest, begins a new decay interval) and sets the
    /// rate for what follows.
    fn measure(&mut self) {
        let before = self.tracker.mode();
        let from = self.seg();
        let x = self.position().to_vec();
        // the state has the bundle's dimension; a non-finite one ends the agent
        let Ok(status) = self.tracker.measure(&x) else {
            self.diverged = true;
            return;
        };
        if status.switched {
            self.switches.push(Switch {
                t: self.t,
                from,
                to: status.segment,
            });
            self.z = DVector::zeros(state_len(self.world, status.segment));
            self.z.rows_mut(0, x.len()).copy_from_slice(&x);
            self.tmp = DVector::zeros(self.z.len());
        }
        self.sync_reference();
        if status.switched || before != status.mode {
            self.new_interval();
            self.observe();
        }
    }

    /// The reference part of `z` from the tracker.
    fn sync_reference(&mut self) {
        let d = self.d();
        let n = self.z.len() - d;
        self.tracker
            .reference_state(&mut self.z.as_mut_slice()[d..d + n]);
    }

    fn advance(&mut self, h: f64, full: bool) {
        if h <= 0.0 {
            return;
        }
        let lp = &self.world.loops[self.seg()];
        let moving = self.tracker.mode() == Mode::Tracking && self.tracker.rate() > 0.0;
        let w = self.rng.as_ref().map(|_| &self.w);
        match &mut self.unicycle {
            Some(robot) => robot.advance(lp, &mut self.z, moving, w, h),
            None => {
                if full {
                    lp.full.step(&self.z, w, &mut self.tmp);
                } else {
                    lp.partial(h).step(&self.z, w, &mut self.tmp);
                }
                let d = self.d();
                let x = self.tmp.rows(0, d).into_owned();
                self.z.rows_mut(0, d).copy_from(&x);
            }
        }
        self.tracker.advance(h);
        self.sync_reference();
    }

    /// `w ~ N(0, σ² I_m)` or uniform in `[−w̄, w̄]^m`, held over the coming step.
    fn draw_noise(&mut self) {
        match &mut self.rng {
            Some((rng, Draw::Gaussian(std))) => {
                for v in self.w.iter_mut() {
                    *v = *std * rng.sample::<f64, _>(StandardNormal);
                }
            }
            Some((rng, Draw::Uniform(bound))) => {
                for v in self.w.iter_mut() {
                    *v = *bound * (2.0 * rng.random::<f64>() - 1.0);
                }
            }
            None => {}
        }
    }

    fn position(&self) -> &[f64] {
        &self.z.as_slice()[..self.d()]
    }

    /// `‖x − p‖`.
    fn tracking_error(&self) -> f64 {
        let d = self.d();
        let z = self.z.as_slice();
        (0..d)
            .map(|k| (z[k] - z[d + k]).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    fn new_interval(&mut self) {
        let e = self.tracking_error();
        let gamma = self.world.loops[self.seg()].gamma;
        let t = self.t;
        if let Some(check) = &mut self.decay {
            check.t_s = t;
            check.e_s = e;
            check.gamma = gamma;
        }
    }

    /// Clearance in the active cell, the error and its tube, the decay bound, and arrival, at the
    /// current state.
    fn observe(&mut self) {
        let leg = &self.world.bundle.legs()[self.seg()];
        self.min_clearance = self.min_clearance.min(leg.clearance_at(self.position()));
        let e = self.tracking_error();
        self.max_error = self.max_error.max(e);
        if let Some(rho) = self.world.tube_radius {
            self.tube_held &= in_tube(e, rho);
        }
        let (t, abs) = (self.t, self.world.decay_abs);
        if let Some(check) = &mut self.decay {
            let bound = (-check.gamma * (t - check.t_s)).exp() * check.e_s;
            if e > bound * (1.0 + DECAY_REL) + abs {
                check.held = false;
            }
        }
        if self.tracker.mode() == Mode::Done
            && self.arrival_time.is_none()
            && self.goal_distance() <= self.world.arrival_tolerance
        {
            self.arrival_time = Some(self.t);
        }
    }

    fn goal_distance(&self) -> f64 {
        self.position()
            .iter()
            .zip(self.world.goal.iter())
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    fn sample(&mut self) {
        let mut row = Vec::with_capacity(self.d() + 2);
        row.push(self.t);
        row.extend_from_slice(self.position());
        if let Some(robot) = &self.unicycle {
            row.push(robot.heading());
        }
        self.path.push(row);
        if self.world.monitor {
            let clearance = self.world.bundle.legs()[self.seg()].clearance_at(self.position());
            self.monitor.push([self.tracking_error(), clearance]);
        }
    }

    fn report(self, start: &AgentStart) -> AgentOutcome {
        let limited = matches!(
            self.world.model,
            Model::Unicycle { max_speed, max_turn_rate, .. }
                if max_speed.is_some() || max_turn_rate.is_some()
        );
        let final_error = self.goal_distance();
        let rho = self.world.tube_radius;
        AgentOutcome {
            start: start.start.as_slice().to_vec(),
            start_cell: Some(self.start_cell),
            path: self.path,
            monitor: self.monitor,
            min_clearance: self.min_clearance,
            collided: self.min_clearance < 0.0,
            arrived: self.arrival_time.is_some(),
            arrival_time: self.arrival_time,
            final_error,
            max_error: self.max_error,
            started_in_tube: rho.map(|rho| in_tube(self.initial_error, rho)),
            tube_held: rho.map(|_| self.tube_held),
            time_outside_tube: rho.map(|_| self.time_outside_tube),
            switches: self.switches,
            decay_bound_held: self.decay.map(|c| c.held),
            saturated_steps: limited.then_some(self.saturated_steps),
            error: None,
        }
    }
}

/// Length of `z = (x, x_p)` on segment `e`: `d (n_e + 2)`.
fn state_len(world: &World, e: usize) -> usize {
    world.loops[e].state_len()
}

/// An error of `e` is inside the tube of radius `rho` (method §7's `‖e‖ ≤ ρ (1 + 10⁻⁹)`).
fn in_tube(e: f64, rho: f64) -> bool {
    e <= rho * (1.0 + TUBE_REL)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Parameters;
    use crate::synthesis::Gain;
    use crate::testing::{polygon, scenario};
    use nalgebra::DMatrix;

    /// The held noise of `steps` steps of agent `index`, component by component.
    fn draws(noise: Noise, index: usize, steps: usize) -> Vec<f64> {
        let s = scenario(
            &[polygon(&[[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]])],
            &[(&[&[0.5, 1.0], &[3.5, 1.0]], 3.0)],
            Parameters::default(),
        );
        let gain = Gain::from_g(-DMatrix::identity(2, 2), s.dynamics(), 1);
        let controllers = [Controller { gain, gamma: 1.0 }];
        let spec = RolloutSpec {
            agents: Vec::new(),
            random: None,
            dt: 0.01,
            horizon: 1.0,
            noise: Some(noise),
            model: Model::Integrator,
            sample_every: 1,
            monitor: false,
            control: Default::default(),
            clock: Default::default(),
        };
        let world = World::new(&s, &controllers, &spec).unwrap();
        let start = AgentStart {
            start: DVector::from_vec(vec![0.5, 1.0]),
            cell: None,
            heading: 0.0,
            pushes: Vec::new(),
        };
        let tracker = Tracker::start(&world.bundle, start.start.as_slice(), None).unwrap();
        let mut agent = Agent::new(&world, index, &start, tracker);
        (0..steps)
            .flat_map(|_| {
                agent.draw_noise();
                agent.w.iter().copied().collect::<Vec<f64>>()
            })
            .collect()
    }

    #[test]
    fn uniform_noise_stays_within_its_bound_and_has_the_uniform_moments() {
        let bound = 0.3;
        let w = draws(Noise::Uniform { bound, seed: 9 }, 0, 20_000);
        assert!(w.iter().all(|v| v.abs() <= bound), "a draw beyond w̄");
        let largest = w.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(largest > 0.999 * bound, "{largest}");
        let n = w.len() as f64;
        let mean = w.iter().sum::<f64>() / n;
        let var = w.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
        // mean 0 (its standard error is ≈ 0.001 here), variance w̄²/3, and a flat histogram
        assert!(mean.abs() < 0.005, "{mean}");
        assert!((var / (bound * bound / 3.0) - 1.0).abs() < 0.03, "{var}");
        for k in 0..6 {
            let lo = -bound + k as f64 * bound / 3.0;
            let share = w
                .iter()
                .filter(|&&v| lo <= v && v < lo + bound / 3.0)
                .count() as f64
                / n;
            assert!((share - 1.0 / 6.0).abs() < 0.01, "bin {k}: {share}");
        }
    }

    #[test]
    fn noise_is_reproducible_per_seed_and_agent() {
        let uniform = |seed, index| draws(Noise::Uniform { bound: 1.0, seed }, index, 50);
        assert_eq!(uniform(1, 0), uniform(1, 0));
        assert_ne!(uniform(1, 0), uniform(2, 0));
        assert_ne!(uniform(1, 0), uniform(1, 1));
        // Gaussian and uniform noise of one seed and agent are different draws of one stream
        let gaussian = draws(Noise::Gaussian { std: 1.0, seed: 1 }, 0, 50);
        assert_ne!(gaussian, uniform(1, 0));
        assert!(gaussian.iter().any(|v| v.abs() > 1.0));
    }
}
