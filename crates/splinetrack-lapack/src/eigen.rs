//! `?syevr`: every eigenvalue, and optionally the eigenvectors, of a real symmetric matrix, with
//! LAPACK's interface and results.
//!
//! LAPACK computes them by a reduction to tridiagonal form and the MRRR algorithm; here
//! nalgebra's `SymmetricEigen` does it (Householder tridiagonalization and the implicit symmetric
//! QR algorithm with Wilkinson shifts, on the matrix scaled by its largest entry). Both are
//! backward stable, so the eigenvalues agree to a few units of rounding of `‖A‖`; eigenvectors
//! agree up to sign (and, for a repeated eigenvalue, up to a rotation within its eigenspace, as
//! LAPACK itself promises nothing more).
//!
//! What follows LAPACK exactly: only triangle `uplo` of `A` is read; the eigenvalues are returned
//! in ascending order in `w[..n]`, with `m = n`; with `jobz = V` the orthonormal eigenvectors are
//! the columns of `z` (leading dimension `ldz`), in the same order, and `isuppz` gives each one's
//! support as `1..=n` (the whole vector, which is always a correct support); a workspace query
//! (`lwork = -1` or `liwork = -1`) writes LAPACK's minimal sizes, `26 n` and `10 n`, to `work[0]`
//! and `iwork[0]` and computes nothing; the `info` codes of illegal arguments are LAPACK's.
//! `abstol` is accepted and ignored (LAPACK uses it only as a floor on the accuracy asked for).
//!
//! Not implemented, refused with `info = -2`: `range = V` or `I` (the eigenvalues in an interval
//! or of given indices). Clarabel always asks for all of them (`range = A`).
//!
//! A matrix with a NaN or an infinity gives NaN eigenvalues (and eigenvectors) with `info = 0`,
//! as LAPACK's propagation of NaN does, rather than running the iteration on it. Should the
//! iteration not converge within `100 n` QR steps (LAPACK's `?steqr` allows `30 n`; the shifted
//! iteration takes about two per eigenvalue), the routine stops with `info = n`, LAPACK's code for
//! an internal failure, rather than loop.

use nalgebra::{DMatrix, SymmetricEigen};

use crate::{dim, holds, leading, span, Error, Real, Uplo};

/// The arguments of `?syevr` that choose what it computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Job {
    /// `jobz = V`: the eigenvectors too.
    pub vectors: bool,
    pub uplo: Uplo,
    pub n: usize,
    /// LAPACK's `lwork = -1` or `liwork = -1`: only the workspace sizes are asked for.
    pub query: bool,
}

impl Job {
    /// Checks `jobz`, `range`, `uplo`, `n`, `lda`, `ldz`, `lwork` and `liwork` as LAPACK does
    /// (positions 1, 2, 3, 4, 6, 15, 18, 20).
    #[allow(clippy::too_many_arguments)]
    pub fn parse(
        jobz: u8,
        range: u8,
        uplo: u8,
        n: i32,
        lda: i32,
        ldz: i32,
        lwork: i32,
        liwork: i32,
    ) -> Result<(Job, usize, usize), Error> {
        let vectors = match jobz {
            b'V' | b'v' => true,
            b'N' | b'n' => false,
            _ => return Err(Error::IllegalArgument(1)),
        };
        if !matches!(range, b'A' | b'a') {
            return Err(Error::IllegalArgument(2));
        }
        let uplo = Uplo::parse(uplo, 3)?;
        let n = dim(n, 4)?;
        let lda = leading(lda, n, 6)?;
        let ldz = usize::try_from(ldz)
            .ok()
            .filter(|&ldz| ldz >= 1 && (!vectors || ldz >= n))
            .ok_or(Error::IllegalArgument(15))?;
        let query = lwork == -1 || liwork == -1;
        if !query {
            if usize::try_from(lwork).map_or(true, |l| l < Job::lwork(n)) {
                return Err(Error::IllegalArgument(18));
            }
            if usize::try_from(liwork).map_or(true, |l| l < Job::liwork(n)) {
                return Err(Error::IllegalArgument(20));
            }
        }
        Ok((
            Job {
                vectors,
                uplo,
                n,
                query,
            },
            lda,
            ldz,
        ))
    }

    /// LAPACK's minimal `lwork`, `max(1, 26 n)`.
    pub fn lwork(n: usize) -> usize {
        (26 * n).max(1)
    }

    /// LAPACK's minimal `liwork`, `max(1, 10 n)`.
    pub fn liwork(n: usize) -> usize {
        (10 * n).max(1)
    }
}

/// `?syevr` with `range = A`: the eigenvalues of the symmetric `n × n` `a` into `w` (ascending),
/// `m = n`, and with `jobz = V` its eigenvectors into `z` and their supports into `isuppz`. The
/// workspaces are only written by a query (their first entries); `a` is not modified.
#[allow(clippy::too_many_arguments)]
pub fn syevr<T: Real>(
    jobz: u8,
    range: u8,
    uplo: u8,
    n: i32,
    a: &[T],
    lda: i32,
    m: &mut i32,
    w: &mut [T],
    z: &mut [T],
    ldz: i32,
    isuppz: &mut [i32],
    work: &mut [T],
    lwork: i32,
    iwork: &mut [i32],
    liwork: i32,
) -> Result<(), Error> {
    let (job, lda, ldz) = Job::parse(jobz, range, uplo, n, lda, ldz, lwork, liwork)?;
    let n = job.n;
    if job.query {
        holds(work, 1, 17)?;
        holds(iwork, 1, 19)?;
        work[0] = T::from_count(Job::lwork(n));
        iwork[0] = Job::liwork(n) as i32;
        return Ok(());
    }
    holds(a, span(n, n, lda), 5)?;
    holds(w, n, 13)?;
    if job.vectors {
        holds(z, span(n, n, ldz), 14)?;
        holds(isuppz, 2 * n, 16)?;
    }
    *m = n as i32;
    if n == 0 {
        return Ok(());
    }
    // the full symmetric matrix from triangle uplo
    let full = DMatrix::from_fn(n, n, |i, j| {
        let (r, c) = match job.uplo {
            Uplo::Upper => (i.min(j), i.max(j)),
            Uplo::Lower => (i.max(j), i.min(j)),
        };
        a[r + c * lda]
    });
    if full.iter().any(|v| !v.is_finite()) {
        w[..n].fill(T::nan());
        if job.vectors {
            for j in 0..n {
                z[j * ldz..j * ldz + n].fill(T::nan());
            }
            fill_supports(isuppz, n);
        }
        return Ok(());
    }
    let Some(eig) = SymmetricEigen::try_new(full, T::default_epsilon(), 100 * n) else {
        return Err(Error::Failed(n as i32));
    };
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&p, &q| eig.eigenvalues[p].total_cmp(&eig.eigenvalues[q]));
    for (k, &p) in order.iter().enumerate() {
        w[k] = eig.eigenvalues[p];
        if job.vectors {
            for i in 0..n {
                z[i + k * ldz] = eig.eigenvectors[(i, p)];
            }
        }
    }
    if job.vectors {
        fill_supports(isuppz, n);
    }
    Ok(())
}

/// Every eigenvector's support as the whole of `1..=n`.
fn fill_supports(isuppz: &mut [i32], n: usize) {
    for pair in isuppz[..2 * n].chunks_exact_mut(2) {
        pair[0] = 1;
        pair[1] = n as i32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{close, padded, random_symmetric, unpad, Dense};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// Runs a query then the computation, the way Clarabel calls it.
    fn eig(a: &Dense, uplo: u8, jobz: u8) -> (Vec<f64>, Dense) {
        let n = a.nrows();
        let (s, lda) = padded(a, 1, f64::NAN);
        let (mut work, mut iwork) = (vec![0.0; 1], vec![0; 1]);
        let mut m = 0;
        let (mut w, mut z, mut isuppz) = (vec![0.0; n], vec![0.0; n * n], vec![0; 2 * n]);
        syevr(
            jobz,
            b'A',
            uplo,
            n as i32,
            &s,
            lda,
            &mut m,
            &mut w,
            &mut z,
            n as i32,
            &mut isuppz,
            &mut work,
            -1,
            &mut iwork,
            -1,
        )
        .expect("query");
        assert_eq!(
            (work[0], iwork[0]),
            ((26 * n).max(1) as f64, (10 * n).max(1) as i32)
        );
        work.resize(work[0] as usize, 0.0);
        iwork.resize(iwork[0] as usize, 0);
        let (lw, liw) = (work.len() as i32, iwork.len() as i32);
        syevr(
            jobz,
            b'A',
            uplo,
            n as i32,
            &s,
            lda,
            &mut m,
            &mut w,
            &mut z,
            n as i32,
            &mut isuppz,
            &mut work,
            lw,
            &mut iwork,
            liw,
        )
        .expect("computed");
        assert_eq!(m, n as i32);
        (w, unpad(&z, (n, n), n as i32))
    }

    #[test]
    fn clarabels_example_has_its_eigenvalues() {
        // Clarabel's own test matrix: eigenvalues -1, -1, 8, 9
        let a = Dense::from_row_slice(
            4,
            4,
            &[
                3., 2., 4., 0., 2., 0., 2., 0., 4., 2., 3., 0., 0., 0., 0., 9.,
            ],
        );
        for uplo in [b'U', b'L'] {
            let (w, _) = eig(&a, uplo, b'N');
            let want = [-1.0, -1.0, 8.0, 9.0];
            assert!(
                w.iter().zip(want).all(|(x, y)| (x - y).abs() < 1e-12),
                "{w:?}"
            );
        }
    }

    #[test]
    fn random_matrices_satisfy_the_defining_identities() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        for n in [1, 2, 4, 6, 10, 21] {
            let a = random_symmetric(&mut rng, n);
            for uplo in [b'U', b'L'] {
                let (w, v) = eig(&a, uplo, b'V');
                assert!(w.windows(2).all(|p| p[0] <= p[1]), "ascending");
                let lambda = Dense::from_diagonal(&nalgebra::DVector::from_vec(w.clone()));
                assert!(close(&(&a * &v), &(&v * lambda), 1e-12), "A V = V Λ");
                assert!(
                    close(&(v.transpose() * &v), &Dense::identity(n, n), 1e-12),
                    "VᵀV = I"
                );
                let (values, _) = eig(&a, uplo, b'N');
                assert!(values.iter().zip(&w).all(|(x, y)| (x - y).abs() < 1e-13));
                // the trace is the sum of the eigenvalues
                assert!((a.trace() - w.iter().sum::<f64>()).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn a_triangle_only_is_read() {
        // upper triangle of [2 1; 1 2] with garbage below: eigenvalues 1 and 3
        let a = [2.0f64, 1e300, 1.0, 2.0];
        let mut w = [0.0; 2];
        let mut m = 0;
        let (mut work, mut iwork) = ([0.0; 52], [0; 20]);
        syevr(
            b'N',
            b'A',
            b'U',
            2,
            &a,
            2,
            &mut m,
            &mut w,
            &mut [0.0],
            1,
            &mut [0; 4],
            &mut work,
            52,
            &mut iwork,
            20,
        )
        .expect("computed");
        assert!(
            (w[0] - 1.0).abs() < 1e-15 && (w[1] - 3.0).abs() < 1e-15,
            "{w:?}"
        );
    }

    #[test]
    fn what_is_not_implemented_or_illegal_is_refused() {
        let a = [1.0f64];
        let mut w = [0.0];
        let mut m = 0;
        let call = |jobz, range, ldz, lwork, w: &mut [f64], m: &mut i32| {
            syevr(
                jobz,
                range,
                b'U',
                1,
                &a,
                1,
                m,
                w,
                &mut [0.0],
                ldz,
                &mut [0; 2],
                &mut [0.0; 26],
                lwork,
                &mut [0; 10],
                10,
            )
        };
        assert_eq!(
            call(b'N', b'I', 1, 26, &mut w, &mut m),
            Err(Error::IllegalArgument(2))
        );
        assert_eq!(
            call(b'N', b'V', 1, 26, &mut w, &mut m),
            Err(Error::IllegalArgument(2))
        );
        assert_eq!(
            call(b'X', b'A', 1, 26, &mut w, &mut m),
            Err(Error::IllegalArgument(1))
        );
        assert_eq!(
            call(b'V', b'A', 0, 26, &mut w, &mut m),
            Err(Error::IllegalArgument(15))
        );
        assert_eq!(
            call(b'N', b'A', 1, 25, &mut w, &mut m),
            Err(Error::IllegalArgument(18))
        );
        assert_eq!(call(b'N', b'A', 1, 26, &mut w, &mut m), Ok(()));
        assert_eq!(w, [1.0]);
    }

    #[test]
    fn nan_in_nan_out() {
        let a = [f64::NAN, 0.0, 0.0, 1.0];
        let mut w = [0.0; 2];
        let mut m = 0;
        syevr(
            b'N',
            b'A',
            b'L',
            2,
            &a,
            2,
            &mut m,
            &mut w,
            &mut [0.0],
            1,
            &mut [0; 4],
            &mut [0.0; 52],
            52,
            &mut [0; 20],
            20,
        )
        .expect("NaN is propagated, not an error");
        assert!(w.iter().all(|v| v.is_nan()));
    }

    #[test]
    fn single_precision_eigenvalues() {
        let a = [2.0f32, 1.0, 1.0, 2.0];
        let mut w = [0.0f32; 2];
        let mut m = 0;
        syevr(
            b'N',
            b'A',
            b'L',
            2,
            &a,
            2,
            &mut m,
            &mut w,
            &mut [0.0],
            1,
            &mut [0; 4],
            &mut [0.0; 52],
            52,
            &mut [0; 20],
            20,
        )
        .expect("computed");
        assert!((w[0] - 1.0).abs() < 1e-6 && (w[1] - 3.0).abs() < 1e-6);
    }
}
