//! The tracker: the certified controller as a robot runs it, one measurement at a time.

use super::bundle::{Bundle, Leg};
use super::unicycle::{look_ahead, wheel_command};
use crate::tolerance::{CLOCK_END_REL, TUBE_REL};

/// What the tracker is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Following the active segment; its clock advances at the rate in effect.
    Tracking,
    /// At rest at the end of the active segment (the switching point), waiting for the robot to
    /// enter the next cell (shrunk by the clearance); it switches as soon as a measurement is in it.
    AtRest,
    /// At rest at the end of the last segment, for good.
    Done,
}

impl Mode {
    /// The code the C export returns for the mode: 0 tracking, 1 at rest, 2 done.
    pub fn code(self) -> i32 {
        match self {
            Mode::Tracking => 0,
            Mode::AtRest => 1,
            Mode::Done => 2,
        }
    }
}

/// The governor of a tube certificate: it slows the reference clock as the tracking error
/// approaches the tube's radius ρ and pauses it outside the tube. The clock runs at the requested
/// rate times `φ(‖e‖)`: 1 for `‖e‖ ≤ max(slow_from · ρ, β/γ)`, falling linearly to 0 at
/// `‖e‖ = ρ`, and 0 beyond. `β/γ` is the error the disturbance alone can hold (β the largest
/// `‖B w‖`, γ the segment's rate): below it the clock never slows, so a robot under the largest
/// disturbance the certificate covers never crawls. The certificate covers every rate in `[0, 1]` (method §7), so the governor never
/// leaves it; outside the tube the certificate promises nothing, and a paused reference lets the
/// error decay toward it (`D⁺‖e‖ ≤ −γ‖e‖ + β < 0` while `‖e‖ > β/γ`, and `β/γ ≤ ρ`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Governor {
    slow_from: f64,
}

impl Default for Governor {
    /// Slowing from half the radius.
    fn default() -> Self {
        Governor { slow_from: 0.5 }
    }
}

impl Governor {
    /// A governor that starts slowing at `max(slow_from · ρ, β/γ)`; `slow_from ∈ [0, 1)`.
    pub fn new(slow_from: f64) -> Option<Governor> {
        (0.0..1.0)
            .contains(&slow_from)
            .then_some(Governor { slow_from })
    }

    pub fn slow_from(&self) -> f64 {
        self.slow_from
    }

    /// `φ(‖e‖)` for a tube of radius `rho`, in a segment where the disturbance alone can hold the
    /// error at `settled = β/γ` (0 without a disturbance).
    pub fn factor(&self, error: f64, rho: f64, settled: f64) -> f64 {
        let from = (self.slow_from * rho).max(settled);
        if error >= rho {
            0.0
        } else if error <= from {
            1.0
        } else {
            (rho - error) / (rho - from)
        }
    }
}

/// What one step did, beside the command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Status {
    /// The mode the command was computed in.
    pub mode: Mode,
    /// The active segment (and cell).
    pub segment: usize,
    /// The reference time τ of the command, in `[0, T_e]`.
    pub tau: f64,
    /// The clock rate the command used and the clock then advanced at (0 at rest).
    pub rate: f64,
    /// `‖x − p‖`, the tracking error (at rest, the distance to the rest point).
    pub error: f64,
    /// The robot's distance to the nearest wall of the active cell shrunk by the clearance;
    /// negative outside it, where the certificate in force says nothing.
    pub clearance: f64,
    /// `‖e‖ ≤ ρ (1 + 10⁻⁹)`, for tube certificates.
    pub in_tube: Option<bool>,
    /// The measurement made it switch to this segment (at `τ = 0`) just before the command.
    pub switched: bool,
}

/// A measurement or step the tracker refuses (the C export's negative return codes). A refused
/// step changes nothing: neither the tracker nor the command. [`Tracker::step`] checks the time
/// step, then the command's length, then the state; [`Tracker::step_unicycle`] checks the
/// dynamics and the look-ahead, then the pose, then as `step`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum StepError {
    /// A slice of the wrong length (state `d`, command `m`; a unicycle pose has 3 numbers).
    #[error("a state of {got} numbers where {expected} are expected")]
    Dimension { expected: usize, got: usize },
    /// A state with NaN or an infinity.
    #[error("the measured state is not finite")]
    NonFinite,
    /// A time step that is negative or not finite.
    #[error("the time step must be finite and not negative")]
    BadStep,
    /// The unicycle command is asked of a bundle that is not the 2-D single integrator, or with a
    /// look-ahead distance that is not finite and positive.
    #[error("the unicycle command needs the 2-D single integrator and a positive look-ahead")]
    NotUnicycle,
}

impl StepError {
    /// The C export's return code for the error.
    pub fn code(self) -> i32 {
        match self {
            StepError::Dimension { .. } => -1,
            StepError::NonFinite => -2,
            StepError::BadStep => -3,
            StepError::NotUnicycle => -4,
        }
    }
}

/// Why a tracker cannot start from a state.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StartError {
    /// The start has the wrong length or is not finite.
    #[error("{0}")]
    BadState(StepError),
    /// The named cell does not exist or does not contain the start (shrunk by the clearance).
    #[error("{0}")]
    OutsideNamedCell(String),
    /// No cell (shrunk by the clearance) contains the start.
    #[error("{0}")]
    OutsideCells(String),
}

/// The certified controller of a [`Bundle`], run one measurement at a time (method §8).
///
/// A robot's loop calls [`Tracker::step`] at its own rate with the measured position: the
/// tracker first applies the switching and rest rules to the measurement, computes the command
/// `u = K_y x + K_0 p(τ) + K_1 s p′(τ)` for the reference at the current τ, and then advances
/// its clock by `s · dt` (never past the segment's end, where it waits for the next measurement
/// to decide). `s` is the rate set by [`Tracker::set_rate`], raised to the segment's
/// [`Leg::min_rate`] and, with a governor, lowered near the tube's edge. Nothing allocates after
/// [`Tracker::start`].
#[derive(Debug, Clone)]
pub struct Tracker<'b> {
    bundle: &'b Bundle,
    leg: usize,
    tau: f64,
    mode: Mode,
    requested: f64,
    governor: Option<Governor>,
    /// The rate in effect since the last measurement.
    rate: f64,
    /// The reference position and velocity in use (`s p′`), from the last measurement.
    p: Vec<f64>,
    v: Vec<f64>,
    /// `u` of the unicycle command.
    u: Vec<f64>,
}

impl<'b> Tracker<'b> {
    /// A tracker whose robot is at `x0`: its segment is that of `cell` (which must contain `x0`,
    /// shrunk by the clearance) or of the lowest-index cell that contains it, and its clock starts
    /// at the closest point `τ₀ = argmin ‖p(τ) − x0‖` of that segment (method §6).
    pub fn start(bundle: &'b Bundle, x0: &[f64], cell: Option<usize>) -> Result<Self, StartError> {
        let d = bundle.dim();
        check_state(x0, d).map_err(StartError::BadState)?;
        let legs = bundle.legs();
        let leg = match cell {
            Some(e) => match legs.get(e) {
                Some(l) if l.clearance_at(x0) >= 0.0 => e,
                Some(l) => {
                    return Err(StartError::OutsideNamedCell(format!(
                        "the start is at least {} m outside cell {e} shrunk by the clearance, \
                         the cell it names",
                        metres(-l.clearance_at(x0))
                    )))
                }
                None => {
                    return Err(StartError::OutsideNamedCell(format!(
                        "cell {e} does not exist (the route has {})",
                        legs.len()
                    )))
                }
            },
            None => match legs.iter().position(|l| l.clearance_at(x0) >= 0.0) {
                Some(e) => e,
                None => {
                    let nearest = legs
                        .iter()
                        .map(|l| -l.clearance_at(x0))
                        .fold(f64::INFINITY, f64::min);
                    return Err(StartError::OutsideCells(format!(
                        "the start lies outside every cell shrunk by the clearance (by at least \
                         {} m)",
                        metres(nearest)
                    )));
                }
            },
        };
        let x0v = nalgebra::DVector::from_column_slice(x0);
        let tau = legs[leg].segment().closest_time(&x0v);
        let mut tracker = Tracker {
            bundle,
            leg,
            tau,
            mode: Mode::Tracking,
            requested: 1.0,
            governor: None,
            rate: 0.0,
            p: vec![0.0; d],
            v: vec![0.0; d],
            u: vec![0.0; bundle.inputs()],
        };
        tracker.evaluate();
        Ok(tracker)
    }

    pub fn bundle(&self) -> &'b Bundle {
        self.bundle
    }

    /// The active segment.
    pub fn segment(&self) -> usize {
        self.leg
    }

    /// The reference time τ on the active segment.
    pub fn tau(&self) -> f64 {
        self.tau
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Sets the requested clock rate `s`, clamped into `[0, 1]` (NaN pauses): 0 pauses the
    /// reference (the robot holds its place on the route), 1 runs it as planned. A cell
    /// certificate raises it to its segment's [`Leg::min_rate`] (the least rate it covers);
    /// [`Status::rate`] says what was used. Returns the stored request.
    pub fn set_rate(&mut self, s: f64) -> f64 {
        self.requested = if s.is_nan() { 0.0 } else { s.clamp(0.0, 1.0) };
        self.requested
    }

    /// The requested rate.
    pub fn requested_rate(&self) -> f64 {
        self.requested
    }

    /// Turns the governor on (`Some`) or off. It acts only with a tube certificate.
    pub fn set_governor(&mut self, governor: Option<Governor>) {
        self.governor = governor;
    }

    /// One control step: the command `u` (length `m`) for the measured position `x` (length `d`)
    /// at the current reference time, after which the clock advances by `rate · dt`.
    #[inline]
    pub fn step(&mut self, dt: f64, x: &[f64], u: &mut [f64]) -> Result<Status, StepError> {
        if !(dt.is_finite() && dt >= 0.0) {
            return Err(StepError::BadStep);
        }
        if u.len() != self.bundle.inputs() {
            return Err(StepError::Dimension {
                expected: self.bundle.inputs(),
                got: u.len(),
            });
        }
        let status = self.measure(x)?;
        self.command(x, u);
        self.advance(dt);
        Ok(status)
    }

    /// [`Tracker::step`] for a differential-drive robot steered through its look-ahead point at
    /// `lookahead` (m) ahead of the axle: `pose = (x, y, θ)` of the axle centre, and the command is
    /// `(v, ω) = M(θ) u` for `u` of its look-ahead point (method §6, unsaturated).
    pub fn step_unicycle(
        &mut self,
        dt: f64,
        pose: &[f64],
        lookahead: f64,
        vw: &mut [f64; 2],
    ) -> Result<Status, StepError> {
        let b = self.bundle;
        if b.dim() != 2 || !b.dynamics().is_single_integrator() {
            return Err(StepError::NotUnicycle);
        }
        if !(lookahead.is_finite() && lookahead > 0.0) {
            return Err(StepError::NotUnicycle);
        }
        check_state(pose, 3)?;
        let q = look_ahead(pose, lookahead);
        let mut u = std::mem::take(&mut self.u);
        let status = self.step(dt, &q, &mut u);
        if status.is_ok() {
            *vw = wheel_command(pose[2], [u[0], u[1]], lookahead);
        }
        self.u = u;
        status
    }

    /// Applies the switching and rest rules to the measured `x`, then evaluates the reference in
    /// use and the rate in effect for it. [`Tracker::step`] is `measure`, [`Tracker::command`] and
    /// [`Tracker::advance`]; a simulator that integrates exactly between events calls them one by
    /// one (and [`Tracker::end_segment`] when its step ends exactly at the segment's end).
    #[inline]
    pub fn measure(&mut self, x: &[f64]) -> Result<Status, StepError> {
        check_state(x, self.bundle.dim())?;
        let switched = self.resolve(x);
        let legs = self.bundle.legs();
        let leg = &legs[self.leg];
        self.evaluate();
        let error = distance(x, &self.p);
        let rho = self.bundle.tube_radius();
        self.rate = match self.mode {
            Mode::Tracking => {
                let governed = match (self.governor, rho) {
                    (Some(g), Some(rho)) => {
                        let settled = self.bundle.disturbance_speed() / leg.gamma();
                        self.requested * g.factor(error, rho, settled)
                    }
                    _ => self.requested,
                };
                governed.max(leg.min_rate())
            }
            Mode::AtRest | Mode::Done => 0.0,
        };
        for v in &mut self.v {
            *v *= self.rate;
        }
        Ok(Status {
            mode: self.mode,
            segment: self.leg,
            tau: self.tau,
            rate: self.rate,
            error,
            clearance: leg.clearance_at(x),
            in_tube: rho.map(|rho| error <= rho * (1.0 + TUBE_REL)),
            switched,
        })
    }

    /// The command for `x` with the reference of the last [`Tracker::measure`], into `u`.
    ///
    /// # Panics
    /// On slices of the wrong length.
    #[inline]
    pub fn command(&self, x: &[f64], u: &mut [f64]) {
        self.bundle.legs()[self.leg]
            .law()
            .command(x, &self.p, &self.v, u);
    }

    /// Advances the clock by `rate · dt`, stopping at the segment's end (the next measurement
    /// decides what follows). A clock within `10⁻¹²` of the segment's duration has reached it:
    /// 400 steps of 0.01 s are 4 s, not 3.9999999999999…
    #[inline]
    pub fn advance(&mut self, dt: f64) {
        if self.mode == Mode::Tracking {
            let duration = self.bundle.legs()[self.leg].duration();
            let tau = self.tau + self.rate * dt;
            self.tau = if tau >= duration * (1.0 - CLOCK_END_REL) {
                duration
            } else {
                tau
            };
        }
    }

    /// Sets the clock to the segment's end: for a simulator whose step was split there.
    pub fn end_segment(&mut self) {
        if self.mode == Mode::Tracking {
            self.tau = self.bundle.legs()[self.leg].duration();
        }
    }

    /// The rate in effect since the last measurement (0 at rest, and before the first one).
    pub fn rate(&self) -> f64 {
        self.rate
    }

    /// Real time until the clock reaches the segment's end at the rate in effect (infinite when
    /// paused or at rest).
    pub fn time_to_segment_end(&self) -> f64 {
        match self.mode {
            Mode::Tracking if self.rate > 0.0 => {
                (self.bundle.legs()[self.leg].duration() - self.tau) / self.rate
            }
            _ => f64::INFINITY,
        }
    }

    /// The reference in use, `(p, s p′, s² p″, …, sⁿ p⁽ⁿ⁾)` at the current τ with the rate in
    /// effect (`(P_{e,n}, 0, …)` at rest): the state of `ẋ_p = A_p x_p` that the reference follows in
    /// real time while the rate holds. `out` has `d (n + 1)` numbers for the active segment.
    pub fn reference_state(&mut self, out: &mut [f64]) {
        let leg = &self.bundle.legs()[self.leg];
        match self.mode {
            Mode::Tracking => leg.reference_into(self.tau, self.rate, out),
            Mode::AtRest | Mode::Done => {
                out.fill(0.0);
                let d = self.bundle.dim();
                for (k, o) in out.iter_mut().take(d).enumerate() {
                    *o = leg.end(k);
                }
            }
        }
    }

    /// The reference position at `tau` on the active segment (clamped to it), into `out`.
    pub fn position_at(&self, tau: f64, out: &mut [f64]) {
        self.bundle.legs()[self.leg].derivative_into(0, tau, 1.0, out);
    }

    /// The tracking error `‖x − p‖` against the reference of the last measurement.
    pub fn error(&self, x: &[f64]) -> f64 {
        distance(x, &self.p)
    }

    /// The switching and rest rules for the measured `x`; whether it switched.
    #[inline]
    fn resolve(&mut self, x: &[f64]) -> bool {
        let legs = self.bundle.legs();
        let at_end = self.mode == Mode::Tracking && self.tau >= legs[self.leg].duration();
        if !(at_end || self.mode == Mode::AtRest) {
            return false;
        }
        let last = self.leg + 1 == legs.len();
        if !last && self.in_next_cell(x) {
            self.leg += 1;
            self.tau = 0.0;
            self.mode = Mode::Tracking;
            return true;
        }
        if at_end {
            self.mode = if last { Mode::Done } else { Mode::AtRest };
        }
        false
    }

    /// `x` is in the next cell shrunk by the clearance (to the switching rule's tolerance).
    fn in_next_cell(&self, x: &[f64]) -> bool {
        self.bundle
            .legs()
            .get(self.leg + 1)
            .is_some_and(|l: &Leg| l.clearance_at(x) >= -self.bundle.switch_tolerance())
    }

    /// `p` and the unscaled `p′` at τ (the rest point and 0 at rest).
    #[inline]
    fn evaluate(&mut self) {
        let leg = &self.bundle.legs()[self.leg];
        match self.mode {
            Mode::Tracking => leg.position_velocity(self.tau, &mut self.p, &mut self.v),
            Mode::AtRest | Mode::Done => {
                for (k, p) in self.p.iter_mut().enumerate() {
                    *p = leg.end(k);
                }
                self.v.fill(0.0);
            }
        }
    }
}

#[inline]
fn check_state(x: &[f64], d: usize) -> Result<(), StepError> {
    if x.len() != d {
        return Err(StepError::Dimension {
            expected: d,
            got: x.len(),
        });
    }
    if x.iter().any(|v| !v.is_finite()) {
        return Err(StepError::NonFinite);
    }
    Ok(())
}

#[inline]
fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// A distance for a message: millimetre precision, or two digits when smaller.
fn metres(v: f64) -> String {
    if v.abs() >= 1e-3 {
        format!("{v:.3}")
    } else {
        format!("{v:.1e}")
    }
}
