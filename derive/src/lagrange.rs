//! The Euler–Lagrange derivation.
//!
//! For bodies with centre of gravity r_b(q), orientation φ_b(q), mass m_b and
//! moment of inertia J_b about the centre of gravity,
//!
//! ```text
//! T = Σ_b ½ m_b |v_b|² + ½ J_b ω_b²,  v_b = Σ_j ∂r_b/∂q_j q̇_j,  ω_b = Σ_j ∂φ_b/∂q_j q̇_j
//!   = ½ q̇ᵀ M(q) q̇,                   M_jk = Σ_b m_b ∂r_b/∂q_j·∂r_b/∂q_k + J_b ∂φ_b/∂q_j ∂φ_b/∂q_k
//! ```
//!
//! The velocities enter through the body Jacobians (the chain rule), so T is
//! never expanded as a whole. With L = T − V and the Rayleigh function D,
//! d/dt ∂L/∂q̇_i − ∂L/∂q_i + ∂D/∂q̇_i = Q_i becomes
//!
//! ```text
//! Σ_k M_ik q̈_k + h_i(q, q̇) = Q_i(q, u),
//! h_i = Σ_jk (∂M_ij/∂q_k − ½ ∂M_jk/∂q_i) q̇_j q̇_k + ∂V/∂q_i + ∂D/∂q̇_i
//! ```
//!
//! which is the Euler–Lagrange equation term by term: d/dt(M q̇)_i gives
//! M q̈ + Σ ∂M_ij/∂q_k q̇_j q̇_k, and ∂T/∂q_i gives ½ Σ ∂M_jk/∂q_i q̇_j q̇_k.
//! Definitions (named intermediate expressions such as β) stay symbols; a
//! derivative with respect to q_k goes through them by the chain rule.

use std::collections::BTreeMap;

use crate::error::{ErrorKind, ModelError, Result};
use crate::algebra::expr::{Expr, Rational, float_to_rational, lookup};
use crate::model::{InputKind, Model};
use crate::algebra::sym;

/// A named output of the state.
#[derive(Debug, Clone)]
pub struct DerivedOutput {
    pub name: String,
    pub unit: Option<String>,
    pub description: String,
    /// In q, q̇, parameters and definitions.
    pub expr: Expr,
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
    /// For one coordinate: q̈ and its Jacobians in closed form.
    pub closed_form: Option<ClosedForm>,
    pub linearizations: Vec<crate::linearize::Linearization>,
    /// Where the derivation spent its time.
    pub timings: Timings,
}

/// Wall time of the phases of [`derive()`], for benchmarks (`lagrangen bench`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Timings {
    /// From the start to the equations of motion M, h and Q (their share of
    /// derive and simplify), s.
    pub equations: f64,
    /// Forming M, the body Jacobians and every partial derivative, s.
    pub derive: f64,
    /// Expansion and rewriting (definitions, exact trigonometric values), s.
    pub simplify: f64,
    /// Units and domain checks, s.
    pub checks: f64,
    /// Linearization at the declared equilibria, s.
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
        let mut out = e.clone();
        for (name, d) in self.definitions.iter().rev() {
            out = out.substitute(&|s| (s == name).then(|| d.clone()));
        }
        out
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

fn unsupported(model: &Model, key: &str, msg: String) -> ModelError {
    ModelError::new(ErrorKind::Unsupported, &model.file, key, None, msg)
}

/// The symbolic context: coordinates and definition gradients.
pub(crate) struct Ctx<'a> {
    pub model: &'a Model,
    /// Seconds spent in [`Ctx::simplify`] (the rest of the derivation is `derive`).
    pub simplify_time: std::cell::Cell<f64>,
    pub q: Vec<String>,
    pub defs: Vec<(String, Expr)>,
    /// `[def][k]`.
    pub def_grad: Vec<Vec<Expr>>,
    /// Radicands already matched against the definitions (see
    /// `simplify::recognize_definitions`), valid for `defs.len()` definitions.
    pub def_matches: std::cell::RefCell<(usize, BTreeMap<Expr, Expr>)>,
    /// What is being derived, for errors: a TOML key (`body[1]`) or the
    /// name of a derived quantity (`mass matrix M[0][1]`).
    pub stage: std::cell::RefCell<String>,
    /// The largest [`crate::algebra::poly::expanded_terms`] met so far.
    pub peak_terms: std::cell::Cell<f64>,
}

impl Ctx<'_> {
    /// Sets what is being derived, for the errors that follow.
    pub fn at(&self, stage: impl Into<String>) {
        *self.stage.borrow_mut() = stage.into();
    }

    /// An error of the symbolic work at the current stage.
    fn fail(&self, m: String) -> ModelError {
        unsupported(self.model, &self.stage.borrow(), m)
    }

    /// Fails when exact arithmetic overflowed ([`crate::algebra::expr::take_overflow`])
    /// or when expanding `e` could produce more than
    /// [`crate::limits::MAX_EXPANDED_TERMS`] terms.
    fn within_limits(&self, e: &Expr) -> Result<()> {
        if crate::algebra::expr::take_overflow() {
            return Err(ModelError::new(
                ErrorKind::Limit,
                &self.model.file,
                self.stage.borrow().clone(),
                None,
                "exact arithmetic overflowed the 128-bit rationals of lagrangen's expressions: the numbers of this \
                 model multiply out beyond about 1.7e38; write large or small constants as parameters, or use other units",
            ));
        }
        let terms = crate::algebra::poly::expanded_terms(e);
        self.peak_terms.set(self.peak_terms.get().max(terms));
        if terms > crate::limits::MAX_EXPANDED_TERMS {
            return Err(ModelError::new(
                ErrorKind::Limit,
                &self.model.file,
                self.stage.borrow().clone(),
                None,
                format!(
                    "expanding this quantity could produce about {terms:.1e} terms, more than the limit of {:.0e} \
                     (MAX_EXPANDED_TERMS): simplify the expressions it depends on, or name parts as [[definition]]s",
                    crate::limits::MAX_EXPANDED_TERMS
                ),
            ));
        }
        Ok(())
    }

    /// The total derivative ∂e/∂q_k through definitions: ∂e/∂q_k + Σ_d ∂e/∂d · ∂d/∂q_k.
    pub fn dq(&self, e: &Expr, k: usize) -> Result<Expr> {
        let err = |m: String| self.fail(m);
        let syms = e.symbols();
        let mut terms = Vec::new();
        if syms.contains(&self.q[k]) {
            terms.push(sym::derivative(e, &self.q[k]).map_err(err)?);
        }
        for (i, (name, _)) in self.defs.iter().enumerate() {
            if syms.contains(name) && !self.def_grad[i][k].is_zero() {
                let de = sym::derivative(e, name).map_err(err)?;
                terms.push(Expr::mul(vec![de, self.def_grad[i][k].clone()]));
            }
        }
        Ok(Expr::add(terms))
    }

    /// The simplified total derivatives ∂e/∂q_k for every k, through
    /// definitions: one conversion of `e` and no symbolic work for a q_k or
    /// definition that `e` does not contain.
    pub fn grad_q(&self, e: &Expr) -> Result<Vec<Expr>> {
        let syms = e.symbols();
        let n = self.q.len();
        let mut names: Vec<&str> = self.q.iter().filter(|s| syms.contains(*s)).map(String::as_str).collect();
        let nq_in = names.len();
        let defs: Vec<usize> = (0..self.defs.len()).filter(|&d| syms.contains(&self.defs[d].0)).collect();
        names.extend(defs.iter().map(|&d| self.defs[d].0.as_str()));
        let partials = self.partials(e, &names)?;
        let mut out = Vec::with_capacity(n);
        let mut next_q = 0;
        for k in 0..n {
            let direct = if next_q < nq_in && names[next_q] == self.q[k] {
                next_q += 1;
                Some(partials[next_q - 1].clone())
            } else {
                None
            };
            let chain: Vec<Expr> = defs
                .iter()
                .enumerate()
                .filter(|(_, d)| !self.def_grad[**d][k].is_zero())
                .map(|(i, d)| Expr::mul(vec![partials[nq_in + i].clone(), self.def_grad[*d][k].clone()]))
                .collect();
            out.push(match (direct, chain.is_empty()) {
                (None, true) => Expr::zero(),
                (Some(d), true) => self.finish(d)?,
                (d, false) => self.simplify(&Expr::add(d.into_iter().chain(chain).collect()))?,
            });
        }
        Ok(out)
    }

    /// The simplified partial derivatives ∂e/∂x for each x in `xs` (no chain
    /// rule: for velocities and inputs).
    pub fn grad(&self, e: &Expr, xs: &[String]) -> Result<Vec<Expr>> {
        let syms = e.symbols();
        let present: Vec<&str> = xs.iter().filter(|s| syms.contains(*s)).map(String::as_str).collect();
        let mut partials = self.partials(e, &present)?.into_iter();
        xs.iter()
            .map(|x| if syms.contains(x) { self.finish(partials.next().expect("one per present symbol")) } else { Ok(Expr::zero()) })
            .collect()
    }

    /// Runs `f`, adding its wall time to `simplify_time`.
    fn timed<R>(&self, f: impl FnOnce() -> R) -> R {
        let t0 = std::time::Instant::now();
        let r = f();
        self.simplify_time.set(self.simplify_time.get() + t0.elapsed().as_secs_f64());
        r
    }

    /// Expanded partial derivatives by symbolica, timed.
    fn partials(&self, e: &Expr, xs: &[&str]) -> Result<Vec<Expr>> {
        if xs.is_empty() {
            return Ok(vec![]);
        }
        self.within_limits(e)?;
        if crate::algebra::poly::is_expanded(e)
            && let Some(v) = crate::algebra::poly::gradient(e, xs)
        {
            return Ok(v);
        }
        let (v, expand_secs) = sym::derivatives_expanded(e, xs).map_err(|m| self.fail(m))?;
        self.simplify_time.set(self.simplify_time.get() + expand_secs);
        Ok(v)
    }

    /// [`Ctx::simplify`] of the sum of `terms`, each a sum of monomials:
    /// combined natively when possible ([`crate::algebra::poly::collect`]), else by
    /// the CAS.
    fn simplify_sum(&self, terms: Vec<Expr>) -> Result<Expr> {
        let native = self.timed(|| if terms.iter().all(crate::algebra::poly::is_expanded) { crate::algebra::poly::collect(terms.iter().cloned()) } else { None });
        match native {
            Some(e) => self.finish(e),
            None => self.simplify(&Expr::add(terms)),
        }
    }

    /// [`Ctx::simplify`] of an expression that is already expanded.
    fn finish(&self, e: Expr) -> Result<Expr> {
        self.timed(|| self.finish_untimed(e))
    }

    /// Definitions recognized under radicals (and the result expanded
    /// again if that changed it), then sin² + cos² = 1.
    fn finish_untimed(&self, e: Expr) -> Result<Expr> {
        self.within_limits(&e)?;
        let b = crate::simplify::recognize_definitions(self, &e)?;
        let c = if b == e { e } else { sym::expand(&b).map_err(|m| self.fail(m))? };
        self.pythagorean(c)
    }

    /// Expands, recognizes definitions under radicals, folds exact
    /// trigonometric values, and expands again.
    pub fn simplify(&self, e: &Expr) -> Result<Expr> {
        self.timed(|| self.simplify_untimed(e))
    }

    fn simplify_untimed(&self, e: &Expr) -> Result<Expr> {
        self.within_limits(e)?;
        let a = match crate::algebra::poly::expand(e) {
            Some(a) => a,
            None => sym::expand(e).map_err(|m| self.fail(m))?,
        };
        self.finish_untimed(a)
    }

    /// [`crate::algebra::trig::pythagorean`], then like terms combined.
    fn pythagorean(&self, e: Expr) -> Result<Expr> {
        let p = crate::algebra::trig::pythagorean(&e);
        if p == e {
            return Ok(e);
        }
        if crate::algebra::poly::is_expanded(&p)
            && let Some(c) = crate::algebra::poly::collect([p.clone()])
        {
            return Ok(c);
        }
        sym::expand(&p).map_err(|m| self.fail(m))
    }
}

/// Derives the equations of motion of a validated model.
pub fn derive(model: &Model) -> Result<Derivation> {
    let model = model.clone();
    let file = model.file.clone();
    sym::run(move || derive_on_engine(model)).map_err(|e| ModelError::new(ErrorKind::Engine, &file, "", None, e.0))?
}

fn derive_on_engine(model: Model) -> Result<Derivation> {
    let n = model.nq();
    let q: Vec<String> = model.coordinates.iter().map(|c| c.name.clone()).collect();
    let qd: Vec<String> = model.coordinates.iter().map(|c| c.velocity()).collect();
    let qdd: Vec<String> = model.coordinates.iter().map(|c| c.acceleration()).collect();
    let u: Vec<String> = model.inputs.iter().map(|c| c.name.clone()).collect();
    let t0 = std::time::Instant::now();
    let mut ctx = Ctx { model: &model, simplify_time: Default::default(), q: q.clone(), defs: vec![], def_grad: vec![], def_matches: Default::default(), stage: Default::default(), peak_terms: Default::default() };
    for (di, d) in model.definitions.iter().enumerate() {
        ctx.at(format!("definition[{di}] (`{}`, its gradient)", d.name));
        let grad = (0..n).map(|k| ctx.dq(&d.src.expr, k).and_then(|g| ctx.simplify(&g))).collect::<Result<Vec<_>>>()?;
        ctx.defs.push((d.name.clone(), d.src.expr.clone()));
        ctx.def_grad.push(grad);
    }
    let two = Rational::int(2);
    let half = Expr::rat(Rational::HALF);

    // Body Jacobians and the mass matrix.
    let mut mass = vec![vec![Expr::zero(); n]; n];
    let mut potential_terms = Vec::new();
    let mut body_jac = Vec::new();
    // Each body's terms of M, kept to say which body is at fault when
    // simplifying M fails (the error path only).
    let mut body_mass: Vec<Vec<Vec<Expr>>> = Vec::new();
    for (bi, b) in model.bodies.iter().enumerate() {
        ctx.at(format!("body[{bi}] (`{}`, its velocity Jacobian)", b.name));
        let jx = (0..n).map(|k| ctx.dq(&b.position[0].expr, k)).collect::<Result<Vec<_>>>()?;
        let jy = (0..n).map(|k| ctx.dq(&b.position[1].expr, k)).collect::<Result<Vec<_>>>()?;
        let jw = (0..n).map(|k| ctx.dq(&b.angle.expr, k)).collect::<Result<Vec<_>>>()?;
        for i in 0..n {
            for j in i..n {
                let t = Expr::add(vec![
                    Expr::mul(vec![b.mass.expr.clone(), jx[i].clone(), jx[j].clone()]),
                    Expr::mul(vec![b.mass.expr.clone(), jy[i].clone(), jy[j].clone()]),
                    Expr::mul(vec![b.inertia.expr.clone(), jw[i].clone(), jw[j].clone()]),
                ]);
                mass[i][j] = Expr::add(vec![mass[i][j].clone(), t.clone()]);
                if body_mass.len() <= bi {
                    body_mass.push(vec![vec![Expr::zero(); n]; n]);
                }
                body_mass[bi][i][j] = t;
            }
        }
        let vg = match &model.gravity {
            Some((g, [dx, dy])) => {
                let d = |v: f64| Expr::rat(float_to_rational(v));
                // V = −m g (d · r)
                Expr::mul(vec![
                    Expr::num(-1),
                    b.mass.expr.clone(),
                    Expr::sym(g),
                    Expr::add(vec![
                        Expr::mul(vec![d(*dx), b.position[0].expr.clone()]),
                        Expr::mul(vec![d(*dy), b.position[1].expr.clone()]),
                    ]),
                ])
            }
            None => Expr::zero(),
        };
        potential_terms.push(vg.clone());
        body_jac.push((b.name.clone(), jx, jy, jw, vg));
    }
    for i in 0..n {
        for j in i..n {
            ctx.at(format!("body (the mass matrix M[{i}][{j}])"));
            mass[i][j] = match ctx.simplify(&mass[i][j]) {
                Ok(m) => m,
                Err(e) => {
                    for (bi, b) in model.bodies.iter().enumerate() {
                        ctx.at(format!("body[{bi}] (`{}`, its terms of the mass matrix M[{i}][{j}])", b.name));
                        ctx.simplify(&body_mass[bi][i][j])?;
                    }
                    return Err(e);
                }
            };
            if j != i {
                mass[j][i] = mass[i][j].clone();
            }
        }
    }
    for (_, p) in &model.potentials {
        potential_terms.push(p.expr.clone());
    }
    ctx.at("body and potential (the potential energy V)");
    let potential = ctx.simplify(&Expr::add(potential_terms))?;
    let rayleigh = model.rayleigh.as_ref().map(|r| r.expr.clone()).unwrap_or_else(Expr::zero);

    // ∂M/∂q_k.
    ctx.at("body (∂M/∂q and the velocity terms)");
    let mut dmass = vec![vec![vec![Expr::zero(); n]; n]; n];
    for i in 0..n {
        for j in i..n {
            for (k, d) in ctx.grad_q(&mass[i][j])?.into_iter().enumerate() {
                dmass[k][i][j] = d.clone();
                dmass[k][j][i] = d;
            }
        }
    }
    // Velocity-product terms.
    let mut coriolis = Vec::new();
    for i in 0..n {
        // Σ_jk (∂M_ij/∂q_k − ½ ∂M_jk/∂q_i) q̇_j q̇_k, distributed term by term.
        let mut t = Vec::new();
        for j in 0..n {
            for k in 0..n {
                for (dm, c) in [(&dmass[k][i][j], Rational::ONE), (&dmass[i][j][k], Rational::new(-1, 2))] {
                    if !dm.is_zero() {
                        t.push(times_velocities(dm, c, &qd[j], &qd[k]));
                    }
                }
            }
        }
        coriolis.push(ctx.simplify_sum(t)?);
    }
    let potential_forces = ctx.grad_q(&potential)?;
    let dissipative_forces = ctx.grad(&rayleigh, &qd)?;
    let bias = (0..n)
        .map(|i| ctx.simplify_sum(vec![coriolis[i].clone(), potential_forces[i].clone(), dissipative_forces[i].clone()]))
        .collect::<Result<Vec<_>>>()?;

    // Generalized forces by virtual work.
    let mut input_matrix = vec![vec![Expr::zero(); model.nu()]; n];
    for (j, inp) in model.inputs.iter().enumerate() {
        ctx.at(format!("input[{j}] (`{}`, its generalized force)", inp.name));
        match &inp.kind {
            InputKind::Generalized { coordinate } => input_matrix[*coordinate][j] = Expr::num(1),
            InputKind::PointForce { point, direction } => {
                for (i, row) in input_matrix.iter_mut().enumerate() {
                    let w = Expr::add(vec![
                        Expr::mul(vec![direction[0].expr.clone(), ctx.dq(&point[0].expr, i)?]),
                        Expr::mul(vec![direction[1].expr.clone(), ctx.dq(&point[1].expr, i)?]),
                    ]);
                    row[j] = ctx.simplify(&w)?;
                }
            }
        }
    }
    let gen_forces: Vec<Expr> = input_matrix
        .iter()
        .map(|row| Expr::add(row.iter().zip(&u).map(|(b, s)| Expr::mul(vec![b.clone(), Expr::sym(s)])).collect()))
        .collect();
    let equations = t0.elapsed().as_secs_f64();
    // Kinetic energy of each body, for display: ½ m |v|² + ½ J ω².
    ctx.at("body (the kinetic energy of each body)");
    let mut body_energies = Vec::new();
    for ((name, jx, jy, jw, vg), b) in body_jac.iter().zip(&model.bodies) {
        let vel = |jac: &Vec<Expr>| {
            Expr::add((0..n).map(|k| Expr::mul(vec![jac[k].clone(), Expr::sym(&qd[k])])).collect())
        };
        let t = Expr::add(vec![
            Expr::mul(vec![half.clone(), b.mass.expr.clone(), Expr::pow(vel(jx), two)]),
            Expr::mul(vec![half.clone(), b.mass.expr.clone(), Expr::pow(vel(jy), two)]),
            Expr::mul(vec![half.clone(), b.inertia.expr.clone(), Expr::pow(vel(jw), two)]),
        ]);
        body_energies.push((name.clone(), ctx.simplify(&t)?, ctx.simplify(vg)?));
    }

    ctx.at("body (the Jacobians of h and Q)");
    let dbias_dq = bias.iter().map(|h| ctx.grad_q(h)).collect::<Result<Vec<_>>>()?;
    let dbias_dqd = bias.iter().map(|h| ctx.grad(h, &qd)).collect::<Result<Vec<_>>>()?;
    let dforce_dq = gen_forces.iter().map(|f| ctx.grad_q(f)).collect::<Result<Vec<_>>>()?;

    // Energy.
    let mut kin = Vec::new();
    for i in 0..n {
        for j in 0..n {
            kin.push(times_velocities(&mass[i][j], Rational::HALF, &qd[i], &qd[j]));
        }
    }
    let kinetic = ctx.simplify_sum(kin)?;
    let energy = Expr::add(vec![kinetic.clone(), potential.clone()]);

    // Outputs.
    let mut outputs = Vec::new();
    for (oi, o) in model.outputs.iter().enumerate() {
        ctx.at(format!("output[{oi}] (`{}`)", o.name));
        let expr = if o.is_derivative {
            let mut t = Vec::new();
            for k in 0..n {
                t.push(Expr::mul(vec![ctx.dq(&o.src.expr, k)?, Expr::sym(&qd[k])]));
            }
            ctx.simplify(&Expr::add(t))?
        } else {
            o.src.expr.clone()
        };
        outputs.push(DerivedOutput { name: o.name.clone(), unit: o.unit.clone(), description: o.description.clone(), expr });
    }

    // Closed form for one coordinate: q̈ = (Q − h)/M.
    let closed_form = if n == 1 {
        let num = Expr::add(vec![gen_forces[0].clone(), Expr::mul(vec![Expr::num(-1), bias[0].clone()])]);
        let qdd_e = Expr::mul(vec![num, Expr::pow(mass[0][0].clone(), Rational::int(-1))]);
        // The quotient rule on pieces already derived: ∂q̈/∂q = (∂Q/∂q −
        // ∂h/∂q − q̈·∂M/∂q)/M, ∂q̈/∂q̇ = −(∂h/∂q̇)/M, ∂q̈/∂u_j = B_j/M.
        let inv_m = Expr::pow(mass[0][0].clone(), Rational::int(-1));
        let over_m = |e: Expr| Expr::mul(vec![e, inv_m.clone()]);
        let jac_x = vec![
            over_m(Expr::add(vec![
                dforce_dq[0][0].clone(),
                Expr::mul(vec![Expr::num(-1), dbias_dq[0][0].clone()]),
                Expr::mul(vec![Expr::num(-1), qdd_e.clone(), dmass[0][0][0].clone()]),
            ])),
            over_m(Expr::mul(vec![Expr::num(-1), dbias_dqd[0][0].clone()])),
        ];
        let jac_u = input_matrix[0].iter().map(|b| over_m(b.clone())).collect();
        Some(ClosedForm { qdd: qdd_e, jac_x, jac_u })
    } else {
        None
    };

    let mut d = Derivation {
        model: model.clone(),
        q,
        qd,
        qdd,
        u,
        definitions: ctx.defs.clone(),
        definition_gradients: ctx.def_grad.clone(),
        body_energies,
        kinetic,
        potential,
        rayleigh,
        mass_matrix: mass,
        coriolis,
        potential_forces,
        dissipative_forces,
        bias,
        input_matrix,
        gen_forces,
        dmass_dq: dmass,
        dbias_dq,
        dbias_dqd,
        dforce_dq,
        energy,
        outputs,
        closed_form,
        linearizations: vec![],
        timings: Timings::default(),
    };
    ctx.within_limits(&Expr::zero())?;
    let simplify = ctx.simplify_time.get();
    let t1 = std::time::Instant::now();
    crate::checks::check_dimensions(&d)?;
    crate::checks::check_domain(&d)?;
    let t2 = std::time::Instant::now();
    d.linearizations = crate::linearize::linearize_all(&d)?;
    d.timings = Timings {
        equations,
        derive: (t1 - t0).as_secs_f64() - simplify,
        simplify,
        checks: (t2 - t1).as_secs_f64(),
        linearize: t2.elapsed().as_secs_f64(),
        peak_expanded_terms: ctx.peak_terms.get(),
    };
    Ok(d)
}

/// `e·c·a·b` for velocity symbols a and b (a² when they are one), with the
/// product distributed over the terms of `e` where it can be
/// ([`crate::algebra::poly::times_monomial`]).
fn times_velocities(e: &Expr, c: Rational, a: &str, b: &str) -> Expr {
    let mono = if a == b {
        Expr::mul(vec![Expr::rat(c), Expr::pow(Expr::sym(a), Rational::int(2))])
    } else {
        Expr::mul(vec![Expr::rat(c), Expr::sym(a), Expr::sym(b)])
    };
    match crate::algebra::poly::times_monomial(e, &mono) {
        Some(v) => Expr::add(v),
        None => Expr::mul(vec![e.clone(), mono]),
    }
}
