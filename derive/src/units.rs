//! Physical dimensions and unit strings.
//!
//! A dimension is a vector of integer exponents over the SI base dimensions
//! mass (kg), length (m) and time (s). Radians are dimensionless, as in SI, so
//! a torsion stiffness is N·m (per radian) and a rotary damping N·m·s.
//!
//! Unit strings are products and quotients of SI units with integer powers:
//! `kg`, `m/s^2`, `N*m`, `N.m.s`, `kg*m^2`, `rad/s`, `1`. Prefixed units
//! (`mm`, `g`, `kN`) are rejected, because the generated code assumes
//! coherent SI values.

use std::fmt;
use std::ops::{Div, Mul};

/// Exponents of kg, m and s.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, PartialOrd, Ord)]
pub struct Dim(pub [i32; 3]);

impl Dim {
    pub const ONE: Dim = Dim([0, 0, 0]);
    pub const MASS: Dim = Dim([1, 0, 0]);
    pub const LENGTH: Dim = Dim([0, 1, 0]);
    pub const TIME: Dim = Dim([0, 0, 1]);
    /// Newton: kg·m·s⁻².
    pub const FORCE: Dim = Dim([1, 1, -2]);
    /// Joule or N·m: kg·m²·s⁻².
    pub const ENERGY: Dim = Dim([1, 2, -2]);

    pub fn is_dimensionless(self) -> bool {
        self == Dim::ONE
    }

    pub fn powi(self, n: i32) -> Dim {
        Dim([self.0[0] * n, self.0[1] * n, self.0[2] * n])
    }

    /// `self^(num/den)`, if the result has integer exponents that fit
    /// (checked arithmetic: no exponent wraps).
    pub fn pow_rational(self, num: i64, den: i64) -> Option<Dim> {
        let mut out = [0i32; 3];
        for (o, &e) in out.iter_mut().zip(self.0.iter()) {
            let p = i64::from(e).checked_mul(num)?;
            if den == 0 || p % den != 0 {
                return None;
            }
            *o = i32::try_from(p / den).ok()?;
        }
        Some(Dim(out))
    }
}

impl Mul for Dim {
    type Output = Dim;
    fn mul(self, o: Dim) -> Dim {
        Dim([self.0[0] + o.0[0], self.0[1] + o.0[1], self.0[2] + o.0[2]])
    }
}

impl Div for Dim {
    type Output = Dim;
    fn div(self, o: Dim) -> Dim {
        Dim([self.0[0] - o.0[0], self.0[1] - o.0[1], self.0[2] - o.0[2]])
    }
}

impl fmt::Display for Dim {
    /// Prints in base units, e.g. `kg·m^2·s^-2`, or `1` when dimensionless.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_dimensionless() {
            return write!(f, "1");
        }
        let mut first = true;
        for (name, &e) in ["kg", "m", "s"].iter().zip(self.0.iter()) {
            if e == 0 {
                continue;
            }
            if !first {
                write!(f, "·")?;
            }
            first = false;
            if e == 1 {
                write!(f, "{name}")?;
            } else {
                write!(f, "{name}^{e}")?;
            }
        }
        Ok(())
    }
}

fn unit_symbol(sym: &str) -> Option<Dim> {
    Some(match sym {
        "1" | "rad" | "" => Dim::ONE,
        "kg" => Dim::MASS,
        "m" => Dim::LENGTH,
        "s" => Dim::TIME,
        "N" => Dim::FORCE,
        "J" => Dim::ENERGY,
        "W" => Dim([1, 2, -3]),
        "Pa" => Dim([1, -1, -2]),
        "Hz" => Dim([0, 0, -1]),
        _ => return None,
    })
}

/// A unit string that is not a product of powers of known units.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct UnitError(pub String);

impl From<UnitError> for String {
    fn from(e: UnitError) -> String {
        e.0
    }
}

/// Parses a unit string into its dimension.
///
/// Grammar: `factor (('*' | '.' | '·' | '/') factor)*`, `factor = symbol ('^' int)?`,
/// with `/` applying to the next factor only (`N*m/s^2` is N·m·s⁻²).
pub fn parse_unit(s: &str) -> Result<Dim, UnitError> {
    let s = s.trim();
    if s.is_empty() || s == "1" || s == "-" {
        return Ok(Dim::ONE);
    }
    let mut dim = Dim::ONE;
    let mut divide = false;
    let mut token = String::new();
    let flush = |token: &mut String, divide: bool, dim: &mut Dim| -> Result<(), UnitError> {
        let t = token.trim();
        if t.is_empty() {
            return Err(UnitError(format!("unit `{s}`: missing unit symbol")));
        }
        let (sym, pow) = match t.split_once('^') {
            Some((a, b)) => {
                let b = b.trim().trim_start_matches('(').trim_end_matches(')');
                let p: i32 = b
                    .parse()
                    .map_err(|_| UnitError(format!("unit `{s}`: `{b}` is not an integer power")))?;
                if p.abs() > 64 {
                    return Err(UnitError(format!("unit `{s}`: the power {p} is out of range (|power| ≤ 64)")));
                }
                (a.trim(), p)
            }
            None => (t, 1),
        };
        let d = unit_symbol(sym).ok_or_else(|| {
            UnitError(format!("unit `{s}`: unknown unit `{sym}` (use unprefixed SI units: kg, m, s, N, J, W, Pa, Hz, rad)"))
        })?;
        let d = d.powi(pow);
        *dim = if divide { *dim / d } else { *dim * d };
        token.clear();
        Ok(())
    };
    for c in s.chars() {
        match c {
            '*' | '.' | '·' | '/' => {
                flush(&mut token, divide, &mut dim)?;
                divide = c == '/';
            }
            c if c.is_whitespace() => {}
            c => token.push(c),
        }
    }
    flush(&mut token, divide, &mut dim)?;
    Ok(dim)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_common_units() {
        assert_eq!(parse_unit("kg").unwrap(), Dim::MASS);
        assert_eq!(parse_unit("m/s^2").unwrap(), Dim([0, 1, -2]));
        assert_eq!(parse_unit("N*m").unwrap(), Dim::ENERGY);
        assert_eq!(parse_unit("N.m.s").unwrap(), Dim([1, 2, -1]));
        assert_eq!(parse_unit("N.m/s").unwrap(), Dim([1, 2, -3]));
        assert_eq!(parse_unit("kg*m^2").unwrap(), Dim([1, 2, 0]));
        assert_eq!(parse_unit("rad").unwrap(), Dim::ONE);
        assert_eq!(parse_unit("rad/s").unwrap(), Dim([0, 0, -1]));
        assert!(parse_unit("mm").is_err());
        assert!(parse_unit("m^x").is_err());
    }
}
