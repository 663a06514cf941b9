//! The level-2 and level-3 BLAS routines Clarabel's dense matrices use, as the reference BLAS
//! computes them (the same loop order, so the same rounding for the same inputs up to the order
//! of additions, and the same rules: with `β = 0` the output is not read, with `α = 0` the inputs
//! are not read, `?symv`, `?syrk` and `?syr2k` read and write only the triangle `uplo` names).
//!
//! Matrices are column-major with a leading dimension; vectors have a non-zero increment, and a
//! negative one walks the vector from its end, as in the reference BLAS. An illegal argument
//! returns [`Error::IllegalArgument`] with its 1-based position, which the entry points report
//! the way the reference `xerbla` does.

use crate::{dim, holds, leading, span, vector_span, Error, Real, Trans, Uplo};

/// `?gemm`: `C ← α op(A) op(B) + β C`, with `op(A)` `m × k`, `op(B)` `k × n`, `C` `m × n`.
#[allow(clippy::too_many_arguments)]
pub fn gemm<T: Real>(
    transa: u8,
    transb: u8,
    m: i32,
    n: i32,
    k: i32,
    alpha: T,
    a: &[T],
    lda: i32,
    b: &[T],
    ldb: i32,
    beta: T,
    c: &mut [T],
    ldc: i32,
) -> Result<(), Error> {
    let ta = Trans::parse(transa, 1)?;
    let tb = Trans::parse(transb, 2)?;
    let (m, n, k) = (dim(m, 3)?, dim(n, 4)?, dim(k, 5)?);
    let (rows_a, cols_a) = if ta == Trans::No { (m, k) } else { (k, m) };
    let (rows_b, cols_b) = if tb == Trans::No { (k, n) } else { (n, k) };
    let lda = leading(lda, rows_a, 8)?;
    let ldb = leading(ldb, rows_b, 10)?;
    let ldc = leading(ldc, m, 13)?;
    holds(a, span(rows_a, cols_a, lda), 7)?;
    holds(b, span(rows_b, cols_b, ldb), 9)?;
    holds(c, span(m, n, ldc), 12)?;
    let (zero, one) = (T::zero(), T::one());
    if m == 0 || n == 0 || ((alpha == zero || k == 0) && beta == one) {
        return Ok(());
    }
    for j in 0..n {
        let cj = &mut c[j * ldc..j * ldc + m];
        scale(cj, beta);
        if alpha == zero {
            continue;
        }
        match (ta, tb) {
            (Trans::No, _) => {
                for l in 0..k {
                    let blj = if tb == Trans::No {
                        b[l + j * ldb]
                    } else {
                        b[j + l * ldb]
                    };
                    let temp = alpha * blj;
                    let al = &a[l * lda..l * lda + m];
                    for (ci, &ail) in cj.iter_mut().zip(al) {
                        *ci += temp * ail;
                    }
                }
            }
            (Trans::Yes, _) => {
                for (i, ci) in cj.iter_mut().enumerate() {
                    let mut temp = zero;
                    for l in 0..k {
                        let blj = if tb == Trans::No {
                            b[l + j * ldb]
                        } else {
                            b[j + l * ldb]
                        };
                        temp += a[l + i * lda] * blj;
                    }
                    *ci += alpha * temp;
                }
            }
        }
    }
    Ok(())
}

/// `?gemv`: `y ← α op(A) x + β y`, with `A` `m × n`.
#[allow(clippy::too_many_arguments)]
pub fn gemv<T: Real>(
    trans: u8,
    m: i32,
    n: i32,
    alpha: T,
    a: &[T],
    lda: i32,
    x: &[T],
    incx: i32,
    beta: T,
    y: &mut [T],
    incy: i32,
) -> Result<(), Error> {
    let t = Trans::parse(trans, 1)?;
    let (m, n) = (dim(m, 2)?, dim(n, 3)?);
    let lda = leading(lda, m, 6)?;
    nonzero(incx, 8)?;
    nonzero(incy, 11)?;
    let (lenx, leny) = if t == Trans::No { (n, m) } else { (m, n) };
    holds(a, span(m, n, lda), 5)?;
    holds(x, vector_span(lenx, incx), 7)?;
    holds(y, vector_span(leny, incy), 10)?;
    let (zero, one) = (T::zero(), T::one());
    if m == 0 || n == 0 || (alpha == zero && beta == one) {
        return Ok(());
    }
    let xi = |i: usize| x[index(i, lenx, incx)];
    for i in 0..leny {
        let yi = &mut y[index(i, leny, incy)];
        *yi = if beta == zero { zero } else { beta * *yi };
    }
    if alpha == zero {
        return Ok(());
    }
    if t == Trans::No {
        for j in 0..n {
            let temp = alpha * xi(j);
            for i in 0..m {
                y[index(i, leny, incy)] += temp * a[i + j * lda];
            }
        }
    } else {
        for j in 0..n {
            let mut temp = zero;
            for i in 0..m {
                temp += a[i + j * lda] * xi(i);
            }
            y[index(j, leny, incy)] += alpha * temp;
        }
    }
    Ok(())
}

/// `?symv`: `y ← α A x + β y` for a symmetric `n × n` `A` of which only triangle `uplo` is read.
#[allow(clippy::too_many_arguments)]
pub fn symv<T: Real>(
    uplo: u8,
    n: i32,
    alpha: T,
    a: &[T],
    lda: i32,
    x: &[T],
    incx: i32,
    beta: T,
    y: &mut [T],
    incy: i32,
) -> Result<(), Error> {
    let uplo = Uplo::parse(uplo, 1)?;
    let n = dim(n, 2)?;
    let lda = leading(lda, n, 5)?;
    nonzero(incx, 7)?;
    nonzero(incy, 10)?;
    holds(a, span(n, n, lda), 4)?;
    holds(x, vector_span(n, incx), 6)?;
    holds(y, vector_span(n, incy), 9)?;
    let (zero, one) = (T::zero(), T::one());
    if n == 0 || (alpha == zero && beta == one) {
        return Ok(());
    }
    let xi = |i: usize| x[index(i, n, incx)];
    for i in 0..n {
        let yi = &mut y[index(i, n, incy)];
        *yi = if beta == zero { zero } else { beta * *yi };
    }
    if alpha == zero {
        return Ok(());
    }
    // the reference loops: column j contributes a[i,j] x_j to y_i and a[i,j] x_i to y_j
    for j in 0..n {
        let temp1 = alpha * xi(j);
        let mut temp2 = zero;
        let rows = match uplo {
            Uplo::Upper => 0..j,
            Uplo::Lower => j + 1..n,
        };
        for i in rows {
            y[index(i, n, incy)] += temp1 * a[i + j * lda];
            temp2 += a[i + j * lda] * xi(i);
        }
        y[index(j, n, incy)] += temp1 * a[j + j * lda] + alpha * temp2;
    }
    Ok(())
}

/// `?syrk`: `C ← α A Aᵀ + β C` (`trans = N`, `A` `n × k`) or `C ← α Aᵀ A + β C` (`T`, `A` `k × n`),
/// on triangle `uplo` of the `n × n` `C` only.
#[allow(clippy::too_many_arguments)]
pub fn syrk<T: Real>(
    uplo: u8,
    trans: u8,
    n: i32,
    k: i32,
    alpha: T,
    a: &[T],
    lda: i32,
    beta: T,
    c: &mut [T],
    ldc: i32,
) -> Result<(), Error> {
    let uplo = Uplo::parse(uplo, 1)?;
    let t = Trans::parse(trans, 2)?;
    let (n, k) = (dim(n, 3)?, dim(k, 4)?);
    let (rows_a, cols_a) = if t == Trans::No { (n, k) } else { (k, n) };
    let lda = leading(lda, rows_a, 7)?;
    let ldc = leading(ldc, n, 10)?;
    holds(a, span(rows_a, cols_a, lda), 6)?;
    holds(c, span(n, n, ldc), 9)?;
    let (zero, one) = (T::zero(), T::one());
    if n == 0 || ((alpha == zero || k == 0) && beta == one) {
        return Ok(());
    }
    // op(A) entry (i, l): row i of the n × k factor
    let f = |i: usize, l: usize| {
        if t == Trans::No {
            a[i + l * lda]
        } else {
            a[l + i * lda]
        }
    };
    for j in 0..n {
        for i in triangle(uplo, j, n) {
            let mut temp = zero;
            if alpha != zero {
                for l in 0..k {
                    temp += f(i, l) * f(j, l);
                }
            }
            let cij = &mut c[i + j * ldc];
            *cij = if beta == zero {
                alpha * temp
            } else {
                alpha * temp + beta * *cij
            };
        }
    }
    Ok(())
}

/// `?syr2k`: `C ← α (A Bᵀ + B Aᵀ) + β C` (`trans = N`, `A`, `B` `n × k`) or
/// `C ← α (Aᵀ B + Bᵀ A) + β C` (`T`, `A`, `B` `k × n`), on triangle `uplo` of `C` only.
#[allow(clippy::too_many_arguments)]
pub fn syr2k<T: Real>(
    uplo: u8,
    trans: u8,
    n: i32,
    k: i32,
    alpha: T,
    a: &[T],
    lda: i32,
    b: &[T],
    ldb: i32,
    beta: T,
    c: &mut [T],
    ldc: i32,
) -> Result<(), Error> {
    let uplo = Uplo::parse(uplo, 1)?;
    let t = Trans::parse(trans, 2)?;
    let (n, k) = (dim(n, 3)?, dim(k, 4)?);
    let (rows, cols) = if t == Trans::No { (n, k) } else { (k, n) };
    let lda = leading(lda, rows, 7)?;
    let ldb = leading(ldb, rows, 9)?;
    let ldc = leading(ldc, n, 12)?;
    holds(a, span(rows, cols, lda), 6)?;
    holds(b, span(rows, cols, ldb), 8)?;
    holds(c, span(n, n, ldc), 11)?;
    let (zero, one) = (T::zero(), T::one());
    if n == 0 || ((alpha == zero || k == 0) && beta == one) {
        return Ok(());
    }
    let at = |m: &[T], ld: usize, i: usize, l: usize| {
        if t == Trans::No {
            m[i + l * ld]
        } else {
            m[l + i * ld]
        }
    };
    for j in 0..n {
        for i in triangle(uplo, j, n) {
            let mut temp = zero;
            if alpha != zero {
                for l in 0..k {
                    temp +=
                        at(a, lda, i, l) * at(b, ldb, j, l) + at(b, ldb, i, l) * at(a, lda, j, l);
                }
            }
            let cij = &mut c[i + j * ldc];
            *cij = if beta == zero {
                alpha * temp
            } else {
                alpha * temp + beta * *cij
            };
        }
    }
    Ok(())
}

/// Rows of column `j` in triangle `uplo` of an `n × n` matrix.
fn triangle(uplo: Uplo, j: usize, n: usize) -> std::ops::Range<usize> {
    match uplo {
        Uplo::Upper => 0..j + 1,
        Uplo::Lower => j..n,
    }
}

/// `v ← β v`, with `β = 0` writing zeros without reading `v`.
fn scale<T: Real>(v: &mut [T], beta: T) {
    if beta == T::zero() {
        v.fill(T::zero());
    } else if beta != T::one() {
        v.iter_mut().for_each(|e| *e *= beta);
    }
}

/// An increment: non-zero, else argument `position` is illegal.
fn nonzero(inc: i32, position: i32) -> Result<(), Error> {
    if inc == 0 {
        Err(Error::IllegalArgument(position))
    } else {
        Ok(())
    }
}

/// Where element `i` of a vector of `len` entries with increment `inc` is stored (a negative
/// increment starts from the far end, as in the reference BLAS).
fn index(i: usize, len: usize, inc: i32) -> usize {
    let step = inc.unsigned_abs() as usize;
    if inc > 0 {
        i * step
    } else {
        (len - 1 - i) * step
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{close, padded, padding_untouched, random, unpad, Dense};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// op(M) of a dense test matrix.
    fn op(m: &Dense, t: u8) -> Dense {
        if t == b'N' {
            m.clone()
        } else {
            m.transpose()
        }
    }

    #[test]
    fn gemm_computes_every_transpose_with_strides() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for (ta, tb) in [
            (b'N', b'N'),
            (b'T', b'N'),
            (b'N', b'T'),
            (b'T', b't'),
            (b'c', b'C'),
        ] {
            let (m, n, k) = (3, 4, 5);
            let a = random(&mut rng, if ta == b'N' { (m, k) } else { (k, m) });
            let b = random(&mut rng, if tb == b'N' { (k, n) } else { (n, k) });
            let c0 = random(&mut rng, (m, n));
            // leading dimensions larger than the rows: padding that must not be read or written
            let (pa, lda) = padded(&a, 2, f64::NAN);
            let (pb, ldb) = padded(&b, 1, f64::NAN);
            let (mut pc, ldc) = padded(&c0, 3, -7.0);
            gemm(
                ta, tb, m as i32, n as i32, k as i32, 0.5, &pa, lda, &pb, ldb, -2.0, &mut pc, ldc,
            )
            .expect("legal");
            let want =
                op(&a, ta.to_ascii_uppercase()) * op(&b, tb.to_ascii_uppercase()) * 0.5 - &c0 * 2.0;
            assert!(close(&unpad(&pc, (m, n), ldc), &want, 1e-13));
            assert!(padding_untouched(&pc, (m, n), ldc, -7.0));
        }
    }

    #[test]
    fn gemm_by_hand_and_the_zero_rules() {
        // [1 2; 3 4] [5; 6] = [17; 39]
        let a = [1.0, 3.0, 2.0, 4.0];
        let b = [5.0, 6.0];
        let mut c = [f64::NAN, f64::NAN];
        gemm(b'N', b'N', 2, 1, 2, 1.0, &a, 2, &b, 2, 0.0, &mut c, 2).expect("legal");
        assert_eq!(c, [17.0, 39.0]);
        // α = 0 reads neither A nor B
        let nan = [f64::NAN; 4];
        let mut c = [1.0, 2.0];
        gemm(b'N', b'N', 2, 1, 2, 0.0, &nan, 2, &nan, 2, 3.0, &mut c, 2).expect("legal");
        assert_eq!(c, [3.0, 6.0]);
    }

    #[test]
    fn gemm_refuses_illegal_arguments_by_position() {
        let mut c = [0.0; 4];
        let a = [0.0; 4];
        let call =
            |ta, m, lda, c: &mut [f64]| gemm(ta, b'N', m, 2, 2, 1.0, &a, lda, &a, 2, 0.0, c, 2);
        assert_eq!(call(b'X', 2, 2, &mut c), Err(Error::IllegalArgument(1)));
        assert_eq!(call(b'N', -1, 2, &mut c), Err(Error::IllegalArgument(3)));
        assert_eq!(call(b'N', 2, 1, &mut c), Err(Error::IllegalArgument(8)));
        assert_eq!(
            call(b'N', 2, 2, &mut c[..3]),
            Err(Error::IllegalArgument(12))
        );
    }

    #[test]
    fn gemv_both_transposes_and_negative_increments() {
        // A = [1 2 3; 4 5 6]: the example Clarabel's own test uses
        let a = [1.0, 4.0, 2.0, 5.0, 3.0, 6.0];
        let mut y = [-1.0, -2.0];
        gemv(b'N', 2, 3, 2.0, &a, 2, &[1.0, 2.0, 3.0], 1, 3.0, &mut y, 1).expect("legal");
        assert_eq!(y, [25.0, 58.0]);
        let mut y = [-1.0, -2.0, -3.0];
        gemv(b'T', 2, 3, 2.0, &a, 2, &[1.0, 2.0], 1, 3.0, &mut y, 1).expect("legal");
        assert_eq!(y, [15.0, 18.0, 21.0]);
        // x = (1, 2, 3) stored backwards with stride 2, y = (-1, -2) stored backwards
        let x = [3.0, 0.0, 2.0, 0.0, 1.0];
        let mut y = [-2.0, -1.0];
        gemv(b'N', 2, 3, 2.0, &a, 2, &x, -2, 3.0, &mut y, -1).expect("legal");
        assert_eq!(y, [58.0, 25.0]);
        assert_eq!(
            gemv(b'N', 2, 3, 2.0, &a, 2, &x, 0, 3.0, &mut y, 1),
            Err(Error::IllegalArgument(8))
        );
    }

    #[test]
    fn symv_reads_only_its_triangle() {
        // A = [1 2 4; 2 3 5; 4 5 6]; the other triangle holds NaN
        let nan = f64::NAN;
        let up = [1.0, nan, nan, 2.0, 3.0, nan, 4.0, 5.0, 6.0];
        let lo = [1.0, 2.0, 4.0, nan, 3.0, 5.0, nan, nan, 6.0];
        for (uplo, a) in [(b'U', up), (b'L', lo)] {
            let mut y = [-4.0, -1.0, 3.0];
            symv(uplo, 3, 2.0, &a, 3, &[1.0, -2.0, 3.0], 1, 3.0, &mut y, 1).expect("legal");
            assert_eq!(y, [6.0, 19.0, 33.0]);
        }
    }

    #[test]
    fn syrk_writes_only_its_triangle() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for uplo in [b'U', b'L'] {
            for t in [b'N', b'T'] {
                let (n, k) = (4, 3);
                let a = random(&mut rng, if t == b'N' { (n, k) } else { (k, n) });
                let c0 = random(&mut rng, (n, n));
                let (a_pad, lda) = padded(&a, 1, f64::NAN);
                let (mut c, ldc) = padded(&c0, 2, -7.0);
                syrk(
                    uplo, t, n as i32, k as i32, 2.0, &a_pad, lda, 0.5, &mut c, ldc,
                )
                .expect("legal");
                let f = op(&a, t);
                let want = &f * f.transpose() * 2.0 + &c0 * 0.5;
                let got = unpad(&c, (n, n), ldc);
                for j in 0..n {
                    for i in 0..n {
                        let inside = if uplo == b'U' { i <= j } else { i >= j };
                        let expected = if inside { want[(i, j)] } else { c0[(i, j)] };
                        assert!(
                            (got[(i, j)] - expected).abs() <= 1e-13,
                            "{uplo} {t} ({i},{j})"
                        );
                    }
                }
                assert!(padding_untouched(&c, (n, n), ldc, -7.0));
            }
        }
    }

    #[test]
    fn syr2k_matches_clarabels_example_and_random_products() {
        // Clarabel's test: C = I, A, B 3 × 2, α = 2, β = 1, upper triangle
        let a = [1.0, -4.0, 2.0, -5.0, 3.0, 6.0];
        let b = [4.0, 2.0, -3.0, 5.0, -2.0, -2.0];
        let mut c = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        syr2k(b'U', b'N', 3, 2, 2.0, &a, 3, &b, 3, 1.0, &mut c, 3).expect("legal");
        assert_eq!(c, [-83.0, 0.0, 0.0, 22.0, -55.0, 0.0, 90.0, -4.0, -71.0]);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for uplo in [b'U', b'L'] {
            for t in [b'N', b'T'] {
                let (n, k) = (3, 5);
                let shape = if t == b'N' { (n, k) } else { (k, n) };
                let (a, b) = (random(&mut rng, shape), random(&mut rng, shape));
                let c0 = random(&mut rng, (n, n));
                let mut c = c0.as_slice().to_vec();
                let lda = shape.0 as i32;
                syr2k(
                    uplo,
                    t,
                    n as i32,
                    k as i32,
                    1.5,
                    a.as_slice(),
                    lda,
                    b.as_slice(),
                    lda,
                    0.0,
                    &mut c,
                    3,
                )
                .expect("legal");
                let (fa, fb) = (op(&a, t), op(&b, t));
                let want = (&fa * fb.transpose() + &fb * fa.transpose()) * 1.5;
                for j in 0..n {
                    for i in 0..n {
                        let inside = if uplo == b'U' { i <= j } else { i >= j };
                        let expected = if inside { want[(i, j)] } else { c0[(i, j)] };
                        assert!((c[i + 3 * j] - expected).abs() <= 1e-13);
                    }
                }
            }
        }
    }

    #[test]
    fn single_precision_computes_the_same_products() {
        let a = [1.0f32, 3.0, 2.0, 4.0];
        let mut c = [0.0f32; 4];
        gemm(b'T', b'N', 2, 2, 2, 1.0, &a, 2, &a, 2, 0.0, &mut c, 2).expect("legal");
        assert_eq!(c, [10.0, 14.0, 14.0, 20.0]);
    }
}
