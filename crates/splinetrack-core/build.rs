//! Clarabel's SDP cones call BLAS and LAPACK through plain FFI declarations (the `blas` and `lapack`
//! crates). By default the workspace crate `splinetrack-lapack` defines those symbols in pure Rust
//! and this script does nothing: it looks for and links no library.
//!
//! With the opt-in feature `openblas`, it links them against the system OpenBLAS instead, which
//! carries both, rather than `openblas-src`, whose build script would try to download and compile
//! OpenBLAS.
//!
//! The library is looked for before anything links, so that a machine without it hears what to
//! install instead of the linker's `unable to find library -lopenblas`.
//!
//! - `SPLINETRACK_BLAS_LIB` names another library to link (e.g. `blas` for a reference BLAS that
//!   also carries LAPACK); `SPLINETRACK_BLAS_LIB_DIR` adds a directory to search. With either set,
//!   the library is linked as told, without looking for it.

use std::path::{Path, PathBuf};

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var_os("CARGO_FEATURE_OPENBLAS").is_none() {
        return;
    }
    println!("cargo:rerun-if-env-changed=SPLINETRACK_BLAS_LIB");
    println!("cargo:rerun-if-env-changed=SPLINETRACK_BLAS_LIB_DIR");
    println!("cargo:rerun-if-env-changed=LIBRARY_PATH");
    let explicit_lib = std::env::var("SPLINETRACK_BLAS_LIB").ok();
    let explicit_dir = std::env::var_os("SPLINETRACK_BLAS_LIB_DIR").map(PathBuf::from);
    let lib = explicit_lib
        .clone()
        .unwrap_or_else(|| "openblas".to_string());
    if let Some(dir) = &explicit_dir {
        println!("cargo:rustc-link-search=native={}", dir.display());
    }
    if explicit_lib.is_none() && explicit_dir.is_none() {
        match find(&lib) {
            Some(dir) => println!("cargo:rustc-link-search=native={}", dir.display()),
            None => {
                eprintln!("{}", missing_message());
                std::process::exit(1);
            }
        }
    }
    println!("cargo:rustc-link-lib=dylib={lib}");
}

/// The directory holding `lib<name>.so`, `.a` or `.dylib` among the usual places.
fn find(name: &str) -> Option<PathBuf> {
    let target = std::env::var("TARGET").unwrap_or_default();
    let mut dirs: Vec<PathBuf> = std::env::var_os("LIBRARY_PATH")
        .map(|p| std::env::split_paths(&p).collect())
        .unwrap_or_default();
    // Debian and Ubuntu put libraries under a multiarch triple (x86_64-linux-gnu); Rust's target
    // triple names the same machine with a vendor part (x86_64-unknown-linux-gnu).
    let multiarch = target.replace("-unknown-", "-");
    for base in ["/usr/lib", "/usr/local/lib", "/lib"] {
        dirs.push(Path::new(base).join(&multiarch));
    }
    for dir in [
        "/usr/lib",
        "/usr/lib64",
        "/usr/local/lib",
        "/usr/lib64/openblas-pthread",
        "/opt/homebrew/opt/openblas/lib",
        "/usr/local/opt/openblas/lib",
    ] {
        dirs.push(PathBuf::from(dir));
    }
    dirs.into_iter().find(|dir| {
        ["so", "a", "dylib"]
            .iter()
            .any(|ext| dir.join(format!("lib{name}.{ext}")).exists())
    })
}

fn missing_message() -> String {
    "\n\
splinetrack's `openblas` feature links the system OpenBLAS (for the BLAS and LAPACK calls of its\n\
conic solver, Clarabel), and no libopenblas was found. Install it, then build again:\n\
\n\
    Debian, Ubuntu:        sudo apt-get install libopenblas-dev\n\
    Fedora, RHEL:          sudo dnf install openblas-devel\n\
    Arch:                  sudo pacman -S openblas\n\
    Alpine:                apk add openblas-dev\n\
    macOS (Homebrew):      brew install openblas\n\
\n\
If it is installed somewhere else, set SPLINETRACK_BLAS_LIB_DIR to its directory (or\n\
SPLINETRACK_BLAS_LIB to link another BLAS that carries LAPACK). Without the feature, the build\n\
needs no library: the routines Clarabel calls are built in (crates/splinetrack-lapack).\n"
        .to_string()
}
