//! One cell from problem to certified (or diagnosed) controller; a whole scenario in parallel.

use std::time::Instant;

use nalgebra::{DMatrix, DVector};

use super::check::check_gain;
use super::constraints::Constraint;
use super::diagnosis::{diagnose, Diagnosis};
use super::gain::Gain;
use super::program::{run, CellProblem, HullSystem, Objective};
use super::tube;
use crate::conic::{ConicStatus, SolverLimits, SolverPath};
use crate::scenario::{Certificate, Scenario};

/// Constraints with at most this relative slack are reported as binding.
const BINDING_TOLERANCE: f64 = crate::tolerance::BINDING;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SynthesisSettings {
    pub solver: SolverLimits,
    /// Diagnose infeasible cells (extra solves: the gain needed and a duration bisection).
    pub diagnose: bool,
    /// Threads for `solve_scenario`.
    pub threads: usize,
}

impl Default for SynthesisSettings {
    fn default() -> Self {
        SynthesisSettings {
            solver: SolverLimits::default(),
            diagnose: true,
            threads: crate::parallel::default_threads(),
        }
    }
}

/// What synthesis concluded for one cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CellStatus {
    /// Solved with γ > 0 and the independent check passed.
    Certified,
    /// The solver proved infeasibility, or the best rate is γ ≤ 0.
    Infeasible,
    /// The solver stopped without a usable answer, or its answer failed the check.
    NumericalFailure,
}

/// What synthesis concluded for a whole scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ScenarioStatus {
    /// Every cell certified.
    Certified,
    /// Some cells certified, some not.
    Partial,
    /// No cell certified.
    Infeasible,
}

/// The outcome for one cell. `gain` is present only when `status` is certified.
#[derive(Debug, Clone, PartialEq)]
pub struct CellSolution {
    pub status: CellStatus,
    pub gamma: Option<f64>,
    pub gain: Option<Gain>,
    pub binding: Vec<Constraint>,
    pub max_violation: Option<f64>,
    pub diagnosis: Option<Diagnosis>,
    pub solve_time_ms: f64,
}

/// A certified cell's controller and rate, as rollouts use it.
#[derive(Debug, Clone, PartialEq)]
pub struct Controller {
    pub gain: Gain,
    pub gamma: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioSolution {
    pub id: String,
    pub cells: Vec<CellSolution>,
}

impl CellProblem {
    /// Cell `e` of `s`, in a frame centred on the cell when the dynamics have no drift (`A = 0`).
    ///
    /// The certificate's conditions compare the gain applied to vertices of the cell with the
    /// gain applied to control points; in world coordinates far from the origin, both are large
    /// and their difference loses digits, so that the same cell could certify at one place and
    /// fail the check at another. With `A = 0` every condition depends only on differences of
    /// positions (and on velocities), so the cell is solved, and checked, with its vertex centroid
    /// as the origin: the same problem, exactly. A drift `A x` depends on where the cell lies
    /// (the feed-forward input `B⁺(ṗ − A p)` does), and such cells keep the world frame.
    pub fn from_scenario(s: &Scenario, e: usize) -> CellProblem {
        let (cell, segment) = (&s.cells()[e], &s.segments()[e]);
        let drift_free = s.dynamics().a().iter().all(|&v| v == 0.0);
        let vertices = cell.shrunk_vertices();
        if !drift_free || vertices.is_empty() {
            return CellProblem {
                cell: cell.clone(),
                segment: segment.clone(),
                dynamics: s.dynamics().clone(),
                params: *s.params(),
            };
        }
        let centre = vertices.iter().sum::<DVector<f64>>() / vertices.len() as f64;
        CellProblem {
            cell: cell.translated(&centre),
            segment: segment.translated(&centre),
            dynamics: s.dynamics().clone(),
            params: *s.params(),
        }
    }
}

/// What one maximize-γ solve concluded.
pub(super) enum Attempt {
    Certified {
        gain: Gain,
        gamma: f64,
        check: super::CheckOutcome,
    },
    /// Proven infeasible, or the best rate is not positive.
    Infeasible,
    /// No usable answer; `max_violation` when a gain came back but failed the check.
    Failed {
        why: String,
        max_violation: Option<f64>,
    },
}

pub(super) fn attempt(p: &CellProblem, limits: SolverLimits) -> Attempt {
    if limits.path == SolverPath::Reuse {
        if let Some(optimum) = gain_bound_optimum(p) {
            return optimum;
        }
    }
    match attempt_on(p, limits) {
        // the kept solvers' settings (no equilibration, no iterative refinement) are for the
        // common case; an answer they could not make pass the check gets today's full solve
        Attempt::Failed { .. } if limits.path == SolverPath::Reuse => attempt_on(
            p,
            SolverLimits {
                path: SolverPath::Rebuild,
                ..limits
            },
        ),
        other => other,
    }
}

/// The optimum without a solver when the gain bound is all that caps the rate.
///
/// Every feasible `G` has `γ ≤ −λ_max(sym G) ≤ ‖G‖₂ ≤ k̄` by (1) and (2), and `G = −k̄ I` reaches
/// `γ = k̄`. So when `−k̄ I` satisfies every other condition of the program, it is an optimum of
/// the program (for both certificates: the tube's (T1)–(T3) are its other conditions), and
/// no solve can find a larger rate. The independent check decides that: it evaluates every
/// condition at `−k̄ I`, and the shortcut is taken only when each of them holds outright (a slack of
/// at least zero, not just within the check's tolerance), so that the answer is the program's
/// optimum exactly and not an approximation of it. It is then certified as any solver's answer
/// is, by the same check. Otherwise (a wall, an input or a speed bound binds, or the tube's (T1)
/// fails) the program is solved.
fn gain_bound_optimum(p: &CellProblem) -> Option<Attempt> {
    let k = p.params.max_gain;
    let g = DMatrix::from_diagonal_element(p.dynamics.dim(), p.dynamics.dim(), -k);
    let gain = Gain::from_g(g, &p.dynamics, p.segment.degree());
    let check = check_gain(p, &gain);
    // (2) holds exactly at −k̄ I (its check compares a computed singular value with k̄)
    let holds = check
        .slacks
        .iter()
        .all(|(c, s)| *c == Constraint::MaxGain || *s >= 0.0);
    (holds && check.passed).then_some(Attempt::Certified {
        gamma: check.gamma,
        gain,
        check,
    })
}

fn attempt_on(p: &CellProblem, limits: SolverLimits) -> Attempt {
    let (sol, g) = match p.params.certificate {
        Certificate::Cell => {
            let sys = HullSystem::new(p);
            let (sol, g, _) = run(&sys, Objective::MaxRate, p.params.max_gain, limits);
            (sol, g)
        }
        Certificate::Tube { .. } => tube::run(p, limits),
    };
    match sol.status {
        ConicStatus::Solved { .. } => {
            let gain = Gain::from_g(g, &p.dynamics, p.segment.degree());
            let check = check_gain(p, &gain);
            let no_rate = check.gamma <= crate::tolerance::ZERO_RATE_REL * p.params.max_gain
                && check.max_violation <= super::CHECK_TOLERANCE;
            if no_rate || tube::only_disturbance_fails(&check) {
                Attempt::Infeasible
            } else if check.passed {
                Attempt::Certified {
                    gamma: check.gamma,
                    gain,
                    check,
                }
            } else if check.max_violation.is_finite() && check.gamma.is_finite() {
                Attempt::Failed {
                    why: format!(
                        "the solver's answer failed the independent check (violation {:.2e})",
                        check.max_violation
                    ),
                    max_violation: Some(check.max_violation),
                }
            } else {
                // (no violation to report: a document's number is finite)
                Attempt::Failed {
                    why: "the solver's answer failed the independent check: its gain, a slack or \
                          its rate is not finite (NaN or infinite)"
                        .into(),
                    max_violation: None,
                }
            }
        }
        ConicStatus::Infeasible => Attempt::Infeasible,
        ConicStatus::Unbounded => Attempt::Failed {
            why: "the solver reported an unbounded problem".into(),
            max_violation: None,
        },
        ConicStatus::Failed(why) => Attempt::Failed {
            why: format!("the solver stopped: {why}"),
            max_violation: None,
        },
    }
}

pub fn solve_cell(p: &CellProblem, settings: &SynthesisSettings) -> CellSolution {
    let started = Instant::now();
    let mut out = CellSolution::failed(None);
    match attempt(p, settings.solver) {
        Attempt::Certified { gain, gamma, check } => {
            out.status = CellStatus::Certified;
            out.gamma = Some(gamma);
            out.binding = check.binding(BINDING_TOLERANCE);
            out.max_violation = Some(check.max_violation);
            out.gain = Some(gain);
        }
        Attempt::Infeasible => {
            out.status = CellStatus::Infeasible;
            if settings.diagnose {
                out.diagnosis = Some(diagnose(p, settings.solver));
            }
        }
        Attempt::Failed { why, max_violation } => {
            out.max_violation = max_violation;
            out.diagnosis = Some(Diagnosis::numerical(why));
        }
    }
    out.solve_time_ms = started.elapsed().as_secs_f64() * 1e3;
    out
}

/// The solution of cell `p` for an error matrix `G` found elsewhere (another process's solve, read
/// back from a store that other processes write): certified only when the independent check passes
/// on this cell's own problem, with the rate, binding constraints and violation that the check
/// computes, exactly as [`solve_cell`] reports a gain it found. `None` when `G` is not `d × d`, or
/// does not pass, or certifies no rate. Its `solve_time_ms` is 0 (set it to what the solve took).
pub fn certify_gain(p: &CellProblem, g: DMatrix<f64>) -> Option<CellSolution> {
    let d = p.dynamics.dim();
    if g.nrows() != d || g.ncols() != d {
        return None;
    }
    let gain = Gain::from_g(g, &p.dynamics, p.segment.degree());
    let check = check_gain(p, &gain);
    let no_rate = check.gamma <= crate::tolerance::ZERO_RATE_REL * p.params.max_gain;
    if !check.passed || no_rate {
        return None;
    }
    let mut out = CellSolution::failed(None);
    out.status = CellStatus::Certified;
    out.gamma = Some(check.gamma);
    out.binding = check.binding(BINDING_TOLERANCE);
    out.max_violation = Some(check.max_violation);
    out.gain = Some(gain);
    out.diagnosis = None;
    Some(out)
}

/// Where cell solutions come from for work that synthesizes many scenarios (planning):
/// [`SolveEach`] solves every cell it is asked for; a service puts its cell cache and its solve
/// metrics here instead.
pub trait CellSource: Sync {
    /// The solution of cell `e` of `scenario` under `settings` (one thread).
    fn cell(&self, scenario: &Scenario, e: usize, settings: &SynthesisSettings) -> CellSolution;
}

/// Solves every cell it is asked for ([`solve_cell`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct SolveEach;

impl CellSource for SolveEach {
    fn cell(&self, scenario: &Scenario, e: usize, settings: &SynthesisSettings) -> CellSolution {
        solve_cell(&CellProblem::from_scenario(scenario, e), settings)
    }
}

/// Every cell of a scenario, on `settings.threads` threads.
pub fn solve_scenario(s: &Scenario, settings: &SynthesisSettings) -> ScenarioSolution {
    let n = s.cells().len();
    let cells = crate::parallel::map_indexed(n, settings.threads, |e| {
        solve_cell(&CellProblem::from_scenario(s, e), settings)
    });
    let cells = cells
        .into_iter()
        .map(|c| {
            c.unwrap_or_else(|| {
                CellSolution::failed(Some(Diagnosis::numerical(
                    "the solve of this cell panicked".into(),
                )))
            })
        })
        .collect();
    ScenarioSolution {
        id: s.id().to_string(),
        cells,
    }
}

impl ScenarioSolution {
    pub fn status(&self) -> ScenarioStatus {
        let certified = self
            .cells
            .iter()
            .filter(|c| c.status == CellStatus::Certified)
            .count();
        if certified == self.cells.len() {
            ScenarioStatus::Certified
        } else if certified == 0 {
            ScenarioStatus::Infeasible
        } else {
            ScenarioStatus::Partial
        }
    }

    /// Every cell's controller, or the indices of the cells that are not certified.
    pub fn controllers(&self) -> Result<Vec<Controller>, Vec<usize>> {
        let missing: Vec<usize> = (0..self.cells.len())
            .filter(|&e| self.cells[e].gain.is_none())
            .collect();
        if !missing.is_empty() {
            return Err(missing);
        }
        Ok(self
            .cells
            .iter()
            .filter_map(|c| {
                Some(Controller {
                    gain: c.gain.clone()?,
                    gamma: c.gamma?,
                })
            })
            .collect())
    }
}

impl CellSolution {
    /// A numerical failure with nothing to show but, perhaps, why.
    pub fn failed(diagnosis: Option<Diagnosis>) -> CellSolution {
        CellSolution {
            status: CellStatus::NumericalFailure,
            gamma: None,
            gain: None,
            binding: Vec::new(),
            max_violation: None,
            diagnosis,
            solve_time_ms: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::scenario::Parameters;
    use crate::testing::{polygon, scenario};

    fn rebuild() -> SolverLimits {
        SolverLimits {
            path: SolverPath::Rebuild,
            ..SolverLimits::default()
        }
    }

    /// A random convex cell (4 to 8 vertices on an ellipse) and a cubic reference inside it.
    fn random_cell(rng: &mut ChaCha8Rng, params: Parameters) -> CellProblem {
        let n = rng.random_range(4..=8);
        let (rx, ry) = (rng.random_range(1.0..4.0), rng.random_range(1.0..4.0));
        let mut angles: Vec<f64> = (0..n)
            .map(|k| (k as f64 + rng.random_range(0.1..0.9)) * std::f64::consts::TAU / n as f64)
            .collect();
        angles.sort_by(f64::total_cmp);
        let vertices: Vec<[f64; 2]> = angles
            .iter()
            .map(|a| [5.0 + rx * a.cos(), -2.0 + ry * a.sin()])
            .collect();
        // control points well inside: within a fifth of the smaller radius of the centre
        let r = 0.2 * rx.min(ry);
        let points: Vec<Vec<f64>> = (0..4)
            .map(|_| {
                vec![
                    5.0 + rng.random_range(-r..r),
                    -2.0 + rng.random_range(-r..r),
                ]
            })
            .collect();
        let refs: Vec<&[f64]> = points.iter().map(Vec::as_slice).collect();
        let duration = rng.random_range(0.5..6.0);
        let s = scenario(&[polygon(&vertices)], &[(&refs, duration)], params);
        CellProblem::from_scenario(&s, 0)
    }

    /// Whether the closed form answers `p`, after checking it against the solver (the path
    /// before, a new solver): where it answers, with `G = −k̄ I` and `γ = k̄`, certified with the gain
    /// bound binding, and the solver's optimum is `k̄` too (to its tolerance); where it does not,
    /// the solver's rate is not above `k̄`.
    fn agrees_with_the_solver(p: &CellProblem, case: usize) -> bool {
        let (k, d) = (p.params.max_gain, p.dynamics.dim());
        let full = attempt_on(p, rebuild());
        match gain_bound_optimum(p) {
            Some(Attempt::Certified { gamma, gain, check }) => {
                assert_eq!(gamma, k, "case {case}");
                assert_eq!(gain.g, DMatrix::from_diagonal_element(d, d, -k));
                assert!(
                    check.passed
                        && check
                            .binding(BINDING_TOLERANCE)
                            .contains(&Constraint::MaxGain)
                );
                let Attempt::Certified { gamma: solver, .. } = full else {
                    panic!("case {case}: the solver found no optimum where −k̄ I is one");
                };
                assert!(
                    (solver - k).abs() <= 1e-6 * k,
                    "case {case}: solver {solver}"
                );
                true
            }
            Some(_) => panic!("the shortcut answers only with a certificate"),
            None => {
                if let Attempt::Certified { gamma, .. } = full {
                    assert!(gamma <= k * (1.0 + 1e-7), "case {case}: {gamma} above k̄");
                }
                false
            }
        }
    }

    /// A gain read back from elsewhere is certified exactly as the solve that found it reported
    /// it, and only on the cell it was found for: a gain of another shape, one with a NaN, a
    /// scaled one over the gain bound, and a solved cell's gain on a cell where it fails are not.
    #[test]
    fn a_gain_found_elsewhere_is_certified_only_where_the_check_passes() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut compared = 0;
        for _ in 0..30 {
            let params = Parameters {
                max_input: Some(rng.random_range(2.0..10.0)),
                ..Parameters::default()
            };
            let p = random_cell(&mut rng, params);
            let solved = solve_cell(&p, &SynthesisSettings::default());
            let Some(gain) = solved.gain.clone() else {
                continue;
            };
            compared += 1;
            let again = certify_gain(&p, gain.g.clone()).expect("its own gain passes");
            assert_eq!(
                (
                    again.status,
                    again.gamma,
                    &again.binding,
                    again.max_violation
                ),
                (
                    solved.status,
                    solved.gamma,
                    &solved.binding,
                    solved.max_violation
                )
            );
            assert_eq!(again.gain, solved.gain);
            assert!(certify_gain(&p, DMatrix::zeros(3, 3)).is_none());
            let mut nan = gain.g.clone();
            nan[(0, 1)] = f64::NAN;
            assert!(certify_gain(&p, nan).is_none());
            assert!(
                certify_gain(&p, &gain.g * 3.0).is_none(),
                "over the gain bound"
            );
            // a gain with no rate certifies nothing
            assert!(certify_gain(&p, DMatrix::zeros(2, 2)).is_none());
        }
        assert!(compared >= 10, "only {compared} cells certified");
    }

    /// Where `−k̄ I` meets every condition the shortcut answers, and its rate is the solver's
    /// optimum (to the solver's tolerance); where it does not, the program is solved and its rate
    /// is not above k̄. Both happen among the cells drawn (with and without input bounds and
    /// disturbances), so the test would catch a shortcut taken when a bound binds.
    #[test]
    fn the_gain_bound_optimum_is_the_programs_optimum() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (mut taken, mut solved) = (0, 0);
        for case in 0..80 {
            let params = Parameters {
                max_input: rng.random_bool(0.4).then(|| rng.random_range(1.0..30.0)),
                disturbance_bound: if rng.random_bool(0.3) { 0.05 } else { 0.0 },
                ..Parameters::default()
            };
            let p = random_cell(&mut rng, params);
            if agrees_with_the_solver(&p, case) {
                taken += 1;
            } else {
                solved += 1;
            }
        }
        assert!(
            taken >= 10 && solved >= 10,
            "taken {taken}, solved {solved}"
        );
    }

    /// The same agreement for what the first test does not draw: tube certificates, the cell
    /// certificate's speed bound (6), drift and a non-square input matrix, and 3-D boxes.
    #[test]
    fn the_gain_bound_optimum_holds_for_tubes_speed_bounds_drift_and_3d() {
        use crate::dynamics::Dynamics;
        use crate::scenario::{Cell, Certificate, Scenario};
        use crate::spline::Bezier;
        use crate::Limits;
        let limits = Limits::default();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (mut taken, mut solved, mut tubes, mut three_d) = (0, 0, 0, 0);
        for case in 0..120 {
            let d = if case % 4 == 3 { 3 } else { 2 };
            let certificate = if rng.random_bool(0.5) {
                Certificate::Tube {
                    radius: rng.random_range(0.05..0.3),
                }
            } else {
                Certificate::Cell
            };
            let params = Parameters {
                certificate,
                max_speed: rng.random_bool(0.5).then(|| rng.random_range(0.5..20.0)),
                max_input: rng.random_bool(0.3).then(|| rng.random_range(1.0..30.0)),
                disturbance_bound: if rng.random_bool(0.3) { 0.02 } else { 0.0 },
                ..Parameters::default()
            };
            // drift half of the time, and then an input matrix with one input more than d
            let dynamics = if rng.random_bool(0.5) {
                let a = DMatrix::from_fn(d, d, |_, _| rng.random_range(-0.5..0.5));
                let b = DMatrix::from_fn(d, d + 1, |i, j| {
                    if i == j {
                        1.0
                    } else {
                        rng.random_range(-0.3..0.3)
                    }
                });
                Dynamics::new(a, b).expect("full row rank")
            } else {
                Dynamics::single_integrator(d)
            };
            // a box of half-widths 1.5..3 about the origin, the control points within 0.5 of it
            let half: Vec<f64> = (0..d).map(|_| rng.random_range(1.5..3.0)).collect();
            let normals = DMatrix::from_fn(2 * d, d, |i, j| match (i / d, i % d == j) {
                (0, true) => 1.0,
                (1, true) => -1.0,
                _ => 0.0,
            });
            let offsets = DVector::from_fn(2 * d, |i, _| half[i % d]);
            let cell =
                Cell::from_halfspaces(normals, offsets, params.clearance, &limits).expect("a box");
            let points = DMatrix::from_fn(d, 4, |_, _| rng.random_range(-0.5..0.5));
            let segment = Bezier::new(points, rng.random_range(0.5..6.0)).expect("a segment");
            let s = Scenario::new(dynamics, vec![cell], vec![segment], params, &limits)
                .expect("a valid scenario");
            let p = CellProblem::from_scenario(&s, 0);
            if agrees_with_the_solver(&p, case) {
                taken += 1;
                tubes += usize::from(matches!(certificate, Certificate::Tube { .. }));
                three_d += usize::from(d == 3);
            } else {
                solved += 1;
            }
        }
        assert!(
            taken >= 10 && solved >= 10 && tubes >= 3 && three_d >= 3,
            "taken {taken} ({tubes} tubes, {three_d} in 3-D), solved {solved}"
        );
    }

    /// Worked example 1: the input bound binds (γ* = 1.5), so the program is solved, on the path
    /// of kept solvers as on the path before.
    #[test]
    fn a_binding_input_bound_is_solved_not_short_cut() {
        let s = scenario(
            &[polygon(&[[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]])],
            &[(&[&[0.5, 0.6], &[1.5, 1.5], &[2.5, 0.5], &[3.5, 1.4]], 4.0)],
            Parameters {
                max_input: Some(6.0),
                ..Parameters::default()
            },
        );
        let p = CellProblem::from_scenario(&s, 0);
        assert!(gain_bound_optimum(&p).is_none());
        let out = solve_cell(&p, &SynthesisSettings::default());
        assert_eq!(out.status, CellStatus::Certified);
        let gamma = out.gamma.expect("a rate");
        assert!((gamma - 1.5).abs() < 1e-6, "{gamma}");
    }

    /// Cells on the closed form's boundary: the data chosen (dyadic, so that every sum is exact) so
    /// that at `G = −k̄ I` an input or speed bound holds with a slack of exactly zero. The closed
    /// form answers there with `γ = k̄`, the conic solve finds the same rate to 1e-6, and both pass
    /// the check; a bound smaller by a relative 1e-9 makes the closed form decline and the solve
    /// still find `γ` within 1e-6 of `k̄`.
    #[test]
    fn cells_on_the_closed_forms_boundary_agree_with_the_solver() {
        use crate::scenario::Certificate;
        // velocity control points (0.75, 0) three times; in the cell's frame (centroid (2, 1)) the
        // vertices are x = ±2, y = ±1 and the control points x = ±0.5, ±1.5, y = 0
        let points: [&[f64]; 4] = [&[0.5, 1.0], &[1.5, 1.0], &[2.5, 1.0], &[3.5, 1.0]];
        let k = 10.0;
        // cell certificate, (5) for input x, σ = +1: max(−k̄x) + max(k̄ P_x) + max(v_x) = 20 + 15 + 0.75
        let cell = Parameters {
            max_input: Some(35.75),
            ..Parameters::default()
        };
        // tube of ρ = 0.25: (T2) ρk̄ + 0.75 = 3.25, (T3) ρk̄ + ‖(0.75, 0)‖ = 3.25
        let tube = |max_input, max_speed| Parameters {
            max_input,
            max_speed,
            certificate: Certificate::Tube { radius: 0.25 },
            ..Parameters::default()
        };
        let cases = [
            (
                cell,
                Constraint::MaxInput {
                    input: 0,
                    positive: true,
                },
            ),
            (
                tube(Some(3.25), None),
                Constraint::MaxInput {
                    input: 0,
                    positive: true,
                },
            ),
            (tube(None, Some(3.25)), Constraint::MaxSpeed),
        ];
        for (params, binds) in cases {
            for shrink in [0.0, 1e-9] {
                let mut params = params;
                params.max_input = params.max_input.map(|u| u * (1.0 - shrink));
                params.max_speed = params.max_speed.map(|v| v * (1.0 - shrink));
                let s = scenario(
                    &[polygon(&[[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]])],
                    &[(&points, 4.0)],
                    params,
                );
                let p = CellProblem::from_scenario(&s, 0);
                let case = format!(
                    "{:?} bound by {binds:?}, shrunk {shrink}",
                    params.certificate
                );
                let Attempt::Certified {
                    gamma: solved,
                    gain,
                    check,
                } = attempt_on(&p, rebuild())
                else {
                    panic!("{case}: the solver did not certify");
                };
                assert!(check.passed && check_gain(&p, &gain).passed, "{case}");
                assert!((solved - k).abs() <= 1e-6 * k, "{case}: solver {solved}");
                match gain_bound_optimum(&p) {
                    Some(Attempt::Certified { gamma, gain, check }) => {
                        assert_eq!(
                            shrink, 0.0,
                            "{case}: the closed form answered past its boundary"
                        );
                        assert_eq!(gamma, k, "{case}");
                        assert!(
                            (gamma - solved).abs() <= 1e-6,
                            "{case}: {gamma} vs {solved}"
                        );
                        assert!(check.passed && check_gain(&p, &gain).passed, "{case}");
                        // on the boundary: the bound holds with no slack at all
                        let slack = check.slacks.iter().find(|(c, _)| *c == binds).map(|c| c.1);
                        assert_eq!(slack, Some(0.0), "{case}");
                    }
                    Some(_) => panic!("the shortcut answers only with a certificate"),
                    None => assert!(
                        shrink > 0.0,
                        "{case}: the closed form declined on its boundary"
                    ),
                }
            }
        }
    }
}
