//! derive's modules are layered: a module may use only the modules below
//! it, so imports point one way and no module imports the code that calls
//! it. The layers, lowest first, are [`LAYERS`]; ARCHITECTURE.md draws
//! them. This test reads every `use crate::…`, `crate::…` path and
//! `super::…` path outside `#[cfg(test)]` code and fails when one points
//! up or sideways, or when a source file is missing from the list.

use std::collections::BTreeMap;
use std::path::Path;

/// Module paths, lowest first. A module may refer to the ones before it.
const LAYERS: &[&str] = &[
    // Foundation: text, names, units, limits, errors, the symbolica queue.
    "ident",
    "text",
    "units",
    "limits",
    "helper_thread",
    "error",
    "queue",
    // The algebra.
    "algebra::rational",
    "algebra::symbol",
    "algebra::expr",
    "algebra::printing",
    "algebra::poly",
    "algebra::diff",
    "algebra::trig",
    "algebra::minimal",
    "algebra::sym",
    "algebra",
    // The model: schema, validation, units.
    "model::raw",
    "model::types",
    "model::dims",
    "model::closure",
    "model::build",
    "model::pendulum",
    "model",
    // Derivation data, calculus, Lagrange, checks and linearization.
    "derivation",
    "lower",
    "calculus",
    "lagrange",
    "checks",
    "tree",
    "linearize",
    "readable",
    "report::lines",
    "report::text",
    "report::latex",
    "report",
    // Orchestration, and what stands apart.
    "pipeline",
    "",
];

/// The module path of a source file: `algebra/expr.rs` → `algebra::expr`,
/// `model/mod.rs` → `model`, `lib.rs` → the crate root `""`.
fn module_of(rel: &Path) -> String {
    let mut parts: Vec<String> = rel.iter().map(|p| p.to_string_lossy().into_owned()).collect();
    let last = parts.pop().expect("a file name");
    let stem = last.trim_end_matches(".rs");
    if stem != "mod" && stem != "lib" {
        parts.push(stem.to_string());
    }
    parts.join("::")
}

/// The source without comments, string and character literals, and
/// without its `#[cfg(test)]` items (from the first one to the end).
fn code_of(src: &str) -> String {
    let src = match src.find("#[cfg(test)]") {
        Some(i) => &src[..i],
        None => src,
    };
    let c: Vec<char> = src.chars().collect();
    let mut out = String::new();
    let mut i = 0;
    while i < c.len() {
        let next = c.get(i + 1).copied();
        if c[i] == '/' && next == Some('/') {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if c[i] == '/' && next == Some('*') {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
        } else if c[i] == 'r' && (next == Some('"') || next == Some('#')) && (i == 0 || !c[i - 1].is_alphanumeric()) {
            // A raw string r"…" or r#"…"#.
            let mut j = i + 1;
            let mut hashes = 0;
            while c.get(j) == Some(&'#') {
                hashes += 1;
                j += 1;
            }
            if c.get(j) != Some(&'"') {
                out.push(c[i]);
                i += 1;
                continue;
            }
            j += 1;
            while j < c.len() && !(c[j] == '"' && (1..=hashes).all(|h| c.get(j + h) == Some(&'#'))) {
                j += 1;
            }
            i = j + 1 + hashes;
        } else if c[i] == '"' {
            i += 1;
            while i < c.len() && c[i] != '"' {
                i += if c[i] == '\\' { 2 } else { 1 };
            }
            i += 1;
        } else if c[i] == '\'' && (c.get(i + 2) == Some(&'\'') || (next == Some('\\') && c.get(i + 3) == Some(&'\''))) {
            // A character literal such as '"' or '\\'.
            i += if next == Some('\\') { 4 } else { 3 };
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

/// Expands a use tree (`a::{b, c::{d, e}}`) into its paths.
fn expand_use(tree: &str) -> Vec<String> {
    let tree = tree.trim();
    let Some(open) = tree.find('{') else { return vec![tree.to_string()] };
    let prefix = tree[..open].trim_end_matches("::").trim();
    let Some(close) = tree.rfind('}') else { panic!("no closing brace in the use tree `{tree}`") };
    let inner = &tree[open + 1..close];
    let mut parts = Vec::new();
    let (mut depth, mut start) = (0, 0);
    for (i, c) in inner.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                parts.push(&inner[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    parts.push(&inner[start..]);
    parts
        .into_iter()
        .filter(|p| !p.trim().is_empty())
        .flat_map(expand_use)
        .map(|p| if prefix.is_empty() { p } else { format!("{prefix}::{p}") })
        .collect()
}

/// Every path of `code` that starts at `crate` or `super`, made absolute.
fn referenced_paths(module: &str, code: &str) -> Vec<String> {
    let mut paths = Vec::new();
    // Use declarations, which may span lines.
    let mut rest = code;
    while let Some(i) = rest.find("use ") {
        let before = rest[..i].chars().last();
        let after = &rest[i + 4..];
        let end = after.find(';').unwrap_or(after.len());
        if before.is_none_or(|c| !c.is_alphanumeric() && c != '_') {
            paths.extend(expand_use(&after[..end].replace(['\n', ' '], "")));
        }
        rest = &after[end.min(after.len())..];
    }
    // Inline paths such as `crate::algebra::poly::collect(…)`.
    for start in ["crate::", "super::"] {
        let mut rest = code;
        while let Some(i) = rest.find(start) {
            let before = rest[..i].chars().last();
            let tail = &rest[i..];
            let end = tail.find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':')).unwrap_or(tail.len());
            if before.is_none_or(|c| !c.is_alphanumeric() && c != '_' && c != ':') {
                paths.push(tail[..end].trim_end_matches(':').to_string());
            }
            rest = &tail[end.max(1)..];
        }
    }
    // `super` is the parent module: `a` in `a/b.rs` (module `a::b`), the
    // root in `a/mod.rs` (module `a`).
    let mut parent: Vec<&str> = module.split("::").filter(|s| !s.is_empty()).collect();
    parent.pop();
    paths
        .into_iter()
        .filter_map(|p| {
            if let Some(r) = p.strip_prefix("crate::") {
                Some(r.to_string())
            } else { p.strip_prefix("super::").map(|r| if parent.is_empty() { r.to_string() } else { format!("{}::{r}", parent.join("::")) }) }
        })
        .collect()
}

/// The layer of a path: the longest module of [`LAYERS`] it starts with.
fn layer_of(path: &str) -> Option<&'static str> {
    LAYERS
        .iter()
        .filter(|m| !m.is_empty() && (path == **m || path.starts_with(&format!("{m}::"))))
        .max_by_key(|m| m.len())
        .copied()
}

/// Violations of the layering in one file: (the path, its layer).
fn violations(module: &str, src: &str) -> Vec<(String, &'static str)> {
    let rank: BTreeMap<&str, usize> = LAYERS.iter().enumerate().map(|(i, m)| (*m, i)).collect();
    let own = rank[module];
    referenced_paths(module, &code_of(src))
        .into_iter()
        .filter_map(|p| {
            let l = layer_of(&p)?;
            // A module's own items and its submodules are its own business.
            let inside = l == module || (!module.is_empty() && l.starts_with(&format!("{module}::")));
            (!inside && rank[l] >= own).then_some((p, l))
        })
        .collect()
}

fn sources(dir: &Path, root: &Path, out: &mut Vec<(String, String)>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir).expect("derive/src is readable").map(|e| e.unwrap().path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            sources(&p, root, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            let rel = p.strip_prefix(root).unwrap();
            out.push((module_of(rel), std::fs::read_to_string(&p).unwrap()));
        }
    }
}

#[test]
fn no_module_of_derive_imports_one_above_it() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&root, &root, &mut files);
    assert!(files.len() >= 20, "found only {} source files under {}", files.len(), root.display());
    let mut problems = Vec::new();
    for (module, src) in &files {
        if !LAYERS.contains(&module.as_str()) {
            problems.push(format!("`{module}` is not in the layering: add it to LAYERS in derive/tests/layers.rs and to ARCHITECTURE.md"));
            continue;
        }
        for (path, layer) in violations(module, src) {
            problems.push(format!("`{module}` uses `crate::{path}`, which is in layer `{layer}`, at or above its own"));
        }
    }
    assert!(problems.is_empty(), "derive's layering is broken:\n  {}", problems.join("\n  "));
    // Every listed module exists.
    for m in LAYERS {
        assert!(files.iter().any(|(f, _)| f == m), "LAYERS lists `{m}`, which has no source file");
    }
}

#[test]
fn the_check_catches_an_upward_import_in_every_form() {
    // An algebra module that reaches up into the pipeline, five ways.
    let cases = [
        "use crate::pipeline::derive;",
        "use crate::{algebra::expr::Expr, pipeline::derive};",
        "use crate::{\n    model::{Model, types::Src},\n};",
        "fn f() { let _ = crate::lagrange::coriolis; }",
        "use super::sym;",
    ];
    for src in cases {
        let v = violations("algebra::expr", src);
        assert!(!v.is_empty(), "not caught: {src}");
    }
    // A downward import, a comment, a string and test code are fine.
    let fine = "use crate::algebra::expr::Expr;\n// crate::pipeline::derive\n/* crate::pipeline */ const S: &str = \"crate::pipeline \\\" crate::lagrange\";\nconst Q: char = '\"'; const R: &str = r#\"crate::pipeline\"#;\n#[cfg(test)]\nmod tests { use crate::pipeline::derive; }";
    assert_eq!(violations("algebra::poly", fine), vec![]);
    // `super` in a mod.rs file is the parent of its directory's module.
    assert!(!violations("model", "use super::pipeline::derive;").is_empty());
    assert_eq!(violations("model::dims", "use super::types::Model;"), vec![]);
    assert!(!violations("model::dims", "use super::build::Builder;").is_empty());
}
