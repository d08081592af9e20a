//! # lagrangen-interp: the run-time model
//!
//! Any mechanism file, evaluated at run time with nothing to compile. A
//! [`RuntimeModel`] is built from a [`Derivation`]: it lowers the same
//! common-subexpression DAG that the code generator emits as Rust
//! ([`lagrangen_derive::lower::program`], lagrangen-ir's [`Program`]) on
//! lagrangen-ir's register tape ([`Tape`]), and implements the
//! [`Mechanism`] trait of lagrangen-runtime, so every
//! simulation, linearization and control routine written against the trait
//! accepts either a generated module or a run-time model.
//!
//! The equations are M(q)·q̈ = r(q, q̇, u) with r = Q − h, in SI units:
//! - `rhs`: f = [q̇, M⁻¹r], by a Cholesky factorization of M;
//! - `jacobian_x`: ∂q̈/∂q_k = M⁻¹(∂r/∂q_k − ∂M/∂q_k·q̈), ∂q̈/∂q̇_k = M⁻¹·∂r/∂q̇_k;
//! - `jacobian_u`: ∂q̈/∂u_j = M⁻¹·B_j;
//! - `linearize`: the Jacobians at the equilibrium (q*, 0), u = 0.
//!
//! After the derivation, nothing here touches symbolica: a model can be
//! shared across threads (`Send + Sync`) for sweeps and Monte Carlo runs.
//! Registers are per thread: `rhs` and `rhs_and_jacobians` never allocate
//! after the first call on a thread, and the parameter-only part of the
//! tape runs only when the parameter values change.

use std::cell::RefCell;
use std::fmt;
use std::sync::Arc;

use lagrangen_derive::Derivation;
use lagrangen_derive::lower::program;
use lagrangen_ir::{Plan, Program, Slot, Tape};
pub use lagrangen_runtime::{Kind, Mechanism, Parameters, Shape, ShapeKind, UnknownName, Variable};

mod closed;
pub mod file;

/// A name, unit and description, owned.
#[derive(Clone, Debug)]
pub(crate) struct Var {
    pub(crate) name: String,
    pub(crate) unit: String,
    pub(crate) description: String,
}

impl Var {
    pub(crate) fn new(name: &str, unit: &str, description: &str) -> Var {
        Var { name: name.into(), unit: unit.into(), description: description.into() }
    }
    fn view(&self) -> Variable<'_> {
        Variable { name: &self.name, unit: &self.unit, description: &self.description }
    }
}

/// Everything a run-time model evaluates, shared by the model and its
/// parameter values (which validate themselves against it).
struct Inner {
    tape: Tape,
    /// Every node that depends only on the parameters.
    constants: Plan,
    /// M (lower triangle, row by row) and r.
    rhs: Plan,
    /// M, r, ∂M/∂q, ∂r/∂q, ∂r/∂q̇, B.
    all: Plan,
    mass: Plan,
    energy: Plan,
    outputs: Vec<Plan>,
    /// The drawing's points.
    drawing: Plan,
    /// M, r, J and J̇·q̇ (a closed chain's `rhs`).
    closed_rhs: Plan,
    /// φ and J.
    closure: Plan,
    /// The registers of M's lower triangle, row by row.
    mass_tri: Vec<usize>,
    /// What the model was built from (names, units, defaults, the DAG).
    description: Description,
}

impl std::ops::Deref for Inner {
    type Target = Description;
    fn deref(&self) -> &Description {
        &self.description
    }
}

fn kind_index(k: Kind) -> usize {
    match k {
        Kind::Coordinate => 0,
        Kind::State => 1,
        Kind::Input => 2,
        Kind::Parameter => 3,
        Kind::Output => 4,
        Kind::Equilibrium => 5,
    }
}

/// A mechanism evaluated at run time; see the crate documentation.
#[derive(Clone)]
pub struct RuntimeModel {
    inner: Arc<Inner>,
}

impl fmt::Debug for RuntimeModel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "RuntimeModel({}: {} coordinates, {} inputs)", self.inner.name, self.inner.nq, self.inner.nu)
    }
}

/// Everything a run-time model is built from, without the derivation: the
/// DAG, the names, units and descriptions, the default parameter values
/// (SI) and the checks. [`file`] writes and reads it as JSON, so that a
/// process can build a model that another process derived.
pub(crate) struct Description {
    pub(crate) name: String,
    pub(crate) nq: usize,
    pub(crate) nu: usize,
    /// Coordinates, states, inputs, parameters, outputs, equilibria.
    pub(crate) vars: [Vec<Var>; 6],
    pub(crate) defaults: Vec<f64>,
    /// Each requirement's text and message.
    pub(crate) requirement_text: Vec<(String, String)>,
    /// The coordinates' ranges `[low, high]` of the domain rule (SI units).
    pub(crate) ranges: Vec<[f64; 2]>,
    /// The ranges the model file declares (`None`: the coordinate has
    /// none), SI units.
    pub(crate) declared_ranges: Vec<Option<[f64; 2]>>,
    /// The drawing's shapes: kind, label (made inert) and number of points,
    /// whose coordinates are `program.drawing` in turn.
    pub(crate) shapes: Vec<(ShapeKind, String, usize)>,
    pub(crate) program: Program,
    /// Each constraint's name, the unit of its multiplier and description.
    pub(crate) constraint_vars: Vec<Var>,
    /// The indices of the dependent coordinates, increasing.
    pub(crate) dependent: Vec<usize>,
    /// Each coordinate's first guess for the constraints' solve (SI): a
    /// dependent coordinate's `start`, else the middle of its range.
    pub(crate) starts: Vec<f64>,
}

impl Description {
    /// The description of a derivation.
    fn of(d: &Derivation) -> Description {
        let m = &d.model;
        let vars = [
            m.coordinates.iter().map(|c| Var::new(&c.name, &c.unit, &c.description)).collect(),
            m.coordinates
                .iter()
                .map(|c| Var::new(&c.name, &c.unit, &c.description))
                .chain(m.coordinates.iter().map(|c| Var::new(&c.velocity(), &format!("{}/s", c.unit), &format!("velocity of {}", c.name))))
                .collect(),
            m.inputs.iter().map(|u| Var::new(&u.name, &u.unit, &u.description)).collect(),
            m.parameters.iter().map(|p| Var::new(&p.name, &p.unit, &p.description)).collect(),
            d.outputs.iter().map(|o| Var::new(&o.name, o.unit.as_deref().unwrap_or(""), &o.description)).collect(),
            m.equilibria.iter().map(|e| Var::new(&e.name, "", &e.description)).collect(),
        ];
        Description {
            name: m.name.clone(),
            nq: d.nq(),
            nu: d.nu(),
            vars,
            defaults: m.parameters.iter().map(|p| p.value).collect(),
            requirement_text: m.requirements.iter().map(|r| (r.src.text.clone(), r.message.clone())).collect(),
            ranges: m.coordinates.iter().map(|c| { let (lo, hi) = c.sample_range(); [lo, hi] }).collect(),
            declared_ranges: m.coordinates.iter().map(|c| c.range_declared.then_some([c.range.0, c.range.1])).collect(),
            shapes: d.drawing.shapes.iter().map(|s| (s.kind, s.label.clone(), s.points.len())).collect(),
            program: program(d),
            constraint_vars: closed::constraint_vars(d),
            dependent: m.dependent(),
            starts: m.coordinates.iter().map(|c| c.start).collect(),
        }
    }
}

impl RuntimeModel {
    /// Compiles the derivation's equations into a tape.
    ///
    /// # Errors
    /// When a derived expression names something that is not a state,
    /// input or parameter (an internal inconsistency).
    pub fn new(d: &Derivation) -> Result<RuntimeModel, RuntimeModelError> {
        Self::build(Description::of(d))
    }

    /// The model as a JSON document that [`RuntimeModel::from_json`] reads
    /// back into an identical model (bit for bit), in a process that never
    /// derives; see [`mod@file`].
    pub fn to_json(&self) -> String {
        file::write(&self.inner.description)
    }

    /// Reads a model written by [`RuntimeModel::to_json`].
    ///
    /// # Errors
    /// A message naming what is missing or malformed.
    pub fn from_json(text: &str) -> Result<RuntimeModel, RuntimeModelError> {
        Self::build(file::read(text).map_err(RuntimeModelError::File)?)
    }

    /// The state on the constraint manifold nearest in its dependent
    /// coordinates to their `start` values: `x` (length `nx()`) with each
    /// dependent coordinate set to its start, then projected
    /// ([`Mechanism::project`]); the independent coordinates and velocities
    /// are kept. False when the dependent coordinates cannot be solved.
    pub fn close_from_starts(&self, x: &mut [f64], p: &RuntimeParams) -> bool {
        for &k in &self.inner.dependent {
            x[k] = self.inner.starts[k];
        }
        self.project(x, p)
    }

    /// Coordinate `i`'s first guess for the constraints' solve, SI: a
    /// dependent coordinate's `start` (else the middle of its range).
    pub fn start(&self, i: usize) -> f64 {
        self.inner.starts[i]
    }

    /// The number of tape operations (and loads) a call of `rhs` and of
    /// `rhs_and_jacobians` runs, after the parameter-only part is hoisted
    /// out; for the benchmark's context.
    pub fn operations(&self) -> [usize; 2] {
        [self.inner.rhs.len(), self.inner.all.len()]
    }

    fn build(desc: Description) -> Result<RuntimeModel, RuntimeModelError> {
        let (nq, nu) = (desc.nq, desc.nu);
        let prog = &desc.program;
        let names = |k: usize| -> Vec<String> { desc.vars[k].iter().map(|v| v.name.clone()).collect() };
        let (x_names, u_names, p_names) = (names(1), names(2), names(3));
        if x_names.len() != 2 * nq || u_names.len() != nu || p_names.len() != desc.defaults.len() || prog.mass_matrix.len() != nq || prog.r.len() != nq || prog.input_matrix.len() != nq {
            return Err(RuntimeModelError::Sizes { model: desc.name.clone() });
        }
        let slot = move |s: &str| -> Option<Slot> {
            let idx = |v: &[String]| v.iter().position(|n| n == s).and_then(|i| u32::try_from(i).ok());
            idx(&x_names).map(Slot::X).or_else(|| idx(&u_names).map(Slot::U)).or_else(|| idx(&p_names).map(Slot::P))
        };
        let mut tape = Tape::new(&prog.nodes, slot);
        let tri: Vec<usize> = (0..nq).flat_map(|i| (0..=i).map(move |j| (i, j))).map(|(i, j)| prog.mass_matrix[i][j]).collect();
        let mut rhs_roots = tri.clone();
        rhs_roots.extend(&prog.r);
        let mut all_roots = rhs_roots.clone();
        for v in prog.dmass_dq.iter().flatten().chain(&prog.dr_dq).chain(&prog.dr_dqd).chain(&prog.input_matrix) {
            all_roots.extend(v);
        }
        let bad = RuntimeModelError::UnknownName;
        let rhs = tape.plan(&rhs_roots).map_err(bad)?;
        let all = tape.plan(&all_roots).map_err(bad)?;
        let mass = tape.plan(&tri).map_err(bad)?;
        let energy = tape.plan(&[prog.energy]).map_err(bad)?;
        let outputs = prog.outputs.iter().map(|&o| tape.plan(&[o])).collect::<Result<_, _>>().map_err(bad)?;
        let drawing = tape.plan(&prog.drawing).map_err(bad)?;
        let mut closure_roots = prog.constraints.clone();
        closure_roots.extend(prog.constraint_jacobian.iter().flatten());
        let mut closed_roots = rhs_roots.clone();
        closed_roots.extend(prog.constraint_jacobian.iter().flatten());
        closed_roots.extend(&prog.constraint_bias);
        let closed_rhs = tape.plan(&closed_roots).map_err(bad)?;
        let closure = tape.plan(&closure_roots).map_err(bad)?;
        // Last: it also computes the products hoisted out of the plans above.
        let constants = tape.constant_plan().map_err(bad)?;
        let inner = Inner { tape, constants, rhs, all, mass, energy, outputs, drawing, closed_rhs, closure, mass_tri: tri, description: desc };
        Ok(RuntimeModel { inner: Arc::new(inner) })
    }
}

/// A fresh stamp for a set of parameter values (see [`Inner::prepare`]).
fn new_stamp() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

/// A thread's scratch: the tape's registers, the linear algebra's work
/// space, and whose parameter-only registers `regs` holds (model, stamp).
struct Scratch {
    regs: Vec<f64>,
    work: Vec<f64>,
    loaded: (usize, u64),
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = const { RefCell::new(Scratch { regs: Vec::new(), work: Vec::new(), loaded: (0, 0) }) };
}

/// The Cholesky factor L (lower, row-major n×n) of M read from the
/// registers; entries of M that are not positive definite give NaN.
fn cholesky(inner: &Inner, regs: &[f64], l: &mut [f64]) {
    let n = inner.nq;
    let mut m = inner.mass_tri.iter();
    for i in 0..n {
        for j in 0..=i {
            let mut s = regs[*m.next().expect("the lower triangle has n(n+1)/2 entries")];
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k];
            }
            l[i * n + j] = if i == j { s.sqrt() } else { s / l[j * n + j] };
        }
    }
}

/// Solves L·Lᵀ·y = b in place.
fn solve(n: usize, l: &[f64], b: &mut [f64]) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i * n + k] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
}

#[cold]
#[inline(never)]
fn wrong_length(what: &str, got: usize, want: usize) -> ! {
    panic!("{what} has length {got}, expected {want}")
}

#[inline]
fn check(what: &str, got: usize, want: usize) {
    if got != want {
        wrong_length(what, got, want);
    }
}

impl Inner {
    /// Runs `f` with this thread's registers, whose parameter-only part
    /// holds the values for `p` (computed only when the model or the
    /// parameter values changed since the thread's last call), and `work`
    /// scratch entries.
    fn with_prepared<R>(&self, p: &RuntimeParams, work: usize, f: impl FnOnce(&mut [f64], &mut [f64]) -> R) -> R {
        SCRATCH.with(|cell| {
            let mut guard = cell.borrow_mut();
            let s = &mut *guard;
            if s.regs.len() < self.tape.registers() {
                s.regs.resize(self.tape.registers(), 0.0);
                s.loaded = (0, 0);
            }
            if s.work.len() < work {
                s.work.resize(work, 0.0);
            }
            let key = (std::ptr::from_ref(self) as usize, p.stamp);
            if s.loaded != key {
                self.tape.run(&self.constants, &[], &[], &p.values, &mut s.regs);
                s.loaded = key;
            }
            f(&mut s.regs, &mut s.work)
        })
    }

    /// q̈ into `acc` (length n) with the registers of `plan` (which must
    /// include M and r) filled; `l` receives the Cholesky factor.
    /// With `factor`, `l` holds the Cholesky factor afterwards (for the
    /// Jacobians' solves); without it, only when n > 1.
    fn accelerations(&self, regs: &[f64], l: &mut [f64], acc: &mut [f64], factor: bool) {
        if self.nq == 1 {
            // M·q̈ = r with M 1×1: one division, as the generated code does.
            let m = regs[self.mass_tri[0]];
            acc[0] = regs[self.program.r[0]] / m;
            if factor {
                l[0] = m.sqrt();
            }
            return;
        }
        cholesky(self, regs, l);
        for (a, &r) in acc.iter_mut().zip(&self.program.r) {
            *a = regs[r];
        }
        solve(self.nq, l, acc);
    }

    fn jacobians(&self, x: &[f64], u: &[f64], p: &RuntimeParams, f: &mut [f64], jx: &mut [f64], ju: &mut [f64]) {
        if self.nc() > 0 {
            return self.closed_jacobians(x, u, p, f, jx, ju);
        }
        let n = self.nq;
        let nx = 2 * n;
        self.with_prepared(p, n * n + 2 * n, |regs, work| {
            self.tape.run(&self.all, x, u, &p.values, regs);
            let (l, rest) = work.split_at_mut(n * n);
            let (acc, col) = rest.split_at_mut(n);
            self.accelerations(regs, l, acc, true);
            f[..n].copy_from_slice(&x[n..]);
            f[n..].copy_from_slice(acc);
            jx.fill(0.0);
            for i in 0..n {
                jx[i * nx + n + i] = 1.0;
            }
            let pr = &self.program;
            for k in 0..n {
                // ∂q̈/∂q_k = M⁻¹(∂r/∂q_k − ∂M/∂q_k·q̈)
                for i in 0..n {
                    let mut s = regs[pr.dr_dq[i][k]];
                    for j in 0..n {
                        s -= regs[pr.dmass_dq[k][i][j]] * acc[j];
                    }
                    col[i] = s;
                }
                solve(n, l, col);
                for i in 0..n {
                    jx[(n + i) * nx + k] = col[i];
                }
                // ∂q̈/∂q̇_k = M⁻¹·∂r/∂q̇_k
                for i in 0..n {
                    col[i] = regs[pr.dr_dqd[i][k]];
                }
                solve(n, l, col);
                for i in 0..n {
                    jx[(n + i) * nx + n + k] = col[i];
                }
            }
            let nu = self.nu;
            ju.fill(0.0);
            for j in 0..nu {
                for i in 0..n {
                    col[i] = regs[pr.input_matrix[i][j]];
                }
                solve(n, l, col);
                for i in 0..n {
                    ju[(n + i) * nu + j] = col[i];
                }
            }
        });
    }
}

/// Why a run-time model could not be built.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeModelError {
    /// A lowered expression names something that is not a state, an input
    /// or a parameter (an inconsistency of the derivation).
    #[error(transparent)]
    UnknownName(#[from] lagrangen_ir::UnknownVar),
    /// The sizes of the states, inputs, parameters and equations disagree.
    #[error("model `{model}`: the sizes of its states, inputs, parameters and equations disagree")]
    Sizes {
        /// The model's name.
        model: String,
    },
    /// A run-time model file ([`RuntimeModel::from_json`]) is malformed:
    /// the message names the key.
    #[error("{0}")]
    File(String),
}

/// Why parameter values were refused.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamError {
    /// No parameter of that name; the model's parameters are listed.
    Unknown { name: String, valid: Vec<String> },
    /// NaN or infinite.
    NotFinite { name: String, value: f64 },
    /// A `[[requirement]]` of the model file does not hold.
    Requirement { expr: String, value: f64, message: String },
    /// The mass matrix is not positive definite, or the equations are not
    /// finite, at a configuration `q` of the domain rule (SI units).
    Domain { problem: lagrangen_runtime::DomainProblem, q: Vec<(String, f64)> },
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamError::Unknown { name, valid } => write!(f, "`{name}` is not a parameter; the parameters are {}", valid.join(", ")),
            ParamError::NotFinite { name, value } => write!(f, "parameter `{name}` is {value}, not a finite number"),
            ParamError::Requirement { expr, value, message } => write!(f, "{message} (the requirement `{expr} > 0` gives {value})"),
            ParamError::Domain { problem, q } => {
                let at: Vec<String> = q.iter().map(|(n, v)| format!("{n} = {v}")).collect();
                let why = match problem {
                    lagrangen_runtime::DomainProblem::MassMatrix => "a mass or inertia is not positive, or the geometry is impossible,",
                    lagrangen_runtime::DomainProblem::Equations => "the geometry is impossible",
                };
                write!(f, "{problem} at {}: {why} for these parameter values", at.join(", "))
            }
        }
    }
}

impl std::error::Error for ParamError {}

/// The parameter values of a [`RuntimeModel`], in the model file's order
/// (SI units).
#[derive(Clone)]
pub struct RuntimeParams {
    values: Vec<f64>,
    /// Unique to these values: a new one on every `set`.
    stamp: u64,
    model: Arc<Inner>,
}

impl fmt::Debug for RuntimeParams {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut m = f.debug_map();
        for (v, x) in self.model.vars[3].iter().zip(&self.values) {
            m.entry(&v.name, x);
        }
        m.finish()
    }
}

impl RuntimeParams {
    /// The values, in the order of `Mechanism::variable(Kind::Parameter, i)`.
    pub fn values(&self) -> &[f64] {
        &self.values
    }
}

impl Parameters for RuntimeParams {
    type Error = ParamError;

    fn get(&self, name: &str) -> Option<f64> {
        self.model.vars[3].iter().position(|v| v.name == name).map(|i| self.values[i])
    }

    fn set(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        let Some(i) = self.model.vars[3].iter().position(|v| v.name == name) else {
            return Err(ParamError::Unknown { name: name.into(), valid: self.model.vars[3].iter().map(|v| v.name.clone()).collect() });
        };
        if !value.is_finite() {
            return Err(ParamError::NotFinite { name: name.into(), value });
        }
        self.values[i] = value;
        self.stamp = new_stamp();
        Ok(())
    }

    fn validate(&self) -> Result<(), ParamError> {
        let inner = &*self.model;
        for (v, &x) in inner.vars[3].iter().zip(&self.values) {
            if !x.is_finite() {
                return Err(ParamError::NotFinite { name: v.name.clone(), value: x });
            }
        }
        let n = inner.nq;
        inner.with_prepared(self, n * n + n, |regs, work| {
            for (&r, (expr, message)) in inner.program.requirements.iter().zip(&inner.requirement_text) {
                let value = regs[r];
                // Written so that NaN fails it.
                #[allow(clippy::neg_cmp_op_on_partial_ord)]
                if !(value > 0.0) {
                    return Err(ParamError::Requirement { expr: expr.clone(), value, message: message.clone() });
                }
            }
            // The one domain rule of every model (lagrangen_runtime::domain).
            let mut x = vec![lagrangen_runtime::domain::VELOCITY; 2 * n];
            let u = vec![0.0; inner.nu];
            let (mut q, mut m, mut l) = (vec![0.0; n], vec![0.0; n * n], vec![0.0; n * n]);
            let (lw, acc) = work.split_at_mut(n * n);
            let checked = lagrangen_runtime::domain::check_with(&inner.ranges, &mut q, &mut m, &mut l, |q, m| {
                x[..n].copy_from_slice(q);
                inner.tape.run(&inner.rhs, &x, &u, &self.values, regs);
                for i in 0..n {
                    for j in 0..n {
                        m[i * n + j] = regs[inner.program.mass_matrix[i][j]];
                    }
                }
                inner.accelerations(regs, lw, acc, true);
                acc.iter().all(|a| a.is_finite())
            });
            checked.map_err(|problem| ParamError::Domain { problem, q: inner.vars[0].iter().zip(&q).map(|(v, &q)| (v.name.clone(), q)).collect() })
        })
    }
}

impl Mechanism for RuntimeModel {
    type Params = RuntimeParams;

    fn name(&self) -> &str {
        &self.inner.name
    }

    fn count(&self, kind: Kind) -> usize {
        self.inner.vars[kind_index(kind)].len()
    }

    fn variable(&self, kind: Kind, i: usize) -> Option<Variable<'_>> {
        self.inner.vars[kind_index(kind)].get(i).map(Var::view)
    }

    fn default_params(&self) -> RuntimeParams {
        RuntimeParams { values: self.inner.defaults.clone(), stamp: new_stamp(), model: self.inner.clone() }
    }

    fn rhs(&self, x: &[f64], u: &[f64], p: &RuntimeParams, f: &mut [f64]) {
        let inner = &*self.inner;
        let n = inner.nq;
        check("x", x.len(), 2 * n);
        check("u", u.len(), inner.nu);
        check("f", f.len(), 2 * n);
        if inner.nc() > 0 {
            return inner.closed_rhs(x, u, p, f, None);
        }
        inner.with_prepared(p, n * n, |regs, l| {
            inner.tape.run(&inner.rhs, x, u, &p.values, regs);
            f[..n].copy_from_slice(&x[n..]);
            inner.accelerations(regs, l, &mut f[n..], false);
        });
    }

    fn jacobian_x(&self, x: &[f64], u: &[f64], p: &RuntimeParams, jx: &mut [f64]) {
        let n = self.inner.nq;
        check("x", x.len(), 2 * n);
        check("u", u.len(), self.inner.nu);
        check("jx", jx.len(), 4 * n * n);
        let mut f = vec![0.0; 2 * n];
        let mut ju = vec![0.0; 2 * n * self.inner.nu];
        self.inner.jacobians(x, u, p, &mut f, jx, &mut ju);
    }

    fn jacobian_u(&self, x: &[f64], u: &[f64], p: &RuntimeParams, ju: &mut [f64]) {
        let n = self.inner.nq;
        check("x", x.len(), 2 * n);
        check("u", u.len(), self.inner.nu);
        check("ju", ju.len(), 2 * n * self.inner.nu);
        let mut f = vec![0.0; 2 * n];
        let mut jx = vec![0.0; 4 * n * n];
        self.inner.jacobians(x, u, p, &mut f, &mut jx, ju);
    }

    fn rhs_and_jacobians(&self, x: &[f64], u: &[f64], p: &RuntimeParams, f: &mut [f64], jx: &mut [f64], ju: &mut [f64]) {
        let n = self.inner.nq;
        check("x", x.len(), 2 * n);
        check("u", u.len(), self.inner.nu);
        check("f", f.len(), 2 * n);
        check("jx", jx.len(), 4 * n * n);
        check("ju", ju.len(), 2 * n * self.inner.nu);
        self.inner.jacobians(x, u, p, f, jx, ju);
    }

    fn mass_matrix(&self, q: &[f64], p: &RuntimeParams, m: &mut [f64]) {
        let inner = &*self.inner;
        let n = inner.nq;
        check("q", q.len(), n);
        check("m", m.len(), n * n);
        // The mass matrix depends on q only: the state's velocities are not read.
        let mut x = vec![0.0; 2 * n];
        x[..n].copy_from_slice(q);
        inner.with_prepared(p, 0, |regs, _| {
            inner.tape.run(&inner.mass, &x, &[], &p.values, regs);
            for i in 0..n {
                for j in 0..n {
                    m[i * n + j] = regs[inner.program.mass_matrix[i][j]];
                }
            }
        });
    }

    fn inverse_dynamics(&self, x: &[f64], qdd: &[f64], p: &RuntimeParams, tau: &mut [f64]) {
        let inner = &*self.inner;
        let n = inner.nq;
        check("x", x.len(), 2 * n);
        check("qdd", qdd.len(), n);
        check("tau", tau.len(), n);
        // M·q̈ = r with r = Q − h and Q = B_q·u: at u = 0, r = −h, so the
        // forces are M·q̈ − r(x, 0), from the registers of the rhs plan.
        let u = vec![0.0; inner.nu];
        inner.with_prepared(p, 0, |regs, _| {
            inner.tape.run(&inner.rhs, x, &u, &p.values, regs);
            for i in 0..n {
                tau[i] = (0..n).map(|j| regs[inner.program.mass_matrix[i][j]] * qdd[j]).sum::<f64>() - regs[inner.program.r[i]];
            }
        });
    }

    fn energy(&self, x: &[f64], p: &RuntimeParams) -> f64 {
        let inner = &*self.inner;
        check("x", x.len(), 2 * inner.nq);
        inner.with_prepared(p, 0, |regs, _| {
            inner.tape.run(&inner.energy, x, &[], &p.values, regs);
            regs[inner.program.energy]
        })
    }

    fn output(&self, i: usize, x: &[f64], p: &RuntimeParams) -> Option<f64> {
        let inner = &*self.inner;
        check("x", x.len(), 2 * inner.nq);
        let plan = inner.outputs.get(i)?;
        Some(inner.with_prepared(p, 0, |regs, _| {
            inner.tape.run(plan, x, &[], &p.values, regs);
            regs[inner.program.outputs[i]]
        }))
    }

    fn shape_count(&self) -> usize {
        self.inner.shapes.len()
    }

    fn shape(&self, i: usize) -> Option<Shape<'_>> {
        self.inner.shapes.get(i).map(|(kind, label, points)| Shape { kind: *kind, label, points: *points })
    }

    fn drawing_len(&self) -> usize {
        self.inner.program.drawing.len() / 2
    }

    fn drawing(&self, q: &[f64], p: &RuntimeParams, out: &mut [f64]) {
        let inner = &*self.inner;
        let n = inner.nq;
        check("q", q.len(), n);
        check("out", out.len(), inner.program.drawing.len());
        // The drawing depends on q only: the state's velocities are not read.
        let mut x = vec![0.0; 2 * n];
        x[..n].copy_from_slice(q);
        inner.with_prepared(p, 0, |regs, _| {
            inner.tape.run(&inner.drawing, &x, &[], &p.values, regs);
            for (o, &id) in out.iter_mut().zip(&inner.program.drawing) {
                *o = regs[id];
            }
        });
    }

    fn constraint_count(&self) -> usize {
        self.inner.nc()
    }

    fn is_dependent(&self, i: usize) -> bool {
        self.inner.dependent.contains(&i)
    }

    fn constraint(&self, i: usize) -> Option<Variable<'_>> {
        self.inner.constraint_vars.get(i).map(Var::view)
    }

    fn constraint_residuals(&self, x: &[f64], p: &RuntimeParams, out: &mut [f64]) {
        let inner = &*self.inner;
        check("x", x.len(), 2 * inner.nq);
        check("out", out.len(), 2 * inner.nc());
        inner.residuals(x, p, out);
    }

    fn constraint_forces(&self, x: &[f64], u: &[f64], p: &RuntimeParams, lambda: &mut [f64]) {
        let inner = &*self.inner;
        check("x", x.len(), 2 * inner.nq);
        check("u", u.len(), inner.nu);
        check("lambda", lambda.len(), inner.nc());
        if inner.nc() > 0 {
            let mut f = vec![0.0; 2 * inner.nq];
            inner.closed_rhs(x, u, p, &mut f, Some(lambda));
        }
    }

    fn project(&self, x: &mut [f64], p: &RuntimeParams) -> bool {
        check("x", x.len(), 2 * self.inner.nq);
        self.inner.project(x, p)
    }

    fn equilibrium(&self, name: &str, p: &RuntimeParams, q: &mut [f64]) -> Result<(), UnknownName> {
        let inner = &*self.inner;
        check("q", q.len(), inner.nq);
        // Equilibria depend on the parameters only: the constant plan has them.
        let e = inner.vars[5].iter().position(|v| v.name == name).ok_or(UnknownName { kind: Kind::Equilibrium })?;
        inner.with_prepared(p, 0, |regs, _| {
            for (qi, &id) in q.iter_mut().zip(&inner.program.equilibria[e]) {
                *qi = regs[id];
            }
        });
        Ok(())
    }

    fn linearize(&self, name: &str, p: &RuntimeParams, a: &mut [f64], b: &mut [f64]) -> Result<(), UnknownName> {
        let n = self.inner.nq;
        let nu = self.inner.nu;
        check("a", a.len(), 4 * n * n);
        check("b", b.len(), 2 * n * nu);
        let mut q = vec![0.0; n];
        self.equilibrium(name, p, &mut q)?;
        let mut x = vec![0.0; 2 * n];
        x[..n].copy_from_slice(&q);
        let mut f = vec![0.0; 2 * n];
        self.inner.jacobians(&x, &vec![0.0; nu], p, &mut f, a, b);
        Ok(())
    }
}

impl RuntimeModel {
    /// The range `[low, high]` that the model file declares for coordinate
    /// `i` (SI units); `None` when it declares none (or `i` is out of range).
    pub fn declared_range(&self, i: usize) -> Option<[f64; 2]> {
        self.inner.declared_ranges.get(i).copied().flatten()
    }
}
