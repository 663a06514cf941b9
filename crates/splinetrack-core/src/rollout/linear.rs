//! One cell's closed loop as a linear system, and its exact zero-order-hold discretization.
//!
//! With the state `z = (x, x_p)` (`x ∈ ℝ^d`, `x_p ∈ ℝ^{d(n+1)}`) and the noise `w ∈ ℝ^m` held over a
//! step, the closed loop of method §3 is
//!
//! ```text
//! ẋ   = (A + B K_y) x + Σ_q B K_q p⁽q⁾ + B w
//! ẋ_p = A_p x_p
//! ẇ   = 0
//! ```
//!
//! so one step of length `h` is `exp(M h)` of the generator `M` of `(z, w)`: its `z` block is `Φ(h)`
//! and its `w` columns are the zero-order-hold input matrix `Γ(h) = ∫₀ʰ e^{M_zz s} ds [B; 0]`. Both
//! modes use the same `Φ`: at rest the reference `(c, 0, …, 0)` is an equilibrium of `A_p`, so the `x`
//! rows of `Φ` step the rest dynamics exactly, and the rest state is simply not propagated (which
//! keeps it bit-for-bit constant).

use nalgebra::{DMatrix, DVector};

use crate::dynamics::Dynamics;
use crate::runtime::{Law, Leg};
use crate::spline::shift_matrix;

/// The closed loop of one cell and its discretization at the rollout's `dt`.
#[derive(Debug, Clone)]
pub(super) struct ClosedLoop {
    /// Position dimension `d`.
    pub d: usize,
    /// The generator `M` of `(x, x_p, w)`, square of size `d(n+2) + m`.
    generator: DMatrix<f64>,
    /// The runtime's law of the cell, `u = K_y x + K_0 p + K_1 v` (`K z` with `K` zero beyond `K_1`).
    pub law: Law,
    /// `[K_y K_0 K_1 0 …]`, `m × d(n+2)`: `u = K z`.
    pub k_full: DMatrix<f64>,
    /// The cell's certified rate γ.
    pub gamma: f64,
    /// `Φ(dt)`, `Γ(dt)`.
    pub full: Discretization,
}

impl ClosedLoop {
    /// The closed loop of a leg of the runtime's bundle: its law `[K_y K_0 K_1]`, zero beyond.
    pub fn new(dynamics: &Dynamics, leg: &Leg, dt: f64) -> ClosedLoop {
        let (d, m) = (dynamics.dim(), dynamics.inputs());
        let n = leg.segment().degree();
        let s = d * (n + 2);
        let mut k_full = DMatrix::zeros(m, s);
        let law = leg.law().matrix();
        let blocks = law.ncols().min(s);
        k_full
            .view_mut((0, 0), (m, blocks))
            .copy_from(&law.view((0, 0), (m, blocks)));
        let b = dynamics.b();
        let mut generator = DMatrix::zeros(s + m, s + m);
        let mut top = b * &k_full;
        let mut feedback = top.view_mut((0, 0), (d, d));
        feedback += dynamics.a();
        generator.view_mut((0, 0), (d, s)).copy_from(&top);
        generator.view_mut((0, s), (d, m)).copy_from(b);
        generator
            .view_mut((d, d), (s - d, s - d))
            .copy_from(&shift_matrix(d, n));
        let full = Discretization::new(&generator, d, s, dt);
        ClosedLoop {
            d,
            generator,
            k_full,
            law: leg.law().clone(),
            gamma: leg.gamma(),
            full,
        }
    }

    /// Length of `z = (x, x_p)`.
    pub fn state_len(&self) -> usize {
        self.k_full.ncols()
    }

    /// The discretization for a step of another length (a step split at a segment's end).
    pub fn partial(&self, h: f64) -> Discretization {
        Discretization::new(&self.generator, self.d, self.state_len(), h)
    }
}

/// `x ← Φ_x z + Γ_x w` for one step length: the `x` rows of the flow (the reference part of `z` is
/// the runtime's, evaluated at the step's end).
#[derive(Debug, Clone)]
pub(super) struct Discretization {
    /// The `x` rows of `Φ`, `d × d(n+2)`.
    phi_x: DMatrix<f64>,
    /// The `x` rows of `Γ`, `d × m` (its reference rows vanish).
    pub gamma_x: DMatrix<f64>,
}

impl Discretization {
    fn new(generator: &DMatrix<f64>, d: usize, s: usize, h: f64) -> Discretization {
        let m = generator.nrows() - s;
        let e = (generator * h).exp();
        Discretization {
            phi_x: e.view((0, 0), (d, s)).into_owned(),
            gamma_x: e.view((0, s), (d, m)).into_owned(),
        }
    }

    /// One exact step of `x` from `z = (x, x_p)` into the first `d` rows of `out`. No allocation.
    pub fn step(&self, z: &DVector<f64>, w: Option<&DVector<f64>>, out: &mut DVector<f64>) {
        let d = self.phi_x.nrows();
        let mut x = out.rows_mut(0, d);
        x.gemv(1.0, &self.phi_x, z, 0.0);
        if let Some(w) = w {
            x.gemv(1.0, &self.gamma_x, w, 1.0);
        }
    }
}

/// The plant alone under a held command, `ẋ = A x + B (u + w)`, stepped exactly:
/// `x(h) = e^{A h} x + ∫₀ʰ e^{A s} ds B (u + w)` (sampled control).
#[derive(Debug, Clone)]
pub(super) struct OpenLoop {
    generator: DMatrix<f64>,
    d: usize,
    /// `e^{A dt}` and its input matrix, for the rollout's `dt`.
    phi: DMatrix<f64>,
    gamma: DMatrix<f64>,
    dt: f64,
}

impl OpenLoop {
    pub fn new(dynamics: &Dynamics, dt: f64) -> OpenLoop {
        let (d, m) = (dynamics.dim(), dynamics.inputs());
        let mut generator = DMatrix::zeros(d + m, d + m);
        generator.view_mut((0, 0), (d, d)).copy_from(dynamics.a());
        generator.view_mut((0, d), (d, m)).copy_from(dynamics.b());
        let (phi, gamma) = Self::discretize(&generator, d, dt);
        OpenLoop {
            generator,
            d,
            phi,
            gamma,
            dt,
        }
    }

    fn discretize(generator: &DMatrix<f64>, d: usize, h: f64) -> (DMatrix<f64>, DMatrix<f64>) {
        let m = generator.nrows() - d;
        let e = (generator * h).exp();
        (
            e.view((0, 0), (d, d)).into_owned(),
            e.view((0, d), (d, m)).into_owned(),
        )
    }

    /// `x` after `h` under the held `u` and noise `w`.
    pub fn step(
        &self,
        x: &DVector<f64>,
        u: &[f64],
        w: Option<&DVector<f64>>,
        h: f64,
    ) -> DVector<f64> {
        let mut input = DVector::from_column_slice(u);
        if let Some(w) = w {
            input += w;
        }
        if (h - self.dt).abs() <= crate::tolerance::EVENT_REL * self.dt {
            &self.phi * x + &self.gamma * input
        } else {
            let (phi, gamma) = Self::discretize(&self.generator, self.d, h);
            phi * x + gamma * input
        }
    }
}

/// `x_p(τ + δ)` from `x_p(τ)` for the reference system `ẋ_p = A_p x_p` in closed form:
/// `p⁽q⁾(τ+δ) = Σ_{j≥q} δ^{j−q}/(j−q)! p⁽ʲ⁾(τ)` (the Taylor series of a polynomial is finite).
/// `src` and `dst` are stacked derivatives of dimension `d`. No allocation.
pub(super) fn shift_reference(src: &[f64], dst: &mut [f64], d: usize, delta: f64) {
    let blocks = src.len() / d;
    for q in 0..blocks {
        for k in 0..d {
            let mut acc = 0.0;
            let mut coef = 1.0;
            for j in q..blocks {
                if j > q {
                    coef *= delta / (j - q) as f64;
                }
                acc += coef * src[j * d + k];
            }
            dst[q * d + k] = acc;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spline::Bezier;

    const CUBIC: &[&[f64]] = &[&[0.5, 0.6], &[1.5, 1.5], &[2.5, 0.5], &[3.5, 1.4]];

    fn leg(g: DMatrix<f64>, points: &[&[f64]]) -> Leg {
        crate::testing::leg(g, points, 1.0)
    }

    fn cubic() -> Bezier {
        Bezier::new(
            DMatrix::from_column_slice(2, 4, &[0.5, 0.6, 1.5, 1.5, 2.5, 0.5, 3.5, 1.4]),
            4.0,
        )
        .unwrap()
    }

    /// `(p, s p′, s² p″, s³ p‴)` at τ: the reference in use at rate `s`.
    fn scaled(b: &Bezier, tau: f64, s: f64) -> DVector<f64> {
        let mut x = b.reference_state(tau);
        for q in 0..4 {
            for k in 0..2 {
                x[2 * q + k] *= s.powi(q as i32);
            }
        }
        x
    }

    /// The error obeys `e(h) = exp(G h) e(0)` with the reference at any constant clock rate `s`:
    /// the reference in use `(p, s p′, …)` follows the same `ẋ_p = A_p x_p` in real time, so one
    /// generator steps every rate exactly.
    #[test]
    fn one_step_is_the_exact_flow_at_every_clock_rate() {
        let g = DMatrix::from_row_slice(2, 2, &[-1.5, 0.4, -0.4, -2.0]);
        let lp = ClosedLoop::new(&Dynamics::single_integrator(2), &leg(g.clone(), CUBIC), 0.1);
        let b = cubic();
        for s in [1.0, 0.37, 0.0] {
            let mut z = DVector::zeros(lp.state_len());
            z.rows_mut(2, 8).copy_from(&scaled(&b, 1.0, s));
            let e0 = DVector::from_vec(vec![0.3, -0.2]);
            z.rows_mut(0, 2).copy_from(&(b.eval(1.0) + &e0));
            let mut out = DVector::zeros(z.len());
            lp.full.step(&z, None, &mut out);
            let e1 = out.rows(0, 2) - b.eval(1.0 + 0.1 * s);
            assert!((e1 - (&g * 0.1).exp() * &e0).norm() < 1e-13, "rate {s}");
        }
    }

    /// Held noise enters as `∫₀ʰ e^{G s} ds B w`.
    #[test]
    fn held_noise_is_integrated_exactly() {
        let g = DMatrix::from_row_slice(2, 2, &[-2.0, 0.0, 0.0, -3.0]);
        let lp = ClosedLoop::new(&Dynamics::single_integrator(2), &leg(g, CUBIC), 0.5);
        let expect = |a: f64| (1.0 - (-a * 0.5f64).exp()) / a;
        assert!((lp.full.gamma_x[(0, 0)] - expect(2.0)).abs() < 1e-14);
        assert!((lp.full.gamma_x[(1, 1)] - expect(3.0)).abs() < 1e-14);
        assert!(lp.full.gamma_x[(0, 1)].abs() < 1e-15);
    }

    /// At rest, `(c, 0, …)`, the state contracts toward the rest point.
    #[test]
    fn at_rest_the_state_contracts_to_the_rest_point() {
        let g = DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, 0.0, -1.0]);
        let lp = ClosedLoop::new(&Dynamics::single_integrator(2), &leg(g, CUBIC), 0.2);
        let c = DVector::from_vec(vec![3.5, 1.4]);
        let mut z = DVector::zeros(lp.state_len());
        z.rows_mut(2, 8)
            .copy_from(&crate::spline::rest_state(&c, 3));
        let mut out = z.clone();
        lp.full.step(&z, None, &mut out);
        let e = out.rows(0, 2) - &c;
        assert!((e.norm() - (-0.2f64).exp() * c.norm()).abs() < 1e-13);
    }

    #[test]
    fn shifted_reference_matches_evaluation() {
        let b = cubic();
        let src = b.reference_state(0.7);
        let mut dst = vec![0.0; src.len()];
        shift_reference(src.as_slice(), &mut dst, 2, 1.9);
        let expect = b.reference_state(2.6);
        for (a, e) in dst.iter().zip(expect.iter()) {
            assert!((a - e).abs() < 1e-12, "{a} vs {e}");
        }
    }
}
