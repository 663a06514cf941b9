//! The Fortran entry points: `sgemm_`/`dgemm_`, … exactly as the `blas-sys` and `lapack-sys`
//! crates declare them (every argument by pointer, characters as `c_char`, no hidden string
//! lengths, `info` written through a pointer), each forwarding to the safe function of its module.
//!
//! An entry point reads its scalar arguments, makes slices of exactly the extents its dimension
//! arguments give (none for an argument the call does not reference, such as `z` when no
//! eigenvectors are asked for), and calls the safe function. When a dimension argument is illegal
//! the slices are empty and the safe function reports that argument, as LAPACK does through
//! `info`, and as the BLAS do through `xerbla`: a line on standard error and a return with the
//! outputs untouched (what OpenBLAS's `xerbla` does).

// The argument lists are the Fortran routines': not ours to shorten.
#![allow(clippy::too_many_arguments)]

use std::ffi::{c_char, c_int};

use crate::{blas, cholesky, eigen, info, lu, svd, Error};

/// The extent of a column-major `rows × cols` argument with leading dimension `ld`, or 0 when the
/// three are not legal together (the safe function then reports the illegal one).
fn extent(rows: c_int, cols: c_int, ld: c_int) -> usize {
    match (
        usize::try_from(rows),
        usize::try_from(cols),
        usize::try_from(ld),
    ) {
        (Ok(r), Ok(c), Ok(ld)) if ld >= r.max(1) => crate::span(r, c, ld),
        _ => 0,
    }
}

/// The extent of a vector argument of `len` entries with increment `inc` (0 when illegal).
fn vector_extent(len: c_int, inc: c_int) -> usize {
    match usize::try_from(len) {
        Ok(len) if inc != 0 => crate::vector_span(len, inc),
        _ => 0,
    }
}

/// Whether a transpose argument is `N`.
fn no_trans(c: u8) -> bool {
    matches!(c, b'N' | b'n')
}

/// `len` elements at `p` as a slice (an empty one, never touching `p`, when `len` is 0).
///
/// # Safety
/// When `len > 0`, `p` must point to `len` initialized elements that nothing writes while the
/// slice lives.
unsafe fn view<'a, T>(p: *const T, len: usize) -> &'a [T] {
    if len == 0 {
        &[]
    } else {
        // SAFETY: the caller's contract above.
        unsafe { std::slice::from_raw_parts(p, len) }
    }
}

/// `len` elements at `p` as a mutable slice (empty when `len` is 0).
///
/// # Safety
/// When `len > 0`, `p` must point to `len` initialized elements that nothing else reads or writes
/// while the slice lives.
unsafe fn view_mut<'a, T>(p: *mut T, len: usize) -> &'a mut [T] {
    if len == 0 {
        &mut []
    } else {
        // SAFETY: the caller's contract above.
        unsafe { std::slice::from_raw_parts_mut(p, len) }
    }
}

/// What the reference `xerbla` prints for a BLAS routine's illegal argument.
fn xerbla(routine: &str, result: Result<(), Error>) {
    if let Err(Error::IllegalArgument(p)) = result {
        eprintln!(" ** On entry to {routine} parameter number {p} had an illegal value");
    }
}

macro_rules! gemm {
    ($name:ident, $T:ty, $routine:literal) => {
        #[doc = concat!("`", $routine, "`: see [`blas::gemm`].")]
        ///
        /// # Safety
        /// The reference BLAS contract: every pointer valid for the extent its dimension arguments
        /// give, `c` not overlapping `a` or `b`.
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            transa: *const c_char,
            transb: *const c_char,
            m: *const c_int,
            n: *const c_int,
            k: *const c_int,
            alpha: *const $T,
            a: *const $T,
            lda: *const c_int,
            b: *const $T,
            ldb: *const c_int,
            beta: *const $T,
            c: *mut $T,
            ldc: *const c_int,
        ) {
            // SAFETY: scalar arguments are valid pointers (the BLAS contract); the slices span
            // exactly what the dimensions give, and C does not overlap A or B.
            unsafe {
                let (ta, tb) = (*transa as u8, *transb as u8);
                let (m, n, k) = (*m, *n, *k);
                let (ra, ca) = if no_trans(ta) { (m, k) } else { (k, m) };
                let (rb, cb) = if no_trans(tb) { (k, n) } else { (n, k) };
                let a = view(a, extent(ra, ca, *lda));
                let b = view(b, extent(rb, cb, *ldb));
                let c = view_mut(c, extent(m, n, *ldc));
                xerbla(
                    $routine,
                    blas::gemm(ta, tb, m, n, k, *alpha, a, *lda, b, *ldb, *beta, c, *ldc),
                );
            }
        }
    };
}
gemm!(sgemm_, f32, "SGEMM");
gemm!(dgemm_, f64, "DGEMM");

macro_rules! gemv {
    ($name:ident, $T:ty, $routine:literal) => {
        #[doc = concat!("`", $routine, "`: see [`blas::gemv`].")]
        ///
        /// # Safety
        /// The reference BLAS contract: every pointer valid for the extent its dimension and
        /// increment arguments give, `y` not overlapping `a` or `x`.
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            trans: *const c_char,
            m: *const c_int,
            n: *const c_int,
            alpha: *const $T,
            a: *const $T,
            lda: *const c_int,
            x: *const $T,
            incx: *const c_int,
            beta: *const $T,
            y: *mut $T,
            incy: *const c_int,
        ) {
            // SAFETY: as for gemm: valid scalars, exact extents, y apart from a and x.
            unsafe {
                let (t, m, n) = (*trans as u8, *m, *n);
                let (lx, ly) = if no_trans(t) { (n, m) } else { (m, n) };
                let a = view(a, extent(m, n, *lda));
                let x = view(x, vector_extent(lx, *incx));
                let y = view_mut(y, vector_extent(ly, *incy));
                xerbla(
                    $routine,
                    blas::gemv(t, m, n, *alpha, a, *lda, x, *incx, *beta, y, *incy),
                );
            }
        }
    };
}
gemv!(sgemv_, f32, "SGEMV");
gemv!(dgemv_, f64, "DGEMV");

macro_rules! symv {
    ($name:ident, $T:ty, $routine:literal) => {
        #[doc = concat!("`", $routine, "`: see [`blas::symv`].")]
        ///
        /// # Safety
        /// The reference BLAS contract: every pointer valid for the extent its dimension and
        /// increment arguments give, `y` not overlapping `a` or `x`.
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            uplo: *const c_char,
            n: *const c_int,
            alpha: *const $T,
            a: *const $T,
            lda: *const c_int,
            x: *const $T,
            incx: *const c_int,
            beta: *const $T,
            y: *mut $T,
            incy: *const c_int,
        ) {
            // SAFETY: as for gemm: valid scalars, exact extents, y apart from a and x.
            unsafe {
                let n = *n;
                let a = view(a, extent(n, n, *lda));
                let x = view(x, vector_extent(n, *incx));
                let y = view_mut(y, vector_extent(n, *incy));
                xerbla(
                    $routine,
                    blas::symv(*uplo as u8, n, *alpha, a, *lda, x, *incx, *beta, y, *incy),
                );
            }
        }
    };
}
symv!(ssymv_, f32, "SSYMV");
symv!(dsymv_, f64, "DSYMV");

macro_rules! syrk {
    ($name:ident, $T:ty, $routine:literal) => {
        #[doc = concat!("`", $routine, "`: see [`blas::syrk`].")]
        ///
        /// # Safety
        /// The reference BLAS contract: every pointer valid for the extent its dimension arguments
        /// give, `c` not overlapping `a`.
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            uplo: *const c_char,
            trans: *const c_char,
            n: *const c_int,
            k: *const c_int,
            alpha: *const $T,
            a: *const $T,
            lda: *const c_int,
            beta: *const $T,
            c: *mut $T,
            ldc: *const c_int,
        ) {
            // SAFETY: as for gemm: valid scalars, exact extents, c apart from a.
            unsafe {
                let (t, n, k) = (*trans as u8, *n, *k);
                let (ra, ca) = if no_trans(t) { (n, k) } else { (k, n) };
                let a = view(a, extent(ra, ca, *lda));
                let c = view_mut(c, extent(n, n, *ldc));
                xerbla(
                    $routine,
                    blas::syrk(*uplo as u8, t, n, k, *alpha, a, *lda, *beta, c, *ldc),
                );
            }
        }
    };
}
syrk!(ssyrk_, f32, "SSYRK");
syrk!(dsyrk_, f64, "DSYRK");

macro_rules! syr2k {
    ($name:ident, $T:ty, $routine:literal) => {
        #[doc = concat!("`", $routine, "`: see [`blas::syr2k`].")]
        ///
        /// # Safety
        /// The reference BLAS contract: every pointer valid for the extent its dimension arguments
        /// give, `c` not overlapping `a` or `b`.
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            uplo: *const c_char,
            trans: *const c_char,
            n: *const c_int,
            k: *const c_int,
            alpha: *const $T,
            a: *const $T,
            lda: *const c_int,
            b: *const $T,
            ldb: *const c_int,
            beta: *const $T,
            c: *mut $T,
            ldc: *const c_int,
        ) {
            // SAFETY: as for gemm: valid scalars, exact extents, c apart from a and b.
            unsafe {
                let (t, n, k) = (*trans as u8, *n, *k);
                let (r, cols) = if no_trans(t) { (n, k) } else { (k, n) };
                let a = view(a, extent(r, cols, *lda));
                let b = view(b, extent(r, cols, *ldb));
                let c = view_mut(c, extent(n, n, *ldc));
                xerbla(
                    $routine,
                    blas::syr2k(
                        *uplo as u8,
                        t,
                        n,
                        k,
                        *alpha,
                        a,
                        *lda,
                        b,
                        *ldb,
                        *beta,
                        c,
                        *ldc,
                    ),
                );
            }
        }
    };
}
syr2k!(ssyr2k_, f32, "SSYR2K");
syr2k!(dsyr2k_, f64, "DSYR2K");

macro_rules! potrf {
    ($name:ident, $T:ty, $routine:literal) => {
        #[doc = concat!("`", $routine, "`: see [`cholesky::potrf`].")]
        ///
        /// # Safety
        /// The LAPACK contract: every pointer valid for the extent its dimension arguments give.
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            uplo: *const c_char,
            n: *const c_int,
            a: *mut $T,
            lda: *const c_int,
            info_out: *mut c_int,
        ) {
            // SAFETY: valid scalars and info (the LAPACK contract), a's exact extent.
            unsafe {
                let a = view_mut(a, extent(*n, *n, *lda));
                *info_out = info(cholesky::potrf(*uplo as u8, *n, a, *lda));
            }
        }
    };
}
potrf!(spotrf_, f32, "SPOTRF");
potrf!(dpotrf_, f64, "DPOTRF");

macro_rules! potrs {
    ($name:ident, $T:ty, $routine:literal) => {
        #[doc = concat!("`", $routine, "`: see [`cholesky::potrs`].")]
        ///
        /// # Safety
        /// The LAPACK contract: every pointer valid for the extent its dimension arguments give,
        /// `b` not overlapping `a`.
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            uplo: *const c_char,
            n: *const c_int,
            nrhs: *const c_int,
            a: *const $T,
            lda: *const c_int,
            b: *mut $T,
            ldb: *const c_int,
            info_out: *mut c_int,
        ) {
            // SAFETY: valid scalars and info, exact extents, b apart from a.
            unsafe {
                let a = view(a, extent(*n, *n, *lda));
                let b = view_mut(b, extent(*n, *nrhs, *ldb));
                *info_out = info(cholesky::potrs(*uplo as u8, *n, *nrhs, a, *lda, b, *ldb));
            }
        }
    };
}
potrs!(spotrs_, f32, "SPOTRS");
potrs!(dpotrs_, f64, "DPOTRS");

macro_rules! gesv {
    ($name:ident, $T:ty, $routine:literal) => {
        #[doc = concat!("`", $routine, "`: see [`lu::gesv`].")]
        ///
        /// # Safety
        /// The LAPACK contract: every pointer valid for the extent its dimension arguments give,
        /// the arrays not overlapping.
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            n: *const c_int,
            nrhs: *const c_int,
            a: *mut $T,
            lda: *const c_int,
            ipiv: *mut c_int,
            b: *mut $T,
            ldb: *const c_int,
            info_out: *mut c_int,
        ) {
            // SAFETY: valid scalars and info, exact extents, distinct arrays.
            unsafe {
                let a = view_mut(a, extent(*n, *n, *lda));
                let ipiv = view_mut(ipiv, usize::try_from(*n).unwrap_or(0));
                let b = view_mut(b, extent(*n, *nrhs, *ldb));
                *info_out = info(lu::gesv(*n, *nrhs, a, *lda, ipiv, b, *ldb));
            }
        }
    };
}
gesv!(sgesv_, f32, "SGESV");
gesv!(dgesv_, f64, "DGESV");

macro_rules! syevr {
    ($name:ident, $T:ty, $routine:literal) => {
        #[doc = concat!("`", $routine, "`: see [`eigen::syevr`].")]
        ///
        /// # Safety
        /// The LAPACK contract: every pointer valid for the extent its dimension arguments give
        /// (`z` and `isuppz` only with `jobz = V`, `work` and `iwork` at least one element), the
        /// arrays not overlapping.
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            jobz: *const c_char,
            range: *const c_char,
            uplo: *const c_char,
            n: *const c_int,
            a: *mut $T,
            lda: *const c_int,
            vl: *const $T,
            vu: *const $T,
            il: *const c_int,
            iu: *const c_int,
            abstol: *const $T,
            m: *mut c_int,
            w: *mut $T,
            z: *mut $T,
            ldz: *const c_int,
            isuppz: *mut c_int,
            work: *mut $T,
            lwork: *const c_int,
            iwork: *mut c_int,
            liwork: *const c_int,
            info_out: *mut c_int,
        ) {
            // vl, vu, il, iu and abstol matter only for what is not implemented (range V or I)
            // or not needed (the accuracy floor): never read.
            let _ = (vl, vu, il, iu, abstol);
            // SAFETY: valid scalars, m and info; exact extents for what the job references;
            // distinct arrays.
            unsafe {
                let (jz, n) = (*jobz as u8, *n);
                let vectors = matches!(jz, b'V' | b'v');
                let query = *lwork == -1 || *liwork == -1;
                let nn = usize::try_from(n).unwrap_or(0);
                let a = view(a.cast_const(), extent(n, n, *lda));
                let w = view_mut(w, nn);
                let (z, isuppz) = if vectors {
                    (view_mut(z, extent(n, n, *ldz)), view_mut(isuppz, 2 * nn))
                } else {
                    (&mut [][..], &mut [][..])
                };
                let (work, iwork) = if query {
                    (view_mut(work, 1), view_mut(iwork, 1))
                } else {
                    (&mut [][..], &mut [][..])
                };
                *info_out = info(eigen::syevr(
                    jz,
                    *range as u8,
                    *uplo as u8,
                    n,
                    a,
                    *lda,
                    &mut *m,
                    w,
                    z,
                    *ldz,
                    isuppz,
                    work,
                    *lwork,
                    iwork,
                    *liwork,
                ));
            }
        }
    };
}
syevr!(ssyevr_, f32, "SSYEVR");
syevr!(dsyevr_, f64, "DSYEVR");

/// Whether a job letter asks for the thin set of singular vectors (`S`, or `A` when square).
fn thin(c: u8, square: bool) -> bool {
    matches!(c, b'S' | b's') || (square && matches!(c, b'A' | b'a'))
}

macro_rules! gesdd {
    ($name:ident, $T:ty, $routine:literal) => {
        #[doc = concat!("`", $routine, "`: see [`svd::gesdd`].")]
        ///
        /// # Safety
        /// The LAPACK contract: every pointer valid for the extent its dimension arguments give
        /// (`u` and `vt` only when the job asks for vectors, `work` at least one element), the
        /// arrays not overlapping.
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            jobz: *const c_char,
            m: *const c_int,
            n: *const c_int,
            a: *mut $T,
            lda: *const c_int,
            s: *mut $T,
            u: *mut $T,
            ldu: *const c_int,
            vt: *mut $T,
            ldvt: *const c_int,
            work: *mut $T,
            lwork: *const c_int,
            iwork: *mut c_int,
            info_out: *mut c_int,
        ) {
            // the divide-and-conquer workspace of integers: not needed here
            let _ = iwork;
            // SAFETY: valid scalars and info, exact extents for what the job references,
            // distinct arrays.
            unsafe {
                let (jz, m, n) = (*jobz as u8, *m, *n);
                let k = m.min(n);
                let vectors = thin(jz, m == n);
                let a = view(a.cast_const(), extent(m, n, *lda));
                let s = view_mut(s, usize::try_from(k).unwrap_or(0));
                let u = view_mut(u, if vectors { extent(m, k, *ldu) } else { 0 });
                let vt = view_mut(vt, if vectors { extent(k, n, *ldvt) } else { 0 });
                let work = view_mut(work, if *lwork == -1 { 1 } else { 0 });
                *info_out = info(svd::gesdd(
                    jz, m, n, a, *lda, s, u, *ldu, vt, *ldvt, work, *lwork,
                ));
            }
        }
    };
}
gesdd!(sgesdd_, f32, "SGESDD");
gesdd!(dgesdd_, f64, "DGESDD");

macro_rules! gesvd {
    ($name:ident, $T:ty, $routine:literal) => {
        #[doc = concat!("`", $routine, "`: see [`svd::gesvd`].")]
        ///
        /// # Safety
        /// The LAPACK contract: every pointer valid for the extent its dimension arguments give
        /// (`u` and `vt` only when their jobs ask for vectors, `work` at least one element), the
        /// arrays not overlapping.
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            jobu: *const c_char,
            jobvt: *const c_char,
            m: *const c_int,
            n: *const c_int,
            a: *mut $T,
            lda: *const c_int,
            s: *mut $T,
            u: *mut $T,
            ldu: *const c_int,
            vt: *mut $T,
            ldvt: *const c_int,
            work: *mut $T,
            lwork: *const c_int,
            info_out: *mut c_int,
        ) {
            // SAFETY: valid scalars and info, exact extents for what the jobs reference,
            // distinct arrays.
            unsafe {
                let (ju, jv, m, n) = (*jobu as u8, *jobvt as u8, *m, *n);
                let k = m.min(n);
                let a = view(a.cast_const(), extent(m, n, *lda));
                let s = view_mut(s, usize::try_from(k).unwrap_or(0));
                let u = view_mut(
                    u,
                    if thin(ju, m == n) {
                        extent(m, k, *ldu)
                    } else {
                        0
                    },
                );
                let vt = view_mut(
                    vt,
                    if thin(jv, m == n) {
                        extent(k, n, *ldvt)
                    } else {
                        0
                    },
                );
                let work = view_mut(work, if *lwork == -1 { 1 } else { 0 });
                *info_out = info(svd::gesvd(
                    ju, jv, m, n, a, *lda, s, u, *ldu, vt, *ldvt, work, *lwork,
                ));
            }
        }
    };
}
gesvd!(sgesvd_, f32, "SGESVD");
gesvd!(dgesvd_, f64, "DGESVD");

#[cfg(test)]
mod tests {
    use super::*;

    /// The entry points called the way the `lapack` crate calls them, through pointers.
    #[test]
    fn the_fortran_entry_points_compute_and_report_info() {
        let (n, lda) = (2, 2);
        let mut a = [4.0f64, 2.0, 2.0, 5.0];
        let mut info_out = -99;
        // SAFETY: every pointer is to a local of the extent its dimensions give.
        unsafe { dpotrf_(&(b'L' as c_char), &n, a.as_mut_ptr(), &lda, &mut info_out) };
        assert_eq!((info_out, a[0], a[1], a[3]), (0, 2.0, 1.0, 2.0));
        let bad = 0;
        // SAFETY: as above; lda = 0 is illegal and no slice is made from a.
        unsafe { dpotrf_(&(b'L' as c_char), &n, a.as_mut_ptr(), &bad, &mut info_out) };
        assert_eq!(info_out, -4);
        // a workspace query, then the eigenvalues of [2 1; 1 2]
        let s = [2.0f64, 1.0, 1.0, 2.0];
        let (mut m, mut w, mut z) = (0, [0.0; 2], [0.0]);
        let (mut work, mut iwork, mut isuppz) = ([0.0; 52], [0; 20], [0; 4]);
        let jobz = b'N' as c_char;
        let (range, uplo) = (b'A' as c_char, b'U' as c_char);
        for (lwork, liwork) in [(-1, -1), (52, 20)] {
            // SAFETY: every pointer is to a local of the extent the call references.
            unsafe {
                dsyevr_(
                    &jobz,
                    &range,
                    &uplo,
                    &n,
                    s.as_ptr().cast_mut(),
                    &lda,
                    &0.0,
                    &0.0,
                    &0,
                    &0,
                    &-1.0,
                    &mut m,
                    w.as_mut_ptr(),
                    z.as_mut_ptr(),
                    &n,
                    isuppz.as_mut_ptr(),
                    work.as_mut_ptr(),
                    &lwork,
                    iwork.as_mut_ptr(),
                    &liwork,
                    &mut info_out,
                )
            };
            assert_eq!(info_out, 0);
        }
        assert_eq!((work[0], iwork[0]), (52.0, 20));
        assert!((w[0] - 1.0).abs() < 1e-15 && (w[1] - 3.0).abs() < 1e-15);
        // a product: [1 2; 3 4]ᵀ [1 2; 3 4] = [10 14; 14 20]
        let p = [1.0f64, 3.0, 2.0, 4.0];
        let mut c = [0.0; 4];
        // SAFETY: every pointer is to a local of the extent its dimensions give.
        unsafe {
            dgemm_(
                &(b'T' as c_char),
                &(b'N' as c_char),
                &n,
                &n,
                &n,
                &1.0,
                p.as_ptr(),
                &lda,
                p.as_ptr(),
                &lda,
                &0.0,
                c.as_mut_ptr(),
                &lda,
            )
        };
        assert_eq!(c, [10.0, 14.0, 14.0, 20.0]);
    }
}
