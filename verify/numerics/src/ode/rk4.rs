//! Classical fixed-step Runge–Kutta 4, free-running ([`rk4`]) or under a
//! controller sampled at the step rate with a zero-order hold ([`rk4_sampled`]).

use super::*;

// ----------------------------------------------------------------------------------
// Fixed-step RK4
// ----------------------------------------------------------------------------------

/// Classical 4th-order Runge–Kutta with fixed step `h` for `n_steps` steps; the
/// sample times are `t_k = t0 + k·h` (computed by multiplication, no drift). Samples
/// every step (`n_steps + 1` samples). Global error `O(h⁴)`.
///
/// # Errors
/// [`OdeErrorKind::InvalidInput`] for non-positive/non-finite `h`, empty or
/// non-finite `x0`; [`OdeErrorKind::NonFinite`] with the samples so far.
pub fn rk4<F>(
    mut f: F,
    t0: f64,
    x0: &[f64],
    h: f64,
    n_steps: usize,
) -> Result<OdeSolution, OdeError>
where
    F: FnMut(f64, &[f64], &mut [f64]),
{
    let r = rk4_sampled(
        |t, x, _u: &[f64], dx| f(t, x, dx),
        |_, _, _: &mut [f64]| {},
        0,
        t0,
        x0,
        h,
        n_steps,
    )?;
    Ok(r.solution)
}

/// Solution of [`rk4_sampled`]: the state samples and the held inputs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SampledSolution {
    /// States at `t_k = t0 + k·h`, `k = 0..=n_steps`, and statistics.
    pub solution: OdeSolution,
    /// `u[k]` is the input held on `[t_k, t_{k+1})`, `k = 0..n_steps`.
    pub u: Vec<Vec<f64>>,
}

/// Fixed-step RK4 for a plant `ẋ = f(t, x, u)` under a controller sampled at the step
/// rate: at each sample `t_k = t0 + k·h` the controller computes
/// `u_k = controller(t_k, x_k)` (written into a zeroed buffer of length `nu`), which is
/// held constant (zero-order hold) during the RK4 step to `t_{k+1}`.
///
/// # Errors
/// As [`rk4`]; the partial solution keeps the samples so far (the held inputs are
/// not kept in the error).
pub fn rk4_sampled<F, C>(
    mut f: F,
    mut controller: C,
    nu: usize,
    t0: f64,
    x0: &[f64],
    h: f64,
    n_steps: usize,
) -> Result<SampledSolution, OdeError>
where
    F: FnMut(f64, &[f64], &[f64], &mut [f64]),
    C: FnMut(f64, &[f64], &mut [f64]),
{
    let n = x0.len();
    let mut out = SampledSolution::default();
    if n == 0 {
        return Err(invalid("empty initial state", out.solution));
    }
    if !(h.is_finite() && h > 0.0 && t0.is_finite()) {
        return Err(invalid(
            "step h must be finite and positive, t0 finite",
            out.solution,
        ));
    }
    if x0.iter().any(|v| !v.is_finite()) {
        return Err(OdeError {
            kind: OdeErrorKind::NonFinite {
                quantity: NonFiniteQuantity::State,
                t: t0,
                x: x0.to_vec(),
            },
            partial: Box::new(out.solution),
        });
    }
    let sol = &mut out.solution;
    sol.stats.segments = 1;
    sol.push(t0, x0);
    sol.step_times.push(t0);
    let mut x = x0.to_vec();
    let mut u = vec![0.0; nu];
    let (mut k1, mut k2, mut k3, mut k4) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut xs = vec![0.0; n];
    for k in 0..n_steps {
        let t = t0 + k as f64 * h;
        let t_next = t0 + (k + 1) as f64 * h;
        let hk = t_next - t;
        u.iter_mut().for_each(|v| *v = 0.0);
        controller(t, &x, &mut u);
        // Stage evaluation with non-finite checks.
        let mut eval = |ts: f64, xin: &[f64], kout: &mut [f64], sol: &mut OdeSolution| {
            sol.stats.rhs_evals += 1;
            kout.iter_mut().for_each(|v| *v = 0.0);
            f(ts, xin, &u, kout);
            if xin.iter().any(|v| !v.is_finite()) {
                Err((NonFiniteQuantity::State, ts, xin.to_vec()))
            } else if kout.iter().any(|v| !v.is_finite()) {
                Err((NonFiniteQuantity::Derivative, ts, xin.to_vec()))
            } else {
                Ok(())
            }
        };
        let step = (|| {
            eval(t, &x, &mut k1, sol)?;
            for i in 0..n {
                xs[i] = x[i] + 0.5 * hk * k1[i];
            }
            eval(t + 0.5 * hk, &xs, &mut k2, sol)?;
            for i in 0..n {
                xs[i] = x[i] + 0.5 * hk * k2[i];
            }
            eval(t + 0.5 * hk, &xs, &mut k3, sol)?;
            for i in 0..n {
                xs[i] = x[i] + hk * k3[i];
            }
            eval(t_next, &xs, &mut k4, sol)?;
            for i in 0..n {
                xs[i] = x[i] + hk / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            if xs.iter().any(|v| !v.is_finite()) {
                return Err((NonFiniteQuantity::State, t_next, xs.clone()));
            }
            Ok(())
        })();
        if let Err((quantity, t, x)) = step {
            return Err(OdeError {
                kind: OdeErrorKind::NonFinite { quantity, t, x },
                partial: Box::new(out.solution),
            });
        }
        x.copy_from_slice(&xs);
        sol.stats.accepted_steps += 1;
        sol.push(t_next, &x);
        sol.step_times.push(t_next);
        out.u.push(u.clone());
    }
    Ok(out)
}

