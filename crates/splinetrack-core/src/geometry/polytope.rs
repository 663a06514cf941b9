//! Bounded convex polytopes `{y : F y ≤ g}` with unit-length rows of `F`, so that `g_i − f_iᵀy` is
//! the distance from `y` to wall `i` (positive inside).

use nalgebra::{DMatrix, DVector, Vector2};

use super::lp::{maximize_linear, LpOutcome};
use super::polygon::Orientation;
use crate::conic::{Affine, ConicProgram, ConicStatus, SolverLimits};

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PolytopeError {
    #[error("wall {wall} has a zero normal")]
    ZeroNormal { wall: usize },
    /// Empty, or with empty interior (flat); `radius` is the largest inscribed ball's radius.
    #[error("the cell is empty or flat (inscribed radius {radius:.3e} m)")]
    Empty { radius: f64 },
    #[error("the cell is unbounded")]
    Unbounded,
    /// Vertex enumeration would try more wall subsets than the budget allows.
    #[error("vertex enumeration needs {subsets} wall subsets, over the budget of {budget}")]
    TooComplex { subsets: u64, budget: u64 },
    #[error("the solver stopped: {0}")]
    Solver(String),
}

/// Invariants: every row of `normals` has unit length; `offsets.len() == normals.nrows()`.
#[derive(Debug, Clone, PartialEq)]
pub struct Polytope {
    normals: DMatrix<f64>,
    offsets: DVector<f64>,
}

impl Polytope {
    /// Normalizes each row `(f_i, g_i)` by `‖f_i‖`.
    pub fn from_halfspaces(
        mut normals: DMatrix<f64>,
        mut offsets: DVector<f64>,
    ) -> Result<Self, PolytopeError> {
        let scale = normals.amax().max(f64::MIN_POSITIVE);
        for i in 0..normals.nrows() {
            let norm = normals.row(i).norm();
            if norm <= crate::tolerance::ZERO_NORMAL_REL * scale || norm == 0.0 {
                return Err(PolytopeError::ZeroNormal { wall: i });
            }
            normals.row_mut(i).unscale_mut(norm);
            offsets[i] /= norm;
        }
        Ok(Polytope { normals, offsets })
    }

    /// The walls of a convex polygon (validated, of the given orientation): wall `k` lies on the
    /// edge from vertex `k` to vertex `k+1`, in the caller's own numbering.
    pub fn from_polygon(vertices: &[Vector2<f64>], orientation: Orientation) -> Self {
        let sign = match orientation {
            Orientation::CounterClockwise => 1.0,
            Orientation::Clockwise => -1.0,
        };
        let n = vertices.len();
        let mut normals = DMatrix::zeros(n, 2);
        let mut offsets = DVector::zeros(n);
        for k in 0..n {
            let (a, b) = (vertices[k], vertices[(k + 1) % n]);
            let e = b - a;
            let out = Vector2::new(e.y, -e.x) * (sign / e.norm());
            normals[(k, 0)] = out.x;
            normals[(k, 1)] = out.y;
            offsets[k] = out.dot(&a);
        }
        Polytope { normals, offsets }
    }

    pub fn dim(&self) -> usize {
        self.normals.ncols()
    }

    pub fn walls(&self) -> usize {
        self.normals.nrows()
    }

    /// `F` (rows of unit length).
    pub fn normals(&self) -> &DMatrix<f64> {
        &self.normals
    }

    /// `g`.
    pub fn offsets(&self) -> &DVector<f64> {
        &self.offsets
    }

    /// `{F y ≤ g − r}`: every wall moved inward by `r`.
    pub fn shrink(&self, r: f64) -> Polytope {
        Polytope {
            normals: self.normals.clone(),
            offsets: self.offsets.add_scalar(-r),
        }
    }

    /// `{F y ≤ g − F c}`: the polytope in coordinates whose origin is the point `c`.
    pub fn translated(&self, c: &DVector<f64>) -> Polytope {
        Polytope {
            normals: self.normals.clone(),
            offsets: &self.offsets - &self.normals * c,
        }
    }

    /// `min_i (g_i − f_iᵀy)`: the distance to the nearest wall's plane, negative outside.
    pub fn min_slack(&self, y: &DVector<f64>) -> f64 {
        (&self.offsets - &self.normals * y).min()
    }

    /// [`Polytope::min_slack`] of a point given as a slice, without allocating (the distance to
    /// the nearest wall's plane, negative outside). The point must be finite: a NaN coordinate
    /// is skipped by the minimum.
    pub fn clearance(&self, y: &[f64]) -> f64 {
        let f = &self.normals;
        (0..f.nrows())
            .map(|i| self.offsets[i] - (0..f.ncols()).map(|j| f[(i, j)] * y[j]).sum::<f64>())
            .fold(f64::INFINITY, f64::min)
    }

    /// Index and value of the smallest slack.
    pub fn min_slack_wall(&self, y: &DVector<f64>) -> (usize, f64) {
        let s = &self.offsets - &self.normals * y;
        s.argmin()
    }

    /// A scale of the data: the largest magnitude of an offset, at least 1.
    pub fn scale(&self) -> f64 {
        self.offsets.amax().max(1.0)
    }

    /// Checks boundedness and returns the centre and radius of the largest inscribed ball.
    /// Errors: `Unbounded`, or `Empty` when the radius is not positive (relative to the scale).
    pub fn chebyshev(&self) -> Result<(DVector<f64>, f64), PolytopeError> {
        self.check_bounded()?;
        let d = self.dim();
        let mut f = DMatrix::zeros(self.walls(), d + 1);
        f.view_mut((0, 0), (self.walls(), d))
            .copy_from(&self.normals);
        f.column_mut(d).fill(1.0);
        let mut c = DVector::zeros(d + 1);
        c[d] = 1.0;
        match maximize_linear(&f, &self.offsets, &c) {
            LpOutcome::Optimal { y, value } => {
                if value <= crate::tolerance::INTERIOR_REL * self.scale() {
                    Err(PolytopeError::Empty {
                        radius: value.max(0.0),
                    })
                } else {
                    Ok((y.rows(0, d).into_owned(), value))
                }
            }
            LpOutcome::Infeasible => Err(PolytopeError::Empty { radius: 0.0 }),
            LpOutcome::Unbounded => Err(PolytopeError::Unbounded),
            LpOutcome::Failed(why) => Err(PolytopeError::Solver(why)),
        }
    }

    /// Whether the polyhedron is bounded (an empty one counts as bounded when its normals
    /// positively span ℝ^d). One small LP.
    pub fn is_bounded(&self) -> Result<bool, PolytopeError> {
        match self.check_bounded() {
            Ok(()) => Ok(true),
            Err(PolytopeError::Unbounded) => Ok(false),
            Err(e) => Err(e),
        }
    }

    /// A polyhedron `{F y ≤ g}` is bounded iff the normals positively span ℝ^d: they have rank `d`
    /// and some strictly positive combination of them vanishes (`Fᵀλ = 0`, `λ ≥ 1`).
    fn check_bounded(&self) -> Result<(), PolytopeError> {
        let (m, d) = (self.walls(), self.dim());
        if m <= d
            || self
                .normals
                .clone()
                .svd(false, false)
                .rank(crate::tolerance::NORMALS_RANK)
                < d
        {
            return Err(PolytopeError::Unbounded);
        }
        let mut p = ConicProgram::default();
        let l0 = p.add_vars(m);
        for i in 0..m {
            p.nonpositive(Affine {
                constant: 1.0,
                terms: vec![(l0 + i, -1.0)],
            });
        }
        for k in 0..d {
            let mut row = Affine::constant(0.0);
            for i in 0..m {
                row.add_term(l0 + i, self.normals[(i, k)]);
            }
            p.zero(row);
        }
        match p.solve(SolverLimits::default()).status {
            ConicStatus::Solved { .. } => Ok(()),
            ConicStatus::Infeasible => Err(PolytopeError::Unbounded),
            ConicStatus::Unbounded => Err(PolytopeError::Solver(
                "unbounded feasibility problem".into(),
            )),
            ConicStatus::Failed(why) => Err(PolytopeError::Solver(why)),
        }
    }

    /// The number of wall subsets vertex enumeration tries: `C(walls, d)`.
    pub fn vertex_subsets(&self) -> u64 {
        binomial(self.walls() as u64, self.dim() as u64)
    }

    /// Every vertex of a bounded polytope with non-empty interior, by trying each subset of `d` walls
    /// (at most `budget` subsets). Vertices closer than 1e-9 of the scale are merged.
    pub fn vertices(&self, budget: u64) -> Result<Vec<DVector<f64>>, PolytopeError> {
        let subsets = self.vertex_subsets();
        if subsets > budget {
            return Err(PolytopeError::TooComplex { subsets, budget });
        }
        let (m, d) = (self.walls(), self.dim());
        let tol = crate::tolerance::POINT_REL * self.scale();
        let mut out: Vec<DVector<f64>> = Vec::new();
        let mut idx: Vec<usize> = (0..d).collect();
        let mut sys = DMatrix::zeros(d, d);
        let mut rhs = DVector::zeros(d);
        loop {
            for (r, &i) in idx.iter().enumerate() {
                sys.row_mut(r).copy_from(&self.normals.row(i));
                rhs[r] = self.offsets[i];
            }
            let lu = sys.clone().lu();
            if let Some(y) = lu.solve(&rhs) {
                // reject near-singular subsets: the solution must satisfy its own walls accurately
                let residual = (&sys * &y - &rhs).amax();
                if residual <= tol
                    && self.min_slack(&y) >= -tol
                    && !out.iter().any(|v| (v - &y).amax() <= tol * 10.0)
                {
                    out.push(y);
                }
            }
            // next combination of d out of m
            let mut k = d;
            loop {
                if k == 0 {
                    return Ok(out);
                }
                k -= 1;
                if idx[k] < m - d + k {
                    idx[k] += 1;
                    for j in k + 1..d {
                        idx[j] = idx[j - 1] + 1;
                    }
                    break;
                }
            }
        }
    }
}

pub use splinetrack_runtime::spline::binomial;

#[cfg(test)]
mod tests {
    use super::*;

    fn rect() -> Polytope {
        Polytope::from_polygon(
            &[
                Vector2::new(0.0, 0.0),
                Vector2::new(4.0, 0.0),
                Vector2::new(4.0, 2.0),
                Vector2::new(0.0, 2.0),
            ],
            Orientation::CounterClockwise,
        )
    }

    #[test]
    fn polygon_walls_are_outward_unit_normals() {
        let p = rect();
        assert!((p.min_slack(&DVector::from_vec(vec![1.0, 0.5])) - 0.5).abs() < 1e-12);
        assert!(p.min_slack(&DVector::from_vec(vec![5.0, 1.0])) < 0.0);
        let (c, r) = p.chebyshev().unwrap();
        assert!((r - 1.0).abs() < 1e-6 && (c[1] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn clockwise_polygons_keep_the_callers_wall_numbering() {
        let cw = [
            Vector2::new(0.0, 0.0),
            Vector2::new(0.0, 2.0),
            Vector2::new(4.0, 2.0),
            Vector2::new(4.0, 0.0),
        ];
        let p = Polytope::from_polygon(&cw, Orientation::Clockwise);
        // wall 1 is the edge (0,2)–(4,2): the top, normal +y
        assert!((p.normals()[(1, 1)] - 1.0).abs() < 1e-15 && (p.offsets()[1] - 2.0).abs() < 1e-15);
        assert!(p.min_slack(&DVector::from_vec(vec![1.0, 0.5])) > 0.0);
    }

    #[test]
    fn vertices_of_a_box_and_of_a_shrunk_box() {
        let mut v = rect().shrink(0.5).vertices(1000).unwrap();
        v.sort_by(|a, b| (a[0], a[1]).partial_cmp(&(b[0], b[1])).unwrap());
        let want = [[0.5, 0.5], [0.5, 1.5], [3.5, 0.5], [3.5, 1.5]];
        assert_eq!(v.len(), 4);
        for (got, w) in v.iter().zip(want) {
            assert!((got[0] - w[0]).abs() < 1e-12 && (got[1] - w[1]).abs() < 1e-12);
        }
        // the unit cube in 3-D, with a redundant wall
        let n = DMatrix::from_row_slice(
            7,
            3,
            &[
                1., 0., 0., -1., 0., 0., 0., 1., 0., 0., -1., 0., 0., 0., 1., 0., 0., -1., 1., 1.,
                1.,
            ],
        );
        let g = DVector::from_vec(vec![1., 0., 1., 0., 1., 0., 10.]);
        let cube = Polytope::from_halfspaces(n, g).unwrap();
        assert_eq!(cube.vertices(1000).unwrap().len(), 8);
        assert_eq!(cube.vertex_subsets(), 35);
        assert!(matches!(
            cube.vertices(10),
            Err(PolytopeError::TooComplex {
                subsets: 35,
                budget: 10
            })
        ));
    }

    #[test]
    fn binomial_saturates() {
        assert_eq!(binomial(256, 2), 32_640);
        assert_eq!(binomial(5, 0), 1);
        assert_eq!(binomial(3, 5), 0);
        assert_eq!(binomial(10_000, 6), u64::MAX);
    }

    #[test]
    fn unbounded_and_empty_cells_are_told_apart() {
        let strip = Polytope::from_halfspaces(
            DMatrix::from_row_slice(2, 2, &[0., 1., 0., -1.]),
            DVector::from_vec(vec![1., 0.]),
        )
        .unwrap();
        assert_eq!(strip.chebyshev(), Err(PolytopeError::Unbounded));
        let wedge = Polytope::from_halfspaces(
            DMatrix::from_row_slice(3, 2, &[-1., 0., 0., -1., 1., -1.]),
            DVector::from_vec(vec![0., 0., 0.]),
        )
        .unwrap();
        assert_eq!(wedge.chebyshev(), Err(PolytopeError::Unbounded));
        let flat = Polytope::from_halfspaces(
            DMatrix::from_row_slice(4, 2, &[1., 0., -1., 0., 0., 1., 0., -1.]),
            DVector::from_vec(vec![1., 0., 0., 0.]),
        )
        .unwrap();
        assert!(matches!(flat.chebyshev(), Err(PolytopeError::Empty { .. })));
        let empty = Polytope::from_halfspaces(
            DMatrix::from_row_slice(4, 2, &[1., 0., -1., 0., 0., 1., 0., -1.]),
            DVector::from_vec(vec![1., -2., 1., 0.]),
        )
        .unwrap();
        assert!(matches!(
            empty.chebyshev(),
            Err(PolytopeError::Empty { .. })
        ));
        assert_eq!(
            Polytope::from_halfspaces(
                DMatrix::from_row_slice(1, 2, &[0., 0.]),
                DVector::from_vec(vec![1.])
            ),
            Err(PolytopeError::ZeroNormal { wall: 0 })
        );
    }
}
