//! Mechanism files: the TOML format, its validation, and the validated
//! [`Model`].
//!
//! The format is documented for users in README.md ("Mechanism files"); this
//! module is its reference implementation. Loading goes: TOML → raw serde
//! structs → names checked → expressions parsed (symbolica's parser) →
//! symbols resolved → units checked → requirements checked.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::{ErrorKind, ModelError, Result};
use crate::algebra::expr::Expr;
use crate::ident::{check_identifier, check_symbol};
use crate::units::{Dim, parse_unit};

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
    pub equilibrium: Vec<RawEquilibrium>,
    #[serde(default)]
    pub requirement: Vec<RawRequirement>,
}

/// The model with every free text (descriptions and messages) made inert
/// for terminals, reports and generated code ([`crate::text::escape`]).
fn sanitized(mut raw: RawModel) -> RawModel {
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
    raw.requirement.iter_mut().for_each(|x| fix(&mut x.message));
    raw
}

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
    pub equilibria: Vec<Equilibrium>,
    pub requirements: Vec<Requirement>,
}

/// Which symbols an expression may use.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Scope {
    /// Parameters only.
    Params,
    /// Coordinates, parameters and definitions.
    Config,
    /// Also velocities `_dot`.
    State,
}

impl Model {
    /// Reads and validates a mechanism file.
    pub fn load(path: impl AsRef<Path>) -> Result<Model> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| {
            ModelError::new(ErrorKind::Io, path, "", None, format!("cannot read the file: {e}"))
        })?;
        Model::from_str(&text, path)
    }

    /// The model's name as the file declares it (`name = "…"`, else the
    /// file stem), read without validating the file or starting the
    /// symbolic engine; `None` when the text is not TOML or the name is not
    /// a valid model name (then [`Model::from_str`] gives the error).
    /// Code generation uses it to name output files before deriving.
    pub fn declared_name(text: &str, path: &Path) -> Option<String> {
        let table: toml::Table = text.parse().ok()?;
        let name = match table.get("name") {
            Some(v) => v.as_str()?.to_string(),
            None => path.file_stem()?.to_str()?.to_string(),
        };
        crate::ident::check_identifier(&name).is_none().then_some(name)
    }

    /// Parses and validates a mechanism given as text; `path` names it in errors.
    ///
    /// Runs on the symbolic engine thread as one job, so that its many
    /// expression parses do not each cross threads.
    pub fn from_str(text: &str, path: &Path) -> Result<Model> {
        let (text, path) = (text.to_string(), path.to_path_buf());
        let file = path.clone();
        crate::algebra::sym::run(move || Model::from_str_on_engine(&text, &path))
            .map_err(|e| ModelError::new(ErrorKind::Engine, &file, "", None, e.0))?
    }

    fn from_str_on_engine(text: &str, path: &Path) -> Result<Model> {
        let raw: RawModel = toml::from_str(text).map_err(|e| {
            let at = e
                .span()
                .map(|s| {
                    let line = text[..s.start].matches('\n').count() + 1;
                    format!(" (line {line})")
                })
                .unwrap_or_default();
            ModelError::new(
                ErrorKind::Toml,
                path,
                "",
                None,
                format!("invalid TOML{at}: {}", e.message()),
            )
        })?;
        Builder::new(path, text).build(sanitized(raw))
    }

    pub fn nq(&self) -> usize {
        self.coordinates.len()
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

struct Builder<'a> {
    path: &'a Path,
    text: &'a str,
    names: BTreeMap<String, String>,
    coords: Vec<Coordinate>,
    params: Vec<Parameter>,
    defs: Vec<Definition>,
}

impl<'a> Builder<'a> {
    fn new(path: &'a Path, text: &'a str) -> Self {
        Builder { path, text, names: BTreeMap::new(), coords: vec![], params: vec![], defs: vec![] }
    }

    /// Checks that a point force's direction is a unit vector: its length
    /// within 1e-9 of 1 at nine points across the coordinates' sample
    /// ranges, at the parameter values. A zero direction would silently
    /// drop the force, and a longer one silently scale it; the magnitude of
    /// a point force is its input.
    fn unit_direction(&self, d: &[Src; 2], key: &str) -> Result<()> {
        const SAMPLES: usize = 9;
        for k in 0..SAMPLES {
            let mut env: BTreeMap<String, f64> = self.params.iter().map(|p| (p.name.clone(), p.value)).collect();
            for (ci, c) in self.coords.iter().enumerate() {
                let (lo, hi) = c.sample_range();
                // A different phase per coordinate, so that the samples are not all on a diagonal.
                let s = ((k * (2 * ci + 3)) % SAMPLES) as f64 / (SAMPLES - 1) as f64;
                env.insert(c.name.clone(), lo + (hi - lo) * s);
            }
            for def in &self.defs {
                let v = def.src.expr.eval(&|s| env.get(s).copied().unwrap_or(f64::NAN));
                env.insert(def.name.clone(), v);
            }
            let at = |e: &Expr| e.eval(&|s| env.get(s).copied().unwrap_or(f64::NAN));
            let (x, y) = (at(&d[0].expr), at(&d[1].expr));
            let n = x.hypot(y);
            if !((n - 1.0).abs() <= 1e-9) {
                let point: Vec<String> = self.coords.iter().map(|c| format!("{} = {:.4}", c.name, env[&c.name])).collect();
                return Err(self.err(
                    ErrorKind::Structure,
                    key,
                    Some(&format!("[{}, {}]", d[0].text, d[1].text)),
                    format!(
                        "a force direction must be a unit vector (the input is the force's magnitude), but its length is {n} at {}; \
                         divide it by its length, or scale the input",
                        point.join(", ")
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The two entries of an `[x, y]` array, or an error that names the key
    /// when it has another length.
    fn pair<'v, T: std::fmt::Debug>(&self, v: &'v [T], key: &str) -> Result<[&'v T; 2]> {
        match v {
            [x, y] => Ok([x, y]),
            _ => Err(self.err(
                ErrorKind::Structure,
                key,
                Some(&format!("{v:?}")),
                format!("expected exactly two entries [x, y] (the model is planar), found {}", v.len()),
            )),
        }
    }

    fn err(&self, kind: ErrorKind, key: &str, expr: Option<&str>, msg: impl Into<String>) -> ModelError {
        ModelError::new(kind, self.path, key, expr, msg)
    }

    /// Checks a name and registers it in the shared namespace.
    fn declare(&mut self, name: &str, key: &str) -> Result<()> {
        self.declare_as(name, key, false)
    }

    /// Declares a name used as a variable in expressions.
    fn declare_symbol(&mut self, name: &str, key: &str) -> Result<()> {
        self.declare_as(name, key, true)
    }

    fn declare_as(&mut self, name: &str, key: &str, symbol: bool) -> Result<()> {
        let bad = if symbol { check_symbol(name) } else { check_identifier(name) };
        if let Some(why) = bad {
            return Err(self.err(ErrorKind::InvalidIdentifier, key, Some(name), why));
        }
        if let Some(prev) = self.names.get(name) {
            return Err(self.err(
                ErrorKind::DuplicateName,
                key,
                Some(name),
                format!("the name `{name}` is already used by `{prev}`"),
            ));
        }
        self.names.insert(name.to_owned(), key.to_owned());
        Ok(())
    }

    fn unit(&self, s: &str, key: &str) -> Result<Dim> {
        parse_unit(s).map_err(|m| self.err(ErrorKind::Dimension, key, Some(s), m))
    }

    fn expr(&self, text: &str, key: &str, scope: Scope) -> Result<Src> {
        let expr = crate::algebra::sym::parse_expr(text)
            .map_err(|m| self.err(ErrorKind::Parse, key, Some(text), m))?;
        for s in expr.symbols() {
            let ok = s == "pi" || self.params.iter().any(|p| p.name == s)
                || (scope != Scope::Params
                    && (self.coords.iter().any(|c| c.name == s)
                        || self.defs.iter().any(|d| d.name == s)))
                || (scope == Scope::State && self.coords.iter().any(|c| c.velocity() == s));
            if !ok {
                let allowed = match scope {
                    Scope::Params => "parameters",
                    Scope::Config => "coordinates, parameters and definitions",
                    Scope::State => "coordinates, their velocities (`_dot`), parameters and definitions",
                };
                return Err(self.err(
                    ErrorKind::UnknownSymbol,
                    key,
                    Some(text),
                    format!("unknown symbol `{s}`: this expression may use only {allowed}"),
                ));
            }
        }
        Ok(Src { key: key.to_owned(), text: text.to_owned(), expr })
    }

    fn build(mut self, raw: RawModel) -> Result<Model> {
        let name = match &raw.name {
            Some(n) => n.clone(),
            None => self
                .path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default(),
        };
        if let Some(why) = check_identifier(&name) {
            return Err(self.err(ErrorKind::InvalidIdentifier, "name", Some(&name), why));
        }
        if raw.coordinate.is_empty() {
            return Err(self.err(
                ErrorKind::Structure,
                "coordinate",
                None,
                "the model has no generalized coordinates: add at least one [[coordinate]]",
            ));
        }
        if raw.body.is_empty() {
            return Err(self.err(
                ErrorKind::Structure,
                "body",
                None,
                "the model has no bodies: add at least one [[body]]",
            ));
        }
        for (i, p) in raw.parameter.iter().enumerate() {
            let key = format!("parameter[{i}].name");
            self.declare_symbol(&p.name, &key)?;
            let dim = self.unit(&p.unit, &format!("parameter[{i}].unit"))?;
            if !p.value.is_finite() {
                return Err(self.err(
                    ErrorKind::Structure,
                    &format!("parameter[{i}].value"),
                    None,
                    format!("parameter `{}` has a non-finite value", p.name),
                ));
            }
            self.params.push(Parameter {
                name: p.name.clone(),
                value: p.value,
                unit: p.unit.clone(),
                dim,
                description: p.description.clone(),
            });
        }
        for (i, c) in raw.coordinate.iter().enumerate() {
            self.declare_symbol(&c.name, &format!("coordinate[{i}].name"))?;
            let dim = self.unit(&c.unit, &format!("coordinate[{i}].unit"))?;
            self.coords.push(Coordinate {
                name: c.name.clone(),
                unit: c.unit.clone(),
                dim,
                description: c.description.clone(),
                range: (-std::f64::consts::PI, std::f64::consts::PI),
                range_declared: false,
            });
        }
        let values = |b: &Builder, e: &Expr| -> f64 {
            e.eval(&|s| b.params.iter().find(|p| p.name == s).map(|p| p.value).unwrap_or(f64::NAN))
        };
        for (i, c) in raw.coordinate.iter().enumerate() {
            if let Some(range) = &c.range {
                let key = format!("coordinate[{i}].range");
                let [lo, hi] = self.pair(range, &key)?;
                let lo_e = self.expr(lo, &key, Scope::Params)?;
                let hi_e = self.expr(hi, &key, Scope::Params)?;
                let (l, h) = (values(&self, &lo_e.expr), values(&self, &hi_e.expr));
                if !(l.is_finite() && h.is_finite()) {
                    return Err(self.err(
                        ErrorKind::Structure,
                        &key,
                        Some(&format!("[{lo}, {hi}]")),
                        format!("the range must be finite; it evaluates to [{l}, {h}]"),
                    ));
                }
                if !(l < h) {
                    return Err(self.err(
                        ErrorKind::Structure,
                        &key,
                        Some(&format!("[{lo}, {hi}]")),
                        "the range must be [low, high] with low < high",
                    ));
                }
                self.coords[i].range = (l, h);
                self.coords[i].range_declared = true;
            }
        }
        for (i, d) in raw.definition.iter().enumerate() {
            self.declare_symbol(&d.name, &format!("definition[{i}].name"))?;
            let src = self.expr(&d.expr, &format!("definition[{i}].expr"), Scope::Config)?;
            self.defs.push(Definition { name: d.name.clone(), src, description: d.description.clone() });
        }
        let gravity = match &raw.gravity {
            None => None,
            Some(g) => {
                if !self.params.iter().any(|p| p.name == g.parameter) {
                    return Err(self.err(
                        ErrorKind::UnknownSymbol,
                        "gravity.parameter",
                        Some(&g.parameter),
                        format!("gravity names `{}`, which is not a parameter", g.parameter),
                    ));
                }
                let [&dx, &dy] = self.pair(&g.direction, "gravity.direction")?;
                let n = dx.hypot(dy);
                // NaN fails every comparison: written so that it fails this one.
                if !(dx.is_finite() && dy.is_finite() && (n - 1.0).abs() <= 1e-9) {
                    return Err(self.err(
                        ErrorKind::Structure,
                        "gravity.direction",
                        Some(&format!("{:?}", g.direction)),
                        format!("the gravity direction must be a unit vector of finite numbers; its length is {n}"),
                    ));
                }
                Some((g.parameter.clone(), [dx, dy]))
            }
        };
        let mut bodies = Vec::new();
        for (i, b) in raw.body.iter().enumerate() {
            self.declare(&b.name, &format!("body[{i}].name"))?;
            let k = |f: &str| format!("body[{i}].{f}");
            bodies.push(Body {
                name: b.name.clone(),
                mass: self.expr(&b.mass, &k("mass"), Scope::Params)?,
                inertia: self.expr(&b.inertia, &k("inertia"), Scope::Params)?,
                position: [
                    self.expr(self.pair(&b.position, &k("position"))?[0], &k("position[0]"), Scope::Config)?,
                    self.expr(self.pair(&b.position, &k("position"))?[1], &k("position[1]"), Scope::Config)?,
                ],
                angle: self.expr(&b.angle, &k("angle"), Scope::Config)?,
                description: b.description.clone(),
            });
        }
        let mut potentials = Vec::new();
        for (i, p) in raw.potential.iter().enumerate() {
            self.declare(&p.name, &format!("potential[{i}].name"))?;
            potentials.push((p.name.clone(), self.expr(&p.expr, &format!("potential[{i}].expr"), Scope::Config)?));
        }
        // Rayleigh function: ½ Σ c q̇² plus the user's own.
        let mut ray_terms = Vec::new();
        let mut ray_text = Vec::new();
        let mut damped = BTreeSet::new();
        for (i, d) in raw.damping.iter().enumerate() {
            let key = format!("damping[{i}]");
            let Some(c) = self.coords.iter().find(|c| c.name == d.coordinate) else {
                return Err(self.err(
                    ErrorKind::UnknownSymbol,
                    &format!("{key}.coordinate"),
                    Some(&d.coordinate),
                    format!("`{}` is not a coordinate", d.coordinate),
                ));
            };
            if !damped.insert(c.name.clone()) {
                return Err(self.err(
                    ErrorKind::DuplicateName,
                    &format!("{key}.coordinate"),
                    Some(&d.coordinate),
                    format!("coordinate `{}` is damped twice", d.coordinate),
                ));
            }
            let v = c.velocity();
            let coef = self.expr(&d.coefficient, &format!("{key}.coefficient"), Scope::Config)?;
            ray_text.push(format!("({})*{v}^2/2", d.coefficient));
            ray_terms.push(Expr::mul(vec![
                Expr::rat(crate::algebra::expr::Rational::HALF),
                coef.expr,
                Expr::pow(Expr::sym(&v), crate::algebra::expr::Rational::int(2)),
            ]));
        }
        if let Some(r) = &raw.rayleigh {
            let src = self.expr(r, "rayleigh", Scope::State)?;
            ray_text.push(r.clone());
            ray_terms.push(src.expr);
        }
        let rayleigh = (!ray_terms.is_empty()).then(|| Src {
            key: if raw.rayleigh.is_some() { "rayleigh".into() } else { "damping".into() },
            text: ray_text.join(" + "),
            expr: Expr::add(ray_terms),
        });
        let mut inputs = Vec::new();
        for (i, u) in raw.input.iter().enumerate() {
            let key = |f: &str| format!("input[{i}].{f}");
            self.declare_symbol(&u.name, &key("name"))?;
            let dim = self.unit(&u.unit, &key("unit"))?;
            let kind = match (&u.coordinate, &u.point, &u.direction) {
                (Some(c), None, None) => {
                    let Some(idx) = self.coords.iter().position(|x| &x.name == c) else {
                        return Err(self.err(
                            ErrorKind::UnknownSymbol,
                            &key("coordinate"),
                            Some(c),
                            format!("`{c}` is not a coordinate"),
                        ));
                    };
                    InputKind::Generalized { coordinate: idx }
                }
                (None, Some(p), Some(d)) => {
                    let [p0, p1] = self.pair(p, &key("point"))?;
                    let [d0, d1] = self.pair(d, &key("direction"))?;
                    let direction = [
                        self.expr(d0, &key("direction[0]"), Scope::Config)?,
                        self.expr(d1, &key("direction[1]"), Scope::Config)?,
                    ];
                    self.unit_direction(&direction, &key("direction"))?;
                    InputKind::PointForce {
                        point: [self.expr(p0, &key("point[0]"), Scope::Config)?, self.expr(p1, &key("point[1]"), Scope::Config)?],
                        direction,
                    }
                }
                _ => {
                    return Err(self.err(
                        ErrorKind::Structure,
                        &format!("input[{i}]"),
                        None,
                        format!(
                            "input `{}` must give either `coordinate` (a generalized force) or both `point` and `direction` (a force on a point)",
                            u.name
                        ),
                    ));
                }
            };
            inputs.push(Input { name: u.name.clone(), unit: u.unit.clone(), dim, description: u.description.clone(), kind });
        }
        let mut outputs: Vec<Output> = Vec::new();
        for (i, o) in raw.output.iter().enumerate() {
            let key = |f: &str| format!("output[{i}].{f}");
            self.declare(&o.name, &key("name"))?;
            let src = match (&o.expr, &o.derivative_of) {
                (Some(e), None) => self.expr(e, &key("expr"), Scope::State)?,
                (None, Some(of)) => {
                    let Some(base) = outputs.iter().find(|x| &x.name == of) else {
                        return Err(self.err(
                            ErrorKind::UnknownSymbol,
                            &key("derivative_of"),
                            Some(of),
                            format!("`{of}` is not an output declared before this one"),
                        ));
                    };
                    if base.is_derivative {
                        return Err(self.err(
                            ErrorKind::Structure,
                            &key("derivative_of"),
                            Some(of),
                            format!("`{of}` is itself a derivative; second derivatives need accelerations and are not supported"),
                        ));
                    }
                    Src { key: key("derivative_of"), text: base.src.text.clone(), expr: base.src.expr.clone() }
                }
                _ => {
                    return Err(self.err(
                        ErrorKind::Structure,
                        &format!("output[{i}]"),
                        None,
                        format!("output `{}` must give exactly one of `expr` and `derivative_of`", o.name),
                    ));
                }
            };
            if let Some(u) = &o.unit {
                self.unit(u, &key("unit"))?;
            }
            outputs.push(Output {
                name: o.name.clone(),
                unit: o.unit.clone(),
                description: o.description.clone(),
                src,
                is_derivative: o.derivative_of.is_some(),
            });
        }
        let mut equilibria = Vec::new();
        for (i, e) in raw.equilibrium.iter().enumerate() {
            let key = |f: &str| format!("equilibrium[{i}].{f}");
            self.declare(&e.name, &key("name"))?;
            if e.q.len() != self.coords.len() {
                return Err(self.err(
                    ErrorKind::Structure,
                    &key("q"),
                    Some(&format!("{:?}", e.q)),
                    format!(
                        "equilibrium `{}` gives {} coordinate values, the model has {} coordinates",
                        e.name,
                        e.q.len(),
                        self.coords.len()
                    ),
                ));
            }
            let q = e
                .q
                .iter()
                .enumerate()
                .map(|(j, s)| self.expr(s, &format!("equilibrium[{i}].q[{j}]"), Scope::Params))
                .collect::<Result<Vec<_>>>()?;
            equilibria.push(Equilibrium { name: e.name.clone(), q, description: e.description.clone() });
        }
        let mut requirements = Vec::new();
        for (i, r) in raw.requirement.iter().enumerate() {
            let src = self.expr(&r.expr, &format!("requirement[{i}].expr"), Scope::Params)?;
            let v = values(&self, &src.expr);
            if !(v > 0.0) {
                return Err(self.err(
                    ErrorKind::Requirement,
                    &format!("requirement[{i}].expr"),
                    Some(&r.expr),
                    format!("{} (the requirement `{} > 0` gives {v} at the parameter values)", r.message, r.expr),
                ));
            }
            requirements.push(Requirement { src, message: r.message.clone() });
        }
        let model = Model {
            file: self.path.to_path_buf(),
            source: self.text.to_owned(),
            name,
            description: raw.description,
            coordinates: self.coords,
            parameters: self.params,
            definitions: self.defs,
            gravity,
            bodies,
            potentials,
            rayleigh,
            inputs,
            outputs,
            equilibria,
            requirements,
        };
        crate::dims::check_model(&model)?;
        Ok(model)
    }
}
