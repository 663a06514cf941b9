//! A cell as the runtime monitors it: the half-spaces `{x : F x ≤ g}` with unit normals, so that
//! `g_i − f_iᵀx` is the distance from `x` to wall `i` (positive inside).
//!
//! The core's `geometry::Polytope` is the same set with the geometry a planner needs (inscribed
//! balls, vertices, boundedness by a linear program), normalized alike; the core hands its cells
//! to the runtime unchanged ([`Halfspaces::from_unit_normals`]).

use nalgebra::{DMatrix, DVector};

use crate::spline::binomial;
use crate::tolerance::{NORMALS_RANK, UNBOUNDED_REL, ZERO_NORMAL_REL};

/// Invariants: every row of `normals` has unit length (to `10⁻¹²`), `offsets` has one entry per
/// row, and every number is finite.
#[derive(Debug, Clone, PartialEq)]
pub struct Halfspaces {
    normals: DMatrix<f64>,
    offsets: DVector<f64>,
}

/// Why walls do not make [`Halfspaces`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HalfspacesError {
    #[error("wall {wall} has a zero normal")]
    ZeroNormal { wall: usize },
    #[error("wall {wall}'s normal does not have unit length")]
    NotUnit { wall: usize },
    #[error("{normals} normals and {offsets} offsets: one offset per normal")]
    Mismatch { normals: usize, offsets: usize },
    #[error("the walls are not finite")]
    NonFinite,
}

impl Halfspaces {
    /// Normalizes each wall `(f_i, g_i)` by `‖f_i‖`.
    pub fn new(
        mut normals: DMatrix<f64>,
        mut offsets: DVector<f64>,
    ) -> Result<Self, HalfspacesError> {
        check_shape(&normals, &offsets)?;
        let scale = normals.amax().max(f64::MIN_POSITIVE);
        for i in 0..normals.nrows() {
            let norm = normals.row(i).norm();
            if norm <= ZERO_NORMAL_REL * scale || norm == 0.0 {
                return Err(HalfspacesError::ZeroNormal { wall: i });
            }
            normals.row_mut(i).unscale_mut(norm);
            offsets[i] /= norm;
        }
        Ok(Halfspaces { normals, offsets })
    }

    /// Walls whose normals already have unit length (to `10⁻¹²`), kept as they are, bit for bit:
    /// the cells of the core's polytopes.
    pub fn from_unit_normals(
        normals: DMatrix<f64>,
        offsets: DVector<f64>,
    ) -> Result<Self, HalfspacesError> {
        check_shape(&normals, &offsets)?;
        if let Some(wall) =
            (0..normals.nrows()).find(|&i| (normals.row(i).norm() - 1.0).abs() > 1e-12)
        {
            return Err(HalfspacesError::NotUnit { wall });
        }
        Ok(Halfspaces { normals, offsets })
    }

    /// `F` and `g`.
    pub fn into_parts(self) -> (DMatrix<f64>, DVector<f64>) {
        (self.normals, self.offsets)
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

    /// `min_i (g_i − f_iᵀy)`: the distance to the nearest wall's plane, negative outside, without
    /// allocating. The point must be finite: a NaN coordinate is skipped by the minimum.
    pub fn clearance(&self, y: &[f64]) -> f64 {
        let f = &self.normals;
        (0..f.nrows())
            .map(|i| self.offsets[i] - (0..f.ncols()).map(|j| f[(i, j)] * y[j]).sum::<f64>())
            .fold(f64::INFINITY, f64::min)
    }

    /// At least `d + 1` walls whose normals span ℝ^d: what a bounded cell needs (bounded also
    /// needs them to span it positively: [`Halfspaces::is_bounded`]).
    pub fn may_be_bounded(&self) -> bool {
        let d = self.dim();
        self.walls() > d && self.normals.clone().svd(false, false).rank(NORMALS_RANK) == d
    }

    /// The sets of `d − 1` walls [`Halfspaces::is_bounded`] tries: `C(walls, d − 1)`.
    pub fn boundedness_sets(&self) -> u64 {
        binomial(self.walls() as u64, self.dim().saturating_sub(1) as u64)
    }

    /// Whether the cell (with an interior) is bounded: its normals span ℝ^d positively, so that
    /// no direction `y ≠ 0` has `F y ≤ 0`. When the normals span ℝ^d ([`Self::may_be_bounded`])
    /// the cone `{y : F y ≤ 0}` is pointed, and when it is more than `{0}` it has an extreme ray,
    /// on `d − 1` linearly independent walls. So each set of `d − 1` walls is tried: its one
    /// direction (the generalized cross product of their normals), both ways. A direction within
    /// [`UNBOUNDED_REL`] of the cone counts as in it: the check fails closed. Exact, without a
    /// linear program, in [`Self::boundedness_sets`] small determinants.
    pub fn is_bounded(&self) -> bool {
        let (f, d) = (&self.normals, self.dim());
        if d == 0 || !self.may_be_bounded() {
            return false;
        }
        let mut set: Vec<usize> = (0..d - 1).collect();
        loop {
            let y = cross(f, &set);
            let norm = y.norm();
            if norm > NORMALS_RANK {
                let fy = f * (y / norm);
                if fy.max() <= UNBOUNDED_REL || fy.min() >= -UNBOUNDED_REL {
                    return false;
                }
            }
            if !next_set(&mut set, self.walls()) {
                return true;
            }
        }
    }
}

/// The direction orthogonal to the normals of the walls `set` (`d − 1` of them): the generalized
/// cross product, `y_j = (−1)^j det(F_set without column j)`; zero when they are dependent.
fn cross(f: &DMatrix<f64>, set: &[usize]) -> DVector<f64> {
    let d = f.ncols();
    DVector::from_fn(d, |j, _| {
        let minor = DMatrix::from_fn(d - 1, d - 1, |r, c| {
            f[(set[r], if c < j { c } else { c + 1 })]
        });
        let det = if d == 1 { 1.0 } else { minor.determinant() };
        if j % 2 == 0 {
            det
        } else {
            -det
        }
    })
}

/// The next set of `set.len()` of `0..n` in lexicographic order; false after the last.
fn next_set(set: &mut [usize], n: usize) -> bool {
    let k = set.len();
    for i in (0..k).rev() {
        if set[i] < n - k + i {
            set[i] += 1;
            for j in i + 1..k {
                set[j] = set[j - 1] + 1;
            }
            return true;
        }
    }
    false
}

fn check_shape(normals: &DMatrix<f64>, offsets: &DVector<f64>) -> Result<(), HalfspacesError> {
    if normals.nrows() != offsets.len() {
        return Err(HalfspacesError::Mismatch {
            normals: normals.nrows(),
            offsets: offsets.len(),
        });
    }
    if normals.iter().chain(offsets.iter()).any(|v| !v.is_finite()) {
        return Err(HalfspacesError::NonFinite);
    }
    Ok(())
}
