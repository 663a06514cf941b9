//! A convex cell of a scenario, built only through checked constructors.

use nalgebra::{DMatrix, DVector, Vector2};

use crate::error::{ptr, ErrorCode as C, Invalid};
use crate::geometry::{validate_polygon, PolygonError, Polytope, PolytopeError};
use crate::limits::Limits;
use crate::tolerance::RANK_REL;

/// A convex cell `X = {F y ≤ g}`, its copy `X_r = {F y ≤ g − r}` shrunk by the clearance `r`, and
/// the vertices of `X_r`.
///
/// Invariants (private fields, checked by the constructors): both bounded with non-empty interior;
/// at most `max_walls_per_cell` walls and `max_vertex_subsets` wall subsets to enumerate;
/// `shrunk_vertices` are all the vertices of `X_r`; `polygon` is the 2-D vertex list as given
/// (either orientation; wall `k` is its edge from vertex `k` to `k + 1`).
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    region: Polytope,
    shrunk: Polytope,
    shrunk_vertices: Vec<DVector<f64>>,
    polygon: Option<Vec<Vector2<f64>>>,
    clearance: f64,
}

impl Cell {
    /// A 2-D cell from the vertices of a convex, simple polygon (either orientation). Errors point
    /// at `/vertices` or `/vertices/k` (relative to the cell).
    pub fn from_polygon(
        vertices: Vec<Vector2<f64>>,
        clearance: f64,
        limits: &Limits,
    ) -> Result<Cell, Invalid> {
        if vertices.len() > limits.max_walls_per_cell {
            return Err(Invalid::one(
                C::TooLarge,
                "/vertices",
                format!(
                    "{} vertices exceed the limit of {} walls",
                    vertices.len(),
                    limits.max_walls_per_cell
                ),
            ));
        }
        if let Some(k) = vertices
            .iter()
            .position(|v| !(v.x.is_finite() && v.y.is_finite()))
        {
            return Err(Invalid::one(
                C::NonFinite,
                ptr("/vertices", k),
                "a vertex coordinate is not a finite number",
            ));
        }
        let orientation = validate_polygon(&vertices).map_err(|e| {
            let (code, at, msg) = match e {
                PolygonError::TooFew { count } => (
                    C::TooSmall,
                    "/vertices".to_string(),
                    format!("a polygon needs at least 3 vertices, got {count}"),
                ),
                PolygonError::Repeated { vertex, first } => (
                    C::RepeatedVertex,
                    ptr("/vertices", vertex),
                    format!("vertex {vertex} repeats vertex {first}"),
                ),
                PolygonError::Collinear { vertex } => (
                    C::Degenerate,
                    ptr("/vertices", vertex),
                    format!("vertex {vertex} is collinear with its neighbours; drop it"),
                ),
                PolygonError::SelfIntersecting { edge_a, edge_b } => (
                    C::SelfIntersecting,
                    ptr("/vertices", edge_b),
                    format!("edge {edge_a} and edge {edge_b} of the polygon cross or touch"),
                ),
                PolygonError::NonConvex { vertex } => (
                    C::NonConvex,
                    ptr("/vertices", vertex),
                    format!("the polygon is not convex: it turns the other way at vertex {vertex}"),
                ),
            };
            Invalid::one(code, at, msg)
        })?;
        let region = Polytope::from_polygon(&vertices, orientation);
        Cell::build(region, Some(vertices), clearance, limits)
    }

    /// A cell from half-spaces `F y ≤ g` (rows normalized here), in any dimension. Errors point at
    /// `/halfspaces/normals/i`, `/halfspaces/offsets`, or the cell itself (`""`: unbounded, empty).
    pub fn from_halfspaces(
        normals: DMatrix<f64>,
        offsets: DVector<f64>,
        clearance: f64,
        limits: &Limits,
    ) -> Result<Cell, Invalid> {
        let walls = normals.nrows();
        if walls > limits.max_walls_per_cell {
            return Err(Invalid::one(
                C::TooLarge,
                "/halfspaces/normals",
                format!(
                    "{walls} walls exceed the limit of {}",
                    limits.max_walls_per_cell
                ),
            ));
        }
        if offsets.len() != walls {
            return Err(Invalid::one(
                C::DimensionMismatch,
                "/halfspaces/offsets",
                format!("{} offsets for {walls} normals", offsets.len()),
            ));
        }
        if normals.iter().chain(offsets.iter()).any(|v| !v.is_finite()) {
            return Err(Invalid::one(
                C::NonFinite,
                "/halfspaces",
                "a normal or offset is not a finite number",
            ));
        }
        let region = Polytope::from_halfspaces(normals, offsets).map_err(|e| match e {
            PolytopeError::ZeroNormal { wall } => Invalid::one(
                C::ZeroNormal,
                ptr("/halfspaces/normals", wall),
                "a wall normal must not be zero",
            ),
            e => Invalid::one(C::EmptyCell, "/halfspaces", e.to_string()),
        })?;
        match region.is_bounded() {
            Ok(true) => {}
            Ok(false) => {
                return Err(Invalid::one(
                    C::UnboundedCell,
                    "",
                    "the cell is unbounded: its walls do not enclose a region",
                ))
            }
            Err(e) => return Err(analysis_failed(&e)),
        }
        Cell::build(region, None, clearance, limits)
    }

    /// The same cell shrunk by another clearance.
    pub fn with_clearance(&self, clearance: f64, limits: &Limits) -> Result<Cell, Invalid> {
        Cell::build(self.region.clone(), self.polygon.clone(), clearance, limits)
    }

    /// `region` (bounded) shrunk by `clearance`, with the vertices of the shrunk copy.
    fn build(
        region: Polytope,
        polygon: Option<Vec<Vector2<f64>>>,
        clearance: f64,
        limits: &Limits,
    ) -> Result<Cell, Invalid> {
        if !(clearance.is_finite() && clearance >= 0.0) {
            return Err(Invalid::one(
                C::OutOfRange,
                "",
                format!("a cell cannot be shrunk by the clearance {clearance} m"),
            ));
        }
        let d = region.dim();
        let shrunk = region.shrink(clearance);
        let subsets = shrunk.vertex_subsets();
        if subsets > limits.max_vertex_subsets {
            return Err(Invalid::one(
                C::TooLarge,
                "",
                format!(
                    "{} walls in {d} dimensions need {subsets} wall subsets for vertex enumeration, over the limit of {}",
                    shrunk.walls(),
                    limits.max_vertex_subsets
                ),
            ));
        }
        let vertices = match (&polygon, clearance == 0.0) {
            (Some(given), true) => given
                .iter()
                .map(|v| DVector::from_column_slice(v.as_slice()))
                .collect(),
            _ => shrunk
                .vertices(limits.max_vertex_subsets)
                .map_err(|e| analysis_failed(&e))?,
        };
        // A bounded polytope is empty without vertices and flat when they span less than d dimensions.
        if affine_dimension(&vertices, region.scale()) < d {
            // the inscribed radius (one LP) only on this error path, to say how far off the cell is
            let radius = region.chebyshev().map_or(0.0, |(_, r)| r);
            let message = if clearance > 0.0 && radius > RANK_REL * region.scale() {
                format!(
                    "the cell is empty once shrunk by the clearance {clearance} m (its largest inscribed ball has radius {radius:.6} m)"
                )
            } else {
                "the cell is empty or flat: its walls enclose no interior".to_string()
            };
            return Err(Invalid::one(C::EmptyCell, "", message));
        }
        Ok(Cell {
            region,
            shrunk,
            shrunk_vertices: vertices,
            polygon,
            clearance,
        })
    }

    /// `X = {F y ≤ g}`, rows of `F` of unit length.
    pub fn region(&self) -> &Polytope {
        &self.region
    }

    /// `X_r = {F y ≤ g − r}`.
    pub fn shrunk(&self) -> &Polytope {
        &self.shrunk
    }

    /// Every vertex of `X_r`.
    pub fn shrunk_vertices(&self) -> &[DVector<f64>] {
        &self.shrunk_vertices
    }

    /// The 2-D vertex list as given, for cells given by vertices.
    pub fn polygon(&self) -> Option<&[Vector2<f64>]> {
        self.polygon.as_deref()
    }

    /// The same cell in coordinates whose origin is the point `c` (every invariant is kept: a
    /// translation moves walls, vertices and polygon alike).
    pub fn translated(&self, c: &DVector<f64>) -> Cell {
        Cell {
            region: self.region.translated(c),
            shrunk: self.shrunk.translated(c),
            shrunk_vertices: self.shrunk_vertices.iter().map(|v| v - c).collect(),
            polygon: self.polygon.as_ref().map(|p| {
                p.iter()
                    .map(|v| Vector2::new(v.x - c[0], v.y - c[1]))
                    .collect()
            }),
            clearance: self.clearance,
        }
    }

    /// The clearance `r` the cell is shrunk by.
    pub fn clearance(&self) -> f64 {
        self.clearance
    }

    pub fn dim(&self) -> usize {
        self.region.dim()
    }
}

fn analysis_failed(e: &PolytopeError) -> Invalid {
    Invalid::one(
        C::EmptyCell,
        "",
        format!(
            "the cell could not be analysed ({e}); check that its walls enclose a bounded region"
        ),
    )
}

/// The dimension of the affine hull of `points` (0 for none or one point).
fn affine_dimension(points: &[DVector<f64>], scale: f64) -> usize {
    let Some(first) = points.first() else {
        return 0;
    };
    if points.len() == 1 {
        return 0;
    }
    let diffs = DMatrix::from_columns(&points[1..].iter().map(|p| p - first).collect::<Vec<_>>());
    diffs.svd(false, false).rank(RANK_REL * scale)
}
