//! The committed generated code: fresh, and correct against independent
//! evaluation of the derived expressions and finite differences.

// Matrix checks index as their formulas do (f[i], v[i]), and fields are set
// one by one on purpose: that is what `validate` must catch.
#![allow(clippy::needless_range_loop, clippy::field_reassign_with_default)]

use std::collections::BTreeMap;
use std::path::Path;

use lagrangen_runtime::rng::SplitMix64 as Lcg;
use lagrangen_derive::{Derivation, Model, derive};
use lagrangen_generated as gen_;
use lagrangen_generated::{Kind, Mechanism, Parameters};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The command that `lagrangen gen` records with its defaults spelled out
/// (and that CI runs with `--check`).
const GEN: &str = "lagrangen gen --models models --out generated/src";

#[test]
fn committed_generated_code_is_fresh() {
    let stale = lagrangen_codegen::Builder::new()
        .models_in(root().join("models"))
        .unwrap()
        .layout(lagrangen_codegen::Layout::CrateSrc)
        .out_dir(root().join("generated/src"))
        .command(GEN)
        .check()
        .unwrap_or_else(|e| panic!("{e}"));
    let names: Vec<String> = stale.iter().map(|f| format!("{}\n{}", f.path.strip_prefix(root()).unwrap_or(&f.path).display(), f.diff)).collect();
    assert!(stale.is_empty(), "generated code is stale; run `cargo run -- gen` (or, if generated/ does not compile, `cargo run -p lagrangen-codegen --example bootstrap`) and commit the result:\n{}", names.join("\n"));
}

fn load(name: &str) -> Derivation {
    derive(&Model::load(root().join(format!("models/{name}.toml"))).unwrap()).unwrap()
}

/// The reference: every derived expression evaluated by symbolica's own
/// evaluator at `points` (definitions first, in order), then f and the
/// Jacobians assembled with nalgebra, independently of the generated code.
struct Reference {
    f: Vec<Vec<f64>>,
    jx: Vec<nalgebra::DMatrix<f64>>,
    ju: Vec<nalgebra::DMatrix<f64>>,
}

fn reference(d: &Derivation, xs: &[Vec<f64>], us: &[Vec<f64>]) -> Reference {
    use lagrangen_derive::{Expr, algebra::sym};
    let n = d.nq();
    let nu = d.nu();
    let mut points: Vec<BTreeMap<String, f64>> = xs
        .iter()
        .zip(us)
        .map(|(x, u)| {
            let mut v = d.model.param_values();
            for i in 0..n {
                v.insert(d.q[i].clone(), x[i]);
                v.insert(d.qd[i].clone(), x[n + i]);
            }
            for (j, s) in d.u.iter().enumerate() {
                v.insert(s.clone(), u[j]);
            }
            v
        })
        .collect();
    for (name, e) in &d.definitions {
        let vals = sym::evaluate_batch(std::slice::from_ref(e), &points).unwrap();
        for (p, v) in points.iter_mut().zip(vals) {
            p.insert(name.clone(), v[0]);
        }
    }
    let mut exprs: Vec<Expr> = Vec::new();
    for i in 0..n {
        exprs.extend(d.mass_matrix[i].iter().cloned());
    }
    exprs.extend(d.gen_forces.iter().cloned());
    exprs.extend(d.bias.iter().cloned());
    for k in 0..n {
        for i in 0..n {
            exprs.extend(d.dmass_dq[k][i].iter().cloned());
        }
    }
    for i in 0..n {
        exprs.extend(d.dforce_dq[i].iter().cloned());
        exprs.extend(d.dbias_dq[i].iter().cloned());
        exprs.extend(d.dbias_dqd[i].iter().cloned());
        exprs.extend(d.input_matrix[i].iter().cloned());
    }
    let vals = sym::evaluate_batch(&exprs, &points).unwrap();
    let mut r = Reference { f: vec![], jx: vec![], ju: vec![] };
    for (pi, v) in vals.iter().enumerate() {
        let mut it = v.iter().copied();
        let m = nalgebra::DMatrix::from_row_iterator(n, n, it.by_ref().take(n * n));
        let q: Vec<f64> = it.by_ref().take(n).collect();
        let h: Vec<f64> = it.by_ref().take(n).collect();
        let dm: Vec<nalgebra::DMatrix<f64>> =
            (0..n).map(|_| nalgebra::DMatrix::from_row_iterator(n, n, it.by_ref().take(n * n))).collect();
        let (mut dq, mut dhq, mut dhqd, mut bq) = (
            nalgebra::DMatrix::zeros(n, n),
            nalgebra::DMatrix::zeros(n, n),
            nalgebra::DMatrix::zeros(n, n),
            nalgebra::DMatrix::zeros(n, nu),
        );
        for i in 0..n {
            for k in 0..n {
                dq[(i, k)] = it.next().unwrap();
            }
            for k in 0..n {
                dhq[(i, k)] = it.next().unwrap();
            }
            for k in 0..n {
                dhqd[(i, k)] = it.next().unwrap();
            }
            for j in 0..nu {
                bq[(i, j)] = it.next().unwrap();
            }
        }
        let lu = m.clone().lu();
        let rhs = nalgebra::DVector::from_fn(n, |i, _| q[i] - h[i]);
        let qdd = lu.solve(&rhs).unwrap();
        let x = &xs[pi];
        r.f.push(x[n..].iter().copied().chain(qdd.iter().copied()).collect());
        let mut jx = nalgebra::DMatrix::zeros(2 * n, 2 * n);
        for i in 0..n {
            jx[(i, n + i)] = 1.0;
        }
        for k in 0..n {
            let col = nalgebra::DVector::from_fn(n, |i, _| dq[(i, k)] - dhq[(i, k)]) - &dm[k] * &qdd;
            let s = lu.solve(&col).unwrap();
            let s2 = lu.solve(&nalgebra::DVector::from_fn(n, |i, _| -dhqd[(i, k)])).unwrap();
            for i in 0..n {
                jx[(n + i, k)] = s[i];
                jx[(n + i, n + k)] = s2[i];
            }
        }
        let mut ju = nalgebra::DMatrix::zeros(2 * n, nu);
        for j in 0..nu {
            let s = lu.solve(&nalgebra::DVector::from_fn(n, |i, _| bq[(i, j)])).unwrap();
            for i in 0..n {
                ju[(n + i, j)] = s[i];
            }
        }
        r.jx.push(jx);
        r.ju.push(ju);
    }
    r
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1.0)
}

/// Random states, velocities and inputs of `m` (fixed seed).
fn samples(m: &impl Mechanism, count: usize, seed: u64) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let mut rng = Lcg::new(seed);
    let (nq, nx, nu) = (m.nq(), m.nx(), m.nu());
    let xs = (0..count).map(|_| (0..nx).map(|i| if i < nq { -3.0 + 6.0 * rng.next_f64() } else { -5.0 + 10.0 * rng.next_f64() }).collect()).collect();
    let us = (0..count).map(|_| (0..nu).map(|_| -2.0 + 4.0 * rng.next_f64()).collect()).collect();
    (xs, us)
}

/// The generated model, through the `Mechanism` trait, against symbolica's
/// evaluation of the derivation (rhs and both Jacobians at 1000 states, to
/// 1e-12) and against central differences of its own rhs (to 1e-6).
fn check_against_derivation<M: Mechanism>(m: M, name: &str) {
    let d = load(name);
    assert_eq!(m.name(), name);
    let p = m.default_params();
    let (nx, nu) = (m.nx(), m.nu());
    let (xs, us) = samples(&m, 1000, 2026);
    let want = reference(&d, &xs, &us);
    let (mut f, mut jx, mut ju) = (vec![0.0; nx], vec![0.0; nx * nx], vec![0.0; nx * nu]);
    let (mut f2, mut jx2, mut ju2) = (f.clone(), jx.clone(), ju.clone());
    let (mut fp, mut fm) = (f.clone(), f.clone());
    for (k, (x, u)) in xs.iter().zip(&us).enumerate() {
        m.rhs(x, u, &p, &mut f);
        for i in 0..nx {
            assert!(close(f[i], want.f[k][i], 1e-12), "{name}: rhs[{i}] at {x:?}: {} vs symbolica {}", f[i], want.f[k][i]);
        }
        m.jacobian_x(x, u, &p, &mut jx);
        m.jacobian_u(x, u, &p, &mut ju);
        for i in 0..nx {
            for j in 0..nx {
                assert!(close(jx[i * nx + j], want.jx[k][(i, j)], 1e-12), "{name}: jacobian_x[{i}][{j}] at {x:?}: {} vs symbolica {}", jx[i * nx + j], want.jx[k][(i, j)]);
            }
            for j in 0..nu {
                assert!(close(ju[i * nu + j], want.ju[k][(i, j)], 1e-12), "{name}: jacobian_u[{i}][{j}]: {} vs symbolica {}", ju[i * nu + j], want.ju[k][(i, j)]);
            }
        }
        m.rhs_and_jacobians(x, u, &p, &mut f2, &mut jx2, &mut ju2);
        assert_eq!(f, f2, "{name}: rhs_and_jacobians's f");
        // Jacobians against central differences of rhs.
        for j in 0..nx {
            let h = 1e-6 * x[j].abs().max(1.0);
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[j] += h;
            xm[j] -= h;
            m.rhs(&xp, u, &p, &mut fp);
            m.rhs(&xm, u, &p, &mut fm);
            for i in 0..nx {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                let a = jx[i * nx + j];
                assert!((a - fd).abs() <= 1e-6 * a.abs().max(1.0), "{name}: d f{i}/d x{j}: {a} vs {fd}");
                assert!(close(a, jx2[i * nx + j], 1e-14));
            }
        }
        for j in 0..nu {
            let h = 1e-6;
            let (mut up, mut um) = (u.clone(), u.clone());
            up[j] += h;
            um[j] -= h;
            m.rhs(x, &up, &p, &mut fp);
            m.rhs(x, &um, &p, &mut fm);
            for i in 0..nx {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                let a = ju[i * nu + j];
                assert!((a - fd).abs() <= 1e-6 * a.abs().max(1.0), "{name}: d f{i}/d u{j}");
                assert!(close(a, ju2[i * nu + j], 1e-14));
            }
        }
    }
}

#[test]
fn slider_crank_generated_matches_derivation() {
    check_against_derivation(gen_::slider_crank::Model, "slider_crank");
}

#[test]
fn prbm_generated_matches_derivation() {
    check_against_derivation(gen_::prbm::Model, "prbm");
}

#[test]
fn double_pendulum_generated_matches_derivation() {
    check_against_derivation(gen_::double_pendulum::Model, "double_pendulum");
}

#[test]
fn triple_pendulum_generated_matches_derivation() {
    check_against_derivation(gen_::triple_pendulum::Model, "triple_pendulum");
}

// Seven coordinates: the Jacobian's columns are solved in a loop, jacobian_x
// comes from rhs_and_jacobians, and the long functions are split in blocks.
#[test]
fn pendulum_cart_6_generated_matches_derivation() {
    check_against_derivation(gen_::pendulum_cart_6::Model, "pendulum_cart_6");
}

// Names that the emitter might use itself (t0, s1, c1, m, p, x, q, u, …):
// correct against the derivation, not only equal to its twin.
#[test]
fn hygiene_generated_matches_derivation() {
    check_against_derivation(gen_::hygiene::Model, "hygiene");
}

#[test]
fn slider_crank_linearization_matches_paper_eq_17() {
    let (a, b) = gen_::slider_crank::linearize_p(&gen_::slider_crank::Params::default());
    assert!((a[1][0] + 245.0 / 6.0).abs() < 1e-12, "A21 = {}", a[1][0]);
    assert!((a[1][1] + 5.0 / 12.0).abs() < 1e-12, "A22 = {}", a[1][1]);
    assert_eq!((a[0][0], a[0][1]), (0.0, 1.0));
    // B for the torque: 1/M(P) = 1/((m2/2 + m3 + m4) l2²) = 1/0.0024.
    assert!((b[1][0] - 1.0 / 0.0024).abs() < 1e-9);
}

#[test]
fn double_pendulum_numeric_linearization_agrees_with_jacobian() {
    use gen_::double_pendulum as g;
    let p = g::Params::default();
    let (a, _) = g::linearize_down(&p);
    let j = g::jacobian_x(&[0.0; 4], &[0.0], &p);
    for i in 0..4 {
        for k in 0..4 {
            assert!(close(a[i][k], j[i][k], 1e-12), "A[{i}][{k}]");
        }
    }
}

/// Every model: the trait's methods equal the free functions (bit for bit:
/// they are the same code behind a length check), on random states.
macro_rules! trait_equals_free_functions {
    ($($m:ident),* $(,)?) => {$({
        use gen_::$m as g;
        let m = g::Model;
        let p = g::Params::default();
        let (xs, us) = samples(&m, 200, 7);
        for (x, u) in xs.iter().zip(&us) {
            let xa: [f64; g::NX] = x.as_slice().try_into().unwrap();
            let ua: [f64; g::NU] = u.as_slice().try_into().unwrap();
            let qa: [f64; g::NQ] = x[..g::NQ].try_into().unwrap();
            let (mut f, mut jx, mut ju, mut mm) = ([0.0; g::NX], [0.0; g::NX * g::NX], [0.0; g::NX * g::NU], [0.0; g::NQ * g::NQ]);
            m.rhs(x, u, &p, &mut f);
            assert_eq!(f, g::rhs(&xa, &ua, &p), "{}: rhs", stringify!($m));
            m.jacobian_x(x, u, &p, &mut jx);
            assert_eq!(&jx[..], g::jacobian_x(&xa, &ua, &p).as_flattened(), "{}: jacobian_x", stringify!($m));
            m.jacobian_u(x, u, &p, &mut ju);
            assert_eq!(&ju[..], g::jacobian_u(&xa, &ua, &p).as_flattened(), "{}: jacobian_u", stringify!($m));
            let (f2, jx2, ju2) = g::rhs_and_jacobians(&xa, &ua, &p);
            let (mut f3, mut jx3, mut ju3) = ([0.0; g::NX], [0.0; g::NX * g::NX], [0.0; g::NX * g::NU]);
            m.rhs_and_jacobians(x, u, &p, &mut f3, &mut jx3, &mut ju3);
            assert_eq!((f2, jx2.as_flattened(), ju2.as_flattened()), (f3, &jx3[..], &ju3[..]), "{}: rhs_and_jacobians", stringify!($m));
            m.mass_matrix(&x[..g::NQ], &p, &mut mm);
            assert_eq!(&mm[..], g::mass_matrix(&qa, &p).as_flattened(), "{}: mass_matrix", stringify!($m));
            assert_eq!(m.energy(x, &p), g::energy(&xa, &p), "{}: energy", stringify!($m));
            let mut dr = vec![0.0; 2 * m.drawing_len()];
            m.drawing(&x[..g::NQ], &p, &mut dr);
            assert_eq!(&dr[..], &g::drawing(&qa, &p)[..], "{}: drawing", stringify!($m));
        }
        assert_eq!((m.shape_count(), m.drawing_len()), (g::SHAPES.len(), g::DRAWING_LEN));
        for (i, s) in g::SHAPES.iter().enumerate() {
            assert_eq!(m.shape(i), Some(*s));
        }
        assert_eq!(m.shape(g::SHAPES.len()), None);
        assert_eq!((m.nq(), m.nx(), m.nu()), (g::NQ, g::NX, g::NU));
        assert_eq!((g::Model::NQ, g::Model::NX, g::Model::NU), (g::NQ, g::NX, g::NU));
        for (kind, table) in [(Kind::Coordinate, &g::COORDINATES[..]), (Kind::State, &g::STATES[..]), (Kind::Input, &g::INPUTS[..]), (Kind::Parameter, &g::PARAMETERS[..]), (Kind::Output, &g::OUTPUTS[..]), (Kind::Equilibrium, &g::EQUILIBRIA[..])] {
            assert_eq!(m.count(kind), table.len());
            for (i, v) in table.iter().enumerate() {
                assert_eq!(m.variable(kind, i), Some(*v));
                assert_eq!(m.index_of(kind, v.name), Some(i));
            }
            assert_eq!(m.variable(kind, table.len()), None);
        }
    })*};
}

#[test]
fn trait_methods_equal_the_free_functions_on_every_model() {
    trait_equals_free_functions!(slider_crank, prbm, double_pendulum, triple_pendulum, pendulum_cart_6, hygiene, hygiene_twin);
}

/// The trait's names, units, outputs, mass matrix, energy and
/// linearizations against the model file and the derivation: names and
/// units as the file declares them; M, E and every output against
/// symbolica's evaluation of the derived expressions; each equilibrium a
/// rest point of `rhs`, and its (A, B) equal to the Jacobians there.
fn check_names_outputs_linearizations<M: Mechanism>(m: M, name: &str) {
    let d = load(name);
    let p = m.default_params();
    let toml: toml::Table = std::fs::read_to_string(root().join(format!("models/{name}.toml"))).unwrap().parse().unwrap();
    let table = |key: &str| toml.get(key).and_then(|v| v.as_array()).cloned().unwrap_or_default();
    for (kind, key) in [(Kind::Coordinate, "coordinate"), (Kind::Parameter, "parameter"), (Kind::Input, "input"), (Kind::Output, "output"), (Kind::Equilibrium, "equilibrium")] {
        let want = table(key);
        assert_eq!(m.count(kind), want.len(), "{name}: how many {key}s");
        for (i, w) in want.iter().enumerate() {
            let v = m.variable(kind, i).unwrap();
            assert_eq!(Some(v.name), w.get("name").and_then(|s| s.as_str()), "{name}: {key}[{i}].name");
            if kind != Kind::Equilibrium {
                assert_eq!(v.unit, w.get("unit").and_then(|s| s.as_str()).unwrap_or(""), "{name}: {key}[{i}].unit");
            }
            if kind == Kind::Parameter {
                let value = w.get("value").and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64))).unwrap();
                assert_eq!(p.get(v.name), Some(value), "{name}: default of {}", v.name);
            }
        }
    }
    // Outputs, M and E against symbolica at random states.
    let (xs, _) = samples(&m, 50, 11);
    let points: Vec<BTreeMap<String, f64>> = xs.iter().map(|x| point(&d, x, &[0.0; 8][..d.nu()])).collect();
    let mut exprs: Vec<lagrangen_derive::Expr> = d.outputs.iter().map(|o| o.expr.clone()).collect();
    exprs.push(d.energy.clone());
    exprs.extend(d.mass_matrix.iter().flatten().cloned());
    let vals = lagrangen_derive::algebra::sym::evaluate_batch(&exprs, &points).unwrap();
    let (n, no) = (m.nq(), d.outputs.len());
    let mut mm = vec![0.0; n * n];
    for (x, v) in xs.iter().zip(&vals) {
        for i in 0..no {
            let y = m.output(i, x, &p).unwrap();
            assert!(close(y, v[i], 1e-12), "{name}: output {} at {x:?}: {y} vs symbolica {}", d.outputs[i].name, v[i]);
        }
        assert_eq!(m.output(no, x, &p), None);
        assert!(close(m.energy(x, &p), v[no], 1e-12), "{name}: energy at {x:?}");
        m.mass_matrix(&x[..n], &p, &mut mm);
        for k in 0..n * n {
            assert!(close(mm[k], v[no + 1 + k], 1e-12), "{name}: M[{}][{}] at {x:?}", k / n, k % n);
        }
    }
    // Each equilibrium: rhs = 0 there, and (A, B) = the Jacobians there.
    let (nx, nu) = (m.nx(), m.nu());
    for e in 0..m.count(Kind::Equilibrium) {
        let ename = m.variable(Kind::Equilibrium, e).unwrap().name.to_string();
        let mut q = vec![0.0; n];
        m.equilibrium(&ename, &p, &mut q).unwrap();
        let mut x = q.clone();
        x.resize(nx, 0.0);
        let u = vec![0.0; nu];
        let (mut f, mut jx, mut ju) = (vec![0.0; nx], vec![0.0; nx * nx], vec![0.0; nx * nu]);
        m.rhs_and_jacobians(&x, &u, &p, &mut f, &mut jx, &mut ju);
        assert!(f.iter().all(|v| v.abs() < 1e-9), "{name}: {ename} is not a rest point: {f:?}");
        let (mut a, mut b) = (vec![0.0; nx * nx], vec![0.0; nx * nu]);
        m.linearize(&ename, &p, &mut a, &mut b).unwrap();
        for k in 0..nx * nx {
            assert!(close(a[k], jx[k], 1e-9), "{name}: A[{}][{}] at {ename}: {} vs ∂f/∂x {}", k / nx, k % nx, a[k], jx[k]);
        }
        for k in 0..nx * nu {
            assert!(close(b[k], ju[k], 1e-9), "{name}: B at {ename}");
        }
    }
    let mut q = vec![0.0; n];
    assert_eq!(m.equilibrium("no_such_point", &p, &mut q).unwrap_err().kind, Kind::Equilibrium);
}

/// The values of a state (and inputs) for symbolica's evaluator, with the definitions.
fn point(d: &Derivation, x: &[f64], u: &[f64]) -> BTreeMap<String, f64> {
    let n = d.nq();
    let mut v = d.model.param_values();
    for i in 0..n {
        v.insert(d.q[i].clone(), x[i]);
        v.insert(d.qd[i].clone(), x[n + i]);
    }
    for (j, s) in d.u.iter().enumerate() {
        v.insert(s.clone(), u[j]);
    }
    for (name, e) in &d.definitions {
        let val = lagrangen_derive::algebra::sym::evaluate(e, &v).unwrap();
        v.insert(name.clone(), val);
    }
    v
}

#[test]
fn names_outputs_and_linearizations_match_the_model_files() {
    check_names_outputs_linearizations(gen_::slider_crank::Model, "slider_crank");
    check_names_outputs_linearizations(gen_::prbm::Model, "prbm");
    check_names_outputs_linearizations(gen_::double_pendulum::Model, "double_pendulum");
    check_names_outputs_linearizations(gen_::triple_pendulum::Model, "triple_pendulum");
    check_names_outputs_linearizations(gen_::pendulum_cart_6::Model, "pendulum_cart_6");
    check_names_outputs_linearizations(gen_::hygiene::Model, "hygiene");
}

/// `hygiene_twin.toml` is `hygiene.toml` with every declared name prefixed
/// by `a_` (checked here from the two files), so the two generated modules
/// must compute the same functions.
#[test]
fn hygiene_twin_is_the_renamed_hygiene_model() {
    let read = |f: &str| -> toml::Table { std::fs::read_to_string(root().join("models").join(f)).unwrap().parse().unwrap() };
    let (a, b) = (read("hygiene.toml"), read("hygiene_twin.toml"));
    let mut names = std::collections::BTreeSet::new();
    for (_, v) in &a {
        for t in v.as_array().into_iter().flatten() {
            if let Some(n) = t.get("name").and_then(|n| n.as_str()) {
                names.insert(n.to_string());
                names.insert(format!("{n}_dot"));
            }
        }
    }
    assert!(names.len() > 80, "{names:?}");
    let rename = |s: &str| -> String {
        let mut out = String::new();
        let mut word = String::new();
        for c in s.chars().chain(std::iter::once(' ')) {
            if c.is_ascii_alphanumeric() || c == '_' {
                word.push(c);
                continue;
            }
            if names.contains(&word) {
                out.push_str("a_");
            }
            out.push_str(&word);
            word.clear();
            out.push(c);
        }
        out.pop();
        out
    };
    const KEYS: &[&str] = &["name", "expr", "mass", "inertia", "position", "angle", "coefficient", "coordinate", "point", "derivative_of", "q", "parameter"];
    fn map(v: &toml::Value, key: &str, f: &dyn Fn(&str) -> String) -> toml::Value {
        match v {
            toml::Value::String(s) if KEYS.contains(&key) => toml::Value::String(f(s)),
            toml::Value::Array(xs) => toml::Value::Array(xs.iter().map(|x| map(x, key, f)).collect()),
            toml::Value::Table(t) => toml::Value::Table(t.iter().map(|(k, x)| (k.clone(), map(x, k, f))).collect()),
            other => other.clone(),
        }
    }
    for (k, v) in &a {
        if k == "name" || k == "description" {
            continue;
        }
        assert_eq!(Some(&map(v, k, &rename)), b.get(k), "hygiene_twin.toml `{k}` is not the renamed hygiene.toml");
    }
    assert_eq!(a.len(), b.len());
}

/// Every value the hygiene model or its twin computes at state x, input u,
/// in one list: f, ∂f/∂x, ∂f/∂u (from `rhs_and_jacobians`), M, `rhs`,
/// E, the outputs by index, the drawing, then `extra` (free functions by name).
fn all_values<M: Mechanism>(m: &M, x: &[f64], u: &[f64], p: &M::Params, extra: &[f64]) -> Vec<f64> {
    let (nq, nx, nu) = (m.nq(), m.nx(), m.nu());
    let (mut f, mut jx, mut ju, mut mm, mut g) = (vec![0.0; nx], vec![0.0; nx * nx], vec![0.0; nx * nu], vec![0.0; nq * nq], vec![0.0; nx]);
    m.rhs_and_jacobians(x, u, p, &mut f, &mut jx, &mut ju);
    m.mass_matrix(&x[..nq], p, &mut mm);
    m.rhs(x, u, p, &mut g);
    let mut v = [f, jx, ju, mm, g].concat();
    v.push(m.energy(x, p));
    v.extend((0..m.count(Kind::Output)).map(|i| m.output(i, x, p).unwrap()));
    let mut dr = vec![0.0; 2 * m.drawing_len()];
    m.drawing(&x[..nq], p, &mut dr);
    v.extend(dr);
    v.extend(extra);
    v
}

/// The generated code of the model whose names are the emitter's own shapes
/// equals that of its renamed twin at 1000 random states, for every
/// function, to 1e-15 relative (the renaming keeps the names' order, so in
/// fact bit for bit).
#[test]
fn hygiene_model_equals_its_renamed_twin() {
    use gen_::{hygiene as h, hygiene_twin as w};
    let (pa, pb) = (h::Params::default(), w::Params::default());
    let (xs, us) = samples(&h::Model, 1000, 99);
    let mut worst = 0.0f64;
    for (x, u) in xs.iter().zip(&us) {
        let xa: [f64; 4] = x.as_slice().try_into().unwrap();
        let q: [f64; 2] = [x[0], x[1]];
        let ea = all_values(&h::Model, x, u, &pa, &[
            h::definitions::out(&q, &pa),
            h::definitions::t7(&q, &pa),
            h::outputs::rhs(&xa, &pa),
            h::outputs::energy(&xa, &pa),
            h::outputs::mass_matrix(&xa, &pa),
            h::outputs::linearize_down(&xa, &pa),
            h::outputs::outputs(&xa, &pa),
        ]);
        let eb = all_values(&w::Model, x, u, &pb, &[
            w::definitions::a_out(&q, &pb),
            w::definitions::a_t7(&q, &pb),
            w::outputs::a_rhs(&xa, &pb),
            w::outputs::a_energy(&xa, &pb),
            w::outputs::a_mass_matrix(&xa, &pb),
            w::outputs::a_linearize_down(&xa, &pb),
            w::outputs::a_outputs(&xa, &pb),
        ]);
        assert_eq!(ea.len(), eb.len());
        for (i, (p, q)) in ea.iter().zip(&eb).enumerate() {
            assert!(p.is_finite(), "entry {i} at x = {x:?} is {p}");
            let rel = if p == q { 0.0 } else { (p - q).abs() / p.abs().max(q.abs()) };
            worst = worst.max(rel);
            assert!(rel <= 1e-15, "entry {i} at x = {x:?}, u = {u:?}: {p} vs twin {q}");
        }
    }
    // The linearizations and equilibria (parameters only).
    assert_eq!(h::linearize_down(&pa), w::linearize_a_down(&pb));
    assert_eq!(h::equilibrium_down(&pa), w::equilibrium_a_down(&pb));
    eprintln!("hygiene vs twin: largest relative difference {worst:e}");
}

/// `Params::set`, `get` and `validate`: bad names, non-finite values and
/// impossible geometry are refused with the model file's messages.
#[test]
fn params_by_name_and_validate_refuse_bad_values_with_the_model_files_messages() {
    use gen_::slider_crank as sc;
    let toml: toml::Table = std::fs::read_to_string(root().join("models/slider_crank.toml")).unwrap().parse().unwrap();
    let message = toml["requirement"][0]["message"].as_str().unwrap();
    let mut p = sc::Params::default();
    assert_eq!(p.validate(), Ok(()));
    p.set("l2", 0.05).unwrap();
    assert_eq!((p.l2, p.get("l2")), (0.05, Some(0.05)));
    assert_eq!(p.validate(), Ok(()));
    // An unknown name: refused, listing the parameters; nothing changed.
    let before = p;
    let e = p.set("l9", 1.0).unwrap_err();
    assert!(matches!(e, lagrangen_generated::ParamError::Unknown { .. }), "{e:?}");
    assert!(e.to_string().contains("m2, m3, m4, l2, l3, g, b"), "{e}");
    assert_eq!(p, before);
    assert_eq!(p.get("l9"), None);
    // Not finite.
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let e = p.set("m3", bad).unwrap_err();
        assert!(e.to_string().contains("`m3`") && e.to_string().contains("not a finite number"), "{e}");
    }
    assert_eq!(p, before);
    // A rod shorter than the crank: the model file's requirement.
    p.set("l3", 0.03).unwrap();
    let e = p.validate().unwrap_err();
    assert!(e.to_string().starts_with(message), "{e}");
    match e {
        lagrangen_generated::ParamError::Requirement { expr, value, .. } => {
            assert_eq!(expr, "l3 - l2");
            assert!((value - (0.03 - 0.05)).abs() < 1e-15);
        }
        other => panic!("{other:?}"),
    }
    // A field set directly to NaN is caught by validate.
    let mut p = sc::Params::default();
    p.b = f64::NAN;
    assert!(matches!(p.validate(), Err(lagrangen_generated::ParamError::NotFinite { name: "b", .. })));
    // The double pendulum declares its masses positive: a negative rod mass
    // is refused by that bound, naming the parameter.
    let mut p = gen_::double_pendulum::Params::default();
    Parameters::set(&mut p, "m1", -5.0).unwrap();
    let e = Parameters::validate(&p).unwrap_err();
    assert!(matches!(e, lagrangen_generated::ParamError::Requirement { expr: "m1", .. }), "{e:?}");
    assert!(e.to_string().starts_with("parameter `m1` must be positive"), "{e}");
    // The hygiene model declares no bound on its link masses: the domain
    // check finds M not positive definite (M11 grows with −t0 below zero).
    let mut p = gen_::hygiene::Model.default_params();
    Parameters::set(&mut p, "t0", -50.0).unwrap();
    let e = Parameters::validate(&p).unwrap_err();
    assert!(matches!(e, lagrangen_generated::ParamError::Domain { problem: lagrangen_generated::DomainProblem::MassMatrix, .. }), "{e:?}");
    assert!(e.to_string().contains("at x = ") && e.to_string().contains("not positive definite") && e.to_string().contains("a mass or inertia is not positive"), "{e}");
    // The hygiene model's own requirement, through the trait.
    let m = gen_::hygiene::Model;
    let mut p = m.default_params();
    p.set("t2", 0.0).unwrap();
    assert!(p.validate().unwrap_err().to_string().starts_with("both link lengths t2 and t3 must be positive"));
}

/// Hostile free text in a model file (a bidirectional override, an ANSI
/// escape, a bell, and the `"#` and `"##` that would end a raw string
/// literal, in hygiene.toml's description of `t0`) reaches the generated
/// code inert: escaped as `\u{…}` text, so that rustc (which denies raw
/// bidi characters) compiles the module, the run-time description holds
/// no control or bidi character, and the field's doc comment holds the
/// quotes and hashes as written.
#[test]
fn hostile_description_text_is_inert_in_generated_code() {
    let raw: toml::Value = toml::from_str(&std::fs::read_to_string(root().join("models/hygiene.toml")).unwrap()).unwrap();
    let want = raw["parameter"].as_array().unwrap().iter().find(|p| p["name"].as_str() == Some("t0")).unwrap()["description"].as_str().unwrap().to_string();
    assert!(want.contains('\u{202e}') && want.contains('\u{1b}') && want.contains("\"##"), "the model file lost its hostile text");
    let p = gen_::hygiene::PARAMETERS.iter().find(|v| v.name == "t0").unwrap();
    assert!(!p.description.chars().any(|c| c.is_control() || ('\u{202a}'..='\u{202e}').contains(&c)), "{:?}", p.description);
    let escaped = want.replace('\u{202e}', "\\u{202e}").replace('\u{1b}', "\\u{001b}").replace('\u{7}', "\\u{0007}");
    assert_eq!(p.description, escaped);
    let source = std::fs::read_to_string(root().join("generated/src/models/hygiene.rs")).unwrap();
    let doc = format!("/// {escaped}, in `kg`");
    assert!(source.lines().any(|l| l.trim_start().starts_with(&doc)), "no doc comment `{doc}` in generated/src/models/hygiene.rs");
}
