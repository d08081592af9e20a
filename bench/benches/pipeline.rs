//! `cargo bench -p lagrangen-bench`: the pipeline from mechanism file to
//! code for slider_crank, prbm and the N-link pendulum (N = 1, 2, 4, 8, 12,
//! 16, 20), the closed loop, and (with `LAGRANGEN_BENCH_BUILD=1`) the rustc
//! build times and call costs of the generated modules. `lagrangen bench`
//! runs the same measurements with options and writes JSON.

use std::path::Path;

use lagrangen_bench as b;

/// As in the `lagrangen` binary (src/main.rs).
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    // cargo passes `--bench` (and filters); none are used.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("workspace root").to_path_buf();
    let scratch = root.join("target").join("lagrangen-bench");
    let cases = b::cases(&root.join("models"), &[1, 2, 4, 8, 12, 16, 20], &scratch.join("models")).expect("bench models");
    let mut results = Vec::new();
    for c in &cases {
        eprintln!("pipeline: {}", c.name);
        results.push(b::pipeline_stats(c, 5).expect("pipeline"));
    }
    println!("{}", b::report::pipeline_table(&results));
    println!("{}", b::report::loop_table(&b::closed_loop(5).expect("closed loop")));
    if std::env::var_os("LAGRANGEN_BENCH_BUILD").is_some() {
        let mut builds = Vec::new();
        for r in &results {
            eprintln!("build: {}", r.case.name);
            builds.push(b::build_and_call(&r.case.name, &r.source, &scratch.join("crates"), 1, 15).expect("build"));
        }
        println!("{}", b::report::build_table(&builds));
    } else {
        println!("(set LAGRANGEN_BENCH_BUILD=1 for rustc build times and ns per call, or run `lagrangen bench`)");
    }
}
