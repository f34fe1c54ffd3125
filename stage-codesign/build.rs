//! Links the system BLAS/LAPACK that clarabel's PSD cone calls (Debian: liblapack-dev libblas-dev).

fn main() {
    println!("cargo:rustc-link-lib=lapack");
    println!("cargo:rustc-link-lib=blas");
    println!("cargo:rerun-if-changed=build.rs");
}
