//! The differential-drive robot of method §6, steered through its look-ahead point.
//!
//! State: the axle centre `(x, y)` and heading `θ`; `ẋ = v cosθ, ẏ = v sinθ, θ̇ = ω`. The look-ahead
//! point `q = (x + ℓcosθ, y + ℓsinθ)` is the point the cell's controller drives:
//! `[v, ω]ᵀ = [[cosθ, sinθ], [−sinθ/ℓ, cosθ/ℓ]] (u + w)` gives `q̇ = u + w` exactly, so the certificate
//! of the 2-D single integrator holds for `q` as long as `v` and `ω` are not saturated.
//!
//! The real (nonlinear) robot is integrated with classical RK4 on `(x, y, θ)`, with the reference
//! evaluated exactly at every stage time and the held noise constant over the step. The number of
//! substeps is chosen per step so that the heading turns by at most about
//! [`MAX_TURN_PER_SUBSTEP`] rad per substep (`|ω| ≤ ‖u‖/ℓ`) and the closed loop's rate times the
//! substep (`k̄ h`, `‖G‖ ≤ k̄`) stays below [`MAX_LOOP_PER_SUBSTEP`].

use nalgebra::DVector;

use super::linear::{shift_reference, ClosedLoop};

/// Target turn (rad) per RK4 substep; the local error then is about `(ω h)⁵ / 120`.
const MAX_TURN_PER_SUBSTEP: f64 = 0.05;
/// Target `k̄ h` per RK4 substep.
const MAX_LOOP_PER_SUBSTEP: f64 = 0.1;
/// Upper bound on substeps per step (only extreme speeds come near it).
const MAX_SUBSTEPS: usize = 4096;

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
    /// Whether `v` or `ω` saturated at some stage since the flag was last taken.
    saturated: bool,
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
        look_ahead(&self.axle, self.theta, self.lookahead)
    }

    /// Returns and clears the saturation flag.
    pub fn take_saturated(&mut self) -> bool {
        std::mem::take(&mut self.saturated)
    }

    /// Advances by `h` under cell `lp`'s controller; `z = (q, x_p)` is updated (the reference exactly,
    /// only while `tracking`), `w` the held noise.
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
        let speed = self.input(lp, w, [self.axle[0], self.axle[1], self.theta]);
        let turn = h * speed / self.lookahead / MAX_TURN_PER_SUBSTEP;
        let stiffness = h * self.loop_rate / MAX_LOOP_PER_SUBSTEP;
        let substeps = (turn.max(stiffness).ceil() as usize).clamp(1, MAX_SUBSTEPS);
        let hs = h / substeps as f64;
        for _ in 0..substeps {
            self.rk4(lp, tracking, w, hs);
        }
        let q = self.look_ahead();
        z[0] = q[0];
        z[1] = q[1];
        z.as_mut_slice()[2..].copy_from_slice(&self.xp0);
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
        self.input(lp, w, y);
        let (s, c) = y[2].sin_cos();
        let (ux, uy) = (self.u[0], self.u[1]);
        let v = c * ux + s * uy;
        let omega = (c * uy - s * ux) / self.lookahead;
        let (v, sv) = saturate(v, self.max_speed);
        let (omega, so) = saturate(omega, self.max_turn_rate);
        self.saturated |= sv || so;
        [v * c, v * s, omega]
    }

    /// `u + w` at state `y` with the reference already in `stage`; returns `‖u + w‖`.
    fn input(&mut self, lp: &ClosedLoop, w: Option<&DVector<f64>>, y: [f64; 3]) -> f64 {
        let q = look_ahead(&[y[0], y[1]], y[2], self.lookahead);
        self.stage[0] = q[0];
        self.stage[1] = q[1];
        self.u.gemv(1.0, &lp.k_full, &self.stage, 0.0);
        if let Some(w) = w {
            self.u += w;
        }
        self.u.norm()
    }
}

fn look_ahead(axle: &[f64; 2], theta: f64, l: f64) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    [axle[0] + l * c, axle[1] + l * s]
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
