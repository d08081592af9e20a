//! A flat register tape: the lowered DAG of [`lagrangen_codegen::program`]
//! compiled into a list of operations on numbered registers, one register
//! per DAG node (so shared subexpressions are computed once, as in the
//! generated code).
//!
//! A `Plan` is the part of the tape that some roots need, in topological
//! order; running it fills the registers of those roots. Inputs are loaded
//! from the state x = [q, q̇], the inputs u and the parameters p, in SI units.
//!
//! Nodes that depend only on constants and parameters are not in the
//! plans: `Tape::constant_plan` computes all of them at once, and the
//! model runs it only when the parameters change (a simulation calls the
//! right-hand side millions of times with the same parameters).

use lagrangen_codegen::dag::{Id, Node};
use lagrangen_codegen::program::Program;
use lagrangen_derive::Func;

/// Where an input register's value comes from.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Load {
    X(u32),
    U(u32),
    P(u32),
    Const(f64),
}

/// One operation: `dst ← op(args)`.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Op {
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
pub(crate) struct Plan {
    loads: Vec<(u32, Load)>,
    ops: Vec<Op>,
}

impl Plan {
    /// Loads plus operations.
    pub(crate) fn len(&self) -> usize {
        self.loads.len() + self.ops.len()
    }
}

/// Where a symbol of the program is loaded from, by name (`None`: unknown).
type SlotOf = dyn Fn(&str) -> Option<Load> + Send + Sync;

/// The registers' count, the argument arena, and how each name is loaded.
pub(crate) struct Tape {
    pub registers: usize,
    args: Vec<u32>,
    nodes: Vec<Node>,
    slot: Box<SlotOf>,
    /// Whether a node depends on the state or the inputs.
    varying: Vec<bool>,
    /// Products of the parameter-only factors of state-dependent products,
    /// computed with the constants (registers past the nodes'), by their
    /// factor lists.
    hoisted: rustc_hash::FxHashMap<Vec<u32>, u32>,
    /// Their operations, run at the end of the constant plan.
    hoisted_ops: Vec<Op>,
}

fn reg(id: Id) -> u32 {
    u32::try_from(id).expect("fewer than 2^32 nodes (bounded by the derivation's limits)")
}

impl Tape {
    /// `slot` maps a `Var` name to where its value comes from.
    pub fn new(program: &Program, slot: impl Fn(&str) -> Option<Load> + Send + Sync + 'static) -> Tape {
        let mut varying = vec![false; program.nodes.len()];
        for (i, n) in program.nodes.iter().enumerate() {
            varying[i] = match n {
                Node::Const(_) => false,
                Node::Var(s) => matches!(slot(s), Some(Load::X(_) | Load::U(_))),
                Node::Add(v) | Node::Mul(v) => v.iter().any(|&c| varying[c]),
                Node::Sub(a, b) | Node::Div(a, b) => varying[*a] || varying[*b],
                Node::Neg(a) | Node::Sqrt(a) | Node::Fun(_, a) => varying[*a],
            };
        }
        Tape { registers: program.nodes.len(), args: Vec::new(), nodes: program.nodes.clone(), slot: Box::new(slot), varying, hoisted: Default::default(), hoisted_ops: Vec::new() }
    }

    /// Compiles the state-dependent part of the DAG that `roots` need (the
    /// rest comes from [`Tape::constant_plan`]). An unknown name is
    /// returned as the error.
    pub fn plan(&mut self, program: &Program, roots: &[Id]) -> Result<Plan, String> {
        let ids: Vec<Id> = program.plan(roots).into_iter().filter(|&i| self.varying[i]).collect();
        self.compile(ids, roots)
    }

    /// Compiles every node of the program that depends on constants and
    /// parameters only, and the products hoisted out of the other plans;
    /// so it is compiled after them.
    pub fn constant_plan(&mut self) -> Result<Plan, String> {
        let ids: Vec<Id> = (0..self.nodes.len()).filter(|&i| !self.varying[i]).collect();
        // Every parameter-only node is read by later plans: none is fused.
        let all = ids.clone();
        let mut plan = self.compile(ids, &all)?;
        plan.ops.extend(self.hoisted_ops.iter().copied());
        self.check(&plan)?;
        Ok(plan)
    }

    /// The factor registers of the state-dependent product `v`: its
    /// parameter-only factors (two or more) replaced by one register that
    /// the constant plan computes, so that a call multiplies only once by
    /// them. (This reorders the product, a change at the last bit.)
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
            let kids: &[Id] = match &self.nodes[i] {
                Node::Add(v) | Node::Mul(v) => v,
                Node::Sub(a, b) | Node::Div(a, b) => &[*a, *b],
                Node::Neg(a) | Node::Sqrt(a) | Node::Fun(_, a) => std::slice::from_ref(a),
                Node::Const(_) | Node::Var(_) => &[],
            };
            for &c in kids {
                uses[c] += 1;
                if matches!(self.nodes[i], Node::Add(_)) {
                    used_by_sum[c] = true;
                }
            }
        }
        for &r in roots {
            uses[r] += 2;
        }
        (0..self.nodes.len()).map(|i| in_plan[i] && used_by_sum[i] && uses[i] == 1 && matches!(self.nodes[i], Node::Mul(_))).collect()
    }

    fn compile(&mut self, ids: Vec<Id>, roots: &[Id]) -> Result<Plan, String> {
        let mut plan = Plan::default();
        let fused = self.fusable(&ids, roots);
        // sin(a) and cos(a) both in the plan: one SinCos at the first of them.
        let mut trig: rustc_hash::FxHashMap<Id, (Option<Id>, Option<Id>)> = Default::default();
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
                Node::Var(name) => plan.loads.push((dst, (self.slot)(name).ok_or_else(|| name.clone())?)),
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
        self.check(&plan)?;
        Ok(plan)
    }

    /// Every register a plan reads or writes is below [`Tape::registers`],
    /// and every argument range lies in the arena: what [`Tape::run`]
    /// relies on to index without checks.
    fn check(&self, plan: &Plan) -> Result<(), String> {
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
        if good { Ok(()) } else { Err("a register of the tape lies outside the program (an internal inconsistency)".into()) }
    }

    /// Runs `plan` at (x, u, p) into `regs` (at least [`Tape::registers`] long).
    #[inline]
    pub fn run(&self, plan: &Plan, x: &[f64], u: &[f64], p: &[f64], regs: &mut [f64]) {
        for &(dst, load) in &plan.loads {
            regs[dst as usize] = match load {
                Load::X(i) => x[i as usize],
                Load::U(i) => u[i as usize],
                Load::P(i) => p[i as usize],
                Load::Const(v) => v,
            };
        }
        let args = &self.args;
        macro_rules! r {
            ($i:expr) => {
                regs[$i as usize]
            };
        }
        for op in &plan.ops {
            let (dst, v) = match *op {
                Op::Add2 { dst, a, b } => (dst, r!(a) + r!(b)),
                Op::Mul2 { dst, a, b } => (dst, r!(a) * r!(b)),
                Op::Add { dst, start, len } => {
                    let s = start as usize;
                    (dst, args[s..s + len as usize].iter().fold(0.0, |acc, &c| acc + r!(c)))
                }
                Op::Mul { dst, start, len } => {
                    let s = start as usize;
                    (dst, args[s..s + len as usize].iter().fold(1.0, |acc, &c| acc * r!(c)))
                }
                Op::Sub { dst, a, b } => (dst, r!(a) - r!(b)),
                Op::Div { dst, a, b } => (dst, r!(a) / r!(b)),
                Op::Neg { dst, a } => (dst, -r!(a)),
                Op::Sqrt { dst, a } => (dst, r!(a).sqrt()),
                Op::Sin { dst, a } => (dst, r!(a).sin()),
                Op::Cos { dst, a } => (dst, r!(a).cos()),
                Op::SinCos { s, c, a } => {
                    let (sv, cv) = r!(a).sin_cos();
                    r!(c) = cv;
                    (s, sv)
                }
                Op::SumProd { dst, start, terms } => {
                    let mut k = start as usize;
                    let mut acc = 0.0;
                    for _ in 0..terms {
                        let len = args[k] as usize;
                        acc += args[k + 1..k + 1 + len].iter().fold(1.0, |p, &c| p * r!(c));
                        k += 1 + len;
                    }
                    (dst, acc)
                }
                Op::Fun { dst, f, a } => {
                    let v = r!(a);
                    let y = match f {
                        Func::Sin => v.sin(),
                        Func::Cos => v.cos(),
                        Func::Tan => v.tan(),
                        Func::Asin => v.asin(),
                        Func::Acos => v.acos(),
                        Func::Atan => v.atan(),
                        Func::Exp => v.exp(),
                        Func::Log => v.ln(),
                    };
                    (dst, y)
                }
            };
            r!(dst) = v;
        }
    }
}
