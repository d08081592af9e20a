//! The checks of the audit (see the module documentation of [`super`]).
//! Everything here runs on symbolica's engine thread.

use std::collections::{BTreeMap, BTreeSet};
use std::ops::Neg;
use std::f64::consts::PI;
use std::path::Path;

use lagrangen_derive::model::dims::{dim_of, symbol_dims};
use lagrangen_derive::algebra::expr::{Expr, Rational};
use lagrangen_derive::units::{Dim, parse_unit};
use lagrangen_derive::{Derivation, Model, algebra::sym};
use nalgebra::DMatrix;

use lagrangen_derive::algebra::expr::lookup;

use super::algebra::{Key, Space, key_expr, key_of, key_ratio, neg, sub};
use super::format::{Equation, Kind, PaperFile, printed_number};
use super::{Audit, CheckKind, EquationStatus, Finding, Severity};

type R<T> = Result<T, String>;

/// A printed matrix: the values and the number of printed decimals of each entry.
type PrintedMatrix = (Vec<Vec<f64>>, Vec<Vec<u32>>);

/// Table-literal hits of one group: positions, terms, symbol, unit, table, unit found.
type LiteralHits = (Vec<usize>, Vec<String>, String, String, String, String);

/// One model of the transcription, derived, with the symbol map.
struct ModelCtx {
    d: Derivation,
    map: BTreeMap<String, Expr>,
    paper_units: BTreeMap<String, Dim>,
    dims: BTreeMap<String, Dim>,
    keys: BTreeSet<String>,
    space: Space,
    /// Model name → paper name (for display).
    names: BTreeMap<String, String>,
}

fn q_sym(q: &str) -> String {
    format!("Q_{q}")
}

impl ModelCtx {
    fn new(file: &PaperFile, id: &str, root: &Path) -> R<ModelCtx> {
        let mm = &file.models[id];
        let path = root.join(&mm.file);
        let model = Model::load(&path).map_err(|e| e.to_string())?;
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
    fn translate(&self, text: &str) -> R<Expr> {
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
    fn show(&self, e: &Expr, eq: &Equation) -> String {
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

    fn qdd(&self) -> &str {
        &self.d.qdd[0]
    }
}

fn table_values(file: &PaperFile, model: &str) -> BTreeMap<String, f64> {
    file.table
        .iter()
        .filter(|t| t.model == model)
        .flat_map(|t| t.rows.iter())
        .filter_map(|r| printed_number(&r.value).map(|(v, _)| (r.symbol.clone(), v)))
        .collect()
}

/// How a printed group relates to its derived counterpart.
#[derive(Debug, Clone)]
enum Outcome {
    Match,
    /// derived = ratio × printed, for the whole group.
    Scaled(Expr),
    /// One printed term is wrong; `flipped`: the rest of the group has the opposite sign.
    Term { flipped: bool, index: usize, fault: Fault },
    /// The printed group lacks this derived term.
    Dropped { flipped: bool, term: Expr },
    /// No single-term explanation; the difference printed − derived.
    Unexplained(Expr),
}

#[derive(Debug, Clone)]
enum Fault {
    /// The printed term should not be there.
    Extra,
    /// should = ratio × printed.
    Related { ratio: Expr, should: Expr },
    /// should = printed with `from` replaced by `to`.
    Swapped { from: Expr, to: Expr, should: Expr },
    /// should, with no simple relation to the printed term.
    Replaced { should: Expr },
}

fn sum(v: &[Expr]) -> Expr {
    Expr::add(v.to_vec())
}

/// Compares the printed terms of one group with the derived group value.
fn analyze(sp: &Space, printed: &[Expr], derived: &Expr) -> R<Outcome> {
    let total = sum(printed);
    if sp.zero(&sub(&total, derived))? {
        return Ok(Outcome::Match);
    }
    if !total.is_zero()
        && !derived.is_zero()
        && let Some(r) = sp.fit_monomial(derived, &total)
        && sp.zero(&sub(derived, &Expr::mul(vec![r.clone(), total.clone()])))?
    {
        return Ok(Outcome::Scaled(r));
    }
    for flipped in [false, true] {
        let d = if flipped { neg(derived) } else { derived.clone() };
        let mut related = Vec::new();
        let mut replaced = Vec::new();
        for i in 0..printed.len() {
            let others: Vec<Expr> = printed.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, t)| t.clone()).collect();
            let should = sub(&d, &sum(&others));
            if sp.zero(&should)? {
                related.push((i, Fault::Extra));
                continue;
            }
            if let Some(r) = sp.fit_monomial(&should, &printed[i]) {
                let cand = Expr::mul(vec![r.clone(), printed[i].clone()]);
                if sp.zero(&sub(&should, &cand))? {
                    let should = sym::expand(&cand)?;
                    related.push((i, classify_swap(sp, &printed[i], &r, &should)?));
                    continue;
                }
            }
            if let Some(m) = sp.fit_monomial(&should, &Expr::num(1))
                && sp.zero(&sub(&should, &m))?
            {
                replaced.push((i, Fault::Replaced { should: m }));
            }
        }
        let extra: Vec<usize> = related.iter().filter(|(_, f)| matches!(f, Fault::Extra)).map(|(i, _)| *i).collect();
        if extra.len() == 1 {
            return Ok(Outcome::Term { flipped, index: extra[0], fault: Fault::Extra });
        }
        if related.len() == 1 {
            let (index, fault) = related.pop().unwrap();
            return Ok(Outcome::Term { flipped, index, fault });
        }
        let rest = sub(&d, &total);
        if let Some(m) = sp.fit_monomial(&rest, &Expr::num(1))
            && sp.zero(&sub(&rest, &m))?
        {
            return Ok(Outcome::Dropped { flipped, term: m });
        }
        if related.is_empty() && replaced.len() == 1 {
            let (index, fault) = replaced.pop().unwrap();
            return Ok(Outcome::Term { flipped, index, fault });
        }
    }
    Ok(Outcome::Unexplained(sub(&total, derived)))
}

/// A relation `should = r·printed` where r = (b/a)^k and printed[a → b] = should is a swap.
fn classify_swap(sp: &Space, printed: &Expr, r: &Expr, should: &Expr) -> R<Fault> {
    let fs = r.factors();
    let non_num: Vec<&Expr> = fs.iter().filter(|f| !matches!(f, Expr::Num(_))).collect();
    let num_ok = fs.iter().all(|f| !matches!(f, Expr::Num(_)));
    if num_ok && non_num.len() == 2 {
        let (base_exp, other) = (split_pow(non_num[0]), split_pow(non_num[1]));
        if base_exp.1.to_f64() * other.1.to_f64() < 0.0 {
            let (from, to) = if base_exp.1.num < 0 { (base_exp.0, other.0) } else { (other.0, base_exp.0) };
            let swapped = printed.replace(&from, &to);
            if sp.zero(&sub(should, &swapped))? {
                return Ok(Fault::Swapped { from, to, should: should.clone() });
            }
            // Both present: exchanged.
            let tmp = Expr::sym("swap__tmp");
            let exchanged = printed.replace(&from, &tmp).replace(&to, &from).replace(&tmp, &to);
            if sp.zero(&sub(should, &exchanged))? {
                return Ok(Fault::Swapped { from, to, should: should.clone() });
            }
        }
    }
    Ok(Fault::Related { ratio: r.clone(), should: should.clone() })
}

fn split_pow(e: &Expr) -> (Expr, Rational) {
    match e {
        Expr::Pow(b, p) => ((**b).clone(), *p),
        other => (other.clone(), Rational::ONE),
    }
}

/// The power of `atom` in a monomial (sin, cos, symbols; a root definition counts in its own powers).
fn power_in(t: &Expr, atom: &Expr) -> Rational {
    let (base, unit) = split_pow(atom);
    let mut p = Rational::ZERO;
    for f in t.factors() {
        let (b, e) = split_pow(f);
        if b == base {
            p = p.checked_add(e).unwrap_or(p);
        }
    }
    // In units of the atom (√β counts β^(1/2) as 1).
    Rational::new(p.num * unit.den, p.den * unit.num)
}

/// A readable description of `should = ratio × printed`.
fn describe_ratio(ratio: &Expr, printed: &Expr, names: &dyn Fn(&Expr) -> String) -> String {
    let mut c = Rational::ONE;
    let mut atoms = Vec::new();
    for f in ratio.factors() {
        match f {
            Expr::Num(r) => c = *r,
            other => atoms.push(split_pow(other)),
        }
    }
    let mut parts = Vec::new();
    if c.num < 0 {
        parts.push("sign flipped".to_string());
        c = c.neg();
    }
    if !c.is_one() {
        parts.push(format!("wrong numeric factor (should be multiplied by {c})"));
    }
    for (a, e) in &atoms {
        let (base, unit) = match a {
            Expr::Pow(b, u) => ((**b).clone(), *u),
            other => (other.clone(), Rational::ONE),
        };
        let e_base = e.checked_mul(unit).unwrap_or(*e);
        let have = power_in(printed, &Expr::pow(base.clone(), Rational::ONE));
        let want = have.checked_add(e_base).unwrap_or(have);
        let bn = names(&base);
        if have.is_zero() {
            parts.push(format!("missing factor {}", names(&Expr::pow(base.clone(), e_base))));
        } else if want.is_zero() {
            parts.push(format!("extra factor {}", names(&Expr::pow(base.clone(), have))));
        } else {
            parts.push(format!("wrong power of {bn} (printed {bn}^{have}, derived {bn}^{want})"));
        }
    }
    if parts.is_empty() { "differs".into() } else { parts.join(", ") }
}

struct Auditor<'a> {
    file: &'a PaperFile,
    models: &'a BTreeMap<String, ModelCtx>,
    findings: Vec<Finding>,
    status: Vec<EquationStatus>,
}

/// A printed group with its mapped term values.
struct PGroup {
    name: String,
    texts: Vec<String>,
    values: Vec<Expr>,
    key: Key,
}

pub(super) fn audit_on_engine(file: &PaperFile, root: &Path, name: &str) -> R<Audit> {
    let mut models = BTreeMap::new();
    for id in file.models.keys() {
        models.insert(id.clone(), ModelCtx::new(file, id, root)?);
    }
    let mut a = Auditor { file, models: &models, findings: vec![], status: vec![] };
    for t in &file.table {
        a.table(t)?;
    }
    for e in &file.equation {
        let before = a.findings.len();
        a.equation(e).map_err(|m| format!("equation {}: {m}", e.id))?;
        let n = a.findings.len() - before;
        if let Some(s) = a.status.iter_mut().find(|s| s.id == e.id) {
            s.findings = n;
        } else {
            a.status.push(EquationStatus {
                id: e.id.clone(),
                title: e.title.clone(),
                counterpart: e.counterpart.clone().unwrap_or_else(|| "—".into()),
                symbolic_zero: None,
                max_relative_difference: None,
                findings: n,
            });
        }
    }
    a.units_severity();
    for (i, f) in a.findings.iter_mut().enumerate() {
        f.number = i + 1;
    }
    Ok(Audit { paper: file.paper.title.clone(), transcription: name.to_string(), equations: a.status, findings: a.findings })
}

fn fmt_num(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) { format!("{v:.6}").trim_end_matches('0').trim_end_matches('.').to_string() } else { format!("{v:.6e}") }
}

fn fmt_mat(m: &[Vec<f64>]) -> String {
    let rows: Vec<String> = m.iter().map(|r| format!("[{}]", r.iter().map(|v| fmt_num(*v)).collect::<Vec<_>>().join(", "))).collect();
    format!("[{}]", rows.join(", "))
}

fn eig2(a: &[Vec<f64>]) -> String {
    let m = DMatrix::from_fn(a.len(), a.len(), |i, j| a[i][j]);
    let ev = m.complex_eigenvalues();
    let parts: Vec<String> = ev
        .iter()
        .map(|z| if z.im.abs() < 1e-12 { fmt_num(z.re) } else { format!("{} {} {}i", fmt_num(z.re), if z.im < 0.0 { "-" } else { "+" }, fmt_num(z.im.abs())) })
        .collect();
    let stable = ev.iter().all(|z| z.re < 0.0);
    format!("eigenvalues {} ({})", parts.join(", "), if stable { "stable" } else { "unstable" })
}

impl<'a> Auditor<'a> {
    fn push(&mut self, f: Finding) {
        self.findings.push(f);
    }

    fn model(&self, e: &Equation) -> R<&'a ModelCtx> {
        let id = e.model.as_deref().ok_or("this kind of equation needs `model`")?;
        self.models.get(id).ok_or_else(|| format!("unknown model `{id}`"))
    }

    fn printed_groups(&self, mc: &ModelCtx, e: &Equation, skip_atoms: bool, only_atom: Option<&str>) -> R<Vec<PGroup>> {
        printed_groups(mc, e, skip_atoms, only_atom)
    }
}

fn printed_groups(mc: &ModelCtx, e: &Equation, skip_atoms: bool, only_atom: Option<&str>) -> R<Vec<PGroup>> {
    {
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

}

impl<'a> Auditor<'a> {
    fn equation(&mut self, e: &Equation) -> R<()> {
        match e.kind {
            Kind::Residual => self.residual(e),
            Kind::StateSpace => self.state_space(e),
            Kind::Expression => self.expression(e),
            Kind::Chain => self.chain(e),
            Kind::Matrix => self.matrix(e),
            Kind::LinearModel => self.linear_model(e),
            Kind::Gains => self.gains(e),
        }
    }

    fn status(&mut self, e: &Equation, mc: &ModelCtx, printed: &Expr, derived: &Expr) -> R<()> {
        let diff = sub(printed, derived);
        let zero = mc.space.zero(&diff)?;
        let mut worst: f64 = 0.0;
        let mut exprs: Vec<&Expr> = vec![printed, derived];
        exprs.extend(derived.terms().iter().chain(printed.terms()));
        for v in mc.space.at_points(&exprs) {
            let scale: f64 = v[2..].iter().map(|t| t.abs()).sum();
            worst = worst.max((v[0] - v[1]).abs() / scale.max(1e-300));
        }
        self.status.push(EquationStatus {
            id: e.id.clone(),
            title: e.title.clone(),
            counterpart: e.counterpart.clone().unwrap_or_else(|| "—".into()),
            symbolic_zero: Some(zero),
            max_relative_difference: Some(worst),
            findings: 0,
        });
        Ok(())
    }

    /// Groups of an expanded derived expression by key.
    fn derived_groups(mc: &ModelCtx, e: &Expr) -> R<BTreeMap<Key, Expr>> {
        let x = sym::expand(e)?;
        let mut g: BTreeMap<Key, Vec<Expr>> = BTreeMap::new();
        for t in x.terms() {
            g.entry(key_of(t, &mc.keys)).or_default().push(t.clone());
        }
        Ok(g.into_iter().map(|(k, v)| (k, Expr::add(v))).collect())
    }

    /// Matches printed groups to derived groups and reports every difference.
    /// `fault_effect` gives severity and consequence of a group delta (printed − derived).
    #[allow(clippy::too_many_arguments)]
    fn compare_groups(
        &mut self,
        e: &Equation,
        mc: &ModelCtx,
        printed: &[PGroup],
        derived: &BTreeMap<Key, Expr>,
        check: CheckKind,
        against: &str,
        effect: &dyn Fn(&Expr) -> (Severity, String),
    ) -> R<()> {
        let mut used: BTreeSet<Key> = BTreeSet::new();
        let mut pending = Vec::new();
        for (gi, g) in printed.iter().enumerate() {
            if let Some(d) = derived.get(&g.key)
                && !used.contains(&g.key)
            {
                used.insert(g.key.clone());
                let o = analyze(&mc.space, &g.values, d)?;
                self.report_outcome(e, mc, g, d, None, &o, check, against, effect)?;
            } else {
                pending.push(gi);
            }
        }
        // Groups whose printed factor differs from every derived one: pair each
        // with the unused derived group that explains it most simply.
        for gi in pending {
            let g = &printed[gi];
            let mut best: Option<(usize, Key, Expr, Vec<Expr>, Outcome, Expr)> = None;
            let cands: Vec<(Key, Expr)> = derived.iter().filter(|(k, _)| !used.contains(*k)).map(|(k, v)| (k.clone(), v.clone())).collect();
            for (k, d) in cands {
                let kr = key_ratio(&k, &g.key);
                let rho = key_expr(&kr);
                let scaled: Vec<Expr> = g.values.iter().map(|v| sym::expand(&Expr::mul(vec![rho.clone(), v.clone()]))).collect::<R<_>>()?;
                let o = analyze(&mc.space, &scaled, &d)?;
                let score = match &o {
                    Outcome::Match => 0,
                    Outcome::Term { .. } | Outcome::Dropped { .. } => 100,
                    Outcome::Scaled(r) => 200 + 10 * r.factors().iter().filter(|f| !matches!(f, Expr::Num(_))).count(),
                    Outcome::Unexplained(_) => continue,
                } + kr.values().map(|e| e.unsigned_abs() as usize).sum::<usize>();
                if best.as_ref().is_none_or(|b| score < b.0) {
                    best = Some((score, k, d, scaled, o, rho));
                }
            }
            let Some((_, k, d, scaled, o, rho)) = best else {
                let delta = sum(&g.values);
                let (severity, consequence) = effect(&delta);
                self.push(Finding {
                    number: 0,
                    equation: e.id.clone(),
                    group: Some(g.name.clone()),
                    position: None,
                    check,
                    kind: "extra group (no derived counterpart)".into(),
                    printed: g.texts.join(" + "),
                    derived: "0".into(),
                    evidence: vec![format!("{against} has no group with the factor {}", mc.show(&key_expr(&g.key), e))],
                    severity,
                    consequence,
                });
                continue;
            };
            used.insert(k.clone());
            let pk = key_expr(&g.key);
            let dk = key_expr(&k);
            // The whole relation of the group: the key ratio times a group-level factor.
            let (ratio, whole) = match &o {
                Outcome::Match => (rho.clone(), true),
                Outcome::Scaled(r) => (sym::expand(&Expr::mul(vec![rho.clone(), r.clone()]))?, true),
                _ => (rho.clone(), false),
            };
            let kind = match classify_swap(&mc.space, &pk, &ratio, &dk)? {
                Fault::Swapped { from, to, .. } => {
                    format!("swapped symbol in the group's factor: {} printed where the derivation has {}", mc.show(&from, e), mc.show(&to, e))
                }
                _ => format!("group factor: {}", describe_ratio(&ratio, &sum(&g.values), &|x| mc.show(x, e))),
            };
            let delta = sub(&sum(&g.values), &d);
            let (severity, consequence) = effect(&delta);
            self.push(Finding {
                number: 0,
                equation: e.id.clone(),
                group: Some(g.name.clone()),
                position: None,
                check,
                kind,
                printed: g.texts.join(" + "),
                derived: mc.show(&sym::expand(&d)?, e),
                evidence: vec![format!(
                    "{against} = ({}) × printed group, proved symbolically (printed factor {}, derived {})",
                    mc.show(&ratio, e),
                    mc.show(&pk, e),
                    mc.show(&dk, e)
                )],
                severity,
                consequence,
            });
            if !whole {
                let g2 = PGroup { name: g.name.clone(), texts: g.texts.clone(), values: scaled, key: k.clone() };
                self.report_outcome(e, mc, &g2, &d, Some(&g.values), &o, check, against, effect)?;
            }
        }
        for (k, d) in derived {
            if used.contains(k) || d.is_zero() {
                continue;
            }
            let (severity, consequence) = effect(&neg(d));
            self.push(Finding {
                number: 0,
                equation: e.id.clone(),
                group: None,
                position: None,
                check,
                kind: "dropped group".into(),
                printed: "0".into(),
                derived: mc.show(d, e),
                evidence: vec![format!("{against} has this group and the printed equation has none with the factor {}", mc.show(&key_expr(k), e))],
                severity,
                consequence,
            });
        }
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn report_outcome(
        &mut self,
        e: &Equation,
        mc: &ModelCtx,
        g: &PGroup,
        d: &Expr,
        original: Option<&[Expr]>,
        o: &Outcome,
        check: CheckKind,
        against: &str,
        effect: &dyn Fn(&Expr) -> (Severity, String),
    ) -> R<()> {
        let show = |x: &Expr| mc.show(x, e);
        let point = &mc.space.points[0];
        let at = |x: &Expr| mc.space.eval(x, point);
        let orig = original.unwrap_or(&g.values);
        let group_delta = sub(&sum(orig), d);
        let (kind, position, printed, derived, mut evidence) = match o {
            Outcome::Match => return Ok(()),
            Outcome::Scaled(r) => {
                let desc = describe_ratio(r, &sum(&g.values), &show);
                let full = sym::expand(d)?;
                (
                    format!("whole group: {desc}"),
                    None,
                    g.texts.join(" + "),
                    show(&full),
                    vec![format!("{against} = ({}) × printed group, proved symbolically", show(r))],
                )
            }
            Outcome::Term { flipped, index, fault } => {
                let i = *index;
                let prefix = if *flipped { "the rest of the group has the opposite sign; " } else { "" };
                let p = &g.values[i];
                let (kind, should) = match fault {
                    Fault::Extra => ("extra term".to_string(), Expr::zero()),
                    Fault::Related { ratio, should } => (describe_ratio(ratio, p, &show), should.clone()),
                    Fault::Swapped { from, to, should } => (format!("swapped symbol: {} printed where the derivation has {}", show(from), show(to)), should.clone()),
                    Fault::Replaced { should } => ("wrong term".to_string(), should.clone()),
                };
                let ev = vec![
                    format!(
                        "should-be term = derived group − (printed group − this term) = {}; (printed group with it) − derived group = 0 symbolically",
                        show(&should)
                    ),
                    format!("numerically at the sample point ({}): printed term {}, should-be {}", point_text(mc, point, &sum(&g.values)), fmt_num(at(p)), fmt_num(at(&should))),
                ];
                (format!("{prefix}{kind}"), Some(i + 1), g.texts[i].clone(), show(&should), ev)
            }
            Outcome::Dropped { flipped, term } => {
                let prefix = if *flipped { "the group has the opposite sign; " } else { "" };
                (
                    format!("{prefix}dropped term"),
                    Some(g.values.len() + 1),
                    "(absent)".into(),
                    show(term),
                    vec![format!("derived group − printed group = {} symbolically", show(term))],
                )
            }
            Outcome::Unexplained(diff) => {
                let n = mc.space.normal(diff)?;
                (
                    "group differs (no single-term explanation)".into(),
                    None,
                    g.texts.join(" + "),
                    show(&sym::expand(d)?),
                    vec![
                        format!("printed − derived ≠ 0: its reduced numerator has {} terms", n.terms().len()),
                        format!("numerically at the sample point ({}): printed {}, derived {}", point_text(mc, point, diff), fmt_num(at(&sum(&g.values))), fmt_num(at(d))),
                    ],
                )
            }
        };
        evidence.push(format!("compared with {against}"));
        let (severity, consequence) = effect(&group_delta);
        self.push(Finding {
            number: 0,
            equation: e.id.clone(),
            group: Some(g.name.clone()),
            position,
            check,
            kind,
            printed,
            derived,
            evidence,
            severity,
            consequence,
        });
        Ok(())
    }

    /// Unit of every printed term against `want`; a group whose terms all have
    /// the same wrong unit is one finding.
    fn units(&mut self, e: &Equation, mc: &ModelCtx, groups: &[PGroup], want: Dim, what: &str) {
        for g in groups {
            let mut bad = Vec::new();
            for (i, v) in g.values.iter().enumerate() {
                let syms = v.symbols();
                if syms.iter().all(|s| mc.dims.get(s).is_none_or(|d| d.is_dimensionless())) {
                    continue; // a pure number
                }
                match dim_of(v, &mc.dims) {
                    Ok(d) if d == want => {}
                    Ok(d) => bad.push((i, d.to_string())),
                    Err(m) => bad.push((i, m)),
                }
            }
            let whole = bad.len() > 1 && bad.len() == g.values.len() && bad.iter().all(|b| b.1 == bad[0].1);
            let items: Vec<(Option<usize>, String, String)> = if whole {
                vec![(None, g.texts.join(" + "), format!("all {} terms of the group have unit {}", bad.len(), bad[0].1))]
            } else {
                bad.iter().map(|(i, u)| (Some(i + 1), g.texts[*i].clone(), format!("the term has unit {u}"))).collect()
            };
            for (position, printed, has) in items {
                self.push(Finding {
                    number: 0,
                    equation: e.id.clone(),
                    group: Some(g.name.clone()),
                    position,
                    check: CheckKind::Units,
                    kind: "wrong unit".into(),
                    printed,
                    derived: format!("a term of unit {want}"),
                    evidence: vec![format!("{has}; {what} has unit {want} (units of the model and of the transcription)")],
                    severity: Severity::Typo,
                    consequence: "the printed equation is dimensionally inconsistent".into(),
                });
            }
        }
    }

    /// A unit finding takes the severity of a term finding at the same place.
    fn units_severity(&mut self) {
        let others: Vec<(String, Option<String>, Option<usize>, Severity)> = self
            .findings
            .iter()
            .filter(|f| f.check != CheckKind::Units)
            .map(|f| (f.equation.clone(), f.group.clone(), f.position, f.severity))
            .collect();
        for f in self.findings.iter_mut().filter(|f| f.check == CheckKind::Units) {
            if let Some(s) = others
                .iter()
                .find(|o| o.0 == f.equation && o.1 == f.group && (o.2 == f.position || o.2.is_none()))
                .map(|o| o.3)
            {
                f.severity = s;
            }
        }
    }

    /// Numerical linearization at the equilibrium `eqname` of a residual R(q, q̇, q̈) = 0
    /// (`residual = true`) or of q̈ = f(q, q̇). One coordinate.
    fn linearize(mc: &ModelCtx, expr: &Expr, residual: bool, q0: f64) -> Vec<Vec<f64>> {
        let d = &mc.d;
        let mut base: BTreeMap<String, f64> = d.model.param_values();
        for s in mc.paper_units.keys() {
            base.entry(s.clone()).or_insert(f64::NAN);
        }
        for u in &d.u {
            base.insert(u.clone(), 0.0);
        }
        base.insert(q_sym(&d.q[0]), 0.0);
        let f = |q: f64, qd: f64| -> f64 {
            let mut env = base.clone();
            env.insert(d.q[0].clone(), q);
            env.insert(d.qd[0].clone(), qd);
            for (n, x) in &d.definitions {
                let v = x.eval(&|s| lookup(&env, s));
                env.insert(n.clone(), v);
            }
            if residual {
                env.insert(d.qdd[0].clone(), 0.0);
                let r0 = expr.eval(&|s| lookup(&env, s));
                env.insert(d.qdd[0].clone(), 1.0);
                let r1 = expr.eval(&|s| lookup(&env, s));
                -r0 / (r1 - r0)
            } else {
                expr.eval(&|s| lookup(&env, s))
            }
        };
        let h = 1e-6;
        let a21 = (f(q0 + h, 0.0) - f(q0 - h, 0.0)) / (2.0 * h);
        let a22 = (f(q0, h) - f(q0, -h)) / (2.0 * h);
        vec![vec![0.0, 1.0], vec![a21, a22]]
    }

    /// ∂q̈/∂Q at (q0, 0) of a residual or state-space form (the input column of B for Q).
    fn input_gain(mc: &ModelCtx, expr: &Expr, residual: bool, q0: f64) -> f64 {
        let d = &mc.d;
        let mut env: BTreeMap<String, f64> = d.model.param_values();
        for u in &d.u {
            env.insert(u.clone(), 0.0);
        }
        env.insert(d.q[0].clone(), q0);
        env.insert(d.qd[0].clone(), 0.0);
        for (n, x) in &d.definitions {
            let v = x.eval(&|s| lookup(&env, s));
            env.insert(n.clone(), v);
        }
        let mut f = |qv: f64| -> f64 {
            env.insert(q_sym(&d.q[0]), qv);
            if residual {
                env.insert(d.qdd[0].clone(), 0.0);
                let r0 = expr.eval(&|s| lookup(&env, s));
                env.insert(d.qdd[0].clone(), 1.0);
                let r1 = expr.eval(&|s| lookup(&env, s));
                -r0 / (r1 - r0)
            } else {
                expr.eval(&|s| lookup(&env, s))
            }
        };
        (f(1.0) - f(-1.0)) / 2.0
    }

    fn lin<'m>(mc: &'m ModelCtx, name: &str) -> R<&'m lagrangen_derive::Linearization> {
        mc.d.linearizations.iter().find(|l| l.name == name).ok_or_else(|| format!("the model has no equilibrium `{name}`"))
    }

    fn printed_matrix(&self, id: &str) -> R<PrintedMatrix> {
        printed_matrix(self.file, id)
    }
}

/// A printed matrix entry by entry.
fn printed_matrix(file: &PaperFile, id: &str) -> R<PrintedMatrix> {
    {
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
}

/// How a fault in a residual or state-space entry changes the linearization.
fn effect_fn<'b>(file: &'b PaperFile, e: &'b Equation, mc: &'b ModelCtx, base: Expr, residual: bool) -> impl Fn(&Expr) -> (Severity, String) + 'b {
    {
        move |delta: &Expr| {
            let Some(eqname) = e.equilibrium.as_deref() else {
                return (Severity::Typo, format!("no printed result of the paper depends on eq. {}", e.id));
            };
            let Ok(l) = Auditor::lin(mc, eqname) else {
                return (Severity::Typo, String::new());
            };
            let q0 = l.q_values[0];
            let faulty = Expr::add(vec![base.clone(), delta.clone()]);
            let faulty = mc.d.inline_definitions(&faulty);
            let faulty = substitute_atoms(e, mc, &faulty, false);
            let a_f = Auditor::linearize(mc, &faulty, residual, q0);
            let a_d = &l.a_values;
            let effect = (0..2).flat_map(|i| (0..2).map(move |j| (i, j))).map(|(i, j)| (a_f[i][j] - a_d[i][j]).abs()).fold(0.0, f64::max);
            if effect < 1e-7 * (1.0 + a_d[1][0].abs()) {
                // A is unchanged; the input column of B may not be.
                let base_full = substitute_atoms(e, mc, &mc.d.inline_definitions(&base), false);
                let b_f = Auditor::input_gain(mc, &faulty, residual, q0);
                let b_d = Auditor::input_gain(mc, &base_full, residual, q0);
                if (b_f - b_d).abs() > 1e-9 * b_d.abs().max(1e-300) {
                    let used = format!(
                        "A at {eqname} is unchanged, but used as printed eq. {} gives ∂(q̈)/∂{} = {} there instead of the derivation's 1/M = {}",
                        e.id,
                        q_sym(&mc.d.q[0]),
                        fmt_num(b_f),
                        fmt_num(b_d)
                    );
                    if let Some(bid) = e.downstream_b.as_deref()
                        && let Ok((pb, dec)) = printed_matrix(file, bid)
                        && pb.len() == 2
                        && entry_matches(pb[1][0], dec[1][0], b_f)
                    {
                        return (Severity::WrongResult, format!("{used}; the printed B of eq. {bid} ({}) follows the printed form, i.e. the input there is not the torque of eq. {}", fmt_num(pb[1][0]), e.id));
                    }
                    return (Severity::Inconsistency, used);
                }
                return (Severity::Typo, format!("none at {eqname}: the linearization there is unchanged (A = {})", fmt_mat(a_d)));
            }
            let used = format!("used as printed (all else as derived), eq. {} gives A = {} at {eqname}, {}; the derivation gives A = {}", e.id, fmt_mat(&a_f), eig2(&a_f), fmt_mat(a_d));
            let Some(ds) = e.downstream.as_deref() else {
                return (Severity::WrongResult, used);
            };
            match printed_matrix(file, ds) {
                Ok((pa, dec)) if matches_printed(&pa, &dec, a_d) => {
                    (Severity::Inconsistency, format!("{used}; the printed eq. {ds} agrees with the derivation, not with eq. {} as printed", e.id))
                }
                Ok((pa, dec)) if matches_printed(&pa, &dec, &a_f) => (Severity::WrongResult, format!("{used}; the printed eq. {ds} follows the faulty form")),
                _ => (Severity::Inconsistency, used),
            }
        }
    }

}

impl<'a> Auditor<'a> {
    // ------------------------------------------------------------------ residual
    fn residual(&mut self, e: &Equation) -> R<()> {
        let mc: &'a ModelCtx = self.model(e)?;
        if mc.d.nq() != 1 {
            return Err("residual entries are supported for one coordinate".into());
        }
        let derived = derived_residual(mc);
        let groups = self.printed_groups(mc, e, false, None)?;
        let printed: Vec<Expr> = groups.iter().flat_map(|g| g.values.clone()).collect();
        self.status(e, mc, &sum(&printed), &derived)?;
        let dg = Self::derived_groups(mc, &derived)?;
        let effect = effect_fn(self.file, e, mc, derived.clone(), true);
        let mut tmp = Auditor { file: self.file, models: self.models, findings: vec![], status: vec![] };
        tmp.compare_groups(e, mc, &groups, &dg, CheckKind::Term, "the derivation (lagrangen)", &effect)?;
        let want = mc.dims[&q_sym(&mc.d.q[0])];
        tmp.units(e, mc, &groups, want, "the generalized force");
        tmp.velocity_consistency(e, mc, &groups)?;
        self.findings.extend(tmp.findings);
        self.consequence(e, mc, &sum(&printed), true)?;
        Ok(())
    }

    /// The θ̇² coefficient of a printed equation of motion must be ½·dM/dθ of its printed M.
    fn velocity_consistency(&mut self, e: &Equation, mc: &ModelCtx, groups: &[PGroup]) -> R<()> {
        let q = mc.d.q[0].clone();
        let qd = mc.d.qd[0].clone();
        let qdd = mc.d.qdd[0].clone();
        let inertia: Vec<&PGroup> = groups.iter().filter(|g| g.key.get(&qdd) == Some(&1)).collect();
        let velocity: Vec<&PGroup> =
            groups.iter().filter(|g| g.key.get(&qd) == Some(&2) || g.key.get(&qdd) == Some(&2)).collect();
        if inertia.is_empty() || velocity.is_empty() {
            return Ok(());
        }
        let m_p = sym::expand(&Expr::mul(vec![sum(&inertia.iter().flat_map(|g| g.values.clone()).collect::<Vec<_>>()), Expr::pow(Expr::sym(&qdd), Rational::int(-1))]))?;
        let half_dm = sym::expand(&Expr::mul(vec![Expr::rat(Rational::HALF), mc.space.dq(&m_p, &q)?]))?;
        let refg = Self::derived_groups(mc, &half_dm)?;
        for g in velocity {
            let vel_part: Key = g.key.iter().filter(|(s, _)| **s == qd || **s == qdd).map(|(s, e)| (s.clone(), *e)).collect();
            let inv = key_expr(&key_ratio(&Key::new(), &vel_part));
            let coef: Vec<Expr> = g.values.iter().map(|v| sym::expand(&Expr::mul(vec![v.clone(), inv.clone()]))).collect::<R<_>>()?;
            let mass_key = key_ratio(&g.key, &vel_part);
            let Some(r) = refg.get(&mass_key) else { continue };
            if mc.space.zero(&sub(&sum(&coef), r))? {
                continue;
            }
            let point = &mc.space.points[0];
            let inertia_names: Vec<String> = inertia.iter().map(|g| g.name.clone()).collect();
            self.push(Finding {
                number: 0,
                equation: e.id.clone(),
                group: Some(g.name.clone()),
                position: None,
                check: CheckKind::Consistency,
                kind: "velocity coefficient is not ½·dM/dθ of the printed M".into(),
                printed: g.texts.join(" + "),
                derived: format!("½·d/d{}({}) = {}", mc.show(&Expr::sym(&q), e), inertia_names.join(" + "), mc.show(r, e)),
                evidence: vec![
                    format!(
                        "no derivation needed: with the printed M (groups {}), printed − ½·dM/dθ ≠ 0 symbolically; at the sample point ({}): printed {}, ½·dM/dθ {}",
                        inertia_names.join(", "),
                        point_text(mc, point, r),
                        fmt_num(mc.space.eval(&sum(&coef), point)),
                        fmt_num(mc.space.eval(r, point))
                    ),
                ],
                severity: Severity::Inconsistency,
                consequence: "the printed inertia and velocity terms cannot both come from one kinetic energy".into(),
            });
        }
        Ok(())
    }

    /// The A a printed form implies at the equilibrium, against the printed downstream A.
    fn consequence(&mut self, e: &Equation, mc: &ModelCtx, printed: &Expr, residual: bool) -> R<()> {
        let (Some(eqname), Some(ds)) = (e.equilibrium.as_deref(), e.downstream.as_deref()) else { return Ok(()) };
        let l = Self::lin(mc, eqname)?;
        let full = substitute_atoms(e, mc, &mc.d.inline_definitions(printed), true);
        let a_p = Self::linearize(mc, &full, residual, l.q_values[0]);
        let (pa, dec) = self.printed_matrix(ds)?;
        if matches_printed(&pa, &dec, &a_p) {
            return Ok(());
        }
        self.push(Finding {
            number: 0,
            equation: e.id.clone(),
            group: None,
            position: None,
            check: CheckKind::Consequence,
            kind: format!("eq. {} as printed does not give the A of eq. {ds}", e.id),
            printed: format!("A = {} from eq. {} at {eqname} ({})", fmt_mat(&a_p), e.id, eig2(&a_p)),
            derived: format!("printed eq. {ds}: A = {}; derivation: A = {}", fmt_mat(&pa), fmt_mat(&l.a_values)),
            evidence: vec![format!(
                "Jacobian of eq. {} exactly as printed (solved for {} where needed) at {eqname}, q = {}, with the model's (Table 1) values, by central differences",
                e.id,
                mc.show(&Expr::sym(mc.qdd()), e),
                fmt_num(l.q_values[0])
            )],
            severity: Severity::Inconsistency,
            consequence: format!("eq. {ds} cannot have been computed from eq. {} as printed", e.id),
        });
        Ok(())
    }

    // --------------------------------------------------------------- state space
    fn state_space(&mut self, e: &Equation) -> R<()> {
        let mc: &'a ModelCtx = self.model(e)?;
        if mc.d.nq() != 1 || e.atoms.len() > 1 {
            return Err("state_space entries are supported for one coordinate and at most one atom (the mass)".into());
        }
        let m_atom = e.atoms.first().cloned();
        let minv = match &m_atom {
            Some(a) => Expr::pow(Expr::sym(a), Rational::int(-1)),
            None => Expr::pow(mc.d.mass_matrix[0][0].clone(), Rational::int(-1)),
        };
        let q_gen = Expr::sym(&q_sym(&mc.d.q[0]));
        let derived = sym::expand(&Expr::mul(vec![sub(&q_gen, &mc.d.bias[0]), minv.clone()]))?;
        let rhs_groups = self.printed_groups(mc, e, true, None)?;
        let printed: Vec<Expr> = rhs_groups.iter().flat_map(|g| g.values.clone()).collect();
        let mut tmp = Auditor { file: self.file, models: self.models, findings: vec![], status: vec![] };
        // The mass under 1/( ).
        if let Some(a) = &m_atom {
            let mg = self.printed_groups(mc, e, false, Some(a))?;
            let dm = Self::derived_groups(mc, &mc.d.mass_matrix[0][0])?;
            let base = derived_residual(mc);
            let eff = effect_fn(self.file, e, mc, base, true);
            let eff2 = |delta: &Expr| eff(&Expr::mul(vec![delta.clone(), Expr::sym(mc.qdd())]));
            tmp.compare_groups(e, mc, &mg, &dm, CheckKind::Term, "the derivation's M (lagrangen)", &eff2)?;
            tmp.units(e, mc, &mg, mc.dims[a], "the mass M");
        }
        // The right-hand side, with M as an atom on both sides.
        self.status(e, mc, &sum(&printed), &derived)?;
        let dg = Self::derived_groups(mc, &derived)?;
        let eff = effect_fn(self.file, e, mc, derived.clone(), false);
        tmp.compare_groups(e, mc, &rhs_groups, &dg, CheckKind::Term, "the derivation solved for the acceleration (lagrangen)", &eff)?;
        let cd = mc.d.model.coordinates[0].dim;
        tmp.units(e, mc, &rhs_groups, cd / Dim::TIME.powi(2), &format!("the acceleration {}", e.lhs.clone().unwrap_or_default()));
        // Structure: the printed equation of motion solved for the highest derivative.
        if let Some(sid) = &e.solves {
            let se = self.file.equation(sid).ok_or_else(|| format!("solves: no equation `{sid}`"))?;
            let sg = self.printed_groups(mc, se, false, None)?;
            let qdd = mc.qdd().to_string();
            let (inertia, rest): (Vec<&PGroup>, Vec<&PGroup>) = sg.iter().partition(|g| g.key.get(&qdd) == Some(&1));
            let rest_sum = sum(&rest.iter().flat_map(|g| g.values.clone()).collect::<Vec<_>>());
            let solved = sym::expand(&Expr::mul(vec![neg(&rest_sum), minv.clone()]))?;
            let sgd = Self::derived_groups(mc, &solved)?;
            let none = |_: &Expr| (Severity::Inconsistency, format!("eq. {} is not eq. {sid} solved for the highest derivative", e.id));
            tmp.compare_groups(e, mc, &rhs_groups, &sgd, CheckKind::Structure, &format!("the printed eq. {sid} solved for {}", mc.show(&Expr::sym(&qdd), se)), &none)?;
            if let Some(a) = &m_atom {
                let mg = self.printed_groups(mc, e, false, Some(a))?;
                let inertia_m = sym::expand(&Expr::mul(vec![sum(&inertia.iter().flat_map(|g| g.values.clone()).collect::<Vec<_>>()), Expr::pow(Expr::sym(&qdd), Rational::int(-1))]))?;
                let img = Self::derived_groups(mc, &inertia_m)?;
                tmp.compare_groups(e, mc, &mg, &img, CheckKind::Structure, &format!("the printed inertia of eq. {sid}"), &none)?;
            }
        }
        self.findings.extend(tmp.findings);
        self.consequence(e, mc, &sum(&printed), false)?;
        Ok(())
    }

    // ---------------------------------------------------------------- expression
    fn expression(&mut self, e: &Equation) -> R<()> {
        let mc: &'a ModelCtx = self.model(e)?;
        let groups = self.printed_groups(mc, e, false, None)?;
        let printed: Vec<Expr> = groups.iter().flat_map(|g| g.values.clone()).collect();
        let want = match (&e.counterpart, &e.lhs) {
            (_, Some(l)) if mc.dims.contains_key(l) || mc.map.contains_key(l) => {
                let x = mc.translate(l)?;
                dim_of(&x, &mc.dims).ok()
            }
            _ => None,
        };
        let mut tmp = Auditor { file: self.file, models: self.models, findings: vec![], status: vec![] };
        if let Some(w) = want {
            tmp.units(e, mc, &groups, w, &format!("the left-hand side {}", e.lhs.clone().unwrap_or_default()));
            tmp.table_literals(e, mc, w)?;
        }
        if let Some(c) = &e.counterpart {
            let derived = counterpart_expr(mc, c)?;
            self.status(e, mc, &sum(&printed), &derived)?;
            let all = PGroup {
                name: groups.iter().map(|g| g.name.clone()).collect::<Vec<_>>().join("+"),
                texts: groups.iter().flat_map(|g| g.texts.clone()).collect(),
                values: printed.clone(),
                key: Key::new(),
            };
            let o = analyze(&mc.space, &all.values, &derived)?;
            if let Outcome::Unexplained(diff) = &o {
                tmp.approximation(e, mc, &all, &derived, diff, c)?;
            } else {
                let none = |_: &Expr| (Severity::Typo, String::new());
                tmp.report_outcome(e, mc, &all, &derived, None, &o, CheckKind::Term, c, &none)?;
            }
        } else {
            self.status.push(EquationStatus {
                id: e.id.clone(),
                title: e.title.clone(),
                counterpart: "— (units only)".into(),
                symbolic_zero: None,
                max_relative_difference: None,
                findings: 0,
            });
        }
        self.findings.extend(tmp.findings);
        Ok(())
    }

    /// An expression that differs from its counterpart by more than one term:
    /// the part with symbols that have no value, and the size of the rest.
    fn approximation(&mut self, e: &Equation, mc: &ModelCtx, g: &PGroup, derived: &Expr, diff: &Expr, against: &str) -> R<()> {
        let x = sym::expand(diff)?;
        let no_value: BTreeSet<String> = mc.paper_units.keys().filter(|k| !table_values(self.file, e.model.as_deref().unwrap_or("")).contains_key(*k)).cloned().collect();
        let (free, rest): (Vec<Expr>, Vec<Expr>) = x.terms().to_vec().into_iter().partition(|t| t.symbols().iter().any(|s| no_value.contains(s)));
        let rest = Expr::add(rest);
        let d = &mc.d;
        let c = &d.model.coordinates[0];
        let (lo, hi) = if c.range_declared { c.range } else { (-PI, PI) };
        let mut worst: (f64, f64) = (0.0, lo);
        let mut scale: f64 = 0.0;
        for k in 0..=720 {
            let q = lo + (hi - lo) * k as f64 / 720.0;
            let mut env = d.model.param_values();
            env.insert(d.q[0].clone(), q);
            for (n, xx) in &d.definitions {
                let v = xx.eval(&|s| lookup(&env, s));
                env.insert(n.clone(), v);
            }
            let v = rest.eval(&|s| lookup(&env, s)).abs();
            scale = scale.max(derived.eval(&|s| lookup(&env, s)).abs());
            if v > worst.0 {
                worst = (v, q);
            }
        }
        let mut evidence = vec![format!("printed − derived ({against}) = {} ≠ 0 symbolically", mc.show(&x, e))];
        if !free.is_empty() {
            evidence.push(format!("the terms {} use symbols with no value in the paper (an offset of the reference point)", mc.show(&Expr::add(free.clone()), e)));
        }
        evidence.push(format!(
            "the remaining difference is at most {} at {} = {} over [{}, {}] with the model's (Table 1) values, {:.2e} of the largest |derived| ({})",
            fmt_num(worst.0),
            mc.show(&Expr::sym(&d.q[0]), e),
            fmt_num(worst.1),
            fmt_num(lo),
            fmt_num(hi),
            worst.0 / scale.max(1e-300),
            fmt_num(scale)
        ));
        let small = worst.0 <= 1e-3 * scale;
        self.push(Finding {
            number: 0,
            equation: e.id.clone(),
            group: None,
            position: None,
            check: CheckKind::Term,
            kind: if small { "approximation of the exact expression".into() } else { "differs from the exact expression".into() },
            printed: g.texts.join(" + "),
            derived: mc.show(derived, e),
            evidence,
            severity: if small { Severity::Typo } else { Severity::WrongResult },
            consequence: if small {
                format!("an approximation (error ≤ {}) and a shifted origin; no printed result depends on eq. {}", fmt_num(worst.0), e.id)
            } else {
                "the printed expression is not the exact one".into()
            },
        });
        Ok(())
    }

    /// Printed numbers that are a table's values: the term's unit with them taken as that quantity.
    fn table_literals(&mut self, e: &Equation, mc: &ModelCtx, want: Dim) -> R<()> {
        let Some(model) = e.model.as_deref() else { return Ok(()) };
        let rows: Vec<(String, f64, String, String)> = self
            .file
            .table
            .iter()
            .filter(|t| t.model == model)
            .flat_map(|t| t.rows.iter().map(move |r| (t.id.clone(), r)))
            .filter_map(|(tid, r)| printed_number(&r.value).map(|(v, _)| (r.symbol.clone(), v, r.unit.clone(), tid)))
            .collect();
        let mut found: BTreeMap<(String, String), LiteralHits> = BTreeMap::new();
        for g in &e.groups {
            for (i, t) in g.terms.iter().enumerate() {
                for lit in decimal_literals(t) {
                    let Some((v, _)) = printed_number(&lit) else { continue };
                    let hits: Vec<&(String, f64, String, String)> = rows.iter().filter(|r| (r.1 - v).abs() <= 1e-12 * v.abs().max(1.0)).collect();
                    if hits.len() != 1 {
                        continue;
                    }
                    let (sy, _, unit, tid) = hits[0];
                    let Ok(ud) = parse_unit(unit) else { continue };
                    if ud.is_dimensionless() {
                        continue;
                    }
                    let text = format!("({})*({})", g.factor, t.replacen(&lit, "lit__", 1));
                    let x = parse_paper(&text)?;
                    let mut dims = mc.dims.clone();
                    dims.insert("lit__".into(), ud);
                    let x = x.substitute(&|s| mc.map.get(s).cloned());
                    let d = dim_of(&x, &dims);
                    if d.as_ref().is_ok_and(|d| *d == want) {
                        continue;
                    }
                    let got = d.map(|d| d.to_string()).unwrap_or_else(|m| m);
                    let entry = found.entry((g.name.clone(), lit.clone())).or_insert_with(|| (vec![], vec![], sy.clone(), unit.clone(), tid.clone(), got.clone()));
                    entry.0.push(i + 1);
                    entry.1.push(t.clone());
                }
            }
        }
        for ((group, lit), (positions, terms, sy, unit, tid, got)) in found {
            let lhs = e.lhs.clone().unwrap_or_default();
            self.push(Finding {
                number: 0,
                equation: e.id.clone(),
                group: Some(group),
                position: (positions.len() == 1).then(|| positions[0]),
                check: CheckKind::Units,
                kind: format!("a table value used as a different quantity: {lit} is Table {tid}'s {sy} [{unit}]"),
                printed: terms.join(" + "),
                derived: format!("terms of unit {want}"),
                evidence: vec![format!(
                    "the only entry of Table {tid} with the value {lit} is {sy} [{unit}]; read as {sy}, term{} {} of the group ha{} unit {got}, but {lhs} has unit {want}",
                    if positions.len() > 1 { "s" } else { "" },
                    positions.iter().map(|p| p.to_string()).collect::<Vec<_>>().join(" and "),
                    if positions.len() > 1 { "ve" } else { "s" }
                )],
                severity: Severity::Inconsistency,
                consequence: format!("the amplitude of {lhs} is a length of Table {tid} used as a force: its size in newtons is unfounded"),
            });
        }
        Ok(())
    }

    // --------------------------------------------------------------------- chain
    fn chain(&mut self, e: &Equation) -> R<()> {
        let mc: &'a ModelCtx = self.model(e)?;
        let lhs = e.lhs.as_deref().ok_or("a chain needs `lhs`")?;
        let want = dim_of(&mc.translate(lhs)?, &mc.dims)?;
        let members: Vec<Expr> = e.members.iter().map(|m| mc.translate(m)).collect::<R<_>>()?;
        // Classes of equal members; the largest is the reference.
        let mut class = vec![usize::MAX; members.len()];
        let mut next = 0;
        for i in 0..members.len() {
            if class[i] != usize::MAX {
                continue;
            }
            class[i] = next;
            for j in i + 1..members.len() {
                if class[j] == usize::MAX && mc.space.zero(&sub(&members[i], &members[j]))? {
                    class[j] = next;
                }
            }
            next += 1;
        }
        let best = (0..next).max_by_key(|c| (class.iter().filter(|x| *x == c).count(), usize::MAX - c)).unwrap_or(0);
        let reference = class.iter().position(|c| *c == best).unwrap_or(0);
        let units_of: Vec<Result<Dim, String>> = members.iter().map(|m| dim_of(m, &mc.dims)).collect();
        for (i, m) in members.iter().enumerate() {
            let unit_ok = units_of[i].as_ref().is_ok_and(|d| *d == want);
            if !unit_ok {
                let got = units_of[i].clone().map(|d| d.to_string()).unwrap_or_else(|m| m);
                self.push(Finding {
                    number: 0,
                    equation: e.id.clone(),
                    group: Some(format!("member {}", i + 1)),
                    position: None,
                    check: CheckKind::Units,
                    kind: "wrong unit".into(),
                    printed: e.members[i].clone(),
                    derived: format!("a quantity of unit {want} ({lhs})"),
                    evidence: vec![format!("the member has unit {got}; {lhs} has unit {want}")],
                    severity: Severity::Typo,
                    consequence: String::new(),
                });
            }
            if class[i] == best {
                continue;
            }
            let r = mc.space.fit_monomial(&members[reference], m);
            let (kind, derived) = match &r {
                Some(r) if mc.space.zero(&sub(&members[reference], &Expr::mul(vec![r.clone(), m.clone()])))? => {
                    (describe_ratio(r, m, &|x| mc.show(x, e)), mc.show(&sym::expand(&Expr::mul(vec![r.clone(), m.clone()]))?, e))
                }
                _ => ("differs".into(), mc.show(&members[reference], e)),
            };
            let ref_units_ok = units_of[reference].as_ref().is_ok_and(|d| *d == want);
            self.push(Finding {
                number: 0,
                equation: e.id.clone(),
                group: Some(format!("member {}", i + 1)),
                position: None,
                check: CheckKind::Consistency,
                kind: format!("member {} ≠ member {}: {kind}", i + 1, reference + 1),
                printed: e.members[i].clone(),
                derived,
                evidence: vec![format!(
                    "members {} agree symbolically (with the transcription's map {}), member {} does not{}",
                    (0..members.len()).filter(|j| class[*j] == best).map(|j| (j + 1).to_string()).collect::<Vec<_>>().join(" and "),
                    mc.map.iter().filter(|(k, _)| e.members.iter().any(|m| m.contains(k.as_str()))).map(|(k, v)| format!("{k} = {v}")).collect::<Vec<_>>().join(", "),
                    i + 1,
                    if ref_units_ok && !unit_ok { "; the majority has the right unit, this member does not" } else { "" }
                )],
                severity: Severity::Typo,
                consequence: format!("the chain of equalities for {lhs} is broken at member {}", i + 1),
            });
        }
        self.status.push(EquationStatus {
            id: e.id.clone(),
            title: e.title.clone(),
            counterpart: "its own members".into(),
            symbolic_zero: Some(next == 1),
            max_relative_difference: None,
            findings: 0,
        });
        Ok(())
    }

    // -------------------------------------------------------------------- matrix
    fn matrix(&mut self, e: &Equation) -> R<()> {
        let (pv, dec) = self.printed_matrix(&e.id)?;
        let Some(c) = e.counterpart.clone() else { return Ok(()) };
        let reference: Vec<Vec<f64>>;
        let mut alternative: Option<Vec<Vec<f64>>> = None;
        let what: String;
        let mut extra_evidence = Vec::new();
        if let Some(rest) = c.strip_prefix("linearization:") {
            let mc: &'a ModelCtx = self.model(e)?;
            let (name, which) = rest.split_once(':').ok_or("counterpart linearization:<equilibrium>:A|B")?;
            let l = Self::lin(mc, name)?;
            reference = match which {
                "A" => l.a_values.clone(),
                "B" => {
                    let cols: Vec<usize> = e
                        .input
                        .iter()
                        .map(|u| {
                            let m = mc.translate(u)?;
                            mc.d.u.iter().position(|x| Expr::sym(x) == m).ok_or_else(|| format!("input `{u}` is not an input of the model"))
                        })
                        .collect::<R<_>>()?;
                    l.b_values.iter().map(|r| cols.iter().map(|&j| r[j]).collect()).collect()
                }
                other => return Err(format!("unknown matrix `{other}`")),
            };
            what = format!("the derivation's linearization at {name} ({})", fmt_num(l.q_values[0]));
            if which == "B" {
                extra_evidence.push(format!(
                    "the derived column is ∂(q̈)/∂{} = 1/M at {name}; B = [0, 1]ᵀ holds only if {} is an acceleration (the torque divided by M = {})",
                    mc.translate(&e.input[0])?,
                    e.input[0],
                    fmt_num(1.0 / l.b_values[1][mc.d.u.iter().position(|x| Expr::sym(x) == mc.translate(&e.input[0]).unwrap_or(Expr::zero())).unwrap_or(0)])
                ));
            }
        } else if c == "riccati" {
            let get = |k: &str| -> R<DMatrix<f64>> {
                let id = e.matrices.get(k).ok_or_else(|| format!("riccati needs matrices.{k}"))?;
                let (m, _) = self.printed_matrix(id)?;
                Ok(DMatrix::from_fn(m.len(), m[0].len(), |i, j| m[i][j]))
            };
            let (a, b, q, r) = (get("a")?, get("b")?, get("q")?, get("r")?);
            let lqr = lagrangen_numerics::riccati::care(&a, &b, &q, &r).map_err(|x| format!("{x:?}"))?;
            reference = (0..lqr.p.nrows()).map(|i| (0..lqr.p.ncols()).map(|j| lqr.p[(i, j)]).collect()).collect();
            what = format!("the stabilizing solution of eq. 16 with the printed A, B, Q, R (eqs. {})", ["a", "b", "q", "r"].iter().filter_map(|k| e.matrices.get(*k).cloned()).collect::<Vec<_>>().join(", "));
            // The same with the unrounded A of the derivation, if the printed A has one.
            if let Some(ad) = self.derived_a(&e.matrices["a"])
                && let Ok(l2) = lagrangen_numerics::riccati::care(&ad, &b, &q, &r)
            {
                alternative = Some((0..l2.p.nrows()).map(|i| (0..l2.p.ncols()).map(|j| l2.p[(i, j)]).collect()).collect());
            }
            self.riccati_residual(e, &pv, &dec, &a, &b, &q, &r, &reference)?;
        } else {
            return Err(format!("unknown counterpart `{c}`"));
        }
        let before = self.findings.len();
        for (i, row) in pv.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                let want = reference[i][j];
                if entry_matches(*v, dec[i][j], want) || alternative.as_ref().is_some_and(|alt| entry_matches(*v, dec[i][j], alt[i][j])) {
                    continue;
                }
                // A symmetric matrix: the lower triangle repeats the upper one.
                let symmetric = pv.len() == row.len() && (0..pv.len()).all(|a| (0..pv.len()).all(|b| e.rows[a][b] == e.rows[b][a]));
                if symmetric && i > j {
                    continue;
                }
                let printed = e.rows[i][j].clone();
                let kind = if dec[i][j] == 0 { "differs from the derivation".to_string() } else { digit_kind(&printed, dec[i][j], want) };
                let mut evidence = vec![format!("{what}: {}; printed {printed} differs by {} (precision of the print: ±{})", fmt_full(want), fmt_num(v - want), half_unit(dec[i][j]))];
                if let Some(alt) = &alternative {
                    evidence.push(format!("with the unrounded A of the derivation instead: {}", fmt_full(alt[i][j])));
                }
                evidence.extend(extra_evidence.iter().cloned());
                self.push(Finding {
                    number: 0,
                    equation: e.id.clone(),
                    group: Some(if symmetric && i != j { format!("[{}][{}] and [{}][{}]", i + 1, j + 1, j + 1, i + 1) } else { format!("[{}][{}]", i + 1, j + 1) }),
                    position: None,
                    check: CheckKind::Digits,
                    kind,
                    printed,
                    derived: format!("{:.*}", dec[i][j].max(4) as usize, want),
                    evidence,
                    severity: if (v - want).abs() <= 1e-3 * want.abs() { Severity::Typo } else { Severity::WrongResult },
                    consequence: String::new(),
                });
            }
        }
        // Consequences of the printed P: its gains do not depend on every entry.
        if c == "riccati" {
            for f in &mut self.findings[before..] {
                f.consequence = "the printed P does not solve eq. 16; the gains R⁻¹BᵀP use only the row of P selected by B (see eq. 23)".into();
            }
        }
        if c.starts_with("linearization:") && c.ends_with(":B") {
            for f in &mut self.findings[before..] {
                f.severity = Severity::Inconsistency;
                f.consequence = "the control U of eqs. 18–23 is an angular acceleration, not the torque τ_U of eqs. 9–12; as a torque the gains scale by M at the equilibrium".into();
            }
        }
        self.status.push(EquationStatus {
            id: e.id.clone(),
            title: e.title.clone(),
            counterpart: c,
            symbolic_zero: None,
            max_relative_difference: Some(
                pv.iter().flatten().zip(reference.iter().flatten()).map(|(a, b)| (a - b).abs() / b.abs().max(1e-300)).fold(0.0, f64::max),
            ),
            findings: 0,
        });
        Ok(())
    }

    /// The derived A behind a printed A entry (`counterpart = "linearization:<eq>:A"`).
    fn derived_a(&self, id: &str) -> Option<DMatrix<f64>> {
        let e = self.file.equation(id)?;
        let c = e.counterpart.as_deref()?.strip_prefix("linearization:")?;
        let (name, which) = c.split_once(':')?;
        if which != "A" {
            return None;
        }
        let mc = self.models.get(e.model.as_deref()?)?;
        let l = Self::lin(mc, name).ok()?;
        let n = l.a_values.len();
        Some(DMatrix::from_fn(n, n, |i, j| l.a_values[i][j]))
    }

    #[allow(clippy::too_many_arguments)]
    fn riccati_residual(
        &mut self,
        e: &Equation,
        pv: &[Vec<f64>],
        dec: &[Vec<u32>],
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        q: &DMatrix<f64>,
        r: &DMatrix<f64>,
        p_true: &[Vec<f64>],
    ) -> R<()> {
        let n = pv.len();
        let p = DMatrix::from_fn(n, n, |i, j| pv[i][j]);
        let res_p = lagrangen_numerics::riccati::care_relative_residual(a, b, q, r, &p);
        // What rounding alone would give: the true P rounded to the printed decimals.
        let rounded = DMatrix::from_fn(n, n, |i, j| round_to(p_true[i][j], dec[i][j]));
        let res_r = lagrangen_numerics::riccati::care_relative_residual(a, b, q, r, &rounded);
        let rinv = r.clone().try_inverse().ok_or("R is singular")?;
        let full = a.transpose() * &p + &p * a - &p * b * &rinv * b.transpose() * &p + q;
        let pd = p.clone().symmetric_eigen().eigenvalues.iter().all(|x| *x > 0.0);
        let k = &rinv * b.transpose() * &p;
        let cl = a - b * &k;
        let clv: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| cl[(i, j)]).collect()).collect();
        if res_p > 10.0 * res_r.max(1e-12) {
            let resm: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| full[(i, j)]).collect()).collect();
            self.push(Finding {
                number: 0,
                equation: e.id.clone(),
                group: None,
                position: None,
                check: CheckKind::Consistency,
                kind: "the printed P does not satisfy its Riccati equation (16)".into(),
                printed: fmt_mat(pv),
                derived: fmt_mat(p_true),
                evidence: vec![
                    format!("AᵀP + PA − PBR⁻¹BᵀP + Q with the printed A, B, Q, R and P = {} (relative residual {:.2e}; the true P rounded to the printed digits gives {:.2e})", fmt_mat(&resm), res_p, res_r),
                    format!("the printed P is {}positive definite; A − BR⁻¹BᵀP has {}", if pd { "" } else { "not " }, eig2(&clv)),
                ],
                severity: Severity::WrongResult,
                consequence: "the printed P is not the solution of eq. 16".into(),
            });
        }
        Ok(())
    }

    // --------------------------------------------------------------- linear model
    fn linear_model(&mut self, e: &Equation) -> R<()> {
        let mc: &'a ModelCtx = self.model(e)?;
        let eqname = e.equilibrium.as_deref().ok_or("a linear model needs `equilibrium`")?;
        let l = Self::lin(mc, eqname)?;
        let n = e.state.len();
        let rhs: Vec<Expr> = e.rhs.iter().map(|r| parse_paper(r)).collect::<R<_>>()?;
        let syms: Vec<String> = e.state.iter().chain(&e.input).cloned().collect();
        let at = |x: &Expr, vals: &[f64]| -> f64 {
            x.eval(&|s| syms.iter().position(|t| t == s).map(|i| vals[i]).unwrap_or(if s == "pi" { PI } else { f64::NAN }))
        };
        let zero = vec![0.0; syms.len()];
        let c_p: Vec<f64> = rhs.iter().map(|r| at(r, &zero)).collect();
        let col = |j: usize| -> Vec<f64> {
            let mut v = zero.clone();
            v[j] = 1.0;
            rhs.iter().zip(&c_p).map(|(r, c)| at(r, &v) - c).collect()
        };
        let a_p: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| col(j)[i]).collect()).collect();
        let b_p: Vec<Vec<f64>> = (0..n).map(|i| (n..syms.len()).map(|j| col(j)[i]).collect()).collect();
        // The derived linear model in the same (absolute) state: ẋ = A (x − x*) + B u.
        let xs: Vec<f64> = l.q_values.iter().copied().chain(std::iter::repeat_n(0.0, n - l.q_values.len())).collect();
        let c_d: Vec<f64> = (0..n).map(|i| -(0..n).map(|j| l.a_values[i][j] * xs[j]).sum::<f64>()).collect();
        let mut evidence = Vec::new();
        if let Some(aid) = e.matrices.get("a") {
            let (pa, dec) = self.printed_matrix(aid)?;
            if !matches_printed(&pa, &dec, &a_p) {
                evidence.push(format!("its A {} differs from the printed eq. {aid} {}", fmt_mat(&a_p), fmt_mat(&pa)));
            }
        }
        let off = (0..n).map(|i| (c_p[i] - c_d[i]).abs()).fold(0.0, f64::max);
        let scale = (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).map(|(i, j)| (l.a_values[i][j] * xs[j]).abs()).fold(0.0, f64::max);
        if off > 1e-6 * scale.max(1.0) {
            let mut consequence = String::new();
            if let Some(gid) = e.matrices.get("gains")
                && let Some(ge) = self.file.equation(gid)
            {
                let k: Vec<f64> = ge.gains.iter().filter_map(|g| printed_number(g).map(|x| x.0)).collect();
                if k.len() == n && b_p.iter().all(|r| r.len() == 1) {
                    let acl = DMatrix::from_fn(n, n, |i, j| a_p[i][j] - b_p[i][0] * k[j]);
                    let dc = nalgebra::DVector::from_fn(n, |i, _| c_p[i] - c_d[i]);
                    if let Some(inv) = acl.try_inverse() {
                        let shift = -(inv * dc);
                        consequence = format!(
                            "with the gains of eq. {gid}, the closed loop of eq. {} settles {} rad away from that of the derived linear model (steady offset of the tracking error, δx = −(A − BK)⁻¹(c_printed − c_derived) = {})",
                            e.id,
                            fmt_num(shift[0]),
                            fmt_mat(&[shift.iter().copied().collect()])
                        );
                    }
                }
            }
            evidence.insert(
                0,
                format!(
                    "written in the absolute state ({}), the linearization at {eqname} ({} = {}) is ẋ = A(x − x*) + Bu, whose constant term is {}; the printed model has {}",
                    e.state.join(", "),
                    e.state[0],
                    fmt_num(xs[0]),
                    fmt_mat(std::slice::from_ref(&c_d)),
                    fmt_mat(std::slice::from_ref(&c_p))
                ),
            );
            evidence.push(format!("the printed model's equilibrium (u = 0) is x = 0, not x* = {}", fmt_mat(std::slice::from_ref(&xs))));
            self.push(Finding {
                number: 0,
                equation: e.id.clone(),
                group: None,
                position: None,
                check: CheckKind::Structure,
                kind: "the linear model is linearized about the equilibrium but written in the absolute state (missing offset)".into(),
                printed: e.rhs.join("; "),
                derived: format!("constant term {}", fmt_mat(&[c_d])),
                evidence,
                severity: Severity::Inconsistency,
                consequence,
            });
        } else if !evidence.is_empty() {
            self.push(Finding {
                number: 0,
                equation: e.id.clone(),
                group: None,
                position: None,
                check: CheckKind::Consistency,
                kind: "the linear model does not use the printed A".into(),
                printed: e.rhs.join("; "),
                derived: fmt_mat(&l.a_values),
                evidence,
                severity: Severity::Inconsistency,
                consequence: String::new(),
            });
        }
        self.status.push(EquationStatus {
            id: e.id.clone(),
            title: e.title.clone(),
            counterpart: format!("linearization:{eqname}"),
            symbolic_zero: None,
            max_relative_difference: None,
            findings: 0,
        });
        Ok(())
    }

    // ---------------------------------------------------------------------- gains
    fn gains(&mut self, e: &Equation) -> R<()> {
        let get = |k: &str| -> R<DMatrix<f64>> {
            let id = e.matrices.get(k).ok_or_else(|| format!("gains need matrices.{k}"))?;
            let (m, _) = self.printed_matrix(id)?;
            Ok(DMatrix::from_fn(m.len(), m[0].len(), |i, j| m[i][j]))
        };
        let (a, b, q, r, p) = (get("a")?, get("b")?, get("q")?, get("r")?, get("p")?);
        let printed: Vec<(f64, u32)> = e.gains.iter().map(|g| printed_number(g).ok_or_else(|| format!("`{g}` is not a number"))).collect::<R<_>>()?;
        let rinv = r.clone().try_inverse().ok_or("R is singular")?;
        let k_from_p = &rinv * b.transpose() * &p;
        let lqr = lagrangen_numerics::riccati::care(&a, &b, &q, &r).map_err(|x| format!("{x:?}"))?;
        let alt = self.derived_a(&e.matrices["a"]).and_then(|ad| lagrangen_numerics::riccati::care(&ad, &b, &q, &r).ok());
        let pid = &e.matrices["p"];
        let (_, pdec) = self.printed_matrix(pid)?;
        let g = &rinv * b.transpose();
        for (j, (v, dec)) in printed.iter().enumerate() {
            let kp = k_from_p[(0, j)];
            let kt = lqr.k[(0, j)];
            // The printed P carries its own rounding: ±half a unit of each entry's last digit.
            let tol_p = 0.5 * 10f64.powi(-(*dec as i32)) + (0..g.ncols()).map(|i| g[(0, i)].abs() * 0.5 * 10f64.powi(-(pdec[i][j] as i32))).sum::<f64>();
            let with_p = (v - kp).abs() <= tol_p * (1.0 + 1e-9);
            let with_true = entry_matches(*v, *dec, kt) || alt.as_ref().is_some_and(|l| entry_matches(*v, *dec, l.k[(0, j)]));
            if with_p && with_true {
                continue;
            }
            let closed: Vec<Vec<f64>> = {
                let cl = &a - &b * &k_from_p;
                (0..cl.nrows()).map(|i| (0..cl.ncols()).map(|c| cl[(i, c)]).collect()).collect()
            };
            self.push(Finding {
                number: 0,
                equation: e.id.clone(),
                group: Some(format!("K[{}]", j + 1)),
                position: None,
                check: if with_true { CheckKind::Consistency } else { CheckKind::Digits },
                kind: if with_true {
                    format!("the gain is not R⁻¹BᵀP of the printed P (eq. {pid}), but it is that of the true P")
                } else if with_p {
                    "the gain is R⁻¹BᵀP of the printed P but not of the true solution".into()
                } else {
                    "the gain is neither R⁻¹BᵀP of the printed P nor of the true P".into()
                },
                printed: e.gains[j].clone(),
                derived: format!("{} (printed P), {} (true P)", fmt_full(kp), fmt_full(kt)),
                evidence: vec![
                    format!("K = R⁻¹BᵀP with the printed R, B (eqs. {}, {}) and P (eq. {pid}) = {}", e.matrices["r"], e.matrices["b"], fmt_mat(&[k_from_p.iter().copied().collect()])),
                    format!("K of the stabilizing solution of eq. 16 with the printed A, B, Q, R = {}{}", fmt_mat(&[lqr.k.iter().copied().collect()]), alt.as_ref().map(|l| format!(" (with the unrounded A of the derivation: {})", fmt_mat(&[l.k.iter().copied().collect()]))).unwrap_or_default()),
                    format!("the printed P, with ±half a unit of its last printed digits, allows K[{}] = {} ± {}", j + 1, fmt_full(kp), fmt_num(tol_p)),
                    format!("closed loop A − BK with K from the printed P: {}", eig2(&closed)),
                ],
                severity: if with_true { Severity::Inconsistency } else { Severity::WrongResult },
                consequence: if with_true {
                    format!("eq. {} was computed from an unrounded P; the printed P of eq. {pid} would give {}", e.id, fmt_full(kp))
                } else {
                    "the printed control law is not the LQR of the printed problem".into()
                },
            });
        }
        self.status.push(EquationStatus {
            id: e.id.clone(),
            title: e.title.clone(),
            counterpart: "R⁻¹BᵀP".into(),
            symbolic_zero: None,
            max_relative_difference: Some(
                printed.iter().enumerate().map(|(j, (v, _))| (v - lqr.k[(0, j)]).abs() / lqr.k[(0, j)].abs().max(1e-300)).fold(0.0, f64::max),
            ),
            findings: 0,
        });
        Ok(())
    }

    // --------------------------------------------------------------------- tables
    fn table(&mut self, t: &super::format::Table) -> R<()> {
        let models: &'a BTreeMap<String, ModelCtx> = self.models;
        let mc = models.get(&t.model).ok_or_else(|| format!("table {}: unknown model `{}`", t.id, t.model))?;
        for r in &t.rows {
            let Some(target) = mc.map.get(&r.symbol) else { continue };
            let Expr::Sym(ms) = target else { continue };
            let Some(p) = mc.d.model.parameters.iter().find(|p| &p.name == ms) else { continue };
            let printed_dim = parse_unit(&r.unit).map_err(|m| format!("Table {}: {m}", t.id))?;
            if let Some((v, dec)) = printed_number(&r.value)
                && !entry_matches(v, dec, p.value)
            {
                self.push(Finding {
                    number: 0,
                    equation: format!("Table {}", t.id),
                    group: Some(r.symbol.clone()),
                    position: None,
                    check: CheckKind::Digits,
                    kind: "value differs from the model".into(),
                    printed: r.value.clone(),
                    derived: fmt_full(p.value),
                    evidence: vec![format!("{} = {} in {}", p.name, p.value, mc.d.model.file.display())],
                    severity: Severity::WrongResult,
                    consequence: String::new(),
                });
            }
            if printed_dim == p.dim {
                continue;
            }
            // Where does it enter, and what unit does that term get with the printed unit?
            let mut dims = mc.dims.clone();
            dims.insert(ms.to_string(), printed_dim);
            let mut uses = Vec::new();
            for e in self.file.equation.iter().filter(|e| e.model.as_deref() == Some(t.model.as_str())) {
                for g in &e.groups {
                    for (i, term) in g.terms.iter().enumerate() {
                        let Ok(x) = mc.translate(&format!("({})*({})", g.factor, term)) else { continue };
                        if !x.symbols().contains(ms.as_str()) {
                            continue;
                        }
                        if let (Ok(with_model), Ok(with_table)) = (dim_of(&x, &mc.dims), dim_of(&x, &dims))
                            && with_model != with_table
                        {
                            uses.push(format!("eq. {}, {}, term {} `{}` has unit {} with the printed unit instead of {}", e.id, g.name, i + 1, term, with_table, with_model));
                        }
                    }
                }
            }
            self.push(Finding {
                number: 0,
                equation: format!("Table {}", t.id),
                group: Some(r.symbol.clone()),
                position: None,
                check: CheckKind::Units,
                kind: "wrong unit".into(),
                printed: format!("{} {}", r.value, r.unit),
                derived: format!("{} {} ({})", fmt_full(p.value), p.unit, p.dim),
                evidence: std::iter::once(format!("the printed unit {} is {}; the equations need {} ({})", r.unit, printed_dim, p.dim, p.unit)).chain(uses).collect(),
                severity: Severity::Typo,
                consequence: format!("the terms with {} are dimensionally inconsistent with the printed unit; the value is used in {}", r.symbol, p.unit),
            });
        }
        Ok(())
    }
}

/// The derived residual M q̈ + h − Q with Q as the symbol `Q_<q>`.
fn derived_residual(mc: &ModelCtx) -> Expr {
    let d = &mc.d;
    Expr::add(vec![
        Expr::mul(vec![d.mass_matrix[0][0].clone(), Expr::sym(&d.qdd[0])]),
        d.bias[0].clone(),
        neg(&Expr::sym(&q_sym(&d.q[0]))),
    ])
}

fn counterpart_expr(mc: &ModelCtx, c: &str) -> R<Expr> {
    if let Some(o) = c.strip_prefix("output:") {
        return mc.d.outputs.iter().find(|x| x.name == o).map(|x| x.expr.clone()).ok_or_else(|| format!("no output `{o}`"));
    }
    if let Some(o) = c.strip_prefix("definition:") {
        return mc.d.definitions.iter().find(|x| x.0 == o).map(|x| x.1.clone()).ok_or_else(|| format!("no definition `{o}`"));
    }
    Err(format!("unknown counterpart `{c}`"))
}

/// Replaces the atoms of a state-space entry: by the printed sub-expression
/// (`printed` given) or by the derived one.
fn substitute_atoms(e: &Equation, mc: &ModelCtx, x: &Expr, printed: bool) -> Expr {
    let mut out = x.clone();
    for a in &e.atoms {
        let value = match printed {
            true => match printed_groups(mc, e, false, Some(a)) {
                Ok(g) => mc.d.inline_definitions(&sum(&g.iter().flat_map(|g| g.values.clone()).collect::<Vec<_>>())),
                Err(_) => continue,
            },
            false => mc.d.inline_definitions(&mc.d.mass_matrix[0][0]),
        };
        out = out.substitute(&|s| (s == a).then(|| value.clone()));
    }
    out
}

fn point_text(mc: &ModelCtx, env: &BTreeMap<String, f64>, e: &Expr) -> String {
    let mut syms: Vec<String> = e.symbols().into_iter().filter(|s| s != "pi").collect();
    for (n, x) in &mc.d.definitions {
        if syms.contains(n) {
            syms.extend(x.symbols());
        }
    }
    syms.sort();
    syms.dedup();
    syms.iter()
        .filter(|s| !mc.d.definitions.iter().any(|(n, _)| n == *s))
        .map(|s| format!("{} = {}", mc.names.get(s).unwrap_or(s), fmt_num(lookup(env, s))))
        .collect::<Vec<_>>()
        .join(", ")
}

fn half_unit(dec: u32) -> String {
    if dec == 0 { "exact".into() } else { format!("{}", 0.5 * 10f64.powi(-(dec as i32))) }
}

fn round_to(v: f64, dec: u32) -> f64 {
    let s = 10f64.powi(dec as i32);
    (v * s).round() / s
}

fn fmt_full(v: f64) -> String {
    format!("{v:.6}").trim_end_matches('0').trim_end_matches('.').to_string()
}

/// A printed number agrees with `want` at its printed precision (integers exactly).
fn entry_matches(v: f64, dec: u32, want: f64) -> bool {
    if dec == 0 {
        return (v - want).abs() <= 1e-9 * want.abs().max(1.0);
    }
    (v - want).abs() <= 0.5 * 10f64.powi(-(dec as i32)) * (1.0 + 1e-9) + 1e-12
}

fn matches_printed(p: &[Vec<f64>], dec: &[Vec<u32>], a: &[Vec<f64>]) -> bool {
    p.len() == a.len()
        && p.iter().zip(a).zip(dec).all(|((pr, ar), dr)| pr.len() == ar.len() && pr.iter().zip(ar).zip(dr).all(|((x, y), d)| entry_matches(*x, *d, *y)))
}

/// How a printed number differs from the correct one.
fn digit_kind(printed: &str, dec: u32, want: f64) -> String {
    let p = printed.trim().replace(',', ".");
    let correct = format!("{:.*}", dec as usize, want);
    let trunc = {
        let s = 10f64.powi(dec as i32);
        format!("{:.*}", dec as usize, (want * s).trunc() / s)
    };
    if p == trunc && p != correct {
        return format!("truncated instead of rounded (the correct value to {dec} decimals is {correct})");
    }
    for (label, x) in [("rounded", &correct), ("truncated", &trunc)] {
        if p.len() + 1 == x.len() {
            for k in 0..x.len() {
                let mut y = x.clone();
                let removed = y.remove(k);
                if y == p && removed.is_ascii_digit() {
                    return format!("a digit dropped: '{removed}' (character {}) is missing from {x} (the correct value, {label} to {dec} decimals)", k + 1);
                }
            }
        }
    }
    if p.len() == correct.len() {
        let diffs: Vec<usize> = p.chars().zip(correct.chars()).enumerate().filter(|(_, (a, b))| a != b).map(|(i, _)| i).collect();
        if diffs.len() == 1 {
            let i = diffs[0];
            return format!("misprinted digit: character {} is '{}', should be '{}' ({correct})", i + 1, &p[i..i + 1], &correct[i..i + 1]);
        }
    }
    format!("wrong value (the correct value to {dec} decimals is {correct})")
}

/// The decimal literals of a printed expression (`0.056`).
fn decimal_literals(t: &str) -> Vec<String> {
    let b: Vec<char> = t.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let prev_ident = i > 0 && (b[i - 1].is_alphanumeric() || b[i - 1] == '_');
        if b[i].is_ascii_digit() && !prev_ident {
            let s = i;
            while i < b.len() && (b[i].is_ascii_digit() || b[i] == '.') {
                i += 1;
            }
            let lit: String = b[s..i].iter().collect();
            if lit.contains('.') {
                out.push(lit);
            }
            continue;
        }
        i += 1;
    }
    out
}


/// Parses a printed expression in the paper's names. Every name is
/// protected with a prefix while symbolica parses it, so that paper names
/// such as `gamma`, `E` or `I` are plain symbols; function names and `pi`
/// are kept.
fn parse_paper(text: &str) -> R<Expr> {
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
