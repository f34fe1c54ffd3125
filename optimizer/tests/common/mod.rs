//! Helpers shared by the optimizer's integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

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
