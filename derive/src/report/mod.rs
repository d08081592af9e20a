//! Text, LaTeX and JSON reports of a derivation.
//!
//! The text ([`text()`]) and LaTeX ([`latex()`]) forms group each coefficient
//! by the mass and inertia parameters of the bodies (as the paper groups
//! its m3 and m4 terms), and the velocity terms by velocity products, each
//! group in its minimal form ([`crate::readable`]), so that a reader can
//! follow them. Definitions such as β stay symbols. The JSON form
//! ([`json()`]) holds the derived expressions themselves.

use serde_json::{Value, json};

use crate::algebra::expr::Expr;
use crate::derivation::Derivation;

pub mod latex;
mod lines;
pub mod text;

pub use crate::readable::{group_by, mass_parameters};
pub use latex::latex_symbol;
pub use text::text;

/// The complete LaTeX document of a derivation ([`latex::document`]).
pub fn latex(d: &Derivation) -> String {
    latex::document(d)
}

/// The derivation's equations as display math, one `\[…\]` block per
/// equation after a `%` comment naming it: what a report embeds.
pub fn latex_body(d: &Derivation) -> String {
    latex::equations(d).iter().map(|e| format!("% {}\n{}\n", e.title, e.display())).collect::<Vec<_>>().join("\n")
}

/// LaTeX spelling of a symbol: Greek names become Greek letters, `_dot`
/// becomes an overdot, digits become subscripts (`m2` → `m_{2}`).
pub fn latex_name(d: &Derivation, s: &str) -> String {
    let _ = d;
    latex_symbol(s)
}

/// The velocity-product structure of a coriolis term: (q̇_j q̇_k, coefficient).
pub fn velocity_groups(d: &Derivation, e: &Expr) -> Vec<(Expr, Expr)> {
    group_by(e, &|s| d.qd.iter().any(|v| v == s))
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
            "stability_words": l.stability.words(),
        })).collect::<Vec<_>>(),
    })
}
