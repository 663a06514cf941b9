//! `?potrf` and `?potrs`: the Cholesky factorization of a symmetric positive definite matrix and
//! the solve with its factor, following LAPACK.
//!
//! `?potrf` factors `A = L Lᵀ` (`uplo = L`, `L` written over the lower triangle) or `A = Uᵀ U`
//! (`U`, over the upper triangle), reading and writing only that triangle. It is the unblocked
//! algorithm of LAPACK's `?potf2` (a dot product per entry, column by column); LAPACK's blocked
//! `?potrf` computes the same factor, blocking only pays for matrices far larger than a PSD
//! cone's. When the leading minor of order `k` is not positive definite (its pivot `≤ 0` or NaN),
//! it stops with `info = k`, the pivot left in `A[k, k]`, as LAPACK does.
//!
//! `?potrs` solves `A X = B` for `nrhs` right-hand sides with that factor: two triangular solves.

use crate::{dim, holds, leading, span, Error, Real, Uplo};

/// `?potrf`: the Cholesky factor of the `n × n` matrix `a` (leading dimension `lda`), in place.
pub fn potrf<T: Real>(uplo: u8, n: i32, a: &mut [T], lda: i32) -> Result<(), Error> {
    let uplo = Uplo::parse(uplo, 1)?;
    let n = dim(n, 2)?;
    let lda = leading(lda, n, 4)?;
    holds(a, span(n, n, lda), 3)?;
    // the factor's entry (i, j) of the triangle stored: L[i, j] = a[i + j lda] for i ≥ j (lower),
    // U[j, i] = a[j + i lda] (upper), so that both are read as F[i, j] for i ≥ j
    let at = |i: usize, j: usize| match uplo {
        Uplo::Lower => i + j * lda,
        Uplo::Upper => j + i * lda,
    };
    for j in 0..n {
        let mut ajj = a[at(j, j)];
        for p in 0..j {
            ajj -= a[at(j, p)] * a[at(j, p)];
        }
        if ajj <= T::zero() || ajj.is_nan() {
            a[at(j, j)] = ajj;
            return Err(Error::Failed(j as i32 + 1));
        }
        let ljj = ajj.sqrt();
        a[at(j, j)] = ljj;
        for i in j + 1..n {
            let mut aij = a[at(i, j)];
            for p in 0..j {
                aij -= a[at(i, p)] * a[at(j, p)];
            }
            a[at(i, j)] = aij / ljj;
        }
    }
    Ok(())
}

/// `?potrs`: `B ← A⁻¹ B` for the `n × nrhs` matrix `b`, with `a` holding `?potrf`'s factor.
#[allow(clippy::too_many_arguments)]
pub fn potrs<T: Real>(
    uplo: u8,
    n: i32,
    nrhs: i32,
    a: &[T],
    lda: i32,
    b: &mut [T],
    ldb: i32,
) -> Result<(), Error> {
    let uplo = Uplo::parse(uplo, 1)?;
    let (n, nrhs) = (dim(n, 2)?, dim(nrhs, 3)?);
    let lda = leading(lda, n, 5)?;
    let ldb = leading(ldb, n, 7)?;
    holds(a, span(n, n, lda), 4)?;
    holds(b, span(n, nrhs, ldb), 6)?;
    // F[i, j] (i ≥ j) is L[i, j], or U[j, i]: A = F Fᵀ either way
    let f = |i: usize, j: usize| match uplo {
        Uplo::Lower => a[i + j * lda],
        Uplo::Upper => a[j + i * lda],
    };
    for col in 0..nrhs {
        let x = &mut b[col * ldb..col * ldb + n];
        // F y = b
        for i in 0..n {
            let mut v = x[i];
            for (p, &xp) in x[..i].iter().enumerate() {
                v -= f(i, p) * xp;
            }
            x[i] = v / f(i, i);
        }
        // Fᵀ x = y
        for i in (0..n).rev() {
            let mut v = x[i];
            for (p, &xp) in x.iter().enumerate().skip(i + 1) {
                v -= f(p, i) * xp;
            }
            x[i] = v / f(i, i);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{close, padded, random, unpad, Dense};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn a_factor_by_hand() {
        // [4 2; 2 5] = [2 0; 1 2] [2 1; 0 2]
        let mut a = [4.0, 2.0, f64::NAN, 5.0];
        potrf(b'L', 2, &mut a, 2).expect("positive definite");
        assert_eq!([a[0], a[1], a[3]], [2.0, 1.0, 2.0]);
        assert!(a[2].is_nan(), "the upper triangle is not touched");
        let mut u = [4.0, f64::NAN, 2.0, 5.0];
        potrf(b'U', 2, &mut u, 2).expect("positive definite");
        assert_eq!([u[0], u[2], u[3]], [2.0, 1.0, 2.0]);
        // x = A⁻¹ (8, 9) = (1.375, 1.25)
        let mut b = [8.0, 9.0];
        potrs(b'L', 2, 1, &a, 2, &mut b, 2).expect("legal");
        assert!(
            (b[0] - 1.375).abs() < 1e-15 && (b[1] - 1.25).abs() < 1e-15,
            "{b:?}"
        );
    }

    #[test]
    fn random_factors_reproduce_the_matrix_and_solve_it() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for n in [1, 4, 6, 10] {
            let m = random(&mut rng, (n, n));
            let spd = &m * m.transpose() + Dense::identity(n, n) * 0.1;
            for uplo in [b'L', b'U'] {
                let (mut a, lda) = padded(&spd, 2, 0.0);
                potrf(uplo, n as i32, &mut a, lda).expect("positive definite");
                let full = unpad(&a, (n, n), lda);
                let factor = if uplo == b'L' {
                    full.lower_triangle()
                } else {
                    full.upper_triangle().transpose()
                };
                assert!(
                    close(&(&factor * factor.transpose()), &spd, 1e-12),
                    "L Lᵀ = A"
                );
                let x = random(&mut rng, (n, 3));
                let rhs = &spd * &x;
                let (mut b, ldb) = padded(&rhs, 1, 0.0);
                potrs(uplo, n as i32, 3, &a, lda, &mut b, ldb).expect("legal");
                assert!(close(&unpad(&b, (n, 3), ldb), &x, 1e-9), "A X = B");
            }
        }
    }

    #[test]
    fn a_matrix_that_is_not_positive_definite_reports_its_minor() {
        // the leading 2 × 2 minor of [1 2 0; 2 1 0; 0 0 1] has determinant −3
        let mut a = [1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        assert_eq!(potrf(b'L', 3, &mut a, 3), Err(Error::Failed(2)));
        let mut nan = [f64::NAN];
        assert_eq!(potrf(b'U', 1, &mut nan, 1), Err(Error::Failed(1)));
        assert_eq!(
            potrf(b'X', 1, &mut [1.0], 1),
            Err(Error::IllegalArgument(1))
        );
        assert_eq!(potrf(b'L', 2, &mut a, 1), Err(Error::IllegalArgument(4)));
        assert_eq!(
            potrs(b'L', 2, -1, &a, 2, &mut [0.0; 2], 2),
            Err(Error::IllegalArgument(3))
        );
    }

    #[test]
    fn single_precision_factors() {
        let mut a = [4.0f32, 2.0, 0.0, 5.0];
        potrf(b'L', 2, &mut a, 2).expect("positive definite");
        assert_eq!([a[0], a[1], a[3]], [2.0, 1.0, 2.0]);
    }
}
