//! Dormand–Prince 5(4) with PI step-size control and dense output of
//! order 4, after Hairer, Nørsett & Wanner, *Solving ODEs I*, and their code
//! DOPRI5.

use super::explicit::{ACCEPTED, ExplicitState, REJECTED, finite_error};
use super::*;

// ----------------------------------------------------------------------------------
// DOPRI5 (after Hairer, Nørsett & Wanner, Solving ODEs I, and their code DOPRI5)
// ----------------------------------------------------------------------------------

mod dp5 {
    pub const C2: f64 = 0.2;
    pub const C3: f64 = 0.3;
    pub const C4: f64 = 0.8;
    pub const C5: f64 = 8.0 / 9.0;
    pub const A21: f64 = 0.2;
    pub const A31: f64 = 3.0 / 40.0;
    pub const A32: f64 = 9.0 / 40.0;
    pub const A41: f64 = 44.0 / 45.0;
    pub const A42: f64 = -56.0 / 15.0;
    pub const A43: f64 = 32.0 / 9.0;
    pub const A51: f64 = 19372.0 / 6561.0;
    pub const A52: f64 = -25360.0 / 2187.0;
    pub const A53: f64 = 64448.0 / 6561.0;
    pub const A54: f64 = -212.0 / 729.0;
    pub const A61: f64 = 9017.0 / 3168.0;
    pub const A62: f64 = -355.0 / 33.0;
    pub const A63: f64 = 46732.0 / 5247.0;
    pub const A64: f64 = 49.0 / 176.0;
    pub const A65: f64 = -5103.0 / 18656.0;
    pub const A71: f64 = 35.0 / 384.0;
    pub const A73: f64 = 500.0 / 1113.0;
    pub const A74: f64 = 125.0 / 192.0;
    pub const A75: f64 = -2187.0 / 6784.0;
    pub const A76: f64 = 11.0 / 84.0;
    pub const E1: f64 = 71.0 / 57600.0;
    pub const E3: f64 = -71.0 / 16695.0;
    pub const E4: f64 = 71.0 / 1920.0;
    pub const E5: f64 = -17253.0 / 339200.0;
    pub const E6: f64 = 22.0 / 525.0;
    pub const E7: f64 = -1.0 / 40.0;
    pub const D1: f64 = -12715105075.0 / 11282082432.0;
    pub const D3: f64 = 87487479700.0 / 32700410799.0;
    pub const D4: f64 = -10690763975.0 / 1880347072.0;
    pub const D5: f64 = 701980252875.0 / 199316789632.0;
    pub const D6: f64 = -1453857185.0 / 822651844.0;
    pub const D7: f64 = 69997945.0 / 29380423.0;
}

/// DOPRI5's stepper: the shared explicit state, the seven stages and the
/// dense-output coefficients of the last accepted step.
pub(super) struct Dopri5 {
    state: ExplicitState,
    /// Stage derivatives `k1..k7` (`k7 = f(t + h, y1)`, the next step's `k1`).
    k: [Vec<f64>; 7],
    /// Coefficients of the order-4 continuous extension (CONTD5).
    cont: [Vec<f64>; 5],
    /// The previous accepted error (at least 1e-4), the memory of the PI
    /// controller.
    facold: f64,
}

impl Dopri5 {
    const SAFE: f64 = 0.9;
    const BETA: f64 = 0.04;
    const FAC_MIN: f64 = 0.2;
    const FAC_MAX: f64 = 10.0;

    pub(super) fn new(opts: &AdaptiveOptions) -> Self {
        Self {
            state: ExplicitState::new(opts),
            k: Default::default(),
            cont: Default::default(),
            facold: 1e-4,
        }
    }

    /// Stages 2 to 7 of a step of size `h` from `(t, y)`, `y1` (the order-5
    /// solution) and `k7 = f(t_new, y1)`; the step ends at `t_new`.
    fn stages<F, J>(&mut self, sys: &System<F, J>, t_new: f64)
    where
        F: FnMut(&Segment, f64, &[f64], &mut [f64]),
        J: FnMut(&Segment, f64, &[f64], &mut DMatrix<f64>),
    {
        use dp5::*;
        let n = self.state.y.len();
        let (t, h) = (self.state.t, self.state.h);
        let y = &self.state.y;
        let [k1, k2, k3, k4, k5, k6, k7] = &mut self.k;
        let ys = &mut self.state.ys;
        for i in 0..n {
            ys[i] = y[i] + h * A21 * k1[i];
        }
        sys.rhs(t + C2 * h, ys, k2);
        for i in 0..n {
            ys[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
        }
        sys.rhs(t + C3 * h, ys, k3);
        for i in 0..n {
            ys[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        }
        sys.rhs(t + C4 * h, ys, k4);
        for i in 0..n {
            ys[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        }
        sys.rhs(t + C5 * h, ys, k5);
        for i in 0..n {
            ys[i] =
                y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
        }
        sys.rhs(t_new, ys, k6);
        let y1 = &mut self.state.y1;
        for i in 0..n {
            y1[i] =
                y[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
        }
        sys.rhs(t_new, y1, k7);
    }

    /// The RMS over components of the embedded error estimate
    /// `h Σ e_j k_j`, each scaled by its error scale.
    fn error_norm(&self) -> f64 {
        use dp5::*;
        let n = self.state.y.len();
        let h = self.state.h;
        let [k1, _, k3, k4, k5, k6, k7] = &self.k;
        let mut err = 0.0;
        for i in 0..n {
            let sk = self.state.error_scale(i);
            let e =
                h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            err += (e / sk).powi(2);
        }
        (err / n as f64).sqrt()
    }

    /// The coefficients of the continuous extension of the step from `y` to
    /// `y1` (before they are swapped).
    fn dense_coefficients(&mut self) {
        use dp5::*;
        let h = self.state.h;
        let (y, y1) = (&self.state.y, &self.state.y1);
        let [k1, _, k3, k4, k5, k6, k7] = &self.k;
        for i in 0..y.len() {
            let ydiff = y1[i] - y[i];
            let bspl = h * k1[i] - ydiff;
            self.cont[0][i] = y[i];
            self.cont[1][i] = ydiff;
            self.cont[2][i] = bspl;
            self.cont[3][i] = ydiff - h * k7[i] - bspl;
            self.cont[4][i] =
                h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]);
        }
    }
}

impl<F, J> Stepper<F, J> for Dopri5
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
        for k in &mut self.k {
            *k = vec![0.0; n];
        }
        for c in &mut self.cont {
            *c = vec![0.0; n];
        }
        self.facold = 1e-4;
        sys.rhs(a, x, &mut self.k[0]);
        self.state.first_step(sys, &self.k[0], 5.0);
        Ok(0)
    }

    /// One step of size `h` from `(t, y)`: the stages, the error estimate,
    /// then acceptance (with the dense-output coefficients) or rejection,
    /// and the next step size from the PI controller.
    fn attempt(&mut self, sys: &System<F, J>) -> Result<Attempt, OdeErrorKind> {
        let (t, h) = (self.state.t, self.state.h);
        check_step_size(t, h, self.state.t_end)?;
        let t_new = step_end(t, h, self.state.t_end);
        self.stages(sys, t_new);
        if sys.faulted() {
            return Ok(REJECTED);
        }
        let err = finite_error(self.error_norm(), t)?;
        // PI step-size control (Hairer's DOPRI5 defaults).
        let expo1 = 0.2 - Self::BETA * 0.75;
        let fac11 = err.powf(expo1);
        let fac = (fac11 / self.facold.powf(Self::BETA) / Self::SAFE)
            .clamp(1.0 / Self::FAC_MAX, 1.0 / Self::FAC_MIN);
        if err <= 1.0 {
            self.facold = err.max(1e-4);
            self.dense_coefficients();
            self.k.swap(0, 6);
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
        let s = ((t - self.state.t_prev) / self.state.h_last).clamp(0.0, 1.0);
        let s1 = 1.0 - s;
        let c = &self.cont;
        Ok((0..self.state.y.len())
            .map(|i| c[0][i] + s * (c[1][i] + s1 * (c[2][i] + s * (c[3][i] + s1 * c[4][i]))))
            .collect())
    }
}
