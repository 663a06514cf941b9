//! The BLAS and LAPACK routines that Clarabel 0.11's PSD cones call, in pure Rust.
//!
//! Clarabel's `sdp` feature declares BLAS and LAPACK through the `blas` and `lapack` FFI crates,
//! which only name the Fortran symbols (`dgemm_`, `dsyevr_`, …) and leave linking them to the
//! build. This crate defines exactly the symbols those declarations use (in [`ffi`], single and
//! double precision), so that linking it satisfies Clarabel without OpenBLAS, a reference LAPACK or
//! a Fortran runtime. `splinetrack-core` links it unless its `openblas` feature is on.
//!
//! The routines, each in its own module with a safe, slice-based function that follows the
//! reference BLAS/LAPACK semantics (column-major storage, leading dimensions, which triangle is
//! read and written, the same `info` codes):
//!
//! | routine | module | computation |
//! |---|---|---|
//! | `?gemm`, `?gemv`, `?symv`, `?syrk`, `?syr2k` | [`blas`] | products, the reference BLAS loops |
//! | `?potrf`, `?potrs` | [`cholesky`] | Cholesky factor and solve (unblocked, as `?potf2`) |
//! | `?gesv` | [`lu`] | LU with partial pivoting and solve (unblocked, as `?getf2`) |
//! | `?syevr` | [`eigen`] | symmetric eigendecomposition (nalgebra's `SymmetricEigen`) |
//! | `?gesdd`, `?gesvd` | [`svd`] | thin singular value decomposition (nalgebra's `SVD`) |
//!
//! Every argument combination the call sites in Clarabel use is implemented; a combination that
//! LAPACK allows but this crate does not implement (`?syevr` over a range of eigenvalues, the `O`
//! and non-square `A` jobs of the SVDs) is refused with the `info` of an illegal argument, never
//! answered wrongly. The BLAS routines implement their whole interface.
//!
//! Which routines Clarabel calls, and why this is enough: `docs/method.md`, "The linear algebra
//! behind the PSD cones".

pub mod blas;
pub mod cholesky;
pub mod eigen;
pub mod ffi;
pub mod lu;
pub mod svd;

#[cfg(test)]
mod testing;

/// The two precisions BLAS and LAPACK come in (`s…` for `f32`, `d…` for `f64`).
pub trait Real: nalgebra::RealField + Copy {
    /// A count as a real (LAPACK returns workspace sizes in the real array `work`).
    fn from_count(v: usize) -> Self;
    /// Not a number.
    fn nan() -> Self;
    /// Whether `self` is NaN.
    fn is_nan(self) -> bool;
    /// IEEE 754's total order (the primitive `total_cmp`).
    fn total_cmp(&self, other: &Self) -> std::cmp::Ordering;
}

macro_rules! real {
    ($T:ty) => {
        impl Real for $T {
            fn from_count(v: usize) -> Self {
                v as $T
            }
            fn nan() -> Self {
                <$T>::NAN
            }
            fn is_nan(self) -> bool {
                <$T>::is_nan(self)
            }
            fn total_cmp(&self, other: &Self) -> std::cmp::Ordering {
                <$T>::total_cmp(self, other)
            }
        }
    };
}
real!(f32);
real!(f64);

/// Why a routine did not compute: LAPACK's `info`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Error {
    /// Argument number `i` (1-based, in the Fortran argument order) is illegal or a combination
    /// this crate does not implement: LAPACK's `info = -i`, BLAS's call of `xerbla` with `i`.
    IllegalArgument(i32),
    /// The computation failed with LAPACK's `info > 0` (what it means is the routine's: the order
    /// of a leading minor that is not positive definite, a zero pivot, …).
    Failed(i32),
}

impl Error {
    /// LAPACK's `info` for this error.
    pub fn info(self) -> i32 {
        match self {
            Error::IllegalArgument(i) => -i,
            Error::Failed(i) => i,
        }
    }
}

/// `info` of a result: 0 when it computed.
pub fn info(result: Result<(), Error>) -> i32 {
    result.err().map_or(0, Error::info)
}

/// Which triangle of a symmetric or triangular matrix is referenced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Uplo {
    Upper,
    Lower,
}

impl Uplo {
    /// `U`/`u` or `L`/`l`, else argument `position` is illegal.
    pub fn parse(c: u8, position: i32) -> Result<Uplo, Error> {
        match c {
            b'U' | b'u' => Ok(Uplo::Upper),
            b'L' | b'l' => Ok(Uplo::Lower),
            _ => Err(Error::IllegalArgument(position)),
        }
    }
}

/// Whether a matrix operand is used as stored or transposed (`C`, the conjugate transpose, is the
/// transpose for real matrices).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trans {
    No,
    Yes,
}

impl Trans {
    /// `N`, `T` or `C` (either case), else argument `position` is illegal.
    pub fn parse(c: u8, position: i32) -> Result<Trans, Error> {
        match c {
            b'N' | b'n' => Ok(Trans::No),
            b'T' | b't' | b'C' | b'c' => Ok(Trans::Yes),
            _ => Err(Error::IllegalArgument(position)),
        }
    }
}

/// Elements a column-major `rows × cols` array with leading dimension `ld` spans (0 when empty).
pub fn span(rows: usize, cols: usize, ld: usize) -> usize {
    if rows == 0 || cols == 0 {
        0
    } else {
        ld * (cols - 1) + rows
    }
}

/// Elements a vector of `len` entries with increment `inc` (≠ 0) spans.
pub fn vector_span(len: usize, inc: i32) -> usize {
    if len == 0 {
        0
    } else {
        (len - 1) * inc.unsigned_abs() as usize + 1
    }
}

/// A dimension argument: non-negative, else argument `position` is illegal.
pub(crate) fn dim(v: i32, position: i32) -> Result<usize, Error> {
    usize::try_from(v).map_err(|_| Error::IllegalArgument(position))
}

/// A leading dimension: at least `max(1, rows)`, else argument `position` is illegal.
pub(crate) fn leading(ld: i32, rows: usize, position: i32) -> Result<usize, Error> {
    match usize::try_from(ld) {
        Ok(ld) if ld >= rows.max(1) => Ok(ld),
        _ => Err(Error::IllegalArgument(position)),
    }
}

/// A slice argument holds what its dimensions span, else argument `position` is illegal (the
/// safe functions check this; the Fortran entry points make their slices exactly that long).
pub(crate) fn holds<T>(s: &[T], needed: usize, position: i32) -> Result<(), Error> {
    if s.len() < needed {
        Err(Error::IllegalArgument(position))
    } else {
        Ok(())
    }
}
