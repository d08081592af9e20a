//! Checks of a derivation: units of the equations of motion, and the real
//! domain of every expression over the coordinates' ranges.

use std::collections::BTreeMap;

use crate::model::dims::{expect_dim, symbol_dims};
use crate::error::{ErrorKind, ModelError, Result};
use crate::algebra::expr::Expr;
use crate::algebra::expr::lookup;
use crate::derivation::Derivation;
use crate::algebra::tape::{Tape, UnknownSymbol};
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
/// ([`Tape::eval_checked_lanes`]).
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

/// The compiled domain check of one derivation.
struct DomainCheck<'d> {
    d: &'d Derivation,
    /// The model's own expressions: (key, text, expression).
    sources: Vec<(&'d str, &'d str, &'d Expr)>,
    /// The derived ones: (what, expression).
    derived: Vec<(String, &'d Expr)>,
    /// Slot values at the parameter values, velocities 0.7 and inputs 0.
    base: Vec<f64>,
    coord_slots: Vec<usize>,
    def_slots: Vec<usize>,
    /// The sources, M and every operation of `derived` that can leave the domain.
    tape: Tape,
    scratch: Vec<f64>,
    out: Vec<f64>,
    /// The tape's inputs at the current sample.
    inputs: Vec<f64>,
    /// M by rows, from the slow path.
    slow_mass: Vec<f64>,
    /// Each definition compiled on its own, evaluated in order into its slot.
    def_tapes: Vec<Tape>,
    def_scratch: Vec<Vec<f64>>,
    /// The same buffers for [`LANES`] points at once (`masses_at`).
    lanes: Lanes,
}

/// The buffers of [`DomainCheck::masses_at`]: lane `k` is point `k`.
struct Lanes {
    inputs: Vec<[f64; LANES]>,
    scratch: Vec<[f64; LANES]>,
    out: Vec<[f64; LANES]>,
    def_scratch: Vec<Vec<[f64; LANES]>>,
    /// M by rows at one of the points (`lane_mass`).
    mass: Vec<f64>,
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
        let params = model.param_values();
        let mut names: Vec<String> = params.keys().cloned().collect();
        for c in &model.coordinates {
            names.push(c.name.clone());
            names.push(c.velocity());
        }
        names.extend(model.inputs.iter().map(|u| u.name.clone()));
        names.extend(model.definitions.iter().map(|def| def.name.clone()));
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
        let mut exprs: Vec<&Expr> = sources.iter().map(|s| s.2).collect();
        exprs.extend(d.mass_matrix.iter().flatten());
        exprs.extend(risky);
        let unknown = |what: &'static str| {
            move |UnknownSymbol(s)| {
                ModelError::new(ErrorKind::UnknownSymbol, &model.file, "", None, format!("unknown symbol `{s}` in {what}"))
            }
        };
        let tape = Tape::new(&names, &exprs).map_err(unknown("a derived expression"))?;
        let def_tapes: Vec<Tape> = model
            .definitions
            .iter()
            .map(|def| Tape::new(&names, &[&def.src.expr]))
            .collect::<std::result::Result<_, _>>()
            .map_err(unknown("a definition"))?;
        let slot = |s: &str| names.iter().position(|x| x == s).expect("a named slot");
        let mut base: Vec<f64> = names.iter().map(|s| params.get(s).copied().unwrap_or(0.0)).collect();
        for c in &model.coordinates {
            base[slot(&c.velocity())] = 0.7;
        }
        Ok(DomainCheck {
            d,
            coord_slots: model.coordinates.iter().map(|c| slot(&c.name)).collect(),
            def_slots: model.definitions.iter().map(|def| slot(&def.name)).collect(),
            inputs: base.clone(),
            slow_mass: Vec::new(),
            base,
            scratch: tape.scratch(),
            out: vec![0.0; exprs.len()],
            def_scratch: def_tapes.iter().map(Tape::scratch).collect(),
            lanes: Lanes {
                inputs: vec![[0.0; LANES]; names.len()],
                scratch: tape.scratch_lanes(),
                out: vec![[0.0; LANES]; exprs.len()],
                def_scratch: def_tapes.iter().map(Tape::scratch_lanes).collect(),
                mass: Vec::new(),
            },
            tape,
            def_tapes,
            sources,
            derived,
        })
    }

    /// M at sample `p`, by rows, after checking the definitions in order
    /// and every risky operation; an error names the key or derived
    /// quantity that leaves its domain.
    fn mass_at(&mut self, p: &[f64]) -> Result<&[f64]> {
        let model = &self.d.model;
        let inputs = &mut self.inputs;
        inputs.copy_from_slice(&self.base);
        for (&k, v) in self.coord_slots.iter().zip(p) {
            inputs[k] = *v;
        }
        for i in 0..model.definitions.len() {
            let mut v = [0.0];
            if self.def_tapes[i].eval_checked(inputs, &mut self.def_scratch[i], &mut v).is_err() {
                let def = &model.definitions[i];
                let env = env_at(self.d, &self.def_slots, p, inputs, i);
                v[0] = def.src.expr.eval_checked(&|s| lookup(&env, s)).map_err(|v| {
                    ModelError::new(ErrorKind::Domain, &model.file, &def.src.key, Some(&def.src.text),
                        format!("impossible geometry at {}: {} in `{}`", point_text(self.d, p), v.what, v.subexpr))
                })?;
            }
            inputs[self.def_slots[i]] = v[0];
        }
        if self.tape.eval_checked(inputs, &mut self.scratch, &mut self.out).is_ok() {
            let (n, at) = (self.d.nq(), self.sources.len());
            return Ok(&self.out[at..at + n * n]);
        }
        self.slow_mass = self.explain(p)?;
        Ok(&self.slow_mass)
    }

    /// The fast path at [`LANES`] points at once: true when no definition
    /// and no risky operation leaves its domain at any of them, and then M
    /// of point `k` is [`DomainCheck::lane_mass`]`(k)`. False says only
    /// that some point fails: [`DomainCheck::mass_at`] finds which, and why.
    fn masses_at(&mut self, group: &[Vec<f64>; LANES]) -> bool {
        let lanes = &mut self.lanes;
        for (x, &b) in lanes.inputs.iter_mut().zip(&self.base) {
            *x = [b; LANES];
        }
        for (c, &slot) in self.coord_slots.iter().enumerate() {
            lanes.inputs[slot] = std::array::from_fn(|k| group[k][c]);
        }
        for (i, tape) in self.def_tapes.iter().enumerate() {
            let mut v = [[0.0; LANES]];
            if tape.eval_checked_lanes(&lanes.inputs, &mut lanes.def_scratch[i], &mut v).is_err() {
                return false;
            }
            lanes.inputs[self.def_slots[i]] = v[0];
        }
        self.tape.eval_checked_lanes(&lanes.inputs, &mut lanes.scratch, &mut lanes.out).is_ok()
    }

    /// M by rows at point `k` of the last [`DomainCheck::masses_at`] that passed.
    fn lane_mass(&mut self, k: usize) -> &[f64] {
        let (n, at) = (self.d.nq(), self.sources.len());
        let lanes = &mut self.lanes;
        lanes.mass.clear();
        lanes.mass.extend(lanes.out[at..at + n * n].iter().map(|m| m[k]));
        &lanes.mass
    }

    /// The slow path: the tree evaluator finds the expression that leaves
    /// its domain; if none does (the tape's verdict is not confirmed), M by
    /// the tree evaluator.
    fn explain(&self, p: &[f64]) -> Result<Vec<f64>> {
        let model = &self.d.model;
        let env = env_at(self.d, &self.def_slots, p, &self.inputs, model.definitions.len());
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

/// The tree evaluator's environment at sample `p`, with the first `defs`
/// definitions' values from `inputs` (at their `def_slots`; for messages,
/// on the slow path only).
fn env_at(d: &Derivation, def_slots: &[usize], p: &[f64], inputs: &[f64], defs: usize) -> BTreeMap<String, f64> {
    let model = &d.model;
    let mut env: BTreeMap<String, f64> = model.param_values();
    for (c, v) in model.coordinates.iter().zip(p) {
        env.insert(c.name.clone(), *v);
        env.insert(c.velocity(), 0.7);
    }
    for u in &model.inputs {
        env.insert(u.name.clone(), 0.0);
    }
    for (def, &k) in model.definitions.iter().zip(def_slots).take(defs) {
        env.insert(def.name.clone(), inputs[k]);
    }
    env
}

/// An operation that can leave the real domain: an even root, a negative
/// power, `asin`, `acos`, `log`.
fn is_risky(e: &Expr) -> bool {
    match e {
        Expr::Pow(_, p) => p.den % 2 == 0 || p.num < 0,
        Expr::Fun(f, _) => matches!(f, crate::algebra::expr::Func::Asin | crate::algebra::expr::Func::Acos | crate::algebra::expr::Func::Log),
        _ => false,
    }
}
