//! Interned symbol names.

use std::fmt;
use std::sync::{Mutex, OnceLock};

/// A symbol's name, interned: one copy of each name for the whole process,
/// so that a `Symbol` is a pointer, copied for free and compared for
/// equality by address. Order and hash are those of the name, so the
/// canonical order of expressions depends on names only, never on the
/// order in which they were interned.
///
/// Interned names live as long as the process (they are leaked once); a
/// derivation has as many as the model file and its derived names, so the
/// set is bounded by the input.
#[derive(Clone, Copy)]
pub struct Symbol(&'static Interned);

/// The one copy of a name, with its order key; a [`Symbol`] points at it,
/// so that a symbol is 8 bytes and an [`Expr`] 24.
struct Interned {
    /// The first 8 bytes of the name, big-endian, zero-padded: comparing
    /// keys orders names as comparing the names does, as far as it decides.
    key: u64,
    name: &'static str,
}

impl Symbol {
    /// The symbol of `name`, interning it on first use.
    pub fn new(name: &str) -> Symbol {
        static NAMES: OnceLock<Mutex<rustc_hash::FxHashMap<&'static str, &'static Interned>>> = OnceLock::new();
        let mut names = NAMES.get_or_init(Default::default).lock().unwrap_or_else(|e| e.into_inner());
        if let Some(&i) = names.get(name) {
            return Symbol(i);
        }
        let name: &'static str = Box::leak(name.to_owned().into_boxed_str());
        let mut key = [0u8; 8];
        let n = name.len().min(8);
        key[..n].copy_from_slice(&name.as_bytes()[..n]);
        let i: &'static Interned = Box::leak(Box::new(Interned { key: u64::from_be_bytes(key), name }));
        names.insert(name, i);
        Symbol(i)
    }
    /// The name.
    pub fn as_str(&self) -> &'static str {
        self.0.name
    }
}

impl std::ops::Deref for Symbol {
    type Target = str;
    fn deref(&self) -> &str {
        self.0.name
    }
}

impl std::borrow::Borrow<str> for Symbol {
    fn borrow(&self) -> &str {
        self.0.name
    }
}

impl PartialEq for Symbol {
    fn eq(&self, o: &Symbol) -> bool {
        // Interned: one address per name.
        std::ptr::eq(self.0, o.0)
    }
}
impl Eq for Symbol {}

impl PartialEq<str> for Symbol {
    fn eq(&self, o: &str) -> bool {
        self.0.name == o
    }
}
impl PartialEq<&str> for Symbol {
    fn eq(&self, o: &&str) -> bool {
        self.0.name == *o
    }
}
impl PartialEq<String> for Symbol {
    fn eq(&self, o: &String) -> bool {
        self.0.name == o.as_str()
    }
}

impl PartialEq<Symbol> for String {
    fn eq(&self, o: &Symbol) -> bool {
        self.as_str() == o.0.name
    }
}
impl PartialEq<Symbol> for str {
    fn eq(&self, o: &Symbol) -> bool {
        self == o.0.name
    }
}

impl Ord for Symbol {
    fn cmp(&self, o: &Symbol) -> std::cmp::Ordering {
        match self.0.key.cmp(&o.0.key) {
            std::cmp::Ordering::Equal if self == o => std::cmp::Ordering::Equal,
            std::cmp::Ordering::Equal => self.0.name.cmp(o.0.name),
            unequal => unequal,
        }
    }
}
impl PartialOrd for Symbol {
    fn partial_cmp(&self, o: &Symbol) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}

impl std::hash::Hash for Symbol {
    fn hash<H: std::hash::Hasher>(&self, h: &mut H) {
        self.0.name.hash(h)
    }
}

impl fmt::Debug for Symbol {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self.0.name, f)
    }
}

impl fmt::Display for Symbol {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.0.name)
    }
}
