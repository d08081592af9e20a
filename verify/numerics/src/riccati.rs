//! Continuous-time algebraic Riccati equation (CARE) and LQR gains.
//!
//! For the linear plant `ẋ = A x + B u` (`x ∈ ℝⁿ`, `u ∈ ℝᵐ`) and the cost
//!
//! ```text
//! J = ∫₀^∞ ( xᵀ Q x + uᵀ R u ) dt,      Q = Qᵀ ⪰ 0,  R = Rᵀ ≻ 0,
//! ```
//!
//! the optimal state feedback is `u = −K x` with `K = R⁻¹ Bᵀ P`, where `P = Pᵀ ⪰ 0` is
//! the *stabilizing* solution of
//!
//! ```text
//! Aᵀ P + P A − P B R⁻¹ Bᵀ P + Q = 0,
//! ```
//!
//! i.e. the unique solution for which `A − B K` is Hurwitz (all eigenvalues in the open
//! left half plane). It exists iff `(A, B)` is stabilizable and the Hamiltonian matrix
//! `H = [[A, −B R⁻¹ Bᵀ], [−Q, −Aᵀ]]` has no eigenvalues on the imaginary axis (e.g. when
//! `(Q^{1/2}, A)` is detectable). The minimum cost is `J* = x₀ᵀ P x₀`.
//!
//! # Units
//!
//! With the cost `J` in `[J]`, the state in `[x]`, the input in `[u]` and time in s:
//! `A` is in 1/s, `B` in `[x]/([u]·s)`, `Q` in `[J]/([x]²·s)`, `R` in `[J]/([u]²·s)`,
//! `P` in `[J]/[x]²`, `K` in `[u]/[x]` and the closed-loop poles in rad/s (1/s).
//!
//! # Method
//!
//! 1. Input checks: dimensions, finiteness, symmetry of `Q` and `R`, `R ≻ 0`
//!    (Cholesky), `Q ⪰ 0` (symmetric eigenvalues), and stabilizability of `(A, B)` by
//!    the PBH test: `rank [A − λI, B] = n` (complex SVD) for every eigenvalue `λ` of `A`
//!    with `Re λ ≥ 0`.
//! 2. Initial solution from the matrix sign function of `H` (Newton iteration with
//!    determinant scaling, Gardiner–Laub/Byers): with `W = sign(H)`, the stable
//!    invariant subspace `span [I; P]` is the null space of `W + I`, so
//!    `[W₁₂; W₂₂ + I] P = −[W₁₁ + I; W₂₁]` (least squares, SVD). If that fails or does
//!    not give a stabilizing gain, a stabilizing start is taken from `K₀ = 0` (if `A` is
//!    Hurwitz) or from Bass' shifted-Lyapunov gain `K₀ = 2 Bᵀ Z⁻¹`,
//!    `(A + βI) Z + Z (A + βI)ᵀ = 2 B Bᵀ`, `β > max Re λ(A)`.
//! 3. Newton–Kleinman refinement: `(A − B Kₖ)ᵀ Pₖ + Pₖ (A − B Kₖ) = −(Q + Kₖᵀ R Kₖ)`,
//!    `Kₖ₊₁ = R⁻¹ Bᵀ Pₖ`, which converges quadratically from any stabilizing gain. The
//!    Lyapunov equations are solved through the Kronecker form (`n² × n²` LU), which is
//!    meant for the small `n` of planar mechanisms (cost `O(n⁶)`; fine up to n ≈ 30).
//! 4. The answer is checked: `P` symmetric positive semidefinite, `A − B K` Hurwitz,
//!    relative residual ≤ 1e-8 (typically ~1e-15).
//!
//! No maintained Rust crate solving the CARE for general `n, m` on nalgebra 0.35 was
//! used; this module only depends on nalgebra's LU, Cholesky, SVD and Schur.

use std::fmt;

use nalgebra::{Complex, DMatrix, Schur, SymmetricEigen};

/// Result of [`care`]: the stabilizing Riccati solution and the LQR gain.
#[derive(Debug, Clone, PartialEq)]
pub struct Lqr {
    /// Stabilizing solution `P = Pᵀ ⪰ 0` (n × n), in `[J]/[x]²`.
    pub p: DMatrix<f64>,
    /// Optimal gain `K = R⁻¹ Bᵀ P` (m × n), control law `u = −K x`, in `[u]/[x]`.
    pub k: DMatrix<f64>,
    /// Eigenvalues of `A − B K` [1/s], sorted by real part, then imaginary part.
    pub closed_loop_poles: Vec<Complex<f64>>,
    /// `‖AᵀP + PA − PBR⁻¹BᵀP + Q‖_F / (‖AᵀP‖_F + ‖PA‖_F + ‖PBR⁻¹BᵀP‖_F + ‖Q‖_F)`.
    pub relative_residual: f64,
}

/// Why [`care`] could not return a (verified) stabilizing solution.
#[derive(Debug, Clone, PartialEq)]
pub enum RiccatiError {
    /// Matrix shapes do not fit `A: n×n, B: n×m, Q: n×n, R: m×m` with `n, m ≥ 1`.
    DimensionMismatch(String),
    /// A matrix contains NaN or ±∞ (the name of the matrix is given).
    NonFiniteInput(&'static str),
    /// `Q` or `R` is not symmetric (relative asymmetry above 1e-10).
    NotSymmetric(&'static str),
    /// `R` is not (numerically) positive definite: Cholesky failed.
    RNotPositiveDefinite,
    /// `Q` has a negative eigenvalue below `−1e-12·‖Q‖`.
    QNotPositiveSemidefinite {
        /// Smallest eigenvalue of `Q`.
        min_eigenvalue: f64,
    },
    /// `(A, B)` is not stabilizable: the mode with this eigenvalue (`Re ≥ 0`) is
    /// uncontrollable by the PBH test.
    Unstabilizable {
        /// The offending eigenvalue of `A` [1/s].
        eigenvalue: Complex<f64>,
    },
    /// No stabilizing solution was found although `(A, B)` passed the
    /// stabilizability test (typically: the Hamiltonian has eigenvalues on the
    /// imaginary axis because `(Q, A)` has unobservable modes there).
    NoStabilizingSolution(String),
    /// Newton–Kleinman stopped without reaching the residual / symmetry /
    /// stability checks.
    NotConverged {
        /// Newton–Kleinman iterations performed.
        iterations: usize,
        /// Best relative residual reached.
        relative_residual: f64,
    },
}

impl fmt::Display for RiccatiError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::DimensionMismatch(s) => write!(f, "CARE: dimension mismatch: {s}"),
            Self::NonFiniteInput(which) => write!(f, "CARE: matrix {which} has non-finite entries"),
            Self::NotSymmetric(which) => write!(f, "CARE: matrix {which} is not symmetric"),
            Self::RNotPositiveDefinite => write!(f, "CARE: R is not positive definite"),
            Self::QNotPositiveSemidefinite { min_eigenvalue } => write!(
                f,
                "CARE: Q is not positive semidefinite (smallest eigenvalue {min_eigenvalue:e})"
            ),
            Self::Unstabilizable { eigenvalue } => write!(
                f,
                "CARE: (A, B) is not stabilizable: mode λ = {} {:+}i is uncontrollable",
                eigenvalue.re, eigenvalue.im
            ),
            Self::NoStabilizingSolution(s) => write!(f, "CARE: no stabilizing solution: {s}"),
            Self::NotConverged {
                iterations,
                relative_residual,
            } => write!(
                f,
                "CARE: Newton–Kleinman did not converge after {iterations} iterations \
                 (best relative residual {relative_residual:e})"
            ),
        }
    }
}

impl std::error::Error for RiccatiError {}

/// Relative residual above which a solution is rejected.
const ACCEPT_RESIDUAL: f64 = 1e-8;
/// Maximum number of Newton–Kleinman iterations.
const MAX_NEWTON: usize = 60;

/// Solves the CARE `AᵀP + PA − PBR⁻¹BᵀP + Q = 0` for the stabilizing `P` and returns
/// the LQR gain `K = R⁻¹BᵀP`, the closed-loop poles `eig(A − BK)` and the relative
/// residual (see the [module documentation](self) for the method and units).
///
/// Shapes: `a` n×n, `b` n×m, `q` n×n symmetric PSD, `r` m×m symmetric PD.
///
/// # Errors
/// See [`RiccatiError`]: bad shapes, non-finite entries, asymmetric `Q`/`R`, `R` not
/// positive definite, `Q` not PSD, `(A, B)` not stabilizable, no stabilizing solution,
/// or failure of the final checks. Never panics on bad input.
pub fn care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<Lqr, RiccatiError> {
    let n = a.nrows();
    let m = b.ncols();
    check_dims(a, b, q, r)?;
    for (mat, name) in [(a, "A"), (b, "B"), (q, "Q"), (r, "R")] {
        if mat.iter().any(|v| !v.is_finite()) {
            return Err(RiccatiError::NonFiniteInput(name));
        }
    }
    let q = symmetrized(q, "Q")?;
    let r = symmetrized(r, "R")?;

    let r_chol = r
        .clone()
        .cholesky()
        .ok_or(RiccatiError::RNotPositiveDefinite)?;
    let qn = q.norm();
    if qn > 0.0 {
        let min_eig = SymmetricEigen::new(q.clone())
            .eigenvalues
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        if min_eig < -1e-12 * qn {
            return Err(RiccatiError::QNotPositiveSemidefinite {
                min_eigenvalue: min_eig,
            });
        }
    }

    let eig_a = eigenvalues(a).ok_or_else(|| {
        RiccatiError::NoStabilizingSolution("eigenvalues of A did not converge".into())
    })?;
    check_stabilizable(a, b, &eig_a)?;

    // G = B R⁻¹ Bᵀ (symmetric PSD) and R⁻¹Bᵀ.
    let rinv_bt = r_chol.solve(&b.transpose());
    let g = symmetric_part(&(b * &rinv_bt));

    // --- stabilizing start ------------------------------------------------------
    let mut starts: Vec<DMatrix<f64>> = Vec::new();
    if let Some(p0) = sign_function_solution(a, &g, &q) {
        let k0 = &rinv_bt * &p0;
        if is_hurwitz(&(a - b * &k0)) {
            starts.push(k0);
        }
    }
    let a_hurwitz = eig_a.iter().all(|l| l.re < 0.0);
    if a_hurwitz {
        starts.push(DMatrix::zeros(m, n));
    }
    if let Some(k0) = bass_gain(a, b, &eig_a)
        && is_hurwitz(&(a - b * &k0))
    {
        starts.push(k0);
    }
    if starts.is_empty() {
        return Err(RiccatiError::NoStabilizingSolution(
            "no stabilizing initial gain could be constructed (matrix sign function of the \
             Hamiltonian and Bass' method failed)"
                .into(),
        ));
    }

    // --- Newton–Kleinman from each start until one passes the checks ------------
    let mut best_failure: Option<RiccatiError> = None;
    for k0 in starts {
        match newton_kleinman(a, b, &q, &r, &rinv_bt, k0) {
            Ok(lqr) => return Ok(lqr),
            Err(e) => {
                if best_failure.is_none() {
                    best_failure = Some(e);
                }
            }
        }
    }
    Err(best_failure.expect("at least one start was tried"))
}

/// Controllability matrix `[B, AB, A²B, …, Aⁿ⁻¹B]` (n × n·m).
///
/// # Panics
/// If `a` is not square or `b` does not have `a.nrows()` rows.
pub fn controllability_matrix(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a.nrows();
    assert_eq!(a.ncols(), n, "controllability_matrix: A must be square");
    assert_eq!(
        b.nrows(),
        n,
        "controllability_matrix: B must have as many rows as A"
    );
    let m = b.ncols();
    let mut c = DMatrix::zeros(n, n * m);
    let mut blk = b.clone();
    for i in 0..n {
        c.view_mut((0, i * m), (n, m)).copy_from(&blk);
        blk = a * &blk;
    }
    c
}

/// Numerical rank of the controllability matrix by SVD: the number of singular values
/// `σᵢ > tol · σ_max`. `tol` is *relative*; a non-positive `tol` selects the default
/// `max(n, n·m) · ε`. The pair `(A, B)` is controllable iff the rank is `n`.
///
/// # Panics
/// As [`controllability_matrix`].
pub fn controllability_rank(a: &DMatrix<f64>, b: &DMatrix<f64>, tol: f64) -> usize {
    let c = controllability_matrix(a, b);
    let sv = c.singular_values();
    let smax = sv.iter().copied().fold(0.0, f64::max);
    if smax == 0.0 || !smax.is_finite() {
        return 0;
    }
    let tol = if tol > 0.0 {
        tol
    } else {
        (c.nrows().max(c.ncols()) as f64) * f64::EPSILON
    };
    sv.iter().filter(|&&s| s > tol * smax).count()
}

/// `‖AᵀP + PA − PBR⁻¹BᵀP + Q‖_F / (‖AᵀP‖_F + ‖PA‖_F + ‖PBR⁻¹BᵀP‖_F + ‖Q‖_F)` for a
/// candidate `P` (0 if every term vanishes).
///
/// # Panics
/// If the shapes do not fit or `R` is singular.
pub fn care_relative_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> f64 {
    let rinv_bt = r
        .clone()
        .lu()
        .solve(&b.transpose())
        .expect("care_relative_residual: R is singular");
    relative_residual(a, b, &rinv_bt, q, p)
}

// ----------------------------------------------------------------------------------

fn check_dims(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<(), RiccatiError> {
    let n = a.nrows();
    let m = b.ncols();
    let mismatch = |s: String| Err(RiccatiError::DimensionMismatch(s));
    if n == 0 || a.ncols() != n {
        return mismatch(format!(
            "A must be square and non-empty, got {}×{}",
            a.nrows(),
            a.ncols()
        ));
    }
    if b.nrows() != n || m == 0 {
        return mismatch(format!(
            "B must be {n}×m with m ≥ 1, got {}×{}",
            b.nrows(),
            b.ncols()
        ));
    }
    if q.nrows() != n || q.ncols() != n {
        return mismatch(format!(
            "Q must be {n}×{n}, got {}×{}",
            q.nrows(),
            q.ncols()
        ));
    }
    if r.nrows() != m || r.ncols() != m {
        return mismatch(format!(
            "R must be {m}×{m}, got {}×{}",
            r.nrows(),
            r.ncols()
        ));
    }
    Ok(())
}

fn symmetric_part(x: &DMatrix<f64>) -> DMatrix<f64> {
    (x + x.transpose()) * 0.5
}

fn symmetrized(x: &DMatrix<f64>, name: &'static str) -> Result<DMatrix<f64>, RiccatiError> {
    let asym = (x - x.transpose()).norm();
    if asym > 1e-10 * x.norm() {
        return Err(RiccatiError::NotSymmetric(name));
    }
    Ok(symmetric_part(x))
}

/// Eigenvalues via a real Schur form with a bounded number of iterations.
fn eigenvalues(x: &DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    let n = x.nrows();
    let schur = Schur::try_new(x.clone(), f64::EPSILON, 1000 * n.max(1))?;
    let mut ev: Vec<Complex<f64>> = schur.complex_eigenvalues().iter().copied().collect();
    if ev.iter().any(|l| !l.re.is_finite() || !l.im.is_finite()) {
        return None;
    }
    ev.sort_by(|p, q| p.re.total_cmp(&q.re).then(p.im.total_cmp(&q.im)));
    Some(ev)
}

fn is_hurwitz(x: &DMatrix<f64>) -> bool {
    eigenvalues(x).is_some_and(|ev| ev.iter().all(|l| l.re < 0.0))
}

/// PBH test for every eigenvalue of `A` with `Re λ ≥ −δ`.
fn check_stabilizable(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    eig_a: &[Complex<f64>],
) -> Result<(), RiccatiError> {
    let n = a.nrows();
    let m = b.ncols();
    let scale = a.norm().max(b.norm()).max(f64::MIN_POSITIVE);
    for &lam in eig_a {
        if lam.re < -1e-10 * scale {
            continue;
        }
        let mut pbh = DMatrix::<Complex<f64>>::zeros(n, n + m);
        for i in 0..n {
            for j in 0..n {
                pbh[(i, j)] = Complex::new(a[(i, j)], 0.0);
            }
            pbh[(i, i)] -= lam;
            for j in 0..m {
                pbh[(i, n + j)] = Complex::new(b[(i, j)], 0.0);
            }
        }
        let sv = pbh.singular_values();
        let smin = sv.iter().copied().fold(f64::INFINITY, f64::min);
        if smin <= 1e-9 * scale {
            return Err(RiccatiError::Unstabilizable { eigenvalue: lam });
        }
    }
    Ok(())
}

/// Stabilizing solution estimate from the matrix sign function of the Hamiltonian.
fn sign_function_solution(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let n2 = 2 * n;
    let mut z = DMatrix::<f64>::zeros(n2, n2);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, n), (n, n)).copy_from(&(-g));
    z.view_mut((n, 0), (n, n)).copy_from(&(-q));
    z.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));

    let mut scaling = true;
    let mut converged = false;
    for _ in 0..100 {
        let lu = z.clone().lu();
        let u = lu.u();
        let mut log_det = 0.0;
        for i in 0..n2 {
            let d = u[(i, i)].abs();
            if d == 0.0 || !d.is_finite() {
                return None;
            }
            log_det += d.ln();
        }
        let zinv = lu.try_inverse()?;
        let c = if scaling {
            (-log_det / n2 as f64).exp()
        } else {
            1.0
        };
        let znew = (&z * c + zinv / c) * 0.5;
        if znew.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let change = (&znew - &z).norm();
        let size = znew.norm();
        z = znew;
        if change <= 1e-2 * size {
            scaling = false;
        }
        if change <= 1e-13 * size {
            converged = true;
            break;
        }
    }
    if !converged {
        return None;
    }
    // [W12; W22 + I] P = −[W11 + I; W21]
    let mut lhs = DMatrix::<f64>::zeros(n2, n);
    lhs.view_mut((0, 0), (n, n))
        .copy_from(&z.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n))
        .copy_from(&(z.view((n, n), (n, n)) + DMatrix::<f64>::identity(n, n)));
    let mut rhs = DMatrix::<f64>::zeros(n2, n);
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(-(z.view((0, 0), (n, n)) + DMatrix::<f64>::identity(n, n))));
    rhs.view_mut((n, 0), (n, n))
        .copy_from(&(-z.view((n, 0), (n, n))));
    let svd = lhs.svd(true, true);
    let p = svd.solve(&rhs, 1e-14 * svd.singular_values.max()).ok()?;
    if p.iter().any(|v| !v.is_finite()) {
        return None;
    }
    Some(symmetric_part(&p))
}

/// Bass' stabilizing gain: `(A + βI) Z + Z (A + βI)ᵀ = 2 B Bᵀ`, `K₀ = 2 Bᵀ Z⁻¹`
/// (requires `(A, B)` controllable so that `Z ≻ 0`).
fn bass_gain(a: &DMatrix<f64>, b: &DMatrix<f64>, eig_a: &[Complex<f64>]) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let max_re = eig_a.iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max);
    let beta = max_re.max(0.0) + 0.1 * a.norm().max(1.0);
    let f = a + DMatrix::<f64>::identity(n, n) * beta;
    // F Z + Z Fᵀ = 2 B Bᵀ  ⇔  (−F) Z + Z (−F)ᵀ = −2 B Bᵀ, i.e. lyap with Ac = −Fᵀ.
    let z = lyapunov(&(-f.transpose()), &(b * b.transpose() * 2.0))?;
    let zinv = z.lu().try_inverse()?;
    let k = b.transpose() * zinv * 2.0;
    k.iter().all(|v| v.is_finite()).then_some(k)
}

/// Solves `Acᵀ X + X Ac = −M` for `X` (Kronecker form, LU), symmetrizing the result.
fn lyapunov(ac: &DMatrix<f64>, m: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = ac.nrows();
    let nn = n * n;
    // Column-major vec: vec(Acᵀ X) = (I ⊗ Acᵀ) vec X,  vec(X Ac) = (Acᵀ ⊗ I) vec X.
    let mut big = DMatrix::<f64>::zeros(nn, nn);
    for j in 0..n {
        for i in 0..n {
            let row = i + j * n;
            // (I ⊗ Acᵀ): X(k, j) with coefficient Acᵀ(i, k) = Ac(k, i)
            for k in 0..n {
                big[(row, k + j * n)] += ac[(k, i)];
            }
            // (Acᵀ ⊗ I): X(i, l) with coefficient Ac(l, j)
            for l in 0..n {
                big[(row, i + l * n)] += ac[(l, j)];
            }
        }
    }
    let rhs = nalgebra::DVector::from_iterator(nn, m.iter().map(|v| -v));
    let sol = big.lu().solve(&rhs)?;
    let x = DMatrix::from_column_slice(n, n, sol.as_slice());
    x.iter().all(|v| v.is_finite()).then(|| symmetric_part(&x))
}

/// The relative residual of the CARE at `P`, with `PBR⁻¹BᵀP` formed as
/// `(PB)·(R⁻¹BᵀP)`. Formed as `P·G·P` with `G = BR⁻¹Bᵀ` explicit, the
/// rounding of G is magnified by ‖P‖²: with ‖P‖ ≈ 6e7 and P's large part
/// in G's null space (a random 8-state, 1-input system), that form gave
/// 1.8e-9 for a P whose residual is 1.5e-12.
fn relative_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    rinv_bt: &DMatrix<f64>,
    q: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> f64 {
    let atp = a.transpose() * p;
    let pa = p * a;
    let pgp = (p * b) * (rinv_bt * p);
    let res = &atp + &pa - &pgp + q;
    let denom = atp.norm() + pa.norm() + pgp.norm() + q.norm();
    if denom == 0.0 {
        0.0
    } else {
        res.norm() / denom
    }
}

fn newton_kleinman(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    rinv_bt: &DMatrix<f64>,
    k0: DMatrix<f64>,
) -> Result<Lqr, RiccatiError> {
    let mut k = k0;
    let mut best: Option<(f64, DMatrix<f64>)> = None;
    let mut iterations = 0;
    let mut stagnant = 0;
    for it in 1..=MAX_NEWTON {
        iterations = it;
        let ac = a - b * &k;
        let rhs = q + k.transpose() * r * &k;
        let Some(p) = lyapunov(&ac, &rhs) else {
            break;
        };
        let res = relative_residual(a, b, rinv_bt, q, &p);
        let k_new = rinv_bt * &p;
        let dk = (&k_new - &k).norm() / k_new.norm().max(f64::MIN_POSITIVE);
        let improved = best.as_ref().is_none_or(|(r0, _)| res < *r0);
        if improved {
            best = Some((res, p));
            stagnant = 0;
        } else {
            stagnant += 1;
        }
        k = k_new;
        // Quadratic convergence: stop once the gain no longer changes, or the
        // residual has reached round-off and stopped improving.
        if dk <= 1e-14 || (res <= 1e-14 && stagnant >= 1) || stagnant >= 3 {
            break;
        }
    }
    let Some((res, p)) = best else {
        return Err(RiccatiError::NotConverged {
            iterations,
            relative_residual: f64::INFINITY,
        });
    };
    if res > ACCEPT_RESIDUAL {
        return Err(RiccatiError::NotConverged {
            iterations,
            relative_residual: res,
        });
    }
    let k = rinv_bt * &p;
    let ac = a - b * &k;
    let poles = eigenvalues(&ac).ok_or(RiccatiError::NotConverged {
        iterations,
        relative_residual: res,
    })?;
    // Strict stability with a tiny relative margin: when no stabilizing solution
    // exists (Hamiltonian eigenvalues on the imaginary axis) Newton–Kleinman creeps
    // linearly towards a marginally stable limit whose poles approach the axis.
    let margin = 1e-10 * ac.norm().max(f64::MIN_POSITIVE);
    if poles.iter().any(|l| l.re >= -margin) {
        return Err(RiccatiError::NoStabilizingSolution(format!(
            "A − BK is not Hurwitz with margin (rightmost pole {} {:+}i); the Hamiltonian \
             probably has eigenvalues on the imaginary axis",
            poles.last().map_or(f64::NAN, |l| l.re),
            poles.last().map_or(f64::NAN, |l| l.im)
        )));
    }
    let pn = p.norm();
    let min_eig_p = SymmetricEigen::new(p.clone())
        .eigenvalues
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    if min_eig_p < -1e-9 * pn.max(f64::MIN_POSITIVE) {
        return Err(RiccatiError::NoStabilizingSolution(format!(
            "the converged solution is not positive semidefinite (smallest eigenvalue {min_eig_p:e})"
        )));
    }
    Ok(Lqr {
        p,
        k,
        closed_loop_poles: poles,
        relative_residual: res,
    })
}
