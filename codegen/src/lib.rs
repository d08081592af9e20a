//! # lagrangen-codegen
//!
//! Emits optimized, dependency-free Rust for derived equations of motion:
//! one module per model with `Params`, `rhs`, `jacobian_x`, `jacobian_u`,
//! `rhs_and_jacobians`, `mass_matrix`, `energy`, `equilibrium_<e>` and
//! `linearize_<e>`, the `outputs` and `definitions` submodules, and `Model`,
//! which implements the `Mechanism` trait of the `lagrangen-runtime` crate
//! (every generated module depends on it, as prost's output depends on
//! `prost`). Code is built as tokens (proc-macro2 + quote) and printed
//! straight from the tokens: `items` prints the module skeleton, `print`
//! the function bodies.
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

mod body;
mod builder;
mod chunk;
pub mod dag;
mod dynamics;
mod error;
mod handoff;
mod header;
mod items;
mod mechanism;
mod module;
mod print;
pub mod recursive;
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

/// The generated Rust source of one derivation's module (the file
/// `models/<name>.rs`, included by the crate root), formatted.
pub fn generate_module(d: &Derivation, regen: &Regenerate) -> Result<String, CodegenError> {
    module_source(d, regen, module::module_lines(d))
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

/// Derives `model` ([`lagrangen_derive::derive`]) and generates its module
/// ([`generate_module`]): the same derivation and text, but the module's
/// sections (all but the linearizations') are generated while the
/// symbolic engine computes the linearizations, on the threads that would
/// otherwise wait for it ([`lagrangen_derive::derive_beside`]), until it is
/// done. The file → code path of `lagrangen gen` and `lagrangen bench`.
pub fn derive_and_generate(model: &Model, regen: &Regenerate) -> Result<DerivedModule, CodegenError> {
    let (derivation, (partial, before)) = lagrangen_derive::derive_beside(model, |d, linearized| {
        let t = std::time::Instant::now();
        (module::Partial::new(d, linearized), t.elapsed().as_secs_f64())
    })?;
    let t = std::time::Instant::now();
    let lines = partial.finish(&derivation);
    let source = module_source(&derivation, regen, lines)?;
    Ok(DerivedModule { derivation, source, emit_seconds: before + t.elapsed().as_secs_f64() })
}

/// The source of one derivation's module from its lines.
fn module_source(d: &Derivation, regen: &Regenerate, lines: Vec<String>) -> Result<String, CodegenError> {
    let mut source = header::model_header(&d.model.file, &d.model.source, &d.model.name, &d.model.description, regen)?;
    source.reserve(lines.iter().map(|l| l.len() + 1).sum());
    for l in &lines {
        source.push_str(l);
        source.push('\n');
    }
    Ok(source)
}

/// The text of one derivation's module (without the header) printed from
/// its whole token stream at once, on one thread: what [`generate_module`]
/// prints section by section on two threads must equal it, byte for byte.
#[doc(hidden)]
pub fn module_text_one_thread(d: &Derivation) -> String {
    let (tokens, bodies) = module::module_tokens(d);
    items::file_lines(tokens, &bodies).iter().map(|l| format!("{l}\n")).collect()
}

/// The tokens of one derivation's module, the function bodies in place:
/// what [`generate_module`] prints, for tests that parse both and compare.
#[doc(hidden)]
pub fn module_token_stream(d: &Derivation) -> proc_macro2::TokenStream {
    fn splice(ts: proc_macro2::TokenStream, bodies: &[proc_macro2::TokenStream]) -> proc_macro2::TokenStream {
        use proc_macro2::{Group, TokenTree};
        ts.into_iter()
            .flat_map(|t| -> Vec<TokenTree> {
                if let Some(k) = items::body_index(&t) {
                    return bodies[k].clone().into_iter().collect();
                }
                match t {
                    TokenTree::Group(g) => {
                        let mut n = Group::new(g.delimiter(), splice(g.stream(), bodies));
                        n.set_span(g.span());
                        vec![TokenTree::Group(n)]
                    }
                    other => vec![other],
                }
            })
            .collect()
    }
    let (tokens, bodies) = module::module_tokens(d);
    splice(tokens, &bodies)
}

