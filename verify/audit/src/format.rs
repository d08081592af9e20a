//! The transcription format of a paper's printed equations (`verify/audit/papers/*.toml`).
//!
//! See the comment at the top of `verify/audit/papers/slider_crank_engine.toml` and the
//! README section "Auditing a paper". Everything is kept as printed: terms as
//! expression strings in the paper's symbol names, matrix entries and table
//! values as the printed digit strings.

use std::collections::BTreeMap;
use std::path::Path;

use lagrangen_syntax::{Notation, scan};
use serde::Deserialize;

/// A whole transcription file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperFile {
    pub paper: PaperMeta,
    #[serde(default)]
    pub models: BTreeMap<String, ModelMap>,
    #[serde(default)]
    pub table: Vec<Table>,
    #[serde(default)]
    pub equation: Vec<Equation>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperMeta {
    pub title: String,
    #[serde(default)]
    pub source: String,
}

/// A mechanism file and the map from the paper's names to the model's.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelMap {
    /// Path of the mechanism file, relative to the folder of the transcription.
    pub file: String,
    /// Paper symbol → model expression.
    #[serde(default)]
    pub symbols: BTreeMap<String, String>,
    /// Units of the paper's own symbols (not in the model).
    #[serde(default)]
    pub units: BTreeMap<String, String>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table {
    pub id: String,
    #[serde(default)]
    pub title: String,
    pub model: String,
    pub rows: Vec<TableRow>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableRow {
    pub symbol: String,
    /// As printed (decimal commas allowed); a non-number (a range) is kept as text.
    pub value: String,
    pub unit: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    Residual,
    StateSpace,
    Expression,
    Chain,
    Matrix,
    LinearModel,
    Gains,
}

/// One printed equation.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Equation {
    pub id: String,
    #[serde(default)]
    pub title: String,
    pub kind: Kind,
    #[serde(default)]
    pub model: Option<String>,
    /// What to compare with: `residual`, `state_space`, `output:<name>`,
    /// `definition:<name>`, `linearization:<eq>:A|B`, `riccati`.
    #[serde(default)]
    pub counterpart: Option<String>,
    #[serde(default)]
    pub lhs: Option<String>,
    #[serde(default, rename = "group")]
    pub groups: Vec<Group>,
    /// `chain`: the printed members after the `lhs =`.
    #[serde(default)]
    pub members: Vec<String>,
    /// `matrix`: the entries as printed.
    #[serde(default)]
    pub rows: Vec<Vec<String>>,
    /// `linear_model`: state names, input names and one right-hand side per state.
    #[serde(default)]
    pub state: Vec<String>,
    #[serde(default)]
    pub input: Vec<String>,
    #[serde(default)]
    pub rhs: Vec<String>,
    /// `state_space`: symbols standing for printed sub-expressions (groups `<atom>.*`).
    #[serde(default)]
    pub atoms: Vec<String>,
    /// `state_space`: the id of the residual equation it should be solved from.
    #[serde(default)]
    pub solves: Option<String>,
    /// The model's equilibrium the paper linearizes at.
    #[serde(default)]
    pub equilibrium: Option<String>,
    /// The id of the printed A matrix that depends on this equation.
    #[serde(default)]
    pub downstream: Option<String>,
    /// The id of the printed B matrix that depends on this equation.
    #[serde(default)]
    pub downstream_b: Option<String>,
    /// References to other entries by role (`a`, `b`, `q`, `r`, `p`, `gains`).
    #[serde(default)]
    pub matrices: BTreeMap<String, String>,
    /// `gains`: the printed gains.
    #[serde(default)]
    pub gains: Vec<String>,
}

/// A printed group: `factor` times the sum of `terms`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Group {
    pub name: String,
    #[serde(default = "one")]
    pub factor: String,
    pub terms: Vec<String>,
}

fn one() -> String {
    "1".into()
}

/// A transcription file that cannot be read, is not valid TOML for the
/// format, or refers to what it does not declare: the message names the
/// file and the equation.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct FormatError(pub String);

impl PaperFile {
    pub fn load(path: &Path) -> Result<PaperFile, FormatError> {
        let text = std::fs::read_to_string(path).map_err(|e| FormatError(format!("{}: cannot read: {e}", path.display())))?;
        PaperFile::parse(&text).map_err(|e| FormatError(format!("{}: {e}", path.display())))
    }

    pub fn parse(text: &str) -> Result<PaperFile, FormatError> {
        let f: PaperFile = toml::from_str(text).map_err(|e| FormatError(e.to_string()))?;
        let mut seen = std::collections::BTreeSet::new();
        for e in &f.equation {
            if !seen.insert(e.id.clone()) {
                return Err(FormatError(format!("equation `{}` appears twice", e.id)));
            }
            if let Some(m) = &e.model
                && !f.models.contains_key(m)
            {
                return Err(FormatError(format!("equation `{}`: unknown model `{m}`", e.id)));
            }
            for r in e.matrices.values() {
                if !f.equation.iter().any(|x| &x.id == r) {
                    return Err(FormatError(format!("equation `{}`: refers to unknown equation `{r}`", e.id)));
                }
            }
        }
        Ok(f)
    }

    pub fn equation(&self, id: &str) -> Option<&Equation> {
        self.equation.iter().find(|e| e.id == id)
    }
}

/// A printed number: decimal point or comma, optional sign, `a^b` powers
/// (`10^4`, `10^-3`), and simple fractions `a/b`. Returns the value and the
/// number of printed decimals (for the precision of a comparison).
pub fn printed_number(s: &str) -> Option<(f64, u32)> {
    let s = s.trim().replace(['(', ')', ' '], "");
    if let Some((a, b)) = s.split_once('^') {
        let (x, _) = printed_number(a)?;
        let (y, _) = printed_number(b)?;
        return Some((x.powf(y), 0));
    }
    if let Some((a, b)) = s.split_once('/') {
        let (x, _) = printed_number(a)?;
        let (y, _) = printed_number(b)?;
        return Some((x / y, 0));
    }
    signed_literal(&s)
}

/// `s` as one literal of [`Notation::PRINTED`] with an optional sign: its
/// value and the number of characters printed after its decimal separator
/// (an exponent's included). Also the words of `f64` for the non-finite
/// numbers (`inf`, `infinity`, `nan`, in any case), as `str::parse` reads
/// them.
fn signed_literal(s: &str) -> Option<(f64, u32)> {
    let unsigned = s.strip_prefix(['-', '+']).unwrap_or(s);
    if ["inf", "infinity", "nan"].iter().any(|w| unsigned.eq_ignore_ascii_case(w)) {
        return s.parse().ok().map(|v| (v, 0));
    }
    let Some(Ok(lit)) = scan(unsigned, 0, Notation::PRINTED) else { return None };
    if lit.span.end != unsigned.len() {
        return None;
    }
    let decimals = lit.fraction.map_or(0, |f| unsigned.len() - f.start);
    let sign = if s.starts_with('-') { -1.0 } else { 1.0 };
    Some((sign * lit.value, u32::try_from(decimals).ok()?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_as_printed() {
        assert_eq!(printed_number("0,056"), Some((0.056, 3)));
        assert_eq!(printed_number("-40.8333"), Some((-40.8333, 4)));
        assert_eq!(printed_number("10^4").unwrap().0, 1e4);
        assert!((printed_number("10^-3").unwrap().0 - 1e-3).abs() < 1e-18);
        assert_eq!(printed_number("-pi/4 a -3pi/4"), None);
    }
}
