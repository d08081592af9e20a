//! The audit as text (stdout) and Markdown (`audit.md`): the one-line
//! verdict, the errata worst first with their evidence and consequences
//! nested under them, the notes (model inconsistencies, approximations,
//! conventions); Markdown adds the table of equations and every finding.

use crate::errata::{Erratum, Note};
use crate::{Audit, Severity};

/// `[changes a published result]`, `[typo (no effect on the results)]`, ….
fn tag(s: Severity) -> String {
    format!("[{s}]")
}

/// At most `n` characters of `t`, with `…` when cut.
fn cut(t: &str, n: usize) -> String {
    if t.chars().count() <= n { t.to_string() } else { format!("{}…", t.chars().take(n).collect::<String>()) }
}

/// One erratum on stdout: its place and fault, the printed and corrected
/// text (cut), its effect and its consequences one line each; the evidence
/// is in audit.md.
fn erratum_text(e: &Erratum, s: &mut String) {
    s.push_str(&format!("{}. {} {}: {}\n", e.number, tag(e.severity), e.location(), e.kind));
    for (p, c) in e.printed.iter().zip(&e.corrected) {
        s.push_str(&format!("     printed   `{}`\n     corrected `{}`\n", cut(p, 160), cut(c, 160)));
    }
    if !e.effect.is_empty() {
        s.push_str(&format!("     effect: {}\n", e.effect));
    }
    if !e.consequences.is_empty() {
        s.push_str(&format!("     consequences ({}):\n", e.consequences.len()));
        for c in &e.consequences {
            s.push_str(&format!("       * {}: {}\n", c.location, c.kind));
        }
    }
}

fn notes_text(title: &str, notes: &[Note], s: &mut String) {
    if notes.is_empty() {
        return;
    }
    s.push_str(&format!("\n{title}:\n"));
    for n in notes {
        s.push_str(&format!("  - {}: {} (printed `{}`; derived `{}`)\n", n.location, n.kind, n.printed, n.derived));
        for x in &n.evidence {
            s.push_str(&format!("      - {x}\n"));
        }
        if !n.effect.is_empty() {
            s.push_str(&format!("      {}\n", n.effect));
        }
    }
}

fn erratum_md(e: &Erratum, s: &mut String) {
    s.push_str(&format!("### {}. {}: {}\n\n**{}**", e.number, e.location(), e.kind, e.severity));
    if !e.consequences.is_empty() {
        s.push_str(&format!(" · {} consequence{}", e.consequences.len(), if e.consequences.len() == 1 { "" } else { "s" }));
    }
    s.push_str(&format!(" · findings {}\n\n", e.findings.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", ")));
    for (p, c) in e.printed.iter().zip(&e.corrected) {
        s.push_str(&format!("- printed: `{p}`\n- corrected: `{c}`\n"));
    }
    for x in &e.evidence {
        s.push_str(&format!("- {}: {}\n", x.kind, x.text));
    }
    if !e.effect.is_empty() {
        s.push_str(&format!("- effect: {}\n", e.effect));
    }
    if !e.consequences.is_empty() {
        s.push_str("- consequences:\n");
        for c in &e.consequences {
            s.push_str(&format!("  - **{}: {}** (printed `{}`, should be `{}`)\n", c.location, c.kind, c.printed, c.derived));
            for x in &c.evidence {
                s.push_str(&format!("    - {}: {}\n", x.kind, x.text));
            }
        }
    }
    s.push('\n');
}

fn notes_md(title: &str, notes: &[Note], s: &mut String) {
    if notes.is_empty() {
        return;
    }
    s.push_str(&format!("## {title}\n\n"));
    for n in notes {
        s.push_str(&format!("- **{}: {}** (finding {})\n  - printed: `{}`\n  - derived: `{}`\n", n.location, n.kind, n.finding, n.printed, n.derived));
        for x in &n.evidence {
            s.push_str(&format!("  - {x}\n"));
        }
        if !n.effect.is_empty() {
            s.push_str(&format!("  - {}\n", n.effect));
        }
    }
    s.push('\n');
}

impl Audit {
    /// stdout: the verdict, the errata (worst first, consequences nested,
    /// evidence left to [`Audit::markdown`]), the notes.
    pub fn text(&self) -> String {
        let r = &self.errata;
        let mut s = format!("Audit: {}\n", r.verdict);
        if !r.errata.is_empty() {
            s.push_str("\nErrata, worst first:\n");
        }
        for e in &r.errata {
            erratum_text(e, &mut s);
        }
        notes_text("Model inconsistencies between sections", &r.model_inconsistencies, &mut s);
        notes_text("Approximations (correct, not errata)", &r.approximations, &mut s);
        notes_text("Conventions the text states (not errata)", &r.conventions, &mut s);
        s
    }

    /// audit.md.
    pub fn markdown(&self) -> String {
        let r = &self.errata;
        let mut s = format!("# Audit of “{}”\n\n**{}**\n\nTranscription: `{}`.\n\n", self.paper, r.verdict, self.transcription);
        s.push_str(&format!("## Errata ({}), worst first\n\n", r.errata.len()));
        for e in &r.errata {
            erratum_md(e, &mut s);
        }
        notes_md("Model inconsistencies between sections", &r.model_inconsistencies, &mut s);
        notes_md("Approximations (correct, not errata)", &r.approximations, &mut s);
        notes_md("Conventions the text states (not errata)", &r.conventions, &mut s);
        s.push_str("## Equations\n\n| eq. | title | compared with | printed − derived = 0 | max rel. difference | findings |\n|---|---|---|---|---|---|\n");
        for e in &self.equations {
            let z = match e.symbolic_zero {
                Some(true) => "yes",
                Some(false) => "no",
                None => "—",
            };
            let d = e.max_relative_difference.map(|v| format!("{v:.2e}")).unwrap_or_else(|| "—".into());
            s.push_str(&format!("| {} | {} | {} | {} | {} | {} |\n", e.id, e.title, e.counterpart, z, d, e.findings));
        }
        s.push_str(&format!("\n## Findings ({}), as the checks produce them\n\n", self.findings.len()));
        for f in &self.findings {
            s.push_str(&format!("{}. **{}: {}** ({}; {} check)\n", f.number, f.location(), f.kind, f.severity, f.check));
            s.push_str(&format!("   - printed: `{}`\n   - derived: `{}`\n", f.printed, f.derived));
            for e in &f.evidence {
                s.push_str(&format!("   - {e}\n"));
            }
            if !f.consequence.is_empty() {
                s.push_str(&format!("   - consequence: {}\n", f.consequence));
            }
        }
        s
    }
}
