//! Time-series CSV tables (`history.csv`): a fixed header, one row per sample, written as the run
//! goes.
//!
//! Column names carry their SI unit, e.g. `time_s,axial_strain,axial_stress_pa,cracks`. Unlike
//! the other result files, a history is **not** written atomically: rows are appended and
//! flushed to the operating system after every row (or every batch, see
//! [`HistoryWriter::set_flush_every`]), so a run that crashes or is killed keeps the history up
//! to its last flushed row. [`read_csv_table`] reads such a file back.
//!
//! Numbers are written with shortest round-trip formatting (bit-identical on reading back).
//! Non-finite values are written as `NaN`, `inf` and `-inf` and read back as such.

use std::collections::HashSet;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use gtm_core::{GtmError, Real, Result};

use crate::atomic::io_err;
use crate::particles_csv::fmt_real;

/// Incremental CSV writer for a time series with a fixed header.
///
/// Dropping the writer flushes it (ignoring errors); call [`HistoryWriter::finish`] to see
/// them.
#[derive(Debug)]
pub struct HistoryWriter {
    path: PathBuf,
    columns: Vec<String>,
    out: BufWriter<File>,
    flush_every: usize,
    pending: usize,
    rows: u64,
    line: String,
}

impl HistoryWriter {
    /// Create (or truncate) the file at `path`, creating parent directories, and write the
    /// header line. The header is flushed at once.
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] if there are no columns, or a column name is empty, repeated,
    /// has leading/trailing spaces, or contains a comma, quote or line break.
    /// [`GtmError::Io`] naming the path if the file cannot be created or written.
    pub fn create<S: AsRef<str>>(path: &Path, columns: &[S]) -> Result<Self> {
        let columns: Vec<String> = columns.iter().map(|c| c.as_ref().to_string()).collect();
        validate_columns(&columns)?;
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| io_err(dir, "cannot create directory", e))?;
        }
        let file = File::create(path).map_err(|e| io_err(path, "cannot create", e))?;
        let mut w = HistoryWriter {
            path: path.to_path_buf(),
            columns,
            out: BufWriter::new(file),
            flush_every: 1,
            pending: 0,
            rows: 0,
            line: String::new(),
        };
        let header = w.columns.join(",");
        w.write_line(&header)?;
        w.flush()?;
        Ok(w)
    }

    /// The path being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The column names, in order.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// Number of data rows written so far.
    pub fn rows_written(&self) -> u64 {
        self.rows
    }

    /// Flush after every `n` rows (default 1: after every row). `n = 0` is treated as 1.
    /// [`push_rows`](Self::push_rows) always flushes at the end of its batch.
    pub fn set_flush_every(&mut self, n: usize) {
        self.flush_every = n.max(1);
    }

    /// Append one row; it must have exactly one value per column.
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] if the row length differs from the header (nothing is
    /// written then); [`GtmError::Io`] naming the path if writing or flushing fails.
    pub fn push_row(&mut self, row: &[Real]) -> Result<()> {
        self.write_row(row)?;
        if self.pending >= self.flush_every {
            self.flush()?;
        }
        Ok(())
    }

    /// Append several rows, then flush once.
    ///
    /// # Errors
    /// As [`push_row`](Self::push_row). All row lengths are checked before anything is
    /// written, so a bad batch writes nothing.
    pub fn push_rows<R: AsRef<[Real]>>(&mut self, rows: &[R]) -> Result<()> {
        for (k, r) in rows.iter().enumerate() {
            self.check_len(r.as_ref(), &format!("rows[{k}].len()"))?;
        }
        for r in rows {
            self.write_row(r.as_ref())?;
        }
        self.flush()
    }

    /// Flush buffered rows to the operating system (they then survive a crash of this process).
    ///
    /// # Errors
    /// [`GtmError::Io`] naming the path.
    pub fn flush(&mut self) -> Result<()> {
        self.out
            .flush()
            .map_err(|e| io_err(&self.path, "cannot flush", e))?;
        self.pending = 0;
        Ok(())
    }

    /// Flush and `fsync` the file (the rows then also survive a power cut).
    ///
    /// # Errors
    /// [`GtmError::Io`] naming the path.
    pub fn sync(&mut self) -> Result<()> {
        self.flush()?;
        self.out
            .get_ref()
            .sync_all()
            .map_err(|e| io_err(&self.path, "cannot sync", e))
    }

    /// Flush, sync and close the file.
    ///
    /// # Errors
    /// [`GtmError::Io`] naming the path.
    pub fn finish(mut self) -> Result<()> {
        self.sync()
    }

    fn check_len(&self, row: &[Real], field: &str) -> Result<()> {
        if row.len() != self.columns.len() {
            return Err(GtmError::invalid(
                field,
                row.len(),
                format!(
                    "a row of {} must have {} values, one per column ({})",
                    self.path.display(),
                    self.columns.len(),
                    self.columns.join(",")
                ),
            ));
        }
        Ok(())
    }

    fn write_row(&mut self, row: &[Real]) -> Result<()> {
        self.check_len(row, "row.len()")?;
        let mut line = std::mem::take(&mut self.line);
        line.clear();
        for (k, &v) in row.iter().enumerate() {
            if k > 0 {
                line.push(',');
            }
            fmt_real(&mut line, v);
        }
        let r = self.write_line(&line);
        self.line = line;
        r?;
        self.rows += 1;
        self.pending += 1;
        Ok(())
    }

    fn write_line(&mut self, line: &str) -> Result<()> {
        self.out
            .write_all(line.as_bytes())
            .and_then(|()| self.out.write_all(b"\n"))
            .map_err(|e| io_err(&self.path, "cannot write", e))
    }
}

impl Drop for HistoryWriter {
    fn drop(&mut self) {
        let _ = self.out.flush();
    }
}

/// Check a list of column names for use as a CSV header.
fn validate_columns(columns: &[String]) -> Result<()> {
    if columns.is_empty() {
        return Err(GtmError::invalid(
            "columns",
            "[]",
            "a table needs at least one column",
        ));
    }
    let mut seen = HashSet::new();
    for (k, c) in columns.iter().enumerate() {
        let field = format!("columns[{k}]");
        if c.is_empty() || c.trim() != c {
            return Err(GtmError::invalid(
                field,
                format!("{c:?}"),
                "column names must be non-empty without leading or trailing spaces",
            ));
        }
        if c.contains([',', '"', '\n', '\r']) {
            return Err(GtmError::invalid(
                field,
                format!("{c:?}"),
                "column names must not contain commas, quotes or line breaks",
            ));
        }
        if !seen.insert(c.as_str()) {
            return Err(GtmError::invalid(field, c, "column names must be unique"));
        }
    }
    Ok(())
}

/// Read a numeric CSV table: returns the header's column names and the rows.
///
/// Blank lines and lines starting with `#` are skipped; the first other line is the header.
/// Every row must have one value per column. `NaN`, `inf` and `-inf` are accepted.
///
/// # Errors
/// [`GtmError::Io`] naming the path if the file cannot be read; otherwise as
/// [`parse_csv_table`].
pub fn read_csv_table(path: &Path) -> Result<(Vec<String>, Vec<Vec<Real>>)> {
    let text = std::fs::read_to_string(path).map_err(|e| io_err(path, "cannot read", e))?;
    parse_csv_table(&text, &path.display().to_string())
}

/// Parse a numeric CSV table from text; `source_name` names the source in errors.
///
/// # Errors
/// [`GtmError::Parse`] with the 1-based line number: an empty input (no header), an empty
/// column name in the header, a row with too few or too many values, or a value that is not a
/// number (the message names the column).
pub fn parse_csv_table(text: &str, source_name: &str) -> Result<(Vec<String>, Vec<Vec<Real>>)> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let err = |line: usize, message: String| GtmError::Parse {
        file: source_name.to_string(),
        line,
        message,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((hl, header)) = lines.next() else {
        return Err(err(1, "empty table: expected a header line".into()));
    };
    let columns: Vec<String> = header.split(',').map(|c| c.trim().to_string()).collect();
    if let Some(k) = columns.iter().position(String::is_empty) {
        return Err(err(hl, format!("header column {} has no name", k + 1)));
    }
    let mut rows = Vec::new();
    for (ln, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != columns.len() {
            return Err(err(
                ln,
                format!(
                    "the row has {} value(s), the header has {} column(s)",
                    fields.len(),
                    columns.len()
                ),
            ));
        }
        let row = fields
            .iter()
            .zip(&columns)
            .map(|(f, c)| {
                f.parse::<Real>()
                    .map_err(|_| err(ln, format!("column `{c}`: `{f}` is not a number")))
            })
            .collect::<Result<Vec<Real>>>()?;
        rows.push(row);
    }
    Ok((columns, rows))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::TempDir;

    const COLS: [&str; 3] = ["time_s", "axial_stress_pa", "cracks"];

    #[test]
    fn write_and_read_back_bit_identical() {
        let t = TempDir::new("hist_rt");
        let p = t.path().join("run/history.csv");
        let mut w = HistoryWriter::create(&p, &COLS).unwrap();
        assert_eq!(w.columns(), COLS);
        let rows = vec![
            vec![0.0, 0.0, 0.0],
            vec![1.0e-7, -1.234_567_890_123e8, 3.0],
            vec![1.0 / 3.0, f64::NAN, f64::INFINITY],
        ];
        for r in &rows {
            w.push_row(r).unwrap();
        }
        assert_eq!(w.rows_written(), 3);
        w.finish().unwrap();

        let (cols, back) = read_csv_table(&p).unwrap();
        assert_eq!(cols, COLS);
        assert_eq!(back.len(), 3);
        assert_eq!(back[0], rows[0]);
        assert_eq!(back[1], rows[1]);
        assert_eq!(back[2][0].to_bits(), rows[2][0].to_bits());
        assert!(back[2][1].is_nan());
        assert_eq!(back[2][2], f64::INFINITY);
    }

    #[test]
    fn rows_are_on_disk_before_finish() {
        let t = TempDir::new("hist_flush");
        let p = t.path().join("history.csv");
        let mut w = HistoryWriter::create(&p, &COLS).unwrap();
        // The header alone is already readable.
        let (cols, rows) = read_csv_table(&p).unwrap();
        assert_eq!(cols.len(), 3);
        assert!(rows.is_empty());
        w.push_row(&[0.5, 1e6, 2.0]).unwrap();
        // Without finish/drop: the row must be visible to another reader (crash safety).
        let (_, rows) = read_csv_table(&p).unwrap();
        assert_eq!(rows, vec![vec![0.5, 1e6, 2.0]]);

        // Batches: flushed at the end of the batch.
        w.push_rows(&[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]).unwrap();
        assert_eq!(read_csv_table(&p).unwrap().1.len(), 3);

        // flush_every = 2: the first row may stay buffered, the second flushes both.
        w.set_flush_every(2);
        w.push_row(&[7.0, 8.0, 9.0]).unwrap();
        w.push_row(&[10.0, 11.0, 12.0]).unwrap();
        assert_eq!(read_csv_table(&p).unwrap().1.len(), 5);
        // Leaked without finish: nothing is lost that was flushed.
        std::mem::forget(w);
        assert_eq!(read_csv_table(&p).unwrap().1.len(), 5);
    }

    #[test]
    fn drop_flushes() {
        let t = TempDir::new("hist_drop");
        let p = t.path().join("h.csv");
        {
            let mut w = HistoryWriter::create(&p, &["time_s"]).unwrap();
            w.set_flush_every(1000);
            w.push_row(&[1.0]).unwrap();
        }
        assert_eq!(read_csv_table(&p).unwrap().1, vec![vec![1.0]]);
    }

    #[test]
    fn wrong_row_length_is_an_error_and_writes_nothing() {
        let t = TempDir::new("hist_len");
        let p = t.path().join("h.csv");
        let mut w = HistoryWriter::create(&p, &COLS).unwrap();
        let e = w.push_row(&[1.0, 2.0]).unwrap_err();
        assert!(matches!(e, GtmError::InvalidInput { .. }), "{e:?}");
        let m = e.to_string();
        assert!(m.contains('2') && m.contains("3 values"), "{m}");
        assert!(w.push_row(&[1.0, 2.0, 3.0, 4.0]).is_err());
        let e = w.push_rows(&[vec![1.0, 2.0, 3.0], vec![1.0]]).unwrap_err();
        assert!(e.to_string().contains("rows[1]"), "{e}");
        assert_eq!(w.rows_written(), 0);
        w.finish().unwrap();
        assert!(read_csv_table(&p).unwrap().1.is_empty());
    }

    #[test]
    fn bad_columns_are_rejected() {
        let t = TempDir::new("hist_cols");
        let p = t.path().join("h.csv");
        let none: [&str; 0] = [];
        assert!(HistoryWriter::create(&p, &none).is_err());
        assert!(HistoryWriter::create(&p, &["time_s", ""]).is_err());
        assert!(HistoryWriter::create(&p, &["a,b"]).is_err());
        assert!(HistoryWriter::create(&p, &[" time_s"]).is_err());
        let e = HistoryWriter::create(&p, &["time_s", "time_s"]).unwrap_err();
        assert!(e.to_string().contains("columns[1]"), "{e}");
        // String columns work as well as &str.
        let cols = vec!["time_s".to_string(), "strain".to_string()];
        assert!(HistoryWriter::create(&p, &cols).is_ok());
    }

    #[test]
    fn create_error_names_path() {
        let t = TempDir::new("hist_io");
        let blocker = t.path().join("file");
        std::fs::write(&blocker, b"").unwrap();
        let e = HistoryWriter::create(&blocker.join("h.csv"), &COLS).unwrap_err();
        assert!(matches!(e, GtmError::Io { .. }), "{e:?}");
        assert!(e.to_string().contains("file"), "{e}");
    }

    #[test]
    fn parse_errors_have_line_and_column() {
        let e = parse_csv_table("", "h.csv").unwrap_err();
        assert!(matches!(e, GtmError::Parse { line: 1, .. }), "{e:?}");
        let e = parse_csv_table("a,b\n1,2\n1\n", "h.csv").unwrap_err();
        assert!(matches!(e, GtmError::Parse { line: 3, .. }), "{e:?}");
        let e = parse_csv_table("a,b\n# c\n\n1,x\n", "h.csv").unwrap_err();
        match e {
            GtmError::Parse {
                file,
                line,
                message,
            } => {
                assert_eq!(file, "h.csv");
                assert_eq!(line, 4);
                assert!(
                    message.contains("`b`") && message.contains('x'),
                    "{message}"
                );
            }
            other => panic!("{other:?}"),
        }
        let e = parse_csv_table("a,,c\n", "h.csv").unwrap_err();
        assert!(matches!(e, GtmError::Parse { line: 1, .. }), "{e:?}");
        let (c, r) = parse_csv_table("# note\n a , b \r\n 1 , -2e3 \r\n", "h").unwrap();
        assert_eq!(c, ["a", "b"]);
        assert_eq!(r, vec![vec![1.0, -2e3]]);
    }
}
