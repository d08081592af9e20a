//! Linearization at the named equilibria.
//!
//! At an equilibrium q* (with q̇ = 0, u = 0, so h(q*, 0) = Q(q*, 0)) the
//! state x = [q − q*, q̇] obeys, to first order,
//!
//! ```text
//! ẋ = A x + B u,  A = [[0, I], [M⁻¹K, M⁻¹C]],  B = [[0], [M⁻¹B_q]],
//! K = ∂(Q − h)/∂q,  C = ∂(Q − h)/∂q̇,  all at (q*, 0, 0).
//! ```
//!
//! The term (∂M/∂q)·q̈ vanishes because q̈ = 0 there. K, C, M and B_q are
//! returned in closed form in the parameters; A and B too for up to three
//! coordinates (by the adjugate of M, simplified by symbolica).

use std::collections::BTreeMap;

use nalgebra::DMatrix;
use rustc_hash::FxHashMap;

use crate::error::{ErrorKind, ModelError, Result};
use crate::algebra::expr::{Expr, Rational};
use crate::algebra::expr::lookup;
use crate::derivation::{Derivation, Linearization, Stability};
use crate::model::Equilibrium;
use crate::algebra::trig::fold_trig;
use crate::algebra::sym;

/// A matrix of expressions, `[row][column]`.
type Matrix = Vec<Vec<Expr>>;

/// A matrix of numbers, `[row][column]`.
type Values = Vec<Vec<f64>>;

fn err(d: &Derivation, key: String, expr: Option<&str>, kind: ErrorKind, m: String) -> ModelError {
    ModelError::new(kind, &d.model.file, key, expr, m)
}

/// Substitutes the equilibrium into a derived expression and simplifies it
/// to a closed form in the parameters: symbolica's `cancel`, natively where
/// that is a polynomial ([`crate::algebra::poly::cancel_polynomial`]). The
/// terms with a factor that the
/// point makes zero (q̇_k, u_j, or their positive powers) are dropped before
/// anything is substituted: 0·t = 0 exactly, and most terms of ∂h/∂q hold a
/// q̇.
///
/// `at` names the equilibrium (its key and declaration) and `what` the
/// quantity, for the error when exact arithmetic fails there (a division by
/// zero, a pole of `tan` at the equilibrium).
fn at_point(d: &Derivation, e: &Expr, point: &FxHashMap<String, Expr>, at: &At, what: &dyn Fn() -> String) -> Result<Expr> {
    let vanishes = |f: &Expr| {
        let s = match f {
            Expr::Sym(s) => s,
            Expr::Pow(b, p) if p.num > 0 => match &**b {
                Expr::Sym(s) => s,
                _ => return false,
            },
            _ => return false,
        };
        point.get(s.as_str()).is_some_and(Expr::is_zero)
    };
    let live = Expr::add(e.terms().iter().filter(|t| !t.factors().iter().any(vanishes)).cloned().collect());
    let e = d.inline_definitions(&live);
    let e = e.substitute(&|s| point.get(s).cloned());
    let e = fold_trig(&e);
    if let Some(c) = crate::algebra::poly::cancel_polynomial(&e) {
        return Ok(c);
    }
    sym::cancel(&e).map_err(|m| {
        let q: Vec<&str> = at.eq.q.iter().map(|s| s.text.as_str()).collect();
        err(d, format!("{}.q", at.key), Some(&format!("{q:?}")), ErrorKind::Unsupported, format!("{} at the equilibrium `{}`: {m}", what(), at.eq.name))
    })
}

/// The equilibrium a closed form is evaluated at, for errors.
struct At<'a> {
    /// `equilibrium[i]`.
    key: &'a str,
    eq: &'a Equilibrium,
}

/// The linearization at every equilibrium of the model, in file order; the
/// first equilibrium that fails stops it with its error.
pub(crate) fn linearize_all(d: &Derivation) -> Result<Vec<Linearization>> {
    d.model.equilibria.iter().enumerate().map(|(ei, eq)| linearize_at(d, &format!("equilibrium[{ei}]"), eq)).collect()
}

/// The linearization at one equilibrium; `key` (`equilibrium[i]`) names it
/// in errors.
fn linearize_at(d: &Derivation, key: &str, eq: &Equilibrium) -> Result<Linearization> {
    let point = equilibrium_point(d, eq);
    let params = d.model.param_values();
    let q_values: Vec<f64> = eq.q.iter().map(|s| s.expr.eval(&|n| lookup(&params, n))).collect();
    check_equilibrium(d, key, eq, &point, &q_values)?;
    let closed = ClosedForms::at(d, &point, &At { key, eq })?;
    let (a_values, b_values) = state_matrices(d, key, eq, &closed, &params)?;
    let (eigenvalues, stability) = stability(&a_values);
    let ClosedForms { mass, stiffness, damping, input } = closed;
    let (a, b) = if d.nq() <= 3 {
        let (a, b) = closed_ab(d, &mass, &stiffness, &damping, &input)?;
        (Some(a), Some(b))
    } else {
        (None, None)
    };
    Ok(Linearization {
        name: eq.name.clone(),
        q: eq.q.iter().map(|s| s.expr.clone()).collect(),
        q_values,
        mass,
        stiffness,
        damping,
        input,
        a,
        b,
        a_values,
        b_values,
        eigenvalues,
        stability,
    })
}

/// The equilibrium as a substitution: each coordinate q_k → its closed
/// form q*_k, each velocity q̇_k → 0, each input u_j → 0.
fn equilibrium_point(d: &Derivation, eq: &Equilibrium) -> FxHashMap<String, Expr> {
    let mut point: FxHashMap<String, Expr> = FxHashMap::default();
    for (k, qs) in eq.q.iter().enumerate() {
        point.insert(d.q[k].clone(), qs.expr.clone());
        point.insert(d.qd[k].clone(), Expr::zero());
    }
    for u in &d.u {
        point.insert(u.clone(), Expr::zero());
    }
    point
}

/// Checks that the point is an equilibrium: the residual h − Q of every
/// coordinate (units of its generalized force) vanishes at q = q*, q̇ = 0,
/// u = 0 with the parameter values. A residual within
/// [`residual_tolerance`] of zero passes; a larger one is decided by its
/// exact closed form ([`at_point`]), and a non-zero one is a
/// [`ErrorKind::NotAnEquilibrium`] error at `<key>.q`.
fn check_equilibrium(d: &Derivation, key: &str, eq: &Equilibrium, point: &FxHashMap<String, Expr>, q_values: &[f64]) -> Result<()> {
    let n = d.nq();
    // Residual h − Q at the point must vanish.
    let mut env: BTreeMap<String, f64> = BTreeMap::new();
    for (k, v) in q_values.iter().enumerate() {
        env.insert(d.q[k].clone(), *v);
        env.insert(d.qd[k].clone(), 0.0);
    }
    for u in &d.u {
        env.insert(u.clone(), 0.0);
    }
    let env = d.env(&env);
    for i in 0..n {
        let r = Expr::add(vec![d.bias[i].clone(), Expr::mul(vec![Expr::num(-1), d.gen_forces[i].clone()])]);
        let val = r.eval(&|s| lookup(&env, s));
        let tol = residual_tolerance(d, i, &r, &env, q_values);
        if !(val.abs() <= tol) {
            // The exact residual decides where floating point cannot.
            let closed = at_point(d, &r, point, &At { key, eq }, &|| format!("the residual h − Q of `{}`", d.q[i]))?;
            if closed.is_zero() {
                continue;
            }
            return Err(err(
                d,
                format!("{key}.q"),
                Some(&format!("{:?}", eq.q.iter().map(|s| s.text.as_str()).collect::<Vec<_>>())),
                ErrorKind::NotAnEquilibrium,
                format!(
                    "`{}` is not an equilibrium: the generalized force on `{}` does not vanish there (h − Q = {} = {val:.6e})",
                    eq.name, d.q[i], closed
                ),
            ));
        }
    }
    Ok(())
}

/// How far from zero rounding can leave the residual `r` = h_i − Q_i of
/// coordinate `i` at an equilibrium (`env`: the point's values): 1e-9 of
/// the sum of its terms' absolute values, plus what the rounding of the
/// coordinates themselves moves it by, Σ_k |∂r/∂q_k|·|q_k|·4ε (a
/// coordinate written as −π/2 − 2π·10¹² is known to about 10⁻³ rad in
/// floating point), plus an absolute floor of 1e-12 per coordinate.
fn residual_tolerance(d: &Derivation, i: usize, r: &Expr, env: &BTreeMap<String, f64>, q_values: &[f64]) -> f64 {
    let n = d.nq();
    let scale: f64 = match r {
        Expr::Add(v) => v.iter().map(|t| t.eval(&|s| lookup(env, s)).abs()).sum(),
        t => t.eval(&|s| lookup(env, s)).abs(),
    };
    let slope: f64 = (0..n)
        .map(|k| {
            let drdq = Expr::add(vec![d.dbias_dq[i][k].clone(), Expr::mul(vec![Expr::num(-1), d.dforce_dq[i][k].clone()])]);
            drdq.eval(&|s| lookup(env, s)).abs() * q_values[k].abs() * 4.0 * f64::EPSILON
        })
        .sum();
    1e-9 * scale + slope + 1e-12 * n as f64
}

/// M, K, C and B_q at an equilibrium, closed forms in the parameters
/// (`[row][column]`): M(q*); K = ∂(Q − h)/∂q and C = ∂(Q − h)/∂q̇, the
/// generalized forces' stiffness and damping; B_q = ∂Q/∂u.
struct ClosedForms {
    mass: Matrix,
    stiffness: Matrix,
    damping: Matrix,
    input: Matrix,
}

impl ClosedForms {
    /// Substitutes the point into the derived M, ∂Q/∂q − ∂h/∂q, −∂h/∂q̇
    /// and ∂Q/∂u ([`at_point`]), in that order.
    fn at(d: &Derivation, point: &FxHashMap<String, Expr>, at: &At) -> Result<ClosedForms> {
        let n = d.nq();
        let mass = (0..n)
            .map(|i| (0..n).map(|j| at_point(d, &d.mass_matrix[i][j], point, at, &|| format!("M[{i}][{j}]"))).collect::<Result<Vec<_>>>())
            .collect::<Result<Vec<_>>>()?;
        let neg = |e: &Expr| Expr::mul(vec![Expr::num(-1), e.clone()]);
        let stiffness = (0..n)
            .map(|i| {
                (0..n)
                    .map(|k| at_point(d, &Expr::add(vec![d.dforce_dq[i][k].clone(), neg(&d.dbias_dq[i][k])]), point, at, &|| format!("∂(Q − h)[{i}]/∂{}", d.q[k])))
                    .collect::<Result<Vec<_>>>()
            })
            .collect::<Result<Vec<_>>>()?;
        let damping = (0..n)
            .map(|i| (0..n).map(|k| at_point(d, &neg(&d.dbias_dqd[i][k]), point, at, &|| format!("−∂h[{i}]/∂{}", d.qd[k]))).collect::<Result<Vec<_>>>())
            .collect::<Result<Vec<_>>>()?;
        let input = (0..n)
            .map(|i| (0..d.nu()).map(|j| at_point(d, &d.input_matrix[i][j], point, at, &|| format!("∂Q[{i}]/∂{}", d.u[j]))).collect::<Result<Vec<_>>>())
            .collect::<Result<Vec<_>>>()?;
        Ok(ClosedForms { mass, stiffness, damping, input })
    }
}

/// A = [[0, I], [M⁻¹K, M⁻¹C]] (2n × 2n) and B = [[0], [M⁻¹B_q]] (2n × n_u)
/// at the parameter values `params`, for the state x = [q − q*, q̇]: the
/// lower rows give q̈_i per unit of q_j (1/s² for like units), of q̇_j
/// (1/s) and of u_j. M must be positive definite there
/// ([`lagrangen_runtime::domain::positive_definite`]) and invertible, else
/// an [`ErrorKind::MassMatrix`] error at `key`.
fn state_matrices(d: &Derivation, key: &str, eq: &Equilibrium, closed: &ClosedForms, params: &BTreeMap<String, f64>) -> Result<(Values, Values)> {
    let n = d.nq();
    let num = |e: &Expr| e.eval(&|s| lookup(params, s));
    let mv: Vec<Vec<f64>> = closed.mass.iter().map(|r| r.iter().map(num).collect()).collect();
    let flat: Vec<f64> = mv.iter().flatten().copied().collect();
    if !lagrangen_runtime::domain::positive_definite(&flat, n, &mut vec![0.0; n * n]) {
        return Err(err(d, key.to_string(), None, ErrorKind::MassMatrix,
            format!("the mass matrix at equilibrium `{}` is singular or not positive definite: {mv:?}", eq.name)));
    }
    let kv = DMatrix::from_fn(n, n, |i, j| num(&closed.stiffness[i][j]));
    let cv = DMatrix::from_fn(n, n, |i, j| num(&closed.damping[i][j]));
    let bv = DMatrix::from_fn(n, d.nu(), |i, j| num(&closed.input[i][j]));
    let m = DMatrix::from_fn(n, n, |i, j| mv[i][j]);
    let minv = m.clone().try_inverse().ok_or_else(|| err(d, key.to_string(), None, ErrorKind::MassMatrix, "singular mass matrix".into()))?;
    let (mk, mc, mb) = (&minv * kv, &minv * cv, &minv * bv);
    let nx = 2 * n;
    let a_values: Values = (0..nx)
        .map(|i| (0..nx).map(|j| if i < n { if j == i + n { 1.0 } else { 0.0 } } else if j < n { mk[(i - n, j)] } else { mc[(i - n, j - n)] }).collect())
        .collect();
    let b_values: Values = (0..nx).map(|i| (0..d.nu()).map(|j| if i < n { 0.0 } else { mb[(i - n, j)] }).collect()).collect();
    Ok((a_values, b_values))
}

/// The eigenvalues of A as (re, im), sorted by real then imaginary part
/// (1/s), and the stability they give: unstable if a real part exceeds the
/// tolerance 1e-9·max(1, max |λ|), asymptotically stable if every real
/// part is below minus it, marginal otherwise.
fn stability(a_values: &[Vec<f64>]) -> (Vec<(f64, f64)>, Stability) {
    let nx = a_values.len();
    let am = DMatrix::from_fn(nx, nx, |i, j| a_values[i][j]);
    let mut eigenvalues: Vec<(f64, f64)> = am.complex_eigenvalues().iter().map(|c| (c.re, c.im)).collect();
    eigenvalues.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    let tol = 1e-9 * eigenvalues.iter().map(|(r, i)| r.hypot(*i)).fold(1.0, f64::max);
    let stability = if eigenvalues.iter().any(|(r, _)| *r > tol) {
        Stability::Unstable
    } else if eigenvalues.iter().all(|(r, _)| *r < -tol) {
        Stability::AsymptoticallyStable
    } else {
        Stability::Marginal
    };
    (eigenvalues, stability)
}

/// A and B in closed form: M⁻¹ = adj(M)/det(M), simplified.
fn closed_ab(
    d: &Derivation,
    m: &[Vec<Expr>],
    k: &[Vec<Expr>],
    c: &[Vec<Expr>],
    b: &[Vec<Expr>],
) -> Result<(Matrix, Matrix)> {
    let n = m.len();
    let e = |x: sym::SymError| err(d, String::new(), None, ErrorKind::Unsupported, x.0);
    let minor = |skip_r: usize, skip_c: usize| -> Vec<Vec<Expr>> {
        (0..n).filter(|&r| r != skip_r).map(|r| (0..n).filter(|&cc| cc != skip_c).map(|cc| m[r][cc].clone()).collect()).collect()
    };
    let det_m = det(m);
    let inv_det = Expr::pow(det_m, Rational::int(-1));
    let adj = |i: usize, j: usize| -> Expr {
        if n == 1 {
            return Expr::num(1);
        }
        let s = if (i + j).is_multiple_of(2) { 1 } else { -1 };
        Expr::mul(vec![Expr::num(s), det(&minor(j, i))])
    };
    let prod = |x: &[Vec<Expr>], i: usize, j: usize| -> Result<Expr> {
        let t = Expr::add((0..n).map(|l| Expr::mul(vec![adj(i, l), x[l][j].clone()])).collect());
        if t.is_zero() {
            return Ok(t);
        }
        sym::cancel(&Expr::mul(vec![t, inv_det.clone()])).map_err(e)
    };
    let nx = 2 * n;
    let mut a = vec![vec![Expr::zero(); nx]; nx];
    for i in 0..n {
        a[i][i + n] = Expr::num(1);
        for j in 0..n {
            a[i + n][j] = prod(k, i, j)?;
            a[i + n][j + n] = prod(c, i, j)?;
        }
    }
    let nu = b.first().map(|r| r.len()).unwrap_or(0);
    let mut bm = vec![vec![Expr::zero(); nu]; nx];
    for i in 0..n {
        for j in 0..nu {
            bm[i + n][j] = prod(b, i, j)?;
        }
    }
    Ok((a, bm))
}

/// Determinant by cofactor expansion (small matrices).
pub(crate) fn det(m: &[Vec<Expr>]) -> Expr {
    let n = m.len();
    match n {
        0 => Expr::num(1),
        1 => m[0][0].clone(),
        _ => Expr::add(
            (0..n)
                .map(|j| {
                    let minor: Vec<Vec<Expr>> = (1..n).map(|r| (0..n).filter(|&c| c != j).map(|c| m[r][c].clone()).collect()).collect();
                    let s = if j % 2 == 0 { 1 } else { -1 };
                    Expr::mul(vec![Expr::num(s), m[0][j].clone(), det(&minor)])
                })
                .collect(),
        ),
    }
}
