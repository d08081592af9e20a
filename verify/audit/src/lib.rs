//! `lagrangen audit`: compares a paper's printed equations with what
//! lagrangen derives and reports every disagreement with its evidence
//! (issue 5).
//!
//! The printed equations are data (`verify/audit/papers/*.toml`, [`mod@format`]),
//! transcribed exactly as printed. For each entry the audit derives the
//! counterpart with lagrangen itself (the mechanism files named in the
//! transcription) and runs, where they apply:
//!
//! - a symbolic comparison of the whole printed expression with the derived
//!   one (zero test in [`algebra`]: definitions as squares of a root symbol,
//!   cos² → 1 − sin², exact with symbolica) and a numerical one at random points;
//! - term-by-term matching within each printed group: the term a printed term
//!   should have been is `derived_group − (printed_group − printed_term)`, and
//!   its relation to the printed term (sign, power, factor, swapped symbol,
//!   dropped or extra term) is found by a monomial fit and proved symbolically;
//! - the unit of every printed term (the model's units and the paper's table);
//! - internal consistency without derivation (θ̇² coefficient = ½ dM/dθ of the
//!   printed M; the printed P in its own Riccati equation; gains = R⁻¹BᵀP);
//! - structure (a printed state-space form against the printed equation of
//!   motion solved for the highest derivative);
//! - consequences at the paper's values (the A each printed form implies, the
//!   stability, the gains, the steady offset of a printed linear model).
//!
//! Every finding is produced by these comparisons; none is written in the
//! code. The findings are then grouped by root cause into errata
//! ([`errata`]): evidence at a misprint's place and the consequences of a
//! misprint (what later equations and numbers it breaks, found from the
//! printed places each finding's evidence uses) go under it; correct
//! approximations, conventions the text states and models that differ
//! between sections are notes, not errata. All symbolic work runs on the symbolica thread
//! (`lagrangen_derive::algebra::sym::run`).
//!
//! ```no_run
//! let audit = lagrangen_audit::run(&lagrangen_audit::AuditOptions::default())?;
//! println!("{}", audit.errata.verdict);
//! for e in &audit.errata.errata {
//!     println!("{}. [{}] {}: {} ({} consequences)", e.number, e.severity, e.location(), e.kind, e.consequences.len());
//! }
//! # Ok::<(), lagrangen_audit::AuditError>(())
//! ```

pub mod algebra;
pub mod errata;
mod checks;
pub mod format;
mod render;

use std::fmt;
use std::path::{Path, PathBuf};

use serde::Serialize;

pub use format::PaperFile;

/// The transcription of the paper this repository reproduces, relative to
/// the workspace.
pub const DEFAULT_PAPER: &str = "verify/audit/papers/slider_crank_engine.toml";

/// [`DEFAULT_PAPER`] from the current folder if it is there, else in the
/// source tree this crate was built from (so that `lagrangen audit` works
/// from any folder).
pub fn default_paper() -> PathBuf {
    let here = PathBuf::from(DEFAULT_PAPER);
    if here.exists() { here } else { Path::new(env!("CARGO_MANIFEST_DIR")).join("papers/slider_crank_engine.toml") }
}

/// How bad a finding is, by its effect.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Severity {
    /// A typo with no effect on the paper's results.
    Typo,
    /// The printed result is wrong.
    WrongResult,
    /// Two printed equations contradict each other.
    Inconsistency,
    /// A correct approximation of the exact expression (not an erratum).
    Approximation,
    /// A convention the printed text states (not an erratum).
    Convention,
}

impl Severity {
    /// Report order: the worst first (wrong result, inconsistency, typo),
    /// then what is not an erratum.
    pub fn rank(self) -> u8 {
        match self {
            Severity::WrongResult => 0,
            Severity::Inconsistency => 1,
            Severity::Typo => 2,
            Severity::Approximation => 3,
            Severity::Convention => 4,
        }
    }

    /// An erratum (a typo, an inconsistency or a wrong result), not an
    /// approximation or a stated convention.
    pub fn is_erratum(self) -> bool {
        self.rank() <= 2
    }
}

impl fmt::Display for Severity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Severity::Typo => "typo (no effect on the results)",
            Severity::WrongResult => "changes a published result",
            Severity::Inconsistency => "inconsistency between equations",
            Severity::Approximation => "approximation (correct)",
            Severity::Convention => "convention stated by the text",
        })
    }
}

/// A printed place: an equation or table, a group (or matrix entry) of it,
/// a term of the group. `group: None` is the whole equation, `position:
/// None` the whole group.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Site {
    pub equation: String,
    pub group: Option<String>,
    pub position: Option<usize>,
}

impl Site {
    /// The site of a finding.
    pub fn of(f: &Finding) -> Site {
        Site { equation: f.equation.clone(), group: f.group.clone(), position: f.position }
    }

    /// Does this site (a dependency) cover the finding's place? A whole
    /// equation covers all of it; a whole group every term of it and the
    /// group itself; a term only that term. A finding on several matrix
    /// entries (`[1][2] and [2][1]`) is at each of them.
    pub fn covers(&self, f: &Finding) -> bool {
        if self.equation != f.equation {
            return false;
        }
        let Some(g) = &self.group else { return true };
        let Some(fg) = &f.group else { return false };
        if fg != g && !fg.split(" and ").any(|x| x == g) {
            return false;
        }
        self.position.is_none() || self.position == f.position
    }
}

/// Which check produced a finding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CheckKind {
    /// Printed group or term against the derivation.
    Term,
    /// Unit of a printed term or table entry.
    Units,
    /// Internal consistency of the printed equations (no derivation).
    Consistency,
    /// A printed state-space form against the printed equation of motion.
    Structure,
    /// What a printed form implies at the paper's values.
    Consequence,
    /// A printed number against the computed one.
    Digits,
    /// The same body modelled differently in two sections.
    Model,
}

impl fmt::Display for CheckKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            CheckKind::Term => "term",
            CheckKind::Units => "units",
            CheckKind::Consistency => "consistency",
            CheckKind::Structure => "structure",
            CheckKind::Consequence => "consequence",
            CheckKind::Digits => "digits",
            CheckKind::Model => "model",
        })
    }
}

/// One disagreement between the paper and the derivation (or within the paper).
#[derive(Debug, Clone, Serialize)]
pub struct Finding {
    /// 1-based, in report order.
    pub number: usize,
    /// The printed places (other than its own) whose printed values its
    /// evidence uses: what groups it under an erratum ([`errata`]).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub depends: Vec<Site>,
    /// The printed equation (`"9"`) or table (`"Table 1"`).
    pub equation: String,
    /// The printed group (`"inertia.m3"`), matrix entry (`"A[2][1]"`) or member.
    pub group: Option<String>,
    /// 1-based position of the term within its printed group.
    pub position: Option<usize>,
    pub check: CheckKind,
    /// What is wrong: `sign flipped`, `wrong power of beta`, `dropped term`, …
    pub kind: String,
    /// The printed term, group or value (as transcribed, in the paper's names).
    pub printed: String,
    /// What the derivation (or the reference) has instead.
    pub derived: String,
    /// The evidence: symbolic differences, units, numbers at stated points.
    pub evidence: Vec<String>,
    pub severity: Severity,
    /// What follows from it.
    pub consequence: String,
}

impl Finding {
    /// `eq. 9, inertia.m3, term 2: wrong power of beta — printed …, derived …`.
    pub fn one_line(&self) -> String {
        format!("{}: {} — printed `{}`, derived `{}`", self.location(), self.kind, self.printed, self.derived)
    }

    /// `eq. 9, group inertia.m3, term 2`.
    pub fn location(&self) -> String {
        let mut s = if self.equation.starts_with("Table") { self.equation.clone() } else { format!("eq. {}", self.equation) };
        if let Some(g) = &self.group {
            s.push_str(&format!(", {g}"));
        }
        if let Some(p) = self.position {
            s.push_str(&format!(", term {p}"));
        }
        s
    }
}

/// The outcome of the whole-expression comparison of one printed equation.
#[derive(Debug, Clone, Serialize)]
pub struct EquationStatus {
    pub id: String,
    pub title: String,
    /// What it was compared with.
    pub counterpart: String,
    /// Printed − derived is zero after simplification (None: not compared symbolically).
    pub symbolic_zero: Option<bool>,
    /// Largest |printed − derived| relative to the size of the terms at the sample points.
    pub max_relative_difference: Option<f64>,
    /// Number of findings on this equation.
    pub findings: usize,
}

/// The audit of one transcription.
#[derive(Debug, Clone, Serialize)]
pub struct Audit {
    pub paper: String,
    pub transcription: String,
    pub equations: Vec<EquationStatus>,
    /// Every disagreement, in the order the checks produce them.
    pub findings: Vec<Finding>,
    /// The findings by root cause.
    pub errata: errata::Errata,
}

/// Options of [`run`].
#[derive(Debug, Clone)]
pub struct AuditOptions {
    /// The transcription (default [`default_paper`]); the model paths in
    /// it are relative to its folder.
    pub paper: PathBuf,
    /// If set, `audit.md` and `audit.json` are written there.
    pub out: Option<PathBuf>,
}

impl Default for AuditOptions {
    fn default() -> Self {
        AuditOptions { paper: default_paper(), out: None }
    }
}

/// Why the audit could not run (not a finding: a bad transcription, a model error).
#[derive(Debug, Clone)]
pub struct AuditError(pub String);

impl fmt::Display for AuditError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for AuditError {}

/// Runs the audit of `opts.paper` (its model paths relative to its
/// folder) and writes the reports if `opts.out` is set.
pub fn run(opts: &AuditOptions) -> Result<Audit, AuditError> {
    let file = PaperFile::load(&opts.paper).map_err(|e| AuditError(e.0))?;
    let root = opts.paper.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let audit = audit(&file, root, &opts.paper.display().to_string())?;
    if let Some(out) = &opts.out {
        audit.write(out)?;
    }
    Ok(audit)
}

/// Audits a parsed transcription; model files are found relative to `root`.
pub fn audit(file: &PaperFile, root: &Path, name: &str) -> Result<Audit, AuditError> {
    let file = file.clone();
    let root = root.to_path_buf();
    let name = name.to_string();
    lagrangen_derive::algebra::sym::run(move || checks::audit_on_symbolica_thread(&file, &root, &name)).map_err(|e| AuditError(e.0))?.map_err(AuditError)
}

/// Audits a transcription given as TOML text.
pub fn audit_str(text: &str, root: &Path) -> Result<Audit, AuditError> {
    let file = PaperFile::parse(text).map_err(|e| AuditError(e.0))?;
    audit(&file, root, "(text)")
}

impl Audit {
    /// Writes `audit.md` and `audit.json` into `out` (created if missing).
    pub fn write(&self, out: &Path) -> Result<(), AuditError> {
        std::fs::create_dir_all(out).map_err(|e| AuditError(format!("{}: cannot create the folder: {e}", out.display())))?;
        let md = out.join("audit.md");
        std::fs::write(&md, self.markdown()).map_err(|e| AuditError(format!("{}: {e}", md.display())))?;
        let js = out.join("audit.json");
        let text = serde_json::to_string_pretty(self).map_err(|e| AuditError(e.to_string()))? + "\n";
        std::fs::write(&js, text).map_err(|e| AuditError(format!("{}: {e}", js.display())))
    }
}

/// How `lagrangen audit` ends when it does not end well.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// The audit could not run.
    #[error(transparent)]
    Audit(#[from] AuditError),
    /// It ran and found errata (the exit status says so unless
    /// `--report-only`).
    #[error("{verdict} (see {})", report.display())]
    Findings {
        /// The one-line verdict.
        verdict: String,
        /// `audit.md`.
        report: PathBuf,
    },
}

/// `lagrangen audit`: runs the audit, prints the verdict and the errata on
/// stdout, writes `audit.md` and `audit.json` into `out` (which the caller
/// has claimed); an error when there are errata, unless `report_only`.
pub fn cli(paper: Option<PathBuf>, out: &Path, report_only: bool) -> Result<(), CliError> {
    let opts = AuditOptions {
        paper: paper.unwrap_or_else(default_paper),
        out: Some(out.to_path_buf()),
    };
    eprintln!("auditing {} (deriving its models with symbolica)", opts.paper.display());
    let audit = run(&opts)?;
    print!("{}", audit.text());
    eprintln!("wrote {} and {}", out.join("audit.md").display(), out.join("audit.json").display());
    if audit.errata.errata.is_empty() || report_only {
        Ok(())
    } else {
        Err(CliError::Findings { verdict: audit.errata.verdict.clone(), report: out.join("audit.md") })
    }
}


