//! Helpers of the tests: dense reference matrices and padded column-major storage.

use nalgebra::DMatrix;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

pub type Dense = DMatrix<f64>;

/// A matrix of the given shape with entries uniform in [−1, 1).
pub fn random(rng: &mut ChaCha8Rng, (rows, cols): (usize, usize)) -> Dense {
    DMatrix::from_fn(rows, cols, |_, _| rng.random_range(-1.0..1.0))
}

/// A random symmetric matrix.
pub fn random_symmetric(rng: &mut ChaCha8Rng, n: usize) -> Dense {
    let m = random(rng, (n, n));
    (&m + m.transpose()) * 0.5
}

/// `m` column-major with `extra` rows of `fill` below each column, and its leading dimension.
pub fn padded(m: &Dense, extra: usize, fill: f64) -> (Vec<f64>, i32) {
    let ld = m.nrows() + extra;
    let mut out = vec![fill; ld * m.ncols()];
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            out[i + j * ld] = m[(i, j)];
        }
    }
    (out, ld as i32)
}

/// The `rows × cols` matrix stored in `s` with leading dimension `ld`.
pub fn unpad(s: &[f64], (rows, cols): (usize, usize), ld: i32) -> Dense {
    DMatrix::from_fn(rows, cols, |i, j| s[i + j * ld as usize])
}

/// Whether the padding rows of `s` still hold `fill`.
pub fn padding_untouched(s: &[f64], (rows, cols): (usize, usize), ld: i32, fill: f64) -> bool {
    let ld = ld as usize;
    (0..cols).all(|j| (rows..ld).all(|i| s[i + j * ld] == fill))
}

/// Whether every entry of `a` is within `tol` of `b`'s.
pub fn close(a: &Dense, b: &Dense, tol: f64) -> bool {
    a.shape() == b.shape() && (a - b).amax() <= tol
}
