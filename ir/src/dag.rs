//! The DAG of machine operations.
//!
//! Nodes are hash-consed: interning a node that exists returns its id, so
//! a subexpression that occurs in several places is one node, computed
//! once by every evaluator and printed once by the code generator. Ids are
//! topological: a node's children have smaller ids, so one pass in id
//! order evaluates everything.
//!
//! The constructors fold the identities that cost nothing to see (x + 0,
//! x·1, x·0, −(−x), a negated constant), and keep sums and products with
//! their operands sorted by id, so that equal sums are one node.

use rustc_hash::FxHashMap;

use crate::func::Func;

/// A node's index in [`Dag::nodes`].
pub type Id = usize;

/// One operation of the DAG, over the nodes before it.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    /// A literal, as the bits of an f64.
    Const(u64),
    /// A named input value: a coordinate, a velocity `<q>_dot`, an input or
    /// a parameter, which the evaluator or the printed code supplies.
    Var(String),
    /// The sum of two or more nodes.
    Add(Vec<Id>),
    /// a − b.
    Sub(Id, Id),
    /// The product of two or more nodes.
    Mul(Vec<Id>),
    /// a / b.
    Div(Id, Id),
    /// −a.
    Neg(Id),
    /// √a.
    Sqrt(Id),
    /// f(a).
    Fun(Func, Id),
}

/// The hash-consed DAG; see the module documentation.
#[derive(Clone, Debug, Default)]
pub struct Dag {
    /// The nodes, in topological order.
    pub nodes: Vec<Node>,
    index: FxHashMap<Node, Id>,
}

impl Dag {
    /// An empty DAG.
    pub fn new() -> Dag {
        Dag::default()
    }

    /// The id of `n`, added if it is new.
    pub fn intern(&mut self, n: Node) -> Id {
        if let Some(&id) = self.index.get(&n) {
            return id;
        }
        let id = self.nodes.len();
        self.nodes.push(n.clone());
        self.index.insert(n, id);
        id
    }

    /// The literal `v`.
    pub fn constant(&mut self, v: f64) -> Id {
        self.intern(Node::Const(v.to_bits()))
    }

    /// The input value named `name`.
    pub fn var(&mut self, name: &str) -> Id {
        self.intern(Node::Var(name.to_owned()))
    }

    /// The value of a constant node.
    pub fn const_value(&self, id: Id) -> Option<f64> {
        match self.nodes[id] {
            Node::Const(b) => Some(f64::from_bits(b)),
            _ => None,
        }
    }

    /// Σ v (0 when empty), without zero terms.
    pub fn add(&mut self, mut v: Vec<Id>) -> Id {
        v.retain(|&i| self.const_value(i) != Some(0.0));
        v.sort_unstable();
        match v.len() {
            0 => self.constant(0.0),
            1 => v[0],
            _ => self.intern(Node::Add(v)),
        }
    }

    /// a − b.
    pub fn sub(&mut self, a: Id, b: Id) -> Id {
        if self.const_value(b) == Some(0.0) {
            return a;
        }
        if self.const_value(a) == Some(0.0) {
            return self.neg(b);
        }
        self.intern(Node::Sub(a, b))
    }

    /// Π v (1 when empty), without unit factors; 0 if a factor is 0.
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

    /// a / b.
    pub fn div(&mut self, a: Id, b: Id) -> Id {
        if self.const_value(b) == Some(1.0) {
            return a;
        }
        self.intern(Node::Div(a, b))
    }

    /// −a.
    pub fn neg(&mut self, a: Id) -> Id {
        if let Node::Neg(x) = self.nodes[a] {
            return x;
        }
        if let Some(c) = self.const_value(a) {
            return self.constant(-c);
        }
        self.intern(Node::Neg(a))
    }

    /// √a.
    pub fn sqrt(&mut self, a: Id) -> Id {
        self.intern(Node::Sqrt(a))
    }

    /// f(a).
    pub fn fun(&mut self, f: Func, a: Id) -> Id {
        self.intern(Node::Fun(f, a))
    }

    /// xⁿ for an integer n ≥ 1 by repeated squaring (x², x⁴, … shared).
    pub fn powi(&mut self, x: Id, n: u32) -> Id {
        assert!(n >= 1, "powi needs n ≥ 1");
        if n == 1 {
            return x;
        }
        let half = self.powi(x, n / 2);
        let sq = self.mul(vec![half, half]);
        if n % 2 == 1 { self.mul(vec![sq, x]) } else { sq }
    }
}

/// Which of `nodes` the `roots` depend on, themselves included (`nodes` in
/// topological order, as [`Dag::nodes`] and [`crate::Program::nodes`] are).
pub fn reachable(nodes: &[Node], roots: &[Id]) -> Vec<bool> {
    let mut need = vec![false; nodes.len()];
    let mut stack: Vec<Id> = roots.to_vec();
    while let Some(i) = stack.pop() {
        if !std::mem::replace(&mut need[i], true) {
            for_children(&nodes[i], |c| stack.push(c));
        }
    }
    need
}

/// Calls `f` with each child of `n`, in order.
pub fn for_children(n: &Node, mut f: impl FnMut(Id)) {
    match n {
        Node::Add(v) | Node::Mul(v) => v.iter().for_each(|&c| f(c)),
        Node::Sub(a, b) | Node::Div(a, b) => {
            f(*a);
            f(*b);
        }
        Node::Neg(a) | Node::Sqrt(a) | Node::Fun(_, a) => f(*a),
        Node::Const(_) | Node::Var(_) => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_expressions_are_one_node_and_identities_fold() {
        let mut d = Dag::new();
        let (x, y) = (d.var("x"), d.var("y"));
        let a = d.add(vec![x, y]);
        let b = d.add(vec![y, x]);
        assert_eq!(a, b, "sums are sorted, so x + y is y + x");
        let zero = d.constant(0.0);
        let one = d.constant(1.0);
        assert_eq!(d.add(vec![x, zero]), x);
        assert_eq!(d.mul(vec![x, one]), x);
        assert_eq!(d.mul(vec![x, zero]), zero);
        let n = d.neg(x);
        assert_eq!(d.neg(n), x);
        let c = d.constant(2.0);
        let m = d.neg(c);
        assert_eq!(d.const_value(m), Some(-2.0));
        // x⁵ = (x²)²·x: x² and x⁴ are nodes of their own.
        let before = d.nodes.len();
        let p5 = d.powi(x, 5);
        assert_eq!(d.nodes.len(), before + 3);
        assert!(matches!(d.nodes[p5], Node::Mul(_)));
        let need = reachable(&d.nodes, &[a]);
        assert!(need[x] && need[y] && need[a] && !need[p5]);
    }
}
