//! The expression reader: text → [`Tree`], by recursive descent.
//!
//! ```text
//! sum     := product (('+' | '-') product)*
//! product := unary (('*' | '/') unary)*          juxtaposition too, if the grammar says so
//! unary   := ('-' | '+') unary | power
//! power   := primary ('^' unary)?                so a^b^c is a^(b^c), -2^2 is -(2^2), 2^-1 is read
//! primary := number | name | name '(' sum (',' sum)* ')' | '(' sum ')'
//! ```
//!
//! The reader is bounded by the caller ([`Bounds`]): each sum (the whole
//! text, each parenthesis, each argument), each sign and each exponent
//! opens a level of nesting, and the reader refuses to go deeper than
//! `max_depth` levels, so its recursion stays within a few frames per
//! level; and it stops at the node after `max_nodes`. Its work is linear in
//! the length of the text.
//!
//! A [`Check`] sees each node as soon as it is complete, in text order, and
//! can refuse it: a caller's own errors then come in the same order as the
//! reader's, the first one in the text first.

use std::convert::Infallible;

use crate::error::{ErrorKind, ReadError, Rejected};
use crate::span::Span;
use crate::token::{Lexer, Token};
use crate::tree::{BinaryOp, Kind, Node, NodeId, Tree, UnaryOp};

/// The choices between the expression languages that the reader reads.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Grammar {
    /// An operand directly after another (`2 x`, `2(x+1)`, `2 sin(x)`) is a
    /// product. Without it, the expression ends there.
    pub implicit_product: bool,
    /// A call takes several arguments separated by commas; without it, a
    /// call takes one and a comma ends it early.
    pub multiple_arguments: bool,
}

/// The most a reader does for one text.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Bounds {
    /// The deepest nesting (see [`Tree::depth`]).
    pub max_depth: usize,
    /// The most nodes.
    pub max_nodes: usize,
}

/// A caller's own rules, applied while the reader reads.
pub trait Check {
    /// Why the check refuses a part of the text.
    type Error;

    /// A call of the function `name` begins; its arguments are not read yet.
    fn call(&mut self, tree: &Tree<'_>, name: Span) -> Result<(), Self::Error> {
        let _ = (tree, name);
        Ok(())
    }

    /// The node `id` is complete, and so are its operands (the tree holds
    /// the nodes read so far). It is checked before it counts against
    /// [`Bounds::max_nodes`].
    fn node(&mut self, tree: &Tree<'_>, id: NodeId) -> Result<(), Self::Error>;
}

/// The check that accepts everything.
struct Accept;

impl Check for Accept {
    type Error = Infallible;

    fn node(&mut self, _: &Tree<'_>, _: NodeId) -> Result<(), Infallible> {
        Ok(())
    }
}

/// Reads `text` as one expression of `grammar`, within `bounds`.
pub fn read<'t>(text: &'t str, grammar: Grammar, bounds: Bounds) -> Result<Tree<'t>, ReadError> {
    read_checked(text, grammar, bounds, &mut Accept).map_err(|r| match r {
        Rejected::Syntax(e) => e,
        Rejected::Check(never) => match never {},
    })
}

/// Reads `text` as [`read`] does, with `check` applied to each part as it
/// is read; the first error in the text is the one returned.
pub fn read_checked<'t, C: Check>(text: &'t str, grammar: Grammar, bounds: Bounds, check: &mut C) -> Result<Tree<'t>, Rejected<C::Error>> {
    let mut r = Reader { lexer: Lexer::new(text), tree: Tree { text, nodes: Vec::new(), depth: 0 }, grammar, bounds, depth: 0, check };
    let (first, _) = r.lexer.peek();
    if first == Token::End {
        return Err(r.error(ErrorKind::Empty, Span::new(0, text.len())));
    }
    r.sum()?;
    match r.lexer.peek() {
        (Token::End, _) => Ok(r.tree),
        (Token::Close, at) => Err(r.error(ErrorKind::UnmatchedClose, at)),
        (_, at) => {
            let quoted = text[at.start..].chars().take(20).collect();
            Err(r.error(ErrorKind::Trailing { quoted }, Span::new(at.start, text.len())))
        }
    }
}

/// A node read, or why not.
type Read<E> = Result<NodeId, Rejected<E>>;

/// The reading of one text: its tokens, the tree so far, the current
/// nesting and the caller's check.
struct Reader<'t, 'c, C: Check> {
    lexer: Lexer<'t>,
    tree: Tree<'t>,
    grammar: Grammar,
    bounds: Bounds,
    depth: usize,
    check: &'c mut C,
}

impl<C: Check> Reader<'_, '_, C> {
    fn error(&self, kind: ErrorKind, span: Span) -> Rejected<C::Error> {
        Rejected::Syntax(ReadError { kind, span })
    }

    fn span(&self, id: NodeId) -> Span {
        self.tree[id].span
    }

    /// Adds a complete node: checked, then counted.
    fn push(&mut self, span: Span, kind: Kind) -> Read<C::Error> {
        let id = NodeId(self.tree.nodes.len());
        self.tree.nodes.push(Node { span, kind });
        self.check.node(&self.tree, id).map_err(Rejected::Check)?;
        if self.tree.nodes.len() > self.bounds.max_nodes {
            return Err(self.error(ErrorKind::TooLarge { limit: self.bounds.max_nodes }, span));
        }
        Ok(id)
    }

    /// Opens a level of nesting; [`Reader::leave`] closes it.
    fn enter(&mut self) -> Result<(), Rejected<C::Error>> {
        self.depth += 1;
        self.tree.depth = self.tree.depth.max(self.depth);
        if self.depth > self.bounds.max_depth {
            let (_, at) = self.lexer.peek();
            return Err(self.error(ErrorKind::TooDeep { limit: self.bounds.max_depth }, at));
        }
        Ok(())
    }

    fn leave(&mut self) {
        self.depth -= 1;
    }

    fn binary(&mut self, op: BinaryOp, left: NodeId, right: NodeId) -> Read<C::Error> {
        let span = self.span(left).to(self.span(right));
        self.push(span, Kind::Binary { op, left, right })
    }

    fn sum(&mut self) -> Read<C::Error> {
        self.enter()?;
        let mut acc = self.product()?;
        loop {
            let op = match self.lexer.peek().0 {
                Token::Plus => BinaryOp::Add,
                Token::Minus => BinaryOp::Sub,
                _ => break,
            };
            self.lexer.bump();
            let right = self.product()?;
            acc = self.binary(op, acc, right)?;
        }
        self.leave();
        Ok(acc)
    }

    fn product(&mut self) -> Read<C::Error> {
        let mut acc = self.unary()?;
        loop {
            let op = match self.lexer.peek().0 {
                Token::Star => BinaryOp::Mul,
                Token::Slash => BinaryOp::Div,
                Token::Number(_) | Token::Malformed(_) | Token::Name | Token::Open if self.grammar.implicit_product => {
                    let right = self.unary()?;
                    acc = self.binary(BinaryOp::Mul, acc, right)?;
                    continue;
                }
                _ => break,
            };
            self.lexer.bump();
            let right = self.unary()?;
            acc = self.binary(op, acc, right)?;
        }
        Ok(acc)
    }

    fn unary(&mut self) -> Read<C::Error> {
        let (token, at) = self.lexer.peek();
        let op = match token {
            Token::Minus => UnaryOp::Minus,
            Token::Plus => UnaryOp::Plus,
            _ => return self.power(),
        };
        self.lexer.bump();
        self.enter()?;
        let operand = self.unary()?;
        self.leave();
        let span = at.to(self.span(operand));
        self.push(span, Kind::Unary { op, operand })
    }

    fn power(&mut self) -> Read<C::Error> {
        let base = self.primary()?;
        if self.lexer.peek().0 != Token::Caret {
            return Ok(base);
        }
        self.lexer.bump();
        self.enter()?;
        let exponent = self.unary()?;
        self.leave();
        self.binary(BinaryOp::Pow, base, exponent)
    }

    fn primary(&mut self) -> Read<C::Error> {
        let (token, at) = self.lexer.peek();
        match token {
            Token::Number(lit) => {
                self.lexer.bump();
                self.push(at, Kind::Number(lit))
            }
            Token::Malformed(m) => {
                let number = m.span.of(self.tree.text).to_owned();
                Err(self.error(ErrorKind::MalformedNumber { number, problem: m.problem }, m.span))
            }
            Token::Name => {
                self.lexer.bump();
                if self.lexer.peek().0 == Token::Open { self.call(at) } else { self.push(at, Kind::Name) }
            }
            Token::Open => {
                self.lexer.bump();
                let inner = self.sum()?;
                let (close, end) = self.lexer.peek();
                if close != Token::Close {
                    return Err(self.error(ErrorKind::MissingClose, at));
                }
                self.lexer.bump();
                self.push(at.to(end), Kind::Group(inner))
            }
            Token::End => Err(self.error(ErrorKind::EndsEarly, at)),
            other => Err(self.error(ErrorKind::Unexpected(other.char().unwrap_or(char::REPLACEMENT_CHARACTER)), at)),
        }
    }

    /// `name(arg, …)`, from the `(`.
    fn call(&mut self, name: Span) -> Read<C::Error> {
        self.check.call(&self.tree, name).map_err(Rejected::Check)?;
        self.lexer.bump();
        let mut args = vec![self.sum()?];
        while self.grammar.multiple_arguments && self.lexer.peek().0 == Token::Comma {
            self.lexer.bump();
            args.push(self.sum()?);
        }
        let (close, end) = self.lexer.peek();
        if close != Token::Close {
            let function = name.of(self.tree.text).to_owned();
            return Err(self.error(ErrorKind::MissingCallClose { function }, name));
        }
        self.lexer.bump();
        self.push(name.to(end), Kind::Call { name, args })
    }
}
