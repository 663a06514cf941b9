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
    /// Largest relative violation of (2)–(5) (negative: every constraint has slack).
    pub max_violation: f64,
    /// Each constraint's relative slack (`(rhs − lhs) / scale`).
    pub slacks: Vec<(Constraint, f64)>,
    /// `γ > 0` and `max_violation ≤ CHECK_TOLERANCE`.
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

fn max_over<'a>(points: impl IntoIterator<Item = &'a DVector<f64>>, w: &DVector<f64>) -> f64 {
    points
        .into_iter()
        .map(|p| w.dot(p))
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Relative slack of `Σ terms ≤ rhs`.
fn slack(terms: &[f64], rhs: f64) -> f64 {
    let lhs: f64 = terms.iter().sum();
    let scale = terms.iter().fold(rhs.abs().max(1.0), |s, t| s.max(t.abs()));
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
                    worst = worst.max((bp * bu).norm());
                }
            }
        }
        slacks.push((Constraint::MaxSpeed, slack(&[worst], vmax)));
    }
    // (+ 0.0: a slack of exactly zero is a violation of 0, not −0)
    let max_violation = slacks
        .iter()
        .map(|(_, s)| -s)
        .fold(f64::NEG_INFINITY, f64::max)
        + 0.0;
    let passed = gamma > 0.0 && max_violation <= CHECK_TOLERANCE;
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
/// `co(𝒫₁ ∪ {0})`, and a tube certificate covers every rate (method §7): 0.
pub fn rate_floor(p: &CellProblem, gain: &Gain) -> f64 {
    if !matches!(p.params.certificate, Certificate::Cell) {
        return 0.0;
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
        let scale = [x_term, p_term, v_term, robust]
            .iter()
            .fold(rhs.abs().max(1.0), |s, t| s.max(t.abs()));
        if v_term < 0.0 && rest > CHECK_TOLERANCE * scale {
            floor = floor.max((rest / -v_term).min(1.0));
        }
    }
    floor
}
