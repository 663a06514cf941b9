//! The control law of one cell (method §3): `u = K_y x + K_0 p + K_1 v`.

use nalgebra::DMatrix;

/// The gains of one cell's controller, `[K_y K_0 K_1]` (`m × 3d`): `u = K_y x + K_0 p + K_1 v` with
/// `x` the measured position, `p` the reference position and `v` the reference velocity in use
/// (`s · p′(τ)` when the clock runs at rate `s`). The higher gains `K_q`, `q ≥ 2`, of the
/// controller's general form are zero for every certified controller (method §3's theorem), so
/// the law needs no higher derivative of the reference.
///
/// This is the one implementation of the control law in the code base: the runtime's tracker
/// computes commands with it, and the simulator's exact closed loop is built from its matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct Law {
    k: DMatrix<f64>,
    /// The same numbers row after row, for the command.
    rows: Vec<f64>,
}

/// A gain matrix of the wrong shape, or a gain with non-zero `K_q` for some `q ≥ 2`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct LawError(pub String);

impl Law {
    /// The law of `K_y`, `K_0`, `K_1`, each `m × d` with `m, d ≥ 1`.
    pub fn new(k_y: DMatrix<f64>, k_0: DMatrix<f64>, k_1: DMatrix<f64>) -> Result<Law, LawError> {
        let shape = k_y.shape();
        if shape.0 == 0 || shape.1 == 0 || k_0.shape() != shape || k_1.shape() != shape {
            return Err(LawError(format!(
                "K_y, K_0 and K_1 must all be m × d with m, d ≥ 1 (they are {:?}, {:?} and {:?})",
                k_y.shape(),
                k_0.shape(),
                k_1.shape()
            )));
        }
        let (m, d) = shape;
        let mut k = DMatrix::zeros(m, 3 * d);
        k.view_mut((0, 0), (m, d)).copy_from(&k_y);
        k.view_mut((0, d), (m, d)).copy_from(&k_0);
        k.view_mut((0, 2 * d), (m, d)).copy_from(&k_1);
        let rows = k.transpose().as_slice().to_vec();
        Ok(Law { k, rows })
    }

    /// Inputs `m`.
    #[inline]
    pub fn inputs(&self) -> usize {
        self.k.nrows()
    }

    /// Position dimension `d`.
    #[inline]
    pub fn dim(&self) -> usize {
        self.k.ncols() / 3
    }

    /// `K_y`, `m × d`.
    pub fn k_y(&self) -> DMatrix<f64> {
        self.block(0)
    }

    /// `K_0`, `m × d`.
    pub fn k_0(&self) -> DMatrix<f64> {
        self.block(1)
    }

    /// `K_1`, `m × d`.
    pub fn k_1(&self) -> DMatrix<f64> {
        self.block(2)
    }

    fn block(&self, i: usize) -> DMatrix<f64> {
        let (m, d) = (self.inputs(), self.dim());
        self.k.view((0, i * d), (m, d)).into_owned()
    }

    /// `[K_y K_0 K_1]`, `m × 3d`.
    pub fn matrix(&self) -> &DMatrix<f64> {
        &self.k
    }

    /// `u = K_y x + K_0 p + K_1 v` into `u`. Slices of lengths `d`, `d`, `d`, `m`; no allocation.
    ///
    /// # Panics
    /// On slices of other lengths (the tracker checks them before it calls).
    #[inline]
    pub fn command(&self, x: &[f64], p: &[f64], v: &[f64], u: &mut [f64]) {
        let d = self.dim();
        assert!(x.len() == d && p.len() == d && v.len() == d && u.len() == self.inputs());
        // the columns in order: K_y x, then K_0 p, then K_1 v (the C export sums alike)
        match d {
            2 => command_fixed::<2, 6>(&self.rows, x, p, v, u),
            3 => command_fixed::<3, 9>(&self.rows, x, p, v, u),
            _ => {
                for (uj, row) in u.iter_mut().zip(self.rows.chunks_exact(3 * d)) {
                    let (k_y, rest) = row.split_at(d);
                    let (k_0, k_1) = rest.split_at(d);
                    *uj = dot(dot(dot(0.0, k_y, x), k_0, p), k_1, v);
                }
            }
        }
    }
}

/// `acc + k · y`, summed in order.
#[inline]
fn dot(acc: f64, k: &[f64], y: &[f64]) -> f64 {
    k.iter().zip(y).fold(acc, |a, (k, y)| a + k * y)
}

/// [`Law::command`] for a dimension known to the compiler (`W = 3 D`): the same sums.
#[inline]
fn command_fixed<const D: usize, const W: usize>(
    rows: &[f64],
    x: &[f64],
    p: &[f64],
    v: &[f64],
    u: &mut [f64],
) {
    for (uj, row) in u.iter_mut().zip(rows.chunks_exact(W)) {
        let (k_y, rest) = row.split_at(D);
        let (k_0, k_1) = rest.split_at(D);
        *uj = dot(dot(dot(0.0, k_y, &x[..D]), k_0, &p[..D]), k_1, &v[..D]);
    }
}
