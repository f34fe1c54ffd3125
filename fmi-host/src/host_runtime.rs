//! The runtime some FMU binaries expect their host process to provide.
//!
//! pythonfmu (PyPI) builds FMUs whose binary calls the CPython C API but does not link libpython:
//! it expects to be loaded into a Python process (as in fmpy, where the interpreter is the host).
//! Loaded into this tool, `dlopen` fails with `undefined symbol: Py...`. Then, once per process,
//! [`python_runtime`] loads the libpython of the `python3` on `PATH` with `RTLD_GLOBAL` (so the
//! FMU's references resolve against it) and initializes the interpreter itself, without Python's
//! signal handlers, never finalizing it:
//!
//! - the interpreter is the one on `PATH`, which is also where an embedded CPython looks for its
//!   prefix (its default program name is `python3`), so the FMU's Python code sees that
//!   interpreter's standard library and, with an activated venv, the venv's packages;
//! - initializing it here (instead of letting the first pythonfmu instance do it) makes every
//!   pythonfmu FMU see an interpreter that is already running, as under fmpy: none of them
//!   finalizes it while another still uses it, and Ctrl-C stays this tool's.
//!
//! Nothing is loaded for FMUs that resolve on their own (ours, the Reference FMUs, ...).

use std::ffi::c_int;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The symbol a failed `dlopen` names (`...: undefined symbol: NAME`).
pub(crate) fn undefined_symbol(dlopen_error: &str) -> Option<&str> {
    let (_, rest) = dlopen_error.split_once("undefined symbol: ")?;
    let symbol = rest.split(|c: char| c.is_whitespace() || c == ',').next()?;
    (!symbol.is_empty()).then_some(symbol)
}

/// Whether `symbol` belongs to the CPython C API.
pub(crate) fn is_python_symbol(symbol: &str) -> bool {
    symbol.starts_with("Py") || symbol.starts_with("_Py")
}

/// The Python runtime of this process: loaded and initialized on first use, then kept (the
/// library is never unloaded, the interpreter never finalized). `Err` says why it could not be.
pub(crate) fn python_runtime() -> Result<&'static PythonRuntime, String> {
    RUNTIME
        .get_or_init(PythonRuntime::load)
        .as_ref()
        .map_err(Clone::clone)
}

static RUNTIME: OnceLock<Result<PythonRuntime, String>> = OnceLock::new();

/// The Python runtime this process loaded for FMUs that need one: (the interpreter found on
/// `PATH`, its libpython); `None` when no FMU needed it (or it could not be loaded).
pub fn loaded_python_runtime() -> Option<(&'static Path, &'static Path)> {
    match RUNTIME.get()? {
        Ok(runtime) => Some((&runtime.interpreter, &runtime.library)),
        Err(_) => None,
    }
}

/// A libpython loaded with `RTLD_GLOBAL` and its interpreter running.
pub(crate) struct PythonRuntime {
    interpreter: PathBuf,
    library: PathBuf,
    // Never dropped: the FMUs' references into it must stay valid for the life of the process.
    _library: libloading::os::unix::Library,
}

impl PythonRuntime {
    fn load() -> Result<PythonRuntime, String> {
        let interpreter = find_on_path(&["python3", "python"])
            .ok_or_else(|| "there is no python3 (or python) on PATH".to_string())?;
        let candidates = library_candidates(&interpreter)?;
        let mut tried = Vec::new();
        for candidate in &candidates {
            // SAFETY: loading libpython runs its initializers only (no interpreter start).
            let opened = unsafe {
                libloading::os::unix::Library::open(
                    Some(candidate),
                    libloading::os::unix::RTLD_NOW | libloading::os::unix::RTLD_GLOBAL,
                )
            };
            match opened {
                Ok(library) => {
                    start_interpreter(&library)?;
                    return Ok(PythonRuntime {
                        interpreter,
                        library: candidate.clone(),
                        _library: library,
                    });
                }
                Err(e) => tried.push(format!("{}: {e}", candidate.display())),
            }
        }
        Err(format!(
            "{} has no loadable shared libpython (tried {})",
            interpreter.display(),
            if tried.is_empty() {
                "nothing: it reports no shared library".to_string()
            } else {
                tried.join("; ")
            }
        ))
    }
}

/// The first of `names` that is an executable file in a `PATH` directory.
fn find_on_path(names: &[&str]) -> Option<PathBuf> {
    use std::os::unix::fs::PermissionsExt;
    let path = std::env::var_os("PATH")?;
    names.iter().find_map(|name| {
        std::env::split_paths(&path)
            .map(|dir| dir.join(name))
            .find(|file| {
                std::fs::metadata(file)
                    .is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
            })
    })
}

/// Where `interpreter`'s shared libpython may be, most specific first (sysconfig's LIBDIR,
/// Debian's multiarch directory under it, then the bare name for the loader's search path).
fn library_candidates(interpreter: &Path) -> Result<Vec<PathBuf>, String> {
    const QUERY: &str = "import sysconfig as s\n\
        for k in ('LIBDIR', 'MULTIARCH', 'INSTSONAME', 'LDLIBRARY'):\n    print(s.get_config_var(k) or '')";
    let output = Command::new(interpreter)
        .args(["-c", QUERY])
        .output()
        .map_err(|e| format!("cannot run {}: {e}", interpreter.display()))?;
    if !output.status.success() {
        return Err(format!(
            "{} -c 'import sysconfig' failed: {}",
            interpreter.display(),
            String::from_utf8_lossy(&output.stderr).trim()
        ));
    }
    let text = String::from_utf8_lossy(&output.stdout);
    let fields: Vec<&str> = text.lines().map(str::trim).collect();
    let [libdir, multiarch, soname, ldlibrary] = fields[..] else {
        return Err(format!("{} reports no sysconfig", interpreter.display()));
    };
    let names: Vec<&str> = [soname, ldlibrary]
        .into_iter()
        .filter(|n| n.contains(".so"))
        .collect();
    let mut candidates = Vec::new();
    for name in &names {
        for dir in [
            Path::new(libdir).to_path_buf(),
            Path::new(libdir).join(multiarch),
        ] {
            let file = dir.join(name);
            if !libdir.is_empty() && file.is_file() && !candidates.contains(&file) {
                candidates.push(file);
            }
        }
    }
    candidates.extend(names.iter().map(PathBuf::from));
    Ok(candidates)
}

/// Starts the interpreter of `library` unless it runs already: `Py_InitializeEx(0)` (no signal
/// handlers), then `PyEval_SaveThread` so that the FMUs' threads can take the GIL.
fn start_interpreter(library: &libloading::os::unix::Library) -> Result<(), String> {
    type IsInitialized = unsafe extern "C" fn() -> c_int;
    type InitializeEx = unsafe extern "C" fn(c_int);
    type SaveThread = unsafe extern "C" fn() -> *mut std::ffi::c_void;
    let missing = |e: libloading::Error| format!("libpython lacks a function: {e}");
    // SAFETY: the signatures are CPython's (Python.h, stable since 3.2); the interpreter is
    // started at most once (the caller is the OnceLock) and its thread state is never restored,
    // so the GIL stays free for the FMUs, which take it with PyGILState_Ensure.
    unsafe {
        let is_initialized = library
            .get::<IsInitialized>(b"Py_IsInitialized\0")
            .map_err(missing)?;
        let initialize = library
            .get::<InitializeEx>(b"Py_InitializeEx\0")
            .map_err(missing)?;
        let save_thread = library
            .get::<SaveThread>(b"PyEval_SaveThread\0")
            .map_err(missing)?;
        if is_initialized() == 0 {
            initialize(0);
            if is_initialized() == 0 {
                return Err("Py_InitializeEx did not start the interpreter".into());
            }
            save_thread();
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_unresolved_symbol_is_read_from_the_loader_message() {
        let message = "/tmp/x/binaries/linux64/lag.so: undefined symbol: _Py_NoneStruct";
        assert_eq!(undefined_symbol(message), Some("_Py_NoneStruct"));
        assert!(is_python_symbol("_Py_NoneStruct") && is_python_symbol("PyFloat_AsDouble"));
        assert!(!is_python_symbol("cblas_dgemm"));
        assert_eq!(
            undefined_symbol("x.so: cannot open shared object file"),
            None
        );
    }
}
