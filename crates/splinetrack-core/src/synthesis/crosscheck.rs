//! The unreduced problem of method §4, for cross-checks in tests and benchmarks only: the LMI
//! `S ⪯ −2γM` in `z = (x, x_p)` with the full gain `K = [K_y K_0 … K_n]` as variables. The service
//! never solves it; method §3's theorem reduces it to the problem in `program`.

use nalgebra::{DMatrix, DVector};

use super::CellProblem;
use crate::conic::{Affine, ConicProgram, ConicStatus, SolverLimits};

/// The unreduced problem for a 2-D single integrator (None for other dynamics): variables `K_y, K_0 … K_n` and γ, with
/// `MÂ + ÂᵀM + 2γM ⪯ 0` (`V̇ ≤ −2γV` for every z), `‖K_y‖ ≤ k̄`, and the barrier conditions written
/// with the full gain (every derivative's hull). Returns the best γ and the largest eigenvalue of
/// `MÂ + ÂᵀM + 2γM` at the solver's answer (≤ 0 when the answer is honest), or None if infeasible.
///
/// That LMI has no strictly feasible point (method §4), so an interior-point answer may violate it a
/// little and, through the barrier rows, buy a rate the exact problem does not have.
pub fn unreduced_rate(problem: &CellProblem) -> Option<(f64, f64)> {
    let (cell, seg, par) = (&problem.cell, &problem.segment, &problem.params);
    if !problem.dynamics.is_single_integrator() || problem.dynamics.dim() != 2 {
        return None;
    }
    let (d, n) = (2usize, seg.degree());
    let big_n = d * (n + 2);
    let mut p = ConicProgram::default();
    // K = [K_y K_0 … K_n], d × big_n, column-major
    let k0 = p.add_vars(d * big_n);
    let kv = |r: usize, c: usize| k0 + c * d + r;
    let gamma = p.add_vars(1);
    p.minimize(gamma, -1.0);
    // R = [K_y, K_0, K_1 − I, K_2, …]; S = E R + Rᵀ Eᵀ with E = [I; −I; 0 …]; need −S − 2γM ⪰ 0
    let r_entry = |row: usize, col: usize| -> Affine {
        let mut a = Affine::var(kv(row, col), 1.0);
        if col >= 2 * d && col < 3 * d && col - 2 * d == row {
            a.constant = -1.0;
        }
        a
    };
    let e = |a: usize, k: usize| -> f64 {
        if a < d && a == k {
            1.0
        } else if a >= d && a < 2 * d && a - d == k {
            -1.0
        } else {
            0.0
        }
    };
    let m = |a: usize, b: usize| -> f64 { (0..d).map(|k| e(a, k) * e(b, k)).sum() };
    p.psd(big_n, |i, j| {
        let mut out = Affine::constant(0.0);
        for k in 0..d {
            for (ea, col) in [(e(i, k), j), (e(j, k), i)] {
                if ea != 0.0 {
                    let r = r_entry(k, col);
                    out.constant -= ea * r.constant;
                    for (v, c) in r.terms {
                        out.add_term(v, -ea * c);
                    }
                }
            }
        }
        out.add_term(gamma, -2.0 * m(i, j));
        out
    });
    p.psd(2 * d, |i, j| {
        if i == j {
            Affine::constant(par.max_gain)
        } else if i < d && j >= d {
            Affine::var(kv(i, j - d), 1.0)
        } else {
            Affine::constant(0.0)
        }
    });
    let hulls: Vec<DMatrix<f64>> = (0..=n).map(|q| seg.derivative_points(q)).collect();
    let f = cell.shrunk().normals();
    let g = cell.shrunk().offsets();
    for i in 0..f.nrows() {
        let fi: DVector<f64> = f.row(i).transpose();
        // one epigraph variable per independent maximum: x over vertices, then each derivative hull
        let tx = p.add_vars(1);
        for v in cell.shrunk_vertices() {
            let mut a = Affine::constant(par.barrier_rate * fi.dot(v));
            for r in 0..d {
                for c in 0..d {
                    a.add_term(kv(r, c), fi[r] * v[c]);
                }
            }
            a.add_term(tx, -1.0);
            p.nonpositive(a);
        }
        let mut sum = Affine::constant(-par.barrier_rate * g[i]);
        sum.add_term(tx, 1.0);
        for (q, hull) in hulls.iter().enumerate() {
            let t = p.add_vars(1);
            for w in hull.column_iter() {
                let mut a = Affine::constant(0.0);
                for r in 0..d {
                    for c in 0..d {
                        a.add_term(kv(r, (q + 1) * d + c), fi[r] * w[c]);
                    }
                }
                a.add_term(t, -1.0);
                p.nonpositive(a);
            }
            sum.add_term(t, 1.0);
        }
        p.nonpositive(sum);
        // at rest at the switching point: x_p = (P_n, 0, …)
        let last = seg.last();
        let mut rest = Affine::constant(-par.barrier_rate * g[i]);
        rest.add_term(tx, 1.0);
        for r in 0..d {
            for c in 0..d {
                rest.add_term(kv(r, d + c), fi[r] * last[c]);
            }
        }
        p.nonpositive(rest);
    }
    let sol = p.solve(SolverLimits {
        max_iter: 500,
        time_limit_s: 30.0,
        // a cross-check of the method, not the service's path: a solver of its own each time
        path: crate::conic::SolverPath::Rebuild,
    });
    match sol.status {
        ConicStatus::Solved { .. } => {
            let k = DMatrix::from_column_slice(d, big_n, &sol.x[k0..k0 + d * big_n]);
            let mut r = k.clone();
            for c in 0..d {
                r[(c, 2 * d + c)] -= 1.0;
            }
            let e = DMatrix::from_fn(big_n, d, e);
            let lmi = &e * &r
                + r.transpose() * e.transpose()
                + DMatrix::from_fn(big_n, big_n, m) * (2.0 * sol.x[gamma]);
            Some((sol.x[gamma], lmi.symmetric_eigenvalues().max()))
        }
        _ => None,
    }
}
