//! Assembles the generated module of one model: sizes and names, `Params`,
//! the free functions on fixed-size arrays, the drawing, the `outputs` and `definitions`
//! submodules, and `Model`, which implements the `Mechanism` trait
//! ([`crate::mechanism`]).
//!
//! Names at module level are fixed (`rhs`, `Params`, `NQ`, `SHAPES`, `drawing`, …), prefixed by
//! kind (`linearize_<equilibrium>`, `equilibrium_<equilibrium>`), or
//! underscored (`_REQUIREMENTS`); the names of outputs and definitions live
//! in their own submodules. So no model name can produce a second item of
//! one of our names.

use lagrangen_derive::{Derivation, Expr, Linearization};
use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

use crate::function::{Args, fn_block, simple_fn};
use crate::docs::{doc_lines, doc_literal, equation, formula, state_order};
use crate::dag::{ident, lit};

use crate::dynamics::linear_state_space;
use crate::items::Items;
use crate::state_space::{Shared, jacobian_is_shared, jacobian_u, jacobian_x, rhs, rhs_and_jacobians};

fn usize_lit(n: usize) -> Literal {
    Literal::usize_unsuffixed(n)
}

/// A `_rt::Variable` literal.
fn variable(name: &str, unit: &str, description: &str) -> TokenStream {
    quote!(_rt::Variable { name: #name, unit: #unit, description: #description })
}

/// One section of the module: a run of its top-level items, with the
/// blocks of their functions. Sections depend on each other only through
/// [`Shared`] (the dynamics' DAG, lowered by the first that needs it, and
/// the operation count that `jacobian_x` takes from `rhs_and_jacobians`),
/// so a strategy may build them in any order that respects
/// [`Section::waits_for`], and on any thread ([`crate::schedule`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Section {
    /// The imports of the runtime crate and its math shim.
    Imports,
    /// `NQ`, `NX`, `NU` and the name tables.
    SizesAndNames,
    /// `Params` and its impls.
    Params,
    /// The requirements' expressions.
    Requirements,
    /// `mass_matrix` and `energy`.
    MassAndEnergy,
    /// `rhs`.
    Rhs,
    /// `inverse_dynamics`.
    InverseDynamics,
    /// `jacobian_x`.
    JacobianX,
    /// `jacobian_u`.
    JacobianU,
    /// `rhs_and_jacobians`.
    RhsAndJacobians,
    /// `equilibrium_<e>` and `linearize_<e>`.
    Linearizations,
    /// The `outputs` submodule.
    Outputs,
    /// `SHAPES`, `DRAWING_LEN` and `drawing`.
    Drawing,
    /// The `definitions` submodule.
    Definitions,
    /// `Model` and its `Mechanism` impl.
    Model,
}

impl Section {
    /// Every section, in the order of the file: the one list that orders
    /// the module.
    pub const ALL: [Section; 15] = [
        Section::Imports,
        Section::SizesAndNames,
        Section::Params,
        Section::Requirements,
        Section::MassAndEnergy,
        Section::Rhs,
        Section::InverseDynamics,
        Section::JacobianX,
        Section::JacobianU,
        Section::RhsAndJacobians,
        Section::Linearizations,
        Section::Outputs,
        Section::Drawing,
        Section::Definitions,
        Section::Model,
    ];

    /// Adds the section's items to `it`.
    pub fn build(self, s: &Shared, it: &mut Items) {
        let d = s.d;
        match self {
            Section::Imports => imports(d, it),
            Section::SizesAndNames => sizes_and_names(d, it),
            Section::Params => params(d, it),
            Section::Requirements => requirements(d, it),
            Section::MassAndEnergy => mass_and_energy(d, it),
            Section::Rhs => rhs(s, it),
            Section::InverseDynamics => inverse_dynamics(d, it),
            Section::JacobianX => jacobian_x(s, it),
            Section::JacobianU => jacobian_u(s, it),
            Section::RhsAndJacobians => rhs_and_jacobians(s, it),
            Section::Linearizations => linearizations(d, &d.linearizations, it),
            Section::Outputs => outputs(d, it),
            Section::Drawing => crate::drawing::drawing_section(d, it),
            Section::Definitions => definitions(d, it),
            Section::Model => model(d, it),
        }
    }

    /// Whether the section reads `Derivation::linearizations` (the one that
    /// cannot be built while the linearization is being computed).
    pub fn needs_linearization(self) -> bool {
        self == Section::Linearizations
    }

    /// The section whose result this one waits for: from
    /// [`crate::SHARED_JACOBIAN_MIN_NQ`] coordinates on, `jacobian_x` is a
    /// call of `rhs_and_jacobians` and reports its operation count.
    pub fn waits_for(self, d: &Derivation) -> Option<Section> {
        (self == Section::JacobianX && jacobian_is_shared(d)).then_some(Section::RhsAndJacobians)
    }

    /// The section's place in the file.
    fn rank(self) -> usize {
        Section::ALL.iter().position(|&s| s == self).expect("ALL lists every section")
    }
}

/// The sections in the order a single thread builds them: file order,
/// each after the section it waits for.
fn build_order(d: &Derivation) -> Vec<Section> {
    let mut order: Vec<Section> = Vec::with_capacity(Section::ALL.len());
    for s in Section::ALL {
        for t in s.waits_for(d).into_iter().chain([s]) {
            if !order.contains(&t) {
                order.push(t);
            }
        }
    }
    order
}

/// The lines of section `s`.
pub(crate) fn print_section(shared: &Shared, s: Section) -> Vec<String> {
    let mut it = Items::new();
    s.build(shared, &mut it);
    let Items { items, blocks } = it;
    crate::items::file_lines(items.into_iter().collect(), &blocks)
}

/// The lines of the linearizations' section of `d` with `lins`, the
/// linearizations computed for it (before they are in `d`).
pub(crate) fn print_linearizations(d: &Derivation, lins: &[Linearization]) -> Vec<String> {
    let mut it = Items::new();
    linearizations(d, lins, &mut it);
    let Items { items, blocks } = it;
    crate::items::file_lines(items.into_iter().collect(), &blocks)
}

/// Printed sections in file order.
pub(crate) fn join(mut done: Vec<(Section, Vec<String>)>) -> Vec<String> {
    done.sort_unstable_by_key(|(s, _)| s.rank());
    done.into_iter().flat_map(|(_, lines)| lines).collect()
}

/// The lines of the module for one model, on the calling thread: every
/// section built and printed in turn ([`build_order`]), joined in file
/// order. [`crate::schedule::module_lines`] gives the same text on two
/// threads.
///
/// Code generation never calls symbolica: the native algebra that it uses
/// ([`lagrangen_derive::Expr`]'s arithmetic, `split_fraction`, monomials)
/// runs on any thread.
pub fn module_lines(d: &Derivation) -> Vec<String> {
    let shared = Shared::new(d);
    join(build_order(d).into_iter().map(|s| (s, print_section(&shared, s))).collect())
}

/// Tokens of the module for one model, and the blocks of its functions
/// (see [`Items`]): what [`module_lines`] prints, as one token stream.
pub fn module_tokens(d: &Derivation) -> (TokenStream, Vec<TokenStream>) {
    let shared = Shared::new(d);
    let mut parts: Vec<(Section, Items)> = build_order(d)
        .into_iter()
        .map(|s| {
            let mut part = Items::new();
            s.build(&shared, &mut part);
            (s, part)
        })
        .collect();
    parts.sort_by_key(|(s, _)| s.rank());
    let mut it = Items::new();
    for (_, part) in parts {
        for item in part.items {
            // Renumber the part's body markers into the whole.
            it.items.push(renumber(item, it.blocks.len()));
        }
        it.blocks.extend(part.blocks);
    }
    let Items { items, blocks } = it;
    (quote!(#(#items)*), blocks)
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
            t => match crate::items::block_index(&t) {
                Some(k) => TokenTree::Ident(crate::items::block_marker(k + by)),
                None => t,
            },
        })
        .collect()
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

/// `Params`: the struct and `Default` ([`params_struct`]), the ranges of
/// the domain check, the inherent `get`, `set` ([`get_and_set`]) and
/// `validate` ([`validate_fn`]), and the `Parameters` impl, which calls
/// them.
fn params(d: &Derivation, it: &mut Items) {
    let params_struct = params_struct(d);
    let ranges: Vec<TokenStream> = d
        .model
        .coordinates
        .iter()
        .map(|c| {
            let (lo, hi) = c.sample_range();
            let (lo, hi) = (lit(lo), lit(hi));
            quote!([#lo, #hi])
        })
        .collect();
    let (get_body, set_body) = get_and_set(d);
    let validate = validate_fn(d);
    it.items.push(quote! {
        #params_struct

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

            #validate
        }

        impl _rt::Parameters for Params {
            type Error = _rt::ParamError<NQ>;
            fn get(&self, name: &str) -> Option<f64> { Params::get(self, name) }
            fn set(&mut self, name: &str, value: f64) -> Result<(), Self::Error> { Params::set(self, name, value) }
            fn validate(&self) -> Result<(), Self::Error> { Params::validate(self) }
        }
    });
}

/// The struct `Params`, one documented `f64` field per parameter in the
/// model file's order, and its `Default`, the model file's values.
fn params_struct(d: &Derivation) -> TokenStream {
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
    quote! {
        /// The model parameters, in SI units. `Default` gives the model file's
        /// values. Changing them needs no regeneration: `Params` is a run-time
        /// value; only a change of structure (bodies, coordinates,
        /// expressions) does.
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Params { #(#fields)* }

        impl Default for Params {
            fn default() -> Self { Params { #(#defaults)* } }
        }
    }
}

/// The parameters' names, as string literals and as field names.
fn param_names(d: &Derivation) -> (Vec<&str>, Vec<proc_macro2::Ident>) {
    let names: Vec<&str> = d.model.parameters.iter().map(|p| p.name.as_str()).collect();
    let fids: Vec<proc_macro2::Ident> = names.iter().map(|n| ident(n)).collect();
    (names, fids)
}

/// The blocks of `Params::get` and `Params::set`: a match on the name,
/// `None` or `ParamError::Unknown` for a name that is not a parameter's
/// (every name, for a model without parameters), and `set` refuses a value
/// that is not finite.
fn get_and_set(d: &Derivation) -> (TokenStream, TokenStream) {
    let (names, fids) = param_names(d);
    if names.is_empty() {
        return (
            quote!(let _ = name; None),
            quote!(let _ = (name, value); Err(_rt::ParamError::Unknown { valid: &_PARAMETER_NAMES })),
        );
    }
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
    )
}

/// `Params::validate`: every parameter finite, then each requirement of
/// the model file (`_requirements` > 0), then the domain of the equations
/// at the samples of `_RANGES` (`_rt::domain::check`); the first failure
/// is its error.
fn validate_fn(d: &Derivation) -> TokenStream {
    let (names, fids) = param_names(d);
    let finite = if names.is_empty() {
        quote!()
    } else {
        quote! {
            for (name, value) in [#((#names, self.#fids)),*] {
                if !value.is_finite() {
                    return Err(_rt::ParamError::NotFinite { name, value });
                }
            }
        }
    };
    let reqs = if d.model.requirements.is_empty() {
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
    let state = doc_lines(&format!("At the model file's values it passes. The domain samples are those of the derivation's own check, over the ranges in [`COORDINATES`] order: {}.", ranges_doc(d)));
    quote! {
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
    let s = simple_fn(d, &exprs, Args::P, false);
    let outs = &s.outputs;
    let blk = fn_block(Args::P, s.stmts, quote!([#(#outs),*]));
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

/// `inverse_dynamics`: Q = M(q)·q̈ + h(q, q̇), the generalized forces that
/// give the accelerations q̈ at the state x.
fn inverse_dynamics(d: &Derivation, it: &mut Items) {
    let n = d.nq();
    let exprs: Vec<Expr> = (0..n)
        .map(|i| {
            let mut terms: Vec<Expr> = (0..n).map(|j| Expr::mul(vec![d.mass_matrix[i][j].clone(), Expr::sym(&d.qdd[j])])).collect();
            terms.push(d.bias[i].clone());
            Expr::add(terms)
        })
        .collect();
    let s = simple_fn(d, &exprs, Args::XQDD, false);
    let outs = &s.outputs;
    let doc = doc_lines(&format!(
        "The inverse dynamics Q = M(q)·q̈ + h(q, q̇): the generalized forces (N·m on an angle, N on a length) that give the accelerations `qdd` (rad/s², m/s², in the order of `q = [{}]`) at the state x, with damping and gravity in h. {}. A feedforward of a reference trajectory is this at (q_ref, q̇_ref, q̈_ref), mapped onto the inputs by Q = B_q(q)·u.\n\n{}",
        d.q.join(", "),
        state_order(d),
        s.ops.doc()
    ));
    let blk = fn_block(Args::XQDD, s.stmts, quote!([#(#outs),*]));
    let h = it.hole(blk);
    it.items.push(quote! {
        #(#doc)*
        pub fn inverse_dynamics(x: &[f64; NX], qdd: &[f64; NQ], p: &Params) -> [f64; NQ] { #h }
    });
}

fn mass_and_energy(d: &Derivation, it: &mut Items) {
    let n = d.nq();
    let mexprs: Vec<Expr> = (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).map(|(i, j)| d.mass_matrix[i][j].clone()).collect();
    let s = simple_fn(d, &mexprs, Args::Q, false);
    let rows: Vec<TokenStream> = (0..n)
        .map(|i| {
            let c = &s.outputs[i * n..(i + 1) * n];
            quote!([#(#c),*])
        })
        .collect();
    let qs = d.q.join(", ");
    let doc = doc_lines(&format!(
        "The mass matrix M(q), symmetric positive definite, in SI units: kg·m² between angles, kg between lengths, kg·m between an angle and a length. `q = [{qs}]`.\n\n{}\n\n{}",
        equation("M[0][0]", &lagrangen_derive::readable::Readable::new(d).form(&d.mass_matrix[0][0])),
        s.ops.doc()
    ));
    let blk = fn_block(Args::Q, s.stmts, quote!([#(#rows),*]));
    let h = it.hole(blk);
    it.items.push(quote! {
        #(#doc)*
        pub fn mass_matrix(q: &[f64; NQ], p: &Params) -> [[f64; NQ]; NQ] { #h }
    });

    let s = simple_fn(d, std::slice::from_ref(&d.energy), Args::X, true);
    let e0 = &s.outputs[0];
    let doc = doc_lines(&format!(
        "The total energy E = T + V at x, in J: kinetic energy plus the potential of gravity and springs. {}.\n\n{}",
        state_order(d),
        s.ops.doc()
    ));
    let blk = fn_block(Args::X, s.stmts, quote!(#e0));
    let h = it.hole(blk);
    it.items.push(quote! {
        #(#doc)*
        pub fn energy(x: &[f64; NX], p: &Params) -> f64 { #h }
    });
}

/// `equilibrium_<name>(p)` and `linearize_<name>(p)` for each of
/// `lins`, the linearizations of `d` (in `d`, or still beside it).
fn linearizations(d: &Derivation, lins: &[Linearization], it: &mut Items) {
    let n = d.nq();
    let nx = 2 * n;
    let nu = d.nu();
    let order = state_order(d);
    for l in lins {
        let qstar = l.q.iter().map(|e| e.to_string()).collect::<Vec<_>>().join(", ");
        let s = simple_fn(d, &l.q, Args::P, false);
        let outs = &s.outputs;
        let blk = fn_block(Args::P, s.stmts, quote!([#(#outs),*]));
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
            let s = simple_fn(d, &exprs, Args::P, false);
            let arows: Vec<TokenStream> = (0..nx).map(|i| { let c = &s.outputs[i * nx..(i + 1) * nx]; quote!([#(#c),*]) }).collect();
            let off = nx * nx;
            let brows: Vec<TokenStream> = (0..nx).map(|i| { let c = &s.outputs[off + i * nu..off + (i + 1) * nu]; quote!([#(#c),*]) }).collect();
            let doc = format!(
                "The linearization ẋ ≈ A·(x − x*) + B·u at the equilibrium `{}` (`q* = [{qstar}]`, q̇ = 0, u = 0), from the closed form in the parameters: returns (A, B). {order}.\n\n{}\n\n{}",
                l.name,
                equation(&format!("A[{n}][0]"), &a[n][0]),
                s.ops.doc()
            );
            (fn_block(Args::P, s.stmts, quote!(([#(#arows),*], [#(#brows),*]))), doc)
        } else {
            // Closed-form M, K, C, B_q; A and B by a Cholesky solve.
            let mut exprs: Vec<Expr> = Vec::new();
            for i in 0..n { for j in 0..=i { exprs.push(l.mass[i][j].clone()); } }
            for row in l.stiffness.iter().chain(&l.damping) { exprs.extend(row.iter().cloned()); }
            for row in &l.input { exprs.extend(row.iter().cloned()); }
            let s = simple_fn(d, &exprs, Args::P, false);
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
            (fn_block(Args::P, body, tail), doc)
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
        let s = simple_fn(d, std::slice::from_ref(&o.expr), Args::X, true);
        let name = ident(&o.name);
        let v = &s.outputs[0];
        let unit = o.unit.as_deref().map(|u| format!(", in `{u}`")).unwrap_or_default();
        let doc = doc_lines(&format!(
            "Output `{}`: {}{unit}. {order}.\n\n{}\n\n{}",
            o.name,
            o.description,
            equation(&o.name, &lagrangen_derive::readable::Readable::new(d).minimal(&o.expr)),
            s.ops.doc()
        ));
        let blk = fn_block(Args::X, s.stmts, quote!(#v));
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
        let s = simple_fn(d, std::slice::from_ref(e), Args::Q, true);
        let v = &s.outputs[0];
        let desc = d.model.definition(name).map(|x| x.description.clone()).unwrap_or_default();
        let written = d.model.definition(name).map(|x| x.src.text.clone()).unwrap_or_default();
        let doc = doc_lines(&format!(
            "The named intermediate `{name}`{}: `{name} = {written}` in the model file, a function of `q = [{}]` and the parameters.\n\n{}",
            if desc.is_empty() { String::new() } else { format!(", {desc}") },
            d.q.join(", "),
            formula(e),
        ));
        let blk = fn_block(Args::Q, s.stmts, quote!(#v));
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
