//! The third-party corpus: FMUs built in the test run with pythonfmu (PyPI, in the venv of
//! `FMPY_PYTHON`, installed by scripts/ensure-deps.sh) from the Python models in
//! tests/fixtures/pythonfmu/: a first-order lag with a tunable time constant (`lag`), a
//! feed-through (`feedthrough`), Integer and Boolean parameters and outputs (`intbool`). Every
//! model has the Real input `force_cmd` and the Real output `force` (a drive for the stage).

use super::fmpy_python;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The models of tests/fixtures/pythonfmu/, by name (= the class and the modelIdentifier).
pub const MODELS: [&str; 3] = ["lag", "feedthrough", "intbool"];

/// The built corpus: the Python that built it and (model name, FMU path).
pub struct Corpus {
    pub python: PathBuf,
    pub fmus: Vec<(&'static str, PathBuf)>,
}

impl Corpus {
    pub fn fmu(&self, name: &str) -> &Path {
        &self
            .fmus
            .iter()
            .find(|(n, _)| *n == name)
            .expect("in the corpus")
            .1
    }
}

/// Every model built once per test binary (pythonfmu takes about a second per FMU) into the
/// cargo test scratch folder; `None` with SKIP_FMPY=1.
pub fn corpus() -> Option<&'static Corpus> {
    static CORPUS: OnceLock<Option<Corpus>> = OnceLock::new();
    CORPUS
        .get_or_init(|| {
            let python = fmpy_python()?;
            let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
                .join(format!("pythonfmu-{}", env!("CARGO_CRATE_NAME")));
            // A fresh folder: the FMUs come from this run's pythonfmu, not an earlier one.
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).unwrap();
            let fmus = MODELS
                .into_iter()
                .map(|name| (name, build_fmu(&python, &dir, name)))
                .collect();
            Some(Corpus { python, fmus })
        })
        .as_ref()
}

/// `python -m pythonfmu build -f <model>.py -d dir`: dir/<model>.fmu.
fn build_fmu(python: &Path, dir: &Path, name: &str) -> PathBuf {
    let source = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/pythonfmu")
        .join(format!("{name}.py"));
    let script = dir.join(format!("{name}.py"));
    std::fs::copy(&source, &script).unwrap();
    let output = std::process::Command::new(python)
        .args(["-m", "pythonfmu", "build", "-f"])
        .arg(&script)
        .arg("-d")
        .arg(dir)
        .output()
        .expect("runs FMPY_PYTHON");
    assert!(
        output.status.success(),
        "pythonfmu build {name} failed (is pythonfmu installed in FMPY_PYTHON's venv? run \
         scripts/ensure-deps.sh):\n{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    let fmu = dir.join(format!("{name}.fmu"));
    assert!(fmu.is_file(), "pythonfmu wrote no {}", fmu.display());
    fmu
}
