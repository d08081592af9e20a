//! Simplifications that keep derived expressions readable.
//!
//! * Definitions under radicals: a power `(base)^e` whose base is a constant
//!   multiple of a definition's expression, `base = c·d(q)` with `c > 0` free
//!   of the coordinates, is rewritten `c^e · d^e`. This turns the
//!   `(1 − l2²·sin²θ/l3²)^(−1/2)` of an `asin` derivative into
//!   `l3·β^(−1/2)`. The candidate is found numerically and then proved by
//!   symbolica's `cancel`.
//! * Exact values of sin and cos at rational multiples of π/2, π/3, π/4 and
//!   π/6 ([`crate::algebra::trig::fold_trig`]) on the result.

use std::collections::BTreeMap;

use crate::error::{ErrorKind, ModelError, Result};
use crate::algebra::expr::{Expr, Rational};
use crate::algebra::trig::fold_trig;
use crate::algebra::expr::lookup;
use crate::lagrange::Ctx;
use crate::algebra::sym;

fn inline(ctx: &Ctx<'_>, e: &Expr) -> Expr {
    let mut out = e.clone();
    for (name, d) in ctx.defs.iter().rev() {
        out = out.substitute(&|s| (s == name).then(|| d.clone()));
    }
    out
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

/// See the module documentation.
pub(crate) fn recognize_definitions(ctx: &Ctx<'_>, e: &Expr) -> Result<Expr> {
    if ctx.defs.is_empty() {
        return Ok(fold_trig(e));
    }
    let envs = sample_envs(ctx);
    let full: Vec<Expr> = ctx.defs.iter().map(|(_, d)| inline(ctx, d)).collect();
    let mut guard = ctx.def_matches.borrow_mut();
    if guard.0 != ctx.defs.len() {
        *guard = (ctx.defs.len(), BTreeMap::new());
    }
    let out = rewrite(ctx, e, &envs, &full, &mut guard.1)?;
    drop(guard);
    Ok(fold_trig(&out))
}

fn rewrite(
    ctx: &Ctx<'_>,
    e: &Expr,
    envs: &[BTreeMap<String, f64>],
    full: &[Expr],
    cache: &mut BTreeMap<Expr, Expr>,
) -> Result<Expr> {
    Ok(match e {
        Expr::Add(v) => Expr::add(v.iter().map(|t| rewrite(ctx, t, envs, full, cache)).collect::<Result<_>>()?),
        Expr::Mul(v) => Expr::mul(v.iter().map(|t| rewrite(ctx, t, envs, full, cache)).collect::<Result<_>>()?),
        Expr::Fun(f, a) => Expr::fun(*f, rewrite(ctx, a, envs, full, cache)?),
        Expr::Pow(b, p) => {
            let b2 = rewrite(ctx, b, envs, full, cache)?;
            if !matches!(b2, Expr::Add(_)) {
                return Ok(Expr::pow(b2, *p));
            }
            if let Some(r) = cache.get(&b2) {
                return Ok(Expr::pow(r.clone(), *p));
            }
            let replaced = match_definition(ctx, &b2, envs, full)?;
            let r = replaced.unwrap_or_else(|| b2.clone());
            cache.insert(b2, r.clone());
            Expr::pow(r, *p)
        }
        other => other.clone(),
    })
}

fn match_definition(
    ctx: &Ctx<'_>,
    base: &Expr,
    envs: &[BTreeMap<String, f64>],
    full: &[Expr],
) -> Result<Option<Expr>> {
    let base_full = inline(ctx, base);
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
        // Prove it: cancel(base / d) must be free of the coordinates.
        let quotient = Expr::mul(vec![base_full.clone(), Expr::pow(full[i].clone(), Rational::int(-1))]);
        let c = sym::cancel(&quotient)
            .map_err(|m| ModelError::new(ErrorKind::Unsupported, &ctx.model.file, "", None, m))?;
        if c.symbols().iter().any(|s| qs.contains(&s)) {
            continue;
        }
        return Ok(Some(Expr::mul(vec![c, Expr::sym(name)])));
    }
    Ok(None)
}
