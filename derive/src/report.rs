//! Text, LaTeX and JSON reports of a derivation.
//!
//! The text and LaTeX forms group each coefficient by the mass and inertia
//! parameters of the bodies (as the paper groups its m3 and m4 terms), and
//! the velocity terms by velocity products, so that a reader can follow
//! them. Definitions such as β stay symbols.

use std::collections::BTreeMap;
use std::fmt::Write;

use serde_json::{Value, json};

use crate::algebra::expr::Expr;
use crate::derivation::Derivation;
use crate::units::Dim;

/// Splits a sum into groups by the factors that are `keys` symbols (or powers
/// of them). Returns (key monomial, coefficient), in canonical order, with the
/// key-free terms under the key `1`.
pub fn group_by(e: &Expr, keys: &dyn Fn(&str) -> bool) -> Vec<(Expr, Expr)> {
    let terms: Vec<&Expr> = match e {
        Expr::Add(v) => v.iter().collect(),
        other if other.is_zero() => vec![],
        other => vec![other],
    };
    let mut groups: BTreeMap<Expr, Vec<Expr>> = BTreeMap::new();
    for t in terms {
        let factors: Vec<Expr> = match t {
            Expr::Mul(v) => v.to_vec(),
            other => vec![other.clone()],
        };
        let is_key = |f: &Expr| match f {
            Expr::Sym(s) => keys(s),
            Expr::Pow(b, p) => p.is_integer() && p.num > 0 && matches!(&**b, Expr::Sym(s) if keys(s)),
            _ => false,
        };
        let (k, rest): (Vec<Expr>, Vec<Expr>) = factors.into_iter().partition(is_key);
        groups.entry(Expr::mul(k)).or_default().push(Expr::mul(rest));
    }
    groups.into_iter().map(|(k, v)| (k, Expr::add(v))).collect()
}

/// Names of the mass-like parameters: those with unit kg or kg·m².
pub fn mass_parameters(d: &Derivation) -> Vec<String> {
    d.model
        .parameters
        .iter()
        .filter(|p| p.dim == Dim::MASS || p.dim == Dim([1, 2, 0]))
        .map(|p| p.name.clone())
        .collect()
}

fn grouped_text(d: &Derivation, e: &Expr) -> String {
    let masses = mass_parameters(d);
    let groups = group_by(e, &|s| masses.iter().any(|m| m == s));
    if groups.is_empty() {
        return "0".into();
    }
    let parts: Vec<String> = groups
        .iter()
        .map(|(k, c)| {
            if matches!(k, Expr::Num(_)) {
                c.to_string()
            } else if matches!(c, Expr::Add(_)) {
                format!("{k}*({c})")
            } else {
                Expr::mul(vec![k.clone(), c.clone()]).to_string()
            }
        })
        .collect();
    parts.join("\n    + ")
}

fn grouped_latex(d: &Derivation, e: &Expr) -> String {
    let masses = mass_parameters(d);
    let groups = group_by(e, &|s| masses.iter().any(|m| m == s));
    if groups.is_empty() {
        return "0".into();
    }
    let names = |s: &str| latex_name(d, s);
    let parts: Vec<String> = groups
        .iter()
        .map(|(k, c)| {
            if matches!(k, Expr::Num(_)) {
                c.to_latex(&names)
            } else if matches!(c, Expr::Add(_)) {
                format!("{} \\left({}\\right)", k.to_latex(&names), c.to_latex(&names))
            } else {
                Expr::mul(vec![k.clone(), c.clone()]).to_latex(&names)
            }
        })
        .collect();
    parts.join(" \\\\\n  &+ ")
}

/// LaTeX spelling of a symbol: Greek names become Greek letters, `_dot`
/// becomes an overdot, digits become subscripts (`m2` → `m_{2}`).
pub fn latex_name(d: &Derivation, s: &str) -> String {
    let _ = d;
    latex_symbol(s)
}

pub fn latex_symbol(s: &str) -> String {
    let greek = [
        "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
        "lambda", "mu", "nu", "xi", "rho", "sigma", "tau", "phi", "chi", "psi", "omega",
    ];
    if s == "pi" {
        return "\\pi".into();
    }
    let (base, accent) = if let Some(b) = s.strip_suffix("_ddot") {
        (b, Some("\\ddot"))
    } else if let Some(b) = s.strip_suffix("_dot") {
        (b, Some("\\dot"))
    } else {
        (s, None)
    };
    let (head, sub) = match base.split_once('_') {
        Some((h, t)) => (h.to_string(), Some(t.to_string())),
        None => {
            let split = base.find(|c: char| c.is_ascii_digit()).unwrap_or(base.len());
            let (h, t) = base.split_at(split);
            (h.to_string(), (!t.is_empty()).then(|| t.to_string()))
        }
    };
    let head = if greek.contains(&head.as_str()) { format!("\\{head}") } else if head.len() > 1 { format!("\\mathrm{{{head}}}") } else { head };
    let head = match accent {
        Some(a) => format!("{a}{{{head}}}"),
        None => head,
    };
    match sub {
        Some(t) => format!("{head}_{{{t}}}"),
        None => head,
    }
}

/// The velocity-product structure of a coriolis term: (q̇_j q̇_k, coefficient).
pub fn velocity_groups(d: &Derivation, e: &Expr) -> Vec<(Expr, Expr)> {
    group_by(e, &|s| d.qd.iter().any(|v| v == s))
}

/// A readable plain-text report.
pub fn text(d: &Derivation) -> String {
    let mut s = String::new();
    let m = &d.model;
    let _ = writeln!(s, "Model `{}`: {}", m.name, m.description);
    let _ = writeln!(s, "Coordinates: {}", d.q.join(", "));
    let _ = writeln!(s, "Inputs: {}", if d.u.is_empty() { "(none)".into() } else { d.u.join(", ") });
    if !d.definitions.is_empty() {
        let _ = writeln!(s, "\nDefinitions:");
        for (n, e) in &d.definitions {
            let _ = writeln!(s, "  {n} = {e}");
        }
    }
    let _ = writeln!(s, "\nEquations of motion: M(q)*q'' + h(q, q') = Q(q, u)");
    let n = d.nq();
    for i in 0..n {
        for j in i..n {
            let _ = writeln!(s, "\nM[{i}][{j}] =\n    {}", grouped_text(d, &d.mass_matrix[i][j]));
        }
    }
    for i in 0..n {
        let _ = writeln!(s, "\nEquation of `{}` (h = velocity terms + potential forces + dissipation):", d.q[i]);
        for (k, c) in velocity_groups(d, &d.coriolis[i]) {
            let _ = writeln!(s, "  coefficient of {k}:\n    {}", grouped_text(d, &c));
        }
        let _ = writeln!(s, "  potential (gravity and springs) dV/d{} = {}", d.q[i], grouped_text(d, &d.potential_forces[i]));
        let _ = writeln!(s, "  dissipation dD/d{} = {}", d.qd[i], d.dissipative_forces[i]);
        let _ = writeln!(s, "  generalized force Q = {}", d.gen_forces[i]);
    }
    for o in &d.outputs {
        let _ = writeln!(s, "\nOutput {} [{}] = {}", o.name, o.unit.as_deref().unwrap_or("-"), o.expr);
    }
    for l in &d.linearizations {
        let _ = writeln!(s, "\nLinearization at `{}` (q* = {:?}):", l.name, l.q.iter().map(|e| e.to_string()).collect::<Vec<_>>());
        if let Some(a) = &l.a {
            for (i, row) in a.iter().enumerate() {
                let _ = writeln!(s, "  A[{i}] = [{}]", row.iter().map(|e| e.to_string()).collect::<Vec<_>>().join(", "));
            }
        }
        if let Some(b) = &l.b {
            for (i, row) in b.iter().enumerate() {
                let _ = writeln!(s, "  B[{i}] = [{}]", row.iter().map(|e| e.to_string()).collect::<Vec<_>>().join(", "));
            }
        }
        for (i, row) in l.a_values.iter().enumerate() {
            let _ = writeln!(s, "  A[{i}] ≈ [{}]", row.iter().map(|v| format!("{v:.6}")).collect::<Vec<_>>().join(", "));
        }
        for (i, row) in l.b_values.iter().enumerate() {
            let _ = writeln!(s, "  B[{i}] ≈ [{}]", row.iter().map(|v| format!("{v:.6}")).collect::<Vec<_>>().join(", "));
        }
        let ev: Vec<String> = l.eigenvalues.iter().map(|(r, i)| format!("{r:.6}{i:+.6}i")).collect();
        let _ = writeln!(s, "  eigenvalues: {}", ev.join(", "));
        let _ = writeln!(s, "  stability: {:?}", l.stability);
    }
    s
}

/// A LaTeX report (an `align*` environment per equation).
pub fn latex(d: &Derivation) -> String {
    let names = |x: &str| latex_name(d, x);
    let mut s = String::new();
    let _ = writeln!(s, "% lagrangen derivation of `{}`", d.model.name);
    for (n, e) in &d.definitions {
        let _ = writeln!(s, "\\begin{{equation*}}\n{} = {}\n\\end{{equation*}}", latex_symbol(n), e.to_latex(&names));
    }
    let n = d.nq();
    for i in 0..n {
        for j in i..n {
            let _ = writeln!(s, "\\begin{{align*}}\nM_{{{i}{j}}} &= {}\n\\end{{align*}}", grouped_latex(d, &d.mass_matrix[i][j]));
        }
    }
    for i in 0..n {
        let q = latex_symbol(&d.q[i]);
        for (k, c) in velocity_groups(d, &d.coriolis[i]) {
            let _ = writeln!(s, "\\begin{{align*}}\n[{}]_{{{q}}} &= {}\n\\end{{align*}}", k.to_latex(&names), grouped_latex(d, &c));
        }
        let _ = writeln!(s, "\\begin{{equation*}}\n\\frac{{\\partial V}}{{\\partial {q}}} = {}\n\\end{{equation*}}", d.potential_forces[i].to_latex(&names));
    }
    for l in &d.linearizations {
        if let Some(a) = &l.a {
            let rows: Vec<String> = a.iter().map(|r| r.iter().map(|e| e.to_latex(&names)).collect::<Vec<_>>().join(" & ")).collect();
            let _ = writeln!(s, "\\begin{{equation*}}\nA_{{{}}} = \\begin{{bmatrix}} {} \\end{{bmatrix}}\n\\end{{equation*}}", l.name, rows.join(" \\\\ "));
        }
    }
    s
}

fn ex(e: &Expr) -> Value {
    Value::String(e.to_string())
}

fn mat(m: &[Vec<Expr>]) -> Value {
    Value::Array(m.iter().map(|r| Value::Array(r.iter().map(ex).collect())).collect())
}

/// A machine-readable report. Expressions are strings in the model-file
/// expression syntax.
pub fn json(d: &Derivation) -> Value {
    json!({
        "model": d.model.name,
        "file": d.model.file.display().to_string(),
        "coordinates": d.q,
        "velocities": d.qd,
        "inputs": d.u,
        "parameters": d.model.parameters.iter().map(|p| json!({"name": p.name, "value": p.value, "unit": p.unit, "description": p.description})).collect::<Vec<_>>(),
        "definitions": d.definitions.iter().map(|(n, e)| json!({"name": n, "expr": ex(e)})).collect::<Vec<_>>(),
        "kinetic_energy": ex(&d.kinetic),
        "potential_energy": ex(&d.potential),
        "rayleigh": ex(&d.rayleigh),
        "mass_matrix": mat(&d.mass_matrix),
        "bias": d.bias.iter().map(ex).collect::<Vec<_>>(),
        "coriolis": d.coriolis.iter().map(ex).collect::<Vec<_>>(),
        "potential_forces": d.potential_forces.iter().map(ex).collect::<Vec<_>>(),
        "dissipative_forces": d.dissipative_forces.iter().map(ex).collect::<Vec<_>>(),
        "input_matrix": mat(&d.input_matrix),
        "generalized_forces": d.gen_forces.iter().map(ex).collect::<Vec<_>>(),
        "energy": ex(&d.energy),
        "closed_form": d.closed_form.as_ref().map(|c| json!({"qdd": ex(&c.qdd), "jacobian_x": c.jac_x.iter().map(ex).collect::<Vec<_>>(), "jacobian_u": c.jac_u.iter().map(ex).collect::<Vec<_>>()})),
        "outputs": d.outputs.iter().map(|o| json!({"name": o.name, "unit": o.unit, "expr": ex(&o.expr)})).collect::<Vec<_>>(),
        "linearizations": d.linearizations.iter().map(|l| json!({
            "name": l.name,
            "q": l.q.iter().map(ex).collect::<Vec<_>>(),
            "q_values": l.q_values,
            "a": l.a.as_ref().map(|a| mat(a)),
            "b": l.b.as_ref().map(|b| mat(b)),
            "a_values": l.a_values,
            "b_values": l.b_values,
            "eigenvalues": l.eigenvalues.iter().map(|(r, i)| json!([r, i])).collect::<Vec<_>>(),
            "stability": format!("{:?}", l.stability),
        })).collect::<Vec<_>>(),
    })
}
