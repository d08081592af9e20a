//! One domain rule (lagrangen_runtime::domain) behind every `validate`:
//! the generated `Params::validate` and the run-time model's give the same
//! verdict, word for word, for parameter values drawn near each
//! requirement's boundary and near the mass matrix's (a mass through 0).

use std::collections::BTreeMap;
use std::path::Path;

use lagrangen_derive::{Derivation, Model, derive};
use lagrangen_interp::RuntimeModel;
use lagrangen_runtime::rng::SplitMix64;
use lagrangen_runtime::{Kind, Mechanism, Parameters};

fn load(name: &str) -> Derivation {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("models/{name}.toml"));
    derive(&Model::load(path).unwrap_or_else(|e| panic!("{e}"))).unwrap_or_else(|e| panic!("{e}"))
}

/// Parameter values by name.
type Values = Vec<(String, f64)>;

/// `validate` of `m` at `values` (by name), as its message.
fn verdict<M: Mechanism>(m: &M, values: &[(String, f64)]) -> Result<(), String> {
    let mut p = m.default_params();
    for (name, v) in values {
        p.set(name, *v).map_err(|e| e.to_string())?;
    }
    p.validate().map_err(|e| e.to_string())
}

/// The value of requirement `k` of `d` at `values`.
fn requirement(d: &Derivation, k: usize, values: &BTreeMap<String, f64>) -> f64 {
    d.model.requirements[k].src.expr.eval(&|s| values.get(s).copied().unwrap_or(if s == "pi" { std::f64::consts::PI } else { f64::NAN }))
}

/// Whether a set of parameter values (name, SI value) passes a check.
type Verdict<'a> = &'a dyn Fn(&[(String, f64)]) -> bool;

/// Parameter sets near the boundaries of `d`: each value within ±30 % of
/// the model file's, then either one parameter of a requirement moved to
/// within 1e-6 (relative) of where the requirement is 0, by bisection, or
/// a mass moved to within 1e-6 of where `passes` (here the generated
/// `validate`) changes its verdict, also by bisection, between the file's
/// value and −10 times it: where the mass matrix stops being positive
/// definite.
fn near_boundaries(d: &Derivation, count: usize, seed: u64, passes: Verdict) -> Vec<Values> {
    let mut rng = SplitMix64::new(seed);
    let params = &d.model.parameters;
    let masses: Vec<usize> = (0..params.len()).filter(|&i| params[i].unit == "kg").collect();
    let mut out = Vec::new();
    while out.len() < count {
        let mut v: BTreeMap<String, f64> = params.iter().map(|p| (p.name.clone(), p.value * (1.0 + rng.uniform(-0.3, 0.3)))).collect();
        if rng.below(4) > 0 && !d.model.requirements.is_empty() {
            let k = rng.below(d.model.requirements.len());
            let mut symbols = Vec::new();
            d.model.requirements[k].src.expr.visit(&mut |e| {
                if let lagrangen_derive::Expr::Sym(s) = e
                    && v.contains_key(s.as_str())
                    && !symbols.contains(&s.to_string())
                {
                    symbols.push(s.to_string());
                }
            });
            let name = symbols[rng.below(symbols.len())].clone();
            let nominal = v[&name];
            // A sign change of the requirement along this parameter, in
            // [−10, 10]·nominal, found on a grid and refined by bisection.
            let at = |x: f64, v: &mut BTreeMap<String, f64>| {
                v.insert(name.clone(), x);
                requirement(d, k, v)
            };
            let grid: Vec<f64> = (0..=200).map(|i| nominal * (-10.0 + 0.1 * i as f64)).collect();
            let Some(w) = grid.windows(2).find(|w| at(w[0], &mut v).signum() != at(w[1], &mut v).signum()) else { continue };
            let (mut lo, mut hi) = (w[0], w[1]);
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if at(mid, &mut v).signum() == at(lo, &mut v).signum() { lo = mid } else { hi = mid }
            }
            let root = 0.5 * (lo + hi);
            v.insert(name.clone(), root * (1.0 + rng.uniform(-1e-6, 1e-6)) + rng.uniform(-1e-9, 1e-9));
        } else if !masses.is_empty() {
            let name = params[masses[rng.below(masses.len())]].name.clone();
            let ok = |x: f64, v: &BTreeMap<String, f64>| {
                let mut w = v.clone();
                w.insert(name.clone(), x);
                passes(&w.into_iter().collect::<Vec<_>>())
            };
            let (mut lo, mut hi) = (v[&name], -10.0 * v[&name]);
            if !ok(lo, &v) || ok(hi, &v) {
                continue;
            }
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if ok(mid, &v) { lo = mid } else { hi = mid }
            }
            let edge = 0.5 * (lo + hi);
            v.insert(name.clone(), edge + edge.abs().max(1e-9) * rng.uniform(-1e-6, 1e-6));
        }
        out.push(v.into_iter().collect());
    }
    out
}

fn same_verdicts<G: Mechanism>(generated: G, name: &str) {
    let d = load(name);
    let runtime = RuntimeModel::new(&d).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(runtime.count(Kind::Parameter), generated.count(Kind::Parameter));
    let (mut passed, mut requirement_failed, mut domain_failed, mut bound_failed) = (0, 0, 0, 0);
    let passes = |values: &[(String, f64)]| verdict(&generated, values).is_ok();
    for (i, values) in near_boundaries(&d, 1000, 0xb0a1 + name.len() as u64, &passes).iter().enumerate() {
        let (g, r) = (verdict(&generated, values), verdict(&runtime, values));
        assert_eq!(g, r, "{name}, set {i} {values:?}: the generated and the run-time validate disagree");
        match &g {
            Ok(()) => passed += 1,
            // A mass declared `positive = true` is refused by its bound
            // before the mass matrix turns singular.
            Err(e) if e.starts_with("parameter `") && e.contains("` must be positive (the requirement") => bound_failed += 1,
            Err(e) if e.contains("the requirement") => requirement_failed += 1,
            Err(e) if e.contains("geometry is impossible") => domain_failed += 1,
            Err(e) => panic!("{name}: unexpected refusal {e}"),
        }
    }
    // The draws reach every verdict, so that the agreement means something.
    assert!(passed > 50 && requirement_failed > 50, "{name}: {passed} passed, {requirement_failed} failed a requirement, {domain_failed} the domain");
    assert!(domain_failed + bound_failed > 20, "{name}: only {domain_failed} sets failed the domain rule and {bound_failed} a declared bound");
}

#[test]
fn validate_agrees_on_the_slider_crank() {
    same_verdicts(lagrangen_generated::slider_crank::Model, "slider_crank");
}

#[test]
fn validate_agrees_on_the_pseudo_rigid_body_model() {
    same_verdicts(lagrangen_generated::prbm::Model, "prbm");
}

#[test]
fn validate_agrees_on_the_hygiene_model() {
    same_verdicts(lagrangen_generated::hygiene::Model, "hygiene");
}
