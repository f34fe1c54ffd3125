//! Helpers shared by the optimizer's integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};

/// The `optimizer` binary as a command to add arguments to (and spawn, or run).
pub fn optimizer_command() -> Command {
    Command::new(env!("CARGO_BIN_EXE_optimizer"))
}

/// Runs the `optimizer` binary with `args` and waits for it.
pub fn optimizer(args: &[&str]) -> Output {
    optimizer_command()
        .args(args)
        .output()
        .expect("run optimizer")
}

/// What the run wrote on standard output.
pub fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// What the run wrote on standard error.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Fails the test with the run's stderr unless it succeeded; returns its stdout.
#[track_caller]
pub fn assert_success(out: &Output) -> String {
    assert!(out.status.success(), "{}", stderr(out));
    stdout(out)
}

/// Fails the test unless the run failed; returns its stderr (the message to check).
#[track_caller]
pub fn assert_failure(out: &Output) -> String {
    assert!(!out.status.success(), "expected a failure");
    stderr(out)
}

/// A fresh empty directory `<test>-<name>` under the target's test folder (kept for inspection
/// after a failure; `test` tells the test files apart).
pub fn scratch(test: &str, name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{test}-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A scratch directory removed when the test ends.
pub struct Scratch(PathBuf);

impl Scratch {
    /// A new directory `<tag>-<pid>` under the system's temporary folder.
    pub fn new(tag: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    /// [`Scratch::path`] as a command-line argument.
    pub fn s(&self, name: &str) -> String {
        self.path(name).display().to_string()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Waits until the text file at `path` has a line (a sweep's first stored point), failing the
/// test when `child` exits first or nothing comes within `timeout`.
#[track_caller]
pub fn wait_for_first_line(child: &mut Child, path: &Path, timeout: Duration) {
    let start = Instant::now();
    while lines(path).is_empty() {
        assert!(
            start.elapsed() < timeout,
            "no line in {} within {timeout:?}",
            path.display()
        );
        if let Some(status) = child.try_wait().unwrap() {
            panic!("the command exited early ({status})");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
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
