//! OpenSim marker files (`.trc`): [`read_trc`] into a [`MarkerTable`], and [`write_trc`] back.
//!
//! # The format
//! ```text
//! PathFileType  4  (X/Y/Z)  walk.trc                      <- line 1 (4th field: a file name)
//! DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  OrigDataStartFrame  OrigNumFrames
//! 60.00     60.00       151        41          mm     60.00         1                   151
//! Frame#  Time  R.ASIS      L.ASIS …                  <- line 4: each name then two empty fields
//!               X1  Y1  Z1  X2  Y2  Z2 …              <- line 5
//!                                                     <- usually a blank line
//! 1  0.000  617.2  1055.3  170.8  639.6 …             <- rows: frame number, time, x y z per marker
//! ```
//! Tab-separated. Fields are trimmed; trailing tabs, `\r\n` line ends and blank lines are
//! tolerated. `NumMarkers` must equal the names on line 4 and `NumFrames` the rows read (a
//! mismatch, e.g. a truncated file, is an error naming line 3). The header keys are found by
//! name; `DataRate`, `NumFrames`, `NumMarkers` and `Units` are required, the others default to
//! the data rate, 1 and `NumFrames`.
//!
//! # Missing markers
//! A marker is missing in a frame (all three coordinates NaN) when any of its fields is empty or
//! absent (rows may stop early: the trailing markers are then missing), is `NaN`, or when its
//! three coordinates are exactly zero: exporters such as the one behind `DM_ngait_og1_new.trc`
//! write `0 0 0` for a gap, and no real marker sits exactly at the lab origin.
//!
//! # Units and writing
//! Positions stay in the file's [`MarkerTable::units`]; [`MarkerTable::positions_m`] converts to
//! metres. [`write_trc`] writes the same header (with the actual frame and marker counts),
//! tab-separated with no trailing tab, missing markers as `NaN NaN NaN`, numbers in shortest
//! round-trip form, so `read_trc(write_trc(t))` returns every `f64` bit for bit. The axes are
//! whatever the file uses (Y up in OpenSim files).

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::io::sto::write_number;
use crate::io::text::text_lines;

/// Errors reading or writing a TRC file. Each names the file and, when parsing, the line.
#[derive(Debug, thiserror::Error)]
pub enum TrcError {
    /// The file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: io::Error,
    },
    /// Writing to a stream failed.
    #[error("writing a TRC file: {0}")]
    Stream(#[source] io::Error),
    /// A line is not UTF-8 text.
    #[error("{}: line {line}: not valid UTF-8 text", path.display())]
    NotText {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
    },
    /// The file ends inside the 5-line header.
    #[error("{}: line {line}: file ends before the {what}", path.display())]
    Truncated {
        /// The file.
        path: PathBuf,
        /// The missing line's number.
        line: usize,
        /// What that line should hold.
        what: &'static str,
    },
    /// A header line is not what the format requires.
    #[error("{}: line {line}: {reason}", path.display())]
    Header {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A data field is not a number.
    #[error("{}: line {line}: field {field} ({what}): `{text}` is not a number", path.display())]
    BadNumber {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// 1-based field index on the line.
        field: usize,
        /// What the field holds, e.g. `` `R.ASIS` Y `` or `frame number`.
        what: String,
        /// The offending text.
        text: String,
    },
    /// The file ends in the middle of a row: its last line has no newline and fewer fields
    /// than a full row (a copy or download cut short), so its last number may be cut too.
    #[error(
        "{}: line {line}: the file ends in the middle of this row ({found} of {expected} fields, no \
         newline after it): truncated?",
        path.display()
    )]
    CutRow {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// Fields found.
        found: usize,
        /// Fields of a full row.
        expected: usize,
    },
    /// A data row has more values than the markers need.
    #[error(
        "{}: line {line}: {found} fields, more than the {expected} for frame, time and {markers} markers",
        path.display()
    )]
    TooManyFields {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// Fields found (trailing empty ones not counted).
        found: usize,
        /// `2 + 3 · markers`.
        expected: usize,
        /// Number of markers.
        markers: usize,
    },
    /// The number of rows differs from the header's `NumFrames`.
    #[error(
        "{}: line 3: NumFrames is {declared} but the file has {found} rows of data (truncated?)",
        path.display()
    )]
    FrameCount {
        /// The file.
        path: PathBuf,
        /// `NumFrames`.
        declared: usize,
        /// Rows read.
        found: usize,
    },
    /// [`MarkerTable::units`] is not one [`MarkerTable::positions_m`] knows.
    #[error("unknown TRC length unit `{0}` (expected mm, cm or m)")]
    UnknownUnits(String),
    /// The table cannot be written as given (e.g. inconsistent lengths, a label with a tab).
    #[error("invalid marker table: {0}")]
    InvalidTable(String),
}

/// Marker trajectories from a TRC file.
///
/// Invariants (guaranteed by [`read_trc`], checked by [`MarkerTable::validate`] and
/// [`write_trc`]): `frame_numbers`, `time_s` have one entry per frame and `positions` has
/// `n_frames · labels.len()` entries, frame-major.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MarkerTable {
    /// The fourth field of line 1 (usually the file's own name); may be empty.
    pub source_name: String,
    /// Marker names, in file order.
    pub labels: Vec<String>,
    /// `DataRate`, frames per second.
    pub rate_hz: f64,
    /// `CameraRate`.
    pub camera_rate_hz: f64,
    /// `Units` of the positions (e.g. `mm`).
    pub units: String,
    /// `OrigDataRate`.
    pub orig_rate_hz: f64,
    /// `OrigDataStartFrame`.
    pub orig_start_frame: u64,
    /// `OrigNumFrames`.
    pub orig_num_frames: u64,
    /// `Frame#` of each row.
    pub frame_numbers: Vec<u64>,
    /// `Time` of each row, seconds.
    pub time_s: Vec<f64>,
    /// Positions in [`MarkerTable::units`], `positions[frame · n_markers + marker]`; missing
    /// samples are `[NaN; 3]`.
    pub positions: Vec<[f64; 3]>,
}

impl MarkerTable {
    /// Number of frames (rows).
    pub fn n_frames(&self) -> usize {
        self.time_s.len()
    }

    /// Number of markers.
    pub fn n_markers(&self) -> usize {
        self.labels.len()
    }

    /// Index of the marker called `label`.
    pub fn marker_index(&self, label: &str) -> Option<usize> {
        self.labels.iter().position(|l| l == label)
    }

    /// Position of `marker` in `frame` (file units; `[NaN; 3]` when missing).
    pub fn position(&self, frame: usize, marker: usize) -> Option<[f64; 3]> {
        if marker >= self.n_markers() {
            return None;
        }
        self.positions
            .get(frame * self.n_markers() + marker)
            .copied()
    }

    /// The trajectory of `marker` over all frames (file units).
    pub fn trajectory(&self, marker: usize) -> impl Iterator<Item = [f64; 3]> + '_ {
        let n = self.n_markers();
        self.positions
            .iter()
            .skip(marker)
            .step_by(n.max(1))
            .take(if marker < n { usize::MAX } else { 0 })
            .copied()
    }

    /// How many file units make one metre (`mm` → 1000), or `None` for an unknown unit.
    pub fn units_per_metre(&self) -> Option<f64> {
        match self.units.trim() {
            "mm" => Some(1000.0),
            "cm" => Some(100.0),
            "m" => Some(1.0),
            _ => None,
        }
    }

    /// All positions in metres (divided by [`MarkerTable::units_per_metre`]), same layout as
    /// [`MarkerTable::positions`].
    pub fn positions_m(&self) -> Result<Vec<[f64; 3]>, TrcError> {
        let per_m = self
            .units_per_metre()
            .ok_or_else(|| TrcError::UnknownUnits(self.units.clone()))?;
        Ok(self
            .positions
            .iter()
            .map(|p| p.map(|x| x / per_m))
            .collect())
    }

    /// The table as a trial's [`crate::io::trial::Markers`] (metres; a missing sample stays NaN).
    pub fn markers(&self) -> Result<crate::io::trial::Markers, TrcError> {
        Ok(crate::io::trial::Markers {
            labels: self.labels.clone(),
            rate_hz: self.rate_hz,
            frame_count: self.n_frames(),
            positions_m: self.positions_m()?,
        })
    }

    /// The labels of the markers seen (finite) in at least one frame.
    pub fn seen_labels(&self) -> Vec<String> {
        (0..self.n_markers())
            .filter(|&m| self.trajectory(m).any(|p| p.iter().all(|x| x.is_finite())))
            .map(|m| self.labels[m].clone())
            .collect()
    }

    /// Checks the invariants and that every text can be written and read back unchanged.
    pub fn validate(&self) -> Result<(), TrcError> {
        let bad = |reason: String| Err(TrcError::InvalidTable(reason));
        let frames = self.n_frames();
        if self.frame_numbers.len() != frames {
            return bad(format!(
                "{} frame numbers for {frames} times",
                self.frame_numbers.len()
            ));
        }
        if self.positions.len() != frames * self.n_markers() {
            return bad(format!(
                "{} positions for {frames} frames of {} markers",
                self.positions.len(),
                self.n_markers()
            ));
        }
        for label in &self.labels {
            if !is_field_text(label) {
                return bad(format!(
                    "marker name `{label}` is empty, padded, or holds a tab or line break"
                ));
            }
        }
        if !is_field_text(&self.units) {
            return bad(format!("units `{}` cannot be written", self.units));
        }
        if !self.source_name.is_empty() && !is_field_text(&self.source_name) {
            return bad(format!(
                "source name `{}` cannot be written",
                self.source_name
            ));
        }
        Ok(())
    }
}

/// Non-empty, no surrounding whitespace, no tab or line break.
fn is_field_text(s: &str) -> bool {
    !s.is_empty() && s.trim() == s && !s.contains(['\t', '\n', '\r'])
}

/// The header keys of line 2, in the order the writer uses.
const KEYS: [&str; 8] = [
    "DataRate",
    "CameraRate",
    "NumFrames",
    "NumMarkers",
    "Units",
    "OrigDataRate",
    "OrigDataStartFrame",
    "OrigNumFrames",
];

/// Reads a TRC marker file.
pub fn read_trc(path: impl AsRef<Path>) -> Result<MarkerTable, TrcError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| TrcError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_trc(&bytes, path)
}

/// Fields of a line split on tabs, trimmed, without the trailing empty ones.
fn fields(line: &str) -> Vec<&str> {
    let mut fields: Vec<&str> = line.split('\t').map(str::trim).collect();
    while fields.last().is_some_and(|f| f.is_empty()) {
        fields.pop();
    }
    fields
}

/// Parses the bytes of a TRC file; `source` names the file in errors.
pub fn parse_trc(bytes: &[u8], source: &Path) -> Result<MarkerTable, TrcError> {
    let path = || source.to_path_buf();
    let header_error = |line: usize, reason: String| TrcError::Header {
        path: path(),
        line,
        reason,
    };
    let mut lines = text_lines(bytes).map(|(number, text)| {
        text.map(|t| (number, t)).ok_or(TrcError::NotText {
            path: path(),
            line: number,
        })
    });
    let mut header_line = |number: usize, what: &'static str| match lines.next() {
        Some(line) => line.map(|(_, text)| fields(text)),
        None => Err(TrcError::Truncated {
            path: path(),
            line: number,
            what,
        }),
    };

    // Line 1: PathFileType 4 (X/Y/Z) name.
    let line1 = header_line(1, "`PathFileType` line")?;
    if line1.first() != Some(&"PathFileType") {
        return Err(header_error(
            1,
            format!(
                "expected `PathFileType`, found `{}` (not a TRC file?)",
                line1.first().copied().unwrap_or_default()
            ),
        ));
    }
    let source_name = line1
        .get(3..)
        .map(|rest| rest.join("\t"))
        .unwrap_or_default();

    // Lines 2 and 3: header keys and values.
    let keys = header_line(2, "header keys (line 2)")?;
    let values = header_line(3, "header values (line 3)")?;
    if keys.len() != values.len() {
        return Err(header_error(
            3,
            format!(
                "{} values for the {} keys of line 2",
                values.len(),
                keys.len()
            ),
        ));
    }
    let value = |key: &str| keys.iter().position(|k| *k == key).map(|i| values[i]);
    let number = |key: &'static str| -> Result<Option<f64>, TrcError> {
        value(key)
            .map(|v| {
                v.parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite() && *x >= 0.0)
                    .ok_or_else(|| header_error(3, format!("{key} `{v}` is not a number >= 0")))
            })
            .transpose()
    };
    let count = |key: &'static str| -> Result<Option<usize>, TrcError> {
        value(key)
            .map(|v| {
                v.parse::<usize>()
                    .map_err(|_| header_error(3, format!("{key} `{v}` is not a whole number")))
            })
            .transpose()
    };
    let required = |key: &'static str| header_error(2, format!("no `{key}` key"));
    let rate_hz = number("DataRate")?.ok_or_else(|| required("DataRate"))?;
    let num_frames = count("NumFrames")?.ok_or_else(|| required("NumFrames"))?;
    let num_markers = count("NumMarkers")?.ok_or_else(|| required("NumMarkers"))?;
    let units = value("Units").ok_or_else(|| required("Units"))?.to_owned();
    let mut table = MarkerTable {
        source_name,
        rate_hz,
        camera_rate_hz: number("CameraRate")?.unwrap_or(rate_hz),
        units,
        orig_rate_hz: number("OrigDataRate")?.unwrap_or(rate_hz),
        orig_start_frame: count("OrigDataStartFrame")?.unwrap_or(1) as u64,
        orig_num_frames: count("OrigNumFrames")?.unwrap_or(num_frames) as u64,
        ..MarkerTable::default()
    };

    // Line 4: Frame# Time name1 (tab tab) name2 …
    let names = header_line(4, "marker names (line 4)")?;
    if !(names.len() >= 2
        && names[0].eq_ignore_ascii_case("Frame#")
        && names[1].eq_ignore_ascii_case("Time"))
    {
        return Err(header_error(4, "expected `Frame#` and `Time` first".into()));
    }
    table.labels = names[2..]
        .iter()
        .filter(|n| !n.is_empty())
        .map(|n| (*n).to_owned())
        .collect();
    let markers = table.labels.len();
    if markers != num_markers {
        return Err(header_error(
            4,
            format!("{markers} marker names but NumMarkers (line 3) is {num_markers}"),
        ));
    }

    // Line 5: X1 Y1 Z1 … (names not checked, only their number).
    let axes = header_line(5, "coordinate labels (line 5)")?;
    let axes = axes.iter().filter(|a| !a.is_empty()).count();
    if axes != 3 * markers {
        return Err(header_error(
            5,
            format!(
                "{axes} coordinate labels for {markers} markers (expected {})",
                3 * markers
            ),
        ));
    }

    // Rows.
    let expected = 2 + 3 * markers;
    let mut last_row = None;
    for line in lines {
        let (number, text) = line?;
        let row = fields(text);
        if row.is_empty() {
            continue;
        }
        last_row = Some((number, row.len()));
        if row.len() > expected {
            return Err(TrcError::TooManyFields {
                path: path(),
                line: number,
                found: row.len(),
                expected,
                markers,
            });
        }
        let bad = |field: usize, what: String| TrcError::BadNumber {
            path: path(),
            line: number,
            field: field + 1,
            what,
            text: row.get(field).copied().unwrap_or_default().to_owned(),
        };
        let frame = row[0]
            .parse::<u64>()
            .map_err(|_| bad(0, "frame number".into()))?;
        let time = row
            .get(1)
            .and_then(|t| t.parse::<f64>().ok())
            .ok_or_else(|| bad(1, "time".into()))?;
        table.frame_numbers.push(frame);
        table.time_s.push(time);
        for (m, label) in table.labels.iter().enumerate() {
            let mut p = [f64::NAN; 3];
            let mut present = true;
            for (axis, coordinate) in p.iter_mut().enumerate() {
                let field = 2 + 3 * m + axis;
                match row.get(field).copied() {
                    None | Some("") => present = false,
                    Some(text) => {
                        *coordinate = text.parse().map_err(|_| {
                            bad(field, format!("`{label}` {}", ["X", "Y", "Z"][axis]))
                        })?
                    }
                }
            }
            let gap = p.iter().all(|&x| x == 0.0) || p.iter().any(|x| x.is_nan());
            table
                .positions
                .push(if present && !gap { p } else { [f64::NAN; 3] });
        }
    }
    if let Some((line, found)) = last_row
        && found < expected
        && !bytes.ends_with(b"\n")
    {
        return Err(TrcError::CutRow {
            path: path(),
            line,
            found,
            expected,
        });
    }
    if table.n_frames() != num_frames {
        return Err(TrcError::FrameCount {
            path: path(),
            declared: num_frames,
            found: table.n_frames(),
        });
    }
    Ok(table)
}

/// Writes `table` to `path` in the form OpenSim reads (see the module docs).
pub fn write_trc(path: impl AsRef<Path>, table: &MarkerTable) -> Result<(), TrcError> {
    let path = path.as_ref();
    table.validate()?;
    let io_error = |source| TrcError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut out = BufWriter::new(File::create(path).map_err(io_error)?);
    write_body(&mut out, table).map_err(io_error)?;
    out.flush().map_err(io_error)
}

/// Writes `table` to a stream in the form OpenSim reads (see the module docs).
pub fn write_trc_to(mut out: impl Write, table: &MarkerTable) -> Result<(), TrcError> {
    table.validate()?;
    write_body(&mut out, table).map_err(TrcError::Stream)
}

fn write_body(out: &mut impl Write, t: &MarkerTable) -> io::Result<()> {
    write!(out, "PathFileType\t4\t(X/Y/Z)")?;
    if !t.source_name.is_empty() {
        write!(out, "\t{}", t.source_name)?;
    }
    writeln!(out, "\n{}", KEYS.join("\t"))?;
    write_number(out, t.rate_hz)?;
    out.write_all(b"\t")?;
    write_number(out, t.camera_rate_hz)?;
    write!(out, "\t{}\t{}\t{}\t", t.n_frames(), t.n_markers(), t.units)?;
    write_number(out, t.orig_rate_hz)?;
    writeln!(out, "\t{}\t{}", t.orig_start_frame, t.orig_num_frames)?;
    write!(out, "Frame#\tTime")?;
    for (m, label) in t.labels.iter().enumerate() {
        // Two empty fields after each name but the last (no trailing tab).
        let gap = if m > 0 { "\t\t\t" } else { "\t" };
        write!(out, "{gap}{label}")?;
    }
    write!(out, "\n\t")?;
    for m in 1..=t.n_markers() {
        write!(out, "\tX{m}\tY{m}\tZ{m}")?;
    }
    writeln!(out, "\n")?;
    let markers = t.n_markers();
    for (f, (frame, time)) in t.frame_numbers.iter().zip(&t.time_s).enumerate() {
        write!(out, "{frame}\t")?;
        write_number(out, *time)?;
        for p in &t.positions[f * markers..(f + 1) * markers] {
            let missing = p.iter().any(|x| x.is_nan());
            for &x in p {
                out.write_all(b"\t")?;
                write_number(out, if missing { f64::NAN } else { x })?;
            }
        }
        out.write_all(b"\n")?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn read(relative: &str) -> Option<MarkerTable> {
        let path = crate::io::data::require(module_path!(), relative)?;
        Some(read_trc(&path).unwrap())
    }

    fn round_trip(table: &MarkerTable) -> MarkerTable {
        let mut bytes = Vec::new();
        write_trc_to(&mut bytes, table).unwrap();
        parse_trc(&bytes, Path::new("round-trip.trc")).unwrap()
    }

    fn assert_same_bits(a: &MarkerTable, b: &MarkerTable) {
        assert_eq!(a.labels, b.labels);
        assert_eq!(a.frame_numbers, b.frame_numbers);
        assert_eq!(a.units, b.units);
        assert_eq!(a.source_name, b.source_name);
        assert_eq!(
            (a.orig_start_frame, a.orig_num_frames),
            (b.orig_start_frame, b.orig_num_frames)
        );
        let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            bits(&[a.rate_hz, a.camera_rate_hz, a.orig_rate_hz]),
            bits(&[b.rate_hz, b.camera_rate_hz, b.orig_rate_hz])
        );
        assert_eq!(bits(&a.time_s), bits(&b.time_s));
        assert_eq!(a.positions.len(), b.positions.len());
        for (i, (p, q)) in a.positions.iter().zip(&b.positions).enumerate() {
            let same = p.iter().zip(q).all(|(x, y)| x.to_bits() == y.to_bits())
                || (p.iter().all(|x| x.is_nan()) && q.iter().all(|x| x.is_nan()));
            assert!(same, "position {i}: {p:?} vs {q:?}");
        }
    }

    /// Independent count of missing samples: triples that are empty/absent or exactly zero.
    fn count_gaps_in_text(text: &str, markers: usize) -> usize {
        text.lines()
            .skip(5)
            .filter(|l| !l.trim().is_empty())
            .map(|l| {
                let f: Vec<&str> = l.split('\t').collect();
                (0..markers)
                    .filter(|m| {
                        let c: Vec<Option<f64>> = (0..3)
                            .map(|a| f.get(2 + 3 * m + a).and_then(|s| s.trim().parse().ok()))
                            .collect();
                        c.iter().any(Option::is_none) || c.iter().all(|v| *v == Some(0.0))
                    })
                    .count()
            })
            .sum()
    }

    /// Every time step is within `tol` s of `1 / rate_hz`, and frame numbers count up by one.
    fn assert_uniform(t: &MarkerTable, tol: f64) {
        for (i, w) in t.time_s.windows(2).enumerate() {
            assert!(
                (w[1] - w[0] - 1.0 / t.rate_hz).abs() <= tol,
                "step {i}: {}",
                w[1] - w[0]
            );
        }
        for w in t.frame_numbers.windows(2) {
            assert_eq!(w[1], w[0] + 1);
        }
    }

    #[test]
    fn dm_markers_120_hz_mm_with_zero_gaps() {
        let Some(path) = crate::io::data::require(module_path!(), "gc6-dm/DM_ngait_og1_new.trc")
        else {
            return;
        };
        let t = read_trc(&path).unwrap();
        // The header's NumFrames/NumMarkers (381, 68) equal what was read (the reader also
        // enforces this; here it is checked against the numbers printed in the file).
        assert_eq!((t.n_frames(), t.n_markers()), (381, 68));
        assert_eq!(t.positions.len(), 381 * 68);
        assert_eq!(
            (t.rate_hz, t.camera_rate_hz, t.units.as_str()),
            (120.0, 120.0, "mm")
        );
        assert_eq!((t.orig_start_frame, t.orig_num_frames), (0, 381));
        assert_eq!(t.frame_numbers.first().copied(), Some(1));
        assert_eq!(t.time_s.first().copied(), Some(0.75));
        assert_uniform(&t, 1e-6); // times printed to 6 decimals
        assert_eq!(t.labels.first().map(String::as_str), Some("Sternum"));
        // The exporter's 0 0 0 gaps are missing, and none remain as positions.
        let text = std::fs::read_to_string(&path).unwrap();
        let missing = t.positions.iter().filter(|p| p[0].is_nan()).count();
        assert_eq!(missing, count_gaps_in_text(&text, 68));
        assert!(missing > 0);
        assert!(!t.positions.iter().any(|p| p.iter().all(|&x| x == 0.0)));
        // Y up in mm: the sternum of a standing adult is 1.1–1.6 m above the floor.
        let sternum = t.marker_index("Sternum").unwrap();
        let heights: Vec<f64> = t
            .trajectory(sternum)
            .filter(|p| !p[1].is_nan())
            .map(|p| p[1])
            .collect();
        assert!(heights.len() > 300);
        assert!(
            heights.iter().all(|y| (1100.0..1600.0).contains(y)),
            "{heights:?}"
        );
        let m = t.positions_m().unwrap();
        assert_eq!(
            m[sternum][1].to_bits(),
            (t.positions[sternum][1] / 1000.0).to_bits()
        );
    }

    #[test]
    fn gait2392_walk_60_hz() {
        let Some(t) = read("gait2392/subject01_walk1.trc") else {
            return;
        };
        assert_eq!((t.n_frames(), t.n_markers()), (151, 41));
        assert_eq!((t.rate_hz, t.units.as_str()), (60.0, "mm"));
        assert_eq!(t.source_name, "subject01_walk1.trc");
        assert_uniform(&t, 1e-3); // times printed to 3 decimals (0.017, 0.033, …)
        assert_eq!(t.labels.last().map(String::as_str), Some("Top.Head"));
        assert!(t.marker_index("R.ASIS").is_some());
    }

    #[test]
    fn gait2392_static_60_hz() {
        let Some(t) = read("gait2392/subject01_static.trc") else {
            return;
        };
        assert_eq!((t.n_frames(), t.n_markers()), (300, 49));
        assert_eq!((t.rate_hz, t.units.as_str()), (60.0, "mm"));
        assert_uniform(&t, 1e-3);
        // A static trial: quiet-standing sway moves the right ASIS by about 1 cm at most (it
        // measures 7 mm here), where walking moves it by metres.
        let asis = t.marker_index("R.ASIS").unwrap();
        let xs: Vec<f64> = t.trajectory(asis).map(|p| p[0]).collect();
        let range = xs.iter().copied().fold(f64::MIN, f64::max)
            - xs.iter().copied().fold(f64::MAX, f64::min);
        assert!(range < 20.0, "{range} mm");
    }

    #[test]
    fn real_files_round_trip_bit_for_bit() {
        for relative in [
            "gc6-dm/DM_ngait_og1_new.trc",
            "gait2392/subject01_walk1.trc",
            "gait2392/subject01_static.trc",
        ] {
            let Some(original) = read(relative) else {
                continue;
            };
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("copy.trc");
            write_trc(&path, &original).unwrap();
            let back = read_trc(&path).unwrap();
            assert_same_bits(&original, &back);
            let text = std::fs::read_to_string(&path).unwrap();
            assert!(!text.lines().any(|l| l.ends_with('\t')), "{relative}");
        }
    }

    #[test]
    fn written_header_is_the_opensim_form() {
        let t = MarkerTable {
            source_name: "a.trc".into(),
            labels: vec!["A".into(), "B".into()],
            rate_hz: 100.0,
            camera_rate_hz: 100.0,
            units: "mm".into(),
            orig_rate_hz: 100.0,
            orig_start_frame: 1,
            orig_num_frames: 1,
            frame_numbers: vec![1],
            time_s: vec![0.0],
            positions: vec![[1.5, -2.0, 3.0], [f64::NAN; 3]],
        };
        let mut out = Vec::new();
        write_trc_to(&mut out, &t).unwrap();
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "PathFileType\t4\t(X/Y/Z)\ta.trc\n\
             DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n\
             100\t100\t1\t2\tmm\t100\t1\t1\n\
             Frame#\tTime\tA\t\t\tB\n\
             \t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\
             \n\
             1\t0\t1.5\t-2\t3\tNaN\tNaN\tNaN\n"
        );
    }

    /// Issue 18 item 10: a file cut in its last row (no final newline, a short row) is an
    /// error naming the line, not a frame with its last markers missing.
    #[test]
    fn a_file_cut_in_its_last_row_is_an_error() {
        let head = "PathFileType\t4\t(X/Y/Z)\tx.trc\n\
                    DataRate\tNumFrames\tNumMarkers\tUnits\n\
                    50\t2\t2\tm\n\
                    Frame#\tTime\tA\t\t\tB\t\t\n\
                    \t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\
                    1\t0\t1\t2\t3\t4\t5\t6\n";
        let cut = format!("{head}2\t0.01\t1\t2\t3\t4.1");
        let e = parse_trc(cut.as_bytes(), Path::new("cut.trc"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 7") && e.contains("truncated"), "{e}");
        // The same short row ended by its newline is a row with a missing marker.
        assert!(parse_trc(format!("{cut}\n").as_bytes(), Path::new("cut.trc")).is_ok());
    }

    #[test]
    fn short_rows_and_empty_fields_are_missing_markers() {
        let text = "PathFileType\t4\t(X/Y/Z)\tx.trc\n\
                    DataRate\tNumFrames\tNumMarkers\tUnits\n\
                    50\t3\t2\tm\n\
                    Frame#\tTime\tA\t\t\tB\t\t\n\
                    \t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\
                    \n\
                    1\t0\t1\t2\t3\n\
                    2\t0.02\t\t2\t3\t4\t5\t6\t\n\
                    3\t0.04\t0\t0\t0\t4\t5\r\n";
        let t = parse_trc(text.as_bytes(), Path::new("x.trc")).unwrap();
        assert_eq!(t.n_frames(), 3);
        assert_eq!(t.position(0, 0), Some([1.0, 2.0, 3.0]));
        let missing = |f, m| t.position(f, m).unwrap().iter().all(|x| x.is_nan());
        assert!(missing(0, 1)); // row ends after the first marker
        assert!(missing(1, 0)); // empty X field
        assert_eq!(t.position(1, 1), Some([4.0, 5.0, 6.0]));
        assert!(missing(2, 0)); // exact 0 0 0
        assert!(missing(2, 1)); // Z absent
        // Defaults for the keys this file lacks.
        assert_eq!(
            (t.camera_rate_hz, t.orig_start_frame, t.orig_num_frames),
            (50.0, 1, 3)
        );
        assert_eq!(
            t.positions_m().unwrap()[3].map(f64::to_bits),
            [4.0, 5.0, 6.0].map(f64::to_bits)
        );
        assert!(t.position(0, 2).is_none());
    }

    #[test]
    fn header_errors_name_the_line() {
        let head = "PathFileType\t4\t(X/Y/Z)\tx.trc\nDataRate\tNumFrames\tNumMarkers\tUnits\n";
        let error = |text: &str| {
            parse_trc(text.as_bytes(), Path::new("x.trc"))
                .unwrap_err()
                .to_string()
        };
        let m = error("hello\n");
        assert!(m.contains("x.trc: line 1: expected `PathFileType`"), "{m}");
        let m = error(head);
        assert!(
            m.contains("line 3: file ends before the header values"),
            "{m}"
        );
        let m = error(&format!("{head}50\t1\t1\n"));
        assert!(m.contains("line 3: 3 values for the 4 keys"), "{m}");
        let m = error(&format!("{head}fast\t1\t1\tmm\n"));
        assert!(m.contains("line 3: DataRate `fast`"), "{m}");
        let m = error(&format!("{head}50\t1\t2\tmm\nFrame#\tTime\tA\n"));
        assert!(
            m.contains("line 4: 1 marker names but NumMarkers (line 3) is 2"),
            "{m}"
        );
        let m = error(&format!(
            "{head}50\t1\t1\tmm\nFrame#\tTime\tA\n\t\tX1\tY1\n"
        ));
        assert!(
            m.contains("line 5: 2 coordinate labels for 1 markers"),
            "{m}"
        );
        let body = format!("{head}50\t2\t1\tmm\nFrame#\tTime\tA\n\t\tX1\tY1\tZ1\n\n");
        let m = error(&format!("{body}1\t0\t1\t2\t3\n"));
        assert!(
            m.contains("line 3: NumFrames is 2 but the file has 1 rows"),
            "{m}"
        );
        let m = error(&format!("{body}1\t0\t1\t2\t3\n2\t0.02\t1\t2y\t3\n"));
        assert!(
            m.contains("x.trc: line 8: field 4 (`A` Y): `2y` is not a number"),
            "{m}"
        );
        let m = error(&format!("{body}1\t0\t1\t2\t3\t4\n"));
        assert!(m.contains("line 7: 6 fields, more than the 5"), "{m}");
        let m = error(&format!("{body}one\t0\n"));
        assert!(m.contains("line 7: field 1 (frame number): `one`"), "{m}");
        let m = error(&format!("{body}1\n"));
        assert!(m.contains("line 7: field 2 (time): ``"), "{m}");
        let m = read_trc("/no/such.trc").unwrap_err().to_string();
        assert!(m.contains("/no/such.trc"), "{m}");
    }

    #[test]
    fn truncated_real_file_errors_unless_cut_in_the_last_row() {
        let Some(path) = crate::io::data::require(module_path!(), "gait2392/subject01_walk1.trc")
        else {
            return;
        };
        let bytes = std::fs::read(&path).unwrap();
        let last_row_start = bytes[..bytes.len() - 1]
            .iter()
            .rposition(|&b| b == b'\n')
            .unwrap()
            + 1;
        let dir = tempfile::tempdir().unwrap();
        let copy = dir.path().join("truncated.trc");
        for cut in (0..bytes.len())
            .step_by(997)
            .chain([last_row_start - 1, last_row_start + 5])
        {
            std::fs::write(&copy, &bytes[..cut]).unwrap();
            match read_trc(&copy) {
                Ok(t) => {
                    assert!(cut > last_row_start, "cut at {cut} parsed");
                    assert_eq!(t.n_frames(), 151);
                }
                Err(e) => {
                    let m = e.to_string();
                    assert!(m.contains("truncated.trc: line "), "{m}");
                }
            }
        }
    }

    #[test]
    fn bit_flipped_real_file_errors_or_parses_but_never_panics() {
        let Some(path) = crate::io::data::require(module_path!(), "gait2392/subject01_walk1.trc")
        else {
            return;
        };
        let bytes = std::fs::read(&path).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let copy = dir.path().join("flipped.trc");
        // Deterministic flips spread over the header and the data; then random mutations.
        for (i, at) in (0..bytes.len()).step_by(4099).enumerate() {
            let mut flipped = bytes.clone();
            flipped[at] ^= 1 << (i % 8);
            std::fs::write(&copy, &flipped).unwrap();
            if let Err(e) = read_trc(&copy) {
                let m = e.to_string();
                assert!(m.contains("flipped.trc: line "), "{m}");
            }
        }
        let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig::with_cases(64));
        let mutation = prop::collection::vec((0..bytes.len(), any::<u8>()), 1..8);
        runner
            .run(&mutation, |changes| {
                let mut copy = bytes.clone();
                for (at, byte) in changes {
                    copy[at] = byte;
                }
                if let Err(e) = parse_trc(&copy, Path::new("mutated.trc")) {
                    let m = e.to_string();
                    prop_assert!(m.starts_with("mutated.trc: line "), "{}", m);
                }
                Ok(())
            })
            .unwrap();
    }

    fn coordinate() -> impl Strategy<Value = f64> {
        prop_oneof![
            8 => any::<f64>().prop_filter("finite", |x| x.is_finite()),
            1 => Just(0.0),
            1 => Just(-0.0),
        ]
    }

    fn marker_table() -> impl Strategy<Value = MarkerTable> {
        (0usize..5, 0usize..12).prop_flat_map(|(markers, frames)| {
            let position = prop_oneof![
                6 => [coordinate(), coordinate(), coordinate()]
                    .prop_map(|p| if p.iter().all(|&x| x == 0.0) { [f64::NAN; 3] } else { p }),
                1 => Just([f64::NAN; 3]),
            ];
            (
                prop::collection::vec("[A-Za-z][A-Za-z0-9._ ]{0,8}[A-Za-z0-9]", markers),
                prop::collection::vec(position, markers * frames),
                prop::collection::vec(
                    any::<f64>().prop_filter("finite", |x| x.is_finite()),
                    frames,
                ),
                prop::collection::vec(any::<u64>(), frames),
                (1e-3f64..1e4, "[a-z]{1,3}", 0u64..1000, 0u64..100_000),
            )
                .prop_map(
                    |(labels, positions, time_s, frame_numbers, (rate, units, start, orig))| {
                        MarkerTable {
                            source_name: "random.trc".into(),
                            labels,
                            rate_hz: rate,
                            camera_rate_hz: rate * 2.0,
                            units,
                            orig_rate_hz: rate,
                            orig_start_frame: start,
                            orig_num_frames: orig,
                            frame_numbers,
                            time_s,
                            positions,
                        }
                    },
                )
        })
    }

    proptest! {
        #[test]
        fn random_tables_round_trip_bit_for_bit(t in marker_table()) {
            assert_same_bits(&t, &round_trip(&t));
        }
    }
}
