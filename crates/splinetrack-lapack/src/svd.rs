//! `?gesdd` and `?gesvd`: the singular value decomposition `A = U Σ Vᵀ` of a real `m × n`
//! matrix, with LAPACK's interface and results.
//!
//! LAPACK computes it by a reduction to bidiagonal form and divide and conquer (`?gesdd`) or the
//! QR iteration (`?gesvd`); here both are nalgebra's `SVD` (Householder bidiagonalization and the
//! implicit-shift QR iteration), which is backward stable as they are: the singular values agree
//! to a few units of rounding of `‖A‖`, the vectors up to sign (and a rotation within the space of
//! a repeated singular value).
//!
//! What follows LAPACK exactly: the `min(m, n)` singular values in `s`, in descending order; with
//! the economy job `S`, the first `min(m, n)` left singular vectors as the columns of `u`
//! (leading dimension `ldu`) and the first `min(m, n)` right ones as the rows of `vt` (`ldvt`);
//! with `N`, neither; `A` (all of them) for a square matrix, which is the same as `S`; a workspace
//! query (`lwork = -1`) writes the size this implementation needs (1: it works in its own
//! memory) to `work[0]`; the `info` codes of illegal arguments are LAPACK's. `a` is not modified
//! (LAPACK destroys it; no caller may read it afterwards).
//!
//! Not implemented, refused with the `info` of the job argument: the job `O` (vectors written
//! over `a`) and `A` for a matrix that is not square (the full `m × m` or `n × n` bases). Clarabel
//! asks for `S` on square matrices.
//!
//! A matrix with a NaN or an infinity gives NaN singular values and vectors with `info = 0`, as
//! LAPACK's propagation does. Should the iteration not converge (within `100 min(m, n)` QR steps),
//! the routine stops with `info = min(m, n)`, LAPACK's code for that.

use nalgebra::{DMatrix, SVD};

use crate::{dim, holds, leading, span, Error, Real};

/// Which singular vectors a job asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Vectors {
    None,
    Thin,
}

/// A job letter at `position`: `N`, `S`, or `A` when the matrix is square.
fn job(c: u8, square: bool, position: i32) -> Result<Vectors, Error> {
    match c {
        b'N' | b'n' => Ok(Vectors::None),
        b'S' | b's' => Ok(Vectors::Thin),
        b'A' | b'a' if square => Ok(Vectors::Thin),
        _ => Err(Error::IllegalArgument(position)),
    }
}

/// `?gesdd`: `jobz` for both `U` and `Vᵀ` (positions as LAPACK's: `jobz` 1, `m` 2, `n` 3, `lda`
/// 5, `ldu` 8, `ldvt` 10, `lwork` 12). `iwork` is accepted and not used.
#[allow(clippy::too_many_arguments)]
pub fn gesdd<T: Real>(
    jobz: u8,
    m: i32,
    n: i32,
    a: &[T],
    lda: i32,
    s: &mut [T],
    u: &mut [T],
    ldu: i32,
    vt: &mut [T],
    ldvt: i32,
    work: &mut [T],
    lwork: i32,
) -> Result<(), Error> {
    let square = m == n;
    let jobz = job(jobz, square, 1)?;
    let positions = Positions {
        m: 2,
        n: 3,
        a: 4,
        lda: 5,
        s: 6,
        u: 7,
        ldu: 8,
        vt: 9,
        ldvt: 10,
        work: 11,
        lwork: 12,
    };
    compute(
        jobz, jobz, m, n, a, lda, s, u, ldu, vt, ldvt, work, lwork, positions,
    )
}

/// `?gesvd`: `jobu` for `U`, `jobvt` for `Vᵀ` (positions: 1, 2, `m` 3, `n` 4, `lda` 6, `ldu` 9,
/// `ldvt` 11, `lwork` 13).
#[allow(clippy::too_many_arguments)]
pub fn gesvd<T: Real>(
    jobu: u8,
    jobvt: u8,
    m: i32,
    n: i32,
    a: &[T],
    lda: i32,
    s: &mut [T],
    u: &mut [T],
    ldu: i32,
    vt: &mut [T],
    ldvt: i32,
    work: &mut [T],
    lwork: i32,
) -> Result<(), Error> {
    let square = m == n;
    let ju = job(jobu, square, 1)?;
    let jv = job(jobvt, square, 2)?;
    let positions = Positions {
        m: 3,
        n: 4,
        a: 5,
        lda: 6,
        s: 7,
        u: 8,
        ldu: 9,
        vt: 10,
        ldvt: 11,
        work: 12,
        lwork: 13,
    };
    compute(
        ju, jv, m, n, a, lda, s, u, ldu, vt, ldvt, work, lwork, positions,
    )
}

/// The 1-based positions of the shared arguments in one routine's argument list.
struct Positions {
    m: i32,
    n: i32,
    a: i32,
    lda: i32,
    s: i32,
    u: i32,
    ldu: i32,
    vt: i32,
    ldvt: i32,
    work: i32,
    lwork: i32,
}

#[allow(clippy::too_many_arguments)]
fn compute<T: Real>(
    ju: Vectors,
    jv: Vectors,
    m: i32,
    n: i32,
    a: &[T],
    lda: i32,
    s: &mut [T],
    u: &mut [T],
    ldu: i32,
    vt: &mut [T],
    ldvt: i32,
    work: &mut [T],
    lwork: i32,
    at: Positions,
) -> Result<(), Error> {
    let (m, n) = (dim(m, at.m)?, dim(n, at.n)?);
    let k = m.min(n);
    let lda = leading(lda, m, at.lda)?;
    let ldu = leading(ldu, if ju == Vectors::Thin { m } else { 1 }, at.ldu)?;
    let ldvt = leading(ldvt, if jv == Vectors::Thin { k } else { 1 }, at.ldvt)?;
    if lwork == -1 {
        holds(work, 1, at.work)?;
        work[0] = T::one();
        return Ok(());
    }
    if lwork < 1 {
        return Err(Error::IllegalArgument(at.lwork));
    }
    holds(a, span(m, n, lda), at.a)?;
    holds(s, k, at.s)?;
    if ju == Vectors::Thin {
        holds(u, span(m, k, ldu), at.u)?;
    }
    if jv == Vectors::Thin {
        holds(vt, span(k, n, ldvt), at.vt)?;
    }
    if k == 0 {
        return Ok(());
    }
    let matrix = DMatrix::from_fn(m, n, |i, j| a[i + j * lda]);
    if matrix.iter().any(|v| !v.is_finite()) {
        s[..k].fill(T::nan());
        if ju == Vectors::Thin {
            (0..k).for_each(|j| u[j * ldu..j * ldu + m].fill(T::nan()));
        }
        if jv == Vectors::Thin {
            (0..n).for_each(|j| vt[j * ldvt..j * ldvt + k].fill(T::nan()));
        }
        return Ok(());
    }
    let eps = T::default_epsilon() * nalgebra::convert(5.0);
    let Some(svd) = SVD::try_new_unordered(
        matrix,
        ju == Vectors::Thin,
        jv == Vectors::Thin,
        eps,
        100 * k,
    ) else {
        return Err(Error::Failed(k as i32));
    };
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by(|&p, &q| svd.singular_values[q].total_cmp(&svd.singular_values[p]));
    for (c, &p) in order.iter().enumerate() {
        s[c] = svd.singular_values[p];
        if let Some(uu) = &svd.u {
            for i in 0..m {
                u[i + c * ldu] = uu[(i, p)];
            }
        }
        if let Some(v_t) = &svd.v_t {
            for j in 0..n {
                vt[c + j * ldvt] = v_t[(p, j)];
            }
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

    /// A query then the computation, as Clarabel calls `?gesdd`.
    fn thin(a: &Dense, routine: &str) -> (Vec<f64>, Dense, Dense) {
        let (m, n) = a.shape();
        let k = m.min(n);
        let (sa, lda) = padded(a, 2, f64::NAN);
        let (mut s, mut u, mut vt) = (vec![0.0; k], vec![-3.0; (m + 1) * k], vec![0.0; k * n]);
        let (ldu, ldvt) = (m as i32 + 1, k as i32);
        let mut work = vec![0.0];
        let (m, n) = (m as i32, n as i32);
        let mut call = |work: &mut [f64], lwork| {
            if routine == "gesdd" {
                gesdd(
                    b'S', m, n, &sa, lda, &mut s, &mut u, ldu, &mut vt, ldvt, work, lwork,
                )
            } else {
                gesvd(
                    b'S', b'S', m, n, &sa, lda, &mut s, &mut u, ldu, &mut vt, ldvt, work, lwork,
                )
            }
        };
        call(&mut work, -1).expect("query");
        let lwork = work[0] as usize;
        work.resize(lwork, 0.0);
        call(&mut work, lwork as i32).expect("computed");
        let (m, n) = (m as usize, n as usize);
        assert!(
            (0..k).all(|j| u[m + j * (m + 1)] == -3.0),
            "the padding of U is untouched"
        );
        (s, unpad(&u, (m, k), ldu), unpad(&vt, (k, n), ldvt))
    }

    #[test]
    fn a_decomposition_by_hand() {
        // [3 0; 4 5] has singular values √45 and √5 (σ₁σ₂ = |det| = 15, σ₁² + σ₂² = 50)
        let a = Dense::from_row_slice(2, 2, &[3.0, 0.0, 4.0, 5.0]);
        for routine in ["gesdd", "gesvd"] {
            let (s, _, _) = thin(&a, routine);
            assert!((s[0] - 45f64.sqrt()).abs() < 1e-14 && (s[1] - 5f64.sqrt()).abs() < 1e-14);
        }
    }

    #[test]
    fn random_matrices_satisfy_the_defining_identities() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for (m, n) in [(1, 1), (4, 4), (6, 6), (10, 10), (2, 5), (7, 3)] {
            let a = random(&mut rng, (m, n));
            for routine in ["gesdd", "gesvd"] {
                let (s, u, vt) = thin(&a, routine);
                let k = m.min(n);
                assert!(
                    s.windows(2).all(|p| p[0] >= p[1]) && s[k - 1] >= 0.0,
                    "descending"
                );
                let sigma = Dense::from_diagonal(&nalgebra::DVector::from_vec(s));
                assert!(close(&(&u * sigma * &vt), &a, 1e-12), "U Σ Vᵀ = A");
                assert!(
                    close(&(u.transpose() * &u), &Dense::identity(k, k), 1e-12),
                    "UᵀU = I"
                );
                assert!(
                    close(&(&vt * vt.transpose()), &Dense::identity(k, k), 1e-12),
                    "VᵀV = I"
                );
            }
        }
    }

    #[test]
    fn singular_values_alone_and_refusals() {
        let a = [1.0, 0.0, 0.0, -2.0];
        let mut s = [0.0; 2];
        let mut work = [0.0];
        gesdd(
            b'N',
            2,
            2,
            &a,
            2,
            &mut s,
            &mut [],
            1,
            &mut [],
            1,
            &mut work,
            1,
        )
        .expect("computed");
        assert_eq!(s, [2.0, 1.0]);
        let refuse = |jobz, m, n| {
            gesdd(
                jobz,
                m,
                n,
                &[0.0; 6],
                3,
                &mut [0.0; 2],
                &mut [0.0; 9],
                3,
                &mut [0.0; 6],
                3,
                &mut [0.0],
                1,
            )
        };
        assert_eq!(refuse(b'O', 2, 2), Err(Error::IllegalArgument(1)));
        assert_eq!(refuse(b'A', 3, 2), Err(Error::IllegalArgument(1)));
        assert_eq!(refuse(b'S', 3, -2), Err(Error::IllegalArgument(3)));
        assert_eq!(
            gesvd(
                b'S',
                b'O',
                2,
                2,
                &a,
                2,
                &mut s,
                &mut [0.0; 4],
                2,
                &mut [0.0; 4],
                2,
                &mut work,
                1
            ),
            Err(Error::IllegalArgument(2))
        );
        assert_eq!(
            gesdd(
                b'S',
                2,
                2,
                &a,
                2,
                &mut s,
                &mut [0.0; 4],
                1,
                &mut [0.0; 4],
                2,
                &mut work,
                1
            ),
            Err(Error::IllegalArgument(8))
        );
    }

    #[test]
    fn nan_in_nan_out() {
        let a = [f64::NAN, 0.0, 0.0, 1.0];
        let mut s = [0.0; 2];
        gesdd(
            b'N',
            2,
            2,
            &a,
            2,
            &mut s,
            &mut [],
            1,
            &mut [],
            1,
            &mut [0.0],
            1,
        )
        .expect("propagated");
        assert!(s.iter().all(|v| v.is_nan()));
    }

    #[test]
    fn single_precision_singular_values() {
        let a = [3.0f32, 4.0, 0.0, 5.0];
        let mut s = [0.0f32; 2];
        gesdd(
            b'N',
            2,
            2,
            &a,
            2,
            &mut s,
            &mut [],
            1,
            &mut [],
            1,
            &mut [0.0],
            1,
        )
        .expect("computed");
        assert!((s[0] - 45f32.sqrt()).abs() < 1e-5 && (s[1] - 5f32.sqrt()).abs() < 1e-5);
    }
}
