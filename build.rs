//! Clarabel's SDP cones call BLAS and LAPACK through plain FFI declarations (the `blas` and `lapack`
//! crates). This links them against the system OpenBLAS (Debian: `libopenblas-dev`), which carries
//! both, instead of `openblas-src`, whose build script would try to download and compile OpenBLAS.
fn main() {
    println!("cargo:rerun-if-env-changed=SPLINETRACK_BLAS_LIB");
    let lib = std::env::var("SPLINETRACK_BLAS_LIB").unwrap_or_else(|_| "openblas".to_string());
    println!("cargo:rustc-link-lib=dylib={lib}");
}
