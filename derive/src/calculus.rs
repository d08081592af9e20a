//! The calculus of a derivation: total derivatives through definitions,
//! simplification to canonical expanded forms, and the recognition of
//! definitions under radicals, all within the limits of [`crate::limits`].
//!
//! `Ctx` holds the coordinates and the definitions with their gradients.
//! A definition d (such as β) stays a symbol; ∂e/∂q_k goes through it by
//! the chain rule, ∂e/∂q_k + Σ_d ∂e/∂d · ∂d/∂q_k. Derivatives
//! ([`crate::algebra::diff`]) and polynomial work ([`crate::algebra::poly`])
//! are native; what they decline goes to symbolica ([`crate::algebra::sym`]).
//!
//! # Definitions under radicals
//!
//! A power `(base)^e` whose base is a constant multiple of a definition's
//! expression, `base = c·d(q)` with `c > 0` free of the coordinates, is
//! rewritten `c^e · d^e` (`recognize_definitions`). This turns the
//! `(1 − l2²·sin²θ/l3²)^(−1/2)` of an `asin` derivative into
//! `l3·β^(−1/2)`. The candidate is found numerically and then proved:
//! natively when both are polynomials with a monomial quotient
//! ([`crate::algebra::poly::constant_multiple`]), else by symbolica's
//! `cancel`. Exact values of sin and cos at rational multiples
//! of π ([`crate::algebra::trig::fold_trig`]) are folded in the result.

use std::collections::BTreeMap;

use crate::algebra::expr::{Expr, Rational, inline_definitions, lookup};
use crate::algebra::sym;
use crate::algebra::trig::{fold_trig, fold_trig_changed};
use crate::error::{ErrorKind, ModelError, Result};
use crate::helper_thread::HelperThread;
use crate::model::Model;

/// The helper thread of [`Ctx::rows`]. Its stack is the symbolica thread's
/// ([`crate::limits::SYMBOLICA_STACK_BYTES`]): it derives the same expressions.
static ROWS_THREAD: HelperThread = HelperThread::new("lagrangen-rows", crate::limits::SYMBOLICA_STACK_BYTES);

fn unsupported(model: &Model, key: &str, msg: String) -> ModelError {
    ModelError::new(ErrorKind::Unsupported, &model.file, key, None, msg)
}

/// The symbolic context: coordinates and definition gradients.
pub(crate) struct Ctx<'a> {
    pub model: &'a Model,
    /// Seconds spent in [`Ctx::simplify`] (the rest of the derivation is `derive`).
    pub simplify_time: std::cell::Cell<f64>,
    pub q: Vec<String>,
    pub defs: Vec<(String, Expr)>,
    /// `[def][k]`.
    pub def_grad: Vec<Vec<Expr>>,
    /// Radicands already matched against the definitions, with what they
    /// were matched with (see [`recognize_definitions`]).
    pub def_matches: std::cell::RefCell<DefinitionMatches>,
    /// What is being derived, for errors: a TOML key (`body[1]`) or the
    /// name of a derived quantity (`mass matrix M[0][1]`).
    pub stage: std::cell::RefCell<String>,
    /// The largest [`crate::algebra::poly::expanded_terms`] met so far.
    pub peak_terms: std::cell::Cell<f64>,
}

impl<'a> Ctx<'a> {
    /// A context with the model's coordinates and no definitions yet
    /// ([`crate::lagrange::definitions`] adds them).
    pub fn new(model: &'a Model) -> Self {
        Ctx {
            model,
            simplify_time: Default::default(),
            q: model.coordinates.iter().map(|c| c.name.clone()).collect(),
            defs: vec![],
            def_grad: vec![],
            def_matches: Default::default(),
            stage: Default::default(),
            peak_terms: Default::default(),
        }
    }

    /// `f(self, i)` for every row `i` in `0..n`, in order: the same as
    /// `(0..n).map(|i| f(self, i)).collect()`, but with the odd rows derived
    /// on a helper thread while this one derives the even ones. The rows of
    /// the equations (M, ∂M/∂q, the Coriolis terms, the Jacobians of h) are
    /// independent, and the other core is idle while the symbolica thread
    /// derives them.
    ///
    /// The helper has a context of its own and no symbolica
    /// ([`sym::native_only`]): a row that asks for symbolica, fails, or
    /// overflows there is derived again here, in its place in the order. A
    /// row of this thread that fails or overflows stops the parallel part
    /// at that row, and the rows after it are derived here one by one. So
    /// the values, the first error and the overflow flag are those of the
    /// sequential loop; only the work is shared.
    pub fn rows<T: Send>(&self, n: usize, f: impl Fn(&Ctx<'_>, usize) -> Result<T> + Sync) -> Result<Vec<T>> {
        use crate::algebra::expr::{note_overflow, take_overflow};
        use std::sync::atomic::{AtomicBool, Ordering};
        if n < 2 || sym::is_native_only() {
            return (0..n).map(|i| f(self, i)).collect();
        }
        if take_overflow() {
            note_overflow();
            return (0..n).map(|i| f(self, i)).collect();
        }
        let Some((pool, _in_use)) = ROWS_THREAD.take() else {
            return (0..n).map(|i| f(self, i)).collect();
        };
        let helper = self.helper();
        let stop = AtomicBool::new(false);
        let mut slots: Vec<Option<T>> = (0..n).map(|_| None).collect();
        // The first row of this thread after which the overflow flag was set.
        let mut overflow_at = None;
        // The helper's rows, and its largest expansion.
        let theirs = std::sync::Mutex::new((Vec::new(), 0.0));
        pool.in_place_scope(|scope| {
            let (stop, f, theirs) = (&stop, &f, &theirs);
            scope.spawn(move |_| {
                // A panic leaves the helper's rows to this thread.
                let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    let mut done = Vec::new();
                    for i in (1..n).step_by(2) {
                        if stop.load(Ordering::Relaxed) {
                            break;
                        }
                        let (r, asked) = sym::native_only(|| f(&helper, i));
                        match r {
                            Ok(v) if !asked && !take_overflow() => done.push((i, v)),
                            Ok(_) => {}
                            Err(_) => break,
                        }
                    }
                    *theirs.lock().unwrap_or_else(|e| e.into_inner()) = (done, helper.peak_terms.get());
                }));
                // The flag of a row that panicked, which this thread does again.
                take_overflow();
            });
            for i in (0..n).step_by(2) {
                match f(self, i) {
                    Ok(v) => slots[i] = Some(v),
                    Err(_) => break,
                }
                if take_overflow() {
                    overflow_at = Some(i);
                    break;
                }
            }
            stop.store(true, Ordering::Relaxed);
        });
        let (done, peak) = theirs.into_inner().unwrap_or_else(|e| e.into_inner());
        self.peak_terms.set(self.peak_terms.get().max(peak));
        for (i, v) in done {
            slots[i] = Some(v);
        }
        let mut out = Vec::with_capacity(n);
        let mut serial = false;
        for (i, slot) in slots.into_iter().enumerate() {
            match slot {
                Some(v) if !serial => out.push(v),
                _ => {
                    out.push(f(self, i)?);
                    serial |= take_overflow();
                    if serial {
                        note_overflow();
                    }
                }
            }
            if overflow_at == Some(i) {
                note_overflow();
                serial = true;
            }
        }
        Ok(out)
    }

    /// A context for the helper thread of [`Ctx::rows`]: the same model,
    /// coordinates and definitions, with caches and timings of its own.
    fn helper(&self) -> Ctx<'a> {
        Ctx {
            model: self.model,
            simplify_time: Default::default(),
            q: self.q.clone(),
            defs: self.defs.clone(),
            def_grad: self.def_grad.clone(),
            def_matches: Default::default(),
            stage: self.stage.clone(),
            peak_terms: Default::default(),
        }
    }

    /// Sets what is being derived, for the errors that follow.
    pub fn at(&self, stage: impl Into<String>) {
        *self.stage.borrow_mut() = stage.into();
    }

    /// An error of the symbolic work at the current stage.
    fn fail(&self, m: impl Into<String>) -> ModelError {
        unsupported(self.model, &self.stage.borrow(), m.into())
    }

    /// Fails when exact arithmetic overflowed ([`crate::algebra::expr::take_overflow`])
    /// or when expanding `e` could produce more than
    /// [`crate::limits::MAX_EXPANDED_TERMS`] terms.
    pub fn within_limits(&self, e: &Expr) -> Result<()> {
        if crate::algebra::expr::take_overflow() {
            return Err(ModelError::new(
                ErrorKind::Limit,
                &self.model.file,
                self.stage.borrow().clone(),
                None,
                "exact arithmetic overflowed the 64-bit rationals of lagrangen's expressions: the numbers of this \
                 model multiply out beyond about 9.2e18; use fewer digits in decimals, write large or small constants \
                 as parameters, or use other units",
            ));
        }
        let terms = crate::algebra::poly::expanded_terms(e);
        self.peak_terms.set(self.peak_terms.get().max(terms));
        if terms > crate::limits::MAX_EXPANDED_TERMS {
            return Err(ModelError::new(
                ErrorKind::Limit,
                &self.model.file,
                self.stage.borrow().clone(),
                None,
                format!(
                    "expanding this quantity could produce about {terms:.1e} terms, more than the limit of {:.0e} \
                     (MAX_EXPANDED_TERMS): simplify the expressions it depends on, or name parts as [[definition]]s",
                    crate::limits::MAX_EXPANDED_TERMS
                ),
            ));
        }
        Ok(())
    }

    /// The total derivative ∂e/∂q_k through definitions:
    /// ∂e/∂q_k + Σ_d ∂e/∂d · ∂d/∂q_k, with the definitions' gradients
    /// computed once ([`chain_rule`]).
    pub fn dq(&self, e: &Expr, k: usize) -> Result<Expr> {
        chain_rule(e, &self.q[k], &self.defs, &mut |i| Ok(self.def_grad[i][k].clone())).map_err(|m| self.fail(m))
    }

    /// The simplified total derivatives ∂e/∂q_k for every k, through
    /// definitions: one conversion of `e` and no symbolic work for a q_k or
    /// definition that `e` does not contain.
    pub fn grad_q(&self, e: &Expr) -> Result<Vec<Expr>> {
        let syms = e.symbols();
        let n = self.q.len();
        let mut names: Vec<&str> = self.q.iter().filter(|s| syms.contains(*s)).map(String::as_str).collect();
        let nq_in = names.len();
        let defs: Vec<usize> = (0..self.defs.len()).filter(|&d| syms.contains(&self.defs[d].0)).collect();
        names.extend(defs.iter().map(|&d| self.defs[d].0.as_str()));
        let partials = self.partials(e, &names)?;
        let mut out = Vec::with_capacity(n);
        let mut next_q = 0;
        for k in 0..n {
            let direct = if next_q < nq_in && names[next_q] == self.q[k] {
                next_q += 1;
                Some(partials[next_q - 1].clone())
            } else {
                None
            };
            let chain: Vec<Expr> = defs
                .iter()
                .enumerate()
                .filter(|(_, d)| !self.def_grad[**d][k].is_zero())
                .map(|(i, d)| Expr::mul(vec![partials[nq_in + i].clone(), self.def_grad[*d][k].clone()]))
                .collect();
            out.push(match (direct, chain.is_empty()) {
                (None, true) => Expr::zero(),
                (Some(d), true) => self.finish(d)?,
                (d, false) => self.simplify(&Expr::add(d.into_iter().chain(chain).collect()))?,
            });
        }
        Ok(out)
    }

    /// The simplified partial derivatives ∂e/∂x for each x in `xs` (no chain
    /// rule: for velocities and inputs).
    pub fn grad(&self, e: &Expr, xs: &[String]) -> Result<Vec<Expr>> {
        let syms = e.symbols();
        let present: Vec<&str> = xs.iter().filter(|s| syms.contains(*s)).map(String::as_str).collect();
        let mut partials = self.partials(e, &present)?.into_iter();
        xs.iter()
            .map(|x| if syms.contains(x) { self.finish(partials.next().expect("one per present symbol")) } else { Ok(Expr::zero()) })
            .collect()
    }

    /// Runs `f`, adding its wall time to `simplify_time`.
    fn timed<R>(&self, f: impl FnOnce() -> R) -> R {
        let t0 = std::time::Instant::now();
        let r = f();
        self.simplify_time.set(self.simplify_time.get() + t0.elapsed().as_secs_f64());
        r
    }

    /// Expanded partial derivatives by symbolica, timed.
    fn partials(&self, e: &Expr, xs: &[&str]) -> Result<Vec<Expr>> {
        if xs.is_empty() {
            return Ok(vec![]);
        }
        self.within_limits(e)?;
        if crate::algebra::poly::is_expanded(e)
            && let Some(v) = crate::algebra::poly::gradient(e, xs)
        {
            return Ok(v);
        }
        let (v, expand_secs) = sym::derivatives_expanded(e, xs).map_err(|m| self.fail(m))?;
        self.simplify_time.set(self.simplify_time.get() + expand_secs);
        Ok(v)
    }

    /// [`Ctx::simplify`] of the sum of `terms`, each a sum of monomials:
    /// combined natively when possible ([`crate::algebra::poly::collect`]), else by
    /// the CAS.
    pub fn simplify_sum(&self, terms: Vec<Expr>) -> Result<Expr> {
        let native = self.timed(|| if terms.iter().all(crate::algebra::poly::is_expanded) { crate::algebra::poly::collect(terms.iter().cloned()) } else { None });
        match native {
            Some(e) => self.finish(e),
            None => self.simplify(&Expr::add(terms)),
        }
    }

    /// [`Ctx::simplify`] of an expression that is already expanded.
    fn finish(&self, e: Expr) -> Result<Expr> {
        self.timed(|| self.finish_untimed(e))
    }

    /// Definitions recognized under radicals (and the result expanded
    /// again if that changed it), then sin² + cos² = 1.
    fn finish_untimed(&self, e: Expr) -> Result<Expr> {
        self.within_limits(&e)?;
        let c = match recognize_definitions(self, &e)? {
            None => e,
            Some(b) if b == e => e,
            Some(b) => match crate::algebra::poly::expand(&b) {
                Some(c) => c,
                None => sym::expand(&b).map_err(|m| self.fail(m))?,
            },
        };
        self.pythagorean(c)
    }

    /// Expands, recognizes definitions under radicals, folds exact
    /// trigonometric values, and expands again.
    pub fn simplify(&self, e: &Expr) -> Result<Expr> {
        self.timed(|| self.simplify_untimed(e))
    }

    fn simplify_untimed(&self, e: &Expr) -> Result<Expr> {
        self.within_limits(e)?;
        let a = match crate::algebra::poly::expand(e) {
            Some(a) => a,
            None => sym::expand(e).map_err(|m| self.fail(m))?,
        };
        self.finish_untimed(a)
    }

    /// [`crate::algebra::trig::pythagorean`], then like terms combined.
    fn pythagorean(&self, e: Expr) -> Result<Expr> {
        let p = crate::algebra::trig::pythagorean(&e);
        if p == e {
            return Ok(e);
        }
        if crate::algebra::poly::is_expanded(&p)
            && let Some(c) = crate::algebra::poly::collect([p.clone()])
        {
            return Ok(c);
        }
        sym::expand(&p).map_err(|m| self.fail(m))
    }
}

fn sample_envs(ctx: &Ctx<'_>) -> Vec<BTreeMap<String, f64>> {
    let base = ctx.model.param_values();
    let mut envs = Vec::new();
    let ts = [0.3141, 0.7712, 1.2345, -0.4321, 2.1111];
    for (s, t) in ts.iter().enumerate() {
        let mut env = base.clone();
        for (k, c) in ctx.model.coordinates.iter().enumerate() {
            let (lo, hi) = c.range;
            let frac = ((t * (k as f64 + 1.0) * 1.618 + s as f64 * 0.37).sin() + 1.0) / 2.0;
            env.insert(c.name.clone(), lo + (hi - lo) * (0.05 + 0.9 * frac));
        }
        envs.push(env);
    }
    envs
}

/// The chain rule through definitions: ∂e/∂x + Σ_d ∂e/∂d · g_d, where
/// `grad(i)` gives g_d = dd_i/dx, the total derivative of definition i.
/// The terms of a definition that `e` does not contain, or whose total
/// derivative is 0, are left out; nothing is expanded. Symbolica thread only.
pub fn chain_rule(
    e: &Expr,
    x: &str,
    defs: &[(String, Expr)],
    grad: &mut dyn FnMut(usize) -> std::result::Result<Expr, String>,
) -> std::result::Result<Expr, String> {
    let syms = e.symbols();
    let mut terms = Vec::new();
    if syms.contains(x) {
        terms.push(partial(e, x)?);
    }
    for (i, (name, _)) in defs.iter().enumerate() {
        if !syms.contains(name) {
            continue;
        }
        let g = grad(i)?;
        if !g.is_zero() {
            terms.push(Expr::mul(vec![partial(e, name)?, g]));
        }
    }
    Ok(Expr::add(terms))
}

/// ∂e/∂x, unexpanded: natively, expanded and collected for an expanded sum
/// of monomials ([`crate::algebra::poly::gradient`]), else by the rules of
/// [`crate::algebra::diff`], else (a `tan`) by symbolica.
fn partial(e: &Expr, x: &str) -> std::result::Result<Expr, String> {
    if crate::algebra::poly::is_expanded(e)
        && let Some(mut v) = crate::algebra::poly::gradient(e, &[x])
    {
        return Ok(v.pop().expect("one variable"));
    }
    match crate::algebra::diff::derivative(e, x) {
        Some(d) => Ok(d),
        None => sym::derivative(e, x).map_err(String::from),
    }
}

/// The total derivative de/dx through definitions, each definition's own
/// total derivative found recursively (definition i may use only the ones
/// before it): the audit's derivative of printed expressions, where no
/// gradients are cached. Unexpanded. Symbolica thread only.
///
/// # Errors
/// What symbolica refused ([`sym::SymError`]).
pub fn total_derivative(e: &Expr, x: &str, defs: &[(String, Expr)]) -> std::result::Result<Expr, sym::SymError> {
    fn go(e: &Expr, x: &str, defs: &[(String, Expr)]) -> std::result::Result<Expr, String> {
        chain_rule(e, x, defs, &mut |i| go(&defs[i].1, x, &defs[..i]))
    }
    go(e, x, defs).map_err(sym::SymError)
}

/// What [`recognize_definitions`] matches radicands with, for `defs`
/// definitions: the sample points of the coordinates, each definition's
/// expression with the definitions before it inlined, and the radicands
/// already matched (`None`: no definition is a constant multiple of it).
#[derive(Default)]
pub(crate) struct DefinitionMatches {
    defs: usize,
    envs: Vec<BTreeMap<String, f64>>,
    full: Vec<Expr>,
    cache: BTreeMap<Expr, Option<Expr>>,
}

/// Definitions recognized under radicals, then exact trigonometric values
/// folded; see the module documentation. `None` when neither changed `e`.
pub(crate) fn recognize_definitions(ctx: &Ctx<'_>, e: &Expr) -> Result<Option<Expr>> {
    if ctx.defs.is_empty() {
        return Ok(fold_trig_changed(e));
    }
    let mut matches = ctx.def_matches.borrow_mut();
    if matches.defs != ctx.defs.len() {
        *matches = DefinitionMatches {
            defs: ctx.defs.len(),
            envs: sample_envs(ctx),
            full: ctx.defs.iter().map(|(_, d)| inline_definitions(d, &ctx.defs)).collect(),
            cache: BTreeMap::new(),
        };
    }
    let out = rewrite(ctx, e, &mut matches)?;
    drop(matches);
    Ok(match out {
        Some(r) => Some(fold_trig(&r)),
        None => fold_trig_changed(e),
    })
}

/// `e` with each radicand that is a constant multiple of a definition
/// rewritten, or `None` when there is none: unchanged parts are shared,
/// not rebuilt.
fn rewrite(ctx: &Ctx<'_>, e: &Expr, m: &mut DefinitionMatches) -> Result<Option<Expr>> {
    Ok(match e {
        Expr::Add(v) | Expr::Mul(v) => {
            let mut out: Option<Vec<Expr>> = None;
            for (i, t) in v.iter().enumerate() {
                match (rewrite(ctx, t, m)?, &mut out) {
                    (Some(r), None) => out = Some(v[..i].iter().cloned().chain([r]).collect()),
                    (Some(r), Some(o)) => o.push(r),
                    (None, Some(o)) => o.push(t.clone()),
                    (None, None) => {}
                }
            }
            out.map(|o| if matches!(e, Expr::Add(_)) { Expr::add(o) } else { Expr::mul(o) })
        }
        Expr::Fun(f, a) => rewrite(ctx, a, m)?.map(|a| Expr::fun(*f, a)),
        Expr::Pow(b, p) => {
            let b2 = rewrite(ctx, b, m)?;
            let base = b2.as_ref().unwrap_or(b);
            if !matches!(base, Expr::Add(_)) {
                return Ok(b2.map(|b| Expr::pow(b, *p)));
            }
            let replaced = match m.cache.get(base) {
                Some(r) => r.clone(),
                None => {
                    let r = match_definition(ctx, base, &m.envs, &m.full)?;
                    m.cache.insert(base.clone(), r.clone());
                    r
                }
            };
            match (replaced, b2) {
                (Some(r), _) => Some(crate::algebra::poly::power_of_product(&r, *p)),
                (None, Some(b2)) => Some(crate::algebra::poly::power_of_product(&b2, *p)),
                (None, None) => None,
            }
        }
        _ => None,
    })
}

fn match_definition(
    ctx: &Ctx<'_>,
    base: &Expr,
    envs: &[BTreeMap<String, f64>],
    full: &[Expr],
) -> Result<Option<Expr>> {
    let base_full = inline_definitions(base, &ctx.defs);
    let qs: Vec<&String> = ctx.q.iter().collect();
    if !base_full.symbols().iter().any(|s| qs.contains(&s)) {
        return Ok(None);
    }
    'defs: for (i, (name, _)) in ctx.defs.iter().enumerate() {
        let mut ratio0: Option<f64> = None;
        for env in envs {
            let b = base_full.eval(&|s| lookup(env, s));
            let d = full[i].eval(&|s| lookup(env, s));
            let r = b / d;
            if !r.is_finite() || r <= 0.0 {
                continue 'defs;
            }
            match ratio0 {
                None => ratio0 = Some(r),
                Some(r0) if ((r - r0) / r0).abs() > 1e-9 => continue 'defs,
                _ => {}
            }
        }
        // Prove it: base / d must be free of the coordinates, natively
        // where the two are polynomials with a monomial quotient, else by
        // the CAS's cancel.
        let names: Vec<&str> = qs.iter().map(|s| s.as_str()).collect();
        let c = match crate::algebra::poly::constant_multiple(&base_full, &full[i], &names) {
            Some(c) => c,
            None => {
                let quotient = Expr::mul(vec![base_full.clone(), Expr::pow(full[i].clone(), Rational::int(-1))]);
                let c = sym::cancel(&quotient)
                    .map_err(|m| ModelError::new(ErrorKind::Unsupported, &ctx.model.file, "", None, m))?;
                if c.symbols().iter().any(|s| qs.contains(&s)) {
                    continue;
                }
                c
            }
        };
        return Ok(Some(Expr::mul(vec![c, Expr::sym(name)])));
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Row `i` of a stand-in derivation: its value, and whether a
    /// native-only helper derived it. Rows in `symbolic` ask for symbolica,
    /// rows in `fail` fail, and rows in `overflow` set the overflow flag.
    /// Like the derivation, a row first checks the limits, which turns an
    /// overflow flag left by an earlier row into an error; and a row that
    /// cannot have symbolica's answer goes on with a fallback value.
    fn row(ctx: &Ctx<'_>, i: usize, symbolic: &[usize], fail: &[usize], overflow: &[usize]) -> Result<(Expr, bool)> {
        ctx.at(format!("row {i}"));
        ctx.within_limits(&Expr::zero())?;
        // Long enough that both threads have rows to derive.
        std::thread::sleep(std::time::Duration::from_millis(3));
        let mut v = Expr::num(i as i64 * i as i64 + 1);
        if symbolic.contains(&i) {
            v = sym::expand(&Expr::pow(Expr::add(vec![Expr::sym("x"), v]), Rational::int(2))).unwrap_or_else(|_| Expr::num(-1));
        }
        if fail.contains(&i) {
            return Err(ctx.fail(format!("row {i} fails")));
        }
        if overflow.contains(&i) {
            crate::algebra::expr::note_overflow();
        }
        Ok((v, sym::is_native_only()))
    }

    /// [`Ctx::rows`] gives the sequential loop's values, its first error
    /// and its overflow flag, with rows derived on the helper, and rows
    /// that ask for symbolica there derived again here.
    #[test]
    fn rows_are_the_sequential_loop() {
        let model = Model::load(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/slider_crank.toml")).unwrap();
        let ctx = Ctx::new(&model);
        let n = 13;
        let sequential = |symbolic: &[usize], fail: &[usize], overflow: &[usize]| {
            let r = (0..n).map(|i| row(&ctx, i, symbolic, fail, overflow)).collect::<Result<Vec<_>>>();
            (r.map(|v| v.into_iter().map(|(e, _)| e).collect::<Vec<_>>()).map_err(|e| format!("{}: {}", e.key, e.message)), crate::algebra::expr::take_overflow())
        };
        let parallel = |symbolic: &[usize], fail: &[usize], overflow: &[usize]| {
            let r = ctx.rows(n, |ctx, i| row(ctx, i, symbolic, fail, overflow));
            let helped = r.as_ref().map(|v| v.iter().enumerate().filter(|(_, (_, h))| *h).map(|(i, _)| i).collect::<Vec<_>>()).unwrap_or_default();
            let r = r.map(|v| v.into_iter().map(|(e, _)| e).collect::<Vec<_>>()).map_err(|e| format!("{}: {}", e.key, e.message));
            ((r, crate::algebra::expr::take_overflow()), helped)
        };
        assert!(!crate::algebra::expr::take_overflow());

        // Values, with rows 3 and 6 asking for symbolica: 3 was the helper's,
        // and is derived again here.
        let (got, helped) = parallel(&[3, 6], &[], &[]);
        assert_eq!(got, sequential(&[3, 6], &[], &[]));
        assert!(got.0.as_ref().unwrap()[3].to_string().contains('x'), "{got:?}");
        assert!(!helped.is_empty() && helped.iter().all(|i| i % 2 == 1 && *i != 3), "rows derived by the helper: {helped:?}");

        // The first error in row order, whichever thread met it first.
        for fail in [&[5, 8][..], &[4, 9], &[0, 1], &[12], &[11]] {
            let (got, _) = parallel(&[], fail, &[]);
            assert_eq!(got, sequential(&[], fail, &[]), "failing rows {fail:?}");
            let first = fail.iter().min().unwrap();
            assert_eq!(got.0.unwrap_err(), format!("row {first}: row {first} fails"));
        }

        // An overflow in a row of either thread is the next row's error,
        // as in the loop; in the last row, the flag is set after the rows.
        for overflow in [&[3][..], &[2], &[2, 3], &[7, 10]] {
            let (got, _) = parallel(&[], &[], overflow);
            assert_eq!(got, sequential(&[], &[], overflow), "overflowing rows {overflow:?}");
            let next = overflow.iter().min().unwrap() + 1;
            assert!(got.0.as_ref().is_err_and(|m| m.starts_with(&format!("row {next}: ")) && m.contains("overflowed")), "{got:?}");
        }
        let (got, _) = parallel(&[], &[], &[12]);
        assert_eq!(got, sequential(&[], &[], &[12]));
        assert!(got.0.is_ok() && got.1, "{got:?}");
    }
}
