//! Control design of section 3: the linearization at P = (−π/2, 0), the
//! controllability test, the LQR design with Q = 10⁴·I and R = 10⁻³ on
//! B = [0, 1]ᵀ (eqs. 17–21), and the comparison with the digits the paper
//! prints in eqs. 17, 22 and 23.
//!
//! # Convention
//! The paper's B = [0, 1]ᵀ makes its control U an angular acceleration
//! (rad/s²): θ̈ = f(θ, θ̇) + U. The model's own input is the crank torque
//! τ_u (N·m) with B_τ = [0, 1/M(P)]ᵀ; the gains are designed, as in the
//! paper, on B = [0, 1]ᵀ. [`Design::b_torque`] keeps B_τ for the variant
//! where U is applied as a raw torque.

use lagrangen_runtime::{Mechanism, Parameters};
use nalgebra::{Complex, DMatrix};

use lagrangen_numerics::riccati::{Lqr, RiccatiError, care, care_relative_residual, controllability_rank};

use crate::engine;

/// The paper's numbers, as printed (strings, so that every digit can be checked).
pub mod printed {
    /// Eq. 17, A = [[0, 1], [−40.8333, −0.4167]] (1/s², 1/s).
    pub const A: [[&str; 2]; 2] = [["0", "1"], ["-40.8333", "-0.4167"]];
    /// Eq. 22, P (J/rad² in the cost units of eq. 20–21).
    pub const P: [[&str; 2]; 2] = [["1000.9381", "3.121"], ["3.121", "3.1628"]];
    /// Eq. 23, K (U = −K·(x − x*)), in 1/s² and 1/s.
    pub const K: [&str; 2] = ["3121.7079", "3162.8480"];
    /// Eq. 20, Q = 10⁴·I.
    pub const Q: f64 = 1e4;
    /// Eq. 21, R = 10⁻³.
    pub const R: f64 = 1e-3;
    /// Table 1: the parameters (SI units: kg, m, m/s², N·m·s) of every
    /// simulation the paper prints.
    pub const TABLE1: [(&str, f64); 7] = [("m2", 1.0), ("m3", 0.5), ("m4", 0.5), ("l2", 0.04), ("l3", 0.2), ("g", 9.8), ("b", 0.001)];
}

/// Whether `p` holds Table 1's values (each within a relative 1e-12), so
/// that the paper's printed A, P and K are the numbers to reproduce.
pub fn is_table1<P: Parameters>(p: &P) -> bool {
    printed::TABLE1.iter().all(|&(name, v)| p.get(name).is_some_and(|x| (x - v).abs() <= 1e-12 * v.abs()))
}

/// The printed value of eq. 17 as numbers.
pub fn paper_a() -> [[f64; 2]; 2] {
    parse2(&printed::A)
}

/// The printed value of eq. 22 as numbers.
pub fn paper_p() -> [[f64; 2]; 2] {
    parse2(&printed::P)
}

/// The printed value of eq. 23 as numbers.
pub fn paper_k() -> [f64; 2] {
    [printed::K[0].parse().unwrap(), printed::K[1].parse().unwrap()]
}

fn parse2(m: &[[&str; 2]; 2]) -> [[f64; 2]; 2] {
    m.map(|r| r.map(|s| s.parse::<f64>().unwrap()))
}

/// The result of the control design.
#[derive(Debug, Clone)]
pub struct Design<P> {
    /// Model parameters the design is made at.
    pub params: P,
    /// A at P from the engine's linearization (1/s², 1/s): for a generated
    /// module its closed form `linearize_p`.
    pub a: [[f64; 2]; 2],
    /// The B column of the torque input τ_u: [0, 1/M(P)] (1/(kg·m²)).
    pub b_torque: [f64; 2],
    /// The B column of the piston force f_g (1/(kg·m)).
    pub b_force: [f64; 2],
    /// Rank of [B, AB] with the paper's B = [0, 1]ᵀ.
    pub controllability_rank: usize,
    /// The LQR solution on (A, [0, 1]ᵀ, 10⁴·I, 10⁻³).
    pub lqr: Lqr,
    /// K as an array, U = −K·(x − x*).
    pub k: [f64; 2],
    /// P as an array.
    pub p: [[f64; 2]; 2],
    /// Relative residual of eq. 16 at the paper's printed P (eq. 22).
    pub printed_p_residual: f64,
    /// Relative residual of eq. 16 at the printed P with P₁₁ = 10003.9381
    /// (the misprint corrected).
    pub corrected_p_residual: f64,
    /// Closed-loop poles when the same K is applied as a raw torque τ_u = U:
    /// eig(A − B_τ·K) (1/s).
    pub torque_poles: Vec<Complex<f64>>,
}

fn dm(a: &[[f64; 2]; 2]) -> DMatrix<f64> {
    DMatrix::from_row_slice(2, 2, &[a[0][0], a[0][1], a[1][0], a[1][1]])
}

/// Designs the paper's LQR at the parameters `params`.
///
/// # Errors
/// When the Riccati solver fails.
pub fn design<M: Mechanism>(m: &M, params: &M::Params) -> Result<Design<M::Params>, RiccatiError> {
    design_on(m, params, engine::linearize_p(m, params).0)
}

/// The same design on a given A (e.g. the paper's printed, rounded A of
/// eq. 17, to reproduce the paper's own computation); B from the model.
///
/// # Errors
/// When the Riccati solver fails.
pub fn design_on<M: Mechanism>(m: &M, params: &M::Params, a: [[f64; 2]; 2]) -> Result<Design<M::Params>, RiccatiError> {
    let (_, b) = engine::linearize_p(m, params);
    let b_torque = [b[0][0], b[1][0]];
    let b_force = [b[0][1], b[1][1]];
    let am = dm(&a);
    let bm = DMatrix::from_column_slice(2, 1, &[0.0, 1.0]);
    let q = DMatrix::from_diagonal_element(2, 2, printed::Q);
    let r = DMatrix::from_element(1, 1, printed::R);
    let rank = controllability_rank(&am, &bm, 0.0);
    let lqr = care(&am, &bm, &q, &r)?;
    let k = [lqr.k[(0, 0)], lqr.k[(0, 1)]];
    let p = [[lqr.p[(0, 0)], lqr.p[(0, 1)]], [lqr.p[(1, 0)], lqr.p[(1, 1)]]];
    let pp = paper_p();
    let printed_p_residual = care_relative_residual(&am, &bm, &q, &r, &dm(&pp));
    let mut pc = pp;
    pc[0][0] = 10003.9381;
    let corrected_p_residual = care_relative_residual(&am, &bm, &q, &r, &dm(&pc));
    let bt = DMatrix::from_column_slice(2, 1, &b_torque);
    let km = DMatrix::from_row_slice(1, 2, &k);
    let acl_t = &am - &bt * &km;
    let mut torque_poles: Vec<Complex<f64>> = acl_t.complex_eigenvalues().iter().copied().collect();
    torque_poles.sort_by(|x, y| x.re.total_cmp(&y.re));
    Ok(Design {
        params: params.clone(),
        a,
        b_torque,
        b_force,
        controllability_rank: rank,
        lqr,
        k,
        p,
        printed_p_residual,
        corrected_p_residual,
        torque_poles,
    })
}

/// How a printed number compares with the computed value.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verdict {
    /// The printed digits are the computed value correctly rounded.
    Rounded,
    /// The printed digits are the computed value truncated (not rounded).
    Truncated,
    /// The printed number is the computed value with one digit left out.
    DigitDropped,
    /// The printed number disagrees otherwise.
    Disagrees,
}

impl Verdict {
    /// A short description for the report.
    pub fn describe(&self) -> &'static str {
        match self {
            Verdict::Rounded => "agrees (correctly rounded)",
            Verdict::Truncated => "truncated, not rounded: the last digit disagrees",
            Verdict::DigitDropped => "misprint: a digit is missing",
            Verdict::Disagrees => "disagrees",
        }
    }

    /// Whether every printed digit agrees with the correctly rounded value.
    pub fn agrees(&self) -> bool {
        matches!(self, Verdict::Rounded)
    }
}

/// One printed number checked digit by digit.
#[derive(Debug, Clone)]
pub struct DigitCheck {
    /// Name, e.g. `P11`.
    pub name: String,
    /// The paper's digits.
    pub printed: String,
    /// The computed value.
    pub computed: f64,
    /// The computed value rounded to the printed number of decimals.
    pub rounded: String,
    /// The computed value truncated to the printed number of decimals.
    pub truncated: String,
    /// For each character of `printed`: whether it is a digit that disagrees
    /// with `rounded` (aligned at the decimal point).
    pub flagged: Vec<bool>,
    /// The overall verdict.
    pub verdict: Verdict,
}

impl DigitCheck {
    /// The printed number with each flagged digit wrapped as `[d]`.
    pub fn marked(&self) -> String {
        self.printed
            .chars()
            .zip(&self.flagged)
            .map(|(c, &f)| if f { format!("[{c}]") } else { c.to_string() })
            .collect()
    }

    /// The printed number as (character, flagged) pairs for the HTML.
    pub fn chars(&self) -> Vec<(String, bool)> {
        self.printed.chars().zip(self.flagged.iter().copied()).map(|(c, f)| (c.to_string(), f)).collect()
    }

    /// Number of flagged digits.
    pub fn flagged_count(&self) -> usize {
        self.flagged.iter().filter(|&&f| f).count()
    }
}

fn decimals_of(s: &str) -> usize {
    s.split_once('.').map_or(0, |(_, d)| d.len())
}

/// `v` truncated toward zero to `d` decimals, formatted with exactly `d` decimals.
fn truncate_fmt(v: f64, d: usize) -> String {
    // Work on the correctly rounded string with two guard digits, then cut,
    // so that binary representation error does not change the result.
    let s = format!("{:.*}", d + 6, v);
    let (int, frac) = s.split_once('.').map_or((s.as_str(), ""), |(i, f)| (i, f));
    if d == 0 { int.to_string() } else { format!("{int}.{}", &frac[..d]) }
}

/// Splits a decimal string into (sign, integer digits, fraction digits).
fn parts(s: &str) -> (bool, String, String) {
    let neg = s.starts_with('-');
    let s = s.trim_start_matches(['-', '+']);
    let (i, f) = s.split_once('.').unwrap_or((s, ""));
    (neg, i.to_string(), f.to_string())
}

/// Compares the printed decimal `printed` with `computed`, digit by digit.
pub fn check_digits(name: &str, printed: &str, computed: f64) -> DigitCheck {
    let d = decimals_of(printed);
    let rounded = format!("{computed:.d$}");
    let truncated = truncate_fmt(computed, d);
    let (_, pi, _) = parts(printed);
    let (_, ri, rf) = parts(&rounded);
    // Flag digits aligned at the decimal point.
    let mut flagged = Vec::with_capacity(printed.len());
    let mut int_seen = 0usize;
    let mut frac_seen = 0usize;
    let mut in_frac = false;
    for c in printed.chars() {
        if c == '.' {
            in_frac = true;
            flagged.push(false);
            continue;
        }
        if !c.is_ascii_digit() {
            flagged.push(false);
            continue;
        }
        let other = if in_frac {
            let o = rf.chars().nth(frac_seen);
            frac_seen += 1;
            o
        } else {
            // Position counted from the decimal point leftwards.
            let from_right = pi.len() - 1 - int_seen;
            int_seen += 1;
            ri.len().checked_sub(1 + from_right).and_then(|k| ri.chars().nth(k))
        };
        flagged.push(other != Some(c));
    }
    let same_number = |a: &str, b: &str| a == b || matches!((a.parse::<f64>(), b.parse::<f64>()), (Ok(x), Ok(y)) if x == y);
    let verdict = if same_number(printed, &rounded) {
        Verdict::Rounded
    } else if printed == truncated {
        Verdict::Truncated
    } else if [&rounded, &truncated].iter().any(|s| one_dropped(s, printed)) {
        Verdict::DigitDropped
    } else {
        Verdict::Disagrees
    };
    DigitCheck { name: name.to_string(), printed: printed.to_string(), computed, rounded, truncated, flagged, verdict }
}

/// Whether `short` is `long` with exactly one digit removed.
fn one_dropped(long: &str, short: &str) -> bool {
    if long.len() != short.len() + 1 {
        return false;
    }
    (0..long.len()).any(|i| long.as_bytes()[i].is_ascii_digit() && format!("{}{}", &long[..i], &long[i + 1..]) == short)
}

/// Every printed number of eqs. 17, 22 and 23 against the design.
pub fn compare_with_paper<P>(d: &Design<P>) -> Vec<DigitCheck> {
    let mut out = Vec::new();
    for i in 0..2 {
        for j in 0..2 {
            out.push(check_digits(&format!("A{}{}", i + 1, j + 1), printed::A[i][j], d.a[i][j]));
        }
    }
    for i in 0..2 {
        for j in 0..2 {
            out.push(check_digits(&format!("P{}{}", i + 1, j + 1), printed::P[i][j], d.p[i][j]));
        }
    }
    for j in 0..2 {
        out.push(check_digits(&format!("K{}", j + 1), printed::K[j], d.k[j]));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn digit_verdicts() {
        assert_eq!(check_digits("x", "3.1628", 3.162848).verdict, Verdict::Rounded);
        let t = check_digits("x", "3121.7079", 3121.70798);
        assert_eq!(t.verdict, Verdict::Truncated);
        assert_eq!(t.marked(), "3121.70[7][9]"); // rounded: 3121.7080
        let m = check_digits("x", "1000.9381", 10003.938197);
        assert_eq!(m.verdict, Verdict::DigitDropped);
        assert!(m.flagged_count() >= 2, "{}", m.marked());
        assert_eq!(check_digits("x", "-40.8333", -40.833333).verdict, Verdict::Rounded);
        assert_eq!(check_digits("x", "0", 0.0).verdict, Verdict::Rounded);
        assert_eq!(check_digits("x", "2.5", 2.7).verdict, Verdict::Disagrees);
    }
}
