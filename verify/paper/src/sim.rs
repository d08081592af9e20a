//! The simulation runs of Figs. 4–6, on the engine's compiled or run-time
//! equations ([`crate::engine`]), never on symbolic evaluation.
//!
//! A [`Loop`] is a plant ([`Plant`]), an optional LQR gain applied as
//! U = −K·(x − x*(t)), the way U enters the plant ([`UMode`]) and the air
//! force F_g of eq. 13 ([`GasMode`]). [`simulate`] integrates it with one of
//! the crate's own integrators ([`Method`]), stepping exactly onto every
//! switching time of the square wave, and returns the samples on a grid.

use std::f64::consts::PI;
use std::fmt;
use std::time::{Duration, Instant};

use lagrangen_runtime::Mechanism;
use nalgebra::DMatrix;

use crate::engine;

use lagrangen_numerics::ode::{self, AdaptiveOptions, OdeError, OdeSolution, OdeStats, Segment};
use lagrangen_numerics::signal;

use super::control::paper_a;

/// Angular frequency of the reference, rad/s (x₁* = π/4·sin 2t − π/2).
pub const REF_OMEGA: f64 = 2.0;
/// Period of the reference, s.
pub const REF_PERIOD: f64 = PI;
/// The equilibrium P = (−π/2, 0).
pub const X_EQ: [f64; 2] = [-PI / 2.0, 0.0];

/// The reference of Figs. 5 and 6: x₁* = π/4·sin 2t − π/2 (rad),
/// x₂* = π/2·cos 2t (rad/s).
pub fn reference(t: f64) -> [f64; 2] {
    [PI / 4.0 * (REF_OMEGA * t).sin() - PI / 2.0, PI / 2.0 * (REF_OMEGA * t).cos()]
}

/// The model a [`Loop`] integrates.
#[derive(Debug, Clone, PartialEq)]
pub enum Plant<P> {
    /// Eq. 18 exactly as printed: ẋ₁ = x₂, ẋ₂ = −40.8333·x₁ − 0.4167·x₂ + U,
    /// in absolute coordinates (its equilibrium is x₁ = 0, not P).
    PrintedLinear,
    /// The linearization of the derived model about P in deviation
    /// coordinates: d(x − P)/dt = A·(x − P) + B·U with B = [0, 1]ᵀ.
    LinearDeviation {
        /// A at P (from the engine's linearization).
        a: [[f64; 2]; 2],
    },
    /// The engine's nonlinear model (`rhs`) with these parameters.
    Nonlinear {
        /// The plant's parameters (may differ from the controller's nominal ones).
        plant: P,
    },
}

/// How the LQR output U enters the plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UMode {
    /// The paper's convention (B = [0, 1]ᵀ): U is an angular acceleration,
    /// θ̈ = f(θ, θ̇) + U, i.e. the torque τ_u = M(θ)·U. The controller
    /// converts with the mass matrix at its nominal parameters,
    /// τ_u = M_nominal(θ)·U: on a plant with other parameters the
    /// acceleration is M_nominal/M_plant·U.
    Acceleration,
    /// U is an angular acceleration of the true plant, τ_u = M_true(θ)·U
    /// (the paper's own reading of B = [0, 1]ᵀ, as if the controller knew
    /// the plant's mass matrix): θ̈ = f_plant(θ, θ̇) + U on every plant.
    TrueAcceleration,
    /// U applied as a raw crank torque τ_u = U (N·m); the fast pole moves
    /// to about −1.3·10⁶ 1/s.
    Torque,
}

/// How the air force F_g of eq. 13 enters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GasMode {
    /// No air force.
    Off,
    /// F_g is the piston force f_g along the cylinder axis, towards the
    /// crank (virtual work inside the generated `rhs`). The default.
    PistonForce,
    /// F_g applied as a raw crank torque τ = F_g (N·m), the number taken as is.
    Torque,
}

/// A closed (or open) loop on an engine with parameters `P`.
#[derive(Debug, Clone, PartialEq)]
pub struct Loop<P> {
    /// The plant.
    pub plant: Plant<P>,
    /// The gain; `None` for the uncontrolled engine.
    pub k: Option<[f64; 2]>,
    /// How U enters.
    pub u_mode: UMode,
    /// How F_g enters.
    pub gas: GasMode,
    /// The direction of F_g, which the paper does not fix (eqs. 11, 13):
    /// +1 towards the crank (the model's `f_g`), −1 away from it.
    pub gas_sign: f64,
    /// The controller's nominal parameters (its M(θ) for [`UMode::Acceleration`]).
    pub nominal: P,
    /// B column of the piston force for the linear plants (from the linearization at P).
    pub b_force: [f64; 2],
    /// B column of the crank torque for the linear plants (from the linearization at P).
    pub b_torque: [f64; 2],
    /// Whether a nonlinear plant has exactly the nominal parameters (then
    /// M_nominal/M_plant = 1 is not evaluated).
    pub plant_is_nominal: bool,
}

impl<P: Clone> Loop<P> {
    /// The uncontrolled engine (Fig. 4) at `params`.
    pub fn uncontrolled<M: Mechanism<Params = P>>(m: &M, params: P, gas: GasMode) -> Loop<P> {
        let (_, b) = engine::linearize_p(m, &params);
        Loop {
            plant: Plant::Nonlinear { plant: params.clone() },
            k: None,
            u_mode: UMode::Acceleration,
            gas,
            gas_sign: 1.0,
            nominal: params,
            b_force: [b[0][1], b[1][1]],
            b_torque: [b[0][0], b[1][0]],
            plant_is_nominal: true,
        }
    }

    /// A closed loop with gain `k` on `plant`, the controller at `nominal`.
    pub fn closed<M: Mechanism<Params = P>>(m: &M, plant: Plant<P>, k: [f64; 2], u_mode: UMode, gas: GasMode, nominal: P) -> Loop<P> {
        let (_, b) = engine::linearize_p(m, &nominal);
        let plant_is_nominal = match &plant {
            Plant::Nonlinear { plant } => engine::same_params(m, plant, &nominal),
            _ => true,
        };
        Loop { plant, k: Some(k), u_mode, gas, gas_sign: 1.0, nominal, b_force: [b[0][1], b[1][1]], b_torque: [b[0][0], b[1][0]], plant_is_nominal }
    }

    /// The control U(t, x) = −K·(x − x*(t)) (0 without a gain).
    pub fn control(&self, t: f64, x: &[f64]) -> f64 {
        match self.k {
            None => 0.0,
            Some(k) => {
                let r = reference(t);
                -(k[0] * (x[0] - r[0]) + k[1] * (x[1] - r[1]))
            }
        }
    }

    fn gas_inputs(&self, fg: f64) -> (f64, f64) {
        let fg = self.gas_sign * fg;
        match self.gas {
            GasMode::Off => (0.0, 0.0),
            GasMode::PistonForce => (0.0, fg),
            GasMode::Torque => (fg, 0.0),
        }
    }

    /// M_nominal(θ)/M_plant(θ): the acceleration a torque M_nominal(θ)·U gives.
    fn accel_scale<M: Mechanism<Params = P>>(&self, m: &M, plant: &P, theta: f64) -> f64 {
        if self.plant_is_nominal || self.u_mode == UMode::TrueAcceleration {
            1.0
        } else {
            engine::mass(m, theta, &self.nominal) / engine::mass(m, theta, plant)
        }
    }

    /// ẋ for the air force `fg` (N) and the control `u` held.
    pub fn deriv_with<M: Mechanism<Params = P>>(&self, m: &M, fg: f64, x: &[f64], u: f64) -> [f64; 2] {
        let xs = [x[0], x[1]];
        let rhs = |u: [f64; 2], p: &P| engine::rhs(m, &xs, u, p);
        let (tau_gas, f_gas) = self.gas_inputs(fg);
        match &self.plant {
            Plant::PrintedLinear => {
                let a = paper_a();
                let g = self.linear_gas(fg);
                [x[1] + g[0], a[1][0] * x[0] + a[1][1] * x[1] + u + g[1]]
            }
            &Plant::LinearDeviation { a } => {
                let z = [x[0] - X_EQ[0], x[1] - X_EQ[1]];
                let g = self.linear_gas(fg);
                [a[0][0] * z[0] + a[0][1] * z[1] + g[0], a[1][0] * z[0] + a[1][1] * z[1] + u + g[1]]
            }
            Plant::Nonlinear { plant } => match self.u_mode {
                UMode::Acceleration | UMode::TrueAcceleration => {
                    let mut f = rhs([tau_gas, f_gas], plant);
                    f[1] += self.accel_scale(m, plant, x[0]) * u;
                    f
                }
                UMode::Torque => rhs([u + tau_gas, f_gas], plant),
            },
        }
    }

    fn linear_gas(&self, fg: f64) -> [f64; 2] {
        let fg = self.gas_sign * fg;
        match self.gas {
            GasMode::Off => [0.0, 0.0],
            GasMode::PistonForce => [self.b_force[0] * fg, self.b_force[1] * fg],
            GasMode::Torque => [self.b_torque[0] * fg, self.b_torque[1] * fg],
        }
    }

    /// ẋ = f(t, x) of the loop for the air force `fg`.
    pub fn deriv<M: Mechanism<Params = P>>(&self, m: &M, fg: f64, t: f64, x: &[f64]) -> [f64; 2] {
        self.deriv_with(m, fg, x, self.control(t, x))
    }

    /// ∂ẋ/∂x of the loop: the engine's `jacobian_x` (and `jacobian_u`) plus
    /// the feedback −B·K. Exact, except for [`UMode::Acceleration`] with plant
    /// parameters different from the nominal ones, where the derivative of
    /// M_nom(θ)/M_plant(θ) times U is left out (an approximation only the
    /// Newton iteration sees).
    pub fn jacobian<M: Mechanism<Params = P>>(&self, m: &M, fg: f64, t: f64, x: &[f64]) -> [[f64; 2]; 2] {
        let xs = [x[0], x[1]];
        let k = self.k.unwrap_or([0.0, 0.0]);
        let jac = |u: [f64; 2], p: &P| engine::jacobians(m, &xs, u, p);
        let (tau_gas, f_gas) = self.gas_inputs(fg);
        match &self.plant {
            Plant::PrintedLinear => {
                let a = paper_a();
                [[0.0, 1.0], [a[1][0] - k[0], a[1][1] - k[1]]]
            }
            &Plant::LinearDeviation { a } => [[a[0][0], a[0][1]], [a[1][0] - k[0], a[1][1] - k[1]]],
            Plant::Nonlinear { plant } => match self.u_mode {
                UMode::Acceleration | UMode::TrueAcceleration => {
                    let (mut j, _) = jac([tau_gas, f_gas], plant);
                    let s = self.accel_scale(m, plant, x[0]);
                    j[1][0] -= s * k[0];
                    j[1][1] -= s * k[1];
                    j
                }
                UMode::Torque => {
                    let u = [self.control(t, x) + tau_gas, f_gas];
                    let (mut j, ju) = jac(u, plant);
                    for c in 0..2 {
                        for r in 0..2 {
                            j[r][c] -= ju[r][0] * k[c];
                        }
                    }
                    j
                }
            },
        }
    }
}

/// The integrator of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Dormand–Prince 5(4), explicit.
    Dopri5,
    /// Dormand–Prince 8(5,3), explicit.
    Dop853,
    /// Radau IIA order 5, implicit, with the engine's Jacobian.
    Radau5,
}

impl Method {
    /// Display name.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Dopri5 => "DOPRI5 (explicit)",
            Method::Dop853 => "DOP853 (explicit)",
            Method::Radau5 => "Radau IIA 5 (implicit, generated jacobian_x)",
        }
    }
}

/// What to integrate.
#[derive(Debug, Clone)]
pub struct RunSpec<P> {
    /// Name (used in file names and errors).
    pub name: String,
    /// The loop.
    pub lp: Loop<P>,
    /// x(0) = [θ (rad), θ̇ (rad/s)].
    pub x0: [f64; 2],
    /// End time, s (start at 0).
    pub t_end: f64,
    /// Integrator.
    pub method: Method,
    /// Output grid spacing, s.
    pub dt: f64,
    /// First grid time, s.
    pub grid_from: f64,
    /// Relative and absolute tolerances.
    pub rtol: f64,
    /// See `rtol` (rad, rad/s).
    pub atol: f64,
}

impl<P> RunSpec<P> {
    /// A run with the default tolerances (rtol 1e-9, atol 1e-12) and grid from 0.
    pub fn new(name: &str, lp: Loop<P>, x0: [f64; 2], t_end: f64, method: Method, dt: f64) -> RunSpec<P> {
        RunSpec { name: name.to_string(), lp, x0, t_end, method, dt, grid_from: 0.0, rtol: 1e-9, atol: 1e-12 }
    }
}

/// A finished run: samples on the grid and the work it took.
#[derive(Debug, Clone)]
pub struct Run<P> {
    /// Name.
    pub name: String,
    /// Grid times, s.
    pub t: Vec<f64>,
    /// States on the grid.
    pub x: Vec<[f64; 2]>,
    /// Accepted step end times (every switching time of F_g among them).
    pub step_times: Vec<f64>,
    /// The switching times of F_g inside (0, t_end) that had to be hit.
    pub switching_times: Vec<f64>,
    /// Integrator statistics.
    pub stats: OdeStats,
    /// Wall time of the integration.
    pub wall: Duration,
    /// The spec.
    pub spec: RunSpec<P>,
}

impl<P: Clone> Run<P> {
    /// Whether every switching time is (bit-exactly) an accepted step end.
    pub fn hits_every_switch(&self) -> bool {
        self.switching_times.iter().all(|s| self.step_times.contains(s))
    }

    /// The control U on the grid.
    pub fn control(&self) -> Vec<f64> {
        self.t.iter().zip(&self.x).map(|(&t, x)| self.spec.lp.control(t, x)).collect()
    }

    /// The air force F_g (N) on the grid (right-continuous, as MATLAB).
    pub fn gas_force(&self) -> Vec<f64> {
        self.t
            .iter()
            .map(|&t| if self.spec.lp.gas == GasMode::Off { 0.0 } else { self.spec.lp.gas_sign * signal::paper_gas_force(t) })
            .collect()
    }
}

/// A run that failed: the error names the time and the state; the samples
/// computed so far are kept.
#[derive(Debug, Clone)]
pub struct SimError {
    /// The run's name.
    pub run: String,
    /// The integrator's error (with the partial solution).
    pub error: OdeError,
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "simulation `{}` stopped: {}", self.run, self.error)
    }
}

impl std::error::Error for SimError {}

/// The grid `from, from + dt, …, t_end` (the last point is `t_end`).
pub fn grid(from: f64, t_end: f64, dt: f64) -> Vec<f64> {
    let n = ((t_end - from) / dt).round() as usize;
    let mut g: Vec<f64> = (0..n).map(|k| from + k as f64 * dt).filter(|&t| t < t_end).collect();
    g.push(t_end);
    g
}

/// Integrates `spec` and returns the grid samples.
///
/// # Errors
/// [`SimError`] naming the time and the state when the state or a
/// derivative becomes non-finite (e.g. the model's square root of a negative
/// number), with the samples computed so far.
pub fn simulate<M: Mechanism>(m: &M, spec: &RunSpec<M::Params>) -> Result<Run<M::Params>, SimError> {
    let lp = &spec.lp;
    let gas_on = lp.gas != GasMode::Off;
    let switching = if !gas_on {
        Vec::new()
    } else {
        signal::square_switching_times(signal::PAPER_GAS_FORCE_OMEGA, 0.0, spec.t_end)
            .into_iter()
            .filter(|&t| t > 0.0 && t < spec.t_end)
            .collect()
    };
    let opts = AdaptiveOptions::default()
        .tolerances(spec.rtol, spec.atol)
        .breakpoints(switching.clone())
        .grid(grid(spec.grid_from, spec.t_end, spec.dt));
    let gas = move |seg: &Segment| if gas_on { signal::paper_gas_force_on_segment(seg.t_start, seg.t_end) } else { 0.0 };
    let f = |seg: &Segment, t: f64, x: &[f64], dx: &mut [f64]| {
        let d = lp.deriv(m, gas(seg), t, x);
        dx.copy_from_slice(&d);
    };
    let jac = |seg: &Segment, t: f64, x: &[f64], jm: &mut DMatrix<f64>| {
        let j = lp.jacobian(m, gas(seg), t, x);
        for r in 0..2 {
            for c in 0..2 {
                jm[(r, c)] = j[r][c];
            }
        }
    };
    let start = Instant::now();
    let res = match spec.method {
        Method::Dopri5 => ode::dopri5_segmented(f, 0.0, &spec.x0, spec.t_end, &opts),
        Method::Dop853 => ode::dop853_segmented(f, 0.0, &spec.x0, spec.t_end, &opts),
        Method::Radau5 => ode::radau5_segmented(f, jac, 0.0, &spec.x0, spec.t_end, &opts),
    };
    let wall = start.elapsed();
    match res {
        Ok(sol) => Ok(to_run(spec, sol, switching, wall)),
        Err(error) => Err(SimError { run: spec.name.clone(), error }),
    }
}

fn to_run<P: Clone>(spec: &RunSpec<P>, sol: OdeSolution, switching_times: Vec<f64>, wall: Duration) -> Run<P> {
    Run {
        name: spec.name.clone(),
        x: sol.x.iter().map(|v| [v[0], v[1]]).collect(),
        t: sol.t,
        step_times: sol.step_times,
        switching_times,
        stats: sol.stats,
        wall,
        spec: spec.clone(),
    }
}

/// The loop under a controller sampled every `h` seconds (zero-order hold),
/// integrated with fixed-step RK4 at the same step (no air force).
///
/// # Errors
/// As [`simulate`].
pub fn simulate_sampled<M: Mechanism>(m: &M, name: &str, lp: Loop<M::Params>, x0: [f64; 2], t_end: f64, h: f64) -> Result<Run<M::Params>, SimError> {
    let n = (t_end / h).round() as usize;
    let start = Instant::now();
    let res = ode::rk4_sampled(
        |_t, x, u: &[f64], dx| dx.copy_from_slice(&lp.deriv_with(m, 0.0, x, u[0])),
        |t, x, u: &mut [f64]| u[0] = lp.control(t, x),
        1,
        0.0,
        &x0,
        h,
        n,
    );
    let wall = start.elapsed();
    let spec = RunSpec::new(name, lp, x0, t_end, Method::Dopri5, h);
    match res {
        Ok(s) => Ok(to_run(&spec, s.solution, Vec::new(), wall)),
        Err(error) => Err(SimError { run: name.to_string(), error }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lagrangen_generated::slider_crank::{self, Model, Params};

    #[test]
    fn acceleration_convention_is_the_mass_matrix_times_u() {
        // θ̈ = f(θ, θ̇) + U is the same as applying τ_u = M(θ)·U.
        let p = Params::default();
        for &(th, om, u) in &[(-1.2, 0.3, 50.0), (0.4, -2.0, -7.0), (-2.9, 1.0, 3000.0)] {
            let m = slider_crank::mass_matrix(&[th], &p)[0][0];
            let a = slider_crank::rhs(&[th, om], &[m * u, 0.0], &p)[1];
            let b = slider_crank::rhs(&[th, om], &[0.0, 0.0], &p)[1] + u;
            assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{a} vs {b}");
        }
    }

    #[test]
    fn grid_ends_on_t_end() {
        let g = grid(0.0, 1.0, 0.3);
        assert_eq!(g.first(), Some(&0.0));
        assert_eq!(g.last(), Some(&1.0));
        assert!(g.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn leaving_the_domain_names_time_and_state() {
        // l2 > l3: the rod cannot reach; β = l3² − l2² sin²θ < 0 away from θ = 0.
        let p = Params { l2: 0.3, l3: 0.2, ..Params::default() };
        let lp = Loop::uncontrolled(&Model, p, GasMode::Off);
        let spec = RunSpec::new("bad", lp, [0.2, 5.0], 2.0, Method::Dopri5, 0.01);
        let e = simulate(&Model, &spec).unwrap_err();
        let s = e.to_string();
        assert!(s.contains("`bad`") && s.contains("non-finite") && s.contains("t = ") && s.contains("x = "), "{s}");
    }
}
