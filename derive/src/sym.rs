//! The bridge to symbolica: parsing, conversion between [`Atom`] and
//! [`Expr`], and the single thread on which all symbolic work runs.
//!
//! Symbolica, unlicensed, runs restricted to one thread per user. All
//! symbolic work in lagrangen therefore runs on one dedicated engine thread
//! ([`run`]); callers on any thread send it a closure and wait. Atoms never
//! leave that thread: what comes back is [`Expr`], which is `Send`.
//!
//! Symbols live in the `lagrangen` namespace, so user names cannot collide
//! with symbolica's own.

use std::cell::RefCell;
use std::collections::HashMap;
use std::sync::mpsc;
use std::sync::{Mutex, OnceLock};

use symbolica::atom::{Atom, AtomCore, AtomView, FunctionBuilder, Symbol};
use symbolica::coefficient::CoefficientView;
use symbolica::parser::ParseSettings;

use crate::expr::{Expr, Func, Rational};

const NAMESPACE: &str = "lagrangen";

type Job = Box<dyn FnOnce() + Send>;

fn engine() -> &'static Mutex<mpsc::Sender<Job>> {
    static ENGINE: OnceLock<Mutex<mpsc::Sender<Job>>> = OnceLock::new();
    ENGINE.get_or_init(|| {
        let (tx, rx) = mpsc::channel::<Job>();
        std::thread::Builder::new()
            .name("symbolica-engine".into())
            .spawn(move || {
                for job in rx {
                    job();
                }
            })
            .expect("cannot start the symbolic engine thread");
        Mutex::new(tx)
    })
}

thread_local! {
    static ON_ENGINE: RefCell<bool> = const { RefCell::new(false) };
}

/// Runs `f` on the symbolic engine thread and returns its result.
/// Re-entrant: a call from the engine thread itself runs directly.
pub fn run<R: Send + 'static>(f: impl FnOnce() -> R + Send + 'static) -> R {
    if ON_ENGINE.with(|b| *b.borrow()) {
        return f();
    }
    let (tx, rx) = mpsc::channel();
    let job: Job = Box::new(move || {
        ON_ENGINE.with(|b| *b.borrow_mut() = true);
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
        let _ = tx.send(r);
    });
    engine().lock().unwrap_or_else(|e| e.into_inner()).send(job).expect("symbolic engine stopped");
    match rx.recv().expect("symbolic engine stopped") {
        Ok(r) => r,
        Err(p) => std::panic::resume_unwind(p),
    }
}

thread_local! {
    static SYMBOLS: RefCell<HashMap<String, Symbol>> = RefCell::new(HashMap::new());
    static FUNCS: RefCell<Option<Vec<(Func, Symbol)>>> = const { RefCell::new(None) };
}

/// The symbolica symbol of a lagrangen name (engine thread only).
pub fn symbol(name: &str) -> Symbol {
    SYMBOLS.with(|m| {
        if let Some(s) = m.borrow().get(name) {
            return *s;
        }
        let full = format!("{NAMESPACE}::{name}");
        let s = symbolica::symbol!(&full);
        m.borrow_mut().insert(name.to_owned(), s);
        s
    })
}

fn builtin(f: Func) -> Symbol {
    FUNCS.with(|cell| {
        let mut cell = cell.borrow_mut();
        let table = cell.get_or_insert_with(|| {
            [Func::Sin, Func::Cos, Func::Tan, Func::Asin, Func::Acos, Func::Atan, Func::Log]
                .into_iter()
                .map(|f| {
                    let a = Atom::parse(&format!("{}(z)", f.name()), NAMESPACE, ParseSettings::default())
                        .expect("builtin function parses");
                    let AtomView::Fun(v) = a.as_view() else { unreachable!("builtin is a function") };
                    (f, v.get_symbol())
                })
                .collect()
        });
        table.iter().find(|(g, _)| *g == f).map(|(_, s)| *s).expect("builtin function")
    })
}

/// Euler's number as symbolica spells it (the base of `exp(z)`).
fn euler() -> Atom {
    let e = Atom::parse("exp(z)", NAMESPACE, ParseSettings::default()).expect("exp parses");
    match e.as_view() {
        AtomView::Pow(p) => p.get_base_exp().0.to_owned(),
        _ => unreachable!("exp(z) is a power of e"),
    }
}

/// Rewrites decimal literals (`0.04`) as exact rationals (`(4/100)`), so that
/// the algebra stays exact.
fn exact_decimals(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len() + 8);
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let prev_ident = i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
        if c.is_ascii_digit() && !prev_ident {
            let start = i;
            while i < b.len() && b[i].is_ascii_digit() {
                i += 1;
            }
            if i + 1 < b.len() && b[i] == b'.' && b[i + 1].is_ascii_digit() {
                let int = &text[start..i];
                i += 1;
                let fs = i;
                while i < b.len() && b[i].is_ascii_digit() {
                    i += 1;
                }
                let frac = &text[fs..i];
                out.push_str(&format!("({int}{frac}/1{})", "0".repeat(frac.len())));
            } else {
                out.push_str(&text[start..i]);
            }
            continue;
        }
        out.push(c as char);
        i += 1;
    }
    out
}

/// Parses a model expression with symbolica's parser into an [`Expr`].
pub fn parse_expr(text: &str) -> Result<Expr, String> {
    if text.trim().is_empty() {
        return Err("empty expression".into());
    }
    if let Some(c) = text.chars().find(|c| !(c.is_ascii_alphanumeric() || " \t+-*/^()._,".contains(*c))) {
        return Err(format!("unexpected character `{c}` (expressions use + - * / ^, parentheses, numbers, names and functions)"));
    }
    if text.contains("**") {
        return Err("use `^` for powers, not `**`".into());
    }
    let prepared = exact_decimals(text);
    run(move || {
        let atom = Atom::parse(&prepared, NAMESPACE, ParseSettings::default())
            .map_err(|e| format!("cannot parse: {}", e.lines().next().unwrap_or("")))?;
        to_expr(atom.as_view())
    })
}

fn rational_of(n: CoefficientView<'_>) -> Result<Rational, String> {
    match n {
        CoefficientView::Natural(num, den, inum, _) => {
            if inum != 0 {
                return Err("complex numbers are not supported".into());
            }
            Ok(Rational::new(num as i128, den as i128))
        }
        other => Err(format!("unsupported number {other:?} (use exact rationals, not floats)")),
    }
}

/// Converts a symbolica atom into an [`Expr`], checking that it uses only
/// the supported constructs.
pub fn to_expr(a: AtomView<'_>) -> Result<Expr, String> {
    Ok(match a {
        AtomView::Num(n) => Expr::rat(rational_of(n.get_coeff_view()).map_err(|e| {
            if matches!(n.get_coeff_view(), CoefficientView::Large(..)) {
                let digits = a.to_string().len();
                format!(
                    "exact arithmetic reached a number of about {digits} digits, beyond the 128-bit rationals of lagrangen's expressions: \
                     a decimal literal with many digits (such as 0.000123456789123) multiplies out in products and powers; \
                     use fewer digits, or make the number a named parameter"
                )
            } else {
                e
            }
        })?),
        AtomView::Var(v) => {
            let s = v.get_symbol();
            let name = s.get_stripped_name();
            if s.get_name() == NAMESPACE.to_owned() + "::" + name {
                Expr::sym(name)
            } else if name == "𝜋" {
                Expr::sym("pi")
            } else {
                return Err(format!("unsupported constant `{name}`"));
            }
        }
        AtomView::Fun(f) => {
            let fsym = f.get_symbol();
            let name = fsym.get_stripped_name();
            let args: Vec<_> = f.iter().collect();
            if args.len() != 1 {
                return Err(format!("function `{name}` takes one argument, {} given", args.len()));
            }
            let arg = to_expr(args[0])?;
            match name {
                "sec" => Expr::pow(Expr::fun(Func::Cos, arg), Rational::int(-1)),
                "sqrt" => Expr::pow(arg, Rational::HALF),
                _ => match Func::from_name(name) {
                    Some(func) if name != "arcsin" && name != "arccos" && name != "arctan" => Expr::fun(func, arg),
                    _ => return Err(format!("unknown function `{name}` (supported: sin, cos, tan, asin, acos, atan, exp, log, sqrt)")),
                },
            }
        }
        AtomView::Pow(p) => {
            let (b, e) = p.get_base_exp();
            if let AtomView::Var(v) = b
                && v.get_symbol().get_stripped_name() == "𝑒"
            {
                return Ok(Expr::fun(Func::Exp, to_expr(e)?));
            }
            let AtomView::Num(n) = e else {
                return Err(format!("only numeric exponents are supported, found `{e}`"));
            };
            Expr::pow(to_expr(b)?, rational_of(n.get_coeff_view())?)
        }
        AtomView::Mul(m) => Expr::mul(m.iter().map(to_expr).collect::<Result<_, _>>()?),
        AtomView::Add(s) => Expr::add(s.iter().map(to_expr).collect::<Result<_, _>>()?),
    })
}

/// Converts an [`Expr`] into a symbolica atom (engine thread only).
pub fn to_atom(e: &Expr) -> Atom {
    match e {
        Expr::Num(r) => Atom::num((r.num as i64, r.den as i64)),
        Expr::Sym(s) if s == "pi" => Atom::parse("pi", NAMESPACE, ParseSettings::default()).expect("pi"),
        Expr::Sym(s) => Atom::var(symbol(s)),
        // Balanced: each `+` or `*` normalizes its result, so folding left
        // would cost O(n²) for an n-term sum; halving costs O(n log n).
        Expr::Add(v) => balanced(v, &|a, b| a + b),
        Expr::Mul(v) => balanced(v, &|a, b| a * b),
        Expr::Pow(b, p) => to_atom(b).pow(&Atom::num((p.num as i64, p.den as i64))),
        Expr::Fun(Func::Exp, a) => euler().pow(&to_atom(a)),
        Expr::Fun(f, a) => FunctionBuilder::new(builtin(*f)).add_arg(&to_atom(a)).finish(),
    }
}

fn balanced(v: &[Expr], op: &dyn Fn(Atom, Atom) -> Atom) -> Atom {
    match v {
        [] => unreachable!("canonical sums and products have at least two members"),
        [x] => to_atom(x),
        _ => {
            let (l, r) = v.split_at(v.len() / 2);
            op(balanced(l, op), balanced(r, op))
        }
    }
}

/// ∂e/∂x by symbolica, as it returns it (not expanded).
pub fn derivative(e: &Expr, x: &str) -> Result<Expr, String> {
    let a = to_atom(e);
    let d = a.derivative(symbol(x));
    to_expr(d.as_view())
}

/// ∂e/∂x for each x in `xs`, each expanded, converting `e` once; also the
/// seconds spent expanding (the rest is differentiation and conversion).
pub fn derivatives_expanded(e: &Expr, xs: &[&str]) -> Result<(Vec<Expr>, f64), String> {
    let a = to_atom(e);
    let mut expand_secs = 0.0;
    let mut out = Vec::with_capacity(xs.len());
    for x in xs {
        let d = a.derivative(symbol(x));
        let t = std::time::Instant::now();
        let d = d.expand();
        expand_secs += t.elapsed().as_secs_f64();
        out.push(to_expr(d.as_view())?);
    }
    Ok((out, expand_secs))
}

/// Expands products and integer powers of sums (symbolica's `expand`).
pub fn expand(e: &Expr) -> Result<Expr, String> {
    let a = to_atom(e).expand();
    to_expr(a.as_view())
}

/// Puts a rational expression over a common denominator and cancels
/// (symbolica's `together` and `cancel`).
pub fn cancel(e: &Expr) -> Result<Expr, String> {
    let a = to_atom(e).together().cancel();
    to_expr(a.as_view())
}

/// Symbolica's own printed form (for diagnostics).
pub fn symbolica_string(e: &Expr) -> String {
    to_atom(e).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimals_become_rationals() {
        assert_eq!(exact_decimals("0.04*x + 12.5"), "(004/100)*x + (125/10)");
        assert_eq!(exact_decimals("m2.5"), "m2.5");
    }

    #[test]
    fn parse_round_trip() {
        let e = parse_expr("l2*cos(theta) + sqrt(l3^2 - l2^2*sin(theta)^2)").unwrap();
        assert!(e.to_string().contains("sqrt("));
        let back = run({
            let e = e.clone();
            move || to_expr(to_atom(&e).as_view()).unwrap()
        });
        assert_eq!(e, back);
        assert!(parse_expr("x + (").is_err());
        assert!(parse_expr("foo(x)").is_err());
    }
}

/// Evaluates an expression numerically with symbolica's own evaluator
/// (`AtomCore::evaluate`), for checking generated code against the CAS.
/// `values` gives every symbol (π is built in).
pub fn evaluate(e: &Expr, values: &std::collections::BTreeMap<String, f64>) -> Result<f64, String> {
    Ok(evaluate_batch(std::slice::from_ref(e), std::slice::from_ref(values))?[0][0])
}

/// Evaluates several expressions at several points with symbolica's
/// evaluator, converting each expression once: `out[point][expr]`.
pub fn evaluate_batch(
    exprs: &[Expr],
    points: &[std::collections::BTreeMap<String, f64>],
) -> Result<Vec<Vec<f64>>, String> {
    let exprs = exprs.to_vec();
    let points = points.to_vec();
    run(move || {
        let atoms: Vec<Atom> = exprs.iter().map(to_atom).collect();
        let mut names: Vec<String> = exprs.iter().flat_map(|e| e.symbols()).filter(|s| s != "pi").collect();
        names.sort();
        names.dedup();
        let keys: Vec<Atom> = names.iter().map(|s| Atom::var(symbol(s))).collect();
        let mut out = Vec::with_capacity(points.len());
        for p in &points {
            let mut map: HashMap<Atom, f64> = HashMap::new();
            for (k, n) in keys.iter().zip(&names) {
                let v = p.get(n).ok_or_else(|| format!("no value for `{n}`"))?;
                map.insert(k.clone(), *v);
            }
            let row = atoms
                .iter()
                .zip(&exprs)
                .map(|(a, e)| a.evaluate(&map).map_err(|err| format!("symbolica cannot evaluate `{e}`: {err:?}")))
                .collect::<Result<Vec<f64>, String>>()?;
            out.push(row);
        }
        Ok(out)
    })
}
