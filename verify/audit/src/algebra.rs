//! The algebra of the audit: a canonical form for zero tests, total
//! derivatives through definitions, sample points, and the detection of
//! monomial relations between a printed and a derived term.
//!
//! Zero test. A definition that is a polynomial in sin/cos of the coordinates
//! (β = l3² − l2² sin²θ) is written as the square of a new symbol w (so
//! β^(3/2) = w³); the others (asin(...)) are inlined. After expansion and
//! clearing the monomial denominators, the numerator is reduced with
//! cos² → 1 − sin² and w² → β(θ) until no power ≥ 2 of cos or w is left. The
//! two rules have coprime leading terms, so they form a Gröbner basis and the
//! reduced form is unique: an expression is identically zero iff its reduced
//! numerator is 0. Every symbolic call goes through `lagrangen_derive::algebra::sym`
//! and must run on the symbolica thread ([`sym::run`]).
//!
//! Parameters and definitions are taken as positive (lengths, masses, β > 0
//! in the mechanism's domain), so (a·b)^p = a^p·b^p and (a^e)^p = a^(e·p).
//!
//! Relations. For a printed term p and the term s it should have been, the
//! audit fits log|s/p| at many random points as a linear combination of the
//! logs of the atoms (parameters, sin, cos, √β, velocities, …); integer (or
//! half-integer) exponents with an exact fit give a candidate monomial r,
//! which is then proved by the zero test of s − r·p.

use std::collections::{BTreeMap, BTreeSet};
use std::ops::Neg;

use lagrangen_runtime::rng::SplitMix64;
use lagrangen_derive::algebra::expr::{Expr, Func, Rational, inline_definitions, lookup};
use lagrangen_derive::calculus::total_derivative;
use lagrangen_derive::algebra::sym;
use lagrangen_derive::algebra::sym::SymError;
use nalgebra::{DMatrix, DVector};

/// The variables of one model for the audit.
#[derive(Debug, Clone)]
pub struct Space {
    /// Coordinates (angles get sin/cos atoms).
    pub coords: Vec<String>,
    /// Definitions in order: (name, expression in coordinates, parameters and earlier definitions).
    pub defs: Vec<(String, Expr)>,
    /// Names of the definitions treated as squares of a root symbol.
    pub roots: BTreeSet<String>,
    /// Nominal values (parameters, table values of the paper's own symbols).
    pub nominal: BTreeMap<String, f64>,
    /// Symbols that may vary freely at sample points besides parameters (velocities, inputs, atoms).
    pub free: BTreeSet<String>,
    /// Sample points: every symbol, definitions and root symbols included.
    pub points: Vec<BTreeMap<String, f64>>,
}

fn root_name(d: &str) -> String {
    format!("{d}__root")
}

fn polynomial_in_trig(e: &Expr, coords: &[String], defs: &BTreeSet<String>) -> bool {
    match e {
        Expr::Num(_) => true,
        Expr::Sym(s) => !defs.contains(s.as_str()),
        Expr::Add(v) | Expr::Mul(v) => v.iter().all(|t| polynomial_in_trig(t, coords, defs)),
        Expr::Pow(b, p) => p.is_integer() && p.num > 0 && polynomial_in_trig(b, coords, defs),
        Expr::Fun(f, a) => {
            matches!(f, Func::Sin | Func::Cos) && matches!(&**a, Expr::Sym(s) if coords.iter().any(|c| c == s))
        }
    }
}

impl Space {
    /// `params`: every symbol with a nominal value; `free`: symbols without one.
    pub fn new(
        coords: Vec<String>,
        defs: Vec<(String, Expr)>,
        nominal: BTreeMap<String, f64>,
        free: BTreeSet<String>,
        seed: u64,
    ) -> Space {
        let def_names: BTreeSet<String> = defs.iter().map(|(n, _)| n.clone()).collect();
        let roots = defs
            .iter()
            .filter(|(_, e)| polynomial_in_trig(e, &coords, &def_names))
            .map(|(n, _)| n.clone())
            .collect();
        let mut s = Space { coords, defs, roots, nominal, free, points: vec![] };
        s.points = s.sample(48, seed);
        s
    }

    fn sample(&self, n: usize, seed: u64) -> Vec<BTreeMap<String, f64>> {
        let mut rng = SplitMix64::new(seed);
        let mut out = Vec::new();
        let mut tries = 0;
        while out.len() < n && tries < 100 * n {
            tries += 1;
            let mut env = BTreeMap::new();
            for (k, v) in &self.nominal {
                let u = 2.0 * rng.next_f64() - 1.0;
                env.insert(k.clone(), v * (0.7 * u).exp());
            }
            for k in &self.free {
                let u = rng.next_f64();
                let sign = if rng.next_f64() < 0.5 { -1.0 } else { 1.0 };
                env.insert(k.clone(), sign * (0.3 + 1.7 * u));
            }
            for c in &self.coords {
                let quadrant = (rng.next_f64() * 4.0).floor();
                let x = quadrant * std::f64::consts::FRAC_PI_2 + 0.15 + rng.next_f64() * (std::f64::consts::FRAC_PI_2 - 0.3);
                env.insert(c.clone(), x);
            }
            let mut ok = true;
            for (name, e) in &self.defs {
                let v = e.eval(&|s| lookup(&env, s));
                if !v.is_finite() || (self.roots.contains(name) && v <= 0.0) {
                    ok = false;
                    break;
                }
                env.insert(name.clone(), v);
                if self.roots.contains(name) {
                    env.insert(root_name(name), v.sqrt());
                }
            }
            if ok {
                out.push(env);
            }
        }
        out
    }

    /// Inlines the non-root definitions and writes root definitions as powers of their root symbol.
    pub fn prepare(&self, e: &Expr) -> Expr {
        let inlined: Vec<(String, Expr)> = self.defs.iter().filter(|(n, _)| !self.roots.contains(n)).cloned().collect();
        self.rootify(&inline_definitions(e, &inlined))
    }

    fn rootify(&self, e: &Expr) -> Expr {
        match e {
            Expr::Sym(s) if self.roots.contains(s.as_str()) => Expr::pow(Expr::sym(&root_name(s)), Rational::int(2)),
            Expr::Pow(b, p) => {
                if let Expr::Sym(s) = &**b
                    && self.roots.contains(s.as_str())
                    && let Some(q) = p.checked_mul(Rational::int(2))
                    && q.is_integer()
                {
                    return Expr::pow(Expr::sym(&root_name(s)), q);
                }
                // Parameters and definitions are positive: (a·b)^p = a^p·b^p, (a^e)^p = a^(e·p).
                if !p.is_integer() {
                    match &**b {
                        Expr::Mul(v) => return self.rootify(&Expr::mul(v.iter().map(|f| pow_positive(f, *p)).collect())),
                        Expr::Pow(..) => return self.rootify(&pow_positive(b, *p)),
                        _ => {}
                    }
                }
                Expr::pow(self.rootify(b), *p)
            }
            Expr::Add(v) => Expr::add(v.iter().map(|t| self.rootify(t)).collect()),
            Expr::Mul(v) => Expr::mul(v.iter().map(|t| self.rootify(t)).collect()),
            Expr::Fun(f, a) => Expr::fun(*f, self.rootify(a)),
            other => other.clone(),
        }
    }

    fn def_expr(&self, name: &str) -> Option<&Expr> {
        self.defs.iter().find(|(n, _)| n == name).map(|(_, e)| e)
    }

    /// The reduced numerator (see the module documentation). Symbolica thread only.
    pub fn normal(&self, e: &Expr) -> Result<Expr, SymError> {
        let x = sym::expand(&self.prepare(e))?;
        // Clear the monomial denominators.
        let mut worst: BTreeMap<Expr, Rational> = BTreeMap::new();
        for t in x.terms() {
            for f in t.factors() {
                if let Expr::Pow(b, p) = f
                    && p.num < 0
                {
                    let w = worst.entry((**b).clone()).or_insert(Rational::ZERO);
                    if p.to_f64() < w.to_f64() {
                        *w = *p;
                    }
                }
            }
        }
        let mut x = if worst.is_empty() {
            x
        } else {
            let mult: Vec<Expr> = worst.into_iter().map(|(b, p)| Expr::pow(b, p.neg())).collect();
            sym::expand(&Expr::mul(vec![x, Expr::mul(mult)]))?
        };
        for _ in 0..12 {
            let (y, changed) = self.reduce_once(&x);
            if !changed {
                return Ok(x);
            }
            x = sym::expand(&y)?;
        }
        Err(SymError("the reduction did not terminate".into()))
    }

    fn reduce_once(&self, x: &Expr) -> (Expr, bool) {
        let mut changed = false;
        let new_terms: Vec<Expr> = x.terms().to_vec()
            .into_iter()
            .map(|t| {
                let fs: Vec<Expr> = t.factors().to_vec()
                    .into_iter()
                    .map(|f| {
                        if let Expr::Pow(b, p) = &f
                            && p.is_integer()
                            && p.num >= 2
                        {
                            let k = p.num;
                            if let Expr::Fun(Func::Cos, a) = &**b
                                && matches!(&**a, Expr::Sym(s) if self.coords.iter().any(|c| c == s))
                            {
                                changed = true;
                                let sin2 = Expr::pow(Expr::fun(Func::Sin, (**a).clone()), Rational::int(2));
                                let one_minus = Expr::add(vec![Expr::num(1), Expr::mul(vec![Expr::num(-1), sin2])]);
                                return Expr::mul(vec![
                                    Expr::pow((**b).clone(), Rational::int(k % 2)),
                                    Expr::pow(one_minus, Rational::int(k / 2)),
                                ]);
                            }
                            if let Expr::Sym(s) = &**b
                                && let Some(d) = s.strip_suffix("__root")
                                && self.roots.contains(d)
                                && let Some(de) = self.def_expr(d)
                            {
                                changed = true;
                                return Expr::mul(vec![
                                    Expr::pow((**b).clone(), Rational::int(k % 2)),
                                    Expr::pow(self.prepare(de), Rational::int(k / 2)),
                                ]);
                            }
                        }
                        f
                    })
                    .collect();
                Expr::mul(fs)
            })
            .collect();
        (Expr::add(new_terms), changed)
    }

    /// Is `e` identically zero (symbolically)? Symbolica thread only.
    pub fn is_zero(&self, e: &Expr) -> Result<bool, SymError> {
        Ok(self.normal(e)?.is_zero())
    }

    /// A quick numerical test: false when `e` is clearly not zero at the sample points.
    pub fn numerically_zero(&self, e: &Expr) -> bool {
        let terms: Vec<&Expr> = e.terms().iter().collect();
        self.at_points(&terms).iter().all(|vals| {
            let scale: f64 = vals.iter().map(|v| v.abs()).sum();
            let v: f64 = vals.iter().sum();
            v.is_finite() && v.abs() <= 1e-9 * scale.max(1e-300)
        })
    }

    /// The value of each of `exprs` at every sample point, `[point][expr]`:
    /// lowered once into lagrangen-ir's DAG and run on its tape, one point
    /// after another (a symbol missing from a point is NaN, `pi` is π).
    pub fn at_points(&self, exprs: &[&Expr]) -> Vec<Vec<f64>> {
        let mut lowering = lagrangen_derive::lower::Lowering::plain(&[], &[]);
        let roots: Vec<lagrangen_ir::Id> = exprs.iter().map(|e| lowering.lower(e)).collect();
        let mut names: Vec<String> = Vec::new();
        for n in &lowering.dag.nodes {
            if let lagrangen_ir::Node::Var(s) = n
                && !names.contains(s)
            {
                names.push(s.clone());
            }
        }
        let mut tape = lagrangen_ir::Tape::new(&lowering.dag.nodes, |s| names.iter().position(|n| n == s).map(|i| lagrangen_ir::Slot::X(i as u32)));
        let plan = tape.plan(&roots).expect("every symbol has a slot");
        let constants = tape.constant_plan().expect("every symbol has a slot");
        let mut regs = vec![0.0; tape.registers()];
        tape.run(&constants, &[], &[], &[], &mut regs);
        self.points
            .iter()
            .map(|env| {
                let x: Vec<f64> = names.iter().map(|n| lookup(env, n)).collect();
                tape.run(&plan, &x, &[], &[], &mut regs);
                roots.iter().map(|&r| regs[r]).collect()
            })
            .collect()
    }

    /// Zero numerically and symbolically.
    pub fn zero(&self, e: &Expr) -> Result<bool, SymError> {
        if e.is_zero() {
            return Ok(true);
        }
        if !self.numerically_zero(e) {
            return Ok(false);
        }
        self.is_zero(e)
    }

    pub fn eval(&self, e: &Expr, env: &BTreeMap<String, f64>) -> f64 {
        e.eval(&|s| lookup(env, s))
    }

    /// The total derivative ∂e/∂q through the definitions
    /// ([`total_derivative`]), expanded. Symbolica thread only.
    pub fn dq(&self, e: &Expr, q: &str) -> Result<Expr, SymError> {
        sym::expand(&total_derivative(e, q, &self.defs)?)
    }

    /// The atoms for a relation fit between expressions using `syms`.
    pub fn atoms(&self, syms: &BTreeSet<String>) -> Vec<Expr> {
        let mut out = Vec::new();
        let mut seen = BTreeSet::new();
        let mut push = |e: Expr, out: &mut Vec<Expr>| {
            if seen.insert(e.clone()) {
                out.push(e);
            }
        };
        for s in syms {
            if s == "pi" {
                continue;
            }
            if self.coords.contains(s) {
                push(Expr::fun(Func::Sin, Expr::sym(s)), &mut out);
                push(Expr::fun(Func::Cos, Expr::sym(s)), &mut out);
            } else if self.roots.contains(s.as_str()) {
                push(Expr::pow(Expr::sym(s), Rational::HALF), &mut out);
            } else {
                push(Expr::sym(s), &mut out);
            }
        }
        // Root definitions of the coordinates that occur.
        for r in &self.roots {
            if let Some(d) = self.def_expr(r)
                && d.symbols().iter().any(|s| syms.contains(s))
            {
                push(Expr::pow(Expr::sym(r), Rational::HALF), &mut out);
            }
        }
        out
    }

    /// Fits `num/den` at the sample points as c·Π atom^e (see the module
    /// documentation); `None` when it is not a monomial. Numerical only.
    pub fn fit_monomial(&self, num: &Expr, den: &Expr) -> Option<Expr> {
        let mut syms = num.symbols();
        syms.extend(den.symbols());
        let atoms = self.atoms(&syms);
        let m = atoms.len();
        let mut rows = Vec::new();
        let mut ys = Vec::new();
        let mut signs = Vec::new();
        let mut avals = Vec::new();
        for env in &self.points {
            let n = self.eval(num, env);
            let d = self.eval(den, env);
            let f = n / d;
            if !f.is_finite() || f == 0.0 {
                return None;
            }
            let a: Vec<f64> = atoms.iter().map(|x| self.eval(x, env)).collect();
            if a.iter().any(|v| !v.is_finite() || *v == 0.0) {
                continue;
            }
            let mut row = vec![1.0];
            row.extend(a.iter().map(|v| v.abs().ln()));
            rows.push(row);
            ys.push(f.abs().ln());
            signs.push(f);
            avals.push(a);
        }
        if rows.len() < m + 8 {
            return None;
        }
        let x = DMatrix::from_fn(rows.len(), m + 1, |i, j| rows[i][j]);
        let y = DVector::from_vec(ys);
        let svd = x.svd(true, true);
        let sol = svd.solve(&y, 1e-12).ok()?;
        let exps: Vec<Rational> = (0..m)
            .map(|j| {
                let e = sol[j + 1];
                Rational::new((2.0 * e).round() as i64, 2)
            })
            .collect();
        if (0..m).any(|j| (sol[j + 1] - exps[j].to_f64()).abs() > 1e-4) {
            return None;
        }
        // The constant, with sign, must be the same at every point.
        let cs: Vec<f64> = signs
            .iter()
            .zip(&avals)
            .map(|(f, a)| f / a.iter().zip(&exps).map(|(v, e)| pow(*v, *e)).product::<f64>())
            .collect();
        let c0 = cs[0];
        if !c0.is_finite() || cs.iter().any(|c| ((c - c0) / c0).abs() > 1e-8) {
            return None;
        }
        let c = rationalize(c0)?;
        let mut fs = vec![Expr::rat(c)];
        for (a, e) in atoms.iter().zip(&exps) {
            if !e.is_zero() {
                fs.push(Expr::pow(a.clone(), *e));
            }
        }
        Some(Expr::mul(fs))
    }
}

/// `f^p` for a positive `f`, merging the exponent of a power of a symbol.
fn pow_positive(f: &Expr, p: Rational) -> Expr {
    match f {
        Expr::Pow(b, e) if matches!(**b, Expr::Sym(_)) => match e.checked_mul(p) {
            Some(q) => Expr::pow((**b).clone(), q),
            None => Expr::pow(f.clone(), p),
        },
        other => Expr::pow(other.clone(), p),
    }
}

fn pow(v: f64, e: Rational) -> f64 {
    if e.is_integer() { v.powi(e.num as i32) } else { v.powf(e.to_f64()) }
}

/// A rational with a small denominator equal to `x` to 1e-9 (relative).
pub fn rationalize(x: f64) -> Option<Rational> {
    for den in 1..=720i64 {
        let num = (x * den as f64).round();
        if num.abs() < 1e15 && ((num / den as f64) - x).abs() <= 1e-9 * x.abs().max(1e-300) {
            return Some(Rational::new(num as i64, den));
        }
    }
    None
}

/// Exponents of the key symbols in a monomial (a term of an expanded sum).
pub type Key = BTreeMap<String, i64>;

/// Splits an expanded monomial into its key (the powers of `keys` symbols).
pub fn key_of(t: &Expr, keys: &BTreeSet<String>) -> Key {
    let mut k = Key::new();
    for f in t.factors().to_vec() {
        match &f {
            Expr::Sym(s) if keys.contains(s.as_str()) => *k.entry(s.to_string()).or_insert(0) += 1,
            Expr::Pow(b, p) if p.is_integer() => {
                if let Expr::Sym(s) = &**b
                    && keys.contains(s.as_str())
                {
                    *k.entry(s.to_string()).or_insert(0) += p.num;
                }
            }
            _ => {}
        }
    }
    k.retain(|_, e| *e != 0);
    k
}

/// A key as an expression.
pub fn key_expr(k: &Key) -> Expr {
    Expr::mul(k.iter().map(|(s, e)| Expr::pow(Expr::sym(s), Rational::int(*e))).collect())
}

/// The quotient of two keys.
pub fn key_ratio(a: &Key, b: &Key) -> Key {
    let mut k = a.clone();
    for (s, e) in b {
        *k.entry(s.to_string()).or_insert(0) -= e;
    }
    k.retain(|_, e| *e != 0);
    k
}

/// `-e`.
pub fn neg(e: &Expr) -> Expr {
    Expr::mul(vec![Expr::num(-1), e.clone()])
}

/// `a - b`.
pub fn sub(a: &Expr, b: &Expr) -> Expr {
    Expr::add(vec![a.clone(), neg(b)])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Expr {
        sym::parse_expr(s).unwrap()
    }

    #[test]
    fn zero_test_and_relations() {
        let (zero, nonzero, fit) = sym::run(|| {
            let defs = vec![("b".to_string(), parse("l^2 - k^2*sin(t)^2"))];
            let nominal: BTreeMap<String, f64> = [("l".to_string(), 1.0), ("k".to_string(), 0.3)].into();
            let sp = Space::new(vec!["t".into()], defs, nominal, BTreeSet::new(), 7);
            let zero: Vec<bool> = [
                "cos(t)^2 + sin(t)^2 - 1",
                // l²cos²/(3b) = cos²/4·… : the identity behind the rod's inertia term.
                "k^2*cos(t)^2/4 + k^2*l^2*cos(t)^2/(12*b) + k^4*sin(t)^2*cos(t)^2/(4*b) - k^2*l^2*cos(t)^2/(3*b)",
                "b^(3/2)*b^(1/2) - (l^2 - k^2*sin(t)^2)^2",
                "sqrt(b/l^2) - b^(1/2)/l",
            ]
            .iter()
            .map(|s| sp.zero(&parse(s)).unwrap())
            .collect();
            let nonzero = sp.zero(&parse("cos(t)^2 - sin(t)^2")).unwrap();
            let fit = sp.fit_monomial(&parse("-2*k*cos(t)/b"), &parse("k*cos(t)^2/b^(1/2)"));
            (zero, nonzero, fit)
        })
        .unwrap();
        assert!(zero.iter().all(|z| *z), "{zero:?}");
        assert!(!nonzero);
        // −2 b^(-1/2) cos(t)^(-1)
        let fit = fit.expect("a monomial ratio");
        assert_eq!(fit.to_string(), parse("-2/(cos(t)*b^(1/2))").to_string());
    }
}
