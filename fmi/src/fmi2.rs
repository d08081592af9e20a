//! The FMI 2.0 C ABI (`fmi2Functions.h`, FMI 2.0.4), generic over the
//! mechanism, exported by [`crate::export_fmi!`] beside FMI 3.0's from the
//! same [`Instance`](crate::instance::Instance). Model Exchange and Co-Simulation in one binary
//! (`fmi2Instantiate`'s `fmuType`); fmi2Real variables only; no FMU states,
//! no input or output derivatives.

#![allow(clippy::missing_safety_doc, clippy::too_many_arguments)]

use std::ffi::{CString, c_char, c_void};

use lagrangen_runtime::Mechanism;

use crate::Export;
use crate::ffi::{self, Logger, call, put, slice, slice_mut, text};
use crate::instance::{Fault, Interface, Status};

/// `fmi2CallbackFunctions`.
#[repr(C)]
pub struct CallbackFunctions {
    /// `logger`.
    pub logger: Option<ffi::Fmi2Log>,
    /// `allocateMemory` (not used: the FMU allocates with Rust's allocator).
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    /// `freeMemory` (not used).
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    /// `stepFinished` (not used: `fmi2DoStep` never returns `fmi2Pending`).
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, i32)>,
    /// `componentEnvironment`.
    pub component_environment: *mut c_void,
}

/// `fmi2EventInfo`.
#[repr(C)]
pub struct EventInfo {
    /// `newDiscreteStatesNeeded`.
    pub new_discrete_states_needed: i32,
    /// `terminateSimulation`.
    pub terminate_simulation: i32,
    /// `nominalsOfContinuousStatesChanged`.
    pub nominals_changed: i32,
    /// `valuesOfContinuousStatesChanged`.
    pub values_changed: i32,
    /// `nextEventTimeDefined`.
    pub next_event_time_defined: i32,
    /// `nextEventTime`.
    pub next_event_time: f64,
}

/// `fmi2GetTypesPlatform`.
pub fn types_platform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`.
pub fn version() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2Instantiate`: a new instance, or null (with the reason logged).
pub unsafe fn instantiate<M: Mechanism>(export: Export<M>, name: *const c_char, fmu_type: i32, guid: *const c_char, functions: *const CallbackFunctions, logging_on: i32) -> *mut c_void {
    // SAFETY: the FMI contract: a non-null `functions` points to the struct.
    let callbacks = unsafe { functions.as_ref() };
    let logger = Logger::Fmi2 { callback: callbacks.and_then(|c| c.logger), environment: callbacks.map_or(std::ptr::null_mut(), |c| c.component_environment) };
    // SAFETY: the FMI contract for strings.
    let (name, guid) = unsafe { (text(name), text(guid)) };
    let cname = CString::new(name.clone().unwrap_or_default()).unwrap_or_default();
    let fail = |m: &str| {
        ffi::log_to(&logger, &cname, Status::Error, "fmi2Instantiate", m);
        std::ptr::null_mut()
    };
    if callbacks.is_none() {
        return std::ptr::null_mut();
    }
    if name.is_none() {
        return fail("the instance name is a null pointer");
    }
    if guid.as_deref() != Some(export.token) {
        return fail(&format!("the GUID {:?} is not this FMU's ({}): modelDescription.xml and the binary come from different builds", guid.unwrap_or_default(), export.token));
    }
    let interface = match fmu_type {
        0 => Interface::ModelExchange,
        1 => Interface::CoSimulation,
        t => return fail(&format!("fmuType {t} is neither fmi2ModelExchange (0) nor fmi2CoSimulation (1)")),
    };
    ffi::new_handle(export, interface, cname, logger, logging_on != 0, "fmi2Instantiate")
}

/// `fmi2FreeInstance`.
pub unsafe fn free_instance<M: Mechanism>(p: *mut c_void) {
    unsafe { crate::fmi3::free_instance::<M>(p) }
}

/// `fmi2SetDebugLogging`.
pub unsafe fn set_debug_logging<M: Mechanism>(p: *mut c_void, on: i32) -> i32 {
    unsafe {
        call::<M>(p, "fmi2SetDebugLogging", |h| {
            h.logging_on = on != 0;
            Ok(())
        })
    }
}

/// `fmi2SetupExperiment`.
pub unsafe fn setup_experiment<M: Mechanism>(p: *mut c_void, tol_defined: i32, tol: f64, start: f64) -> i32 {
    unsafe { call::<M>(p, "fmi2SetupExperiment", |h| h.instance.setup((tol_defined != 0).then_some(tol), start, false)) }
}

/// `fmi2EnterInitializationMode`.
pub unsafe fn enter_initialization_mode<M: Mechanism>(p: *mut c_void) -> i32 {
    unsafe { call::<M>(p, "fmi2EnterInitializationMode", |h| h.instance.enter_initialization()) }
}

/// `fmi2ExitInitializationMode`.
pub unsafe fn exit_initialization_mode<M: Mechanism>(p: *mut c_void) -> i32 {
    unsafe { call::<M>(p, "fmi2ExitInitializationMode", |h| h.instance.exit_initialization()) }
}

/// `fmi2Terminate`.
pub unsafe fn terminate<M: Mechanism>(p: *mut c_void) -> i32 {
    unsafe { call::<M>(p, "fmi2Terminate", |h| h.instance.terminate()) }
}

/// `fmi2Reset`.
pub unsafe fn reset<M: Mechanism>(p: *mut c_void) -> i32 {
    unsafe {
        call::<M>(p, "fmi2Reset", |h| {
            h.instance.reset();
            Ok(())
        })
    }
}

/// `fmi2GetReal`.
pub unsafe fn get_real<M: Mechanism>(p: *mut c_void, vrs: *const u32, n: usize, values: *mut f64) -> i32 {
    unsafe {
        call::<M>(p, "fmi2GetReal", |h| {
            let vrs = slice(vrs, n, "vr")?;
            let values = slice_mut(values, n, "value")?;
            ffi::get_all(&mut h.instance, vrs, values)
        })
    }
}

/// `fmi2SetReal`.
pub unsafe fn set_real<M: Mechanism>(p: *mut c_void, vrs: *const u32, n: usize, values: *const f64) -> i32 {
    unsafe {
        call::<M>(p, "fmi2SetReal", |h| {
            let vrs = slice(vrs, n, "vr")?;
            let values = slice(values, n, "value")?;
            ffi::set_all(&mut h.instance, vrs, values)
        })
    }
}

/// `fmi2GetDirectionalDerivative`.
pub unsafe fn get_directional_derivative<M: Mechanism>(p: *mut c_void, unknowns: *const u32, nu: usize, knowns: *const u32, nk: usize, dv_known: *const f64, dv_unknown: *mut f64) -> i32 {
    unsafe {
        call::<M>(p, "fmi2GetDirectionalDerivative", |h| {
            let unknowns = slice(unknowns, nu, "vUnknown_ref")?;
            let knowns = slice(knowns, nk, "vKnown_ref")?;
            let seed = slice(dv_known, nk, "dvKnown")?;
            let out = slice_mut(dv_unknown, nu, "dvUnknown")?;
            h.instance.directional_derivative(unknowns, knowns, seed, out)
        })
    }
}

/// `fmi2EnterEventMode`.
pub unsafe fn enter_event_mode<M: Mechanism>(p: *mut c_void) -> i32 {
    unsafe { call::<M>(p, "fmi2EnterEventMode", |h| h.instance.enter_event_mode()) }
}

/// `fmi2NewDiscreteStates`: no discrete states, no events.
pub unsafe fn new_discrete_states<M: Mechanism>(p: *mut c_void, info: *mut EventInfo) -> i32 {
    unsafe {
        call::<M>(p, "fmi2NewDiscreteStates", |h| {
            h.instance.update_discrete_states()?;
            put(info, EventInfo { new_discrete_states_needed: 0, terminate_simulation: 0, nominals_changed: 0, values_changed: 0, next_event_time_defined: 0, next_event_time: 0.0 });
            Ok(())
        })
    }
}

/// `fmi2EnterContinuousTimeMode`.
pub unsafe fn enter_continuous_time_mode<M: Mechanism>(p: *mut c_void) -> i32 {
    unsafe { call::<M>(p, "fmi2EnterContinuousTimeMode", |h| h.instance.enter_continuous_time_mode()) }
}

/// `fmi2CompletedIntegratorStep`: never an event, never a stop.
pub unsafe fn completed_integrator_step<M: Mechanism>(p: *mut c_void, enter_event: *mut i32, terminate: *mut i32) -> i32 {
    unsafe {
        call::<M>(p, "fmi2CompletedIntegratorStep", |_| {
            put(enter_event, 0);
            put(terminate, 0);
            Ok(())
        })
    }
}

/// `fmi2SetTime`.
pub unsafe fn set_time<M: Mechanism>(p: *mut c_void, t: f64) -> i32 {
    unsafe { crate::fmi3::set_time::<M>(p, t) }
}

/// `fmi2SetContinuousStates`.
pub unsafe fn set_continuous_states<M: Mechanism>(p: *mut c_void, x: *const f64, n: usize) -> i32 {
    unsafe { call::<M>(p, "fmi2SetContinuousStates", |h| h.instance.set_continuous_states(slice(x, n, "x")?)) }
}

/// `fmi2GetDerivatives`.
pub unsafe fn get_derivatives<M: Mechanism>(p: *mut c_void, dx: *mut f64, n: usize) -> i32 {
    unsafe { call::<M>(p, "fmi2GetDerivatives", |h| h.instance.derivatives(slice_mut(dx, n, "derivatives")?)) }
}

/// `fmi2GetEventIndicators`: there are none.
pub unsafe fn get_event_indicators<M: Mechanism>(p: *mut c_void, n: usize) -> i32 {
    unsafe { crate::fmi3::get_event_indicators::<M>(p, n) }
}

/// `fmi2GetContinuousStates`.
pub unsafe fn get_continuous_states<M: Mechanism>(p: *mut c_void, x: *mut f64, n: usize) -> i32 {
    unsafe { call::<M>(p, "fmi2GetContinuousStates", |h| h.instance.continuous_states(slice_mut(x, n, "x")?)) }
}

/// `fmi2GetNominalsOfContinuousStates`.
pub unsafe fn get_nominals_of_continuous_states<M: Mechanism>(p: *mut c_void, x: *mut f64, n: usize) -> i32 {
    unsafe { crate::fmi3::get_nominals_of_continuous_states::<M>(p, x, n) }
}

/// `fmi2DoStep`.
pub unsafe fn do_step<M: Mechanism>(p: *mut c_void, t: f64, h: f64) -> i32 {
    unsafe { call::<M>(p, "fmi2DoStep", |hd| hd.instance.do_step(t, h)) }
}

/// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime` (2).
pub unsafe fn get_real_status<M: Mechanism>(p: *mut c_void, kind: i32, value: *mut f64) -> i32 {
    unsafe {
        call::<M>(p, "fmi2GetRealStatus", |h| match kind {
            2 => {
                put(value, h.instance.time());
                Ok(())
            }
            k => Err(Fault { status: Status::Discard, message: format!("status kind {k} has no real value") }),
        })
    }
}

/// `fmi2GetBooleanStatus`: `fmi2Terminated` (3) is false.
pub unsafe fn get_boolean_status<M: Mechanism>(p: *mut c_void, kind: i32, value: *mut i32) -> i32 {
    unsafe {
        call::<M>(p, "fmi2GetBooleanStatus", |_| match kind {
            3 => {
                put(value, 0);
                Ok(())
            }
            k => Err(Fault { status: Status::Discard, message: format!("status kind {k} has no boolean value") }),
        })
    }
}
