//! Radau IIA with 3 stages (order 5, L-stable), simplified Newton with the
//! user's Jacobian, after Hairer & Wanner, *Solving ODEs II*, and RADAU5.

use super::*;

// ----------------------------------------------------------------------------------
// Radau IIA, 3 stages, order 5 (after Hairer & Wanner, Solving ODEs II, and RADAU5)
// ----------------------------------------------------------------------------------

mod rd5 {
    const S6: f64 = 2.449_489_742_783_178; // √6
    pub const C1: f64 = (4.0 - S6) / 10.0;
    pub const C2: f64 = (4.0 + S6) / 10.0;
    pub const C1M1: f64 = C1 - 1.0;
    pub const C2M1: f64 = C2 - 1.0;
    pub const C1MC2: f64 = C1 - C2;
    /// Butcher matrix of Radau IIA (order 5).
    pub const A: [[f64; 3]; 3] = [
        [
            (88.0 - 7.0 * S6) / 360.0,
            (296.0 - 169.0 * S6) / 1800.0,
            (-2.0 + 3.0 * S6) / 225.0,
        ],
        [
            (296.0 + 169.0 * S6) / 1800.0,
            (88.0 + 7.0 * S6) / 360.0,
            (-2.0 - 3.0 * S6) / 225.0,
        ],
        [(16.0 - S6) / 36.0, (16.0 + S6) / 36.0, 1.0 / 9.0],
    ];
    /// Error-estimate coefficients (RADAU5: DD1, DD2, DD3).
    pub const DD1: f64 = -(13.0 + 7.0 * S6) / 3.0;
    pub const DD2: f64 = (-13.0 + 7.0 * S6) / 3.0;
    pub const DD3: f64 = -1.0 / 3.0;
}

pub(super) struct Radau5 {
    // settings
    rtol: f64,
    atol: f64,
    h0: Option<f64>,
    h_max_opt: Option<f64>,
    h_max: f64,
    fnewt: f64,
    u1: f64,
    // state
    n: usize,
    t_end: f64,
    t: f64,
    t_prev: f64,
    h: f64,
    h_old: f64,
    y: Vec<f64>,
    f0: Vec<f64>,
    z: Vec<f64>, // 3n stage increments
    cont: [Vec<f64>; 4],
    has_cont: bool,
    jac: DMatrix<f64>,
    jac_fresh: bool,
    need_jac: bool,
    lu_newton: Option<LU<f64, Dyn, Dyn>>,
    lu_err: Option<LU<f64, Dyn, Dyn>>,
    h_lu: f64,
    first: bool,
    reject: bool,
    faccon: f64,
    theta: f64,
    hacc: f64,
    erracc: f64,
    n_accepted: usize,
    n_singular: usize,
}

impl Radau5 {
    const NIT: usize = 7;
    const SAFE: f64 = 0.9;
    const THET: f64 = 0.001;
    const FACL: f64 = 5.0;
    const FACR: f64 = 0.125;
    const QUOT1: f64 = 1.0;
    const QUOT2: f64 = 1.2;

    pub(super) fn new(opts: &AdaptiveOptions, n: usize) -> Self {
        // Tolerance mapping as in RADAU5.
        let rtol = 0.1 * opts.rtol.powf(2.0 / 3.0);
        let atol = rtol * (opts.atol / opts.rtol);
        let uround = f64::EPSILON / 2.0;
        let fnewt = (10.0 * uround / rtol).max(0.03f64.min(rtol.sqrt()));
        // u1 = 1/γ, γ the real eigenvalue of A.
        let cbrt81 = 81f64.cbrt();
        let cbrt9 = 9f64.cbrt();
        let u1 = 30.0 / (6.0 + cbrt81 - cbrt9);
        Self {
            rtol,
            atol,
            h0: opts.h0,
            h_max_opt: opts.h_max,
            h_max: f64::INFINITY,
            fnewt,
            u1,
            n,
            t_end: 0.0,
            t: 0.0,
            t_prev: 0.0,
            h: 0.0,
            h_old: 0.0,
            y: vec![0.0; n],
            f0: vec![0.0; n],
            z: vec![0.0; 3 * n],
            cont: [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            has_cont: false,
            jac: DMatrix::zeros(n, n),
            jac_fresh: false,
            need_jac: true,
            lu_newton: None,
            lu_err: None,
            h_lu: f64::NAN,
            first: true,
            reject: false,
            faccon: 1.0,
            theta: 1.0,
            hacc: 0.0,
            erracc: 0.0,
            n_accepted: 0,
            n_singular: 0,
        }
    }

    /// Error weights `sk_i = atol + rtol·|y_i|` at the start of the step.
    fn scal(&self) -> Vec<f64> {
        self.y
            .iter()
            .map(|v| self.atol + self.rtol * v.abs())
            .collect()
    }

    /// Unexpected step rejection (Newton failure, singular or non-finite
    /// solve): halves the step and retries, with a fresh Jacobian if the
    /// current one is old.
    fn unexpected_rejection(&mut self) -> Rejected {
        self.h *= 0.5;
        self.reject = true;
        if !self.jac_fresh {
            self.need_jac = true;
        }
        Rejected
    }

    /// Factorizes `I − h (A ⊗ J)` and `(u1/h) I − J`; `false` if singular.
    fn factorize(&mut self) -> bool {
        let n = self.n;
        let h = self.h;
        let mut m = DMatrix::<f64>::identity(3 * n, 3 * n);
        for (bi, arow) in rd5::A.iter().enumerate() {
            for (bj, &aij) in arow.iter().enumerate() {
                for r in 0..n {
                    for c in 0..n {
                        m[(bi * n + r, bj * n + c)] -= h * aij * self.jac[(r, c)];
                    }
                }
            }
        }
        let mut e1 = -self.jac.clone();
        for i in 0..n {
            e1[(i, i)] += self.u1 / h;
        }
        let lu_n = m.lu();
        let lu_e = e1.lu();
        self.h_lu = h;
        let ok = lu_n.is_invertible() && lu_e.is_invertible();
        self.lu_newton = Some(lu_n);
        self.lu_err = Some(lu_e);
        ok
    }

    /// Brings the iteration matrices up to date for a step of size `h` from
    /// `(t, y)`: evaluates `J = ∂f/∂y (t, y)` when a new Jacobian is needed,
    /// and refactorizes the simplified-Newton matrix `I − h (A ⊗ J)` and the
    /// error-estimate matrix `(u1/h) I − J` (`u1 = 1/γ`, `γ` the real
    /// eigenvalue of `A`) when `J` or `h` changed since the last
    /// factorization.
    ///
    /// Returns the number of LU factorizations done (0 or 2), or the rejected
    /// attempt (a fault in the Jacobian, or a singular matrix: `h` halved);
    /// fails after 5 singular matrices in a row.
    fn update_iteration_matrices<F, J>(
        &mut self,
        sys: &System<F, J>,
    ) -> Result<Result<usize, Attempt>, OdeErrorKind>
    where
        F: FnMut(&Segment, f64, &[f64], &mut [f64]),
        J: FnMut(&Segment, f64, &[f64], &mut DMatrix<f64>),
    {
        let t = self.t;
        let mut lu_count = 0;
        if self.need_jac {
            let mut jm = std::mem::replace(&mut self.jac, DMatrix::zeros(0, 0));
            sys.jacobian_into(t, &self.y, &mut jm);
            self.jac = jm;
            self.jac_fresh = true;
            self.need_jac = false;
            self.h_lu = f64::NAN;
            if sys.faulted() {
                return Ok(Err(rejected(0)));
            }
        }
        if self.h != self.h_lu || self.lu_newton.is_none() {
            lu_count += 2;
            if !self.factorize() {
                self.n_singular += 1;
                if self.n_singular >= 5 {
                    return Err(OdeErrorKind::Method {
                        t,
                        message: "singular iteration matrix in Radau IIA (5 times in a row)".into(),
                    });
                }
                let Rejected = self.unexpected_rejection();
                return Ok(Err(rejected(lu_count)));
            }
            self.n_singular = 0;
        }
        Ok(Ok(lu_count))
    }

    /// Starting values of the stage increments `z_i = Y_i − y ≈ u(t + c_i h) − y`
    /// (`c_3 = 1`): the collocation polynomial `u` of the last accepted step,
    /// extrapolated to `s = c_i h / h_old` past its end, or `Z = 0` until a
    /// step of the segment has been accepted (no polynomial yet).
    fn starting_values(&mut self) {
        use rd5::*;
        let n = self.n;
        let h = self.h;
        if self.first || !self.has_cont {
            self.z.iter_mut().for_each(|v| *v = 0.0);
        } else {
            let c3q = h / self.h_old;
            let cq = [C1 * c3q, C2 * c3q, c3q];
            for (s, &q) in cq.iter().enumerate() {
                for i in 0..n {
                    let (ak1, ak2, ak3) = (self.cont[1][i], self.cont[2][i], self.cont[3][i]);
                    self.z[s * n + i] = q * (ak1 + (q - C2M1) * (ak2 + (q - C1M1) * ak3));
                }
            }
        }
    }

    /// Evaluates `F(Z) = (f(t + c_i h, y + z_i))_i` into `fz` (with `ys` as
    /// scratch) and returns the Newton right-hand side `h (A ⊗ I) F(Z) − Z`;
    /// `None` after a fault in `f`.
    fn stage_residual<F, J>(
        &self,
        sys: &System<F, J>,
        tc: &[f64; 3],
        fz: &mut [f64],
        ys: &mut [f64],
    ) -> Option<DVector<f64>>
    where
        F: FnMut(&Segment, f64, &[f64], &mut [f64]),
        J: FnMut(&Segment, f64, &[f64], &mut DMatrix<f64>),
    {
        use rd5::*;
        let n = self.n;
        let h = self.h;
        for s in 0..3 {
            for (i, v) in ys.iter_mut().enumerate() {
                *v = self.y[i] + self.z[s * n + i];
            }
            sys.rhs(tc[s], ys, &mut fz[s * n..(s + 1) * n]);
        }
        if sys.faulted() {
            return None;
        }
        // rhs = −(Z − h (A ⊗ I) F)
        let mut rhs = DVector::<f64>::zeros(3 * n);
        for s in 0..3 {
            for i in 0..n {
                let af: f64 = (0..3).map(|q| A[s][q] * fz[q * n + i]).sum();
                rhs[s * n + i] = h * af - self.z[s * n + i];
            }
        }
        Some(rhs)
    }

    /// Simplified Newton iteration on the stage equations
    /// `Z − h (A ⊗ I) F(Z) = 0`: `(I − h A ⊗ J) ΔZᵏ = h (A ⊗ I) F(Zᵏ) − Zᵏ`,
    /// `Zᵏ⁺¹ = Zᵏ + ΔZᵏ`, with the contraction rate `Θₖ = ‖ΔZᵏ‖/‖ΔZᵏ⁻¹‖`
    /// (geometric mean of the last two from `k = 3`) and `η = Θ/(1 − Θ)`,
    /// converged when `η ‖ΔZᵏ‖ ≤ κ` (`fnewt`); `η` starts from the last step's
    /// value, `max(η_old, uround)^0.8`. Norms are RMS norms weighted by `scal`.
    ///
    /// Returns the number of iterations, or `Rejected` when the iteration
    /// diverges (`Θ ≥ 0.99`), fails within `NIT` iterations or meets a
    /// singular or non-finite solve (`h` halved), when it is predicted too slow
    /// to converge within `NIT` (`Θ^(NIT−1−k) η ‖ΔZᵏ‖ > κ`: `h` reduced by
    /// `0.8·q^(−1/(4+NIT−1−k))`), or after a fault in `f`.
    fn newton<F, J>(&mut self, sys: &System<F, J>, scal: &[f64]) -> Result<usize, Rejected>
    where
        F: FnMut(&Segment, f64, &[f64], &mut [f64]),
        J: FnMut(&Segment, f64, &[f64], &mut DMatrix<f64>),
    {
        use rd5::*;
        let n = self.n;
        let t = self.t;
        let h = self.h;
        let scal3: Vec<f64> = (0..3 * n).map(|i| scal[i % n]).collect();
        self.faccon = self.faccon.max(f64::EPSILON / 2.0).powf(0.8);
        self.theta = Self::THET.abs();
        let lu_newton = self.lu_newton.as_ref().expect("factorized");
        let mut newt = 0usize;
        let mut dynold = 0.0f64;
        let mut thqold = 0.0f64;
        let mut fz = vec![0.0; 3 * n];
        let mut ys = vec![0.0; n];
        let tc = [t + C1 * h, t + C2 * h, t + h];
        loop {
            if newt >= Self::NIT {
                return Err(self.unexpected_rejection());
            }
            let rhs = self
                .stage_residual(sys, &tc, &mut fz, &mut ys)
                .ok_or(Rejected)?;
            let Some(dz) = lu_newton.solve(&rhs) else {
                return Err(self.unexpected_rejection());
            };
            newt += 1;
            let dyno = rms_scaled(dz.as_slice(), &scal3);
            if !dyno.is_finite() {
                return Err(self.unexpected_rejection());
            }
            if newt > 1 && newt < Self::NIT {
                let thq = dyno / dynold;
                self.theta = if newt == 2 {
                    thq
                } else {
                    (thq * thqold).sqrt()
                };
                thqold = thq;
                if self.theta < 0.99 {
                    self.faccon = self.theta / (1.0 - self.theta);
                    let remaining = (Self::NIT - 1 - newt) as i32;
                    let dyth = self.faccon * dyno * self.theta.powi(remaining) / self.fnewt;
                    if dyth >= 1.0 {
                        // Convergence too slow for this step: shrink it.
                        let qnewt = dyth.clamp(1e-4, 20.0);
                        let hhfac = 0.8 * qnewt.powf(-1.0 / (4.0 + remaining as f64));
                        self.h *= hhfac;
                        self.reject = true;
                        return Err(Rejected);
                    }
                } else {
                    return Err(self.unexpected_rejection());
                }
            }
            dynold = dyno.max(f64::EPSILON / 2.0);
            for (zi, dzi) in self.z.iter_mut().zip(dz.iter()) {
                *zi += dzi;
            }
            if self.faccon * dyno <= self.fnewt {
                return Ok(newt);
            }
        }
    }

    /// Hairer's error estimate of the converged stages,
    /// `e = ((u1/h) I − J)⁻¹ (f(t, y) + (DD1 z1 + DD2 z2 + DD3 z3)/h)`, and its
    /// RMS norm weighted by `scal` (at least 1e-10). On a segment's first step
    /// or after a rejection, an estimate `≥ 1` is replaced by the one with
    /// `f(t, y + e)` in place of `f(t, y)` (one more `f` evaluation), which
    /// stays bounded for very stiff components (Hairer & Wanner IV.8).
    ///
    /// `Rejected` after a fault in `f`, or (`h` halved) on a singular solve or
    /// a non-finite estimate.
    fn error_estimate<F, J>(&mut self, sys: &System<F, J>, scal: &[f64]) -> Result<f64, Rejected>
    where
        F: FnMut(&Segment, f64, &[f64], &mut [f64]),
        J: FnMut(&Segment, f64, &[f64], &mut DMatrix<f64>),
    {
        use rd5::*;
        let n = self.n;
        let t = self.t;
        let h = self.h;
        let lu_err = self.lu_err.as_ref().expect("factorized");
        let f2: Vec<f64> = (0..n)
            .map(|i| (DD1 * self.z[i] + DD2 * self.z[n + i] + DD3 * self.z[2 * n + i]) / h)
            .collect();
        let estimate = |base: &[f64]| -> Option<(DVector<f64>, f64)> {
            let v = DVector::from_iterator(n, (0..n).map(|i| base[i] + f2[i]));
            let e = lu_err.solve(&v)?;
            let err = rms_scaled(e.as_slice(), scal).max(1e-10);
            Some((e, err))
        };
        let Some((e, mut err)) = estimate(&self.f0) else {
            return Err(self.unexpected_rejection());
        };
        if err >= 1.0 && (self.first || self.reject) {
            let yt: Vec<f64> = (0..n).map(|i| self.y[i] + e[i]).collect();
            let mut f1 = vec![0.0; n];
            sys.rhs(t, &yt, &mut f1);
            if sys.faulted() {
                return Err(Rejected);
            }
            match estimate(&f1) {
                Some((_, e2)) => err = e2,
                None => return Err(self.unexpected_rejection()),
            }
        }
        if !err.is_finite() {
            return Err(self.unexpected_rejection());
        }
        Ok(err)
    }

    /// The step-size quotient `h/h_new` of the classical controller,
    /// `h_new = fac·h·err^(−1/4)` kept within `[h/FACL, h/FACR]`, with the safety
    /// factor `fac = min(SAFE, SAFE (1 + 2 NIT)/(newt + 2 NIT))` lowered when
    /// Newton needed `newt` iterations.
    fn step_quotient(err: f64, newt: usize) -> f64 {
        let cfac = Self::SAFE * (1.0 + 2.0 * Self::NIT as f64);
        let fac = Self::SAFE.min(cfac / (newt as f64 + 2.0 * Self::NIT as f64));
        (err.powf(0.25) / fac).clamp(Self::FACR, Self::FACL)
    }

    /// Accepts the step of size `h = self.h` with error `err` and step
    /// quotient `quot` (see [`Self::step_quotient`]): advances `(t, y)` to
    /// `(t + h, y + z3)` (exactly onto the segment end when within rounding of
    /// it), stores the collocation polynomial for dense output, evaluates
    /// `f(t + h, y + z3)` for the next step and proposes the next step size.
    fn accept_step<F, J>(&mut self, sys: &System<F, J>, err: f64, quot: f64)
    where
        F: FnMut(&Segment, f64, &[f64], &mut [f64]),
        J: FnMut(&Segment, f64, &[f64], &mut DMatrix<f64>),
    {
        let t = self.t;
        let h = self.h;
        self.first = false;
        self.n_accepted += 1;
        let h_new = self.predictive_step(err, quot);
        let t_new = step_end(t, h, self.t_end);
        self.update_solution();
        self.has_cont = true;
        self.h_old = h;
        self.t_prev = t;
        self.t = t_new;
        self.jac_fresh = false;
        let mut f0 = std::mem::take(&mut self.f0);
        sys.rhs(t_new, &self.y, &mut f0);
        self.f0 = f0;
        self.plan_next_step(h, h_new);
    }

    /// Next step size after an accepted step of size `h = self.h`: `h/quot`,
    /// or from the second accepted step of a segment the smaller of that and
    /// Gustafsson's predictive proposal
    /// `h_new = SAFE·h·(h/h_acc)·(err_acc/err²)^(1/4)` (clamped like `quot`),
    /// `h_acc`, `err_acc` being the size and error of the previous accepted
    /// step; records `h` and `max(err, 1e-2)` for the next one.
    fn predictive_step(&mut self, err: f64, quot: f64) -> f64 {
        let h = self.h;
        let mut quot = quot;
        let mut h_new = h / quot;
        if self.n_accepted > 1 {
            // Predictive controller of Gustafsson.
            let facgus = ((self.hacc / h) * (err * err / self.erracc).powf(0.25) / Self::SAFE)
                .clamp(Self::FACR, Self::FACL);
            quot = quot.max(facgus);
            h_new = h / quot;
        }
        self.hacc = h;
        self.erracc = err.max(1e-2);
        h_new
    }

    /// New state `y + z3` and the collocation polynomial of the step in
    /// Newton form in `s = (t − t_new)/h ∈ [−1, 0]`,
    /// `u(s) = y_new + s (c1 + (s − (c2 − 1)) (c2 + (s − (c1 − 1)) c3))`,
    /// interpolating `y_old` at `s = −1` and `y_old + z_i` at `s = c_i − 1`
    /// (divided differences as in RADAU5's `CONT`).
    fn update_solution(&mut self) {
        use rd5::*;
        let n = self.n;
        for i in 0..n {
            let (z1, z2, z3) = (self.z[i], self.z[n + i], self.z[2 * n + i]);
            self.y[i] += z3;
            let c1 = (z2 - z3) / C2M1;
            let ak = (z1 - z2) / C1MC2;
            let acont3 = (ak - z1 / C1) / C2;
            let c2 = (ak - c1) / C1M1;
            self.cont[0][i] = self.y[i];
            self.cont[1][i] = c1;
            self.cont[2][i] = c2;
            self.cont[3][i] = c2 - acont3;
        }
    }

    /// Sets the size of the next step after an accepted step of size `h`:
    /// `h_new` limited to `h_max` (and to `h` right after a rejection); `h`,
    /// the Jacobian and the LU factors are kept when Newton converged fast
    /// (`Θ ≤ THET`) and `h_new/h ∈ [QUOT1, QUOT2]`, otherwise `h = h_new` and
    /// a new Jacobian is requested unless `Θ ≤ THET`.
    fn plan_next_step(&mut self, h: f64, h_new: f64) {
        let mut h_new = h_new.min(self.h_max);
        if self.reject {
            h_new = h_new.min(h);
        }
        self.reject = false;
        let qt = h_new / h;
        if self.theta <= Self::THET && (Self::QUOT1..=Self::QUOT2).contains(&qt) {
            // Keep h, Jacobian and LU.
        } else {
            self.h = h_new;
            if self.theta > Self::THET {
                self.need_jac = true;
            }
        }
    }

    /// Rejects the step by the error test (`err ≥ 1`): the next attempt uses
    /// `h/quot`, or `h/10` while no step of the segment has been accepted, with
    /// a fresh Jacobian if the current one is old.
    fn reject_step(&mut self, quot: f64) {
        self.reject = true;
        if self.first {
            self.h *= 0.1;
        } else {
            self.h /= quot;
        }
        if !self.jac_fresh {
            self.need_jac = true;
        }
    }
}

/// A step attempt ended rejected (`h` and the Jacobian flags already set for
/// the retry), or a fault was recorded in the system (which ends the
/// integration).
struct Rejected;

/// A rejected attempt after `lu` LU factorizations.
fn rejected(lu: usize) -> Attempt {
    Attempt {
        accepted: false,
        lu,
    }
}

impl<F, J> Stepper<F, J> for Radau5
where
    F: FnMut(&Segment, f64, &[f64], &mut [f64]),
    J: FnMut(&Segment, f64, &[f64], &mut DMatrix<f64>),
{
    fn start(
        &mut self,
        sys: &System<F, J>,
        a: f64,
        b: f64,
        x: &[f64],
    ) -> Result<usize, OdeErrorKind> {
        let n = self.n;
        self.t = a;
        self.t_prev = a;
        self.t_end = b;
        self.y.copy_from_slice(x);
        self.h_max = self.h_max_opt.unwrap_or(f64::INFINITY).min(b - a);
        sys.rhs(a, x, &mut self.f0);
        self.h = match self.h0 {
            Some(h) => h.min(self.h_max),
            None => initial_step(sys, a, x, &self.f0, 5.0, self.rtol, self.atol, self.h_max),
        };
        self.z = vec![0.0; 3 * n];
        self.has_cont = false;
        self.need_jac = true;
        self.jac_fresh = false;
        self.lu_newton = None;
        self.lu_err = None;
        self.h_lu = f64::NAN;
        self.first = true;
        self.reject = false;
        self.faccon = 1.0;
        self.theta = 1.0;
        self.n_accepted = 0;
        self.n_singular = 0;
        Ok(0)
    }

    /// One Radau IIA step of size `h` from `(t, y)`: iteration matrices,
    /// starting values, simplified Newton, error estimate, then acceptance or
    /// rejection with the next step size.
    fn attempt(&mut self, sys: &System<F, J>) -> Result<Attempt, OdeErrorKind> {
        let t = self.t;
        check_step_size(t, self.h, self.t_end)?;
        let lu = match self.update_iteration_matrices(sys)? {
            Ok(lu) => lu,
            Err(attempt) => return Ok(attempt),
        };
        let scal = self.scal();
        self.starting_values();
        let Ok(newt) = self.newton(sys, &scal) else {
            return Ok(rejected(lu));
        };
        let Ok(err) = self.error_estimate(sys, &scal) else {
            return Ok(rejected(lu));
        };
        let quot = Self::step_quotient(err, newt);
        if err < 1.0 {
            self.accept_step(sys, err, quot);
            Ok(Attempt { accepted: true, lu })
        } else {
            self.reject_step(quot);
            Ok(rejected(lu))
        }
    }

    fn t(&self) -> f64 {
        self.t
    }
    fn y(&self) -> &[f64] {
        &self.y
    }
    fn t_prev(&self) -> f64 {
        self.t_prev
    }
    fn h(&self) -> f64 {
        self.h
    }
    fn set_h(&mut self, h: f64) {
        self.h = h;
    }
    fn dense(&mut self, t: f64) -> Result<Vec<f64>, OdeErrorKind> {
        use rd5::*;
        let s = ((t - self.t) / self.h_old).clamp(-1.0, 0.0);
        let c = &self.cont;
        Ok((0..self.n)
            .map(|i| c[0][i] + s * (c[1][i] + (s - C2M1) * (c[2][i] + (s - C1M1) * c[3][i])))
            .collect())
    }
}
