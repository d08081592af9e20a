//! The dynamics functions: `rhs`, `jacobian_x`, `jacobian_u` and
//! `rhs_and_jacobians`, emitted from one lowered DAG of M(q), r = Q − h and
//! their derivatives, with q̈ = M⁻¹·r by an unrolled Cholesky solve; and the
//! linearizations' A and B from their closed-form M, K and C
//! ([`linear_state_space`]), with the same Cholesky code.

use lagrangen_derive::Derivation;
use proc_macro2::TokenStream;
use quote::{format_ident, quote};

use crate::function::{Args, bindings, fn_block};
use crate::dag::{Dag, Emitted, Id, OpCount, emit};
use crate::recursive::Lowering;

/// From this many coordinates on, the Jacobian's columns are solved in a
/// loop (see `dynamics_block`).
pub const LOOP_SOLVE_MIN_NQ: usize = 6;

/// From this many coordinates on, `jacobian_x` calls `rhs_and_jacobians`
/// instead of repeating its code (see `crate::module`).
pub const SHARED_JACOBIAN_MIN_NQ: usize = 6;


use crate::cholesky::{Chol, input_matrix, operand, state_matrix};

pub(crate) use lagrangen_derive::lower::{Roots, lower_roots};

/// What a dynamics function returns.
#[derive(Clone, Copy, PartialEq)]
pub enum Want {
    Rhs,
    JacX,
    JacU,
    All,
}

/// Everything the dynamics functions need, lowered once into one DAG; each
/// function emits only the nodes its outputs use.
pub struct Lowered {
    dag: Dag,
    roots: Roots,
    /// The recursive form, when the bodies form a tree and it agrees with
    /// the mass-matrix form.
    recursive: Option<Lowering>,
    /// Which form each function uses, and why.
    pub form: Form,
}

/// The forms that the dynamics functions use, chosen by weighted
/// operation count ([`crate::recursive::dag_cost`]).
#[derive(Clone, Debug)]
pub struct Form {
    /// q̈ by the articulated-body algorithm (else M⁻¹(Q − h) by Cholesky).
    pub rhs_recursive: bool,
    /// The Jacobians' solves with M by the articulated-body factorization
    /// (`_rt::linalg::tree_solve_rows`) instead of a Cholesky factor.
    pub tree_solves: bool,
    /// The choice and its figures, for the doc comments.
    pub note: String,
}

pub fn lower_dynamics(d: &Derivation) -> Lowered {
    let mut dag = Dag::of(d);
    let roots = lower_roots(d, &mut dag);
    let n = d.nq();
    let recursive = crate::recursive::recursive_roots(d, &mut dag, &roots.m, &roots.r);
    let (recursive, form) = match recursive {
        Err(why) => {
            let note = format!("The recursive (articulated-body) form does not apply: {why}.");
            (None, Form { rhs_recursive: false, tree_solves: false, note })
        }
        Ok(rec) => {
            use crate::recursive::{cholesky_factor_cost, cholesky_solve_cost, dag_cost, tree_solve_cost};
            let m_lower: Vec<Id> = roots.m.iter().enumerate().flat_map(|(i, row)| row[..=i].to_vec()).collect();
            let with_r: Vec<Id> = m_lower.iter().chain(&roots.r).copied().collect();
            let rhs_m = dag_cost(&dag, &with_r) + cholesky_factor_cost(n) + cholesky_solve_cost(n);
            let rhs_r = dag_cost(&dag, &rec.qdd);
            let rhs_recursive = rhs_r < rhs_m;
            // The Jacobians' 2N + NU solves, looped (from LOOP_SOLVE_MIN_NQ
            // coordinates on), with M's Cholesky factor or with the tree's
            // factorization (which q̈'s recursion computes on the way).
            let solves = 2 * n + d.nu();
            let factors: Vec<Id> = rec.qdd.iter().copied().chain(rec.factor_roots()).collect();
            let by_tree = dag_cost(&dag, &factors) + solves * tree_solve_cost(n);
            let qdd_cost = if rhs_recursive { rhs_r } else { cholesky_solve_cost(n) };
            let by_chol = dag_cost(&dag, &m_lower) + cholesky_factor_cost(n) + qdd_cost + solves * cholesky_solve_cost(n);
            let tree_solves = n >= LOOP_SOLVE_MIN_NQ && by_tree < by_chol;
            let note = format!(
                "The bodies form a kinematic tree, so M(q) has two factorizations: the articulated-body algorithm on the tree \
                 (checked against M⁻¹(Q − h) at random states) and Cholesky. In weighted operations (add or multiply 1, \
                 divide or square root 4, sin/cos pair 10), q̈ costs {rhs_r} by the tree against {rhs_m} by Cholesky, \
                 and the Jacobians' factorization and {solves} solves {by_tree} against {by_chol}. `rhs` uses {}; the Jacobians use {}.",
                if rhs_recursive { "the tree" } else { "Cholesky" },
                if tree_solves {
                    "the tree"
                } else if n < LOOP_SOLVE_MIN_NQ {
                    "Cholesky (unrolled below 6 coordinates)"
                } else {
                    "Cholesky"
                }
            );
            (Some(rec), Form { rhs_recursive, tree_solves, note })
        }
    };
    Lowered { dag, roots, recursive, form }
}

/// The roots a function with these outputs uses, in the order
/// [`Taken::new`] takes their tokens back: M's lower triangle, r = Q − h
/// (when q̈ comes from solving M q̈ = r), then ∂M/∂q, ∂r/∂q and ∂r/∂q̇ for
/// the state Jacobian, B_q for the input one.
fn wanted_roots(roots: &Roots, with_m: bool, with_r: bool, need_jx: bool, need_ju: bool) -> Vec<Id> {
    let mut all: Vec<Id> = Vec::new();
    for (i, row) in roots.m.iter().enumerate().filter(|_| with_m) {
        all.extend(&row[..=i]);
    }
    if with_r {
        all.extend(&roots.r);
    }
    if need_jx {
        for row in roots.dm.iter().flatten().chain(&roots.dr_dq).chain(&roots.dr_dqd) {
            all.extend(row);
        }
    }
    if need_ju {
        for row in &roots.bq {
            all.extend(row);
        }
    }
    all
}

/// The emitted tokens of [`wanted_roots`], by quantity.
struct Taken {
    /// M's lower triangle, `[i][j]` for j ≤ i.
    m: Vec<Vec<TokenStream>>,
    r: Vec<TokenStream>,
    /// `[k][i][j]` = ∂M_ij/∂q_k (empty without the state Jacobian).
    dm: Vec<Vec<Vec<TokenStream>>>,
    dr_dq: Vec<Vec<TokenStream>>,
    dr_dqd: Vec<Vec<TokenStream>>,
    bq: Vec<Vec<TokenStream>>,
}

impl Taken {
    fn new(outputs: Vec<TokenStream>, n: usize, nu: usize, with_m: bool, with_r: bool, need_jx: bool, need_ju: bool) -> Taken {
        let mut it = outputs.into_iter();
        let mut row = |cols: usize| -> Vec<TokenStream> { (0..cols).map(|_| it.next().expect("one token per root")).collect() };
        let m = if with_m { (0..n).map(|i| row(i + 1)).collect() } else { vec![] };
        let r = if with_r { row(n) } else { vec![] };
        let mut take = |rows: usize, cols: usize| -> Vec<Vec<TokenStream>> { (0..rows).map(|_| row(cols)).collect() };
        let dm = if need_jx { (0..n).map(|_| take(n, n)).collect() } else { vec![] };
        let dr_dq = if need_jx { take(n, n) } else { vec![] };
        let dr_dqd = if need_jx { take(n, n) } else { vec![] };
        let bq = if need_ju { take(n, nu) } else { vec![] };
        Taken { m, r, dm, dr_dq, dr_dqd, bq }
    }
}

/// How the looped solves with M are made: with its Cholesky factor
/// (`_rt::linalg::cholesky_solve_rows`, the factor in `_chol_l`) or with the
/// kinematic tree's articulated-body factorization (`_rt::linalg::tree_solve_rows`,
/// the joints in `_tree` and `_coupling`).
enum Solver {
    Cholesky,
    Tree,
}

impl Solver {
    /// The statement that solves M·Z = B in place for the rows `b`.
    fn solve(&self, b: TokenStream) -> TokenStream {
        match self {
            Solver::Cholesky => quote!(_rt::linalg::cholesky_solve_rows(&_chol_l, &_chol_inv, &mut #b);),
            Solver::Tree => quote!(_rt::linalg::tree_solve_rows(&_tree, &_coupling, &mut #b);),
        }
    }

    /// Adds the operations of `solves` solves of size n.
    fn count(&self, n: usize, solves: usize, ops: &mut OpCount) {
        match self {
            Solver::Cholesky => {
                // Per solve: n(n − 1) multiply-adds and 2n multiplications
                // by the pivots' reciprocals (which the factor computed).
                ops.muls += solves * (n * (n - 1) + 2 * n);
                ops.adds += solves * n * (n - 1);
            }
            Solver::Tree => {
                // Per solve and joint: about 17 multiplications and 20
                // additions (see `recursive::tree_solve_cost`).
                ops.muls += solves * 17 * n;
                ops.adds += solves * 20 * n;
            }
        }
    }
}

/// `let _chol_l = …; let _chol_inv = …;`: the Cholesky factor's locals as
/// a matrix, and its pivots' reciprocals, for `_rt::linalg::cholesky_solve_rows`
/// (two coordinates or more, where [`Chol`] computes the reciprocals).
fn cholesky_matrix(n: usize) -> TokenStream {
    let lrows: Vec<TokenStream> = (0..n)
        .map(|i| {
            let cells: Vec<TokenStream> = (0..n).map(|j| if j <= i { let l = Chol::l(i, j); quote!(#l) } else { quote!(0.0) }).collect();
            quote!([#(#cells),*])
        })
        .collect();
    let inv = (0..n).map(Chol::inv);
    quote! {
        let _chol_l: [[f64; NQ]; NQ] = [#(#lrows),*];
        let _chol_inv: [f64; NQ] = [#(#inv),*];
    }
}

/// `let _tree = …; let _coupling = …;`: the tree's joints with their
/// factorization (`s`, `ud`, `inv_d`, `offset`: one token each, from the DAG) for
/// `_rt::linalg::tree_solve_rows`.
fn tree_joints(d: &Derivation, s: &[TokenStream], ud: &[TokenStream], inv_d: &[TokenStream], offset: &[TokenStream]) -> TokenStream {
    let tree = d.tree.as_ref().expect("tree solves need a tree");
    let joints: Vec<TokenStream> = tree
        .joints
        .iter()
        .enumerate()
        .map(|(j, jt)| {
            let parent = match jt.parent {
                Some(p) => { let p = proc_macro2::Literal::usize_unsuffixed(p); quote!(#p) }
                None => quote!(usize::MAX),
            };
            let own = proc_macro2::Literal::usize_unsuffixed(jt.own);
            let a = jt.row.iter().find(|(k, _)| *k == jt.own).expect("own coordinate in row").1;
            let inv_a = crate::dag::lit(1.0 / a.to_f64());
            let (s0, s1, s2) = (&s[3 * j], &s[3 * j + 1], &s[3 * j + 2]);
            let (u0, u1, u2) = (&ud[3 * j], &ud[3 * j + 1], &ud[3 * j + 2]);
            let id = &inv_d[j];
            let (d0, d1) = (&offset[2 * j], &offset[2 * j + 1]);
            quote!(_rt::linalg::TreeJoint { parent: #parent, own: #own, inv_a: #inv_a, s: [#s0, #s1, #s2], ud: [#u0, #u1, #u2], inv_d: #id, d: [#d0, #d1] })
        })
        .collect();
    let coupling: Vec<TokenStream> = tree
        .joints
        .iter()
        .enumerate()
        .flat_map(|(j, jt)| {
            jt.row.iter().filter(|(k, _)| *k != jt.own).map(move |(k, a)| {
                let (j, k) = (proc_macro2::Literal::usize_unsuffixed(j), proc_macro2::Literal::usize_unsuffixed(*k));
                let a = crate::dag::lit(a.to_f64());
                quote!((#j, #k, #a))
            })
        })
        .collect();
    let nc = proc_macro2::Literal::usize_unsuffixed(coupling.len());
    quote! {
        let _tree: [_rt::linalg::TreeJoint; NQ] = [#(#joints),*];
        let _coupling: [(usize, usize, f64); #nc] = [#(#coupling),*];
    }
}

/// The state Jacobian's 2N right-hand sides solved by loops over all
/// columns at once (`_rt::linalg::cholesky_solve_rows`, vectorized across the
/// columns) rather than unrolled, from [`LOOP_SOLVE_MIN_NQ`] coordinates
/// on: 2N·N² straight-line statements would dominate the code and its
/// compile time, and a loop is as fast there. Returns the `let`s of the
/// entries that are expressions (after the solve for q̈, which they use)
/// and the loop, which leaves the Jacobian in `_jx`.
fn looped_state_jacobian(
    n: usize,
    t: &Taken,
    dq_rhs: &dyn Fn(usize, usize, &mut OpCount) -> TokenStream,
    solver: &Solver,
    ops: &mut OpCount,
) -> (Vec<TokenStream>, TokenStream) {
    // rows[i][c]: entry i of right-hand side c (c < N: ∂/∂q_c, else ∂/∂q̇_(c−N)).
    let mut rows: Vec<Vec<TokenStream>> = vec![Vec::new(); n];
    for (i, row) in rows.iter_mut().enumerate() {
        for k in 0..n {
            row.push(dq_rhs(i, k, ops));
        }
        for k in 0..n {
            row.push(t.dr_dqd[i][k].clone());
        }
    }
    let row_lets = name_cells(&mut rows, "_r");
    let rows: Vec<TokenStream> = rows.iter().map(|r| quote!([#(#r),*])).collect();
    solver.count(n, 2 * n, ops);
    let solve = solver.solve(quote!(_rows));
    let jx_loop = quote! {
        let mut _rows: [[f64; NX]; NQ] = [#(#rows),*];
        #solve
        let mut _jx = [[0.0f64; NX]; NX];
        for (_i, _row) in _rows.iter().enumerate() {
            _jx[_i][NQ + _i] = 1.0;
            _jx[NQ + _i] = *_row;
        }
    };
    (row_lets, jx_loop)
}

/// Gives each cell of `rows` that is an expression a `let` of its own
/// (`{prefix}{i}_{c}`) and puts the name in its place, so that an array
/// literal of the rows holds names and literals only: a long expression
/// broken across lines inside an array literal reads like a missing comma
/// (clippy denies it). Returns the `let`s.
fn name_cells(rows: &mut [Vec<TokenStream>], prefix: &str) -> Vec<TokenStream> {
    let mut lets = Vec::new();
    for (i, row) in rows.iter_mut().enumerate() {
        for (c, cell) in row.iter_mut().enumerate() {
            if cell.clone().into_iter().count() > 1 {
                let name = format_ident!("{}{}_{}", prefix, i, c);
                let e = std::mem::replace(cell, quote!(#name));
                lets.push(quote!(let #name = #e;));
            }
        }
    }
    lets
}

/// A linearization's `A = [[0, I], [M⁻¹·K, M⁻¹·C]]` and
/// `B = [[0], [M⁻¹·B_q]]` (state x = (q, q̇), SI units as the model's), from
/// M's lower triangle, already bound to the locals `_m{i}_{j}` (i ≥ j), and
/// the closed-form entries `k[i][j]` = K_ij = ∂(Q − h)_i/∂q_j,
/// `c[i][j]` = C_ij = ∂(Q − h)_i/∂q̇_j and `bq[i][j]` = ∂Q_i/∂u_j, one
/// token each. Below [`LOOP_SOLVE_MIN_NQ`] coordinates M's Cholesky factor
/// and all 2N + NU solves are unrolled; from there on the factor stays
/// unrolled (N³/6 multiply-adds) and the solves run in a loop over all
/// columns at once (`_rt::linalg::cholesky_solve_rows`), as in `rhs_and_jacobians`:
/// unrolled, they are (2N + NU)·N² statements, most of a large model's
/// code and of its compile time. Returns the statements and the tail
/// expression `(A, B)`, with the operations added to `ops`.
pub fn linear_state_space(
    n: usize,
    k: Vec<Vec<TokenStream>>,
    c: Vec<Vec<TokenStream>>,
    bq: Vec<Vec<TokenStream>>,
    ops: &mut OpCount,
) -> (Vec<TokenStream>, TokenStream) {
    let mut chol = Chol::new(n, &mass_entry, ops);
    let nu = bq.first().map_or(0, Vec::len);
    if n < LOOP_SOLVE_MIN_NQ {
        let column = |m: &[Vec<TokenStream>], j: usize| -> Vec<TokenStream> { m.iter().map(|row| row[j].clone()).collect() };
        let kcols: Vec<Vec<proc_macro2::Ident>> =
            (0..2 * n).map(|j| if j < n { column(&k, j) } else { column(&c, j - n) }).map(|b| chol.solve(&b, ops)).collect();
        let bcols: Vec<Vec<proc_macro2::Ident>> = (0..nu).map(|j| chol.solve(&column(&bq, j), ops)).collect();
        return (chol.stmts, { let (a, b) = (state_matrix(n, &kcols), input_matrix(n, &bcols)); quote!((#a, #b)) });
    }
    let mut rows: Vec<Vec<TokenStream>> = k.into_iter().zip(c).map(|(mut kr, cr)| { kr.extend(cr); kr }).collect();
    let mut urows = bq;
    let mut stmts = chol.stmts;
    stmts.extend(name_cells(&mut rows, "_r"));
    stmts.extend(name_cells(&mut urows, "_ur"));
    Solver::Cholesky.count(n, 2 * n + nu, ops);
    let factor = cholesky_matrix(n);
    let rows: Vec<TokenStream> = rows.iter().map(|r| quote!([#(#r),*])).collect();
    let urows: Vec<TokenStream> = urows.iter().map(|r| quote!([#(#r),*])).collect();
    let tail = quote! {
        #factor
        let mut _rows: [[f64; NX]; NQ] = [#(#rows),*];
        _rt::linalg::cholesky_solve_rows(&_chol_l, &_chol_inv, &mut _rows);
        let mut _urows: [[f64; NU]; NQ] = [#(#urows),*];
        _rt::linalg::cholesky_solve_rows(&_chol_l, &_chol_inv, &mut _urows);
        let mut _a = [[0.0f64; NX]; NX];
        let mut _b = [[0.0f64; NU]; NX];
        for _i in 0..NQ {
            _a[_i][NQ + _i] = 1.0;
            _a[NQ + _i] = _rows[_i];
            _b[NQ + _i] = _urows[_i];
        }
        (_a, _b)
    };
    (stmts, tail)
}

/// The Jacobians' right-hand sides solved one by one with the unrolled
/// Cholesky factor: with `jx`, the state Jacobian's 2N columns (∂q̈/∂q_k
/// from `dq_rhs`, then ∂q̈/∂q̇_k = M⁻¹ ∂r/∂q̇_k), with `ju` the input
/// Jacobian's NU (∂q̈/∂u_j = M⁻¹ B_j). Returns the solved columns' names,
/// (state, input); the solves are in `chol`'s statements.
#[allow(clippy::type_complexity)]
fn unrolled_solves(
    chol: &mut Chol,
    t: &Taken,
    dq_rhs: &dyn Fn(usize, usize, &mut OpCount) -> TokenStream,
    jx: bool,
    ju: bool,
    ops: &mut OpCount,
) -> (Vec<Vec<proc_macro2::Ident>>, Vec<Vec<proc_macro2::Ident>>) {
    let n = chol.n;
    let mut jx_cols = Vec::new();
    let mut ju_cols = Vec::new();
    if jx {
        for k in 0..n {
            let b: Vec<TokenStream> = (0..n).map(|i| dq_rhs(i, k, ops)).collect();
            jx_cols.push(chol.solve(&b, ops));
        }
        for k in 0..n {
            let b: Vec<TokenStream> = (0..n).map(|i| t.dr_dqd[i][k].clone()).collect();
            jx_cols.push(chol.solve(&b, ops));
        }
    }
    if ju {
        // B_q has N rows of NU entries when the input Jacobian is wanted.
        let nu = t.bq.first().map_or(0, Vec::len);
        for j in 0..nu {
            let b: Vec<TokenStream> = (0..n).map(|i| t.bq[i][j].clone()).collect();
            ju_cols.push(chol.solve(&b, ops));
        }
    }
    (jx_cols, ju_cols)
}

/// The input Jacobian's NU right-hand sides B_q solved by `solver` in a
/// loop, in place in `_urows` (the tree's factorization, which forms no M).
fn looped_input_jacobian(n: usize, nu: usize, t: &Taken, solver: &Solver, ops: &mut OpCount) -> TokenStream {
    solver.count(n, nu, ops);
    let rows: Vec<TokenStream> = t.bq.iter().map(|r| quote!([#(#r),*])).collect();
    let solve = solver.solve(quote!(_urows));
    quote! {
        let mut _urows: [[f64; NU]; NQ] = [#(#rows),*];
        #solve
    }
}

/// The 2N×NU input matrix [[0], [Z]] whose lower rows are `_urows`, as
/// [`looped_input_jacobian`] leaves them.
fn solved_input_matrix(n: usize, nu: usize) -> TokenStream {
    let rows: Vec<TokenStream> = (0..2 * n)
        .map(|i| {
            let cells: Vec<TokenStream> = (0..nu)
                .map(|j| match i.checked_sub(n) {
                    None => quote!(0.0),
                    Some(r) => {
                        let (r, j) = (proc_macro2::Literal::usize_unsuffixed(r), proc_macro2::Literal::usize_unsuffixed(j));
                        quote!(_urows[#r][#j])
                    }
                })
                .collect();
            quote!([#(#cells),*])
        })
        .collect();
    quote!([#(#rows),*])
}

/// The body of `rhs`, `jacobian_x`, `jacobian_u` or `rhs_and_jacobians`:
/// M and r = Q − h from the DAG, the Cholesky factor of M, q̈ = M⁻¹r, and
/// for the Jacobians ∂q̈/∂q_k = M⁻¹(∂r/∂q_k − (∂M/∂q_k) q̈),
/// ∂q̈/∂q̇_k = M⁻¹ ∂r/∂q̇_k and ∂q̈/∂u_j = M⁻¹ B_j, with the operations
/// counted. With [`Form::rhs_recursive`], q̈ comes from the articulated-body
/// algorithm instead; with [`Form::tree_solves`], so do the solves with M
/// (and M itself is never formed). What is computed how: [`Plan`].
pub fn dynamics_block(d: &Derivation, lowered: &Lowered, want: Want) -> (TokenStream, OpCount) {
    let n = d.nq();
    let nu = d.nu();
    if let (Want::Rhs, true, Some(rec)) = (want, lowered.form.rhs_recursive, lowered.recursive.as_ref()) {
        return recursive_rhs(d, &lowered.dag, rec);
    }
    let plan = Plan::new(lowered, want);
    let Emission { stmts, vars, mut ops, t, rec_qdd, factor } = emit_roots(lowered, &plan, n, nu);
    let mut body = bindings(d, &vars, Args::XU);
    body.extend(stmts);
    // Bind M's lower triangle to locals and factor it, unless the tree solves.
    for (i, row) in t.m.iter().enumerate() {
        for (j, tok) in row.iter().enumerate() {
            let name = format_ident!("_m{}_{}", i, j);
            body.push(quote!(let #name = #tok;));
        }
    }
    let mut chol = (!plan.tree).then(|| Chol::new(n, &mass_entry, &mut ops));
    let qdd: Vec<proc_macro2::Ident> = match &mut chol {
        _ if plan.rec_qdd => {
            let names: Vec<proc_macro2::Ident> = (0..n).map(|i| format_ident!("_qdd{}", i)).collect();
            for (name, tok) in names.iter().zip(&rec_qdd) {
                body.push(quote!(let #name = #tok;));
            }
            names
        }
        Some(chol) if plan.with_r => chol.solve(&t.r, &mut ops),
        _ => vec![],
    };
    let dq_rhs = |i: usize, k: usize, ops: &mut OpCount| state_rhs_entry(d, &t, &qdd, i, k, ops);
    let solver = if plan.tree { Solver::Tree } else { Solver::Cholesky };
    let setup = solver_setup(d, &plan, &factor, n);
    let looped = plan.looped(n);
    let (row_lets, jx_loop) = if looped { looped_state_jacobian(n, &t, &dq_rhs, &solver, &mut ops) } else { (vec![], quote!()) };
    let (jx_cols, ju_cols) = match &mut chol {
        Some(chol) => unrolled_solves(chol, &t, &dq_rhs, plan.need_jx && !looped, plan.need_ju, &mut ops),
        None => (Vec::new(), Vec::new()),
    };
    let ju_loop = if chol.is_none() && plan.need_ju { looped_input_jacobian(n, nu, &t, &solver, &mut ops) } else { quote!() };
    if let Some(chol) = chol {
        body.extend(chol.stmts);
    }
    body.extend(row_lets);
    let ret = returned(want, &plan, n, nu, &qdd, &jx_cols, &ju_cols);
    (fn_block(Args::XU, body, quote!(#setup #jx_loop #ju_loop #ret)), ops)
}

/// What one dynamics function computes, and how ([`dynamics_block`]).
struct Plan {
    /// The state Jacobian is returned.
    need_jx: bool,
    /// The input Jacobian is returned.
    need_ju: bool,
    /// The Jacobians' solves with M are the tree's
    /// ([`Form::tree_solves`]), and M is not formed.
    tree: bool,
    /// q̈ comes from the recursion.
    rec_qdd: bool,
    /// r = Q − h is emitted, to solve M q̈ = r.
    with_r: bool,
}

impl Plan {
    fn new(lowered: &Lowered, want: Want) -> Plan {
        let need_jx = matches!(want, Want::JacX | Want::All);
        let need_ju = matches!(want, Want::JacU | Want::All);
        let tree = lowered.form.tree_solves && (need_jx || need_ju) && lowered.recursive.is_some();
        // When `rhs` is recursive, q̈ here is too, so that f is the same to
        // the bit in `rhs` and `rhs_and_jacobians`; the Jacobians use it.
        let rec_qdd = want != Want::JacU && (lowered.form.rhs_recursive || tree);
        // q̈ by solving M q̈ = r: for f, and for the state Jacobian's −(∂M/∂q)q̈;
        // not when it comes from the recursion, and not for the input Jacobian.
        let with_r = !rec_qdd && (want == Want::Rhs || need_jx);
        Plan { need_jx, need_ju, tree, rec_qdd, with_r }
    }

    /// Whether the state Jacobian's solves run in a loop (from
    /// [`LOOP_SOLVE_MIN_NQ`] coordinates on, [`looped_state_jacobian`]).
    fn looped(&self, n: usize) -> bool {
        self.need_jx && n >= LOOP_SOLVE_MIN_NQ
    }
}

/// The emitted roots of one dynamics function.
struct Emission {
    stmts: Vec<TokenStream>,
    vars: Vec<String>,
    ops: OpCount,
    /// M, r and their derivatives, as [`wanted_roots`] lists them.
    t: Taken,
    /// q̈ from the recursion, one token per coordinate (with
    /// [`Plan::rec_qdd`]).
    rec_qdd: Vec<TokenStream>,
    /// The tree's factorization, as [`Lowering::factor_roots`] lists it
    /// (with [`Plan::tree`]).
    factor: Vec<TokenStream>,
}

/// Emits the roots that `plan` needs from the DAG in one pass: those of
/// [`wanted_roots`], then the recursion's q̈ and the tree's factorization.
fn emit_roots(lowered: &Lowered, plan: &Plan, n: usize, nu: usize) -> Emission {
    let mut extra: Vec<Id> = Vec::new();
    if let Some(rec) = &lowered.recursive {
        if plan.rec_qdd {
            extra.extend(&rec.qdd);
        }
        if plan.tree {
            extra.extend(rec.factor_roots());
        }
    }
    let mut roots = wanted_roots(&lowered.roots, !plan.tree, plan.with_r, plan.need_jx, plan.need_ju);
    roots.extend(&extra);
    let Emitted { stmts, mut outputs, ops, vars } = emit(&lowered.dag, &roots);
    let mut extra_tokens = outputs.split_off(outputs.len() - extra.len()).into_iter();
    let rec_qdd: Vec<TokenStream> = extra_tokens.by_ref().take(if plan.rec_qdd { n } else { 0 }).collect();
    let factor: Vec<TokenStream> = extra_tokens.collect();
    let t = Taken::new(outputs, n, nu, !plan.tree, plan.with_r, plan.need_jx, plan.need_ju);
    Emission { stmts, vars, ops, t, rec_qdd, factor }
}

/// M_ij for any i, j: the local `_m{i}_{j}` of its lower triangle.
fn mass_entry(i: usize, j: usize) -> TokenStream {
    let name = format_ident!("_m{}_{}", i.max(j), i.min(j));
    quote!(#name)
}

/// Entry i of the right-hand side for ∂q̈/∂q_k: ∂r_i/∂q_k − Σ_j (∂M_ij/∂q_k) q̈_j,
/// over the j where ∂M_ij/∂q_k is not identically zero, with the
/// operations counted.
fn state_rhs_entry(d: &Derivation, t: &Taken, qdd: &[proc_macro2::Ident], i: usize, k: usize, ops: &mut OpCount) -> TokenStream {
    let base = &t.dr_dq[i][k];
    let terms: Vec<TokenStream> = (0..d.nq())
        .filter(|&j| !d.dmass_dq[k][i][j].is_zero())
        .map(|j| {
            let (dmij, qj) = (&t.dm[k][i][j], &qdd[j]);
            ops.muls += 1;
            ops.adds += 1;
            let dmij = operand(dmij);
            quote!(- #dmij * #qj)
        })
        .collect();
    quote!(#base #(#terms)*)
}

/// The statements before the looped solves: the tree's joints and
/// factorization (`factor`) for tree solves, M's Cholesky factor as a
/// matrix for a looped state Jacobian, else none.
fn solver_setup(d: &Derivation, plan: &Plan, factor: &[TokenStream], n: usize) -> TokenStream {
    if plan.tree {
        let (s_tok, rest) = factor.split_at(3 * n);
        let (ud_tok, rest) = rest.split_at(3 * n);
        let (invd_tok, off_tok) = rest.split_at(n);
        tree_joints(d, s_tok, ud_tok, invd_tok, off_tok)
    } else if plan.looped(n) {
        cholesky_matrix(n)
    } else {
        quote!()
    }
}

/// The block's value: f = [q̇, q̈] (q̈ in `qdd`), the state Jacobian (`_jx`
/// when looped, else from the solved columns `jx_cols`), the input
/// Jacobian (from `_urows` with tree solves, else from `ju_cols`), or all
/// three, as `want` says.
fn returned(
    want: Want,
    plan: &Plan,
    n: usize,
    nu: usize,
    qdd: &[proc_macro2::Ident],
    jx_cols: &[Vec<proc_macro2::Ident>],
    ju_cols: &[Vec<proc_macro2::Ident>],
) -> TokenStream {
    let qd_idx: Vec<proc_macro2::Literal> = (n..2 * n).map(proc_macro2::Literal::usize_unsuffixed).collect();
    let rhs_out = quote!([#(_x[#qd_idx],)* #(#qdd),*]);
    let jx_out = if plan.looped(n) {
        quote!(_jx)
    } else if plan.need_jx {
        state_matrix(n, jx_cols)
    } else {
        quote!()
    };
    let ju_out = if !plan.need_ju {
        quote!()
    } else if plan.tree {
        solved_input_matrix(n, nu)
    } else {
        input_matrix(n, ju_cols)
    };
    match want {
        Want::Rhs => rhs_out,
        Want::JacX => jx_out,
        Want::JacU => ju_out,
        Want::All => quote!((#rhs_out, #jx_out, #ju_out)),
    }
}

/// The body of `rhs` in the recursive form: q̈ straight from the DAG
/// ([`crate::recursive`]), no M and no factorization.
fn recursive_rhs(d: &Derivation, dag: &Dag, rec: &Lowering) -> (TokenStream, OpCount) {
    let n = d.nq();
    let Emitted { stmts, outputs, ops, vars } = emit(dag, &rec.qdd);
    let mut body = bindings(d, &vars, Args::XU);
    body.extend(stmts);
    let qd_idx: Vec<proc_macro2::Literal> = (n..2 * n).map(proc_macro2::Literal::usize_unsuffixed).collect();
    (fn_block(Args::XU, body, quote!([#(_x[#qd_idx],)* #(#outputs),*])), ops)
}
