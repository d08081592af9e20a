//! The slice checks of the generated [`Mechanism`](crate::Mechanism)
//! implementations: the trait takes slices, the generated free functions
//! fixed-size arrays. For generated code; a slice of the wrong length
//! panics with its name and both lengths.

/// The panic of a slice of the wrong length (out of line: the calls that
/// check lengths stay small and inlinable).
#[cold]
#[inline(never)]
fn wrong_length(what: &str, got: usize, want: usize) -> ! {
    panic!("`{what}` has length {got}, the model needs {want}")
}

/// `s` as an array of length N; panics with `what` and both lengths otherwise.
#[inline(always)]
pub fn array<'a, const N: usize>(s: &'a [f64], what: &str) -> &'a [f64; N] {
    match s.try_into() {
        Ok(a) => a,
        Err(_) => wrong_length(what, s.len(), N),
    }
}

/// Copies a result (a vector, or a matrix flattened row-major) into a
/// slice of the same size; panics with `what` and both lengths otherwise.
#[inline(always)]
pub fn store(src: &[f64], dst: &mut [f64], what: &str) {
    if src.len() != dst.len() {
        wrong_length(what, dst.len(), src.len());
    }
    dst.copy_from_slice(src);
}
