//! From the raw tables to a [`Model`]: names declared in one namespace,
//! expressions parsed and their symbols resolved in order (parameters,
//! coordinates, definitions, then everything that may use them), arrays and
//! directions checked. One method per table.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use crate::algebra::expr::Expr;
use crate::error::{ErrorKind, ModelError, Result};
use crate::ident::{check_identifier, check_symbol};
use crate::model::raw::{RawModel, RawParameter};
use crate::model::types::{Body, Constraint, Coordinate, Definition, Drawing, Equilibrium, Input, InputKind, Model, Output, Parameter, Requirement, Src};
use crate::units::{Dim, parse_unit};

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

pub(super) struct Builder<'a> {
    path: &'a Path,
    text: &'a str,
    names: BTreeMap<String, String>,
    coords: Vec<Coordinate>,
    params: Vec<Parameter>,
    defs: Vec<Definition>,
}

impl<'a> Builder<'a> {
    pub(super) fn new(path: &'a Path, text: &'a str) -> Self {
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

    /// Builds the model table by table, in the order in which names become
    /// usable: an expression may use only what is declared before it.
    pub(super) fn build(mut self, raw: RawModel) -> Result<Model> {
        let name = self.model_name(&raw)?;
        self.require_tables(&raw)?;
        self.parameters(&raw)?;
        self.coordinates(&raw)?;
        self.ranges(&raw)?;
        self.starts(&raw)?;
        self.definitions(&raw)?;
        let gravity = self.gravity(&raw)?;
        let bodies = self.bodies(&raw)?;
        let potentials = self.potentials(&raw)?;
        let rayleigh = self.rayleigh(&raw)?;
        let inputs = self.inputs(&raw)?;
        let outputs = self.outputs(&raw)?;
        let drawings = self.drawings(&raw)?;
        let equilibria = self.equilibria(&raw)?;
        let requirements = self.requirements(&raw)?;
        let constraints = self.constraints(&raw)?;
        Ok(Model {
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
            drawings,
            equilibria,
            requirements,
            constraints,
        })
    }

    /// The value of a parameter-only expression at the parameter values
    /// and π (NaN when it uses anything else).
    fn at_parameters(&self, e: &Expr) -> f64 {
        e.eval(&|s| if s == "pi" { std::f64::consts::PI } else { self.params.iter().find(|p| p.name == s).map(|p| p.value).unwrap_or(f64::NAN) })
    }

    /// `name`, or the file stem, as a valid model name.
    fn model_name(&self, raw: &RawModel) -> Result<String> {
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
        Ok(name)
    }

    /// At least one coordinate and one body.
    fn require_tables(&self, raw: &RawModel) -> Result<()> {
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
        Ok(())
    }

    /// `[[parameter]]`: names, units and finite values.
    fn parameters(&mut self, raw: &RawModel) -> Result<()> {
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
            self.check_bounds(i, p)?;
            self.params.push(Parameter {
                name: p.name.clone(),
                value: p.value,
                unit: p.unit.clone(),
                dim,
                description: p.description.clone(),
            });
        }
        Ok(())
    }

    /// `[[coordinate]]`: names and units, with the default range [−π, π].
    fn coordinates(&mut self, raw: &RawModel) -> Result<()> {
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
                dependent: c.dependent,
                start: 0.0,
            });
        }
        Ok(())
    }

    /// `coordinate[i].range`: finite `[low, high]` with low < high, in parameters.
    fn ranges(&mut self, raw: &RawModel) -> Result<()> {
        for (i, c) in raw.coordinate.iter().enumerate() {
            let Some(range) = &c.range else { continue };
            let key = format!("coordinate[{i}].range");
            let [lo, hi] = self.pair(range, &key)?;
            let lo_e = self.expr(lo, &key, Scope::Params)?;
            let hi_e = self.expr(hi, &key, Scope::Params)?;
            let (l, h) = (self.at_parameters(&lo_e.expr), self.at_parameters(&hi_e.expr));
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
        Ok(())
    }

    /// `coordinate[i].start`: a parameter expression, only on a dependent
    /// coordinate; without it, the middle of the sample range.
    fn starts(&mut self, raw: &RawModel) -> Result<()> {
        for (i, c) in raw.coordinate.iter().enumerate() {
            let (lo, hi) = self.coords[i].sample_range();
            self.coords[i].start = 0.5 * (lo + hi);
            let Some(text) = &c.start else { continue };
            let key = format!("coordinate[{i}].start");
            if !c.dependent {
                return Err(self.err(
                    ErrorKind::Structure,
                    &key,
                    Some(text),
                    format!("only a dependent coordinate (`dependent = true`) has a start value; `{}` is independent", c.name),
                ));
            }
            let v = self.at_parameters(&self.expr(text, &key, Scope::Params)?.expr);
            if !v.is_finite() {
                return Err(self.err(ErrorKind::Structure, &key, Some(text), format!("the start value must be finite; it evaluates to {v}")));
            }
            self.coords[i].start = v;
        }
        Ok(())
    }

    /// `[[constraint]]`: φ(q) = 0 in the configuration, one per dependent
    /// coordinate (the marking's Jacobian is checked by [`super::closure`]).
    fn constraints(&mut self, raw: &RawModel) -> Result<Vec<Constraint>> {
        let mut out = Vec::new();
        for (i, c) in raw.constraint.iter().enumerate() {
            self.declare(&c.name, &format!("constraint[{i}].name"))?;
            let src = self.expr(&c.expr, &format!("constraint[{i}].expr"), Scope::Config)?;
            out.push(Constraint { name: c.name.clone(), src, description: c.description.clone() });
        }
        let dependent: Vec<&str> = self.coords.iter().filter(|c| c.dependent).map(|c| c.name.as_str()).collect();
        if dependent.len() != out.len() {
            return Err(self.err(
                ErrorKind::Structure,
                "constraint",
                None,
                format!(
                    "the model has {} constraints but {} dependent coordinates ({}): mark exactly one coordinate `dependent = true` per [[constraint]]",
                    out.len(),
                    dependent.len(),
                    if dependent.is_empty() { "none".to_string() } else { dependent.join(", ") }
                ),
            ));
        }
        if !out.is_empty() && !raw.equilibrium.is_empty() {
            return Err(self.err(
                ErrorKind::Structure,
                "equilibrium",
                None,
                "a model with [[constraint]]s cannot declare [[equilibrium]]s yet: the linearization on the constraint manifold is not implemented",
            ));
        }
        if out.len() >= self.coords.len() {
            return Err(self.err(
                ErrorKind::Structure,
                "constraint",
                None,
                format!("{} constraints on {} coordinates leave no degree of freedom", out.len(), self.coords.len()),
            ));
        }
        Ok(out)
    }

    /// `[[definition]]`: each may use the coordinates, the parameters and
    /// the definitions before it.
    fn definitions(&mut self, raw: &RawModel) -> Result<()> {
        for (i, d) in raw.definition.iter().enumerate() {
            self.declare_symbol(&d.name, &format!("definition[{i}].name"))?;
            let src = self.expr(&d.expr, &format!("definition[{i}].expr"), Scope::Config)?;
            self.defs.push(Definition { name: d.name.clone(), src, description: d.description.clone() });
        }
        Ok(())
    }

    /// `[gravity]`: a parameter and a finite unit direction.
    fn gravity(&self, raw: &RawModel) -> Result<Option<(String, [f64; 2])>> {
        let Some(g) = &raw.gravity else { return Ok(None) };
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
        Ok(Some((g.parameter.clone(), [dx, dy])))
    }

    /// `[[body]]`: mass and inertia in parameters, position and angle in the configuration.
    fn bodies(&mut self, raw: &RawModel) -> Result<Vec<Body>> {
        let mut bodies = Vec::new();
        for (i, b) in raw.body.iter().enumerate() {
            self.declare(&b.name, &format!("body[{i}].name"))?;
            let k = |f: &str| format!("body[{i}].{f}");
            // In the order of the file's keys, so the first error is the first bad key.
            let mass = self.expr(&b.mass, &k("mass"), Scope::Params)?;
            let inertia = self.expr(&b.inertia, &k("inertia"), Scope::Params)?;
            let [x, y] = self.pair(&b.position, &k("position"))?;
            bodies.push(Body {
                name: b.name.clone(),
                mass,
                inertia,
                position: [self.expr(x, &k("position[0]"), Scope::Config)?, self.expr(y, &k("position[1]"), Scope::Config)?],
                angle: self.expr(&b.angle, &k("angle"), Scope::Config)?,
                description: b.description.clone(),
            });
        }
        Ok(bodies)
    }

    /// `[[potential]]`: named potential energies in the configuration.
    fn potentials(&mut self, raw: &RawModel) -> Result<Vec<(String, Src)>> {
        let mut potentials = Vec::new();
        for (i, p) in raw.potential.iter().enumerate() {
            self.declare(&p.name, &format!("potential[{i}].name"))?;
            potentials.push((p.name.clone(), self.expr(&p.expr, &format!("potential[{i}].expr"), Scope::Config)?));
        }
        Ok(potentials)
    }

    /// The Rayleigh function D: ½ Σ c q̇² from `[[damping]]` (each
    /// coordinate at most once) plus the user's own `rayleigh`.
    fn rayleigh(&self, raw: &RawModel) -> Result<Option<Src>> {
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
        Ok((!ray_terms.is_empty()).then(|| Src {
            key: if raw.rayleigh.is_some() { "rayleigh".into() } else { "damping".into() },
            text: ray_text.join(" + "),
            expr: Expr::add(ray_terms),
        }))
    }

    /// `[[input]]`: a generalized force on a coordinate, or a force of
    /// unit direction on a point.
    fn inputs(&mut self, raw: &RawModel) -> Result<Vec<Input>> {
        let mut inputs = Vec::new();
        for (i, u) in raw.input.iter().enumerate() {
            let key = |f: &str| format!("input[{i}].{f}");
            self.declare_symbol(&u.name, &key("name"))?;
            let dim = self.unit(&u.unit, &key("unit"))?;
            let kind = self.input_kind(i, u)?;
            inputs.push(Input { name: u.name.clone(), unit: u.unit.clone(), dim, description: u.description.clone(), kind });
        }
        Ok(inputs)
    }

    /// What input `i` acts on: exactly `coordinate`, or `point` and `direction`.
    fn input_kind(&self, i: usize, u: &crate::model::raw::RawInput) -> Result<InputKind> {
        let key = |f: &str| format!("input[{i}].{f}");
        match (&u.coordinate, &u.point, &u.direction) {
            (Some(c), None, None) => {
                let Some(idx) = self.coords.iter().position(|x| &x.name == c) else {
                    return Err(self.err(ErrorKind::UnknownSymbol, &key("coordinate"), Some(c), format!("`{c}` is not a coordinate")));
                };
                Ok(InputKind::Generalized { coordinate: idx })
            }
            (None, Some(p), Some(d)) => {
                let [p0, p1] = self.pair(p, &key("point"))?;
                let [d0, d1] = self.pair(d, &key("direction"))?;
                let direction = [
                    self.expr(d0, &key("direction[0]"), Scope::Config)?,
                    self.expr(d1, &key("direction[1]"), Scope::Config)?,
                ];
                self.unit_direction(&direction, &key("direction"))?;
                Ok(InputKind::PointForce {
                    point: [self.expr(p0, &key("point[0]"), Scope::Config)?, self.expr(p1, &key("point[1]"), Scope::Config)?],
                    direction,
                })
            }
            _ => Err(self.err(
                ErrorKind::Structure,
                &format!("input[{i}]"),
                None,
                format!(
                    "input `{}` must give either `coordinate` (a generalized force) or both `point` and `direction` (a force on a point)",
                    u.name
                ),
            )),
        }
    }

    /// `[[output]]`: an expression of the state, or the time derivative of
    /// an output declared before it.
    fn outputs(&mut self, raw: &RawModel) -> Result<Vec<Output>> {
        let mut outputs: Vec<Output> = Vec::new();
        for (i, o) in raw.output.iter().enumerate() {
            let key = |f: &str| format!("output[{i}].{f}");
            self.declare(&o.name, &key("name"))?;
            let src = self.output_src(i, o, &outputs)?;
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
        Ok(outputs)
    }

    /// The expression of output `i`: its `expr`, or the expression of the
    /// output it is the derivative of (differentiated by the derivation).
    fn output_src(&self, i: usize, o: &crate::model::raw::RawOutput, before: &[Output]) -> Result<Src> {
        let key = |f: &str| format!("output[{i}].{f}");
        match (&o.expr, &o.derivative_of) {
            (Some(e), None) => self.expr(e, &key("expr"), Scope::State),
            (None, Some(of)) => {
                let Some(base) = before.iter().find(|x| &x.name == of) else {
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
                Ok(Src { key: key("derivative_of"), text: base.src.text.clone(), expr: base.src.expr.clone() })
            }
            _ => Err(self.err(
                ErrorKind::Structure,
                &format!("output[{i}]"),
                None,
                format!("output `{}` must give exactly one of `expr` and `derivative_of`", o.name),
            )),
        }
    }

    /// `[[drawing]]`: a known kind with as many points as it takes (at most
    /// [`crate::limits::MAX_DRAWING_POINTS`] in all), each point `[x, y]` in
    /// coordinates, parameters and definitions (their unit, m, is checked
    /// with the others').
    fn drawings(&self, raw: &RawModel) -> Result<Vec<Drawing>> {
        use lagrangen_runtime::ShapeKind;
        let total: usize = raw.drawing.iter().map(|d| d.points.len()).sum();
        if total > crate::limits::MAX_DRAWING_POINTS {
            return Err(self.err(
                ErrorKind::Structure,
                "drawing",
                None,
                format!("the drawing has {total} points, more than the limit of {}", crate::limits::MAX_DRAWING_POINTS),
            ));
        }
        let mut drawings = Vec::new();
        for (i, d) in raw.drawing.iter().enumerate() {
            let key = |f: &str| format!("drawing[{i}].{f}");
            let names: Vec<&str> = ShapeKind::ALL.iter().map(|k| k.name()).collect();
            let Some(kind) = ShapeKind::of_name(&d.kind) else {
                return Err(self.err(
                    ErrorKind::Structure,
                    &key("kind"),
                    Some(&d.kind),
                    format!("unknown kind of drawing `{}`: expected one of {}", d.kind, names.join(", ")),
                ));
            };
            if !kind.takes(d.points.len()) {
                let want = match kind {
                    ShapeKind::Point => "exactly one point",
                    ShapeKind::Segment => "exactly two points",
                    ShapeKind::Polyline => "two or more points",
                };
                return Err(self.err(
                    ErrorKind::Structure,
                    &key("points"),
                    Some(&format!("{:?}", d.points)),
                    format!("a {} takes {want}, this one has {}", kind.name(), d.points.len()),
                ));
            }
            let mut points = Vec::with_capacity(d.points.len());
            for (j, pt) in d.points.iter().enumerate() {
                let [x, y] = self.pair(pt, &key(&format!("points[{j}]")))?;
                points.push([
                    self.expr(x, &key(&format!("points[{j}][0]")), Scope::Config)?,
                    self.expr(y, &key(&format!("points[{j}][1]")), Scope::Config)?,
                ]);
            }
            drawings.push(Drawing { kind, label: d.label.clone(), points });
        }
        Ok(drawings)
    }

    /// `[[equilibrium]]`: one parameter-only value per coordinate.
    fn equilibria(&mut self, raw: &RawModel) -> Result<Vec<Equilibrium>> {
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
        Ok(equilibria)
    }

    /// A parameter's `min`, `max` and `positive`: finite, consistent, and
    /// met by its own value.
    fn check_bounds(&self, i: usize, p: &RawParameter) -> Result<()> {
        for (key, v) in [("min", p.min), ("max", p.max)] {
            if let Some(v) = v.filter(|v| !v.is_finite()) {
                return Err(self.err(ErrorKind::Structure, &format!("parameter[{i}].{key}"), None, format!("parameter `{}`: {key} = {v} is not a finite number", p.name)));
            }
        }
        let lo = if p.positive { Some(p.min.map_or(0.0, |m| m.max(0.0))) } else { p.min };
        if let (Some(lo), Some(hi)) = (lo, p.max)
            && lo >= hi
        {
            let key = if p.min.is_none() { "max" } else { "min" };
            return Err(self.err(ErrorKind::Structure, &format!("parameter[{i}].{key}"), None, format!("parameter `{}`: no value lies above {lo} and below {hi}", p.name)));
        }
        if let Some(why) = bound_violation(p, p.value) {
            return Err(self.err(ErrorKind::Structure, &format!("parameter[{i}].value"), None, format!("parameter `{}` = {}: {why}", p.name, p.value)));
        }
        Ok(())
    }

    /// The requirements that the parameters' `positive`, `min` and `max`
    /// stand for (`m > 0`, `l - (0.1) > 0`, `(2) - l > 0`), so that every
    /// `validate` (generated, run-time, the derivation's) refuses values
    /// outside them, naming the parameter.
    fn bound_requirements(&self, raw: &RawModel) -> Result<Vec<Requirement>> {
        let mut out = Vec::new();
        for (i, p) in raw.parameter.iter().enumerate() {
            let unit = if p.unit.is_empty() || p.unit == "1" { String::new() } else { format!(" {}", p.unit) };
            let mut push = |key: &str, text: String, message: String| -> Result<()> {
                let src = self.expr(&text, &format!("parameter[{i}].{key}"), Scope::Params)?;
                out.push(Requirement { src, message });
                Ok(())
            };
            if p.positive {
                push("positive", p.name.clone(), format!("parameter `{}` must be positive", p.name))?;
            }
            if let Some(m) = p.min {
                push("min", format!("{} - ({m:?})", p.name), format!("parameter `{}` must be above {m}{unit}", p.name))?;
            }
            if let Some(m) = p.max {
                push("max", format!("({m:?}) - {}", p.name), format!("parameter `{}` must be below {m}{unit}", p.name))?;
            }
        }
        Ok(out)
    }

    /// `[[requirement]]`: parameter expressions that must be positive,
    /// after those of the parameters' bounds.
    fn requirements(&self, raw: &RawModel) -> Result<Vec<Requirement>> {
        let mut requirements = self.bound_requirements(raw)?;
        for (i, r) in raw.requirement.iter().enumerate() {
            let src = self.expr(&r.expr, &format!("requirement[{i}].expr"), Scope::Params)?;
            let v = self.at_parameters(&src.expr);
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
        Ok(requirements)
    }
}

/// Why `value` breaks parameter `p`'s bounds, if it does.
fn bound_violation(p: &RawParameter, value: f64) -> Option<String> {
    if p.positive && !(value > 0.0) {
        return Some("must be positive (`positive = true`)".into());
    }
    if let Some(m) = p.min.filter(|m| !(value > *m)) {
        return Some(format!("must be above min = {m}"));
    }
    if let Some(m) = p.max.filter(|m| !(value < *m)) {
        return Some(format!("must be below max = {m}"));
    }
    None
}
