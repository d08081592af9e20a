//! The C ABI of both FMI versions, called as an importer calls it (through
//! `extern "C"` declarations of the exported symbols), on a pendulum written
//! by hand here: θ̈ = (τ − b·θ̇ − m·g·l·sin θ)/(m·l²), defined for |θ| < 10 rad
//! only, so that a state outside the domain can be reached. The checks are
//! the hand formula, central differences, energy conservation (b = 0) and
//! the error status with the logged reason for each kind of bad use.

use std::ffi::{CStr, c_char, c_void};
use std::sync::Mutex;

use lagrangen_runtime::{Kind, Mechanism, Parameters, UnknownName, Variable};

#[derive(Clone, Copy, Debug, Default)]
struct Pendulum;

#[derive(Clone, Debug)]
struct P {
    m: f64,
    l: f64,
    b: f64,
}

const G: f64 = 9.81;
const NAMES: [&str; 3] = ["m", "l", "b"];

impl Parameters for P {
    type Error = String;
    fn get(&self, n: &str) -> Option<f64> {
        match n {
            "m" => Some(self.m),
            "l" => Some(self.l),
            "b" => Some(self.b),
            _ => None,
        }
    }
    fn set(&mut self, n: &str, v: f64) -> Result<(), String> {
        if !v.is_finite() {
            return Err(format!("parameter `{n}` is {v}, not a finite number"));
        }
        match n {
            "m" => self.m = v,
            "l" => self.l = v,
            "b" => self.b = v,
            _ => return Err("no parameter of that name".into()),
        }
        Ok(())
    }
    fn validate(&self) -> Result<(), String> {
        if self.l <= 0.0 {
            return Err(format!("the rod must have a positive length (the requirement `l > 0` gives {})", self.l));
        }
        Ok(())
    }
}

fn accel(x: &[f64], u: &[f64], p: &P) -> f64 {
    let domain = if x[0].abs() < 10.0 { 0.0 } else { f64::NAN };
    (u[0] - p.b * x[1] - p.m * G * p.l * x[0].sin()) / (p.m * p.l * p.l) + domain
}

impl Mechanism for Pendulum {
    type Params = P;
    fn name(&self) -> &str {
        "pendulum"
    }
    fn count(&self, k: Kind) -> usize {
        match k {
            Kind::Coordinate | Kind::Input | Kind::Output => 1,
            Kind::State => 2,
            Kind::Parameter => 3,
            Kind::Equilibrium => 0,
        }
    }
    fn variable(&self, k: Kind, i: usize) -> Option<Variable<'_>> {
        let v = |name, unit, description| Some(Variable { name, unit, description });
        match (k, i) {
            (Kind::Coordinate | Kind::State, 0) => v("theta", "rad", "angle from the downward vertical"),
            (Kind::State, 1) => v("theta_dot", "rad/s", ""),
            (Kind::Input, 0) => v("tau", "N*m", "torque at the pivot"),
            // A hostile name: the model calls an output `time`.
            (Kind::Output, 0) => v("time", "m", "height of the bob"),
            (Kind::Parameter, j) if j < 3 => v(NAMES[j], ["kg", "m", "N*m*s/rad"][j], ""),
            _ => None,
        }
    }
    fn default_params(&self) -> P {
        P { m: 2.0, l: 0.5, b: 0.1 }
    }
    fn rhs(&self, x: &[f64], u: &[f64], p: &P, f: &mut [f64]) {
        f[0] = x[1];
        f[1] = accel(x, u, p);
    }
    fn jacobian_x(&self, x: &[f64], _u: &[f64], p: &P, j: &mut [f64]) {
        let ml2 = p.m * p.l * p.l;
        j.copy_from_slice(&[0.0, 1.0, -p.m * G * p.l * x[0].cos() / ml2, -p.b / ml2]);
    }
    fn jacobian_u(&self, _x: &[f64], _u: &[f64], p: &P, j: &mut [f64]) {
        j.copy_from_slice(&[0.0, 1.0 / (p.m * p.l * p.l)]);
    }
    fn rhs_and_jacobians(&self, x: &[f64], u: &[f64], p: &P, f: &mut [f64], jx: &mut [f64], ju: &mut [f64]) {
        self.rhs(x, u, p, f);
        self.jacobian_x(x, u, p, jx);
        self.jacobian_u(x, u, p, ju);
    }
    fn mass_matrix(&self, _q: &[f64], p: &P, m: &mut [f64]) {
        m[0] = p.m * p.l * p.l;
    }
    fn inverse_dynamics(&self, x: &[f64], qdd: &[f64], p: &P, tau: &mut [f64]) {
        tau[0] = p.m * p.l * p.l * qdd[0] + p.m * G * p.l * x[0].sin() + p.b * x[1];
    }
    fn energy(&self, x: &[f64], p: &P) -> f64 {
        0.5 * p.m * p.l * p.l * x[1] * x[1] - p.m * G * p.l * x[0].cos()
    }
    fn output(&self, i: usize, x: &[f64], p: &P) -> Option<f64> {
        (i == 0).then(|| -p.l * x[0].cos())
    }
    fn equilibrium(&self, _n: &str, _p: &P, _q: &mut [f64]) -> Result<(), UnknownName> {
        Err(UnknownName { kind: Kind::Equilibrium })
    }
    fn linearize(&self, _n: &str, _p: &P, _a: &mut [f64], _b: &mut [f64]) -> Result<(), UnknownName> {
        Err(UnknownName { kind: Kind::Equilibrium })
    }
}

const TOKEN: &str = "{test-token}";
lagrangen_fmi::export_fmi!(model = Pendulum, token = TOKEN, start = [("b", 0.2)]);

unsafe extern "C" {
    fn fmi3InstantiateModelExchange(name: *const c_char, token: *const c_char, res: *const c_char, vis: bool, log_on: bool, env: *mut c_void, log: Option<lagrangen_fmi::ffi::Fmi3LogFn>) -> *mut c_void;
    fn fmi3InstantiateCoSimulation(name: *const c_char, token: *const c_char, res: *const c_char, vis: bool, log_on: bool, ev: bool, early: bool, req: *const u32, nreq: usize, env: *mut c_void, log: Option<lagrangen_fmi::ffi::Fmi3LogFn>, upd: *const c_void) -> *mut c_void;
    fn fmi3FreeInstance(i: *mut c_void);
    fn fmi3EnterInitializationMode(i: *mut c_void, tol_def: bool, tol: f64, start: f64, stop_def: bool, stop: f64) -> i32;
    fn fmi3ExitInitializationMode(i: *mut c_void) -> i32;
    fn fmi3EnterContinuousTimeMode(i: *mut c_void) -> i32;
    fn fmi3GetFloat64(i: *mut c_void, vr: *const u32, nvr: usize, v: *mut f64, nv: usize) -> i32;
    fn fmi3SetFloat64(i: *mut c_void, vr: *const u32, nvr: usize, v: *const f64, nv: usize) -> i32;
    fn fmi3GetInt32(i: *mut c_void, vr: *const u32, nvr: usize, v: *mut c_void, nv: usize) -> i32;
    fn fmi3SetContinuousStates(i: *mut c_void, x: *const f64, n: usize) -> i32;
    fn fmi3GetContinuousStateDerivatives(i: *mut c_void, x: *mut f64, n: usize) -> i32;
    fn fmi3GetDirectionalDerivative(i: *mut c_void, u: *const u32, nu: usize, k: *const u32, nk: usize, s: *const f64, ns: usize, o: *mut f64, no: usize) -> i32;
    fn fmi3DoStep(i: *mut c_void, t: f64, h: f64, no_set: bool, e: *mut bool, term: *mut bool, early: *mut bool, last: *mut f64) -> i32;
    fn fmi3GetVersion() -> *const c_char;
    fn fmi2Instantiate(name: *const c_char, ty: i32, guid: *const c_char, res: *const c_char, f: *const lagrangen_fmi::fmi2::CallbackFunctions, vis: i32, log_on: i32) -> *mut c_void;
    fn fmi2FreeInstance(c: *mut c_void);
    fn fmi2SetupExperiment(c: *mut c_void, tol_def: i32, tol: f64, start: f64, stop_def: i32, stop: f64) -> i32;
    fn fmi2EnterInitializationMode(c: *mut c_void) -> i32;
    fn fmi2ExitInitializationMode(c: *mut c_void) -> i32;
    fn fmi2GetReal(c: *mut c_void, vr: *const u32, n: usize, v: *mut f64) -> i32;
    fn fmi2SetReal(c: *mut c_void, vr: *const u32, n: usize, v: *const f64) -> i32;
    fn fmi2DoStep(c: *mut c_void, t: f64, h: f64, no_set: i32) -> i32;
    fn fmi2GetVersion() -> *const c_char;
}

// The value references of the pendulum (layout.rs): time 0, theta 1,
// theta_dot 2, der(theta) 3, der(theta_dot) 4, tau 5, height 6, energy 7, m 8, l 9, b 10.
const THETA: u32 = 1;
const DER_OMEGA: u32 = 4;
const TAU: u32 = 5;
const HEIGHT: u32 = 6;
const ENERGY: u32 = 7;
const L: u32 = 9;
const B: u32 = 10;
const OK: i32 = 0;
const ERROR: i32 = 3;

static LOG: Mutex<Vec<(i32, String, String)>> = Mutex::new(Vec::new());

unsafe extern "C" fn log3(_env: *mut c_void, status: i32, category: *const c_char, message: *const c_char) {
    let s = |p: *const c_char| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned();
    LOG.lock().unwrap().push((status, s(category), s(message)));
}

/// FMI 2's logger is variadic; an importer written in a language without C
/// varargs (FMPy's ctypes callback, this test) receives the fixed
/// arguments and the first variadic one, which our "%s" makes the message.
unsafe extern "C" fn log2(_env: *mut c_void, _name: *const c_char, status: i32, category: *const c_char, _fmt: *const c_char, message: *const c_char) {
    unsafe { log3(std::ptr::null_mut(), status, category, message) }
}

/// Takes the messages logged so far.
fn logged() -> Vec<(i32, String, String)> {
    std::mem::take(&mut *LOG.lock().unwrap())
}

fn last_message() -> String {
    logged().pop().map(|l| l.2).unwrap_or_default()
}

fn me() -> *mut c_void {
    let token = std::ffi::CString::new(TOKEN).unwrap();
    let i = unsafe { fmi3InstantiateModelExchange(c"p".as_ptr(), token.as_ptr(), std::ptr::null(), false, false, std::ptr::null_mut(), Some(log3)) };
    assert!(!i.is_null(), "{:?}", logged());
    i
}

fn get(i: *mut c_void, vr: u32) -> (i32, f64) {
    let mut v = f64::NAN;
    let s = unsafe { fmi3GetFloat64(i, &vr, 1, &mut v, 1) };
    (s, v)
}

fn set(i: *mut c_void, vr: u32, v: f64) -> i32 {
    unsafe { fmi3SetFloat64(i, &vr, 1, &v, 1) }
}

/// The tests share the logger; they take turns.
static TURN: Mutex<()> = Mutex::new(());

#[test]
fn model_exchange_gives_the_hand_derivatives_and_exact_directional_derivatives() {
    let _t = TURN.lock().unwrap_or_else(|e| e.into_inner());
    assert_eq!(unsafe { CStr::from_ptr(fmi3GetVersion()) }.to_str().unwrap(), "3.0");
    assert_eq!(unsafe { CStr::from_ptr(fmi2GetVersion()) }.to_str().unwrap(), "2.0");
    let i = me();
    unsafe {
        assert_eq!(fmi3EnterInitializationMode(i, false, 0.0, 0.0, false, 0.0), OK);
        assert_eq!(set(i, THETA, 0.3), OK);
        assert_eq!(set(i, TAU, 0.7), OK);
        assert_eq!(fmi3ExitInitializationMode(i), OK);
        assert_eq!(fmi3EnterContinuousTimeMode(i), OK);
        let x = [0.3, -1.1];
        assert_eq!(fmi3SetContinuousStates(i, x.as_ptr(), 2), OK);
        let mut dx = [0.0; 2];
        assert_eq!(fmi3GetContinuousStateDerivatives(i, dx.as_mut_ptr(), 2), OK);
        // By hand, with the start value b = 0.2 of the export (not the model's 0.1).
        let (m, l, b) = (2.0, 0.5, 0.2);
        let want = (0.7 - b * -1.1 - m * G * l * 0.3f64.sin()) / (m * l * l);
        assert_eq!(dx[0], -1.1);
        assert!((dx[1] - want).abs() < 1e-14, "{} vs {want}", dx[1]);
        assert_eq!(get(i, HEIGHT), (OK, -l * 0.3f64.cos()));
        // ∂der(theta_dot)/∂theta by a central difference of the hand formula.
        let (unk, known, seed) = ([DER_OMEGA], [THETA], [1.0]);
        let mut out = [0.0];
        assert_eq!(fmi3GetDirectionalDerivative(i, unk.as_ptr(), 1, known.as_ptr(), 1, seed.as_ptr(), 1, out.as_mut_ptr(), 1), OK);
        let h = 1e-6;
        let acc = |t: f64| (0.7 - b * -1.1 - m * G * l * t.sin()) / (m * l * l);
        let fd = (acc(0.3 + h) - acc(0.3 - h)) / (2.0 * h);
        assert!((out[0] - fd).abs() < 1e-7, "{} vs {fd}", out[0]);
        // The energy's gradient (a difference quotient inside the FMU) against the hand gradient.
        let (unk, known) = ([ENERGY], [THETA]);
        assert_eq!(fmi3GetDirectionalDerivative(i, unk.as_ptr(), 1, known.as_ptr(), 1, seed.as_ptr(), 1, out.as_mut_ptr(), 1), OK);
        assert!((out[0] - m * G * l * 0.3f64.sin()).abs() < 1e-8, "{}", out[0]);
        fmi3FreeInstance(i);
    }
}

#[test]
fn bad_use_returns_the_error_status_and_logs_why() {
    let _t = TURN.lock().unwrap_or_else(|e| e.into_inner());
    logged();
    unsafe {
        // A wrong token: no instance, and the reason.
        let i = fmi3InstantiateModelExchange(c"p".as_ptr(), c"{other}".as_ptr(), std::ptr::null(), false, false, std::ptr::null_mut(), Some(log3));
        assert!(i.is_null());
        assert!(last_message().contains("instantiation token"));
        let i = me();
        // A wrong value reference.
        assert_eq!(get(i, 99).0, ERROR);
        assert!(last_message().contains("value reference 99 is not a variable of `pendulum`"));
        // A variable type the FMU has none of.
        let vr = 1u32;
        let mut v = 0i32;
        assert_eq!(fmi3GetInt32(i, &vr, 1, &mut v as *mut i32 as *mut c_void, 1), ERROR);
        assert!(last_message().contains("not a Int32 variable"));
        // A null instance, a null array.
        assert_eq!(fmi3GetFloat64(std::ptr::null_mut(), &vr, 1, &mut 0.0, 1), ERROR);
        assert_eq!(fmi3GetFloat64(i, std::ptr::null(), 1, &mut 0.0, 1), ERROR);
        assert!(last_message().contains("null pointer"));
        // A calculated variable cannot be set.
        assert_eq!(set(i, DER_OMEGA, 1.0), ERROR);
        assert!(last_message().contains("calculated"));
        // A NaN parameter is refused at once, with the model's words.
        assert_eq!(set(i, L, f64::NAN), ERROR);
        assert!(last_message().contains("not a finite number"));
        // The wrong order: exit before enter; a step on Model Exchange.
        assert_eq!(fmi3ExitInitializationMode(i), ERROR);
        assert!(last_message().contains("not allowed in instantiated"));
        let mut last = 0.0;
        assert_eq!(fmi3DoStep(i, 0.0, 0.1, false, std::ptr::null_mut(), std::ptr::null_mut(), std::ptr::null_mut(), &mut last), ERROR);
        // An impossible parameter: accepted alone, refused with the others
        // when initialization ends, in the model's own message.
        assert_eq!(fmi3EnterInitializationMode(i, false, 0.0, 0.0, false, 0.0), OK);
        assert_eq!(set(i, L, -0.5), OK);
        assert_eq!(fmi3ExitInitializationMode(i), ERROR);
        assert!(last_message().contains("the rod must have a positive length"));
        assert_eq!(set(i, L, 0.5), OK);
        assert_eq!(fmi3ExitInitializationMode(i), OK);
        assert_eq!(fmi3EnterContinuousTimeMode(i), OK);
        // A state outside the domain of the equations.
        let x = [12.0, 0.0];
        assert_eq!(fmi3SetContinuousStates(i, x.as_ptr(), 2), OK);
        let mut dx = [0.0; 2];
        assert_eq!(fmi3GetContinuousStateDerivatives(i, dx.as_mut_ptr(), 2), ERROR);
        let m = last_message();
        assert!(m.contains("der(theta_dot)") && m.contains("theta = 12") && m.contains("outside the domain"), "{m}");
        // A wrong number of states.
        assert_eq!(fmi3GetContinuousStateDerivatives(i, dx.as_mut_ptr(), 3), ERROR);
        assert!(last_message().contains("has 2 continuous states, not 3"));
        fmi3FreeInstance(i);
        fmi3FreeInstance(std::ptr::null_mut());
    }
}

fn energy_drift_of_co_simulation(fmi3: bool) -> f64 {
    let token = std::ffi::CString::new(TOKEN).unwrap();
    unsafe {
        let (i, x0) = (
            if fmi3 {
                fmi3InstantiateCoSimulation(c"p".as_ptr(), token.as_ptr(), std::ptr::null(), false, false, false, false, std::ptr::null(), 0, std::ptr::null_mut(), Some(log3), std::ptr::null())
            } else {
                let cb = lagrangen_fmi::fmi2::CallbackFunctions {
                    logger: Some(std::mem::transmute::<unsafe extern "C" fn(*mut c_void, *const c_char, i32, *const c_char, *const c_char, *const c_char), lagrangen_fmi::ffi::Fmi2Log>(log2)),
                    allocate_memory: None,
                    free_memory: None,
                    step_finished: None,
                    component_environment: std::ptr::null_mut(),
                };
                let c = fmi2Instantiate(c"p".as_ptr(), 1, token.as_ptr(), std::ptr::null(), &cb, 0, 0);
                assert!(!c.is_null(), "{:?}", logged());
                c
            },
            2.0,
        );
        type Setter<'a> = &'a dyn Fn(u32, f64) -> i32;
        type Getter<'a> = &'a dyn Fn(u32) -> f64;
        let (set_, get_): (Setter, Getter) = if fmi3 {
            (&|vr, v| set(i, vr, v), &|vr| get(i, vr).1)
        } else {
            (&|vr, v| fmi2SetReal(i, &vr, 1, &v), &|vr| {
                let mut v = 0.0;
                assert_eq!(fmi2GetReal(i, &vr, 1, &mut v), OK);
                v
            })
        };
        if fmi3 {
            assert_eq!(fmi3EnterInitializationMode(i, true, 1e-10, 0.0, false, 0.0), OK);
        } else {
            assert_eq!(fmi2SetupExperiment(i, 1, 1e-10, 0.0, 0, 0.0), OK);
            assert_eq!(fmi2EnterInitializationMode(i), OK);
        }
        assert_eq!(set_(THETA, x0), OK);
        assert_eq!(set_(B, 0.0), OK);
        assert_eq!(if fmi3 { fmi3ExitInitializationMode(i) } else { fmi2ExitInitializationMode(i) }, OK);
        let e0 = get_(ENERGY);
        let mut t = 0.0;
        for _ in 0..200 {
            let s = if fmi3 {
                let mut last = 0.0;
                fmi3DoStep(i, t, 0.05, false, std::ptr::null_mut(), std::ptr::null_mut(), std::ptr::null_mut(), &mut last)
            } else {
                fmi2DoStep(i, t, 0.05, 0)
            };
            assert_eq!(s, OK, "{:?}", logged());
            t += 0.05;
        }
        // A step from the wrong time is refused.
        let s = if fmi3 { fmi3DoStep(i, t + 1.0, 0.05, false, std::ptr::null_mut(), std::ptr::null_mut(), std::ptr::null_mut(), std::ptr::null_mut()) } else { fmi2DoStep(i, t + 1.0, 0.05, 0) };
        assert_eq!(s, ERROR);
        assert!(last_message().contains("is not the FMU's time"));
        let drift = ((get_(ENERGY) - e0) / e0).abs();
        if fmi3 { fmi3FreeInstance(i) } else { fmi2FreeInstance(i) }
        drift
    }
}

#[test]
fn a_model_that_names_an_output_time_keeps_every_fmi_name_distinct() {
    use lagrangen_fmi::description::{Options, Version, model_description};
    for version in [Version::Fmi3, Version::Fmi2] {
        let o = Options { version, model_exchange: true, co_simulation: true, identifier: "pendulum".into(), token: TOKEN.into(), description: String::new(), tool: "test".into(), stop_time: 1.0 };
        let xml = model_description(&Pendulum, &Pendulum.default_params(), &o);
        let names: Vec<&str> = xml.split(" name=\"").skip(1).filter_map(|r| r.split('"').next()).collect();
        let variables: Vec<&str> = names.iter().copied().filter(|n| !["s", "rad", "rad/s", "rad/s^2", "N*m", "m", "J", "kg", "N*m*s/rad", "deg", "deg/s", "deg/s^2", "mm"].contains(n)).collect();
        let mut unique = variables.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), variables.len(), "{version:?}: a name twice in {variables:?}");
        assert!(variables.contains(&"time") && variables.contains(&"lagrangen.time"), "{variables:?}");
    }
}

#[test]
fn co_simulation_conserves_energy_with_radau_in_both_versions() {
    let _t = TURN.lock().unwrap_or_else(|e| e.into_inner());
    for fmi3 in [true, false] {
        let drift = energy_drift_of_co_simulation(fmi3);
        assert!(drift < 1e-7, "FMI {}: relative energy drift {drift:e} over 10 s", if fmi3 { 3 } else { 2 });
    }
}
