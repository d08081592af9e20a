//! The `lagrangen` command line.
//!
//! Machine-readable output (JSON, generated code) goes to files named by
//! `-o`/`--out`, never to stdout: symbolica prints its licence notice on
//! stdout at first use.


/// The CLI's errors: any library error or a message, printed by `main`
/// as `error: …`.
pub(crate) type Error = Box<dyn std::error::Error>;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

mod child;
mod controller;
mod flags;
mod fmu;
mod lqr;
mod out_dir;
mod paper;
mod zip;

/// mimalloc: the pipeline allocates many small expression nodes and token
/// trees, and glibc's malloc cost about a quarter of its instructions.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// The built-in default model: the rigid slider-crank of the paper.
const DEFAULT_MODEL: &str = include_str!("../models/slider_crank.toml");

#[derive(Parser)]
#[command(name = "lagrangen", version, about = "From a planar mechanism file to its equations of motion and fast, verified Rust code")]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Clone, Copy, ValueEnum)]
enum SimMethod {
    Radau,
    Dopri5,
    Dop853,
}

#[derive(Clone, Copy, ValueEnum)]
enum Format {
    Text,
    Latex,
    Json,
}

#[derive(Subcommand)]
enum Command {
    /// Reproduce the whole paper on the built-in slider-crank model: LQR design,
    /// Figs. 4–6, the error study, the stiffness comparison, the parametric
    /// sweep, CSV files, figures and report.md/report.html (the default command).
    Paper {
        /// The output folder.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Another slider-crank mechanism file: one coordinate, the inputs
        /// tau_u and f_g, the equilibrium p at -pi/2 (default: the built-in
        /// models/slider_crank.toml, on its generated code).
        #[arg(long)]
        model: Option<PathBuf>,
        /// Set a parameter, e.g. `--set l2=0.05` (SI units, checked by the
        /// model's requirements). Away from Table 1 the paper's printed A, P
        /// and K become side-by-side rows instead of checks.
        #[arg(long = "set", value_name = "NAME=VALUE")]
        set: Vec<String>,
        /// Fig. 4: apply the air force F_g as a raw crank torque instead of the
        /// piston force (virtual work).
        #[arg(long)]
        force_as_torque: bool,
        /// Points per axis of the l2 × m3 grid of the parametric sweep.
        #[arg(long, default_value_t = 9, value_parser = clap::value_parser!(u16).range(1..=101))]
        sweep_grid: u16,
        /// No progress on stderr.
        #[arg(long, short = 'q')]
        quiet: bool,
    },
    /// Write the mechanism file of a parametric family (the N-link pendulum).
    Model {
        /// The family: `pendulum`.
        #[arg(value_parser = ["pendulum"])]
        family: String,
        /// Number of links, 1 to 64.
        #[arg(long, default_value_t = 2)]
        links: usize,
        /// Hang the pendulum from a cart on a horizontal rail.
        #[arg(long)]
        cart: bool,
        /// The file to write.
        #[arg(short = 'o', long = "out")]
        out: PathBuf,
        /// Overwrite the output file if it exists.
        #[arg(long)]
        force: bool,
    },
    /// Generate Rust code from mechanism files: by default `generated/src/`
    /// from every file in `models/`; with `--crate DIR`, a standalone crate.
    Gen {
        /// Mechanism files (TOML), in addition to those of `--models`.
        files: Vec<PathBuf>,
        /// A folder of mechanism files (every `*.toml`); default `models`
        /// when no FILE is given.
        #[arg(long)]
        models: Option<PathBuf>,
        /// The source folder to write: `lib.rs` and `models/<name>.rs`
        /// (default `generated/src`); the crate depends on lagrangen-runtime.
        #[arg(long, conflicts_with = "crate_dir")]
        out: Option<PathBuf>,
        /// Write a whole crate into DIR (`Cargo.toml` and `src/`) that builds
        /// on its own, with std or with `--no-default-features --features libm`.
        #[arg(long = "crate", value_name = "DIR")]
        crate_dir: Option<PathBuf>,
        /// The package name of `--crate` (default: the folder's name).
        #[arg(long, requires = "crate_dir")]
        crate_name: Option<String>,
        /// The lagrangen-runtime crate that `--crate` depends on by path
        /// (default: `runtime/` of the lagrangen source tree this program
        /// was built from).
        #[arg(long, value_name = "DIR", requires = "crate_dir")]
        runtime: Option<PathBuf>,
        /// Write nothing; exit 1 and show which files are stale (with a
        /// short diff) when the output is not what the models produce.
        #[arg(long)]
        check: bool,
        /// Overwrite files in the output that lagrangen did not write.
        #[arg(long)]
        force: bool,
    },
    /// Derive the equations of motion of a mechanism file and print or write them.
    Derive {
        /// The mechanism file (TOML); default: the built-in slider-crank model.
        model: Option<PathBuf>,
        /// Output format.
        #[arg(long, value_enum, default_value = "text")]
        format: Format,
        /// Write to this file instead of stdout (required for JSON).
        #[arg(short = 'o', long = "out")]
        out: Option<PathBuf>,
        /// Overwrite the output file if it exists.
        #[arg(long)]
        force: bool,
    },
    /// Benchmark the pipeline: file → code phases for slider_crank, prbm and the
    /// N-link pendulum, generated-code size, rustc build times and ns per call,
    /// and the 10 s closed loop. Tables on stdout; lagrangen.json and
    /// lagrangen.md in the output folder.
    Bench {
        /// The N-link pendulum sizes.
        #[arg(long, value_delimiter = ',', default_value = "1,2,4,8,12,16,20")]
        links: Vec<usize>,
        /// Runs of each pipeline measurement (min / median / max are reported).
        #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u16).range(1..=1000))]
        repeat: u16,
        /// Clean rustc builds of each generated module, debug and release (0 skips
        /// the build times and the ns-per-call timings).
        #[arg(long, default_value_t = 1)]
        build_repeat: usize,
        /// The folder with slider_crank.toml and prbm.toml.
        #[arg(long, default_value = "models")]
        models: PathBuf,
        /// The output folder (scratch crates go to its `scratch/`).
        #[arg(long, default_value = "bench/out")]
        out: PathBuf,
    },
    /// Simulate any mechanism file on the run-time model (nothing to compile):
    /// the trajectory, outputs, energy and power balance as CSV with units,
    /// SVG and PNG plots, and report.md/report.html in the output folder.
    Simulate {
        /// The mechanism file (TOML).
        model: PathBuf,
        /// A parameter value, SI units (repeatable): `--set l2=0.05`.
        #[arg(long = "set", value_name = "NAME=VALUE")]
        set: Vec<String>,
        /// Initial state entries (repeatable, or comma-separated), SI units;
        /// the others start at 0: `--x0 theta=-pi/2,theta_dot=1`.
        #[arg(long = "x0", value_name = "NAME=VALUE", value_delimiter = ',')]
        x0: Vec<String>,
        /// An input as a function of time t in seconds (repeatable), in the
        /// model file's syntax plus `square(x)` and `step(x)`:
        /// `--input f_g=-39.6*square(2*t)`. Inputs not given are 0.
        #[arg(long = "input", value_name = "NAME=EXPR")]
        input: Vec<String>,
        /// End time, s.
        #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
        t_end: f64,
        /// The integrator.
        #[arg(long, value_enum, default_value = "radau")]
        method: SimMethod,
        /// Relative tolerance.
        #[arg(long, default_value_t = 1e-9, allow_negative_numbers = true)]
        rtol: f64,
        /// Absolute tolerance (state units).
        #[arg(long, default_value_t = 1e-12, allow_negative_numbers = true)]
        atol: f64,
        /// Samples on the output grid.
        #[arg(long, default_value_t = 1001, value_parser = clap::value_parser!(u32).range(2..=10_000_000))]
        samples: u32,
        /// Stop at the first sample where a coordinate lies outside the
        /// range its model file declares (default: warn and go on).
        #[arg(long)]
        stop_outside_range: bool,
        /// The output folder.
        #[arg(long, default_value = "out/simulate")]
        out: PathBuf,
    },
    /// LQR at an equilibrium of any mechanism file: A, B, controllability,
    /// the Riccati solution P, the gain K, the closed-loop poles and the
    /// residual; the nonlinear closed loop on the run-time model from a
    /// perturbed state or tracking a reference; and, with --monte-carlo, the
    /// robustness of the nominal controller on perturbed plants.
    Lqr {
        /// The mechanism file (TOML).
        model: PathBuf,
        /// The equilibrium to stabilize (a `[[equilibrium]]` name).
        #[arg(long)]
        at: String,
        /// The inputs the controller drives (default: all).
        #[arg(long, value_delimiter = ',')]
        inputs: Vec<String>,
        /// The diagonal of Q, one weight per state (default: identity).
        #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
        q: Vec<f64>,
        /// The diagonal of R, one weight per controlled input (default: identity).
        #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
        r: Vec<f64>,
        /// A reference for a coordinate, a function of t (repeatable):
        /// `--track theta=-pi/2+0.1*sin(t)`.
        #[arg(long, value_name = "NAME=EXPR")]
        track: Vec<String>,
        /// A parameter value, SI units (repeatable).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        set: Vec<String>,
        /// A state's initial value, absolute, SI units (as in `simulate`);
        /// the states not given start at the equilibrium.
        #[arg(long = "x0", value_name = "NAME=VALUE", value_delimiter = ',')]
        x0: Vec<String>,
        /// A state's initial deviation from the equilibrium, SI units
        /// (neither --x0 nor --perturb: theta=+0.05 on the first coordinate).
        #[arg(long = "perturb", value_name = "NAME=VALUE", value_delimiter = ',', allow_negative_numbers = true)]
        perturb: Vec<String>,
        /// End time of the closed loops, s.
        #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
        t_end: f64,
        /// Plants of the Monte Carlo study (0: none).
        #[arg(long, default_value_t = 0)]
        monte_carlo: usize,
        /// Their parameters drawn uniformly within ±PCT % of nominal.
        #[arg(long, default_value_t = 10.0, value_name = "PCT", allow_negative_numbers = true)]
        spread: f64,
        /// The seed of the draws.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// The output folder.
        #[arg(long, default_value = "out/lqr")]
        out: PathBuf,
    },
    /// The paper job's symbolic part, run by `lagrangen paper` in a child
    /// process so that the job holds symbolica (one instance per user,
    /// unlicensed) for its first second only: derives the built-in model,
    /// audits the paper, and writes both to FILE as JSON.
    #[command(name = "__paper-symbolic", hide = true)]
    PaperSymbolic {
        #[arg(long)]
        out: PathBuf,
        #[arg(long)]
        model: Option<PathBuf>,
        #[arg(long = "set")]
        set: Vec<String>,
        #[arg(long, short = 'q')]
        quiet: bool,
    },
    /// Write an FMU (FMI 3.0 or 2.0; Model Exchange and Co-Simulation) of any
    /// mechanism file, for Simulink, Dymola, OpenModelica, FMPy and other FMI
    /// importers: the generated model, compiled by cargo into a shared
    /// library, with modelDescription.xml and the derivation as its documentation.
    Fmu {
        /// The mechanism file (TOML).
        model: PathBuf,
        /// A parameter's start value, SI units (repeatable): `--set l2=0.05`.
        /// Parameters stay tunable in the FMU.
        #[arg(long = "set", value_name = "NAME=VALUE")]
        set: Vec<String>,
        /// The FMI version: 3 (3.0) or 2 (2.0).
        #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u8).range(2..=3))]
        fmi: u8,
        /// The interfaces: Model Exchange, Co-Simulation or both.
        #[arg(long, value_enum, default_value = "both")]
        kind: fmu::Kind,
        /// The FMU file to write (`.fmu`).
        #[arg(short = 'o', long = "out")]
        out: PathBuf,
        /// Where the FMU's crates are built (default: `target/fmu` of the
        /// lagrangen source tree); reused between runs.
        #[arg(long, value_name = "DIR")]
        build_dir: Option<PathBuf>,
        /// Overwrite the FMU file if it exists.
        #[arg(long)]
        force: bool,
    },
    /// An LQR for a controller board: a standalone no_std crate in DIR that
    /// includes the model's generated crate (DIR/model) and holds the gains,
    /// computed now at the design point, as constants (`Controller::new`,
    /// `Controller::update`), with optional actuator limits.
    Controller {
        /// The mechanism file (TOML).
        model: PathBuf,
        /// The equilibrium to design at (a `[[equilibrium]]` name).
        #[arg(long)]
        at: String,
        /// The controlled inputs (default: all).
        #[arg(long, value_delimiter = ',')]
        inputs: Vec<String>,
        /// Diagonal of Q, one per state (default: all 1).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        q: Vec<f64>,
        /// Diagonal of R, one per controlled input (default: all 1).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        r: Vec<f64>,
        /// A parameter value of the design point, SI units (repeatable).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        set: Vec<String>,
        /// An actuator limit of a controlled input, in its unit (repeatable).
        #[arg(long = "limit", value_name = "NAME=MIN:MAX", allow_hyphen_values = true)]
        limit: Vec<String>,
        /// `input`: K gives the inputs; `acceleration`: K gives an
        /// acceleration per coordinate and the inputs are M(q) times it
        /// (the paper's B = [0, 1]ᵀ).
        #[arg(long, value_enum, default_value = "input")]
        convention: controller::ConventionArg,
        /// `lqr`: u = −K·(x − x_ref); `feedforward`: the model's inverse
        /// dynamics along the reference plus that feedback (the controlled
        /// inputs one generalized force per coordinate).
        #[arg(long, value_enum, default_value = "lqr")]
        law: controller::LawArg,
        /// The crate's folder (new, empty, or written by this command).
        #[arg(long = "crate", value_name = "DIR")]
        crate_dir: PathBuf,
        /// The package name (default: `<model>-controller`).
        #[arg(long)]
        crate_name: Option<String>,
    },
    /// Internal: the symbolic part of `fmu` (the model crate, the derivation
    /// documents, and the run-time model as JSON in FILE).
    #[command(name = "__fmu-symbolic", hide = true)]
    FmuSymbolic {
        model: PathBuf,
        #[arg(long = "crate")]
        crate_dir: PathBuf,
        #[arg(long)]
        crate_name: String,
        #[arg(long)]
        docs: PathBuf,
        #[arg(long)]
        command: String,
        #[arg(long)]
        out: PathBuf,
    },
    /// Internal: derives MODEL and writes its run-time model to FILE as
    /// JSON, for `simulate` and `lqr`, which then never hold symbolica.
    #[command(name = "__derive", hide = true)]
    DeriveChild {
        model: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
    /// Audit a paper's printed equations against the derivation: numbered
    /// findings on stdout, audit.md and audit.json in the output folder.
    Audit {
        /// The transcription (default: verify/audit/papers/slider_crank_engine.toml).
        #[arg(long)]
        paper: Option<PathBuf>,
        /// The output folder.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Exit with 0 even when there are findings.
        #[arg(long)]
        report_only: bool,
    },
}

pub(crate) fn load(model: Option<&Path>) -> Result<lagrangen_derive::Model, crate::Error> {
    match model {
        Some(p) => lagrangen_derive::Model::load(p).map_err(|e| crate::Error::from(e.to_string())),
        None => lagrangen_derive::Model::from_str(DEFAULT_MODEL, Path::new("models/slider_crank.toml (built in)"))
            .map_err(|e| crate::Error::from(e.to_string())),
    }
}

/// Writes `text` to `path`, refusing to replace an existing file unless `force`.
fn write_output(path: &Path, text: &str, force: bool) -> Result<(), crate::Error> {
    if path.exists() && !force {
        return Err(format!("{}: the file exists; pass --force to overwrite it", path.display()).into());
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create the folder: {e}", dir.display()))?;
    }
    std::fs::write(path, text).map_err(|e| format!("{}: cannot write: {e}", path.display()).into())
}

/// A path as typed, for the command recorded in headers (`./x` → `x`).
fn typed(p: &Path) -> String {
    let s = p.to_string_lossy().replace('\\', "/");
    let s = s.trim_start_matches("./");
    let s = s.trim_end_matches('/');
    if s.contains(char::is_whitespace) { format!("'{s}'") } else { s.to_string() }
}

/// A valid package name from a folder name: `[a-z0-9_-]`, starting with a letter.
fn package_name(dir: &Path) -> Result<String, crate::Error> {
    let base = std::fs::canonicalize(dir).ok().and_then(|p| p.file_name().map(|f| f.to_string_lossy().into_owned()))
        .or_else(|| dir.file_name().map(|f| f.to_string_lossy().into_owned()))
        .unwrap_or_default();
    let name: String = base.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c.to_ascii_lowercase() } else { '-' }).collect();
    if name.chars().next().is_some_and(|c| c.is_ascii_alphabetic()) {
        Ok(name)
    } else {
        Err(format!("--crate {}: cannot make a package name from the folder's name; pass --crate-name NAME", dir.display()).into())
    }
}

/// `lagrangen gen`: write, or with `--check` compare, the generated code.
#[allow(clippy::too_many_arguments)]
fn generate_code(files: Vec<PathBuf>, models: Option<PathBuf>, out: Option<PathBuf>, crate_dir: Option<PathBuf>, crate_name: Option<String>, runtime: Option<PathBuf>, check: bool, force: bool) -> Result<(), crate::Error> {
    let models = if files.is_empty() && models.is_none() { Some(PathBuf::from("models")) } else { models };
    // The command recorded in headers: what was run, with the defaults
    // spelled out, so that `gen` and `gen --check` agree however they were typed.
    let mut cmd = String::from("lagrangen gen");
    for f in &files {
        cmd.push_str(&format!(" {}", typed(f)));
    }
    if let Some(m) = &models {
        cmd.push_str(&format!(" --models {}", typed(m)));
    }
    let mut builder = lagrangen_codegen::Builder::new();
    for f in &files {
        builder = builder.model(f);
    }
    if let Some(m) = &models {
        builder = builder.models_in(m).map_err(|e| crate::Error::from(e.to_string()))?;
    }
    builder = match &crate_dir {
        Some(dir) => {
            let name = match crate_name {
                Some(n) => {
                    if !(n.chars().next().is_some_and(|c| c.is_ascii_alphabetic()) && n.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')) {
                        return Err(format!("--crate-name {n}: a package name is letters, digits, `-` and `_`, starting with a letter").into());
                    }
                    cmd.push_str(&format!(" --crate {} --crate-name {n}", typed(dir)));
                    n
                }
                None => {
                    cmd.push_str(&format!(" --crate {}", typed(dir)));
                    package_name(dir)?
                }
            };
            let builder = builder.layout(lagrangen_codegen::Layout::Crate { name }).out_dir(dir);
            match &runtime {
                Some(r) => {
                    cmd.push_str(&format!(" --runtime {}", typed(r)));
                    builder.runtime(r)
                }
                None => builder,
            }
        }
        None => {
            let out = out.unwrap_or_else(|| PathBuf::from("generated/src"));
            cmd.push_str(&format!(" --out {}", typed(&out)));
            builder.layout(lagrangen_codegen::Layout::CrateSrc).out_dir(out)
        }
    };
    let builder = builder.command(cmd.clone()).force(force).skip_unchanged(false).cargo_directives(false);
    if check {
        let stale = builder.check().map_err(|e| crate::Error::from(e.to_string()))?;
        if stale.is_empty() {
            eprintln!("generated code is up to date");
            return Ok(());
        }
        for s in &stale {
            eprintln!("stale: {}\n{}", s.path.display(), s.diff);
        }
        return Err(format!("{} generated file(s) are stale; run `{cmd}` and commit the result", stale.len()).into());
    }
    let report = builder.generate().map_err(|e| crate::Error::from(e.to_string()))?;
    for f in &report.files {
        eprintln!("generated {}", f.path.display());
    }
    for k in &report.kept {
        eprintln!("kept {} (not written by lagrangen)", k.display());
    }
    for l in &report.leftovers {
        eprintln!("warning: {} was generated earlier but no model produces it any more; delete it", l.display());
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn simulate(model: &Path, sets: &[String], x0: &[String], inputs: &[String], t_end: f64, method: SimMethod, rtol: f64, atol: f64, samples: u32, stop_outside_range: bool, out: &Path) -> Result<(), crate::Error> {
    use lagrangen_runtime::{Kind, Mechanism};
    let rt = child::runtime_model(model)?;
    let mut p = rt.default_params();
    flags::apply_sets(&mut p, sets)?;
    let mut x = vec![0.0; rt.nx()];
    for s in x0 {
        let (name, value) = flags::name_value("--x0", s)?;
        let i = rt.index_of(Kind::State, name).ok_or_else(|| {
            let states: Vec<&str> = (0..rt.nx()).filter_map(|i| rt.variable(Kind::State, i)).map(|v| v.name).collect();
            format!("--x0 {s}: `{name}` is not a state of `{}`; the states are {}", rt.name(), states.join(", "))
        })?;
        x[i] = flags::number("--x0", s, value)?;
    }
    if rt.constraint_count() > 0 {
        // A closed chain: the dependent coordinates from their starts (or
        // from --x0, as first guesses), their velocities from J·q̇ = 0.
        let given: Vec<usize> = x0.iter().filter_map(|s| flags::name_value("--x0", s).ok()).filter_map(|(n, _)| rt.index_of(Kind::State, n)).collect();
        let mut guess = x.clone();
        for k in (0..rt.nq()).filter(|&k| rt.is_dependent(k) && !given.contains(&k)) {
            guess[k] = rt.start(k);
        }
        if !rt.project(&mut guess, &p) {
            let at: Vec<String> = (0..rt.nq()).filter(|&k| !rt.is_dependent(k)).filter_map(|k| rt.variable(Kind::Coordinate, k).map(|v| format!("{} = {}", v.name, x[k]))).collect();
            return Err(format!("--x0: the dependent coordinates of `{}` cannot be solved from the constraints at {} (from their start values, or the values given)", rt.name(), at.join(", ")).into());
        }
        x = guess;
    }
    let mut signals: Vec<lagrangen_numerics::timefn::TimeFn> = (0..rt.nu()).map(|_| lagrangen_numerics::timefn::TimeFn::parse("0").expect("0 parses")).collect();
    for s in inputs {
        let (name, text) = flags::name_value("--input", s)?;
        let j = rt.index_of(Kind::Input, name).ok_or_else(|| {
            let names: Vec<&str> = (0..rt.nu()).filter_map(|i| rt.variable(Kind::Input, i)).map(|v| v.name).collect();
            let list = if names.is_empty() { "it has none".to_string() } else { format!("its inputs are {}", names.join(", ")) };
            format!("--input {s}: `{name}` is not an input of `{}`; {list}", rt.name())
        })?;
        signals[j] = lagrangen_numerics::timefn::TimeFn::parse(text).map_err(|e| format!("--input {s}: {e}"))?;
    }
    if !(t_end > 0.0 && t_end.is_finite()) {
        return Err(format!("--t-end {t_end}: the end time must be positive and finite").into());
    }
    for (flag, v) in [("--rtol", rtol), ("--atol", atol)] {
        if !(v > 0.0 && v.is_finite()) {
            return Err(format!("{flag} {v}: a tolerance must be positive and finite").into());
        }
    }
    use lagrangen_study::simulate as sim;
    let method = match method {
        SimMethod::Radau => sim::Method::Radau,
        SimMethod::Dopri5 => sim::Method::Dopri5,
        SimMethod::Dop853 => sim::Method::Dop853,
    };
    let opts = sim::SimOptions { t_end, method, rtol, atol, samples: samples as usize };
    out_dir::claim(out)?;
    eprintln!("simulating `{}` over {t_end} s ({}) on the run-time model", rt.name(), method.name());
    let mut traj = sim::simulate(&rt, &p, &x, &signals, &opts)?;
    // The declared ranges: a warning where each coordinate first leaves
    // its own, or the end of the run at the first exit.
    let ranges: Vec<Option<[f64; 2]>> = (0..rt.nq()).map(|i| rt.declared_range(i)).collect();
    let exits = sim::range_exits(&traj, &ranges);
    let mut range_lines = Vec::new();
    for e in &exits {
        let v = rt.variable(Kind::Coordinate, e.coordinate).expect("a coordinate");
        range_lines.push(format!("warning: {} left its declared range [{}, {}] {} at t = {:.6} s ({} = {:.6} {})", v.name, e.range[0], e.range[1], v.unit, e.t, v.name, e.value, v.unit));
    }
    if let (true, Some(first)) = (stop_outside_range, exits.first()) {
        traj.truncate(first.sample + 1);
        range_lines.truncate(exits.iter().take_while(|e| e.sample == first.sample).count());
        range_lines.push(format!("stopped there (--stop-outside-range): the files hold t = 0 to {:.6} s", first.t));
    }
    let mut setup: Vec<String> = sets.iter().map(|s| format!("--set {s}")).collect();
    setup.extend(x0.iter().map(|s| format!("--x0 {s}")));
    setup.extend(inputs.iter().map(|s| format!("--input {s}")));
    let written = sim::write(&rt, &p, &traj, &opts, &setup, out)?;
    // Each number with its meaning, in lines under 100 columns.
    println!("model {}: {} samples over {t_end} s, {} right-hand sides", rt.name(), traj.t.len(), traj.stats.rhs_evals);
    println!("energy E = T + V: {:.9e} J at t = 0, {:.9e} J at the end", traj.energy[0], traj.energy[traj.energy.len() - 1]);
    println!("relative drift {:.3e} (max |E − E(0)|/|E(0)|)", traj.energy_drift());
    println!("  the drift is the integration error only without damping and inputs (b = 0, u = 0)");
    for l in &range_lines {
        println!("{l}");
    }
    if rt.constraint_count() > 0 {
        let mut r = vec![0.0; 2 * rt.constraint_count()];
        let worst = traj.x.iter().fold(0.0f64, |w, x| {
            rt.constraint_residuals(x, &p, &mut r);
            r.iter().fold(w, |w, v| w.max(v.abs()))
        });
        println!("closed chain: {} constraints, {} degrees of freedom", rt.constraint_count(), rt.dof());
        println!("largest constraint residual at the samples {worst:.3e} (|phi| and |J*qdot|)");
        println!("  each sample is projected onto the constraints");
    }
    for f in &written.files {
        eprintln!("wrote {}", f.display());
    }
    Ok(())
}

fn bench(links: &[usize], repeat: usize, build_repeat: usize, models: &Path, out: &Path) -> Result<(), crate::Error> {
    use lagrangen_bench as b;
    out_dir::claim(out)?;
    let cases = b::cases(models, links, &out.join("scratch").join("models"))?;
    let mut pipeline = Vec::new();
    for c in &cases {
        eprintln!("pipeline: {} ({repeat} runs)", c.name);
        pipeline.push(b::pipeline_stats(c, repeat)?);
    }
    eprintln!("closed loop ({repeat} runs)");
    let closed = b::closed_loop(repeat)?;
    let mut builds = Vec::new();
    if build_repeat > 0 {
        for r in &pipeline {
            eprintln!("rustc build and calls: {} ({build_repeat} debug + release builds)", r.case.name);
            builds.push(b::build_and_call(&r.case.name, &r.source, &out.join("scratch").join("crates"), build_repeat, 15)?);
        }
    }
    let mut md = format!("{}\n{}\n", b::report::pipeline_table(&pipeline), b::report::loop_table(&closed));
    if !builds.is_empty() {
        md += &format!("{}\n", b::report::build_table(&builds));
    }
    let json = serde_json::json!({
        "generator": env!("CARGO_PKG_VERSION"),
        "repeat": repeat,
        "pipeline": b::report::pipeline_json(&pipeline),
        "closed_loop": b::report::loop_json(&closed),
        "build": b::report::build_json(&builds),
    });
    write_output(&out.join("lagrangen.md"), &md, true)?;
    write_output(&out.join("lagrangen.json"), &(serde_json::to_string_pretty(&json).map_err(|e| crate::Error::from(e.to_string()))? + "\n"), true)?;
    print!("{md}");
    eprintln!("wrote {} and {}", out.join("lagrangen.md").display(), out.join("lagrangen.json").display());
    Ok(())
}

fn run(cli: Cli) -> Result<(), crate::Error> {
    let command = cli.command.unwrap_or(Command::Paper { out: PathBuf::from("out"), model: None, set: Vec::new(), force_as_torque: false, sweep_grid: 9, quiet: false });
    match command {
        Command::Paper { out, model, set, force_as_torque, sweep_grid, quiet } => {
            if paper::run(&paper::Options { out, model: model.as_deref(), sets: &set, force_as_torque, sweep_grid, quiet })? {
                Ok(())
            } else {
                Err("the paper job finished, but some checks failed (see the summary above and report.html)".into())
            }
        }
        Command::Model { family: _, links, cart, out, force } => {
            let text = lagrangen_derive::model::pendulum::n_link_pendulum(links, cart)?;
            write_output(&out, &text, force)?;
            eprintln!("wrote {}", out.display());
            Ok(())
        }
        Command::Gen { files, models, out, crate_dir, crate_name, runtime, check, force } => generate_code(files, models, out, crate_dir, crate_name, runtime, check, force),
        Command::Derive { model, format, out, force } => {
            let m = load(model.as_deref())?;
            let d = lagrangen_derive::derive(&m).map_err(|e| crate::Error::from(e.to_string()))?;
            let text = match format {
                Format::Text => lagrangen_derive::report::text(&d),
                Format::Latex => lagrangen_derive::report::latex(&d),
                Format::Json => {
                    let Some(_) = &out else {
                        return Err("--format json needs -o FILE: symbolica prints its licence notice on stdout, so JSON is only written to a file".into());
                    };
                    serde_json::to_string_pretty(&lagrangen_derive::report::json(&d)).map_err(|e| crate::Error::from(e.to_string()))? + "\n"
                }
            };
            match out {
                Some(p) => {
                    write_output(&p, &text, force)?;
                    eprintln!("wrote {}", p.display());
                }
                None => print!("{text}"),
            }
            Ok(())
        }
        Command::Bench { links, repeat, build_repeat, models, out } => bench(&links, usize::from(repeat), build_repeat, &models, &out),
        Command::PaperSymbolic { out, model, set, quiet } => paper::symbolic(model.as_deref(), &set, &out, quiet),
        Command::DeriveChild { model, out } => child::answer(&out, child::derive_runtime_model(&model)),
        Command::Fmu { model, set, fmi, kind, out, build_dir, force } => fmu::run(&fmu::Options { model: &model, sets: &set, fmi, kind, out: &out, build_dir: build_dir.as_deref(), force }),
        Command::Controller { model, at, inputs, q, r, set, limit, convention, law, crate_dir, crate_name } => controller::run(&controller::Options {
            model: &model,
            at: &at,
            inputs: &inputs,
            q: &q,
            r: &r,
            sets: &set,
            limits: &limit,
            convention,
            law,
            crate_dir: &crate_dir,
            crate_name: crate_name.as_deref(),
        }),
        Command::FmuSymbolic { model, crate_dir, crate_name, docs, command, out } => child::answer(&out, child::derive_for_fmu(&model, &crate_dir, &crate_name, &docs, &command)),
        Command::Lqr { model, at, inputs, q, r, track, set, x0, perturb, t_end, monte_carlo, spread, seed, out } => lqr::run(&lqr::Options {
            model: &model,
            at: &at,
            inputs: &inputs,
            q: &q,
            r: &r,
            track: &track,
            sets: &set,
            x0: &x0,
            perturb: &perturb,
            t_end,
            monte_carlo,
            spread,
            seed,
            out: &out,
        }),
        Command::Simulate { model, set, x0, input, t_end, method, rtol, atol, samples, stop_outside_range, out } => simulate(&model, &set, &x0, &input, t_end, method, rtol, atol, samples, stop_outside_range, &out),
        Command::Audit { paper, out, report_only } => {
            out_dir::claim(&out)?;
            Ok(lagrangen_audit::cli(paper, &out, report_only)?)
        }
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
