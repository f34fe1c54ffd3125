//! The FMI 2.0 Co-Simulation wrapper shared by the project's FMUs (FMI 2.0.4 standard, chapters 2
//! and 4): an FMU implements [`Model`] and calls [`export_fmi2!`] once, which defines the 34
//! unmangled `extern "C"` functions; each forwards to the generic function of the same name here
//! (callable directly from Rust tests as `fmi2DoStep::<MyModel>(...)`).
//!
//! Files: the C ABI is `fmi2-abi`'s (re-exported); `state` the state machine and the masks of
//! allowed states; `instance` the instance data, logging, argument checks and `guarded`;
//! `resource` the resource URI; this file the 34 entry points in the standard's order.
//!
//! Structure (after the Reference-FMUs' `fmi2Functions.c`): every instance function goes through
//! `guarded`, which rejects a NULL instance, checks the FMI state machine against the function's
//! mask of allowed states (an illegal call logs "illegal call sequence" and returns fmi2Error),
//! catches panics (a panic becomes fmi2Fatal with a log line, never an unwind into C) and turns
//! errors into a log line + fmi2Error + the error state. All log output goes through
//! `Instance::log`. There is no global state: each instance is one `Box<Instance<M>>`.
//!
//! Logging: errors and fatal errors are always passed to the logger; warnings and info
//! (`logAll`: lifecycle calls and steps) only when logging is on for their category. The logger is
//! called as `logger(env, instanceName, status, category, "%s", message)`, so messages are never
//! interpreted as format strings. A NULL logger is allowed (nothing is logged).
//!
//! Its place in the pipeline: on the FMU side, between the C ABI (`fmi2-abi`) and the project's
//! FMU models (`fmu-stage`: the design point's closed loop; `fmu-drive`: a voice-coil drive),
//! whose `-cdylib` crates call [`export_fmi2!`]; the importer (`fmi-host`) is the other side of
//! the same ABI.
//!
//! The main entry point is [`Model`]. An integrator `y' = u` (value references 0: u, 1: y) as an
//! FMU, stepped through the generic functions as an importer would call the exported symbols:
//!
//! ```
//! use fmi2_cs::*;
//! use std::ffi::CString;
//!
//! #[derive(Clone)]
//! struct State { time_s: f64, u: f64, y: f64 }
//! struct Integrator(State);
//!
//! impl Model for Integrator {
//!     type State = State;
//!     fn instantiate(_resources: Option<&str>, guid: &str) -> Result<Self, String> {
//!         match guid {
//!             "{integrator}" => Ok(Integrator(State { time_s: 0.0, u: 0.0, y: 0.0 })),
//!             other => Err(format!("GUID mismatch: {other}")),
//!         }
//!     }
//!     fn describe(&self) -> String { "integrator".into() }
//!     fn state(&self) -> &State { &self.0 }
//!     fn set_state(&mut self, state: &State) -> Result<(), String> {
//!         self.0 = state.clone();
//!         Ok(())
//!     }
//!     fn state_to_bytes(&self, s: &State) -> Vec<u8> {
//!         [s.time_s, s.u, s.y].iter().flat_map(|x| x.to_le_bytes()).collect()
//!     }
//!     fn state_from_bytes(&self, bytes: &[u8]) -> Result<State, String> {
//!         let x: Vec<f64> = bytes
//!             .chunks_exact(8)
//!             .map(|b| f64::from_le_bytes(b.try_into().unwrap()))
//!             .collect();
//!         match x[..] {
//!             [time_s, u, y] => Ok(State { time_s, u, y }),
//!             _ => Err(format!("{} bytes: not an integrator state", bytes.len())),
//!         }
//!     }
//!     fn restart_at(&mut self, start_time_s: f64) {
//!         self.0 = State { time_s: start_time_s, y: 0.0, ..self.0 };
//!     }
//!     fn time_s(&self) -> f64 { self.0.time_s }
//!     fn time_tolerance_s(&self) -> f64 { 1e-12 }
//!     fn do_step(&mut self, t_end_s: f64) -> Result<(), String> {
//!         self.0.y += self.0.u * (t_end_s - self.0.time_s); // exact: u is held over the step
//!         self.0.time_s = t_end_s;
//!         Ok(())
//!     }
//!     fn get_real(&mut self, vr: u32) -> Result<f64, String> {
//!         match vr {
//!             0 => Ok(self.0.u),
//!             1 => Ok(self.0.y),
//!             _ => Err(format!("unknown Real value reference {vr}")),
//!         }
//!     }
//!     fn set_real(&mut self, vr: u32, value: f64, _phase: Phase) -> Result<(), String> {
//!         if vr != 0 {
//!             return Err(format!("value reference {vr} cannot be set"));
//!         }
//!         self.0.u = value;
//!         Ok(())
//!     }
//! }
//!
//! let callbacks = fmi2CallbackFunctions {
//!     logger: None,
//!     allocateMemory: None,
//!     freeMemory: None,
//!     stepFinished: None,
//!     componentEnvironment: std::ptr::null_mut(),
//! };
//! let (name, guid) = (CString::new("i1").unwrap(), CString::new("{integrator}").unwrap());
//! let ok = fmi2Status::fmi2OK;
//! // SAFETY: valid C strings and callbacks, one instance used as the FMI 2.0 standard says.
//! unsafe {
//!     let c = fmi2Instantiate::<Integrator>(
//!         name.as_ptr(), fmi2CoSimulation, guid.as_ptr(), std::ptr::null(), &callbacks, 0, 0,
//!     );
//!     assert!(!c.is_null());
//!     assert_eq!(fmi2SetupExperiment::<Integrator>(c, 0, 0.0, 0.0, 0, 0.0), ok);
//!     assert_eq!(fmi2EnterInitializationMode::<Integrator>(c), ok);
//!     assert_eq!(fmi2ExitInitializationMode::<Integrator>(c), ok);
//!     let (u, y) = ([0u32], [1u32]);
//!     assert_eq!(fmi2SetReal::<Integrator>(c, u.as_ptr(), 1, [2.0].as_ptr()), ok);
//!     for k in 0..10 {
//!         assert_eq!(fmi2DoStep::<Integrator>(c, k as f64 * 0.1, 0.1, fmi2True), ok);
//!     }
//!     let mut value = [0.0];
//!     assert_eq!(fmi2GetReal::<Integrator>(c, y.as_ptr(), 1, value.as_mut_ptr()), ok);
//!     assert!((value[0] - 2.0).abs() < 1e-12); // y(1 s) = 2 * 1 s
//!     // A step from another point than the FMU's time is refused (and logged) as fmi2Error.
//!     assert_eq!(fmi2DoStep::<Integrator>(c, 0.5, 0.1, fmi2True), fmi2Status::fmi2Error);
//!     fmi2FreeInstance::<Integrator>(c);
//! }
//! ```

#![allow(non_camel_case_types, non_snake_case, non_upper_case_globals)] // The C names of the standard.
#![allow(clippy::missing_safety_doc)] // The safety contract of every export is the FMI 2.0 standard's.

mod export;
mod instance;
mod model;
mod resource;
mod state;

pub use model::{co_simulation, log_categories, unit_definitions, Model, Phase, LOG_CATEGORIES};

use std::ffi::{c_char, c_int, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};

pub use fmi2_abi::*;
pub use instance::{state_checksum, Instance, SERIALIZED_STATE_LAYOUT, STATE_VERSION};
pub use resource::resource_directory;
pub use state::Machine;

use instance::{
    c_text, call_logger, guarded, guarded_status, no_variables_of_type, non_null, slice, slice_mut,
    Category, Snapshot,
};
use resource::c_str;
use state::mask;

use fmi2Status::{fmi2Discard, fmi2Error, fmi2Fatal, fmi2OK, fmi2Warning};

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
    // An unknown category is not fatal: the known ones are applied, the unknown ones are named
    // in a warning and the call returns fmi2Warning (the instance stays in its state).
    guarded_status::<M>(c, "fmi2SetDebugLogging", mask::SET_DEBUG_LOGGING, |inst| {
        let on = loggingOn != fmi2False;
        let names = slice(categories, nCategories, "categories")?;
        let mut indices = Vec::with_capacity(names.len());
        let mut unknown = Vec::new();
        for &name in names {
            let name = c_str(name).ok_or("a category is NULL or not UTF-8")?;
            match LOG_CATEGORIES.iter().position(|(n, _)| *n == name) {
                Some(index) => indices.push(index),
                None => unknown.push(format!("{name:?}")),
            }
        }
        if names.is_empty() {
            inst.logging_on = on;
            inst.categories = [on; LOG_CATEGORIES.len()];
        } else {
            inst.logging_on |= on;
            indices.into_iter().for_each(|i| inst.categories[i] = on);
        }
        if unknown.is_empty() {
            return Ok(fmi2OK);
        }
        let known: Vec<&str> = LOG_CATEGORIES.iter().map(|(n, _)| *n).collect();
        inst.warn(
            "fmi2SetDebugLogging",
            &format!(
                "unknown log category {} ignored (known: {})",
                unknown.join(", "),
                known.join(", ")
            ),
        );
        Ok(fmi2Warning)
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
        let limit = inst.model.max_step_size_s();
        if h > limit {
            return Err(format!(
                "communicationStepSize {h} s exceeds this FMU's limit of {limit} s per fmi2DoStep \
                 ({}); split the step",
                inst.model.max_step_reason()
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
    // FMI 2.0 section 4.2.3: a status that is not available is fmi2Discard, not an error.
    guarded_status::<M>(c, "fmi2GetStatus", mask::GET_STATUS, |inst| {
        non_null(value, "value")?;
        inst.warn(
            "fmi2GetStatus",
            &format!("status kind {s} not available: fmi2DoStep never returns fmi2Pending"),
        );
        Ok(fmi2Discard)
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
