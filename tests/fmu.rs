//! `lagrangen fmu` end to end: FMUs of slider_crank, double_pendulum and
//! pendulum_cart_6 in FMI 3.0 and 2.0, loaded by a real importer (FMPy,
//! pinned, in a virtual environment this test creates from PyPI), and the
//! built library called through its C ABI for each kind of bad use.
//!
//! Ground truth: `lagrangen simulate` of the same model, inputs and
//! parameters (the run-time model, another implementation of the same
//! equations, integrated by Radau IIA at rtol 1e-11), and energy
//! conservation with b = 0.

// `!(x > y)` is how a check is written so that NaN fails it.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use std::ffi::{CStr, c_char, c_void};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Mutex, OnceLock};

/// The FMPy release the checks were written against.
const FMPY: &str = "fmpy==0.3.32";

fn tmp() -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
}

fn lagrangen(args: &[&str]) -> std::process::Output {
    let o = Command::new(env!("CARGO_BIN_EXE_lagrangen")).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap();
    assert!(o.status.success(), "lagrangen {args:?}: {}", String::from_utf8_lossy(&o.stderr));
    o
}

/// The Python of a virtual environment with FMPy: made once, from PyPI,
/// under the test's target folder (what a fresh machine needs: python3).
fn fmpy_python() -> PathBuf {
    static PY: OnceLock<PathBuf> = OnceLock::new();
    PY.get_or_init(|| {
        let venv = tmp().join("fmpy-venv");
        let py = venv.join("bin").join("python");
        let ok = |py: &Path| Command::new(py).args(["-c", "import fmpy, sys; sys.exit(0 if fmpy.__version__ == '0.3.32' else 1)"]).status().is_ok_and(|s| s.success());
        if !ok(&py) {
            let _ = std::fs::remove_dir_all(&venv);
            let s = Command::new("python3").args(["-m", "venv"]).arg(&venv).status().expect("python3 runs (the FMU tests need it, with venv)");
            assert!(s.success(), "python3 -m venv {}", venv.display());
            let s = Command::new(&py).args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check", FMPY]).status().unwrap();
            assert!(s.success(), "pip install {FMPY} (from PyPI)");
            assert!(ok(&py), "{FMPY} is not importable after installing it");
        }
        py
    })
    .clone()
}

/// The FMU of a model in an FMI version, built once per test run.
fn fmu(model: &str, fmi: u8) -> PathBuf {
    static LOCK: Mutex<()> = Mutex::new(());
    let _g = LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let out = tmp().join("fmu").join(format!("{model}-fmi{fmi}.fmu"));
    let build = tmp().join("fmu-build");
    let fmi_s = fmi.to_string();
    lagrangen(&["fmu", &format!("models/{model}.toml"), "--fmi", &fmi_s, "-o", out.to_str().unwrap(), "--build-dir", build.to_str().unwrap(), "--force"]);
    out
}

/// `lagrangen simulate`'s trajectory.csv for a setup, at rtol 1e-11.
fn reference(tag: &str, model: &str, args: &[&str]) -> PathBuf {
    reference_at(tag, model, "1e-11", args)
}

/// `lagrangen simulate`'s trajectory.csv at relative tolerance `rtol` (atol = rtol/100).
fn reference_at(tag: &str, model: &str, rtol: &str, args: &[&str]) -> PathBuf {
    let out = tmp().join("fmu-ref").join(tag);
    let _ = std::fs::remove_dir_all(&out);
    let m = format!("models/{model}.toml");
    let atol = format!("{:e}", rtol.parse::<f64>().unwrap() / 100.0);
    let mut a = vec!["simulate", m.as_str(), "--rtol", rtol, "--atol", &atol, "--out", out.to_str().unwrap()];
    a.extend_from_slice(args);
    lagrangen(&a);
    out.join("trajectory.csv")
}

/// The largest difference between two trajectory.csv files on one grid,
/// relative to the first one's largest magnitude, over the named columns.
fn max_relative_difference(a: &Path, b: &Path, columns: &[&str]) -> f64 {
    let read = |p: &Path| {
        let text = std::fs::read_to_string(p).unwrap();
        let mut lines = text.lines();
        let header: Vec<String> = lines.next().unwrap().split(',').map(|h| h.split(" [").next().unwrap().to_string()).collect();
        let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
        (header, rows)
    };
    let ((ha, ra), (hb, rb)) = (read(a), read(b));
    assert_eq!(ra.len(), rb.len());
    columns
        .iter()
        .map(|c| {
            let (ia, ib) = (ha.iter().position(|h| h == c).unwrap(), hb.iter().position(|h| h == c).unwrap());
            let scale = ra.iter().map(|r| r[ia].abs()).fold(0.0, f64::max);
            ra.iter().zip(&rb).map(|(x, y)| (x[ia] - y[ib]).abs()).fold(0.0, f64::max) / scale
        })
        .fold(0.0, f64::max)
}

#[test]
fn fmpy_validates_and_simulates_every_fmu_like_lagrangen_simulate() {
    let py = fmpy_python();
    let mut cases = Vec::new();
    // FMPy's tolerance is 1e-10 (CVode for Model Exchange, the FMU's Radau
    // for Co-Simulation) unless a case says otherwise.
    let mut case = |name: String, fmu: &Path, interface: &str, t_end: f64, start: serde_json::Value, square: serde_json::Value, reference: &Path, states: &[&str], rtol: f64| {
        cases.push(serde_json::json!({
            "name": name, "fmu": fmu, "interface": interface, "t_end": t_end, "start_values": start,
            "square": square, "reference": reference, "states": states, "rtol": rtol,
        }));
    };
    let sq = serde_json::json!({"input": "f_g", "amplitude": -39.6, "omega": 2.0});
    let sc_states = ["theta", "theta_dot"];
    // Fig. 4's square-wave air force from P = (-pi/2, 0) on a grid of
    // pi/200 s: the force switches at k*pi/2, on grid points, so that
    // Co-Simulation's communication points fall on the switches and FMPy's
    // output grid (restarted at each input event) stays the reference's.
    // Over 2*pi s (three switches), not Fig. 4's 3*pi: the open-loop crank
    // spins up and the run amplifies integration errors about tenfold per
    // half period, so that over 3*pi lagrangen simulate itself at rtol 1e-11
    // and 1e-12 differs by 7e-5, and no pair of integrators agrees to 1e-6
    // there. Over 2*pi the reference (rtol 1e-13) is converged (checked
    // below against rtol 1e-12), and the
    // FMUs run at tolerances that resolve it (ME 1e-13, CS 1e-12).
    let fig4_end = 2.0 * std::f64::consts::PI;
    let fig4_end_s = format!("{fig4_end:?}");
    let fig4 = ["--x0", "theta=-pi/2", "--input", "f_g=-39.6*square(2*t)", "--t-end", &fig4_end_s, "--samples", "401"];
    let sc_fig4 = reference_at("sc-fig4", "slider_crank", "1e-13", &fig4);
    let sc_fig4_coarser = reference_at("sc-fig4-1e-12", "slider_crank", "1e-12", &fig4);
    let converged = max_relative_difference(&sc_fig4, &sc_fig4_coarser, &["theta", "theta_dot"]);
    assert!(converged < 1e-7, "the Fig. 4 reference is not converged: rtol 1e-12 and 1e-13 differ by {converged:e}");
    eprintln!("Fig. 4 reference: rtol 1e-12 and 1e-13 differ by {converged:.2e} (relative)");
    // Free motion from theta = -1 (no input), with b = 0 for the energy, and with l2 = 0.05.
    let sc_free = reference("sc-free", "slider_crank", &["--x0", "theta=-1", "--set", "b=0", "--samples", "1001"]);
    let sc_l2 = reference("sc-l2", "slider_crank", &["--x0", "theta=-1", "--set", "l2=0.05", "--samples", "1001"]);
    let dp = reference("dp", "double_pendulum", &["--x0", "theta1=1,theta2=0.5", "--samples", "1001"]);
    let cart = reference("cart", "pendulum_cart_6", &["--x0", "theta1=0.3,theta2=-0.2", "--t-end", "4", "--samples", "401"]);
    for fmi in [3u8, 2] {
        let sc = fmu("slider_crank", fmi);
        let d = fmu("double_pendulum", fmi);
        let c = fmu("pendulum_cart_6", fmi);
        for iface in ["ModelExchange", "CoSimulation"] {
            let tag = |m: &str| format!("{m} FMI {fmi} {iface}");
            let fig4_rtol = if iface == "ModelExchange" { 1e-13 } else { 1e-12 };
            case(tag("slider_crank fig4"), &sc, iface, fig4_end, serde_json::json!({"theta": -std::f64::consts::FRAC_PI_2}), sq.clone(), &sc_fig4, &sc_states, fig4_rtol);
            case(tag("slider_crank b=0"), &sc, iface, 10.0, serde_json::json!({"theta": -1.0, "b": 0.0}), serde_json::Value::Null, &sc_free, &sc_states, 1e-10);
            case(tag("slider_crank l2=0.05"), &sc, iface, 10.0, serde_json::json!({"theta": -1.0, "l2": 0.05}), serde_json::Value::Null, &sc_l2, &sc_states, 1e-10);
            case(tag("double_pendulum"), &d, iface, 10.0, serde_json::json!({"theta1": 1.0, "theta2": 0.5}), serde_json::Value::Null, &dp, &["theta1", "theta2", "theta1_dot", "theta2_dot"], 1e-10);
            case(tag("pendulum_cart_6"), &c, iface, 4.0, serde_json::json!({"theta1": 0.3, "theta2": -0.2}), serde_json::Value::Null, &cart, &["s", "theta1", "theta2", "theta6", "s_dot", "theta6_dot"], 1e-10);
        }
    }
    let dir = tmp().join("fmu");
    let (cases_file, results_file) = (dir.join("cases.json"), dir.join("results.json"));
    std::fs::write(&cases_file, serde_json::to_string_pretty(&cases).unwrap()).unwrap();
    let client = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fmu/fmpy_client.py");
    let o = Command::new(&py).arg(&client).arg(&cases_file).arg(&results_file).output().unwrap();
    assert!(o.status.success(), "FMPy client failed:\n{}\n{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    let results: Vec<serde_json::Value> = serde_json::from_str(&std::fs::read_to_string(&results_file).unwrap()).unwrap();
    assert_eq!(results.len(), cases.len());
    let mut report = String::new();
    let mut failed = Vec::new();
    for r in &results {
        let name = r["name"].as_str().unwrap();
        let problems = r["validation_problems"].as_array().unwrap();
        let worst = r["relative_error"].as_object().unwrap().values().map(|v| v.as_f64().unwrap()).fold(0.0, f64::max);
        let drift = r["energy_drift"].as_f64().unwrap();
        report += &format!("{name}: max relative error {worst:.2e}, energy drift {drift:.2e}, {} validation problems\n", problems.len());
        if !problems.is_empty() {
            failed.push(format!("{name}: FMPy's validation: {problems:?}"));
        }
        if r["grid_mismatch"].as_f64().unwrap() > 1e-9 {
            failed.push(format!("{name}: FMPy's time grid is not the reference's"));
        }
        if !(worst < 1e-6) {
            failed.push(format!("{name}: relative error {worst:e} against lagrangen simulate"));
        }
        if name.contains("b=0") && !(drift < 1e-6) {
            failed.push(format!("{name}: energy drift {drift:e} with b = 0"));
        }
    }
    eprint!("{report}");
    assert!(failed.is_empty(), "{}\n{report}", failed.join("\n"));
    // The l2 = 0.05 cases (FMPy's start value against --set) prove
    // something only if l2 matters: the model file's l2 = 0.04 gives another run.
    let sc_l2_default = reference("sc-l2-default", "slider_crank", &["--x0", "theta=-1", "--samples", "1001"]);
    let l2_effect = max_relative_difference(&sc_l2, &sc_l2_default, &sc_states);
    assert!(l2_effect > 1e-2, "l2 = 0.05 and 0.04 give nearly the same run ({l2_effect:e})");
}

// ---------------------------------------------------------------------------
// The built library through its C ABI
// ---------------------------------------------------------------------------

static LOG: Mutex<Vec<String>> = Mutex::new(Vec::new());

unsafe extern "C" fn log3(_env: *mut c_void, _status: i32, _category: *const c_char, message: *const c_char) {
    LOG.lock().unwrap().push(unsafe { CStr::from_ptr(message) }.to_string_lossy().into_owned());
}

fn last() -> String {
    LOG.lock().unwrap().pop().unwrap_or_default()
}

type Instantiate = unsafe extern "C" fn(*const c_char, *const c_char, *const c_char, bool, bool, *mut c_void, Option<unsafe extern "C" fn(*mut c_void, i32, *const c_char, *const c_char)>) -> *mut c_void;
type GetSet = unsafe extern "C" fn(*mut c_void, *const u32, usize, *mut f64, usize) -> i32;
type Unary = unsafe extern "C" fn(*mut c_void) -> i32;
type Enter = unsafe extern "C" fn(*mut c_void, bool, f64, f64, bool, f64) -> i32;
type States = unsafe extern "C" fn(*mut c_void, *mut f64, usize) -> i32;

#[test]
fn the_built_library_refuses_bad_use_through_the_c_abi_with_the_model_files_words() {
    let fmu_path = fmu("slider_crank", 3);
    let lib_path = tmp().join("fmu-build").join("target").join("release").join("liblagrangen_fmu_slider_crank.so");
    // The token of this build, from its modelDescription.xml (a stored ZIP entry: plain text).
    let bytes = std::fs::read(&fmu_path).unwrap();
    let text = String::from_utf8_lossy(&bytes);
    let token = text.split("instantiationToken=\"").nth(1).unwrap().split('"').next().unwrap().to_string();
    let token = std::ffi::CString::new(token).unwrap();
    unsafe {
        let lib = libloading::Library::new(&lib_path).unwrap();
        let inst: libloading::Symbol<Instantiate> = lib.get(b"fmi3InstantiateModelExchange").unwrap();
        let get: libloading::Symbol<GetSet> = lib.get(b"fmi3GetFloat64").unwrap();
        let set: libloading::Symbol<unsafe extern "C" fn(*mut c_void, *const u32, usize, *const f64, usize) -> i32> = lib.get(b"fmi3SetFloat64").unwrap();
        let enter: libloading::Symbol<Enter> = lib.get(b"fmi3EnterInitializationMode").unwrap();
        let exit: libloading::Symbol<Unary> = lib.get(b"fmi3ExitInitializationMode").unwrap();
        let ct: libloading::Symbol<Unary> = lib.get(b"fmi3EnterContinuousTimeMode").unwrap();
        let der: libloading::Symbol<States> = lib.get(b"fmi3GetContinuousStateDerivatives").unwrap();
        let free: libloading::Symbol<unsafe extern "C" fn(*mut c_void)> = lib.get(b"fmi3FreeInstance").unwrap();
        let i = inst(c"t".as_ptr(), token.as_ptr(), std::ptr::null(), false, false, std::ptr::null_mut(), Some(log3));
        assert!(!i.is_null());
        // value references (layout): l2 13, l3 14 (see modelDescription.xml).
        assert!(text.contains("name=\"l2\" valueReference=\"13\"") && text.contains("name=\"l3\" valueReference=\"14\""));
        let (l2, l3) = (13u32, 14u32);
        let mut v = 0.0;
        assert_eq!(get(i, &999, 1, &mut v, 1), 3);
        assert!(last().contains("value reference 999"));
        assert_eq!(get(i, std::ptr::null(), 2, &mut v, 2), 3);
        assert!(last().contains("null pointer"));
        assert_eq!(get(std::ptr::null_mut(), &l2, 1, &mut v, 1), 3);
        assert_eq!(exit(i), 3, "exit before enter");
        assert!(last().contains("not allowed"));
        assert_eq!(set(i, &l2, 1, &f64::NAN, 1), 3);
        assert!(last().contains("not a finite number"));
        assert_eq!(enter(i, false, 0.0, 0.0, false, 0.0), 0);
        // A rod shorter than the crank: the model file's requirement, in its words.
        assert_eq!(set(i, &l3, 1, &0.03, 1), 0);
        assert_eq!(exit(i), 3);
        let m = last();
        let model_text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("models/slider_crank.toml")).unwrap();
        let msg = model_text.split("message = \"").nth(1).unwrap().split('"').next().unwrap();
        assert!(m.contains(msg), "{m} does not give the model file's message {msg:?}");
        // Derivatives are refused while the parameters are impossible.
        let mut dx = [0.0; 2];
        assert_eq!(der(i, dx.as_mut_ptr(), 2), 3);
        assert_eq!(set(i, &l3, 1, &0.2, 1), 0);
        assert_eq!(exit(i), 0);
        assert_eq!(ct(i), 0);
        assert_eq!(der(i, dx.as_mut_ptr(), 2), 0);
        assert_eq!(der(i, std::ptr::null_mut(), 2), 3);
        free(i);
    }
}

/// `lagrangen fmu` with arguments; its output (success or not).
fn lagrangen_may_fail(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_lagrangen")).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap()
}

#[test]
fn bad_start_values_and_hostile_names_are_refused_before_an_fmu_is_written() {
    let dir = tmp().join("fmu-refused");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("x.fmu");
    let build = dir.join("build");
    let (out_s, build_s) = (out.to_str().unwrap(), build.to_str().unwrap());
    // A rod shorter than the crank: the model file's requirement, in its words.
    let o = lagrangen_may_fail(&["fmu", "models/slider_crank.toml", "--set", "l3=0.01", "-o", out_s, "--build-dir", build_s]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("the connecting rod l3 must be longer than the crank l2"), "{err}");
    assert!(!out.exists());
    // An unknown parameter.
    let o = lagrangen_may_fail(&["fmu", "models/slider_crank.toml", "--set", "l9=1", "-o", out_s, "--build-dir", build_s]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("l9"));
    assert!(!out.exists());
    // A model name that would climb out of the build folder never reaches a path.
    let model = dir.join("evil.toml");
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("models/pendulum_8.toml")).unwrap();
    let name_line = text.lines().find(|l| l.starts_with("name = ")).unwrap();
    std::fs::write(&model, text.replacen(name_line, "name = \"../../escaped\"", 1)).unwrap();
    let o = lagrangen_may_fail(&["fmu", model.to_str().unwrap(), "-o", out_s, "--build-dir", build_s]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("evil.toml: key `name`") && err.contains("not a plain identifier"), "{err}");
    assert!(!out.exists() && !dir.join("escaped").exists() && !build.join("../../escaped").exists());
    // An existing file is not overwritten without --force.
    std::fs::write(&out, "mine").unwrap();
    let o = lagrangen_may_fail(&["fmu", "models/slider_crank.toml", "-o", out_s, "--build-dir", build_s]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("--force"));
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "mine");
}

#[test]
fn the_kind_chooses_the_interfaces_that_the_description_offers() {
    let dir = tmp().join("fmu-kind");
    let build = tmp().join("fmu-build");
    for (kind, fmi, me, cs) in [("me", "3", true, false), ("cs", "2", false, true), ("both", "2", true, true)] {
        let out = dir.join(format!("sc-{kind}-{fmi}.fmu"));
        lagrangen(&["fmu", "models/slider_crank.toml", "--kind", kind, "--fmi", fmi, "-o", out.to_str().unwrap(), "--build-dir", build.to_str().unwrap(), "--force"]);
        // modelDescription.xml is the first entry, stored: plain text in the archive.
        let bytes = std::fs::read(&out).unwrap();
        let text = String::from_utf8_lossy(&bytes);
        let xml = &text[text.find("<?xml").unwrap()..text.find("</fmiModelDescription>").unwrap()];
        assert_eq!(xml.contains("<ModelExchange "), me, "--kind {kind}");
        assert_eq!(xml.contains("<CoSimulation "), cs, "--kind {kind}");
        assert!(xml.contains(&format!("fmiVersion=\"{fmi}.0\"")));
        let platform = if fmi == "3" { "binaries/x86_64-linux/slider_crank.so" } else { "binaries/linux64/slider_crank.so" };
        assert!(text.contains(platform), "--fmi {fmi}: no {platform}");
    }
}
