//! genu's pose CSV: one posture per line as a 4×4 matrix.
//!
//! # The format
//! ```text
//! # source: …; made by: …              <- `#` comment lines (anywhere; blank lines too)
//! # to_genu: 1,0,0,0,0,1,0,0,…          <- optional: PoseSequence::to_genu as 16 numbers, row-major
//! label,time,flexion_deg,m00,m01,m02,m03,m10,m11,m12,m13,m20,m21,m22,m23,m30,m31,m32,m33
//! squat30,1.9,30,0.866…,…
//! ```
//! - The header is `label`, then optionally `time`, then optionally `flexion_deg` (in this order),
//!   then the sixteen `mRC` of the homogeneous matrix of `femur_to_tibia`, row `R`, column `C`,
//!   row-major: `m00 m01 m02` is the first row of the rotation, `m03 m13 m23` the translation
//!   (**metres**), `m30 m31 m32 m33` must be `0 0 0 1` (±1e-9).
//! - The rotation must be orthonormal within [`ORTHONORMAL_TOLERANCE`] with `det > 0`.
//! - `label`: any text without commas, quotes or surrounding spaces, not starting with `#`.
//! - `time` defaults to the 0-based posture number; `flexion_deg` (genu's convention, deg) to
//!   the flexion of the matrix after `to_genu`: [`super::flexion_deg`] of
//!   `to_genu · femur_to_tibia · to_genu⁻¹`. A given
//!   `flexion_deg` is kept as written: it may be a nominal posture angle.
//! - Fields are separated by `,` and trimmed; `\r\n` is accepted. Numbers are Rust/IEEE decimal
//!   text; NaN or infinities are errors.
//!
//! The writer emits every column with Rust's shortest round-trip number formatting, so labels,
//! times, flexions and translations read back bit for bit, and the rotation up to the one rounding
//! of the matrix ↔ quaternion conversion (≤ 1e-15).

use std::fmt::Write as _;
use std::path::Path;

use crate::io::text::text_lines;
use nalgebra::{Isometry3, Matrix3, Matrix4, Vector3};

use super::{ORTHONORMAL_TOLERANCE, PoseError, PoseFormat, PoseFrame, PoseSequence};

/// The sixteen matrix column names, row-major.
pub const MATRIX_COLUMNS: [&str; 16] = [
    "m00", "m01", "m02", "m03", "m10", "m11", "m12", "m13", "m20", "m21", "m22", "m23", "m30",
    "m31", "m32", "m33",
];

/// Tolerance on the bottom row `0 0 0 1`.
pub const BOTTOM_ROW_TOLERANCE: f64 = 1e-9;

/// The comment directive that carries [`PoseSequence::to_genu`].
const TO_GENU: &str = "to_genu:";

/// Whether the first line that is not blank nor a `#` comment starts with `label,`.
pub(crate) fn looks_like_pose_csv(bytes: &[u8]) -> bool {
    text_lines(bytes)
        .map(|(_, l)| l.unwrap_or_default().trim())
        .find(|l| !l.is_empty() && !l.starts_with('#'))
        .is_some_and(|l| {
            l.get(..6)
                .is_some_and(|head| head.eq_ignore_ascii_case("label,"))
        })
}

/// Reads a pose CSV.
pub fn read_pose_csv(path: &Path) -> Result<PoseSequence, PoseError> {
    let bytes = std::fs::read(path).map_err(|source| PoseError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_pose_csv(&bytes, path)
}

/// Which optional columns a header has.
struct Header {
    time: bool,
    flexion: bool,
}

impl Header {
    fn parse(fields: &[&str]) -> Result<Self, String> {
        let expected = |time: bool, flexion: bool| {
            let mut names = vec!["label"];
            if time {
                names.push("time");
            }
            if flexion {
                names.push("flexion_deg");
            }
            names.extend(MATRIX_COLUMNS);
            names
        };
        for (time, flexion) in [(true, true), (true, false), (false, true), (false, false)] {
            if fields == expected(time, flexion).as_slice() {
                return Ok(Self { time, flexion });
            }
        }
        Err(format!(
            "header must be `label,[time,][flexion_deg,]m00,…,m33`, found `{}`",
            fields.join(",")
        ))
    }
}

/// Parses pose CSV bytes; `path` names the source in errors.
pub fn parse_pose_csv(bytes: &[u8], path: &Path) -> Result<PoseSequence, PoseError> {
    let csv_error = |line: usize, message: String| PoseError::Csv {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut header: Option<Header> = None;
    let mut to_genu = Isometry3::identity();
    let mut frames = Vec::new();
    for (n, raw) in text_lines(bytes) {
        let raw = raw.ok_or_else(|| csv_error(n, "not valid UTF-8 text".into()))?;
        let line = raw.trim();
        if line.is_empty() {
            continue;
        }
        if let Some(comment) = line.strip_prefix('#') {
            if let Some(numbers) = comment.trim().strip_prefix(TO_GENU) {
                let m = parse_matrix(numbers.split(',').map(str::trim), n, "to_genu", path)?;
                to_genu = isometry_from(&m, path, &format!("line {n} (to_genu)"))?;
            }
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let Some(h) = &header else {
            header = Some(Header::parse(&fields).map_err(|m| csv_error(n, m))?);
            continue;
        };
        let expected = 1 + usize::from(h.time) + usize::from(h.flexion) + 16;
        if fields.len() != expected {
            return Err(csv_error(
                n,
                format!(
                    "{} fields, expected {expected} (one per header column)",
                    fields.len()
                ),
            ));
        }
        let label = fields[0].to_string();
        check_label(&label).map_err(|m| csv_error(n, m))?;
        let mut k = 1;
        let mut scalar = |name: &str| -> Result<f64, PoseError> {
            let v = number(fields[k], n, name, path)?;
            k += 1;
            Ok(v)
        };
        let time = if h.time { Some(scalar("time")?) } else { None };
        let flexion = if h.flexion {
            Some(scalar("flexion_deg")?)
        } else {
            None
        };
        let start = fields.len() - 16;
        let m = parse_matrix(fields[start..].iter().copied(), n, "", path)?;
        let femur_to_tibia = isometry_from(&m, path, &format!("line {n}"))?;
        frames.push(PoseFrame {
            label,
            time: time.unwrap_or(frames.len() as f64),
            femur_to_tibia,
            flexion_deg: flexion
                .unwrap_or_else(|| super::genu_flexion_deg(&femur_to_tibia, &to_genu)),
        });
    }
    if header.is_none() {
        return Err(PoseError::UnknownFormat {
            path: path.to_path_buf(),
            reason: "no `label,…` header line".into(),
        });
    }
    if frames.is_empty() {
        return Err(PoseError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok(PoseSequence {
        source: path.to_path_buf(),
        format: PoseFormat::Csv,
        to_genu,
        frames,
    })
}

/// A finite number from a field.
fn number(field: &str, line: usize, column: &str, path: &Path) -> Result<f64, PoseError> {
    let v: f64 = field.parse().map_err(|_| PoseError::Csv {
        path: path.to_path_buf(),
        line,
        message: format!("column `{column}`: `{field}` is not a number"),
    })?;
    if !v.is_finite() {
        return Err(PoseError::NonFinite {
            path: path.to_path_buf(),
            row: format!("line {line}"),
            column: column.to_string(),
            value: v,
        });
    }
    Ok(v)
}

/// Sixteen row-major numbers into a matrix; `what` prefixes column names in errors.
fn parse_matrix<'a>(
    fields: impl Iterator<Item = &'a str>,
    line: usize,
    what: &str,
    path: &Path,
) -> Result<Matrix4<f64>, PoseError> {
    let fields: Vec<&str> = fields.collect();
    if fields.len() != 16 {
        return Err(PoseError::Csv {
            path: path.to_path_buf(),
            line,
            message: format!("{what}: {} numbers, expected 16", fields.len()),
        });
    }
    let mut m = Matrix4::zeros();
    for (k, field) in fields.iter().enumerate() {
        let column = if what.is_empty() {
            MATRIX_COLUMNS[k].to_string()
        } else {
            format!("{what} {}", MATRIX_COLUMNS[k])
        };
        m[(k / 4, k % 4)] = number(field, line, &column, path)?;
    }
    Ok(m)
}

/// A rigid transform from a homogeneous matrix, checked: bottom row, orthonormal rotation.
fn isometry_from(m: &Matrix4<f64>, path: &Path, row: &str) -> Result<Isometry3<f64>, PoseError> {
    let bottom = [m[(3, 0)], m[(3, 1)], m[(3, 2)], m[(3, 3)] - 1.0];
    if let Some(k) = bottom.iter().position(|v| v.abs() > BOTTOM_ROW_TOLERANCE) {
        return Err(PoseError::Implausible {
            path: path.to_path_buf(),
            row: row.to_string(),
            column: MATRIX_COLUMNS[12 + k].to_string(),
            message: format!(
                "the bottom row must be 0 0 0 1 (±{BOTTOM_ROW_TOLERANCE:e}), found {} {} {} {}",
                m[(3, 0)],
                m[(3, 1)],
                m[(3, 2)],
                m[(3, 3)]
            ),
        });
    }
    let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
    let (deviation, determinant) = super::orthonormality(&r);
    if !(deviation <= ORTHONORMAL_TOLERANCE && determinant > 0.0) {
        return Err(PoseError::NonOrthonormal {
            path: path.to_path_buf(),
            row: row.to_string(),
            deviation,
            determinant,
        });
    }
    let t = Vector3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]);
    Ok(crate::io::osim::isometry(r, t))
}

/// Why a label cannot be written to (or was not read from) a CSV line, if it cannot.
fn check_label(label: &str) -> Result<(), String> {
    let bad = label.is_empty()
        || label.trim() != label
        || label.starts_with('#')
        || label.contains([',', '"', '\n', '\r']);
    if bad {
        Err(format!(
            "label `{label}` is empty, padded, starts with `#` or holds a comma, quote or line break"
        ))
    } else {
        Ok(())
    }
}

/// Appends `value` with shortest round-trip formatting.
fn push_number(out: &mut String, value: f64) {
    // Writing into a String cannot fail.
    let _ = write!(out, "{value}");
}

fn push_matrix(out: &mut String, m: &Matrix4<f64>) {
    for k in 0..16 {
        if k > 0 {
            out.push(',');
        }
        push_number(out, m[(k / 4, k % 4)]);
    }
}

/// The CSV text of a sequence (every column), after `comments` as `# ` lines. Errors (a label or
/// comment that cannot be written, a non-finite value) name `poses.source`.
pub fn pose_csv_text(poses: &PoseSequence, comments: &[&str]) -> Result<String, PoseError> {
    let error = |line: usize, message: String| PoseError::Csv {
        path: poses.source.clone(),
        line,
        message,
    };
    let mut out = String::new();
    let mut line = 0;
    for comment in comments {
        line += 1;
        if comment.contains(['\n', '\r']) {
            return Err(error(line, "a comment holds a line break".into()));
        }
        out.push_str("# ");
        out.push_str(comment);
        out.push('\n');
    }
    if poses.to_genu != Isometry3::identity() {
        line += 1;
        out.push_str("# ");
        out.push_str(TO_GENU);
        out.push(' ');
        push_matrix(&mut out, &poses.to_genu.to_homogeneous());
        out.push('\n');
    }
    line += 1;
    out.push_str("label,time,flexion_deg,");
    out.push_str(&MATRIX_COLUMNS.join(","));
    out.push('\n');
    for frame in &poses.frames {
        line += 1;
        check_label(&frame.label).map_err(|m| error(line, m))?;
        let m = frame.femur_to_tibia.to_homogeneous();
        if !(frame.time.is_finite()
            && frame.flexion_deg.is_finite()
            && m.iter().all(|v| v.is_finite()))
        {
            return Err(error(
                line,
                format!("posture `{}` has a non-finite value", frame.label),
            ));
        }
        out.push_str(&frame.label);
        out.push(',');
        push_number(&mut out, frame.time);
        out.push(',');
        push_number(&mut out, frame.flexion_deg);
        out.push(',');
        push_matrix(&mut out, &m);
        out.push('\n');
    }
    Ok(out)
}

/// Writes a sequence as a pose CSV at `path`, `comments` first (each as a `# ` line).
pub fn write_pose_csv(
    path: &Path,
    poses: &PoseSequence,
    comments: &[&str],
) -> Result<(), PoseError> {
    let text = pose_csv_text(poses, comments).map_err(|e| match e {
        PoseError::Csv { line, message, .. } => PoseError::Csv {
            path: path.to_path_buf(),
            line,
            message,
        },
        other => other,
    })?;
    std::fs::write(path, text).map_err(|source| PoseError::Io {
        path: path.to_path_buf(),
        source,
    })
}
