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
    check_fixed_step_inputs(t0, x0, h)?;
    let mut out = SampledSolution::default();
    let sol = &mut out.solution;
    sol.stats.segments = 1;
    sol.push(t0, x0);
    sol.step_times.push(t0);
    let mut x = x0.to_vec();
    let mut u = vec![0.0; nu];
    let mut stages = Rk4Stages::new(x0.len());
    for k in 0..n_steps {
        let t = t0 + k as f64 * h;
        let t_next = t0 + (k + 1) as f64 * h;
        u.iter_mut().for_each(|v| *v = 0.0);
        controller(t, &x, &mut u);
        if let Err(fault) = stages.step(&mut f, t, t_next, &x, &u, &mut sol.stats.rhs_evals) {
            return Err(OdeError {
                kind: fault.into(),
                partial: Box::new(out.solution),
            });
        }
        x.copy_from_slice(&stages.xs);
        sol.stats.accepted_steps += 1;
        sol.push(t_next, &x);
        sol.step_times.push(t_next);
        out.u.push(u.clone());
    }
    Ok(out)
}

/// Checks the arguments of a fixed-step integration: `x0` not empty, `h`
/// finite and positive, `t0` finite, and `x0` finite (else a
/// [`NonFiniteQuantity::State`] at `t0`). The error keeps no samples.
fn check_fixed_step_inputs(t0: f64, x0: &[f64], h: f64) -> Result<(), OdeError> {
    if x0.is_empty() {
        return Err(invalid("empty initial state", OdeSolution::default()));
    }
    if !(h.is_finite() && h > 0.0 && t0.is_finite()) {
        return Err(invalid(
            "step h must be finite and positive, t0 finite",
            OdeSolution::default(),
        ));
    }
    if x0.iter().any(|v| !v.is_finite()) {
        return Err(OdeError {
            kind: OdeErrorKind::NonFinite {
                quantity: NonFiniteQuantity::State,
                t: t0,
                x: x0.to_vec(),
            },
            partial: Box::default(),
        });
    }
    Ok(())
}

/// The work arrays of a classical RK4 step: the stage derivatives `k1..k4`
/// and the stage state `xs`, which ends as the new state.
struct Rk4Stages {
    k: [Vec<f64>; 4],
    xs: Vec<f64>,
}

impl Rk4Stages {
    fn new(n: usize) -> Self {
        Self {
            k: [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            xs: vec![0.0; n],
        }
    }

    /// One RK4 step of `ẋ = f(t, x, u)` from `(t, x)` to `t_next` with the
    /// input `u` held, leaving the new state in `xs`; every call of `f` is
    /// counted in `rhs_evals`. Stops at the first non-finite stage state,
    /// derivative or new state.
    fn step<F>(
        &mut self,
        f: &mut F,
        t: f64,
        t_next: f64,
        x: &[f64],
        u: &[f64],
        rhs_evals: &mut usize,
    ) -> Result<(), Fault>
    where
        F: FnMut(f64, &[f64], &[f64], &mut [f64]),
    {
        let n = x.len();
        let hk = t_next - t;
        let [k1, k2, k3, k4] = &mut self.k;
        let xs = &mut self.xs;
        stage(f, t, x, u, k1, rhs_evals)?;
        for i in 0..n {
            xs[i] = x[i] + 0.5 * hk * k1[i];
        }
        stage(f, t + 0.5 * hk, xs, u, k2, rhs_evals)?;
        for i in 0..n {
            xs[i] = x[i] + 0.5 * hk * k2[i];
        }
        stage(f, t + 0.5 * hk, xs, u, k3, rhs_evals)?;
        for i in 0..n {
            xs[i] = x[i] + hk * k3[i];
        }
        stage(f, t_next, xs, u, k4, rhs_evals)?;
        for i in 0..n {
            xs[i] = x[i] + hk / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        if xs.iter().any(|v| !v.is_finite()) {
            return Err(Fault {
                quantity: NonFiniteQuantity::State,
                t: t_next,
                x: xs.clone(),
            });
        }
        Ok(())
    }
}

/// One stage derivative `k = f(t, x, u)` into a zeroed `k`, counted in
/// `rhs_evals`; a non-finite `x`, else a non-finite `k`, is a fault at
/// `(t, x)`.
fn stage<F>(
    f: &mut F,
    t: f64,
    x: &[f64],
    u: &[f64],
    k: &mut [f64],
    rhs_evals: &mut usize,
) -> Result<(), Fault>
where
    F: FnMut(f64, &[f64], &[f64], &mut [f64]),
{
    *rhs_evals += 1;
    k.iter_mut().for_each(|v| *v = 0.0);
    f(t, x, u, k);
    let quantity = if x.iter().any(|v| !v.is_finite()) {
        NonFiniteQuantity::State
    } else if k.iter().any(|v| !v.is_finite()) {
        NonFiniteQuantity::Derivative
    } else {
        return Ok(());
    };
    Err(Fault {
        quantity,
        t,
        x: x.to_vec(),
    })
}
