//! Assembles the generated module of one model: sizes and names, `Params`,
//! the free functions on fixed-size arrays, the `outputs` and `definitions`
//! submodules, and `Model`, which implements the `Mechanism` trait
//! ([`crate::mechanism`]).
//!
//! Names at module level are fixed (`rhs`, `Params`, `NQ`, …), prefixed by
//! kind (`linearize_<equilibrium>`, `equilibrium_<equilibrium>`), or
//! underscored (`_REQUIREMENTS`); the names of outputs and definitions live
//! in their own submodules. So no model name can produce a second item of
//! one of our names.

use std::sync::atomic::{AtomicUsize, Ordering};

use lagrangen_derive::kept::KeptThread;
use lagrangen_derive::{Derivation, Expr};
use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

use crate::body::{Args, body_block, doc_lines, doc_literal, equation, formula, simple_body, state_order};
use crate::dag::{ident, lit};

use crate::dynamics::linear_state_space;
use crate::items::Items;
use crate::state_space::{Carried, Shared, jacobian_is_shared, jacobian_u, jacobian_x, rhs, rhs_and_jacobians};

fn usize_lit(n: usize) -> Literal {
    Literal::usize_unsuffixed(n)
}

/// A `_rt::Variable` literal.
fn variable(name: &str, unit: &str, description: &str) -> TokenStream {
    quote!(_rt::Variable { name: #name, unit: #unit, description: #description })
}

/// One section of the module: a run of its top-level items, with the
/// bodies of their functions. Sections depend on each other only through
/// [`Shared`], so [`module_lines`] builds and prints them on separate
/// threads.
type Section = fn(&Shared, &mut Items);

/// The sections of the module, in file order.
const SECTIONS: [Section; 13] = [
    |s, it| imports(s.d, it),
    |s, it| sizes_and_names(s.d, it),
    |s, it| params(s.d, it),
    |s, it| requirements(s.d, it),
    |s, it| mass_and_energy(s.d, it),
    rhs,
    jacobian_x,
    jacobian_u,
    rhs_and_jacobians,
    |s, it| linearizations(s.d, it),
    |s, it| outputs(s.d, it),
    |s, it| definitions(s.d, it),
    |s, it| model(s.d, it),
];

/// Where `jacobian_x` and `rhs_and_jacobians` are in [`SECTIONS`].
const JACOBIAN_X: usize = 6;
const RHS_AND_JACOBIANS: usize = 8;

/// The order in which [`module_lines`] takes sections (indices into
/// [`SECTIONS`]). First `rhs_and_jacobians`, the costliest, whose thread
/// also lowers the dynamics' DAG; meanwhile the other thread takes the
/// sections that do not need that DAG, the linearizations first; then the
/// other three dynamics functions, `jacobian_x` last where it only calls
/// `rhs_and_jacobians` (it waits for that function's operation count).
/// So neither thread waits while the other has work it could share.
fn schedule(jacobian_shared: bool) -> [usize; 13] {
    if jacobian_shared {
        [RHS_AND_JACOBIANS, 9, 4, 12, 2, 1, 10, 11, 3, 0, 5, 7, JACOBIAN_X]
    } else {
        [RHS_AND_JACOBIANS, 9, 4, 12, 2, 1, 10, 11, 3, 0, JACOBIAN_X, 5, 7]
    }
}

/// The stack of a section-building thread, bytes: as the main thread's
/// (8 MiB), so that a model that prints on one thread prints on two.
/// Virtual memory: only the pages used are committed.
const SECTION_STACK_BYTES: usize = 8 << 20;

/// The thread that builds sections beside the caller's, started by the
/// first module and kept for the process (see [`KeptThread`]): None on a
/// host with one core, or if it cannot start (then [`beside`] starts one
/// per call).
static EMIT_THREAD: KeptThread = KeptThread::new("lagrangen-emit", SECTION_STACK_BYTES);

/// Runs `work` on this thread and on a second one at once, and returns
/// both results (the second None on a host with one core, or if no thread
/// can start). The second is [`EMIT_THREAD`] when no other
/// module uses it, else a thread started for this call, so that modules
/// generated at the same time never wait for each other. A panic on
/// either thread is passed on.
fn beside<R: Send>(work: &(impl Fn() -> R + Sync)) -> (R, Option<R>) {
    if let Some((pool, _in_use)) = EMIT_THREAD.take() {
        let theirs = std::sync::Mutex::new(None);
        let mut mine = None;
        pool.in_place_scope(|s| {
            s.spawn(|_| *theirs.lock().unwrap_or_else(|e| e.into_inner()) = Some(work()));
            mine = Some(work());
        });
        let mine = mine.expect("in_place_scope runs its closure");
        return (mine, theirs.into_inner().unwrap_or_else(|e| e.into_inner()));
    }
    if !std::thread::available_parallelism().is_ok_and(|n| n.get() >= 2) {
        return (work(), None);
    }
    std::thread::scope(|s| {
        // If the second thread cannot start, this one does all the work.
        let other = std::thread::Builder::new().stack_size(SECTION_STACK_BYTES).spawn_scoped(s, work).ok();
        let mine = work();
        let theirs = other.map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)));
        (mine, theirs)
    })
}

/// Tokens of the module for one model, and the bodies of its functions
/// (see [`Items`]).
pub fn module_tokens(d: &Derivation) -> (TokenStream, Vec<TokenStream>) {
    let shared = Shared::new(d);
    let mut it = Items::new();
    let mut parts: Vec<(usize, Items)> = Vec::new();
    for k in schedule(jacobian_is_shared(d)) {
        let mut part = Items::new();
        SECTIONS[k](&shared, &mut part);
        parts.push((k, part));
    }
    parts.sort_by_key(|(k, _)| *k);
    for (_, part) in parts {
        for item in part.items {
            // Renumber the part's body markers into the whole.
            it.items.push(renumber(item, it.bodies.len()));
        }
        it.bodies.extend(part.bodies);
    }
    let Items { items, bodies } = it;
    (quote!(#(#items)*), bodies)
}

/// `ts` with each body marker k made k + `by`.
fn renumber(ts: TokenStream, by: usize) -> TokenStream {
    use proc_macro2::{Group, TokenTree};
    ts.into_iter()
        .map(|t| match t {
            _ if by == 0 => t,
            TokenTree::Group(g) => {
                let mut n = Group::new(g.delimiter(), renumber(g.stream(), by));
                n.set_span(g.span());
                TokenTree::Group(n)
            }
            t => match crate::items::body_index(&t) {
                Some(k) => TokenTree::Ident(crate::items::body_marker(k + by)),
                None => t,
            },
        })
        .collect()
}

/// The lines of the module for one model: [`module_tokens`] printed by
/// [`crate::items::file_lines`], the same text, but each section built and
/// printed on its own, on up to two threads (the host's parallelism
/// permitting; token streams stay on the thread that made them, only lines
/// cross). The instructions executed are about the same as on one thread;
/// the wall time is that of the busier thread.
///
/// Code generation never calls symbolica: the native algebra that it uses
/// ([`lagrangen_derive::Expr`]'s arithmetic, `split_fraction`, monomials)
/// runs on any thread, and the symbolic engine has its own thread.
pub fn module_lines(d: &Derivation) -> Vec<String> {
    join(section_lines(&Shared::new(d), |_| true))
}

/// Where the linearizations are in [`SECTIONS`]: the one section that
/// needs `Derivation::linearizations`.
const LINEARIZATIONS: usize = 9;

/// Sections of a module printed from a derivation whose linearization is
/// still being computed ([`lagrangen_derive::derive_beside`]), and what
/// they computed on the way (the dynamics' DAG); [`Partial::finish`]
/// prints the rest, the linearizations' among them.
pub struct Partial {
    done: Vec<(usize, Vec<String>)>,
    carried: Carried,
}

impl Partial {
    /// Sections of `d`'s module but [`LINEARIZATIONS`] (`d` may be without
    /// its linearizations), in [`schedule`]'s order (the dynamics' DAG and
    /// `rhs_and_jacobians` first, the longest chain), on this thread alone,
    /// while the engine's thread has the other core, until `stop()`.
    pub fn new(d: &Derivation, stop: &dyn Fn() -> bool) -> Partial {
        let shared = Shared::new(d);
        let mut done = Vec::new();
        for k in schedule(jacobian_is_shared(d)) {
            if k == LINEARIZATIONS {
                continue;
            }
            if stop() {
                break;
            }
            done.push((k, print_section(&shared, k)));
        }
        Partial { done, carried: shared.carry() }
    }

    /// The lines of the module: these sections and the others from `d`,
    /// the same derivation now linearized, on up to two threads; the text
    /// of [`module_lines`].
    pub fn finish(self, d: &Derivation) -> Vec<String> {
        let Partial { mut done, carried } = self;
        let printed: Vec<usize> = done.iter().map(|(k, _)| *k).collect();
        done.extend(section_lines(&Shared::resume(d, carried), |k| !printed.contains(&k)));
        join(done)
    }
}

/// The sections' lines in file order.
fn join(mut done: Vec<(usize, Vec<String>)>) -> Vec<String> {
    done.sort_unstable_by_key(|(k, _)| *k);
    done.into_iter().flat_map(|(_, lines)| lines).collect()
}

/// The lines of section `k`.
fn print_section(shared: &Shared, k: usize) -> Vec<String> {
    let mut it = Items::new();
    SECTIONS[k](shared, &mut it);
    let Items { items, bodies } = it;
    crate::items::file_lines(items.into_iter().collect(), &bodies)
}

/// The lines of the sections `k` for which `wanted(k)`, in no particular
/// order, built on up to two threads ([`beside`]).
fn section_lines(shared: &Shared, wanted: impl Fn(usize) -> bool) -> Vec<(usize, Vec<String>)> {
    let d = shared.d;
    let order: Vec<usize> = schedule(jacobian_is_shared(d)).into_iter().filter(|&k| wanted(k)).collect();
    let next = AtomicUsize::new(0);
    let work = || {
        let mut done = Vec::new();
        loop {
            let Some(&k) = order.get(next.fetch_add(1, Ordering::Relaxed)) else { return done };
            done.push((k, print_section(shared, k)));
        }
    };
    let (mut done, theirs) = beside(&work);
    done.extend(theirs.into_iter().flatten());
    done
}

/// The imports of the run-time crate and its maths. `::lagrangen_runtime`
/// is an extern crate path, which no module of a model can shadow.
fn imports(_: &Derivation, it: &mut Items) {
    it.items.push(quote! {
        #[allow(unused_imports)]
        use ::lagrangen_runtime as _rt;
        #[allow(unused_imports)]
        use _rt::math as _m;
    });
}

/// `Model`, which implements the `Mechanism` trait.
fn model(d: &Derivation, it: &mut Items) {
    it.items.push(crate::mechanism::model_impl(d));
}

/// `NQ`, `NX`, `NU` and the name tables `COORDINATES`, `STATES`, `INPUTS`,
/// `PARAMETERS`, `OUTPUTS`, `EQUILIBRIA`.
fn sizes_and_names(d: &Derivation, it: &mut Items) {
    let n = d.nq();
    let (nl, nxl, nul) = (usize_lit(n), usize_lit(2 * n), usize_lit(d.nu()));
    let m = &d.model;
    let coords: Vec<TokenStream> = m.coordinates.iter().map(|c| variable(&c.name, &c.unit, &c.description)).collect();
    let states: Vec<TokenStream> = m
        .coordinates
        .iter()
        .map(|c| variable(&c.name, &c.unit, &c.description))
        .chain(m.coordinates.iter().map(|c| {
            variable(&c.velocity(), &format!("{}/s", c.unit), &format!("velocity of {}", c.name))
        }))
        .collect();
    let inputs: Vec<TokenStream> = m.inputs.iter().map(|u| variable(&u.name, &u.unit, &u.description)).collect();
    let params: Vec<TokenStream> = m.parameters.iter().map(|p| variable(&p.name, &p.unit, &p.description)).collect();
    let outs: Vec<TokenStream> =
        d.outputs.iter().map(|o| variable(&o.name, o.unit.as_deref().unwrap_or(""), &o.description)).collect();
    let eqs: Vec<TokenStream> = m.equilibria.iter().map(|e| variable(&e.name, "", &e.description)).collect();
    let (npl, nol, nel) = (usize_lit(params.len()), usize_lit(outs.len()), usize_lit(eqs.len()));
    let coord_names: Vec<&str> = m.coordinates.iter().map(|c| c.name.as_str()).collect();
    let param_names: Vec<&str> = m.parameters.iter().map(|p| p.name.as_str()).collect();
    let order = doc_lines(&format!("The state and input order: {}.", state_order(d)));
    let outputs_doc = doc_literal(if d.outputs.is_empty() {
        " The named outputs (this model has none)."
    } else {
        " The named outputs: the functions of [`outputs`], in the model file's order."
    });
    it.items.push(quote! {
        /// Number of generalized coordinates.
        pub const NQ: usize = #nl;
        /// Number of states, 2·NQ: the coordinates, then their velocities.
        ///
        #(#order)*
        pub const NX: usize = #nxl;
        /// Number of inputs.
        pub const NU: usize = #nul;
        /// The generalized coordinates q, in the order of the state.
        pub const COORDINATES: [_rt::Variable<'static>; NQ] = [#(#coords),*];
        /// The state x = [q, q̇]: the coordinates, then their velocities.
        pub const STATES: [_rt::Variable<'static>; NX] = [#(#states),*];
        /// The inputs u.
        pub const INPUTS: [_rt::Variable<'static>; NU] = [#(#inputs),*];
        /// The parameters: the fields of [`Params`], in the model file's order.
        pub const PARAMETERS: [_rt::Variable<'static>; #npl] = [#(#params),*];
        #[doc = #outputs_doc]
        pub const OUTPUTS: [_rt::Variable<'static>; #nol] = [#(#outs),*];
        /// The named equilibria (q̇ = 0, u = 0), with `equilibrium_<name>` and `linearize_<name>` each.
        pub const EQUILIBRIA: [_rt::Variable<'static>; #nel] = [#(#eqs),*];
        const _COORDINATE_NAMES: [&str; NQ] = [#(#coord_names),*];
        const _PARAMETER_NAMES: [&str; #npl] = [#(#param_names),*];
    });
}

/// `Params`: the struct, `Default`, by-name `get`/`set`, `validate`, and
/// the `Parameters` impl.
fn params(d: &Derivation, it: &mut Items) {
    let m = &d.model;
    let fields: Vec<TokenStream> = m
        .parameters
        .iter()
        .map(|p| {
            let name = ident(&p.name);
            let what = if p.description.is_empty() { p.name.as_str() } else { p.description.as_str() };
            let doc = doc_literal(&format!(" {what}, in `{}` (model file: {}).", p.unit, p.value));
            quote!(#[doc = #doc] pub #name: f64,)
        })
        .collect();
    let defaults: Vec<TokenStream> = m
        .parameters
        .iter()
        .map(|p| {
            let name = ident(&p.name);
            let v = lit(p.value);
            quote!(#name: #v,)
        })
        .collect();
    let names: Vec<&str> = m.parameters.iter().map(|p| p.name.as_str()).collect();
    let fids: Vec<proc_macro2::Ident> = names.iter().map(|n| ident(n)).collect();
    let (get_body, set_body, finite) = if names.is_empty() {
        (
            quote!(let _ = name; None),
            quote!(let _ = (name, value); Err(_rt::ParamError::Unknown { valid: &_PARAMETER_NAMES })),
            quote!(),
        )
    } else {
        (
            quote!(match name { #(#names => Some(self.#fids),)* _ => None }),
            quote! {
                let (name, slot): (&'static str, &mut f64) = match name {
                    #(#names => (#names, &mut self.#fids),)*
                    _ => return Err(_rt::ParamError::Unknown { valid: &_PARAMETER_NAMES }),
                };
                if !value.is_finite() {
                    return Err(_rt::ParamError::NotFinite { name, value });
                }
                *slot = value;
                Ok(())
            },
            quote! {
                for (name, value) in [#((#names, self.#fids)),*] {
                    if !value.is_finite() {
                        return Err(_rt::ParamError::NotFinite { name, value });
                    }
                }
            },
        )
    };
    let reqs = if m.requirements.is_empty() {
        quote!()
    } else {
        quote! {
            for ((expr, message), value) in _REQUIREMENTS.iter().zip(_requirements(self)) {
                if value > 0.0 {
                    continue;
                }
                return Err(_rt::ParamError::Requirement { expr, value, message });
            }
        }
    };
    let ranges: Vec<TokenStream> = m
        .coordinates
        .iter()
        .map(|c| {
            let (lo, hi) = c.sample_range();
            let (lo, hi) = (lit(lo), lit(hi));
            quote!([#lo, #hi])
        })
        .collect();
    let state = doc_lines(&format!("At the model file's values it passes. The domain samples are those of the derivation's own check, over the ranges in [`COORDINATES`] order: {}.", ranges_doc(d)));
    it.items.push(quote! {
        /// The model parameters, in SI units. `Default` gives the model file's
        /// values. Changing them needs no regeneration: `Params` is a run-time
        /// value; only a change of structure (bodies, coordinates,
        /// expressions) does.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Params { #(#fields)* }

        impl Default for Params {
            fn default() -> Self { Params { #(#defaults)* } }
        }

        /// The coordinates' ranges `[low, high]` of the domain check (a full
        /// turn for an angle without a declared range; 0 for a length
        /// without one).
        const _RANGES: [[f64; 2]; NQ] = [#(#ranges),*];

        impl Params {
            /// The value of parameter `name`, in its SI unit; `None` if the model has no such parameter.
            pub fn get(&self, name: &str) -> Option<f64> { #get_body }

            /// Sets parameter `name` to `value` (SI units). Refuses an unknown name
            /// ([`ParamError::Unknown`](_rt::ParamError::Unknown)) and a value that
            /// is not finite; [`Params::validate`] checks the values together.
            pub fn set(&mut self, name: &str, value: f64) -> Result<(), _rt::ParamError<NQ>> { #set_body }

            /// Checks the values together: every parameter finite, each
            /// `[[requirement]]` of the model file (with its message), and the
            /// real domain of the equations over the coordinates' ranges: a
            /// finite, positive definite mass matrix and a finite right-hand
            /// side (at q̇ = 0.7, u = 0) at every sample. The dynamics functions
            /// never check; outside the domain they return NaN.
            ///
            #(#state)*
            pub fn validate(&self) -> Result<(), _rt::ParamError<NQ>> {
                #finite
                #reqs
                _rt::domain::check(_RANGES, &_COORDINATE_NAMES, |q| mass_matrix(q, self), |x| rhs(x, &[0.0; NU], self))
            }
        }

        impl _rt::Parameters for Params {
            type Error = _rt::ParamError<NQ>;
            fn get(&self, name: &str) -> Option<f64> { Params::get(self, name) }
            fn set(&mut self, name: &str, value: f64) -> Result<(), Self::Error> { Params::set(self, name, value) }
            fn validate(&self) -> Result<(), Self::Error> { Params::validate(self) }
        }
    });
}

/// The ranges of the domain check, for the doc of `validate`.
fn ranges_doc(d: &Derivation) -> String {
    d.model
        .coordinates
        .iter()
        .map(|c| {
            let (lo, hi) = c.sample_range();
            format!("`{}` ∈ [{lo:.6}, {hi:.6}] {}", c.name, c.unit)
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// `_REQUIREMENTS` and `_requirements(p)`: the values of the model file's
/// `[[requirement]]` expressions, each of which must be > 0.
fn requirements(d: &Derivation, it: &mut Items) {
    let reqs = &d.model.requirements;
    if reqs.is_empty() {
        return;
    }
    let exprs: Vec<Expr> = reqs.iter().map(|r| r.src.expr.clone()).collect();
    let s = simple_body(d, &exprs, Args::P, false);
    let outs = &s.outputs;
    let blk = body_block(Args::P, s.stmts, quote!([#(#outs),*]));
    let h = it.hole(blk);
    let k = usize_lit(reqs.len());
    let pairs: Vec<TokenStream> = reqs
        .iter()
        .map(|r| {
            let (e, msg) = (r.src.text.as_str(), r.message.as_str());
            quote!((#e, #msg))
        })
        .collect();
    it.items.push(quote! {
        /// The model file's requirements: (`expr`, message); each `expr > 0`.
        const _REQUIREMENTS: [(&str, &str); #k] = [#(#pairs),*];
        /// The value of each requirement's expression at `p`.
        fn _requirements(p: &Params) -> [f64; #k] { #h }
    });
}

fn mass_and_energy(d: &Derivation, it: &mut Items) {
    let n = d.nq();
    let mexprs: Vec<Expr> = (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).map(|(i, j)| d.mass_matrix[i][j].clone()).collect();
    let s = simple_body(d, &mexprs, Args::Q, false);
    let rows: Vec<TokenStream> = (0..n)
        .map(|i| {
            let c = &s.outputs[i * n..(i + 1) * n];
            quote!([#(#c),*])
        })
        .collect();
    let qs = d.q.join(", ");
    let doc = doc_lines(&format!(
        "The mass matrix M(q), symmetric positive definite, in SI units: kg·m² between angles, kg between lengths, kg·m between an angle and a length. `q = [{qs}]`.\n\n{}\n\n{}",
        equation("M[0][0]", &d.mass_matrix[0][0]),
        s.ops.doc()
    ));
    let blk = body_block(Args::Q, s.stmts, quote!([#(#rows),*]));
    let h = it.hole(blk);
    it.items.push(quote! {
        #(#doc)*
        pub fn mass_matrix(q: &[f64; NQ], p: &Params) -> [[f64; NQ]; NQ] { #h }
    });

    let s = simple_body(d, std::slice::from_ref(&d.energy), Args::X, true);
    let e0 = &s.outputs[0];
    let doc = doc_lines(&format!(
        "The total energy E = T + V at x, in J: kinetic energy plus the potential of gravity and springs. {}.\n\n{}",
        state_order(d),
        s.ops.doc()
    ));
    let blk = body_block(Args::X, s.stmts, quote!(#e0));
    let h = it.hole(blk);
    it.items.push(quote! {
        #(#doc)*
        pub fn energy(x: &[f64; NX], p: &Params) -> f64 { #h }
    });
}

/// `equilibrium_<name>(p)` and `linearize_<name>(p)` for each equilibrium.
fn linearizations(d: &Derivation, it: &mut Items) {
    let n = d.nq();
    let nx = 2 * n;
    let nu = d.nu();
    let order = state_order(d);
    for l in &d.linearizations {
        let qstar = l.q.iter().map(|e| e.to_string()).collect::<Vec<_>>().join(", ");
        let s = simple_body(d, &l.q, Args::P, false);
        let outs = &s.outputs;
        let blk = body_block(Args::P, s.stmts, quote!([#(#outs),*]));
        let h = it.hole(blk);
        let fname = format_ident!("equilibrium_{}", l.name);
        let doc = doc_lines(&format!("The coordinates q* of the equilibrium `{}`: `q* = [{qstar}]` (with q̇ = 0, u = 0).", l.name));
        it.items.push(quote! {
            #(#doc)*
            pub fn #fname(p: &Params) -> [f64; NQ] { #h }
        });
        let fname = format_ident!("linearize_{}", l.name);
        let (blk, doc) = if let (Some(a), Some(b)) = (&l.a, &l.b) {
            let mut exprs: Vec<Expr> = a.iter().flatten().cloned().collect();
            exprs.extend(b.iter().flatten().cloned());
            let s = simple_body(d, &exprs, Args::P, false);
            let arows: Vec<TokenStream> = (0..nx).map(|i| { let c = &s.outputs[i * nx..(i + 1) * nx]; quote!([#(#c),*]) }).collect();
            let off = nx * nx;
            let brows: Vec<TokenStream> = (0..nx).map(|i| { let c = &s.outputs[off + i * nu..off + (i + 1) * nu]; quote!([#(#c),*]) }).collect();
            let doc = format!(
                "The linearization ẋ ≈ A·(x − x*) + B·u at the equilibrium `{}` (`q* = [{qstar}]`, q̇ = 0, u = 0), from the closed form in the parameters: returns (A, B). {order}.\n\n{}\n\n{}",
                l.name,
                equation(&format!("A[{n}][0]"), &a[n][0]),
                s.ops.doc()
            );
            (body_block(Args::P, s.stmts, quote!(([#(#arows),*], [#(#brows),*]))), doc)
        } else {
            // Closed-form M, K, C, B_q; A and B by a Cholesky solve.
            let mut exprs: Vec<Expr> = Vec::new();
            for i in 0..n { for j in 0..=i { exprs.push(l.mass[i][j].clone()); } }
            for row in l.stiffness.iter().chain(&l.damping) { exprs.extend(row.iter().cloned()); }
            for row in &l.input { exprs.extend(row.iter().cloned()); }
            let s = simple_body(d, &exprs, Args::P, false);
            let (mut body, mut ops) = (s.stmts, s.ops);
            let mut outs = s.outputs.into_iter();
            for i in 0..n {
                for j in 0..=i {
                    let t = outs.next().expect("one output per entry");
                    let name = format_ident!("_m{}_{}", i, j);
                    body.push(quote!(let #name = #t;));
                }
            }
            let k: Vec<Vec<TokenStream>> = (0..n).map(|_| (0..n).map(|_| outs.next().expect("K")).collect()).collect();
            let c: Vec<Vec<TokenStream>> = (0..n).map(|_| (0..n).map(|_| outs.next().expect("C")).collect()).collect();
            let bq: Vec<Vec<TokenStream>> = (0..n).map(|_| (0..nu).map(|_| outs.next().expect("B_q")).collect()).collect();
            let (stmts, tail) = linear_state_space(n, k, c, bq, &mut ops);
            body.extend(stmts);
            let doc = format!(
                "The linearization ẋ ≈ A·(x − x*) + B·u at the equilibrium `{}` (`q* = [{qstar}]`, q̇ = 0, u = 0): M, K = ∂(Q − h)/∂q, C = ∂(Q − h)/∂q̇ and ∂Q/∂u in closed form, `A = [[0, I], [M⁻¹·K, M⁻¹·C]]` and `B = [[0], [M⁻¹·∂Q/∂u]]` by a Cholesky solve ({}). Returns (A, B). {order}.\n\n{}",
                l.name,
                if n < crate::dynamics::LOOP_SOLVE_MIN_NQ { "unrolled" } else { "the factor unrolled, the solves in a loop" },
                ops.doc()
            );
            (body_block(Args::P, body, tail), doc)
        };
        let doc = doc_lines(&doc);
        let h = it.hole(blk);
        it.items.push(quote! {
            #(#doc)*
            pub fn #fname(p: &Params) -> ([[f64; NX]; NX], [[f64; NU]; NX]) { #h }
        });
    }
}

/// `pub mod outputs`: one function per named output.
fn outputs(d: &Derivation, it: &mut Items) {
    if d.outputs.is_empty() {
        return;
    }
    let mut fns = Vec::new();
    let order = state_order(d);
    for o in &d.outputs {
        let s = simple_body(d, std::slice::from_ref(&o.expr), Args::X, true);
        let name = ident(&o.name);
        let v = &s.outputs[0];
        let unit = o.unit.as_deref().map(|u| format!(", in `{u}`")).unwrap_or_default();
        let doc = doc_lines(&format!(
            "Output `{}`: {}{unit}. {order}.\n\n{}\n\n{}",
            o.name,
            o.description,
            equation(&o.name, &o.expr),
            s.ops.doc()
        ));
        let blk = body_block(Args::X, s.stmts, quote!(#v));
        let h = it.hole(blk);
        fns.push(quote! {
            #(#doc)*
            pub fn #name(x: &[f64; NX], p: &Params) -> f64 { #h }
        });
    }
    it.items.push(quote! {
        /// The model's named outputs, functions of the state (in the order of
        /// [`OUTPUTS`]); in their own module, so that an output
        /// may have any name, `rhs` included.
        pub mod outputs {
            #[allow(unused_imports)]
            use super::{_m, Params, NX};
            #(#fns)*
        }
    });
}

/// `pub mod definitions`: one function per named definition.
fn definitions(d: &Derivation, it: &mut Items) {
    if d.definitions.is_empty() {
        return;
    }
    let mut fns = Vec::new();
    for (name, e) in &d.definitions {
        let s = simple_body(d, std::slice::from_ref(e), Args::Q, true);
        let v = &s.outputs[0];
        let desc = d.model.definition(name).map(|x| x.description.clone()).unwrap_or_default();
        let written = d.model.definition(name).map(|x| x.src.text.clone()).unwrap_or_default();
        let doc = doc_lines(&format!(
            "The named intermediate `{name}`{}: `{name} = {written}` in the model file, a function of `q = [{}]` and the parameters.\n\n{}",
            if desc.is_empty() { String::new() } else { format!(", {desc}") },
            d.q.join(", "),
            formula(e),
        ));
        let blk = body_block(Args::Q, s.stmts, quote!(#v));
        let h = it.hole(blk);
        let id = ident(name);
        fns.push(quote! {
            #(#doc)*
            pub fn #id(q: &[f64; NQ], p: &Params) -> f64 { #h }
        });
    }
    it.items.push(quote! {
        /// The model file's named definitions (such as β) as functions, so
        /// that the formulas in the docs that mention them can be followed.
        pub mod definitions {
            #[allow(unused_imports)]
            use super::{_m, Params, NQ};
            #(#fns)*
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Wherever the linearization's end cuts the sections printed beside
    /// it, [`Partial::finish`] gives the text of [`module_lines`]: before
    /// any section, after each number of them, and never. pendulum_8 has
    /// `jacobian_x` waiting for `rhs_and_jacobians`, which a cut after one
    /// section leaves on the two sides; the slider crank has requirements
    /// and outputs.
    #[test]
    fn sections_printed_beside_the_linearization_give_the_same_module() {
        let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
        for file in ["pendulum_8.toml", "slider_crank.toml"] {
            let model = lagrangen_derive::Model::load(models.join(file)).unwrap();
            let d = lagrangen_derive::derive(&model).unwrap();
            let want = module_lines(&d);
            let lin = print_section(&Shared::new(&d), LINEARIZATIONS);
            assert!(lin.iter().any(|l| l.starts_with("pub fn linearize_")), "{file}: LINEARIZATIONS is not the linearizations' section");
            let mut partial_d = d.clone();
            partial_d.linearizations.clear();
            for after in [0, 1, 2, 3, 5, 8, 12, usize::MAX] {
                let taken = AtomicUsize::new(0);
                let stop = || taken.fetch_add(1, Ordering::SeqCst) >= after;
                let partial = Partial::new(&partial_d, &stop);
                assert!(partial.done.iter().all(|(k, _)| *k != LINEARIZATIONS), "{file}: the linearizations need the linearized derivation");
                assert_eq!(partial.done.len(), after.min(SECTIONS.len() - 1), "{file}: stopped after {after}, a section was left out before the stop or taken after it");
                if after == 1 {
                    assert_eq!(partial.done[0].0, RHS_AND_JACOBIANS, "{file}: the longest chain first");
                }
                assert!(partial.finish(&d) == want, "{file}: stopped after {after} sections, the module differs");
            }
        }
    }

    /// While another module holds the kept thread, a module gets a thread
    /// of its own instead of waiting for the kept one; and panics on the
    /// second thread reach the caller.
    #[test]
    fn a_busy_helper_is_not_waited_for_and_panics_pass_on() {
        if !std::thread::available_parallelism().is_ok_and(|n| n.get() >= 2) {
            return;
        }
        let name = || std::thread::current().name().map(str::to_owned);
        {
            // Held here (waiting while another test holds it).
            let _busy = loop {
                match EMIT_THREAD.take() {
                    Some(t) => break t,
                    None => std::thread::sleep(std::time::Duration::from_millis(1)),
                }
            };
            let (mine, theirs) = beside(&name);
            assert_eq!(mine, name());
            let theirs = theirs.expect("a second thread");
            assert_ne!(theirs.as_deref(), Some("lagrangen-emit"), "waited for the kept thread");
            assert_ne!(theirs, mine);
        }
        let calls = AtomicUsize::new(0);
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            beside(&|| {
                if calls.fetch_add(1, Ordering::SeqCst) == 1 {
                    panic!("second");
                }
            })
        }));
        assert!(r.is_err(), "the panic of one thread is passed on");
        assert_eq!(calls.load(Ordering::SeqCst), 2);
    }

    #[test]
    fn the_schedule_takes_every_section_once_and_the_awaited_one_first() {
        for shared in [false, true] {
            let order = schedule(shared);
            let mut seen = order;
            seen.sort_unstable();
            assert_eq!(seen, std::array::from_fn(|k| k), "schedule({shared}) is not a permutation of the sections");
            let at = |k: usize| order.iter().position(|&j| j == k).unwrap();
            assert!(at(RHS_AND_JACOBIANS) < at(JACOBIAN_X), "jacobian_x would wait for a section not yet taken");
            assert_eq!(order[0], RHS_AND_JACOBIANS, "the costliest section first");
        }
        assert_eq!(SECTIONS[JACOBIAN_X] as usize, jacobian_x as Section as usize);
        assert_eq!(SECTIONS[RHS_AND_JACOBIANS] as usize, rhs_and_jacobians as Section as usize);
    }
}
