//! Dormand–Prince 8(5,3) with dense output of order 7, after Hairer,
//! Nørsett & Wanner, *Solving ODEs I*, and their code DOP853.

use super::dop853_tableau::{DOP853, Dop853Tableau};
use super::*;

// ----------------------------------------------------------------------------------
// DOP853 (after Hairer's DOP853; coefficients transcribed from dop853.f, see dop853_tableau)
// ----------------------------------------------------------------------------------

pub(super) struct Dop853 {
    tab: &'static Dop853Tableau,
    rtol: f64,
    atol: f64,
    h0: Option<f64>,
    h_max_opt: Option<f64>,
    h_max: f64,
    dense_wanted: bool,
    t_end: f64,
    t: f64,
    t_prev: f64,
    h: f64,
    h_last: f64,
    y: Vec<f64>,
    /// 12 stages, f at the new point (index 12), 3 dense-output stages (13..16).
    k: Vec<Vec<f64>>,
    ys: Vec<f64>,
    y1: Vec<f64>,
    cont: [Vec<f64>; 8],
    facold: f64,
    reject: bool,
}

impl Dop853 {
    const SAFE: f64 = 0.9;
    const FAC_MIN: f64 = 0.333;
    const FAC_MAX: f64 = 6.0;

    pub(super) fn new(opts: &AdaptiveOptions) -> Self {
        Self {
            tab: &DOP853,
            rtol: opts.rtol,
            atol: opts.atol,
            h0: opts.h0,
            h_max_opt: opts.h_max,
            h_max: f64::INFINITY,
            dense_wanted: matches!(opts.output, Output::Grid(_)),
            t_end: 0.0,
            t: 0.0,
            t_prev: 0.0,
            h: 0.0,
            h_last: 0.0,
            y: Vec::new(),
            k: Vec::new(),
            ys: Vec::new(),
            y1: Vec::new(),
            cont: Default::default(),
            facold: 1e-4,
            reject: false,
        }
    }

    /// `ys = y + h Σ_{j<i} a[i][j] k[j]`.
    fn stage_state(&mut self, i: usize, h: f64) {
        let n = self.y.len();
        for (m, v) in self.ys.iter_mut().enumerate().take(n) {
            let mut acc = 0.0;
            for j in 0..i {
                let aij = self.tab.a[i][j];
                if aij != 0.0 {
                    acc += aij * self.k[j][m];
                }
            }
            *v = self.y[m] + h * acc;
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
        self.t = a;
        self.t_prev = a;
        self.t_end = b;
        self.y = x.to_vec();
        self.k = vec![vec![0.0; n]; 16];
        for c in &mut self.cont {
            *c = vec![0.0; n];
        }
        self.ys = vec![0.0; n];
        self.y1 = vec![0.0; n];
        self.facold = 1e-4;
        self.reject = false;
        self.h_max = self.h_max_opt.unwrap_or(f64::INFINITY).min(b - a);
        sys.rhs(a, x, &mut self.k[0]);
        self.h = match self.h0 {
            Some(h) => h.min(self.h_max),
            None => initial_step(sys, a, x, &self.k[0], 8.0, self.rtol, self.atol, self.h_max),
        };
        self.h_last = self.h;
        Ok(0)
    }

    fn attempt(&mut self, sys: &System<F, J>) -> Result<Attempt, OdeErrorKind> {
        let n = self.y.len();
        let (t, h) = (self.t, self.h);
        check_step_size(t, h, self.t_end)?;
        let t_new = step_end(t, h, self.t_end);
        for i in 1..12 {
            self.stage_state(i, h);
            let ti = if i == 11 {
                t_new
            } else {
                t + self.tab.c[i] * h
            };
            let mut ki = std::mem::take(&mut self.k[i]);
            sys.rhs(ti, &self.ys, &mut ki);
            self.k[i] = ki;
        }
        // 8th-order solution and its increment direction Σ b_j k_j.
        let mut yseg = vec![0.0; n];
        for (m, v) in yseg.iter_mut().enumerate() {
            *v = (0..12).map(|j| self.tab.b[j] * self.k[j][m]).sum();
            self.y1[m] = self.y[m] + h * *v;
        }
        let mut k12 = std::mem::take(&mut self.k[12]);
        sys.rhs(t_new, &self.y1, &mut k12);
        self.k[12] = k12;
        if sys.faulted() {
            return Ok(Attempt {
                accepted: false,
                lu: 0,
            });
        }
        // Error estimate: 5th-order (er) and 3rd-order (bh) embedded estimates.
        let (er, bh) = (&self.tab.er, &self.tab.bh);
        let (mut err, mut err2) = (0.0, 0.0);
        for (m, &seg) in yseg.iter().enumerate() {
            let sk = self.atol + self.rtol * self.y[m].abs().max(self.y1[m].abs());
            let e3 = seg - (0..12).map(|j| bh[j] * self.k[j][m]).sum::<f64>();
            let e5: f64 = (0..12).map(|j| er[j] * self.k[j][m]).sum();
            err2 += (e3 / sk).powi(2);
            err += (e5 / sk).powi(2);
        }
        let mut deno = err + 0.01 * err2;
        if deno <= 0.0 {
            deno = 1.0;
        }
        let err = h * err * (1.0 / (n as f64 * deno)).sqrt();
        if !err.is_finite() {
            return Err(OdeErrorKind::Method {
                t,
                message: "non-finite error estimate".into(),
            });
        }
        let fac11 = err.powf(1.0 / 8.0);
        let fac = (fac11 / Self::SAFE).clamp(1.0 / Self::FAC_MAX, 1.0 / Self::FAC_MIN);
        let mut h_new = h / fac;
        if err <= 1.0 {
            self.facold = err.max(1e-4);
            if self.dense_wanted {
                // Three extra stages for the 7th-order continuous extension.
                for i in 13..16 {
                    self.stage_state(i, h);
                    let mut ki = std::mem::take(&mut self.k[i]);
                    sys.rhs(t + self.tab.c[i] * h, &self.ys, &mut ki);
                    self.k[i] = ki;
                }
                if sys.faulted() {
                    return Ok(Attempt {
                        accepted: false,
                        lu: 0,
                    });
                }
                let d = &self.tab.d;
                for m in 0..n {
                    let ydiff = self.y1[m] - self.y[m];
                    let bspl = h * self.k[0][m] - ydiff;
                    self.cont[0][m] = self.y[m];
                    self.cont[1][m] = ydiff;
                    self.cont[2][m] = bspl;
                    self.cont[3][m] = ydiff - h * self.k[12][m] - bspl;
                    for (r, row) in d.iter().enumerate() {
                        self.cont[4 + r][m] = h * (0..16).map(|j| row[j] * self.k[j][m]).sum::<f64>();
                    }
                }
            }
            self.k.swap(0, 12);
            std::mem::swap(&mut self.y, &mut self.y1);
            self.t_prev = t;
            self.t = t_new;
            self.h_last = h;
            h_new = h_new.min(self.h_max);
            if self.reject {
                h_new = h_new.min(h);
            }
            self.reject = false;
            self.h = h_new;
            Ok(Attempt {
                accepted: true,
                lu: 0,
            })
        } else {
            h_new = h / (fac11 / Self::SAFE).min(1.0 / Self::FAC_MIN);
            self.reject = true;
            self.h = h_new;
            Ok(Attempt {
                accepted: false,
                lu: 0,
            })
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
        if !self.dense_wanted {
            return Err(OdeErrorKind::Method {
                t,
                message: "dense output was not prepared".into(),
            });
        }
        let s = ((t - self.t_prev) / self.h_last).clamp(0.0, 1.0);
        let s1 = 1.0 - s;
        let c = &self.cont;
        Ok((0..self.y.len())
            .map(|i| {
                let conpar = c[4][i] + s * (c[5][i] + s1 * (c[6][i] + s * c[7][i]));
                c[0][i] + s * (c[1][i] + s1 * (c[2][i] + s * (c[3][i] + s1 * conpar)))
            })
            .collect())
    }
}

