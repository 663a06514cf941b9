//! The validated scenario: the only form of a scenario the core computes with.

use nalgebra::{DMatrix, DVector, Vector2};
use sha2::{Digest, Sha256};

use crate::dynamics::Dynamics;
use crate::geometry::Polytope;
use crate::spline::Bezier;

/// Synthesis parameters (SPEC §1). Invariants: all finite; `max_gain`, `barrier_rate` > 0;
/// `clearance`, `disturbance_bound` ≥ 0; `max_input` > 0 when given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Parameters {
    pub max_gain: f64,
    pub barrier_rate: f64,
    pub clearance: f64,
    pub disturbance_bound: f64,
    pub max_input: Option<f64>,
}

impl Default for Parameters {
    fn default() -> Self {
        Parameters {
            max_gain: 10.0,
            barrier_rate: 20.0,
            clearance: 0.0,
            disturbance_bound: 0.0,
            max_input: None,
        }
    }
}

/// A convex cell `X = {F y ≤ g}` and its shrunk copy `X_r = {F y ≤ g − r}` with the vertices of `X_r`.
/// Invariants: both bounded with non-empty interior; `shrunk_vertices` are all the vertices of `X_r`.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    pub region: Polytope,
    pub shrunk: Polytope,
    pub shrunk_vertices: Vec<DVector<f64>>,
    /// The polygon as given (either orientation; wall `k` is its edge from vertex `k` to `k+1`),
    /// for 2-D cells given by vertices.
    pub polygon: Option<Vec<Vector2<f64>>>,
}

/// Cells, one reference segment per cell, dynamics and parameters, all validated against SPEC §1.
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
    "/clarabel-0.11/formulation-1"
);

impl Scenario {
    /// Assembled by `document::validate_scenario` once every rule of SPEC §1 holds.
    pub(crate) fn new(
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

/// Feeds numbers into SHA-256 in a fixed order with `-0.0` folded into `0.0`.
struct CanonicalHasher(Sha256);

impl CanonicalHasher {
    fn new(kind: &str) -> Self {
        let mut h = CanonicalHasher(Sha256::new());
        h.bytes(b"splinetrack/v1/");
        h.bytes(kind.as_bytes());
        h
    }

    fn bytes(&mut self, b: &[u8]) {
        self.usize(b.len());
        self.0.update(b);
    }

    fn usize(&mut self, v: usize) {
        self.0.update((v as u64).to_le_bytes());
    }

    fn f64(&mut self, v: f64) {
        self.0.update((v + 0.0).to_bits().to_le_bytes());
    }

    fn matrix(&mut self, m: &DMatrix<f64>) {
        self.usize(m.nrows());
        self.usize(m.ncols());
        for v in m.iter() {
            self.f64(*v);
        }
    }

    fn dynamics(&mut self, d: &Dynamics) {
        self.matrix(d.a());
        self.matrix(d.b());
    }

    fn params(&mut self, p: &Parameters) {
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
    }

    fn cell(&mut self, cell: &Cell, seg: &Bezier) {
        self.matrix(cell.region.normals());
        for v in cell.region.offsets().iter() {
            self.f64(*v);
        }
        self.matrix(seg.points());
        self.f64(seg.duration());
    }

    fn finish(self) -> String {
        self.0
            .finalize()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect()
    }
}
