//! A small seeded fuzz: random strings and random mutations of valid
//! expressions through the scanner and the reader, in both grammars. Each
//! must end in a well-formed tree or an error whose span lies in the text,
//! never in a panic; a tree printed with every operation parenthesized
//! reads back as the same tree. Deterministic: a failure names its case.

use lagrangen_syntax::{BinaryOp, Bounds, ErrorKind, Grammar, Kind, NodeId, Notation, ReadError, Tree, UnaryOp, read, scan};

/// The project's seeded generator (a dev-dependency only: the crate itself
/// needs nothing).
use lagrangen_runtime::rng::SplitMix64 as Rng;

const ALPHABET: &[u8] = b"0123456789.,eE+-*/^() \tabtxy_";

const VALID: &[&str] = &[
    "l2*cos(theta) + sqrt(beta)",
    "-asin(l2*sin(theta)/l3)",
    "m3*l3^2/12",
    "x^-1",
    "(1/2)*m*v^2",
    "1e13*m2 + 2.5e-3",
    "-39.6*square(2*t)",
    "2*step(t - 1.5) + 0.5*sin(t)^2",
    "f(a, b, c)",
    "2 x (y + 1)^-2^3",
    "--+x",
];

const BOUNDS: Bounds = Bounds { max_depth: 16, max_nodes: 64 };
const GRAMMARS: [Grammar; 2] =
    [Grammar { implicit_product: true, multiple_arguments: true }, Grammar { implicit_product: false, multiple_arguments: false }];

fn random_text(rng: &mut Rng) -> String {
    let len = rng.below(31);
    let bytes: Vec<u8> = (0..len).map(|_| if rng.below(10) < 7 { ALPHABET[rng.below(ALPHABET.len())] } else { rng.next_u64() as u8 }).collect();
    String::from_utf8_lossy(&bytes).into_owned()
}

fn boundary(s: &str, rng: &mut Rng) -> usize {
    let mut at = rng.below(s.len() + 1);
    while !s.is_char_boundary(at) {
        at -= 1;
    }
    at
}

fn mutated(rng: &mut Rng) -> String {
    let mut s = VALID[rng.below(VALID.len())].to_string();
    for _ in 0..1 + rng.below(4) {
        let at = boundary(&s, rng);
        match rng.below(4) {
            0 => s.insert(at, char::from(ALPHABET[rng.below(ALPHABET.len())])),
            1 if at < s.len() => {
                let c = s[at..].chars().next().unwrap();
                s.replace_range(at..at + c.len_utf8(), "");
            }
            2 if at < s.len() => {
                let c = s[at..].chars().next().unwrap();
                s.replace_range(at..at + c.len_utf8(), ["θ", ")", "(", "^", ",", "1.2.3"][rng.below(6)]);
            }
            _ => {
                let end = boundary(&s, rng).max(at);
                let piece = s[at..end].to_string();
                s.insert_str(end, &piece);
            }
        }
    }
    s
}

/// The tree printed with every operation in parentheses.
fn printed(t: &Tree<'_>, id: NodeId) -> String {
    match &t[id].kind {
        Kind::Number(_) | Kind::Name => t.source(id).to_string(),
        Kind::Unary { op, operand } => format!("({}{})", if *op == UnaryOp::Minus { "-" } else { "+" }, printed(t, *operand)),
        Kind::Binary { op, left, right } => {
            let op = match op {
                BinaryOp::Add => '+',
                BinaryOp::Sub => '-',
                BinaryOp::Mul => '*',
                BinaryOp::Div => '/',
                BinaryOp::Pow => '^',
            };
            format!("({}{op}{})", printed(t, *left), printed(t, *right))
        }
        Kind::Group(inner) => printed(t, *inner),
        Kind::Call { name, args } => {
            format!("{}({})", name.of(t.text()), args.iter().map(|a| printed(t, *a)).collect::<Vec<_>>().join(","))
        }
    }
}

fn check_span(text: &str, start: usize, end: usize, what: &str) {
    assert!(start <= end && end <= text.len(), "{what}: {start}..{end} outside {text:?}");
    assert!(text.is_char_boundary(start) && text.is_char_boundary(end), "{what}: {start}..{end} not on characters of {text:?}");
}

fn check_tree(t: &Tree<'_>, text: &str, grammar: Grammar) {
    assert!(!t.is_empty() && t.len() <= BOUNDS.max_nodes && t.depth() <= BOUNDS.max_depth, "{text:?}");
    let mut parents = vec![0; t.len()];
    for (id, node) in t.nodes() {
        check_span(text, node.span.start, node.span.end, "node");
        assert!(!node.span.is_empty(), "{text:?}: an empty node");
        let operands: Vec<NodeId> = match &node.kind {
            Kind::Number(_) | Kind::Name => vec![],
            Kind::Unary { operand, .. } | Kind::Group(operand) => vec![*operand],
            Kind::Binary { left, right, .. } => vec![*left, *right],
            Kind::Call { args, .. } => {
                assert!(grammar.multiple_arguments || args.len() == 1, "{text:?}");
                args.clone()
            }
        };
        for o in operands {
            assert!(o < id, "{text:?}: an operand after its node");
            let (inner, outer) = (t[o].span, node.span);
            assert!(outer.start <= inner.start && inner.end <= outer.end, "{text:?}: an operand outside its node");
            parents[o.index()] += 1;
        }
    }
    let root = t.root().index();
    assert!(parents.iter().enumerate().all(|(i, &p)| p == usize::from(i != root)), "{text:?}: not a tree: {parents:?}");
    assert_eq!(t.source(t.root()), text.trim_matches([' ', '\t']), "the root covers the text");
    // Fully parenthesized, it reads back as the same tree.
    let again_text = printed(t, t.root());
    let wide = Bounds { max_depth: 1000, max_nodes: 10_000 };
    let again = read(&again_text, grammar, wide).unwrap_or_else(|e| panic!("{text:?} printed as {again_text:?}: {e}"));
    assert_eq!(printed(&again, again.root()), again_text, "{text:?}");
}

fn check_error(e: &ReadError, text: &str) {
    check_span(text, e.span.start, e.span.end, "error");
    assert!(!e.to_string().is_empty());
    match e.kind {
        ErrorKind::TooDeep { limit } => assert_eq!(limit, BOUNDS.max_depth),
        ErrorKind::TooLarge { limit } => assert_eq!(limit, BOUNDS.max_nodes),
        _ => {}
    }
}

fn check_scans(text: &str) {
    for at in 0..=text.len() + 1 {
        for notation in [Notation::CODE, Notation::PRINTED] {
            match scan(text, at, notation) {
                None => {}
                Some(Err(m)) => {
                    assert_eq!(m.span.start, at);
                    check_span(text, m.span.start, m.span.end, "malformed");
                }
                Some(Ok(l)) => {
                    assert_eq!(l.span.start, at);
                    check_span(text, l.span.start, l.span.end, "literal");
                    let digits = l.digits(text);
                    assert!(digits.bytes().all(|b| b.is_ascii_digit()) && !digits.is_empty(), "{text:?} at {at}");
                    // digits × 10^scale is the value.
                    if let Some(scale) = l.scale().filter(|s| s.abs() <= 15)
                        && digits.len() <= 15
                    {
                        let want = digits.parse::<f64>().unwrap() * 10f64.powi(scale as i32);
                        assert!((l.value - want).abs() <= 1e-12 * want.abs(), "{text:?} at {at}: {} vs {want}", l.value);
                    }
                }
            }
        }
    }
}

#[test]
fn random_and_mutated_text_never_panics() {
    let seed = 0x5EED_5107;
    let mut rng = Rng::new(seed);
    let (mut trees, mut errors) = (0, 0);
    for case in 0..6000 {
        let text = if case % 2 == 0 { random_text(&mut rng) } else { mutated(&mut rng) };
        let outcome = std::panic::catch_unwind(|| {
            check_scans(&text);
            let mut ok = 0;
            for grammar in GRAMMARS {
                match read(&text, grammar, BOUNDS) {
                    Ok(t) => {
                        check_tree(&t, &text, grammar);
                        ok += 1;
                    }
                    Err(e) => check_error(&e, &text),
                }
            }
            ok
        });
        match outcome {
            Ok(ok) => {
                trees += ok;
                errors += 2 - ok;
            }
            Err(_) => panic!("case {case} (seed {seed:#x}): {text:?}"),
        }
    }
    // Both outcomes occur often.
    assert!(trees > 1000 && errors > 4000, "{trees} trees, {errors} errors");
}
