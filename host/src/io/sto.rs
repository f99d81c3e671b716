//! OpenSim tables (`.sto`, `.mot`): [`read_sto`] into a [`Table`], and [`write_sto`] back.
//!
//! # The format as read
//! ```text
//! Inverse Dynamics            <- optional name line (first non-blank line, no `=`)
//! version=1                   <- key=value header lines, kept in order in `Table::header`
//! nRows=73                    <-   (old `nRows`/`nColumns` keys are kept, never trusted)
//! inDegrees=no
//! # SIMM Motion File Header:  <- other header lines without `=`: kept in `Table::comments`
//! endheader
//! time  pelvis_tilt_moment …  <- labels, tab-separated (whitespace if the line has no tab)
//! 0.4   19.87 …               <- numeric rows, one value per label
//! ```
//! `\r\n` line ends, blank lines, leading/trailing whitespace on a line and trailing tabs are
//! tolerated. The first label must be `time` (any ASCII case). The declared `nRows`/`nColumns` are
//! not checked against the data (the Lenhart 2015 file declares 53 columns and has 7); compare them
//! yourself with [`Table::declared_rows`] / [`Table::declared_columns`].
//!
//! **Missing values**: a field `NaN` (any case, also `-nan`) is read as NaN and kept; infinities
//! (`inf`, `-Inf`, `infinity`) are read too. An empty field is an error.
//!
//! # The format as written
//! The form OpenSim's `DelimFileAdapter`/`STOFileAdapter` accepts: name line (omitted if the
//! name is empty), `version=1`, `nRows=`, `nColumns=` (from the data), `inDegrees=yes|no` (only
//! when the table knows, see [`Table::in_degrees`]), the other header lines, the comments,
//! `endheader`, the labels, then rows; tab-separated, no trailing tab, `\n` line ends. Numbers use
//! Rust's shortest round-trip formatting, so `read_sto(write_sto(t))` returns every `f64` bit for
//! bit (NaN stays NaN, `-0` stays `-0`).
//!
//! Time is whatever the file holds (seconds in OpenSim files; 0–100 % of the cycle in
//! `Fluoroscopic_Gait_Data.sto`); angles are as the file says (`inDegrees`).

use crate::io::text::text_lines;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Errors reading or writing an OpenSim table. Each names the file and, when parsing, the line.
#[derive(Debug, thiserror::Error)]
pub enum StoError {
    /// The file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: io::Error,
    },
    /// Writing to a stream failed.
    #[error("writing an OpenSim table: {0}")]
    Stream(#[source] io::Error),
    /// A line is not UTF-8 text.
    #[error("{}: line {line}: not valid UTF-8 text", path.display())]
    NotText {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
    },
    /// The file ended before an `endheader` line.
    #[error("{}: no `endheader` line in the file's {lines} lines", path.display())]
    MissingEndheader {
        /// The file.
        path: PathBuf,
        /// Number of lines read.
        lines: usize,
    },
    /// No column label line after `endheader`.
    #[error("{}: line {line}: `endheader` is not followed by column labels", path.display())]
    MissingLabels {
        /// The file.
        path: PathBuf,
        /// Line of `endheader`.
        line: usize,
    },
    /// The first column label is not `time`.
    #[error("{}: line {line}: first column is `{found}`, expected `time`", path.display())]
    FirstColumnNotTime {
        /// The file.
        path: PathBuf,
        /// Line of the labels.
        line: usize,
        /// The first label found.
        found: String,
    },
    /// A column label is empty (two tabs in a row).
    #[error("{}: line {line}: column {column} has an empty label", path.display())]
    EmptyLabel {
        /// The file.
        path: PathBuf,
        /// Line of the labels.
        line: usize,
        /// 1-based column index.
        column: usize,
    },
    /// A data row has a different number of values than there are labels.
    #[error("{}: line {line}: {found} values, expected {expected} (one per column label)", path.display())]
    RowLength {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// Number of labels.
        expected: usize,
        /// Number of values on the line.
        found: usize,
    },
    /// A field is not a number.
    #[error("{}: line {line}: column `{column}`: `{field}` is not a number", path.display())]
    BadNumber {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// Label of the column.
        column: String,
        /// The offending text.
        field: String,
    },
    /// A field is empty.
    #[error("{}: line {line}: column `{column}`: empty field", path.display())]
    EmptyField {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// Label of the column.
        column: String,
    },
    /// The table cannot be written as given (e.g. ragged columns, a label with a tab).
    #[error("invalid OpenSim table: {0}")]
    InvalidTable(String),
}

/// An OpenSim table: labelled columns of `f64`, the first one `time`.
///
/// Invariants (guaranteed by [`read_sto`], checked by [`Table::validate`] and [`write_sto`]):
/// `labels.len() == columns.len() >= 1`, `labels[0]` is `time`, all columns have the same length.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// Name line of the file; empty when the file has none.
    pub name: String,
    /// `key=value` header lines in file order, key and value trimmed.
    pub header: Vec<(String, String)>,
    /// Other non-blank header lines (no `=`), e.g. the SIMM header of old `.mot` files.
    pub comments: Vec<String>,
    /// Column labels; the first is `time`.
    pub labels: Vec<String>,
    /// Column storage: `columns[j][i]` is row `i` of column `labels[j]`.
    pub columns: Vec<Vec<f64>>,
}

/// Header keys that the writer produces itself from the data.
const WRITER_KEYS: [&str; 4] = ["version", "nRows", "nColumns", "inDegrees"];

impl Table {
    /// A table with a name, labels and columns (no header lines); checked with [`Table::validate`].
    pub fn new(
        name: impl Into<String>,
        labels: Vec<String>,
        columns: Vec<Vec<f64>>,
    ) -> Result<Self, StoError> {
        let table = Self {
            name: name.into(),
            labels,
            columns,
            ..Self::default()
        };
        table.validate()?;
        Ok(table)
    }

    /// Number of data rows.
    pub fn n_rows(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// Number of columns, `time` included.
    pub fn n_columns(&self) -> usize {
        self.labels.len()
    }

    /// Index of the first column called `label`.
    pub fn column_index(&self, label: &str) -> Option<usize> {
        self.labels.iter().position(|l| l == label)
    }

    /// The first column called `label` (labels need not be unique).
    pub fn column(&self, label: &str) -> Option<&[f64]> {
        self.column_index(label)
            .and_then(|j| self.columns.get(j))
            .map(Vec::as_slice)
    }

    /// The time column (the first one); empty for an empty table.
    pub fn time(&self) -> &[f64] {
        self.columns.first().map_or(&[], Vec::as_slice)
    }

    /// Row `i` as a vector, `time` first.
    pub fn row(&self, i: usize) -> Option<Vec<f64>> {
        self.columns.iter().map(|c| c.get(i).copied()).collect()
    }

    /// Mean sampling rate from the time column: `(n − 1) / (t_last − t_first)`, in 1/time unit.
    pub fn rate_hz(&self) -> Option<f64> {
        let t = self.time();
        let (first, last) = (t.first()?, t.last()?);
        let span = last - first;
        (t.len() >= 2 && span > 0.0).then(|| (t.len() - 1) as f64 / span)
    }

    /// Value of the first header line with this key.
    pub fn header_value(&self, key: &str) -> Option<&str> {
        self.header
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// Sets a header value, replacing the first line with this key or appending one.
    pub fn set_header(&mut self, key: impl Into<String>, value: impl Into<String>) {
        let (key, value) = (key.into(), value.into());
        match self.header.iter_mut().find(|(k, _)| *k == key) {
            Some(entry) => entry.1 = value,
            None => self.header.push((key, value)),
        }
    }

    /// Whether angles are in degrees, from the `inDegrees` header (`yes`/`no`, any case).
    ///
    /// `None` when the header is absent or says something else: old SIMM `.mot` files (such as
    /// OpenSim's reference IK output) have no `inDegrees` yet hold degrees, so no default is safe.
    pub fn in_degrees(&self) -> Option<bool> {
        let value = self.header_value("inDegrees")?;
        if value.eq_ignore_ascii_case("yes") {
            Some(true)
        } else if value.eq_ignore_ascii_case("no") {
            Some(false)
        } else {
            None
        }
    }

    /// Sets the `inDegrees` header.
    pub fn set_in_degrees(&mut self, in_degrees: bool) {
        self.set_header("inDegrees", if in_degrees { "yes" } else { "no" });
    }

    /// `nRows` as declared in the header (not checked against the data).
    pub fn declared_rows(&self) -> Option<usize> {
        self.header_value("nRows")?.parse().ok()
    }

    /// `nColumns` as declared in the header (not checked against the data).
    pub fn declared_columns(&self) -> Option<usize> {
        self.header_value("nColumns")?.parse().ok()
    }

    /// Checks the invariants and that every text can be written and read back unchanged.
    pub fn validate(&self) -> Result<(), StoError> {
        let bad = |reason: String| Err(StoError::InvalidTable(reason));
        if self.labels.len() != self.columns.len() {
            return bad(format!(
                "{} labels for {} columns",
                self.labels.len(),
                self.columns.len()
            ));
        }
        match self.labels.first() {
            Some(first) if first.eq_ignore_ascii_case("time") => {}
            Some(first) => return bad(format!("first label is `{first}`, not `time`")),
            None => return bad("no columns (a `time` column is required)".into()),
        }
        let n = self.n_rows();
        for (label, column) in self.labels.iter().zip(&self.columns) {
            if !is_field_text(label) {
                return bad(format!(
                    "label `{label}` is empty, padded, or holds a tab or line break"
                ));
            }
            if column.len() != n {
                return bad(format!(
                    "column `{label}` has {} rows, `time` has {n}",
                    column.len()
                ));
            }
        }
        let name_ok =
            self.name.is_empty() || (is_field_text(&self.name) && is_plain_line(&self.name));
        if !name_ok {
            return bad(format!(
                "name `{}` would not read back as a name line",
                self.name
            ));
        }
        for (key, value) in &self.header {
            let value_ok = value.is_empty() || is_field_text(value);
            let line_ok = is_field_text(key) && !key.contains('=') && value_ok;
            if !line_ok {
                return bad(format!(
                    "header line `{key}={value}` would not read back unchanged"
                ));
            }
        }
        for comment in &self.comments {
            if !(is_field_text(comment) && is_plain_line(comment)) {
                return bad(format!(
                    "comment `{comment}` would not read back as a comment"
                ));
            }
        }
        Ok(())
    }
}

/// Non-empty, no surrounding whitespace, no tab or line break.
fn is_field_text(s: &str) -> bool {
    !s.is_empty() && s.trim() == s && !s.contains(['\t', '\n', '\r'])
}

/// A header line that is neither `key=value` nor `endheader`.
fn is_plain_line(s: &str) -> bool {
    !s.contains('=') && s != "endheader"
}

/// Reads an OpenSim `.sto`/`.mot` file.
pub fn read_sto(path: impl AsRef<Path>) -> Result<Table, StoError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| StoError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_sto(&bytes, path)
}

/// Parses the bytes of an OpenSim table; `source` names the file in errors.
pub fn parse_sto(bytes: &[u8], source: &Path) -> Result<Table, StoError> {
    let path = || source.to_path_buf();
    let mut lines = text_lines(bytes).map(|(number, line)| match line {
        Some(text) => Ok((number, text.trim())),
        None => Err(StoError::NotText {
            path: path(),
            line: number,
        }),
    });
    let mut table = Table::default();

    // Header, up to `endheader`.
    let mut lines_read = 0;
    let mut first = true;
    loop {
        let Some(line) = lines.next() else {
            return Err(StoError::MissingEndheader {
                path: path(),
                lines: lines_read,
            });
        };
        let (number, text) = line?;
        lines_read = number;
        if text == "endheader" {
            break;
        }
        if text.is_empty() {
            continue;
        }
        if let Some((key, value)) = text.split_once('=') {
            table
                .header
                .push((key.trim().to_owned(), value.trim().to_owned()));
        } else if first {
            table.name = text.to_owned();
        } else {
            table.comments.push(text.to_owned());
        }
        first = false;
    }

    // Labels.
    let mut non_blank = lines.filter(|line| !matches!(line, Ok((_, "")))); // keep errors
    let (label_line, text) = non_blank.next().ok_or(StoError::MissingLabels {
        path: path(),
        line: lines_read,
    })??;
    for (j, label) in split_fields(text).enumerate() {
        if label.is_empty() {
            return Err(StoError::EmptyLabel {
                path: path(),
                line: label_line,
                column: j + 1,
            });
        }
        table.labels.push(label.to_owned());
    }
    match table.labels.first() {
        Some(first) if first.eq_ignore_ascii_case("time") => {}
        first => {
            return Err(StoError::FirstColumnNotTime {
                path: path(),
                line: label_line,
                found: first.cloned().unwrap_or_default(),
            });
        }
    }
    table.columns = vec![Vec::new(); table.labels.len()];

    // Rows.
    for line in non_blank {
        let (number, text) = line?;
        let found = split_fields(text).count();
        if found != table.labels.len() {
            return Err(StoError::RowLength {
                path: path(),
                line: number,
                expected: table.labels.len(),
                found,
            });
        }
        for ((field, column), label) in split_fields(text)
            .zip(&mut table.columns)
            .zip(&table.labels)
        {
            if field.is_empty() {
                return Err(StoError::EmptyField {
                    path: path(),
                    line: number,
                    column: label.clone(),
                });
            }
            let value = field.parse::<f64>().map_err(|_| StoError::BadNumber {
                path: path(),
                line: number,
                column: label.clone(),
                field: field.to_owned(),
            })?;
            column.push(value);
        }
    }
    Ok(table)
}

/// Writes `table` to `path` in the form OpenSim reads (see the module docs).
pub fn write_sto(path: impl AsRef<Path>, table: &Table) -> Result<(), StoError> {
    let path = path.as_ref();
    table.validate()?;
    let io_error = |source| StoError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut out = BufWriter::new(File::create(path).map_err(io_error)?);
    write_body(&mut out, table).map_err(io_error)?;
    out.flush().map_err(io_error)
}

/// Writes `table` to a stream in the form OpenSim reads (see the module docs).
pub fn write_sto_to(mut out: impl Write, table: &Table) -> Result<(), StoError> {
    table.validate()?;
    write_body(&mut out, table).map_err(StoError::Stream)
}

fn write_body(out: &mut impl Write, table: &Table) -> io::Result<()> {
    if !table.name.is_empty() {
        writeln!(out, "{}", table.name)?;
    }
    writeln!(out, "version=1")?;
    writeln!(out, "nRows={}", table.n_rows())?;
    writeln!(out, "nColumns={}", table.n_columns())?;
    if let Some(in_degrees) = table.in_degrees() {
        writeln!(out, "inDegrees={}", if in_degrees { "yes" } else { "no" })?;
    }
    for (key, value) in &table.header {
        if !WRITER_KEYS.contains(&key.as_str()) {
            writeln!(out, "{key}={value}")?;
        }
    }
    for comment in &table.comments {
        writeln!(out, "{comment}")?;
    }
    writeln!(out, "endheader")?;
    writeln!(out, "{}", table.labels.join("\t"))?;
    for i in 0..table.n_rows() {
        for (j, column) in table.columns.iter().enumerate() {
            if j > 0 {
                out.write_all(b"\t")?;
            }
            write_number(out, column[i])?;
        }
        out.write_all(b"\n")?;
    }
    Ok(())
}

/// Writes `x` in the shortest form that parses back to the same bits (NaN as `NaN`).
///
/// Plain decimals for `1e-5 <= |x| < 1e16` and zero, exponent form (`1e-7`) otherwise, so that
/// tiny or huge values stay short. Both forms are Rust's shortest round-trip output and are read
/// by C's `strtod` (OpenSim) too. Shared with the TRC writer.
pub(crate) fn write_number(out: &mut impl Write, x: f64) -> io::Result<()> {
    let magnitude = x.abs();
    if x.is_finite() && x != 0.0 && !(1e-5..1e16).contains(&magnitude) {
        write!(out, "{x:e}")
    } else {
        write!(out, "{x}")
    }
}

/// Splits a trimmed line into trimmed fields: on tabs when it has any, else on whitespace.
/// Shared with the TRC reader's header.
pub(crate) fn split_fields(line: &str) -> Box<dyn Iterator<Item = &str> + '_> {
    if line.contains('\t') {
        Box::new(line.split('\t').map(str::trim))
    } else {
        Box::new(line.split_whitespace())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn read(relative: &str) -> Option<Table> {
        let path = crate::io::data::require(module_path!(), relative)?;
        Some(read_sto(&path).unwrap())
    }

    fn parse(text: &str) -> Result<Table, StoError> {
        parse_sto(text.as_bytes(), Path::new("mem.sto"))
    }

    /// Every step of the time column is within `tol` of `1 / rate_hz`.
    fn assert_steps(table: &Table, rate_hz: f64, tol: f64) {
        for (i, pair) in table.time().windows(2).enumerate() {
            let step = pair[1] - pair[0];
            assert!(
                (step - 1.0 / rate_hz).abs() <= tol,
                "step {i}: {step} vs 1/{rate_hz}"
            );
        }
        let rate = table.rate_hz().unwrap();
        assert!(
            (rate - rate_hz).abs() <= rate_hz * 1e-6,
            "mean rate {rate} Hz"
        );
    }

    fn assert_same_bits(a: &Table, b: &Table) {
        assert_eq!(a.labels, b.labels);
        assert_eq!(a.columns.len(), b.columns.len());
        for (label, (ca, cb)) in a.labels.iter().zip(a.columns.iter().zip(&b.columns)) {
            let bits = |c: &[f64]| c.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(ca), bits(cb), "column {label}");
        }
    }

    fn round_trip(table: &Table) -> Table {
        let mut bytes = Vec::new();
        write_sto_to(&mut bytes, table).unwrap();
        parse_sto(&bytes, Path::new("round-trip.sto")).unwrap()
    }

    #[test]
    fn fluoroscopic_gait_data() {
        // No name line and no nRows/nColumns in this OpenSim 4.3 file; 101 rows over 0–100 %.
        let Some(t) = read("gc6-dm/Fluoroscopic_Gait_Data.sto") else {
            return;
        };
        assert_eq!(t.name, "");
        assert_eq!((t.n_rows(), t.n_columns()), (101, 7));
        assert_eq!(t.header_value("DataType"), Some("double"));
        assert_eq!(t.in_degrees(), None);
        assert_steps(&t, 1.0, 1e-12); // time is percent of cycle, integers 0..=100
        // The README: the last column is really zrot, −0.093 … −0.928 rad (labels are wrong).
        let zrot = t.columns.last().unwrap();
        let max = zrot.iter().copied().fold(f64::MIN, f64::max);
        let min = zrot.iter().copied().fold(f64::MAX, f64::min);
        assert!(
            (max + 0.093).abs() < 0.001 && (min + 0.928).abs() < 0.001,
            "{min}..{max}"
        );
    }

    #[test]
    fn dm_grf_1200_hz() {
        let Some(t) = read("gc6-dm/DM_ngait_og1_grf.sto") else {
            return;
        };
        assert_eq!(t.name, "");
        assert_eq!((t.n_rows(), t.n_columns()), (3809, 28));
        assert_eq!(t.declared_rows(), Some(t.n_rows()));
        assert_eq!(t.declared_columns(), Some(t.n_columns()));
        // Times are printed with 6 significant decimals: steps within 1e-6 of 1/1200 s.
        assert_steps(&t, 1200.0, 1.1e-6);
        assert!(t.column("ground_force_1_vy").is_some());
    }

    #[test]
    fn lenhart_coordinates() {
        let Some(t) = read("lenhart2015/input_coordinate_values.sto") else {
            return;
        };
        assert_eq!(t.name, "Input Coordinate Values");
        assert_eq!((t.n_rows(), t.n_columns()), (112, 7));
        assert_eq!(t.declared_rows(), Some(112));
        // The file's header is wrong about the columns: it declares 53, the data has 7.
        assert_eq!(t.declared_columns(), Some(53));
        assert_eq!(t.in_degrees(), Some(true));
        assert_steps(&t, 100.0, 1e-9);
        // `4.93E-05` style exponents parse.
        assert_eq!(
            t.column("knee_tz_r").unwrap()[1].to_bits(),
            4.93e-5f64.to_bits()
        );
    }

    #[test]
    fn gait2392_grf_600_hz() {
        // Every header line of this file carries 18 trailing tabs.
        let Some(t) = read("gait2392/subject01_walk1_grf.mot") else {
            return;
        };
        assert_eq!(t.name, "subject01_walk1_grf.mot");
        assert_eq!((t.n_rows(), t.n_columns()), (1501, 19));
        assert_eq!(t.declared_rows(), Some(1501));
        assert_eq!(t.declared_columns(), Some(19));
        assert_eq!(t.in_degrees(), Some(true));
        // Times rounded to 4 decimals (0, 0.0017, 0.0033, …): steps within 1e-4 of 1/600 s.
        assert_steps(&t, 600.0, 1e-4);
    }

    #[test]
    fn gait2392_reference_ik() {
        // An old SIMM-style header: blank line, `# …` and `key value` lines without `=`.
        let Some(t) = read("gait2392/opensim_reference_subject01_walk1_ik.mot") else {
            return;
        };
        assert_eq!(t.name, "first trial");
        assert_eq!((t.n_rows(), t.n_columns()), (211, 165));
        assert_eq!(t.declared_rows(), Some(211));
        assert_eq!(t.declared_columns(), Some(165));
        assert!(t.comments.iter().any(|c| c == "range 0.500000 4.000000"));
        assert_eq!(t.in_degrees(), None);
        assert_eq!(t.time().first().copied(), Some(0.5));
        assert_eq!(t.time().last().copied(), Some(4.0));
        // 211 rows over 0.5–4.0 s is 60 Hz; times are printed rounded (0.517, 0.533, …).
        assert_steps(&t, 60.0, 1e-3);
        assert!(t.column("knee_angle_r").is_some());
    }

    #[test]
    fn gait2392_reference_id() {
        let Some(t) = read("gait2392/opensim_reference_subject01_walk1_id.sto") else {
            return;
        };
        assert_eq!(t.name, "Inverse Dynamics");
        assert_eq!((t.n_rows(), t.n_columns()), (73, 24));
        assert_eq!(t.declared_rows(), Some(73));
        assert_eq!(t.declared_columns(), Some(24));
        assert_eq!(t.in_degrees(), Some(false));
        assert_steps(&t, 60.0, 1e-7);
        assert!(t.column("knee_angle_r_moment").is_some());
    }

    #[test]
    fn every_real_table_round_trips_bit_for_bit() {
        for relative in [
            "gc6-dm/Fluoroscopic_Gait_Data.sto",
            "gc6-dm/DM_ngait_og1_grf.sto",
            "lenhart2015/input_coordinate_values.sto",
            "gait2392/subject01_walk1_grf.mot",
            "gait2392/opensim_reference_subject01_walk1_ik.mot",
            "gait2392/opensim_reference_subject01_walk1_id.sto",
        ] {
            let Some(original) = read(relative) else {
                continue;
            };
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("copy.sto");
            write_sto(&path, &original).unwrap();
            let back = read_sto(&path).unwrap();
            assert_same_bits(&original, &back);
            assert_eq!(back.name, original.name, "{relative}");
            assert_eq!(back.comments, original.comments, "{relative}");
            assert_eq!(back.in_degrees(), original.in_degrees(), "{relative}");
            assert_eq!(back.declared_rows(), Some(original.n_rows()), "{relative}");
            assert_eq!(back.declared_columns(), Some(original.n_columns()));
            for (key, value) in &original.header {
                if !WRITER_KEYS.contains(&key.as_str()) {
                    assert_eq!(back.header_value(key), Some(value.as_str()), "{relative}");
                }
            }
            // Writing what was read back gives the same bytes: the writer's form is a fixed point.
            let text = std::fs::read(&path).unwrap();
            let mut again = Vec::new();
            write_sto_to(&mut again, &back).unwrap();
            assert_eq!(text, again, "{relative}");
        }
    }

    #[test]
    fn written_form_is_what_opensim_reads() {
        let mut t = Table::new(
            "walk",
            vec!["time".into(), "knee_angle_r".into()],
            vec![vec![0.0, 0.01], vec![-0.0, 1e-7]],
        )
        .unwrap();
        t.set_in_degrees(false);
        t.set_header("DataType", "double");
        let mut out = Vec::new();
        write_sto_to(&mut out, &t).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert_eq!(
            text,
            "walk\nversion=1\nnRows=2\nnColumns=2\ninDegrees=no\nDataType=double\nendheader\n\
             time\tknee_angle_r\n0\t-0\n0.01\t1e-7\n"
        );
        assert!(!text.lines().any(|l| l.ends_with('\t')));
    }

    #[test]
    fn special_values_round_trip() {
        let values = vec![
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            -0.0,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            f64::MIN,
            0.1 + 0.2,
            1e-5,
            1e16 - 2.0, // the largest f64 below 1e16
        ];
        let t = Table::new(
            "",
            vec!["time".into(), "x".into()],
            vec![
                (0..values.len()).map(|i| i as f64).collect(),
                values.clone(),
            ],
        )
        .unwrap();
        let back = round_trip(&t);
        for (a, b) in values.iter().zip(back.column("x").unwrap()) {
            assert!(
                a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
                "{a} vs {b}"
            );
        }
    }

    #[test]
    fn tolerates_crlf_blank_lines_and_whitespace() {
        let t = parse(
            "name\r\nnRows=2\r\n\r\nendheader\r\ntime x y\r\n 0  1 NaN \r\n1 2 -nan\r\n\r\n\r\n",
        )
        .unwrap();
        assert_eq!(t.name, "name");
        assert_eq!(t.labels, ["time", "x", "y"]);
        assert_eq!(t.column("x").unwrap(), [1.0, 2.0]);
        assert!(t.column("y").unwrap().iter().all(|v| v.is_nan()));
        // Header lines without `=` after the first are comments, not names.
        let t = parse("version=1\nname first\nendheader\ntime\n0\n").unwrap();
        assert_eq!(
            (t.name.as_str(), t.comments.as_slice()),
            ("", &["name first".to_owned()][..])
        );
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let message = |text: &str| parse(text).unwrap_err().to_string();
        let m = message("a\nversion=1\n");
        assert!(m.contains("mem.sto") && m.contains("endheader"), "{m}");
        let m = message("endheader\n\n");
        assert!(m.contains("line 1: `endheader` is not followed"), "{m}");
        let m = message("endheader\nframe\tx\n");
        assert!(m.contains("line 2") && m.contains("`frame`"), "{m}");
        let m = message("endheader\ntime\tx\n0\t1\n1\t2x\n");
        assert!(
            m.contains("mem.sto: line 4: column `x`: `2x` is not a number"),
            "{m}"
        );
        let m = message("endheader\ntime\tx\n0\t1\t2\n");
        assert!(m.contains("line 3: 3 values, expected 2"), "{m}");
        let m = message("endheader\ntime\t\tx\n");
        assert!(m.contains("line 2: column 2 has an empty label"), "{m}");
        let m = message("endheader\ntime\tx\ty\n0\t\t1\n");
        assert!(m.contains("line 3: column `x`: empty field"), "{m}");
        let m = parse_sto(b"endheader\ntime\n\xff\n", Path::new("mem.sto"))
            .unwrap_err()
            .to_string();
        assert!(m.contains("line 3: not valid UTF-8"), "{m}");
        let m = read_sto("/no/such/file.sto").unwrap_err().to_string();
        assert!(m.contains("/no/such/file.sto"), "{m}");
    }

    #[test]
    fn writer_rejects_tables_that_would_not_read_back() {
        let ok = || Table::new("", vec!["time".into()], vec![vec![0.0]]).unwrap();
        let mut t = ok();
        t.labels.push("a\tb".into());
        t.columns.push(vec![1.0]);
        assert!(write_sto_to(Vec::new(), &t).is_err());
        let mut t = ok();
        t.labels.push("x".into());
        t.columns.push(vec![]);
        assert!(
            t.validate()
                .unwrap_err()
                .to_string()
                .contains("`x` has 0 rows")
        );
        let mut t = ok();
        t.labels[0] = "frame".into();
        assert!(t.validate().is_err());
        let mut t = ok();
        t.name = "a=b".into();
        assert!(t.validate().is_err());
        let mut t = ok();
        t.comments.push("endheader".into());
        assert!(t.validate().is_err());
        let mut t = ok();
        t.header.push(("k".into(), " padded".into()));
        assert!(t.validate().is_err());
    }

    #[test]
    fn corrupted_real_table_never_panics() {
        let Some(path) =
            crate::io::data::require(module_path!(), "gc6-dm/Fluoroscopic_Gait_Data.sto")
        else {
            return;
        };
        let bytes = std::fs::read(path).unwrap();
        let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig::with_cases(256));
        let strategy = (0..bytes.len(), any::<u8>(), 0..bytes.len());
        runner
            .run(&strategy, |(at, byte, cut)| {
                let mut copy = bytes.clone();
                copy[at] = byte;
                copy.truncate(cut.max(at + 1));
                if let Err(e) = parse_sto(&copy, Path::new("flipped.sto")) {
                    prop_assert!(e.to_string().starts_with("flipped.sto: "), "{}", e);
                }
                Ok(())
            })
            .unwrap();
    }

    fn label() -> impl Strategy<Value = String> {
        "[A-Za-z_][A-Za-z0-9_. ]{0,12}[A-Za-z0-9_]"
    }

    fn table() -> impl Strategy<Value = Table> {
        (0usize..6, 0usize..20).prop_flat_map(|(extra, rows)| {
            let column = prop::collection::vec(any::<f64>(), rows);
            (
                "[A-Za-z][A-Za-z0-9 _.]{0,10}",
                prop::collection::vec(label(), extra),
                prop::collection::vec(column, extra + 1),
                prop::option::of(any::<bool>()),
            )
                .prop_map(|(name, mut labels, columns, in_degrees)| {
                    labels.insert(0, "time".into());
                    let mut t = Table::new(name.trim(), labels, columns).unwrap();
                    t.set_header("DataType", "double");
                    if let Some(d) = in_degrees {
                        t.set_in_degrees(d);
                    }
                    t
                })
        })
    }

    proptest! {
        #[test]
        fn random_tables_round_trip_bit_for_bit(t in table()) {
            let back = round_trip(&t);
            prop_assert_eq!(&back.labels, &t.labels);
            prop_assert_eq!(&back.name, &t.name);
            prop_assert_eq!(back.in_degrees(), t.in_degrees());
            for (a, b) in t.columns.iter().zip(&back.columns) {
                prop_assert_eq!(a.len(), b.len());
                for (x, y) in a.iter().zip(b) {
                    // `any::<f64>()` makes NaNs with payloads; NaN is written as `NaN`.
                    prop_assert!(x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()));
                }
            }
        }
    }
}
