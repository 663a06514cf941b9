//! The tube certificate of method §7 for one cell: the program of (1), (2), (T2), (T3) assembled for
//! Clarabel and solved for the largest rate; (T1), which only bounds the rate from below, is
//! decided on the optimum; and the independent check of (1), (2), (T1)–(T3) from `G` alone.
//!
//! With `e = x − p` the input is `u = B⁺((G − A) e − A p + v)`, `v` the reference velocity in use
//! (velocity control points or rest, `V₀ = D⁽¹⁾ ∪ {0}`), and the error obeys `ė = G e + B w`.

use nalgebra::{DMatrix, DVector};

use super::check::{max_or_nan, max_violation, min_or_nan, non_finite_gain, slack, verdict};
use super::constraints::Constraint;
use super::gain::Gain;
use super::program::{rate_and_gain, CellProblem};
use super::CheckOutcome;
use crate::conic::{Affine, ConicProgram, ConicSolution, SolverLimits};
use crate::dynamics::Dynamics;
use crate::tolerance;

// `disturbance_speed` (β) is the runtime's: the tracker's governor needs it too.
pub use crate::dynamics::disturbance_speed;

/// The reference's columns: control points and `V₀` (velocity control points and rest).
struct Reference {
    points: Vec<DVector<f64>>,
    velocities: Vec<DVector<f64>>,
}

impl Reference {
    fn of(p: &CellProblem) -> Reference {
        let points = p
            .segment
            .points()
            .column_iter()
            .map(|c| c.into_owned())
            .collect();
        let mut velocities: Vec<DVector<f64>> = p
            .segment
            .derivative_points(1)
            .column_iter()
            .map(|c| c.into_owned())
            .collect();
        velocities.push(DVector::zeros(p.dynamics.dim()));
        Reference { points, velocities }
    }

    /// `max_i σ b_jᵀ(−A P_i) + max_{v∈V₀} σ b_jᵀ v`: the feed-forward part of `σ u_j`.
    fn input_feedforward(&self, a: &DMatrix<f64>, bj: &DVector<f64>, sigma: f64) -> f64 {
        let drift = self
            .points
            .iter()
            .map(|c| -sigma * bj.dot(&(a * c)))
            .fold(f64::NEG_INFINITY, max_or_nan);
        let velocity = self
            .velocities
            .iter()
            .map(|v| sigma * bj.dot(v))
            .fold(f64::NEG_INFINITY, max_or_nan);
        drift + velocity
    }

    /// `max_{i, v∈V₀} ‖B⁺(v − A P_i)‖₂`: the feed-forward part of `‖u‖₂`.
    fn speed_feedforward(&self, dynamics: &Dynamics) -> f64 {
        let (a, bp) = (dynamics.a(), dynamics.b_pinv());
        let mut best: f64 = 0.0;
        for c in &self.points {
            let drift = a * c;
            for v in &self.velocities {
                best = max_or_nan(best, (bp * (v - &drift)).norm());
            }
        }
        best
    }
}

/// The tube's radius of a tube problem (a cell problem always has one here).
fn radius(p: &CellProblem) -> f64 {
    p.params.certificate.tube_radius().unwrap_or(0.0)
}

/// Maximize γ subject to (1), (2), (T2), (T3). Returns the solution and `G`.
pub(super) fn run(p: &CellProblem, limits: SolverLimits) -> (ConicSolution, DMatrix<f64>) {
    let d = p.dynamics.dim();
    let (prog, g) = program(p);
    let sol = prog.solve(limits);
    let gm = DMatrix::from_column_slice(d, d, &sol.x[g..g + d * d]);
    (sol, gm)
}

/// The program [`run`] solves, and the index of `vec(G)`'s first variable (`γ` follows it).
pub(super) fn program(p: &CellProblem) -> (ConicProgram, usize) {
    let d = p.dynamics.dim();
    let m = p.dynamics.inputs();
    let rho = radius(p);
    let (a, bp) = (p.dynamics.a(), p.dynamics.b_pinv());
    let reference = Reference::of(p);
    let mut prog = ConicProgram::default();
    let g = prog.add_vars(d * d);
    let gamma = prog.add_vars(1);
    prog.minimize(gamma, -1.0);
    rate_and_gain(&mut prog, d, g, gamma, Affine::constant(p.params.max_gain));
    let gi = |r: usize, c: usize| g + c * d + r;
    // entry (j, k) of B⁺(G − A): Σ_r B⁺[j, r] (G[r, k] − A[r, k])
    let feedback = |j: usize, k: usize| {
        let mut e = Affine::constant(-(bp.row(j) * a.column(k))[(0, 0)]);
        for r in 0..d {
            e.add_term(gi(r, k), bp[(j, r)]);
        }
        e
    };
    // (T2) ρ‖(G − A)ᵀ b_j‖₂ + feed-forward ≤ ū, both signs sharing the norm: one cone per input
    if let Some(umax) = p.params.max_input {
        for j in 0..m {
            let bj: DVector<f64> = bp.row(j).transpose();
            let ff = [1.0, -1.0]
                .iter()
                .map(|&s| reference.input_feedforward(a, &bj, s))
                .fold(f64::NEG_INFINITY, f64::max);
            let entries = (0..d).map(|k| feedback(j, k)).collect();
            prog.norm_at_most(Affine::constant((umax - ff) / rho), entries);
        }
    }
    // (T3) ρ σ_max(B⁺(G − A)) + feed-forward ≤ v̄: [sI M; Mᵀ sI] ⪰ 0 with s = (v̄ − ff)/ρ
    if let Some(vmax) = p.params.max_speed {
        let s = (vmax - reference.speed_feedforward(&p.dynamics)) / rho;
        if (m, d) == (2, 2) {
            let entries = [
                [feedback(0, 0), feedback(0, 1)],
                [feedback(1, 0), feedback(1, 1)],
            ];
            prog.spectral_norm_2x2_at_most(entries, Affine::constant(s));
        } else {
            prog.psd(m + d, |i, j| {
                if i == j {
                    Affine::constant(s)
                } else if i < m && j >= m {
                    feedback(i, j - m)
                } else {
                    Affine::constant(0.0)
                }
            });
        }
    }
    (prog, g)
}

fn spectral_norm(m: &DMatrix<f64>) -> f64 {
    m.clone().svd(false, false).singular_values.max()
}

/// The independent check of (1), (2), (T1)–(T3), recomputed from `G` and the problem's data.
pub(super) fn check(p: &CellProblem, gain: &Gain) -> CheckOutcome {
    if let Some(failed) = non_finite_gain(gain) {
        return failed;
    }
    let g = &gain.g;
    let sym = (g + g.transpose()) * 0.5;
    let gamma = -sym.symmetric_eigenvalues().max();
    let rho = radius(p);
    let (a, bp) = (p.dynamics.a(), p.dynamics.b_pinv());
    let reference = Reference::of(p);
    let feedback = bp * (g - a);
    let mut slacks = Vec::new();
    // (2)
    slacks.push((
        Constraint::MaxGain,
        (p.params.max_gain - spectral_norm(g)) / p.params.max_gain.max(1.0),
    ));
    // (T1) β ≤ γ ρ
    let beta = disturbance_speed(&p.dynamics, p.params.disturbance_bound);
    slacks.push((Constraint::TubeDisturbance, slack(&[beta], gamma * rho)));
    // (T2) every input and sign
    if let Some(umax) = p.params.max_input {
        for j in 0..p.dynamics.inputs() {
            let bj: DVector<f64> = bp.row(j).transpose();
            let norm = feedback.row(j).norm();
            for positive in [true, false] {
                let sigma = if positive { 1.0 } else { -1.0 };
                let ff = reference.input_feedforward(a, &bj, sigma);
                slacks.push((
                    Constraint::MaxInput { input: j, positive },
                    slack(&[rho * norm, ff], umax),
                ));
            }
        }
    }
    // (T3)
    if let Some(vmax) = p.params.max_speed {
        let ff = reference.speed_feedforward(&p.dynamics);
        slacks.push((
            Constraint::MaxSpeed,
            slack(&[rho * spectral_norm(&feedback), ff], vmax),
        ));
    }
    let max_violation = max_violation(&slacks);
    // method §7: certified only for γ > 1e-7 relative to the data's scale (the gain bound), and
    // every slack finite (a NaN or infinite one fails)
    let min_rate = tolerance::CHECK * p.params.max_gain.max(1.0);
    CheckOutcome {
        gamma,
        max_violation,
        slacks,
        passed: verdict(gamma, min_rate, max_violation),
    }
}

/// Whether every condition but (T1) holds: then a failure of (T1) at the largest rate means no gain
/// satisfies it (it only bounds the rate from below).
pub(super) fn only_disturbance_fails(check: &CheckOutcome) -> bool {
    check
        .slacks
        .iter()
        .all(|(c, s)| *c == Constraint::TubeDisturbance || -*s <= tolerance::CHECK)
        && check.slacks.iter().all(|(_, s)| s.is_finite())
        && check
            .slacks
            .iter()
            .any(|(c, s)| *c == Constraint::TubeDisturbance && -*s > tolerance::CHECK)
}

/// The largest ρ the containment rule allows for this cell: the smallest distance of a control
/// point to the walls of the cell shrunk by the clearance.
pub(super) fn largest_radius(p: &CellProblem) -> f64 {
    p.segment
        .points()
        .column_iter()
        .map(|c| p.cell.shrunk().min_slack(&c.into_owned()))
        .fold(f64::INFINITY, min_or_nan)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_disturbance_speed_is_the_largest_image_of_the_box() {
        let si = Dynamics::single_integrator(2);
        assert!((disturbance_speed(&si, 0.1) - 0.1 * 2f64.sqrt()).abs() < 1e-15);
        // B = [1 1 0; 0 1 1]: the box's vertices map to at most ‖(2, 2)‖ = 2√2 (s = (1, 1, 1))
        let b = DMatrix::from_row_slice(2, 3, &[1.0, 1.0, 0.0, 0.0, 1.0, 1.0]);
        let dy = Dynamics::new(DMatrix::zeros(2, 2), b).expect("full row rank");
        assert!((disturbance_speed(&dy, 1.0) - 8f64.sqrt()).abs() < 1e-12);
        assert_eq!(disturbance_speed(&dy, 0.0), 0.0);
    }
}
