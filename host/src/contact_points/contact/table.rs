//! The contact CSV (one row per frame) and the per-compartment summary of a run.
//!
//! # The CSV
//! Comma-separated, one header line, then one row per frame, lengths in **millimetres** and areas
//! in mm² (the columns say so). The columns, in this order, are stable:
//! `frame` (the pose's label), `flexion_deg` (positive in flexion), then for `medial_` and
//! `lateral_`: `<side>_x_mm`, `<side>_y_mm`, `<side>_z_mm` (contact point, tibia frame),
//! `<side>_femur_x_mm`, `<side>_femur_y_mm`, `<side>_femur_z_mm` (the same point, femur frame),
//! `<side>_min_distance_mm` (signed, negative in penetration), `<side>_area_mm2` (proximity area).
//! A label containing a comma, a quote or a line break is quoted (RFC 4180).
//!
//! The vertex count of the proximity region is not stored: rows read back have
//! [`CompartmentContact::vertices`] = 0.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::{Compartment, CompartmentContact, FrameContact};

/// The column names, in order.
pub const CSV_HEADER: [&str; 18] = [
    "frame",
    "flexion_deg",
    "medial_x_mm",
    "medial_y_mm",
    "medial_z_mm",
    "medial_femur_x_mm",
    "medial_femur_y_mm",
    "medial_femur_z_mm",
    "medial_min_distance_mm",
    "medial_area_mm2",
    "lateral_x_mm",
    "lateral_y_mm",
    "lateral_z_mm",
    "lateral_femur_x_mm",
    "lateral_femur_y_mm",
    "lateral_femur_z_mm",
    "lateral_min_distance_mm",
    "lateral_area_mm2",
];

const MM_PER_M: f64 = 1e3;
const MM2_PER_M2: f64 = 1e6;

/// Why a contact CSV cannot be written or read.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// The file cannot be opened, read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The first line is not the contact CSV header.
    #[error("{}: line 1: not a genu contact CSV: expected the header `{expected}`, found `{found}`", path.display())]
    Header {
        /// The file.
        path: PathBuf,
        /// The header genu writes.
        expected: String,
        /// The first line found.
        found: String,
    },
    /// A row has the wrong number of fields.
    #[error("{}: line {line}: {found} fields, expected {expected}", path.display())]
    Columns {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// Fields found.
        found: usize,
        /// Fields expected.
        expected: usize,
    },
    /// A field is not a finite number.
    #[error("{}: line {line}: column {column}: `{value}` is not a finite number", path.display())]
    Field {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// The column name.
        column: &'static str,
        /// The text found.
        value: String,
    },
    /// A quoted label is not closed on its line.
    #[error("{}: line {line}: unterminated quoted field", path.display())]
    Quote {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
    },
}

fn quoted(label: &str) -> String {
    if label.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", label.replace('"', "\"\""))
    } else {
        label.to_owned()
    }
}

/// The table of `frames` as the CSV has it: the labels (column `frame`), then every other
/// column of [`CSV_HEADER`] with its values in the CSV's units (mm, mm²).
pub fn columns(frames: &[FrameContact]) -> (Vec<String>, Vec<(&'static str, Vec<f64>)>) {
    let labels = frames.iter().map(|f| f.label.clone()).collect();
    let mut numbers: Vec<(&'static str, Vec<f64>)> = CSV_HEADER[1..]
        .iter()
        .map(|name| (*name, Vec::with_capacity(frames.len())))
        .collect();
    for f in frames {
        let mut row = vec![f.flexion_deg];
        for c in Compartment::ALL {
            let k = f.compartment(c);
            row.extend(k.tibia_m.iter().chain(&k.femur_m).map(|v| v * MM_PER_M));
            row.push(k.min_distance_m * MM_PER_M);
            row.push(k.area_m2 * MM2_PER_M2);
        }
        for ((_, column), v) in numbers.iter_mut().zip(row) {
            column.push(v);
        }
    }
    (labels, numbers)
}

/// Writes the header and one row per frame ([`columns`], every number as `{:.6}`).
pub fn write_csv(mut out: impl Write, frames: &[FrameContact]) -> std::io::Result<()> {
    writeln!(out, "{}", CSV_HEADER.join(","))?;
    let (labels, numbers) = columns(frames);
    for (k, label) in labels.iter().enumerate() {
        write!(out, "{}", quoted(label))?;
        for (_, column) in &numbers {
            write!(out, ",{:.6}", column[k])?;
        }
        writeln!(out)?;
    }
    Ok(())
}

/// Writes the contact CSV to a file.
pub fn write_csv_file(path: &Path, frames: &[FrameContact]) -> Result<(), TableError> {
    let io = |source| TableError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::create(path).map_err(io)?;
    let mut out = std::io::BufWriter::new(file);
    write_csv(&mut out, frames).map_err(io)?;
    out.flush().map_err(io)
}

/// Reads a contact CSV written by [`write_csv`].
pub fn read_csv(path: &Path) -> Result<Vec<FrameContact>, TableError> {
    let text = crate::io::text::read_text(path).map_err(|source| TableError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_csv(&text, path)
}

/// Splits one CSV line into fields, undoing RFC 4180 quoting; `None` for an unclosed quote.
fn split_line(line: &str) -> Option<Vec<String>> {
    let mut fields = Vec::new();
    let mut field = String::new();
    let mut chars = line.chars().peekable();
    let mut in_quotes = false;
    while let Some(ch) = chars.next() {
        match (in_quotes, ch) {
            (true, '"') if chars.peek() == Some(&'"') => {
                field.push('"');
                chars.next();
            }
            (true, '"') => in_quotes = false,
            (false, '"') if field.is_empty() => in_quotes = true,
            (false, ',') => fields.push(std::mem::take(&mut field)),
            (_, ch) => field.push(ch),
        }
    }
    if in_quotes {
        return None;
    }
    fields.push(field);
    Some(fields)
}

/// Parses contact CSV text; `path` only names the source in errors. Blank lines are skipped.
pub fn parse_csv(text: &str, path: &Path) -> Result<Vec<FrameContact>, TableError> {
    let text = crate::io::text::normalise(text);
    let mut lines = text.lines().enumerate();
    let header = lines.next().map_or("", |(_, l)| l).trim_end();
    let expected = CSV_HEADER.join(",");
    if header != expected {
        return Err(TableError::Header {
            path: path.to_path_buf(),
            expected,
            found: header.to_owned(),
        });
    }
    let mut frames = Vec::new();
    for (index, line) in lines {
        let line_no = index + 1;
        if line.trim().is_empty() {
            continue;
        }
        let fields = split_line(line.trim_end_matches('\r')).ok_or(TableError::Quote {
            path: path.to_path_buf(),
            line: line_no,
        })?;
        if fields.len() != CSV_HEADER.len() {
            return Err(TableError::Columns {
                path: path.to_path_buf(),
                line: line_no,
                found: fields.len(),
                expected: CSV_HEADER.len(),
            });
        }
        let mut numbers = [0.0; 17];
        for (k, number) in numbers.iter_mut().enumerate() {
            let text = fields[k + 1].trim();
            *number = text
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| TableError::Field {
                    path: path.to_path_buf(),
                    line: line_no,
                    column: CSV_HEADER[k + 1],
                    value: text.to_owned(),
                })?;
        }
        let compartment = |base: usize| {
            let mm = |k: usize| numbers[base + k] / MM_PER_M;
            let min_distance_m = mm(6);
            CompartmentContact {
                tibia_m: [mm(0), mm(1), mm(2)],
                femur_m: [mm(3), mm(4), mm(5)],
                min_distance_m,
                penetration: min_distance_m < 0.0,
                area_m2: numbers[base + 7] / MM2_PER_M2,
                vertices: 0,
            }
        };
        frames.push(FrameContact {
            label: fields[0].clone(),
            flexion_deg: numbers[0],
            medial: compartment(1),
            lateral: compartment(9),
        });
    }
    Ok(frames)
}

/// One compartment's figures over a run (the `genu contact --json` object).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CompartmentSummary {
    /// Smallest minimum distance over the frames (mm, signed).
    pub min_distance_mm_min: f64,
    /// Largest minimum distance over the frames (mm, signed).
    pub min_distance_mm_max: f64,
    /// Smallest tibial z of the contact point (mm).
    pub z_mm_min: f64,
    /// Largest tibial z of the contact point (mm).
    pub z_mm_max: f64,
    /// Range (max − min) of the tibial x (anterior) of the contact point (mm).
    pub ap_excursion_mm: f64,
    /// Number of frames summarised.
    pub frames: usize,
}

/// Both compartments' summaries; serialises as `{ "medial": {...}, "lateral": {...} }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ContactSummary {
    /// Medial compartment.
    pub medial: CompartmentSummary,
    /// Lateral compartment.
    pub lateral: CompartmentSummary,
}

/// Summarises a run; `None` without frames.
pub fn summarise(frames: &[FrameContact]) -> Option<ContactSummary> {
    if frames.is_empty() {
        return None;
    }
    let one = |c: Compartment| {
        let range = |f: &dyn Fn(&CompartmentContact) -> f64| {
            frames
                .iter()
                .map(|fr| f(fr.compartment(c)))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(v), hi.max(v))
                })
        };
        let (d_lo, d_hi) = range(&|k| k.min_distance_m);
        let (z_lo, z_hi) = range(&|k| k.tibia_m[2]);
        let (x_lo, x_hi) = range(&|k| k.tibia_m[0]);
        CompartmentSummary {
            min_distance_mm_min: d_lo * MM_PER_M,
            min_distance_mm_max: d_hi * MM_PER_M,
            z_mm_min: z_lo * MM_PER_M,
            z_mm_max: z_hi * MM_PER_M,
            ap_excursion_mm: (x_hi - x_lo) * MM_PER_M,
            frames: frames.len(),
        }
    };
    Some(ContactSummary {
        medial: one(Compartment::Medial),
        lateral: one(Compartment::Lateral),
    })
}
