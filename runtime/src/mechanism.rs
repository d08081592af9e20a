//! The interface of a mechanism's equations of motion, and the names of
//! what its slices hold.

use core::fmt;

use crate::parameters::Parameters;

/// What a name refers to in a [`Mechanism`]: the kinds of
/// [`Mechanism::variable`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kind {
    /// A generalized coordinate qᵢ (unit `rad` or `m`).
    Coordinate,
    /// An entry of the state x = [q, q̇]: the coordinates, then their
    /// velocities `<name>_dot` (unit `<unit>/s`).
    State,
    /// An input uⱼ (a generalized force or a force on a point).
    Input,
    /// A parameter: a field of the model's `Params`.
    Parameter,
    /// A named output, a function of the state.
    Output,
    /// A named equilibrium (q̇ = 0, u = 0) that [`Mechanism::linearize`]
    /// linearizes at.
    Equilibrium,
}

impl Kind {
    /// The kind in words, for messages.
    pub const fn noun(self) -> &'static str {
        match self {
            Kind::Coordinate => "coordinate",
            Kind::State => "state",
            Kind::Input => "input",
            Kind::Parameter => "parameter",
            Kind::Output => "output",
            Kind::Equilibrium => "equilibrium",
        }
    }
}

/// The name, unit and description of a coordinate, state, input,
/// parameter, output or equilibrium, as the model file declares them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Variable<'a> {
    /// The name in the model file (a plain identifier).
    pub name: &'a str,
    /// The unit, unprefixed SI as in the model file (`rad`, `m/s`, `N*m`);
    /// empty for an equilibrium, `1` for a dimensionless quantity.
    pub unit: &'a str,
    /// The model file's description (may be empty).
    pub description: &'a str,
}

/// A name that the model does not have, with the kind that was looked up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UnknownName {
    /// What was looked up.
    pub kind: Kind,
}

impl fmt::Display for UnknownName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "the model has no {} of that name", self.kind.noun())
    }
}

#[cfg(feature = "std")]
impl std::error::Error for UnknownName {}

/// A planar mechanism's equations of motion M(q)·q̈ + h(q, q̇) = Q(q, u) in
/// state-space form ẋ = f(x, u), x = [q, q̇]: the interface that simulators
/// and controllers program against, implemented by every generated model
/// (a unit type `Model` in its module) and by lagrangen's run-time model.
///
/// Sizes are methods rather than associated constants so that a model known
/// only at run time can implement the trait too; each generated module also
/// has the constants `NQ`, `NX` and `NU` (and `Model::NQ`, …) and free
/// functions on fixed-size arrays, which the trait methods call.
///
/// All slices are in SI units and in the order of [`Mechanism::variable`]:
/// `x` = [q, q̇] of length `nx()`, `u` of length `nu()`, `q` of length `nq()`.
/// Matrices are row-major: entry (i, j) of an r×c matrix is at `i·c + j`.
///
/// # Panics
///
/// The methods panic when a slice does not have the length stated; they
/// never allocate.
pub trait Mechanism {
    /// The parameter values (SI units).
    type Params: Parameters;
    /// The model's name (its module's name).
    fn name(&self) -> &str;
    /// How many names of a kind there are (`Kind::State`: `2·nq()`).
    fn count(&self, kind: Kind) -> usize;
    /// The name, unit and description of entry `i` of a kind; `None` past the end.
    fn variable(&self, kind: Kind, i: usize) -> Option<Variable<'_>>;
    /// The index of a name of a kind, if the model has it.
    fn index_of(&self, kind: Kind, name: &str) -> Option<usize> {
        (0..self.count(kind)).find(|&i| self.variable(kind, i).is_some_and(|v| v.name == name))
    }
    /// The number of generalized coordinates N.
    fn nq(&self) -> usize {
        self.count(Kind::Coordinate)
    }
    /// The number of states, 2·N.
    fn nx(&self) -> usize {
        2 * self.nq()
    }
    /// The number of inputs.
    fn nu(&self) -> usize {
        self.count(Kind::Input)
    }
    /// The model file's parameter values.
    fn default_params(&self) -> Self::Params;
    /// f(x, u) = [q̇, q̈] into `f` (length `nx()`), in SI units per second.
    fn rhs(&self, x: &[f64], u: &[f64], p: &Self::Params, f: &mut [f64]);
    /// ∂f/∂x into `jx` (`nx()`×`nx()`, row-major), exact.
    fn jacobian_x(&self, x: &[f64], u: &[f64], p: &Self::Params, jx: &mut [f64]);
    /// ∂f/∂u into `ju` (`nx()`×`nu()`, row-major), exact.
    fn jacobian_u(&self, x: &[f64], u: &[f64], p: &Self::Params, ju: &mut [f64]);
    /// f, ∂f/∂x and ∂f/∂u at once, sharing their common work.
    fn rhs_and_jacobians(&self, x: &[f64], u: &[f64], p: &Self::Params, f: &mut [f64], jx: &mut [f64], ju: &mut [f64]);
    /// The mass matrix M(q) into `m` (`nq()`×`nq()`, row-major): kg·m² between
    /// angles, kg between lengths, kg·m between an angle and a length.
    fn mass_matrix(&self, q: &[f64], p: &Self::Params, m: &mut [f64]);
    /// The total energy E = T + V at x, J.
    fn energy(&self, x: &[f64], p: &Self::Params) -> f64;
    /// The inverse dynamics Q = M(q)·q̈ + h(q, q̇) into `tau` (length
    /// `nq()`): the generalized forces (N·m on an angle, N on a length)
    /// that give the accelerations `qdd` (length `nq()`, rad/s², m/s²) at
    /// the state `x`, gravity, springs and damping included. With
    /// Q = B_q(q)·u, the inputs of a feedforward solve B_q·u = `tau`.
    fn inverse_dynamics(&self, x: &[f64], qdd: &[f64], p: &Self::Params, tau: &mut [f64]);
    /// Output `i` (in the order of `Kind::Output`) at x, in its unit; `None` past the end.
    fn output(&self, i: usize, x: &[f64], p: &Self::Params) -> Option<f64>;
    /// The coordinates q* of the named equilibrium into `q` (length `nq()`).
    fn equilibrium(&self, name: &str, p: &Self::Params, q: &mut [f64]) -> Result<(), UnknownName>;
    /// The linearization ẋ ≈ A·(x − x*) + B·u at the named equilibrium
    /// (x* = [q*, 0], u = 0): A into `a` (`nx()`×`nx()`), B into `b`
    /// (`nx()`×`nu()`), both row-major.
    fn linearize(&self, name: &str, p: &Self::Params, a: &mut [f64], b: &mut [f64]) -> Result<(), UnknownName>;
}

