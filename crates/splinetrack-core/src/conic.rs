//! A small builder for conic programs and the one place that calls Clarabel.
//!
//! Rows are written the way the mathematics reads: `a·x ≤ rhs` (nonnegative cone), `a·x = rhs` (zero
//! cone), symmetric matrices `M(x) = M₀ + Σ xₖ Mₖ ⪰ 0` given entry by entry (PSD triangle cone), and
//! norm bounds `‖(e₁(x), …, e_k(x))‖₂ ≤ t(x)` (second-order cone).
//! Clarabel's form is `A x + s = b, s ∈ K`, with a PSD block stored as the upper triangle of `M`,
//! column by column, off-diagonal entries scaled by √2; the translation happens only in [`ConicProgram::solve`].

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// An affine expression `constant + Σ coef·x[var]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Affine {
    pub constant: f64,
    pub terms: Vec<(usize, f64)>,
}

impl Affine {
    pub fn constant(c: f64) -> Self {
        Affine {
            constant: c,
            terms: Vec::new(),
        }
    }

    pub fn var(v: usize, coef: f64) -> Self {
        Affine {
            constant: 0.0,
            terms: vec![(v, coef)],
        }
    }

    pub fn add_term(&mut self, v: usize, coef: f64) -> &mut Self {
        if coef != 0.0 {
            self.terms.push((v, coef));
        }
        self
    }

    /// `self + coef · other`.
    pub fn plus(&self, other: &Affine, coef: f64) -> Affine {
        let mut out = self.clone();
        out.constant += coef * other.constant;
        for &(v, c) in &other.terms {
            out.add_term(v, coef * c);
        }
        out
    }

    /// `coef · self`.
    pub fn scaled(&self, coef: f64) -> Affine {
        Affine {
            constant: coef * self.constant,
            terms: self.terms.iter().map(|&(v, c)| (v, coef * c)).collect(),
        }
    }

    pub fn eval(&self, x: &[f64]) -> f64 {
        self.constant + self.terms.iter().map(|&(v, c)| c * x[v]).sum::<f64>()
    }
}

#[derive(Debug, Clone)]
struct Psd {
    dim: usize,
    /// Upper-triangle entries in Clarabel's order: for column j, rows 0..=j.
    entries: Vec<Affine>,
}

/// `minimize cᵀx` subject to equalities, inequalities and PSD blocks.
#[derive(Debug, Clone, Default)]
pub struct ConicProgram {
    vars: usize,
    objective: Vec<(usize, f64)>,
    equalities: Vec<Affine>,
    inequalities: Vec<Affine>,
    psd: Vec<Psd>,
    /// `(t, e)`: `‖e‖₂ ≤ t`.
    soc: Vec<(Affine, Vec<Affine>)>,
}

/// Where a program stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum ConicStatus {
    /// An optimum; `accurate` is false for Clarabel's reduced-accuracy answers.
    Solved { accurate: bool },
    /// A certificate of primal infeasibility.
    Infeasible,
    /// A certificate that the objective is unbounded (dual infeasibility).
    Unbounded,
    /// Iteration or time limit, or numerical trouble (named).
    Failed(String),
}

#[derive(Debug, Clone)]
pub struct ConicSolution {
    pub status: ConicStatus,
    pub x: Vec<f64>,
    pub iterations: u32,
}

/// Bounds that make every solve finish, and how the solver is set up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverLimits {
    pub max_iter: u32,
    pub time_limit_s: f64,
    pub path: SolverPath,
}

impl Default for SolverLimits {
    fn default() -> Self {
        SolverLimits {
            max_iter: 200,
            time_limit_s: 10.0,
            path: SolverPath::default(),
        }
    }
}

/// How a program reaches Clarabel.
///
/// Both paths solve the same program and every answer is checked the same way afterwards; they
/// differ in what is built per solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SolverPath {
    /// One Clarabel solver kept per thread and program shape (the same cones and the same
    /// sparsity of `A`): a program of a known shape overwrites the kept solver's data and solves,
    /// with no set-up (no allocation, no symbolic factorization). Equilibration is off, so that
    /// the answer is a function of the program alone, not of the programs solved before it on the
    /// same thread (a kept solver would otherwise keep the scaling of the first program); so is
    /// iterative refinement of the linear solves: on these programs, a few dozen rows of unit
    /// scale, it costs a third of the solve and changes no answer's check (measured on the
    /// examples and the test suite). Whoever solves on this path checks the answer and, when it
    /// fails, solves again on [`SolverPath::Rebuild`] (the synthesis does).
    #[default]
    Reuse,
    /// A new solver for every program, with Clarabel's default equilibration: the path before
    /// solvers were kept, selectable for comparisons (the benchmarks' baseline).
    Rebuild,
}

/// Shapes of program a thread keeps a solver for; past this the least recently used is dropped.
const KEPT_SOLVERS: usize = 16;

/// A solver kept for programs of one shape.
struct Kept {
    n: usize,
    cones: Vec<SupportedConeT<f64>>,
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    max_iter: u32,
    time_limit_s: f64,
    solver: DefaultSolver<f64>,
}

impl Kept {
    fn fits(
        &self,
        a: &CscMatrix<f64>,
        cones: &[SupportedConeT<f64>],
        limits: SolverLimits,
    ) -> bool {
        self.n == a.n
            && self.max_iter == limits.max_iter
            && self.time_limit_s == limits.time_limit_s
            && self.cones == cones
            && self.colptr == a.colptr
            && self.rowval == a.rowval
    }
}

thread_local! {
    /// This thread's kept solvers, most recently used first.
    static KEPT: std::cell::RefCell<Vec<Kept>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Clarabel's settings for a path: the defaults but for output, the limits and presolve (off, so
/// that rows keep their places); on the kept path also equilibration and iterative refinement
/// (see [`SolverPath::Reuse`]).
fn settings(limits: SolverLimits) -> Result<clarabel::solver::DefaultSettings<f64>, String> {
    let rebuild = limits.path == SolverPath::Rebuild;
    DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(limits.max_iter)
        .time_limit(limits.time_limit_s)
        .presolve_enable(false)
        .equilibrate_enable(rebuild)
        .iterative_refinement_enable(rebuild)
        .build()
        .map_err(|e| format!("solver settings: {e}"))
}

/// What a finished solver says, in this module's terms.
fn conclusion(sol: &clarabel::solver::DefaultSolution<f64>) -> ConicSolution {
    let status = match sol.status {
        SolverStatus::Solved => ConicStatus::Solved { accurate: true },
        SolverStatus::AlmostSolved => ConicStatus::Solved { accurate: false },
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            ConicStatus::Infeasible
        }
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => ConicStatus::Unbounded,
        other => ConicStatus::Failed(format!("{other:?}")),
    };
    ConicSolution {
        status,
        x: sol.x.clone(),
        iterations: sol.iterations,
    }
}

/// Solves `min qᵀx, A x + s = b, s ∈ cones` on the given path. (`q` and `b` are vectors, not
/// slices: Clarabel's data updates take a `Vec` or a sized array.)
#[allow(clippy::ptr_arg)]
fn solve_clarabel(
    q: &Vec<f64>,
    a: &CscMatrix<f64>,
    b: &Vec<f64>,
    cones: &[SupportedConeT<f64>],
    limits: SolverLimits,
) -> ConicSolution {
    let n = a.n;
    let failed = |why: String| ConicSolution {
        status: ConicStatus::Failed(why),
        x: vec![0.0; n],
        iterations: 0,
    };
    let settings = match settings(limits) {
        Ok(s) => s,
        Err(e) => return failed(e),
    };
    let p = CscMatrix::<f64>::zeros((n, n));
    if limits.path == SolverPath::Rebuild {
        let mut solver = match DefaultSolver::new(&p, q, a, b, cones, settings) {
            Ok(s) => s,
            Err(e) => return failed(format!("solver setup: {e}")),
        };
        solver.solve();
        return conclusion(&solver.solution);
    }
    KEPT.with(|kept| {
        let Ok(mut kept) = kept.try_borrow_mut() else {
            // a solve inside a solve on this thread (not done today): no sharing
            return solve_clarabel(
                q,
                a,
                b,
                cones,
                SolverLimits {
                    path: SolverPath::Rebuild,
                    ..limits
                },
            );
        };
        if let Some(i) = kept.iter().position(|k| k.fits(a, cones, limits)) {
            let entry = kept.remove(i);
            kept.insert(0, entry);
            let solver = &mut kept[0].solver;
            let updated = solver
                .update_A(&a.nzval)
                .and_then(|()| solver.update_b(b))
                .and_then(|()| solver.update_q(q));
            if updated.is_ok() {
                solver.solve();
                return conclusion(&solver.solution);
            }
            kept.remove(0);
        }
        let mut solver = match DefaultSolver::new(&p, q, a, b, cones, settings) {
            Ok(s) => s,
            Err(e) => return failed(format!("solver setup: {e}")),
        };
        solver.solve();
        let out = conclusion(&solver.solution);
        if solver.is_data_update_allowed() {
            kept.truncate(KEPT_SOLVERS - 1);
            kept.insert(
                0,
                Kept {
                    n,
                    cones: cones.to_vec(),
                    colptr: a.colptr.clone(),
                    rowval: a.rowval.clone(),
                    max_iter: limits.max_iter,
                    time_limit_s: limits.time_limit_s,
                    solver,
                },
            );
        }
        out
    })
}

/// For tests that solve a program with its PSD cones replaced by other constraints (cutting
/// planes, in `synthesis`'s tests of the linear algebra those cones call).
#[cfg(test)]
impl ConicProgram {
    /// Removes the PSD blocks and returns each one's order and upper-triangle entries, in the
    /// order [`ConicProgram::psd`] takes them (column by column, rows `0..=j`).
    pub(crate) fn take_psd(&mut self) -> Vec<(usize, Vec<Affine>)> {
        std::mem::take(&mut self.psd)
            .into_iter()
            .map(|p| (p.dim, p.entries))
            .collect()
    }

    /// `cᵀx`, the value that [`ConicProgram::solve`] minimizes.
    pub(crate) fn objective_value(&self, x: &[f64]) -> f64 {
        self.objective.iter().map(|&(v, c)| c * x[v]).sum()
    }
}

impl ConicProgram {
    /// Adds `count` free variables and returns the index of the first.
    pub fn add_vars(&mut self, count: usize) -> usize {
        let first = self.vars;
        self.vars += count;
        first
    }

    pub fn vars(&self) -> usize {
        self.vars
    }

    pub fn minimize(&mut self, var: usize, coef: f64) {
        self.objective.push((var, coef));
    }

    /// `expr ≤ 0`.
    pub fn nonpositive(&mut self, expr: Affine) {
        self.inequalities.push(expr);
    }

    /// `expr = 0`.
    pub fn zero(&mut self, expr: Affine) {
        self.equalities.push(expr);
    }

    /// The symmetric `dim × dim` matrix with upper-triangle entries `entry(i, j)` (i ≤ j) is PSD.
    pub fn psd(&mut self, dim: usize, mut entry: impl FnMut(usize, usize) -> Affine) {
        let mut entries = Vec::with_capacity(dim * (dim + 1) / 2);
        for j in 0..dim {
            for i in 0..=j {
                entries.push(entry(i, j));
            }
        }
        self.psd.push(Psd { dim, entries });
    }

    /// `‖(e₁, …, e_k)‖₂ ≤ t`.
    pub fn norm_at_most(&mut self, t: Affine, e: Vec<Affine>) {
        self.soc.push((t, e));
    }

    /// The symmetric 2×2 matrix `[[s11, s12], [s12, s22]]` is PSD, as one second-order cone:
    /// `s11 + s22 ≥ ‖(s11 − s22, 2 s12)‖₂` (trace and determinant non-negative). No BLAS call.
    pub fn psd_2x2(&mut self, s11: Affine, s12: Affine, s22: Affine) {
        self.norm_at_most(
            s11.clone().plus(&s22, 1.0),
            vec![s11.plus(&s22, -1.0), s12.scaled(2.0)],
        );
    }

    /// `σ_max([[a, b], [c, d]]) ≤ k`, with two auxiliary variables: the singular values of a 2×2
    /// matrix are `(p ± q)/2` with `p = ‖(a + d, b − c)‖₂`, `q = ‖(a − d, b + c)‖₂`, so the bound is
    /// `p ≤ s`, `q ≤ t`, `s + t ≤ 2k`: two second-order cones and a row, instead of a 4×4 PSD cone.
    pub fn spectral_norm_2x2_at_most(&mut self, m: [[Affine; 2]; 2], k: Affine) {
        let [[a, b], [c, d]] = m;
        let s = self.add_vars(1);
        let t = self.add_vars(1);
        self.norm_at_most(Affine::var(s, 1.0), vec![a.plus(&d, 1.0), b.plus(&c, -1.0)]);
        self.norm_at_most(Affine::var(t, 1.0), vec![a.plus(&d, -1.0), b.plus(&c, 1.0)]);
        // s + t − 2k ≤ 0
        let mut row = k.scaled(-2.0);
        row.add_term(s, 1.0);
        row.add_term(t, 1.0);
        self.nonpositive(row);
    }

    /// Solves with Clarabel.
    pub fn solve(&self, limits: SolverLimits) -> ConicSolution {
        let n = self.vars;
        // Rows in cone order: zero, nonnegative, then each PSD block. Row r stands for s_r = b_r - A_r x.
        let rows = self.equalities.len()
            + self.inequalities.len()
            + self.psd.iter().map(|p| p.entries.len()).sum::<usize>()
            + self.soc.iter().map(|(_, e)| e.len() + 1).sum::<usize>();
        let terms = |e: &Affine| e.terms.len();
        let entries = self.equalities.iter().map(terms).sum::<usize>()
            + self.inequalities.iter().map(terms).sum::<usize>()
            + self
                .psd
                .iter()
                .flat_map(|p| &p.entries)
                .map(terms)
                .sum::<usize>()
            + self
                .soc
                .iter()
                .map(|(t, e)| terms(t) + e.iter().map(terms).sum::<usize>())
                .sum::<usize>();
        let mut triplets: Vec<(usize, usize, f64)> = Vec::with_capacity(entries);
        let mut b: Vec<f64> = Vec::with_capacity(rows);
        let mut row = 0;
        let mut push_le = |expr: &Affine,
                           scale: f64,
                           triplets: &mut Vec<(usize, usize, f64)>,
                           b: &mut Vec<f64>| {
            // expr ≤ 0  ⇔  s = -constant - Σ coef x ≥ 0  ⇔  A = coef, b = -constant (times scale)
            for &(v, c) in &expr.terms {
                triplets.push((row, v, c * scale));
            }
            b.push(-expr.constant * scale);
            row += 1;
        };
        for e in &self.equalities {
            push_le(e, 1.0, &mut triplets, &mut b);
        }
        for e in &self.inequalities {
            push_le(e, 1.0, &mut triplets, &mut b);
        }
        for block in &self.psd {
            let mut k = 0;
            for j in 0..block.dim {
                for i in 0..=j {
                    // s = svec(M): an entry M_ij = c + Σ a x is s = scale·c - A x with A = -scale·a,
                    // i.e. the `≤` row of the expression -M_ij.
                    let scale = if i == j {
                        1.0
                    } else {
                        std::f64::consts::SQRT_2
                    };
                    // (a negative scale negates exactly: no copy of the expression)
                    push_le(&block.entries[k], -scale, &mut triplets, &mut b);
                    k += 1;
                }
            }
        }
        for (t, e) in &self.soc {
            // s = (t, e₁, …): each entry is s = c + a·x, the `≤` row of its negation (as for PSD)
            for entry in std::iter::once(t).chain(e) {
                push_le(entry, -1.0, &mut triplets, &mut b);
            }
        }
        let m = b.len();
        let a = match limits.path {
            SolverPath::Rebuild => csc_from_triplets(m, n, triplets),
            SolverPath::Reuse => csc_from_rows(m, n, &triplets),
        };
        let mut q = vec![0.0; n];
        for &(v, c) in &self.objective {
            q[v] += c;
        }
        let mut cones = Vec::new();
        if !self.equalities.is_empty() {
            cones.push(SupportedConeT::ZeroConeT(self.equalities.len()));
        }
        if !self.inequalities.is_empty() {
            cones.push(SupportedConeT::NonnegativeConeT(self.inequalities.len()));
        }
        for block in &self.psd {
            cones.push(SupportedConeT::PSDTriangleConeT(block.dim));
        }
        for (_, e) in &self.soc {
            cones.push(SupportedConeT::SecondOrderConeT(e.len() + 1));
        }
        solve_clarabel(&q, &a, &b, &cones, limits)
    }
}

/// The same matrix as [`csc_from_triplets`] from triplets in row order (as the rows above are
/// written), by one counting pass over the columns instead of a sort.
fn csc_from_rows(m: usize, n: usize, t: &[(usize, usize, f64)]) -> CscMatrix<f64> {
    let mut colptr = vec![0usize; n + 1];
    for &(_, c, _) in t {
        colptr[c + 1] += 1;
    }
    for c in 0..n {
        colptr[c + 1] += colptr[c];
    }
    let mut next = colptr.clone();
    let mut rowval = vec![0usize; t.len()];
    let mut nzval = vec![0.0f64; t.len()];
    for &(r, c, v) in t {
        let k = next[c];
        rowval[k] = r;
        nzval[k] = v;
        next[c] += 1;
    }
    // within a column rows are in order, so duplicate entries are neighbours: they add up
    let mut w = 0;
    let mut start = 0;
    for c in 0..n {
        let end = colptr[c + 1];
        let first = w;
        for k in start..end {
            if w > first && rowval[w - 1] == rowval[k] {
                nzval[w - 1] += nzval[k];
            } else {
                rowval[w] = rowval[k];
                nzval[w] = nzval[k];
                w += 1;
            }
        }
        start = end;
        colptr[c + 1] = w;
    }
    rowval.truncate(w);
    nzval.truncate(w);
    CscMatrix::new(m, n, colptr, rowval, nzval)
}

fn csc_from_triplets(m: usize, n: usize, mut t: Vec<(usize, usize, f64)>) -> CscMatrix<f64> {
    t.sort_by_key(|a| (a.1, a.0));
    let mut colptr = vec![0usize; n + 1];
    let mut rowval = Vec::with_capacity(t.len());
    let mut nzval: Vec<f64> = Vec::with_capacity(t.len());
    let mut last: Option<(usize, usize)> = None;
    for (r, c, v) in t {
        if last == Some((r, c)) {
            if let Some(x) = nzval.last_mut() {
                *x += v; // duplicate entries add up
            }
            continue;
        }
        last = Some((r, c));
        colptr[c + 1] += 1;
        rowval.push(r);
        nzval.push(v);
    }
    for c in 0..n {
        colptr[c + 1] += colptr[c];
    }
    CscMatrix::new(m, n, colptr, rowval, nzval)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A PSD block whose off-diagonal entry is coupled to a variable checks the triangle order and the
    /// √2 scaling: maximize x subject to [[1, x, 0], [x, 1, 0], [0, 0, 2]] ⪰ 0 gives x = 1; and with
    /// the coupling in entry (0, 2) of [[1,0,x],[0,4,0],[x,0,4]] gives x = 2.
    #[test]
    fn psd_triangle_order_and_scaling() {
        for (pos, expect) in [((0usize, 1usize), 1.0), ((0, 2), 2.0)] {
            let mut p = ConicProgram::default();
            let x = p.add_vars(1);
            p.minimize(x, -1.0);
            let diag = if pos == (0, 1) {
                [1.0, 1.0, 2.0]
            } else {
                [1.0, 4.0, 4.0]
            };
            p.psd(3, |i, j| {
                if i == j {
                    Affine::constant(diag[i])
                } else if (i, j) == pos {
                    Affine::var(x, 1.0)
                } else {
                    Affine::constant(0.0)
                }
            });
            let s = p.solve(SolverLimits::default());
            assert_eq!(s.status, ConicStatus::Solved { accurate: true });
            assert!(
                (s.x[x] - expect).abs() < 1e-6,
                "{pos:?}: {} vs {expect}",
                s.x[x]
            );
        }
    }

    /// maximize x + y subject to ‖(x − 1, y)‖₂ ≤ 2: the optimum is (1 + √2, √2).
    #[test]
    fn a_norm_bound_is_a_second_order_cone() {
        let mut p = ConicProgram::default();
        let x = p.add_vars(2);
        p.minimize(x, -1.0);
        p.minimize(x + 1, -1.0);
        p.norm_at_most(
            Affine::constant(2.0),
            vec![
                Affine {
                    constant: -1.0,
                    terms: vec![(x, 1.0)],
                },
                Affine::var(x + 1, 1.0),
            ],
        );
        let s = p.solve(SolverLimits::default());
        assert_eq!(s.status, ConicStatus::Solved { accurate: true });
        let r = std::f64::consts::SQRT_2;
        assert!((s.x[x] - (1.0 + r)).abs() < 1e-6 && (s.x[x + 1] - r).abs() < 1e-6);
    }

    /// The 2×2 forms agree with their definitions: maximize x with `[[1, x], [x, 4]] ⪰ 0` gives
    /// x = 2; maximize a with `σ_max([[a, 1], [0, a]]) ≤ 3` gives the a with `σ_max = 3`.
    #[test]
    fn two_by_two_cones() {
        let mut p = ConicProgram::default();
        let x = p.add_vars(1);
        p.minimize(x, -1.0);
        p.psd_2x2(
            Affine::constant(1.0),
            Affine::var(x, 1.0),
            Affine::constant(4.0),
        );
        let s = p.solve(SolverLimits::default());
        assert!((s.x[x] - 2.0).abs() < 1e-6, "{}", s.x[x]);

        let mut p = ConicProgram::default();
        let a = p.add_vars(1);
        p.minimize(a, -1.0);
        p.spectral_norm_2x2_at_most(
            [
                [Affine::var(a, 1.0), Affine::constant(1.0)],
                [Affine::constant(0.0), Affine::var(a, 1.0)],
            ],
            Affine::constant(3.0),
        );
        let s = p.solve(SolverLimits::default());
        let v = s.x[a];
        let sigma = nalgebra::Matrix2::new(v, 1.0, 0.0, v)
            .singular_values()
            .max();
        assert!((sigma - 3.0).abs() < 1e-6, "a = {v}, σ = {sigma}");
    }

    /// maximize x + y subject to ‖(x − c, y)‖₂ ≤ r: one shape of program for every (c, r).
    fn disc(c: f64, r: f64) -> ConicProgram {
        let mut p = ConicProgram::default();
        let x = p.add_vars(2);
        p.minimize(x, -1.0);
        p.minimize(x + 1, -1.0);
        p.nonpositive(Affine {
            constant: -10.0,
            terms: vec![(x, 1.0)],
        }); // x ≤ 10
        p.norm_at_most(
            Affine::constant(r),
            vec![
                Affine {
                    constant: -c,
                    terms: vec![(x, 1.0)],
                },
                Affine::var(x + 1, 1.0),
            ],
        );
        p
    }

    /// A kept solver answers a program exactly as a new solver with the same settings does,
    /// whatever it solved before: the answer depends on the program alone.
    #[test]
    fn a_kept_solver_answers_as_a_new_one() {
        let limits = SolverLimits::default();
        assert_eq!(limits.path, SolverPath::Reuse);
        let first = disc(1.0, 2.0).solve(limits);
        let other = disc(-3.0, 0.5).solve(limits);
        let again = disc(1.0, 2.0).solve(limits);
        // a thread of its own has no kept solver: a new one
        let fresh = std::thread::spawn(move || disc(1.0, 2.0).solve(limits))
            .join()
            .expect("the solve");
        assert_eq!(first.status, ConicStatus::Solved { accurate: true });
        assert_eq!(first.x, again.x);
        assert_eq!(first.x, fresh.x);
        assert_eq!(first.iterations, again.iterations);
        let r = std::f64::consts::SQRT_2;
        // (the optimum is accurate to the solver's tolerance; on a circle its point to its root)
        assert!((first.x[0] - (1.0 + r)).abs() < 1e-5 && (first.x[1] - r).abs() < 1e-5);
        assert!((other.x[0] - (-3.0 + 0.5 / r)).abs() < 1e-5);
        KEPT.with(|k| assert_eq!(k.borrow().len(), 1, "one shape, one kept solver"));
        // and the path before solvers were kept gives the same optimum
        let rebuilt = disc(1.0, 2.0).solve(SolverLimits {
            path: SolverPath::Rebuild,
            ..limits
        });
        assert!((rebuilt.x[0] - first.x[0]).abs() < 1e-5);
    }

    /// Both ways to a sparse matrix agree, duplicates added up.
    #[test]
    fn columns_by_counting_as_by_sorting() {
        let t = vec![
            (0, 2, 1.0),
            (0, 0, 2.0),
            (0, 2, 0.5),
            (1, 1, -1.0),
            (2, 0, 3.0),
            (2, 2, 4.0),
            (2, 0, 1.0),
        ];
        let a = csc_from_rows(3, 4, &t);
        let b = csc_from_triplets(3, 4, t);
        assert_eq!(
            (&a.colptr, &a.rowval, &a.nzval),
            (&b.colptr, &b.rowval, &b.nzval)
        );
        assert_eq!(a.colptr, vec![0, 2, 3, 5, 5]);
        assert_eq!(a.nzval, vec![2.0, 4.0, -1.0, 1.5, 4.0]);
    }

    #[test]
    fn infeasible_is_reported() {
        let mut p = ConicProgram::default();
        let x = p.add_vars(1);
        p.nonpositive(Affine {
            constant: 1.0,
            terms: vec![(x, 1.0)],
        }); // x ≤ -1
        p.nonpositive(Affine {
            constant: 0.0,
            terms: vec![(x, -1.0)],
        }); // x ≥ 0
        assert_eq!(
            p.solve(SolverLimits::default()).status,
            ConicStatus::Infeasible
        );
    }
}
