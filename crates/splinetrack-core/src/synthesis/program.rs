//! The reduced SDP of method §3 for one cell, assembled for Clarabel.
//!
//! Variables: `vec(G)` (column-major, `d²`), `γ`, and one epigraph variable per *block*. Each of the
//! constraints (3)–(5) is a sum of independent maxima, `Σ_b max_{r∈b} (aᵣ·vec(G) + cᵣ) + const ≤ rhs`;
//! a block is the list of affine functions whose maximum is taken (one per vertex of `X_r` or per
//! control point). Blocks that two constraints share (the `X_r` term of (3) and (4)) get one variable.

use nalgebra::{DMatrix, DVector};

use super::constraints::Constraint;
use crate::conic::{Affine, ConicProgram, ConicSolution, SolverLimits, SolverPath};
use crate::dynamics::Dynamics;
use crate::scenario::{Cell, Parameters};
use crate::spline::Bezier;

/// One cell's data: everything its synthesis depends on, owned so that a diagnosis can vary it.
#[derive(Debug, Clone)]
pub struct CellProblem {
    pub cell: Cell,
    pub segment: Bezier,
    pub dynamics: Dynamics,
    pub params: Parameters,
}

/// `max_{r} (coef_r · vec(G) + const_r)`.
#[derive(Debug, Clone, PartialEq)]
struct Block {
    rows: Vec<(DVector<f64>, f64)>,
}

/// `Σ_{b ∈ blocks} max(block b) + constant ≤ rhs`.
#[derive(Debug, Clone)]
pub(super) struct HullConstraint {
    /// Which constraint of method §3 this is (for debugging output).
    #[allow(dead_code)]
    pub label: Constraint,
    blocks: Vec<usize>,
    constant: f64,
    pub rhs: f64,
    /// An at-rest row (4) implied by its wall's running row (3) (see [`assemble`]).
    implied_by_running: bool,
}

/// The constraints (3)–(5) of a cell in block form, and the cone rows of (6).
#[derive(Debug, Clone)]
pub(super) struct HullSystem {
    d: usize,
    blocks: Vec<Block>,
    pub constraints: Vec<HullConstraint>,
    /// (6): for every vertex `x` of `X_r`, control point `P_i` and `v ∈ V₀`, the entries of
    /// `B⁺((G − A)x − G P_i + v)` as `(coef · vec(G), constant)`, whose norm is at most `max_speed`.
    speed_rows: Vec<Vec<(DVector<f64>, f64)>>,
    max_speed: Option<f64>,
}

/// `coef · vec(G)` equals `uᵀ G v`: the coefficient of `G[a, b]` (index `b·d + a`) is `u_a v_b`.
fn bilinear(u: &DVector<f64>, v: &DVector<f64>) -> DVector<f64> {
    let d = u.len();
    DVector::from_fn(d * d, |k, _| u[k % d] * v[k / d])
}

impl HullSystem {
    pub fn new(p: &CellProblem) -> HullSystem {
        let d = p.dynamics.dim();
        let alpha = p.params.barrier_rate;
        let wbar = p.params.disturbance_bound;
        let verts = p.cell.shrunk_vertices();
        let cps: Vec<DVector<f64>> = p
            .segment
            .points()
            .column_iter()
            .map(|c| c.into_owned())
            .collect();
        let d1 = p.segment.derivative_points(1);
        let last = p.segment.last();
        let f = p.cell.shrunk().normals();
        let g = p.cell.shrunk().offsets();
        let mut sys = HullSystem {
            d,
            blocks: Vec::new(),
            constraints: Vec::new(),
            speed_rows: Vec::new(),
            max_speed: p.params.max_speed,
        };
        for i in 0..f.nrows() {
            let fi: DVector<f64> = f.row(i).transpose();
            // max_x fᵀG x + α fᵀx over the vertices of X_r
            let bx = sys.block(
                verts
                    .iter()
                    .map(|v| (bilinear(&fi, v), alpha * fi.dot(v)))
                    .collect(),
            );
            // max_p −fᵀG p over the control points
            let bp = sys.block(cps.iter().map(|c| (-bilinear(&fi, c), 0.0)).collect());
            let b_rest = sys.block(vec![(-bilinear(&fi, &last), 0.0)]);
            let vmax = d1
                .column_iter()
                .map(|v| fi.dot(&v))
                .fold(f64::NEG_INFINITY, f64::max);
            let robust = wbar * (p.dynamics.b().transpose() * &fi).lp_norm(1);
            let rhs = alpha * g[i];
            sys.constraints.push(HullConstraint {
                label: Constraint::Wall(i),
                blocks: vec![bx, bp],
                constant: vmax + robust,
                rhs,
                implied_by_running: false,
            });
            sys.constraints.push(HullConstraint {
                label: Constraint::WallAtRest(i),
                blocks: vec![bx, b_rest],
                constant: robust,
                rhs,
                implied_by_running: vmax >= 0.0,
            });
        }
        if let Some(umax) = p.params.max_input {
            let bp_inv = p.dynamics.b_pinv();
            let a = p.dynamics.a();
            for j in 0..p.dynamics.inputs() {
                for positive in [true, false] {
                    let sigma = if positive { 1.0 } else { -1.0 };
                    let beta: DVector<f64> = bp_inv.row(j).transpose() * sigma;
                    // σ e_jᵀ K_y x = βᵀ(G − A)x ; σ e_jᵀ K_0 p = −βᵀG p ; σ e_jᵀ K_1 v = βᵀv
                    let bx = sys.block(
                        verts
                            .iter()
                            .map(|v| (bilinear(&beta, v), -beta.dot(&(a * v))))
                            .collect(),
                    );
                    let bp = sys.block(cps.iter().map(|c| (-bilinear(&beta, c), 0.0)).collect());
                    let vmax = d1.column_iter().map(|v| beta.dot(&v)).fold(0.0, f64::max);
                    sys.constraints.push(HullConstraint {
                        label: Constraint::MaxInput { input: j, positive },
                        blocks: vec![bx, bp],
                        constant: vmax,
                        rhs: umax,
                        implied_by_running: false,
                    });
                }
            }
        }
        if p.params.max_speed.is_some() {
            let bp_inv = p.dynamics.b_pinv();
            let a = p.dynamics.a();
            let zero = DVector::zeros(d);
            for x in verts {
                let drift = a * x;
                for c in &cps {
                    let w = x - c;
                    for v in d1
                        .column_iter()
                        .map(|v| v.into_owned())
                        .chain([zero.clone()])
                    {
                        let offset = bp_inv * (&v - &drift);
                        let row = (0..p.dynamics.inputs())
                            .map(|j| {
                                let bj: DVector<f64> = bp_inv.row(j).transpose();
                                (bilinear(&bj, &w), offset[j])
                            })
                            .collect();
                        sys.speed_rows.push(row);
                    }
                }
            }
        }
        sys
    }

    fn block(&mut self, rows: Vec<(DVector<f64>, f64)>) -> usize {
        self.blocks.push(Block { rows });
        self.blocks.len() - 1
    }

    /// A scale of the data for relative tolerances: the largest magnitude in any row or rhs, ≥ 1.
    pub fn scale(&self) -> f64 {
        let rows = self
            .blocks
            .iter()
            .flat_map(|b| b.rows.iter())
            .map(|(c, k)| c.amax().max(k.abs()));
        let rhs = self
            .constraints
            .iter()
            .map(|c| c.rhs.abs().max(c.constant.abs()));
        let speed = self
            .speed_rows
            .iter()
            .flatten()
            .map(|(c, k)| c.amax().max(k.abs()))
            .chain(self.max_speed);
        rows.chain(rhs).chain(speed).fold(1.0, f64::max)
    }
}

/// What the program optimizes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Objective {
    /// maximize γ subject to (1)–(5) with `‖G‖₂ ≤ max_gain`.
    MaxRate,
    /// minimize `k` with `‖G‖₂ ≤ k`, `sym(G) ⪯ 0` and (3)–(5): the gain a cell needs.
    MinGain,
    /// minimize `ν ≥ 0` with every hull constraint relaxed to `… ≤ rhs + ν`, `sym(G) ⪯ 0` and
    /// `‖G‖₂ ≤ max_gain`: how far the cell is from feasible, and which constraints stay tight.
    MinRelaxation,
}

/// Variable indices of an assembled program.
#[derive(Debug, Clone, Copy)]
pub(super) struct Vars {
    pub g: usize,
    /// The gain variable (`MinGain`) or the relaxation (`MinRelaxation`).
    pub extra: Option<usize>,
}

/// The program of `objective`. With `prune`, the maximize-γ program leaves out each at-rest row
/// (4) that its wall's running row (3) implies: both share the vertex term, the control-point
/// term of (3) is at least the switching point's term of (4) (the switching point is a control
/// point), and (3) adds `max_v fᵀv`, so when that is not negative every `G` that satisfies (3)
/// satisfies (4). The feasible set, and so the optimum, is the same; the check still tests (4).
pub(super) fn assemble(
    sys: &HullSystem,
    objective: Objective,
    max_gain: f64,
    prune: bool,
) -> (ConicProgram, Vars) {
    let d = sys.d;
    let mut p = ConicProgram::default();
    let g = p.add_vars(d * d);
    let gamma = p.add_vars(1);
    let extra = match objective {
        Objective::MaxRate => None,
        Objective::MinGain | Objective::MinRelaxation => Some(p.add_vars(1)),
    };
    match objective {
        Objective::MaxRate => p.minimize(gamma, -1.0),
        Objective::MinGain | Objective::MinRelaxation => {
            if let Some(x) = extra {
                p.minimize(x, 1.0);
            }
            // γ ≥ 0
            p.nonpositive(Affine::var(gamma, -1.0));
        }
    }
    if objective == Objective::MinRelaxation {
        if let Some(nu) = extra {
            p.nonpositive(Affine::var(nu, -1.0));
        }
    }
    let k = match (objective, extra) {
        (Objective::MinGain, Some(kv)) => Affine::var(kv, 1.0),
        _ => Affine::constant(max_gain),
    };
    rate_and_gain(&mut p, d, g, gamma, k);
    // (3)–(5) by epigraph variables; a block of one row is substituted directly instead
    let mut epigraph: Vec<Option<usize>> = vec![None; sys.blocks.len()];
    for (b, block) in sys.blocks.iter().enumerate() {
        if block.rows.len() == 1 {
            continue;
        }
        let t = p.add_vars(1);
        epigraph[b] = Some(t);
        for (coef, c) in &block.rows {
            let mut e = affine_in_g(g, coef, *c);
            e.add_term(t, -1.0);
            p.nonpositive(e);
        }
    }
    // No back-off: method §5's first example has a single feasible rate (a wall needs γ ≥ 1.5, the input
    // bound allows γ ≤ 1.5), which any tightening would make infeasible. The check's tolerance
    // absorbs the solver's residuals instead.
    for c in &sys.constraints {
        if prune && objective == Objective::MaxRate && c.implied_by_running {
            continue;
        }
        let mut e = Affine::constant(c.constant - c.rhs);
        for &b in &c.blocks {
            match (epigraph[b], sys.blocks[b].rows.first()) {
                (Some(t), _) => {
                    e.add_term(t, 1.0);
                }
                (None, Some((coef, k))) => {
                    let row = affine_in_g(g, coef, *k);
                    e.constant += row.constant;
                    e.terms.extend(row.terms);
                }
                (None, None) => {}
            }
        }
        if objective == Objective::MinRelaxation {
            if let Some(nu) = extra {
                e.add_term(nu, -1.0);
            }
        }
        p.nonpositive(e);
    }
    // (6) ‖B⁺((G − A)x − G P_i + v)‖₂ ≤ v̄ (relaxed by ν like the rest)
    if let Some(vmax) = sys.max_speed {
        for row in &sys.speed_rows {
            let mut t = Affine::constant(vmax);
            if let (Objective::MinRelaxation, Some(nu)) = (objective, extra) {
                t.add_term(nu, 1.0);
            }
            let entries = row.iter().map(|(c, k)| affine_in_g(g, c, *k)).collect();
            p.norm_at_most(t, entries);
        }
    }
    (p, Vars { g, extra })
}

/// Conditions (1) `sym(G) + γI ⪯ 0` and (2) `‖G‖₂ ≤ k`, shared by both certificates, for `vec(G)`
/// (column-major, `d²` variables) starting at `g`.
pub(super) fn rate_and_gain(p: &mut ConicProgram, d: usize, g: usize, gamma: usize, k: Affine) {
    let gi = |a: usize, b: usize| g + b * d + a;
    if d == 2 {
        // the common case as second-order cones (no BLAS/LAPACK call in the solver)
        let entry = |r: usize, c: usize| Affine::var(gi(r, c), 1.0);
        let minus_gamma = Affine::var(gamma, -1.0);
        p.psd_2x2(
            entry(0, 0).scaled(-1.0).plus(&minus_gamma, 1.0),
            entry(0, 1).plus(&entry(1, 0), 1.0).scaled(-0.5),
            entry(1, 1).scaled(-1.0).plus(&minus_gamma, 1.0),
        );
        p.spectral_norm_2x2_at_most([[entry(0, 0), entry(0, 1)], [entry(1, 0), entry(1, 1)]], k);
        return;
    }
    // (1) −sym(G) − γI ⪰ 0
    p.psd(d, |i, j| {
        let mut e = Affine::constant(0.0);
        if i == j {
            e.add_term(gi(i, i), -1.0);
            e.add_term(gamma, -1.0);
        } else {
            e.add_term(gi(i, j), -0.5);
            e.add_term(gi(j, i), -0.5);
        }
        e
    });
    // (2) [kI G; Gᵀ kI] ⪰ 0
    p.psd(2 * d, |i, j| {
        if i == j {
            k.clone()
        } else if i < d && j >= d {
            Affine::var(gi(i, j - d), 1.0)
        } else {
            Affine::constant(0.0)
        }
    });
}

/// `coef · vec(G) + constant` with `vec(G)` starting at variable `g`.
fn affine_in_g(g: usize, coef: &DVector<f64>, constant: f64) -> Affine {
    let mut e = Affine::constant(constant);
    for (idx, v) in coef.iter().enumerate() {
        e.add_term(g + idx, *v);
    }
    e
}

/// Solves and returns the solution with `G` read back.
pub(super) fn run(
    sys: &HullSystem,
    objective: Objective,
    max_gain: f64,
    limits: SolverLimits,
) -> (ConicSolution, DMatrix<f64>, Vars) {
    let (prog, vars) = assemble(sys, objective, max_gain, limits.path == SolverPath::Reuse);
    let sol = prog.solve(limits);
    let d = sys.d;
    let g = DMatrix::from_column_slice(d, d, &sol.x[vars.g..vars.g + d * d]);
    (sol, g, vars)
}
