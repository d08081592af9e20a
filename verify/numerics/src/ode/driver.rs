//! The segment driver under every adaptive method: the [`Stepper`] interface
//! a method implements, the checks of the arguments, the cutting of
//! `[t0, t1]` at the breakpoints, the step loop of one segment and the
//! [`Recorder`] of samples, step times and statistics. Times are in the
//! caller's unit.

use super::*;

/// One step attempt's outcome.
pub(super) struct Attempt {
    pub(super) accepted: bool,
    pub(super) lu: usize,
}

/// A one-step method as seen by [`drive`].
pub(super) trait Stepper<F, J> {
    /// Starts on the segment `[a, b]` at state `x`; returns the LU count.
    fn start(
        &mut self,
        sys: &System<F, J>,
        a: f64,
        b: f64,
        x: &[f64],
    ) -> Result<usize, OdeErrorKind>;
    /// One step attempt with the current step size.
    fn attempt(&mut self, sys: &System<F, J>) -> Result<Attempt, OdeErrorKind>;
    /// Time of the last accepted step.
    fn t(&self) -> f64;
    /// State at [`Stepper::t`].
    fn y(&self) -> &[f64];
    /// Start time of the last accepted step.
    fn t_prev(&self) -> f64;
    /// Proposed size of the next step.
    fn h(&self) -> f64;
    /// Overrides the next step size.
    fn set_h(&mut self, h: f64);
    /// Dense output inside the last accepted step.
    fn dense(&mut self, t: f64) -> Result<Vec<f64>, OdeErrorKind>;
}

/// The [`OdeErrorKind::InvalidInput`] error `msg`, keeping `partial`.
pub(super) fn invalid(msg: impl Into<String>, partial: OdeSolution) -> OdeError {
    OdeError {
        kind: OdeErrorKind::InvalidInput(msg.into()),
        partial: Box::new(partial),
    }
}

/// Integrates from `x0` at `t0` to `t1` with `stepper`, segment by segment
/// between the breakpoints, recording the samples `opts.output` asks for, the
/// step times and the statistics.
pub(super) fn drive<F, J, S>(
    sys: &System<F, J>,
    t0: f64,
    x0: &[f64],
    t1: f64,
    opts: &AdaptiveOptions,
    stepper: &mut S,
) -> Result<OdeSolution, OdeError>
where
    F: FnMut(&Segment, f64, &[f64], &mut [f64]),
    J: FnMut(&Segment, f64, &[f64], &mut DMatrix<f64>),
    S: Stepper<F, J>,
{
    let grid =
        check_inputs(t0, x0, t1, opts).map_err(|msg| invalid(msg, OdeSolution::default()))?;
    let snap = snap_distance(t0, t1);
    let bounds = segment_bounds(t0, t1, &opts.breakpoints, snap);
    let mut rec = Recorder::new(&opts.output, grid);

    if x0.iter().any(|v| !v.is_finite()) {
        sys.set_fault(NonFiniteQuantity::State, t0, x0);
    }
    if let Err(kind) = sys.check_fault() {
        return Err(sys.failure(kind, rec.sol));
    }
    rec.start(t0, x0);
    let mut x = x0.to_vec();
    for (index, w) in bounds.windows(2).enumerate() {
        let segment = Segment {
            index,
            t_start: w[0],
            t_end: w[1],
        };
        match integrate_segment(sys, stepper, segment, &x, snap, opts.max_steps, &mut rec) {
            Ok(x_end) => x = x_end,
            Err(kind) => return Err(sys.failure(kind, rec.sol)),
        }
    }
    let mut sol = rec.finish(&x);
    sys.count_calls(&mut sol.stats);
    Ok(sol)
}

/// Checks the arguments of an adaptive integration and returns the output
/// grid (empty for [`Output::Steps`]), or says what is wrong: `x0` must not
/// be empty, `t0 < t1` finite, the tolerances finite and positive, `h0`
/// finite and positive and `h_max` positive if given, the breakpoints
/// finite, and the grid finite, sorted and inside `[t0, t1]` (up to the snap
/// distance).
fn check_inputs<'o>(
    t0: f64,
    x0: &[f64],
    t1: f64,
    opts: &'o AdaptiveOptions,
) -> Result<&'o [f64], String> {
    if x0.is_empty() {
        return Err("empty initial state".into());
    }
    if !(t0.is_finite() && t1.is_finite()) || t1 <= t0 {
        return Err(format!("need finite t0 < t1, got t0 = {t0}, t1 = {t1}"));
    }
    if !(opts.rtol.is_finite() && opts.rtol > 0.0 && opts.atol.is_finite() && opts.atol > 0.0) {
        return Err("rtol and atol must be finite and positive".into());
    }
    if let Some(h) = opts.h0
        && !(h.is_finite() && h > 0.0)
    {
        return Err("h0 must be finite and positive".into());
    }
    if opts.h_max.is_some_and(|h| h.is_nan() || h <= 0.0) {
        return Err("h_max must be positive".into());
    }
    if opts.breakpoints.iter().any(|b| !b.is_finite()) {
        return Err("breakpoints must be finite".into());
    }
    let snap = snap_distance(t0, t1);
    match &opts.output {
        Output::Steps => Ok(&[]),
        Output::Grid(g) => {
            if g.iter().any(|v| !v.is_finite()) || g.windows(2).any(|w| w[1] < w[0]) {
                return Err("output grid must be finite and sorted".into());
            }
            if g.first().is_some_and(|&v| v < t0 - snap) || g.last().is_some_and(|&v| v > t1 + snap)
            {
                return Err("output grid must lie within [t0, t1]".into());
            }
            Ok(g)
        }
    }
}

/// The segment ends from `t0` to `t1`: `t0`, the breakpoints farther than
/// `snap` inside `(t0, t1)` in increasing order, and `t1`. A breakpoint
/// within `snap` of the previous end is dropped, so no segment is a sliver
/// of `snap` or less.
fn segment_bounds(t0: f64, t1: f64, breakpoints: &[f64], snap: f64) -> Vec<f64> {
    let mut bounds = vec![t0];
    let mut bps: Vec<f64> = breakpoints
        .iter()
        .copied()
        .filter(|&b| b > t0 + snap && b < t1 - snap)
        .collect();
    bps.sort_by(f64::total_cmp);
    for b in bps {
        if b - bounds[bounds.len() - 1] > snap {
            bounds.push(b);
        }
    }
    bounds.push(t1);
    bounds
}

/// Steps `stepper` across `segment` from the state `x` at its start, until a
/// step ends within `snap` of the segment end; the last step is shortened
/// (or stretched by up to 1 %) to land on the end. Every attempt is counted
/// and every accepted step recorded in `rec`. Returns the state at the
/// segment end.
fn integrate_segment<F, J, S>(
    sys: &System<F, J>,
    stepper: &mut S,
    segment: Segment,
    x: &[f64],
    snap: f64,
    max_steps: usize,
    rec: &mut Recorder<'_>,
) -> Result<Vec<f64>, OdeErrorKind>
where
    F: FnMut(&Segment, f64, &[f64], &mut [f64]),
    J: FnMut(&Segment, f64, &[f64], &mut DMatrix<f64>),
    S: Stepper<F, J>,
{
    let (a, b) = (segment.t_start, segment.t_end);
    sys.segment.set(segment);
    rec.sol.stats.segments += 1;
    let started = stepper.start(sys, a, b, x);
    sys.check_fault()?;
    rec.sol.stats.lu_decompositions += started?;
    loop {
        let stats = &mut rec.sol.stats;
        // Every attempt so far was accepted or rejected: the others end the integration.
        if stats.accepted_steps + stats.rejected_steps >= max_steps {
            return Err(OdeErrorKind::MaxSteps {
                t: stepper.t(),
                max_steps,
            });
        }
        let t = stepper.t();
        let h = stepper.h();
        // Land exactly on the segment end; stretch a step that would leave a sliver.
        if t + 1.01 * h >= b {
            stepper.set_h(b - t);
        }
        let attempt = stepper.attempt(sys);
        sys.check_fault()?;
        let attempt = attempt?;
        stats.lu_decompositions += attempt.lu;
        if !attempt.accepted {
            stats.rejected_steps += 1;
            continue;
        }
        stats.accepted_steps += 1;
        let t_method = stepper.t();
        let done = b - t_method <= snap;
        let t_rec = if done { b } else { t_method };
        let y = stepper.y().to_vec();
        if y.iter().any(|v| !v.is_finite()) {
            sys.set_fault(NonFiniteQuantity::State, t_rec, &y);
        }
        sys.check_fault()?;
        let t_prev = stepper.t_prev();
        rec.accepted_step(t_method, t_rec, &y, t_prev, |t| stepper.dense(t))?;
        if done {
            return Ok(y);
        }
    }
}

/// The solution being recorded: the samples [`Output`] asks for, the step
/// end times and the step statistics.
struct Recorder<'g> {
    sol: OdeSolution,
    /// The output grid (empty for [`Output::Steps`]).
    grid: &'g [f64],
    /// Index of the first grid time not sampled yet.
    next: usize,
    /// Every accepted step is a sample ([`Output::Steps`]).
    every_step: bool,
}

impl<'g> Recorder<'g> {
    fn new(output: &Output, grid: &'g [f64]) -> Self {
        Self {
            sol: OdeSolution::default(),
            grid,
            next: 0,
            every_step: matches!(output, Output::Steps),
        }
    }

    /// Records the initial state: `t0` is the first step time, and a sample
    /// for step output and for every grid time at or before `t0`.
    fn start(&mut self, t0: f64, x0: &[f64]) {
        self.sol.step_times.push(t0);
        if self.every_step {
            self.sol.push(t0, x0);
        }
        while self.next < self.grid.len() && self.grid[self.next] <= t0 {
            self.sol.push(self.grid[self.next], x0);
            self.next += 1;
        }
    }

    /// Records an accepted step from `t_prev` that the method ended at
    /// `t_method` with state `y`, recorded as ending at `t_end` (`t_method`,
    /// or the segment end it lies within the snap distance of). Grid times up
    /// to `t_end` are sampled first: from `dense` inside the step, as `y` at
    /// and after `t_method`.
    fn accepted_step(
        &mut self,
        t_method: f64,
        t_end: f64,
        y: &[f64],
        t_prev: f64,
        mut dense: impl FnMut(f64) -> Result<Vec<f64>, OdeErrorKind>,
    ) -> Result<(), OdeErrorKind> {
        while self.next < self.grid.len() && self.grid[self.next] <= t_end {
            let tg = self.grid[self.next];
            if tg >= t_method {
                self.sol.push(tg, y);
            } else {
                self.sol.push(tg, &dense(tg.max(t_prev))?);
            }
            self.next += 1;
        }
        self.sol.step_times.push(t_end);
        if self.every_step {
            self.sol.push(t_end, y);
        }
        Ok(())
    }

    /// The recorded solution, with the grid times left after the last step
    /// (within rounding above `t1`) sampled as the final state `x`.
    fn finish(mut self, x: &[f64]) -> OdeSolution {
        for &tg in &self.grid[self.next..] {
            self.sol.push(tg, x);
        }
        self.sol
    }
}

#[cfg(test)]
mod tests {
    use super::{segment_bounds, snap_distance};

    /// Bounds worked out by hand from the rule: keep the breakpoints
    /// farther than the snap distance (64 ε · max(|t0|, |t1|, 1)) inside
    /// `(t0, t1)`, sorted, each farther than it from the last one kept.
    #[test]
    fn segment_bounds_sort_drop_and_merge_breakpoints() {
        let snap = snap_distance(0.0, 1.0);
        assert_eq!(snap, 64.0 * f64::EPSILON);
        assert_eq!(segment_bounds(0.0, 1.0, &[], snap), [0.0, 1.0]);
        // Unsorted; outside or at the ends; within d < snap of 0.5, of t0
        // and of t1.
        let d = 1e-15;
        let bps = [
            0.75,
            -1.0,
            0.25,
            0.5,
            0.5 + d,
            1.0,
            0.0,
            2.0,
            d / 10.0,
            1.0 - d,
        ];
        assert_eq!(
            segment_bounds(0.0, 1.0, &bps, snap),
            [0.0, 0.25, 0.5, 0.75, 1.0]
        );
        // 0.3 + 1e-14 is within snap ≈ 1.42e-14 of 0.3 and dropped;
        // 0.3 + 2e-14 is compared with 0.3, the last one kept, and stays.
        let cluster = [0.3 + 2e-14, 0.3, 0.3 + 1e-14];
        assert_eq!(
            segment_bounds(0.0, 1.0, &cluster, snap),
            [0.0, 0.3, 0.3 + 2e-14, 1.0]
        );
        // The snap distance grows with |t|: 1e-12 is within 64 ε · 200 ≈ 2.8e-12.
        let snap = snap_distance(100.0, 200.0);
        assert_eq!(
            segment_bounds(100.0, 200.0, &[150.0 + 1e-12, 150.0, 199.0], snap),
            [100.0, 150.0, 199.0, 200.0]
        );
    }
}
