//! The FMI 2.0 C ABI (`fmi2TypesPlatform.h`, `fmi2FunctionTypes.h` of the FMI 2.0.4 standard):
//! the platform types, the status codes and the callback struct. The one definition both sides use:
//! the FMUs' wrapper ([`fmi2-cs`](../fmi2_cs/index.html)) and the importer (`fmi-host`).
//!
//! Its place in the pipeline: the bottom of the FMU side, below the FMU models (`fmu-stage`,
//! `fmu-drive`, through `fmi2-cs`) and the importer; it holds no behaviour of its own beyond
//! reading a status code.
//!
//! The entry point an importer needs first is [`fmi2Status::from_code`]: a foreign binary returns
//! an `int`, and only the standard's six values are statuses:
//!
//! ```
//! use fmi2_abi::{fmi2Status, fmi2StatusCode};
//! let code: fmi2StatusCode = 3; // what a binary's fmi2DoStep returned
//! assert_eq!(fmi2Status::from_code(code), Some(fmi2Status::fmi2Error));
//! assert_eq!(fmi2Status::fmi2Error.name(), "fmi2Error");
//! assert_eq!(fmi2Status::from_code(7), None); // a broken FMU: no status, never a bad enum
//! ```

#![allow(non_camel_case_types, non_snake_case, non_upper_case_globals)] // The C names of the standard.

use std::ffi::{c_char, c_int, c_uint, c_void};

pub type fmi2Component = *mut c_void;
pub type fmi2ComponentEnvironment = *mut c_void;
pub type fmi2FMUstate = *mut c_void;
pub type fmi2ValueReference = c_uint;
pub type fmi2Real = f64;
pub type fmi2Integer = c_int;
pub type fmi2Boolean = c_int;
pub type fmi2String = *const c_char;
pub type fmi2Byte = c_char;

pub const fmi2True: fmi2Boolean = 1;
pub const fmi2False: fmi2Boolean = 0;

/// `fmi2Type`: values of the `fmuType` argument of fmi2Instantiate.
pub type fmi2Type = c_int;
pub const fmi2ModelExchange: fmi2Type = 0;
pub const fmi2CoSimulation: fmi2Type = 1;

/// `fmi2StatusKind`: the argument of the fmi2Get*Status functions.
pub type fmi2StatusKind = c_int;
pub const fmi2DoStepStatus: fmi2StatusKind = 0;
pub const fmi2PendingStatus: fmi2StatusKind = 1;
pub const fmi2LastSuccessfulTime: fmi2StatusKind = 2;
pub const fmi2Terminated: fmi2StatusKind = 3;

#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum fmi2Status {
    fmi2OK = 0,
    fmi2Warning = 1,
    fmi2Discard = 2,
    fmi2Error = 3,
    fmi2Fatal = 4,
    fmi2Pending = 5,
}

/// An `fmi2Status` as an importer receives it from a foreign binary: any `int`, since a broken FMU
/// may return a value outside the enum (and a Rust enum holding one would be undefined behaviour).
pub type fmi2StatusCode = c_int;

impl fmi2Status {
    /// The status `code` stands for; `None` for a value outside the standard's enum.
    pub fn from_code(code: fmi2StatusCode) -> Option<fmi2Status> {
        use fmi2Status::*;
        [
            fmi2OK,
            fmi2Warning,
            fmi2Discard,
            fmi2Error,
            fmi2Fatal,
            fmi2Pending,
        ]
        .into_iter()
        .find(|status| *status as fmi2StatusCode == code)
    }

    /// The C name of the status, e.g. "fmi2OK".
    pub fn name(self) -> &'static str {
        match self {
            fmi2Status::fmi2OK => "fmi2OK",
            fmi2Status::fmi2Warning => "fmi2Warning",
            fmi2Status::fmi2Discard => "fmi2Discard",
            fmi2Status::fmi2Error => "fmi2Error",
            fmi2Status::fmi2Fatal => "fmi2Fatal",
            fmi2Status::fmi2Pending => "fmi2Pending",
        }
    }
}

/// The (C-variadic) logger callback.
pub type fmi2CallbackLogger = unsafe extern "C" fn(
    fmi2ComponentEnvironment,
    fmi2String,
    fmi2Status,
    fmi2String,
    fmi2String,
    ...
);

#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct fmi2CallbackFunctions {
    pub logger: Option<fmi2CallbackLogger>,
    pub allocateMemory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    pub freeMemory: Option<unsafe extern "C" fn(*mut c_void)>,
    pub stepFinished: Option<unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2Status)>,
    pub componentEnvironment: fmi2ComponentEnvironment,
}
