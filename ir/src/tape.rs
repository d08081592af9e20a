//! The one evaluator of the DAG: a flat register tape.
//!
//! A [`Tape`] compiles the nodes of a DAG into operations on numbered
//! registers, one register per node, so that shared subexpressions are
//! computed once, as in the generated code. A [`Plan`] is the part of the
//! tape that some roots need, in topological order; running it fills the
//! registers of those roots. Values are loaded from three arrays, the
//! state x, the inputs u and the parameters p, by the [`Slot`] of each
//! [`Node::Var`] (SI units).
//!
//! Nodes that depend only on constants and parameters are not in the
//! plans: [`Tape::constant_plan`] computes all of them at once, so that a
//! caller runs it only when the parameters change (a simulation calls the
//! right-hand side millions of times with the same parameters), and the
//! parameter-only factors of a product are multiplied there once, not at
//! every call (a reordering of the product, a change in the last bit).
//!
//! Every run takes `L` lanes: register k of lane j belongs to point j, and
//! each lane gets the same values, bit for bit, as a run of one lane at its
//! point; one pass over the tape then serves L points. [`Tape::run_checked`]
//! also refuses to leave the real domain: a square root of a negative, a
//! division by a number of magnitude at most `f64::MIN_POSITIVE`, `asin` or
//! `acos` beyond [−1, 1] by more than 1e-12 (within that, the argument is
//! clamped), `log` of a non-positive number, `tan` within [`TAN_POLE`] of a
//! pole. It says only *that* some lane
//! left it ([`DomainLeft`]); a caller that wants the place re-evaluates the
//! expressions, which keeps the fast path free of strings.

use rustc_hash::FxHashMap;

use crate::dag::{Id, Node};
use crate::func::Func;

/// Where a [`Node::Var`] is loaded from: an index into x, u or p.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    /// The state x = [q, q̇].
    X(u32),
    /// The inputs u.
    U(u32),
    /// The parameters p (constant within a run of the plans).
    P(u32),
}

/// A name of the DAG that the slot map does not know.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownVar(pub String);

impl std::fmt::Display for UnknownVar {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "`{}` in a lowered expression is not a state, an input or a parameter", self.0)
    }
}

impl std::error::Error for UnknownVar {}

/// How close to a pole of `tan`, in |cos x| (about the distance to the pole
/// in radians), a checked run counts as the pole itself: samples placed on
/// ±π/2 give a huge finite float where the exact value is infinite.
pub const TAN_POLE: f64 = 1e-12;

/// Some lane of a checked run left the real domain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DomainLeft;

/// Where an input register's value comes from.
#[derive(Clone, Copy, Debug)]
enum Load {
    Slot(Slot),
    Const(f64),
}

/// One operation: `dst ← op(args)`.
#[derive(Clone, Copy, Debug)]
enum Op {
    /// Sum of `len` registers listed in the argument arena from `start`.
    Add { dst: u32, start: u32, len: u32 },
    /// Product of `len` registers listed in the argument arena from `start`.
    Mul { dst: u32, start: u32, len: u32 },
    Add2 { dst: u32, a: u32, b: u32 },
    Mul2 { dst: u32, a: u32, b: u32 },
    Sub { dst: u32, a: u32, b: u32 },
    Div { dst: u32, a: u32, b: u32 },
    Neg { dst: u32, a: u32 },
    Sqrt { dst: u32, a: u32 },
    Sin { dst: u32, a: u32 },
    Cos { dst: u32, a: u32 },
    /// sin and cos of one argument with one call (as the generated code's
    /// `sin_cos`).
    SinCos { s: u32, c: u32, a: u32 },
    /// A sum of `terms` products, laid out in the arena from `start` as
    /// `len, factor…` per term: a sum whose single-use product children are
    /// fused into it (fewer operations to dispatch; the same arithmetic in
    /// the same order).
    SumProd { dst: u32, start: u32, terms: u32 },
    Fun { dst: u32, f: Func, a: u32 },
}

/// The operations that some roots need.
#[derive(Clone, Debug, Default)]
pub struct Plan {
    loads: Vec<(u32, Load)>,
    ops: Vec<Op>,
}

impl Plan {
    /// Loads plus operations.
    pub fn len(&self) -> usize {
        self.loads.len() + self.ops.len()
    }

    /// True when the plan does nothing.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The compiled DAG: the registers' count, the argument arena, and where
/// each name is loaded from; see the module documentation.
#[derive(Clone, Debug)]
pub struct Tape {
    registers: usize,
    args: Vec<u32>,
    nodes: Vec<Node>,
    /// The slot of each `Var` node (None for other nodes and unknown names).
    slots: Vec<Option<Slot>>,
    /// Whether a node depends on the state or the inputs.
    varying: Vec<bool>,
    /// Products of the parameter-only factors of state-dependent products,
    /// computed with the constants (registers past the nodes'), by their
    /// factor lists.
    hoisted: FxHashMap<Vec<u32>, u32>,
    /// Their operations, run at the end of the constant plan.
    hoisted_ops: Vec<Op>,
}

fn reg(id: Id) -> u32 {
    u32::try_from(id).expect("fewer than 2^32 nodes (bounded by the derivation's limits)")
}

impl Tape {
    /// A tape over `nodes` (topological, as [`crate::Dag::nodes`]); `slot`
    /// maps a `Var` name to where its value comes from (`None`: unknown,
    /// an error for a plan that needs it).
    pub fn new(nodes: &[Node], slot: impl Fn(&str) -> Option<Slot>) -> Tape {
        let mut varying = vec![false; nodes.len()];
        let mut slots = vec![None; nodes.len()];
        for (i, n) in nodes.iter().enumerate() {
            varying[i] = match n {
                Node::Const(_) => false,
                Node::Var(s) => {
                    slots[i] = slot(s);
                    matches!(slots[i], Some(Slot::X(_) | Slot::U(_)))
                }
                Node::Add(v) | Node::Mul(v) => v.iter().any(|&c| varying[c]),
                Node::Sub(a, b) | Node::Div(a, b) => varying[*a] || varying[*b],
                Node::Neg(a) | Node::Sqrt(a) | Node::Fun(_, a) => varying[*a],
            };
        }
        Tape { registers: nodes.len(), args: Vec::new(), nodes: nodes.to_vec(), slots, varying, hoisted: FxHashMap::default(), hoisted_ops: Vec::new() }
    }

    /// The registers a run needs: node `id`'s value is register `id`.
    pub fn registers(&self) -> usize {
        self.registers
    }

    /// Compiles the state-dependent part of the DAG that `roots` need (the
    /// rest comes from [`Tape::constant_plan`]).
    pub fn plan(&mut self, roots: &[Id]) -> Result<Plan, UnknownVar> {
        let need = crate::dag::reachable(&self.nodes, roots);
        let ids: Vec<Id> = (0..self.nodes.len()).filter(|&i| need[i] && self.varying[i]).collect();
        self.compile(ids, roots)
    }

    /// Compiles every node that depends on constants and parameters only,
    /// and the products hoisted out of the plans compiled before; so it is
    /// compiled after them.
    pub fn constant_plan(&mut self) -> Result<Plan, UnknownVar> {
        let ids: Vec<Id> = (0..self.nodes.len()).filter(|&i| !self.varying[i]).collect();
        // Every parameter-only node is read by later plans: none is fused.
        let all = ids.clone();
        let mut plan = self.compile(ids, &all)?;
        plan.ops.extend(self.hoisted_ops.iter().copied());
        self.check(&plan);
        Ok(plan)
    }

    /// The factor registers of the state-dependent product `v`: its
    /// parameter-only factors (two or more) replaced by one register that
    /// the constant plan computes, so that a call multiplies only once by
    /// them.
    fn factors(&mut self, v: &[Id]) -> Vec<u32> {
        let fixed: Vec<u32> = v.iter().filter(|&&c| !self.varying[c]).map(|&c| reg(c)).collect();
        if fixed.len() < 2 {
            return v.iter().map(|&c| reg(c)).collect();
        }
        let r = match self.hoisted.get(&fixed) {
            Some(&r) => r,
            None => {
                let r = reg(self.registers);
                self.registers += 1;
                let start = reg(self.args.len());
                self.args.extend(&fixed);
                self.hoisted_ops.push(Op::Mul { dst: r, start, len: reg(fixed.len()) });
                self.hoisted.insert(fixed, r);
                r
            }
        };
        std::iter::once(r).chain(v.iter().filter(|&&c| self.varying[c]).map(|&c| reg(c))).collect()
    }

    /// The products in `ids` that only one sum of `ids` uses and that are
    /// not roots: their factors go into that sum's [`Op::SumProd`].
    fn fusable(&self, ids: &[Id], roots: &[Id]) -> Vec<bool> {
        let mut uses = vec![0u32; self.nodes.len()];
        let mut in_plan = vec![false; self.nodes.len()];
        for &i in ids {
            in_plan[i] = true;
        }
        let mut used_by_sum = vec![false; self.nodes.len()];
        for &i in ids {
            let sum = matches!(self.nodes[i], Node::Add(_));
            crate::dag::for_children(&self.nodes[i], |c| {
                uses[c] += 1;
                if sum {
                    used_by_sum[c] = true;
                }
            });
        }
        for &r in roots {
            uses[r] += 2;
        }
        (0..self.nodes.len()).map(|i| in_plan[i] && used_by_sum[i] && uses[i] == 1 && matches!(self.nodes[i], Node::Mul(_))).collect()
    }

    fn compile(&mut self, ids: Vec<Id>, roots: &[Id]) -> Result<Plan, UnknownVar> {
        let mut plan = Plan::default();
        let fused = self.fusable(&ids, roots);
        // sin(a) and cos(a) both in the plan: one SinCos at the first of them.
        let mut trig: FxHashMap<Id, (Option<Id>, Option<Id>)> = FxHashMap::default();
        for &i in &ids {
            match self.nodes[i] {
                Node::Fun(Func::Sin, a) => trig.entry(a).or_default().0 = Some(i),
                Node::Fun(Func::Cos, a) => trig.entry(a).or_default().1 = Some(i),
                _ => {}
            }
        }
        for i in ids {
            let dst = reg(i);
            if fused[i] {
                continue;
            }
            if let Node::Add(v) = &self.nodes[i]
                && v.iter().any(|&c| fused[c])
            {
                let v = v.clone();
                let mut terms = Vec::new();
                for &c in &v {
                    match &self.nodes[c] {
                        Node::Mul(f) if fused[c] => {
                            let f = f.clone();
                            let f = self.factors(&f);
                            terms.push(reg(f.len()));
                            terms.extend(f);
                        }
                        _ => terms.extend([1, reg(c)]),
                    }
                }
                let start = reg(self.args.len());
                self.args.extend(terms);
                plan.ops.push(Op::SumProd { dst, start, terms: reg(v.len()) });
                continue;
            }
            if let Node::Fun(Func::Sin | Func::Cos, a) = self.nodes[i]
                && let Some(&(Some(si), Some(ci))) = trig.get(&a)
            {
                if i == si.min(ci) {
                    plan.ops.push(Op::SinCos { s: reg(si), c: reg(ci), a: reg(a) });
                }
                continue;
            }
            match &self.nodes[i] {
                Node::Const(bits) => plan.loads.push((dst, Load::Const(f64::from_bits(*bits)))),
                Node::Var(name) => plan.loads.push((dst, Load::Slot(self.slots[i].ok_or_else(|| UnknownVar(name.clone()))?))),
                Node::Add(v) | Node::Mul(v) => {
                    let is_add = matches!(self.nodes[i], Node::Add(_));
                    let v = v.clone();
                    let regs: Vec<u32> = if !is_add && self.varying[i] { self.factors(&v) } else { v.iter().map(|&c| reg(c)).collect() };
                    let op = match (regs.as_slice(), is_add) {
                        (&[a, b], true) => Op::Add2 { dst, a, b },
                        (&[a, b], false) => Op::Mul2 { dst, a, b },
                        _ => {
                            let start = reg(self.args.len());
                            let len = reg(regs.len());
                            self.args.extend(regs);
                            if is_add { Op::Add { dst, start, len } } else { Op::Mul { dst, start, len } }
                        }
                    };
                    plan.ops.push(op);
                }
                Node::Sub(a, b) => plan.ops.push(Op::Sub { dst, a: reg(*a), b: reg(*b) }),
                Node::Div(a, b) => plan.ops.push(Op::Div { dst, a: reg(*a), b: reg(*b) }),
                Node::Neg(a) => plan.ops.push(Op::Neg { dst, a: reg(*a) }),
                Node::Sqrt(a) => plan.ops.push(Op::Sqrt { dst, a: reg(*a) }),
                Node::Fun(Func::Sin, a) => plan.ops.push(Op::Sin { dst, a: reg(*a) }),
                Node::Fun(Func::Cos, a) => plan.ops.push(Op::Cos { dst, a: reg(*a) }),
                Node::Fun(f, a) => plan.ops.push(Op::Fun { dst, f: *f, a: reg(*a) }),
            }
        }
        self.check(&plan);
        Ok(plan)
    }

    /// Every register a plan reads or writes is below [`Tape::registers`],
    /// and every argument range lies in the arena: what the runs rely on
    /// (a violation is a bug of the compiler above, so it panics).
    fn check(&self, plan: &Plan) {
        let n = self.registers;
        let ok = |i: u32| (i as usize) < n;
        let range = |start: u32, len: u32| (start as usize).checked_add(len as usize).is_some_and(|e| e <= self.args.len()) && self.args[start as usize..(start + len) as usize].iter().all(|&c| ok(c));
        let good = plan.loads.iter().all(|&(d, _)| ok(d))
            && plan.ops.iter().all(|op| match *op {
                Op::Add { dst, start, len } | Op::Mul { dst, start, len } => ok(dst) && range(start, len),
                Op::Add2 { dst, a, b } | Op::Mul2 { dst, a, b } | Op::Sub { dst, a, b } | Op::Div { dst, a, b } => ok(dst) && ok(a) && ok(b),
                Op::Neg { dst, a } | Op::Sqrt { dst, a } | Op::Sin { dst, a } | Op::Cos { dst, a } | Op::Fun { dst, a, .. } => ok(dst) && ok(a),
                Op::SinCos { s, c, a } => ok(s) && ok(c) && ok(a),
                Op::SumProd { dst, start, terms } => ok(dst) && {
                    let mut k = start as usize;
                    (0..terms).all(|_| {
                        let Some(&len) = self.args.get(k) else { return false };
                        let fine = range(reg(k + 1), len);
                        k += 1 + len as usize;
                        fine
                    })
                },
            });
        assert!(good, "a register of the tape lies outside the program (a bug of the tape's compiler)");
    }

    /// Runs `plan` at one point (x, u, p) into `regs` (at least
    /// [`Tape::registers`] long), with IEEE semantics.
    #[inline]
    pub fn run(&self, plan: &Plan, x: &[f64], u: &[f64], p: &[f64], regs: &mut [f64]) {
        let _ = self.exec::<1, false>(plan, x.as_chunks().0, u.as_chunks().0, p.as_chunks().0, regs.as_chunks_mut().0);
    }

    /// Runs `plan` at `L` points at once (lane j of every array is point j).
    pub fn run_lanes<const L: usize>(&self, plan: &Plan, x: &[[f64; L]], u: &[[f64; L]], p: &[[f64; L]], regs: &mut [[f64; L]]) {
        let _ = self.exec::<L, false>(plan, x, u, p, regs);
    }

    /// [`Tape::run_lanes`], refusing to leave the real domain (see the
    /// module documentation): `Err` when some lane did, and then the
    /// registers are partly filled.
    pub fn run_checked<const L: usize>(&self, plan: &Plan, x: &[[f64; L]], u: &[[f64; L]], p: &[[f64; L]], regs: &mut [[f64; L]]) -> Result<(), DomainLeft> {
        self.exec::<L, true>(plan, x, u, p, regs)
    }

    #[inline(always)]
    fn exec<const L: usize, const CHECK: bool>(&self, plan: &Plan, x: &[[f64; L]], u: &[[f64; L]], p: &[[f64; L]], regs: &mut [[f64; L]]) -> Result<(), DomainLeft> {
        for &(dst, load) in &plan.loads {
            regs[dst as usize] = match load {
                Load::Slot(Slot::X(i)) => x[i as usize],
                Load::Slot(Slot::U(i)) => u[i as usize],
                Load::Slot(Slot::P(i)) => p[i as usize],
                Load::Const(v) => [v; L],
            };
        }
        let args = &self.args;
        macro_rules! r {
            ($i:expr) => {
                regs[$i as usize]
            };
        }
        let map = |a: [f64; L], f: &dyn Fn(f64) -> f64| -> [f64; L] { std::array::from_fn(|k| f(a[k])) };
        for op in &plan.ops {
            let (dst, v) = match *op {
                Op::Add2 { dst, a, b } => {
                    let (a, b) = (r!(a), r!(b));
                    (dst, std::array::from_fn(|k| a[k] + b[k]))
                }
                Op::Mul2 { dst, a, b } => {
                    let (a, b) = (r!(a), r!(b));
                    (dst, std::array::from_fn(|k| a[k] * b[k]))
                }
                Op::Add { dst, start, len } => {
                    let s = start as usize;
                    let mut acc = [0.0; L];
                    for &c in &args[s..s + len as usize] {
                        let x = r!(c);
                        for k in 0..L {
                            acc[k] += x[k];
                        }
                    }
                    (dst, acc)
                }
                Op::Mul { dst, start, len } => {
                    let s = start as usize;
                    let mut acc = [1.0; L];
                    for &c in &args[s..s + len as usize] {
                        let x = r!(c);
                        for k in 0..L {
                            acc[k] *= x[k];
                        }
                    }
                    (dst, acc)
                }
                Op::Sub { dst, a, b } => {
                    let (a, b) = (r!(a), r!(b));
                    (dst, std::array::from_fn(|k| a[k] - b[k]))
                }
                Op::Div { dst, a, b } => {
                    let (a, b) = (r!(a), r!(b));
                    if CHECK && b.iter().any(|d| d.abs() <= f64::MIN_POSITIVE) {
                        return Err(DomainLeft);
                    }
                    (dst, std::array::from_fn(|k| a[k] / b[k]))
                }
                Op::Neg { dst, a } => (dst, r!(a).map(|v| -v)),
                Op::Sqrt { dst, a } => {
                    let a = r!(a);
                    if CHECK && a.iter().any(|&v| v < 0.0) {
                        return Err(DomainLeft);
                    }
                    (dst, a.map(f64::sqrt))
                }
                Op::Sin { dst, a } => (dst, r!(a).map(f64::sin)),
                Op::Cos { dst, a } => (dst, r!(a).map(f64::cos)),
                Op::SinCos { s, c, a } => {
                    let a = r!(a);
                    let mut sv = [0.0; L];
                    let mut cv = [0.0; L];
                    for k in 0..L {
                        (sv[k], cv[k]) = a[k].sin_cos();
                    }
                    r!(c) = cv;
                    (s, sv)
                }
                Op::SumProd { dst, start, terms } => {
                    let mut k = start as usize;
                    let mut acc = [0.0; L];
                    for _ in 0..terms {
                        let len = args[k] as usize;
                        let mut prod = [1.0; L];
                        for &c in &args[k + 1..k + 1 + len] {
                            let x = r!(c);
                            for j in 0..L {
                                prod[j] *= x[j];
                            }
                        }
                        for j in 0..L {
                            acc[j] += prod[j];
                        }
                        k += 1 + len;
                    }
                    (dst, acc)
                }
                Op::Fun { dst, f, a } => {
                    let a = r!(a);
                    let asin_like = matches!(f, Func::Asin | Func::Acos);
                    if CHECK {
                        if asin_like && a.iter().any(|v| v.abs() > 1.0 + 1e-12) {
                            return Err(DomainLeft);
                        }
                        if f == Func::Log && a.iter().any(|&v| v <= 0.0) {
                            return Err(DomainLeft);
                        }
                        if f == Func::Tan && a.iter().any(|v| v.cos().abs() <= TAN_POLE) {
                            return Err(DomainLeft);
                        }
                    }
                    let a = if CHECK && asin_like { a.map(|v| v.clamp(-1.0, 1.0)) } else { a };
                    (dst, map(a, &|v| f.apply(v)))
                }
            };
            r!(dst) = v;
        }
        Ok(())
    }
}

/// Roots of a DAG compiled once and evaluated at any number of points:
/// the tape, its plan and its constants are built by [`RootsAt::new`], so
/// that each [`RootsAt::eval`] only runs them (for checks that sample a
/// DAG at several states).
pub struct RootsAt {
    names: Vec<String>,
    tape: Tape,
    plan: Plan,
    constants: Plan,
    roots: Vec<Id>,
    values: Vec<f64>,
    regs: Vec<f64>,
}

impl RootsAt {
    /// Compiles `roots` of the DAG `nodes`; every `Var` becomes an input.
    pub fn new(nodes: &[Node], roots: &[Id]) -> RootsAt {
        let mut names: Vec<String> = Vec::new();
        let mut index: std::collections::HashMap<&str, usize> = std::collections::HashMap::new();
        for n in nodes {
            if let Node::Var(s) = n
                && !index.contains_key(s.as_str())
            {
                index.insert(s, names.len());
                names.push(s.clone());
            }
        }
        let mut tape = Tape::new(nodes, |s| index.get(s).map(|&i| Slot::X(reg(i))));
        let plan = tape.plan(roots).expect("every name is a slot");
        let constants = tape.constant_plan().expect("every name is a slot");
        let regs = vec![0.0; tape.registers()];
        let values = vec![0.0; names.len()];
        RootsAt { names, tape, plan, constants, roots: roots.to_vec(), values, regs }
    }

    /// The value of each root, in the order given to [`RootsAt::new`], with
    /// every `Var` valued by `var` (SI units).
    pub fn eval(&mut self, var: &dyn Fn(&str) -> f64) -> Vec<f64> {
        for (v, s) in self.values.iter_mut().zip(&self.names) {
            *v = var(s);
        }
        self.tape.run(&self.constants, &self.values, &[], &[], &mut self.regs);
        self.tape.run(&self.plan, &self.values, &[], &[], &mut self.regs);
        self.roots.iter().map(|&r| self.regs[r]).collect()
    }
}

/// The value of each of `roots` of the DAG `nodes`, with every `Var`
/// valued by `var` (SI units): one evaluation, compiled and run once (for
/// checks and tests; to evaluate at several points, keep a [`RootsAt`]).
pub fn eval_roots(nodes: &[Node], roots: &[Id], var: &dyn Fn(&str) -> f64) -> Vec<f64> {
    RootsAt::new(nodes, roots).eval(var)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dag::Dag;

    /// a·sin(x)² + √(a + x) − 3/x, cos(x)·a³ + π, asin(x/2) + log(a),
    /// a·x·(a − x)³, built by hand, and their values by hand.
    fn sample() -> (Dag, Vec<Id>) {
        let mut d = Dag::new();
        let (a, x) = (d.var("a"), d.var("x"));
        let s = d.fun(Func::Sin, x);
        let s2 = d.powi(s, 2);
        let t1 = d.mul(vec![a, s2]);
        let ax = d.add(vec![a, x]);
        let t2 = d.sqrt(ax);
        let three = d.constant(3.0);
        let t3 = d.div(three, x);
        let t12 = d.add(vec![t1, t2]);
        let e1 = d.sub(t12, t3);
        let c = d.fun(Func::Cos, x);
        let a3 = d.powi(a, 3);
        let pi = d.constant(std::f64::consts::PI);
        let ca = d.mul(vec![c, a3]);
        let e2 = d.add(vec![ca, pi]);
        let half = d.constant(0.5);
        let xh = d.mul(vec![x, half]);
        let asn = d.fun(Func::Asin, xh);
        let lg = d.fun(Func::Log, a);
        let e3 = d.add(vec![asn, lg]);
        let amx = d.sub(a, x);
        let cube = d.powi(amx, 3);
        let e4 = d.mul(vec![a, x, cube]);
        (d, vec![e1, e2, e3, e4])
    }

    fn by_hand(a: f64, x: f64) -> [f64; 4] {
        [a * x.sin().powi(2) + (a + x).sqrt() - 3.0 / x, x.cos() * a.powi(3) + std::f64::consts::PI, (x / 2.0).asin() + a.ln(), a * x * (a - x).powi(3)]
    }

    /// `a` a parameter (P) and `x` a coordinate (X), so that the constant
    /// plan and hoisting take part.
    fn tape(d: &Dag, roots: &[Id]) -> (Tape, Plan, Plan) {
        let mut t = Tape::new(&d.nodes, |s| match s {
            "a" => Some(Slot::P(0)),
            "x" => Some(Slot::X(0)),
            _ => None,
        });
        let plan = t.plan(roots).unwrap();
        let constants = t.constant_plan().unwrap();
        (t, plan, constants)
    }

    #[test]
    fn matches_the_values_by_hand() {
        let (d, roots) = sample();
        let (t, plan, constants) = tape(&d, &roots);
        let mut regs = vec![0.0; t.registers()];
        for (a, x) in [(1.3, 0.4), (2.0, -0.7), (0.5, 1.9)] {
            t.run(&constants, &[x], &[], &[a], &mut regs);
            t.run(&plan, &[x], &[], &[a], &mut regs);
            for (k, want) in by_hand(a, x).iter().enumerate() {
                let got = regs[roots[k]];
                assert!((want - got).abs() <= 1e-14 * want.abs().max(1.0), "root {k} at ({a}, {x}): {got} vs {want}");
            }
            let once = eval_roots(&d.nodes, &roots, &|s| if s == "a" { a } else { x });
            for (k, want) in by_hand(a, x).iter().enumerate() {
                assert!((want - once[k]).abs() <= 1e-14 * want.abs().max(1.0));
            }
        }
        // An unknown name is an error of the plan that needs it (a name
        // without a slot is not varying: the constant plan's).
        let mut t = Tape::new(&d.nodes, |s| (s == "a").then_some(Slot::P(0)));
        assert!(t.plan(&roots).is_ok());
        assert_eq!(t.constant_plan().unwrap_err(), UnknownVar("x".into()));
    }

    #[test]
    fn the_checked_run_refuses_each_way_out_of_the_domain() {
        let (d, roots) = sample();
        let (t, plan, constants) = tape(&d, &roots);
        let mut regs = vec![[0.0; 1]; t.registers()];
        let run = |regs: &mut Vec<[f64; 1]>, a: f64, x: f64| {
            t.run_checked(&constants, &[[x]], &[], &[[a]], regs).and_then(|()| t.run_checked(&plan, &[[x]], &[], &[[a]], regs))
        };
        assert_eq!(run(&mut regs, 1.3, 0.4), Ok(()));
        // √(a + x) with a + x < 0; asin(3/2); log(−1); 3/0.
        for (a, x) in [(1.0, -2.0), (1.0, 3.0), (-1.0, 1.5), (1.0, 0.0)] {
            assert_eq!(run(&mut regs, a, x), Err(DomainLeft), "({a}, {x})");
        }
        // Within 1e-12 of asin's domain the argument is clamped.
        assert_eq!(run(&mut regs, 1.0, 2.0 + 1e-13), Ok(()));
        // tan at its poles ±π/2 (a huge finite float) is out; near them, in.
        let mut d = Dag::new();
        let x = d.var("x");
        let t = d.fun(Func::Tan, x);
        let mut tape = Tape::new(&d.nodes, |_| Some(Slot::X(0)));
        let plan = tape.plan(&[t]).unwrap();
        let mut regs = vec![[0.0; 1]; tape.registers()];
        for pole in [std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2, 3.0 * std::f64::consts::FRAC_PI_2] {
            assert_eq!(tape.run_checked(&plan, &[[pole]], &[], &[], &mut regs), Err(DomainLeft), "tan({pole})");
            assert_eq!(tape.run_checked(&plan, &[[pole + 1e-6]], &[], &[], &mut regs), Ok(()));
        }
    }

    /// Lanes give each point's values bit for bit, and fail exactly when
    /// one of their points fails on its own.
    #[test]
    fn lanes_are_the_points_one_by_one() {
        let (d, roots) = sample();
        let (t, plan, constants) = tape(&d, &roots);
        let mut one = vec![[0.0; 1]; t.registers()];
        let mut four = vec![[0.0; 4]; t.registers()];
        let mut rng = lagrangen_runtime::rng::SplitMix64::new(7);
        let mut next = || rng.next_f64();
        let a = 1.7;
        let (mut failed, mut passed) = (0, 0);
        for _ in 0..400 {
            // Mostly inside the domain (|x| < 2, a + x > 0, x ≠ 0); sometimes not.
            let xs: [f64; 4] = std::array::from_fn(|_| 4.4 * next() - 2.2);
            let singles: Vec<Result<Vec<f64>, DomainLeft>> = xs
                .iter()
                .map(|&x| {
                    t.run_checked(&constants, &[[x]], &[], &[[a]], &mut one)?;
                    t.run_checked(&plan, &[[x]], &[], &[[a]], &mut one)?;
                    Ok(roots.iter().map(|&r| one[r][0]).collect())
                })
                .collect();
            let lanes = t.run_checked(&constants, &[xs], &[], &[[a; 4]], &mut four).and_then(|()| t.run_checked(&plan, &[xs], &[], &[[a; 4]], &mut four));
            match lanes {
                Ok(()) => {
                    passed += 1;
                    for (k, single) in singles.iter().enumerate() {
                        let single = single.as_ref().expect("every lane passed, so every point does");
                        for (r, s) in roots.iter().zip(single) {
                            assert_eq!(four[*r][k].to_bits(), s.to_bits(), "lane {k} at x = {}", xs[k]);
                        }
                    }
                }
                Err(DomainLeft) => {
                    failed += 1;
                    assert!(singles.iter().any(|s| s.is_err()), "the lanes failed but no point does: {xs:?}");
                }
            }
        }
        assert!(failed > 20 && passed > 20, "{failed} batches failed, {passed} passed: the points miss a side");
    }
}
