//! The marking of a closed chain: the dependent coordinates must be
//! solvable from the `[[constraint]]`s, φ(q) = 0, with ∂φ/∂q_dep invertible
//! across the independent coordinates' ranges.
//!
//! Numeric, at the parameter values: the independent coordinates sweep
//! their sample ranges together ([`SAMPLES`] configurations, a different
//! phase each), the dependent ones are solved by Newton's method from their
//! `start` (then from the previous configuration's solution, so that the
//! sweep stays on one assembly branch), and ∂φ/∂q by central differences.

use std::collections::BTreeMap;

use crate::error::{ErrorKind, ModelError, Result};
use crate::model::types::Model;

/// How many configurations the check samples.
pub const SAMPLES: usize = 65;
/// Below this, the smallest pivot of ∂φ/∂q_dep, each row divided by the
/// largest norm of that row of ∂φ/∂q over the samples, is taken as singular.
pub const SINGULAR: f64 = 1e-6;

/// The values of the parameters, then of coordinates `q` and the definitions.
fn env_at(model: &Model, q: &[f64]) -> BTreeMap<String, f64> {
    let mut env = model.param_values();
    for (c, v) in model.coordinates.iter().zip(q) {
        env.insert(c.name.clone(), *v);
    }
    for d in &model.definitions {
        let v = d.src.expr.eval(&|s| env.get(s).copied().unwrap_or(f64::NAN));
        env.insert(d.name.clone(), v);
    }
    env
}

/// φ(q), in the order of `model.constraints`.
pub fn residuals(model: &Model, q: &[f64]) -> Vec<f64> {
    let env = env_at(model, q);
    model.constraints.iter().map(|c| c.src.expr.eval(&|s| env.get(s).copied().unwrap_or(f64::NAN))).collect()
}

/// ∂φ/∂q by central differences, `[constraint][coordinate]`.
fn jacobian(model: &Model, q: &[f64]) -> Vec<Vec<f64>> {
    let (m, n) = (model.nc(), model.nq());
    let mut j = vec![vec![0.0; n]; m];
    let mut x = q.to_vec();
    for k in 0..n {
        let h = 1e-6 * (1.0 + q[k].abs());
        x[k] = q[k] + h;
        let up = residuals(model, &x);
        x[k] = q[k] - h;
        let down = residuals(model, &x);
        x[k] = q[k];
        for i in 0..m {
            j[i][k] = (up[i] - down[i]) / (2.0 * h);
        }
    }
    j
}

/// Solves a·x = b in place by Gaussian elimination with partial pivoting;
/// the smallest |pivot| and the row of `a` it came from.
fn solve(mut a: Vec<Vec<f64>>, b: &mut [f64]) -> (f64, usize) {
    let m = b.len();
    let mut rows: Vec<usize> = (0..m).collect();
    let mut smallest = (f64::INFINITY, 0);
    for c in 0..m {
        let p = (c..m).max_by(|&x, &y| a[x][c].abs().total_cmp(&a[y][c].abs())).unwrap_or(c);
        a.swap(c, p);
        b.swap(c, p);
        rows.swap(c, p);
        let piv = a[c][c];
        if !(piv.abs() >= smallest.0) {
            smallest = (piv.abs(), rows[c]);
        }
        for r in c + 1..m {
            let f = a[r][c] / piv;
            for k in c..m {
                a[r][k] -= f * a[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    for c in (0..m).rev() {
        let s: f64 = (c + 1..m).map(|k| a[c][k] * b[k]).sum();
        b[c] = (b[c] - s) / a[c][c];
    }
    (smallest.0, smallest.1)
}

/// Solves the dependent coordinates of `q` in place by Newton's method
/// from their current values.
/// ∂φ/∂q_dep with row i divided by `scale[i]`: its smallest |pivot|, and
/// the constraint it came from.
fn scaled_pivot(j: &[Vec<f64>], dep: &[usize], scale: &[f64]) -> (f64, usize) {
    let scaled: Vec<Vec<f64>> = j.iter().zip(scale).map(|(row, s)| dep.iter().map(|&k| row[k] / s).collect()).collect();
    solve(scaled, &mut vec![0.0; dep.len()])
}

/// Solves the dependent coordinates of `q` in place by Newton's method
/// from their current values; ∂φ/∂q at the solution. On failure, the
/// constraint with the largest residual.
fn close(model: &Model, dep: &[usize], q: &mut [f64]) -> std::result::Result<Vec<Vec<f64>>, usize> {
    for _ in 0..60 {
        let mut r = residuals(model, q);
        let j = jacobian(model, q);
        let a: Vec<Vec<f64>> = j.iter().map(|row| dep.iter().map(|&k| row[k]).collect()).collect();
        solve(a, &mut r);
        let mut step: f64 = 0.0;
        for (&k, d) in dep.iter().zip(&r) {
            q[k] -= d;
            step = step.max(d.abs() / (1.0 + q[k].abs()));
        }
        if !step.is_finite() {
            break;
        }
        if step <= 1e-14 {
            return Ok(jacobian(model, q));
        }
    }
    let r = residuals(model, q);
    Err((0..r.len()).max_by(|&a, &b| r[a].abs().total_cmp(&r[b].abs())).unwrap_or(0))
}

/// Checks that the dependent coordinates can be solved, with ∂φ/∂q_dep
/// invertible, at [`SAMPLES`] configurations across the independent
/// coordinates' sample ranges. The error names the constraint and the
/// configuration.
pub fn check_marking(model: &Model) -> Result<()> {
    if model.constraints.is_empty() {
        return Ok(());
    }
    let dep = model.dependent();
    let dep_names: Vec<&str> = dep.iter().map(|&k| model.coordinates[k].name.as_str()).collect();
    let at = |q: &[f64]| -> String { model.coordinates.iter().zip(q).map(|(c, v)| format!("{} = {v:.6}", c.name)).collect::<Vec<_>>().join(", ") };
    let fail = |i: usize, msg: String| {
        let c = &model.constraints[i];
        ModelError::new(ErrorKind::Structure, &model.file, &c.src.key, Some(&c.src.text), msg)
    };
    // First every configuration, by continuation; then the pivots, each
    // row scaled by its largest norm over the sweep (a row can vanish
    // exactly where the marking is singular).
    let mut q: Vec<f64> = model.coordinates.iter().map(|c| c.start).collect();
    let mut sweep = Vec::with_capacity(SAMPLES);
    for s in 0..SAMPLES {
        for (ci, c) in model.coordinates.iter().enumerate().filter(|(_, c)| !c.dependent) {
            let (lo, hi) = c.sample_range();
            let t = ((s * (2 * ci + 1)) % SAMPLES) as f64 / (SAMPLES - 1) as f64;
            q[ci] = lo + (hi - lo) * t;
        }
        match close(model, &dep, &mut q) {
            Ok(j) => sweep.push((q.clone(), j)),
            Err(i) => {
                return Err(fail(
                    i,
                    format!(
                        "the dependent coordinates ({}) cannot be solved near {}: the constraint `{}` is not met (the linkage cannot be assembled there, or the start value is on no solution)",
                        dep_names.join(", "),
                        at(&q),
                        model.constraints[i].name
                    ),
                ));
            }
        }
    }
    let scale: Vec<f64> = (0..model.nc())
        .map(|i| sweep.iter().map(|(_, j)| j[i].iter().map(|v| v * v).sum::<f64>().sqrt()).fold(0.0, f64::max))
        .collect();
    for (q, j) in &sweep {
        let (pivot, i) = scaled_pivot(j, &dep, &scale);
        if !(pivot >= SINGULAR) {
            return Err(fail(
                i,
                format!(
                    "the constraint Jacobian with respect to the dependent coordinates ({}) is singular at {}: the constraint `{}` does not determine them there (a change point or a dead point); mark other coordinates dependent, or narrow the independent coordinates' ranges",
                    dep_names.join(", "),
                    at(q),
                    model.constraints[i].name
                ),
            ));
        }
    }
    Ok(())
}
