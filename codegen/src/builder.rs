//! [`Builder`]: model files in, generated files out, for a `build.rs`
//! (as prost-build is used) and for `lagrangen gen`.
//!
//! It never overwrites a file it did not write, refuses two models with
//! one name before anything is written, writes only files whose content
//! changed, and in a build script does not derive a model again when
//! `OUT_DIR` already holds its module from the same model text by the same
//! build of the generator.

use std::path::{Component, Path, PathBuf};

use lagrangen_derive::Model;

use crate::error::CodegenError;
use crate::header::{display_path, is_generated, model_header_start, one_line, plain_header, Regenerate};

/// The generator's build: a hash of the sources that decide what it emits
/// (`codegen/build.rs`). Written only into a build script's `OUT_DIR`
/// (`mechanisms.rs`), where it tells the [`Builder`] whether the modules
/// there came from this very generator; never into a file that is
/// committed, so that a change of the generator's source that leaves its
/// output alone changes no committed file.
const BUILD: &str = env!("LAGRANGEN_GENERATOR_BUILD");

/// The `runtime/` folder of the lagrangen source tree this generator was
/// built from: where a whole generated crate ([`Layout::Crate`]) finds
/// `lagrangen-runtime` unless [`Builder::runtime`] says otherwise.
pub fn default_runtime_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join("runtime")
}

/// Where the generated files go.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Layout {
    /// For a build script: `mechanisms.rs` (to `include!` once, where the
    /// modules should live) and `models/<name>.rs`, in the output folder
    /// (`OUT_DIR`). The including crate depends on `lagrangen-runtime`.
    Include,
    /// A crate's source folder: `lib.rs` (the crate root, `no_std` without
    /// the `std` feature; it re-exports the runtime's traits) and
    /// `models/<name>.rs`. The crate depends on `lagrangen-runtime`.
    CrateSrc,
    /// A whole crate that builds on its own: `Cargo.toml` (the `std` and
    /// `libm` features, and `lagrangen-runtime` by path, see
    /// [`Builder::runtime`]) and `src/` as in [`Layout::CrateSrc`].
    Crate {
        /// The package name.
        name: String,
    },
}

/// One model in the crate root: its name, description and model file.
struct RootEntry {
    name: String,
    description: String,
    path: PathBuf,
}

/// One `pub mod` per model, for `lib.rs` and `mechanisms.rs`.
fn module_list(models: &[RootEntry], include: &dyn Fn(&str) -> String) -> String {
    let mut s = String::new();
    for m in models {
        let desc = one_line(&m.description);
        let desc = if desc.is_empty() { String::new() } else { format!(": {desc}") };
        s.push_str(&format!(
            "\n/// Equations of motion of `{}`{desc}.\n///\n/// Generated from `{}`.\npub mod {} {{\n    {}\n}}\n",
            m.name,
            one_line(&display_path(&m.path)),
            m.name,
            include(&format!("models/{}.rs", m.name))
        ));
    }
    s
}

/// `lib.rs` of a generated crate.
fn lib_rs(models: &[RootEntry], regen: &Regenerate) -> String {
    let mut s = plain_header("//", regen);
    s.push_str(
        "\n//! Generated equations of motion, one module per mechanism file, each\n\
         //! with a `Model` that implements [`Mechanism`] (the trait of the\n\
         //! `lagrangen-runtime` crate, re-exported here with its types).\n\
         //!\n\
         //! Depends on `lagrangen-runtime` alone; builds as `#![no_std]` with\n\
         //! `--no-default-features --features libm`. Parameter values are run-time\n\
         //! values (`Params`): changing them needs no regeneration.\n\
         #![cfg_attr(not(feature = \"std\"), no_std)]\n\
         #![forbid(unsafe_code)]\n\n\
         pub use lagrangen_runtime::{DomainProblem, Kind, Mechanism, ParamError, Parameters, UnknownName, Variable};\n",
    );
    s.push_str(&module_list(models, &|f| format!("include!(\"{f}\");")));
    s
}

/// `mechanisms.rs` of the build-script layout, for one `include!`; it
/// names the generator's build, by which [`Builder::generate`] knows the
/// modules beside it as its own.
fn mechanisms_rs(models: &[RootEntry], regen: &Regenerate) -> String {
    let mut s = plain_header("//", regen);
    s.push_str(&format!(
        "//\n// Include it once: `include!(concat!(env!(\"OUT_DIR\"), \"/mechanisms.rs\"));`.\n\
         // The including crate depends on `lagrangen-runtime` (the `Mechanism` trait).\n\
         // generator build {BUILD}\n"
    ));
    s.push_str(&module_list(models, &|f| format!("include!(concat!(env!(\"OUT_DIR\"), \"/{f}\"));")));
    s
}

/// `Cargo.toml` of a standalone generated crate; `runtime` is the path of
/// `lagrangen-runtime` as the manifest writes it (relative to the crate).
fn cargo_toml(name: &str, runtime: &str, regen: &Regenerate) -> String {
    let mut s = plain_header("#", regen);
    let runtime = runtime.replace('\\', "\\\\").replace('"', "\\\"");
    s.push_str(&format!(
        "\n[package]\nname = \"{name}\"\nversion = \"0.1.0\"\nedition = \"2021\"\nrust-version = \"1.80\"\npublish = false\n\
         description = \"Equations of motion generated by lagrangen. Depends on lagrangen-runtime alone; no_std with the libm feature.\"\n\n\
         [features]\ndefault = [\"std\"]\n# std's math (the default).\nstd = [\"lagrangen-runtime/std\"]\n\
         # libm's math, for no_std builds (`--no-default-features --features libm`).\nlibm = [\"lagrangen-runtime/libm\"]\n\n\
         [dependencies]\n\
         # The Mechanism trait, the domain rule and the math shim. By path: move the\n\
         # crate and this path moves with it (regenerate with --runtime DIR).\n\
         lagrangen-runtime = {{ path = \"{runtime}\", version = \"{}\", default-features = false }}\n\n\
         # Its own workspace, so that it builds where it was generated, even inside\n\
         # another workspace's folder. To make it a member of that workspace instead,\n\
         # replace this file with your own (lagrangen keeps a Cargo.toml it did not write).\n\
         [workspace]\n",
        crate::VERSION
    ));
    s
}

/// `to` relative to the folder `from` (both made absolute from the current
/// directory; symbolic links resolved where the folders exist), with `/`.
fn relative_path(from: &Path, to: &Path) -> PathBuf {
    fn absolute(p: &Path) -> PathBuf {
        let p = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
        // Resolve the longest prefix that exists, keep the rest as written.
        let mut head = p.clone();
        let mut tail = Vec::new();
        while !head.exists() {
            match (head.file_name().map(|n| n.to_os_string()), head.parent()) {
                (Some(n), Some(parent)) => {
                    tail.push(n);
                    head = parent.to_path_buf();
                }
                _ => break,
            }
        }
        let mut out = head.canonicalize().unwrap_or(head);
        for n in tail.into_iter().rev() {
            out.push(n);
        }
        out
    }
    let (from, to) = (absolute(from), absolute(to));
    let (a, b): (Vec<Component>, Vec<Component>) = (from.components().collect(), to.components().collect());
    let common = a.iter().zip(&b).take_while(|(x, y)| x == y).count();
    if common == 0 {
        return to;
    }
    let mut out = PathBuf::new();
    for _ in common..a.len() {
        out.push("..");
    }
    for c in &b[common..] {
        out.push(c.as_os_str());
    }
    out
}

/// One generated file.
#[derive(Debug, Clone)]
pub struct GeneratedFile {
    /// The model's name, or empty for a file that belongs to no one model.
    pub model: String,
    /// Where it goes.
    pub path: PathBuf,
    /// Its content.
    pub source: String,
    /// False when the file on disk was already up to date and the model was
    /// not derived ([`Builder::generate`] only).
    pub derived: bool,
}

/// A file whose content differs from what the models produce.
#[derive(Debug, Clone)]
pub struct StaleFile {
    /// The file.
    pub path: PathBuf,
    /// A short description of the difference (the first differing lines).
    pub diff: String,
}

/// What [`Builder::generate`] did.
#[derive(Debug, Clone, Default)]
pub struct Report {
    /// Every file of the output, written or already up to date.
    pub files: Vec<GeneratedFile>,
    /// Files in the output that lagrangen generated but no model produces
    /// any more (left in place; nothing includes them).
    pub leftovers: Vec<PathBuf>,
    /// Files that existed and were not lagrangen's, kept as they were
    /// (a `Cargo.toml` of the user's).
    pub kept: Vec<PathBuf>,
}

/// Generates modules from model files, for a `build.rs` or a tool.
#[derive(Clone)]
pub struct Builder {
    models: Vec<PathBuf>,
    out_dir: Option<PathBuf>,
    layout: Layout,
    regen: Regenerate,
    force: bool,
    skip_unchanged: bool,
    cargo_directives: Option<bool>,
    runtime: Option<PathBuf>,
}

impl Default for Builder {
    fn default() -> Self {
        Builder {
            models: Vec::new(),
            out_dir: None,
            layout: Layout::Include,
            regen: Regenerate::BuildScript,
            force: false,
            skip_unchanged: true,
            cargo_directives: None,
            runtime: None,
        }
    }
}

/// A model file read, before deriving.
struct Source {
    path: PathBuf,
    text: String,
    /// `Model::declared_name`; `None` when only a full load can say.
    name: Option<String>,
}

impl Builder {
    /// A builder for a build script: [`Layout::Include`], headers that say
    /// the build script regenerates them, unchanged models not derived again.
    pub fn new() -> Builder {
        Builder::default()
    }

    /// Adds a mechanism file.
    pub fn model(mut self, path: impl AsRef<Path>) -> Builder {
        self.models.push(path.as_ref().to_path_buf());
        self
    }

    /// Adds every `*.toml` in a folder, in name order.
    pub fn models_in(mut self, dir: impl AsRef<Path>) -> Result<Builder, CodegenError> {
        let dir = dir.as_ref();
        let rd = std::fs::read_dir(dir).map_err(|e| CodegenError::Io { path: dir.to_path_buf(), source: e })?;
        let mut v: Vec<PathBuf> = rd.filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.extension().is_some_and(|x| x == "toml")).collect();
        v.sort();
        self.models.extend(v);
        Ok(self)
    }

    /// The output folder (see [`Layout`] for what goes in it).
    pub fn out_dir(mut self, dir: impl AsRef<Path>) -> Builder {
        self.out_dir = Some(dir.as_ref().to_path_buf());
        self
    }

    /// What files to write (default [`Layout::Include`], for build scripts).
    pub fn layout(mut self, layout: Layout) -> Builder {
        self.layout = layout;
        self
    }

    /// The command that the headers name for regenerating (default: the
    /// build script).
    pub fn command(mut self, command: impl Into<String>) -> Builder {
        self.regen = Regenerate::Command(command.into());
        self
    }

    /// Overwrite files in the output that lagrangen did not write (default: refuse).
    pub fn force(mut self, force: bool) -> Builder {
        self.force = force;
        self
    }

    /// Whether [`Builder::generate`] may keep a build script's module
    /// ([`Layout::Include`]) that was made from the same model text by this
    /// same build of the generator, without deriving (default: yes). The
    /// other layouts always derive.
    pub fn skip_unchanged(mut self, skip: bool) -> Builder {
        self.skip_unchanged = skip;
        self
    }

    /// Whether to print `cargo:rerun-if-changed` for each model file
    /// (default: when running inside a build script, i.e. when cargo has set
    /// `OUT_DIR` and `TARGET`).
    pub fn cargo_directives(mut self, on: bool) -> Builder {
        self.cargo_directives = Some(on);
        self
    }

    /// The `lagrangen-runtime` crate's folder that a whole crate
    /// ([`Layout::Crate`]) depends on by path (default:
    /// [`default_runtime_dir`]); its `Cargo.toml` names it relative to the
    /// crate.
    pub fn runtime(mut self, dir: impl AsRef<Path>) -> Builder {
        self.runtime = Some(dir.as_ref().to_path_buf());
        self
    }

    fn dir(&self) -> PathBuf {
        self.out_dir.clone().unwrap_or_default()
    }

    /// The folder of the crate sources (`out/src` for a whole crate).
    fn src_dir(&self) -> PathBuf {
        match self.layout {
            Layout::Crate { .. } => self.dir().join("src"),
            _ => self.dir(),
        }
    }

    fn module_path(&self, name: &str) -> PathBuf {
        self.src_dir().join("models").join(format!("{name}.rs"))
    }

    /// Reads every model file and checks that no two declare one name.
    fn sources(&self) -> Result<Vec<Source>, CodegenError> {
        let mut out: Vec<Source> = Vec::new();
        for path in &self.models {
            let text = lagrangen_derive::read_model_text(path)?;
            let name = Model::declared_name(&text, path);
            if let Some(n) = &name
                && let Some(first) = out.iter().find(|s| s.name.as_ref() == Some(n))
            {
                return Err(CodegenError::DuplicateName { name: n.clone(), first: first.path.clone(), second: path.clone() });
            }
            out.push(Source { path: path.clone(), text, name });
        }
        Ok(out)
    }

    /// Derives one model and generates its module.
    fn derive_one(&self, s: &Source) -> Result<(RootEntry, String), CodegenError> {
        let model = Model::from_str(&s.text, &s.path)?;
        let source = crate::derive_and_generate(&model, &self.regen)?.source;
        Ok((RootEntry { name: model.name.clone(), description: model.description.clone(), path: s.path.clone() }, source))
    }

    /// The support files of the layout (crate root, manifest).
    fn support_files(&self, entries: &[RootEntry]) -> Result<Vec<GeneratedFile>, CodegenError> {
        let src = self.src_dir();
        let file = |path: PathBuf, source: String| GeneratedFile { model: String::new(), path, source, derived: false };
        let mut out = Vec::new();
        match &self.layout {
            Layout::Include => out.push(file(src.join("mechanisms.rs"), mechanisms_rs(entries, &self.regen))),
            Layout::CrateSrc => out.push(file(src.join("lib.rs"), lib_rs(entries, &self.regen))),
            Layout::Crate { name } => {
                let runtime = self.runtime.clone().unwrap_or_else(default_runtime_dir);
                if !runtime.join("Cargo.toml").is_file() {
                    return Err(CodegenError::RuntimeNotFound { path: runtime });
                }
                let rel = relative_path(&self.dir(), &runtime).to_string_lossy().replace('\\', "/");
                out.push(file(self.dir().join("Cargo.toml"), cargo_toml(name, &rel, &self.regen)));
                out.push(file(src.join("lib.rs"), lib_rs(entries, &self.regen)));
            }
        }
        Ok(out)
    }

    /// Generates every model in memory, without writing: the model modules
    /// (in the order given) and the support files.
    pub fn build(&self) -> Result<Vec<GeneratedFile>, CodegenError> {
        self.assemble(false)
    }

    /// The model modules and the support files; with `skip`, a module that
    /// is up to date on disk is taken as it is, without deriving.
    fn assemble(&self, skip: bool) -> Result<Vec<GeneratedFile>, CodegenError> {
        let sources = self.sources()?;
        let skip = skip && self.written_by_this_build();
        let mut entries: Vec<RootEntry> = Vec::new();
        let mut files = Vec::new();
        for s in &sources {
            let (entry, source, derived) = match skip.then(|| self.up_to_date(s)).flatten() {
                Some((e, src)) => (e, src, false),
                None => {
                    let (e, src) = self.derive_one(s)?;
                    (e, src, true)
                }
            };
            if let Some(first) = entries.iter().find(|e| e.name == entry.name) {
                return Err(CodegenError::DuplicateName { name: entry.name.clone(), first: first.path.clone(), second: s.path.clone() });
            }
            files.push(GeneratedFile { model: entry.name.clone(), path: self.module_path(&entry.name), source, derived });
            entries.push(entry);
        }
        files.extend(self.support_files(&entries)?);
        Ok(files)
    }

    /// Whether the output is a build script's whose `mechanisms.rs` was
    /// written by this build of the generator.
    fn written_by_this_build(&self) -> bool {
        self.layout == Layout::Include
            && std::fs::read_to_string(self.src_dir().join("mechanisms.rs")).is_ok_and(|t| t.lines().any(|l| l == format!("// generator build {BUILD}")))
    }

    /// The model module that is already up to date on disk, by the first
    /// two lines of its header (same model text, path, version and
    /// command); `None` for a model that must be derived.
    fn up_to_date(&self, s: &Source) -> Option<(RootEntry, String)> {
        let name = s.name.as_ref()?;
        let existing = std::fs::read_to_string(self.module_path(name)).ok()?;
        if !existing.starts_with(&model_header_start(&s.path, &s.text, &self.regen)) {
            return None;
        }
        // The description for the crate root, read like the name (the file
        // is valid: it was derived into this very module).
        let table: toml::Table = s.text.parse().ok()?;
        let description = table.get("description").and_then(|v| v.as_str()).unwrap_or_default().to_string();
        Some((RootEntry { name: name.clone(), description, path: s.path.clone() }, existing))
    }

    /// Generates and writes every model. Before anything is written, it
    /// refuses (unless [`Builder::force`]) any target file that lagrangen
    /// did not write, and any two models with one name. Unchanged files are
    /// not rewritten; with [`Builder::skip_unchanged`] (the default), a
    /// build script's model whose module is up to date is not derived at all.
    pub fn generate(&self) -> Result<Report, CodegenError> {
        let directives = self.cargo_directives.unwrap_or_else(|| std::env::var_os("OUT_DIR").is_some() && std::env::var_os("TARGET").is_some());
        if directives {
            for m in &self.models {
                println!("cargo:rerun-if-changed={}", m.display());
            }
        }
        let files = self.assemble(self.skip_unchanged)?;
        // Nothing is written until every target is known to be ours.
        let mut report = Report::default();
        let mut write = Vec::new();
        for f in files {
            match std::fs::read_to_string(&f.path) {
                Ok(existing) if existing == f.source => {}
                Ok(existing) if !is_generated(&existing) && !self.force => {
                    if f.path.file_name().is_some_and(|n| n == "Cargo.toml") {
                        report.kept.push(f.path.clone());
                        report.files.push(f);
                        continue;
                    }
                    return Err(CodegenError::NotOurs { path: f.path });
                }
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    return Err(CodegenError::Io { path: f.path, source: e });
                }
                _ => write.push(f.path.clone()),
            }
            report.files.push(f);
        }
        for f in &report.files {
            if !write.contains(&f.path) {
                continue;
            }
            if let Some(dir) = f.path.parent() {
                std::fs::create_dir_all(dir).map_err(|e| CodegenError::Io { path: dir.to_path_buf(), source: e })?;
            }
            std::fs::write(&f.path, &f.source).map_err(|e| CodegenError::Io { path: f.path.clone(), source: e })?;
        }
        report.leftovers = self.leftovers(&report.files);
        Ok(report)
    }

    /// Generated files that no model produces any more: modules in
    /// `models/`, and the run-time file `_lagrangen.rs` that generators
    /// before `lagrangen-runtime` wrote.
    fn leftovers(&self, files: &[GeneratedFile]) -> Vec<PathBuf> {
        let src = self.src_dir();
        let mut candidates: Vec<PathBuf> = match std::fs::read_dir(src.join("models")) {
            Ok(rd) => rd.filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.extension().is_some_and(|x| x == "rs")).collect(),
            Err(_) => Vec::new(),
        };
        candidates.push(src.join("_lagrangen.rs"));
        let mut out: Vec<PathBuf> = candidates
            .into_iter()
            .filter(|p| !files.iter().any(|f| &f.path == p))
            .filter(|p| std::fs::read_to_string(p).is_ok_and(|t| is_generated(&t)))
            .collect();
        out.sort();
        out
    }

    /// Derives every model and compares with the files on disk, writing
    /// nothing: the files that are missing, differ, or are left over.
    pub fn check(&self) -> Result<Vec<StaleFile>, CodegenError> {
        let files = self.build()?;
        let mut stale = Vec::new();
        for f in &files {
            match std::fs::read_to_string(&f.path) {
                Ok(existing) if existing == f.source => {}
                Ok(existing) if f.path.file_name().is_some_and(|n| n == "Cargo.toml") && !is_generated(&existing) => {}
                Ok(existing) => stale.push(StaleFile { path: f.path.clone(), diff: short_diff(&existing, &f.source) }),
                Err(_) => stale.push(StaleFile { path: f.path.clone(), diff: "missing".into() }),
            }
        }
        for p in self.leftovers(&files) {
            stale.push(StaleFile { path: p, diff: "generated earlier, but no model produces it any more: delete it".into() });
        }
        Ok(stale)
    }
}

/// The first lines where `old` and `new` differ, as a few `-`/`+` lines.
pub fn short_diff(old: &str, new: &str) -> String {
    let (a, b): (Vec<&str>, Vec<&str>) = (old.lines().collect(), new.lines().collect());
    let first = a.iter().zip(&b).position(|(x, y)| x != y).unwrap_or(a.len().min(b.len()));
    let (mut ea, mut eb) = (a.len(), b.len());
    while ea > first && eb > first && a[ea - 1] == b[eb - 1] {
        ea -= 1;
        eb -= 1;
    }
    const SHOWN: usize = 6;
    let clip = |l: &str| if l.chars().count() > 160 { format!("{}…", l.chars().take(160).collect::<String>()) } else { l.to_string() };
    let mut s = format!("@@ line {} @@ ({} lines on disk, {} generated, differ)\n", first + 1, ea - first, eb - first);
    for l in a[first..ea].iter().take(SHOWN) {
        s.push_str(&format!("-{}\n", clip(l)));
    }
    if ea - first > SHOWN {
        s.push_str("-…\n");
    }
    for l in b[first..eb].iter().take(SHOWN) {
        s.push_str(&format!("+{}\n", clip(l)));
    }
    if eb - first > SHOWN {
        s.push_str("+…\n");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths_climb_to_the_common_folder() {
        let base = std::env::temp_dir().join(format!("lagrangen-rel-{}", std::process::id()));
        std::fs::create_dir_all(base.join("a/b")).unwrap();
        std::fs::create_dir_all(base.join("runtime")).unwrap();
        assert_eq!(relative_path(&base.join("a/b"), &base.join("runtime")), Path::new("../../runtime"));
        // A crate folder that does not exist yet.
        assert_eq!(relative_path(&base.join("new/crate"), &base.join("runtime")), Path::new("../../runtime"));
        assert_eq!(relative_path(&base, &base.join("runtime")), Path::new("runtime"));
        std::fs::remove_dir_all(&base).unwrap();
    }
}
