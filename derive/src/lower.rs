//! Lowering: the derivation's expressions into lagrangen-ir's DAG of
//! machine operations, the one intermediate representation that the code
//! generator prints, the run-time model runs and the domain check
//! evaluates.
//!
//! [`Lowering::lower`] turns an [`Expr`] into a node: integer powers become
//! multiplications (by repeated squaring, sharing x², x⁴, …), half-integer
//! powers one `sqrt`, definitions are inlined where they are used (once
//! each), `pi` is a constant. A collecting lowering ([`Lowering::new`],
//! for code) also collects sums by their state-dependent part with common
//! parameter factors taken out, puts Σ aᵢ/d over one denominator, and
//! multiplies the parameter factors of a product as one product of their
//! own, so that the mass sums of a chain and the products m2·l1·l2/2 are
//! computed once; only the distributive law is used, so the value is the
//! same, up to rounding. A structural lowering ([`Lowering::plain`], for
//! the checks) keeps the terms as they are, which is cheaper to build.
//!
//! [`program`] lowers everything an evaluator of a derivation needs into
//! one [`Program`].

use std::collections::BTreeMap;
use std::ops::{Deref, DerefMut, Neg};

use lagrangen_ir::{Dag, Func, Id, Node, Program};
use rustc_hash::{FxHashMap, FxHashSet};

use crate::algebra::expr::{Expr, Rational, Symbol, has_denominator, numeric_content, split_fraction};
use crate::algebra::poly::{Mono, monomial};
use crate::derivation::Derivation;

/// A DAG being built from expressions: the [`Dag`] (its methods through
/// `Deref`) and what lowering needs to know about names.
#[derive(Default)]
pub struct Lowering {
    /// The DAG built so far.
    pub dag: Dag,
    /// Definitions (named intermediates), by name, inlined where used.
    defs: FxHashMap<Symbol, Expr>,
    def_ids: FxHashMap<Symbol, Id>,
    /// The nodes of the variables lowered so far.
    var_ids: FxHashMap<Symbol, Id>,
    /// Names of the model's parameters (constant within a call).
    params: FxHashSet<Symbol>,
    /// Sums already lowered (the same sum recurs across entries of M, h
    /// and their derivatives; lowering one with its collection is costly).
    sums: FxHashMap<HashedSum, Id>,
    /// Collect sums (for code), or keep them as they are (for checks).
    collect: bool,
}

impl Deref for Lowering {
    type Target = Dag;
    fn deref(&self) -> &Dag {
        &self.dag
    }
}

impl DerefMut for Lowering {
    fn deref_mut(&mut self) -> &mut Dag {
        &mut self.dag
    }
}

/// A sum with its hash computed once. Hashing an [`Expr`] walks all of it,
/// so keyed by the bare sum, the memo of sums hashed each one once to look
/// it up, again to insert it and again whenever the table grew: 17 % of
/// the instructions of lowering the 20-link pendulum's dynamics, 11 % in
/// the insert and the regrowth alone (callgrind).
#[derive(PartialEq, Eq)]
struct HashedSum {
    hash: u64,
    sum: Expr,
}

impl HashedSum {
    fn new(sum: &Expr) -> HashedSum {
        use std::hash::{Hash, Hasher};
        let mut h = rustc_hash::FxHasher::default();
        sum.hash(&mut h);
        HashedSum { hash: h.finish(), sum: sum.clone() }
    }
}

impl std::hash::Hash for HashedSum {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        state.write_u64(self.hash);
    }
}

impl Lowering {
    /// A collecting lowering (for code) with the model's definitions and
    /// parameter names.
    pub fn new(defs: &[(String, Expr)], params: &[String]) -> Lowering {
        Lowering {
            defs: defs.iter().map(|(n, e)| (Symbol::new(n), e.clone())).collect(),
            params: params.iter().map(|p| Symbol::new(p)).collect(),
            collect: true,
            ..Default::default()
        }
    }

    /// A collecting lowering of a derivation's expressions.
    pub fn of(d: &Derivation) -> Lowering {
        Lowering::new(&d.definitions, &parameter_names(d))
    }

    /// A structural lowering (for checks): terms kept as they are.
    pub fn plain(defs: &[(String, Expr)], params: &[String]) -> Lowering {
        Lowering { collect: false, ..Lowering::new(defs, params) }
    }

    /// x^(k/2) or x^k for k ≥ 1.
    fn pow_pos(&mut self, base: Id, e: Rational) -> Id {
        if e.is_integer() {
            self.dag.powi(base, e.num as u32)
        } else if e.den == 2 {
            let s = self.intern(Node::Sqrt(base));
            self.dag.powi(s, e.num as u32)
        } else {
            // General rational power: exp(e·ln x) is not needed by any model so
            // far; fall back to powf through the math shim.
            let c = self.constant(e.to_f64());
            let l = self.intern(Node::Fun(Func::Log, base));
            let m = self.mul(vec![c, l]);
            self.intern(Node::Fun(Func::Exp, m))
        }
    }

    /// Lowers an expression into the DAG: its node.
    pub fn lower(&mut self, e: &Expr) -> Id {
        match e {
            Expr::Num(r) => self.constant(r.to_f64()),
            Expr::Sym(s) if s == "pi" => self.constant(std::f64::consts::PI),
            Expr::Sym(s) => self.lower_symbol(*s),
            Expr::Add(v) => {
                let key = HashedSum::new(e);
                if let Some(&id) = self.sums.get(&key) {
                    return id;
                }
                let id = self.lower_new_sum(v);
                self.sums.insert(key, id);
                id
            }
            Expr::Mul(_) => self.lower_product(e),
            Expr::Pow(b, p) => {
                let base = self.lower(b);
                if p.num > 0 {
                    self.pow_pos(base, *p)
                } else {
                    let d = self.pow_pos(base, p.neg());
                    let one = self.constant(1.0);
                    self.div(one, d)
                }
            }
            Expr::Fun(f, a) => {
                let a = self.lower(a);
                self.intern(Node::Fun(*f, a))
            }
        }
    }

    /// A symbol: a definition (lowered where first used, then shared) or
    /// an input value.
    fn lower_symbol(&mut self, s: Symbol) -> Id {
        if let Some(&id) = self.def_ids.get(&s) {
            return id;
        }
        if let Some(d) = self.defs.get(&s).cloned() {
            let id = self.lower(&d);
            self.def_ids.insert(s, id);
            return id;
        }
        if let Some(&id) = self.var_ids.get(&s) {
            return id;
        }
        let id = self.var(&s);
        self.var_ids.insert(s, id);
        id
    }

    /// A sum not lowered before: its terms as they are (structural), or
    /// collected ([`Lowering::lower_collected`]), with Σ aᵢ/d over terms
    /// of the same symbolic denominator d as (Σ aᵢ)/d, one division per
    /// denominator.
    fn lower_new_sum(&mut self, v: &[Expr]) -> Id {
        if !self.collect {
            return self.lower_sum(v);
        }
        // Without a denominator in any term, one group: the sum itself.
        if !v.iter().any(has_denominator) {
            return self.lower_collected(v);
        }
        let mut groups: BTreeMap<Expr, Vec<Expr>> = BTreeMap::new();
        for t in v.iter() {
            let (c, num, den) = split_fraction(t);
            let mut n = num;
            n.push(Expr::rat(c));
            groups.entry(Expr::mul(den)).or_default().push(Expr::mul(n));
        }
        let mut parts = Vec::new();
        for (den, nums) in groups {
            let s = self.lower_collected(&nums);
            if matches!(den, Expr::Num(_)) {
                parts.push(s);
            } else {
                let d = self.lower(&den);
                parts.push(self.div(s, d));
            }
        }
        self.add(parts)
    }

    /// A product as numerator / denominator, its factors constant within a
    /// call (parameters, numbers) as one product of their own, so that a
    /// product of the same parameters is computed once for all the terms
    /// that share it (m2·l2·l1/2 in many entries of a chain's M, h and
    /// Jacobians), and the state-dependent factors after.
    fn lower_product(&mut self, e: &Expr) -> Id {
        let (c, num, den) = split_fraction(e);
        let (konst, state): (Vec<&Expr>, Vec<&Expr>) = num.iter().partition(|f| self.is_constant(f));
        let neg = c.num < 0;
        let c = if neg { c.neg() } else { c };
        let mut k: Vec<Id> = konst.into_iter().map(|f| self.lower(f)).collect();
        if !c.is_one() {
            k.push(self.constant(c.to_f64()));
        }
        let mut nums: Vec<Id> = state.into_iter().map(|f| self.lower(f)).collect();
        if k.len() >= 2 && !nums.is_empty() {
            nums.push(self.mul(k));
        } else {
            nums.extend(k);
        }
        let n = self.mul(nums);
        let r = if den.is_empty() {
            n
        } else {
            let d = self.lower(&Expr::mul(den));
            self.div(n, d)
        };
        if neg { self.neg(r) } else { r }
    }
}

impl Lowering {
    /// Whether `e` is constant within a call: numbers and parameters only.
    fn is_constant(&self, e: &Expr) -> bool {
        match e {
            Expr::Num(_) => true,
            Expr::Sym(s) => s == "pi" || self.params.contains(s),
            Expr::Add(v) | Expr::Mul(v) => v.iter().all(|c| self.is_constant(c)),
            Expr::Pow(b, _) | Expr::Fun(_, b) => self.is_constant(b),
        }
    }

    /// A sum with its terms collected by their state-dependent part: the
    /// expanded Σ_t c_t(p)·s_t(x, u) becomes Σ_s (Σ c(p))·s, and each
    /// coefficient sum has its common monomial factor taken out, so that
    /// `l1·l2·m3·cos θ1 + l1·l2·m4·cos θ1` is computed as
    /// `l1·l2·(m3 + m4)·cos θ1`. Equal coefficient sums (such as the mass
    /// sums of a chain) are then shared by hash-consing. Exact: only the
    /// distributive law is used.
    fn lower_collected(&mut self, terms: &[Expr]) -> Id {
        let mut groups: BTreeMap<Expr, Vec<Expr>> = BTreeMap::new();
        for t in terms {
            let factors: Vec<Expr> = match t {
                Expr::Mul(v) => v.to_vec(),
                other => vec![other.clone()],
            };
            let (coef, state): (Vec<Expr>, Vec<Expr>) = factors.into_iter().partition(|f| self.is_constant(f));
            groups.entry(Expr::mul(state)).or_default().push(Expr::mul(coef));
        }
        let parts: Vec<Expr> = if groups.len() == terms.len() {
            terms.to_vec()
        } else {
            let mut parts = Vec::with_capacity(groups.len());
            for (state, coefs) in groups {
                let coef = factor_content(&coefs);
                if state == Expr::num(1) && coef.is_none() {
                    // A constant sum without a common factor: nothing to collect.
                    return self.lower_sum(terms);
                }
                let coef = coef.unwrap_or_else(|| Expr::add(coefs));
                parts.push(Expr::mul(vec![coef, state]));
            }
            parts
        };
        // A factor common to all the groups, e.g. l1·l2·μ in
        // l1·l2·μ·(sin θ1 sin θ2 + cos θ1 cos θ2).
        match factor_content(&parts) {
            Some(f) => self.lower(&f),
            None => self.lower_sum(&parts),
        }
    }

    /// A sum with the negative terms subtracted: `(a + b) − (c + d)`.
    fn lower_sum(&mut self, terms: &[Expr]) -> Id {
        let (mut pos, mut negs) = (Vec::new(), Vec::new());
        for t in terms {
            match negated(t) {
                Some(inner) => negs.push(self.lower(&inner)),
                None => pos.push(self.lower(t)),
            }
        }
        let p = self.add(pos);
        if negs.is_empty() {
            return p;
        }
        let n = self.add(negs);
        self.sub(p, n)
    }
}

/// `Σ t` as `content · Σ (t / content)` when the terms share a monomial
/// factor (a common power of a symbol, a common rational, or all negative
/// signs); None when the content is 1.
fn factor_content(terms: &[Expr]) -> Option<Expr> {
    if terms.len() < 2 {
        return None;
    }
    // Each term as (rational, base → exponent).
    let split: Vec<Mono> = terms.iter().map(monomial).collect();
    let mut common: BTreeMap<Expr, Rational> = BTreeMap::new();
    for (base, e) in &split[0].1 {
        let mut min = *e;
        let mut everywhere = e.num > 0;
        for (_, m) in &split[1..] {
            match m.get(base) {
                Some(f) if f.num > 0 => {
                    if f.to_f64() < min.to_f64() {
                        min = *f;
                    }
                }
                _ => everywhere = false,
            }
        }
        if everywhere {
            common.insert(base.clone(), min);
        }
    }
    // The content: the gcd of the numerators over the lcm of the
    // denominators. Where that (or a term divided by it) does not fit in
    // 64 bits, the sum is left unfactored.
    let content_c = numeric_content(split.iter().map(|(c, _)| *c))?;
    if common.is_empty() && content_c.is_one() {
        return None;
    }
    let inv = content_c.recip()?;
    let rest: Vec<Expr> = split
        .into_iter()
        .map(|(c, m)| {
            let mut f = vec![Expr::rat(c.checked_mul(inv)?)];
            for (base, e) in m {
                let e = match common.get(&base) {
                    Some(k) => e.checked_add(k.neg())?,
                    None => e,
                };
                if !e.is_zero() {
                    f.push(Expr::pow(base, e));
                }
            }
            Some(Expr::mul(f))
        })
        .collect::<Option<_>>()?;
    let mut content: Vec<Expr> = vec![Expr::rat(content_c)];
    content.extend(common.into_iter().map(|(b, e)| Expr::pow(b, e)));
    content.push(Expr::add(rest));
    Some(Expr::mul(content))
}

/// If `t` is `−1·rest`, the `rest`.
fn negated(t: &Expr) -> Option<Expr> {
    match t {
        Expr::Mul(v) => match v.iter().find_map(|f| f.as_num()) {
            Some(c) if c.num < 0 => {
                let rest: Vec<Expr> = v
                    .iter()
                    .map(|f| if f.as_num().is_some() { Expr::rat(c.neg()) } else { f.clone() })
                    .collect();
                Some(Expr::mul(rest))
            }
            _ => None,
        },
        Expr::Num(r) if r.num < 0 => Some(Expr::rat(r.neg())),
        _ => None,
    }
}


/// The names of a derivation's parameters, in the model file's order.
pub fn parameter_names(d: &Derivation) -> Vec<String> {
    d.model.parameters.iter().map(|p| p.name.clone()).collect()
}

/// The roots of the dynamics, lowered into one DAG: M q̈ = r(q, q̇, u) with
/// r = Q − h, and the partial derivatives of both.
pub struct Roots {
    /// `m[i][j]` = M_ij (both triangles the same nodes).
    pub m: Vec<Vec<Id>>,
    /// `r[i]` = Q_i − h_i.
    pub r: Vec<Id>,
    /// `dm[k][i][j]` = ∂M_ij/∂q_k.
    pub dm: Vec<Vec<Vec<Id>>>,
    /// `dr_dq[i][k]` = ∂r_i/∂q_k.
    pub dr_dq: Vec<Vec<Id>>,
    /// `dr_dqd[i][k]` = ∂r_i/∂q̇_k.
    pub dr_dqd: Vec<Vec<Id>>,
    /// `bq[i][j]` = ∂Q_i/∂u_j.
    pub bq: Vec<Vec<Id>>,
}

/// Lowers M, r and their derivatives of `d` into `l`.
pub fn lower_roots(d: &Derivation, l: &mut Lowering) -> Roots {
    let n = d.nq();
    let m = (0..n).map(|i| (0..n).map(|j| l.lower(&d.mass_matrix[i.max(j)][i.min(j)])).collect()).collect();
    let diff = |l: &mut Lowering, a: &Expr, b: &Expr| {
        let (x, y) = (l.lower(a), l.lower(b));
        l.sub(x, y)
    };
    let r = (0..n).map(|i| diff(l, &d.gen_forces[i], &d.bias[i])).collect();
    let dm = (0..n).map(|k| (0..n).map(|i| (0..n).map(|j| l.lower(&d.dmass_dq[k][i][j])).collect()).collect()).collect();
    let dr_dq = (0..n).map(|i| (0..n).map(|k| diff(l, &d.dforce_dq[i][k], &d.dbias_dq[i][k])).collect()).collect();
    let dr_dqd = (0..n)
        .map(|i| {
            (0..n)
                .map(|k| {
                    let h = l.lower(&d.dbias_dqd[i][k]);
                    l.neg(h)
                })
                .collect()
        })
        .collect();
    let bq = (0..n).map(|i| (0..d.nu()).map(|j| l.lower(&d.input_matrix[i][j])).collect()).collect();
    Roots { m, r, dm, dr_dq, dr_dqd, bq }
}

/// Lowers every quantity of `d` that an evaluator needs into one
/// [`Program`] (a collecting lowering, the one the code generator prints).
pub fn program(d: &Derivation) -> Program {
    let mut l = Lowering::of(d);
    let roots = lower_roots(d, &mut l);
    let energy = l.lower(&d.energy);
    let outputs = d.outputs.iter().map(|o| l.lower(&o.expr)).collect();
    let drawing = d.drawing.coordinates().map(|e| l.lower(e)).collect();
    let equilibria = d.model.equilibria.iter().map(|e| e.q.iter().map(|q| l.lower(&q.expr)).collect()).collect();
    let requirements = d.model.requirements.iter().map(|r| l.lower(&r.src.expr)).collect();
    let constraints = d.constraints.iter().map(|e| l.lower(e)).collect();
    let constraint_jacobian = d.constraint_jacobian.iter().map(|row| row.iter().map(|e| l.lower(e)).collect()).collect();
    let constraint_bias = d.constraint_bias.iter().map(|e| l.lower(e)).collect();
    Program {
        nodes: l.dag.nodes,
        mass_matrix: roots.m,
        r: roots.r,
        dmass_dq: roots.dm,
        dr_dq: roots.dr_dq,
        dr_dqd: roots.dr_dqd,
        input_matrix: roots.bq,
        energy,
        outputs,
        drawing,
        equilibria,
        requirements,
        constraints,
        constraint_jacobian,
        constraint_bias,
    }
}
