//! Exact partial derivatives of nodes by forward-mode differentiation
//! ([`jacobian`]), which adds the derivative nodes to the same DAG so that
//! they share its common subexpressions.
//!
//! Forward mode carries, for every node, its sparse gradient with respect
//! to the chosen variables: the cost is the DAG's size times the number of
//! variables a node depends on, so an O(N) recursion gives O(N²)
//! Jacobians. The code generator does not emit [`jacobian`] of its
//! recursive form, which as straight-line code measured slower than the
//! looped solves of the articulated-body factorization (the 50-link
//! pendulum's `rhs_and_jacobians`: 771 µs against 148 µs for the Cholesky
//! form of the time); the tests use it to check the recursion's
//! derivatives against the symbolic ones.

use crate::dag::{Dag, Id, Node, reachable};
use crate::func::Func;

/// A sparse gradient: (variable index, derivative node), sorted by index.
type Grad = Vec<(usize, Id)>;

/// Σ s_i g_i of sparse gradients, each scaled by a node (`None`: by 1).
fn combine(dag: &mut Dag, parts: &[(Option<Id>, &Grad)]) -> Grad {
    let mut by_var: std::collections::BTreeMap<usize, Vec<Id>> = std::collections::BTreeMap::new();
    for (scale, g) in parts {
        for &(k, d) in g.iter() {
            let t = match scale {
                Some(s) => dag.mul(vec![*s, d]),
                None => d,
            };
            by_var.entry(k).or_default().push(t);
        }
    }
    by_var.into_iter().map(|(k, ts)| (k, dag.add(ts))).collect()
}

/// f′(a) for a unary function at node `a` whose value is node `fa`.
fn derivative_of(dag: &mut Dag, f: Func, a: Id, fa: Id) -> Id {
    let one = dag.constant(1.0);
    match f {
        Func::Sin => dag.intern(Node::Fun(Func::Cos, a)),
        Func::Cos => {
            let s = dag.intern(Node::Fun(Func::Sin, a));
            dag.neg(s)
        }
        Func::Tan => {
            let sq = dag.mul(vec![fa, fa]);
            dag.add(vec![one, sq])
        }
        Func::Asin | Func::Acos => {
            let sq = dag.mul(vec![a, a]);
            let d = dag.sub(one, sq);
            let r = dag.intern(Node::Sqrt(d));
            let inv = dag.div(one, r);
            if f == Func::Asin { inv } else { dag.neg(inv) }
        }
        Func::Atan => {
            let sq = dag.mul(vec![a, a]);
            let d = dag.add(vec![one, sq]);
            dag.div(one, d)
        }
        Func::Exp => fa,
        Func::Log => dag.div(one, a),
    }
}

/// ∂root/∂var for every root and variable: `[r][v]`, as nodes added to
/// `dag` (the constant 0 where a root does not depend on a variable).
pub fn jacobian(dag: &mut Dag, roots: &[Id], vars: &[Id]) -> Vec<Vec<Id>> {
    let top = roots.iter().copied().max().map_or(0, |m| m + 1);
    let need = reachable(&dag.nodes, roots);
    let mut grads: Vec<Grad> = vec![Vec::new(); top];
    for id in 0..top {
        if !need[id] {
            continue;
        }
        let g = match dag.nodes[id].clone() {
            Node::Const(_) => Vec::new(),
            Node::Var(_) => match vars.iter().position(|&v| v == id) {
                Some(k) => vec![(k, dag.constant(1.0))],
                None => Vec::new(),
            },
            Node::Add(c) => {
                let parts: Vec<(Option<Id>, Grad)> = c.iter().map(|&i| (None, grads[i].clone())).collect();
                let refs: Vec<(Option<Id>, &Grad)> = parts.iter().map(|(s, g)| (*s, g)).collect();
                combine(dag, &refs)
            }
            Node::Sub(a, b) => {
                let minus = dag.constant(-1.0);
                let (ga, gb) = (grads[a].clone(), grads[b].clone());
                combine(dag, &[(None, &ga), (Some(minus), &gb)])
            }
            Node::Neg(a) => {
                let ga = grads[a].clone();
                ga.into_iter().map(|(k, d)| (k, dag.neg(d))).collect()
            }
            Node::Mul(c) => {
                // Σ_i (Π_{j≠i} c_j) ∂c_i.
                let mut parts: Vec<(Option<Id>, Grad)> = Vec::new();
                for (i, &ci) in c.iter().enumerate() {
                    if grads[ci].is_empty() {
                        continue;
                    }
                    let others: Vec<Id> = c.iter().enumerate().filter(|&(j, _)| j != i).map(|(_, &x)| x).collect();
                    let p = dag.mul(others);
                    parts.push((Some(p), grads[ci].clone()));
                }
                let refs: Vec<(Option<Id>, &Grad)> = parts.iter().map(|(s, g)| (*s, g)).collect();
                combine(dag, &refs)
            }
            Node::Div(a, b) => {
                // (∂a − (a/b) ∂b) / b.
                let inv = {
                    let one = dag.constant(1.0);
                    dag.div(one, b)
                };
                let minus_q = {
                    let q = dag.mul(vec![id, inv]);
                    dag.neg(q)
                };
                let (ga, gb) = (grads[a].clone(), grads[b].clone());
                combine(dag, &[(Some(inv), &ga), (Some(minus_q), &gb)])
            }
            Node::Sqrt(a) => {
                // ∂a / (2 √a).
                let two = dag.constant(2.0);
                let den = dag.mul(vec![two, id]);
                let one = dag.constant(1.0);
                let s = dag.div(one, den);
                let ga = grads[a].clone();
                combine(dag, &[(Some(s), &ga)])
            }
            Node::Fun(f, a) => {
                let s = derivative_of(dag, f, a, id);
                let ga = grads[a].clone();
                combine(dag, &[(Some(s), &ga)])
            }
        };
        grads[id] = g;
    }
    let zero = dag.constant(0.0);
    roots
        .iter()
        .map(|&r| {
            let mut row = vec![zero; vars.len()];
            for &(k, d) in &grads[r] {
                row[k] = d;
            }
            row
        })
        .collect()
}
