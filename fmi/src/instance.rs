//! One FMU instance in safe Rust: the values, the FMI state machine, the
//! checks, and the calls into the model. The C ABI (`fmi3`, `fmi2`) only
//! converts pointers into slices and statuses into C integers.
//!
//! Every fault is a [`Fault`]: the FMI status to return and a message in
//! the model file's own words (a refused parameter says which requirement
//! failed, with the model file's message), which the ABI layer sends to the
//! importer's logger.

use lagrangen_numerics::ode::{AdaptiveOptions, Segment, radau5_segmented};
use lagrangen_runtime::{Kind, Mechanism, Parameters};
use nalgebra::DMatrix;

use crate::layout::{Layout, Slot, name};

/// The FMI status codes, with the values of both standards.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
#[repr(i32)]
pub enum Status {
    /// `fmi3OK`, `fmi2OK`.
    Ok = 0,
    /// `fmi3Warning`, `fmi2Warning`.
    Warning = 1,
    /// `fmi3Discard`, `fmi2Discard`.
    Discard = 2,
    /// `fmi3Error`, `fmi2Error`.
    Error = 3,
    /// `fmi3Fatal`, `fmi2Fatal`.
    Fatal = 4,
}

/// A refused or failed call: the status it returns and the message for the logger.
#[derive(Clone, Debug, PartialEq)]
pub struct Fault {
    /// `Error` for a bad call or value, `Discard` for a step that could not be completed.
    pub status: Status,
    /// What went wrong, for the importer's log.
    pub message: String,
}

impl Fault {
    /// An error with a message.
    pub fn error(message: impl Into<String>) -> Fault {
        Fault { status: Status::Error, message: message.into() }
    }
}

/// The interface an instance was made for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interface {
    /// Model Exchange: the importer integrates ẋ = f(x, u).
    ModelExchange,
    /// Co-Simulation: the FMU integrates itself (Radau IIA) between communication points.
    CoSimulation,
}

/// Where an instance is in the FMI state machine (the states of both standards
/// that this FMU distinguishes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// After instantiation (or reset): start values may be set.
    Instantiated,
    /// Between enter and exit of initialization mode.
    Initialization,
    /// Model Exchange's event mode.
    Event,
    /// Model Exchange's continuous-time mode.
    ContinuousTime,
    /// Co-Simulation's step mode.
    Step,
    /// After terminate.
    Terminated,
}

impl Phase {
    /// The state in words, for messages.
    pub fn noun(self) -> &'static str {
        match self {
            Phase::Instantiated => "instantiated",
            Phase::Initialization => "initialization mode",
            Phase::Event => "event mode",
            Phase::ContinuousTime => "continuous-time mode",
            Phase::Step => "step mode",
            Phase::Terminated => "terminated",
        }
    }
}

/// The default relative tolerance of Co-Simulation steps when the importer
/// gives none (FMI's `toleranceDefined = false`).
pub const DEFAULT_RTOL: f64 = 1e-8;

/// An FMU instance of mechanism `M`.
pub struct Instance<M: Mechanism> {
    model: M,
    layout: Layout,
    interface: Interface,
    phase: Phase,
    /// The parameters at instantiation (the start values of modelDescription.xml).
    start_params: M::Params,
    params: M::Params,
    /// Whether `params` passed `Parameters::validate` since they last changed.
    params_valid: bool,
    time: f64,
    x: Vec<f64>,
    u: Vec<f64>,
    rtol: f64,
    /// The last accepted step of the previous communication step, s.
    last_step: Option<f64>,
    /// Scratch for f, ∂f/∂x, ∂f/∂u.
    f: Vec<f64>,
    jx: Vec<f64>,
    ju: Vec<f64>,
}

impl<M: Mechanism> Instance<M> {
    /// A new instance with the model file's parameters, changed by `start`
    /// (the `--set` values the FMU was made with). The start state is zero.
    ///
    /// # Errors
    /// A start value that the model refuses (this is a build fault: the
    /// same values were checked when the FMU was made).
    pub fn new(model: M, interface: Interface, start: &[(&str, f64)]) -> Result<Instance<M>, Fault> {
        let layout = Layout::of(&model);
        let mut params = model.default_params();
        for (n, v) in start {
            params.set(n, *v).map_err(|e| Fault::error(format!("start value of parameter `{n}`: {e}")))?;
        }
        let (nx, nu) = (layout.nx, layout.nu);
        Ok(Instance {
            model,
            layout,
            interface,
            phase: Phase::Instantiated,
            start_params: params.clone(),
            params,
            params_valid: false,
            time: 0.0,
            x: vec![0.0; nx],
            u: vec![0.0; nu],
            rtol: DEFAULT_RTOL,
            last_step: None,
            f: vec![0.0; nx],
            jx: vec![0.0; nx * nx],
            ju: vec![0.0; nx * nu],
        })
    }

    /// The value-reference layout.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// The FMI state the instance is in.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The interface the instance was made for.
    pub fn interface(&self) -> Interface {
        self.interface
    }

    /// The model's name.
    pub fn model_name(&self) -> &str {
        self.model.name()
    }

    fn refuse(&self, call: &str, allowed: &str) -> Fault {
        Fault::error(format!("{call} is not allowed in {} (only in {allowed})", self.phase.noun()))
    }

    fn slot(&self, vr: u32) -> Result<Slot, Fault> {
        self.layout.slot(vr).ok_or_else(|| {
            Fault::error(format!("value reference {vr} is not a variable of `{}` (its value references are 0 to {})", self.model.name(), self.layout.len() - 1))
        })
    }

    fn var_name(&self, slot: Slot) -> String {
        name(&self.model, slot)
    }

    // ------------------------------------------------------------------
    // The state machine
    // ------------------------------------------------------------------

    /// Sets the relative tolerance (`None`: the default) and the start time; the
    /// instance enters initialization mode (FMI 3), or stays instantiated (FMI 2's
    /// `fmi2SetupExperiment`, with `enter = false`).
    pub fn setup(&mut self, tolerance: Option<f64>, start_time: f64, enter: bool) -> Result<(), Fault> {
        if self.phase != Phase::Instantiated {
            return Err(self.refuse(if enter { "entering initialization mode" } else { "setting up the experiment" }, "the instantiated state"));
        }
        if let Some(t) = tolerance {
            if !(t > 0.0 && t.is_finite()) {
                return Err(Fault::error(format!("the tolerance {t} must be positive and finite")));
            }
            self.rtol = t;
        }
        if !start_time.is_finite() {
            return Err(Fault::error(format!("the start time {start_time} is not finite")));
        }
        self.time = start_time;
        if enter {
            self.phase = Phase::Initialization;
        }
        Ok(())
    }

    /// FMI 2's `fmi2EnterInitializationMode`: initialization mode, with the experiment already set up.
    pub fn enter_initialization(&mut self) -> Result<(), Fault> {
        if self.phase != Phase::Instantiated {
            return Err(self.refuse("entering initialization mode", "the instantiated state"));
        }
        self.phase = Phase::Initialization;
        Ok(())
    }

    /// Leaves initialization mode: the parameters are checked together
    /// (`Params::validate`: the model file's requirements and the domain of
    /// the equations), then the instance goes to event mode (Model Exchange)
    /// or step mode (Co-Simulation).
    pub fn exit_initialization(&mut self) -> Result<(), Fault> {
        if self.phase != Phase::Initialization {
            return Err(self.refuse("exiting initialization mode", "initialization mode"));
        }
        self.check_params()?;
        self.phase = match self.interface {
            Interface::ModelExchange => Phase::Event,
            Interface::CoSimulation => Phase::Step,
        };
        Ok(())
    }

    /// Model Exchange: event mode.
    pub fn enter_event_mode(&mut self) -> Result<(), Fault> {
        match (self.interface, self.phase) {
            (Interface::ModelExchange, Phase::ContinuousTime | Phase::Event) => {
                self.phase = Phase::Event;
                Ok(())
            }
            _ => Err(self.refuse("entering event mode", "continuous-time mode of Model Exchange")),
        }
    }

    /// Model Exchange: continuous-time mode.
    pub fn enter_continuous_time_mode(&mut self) -> Result<(), Fault> {
        match (self.interface, self.phase) {
            (Interface::ModelExchange, Phase::Event) => {
                self.check_params()?;
                self.phase = Phase::ContinuousTime;
                Ok(())
            }
            _ => Err(self.refuse("entering continuous-time mode", "event mode of Model Exchange")),
        }
    }

    /// Event mode's discrete update: this model has no discrete states and no events.
    pub fn update_discrete_states(&mut self) -> Result<(), Fault> {
        match self.phase {
            Phase::Event => self.check_params(),
            _ => Err(self.refuse("updating discrete states", "event mode")),
        }
    }

    /// Ends the simulation.
    pub fn terminate(&mut self) -> Result<(), Fault> {
        match self.phase {
            Phase::Event | Phase::ContinuousTime | Phase::Step => {
                self.phase = Phase::Terminated;
                Ok(())
            }
            _ => Err(self.refuse("terminating", "event, continuous-time or step mode")),
        }
    }

    /// Back to the instantiated state with the start values.
    pub fn reset(&mut self) {
        self.phase = Phase::Instantiated;
        self.params = self.start_params.clone();
        self.params_valid = false;
        self.time = 0.0;
        self.x.iter_mut().for_each(|v| *v = 0.0);
        self.u.iter_mut().for_each(|v| *v = 0.0);
        self.rtol = DEFAULT_RTOL;
        self.last_step = None;
    }

    /// The parameters must have passed `validate` since they last changed.
    fn check_params(&mut self) -> Result<(), Fault> {
        if !self.params_valid {
            self.params.validate().map_err(|e| Fault::error(format!("the parameters of `{}` are refused: {e}", self.model.name())))?;
            self.params_valid = true;
        }
        Ok(())
    }

    // ------------------------------------------------------------------
    // Values
    // ------------------------------------------------------------------

    fn alive(&self, call: &str) -> Result<(), Fault> {
        if self.phase == Phase::Terminated {
            return Err(self.refuse(call, "a state before terminate"));
        }
        Ok(())
    }

    /// The value of `vr`, in its SI unit.
    pub fn get(&mut self, vr: u32) -> Result<f64, Fault> {
        let slot = self.slot(vr)?;
        Ok(match slot {
            Slot::Time => self.time,
            Slot::State(i) => self.x[i],
            Slot::Input(i) => self.u[i],
            Slot::Parameter(i) => {
                let n = self.model.variable(Kind::Parameter, i).map(|v| v.name).unwrap_or_default();
                self.params.get(n).ok_or_else(|| Fault::error(format!("parameter `{n}` has no value")))?
            }
            Slot::Derivative(i) => {
                self.derivatives_into_scratch()?;
                self.f[i]
            }
            Slot::Output(i) => {
                self.check_params()?;
                let v = self.model.output(i, &self.x, &self.params).unwrap_or(f64::NAN);
                self.finite(slot, v)?
            }
            Slot::Energy => {
                self.check_params()?;
                let v = self.model.energy(&self.x, &self.params);
                self.finite(slot, v)?
            }
        })
    }

    fn finite(&self, slot: Slot, v: f64) -> Result<f64, Fault> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(Fault::error(format!("`{}` is {v} at {}: the state is outside the domain of the equations", self.var_name(slot), self.state_text())))
        }
    }

    fn state_text(&self) -> String {
        let mut s = format!("t = {} s", self.time);
        for (i, v) in self.x.iter().enumerate() {
            s.push_str(&format!(", {} = {v}", self.var_name(Slot::State(i))));
        }
        s
    }

    /// Sets `vr` to `value` (SI units). States are set in the instantiated
    /// state and initialization mode; inputs whenever the instance is alive;
    /// parameters (tunable) outside continuous-time mode. A parameter is refused
    /// at once when it is not finite, and checked with the others
    /// (`Params::validate`) before the next evaluation.
    pub fn set(&mut self, vr: u32, value: f64) -> Result<(), Fault> {
        let slot = self.slot(vr)?;
        self.alive("setting a value")?;
        let named = self.var_name(slot);
        match slot {
            Slot::State(i) => {
                if !matches!(self.phase, Phase::Instantiated | Phase::Initialization) {
                    return Err(self.refuse(&format!("setting the state `{named}` with a set call"), "the instantiated state or initialization mode; use the continuous-states call in continuous-time mode"));
                }
                if !value.is_finite() {
                    return Err(Fault::error(format!("the state `{named}` cannot be {value}")));
                }
                self.x[i] = value;
            }
            Slot::Input(i) => {
                if !value.is_finite() {
                    return Err(Fault::error(format!("the input `{named}` cannot be {value}")));
                }
                self.u[i] = value;
            }
            Slot::Parameter(_) => {
                if self.phase == Phase::ContinuousTime {
                    return Err(self.refuse(&format!("setting the parameter `{named}`"), "the instantiated state, initialization, event or step mode"));
                }
                self.params.set(&named, value).map_err(|e| Fault::error(format!("parameter `{named}` = {value}: {e}")))?;
                self.params_valid = false;
            }
            Slot::Time | Slot::Derivative(_) | Slot::Output(_) | Slot::Energy => {
                return Err(Fault::error(format!("`{named}` (value reference {vr}) is calculated by the model; it cannot be set")));
            }
        }
        Ok(())
    }

    // ------------------------------------------------------------------
    // Model Exchange
    // ------------------------------------------------------------------

    /// Model Exchange: sets the time, s.
    pub fn set_time(&mut self, t: f64) -> Result<(), Fault> {
        self.alive("setting the time")?;
        if !t.is_finite() {
            return Err(Fault::error(format!("the time {t} is not finite")));
        }
        self.time = t;
        Ok(())
    }

    fn lengths(&self, what: &str, n: usize) -> Result<(), Fault> {
        if n != self.layout.nx {
            return Err(Fault::error(format!("{what}: `{}` has {} continuous states, not {n}", self.model.name(), self.layout.nx)));
        }
        Ok(())
    }

    /// Model Exchange: sets x = [q, q̇].
    pub fn set_continuous_states(&mut self, x: &[f64]) -> Result<(), Fault> {
        self.lengths("setting the continuous states", x.len())?;
        match self.phase {
            Phase::ContinuousTime | Phase::Event | Phase::Initialization | Phase::Instantiated => {}
            _ => return Err(self.refuse("setting the continuous states", "continuous-time, event or initialization mode")),
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(Fault::error(format!("the state `{}` cannot be {}", self.var_name(Slot::State(i)), x[i])));
        }
        self.x.copy_from_slice(x);
        Ok(())
    }

    /// The continuous states x.
    pub fn continuous_states(&self, out: &mut [f64]) -> Result<(), Fault> {
        self.lengths("getting the continuous states", out.len())?;
        out.copy_from_slice(&self.x);
        Ok(())
    }

    fn derivatives_into_scratch(&mut self) -> Result<(), Fault> {
        self.check_params()?;
        self.model.rhs(&self.x, &self.u, &self.params, &mut self.f);
        if let Some(i) = self.f.iter().position(|v| !v.is_finite()) {
            let v = self.f[i];
            return Err(Fault::error(format!(
                "`{}` is {v} at {}: the state is outside the domain of the equations of `{}`",
                self.var_name(Slot::Derivative(i)),
                self.state_text(),
                self.model.name()
            )));
        }
        Ok(())
    }

    /// Model Exchange: ẋ = f(x, u) into `out`.
    pub fn derivatives(&mut self, out: &mut [f64]) -> Result<(), Fault> {
        self.lengths("getting the derivatives", out.len())?;
        self.alive("getting the derivatives")?;
        self.derivatives_into_scratch()?;
        out.copy_from_slice(&self.f);
        Ok(())
    }

    // ------------------------------------------------------------------
    // Directional derivatives
    // ------------------------------------------------------------------

    /// Σⱼ ∂unknownᵢ/∂knownⱼ · seedⱼ into `out`: exact (the generated
    /// `jacobian_x`, `jacobian_u`) for the derivatives; for the outputs and
    /// the energy, which the model gives without their gradients, a central
    /// difference (step 1e-6·max(1, |xⱼ|); error about 1e-10 relative).
    /// Knowns are states and inputs.
    pub fn directional_derivative(&mut self, unknowns: &[u32], knowns: &[u32], seed: &[f64], out: &mut [f64]) -> Result<(), Fault> {
        if seed.len() != knowns.len() || out.len() != unknowns.len() {
            return Err(Fault::error(format!("directional derivative: {} knowns with {} seeds, {} unknowns with {} sensitivities", knowns.len(), seed.len(), unknowns.len(), out.len())));
        }
        self.alive("a directional derivative")?;
        self.check_params()?;
        let known: Vec<Slot> = knowns.iter().map(|&k| self.slot(k)).collect::<Result<_, _>>()?;
        for s in &known {
            if !matches!(s, Slot::State(_) | Slot::Input(_)) {
                return Err(Fault::error(format!("directional derivative: `{}` is not a state or an input, so it cannot be a known", self.var_name(*s))));
            }
        }
        let (nx, nu) = (self.layout.nx, self.layout.nu);
        self.model.rhs_and_jacobians(&self.x, &self.u, &self.params, &mut self.f, &mut self.jx, &mut self.ju);
        for (o, &uvr) in out.iter_mut().zip(unknowns) {
            let slot = self.slot(uvr)?;
            *o = match slot {
                Slot::Derivative(i) => known
                    .iter()
                    .zip(seed)
                    .map(|(k, s)| match k {
                        Slot::State(j) => self.jx[i * nx + j] * s,
                        Slot::Input(j) => self.ju[i * nu + j] * s,
                        _ => 0.0,
                    })
                    .sum(),
                Slot::Output(_) | Slot::Energy => self.difference(slot, &known, seed)?,
                _ => return Err(Fault::error(format!("directional derivative: `{}` is not a derivative or an output, so it cannot be an unknown", self.var_name(slot)))),
            };
            if !o.is_finite() {
                return Err(Fault::error(format!("directional derivative of `{}` is {o} at {}", self.var_name(slot), self.state_text())));
            }
        }
        Ok(())
    }

    fn difference(&self, slot: Slot, known: &[Slot], seed: &[f64]) -> Result<f64, Fault> {
        let value = |x: &[f64]| match slot {
            Slot::Output(i) => self.model.output(i, x, &self.params).unwrap_or(f64::NAN),
            _ => self.model.energy(x, &self.params),
        };
        let mut d = 0.0;
        for (k, s) in known.iter().zip(seed) {
            if let Slot::State(j) = k {
                let h = 1e-6 * self.x[*j].abs().max(1.0);
                let mut xp = self.x.clone();
                let mut xm = self.x.clone();
                xp[*j] += h;
                xm[*j] -= h;
                d += (value(&xp) - value(&xm)) / (2.0 * h) * s;
            }
            // Outputs and the energy are functions of the state alone.
        }
        Ok(d)
    }

    // ------------------------------------------------------------------
    // Co-Simulation
    // ------------------------------------------------------------------

    /// Co-Simulation: integrates from `t` (which must be the instance's time)
    /// to `t + h` with the inputs held, by Radau IIA (order 5, L-stable) with
    /// the generated Jacobian, at the tolerance of initialization (default
    /// [`DEFAULT_RTOL`], atol = rtol·1e-3 in state units). The step ends
    /// exactly at `t + h`: the inputs can only switch there.
    ///
    /// # Errors
    /// A fault with status `Discard` when the integration fails part-way; the
    /// instance then holds the last state computed, and its time says where.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), Fault> {
        if self.interface != Interface::CoSimulation || self.phase != Phase::Step {
            return Err(self.refuse("a communication step", "step mode of Co-Simulation"));
        }
        if !(h > 0.0 && h.is_finite()) {
            return Err(Fault::error(format!("the communication step size {h} must be positive and finite")));
        }
        if (t - self.time).abs() > 1e-9 * t.abs().max(1.0) {
            return Err(Fault::error(format!("the communication point {t} s is not the FMU's time {} s", self.time)));
        }
        self.check_params()?;
        let t1 = t + h;
        let (model, params, u, jx) = (&self.model, &self.params, &self.u, &mut self.jx);
        let nx = self.layout.nx;
        let f = |_: &Segment, _t: f64, x: &[f64], dx: &mut [f64]| model.rhs(x, u, params, dx);
        let jac = |_: &Segment, _t: f64, x: &[f64], j: &mut DMatrix<f64>| {
            model.jacobian_x(x, u, params, jx);
            for r in 0..nx {
                for c in 0..nx {
                    j[(r, c)] = jx[r * nx + c];
                }
            }
        };
        let mut opts = AdaptiveOptions::default().tolerances(self.rtol, self.rtol * 1e-3).grid(vec![t1]);
        opts.h0 = self.last_step.map(|s| s.min(h));
        match radau5_segmented(f, jac, t, &self.x, t1, &opts) {
            Ok(sol) => {
                let steps = &sol.step_times;
                if steps.len() >= 2 {
                    self.last_step = Some(steps[steps.len() - 1] - steps[steps.len() - 2]);
                }
                self.x.copy_from_slice(sol.x.last().expect("a grid of one time gives one sample"));
                self.time = t1;
                Ok(())
            }
            Err(e) => {
                if let (Some(tl), Some(xl)) = (e.partial.t.last(), e.partial.x.last()) {
                    self.time = *tl;
                    self.x.copy_from_slice(xl);
                }
                Err(Fault { status: Status::Discard, message: format!("the step from {t} s to {t1} s failed: {e}") })
            }
        }
    }

    /// The time the instance has reached, s.
    pub fn time(&self) -> f64 {
        self.time
    }
}
