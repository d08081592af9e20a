//! # lagrangen-codegen
//!
//! Emits optimized, dependency-free Rust for derived equations of motion:
//! one module per model with `Params`, `rhs`, `jacobian_x`, `jacobian_u`,
//! `rhs_and_jacobians`, `mass_matrix`, `energy`, `equilibrium_<e>` and
//! `linearize_<e>`, the drawing (`SHAPES`, `DRAWING_LEN`, `drawing(q, p)`),
//! the `outputs` and `definitions` submodules, and `Model`,
//! which implements the `Mechanism` trait of the `lagrangen-runtime` crate
//! (every generated module depends on it, as prost's output depends on
//! `prost`). Code is built as tokens (proc-macro2 + quote) and printed
//! straight from the tokens: `items` prints the module skeleton, `print`
//! the function blocks.
//!
//! Use it from a `build.rs`, as prost-build is used:
//!
//! ```no_run
//! // build.rs
//! fn main() {
//!     let out = std::env::var("OUT_DIR").expect("cargo sets OUT_DIR for build scripts");
//!     if let Err(e) = lagrangen_codegen::Builder::new()
//!         .model("models/slider_crank.toml")
//!         .out_dir(out)
//!         .generate()
//!     {
//!         eprintln!("error: {e}");
//!         std::process::exit(1);
//!     }
//! }
//! ```
//!
//! and include the result once, where the modules should live:
//! `include!(concat!(env!("OUT_DIR"), "/mechanisms.rs"));` gives the modules
//! (`slider_crank::rhs`, `slider_crank::Model`, …); the crate depends on
//! `lagrangen-runtime`, whose `Mechanism` trait they implement. The
//! `Builder` prints `cargo:rerun-if-changed` for each model file, and when
//! the files in `OUT_DIR` were made from the same model text by the same
//! build of the generator, it does not derive again (and so does not start
//! symbolica).
// The example in the crate doc is a build.rs, whose `main` is the point.
#![allow(clippy::needless_doctest_main)]

mod builder;
mod cholesky;
pub mod controller;
pub mod dag;
mod docs;
mod drawing;
mod dynamics;
mod error;
mod function;
mod header;
mod items;
mod mechanism;
mod module;
mod print;
mod promise;
pub mod recursive;
mod schedule;
mod scopes;
mod state_space;

pub use builder::{Builder, GeneratedFile, Layout, Report, StaleFile, default_runtime_dir, short_diff};
pub use dynamics::{LOOP_SOLVE_MIN_NQ, SHARED_JACOBIAN_MIN_NQ};
pub use error::CodegenError;
pub use header::{Regenerate, is_generated};

use lagrangen_derive::{Derivation, Model};

/// The generator version written in every header.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The generator's build: a hash of the sources that decide what it emits
/// (`codegen/build.rs`), comments included. A cache key only: it is
/// written into a build script's `OUT_DIR/mechanisms.rs`, where it tells
/// the [`Builder`] whether the modules there came from this very build of
/// the generator, and never into a file that is committed, so that a
/// change of the generator's source that leaves its output alone changes
/// no generated file.
pub const BUILD_ID: &str = env!("LAGRANGEN_GENERATOR_BUILD");

/// The generated Rust source of one derivation's module, formatted, with a
/// header that says to regenerate it with `lagrangen gen`.
pub fn generate_source(d: &Derivation) -> Result<String, CodegenError> {
    generate_module(d, &Regenerate::Command("lagrangen gen".into()))
}

/// How file → code uses the machine. Both strategies give the same
/// derivation and the same bytes (tested for every model file).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Strategy {
    /// The straight line: derive ([`lagrangen_derive::derive`]), then build
    /// and print every section of the module in turn on the calling
    /// thread (`module::module_lines`).
    Sequential,
    /// The same on two threads (`schedule`): the sections are printed
    /// beside the linearization, which runs on the symbolica thread, and
    /// then on the caller's and a helper thread.
    #[default]
    Parallel,
}

/// The generated Rust source of one derivation's module (the file
/// `models/<name>.rs`, included by the crate root), formatted, by the
/// parallel strategy.
pub fn generate_module(d: &Derivation, regen: &Regenerate) -> Result<String, CodegenError> {
    generate_module_with(d, regen, Strategy::Parallel)
}

/// [`generate_module`] by the given strategy.
pub fn generate_module_with(d: &Derivation, regen: &Regenerate, strategy: Strategy) -> Result<String, CodegenError> {
    let lines = match strategy {
        Strategy::Sequential => module::module_lines(d),
        Strategy::Parallel => schedule::module_lines(d),
    };
    module_source(d, regen, lines)
}

/// A model derived and its module generated, by [`derive_and_generate`].
#[derive(Debug, Clone)]
pub struct DerivedModule {
    pub derivation: Derivation,
    /// The module's source, as [`generate_module`] gives it.
    pub source: String,
    /// The wall time of generating it, s: beside the linearization, and
    /// after the derivation.
    pub emit_seconds: f64,
}

/// Derives `model` and generates its module, the file → code path of
/// `lagrangen gen`, the `Builder` and `lagrangen bench`, by the parallel
/// strategy: the module's sections (all but the linearizations') are
/// generated while the symbolica thread computes the linearizations, on
/// the thread that would otherwise wait for it
/// ([`lagrangen_derive::derive_beside`], `schedule::Partial`).
pub fn derive_and_generate(model: &Model, regen: &Regenerate) -> Result<DerivedModule, CodegenError> {
    derive_and_generate_with(model, regen, Strategy::Parallel)
}

/// [`derive_and_generate`] by the given strategy: the same derivation and
/// the same text either way.
pub fn derive_and_generate_with(model: &Model, regen: &Regenerate, strategy: Strategy) -> Result<DerivedModule, CodegenError> {
    refuse_constrained(model)?;
    match strategy {
        Strategy::Sequential => {
            let derivation = lagrangen_derive::derive(model)?;
            let t = std::time::Instant::now();
            let source = module_source(&derivation, regen, module::module_lines(&derivation))?;
            Ok(DerivedModule { derivation, source, emit_seconds: t.elapsed().as_secs_f64() })
        }
        Strategy::Parallel => {
            let (derivation, partial) = lagrangen_derive::derive_beside(model, |d, linearized| schedule::Partial::new(d, &|| linearized.wait()))?;
            let before = partial.busy_seconds();
            let t = std::time::Instant::now();
            let lines = partial.finish(&derivation);
            let source = module_source(&derivation, regen, lines)?;
            Ok(DerivedModule { derivation, source, emit_seconds: before + t.elapsed().as_secs_f64() })
        }
    }
}

/// Generated code for closed chains (`[[constraint]]`) is not written
/// yet: such a model is refused, with the file and the key named; the
/// run-time model (`lagrangen-interp`) runs it.
fn refuse_constrained(model: &Model) -> Result<(), CodegenError> {
    let Some(c) = model.constraints.first() else { return Ok(()) };
    Err(CodegenError::Model(lagrangen_derive::ModelError::new(
        lagrangen_derive::ErrorKind::Unsupported,
        &model.file,
        &c.src.key,
        Some(&c.src.text),
        "code generation for models with [[constraint]]s (closed chains) is not supported yet; simulate them with the run-time model (`lagrangen simulate`)",
    )))
}

/// The source of one derivation's module from its lines.
fn module_source(d: &Derivation, regen: &Regenerate, lines: Vec<String>) -> Result<String, CodegenError> {
    refuse_constrained(&d.model)?;
    let mut source = header::model_header(&d.model.file, &d.model.source, &d.model.name, &d.model.description, regen)?;
    source.reserve(lines.iter().map(|l| l.len() + 1).sum());
    for l in &lines {
        source.push_str(l);
        source.push('\n');
    }
    Ok(source)
}

/// The text of one derivation's module (without the header) printed from
/// its whole token stream at once, on one thread: what either strategy
/// prints section by section must equal it, byte for byte.
#[doc(hidden)]
pub fn module_text_one_thread(d: &Derivation) -> String {
    let (tokens, blocks) = module::module_tokens(d);
    items::file_lines(tokens, &blocks).iter().map(|l| format!("{l}\n")).collect()
}

/// The tokens of one derivation's module, the function blocks in place:
/// what [`generate_module`] prints, for tests that parse both and compare.
#[doc(hidden)]
pub fn module_token_stream(d: &Derivation) -> proc_macro2::TokenStream {
    fn splice(ts: proc_macro2::TokenStream, blocks: &[proc_macro2::TokenStream]) -> proc_macro2::TokenStream {
        use proc_macro2::{Group, TokenTree};
        ts.into_iter()
            .flat_map(|t| -> Vec<TokenTree> {
                if let Some(k) = items::block_index(&t) {
                    return blocks[k].clone().into_iter().collect();
                }
                match t {
                    TokenTree::Group(g) => {
                        let mut n = Group::new(g.delimiter(), splice(g.stream(), blocks));
                        n.set_span(g.span());
                        vec![TokenTree::Group(n)]
                    }
                    other => vec![other],
                }
            })
            .collect()
    }
    let (tokens, blocks) = module::module_tokens(d);
    splice(tokens, &blocks)
}

