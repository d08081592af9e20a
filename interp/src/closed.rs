//! A closed chain at run time: the constrained accelerations and the
//! multipliers, the constraint residuals, and the projection onto the
//! constraint manifold.
//!
//! With r = Q − h, J = ∂φ/∂q and γ = −J̇·q̇, the equations
//! [M Jᵀ; J 0]·[q̈; λ] = [r; γ] are solved by M's Cholesky factor L and the
//! Schur complement S = J·M⁻¹·Jᵀ (symmetric positive definite when J has
//! full rank), without forming the indefinite augmented matrix:
//! a₀ = M⁻¹·r, Y = M⁻¹·Jᵀ, S·λ = J·a₀ − γ (by S's own Cholesky factor),
//! q̈ = a₀ − Y·λ. λᵢ has the unit J per unit of φᵢ (N for a length
//! constraint, N·m for an angle): the constraints add −Jᵀ·λ to Q.
//!
//! The Jacobians ∂f/∂x and ∂f/∂u of a closed chain are central
//! differences of `rhs` (relative step 1e-6, so about 1e-9 relative
//! error), not exact as for an open chain.

use lagrangen_derive::Derivation;

use crate::{Inner, RuntimeParams, Var, cholesky, solve};

/// The constraints' names, the unit of each multiplier (J per unit of φ)
/// and their descriptions.
pub(crate) fn constraint_vars(d: &Derivation) -> Vec<Var> {
    use lagrangen_derive::units::Dim;
    let dims = lagrangen_derive::model::dims::symbol_dims(&d.model);
    d.model
        .constraints
        .iter()
        .map(|c| {
            let unit = match lagrangen_derive::model::dims::dim_of(&c.src.expr, &dims) {
                Ok(phi) if Dim::ENERGY / phi == Dim::FORCE => "N".to_string(),
                Ok(phi) if Dim::ENERGY / phi == Dim::ENERGY => "N*m".to_string(),
                Ok(phi) => (Dim::ENERGY / phi).to_string().replace('·', "*"),
                Err(_) => String::new(),
            };
            Var::new(&c.name, &unit, &c.description)
        })
        .collect()
}

/// Cholesky factor of the full symmetric m×m matrix `s` in place (lower
/// triangle; the upper is left as it was).
fn cholesky_full(m: usize, s: &mut [f64]) {
    for i in 0..m {
        for j in 0..=i {
            let mut v = s[i * m + j];
            for k in 0..j {
                v -= s[i * m + k] * s[j * m + k];
            }
            s[i * m + j] = if i == j { v.sqrt() } else { v / s[j * m + j] };
        }
    }
}

/// Solves the m×m system a·x = b in place by Gaussian elimination with
/// partial pivoting (`a` is overwritten).
fn solve_general(m: usize, a: &mut [f64], b: &mut [f64]) {
    for c in 0..m {
        let p = (c..m).max_by(|&x, &y| a[x * m + c].abs().total_cmp(&a[y * m + c].abs())).unwrap_or(c);
        if p != c {
            for k in 0..m {
                a.swap(c * m + k, p * m + k);
            }
            b.swap(c, p);
        }
        for r in c + 1..m {
            let f = a[r * m + c] / a[c * m + c];
            for k in c..m {
                a[r * m + k] -= f * a[c * m + k];
            }
            b[r] -= f * b[c];
        }
    }
    for c in (0..m).rev() {
        let s: f64 = (c + 1..m).map(|k| a[c * m + k] * b[k]).sum();
        b[c] = (b[c] - s) / a[c * m + c];
    }
}

impl Inner {
    /// The number of constraints.
    pub(crate) fn nc(&self) -> usize {
        self.program.constraints.len()
    }

    /// f = [q̇, q̈] of a closed chain into `f`, and λ into `lambda` when given.
    pub(crate) fn closed_rhs(&self, x: &[f64], u: &[f64], p: &RuntimeParams, f: &mut [f64], lambda: Option<&mut [f64]>) {
        let (n, m) = (self.nq, self.nc());
        self.with_prepared(p, n * n + m * n + m * m + m, |regs, work| {
            self.tape.run(&self.closed_rhs, x, u, &p.values, regs);
            let (l, rest) = work.split_at_mut(n * n);
            let (y, rest) = rest.split_at_mut(m * n);
            let (s, lam) = rest.split_at_mut(m * m);
            let pr = &self.program;
            cholesky(self, regs, l);
            let acc = &mut f[n..];
            for (a, &r) in acc.iter_mut().zip(&pr.r) {
                *a = regs[r];
            }
            solve(n, l, acc);
            for i in 0..m {
                let yi = &mut y[i * n..(i + 1) * n];
                for (v, &id) in yi.iter_mut().zip(&pr.constraint_jacobian[i]) {
                    *v = regs[id];
                }
                solve(n, l, yi);
            }
            for i in 0..m {
                let ji = &pr.constraint_jacobian[i];
                for j in 0..m {
                    s[i * m + j] = (0..n).map(|k| regs[ji[k]] * y[j * n + k]).sum();
                }
                // J·a₀ − γ with γ = −J̇·q̇.
                lam[i] = (0..n).map(|k| regs[ji[k]] * acc[k]).sum::<f64>() + regs[pr.constraint_bias[i]];
            }
            cholesky_full(m, s);
            solve(m, s, lam);
            for (i, &li) in lam.iter().enumerate() {
                for k in 0..n {
                    acc[k] -= y[i * n + k] * li;
                }
            }
            f[..n].copy_from_slice(&x[n..]);
            if let Some(out) = lambda {
                out.copy_from_slice(lam);
            }
        });
    }

    /// f, and ∂f/∂x, ∂f/∂u by central differences of [`Inner::closed_rhs`].
    pub(crate) fn closed_jacobians(&self, x: &[f64], u: &[f64], p: &RuntimeParams, f: &mut [f64], jx: &mut [f64], ju: &mut [f64]) {
        let nx = 2 * self.nq;
        let nu = self.nu;
        self.closed_rhs(x, u, p, f, None);
        let (mut up, mut down) = (vec![0.0; nx], vec![0.0; nx]);
        let mut xs = x.to_vec();
        for k in 0..nx {
            let h = 1e-6 * (1.0 + x[k].abs());
            xs[k] = x[k] + h;
            self.closed_rhs(&xs, u, p, &mut up, None);
            xs[k] = x[k] - h;
            self.closed_rhs(&xs, u, p, &mut down, None);
            xs[k] = x[k];
            for i in 0..nx {
                jx[i * nx + k] = (up[i] - down[i]) / (2.0 * h);
            }
        }
        let mut us = u.to_vec();
        for j in 0..nu {
            let h = 1e-6 * (1.0 + u[j].abs());
            us[j] = u[j] + h;
            self.closed_rhs(x, &us, p, &mut up, None);
            us[j] = u[j] - h;
            self.closed_rhs(x, &us, p, &mut down, None);
            us[j] = u[j];
            for i in 0..nx {
                ju[i * nu + j] = (up[i] - down[i]) / (2.0 * h);
            }
        }
    }

    /// φ(q) into `phi` and J (row-major m×n) into `jac` at x.
    fn closure_at(&self, x: &[f64], p: &RuntimeParams, phi: &mut [f64], jac: &mut [f64]) {
        let n = self.nq;
        self.with_prepared(p, 0, |regs, _| {
            self.tape.run(&self.closure, x, &[], &p.values, regs);
            for (i, (v, &id)) in phi.iter_mut().zip(&self.program.constraints).enumerate() {
                *v = regs[id];
                for k in 0..n {
                    jac[i * n + k] = regs[self.program.constraint_jacobian[i][k]];
                }
            }
        });
    }

    /// φ(q), then J·q̇, into `out`.
    pub(crate) fn residuals(&self, x: &[f64], p: &RuntimeParams, out: &mut [f64]) {
        let (n, m) = (self.nq, self.nc());
        let mut jac = vec![0.0; m * n];
        let (phi, jqd) = out.split_at_mut(m);
        self.closure_at(x, p, phi, &mut jac);
        for i in 0..m {
            jqd[i] = (0..n).map(|k| jac[i * n + k] * x[n + k]).sum();
        }
    }

    /// The projection of [`lagrangen_runtime::Mechanism::project`].
    pub(crate) fn project(&self, x: &mut [f64], p: &RuntimeParams) -> bool {
        let (n, m) = (self.nq, self.nc());
        if m == 0 {
            return true;
        }
        let dep = &self.dependent;
        let (mut phi, mut jac, mut a) = (vec![0.0; m], vec![0.0; m * n], vec![0.0; m * m]);
        let mut converged = false;
        for _ in 0..50 {
            self.closure_at(x, p, &mut phi, &mut jac);
            for i in 0..m {
                for (c, &k) in dep.iter().enumerate() {
                    a[i * m + c] = jac[i * n + k];
                }
            }
            solve_general(m, &mut a, &mut phi);
            let mut step: f64 = 0.0;
            for (c, &k) in dep.iter().enumerate() {
                x[k] -= phi[c];
                step = step.max(phi[c].abs() / (1.0 + x[k].abs()));
            }
            if !step.is_finite() {
                return false;
            }
            if step <= 1e-15 {
                converged = true;
                break;
            }
        }
        // A last evaluation at the converged q for the velocities; one more
        // iteration's step is below the rounding of q.
        self.closure_at(x, p, &mut phi, &mut jac);
        let mut v = vec![0.0; m];
        for i in 0..m {
            for (c, &k) in dep.iter().enumerate() {
                a[i * m + c] = jac[i * n + k];
            }
            v[i] = -(0..n).filter(|k| !dep.contains(k)).map(|k| jac[i * n + k] * x[n + k]).sum::<f64>();
        }
        solve_general(m, &mut a, &mut v);
        for (c, &k) in dep.iter().enumerate() {
            x[n + k] = v[c];
        }
        converged || phi.iter().all(|r| r.abs() <= 1e-12)
    }
}
