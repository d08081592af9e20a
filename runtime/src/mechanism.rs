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

/// The kind of one primitive of a mechanism's drawing ([`Mechanism::shape`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ShapeKind {
    /// One point (a mass, a pin, a slider), drawn as a dot.
    Point,
    /// A straight line between two points (a link, a rod).
    Segment,
    /// A line through two or more points in turn (an outline).
    Polyline,
}

impl ShapeKind {
    /// Every kind, in the order of [`ShapeKind::name`]'s list.
    pub const ALL: [ShapeKind; 3] = [ShapeKind::Point, ShapeKind::Segment, ShapeKind::Polyline];

    /// The kind's name in a mechanism file (`kind = "segment"`).
    pub const fn name(self) -> &'static str {
        match self {
            ShapeKind::Point => "point",
            ShapeKind::Segment => "segment",
            ShapeKind::Polyline => "polyline",
        }
    }

    /// The kind of that name, if there is one.
    pub fn of_name(name: &str) -> Option<ShapeKind> {
        ShapeKind::ALL.into_iter().find(|k| k.name() == name)
    }

    /// Whether a shape of this kind may have `n` points: a point one, a
    /// segment two, a polyline two or more.
    pub const fn takes(self, n: usize) -> bool {
        match self {
            ShapeKind::Point => n == 1,
            ShapeKind::Segment => n == 2,
            ShapeKind::Polyline => n >= 2,
        }
    }
}

/// One primitive of a mechanism's drawing: its kind, the model file's
/// label, and how many consecutive points of [`Mechanism::drawing`] it
/// takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shape<'a> {
    /// What to draw through the points.
    pub kind: ShapeKind,
    /// The label in the model file (may be empty).
    pub label: &'a str,
    /// How many points (x, y pairs) of the drawing it takes.
    pub points: usize,
}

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
    /// The number of holonomic constraints φ(q) = 0 of a closed chain (0,
    /// the default, for an open one). The coordinates then outnumber the
    /// degrees of freedom; `rhs` gives the constrained accelerations, from
    /// [M Jᵀ; J 0]·[q̈; λ] = [Q − h; −J̇·q̇] with J = ∂φ/∂q.
    fn constraint_count(&self) -> usize {
        0
    }
    /// The number of degrees of freedom, `nq() − constraint_count()`.
    fn dof(&self) -> usize {
        self.nq() - self.constraint_count()
    }
    /// Whether coordinate `i` is dependent: solved from the constraints
    /// given the others (false for every coordinate of an open chain).
    fn is_dependent(&self, i: usize) -> bool {
        let _ = i;
        false
    }
    /// The name, the unit of the multiplier λᵢ (J per unit of φᵢ: N for a
    /// length constraint, N·m for an angle) and the description of
    /// constraint `i`; `None` past the end.
    fn constraint(&self, i: usize) -> Option<Variable<'_>> {
        let _ = i;
        None
    }
    /// The constraint residuals at `x` into `out` (length
    /// `2·constraint_count()`): φ(q), then J(q)·q̇, each in its unit (per s
    /// for the velocities).
    fn constraint_residuals(&self, x: &[f64], p: &Self::Params, out: &mut [f64]) {
        let _ = p;
        assert_eq!(x.len(), self.nx(), "x must have length nx()");
        assert_eq!(out.len(), 2 * self.constraint_count(), "out must have length 2·constraint_count()");
    }
    /// The multipliers λ at (x, u) into `lambda` (length
    /// `constraint_count()`), in the units of [`Mechanism::constraint`]:
    /// the constraints add the generalized forces −Jᵀ·λ to the equations,
    /// M·q̈ = Q − h − Jᵀ·λ.
    fn constraint_forces(&self, x: &[f64], u: &[f64], p: &Self::Params, lambda: &mut [f64]) {
        let _ = (u, p);
        assert_eq!(x.len(), self.nx(), "x must have length nx()");
        assert_eq!(lambda.len(), self.constraint_count(), "lambda must have length constraint_count()");
    }
    /// Moves `x` onto the constraint manifold in place: the dependent
    /// coordinates by Newton's method on φ(q) = 0 from their values in `x`,
    /// the independent ones kept; then the dependent velocities from
    /// J·q̇ = 0. False when Newton's method did not converge (x then holds
    /// its last iterate). An open chain's `x` is left as it is.
    fn project(&self, x: &mut [f64], p: &Self::Params) -> bool {
        let _ = p;
        assert_eq!(x.len(), self.nx(), "x must have length nx()");
        true
    }
    /// How many primitives the drawing of the mechanism has (0 for a model
    /// that has no drawing).
    fn shape_count(&self) -> usize {
        0
    }
    /// Primitive `i` of the drawing, in the order of [`Mechanism::drawing`]'s
    /// points; `None` past the end.
    fn shape(&self, i: usize) -> Option<Shape<'_>> {
        let _ = i;
        None
    }
    /// The number of points of the drawing: the sum of the shapes' `points`.
    fn drawing_len(&self) -> usize {
        (0..self.shape_count()).filter_map(|i| self.shape(i)).map(|s| s.points).sum()
    }
    /// The drawing at the coordinates `q` (length `nq()`): the points of
    /// every shape in turn, as `[x0, y0, x1, y1, …]` in m in the model's
    /// plane, into `out` (length `2·drawing_len()`).
    fn drawing(&self, q: &[f64], p: &Self::Params, out: &mut [f64]) {
        let _ = p;
        assert_eq!(q.len(), self.nq(), "q must have length nq()");
        assert_eq!(out.len(), 2 * self.drawing_len(), "out must have length 2·drawing_len()");
    }
}

