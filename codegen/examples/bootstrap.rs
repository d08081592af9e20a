//! Regenerates `generated/src/` exactly as `lagrangen gen` does (same
//! files, same headers), without building the `lagrangen` CLI, which links
//! the generated crate: when a change to the generator leaves the committed
//! code unable to compile, this is how it is regenerated.
//!
//! ```sh
//! cargo run -p lagrangen-codegen --example bootstrap   # from the workspace root
//! ```

fn main() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    if let Err(e) = std::env::set_current_dir(&root) {
        eprintln!("error: {}: {e}", root.display());
        std::process::exit(1);
    }
    let report = lagrangen_codegen::Builder::new()
        .models_in("models")
        .and_then(|b| {
            b.layout(lagrangen_codegen::Layout::CrateSrc)
                .out_dir("generated/src")
                .command("lagrangen gen --models models --out generated/src")
                .skip_unchanged(false)
                .cargo_directives(false)
                .generate()
        });
    match report {
        Ok(r) => {
            for f in &r.files {
                eprintln!("generated {}", f.path.display());
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
