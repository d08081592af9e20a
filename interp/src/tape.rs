//! A flat register tape: the lowered DAG of [`lagrangen_codegen::program`]
//! compiled into a list of operations on numbered registers, one register
//! per DAG node (so shared subexpressions are computed once, as in the
//! generated code).
//!
//! A [`Plan`] is the part of the tape that some roots need, in topological
//! order; running it fills the registers of those roots. Inputs are loaded
//! from the state x = [q, q̇], the inputs u and the parameters p, in SI units.
//!
//! Nodes that depend only on constants and parameters are not in the
//! plans: [`Tape::constant_plan`] computes all of them at once, and the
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
    Fun { dst: u32, f: Func, a: u32 },
}

/// The operations that some roots need.
#[derive(Clone, Debug, Default)]
pub(crate) struct Plan {
    loads: Vec<(u32, Load)>,
    ops: Vec<Op>,
}

/// The registers' count, the argument arena, and how each name is loaded.
pub(crate) struct Tape {
    pub registers: usize,
    args: Vec<u32>,
    nodes: Vec<Node>,
    slot: Box<dyn Fn(&str) -> Option<Load> + Send + Sync>,
    /// Whether a node depends on the state or the inputs.
    varying: Vec<bool>,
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
        Tape { registers: program.nodes.len(), args: Vec::new(), nodes: program.nodes.clone(), slot: Box::new(slot), varying }
    }

    /// Compiles the state-dependent part of the DAG that `roots` need (the
    /// rest comes from [`Tape::constant_plan`]). An unknown name is
    /// returned as the error.
    pub fn plan(&mut self, program: &Program, roots: &[Id]) -> Result<Plan, String> {
        let ids: Vec<Id> = program.plan(roots).into_iter().filter(|&i| self.varying[i]).collect();
        self.compile(ids)
    }

    /// Compiles every node of the program that depends on constants and
    /// parameters only.
    pub fn constant_plan(&mut self) -> Result<Plan, String> {
        let ids: Vec<Id> = (0..self.nodes.len()).filter(|&i| !self.varying[i]).collect();
        self.compile(ids)
    }

    fn compile(&mut self, ids: Vec<Id>) -> Result<Plan, String> {
        let mut plan = Plan::default();
        for i in ids {
            let dst = reg(i);
            match &self.nodes[i] {
                Node::Const(bits) => plan.loads.push((dst, Load::Const(f64::from_bits(*bits)))),
                Node::Var(name) => plan.loads.push((dst, (self.slot)(name).ok_or_else(|| name.clone())?)),
                Node::Add(v) | Node::Mul(v) => {
                    let is_add = matches!(self.nodes[i], Node::Add(_));
                    let op = match (v.as_slice(), is_add) {
                        ([a, b], true) => Op::Add2 { dst, a: reg(*a), b: reg(*b) },
                        ([a, b], false) => Op::Mul2 { dst, a: reg(*a), b: reg(*b) },
                        _ => {
                            let start = reg(self.args.len());
                            self.args.extend(v.iter().map(|&c| reg(c)));
                            let len = reg(v.len());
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
        Ok(plan)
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
        for op in &plan.ops {
            match *op {
                Op::Add2 { dst, a, b } => regs[dst as usize] = regs[a as usize] + regs[b as usize],
                Op::Mul2 { dst, a, b } => regs[dst as usize] = regs[a as usize] * regs[b as usize],
                Op::Add { dst, start, len } => {
                    let s = start as usize;
                    let mut acc = 0.0;
                    for &c in &args[s..s + len as usize] {
                        acc += regs[c as usize];
                    }
                    regs[dst as usize] = acc;
                }
                Op::Mul { dst, start, len } => {
                    let s = start as usize;
                    let mut acc = 1.0;
                    for &c in &args[s..s + len as usize] {
                        acc *= regs[c as usize];
                    }
                    regs[dst as usize] = acc;
                }
                Op::Sub { dst, a, b } => regs[dst as usize] = regs[a as usize] - regs[b as usize],
                Op::Div { dst, a, b } => regs[dst as usize] = regs[a as usize] / regs[b as usize],
                Op::Neg { dst, a } => regs[dst as usize] = -regs[a as usize],
                Op::Sqrt { dst, a } => regs[dst as usize] = regs[a as usize].sqrt(),
                Op::Sin { dst, a } => regs[dst as usize] = regs[a as usize].sin(),
                Op::Cos { dst, a } => regs[dst as usize] = regs[a as usize].cos(),
                Op::Fun { dst, f, a } => {
                    let v = regs[a as usize];
                    regs[dst as usize] = match f {
                        Func::Sin => v.sin(),
                        Func::Cos => v.cos(),
                        Func::Tan => v.tan(),
                        Func::Asin => v.asin(),
                        Func::Acos => v.acos(),
                        Func::Atan => v.atan(),
                        Func::Exp => v.exp(),
                        Func::Log => v.ln(),
                    };
                }
            }
        }
    }
}
