//! Every bad parameter value is refused before anything is written, with
//! the parameter named, whichever command takes it: `--set` in
//! `simulate`, `lqr` and `paper`, a value in a model file, and a value
//! that makes the mass matrix singular in a model that declares no bound.
//! The ground truth is physical: a mass or a length is positive (the
//! bounds the models declare), and a massless rod with nothing beyond it
//! leaves its angle without inertia.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn lagrangen(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lagrangen")).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bad_values").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.parent().unwrap()).unwrap();
    d
}

/// Runs `args` + `--out DIR` and checks: exit code 1, `want` on stderr,
/// and no output folder.
#[track_caller]
fn refused(args: &[&str], name: &str, want: &str) {
    let out = tmp(name);
    let mut a = args.to_vec();
    a.extend(["--out", out.to_str().unwrap()]);
    let o = lagrangen(&a);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
    assert!(err.contains(want), "{args:?}: expected `{want}` in: {err}");
    assert!(!out.exists(), "{args:?}: the output folder was made");
}

#[test]
fn set_values_outside_the_declared_bounds_are_refused_before_any_file() {
    refused(&["simulate", "models/double_pendulum.toml", "--set", "l1=-0.5"], "sim_l", "--set l1=-0.5: parameter `l1` must be positive (the requirement `l1 > 0` gives -0.5)");
    refused(&["lqr", "models/triple_pendulum.toml", "--at", "up", "--set", "m2=0"], "lqr_m", "--set m2=0: parameter `m2` must be positive");
    // The paper job: today's failure was inside the heat map after 27 files.
    refused(&["paper", "--quiet", "--set", "l2=-0.04"], "paper_l2", "--set l2=-0.04: parameter `l2` must be positive (the requirement `l2 > 0` gives -0.04)");
    // A crank whose +20 % sweep case outreaches the rod (1.2 · 0.18 m =
    // 0.216 m > l3 = 0.2 m): refused before the first file, with the case.
    refused(&["paper", "--quiet", "--set", "l2=0.18"], "paper_sweep", "--set l2=0.18: the parametric sweep's case l2 +20% (l2 = 0.216) is refused: the rod cannot reach the cylinder axis");
    // And a crank just short enough (1.2 · 0.16 m = 0.192 m < 0.2 m) passes the check.
    let p = lagrangen_generated::slider_crank::Params { l2: 0.16, ..Default::default() };
    assert_eq!(lagrangen_paper::sweep::check_cases(&p, 9), Ok(()));
    let p = lagrangen_generated::slider_crank::Params { l2: 0.17, ..Default::default() };
    assert!(lagrangen_paper::sweep::check_cases(&p, 9).unwrap_err().contains("l2 +20%"));
    // The generated code refuses it too (Params::validate).
    let p = lagrangen_generated::slider_crank::Params { l2: -0.04, ..Default::default() };
    let e = p.validate().unwrap_err().to_string();
    assert!(e.contains("parameter `l2` must be positive"), "{e}");
}

#[test]
fn a_model_file_value_outside_its_bounds_names_the_file_and_the_key() {
    let dir = tmp("file");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string("models/double_pendulum.toml").unwrap();
    let anchor = "value = 0.5\nunit = \"m\"\npositive = true";
    assert!(text.contains(anchor), "the anchor is not in double_pendulum.toml");
    let file = dir.join("negative.toml");
    std::fs::write(&file, text.replacen(anchor, "value = -0.5\nunit = \"m\"\npositive = true", 1)).unwrap();
    refused(&["simulate", file.to_str().unwrap()], "file_out", "parameter[2].value");
    refused(&["simulate", file.to_str().unwrap()], "file_out2", "parameter `l1` = -0.5: must be positive");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_singular_mass_matrix_is_blamed_on_the_parameter_that_makes_it_so() {
    // A 2-link pendulum on a cart without declared bounds: the tip rod's
    // mass m2 = 0 leaves theta2 without inertia (M singular), while the
    // file's values pass.
    let dir = tmp("blame");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("pc2.toml");
    let o = lagrangen(&["model", "pendulum", "--links", "2", "--cart", "--force", "-o", file.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&file).unwrap();
    assert_eq!(text.matches("positive = true").count(), 5, "`lagrangen model` declares the masses and lengths positive");
    std::fs::write(&file, text.replace("positive = true\n", "")).unwrap();
    let f = file.to_str().unwrap();
    refused(&["simulate", f, "--set", "m2=0"], "blame1", "--set m2=0: the mass matrix is not positive definite at");
    refused(&["simulate", f, "--set", "m2=0"], "blame2", "(`m2` = 0 makes it so: the model file's values pass)");
    refused(&["simulate", f, "--set", "l1=0.7", "--set", "m2=0"], "blame3", "--set m2=0: the mass matrix");
    refused(&["simulate", f, "--set", "l1=0.7", "--set", "m2=0"], "blame4", "(`m2` = 0 alone makes it so");
    let _ = std::fs::remove_dir_all(&dir);
}
