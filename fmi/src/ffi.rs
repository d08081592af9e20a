//! What the two C ABIs share: the handle that an importer holds, pointers
//! turned into slices with their null checks, panics stopped at the
//! boundary, and faults sent to the importer's logger.
//!
//! # Safety
//!
//! This module and `fmi3`, `fmi2` are the only `unsafe` code of an FMU. The
//! contract is the FMI standard's: an importer passes the instance pointer
//! that instantiate returned, arrays of the lengths it states, and
//! NUL-terminated strings. What can be checked is checked: a null instance
//! or array is refused with the error status, a panic never unwinds into
//! the importer (it becomes the fatal status), and every length is
//! compared with the model's before an array is read. What cannot be
//! checked (a dangling pointer, an array shorter than its stated length) is
//! undefined behaviour in any FMU.

use std::ffi::{CStr, CString, c_char, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

use lagrangen_runtime::Mechanism;

use crate::instance::{Fault, Instance, Status};

/// How faults reach the importer.
pub enum Logger {
    /// FMI 3's `fmi3LogMessageCallback` and its instance environment.
    Fmi3 { callback: Option<Fmi3LogFn>, environment: *mut c_void },
    /// FMI 2's variadic `logger` of `fmi2CallbackFunctions`.
    Fmi2 { callback: Option<Fmi2Log>, environment: *mut c_void },
}

/// `void (*)(fmi3InstanceEnvironment, fmi3Status, fmi3String category, fmi3String message)`.
pub type Fmi3LogFn = unsafe extern "C" fn(*mut c_void, i32, *const c_char, *const c_char);
/// `void (*)(fmi2ComponentEnvironment, fmi2String instanceName, fmi2Status, fmi2String category, fmi2String message, ...)`.
pub type Fmi2Log = unsafe extern "C" fn(*mut c_void, *const c_char, i32, *const c_char, *const c_char, ...);

/// What an importer's instance pointer points to.
pub(crate) struct Handle<M: Mechanism> {
    pub instance: Instance<M>,
    pub name: CString,
    pub logger: Logger,
    pub logging_on: bool,
}

/// A new instance behind a pointer for the importer, or null with the reason
/// logged (a start value refused, a panic). Both standards' instantiate end here.
pub(crate) fn new_handle<M: Mechanism>(export: crate::Export<M>, interface: crate::instance::Interface, name: CString, logger: Logger, logging_on: bool, call: &str) -> *mut c_void {
    match catch_unwind(AssertUnwindSafe(|| Instance::new(export.model, interface, export.start))) {
        Ok(Ok(instance)) => Box::into_raw(Box::new(Handle { instance, name, logger, logging_on })) as *mut c_void,
        Ok(Err(f)) => {
            log_to(&logger, &name, Status::Error, call, &f.message);
            std::ptr::null_mut()
        }
        Err(_) => {
            log_to(&logger, &name, Status::Fatal, call, "internal error (a panic in the FMU) while instantiating");
            std::ptr::null_mut()
        }
    }
}

/// A C string or text for a null pointer.
pub(crate) unsafe fn text(s: *const c_char) -> Option<String> {
    if s.is_null() {
        None
    } else {
        // SAFETY: the FMI contract: a non-null string is NUL-terminated.
        Some(unsafe { CStr::from_ptr(s) }.to_string_lossy().into_owned())
    }
}

fn c_text(s: &str) -> CString {
    CString::new(s.replace('\0', " ")).unwrap_or_default()
}

impl<M: Mechanism> Handle<M> {
    /// Sends a message to the importer's logger (a fault always; other
    /// messages only with logging on).
    pub fn log(&self, status: Status, category: &str, message: &str) {
        if status < Status::Warning && !self.logging_on {
            return;
        }
        log_to(&self.logger, &self.name, status, category, message);
    }
}

/// Sends one message through a logger.
pub fn log_to(logger: &Logger, name: &CStr, status: Status, category: &str, message: &str) {
    let (cat, msg) = (c_text(category), c_text(message));
    match logger {
        // SAFETY: the importer's callback, with the environment it gave, and
        // NUL-terminated strings that live across the call.
        Logger::Fmi3 { callback: Some(cb), environment } => unsafe { cb(*environment, status as i32, cat.as_ptr(), msg.as_ptr()) },
        // SAFETY: as above; the message goes through "%s" so that a `%` in
        // it is not read as a format directive.
        Logger::Fmi2 { callback: Some(cb), environment } => unsafe { cb(*environment, name.as_ptr(), status as i32, cat.as_ptr(), c"%s".as_ptr(), msg.as_ptr()) },
        _ => {}
    }
}

/// The handle behind an instance pointer, or `None` for null.
///
/// # Safety
/// `p` is null or a pointer returned by this FMU's instantiate and not yet freed.
pub(crate) unsafe fn handle<'a, M: Mechanism>(p: *mut c_void) -> Option<&'a mut Handle<M>> {
    // SAFETY: the caller's contract.
    unsafe { (p as *mut Handle<M>).as_mut() }
}

/// A slice from an array pointer and its length; a null pointer is an
/// error unless the length is 0.
///
/// # Safety
/// A non-null `p` points to `n` readable values.
pub(crate) unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], Fault> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(Fault::error(format!("the array `{what}` is a null pointer, with {n} entries")));
    }
    // SAFETY: the caller's contract.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// A mutable slice from an array pointer and its length.
///
/// # Safety
/// A non-null `p` points to `n` writable values not aliased during the call.
pub(crate) unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Result<&'a mut [T], Fault> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(Fault::error(format!("the array `{what}` is a null pointer, with {n} entries")));
    }
    // SAFETY: the caller's contract.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// Writes `v` through an out-pointer that may be null (then nothing is written).
///
/// # Safety
/// A non-null `p` is writable.
pub(crate) unsafe fn put<T>(p: *mut T, v: T) {
    if !p.is_null() {
        // SAFETY: the caller's contract.
        unsafe { p.write(v) };
    }
}

/// Runs a call on the instance behind `p`: a null instance is an error
/// status, a fault is logged with `call` as its category and returns its
/// status, and a panic is caught, logged and returns the fatal status.
///
/// # Safety
/// As [`handle`].
pub(crate) unsafe fn call<M: Mechanism>(p: *mut c_void, call: &str, f: impl FnOnce(&mut Handle<M>) -> Result<(), Fault>) -> i32 {
    // SAFETY: the caller's contract.
    let Some(h) = (unsafe { handle::<M>(p) }) else {
        return Status::Error as i32;
    };
    let outcome = catch_unwind(AssertUnwindSafe(|| f(&mut *h)));
    match outcome {
        Ok(Ok(())) => Status::Ok as i32,
        Ok(Err(fault)) => {
            h.log(fault.status, call, &fault.message);
            fault.status as i32
        }
        Err(_) => {
            h.log(Status::Fatal, call, "internal error (a panic in the FMU); the instance cannot be used any more");
            Status::Fatal as i32
        }
    }
}

/// Get for each value reference.
pub(crate) fn get_all<M: Mechanism>(inst: &mut Instance<M>, vrs: &[u32], values: &mut [f64]) -> Result<(), Fault> {
    if vrs.len() != values.len() {
        return Err(Fault::error(format!("{} value references but {} values", vrs.len(), values.len())));
    }
    for (v, vr) in values.iter_mut().zip(vrs) {
        *v = inst.get(*vr)?;
    }
    Ok(())
}

/// Set for each value reference.
pub(crate) fn set_all<M: Mechanism>(inst: &mut Instance<M>, vrs: &[u32], values: &[f64]) -> Result<(), Fault> {
    if vrs.len() != values.len() {
        return Err(Fault::error(format!("{} value references but {} values", vrs.len(), values.len())));
    }
    for (v, vr) in values.iter().zip(vrs) {
        inst.set(*vr, *v)?;
    }
    Ok(())
}

/// The fault for a variable type that this FMU has none of: every variable is a Float64/Real.
pub(crate) fn no_such_type(vrs: &[u32], type_name: &str) -> Result<(), Fault> {
    match vrs.first() {
        None => Ok(()),
        Some(vr) => Err(Fault::error(format!("value reference {vr} is not a {type_name} variable: every variable of this FMU is a {}", if type_name.starts_with("fmi2") { "fmi2Real" } else { "Float64" }))),
    }
}
