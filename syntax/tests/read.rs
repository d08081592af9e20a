//! The expression reader against trees built by hand: precedence,
//! associativity, spans, the two grammars, the bounds just below and just
//! above, the caller's check, and malformed text.

use lagrangen_syntax::{
    BinaryOp, Bounds, Check, ErrorKind, Grammar, Kind, NodeId, Problem, ReadError, Rejected, Span, Tree, UnaryOp, first_foreign_char, read,
    read_checked,
};

/// The shape of a tree, built by hand in the tests.
#[derive(Debug, PartialEq)]
enum S {
    Num(f64),
    Name(String),
    Neg(Box<S>),
    Pos(Box<S>),
    Bin(char, Box<S>, Box<S>),
    Group(Box<S>),
    Call(String, Vec<S>),
}

fn n(v: f64) -> S {
    S::Num(v)
}
fn v(name: &str) -> S {
    S::Name(name.into())
}
fn neg(a: S) -> S {
    S::Neg(Box::new(a))
}
fn pos(a: S) -> S {
    S::Pos(Box::new(a))
}
fn b(op: char, l: S, r: S) -> S {
    S::Bin(op, Box::new(l), Box::new(r))
}
fn g(a: S) -> S {
    S::Group(Box::new(a))
}
fn call(name: &str, args: Vec<S>) -> S {
    S::Call(name.into(), args)
}

fn shape(t: &Tree<'_>, id: NodeId) -> S {
    match &t[id].kind {
        Kind::Number(l) => S::Num(l.value),
        Kind::Name => S::Name(t.source(id).into()),
        Kind::Unary { op: UnaryOp::Minus, operand } => neg(shape(t, *operand)),
        Kind::Unary { op: UnaryOp::Plus, operand } => pos(shape(t, *operand)),
        Kind::Binary { op, left, right } => {
            let c = match op {
                BinaryOp::Add => '+',
                BinaryOp::Sub => '-',
                BinaryOp::Mul => '*',
                BinaryOp::Div => '/',
                BinaryOp::Pow => '^',
            };
            b(c, shape(t, *left), shape(t, *right))
        }
        Kind::Group(inner) => g(shape(t, *inner)),
        Kind::Call { name, args } => S::Call(name.of(t.text()).into(), args.iter().map(|a| shape(t, *a)).collect()),
    }
}

const WIDE: Bounds = Bounds { max_depth: 100, max_nodes: 1000 };
/// The grammar of mechanism-file expressions.
const LOOSE: Grammar = Grammar { implicit_product: true, multiple_arguments: true };
/// The grammar of time functions.
const STRICT: Grammar = Grammar { implicit_product: false, multiple_arguments: false };

#[track_caller]
fn tree_of(text: &str, grammar: Grammar) -> S {
    let t = read(text, grammar, WIDE).unwrap_or_else(|e| panic!("`{text}`: {e}"));
    shape(&t, t.root())
}

#[track_caller]
fn error_of(text: &str, grammar: Grammar, bounds: Bounds) -> ReadError {
    match read(text, grammar, bounds) {
        Ok(t) => panic!("`{text}` read as {:?}", shape(&t, t.root())),
        Err(e) => e,
    }
}

#[test]
fn precedence_and_associativity() {
    for (text, want) in [
        ("-2^2", neg(b('^', n(2.0), n(2.0)))),
        ("a^b^c", b('^', v("a"), b('^', v("b"), v("c")))),
        ("a-b-c", b('-', b('-', v("a"), v("b")), v("c"))),
        ("a/b/c", b('/', b('/', v("a"), v("b")), v("c"))),
        ("a/b*c", b('*', b('/', v("a"), v("b")), v("c"))),
        ("a+b*c", b('+', v("a"), b('*', v("b"), v("c")))),
        ("a*b+c", b('+', b('*', v("a"), v("b")), v("c"))),
        ("a-b*c^d", b('-', v("a"), b('*', v("b"), b('^', v("c"), v("d"))))),
        ("2^-1", b('^', n(2.0), neg(n(1.0)))),
        ("2^-3^2", b('^', n(2.0), neg(b('^', n(3.0), n(2.0))))),
        ("-a*b", b('*', neg(v("a")), v("b"))),
        ("a*-b", b('*', v("a"), neg(v("b")))),
        ("--x", neg(neg(v("x")))),
        ("+x - -1", b('-', pos(v("x")), neg(n(1.0)))),
        ("(a+b)*c", b('*', g(b('+', v("a"), v("b"))), v("c"))),
        ("(a)^2", b('^', g(v("a")), n(2.0))),
        ("sin(x)^2", b('^', call("sin", vec![v("x")]), n(2.0))),
        ("f(x, y+1)", call("f", vec![v("x"), b('+', v("y"), n(1.0))])),
        ("sin (x)", call("sin", vec![v("x")])),
        ("2.5e-3*t", b('*', n(0.0025), v("t"))),
    ] {
        assert_eq!(tree_of(text, LOOSE), want, "{text}");
    }
}

#[test]
fn juxtaposition_is_a_product_only_in_the_loose_grammar() {
    assert_eq!(tree_of("2 x", LOOSE), b('*', n(2.0), v("x")));
    assert_eq!(tree_of("2(x)", LOOSE), b('*', n(2.0), g(v("x"))));
    assert_eq!(tree_of("2 x^2 y", LOOSE), b('*', b('*', n(2.0), b('^', v("x"), n(2.0))), v("y")));
    // `x (y)` is a call: a name directly before `(` is a function.
    assert_eq!(tree_of("x (y)", LOOSE), call("x", vec![v("y")]));
    assert_eq!(tree_of("2exp(y)", LOOSE), b('*', n(2.0), call("exp", vec![v("y")])));
    let e = error_of("2 x", STRICT, WIDE);
    assert_eq!((e.kind, e.span), (ErrorKind::Trailing { quoted: "x".into() }, Span::new(2, 3)));
    let e = error_of("f(a, b)", STRICT, WIDE);
    assert_eq!((e.kind, e.span), (ErrorKind::MissingCallClose { function: "f".into() }, Span::new(0, 1)));
}

#[test]
fn every_node_has_its_span() {
    let text = " a + b*(c-1) ";
    let t = read(text, LOOSE, WIDE).unwrap();
    let spans: Vec<(&str, Span)> = t.nodes().map(|(id, node)| (t.source(id), node.span)).collect();
    assert_eq!(
        spans,
        [
            ("a", Span::new(1, 2)),
            ("b", Span::new(5, 6)),
            ("c", Span::new(8, 9)),
            ("1", Span::new(10, 11)),
            ("c-1", Span::new(8, 11)),
            ("(c-1)", Span::new(7, 12)),
            ("b*(c-1)", Span::new(5, 12)),
            ("a + b*(c-1)", Span::new(1, 12)),
        ]
    );
    assert_eq!(t.root().index(), 7);
    let t = read("-f( x ,2)", LOOSE, WIDE).unwrap();
    assert_eq!(t[t.root()].span, Span::new(0, 9));
    let Kind::Unary { operand, .. } = t[t.root()].kind else { panic!() };
    assert_eq!(t[operand].span, Span::new(1, 9));
    assert!(matches!(&t[operand].kind, Kind::Call { name, args } if *name == Span::new(1, 2) && args.len() == 2));
    // A number node holds its literal.
    let t = read("x*0.04", LOOSE, WIDE).unwrap();
    let (_, node) = t.nodes().nth(1).unwrap();
    let Kind::Number(l) = &node.kind else { panic!("{node:?}") };
    assert_eq!((l.span, l.digits("x*0.04"), l.scale()), (Span::new(2, 6), "004".to_string(), Some(-2)));
}

#[test]
fn depth_and_size_just_below_and_just_above_the_bounds() {
    // Levels: the whole text 1, each parenthesis, argument, sign and
    // exponent one more.
    for (text, depth) in
        [("x", 1), ("(x)", 2), ("((x))", 3), ("-x", 2), ("--x", 3), ("a^b", 2), ("a^b^c", 3), ("f(g(x))", 3), ("-(a^-b)", 5)]
    {
        let t = read(text, LOOSE, WIDE).unwrap();
        assert_eq!(t.depth(), depth, "{text}");
        let at = Bounds { max_depth: depth, max_nodes: 100 };
        assert_eq!(read(text, LOOSE, at).unwrap().depth(), depth, "{text}");
        let below = Bounds { max_depth: depth - 1, max_nodes: 100 };
        assert_eq!(error_of(text, LOOSE, below).kind, ErrorKind::TooDeep { limit: depth - 1 }, "{text}");
    }
    // Nodes: a, b, a+b, c, (a+b)+c.
    for (text, nodes) in [("a+b+c", 5), ("(a)", 2), ("f(x, y)", 3), ("-x", 2), ("2 x", 3), ("+1", 2)] {
        assert_eq!(read(text, LOOSE, WIDE).unwrap().len(), nodes, "{text}");
        let at = Bounds { max_depth: 10, max_nodes: nodes };
        assert_eq!(read(text, LOOSE, at).unwrap().len(), nodes, "{text}");
        let below = Bounds { max_depth: 10, max_nodes: nodes - 1 };
        assert_eq!(error_of(text, LOOSE, below).kind, ErrorKind::TooLarge { limit: nodes - 1 }, "{text}");
    }
    let e = error_of("a+b+c", LOOSE, Bounds { max_depth: 10, max_nodes: 4 });
    assert_eq!(e.span, Span::new(0, 5), "the node beyond the bound");
}

#[test]
fn hostile_sizes_end_at_the_bounds() {
    let bounds = Bounds { max_depth: 32, max_nodes: 2048 };
    let deep = format!("{}x{}", "(".repeat(200_000), ")".repeat(200_000));
    assert_eq!(error_of(&deep, LOOSE, bounds).kind, ErrorKind::TooDeep { limit: 32 });
    let signs = format!("{}x", "-".repeat(200_000));
    assert_eq!(error_of(&signs, LOOSE, bounds).kind, ErrorKind::TooDeep { limit: 32 });
    let powers = vec!["x"; 100_000].join("^");
    assert_eq!(error_of(&powers, LOOSE, bounds).kind, ErrorKind::TooDeep { limit: 32 });
    let calls = format!("{}x{}", "sin(".repeat(100_000), ")".repeat(100_000));
    assert_eq!(error_of(&calls, STRICT, bounds).kind, ErrorKind::TooDeep { limit: 32 });
    let wide = vec!["x"; 1_000_000].join("+");
    assert_eq!(error_of(&wide, LOOSE, bounds).kind, ErrorKind::TooLarge { limit: 2048 });
}

#[test]
fn malformed_text_is_an_error_that_says_where() {
    let cases: &[(&str, ErrorKind, Span, &str)] = &[
        ("", ErrorKind::Empty, Span::new(0, 0), "empty expression"),
        (" \t ", ErrorKind::Empty, Span::new(0, 3), "empty expression"),
        ("(a+b", ErrorKind::MissingClose, Span::new(0, 1), "missing `)`"),
        ("((a)", ErrorKind::MissingClose, Span::new(0, 1), "missing `)`"),
        ("a+b)", ErrorKind::UnmatchedClose, Span::new(3, 4), "unexpected `)`"),
        (")(", ErrorKind::Unexpected(')'), Span::new(0, 1), "unexpected `)`"),
        ("()", ErrorKind::Unexpected(')'), Span::new(1, 2), "unexpected `)`"),
        ("a+", ErrorKind::EndsEarly, Span::new(2, 2), "the expression ends too early"),
        ("-", ErrorKind::EndsEarly, Span::new(1, 1), "the expression ends too early"),
        ("*a", ErrorKind::Unexpected('*'), Span::new(0, 1), "unexpected `*`"),
        ("a**b", ErrorKind::Unexpected('*'), Span::new(2, 3), "unexpected `*`"),
        ("a^^b", ErrorKind::Unexpected('^'), Span::new(2, 3), "unexpected `^`"),
        (",", ErrorKind::Unexpected(','), Span::new(0, 1), "unexpected `,`"),
        ("f()", ErrorKind::Unexpected(')'), Span::new(2, 3), "unexpected `)`"),
        ("f(a", ErrorKind::MissingCallClose { function: "f".into() }, Span::new(0, 1), "missing `)` after the argument of `f`"),
        ("f(a,", ErrorKind::EndsEarly, Span::new(4, 4), "the expression ends too early"),
        (
            "1.2.3+x",
            ErrorKind::MalformedNumber { number: "1.2.3".into(), problem: Problem::SecondSeparator },
            Span::new(0, 5),
            "malformed number `1.2.3`",
        ),
        ("x*.", ErrorKind::MalformedNumber { number: ".".into(), problem: Problem::NoDigits }, Span::new(2, 3), "malformed number `.`"),
        ("a # b", ErrorKind::Trailing { quoted: "# b".into() }, Span::new(2, 5), "unexpected text at `# b`"),
        ("#", ErrorKind::Unexpected('#'), Span::new(0, 1), "unexpected `#`"),
        ("θ", ErrorKind::Unexpected('θ'), Span::new(0, 2), "unexpected `θ`"),
        ("1+\n", ErrorKind::Unexpected('\n'), Span::new(2, 3), "unexpected character U+000A"),
        ("a, b", ErrorKind::Trailing { quoted: ", b".into() }, Span::new(1, 4), "unexpected text at `, b`"),
    ];
    for (text, kind, span, shown) in cases {
        let e = error_of(text, LOOSE, WIDE);
        assert_eq!((&e.kind, e.span), (kind, *span), "{text:?}");
        assert_eq!(e.to_string(), *shown, "{text:?}");
    }
    // Trailing text is quoted to its first 20 characters.
    let e = error_of("a)))))))))))))))))))))))))))))", STRICT, WIDE);
    assert_eq!(e.kind, ErrorKind::UnmatchedClose);
    let e = error_of(&format!("a {}", "b".repeat(50)), STRICT, WIDE);
    assert_eq!(e.kind, ErrorKind::Trailing { quoted: "b".repeat(20) });
    assert_eq!(e.span, Span::new(2, 52));
    // The error is an error.
    let boxed: Box<dyn std::error::Error> = Box::new(e);
    assert!(boxed.to_string().starts_with("unexpected text at"));
}

/// Refuses the name `bad` and calls of `nope`, and counts the nodes it sees.
#[derive(Default)]
struct NoBad {
    seen: Vec<String>,
}

impl Check for NoBad {
    type Error = String;

    fn call(&mut self, tree: &Tree<'_>, name: Span) -> Result<(), String> {
        let name = name.of(tree.text());
        if name == "nope" { Err(format!("no calls of `{name}`")) } else { Ok(()) }
    }

    fn node(&mut self, tree: &Tree<'_>, id: NodeId) -> Result<(), String> {
        self.seen.push(tree.source(id).to_string());
        if tree.source(id) == "bad" { Err("`bad`".into()) } else { Ok(()) }
    }
}

#[test]
fn the_callers_check_sees_each_node_in_text_order_and_its_error_comes_first() {
    let mut check = NoBad::default();
    let t = read_checked("a*(b+1)", LOOSE, WIDE, &mut check).unwrap();
    assert_eq!(check.seen, ["a", "b", "1", "b+1", "(b+1)", "a*(b+1)"]);
    assert_eq!(t.len(), 6);
    // The check's error at `bad` comes before the missing operand after it…
    assert_eq!(read_checked("x + bad + (", LOOSE, WIDE, &mut NoBad::default()), Err(Rejected::Check("`bad`".into())));
    // …and after a syntax error before it.
    let e = read_checked("x + ) + bad", LOOSE, WIDE, &mut NoBad::default()).unwrap_err();
    assert!(matches!(e, Rejected::Syntax(ReadError { kind: ErrorKind::Unexpected(')'), .. })), "{e:?}");
    // A call is checked when it begins, before its arguments are read.
    assert_eq!(read_checked("nope(1 +", LOOSE, WIDE, &mut NoBad::default()), Err(Rejected::Check("no calls of `nope`".into())));
    // The check runs before the node counts against the bound: `bad` is
    // the second node, beyond a bound of one.
    let one = Bounds { max_depth: 10, max_nodes: 1 };
    assert_eq!(read_checked("a + bad", LOOSE, one, &mut NoBad::default()), Err(Rejected::Check("`bad`".into())));
    let two = Bounds { max_depth: 10, max_nodes: 2 };
    let e = read_checked("a + b + bad", LOOSE, two, &mut NoBad::default()).unwrap_err();
    assert_eq!(e.to_string(), "the expression is too large: more than 2 nodes");
}

#[test]
fn the_first_foreign_character_is_found_with_its_position() {
    assert_eq!(first_foreign_char("l2*cos(theta) + sqrt(beta)/2, 1e-3\t"), None);
    assert_eq!(first_foreign_char("x = 1"), Some((2, '=')));
    assert_eq!(first_foreign_char("2θ"), Some((1, 'θ')));
    assert_eq!(first_foreign_char("a\nb"), Some((1, '\n')));
    assert_eq!(first_foreign_char("a ** b; c"), Some((6, ';')));
}
