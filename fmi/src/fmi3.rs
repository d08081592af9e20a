//! The FMI 3.0 C ABI (`fmi3Functions.h` of the modelica/fmi-standard
//! repository), generic over the mechanism: [`crate::export_fmi!`] exports
//! one `#[no_mangle]` function per name, each calling the function of the
//! same name here. Model Exchange and Co-Simulation; no scheduled
//! execution, clocks, FMU states or variable types other than Float64
//! (those functions exist, as the standard requires, and refuse with
//! `fmi3Error` and a logged reason).

#![allow(clippy::missing_safety_doc, clippy::too_many_arguments)]

use std::ffi::{CString, c_char, c_void};

use lagrangen_runtime::Mechanism;

use crate::Export;
use crate::ffi::{self, Handle, Logger, call, put, slice, slice_mut, text};
use crate::instance::{Fault, Interface, Status};

/// `fmi3GetVersion`.
pub fn version() -> *const c_char {
    c"3.0".as_ptr()
}

/// `fmi3InstantiateModelExchange` and `fmi3InstantiateCoSimulation`: a new
/// instance, or null (with the reason logged) for a wrong instantiation
/// token or a missing name.
pub unsafe fn instantiate<M: Mechanism>(
    export: Export<M>,
    interface: Interface,
    name: *const c_char,
    token: *const c_char,
    environment: *mut c_void,
    log: Option<ffi::Fmi3LogFn>,
    logging_on: bool,
) -> *mut c_void {
    let logger = Logger::Fmi3 { callback: log, environment };
    // SAFETY: the FMI contract for strings.
    let (name, token) = unsafe { (text(name), text(token)) };
    let fail = |m: &str| {
        ffi::log_to(&logger, c"", Status::Error, "instantiate", m);
        std::ptr::null_mut()
    };
    let Some(name) = name else { return fail("the instance name is a null pointer") };
    if token.as_deref() != Some(export.token) {
        return fail(&format!("the instantiation token {:?} is not this FMU's ({}): modelDescription.xml and the binary come from different builds", token.unwrap_or_default(), export.token));
    }
    let call = match interface {
        Interface::ModelExchange => "fmi3InstantiateModelExchange",
        Interface::CoSimulation => "fmi3InstantiateCoSimulation",
    };
    ffi::new_handle(export, interface, CString::new(name).unwrap_or_default(), logger, logging_on, call)
}

/// `fmi3FreeInstance`.
pub unsafe fn free_instance<M: Mechanism>(p: *mut c_void) {
    if !p.is_null() {
        // SAFETY: a pointer from `instantiate`, freed once (the FMI contract).
        drop(unsafe { Box::from_raw(p as *mut Handle<M>) });
    }
}

/// `fmi3SetDebugLogging`.
pub unsafe fn set_debug_logging<M: Mechanism>(p: *mut c_void, on: bool) -> i32 {
    unsafe {
        call::<M>(p, "fmi3SetDebugLogging", |h| {
            h.logging_on = on;
            Ok(())
        })
    }
}

/// `fmi3EnterInitializationMode`.
pub unsafe fn enter_initialization_mode<M: Mechanism>(p: *mut c_void, tol_defined: bool, tol: f64, start: f64) -> i32 {
    unsafe { call::<M>(p, "fmi3EnterInitializationMode", |h| h.instance.setup(tol_defined.then_some(tol), start, true)) }
}

/// `fmi3ExitInitializationMode`.
pub unsafe fn exit_initialization_mode<M: Mechanism>(p: *mut c_void) -> i32 {
    unsafe { call::<M>(p, "fmi3ExitInitializationMode", |h| h.instance.exit_initialization()) }
}

/// `fmi3EnterEventMode`.
pub unsafe fn enter_event_mode<M: Mechanism>(p: *mut c_void) -> i32 {
    unsafe { call::<M>(p, "fmi3EnterEventMode", |h| h.instance.enter_event_mode()) }
}

/// `fmi3Terminate`.
pub unsafe fn terminate<M: Mechanism>(p: *mut c_void) -> i32 {
    unsafe { call::<M>(p, "fmi3Terminate", |h| h.instance.terminate()) }
}

/// `fmi3Reset`.
pub unsafe fn reset<M: Mechanism>(p: *mut c_void) -> i32 {
    unsafe {
        call::<M>(p, "fmi3Reset", |h| {
            h.instance.reset();
            Ok(())
        })
    }
}

/// `fmi3GetFloat64`.
pub unsafe fn get_float64<M: Mechanism>(p: *mut c_void, vrs: *const u32, nvr: usize, values: *mut f64, nvalues: usize) -> i32 {
    unsafe {
        call::<M>(p, "fmi3GetFloat64", |h| {
            let vrs = slice(vrs, nvr, "valueReferences")?;
            let values = slice_mut(values, nvalues, "values")?;
            ffi::get_all(&mut h.instance, vrs, values)
        })
    }
}

/// `fmi3SetFloat64`.
pub unsafe fn set_float64<M: Mechanism>(p: *mut c_void, vrs: *const u32, nvr: usize, values: *const f64, nvalues: usize) -> i32 {
    unsafe {
        call::<M>(p, "fmi3SetFloat64", |h| {
            let vrs = slice(vrs, nvr, "valueReferences")?;
            let values = slice(values, nvalues, "values")?;
            ffi::set_all(&mut h.instance, vrs, values)
        })
    }
}

/// The get and set functions of the types this FMU has no variable of.
pub unsafe fn other_type<M: Mechanism>(p: *mut c_void, call_name: &str, type_name: &str, vrs: *const u32, nvr: usize) -> i32 {
    unsafe {
        call::<M>(p, call_name, |_| {
            let vrs = slice(vrs, nvr, "valueReferences")?;
            ffi::no_such_type(vrs, type_name)
        })
    }
}

/// A function of the standard that this FMU does not provide (its
/// capability flag in modelDescription.xml says so): the error status, with why.
pub unsafe fn unsupported<M: Mechanism>(p: *mut c_void, call_name: &str, why: &str) -> i32 {
    unsafe { call::<M>(p, call_name, |_| Err(Fault::error(format!("not provided by this FMU: {why}")))) }
}

/// `fmi3GetDirectionalDerivative`.
pub unsafe fn get_directional_derivative<M: Mechanism>(
    p: *mut c_void,
    unknowns: *const u32,
    n_unknowns: usize,
    knowns: *const u32,
    n_knowns: usize,
    seed: *const f64,
    n_seed: usize,
    sensitivity: *mut f64,
    n_sensitivity: usize,
) -> i32 {
    unsafe {
        call::<M>(p, "fmi3GetDirectionalDerivative", |h| {
            let unknowns = slice(unknowns, n_unknowns, "unknowns")?;
            let knowns = slice(knowns, n_knowns, "knowns")?;
            let seed = slice(seed, n_seed, "seed")?;
            let out = slice_mut(sensitivity, n_sensitivity, "sensitivity")?;
            h.instance.directional_derivative(unknowns, knowns, seed, out)
        })
    }
}

/// `fmi3EvaluateDiscreteStates`.
pub unsafe fn evaluate_discrete_states<M: Mechanism>(p: *mut c_void) -> i32 {
    unsafe { call::<M>(p, "fmi3EvaluateDiscreteStates", |h| h.instance.update_discrete_states()) }
}

/// `fmi3UpdateDiscreteStates`: no discrete states, no events, no time events.
pub unsafe fn update_discrete_states<M: Mechanism>(p: *mut c_void, need_update: *mut bool, terminate: *mut bool, nominals_changed: *mut bool, values_changed: *mut bool, next_defined: *mut bool, next_time: *mut f64) -> i32 {
    unsafe {
        call::<M>(p, "fmi3UpdateDiscreteStates", |h| {
            h.instance.update_discrete_states()?;
            for b in [need_update, terminate, nominals_changed, values_changed, next_defined] {
                put(b, false);
            }
            put(next_time, 0.0);
            Ok(())
        })
    }
}

/// `fmi3EnterContinuousTimeMode`.
pub unsafe fn enter_continuous_time_mode<M: Mechanism>(p: *mut c_void) -> i32 {
    unsafe { call::<M>(p, "fmi3EnterContinuousTimeMode", |h| h.instance.enter_continuous_time_mode()) }
}

/// `fmi3CompletedIntegratorStep`: never an event, never a stop.
pub unsafe fn completed_integrator_step<M: Mechanism>(p: *mut c_void, enter_event: *mut bool, terminate: *mut bool) -> i32 {
    unsafe {
        call::<M>(p, "fmi3CompletedIntegratorStep", |_| {
            put(enter_event, false);
            put(terminate, false);
            Ok(())
        })
    }
}

/// `fmi3SetTime`.
pub unsafe fn set_time<M: Mechanism>(p: *mut c_void, t: f64) -> i32 {
    unsafe { call::<M>(p, "fmi3SetTime", |h| h.instance.set_time(t)) }
}

/// `fmi3SetContinuousStates`.
pub unsafe fn set_continuous_states<M: Mechanism>(p: *mut c_void, x: *const f64, n: usize) -> i32 {
    unsafe { call::<M>(p, "fmi3SetContinuousStates", |h| h.instance.set_continuous_states(slice(x, n, "continuousStates")?)) }
}

/// `fmi3GetContinuousStateDerivatives`.
pub unsafe fn get_continuous_state_derivatives<M: Mechanism>(p: *mut c_void, dx: *mut f64, n: usize) -> i32 {
    unsafe { call::<M>(p, "fmi3GetContinuousStateDerivatives", |h| h.instance.derivatives(slice_mut(dx, n, "derivatives")?)) }
}

/// `fmi3GetEventIndicators`: there are none.
pub unsafe fn get_event_indicators<M: Mechanism>(p: *mut c_void, n: usize) -> i32 {
    unsafe {
        call::<M>(p, "fmi3GetEventIndicators", |_| match n {
            0 => Ok(()),
            _ => Err(Fault::error(format!("the model has no event indicators, not {n}"))),
        })
    }
}

/// `fmi3GetContinuousStates`.
pub unsafe fn get_continuous_states<M: Mechanism>(p: *mut c_void, x: *mut f64, n: usize) -> i32 {
    unsafe { call::<M>(p, "fmi3GetContinuousStates", |h| h.instance.continuous_states(slice_mut(x, n, "continuousStates")?)) }
}

/// `fmi3GetNominalsOfContinuousStates`: 1 for each (SI units).
pub unsafe fn get_nominals_of_continuous_states<M: Mechanism>(p: *mut c_void, x: *mut f64, n: usize) -> i32 {
    unsafe {
        call::<M>(p, "fmi3GetNominalsOfContinuousStates", |h| {
            let out = slice_mut(x, n, "nominals")?;
            if n != h.instance.layout().nx {
                return Err(Fault::error(format!("the model has {} continuous states, not {n}", h.instance.layout().nx)));
            }
            out.iter_mut().for_each(|v| *v = 1.0);
            Ok(())
        })
    }
}

/// `fmi3GetNumberOfEventIndicators`: 0.
pub unsafe fn get_number_of_event_indicators<M: Mechanism>(p: *mut c_void, n: *mut usize) -> i32 {
    unsafe {
        call::<M>(p, "fmi3GetNumberOfEventIndicators", |_| {
            put(n, 0);
            Ok(())
        })
    }
}

/// `fmi3GetNumberOfContinuousStates`: 2·nq.
pub unsafe fn get_number_of_continuous_states<M: Mechanism>(p: *mut c_void, n: *mut usize) -> i32 {
    unsafe {
        call::<M>(p, "fmi3GetNumberOfContinuousStates", |h| {
            put(n, h.instance.layout().nx);
            Ok(())
        })
    }
}

/// `fmi3EnterStepMode`: Co-Simulation without event mode is in step mode after initialization already.
pub unsafe fn enter_step_mode<M: Mechanism>(p: *mut c_void) -> i32 {
    unsafe {
        call::<M>(p, "fmi3EnterStepMode", |h| match h.instance.phase() {
            crate::instance::Phase::Step => Ok(()),
            ph => Err(Fault::error(format!("entering step mode is not allowed in {} (this FMU has no event mode in Co-Simulation)", ph.noun()))),
        })
    }
}

/// `fmi3DoStep`.
pub unsafe fn do_step<M: Mechanism>(p: *mut c_void, t: f64, h: f64, event: *mut bool, terminate: *mut bool, early: *mut bool, last: *mut f64) -> i32 {
    unsafe {
        call::<M>(p, "fmi3DoStep", |hd| {
            let r = hd.instance.do_step(t, h);
            put(event, false);
            put(terminate, false);
            put(early, false);
            put(last, hd.instance.time());
            r
        })
    }
}
