//! Assembles the generated module of one model.

use lagrangen_derive::{Derivation, Expr};
use proc_macro2::TokenStream;
use quote::{format_ident, quote};

use crate::dag::{Dag, Emitted, Id, OpCount, emit, ident};

/// Binds the inputs that a function body uses: coordinates and velocities
/// from `x` (or `q`), inputs from `u`, parameters from `p`.
fn bindings(d: &Derivation, vars: &[String], q_only: bool) -> Vec<TokenStream> {
    let mut out = Vec::new();
    for v in vars {
        let name = ident(v);
        if let Some(i) = d.q.iter().position(|s| s == v) {
            let i = proc_macro2::Literal::usize_unsuffixed(i);
            let src = if q_only { quote!(q[#i]) } else { quote!(x[#i]) };
            out.push(quote!(let #name = #src;));
        } else if let Some(i) = d.qd.iter().position(|s| s == v) {
            let i = proc_macro2::Literal::usize_unsuffixed(i + d.nq());
            out.push(quote!(let #name = x[#i];));
        } else if let Some(i) = d.u.iter().position(|s| s == v) {
            let i = proc_macro2::Literal::usize_unsuffixed(i);
            out.push(quote!(let #name = u[#i];));
        } else {
            out.push(quote!(let #name = p.#name;));
        }
    }
    out
}

/// Code that factors the symmetric positive definite matrix `m` (locals
/// named by `m(i, j)`, i ≥ j) with an unrolled Cholesky decomposition and
/// returns a closure-like generator of solves.
struct Chol {
    n: usize,
    stmts: Vec<TokenStream>,
    solves: usize,
}

impl Chol {
    fn l(i: usize, j: usize) -> proc_macro2::Ident {
        format_ident!("l{}_{}", i, j)
    }

    fn new(n: usize, m: &dyn Fn(usize, usize) -> TokenStream, ops: &mut OpCount) -> Chol {
        let mut stmts = Vec::new();
        if n == 1 {
            let m00 = m(0, 0);
            stmts.push(quote!(let l0_0 = #m00;));
            return Chol { n, stmts, solves: 0 };
        }
        for j in 0..n {
            for i in j..n {
                let mij = m(i, j);
                let terms: Vec<TokenStream> = (0..j)
                    .map(|k| {
                        let (a, b) = (Chol::l(i, k), Chol::l(j, k));
                        ops.muls += 1;
                        ops.adds += 1;
                        quote!(- #a * #b)
                    })
                    .collect();
                let lij = Chol::l(i, j);
                if i == j {
                    ops.sqrts += 1;
                    stmts.push(quote!(let #lij = m::sqrt(#mij #(#terms)*);));
                } else {
                    let ljj = Chol::l(j, j);
                    ops.divs += 1;
                    stmts.push(quote!(let #lij = (#mij #(#terms)*) / #ljj;));
                }
            }
        }
        Chol { n, stmts, solves: 0 }
    }

    /// Emits the solve of M z = b; returns the names of z.
    fn solve(&mut self, b: &[TokenStream], ops: &mut OpCount) -> Vec<proc_macro2::Ident> {
        let s = self.solves;
        self.solves += 1;
        let n = self.n;
        if n == 1 {
            let z = format_ident!("z{}_0", s);
            let b0 = &b[0];
            ops.divs += 1;
            self.stmts.push(quote!(let #z = (#b0) / l0_0;));
            return vec![z];
        }
        let y: Vec<_> = (0..n).map(|i| format_ident!("y{}_{}", s, i)).collect();
        let z: Vec<_> = (0..n).map(|i| format_ident!("z{}_{}", s, i)).collect();
        for i in 0..n {
            let bi = &b[i];
            let terms: Vec<TokenStream> = (0..i)
                .map(|k| {
                    let (l, yk) = (Chol::l(i, k), &y[k]);
                    ops.muls += 1;
                    ops.adds += 1;
                    quote!(- #l * #yk)
                })
                .collect();
            let (yi, lii) = (&y[i], Chol::l(i, i));
            ops.divs += 1;
            self.stmts.push(quote!(let #yi = ((#bi) #(#terms)*) / #lii;));
        }
        for i in (0..n).rev() {
            let terms: Vec<TokenStream> = (i + 1..n)
                .map(|k| {
                    let (l, zk) = (Chol::l(k, i), &z[k]);
                    ops.muls += 1;
                    ops.adds += 1;
                    quote!(- #l * #zk)
                })
                .collect();
            let (yi, zi, lii) = (&y[i], &z[i], Chol::l(i, i));
            ops.divs += 1;
            self.stmts.push(quote!(let #zi = (#yi #(#terms)*) / #lii;));
        }
        z
    }
}

/// The 2N×2N state matrix [[0, I], [c]] whose lower rows come from solved
/// columns: `cols[j][i]` is entry (N + i, j).
fn state_matrix(n: usize, cols: &[Vec<proc_macro2::Ident>]) -> TokenStream {
    let rows: Vec<TokenStream> = (0..2 * n)
        .map(|i| {
            let cells: Vec<TokenStream> = (0..2 * n)
                .map(|j| match i.checked_sub(n) {
                    None if j == i + n => quote!(1.0),
                    None => quote!(0.0),
                    Some(r) => { let c = &cols[j][r]; quote!(#c) }
                })
                .collect();
            quote!([#(#cells),*])
        })
        .collect();
    quote!([#(#rows),*])
}

/// The 2N×NU input matrix [[0], [c]] from solved columns `cols[j][i]`.
fn input_matrix(n: usize, cols: &[Vec<proc_macro2::Ident>]) -> TokenStream {
    let rows: Vec<TokenStream> = (0..2 * n)
        .map(|i| {
            let cells: Vec<TokenStream> = cols
                .iter()
                .map(|col| match i.checked_sub(n) {
                    None => quote!(0.0),
                    Some(r) => { let c = &col[r]; quote!(#c) }
                })
                .collect();
            quote!([#(#cells),*])
        })
        .collect();
    quote!([#(#rows),*])
}

/// The roots that the dynamics functions need, lowered into one DAG.
struct Roots {
    m: Vec<Vec<Id>>,
    r: Vec<Id>,
    dm: Vec<Vec<Vec<Id>>>,
    dr_dq: Vec<Vec<Id>>,
    dr_dqd: Vec<Vec<Id>>,
    bq: Vec<Vec<Id>>,
}

fn lower_roots(d: &Derivation, dag: &mut Dag) -> Roots {
    let n = d.nq();
    let m = (0..n).map(|i| (0..n).map(|j| dag.lower(&d.mass_matrix[i.max(j)][i.min(j)])).collect()).collect();
    let diff = |dag: &mut Dag, a: &Expr, b: &Expr| {
        let (x, y) = (dag.lower(a), dag.lower(b));
        dag.sub(x, y)
    };
    let r = (0..n).map(|i| diff(dag, &d.gen_forces[i], &d.bias[i])).collect();
    let dm = (0..n).map(|k| (0..n).map(|i| (0..n).map(|j| dag.lower(&d.dmass_dq[k][i][j])).collect()).collect()).collect();
    let dr_dq = (0..n).map(|i| (0..n).map(|k| diff(dag, &d.dforce_dq[i][k], &d.dbias_dq[i][k])).collect()).collect();
    let dr_dqd = (0..n).map(|i| (0..n).map(|k| { let h = dag.lower(&d.dbias_dqd[i][k]); dag.neg(h) }).collect()).collect();
    let bq = (0..n).map(|i| (0..d.nu()).map(|j| dag.lower(&d.input_matrix[i][j])).collect()).collect();
    Roots { m, r, dm, dr_dq, dr_dqd, bq }
}

/// What a dynamics function returns.
#[derive(Clone, Copy, PartialEq)]
enum Want {
    Rhs,
    JacX,
    JacU,
    All,
}

/// Everything the dynamics functions need, lowered once into one DAG; each
/// function emits only the nodes its outputs use.
struct Lowered {
    dag: Dag,
    roots: Roots,
}

fn lower_dynamics(d: &Derivation) -> Lowered {
    let mut dag = Dag::new(&d.definitions, &param_names(d));
    let roots = lower_roots(d, &mut dag);
    Lowered { dag, roots }
}

fn dynamics_body(d: &Derivation, lowered: &Lowered, want: Want) -> (TokenStream, OpCount) {
    let n = d.nq();
    let nu = d.nu();
    let need_jx = matches!(want, Want::JacX | Want::All);
    let need_ju = matches!(want, Want::JacU | Want::All);
    let (dag, roots) = (&lowered.dag, &lowered.roots);
    // The outputs this function uses, in the order they are taken back below.
    let mut all: Vec<Id> = Vec::new();
    for i in 0..n {
        for j in 0..=i {
            all.push(roots.m[i][j]);
        }
    }
    all.extend(&roots.r);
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
    let Emitted { stmts, outputs, mut ops, vars } = emit(dag, &all);
    let mut it = outputs.into_iter();
    let mut mtok = vec![vec![quote!(); n]; n];
    for (i, row) in mtok.iter_mut().enumerate() {
        for cell in row.iter_mut().take(i + 1) {
            *cell = it.next().unwrap();
        }
    }
    let rtok: Vec<TokenStream> = (0..n).map(|_| it.next().unwrap()).collect();
    let mut dmtok = vec![vec![vec![quote!(); n]; n]; if need_jx { n } else { 0 }];
    for k in dmtok.iter_mut() {
        for row in k.iter_mut() {
            for cell in row.iter_mut() {
                *cell = it.next().unwrap();
            }
        }
    }
    let mut take = |rows: usize, cols: usize| -> Vec<Vec<TokenStream>> {
        (0..rows).map(|_| (0..cols).map(|_| it.next().unwrap()).collect()).collect()
    };
    let drq = if need_jx { take(n, n) } else { vec![] };
    let drqd = if need_jx { take(n, n) } else { vec![] };
    let bqt = if need_ju { take(n, nu) } else { vec![] };
    // Bind M's lower triangle and r to locals.
    let mut body = bindings(d, &vars, false);
    body.extend(stmts);
    for (i, row) in mtok.iter().enumerate() {
        for (j, t) in row.iter().enumerate().take(i + 1) {
            let name = format_ident!("m{}_{}", i, j);
            body.push(quote!(let #name = #t;));
        }
    }
    let mref = |i: usize, j: usize| {
        let name = format_ident!("m{}_{}", i.max(j), i.min(j));
        quote!(#name)
    };
    let mut chol = Chol::new(n, &mref, &mut ops);
    let qdd = chol.solve(&rtok, &mut ops);
    let mut jx_cols: Vec<Vec<proc_macro2::Ident>> = Vec::new();
    // From LOOP_SOLVE_MIN_NQ coordinates on, the 2N right-hand sides of the
    // Jacobian are solved by loops over all columns at once
    // (`m::cholesky_solve_rows`, vectorized across the columns)
    // rather than unrolled: 2N·N² straight-line statements would dominate
    // the code and its compile time, and a loop is as fast there.
    let looped = need_jx && n >= LOOP_SOLVE_MIN_NQ;
    // Entry i of the right-hand side for ∂q̈/∂q_k: ∂r_i/∂q_k − Σ_j (∂M_ij/∂q_k) q̈_j.
    let dq_rhs = |i: usize, k: usize, ops: &mut OpCount| -> TokenStream {
        let base = &drq[i][k];
        let terms: Vec<TokenStream> = (0..n)
            .filter(|&j| !d.dmass_dq[k][i][j].is_zero())
            .map(|j| {
                let (dmij, qj) = (&dmtok[k][i][j], &qdd[j]);
                ops.muls += 1;
                ops.adds += 1;
                quote!(- (#dmij) * #qj)
            })
            .collect();
        quote!((#base) #(#terms)*)
    };
    let mut jx_loop = quote!();
    if looped {
        // rows[i][c]: entry i of right-hand side c (c < N: ∂/∂q_c, else ∂/∂q̇_(c−N)).
        let mut rows: Vec<Vec<TokenStream>> = vec![Vec::new(); n];
        for (i, row) in rows.iter_mut().enumerate() {
            for k in 0..n {
                row.push(dq_rhs(i, k, &mut ops));
            }
            for k in 0..n {
                row.push(drqd[i][k].clone());
            }
        }
        let rows: Vec<TokenStream> = rows.iter().map(|r| quote!([#(#r),*])).collect();
        // Per solve: n(n − 1) multiply-adds and 2n divisions.
        ops.muls += 2 * n * n * (n - 1);
        ops.adds += 2 * n * n * (n - 1);
        ops.divs += 2 * n * 2 * n;
        let lrows: Vec<TokenStream> = (0..n)
            .map(|i| {
                let cells: Vec<TokenStream> = (0..n).map(|j| if j <= i { let l = Chol::l(i, j); quote!(#l) } else { quote!(0.0) }).collect();
                quote!([#(#cells),*])
            })
            .collect();
        jx_loop = quote! {
            let chol_l: [[f64; NQ]; NQ] = [#(#lrows),*];
            let mut rows: [[f64; NX]; NQ] = [#(#rows),*];
            m::cholesky_solve_rows(&chol_l, &mut rows);
            let mut jx = [[0.0f64; NX]; NX];
            for i in 0..NQ {
                jx[i][NQ + i] = 1.0;
                jx[NQ + i] = rows[i];
            }
        };
    }
    if need_jx && !looped {
        // ∂q̈/∂q_k = M⁻¹(∂r/∂q_k − (∂M/∂q_k) q̈).
        for k in 0..n {
            let b: Vec<TokenStream> = (0..n).map(|i| dq_rhs(i, k, &mut ops)).collect();
            jx_cols.push(chol.solve(&b, &mut ops));
        }
        for k in 0..n {
            let b: Vec<TokenStream> = (0..n).map(|i| drqd[i][k].clone()).collect();
            jx_cols.push(chol.solve(&b, &mut ops));
        }
    }
    let mut ju_cols = Vec::new();
    if need_ju {
        for j in 0..nu {
            let b: Vec<TokenStream> = (0..n).map(|i| bqt[i][j].clone()).collect();
            ju_cols.push(chol.solve(&b, &mut ops));
        }
    }
    body.extend(chol.stmts);
    let nx = 2 * n;
    let qd_idx: Vec<proc_macro2::Literal> = (n..nx).map(proc_macro2::Literal::usize_unsuffixed).collect();
    let rhs_out = quote!([#(x[#qd_idx],)* #(#qdd),*]);
    let jx_out = if looped { quote!(jx) } else if need_jx { state_matrix(n, &jx_cols) } else { quote!() };
    let ju_out = if need_ju { input_matrix(n, &ju_cols) } else { quote!() };
    let ret = match want {
        Want::Rhs => rhs_out,
        Want::JacX => jx_out,
        Want::JacU => ju_out,
        Want::All => quote!((#rhs_out, #jx_out, #ju_out)),
    };
    (body_block(body, quote!(#jx_loop #ret)), ops)
}

/// A function body: `stmts` (split into blocks when long, see [`crate::chunk`]) then `tail`.
fn body_block(stmts: Vec<TokenStream>, tail: TokenStream) -> TokenStream {
    let stmts = crate::chunk::chunk_lets(stmts, &[&tail]);
    quote!(#(#stmts)* #tail)
}

/// A function body that evaluates scalar roots and returns them in `shape`.
fn simple_body(d: &Derivation, exprs: &[Expr], q_only: bool) -> (Vec<TokenStream>, Vec<TokenStream>, OpCount) {
    let mut dag = Dag::new(&d.definitions, &param_names(d));
    let roots: Vec<Id> = exprs.iter().map(|e| dag.lower(e)).collect();
    let Emitted { stmts, outputs, ops, vars } = emit(&dag, &roots);
    let mut body = bindings(d, &vars, q_only);
    body.extend(stmts);
    (body, outputs, ops)
}

fn param_names(d: &Derivation) -> Vec<String> {
    d.model.parameters.iter().map(|p| p.name.clone()).collect()
}

fn doc_lines(text: &str) -> Vec<TokenStream> {
    text.lines().map(|l| {
        let l = format!(" {l}");
        quote!(#[doc = #l])
    }).collect()
}

/// A readable formula for a doc comment, shortened if very long.
fn formula(e: &Expr) -> String {
    // A long sum is printed only as far as the doc comment shows it (the
    // printed terms of the first k summands are a prefix of the whole):
    // large models have formulas of megabytes.
    let s = match e {
        Expr::Add(v) => {
            let (mut k, mut len) = (0, 0);
            while k < v.len() && len <= 800 {
                len += v[k].to_string().len() + 3;
                k += 1;
            }
            let head = if k < v.len() { Expr::add(v[..k].to_vec()).to_string() } else { String::new() };
            if head.len() > 600 { head } else { e.to_string() }
        }
        _ => e.to_string(),
    };
    if s.len() > 600 { format!("{}… ({} nodes in all)", &s[..s.char_indices().take(600).last().map(|(i, _)| i).unwrap_or(0)], e.size()) } else { s }
}

/// From this many coordinates on, the Jacobian's columns are solved in a
/// loop (see `dynamics_body`).
pub const LOOP_SOLVE_MIN_NQ: usize = 6;

/// From this many coordinates on, `jacobian_x` calls `rhs_and_jacobians`
/// instead of repeating its code (see `module_tokens`).
pub const SHARED_JACOBIAN_MIN_NQ: usize = 6;

/// Tokens of the module for one model.
///
/// Function bodies are not in the tokens: each body is a marker identifier
/// `__lagrangen_body_<k>` (model names start with a letter, so it cannot
/// collide) and the k-th entry of the returned bodies, which
/// [`crate::print`] prints directly.
pub fn module_tokens(d: &Derivation) -> (TokenStream, Vec<TokenStream>) {
    let n = d.nq();
    let nu = d.nu();
    let nx = 2 * n;
    let mut items = Vec::new();
    let mut bodies: Vec<TokenStream> = Vec::new();
    let mut hole = |b: TokenStream| {
        let m = format_ident!("__lagrangen_body_{}", bodies.len());
        bodies.push(b);
        quote!(#m)
    };

    // Params.
    let fields: Vec<TokenStream> = d
        .model
        .parameters
        .iter()
        .map(|p| {
            let name = ident(&p.name);
            let doc = format!(" {} [{}]", if p.description.is_empty() { &p.name } else { &p.description }, p.unit);
            quote!(#[doc = #doc] pub #name: f64,)
        })
        .collect();
    let defaults: Vec<TokenStream> = d
        .model
        .parameters
        .iter()
        .map(|p| {
            let name = ident(&p.name);
            let v = proc_macro2::Literal::f64_unsuffixed(p.value);
            quote!(#name: #v,)
        })
        .collect();
    let state_doc = {
        let mut s = String::from(" The state is x = [");
        let names: Vec<String> = d.q.iter().chain(&d.qd).cloned().collect();
        s.push_str(&names.join(", "));
        s.push_str("] and the input u = [");
        s.push_str(&d.u.join(", "));
        s.push(']');
        s
    };
    let coord_docs: Vec<TokenStream> = d.model.coordinates.iter().map(|c| {
        let l = format!(" - `{}` [{}]: {}; `{}` [{}/s]", c.name, c.unit, c.description, c.velocity(), c.unit);
        quote!(#[doc = #l])
    }).chain(d.model.inputs.iter().map(|u| {
        let l = format!(" - input `{}` [{}]: {}", u.name, u.unit, u.description);
        quote!(#[doc = #l])
    })).collect();
    let (nl, nxl, nul) = (
        proc_macro2::Literal::usize_unsuffixed(n),
        proc_macro2::Literal::usize_unsuffixed(nx),
        proc_macro2::Literal::usize_unsuffixed(nu),
    );
    items.push(quote! {
        /// Number of generalized coordinates.
        pub const NQ: usize = #nl;
        /// Number of states, 2·NQ: the coordinates, then their velocities.
        ///
        #[doc = #state_doc]
        #(#coord_docs)*
        pub const NX: usize = #nxl;
        /// Number of inputs.
        pub const NU: usize = #nul;

        /// The model parameters, in SI units. `Default` gives the values of the model file.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Params { #(#fields)* }

        impl Default for Params {
            fn default() -> Self { Params { #(#defaults)* } }
        }

    });

    // mass_matrix.
    let mexprs: Vec<Expr> = (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).map(|(i, j)| d.mass_matrix[i][j].clone()).collect();
    let (body, outs, ops) = simple_body(d, &mexprs, true);
    let rows: Vec<TokenStream> = (0..n).map(|i| { let c = &outs[i * n..(i + 1) * n]; quote!([#(#c),*]) }).collect();
    let doc = doc_lines(&format!(
        "The mass matrix M(q), symmetric positive definite, in kg·m² for angles (kg for lengths).\n\nM[0][0] = {}\n\n{}",
        formula(&d.mass_matrix[0][0]),
        ops.doc()
    ));
    let blk = body_block(body, quote!([#(#rows),*]));
    let h = hole(blk);
    items.push(quote! {
        #(#doc)*
        #[allow(unused_variables, clippy::all)]
        pub fn mass_matrix(q: &[f64; NQ], p: &Params) -> [[f64; NQ]; NQ] { #h }
    });

    // energy.
    let (body, outs, ops) = simple_body(d, &[d.energy.clone()], false);
    let e0 = &outs[0];
    let doc = doc_lines(&format!("The total energy E = T + V, J (kinetic plus gravity and springs).\n\n{}", ops.doc()));
    let blk = body_block(body, quote!(#e0));
    let h = hole(blk);
    items.push(quote! {
        #(#doc)*
        #[allow(unused_variables, clippy::all)]
        pub fn energy(x: &[f64; NX], p: &Params) -> f64 { #h }
    });

    // Dynamics.
    let q_formula = if let Some(c) = &d.closed_form { format!("q̈ = {}", formula(&c.qdd)) } else { "q̈ = M⁻¹(Q − h), solved by an unrolled Cholesky factorization".into() };
    let lowered = lower_dynamics(d);
    let (body, ops) = dynamics_body(d, &lowered, Want::Rhs);
    let doc = doc_lines(&format!(
        "The state-space right-hand side f(x, u) = [q̇, q̈] of M(q)·q̈ + h(q, q̇) = Q(q, u), in SI units per second.\n\n{q_formula}\n\nh = {}\n\nQ = {}\n\nThe mass matrix must be positive definite at x (it is, wherever the model's geometry is valid); elsewhere the result is NaN. {}",
        d.bias.iter().map(formula).collect::<Vec<_>>().join("; "),
        d.gen_forces.iter().map(formula).collect::<Vec<_>>().join("; "),
        ops.doc()
    ));
    let h = hole(body);
    items.push(quote! {
        #(#doc)*
        #[allow(unused_variables, clippy::all)]
        pub fn rhs(x: &[f64; NX], u: &[f64; NU], p: &Params) -> [f64; NX] { #h }
    });
    // From SHARED_JACOBIAN_MIN_NQ coordinates on, jacobian_x is the middle
    // result of rhs_and_jacobians: it needs nearly all of its work anyway,
    // and one copy of the largest function halves the code to compile.
    let shared = d.nq() >= SHARED_JACOBIAN_MIN_NQ;
    let all = dynamics_body(d, &lowered, Want::All);
    let (body, ops) = if shared { (quote!(rhs_and_jacobians(x, u, p).1), all.1) } else { dynamics_body(d, &lowered, Want::JacX) };
    let doc = doc_lines(&format!(
        "The Jacobian ∂f/∂x, row-major: `[i][j]` is ∂f_i/∂x_j. The q̈ rows are M⁻¹(∂(Q − h)/∂q − (∂M/∂q)·q̈) and M⁻¹·∂(Q − h)/∂q̇, exact (no finite differences).{}\n\n{}",
        if shared { " Computed by `rhs_and_jacobians` (this model is large enough that one copy of that code is worth more than the few operations of f and ∂f/∂u saved)." } else { "" },
        ops.doc()
    ));
    let h = hole(body);
    items.push(quote! {
        #(#doc)*
        #[allow(unused_variables, clippy::all)]
        pub fn jacobian_x(x: &[f64; NX], u: &[f64; NU], p: &Params) -> [[f64; NX]; NX] { #h }
    });
    let (body, ops) = dynamics_body(d, &lowered, Want::JacU);
    let doc = doc_lines(&format!("The Jacobian ∂f/∂u, row-major: `[i][j]` is ∂f_i/∂u_j; the q̈ rows are M⁻¹·∂Q/∂u.\n\n{}", ops.doc()));
    let h = hole(body);
    items.push(quote! {
        #(#doc)*
        #[allow(unused_variables, clippy::all)]
        pub fn jacobian_u(x: &[f64; NX], u: &[f64; NU], p: &Params) -> [[f64; NU]; NX] { #h }
    });
    let (body, ops) = all;
    let doc = doc_lines(&format!("`rhs`, `jacobian_x` and `jacobian_u` at once, sharing all their common work.\n\n{}", ops.doc()));
    let h = hole(body);
    items.push(quote! {
        #(#doc)*
        #[allow(unused_variables, clippy::all)]
        pub fn rhs_and_jacobians(x: &[f64; NX], u: &[f64; NU], p: &Params) -> ([f64; NX], [[f64; NX]; NX], [[f64; NU]; NX]) { #h }
    });

    // Linearizations.
    for l in &d.linearizations {
        let fname = format_ident!("linearize_{}", l.name);
        let qstar = l.q.iter().map(|e| e.to_string()).collect::<Vec<_>>().join(", ");
        if let (Some(a), Some(b)) = (&l.a, &l.b) {
            let mut exprs: Vec<Expr> = a.iter().flatten().cloned().collect();
            exprs.extend(b.iter().flatten().cloned());
            let (body, outs, ops) = simple_body(d, &exprs, true);
            let arows: Vec<TokenStream> = (0..nx).map(|i| { let c = &outs[i * nx..(i + 1) * nx]; quote!([#(#c),*]) }).collect();
            let off = nx * nx;
            let brows: Vec<TokenStream> = (0..nx).map(|i| { let c = &outs[off + i * nu..off + (i + 1) * nu]; quote!([#(#c),*]) }).collect();
            let doc = doc_lines(&format!(
                "The linearization ẋ ≈ A·(x − x*) + B·u at the equilibrium `{}` (q* = [{qstar}], q̇ = 0, u = 0), from the closed form in the parameters: returns (A, B).\n\nA[{n}][0] = {}\n\n{}",
                l.name,
                formula(&a[n][0]),
                ops.doc()
            ));
            let blk = body_block(body, quote!(([#(#arows),*], [#(#brows),*])));
            let h = hole(blk);
            items.push(quote! {
                #(#doc)*
                #[allow(unused_variables, clippy::all)]
                pub fn #fname(p: &Params) -> ([[f64; NX]; NX], [[f64; NU]; NX]) { #h }
            });
        } else {
            // Closed-form M, K, C, B_q; A and B by a Cholesky solve.
            let mut exprs: Vec<Expr> = Vec::new();
            for i in 0..n { for j in 0..=i { exprs.push(l.mass[i][j].clone()); } }
            for row in l.stiffness.iter().chain(&l.damping) { exprs.extend(row.iter().cloned()); }
            for row in &l.input { exprs.extend(row.iter().cloned()); }
            let (mut body, outs, mut ops) = simple_body(d, &exprs, true);
            let mut it = outs.into_iter();
            for i in 0..n { for j in 0..=i { let t = it.next().unwrap(); let name = format_ident!("m{}_{}", i, j); body.push(quote!(let #name = #t;)); } }
            let k: Vec<Vec<TokenStream>> = (0..2 * n).map(|_| (0..n).map(|_| it.next().unwrap()).collect()).collect();
            let bq: Vec<Vec<TokenStream>> = (0..n).map(|_| (0..nu).map(|_| it.next().unwrap()).collect()).collect();
            let mref = |i: usize, j: usize| { let name = format_ident!("m{}_{}", i.max(j), i.min(j)); quote!(#name) };
            let mut chol = Chol::new(n, &mref, &mut ops);
            let kcols: Vec<Vec<proc_macro2::Ident>> = (0..2 * n).map(|c| {
                let b: Vec<TokenStream> = (0..n).map(|i| if c < n { k[i][c].clone() } else { k[n + i][c - n].clone() }).collect();
                chol.solve(&b, &mut ops)
            }).collect();
            let bcols: Vec<Vec<proc_macro2::Ident>> = (0..nu).map(|j| { let b: Vec<TokenStream> = (0..n).map(|i| bq[i][j].clone()).collect(); chol.solve(&b, &mut ops) }).collect();
            body.extend(chol.stmts);
            let (a_mat, b_mat) = (state_matrix(n, &kcols), input_matrix(n, &bcols));
            let doc = doc_lines(&format!(
                "The linearization ẋ ≈ A·(x − x*) + B·u at the equilibrium `{}` (q* = [{qstar}], q̇ = 0, u = 0): M, K = ∂(Q − h)/∂q, C = ∂(Q − h)/∂q̇ and ∂Q/∂u in closed form, A = [[0, I], [M⁻¹K, M⁻¹C]] and B = [[0], [M⁻¹∂Q/∂u]] by a Cholesky solve. Returns (A, B).\n\n{}",
                l.name, ops.doc()
            ));
            let blk = body_block(body, quote!((#a_mat, #b_mat)));
            let h = hole(blk);
            items.push(quote! {
                #(#doc)*
                #[allow(unused_variables, clippy::all)]
                pub fn #fname(p: &Params) -> ([[f64; NX]; NX], [[f64; NU]; NX]) { #h }
            });
        }
    }

    // Outputs.
    for o in &d.outputs {
        let (body, outs, ops) = simple_body(d, &[o.expr.clone()], false);
        let name = ident(&o.name);
        let v = &outs[0];
        let doc = doc_lines(&format!(
            "Output `{}`: {} [{}].\n\n{} = {}\n\n{}",
            o.name, o.description, o.unit.as_deref().unwrap_or("-"), o.name, formula(&o.expr), ops.doc()
        ));
        let blk = body_block(body, quote!(#v));
        let h = hole(blk);
        items.push(quote! {
            #(#doc)*
            #[allow(unused_variables, clippy::all)]
            pub fn #name(x: &[f64; NX], p: &Params) -> f64 { #h }
        });
    }
    (quote!(#(#items)*), bodies)
}
