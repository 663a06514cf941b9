//! A cell as the runtime monitors it: the half-spaces `{x : F x ≤ g}` with unit normals, so that
//! `g_i − f_iᵀx` is the distance from `x` to wall `i` (positive inside).
//!
//! The core's `geometry::Polytope` is the same set with the geometry a planner needs (inscribed
//! balls, vertices, boundedness by a linear program), normalized alike; the core hands its cells
//! to the runtime unchanged ([`Halfspaces::from_unit_normals`]).

use nalgebra::{DMatrix, DVector};

use crate::tolerance::{NORMALS_RANK, ZERO_NORMAL_REL};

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
    /// needs them to span it positively, which takes a linear program: the core's
    /// `Polytope::is_bounded`).
    pub fn may_be_bounded(&self) -> bool {
        let d = self.dim();
        self.walls() > d && self.normals.clone().svd(false, false).rank(NORMALS_RANK) == d
    }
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
