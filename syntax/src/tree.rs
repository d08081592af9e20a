//! The syntax tree of an expression, with the byte span of every node.
//!
//! Nodes live in one vector in the order the reader completes them: each
//! node after all of its operands, the root last. A [`NodeId`] is a
//! position in that vector, so an operand's id is smaller than its
//! parent's, and a pass over [`Tree::nodes`] in order sees every operand
//! before the node that uses it.

use crate::number::Literal;
use crate::span::Span;

/// A node of a [`Tree`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct NodeId(pub(crate) usize);

impl NodeId {
    /// Its position among the nodes, in the order they were read.
    pub fn index(self) -> usize {
        self.0
    }
}

/// A sign in front of an operand.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnaryOp {
    /// `-x`
    Minus,
    /// `+x`
    Plus,
}

/// An operator between two operands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinaryOp {
    /// `a + b`
    Add,
    /// `a - b`
    Sub,
    /// `a * b`, and `a b` where the grammar reads juxtaposition as a product
    Mul,
    /// `a / b`
    Div,
    /// `a ^ b`
    Pow,
}

/// What a node is.
#[derive(Clone, Debug, PartialEq)]
pub enum Kind {
    /// A literal.
    Number(Literal),
    /// A name, the node's span: `theta`, `pi`, `t`.
    Name,
    /// A sign and its operand.
    Unary { op: UnaryOp, operand: NodeId },
    /// Two operands and the operator between them.
    Binary { op: BinaryOp, left: NodeId, right: NodeId },
    /// An operand in parentheses; the node's span includes them.
    Group(NodeId),
    /// `name(arg, …)`: the name's span and the arguments, in order; the
    /// node's span runs from the name to the `)`.
    Call { name: Span, args: Vec<NodeId> },
}

/// A node: what it is and the text it was read from.
#[derive(Clone, Debug, PartialEq)]
pub struct Node {
    /// Its text, from its first token to its last.
    pub span: Span,
    /// What it is.
    pub kind: Kind,
}

/// A read expression.
#[derive(Clone, Debug, PartialEq)]
pub struct Tree<'t> {
    pub(crate) text: &'t str,
    pub(crate) nodes: Vec<Node>,
    pub(crate) depth: usize,
}

impl<'t> Tree<'t> {
    /// The text it was read from.
    pub fn text(&self) -> &'t str {
        self.text
    }

    /// The whole expression: the last node read. (While a
    /// [`crate::Check`] runs, the last node read so far.)
    pub fn root(&self) -> NodeId {
        NodeId(self.nodes.len().saturating_sub(1))
    }

    /// The number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether it has no node (only while the first node is being read).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The deepest nesting the reader reached: the whole expression, each
    /// parenthesis, each argument, each sign and each exponent open a level
    /// ([`crate::Bounds::max_depth`]).
    pub fn depth(&self) -> usize {
        self.depth
    }

    /// The text of a node.
    pub fn source(&self, id: NodeId) -> &'t str {
        self.nodes[id.0].span.of(self.text)
    }

    /// Every node with its id, operands before the nodes that use them.
    pub fn nodes(&self) -> impl ExactSizeIterator<Item = (NodeId, &Node)> {
        self.nodes.iter().enumerate().map(|(i, n)| (NodeId(i), n))
    }
}

impl std::ops::Index<NodeId> for Tree<'_> {
    type Output = Node;

    fn index(&self, id: NodeId) -> &Node {
        &self.nodes[id.0]
    }
}
