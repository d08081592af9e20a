//! The engine the study runs on: any slider-crank behind the generated
//! [`Mechanism`] trait, a generated module (`lagrangen_generated::slider_crank`)
//! or a run-time model of another file.
//!
//! The study needs what the paper's model has: one coordinate, the crank
//! angle θ (rad); the inputs `tau_u` (crank torque, N·m) and `f_g` (air force
//! on the piston, N), in this order; the equilibrium `p` at θ = −π/2; and
//! the parameters the parametric study varies (`m2`, `m3`, `m4`, `l2`, `l3`,
//! `b`). [`check`] says which of these a model lacks. The functions here are
//! the few evaluations the study makes, in the paper's 2×2 shapes.

use std::f64::consts::PI;

use lagrangen_runtime::{Kind, Mechanism, Parameters};

/// A mechanism the study can run on, shared by the sweep's threads.
pub trait Engine: Mechanism<Params: Send + Sync> + Sync {}

impl<T> Engine for T where T: Mechanism<Params: Send + Sync> + Sync {}

/// The input names, in order: the crank torque and the piston's air force.
pub const INPUTS: [&str; 2] = ["tau_u", "f_g"];
/// The parameters the parametric study varies.
pub const SWEPT: [&str; 6] = ["m2", "m3", "m4", "l2", "l3", "b"];
/// The equilibrium the paper linearizes at, P = (−π/2, 0).
pub const EQUILIBRIUM: &str = "p";

/// A model that is not the paper's engine: what it lacks.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("model `{model}` {lacks}")]
pub struct NotTheEngine {
    /// The model's name.
    pub model: String,
    /// What it has instead of what the study needs, as a phrase after the name.
    pub lacks: String,
}

/// Checks that `m` has what the study needs (see the module documentation).
///
/// # Errors
/// The model and what it lacks.
pub fn check<M: Mechanism>(m: &M) -> Result<(), NotTheEngine> {
    let lacks = |lacks: String| NotTheEngine { model: m.name().to_string(), lacks };
    if m.nq() != 1 {
        return Err(lacks(format!("has {} coordinates; the paper study needs one, the crank angle", m.nq())));
    }
    let inputs: Vec<&str> = (0..m.nu()).filter_map(|i| m.variable(Kind::Input, i)).map(|v| v.name).collect();
    if inputs != INPUTS {
        return Err(lacks(format!("has the inputs [{}]; the paper study needs [{}], in this order", inputs.join(", "), INPUTS.join(", "))));
    }
    let p = m.default_params();
    for s in SWEPT {
        if p.get(s).is_none() {
            return Err(lacks(format!("has no parameter `{s}`, which the parametric study varies")));
        }
    }
    let mut q = [0.0];
    m.equilibrium(EQUILIBRIUM, &p, &mut q).map_err(|_| lacks(format!("has no equilibrium `{EQUILIBRIUM}`; the paper linearizes at P = (-pi/2, 0)")))?;
    if (q[0] + PI / 2.0).abs() > 1e-12 {
        return Err(lacks(format!("has its equilibrium `{EQUILIBRIUM}` at theta = {}, not at -pi/2 as the paper's P", q[0])));
    }
    Ok(())
}

/// Parameter `name` of `p` (SI units).
///
/// # Panics
/// When the model has no such parameter; [`check`] rules that out for the
/// names the study uses.
pub fn param<P: Parameters>(p: &P, name: &str) -> f64 {
    p.get(name).unwrap_or_else(|| panic!("the model has no parameter `{name}` (checked by engine::check)"))
}

/// `p` with parameter `name` set to `v` (SI units), unchecked.
///
/// # Panics
/// As [`param`].
pub fn with<P: Parameters>(p: &P, name: &str, v: f64) -> P {
    let mut q = p.clone();
    if let Err(e) = q.set(name, v) {
        panic!("cannot set `{name}` = {v}: {e}");
    }
    q
}

/// Whether two parameter sets of `m` hold the same values, bit for bit.
pub fn same_params<M: Mechanism>(m: &M, a: &M::Params, b: &M::Params) -> bool {
    (0..m.count(Kind::Parameter)).filter_map(|i| m.variable(Kind::Parameter, i)).all(|v| a.get(v.name).map(f64::to_bits) == b.get(v.name).map(f64::to_bits))
}

/// (A, B) at P: ẋ ≈ A·(x − P) + B·u with x = [θ, θ̇], u = [τ_u, f_g];
/// A in 1/s² and 1/s, B's columns in 1/(kg·m²) and 1/(kg·m).
pub fn linearize_p<M: Mechanism>(m: &M, p: &M::Params) -> ([[f64; 2]; 2], [[f64; 2]; 2]) {
    let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
    if let Err(e) = m.linearize(EQUILIBRIUM, p, &mut a, &mut b) {
        panic!("{e} (checked by engine::check)");
    }
    ([[a[0], a[1]], [a[2], a[3]]], [[b[0], b[1]], [b[2], b[3]]])
}

/// M(θ) at `p`, kg·m².
pub fn mass<M: Mechanism>(m: &M, theta: f64, p: &M::Params) -> f64 {
    let mut mm = [0.0];
    m.mass_matrix(&[theta], p, &mut mm);
    mm[0]
}

/// ẋ = f(x, u) at `p`, for x = [θ, θ̇] and u = [τ_u, f_g].
pub fn rhs<M: Mechanism>(m: &M, x: &[f64; 2], u: [f64; 2], p: &M::Params) -> [f64; 2] {
    let mut f = [0.0; 2];
    m.rhs(x, &u, p, &mut f);
    f
}

/// (∂f/∂x, ∂f/∂u) at `p`, row-major 2×2 each.
pub fn jacobians<M: Mechanism>(m: &M, x: &[f64; 2], u: [f64; 2], p: &M::Params) -> ([[f64; 2]; 2], [[f64; 2]; 2]) {
    let (mut jx, mut ju) = ([0.0; 4], [0.0; 4]);
    m.jacobian_x(x, &u, p, &mut jx);
    m.jacobian_u(x, &u, p, &mut ju);
    ([[jx[0], jx[1]], [jx[2], jx[3]]], [[ju[0], ju[1]], [ju[2], ju[3]]])
}
