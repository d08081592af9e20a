//! The committed generated code: fresh, and correct against independent
//! evaluation of the derived expressions and finite differences.

use std::collections::BTreeMap;
use std::path::Path;

use lagrangen_derive::checks::Lcg;
use lagrangen_derive::{Derivation, Model, derive};
use lagrangen_generated as gen_;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn committed_generated_code_is_fresh() {
    let files = lagrangen_codegen::Builder::new()
        .models_in(root().join("models"))
        .unwrap()
        .out_dir(root().join("generated/src"))
        .build()
        .unwrap_or_else(|e| panic!("{e}"));
    let mut stale = Vec::new();
    for f in &files {
        let committed = std::fs::read_to_string(&f.path).unwrap_or_default();
        if committed != f.source {
            stale.push(f.path.strip_prefix(root()).unwrap_or(&f.path).display().to_string());
        }
    }
    assert!(stale.is_empty(), "generated code is stale: {} differ from what the models produce; run `cargo run -- gen` and commit the result", stale.join(", "));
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
    use lagrangen_derive::{Expr, sym};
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

macro_rules! check_model {
    ($test:ident, $m:ident, $name:literal) => {
        #[test]
        fn $test() {
            use gen_::$m as g;
            let d = load($name);
            let p = g::Params::default();
            let mut rng = Lcg(2026);
            let mut xs = Vec::new();
            let mut us = Vec::new();
            for _ in 0..1000 {
                xs.push((0..g::NX).map(|i| if i < g::NQ { -3.0 + 6.0 * rng.next_f64() } else { -5.0 + 10.0 * rng.next_f64() }).collect::<Vec<f64>>());
                us.push((0..g::NU).map(|_| -2.0 + 4.0 * rng.next_f64()).collect::<Vec<f64>>());
            }
            let want = reference(&d, &xs, &us);
            for (k, (xv, uv)) in xs.iter().zip(&us).enumerate() {
                let x: [f64; g::NX] = xv.as_slice().try_into().unwrap();
                let u: [f64; g::NU] = uv.as_slice().try_into().unwrap();
                let f = g::rhs(&x, &u, &p);
                for i in 0..g::NX {
                    assert!(close(f[i], want.f[k][i], 1e-12), "rhs[{i}] at {x:?}: {} vs symbolica {}", f[i], want.f[k][i]);
                }
                let jx = g::jacobian_x(&x, &u, &p);
                let ju = g::jacobian_u(&x, &u, &p);
                for i in 0..g::NX {
                    for j in 0..g::NX {
                        assert!(close(jx[i][j], want.jx[k][(i, j)], 1e-12), "jacobian_x[{i}][{j}] at {x:?}: {} vs symbolica {}", jx[i][j], want.jx[k][(i, j)]);
                    }
                    for j in 0..g::NU {
                        assert!(close(ju[i][j], want.ju[k][(i, j)], 1e-12), "jacobian_u[{i}][{j}]: {} vs symbolica {}", ju[i][j], want.ju[k][(i, j)]);
                    }
                }
                // Jacobians against central differences of rhs.
                let jx = g::jacobian_x(&x, &u, &p);
                let ju = g::jacobian_u(&x, &u, &p);
                let (f2, jx2, ju2) = g::rhs_and_jacobians(&x, &u, &p);
                assert_eq!(f, f2);
                for j in 0..g::NX {
                    let h = 1e-6 * x[j].abs().max(1.0);
                    let (mut xp, mut xm) = (x, x);
                    xp[j] += h;
                    xm[j] -= h;
                    let (fp, fm) = (g::rhs(&xp, &u, &p), g::rhs(&xm, &u, &p));
                    for i in 0..g::NX {
                        let fd = (fp[i] - fm[i]) / (2.0 * h);
                        assert!((jx[i][j] - fd).abs() <= 1e-6 * jx[i][j].abs().max(1.0), "d f{i}/d x{j}: {} vs {fd}", jx[i][j]);
                        assert!(close(jx[i][j], jx2[i][j], 1e-14));
                    }
                }
                for j in 0..g::NU {
                    let h = 1e-6;
                    let (mut up, mut um) = (u, u);
                    up[j] += h;
                    um[j] -= h;
                    let (fp, fm) = (g::rhs(&x, &up, &p), g::rhs(&x, &um, &p));
                    for i in 0..g::NX {
                        let fd = (fp[i] - fm[i]) / (2.0 * h);
                        assert!((ju[i][j] - fd).abs() <= 1e-6 * ju[i][j].abs().max(1.0), "d f{i}/d u{j}");
                        assert!(close(ju[i][j], ju2[i][j], 1e-14));
                    }
                }
            }
        }
    };
}

check_model!(slider_crank_generated_matches_derivation, slider_crank, "slider_crank");
check_model!(prbm_generated_matches_derivation, prbm, "prbm");
check_model!(double_pendulum_generated_matches_derivation, double_pendulum, "double_pendulum");
check_model!(triple_pendulum_generated_matches_derivation, triple_pendulum, "triple_pendulum");
// Seven coordinates: the Jacobian's columns are solved in a loop, jacobian_x
// comes from rhs_and_jacobians, and the long functions are split in blocks.
check_model!(pendulum_cart_6_generated_matches_derivation, pendulum_cart_6, "pendulum_cart_6");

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
