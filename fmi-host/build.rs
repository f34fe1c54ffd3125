//! Compiles the C shim that formats the FMU's variadic logger callback (`csrc/logger_shim.c`):
//! stable Rust cannot define a C-variadic function.

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=csrc/logger_shim.c");
    cc::Build::new()
        .file("csrc/logger_shim.c")
        .warnings(true)
        .compile("stage_logger_shim");
}
