//! The FMI layer of lagrangen's FMUs: any [`lagrangen_runtime::Mechanism`]
//! behind the C ABI of FMI 3.0 and FMI 2.0, for Model Exchange and
//! Co-Simulation, in one binary.
//!
//! An FMU's crate (written by `lagrangen fmu`) is the standalone generated
//! model crate plus one line:
//!
//! ```ignore
//! lagrangen_fmi::export_fmi!(model = my_model::slider_crank::Model, token = "{…}", start = [("l2", 0.05)]);
//! ```
//!
//! which exports every function of both standards (`fmi3GetFloat64`,
//! `fmi2GetReal`, …) for that model. The `token` is the instantiation
//! token (FMI 2's GUID) of the FMU's `modelDescription.xml`, which
//! [`description`] writes from the same [`layout`], so the value references
//! of the binary and of the XML are one numbering.
//!
//! - **Model Exchange:** the continuous states are x = [q, q̇] (SI units),
//!   their derivatives the generated `rhs`; no event indicators.
//! - **Co-Simulation:** each `DoStep` integrates with lagrangen-numerics'
//!   Radau IIA (order 5, L-stable) and the generated `jacobian_x`, with the
//!   inputs held over the step, and ends exactly on the communication point.
//! - **Faults:** a call that is refused (a wrong value reference, a wrong
//!   order, a null pointer, a NaN or a parameter set that the model file's
//!   requirements refuse, a state outside the equations' domain) returns the
//!   error status and logs the reason through the importer's logger; a
//!   panic never crosses into the importer.
//!
//! `unsafe` lives in `ffi`, `fmi3` and `fmi2` only; [`instance`] (the state
//! machine and the calls into the model) is safe Rust.
//!
//! Written against the standard's headers (modelica/fmi-standard,
//! `fmi3Functions.h`; FMI 2.0.4's `fmi2Functions.h`) rather than on the
//! `fmi-export` crate, which exports FMI 3.0 only, from a derive over a
//! struct's fields: lagrangen's models need FMI 2.0 too, and their
//! variables come from the `Mechanism` trait.

#![deny(unsafe_op_in_unsafe_fn)]

pub mod description;
pub mod ffi;
pub mod fmi2;
pub mod fmi3;
pub mod instance;
pub mod layout;

pub use lagrangen_runtime;

/// What an exported FMU is made of: the model, its instantiation token and
/// the start values that differ from the model file's (`--set`).
pub struct Export<M> {
    /// The model (a generated module's unit type `Model`).
    pub model: M,
    /// The instantiation token (FMI 3) and GUID (FMI 2) of its modelDescription.xml.
    pub token: &'static str,
    /// Parameter start values, SI units, applied over the model file's.
    pub start: &'static [(&'static str, f64)],
}

/// Exports the FMI 3.0 and FMI 2.0 functions for one model; see the [crate docs](crate).
#[macro_export]
macro_rules! export_fmi {
    (model = $model:path, token = $token:expr, start = [$(($n:expr, $v:expr)),* $(,)?] $(,)?) => {
        const _: () = {
            use ::std::ffi::{c_char, c_void};
            use $crate::fmi2::{CallbackFunctions, EventInfo};
            use $crate::{fmi2 as f2, fmi3 as f3};
            type M = $model;
            fn export() -> $crate::Export<M> {
                $crate::Export { model: $model, token: $token, start: &[$(($n, $v)),*] }
            }

            // ---------------- FMI 3.0 ----------------
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3GetVersion() -> *const c_char { f3::version() }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetDebugLogging(i: *mut c_void, on: bool, _n: usize, _c: *const *const c_char) -> i32 { unsafe { f3::set_debug_logging::<M>(i, on) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3InstantiateModelExchange(name: *const c_char, token: *const c_char, _res: *const c_char, _vis: bool, log_on: bool, env: *mut c_void, log: Option<$crate::ffi::Fmi3LogFn>) -> *mut c_void {
                unsafe { f3::instantiate::<M>(export(), $crate::instance::Interface::ModelExchange, name, token, env, log, log_on) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3InstantiateCoSimulation(name: *const c_char, token: *const c_char, _res: *const c_char, _vis: bool, log_on: bool, _event_mode: bool, _early: bool, _req: *const u32, _nreq: usize, env: *mut c_void, log: Option<$crate::ffi::Fmi3LogFn>, _upd: *const c_void) -> *mut c_void {
                unsafe { f3::instantiate::<M>(export(), $crate::instance::Interface::CoSimulation, name, token, env, log, log_on) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(_name: *const c_char, _token: *const c_char, _res: *const c_char, _vis: bool, _log_on: bool, env: *mut c_void, log: Option<$crate::ffi::Fmi3LogFn>, _a: *const c_void, _b: *const c_void, _c: *const c_void) -> *mut c_void {
                $crate::ffi::log_to(&$crate::ffi::Logger::Fmi3 { callback: log, environment: env }, c"", $crate::instance::Status::Error, "fmi3InstantiateScheduledExecution", "this FMU provides Model Exchange and Co-Simulation, not Scheduled Execution");
                ::std::ptr::null_mut()
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3FreeInstance(i: *mut c_void) { unsafe { f3::free_instance::<M>(i) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterInitializationMode(i: *mut c_void, tol_def: bool, tol: f64, start: f64, _stop_def: bool, _stop: f64) -> i32 { unsafe { f3::enter_initialization_mode::<M>(i, tol_def, tol, start) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3ExitInitializationMode(i: *mut c_void) -> i32 { unsafe { f3::exit_initialization_mode::<M>(i) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterEventMode(i: *mut c_void) -> i32 { unsafe { f3::enter_event_mode::<M>(i) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3Terminate(i: *mut c_void) -> i32 { unsafe { f3::terminate::<M>(i) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3Reset(i: *mut c_void) -> i32 { unsafe { f3::reset::<M>(i) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetFloat64(i: *mut c_void, vr: *const u32, nvr: usize, v: *mut f64, nv: usize) -> i32 { unsafe { f3::get_float64::<M>(i, vr, nvr, v, nv) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetFloat64(i: *mut c_void, vr: *const u32, nvr: usize, v: *const f64, nv: usize) -> i32 { unsafe { f3::set_float64::<M>(i, vr, nvr, v, nv) } }
            $crate::__fmi3_other_types!(M;
                fmi3GetFloat32 fmi3SetFloat32 "Float32", fmi3GetInt8 fmi3SetInt8 "Int8", fmi3GetUInt8 fmi3SetUInt8 "UInt8",
                fmi3GetInt16 fmi3SetInt16 "Int16", fmi3GetUInt16 fmi3SetUInt16 "UInt16", fmi3GetInt32 fmi3SetInt32 "Int32",
                fmi3GetUInt32 fmi3SetUInt32 "UInt32", fmi3GetInt64 fmi3SetInt64 "Int64", fmi3GetUInt64 fmi3SetUInt64 "UInt64",
                fmi3GetBoolean fmi3SetBoolean "Boolean", fmi3GetString fmi3SetString "String");
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetBinary(i: *mut c_void, vr: *const u32, nvr: usize, _s: *mut usize, _v: *mut *const u8, _nv: usize) -> i32 { unsafe { f3::other_type::<M>(i, "fmi3GetBinary", "Binary", vr, nvr) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetBinary(i: *mut c_void, vr: *const u32, nvr: usize, _s: *const usize, _v: *const *const u8, _nv: usize) -> i32 { unsafe { f3::other_type::<M>(i, "fmi3SetBinary", "Binary", vr, nvr) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetClock(i: *mut c_void, vr: *const u32, nvr: usize, _v: *mut bool) -> i32 { unsafe { f3::other_type::<M>(i, "fmi3GetClock", "Clock", vr, nvr) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetClock(i: *mut c_void, vr: *const u32, nvr: usize, _v: *const bool) -> i32 { unsafe { f3::other_type::<M>(i, "fmi3SetClock", "Clock", vr, nvr) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(i: *mut c_void, _vr: u32, _n: *mut usize) -> i32 { unsafe { f3::unsupported::<M>(i, "fmi3GetNumberOfVariableDependencies", "per-element dependencies (providesPerElementDependencies = false; the dependencies are in modelDescription.xml)") } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetVariableDependencies(i: *mut c_void, _d: u32, _a: *mut usize, _b: *mut u32, _c: *mut usize, _k: *mut i32, _n: usize) -> i32 { unsafe { f3::unsupported::<M>(i, "fmi3GetVariableDependencies", "per-element dependencies (providesPerElementDependencies = false; the dependencies are in modelDescription.xml)") } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetFMUState(i: *mut c_void, _s: *mut *mut c_void) -> i32 { unsafe { f3::unsupported::<M>(i, "fmi3GetFMUState", "FMU states (canGetAndSetFMUState = false)") } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetFMUState(i: *mut c_void, _s: *mut c_void) -> i32 { unsafe { f3::unsupported::<M>(i, "fmi3SetFMUState", "FMU states (canGetAndSetFMUState = false)") } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3FreeFMUState(i: *mut c_void, _s: *mut *mut c_void) -> i32 { unsafe { f3::unsupported::<M>(i, "fmi3FreeFMUState", "FMU states (canGetAndSetFMUState = false)") } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SerializedFMUStateSize(i: *mut c_void, _s: *mut c_void, _n: *mut usize) -> i32 { unsafe { f3::unsupported::<M>(i, "fmi3SerializedFMUStateSize", "FMU states (canSerializeFMUState = false)") } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SerializeFMUState(i: *mut c_void, _s: *mut c_void, _b: *mut u8, _n: usize) -> i32 { unsafe { f3::unsupported::<M>(i, "fmi3SerializeFMUState", "FMU states (canSerializeFMUState = false)") } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3DeserializeFMUState(i: *mut c_void, _b: *const u8, _n: usize, _s: *mut *mut c_void) -> i32 { unsafe { f3::unsupported::<M>(i, "fmi3DeserializeFMUState", "FMU states (canSerializeFMUState = false)") } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetDirectionalDerivative(i: *mut c_void, u: *const u32, nu: usize, k: *const u32, nk: usize, s: *const f64, ns: usize, o: *mut f64, no: usize) -> i32 { unsafe { f3::get_directional_derivative::<M>(i, u, nu, k, nk, s, ns, o, no) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetAdjointDerivative(i: *mut c_void, _u: *const u32, _nu: usize, _k: *const u32, _nk: usize, _s: *const f64, _ns: usize, _o: *mut f64, _no: usize) -> i32 { unsafe { f3::unsupported::<M>(i, "fmi3GetAdjointDerivative", "adjoint derivatives (providesAdjointDerivatives = false)") } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterConfigurationMode(i: *mut c_void) -> i32 { unsafe { f3::unsupported::<M>(i, "fmi3EnterConfigurationMode", "structural parameters (there are none)") } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3ExitConfigurationMode(i: *mut c_void) -> i32 { unsafe { f3::unsupported::<M>(i, "fmi3ExitConfigurationMode", "structural parameters (there are none)") } }
            $crate::__fmi3_clock_functions!(M; fmi3GetIntervalDecimal fmi3GetIntervalFraction fmi3GetShiftDecimal fmi3GetShiftFraction fmi3SetIntervalDecimal fmi3SetIntervalFraction fmi3SetShiftDecimal fmi3SetShiftFraction);
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3ActivateModelPartition(i: *mut c_void, _c: u32, _t: f64) -> i32 { unsafe { f3::unsupported::<M>(i, "fmi3ActivateModelPartition", "Scheduled Execution") } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EvaluateDiscreteStates(i: *mut c_void) -> i32 { unsafe { f3::evaluate_discrete_states::<M>(i) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3UpdateDiscreteStates(i: *mut c_void, a: *mut bool, b: *mut bool, c: *mut bool, d: *mut bool, e: *mut bool, t: *mut f64) -> i32 { unsafe { f3::update_discrete_states::<M>(i, a, b, c, d, e, t) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterContinuousTimeMode(i: *mut c_void) -> i32 { unsafe { f3::enter_continuous_time_mode::<M>(i) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3CompletedIntegratorStep(i: *mut c_void, _no_set: bool, e: *mut bool, t: *mut bool) -> i32 { unsafe { f3::completed_integrator_step::<M>(i, e, t) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetTime(i: *mut c_void, t: f64) -> i32 { unsafe { f3::set_time::<M>(i, t) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetContinuousStates(i: *mut c_void, x: *const f64, n: usize) -> i32 { unsafe { f3::set_continuous_states::<M>(i, x, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(i: *mut c_void, x: *mut f64, n: usize) -> i32 { unsafe { f3::get_continuous_state_derivatives::<M>(i, x, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetEventIndicators(i: *mut c_void, _e: *mut f64, n: usize) -> i32 { unsafe { f3::get_event_indicators::<M>(i, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetContinuousStates(i: *mut c_void, x: *mut f64, n: usize) -> i32 { unsafe { f3::get_continuous_states::<M>(i, x, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(i: *mut c_void, x: *mut f64, n: usize) -> i32 { unsafe { f3::get_nominals_of_continuous_states::<M>(i, x, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(i: *mut c_void, n: *mut usize) -> i32 { unsafe { f3::get_number_of_event_indicators::<M>(i, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(i: *mut c_void, n: *mut usize) -> i32 { unsafe { f3::get_number_of_continuous_states::<M>(i, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterStepMode(i: *mut c_void) -> i32 { unsafe { f3::enter_step_mode::<M>(i) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetOutputDerivatives(i: *mut c_void, _v: *const u32, _nv: usize, _o: *const i32, _x: *mut f64, _n: usize) -> i32 { unsafe { f3::unsupported::<M>(i, "fmi3GetOutputDerivatives", "output derivatives (maxOutputDerivativeOrder = 0)") } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3DoStep(i: *mut c_void, t: f64, h: f64, _no_set: bool, e: *mut bool, term: *mut bool, early: *mut bool, last: *mut f64) -> i32 { unsafe { f3::do_step::<M>(i, t, h, e, term, early, last) } }

            // ---------------- FMI 2.0 ----------------
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char { f2::types_platform() }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetVersion() -> *const c_char { f2::version() }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetDebugLogging(c: *mut c_void, on: i32, _n: usize, _cat: *const *const c_char) -> i32 { unsafe { f2::set_debug_logging::<M>(c, on) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Instantiate(name: *const c_char, ty: i32, guid: *const c_char, _res: *const c_char, f: *const CallbackFunctions, _vis: i32, log_on: i32) -> *mut c_void { unsafe { f2::instantiate::<M>(export(), name, ty, guid, f, log_on) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2FreeInstance(c: *mut c_void) { unsafe { f2::free_instance::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetupExperiment(c: *mut c_void, tol_def: i32, tol: f64, start: f64, _stop_def: i32, _stop: f64) -> i32 { unsafe { f2::setup_experiment::<M>(c, tol_def, tol, start) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: *mut c_void) -> i32 { unsafe { f2::enter_initialization_mode::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: *mut c_void) -> i32 { unsafe { f2::exit_initialization_mode::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Terminate(c: *mut c_void) -> i32 { unsafe { f2::terminate::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Reset(c: *mut c_void) -> i32 { unsafe { f2::reset::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetReal(c: *mut c_void, vr: *const u32, n: usize, v: *mut f64) -> i32 { unsafe { f2::get_real::<M>(c, vr, n, v) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetReal(c: *mut c_void, vr: *const u32, n: usize, v: *const f64) -> i32 { unsafe { f2::set_real::<M>(c, vr, n, v) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetInteger(c: *mut c_void, vr: *const u32, n: usize, _v: *mut i32) -> i32 { unsafe { f3::other_type::<M>(c, "fmi2GetInteger", "fmi2Integer", vr, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetInteger(c: *mut c_void, vr: *const u32, n: usize, _v: *const i32) -> i32 { unsafe { f3::other_type::<M>(c, "fmi2SetInteger", "fmi2Integer", vr, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetBoolean(c: *mut c_void, vr: *const u32, n: usize, _v: *mut i32) -> i32 { unsafe { f3::other_type::<M>(c, "fmi2GetBoolean", "fmi2Boolean", vr, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetBoolean(c: *mut c_void, vr: *const u32, n: usize, _v: *const i32) -> i32 { unsafe { f3::other_type::<M>(c, "fmi2SetBoolean", "fmi2Boolean", vr, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetString(c: *mut c_void, vr: *const u32, n: usize, _v: *mut *const c_char) -> i32 { unsafe { f3::other_type::<M>(c, "fmi2GetString", "fmi2String", vr, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetString(c: *mut c_void, vr: *const u32, n: usize, _v: *const *const c_char) -> i32 { unsafe { f3::other_type::<M>(c, "fmi2SetString", "fmi2String", vr, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetFMUstate(c: *mut c_void, _s: *mut *mut c_void) -> i32 { unsafe { f3::unsupported::<M>(c, "fmi2GetFMUstate", "FMU states (canGetAndSetFMUstate = false)") } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetFMUstate(c: *mut c_void, _s: *mut c_void) -> i32 { unsafe { f3::unsupported::<M>(c, "fmi2SetFMUstate", "FMU states (canGetAndSetFMUstate = false)") } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2FreeFMUstate(c: *mut c_void, _s: *mut *mut c_void) -> i32 { unsafe { f3::unsupported::<M>(c, "fmi2FreeFMUstate", "FMU states (canGetAndSetFMUstate = false)") } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(c: *mut c_void, _s: *mut c_void, _n: *mut usize) -> i32 { unsafe { f3::unsupported::<M>(c, "fmi2SerializedFMUstateSize", "FMU states (canSerializeFMUstate = false)") } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(c: *mut c_void, _s: *mut c_void, _b: *mut u8, _n: usize) -> i32 { unsafe { f3::unsupported::<M>(c, "fmi2SerializeFMUstate", "FMU states (canSerializeFMUstate = false)") } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(c: *mut c_void, _b: *const u8, _n: usize, _s: *mut *mut c_void) -> i32 { unsafe { f3::unsupported::<M>(c, "fmi2DeSerializeFMUstate", "FMU states (canSerializeFMUstate = false)") } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(c: *mut c_void, u: *const u32, nu: usize, k: *const u32, nk: usize, dk: *const f64, du: *mut f64) -> i32 { unsafe { f2::get_directional_derivative::<M>(c, u, nu, k, nk, dk, du) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2EnterEventMode(c: *mut c_void) -> i32 { unsafe { f2::enter_event_mode::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2NewDiscreteStates(c: *mut c_void, e: *mut EventInfo) -> i32 { unsafe { f2::new_discrete_states::<M>(c, e) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2EnterContinuousTimeMode(c: *mut c_void) -> i32 { unsafe { f2::enter_continuous_time_mode::<M>(c) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2CompletedIntegratorStep(c: *mut c_void, _no_set: i32, e: *mut i32, t: *mut i32) -> i32 { unsafe { f2::completed_integrator_step::<M>(c, e, t) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetTime(c: *mut c_void, t: f64) -> i32 { unsafe { f2::set_time::<M>(c, t) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetContinuousStates(c: *mut c_void, x: *const f64, n: usize) -> i32 { unsafe { f2::set_continuous_states::<M>(c, x, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetDerivatives(c: *mut c_void, x: *mut f64, n: usize) -> i32 { unsafe { f2::get_derivatives::<M>(c, x, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetEventIndicators(c: *mut c_void, _e: *mut f64, n: usize) -> i32 { unsafe { f2::get_event_indicators::<M>(c, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetContinuousStates(c: *mut c_void, x: *mut f64, n: usize) -> i32 { unsafe { f2::get_continuous_states::<M>(c, x, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(c: *mut c_void, x: *mut f64, n: usize) -> i32 { unsafe { f2::get_nominals_of_continuous_states::<M>(c, x, n) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(c: *mut c_void, _v: *const u32, _n: usize, _o: *const i32, _x: *const f64) -> i32 { unsafe { f3::unsupported::<M>(c, "fmi2SetRealInputDerivatives", "input derivatives (canInterpolateInputs = false: inputs are held over a step)") } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(c: *mut c_void, _v: *const u32, _n: usize, _o: *const i32, _x: *mut f64) -> i32 { unsafe { f3::unsupported::<M>(c, "fmi2GetRealOutputDerivatives", "output derivatives (maxOutputDerivativeOrder = 0)") } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2DoStep(c: *mut c_void, t: f64, h: f64, _no_set: i32) -> i32 { unsafe { f2::do_step::<M>(c, t, h) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2CancelStep(c: *mut c_void) -> i32 { unsafe { f3::unsupported::<M>(c, "fmi2CancelStep", "asynchronous steps (fmi2DoStep never returns fmi2Pending)") } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetStatus(c: *mut c_void, _k: i32, _v: *mut i32) -> i32 { unsafe { f3::unsupported::<M>(c, "fmi2GetStatus", "asynchronous steps (fmi2DoStep never returns fmi2Pending)") } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetRealStatus(c: *mut c_void, k: i32, v: *mut f64) -> i32 { unsafe { f2::get_real_status::<M>(c, k, v) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(c: *mut c_void, _k: i32, _v: *mut i32) -> i32 { unsafe { f3::unsupported::<M>(c, "fmi2GetIntegerStatus", "integer statuses (there are none)") } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(c: *mut c_void, k: i32, v: *mut i32) -> i32 { unsafe { f2::get_boolean_status::<M>(c, k, v) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetStringStatus(c: *mut c_void, _k: i32, _v: *mut *const c_char) -> i32 { unsafe { f3::unsupported::<M>(c, "fmi2GetStringStatus", "string statuses (fmi2DoStep never returns fmi2Pending)") } }
        };
    };
}

/// The get and set pairs of FMI 3's types other than Float64 (an implementation detail of [`export_fmi!`]).
#[doc(hidden)]
#[macro_export]
macro_rules! __fmi3_other_types {
    ($m:ty; $($get:ident $set:ident $ty:literal),* $(,)?) => {
        $(
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn $get(i: *mut ::std::ffi::c_void, vr: *const u32, nvr: usize, _v: *mut ::std::ffi::c_void, _nv: usize) -> i32 { unsafe { $crate::fmi3::other_type::<$m>(i, stringify!($get), $ty, vr, nvr) } }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn $set(i: *mut ::std::ffi::c_void, vr: *const u32, nvr: usize, _v: *const ::std::ffi::c_void, _nv: usize) -> i32 { unsafe { $crate::fmi3::other_type::<$m>(i, stringify!($set), $ty, vr, nvr) } }
        )*
    };
}

/// FMI 3's clock interval and shift functions (an implementation detail of [`export_fmi!`]).
#[doc(hidden)]
#[macro_export]
macro_rules! __fmi3_clock_functions {
    ($m:ty; $($name:ident)*) => {
        $(
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn $name(i: *mut ::std::ffi::c_void, _vr: *const u32, _n: usize, _a: *mut ::std::ffi::c_void, _b: *mut ::std::ffi::c_void, _c: *mut ::std::ffi::c_void) -> i32 { unsafe { $crate::fmi3::unsupported::<$m>(i, stringify!($name), "clocks (the model has none)") } }
        )*
    };
}
