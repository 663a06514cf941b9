//! What the benchmarks share: the repository's examples, a recorded closed loop of the runtime,
//! and the online CBF-QP safety filter that `benches/runtime.rs` measures as the baseline of the
//! runtime's step.

#![forbid(unsafe_code)]

pub mod hall;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use splinetrack_core::dynamics::Dynamics;
use splinetrack_core::runtime::{Bundle, Mode, Tracker};
use splinetrack_core::scenario::Scenario;
use splinetrack_documents::{validate_scenario, ScenarioDoc};

/// `examples/NAME` of the repository, as JSON.
pub fn example(name: &str) -> serde_json::Value {
    let path = format!("{}/../examples/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// `examples/NAME`, a scenario document, validated.
pub fn example_scenario(name: &str) -> Scenario {
    let doc: ScenarioDoc = serde_json::from_value(example(name)).expect("a scenario document");
    validate_scenario(&doc, &splinetrack_core::Limits::default(), "").expect("a valid scenario")
}

/// A robot run by a [`Tracker`] from its start to the end of the route, one control period `dt`
/// at a time: at step `k` it measured `x_k`, the tracker commanded `u_k` on segment `leg_k`, and
/// the robot moved under `u_k` held for `dt` (`ẋ = A x + B u`: one RK4 step of the held command,
/// exact for the single integrator). Flat arrays, `d` and `m` numbers per step.
#[derive(Debug, Clone)]
pub struct ClosedLoop {
    pub dt: f64,
    pub d: usize,
    pub m: usize,
    pub states: Vec<f64>,
    pub commands: Vec<f64>,
    pub legs: Vec<usize>,
}

impl ClosedLoop {
    /// Runs the tracker from `x0` until the first step in [`Mode::Done`] (that step included),
    /// or `max_steps`.
    pub fn record(bundle: &Bundle, x0: &[f64], dt: f64, max_steps: usize) -> ClosedLoop {
        let (d, m) = (bundle.dim(), bundle.inputs());
        let dynamics = bundle.dynamics();
        let mut tracker = Tracker::start(bundle, x0, None).expect("the start is in a cell");
        let mut run = ClosedLoop {
            dt,
            d,
            m,
            states: Vec::new(),
            commands: Vec::new(),
            legs: Vec::new(),
        };
        let mut x = x0.to_vec();
        let mut u = vec![0.0; m];
        for _ in 0..max_steps {
            let status = tracker.step(dt, &x, &mut u).expect("a valid step");
            run.states.extend_from_slice(&x);
            run.commands.extend_from_slice(&u);
            run.legs.push(status.segment);
            if status.mode == Mode::Done {
                break;
            }
            x = held(dynamics, &x, &u, dt);
        }
        run
    }

    pub fn len(&self) -> usize {
        self.legs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.legs.is_empty()
    }

    pub fn state(&self, k: usize) -> &[f64] {
        &self.states[k * self.d..(k + 1) * self.d]
    }

    pub fn command(&self, k: usize) -> &[f64] {
        &self.commands[k * self.m..(k + 1) * self.m]
    }
}

/// `x(dt)` of `ẋ = A x + B u` from `x` with `u` held: one RK4 step.
fn held(dynamics: &Dynamics, x: &[f64], u: &[f64], dt: f64) -> Vec<f64> {
    let (a, b) = (dynamics.a(), dynamics.b());
    let f = |y: &[f64]| -> Vec<f64> {
        (0..y.len())
            .map(|i| {
                (0..y.len()).map(|j| a[(i, j)] * y[j]).sum::<f64>()
                    + (0..u.len()).map(|j| b[(i, j)] * u[j]).sum::<f64>()
            })
            .collect()
    };
    let at = |k: &[f64], h: f64| -> Vec<f64> { x.iter().zip(k).map(|(x, k)| x + h * k).collect() };
    let k1 = f(x);
    let k2 = f(&at(&k1, dt / 2.0));
    let k3 = f(&at(&k2, dt / 2.0));
    let k4 = f(&at(&k3, dt));
    (0..x.len())
        .map(|i| x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
        .collect()
}

/// The online CBF-QP safety filter over the walls of the active cell: for the measured `x` and a
/// nominal command `u_nom`,
///
/// ```text
/// min ‖u − u_nom‖²   s.t.   ḣ_i + α h_i ≥ 0  for every wall i,
/// h_i = g_i − f_iᵀx,   ḣ_i = −f_iᵀ(A x + B u),
/// ```
///
/// i.e. `f_iᵀ B u ≤ α h_i − f_iᵀ A x`, with `(f_i, g_i)` the walls of the cell shrunk by the
/// clearance ([`splinetrack_core::runtime::Leg::cell`]: its offsets already are `g_i − r`) and
/// `α` the scenario's barrier rate. In Clarabel's form: `P = 2I`, `q = −2 u_nom`, rows
/// `A_i = f_iᵀ B`, `b_i = α h_i − f_iᵀ A x`, nonnegative cone.
///
/// What does not depend on the measurement (`P`, each cell's `F B`, the cones, the settings) is
/// built once, which only helps the baseline; [`CbfFilter::solve`] then does what an online filter
/// does each step: the vectors `q`, `b`, a new solver, and its solve.
pub struct CbfFilter {
    alpha: f64,
    m: usize,
    p: CscMatrix<f64>,
    cells: Vec<CellRows>,
    settings: DefaultSettings<f64>,
}

struct CellRows {
    /// `F B`, walls × m (for the constraint check); `a` is the same matrix, sparse.
    fb: Vec<f64>,
    a: CscMatrix<f64>,
    /// `F`, walls × d, and `g`.
    f: Vec<f64>,
    g: Vec<f64>,
    /// `F A`, walls × d.
    fa: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
}

/// The filter's answer and what Clarabel said.
#[derive(Debug, Clone, PartialEq)]
pub struct Filtered {
    pub status: SolverStatus,
    pub iterations: u32,
}

impl CbfFilter {
    /// The filter of every cell of `bundle`, with barrier rate `alpha`.
    pub fn new(bundle: &Bundle, alpha: f64) -> CbfFilter {
        let (d, m) = (bundle.dim(), bundle.inputs());
        let (a, b) = (bundle.dynamics().a(), bundle.dynamics().b());
        let cells = bundle
            .legs()
            .iter()
            .map(|leg| {
                let cell = leg.cell();
                let (normals, offsets) = (cell.normals(), cell.offsets());
                let walls = normals.nrows();
                // F B (walls × m) and F A (walls × d), row-major
                let fb: Vec<f64> = (0..walls * m)
                    .map(|ij| (0..d).map(|k| normals[(ij / m, k)] * b[(k, ij % m)]).sum())
                    .collect();
                let fa: Vec<f64> = (0..walls * d)
                    .map(|ij| (0..d).map(|k| normals[(ij / d, k)] * a[(k, ij % d)]).sum())
                    .collect();
                CellRows {
                    a: dense_csc(walls, m, &fb),
                    fb,
                    f: (0..walls)
                        .flat_map(|i| (0..d).map(move |k| normals[(i, k)]))
                        .collect(),
                    g: offsets.iter().copied().collect(),
                    fa,
                    cones: vec![SupportedConeT::NonnegativeConeT(walls)],
                }
            })
            .collect();
        CbfFilter {
            alpha,
            m,
            p: CscMatrix::new(m, m, (0..=m).collect(), (0..m).collect(), vec![2.0; m]),
            cells,
            settings: quiet(),
        }
    }

    /// `b_i = α h_i − f_iᵀ A x` of cell `leg` for `x`, into `b` (cleared first).
    pub fn rhs(&self, leg: usize, x: &[f64], b: &mut Vec<f64>) {
        let c = &self.cells[leg];
        let d = x.len();
        b.clear();
        for (i, g) in c.g.iter().enumerate() {
            let fx: f64 = (0..d).map(|k| c.f[i * d + k] * x[k]).sum();
            let fax: f64 = (0..d).map(|k| c.fa[i * d + k] * x[k]).sum();
            b.push(self.alpha * (g - fx) - fax);
        }
    }

    /// The largest `f_iᵀ B u − b_i` of cell `leg` at `x` (≤ 0: `u` satisfies every constraint).
    pub fn violation(&self, leg: usize, x: &[f64], u: &[f64]) -> f64 {
        let mut b = Vec::new();
        self.rhs(leg, x, &mut b);
        let c = &self.cells[leg];
        b.iter()
            .enumerate()
            .map(|(i, bi)| {
                (0..self.m)
                    .map(|j| c.fb[i * self.m + j] * u[j])
                    .sum::<f64>()
                    - bi
            })
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// One online filter step: the QP of cell `leg` for `x` and `u_nom`, set up and solved from
    /// scratch (a new Clarabel solver), its minimizer into `u`.
    pub fn solve(&self, leg: usize, x: &[f64], u_nom: &[f64], u: &mut [f64]) -> Filtered {
        let c = &self.cells[leg];
        let q: Vec<f64> = u_nom.iter().map(|v| -2.0 * v).collect();
        let mut b = Vec::with_capacity(c.g.len());
        self.rhs(leg, x, &mut b);
        let mut solver = DefaultSolver::new(&self.p, &q, &c.a, &b, &c.cones, self.settings.clone())
            .expect("a well-formed QP");
        solver.solve();
        u.copy_from_slice(&solver.solution.x);
        Filtered {
            status: solver.solution.status,
            iterations: solver.solution.iterations,
        }
    }

    /// One solver per cell, set up once: a filter that only updates `q` and `b` each step (see
    /// [`WarmCbfFilter`]).
    pub fn warm(&self) -> WarmCbfFilter<'_> {
        let solvers = self
            .cells
            .iter()
            .map(|c| {
                let zeros_q = vec![0.0; self.m];
                let ones_b = vec![1.0; c.g.len()];
                DefaultSolver::new(
                    &self.p,
                    &zeros_q,
                    &c.a,
                    &ones_b,
                    &c.cones,
                    self.settings.clone(),
                )
                .expect("a well-formed QP")
            })
            .collect();
        WarmCbfFilter {
            filter: self,
            solvers,
            q: vec![0.0; self.m],
            b: Vec::new(),
        }
    }
}

/// [`CbfFilter`] with one Clarabel solver per cell kept between steps: each step only overwrites
/// `q` and `b` (`update_q`, `update_b`) and solves again, so it skips the setup (the KKT
/// pattern, its symbolic factorization, the workspace) that [`CbfFilter::solve`] repeats. The
/// cheapest way to run this filter with Clarabel; the interior-point iterations remain.
pub struct WarmCbfFilter<'f> {
    filter: &'f CbfFilter,
    solvers: Vec<DefaultSolver<f64>>,
    q: Vec<f64>,
    b: Vec<f64>,
}

impl WarmCbfFilter<'_> {
    pub fn solve(&mut self, leg: usize, x: &[f64], u_nom: &[f64], u: &mut [f64]) -> Filtered {
        for (q, v) in self.q.iter_mut().zip(u_nom) {
            *q = -2.0 * v;
        }
        self.filter.rhs(leg, x, &mut self.b);
        let solver = &mut self.solvers[leg];
        solver.update_q(&self.q).expect("data updates allowed");
        solver.update_b(&self.b).expect("data updates allowed");
        solver.solve();
        u.copy_from_slice(&solver.solution.x);
        Filtered {
            status: solver.solution.status,
            iterations: solver.solution.iterations,
        }
    }
}

/// Clarabel's defaults, quiet, without the presolver (which only drops rows with infinite
/// bounds, of which the filter has none, and which would forbid [`WarmCbfFilter`]'s updates).
fn quiet() -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .build()
        .expect("valid settings")
}

/// A dense `rows × cols` matrix (row-major `v`) in CSC, every entry kept (zeros too: the pattern
/// is the same for every cell shape).
fn dense_csc(rows: usize, cols: usize, v: &[f64]) -> CscMatrix<f64> {
    let colptr = (0..=cols).map(|j| j * rows).collect();
    let rowval = (0..cols).flat_map(|_| 0..rows).collect();
    let nzval = (0..cols)
        .flat_map(|j| (0..rows).map(move |i| v[i * cols + j]))
        .collect();
    CscMatrix::new(rows, cols, colptr, rowval, nzval)
}

#[cfg(test)]
mod tests {
    use super::*;
    use splinetrack_core::synthesis::{solve_scenario, SynthesisSettings};

    fn figure_eight() -> (Scenario, Bundle) {
        let scenario = example_scenario("figure-eight.json");
        let solution = solve_scenario(&scenario, &SynthesisSettings::default());
        let bundle = splinetrack_core::runtime::bundle(&scenario, &solution).expect("certified");
        (scenario, bundle)
    }

    fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
        a.iter()
            .zip(b)
            .all(|(a, b)| (a - b).abs() <= tol * (1.0 + b.abs()))
    }

    #[test]
    fn the_filter_passes_a_command_that_satisfies_the_constraints() {
        let (scenario, bundle) = figure_eight();
        let filter = CbfFilter::new(&bundle, scenario.params().barrier_rate);
        let mut warm = filter.warm();
        let run = ClosedLoop::record(&bundle, &[-3.7, -2.9], 0.01, 10_000);
        let mut u = [0.0; 2];
        // the certified command, every 50th step of the route
        for k in (0..run.len()).step_by(50) {
            let (leg, x, u_nom) = (run.legs[k], run.state(k), run.command(k));
            assert!(
                filter.violation(leg, x, u_nom) < 0.0,
                "step {k}: not feasible"
            );
            let out = filter.solve(leg, x, u_nom, &mut u);
            assert_eq!(out.status, SolverStatus::Solved, "step {k}");
            assert!(close(&u, u_nom, 1e-6), "step {k}: {u:?} vs {u_nom:?}");
            let out = warm.solve(leg, x, u_nom, &mut u);
            assert_eq!(out.status, SolverStatus::Solved, "step {k}");
            assert!(close(&u, u_nom, 1e-6), "step {k}: {u:?} vs {u_nom:?}");
        }
    }

    #[test]
    fn the_filter_projects_a_command_that_violates_a_wall() {
        let (scenario, bundle) = figure_eight();
        let alpha = scenario.params().barrier_rate;
        let filter = CbfFilter::new(&bundle, alpha);
        let mut warm = filter.warm();
        assert!(bundle.dynamics().is_single_integrator());
        // cell 2, the rectangle [3.38, 9.3] × [1.8, 3.8]: 5 cm below its top wall, a command
        // that drives up at 5 m/s (α h = 1 m/s allowed) and sideways at 1 m/s
        let leg = 2;
        let cell = bundle.legs()[leg].cell();
        let (f, g) = (cell.normals(), cell.offsets());
        let top = (0..f.nrows())
            .find(|&i| f[(i, 1)] > 0.99)
            .expect("a top wall");
        let x = [6.0, g[top] - 0.05];
        let u_nom = [1.0, 5.0];
        assert!(filter.violation(leg, &x, &u_nom) > 3.0);
        // the projection onto the top wall's half-plane; it satisfies every other wall, so it is
        // the projection onto their intersection: the filter's answer
        let fi = [f[(top, 0)], f[(top, 1)]];
        let bi = alpha * (g[top] - fi[0] * x[0] - fi[1] * x[1]);
        let excess = fi[0] * u_nom[0] + fi[1] * u_nom[1] - bi;
        let expected = [u_nom[0] - excess * fi[0], u_nom[1] - excess * fi[1]];
        assert!(filter.violation(leg, &x, &expected) < 1e-12);
        let mut u = [0.0; 2];
        for out in [
            filter.solve(leg, &x, &u_nom, &mut u),
            warm.solve(leg, &x, &u_nom, &mut u),
        ] {
            assert_eq!(out.status, SolverStatus::Solved);
            assert!(close(&u, &expected, 1e-6), "{u:?} vs {expected:?}");
            assert!(filter.violation(leg, &x, &u) < 1e-7);
            assert!((u[1] - u_nom[1]).abs() > 3.0, "the command changed");
        }
    }

    #[test]
    fn the_recorded_loop_runs_the_route_inside_its_cells() {
        let (_, bundle) = figure_eight();
        let run = ClosedLoop::record(&bundle, &[-3.7, -2.9], 0.01, 10_000);
        assert!(run.len() > 4000 && run.len() < 10_000, "{}", run.len());
        assert_eq!(*run.legs.last().expect("steps"), bundle.legs().len() - 1);
        for k in 0..run.len() {
            let c = bundle.legs()[run.legs[k]].clearance_at(run.state(k));
            assert!(c >= -1e-9, "step {k}: clearance {c}");
        }
    }
}
