//! Tables (CSV and Markdown), statistics over seeds and file writing for the studies.

use anyhow::{anyhow, Result};
use std::path::Path;

/// A table of text cells, written as CSV or as a Markdown table.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    /// Column names.
    pub header: Vec<String>,
    /// Rows (each as long as the header).
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// An empty table with these columns.
    pub fn new<S: AsRef<str>>(header: &[S]) -> Self {
        Table {
            header: header.iter().map(|s| s.as_ref().to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// Add a row (padded or cut to the header's length).
    pub fn push(&mut self, mut row: Vec<String>) {
        row.resize(self.header.len(), String::new());
        self.rows.push(row);
    }

    /// CSV: a header line and one line per row; cells with a comma, quote or newline are quoted.
    pub fn to_csv(&self) -> String {
        let cell = |s: &str| {
            if s.contains([',', '"', '\n']) {
                format!("\"{}\"", s.replace('"', "\"\""))
            } else {
                s.to_string()
            }
        };
        let mut out = String::new();
        for line in std::iter::once(&self.header).chain(&self.rows) {
            out.push_str(&line.iter().map(|c| cell(c)).collect::<Vec<_>>().join(","));
            out.push('\n');
        }
        out
    }

    /// A Markdown (GitHub) table; empty cells are shown as `-` and `|` is escaped.
    pub fn to_markdown(&self) -> String {
        let cell = |s: &str| {
            if s.is_empty() {
                "-".to_string()
            } else {
                s.replace('|', "\\|").replace('\n', " ")
            }
        };
        let line = |r: &[String]| {
            format!(
                "| {} |\n",
                r.iter().map(|c| cell(c)).collect::<Vec<_>>().join(" | ")
            )
        };
        let mut out = line(&self.header);
        out.push_str(&format!("|{}\n", "---|".repeat(self.header.len())));
        for r in &self.rows {
            out.push_str(&line(r));
        }
        out
    }
}

/// A number with `digits` decimals; empty for `None` or a non-finite value.
pub fn num(v: Option<f64>, digits: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.digits$}"),
        _ => String::new(),
    }
}

/// A number in scientific notation with `digits` decimals; empty for `None`/non-finite.
pub fn sci(v: Option<f64>, digits: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.digits$e}"),
        Some(x) => format!("{x}"),
        None => String::new(),
    }
}

/// Mean and sample standard deviation of the finite values (`n − 1` in the denominator; the
/// deviation is `None` with fewer than two values, both are `None` with none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stat {
    /// Mean.
    pub mean: Option<f64>,
    /// Sample standard deviation.
    pub std: Option<f64>,
    /// Number of finite values.
    pub n: usize,
}

impl Stat {
    /// The statistics of `values` (non-finite values and `None`s are left out).
    pub fn of(values: impl IntoIterator<Item = Option<f64>>) -> Self {
        let v: Vec<f64> = values
            .into_iter()
            .flatten()
            .filter(|x| x.is_finite())
            .collect();
        let n = v.len();
        if n == 0 {
            return Stat {
                mean: None,
                std: None,
                n,
            };
        }
        let m = v.iter().sum::<f64>() / n as f64;
        let std = (n > 1)
            .then(|| (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt());
        Stat {
            mean: Some(m),
            std,
            n,
        }
    }

    /// `mean ± std` with `digits` decimals (`mean` alone for one value, empty for none).
    pub fn show(&self, digits: usize) -> String {
        match (self.mean, self.std) {
            (Some(m), Some(s)) => format!("{m:.digits$} ± {s:.digits$}"),
            (Some(m), None) => format!("{m:.digits$}"),
            _ => String::new(),
        }
    }
}

/// Least-squares slope of `y` against `x` over the pairs where both are finite (`None` with
/// fewer than two distinct x).
pub fn slope(points: &[(f64, f64)]) -> Option<f64> {
    let p: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    if p.len() < 2 {
        return None;
    }
    let n = p.len() as f64;
    let mx = p.iter().map(|q| q.0).sum::<f64>() / n;
    let my = p.iter().map(|q| q.1).sum::<f64>() / n;
    let sxx: f64 = p.iter().map(|q| (q.0 - mx).powi(2)).sum();
    let sxy: f64 = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// Write a text file atomically (parents created).
///
/// # Errors
/// When the file cannot be written (the message names the path).
pub fn write_text(path: &Path, text: &str) -> Result<()> {
    gtm_io::atomic::write_atomic(path, text.as_bytes()).map_err(|e| anyhow!("{e}"))
}

/// Write a table as CSV.
///
/// # Errors
/// As [`write_text`].
pub fn write_csv(path: &Path, t: &Table) -> Result<()> {
    write_text(path, &t.to_csv())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_and_markdown() {
        let mut t = Table::new(&["a", "b"]);
        t.push(vec!["1".into(), "x,y".into()]);
        t.push(vec!["".into()]);
        assert_eq!(t.to_csv(), "a,b\n1,\"x,y\"\n,\n");
        assert_eq!(
            t.to_markdown(),
            "| a | b |\n|---|---|\n| 1 | x,y |\n| - | - |\n"
        );
    }

    #[test]
    fn statistics() {
        let s = Stat::of([Some(1.0), Some(3.0), None, Some(f64::NAN)]);
        assert_eq!(s.n, 2);
        assert_eq!(s.mean, Some(2.0));
        assert!((s.std.unwrap() - 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(s.show(1), "2.0 ± 1.4");
        assert_eq!(Stat::of([Some(5.0)]).show(2), "5.00");
        assert_eq!(Stat::of([None]).show(2), "");
        assert_eq!(slope(&[(0.0, 1.0), (1.0, 3.0), (2.0, 5.0)]), Some(2.0));
        assert_eq!(slope(&[(1.0, 1.0), (1.0, 3.0)]), None);
        assert_eq!(num(Some(1.234), 2), "1.23");
        assert_eq!(num(None, 2), "");
    }
}

/// Serde helper for `f64` fields that may be non-finite: JSON has no NaN or infinity, so such a
/// value is written as `null` and read back as NaN (`#[serde(with = "crate::output::nan_as_null")]`).
pub mod nan_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    /// Write a finite value as a number, any other as `null`.
    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f64(*v)
        } else {
            s.serialize_none()
        }
    }

    /// Read a number, or `null` as NaN.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

/// The same for `Vec<f64>`.
pub mod vec_nan_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    /// Write finite values as numbers, others as `null`.
    pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|x| x.is_finite().then_some(*x)))
    }

    /// Read numbers, `null` as NaN.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Ok(Vec::<Option<f64>>::deserialize(d)?
            .into_iter()
            .map(|x| x.unwrap_or(f64::NAN))
            .collect())
    }
}
