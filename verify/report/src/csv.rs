//! CSV tables: one header line of `name [unit]` cells, then one line per
//! row (RFC 4180: fields separated by commas, lines by `\n`).
//!
//! - Numbers are written at full precision: the shortest decimal in
//!   scientific notation that reads back to the same `f64`
//!   (`1.2345678901234567e-3`, `5e-1`), so that a program reading the file
//!   gets the computed values bit for bit; NaN and infinities as `NaN`,
//!   `inf` and `-inf`, which Rust, Python and most tools read back.
//! - Every column has a unit: SI, unprefixed as in the model files (`rad`,
//!   `N*m`, `m/s`); `1` for a dimensionless number (a count, a ratio, a
//!   flag). Written as `name [unit]`.
//! - Text is quoted when it holds a comma, a quote or a line break, with
//!   quotes doubled.

use std::fmt::Write as _;

/// A column: its name and its unit.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Column {
    /// The quantity (`theta`, `steady mean e1`).
    pub name: String,
    /// Its unit (`rad`, `1` for a dimensionless number).
    pub unit: String,
}

/// A cell of a row.
#[derive(Clone, Debug, PartialEq)]
pub enum Cell {
    /// A number, written at full precision.
    Number(f64),
    /// Text, quoted where CSV needs it.
    Text(String),
}

impl From<f64> for Cell {
    fn from(v: f64) -> Cell {
        Cell::Number(v)
    }
}

impl From<&str> for Cell {
    fn from(s: &str) -> Cell {
        Cell::Text(s.to_string())
    }
}

impl From<String> for Cell {
    fn from(s: String) -> Cell {
        Cell::Text(s)
    }
}

/// A table: columns with units, and rows of cells.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    columns: Vec<Column>,
    rows: Vec<Vec<Cell>>,
}

impl Table {
    /// An empty table with `columns` as (name, unit) pairs.
    pub fn new<N: Into<String>, U: Into<String>>(columns: impl IntoIterator<Item = (N, U)>) -> Table {
        let columns = columns.into_iter().map(|(name, unit)| Column { name: name.into(), unit: unit.into() }).collect();
        Table { columns, rows: Vec::new() }
    }

    /// The columns.
    pub fn columns(&self) -> &[Column] {
        &self.columns
    }

    /// The rows added so far.
    pub fn rows(&self) -> &[Vec<Cell>] {
        &self.rows
    }

    /// Adds a row.
    ///
    /// # Panics
    /// When the row does not have one cell per column (a bug of the caller).
    pub fn push(&mut self, row: Vec<Cell>) {
        assert_eq!(row.len(), self.columns.len(), "a CSV row has one cell per column");
        self.rows.push(row);
    }

    /// Adds a row of numbers.
    ///
    /// # Panics
    /// As [`Table::push`].
    pub fn push_numbers(&mut self, row: impl IntoIterator<Item = f64>) {
        self.push(row.into_iter().map(Cell::Number).collect());
    }

    /// The table as CSV text, header first, each line ended by `\n`.
    pub fn to_csv(&self) -> String {
        let mut s = String::with_capacity(24 * self.columns.len() * (self.rows.len() + 1));
        for (i, c) in self.columns.iter().enumerate() {
            if i > 0 {
                s.push(',');
            }
            let head = if c.unit.is_empty() { c.name.clone() } else { format!("{} [{}]", c.name, c.unit) };
            push_text(&mut s, &head);
        }
        s.push('\n');
        for row in &self.rows {
            for (i, cell) in row.iter().enumerate() {
                if i > 0 {
                    s.push(',');
                }
                match cell {
                    Cell::Number(v) => push_number(&mut s, *v),
                    Cell::Text(t) => push_text(&mut s, t),
                }
            }
            s.push('\n');
        }
        s
    }
}

/// `v` at full precision: the shortest scientific decimal that reads back
/// to the same bits.
fn push_number(s: &mut String, v: f64) {
    if v.is_nan() {
        s.push_str("NaN");
    } else if v.is_infinite() {
        s.push_str(if v > 0.0 { "inf" } else { "-inf" });
    } else {
        let _ = write!(s, "{v:e}");
    }
}

/// `t`, quoted (with quotes doubled) when it holds a comma, a quote or a
/// line break.
fn push_text(s: &mut String, t: &str) {
    if t.contains([',', '"', '\n', '\r']) {
        s.push('"');
        s.push_str(&t.replace('"', "\"\""));
        s.push('"');
    } else {
        s.push_str(t);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small RFC 4180 reader, written here to read the writer's output
    /// back (fields, quotes, doubled quotes).
    fn read(csv: &str) -> Vec<Vec<String>> {
        let mut rows = Vec::new();
        let mut row = Vec::new();
        let mut field = String::new();
        let mut quoted = false;
        let mut chars = csv.chars().peekable();
        while let Some(c) = chars.next() {
            match (quoted, c) {
                (true, '"') if chars.peek() == Some(&'"') => {
                    field.push('"');
                    chars.next();
                }
                (true, '"') => quoted = false,
                (true, c) => field.push(c),
                (false, '"') => quoted = true,
                (false, ',') => row.push(std::mem::take(&mut field)),
                (false, '\n') => {
                    row.push(std::mem::take(&mut field));
                    rows.push(std::mem::take(&mut row));
                }
                (false, c) => field.push(c),
            }
        }
        rows
    }

    #[test]
    fn numbers_read_back_bit_for_bit_and_every_column_has_its_unit() {
        let mut t = Table::new([("t", "s"), ("theta", "rad"), ("count", "1"), ("note", "")]);
        let values = [0.1, 1.0 / 3.0, -2.5e-300, 6.02214076e23, f64::MIN_POSITIVE, 5e-324, -0.0, 1e22];
        for &v in &values {
            t.push(vec![Cell::Number(v), Cell::Number(v * 7.0), Cell::Number(v.abs()), Cell::Text("ok".into())]);
        }
        t.push(vec![Cell::Number(f64::NAN), Cell::Number(f64::INFINITY), Cell::Number(f64::NEG_INFINITY), "a, \"quoted\"\nline".into()]);
        let csv = t.to_csv();
        let rows = read(&csv);
        assert_eq!(rows[0], ["t [s]", "theta [rad]", "count [1]", "note"]);
        for (k, &v) in values.iter().enumerate() {
            let r = &rows[k + 1];
            for (cell, want) in r[..3].iter().zip([v, v * 7.0, v.abs()]) {
                let back: f64 = cell.parse().unwrap();
                assert_eq!(back.to_bits(), want.to_bits(), "{cell}");
            }
        }
        let last = rows.last().unwrap();
        assert!(last[0].parse::<f64>().unwrap().is_nan());
        assert_eq!(last[1].parse::<f64>().unwrap(), f64::INFINITY);
        assert_eq!(last[2].parse::<f64>().unwrap(), f64::NEG_INFINITY);
        assert_eq!(last[3], "a, \"quoted\"\nline");
        // Scientific and short: 0.1 is `1e-1`, not 17 digits.
        assert!(csv.lines().nth(1).unwrap().starts_with("1e-1,"), "{csv}");
    }

    #[test]
    #[should_panic(expected = "one cell per column")]
    fn a_row_of_the_wrong_length_is_a_bug() {
        Table::new([("a", "m")]).push_numbers([1.0, 2.0]);
    }
}
