//! The differential-drive robot of method §6 and §7 ("Unicycle limits"), steered through its
//! look-ahead point.
//!
//! State: the axle centre `(x, y)` and heading `θ`; `(ẋ, ẏ) = v_s (cosθ, sinθ) + w`, `θ̇ = ω_s`. The
//! look-ahead point `q = (x + ℓcosθ, y + ℓsinθ)` is the point the cell's controller drives:
//! `(v_s, ω_s) = sat(M(θ) u)` with `M(θ) = [[cosθ, sinθ], [−sinθ/ℓ, cosθ/ℓ]]`, so
//! `q̇ = M(θ)⁻¹ sat(M(θ) u) + w`: the disturbance moves the body (and so `q`), the wheels execute the
//! commanded `u` within their limits. While nothing saturates `q̇ = u + w` exactly, so the
//! certificate of the 2-D single integrator holds for `q`. A step counts as saturated when `M(θ) u`
//! strictly exceeds a limit at some stage of it.
//!
//! The real (nonlinear) robot is integrated with classical RK4 on `(x, y, θ)`, with the reference
//! evaluated exactly at every stage time and the held noise constant over the step. The number of
//! substeps is chosen per step so that the heading turns by at most about
//! [`MAX_TURN_PER_SUBSTEP`] rad per substep (`|ω| ≤ ‖u‖/ℓ`) and the closed loop's rate times the
//! substep (`k̄ h`, `‖G‖ ≤ k̄`) stays below [`MAX_LOOP_PER_SUBSTEP`].

use nalgebra::DVector;

use super::linear::{shift_reference, ClosedLoop};
use crate::runtime::unicycle::{look_ahead, wheel_command};

/// Target turn (rad) per RK4 substep; the local error then is about `(ω h)⁵ / 120`.
const MAX_TURN_PER_SUBSTEP: f64 = 0.05;
/// Target `k̄ h` per RK4 substep.
const MAX_LOOP_PER_SUBSTEP: f64 = 0.1;
/// Upper bound on substeps per step (only extreme speeds come near it).
const MAX_SUBSTEPS: usize = 4096;

/// The RK4 substeps a unicycle takes per step of `dt` at least, known before it runs: those the
/// closed loop's rate (at most `max_gain`) needs. Its turn rate may ask for more while it runs.
pub fn least_substeps(dt: f64, max_gain: f64) -> u64 {
    ((dt * max_gain / MAX_LOOP_PER_SUBSTEP).ceil()).clamp(1.0, MAX_SUBSTEPS as f64) as u64
}

/// A unicycle and its speed limits.
#[derive(Debug, Clone)]
pub(super) struct Unicycle {
    axle: [f64; 2],
    theta: f64,
    lookahead: f64,
    max_speed: Option<f64>,
    max_turn_rate: Option<f64>,
    /// A bound on the rate of the closed loop (s⁻¹), `max_gain`: with the turn rate `‖u‖/ℓ` it sets
    /// the substep.
    loop_rate: f64,
    /// Whether `M(θ) u` exceeded a limit at some stage since the flag was last taken.
    saturated: bool,
    /// RK4 substeps taken since the count was last taken (the work a cancellation poll measures).
    substeps: u64,
    /// Stage workspace `(q, x_p)`, the reference at the substep's start and end, and `u`.
    stage: DVector<f64>,
    xp0: Vec<f64>,
    xp1: Vec<f64>,
    u: DVector<f64>,
}

impl Unicycle {
    /// A robot whose look-ahead point is `q0` with heading `theta`.
    pub fn new(
        q0: &[f64],
        theta: f64,
        lookahead: f64,
        max_speed: Option<f64>,
        max_turn_rate: Option<f64>,
        loop_rate: f64,
    ) -> Unicycle {
        let (s, c) = theta.sin_cos();
        Unicycle {
            axle: [q0[0] - lookahead * c, q0[1] - lookahead * s],
            theta,
            lookahead,
            max_speed,
            max_turn_rate,
            loop_rate,
            saturated: false,
            substeps: 0,
            stage: DVector::zeros(0),
            xp0: Vec::new(),
            xp1: Vec::new(),
            u: DVector::zeros(2),
        }
    }

    pub fn heading(&self) -> f64 {
        self.theta
    }

    pub fn look_ahead(&self) -> [f64; 2] {
        look_ahead(&[self.axle[0], self.axle[1], self.theta], self.lookahead)
    }

    /// The axle pose `(x, y, θ)`.
    pub fn pose(&self) -> [f64; 3] {
        [self.axle[0], self.axle[1], self.theta]
    }

    /// Moves the body by `by` (a push), heading unchanged.
    pub fn displace(&mut self, by: [f64; 2]) {
        self.axle[0] += by[0];
        self.axle[1] += by[1];
    }

    /// Drives for `h` with the wheel command `(v, ω)` held (sampled control), saturated by the
    /// limits, and the held noise `w` on the body's velocity: the exact arc,
    /// `θ(h) = θ + ω h`, `(x, y)(h) = (x, y) + v h sinc(ω h / 2) (cos, sin)(θ + ω h / 2) + w h`.
    pub fn drive(&mut self, wheels: [f64; 2], w: Option<&DVector<f64>>, h: f64) {
        let (v, sv) = saturate(wheels[0], self.max_speed);
        let (omega, so) = saturate(wheels[1], self.max_turn_rate);
        self.saturated |= sv || so;
        let half = 0.5 * omega * h;
        let sinc = if half.abs() > 1e-4 {
            half.sin() / half
        } else {
            1.0 - half * half / 6.0
        };
        let (s, c) = (self.theta + half).sin_cos();
        let (wx, wy) = match w.map(|w| w.as_slice()) {
            Some(&[wx, wy]) => (wx, wy),
            _ => (0.0, 0.0),
        };
        self.axle[0] += v * h * sinc * c + wx * h;
        self.axle[1] += v * h * sinc * s + wy * h;
        self.theta += omega * h;
        self.substeps += 1;
    }

    /// Returns and clears the saturation flag.
    pub fn take_saturated(&mut self) -> bool {
        std::mem::take(&mut self.saturated)
    }

    /// Advances by `h` under cell `lp`'s controller; `z = (q, x_p)` is updated (the reference exactly,
    /// only while `tracking`), `w` the held noise on the body's velocity.
    pub fn advance(
        &mut self,
        lp: &ClosedLoop,
        z: &mut DVector<f64>,
        tracking: bool,
        w: Option<&DVector<f64>>,
        h: f64,
    ) {
        let s = z.len();
        if self.stage.len() != s {
            self.stage = DVector::zeros(s);
            self.xp0 = vec![0.0; s - 2];
            self.xp1 = vec![0.0; s - 2];
        }
        self.xp0.copy_from_slice(&z.as_slice()[2..]);
        self.stage.copy_from(z);
        let speed = self.input(lp, [self.axle[0], self.axle[1], self.theta]);
        let turn = h * speed / self.lookahead / MAX_TURN_PER_SUBSTEP;
        let stiffness = h * self.loop_rate / MAX_LOOP_PER_SUBSTEP;
        let substeps = (turn.max(stiffness).ceil() as usize).clamp(1, MAX_SUBSTEPS);
        let hs = h / substeps as f64;
        for _ in 0..substeps {
            self.rk4(lp, tracking, w, hs);
        }
        self.substeps += substeps as u64;
        let q = self.look_ahead();
        z[0] = q[0];
        z[1] = q[1];
        z.as_mut_slice()[2..].copy_from_slice(&self.xp0);
    }

    /// RK4 substeps since the last call.
    pub fn take_substeps(&mut self) -> u64 {
        std::mem::take(&mut self.substeps)
    }

    /// One RK4 substep; on return `xp0` holds the reference at the substep's end.
    fn rk4(&mut self, lp: &ClosedLoop, tracking: bool, w: Option<&DVector<f64>>, h: f64) {
        let y0 = [self.axle[0], self.axle[1], self.theta];
        let k1 = self.deriv(lp, tracking, w, y0, 0.0);
        let k2 = self.deriv(lp, tracking, w, axpy(y0, 0.5 * h, k1), 0.5 * h);
        let k3 = self.deriv(lp, tracking, w, axpy(y0, 0.5 * h, k2), 0.5 * h);
        let k4 = self.deriv(lp, tracking, w, axpy(y0, h, k3), h);
        for i in 0..3 {
            let dy = h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            match i {
                2 => self.theta += dy,
                _ => self.axle[i] += dy,
            }
        }
        if tracking {
            shift_reference(&self.xp0, &mut self.xp1, 2, h);
            std::mem::swap(&mut self.xp0, &mut self.xp1);
        }
    }

    /// `(ẋ, ẏ, θ̇)` at state `y` and time `δ` into the substep.
    fn deriv(
        &mut self,
        lp: &ClosedLoop,
        tracking: bool,
        w: Option<&DVector<f64>>,
        y: [f64; 3],
        delta: f64,
    ) -> [f64; 3] {
        if tracking {
            shift_reference(&self.xp0, &mut self.stage.as_mut_slice()[2..], 2, delta);
        }
        self.input(lp, y);
        let (s, c) = y[2].sin_cos();
        let [v, omega] = wheel_command(y[2], [self.u[0], self.u[1]], self.lookahead);
        let (v, sv) = saturate(v, self.max_speed);
        let (omega, so) = saturate(omega, self.max_turn_rate);
        self.saturated |= sv || so;
        match w.map(|w| w.as_slice()) {
            Some(&[wx, wy]) => [v * c + wx, v * s + wy, omega],
            _ => [v * c, v * s, omega],
        }
    }

    /// `u` at state `y` with the reference already in `stage`; returns `‖u‖` (which bounds the
    /// unsaturated turn rate times ℓ).
    fn input(&mut self, lp: &ClosedLoop, y: [f64; 3]) -> f64 {
        let q = look_ahead(&y, self.lookahead);
        self.stage[0] = q[0];
        self.stage[1] = q[1];
        let stage = self.stage.as_slice();
        lp.law.command(
            &stage[..2],
            &stage[2..4],
            &stage[4..6],
            self.u.as_mut_slice(),
        );
        self.u.norm()
    }
}

fn axpy(y: [f64; 3], h: f64, k: [f64; 3]) -> [f64; 3] {
    [y[0] + h * k[0], y[1] + h * k[1], y[2] + h * k[2]]
}

/// Clamps to `[−limit, limit]`, saying whether it had to.
fn saturate(v: f64, limit: Option<f64>) -> (f64, bool) {
    match limit {
        Some(l) if v.abs() > l => (v.clamp(-l, l), true),
        _ => (v, false),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Dynamics;
    use crate::spline::rest_state;
    use crate::testing::leg;
    use nalgebra::DMatrix;

    /// `G = 0` at rest: `u = 0`. A robot heading along x with tiny limits, pushed by
    /// `w = (0.5, 0.5)` for 0.1 s: the body moves by `0.1 w` (sideways too, which its wheels could
    /// not do), the heading stays, and nothing saturates, because the limits bound `M(θ) u`, not
    /// the disturbance.
    #[test]
    fn noise_moves_the_body_and_is_neither_clipped_nor_counted_as_saturation() {
        let dynamics = Dynamics::single_integrator(2);
        let still = leg(DMatrix::zeros(2, 2), &[&[0.5, 1.0], &[3.5, 1.0]], 0.0);
        let lp = ClosedLoop::new(&dynamics, &still, 0.1);
        let rest = rest_state(&DVector::from_vec(vec![1.0, 1.0]), 1);
        let mut z = DVector::zeros(6);
        z.rows_mut(2, 4).copy_from(&rest);
        z[0] = 1.0;
        z[1] = 1.0;
        let mut robot = Unicycle::new(&[1.0, 1.0], 0.0, 0.2, Some(0.01), Some(0.01), 10.0);
        let w = DVector::from_vec(vec![0.5, 0.5]);
        robot.advance(&lp, &mut z, false, Some(&w), 0.1);
        assert!(
            (z[0] - 1.05).abs() < 1e-12 && (z[1] - 1.05).abs() < 1e-12,
            "{z}"
        );
        assert_eq!(robot.heading(), 0.0);
        assert!(!robot.take_saturated());
        // the command itself does saturate: a reference 1 m ahead at rest asks for u = −G·e
        let pull = leg(-DMatrix::identity(2, 2), &[&[0.5, 1.0], &[3.5, 1.0]], 1.0);
        let lp = ClosedLoop::new(&dynamics, &pull, 0.1);
        z.rows_mut(2, 4)
            .copy_from(&rest_state(&DVector::from_vec(vec![2.05, 1.05]), 1));
        robot.advance(&lp, &mut z, false, None, 0.1);
        assert!(robot.take_saturated());
        assert!(
            (z[0] - 1.05 - 0.001).abs() < 1e-9,
            "v clipped to 0.01 m/s: {z}"
        );
    }
}
