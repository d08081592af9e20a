//! Dimensional analysis of expressions.
//!
//! Every parameter and coordinate carries a unit; velocities have the unit
//! of their coordinate per second, definitions get the unit of their
//! expression. [`dim_of`] infers the dimension of an expression and fails on
//! the first inconsistent sum, non-dimensionless function argument or
//! irrational power of a dimensioned quantity.

use std::collections::BTreeMap;

use crate::error::{ErrorKind, ModelError, Result};
use crate::algebra::expr::Expr;
use crate::model::types::{InputKind, Model, Src};
use crate::units::Dim;

/// Dimensions of every name a model's expressions can use.
pub fn symbol_dims(model: &Model) -> BTreeMap<String, Dim> {
    let mut m = BTreeMap::new();
    m.insert("pi".to_string(), Dim::ONE);
    for p in &model.parameters {
        m.insert(p.name.clone(), p.dim);
    }
    for c in &model.coordinates {
        m.insert(c.name.clone(), c.dim);
        m.insert(c.velocity(), c.dim / Dim::TIME);
        m.insert(c.acceleration(), c.dim / Dim::TIME.powi(2));
    }
    for u in &model.inputs {
        m.insert(u.name.clone(), u.dim);
    }
    for d in &model.definitions {
        if let Ok(dim) = dim_of(&d.src.expr, &m) {
            m.insert(d.name.clone(), dim);
        }
    }
    m
}

/// An expression whose terms disagree in their units, or that uses a
/// name without one: the message names the inconsistent part.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct DimError(pub String);

impl From<DimError> for String {
    fn from(e: DimError) -> String {
        e.0
    }
}

/// The dimension of `e`, or a message naming the inconsistent part.
pub fn dim_of(e: &Expr, dims: &BTreeMap<String, Dim>) -> Result<Dim, DimError> {
    match e {
        Expr::Num(_) => Ok(Dim::ONE),
        Expr::Sym(s) => dims.get(s.as_str()).copied().ok_or_else(|| DimError(format!("`{s}` has no known unit"))),
        Expr::Add(v) => {
            let mut first: Option<(Dim, &Expr)> = None;
            for t in v.iter() {
                let d = dim_of(t, dims)?;
                match first {
                    None => first = Some((d, t)),
                    Some((d0, t0)) if d0 != d => {
                        return Err(DimError(format!(
                            "the term `{t}` has unit {d} but the term `{t0}` has unit {d0}; they cannot be added"
                        )));
                    }
                    _ => {}
                }
            }
            Ok(first.map(|(d, _)| d).unwrap_or(Dim::ONE))
        }
        Expr::Mul(v) => v.iter().try_fold(Dim::ONE, |acc, t| Ok(acc * dim_of(t, dims)?)),
        Expr::Pow(b, p) => {
            let d = dim_of(b, dims)?;
            d.pow_rational(p.num, p.den)
                .ok_or_else(|| DimError(format!("`{b}` with unit {d} cannot be raised to the power {p}")))
        }
        Expr::Fun(f, a) => {
            let d = dim_of(a, dims)?;
            if !d.is_dimensionless() {
                return Err(DimError(format!(
                    "the argument of {} must be dimensionless, but `{a}` has unit {d}",
                    f.name()
                )));
            }
            Ok(Dim::ONE)
        }
    }
}

/// Checks that `e` has dimension `want`, term by term for sums.
pub fn expect_dim(
    model: &Model,
    dims: &BTreeMap<String, Dim>,
    key: &str,
    text: &str,
    e: &Expr,
    want: Dim,
    what: &str,
) -> Result<()> {
    let fail = |msg: String| ModelError::new(ErrorKind::Dimension, &model.file, key, Some(text), msg);
    let terms: Vec<&Expr> = match e {
        Expr::Add(v) => v.iter().collect(),
        other => vec![other],
    };
    for t in terms {
        if t.is_zero() {
            continue;
        }
        let d = dim_of(t, dims).map_err(|e| fail(e.0))?;
        if d != want {
            return Err(fail(format!("{what} must have unit {want}, but the term `{t}` has unit {d}")));
        }
    }
    Ok(())
}

/// Checks the units of everything a model declares.
pub fn check_model(model: &Model) -> Result<()> {
    let dims = symbol_dims(model);
    for d in &model.definitions {
        dim_of(&d.src.expr, &dims).map_err(|m| {
            ModelError::new(ErrorKind::Dimension, &model.file, &d.src.key, Some(&d.src.text), m)
        })?;
    }
    let chk = |s: &Src, want: Dim, what: &str| {
        expect_dim(model, &dims, &s.key, &s.text, &s.expr, want, what)
    };
    if let Some((g, _)) = &model.gravity {
        let d = dims[g];
        if d != Dim([0, 1, -2]) {
            return Err(ModelError::new(
                ErrorKind::Dimension,
                &model.file,
                "gravity.parameter",
                Some(g),
                format!("the gravity parameter must have unit m/s^2, `{g}` has {d}"),
            ));
        }
    }
    for b in &model.bodies {
        chk(&b.mass, Dim::MASS, "a mass")?;
        chk(&b.inertia, Dim([1, 2, 0]), "a moment of inertia")?;
        chk(&b.position[0], Dim::LENGTH, "a position")?;
        chk(&b.position[1], Dim::LENGTH, "a position")?;
        chk(&b.angle, Dim::ONE, "an angle")?;
    }
    for (_, p) in &model.potentials {
        chk(p, Dim::ENERGY, "a potential energy")?;
    }
    if let Some(r) = &model.rayleigh {
        chk(r, Dim::ENERGY / Dim::TIME, "a Rayleigh dissipation function")?;
    }
    for u in &model.inputs {
        match &u.kind {
            InputKind::Generalized { coordinate } => {
                let want = Dim::ENERGY / model.coordinates[*coordinate].dim;
                if u.dim != want {
                    return Err(ModelError::new(
                        ErrorKind::Dimension,
                        &model.file,
                        format!("input.{}.unit", u.name),
                        Some(&u.unit),
                        format!(
                            "a generalized force on `{}` must have unit {want}, `{}` has {}",
                            model.coordinates[*coordinate].name, u.name, u.dim
                        ),
                    ));
                }
            }
            InputKind::PointForce { point, direction } => {
                if u.dim != Dim::FORCE {
                    return Err(ModelError::new(
                        ErrorKind::Dimension,
                        &model.file,
                        format!("input.{}.unit", u.name),
                        Some(&u.unit),
                        format!("a force on a point must have unit N (kg·m·s^-2), `{}` has {}", u.name, u.dim),
                    ));
                }
                chk(&point[0], Dim::LENGTH, "a point")?;
                chk(&point[1], Dim::LENGTH, "a point")?;
                chk(&direction[0], Dim::ONE, "a direction")?;
                chk(&direction[1], Dim::ONE, "a direction")?;
            }
        }
    }
    for d in &model.drawings {
        for pt in &d.points {
            chk(&pt[0], Dim::LENGTH, "a drawn point")?;
            chk(&pt[1], Dim::LENGTH, "a drawn point")?;
        }
    }
    for c in &model.constraints {
        // φ may have any unit (m for a loop closure, rad for an angle), but one.
        dim_of(&c.src.expr, &dims).map_err(|m| {
            ModelError::new(ErrorKind::Dimension, &model.file, &c.src.key, Some(&c.src.text), m)
        })?;
    }
    for o in &model.outputs {
        let d = dim_of(&o.src.expr, &dims).map_err(|m| {
            ModelError::new(ErrorKind::Dimension, &model.file, &o.src.key, Some(&o.src.text), m)
        })?;
        let d = if o.is_derivative { d / Dim::TIME } else { d };
        if let Some(u) = &o.unit {
            let want = crate::units::parse_unit(u).unwrap_or(d);
            if want != d {
                return Err(ModelError::new(
                    ErrorKind::Dimension,
                    &model.file,
                    &o.src.key,
                    Some(&o.src.text),
                    format!("output `{}` is declared in {u} ({want}) but the expression has unit {d}", o.name),
                ));
            }
        }
    }
    Ok(())
}
