//! The unrolled Cholesky factorization of the mass matrix and its solves,
//! as code: L·Lᵀ = M with the reciprocals of the pivots computed once
//! (`_inv{i}` = 1/L_ii, so that the factor and every solve multiply), and
//! the state and input matrices assembled from solved columns.

use proc_macro2::TokenStream;
use quote::{format_ident, quote};

use crate::dag::OpCount;

/// `t` as an operand: parenthesized unless it is one token (an
/// identifier, a literal or a group).
pub(crate) fn operand(t: &TokenStream) -> TokenStream {
    if t.clone().into_iter().count() == 1 { t.clone() } else { quote!((#t)) }
}

/// `(a − t₁ − t₂ …)` as the numerator of a division (`terms` are `- x * y`
/// pieces); just `a` as an operand when there are no terms.
fn numerator(a: &TokenStream, terms: &[TokenStream]) -> TokenStream {
    if terms.is_empty() {
        operand(a)
    } else {
        quote!((#a #(#terms)*))
    }
}

/// Code that factors the symmetric positive definite matrix `m` (locals
/// named by `m(i, j)`, i ≥ j) with an unrolled Cholesky decomposition and
/// returns a closure-like generator of solves.
///
/// From two coordinates on, each pivot's reciprocal `_inv{i}` = 1 / L_ii
/// is computed once, and the factor's column below it and every solve
/// multiply by it: L_ij = (M_ij − Σ L_ik L_jk)·(1/L_jj), y_i = (b_i − Σ
/// L_ik y_k)·(1/L_ii), z_i = (y_i − Σ L_ki z_k)·(1/L_ii). That is n
/// divisions instead of n(n − 1)/2 in the factor and 2n per solve, at most
/// one rounding more per entry (a relative 2⁻⁵³). With one coordinate a
/// solve divides once, as it would by the reciprocal, so it divides.
pub(crate) struct Chol {
    pub n: usize,
    /// The factorization and the solves, in order.
    pub stmts: Vec<TokenStream>,
    solves: usize,
}

impl Chol {
    pub fn l(i: usize, j: usize) -> proc_macro2::Ident {
        format_ident!("_l{}_{}", i, j)
    }

    /// The local holding 1 / L_ii (two coordinates or more).
    pub fn inv(i: usize) -> proc_macro2::Ident {
        format_ident!("_inv{}", i)
    }

    pub fn new(n: usize, m: &dyn Fn(usize, usize) -> TokenStream, ops: &mut OpCount) -> Chol {
        let mut stmts = Vec::new();
        if n == 1 {
            let m00 = m(0, 0);
            stmts.push(quote!(let _l0_0 = #m00;));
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
                    ops.divs += 1;
                    let inv = Chol::inv(j);
                    stmts.push(quote!(let #lij = _m::sqrt(#mij #(#terms)*);));
                    stmts.push(quote!(let #inv = 1.0 / #lij;));
                } else {
                    ops.muls += 1;
                    let (num, inv) = (numerator(&mij, &terms), Chol::inv(j));
                    stmts.push(quote!(let #lij = #num * #inv;));
                }
            }
        }
        Chol { n, stmts, solves: 0 }
    }

    /// Emits the solve of M z = b; returns the names of z.
    pub fn solve(&mut self, b: &[TokenStream], ops: &mut OpCount) -> Vec<proc_macro2::Ident> {
        let s = self.solves;
        self.solves += 1;
        let n = self.n;
        if n == 1 {
            let z = format_ident!("_z{}_0", s);
            let b0 = &b[0];
            ops.divs += 1;
            let num = operand(b0);
            self.stmts.push(quote!(let #z = #num / _l0_0;));
            return vec![z];
        }
        let y: Vec<_> = (0..n).map(|i| format_ident!("_y{}_{}", s, i)).collect();
        let z: Vec<_> = (0..n).map(|i| format_ident!("_z{}_{}", s, i)).collect();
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
            let (yi, inv) = (&y[i], Chol::inv(i));
            ops.muls += 1;
            let num = numerator(bi, &terms);
            self.stmts.push(quote!(let #yi = #num * #inv;));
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
            let (yi, zi, inv) = (&y[i], &z[i], Chol::inv(i));
            ops.muls += 1;
            let num = numerator(&quote!(#yi), &terms);
            self.stmts.push(quote!(let #zi = #num * #inv;));
        }
        z
    }
}

/// The 2N×2N state matrix [[0, I], [c]] whose lower rows come from solved
/// columns: `cols[j][i]` is entry (N + i, j).
pub(crate) fn state_matrix(n: usize, cols: &[Vec<proc_macro2::Ident>]) -> TokenStream {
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
pub(crate) fn input_matrix(n: usize, cols: &[Vec<proc_macro2::Ident>]) -> TokenStream {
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
