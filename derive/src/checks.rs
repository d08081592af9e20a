//! Checks of a derivation: units of the equations of motion, and the real
//! domain of every expression over the coordinates' ranges.

use std::collections::BTreeMap;

use crate::model::dims::{expect_dim, symbol_dims};
use crate::error::{ErrorKind, ModelError, Result};
use crate::algebra::expr::Expr;
use crate::algebra::expr::lookup;
use crate::derivation::Derivation;
use crate::lower::Lowering;
use lagrangen_ir::{Id, Plan, Slot, Tape, UnknownVar};
use lagrangen_runtime::domain::{Samples, positive_definite as runtime_positive_definite};
use crate::units::Dim;

/// Each term of each Euler–Lagrange residual M q̈ + h − Q must have the unit
/// of the generalized force of its coordinate (N·m for an angle, N for a
/// length).
pub fn check_dimensions(d: &Derivation) -> Result<()> {
    let dims = symbol_dims(&d.model);
    for (i, c) in d.model.coordinates.iter().enumerate() {
        let want = Dim::ENERGY / c.dim;
        let r = d.residual(i);
        let key = format!("equations of motion ({})", c.name);
        expect_dim(&d.model, &dims, &key, &format!("residual of `{}`", c.name), &r, want,
            &format!("each term of the equation of `{}`", c.name))?;
    }
    Ok(())
}

pub use lagrangen_runtime::domain::sweep_intervals;

/// The configurations of the domain rule over the model's declared (or
/// default) ranges ([`lagrangen_runtime::domain::Samples`]: a sweep of
/// each coordinate with the others at mid-range, then pseudo-random
/// points), the same that the generated and the run-time `validate` use.
pub fn coordinate_samples(d: &Derivation) -> Vec<Vec<f64>> {
    let mut out = Vec::new();
    each_coordinate_sample(d, |p| {
        out.push(p.to_vec());
        Ok(())
    })
    .expect("collecting samples cannot fail");
    out
}

/// Calls `f` with each point of [`coordinate_samples`], in the same order,
/// in one reused buffer; stops at the first error.
fn each_coordinate_sample(d: &Derivation, mut f: impl FnMut(&[f64]) -> Result<()>) -> Result<()> {
    let ranges: Vec<[f64; 2]> = d.model.coordinates.iter().map(|c| { let (lo, hi) = c.sample_range(); [lo, hi] }).collect();
    let mut p = vec![0.0; ranges.len()];
    let mut samples = Samples::new(&ranges);
    while samples.next_into(&mut p) {
        f(&p)?;
    }
    Ok(())
}

/// No square root of a negative, no division by zero, no asin/acos outside
/// [−1, 1] anywhere in the coordinates' ranges, at the parameter values; and
/// a positive definite mass matrix there.
///
/// Each sample point of [`coordinate_samples`] (velocities 0.7, inputs 0)
/// goes through the compiled fast path, `LANES` (4) points per pass
/// (`DomainCheck::masses_at`); a group with a point that leaves the domain
/// is taken again one point at a time (`DomainCheck::mass_at`), and that
/// point is re-evaluated by the tree evaluator, which says where
/// (`DomainCheck::explain`). So the error is the one of the first failing
/// point, as if every point were checked on its own in order.
pub fn check_domain(d: &Derivation) -> Result<()> {
    let mut check = DomainCheck::new(d)?;
    let n = d.nq();
    let mut l = vec![0.0; n * n];
    let mut group: Vec<Vec<f64>> = Vec::with_capacity(LANES);
    let mut check_group = |check: &mut DomainCheck, group: &[Vec<f64>]| -> Result<()> {
        if let Ok(group) = <&[Vec<f64>; LANES]>::try_from(group)
            && check.masses_at(group)
        {
            for (k, p) in group.iter().enumerate() {
                positive_definite(d, check.lane_mass(k), &mut l, p)?;
            }
            return Ok(());
        }
        for p in group {
            positive_definite(d, check.mass_at(p)?, &mut l, p)?;
        }
        Ok(())
    };
    each_coordinate_sample(d, |p| {
        group.push(p.to_vec());
        if group.len() == LANES {
            check_group(&mut check, &group)?;
            group.clear();
        }
        Ok(())
    })?;
    check_group(&mut check, &group)
}

/// Points evaluated in one pass of the domain check's tape
/// ([`Tape::run_checked`]).
const LANES: usize = 4;

/// The Cholesky test of `m` (n × n by rows) at sample `p`, with `l` as
/// its scratch.
fn positive_definite(d: &Derivation, m: &[f64], l: &mut [f64], p: &[f64]) -> Result<()> {
    let n = d.nq();
    if runtime_positive_definite(m, n, l) {
        return Ok(());
    }
    let m: Vec<&[f64]> = m.chunks(n.max(1)).collect();
    Err(ModelError::new(ErrorKind::MassMatrix, &d.model.file, "body", None,
        format!("the mass matrix is singular or not positive definite at {}: {m:?} (does every coordinate move some mass or inertia?)", point_text(d, p))))
}

/// `q1 = 0.100000, q2 = …`: a sample point for messages.
fn point_text(d: &Derivation, p: &[f64]) -> String {
    let at: Vec<String> = d.model.coordinates.iter().zip(p).map(|(c, v)| format!("{} = {v:.6}", c.name)).collect();
    at.join(", ")
}

/// The compiled domain check of one derivation: the model's own
/// expressions, M and every operation of the derived equations that can
/// leave the real domain, lowered into one DAG (definitions inlined) and
/// compiled on lagrangen-ir's tape, with the coordinates as its state and
/// everything else (parameters, velocities 0.7, inputs 0) as constants, so
/// that a sample runs only what depends on the coordinates.
struct DomainCheck<'d> {
    d: &'d Derivation,
    /// The model's own expressions: (key, text, expression).
    sources: Vec<(&'d str, &'d str, &'d Expr)>,
    /// The derived ones: (what, expression).
    derived: Vec<(String, &'d Expr)>,
    tape: Tape,
    /// The coordinate-dependent part of the roots.
    plan: Plan,
    /// The nodes of M, by rows.
    mass: Vec<Id>,
    /// Whether the constant part left the domain (then every sample does,
    /// and [`DomainCheck::explain`] says where).
    constants_left: bool,
    /// Registers for one point and for [`LANES`] points; their constant
    /// part is computed once.
    one: Vec<[f64; 1]>,
    lanes: Vec<[f64; LANES]>,
    /// M by rows at the current point.
    mass_values: Vec<f64>,
}

impl<'d> DomainCheck<'d> {
    fn new(d: &'d Derivation) -> Result<Self> {
        let model = &d.model;
        let mut sources: Vec<(&str, &str, &Expr)> = Vec::new();
        for def in &model.definitions {
            sources.push((&def.src.key, &def.src.text, &def.src.expr));
        }
        for b in &model.bodies {
            for s in [&b.position[0], &b.position[1], &b.angle] {
                sources.push((&s.key, &s.text, &s.expr));
            }
        }
        let mut derived: Vec<(String, &Expr)> = Vec::new();
        for (i, row) in d.mass_matrix.iter().enumerate() {
            for (j, m) in row.iter().enumerate() {
                derived.push((format!("mass matrix M[{i}][{j}]"), m));
            }
        }
        for (i, h) in d.bias.iter().enumerate() {
            derived.push((format!("bias h[{i}]"), h));
        }
        for (i, row) in d.input_matrix.iter().enumerate() {
            for (j, b) in row.iter().enumerate() {
                derived.push((format!("input matrix B[{i}][{j}]"), b));
            }
        }
        // The fast path evaluates the mass matrix (for the Cholesky test) and
        // only the operations that can leave the domain, with their arguments.
        let mut risky = std::collections::BTreeSet::new();
        for (_, e) in &derived {
            e.visit(&mut |x| {
                if is_risky(x) {
                    risky.insert(x);
                }
            });
        }
        let params = model.param_values();
        let names: Vec<String> = params.keys().cloned().collect();
        let mut lowering = Lowering::plain(&d.definitions, &names);
        let mut roots: Vec<Id> = sources.iter().map(|s| lowering.lower(s.2)).collect();
        let mass: Vec<Id> = d.mass_matrix.iter().flatten().map(|e| lowering.lower(e)).collect();
        roots.extend(&mass);
        roots.extend(risky.into_iter().map(|e| lowering.lower(e)));
        // Constants: the parameters, then velocities (0.7) and inputs (0).
        let mut constants: Vec<f64> = names.iter().map(|n| params[n]).collect();
        let mut slot_of: BTreeMap<String, Slot> = names.iter().enumerate().map(|(i, n)| (n.clone(), Slot::P(i as u32))).collect();
        for (i, c) in model.coordinates.iter().enumerate() {
            slot_of.insert(c.name.clone(), Slot::X(i as u32));
            slot_of.insert(c.velocity(), Slot::P(constants.len() as u32));
            constants.push(lagrangen_runtime::domain::VELOCITY);
        }
        for u in &model.inputs {
            slot_of.insert(u.name.clone(), Slot::P(constants.len() as u32));
            constants.push(0.0);
        }
        let unknown = |UnknownVar(s)| ModelError::new(ErrorKind::UnknownSymbol, &model.file, "", None, format!("unknown symbol `{s}` in a derived expression"));
        let mut tape = Tape::new(&lowering.dag.nodes, |s| slot_of.get(s).copied());
        let plan = tape.plan(&roots).map_err(unknown)?;
        let constant_plan = tape.constant_plan().map_err(unknown)?;
        let mut one = vec![[0.0; 1]; tape.registers()];
        let mut lanes = vec![[0.0; LANES]; tape.registers()];
        let p1: Vec<[f64; 1]> = constants.iter().map(|&v| [v]).collect();
        let pl: Vec<[f64; LANES]> = constants.iter().map(|&v| [v; LANES]).collect();
        let x1 = vec![[0.0; 1]; model.coordinates.len()];
        let xl = vec![[0.0; LANES]; model.coordinates.len()];
        let constants_left = tape.run_checked(&constant_plan, &x1, &[], &p1, &mut one).is_err()
            || tape.run_checked(&constant_plan, &xl, &[], &pl, &mut lanes).is_err();
        Ok(DomainCheck { d, sources, derived, tape, plan, mass, constants_left, one, lanes, mass_values: Vec::new() })
    }

    /// M at sample `p`, by rows, after checking every source and every
    /// risky operation; an error names the key or derived quantity that
    /// leaves its domain.
    fn mass_at(&mut self, p: &[f64]) -> Result<&[f64]> {
        let x: Vec<[f64; 1]> = p.iter().map(|&v| [v]).collect();
        if !self.constants_left && self.tape.run_checked(&self.plan, &x, &[], &[], &mut self.one).is_ok() {
            self.mass_values.clear();
            self.mass_values.extend(self.mass.iter().map(|&m| self.one[m][0]));
            return Ok(&self.mass_values);
        }
        self.mass_values = self.explain(p)?;
        Ok(&self.mass_values)
    }

    /// The fast path at [`LANES`] points at once: true when no source and
    /// no risky operation leaves its domain at any of them, and then M of
    /// point `k` is [`DomainCheck::lane_mass`]`(k)`. False says only that
    /// some point fails: [`DomainCheck::mass_at`] finds which, and why.
    fn masses_at(&mut self, group: &[Vec<f64>; LANES]) -> bool {
        let x: Vec<[f64; LANES]> = (0..self.d.nq()).map(|c| std::array::from_fn(|k| group[k][c])).collect();
        !self.constants_left && self.tape.run_checked(&self.plan, &x, &[], &[], &mut self.lanes).is_ok()
    }

    /// M by rows at point `k` of the last [`DomainCheck::masses_at`] that passed.
    fn lane_mass(&mut self, k: usize) -> &[f64] {
        self.mass_values.clear();
        self.mass_values.extend(self.mass.iter().map(|&m| self.lanes[m][k]));
        &self.mass_values
    }

    /// The slow path: the tree evaluator finds the expression that leaves
    /// its domain; if none does (the tape's verdict is not confirmed), M by
    /// the tree evaluator.
    fn explain(&self, p: &[f64]) -> Result<Vec<f64>> {
        let model = &self.d.model;
        let env = env_at(self.d, p)?;
        let at = point_text(self.d, p);
        for (key, text, e) in &self.sources {
            e.eval_checked(&|s| lookup(&env, s)).map_err(|v| {
                ModelError::new(ErrorKind::Domain, &model.file, *key, Some(text),
                    format!("impossible geometry at {at}: {} in `{}`", v.what, v.subexpr))
            })?;
        }
        for (what, e) in &self.derived {
            e.eval_checked(&|s| lookup(&env, s)).map_err(|v| {
                ModelError::new(ErrorKind::Domain, &model.file, "equations of motion", Some(&e.to_string()),
                    format!("{what} leaves its domain at {at}: {} in `{}`", v.what, v.subexpr))
            })?;
        }
        Ok(self.d.mass_matrix.iter().flatten().map(|e| e.eval(&|s| lookup(&env, s))).collect())
    }
}

/// The tree evaluator's environment at sample `p`: parameters, the
/// coordinates, velocities 0.7, inputs 0, and the definitions in order
/// (a definition that leaves its domain there is the error, naming its key).
fn env_at(d: &Derivation, p: &[f64]) -> Result<BTreeMap<String, f64>> {
    let model = &d.model;
    let mut env: BTreeMap<String, f64> = model.param_values();
    for (c, v) in model.coordinates.iter().zip(p) {
        env.insert(c.name.clone(), *v);
        env.insert(c.velocity(), lagrangen_runtime::domain::VELOCITY);
    }
    for u in &model.inputs {
        env.insert(u.name.clone(), 0.0);
    }
    for def in &model.definitions {
        let v = def.src.expr.eval_checked(&|s| lookup(&env, s)).map_err(|v| {
            ModelError::new(ErrorKind::Domain, &model.file, &def.src.key, Some(&def.src.text),
                format!("impossible geometry at {}: {} in `{}`", point_text(d, p), v.what, v.subexpr))
        })?;
        env.insert(def.name.clone(), v);
    }
    Ok(env)
}

/// An operation that can leave the real domain: an even root, a negative
/// power, `asin`, `acos`, `log`, `tan` (its poles).
fn is_risky(e: &Expr) -> bool {
    match e {
        Expr::Pow(_, p) => p.den % 2 == 0 || p.num < 0,
        Expr::Fun(f, _) => matches!(f, crate::algebra::expr::Func::Asin | crate::algebra::expr::Func::Acos | crate::algebra::expr::Func::Log | crate::algebra::expr::Func::Tan),
        _ => false,
    }
}
