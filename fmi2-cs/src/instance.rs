//! One FMU instance and its logging: the instance data, the logger call, the argument checks and
//! [`guarded`], the frame every instance function runs in.

use crate::*;
use std::ffi::{CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// Index into [`LOG_CATEGORIES`] (index 0, logStatusWarning, is declared but nothing warns).
#[derive(Debug, Clone, Copy)]
pub(crate) enum Category {
    Warning = 0,
    Error = 1,
    Fatal = 2,
    All = 3,
}

/// A saved FMU state (fmi2GetFMUstate): the state machine and the model's dynamic state.
pub(crate) struct Snapshot<S> {
    pub(crate) machine: Machine,
    pub(crate) state: S,
}

/// One FMU instance (the `fmi2Component`).
pub struct Instance<M: Model> {
    pub(crate) name: CString,
    pub(crate) environment: fmi2ComponentEnvironment,
    pub(crate) logger: Option<fmi2CallbackLogger>,
    pub(crate) logging_on: bool,
    pub(crate) categories: [bool; LOG_CATEGORIES.len()],
    pub(crate) category_names: Vec<CString>,
    pub(crate) machine: Machine,
    pub(crate) model: M,
    /// The state right after instantiation (fmi2Reset returns to it).
    pub(crate) pristine: M::State,
    pub(crate) stop_time_s: Option<f64>,
    /// FMU states handed out and not yet freed (pointers from Box::into_raw).
    pub(crate) snapshots: Vec<*mut Snapshot<M::State>>,
}

pub(crate) type Outcome = Result<(), String>;

/// Layout of a serialized FMU state (fmi2SerializeFMUstate), all little endian: the magic
/// `FMI2CSST`, the layout version (u16, [`STATE_VERSION`]), the state-machine tag (u16), the
/// body length (u64), the model's body, and the FNV-1a 64-bit checksum of everything before it.
pub const SERIALIZED_STATE_LAYOUT: &str =
    "FMI2CSST | version u16 | machine u16 | body length u64 | body | FNV-1a-64 of the preceding bytes";
/// The serialized-state layout this wrapper writes and reads.
pub const STATE_VERSION: u16 = 1;
const STATE_MAGIC: &[u8; 8] = b"FMI2CSST";
const STATE_HEADER: usize = 8 + 2 + 2 + 8;

/// FNV-1a, 64 bit: the checksum closing a serialized FMU state (catches every single bit flip).
pub fn state_checksum(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

impl<M: Model> Instance<M> {
    pub(crate) fn category_enabled(&self, category: Category) -> bool {
        self.logging_on
            && (self.categories[category as usize] || self.categories[Category::All as usize])
    }

    /// The one place that calls the logger. Errors and fatal errors are always reported.
    pub(crate) fn log(&self, status: fmi2Status, category: Category, message: &str) {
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
    pub(crate) fn trace(&self, message: impl FnOnce() -> String) {
        if self.category_enabled(Category::All) {
            self.log(fmi2OK, Category::All, &message());
        }
    }

    /// A non-fatal problem (the call returns fmi2Warning or fmi2Discard, no state change):
    /// logged under logStatusWarning whenever logging is on, whatever the categories.
    pub(crate) fn warn(&self, function: &str, message: &str) {
        if self.logging_on {
            let category = &self.category_names[Category::Warning as usize];
            call_logger(
                self.logger,
                self.environment,
                &self.name,
                fmi2Warning,
                category,
                &format!("{function}: {message}"),
            );
        }
    }

    pub(crate) fn fail(&mut self, function: &str, message: &str) {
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
    pub(crate) fn phase(&self) -> Phase {
        match self.machine {
            Machine::Instantiated => Phase::Instantiated,
            Machine::InitializationMode => Phase::Initialization,
            _ => Phase::Stepping,
        }
    }

    pub(crate) fn owns(&self, snapshot: *mut Snapshot<M::State>) -> bool {
        !snapshot.is_null() && self.snapshots.contains(&snapshot)
    }

    pub(crate) fn snapshot(&self, s: fmi2FMUstate) -> Result<&Snapshot<M::State>, String> {
        let ptr = s as *mut Snapshot<M::State>;
        if self.owns(ptr) {
            // SAFETY: registered pointers come from Box::into_raw and are freed only on unregister.
            Ok(unsafe { &*ptr })
        } else {
            Err("the FMU state is NULL, already freed or not from this instance".into())
        }
    }

    /// Stores `snapshot` into `*slot`: overwrites an existing state of ours, or allocates one.
    pub(crate) fn store_snapshot(
        &mut self,
        slot: *mut fmi2FMUstate,
        snapshot: Snapshot<M::State>,
    ) -> Outcome {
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

    /// The serialized FMU state (see [`SERIALIZED_STATE_LAYOUT`]).
    pub(crate) fn serialize(&self, snapshot: &Snapshot<M::State>) -> Vec<u8> {
        let body = self.model.state_to_bytes(&snapshot.state);
        let mut bytes = Vec::with_capacity(STATE_HEADER + body.len() + 8);
        bytes.extend_from_slice(STATE_MAGIC);
        bytes.extend_from_slice(&STATE_VERSION.to_le_bytes());
        bytes.extend_from_slice(&snapshot.machine.bit().to_le_bytes());
        bytes.extend_from_slice(&(body.len() as u64).to_le_bytes());
        bytes.extend_from_slice(&body);
        let sum = state_checksum(&bytes);
        bytes.extend_from_slice(&sum.to_le_bytes());
        bytes
    }

    /// Inverse of `serialize`: refuses a wrong magic or version, a length that disagrees with
    /// the buffer, a checksum mismatch (any bit flip), an invalid state-machine tag, and whatever
    /// the model refuses in the body (shapes, non-finite values, an inconsistent time).
    pub(crate) fn deserialize(&self, bytes: &[u8]) -> Result<Snapshot<M::State>, String> {
        if bytes.len() < STATE_HEADER + 8 {
            return Err(format!(
                "the serialized FMU state is truncated ({} bytes, at least {} needed)",
                bytes.len(),
                STATE_HEADER + 8
            ));
        }
        if &bytes[..STATE_MAGIC.len()] != STATE_MAGIC {
            return Err("not a serialized FMU state of this wrapper (bad magic)".into());
        }
        let u16_at = |i: usize| u16::from_le_bytes([bytes[i], bytes[i + 1]]);
        let version = u16_at(8);
        if version != STATE_VERSION {
            return Err(format!(
                "the serialized FMU state has layout version {version} (this FMU reads {STATE_VERSION})"
            ));
        }
        let mut len = [0u8; 8];
        len.copy_from_slice(&bytes[12..20]);
        let body_len = u64::from_le_bytes(len);
        let expected = (STATE_HEADER as u64 + 8).checked_add(body_len);
        if expected != Some(bytes.len() as u64) {
            return Err(format!(
                "the serialized FMU state is truncated or padded: {} bytes, its header says {}",
                bytes.len(),
                expected.map_or("more than 2^64".to_string(), |e| e.to_string())
            ));
        }
        let (payload, sum) = bytes.split_at(bytes.len() - 8);
        let mut stored = [0u8; 8];
        stored.copy_from_slice(sum);
        if u64::from_le_bytes(stored) != state_checksum(payload) {
            return Err("the serialized FMU state is corrupt (checksum mismatch)".into());
        }
        let machine = Machine::from_bit(u16_at(10))
            .filter(|&m| m != Machine::Fatal) // never snapshotted: no call is legal in Fatal
            .ok_or("the serialized FMU state has an invalid state-machine tag")?;
        Ok(Snapshot {
            machine,
            state: self.model.state_from_bytes(&payload[STATE_HEADER..])?,
        })
    }

    pub(crate) fn free_snapshots(&mut self) {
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
pub(crate) fn call_logger(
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

pub(crate) fn c_text(message: &str) -> CString {
    CString::new(message.replace('\0', " ")).expect("NUL bytes replaced")
}

pub(crate) fn non_null<T>(p: *const T, what: &str) -> Outcome {
    if p.is_null() {
        Err(format!("argument {what} must not be NULL"))
    } else {
        Ok(())
    }
}

/// The array arguments of the get/set functions: NULL is allowed only when `n == 0`.
pub(crate) unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], String> {
    if n == 0 {
        return Ok(&[]);
    }
    non_null(p, what)?;
    Ok(std::slice::from_raw_parts(p, n))
}

pub(crate) unsafe fn slice_mut<'a, T>(
    p: *mut T,
    n: usize,
    what: &str,
) -> Result<&'a mut [T], String> {
    if n == 0 {
        return Ok(&mut []);
    }
    non_null(p, what)?;
    Ok(std::slice::from_raw_parts_mut(p, n))
}

/// The get/set functions of a type the FMU has no variables of: only empty calls succeed.
pub(crate) fn no_variables_of_type(type_name: &str, vr: &[fmi2ValueReference]) -> Outcome {
    match vr.first() {
        Some(r) => Err(format!(
            "unknown {type_name} value reference {r} (the FMU has no {type_name} variables)"
        )),
        None => Ok(()),
    }
}

pub(crate) fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// [`guarded`] for a body that may end non-fatally: `Ok(fmi2Warning)` or `Ok(fmi2Discard)` is
/// returned as is and leaves the state machine where it was (the body logs why).
pub(crate) unsafe fn guarded_status<M: Model>(
    c: fmi2Component,
    function: &'static str,
    allowed: u16,
    body: impl FnOnce(&mut Instance<M>) -> Result<fmi2Status, String>,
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
            Ok(status) => status,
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

/// Runs `body` on the instance behind `c` if `function` is allowed in its current state
/// (`allowed`, a [`mask`]). NULL instance -> fmi2Error; illegal call -> log + fmi2Error + error
/// state; `Err` -> log + fmi2Error + error state; panic -> log + fmi2Fatal + fatal state.
pub(crate) unsafe fn guarded<M: Model>(
    c: fmi2Component,
    function: &'static str,
    allowed: u16,
    body: impl FnOnce(&mut Instance<M>) -> Outcome,
) -> fmi2Status {
    guarded_status::<M>(c, function, allowed, |inst| body(inst).map(|()| fmi2OK))
}
