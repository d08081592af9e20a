//! A compiled numeric evaluator for many expressions at many points.
//!
//! [`Expr::eval`] walks a tree and looks every symbol up by name; the checks
//! of a large derivation evaluate thousands of expressions at thousands of
//! points, so they compile them once into a [`Tape`]: a flat list of
//! operations over numbered slots, with shared subexpressions (hash-consed)
//! computed once per point. Symbols become input slots in the order given.
//!
//! [`Tape::eval_checked`] detects the same real-domain violations as
//! [`Expr::eval_checked`] (even root of a negative, division by zero,
//! `asin`/`acos` outside [−1, 1], `log` of a non-positive number) but only
//! says *that* one happened; callers re-run the tree evaluator on the failing
//! expression for the message, which keeps the fast path free of strings.

use rustc_hash::FxHashMap;

use crate::algebra::expr::{Expr, Func, Rational};

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
enum Op {
    Const(u64),
    Input(usize),
    Add(Vec<usize>),
    Mul(Vec<usize>),
    Pow(usize, Rational),
    Fun(Func, usize),
}

/// Compiled expressions; see the module documentation.
#[derive(Clone, Debug)]
pub struct Tape {
    ops: Vec<Op>,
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
        Ok(Tape { ops: b.ops, outputs, n_inputs: inputs.len() })
    }

    /// Number of distinct operations (a measure of the shared size).
    pub fn len(&self) -> usize {
        self.ops.len()
    }
    pub fn is_empty(&self) -> bool {
        self.ops.is_empty()
    }

    /// A scratch buffer for [`Tape::eval_checked`].
    pub fn scratch(&self) -> Vec<f64> {
        vec![0.0; self.ops.len()]
    }

    /// Evaluates every output at `inputs` (IEEE semantics) into `out`.
    pub fn eval(&self, inputs: &[f64], scratch: &mut [f64], out: &mut [f64]) {
        let _ = self.run(inputs, scratch, false);
        for (o, &i) in out.iter_mut().zip(&self.outputs) {
            *o = scratch[i];
        }
    }

    /// Evaluates every output at `inputs` into `out`, or says that some
    /// output left the real domain (with the tolerance of
    /// [`Expr::eval_checked`], which tells where).
    pub fn eval_checked(&self, inputs: &[f64], scratch: &mut [f64], out: &mut [f64]) -> Result<(), DomainLeft> {
        self.run(inputs, scratch, true)?;
        for (o, &i) in out.iter_mut().zip(&self.outputs) {
            *o = scratch[i];
        }
        Ok(())
    }

    fn run(&self, inputs: &[f64], v: &mut [f64], checked: bool) -> Result<(), DomainLeft> {
        assert_eq!(inputs.len(), self.n_inputs, "tape input count");
        let tol = 1e-12;
        for (i, op) in self.ops.iter().enumerate() {
            v[i] = match op {
                Op::Const(bits) => f64::from_bits(*bits),
                Op::Input(k) => inputs[*k],
                Op::Add(a) => a.iter().map(|&j| v[j]).sum(),
                Op::Mul(a) => a.iter().map(|&j| v[j]).product(),
                Op::Pow(a, e) => {
                    let x = v[*a];
                    if checked && ((e.den % 2 == 0 && x < 0.0) || (e.num < 0 && x.abs() <= f64::MIN_POSITIVE)) {
                        return Err(DomainLeft);
                    }
                    crate::algebra::expr::pow_f64(x, *e)
                }
                Op::Fun(f, a) => {
                    let x = v[*a];
                    let asin_like = matches!(f, Func::Asin | Func::Acos);
                    if checked && ((asin_like && x.abs() > 1.0 + tol) || (*f == Func::Log && x <= 0.0)) {
                        return Err(DomainLeft);
                    }
                    f.apply(if asin_like { x.clamp(-1.0, 1.0) } else { x })
                }
            };
        }
        Ok(())
    }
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
}
