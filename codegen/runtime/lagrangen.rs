// The run-time support of the generated modules: the `Mechanism` trait that
// every generated model implements, the `Parameters` trait of its `Params`,
// their error types, the domain check behind `Params::validate`, and the
// math functions the generated code calls (std's, or libm's with the `libm`
// feature for `no_std`). No dependencies, no allocation, no `unsafe`.
//
// Names: every item here is CamelCase or starts with an underscore where it
// meets the model modules, and model names are `[a-z][a-z0-9_]*`, so no
// model can collide with it.

use core::fmt;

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

/// What went wrong where the equations left their real domain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DomainProblem {
    /// The mass matrix M(q) is not symmetric positive definite (or not
    /// finite): the mechanism has no valid configuration there.
    MassMatrix,
    /// The right-hand side is not finite at rest (q̇ = 0.7, u = 0): a square
    /// root of a negative, a division by zero or an `asin` outside [−1, 1].
    Equations,
}

/// Why a set of parameter values was refused by `Params::set` or
/// `Params::validate`. `NQ` is the model's number of coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamError<const NQ: usize> {
    /// A name that is not a parameter of the model; `valid` lists those that are.
    Unknown {
        /// The model's parameters.
        valid: &'static [&'static str],
    },
    /// A value that is NaN or infinite.
    NotFinite {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A `[[requirement]]` of the model file does not hold: `expr > 0` is false.
    Requirement {
        /// The requirement's expression, as written in the model file.
        expr: &'static str,
        /// Its value at the parameters.
        value: f64,
        /// The model file's message.
        message: &'static str,
    },
    /// Somewhere in the coordinates' ranges (the ones declared in the model
    /// file; a full turn for angles), the equations leave their domain:
    /// the geometry is impossible for these values.
    Domain {
        /// What failed.
        problem: DomainProblem,
        /// The names of the coordinates (the order of `q`).
        coordinates: &'static [&'static str],
        /// The sampled configuration where it failed, in SI units.
        q: [f64; NQ],
    },
}

impl<const NQ: usize> fmt::Display for ParamError<NQ> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamError::Unknown { valid } => {
                f.write_str("no parameter of that name; the parameters are ")?;
                for (i, v) in valid.iter().enumerate() {
                    if i > 0 {
                        f.write_str(", ")?;
                    }
                    f.write_str(v)?;
                }
                Ok(())
            }
            ParamError::NotFinite { name, value } => write!(f, "parameter `{name}` is {value}, not a finite number"),
            ParamError::Requirement { expr, value, message } => {
                write!(f, "{message} (the requirement `{expr} > 0` gives {value})")
            }
            ParamError::Domain { problem, coordinates, q } => {
                match problem {
                    DomainProblem::MassMatrix => f.write_str("the mass matrix is not positive definite")?,
                    DomainProblem::Equations => f.write_str("the equations of motion are not finite")?,
                }
                f.write_str(" at ")?;
                for (i, (c, v)) in coordinates.iter().zip(q.iter()).enumerate() {
                    if i > 0 {
                        f.write_str(", ")?;
                    }
                    write!(f, "{c} = {v}")?;
                }
                f.write_str(": the geometry is impossible for these parameter values")
            }
        }
    }
}

/// The parameters of a model: a value type with by-name access and a check.
pub trait Parameters: Clone + fmt::Debug {
    /// Why values are refused.
    type Error: fmt::Display + fmt::Debug;
    /// The value of parameter `name`, in its SI unit; `None` when the model
    /// has no such parameter.
    fn get(&self, name: &str) -> Option<f64>;
    /// Sets parameter `name` to `value` (SI units). Refuses an unknown name
    /// and a value that is not finite; it does not check the values
    /// together (that is [`Parameters::validate`]).
    fn set(&mut self, name: &str, value: f64) -> Result<(), Self::Error>;
    /// Checks the values together: each finite, the model file's
    /// requirements, and the real domain of the equations over the
    /// coordinates' ranges (a positive definite, finite mass matrix and a
    /// finite right-hand side at every sample). Call it after changing
    /// parameters; the dynamics functions themselves never check (outside
    /// the domain they return NaN).
    fn validate(&self) -> Result<(), Self::Error>;
}

/// A planar mechanism's equations of motion M(q)·q̈ + h(q, q̇) = Q(q, u) in
/// state-space form ẋ = f(x, u), x = [q, q̇]: the interface that simulators
/// and controllers program against, implemented by every generated model
/// (a unit type `Model` in its module).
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
    /// Output `i` (in the order of `Kind::Output`) at x, in its unit; `None` past the end.
    fn output(&self, i: usize, x: &[f64], p: &Self::Params) -> Option<f64>;
    /// The coordinates q* of the named equilibrium into `q` (length `nq()`).
    fn equilibrium(&self, name: &str, p: &Self::Params, q: &mut [f64]) -> Result<(), UnknownName>;
    /// The linearization ẋ ≈ A·(x − x*) + B·u at the named equilibrium
    /// (x* = [q*, 0], u = 0): A into `a` (`nx()`×`nx()`), B into `b`
    /// (`nx()`×`nu()`), both row-major.
    fn linearize(&self, name: &str, p: &Self::Params, a: &mut [f64], b: &mut [f64]) -> Result<(), UnknownName>;
}

/// The panic of a slice of the wrong length (out of line: the calls that
/// check lengths stay small and inlinable).
#[cold]
#[inline(never)]
fn wrong_length(what: &str, got: usize, want: usize) -> ! {
    panic!("`{what}` has length {got}, the model needs {want}")
}

/// `s` as an array of length N; panics with `what` and both lengths otherwise.
#[inline(always)]
pub(crate) fn array<'a, const N: usize>(s: &'a [f64], what: &str) -> &'a [f64; N] {
    match s.try_into() {
        Ok(a) => a,
        Err(_) => wrong_length(what, s.len(), N),
    }
}

/// Copies a scalar, vector or matrix result into a slice of the same size
/// (row-major); panics with `what` and both lengths otherwise.
#[inline(always)]
pub(crate) fn store(src: &[f64], dst: &mut [f64], what: &str) {
    if src.len() != dst.len() {
        wrong_length(what, dst.len(), src.len());
    }
    dst.copy_from_slice(src);
}

/// The coordinate samples of the domain check: a sweep of each coordinate
/// over its range (720 intervals for one coordinate, 120 each for up to
/// four, then 480/NQ rounded down to a multiple of 12, at least 24) with
/// the others at mid-range, then (for more than one coordinate) 300
/// pseudo-random points. The same points as the derivation's own check
/// (`lagrangen_derive::checks::coordinate_samples`), so that `validate`
/// agrees with it at the model file's values.
pub(crate) struct DomainSamples<const NQ: usize> {
    ranges: [[f64; 2]; NQ],
    k: usize,
    lcg: u64,
}

impl<const NQ: usize> DomainSamples<NQ> {
    pub(crate) fn new(ranges: [[f64; 2]; NQ]) -> Self {
        DomainSamples { ranges, k: 0, lcg: 0x5eed }
    }

    fn dense() -> usize {
        match NQ {
            1 => 720,
            0..=4 => 120,
            _ => {
                let d = 480 / NQ / 12 * 12;
                if d < 24 { 24 } else { d }
            }
        }
    }

    fn uniform(&mut self) -> f64 {
        self.lcg = self.lcg.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.lcg >> 11) as f64 / (1u64 << 53) as f64
    }
}

impl<const NQ: usize> Iterator for DomainSamples<NQ> {
    type Item = [f64; NQ];

    fn next(&mut self) -> Option<[f64; NQ]> {
        let dense = Self::dense();
        let sweep = NQ * (dense + 1);
        let random = if NQ == 1 { 0 } else { 300 };
        let k = self.k;
        if k >= sweep + random {
            return None;
        }
        self.k += 1;
        let mut q = [0.0; NQ];
        if k < sweep {
            let (c, s) = (k / (dense + 1), k % (dense + 1));
            for (i, qi) in q.iter_mut().enumerate() {
                let [lo, hi] = self.ranges[i];
                *qi = if i == c { lo + (hi - lo) * s as f64 / dense as f64 } else { (lo + hi) / 2.0 };
            }
        } else {
            for (qi, [lo, hi]) in q.iter_mut().zip(self.ranges) {
                *qi = lo + (hi - lo) * self.uniform();
            }
        }
        Some(q)
    }
}

/// True when the symmetric matrix `m` is positive definite, by a Cholesky
/// factorization (false for any NaN).
pub(crate) fn positive_definite<const N: usize>(m: &[[f64; N]; N]) -> bool {
    let mut l = [[0.0f64; N]; N];
    for j in 0..N {
        let d = m[j][j] - l[j][..j].iter().map(|v| v * v).sum::<f64>();
        if d.is_nan() || d <= 0.0 || d.is_infinite() {
            return false;
        }
        let d = math::sqrt(d);
        l[j][j] = d;
        for i in j + 1..N {
            let s = m[i][j] - l[i][..j].iter().zip(&l[j][..j]).map(|(a, b)| a * b).sum::<f64>();
            if !s.is_finite() {
                return false;
            }
            l[i][j] = s / d;
        }
    }
    true
}

/// The domain check of `Params::validate`: at every sample of
/// [`DomainSamples`], M(q) must be positive definite and f([q, 0.7…], 0)
/// finite.
pub(crate) fn check_domain<const NQ: usize, const NX: usize>(
    ranges: [[f64; 2]; NQ],
    coordinates: &'static [&'static str],
    mass_matrix: impl Fn(&[f64; NQ]) -> [[f64; NQ]; NQ],
    rhs: impl Fn(&[f64; NX]) -> [f64; NX],
) -> Result<(), ParamError<NQ>> {
    for q in DomainSamples::new(ranges) {
        if !positive_definite(&mass_matrix(&q)) {
            return Err(ParamError::Domain { problem: DomainProblem::MassMatrix, coordinates, q });
        }
        let mut x = [0.7; NX];
        x[..NQ].copy_from_slice(&q);
        if !rhs(&x).iter().all(|v| v.is_finite()) {
            return Err(ParamError::Domain { problem: DomainProblem::Equations, coordinates, q });
        }
    }
    Ok(())
}

/// The math functions the generated modules call: std's by default, libm's
/// with the `libm` feature (for `no_std`).
#[allow(dead_code)]
pub(crate) mod math {
    #[cfg(not(feature = "libm"))]
    mod imp {
        #[inline(always)]
        pub fn sqrt(x: f64) -> f64 { x.sqrt() }
        #[inline(always)]
        pub fn sin(x: f64) -> f64 { x.sin() }
        #[inline(always)]
        pub fn cos(x: f64) -> f64 { x.cos() }
        #[inline(always)]
        pub fn sin_cos(x: f64) -> (f64, f64) { x.sin_cos() }
        #[inline(always)]
        pub fn tan(x: f64) -> f64 { x.tan() }
        #[inline(always)]
        pub fn asin(x: f64) -> f64 { x.asin() }
        #[inline(always)]
        pub fn acos(x: f64) -> f64 { x.acos() }
        #[inline(always)]
        pub fn atan(x: f64) -> f64 { x.atan() }
        #[inline(always)]
        pub fn exp(x: f64) -> f64 { x.exp() }
        #[inline(always)]
        pub fn log(x: f64) -> f64 { x.ln() }
    }

    #[cfg(feature = "libm")]
    mod imp {
        #[inline(always)]
        pub fn sqrt(x: f64) -> f64 { libm::sqrt(x) }
        #[inline(always)]
        pub fn sin(x: f64) -> f64 { libm::sin(x) }
        #[inline(always)]
        pub fn cos(x: f64) -> f64 { libm::cos(x) }
        #[inline(always)]
        pub fn sin_cos(x: f64) -> (f64, f64) { libm::sincos(x) }
        #[inline(always)]
        pub fn tan(x: f64) -> f64 { libm::tan(x) }
        #[inline(always)]
        pub fn asin(x: f64) -> f64 { libm::asin(x) }
        #[inline(always)]
        pub fn acos(x: f64) -> f64 { libm::acos(x) }
        #[inline(always)]
        pub fn atan(x: f64) -> f64 { libm::atan(x) }
        #[inline(always)]
        pub fn exp(x: f64) -> f64 { libm::exp(x) }
        #[inline(always)]
        pub fn log(x: f64) -> f64 { libm::log(x) }
    }

    pub use imp::*;

    /// One joint of a kinematic tree, factored by the articulated-body
    /// algorithm at one configuration, for [`tree_solve_rows`]. Planar
    /// spatial vectors (angular, x, y) in the body's frame: world axes,
    /// origin at its centre of gravity.
    pub struct TreeJoint {
        /// The parent joint's index, or `usize::MAX` for the ground.
        pub parent: usize,
        /// The coordinate this joint adds to its parent's.
        pub own: usize,
        /// 1/a, for the joint variable σ = a·q_own + Σ (coupling) a_k·q_k.
        pub inv_a: f64,
        /// The motion subspace S (1/unit of σ).
        pub s: [f64; 3],
        /// U/D, with U = Iᴬ·S the articulated inertia times S and D = Sᵀ·U.
        pub ud: [f64; 3],
        /// 1/D.
        pub inv_d: f64,
        /// The origin of this joint's frame less the parent's, m.
        pub d: [f64; 2],
    }

    /// Solves M·Z = B in place (B becomes Z) for C right-hand sides at
    /// once, with M the mass matrix that `joints` factor (the
    /// articulated-body algorithm with no velocity and no gravity: M⁻¹·b is
    /// the acceleration that the generalized force b gives from rest).
    /// O(N) per right-hand side, against O(N²) for a Cholesky solve.
    /// `coupling` lists the joint variables' other terms: `(joint,
    /// coordinate, a_k)`. Row i of `b` holds entry i of every right-hand
    /// side, so the inner loops run across independent columns. Joints are
    /// in tree order, parents first. Uses about 4·N·C doubles of stack.
    #[allow(clippy::needless_range_loop)]
    pub fn tree_solve_rows<const N: usize, const C: usize>(joints: &[TreeJoint; N], coupling: &[(usize, usize, f64)], b: &mut [[f64; C]; N]) {
        // τ = A⁻ᵀ b, from the leaves (Aᵀ τ = b), into `u`.
        let mut u = [[0.0f64; C]; N];
        for j in (0..N).rev() {
            let own = joints[j].own;
            let mut t = b[own];
            for &(i, k, a) in coupling {
                if k == own {
                    for c in 0..C {
                        t[c] -= a * u[i][c];
                    }
                }
            }
            for c in 0..C {
                u[j][c] = t[c] * joints[j].inv_a;
            }
        }
        // Leaves to root: u = τ − Sᵀ p, p_parent += Xᵀ(p + U·u/D), with
        // Xᵀ(n, f) = (n + d_x f_y − d_y f_x, f).
        let mut p = [[[0.0f64; C]; 3]; N];
        for j in (0..N).rev() {
            let jt = &joints[j];
            let (lo, hi) = p.split_at_mut(j);
            let child = &hi[0];
            let uj = &mut u[j];
            for c in 0..C {
                uj[c] -= jt.s[0] * child[0][c] + jt.s[1] * child[1][c] + jt.s[2] * child[2][c];
            }
            if jt.parent != usize::MAX {
                let parent = &mut lo[jt.parent];
                let ([d0, d1], [w0, w1, w2]) = (jt.d, jt.ud);
                for c in 0..C {
                    let (f1, f2) = (child[1][c] + w1 * uj[c], child[2][c] + w2 * uj[c]);
                    parent[0][c] += child[0][c] + w0 * uj[c] + d0 * f2 - d1 * f1;
                    parent[1][c] += f1;
                    parent[2][c] += f2;
                }
            }
        }
        // Root to leaves: a' = X a_parent with X(ω, a) = (ω, a_x − ω d_y,
        // a_y + ω d_x), σ̈ = u/D − (U/D)ᵀ a', a = a' + S σ̈ (in `p`), and
        // q̈ = A⁻¹ σ̈ into `b`.
        for j in 0..N {
            let jt = &joints[j];
            let mut sdd = [0.0f64; C];
            let (lo, hi) = p.split_at_mut(j);
            let acc = &mut hi[0];
            let ([d0, d1], [w0, w1, w2], [s0, s1, s2]) = (jt.d, jt.ud, jt.s);
            if jt.parent != usize::MAX {
                let ap = &lo[jt.parent];
                for c in 0..C {
                    let (a0, a1, a2) = (ap[0][c], ap[1][c] - ap[0][c] * d1, ap[2][c] + ap[0][c] * d0);
                    let v = u[j][c] * jt.inv_d - (w0 * a0 + w1 * a1 + w2 * a2);
                    sdd[c] = v;
                    acc[0][c] = a0 + s0 * v;
                    acc[1][c] = a1 + s1 * v;
                    acc[2][c] = a2 + s2 * v;
                }
            } else {
                for c in 0..C {
                    let v = u[j][c] * jt.inv_d;
                    sdd[c] = v;
                    acc[0][c] = s0 * v;
                    acc[1][c] = s1 * v;
                    acc[2][c] = s2 * v;
                }
            }
            for &(i, k, a) in coupling {
                if i == j {
                    for c in 0..C {
                        sdd[c] -= a * b[k][c];
                    }
                }
            }
            for c in 0..C {
                b[jt.own][c] = sdd[c] * jt.inv_a;
            }
        }
    }

    /// Solves L·Lᵀ·Z = B in place (B becomes Z) for C right-hand sides at
    /// once, with L the lower Cholesky factor of a symmetric positive
    /// definite matrix (row-major; its diagonal and upper part unused) and
    /// `inv` the reciprocals 1 / L_ii of its diagonal, by which every step
    /// multiplies; row i of `b` holds entry i of every right-hand side, so
    /// the inner loops run across independent columns.
    #[allow(clippy::needless_range_loop)]
    pub fn cholesky_solve_rows<const N: usize, const C: usize>(l: &[[f64; N]; N], inv: &[f64; N], b: &mut [[f64; C]; N]) {
        for i in 0..N {
            let (done, rest) = b.split_at_mut(i);
            let bi = &mut rest[0];
            for k in 0..i {
                let lik = l[i][k];
                for c in 0..C {
                    bi[c] -= lik * done[k][c];
                }
            }
            for c in 0..C {
                bi[c] *= inv[i];
            }
        }
        for i in (0..N).rev() {
            let (upto, after) = b.split_at_mut(i + 1);
            let bi = &mut upto[i];
            for k in i + 1..N {
                let lki = l[k][i];
                for c in 0..C {
                    bi[c] -= lki * after[k - i - 1][c];
                }
            }
            for c in 0..C {
                bi[c] *= inv[i];
            }
        }
    }
}
