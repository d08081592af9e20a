//! Dormand–Prince 8(5,3) with dense output of order 7, after Hairer,
//! Nørsett & Wanner, *Solving ODEs I*, and their code DOP853.

use super::dop853_tableau::{DOP853, Dop853Tableau};
use super::explicit::{ACCEPTED, ExplicitState, REJECTED, finite_error};
use super::*;

// ----------------------------------------------------------------------------------
// DOP853 (after Hairer's DOP853; coefficients transcribed from dop853.f, see dop853_tableau)
// ----------------------------------------------------------------------------------

/// DOP853's stepper: the shared explicit state, the tableau, the stages and
/// the dense-output coefficients of the last accepted step.
pub(super) struct Dop853 {
    state: ExplicitState,
    tab: &'static Dop853Tableau,
    /// Grid output was requested: accepted steps prepare the dense output.
    dense_wanted: bool,
    /// 12 stages, f at the new point (index 12), 3 dense-output stages (13..16).
    k: Vec<Vec<f64>>,
    /// Coefficients of the order-7 continuous extension (CONTD8).
    cont: [Vec<f64>; 8],
}

impl Dop853 {
    const SAFE: f64 = 0.9;
    const FAC_MIN: f64 = 0.333;
    const FAC_MAX: f64 = 6.0;

    pub(super) fn new(opts: &AdaptiveOptions) -> Self {
        Self {
            state: ExplicitState::new(opts),
            tab: &DOP853,
            dense_wanted: matches!(opts.output, Output::Grid(_)),
            k: Vec::new(),
            cont: Default::default(),
        }
    }

    /// `ys = y + h Σ_{j<i} a[i][j] k[j]`.
    fn stage_state(&mut self, i: usize, h: f64) {
        let n = self.state.y.len();
        for (m, v) in self.state.ys.iter_mut().enumerate().take(n) {
            let mut acc = 0.0;
            for j in 0..i {
                let aij = self.tab.a[i][j];
                if aij != 0.0 {
                    acc += aij * self.k[j][m];
                }
            }
            *v = self.state.y[m] + h * acc;
        }
    }

    /// Stages 2 to 12 of a step of size `h` from `(t, y)` ending at `t_new`,
    /// the order-8 solution `y1` and `k[12] = f(t_new, y1)`. Returns the
    /// increment direction `Σ b_j k_j` (`y1 = y + h Σ b_j k_j`).
    fn stages<F, J>(&mut self, sys: &System<F, J>, t_new: f64) -> Vec<f64>
    where
        F: FnMut(&Segment, f64, &[f64], &mut [f64]),
        J: FnMut(&Segment, f64, &[f64], &mut DMatrix<f64>),
    {
        let n = self.state.y.len();
        let (t, h) = (self.state.t, self.state.h);
        for i in 1..12 {
            self.stage_state(i, h);
            let ti = if i == 11 {
                t_new
            } else {
                t + self.tab.c[i] * h
            };
            sys.rhs(ti, &self.state.ys, &mut self.k[i]);
        }
        let mut yseg = vec![0.0; n];
        for (m, v) in yseg.iter_mut().enumerate() {
            *v = (0..12).map(|j| self.tab.b[j] * self.k[j][m]).sum();
            self.state.y1[m] = self.state.y[m] + h * *v;
        }
        sys.rhs(t_new, &self.state.y1, &mut self.k[12]);
        yseg
    }

    /// DOP853's error measure for a step of size `h` with increment
    /// direction `yseg`: the 5th-order estimate (`er`) damped by the
    /// 3rd-order one (`bh`), `h·S₅ / √(n (S₅ + 0.01 S₃))` with `S₅`, `S₃`
    /// the sums over components of their squared scaled errors (a zero
    /// denominator taken as `n`).
    fn error_norm(&self, yseg: &[f64]) -> f64 {
        let n = self.state.y.len();
        let h = self.state.h;
        let (er, bh) = (&self.tab.er, &self.tab.bh);
        let (mut err, mut err2) = (0.0, 0.0);
        for (m, &seg) in yseg.iter().enumerate() {
            let sk = self.state.error_scale(m);
            let e3 = seg - (0..12).map(|j| bh[j] * self.k[j][m]).sum::<f64>();
            let e5: f64 = (0..12).map(|j| er[j] * self.k[j][m]).sum();
            err2 += (e3 / sk).powi(2);
            err += (e5 / sk).powi(2);
        }
        let mut deno = err + 0.01 * err2;
        if deno <= 0.0 {
            deno = 1.0;
        }
        h * err * (1.0 / (n as f64 * deno)).sqrt()
    }

    /// The three extra stages of the 7th-order continuous extension, and
    /// its coefficients for the step from `y` to `y1` (before they are
    /// swapped). Leaves the coefficients alone if a stage faulted.
    fn dense_output<F, J>(&mut self, sys: &System<F, J>)
    where
        F: FnMut(&Segment, f64, &[f64], &mut [f64]),
        J: FnMut(&Segment, f64, &[f64], &mut DMatrix<f64>),
    {
        let (t, h) = (self.state.t, self.state.h);
        for i in 13..16 {
            self.stage_state(i, h);
            sys.rhs(t + self.tab.c[i] * h, &self.state.ys, &mut self.k[i]);
        }
        if sys.faulted() {
            return;
        }
        let d = &self.tab.d;
        let (y, y1) = (&self.state.y, &self.state.y1);
        for m in 0..y.len() {
            let ydiff = y1[m] - y[m];
            let bspl = h * self.k[0][m] - ydiff;
            self.cont[0][m] = y[m];
            self.cont[1][m] = ydiff;
            self.cont[2][m] = bspl;
            self.cont[3][m] = ydiff - h * self.k[12][m] - bspl;
            for (r, row) in d.iter().enumerate() {
                self.cont[4 + r][m] = h * (0..16).map(|j| row[j] * self.k[j][m]).sum::<f64>();
            }
        }
    }
}

impl<F, J> Stepper<F, J> for Dop853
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
        let n = x.len();
        self.state.start(a, b, x);
        self.k = vec![vec![0.0; n]; 16];
        for c in &mut self.cont {
            *c = vec![0.0; n];
        }
        sys.rhs(a, x, &mut self.k[0]);
        self.state.first_step(sys, &self.k[0], 8.0);
        Ok(0)
    }

    /// One step of size `h` from `(t, y)`: the stages, the error estimate,
    /// then acceptance (with the dense output if a grid is wanted) or
    /// rejection, and the next step size.
    fn attempt(&mut self, sys: &System<F, J>) -> Result<Attempt, OdeErrorKind> {
        let (t, h) = (self.state.t, self.state.h);
        check_step_size(t, h, self.state.t_end)?;
        let t_new = step_end(t, h, self.state.t_end);
        let yseg = self.stages(sys, t_new);
        if sys.faulted() {
            return Ok(REJECTED);
        }
        let err = finite_error(self.error_norm(&yseg), t)?;
        let fac11 = err.powf(1.0 / 8.0);
        let fac = (fac11 / Self::SAFE).clamp(1.0 / Self::FAC_MAX, 1.0 / Self::FAC_MIN);
        if err <= 1.0 {
            if self.dense_wanted {
                self.dense_output(sys);
                if sys.faulted() {
                    return Ok(REJECTED);
                }
            }
            self.k.swap(0, 12);
            self.state.accept(t_new, h / fac);
            Ok(ACCEPTED)
        } else {
            let h_new = h / (fac11 / Self::SAFE).min(1.0 / Self::FAC_MIN);
            self.state.reject(h_new);
            Ok(REJECTED)
        }
    }

    fn t(&self) -> f64 {
        self.state.t
    }
    fn y(&self) -> &[f64] {
        &self.state.y
    }
    fn t_prev(&self) -> f64 {
        self.state.t_prev
    }
    fn h(&self) -> f64 {
        self.state.h
    }
    fn set_h(&mut self, h: f64) {
        self.state.h = h;
    }
    fn dense(&mut self, t: f64) -> Result<Vec<f64>, OdeErrorKind> {
        if !self.dense_wanted {
            return Err(OdeErrorKind::Method {
                t,
                message: "dense output was not prepared".into(),
            });
        }
        let s = ((t - self.state.t_prev) / self.state.h_last).clamp(0.0, 1.0);
        let s1 = 1.0 - s;
        let c = &self.cont;
        Ok((0..self.state.y.len())
            .map(|i| {
                let conpar = c[4][i] + s * (c[5][i] + s1 * (c[6][i] + s * c[7][i]));
                c[0][i] + s * (c[1][i] + s1 * (c[2][i] + s * (c[3][i] + s1 * conpar)))
            })
            .collect())
    }
}
