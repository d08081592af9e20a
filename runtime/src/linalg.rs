//! The solves with the mass matrix that generated models of six and more
//! coordinates run in loops (smaller ones are unrolled into straight-line
//! code): with a Cholesky factor, and with the articulated-body
//! factorization of a kinematic tree. Fixed sizes, no allocation.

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

/// Solves L·Lᵀ·z = b in place (b becomes z) for one right-hand side of any
/// size n, with L the lower Cholesky factor of a symmetric positive
/// definite matrix (row-major n×n; its upper triangle unused), as
/// [`crate::domain::positive_definite`] leaves it.
///
/// # Panics
/// When `l` has fewer than n² entries or `b` fewer than n.
pub fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64]) {
    assert!(l.len() >= n * n && b.len() >= n, "cholesky_solve needs n² entries in l and n in b");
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solve_by_hand() {
        // M = [[4, 2], [2, 5]] = L·Lᵀ, L = [[2, 0], [1, 2]]; M·[1, 2] = [8, 12].
        let mut b = [8.0, 12.0];
        cholesky_solve(&[2.0, 0.0, 1.0, 2.0], 2, &mut b);
        assert_eq!(b, [1.0, 2.0]);
        // The looped form, two right-hand sides by rows: [1, 2] and [0, 1]
        // (M·[0, 1] = [2, 5]).
        let mut rows = [[8.0, 2.0], [12.0, 5.0]];
        cholesky_solve_rows(&[[2.0, 0.0], [1.0, 2.0]], &[0.5, 0.5], &mut rows);
        assert_eq!(rows, [[1.0, 0.0], [2.0, 1.0]]);
    }
}
