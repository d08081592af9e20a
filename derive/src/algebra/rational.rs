//! Exact rational numbers in 64 bits, and the sticky flag that records
//! when exact arithmetic would have needed more.

use std::fmt;

thread_local! {
    static OVERFLOW: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Records that exact arithmetic overflowed 64 bits on this thread. The
/// constructors that cannot fail (`Expr::add`, `Expr::mul`) then leave
/// the two numbers unfolded, which is still the same value, and the
/// derivation turns the flag into an error that names the key
/// ([`take_overflow`]), like IEEE's sticky exception flags.
pub fn note_overflow() {
    OVERFLOW.with(|c| c.set(true));
}

/// True, once, if exact arithmetic overflowed on this thread since the last call.
pub fn take_overflow() -> bool {
    OVERFLOW.with(|c| c.replace(false))
}

/// An exact rational `num/den`, `den > 0`, in lowest terms, stored in 64
/// bits each (16 bytes; an `Expr` is 24). Arithmetic runs in 128-bit
/// intermediates, which cannot overflow for 64-bit operands, and fails
/// (`None`) only when the reduced result does not fit in 64 bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Rational {
    pub num: i64,
    pub den: i64,
}

/// The numeric content of the coefficients `cs` of a sum: the gcd of their
/// numerators over the lcm of their denominators, negative when every one
/// is negative (`6/5, 9/10` → 3/10; `−2, −4` → −2; `−2, 4` → 2). Computed in
/// unsigned 64 bits, so that a gcd of 2⁶³ (every numerator `i64::MIN`)
/// keeps its sign. None for no nonzero coefficient, or when the content is
/// not a 64-bit rational.
pub fn numeric_content(cs: impl IntoIterator<Item = Rational>) -> Option<Rational> {
    let (mut g, mut l, mut all_negative) = (0u64, 1u64, true);
    for c in cs {
        g = gcd_u64(g, c.num.unsigned_abs());
        l = (l / gcd_u64(l, c.den.unsigned_abs())).checked_mul(c.den.unsigned_abs())?;
        all_negative &= c.num < 0;
    }
    if g == 0 {
        return None;
    }
    let g = i128::from(g);
    Rational::checked_new(if all_negative { -g } else { g }, i128::from(l))
}

/// Euclid in hardware 64-bit division.
pub(crate) fn gcd_u64(mut a: u64, mut b: u64) -> u64 {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

/// gcd(|a|, b) for a 128-bit `a` and a positive 64-bit `b`: one 128-bit
/// remainder, then 64-bit Euclid.
fn gcd_wide(a: i128, b: u64) -> u64 {
    gcd_u64((a.unsigned_abs() % u128::from(b)) as u64, b)
}

impl Rational {
    pub const ZERO: Rational = Rational { num: 0, den: 1 };
    pub const ONE: Rational = Rational { num: 1, den: 1 };
    pub const HALF: Rational = Rational { num: 1, den: 2 };

    /// `num/den` in lowest terms. Panics on a zero denominator, which is a
    /// caller's bug. When the reduced value does not fit in 64 bits (only
    /// `i64::MIN` over a negative denominator), the overflow is flagged
    /// ([`note_overflow`]) and zero returned; use [`Rational::checked_new`]
    /// where that can happen.
    pub fn new(num: i64, den: i64) -> Rational {
        assert!(den != 0, "zero denominator");
        if den == 1 {
            return Rational { num, den };
        }
        if den > 0 {
            // g divides den, so it is a positive i64 and nothing overflows.
            let g = gcd_u64(num.unsigned_abs(), den as u64) as i64;
            return Rational { num: num / g, den: den / g };
        }
        Rational::checked_new(i128::from(num), i128::from(den)).unwrap_or_else(|| {
            note_overflow();
            Rational::ZERO
        })
    }

    /// `num/den` in lowest terms, or `None` if `den` is zero or the reduced
    /// value does not fit in 64 bits.
    pub fn checked_new(num: i128, den: i128) -> Option<Rational> {
        if den == 0 {
            return None;
        }
        let g = match (u64::try_from(num.unsigned_abs()), u64::try_from(den.unsigned_abs())) {
            (Ok(a), Ok(b)) => u128::from(gcd_u64(a, b)),
            _ => {
                let (mut a, mut b) = (num.unsigned_abs(), den.unsigned_abs());
                while b != 0 {
                    (a, b) = (b, a % b);
                }
                a
            }
        };
        let g = i128::try_from(g).ok()?.max(1);
        let s = if den < 0 { -1 } else { 1 };
        Some(Rational { num: i64::try_from(s * (num / g)).ok()?, den: i64::try_from(s * (den / g)).ok()? })
    }

    pub fn int(n: i64) -> Rational {
        Rational { num: n, den: 1 }
    }
    pub fn is_zero(self) -> bool {
        self.num == 0
    }
    pub fn is_one(self) -> bool {
        self.num == 1 && self.den == 1
    }
    pub fn is_integer(self) -> bool {
        self.den == 1
    }
    pub fn to_f64(self) -> f64 {
        self.num as f64 / self.den as f64
    }

    /// 1/r, or `None` for zero or for a value whose reciprocal does not fit.
    pub fn recip(self) -> Option<Rational> {
        if self.num == 0 {
            return None;
        }
        let s = self.num.signum();
        Some(Rational { num: s.checked_mul(self.den)?, den: self.num.checked_abs()? })
    }

    /// The exact product: factors cancelled crosswise first, which leaves
    /// the result in lowest terms, so that a product that overflows 64 bits
    /// is one whose exact value does not fit.
    pub fn checked_mul(self, o: Rational) -> Option<Rational> {
        if self.den == 1 && o.den == 1 {
            return Some(Rational::int(self.num.checked_mul(o.num)?));
        }
        if self.num == 0 || o.num == 0 {
            return Some(Rational::ZERO);
        }
        // Each gcd divides a positive i64 denominator, so it is an i64.
        let g1 = gcd_u64(self.num.unsigned_abs(), o.den as u64) as i64;
        let g2 = gcd_u64(o.num.unsigned_abs(), self.den as u64) as i64;
        let num = (self.num / g1).checked_mul(o.num / g2)?;
        let den = (self.den / g2).checked_mul(o.den / g1)?;
        Some(Rational { num, den })
    }

    /// The exact sum: with g = gcd(b, d), a/b + c/d = (a·(d/g) + c·(b/g)) /
    /// (b·d/g), formed in 128 bits, and only gcd(that numerator, g) can
    /// still divide both (Henrici), so most sums need no gcd at all.
    pub fn checked_add(self, o: Rational) -> Option<Rational> {
        if self.den == 1 && o.den == 1 {
            return Some(Rational::int(self.num.checked_add(o.num)?));
        }
        let g = gcd_u64(self.den as u64, o.den as u64);
        let (b, d) = (self.den / g as i64, o.den / g as i64);
        let num = i128::from(self.num) * i128::from(d) + i128::from(o.num) * i128::from(b);
        if num == 0 {
            return Some(Rational::ZERO);
        }
        let den = i128::from(b) * i128::from(o.den);
        let g2 = if g == 1 {
            1
        } else {
            match i64::try_from(num) {
                Ok(n) => gcd_u64(n.unsigned_abs(), g),
                Err(_) => gcd_wide(num, g),
            }
        };
        Some(Rational { num: i64::try_from(div_small(num, g2)).ok()?, den: i64::try_from(div_small(den, g2)).ok()? })
    }
}

/// `a / g` for an exact division by a positive `g`, in 64-bit arithmetic
/// when `a` fits (the common case, and no 128-bit division routine).
#[inline]
fn div_small(a: i128, g: u64) -> i128 {
    if g == 1 {
        return a;
    }
    match i64::try_from(a) {
        Ok(x) => i128::from(x / g as i64),
        Err(_) => a / i128::from(g),
    }
}

/// −r; the negation of −2⁶³ overflows, is flagged ([`note_overflow`])
/// and leaves `r` unchanged.
impl std::ops::Neg for Rational {
    type Output = Rational;
    fn neg(self) -> Rational {
        match self.num.checked_neg() {
            Some(num) => Rational { num, den: self.den },
            None => {
                note_overflow();
                self
            }
        }
    }
}

impl fmt::Display for Rational {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.den == 1 {
            write!(f, "{}", self.num)
        } else {
            write!(f, "{}/{}", self.num, self.den)
        }
    }
}


/// The exact rational of a short decimal such as a gravity direction
/// component; otherwise the nearest one over 10^k for the largest k ≤ 12
/// whose numerator fits in 64 bits (|v| beyond 9.2·10¹⁸ saturates).
pub fn float_to_rational(v: f64) -> Rational {
    for den in [1i64, 2, 4, 5, 8, 10, 16, 20, 100, 1000, 10_000, 100_000, 1_000_000] {
        let num = (v * den as f64).round();
        if (num / den as f64 - v).abs() < 1e-15 && num.abs() < 9.2e18 {
            return Rational::new(num as i64, den);
        }
    }
    let mut den = 1_000_000_000_000i64;
    while den > 1 && (v * den as f64).abs() >= 9.2e18 {
        den /= 10;
    }
    Rational::new((v * den as f64).round() as i64, den)
}
