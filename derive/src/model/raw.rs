//! The mechanism file as TOML gives it: serde structs, one per table, with
//! no meaning attached yet ([`super::build`] checks and resolves them).

use serde::Deserialize;

/// `[[coordinate]]`: a generalized coordinate.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCoordinate {
    pub name: String,
    pub unit: String,
    #[serde(default)]
    pub description: String,
    /// `[lo, hi]` as expressions, for domain checks. Angles default to a full turn.
    #[serde(default)]
    pub range: Option<Vec<String>>,
    /// Solved from the `[[constraint]]`s rather than independent.
    #[serde(default)]
    pub dependent: bool,
    /// A dependent coordinate's first guess for the solve (an expression
    /// of the parameters); default the middle of its range.
    #[serde(default)]
    pub start: Option<String>,
}

/// `[[parameter]]`: a named constant with a value.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawParameter {
    pub name: String,
    pub value: f64,
    pub unit: String,
    #[serde(default)]
    pub description: String,
    /// The value must lie strictly above this (SI units).
    #[serde(default)]
    pub min: Option<f64>,
    /// The value must lie strictly below this (SI units).
    #[serde(default)]
    pub max: Option<f64>,
    /// The value must be positive (a mass, a length, an inertia).
    #[serde(default)]
    pub positive: bool,
}

/// `[[definition]]`: a named intermediate expression of coordinates and
/// parameters (for example β = l3² − l2²·sin²θ). Its unit is inferred.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDefinition {
    pub name: String,
    pub expr: String,
    #[serde(default)]
    pub description: String,
}

/// `[gravity]`: uniform gravity of magnitude `parameter` along `direction`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawGravity {
    pub parameter: String,
    /// A unit vector `[x, y]`; default `[0, -1]` (y up).
    #[serde(default = "default_down")]
    pub direction: Vec<f64>,
}

fn default_down() -> Vec<f64> {
    vec![0.0, -1.0]
}

/// `[[body]]`: a rigid body in the plane.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawBody {
    pub name: String,
    /// Mass, kg.
    pub mass: String,
    /// Moment of inertia about the centre of gravity, kg·m². Default 0 (a point mass).
    #[serde(default = "zero_string")]
    pub inertia: String,
    /// Position of the centre of gravity `[x, y]`, m.
    pub position: Vec<String>,
    /// Orientation angle, rad. Default 0 (translating body).
    #[serde(default = "zero_string")]
    pub angle: String,
    #[serde(default)]
    pub description: String,
}

fn zero_string() -> String {
    "0".into()
}

/// `[[potential]]`: a potential energy term (a spring, ...), J.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPotential {
    pub name: String,
    pub expr: String,
    #[serde(default)]
    pub description: String,
}

/// `[[damping]]`: viscous damping `coefficient · q̇` on a coordinate, i.e. a
/// Rayleigh term `½·c·q̇²`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDamping {
    pub coordinate: String,
    pub coefficient: String,
}

/// `[[input]]`: an external input. Either a generalized force on a
/// coordinate (`coordinate = "theta"`), or a force on a point along a
/// direction (`point`, `direction`), mapped to generalized forces by virtual
/// work: Q_i = F·(d·∂r/∂q_i).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawInput {
    pub name: String,
    pub unit: String,
    #[serde(default)]
    pub description: String,
    #[serde(default)]
    pub coordinate: Option<String>,
    #[serde(default)]
    pub point: Option<Vec<String>>,
    /// A unit vector `[x, y]` (expressions; they may depend on the
    /// coordinates). The force's magnitude is the input.
    #[serde(default)]
    pub direction: Option<Vec<String>>,
}

/// `[[output]]`: a named quantity computed from the state.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOutput {
    pub name: String,
    /// An expression of coordinates (`theta`), velocities (`theta_dot`) and parameters.
    #[serde(default)]
    pub expr: Option<String>,
    /// Or: the time derivative of another output.
    #[serde(default)]
    pub derivative_of: Option<String>,
    #[serde(default)]
    pub unit: Option<String>,
    #[serde(default)]
    pub description: String,
}

/// `[[drawing]]`: one primitive of the mechanism's picture, its points as
/// `[x, y]` expressions of the coordinates, parameters and definitions, m.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDrawing {
    /// `"point"`, `"segment"` or `"polyline"`.
    pub kind: String,
    pub points: Vec<Vec<String>>,
    #[serde(default)]
    pub label: String,
}

/// `[[equilibrium]]`: a named point of interest (q, with q̇ = 0 and u = 0).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawEquilibrium {
    pub name: String,
    pub q: Vec<String>,
    #[serde(default)]
    pub description: String,
}

/// `[[requirement]]`: a condition on the parameters that must hold,
/// `expr > 0`, with the message shown when it does not.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRequirement {
    pub expr: String,
    pub message: String,
}

/// `[[constraint]]`: a holonomic constraint φ(q) = 0 between the coordinates.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawConstraint {
    pub name: String,
    /// φ(q), in coordinates, parameters and definitions; the constraint is φ = 0.
    pub expr: String,
    #[serde(default)]
    pub description: String,
}

/// A whole mechanism file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawModel {
    #[serde(default)]
    pub name: Option<String>,
    #[serde(default)]
    pub description: String,
    #[serde(default)]
    pub coordinate: Vec<RawCoordinate>,
    #[serde(default)]
    pub parameter: Vec<RawParameter>,
    #[serde(default)]
    pub definition: Vec<RawDefinition>,
    #[serde(default)]
    pub gravity: Option<RawGravity>,
    #[serde(default)]
    pub body: Vec<RawBody>,
    #[serde(default)]
    pub potential: Vec<RawPotential>,
    #[serde(default)]
    pub damping: Vec<RawDamping>,
    /// A Rayleigh dissipation function D(q, q̇), W; adds ∂D/∂q̇ to the equations.
    #[serde(default)]
    pub rayleigh: Option<String>,
    #[serde(default)]
    pub input: Vec<RawInput>,
    #[serde(default)]
    pub output: Vec<RawOutput>,
    #[serde(default)]
    pub drawing: Vec<RawDrawing>,
    #[serde(default)]
    pub equilibrium: Vec<RawEquilibrium>,
    #[serde(default)]
    pub requirement: Vec<RawRequirement>,
    #[serde(default)]
    pub constraint: Vec<RawConstraint>,
}

/// The model with every free text (descriptions and messages) made inert
/// for terminals, reports and generated code ([`crate::text::escape`]).
pub(super) fn sanitized(mut raw: RawModel) -> RawModel {
    use crate::text::escape;
    let fix = |s: &mut String| *s = escape(s);
    fix(&mut raw.description);
    raw.coordinate.iter_mut().for_each(|x| fix(&mut x.description));
    raw.parameter.iter_mut().for_each(|x| fix(&mut x.description));
    raw.definition.iter_mut().for_each(|x| fix(&mut x.description));
    raw.body.iter_mut().for_each(|x| fix(&mut x.description));
    raw.potential.iter_mut().for_each(|x| fix(&mut x.description));
    raw.input.iter_mut().for_each(|x| fix(&mut x.description));
    raw.output.iter_mut().for_each(|x| fix(&mut x.description));
    raw.equilibrium.iter_mut().for_each(|x| fix(&mut x.description));
    raw.drawing.iter_mut().for_each(|x| fix(&mut x.label));
    raw.requirement.iter_mut().for_each(|x| fix(&mut x.message));
    raw.constraint.iter_mut().for_each(|x| fix(&mut x.description));
    raw
}
