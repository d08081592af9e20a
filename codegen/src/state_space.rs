//! The items of the state-space functions: `rhs`, `jacobian_x`,
//! `jacobian_u` and `rhs_and_jacobians`, one section each
//! ([`crate::module`] builds sections on separate threads). They share the
//! DAG of M, h, Q and their derivatives ([`Lowered`]), lowered once.

use std::sync::OnceLock;

use lagrangen_derive::Derivation;
use quote::quote;

use crate::docs::{doc_lines, equation, state_order};
use crate::dag::OpCount;
use crate::dynamics::{Lowered, SHARED_JACOBIAN_MIN_NQ, Want, dynamics_block, lower_dynamics};
use crate::promise::Promise;
use crate::items::Items;

/// What the sections of one module share: the derivation, the DAG of the
/// dynamics, lowered by whichever of their sections needs it first, and the
/// operation count of `rhs_and_jacobians`, which `jacobian_x` reports when
/// it is a call of it.
pub struct Shared<'d> {
    pub d: &'d Derivation,
    lowered: OnceLock<Lowered>,
    all_ops: Promise<OpCount>,
}

/// What [`Shared`] has computed, without the derivation: to go on with
/// the same model's derivation once it has its linearizations, which the
/// dynamics do not read ([`crate::schedule::Partial`]).
pub struct Carried {
    lowered: OnceLock<Lowered>,
    all_ops: Promise<OpCount>,
}

impl<'d> Shared<'d> {
    pub fn new(d: &'d Derivation) -> Shared<'d> {
        Shared { d, lowered: OnceLock::new(), all_ops: Promise::new() }
    }

    /// What was computed, for [`Shared::resume`].
    pub fn carry(self) -> Carried {
        Carried { lowered: self.lowered, all_ops: self.all_ops }
    }

    /// Goes on from `c` with `d`, the derivation whose sections `c` was
    /// computed for, or that derivation with its linearizations added.
    pub fn resume(d: &'d Derivation, c: Carried) -> Shared<'d> {
        Shared { d, lowered: c.lowered, all_ops: c.all_ops }
    }

    fn lowered(&self) -> &Lowered {
        self.lowered.get_or_init(|| lower_dynamics(self.d))
    }
}

/// From [`SHARED_JACOBIAN_MIN_NQ`] coordinates on, `jacobian_x` is the
/// middle result of `rhs_and_jacobians`: it needs nearly all of its work
/// anyway, and one copy of the largest function halves the code to compile.
pub fn jacobian_is_shared(d: &Derivation) -> bool {
    d.nq() >= SHARED_JACOBIAN_MIN_NQ
}

/// `rhs`: f(x, u) = [q̇, q̈].
pub fn rhs(s: &Shared, it: &mut Items) {
    let d = s.d;
    let lowered = s.lowered();
    let form = &lowered.form;
    let q_formula = if form.rhs_recursive {
        "q̈ by the articulated-body algorithm (Featherstone) on the bodies' kinematic tree: O(N) operations, no mass matrix.".into()
    } else if let Some(c) = &d.closed_form {
        equation("q̈", &c.qdd)
    } else {
        "q̈ = M⁻¹·(Q − h), solved by an unrolled Cholesky factorization of M.".into()
    };
    let q_formula = format!("{q_formula} {}", form.note);
    let (body, ops) = dynamics_block(d, lowered, Want::Rhs);
    // The forms a reader checks: by mass, minimal modulo the side relations.
    let r = lagrangen_derive::readable::Readable::new(d);
    let hs: Vec<String> = d.bias.iter().enumerate().map(|(i, h)| equation(&format!("h[{i}]"), &r.form(h))).collect();
    let qs: Vec<String> = d.gen_forces.iter().enumerate().map(|(i, q)| equation(&format!("Q[{i}]"), &r.minimal(q))).collect();
    let doc = doc_lines(&format!(
        "The state-space right-hand side f(x, u) = [q̇, q̈] of M(q)·q̈ + h(q, q̇) = Q(q, u), in SI units per second. {}.\n\n{q_formula}\n\n{}\n\n{}{}\n\nThe mass matrix must be positive definite at x (it is wherever the geometry is valid; see [`Params::validate`]); elsewhere the result is NaN. {}",
        state_order(d),
        hs.join("\n\n"),
        qs.join("\n\n"),
        definitions_note(d),
        ops.doc()
    ));
    let h = it.hole(body);
    it.items.push(quote! {
        #(#doc)*
        pub fn rhs(x: &[f64; NX], u: &[f64; NU], p: &Params) -> [f64; NX] { #h }
    });
}

/// `jacobian_x`: ∂f/∂x.
pub fn jacobian_x(s: &Shared, it: &mut Items) {
    let d = s.d;
    let shared = jacobian_is_shared(d);
    let (body, ops) = if shared { (quote!(rhs_and_jacobians(x, u, p).1), s.all_ops.wait().unwrap_or_default()) } else { dynamics_block(d, s.lowered(), Want::JacX) };
    let doc = doc_lines(&format!(
        "The Jacobian ∂f/∂x, row-major: `[i][j]` is ∂f_i/∂x_j, in SI units (per second, divided by the unit of x_j). {}. {}{}\n\n{}",
        state_order(d),
        if s.lowered().form.tree_solves {
            "The q̈ rows are `M⁻¹·(∂(Q − h)/∂q − (∂M/∂q)·q̈)` and `M⁻¹·∂(Q − h)/∂q̇`, exact (no finite differences), with M⁻¹ applied by the articulated-body factorization of the kinematic tree (`_rt::linalg::tree_solve_rows`, O(N) per column), never forming M."
        } else {
            "The q̈ rows are `M⁻¹·(∂(Q − h)/∂q − (∂M/∂q)·q̈)` and `M⁻¹·∂(Q − h)/∂q̇`, exact (no finite differences)."
        },
        if shared { " Computed by `rhs_and_jacobians` (this model is large enough that one copy of that code is worth more than the few operations of f and ∂f/∂u saved)." } else { "" },
        ops.doc()
    ));
    let h = it.hole(body);
    it.items.push(quote! {
        #(#doc)*
        pub fn jacobian_x(x: &[f64; NX], u: &[f64; NU], p: &Params) -> [[f64; NX]; NX] { #h }
    });
}

/// `jacobian_u`: ∂f/∂u.
pub fn jacobian_u(s: &Shared, it: &mut Items) {
    let d = s.d;
    let lowered = s.lowered();
    let (body, ops) = dynamics_block(d, lowered, Want::JacU);
    let doc = doc_lines(&format!(
        "The Jacobian ∂f/∂u, row-major: `[i][j]` is ∂f_i/∂u_j; the q̈ rows are {}. {}.\n\n{}",
        if lowered.form.tree_solves { "`M⁻¹·∂Q/∂u`, by the articulated-body factorization" } else { "`M⁻¹·∂Q/∂u`" },
        state_order(d),
        ops.doc()
    ));
    let h = it.hole(body);
    it.items.push(quote! {
        #(#doc)*
        pub fn jacobian_u(x: &[f64; NX], u: &[f64; NU], p: &Params) -> [[f64; NU]; NX] { #h }
    });
}

/// `rhs_and_jacobians`: f, ∂f/∂x and ∂f/∂u at once.
pub fn rhs_and_jacobians(s: &Shared, it: &mut Items) {
    // Published even if this panics, so that `jacobian_x` never waits for ever.
    let mut publish = s.all_ops.fulfiller();
    let (body, ops) = dynamics_block(s.d, s.lowered(), Want::All);
    publish.set(ops);
    drop(publish);
    let doc = doc_lines(&format!(
        "[`rhs`], [`jacobian_x`] and [`jacobian_u`] at once, sharing all their common work. {}.\n\n{}",
        state_order(s.d),
        ops.doc()
    ));
    let h = it.hole(body);
    it.items.push(quote! {
        #(#doc)*
        pub fn rhs_and_jacobians(x: &[f64; NX], u: &[f64; NU], p: &Params) -> ([f64; NX], [[f64; NX]; NX], [[f64; NU]; NX]) { #h }
    });
}

/// The named intermediates that the formulas of `d` mention, for docs.
fn definitions_note(d: &Derivation) -> String {
    if d.definitions.is_empty() {
        return String::new();
    }
    let names: Vec<String> = d.definitions.iter().map(|(n, _)| format!("`{n}` ([`definitions::{n}`])")).collect();
    format!("\n\nNamed intermediates in these formulas: {}.", names.join(", "))
}
