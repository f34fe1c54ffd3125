//! Helpers shared by the optimizer's integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the `optimizer` binary with `args` and waits for it.
pub fn optimizer(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_optimizer"))
        .args(args)
        .output()
        .unwrap()
}

/// Fails the test with the run's stderr unless it succeeded.
#[track_caller]
pub fn assert_success(out: &Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The lines of the text file at `path` (none when it does not exist yet).
pub fn lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap_or_default()
        .lines()
        .map(String::from)
        .collect()
}

/// The path of the spec `specs/NAME.toml`.
pub fn spec_path(name: &str) -> String {
    format!("{}/specs/{name}.toml", env!("CARGO_MANIFEST_DIR"))
}

/// case2-proposed on a 20 mm mesh (2 elements through the ribs), swept `from_hz` -> `to_hz` in
/// `step_hz` steps, written to `dir/coarse-case2.toml`.
pub fn coarse_case2_spec(dir: &Path, from_hz: f64, to_hz: f64, step_hz: f64) -> PathBuf {
    let spec = Path::new(env!("CARGO_MANIFEST_DIR")).join("specs/case2-proposed.toml");
    let text = std::fs::read_to_string(spec).unwrap();
    let head = text.split("[sweep]").next().unwrap();
    let text = head
        .replace("element_size_mm = 4.0", "element_size_mm = 20.0")
        .replace("min_rib_height_elements = 6", "min_rib_height_elements = 2")
        + &format!("[sweep]\nfrom_hz = {from_hz:?}\nto_hz = {to_hz:?}\nstep_hz = {step_hz:?}\n");
    let path = dir.join("coarse-case2.toml");
    std::fs::write(&path, text).unwrap();
    path
}
