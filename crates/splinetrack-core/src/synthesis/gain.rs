use nalgebra::{DMatrix, DVector};

use crate::dynamics::Dynamics;

/// The controller `u = K_y x + Σ_q K_q p⁽q⁾(τ)` of method §3 built from the error matrix `G` with the
/// minimum-norm gains `K_y = B⁺(G − A)`, `K_0 = −B⁺G`, `K_1 = B⁺`, `K_q = 0` (q ≥ 2); the closed loop
/// then has `ė = G e + B w`.
#[derive(Debug, Clone, PartialEq)]
pub struct Gain {
    /// `d × d`.
    pub g: DMatrix<f64>,
    /// `m × d`.
    pub k_y: DMatrix<f64>,
    /// `n + 1` matrices `m × d`.
    pub k_p: Vec<DMatrix<f64>>,
}

impl Gain {
    pub fn from_g(g: DMatrix<f64>, dynamics: &Dynamics, degree: usize) -> Gain {
        let bp = dynamics.b_pinv();
        let k_y = bp * (&g - dynamics.a());
        let mut k_p = vec![DMatrix::zeros(dynamics.inputs(), dynamics.dim()); degree + 1];
        k_p[0] = -(bp * &g);
        if degree >= 1 {
            k_p[1] = bp.clone();
        }
        Gain { g, k_y, k_p }
    }

    /// `u` for the state `x` and the stacked reference state `x_p = (p, ṗ, …, p⁽ⁿ⁾)`.
    pub fn input(&self, x: &DVector<f64>, xp: &DVector<f64>) -> DVector<f64> {
        let d = x.len();
        let mut u = &self.k_y * x;
        for (q, k) in self.k_p.iter().enumerate() {
            u += k * xp.rows(q * d, d);
        }
        u
    }
}
