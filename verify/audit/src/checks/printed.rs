//! The printed side of a comparison, and the derived side cut the same way.
//!
//! A printed group is the printed factor times each printed term, mapped to
//! the model's names and expanded; its key is the powers of the key symbols
//! ([`ModelCtx::keys`]: masses, velocities, accelerations, inputs) that most
//! of its terms share. A derived expression is expanded and its terms grouped
//! by the same keys, so that printed group and derived group meet by key.
//! Printed matrices are read entry by entry with their printed precision.

use std::collections::BTreeMap;

use lagrangen_derive::algebra::expr::Expr;
use lagrangen_derive::algebra::sym;

use super::R;
use super::model::ModelCtx;
use crate::algebra::{Key, key_of};
use crate::format::{Equation, PaperFile, printed_number};

/// A printed matrix: the values and the number of printed decimals of each entry.
pub(super) type PrintedMatrix = (Vec<Vec<f64>>, Vec<Vec<u32>>);

/// The sum of the terms.
pub(super) fn sum(v: &[Expr]) -> Expr {
    Expr::add(v.to_vec())
}

/// A printed group with its mapped term values.
pub(super) struct PGroup {
    /// The group's name in the transcription (`inertia.m3`).
    pub(super) name: String,
    /// Each printed term with the group's factor, as transcribed.
    pub(super) texts: Vec<String>,
    /// Each printed term times the factor, in the model's names, expanded.
    pub(super) values: Vec<Expr>,
    /// The key most of its terms have.
    pub(super) key: Key,
}

/// The printed groups of an equation; `skip_atoms`: without the groups of
/// its atoms (`M.*`), `only_atom`: only those of that atom.
pub(super) fn printed_groups(mc: &ModelCtx, e: &Equation, skip_atoms: bool, only_atom: Option<&str>) -> R<Vec<PGroup>> {
    let mut out = Vec::new();
    for g in &e.groups {
        let atom = e.atoms.iter().find(|a| g.name.starts_with(&format!("{a}.")));
        if (skip_atoms && atom.is_some()) || only_atom.is_some_and(|o| atom.map(|a| a.as_str()) != Some(o)) {
            continue;
        }
        let f = mc.translate(&g.factor)?;
        let mut values = Vec::new();
        let mut texts = Vec::new();
        for t in &g.terms {
            values.push(sym::expand(&Expr::mul(vec![f.clone(), mc.translate(t)?]))?);
            texts.push(if g.factor == "1" {
                t.clone()
            } else if t.starts_with('-') {
                format!("{}*({})", g.factor, t)
            } else {
                format!("{}*{}", g.factor, t)
            });
        }
        let mut counts: BTreeMap<Key, usize> = BTreeMap::new();
        for v in &values {
            if let Some(t) = v.terms().first() {
                *counts.entry(key_of(t, &mc.keys)).or_insert(0) += 1;
            }
        }
        let key = counts.into_iter().max_by_key(|(_, n)| *n).map(|(k, _)| k).unwrap_or_default();
        out.push(PGroup { name: g.name.clone(), texts, values, key });
    }
    Ok(out)
}

/// Groups of an expanded derived expression by key.
pub(super) fn derived_groups(mc: &ModelCtx, e: &Expr) -> R<BTreeMap<Key, Expr>> {
    let x = sym::expand(e)?;
    let mut g: BTreeMap<Key, Vec<Expr>> = BTreeMap::new();
    for t in x.terms() {
        g.entry(key_of(t, &mc.keys)).or_default().push(t.clone());
    }
    Ok(g.into_iter().map(|(k, v)| (k, Expr::add(v))).collect())
}

/// A printed matrix entry by entry.
pub(super) fn printed_matrix(file: &PaperFile, id: &str) -> R<PrintedMatrix> {
    let e = file.equation(id).ok_or_else(|| format!("no equation `{id}`"))?;
    let mut v = Vec::new();
    let mut dec = Vec::new();
    for row in &e.rows {
        let mut r = Vec::new();
        let mut d = Vec::new();
        for x in row {
            let (a, k) = printed_number(x).ok_or_else(|| format!("eq. {id}: `{x}` is not a number"))?;
            r.push(a);
            d.push(k);
        }
        v.push(r);
        dec.push(d);
    }
    Ok((v, dec))
}
