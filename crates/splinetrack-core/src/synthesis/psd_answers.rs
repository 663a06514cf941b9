//! 3-D cells whose rate an input bound or a wall caps: real conic solves with PSD cones (the
//! closed form answers only `γ = k̄`), so Clarabel calls BLAS and LAPACK on every iteration. Their
//! certified rates are pinned to the values the OpenBLAS build gave, to 1e-6, so that the BLAS and
//! LAPACK the default build links (`splinetrack-lapack`) is held to the same answers; and to an
//! independent solve, the same programs with their PSD cones replaced by cutting planes (linear and
//! second-order-cone programs, which Clarabel solves without a BLAS or LAPACK call), to 1e-4.

use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::program::{assemble, HullSystem, Objective};
use super::*;
use crate::conic::{Affine, ConicProgram, ConicStatus, SolverLimits, SolverPath};
use crate::dynamics::Dynamics;
use crate::scenario::{Cell, Certificate, Parameters, Scenario};
use crate::spline::Bezier;
use crate::Limits;

/// `(case, γ)` for every case of [`capped_cases`] that certified with an input bound or a wall
/// binding and `γ < 0.99 k̄`. Obtained from `cargo test -p splinetrack-core --lib psd_answers
/// --features openblas` on the code before `splinetrack-lapack` (commit 9499f3c, OpenBLAS 0.3.21
/// of Debian bookworm, x86-64): the test prints this table when it fails.
const OPENBLAS_RATES: &[(usize, f64)] = &[
    (4, 3.561655764425392),
    (8, 4.115744454367494),
    (9, 2.425678862639158),
    (11, 3.663838811374238),
    (16, 2.6872406784393412),
    (19, 3.2996533349826342),
    (20, 9.263129232611501),
    (25, 2.22267721874534),
    (26, 2.018236424458302),
    (32, 5.100964174864362),
    (37, 2.0283852612538373),
    (40, 3.1661200789833326),
    (41, 2.9469211776779662),
    (44, 0.31285706228284527),
];

/// Case `case` of a fixed stream: a 3-D box cell (half-widths 0.6–3), a cubic reference within it,
/// single-integrator dynamics or a drift, cell or tube certificates, input bounds most of the time
/// and barrier rates low enough for walls to bind.
fn capped_cases() -> Vec<(usize, CellProblem)> {
    let limits = Limits::default();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut out = Vec::new();
    for case in 0..48 {
        let d = 3;
        let certificate = if case % 3 == 2 {
            Certificate::Tube {
                radius: rng.random_range(0.05..0.3),
            }
        } else {
            Certificate::Cell
        };
        let params = Parameters {
            certificate,
            barrier_rate: [20.0, 2.0, 0.5][case % 4 % 3],
            max_input: if case % 3 == 2 {
                Some(rng.random_range(0.5..4.0))
            } else {
                rng.random_bool(0.6).then(|| rng.random_range(1.0..20.0))
            },
            disturbance_bound: if rng.random_bool(0.2) { 0.02 } else { 0.0 },
            ..Parameters::default()
        };
        let dynamics = if rng.random_bool(0.3) {
            let a = DMatrix::from_fn(d, d, |_, _| rng.random_range(-0.5..0.5));
            Dynamics::new(a, DMatrix::identity(d, d)).expect("B = I has full row rank")
        } else {
            Dynamics::single_integrator(d)
        };
        let half: Vec<f64> = (0..d).map(|_| rng.random_range(0.6..3.0)).collect();
        let normals = DMatrix::from_fn(2 * d, d, |i, j| match (i / d, i % d == j) {
            (0, true) => 1.0,
            (1, true) => -1.0,
            _ => 0.0,
        });
        let offsets = DVector::from_fn(2 * d, |i, _| half[i % d]);
        let spread = rng.random_range(0.3..0.95);
        let points = DMatrix::from_fn(d, 4, |i, _| half[i] * spread * rng.random_range(-1.0..1.0));
        let duration = rng.random_range(0.3..6.0);
        let cell =
            Cell::from_halfspaces(normals, offsets, params.clearance, &limits).expect("a box");
        let segment = Bezier::new(points, duration).expect("a segment");
        let Ok(s) = Scenario::new(dynamics, vec![cell], vec![segment], params, &limits) else {
            continue;
        };
        out.push((case, CellProblem::from_scenario(&s, 0)));
    }
    out
}

#[test]
fn capped_3d_rates_are_the_openblas_builds() {
    let settings = SynthesisSettings {
        diagnose: false,
        threads: 1,
        ..SynthesisSettings::default()
    };
    let mut got = Vec::new();
    let (mut inputs, mut walls, mut tubes) = (0, 0, 0);
    for (case, p) in capped_cases() {
        let out = solve_cell(&p, &settings);
        let Some(gamma) = out.gamma else { continue };
        let input = out
            .binding
            .iter()
            .any(|c| matches!(c, Constraint::MaxInput { .. }));
        let wall = out
            .binding
            .iter()
            .any(|c| matches!(c, Constraint::Wall(_) | Constraint::WallAtRest(_)));
        if out.status == CellStatus::Certified
            && gamma < 0.99 * p.params.max_gain
            && (input || wall)
        {
            inputs += usize::from(input);
            walls += usize::from(wall);
            tubes += usize::from(matches!(p.params.certificate, Certificate::Tube { .. }));
            got.push((case, gamma));
        }
    }
    let table: String = got
        .iter()
        .map(|(c, g)| format!("    ({c}, {g:?}),\n"))
        .collect();
    assert!(
        inputs >= 3 && walls >= 2 && tubes >= 1,
        "too few capped cases: {inputs} by inputs, {walls} by walls, {tubes} tubes:\n{table}"
    );
    assert_eq!(
        got.len(),
        OPENBLAS_RATES.len(),
        "the capped cases changed; now:\n{table}"
    );
    for (&(case, gamma), &(want_case, want)) in got.iter().zip(OPENBLAS_RATES) {
        assert_eq!(case, want_case, "the capped cases changed; now:\n{table}");
        assert!(
            (gamma - want).abs() <= 1e-6,
            "case {case}: γ = {gamma}, the OpenBLAS build's {want}; now:\n{table}"
        );
    }
}

/// The largest rate of `p`'s program (the cell's of method §3 unpruned, or the tube's of §7) with
/// its PSD cones — (1) `−sym(G) − γI ⪰ 0`, (2) `[k̄I G; Gᵀ k̄I] ⪰ 0` — replaced by the cutting
/// planes `vᵀ M(x) v ≥ 0` of Kelley's method: the cone's matrix `M` at the answer of the relaxed
/// program is decomposed (nalgebra's `symmetric_eigen`, in the test itself), every eigenvector of a
/// negative eigenvalue becomes a new row, and the program is solved again until no eigenvalue of
/// any cone is below `−1e-8 k̄`. Every program solved has only linear rows and second-order cones,
/// so Clarabel calls neither BLAS nor LAPACK on it: nothing of the linear algebra under test. The
/// relaxation's optimum is an upper bound of the rate that tightens as rows are added. Returns it
/// and the number of programs solved.
fn rate_by_cutting_planes(p: &CellProblem) -> (f64, usize) {
    let k = p.params.max_gain;
    let mut prog = match p.params.certificate {
        Certificate::Cell => assemble(&HullSystem::new(p), Objective::MaxRate, k, false).0,
        Certificate::Tube { .. } => tube::program(p).0,
    };
    let cones = prog.take_psd();
    assert_eq!(cones.len(), 2, "3-D: (1) and (2) are PSD cones");
    // −vᵀ M(x) v ≤ 0, M's entry (i, j), i ≤ j, being entries[j (j + 1) / 2 + i]
    let cut = |prog: &mut ConicProgram, n: usize, entries: &[Affine], v: &[f64]| {
        let mut row = Affine::constant(0.0);
        for j in 0..n {
            for i in 0..=j {
                let w = if i == j {
                    v[i] * v[i]
                } else {
                    2.0 * v[i] * v[j]
                };
                let e = &entries[j * (j + 1) / 2 + i];
                row.constant -= w * e.constant;
                for &(var, c) in &e.terms {
                    row.add_term(var, -w * c);
                }
            }
        }
        prog.nonpositive(row);
    };
    // first rows: v = e_i and (e_i ± e_j)/√2, which bound every diagonal entry and every pair
    // (|G_ij| ≤ k̄ from (2), then γ ≤ −G_ii from (1)), so that the first program is bounded
    for (n, entries) in &cones {
        let n = *n;
        for i in 0..n {
            let mut v = vec![0.0; n];
            v[i] = 1.0;
            cut(&mut prog, n, entries, &v);
            for j in i + 1..n {
                for sign in [1.0, -1.0] {
                    let mut v = vec![0.0; n];
                    v[i] = std::f64::consts::FRAC_1_SQRT_2;
                    v[j] = sign * std::f64::consts::FRAC_1_SQRT_2;
                    cut(&mut prog, n, entries, &v);
                }
            }
        }
    }
    let limits = SolverLimits {
        path: SolverPath::Rebuild,
        ..SolverLimits::default()
    };
    for round in 1..=400 {
        let sol = prog.solve(limits);
        assert_eq!(
            sol.status,
            ConicStatus::Solved { accurate: true },
            "round {round}"
        );
        let mut lowest = f64::INFINITY;
        for (n, entries) in &cones {
            let n = *n;
            let m = DMatrix::from_fn(n, n, |i, j| {
                let (i, j) = (i.min(j), i.max(j));
                entries[j * (j + 1) / 2 + i].eval(&sol.x)
            });
            let eig = m.symmetric_eigen();
            for (c, &lambda) in eig.eigenvalues.iter().enumerate() {
                lowest = lowest.min(lambda);
                if lambda < -1e-8 * k {
                    let v: Vec<f64> = eig.eigenvectors.column(c).iter().copied().collect();
                    cut(&mut prog, n, entries, &v);
                }
            }
        }
        if lowest >= -1e-8 * k {
            return (-prog.objective_value(&sol.x), round);
        }
    }
    panic!("the cutting planes did not converge in 400 programs");
}

#[test]
fn capped_3d_rates_are_those_of_a_solve_without_psd_cones() {
    let cases = capped_cases();
    let (mut rounds, mut worst) = (Vec::new(), 0.0_f64);
    for &(case, want) in OPENBLAS_RATES {
        let Some((_, p)) = cases.iter().find(|(c, _)| *c == case) else {
            panic!("case {case} is no longer generated")
        };
        let (gamma, n) = rate_by_cutting_planes(p);
        rounds.push(n);
        worst = worst.max((gamma - want).abs() / want.max(1.0));
        assert!(
            (gamma - want).abs() <= 1e-4 * want.max(1.0),
            "case {case}: cutting planes γ = {gamma} ({n} programs), the conic solve's {want}"
        );
    }
    eprintln!("cutting planes: programs solved per case {rounds:?}, largest relative difference {worst:.1e}");
}
