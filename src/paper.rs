//! `lagrangen paper [--model FILE] [--set NAME=VALUE]...`: the paper study
//! on the built-in slider-crank (the generated module) or on another file
//! with the same coordinate and inputs (a run-time model), and its symbolic
//! part, `lagrangen __paper-symbolic`, which runs in a child process.

use std::path::{Path, PathBuf};

use lagrangen_runtime::Mechanism;
use lagrangen_paper::Engine;
use serde_json::{Value, json};

use crate::child;
use crate::flags::{apply_sets, name_value, number};

/// The flags of `lagrangen paper`.
pub struct Options<'a> {
    /// The output folder.
    pub out: PathBuf,
    /// Another mechanism file (default: the built-in slider-crank).
    pub model: Option<&'a Path>,
    /// `--set NAME=VALUE`, in order.
    pub sets: &'a [String],
    /// Fig. 4 with F_g as a raw torque.
    pub force_as_torque: bool,
    /// Points per axis of the sweep's grid.
    pub sweep_grid: u16,
    /// No progress on stderr.
    pub quiet: bool,
}

/// Runs the paper job; `Ok(false)` when it finished but a check failed.
pub fn run(o: &Options) -> Result<bool, crate::Error> {
    // The built-in model's parameters are checked before anything is
    // written or derived; another file's once its model exists.
    // So is every plant of the parametric sweep (±20 % of each parameter,
    // the l2 × m3 grid): a geometry the sweep cannot run is refused here,
    // with the case and the reason, not in the middle of the job.
    let sweep_check = |e: String| crate::Error::from(if o.sets.is_empty() { e } else { format!("--set {}: {e}", o.sets.join(" --set ")) });
    let mut builtin = lagrangen_generated::slider_crank::Model.default_params();
    if o.model.is_none() {
        apply_sets(&mut builtin, o.sets)?;
        lagrangen_paper::sweep::check_cases(&builtin, usize::from(o.sweep_grid)).map_err(sweep_check)?;
    }
    let sym = child::paper_symbolic(o.model, o.sets, o.quiet)?;
    match sym.model {
        Some(rt) => {
            let mut p = rt.default_params();
            apply_sets(&mut p, o.sets)?;
            lagrangen_paper::sweep::check_cases(&p, usize::from(o.sweep_grid)).map_err(sweep_check)?;
            crate::out_dir::claim(&o.out)?;
            study(&rt, p, sym.derivation, sym.audit, o)
        }
        None => {
            crate::out_dir::claim(&o.out)?;
            study(&lagrangen_generated::slider_crank::Model, builtin, sym.derivation, sym.audit, o)
        }
    }
}

fn study<M: Engine>(engine: &M, params: M::Params, derivation: lagrangen_paper::DerivationInfo, audit: lagrangen_paper::AuditSummary, o: &Options) -> Result<bool, crate::Error> {
    let opts = lagrangen_paper::Options {
        force_as_torque: o.force_as_torque,
        derivation: Some(derivation),
        audit: Some(audit),
        sweep_grid: usize::from(o.sweep_grid),
        progress: !o.quiet,
        ..lagrangen_paper::Options::new(o.out.clone(), params)
    };
    let outcome = lagrangen_paper::run(engine, &opts).map_err(|e| crate::Error::from(e.to_string()))?;
    print!("{}", outcome.summary);
    Ok(outcome.all_passed())
}

/// The audit of the paper's printed equations by root cause, for the
/// report, as JSON (`lagrangen_audit::errata::Errata`). The transcription
/// is the workspace's (from the current folder, else the source tree this
/// binary was built from); its model paths are relative to it.
fn audit(quiet: bool) -> Result<Value, crate::Error> {
    let opts = lagrangen_audit::AuditOptions::default();
    if !quiet {
        eprintln!("auditing the paper's printed equations ({})", opts.paper.display());
    }
    let audit = lagrangen_audit::run(&opts).map_err(|e| crate::Error::from(e.to_string()))?;
    serde_json::to_value(&audit.errata).map_err(|e| crate::Error::from(e.to_string()))
}

/// The report's audit section from the JSON of [`audit`]: the counts, the
/// verdict, the errata (evidence and consequences as lines) and the notes.
pub fn audit_summary(v: &Value) -> lagrangen_paper::AuditSummary {
    use lagrangen_paper::{AuditErratum, AuditNote, AuditSummary};
    let s = |v: &Value| v.as_str().unwrap_or_default().to_string();
    let n = |v: &Value| v.as_u64().unwrap_or(0) as usize;
    let list = |v: &Value| v.as_array().cloned().unwrap_or_default();
    let strings = |v: &Value| list(v).iter().map(s).collect::<Vec<_>>();
    let evidence = |v: &Value| list(v).iter().map(|x| format!("{}: {}", s(&x["kind"]), s(&x["text"]))).collect::<Vec<_>>();
    let severity = |x: &Value| match x.as_str().unwrap_or_default() {
        "wrong_result" => "changes a published result",
        "inconsistency" => "inconsistency between equations",
        "typo" => "typo (no effect on the results)",
        "approximation" => "approximation (correct)",
        "convention" => "convention stated by the text",
        _ => "",
    };
    let errata = list(&v["errata"])
        .iter()
        .map(|e| AuditErratum {
            number: n(&e["number"]),
            severity: severity(&e["severity"]).into(),
            changes_result: e["severity"] == "wrong_result",
            location: strings(&e["locations"]).join("; "),
            kind: s(&e["kind"]),
            printed: strings(&e["printed"]).join("; "),
            corrected: strings(&e["corrected"]).join("; "),
            evidence: evidence(&e["evidence"]),
            effect: s(&e["effect"]),
            consequences: list(&e["consequences"])
                .iter()
                .map(|c| AuditNote {
                    category: String::new(),
                    title: format!("{}: {}", s(&c["location"]), s(&c["kind"])),
                    detail: format!("printed `{}`, should be `{}`. {}", s(&c["printed"]), s(&c["derived"]), evidence(&c["evidence"]).join(". ")),
                })
                .collect(),
        })
        .collect();
    let mut notes = Vec::new();
    for (key, category) in [("model_inconsistencies", "model inconsistency between sections"), ("approximations", "approximation (correct, not an erratum)"), ("conventions", "convention the text states (not an erratum)")] {
        for x in list(&v[key]) {
            notes.push(AuditNote {
                category: category.into(),
                title: format!("{}: {}", s(&x["location"]), s(&x["kind"])),
                detail: format!("printed `{}`; derived `{}`. {} {}", s(&x["printed"]), s(&x["derived"]), strings(&x["evidence"]).join(". "), s(&x["effect"])),
            });
        }
    }
    let c = &v["counts"];
    AuditSummary { verdict: s(&v["verdict"]), errata: n(&c["errata"]), changing: n(&c["changing"]), consequences: n(&c["consequences"]), list: errata, notes }
}

/// Sets the model's parameter values (`NAME=VALUE`) before the derivation,
/// so that its numerical A is at the study's geometry.
fn set_values(m: &mut lagrangen_derive::Model, sets: &[String]) -> Result<(), crate::Error> {
    for s in sets {
        let (name, value) = name_value("--set", s)?;
        let v = number("--set", s, value)?;
        let names: Vec<String> = m.parameters.iter().map(|p| p.name.clone()).collect();
        let p = m.parameters.iter_mut().find(|p| p.name == name).ok_or_else(|| format!("--set {s}: `{name}` is not a parameter of `{}`; its parameters are {}", m.name, names.join(", ")))?;
        p.value = v;
    }
    Ok(())
}

/// The symbolic part (`lagrangen __paper-symbolic`): the derivation for the
/// report's equations and its A at P, the audit, and for `--model FILE` the
/// run-time model; written to `out` as JSON for the parent.
pub fn symbolic(model: Option<&Path>, sets: &[String], out: &Path, quiet: bool) -> Result<(), crate::Error> {
    let result = (|| -> Result<Value, crate::Error> {
        if !quiet {
            eprintln!("deriving {} (symbolica) for the report's equations", model.map_or("the built-in model".into(), |p| p.display().to_string()));
        }
        let t0 = std::time::Instant::now();
        let mut m = crate::load(model)?;
        set_values(&mut m, sets)?;
        let d = lagrangen_derive::derive(&m).map_err(|e| crate::Error::from(e.to_string()))?;
        let a = d.linearizations.iter().find(|l| l.name == lagrangen_paper::engine::EQUILIBRIUM).and_then(|l| {
            (l.a_values.len() == 2 && l.a_values.iter().all(|r| r.len() == 2)).then(|| [[l.a_values[0][0], l.a_values[0][1]], [l.a_values[1][0], l.a_values[1][1]]])
        });
        let runtime_model = match model {
            Some(_) => {
                let rt = lagrangen_interp::RuntimeModel::new(&d)?;
                // A file that is not a slider-crank is refused before the audit runs.
                lagrangen_paper::engine::check(&rt)?;
                serde_json::from_str::<Value>(&rt.to_json()).map_err(|e| crate::Error::from(e.to_string()))?
            }
            None => Value::Null,
        };
        let wall = t0.elapsed();
        let audit = audit(quiet)?;
        Ok(json!({
            "model": d.model.name,
            "latex": lagrangen_derive::report::latex_body(&d),
            "a": a,
            "wall_s": wall.as_secs_f64(),
            "audit": audit,
            "runtime_model": runtime_model,
        }))
    })();
    child::answer(out, result)
}
