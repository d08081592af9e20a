//! The ground truth of the audit: each model of the transcription derived
//! by lagrangen from its mechanism file, with the paper's names mapped onto
//! the model's (`[models.<id>.symbols]`), the unit of every symbol, the
//! symbols that key a printed group, and the sample space of the zero test
//! ([`Space`]).

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use lagrangen_derive::algebra::expr::Expr;
use lagrangen_derive::model::dims::{dim_of, symbol_dims};
use lagrangen_derive::units::{Dim, parse_unit};
use lagrangen_derive::{Derivation, Model, algebra::sym};

use super::R;
use crate::algebra::{Space, neg};
use crate::format::{Equation, PaperFile, printed_number};

/// One model of the transcription, derived, with the symbol map.
pub(super) struct ModelCtx {
    /// lagrangen's derivation of the mechanism file.
    pub(super) d: Derivation,
    /// Paper name → model expression (`[models.<id>.symbols]`).
    pub(super) map: BTreeMap<String, Expr>,
    /// Units of the paper's own symbols (`[models.<id>.units]`).
    pub(super) paper_units: BTreeMap<String, Dim>,
    /// The unit of every symbol: the model's, `Q_<q>` (energy over the
    /// coordinate's unit), the atoms (the unit of M, for one coordinate),
    /// the paper's own.
    pub(super) dims: BTreeMap<String, Dim>,
    /// The symbols whose powers key a group (masses, velocities,
    /// accelerations, inputs, `Q_<q>`, atoms).
    pub(super) keys: BTreeSet<String>,
    /// Sample points and the zero test.
    pub(super) space: Space,
    /// Model name → paper name (for display).
    pub(super) names: BTreeMap<String, String>,
}

/// The symbol of the generalized force on the coordinate `q`.
pub(super) fn q_sym(q: &str) -> String {
    format!("Q_{q}")
}

impl ModelCtx {
    pub(super) fn new(file: &PaperFile, id: &str, root: &Path) -> R<ModelCtx> {
        let mm = &file.models[id];
        let path = root.join(&mm.file);
        let model = Model::load(&path).map_err(|e| format!("models.{id}.file = \"{}\" (relative to the transcription's folder, {}): {e}", mm.file, path.display()))?;
        let d = lagrangen_derive::derive(&model).map_err(|e| e.to_string())?;
        let mut map = BTreeMap::new();
        for (k, v) in &mm.symbols {
            map.insert(k.clone(), sym::parse_expr(v).map_err(|e| format!("models.{id}.symbols.{k}: {e}"))?);
        }
        let mut paper_units = BTreeMap::new();
        for (k, v) in &mm.units {
            paper_units.insert(k.clone(), parse_unit(v).map_err(|e| format!("models.{id}.units.{k}: {e}"))?);
        }
        let atoms: BTreeSet<String> =
            file.equation.iter().filter(|e| e.model.as_deref() == Some(id)).flat_map(|e| e.atoms.clone()).collect();
        let mut dims = symbol_dims(&d.model);
        for (i, q) in d.q.iter().enumerate() {
            let qd = d.model.coordinates[i].dim;
            dims.insert(q_sym(q), Dim::ENERGY / qd);
        }
        if d.nq() == 1 {
            let md = dim_of(&d.mass_matrix[0][0], &dims)?;
            for a in &atoms {
                dims.insert(a.clone(), md);
            }
        }
        for (k, v) in &paper_units {
            dims.insert(k.clone(), *v);
        }
        let mut keys: BTreeSet<String> = lagrangen_derive::report::mass_parameters(&d).into_iter().collect();
        keys.extend(d.qd.iter().cloned());
        keys.extend(d.qdd.iter().cloned());
        keys.extend(d.u.iter().cloned());
        keys.extend(d.q.iter().map(|q| q_sym(q)));
        keys.extend(atoms.iter().cloned());
        let mut nominal = d.model.param_values();
        let table_values = table_values(file, id);
        for k in paper_units.keys() {
            nominal.insert(k.clone(), table_values.get(k).copied().unwrap_or(1.0));
        }
        let mut free: BTreeSet<String> = d.qd.iter().chain(&d.qdd).chain(&d.u).cloned().collect();
        free.extend(d.q.iter().map(|q| q_sym(q)));
        free.extend(atoms.iter().cloned());
        let space = Space::new(d.q.clone(), d.definitions.clone(), nominal, free, 0x5eed_0001 + id.len() as u64);
        let mut names = BTreeMap::new();
        for (k, v) in &map {
            if let Expr::Sym(s) = v {
                names.entry(s.to_string()).or_insert_with(|| k.clone());
            }
        }
        Ok(ModelCtx { d, map, paper_units, dims, keys, space, names })
    }

    /// Parses a printed expression and maps it to the model's names.
    pub(super) fn translate(&self, text: &str) -> R<Expr> {
        let e = parse_paper(text)?;
        let e = e.substitute(&|s| self.map.get(s).cloned());
        for s in e.symbols() {
            if s != "pi" && !self.dims.contains_key(&s) {
                return Err(format!("`{text}`: the symbol `{s}` is neither mapped to the model nor given a unit"));
            }
        }
        Ok(e)
    }

    /// An expression in the paper's names of one equation (for display).
    pub(super) fn show(&self, e: &Expr, eq: &Equation) -> String {
        let used: BTreeSet<String> = eq
            .groups
            .iter()
            .flat_map(|g| g.terms.iter().chain(std::iter::once(&g.factor)))
            .chain(eq.rhs.iter())
            .flat_map(|t| parse_paper(t).map(|x| x.symbols()).unwrap_or_default())
            .collect();
        let rev: BTreeMap<String, String> = self
            .map
            .iter()
            .filter(|(k, _)| used.contains(*k))
            .filter_map(|(k, v)| if let Expr::Sym(s) = v { Some((s.to_string(), k.clone())) } else { None })
            .collect();
        e.substitute(&|s| rev.get(s).or_else(|| self.names.get(s)).map(|p| Expr::sym(p))).to_string()
    }

    /// The acceleration of the first coordinate.
    pub(super) fn qdd(&self) -> &str {
        &self.d.qdd[0]
    }
}

/// The printed values of a model's table rows, by paper symbol.
pub(super) fn table_values(file: &PaperFile, model: &str) -> BTreeMap<String, f64> {
    file.table
        .iter()
        .filter(|t| t.model == model)
        .flat_map(|t| t.rows.iter())
        .filter_map(|r| printed_number(&r.value).map(|(v, _)| (r.symbol.clone(), v)))
        .collect()
}

/// The derived residual M q̈ + h − Q with Q as the symbol `Q_<q>`.
pub(super) fn derived_residual(mc: &ModelCtx) -> Expr {
    let d = &mc.d;
    Expr::add(vec![
        Expr::mul(vec![d.mass_matrix[0][0].clone(), Expr::sym(&d.qdd[0])]),
        d.bias[0].clone(),
        neg(&Expr::sym(&q_sym(&d.q[0]))),
    ])
}

/// Parses a printed expression in the paper's names. Every name is
/// protected with a prefix while symbolica parses it, so that paper names
/// such as `gamma`, `E` or `I` are plain symbols; function names and `pi`
/// are kept.
pub(super) fn parse_paper(text: &str) -> R<Expr> {
    let b: Vec<char> = text.chars().collect();
    let mut out = String::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let prev_num = i > 0 && (b[i - 1].is_ascii_digit() || b[i - 1] == '.');
        if (c.is_ascii_alphabetic() || c == '_') && !prev_num {
            let s = i;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == '_') {
                i += 1;
            }
            let name: String = b[s..i].iter().collect();
            let mut j = i;
            while j < b.len() && b[j] == ' ' {
                j += 1;
            }
            if name == "pi" || (j < b.len() && b[j] == '(') {
                out.push_str(&name);
            } else {
                out.push_str("p__");
                out.push_str(&name);
            }
            continue;
        }
        out.push(c);
        i += 1;
    }
    let e = sym::parse_expr(&out).map_err(|m| format!("`{text}`: {m}"))?;
    Ok(e.substitute(&|s| s.strip_prefix("p__").map(Expr::sym)))
}
