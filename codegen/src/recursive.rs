//! The recursive form of q̈: the articulated-body algorithm (Featherstone)
//! specialized to a mechanism's kinematic tree ([`KinematicTree`]) and
//! lowered into the same DAG as the mass-matrix form, O(N) operations
//! instead of the O(N³) of M(q) and its Cholesky factor.
//!
//! Planar spatial vectors are written in a frame per body, with world
//! axes and its origin at the body's centre of gravity at this instant
//! (so that its inertia is diagonal and no quantity grows with the
//! distance from the world origin): a motion (twist or spatial
//! acceleration) is (ω, v_x, v_y), the angular rate (rad/s) and the
//! velocity of the body-fixed point at the frame's origin (m/s); a force is
//! (n, f_x, f_y), the moment about that origin (N·m) and the force (N).
//! X moves a motion from the parent's frame to the child's, d_b =
//! r_b − r_P ([`lagrangen_derive::Joint::offset`]) further: X(ω, v) = (ω, v + ω × d). For
//! body b with joint variable σ_b and relative velocity of its centre of
//! gravity per unit σ̇_b [`lagrangen_derive::Joint::axis`] = a_b:
//!
//! ```text
//! S_b  = (ω_rel, a_x, a_y)                     motion subspace, ω_rel = 1 (revolute) or 0 (prismatic)
//! V_b  = X V_P + S_b σ̇_b,  c_b = V_b ×ₘ S_b σ̇_b   velocity and velocity-product acceleration
//! I_b  = diag(J, m, m),  p_b = V_b ×* I_b V_b   inertia and bias force
//! leaves to root:  U = Iᴬ S, D = Sᵀ U, u = τ − Sᵀ pᴬ,
//!                  Iᴬ_P += Xᵀ(Iᴬ − U Uᵀ/D)X,  pᴬ_P += Xᵀ(pᴬ + (Iᴬ − U Uᵀ/D) c + U u/D)
//! root to leaves:  a' = X a_P + c,  σ̈ = (u − Uᵀ a')/D,  a_b = a' + S σ̈
//! ```
//!
//! with the ground's acceleration a_0 = (0, −g d) for gravity g along the
//! unit vector d (gravity as a fictitious acceleration of the ground). The
//! joint forces are τ = A⁻ᵀ F for the applied generalized forces F
//! ([`KinematicTree::applied`]), and q̈ = A⁻¹ σ̈, both by substitution along
//! the tree (A is triangular in tree order).

use lagrangen_derive::derivation::NotATree;
use lagrangen_derive::{Derivation, Joint, JointKind, KinematicTree};

use crate::dag::{Dag, Id};

pub type Motion = [Id; 3];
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
    /// a − b, and 0 for b = a (a product that the recursion forms twice,
    /// such as ω·v of a joint on a body that does not turn).
    fn sub(&mut self, a: Id, b: Id) -> Id {
        if a == b { self.c(0.0) } else { self.dag.sub(a, b) }
    }
    fn mul(&mut self, a: Id, b: Id) -> Id {
        self.dag.mul(vec![a, b])
    }
    /// r·x for a rational r: x, −x or a product.
    fn times(&mut self, r: lagrangen_derive::Rational, x: Id) -> Id {
        match (r.num, r.den) {
            (1, 1) => x,
            (-1, 1) => self.dag.neg(x),
            _ => {
                let c = self.c(r.to_f64());
                self.mul(c, x)
            }
        }
    }
    /// acc − r·x for a rational r.
    fn sub_times(&mut self, acc: Id, r: lagrangen_derive::Rational, x: Id) -> Id {
        match (r.num, r.den) {
            (1, 1) => self.sub(acc, x),
            (-1, 1) => self.add(acc, x),
            _ => {
                let t = self.times(r, x);
                self.sub(acc, t)
            }
        }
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
    /// A motion from the parent's frame to the child's, whose origin is
    /// `d` further: v ← v + ω × d = (ω, v_x − ω d_y, v_y + ω d_x).
    fn move_motion(&mut self, v: Motion, d: [Id; 2]) -> Motion {
        let (a, b) = (self.mul(v[0], d[1]), self.mul(v[0], d[0]));
        [v[0], self.sub(v[1], a), self.add(v[2], b)]
    }
    /// A force from the child's frame to the parent's (Xᵀ of
    /// [`Ops::move_motion`]): n ← n + d × f = n + d_x f_y − d_y f_x.
    fn move_force(&mut self, f: Motion, d: [Id; 2]) -> Motion {
        let (a, b) = (self.mul(d[0], f[2]), self.mul(d[1], f[1]));
        let t = self.sub(a, b);
        [self.add(f[0], t), f[1], f[2]]
    }
    /// An inertia from the child's frame to the parent's: Xᵀ I X, with X
    /// the motion transform [[1, 0, 0], [−d_y, 1, 0], [d_x, 0, 1]].
    fn move_inertia(&mut self, m: &Inertia, d: [Id; 2]) -> Inertia {
        // I X: column 0 becomes I·(1, −d_y, d_x); columns 1 and 2 stay.
        let col0: Vec<Id> = (0..3)
            .map(|i| {
                let (a, b) = (self.mul(m[i][1], d[1]), self.mul(m[i][2], d[0]));
                let t = self.sub(m[i][0], a);
                self.add(t, b)
            })
            .collect();
        // Xᵀ (I X): row 0 becomes (1, −d_y, d_x)·(I X); rows 1 and 2 stay.
        let row0: Vec<Id> = [col0[0], m[0][1], m[0][2]]
            .iter()
            .enumerate()
            .map(|(j, &x0)| {
                let (x1, x2) = if j == 0 { (col0[1], col0[2]) } else { (m[1][j], m[2][j]) };
                let (a, b) = (self.mul(x1, d[1]), self.mul(x2, d[0]));
                let t = self.sub(x0, a);
                self.add(t, b)
            })
            .collect();
        [[row0[0], row0[1], row0[2]], [row0[1], m[1][1], m[1][2]], [row0[2], m[2][1], m[2][2]]]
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

/// The articulated-body algorithm lowered into a DAG: q̈, and the
/// factorization of M that it leaves behind per joint (for solves with M,
/// `_rt::linalg::tree_solve_rows` in the generated code). Each joint's vectors are
/// in its body's frame (world axes, origin at the centre of gravity).
pub struct Lowering {
    /// q̈, in the model's coordinate order.
    pub qdd: Vec<Id>,
    /// Per joint: the motion subspace S, U/D with U = Iᴬ S and D = Sᵀ U,
    /// 1/D, and the offset d from the parent's frame (m).
    pub s: Vec<Motion>,
    pub ud: Vec<Motion>,
    pub inv_d: Vec<Id>,
    pub offset: Vec<[Id; 2]>,
}

impl Lowering {
    /// The roots of the factorization, in the order the generated `_tree`
    /// takes them: S (3 per joint), U/D (3 per joint), 1/D, the offsets.
    pub fn factor_roots(&self) -> Vec<Id> {
        self.s.iter().flatten().chain(self.ud.iter().flatten()).chain(&self.inv_d).chain(self.offset.iter().flatten()).copied().collect()
    }
}

/// The articulated-body algorithm for `tree`, lowered into `dag`. The
/// variables are the coordinate, velocity, input and parameter names, as
/// in [`Dag::lower`]. The passes of the module doc, in order: τ from the
/// applied forces, the velocities from the root, the articulated inertias
/// from the leaves, σ̈ from the root, and q̈ = A⁻¹ σ̈.
pub fn lower_recursive(d: &Derivation, tree: &KinematicTree, dag: &mut Dag) -> Lowering {
    let qd: Vec<Id> = d.qd.iter().map(|s| dag.var(s)).collect();
    let applied: Vec<Id> = tree.applied.iter().map(|f| dag.lower(f)).collect();
    let gravity = d.model.gravity.as_ref().map(|(g, dir)| (dag.var(g), *dir));
    let mut o = Ops { dag };
    let zero = o.c(0.0);
    let mut passes = Passes { o, joints: &tree.joints, zero };
    let tau = passes.joint_forces(&applied);
    let mut bodies = passes.velocities(&qd);
    let art = passes.articulated(&mut bodies, &tau);
    let sigma_dd = passes.joint_accelerations(gravity, &bodies, &art);
    let qdd = passes.coordinate_accelerations(&sigma_dd);
    Lowering { qdd, s: bodies.s, ud: art.ud, inv_d: art.inv_d, offset: bodies.offset }
}

/// The passes of the articulated-body algorithm over one tree's `joints`
/// (parents first), adding their nodes to the DAG; `zero` is its 0.
struct Passes<'t, 'd> {
    o: Ops<'d>,
    joints: &'t [Joint],
    zero: Id,
}

/// Per joint, from the pass from the root ([`Passes::velocities`]), in
/// the body's frame.
struct Bodies {
    /// d, from the parent's frame (m).
    offset: Vec<[Id; 2]>,
    /// The motion subspace S.
    s: Vec<Motion>,
    /// The velocity-product acceleration c = V ×ₘ S σ̇.
    c: Vec<Motion>,
    /// The inertia I = diag(J, m, m), made the articulated Iᴬ by
    /// [`Passes::articulated`].
    ia: Vec<Inertia>,
    /// The bias force p = V ×* I V, made the articulated pᴬ by
    /// [`Passes::articulated`].
    pa: Vec<Motion>,
}

/// Per joint, from the pass from the leaves ([`Passes::articulated`]).
struct Articulated {
    /// U/D, with U = Iᴬ S and D = Sᵀ U.
    ud: Vec<Motion>,
    /// u/D, with u = τ − Sᵀ pᴬ.
    u_d: Vec<Id>,
    /// 1/D.
    inv_d: Vec<Id>,
}

impl Passes<'_, '_> {
    /// The joint forces τ = A⁻ᵀ F for the applied generalized forces F
    /// (by coordinate), from the leaves: Aᵀ τ = F row by row.
    fn joint_forces(&mut self, applied: &[Id]) -> Vec<Id> {
        let (o, joints) = (&mut self.o, self.joints);
        let n = joints.len();
        let mut tau: Vec<Id> = vec![self.zero; n];
        for j in (0..n).rev() {
            let own = joints[j].own;
            let mut acc = applied[own];
            for i in j + 1..n {
                if let Some((_, a)) = joints[i].row.iter().find(|(k, _)| *k == own) {
                    acc = o.sub_times(acc, *a, tau[i]);
                }
            }
            let a_own = joints[j].row.iter().find(|(k, _)| *k == own).expect("own coordinate in row").1;
            tau[j] = o.times(a_own.recip().expect("tree recovery inverted a_own"), acc);
        }
        tau
    }

    /// From the root to the leaves, for the velocities `qd` (by
    /// coordinate): each joint's offset and motion subspace, V = X V_P + S
    /// σ̇ with σ̇ = Σ a_k q̇_k, c = V ×ₘ S σ̇ (0 for a root, whose velocity is
    /// its joint's), and its body's inertia and bias force.
    fn velocities(&mut self, qd: &[Id]) -> Bodies {
        let (o, zero) = (&mut self.o, self.zero);
        let n = self.joints.len();
        let mut offs: Vec<[Id; 2]> = Vec::with_capacity(n);
        let mut s: Vec<Motion> = Vec::with_capacity(n);
        let mut vel: Vec<Motion> = Vec::with_capacity(n);
        let mut c: Vec<Motion> = Vec::with_capacity(n);
        let mut ia: Vec<Inertia> = Vec::with_capacity(n);
        let mut pa: Vec<Motion> = Vec::with_capacity(n);
        for jt in self.joints {
            let off = [o.dag.lower(&jt.offset[0]), o.dag.lower(&jt.offset[1])];
            let axis = [o.dag.lower(&jt.axis[0]), o.dag.lower(&jt.axis[1])];
            let sj = match jt.kind {
                JointKind::Revolute => [o.c(1.0), axis[0], axis[1]],
                JointKind::Prismatic => [zero, axis[0], axis[1]],
            };
            let mut sigma_dot = zero;
            for (k, a) in &jt.row {
                sigma_dot = o.sub_times(sigma_dot, -*a, qd[*k]);
            }
            let rel = o.scale(sj, sigma_dot);
            // A root's velocity is its joint's: c = V ×ₘ V = 0.
            let (v, cj) = match jt.parent {
                Some(p) => {
                    let vp = o.move_motion(vel[p], off);
                    let v = o.vadd(vp, rel);
                    let cj = o.cross_m(v, rel);
                    (v, cj)
                }
                None => (rel, [zero; 3]),
            };
            let m = o.dag.lower(&jt.mass);
            let jz = o.dag.lower(&jt.inertia);
            let inertia = [[jz, zero, zero], [zero, m, zero], [zero, zero, m]];
            let h = [o.mul(jz, v[0]), o.mul(m, v[1]), o.mul(m, v[2])];
            let p = o.cross_f(v, h);
            offs.push(off);
            s.push(sj);
            vel.push(v);
            c.push(cj);
            ia.push(inertia);
            pa.push(p);
        }
        Bodies { offset: offs, s, c, ia, pa }
    }

    /// From the leaves to the root, for the joint forces `tau`: U = Iᴬ S,
    /// D = Sᵀ U and u = τ − Sᵀ pᴬ of each joint, with U/D and u/D formed
    /// once (they serve both this pass and the next), and its articulated
    /// inertia and bias force added to its parent's
    /// ([`Passes::add_to_parent`]).
    fn articulated(&mut self, b: &mut Bodies, tau: &[Id]) -> Articulated {
        let n = self.joints.len();
        let zero = self.zero;
        let mut ud: Vec<Motion> = vec![[zero; 3]; n];
        let mut u_d: Vec<Id> = vec![zero; n];
        let mut inv_ds: Vec<Id> = vec![zero; n];
        for j in (0..n).rev() {
            let o = &mut self.o;
            let u = o.mat_vec(&b.ia[j], b.s[j]);
            let dj = o.dot(b.s[j], u);
            let sp = o.dot(b.s[j], b.pa[j]);
            let uj = o.sub(tau[j], sp);
            let inv_d = {
                let one = o.c(1.0);
                o.dag.div(one, dj)
            };
            inv_ds[j] = inv_d;
            ud[j] = o.scale(u, inv_d);
            u_d[j] = o.mul(uj, inv_d);
            if let Some(p) = self.joints[j].parent {
                self.add_to_parent(b, j, p, u, ud[j], u_d[j]);
            }
        }
        Articulated { ud, u_d, inv_d: inv_ds }
    }

    /// Joint `j`'s share of its parent `p`'s articulated inertia and bias
    /// force, moved to the parent's frame by the force transform Xᵀ:
    /// Iᴬ_P += Xᵀ(Iᴬ − U Uᵀ/D)X, pᴬ_P += Xᵀ(pᴬ + (Iᴬ − U Uᵀ/D) c + U u/D),
    /// for U (`u`), U/D (`ud`) and u/D (`u_d`).
    fn add_to_parent(&mut self, b: &mut Bodies, j: usize, p: usize, u: Motion, ud: Motion, u_d: Id) {
        let o = &mut self.o;
        let mut ia_child = b.ia[j];
        for x in 0..3 {
            for y in x..3 {
                let t = o.mul(u[x], ud[y]);
                ia_child[x][y] = o.sub(b.ia[j][x][y], t);
                ia_child[y][x] = ia_child[x][y];
            }
        }
        let ic = o.mat_vec(&ia_child, b.c[j]);
        let uu_d = o.scale(u, u_d);
        let t = o.vadd(b.pa[j], ic);
        let pa_child = o.vadd(t, uu_d);
        let ia_moved = o.move_inertia(&ia_child, b.offset[j]);
        let pa_moved = o.move_force(pa_child, b.offset[j]);
        b.ia[p] = o.mat_add(&b.ia[p], &ia_moved);
        b.pa[p] = o.vadd(b.pa[p], pa_moved);
    }

    /// From the root to the leaves: a' = X a_P + c, σ̈ = (u − Uᵀ a')/D and
    /// a = a' + S σ̈ of each joint, with gravity (its symbol and unit
    /// direction) as the ground's acceleration a_0 = (0, −g d), the same at
    /// every point. Returns σ̈, by joint.
    fn joint_accelerations(&mut self, gravity: Option<(Id, [f64; 2])>, b: &Bodies, art: &Articulated) -> Vec<Id> {
        let (o, zero) = (&mut self.o, self.zero);
        let a0 = match gravity {
            Some((g, [dx, dy])) => {
                let (cx, cy) = (o.c(-dx), o.c(-dy));
                [zero, o.mul(cx, g), o.mul(cy, g)]
            }
            None => [zero; 3],
        };
        let n = self.joints.len();
        let mut acc: Vec<Motion> = Vec::with_capacity(n);
        let mut sigma_dd: Vec<Id> = Vec::with_capacity(n);
        for (j, jt) in self.joints.iter().enumerate() {
            let base = match jt.parent {
                Some(p) => o.move_motion(acc[p], b.offset[j]),
                None => a0,
            };
            let a1 = o.vadd(base, b.c[j]);
            // σ̈ = (u − Uᵀa')/D.
            let ua = o.dot(art.ud[j], a1);
            let sdd = o.sub(art.u_d[j], ua);
            let ss = o.scale(b.s[j], sdd);
            acc.push(o.vadd(a1, ss));
            sigma_dd.push(sdd);
        }
        sigma_dd
    }

    /// q̈ = A⁻¹ σ̈, in the model's coordinate order, from the root: row j
    /// of A q̈ = σ̈ gives q̈ of j's own coordinate.
    fn coordinate_accelerations(&mut self, sigma_dd: &[Id]) -> Vec<Id> {
        let o = &mut self.o;
        let mut qdd: Vec<Id> = vec![self.zero; self.joints.len()];
        for (j, jt) in self.joints.iter().enumerate() {
            let mut acc = sigma_dd[j];
            let mut a_own = None;
            for (k, a) in &jt.row {
                if *k == jt.own {
                    a_own = Some(*a);
                } else {
                    acc = o.sub_times(acc, *a, qdd[*k]);
                }
            }
            let a_own = a_own.expect("own coordinate in row");
            qdd[jt.own] = o.times(a_own.recip().expect("tree recovery inverted a_own"), acc);
        }
        qdd
    }
}

/// Why [`recursive_roots`] gives no recursive form; `Display` is the
/// sentence that the doc comment of `rhs` quotes.
#[derive(Clone, Debug, PartialEq)]
pub enum NotApplicable {
    /// The bodies do not form a kinematic tree.
    NotATree(NotATree),
    /// At a test state, entry `index` of the recursive q̈ (`recursive`)
    /// disagrees with M⁻¹(Q − h) (`mass_matrix`).
    Disagrees { index: usize, recursive: f64, mass_matrix: f64 },
    /// M was not positive definite at any test state, so nothing was
    /// compared.
    NoTestState,
}

impl std::fmt::Display for NotApplicable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NotApplicable::NotATree(why) => write!(f, "{why}"),
            NotApplicable::Disagrees { index, recursive, mass_matrix } => {
                write!(f, "at a test state, its q̈[{index}] = {recursive:e} disagrees with M⁻¹(Q − h) = {mass_matrix:e}")
            }
            NotApplicable::NoTestState => f.write_str("M was not positive definite at any test state, so it could not be checked"),
        }
    }
}

impl std::error::Error for NotApplicable {}

/// States at which the recursive form is checked against M⁻¹(Q − h).
const CHECK_STATES: usize = 6;

/// Relative agreement that the check demands (both forms are exact; they
/// differ by rounding only).
const CHECK_TOLERANCE: f64 = 1e-9;

/// Lowers the recursive form of `d` into `dag` and checks it against the
/// mass-matrix form (`m`, `r`: M(q) and Q − h in the same DAG) at
/// `CHECK_STATES` (6) random states, the first two with the parameters'
/// values and the others with each parameter scaled by a random factor in
/// [0.8, 1.2] (so that equal default masses or lengths cannot hide a
/// swapped index); `Err` says why it does not apply.
pub fn recursive_roots(d: &Derivation, dag: &mut Dag, m: &[Vec<Id>], r: &[Id]) -> Result<Lowering, NotApplicable> {
    let tree = d.tree.as_ref().map_err(|why| NotApplicable::NotATree(why.clone()))?;
    let lowering = lower_recursive(d, tree, dag);
    check(d, dag, m, r, &lowering.qdd)?;
    Ok(lowering)
}

/// q̈ of the recursive form against the solution of M q̈ = r, at random
/// states in the coordinates' sample ranges (velocities and inputs in
/// [−1, 1] per SI unit).
// `!(err <= tol)` so that NaN fails the check.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn check(d: &Derivation, dag: &Dag, m: &[Vec<Id>], r: &[Id], qdd: &[Id]) -> Result<(), NotApplicable> {
    let n = d.nq();
    let params = d.model.param_values();
    let mut rng = lagrangen_runtime::rng::SplitMix64::new(0x5eed_ab1e);
    let roots: Vec<Id> = m.iter().flatten().chain(r).chain(qdd).copied().collect();
    let mut checked = 0;
    let mut at = lagrangen_ir::tape::RootsAt::new(&dag.nodes, &roots);
    for attempt in 0..4 * CHECK_STATES {
        if checked == CHECK_STATES {
            break;
        }
        let mut env = params.clone();
        if attempt >= 2 {
            for v in env.values_mut() {
                *v *= 0.8 + 0.4 * rng.next_f64();
            }
        }
        for c in &d.model.coordinates {
            let (lo, hi) = c.sample_range();
            let (lo, hi) = if hi > lo { (lo, hi) } else { (lo - 1.0, lo + 1.0) };
            env.insert(c.name.clone(), lo + (hi - lo) * rng.next_f64());
            env.insert(c.velocity(), 2.0 * rng.next_f64() - 1.0);
        }
        for u in &d.u {
            env.insert(u.clone(), 2.0 * rng.next_f64() - 1.0);
        }
        let values = at.eval(&|s| env.get(s).copied().unwrap_or(f64::NAN));
        let mut v = vec![f64::NAN; dag.nodes.len()];
        for (&r, x) in roots.iter().zip(values) {
            v[r] = x;
        }
        let mm: Vec<f64> = m.iter().flatten().map(|&i| v[i]).collect();
        // A state the geometry does not allow (M not positive definite, or
        // not finite) checks nothing: take another.
        let mut l = vec![0.0; n * n];
        if !lagrangen_runtime::domain::positive_definite(&mm, n, &mut l) {
            continue;
        }
        let mut z: Vec<f64> = r.iter().map(|&i| v[i]).collect();
        lagrangen_runtime::linalg::cholesky_solve(&l, n, &mut z);
        if !z.iter().all(|x| x.is_finite()) {
            continue;
        }
        let scale = z.iter().fold(1.0f64, |a, x| a.max(x.abs()));
        for i in 0..n {
            let err = (v[qdd[i]] - z[i]).abs();
            if !(err <= CHECK_TOLERANCE * scale) {
                return Err(NotApplicable::Disagrees { index: i, recursive: v[qdd[i]], mass_matrix: z[i] });
            }
        }
        checked += 1;
    }
    if checked == 0 {
        return Err(NotApplicable::NoTestState);
    }
    Ok(())
}

/// The cost of computing `roots` from the DAG, in weighted operations:
/// an add, subtraction, negation or multiplication counts 1, a division
/// or square root 4, a transcendental call 10 (a sin/cos pair is one
/// call, as the emitter makes it).
pub fn dag_cost(dag: &Dag, roots: &[Id]) -> usize {
    use crate::dag::Node;
    use lagrangen_derive::Func;
    let need = crate::dag::reachable(&dag.nodes, roots);
    let mut trig_args = std::collections::BTreeSet::new();
    let mut cost = 0;
    for (node, _) in dag.nodes.iter().zip(&need).filter(|(_, n)| **n) {
        cost += match node {
            Node::Const(_) | Node::Var(_) => 0,
            Node::Add(v) | Node::Mul(v) => v.len() - 1,
            Node::Sub(..) | Node::Neg(_) => 1,
            Node::Div(..) | Node::Sqrt(_) => 4,
            Node::Fun(Func::Sin | Func::Cos, a) => {
                if trig_args.insert(*a) { 10 } else { 0 }
            }
            Node::Fun(..) => 10,
        };
    }
    cost
}

/// The weighted cost ([`dag_cost`]'s weights) of a Cholesky
/// factorization of an n×n matrix.
pub fn cholesky_factor_cost(n: usize) -> usize {
    // Σ_j (n − j)·j multiply-adds, n square roots, n(n − 1)/2 divisions.
    (0..n).map(|j| (n - j) * j * 2).sum::<usize>() + 4 * n + 4 * n * (n - 1) / 2
}

/// The weighted cost of one solve with a Cholesky factor: n(n − 1)
/// multiply-adds and 2n multiplications by the pivots' reciprocals (one
/// coordinate: one division).
pub fn cholesky_solve_cost(n: usize) -> usize {
    if n == 1 {
        return 4;
    }
    2 * n * (n - 1) + 2 * n
}

/// The weighted cost of one solve with the articulated-body factorization
/// (`_rt::linalg::tree_solve_rows`), per joint: τ and q̈ by substitution (2 each),
/// Sᵀp and the update of the parent's p (17), the moved acceleration, σ̈
/// and the acceleration (18).
pub fn tree_solve_cost(n: usize) -> usize {
    39 * n
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each reason reads as the sentence that the doc comment of `rhs`
    /// quotes after "does not apply: ".
    #[test]
    fn reasons_read_as_sentences() {
        let cases = [
            (
                NotApplicable::NotATree(NotATree::SeveralParents { body: "rod".into() }),
                "body `rod` has several parents (a closed loop)",
            ),
            (
                NotApplicable::Disagrees { index: 2, recursive: 1.5, mass_matrix: -0.25 },
                "at a test state, its q̈[2] = 1.5e0 disagrees with M⁻¹(Q − h) = -2.5e-1",
            ),
            (NotApplicable::NoTestState, "M was not positive definite at any test state, so it could not be checked"),
        ];
        for (why, text) in cases {
            assert_eq!(why.to_string(), text);
        }
    }
}
