//! The validated scenario: the only form of a scenario the core computes with, built by
//! [`Scenario::new`] from checked parts ([`Cell`], [`Bezier`], [`Dynamics`], [`Parameters`]).

mod cell;

use nalgebra::DMatrix;
use sha2::{Digest, Sha256};

pub use cell::Cell;

use crate::dynamics::Dynamics;
use crate::error::{ptr, ErrorCode as C, Errors, Invalid};
use crate::limits::Limits;
use crate::spline::Bezier;
use crate::tolerance::POINT_REL;

// the runtime's type: a bundle carries it
pub use splinetrack_runtime::Certificate;

/// Synthesis parameters (method §1, §7). Invariants ([`Parameters::validate`]): all finite;
/// `max_gain`, `barrier_rate` > 0; `clearance`, `disturbance_bound` ≥ 0; `max_input`, `max_speed`
/// and a tube's radius > 0 when given. A tube certificate ignores `barrier_rate`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Parameters {
    pub max_gain: f64,
    pub barrier_rate: f64,
    pub clearance: f64,
    pub disturbance_bound: f64,
    /// ū: an ∞-norm bound on `u`.
    pub max_input: Option<f64>,
    /// v̄: a 2-norm bound on `u`.
    pub max_speed: Option<f64>,
    pub certificate: Certificate,
}

impl Parameters {
    /// Checks the invariants; errors point at `/max_gain`, `/barrier_rate`, … (relative to the
    /// parameters).
    pub fn validate(&self) -> Result<(), Invalid> {
        let mut errs = Errors::default();
        let mut check = |v: f64, name: &str, strictly: bool| {
            let at = ptr("", name);
            if errs.finite(v, &at).is_none() {
                return;
            }
            if strictly && v <= 0.0 {
                errs.push(
                    C::NonPositive,
                    at,
                    format!("{name} must be positive, got {v}"),
                );
            } else if !strictly && v < 0.0 {
                errs.push(
                    C::Negative,
                    at,
                    format!("{name} must not be negative, got {v}"),
                );
            }
        };
        check(self.max_gain, "max_gain", true);
        check(self.barrier_rate, "barrier_rate", true);
        check(self.clearance, "clearance", false);
        check(self.disturbance_bound, "disturbance_bound", false);
        if let Some(u) = self.max_input {
            check(u, "max_input", true);
        }
        if let Some(v) = self.max_speed {
            check(v, "max_speed", true);
        }
        if let Some(rho) = self.certificate.tube_radius() {
            check(rho, "tube_radius", true);
        }
        errs.finish(|| ())
    }
}

impl Default for Parameters {
    fn default() -> Self {
        Parameters {
            max_gain: 10.0,
            barrier_rate: 20.0,
            clearance: 0.0,
            disturbance_bound: 0.0,
            max_input: None,
            max_speed: None,
            certificate: Certificate::Cell,
        }
    }
}

/// Cells, one reference segment per cell, dynamics and parameters, all validated against method §1.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    dynamics: Dynamics,
    cells: Vec<Cell>,
    segments: Vec<Bezier>,
    params: Parameters,
    id: String,
}

/// Version of the synthesis; part of every cache key, bumped whenever results would change.
pub const SOLVER_VERSION: &str = concat!(
    "splinetrack-",
    env!("CARGO_PKG_VERSION"),
    "/clarabel-0.11/formulation-3"
);

impl Scenario {
    /// The scenario of checked parts, once the rules that tie them together hold (method §1): as
    /// many segments as cells (at least one, at most `max_cells`), every part of the dynamics'
    /// dimension, degrees within `max_degree`, valid parameters, every cell shrunk by the
    /// parameters' clearance, every control point inside its shrunk cell, consecutive segments
    /// joined, and every switching point inside the next shrunk cell. All errors are collected;
    /// they point at `/cells/e`, `/segments/e/control_points/i` and `/parameters/…`.
    pub fn new(
        dynamics: Dynamics,
        cells: Vec<Cell>,
        segments: Vec<Bezier>,
        params: Parameters,
        limits: &Limits,
    ) -> Result<Self, Invalid> {
        check_parts(&dynamics, &cells, &segments, &params, limits)?;
        let cell_refs: Vec<Option<&Cell>> = cells.iter().map(Some).collect();
        let segment_refs: Vec<Option<&Bezier>> = segments.iter().map(Some).collect();
        check_containment(&cell_refs, &segment_refs, &params)?;
        Ok(Scenario::assemble(dynamics, cells, segments, params))
    }

    fn assemble(
        dynamics: Dynamics,
        cells: Vec<Cell>,
        segments: Vec<Bezier>,
        params: Parameters,
    ) -> Self {
        let mut h = CanonicalHasher::new("scenario");
        h.dynamics(&dynamics);
        h.params(&params);
        h.usize(cells.len());
        for (cell, seg) in cells.iter().zip(&segments) {
            h.cell(cell, seg);
        }
        let id = h.finish();
        Scenario {
            dynamics,
            cells,
            segments,
            params,
            id,
        }
    }

    /// The route's scale `L` (m): the diagonal of the bounding box of every shrunk cell's
    /// vertices, at least 1 m. Tolerances of rollouts and of the switching rule are relative to it.
    pub fn scale(&self) -> f64 {
        let d = self.dim();
        let mut lo = vec![f64::INFINITY; d];
        let mut hi = vec![f64::NEG_INFINITY; d];
        for v in self.cells.iter().flat_map(|c| c.shrunk_vertices()) {
            for k in 0..d {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
        let diag = lo
            .iter()
            .zip(&hi)
            .map(|(l, h)| (h - l).powi(2))
            .sum::<f64>()
            .sqrt();
        if diag.is_finite() {
            diag.max(1.0)
        } else {
            1.0
        }
    }

    /// Hex SHA-256 of the canonical validated scenario: independent of key order, `-0.0` versus
    /// `0.0`, and of defaults being omitted or written.
    pub fn id(&self) -> &str {
        &self.id
    }

    pub fn dynamics(&self) -> &Dynamics {
        &self.dynamics
    }

    pub fn cells(&self) -> &[Cell] {
        &self.cells
    }

    pub fn segments(&self) -> &[Bezier] {
        &self.segments
    }

    pub fn params(&self) -> &Parameters {
        &self.params
    }

    pub fn dim(&self) -> usize {
        self.dynamics.dim()
    }

    /// Hash of everything that cell `e`'s synthesis depends on (cell, segment, dynamics, parameters,
    /// solver version): equal keys give equal results, so scenarios that share cells share solves.
    pub fn cell_key(&self, e: usize) -> String {
        let mut h = CanonicalHasher::new("cell");
        h.bytes(SOLVER_VERSION.as_bytes());
        h.dynamics(&self.dynamics);
        h.params(&self.params);
        h.cell(&self.cells[e], &self.segments[e]);
        h.finish()
    }
}

/// Feeds numbers into SHA-256 in a fixed order with `-0.0` folded into `0.0` (scenario ids, cell
/// keys, plan keys).
pub(crate) struct CanonicalHasher(Sha256);

impl CanonicalHasher {
    pub(crate) fn new(kind: &str) -> Self {
        let mut h = CanonicalHasher(Sha256::new());
        h.bytes(b"splinetrack/v1/");
        h.bytes(kind.as_bytes());
        h
    }

    pub(crate) fn bytes(&mut self, b: &[u8]) {
        self.usize(b.len());
        self.0.update(b);
    }

    pub(crate) fn usize(&mut self, v: usize) {
        self.0.update((v as u64).to_le_bytes());
    }

    pub(crate) fn f64(&mut self, v: f64) {
        self.0.update((v + 0.0).to_bits().to_le_bytes());
    }

    pub(crate) fn matrix(&mut self, m: &DMatrix<f64>) {
        self.usize(m.nrows());
        self.usize(m.ncols());
        for v in m.iter() {
            self.f64(*v);
        }
    }

    pub(crate) fn dynamics(&mut self, d: &Dynamics) {
        self.matrix(d.a());
        self.matrix(d.b());
    }

    pub(crate) fn params(&mut self, p: &Parameters) {
        for v in [p.max_gain, p.barrier_rate, p.clearance, p.disturbance_bound] {
            self.f64(v);
        }
        match p.max_input {
            Some(u) => {
                self.usize(1);
                self.f64(u);
            }
            None => self.usize(0),
        }
        // Written only when used, so that documents without them keep their ids and cache keys.
        if let Some(v) = p.max_speed {
            self.bytes(b"max_speed");
            self.f64(v);
        }
        if let Certificate::Tube { radius } = p.certificate {
            self.bytes(b"tube");
            self.f64(radius);
        }
    }

    pub(crate) fn cell(&mut self, cell: &Cell, seg: &Bezier) {
        self.matrix(cell.region().normals());
        for v in cell.region().offsets().iter() {
            self.f64(*v);
        }
        self.matrix(seg.points());
        self.f64(seg.duration());
    }

    pub(crate) fn finish(self) -> String {
        self.0
            .finalize()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect()
    }
}

/// Sizes, dimensions, parameters and clearances of the parts.
fn check_parts(
    dynamics: &Dynamics,
    cells: &[Cell],
    segments: &[Bezier],
    params: &Parameters,
    limits: &Limits,
) -> Result<(), Invalid> {
    let mut errs = Errors::default();
    if cells.is_empty() {
        errs.push(C::TooSmall, "/cells", "a scenario needs at least one cell");
    }
    if cells.len() > limits.max_cells {
        errs.push(
            C::TooLarge,
            "/cells",
            format!(
                "{} cells exceed the limit of {}",
                cells.len(),
                limits.max_cells
            ),
        );
    }
    if segments.len() != cells.len() {
        errs.push(
            C::CountMismatch,
            "/segments",
            format!(
                "{} segments for {} cells: segment e belongs to cell e, one each",
                segments.len(),
                cells.len()
            ),
        );
    }
    if let Err(e) = params.validate() {
        errs.absorb(e, "/parameters");
    }
    let d = dynamics.dim();
    for (e, cell) in cells.iter().enumerate() {
        if cell.dim() != d {
            errs.push(
                C::DimensionMismatch,
                ptr("/cells", e),
                format!("the cell has dimension {}, the dynamics {d}", cell.dim()),
            );
        } else if (cell.clearance() - params.clearance).abs() > 0.0 {
            errs.push(
                C::OutOfRange,
                ptr("/cells", e),
                format!(
                    "the cell is shrunk by {} m but the clearance is {} m",
                    cell.clearance(),
                    params.clearance
                ),
            );
        }
    }
    if let (Some(_), Certificate::Cell) = (params.max_speed, params.certificate) {
        // condition (6) has one cone row per vertex of X_r, control point and velocity (or rest)
        let rows: u64 = cells
            .iter()
            .zip(segments)
            .map(|(c, s)| {
                let n = s.degree() as u64 + 1;
                (c.shrunk_vertices().len() as u64).saturating_mul(n * n)
            })
            .max()
            .unwrap_or(0);
        if rows > limits.max_vertex_subsets {
            errs.push(
                C::TooLarge,
                "/parameters/max_speed",
                format!(
                    "max_speed with the cell certificate needs {rows} cone rows in one cell, over the limit of {}",
                    limits.max_vertex_subsets
                ),
            );
        }
    }
    for (e, seg) in segments.iter().enumerate() {
        let at = ptr(&ptr("/segments", e), "control_points");
        if seg.dim() != d {
            errs.push(
                C::DimensionMismatch,
                at,
                format!(
                    "control points have {} coordinates, expected d = {d}",
                    seg.dim()
                ),
            );
        } else if seg.degree() > limits.max_degree {
            errs.push(
                C::TooLarge,
                at,
                format!(
                    "degree {} exceeds the limit of {}",
                    seg.degree(),
                    limits.max_degree
                ),
            );
        }
    }
    errs.finish(|| ())
}

/// The rules between cells and segments that [`Scenario::new`] checks: control points inside their
/// shrunk cells, consecutive segments joined, switching points inside the next shrunk cell. Parts
/// may be missing (`None`: a part that failed its own checks), so that a validator can report these
/// errors together with the parts' own; pairs with a missing part are skipped.
pub fn check_containment(
    cells: &[Option<&Cell>],
    segments: &[Option<&Bezier>],
    params: &Parameters,
) -> Result<(), Invalid> {
    let clearance = params.clearance;
    let tube = params.certificate.tube_radius();
    let mut errs = Errors::default();
    for (e, (cell, seg)) in cells.iter().zip(segments).enumerate() {
        let (Some(cell), Some(seg)) = (cell, seg) else {
            continue;
        };
        let tol = POINT_REL * cell.region().scale();
        let sat = ptr("/segments", e);
        for i in 0..=seg.degree() {
            let p = seg.points().column(i).into_owned();
            let (wall, slack) = cell.shrunk().min_slack_wall(&p);
            let at = ptr(&ptr(&sat, "control_points"), i);
            if slack < -tol {
                errs.push(
                    C::OutsideCell,
                    at,
                    format!("control point is {:.3} m outside cell {e} shrunk by the clearance {clearance} m", -slack),
                );
            } else if let Some(rho) = tube.filter(|&rho| slack < rho - tol) {
                errs.push(
                    C::TubeOutsideCell,
                    at,
                    format!(
                        "control point is {:.3} m from wall {wall} of cell {e}; a tube certificate needs at least \
                         clearance + tube_radius = {clearance} + {rho} = {:.3} m, so that the tube around the \
                         reference stays in the cell",
                        slack + clearance,
                        clearance + rho
                    ),
                );
            }
        }
        if let (Some(Some(next_cell)), Some(Some(next))) = (cells.get(e + 1), segments.get(e + 1)) {
            let end = seg.last();
            let gap = (&end - next.first()).amax();
            if gap > tol {
                errs.push(
                    C::Discontinuous,
                    ptr(&ptr(&ptr("/segments", e + 1), "control_points"), 0),
                    format!("the first control point of segment {} must equal the last of segment {e} (they differ by {gap:.3e})", e + 1),
                );
            }
            let slack = next_cell.shrunk().min_slack(&end);
            if slack < -tol {
                errs.push(
                    C::SwitchingPointOutside,
                    ptr(&ptr(&sat, "control_points"), seg.degree()),
                    format!(
                        "the switching point is {:.3} m outside cell {} shrunk by the clearance: it must lie in the overlap of cells {e} and {}",
                        -slack,
                        e + 1,
                        e + 1
                    ),
                );
            }
        }
    }
    errs.finish(|| ())
}
