//! Generates the slider-crank module into OUT_DIR at build time, the way a
//! user's crate would with its own mechanism file. This is the README's
//! snippet, as written; the `Builder` prints `cargo:rerun-if-changed` for
//! the model itself and derives only when the model or the generator
//! changed.

fn main() {
    let out = std::env::var("OUT_DIR").expect("cargo sets OUT_DIR for build scripts");
    if let Err(e) = lagrangen_codegen::Builder::new()
        .model("../../models/slider_crank.toml")
        .out_dir(out)
        .generate()
    {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
