//! The lowered DAG printed as Rust tokens.
//!
//! The derivation's expressions are lowered into lagrangen-ir's hash-consed
//! DAG of machine operations (`lagrangen_derive::lower`), so a
//! sub-expression that occurs in several outputs of one function is
//! computed once; here its nodes become `let` statements and expressions,
//! with `sin`/`cos` of the same argument from one `sin_cos` call.
//!
//! Hygiene: every name the emitter introduces starts with an underscore
//! (`_t3`, `_s1`/`_c1`, and in the module emitter `_m0_0`, `_l0_0`, `_z0_0`,
//! the arguments rebound as `_x`, `_u`, `_p`, `_q`, the math shim `_m`),
//! and model names match `[a-z][a-z0-9_]*`, so no model name can shadow
//! one of ours or be shadowed by it: by construction, not by a list of
//! reserved words.

use lagrangen_ir::dag::for_children;
use lagrangen_ir::Func;
use proc_macro2::{Delimiter, Group, Ident, Span, TokenStream, TokenTree};
use quote::quote;

pub use lagrangen_ir::{Id, Node, reachable};

/// The DAG under construction: lagrangen-ir's DAG with the lowering of the
/// derivation's expressions into it (`lower`), and its methods.
pub use lagrangen_derive::lower::Lowering as Dag;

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
pub fn emit(dag: &lagrangen_ir::Dag, roots: &[Id]) -> Emitted {
    emit_with(dag, roots, true)
}

/// Like [`emit`], but a root that nothing else uses is returned as an
/// expression instead of being bound (for a function that returns it
/// directly: no `let x = …; x`).
pub fn emit_inline(dag: &lagrangen_ir::Dag, roots: &[Id]) -> Emitted {
    emit_with(dag, roots, false)
}

/// [`emit`] (`bind_roots`: every root gets a `let`) or [`emit_inline`]:
/// the nodes reachable from `roots` in id order, which is dependency
/// order, each a leaf, half of a `sin_cos` pair, or an expression of its
/// children.
fn emit_with(dag: &lagrangen_ir::Dag, roots: &[Id], bind_roots: bool) -> Emitted {
    let (uses, live) = use_counts(&dag.nodes, roots, bind_roots);
    let trig_pairs = sin_cos_pairs(&dag.nodes, &live);
    let mut e = Emitter::new(&dag.nodes, uses, trig_pairs);
    for id in (0..dag.nodes.len()).filter(|&id| live[id]) {
        e.node(id);
    }
    e.finish(roots)
}

/// How many times each node is used by the nodes reachable from `roots`
/// (and once more per root when `bind_roots`), and whether it is
/// reachable: a node used more than once is bound to a `let`.
fn use_counts(nodes: &[Node], roots: &[Id], bind_roots: bool) -> (Vec<usize>, Vec<bool>) {
    let n = nodes.len();
    let mut uses = vec![0usize; n];
    let mut live = vec![false; n];
    let mut stack: Vec<Id> = roots.to_vec();
    while let Some(id) = stack.pop() {
        uses[id] += 1;
        if live[id] {
            continue;
        }
        live[id] = true;
        for_children(&nodes[id], |c| stack.push(c));
    }
    if bind_roots {
        for &r in roots {
            uses[r] += 1;
        }
    }
    (uses, live)
}

/// The reachable (`live`) `sin` and `cos` nodes, by argument: `[a]` is
/// (sin a, cos a), each if there is one. A pair is emitted as one
/// `sin_cos` call.
fn sin_cos_pairs(nodes: &[Node], live: &[bool]) -> Vec<(Option<Id>, Option<Id>)> {
    let mut pairs: Vec<(Option<Id>, Option<Id>)> = vec![(None, None); nodes.len()];
    for (id, _) in live.iter().enumerate().filter(|(_, l)| **l) {
        match nodes[id] {
            Node::Fun(Func::Sin, a) => pairs[a].0 = Some(id),
            Node::Fun(Func::Cos, a) => pairs[a].1 = Some(id),
            _ => {}
        }
    }
    pairs
}

/// The state of one emission: the tokens of each emitted node, the `let`
/// statements so far and the operations counted.
///
/// A node used once is moved into its user; a node used more than once is
/// bound to a `let` (or is a leaf), so its tokens are one identifier or
/// literal and cheap to clone. Expressions are concatenated by moving
/// streams, never by interpolating them into `quote!` (which copies every
/// token of the interpolated stream, quadratic in the nesting depth).
struct Emitter<'a> {
    nodes: &'a [Node],
    uses: Vec<usize>,
    trig_pairs: Vec<(Option<Id>, Option<Id>)>,
    /// Per argument, whether its `sin_cos` pair has been emitted.
    done_pairs: Vec<bool>,
    bound: Vec<Option<TokenStream>>,
    stmts: Vec<TokenStream>,
    vars: Vec<String>,
    /// The number of names introduced (`_t{k}`, `_s{k}`/`_c{k}`).
    counter: usize,
    ops: OpCount,
    plus: TokenStream,
    minus: TokenStream,
    times: TokenStream,
    over: TokenStream,
}

impl<'a> Emitter<'a> {
    fn new(nodes: &'a [Node], uses: Vec<usize>, trig_pairs: Vec<(Option<Id>, Option<Id>)>) -> Emitter<'a> {
        let n = nodes.len();
        Emitter {
            nodes,
            uses,
            trig_pairs,
            done_pairs: vec![false; n],
            bound: vec![None; n],
            stmts: Vec::new(),
            vars: Vec::new(),
            counter: 0,
            ops: OpCount::default(),
            plus: quote!(+),
            minus: quote!(-),
            times: quote!(*),
            over: quote!(/),
        }
    }

    /// Emits node `id`, whose children are emitted: a variable or constant
    /// stands for itself, a `sin` or `cos` with a partner on the same
    /// argument is one of the pair's names ([`Emitter::sin_cos`]), anything
    /// else is its expression ([`Emitter::expression`]), bound to a `let`
    /// when it is used more than once.
    fn node(&mut self, id: Id) {
        let nodes = self.nodes;
        match &nodes[id] {
            Node::Var(s) => {
                self.vars.push(s.clone());
                let i = ident(s);
                self.bound[id] = Some(quote!(#i));
                return;
            }
            Node::Const(b) => {
                self.bound[id] = Some(lit(f64::from_bits(*b)));
                return;
            }
            Node::Fun(Func::Sin | Func::Cos, a) => {
                if let (Some(s), Some(c)) = self.trig_pairs[*a] {
                    self.sin_cos(*a, s, c);
                    return;
                }
            }
            _ => {}
        }
        let expr = self.expression(&nodes[id]);
        if self.uses[id] > 1 {
            let t = ident(&format!("_t{}", self.counter));
            self.counter += 1;
            let mut stmt = quote!(let #t =);
            stmt.extend([expr, quote!(;)]);
            self.stmts.push(stmt);
            self.bound[id] = Some(quote!(#t));
        } else {
            self.bound[id] = Some(expr);
        }
    }

    /// `let (_s{k}, _c{k}) = _m::sin_cos(a);` for the nodes `s` = sin a and
    /// `c` = cos a, the first time either is met.
    fn sin_cos(&mut self, a: Id, s: Id, c: Id) {
        if self.done_pairs[a] {
            return;
        }
        self.done_pairs[a] = true;
        let arg = self.child(a);
        let (si, ci) = (ident(&format!("_s{}", self.counter)), ident(&format!("_c{}", self.counter)));
        self.counter += 1;
        self.stmts.push(quote!(let (#si, #ci) = _m::sin_cos(#arg);));
        self.ops.trig += 1;
        self.bound[s] = Some(quote!(#si));
        self.bound[c] = Some(quote!(#ci));
    }

    /// The expression of an operation `node` on its emitted children, with
    /// its operations counted.
    fn expression(&mut self, node: &Node) -> TokenStream {
        match node {
            Node::Add(v) => {
                self.ops.adds += v.len() - 1;
                let parts: Vec<TokenStream> = v.iter().map(|&c| self.child(c)).collect();
                joined(parts, &self.plus)
            }
            Node::Sub(a, c) => {
                self.ops.adds += 1;
                let x = self.child(*a);
                let y = self.operand(*c);
                joined([x, y], &self.minus)
            }
            Node::Mul(v) => {
                self.ops.muls += v.len() - 1;
                let parts: Vec<TokenStream> = v.iter().map(|&c| self.operand(c)).collect();
                joined(parts, &self.times)
            }
            Node::Div(a, c) => {
                self.ops.divs += 1;
                let x = self.operand(*a);
                let y = self.operand(*c);
                joined([x, y], &self.over)
            }
            Node::Neg(a) => {
                let mut t = self.minus.clone();
                t.extend(self.operand(*a));
                t
            }
            Node::Sqrt(a) => {
                self.ops.sqrts += 1;
                let x = self.child(*a);
                call(quote!(_m::sqrt), x)
            }
            Node::Fun(f, a) => {
                self.ops.trig += 1;
                let x = self.child(*a);
                let name = ident(f.name());
                call(quote!(_m::#name), x)
            }
            Node::Var(_) | Node::Const(_) => unreachable!("leaves are emitted by `node`"),
        }
    }

    /// The tokens of child `c` ([`take`]).
    fn child(&mut self, c: Id) -> TokenStream {
        take(&mut self.bound, &self.uses, c)
    }

    /// The tokens of child `c` as an operand of `*`, `/`, `-` (right) or
    /// unary minus: parenthesized when it is an inlined sum, difference,
    /// negation, product or quotient, or a negative constant.
    fn operand(&mut self, c: Id) -> TokenStream {
        let t = self.child(c);
        match self.nodes[c] {
            Node::Add(_) | Node::Sub(..) | Node::Neg(_) if self.uses[c] <= 1 => parenthesized(t),
            Node::Mul(_) | Node::Div(..) if self.uses[c] <= 1 => parenthesized(t),
            Node::Const(bits) if f64::from_bits(bits) < 0.0 => parenthesized(t),
            _ => t,
        }
    }

    /// The result: the statements, one expression per root, the operation
    /// count and the names of the variables used (sorted, once each).
    fn finish(self, roots: &[Id]) -> Emitted {
        let Emitter { stmts, mut vars, ops, bound, .. } = self;
        vars.sort();
        vars.dedup();
        let outputs = roots.iter().map(|r| bound[*r].clone().expect("every root is emitted")).collect();
        Emitted { stmts, outputs, ops, vars }
    }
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
