//! Linear programs over polytopes, solved by Clarabel: `max cᵀy` subject to `F y ≤ g`.

use nalgebra::{DMatrix, DVector};

use crate::conic::{Affine, ConicProgram, ConicStatus, SolverLimits};

#[derive(Debug, Clone, PartialEq)]
pub enum LpOutcome {
    Optimal { y: DVector<f64>, value: f64 },
    Infeasible,
    Unbounded,
    Failed(String),
}

/// `max cᵀy` over `{y : F y ≤ g}`.
pub fn maximize_linear(f: &DMatrix<f64>, g: &DVector<f64>, c: &DVector<f64>) -> LpOutcome {
    let d = f.ncols();
    let mut p = ConicProgram::default();
    let y0 = p.add_vars(d);
    for k in 0..d {
        p.minimize(y0 + k, -c[k]);
    }
    for i in 0..f.nrows() {
        let mut row = Affine::constant(-g[i]);
        for k in 0..d {
            row.add_term(y0 + k, f[(i, k)]);
        }
        p.nonpositive(row);
    }
    let s = p.solve(SolverLimits::default());
    match s.status {
        ConicStatus::Solved { .. } => {
            let y = DVector::from_column_slice(&s.x[y0..y0 + d]);
            let value = c.dot(&y);
            LpOutcome::Optimal { y, value }
        }
        ConicStatus::Infeasible => LpOutcome::Infeasible,
        ConicStatus::Unbounded => LpOutcome::Unbounded,
        ConicStatus::Failed(why) => LpOutcome::Failed(why),
    }
}
