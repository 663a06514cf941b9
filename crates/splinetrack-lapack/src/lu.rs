//! `?gesv`: the solution of `A X = B` for a general square `A` by LU factorization with partial
//! pivoting, following LAPACK.
//!
//! The factorization is LAPACK's unblocked `?getf2`: in column `j` the entry of largest magnitude
//! at or below the diagonal (the first such, as `i?amax` picks) becomes the pivot, its row is
//! swapped with row `j` across the whole matrix, and `ipiv[j]` records it (1-based). On return `a`
//! holds `L` (unit diagonal, not stored) and `U`; `b` holds `X`. A zero pivot at column `k` stops
//! the solve with `info = k`, after the factorization is complete, as LAPACK does.
//!
//! Clarabel wraps `?gesv` (`LuSolver`) but no solver path of 0.11 calls it; it is here because
//! Clarabel's object code names its symbol.

use crate::{dim, holds, leading, span, Error, Real};

/// `?gesv`: `B ← A⁻¹ B`, `A` `n × n` overwritten by its LU factors, `ipiv` the row swaps.
#[allow(clippy::too_many_arguments)]
pub fn gesv<T: Real>(
    n: i32,
    nrhs: i32,
    a: &mut [T],
    lda: i32,
    ipiv: &mut [i32],
    b: &mut [T],
    ldb: i32,
) -> Result<(), Error> {
    let (n, nrhs) = (dim(n, 1)?, dim(nrhs, 2)?);
    let lda = leading(lda, n, 4)?;
    let ldb = leading(ldb, n, 7)?;
    holds(a, span(n, n, lda), 3)?;
    holds(ipiv, n, 5)?;
    holds(b, span(n, nrhs, ldb), 6)?;
    let mut singular = 0;
    for j in 0..n {
        let mut p = j;
        for i in j + 1..n {
            if a[i + j * lda].abs() > a[p + j * lda].abs() {
                p = i;
            }
        }
        ipiv[j] = p as i32 + 1;
        let pivot = a[p + j * lda];
        if pivot != T::zero() {
            if p != j {
                for c in 0..n {
                    a.swap(j + c * lda, p + c * lda);
                }
            }
            for i in j + 1..n {
                a[i + j * lda] /= pivot;
            }
        } else if singular == 0 {
            singular = j + 1;
        }
        for c in j + 1..n {
            let ajc = a[j + c * lda];
            if ajc != T::zero() {
                for i in j + 1..n {
                    let lij = a[i + j * lda];
                    a[i + c * lda] -= lij * ajc;
                }
            }
        }
    }
    if singular > 0 {
        return Err(Error::Failed(singular as i32));
    }
    for col in 0..nrhs {
        let x = &mut b[col * ldb..col * ldb + n];
        for (j, &p) in ipiv.iter().enumerate().take(n) {
            x.swap(j, p as usize - 1);
        }
        // L y = P b (unit diagonal)
        for i in 0..n {
            let mut v = x[i];
            for p in 0..i {
                v -= a[i + p * lda] * x[p];
            }
            x[i] = v;
        }
        // U x = y
        for i in (0..n).rev() {
            let mut v = x[i];
            for p in i + 1..n {
                v -= a[i + p * lda] * x[p];
            }
            x[i] = v / a[i + i * lda];
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{close, padded, random, unpad};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn clarabels_example_solves_exactly() {
        // A = [3 2 4; 2 0 2; 4 2 3], B = [-5 13; -2 4; -2 9], X = [1 -1; 0 2; -2 3]
        let mut a = [3.0, 2.0, 4.0, 2.0, 0.0, 2.0, 4.0, 2.0, 3.0];
        let mut b = [-5.0f64, -2.0, -2.0, 13.0, 4.0, 9.0];
        let mut ipiv = [0; 3];
        gesv(3, 2, &mut a, 3, &mut ipiv, &mut b, 3).expect("regular");
        let want = [1.0f64, 0.0, -2.0, -1.0, 2.0, 3.0];
        assert!(
            b.iter().zip(want).all(|(x, w)| (x - w).abs() < 1e-14),
            "{b:?}"
        );
        // column 0's largest entry is 4, in row 3
        assert_eq!(ipiv[0], 3);
    }

    #[test]
    fn random_systems_solve() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for n in [1, 2, 5, 9] {
            let m = random(&mut rng, (n, n));
            let x = random(&mut rng, (n, 2));
            let rhs = &m * &x;
            let (mut a, lda) = padded(&m, 1, 0.0);
            let (mut b, ldb) = padded(&rhs, 2, 0.0);
            let mut ipiv = vec![0; n];
            gesv(n as i32, 2, &mut a, lda, &mut ipiv, &mut b, ldb).expect("regular");
            assert!(close(&unpad(&b, (n, 2), ldb), &x, 1e-9));
        }
    }

    #[test]
    fn a_singular_matrix_reports_its_zero_pivot() {
        let mut a = [1.0, 2.0, 2.0, 4.0];
        let mut b = [1.0, 1.0];
        assert_eq!(
            gesv(2, 1, &mut a, 2, &mut [0; 2], &mut b, 2),
            Err(Error::Failed(2))
        );
        assert_eq!(b, [1.0, 1.0], "no solve after a zero pivot");
        assert_eq!(
            gesv(2, 1, &mut a, 2, &mut [0; 1], &mut b, 2),
            Err(Error::IllegalArgument(5))
        );
    }
}
