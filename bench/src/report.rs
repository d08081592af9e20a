//! Tables (Markdown) and JSON of benchmark results.

use std::fmt::Write;

use crate::{BuildResult, CallTimes, LoopResult, PipelineResult, Stats};

/// `min / median / max` in milliseconds from seconds.
fn ms(s: &Stats) -> String {
    format!("{:.2} / {:.2} / {:.2}", s.min * 1e3, s.median * 1e3, s.max * 1e3)
}

fn plain(s: &Stats, scale: f64, digits: usize) -> String {
    format!("{:.d$} / {:.d$} / {:.d$}", s.min * scale, s.median * scale, s.max * scale, d = digits)
}

/// The pipeline table: phases in ms and the generated code size.
pub fn pipeline_table(rs: &[PipelineResult]) -> String {
    let mut s = String::new();
    let runs = rs.first().map_or(0, |r| r.total.runs);
    let _ = writeln!(s, "Mechanism file to formatted code, ms (min / median / max of {runs} runs). derive and simplify are interleaved; `equations` is the part of them up to M, h and Q; emit is code generation and formatting, from the end of the checks (beside the linearization) to the source:\n");
    let _ = writeln!(s, "| model | N | parse | derive | simplify | (equations) | checks | linearize | emit | total |");
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in rs {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.case.name, r.case.nq, ms(&r.parse), ms(&r.derive), ms(&r.simplify), ms(&r.equations), ms(&r.checks), ms(&r.linearize), ms(&r.emit), ms(&r.total)
        );
    }
    let _ = writeln!(s, "\nGenerated code size (operations from the doc comment of each function):\n");
    let _ = writeln!(s, "| model | N | lines | KiB | ops rhs | ops jacobian_x | ops rhs_and_jacobians | ops mass_matrix |");
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|---:|");
    for r in rs {
        let op = |f: &str| r.size.ops(f).map_or("-".to_string(), |o| o.total().to_string());
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.1} | {} | {} | {} | {} |",
            r.case.name, r.case.nq, r.size.lines, r.size.bytes as f64 / 1024.0, op("rhs"), op("jacobian_x"), op("rhs_and_jacobians"), op("mass_matrix")
        );
    }
    s
}

/// Build times (s) and ns per call.
pub fn build_table(rs: &[BuildResult]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "rustc build of the generated module (scratch crate, `cargo build --lib`, clean target), s, and ns per call (release; portable, and in the second table with `-C target-cpu=x86-64-v3`), min / median / max:\n");
    let _ = writeln!(s, "| model | debug build s | release build s | rhs ns | jacobian_x ns | rhs_and_jacobians ns | mass_matrix ns |");
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|");
    // The four call timings as table cells.
    let calls = |c: &CallTimes| {
        [&c.rhs, &c.jacobian_x, &c.rhs_and_jacobians, &c.mass_matrix].map(|t| plain(t, 1.0, 1)).join(" | ")
    };
    for r in rs {
        let (debug, release) = (plain(&r.debug_build, 1.0, 2), plain(&r.release_build, 1.0, 2));
        let _ = writeln!(s, "| {} | {debug} | {release} | {} |", r.name, calls(&r.portable));
    }
    if rs.iter().any(|r| r.v3.is_some()) {
        let _ = writeln!(s, "\n| model (x86-64-v3) | rhs ns | jacobian_x ns | rhs_and_jacobians ns | mass_matrix ns |");
        let _ = writeln!(s, "|---|---:|---:|---:|---:|");
        for r in rs {
            if let Some(c) = &r.v3 {
                let _ = writeln!(s, "| {} | {} |", r.name, calls(c));
            }
        }
    }
    s
}

/// The closed-loop runs.
pub fn loop_table(rs: &[LoopResult]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "Nonlinear closed loop (Fig. 6), 10 s, rtol 1e-9, atol 1e-12, generated slider_crank code:\n");
    let _ = writeln!(s, "| method | wall ms | RHS evaluations | Jacobian evaluations | steps |");
    let _ = writeln!(s, "|---|---:|---:|---:|---:|");
    for r in rs {
        let _ = writeln!(s, "| {} | {} | {} | {} | {} |", r.method, ms(&r.wall), r.rhs_evaluations, r.jacobian_evaluations, r.steps);
    }
    s
}

pub fn pipeline_json(rs: &[PipelineResult]) -> serde_json::Value {
    serde_json::Value::Array(
        rs.iter()
            .map(|r| {
                serde_json::json!({
                    "model": r.case.name, "nq": r.case.nq, "unit": "s",
                    "parse": r.parse.json(), "equations": r.equations.json(), "derive": r.derive.json(), "simplify": r.simplify.json(),
                    "checks": r.checks.json(), "linearize": r.linearize.json(), "emit": r.emit.json(), "total": r.total.json(),
                    "lines": r.size.lines, "bytes": r.size.bytes,
                    "ops": r.size.functions.iter().map(|f| serde_json::json!({
                        "function": f.name, "adds": f.adds, "muls": f.muls, "divs": f.divs, "sqrts": f.sqrts, "trig": f.trig
                    })).collect::<Vec<_>>(),
                })
            })
            .collect(),
    )
}

pub fn build_json(rs: &[BuildResult]) -> serde_json::Value {
    serde_json::Value::Array(
        rs.iter()
            .map(|r| {
                let c = &r.portable;
                let mut v = serde_json::json!({
                    "model": r.name, "debug_build_s": r.debug_build.json(), "release_build_s": r.release_build.json(),
                    "rhs_ns": c.rhs.json(), "jacobian_x_ns": c.jacobian_x.json(), "rhs_and_jacobians_ns": c.rhs_and_jacobians.json(), "mass_matrix_ns": c.mass_matrix.json(),
                });
                if let Some(c) = &r.v3 {
                    v["v3"] = serde_json::json!({
                        "rhs_ns": c.rhs.json(), "jacobian_x_ns": c.jacobian_x.json(), "rhs_and_jacobians_ns": c.rhs_and_jacobians.json(), "mass_matrix_ns": c.mass_matrix.json(),
                    });
                }
                v
            })
            .collect(),
    )
}

pub fn loop_json(rs: &[LoopResult]) -> serde_json::Value {
    serde_json::Value::Array(
        rs.iter()
            .map(|r| {
                serde_json::json!({
                    "method": r.method, "wall_s": r.wall.json(), "rhs_evaluations": r.rhs_evaluations,
                    "jacobian_evaluations": r.jacobian_evaluations, "steps": r.steps,
                })
            })
            .collect(),
    )
}
