//! Build steps of the optimizer:
//! - builds the `fmu-stage-cdylib` crate (the FMU binary) with a nested cargo build in its own target
//!   directory, so the optimizer binary carries it (`include_bytes!`) and can export FMUs on its
//!   own. Set `STAGE_FMU_EMBED=0` to skip that (export then needs `STAGE_FMU_BINARY`).
//! - builds the motor-drive FMU binary (`fmu-drive-cdylib`) in the same nested build, embedded
//!   for `optimizer cosim --example` (override: `DRIVE_FMU_BINARY`).
use std::env;
use std::path::PathBuf;
use std::process::Command;

fn main() {
    println!("cargo:rerun-if-changed=build.rs");

    println!("cargo::rustc-check-cfg=cfg(embedded_fmu_binary)");
    println!("cargo:rerun-if-env-changed=STAGE_FMU_EMBED");
    if env::var("STAGE_FMU_EMBED").as_deref() == Ok("0") {
        return;
    }
    match build_fmu_binary() {
        Ok(path) => {
            println!("cargo:rustc-cfg=embedded_fmu_binary");
            println!("cargo:rustc-env=STAGE_FMU_EMBEDDED_PATH={}", path.display());
            let drive = path.with_file_name("libfmu_drive_binary.so");
            println!(
                "cargo:rustc-env=DRIVE_FMU_EMBEDDED_PATH={}",
                drive.display()
            );
        }
        Err(reason) => println!(
            "cargo:warning=the optimizer is built without an embedded FMU binary ({reason}); \
             `optimizer export-fmu` will need STAGE_FMU_BINARY=<path to libfmu_stage_binary.so>"
        ),
    }
}

/// Builds `fmu-stage-cdylib` and `fmu-drive-cdylib` (release, cdylib) in `$OUT_DIR/fmu-target` and
/// returns the stage .so's path (the drive's is next to it).
fn build_fmu_binary() -> Result<PathBuf, String> {
    let target = env::var("TARGET").unwrap_or_default();
    if target != "x86_64-unknown-linux-gnu" || env::var("HOST").ok() != Some(target.clone()) {
        return Err(format!(
            "FMUs ship binaries/linux64 only; target is {target}"
        ));
    }
    let manifest_dir = PathBuf::from(env::var("CARGO_MANIFEST_DIR").map_err(|e| e.to_string())?);
    let workspace = manifest_dir
        .parent()
        .ok_or("the optimizer crate has no parent directory")?;
    let fmu_crate = workspace.join("fmu-stage-cdylib");
    if !fmu_crate.join("Cargo.toml").exists() {
        return Err(format!(
            "{} not found next to the optimizer crate",
            fmu_crate.display()
        ));
    }
    for watched in [
        "fmu-stage/src",
        "fmu-stage/Cargo.toml",
        "fmu-stage-cdylib/src",
        "fmu-stage-cdylib/Cargo.toml",
        "fmi2-abi/src",
        "fmi2-abi/Cargo.toml",
        "fmi2-cs/src",
        "fmi2-cs/Cargo.toml",
        "fmu-drive/src",
        "fmu-drive/Cargo.toml",
        "fmu-drive-cdylib/src",
        "fmu-drive-cdylib/Cargo.toml",
        "modelDescription/src",
        "modelDescription/Cargo.toml",
        "Cargo.lock",
    ] {
        println!(
            "cargo:rerun-if-changed={}",
            workspace.join(watched).display()
        );
    }
    // One nested target directory per workspace target directory (not per OUT_DIR), so check,
    // clippy, dev and test builds share a single release build of the FMU.
    // OUT_DIR = <target>/[<triple>/]<profile>/build/optimizer-<hash>/out.
    let out_dir = PathBuf::from(env::var("OUT_DIR").map_err(|e| e.to_string())?);
    let target_dir = out_dir.ancestors().nth(4).map_or_else(
        || out_dir.join("fmu-target"),
        |target| target.join("fmu-stage-embed"),
    );
    let cargo = env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut command = Command::new(cargo);
    command
        .current_dir(workspace)
        .args([
            "build",
            "--release",
            "--lib",
            "-p",
            "fmu-stage-cdylib",
            "-p",
            "fmu-drive-cdylib",
            "--manifest-path",
        ])
        .arg(workspace.join("Cargo.toml"))
        .arg("--target-dir")
        .arg(&target_dir)
        // The FMU ships without debug info (it would triple the archive); the dynamic symbol
        // table with the fmi2 functions is kept by "debuginfo" stripping.
        .args([
            "--config",
            "profile.release.debug=false",
            "--config",
            "profile.release.strip=\"debuginfo\"",
        ]);
    // The outer build may be offline or locked; the nested one must follow.
    if env::var("CARGO_NET_OFFLINE").as_deref() == Ok("true") {
        command.arg("--offline");
    }
    scrub_cargo_environment(&mut command);
    let output = command
        .output()
        .map_err(|e| format!("cannot run the nested cargo build: {e}"))?;
    if !output.status.success() {
        let stderr = String::from_utf8_lossy(&output.stderr);
        let tail: Vec<&str> = stderr.lines().rev().take(12).collect();
        let tail: Vec<&str> = tail.into_iter().rev().collect();
        return Err(format!(
            "nested `cargo build -p fmu-stage-cdylib -p fmu-drive-cdylib --release` failed: {}",
            tail.join(" | ")
        ));
    }
    let built = target_dir.join("release/libfmu_stage_binary.so");
    for library in [
        built.clone(),
        built.with_file_name("libfmu_drive_binary.so"),
    ] {
        if !library.exists() {
            return Err(format!(
                "the nested build did not produce {}",
                library.display()
            ));
        }
    }
    Ok(built)
}

/// Cargo hands a build script variables meant for this crate's compilation; passed on, they would
/// redirect or reconfigure the nested build (its target directory, flags, profile, features).
fn scrub_cargo_environment(command: &mut Command) {
    const KEEP: [&str; 4] = [
        "CARGO_HOME",
        "CARGO_NET_OFFLINE",
        "CARGO_MAKEFLAGS",
        "CARGO_REGISTRIES_CRATES_IO_PROTOCOL",
    ];
    for (key, _) in env::vars_os() {
        let Some(key) = key.to_str() else { continue };
        let cargo_var = key.starts_with("CARGO_") && !KEEP.contains(&key);
        let flag_var = matches!(
            key,
            "RUSTFLAGS"
                | "RUSTDOCFLAGS"
                | "RUSTC_WORKSPACE_WRAPPER"
                | "DEBUG"
                | "OPT_LEVEL"
                | "PROFILE"
                | "TARGET"
                | "HOST"
                | "OUT_DIR"
                | "NUM_JOBS"
        );
        if cargo_var || flag_var || key.starts_with("DEP_") {
            command.env_remove(key);
        }
    }
}
