//! The result of a derivation: the equations of motion and everything
//! derived from them, as plain data in [`Expr`] form. Nothing here does
//! symbolic work; [`crate::lagrange`] fills it and [`crate::pipeline`]
//! assembles it.

use std::collections::BTreeMap;

use crate::algebra::expr::{Expr, Rational, inline_definitions, lookup};
use crate::model::Model;

/// A named output of the state.
#[derive(Debug, Clone)]
pub struct DerivedOutput {
    pub name: String,
    pub unit: Option<String>,
    pub description: String,
    /// In q, q̇, parameters and definitions.
    pub expr: Expr,
}

/// One primitive of the mechanism's drawing, its points in q, parameters
/// and definitions, m in the model's plane.
#[derive(Debug, Clone)]
pub struct DrawnShape {
    pub kind: lagrangen_runtime::ShapeKind,
    pub label: String,
    /// `[x, y]` of each point, m.
    pub points: Vec<[Expr; 2]>,
}

/// The drawing of the mechanism: the model file's `[[drawing]]`, or, when
/// it declares none, a point at each body's centre of gravity labelled
/// with the body's name.
#[derive(Debug, Clone)]
pub struct Drawing {
    pub shapes: Vec<DrawnShape>,
    /// False for the default drawing (the model declares none).
    pub declared: bool,
}

impl Drawing {
    /// The drawing of `model`: its declared shapes, or the bodies' centres.
    pub fn of(model: &Model) -> Drawing {
        use lagrangen_runtime::ShapeKind;
        if model.drawings.is_empty() {
            let shapes = model
                .bodies
                .iter()
                .map(|b| DrawnShape {
                    kind: ShapeKind::Point,
                    label: b.name.clone(),
                    points: vec![[b.position[0].expr.clone(), b.position[1].expr.clone()]],
                })
                .collect();
            return Drawing { shapes, declared: false };
        }
        let shapes = model
            .drawings
            .iter()
            .map(|d| DrawnShape {
                kind: d.kind,
                label: d.label.clone(),
                points: d.points.iter().map(|[x, y]| [x.expr.clone(), y.expr.clone()]).collect(),
            })
            .collect();
        Drawing { shapes, declared: true }
    }

    /// Every point's x and y in turn: `[x0, y0, x1, y1, …]`.
    pub fn coordinates(&self) -> impl Iterator<Item = &Expr> {
        self.shapes.iter().flat_map(|s| s.points.iter().flatten())
    }
}

/// q̈ in closed form and the exact Jacobians, for one coordinate.
#[derive(Debug, Clone)]
pub struct ClosedForm {
    /// q̈ = (Q − h)/M.
    pub qdd: Expr,
    /// ∂q̈/∂x_j for x = [q, q̇].
    pub jac_x: Vec<Expr>,
    /// ∂q̈/∂u_j.
    pub jac_u: Vec<Expr>,
}

/// The equations of motion M(q) q̈ + h(q, q̇) = Q(q, u) and everything
/// derived from them.
#[derive(Debug, Clone)]
pub struct Derivation {
    pub model: Model,
    /// Coordinate, velocity, acceleration and input symbols.
    pub q: Vec<String>,
    pub qd: Vec<String>,
    pub qdd: Vec<String>,
    pub u: Vec<String>,
    /// Definitions in dependency order; each may use the ones before it.
    pub definitions: Vec<(String, Expr)>,
    /// ∂d/∂q_k of each definition (may use definitions), `[def][k]`.
    pub definition_gradients: Vec<Vec<Expr>>,
    /// Per body: (name, kinetic energy T_b, potential energy V_b from gravity).
    pub body_energies: Vec<(String, Expr, Expr)>,
    /// Kinetic energy T = ½ q̇ᵀ M q̇, J.
    pub kinetic: Expr,
    /// Potential energy V (gravity and springs), J.
    pub potential: Expr,
    /// Rayleigh dissipation function D, W.
    pub rayleigh: Expr,
    /// M(q), symmetric, `[i][j]`.
    pub mass_matrix: Vec<Vec<Expr>>,
    /// Velocity-product terms Σ_jk (∂M_ij/∂q_k − ½ ∂M_jk/∂q_i) q̇_j q̇_k.
    pub coriolis: Vec<Expr>,
    /// ∂V/∂q_i.
    pub potential_forces: Vec<Expr>,
    /// ∂D/∂q̇_i.
    pub dissipative_forces: Vec<Expr>,
    /// h = coriolis + potential_forces + dissipative_forces.
    pub bias: Vec<Expr>,
    /// Q = B_q(q) u: `[i][j]` = ∂Q_i/∂u_j.
    pub input_matrix: Vec<Vec<Expr>>,
    /// Q_i(q, u).
    pub gen_forces: Vec<Expr>,
    /// `[k][i][j]` = ∂M_ij/∂q_k.
    pub dmass_dq: Vec<Vec<Vec<Expr>>>,
    /// `[i][k]` = ∂h_i/∂q_k.
    pub dbias_dq: Vec<Vec<Expr>>,
    /// `[i][k]` = ∂h_i/∂q̇_k.
    pub dbias_dqd: Vec<Vec<Expr>>,
    /// `[i][k]` = ∂Q_i/∂q_k.
    pub dforce_dq: Vec<Vec<Expr>>,
    /// E = T + V, J.
    pub energy: Expr,
    pub outputs: Vec<DerivedOutput>,
    /// How to draw the mechanism at q.
    pub drawing: Drawing,
    /// For one coordinate: q̈ and its Jacobians in closed form.
    pub closed_form: Option<ClosedForm>,
    pub linearizations: Vec<Linearization>,
    /// The holonomic constraints φ(q) = 0 of a closed chain (empty for an
    /// open one), in the unit of each expression.
    pub constraints: Vec<Expr>,
    /// J = ∂φ/∂q, `[constraint][k]`, unit of φ per unit of q_k.
    pub constraint_jacobian: Vec<Vec<Expr>>,
    /// J̇·q̇ = Σ_k ∂(J·q̇)/∂q_k·q̇_k, per constraint, unit of φ per s²: the
    /// constrained accelerations satisfy J·q̈ = −J̇·q̇.
    pub constraint_bias: Vec<Expr>,
    /// The bodies as a tree of one-degree-of-freedom joints, for the
    /// recursive form of q̈ ([`crate::tree`]), or why they are not one.
    pub tree: std::result::Result<KinematicTree, NotATree>,
    /// Where the derivation spent its time.
    pub timings: Timings,
}

/// The kind of a one-degree-of-freedom joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// The body turns relative to its parent; σ = φ_b − φ_parent, rad.
    Revolute,
    /// The body slides relative to its parent without turning; σ = q_own.
    Prismatic,
}

/// One body of a [`KinematicTree`] and the joint to its parent.
#[derive(Debug, Clone)]
pub struct Joint {
    /// Index into `model.bodies`.
    pub body: usize,
    /// Index of the parent's joint in [`KinematicTree::joints`]; `None`
    /// for the ground.
    pub parent: Option<usize>,
    /// The coordinate this joint adds to its parent's.
    pub own: usize,
    pub kind: JointKind,
    /// The joint variable σ = Σ a_k q_k: `(k, a_k)`, own coordinate
    /// included; the others are ancestors' own coordinates.
    pub row: Vec<(usize, Rational)>,
    /// r_b − r_parent, the centre of gravity relative to the parent's (the
    /// ground's origin for a root), world frame, m; in q and parameters.
    pub offset: [Expr; 2],
    /// ∂(r_b − r_parent)/∂σ with the ancestors' joints fixed: the velocity
    /// of the centre of gravity relative to the parent's frame per unit σ̇,
    /// world frame, m per unit of σ.
    pub axis: [Expr; 2],
    /// m_b, kg.
    pub mass: Expr,
    /// J_b about the centre of gravity, kg·m².
    pub inertia: Expr,
}

/// The bodies as a tree of one-degree-of-freedom joints, parents before
/// children, one joint per coordinate.
#[derive(Debug, Clone)]
pub struct KinematicTree {
    pub joints: Vec<Joint>,
    /// The generalized forces the tree's dynamics does not produce: Q − ∂V_s/∂q − ∂D/∂q̇,
    /// with V_s the potentials other than gravity (per coordinate unit: N or N·m).
    pub applied: Vec<Expr>,
}

/// Why the bodies do not form a [`KinematicTree`] ([`crate::tree`]): the
/// first test of the recovery that they fail, with the names it concerns.
/// Not an error: such a mechanism keeps the mass-matrix form. Its
/// `Display`, beside the tests in [`crate::tree`], is the sentence that
/// the generated docs quote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum NotATree {
    /// Not one body per coordinate.
    BodyCount { bodies: usize, coordinates: usize },
    /// A body's mass or inertia depends on the coordinates.
    VariableInertia { body: String },
    /// Two bodies move with the same set of coordinates.
    SameCoordinates { first: String, second: String },
    /// No body moves with all of this body's coordinates but one.
    NoParent { body: String },
    /// More than one body does (a closed loop).
    SeveralParents { body: String },
    /// The body adds no coordinate, or more than one, to its parent's.
    NoOwnCoordinate { body: String },
    /// A coordinate is the own coordinate of two bodies.
    SharedCoordinate { coordinate: String, first: String, second: String },
    /// The angle relative to the parent is not linear in the coordinates
    /// with rational coefficients.
    NonlinearAngle { body: String },
    /// The joint variable does not use the body's own coordinate.
    JointWithoutOwn { body: String, coordinate: String },
    /// The joint variable uses a coordinate that is not an ancestor's.
    NotAnAncestor { body: String, coordinate: String },
    /// The own coordinate's coefficient in the joint variable has no
    /// reciprocal in 64-bit rationals.
    NoReciprocal { body: String, coefficient: Rational, coordinate: String },
}

/// Wall time of the phases of [`crate::derive()`], for benchmarks (`lagrangen bench`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Timings {
    /// From the start to the equations of motion M, h and Q (their share of
    /// derive and simplify), s.
    pub equations: f64,
    /// Forming M, the body Jacobians and every partial derivative, s.
    pub derive: f64,
    /// Expansion and rewriting (definitions, exact trigonometric values)
    /// on the symbolica thread, s. The rows that `Ctx::rows` derives on its
    /// helper thread meanwhile are not counted here; the symbolica thread's
    /// wait for them is counted in `derive`.
    pub simplify: f64,
    /// Units and domain checks, s (on the caller's thread, beside the
    /// linearization).
    pub checks: f64,
    /// Linearization at the declared equilibria, s (on the symbolica thread,
    /// beside the checks).
    pub linearize: f64,
    /// The largest bound on expanded terms met in the derivation
    /// ([`crate::algebra::poly::expanded_terms`]), against
    /// [`crate::limits::MAX_EXPANDED_TERMS`]: how close the model came to
    /// the limit.
    pub peak_expanded_terms: f64,
}

impl Derivation {
    pub fn nq(&self) -> usize {
        self.q.len()
    }
    pub fn nu(&self) -> usize {
        self.u.len()
    }
    /// The EL residual M q̈ + h − Q of coordinate i, with q̈ as symbols.
    pub fn residual(&self, i: usize) -> Expr {
        let mut t: Vec<Expr> = (0..self.nq())
            .map(|k| Expr::mul(vec![self.mass_matrix[i][k].clone(), Expr::sym(&self.qdd[k])]))
            .collect();
        t.push(self.bias[i].clone());
        t.push(Expr::mul(vec![Expr::num(-1), self.gen_forces[i].clone()]));
        Expr::add(t)
    }

    /// Replaces every definition by its expression (recursively), giving an
    /// expression in coordinates, velocities, inputs and parameters only.
    pub fn inline_definitions(&self, e: &Expr) -> Expr {
        inline_definitions(e, &self.definitions)
    }

    /// Evaluates an expression at a state with the parameter values of the
    /// model (or the ones given), computing definitions first.
    pub fn eval(&self, e: &Expr, vars: &BTreeMap<String, f64>) -> f64 {
        let env = self.env(vars);
        e.eval(&|s| lookup(&env, s))
    }

    /// The numeric environment: `vars`, then parameter defaults, then definitions.
    pub fn env(&self, vars: &BTreeMap<String, f64>) -> BTreeMap<String, f64> {
        let mut env: BTreeMap<String, f64> = self.model.param_values();
        env.extend(vars.iter().map(|(k, v)| (k.clone(), *v)));
        for (name, d) in &self.definitions {
            let v = d.eval(&|s| lookup(&env, s));
            env.insert(name.clone(), v);
        }
        env
    }
}

/// Stability of an equilibrium from the eigenvalues of A.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stability {
    /// All eigenvalues have negative real parts.
    AsymptoticallyStable,
    /// Some eigenvalues on the imaginary axis, none to the right.
    Marginal,
    /// Some eigenvalue has a positive real part.
    Unstable,
}

impl Stability {
    /// The verdict in words, as reports print it ("asymptotically stable").
    pub fn words(self) -> &'static str {
        match self {
            Stability::AsymptoticallyStable => "asymptotically stable",
            Stability::Marginal => "marginally stable (eigenvalues on the imaginary axis, none to the right)",
            Stability::Unstable => "unstable",
        }
    }
}

impl std::fmt::Display for Stability {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.words())
    }
}

#[derive(Debug, Clone)]
pub struct Linearization {
    pub name: String,
    /// q*, closed form in the parameters.
    pub q: Vec<Expr>,
    /// q* at the parameter values.
    pub q_values: Vec<f64>,
    /// M(q*).
    pub mass: Vec<Vec<Expr>>,
    /// K = ∂(Q − h)/∂q at the equilibrium.
    pub stiffness: Vec<Vec<Expr>>,
    /// C = ∂(Q − h)/∂q̇ at the equilibrium.
    pub damping: Vec<Vec<Expr>>,
    /// B_q(q*) = ∂Q/∂u.
    pub input: Vec<Vec<Expr>>,
    /// A and B in closed form (for up to three coordinates).
    pub a: Option<Vec<Vec<Expr>>>,
    pub b: Option<Vec<Vec<Expr>>>,
    /// A and B at the parameter values.
    pub a_values: Vec<Vec<f64>>,
    pub b_values: Vec<Vec<f64>>,
    /// Eigenvalues of A, (re, im), sorted by real part then imaginary part.
    pub eigenvalues: Vec<(f64, f64)>,
    pub stability: Stability,
}
