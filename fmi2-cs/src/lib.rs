//! The FMI 2.0 Co-Simulation wrapper shared by the project's FMUs (FMI 2.0.4 standard, chapters 2
//! and 4): an FMU implements [`Model`] and calls [`export_fmi2!`] once, which defines the 34
//! unmangled `extern "C"` functions; each forwards to the generic function of the same name here
//! (callable directly from Rust tests as `fmi2DoStep::<MyModel>(...)`).
//!
//! Structure (after the Reference-FMUs' `fmi2Functions.c`): every instance function goes through
//! [`guarded`], which rejects a NULL instance, checks the FMI state machine against the function's
//! mask of allowed states (an illegal call logs "illegal call sequence" and returns fmi2Error),
//! catches panics (a panic becomes fmi2Fatal with a log line, never an unwind into C) and turns
//! errors into a log line + fmi2Error + the error state. All log output goes through
//! `Instance::log`. There is no global state: each instance is one `Box<Instance<M>>`.
//!
//! Logging: errors and fatal errors are always passed to the logger; warnings and info
//! (`logAll`: lifecycle calls and steps) only when logging is on for their category. The logger is
//! called as `logger(env, instanceName, status, category, "%s", message)`, so messages are never
//! interpreted as format strings. A NULL logger is allowed (nothing is logged).

#![allow(non_camel_case_types, non_snake_case, non_upper_case_globals)] // The C names of the standard.
#![allow(clippy::missing_safety_doc)] // The safety contract of every export is the FMI 2.0 standard's.

mod export;
mod model;

pub use model::{co_simulation, log_categories, unit_definitions, Model, Phase, LOG_CATEGORIES};

use std::ffi::{c_char, c_int, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

pub use fmi2_abi::*;

use fmi2Status::{fmi2Error, fmi2Fatal, fmi2OK};

/// The states of the Co-Simulation state machine (FMI 2.0 section 4.2.4), as bits for masks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u16)]
pub enum Machine {
    Instantiated = 1,
    InitializationMode = 1 << 1,
    StepComplete = 1 << 2,
    /// Never entered: fmi2DoStep is synchronous.
    StepInProgress = 1 << 3,
    /// Never entered: fmi2DoStep does not return fmi2Discard.
    StepFailed = 1 << 4,
    /// Never entered: there is no step to cancel.
    StepCanceled = 1 << 5,
    Terminated = 1 << 6,
    Error = 1 << 7,
    Fatal = 1 << 8,
}

impl Machine {
    const ALL: [Machine; 9] = [
        Machine::Instantiated,
        Machine::InitializationMode,
        Machine::StepComplete,
        Machine::StepInProgress,
        Machine::StepFailed,
        Machine::StepCanceled,
        Machine::Terminated,
        Machine::Error,
        Machine::Fatal,
    ];

    fn bit(self) -> u16 {
        self as u16
    }

    fn from_bit(bit: u16) -> Option<Machine> {
        Machine::ALL.into_iter().find(|m| m.bit() == bit)
    }
}

/// Allowed states per function (FMI 2.0 section 4.2.4, the table of the CS state machine).
mod mask {
    use super::Machine::*;
    const I: u16 = Instantiated as u16;
    const N: u16 = InitializationMode as u16;
    const C: u16 = StepComplete as u16;
    const P: u16 = StepInProgress as u16;
    const F: u16 = StepFailed as u16;
    const X: u16 = StepCanceled as u16;
    const T: u16 = Terminated as u16;
    const E: u16 = Error as u16;
    pub const SET_DEBUG_LOGGING: u16 = I | N | C | P | F | X | T | E;
    pub const FREE_INSTANCE: u16 = I | N | C | F | X | T | E;
    pub const RESET: u16 = FREE_INSTANCE;
    pub const FMU_STATE: u16 = FREE_INSTANCE;
    pub const SETUP_EXPERIMENT: u16 = I;
    pub const ENTER_INITIALIZATION_MODE: u16 = I;
    pub const EXIT_INITIALIZATION_MODE: u16 = N;
    pub const TERMINATE: u16 = C | F;
    pub const GET: u16 = N | C | F | X | T | E;
    pub const SET: u16 = I | N | C;
    pub const GET_DIRECTIONAL_DERIVATIVE: u16 = N | C | F | X | T | E;
    pub const SET_REAL_INPUT_DERIVATIVES: u16 = I | N | C;
    pub const GET_REAL_OUTPUT_DERIVATIVES: u16 = C | F | X | T | E;
    pub const DO_STEP: u16 = C;
    pub const CANCEL_STEP: u16 = P;
    pub const GET_STATUS: u16 = C | P | F | T;
}

/// Index into [`LOG_CATEGORIES`] (index 0, logStatusWarning, is declared but nothing warns).
#[derive(Debug, Clone, Copy)]
enum Category {
    Error = 1,
    Fatal = 2,
    All = 3,
}

/// A saved FMU state (fmi2GetFMUstate): the state machine and the model's dynamic state.
struct Snapshot<S> {
    machine: Machine,
    state: S,
}

/// One FMU instance (the `fmi2Component`).
pub struct Instance<M: Model> {
    name: CString,
    environment: fmi2ComponentEnvironment,
    logger: Option<fmi2CallbackLogger>,
    logging_on: bool,
    categories: [bool; LOG_CATEGORIES.len()],
    category_names: Vec<CString>,
    machine: Machine,
    model: M,
    /// The state right after instantiation (fmi2Reset returns to it).
    pristine: M::State,
    stop_time_s: Option<f64>,
    /// FMU states handed out and not yet freed (pointers from Box::into_raw).
    snapshots: Vec<*mut Snapshot<M::State>>,
}

type Outcome = Result<(), String>;

impl<M: Model> Instance<M> {
    fn category_enabled(&self, category: Category) -> bool {
        self.logging_on
            && (self.categories[category as usize] || self.categories[Category::All as usize])
    }

    /// The one place that calls the logger. Errors and fatal errors are always reported.
    fn log(&self, status: fmi2Status, category: Category, message: &str) {
        let always = matches!(status, fmi2Error | fmi2Fatal);
        if !(always || self.category_enabled(category)) {
            return;
        }
        let category = &self.category_names[category as usize];
        call_logger(
            self.logger,
            self.environment,
            &self.name,
            status,
            category,
            message,
        );
    }

    /// Info-level message built only when `logAll` is on.
    fn trace(&self, message: impl FnOnce() -> String) {
        if self.category_enabled(Category::All) {
            self.log(fmi2OK, Category::All, &message());
        }
    }

    fn fail(&mut self, function: &str, message: &str) {
        self.log(
            fmi2Error,
            Category::Error,
            &format!("{function}: {message}"),
        );
        if self.machine != Machine::Fatal {
            self.machine = Machine::Error;
        }
    }

    /// The phase a variable is set in (the set functions are legal in these states only).
    fn phase(&self) -> Phase {
        match self.machine {
            Machine::Instantiated => Phase::Instantiated,
            Machine::InitializationMode => Phase::Initialization,
            _ => Phase::Stepping,
        }
    }

    fn owns(&self, snapshot: *mut Snapshot<M::State>) -> bool {
        !snapshot.is_null() && self.snapshots.contains(&snapshot)
    }

    fn snapshot(&self, s: fmi2FMUstate) -> Result<&Snapshot<M::State>, String> {
        let ptr = s as *mut Snapshot<M::State>;
        if self.owns(ptr) {
            // SAFETY: registered pointers come from Box::into_raw and are freed only on unregister.
            Ok(unsafe { &*ptr })
        } else {
            Err("the FMU state is NULL, already freed or not from this instance".into())
        }
    }

    /// Stores `snapshot` into `*slot`: overwrites an existing state of ours, or allocates one.
    fn store_snapshot(&mut self, slot: *mut fmi2FMUstate, snapshot: Snapshot<M::State>) -> Outcome {
        non_null(slot, "FMUstate")?;
        // SAFETY: checked non-NULL; the caller passes a valid fmi2FMUstate*.
        let current = unsafe { *slot } as *mut Snapshot<M::State>;
        if current.is_null() {
            let ptr = Box::into_raw(Box::new(snapshot));
            self.snapshots.push(ptr);
            unsafe { *slot = ptr as fmi2FMUstate };
        } else if self.owns(current) {
            unsafe { *current = snapshot };
        } else {
            return Err("*FMUstate is neither NULL nor an FMU state of this instance".into());
        }
        Ok(())
    }

    fn serialize(&self, snapshot: &Snapshot<M::State>) -> Vec<u8> {
        let mut bytes = (snapshot.machine.bit()).to_le_bytes().to_vec();
        bytes.extend(self.model.state_to_bytes(&snapshot.state));
        bytes
    }

    fn deserialize(&self, bytes: &[u8]) -> Result<Snapshot<M::State>, String> {
        let (head, body) = bytes
            .split_at_checked(2)
            .ok_or("the serialized FMU state is truncated")?;
        let machine = Machine::from_bit(u16::from_le_bytes([head[0], head[1]]))
            .filter(|&m| m != Machine::Fatal) // never snapshotted: no call is legal in Fatal
            .ok_or("the serialized FMU state has an invalid state-machine tag")?;
        Ok(Snapshot {
            machine,
            state: self.model.state_from_bytes(body)?,
        })
    }

    fn free_snapshots(&mut self) {
        for ptr in self.snapshots.drain(..) {
            // SAFETY: every registered pointer came from Box::into_raw and is freed once.
            drop(unsafe { Box::from_raw(ptr) });
        }
    }
}

impl<M: Model> Drop for Instance<M> {
    fn drop(&mut self) {
        self.free_snapshots();
    }
}

/// The one call of the environment's logger: `logger(env, name, status, category, "%s", message)`,
/// so the message is never interpreted as a format string. A NULL logger logs nothing.
fn call_logger(
    logger: Option<fmi2CallbackLogger>,
    environment: fmi2ComponentEnvironment,
    instance_name: &CStr,
    status: fmi2Status,
    category: &CStr,
    message: &str,
) {
    if let Some(logger) = logger {
        let text = c_text(message);
        // SAFETY: the logger is the environment's callback; "%s" consumes exactly one string.
        unsafe {
            logger(
                environment,
                instance_name.as_ptr(),
                status,
                category.as_ptr(),
                c"%s".as_ptr(),
                text.as_ptr(),
            )
        };
    }
}

fn c_text(message: &str) -> CString {
    CString::new(message.replace('\0', " ")).expect("NUL bytes replaced")
}

fn non_null<T>(p: *const T, what: &str) -> Outcome {
    if p.is_null() {
        Err(format!("argument {what} must not be NULL"))
    } else {
        Ok(())
    }
}

/// The array arguments of the get/set functions: NULL is allowed only when `n == 0`.
unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], String> {
    if n == 0 {
        return Ok(&[]);
    }
    non_null(p, what)?;
    Ok(std::slice::from_raw_parts(p, n))
}

unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Result<&'a mut [T], String> {
    if n == 0 {
        return Ok(&mut []);
    }
    non_null(p, what)?;
    Ok(std::slice::from_raw_parts_mut(p, n))
}

/// The get/set functions of a type the FMU has no variables of: only empty calls succeed.
fn no_variables_of_type(type_name: &str, vr: &[fmi2ValueReference]) -> Outcome {
    match vr.first() {
        Some(r) => Err(format!(
            "unknown {type_name} value reference {r} (the FMU has no {type_name} variables)"
        )),
        None => Ok(()),
    }
}

fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Runs `body` on the instance behind `c` if `function` is allowed in its current state
/// (`allowed`, a [`mask`]). NULL instance -> fmi2Error; illegal call -> log + fmi2Error + error
/// state; `Err` -> log + fmi2Error + error state; panic -> log + fmi2Fatal + fatal state.
unsafe fn guarded<M: Model>(
    c: fmi2Component,
    function: &'static str,
    allowed: u16,
    body: impl FnOnce(&mut Instance<M>) -> Outcome,
) -> fmi2Status {
    if c.is_null() {
        return fmi2Error;
    }
    let instance = c as *mut Instance<M>;
    let result = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: a non-NULL component is a pointer returned by fmi2Instantiate (FMI contract).
        let inst = unsafe { &mut *instance };
        if inst.machine.bit() & allowed == 0 {
            let message = format!(
                "illegal call sequence: not allowed in state {:?}",
                inst.machine
            );
            inst.fail(function, &message);
            return fmi2Error;
        }
        match body(inst) {
            Ok(()) => fmi2OK,
            Err(message) => {
                inst.fail(function, &message);
                fmi2Error
            }
        }
    }));
    result.unwrap_or_else(|payload| {
        let inst = unsafe { &mut *instance };
        inst.machine = Machine::Fatal;
        let message = format!(
            "{function}: internal error (panic): {}",
            panic_text(&*payload)
        );
        let _ = catch_unwind(AssertUnwindSafe(|| {
            inst.log(fmi2Fatal, Category::Fatal, &message)
        }));
        fmi2Fatal
    })
}

// ---------------------------------------------------------------------------------------------
// Resource location
// ---------------------------------------------------------------------------------------------

/// The directory named by `fmuResourceLocation`: `file:///abs`, `file:/abs` or
/// `file://localhost/abs`, percent-encoded (RFC 3986 / RFC 8089).
pub fn resource_directory(uri: &str) -> Result<PathBuf, String> {
    let path = if let Some(rest) = uri.strip_prefix("file://") {
        if rest.starts_with('/') {
            rest
        } else if let Some(after_host) = rest.strip_prefix("localhost") {
            if !after_host.starts_with('/') {
                return Err(format!(
                    "resource location {uri:?}: expected a path after file://localhost"
                ));
            }
            after_host
        } else {
            return Err(format!(
                "resource location {uri:?}: only local files (no host or localhost) are supported"
            ));
        }
    } else if let Some(rest) = uri.strip_prefix("file:") {
        if !rest.starts_with('/') {
            return Err(format!(
                "resource location {uri:?} is not an absolute file: URI"
            ));
        }
        rest
    } else {
        return Err(format!("resource location {uri:?} is not a file: URI"));
    };
    let bytes = percent_decode(path).map_err(|e| format!("resource location {uri:?}: {e}"))?;
    use std::os::unix::ffi::OsStringExt;
    Ok(PathBuf::from(std::ffi::OsString::from_vec(bytes)))
}

fn percent_decode(s: &str) -> Result<Vec<u8>, String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = b
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok());
            let value = hex.and_then(|h| u8::from_str_radix(h, 16).ok());
            out.push(value.ok_or_else(|| format!("invalid percent escape at byte {i}"))?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    Ok(out)
}

unsafe fn c_str<'a>(p: fmi2String) -> Option<&'a str> {
    if p.is_null() {
        None
    } else {
        CStr::from_ptr(p).to_str().ok()
    }
}

// ---------------------------------------------------------------------------------------------
// Inquire platform and version, logging
// ---------------------------------------------------------------------------------------------

pub fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

pub fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

pub unsafe fn fmi2SetDebugLogging<M: Model>(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    guarded::<M>(c, "fmi2SetDebugLogging", mask::SET_DEBUG_LOGGING, |inst| {
        let on = loggingOn != fmi2False;
        let names = slice(categories, nCategories, "categories")?;
        let mut indices = Vec::with_capacity(names.len());
        for &name in names {
            let name = c_str(name).ok_or("a category is NULL or not UTF-8")?;
            let index = LOG_CATEGORIES.iter().position(|(n, _)| *n == name);
            indices.push(index.ok_or_else(|| format!("unknown log category {name:?}"))?);
        }
        if indices.is_empty() {
            inst.logging_on = on;
            inst.categories = [on; LOG_CATEGORIES.len()];
        } else {
            inst.logging_on |= on;
            indices.into_iter().for_each(|i| inst.categories[i] = on);
        }
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------
// Creation and destruction
// ---------------------------------------------------------------------------------------------

pub unsafe fn fmi2Instantiate<M: Model>(
    instanceName: fmi2String,
    fmuType: c_int,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    if functions.is_null() {
        return std::ptr::null_mut();
    }
    let result = catch_unwind(AssertUnwindSafe(|| {
        let functions = *functions;
        let name = c_str(instanceName).unwrap_or("");
        let report = |message: &str| {
            let (name, category) = (
                c_text(name),
                c_text(LOG_CATEGORIES[Category::Error as usize].0),
            );
            let message = format!("fmi2Instantiate: {message}");
            call_logger(
                functions.logger,
                functions.componentEnvironment,
                &name,
                fmi2Error,
                &category,
                &message,
            );
            std::ptr::null_mut()
        };
        if name.is_empty() {
            return report("instanceName is NULL, empty or not UTF-8");
        }
        if fmuType != fmi2CoSimulation {
            return report(&format!(
                "fmuType {fmuType}: this FMU supports Co-Simulation (fmuType 1) only"
            ));
        }
        let Some(expected_guid) = c_str(fmuGUID) else {
            return report("fmuGUID is NULL or not UTF-8");
        };
        let location = c_str(fmuResourceLocation);
        let model = match M::instantiate(location, expected_guid) {
            Ok(model) => model,
            Err(message) => return report(&message),
        };
        let instance = Instance::<M> {
            name: c_text(name),
            environment: functions.componentEnvironment,
            logger: functions.logger,
            logging_on: loggingOn != fmi2False,
            categories: [true; LOG_CATEGORIES.len()],
            category_names: LOG_CATEGORIES.iter().map(|(n, _)| c_text(n)).collect(),
            machine: Machine::Instantiated,
            pristine: model.state().clone(),
            model,
            stop_time_s: None,
            snapshots: Vec::new(),
        };
        instance.trace(|| {
            let from = location.unwrap_or("(no resource location)");
            format!("fmi2Instantiate: {} from {from}", instance.model.describe())
        });
        Box::into_raw(Box::new(instance)) as fmi2Component
    }));
    result.unwrap_or(std::ptr::null_mut())
}

pub unsafe fn fmi2FreeInstance<M: Model>(c: fmi2Component) {
    let mut free = false;
    guarded::<M>(c, "fmi2FreeInstance", mask::FREE_INSTANCE, |inst| {
        inst.trace(|| "fmi2FreeInstance".into());
        free = true;
        Ok(())
    });
    if free {
        // SAFETY: allowed by the state machine, so `c` is a live instance from fmi2Instantiate.
        let _ = catch_unwind(|| drop(unsafe { Box::from_raw(c as *mut Instance<M>) }));
    }
}

// ---------------------------------------------------------------------------------------------
// Initialization, termination, reset
// ---------------------------------------------------------------------------------------------

pub unsafe fn fmi2SetupExperiment<M: Model>(
    c: fmi2Component,
    _toleranceDefined: fmi2Boolean,
    _tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    guarded::<M>(c, "fmi2SetupExperiment", mask::SETUP_EXPERIMENT, |inst| {
        if !startTime.is_finite() {
            return Err(format!("startTime {startTime} is not finite"));
        }
        let stop = (stopTimeDefined != fmi2False).then_some(stopTime);
        if let Some(stop) = stop {
            if !(stop.is_finite() && stop >= startTime) {
                return Err(format!(
                    "stopTime {stop} must be finite and >= startTime {startTime}"
                ));
            }
        }
        inst.model.restart_at(startTime);
        inst.stop_time_s = stop;
        inst.trace(|| format!("fmi2SetupExperiment: startTime {startTime}, stopTime {stop:?}"));
        Ok(())
    })
}

/// A transition of the state machine without further work.
unsafe fn transition<M: Model>(
    c: fmi2Component,
    function: &'static str,
    allowed: u16,
    to: Machine,
) -> fmi2Status {
    guarded::<M>(c, function, allowed, |inst: &mut Instance<M>| {
        inst.machine = to;
        inst.trace(|| format!("{function}: now {to:?}"));
        Ok(())
    })
}

pub unsafe fn fmi2EnterInitializationMode<M: Model>(c: fmi2Component) -> fmi2Status {
    transition::<M>(
        c,
        "fmi2EnterInitializationMode",
        mask::ENTER_INITIALIZATION_MODE,
        Machine::InitializationMode,
    )
}

pub unsafe fn fmi2ExitInitializationMode<M: Model>(c: fmi2Component) -> fmi2Status {
    transition::<M>(
        c,
        "fmi2ExitInitializationMode",
        mask::EXIT_INITIALIZATION_MODE,
        Machine::StepComplete,
    )
}

pub unsafe fn fmi2Terminate<M: Model>(c: fmi2Component) -> fmi2Status {
    transition::<M>(c, "fmi2Terminate", mask::TERMINATE, Machine::Terminated)
}

pub unsafe fn fmi2Reset<M: Model>(c: fmi2Component) -> fmi2Status {
    guarded::<M>(c, "fmi2Reset", mask::RESET, |inst| {
        let pristine = inst.pristine.clone();
        inst.model.set_state(&pristine)?;
        inst.stop_time_s = None;
        inst.machine = Machine::Instantiated;
        inst.trace(|| "fmi2Reset: back to the instantiated state".into());
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------
// Getting and setting variable values
// ---------------------------------------------------------------------------------------------

pub unsafe fn fmi2GetReal<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    guarded::<M>(c, "fmi2GetReal", mask::GET, |inst| {
        let (vr, value) = (slice(vr, nvr, "vr")?, slice_mut(value, nvr, "value")?);
        for (r, v) in vr.iter().zip(value) {
            *v = inst.model.get_real(*r)?;
        }
        Ok(())
    })
}

pub unsafe fn fmi2GetInteger<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    guarded::<M>(c, "fmi2GetInteger", mask::GET, |_| {
        let (vr, _) = (slice(vr, nvr, "vr")?, slice_mut(value, nvr, "value")?);
        no_variables_of_type("Integer", vr)
    })
}

pub unsafe fn fmi2GetBoolean<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    guarded::<M>(c, "fmi2GetBoolean", mask::GET, |inst| {
        let (vr, value) = (slice(vr, nvr, "vr")?, slice_mut(value, nvr, "value")?);
        for (r, v) in vr.iter().zip(value) {
            *v = if inst.model.get_boolean(*r)? {
                fmi2True
            } else {
                fmi2False
            };
        }
        Ok(())
    })
}

pub unsafe fn fmi2GetString<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    guarded::<M>(c, "fmi2GetString", mask::GET, |_| {
        let (vr, _) = (slice(vr, nvr, "vr")?, slice_mut(value, nvr, "value")?);
        no_variables_of_type("String", vr)
    })
}

pub unsafe fn fmi2SetReal<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    guarded::<M>(c, "fmi2SetReal", mask::SET, |inst| {
        let (vr, value) = (slice(vr, nvr, "vr")?, slice(value, nvr, "value")?);
        let phase = inst.phase();
        for (r, v) in vr.iter().zip(value) {
            inst.model.set_real(*r, *v, phase)?;
        }
        Ok(())
    })
}

pub unsafe fn fmi2SetInteger<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    guarded::<M>(c, "fmi2SetInteger", mask::SET, |_| {
        let (vr, _) = (slice(vr, nvr, "vr")?, slice(value, nvr, "value")?);
        no_variables_of_type("Integer", vr)
    })
}

pub unsafe fn fmi2SetBoolean<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    guarded::<M>(c, "fmi2SetBoolean", mask::SET, |inst| {
        let (vr, value) = (slice(vr, nvr, "vr")?, slice(value, nvr, "value")?);
        let phase = inst.phase();
        for (r, v) in vr.iter().zip(value) {
            inst.model.set_boolean(*r, *v != fmi2False, phase)?;
        }
        Ok(())
    })
}

pub unsafe fn fmi2SetString<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    guarded::<M>(c, "fmi2SetString", mask::SET, |_| {
        let (vr, _) = (slice(vr, nvr, "vr")?, slice(value, nvr, "value")?);
        no_variables_of_type("String", vr)
    })
}

// ---------------------------------------------------------------------------------------------
// FMU state
// ---------------------------------------------------------------------------------------------

pub unsafe fn fmi2GetFMUstate<M: Model>(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    guarded::<M>(c, "fmi2GetFMUstate", mask::FMU_STATE, |inst| {
        let snapshot = Snapshot {
            machine: inst.machine,
            state: inst.model.state().clone(),
        };
        inst.store_snapshot(FMUstate, snapshot)
    })
}

pub unsafe fn fmi2SetFMUstate<M: Model>(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    guarded::<M>(c, "fmi2SetFMUstate", mask::FMU_STATE, |inst| {
        let snapshot = inst.snapshot(FMUstate)?;
        let (machine, state) = (snapshot.machine, snapshot.state.clone());
        inst.model.set_state(&state)?;
        inst.machine = machine;
        Ok(())
    })
}

pub unsafe fn fmi2FreeFMUstate<M: Model>(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    guarded::<M>(c, "fmi2FreeFMUstate", mask::FMU_STATE, |inst| {
        non_null(FMUstate, "FMUstate")?;
        let ptr = *FMUstate as *mut Snapshot<M::State>;
        if ptr.is_null() {
            return Ok(());
        }
        if !inst.owns(ptr) {
            return Err("the FMU state is already freed or not from this instance".into());
        }
        inst.snapshots.retain(|&p| p != ptr);
        drop(Box::from_raw(ptr));
        *FMUstate = std::ptr::null_mut();
        Ok(())
    })
}

pub unsafe fn fmi2SerializedFMUstateSize<M: Model>(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    guarded::<M>(c, "fmi2SerializedFMUstateSize", mask::FMU_STATE, |inst| {
        non_null(size, "size")?;
        *size = inst.serialize(inst.snapshot(FMUstate)?).len();
        Ok(())
    })
}

pub unsafe fn fmi2SerializeFMUstate<M: Model>(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    guarded::<M>(c, "fmi2SerializeFMUstate", mask::FMU_STATE, |inst| {
        let bytes = inst.serialize(inst.snapshot(FMUstate)?);
        if size < bytes.len() {
            return Err(format!(
                "buffer of {size} bytes is too small ({} needed)",
                bytes.len()
            ));
        }
        let out = slice_mut(serializedState as *mut u8, bytes.len(), "serializedState")?;
        out.copy_from_slice(&bytes);
        Ok(())
    })
}

pub unsafe fn fmi2DeSerializeFMUstate<M: Model>(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    guarded::<M>(c, "fmi2DeSerializeFMUstate", mask::FMU_STATE, |inst| {
        non_null(serializedState, "serializedState")?;
        let bytes = slice(serializedState as *const u8, size, "serializedState")?;
        let snapshot = inst.deserialize(bytes)?;
        inst.store_snapshot(FMUstate, snapshot)
    })
}

// ---------------------------------------------------------------------------------------------
// Unsupported capabilities (declared false in modelDescription.xml)
// ---------------------------------------------------------------------------------------------

pub unsafe fn fmi2GetDirectionalDerivative<M: Model>(
    c: fmi2Component,
    _vUnknown_ref: *const fmi2ValueReference,
    _nUnknown: usize,
    _vKnown_ref: *const fmi2ValueReference,
    _nKnown: usize,
    _dvKnown: *const fmi2Real,
    _dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    guarded::<M>(
        c,
        "fmi2GetDirectionalDerivative",
        mask::GET_DIRECTIONAL_DERIVATIVE,
        |_| Err("not supported (providesDirectionalDerivative=\"false\")".into()),
    )
}

pub unsafe fn fmi2SetRealInputDerivatives<M: Model>(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    guarded::<M>(
        c,
        "fmi2SetRealInputDerivatives",
        mask::SET_REAL_INPUT_DERIVATIVES,
        |_| {
            Err("not supported (canInterpolateInputs=\"false\"): inputs are held constant over a step".into())
        },
    )
}

pub unsafe fn fmi2GetRealOutputDerivatives<M: Model>(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    guarded::<M>(
        c,
        "fmi2GetRealOutputDerivatives",
        mask::GET_REAL_OUTPUT_DERIVATIVES,
        |_| Err("not supported (maxOutputDerivativeOrder=\"0\")".into()),
    )
}

// ---------------------------------------------------------------------------------------------
// Stepping
// ---------------------------------------------------------------------------------------------

pub unsafe fn fmi2DoStep<M: Model>(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    guarded::<M>(c, "fmi2DoStep", mask::DO_STEP, |inst| {
        let (t, h) = (currentCommunicationPoint, communicationStepSize);
        if !(t.is_finite() && h.is_finite() && h > 0.0) {
            return Err(format!(
                "currentCommunicationPoint {t} and communicationStepSize {h} must be finite with step > 0"
            ));
        }
        let now = inst.model.time_s();
        let tolerance = inst.model.time_tolerance_s();
        if (t - now).abs() > tolerance {
            return Err(format!(
                "currentCommunicationPoint {t:.17e} differs from the FMU time {now:.17e}"
            ));
        }
        let t_end = t + h;
        if let Some(stop) = inst.stop_time_s.filter(|&stop| t_end > stop + tolerance) {
            return Err(format!("the step to t = {t_end} passes stopTime {stop}"));
        }
        inst.trace(|| format!("fmi2DoStep: t = {t}, h = {h}"));
        inst.model.do_step(t_end)
    })
}

pub unsafe fn fmi2CancelStep<M: Model>(c: fmi2Component) -> fmi2Status {
    // Only legal in StepInProgress, which a synchronous fmi2DoStep never leaves the FMU in.
    guarded::<M>(c, "fmi2CancelStep", mask::CANCEL_STEP, |_| Ok(()))
}

pub unsafe fn fmi2GetStatus<M: Model>(
    c: fmi2Component,
    s: c_int,
    value: *mut fmi2Status,
) -> fmi2Status {
    guarded::<M>(c, "fmi2GetStatus", mask::GET_STATUS, |_| {
        non_null(value, "value")?;
        Err(format!(
            "status kind {s} not available: fmi2DoStep never returns fmi2Pending"
        ))
    })
}

pub unsafe fn fmi2GetRealStatus<M: Model>(
    c: fmi2Component,
    s: c_int,
    value: *mut fmi2Real,
) -> fmi2Status {
    guarded::<M>(c, "fmi2GetRealStatus", mask::GET_STATUS, |inst| {
        non_null(value, "value")?;
        if s != fmi2LastSuccessfulTime {
            return Err(format!(
                "status kind {s} has no Real value (only fmi2LastSuccessfulTime)"
            ));
        }
        *value = inst.model.time_s();
        Ok(())
    })
}

pub unsafe fn fmi2GetIntegerStatus<M: Model>(
    c: fmi2Component,
    s: c_int,
    value: *mut fmi2Integer,
) -> fmi2Status {
    guarded::<M>(c, "fmi2GetIntegerStatus", mask::GET_STATUS, |_| {
        non_null(value, "value")?;
        Err(format!("status kind {s} has no Integer value"))
    })
}

pub unsafe fn fmi2GetBooleanStatus<M: Model>(
    c: fmi2Component,
    s: c_int,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    guarded::<M>(c, "fmi2GetBooleanStatus", mask::GET_STATUS, |_| {
        non_null(value, "value")?;
        if s != fmi2Terminated {
            return Err(format!(
                "status kind {s} has no Boolean value (only fmi2Terminated)"
            ));
        }
        // The FMU never asks to end the simulation.
        *value = fmi2False;
        Ok(())
    })
}

pub unsafe fn fmi2GetStringStatus<M: Model>(
    c: fmi2Component,
    s: c_int,
    value: *mut fmi2String,
) -> fmi2Status {
    guarded::<M>(c, "fmi2GetStringStatus", mask::GET_STATUS, |_| {
        non_null(value, "value")?;
        Err(format!(
            "status kind {s} not available: fmi2DoStep never returns fmi2Pending"
        ))
    })
}

#[cfg(test)]
mod tests {

    use super::resource_directory;
    use std::path::PathBuf;

    #[test]
    fn resource_locations_of_every_accepted_form() {
        // RFC 8089 forms FMI importers use (fmpy: file:///; some tools: file:/ or file://localhost/).
        for uri in [
            "file:///tmp/my%20fmu/resources",
            "file:/tmp/my%20fmu/resources",
            "file://localhost/tmp/my%20fmu/resources",
        ] {
            assert_eq!(
                resource_directory(uri).unwrap(),
                PathBuf::from("/tmp/my fmu/resources"),
                "{uri}"
            );
        }
        assert_eq!(
            resource_directory("file:///a/%C3%A9%25/").unwrap(),
            PathBuf::from("/a/\u{e9}%/")
        );
    }

    #[test]
    fn bad_resource_locations_name_the_problem() {
        for (uri, needle) in [
            ("http://example.com/resources", "not a file: URI"),
            ("/tmp/resources", "not a file: URI"),
            ("file://server/share", "only local files"),
            ("file:relative/path", "not an absolute"),
            ("file:///tmp/%zz", "invalid percent escape"),
            ("file:///tmp/%4", "invalid percent escape"),
            ("file://localhost", "expected a path"),
        ] {
            let err = resource_directory(uri).unwrap_err();
            assert!(err.contains(needle), "{uri}: {err}");
        }
    }
}
