//! The unary functions of the expression language.

/// A unary function. The order of the variants is part of the canonical
/// order of lagrangen-derive's expressions; do not reorder them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Func {
    /// sin x, x in radians.
    Sin,
    /// cos x, x in radians.
    Cos,
    /// tan x, x in radians.
    Tan,
    /// arcsin x in [−π/2, π/2], for x in [−1, 1].
    Asin,
    /// arccos x in [0, π], for x in [−1, 1].
    Acos,
    /// arctan x in (−π/2, π/2).
    Atan,
    /// eˣ.
    Exp,
    /// ln x, for x > 0.
    Log,
}

impl Func {
    /// The name in model files and in generated code (`_m::<name>`).
    pub fn name(self) -> &'static str {
        match self {
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Tan => "tan",
            Func::Asin => "asin",
            Func::Acos => "acos",
            Func::Atan => "atan",
            Func::Exp => "exp",
            Func::Log => "log",
        }
    }

    /// The function of a name, with the aliases `arcsin`, `arccos`,
    /// `arctan` and `ln`.
    pub fn from_name(s: &str) -> Option<Func> {
        Some(match s {
            "sin" => Func::Sin,
            "cos" => Func::Cos,
            "tan" => Func::Tan,
            "asin" | "arcsin" => Func::Asin,
            "acos" | "arccos" => Func::Acos,
            "atan" | "arctan" => Func::Atan,
            "exp" => Func::Exp,
            "log" | "ln" => Func::Log,
            _ => return None,
        })
    }

    /// The value at x (IEEE semantics: NaN outside the real domain).
    #[inline]
    pub fn apply(self, x: f64) -> f64 {
        match self {
            Func::Sin => x.sin(),
            Func::Cos => x.cos(),
            Func::Tan => x.tan(),
            Func::Asin => x.asin(),
            Func::Acos => x.acos(),
            Func::Atan => x.atan(),
            Func::Exp => x.exp(),
            Func::Log => x.ln(),
        }
    }
}
