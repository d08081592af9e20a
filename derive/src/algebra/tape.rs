//! A compiled numeric evaluator for many expressions at many points.
//!
//! [`Expr::eval`] walks a tree and looks every symbol up by name; the checks
//! of a large derivation evaluate thousands of expressions at thousands of
//! points, so they compile them once into a [`Tape`]: a flat list of
//! operations over numbered slots, with shared subexpressions (hash-consed)
//! computed once per point. Symbols become input slots in the order given.
//! [`Tape::eval_checked_lanes`] evaluates several points in one pass over
//! the tape, each lane exactly as [`Tape::eval_checked`] would.
//!
//! [`Tape::eval_checked`] detects the same real-domain violations as
//! [`Expr::eval_checked`] (even root of a negative, division by zero,
//! `asin`/`acos` outside [−1, 1], `log` of a non-positive number) but only
//! says *that* one happened; callers re-run the tree evaluator on the failing
//! expression for the message, which keeps the fast path free of strings.

use rustc_hash::FxHashMap;

use crate::algebra::expr::{Expr, Func, Rational};

/// An operation while the tape is built: the key that shares it.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
enum Op {
    Const(u64),
    Input(usize),
    Add(Vec<usize>),
    Mul(Vec<usize>),
    Pow(usize, Rational),
    Fun(Func, usize),
}

/// An operation of the built tape, over the slots before it. A sum or a
/// product names its operands as the range `start..start + len` of
/// [`Tape::args`], so that the tape is two flat arrays.
#[derive(Clone, Copy, Debug)]
enum Step {
    Const(f64),
    Input(u32),
    Add { start: u32, len: u32 },
    Mul { start: u32, len: u32 },
    Pow(u32, Rational),
    Fun(Func, u32),
}

/// Compiled expressions; see the module documentation.
#[derive(Clone, Debug)]
pub struct Tape {
    steps: Vec<Step>,
    /// The operands of the sums and products, by slot.
    args: Vec<u32>,
    outputs: Vec<usize>,
    n_inputs: usize,
}

/// Some output left the real domain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DomainLeft;

/// The tape could not be built: an expression uses a symbol that is not an input.
#[derive(Clone, Debug, PartialEq)]
pub struct UnknownSymbol(pub String);

impl Tape {
    /// Compiles `exprs`; `inputs` names the input slots, in order.
    pub fn new(inputs: &[String], exprs: &[&Expr]) -> Result<Tape, UnknownSymbol> {
        let mut b = TapeBuilder {
            ops: Vec::new(),
            memo: FxHashMap::default(),
            index: inputs.iter().enumerate().map(|(i, s)| (s.as_str(), i)).collect(),
        };
        for i in 0..inputs.len() {
            b.push(Op::Input(i));
        }
        let mut outputs = Vec::with_capacity(exprs.len());
        for e in exprs {
            outputs.push(b.compile(e)?);
        }
        let (steps, args) = flatten(b.ops);
        Ok(Tape { steps, args, outputs, n_inputs: inputs.len() })
    }

    /// Number of distinct operations (a measure of the shared size).
    pub fn len(&self) -> usize {
        self.steps.len()
    }
    pub fn is_empty(&self) -> bool {
        self.steps.is_empty()
    }

    /// A scratch buffer for [`Tape::eval_checked`].
    pub fn scratch(&self) -> Vec<f64> {
        vec![0.0; self.steps.len()]
    }

    /// A scratch buffer for [`Tape::eval_checked_lanes`] with `L` lanes.
    pub fn scratch_lanes<const L: usize>(&self) -> Vec<[f64; L]> {
        vec![[0.0; L]; self.steps.len()]
    }

    /// Evaluates every output at `inputs` (IEEE semantics) into `out`.
    pub fn eval(&self, inputs: &[f64], scratch: &mut [f64], out: &mut [f64]) {
        let _ = self.run(inputs.as_chunks::<1>().0, scratch.as_chunks_mut::<1>().0, false);
        for (o, &i) in out.iter_mut().zip(&self.outputs) {
            *o = scratch[i];
        }
    }

    /// Evaluates every output at `inputs` into `out`, or says that some
    /// output left the real domain (with the tolerance of
    /// [`Expr::eval_checked`], which tells where).
    pub fn eval_checked(&self, inputs: &[f64], scratch: &mut [f64], out: &mut [f64]) -> Result<(), DomainLeft> {
        self.run(inputs.as_chunks::<1>().0, scratch.as_chunks_mut::<1>().0, true)?;
        for (o, &i) in out.iter_mut().zip(&self.outputs) {
            *o = scratch[i];
        }
        Ok(())
    }

    /// [`Tape::eval_checked`] at `L` points at once: lane `k` of each
    /// input, scratch and output slot belongs to point `k`. Each lane gets
    /// the same values, bit for bit, as [`Tape::eval_checked`] at its
    /// point; the error says only that *some* lane left the domain (the
    /// caller finds which by evaluating the points one by one). One pass
    /// over the tape serves `L` points, which is what makes it faster.
    pub fn eval_checked_lanes<const L: usize>(
        &self,
        inputs: &[[f64; L]],
        scratch: &mut [[f64; L]],
        out: &mut [[f64; L]],
    ) -> Result<(), DomainLeft> {
        self.run(inputs, scratch, true)?;
        for (o, &i) in out.iter_mut().zip(&self.outputs) {
            *o = scratch[i];
        }
        Ok(())
    }

    fn run<const L: usize>(&self, inputs: &[[f64; L]], v: &mut [[f64; L]], checked: bool) -> Result<(), DomainLeft> {
        assert_eq!(inputs.len(), self.n_inputs, "tape input count");
        assert!(v.len() >= self.steps.len(), "tape scratch size");
        let tol = 1e-12;
        let operands = |start: u32, len: u32| &self.args[start as usize..(start + len) as usize];
        for (i, step) in self.steps.iter().enumerate() {
            v[i] = match *step {
                Step::Const(c) => [c; L],
                Step::Input(k) => inputs[k as usize],
                Step::Add { start, len } => fold(v, operands(start, len), |a, x| *a += x),
                Step::Mul { start, len } => fold(v, operands(start, len), |a, x| *a *= x),
                Step::Pow(a, e) => {
                    let x = v[a as usize];
                    if checked && x.iter().any(|&x| (e.den % 2 == 0 && x < 0.0) || (e.num < 0 && x.abs() <= f64::MIN_POSITIVE)) {
                        return Err(DomainLeft);
                    }
                    x.map(|x| crate::algebra::expr::pow_f64(x, e))
                }
                Step::Fun(f, a) => {
                    let x = v[a as usize];
                    let asin_like = matches!(f, Func::Asin | Func::Acos);
                    if checked && x.iter().any(|&x| (asin_like && x.abs() > 1.0 + tol) || (f == Func::Log && x <= 0.0)) {
                        return Err(DomainLeft);
                    }
                    x.map(|x| f.apply(if asin_like { x.clamp(-1.0, 1.0) } else { x }))
                }
            };
        }
        Ok(())
    }
}

/// The operands `args` (slots of `v`, at least one) combined lane by lane
/// from the left, as `Iterator::sum` and `product` do: `op(acc, x)` for each
/// operand after the first.
fn fold<const L: usize>(v: &[[f64; L]], args: &[u32], op: impl Fn(&mut f64, f64)) -> [f64; L] {
    let (first, rest) = args.split_first().expect("a sum or product has operands");
    let mut acc = v[*first as usize];
    for &j in rest {
        for (a, &x) in acc.iter_mut().zip(&v[j as usize]) {
            op(a, x);
        }
    }
    acc
}

/// The built operations as flat [`Step`]s and their operands.
fn flatten(ops: Vec<Op>) -> (Vec<Step>, Vec<u32>) {
    let slot = |i: usize| u32::try_from(i).expect("a tape of fewer than 2^32 operations");
    let mut args = Vec::new();
    let range = |a: &[usize], args: &mut Vec<u32>| {
        let start = slot(args.len());
        args.extend(a.iter().map(|&j| slot(j)));
        (start, slot(a.len()))
    };
    let steps = ops
        .iter()
        .map(|op| match op {
            Op::Const(bits) => Step::Const(f64::from_bits(*bits)),
            Op::Input(k) => Step::Input(slot(*k)),
            Op::Add(a) => {
                let (start, len) = range(a, &mut args);
                Step::Add { start, len }
            }
            Op::Mul(a) => {
                let (start, len) = range(a, &mut args);
                Step::Mul { start, len }
            }
            Op::Pow(a, e) => Step::Pow(slot(*a), *e),
            Op::Fun(f, a) => Step::Fun(*f, slot(*a)),
        })
        .collect();
    (steps, args)
}

struct TapeBuilder<'a> {
    ops: Vec<Op>,
    memo: FxHashMap<Op, usize>,
    index: FxHashMap<&'a str, usize>,
}

impl TapeBuilder<'_> {
    fn push(&mut self, op: Op) -> usize {
        if let Some(&i) = self.memo.get(&op) {
            return i;
        }
        self.ops.push(op.clone());
        self.memo.insert(op, self.ops.len() - 1);
        self.ops.len() - 1
    }

    fn compile(&mut self, e: &Expr) -> Result<usize, UnknownSymbol> {
        Ok(match e {
            Expr::Num(r) => self.push(Op::Const(r.to_f64().to_bits())),
            Expr::Sym(s) if s == "pi" && !self.index.contains_key("pi") => {
                self.push(Op::Const(std::f64::consts::PI.to_bits()))
            }
            Expr::Sym(s) => {
                *self.index.get(s.as_str()).ok_or_else(|| UnknownSymbol(s.to_string()))?
            }
            // The empty sum and product, which canonical forms never hold.
            Expr::Add(v) if v.is_empty() => self.push(Op::Const(0f64.to_bits())),
            Expr::Mul(v) if v.is_empty() => self.push(Op::Const(1f64.to_bits())),
            Expr::Add(v) => {
                let a = v.iter().map(|c| self.compile(c)).collect::<Result<_, _>>()?;
                self.push(Op::Add(a))
            }
            Expr::Mul(v) => {
                let a = v.iter().map(|c| self.compile(c)).collect::<Result<_, _>>()?;
                self.push(Op::Mul(a))
            }
            Expr::Pow(b, p) => {
                let a = self.compile(b)?;
                self.push(Op::Pow(a, *p))
            }
            Expr::Fun(f, b) => {
                let a = self.compile(b)?;
                self.push(Op::Fun(*f, a))
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algebra::sym::parse_expr;

    fn p(s: &str) -> Expr {
        crate::algebra::sym::run({
            let s = s.to_string();
            move || parse_expr(&s)
        })
        .unwrap()
        .unwrap()
    }

    #[test]
    fn matches_the_tree_evaluator() {
        let es = [p("a*sin(x)^2 + (a + x)^(1/2) - 3/x"), p("cos(x)*a^3 + pi"), p("asin(x/2) + log(a)")];
        let names: Vec<String> = ["a", "x"].iter().map(|s| s.to_string()).collect();
        let refs: Vec<&Expr> = es.iter().collect();
        let t = Tape::new(&names, &refs).unwrap();
        let mut scratch = t.scratch();
        let mut out = vec![0.0; 3];
        for (a, x) in [(1.3, 0.4), (2.0, -0.7), (0.5, 1.9)] {
            t.eval_checked(&[a, x], &mut scratch, &mut out).unwrap();
            for (e, o) in es.iter().zip(&out) {
                let want = e.eval(&|s| match s {
                    "a" => a,
                    "x" => x,
                    "pi" => std::f64::consts::PI,
                    _ => f64::NAN,
                });
                assert!((want - o).abs() <= 1e-14 * want.abs().max(1.0), "{e}: {want} vs {o}");
            }
        }
        // (a + x)^(1/2) with a + x < 0; asin(3/2); log(-1); 3/0.
        for at in [[1.0, -2.0], [1.0, 3.0], [-1.0, 1.5], [1.0, 0.0]] {
            assert_eq!(t.eval_checked(&at, &mut scratch, &mut out), Err(DomainLeft), "{at:?}");
        }
        assert_eq!(Tape::new(&names[..1], &refs).unwrap_err(), UnknownSymbol("x".into()));
    }

    /// Lanes give each point's values bit for bit, and fail exactly when
    /// one of their points fails on its own.
    #[test]
    fn lanes_are_the_points_one_by_one() {
        let es = [p("a*sin(x)^2 + (a + x)^(1/2) - 3/x"), p("cos(x)*a^3 + pi"), p("asin(x/2) + log(a)"), p("a*x*(a - x)^3")];
        let names: Vec<String> = ["a", "x"].iter().map(|s| s.to_string()).collect();
        let refs: Vec<&Expr> = es.iter().collect();
        let t = Tape::new(&names, &refs).unwrap();
        let mut rng = lagrangen_runtime::rng::SplitMix64::new(7);
        let (mut one, mut out1) = (t.scratch(), vec![0.0; es.len()]);
        let (mut lanes, mut out4) = (t.scratch_lanes::<4>(), vec![[0.0; 4]; es.len()]);
        let (mut failed, mut passed) = (0, 0);
        for _ in 0..400 {
            // Mostly inside the domain (a > 0, |x| < 2, a + x > 0); sometimes not.
            let pts: Vec<[f64; 2]> = (0..4).map(|_| [0.05 + 3.0 * rng.next_f64() - 0.3 * rng.next_f64().powi(8) * 10.0, 3.8 * rng.next_f64() - 1.9]).collect();
            let inputs = [pts.iter().map(|q| q[0]).collect::<Vec<_>>(), pts.iter().map(|q| q[1]).collect::<Vec<_>>()]
                .map(|v| <[f64; 4]>::try_from(v).unwrap());
            let singles: Vec<Result<Vec<f64>, DomainLeft>> = pts
                .iter()
                .map(|q| t.eval_checked(q, &mut one, &mut out1).map(|()| out1.clone()))
                .collect();
            match t.eval_checked_lanes(&inputs, &mut lanes, &mut out4) {
                Ok(()) => {
                    passed += 1;
                    for (k, single) in singles.iter().enumerate() {
                        let single = single.as_ref().expect("every lane passed, so every point does");
                        for (o, s) in out4.iter().zip(single) {
                            assert_eq!(o[k].to_bits(), s.to_bits(), "lane {k} at {:?}", pts[k]);
                        }
                    }
                }
                Err(DomainLeft) => {
                    failed += 1;
                    assert!(singles.iter().any(|s| s.is_err()), "the lanes failed but no point does: {pts:?}");
                }
            }
        }
        assert!(failed > 20 && passed > 20, "{failed} batches failed, {passed} passed: the points miss a side");
    }
}
