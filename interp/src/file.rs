//! The run-time model as a file: a JSON document with everything a
//! [`crate::RuntimeModel`] is built from, so that one process derives (and
//! holds symbolica) and another, which never derives, evaluates.
//!
//! The document is versioned by [`FORMAT`]. Constants are stored as the
//! bits of their f64 (hexadecimal), so a model read back evaluates bit for
//! bit like the one written. Every node's children must have smaller ids
//! (the DAG is topological), which `read` checks, so a damaged file is an
//! error, never an out-of-bounds access or a cycle. Names must be plain
//! identifiers, as in a mechanism file, and free text (units, descriptions,
//! requirement messages) is made inert as on reading a model file
//! ([`lagrangen_derive::text::escape`]), so a file from elsewhere cannot
//! bring control characters to a terminal, a report or a CSV header.
//!
//! ```text
//! { "format": "lagrangen-runtime-model/1", "name": "...", "nq": 1, "nu": 2,
//!   "vars": [[coordinates], [states], [inputs], [parameters], [outputs], [equilibria]],
//!   "defaults": [...], "requirements": [[text, message], ...], "ranges": [[lo, hi], ...],
//!   "declared_ranges": [[lo, hi] or null, ...],
//!   "nodes": [["c", "3ff0000000000000"], ["v", "theta"], ["+", [0, 1]], ...],
//!   "mass_matrix": [[id]], "r": [id], "dmass_dq": [[[id]]], "dr_dq": [[id]], "dr_dqd": [[id]],
//!   "input_matrix": [[id]], "energy": id, "outputs": [id], "equilibria": [[id]], "requirements_ids": [id],
//!   "shapes": [["segment", label, points], ...], "drawing": [id],
//!   "constraints": [id], "constraint_jacobian": [[id]], "constraint_bias": [id],
//!   "constraint_vars": [[name, unit of λ, description]], "dependent": [coordinate index],
//!   "starts": [bits of each coordinate's first guess] }
//! ```
//!
//! The constraint keys may be missing (a file written before them, or an
//! open chain): then the model has no constraints.
//!
//! `shapes` and `drawing` (the mechanism's drawing, [`lagrangen_runtime::Shape`])
//! may be missing, in a file written before they were: then the model has
//! no drawing.

use lagrangen_ir::{Func, Id, Node, Program};
use lagrangen_runtime::ShapeKind;
use lagrangen_derive::ident::check_identifier;
use lagrangen_derive::text::escape;
use serde_json::{Value, json};

use crate::{Description, Var};

/// The format's name and version.
pub const FORMAT: &str = "lagrangen-runtime-model/1";

const FUNCS: [Func; 8] = [Func::Sin, Func::Cos, Func::Tan, Func::Asin, Func::Acos, Func::Atan, Func::Exp, Func::Log];

fn node(n: &Node) -> Value {
    match n {
        Node::Const(bits) => json!(["c", format!("{bits:016x}")]),
        Node::Var(s) => json!(["v", s]),
        Node::Add(v) => json!(["+", v]),
        Node::Mul(v) => json!(["*", v]),
        Node::Sub(a, b) => json!(["-", [a, b]]),
        Node::Div(a, b) => json!(["/", [a, b]]),
        Node::Neg(a) => json!(["neg", [a]]),
        Node::Sqrt(a) => json!(["sqrt", [a]]),
        Node::Fun(f, a) => json!([f.name(), [a]]),
    }
}

/// Writes `d` as a JSON document.
pub(crate) fn write(d: &Description) -> String {
    let p = &d.program;
    let vars: Vec<Value> = d.vars.iter().map(|vs| vs.iter().map(|v| json!([v.name, v.unit, v.description])).collect()).collect();
    let doc = json!({
        "format": FORMAT,
        "name": d.name, "nq": d.nq, "nu": d.nu,
        "vars": vars,
        "defaults": d.defaults.iter().map(|v| format!("{:016x}", v.to_bits())).collect::<Vec<_>>(),
        "requirements": d.requirement_text,
        "ranges": d.ranges,
        "declared_ranges": d.declared_ranges,
        "nodes": p.nodes.iter().map(node).collect::<Vec<_>>(),
        "mass_matrix": p.mass_matrix, "r": p.r, "dmass_dq": p.dmass_dq, "dr_dq": p.dr_dq, "dr_dqd": p.dr_dqd,
        "input_matrix": p.input_matrix, "energy": p.energy, "outputs": p.outputs, "equilibria": p.equilibria,
        "requirement_ids": p.requirements,
        "shapes": d.shapes.iter().map(|(k, label, n)| json!([k.name(), label, n])).collect::<Vec<_>>(),
        "drawing": p.drawing,
        "constraints": p.constraints, "constraint_jacobian": p.constraint_jacobian, "constraint_bias": p.constraint_bias,
        "constraint_vars": d.constraint_vars.iter().map(|v| json!([v.name, v.unit, v.description])).collect::<Vec<_>>(),
        "dependent": d.dependent,
        "starts": d.starts.iter().map(|v| format!("{:016x}", v.to_bits())).collect::<Vec<_>>(),
    });
    doc.to_string() + "\n"
}

/// A reader that names what it could not find.
struct Doc<'a>(&'a Value);

impl Doc<'_> {
    fn get(&self, key: &str) -> Result<&Value, String> {
        self.0.get(key).ok_or_else(|| format!("the run-time model file has no `{key}`"))
    }
    fn usize(&self, key: &str) -> Result<usize, String> {
        self.get(key)?.as_u64().and_then(|v| usize::try_from(v).ok()).ok_or_else(|| format!("`{key}` is not a count"))
    }
    fn string(&self, key: &str) -> Result<String, String> {
        self.get(key)?.as_str().map(str::to_string).ok_or_else(|| format!("`{key}` is not a string"))
    }
}

fn array<'a>(v: &'a Value, what: &str) -> Result<&'a Vec<Value>, String> {
    v.as_array().ok_or_else(|| format!("`{what}` is not a list"))
}

fn bits(v: &Value, what: &str) -> Result<f64, String> {
    v.as_str().and_then(|s| u64::from_str_radix(s, 16).ok()).map(f64::from_bits).ok_or_else(|| format!("`{what}`: `{v}` is not the hexadecimal bits of a number"))
}

/// An id below `limit` (the node's own id, or the node count for roots).
fn id(v: &Value, limit: usize, what: &str) -> Result<Id, String> {
    v.as_u64().and_then(|i| usize::try_from(i).ok()).filter(|&i| i < limit).ok_or_else(|| format!("`{what}`: `{v}` is not a node id below {limit}"))
}

fn ids(v: &Value, limit: usize, what: &str) -> Result<Vec<Id>, String> {
    array(v, what)?.iter().map(|x| id(x, limit, what)).collect()
}

fn ids2(v: &Value, limit: usize, what: &str) -> Result<Vec<Vec<Id>>, String> {
    array(v, what)?.iter().map(|x| ids(x, limit, what)).collect()
}

fn read_node(v: &Value, at: usize) -> Result<Node, String> {
    let what = format!("nodes[{at}]");
    let pair = array(v, &what)?;
    let (Some(op), Some(arg)) = (pair.first().and_then(Value::as_str), pair.get(1)) else {
        return Err(format!("`{what}` is not [operation, arguments]"));
    };
    let kids = || ids(arg, at, &what);
    let one = || -> Result<Id, String> {
        match kids()?.as_slice() {
            [a] => Ok(*a),
            _ => Err(format!("`{what}`: `{op}` takes one argument")),
        }
    };
    let two = || -> Result<(Id, Id), String> {
        match kids()?.as_slice() {
            [a, b] => Ok((*a, *b)),
            _ => Err(format!("`{what}`: `{op}` takes two arguments")),
        }
    };
    Ok(match op {
        "c" => Node::Const(bits(arg, &what)?.to_bits()),
        "v" => Node::Var(arg.as_str().ok_or_else(|| format!("`{what}`: a variable's name is not a string"))?.to_string()),
        "+" => Node::Add(kids()?),
        "*" => Node::Mul(kids()?),
        "-" => {
            let (a, b) = two()?;
            Node::Sub(a, b)
        }
        "/" => {
            let (a, b) = two()?;
            Node::Div(a, b)
        }
        "neg" => Node::Neg(one()?),
        "sqrt" => Node::Sqrt(one()?),
        f => match FUNCS.iter().find(|g| g.name() == f) {
            Some(&g) => Node::Fun(g, one()?),
            None => return Err(format!("`{what}`: unknown operation `{f}`")),
        },
    })
}

/// Reads a document written by [`write`].
pub(crate) fn read(text: &str) -> Result<Description, String> {
    let v: Value = serde_json::from_str(text).map_err(|e| format!("the run-time model file is not JSON: {e}"))?;
    let d = Doc(&v);
    let format = d.string("format")?;
    if format != FORMAT {
        return Err(format!("the run-time model file has the format `{format}`; this lagrangen reads `{FORMAT}`"));
    }
    let nodes = array(d.get("nodes")?, "nodes")?.iter().enumerate().map(|(i, n)| read_node(n, i)).collect::<Result<Vec<_>, _>>()?;
    let n = nodes.len();
    let var_lists = array(d.get("vars")?, "vars")?;
    let mut vars: [Vec<Var>; 6] = Default::default();
    if var_lists.len() != 6 {
        return Err("`vars` must hold six lists".into());
    }
    for (k, list) in var_lists.iter().enumerate() {
        for (i, e) in array(list, "vars")?.iter().enumerate() {
            let s = |j: usize| e.get(j).and_then(Value::as_str).ok_or_else(|| format!("`vars[{k}][{i}]` is not [name, unit, description]"));
            let name = s(0)?;
            // States are checked below: the coordinates, then `<coordinate>_dot`.
            if k != 1
                && let Some(why) = check_identifier(name)
            {
                return Err(format!("`vars[{k}][{i}]`: {why}"));
            }
            vars[k].push(Var { name: name.to_string(), unit: escape(s(1)?), description: escape(s(2)?) });
        }
    }
    let states = vars[0].iter().map(|c| c.name.clone()).chain(vars[0].iter().map(|c| format!("{}_dot", c.name)));
    if !vars[1].iter().map(|v| v.name.clone()).eq(states) {
        return Err("`vars[1]`: the states must be the coordinates, then their velocities `<coordinate>_dot`".into());
    }
    let pair = |x: &Value, what: &str| -> Result<(String, String), String> {
        let s = |j: usize| x.get(j).and_then(Value::as_str).map(escape).ok_or_else(|| format!("`{what}` is not [text, message]"));
        Ok((s(0)?, s(1)?))
    };
    let name = d.string("name")?;
    if let Some(why) = check_identifier(&name) {
        return Err(format!("`name`: {why}"));
    }
    let range = |x: &Value| -> Result<[f64; 2], String> {
        let f = |j: usize| x.get(j).and_then(Value::as_f64).ok_or_else(|| format!("`ranges`: `{x}` is not [low, high]"));
        Ok([f(0)?, f(1)?])
    };
    let program = Program {
        mass_matrix: ids2(d.get("mass_matrix")?, n, "mass_matrix")?,
        r: ids(d.get("r")?, n, "r")?,
        dmass_dq: array(d.get("dmass_dq")?, "dmass_dq")?.iter().map(|x| ids2(x, n, "dmass_dq")).collect::<Result<_, _>>()?,
        dr_dq: ids2(d.get("dr_dq")?, n, "dr_dq")?,
        dr_dqd: ids2(d.get("dr_dqd")?, n, "dr_dqd")?,
        input_matrix: ids2(d.get("input_matrix")?, n, "input_matrix")?,
        energy: id(d.get("energy")?, n, "energy")?,
        outputs: ids(d.get("outputs")?, n, "outputs")?,
        equilibria: ids2(d.get("equilibria")?, n, "equilibria")?,
        requirements: ids(d.get("requirement_ids")?, n, "requirement_ids")?,
        drawing: match v.get("drawing") {
            Some(x) => ids(x, n, "drawing")?,
            None => Vec::new(),
        },
        constraints: match v.get("constraints") {
            Some(x) => ids(x, n, "constraints")?,
            None => Vec::new(),
        },
        constraint_jacobian: match v.get("constraint_jacobian") {
            Some(x) => ids2(x, n, "constraint_jacobian")?,
            None => Vec::new(),
        },
        constraint_bias: match v.get("constraint_bias") {
            Some(x) => ids(x, n, "constraint_bias")?,
            None => Vec::new(),
        },
        nodes,
    };
    let constraint_vars = match v.get("constraint_vars") {
        Some(x) => array(x, "constraint_vars")?
            .iter()
            .enumerate()
            .map(|(i, e)| {
                let s = |j: usize| e.get(j).and_then(Value::as_str).ok_or_else(|| format!("`constraint_vars[{i}]` is not [name, unit, description]"));
                let name = s(0)?;
                if let Some(why) = check_identifier(name) {
                    return Err(format!("`constraint_vars[{i}]`: {why}"));
                }
                Ok(Var { name: name.to_string(), unit: escape(s(1)?), description: escape(s(2)?) })
            })
            .collect::<Result<Vec<_>, String>>()?,
        None => Vec::new(),
    };
    let dependent = match v.get("dependent") {
        Some(x) => array(x, "dependent")?
            .iter()
            .map(|i| i.as_u64().and_then(|i| usize::try_from(i).ok()).ok_or_else(|| format!("`dependent`: `{i}` is not a coordinate index")))
            .collect::<Result<Vec<_>, String>>()?,
        None => Vec::new(),
    };
    let nq = d.usize("nq")?;
    let desc = Description {
        name,
        nq,
        nu: d.usize("nu")?,
        vars,
        defaults: array(d.get("defaults")?, "defaults")?.iter().map(|x| bits(x, "defaults")).collect::<Result<_, _>>()?,
        requirement_text: array(d.get("requirements")?, "requirements")?.iter().map(|x| pair(x, "requirements")).collect::<Result<_, _>>()?,
        ranges: array(d.get("ranges")?, "ranges")?.iter().map(range).collect::<Result<_, _>>()?,
        declared_ranges: match v.get("declared_ranges") {
            Some(x) => array(x, "declared_ranges")?.iter().map(|r| if r.is_null() { Ok(None) } else { range(r).map(Some) }).collect::<Result<_, _>>()?,
            None => Vec::new(),
        },
        shapes: match v.get("shapes") {
            Some(x) => array(x, "shapes")?.iter().enumerate().map(|(i, s)| shape(s, i)).collect::<Result<_, _>>()?,
            None => Vec::new(),
        },
        program,
        constraint_vars,
        dependent,
        starts: match v.get("starts") {
            Some(x) => array(x, "starts")?.iter().map(|x| bits(x, "starts")).collect::<Result<_, _>>()?,
            None => vec![0.0; nq],
        },
    };
    check_sizes(&desc)?;
    Ok(desc)
}

/// One entry of `shapes`: `[kind, label, points]`, a kind that takes that
/// many points.
fn shape(v: &Value, i: usize) -> Result<(ShapeKind, String, usize), String> {
    let what = format!("shapes[{i}]");
    let bad = || format!("`{what}` is not [kind, label, points]");
    let kind = v.get(0).and_then(Value::as_str).ok_or_else(bad)?;
    let kind = ShapeKind::of_name(kind).ok_or_else(|| format!("`{what}`: unknown kind `{kind}`"))?;
    let label = v.get(1).and_then(Value::as_str).map(escape).ok_or_else(bad)?;
    let points = v.get(2).and_then(Value::as_u64).and_then(|n| usize::try_from(n).ok()).ok_or_else(bad)?;
    if !kind.takes(points) {
        return Err(format!("`{what}`: a {} cannot have {points} points", kind.name()));
    }
    Ok((kind, label, points))
}

/// Every list has the length its model's counts give it.
fn check_sizes(d: &Description) -> Result<(), String> {
    let (nq, nu, p) = (d.nq, d.nu, &d.program);
    let square = |m: &Vec<Vec<Id>>, cols: usize| m.len() == nq && m.iter().all(|r| r.len() == cols);
    let sizes = [
        ("vars (coordinates)", d.vars[0].len() == nq),
        ("vars (states)", d.vars[1].len() == 2 * nq),
        ("vars (inputs)", d.vars[2].len() == nu),
        ("defaults", d.defaults.len() == d.vars[3].len()),
        ("outputs", p.outputs.len() == d.vars[4].len()),
        ("equilibria", p.equilibria.len() == d.vars[5].len() && p.equilibria.iter().all(|e| e.len() == nq)),
        ("requirements", p.requirements.len() == d.requirement_text.len()),
        ("ranges", d.ranges.len() == nq),
        ("drawing", p.drawing.len() % 2 == 0 && Some(p.drawing.len() / 2) == d.shapes.iter().try_fold(0usize, |a, s| a.checked_add(s.2))),
        ("mass_matrix", square(&p.mass_matrix, nq)),
        ("r", p.r.len() == nq),
        ("dmass_dq", p.dmass_dq.len() == nq && p.dmass_dq.iter().all(|m| square(m, nq))),
        ("dr_dq", square(&p.dr_dq, nq)),
        ("dr_dqd", square(&p.dr_dqd, nq)),
        ("input_matrix", square(&p.input_matrix, nu)),
        ("constraints", p.constraints.len() == d.constraint_vars.len() && p.constraint_bias.len() == p.constraints.len()),
        ("constraint_jacobian", p.constraint_jacobian.len() == p.constraints.len() && p.constraint_jacobian.iter().all(|r| r.len() == nq)),
        ("starts", d.starts.len() == nq && d.starts.iter().all(|v| v.is_finite())),
        ("dependent", d.dependent.len() == p.constraints.len() && d.dependent.iter().all(|&k| k < nq) && d.dependent.windows(2).all(|w| w[0] < w[1]) && p.constraints.len() < nq.max(1)),
    ];
    match sizes.iter().find(|(_, ok)| !ok) {
        Some((what, _)) => Err(format!("the run-time model file: `{what}` does not fit a model of {nq} coordinates and {nu} inputs")),
        None => Ok(()),
    }
}
