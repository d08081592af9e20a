//! Common-subexpression elimination and lowering to Rust tokens.
//!
//! Expressions are lowered into a hash-consed DAG of machine operations, so
//! a sub-expression that occurs in several outputs of one function is
//! computed once. Integer powers become multiplications (by repeated
//! squaring, sharing x², x⁴, …), half-integer powers use one `sqrt`, and
//! `sin`/`cos` of the same argument come from one `sin_cos` call.
//!
//! Hygiene: every name the emitter introduces starts with an underscore
//! (`_t3`, `_s1`/`_c1`, and in the module emitter `_m0_0`, `_l0_0`, `_z0_0`,
//! the arguments rebound as `_x`, `_u`, `_p`, `_q`, the math shim `_m`),
//! and model names match `[a-z][a-z0-9_]*`, so no model name can shadow
//! one of ours or be shadowed by it: by construction, not by a list of
//! reserved words.

use std::collections::BTreeMap;
use std::ops::Neg;

use rustc_hash::FxHashMap;
use lagrangen_derive::{Expr, Func, Rational, Symbol};
use proc_macro2::{Delimiter, Group, Ident, Span, TokenStream, TokenTree};
use quote::quote;

pub type Id = usize;

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    /// A literal, as the bits of an f64.
    Const(u64),
    /// A named input value (a local bound from x, u or p).
    Var(String),
    Add(Vec<Id>),
    Sub(Id, Id),
    Mul(Vec<Id>),
    Div(Id, Id),
    Neg(Id),
    Sqrt(Id),
    Fun(Func, Id),
}

/// Operation counts of a function, for its doc comment.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OpCount {
    pub adds: usize,
    pub muls: usize,
    pub divs: usize,
    pub sqrts: usize,
    pub trig: usize,
}

impl OpCount {
    pub fn doc(&self) -> String {
        format!(
            "Operation count: {} adds/subs, {} muls, {} divs, {} sqrts, {} trig/transcendental calls.",
            self.adds, self.muls, self.divs, self.sqrts, self.trig
        )
    }
}

#[derive(Default)]
pub struct Dag {
    pub nodes: Vec<Node>,
    index: FxHashMap<Node, Id>,
    /// Lowered definitions (named intermediates), by name.
    defs: FxHashMap<Symbol, Expr>,
    def_ids: FxHashMap<Symbol, Id>,
    /// The nodes of the variables lowered so far.
    var_ids: FxHashMap<Symbol, Id>,
    /// Names of the model's parameters (constant within a call).
    params: rustc_hash::FxHashSet<Symbol>,
    /// Sums already lowered (the same sum recurs across entries of M, h
    /// and their derivatives; lowering one with its collection is costly).
    sums: FxHashMap<HashedSum, Id>,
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

impl Dag {
    pub fn new(defs: &[(String, Expr)], params: &[String]) -> Dag {
        Dag {
            defs: defs.iter().map(|(n, e)| (Symbol::new(n), e.clone())).collect(),
            params: params.iter().map(|p| Symbol::new(p)).collect(),
            ..Default::default()
        }
    }

    pub fn intern(&mut self, n: Node) -> Id {
        if let Some(&id) = self.index.get(&n) {
            return id;
        }
        let id = self.nodes.len();
        self.nodes.push(n.clone());
        self.index.insert(n, id);
        id
    }

    pub fn constant(&mut self, v: f64) -> Id {
        self.intern(Node::Const(v.to_bits()))
    }

    pub fn var(&mut self, name: &str) -> Id {
        self.intern(Node::Var(name.to_owned()))
    }

    fn const_value(&self, id: Id) -> Option<f64> {
        match self.nodes[id] {
            Node::Const(b) => Some(f64::from_bits(b)),
            _ => None,
        }
    }

    pub fn add(&mut self, mut v: Vec<Id>) -> Id {
        v.retain(|&i| self.const_value(i) != Some(0.0));
        v.sort_unstable();
        match v.len() {
            0 => self.constant(0.0),
            1 => v[0],
            _ => self.intern(Node::Add(v)),
        }
    }

    pub fn sub(&mut self, a: Id, b: Id) -> Id {
        if self.const_value(b) == Some(0.0) {
            return a;
        }
        if self.const_value(a) == Some(0.0) {
            return self.neg(b);
        }
        self.intern(Node::Sub(a, b))
    }

    pub fn mul(&mut self, mut v: Vec<Id>) -> Id {
        if v.iter().any(|&i| self.const_value(i) == Some(0.0)) {
            return self.constant(0.0);
        }
        v.retain(|&i| self.const_value(i) != Some(1.0));
        v.sort_unstable();
        match v.len() {
            0 => self.constant(1.0),
            1 => v[0],
            _ => self.intern(Node::Mul(v)),
        }
    }

    pub fn div(&mut self, a: Id, b: Id) -> Id {
        if self.const_value(b) == Some(1.0) {
            return a;
        }
        self.intern(Node::Div(a, b))
    }

    pub fn neg(&mut self, a: Id) -> Id {
        if let Node::Neg(x) = self.nodes[a] {
            return x;
        }
        if let Some(c) = self.const_value(a) {
            return self.constant(-c);
        }
        self.intern(Node::Neg(a))
    }

    /// x^n for an integer n ≥ 1 by repeated squaring.
    fn powi(&mut self, x: Id, n: u32) -> Id {
        if n == 1 {
            return x;
        }
        let half = self.powi(x, n / 2);
        let sq = self.mul(vec![half, half]);
        if n % 2 == 1 { self.mul(vec![sq, x]) } else { sq }
    }

    /// x^(k/2) or x^k for k ≥ 1.
    fn pow_pos(&mut self, base: Id, e: Rational) -> Id {
        if e.is_integer() {
            self.powi(base, e.num as u32)
        } else if e.den == 2 {
            let s = self.intern(Node::Sqrt(base));
            self.powi(s, e.num as u32)
        } else {
            // General rational power: exp(e·ln x) is not needed by any model so
            // far; fall back to powf through the math shim.
            let c = self.constant(e.to_f64());
            let l = self.intern(Node::Fun(Func::Log, base));
            let m = self.mul(vec![c, l]);
            self.intern(Node::Fun(Func::Exp, m))
        }
    }

    /// Lowers an expression into the DAG.
    pub fn lower(&mut self, e: &Expr) -> Id {
        match e {
            Expr::Num(r) => self.constant(r.to_f64()),
            Expr::Sym(s) if s == "pi" => self.constant(std::f64::consts::PI),
            Expr::Sym(s) => {
                if let Some(&id) = self.def_ids.get(s) {
                    return id;
                }
                if let Some(d) = self.defs.get(s).cloned() {
                    let id = self.lower(&d);
                    self.def_ids.insert(*s, id);
                    return id;
                }
                if let Some(&id) = self.var_ids.get(s) {
                    return id;
                }
                let id = self.var(s);
                self.var_ids.insert(*s, id);
                id
            }
            Expr::Add(v) => {
                let key = HashedSum::new(e);
                if let Some(&id) = self.sums.get(&key) {
                    return id;
                }
                // Without a denominator in any term, one group: the sum itself.
                if !v.iter().any(lagrangen_derive::algebra::expr::has_denominator) {
                    let id = self.lower_collected(v);
                    self.sums.insert(key, id);
                    return id;
                }
                // Σ aᵢ/d over terms with the same symbolic denominator d
                // becomes (Σ aᵢ)/d: one division per denominator.
                let mut groups: BTreeMap<Expr, Vec<Expr>> = BTreeMap::new();
                for t in v.iter() {
                    let (c, num, den) = lagrangen_derive::algebra::expr::split_fraction(t);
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
                let id = self.add(parts);
                self.sums.insert(key, id);
                id
            }
            Expr::Mul(_) => {
                let (c, num, den) = lagrangen_derive::algebra::expr::split_fraction(e);
                // The factors constant within a call (parameters, numbers)
                // as one product of their own, so that a product of the
                // same parameters is computed once for all the terms that
                // share it (m2·l2·l1/2 in many entries of a chain's M, h
                // and Jacobians), and the state-dependent factors after.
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
}

impl Dag {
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
    let split: Vec<lagrangen_derive::algebra::poly::Mono> = terms.iter().map(lagrangen_derive::algebra::poly::monomial).collect();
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
    let content_c = lagrangen_derive::algebra::expr::numeric_content(split.iter().map(|(c, _)| *c))?;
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

pub fn ident(s: &str) -> Ident {
    Ident::new(s, Span::call_site())
}

/// The constants of `core::f64::consts` that a folded literal may equal
/// (π and its simple multiples come from `pi` in model files): emitted by
/// name, which is exact and what clippy's `approx_constant` asks for.
const NAMED_CONSTANTS: &[(f64, &str)] = &[
    (std::f64::consts::PI, "PI"),
    (std::f64::consts::TAU, "TAU"),
    (std::f64::consts::FRAC_PI_2, "FRAC_PI_2"),
    (std::f64::consts::FRAC_PI_3, "FRAC_PI_3"),
    (std::f64::consts::FRAC_PI_4, "FRAC_PI_4"),
    (std::f64::consts::FRAC_PI_6, "FRAC_PI_6"),
    (std::f64::consts::FRAC_PI_8, "FRAC_PI_8"),
    (std::f64::consts::FRAC_1_PI, "FRAC_1_PI"),
    (std::f64::consts::FRAC_2_PI, "FRAC_2_PI"),
];

/// An `f64` literal: the shortest decimal that round-trips (`2.0`, not
/// `2f64`), or a named constant of `core::f64::consts` when `v` is one
/// exactly (`::core` is the extern crate, which no model name can shadow).
pub fn lit(v: f64) -> TokenStream {
    if let Some((_, name)) = NAMED_CONSTANTS.iter().find(|(c, _)| *c == v.abs()) {
        let name = ident(name);
        return if v < 0.0 { quote!(-::core::f64::consts::#name) } else { quote!(::core::f64::consts::#name) };
    }
    let l = proc_macro2::Literal::f64_suffixed(v);
    let s = l.to_string();
    // Prefer `2.0` over `2f64`.
    let s = s.trim_end_matches("f64");
    let s = if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s.to_string()
    } else {
        format!("{s}.0")
    };
    s.parse().expect("float literal")
}

/// Straight-line code for a set of outputs.
pub struct Emitted {
    /// `let` statements, in dependency order.
    pub stmts: Vec<TokenStream>,
    /// One expression per output root.
    pub outputs: Vec<TokenStream>,
    pub ops: OpCount,
    /// The names of the `Var` inputs used.
    pub vars: Vec<String>,
}

/// Emits the nodes reachable from `roots`: a node used more than once gets a
/// `let`, and so does every root (its output is then one identifier);
/// single-use nodes are inlined into their user.
pub fn emit(dag: &Dag, roots: &[Id]) -> Emitted {
    emit_with(dag, roots, true)
}

/// Like [`emit`], but a root that nothing else uses is returned as an
/// expression instead of being bound (for a function that returns it
/// directly: no `let x = …; x`).
pub fn emit_inline(dag: &Dag, roots: &[Id]) -> Emitted {
    emit_with(dag, roots, false)
}

fn emit_with(dag: &Dag, roots: &[Id], bind_roots: bool) -> Emitted {
    let n = dag.nodes.len();
    let mut uses = vec![0usize; n];
    let mut live = vec![false; n];
    let mut stack: Vec<Id> = roots.to_vec();
    while let Some(id) = stack.pop() {
        uses[id] += 1;
        if live[id] {
            continue;
        }
        live[id] = true;
        for c in children(&dag.nodes[id]) {
            stack.push(c);
        }
    }
    if bind_roots {
        for &r in roots {
            uses[r] += 1;
        }
    }
    // sin/cos pairs on the same argument, by argument.
    let mut trig_pairs: Vec<(Option<Id>, Option<Id>)> = vec![(None, None); n];
    for (id, _) in live.iter().enumerate().filter(|(_, l)| **l) {
        match dag.nodes[id] {
            Node::Fun(Func::Sin, a) => trig_pairs[a].0 = Some(id),
            Node::Fun(Func::Cos, a) => trig_pairs[a].1 = Some(id),
            _ => {}
        }
    }
    let mut ops = OpCount::default();
    // The tokens of each emitted node. A node used once is moved into its
    // user; a node used more than once is bound to a `let` (or is a leaf),
    // so its tokens are one identifier or literal and cheap to clone.
    // Expressions are concatenated by moving streams, never by
    // interpolating them into `quote!` (which copies every token of the
    // interpolated stream, quadratic in the nesting depth).
    let mut bound: Vec<Option<TokenStream>> = vec![None; n];
    let mut stmts = Vec::new();
    let mut vars = Vec::new();
    let mut counter = 0usize;
    let mut done_pairs = vec![false; n];
    let (plus, minus, times, over) = (quote!(+), quote!(-), quote!(*), quote!(/));
    for id in 0..n {
        if !live[id] {
            continue;
        }
        let node = &dag.nodes[id];
        match node {
            Node::Var(s) => {
                vars.push(s.clone());
                let i = ident(s);
                bound[id] = Some(quote!(#i));
                continue;
            }
            Node::Const(b) => {
                bound[id] = Some(lit(f64::from_bits(*b)));
                continue;
            }
            Node::Fun(Func::Sin | Func::Cos, a) => {
                if let (Some(s), Some(c)) = trig_pairs[*a] {
                    if !done_pairs[*a] {
                        done_pairs[*a] = true;
                        let arg = take(&mut bound, &uses, *a);
                        let (si, ci) = (ident(&format!("_s{counter}")), ident(&format!("_c{counter}")));
                        counter += 1;
                        stmts.push(quote!(let (#si, #ci) = _m::sin_cos(#arg);));
                        ops.trig += 1;
                        bound[s] = Some(quote!(#si));
                        bound[c] = Some(quote!(#ci));
                    }
                    continue;
                }
            }
            _ => {}
        }
        let mut b = |c: &Id| take(&mut bound, &uses, *c);
        let paren = |c: &Id, t: TokenStream| -> TokenStream {
            match dag.nodes[*c] {
                Node::Add(_) | Node::Sub(..) | Node::Neg(_) if uses[*c] <= 1 => parenthesized(t),
                Node::Mul(_) | Node::Div(..) if uses[*c] <= 1 => parenthesized(t),
                Node::Const(bits) if f64::from_bits(bits) < 0.0 => parenthesized(t),
                _ => t,
            }
        };
        let expr = match node {
            Node::Add(v) => {
                ops.adds += v.len() - 1;
                let parts: Vec<TokenStream> = v.iter().map(&mut b).collect();
                joined(parts, &plus)
            }
            Node::Sub(a, c) => {
                ops.adds += 1;
                let x = b(a);
                let y = paren(c, b(c));
                joined([x, y], &minus)
            }
            Node::Mul(v) => {
                ops.muls += v.len() - 1;
                let parts: Vec<TokenStream> = v.iter().map(|c| paren(c, b(c))).collect();
                joined(parts, &times)
            }
            Node::Div(a, c) => {
                ops.divs += 1;
                let x = paren(a, b(a));
                let y = paren(c, b(c));
                joined([x, y], &over)
            }
            Node::Neg(a) => {
                let mut t = minus.clone();
                t.extend(paren(a, b(a)));
                t
            }
            Node::Sqrt(a) => {
                ops.sqrts += 1;
                let x = b(a);
                call(quote!(_m::sqrt), x)
            }
            Node::Fun(f, a) => {
                ops.trig += 1;
                let x = b(a);
                let name = ident(f.name());
                call(quote!(_m::#name), x)
            }
            Node::Var(_) | Node::Const(_) => unreachable!(),
        };
        if uses[id] > 1 {
            let t = ident(&format!("_t{counter}"));
            counter += 1;
            let mut stmt = quote!(let #t =);
            stmt.extend([expr, quote!(;)]);
            stmts.push(stmt);
            bound[id] = Some(quote!(#t));
        } else {
            bound[id] = Some(expr);
        }
    }
    vars.sort();
    vars.dedup();
    let outputs = roots.iter().map(|r| bound[*r].clone().expect("every root is emitted")).collect();
    Emitted { stmts, outputs, ops, vars }
}

/// The tokens of an emitted child: moved out when the child is used once,
/// cloned (one identifier or literal) when it is bound or a leaf.
fn take(bound: &mut [Option<TokenStream>], uses: &[usize], c: Id) -> TokenStream {
    let t = if uses[c] > 1 { bound[c].clone() } else { bound[c].take() };
    t.expect("a child is emitted before its user, and a single-use child once")
}

/// `parts` separated by `sep`, by moving the streams.
fn joined(parts: impl IntoIterator<Item = TokenStream>, sep: &TokenStream) -> TokenStream {
    let mut out = TokenStream::new();
    for (i, p) in parts.into_iter().enumerate() {
        if i > 0 {
            out.extend(sep.clone());
        }
        out.extend(p);
    }
    out
}

/// `( t )`.
fn parenthesized(t: TokenStream) -> TokenStream {
    TokenStream::from(TokenTree::Group(Group::new(Delimiter::Parenthesis, t)))
}

/// `path ( arg )`.
fn call(mut path: TokenStream, arg: TokenStream) -> TokenStream {
    path.extend(parenthesized(arg));
    path
}

/// Which of `nodes` the `roots` depend on, themselves included (`nodes`
/// in topological order, as [`Dag::nodes`] and `Program::nodes` are).
pub fn reachable(nodes: &[Node], roots: &[Id]) -> Vec<bool> {
    let mut need = vec![false; nodes.len()];
    let mut stack: Vec<Id> = roots.to_vec();
    while let Some(i) = stack.pop() {
        if !std::mem::replace(&mut need[i], true) {
            stack.extend(children(&nodes[i]));
        }
    }
    need
}

fn children(n: &Node) -> Vec<Id> {
    match n {
        Node::Add(v) | Node::Mul(v) => v.clone(),
        Node::Sub(a, b) | Node::Div(a, b) => vec![*a, *b],
        Node::Neg(a) | Node::Sqrt(a) | Node::Fun(_, a) => vec![*a],
        Node::Const(_) | Node::Var(_) => vec![],
    }
}
