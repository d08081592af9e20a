//! `Model`, the unit type of a generated module, and its implementation of
//! the `Mechanism` trait (codegen/runtime/lagrangen.rs): the trait methods
//! take slices, check their lengths and call the free functions on
//! fixed-size arrays, so they allocate nothing and cost a copy of the
//! result.

use lagrangen_derive::Derivation;
use proc_macro2::TokenStream;
use quote::{format_ident, quote};

use crate::dag::ident;

/// The tokens of `Model` and `impl Mechanism for Model`: the model's
/// name and sizes ([`names_and_counts`]), the dynamics ([`dynamics_methods`]),
/// the outputs ([`output_method`]) and the equilibria
/// ([`equilibrium_methods`]).
pub fn model_impl(d: &Derivation) -> TokenStream {
    let name = d.model.name.as_str();
    let names = names_and_counts(name);
    let dynamics = dynamics_methods();
    let output = output_method(d);
    let equilibria = equilibrium_methods(d);
    let drawing = crate::drawing::drawing_methods();
    let doc = crate::docs::doc_literal(&format!(" The model `{name}` as a value, for code generic over [`Mechanism`](_rt::Mechanism)."));
    quote! {
        #[doc = #doc]
        ///
        /// Its methods take slices (checked against the sizes, see the trait)
        /// and call this module's free functions, which take fixed-size arrays.
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
        pub struct Model;

        impl Model {
            /// Number of generalized coordinates.
            pub const NQ: usize = NQ;
            /// Number of states.
            pub const NX: usize = NX;
            /// Number of inputs.
            pub const NU: usize = NU;
        }

        impl _rt::Mechanism for Model {
            type Params = Params;

            #names
            #dynamics
            #output
            #equilibria
            #drawing
        }
    }
}

/// `name`, `count` and `variable` from the module's sizes and name tables,
/// and `default_params`.
fn names_and_counts(name: &str) -> TokenStream {
    quote! {
        #[inline]
        fn name(&self) -> &str { #name }

        #[inline]
        fn count(&self, kind: _rt::Kind) -> usize {
            match kind {
                _rt::Kind::Coordinate => NQ,
                _rt::Kind::State => NX,
                _rt::Kind::Input => NU,
                _rt::Kind::Parameter => PARAMETERS.len(),
                _rt::Kind::Output => OUTPUTS.len(),
                _rt::Kind::Equilibrium => EQUILIBRIA.len(),
            }
        }

        #[inline]
        fn variable(&self, kind: _rt::Kind, i: usize) -> Option<_rt::Variable<'_>> {
            match kind {
                _rt::Kind::Coordinate => COORDINATES.get(i),
                _rt::Kind::State => STATES.get(i),
                _rt::Kind::Input => INPUTS.get(i),
                _rt::Kind::Parameter => PARAMETERS.get(i),
                _rt::Kind::Output => OUTPUTS.get(i),
                _rt::Kind::Equilibrium => EQUILIBRIA.get(i),
            }
            .copied()
        }

        #[inline]
        fn default_params(&self) -> Params { Params::default() }
    }
}

/// `rhs`, the Jacobians, `rhs_and_jacobians`, `mass_matrix` and `energy`:
/// each checks its slices, calls the free function of the same name and
/// stores the result (a matrix row by row).
fn dynamics_methods() -> TokenStream {
    quote! {
        #[inline]
        fn rhs(&self, x: &[f64], u: &[f64], p: &Params, f: &mut [f64]) {
            _rt::slices::store(&rhs(_rt::slices::array(x, "x"), _rt::slices::array(u, "u"), p), f, "f");
        }

        #[inline]
        fn jacobian_x(&self, x: &[f64], u: &[f64], p: &Params, jx: &mut [f64]) {
            _rt::slices::store(jacobian_x(_rt::slices::array(x, "x"), _rt::slices::array(u, "u"), p).as_flattened(), jx, "jx");
        }

        #[inline]
        fn jacobian_u(&self, x: &[f64], u: &[f64], p: &Params, ju: &mut [f64]) {
            _rt::slices::store(jacobian_u(_rt::slices::array(x, "x"), _rt::slices::array(u, "u"), p).as_flattened(), ju, "ju");
        }

        #[inline]
        fn rhs_and_jacobians(&self, x: &[f64], u: &[f64], p: &Params, f: &mut [f64], jx: &mut [f64], ju: &mut [f64]) {
            let (fv, jxm, jum) = rhs_and_jacobians(_rt::slices::array(x, "x"), _rt::slices::array(u, "u"), p);
            _rt::slices::store(&fv, f, "f");
            _rt::slices::store(jxm.as_flattened(), jx, "jx");
            _rt::slices::store(jum.as_flattened(), ju, "ju");
        }

        #[inline]
        fn mass_matrix(&self, q: &[f64], p: &Params, m: &mut [f64]) {
            _rt::slices::store(mass_matrix(_rt::slices::array(q, "q"), p).as_flattened(), m, "m");
        }

        #[inline]
        fn energy(&self, x: &[f64], p: &Params) -> f64 { energy(_rt::slices::array(x, "x"), p) }

        #[inline]
        fn inverse_dynamics(&self, x: &[f64], qdd: &[f64], p: &Params, tau: &mut [f64]) {
            _rt::slices::store(&inverse_dynamics(_rt::slices::array(x, "x"), _rt::slices::array(qdd, "qdd"), p), tau, "tau");
        }
    }
}

/// `output`: output `i` by index into the `outputs` module's functions,
/// `None` past the last (and for a model without outputs, after checking
/// the state's length).
fn output_method(d: &Derivation) -> TokenStream {
    if d.outputs.is_empty() {
        return quote! {
            #[inline]
            fn output(&self, _i: usize, x: &[f64], _p: &Params) -> Option<f64> {
                let _: &[f64; NX] = _rt::slices::array(x, "x");
                None
            }
        };
    }
    let arms: Vec<TokenStream> = d
        .outputs
        .iter()
        .enumerate()
        .map(|(i, o)| {
            let (i, f) = (proc_macro2::Literal::usize_unsuffixed(i), ident(&o.name));
            quote!(#i => Some(outputs::#f(x, p)),)
        })
        .collect();
    quote! {
        #[inline]
        fn output(&self, i: usize, x: &[f64], p: &Params) -> Option<f64> {
            let x = _rt::slices::array(x, "x");
            match i { #(#arms)* _ => None }
        }
    }
}

/// `equilibrium` and `linearize`: dispatch by name to `equilibrium_<name>`
/// and `linearize_<name>`, storing q* or A and B (row by row), and
/// `UnknownName` for any other name (every name, for a model without
/// equilibria).
fn equilibrium_methods(d: &Derivation) -> TokenStream {
    let unknown = quote!(Err(_rt::UnknownName { kind: _rt::Kind::Equilibrium }));
    if d.model.equilibria.is_empty() {
        return quote! {
            #[inline]
            fn equilibrium(&self, _name: &str, _p: &Params, _q: &mut [f64]) -> Result<(), _rt::UnknownName> { #unknown }

            #[inline]
            fn linearize(&self, _name: &str, _p: &Params, _a: &mut [f64], _b: &mut [f64]) -> Result<(), _rt::UnknownName> { #unknown }
        };
    }
    // From the model file's equilibria, not `d.linearizations`: the same
    // names in the same order, and known before the linearization is done
    // (`crate::derive_and_generate` prints this section beside it).
    let names: Vec<&str> = d.model.equilibria.iter().map(|e| e.name.as_str()).collect();
    let eq: Vec<proc_macro2::Ident> = names.iter().map(|n| format_ident!("equilibrium_{}", n)).collect();
    let lin: Vec<proc_macro2::Ident> = names.iter().map(|n| format_ident!("linearize_{}", n)).collect();
    quote! {
        #[inline]
        fn equilibrium(&self, name: &str, p: &Params, q: &mut [f64]) -> Result<(), _rt::UnknownName> {
            match name {
                #(#names => { _rt::slices::store(&#eq(p), q, "q"); Ok(()) })*
                _ => #unknown,
            }
        }

        #[inline]
        fn linearize(&self, name: &str, p: &Params, a: &mut [f64], b: &mut [f64]) -> Result<(), _rt::UnknownName> {
            let (am, bm) = match name {
                #(#names => #lin(p),)*
                _ => return #unknown,
            };
            _rt::slices::store(am.as_flattened(), a, "a");
            _rt::slices::store(bm.as_flattened(), b, "b");
            Ok(())
        }
    }
}
