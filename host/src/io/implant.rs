//! The Grand Challenge instrumented-implant load-cell CSV (`jw_ngait_og3_knee_forces.csv`).
//!
//! # The file
//! ```text
//! Time(sec),PM,AM,AL,PL,GON,GRFz
//! 1.806670,14.528429,15.605992,12.029920,9.730784,60.561880,0.000769,
//! ```
//! Every data row ends with a trailing comma (tolerated, not required). `PM`, `AM`, `AL`, `PL`
//! are the posterior-medial, anterior-medial, anterior-lateral and posterior-lateral load cells
//! of the eTibia tray in **lbf**; `GON` is the goniometer in degrees; `GRFz` is not meaningful and
//! is dropped. Other Grand Challenge trials name the last column `GRF`, and some files have no
//! `GON` or no `GRFz`/`GRF` column: the header is `Time(sec),PM,AM,AL,PL`, then optionally `GON`,
//! then optionally `GRFz` or `GRF` ([`HEADER_FORMS`]); without `GON` the goniometer is `NaN`.
//! Line ends may be LF, CRLF or CR only, after an optional byte-order mark
//! ([`crate::io::text`]).
//!
//! # Forces
//! Compartment forces are the published tray coefficients applied to the four cells, in newtons
//! (see [`MEDIAL_SHARE`], [`LATERAL_SHARE`], [`N_PER_LBF`]); the total is the sum of the cells.
//! Each cell's medial and lateral shares add up to 1, so `medial + lateral == total`.
//!
//! # Time base
//! Times are read as written (seconds, 120 Hz). In the GC4 JW file they run 1.80667–4.22334 s on a
//! uniform 1/120 s grid (within 1e-6 s), one row per C3D point frame 218–508; they sit 1/600 s
//! (two analog samples) before `(frame − 1) / 120`. [`ImplantForces::nearest_frames`] maps them to
//! frames.

use std::path::{Path, PathBuf};

use crate::io::text::text_lines;

/// Newtons per pound-force, as given in the data README (the exact value is 4.4482216152605).
pub const N_PER_LBF: f64 = 4.4482216;

/// Share of each cell `[PM, AM, AL, PL]` carried by the medial compartment.
///
/// Source: the Grand Challenge GC4 tray coefficients as given in the data README (Fregly et al.
/// 2012, J Orthop Res 30:503–513).
pub const MEDIAL_SHARE: [f64; 4] = [0.9683, 0.9871, 0.0387, 0.0211];

/// Share of each cell `[PM, AM, AL, PL]` carried by the lateral compartment (same source as
/// [`MEDIAL_SHARE`]; `MEDIAL_SHARE[i] + LATERAL_SHARE[i] = 1`).
pub const LATERAL_SHARE: [f64; 4] = [0.0317, 0.0129, 0.9613, 0.9789];

/// Gravitational acceleration used to express forces in body weights, m/s².
pub const GRAVITY_M_S2: f64 = 9.81;

/// The largest plausible reading of one load cell (lbf): 10 000 lbf = 44.5 kN, some 60 body
/// weights of a 75 kg subject on one cell, far beyond any load a knee carries (in-vivo tibial
/// forces peak at 2–5 BW: Kutzner et al. 2010, J Biomech 43:2164; Bergmann et al. 2014, PLoS
/// ONE 9:e86035). A larger value is a corrupt file or a wrong unit, not a measurement.
pub const CELL_MAX_LBF: f64 = 10_000.0;

/// The header line, field by field (the JW og3 file's).
pub const HEADER: [&str; 7] = ["Time(sec)", "PM", "AM", "AL", "PL", "GON", "GRFz"];

/// The headers accepted, as written in messages.
pub const HEADER_FORMS: &str = "Time(sec),PM,AM,AL,PL[,GON][,GRFz|GRF]";

/// The columns every file has: time and the four cells.
const REQUIRED: [&str; 5] = ["Time(sec)", "PM", "AM", "AL", "PL"];

/// The column names of an accepted header (`None` for any other header).
fn header_columns(row: &[&str]) -> Option<Vec<&'static str>> {
    if row.len() < REQUIRED.len() || row[..REQUIRED.len()] != REQUIRED {
        return None;
    }
    let mut columns = REQUIRED.to_vec();
    let mut rest = &row[REQUIRED.len()..];
    if rest.first() == Some(&"GON") {
        columns.push("GON");
        rest = &rest[1..];
    }
    match rest {
        [] => {}
        ["GRFz"] => columns.push("GRFz"),
        ["GRF"] => columns.push("GRF"),
        _ => return None,
    }
    Some(columns)
}

/// Errors reading the implant CSV. Each names the file and, when parsing, the line and column.
#[derive(Debug, thiserror::Error)]
pub enum ImplantError {
    /// The file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A line is not UTF-8 text.
    #[error("{}: line {line}: not valid UTF-8 text", path.display())]
    NotText {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
    },
    /// The first line is not the expected header.
    #[error("{}: line 1: header is `{found}`, expected `{HEADER_FORMS}`", path.display())]
    WrongHeader {
        /// The file.
        path: PathBuf,
        /// The header found.
        found: String,
    },
    /// A row has the wrong number of fields.
    #[error("{}: line {line}: {found} fields, expected {expected} ({header})", path.display())]
    FieldCount {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// Fields found (the trailing comma's empty field not counted).
        found: usize,
        /// Fields of the file's header.
        expected: usize,
        /// The file's header.
        header: String,
    },
    /// A field is not a finite number.
    #[error("{}: line {line}: column {column}: `{field}` is not a finite number", path.display())]
    BadNumber {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// Name of the column (from [`HEADER`]).
        column: &'static str,
        /// The offending text.
        field: String,
    },
    /// A load cell's value is beyond [`CELL_MAX_LBF`].
    #[error(
        "{}: line {line}: column {column}: {value} lbf is beyond the plausible ±{} lbf of a load cell",
        path.display(),
        CELL_MAX_LBF
    )]
    Implausible {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// Name of the column.
        column: &'static str,
        /// The value.
        value: f64,
    },
    /// A row's time does not increase on the previous row's.
    #[error(
        "{}: line {line}: time {time_s} s does not increase on the previous row's {previous_s} s",
        path.display()
    )]
    TimeNotIncreasing {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// This row's time (s).
        time_s: f64,
        /// The previous row's time (s).
        previous_s: f64,
    },
    /// The file has a header but no data rows.
    #[error("{}: no data rows after the header", path.display())]
    NoRows {
        /// The file.
        path: PathBuf,
    },
}

/// Knee contact forces measured by the instrumented implant, one entry per row.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ImplantForces {
    /// Row times, seconds.
    pub time_s: Vec<f64>,
    /// Raw load cells `[PM, AM, AL, PL]`, lbf.
    pub cells_lbf: Vec<[f64; 4]>,
    /// Medial compartment force, N.
    pub medial_n: Vec<f64>,
    /// Lateral compartment force, N.
    pub lateral_n: Vec<f64>,
    /// Total force (sum of the four cells), N.
    pub total_n: Vec<f64>,
    /// Goniometer, degrees.
    pub goniometer_deg: Vec<f64>,
}

/// Peak forces over a trial, with the time of each.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImplantPeaks {
    /// Largest medial force, N.
    pub medial_n: f64,
    /// Time of the medial peak, s.
    pub medial_time_s: f64,
    /// Largest lateral force, N.
    pub lateral_n: f64,
    /// Time of the lateral peak, s.
    pub lateral_time_s: f64,
    /// Largest total force, N.
    pub total_n: f64,
    /// Time of the total peak, s.
    pub total_time_s: f64,
}

/// Body weight in newtons of a subject of `mass_kg` (with [`GRAVITY_M_S2`] = 9.81 m/s²).
pub fn body_weight_n(mass_kg: f64) -> f64 {
    mass_kg * GRAVITY_M_S2
}

/// `[medial, lateral, total]` in N from the cells `[PM, AM, AL, PL]` in lbf.
pub fn compartment_forces_n(cells_lbf: [f64; 4]) -> [f64; 3] {
    let dot = |share: [f64; 4]| -> f64 { share.iter().zip(cells_lbf).map(|(s, c)| s * c).sum() };
    [
        N_PER_LBF * dot(MEDIAL_SHARE),
        N_PER_LBF * dot(LATERAL_SHARE),
        N_PER_LBF * cells_lbf.iter().sum::<f64>(),
    ]
}

impl ImplantForces {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// Mean sampling rate, `(n − 1) / (t_last − t_first)`, Hz.
    pub fn rate_hz(&self) -> Option<f64> {
        let (first, last) = (self.time_s.first()?, self.time_s.last()?);
        let span = last - first;
        (self.len() >= 2 && span > 0.0).then(|| (self.len() - 1) as f64 / span)
    }

    /// Peak medial, lateral and total forces (largest values; NaN-free data assumed, as read).
    pub fn peaks(&self) -> Option<ImplantPeaks> {
        let peak = |values: &[f64]| -> Option<(f64, f64)> {
            values
                .iter()
                .zip(&self.time_s)
                .map(|(&f, &t)| (f, t))
                .reduce(|best, next| if next.0 > best.0 { next } else { best })
        };
        let (medial_n, medial_time_s) = peak(&self.medial_n)?;
        let (lateral_n, lateral_time_s) = peak(&self.lateral_n)?;
        let (total_n, total_time_s) = peak(&self.total_n)?;
        Some(ImplantPeaks {
            medial_n,
            medial_time_s,
            lateral_n,
            lateral_time_s,
            total_n,
            total_time_s,
        })
    }

    /// The 1-based frame nearest to each row at `rate_hz`, taking frame `f` at `(f − 1) / rate_hz`
    /// (the C3D convention of the data README).
    pub fn nearest_frames(&self, rate_hz: f64) -> Vec<i64> {
        self.time_s
            .iter()
            .map(|t| (t * rate_hz).round() as i64 + 1)
            .collect()
    }
}

/// Reads the implant CSV.
pub fn read_implant_csv(path: impl AsRef<Path>) -> Result<ImplantForces, ImplantError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| ImplantError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_implant_csv(&bytes, path)
}

/// Comma-separated, trimmed fields without the one empty field a trailing comma leaves.
fn fields(line: &str) -> Vec<&str> {
    let line = line.trim();
    let line = line.strip_suffix(',').unwrap_or(line);
    line.split(',').map(str::trim).collect()
}

/// Parses the bytes of the implant CSV; `source` names the file in errors.
pub fn parse_implant_csv(bytes: &[u8], source: &Path) -> Result<ImplantForces, ImplantError> {
    let path = || source.to_path_buf();
    let mut forces = ImplantForces::default();
    let mut columns: Option<Vec<&'static str>> = None;
    for (line, text) in text_lines(bytes) {
        let text = text.ok_or_else(|| ImplantError::NotText { path: path(), line })?;
        if text.trim().is_empty() {
            continue;
        }
        let row = fields(text);
        let Some(names) = &columns else {
            columns = Some(
                header_columns(&row).ok_or_else(|| ImplantError::WrongHeader {
                    path: path(),
                    found: text.trim().to_owned(),
                })?,
            );
            continue;
        };
        if row.len() != names.len() {
            return Err(ImplantError::FieldCount {
                path: path(),
                line,
                found: row.len(),
                expected: names.len(),
                header: names.join(","),
            });
        }
        let mut values = [f64::NAN; 6];
        for (field, &column) in row.iter().zip(names) {
            let slot = match column {
                "GON" => 5,
                "GRFz" | "GRF" => continue,
                _ => REQUIRED.iter().position(|c| *c == column).unwrap_or(0),
            };
            values[slot] = field
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| ImplantError::BadNumber {
                    path: path(),
                    line,
                    column,
                    field: (*field).to_owned(),
                })?;
        }
        let [time, pm, am, al, pl, gon] = values;
        if let Some(&previous_s) = forces.time_s.last()
            && time <= previous_s
        {
            return Err(ImplantError::TimeNotIncreasing {
                path: path(),
                line,
                time_s: time,
                previous_s,
            });
        }
        let cells = [pm, am, al, pl];
        for (&value, column) in cells.iter().zip(&HEADER[1..5]) {
            if value.abs() > CELL_MAX_LBF {
                return Err(ImplantError::Implausible {
                    path: path(),
                    line,
                    column,
                    value,
                });
            }
        }
        let [medial, lateral, total] = compartment_forces_n(cells);
        forces.time_s.push(time);
        forces.cells_lbf.push(cells);
        forces.medial_n.push(medial);
        forces.lateral_n.push(lateral);
        forces.total_n.push(total);
        forces.goniometer_deg.push(gon);
    }
    if columns.is_none() {
        return Err(ImplantError::WrongHeader {
            path: path(),
            found: String::new(),
        });
    }
    if forces.is_empty() {
        return Err(ImplantError::NoRows { path: path() });
    }
    Ok(forces)
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = "gc4-jw/jw_ngait_og3_knee_forces.csv";
    /// Subject JW's body mass (data README).
    const JW_MASS_KG: f64 = 66.7;

    fn parse(text: &str) -> Result<ImplantForces, ImplantError> {
        parse_implant_csv(text.as_bytes(), Path::new("mem.csv"))
    }

    /// Issue 18 item 10: time going backwards and a cell of 1e30 are errors naming the line,
    /// for every command (`inspect` passed them).
    #[test]
    fn backwards_time_and_impossible_cells_are_refused() {
        let head = "Time(sec),PM,AM,AL,PL,GON,GRFz\n";
        let row = |t: &str, pm: &str| format!("{t},{pm},1,1,1,10,0\n");
        let e = parse(&format!("{head}{}{}", row("0.1", "1"), row("0.05", "1")))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 3") && e.contains("does not increase"),
            "{e}"
        );
        let e = parse(&format!("{head}{}{}", row("0.1", "1"), row("0.2", "1e30")))
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 3") && e.contains("PM"), "{e}");
        assert!(parse(&format!("{head}{}{}", row("0.1", "1"), row("0.2", "-400"))).is_ok());
    }

    #[test]
    fn shares_of_each_cell_sum_to_one() {
        for (m, l) in MEDIAL_SHARE.iter().zip(LATERAL_SHARE) {
            assert!((m + l - 1.0).abs() < 1e-15, "{m} + {l}");
        }
    }

    #[test]
    fn first_row_by_hand() {
        // The file's first row, with the README's formulas evaluated term by term.
        let f = parse(
            "Time(sec),PM,AM,AL,PL,GON,GRFz\n\
             1.806670,14.528429,15.605992,12.029920,9.730784,60.561880,0.000769,\n",
        )
        .unwrap();
        let (pm, am, al, pl) = (14.528429, 15.605992, 12.029920, 9.730784);
        let medial = 4.4482216 * (0.9871 * am + 0.9683 * pm + 0.0387 * al + 0.0211 * pl);
        let lateral = 4.4482216 * (0.0129 * am + 0.0317 * pm + 0.9613 * al + 0.9789 * pl);
        let total = 4.4482216 * (pm + am + al + pl);
        assert!((f.medial_n[0] - medial).abs() < 1e-9 * medial);
        assert!((f.lateral_n[0] - lateral).abs() < 1e-9 * lateral);
        assert!((f.total_n[0] - total).abs() < 1e-9 * total);
        assert_eq!(f.goniometer_deg[0].to_bits(), 60.561880f64.to_bits());
        assert_eq!(f.cells_lbf[0][1].to_bits(), am.to_bits()); // AM is the third column
    }

    #[test]
    fn gc4_peak_is_about_1600_n_and_2_45_bw() {
        let Some(path) = crate::io::data::require(module_path!(), FILE) else {
            return;
        };
        let f = read_implant_csv(&path).unwrap();
        assert_eq!(f.len(), 291);
        let peaks = f.peaks().unwrap();
        // README: peak total ≈ 1600 N ≈ 2.45 BW (BW rounded to 0.01, so within 0.005 + slack).
        assert!((1500.0..1700.0).contains(&peaks.total_n), "{peaks:?}");
        let bw = peaks.total_n / body_weight_n(JW_MASS_KG);
        assert!((bw - 2.45).abs() < 0.006, "{bw} BW");
        // Medial carries most of the load in gait for this subject.
        assert!(peaks.medial_n > peaks.lateral_n, "{peaks:?}");
        assert!(peaks.total_n >= peaks.medial_n.max(peaks.lateral_n));
    }

    #[test]
    fn gc4_medial_plus_lateral_is_total() {
        let Some(path) = crate::io::data::require(module_path!(), FILE) else {
            return;
        };
        let f = read_implant_csv(&path).unwrap();
        for i in 0..f.len() {
            let sum = f.medial_n[i] + f.lateral_n[i];
            let rel = (sum - f.total_n[i]).abs() / f.total_n[i].abs().max(1.0);
            assert!(rel < 1e-9, "row {i}: {sum} vs {}", f.total_n[i]);
        }
    }

    #[test]
    fn gc4_time_base_is_the_c3d_trial() {
        let Some(path) = crate::io::data::require(module_path!(), FILE) else {
            return;
        };
        let f = read_implant_csv(&path).unwrap();
        // A uniform 1/120 s grid from the first time, within 1e-6 s.
        let t0 = f.time_s[0];
        for (i, t) in f.time_s.iter().enumerate() {
            assert!((t - t0 - i as f64 / 120.0).abs() < 1e-6, "row {i}: {t}");
        }
        assert!((f.rate_hz().unwrap() - 120.0).abs() < 1e-3);
        // One row per C3D point frame 218..=508 (the trial's span, t = 1.807–4.223 s).
        let frames = f.nearest_frames(120.0);
        assert_eq!(frames, (218..=508).collect::<Vec<i64>>());
        assert!((t0 - 1.807).abs() < 5e-4 && (f.time_s[290] - 4.223).abs() < 5e-4);
        // The times are not on (frame − 1)/120 itself: every row sits 1/600 s (two 1200 Hz
        // analog samples) earlier; the first time is printed rounded to 1e-5 s.
        for (t, frame) in f.time_s.iter().zip(&frames) {
            let offset = t - (*frame - 1) as f64 / 120.0;
            assert!((offset + 1.0 / 600.0).abs() < 5e-6, "offset {offset} s");
        }
    }

    #[test]
    fn header_and_fields_are_checked() {
        let message = |text: &str| parse(text).unwrap_err().to_string();
        let m = message("Time,PM,AM,AL,PL,GON,GRFz\n1,2,3,4,5,6,7,\n");
        assert!(m.contains("mem.csv: line 1: header is `Time,PM"), "{m}");
        let m = message("Time(sec),PM,AM,AL,PL,GON,GRFz\n1,2,3,4,5,6,7,\n1,2,x3,4,5,6,7,\n");
        assert!(
            m.contains("mem.csv: line 3: column AM: `x3` is not a finite number"),
            "{m}"
        );
        let m = message("Time(sec),PM,AM,AL,PL,GON,GRFz\n1,2,3,4,5,6,\n");
        assert!(m.contains("line 2: 6 fields, expected 7"), "{m}");
        let m = message("Time(sec),PM,AM,AL,PL,GON,GRFz\n1,2,3,NaN,5,6,7,\n");
        assert!(m.contains("line 2: column AL: `NaN`"), "{m}");
        let m = message("Time(sec),PM,AM,AL,PL,GON,GRFz\n\n");
        assert!(m.contains("no data rows"), "{m}");
        let m = message("");
        assert!(m.contains("mem.csv: line 1: header is ``"), "{m}");
        let m = read_implant_csv("/no/such.csv").unwrap_err().to_string();
        assert!(m.contains("/no/such.csv"), "{m}");
        // Without the trailing comma and with CRLF the row is still read.
        let f = parse("Time(sec),PM,AM,AL,PL,GON,GRFz\r\n0.5,1,1,1,1,30,0\r\n").unwrap();
        assert_eq!(f.total_n[0].to_bits(), (4.0 * N_PER_LBF).to_bits());
    }

    /// The forms other Grand Challenge trials take: CR-only line ends, a `GRF` last column, a
    /// byte-order mark, no `GON` or no `GRF` column. The og3 file rewritten in each form reads
    /// back to the same forces, bit for bit.
    #[test]
    fn other_trials_line_ends_bom_and_columns() {
        let f =
            parse("\u{feff}Time(sec),PM,AM,AL,PL,GON,GRF\r0.5,1,1,1,1,30,0,\r1.0,2,2,2,2,31,0,\r")
                .unwrap();
        assert_eq!(f.len(), 2);
        assert_eq!(f.total_n[1].to_bits(), (8.0 * N_PER_LBF).to_bits());
        assert_eq!(f.goniometer_deg, vec![30.0, 31.0]);
        let f = parse("Time(sec),PM,AM,AL,PL\n0.5,1,1,1,1\n").unwrap();
        assert!(f.goniometer_deg[0].is_nan());
        let f = parse("Time(sec),PM,AM,AL,PL,GRFz\r\n0.5,1,1,1,1,0,\r\n").unwrap();
        assert!(f.goniometer_deg[0].is_nan() && f.total_n[0] > 0.0);
        let m = parse("Time(sec),PM,AM,AL,PL,GRF,GON\n0.5,1,1,1,1,0,3\n")
            .unwrap_err()
            .to_string();
        assert!(
            m.contains("line 1: header is `Time(sec),PM,AM,AL,PL,GRF,GON`, expected `Time(sec),PM,AM,AL,PL[,GON][,GRFz|GRF]`"),
            "{m}"
        );
        let m = parse("Time(sec),PM,AM,AL,PL,GON\r0.5,1,1,1,1\r")
            .unwrap_err()
            .to_string();
        assert!(
            m.contains("line 2: 5 fields, expected 6 (Time(sec),PM,AM,AL,PL,GON)"),
            "{m}"
        );

        let Some(path) = crate::io::data::require(module_path!(), FILE) else {
            return;
        };
        let bytes = std::fs::read(&path).unwrap();
        let reference = parse_implant_csv(&bytes, &path).unwrap();
        let text = String::from_utf8(bytes).unwrap();
        let cr_only = text
            .replace("\r\n", "\n")
            .replace('\n', "\r")
            .replace(",GRFz", ",GRF");
        for variant in [
            cr_only.clone(),
            format!("\u{feff}{cr_only}"),
            text.replace('\n', "\r\n"),
        ] {
            let f = parse(&variant).unwrap();
            assert_eq!(f, reference);
        }
    }

    #[test]
    fn corrupted_copies_error_with_line_or_parse() {
        let Some(path) = crate::io::data::require(module_path!(), FILE) else {
            return;
        };
        let bytes = std::fs::read(&path).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let copy = dir.path().join("corrupt.csv");
        for (i, at) in (0..bytes.len()).step_by(331).enumerate() {
            let mut flipped = bytes.clone();
            flipped[at] ^= 1 << (i % 8);
            for data in [&flipped[..], &bytes[..at]] {
                std::fs::write(&copy, data).unwrap();
                if let Err(e) = read_implant_csv(&copy) {
                    let m = e.to_string();
                    assert!(m.starts_with(&format!("{}: ", copy.display())), "{m}");
                    assert!(m.contains("line ") || m.contains("no data rows"), "{m}");
                }
            }
        }
    }
}
