//! What the explicit embedded Runge–Kutta pairs ([`Dopri5`](super::Dopri5),
//! [`Dop853`](super::Dop853)) carry from step to step, after Hairer's codes:
//! the tolerances, the last accepted step, the proposed step size and the
//! bookkeeping of an accepted or rejected attempt. Times and step sizes are
//! in the caller's time unit, states in the state's units.

use super::*;

/// An accepted attempt of an explicit method (which factors no matrices).
pub(super) const ACCEPTED: Attempt = Attempt {
    accepted: true,
    lu: 0,
};

/// A rejected attempt of an explicit method.
pub(super) const REJECTED: Attempt = Attempt {
    accepted: false,
    lu: 0,
};

/// The state of an explicit pair between attempts.
pub(super) struct ExplicitState {
    /// Relative tolerance.
    pub(super) rtol: f64,
    /// Absolute tolerance, in state units.
    pub(super) atol: f64,
    /// The user's initial step size, if any.
    h0: Option<f64>,
    /// The user's maximum step size, if any.
    h_max_opt: Option<f64>,
    /// Maximum step size on the current segment (at most its length).
    pub(super) h_max: f64,
    /// End of the current segment.
    pub(super) t_end: f64,
    /// Time of the last accepted step.
    pub(super) t: f64,
    /// Start time of the last accepted step.
    pub(super) t_prev: f64,
    /// Size of the next attempt.
    pub(super) h: f64,
    /// Size of the last accepted step.
    pub(super) h_last: f64,
    /// State at `t`.
    pub(super) y: Vec<f64>,
    /// Stage state, the argument of the stage evaluations.
    pub(super) ys: Vec<f64>,
    /// The attempted step's solution, at `t + h`.
    pub(super) y1: Vec<f64>,
    /// The last attempt was rejected (the next accepted step may then not grow).
    pub(super) reject: bool,
}

impl ExplicitState {
    pub(super) fn new(opts: &AdaptiveOptions) -> Self {
        Self {
            rtol: opts.rtol,
            atol: opts.atol,
            h0: opts.h0,
            h_max_opt: opts.h_max,
            h_max: f64::INFINITY,
            t_end: 0.0,
            t: 0.0,
            t_prev: 0.0,
            h: 0.0,
            h_last: 0.0,
            y: Vec::new(),
            ys: Vec::new(),
            y1: Vec::new(),
            reject: false,
        }
    }

    /// Starts on the segment `[a, b]` at state `x`: zeroed work vectors, no
    /// rejection, the maximum step size capped at the segment length.
    pub(super) fn start(&mut self, a: f64, b: f64, x: &[f64]) {
        let n = x.len();
        self.t = a;
        self.t_prev = a;
        self.t_end = b;
        self.y = x.to_vec();
        self.ys = vec![0.0; n];
        self.y1 = vec![0.0; n];
        self.reject = false;
        self.h_max = self.h_max_opt.unwrap_or(f64::INFINITY).min(b - a);
    }

    /// Sets the first step size of the segment: the user's `h0` capped at
    /// the maximum, or Hairer's estimate for a method of `order` from
    /// `f0 = f(t, y)`.
    pub(super) fn first_step<F, J>(&mut self, sys: &System<F, J>, f0: &[f64], order: f64)
    where
        F: FnMut(&Segment, f64, &[f64], &mut [f64]),
        J: FnMut(&Segment, f64, &[f64], &mut DMatrix<f64>),
    {
        self.h = match self.h0 {
            Some(h) => h.min(self.h_max),
            None => initial_step(
                sys, self.t, &self.y, f0, order, self.rtol, self.atol, self.h_max,
            ),
        };
        self.h_last = self.h;
    }

    /// Error scale of component `i`: `atol + rtol·max(|y_i|, |y1_i|)`.
    pub(super) fn error_scale(&self, i: usize) -> f64 {
        self.atol + self.rtol * self.y[i].abs().max(self.y1[i].abs())
    }

    /// Accepts the attempted step: `y1` becomes the state at `t_new`, and
    /// the next attempt has size `h_new`, capped at the maximum and, right
    /// after a rejection, at the size of this step.
    pub(super) fn accept(&mut self, t_new: f64, mut h_new: f64) {
        let h = self.h;
        std::mem::swap(&mut self.y, &mut self.y1);
        self.t_prev = self.t;
        self.t = t_new;
        self.h_last = h;
        h_new = h_new.min(self.h_max);
        if self.reject {
            h_new = h_new.min(h);
        }
        self.reject = false;
        self.h = h_new;
    }

    /// Rejects the attempted step; the next attempt has size `h_new`.
    pub(super) fn reject(&mut self, h_new: f64) {
        self.reject = true;
        self.h = h_new;
    }
}

/// The error estimate `err` (scaled RMS), or the failure at `t` if it is not
/// finite.
pub(super) fn finite_error(err: f64, t: f64) -> Result<f64, OdeErrorKind> {
    if err.is_finite() {
        Ok(err)
    } else {
        Err(OdeErrorKind::Method {
            t,
            message: "non-finite error estimate".into(),
        })
    }
}
