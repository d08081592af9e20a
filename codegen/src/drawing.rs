//! The drawing section of a generated module: `SHAPES`, `DRAWING_LEN` and
//! `drawing(q, p)`, the points of the mechanism's picture at q (m, in the
//! model's plane), from the derivation's [`lagrangen_derive::derivation::Drawing`].

use lagrangen_derive::Derivation;
use proc_macro2::{Literal, TokenStream};
use quote::quote;

use crate::docs::doc_lines;
use crate::function::{Args, fn_block, simple_fn};
use crate::items::Items;

/// `_rt::ShapeKind::<kind>`.
fn kind_tokens(k: lagrangen_runtime::ShapeKind) -> TokenStream {
    use lagrangen_runtime::ShapeKind;
    match k {
        ShapeKind::Point => quote!(_rt::ShapeKind::Point),
        ShapeKind::Segment => quote!(_rt::ShapeKind::Segment),
        ShapeKind::Polyline => quote!(_rt::ShapeKind::Polyline),
    }
}

/// `SHAPES`, `DRAWING_LEN` and `drawing`.
pub(crate) fn drawing_section(d: &Derivation, it: &mut Items) {
    let dr = &d.drawing;
    let shapes: Vec<TokenStream> = dr
        .shapes
        .iter()
        .map(|s| {
            let (kind, label, n) = (kind_tokens(s.kind), s.label.as_str(), Literal::usize_unsuffixed(s.points.len()));
            quote!(_rt::Shape { kind: #kind, label: #label, points: #n })
        })
        .collect();
    let npoints: usize = dr.shapes.iter().map(|s| s.points.len()).sum();
    let (ns, np) = (Literal::usize_unsuffixed(shapes.len()), Literal::usize_unsuffixed(npoints));
    let exprs: Vec<_> = dr.coordinates().cloned().collect();
    let s = simple_fn(d, &exprs, Args::Q, false);
    let outs = &s.outputs;
    let blk = fn_block(Args::Q, s.stmts, quote!([#(#outs),*]));
    let h = it.hole(blk);
    let mut first = 0;
    let list: Vec<String> = dr
        .shapes
        .iter()
        .map(|s| {
            let n = s.points.len();
            let at = if n == 1 { format!("point {first}") } else { format!("points {first}–{}", first + n - 1) };
            first += n;
            format!("`{}` ({}, {at})", s.label, s.kind.name())
        })
        .collect();
    let whence = if dr.declared { "the model file's `[[drawing]]`" } else { "the model file declares no `[[drawing]]`: a point at each body's centre of gravity" };
    let doc = doc_lines(&format!(
        "The drawing at q, in m in the model's plane: the points of every shape of [`SHAPES`] in turn, as `[x0, y0, x1, y1, …]` ({whence}). Shapes: {}.\n\n{}",
        if list.is_empty() { "none".to_string() } else { list.join(", ") },
        s.ops.doc()
    ));
    it.items.push(quote! {
        /// The shapes of the mechanism's drawing, in the order of [`drawing`]'s points.
        pub const SHAPES: [_rt::Shape<'static>; #ns] = [#(#shapes),*];
        /// The number of points of the drawing (the sum of the shapes' points).
        pub const DRAWING_LEN: usize = #np;
        #(#doc)*
        pub fn drawing(q: &[f64; NQ], p: &Params) -> [f64; 2 * DRAWING_LEN] { #h }
    });
}

/// The `Mechanism` methods of the drawing: `shape_count`, `shape`,
/// `drawing_len` and `drawing`, from the section's items.
pub(crate) fn drawing_methods() -> TokenStream {
    quote! {
        #[inline]
        fn shape_count(&self) -> usize { SHAPES.len() }

        #[inline]
        fn shape(&self, i: usize) -> Option<_rt::Shape<'_>> { SHAPES.get(i).copied() }

        #[inline]
        fn drawing_len(&self) -> usize { DRAWING_LEN }

        #[inline]
        fn drawing(&self, q: &[f64], p: &Params, out: &mut [f64]) {
            _rt::slices::store(&drawing(_rt::slices::array(q, "q"), p), out, "out");
        }
    }
}
