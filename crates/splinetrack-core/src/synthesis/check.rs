//! The independent check of method §3: every constraint (1)–(6) recomputed from the returned gain
//! alone, with eigenvalues and each maximum evaluated directly over the vertices of `X_r`, the
//! control points and the derivative control points. It shares no code with the program assembly.

use nalgebra::{DMatrix, DVector};

use super::constraints::Constraint;
use super::gain::Gain;
use super::program::CellProblem;
use crate::scenario::Certificate;

/// Largest violation, relative to the data's scale, that still passes.
pub const CHECK_TOLERANCE: f64 = crate::tolerance::CHECK;

#[derive(Debug, Clone, PartialEq)]
pub struct CheckOutcome {
    /// `−λ_max(sym G)`: the rate the gain certifies in (1).
    pub gamma: f64,
    /// Largest relative violation of (2)–(5) (negative: every constraint has slack; `+∞` when a
    /// slack or the gain is not finite).
    pub max_violation: f64,
    /// Each constraint's relative slack (`(rhs − lhs) / scale`).
    pub slacks: Vec<(Constraint, f64)>,
    /// `γ > 0` and `max_violation ≤ CHECK_TOLERANCE`, every entry of the gain, every slack and `γ`
    /// finite (any NaN or infinity fails the check).
    pub passed: bool,
}

impl CheckOutcome {
    /// The constraints whose relative slack is at most `tol`.
    pub fn binding(&self, tol: f64) -> Vec<Constraint> {
        self.slacks
            .iter()
            .filter(|(_, s)| *s <= tol)
            .map(|(c, _)| *c)
            .collect()
    }
}

/// The larger of `a` and `b`, NaN when either is: unlike `f64::max`, which returns the other
/// operand, so that a maximum the check decides on cannot drop a NaN term.
pub(super) fn max_or_nan(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// The smaller of `a` and `b`, NaN when either is (see [`max_or_nan`]).
pub(super) fn min_or_nan(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.min(b)
    }
}

fn max_over<'a>(points: impl IntoIterator<Item = &'a DVector<f64>>, w: &DVector<f64>) -> f64 {
    points
        .into_iter()
        .map(|p| w.dot(p))
        .fold(f64::NEG_INFINITY, max_or_nan)
}

/// Whether every entry of the gain (`G`, `K_y` and every `K_q`) is finite.
fn finite_gain(gain: &Gain) -> bool {
    gain.g
        .iter()
        .chain(gain.k_y.iter())
        .chain(gain.k_p.iter().flat_map(|k| k.iter()))
        .all(|v| v.is_finite())
}

/// The failed check of a gain with a NaN or infinite entry: decided before any eigenvalue or
/// singular value is computed (their iterations need not end on NaN), with no rate and an
/// infinite violation.
pub(super) fn non_finite_gain(gain: &Gain) -> Option<CheckOutcome> {
    (!finite_gain(gain)).then(|| CheckOutcome {
        gamma: f64::NAN,
        max_violation: f64::INFINITY,
        slacks: Vec::new(),
        passed: false,
    })
}

/// The largest relative violation over `slacks`, failing closed: a NaN or infinite slack counts as
/// an infinite violation (a fold with `f64::max` would drop a NaN and pass). `+ 0.0`: a slack of
/// exactly zero is a violation of 0, not −0.
pub(super) fn max_violation(slacks: &[(Constraint, f64)]) -> f64 {
    slacks
        .iter()
        .map(|(_, s)| if s.is_finite() { -s } else { f64::INFINITY })
        .fold(f64::NEG_INFINITY, f64::max)
        + 0.0
}

/// The verdict of a check: a finite rate above `min_rate` and every slack finite and within
/// [`CHECK_TOLERANCE`] (`max_violation` from [`max_violation`], infinite when a slack is not finite).
pub(super) fn verdict(gamma: f64, min_rate: f64, max_violation: f64) -> bool {
    gamma.is_finite() && gamma > min_rate && max_violation <= CHECK_TOLERANCE
}

/// Relative slack of `Σ terms ≤ rhs` (NaN when a term or `rhs` is).
pub(super) fn slack(terms: &[f64], rhs: f64) -> f64 {
    let lhs: f64 = terms.iter().sum();
    let scale = terms
        .iter()
        .fold(max_or_nan(rhs.abs(), 1.0), |s, t| max_or_nan(s, t.abs()));
    (rhs - lhs) / scale
}

/// The independent check of the cell's certificate: method §3's (1)–(6) for a cell certificate,
/// §7's (1), (2), (T1)–(T3) for a tube.
pub fn check_gain(p: &CellProblem, gain: &Gain) -> CheckOutcome {
    match p.params.certificate {
        Certificate::Cell => check_cell(p, gain),
        Certificate::Tube { .. } => super::tube::check(p, gain),
    }
}

/// The segment's control points `P_i` and velocity control points `D^(1)_i`, as vectors.
fn control_and_velocity_points(p: &CellProblem) -> (Vec<DVector<f64>>, Vec<DVector<f64>>) {
    let columns = |m: &DMatrix<f64>| -> Vec<DVector<f64>> {
        m.column_iter().map(|c| c.into_owned()).collect()
    };
    (
        columns(p.segment.points()),
        columns(&p.segment.derivative_points(1)),
    )
}

fn check_cell(p: &CellProblem, gain: &Gain) -> CheckOutcome {
    if let Some(failed) = non_finite_gain(gain) {
        return failed;
    }
    let g = &gain.g;
    let sym = (g + g.transpose()) * 0.5;
    let gamma = -sym.symmetric_eigenvalues().max();
    let alpha = p.params.barrier_rate;
    let wbar = p.params.disturbance_bound;
    let verts = p.cell.shrunk_vertices();
    let (cps, d1) = control_and_velocity_points(p);
    let last = p.segment.last();
    let mut slacks = Vec::new();

    // (2) ‖G‖₂ ≤ k̄
    let norm = g.clone().svd(false, false).singular_values.max();
    slacks.push((
        Constraint::MaxGain,
        (p.params.max_gain - norm) / p.params.max_gain.max(1.0),
    ));

    // (3), (4): ḣ_i + α h_i ≥ 0, i.e. fᵀ(G(x − p) + v) + α fᵀx + w̄‖Bᵀf‖₁ ≤ α(g − r)
    let f = p.cell.shrunk().normals();
    let offsets = p.cell.shrunk().offsets();
    for i in 0..f.nrows() {
        let fi: DVector<f64> = f.row(i).transpose();
        let gtf = g.transpose() * &fi;
        let x_term = max_over(verts, &(&gtf + &fi * alpha));
        let p_term = max_over(&cps, &(-&gtf));
        let v_term = max_over(&d1, &fi);
        let robust = wbar * (p.dynamics.b().transpose() * &fi).lp_norm(1);
        let rhs = alpha * offsets[i];
        slacks.push((
            Constraint::Wall(i),
            slack(&[x_term, p_term, v_term, robust], rhs),
        ));
        let rest = -gtf.dot(&last);
        slacks.push((
            Constraint::WallAtRest(i),
            slack(&[x_term, rest, robust], rhs),
        ));
    }

    // (5): σ e_jᵀ(K_y x + K_0 p + K_1 v) ≤ ū over X_r × 𝒫₀ × co(𝒫₁ ∪ {0})
    if let Some(umax) = p.params.max_input {
        let zero = DVector::zeros(p.dynamics.dim());
        for j in 0..p.dynamics.inputs() {
            for positive in [true, false] {
                let s = if positive { 1.0 } else { -1.0 };
                let ky: DVector<f64> = gain.k_y.row(j).transpose() * s;
                let k0: DVector<f64> = gain.k_p[0].row(j).transpose() * s;
                let k1: DVector<f64> = gain.k_p[1].row(j).transpose() * s;
                let terms = [
                    max_over(verts, &ky),
                    max_over(&cps, &k0),
                    max_over(d1.iter().chain([&zero]), &k1),
                ];
                slacks.push((
                    Constraint::MaxInput { input: j, positive },
                    slack(&terms, umax),
                ));
            }
        }
    }
    // (6): ‖B⁺((G − A)x − G P_i + v)‖₂ ≤ v̄ over X_r × 𝒫₀ × co(V₀), at its vertex triples
    if let Some(vmax) = p.params.max_speed {
        let zero = DVector::zeros(p.dynamics.dim());
        let bp = p.dynamics.b_pinv();
        let a = p.dynamics.a();
        let mut worst = f64::NEG_INFINITY;
        for x in verts {
            for c in &cps {
                for v in d1.iter().chain([&zero]) {
                    let bu = g * (x - c) - a * x + v;
                    worst = max_or_nan(worst, (bp * bu).norm());
                }
            }
        }
        slacks.push((Constraint::MaxSpeed, slack(&[worst], vmax)));
    }
    let max_violation = max_violation(&slacks);
    let passed = verdict(gamma, 0.0, max_violation);
    CheckOutcome {
        gamma,
        max_violation,
        slacks,
        passed,
    }
}

/// The least clock rate `s ∈ [0, 1]` that keeps a certified gain's certificate while tracking
/// (method §8, time scaling): with the reference at rate `s` its velocity is `s p′(τ) ∈ s 𝒫₁`, and
/// each wall's condition (3) is affine in `s`, `c_i + s V_i ≤ 0` with `V_i = max_{v∈𝒫₁} f_iᵀv` and
/// `c_i` the other terms minus the right-hand side. It holds at `s = 1`; it holds for every
/// `s ≥ c_i / (−V_i)` when the velocity points away from the wall (`V_i < 0`) and the wall has no
/// slack at rest (`c_i > 0`), and for every `s` otherwise. (5) and (6) already range over
/// `co(𝒫₁ ∪ {0})`, and a tube certificate covers every rate (method §7): 0. Fails closed: a gain
/// or a wall term that is not finite gives 1 (the clock may not slow).
pub fn rate_floor(p: &CellProblem, gain: &Gain) -> f64 {
    if !matches!(p.params.certificate, Certificate::Cell) {
        return 0.0;
    }
    if !finite_gain(gain) {
        return 1.0;
    }
    let g = &gain.g;
    let alpha = p.params.barrier_rate;
    let wbar = p.params.disturbance_bound;
    let verts = p.cell.shrunk_vertices();
    let (cps, d1) = control_and_velocity_points(p);
    let f = p.cell.shrunk().normals();
    let offsets = p.cell.shrunk().offsets();
    let mut floor = 0.0f64;
    for i in 0..f.nrows() {
        let fi: DVector<f64> = f.row(i).transpose();
        let gtf = g.transpose() * &fi;
        let x_term = max_over(verts, &(&gtf + &fi * alpha));
        let p_term = max_over(&cps, &(-&gtf));
        let v_term = max_over(&d1, &fi);
        let robust = wbar * (p.dynamics.b().transpose() * &fi).lp_norm(1);
        let rhs = alpha * offsets[i];
        let rest = x_term + p_term + robust - rhs;
        if !(rest.is_finite() && v_term.is_finite()) {
            return 1.0;
        }
        let scale = [x_term, p_term, v_term, robust]
            .iter()
            .fold(rhs.abs().max(1.0), |s, t| s.max(t.abs()));
        if v_term < 0.0 && rest > CHECK_TOLERANCE * scale {
            floor = floor.max((rest / -v_term).min(1.0));
        }
    }
    floor
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Parameters;
    use crate::synthesis::{solve_cell, CellStatus, SynthesisSettings};
    use crate::testing::{polygon, scenario};

    /// Worked example 1's cell (§5) under `params`.
    fn example(params: Parameters) -> CellProblem {
        let s = scenario(
            &[polygon(&[[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]])],
            &[(&[&[0.5, 0.6], &[1.5, 1.5], &[2.5, 0.5], &[3.5, 1.4]], 4.0)],
            params,
        );
        CellProblem::from_scenario(&s, 0)
    }

    /// Both certificates of worked examples 1 and 3, with an input and a speed bound (so that
    /// every slack path of each check is evaluated), and their certified gains.
    fn certified() -> Vec<(CellProblem, Gain)> {
        let cell = Parameters {
            max_input: Some(6.5),
            max_speed: Some(20.0),
            ..Parameters::default()
        };
        let tube = Parameters {
            max_input: Some(1.0),
            max_speed: Some(1.2),
            certificate: Certificate::Tube { radius: 0.2 },
            ..Parameters::default()
        };
        [cell, tube]
            .into_iter()
            .map(|params| {
                let p = example(params);
                let out = solve_cell(&p, &SynthesisSettings::default());
                assert_eq!(out.status, CellStatus::Certified, "{:?}", out.diagnosis);
                let gain = out.gain.expect("a certified gain");
                assert!(check_gain(&p, &gain).passed);
                (p, gain)
            })
            .collect()
    }

    #[test]
    fn a_nan_or_infinite_gain_entry_fails_both_certificates() {
        for (p, gain) in certified() {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                for (i, j) in [(0, 0), (0, 1), (1, 0)] {
                    let mut g = gain.g.clone();
                    g[(i, j)] = bad;
                    let broken = Gain::from_g(g, &p.dynamics, p.segment.degree());
                    let out = check_gain(&p, &broken);
                    assert!(
                        !out.passed,
                        "{:?}: G[{i},{j}] = {bad} passed",
                        p.params.certificate
                    );
                    assert_eq!(out.max_violation, f64::INFINITY);
                }
                // a NaN in K_y or K_0 alone (G finite) fails too
                let mut broken = gain.clone();
                broken.k_y[(1, 1)] = bad;
                assert!(!check_gain(&p, &broken).passed);
                let mut broken = gain.clone();
                broken.k_p[0][(0, 1)] = bad;
                assert!(!check_gain(&p, &broken).passed);
            }
        }
    }

    /// A NaN reaching a slack (here through a bound) fails the check: `f64::max` would have
    /// dropped it and passed the certified gain.
    #[test]
    fn a_nan_slack_fails_both_certificates() {
        for (p, gain) in certified() {
            for (input, speed) in [(f64::NAN, 20.0), (6.0, f64::NAN)] {
                let mut q = p.clone();
                q.params.max_input = Some(input);
                q.params.max_speed = Some(speed);
                let out = check_gain(&q, &gain);
                assert!(
                    out.slacks.iter().any(|(_, s)| s.is_nan()),
                    "{:?}: no NaN slack",
                    q.params.certificate
                );
                assert!(
                    !out.passed,
                    "{:?}: a NaN slack passed",
                    q.params.certificate
                );
                assert_eq!(out.max_violation, f64::INFINITY);
            }
            let mut q = p.clone();
            q.params.max_gain = f64::NAN;
            assert!(!check_gain(&q, &gain).passed);
        }
    }

    #[test]
    fn the_nan_propagating_folds_and_the_violation() {
        assert!(max_or_nan(1.0, f64::NAN).is_nan() && max_or_nan(f64::NAN, 1.0).is_nan());
        assert!(min_or_nan(f64::NAN, -1.0).is_nan());
        assert_eq!(max_or_nan(-1.0, 2.0), 2.0);
        assert_eq!(min_or_nan(-1.0, 2.0), -1.0);
        let v = |s: &[f64]| {
            let slacks: Vec<(Constraint, f64)> =
                s.iter().map(|&x| (Constraint::MaxSpeed, x)).collect();
            max_violation(&slacks)
        };
        assert_eq!(v(&[0.5, 0.0]), 0.0);
        assert!(v(&[0.5, 0.0]).is_sign_positive());
        assert_eq!(v(&[0.5, f64::NAN, 0.2]), f64::INFINITY);
        assert_eq!(v(&[0.5, f64::INFINITY]), f64::INFINITY);
        assert!(!verdict(f64::NAN, 0.0, -1.0));
        assert!(!verdict(f64::INFINITY, 0.0, -1.0));
        assert!(verdict(1.0, 0.0, -1.0));
    }

    #[test]
    fn the_rate_floor_fails_closed() {
        let (p, gain) = certified().swap_remove(0);
        assert!(rate_floor(&p, &gain) < 1.0);
        let mut g = gain.g.clone();
        g[(0, 0)] = f64::NAN;
        assert_eq!(rate_floor(&p, &Gain::from_g(g, &p.dynamics, 3)), 1.0);
    }
}
