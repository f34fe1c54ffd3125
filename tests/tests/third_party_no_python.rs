//! A pythonfmu FMU where no Python runtime can be found: the error names the unresolved symbol
//! and the fix (and nothing crashes). One test in its own binary: it empties PATH, which is
//! process-wide, after the corpus is built (by the absolute `FMPY_PYTHON`), so the importer finds
//! no `python3` to load libpython from.

mod common;

use common::pythonfmu::corpus;
use fmi_host::Fmu;

#[test]
fn without_a_python_on_path_the_error_names_the_symbol_and_the_fix() {
    let Some(corpus) = corpus() else { return };
    assert!(
        std::env::var_os("LD_PRELOAD").is_none(),
        "run without LD_PRELOAD (a preloaded libpython would resolve the FMU)"
    );
    std::env::set_var("PATH", "");
    let error = format!("{:#}", Fmu::open(corpus.fmu("lag")).err().unwrap());
    for needle in [
        "needs the Python runtime from its host (undefined symbol ",
        "there is no python3 (or python) on PATH",
        "Fix: put a Python 3 with a shared libpython first on PATH",
        "LD_PRELOAD=",
    ] {
        assert!(error.contains(needle), "{needle:?} not in: {error}");
    }
    assert!(fmi_host::loaded_python_runtime().is_none());
}
