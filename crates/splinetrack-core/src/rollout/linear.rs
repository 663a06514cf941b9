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
use crate::spline::shift_matrix;
use crate::synthesis::Controller;

/// The closed loop of one cell and its discretization at the rollout's `dt`.
#[derive(Debug, Clone)]
pub(super) struct ClosedLoop {
    /// Position dimension `d`.
    pub d: usize,
    /// The generator `M` of `(x, x_p, w)`, square of size `d(n+2) + m`.
    generator: DMatrix<f64>,
    /// `[K_y K_0 … K_n]`, `m × d(n+2)`: `u = K z`.
    pub k_full: DMatrix<f64>,
    /// The cell's certified rate γ.
    pub gamma: f64,
    /// `Φ(dt)`, `Γ(dt)`.
    pub full: Discretization,
}

impl ClosedLoop {
    pub fn new(dynamics: &Dynamics, controller: &Controller, dt: f64) -> ClosedLoop {
        let (d, m) = (dynamics.dim(), dynamics.inputs());
        let n = controller.gain.k_p.len().saturating_sub(1);
        let s = d * (n + 2);
        let mut k_full = DMatrix::zeros(m, s);
        k_full
            .view_mut((0, 0), (m, d))
            .copy_from(&controller.gain.k_y);
        for (q, k) in controller.gain.k_p.iter().enumerate() {
            k_full.view_mut((0, d * (q + 1)), (m, d)).copy_from(k);
        }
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
            gamma: controller.gamma,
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

/// `z ← Φ z + Γ w` for one step length: only the rows that change are kept.
#[derive(Debug, Clone)]
pub(super) struct Discretization {
    /// The `x` rows of `Φ`, `d × d(n+2)`.
    phi_x: DMatrix<f64>,
    /// `exp(A_p h)`, the reference block of `Φ`.
    phi_p: DMatrix<f64>,
    /// The `x` rows of `Γ`, `d × m` (its reference rows vanish).
    pub gamma_x: DMatrix<f64>,
}

impl Discretization {
    fn new(generator: &DMatrix<f64>, d: usize, s: usize, h: f64) -> Discretization {
        let m = generator.nrows() - s;
        let e = (generator * h).exp();
        Discretization {
            phi_x: e.view((0, 0), (d, s)).into_owned(),
            phi_p: e.view((d, d), (s - d, s - d)).into_owned(),
            gamma_x: e.view((0, s), (d, m)).into_owned(),
        }
    }

    /// One exact step of `z = (x, x_p)` into `out` (same length); the reference is propagated only
    /// while tracking and copied unchanged at rest. No allocation.
    pub fn step(
        &self,
        z: &DVector<f64>,
        w: Option<&DVector<f64>>,
        tracking: bool,
        out: &mut DVector<f64>,
    ) {
        let d = self.phi_x.nrows();
        let r = z.len() - d;
        let mut x = out.rows_mut(0, d);
        x.gemv(1.0, &self.phi_x, z, 0.0);
        if let Some(w) = w {
            x.gemv(1.0, &self.gamma_x, w, 1.0);
        }
        let mut xp = out.rows_mut(d, r);
        if tracking {
            xp.gemv(1.0, &self.phi_p, &z.rows(d, r), 0.0);
        } else {
            xp.copy_from(&z.rows(d, r));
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
    use crate::synthesis::Gain;

    fn controller(g: DMatrix<f64>, n: usize) -> Controller {
        let dynamics = Dynamics::single_integrator(2);
        Controller {
            gain: Gain::from_g(g, &dynamics, n),
            gamma: 1.0,
        }
    }

    fn cubic() -> Bezier {
        Bezier::new(
            DMatrix::from_column_slice(2, 4, &[0.5, 0.6, 1.5, 1.5, 2.5, 0.5, 3.5, 1.4]),
            4.0,
        )
        .unwrap()
    }

    /// The reference block reproduces the curve, and the error obeys `e(h) = exp(G h) e(0)`.
    #[test]
    fn one_step_is_the_exact_flow() {
        let g = DMatrix::from_row_slice(2, 2, &[-1.5, 0.4, -0.4, -2.0]);
        let lp = ClosedLoop::new(
            &Dynamics::single_integrator(2),
            &controller(g.clone(), 3),
            0.1,
        );
        let b = cubic();
        let mut z = DVector::zeros(lp.state_len());
        z.rows_mut(2, 8).copy_from(&b.reference_state(1.0));
        let e0 = DVector::from_vec(vec![0.3, -0.2]);
        z.rows_mut(0, 2).copy_from(&(b.eval(1.0) + &e0));
        let mut out = DVector::zeros(z.len());
        lp.full.step(&z, None, true, &mut out);
        assert!((out.rows(2, 8) - b.reference_state(1.1)).norm() < 1e-13);
        let e1 = out.rows(0, 2) - b.eval(1.1);
        assert!((e1 - (g * 0.1).exp() * e0).norm() < 1e-13);
    }

    /// Held noise enters as `∫₀ʰ e^{G s} ds B w`.
    #[test]
    fn held_noise_is_integrated_exactly() {
        let g = DMatrix::from_row_slice(2, 2, &[-2.0, 0.0, 0.0, -3.0]);
        let lp = ClosedLoop::new(&Dynamics::single_integrator(2), &controller(g, 1), 0.5);
        let expect = |a: f64| (1.0 - (-a * 0.5f64).exp()) / a;
        assert!((lp.full.gamma_x[(0, 0)] - expect(2.0)).abs() < 1e-14);
        assert!((lp.full.gamma_x[(1, 1)] - expect(3.0)).abs() < 1e-14);
        assert!(lp.full.gamma_x[(0, 1)].abs() < 1e-15);
    }

    /// At rest the reference is copied, and the state contracts toward the rest point.
    #[test]
    fn rest_keeps_the_reference_constant() {
        let g = DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, 0.0, -1.0]);
        let lp = ClosedLoop::new(&Dynamics::single_integrator(2), &controller(g, 3), 0.2);
        let c = DVector::from_vec(vec![3.5, 1.4]);
        let mut z = DVector::zeros(lp.state_len());
        z.rows_mut(2, 8)
            .copy_from(&crate::spline::rest_state(&c, 3));
        let mut out = z.clone();
        lp.full.step(&z, None, false, &mut out);
        assert_eq!(out.rows(2, 8), z.rows(2, 8));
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
