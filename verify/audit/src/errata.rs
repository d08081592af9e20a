//! The findings grouped by root cause: errata, each with the findings that
//! are its evidence and those that are its consequences.
//!
//! The grouping is computed from where each finding is and which printed
//! places its evidence uses ([`Finding::depends`]), never from a list:
//!
//! 1. Approximations, stated conventions and model differences between
//!    sections are notes, not errata ([`Severity::is_erratum`],
//!    [`CheckKind::Model`]).
//! 2. A unit finding at the place of another finding is evidence of it (the
//!    same misprint seen through its unit); a structure finding (a printed
//!    form against the printed equation it solves) with the same fault at
//!    the place of a term finding is evidence of it too.
//! 3. A finding whose evidence uses printed places that carry a root
//!    finding is a consequence of the worst of them (then the first): the
//!    ½·dM/dθ test of a misprinted M, the A of a misprinted equation, the
//!    gains of a misprinted P, a misprint a later equation inherits.
//! 4. What is left are the roots. Roots in one equation with the same fault
//!    of whole groups are one erratum at several places (one misprinted
//!    bracket, one factor printed once for two groups); a table entry, a
//!    matrix entry or a term is an erratum of its own.
//!
//! Errata are ordered by severity (a changed result first), then by the
//! order of their first finding.

use serde::Serialize;

use crate::{CheckKind, Finding, Severity};

/// One piece of evidence of an erratum: what kind of evidence it is
/// (`derivation`, `units`, `consistency`, `consequence`, `numbers`) and
/// the text.
#[derive(Debug, Clone, Serialize)]
pub struct Evidence {
    pub kind: String,
    pub text: String,
}

/// A later equation or number that an erratum breaks.
#[derive(Debug, Clone, Serialize)]
pub struct Consequence {
    /// `eq. 12, M.m3, term 2`.
    pub location: String,
    /// What is wrong there.
    pub kind: String,
    /// The printed and the correct form there.
    pub printed: String,
    pub derived: String,
    /// Its evidence, the evidence findings at its place included.
    pub evidence: Vec<Evidence>,
    /// The numbers of the findings it is made of.
    pub findings: Vec<usize>,
}

/// One erratum: a misprint (at one or more printed places), its evidence,
/// its severity and its consequences.
#[derive(Debug, Clone, Serialize)]
pub struct Erratum {
    /// 1-based, in report order (severity first).
    pub number: usize,
    /// The printed places (`eq. 9, inertia.m4, term 3`).
    pub locations: Vec<String>,
    /// What is wrong (`extra factor 1/beta`).
    pub kind: String,
    /// The printed text at each place.
    pub printed: Vec<String>,
    /// The corrected text at each place.
    pub corrected: Vec<String>,
    pub evidence: Vec<Evidence>,
    pub severity: Severity,
    /// What it does at the paper's values (the root finding's consequence).
    pub effect: String,
    pub consequences: Vec<Consequence>,
    /// The numbers of the findings it is made of (roots, evidence, consequences).
    pub findings: Vec<usize>,
}

impl Erratum {
    /// A published result (a printed number or figure) is wrong because of it.
    pub fn changes_result(&self) -> bool {
        self.severity == Severity::WrongResult
    }

    /// `eq. 9, inertia.m4, term 3; eq. 12, …`.
    pub fn location(&self) -> String {
        self.locations.join("; ")
    }
}

/// What is not an erratum: an approximation, a stated convention, a model
/// that differs between sections.
#[derive(Debug, Clone, Serialize)]
pub struct Note {
    pub location: String,
    pub kind: String,
    pub printed: String,
    pub derived: String,
    pub evidence: Vec<String>,
    pub effect: String,
    pub finding: usize,
}

/// The counts of the summary.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Counts {
    pub errata: usize,
    /// Errata that change a published result.
    pub changing: usize,
    /// Consequences listed under the errata.
    pub consequences: usize,
    pub approximations: usize,
    pub conventions: usize,
    pub model_inconsistencies: usize,
}

/// The audit by root cause.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Errata {
    pub counts: Counts,
    /// One line: `16 errata, 2 of which change a published result; …`.
    pub verdict: String,
    pub errata: Vec<Erratum>,
    pub approximations: Vec<Note>,
    pub conventions: Vec<Note>,
    pub model_inconsistencies: Vec<Note>,
}

/// The part a finding plays.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    Note,
    Root,
    Evidence(usize),
    Consequence(usize),
}

/// The place of `b` is that of `a`, or inside the whole group `a` is on.
fn same_place(a: &Finding, b: &Finding) -> bool {
    a.equation == b.equation && a.group == b.group && (a.position == b.position || a.position.is_none())
}

/// The roles of the findings (indices into `f`), by the rules of the module.
fn roles(f: &[Finding]) -> Vec<Role> {
    let mut role: Vec<Role> = f.iter().map(|x| if x.severity.is_erratum() && x.check != CheckKind::Model { Role::Root } else { Role::Note }).collect();
    // 2. Evidence at the same place.
    for i in 0..f.len() {
        if role[i] != Role::Root {
            continue;
        }
        let host = match f[i].check {
            CheckKind::Units => (0..f.len()).find(|&j| j != i && role[j] != Role::Note && f[j].check != CheckKind::Units && same_place(&f[j], &f[i])),
            CheckKind::Structure => (0..f.len()).find(|&j| f[j].check == CheckKind::Term && role[j] != Role::Note && f[j].equation == f[i].equation && f[j].group == f[i].group && f[j].position == f[i].position && f[j].kind == f[i].kind),
            _ => None,
        };
        if let Some(j) = host {
            role[i] = Role::Evidence(j);
        }
    }
    // 3. Consequences: the worst root (then the first) at the places the evidence uses.
    let is_root = |r: &[Role], k: usize| r[k] == Role::Root && f[k].depends.is_empty();
    let snapshot = role.clone();
    for i in 0..f.len() {
        if role[i] == Role::Note || f[i].depends.is_empty() || matches!(role[i], Role::Evidence(_)) {
            continue;
        }
        let cause = (0..f.len()).filter(|&k| k != i && is_root(&snapshot, k) && f[i].depends.iter().any(|d| d.covers(&f[k]))).min_by_key(|&k| (f[k].severity.rank(), k));
        if let Some(k) = cause {
            role[i] = Role::Consequence(k);
        }
    }
    role
}

/// Two root findings that are one misprint: the same fault of whole groups
/// (a factor printed once for several groups, a bracket closed too early)
/// of one printed equation, found by the term or the structure check.
fn mergeable(a: &Finding, b: &Finding) -> bool {
    let whole_group = |x: &Finding| x.group.is_some() && x.position.is_none() && matches!(x.check, CheckKind::Term | CheckKind::Structure) && !x.equation.starts_with("Table");
    whole_group(a) && whole_group(b) && a.equation == b.equation && a.kind == b.kind
}

/// Follows evidence to the finding it is evidence of.
fn host(role: &[Role], mut i: usize) -> usize {
    for _ in 0..role.len() {
        match role[i] {
            Role::Evidence(j) => i = j,
            _ => break,
        }
    }
    i
}

/// The evidence of a finding as labelled pieces; a unit or structure
/// finding that is evidence of another (`attached`) says first what it found.
fn evidence_of(x: &Finding, attached: bool) -> Vec<Evidence> {
    let kind = match x.check {
        CheckKind::Term => "derivation",
        CheckKind::Units => "units",
        CheckKind::Consistency | CheckKind::Structure => "consistency",
        CheckKind::Consequence => "consequence",
        CheckKind::Digits => "numbers",
        CheckKind::Model => "model",
    };
    let mut v: Vec<Evidence> = x.evidence.iter().map(|t| Evidence { kind: kind.into(), text: t.clone() }).collect();
    if attached && (x.check == CheckKind::Units || x.check == CheckKind::Structure) {
        v.insert(0, Evidence { kind: kind.into(), text: format!("{}: {} (printed `{}`, should be {})", x.location(), x.kind, x.printed, x.derived) });
    }
    v
}

fn note(x: &Finding) -> Note {
    Note { location: x.location(), kind: x.kind.clone(), printed: x.printed.clone(), derived: x.derived.clone(), evidence: x.evidence.clone(), effect: x.consequence.clone(), finding: x.number }
}

/// Groups numbered findings (in report order) into errata and notes.
pub fn group(f: &[Finding]) -> Errata {
    let role = roles(f);
    // Evidence findings of each host, resolved to the end of the chain.
    let mut attached: Vec<Vec<usize>> = vec![Vec::new(); f.len()];
    for i in 0..f.len() {
        if let Role::Evidence(_) = role[i] {
            attached[host(&role, i)].push(i);
        }
    }
    // 4. Roots in one equation with the same fault of a whole group are one erratum.
    let mut heads: Vec<Vec<usize>> = Vec::new();
    for i in (0..f.len()).filter(|&i| role[i] == Role::Root) {
        match heads.iter_mut().find(|h| mergeable(&f[h[0]], &f[i])) {
            Some(h) => h.push(i),
            None => heads.push(vec![i]),
        }
    }
    let mut errata: Vec<Erratum> = heads
        .iter()
        .map(|h| {
            let mut evidence = Vec::new();
            let mut numbers = Vec::new();
            for &i in h {
                numbers.push(f[i].number);
                evidence.extend(evidence_of(&f[i], false));
                for &j in &attached[i] {
                    numbers.push(f[j].number);
                    evidence.extend(evidence_of(&f[j], true));
                }
            }
            let consequences: Vec<Consequence> = (0..f.len())
                .filter(|&c| matches!(role[c], Role::Consequence(k) if h.contains(&k)))
                .map(|c| {
                    let mut ev = evidence_of(&f[c], false);
                    let mut nums = vec![f[c].number];
                    for &j in &attached[c] {
                        nums.push(f[j].number);
                        ev.extend(evidence_of(&f[j], true));
                    }
                    if !f[c].consequence.is_empty() {
                        ev.push(Evidence { kind: "consequence".into(), text: f[c].consequence.clone() });
                    }
                    Consequence { location: f[c].location(), kind: f[c].kind.clone(), printed: f[c].printed.clone(), derived: f[c].derived.clone(), evidence: ev, findings: nums }
                })
                .collect();
            numbers.extend(consequences.iter().flat_map(|c| c.findings.clone()));
            numbers.sort_unstable();
            let severity = h.iter().map(|&i| f[i].severity).min_by_key(|s| s.rank()).unwrap_or(Severity::Typo);
            let mut effects: Vec<String> = Vec::new();
            for &i in h {
                if !f[i].consequence.is_empty() && !effects.contains(&f[i].consequence) {
                    effects.push(f[i].consequence.clone());
                }
            }
            Erratum {
                number: 0,
                locations: h.iter().map(|&i| f[i].location()).collect(),
                kind: f[h[0]].kind.clone(),
                printed: h.iter().map(|&i| f[i].printed.clone()).collect(),
                corrected: h.iter().map(|&i| f[i].derived.clone()).collect(),
                evidence,
                severity,
                effect: effects.join("; "),
                consequences,
                findings: numbers,
            }
        })
        .collect();
    errata.sort_by_key(|e| (e.severity.rank(), e.findings.first().copied().unwrap_or(0)));
    for (i, e) in errata.iter_mut().enumerate() {
        e.number = i + 1;
    }
    let pick = |p: &dyn Fn(&Finding) -> bool| -> Vec<Note> { (0..f.len()).filter(|&i| role[i] == Role::Note && p(&f[i])).map(|i| note(&f[i])).collect() };
    let model_inconsistencies = pick(&|x| x.check == CheckKind::Model);
    let approximations = pick(&|x| x.check != CheckKind::Model && x.severity == Severity::Approximation);
    let conventions = pick(&|x| x.check != CheckKind::Model && x.severity == Severity::Convention);
    let counts = Counts {
        errata: errata.len(),
        changing: errata.iter().filter(|e| e.changes_result()).count(),
        consequences: errata.iter().map(|e| e.consequences.len()).sum(),
        approximations: approximations.len(),
        conventions: conventions.len(),
        model_inconsistencies: model_inconsistencies.len(),
    };
    Errata { verdict: verdict(&counts), counts, errata, approximations, conventions, model_inconsistencies }
}

fn plural(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// The one-line verdict.
pub fn verdict(c: &Counts) -> String {
    if c.errata == 0 && c.model_inconsistencies == 0 {
        return "No errata: every printed equation agrees with the derivation.".into();
    }
    let mut s = format!(
        "{}, {} of which change{} a published result; {}",
        plural(c.errata, "erratum", "errata"),
        c.changing,
        if c.changing == 1 { "s" } else { "" },
        plural(c.consequences, "consequence", "consequences")
    );
    let mut more = Vec::new();
    if c.model_inconsistencies > 0 {
        more.push(plural(c.model_inconsistencies, "model inconsistency between sections", "model inconsistencies between sections"));
    }
    if c.approximations > 0 {
        more.push(plural(c.approximations, "correct approximation", "correct approximations"));
    }
    if c.conventions > 0 {
        more.push(plural(c.conventions, "stated convention", "stated conventions"));
    }
    if !more.is_empty() {
        s.push_str(&format!("; also {}", more.join(", ")));
    }
    s.push('.');
    s
}
