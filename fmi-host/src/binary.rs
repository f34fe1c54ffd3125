//! The FMI 2.0 Co-Simulation C API of a loaded FMU binary (libloading), and a safe wrapper around
//! one instance of it that enforces the status rules of FMI 2.0 section 2.1.3:
//! Warning -> logged, go on; Discard -> the step stops with an error (the instance stays usable
//! and is terminated and freed on drop); Error -> fmi2FreeInstance at once (the FMI 2.0 state
//! machine allows no fmi2Terminate in its error state); Fatal -> no further call, not even
//! fmi2FreeInstance.

use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use fmi2_abi::{
    fmi2Boolean, fmi2CallbackFunctions, fmi2Component, fmi2FMUstate, fmi2Integer, fmi2Real,
    fmi2Status, fmi2StatusCode, fmi2StatusKind, fmi2String, fmi2Type, fmi2ValueReference,
};

/// The componentEnvironment the shim reads: the Rust sink and its context (see logger_shim.c).
#[repr(C)]
struct LogSink {
    log: extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char),
    context: *mut c_void,
}

extern "C" {
    fn stage_fmi2_logger(
        env: *mut c_void,
        instance: *const c_char,
        status: fmi2Status,
        category: *const c_char,
        message: *const c_char,
        ...
    );
    fn stage_fmi2_allocate(n_objects: usize, size: usize) -> *mut c_void;
    fn stage_fmi2_free(object: *mut c_void);
}

/// An FMI status (fmi2Status).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Status {
    Ok,
    Warning,
    Discard,
    Error,
    Fatal,
    Pending,
}

impl Status {
    fn from_raw(raw: fmi2StatusCode) -> Status {
        match fmi2Status::from_code(raw) {
            Some(fmi2Status::fmi2OK) => Status::Ok,
            Some(fmi2Status::fmi2Warning) => Status::Warning,
            Some(fmi2Status::fmi2Discard) => Status::Discard,
            Some(fmi2Status::fmi2Error) => Status::Error,
            Some(fmi2Status::fmi2Pending) => Status::Pending,
            // Any other value is a broken FMU: treat it as the worst case.
            Some(fmi2Status::fmi2Fatal) | None => Status::Fatal,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Status::Ok => fmi2Status::fmi2OK,
            Status::Warning => fmi2Status::fmi2Warning,
            Status::Discard => fmi2Status::fmi2Discard,
            Status::Error => fmi2Status::fmi2Error,
            Status::Fatal => fmi2Status::fmi2Fatal,
            Status::Pending => fmi2Status::fmi2Pending,
        }
        .name()
    }
}

/// One message the FMU logged.
#[derive(Debug, Clone, PartialEq)]
pub struct LogRecord {
    pub status: Status,
    pub category: String,
    pub message: String,
}

/// An FMI call that did not return fmi2OK/fmi2Warning, with what the FMU logged for it.
#[derive(Debug, Clone, PartialEq)]
pub struct CallError {
    pub function: &'static str,
    pub status: Status,
    pub messages: Vec<String>,
}

impl fmt::Display for CallError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} returned {}", self.function, self.status.name())?;
        match self.status {
            Status::Discard => write!(f, " (the FMU refused the step; stepping stopped)")?,
            Status::Error => write!(f, " (the instance was freed)")?,
            Status::Fatal => write!(f, " (the FMU is unusable; no further calls made)")?,
            _ => {}
        }
        if !self.messages.is_empty() {
            write!(f, ": {}", self.messages.join("; "))?;
        }
        Ok(())
    }
}

impl std::error::Error for CallError {}

/// Why an FMU binary could not be used. The loader's own reason is the error's source, so `{:#}`
/// prints it.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// dlopen refused the library.
    #[error("cannot load FMU binary {}", path.display())]
    Open {
        path: PathBuf,
        #[source]
        source: libloading::Error,
    },
    /// The binary expects its host process to define `symbol` (dlopen names the first missing
    /// one), and it is not a runtime this importer can provide.
    #[error(
        "cannot load FMU binary {}: it expects its host process to provide the symbol \
         {symbol} (the FMU was built to be loaded into another program); start the tool with \
         LD_PRELOAD=<the library that defines {symbol}>",
        path.display()
    )]
    HostSymbol { path: PathBuf, symbol: String },
    /// The binary calls the Python C API without linking libpython (a pythonfmu FMU) and no
    /// Python runtime could be loaded for it.
    #[error(
        "cannot load FMU binary {}: it needs the Python runtime from its host (undefined \
         symbol {symbol}; FMUs built with pythonfmu do), and none could be loaded: {reason}. \
         Fix: put a Python 3 with a shared libpython first on PATH (`python3 -c \"import \
         sysconfig; print(sysconfig.get_config_var('INSTSONAME'))\"` names it; on Debian: apt \
         install libpython3-dev), or start the tool with LD_PRELOAD=/path/to/libpython3.X.so.1.0",
        path.display()
    )]
    NeedsPython {
        path: PathBuf,
        symbol: String,
        reason: String,
    },
    /// One of the 34 FMI 2.0 CS functions is missing (importers refuse such a binary, as fmpy does).
    #[error("{} does not export {function}", path.display())]
    MissingFunction {
        path: PathBuf,
        function: &'static str,
        #[source]
        source: libloading::Error,
    },
}

/// `dlopen(path, RTLD_NOW | RTLD_LOCAL)`: every reference resolved at once (as fmpy's ctypes
/// does), so a missing symbol is an error here and not a process abort at the first call.
fn open_now(path: &Path) -> Result<libloading::Library, libloading::Error> {
    use libloading::os::unix::{Library, RTLD_LOCAL, RTLD_NOW};
    // SAFETY: loading runs the library's initializers; an FMU binary is trusted code here just
    // as in every FMI importer.
    unsafe { Library::open(Some(path), RTLD_NOW | RTLD_LOCAL) }.map(Into::into)
}

/// Opens the binary; one that needs the Python runtime from its host gets it (see
/// `host_runtime`), other unresolved symbols are named.
fn open_library(path: &Path) -> Result<libloading::Library, LoadError> {
    let first = match open_now(path) {
        Ok(library) => return Ok(library),
        Err(e) => e,
    };
    // libloading shows dlerror()'s text as the error's source.
    let mut message = first.to_string();
    let mut source = std::error::Error::source(&first);
    while let Some(cause) = source {
        message.push_str(&format!(": {cause}"));
        source = cause.source();
    }
    let Some(symbol) = crate::host_runtime::undefined_symbol(&message) else {
        return Err(LoadError::Open {
            path: path.to_path_buf(),
            source: first,
        });
    };
    if !crate::host_runtime::is_python_symbol(symbol) {
        return Err(LoadError::HostSymbol {
            path: path.to_path_buf(),
            symbol: symbol.to_string(),
        });
    }
    crate::host_runtime::python_runtime().map_err(|reason| LoadError::NeedsPython {
        path: path.to_path_buf(),
        symbol: symbol.to_string(),
        reason,
    })?;
    open_now(path).map_err(|source| LoadError::Open {
        path: path.to_path_buf(),
        source,
    })
}

macro_rules! fmi2_api {
    ($( $field:ident : $symbol:literal => fn($($arg:ty),*) $(-> $ret:ty)? ;)*) => {
        /// Every function of the FMI 2.0 CS API, resolved from the binary. All are resolved so
        /// that a binary missing any is refused (as fmpy does), though not all are called.
        #[allow(dead_code)]
        struct Api {
            $( $field: unsafe extern "C" fn($($arg),*) $(-> $ret)?, )*
        }

        /// The names of the 34 FMI 2.0 Co-Simulation functions.
        pub const FMI2_CS_FUNCTIONS: &[&str] = &[$($symbol),*];

        impl Api {
            fn load(library: &libloading::Library, path: &Path) -> Result<Api, LoadError> {
                // SAFETY: each symbol is given the signature of fmi2Functions.h; the pointers stay
                // valid while `library` is loaded, which the owning `Binary` guarantees.
                unsafe {
                    Ok(Api {
                        $( $field: *library
                            .get::<unsafe extern "C" fn($($arg),*) $(-> $ret)?>(concat!($symbol, "\0").as_bytes())
                            .map_err(|source| LoadError::MissingFunction {
                                path: path.to_path_buf(),
                                function: $symbol,
                                source,
                            })?, )*
                    })
                }
            }
        }
    };
}

fmi2_api! {
    get_types_platform: "fmi2GetTypesPlatform" => fn() -> *const c_char;
    get_version: "fmi2GetVersion" => fn() -> *const c_char;
    set_debug_logging: "fmi2SetDebugLogging" => fn(fmi2Component, c_int, usize, *const *const c_char) -> fmi2StatusCode;
    instantiate: "fmi2Instantiate" => fn(*const c_char, fmi2Type, *const c_char, *const c_char, *const fmi2CallbackFunctions, fmi2Boolean, fmi2Boolean) -> fmi2Component;
    free_instance: "fmi2FreeInstance" => fn(fmi2Component);
    setup_experiment: "fmi2SetupExperiment" => fn(fmi2Component, c_int, f64, f64, c_int, f64) -> fmi2StatusCode;
    enter_initialization_mode: "fmi2EnterInitializationMode" => fn(fmi2Component) -> fmi2StatusCode;
    exit_initialization_mode: "fmi2ExitInitializationMode" => fn(fmi2Component) -> fmi2StatusCode;
    terminate: "fmi2Terminate" => fn(fmi2Component) -> fmi2StatusCode;
    reset: "fmi2Reset" => fn(fmi2Component) -> fmi2StatusCode;
    get_real: "fmi2GetReal" => fn(fmi2Component, *const fmi2ValueReference, usize, *mut fmi2Real) -> fmi2StatusCode;
    get_integer: "fmi2GetInteger" => fn(fmi2Component, *const fmi2ValueReference, usize, *mut fmi2Integer) -> fmi2StatusCode;
    get_boolean: "fmi2GetBoolean" => fn(fmi2Component, *const fmi2ValueReference, usize, *mut fmi2Boolean) -> fmi2StatusCode;
    get_string: "fmi2GetString" => fn(fmi2Component, *const fmi2ValueReference, usize, *mut fmi2String) -> fmi2StatusCode;
    set_real: "fmi2SetReal" => fn(fmi2Component, *const fmi2ValueReference, usize, *const fmi2Real) -> fmi2StatusCode;
    set_integer: "fmi2SetInteger" => fn(fmi2Component, *const fmi2ValueReference, usize, *const fmi2Integer) -> fmi2StatusCode;
    set_boolean: "fmi2SetBoolean" => fn(fmi2Component, *const fmi2ValueReference, usize, *const fmi2Boolean) -> fmi2StatusCode;
    set_string: "fmi2SetString" => fn(fmi2Component, *const fmi2ValueReference, usize, *const *const c_char) -> fmi2StatusCode;
    get_fmu_state: "fmi2GetFMUstate" => fn(fmi2Component, *mut fmi2FMUstate) -> fmi2StatusCode;
    set_fmu_state: "fmi2SetFMUstate" => fn(fmi2Component, fmi2FMUstate) -> fmi2StatusCode;
    free_fmu_state: "fmi2FreeFMUstate" => fn(fmi2Component, *mut fmi2FMUstate) -> fmi2StatusCode;
    serialized_fmu_state_size: "fmi2SerializedFMUstateSize" => fn(fmi2Component, fmi2FMUstate, *mut usize) -> fmi2StatusCode;
    serialize_fmu_state: "fmi2SerializeFMUstate" => fn(fmi2Component, fmi2FMUstate, *mut c_char, usize) -> fmi2StatusCode;
    deserialize_fmu_state: "fmi2DeSerializeFMUstate" => fn(fmi2Component, *const c_char, usize, *mut fmi2FMUstate) -> fmi2StatusCode;
    get_directional_derivative: "fmi2GetDirectionalDerivative" => fn(fmi2Component, *const fmi2ValueReference, usize, *const fmi2ValueReference, usize, *const fmi2Real, *mut fmi2Real) -> fmi2StatusCode;
    set_real_input_derivatives: "fmi2SetRealInputDerivatives" => fn(fmi2Component, *const fmi2ValueReference, usize, *const c_int, *const fmi2Real) -> fmi2StatusCode;
    get_real_output_derivatives: "fmi2GetRealOutputDerivatives" => fn(fmi2Component, *const fmi2ValueReference, usize, *const c_int, *mut fmi2Real) -> fmi2StatusCode;
    do_step: "fmi2DoStep" => fn(fmi2Component, f64, f64, fmi2Boolean) -> fmi2StatusCode;
    cancel_step: "fmi2CancelStep" => fn(fmi2Component) -> fmi2StatusCode;
    get_status: "fmi2GetStatus" => fn(fmi2Component, fmi2StatusKind, *mut fmi2StatusCode) -> fmi2StatusCode;
    get_real_status: "fmi2GetRealStatus" => fn(fmi2Component, fmi2StatusKind, *mut fmi2Real) -> fmi2StatusCode;
    get_integer_status: "fmi2GetIntegerStatus" => fn(fmi2Component, fmi2StatusKind, *mut c_int) -> fmi2StatusCode;
    get_boolean_status: "fmi2GetBooleanStatus" => fn(fmi2Component, fmi2StatusKind, *mut c_int) -> fmi2StatusCode;
    get_string_status: "fmi2GetStringStatus" => fn(fmi2Component, fmi2StatusKind, *mut *const c_char) -> fmi2StatusCode;
}

/// A loaded FMU binary with all 34 functions resolved. Unloaded when the last user drops it.
pub struct Binary {
    api: Api,
    // Declared after `api` so the function pointers are dropped before the library unloads.
    _library: libloading::Library,
}

impl Binary {
    /// Loads the shared library at `path` and resolves every FMI 2.0 CS function; a missing one
    /// is an error naming it.
    pub fn load(path: &Path) -> Result<Arc<Binary>, LoadError> {
        let library = open_library(path)?;
        let api = Api::load(&library, path)?;
        Ok(Arc::new(Binary {
            api,
            _library: library,
        }))
    }

    /// `fmi2GetVersion()` ("2.0" for FMI 2.0 binaries).
    pub fn version(&self) -> String {
        // SAFETY: returns a static NUL-terminated string (FMI 2.0 section 2.1.4).
        unsafe { c_text((self.api.get_version)()) }
    }

    /// `fmi2GetTypesPlatform()` ("default").
    pub fn types_platform(&self) -> String {
        // SAFETY: as for `version`.
        unsafe { c_text((self.api.get_types_platform)()) }
    }
}

unsafe fn c_text(p: *const c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        CStr::from_ptr(p).to_string_lossy().into_owned()
    }
}

/// Where an instance is in its life (FMI 2.0 CS state machine, as far as the importer needs it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Instantiated,
    Initialization,
    Stepping,
    Terminated,
    /// fmi2Error: terminated and freed already.
    Freed,
    /// fmi2Fatal: no further calls at all.
    Dead,
}

type SharedLog = Arc<Mutex<Vec<LogRecord>>>;

extern "C" fn receive_log(
    context: *mut c_void,
    _instance: *const c_char,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    // No panic may unwind into the FMU's C frames.
    let _ = std::panic::catch_unwind(|| {
        // SAFETY: `context` is the `SharedLog` the instance keeps alive for its whole life; the
        // strings are NUL-terminated for the duration of the call (or NULL).
        let log = unsafe { &*(context as *const Mutex<Vec<LogRecord>>) };
        let record = LogRecord {
            status: Status::from_raw(status),
            category: unsafe { c_text(category) },
            message: unsafe { c_text(message) },
        };
        if let Ok(mut records) = log.lock() {
            records.push(record);
        }
    });
}

/// Parameters of `fmi2Instantiate`.
pub struct InstanceSpec<'a> {
    pub instance_name: &'a str,
    pub guid: &'a str,
    /// `file:///...` URI of the extracted resources folder.
    pub resource_uri: &'a str,
    pub logging_on: bool,
}

/// An FMU state snapshot (fmi2FMUstate) owned by the instance that made it.
pub struct FmuState {
    pointer: fmi2FMUstate,
}

/// One co-simulation instance. Not `Send`: FMI 2.0 instances are not thread-safe.
pub struct Instance {
    binary: Arc<Binary>,
    component: fmi2Component,
    phase: Phase,
    log: SharedLog,
    /// Log messages already attached to an error or warning.
    reported: usize,
    // Kept alive (stable addresses) until fmi2FreeInstance: the FMU may hold pointers to them.
    _callbacks: Box<fmi2CallbackFunctions>,
    _sink: Box<LogSink>,
    live_states: Vec<fmi2FMUstate>,
}

impl Instance {
    /// fmi2Instantiate as Co-Simulation; NULL gives an error with what the FMU logged.
    pub fn new(binary: Arc<Binary>, spec: &InstanceSpec<'_>) -> Result<Instance, CallError> {
        let log: SharedLog = Arc::new(Mutex::new(Vec::new()));
        let sink = Box::new(LogSink {
            log: receive_log,
            context: Arc::as_ptr(&log) as *mut c_void,
        });
        let callbacks = Box::new(fmi2CallbackFunctions {
            logger: Some(stage_fmi2_logger),
            allocateMemory: Some(stage_fmi2_allocate),
            freeMemory: Some(stage_fmi2_free),
            stepFinished: None,
            componentEnvironment: &*sink as *const LogSink as *mut c_void,
        });
        let text = |s: &str| CString::new(s).unwrap_or_default();
        let (name, guid, uri) = (
            text(spec.instance_name),
            text(spec.guid),
            text(spec.resource_uri),
        );
        const CO_SIMULATION: c_int = 1;
        // SAFETY: every pointer is valid for the call; `callbacks` and `sink` live as long as the
        // instance (they are moved into it below).
        let component = unsafe {
            (binary.api.instantiate)(
                name.as_ptr(),
                CO_SIMULATION,
                guid.as_ptr(),
                uri.as_ptr(),
                &*callbacks,
                0,
                c_int::from(spec.logging_on),
            )
        };
        let mut instance = Instance {
            binary,
            component,
            phase: Phase::Instantiated,
            log,
            reported: 0,
            _callbacks: callbacks,
            _sink: sink,
            live_states: Vec::new(),
        };
        if component.is_null() {
            instance.phase = Phase::Dead;
            return Err(CallError {
                function: "fmi2Instantiate",
                status: Status::Error,
                messages: instance.take_messages(),
            });
        }
        Ok(instance)
    }

    /// Everything the FMU logged so far.
    pub fn log(&self) -> Vec<LogRecord> {
        self.log.lock().map(|l| l.clone()).unwrap_or_default()
    }

    fn take_messages(&mut self) -> Vec<String> {
        let records = self.log();
        let fresh = records[self.reported.min(records.len())..]
            .iter()
            .map(|r| format!("[{}] {}", r.category, r.message))
            .collect();
        self.reported = records.len();
        fresh
    }

    fn usable(&self, function: &'static str) -> Result<(), CallError> {
        match self.phase {
            Phase::Freed | Phase::Dead => Err(CallError {
                function,
                status: if self.phase == Phase::Dead {
                    Status::Fatal
                } else {
                    Status::Error
                },
                messages: vec!["the instance is no longer usable after an earlier failure".into()],
            }),
            _ => Ok(()),
        }
    }

    /// Applies the status rules to the result of `function`.
    fn check(&mut self, function: &'static str, raw: fmi2StatusCode) -> Result<(), CallError> {
        let status = Status::from_raw(raw);
        match status {
            Status::Ok => Ok(()),
            Status::Warning => {
                for message in self.take_messages() {
                    eprintln!("warning: {function}: {message}");
                }
                Ok(())
            }
            Status::Discard | Status::Pending => Err(CallError {
                function,
                status,
                messages: self.take_messages(),
            }),
            Status::Error => {
                let messages = self.take_messages();
                self.free_after_error();
                Err(CallError {
                    function,
                    status,
                    messages,
                })
            }
            Status::Fatal => {
                self.phase = Phase::Dead;
                Err(CallError {
                    function,
                    status,
                    messages: self.take_messages(),
                })
            }
        }
    }

    /// fmi2FreeInstance without fmi2Terminate, which the error state forbids.
    fn free_after_error(&mut self) {
        if matches!(self.phase, Phase::Initialization | Phase::Stepping) {
            self.phase = Phase::Terminated;
        }
        self.terminate_and_free();
    }

    fn terminate_and_free(&mut self) {
        if matches!(self.phase, Phase::Freed | Phase::Dead) {
            return;
        }
        // SAFETY: the component is live (phase not Freed/Dead); states are freed before it.
        unsafe {
            for mut state in std::mem::take(&mut self.live_states) {
                (self.binary.api.free_fmu_state)(self.component, &mut state);
            }
            if matches!(self.phase, Phase::Initialization | Phase::Stepping) {
                (self.binary.api.terminate)(self.component);
            }
            (self.binary.api.free_instance)(self.component);
        }
        self.component = std::ptr::null_mut();
        self.phase = Phase::Freed;
    }

    /// fmi2SetDebugLogging(loggingOn, categories).
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Result<(), CallError> {
        self.usable("fmi2SetDebugLogging")?;
        let owned: Vec<CString> = categories
            .iter()
            .map(|c| CString::new(*c).unwrap_or_default())
            .collect();
        let pointers: Vec<*const c_char> = owned.iter().map(|c| c.as_ptr()).collect();
        // SAFETY: `pointers` holds `pointers.len()` valid C strings for the call.
        let raw = unsafe {
            (self.binary.api.set_debug_logging)(
                self.component,
                c_int::from(on),
                pointers.len(),
                pointers.as_ptr(),
            )
        };
        self.check("fmi2SetDebugLogging", raw)
    }

    /// fmi2SetupExperiment(no tolerance, start, optional stop) + fmi2EnterInitializationMode.
    pub fn enter_initialization(
        &mut self,
        start_time_s: f64,
        stop_time_s: Option<f64>,
    ) -> Result<(), CallError> {
        self.usable("fmi2SetupExperiment")?;
        // SAFETY: live component.
        let raw = unsafe {
            (self.binary.api.setup_experiment)(
                self.component,
                0,
                0.0,
                start_time_s,
                c_int::from(stop_time_s.is_some()),
                stop_time_s.unwrap_or(0.0),
            )
        };
        self.check("fmi2SetupExperiment", raw)?;
        // SAFETY: live component.
        let raw = unsafe { (self.binary.api.enter_initialization_mode)(self.component) };
        self.check("fmi2EnterInitializationMode", raw)?;
        self.phase = Phase::Initialization;
        Ok(())
    }

    /// fmi2ExitInitializationMode: from here on the instance steps.
    pub fn exit_initialization(&mut self) -> Result<(), CallError> {
        self.usable("fmi2ExitInitializationMode")?;
        // SAFETY: live component.
        let raw = unsafe { (self.binary.api.exit_initialization_mode)(self.component) };
        self.check("fmi2ExitInitializationMode", raw)?;
        self.phase = Phase::Stepping;
        Ok(())
    }

    /// fmi2DoStep(t, h, noSetFMUStatePriorToCurrentPoint = false).
    pub fn do_step(&mut self, current_time_s: f64, step_s: f64) -> Result<(), CallError> {
        self.usable("fmi2DoStep")?;
        // SAFETY: live component.
        let raw = unsafe { (self.binary.api.do_step)(self.component, current_time_s, step_s, 0) };
        self.check("fmi2DoStep", raw)
    }

    pub fn get_real(&mut self, references: &[u32], values: &mut [f64]) -> Result<(), CallError> {
        self.usable("fmi2GetReal")?;
        same_length("fmi2GetReal", references.len(), values.len())?;
        // SAFETY: both buffers hold `references.len()` elements.
        let raw = unsafe {
            (self.binary.api.get_real)(
                self.component,
                references.as_ptr(),
                references.len(),
                values.as_mut_ptr(),
            )
        };
        self.check("fmi2GetReal", raw)
    }

    pub fn set_real(&mut self, references: &[u32], values: &[f64]) -> Result<(), CallError> {
        self.usable("fmi2SetReal")?;
        same_length("fmi2SetReal", references.len(), values.len())?;
        // SAFETY: both buffers hold `references.len()` elements.
        let raw = unsafe {
            (self.binary.api.set_real)(
                self.component,
                references.as_ptr(),
                references.len(),
                values.as_ptr(),
            )
        };
        self.check("fmi2SetReal", raw)
    }

    pub fn get_integer(&mut self, references: &[u32], values: &mut [i32]) -> Result<(), CallError> {
        self.usable("fmi2GetInteger")?;
        same_length("fmi2GetInteger", references.len(), values.len())?;
        // SAFETY: both buffers hold `references.len()` elements (fmi2Integer is a C int).
        let raw = unsafe {
            (self.binary.api.get_integer)(
                self.component,
                references.as_ptr(),
                references.len(),
                values.as_mut_ptr(),
            )
        };
        self.check("fmi2GetInteger", raw)
    }

    pub fn set_integer(&mut self, references: &[u32], values: &[i32]) -> Result<(), CallError> {
        self.usable("fmi2SetInteger")?;
        same_length("fmi2SetInteger", references.len(), values.len())?;
        // SAFETY: both buffers hold `references.len()` elements.
        let raw = unsafe {
            (self.binary.api.set_integer)(
                self.component,
                references.as_ptr(),
                references.len(),
                values.as_ptr(),
            )
        };
        self.check("fmi2SetInteger", raw)
    }

    pub fn get_boolean(
        &mut self,
        references: &[u32],
        values: &mut [bool],
    ) -> Result<(), CallError> {
        self.usable("fmi2GetBoolean")?;
        same_length("fmi2GetBoolean", references.len(), values.len())?;
        let mut raw_values = vec![0 as c_int; values.len()];
        // SAFETY: both buffers hold `references.len()` elements.
        let raw = unsafe {
            (self.binary.api.get_boolean)(
                self.component,
                references.as_ptr(),
                references.len(),
                raw_values.as_mut_ptr(),
            )
        };
        self.check("fmi2GetBoolean", raw)?;
        for (v, r) in values.iter_mut().zip(raw_values) {
            *v = r != 0;
        }
        Ok(())
    }

    pub fn set_boolean(&mut self, references: &[u32], values: &[bool]) -> Result<(), CallError> {
        self.usable("fmi2SetBoolean")?;
        same_length("fmi2SetBoolean", references.len(), values.len())?;
        let raw_values: Vec<c_int> = values.iter().map(|&v| c_int::from(v)).collect();
        // SAFETY: both buffers hold `references.len()` elements.
        let raw = unsafe {
            (self.binary.api.set_boolean)(
                self.component,
                references.as_ptr(),
                references.len(),
                raw_values.as_ptr(),
            )
        };
        self.check("fmi2SetBoolean", raw)
    }

    /// fmi2GetFMUstate: a snapshot this instance can return to.
    pub fn get_state(&mut self) -> Result<FmuState, CallError> {
        self.usable("fmi2GetFMUstate")?;
        let mut pointer: fmi2FMUstate = std::ptr::null_mut();
        // SAFETY: live component, `pointer` is a valid out-parameter.
        let raw = unsafe { (self.binary.api.get_fmu_state)(self.component, &mut pointer) };
        self.check("fmi2GetFMUstate", raw)?;
        self.live_states.push(pointer);
        Ok(FmuState { pointer })
    }

    fn owns(&self, state: &FmuState) -> bool {
        self.live_states.contains(&state.pointer)
    }

    /// fmi2SetFMUstate: returns to a snapshot made by this instance.
    pub fn set_state(&mut self, state: &FmuState) -> Result<(), CallError> {
        self.usable("fmi2SetFMUstate")?;
        if !self.owns(state) {
            return Err(foreign_state("fmi2SetFMUstate", state));
        }
        // SAFETY: the state was made by this live component and not freed.
        let raw = unsafe { (self.binary.api.set_fmu_state)(self.component, state.pointer) };
        self.check("fmi2SetFMUstate", raw)
    }

    /// fmi2FreeFMUstate.
    pub fn free_state(&mut self, state: FmuState) -> Result<(), CallError> {
        self.usable("fmi2FreeFMUstate")?;
        if !self.owns(&state) {
            return Err(foreign_state("fmi2FreeFMUstate", &state));
        }
        self.live_states.retain(|&p| p != state.pointer);
        let mut pointer = state.pointer;
        // SAFETY: the state was made by this live component and not freed.
        let raw = unsafe { (self.binary.api.free_fmu_state)(self.component, &mut pointer) };
        self.check("fmi2FreeFMUstate", raw)
    }

    /// fmi2SerializedFMUstateSize + fmi2SerializeFMUstate.
    pub fn serialize_state(&mut self, state: &FmuState) -> Result<Vec<u8>, CallError> {
        self.usable("fmi2SerializeFMUstate")?;
        if !self.owns(state) {
            return Err(foreign_state("fmi2SerializeFMUstate", state));
        }
        let mut size = 0usize;
        // SAFETY: live component and state; `size` is a valid out-parameter.
        let raw = unsafe {
            (self.binary.api.serialized_fmu_state_size)(self.component, state.pointer, &mut size)
        };
        self.check("fmi2SerializedFMUstateSize", raw)?;
        let mut bytes = vec![0u8; size];
        // SAFETY: `bytes` holds `size` bytes.
        let raw = unsafe {
            (self.binary.api.serialize_fmu_state)(
                self.component,
                state.pointer,
                bytes.as_mut_ptr().cast(),
                size,
            )
        };
        self.check("fmi2SerializeFMUstate", raw)?;
        Ok(bytes)
    }

    /// fmi2DeSerializeFMUstate: a new snapshot from bytes made by `serialize_state`.
    pub fn deserialize_state(&mut self, bytes: &[u8]) -> Result<FmuState, CallError> {
        self.usable("fmi2DeSerializeFMUstate")?;
        let mut pointer: fmi2FMUstate = std::ptr::null_mut();
        // SAFETY: `bytes` is valid for its length; `pointer` is a valid out-parameter.
        let raw = unsafe {
            (self.binary.api.deserialize_fmu_state)(
                self.component,
                bytes.as_ptr().cast(),
                bytes.len(),
                &mut pointer,
            )
        };
        self.check("fmi2DeSerializeFMUstate", raw)?;
        self.live_states.push(pointer);
        Ok(FmuState { pointer })
    }

    /// fmi2Terminate; the instance is freed on drop.
    pub fn terminate(&mut self) -> Result<(), CallError> {
        self.usable("fmi2Terminate")?;
        // SAFETY: live component.
        let raw = unsafe { (self.binary.api.terminate)(self.component) };
        self.check("fmi2Terminate", raw)?;
        self.phase = Phase::Terminated;
        Ok(())
    }

    /// fmi2Reset: back to the instantiated state.
    pub fn reset(&mut self) -> Result<(), CallError> {
        self.usable("fmi2Reset")?;
        // SAFETY: live component.
        let raw = unsafe { (self.binary.api.reset)(self.component) };
        self.check("fmi2Reset", raw)?;
        self.phase = Phase::Instantiated;
        Ok(())
    }

    /// fmi2GetRealStatus(fmi2LastSuccessfulTime), e.g. after a discarded step.
    pub fn last_successful_time(&mut self) -> Result<f64, CallError> {
        self.usable("fmi2GetRealStatus")?;
        const LAST_SUCCESSFUL_TIME: c_int = 2;
        let mut value = 0.0;
        // SAFETY: live component, valid out-parameter.
        let raw = unsafe {
            (self.binary.api.get_real_status)(self.component, LAST_SUCCESSFUL_TIME, &mut value)
        };
        self.check("fmi2GetRealStatus", raw)?;
        Ok(value)
    }
}

/// A value buffer that does not match its value references is the caller's mistake, reported
/// as an error before the FMU is called.
fn same_length(function: &'static str, references: usize, values: usize) -> Result<(), CallError> {
    if references == values {
        Ok(())
    } else {
        Err(CallError {
            function,
            status: Status::Error,
            messages: vec![format!(
                "{references} value references but {values} values (not called)"
            )],
        })
    }
}

fn foreign_state(function: &'static str, state: &FmuState) -> CallError {
    CallError {
        function,
        status: Status::Error,
        messages: vec![format!(
            "the FMU state {:p} was not made by this instance or is already freed",
            state.pointer
        )],
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        if !matches!(self.phase, Phase::Freed | Phase::Dead) {
            self.terminate_and_free();
        }
    }
}
