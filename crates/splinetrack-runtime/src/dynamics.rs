//! The robot's linear dynamics `ẋ = A x + B (u + w)` with position output (method §1).

use nalgebra::{DMatrix, DVector};

/// Invariants: `a` is `d × d`, `b` is `d × m` with rank `d`, `b_pinv = B⁺` (so `B B⁺ = I`).
#[derive(Debug, Clone, PartialEq)]
pub struct Dynamics {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    b_pinv: DMatrix<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct NotFullyActuated {
    pub rank: usize,
    pub dim: usize,
}

impl Dynamics {
    pub fn new(a: DMatrix<f64>, b: DMatrix<f64>) -> Result<Self, NotFullyActuated> {
        let d = b.nrows();
        let svd = b.clone().svd(true, true);
        let smax = svd.singular_values.max();
        let tol = crate::tolerance::ACTUATION_RANK_REL
            * smax.max(f64::MIN_POSITIVE)
            * d.max(b.ncols()) as f64;
        let rank = svd.rank(tol);
        if rank < d || smax == 0.0 {
            return Err(NotFullyActuated { rank, dim: d });
        }
        let b_pinv = svd
            .pseudo_inverse(tol)
            .map_err(|_| NotFullyActuated { rank, dim: d })?;
        Ok(Dynamics { a, b, b_pinv })
    }

    /// `A = 0`, `B = I`.
    pub fn single_integrator(d: usize) -> Self {
        Dynamics {
            a: DMatrix::zeros(d, d),
            b: DMatrix::identity(d, d),
            b_pinv: DMatrix::identity(d, d),
        }
    }

    pub fn dim(&self) -> usize {
        self.a.nrows()
    }

    pub fn inputs(&self) -> usize {
        self.b.ncols()
    }

    pub fn a(&self) -> &DMatrix<f64> {
        &self.a
    }

    pub fn b(&self) -> &DMatrix<f64> {
        &self.b
    }

    pub fn b_pinv(&self) -> &DMatrix<f64> {
        &self.b_pinv
    }

    /// True for `A = 0`, `B = I` (the unicycle's look-ahead point model).
    pub fn is_single_integrator(&self) -> bool {
        // without allocating: a robot's runtime asks this at every step
        self.a.iter().all(|v| *v == 0.0)
            && self.b.is_square()
            && self
                .b
                .iter()
                .enumerate()
                .all(|(k, v)| *v == if k % (self.dim() + 1) == 0 { 1.0 } else { 0.0 })
    }
}

/// `β = w̄ · max_{s ∈ {−1,1}^m} ‖B s‖₂`: exactly the largest `‖B w‖₂` over `‖w‖∞ ≤ w̄` (a convex
/// function is largest at a vertex of the box; `s` and `−s` agree, so `2^{m−1}` vertices).
pub fn disturbance_speed(dynamics: &Dynamics, wbar: f64) -> f64 {
    if wbar == 0.0 {
        return 0.0;
    }
    let b = dynamics.b();
    let m = b.ncols();
    let mut best: f64 = 0.0;
    for signs in 0..(1u64 << m.saturating_sub(1)) {
        let s = DVector::from_fn(m, |j, _| {
            if j + 1 < m && (signs >> j) & 1 == 1 {
                -1.0
            } else {
                1.0
            }
        });
        let norm = (b * s).norm();
        // NaN stays NaN (f64::max would drop it)
        best = if best.is_nan() || norm.is_nan() {
            f64::NAN
        } else {
            best.max(norm)
        };
    }
    wbar * best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rank_deficient_b_is_refused_with_its_rank() {
        // double integrator with position output: position not directly actuated
        let b = DMatrix::from_row_slice(2, 1, &[1.0, 1.0]);
        assert_eq!(
            Dynamics::new(DMatrix::zeros(2, 2), b),
            Err(NotFullyActuated { rank: 1, dim: 2 })
        );
        let b = DMatrix::from_row_slice(2, 3, &[1.0, 0.0, 1.0, 0.0, 2.0, 0.0]);
        let dynm = Dynamics::new(DMatrix::zeros(2, 2), b.clone()).unwrap();
        assert!((&b * dynm.b_pinv() - DMatrix::identity(2, 2)).amax() < 1e-12);
    }
}
