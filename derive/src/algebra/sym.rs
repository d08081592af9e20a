//! The bridge to symbolica: parsing, conversion between [`Atom`] and
//! [`Expr`], and the single thread on which all symbolic work runs.
//!
//! Symbolica, unlicensed, runs restricted to one thread per user. All
//! symbolic work in lagrangen therefore runs on one dedicated symbolica thread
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

use crate::algebra::expr::{Expr, Func, Rational};

const NAMESPACE: &str = "lagrangen";

type Job = Box<dyn FnOnce() + Send>;

/// Why symbolic work could not run: the queue gave up or could not be
/// used, the symbolica thread could not start, or the work panicked (a bug in
/// lagrangen, reported with its message instead of a crash).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unavailable(pub String);

impl std::fmt::Display for Unavailable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Unavailable {}

/// The symbolica thread, started on first use after this process has taken
/// the per-user symbolica queue ([`crate::queue`]). Its stack is
/// [`crate::limits::SYMBOLICA_STACK_BYTES`]; the input bounds of
/// [`crate::limits`] keep every recursion far inside it.
fn symbolica_thread() -> Result<&'static Mutex<mpsc::Sender<Job>>, Unavailable> {
    static SYMBOLICA_THREAD: OnceLock<Result<Mutex<mpsc::Sender<Job>>, Unavailable>> = OnceLock::new();
    SYMBOLICA_THREAD
        .get_or_init(|| {
            crate::queue::acquire().map_err(|e| Unavailable(e.to_string()))?;
            let (tx, rx) = mpsc::channel::<Job>();
            std::thread::Builder::new()
                .name("symbolica".into())
                .stack_size(crate::limits::SYMBOLICA_STACK_BYTES)
                .spawn(move || {
                    for job in rx {
                        job();
                    }
                })
                .map_err(|e| Unavailable(format!("cannot start the symbolica thread: {e}")))?;
            Ok(Mutex::new(tx))
        })
        .as_ref()
        .map_err(Clone::clone)
}

thread_local! {
    static ON_SYMBOLICA_THREAD: RefCell<bool> = const { RefCell::new(false) };
}

/// Runs `f` on the symbolica thread and returns its result, after
/// waiting in the per-user queue on first use. Re-entrant: a call from the
/// symbolica thread itself runs directly. A panic in `f` comes back as
/// [`Unavailable`] with its message.
pub fn run<R: Send + 'static>(f: impl FnOnce() -> R + Send + 'static) -> Result<R, Unavailable> {
    spawn(f)?.wait()
}

/// What symbolica refused, or what lagrangen could not take from its
/// result (a number beyond 64-bit rationals, an infinite or undefined
/// result, an unsupported construct): the message says which.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct SymError(pub String);

impl From<SymError> for String {
    fn from(e: SymError) -> String {
        e.0
    }
}

/// Work sent to the symbolica thread by [`spawn`], its result not yet taken.
pub struct Pending<R>(Waiting<R>);

enum Waiting<R> {
    /// Run at once (the caller was the symbolica thread).
    Ready(R),
    Sent(mpsc::Receiver<std::thread::Result<R>>),
}

/// Sends `f` to the symbolica thread and returns at once, so that
/// the caller can do other (native) work meanwhile; [`Pending::wait`]
/// takes the result. From the symbolica thread itself, `f` runs at once.
pub fn spawn<R: Send + 'static>(f: impl FnOnce() -> R + Send + 'static) -> Result<Pending<R>, Unavailable> {
    if NATIVE_ONLY.with(|w| w.get()).is_some() {
        NATIVE_ONLY.with(|w| w.set(Some(true)));
        return Err(Unavailable("symbolic work was asked for on a native-only helper thread".into()));
    }
    if on_symbolica_thread() {
        return Ok(Pending(Waiting::Ready(f())));
    }
    let (tx, rx) = mpsc::channel();
    let job: Job = Box::new(move || {
        ON_SYMBOLICA_THREAD.with(|b| *b.borrow_mut() = true);
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
        let _ = tx.send(r);
    });
    symbolica_thread()?.lock().unwrap_or_else(|e| e.into_inner()).send(job).map_err(|_| stopped())?;
    Ok(Pending(Waiting::Sent(rx)))
}

fn stopped() -> Unavailable {
    Unavailable("the symbolica thread stopped".into())
}

impl<R> Pending<R> {
    /// Waits for the result. A panic in the work comes back as
    /// [`Unavailable`] with its message.
    pub fn wait(self) -> Result<R, Unavailable> {
        let rx = match self.0 {
            Waiting::Ready(r) => return Ok(r),
            Waiting::Sent(rx) => rx,
        };
        match rx.recv().map_err(|_| stopped())? {
            Ok(r) => Ok(r),
            Err(p) => {
                let msg = p.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| p.downcast_ref::<String>().cloned()).unwrap_or_default();
                Err(Unavailable(format!("internal error in the derivation (a bug in lagrangen; please report it with the model file): {msg}")))
            }
        }
    }
}

thread_local! {
    /// On a thread inside [`native_only`]: whether anything asked for the
    /// symbolica thread since it began.
    static NATIVE_ONLY: std::cell::Cell<Option<bool>> = const { std::cell::Cell::new(None) };
}

/// Runs `f` on this thread with symbolica refused: every function of this
/// module that would call symbolica ([`run`], [`spawn`] and all that go
/// through them) fails at once, instead of sending work to the symbolica
/// thread. Returns `f`'s result and whether anything asked for symbolica;
/// if so, the result is not to be used (a caller may have turned the
/// failure into a fallback value). Helper threads of the derivation run
/// their work inside this, so that they never call symbolica, and never
/// wait for an symbolica thread that is waiting for them. (A panic in `f`
/// leaves the thread native-only; the helpers end with it.)
pub fn native_only<R>(f: impl FnOnce() -> R) -> (R, bool) {
    let outer = NATIVE_ONLY.with(|w| w.replace(Some(false)));
    let r = f();
    let asked = NATIVE_ONLY.with(|w| w.replace(outer)) == Some(true);
    if asked && outer.is_some() {
        NATIVE_ONLY.with(|w| w.set(Some(true)));
    }
    (r, asked)
}

/// Whether this thread is inside [`native_only`].
pub fn is_native_only() -> bool {
    NATIVE_ONLY.with(|w| w.get()).is_some()
}

/// Whether this is the symbolica thread.
fn on_symbolica_thread() -> bool {
    ON_SYMBOLICA_THREAD.with(|b| *b.borrow())
}

/// Runs `f`, which calls symbolica, on the symbolica thread: directly if this
/// is it, else as a job there ([`run`]). Every public function of this
/// module that calls symbolica goes through here or [`run`], so no other
/// thread ever calls symbolica, from wherever this module is called.
fn on_symbolica_thread_do<R: Send + 'static>(f: impl FnOnce() -> Result<R, String> + Send + 'static) -> Result<R, String> {
    run(f).map_err(|e| e.0)?
}

thread_local! {
    static SYMBOLS: RefCell<HashMap<String, Symbol>> = RefCell::new(HashMap::new());
    static FUNCS: RefCell<Option<Vec<(Func, Symbol)>>> = const { RefCell::new(None) };
}

/// The symbolica symbol of a lagrangen name (symbolica thread only).
fn symbol(name: &str) -> Symbol {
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
                    let a = Atom::parse(format!("{}(z)", f.name()), NAMESPACE, ParseSettings::default())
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

/// Rewrites decimal literals (`0.04`, `1e13`, `2.5e-3`) as exact rationals
/// (`(4/100)`, `(10000000000000)`, `(25/10000)`): their digits times or over
/// a power of ten, so that the algebra stays exact. A number begins at a
/// digit that no letter, digit or `_` precedes (`x1e5` is a name) and is
/// read by [`lagrangen_syntax::scan`]. [`crate::limits::check_text`] has
/// bounded their digits and refused malformed numbers first.
fn exact_decimals(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len() + 8);
    let mut copied = 0;
    let mut i = 0;
    while i < b.len() {
        let after_name = i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
        let scanned =
            if b[i].is_ascii_digit() && !after_name { lagrangen_syntax::scan(text, i, lagrangen_syntax::Notation::CODE) } else { None };
        let lit = match scanned {
            Some(Ok(lit)) => lit,
            Some(Err(malformed)) => {
                i = malformed.span.end;
                continue;
            }
            None => {
                i += 1;
                continue;
            }
        };
        // A point with no digit after it (`5.`, `5.e3`) is left as written,
        // for symbolica to refuse as a floating-point number.
        if lit.fraction.is_some_and(|f| f.is_empty()) {
            i = lit.integer.end;
            continue;
        }
        let Some(scale) = lit.scale() else {
            i = lit.span.end;
            continue;
        };
        out.push_str(&text[copied..i]);
        let digits = lit.digits(text);
        let scale = scale.clamp(-64, 64);
        let zeros = "0".repeat(scale.unsigned_abs() as usize);
        if scale > 0 {
            out.push_str(&format!("({digits}{zeros})"));
        } else if scale < 0 {
            out.push_str(&format!("({digits}/1{zeros})"));
        } else {
            out.push_str(&digits);
        }
        i = lit.span.end;
        copied = i;
    }
    out.push_str(&text[copied..]);
    out
}

// The body of `parse_expr`, its errors as text.
fn parse_expr_impl(text: &str) -> Result<Expr, String> {
    if text.trim().is_empty() {
        return Err("empty expression".into());
    }
    if text.contains("**") {
        return Err("use `^` for powers, not `**`".into());
    }
    crate::limits::check_text(text).map_err(|e| e.to_string())?;
    let prepared = exact_decimals(text);
    run(move || {
        let atom = Atom::parse(&prepared, NAMESPACE, ParseSettings::default())
            .map_err(|e| format!("cannot parse: {}", e.lines().next().unwrap_or("")))?;
        crate::algebra::expr::take_overflow();
        let e = to_expr(atom.as_view())?;
        if crate::algebra::expr::take_overflow() {
            return Err("its numbers multiply out beyond the 64-bit rationals of lagrangen's expressions (about 9.2e18); \
                        write large or small constants as parameters, or use other units"
                .to_string());
        }
        Ok(e)
    })
    .map_err(|e| e.0)?
}

/// Parses a model expression with symbolica's parser into an [`Expr`].
///
/// # Errors
/// What symbolica refused ([`SymError`]).
pub fn parse_expr(text: &str) -> Result<Expr, SymError> {
    parse_expr_impl(text).map_err(SymError)
}

/// The error for a number beyond lagrangen's 64-bit rationals; `text` is
/// the number as symbolica prints it.
fn too_large(text: &str) -> String {
    format!(
        "exact arithmetic reached a number of about {} digits, beyond the 64-bit rationals of lagrangen's expressions \
         (about 9.2e18); the numbers of this model multiply out too far: use fewer digits in decimals, write large or \
         small constants as parameters, or use other units",
        text.trim_start_matches('-').split('/').map(str::len).max().unwrap_or(0)
    )
}

/// An exact rational from symbolica's number, checked: numbers beyond
/// 64 bits and non-finite results are errors that say what they are.
fn rational_of(n: CoefficientView<'_>, atom: AtomView<'_>) -> Result<Rational, String> {
    match n {
        CoefficientView::Natural(num, den, inum, _) => {
            if inum != 0 {
                return Err("complex numbers are not supported".into());
            }
            Rational::checked_new(i128::from(num), i128::from(den)).ok_or_else(|| too_large(&atom.to_string()))
        }
        CoefficientView::Large(..) => {
            // Beyond 64 bits in symbolica; it may still reduce to 64.
            let text = atom.to_string();
            let (num, den) = text.split_once('/').unwrap_or((&text, "1"));
            match (num.trim().parse::<i128>(), den.trim().parse::<i128>()) {
                (Ok(a), Ok(b)) if b != 0 => Rational::checked_new(a, b).ok_or_else(|| too_large(&text)),
                _ => Err(too_large(&text)),
            }
        }
        other => {
            // Symbolica's non-finite results, named for what they are.
            let dbg = format!("{other:?}");
            Err(if dbg.starts_with("Infinity") {
                "the expression is infinite when evaluated exactly: it divides by zero, or reaches a pole of `tan`, once simplified".to_string()
            } else if dbg.starts_with("Indeterminate") {
                "the expression is undefined: it simplifies to 0/0 or an equivalent".to_string()
            } else if dbg.starts_with("Float") {
                "floating-point numbers are not supported here; write exact decimals such as 0.04 or 4e-2".to_string()
            } else {
                "unsupported kind of number (expressions use exact rationals)".to_string()
            })
        }
    }
}

/// Converts a symbolica atom into an [`Expr`], checking that it uses only
/// the supported constructs.
fn to_expr(a: AtomView<'_>) -> Result<Expr, String> {
    debug_assert!(on_symbolica_thread(), "symbolica called off its symbolica thread");
    Ok(match a {
        AtomView::Num(n) => Expr::rat(rational_of(n.get_coeff_view(), a)?),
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
            let p = rational_of(n.get_coeff_view(), e)?;
            if p.num.unsigned_abs() > crate::limits::MAX_EXPONENT.unsigned_abs() || p.den > crate::limits::MAX_EXPONENT {
                return Err(format!(
                    "the exponent {p} in `{a}` is out of range: lagrangen accepts exponents p with |p| ≤ {} and a denominator ≤ {}",
                    crate::limits::MAX_EXPONENT,
                    crate::limits::MAX_EXPONENT
                ));
            }
            Expr::pow(to_expr(b)?, p)
        }
        AtomView::Mul(m) => Expr::mul(m.iter().map(to_expr).collect::<Result<_, _>>()?),
        AtomView::Add(s) => Expr::add(s.iter().map(to_expr).collect::<Result<_, _>>()?),
    })
}

/// Converts an [`Expr`] into a symbolica atom (symbolica thread only).
fn to_atom(e: &Expr) -> Atom {
    debug_assert!(on_symbolica_thread(), "symbolica called off its symbolica thread");
    match e {
        Expr::Num(r) => number(*r),
        Expr::Sym(s) if s == "pi" => Atom::parse("pi", NAMESPACE, ParseSettings::default()).expect("pi"),
        Expr::Sym(s) => Atom::var(symbol(s)),
        // Balanced: each `+` or `*` normalizes its result, so folding left
        // would cost O(n²) for an n-term sum; halving costs O(n log n).
        Expr::Add(v) => balanced(v, &|a, b| a + b),
        Expr::Mul(v) => balanced(v, &|a, b| a * b),
        Expr::Pow(b, p) => to_atom(b).pow(number(*p)),
        Expr::Fun(Func::Exp, a) => euler().pow(to_atom(a)),
        Expr::Fun(f, a) => FunctionBuilder::new(builtin(*f)).add_arg(to_atom(a)).finish(),
    }
}

/// A rational as a symbolica number, exactly (both parts are 64-bit).
fn number(r: Rational) -> Atom {
    Atom::num((r.num, r.den))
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

// The body of `derivative`, its errors as text.
fn derivative_impl(e: &Expr, x: &str) -> Result<Expr, String> {
    let (e, x) = (e.clone(), x.to_owned());
    on_symbolica_thread_do(move || {
        let d = to_atom(&e).derivative(symbol(&x));
        to_expr(d.as_view())
    })
}

/// ∂e/∂x by symbolica, as it returns it (not expanded).
///
/// # Errors
/// What symbolica refused ([`SymError`]).
pub fn derivative(e: &Expr, x: &str) -> Result<Expr, SymError> {
    derivative_impl(e, x).map_err(SymError)
}

// The body of `derivatives_expanded`, its errors as text.
fn derivatives_expanded_impl(e: &Expr, xs: &[&str]) -> Result<(Vec<Expr>, f64), String> {
    let e = e.clone();
    let xs: Vec<String> = xs.iter().map(|x| x.to_string()).collect();
    on_symbolica_thread_do(move || {
        let a = to_atom(&e);
        let mut expand_secs = 0.0;
        let mut out = Vec::with_capacity(xs.len());
        for x in &xs {
            let d = a.derivative(symbol(x));
            let t = std::time::Instant::now();
            let d = d.expand();
            expand_secs += t.elapsed().as_secs_f64();
            out.push(to_expr(d.as_view())?);
        }
        Ok((out, expand_secs))
    })
}

/// ∂e/∂x for each x in `xs`, each expanded, converting `e` once; also the
/// seconds spent expanding (the rest is differentiation and conversion).
///
/// # Errors
/// What symbolica refused ([`SymError`]).
pub fn derivatives_expanded(e: &Expr, xs: &[&str]) -> Result<(Vec<Expr>, f64), SymError> {
    derivatives_expanded_impl(e, xs).map_err(SymError)
}

// The body of `expand`, its errors as text.
fn expand_impl(e: &Expr) -> Result<Expr, String> {
    let e = e.clone();
    on_symbolica_thread_do(move || to_expr(to_atom(&e).expand().as_view()))
}

/// Expands products and integer powers of sums (symbolica's `expand`).
///
/// # Errors
/// What symbolica refused ([`SymError`]).
pub fn expand(e: &Expr) -> Result<Expr, SymError> {
    expand_impl(e).map_err(SymError)
}

// The body of `cancel`, its errors as text.
fn cancel_impl(e: &Expr) -> Result<Expr, String> {
    let e = e.clone();
    on_symbolica_thread_do(move || to_expr(to_atom(&e).together().cancel().as_view()))
}

/// Puts a rational expression over a common denominator and cancels
/// (symbolica's `together` and `cancel`).
///
/// # Errors
/// What symbolica refused ([`SymError`]).
pub fn cancel(e: &Expr) -> Result<Expr, SymError> {
    cancel_impl(e).map_err(SymError)
}

/// Symbolica's own printed form (for diagnostics).
pub fn symbolica_string(e: &Expr) -> String {
    let e = e.clone();
    on_symbolica_thread_do(move || Ok(to_atom(&e).to_string())).unwrap_or_else(|err| format!("(symbolica's form unavailable: {err})"))
}

// The body of `evaluate`, its errors as text.
fn evaluate_impl(e: &Expr, values: &std::collections::BTreeMap<String, f64>) -> Result<f64, String> {
    Ok(evaluate_batch(std::slice::from_ref(e), std::slice::from_ref(values))?[0][0])
}

/// Evaluates an expression numerically with symbolica's own evaluator
/// (`AtomCore::evaluate`), for checking generated code against the CAS.
/// `values` gives every symbol (π is built in).
///
/// # Errors
/// What symbolica refused ([`SymError`]).
pub fn evaluate(e: &Expr, values: &std::collections::BTreeMap<String, f64>) -> Result<f64, SymError> {
    evaluate_impl(e, values).map_err(SymError)
}

// The body of `evaluate_batch`, its errors as text.
fn evaluate_batch_impl(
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
    .map_err(|e| e.0)?
}

/// Evaluates several expressions at several points with symbolica's
/// evaluator, converting each expression once: `out[point][expr]`.
///
/// # Errors
/// What symbolica refused ([`SymError`]).
pub fn evaluate_batch(
    exprs: &[Expr],
    points: &[std::collections::BTreeMap<String, f64>],
) -> Result<Vec<Vec<f64>>, SymError> {
    evaluate_batch_impl(exprs, points).map_err(SymError)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimals_become_rationals() {
        assert_eq!(exact_decimals("0.04*x + 12.5"), "(004/100)*x + (125/10)");
        assert_eq!(exact_decimals("m2.5"), "m2.5");
        assert_eq!(exact_decimals("1e13*m + 2.5e-3 + 7E+2"), "(10000000000000)*m + (25/10000) + (700)");
        assert_eq!(exact_decimals("x1e5 + 2exp(y)"), "x1e5 + 2exp(y)");
    }

    #[test]
    fn rationals_at_the_ends_of_64_bits_cross_the_seam_exactly() {
        // Numerators and denominators at i64's ends, both signs: into
        // symbolica and back.
        for (n, d) in [(i64::MAX, 3), (i64::MIN, 1), (i64::MAX, i64::MAX - 2), (-1, 10i64.pow(18)), (i64::MIN + 1, i64::MAX)] {
            let r = Rational::new(n, d);
            let e = Expr::mul(vec![Expr::rat(r), Expr::sym("x")]);
            let back = run({
                let e = e.clone();
                move || to_expr(to_atom(&e).as_view()).unwrap()
            })
            .unwrap();
            assert_eq!(back, e, "{n}/{d}");
        }
        // A product beyond 64 bits that cancels back: 10²⁰·x − 10²⁰·x + 2·x = 2·x.
        assert_eq!(parse_expr("10000000000*10000000000*x - 100000000*1000000000000*x + 2*x").unwrap(), parse_expr("2*x").unwrap());
        // Beyond 64 bits: an error that says so.
        let err = parse_expr("10000000000*10000000000*x").unwrap_err();
        assert!(err.0.contains("64-bit"), "{err}");
    }

    #[test]
    fn parse_round_trip() {
        let e = parse_expr("l2*cos(theta) + sqrt(l3^2 - l2^2*sin(theta)^2)").unwrap();
        assert!(e.to_string().contains("sqrt("));
        let back = run({
            let e = e.clone();
            move || to_expr(to_atom(&e).as_view()).unwrap()
        })
        .unwrap();
        assert_eq!(e, back);
        assert!(parse_expr("x + (").is_err());
        assert!(parse_expr("foo(x)").is_err());
    }

    /// Every public entry point runs symbolica on the symbolica thread only,
    /// whichever thread calls it: `to_atom` and `to_expr`, which every use
    /// of symbolica passes through, assert it (in debug builds, as tests
    /// run), and these calls come from threads that are not the symbolica thread.
    #[test]
    fn every_entry_point_runs_symbolica_on_the_symbolica_thread_only() {
        let calls = std::thread::spawn(|| {
            assert!(!on_symbolica_thread());
            let e = parse_expr("(a + b)^2/(a + b) + sin(a)").unwrap();
            let c = cancel(&e).unwrap();
            assert_eq!(cancel(&Expr::add(vec![c.clone(), Expr::mul(vec![Expr::num(-1), e.clone()])])), Ok(Expr::zero()));
            assert!(expand(&e).is_ok());
            assert_eq!(derivative(&e, "b").unwrap(), derivatives_expanded(&e, &["b"]).unwrap().0[0]);
            assert!(symbolica_string(&e).contains("sin"));
            let at = std::collections::BTreeMap::from([("a".to_string(), 0.5), ("b".to_string(), 2.0)]);
            assert!((evaluate(&e, &at).unwrap() - (2.5 + 0.5f64.sin())).abs() < 1e-12);
        });
        let other = std::thread::spawn(|| cancel(&parse_expr("x^2/x").unwrap()).unwrap());
        calls.join().unwrap();
        assert_eq!(other.join().unwrap(), parse_expr("x").unwrap());
    }
}
