//! The recursive form of q̈: the articulated-body algorithm (Featherstone)
//! specialized to a mechanism's kinematic tree ([`KinematicTree`]) and
//! lowered into the same DAG as the mass-matrix form, O(N) operations
//! instead of the O(N³) of M(q) and its Cholesky factor.
//!
//! Planar spatial vectors are written in the world frame at the world
//! origin: a motion (twist or spatial acceleration) is (ω, v_x, v_y), the
//! angular rate (rad/s) and the velocity of the body-fixed point at the
//! origin (m/s); a force is (n, f_x, f_y), the moment about the origin
//! (N·m) and the force (N). For body b with centre of gravity r_b, joint
//! variable σ_b and relative velocity per unit σ̇_b [`Joint::axis`] = a_b:
//!
//! ```text
//! S_b  = (ω_rel, a_x + ω_rel r_y, a_y − ω_rel r_x)      motion subspace, ω_rel = 1 (revolute) or 0 (prismatic)
//! V_b  = V_P + S_b σ̇_b,  c_b = V_b ×ₘ S_b σ̇_b           velocity and velocity-product acceleration
//! I_b  = [[J + m|r|², −m r_y, m r_x], [−m r_y, m, 0], [m r_x, 0, m]]
//! p_b  = V_b ×* I_b V_b                                   bias force
//! leaves to root:  U = Iᴬ S, D = Sᵀ U, u = τ − Sᵀ pᴬ,
//!                  Iᴬ_P += Iᴬ − U Uᵀ/D,  pᴬ_P += pᴬ + (Iᴬ − U Uᵀ/D) c + U u/D
//! root to leaves:  a' = a_P + c,  σ̈ = (u − Uᵀ a')/D,  a_b = a' + S σ̈
//! ```
//!
//! with the ground's acceleration a_0 = (0, −g d) for gravity g along the
//! unit vector d (gravity as a fictitious acceleration of the ground). The
//! joint forces are τ = A⁻ᵀ F for the applied generalized forces F
//! ([`KinematicTree::applied`]), and q̈ = A⁻¹ σ̈, both by substitution along
//! the tree (A is triangular in tree order).

use lagrangen_derive::{Derivation, JointKind, KinematicTree};

use crate::dag::{Dag, Id};

type Motion = [Id; 3];
type Inertia = [[Id; 3]; 3];

/// Small helpers over the DAG for 3-vectors and symmetric 3×3 matrices.
struct Ops<'a> {
    dag: &'a mut Dag,
}

impl Ops<'_> {
    fn c(&mut self, v: f64) -> Id {
        self.dag.constant(v)
    }
    fn add(&mut self, a: Id, b: Id) -> Id {
        self.dag.add(vec![a, b])
    }
    fn sub(&mut self, a: Id, b: Id) -> Id {
        self.dag.sub(a, b)
    }
    fn mul(&mut self, a: Id, b: Id) -> Id {
        self.dag.mul(vec![a, b])
    }
    fn vadd(&mut self, a: Motion, b: Motion) -> Motion {
        [self.add(a[0], b[0]), self.add(a[1], b[1]), self.add(a[2], b[2])]
    }
    fn scale(&mut self, a: Motion, s: Id) -> Motion {
        [self.mul(a[0], s), self.mul(a[1], s), self.mul(a[2], s)]
    }
    fn dot(&mut self, a: Motion, b: Motion) -> Id {
        let t = [self.mul(a[0], b[0]), self.mul(a[1], b[1]), self.mul(a[2], b[2])];
        self.dag.add(t.to_vec())
    }
    /// Motion × motion: (0, −a_ω b_y + b_ω a_y, a_ω b_x − b_ω a_x).
    fn cross_m(&mut self, a: Motion, b: Motion) -> Motion {
        let (x1, x2) = (self.mul(a[0], b[2]), self.mul(b[0], a[2]));
        let (y1, y2) = (self.mul(a[0], b[1]), self.mul(b[0], a[1]));
        [self.c(0.0), self.sub(x2, x1), self.sub(y1, y2)]
    }
    /// Motion ×* force: (v_x f_y − v_y f_x, −ω f_y, ω f_x).
    fn cross_f(&mut self, v: Motion, f: Motion) -> Motion {
        let (a, b) = (self.mul(v[1], f[2]), self.mul(v[2], f[1]));
        let m = self.mul(v[0], f[2]);
        [self.sub(a, b), self.dag.neg(m), self.mul(v[0], f[1])]
    }
    fn mat_vec(&mut self, m: &Inertia, v: Motion) -> Motion {
        [0, 1, 2].map(|i| self.dot(m[i], v))
    }
    fn mat_add(&mut self, a: &Inertia, b: &Inertia) -> Inertia {
        let mut out = *a;
        for i in 0..3 {
            for j in i..3 {
                out[i][j] = self.add(a[i][j], b[i][j]);
                out[j][i] = out[i][j];
            }
        }
        out
    }
}

/// The articulated-body algorithm for `tree`, lowered into `dag`: q̈ as
/// node ids, in the model's coordinate order. The variables are the
/// coordinate, velocity, input and parameter names, as in [`Dag::lower`].
pub fn lower_recursive(d: &Derivation, tree: &KinematicTree, dag: &mut Dag) -> Vec<Id> {
    let n = d.nq();
    let joints = &tree.joints;
    let qd: Vec<Id> = d.qd.iter().map(|s| dag.var(s)).collect();
    let applied: Vec<Id> = tree.applied.iter().map(|f| dag.lower(f)).collect();
    let gravity = d.model.gravity.as_ref().map(|(g, dir)| (dag.var(g), *dir));
    let mut o = Ops { dag };
    let zero = o.c(0.0);
    let rational = |o: &mut Ops<'_>, r: lagrangen_derive::Rational| o.c(r.to_f64());

    // Joint forces τ = A⁻ᵀ F, from the leaves: Aᵀ τ = F row by row.
    let mut tau: Vec<Id> = vec![zero; n];
    for j in (0..n).rev() {
        let own = joints[j].own;
        let mut acc = applied[own];
        for i in j + 1..n {
            if let Some((_, a)) = joints[i].row.iter().find(|(k, _)| *k == own) {
                let a = rational(&mut o, *a);
                let t = o.mul(a, tau[i]);
                acc = o.sub(acc, t);
            }
        }
        let a_own = joints[j].row.iter().find(|(k, _)| *k == own).expect("own coordinate in row").1;
        let inv = rational(&mut o, lagrangen_derive::Rational::new(a_own.den, a_own.num));
        tau[j] = o.mul(acc, inv);
    }

    // Root to leaves: positions, motion subspaces, velocities, bias terms.
    let mut pos: Vec<[Id; 2]> = Vec::with_capacity(n);
    let mut s: Vec<Motion> = Vec::with_capacity(n);
    let mut vel: Vec<Motion> = Vec::with_capacity(n);
    let mut c: Vec<Motion> = Vec::with_capacity(n);
    let mut ia: Vec<Inertia> = Vec::with_capacity(n);
    let mut pa: Vec<Motion> = Vec::with_capacity(n);
    for jt in joints {
        let off = [o.dag.lower(&jt.offset[0]), o.dag.lower(&jt.offset[1])];
        let r = match jt.parent {
            Some(p) => [o.add(pos[p][0], off[0]), o.add(pos[p][1], off[1])],
            None => off,
        };
        let axis = [o.dag.lower(&jt.axis[0]), o.dag.lower(&jt.axis[1])];
        let sj = match jt.kind {
            JointKind::Revolute => [o.c(1.0), o.add(axis[0], r[1]), o.sub(axis[1], r[0])],
            JointKind::Prismatic => [zero, axis[0], axis[1]],
        };
        let terms: Vec<Id> = jt
            .row
            .iter()
            .map(|(k, a)| {
                let a = rational(&mut o, *a);
                o.mul(a, qd[*k])
            })
            .collect();
        let sigma_dot = o.dag.add(terms);
        let rel = o.scale(sj, sigma_dot);
        let v = match jt.parent {
            Some(p) => o.vadd(vel[p], rel),
            None => rel,
        };
        // A root's velocity is its joint's: c = V ×ₘ V = 0.
        let cj = match jt.parent {
            Some(_) => o.cross_m(v, rel),
            None => [zero; 3],
        };
        let m = o.dag.lower(&jt.mass);
        let jz = o.dag.lower(&jt.inertia);
        let (mx, my) = (o.mul(m, r[0]), o.mul(m, r[1]));
        let rr = o.dot([r[0], r[1], zero], [r[0], r[1], zero]);
        let mrr = o.mul(m, rr);
        let i00 = o.add(jz, mrr);
        let nmy = o.dag.neg(my);
        let inertia = [[i00, nmy, mx], [nmy, m, zero], [mx, zero, m]];
        let h = o.mat_vec(&inertia, v);
        let p = o.cross_f(v, h);
        pos.push(r);
        s.push(sj);
        vel.push(v);
        c.push(cj);
        ia.push(inertia);
        pa.push(p);
    }

    // Leaves to root: articulated inertias and bias forces.
    let mut uu: Vec<Motion> = vec![[zero; 3]; n];
    let mut dd: Vec<Id> = vec![zero; n];
    let mut u_: Vec<Id> = vec![zero; n];
    for j in (0..n).rev() {
        let u = o.mat_vec(&ia[j], s[j]);
        let dj = o.dot(s[j], u);
        let sp = o.dot(s[j], pa[j]);
        let uj = o.sub(tau[j], sp);
        uu[j] = u;
        dd[j] = dj;
        u_[j] = uj;
        if let Some(p) = joints[j].parent {
            let inv_d = {
                let one = o.c(1.0);
                o.dag.div(one, dj)
            };
            let mut ia_child = ia[j];
            for a in 0..3 {
                for b in a..3 {
                    let uab = o.mul(u[a], u[b]);
                    let t = o.mul(uab, inv_d);
                    ia_child[a][b] = o.sub(ia[j][a][b], t);
                    ia_child[b][a] = ia_child[a][b];
                }
            }
            let ic = o.mat_vec(&ia_child, c[j]);
            let ud = o.mul(uj, inv_d);
            let uu_d = o.scale(u, ud);
            let t = o.vadd(pa[j], ic);
            let pa_child = o.vadd(t, uu_d);
            ia[p] = o.mat_add(&ia[p], &ia_child);
            pa[p] = o.vadd(pa[p], pa_child);
        }
    }

    // Root to leaves: accelerations.
    let a0 = match gravity {
        Some((g, [dx, dy])) => {
            let (cx, cy) = (o.c(-dx), o.c(-dy));
            [zero, o.mul(cx, g), o.mul(cy, g)]
        }
        None => [zero; 3],
    };
    let mut acc: Vec<Motion> = Vec::with_capacity(n);
    let mut sigma_dd: Vec<Id> = Vec::with_capacity(n);
    for (j, jt) in joints.iter().enumerate() {
        let base = match jt.parent {
            Some(p) => acc[p],
            None => a0,
        };
        let a1 = o.vadd(base, c[j]);
        let ua = o.dot(uu[j], a1);
        let num = o.sub(u_[j], ua);
        let sdd = o.dag.div(num, dd[j]);
        let ss = o.scale(s[j], sdd);
        acc.push(o.vadd(a1, ss));
        sigma_dd.push(sdd);
    }

    // q̈ = A⁻¹ σ̈, from the root: row j of A q̈ = σ̈ gives q̈ of j's own coordinate.
    let mut qdd: Vec<Id> = vec![zero; n];
    for (j, jt) in joints.iter().enumerate() {
        let mut acc = sigma_dd[j];
        let mut a_own = None;
        for (k, a) in &jt.row {
            if *k == jt.own {
                a_own = Some(*a);
            } else {
                let a = rational(&mut o, *a);
                let t = o.mul(a, qdd[*k]);
                acc = o.sub(acc, t);
            }
        }
        let a_own = a_own.expect("own coordinate in row");
        let inv = rational(&mut o, lagrangen_derive::Rational::new(a_own.den, a_own.num));
        qdd[jt.own] = o.mul(acc, inv);
    }
    qdd
}

/// The recursive form's roots: q̈ and its exact Jacobians by forward-mode
/// differentiation of the recursion ([`crate::forward::jacobian`]).
pub struct RecursiveRoots {
    pub qdd: Vec<Id>,
    /// `[i][j]` = ∂q̈_i/∂x_j for x = [q, q̇].
    pub jx: Vec<Vec<Id>>,
    /// `[i][j]` = ∂q̈_i/∂u_j.
    pub ju: Vec<Vec<Id>>,
}

/// States at which the recursive form is checked against M⁻¹(Q − h).
const CHECK_STATES: usize = 6;

/// Relative agreement that the check demands (both forms are exact; they
/// differ by rounding only).
const CHECK_TOLERANCE: f64 = 1e-9;

/// Lowers the recursive form of `d` into `dag` and checks it against the
/// mass-matrix form (`m`, `r`: M(q) and Q − h in the same DAG) at
/// [`CHECK_STATES`] random states with the parameters' values; `Err` says
/// why it does not apply.
pub fn recursive_roots(d: &Derivation, dag: &mut Dag, m: &[Vec<Id>], r: &[Id]) -> Result<RecursiveRoots, String> {
    let tree = d.tree.as_ref().map_err(|why| why.clone())?;
    let qdd = lower_recursive(d, tree, dag);
    check(d, dag, m, r, &qdd)?;
    let x: Vec<Id> = d.q.iter().chain(&d.qd).map(|s| dag.var(s)).collect();
    let u: Vec<Id> = d.u.iter().map(|s| dag.var(s)).collect();
    let jx = crate::forward::jacobian(dag, &qdd, &x);
    let ju = crate::forward::jacobian(dag, &qdd, &u);
    Ok(RecursiveRoots { qdd, jx, ju })
}

/// q̈ of the recursive form against the solution of M q̈ = r, at random
/// states in the coordinates' sample ranges (velocities and inputs in
/// [−1, 1] per SI unit).
fn check(d: &Derivation, dag: &Dag, m: &[Vec<Id>], r: &[Id], qdd: &[Id]) -> Result<(), String> {
    let n = d.nq();
    let params = d.model.param_values();
    let mut rng = lagrangen_derive::numeric::Lcg(0x5eed_ab1e);
    let mut checked = 0;
    for _ in 0..4 * CHECK_STATES {
        if checked == CHECK_STATES {
            break;
        }
        let mut env = params.clone();
        for c in &d.model.coordinates {
            let (lo, hi) = c.sample_range();
            let (lo, hi) = if hi > lo { (lo, hi) } else { (lo - 1.0, lo + 1.0) };
            env.insert(c.name.clone(), lo + (hi - lo) * rng.next_f64());
            env.insert(c.velocity(), 2.0 * rng.next_f64() - 1.0);
        }
        for u in &d.u {
            env.insert(u.clone(), 2.0 * rng.next_f64() - 1.0);
        }
        let v = crate::forward::eval(dag, &|s| if s == "pi" { std::f64::consts::PI } else { env.get(s).copied().unwrap_or(f64::NAN) });
        let mm: Vec<Vec<f64>> = m.iter().map(|row| row.iter().map(|&i| v[i]).collect()).collect();
        let Some(l) = lagrangen_derive::numeric::cholesky(&mm) else { continue };
        // L y = r, Lᵀ z = y.
        let mut z: Vec<f64> = r.iter().map(|&i| v[i]).collect();
        for i in 0..n {
            for k in 0..i {
                z[i] -= l[i][k] * z[k];
            }
            z[i] /= l[i][i];
        }
        for i in (0..n).rev() {
            for k in i + 1..n {
                z[i] -= l[k][i] * z[k];
            }
            z[i] /= l[i][i];
        }
        let scale = z.iter().fold(1.0f64, |a, x| a.max(x.abs()));
        for i in 0..n {
            let err = (v[qdd[i]] - z[i]).abs();
            if !(err <= CHECK_TOLERANCE * scale) {
                return Err(format!(
                    "at a test state, its q̈[{i}] = {:e} disagrees with M⁻¹(Q − h) = {:e}",
                    v[qdd[i]], z[i]
                ));
            }
        }
        checked += 1;
    }
    if checked == 0 {
        return Err("M was not positive definite at any test state, so it could not be checked".into());
    }
    Ok(())
}

/// The cost of computing `roots` from the DAG, in weighted operations:
/// an add, subtraction, negation or multiplication counts 1, a division
/// or square root 4, a transcendental call 10 (a sin/cos pair is one
/// call, as the emitter makes it).
pub fn dag_cost(dag: &Dag, roots: &[Id]) -> usize {
    let mut seen = vec![false; dag.nodes.len()];
    let mut stack: Vec<Id> = roots.to_vec();
    let mut cost = 0;
    let mut trig_args = std::collections::BTreeSet::new();
    while let Some(i) = stack.pop() {
        if std::mem::replace(&mut seen[i], true) {
            continue;
        }
        use crate::dag::Node;
        cost += match &dag.nodes[i] {
            Node::Const(_) | Node::Var(_) => 0,
            Node::Add(v) | Node::Mul(v) => v.len() - 1,
            Node::Sub(..) | Node::Neg(_) => 1,
            Node::Div(..) | Node::Sqrt(_) => 4,
            Node::Fun(lagrangen_derive::Func::Sin | lagrangen_derive::Func::Cos, a) => {
                if trig_args.insert(*a) { 10 } else { 0 }
            }
            Node::Fun(..) => 10,
        };
        match &dag.nodes[i] {
            Node::Const(_) | Node::Var(_) => {}
            Node::Add(v) | Node::Mul(v) => stack.extend(v),
            Node::Sub(a, b) | Node::Div(a, b) => stack.extend([*a, *b]),
            Node::Neg(a) | Node::Sqrt(a) | Node::Fun(_, a) => stack.push(*a),
        }
    }
    cost
}

/// The weighted cost ([`dag_cost`]'s weights) of an unrolled Cholesky
/// factorization of an n×n matrix and `solves` solves with it.
pub fn cholesky_cost(n: usize, solves: usize) -> usize {
    // Factor: Σ_j (n − j)·j multiply-adds, n square roots, n(n − 1)/2 divisions.
    let factor: usize = (0..n).map(|j| (n - j) * j * 2).sum::<usize>() + 4 * n + 4 * n * (n - 1) / 2;
    // Solve: n(n − 1) multiply-adds and 2n divisions.
    let solve = 2 * n * (n - 1) + 8 * n;
    factor + solves * solve
}
