//! Guarantees of the code generator: determinism, no dependencies, no_std,
//! safe identifiers, and energy conservation of the generated dynamics.

use std::path::Path;
use std::process::Command;

use lagrangen_derive::{Model, algebra::sym, derive};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn generate(name: &str) -> String {
    let m = Model::load(root().join(format!("models/{name}.toml"))).unwrap();
    // As `lagrangen gen` writes it (its header names that command).
    let regen = lagrangen_codegen::Regenerate::Command("lagrangen gen --models models --out generated/src".into());
    lagrangen_codegen::generate_module(&derive(&m).unwrap(), &regen).unwrap()
}

#[test]
fn output_is_byte_identical_whatever_the_symbol_creation_order() {
    let first = generate("slider_crank");
    // Create many symbols in another order, and derive the other models in
    // reverse, before generating again in the same process.
    for e in ["zz9*theta + aa1", "m4*m3*m2*l3*l2 + b*g", "beta_x + alpha_y*zz0"] {
        sym::parse_expr(e).unwrap();
    }
    for name in ["triple_pendulum", "double_pendulum", "prbm"] {
        generate(name);
    }
    let second = generate("slider_crank");
    assert!(first == second, "generated code differs between runs in one process");
    let committed = std::fs::read_to_string(root().join("generated/src/models/slider_crank.rs")).unwrap();
    assert!(first == committed, "differs from the committed file (run `cargo run -- gen`)");
}

/// The module printer (items and bodies, no syntax tree) prints exactly the
/// code of the generator's tokens: both parse, with syn, to the same tree,
/// for every model file shipped, the hostile-name ones included. And the
/// module printed section by section on two threads is, byte for byte, the
/// whole token stream printed at once on one.
#[test]
fn printed_modules_parse_to_the_generated_tokens() {
    let mut n = 0;
    for entry in std::fs::read_dir(root().join("models")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let d = derive(&Model::load(&path).unwrap()).unwrap();
        let text = lagrangen_codegen::generate_source(&d).unwrap();
        let one_thread = lagrangen_codegen::module_text_one_thread(&d);
        assert!(
            text.ends_with(&one_thread),
            "{}: the module printed section by section on two threads differs from the whole printed at once",
            path.display()
        );
        let regen = lagrangen_codegen::Regenerate::Command("lagrangen gen".into());
        let straight = lagrangen_codegen::generate_module_with(&d, &regen, lagrangen_codegen::Strategy::Sequential).unwrap();
        assert!(straight == text, "{}: the sequential strategy prints another module than the parallel one", path.display());
        let printed: syn::File = syn::parse_file(&text).unwrap_or_else(|e| panic!("{}: the printed module does not parse: {e}", path.display()));
        let tokens: syn::File = syn::parse2(lagrangen_codegen::module_token_stream(&d)).unwrap();
        // prettyplease as the normal form: it decides trailing commas and
        // the spelling of doc strings itself.
        let (a, b) = (prettyplease::unparse(&printed), prettyplease::unparse(&tokens));
        if a != b {
            let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
            std::fs::write(dir.join("printed.rs"), &a).unwrap();
            std::fs::write(dir.join("generated.rs"), &b).unwrap();
            panic!("{}: the printed module is not the generated code (both normalized in {})", path.display(), dir.display());
        }
        // Laid out in lines: nothing of the skeleton runs past 100 columns
        // unless it is one string literal or a body's expression.
        for l in text.lines().filter(|l| l.len() > 100) {
            let t = l.trim_start();
            assert!(t.starts_with("let ") || t.starts_with("//") || t.contains('"') || t.starts_with('[') || t.starts_with('('), "{}: long line {l}", path.display());
        }
        n += 1;
    }
    assert!(n >= 8, "only {n} model files");
}

/// `lagrangen gen`'s path, which prints most of the module while the
/// symbolica thread linearizes, gives the module and the derivation of `derive` and
/// `generate_module` done one after the other, for every model file.
#[test]
fn file_to_code_beside_the_linearization_is_the_module_generated_after_it() {
    let regen = lagrangen_codegen::Regenerate::Command("lagrangen gen".into());
    let mut n = 0;
    for entry in std::fs::read_dir(root().join("models")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let model = Model::load(&path).unwrap();
        let g = lagrangen_codegen::derive_and_generate(&model, &regen).unwrap();
        let d = derive(&model).unwrap();
        assert!(g.source == lagrangen_codegen::generate_module(&d, &regen).unwrap(), "{}: the module differs", path.display());
        assert_eq!(g.derivation.linearizations.len(), model.equilibria.len(), "{}", path.display());
        for (a, b) in g.derivation.linearizations.iter().zip(&d.linearizations) {
            assert_eq!((&a.name, &a.a_values, &a.b_values), (&b.name, &b.a_values, &b.b_values), "{}", path.display());
        }
        assert!(g.emit_seconds > 0.0);
        n += 1;
    }
    assert!(n >= 8, "only {n} model files");
}

fn cargo() -> Command {
    Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
}

#[test]
fn generated_crate_depends_on_the_runtime_alone() {
    let o = cargo()
        .args(["metadata", "--format-version", "1", "--locked", "--manifest-path"])
        .arg(root().join("Cargo.toml"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let id = v["packages"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "lagrangen-generated")
        .map(|p| p["id"].clone())
        .expect("lagrangen-generated in the workspace");
    let package = |id: &serde_json::Value| v["packages"].as_array().unwrap().iter().find(|p| &p["id"] == id).unwrap().clone();
    let resolved = |id: &serde_json::Value| -> Vec<serde_json::Value> {
        let node = v["resolve"]["nodes"].as_array().unwrap().iter().find(|n| &n["id"] == id).unwrap();
        node["deps"].as_array().unwrap().iter().map(|d| d["pkg"].clone()).collect()
    };
    // lagrangen-generated → lagrangen-runtime → nothing (libm only when
    // its optional feature is on, which the workspace never turns on).
    let deps = resolved(&id);
    assert_eq!(deps.len(), 1, "lagrangen-generated must depend on lagrangen-runtime alone, found {deps:?}");
    let runtime = package(&deps[0]);
    assert_eq!(runtime["name"], "lagrangen-runtime");
    assert!(resolved(&deps[0]).is_empty(), "lagrangen-runtime must have no dependencies, found {:?}", resolved(&deps[0]));
    for d in runtime["dependencies"].as_array().unwrap() {
        assert_eq!(d["name"], "libm");
        assert_eq!(d["optional"], true);
    }
    let declared: Vec<String> = package(&id)["dependencies"].as_array().unwrap().iter().map(|d| d["name"].as_str().unwrap().to_string()).collect();
    assert_eq!(declared, ["lagrangen-runtime"]);
}

#[test]
fn generated_crate_builds_no_std_with_libm() {
    let target = root().join("target/nostd-check");
    let o = cargo()
        .args(["build", "--locked", "-p", "lagrangen-generated", "--no-default-features", "--features", "libm", "--target-dir"])
        .arg(&target)
        .current_dir(root())
        .output()
        .unwrap();
    assert!(o.status.success(), "no_std build failed:\n{}", String::from_utf8_lossy(&o.stderr));
    let lib = std::fs::read_to_string(root().join("generated/src/lib.rs")).unwrap();
    assert!(lib.contains("#![cfg_attr(not(feature = \"std\"), no_std)]"));
}

#[test]
fn injected_names_are_rejected_before_code_is_emitted() {
    let base = std::fs::read_to_string(root().join("models/slider_crank.toml")).unwrap();
    for (from, to) in [
        ("name = \"m2\"", "name = \"m2; std::process::exit(1)\""),
        ("name = \"crank\"", "name = \"crank{}fn evil(){}\""),
        ("name = \"p\"", "name = \"p() { loop {} } fn q\""),
        ("name = \"piston_x\"", "name = \"r#fn\""),
    ] {
        let text = base.replacen(from, to, 1);
        let r = Model::from_str(&text, Path::new("inject.toml"));
        let e = r.expect_err("an injected name must be rejected");
        assert_eq!(e.kind, lagrangen_derive::ErrorKind::InvalidIdentifier, "{e}");
    }
    // Free text (descriptions) only ever lands in doc strings.
    let text = base.replacen("description = \"crank mass\"", "description = \"*/ } pub fn evil() {} /*\"", 1);
    let d = derive(&Model::from_str(&text, Path::new("inject.toml")).unwrap()).unwrap();
    let src = lagrangen_codegen::generate_source(&d).unwrap();
    let file = syn::parse_file(&src).unwrap();
    let fns: Vec<String> = file
        .items
        .iter()
        .filter_map(|i| if let syn::Item::Fn(f) = i { Some(f.sig.ident.to_string()) } else { None })
        .collect();
    assert!(!fns.iter().any(|f| f == "evil"), "{fns:?}");
    assert!(fns.contains(&"rhs".to_string()));
    // A multi-line model description cannot end the header comment.
    let text = base.replacen(
        "description = \"Rigid slider-crank engine (paper section 2.2, Table 1)\"",
        "description = \"\"\"first line\npub fn evil() {}\n\"\"\"",
        1,
    );
    let d = derive(&Model::from_str(&text, Path::new("inject.toml")).unwrap()).unwrap();
    let src = lagrangen_codegen::generate_source(&d).unwrap();
    let file = syn::parse_file(&src).unwrap();
    assert!(
        !file.items.iter().any(|i| matches!(i, syn::Item::Fn(f) if f.sig.ident == "evil")),
        "the description became code"
    );
    assert!(src.lines().any(|l| l.starts_with("//") && l.contains("first line pub fn evil() {}")));
}

/// Integrates the generated rhs with DOP853 and returns the worst relative
/// energy drift.
fn energy_drift<const NX: usize, const NU: usize>(
    rhs: impl Fn(&[f64; NX], &[f64; NU]) -> [f64; NX],
    energy: impl Fn(&[f64; NX]) -> f64,
    x0: [f64; NX],
) -> f64 {
    use lagrangen_numerics::ode::{AdaptiveOptions, dop853};
    let f = |_t: f64, x: &[f64], dx: &mut [f64]| {
        let xa: [f64; NX] = x.try_into().unwrap();
        dx.copy_from_slice(&rhs(&xa, &[0.0; NU]));
    };
    let opts = AdaptiveOptions::default().tolerances(1e-12, 1e-14);
    let sol = dop853(f, 0.0, &x0, 10.0, &opts).unwrap();
    let e0 = energy(&x0);
    sol.x.iter().map(|x| (energy(&x.as_slice().try_into().unwrap()) - e0).abs() / e0.abs()).fold(0.0, f64::max)
}

#[test]
fn energy_is_conserved_by_the_generated_dynamics() {
    use lagrangen_generated::{slider_crank as sc, triple_pendulum as tp};
    let p = sc::Params { b: 0.0, ..Default::default() };
    let drift = energy_drift::<2, 2>(|x, u| sc::rhs(x, u, &p), |x| sc::energy(x, &p), [0.3, 12.0]);
    assert!(drift <= 1e-8, "slider_crank energy drift {drift:e}");
    let p = tp::Params { b1: 0.0, ..Default::default() };
    let drift = energy_drift::<6, 1>(|x, u| tp::rhs(x, u, &p), |x| tp::energy(x, &p), [1.0, -0.5, 0.8, 0.0, 0.0, 0.0]);
    assert!(drift <= 1e-8, "triple_pendulum energy drift {drift:e}");
    // The 6-link pendulum on a cart (no damping in the family): chaotic, so
    // a shorter span; the tolerance is the same.
    use lagrangen_generated::pendulum_cart_6 as pc;
    let p = pc::Params::default();
    let mut x0 = [0.0; 14];
    for (i, v) in x0.iter_mut().enumerate().take(7).skip(1) {
        *v = 0.4 - 0.15 * i as f64;
    }
    x0[7] = 0.5;
    let drift = energy_drift::<14, 1>(|x, u| pc::rhs(x, u, &p), |x| pc::energy(x, &p), x0);
    assert!(drift <= 1e-8, "pendulum_cart_6 energy drift {drift:e}");
}

/// A 16-link pendulum on a cart: its long functions are split into blocks
/// (unsplit, a debug build overflows rustc's stack at about 3 000 `let`s in
/// a row), q̈ and the Jacobians' solves use the kinematic tree
/// (`_rt::linalg::tree_solve_rows`; the linearization's solves loop with its
/// closed-form M's Cholesky factor), the module builds in debug and in release with
/// no dependencies, and the release build's `rhs`, `jacobian_x` and
/// `jacobian_u` agree with the derivation evaluated independently here
/// (tree evaluation and LU solves): q̈ = M⁻¹(Q − h),
/// ∂q̈/∂q_k = M⁻¹(∂(Q − h)/∂q_k − (∂M/∂q_k) q̈), ∂q̈/∂q̇_k = −M⁻¹ ∂h/∂q̇_k
/// and ∂q̈/∂u = M⁻¹ B.
#[test]
fn a_large_model_builds_in_debug_and_release_and_agrees() {
    let dir = root().join("target/test-large-model");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("pendulum_cart_16.toml");
    std::fs::write(&path, lagrangen_derive::model::pendulum::n_link_pendulum(16, true).unwrap()).unwrap();
    let d = derive(&Model::load(&path).unwrap()).unwrap();
    let src = lagrangen_codegen::generate_source(&d).unwrap();
    assert!(src.contains("let [") && src.contains("linalg::tree_solve_rows"), "expected split blocks and the looped tree solve");
    // The linearization factors its closed-form M(q*); the dynamics never factor M.
    let jacobians = src.split("pub fn rhs_and_jacobians(").nth(1).and_then(|s| s.split("\npub fn ").next()).expect("rhs_and_jacobians");
    assert!(jacobians.contains("linalg::tree_solve_rows") && !jacobians.contains("linalg::cholesky_solve_rows"), "the Jacobians should not factor M");
    assert!(src.contains("linalg::cholesky_solve_rows(&_chol_l, &_chol_inv, &mut _rows)"), "the linearization's solves are looped");
    let r = lagrangen_bench::build_and_call("pendulum_cart_16", &src, &dir.join("crates"), 1, 3).unwrap();
    let (x, u, f) = r.sample;
    let (jx, ju) = r.sample_jacobians;
    let n = d.nq();
    let nu = d.nu();
    let mut vars = std::collections::BTreeMap::new();
    for i in 0..n {
        vars.insert(d.q[i].clone(), x[i]);
        vars.insert(d.qd[i].clone(), x[n + i]);
    }
    for (j, s) in d.u.iter().enumerate() {
        vars.insert(s.clone(), u[j]);
    }
    let ev = |e: &lagrangen_derive::Expr| d.eval(e, &vars);
    let m = nalgebra::DMatrix::from_fn(n, n, |i, j| ev(&d.mass_matrix[i][j]));
    let lu = m.lu();
    let rhs = nalgebra::DVector::from_fn(n, |i, _| ev(&d.gen_forces[i]) - ev(&d.bias[i]));
    let qdd = lu.solve(&rhs).unwrap();
    let close = |got: f64, want: f64, scale: f64| (got - want).abs() <= 1e-9 * scale.max(1.0);
    for i in 0..n {
        assert_eq!(f[i], x[n + i], "f[{i}] is q̇");
        let w = qdd[i];
        assert!(close(f[n + i], w, w.abs()), "q̈[{i}]: generated {} vs derivation {w}", f[n + i]);
    }
    let nx = 2 * n;
    for k in 0..nx {
        let b = nalgebra::DVector::from_fn(n, |i, _| {
            if k < n {
                let dm: f64 = (0..n).map(|j| ev(&d.dmass_dq[k][i][j]) * qdd[j]).sum();
                ev(&d.dforce_dq[i][k]) - ev(&d.dbias_dq[i][k]) - dm
            } else {
                -ev(&d.dbias_dqd[i][k - n])
            }
        });
        let col = lu.solve(&b).unwrap();
        let scale = col.amax();
        for i in 0..n {
            assert_eq!(jx[i * nx + k], if k == n + i { 1.0 } else { 0.0 }, "jacobian_x[{i}][{k}]");
            let got = jx[(n + i) * nx + k];
            assert!(close(got, col[i], scale), "jacobian_x[{}][{k}]: generated {got} vs derivation {}", n + i, col[i]);
        }
    }
    for j in 0..nu {
        let b = nalgebra::DVector::from_fn(n, |i, _| ev(&d.input_matrix[i][j]));
        let col = lu.solve(&b).unwrap();
        for i in 0..n {
            let got = ju[(n + i) * nu + j];
            assert!(close(got, col[i], col.amax()), "jacobian_u[{}][{j}]: generated {got} vs derivation {}", n + i, col[i]);
        }
    }
}

/// The `Builder` of a build script derives a model once: a second run over
/// the same model text (and the same generator) keeps the files as they are
/// and does not derive; a change of the model derives again.
#[test]
fn builder_does_not_derive_an_unchanged_model_again() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("builder-twice");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let model = dir.join("slider_crank.toml");
    let text = std::fs::read_to_string(root().join("models/slider_crank.toml")).unwrap();
    std::fs::write(&model, &text).unwrap();
    let out = dir.join("out");
    let run = || lagrangen_codegen::Builder::new().model(&model).out_dir(&out).cargo_directives(false).generate().unwrap();
    let first = run();
    let module = out.join("models/slider_crank.rs");
    assert!(first.files.iter().any(|f| f.path == module && f.derived));
    for f in ["mechanisms.rs", "models/slider_crank.rs"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let stamp = std::fs::metadata(&module).unwrap().modified().unwrap();
    std::thread::sleep(std::time::Duration::from_millis(20));
    let second = run();
    let f = second.files.iter().find(|f| f.path == module).unwrap();
    assert!(!f.derived, "the unchanged model was derived again");
    assert_eq!(std::fs::metadata(&module).unwrap().modified().unwrap(), stamp, "the up-to-date file was rewritten");
    assert_eq!(f.source, std::fs::read_to_string(&module).unwrap());
    // Any change of the model text derives again (here only a comment).
    std::fs::write(&model, format!("{text}\n# a comment\n")).unwrap();
    let third = run();
    assert!(third.files.iter().any(|f| f.path == module && f.derived));
}

/// File → code by both strategies: the same derivation (its equations and
/// linearizations) and the same bytes, for a model with a shared Jacobian
/// (pendulum_8) and one with requirements and outputs (the slider crank).
#[test]
fn both_strategies_derive_and_generate_the_same_module() {
    let regen = lagrangen_codegen::Regenerate::Command("lagrangen gen".into());
    for file in ["pendulum_8.toml", "slider_crank.toml"] {
        let model = Model::load(root().join("models").join(file)).unwrap();
        let seq = lagrangen_codegen::derive_and_generate_with(&model, &regen, lagrangen_codegen::Strategy::Sequential).unwrap();
        let par = lagrangen_codegen::derive_and_generate_with(&model, &regen, lagrangen_codegen::Strategy::Parallel).unwrap();
        assert!(seq.source == par.source, "{file}: the strategies generate different modules");
        assert_eq!(seq.derivation.mass_matrix, par.derivation.mass_matrix, "{file}");
        assert_eq!(seq.derivation.bias, par.derivation.bias, "{file}");
        assert_eq!(seq.derivation.linearizations.len(), par.derivation.linearizations.len(), "{file}");
        for (a, b) in seq.derivation.linearizations.iter().zip(&par.derivation.linearizations) {
            assert_eq!(format!("{a:?}"), format!("{b:?}"), "{file}: the linearizations differ");
        }
    }
}
