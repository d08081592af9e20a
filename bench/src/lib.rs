//! # lagrangen-bench
//!
//! What `lagrangen bench` and `cargo bench -p lagrangen-bench` measure:
//!
//! * [`pipeline`]: the time from a mechanism file to formatted generated
//!   code, split into parse, derive, simplify, checks, linearize and emit
//!   (token building and formatting), with the size of the generated code;
//! * [`build_and_call`]: the rustc build time of a generated module (debug
//!   and release) in a scratch crate that depends on lagrangen-runtime alone, and ns per call
//!   of its `rhs`, `jacobian_x` and `rhs_and_jacobians`, timed in that crate;
//! * [`closed_loop`]: the paper's nonlinear closed loop (Fig. 6) over 10 s at
//!   its tolerance (rtol 1e-9, atol 1e-12): wall time and RHS evaluations.
//!
//! Every figure is the min / median / max over repeated runs ([`Stats`]);
//! wall times on a shared machine are noisy, so compare ratios of figures
//! measured in one run. Symbolica runs on its one symbolica thread throughout.

/// Why a benchmark could not run: a model that does not derive, a scratch
/// crate that does not build, a harness whose output cannot be read.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct BenchError(pub String);

impl From<String> for BenchError {
    fn from(m: String) -> BenchError {
        BenchError(m)
    }
}

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use lagrangen_derive::Model;
use lagrangen_derive::model::pendulum;

pub mod report;

/// Min, median and max of repeated measurements.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stats {
    pub min: f64,
    pub median: f64,
    pub max: f64,
    pub runs: usize,
}

impl Stats {
    /// The statistics of `v` (NaN for an empty slice).
    pub fn of(v: &[f64]) -> Stats {
        let mut s: Vec<f64> = v.to_vec();
        s.sort_by(f64::total_cmp);
        let n = s.len();
        if n == 0 {
            return Stats { min: f64::NAN, median: f64::NAN, max: f64::NAN, runs: 0 };
        }
        let median = if n % 2 == 1 { s[n / 2] } else { 0.5 * (s[n / 2 - 1] + s[n / 2]) };
        Stats { min: s[0], median, max: s[n - 1], runs: n }
    }

    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({ "min": self.min, "median": self.median, "max": self.max, "runs": self.runs })
    }
}

/// A model to benchmark: a name and its mechanism file.
#[derive(Debug, Clone)]
pub struct Case {
    pub name: String,
    pub path: PathBuf,
    /// Generalized coordinates.
    pub nq: usize,
}

/// The cases of the issue: `models/slider_crank.toml`, `models/prbm.toml`
/// and the N-link pendulum for each N in `links`, whose files are written
/// (by [`pendulum::n_link_pendulum`]) into `scratch`.
pub fn cases(models_dir: &Path, links: &[usize], scratch: &Path) -> Result<Vec<Case>, BenchError> {
    let mut out = Vec::new();
    for name in ["slider_crank", "prbm"] {
        out.push(Case { name: name.into(), path: models_dir.join(format!("{name}.toml")), nq: 1 });
    }
    std::fs::create_dir_all(scratch).map_err(|e| format!("{}: {e}", scratch.display()))?;
    for &n in links {
        let text = pendulum::n_link_pendulum(n, false).map_err(|e| BenchError(e.to_string()))?;
        let path = scratch.join(format!("pendulum_{n}.toml"));
        std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))?;
        out.push(Case { name: format!("pendulum_{n}"), path, nq: n });
    }
    Ok(out)
}

/// Wall time of each phase of one run from file to code, s.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Phases {
    /// Reading and validating the mechanism file (units, names, expressions).
    pub parse: f64,
    /// The part of derive + simplify up to M, h and Q.
    pub equations: f64,
    /// Body Jacobians, M, h, Q and their partial derivatives.
    pub derive: f64,
    /// Expansion and rewriting of every derived expression.
    pub simplify: f64,
    /// Units and real-domain checks (with the positive definiteness of M).
    pub checks: f64,
    /// Linearization at the model's equilibria.
    pub linearize: f64,
    /// Code generation: CSE, tokens, formatting, header; it starts beside
    /// the linearization, so the phases add up to more than `total`.
    pub emit: f64,
    /// All of the above, measured around the whole run.
    pub total: f64,
}

/// Operation counts of one generated function, read from its doc comment.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct FnOps {
    pub name: String,
    pub adds: usize,
    pub muls: usize,
    pub divs: usize,
    pub sqrts: usize,
    pub trig: usize,
}

impl FnOps {
    pub fn total(&self) -> usize {
        self.adds + self.muls + self.divs + self.sqrts + self.trig
    }
}

/// The size of a generated module.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CodeSize {
    pub lines: usize,
    pub bytes: usize,
    /// Every public function with an operation count, in file order.
    pub functions: Vec<FnOps>,
}

impl CodeSize {
    /// Counts lines and reads the `Operation count:` line that codegen puts
    /// in the doc comment of each function.
    pub fn of(source: &str) -> CodeSize {
        let mut functions = Vec::new();
        let mut pending: Option<FnOps> = None;
        for line in source.lines() {
            let t = line.trim_start();
            if let Some(i) = t.find("Operation count: ") {
                let nums: Vec<usize> =
                    t[i..].split(|c: char| !c.is_ascii_digit()).filter(|s| !s.is_empty()).filter_map(|s| s.parse().ok()).collect();
                if nums.len() >= 5 {
                    pending = Some(FnOps { name: String::new(), adds: nums[0], muls: nums[1], divs: nums[2], sqrts: nums[3], trig: nums[4] });
                }
            } else if let Some(rest) = t.strip_prefix("pub fn ")
                && let Some(mut f) = pending.take()
            {
                f.name = rest.split(['(', '<']).next().unwrap_or("").to_string();
                functions.push(f);
            }
        }
        CodeSize { lines: source.lines().count(), bytes: source.len(), functions }
    }

    pub fn ops(&self, name: &str) -> Option<&FnOps> {
        self.functions.iter().find(|f| f.name == name)
    }
}

/// One run of the pipeline on `path`: the phases and the generated source.
pub fn pipeline(path: &Path) -> Result<(Phases, String), BenchError> {
    let t0 = Instant::now();
    let model = Model::load(path).map_err(|e| e.to_string())?;
    let parse = t0.elapsed().as_secs_f64();
    let regen = lagrangen_codegen::Regenerate::Command("lagrangen gen".into());
    let g = lagrangen_codegen::derive_and_generate(&model, &regen).map_err(|e| e.to_string())?;
    let (source, emit) = (g.source, g.emit_seconds);
    let total = t0.elapsed().as_secs_f64();
    let t = g.derivation.timings;
    Ok((
        Phases { parse, equations: t.equations, derive: t.derive, simplify: t.simplify, checks: t.checks, linearize: t.linearize, emit, total },
        source,
    ))
}

/// The pipeline's figures for one case over repeated runs.
#[derive(Debug, Clone)]
pub struct PipelineResult {
    pub case: Case,
    pub parse: Stats,
    pub equations: Stats,
    pub derive: Stats,
    pub simplify: Stats,
    pub checks: Stats,
    pub linearize: Stats,
    pub emit: Stats,
    pub total: Stats,
    pub size: CodeSize,
    /// The generated source (identical in every run).
    pub source: String,
}

/// [`pipeline`] `repeat` times (after one warm-up run, which also checks
/// that the output is deterministic).
pub fn pipeline_stats(case: &Case, repeat: usize) -> Result<PipelineResult, BenchError> {
    let (_, source) = pipeline(&case.path)?;
    let mut runs = Vec::new();
    for _ in 0..repeat.max(1) {
        let (p, s) = pipeline(&case.path)?;
        if s != source {
            return Err(BenchError(format!("{}: two runs generated different code", case.name)));
        }
        runs.push(p);
    }
    let st = |f: fn(&Phases) -> f64| Stats::of(&runs.iter().map(f).collect::<Vec<_>>());
    Ok(PipelineResult {
        case: case.clone(),
        parse: st(|p| p.parse),
        equations: st(|p| p.equations),
        derive: st(|p| p.derive),
        simplify: st(|p| p.simplify),
        checks: st(|p| p.checks),
        linearize: st(|p| p.linearize),
        emit: st(|p| p.emit),
        total: st(|p| p.total),
        size: CodeSize::of(&source),
        source,
    })
}

/// ns per call of the generated functions, over 256 random states.
#[derive(Debug, Clone)]
pub struct CallTimes {
    pub rhs: Stats,
    pub jacobian_x: Stats,
    pub rhs_and_jacobians: Stats,
    /// `mass_matrix(q)`.
    pub mass_matrix: Stats,
}

/// rustc build times and call costs of one generated module.
#[derive(Debug, Clone)]
pub struct BuildResult {
    pub name: String,
    /// `cargo build --lib` of the scratch crate (the module and the math shim), s.
    pub debug_build: Stats,
    /// `cargo build --release --lib`, s.
    pub release_build: Stats,
    /// ns per call, release build, portable (no `target-cpu`).
    pub portable: CallTimes,
    /// ns per call, release build with `-C target-cpu=x86-64-v3`; `None`
    /// on a CPU without those instructions.
    pub v3: Option<CallTimes>,
    /// A state, an input and the release build's `rhs` there, for checking.
    pub sample: (Vec<f64>, Vec<f64>, Vec<f64>),
    /// `jacobian_x` and `jacobian_u` at that state, row-major.
    pub sample_jacobians: (Vec<f64>, Vec<f64>),
}

const HARNESS: &str = r#"//! Times the generated functions (written by lagrangen-bench).
use std::hint::black_box;
use std::time::Instant;
use scratch::model as g;


fn measure<R>(xs: &[([f64; g::NX], [f64; g::NU])], samples: usize, mut f: impl FnMut(&[f64; g::NX], &[f64; g::NU]) -> R) -> Vec<f64> {
    let mut reps = 1usize;
    loop {
        let t = Instant::now();
        for _ in 0..reps { for (x, u) in xs { black_box(f(black_box(x), black_box(u))); } }
        if t.elapsed().as_secs_f64() > 2e-3 || reps > 1 << 20 { break; }
        reps *= 2;
    }
    (0..samples).map(|_| {
        let t = Instant::now();
        for _ in 0..reps { for (x, u) in xs { black_box(f(black_box(x), black_box(u))); } }
        t.elapsed().as_secs_f64() * 1e9 / (reps * xs.len()) as f64
    }).collect()
}

fn main() {
    let samples: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(15);
    let p = g::Params::default();
    let mut s = lagrangen_runtime::rng::SplitMix64::new(0x5eed);
    let xs: Vec<([f64; g::NX], [f64; g::NU])> = (0..256).map(|_| {
        let mut x = [0.0; g::NX];
        for (i, v) in x.iter_mut().enumerate() {
            *v = if i < g::NQ { s.uniform(-1.0, 1.0) } else { s.uniform(-2.0, 2.0) };
        }
        let mut u = [0.0; g::NU];
        for v in u.iter_mut() { *v = s.uniform(-0.1, 0.1); }
        (x, u)
    }).collect();
    // One evaluation for checking: the state, the input and rhs there.
    let show = |v: &[f64]| v.iter().map(|x| format!("{x:e}")).collect::<Vec<_>>().join(" ");
    println!("x {}", show(&xs[0].0));
    println!("u {}", show(&xs[0].1));
    println!("f {}", show(&g::rhs(&xs[0].0, &xs[0].1, &p)));
    println!("jx {}", show(g::jacobian_x(&xs[0].0, &xs[0].1, &p).as_flattened()));
    println!("ju {}", show(g::jacobian_u(&xs[0].0, &xs[0].1, &p).as_flattened()));
    for (name, v) in [
        ("rhs", measure(&xs, samples, |x, u| g::rhs(x, u, &p))),
        ("jacobian_x", measure(&xs, samples, |x, u| g::jacobian_x(x, u, &p))),
        ("rhs_and_jacobians", measure(&xs, samples, |x, u| g::rhs_and_jacobians(x, u, &p))),
        ("mass_matrix", measure(&xs, samples, |x, _| g::mass_matrix(x.first_chunk().expect("NQ ≤ NX"), &p))),
    ] {
        let v: Vec<String> = v.iter().map(|x| format!("{x:.3}")).collect();
        println!("{name} {}", v.join(" "));
    }
}
"#;

fn run_timed(cmd: &mut Command, what: &str) -> Result<f64, String> {
    let t = Instant::now();
    let out = cmd.output().map_err(|e| format!("{what}: {e}"))?;
    let secs = t.elapsed().as_secs_f64();
    if !out.status.success() {
        return Err(format!("{what} failed: {}", String::from_utf8_lossy(&out.stderr)));
    }
    Ok(secs)
}

/// Writes `source` (a generated module) into a scratch crate under `dir`,
/// builds it `repeat` times in debug and in release from a clean target
/// folder (`cargo build --lib --offline`; the only dependency is lagrangen-runtime, by path), then times its
/// functions with `samples` samples.
pub fn build_and_call(name: &str, source: &str, dir: &Path, repeat: usize, samples: usize) -> Result<BuildResult, BenchError> {
    // Absolute: cargo runs in the crate's folder, and CARGO_TARGET_DIR and
    // the harness path must not be read relative to two different folders.
    let dir = std::path::absolute(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let root = dir.join(name);
    let src = root.join("src");
    std::fs::create_dir_all(&src).map_err(|e| format!("{}: {e}", src.display()))?;
    let write = |p: PathBuf, s: &str| std::fs::write(&p, s).map_err(|e| format!("{}: {e}", p.display()));
    // The generated module depends on lagrangen-runtime, by path (it has
    // no dependencies of its own, so `--offline` builds it).
    let runtime = lagrangen_codegen::default_runtime_dir();
    let runtime = runtime.canonicalize().map_err(|e| format!("{}: {e}", runtime.display()))?;
    let runtime = runtime.to_string_lossy().replace('\\', "/");
    write(
        root.join("Cargo.toml"),
        &format!("[package]\nname = \"scratch\"\nversion = \"0.0.0\"\nedition = \"2024\"\npublish = false\n\n[workspace]\n\n[dependencies]\nlagrangen-runtime = {{ path = \"{runtime}\" }}\n\n[profile.release]\ncodegen-units = 16\n"),
    )?;
    // The generated module (`model`), as a generated crate root includes it.
    write(src.join("lib.rs"), "pub mod model {\n    include!(\"model.rs\");\n}\n")?;
    write(src.join("model.rs"), source)?;
    write(src.join("main.rs"), HARNESS)?;
    let target = root.join("target");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let build = |release: bool| -> Result<f64, String> {
        let _ = std::fs::remove_dir_all(&target);
        let mut c = Command::new(&cargo);
        c.args(["build", "--lib", "--offline", "--quiet"]).current_dir(&root).env("CARGO_TARGET_DIR", &target);
        c.env_remove("RUSTFLAGS").env_remove("CARGO_ENCODED_RUSTFLAGS");
        if release {
            c.arg("--release");
        }
        run_timed(&mut c, &format!("building {name} ({})", if release { "release" } else { "debug" }))
    };
    let mut debug = Vec::new();
    let mut release = Vec::new();
    for _ in 0..repeat.max(1) {
        debug.push(build(false)?);
        release.push(build(true)?);
    }
    // The harness, portable (no target-cpu, as a user's default build)
    // and, where the CPU has them, with x86-64-v3's instructions (AVX2,
    // FMA), the peers' other build.
    let run_harness = |v3: bool| -> Result<String, String> {
        let target = if v3 { root.join("target-v3") } else { target.clone() };
        let mut c = Command::new(&cargo);
        c.args(["build", "--release", "--offline", "--quiet", "--bin", "scratch"]).current_dir(&root).env("CARGO_TARGET_DIR", &target);
        c.env_remove("CARGO_ENCODED_RUSTFLAGS");
        if v3 {
            c.env("RUSTFLAGS", "-C target-cpu=x86-64-v3");
        } else {
            c.env_remove("RUSTFLAGS");
        }
        run_timed(&mut c, &format!("building the {name} harness"))?;
        let exe = target.join("release").join("scratch");
        let out = Command::new(&exe).arg(samples.to_string()).output().map_err(|e| format!("{}: {e}", exe.display()))?;
        if !out.status.success() {
            return Err(format!("{} failed: {}", exe.display(), String::from_utf8_lossy(&out.stderr)));
        }
        Ok(String::from_utf8_lossy(&out.stdout).into_owned())
    };
    let text = run_harness(false)?;
    let v3_text = if has_x86_64_v3() { Some(run_harness(true)?) } else { None };
    let line = |text: &str, f: &str| -> Result<Stats, String> {
        let l = text.lines().find(|l| l.split_whitespace().next() == Some(f)).ok_or_else(|| format!("{name}: no timing of {f}"))?;
        Ok(Stats::of(&l.split_whitespace().skip(1).filter_map(|s| s.parse().ok()).collect::<Vec<f64>>()))
    };
    let floats = |f: &str| -> Result<Vec<f64>, String> {
        let l = text.lines().find(|l| l.split_whitespace().next() == Some(f)).ok_or_else(|| format!("{name}: no `{f}` line"))?;
        l.split_whitespace().skip(1).map(|s| s.parse::<f64>().map_err(|e| format!("{name}: {s}: {e}"))).collect()
    };
    let calls = |text: &str| -> Result<CallTimes, String> {
        Ok(CallTimes {
            rhs: line(text, "rhs")?,
            jacobian_x: line(text, "jacobian_x")?,
            rhs_and_jacobians: line(text, "rhs_and_jacobians")?,
            mass_matrix: line(text, "mass_matrix")?,
        })
    };
    Ok(BuildResult {
        sample: (floats("x")?, floats("u")?, floats("f")?),
        sample_jacobians: (floats("jx")?, floats("ju")?),
        name: name.to_string(),
        debug_build: Stats::of(&debug),
        release_build: Stats::of(&release),
        portable: calls(&text)?,
        v3: v3_text.as_deref().map(calls).transpose()?,
    })
}

/// Whether this CPU runs x86-64-v3 code (AVX2 and FMA, among others).
fn has_x86_64_v3() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") && std::arch::is_x86_feature_detected!("bmi2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// One 10 s run of the paper's nonlinear closed loop.
#[derive(Debug, Clone)]
pub struct LoopResult {
    pub method: String,
    pub wall: Stats,
    pub rhs_evaluations: usize,
    pub jacobian_evaluations: usize,
    pub steps: usize,
}

/// The nonlinear closed loop of Fig. 6 (LQR gains designed on the derived
/// A, U as the paper's angular acceleration, no air force) over 10 s at
/// rtol 1e-9 / atol 1e-12, with Radau IIA and DOPRI5, `repeat` times each.
pub fn closed_loop(repeat: usize) -> Result<Vec<LoopResult>, BenchError> {
    use lagrangen_paper::{control, sim};
    let engine = lagrangen_generated::slider_crank::Model;
    let nominal = lagrangen_generated::slider_crank::Params::default();
    let design = control::design(&engine, &nominal).map_err(|e| format!("LQR design: {e:?}"))?;
    let lp = sim::Loop::closed(&engine, sim::Plant::Nonlinear { plant: nominal }, design.k, sim::UMode::Acceleration, sim::GasMode::Off, nominal);
    let mut out = Vec::new();
    for m in [sim::Method::Radau5, sim::Method::Dopri5] {
        let spec = sim::RunSpec::new("bench", lp.clone(), [0.0, 0.0], 10.0, m, 0.01);
        let mut walls = Vec::new();
        let mut last = None;
        for _ in 0..repeat.max(1) {
            let r = sim::simulate(&engine, &spec).map_err(|e| format!("{e:?}"))?;
            walls.push(r.wall.as_secs_f64());
            last = Some(r);
        }
        let r = last.expect("at least one run");
        out.push(LoopResult {
            method: m.name().to_string(),
            wall: Stats::of(&walls),
            rhs_evaluations: r.stats.rhs_evals,
            jacobian_evaluations: r.stats.jacobian_evals,
            steps: r.stats.accepted_steps + r.stats.rejected_steps,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_of_odd_and_even_counts() {
        let s = Stats::of(&[3.0, 1.0, 2.0]);
        assert_eq!((s.min, s.median, s.max, s.runs), (1.0, 2.0, 3.0, 3));
        let s = Stats::of(&[4.0, 1.0, 2.0, 3.0]);
        assert_eq!(s.median, 2.5);
        assert!(Stats::of(&[]).median.is_nan());
    }

    #[test]
    fn code_size_reads_operation_counts() {
        let src = "/// Doc.\n///\n/// Operation count: 3 adds/subs, 4 muls, 1 divs, 0 sqrts, 2 trig/transcendental calls.\npub fn rhs(x: &[f64; 2]) -> f64 {\n    0.0\n}\npub fn other() {}\n";
        let c = CodeSize::of(src);
        assert_eq!(c.lines, 7);
        assert_eq!(c.functions, vec![FnOps { name: "rhs".into(), adds: 3, muls: 4, divs: 1, sqrts: 0, trig: 2 }]);
        assert_eq!(c.ops("rhs").unwrap().total(), 10);
    }
}
