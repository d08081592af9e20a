//! The validated model: what a mechanism file declares, with every name
//! checked, every expression parsed into [`Expr`] (as [`Src`], with its key
//! and text for errors) and every unit known.

use std::collections::BTreeMap;
use std::path::PathBuf;

use crate::algebra::expr::Expr;
use crate::units::Dim;

/// A parsed expression with the text it came from and where.
#[derive(Debug, Clone)]
pub struct Src {
    pub key: String,
    pub text: String,
    pub expr: Expr,
}

#[derive(Debug, Clone)]
pub struct Coordinate {
    pub name: String,
    pub unit: String,
    pub dim: Dim,
    pub description: String,
    pub range: (f64, f64),
    /// True when the range was declared (false: a default full turn, or none).
    pub range_declared: bool,
    /// Solved from the constraints (`dependent = true`).
    pub dependent: bool,
    /// The first guess of the solve for a dependent coordinate, SI (its
    /// `start`, else the middle of its sample range).
    pub start: f64,
}

impl Coordinate {
    /// The symbol of the velocity, `theta_dot`.
    pub fn velocity(&self) -> String {
        format!("{}_dot", self.name)
    }
    /// The range that domain checks sample, SI units: the declared range, a
    /// full turn for an angle without one, and [0, 0] for a length without
    /// one (the derivation's check and the generated `Params::validate`).
    pub fn sample_range(&self) -> (f64, f64) {
        if self.range_declared || self.dim == Dim::ONE { self.range } else { (0.0, 0.0) }
    }
    /// The symbol of the acceleration, `theta_ddot`.
    pub fn acceleration(&self) -> String {
        format!("{}_ddot", self.name)
    }
}

#[derive(Debug, Clone)]
pub struct Parameter {
    pub name: String,
    pub value: f64,
    pub unit: String,
    pub dim: Dim,
    pub description: String,
}

#[derive(Debug, Clone)]
pub struct Definition {
    pub name: String,
    pub src: Src,
    pub description: String,
}

#[derive(Debug, Clone)]
pub struct Body {
    pub name: String,
    pub mass: Src,
    pub inertia: Src,
    pub position: [Src; 2],
    pub angle: Src,
    pub description: String,
}

// Few inputs per model: boxing the point force would only add indirection.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum InputKind {
    /// A generalized force on coordinate `index`.
    Generalized { coordinate: usize },
    /// A force of magnitude `u` at `point` along `direction`.
    PointForce { point: [Src; 2], direction: [Src; 2] },
}

#[derive(Debug, Clone)]
pub struct Input {
    pub name: String,
    pub unit: String,
    pub dim: Dim,
    pub description: String,
    pub kind: InputKind,
}

#[derive(Debug, Clone)]
pub struct Output {
    pub name: String,
    pub unit: Option<String>,
    pub description: String,
    /// The expression in q, q̇ (`_dot` symbols) and parameters; for a
    /// derivative output, the expression to be differentiated in time.
    pub src: Src,
    /// True for `derivative_of` outputs: the output is d/dt of `src`.
    pub is_derivative: bool,
}

/// One primitive of the mechanism's drawing (`[[drawing]]`).
#[derive(Debug, Clone)]
pub struct Drawing {
    pub kind: lagrangen_runtime::ShapeKind,
    /// Free text (made inert), may be empty.
    pub label: String,
    /// The points `[x, y]`, m, in coordinates, parameters and definitions.
    pub points: Vec<[Src; 2]>,
}

#[derive(Debug, Clone)]
pub struct Equilibrium {
    pub name: String,
    pub q: Vec<Src>,
    pub description: String,
}

#[derive(Debug, Clone)]
pub struct Requirement {
    pub src: Src,
    pub message: String,
}

/// A holonomic constraint φ(q) = 0 (`[[constraint]]`). Its multiplier λ
/// has the unit J per unit of φ: N for a length, N·m for an angle.
#[derive(Debug, Clone)]
pub struct Constraint {
    pub name: String,
    /// φ in coordinates, parameters and definitions.
    pub src: Src,
    pub description: String,
}

/// A validated mechanism.
#[derive(Debug, Clone)]
pub struct Model {
    pub file: PathBuf,
    /// The file's bytes, for the generated-code header hash.
    pub source: String,
    pub name: String,
    pub description: String,
    pub coordinates: Vec<Coordinate>,
    pub parameters: Vec<Parameter>,
    pub definitions: Vec<Definition>,
    pub gravity: Option<(String, [f64; 2])>,
    pub bodies: Vec<Body>,
    pub potentials: Vec<(String, Src)>,
    /// Rayleigh dissipation function D(q, q̇), from `[[damping]]` and `rayleigh`.
    pub rayleigh: Option<Src>,
    pub inputs: Vec<Input>,
    pub outputs: Vec<Output>,
    /// The declared drawing, in the file's order (empty: none declared).
    pub drawings: Vec<Drawing>,
    pub equilibria: Vec<Equilibrium>,
    pub requirements: Vec<Requirement>,
    /// The holonomic constraints, as many as the dependent coordinates.
    pub constraints: Vec<Constraint>,
}

impl Model {
    pub fn nq(&self) -> usize {
        self.coordinates.len()
    }
    /// The number of constraints.
    pub fn nc(&self) -> usize {
        self.constraints.len()
    }
    /// The indices of the dependent coordinates, in the file's order.
    pub fn dependent(&self) -> Vec<usize> {
        (0..self.nq()).filter(|&i| self.coordinates[i].dependent).collect()
    }
    pub fn nu(&self) -> usize {
        self.inputs.len()
    }
    pub fn param_value(&self, name: &str) -> Option<f64> {
        self.parameters.iter().find(|p| p.name == name).map(|p| p.value)
    }
    /// Parameter values by name.
    pub fn param_values(&self) -> BTreeMap<String, f64> {
        self.parameters.iter().map(|p| (p.name.clone(), p.value)).collect()
    }
    pub fn definition(&self, name: &str) -> Option<&Definition> {
        self.definitions.iter().find(|d| d.name == name)
    }
}
