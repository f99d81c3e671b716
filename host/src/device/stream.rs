//! Sample streams: the per-sample inputs of the device estimator (knee flexion and the knee load
//! in the tibia frame) as a CSV file, read for `genu bench-qp` and the firmware loop tests.
//!
//! # Format
//! ```text
//! time_s,flexion_rad,force_x_n,force_y_n,force_z_n,moment_x_nm,moment_y_nm,moment_z_nm
//! 0.000,0.0873,12.5,-702.1,-3.2,-18.4,1.1,-6.0
//! ```
//! - Exactly these columns in this order ([`COLUMNS`]); `#` lines and blank lines are skipped.
//! - Conventions of [`genu_core::reduced`]: flexion positive, the force exerted on the shank by
//!   the thigh side and its moment about the tibia-frame origin, tibia frame (X anterior,
//!   Y proximal, Z lateral).
//! - `time_s` must be finite and non-decreasing. The load fields are read as written, NaN and
//!   `inf` included: judging them is the estimator's job (robustness streams carry such values).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use genu_core::estimator::Sample;
use nalgebra::Vector3;

use crate::msk::forces::KneeInverseDynamics;

/// The header, in order.
pub const COLUMNS: [&str; 8] = [
    "time_s",
    "flexion_rad",
    "force_x_n",
    "force_y_n",
    "force_z_n",
    "moment_x_nm",
    "moment_y_nm",
    "moment_z_nm",
];

/// One row: when, and the estimator's input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamSample {
    /// Time of the sample (s).
    pub time_s: f64,
    /// The estimator input.
    pub sample: Sample,
}

/// Why a stream file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum StreamError {
    /// The file cannot be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The first non-comment line is not the expected header.
    #[error("{}: line {line}: header must be `{}`, found `{found}`", path.display(), COLUMNS.join(","))]
    Header {
        /// The file.
        path: PathBuf,
        /// Line number (1-based).
        line: usize,
        /// The line found.
        found: String,
    },
    /// A row has the wrong number of fields.
    #[error("{}: line {line}: {found} fields, expected {}", path.display(), COLUMNS.len())]
    FieldCount {
        /// The file.
        path: PathBuf,
        /// Line number (1-based).
        line: usize,
        /// Fields found.
        found: usize,
    },
    /// A field is not a number.
    #[error("{}: line {line}: {column} = `{text}` is not a number", path.display())]
    Number {
        /// The file.
        path: PathBuf,
        /// Line number (1-based).
        line: usize,
        /// Column name.
        column: &'static str,
        /// The text found.
        text: String,
    },
    /// `time_s` is not finite or goes backwards.
    #[error("{}: line {line}: time_s = {time_s} is not finite or goes backwards", path.display())]
    Time {
        /// The file.
        path: PathBuf,
        /// Line number (1-based).
        line: usize,
        /// The time found.
        time_s: f64,
    },
    /// No header, or no rows.
    #[error("{}: no samples", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
}

/// Parses stream CSV text; `path` names the source in errors.
pub fn parse(text: &str, path: &Path) -> Result<Vec<StreamSample>, StreamError> {
    let mut rows = Vec::new();
    let mut header_seen = false;
    let mut last_time = f64::NEG_INFINITY;
    for (line, raw) in crate::io::text::text_lines(text.as_bytes()) {
        let raw = raw.unwrap_or_default();
        let trimmed = raw.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            continue;
        }
        if !header_seen {
            let names: Vec<&str> = trimmed.split(',').map(str::trim).collect();
            if names != COLUMNS {
                return Err(StreamError::Header {
                    path: path.to_path_buf(),
                    line,
                    found: trimmed.to_owned(),
                });
            }
            header_seen = true;
            continue;
        }
        let fields: Vec<&str> = trimmed.split(',').map(str::trim).collect();
        if fields.len() != COLUMNS.len() {
            return Err(StreamError::FieldCount {
                path: path.to_path_buf(),
                line,
                found: fields.len(),
            });
        }
        let mut values = [0.0f64; 8];
        for ((value, text), column) in values.iter_mut().zip(&fields).zip(COLUMNS) {
            *value = text.parse().map_err(|_| StreamError::Number {
                path: path.to_path_buf(),
                line,
                column,
                text: (*text).to_owned(),
            })?;
        }
        let time_s = values[0];
        if !time_s.is_finite() || time_s < last_time {
            return Err(StreamError::Time {
                path: path.to_path_buf(),
                line,
                time_s,
            });
        }
        last_time = time_s;
        let f = |i: usize| values[i] as f32;
        rows.push(StreamSample {
            time_s,
            sample: Sample {
                flexion_rad: f(1),
                force_n: [f(2), f(3), f(4)],
                moment_nm: [f(5), f(6), f(7)],
            },
        });
    }
    if rows.is_empty() {
        return Err(StreamError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok(rows)
}

/// Reads a stream CSV file.
pub fn read(path: &Path) -> Result<Vec<StreamSample>, StreamError> {
    let text = crate::io::text::read_text(path).map_err(|source| StreamError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&text, path)
}

/// `n` samples of the firmware loop's synthetic gait signal ([`genu_firmware_sim::gait`], not
/// recorded data) at `rate_hz`, for a subject of `body_weight_n`, timed from 0 s: the stream the
/// demo, the benchmarks and the tests run when no recording is given.
pub fn synthetic_gait(n: u32, rate_hz: u32, body_weight_n: f32) -> Vec<StreamSample> {
    let rate = rate_hz as f32;
    (0..n)
        .map(|i| StreamSample {
            time_s: f64::from(i) / f64::from(rate_hz),
            sample: genu_firmware_sim::gait::sample(i, rate, body_weight_n),
        })
        .collect()
}

/// The estimator's input stream of a trial's inverse dynamics: every frame, or the stance
/// frames only. Each row is the frame's time, its knee flexion and the knee load of the thigh on
/// the shank in the tibia frame with the moment made internal (`−M_ext`; the conventions of
/// [`crate::msk::forces::inverse_dynamics`]), in `f32` as the device reads it.
pub fn from_inverse_dynamics(
    dynamics: &KneeInverseDynamics,
    stance_only: bool,
) -> Vec<StreamSample> {
    let f32s = |v: Vector3<f64>| [v.x as f32, v.y as f32, v.z as f32];
    dynamics
        .frames
        .iter()
        .filter(|f| !stance_only || f.in_stance)
        .map(|f| StreamSample {
            time_s: f.time_s,
            sample: Sample {
                flexion_rad: f.flexion_rad as f32,
                force_n: f32s(f.loads.force_tibia_n),
                moment_nm: f32s(-f.loads.external_moment_tibia_nm),
            },
        })
        .collect()
}

/// The CSV text of `rows`, with `comment` lines (each prefixed `# `) before the header. `f32`
/// values are written in their shortest round-trip form, so reading gives the same bits.
pub fn to_csv(rows: &[StreamSample], comment: &[&str]) -> String {
    let mut out = String::new();
    for line in comment {
        let _ = writeln!(out, "# {line}");
    }
    out.push_str(&COLUMNS.join(","));
    out.push('\n');
    for r in rows {
        let s = &r.sample;
        let _ = write!(out, "{},{}", r.time_s, s.flexion_rad);
        for v in s.force_n.iter().chain(&s.moment_nm) {
            let _ = write!(out, ",{v}");
        }
        out.push('\n');
    }
    out
}

/// Writes `rows` to `path` (see [`to_csv`]).
pub fn write(path: &Path, rows: &[StreamSample], comment: &[&str]) -> Result<(), StreamError> {
    std::fs::write(path, to_csv(rows, comment)).map_err(|source| StreamError::Io {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::float_cmp)]
    use super::*;

    fn row(t: f64, flexion: f32) -> StreamSample {
        StreamSample {
            time_s: t,
            sample: Sample {
                flexion_rad: flexion,
                force_n: [1.5, -700.25, 0.1],
                moment_nm: [-20.0, 0.3, f32::NAN],
            },
        }
    }

    #[test]
    fn round_trip_keeps_every_bit() {
        let rows = vec![row(0.0, 0.1), row(0.01, 1.0e-7), row(0.02, -0.3)];
        let text = to_csv(&rows, &["made by a test"]);
        assert!(text.starts_with("# made by a test\ntime_s,flexion_rad,"));
        let back = parse(&text, Path::new("s.csv")).unwrap();
        assert_eq!(back.len(), 3);
        for (a, b) in rows.iter().zip(&back) {
            assert_eq!(a.time_s, b.time_s);
            let bits = |s: &Sample| {
                let mut v = vec![s.flexion_rad.to_bits()];
                v.extend(s.force_n.iter().chain(&s.moment_nm).map(|x| x.to_bits()));
                v
            };
            assert_eq!(bits(&a.sample), bits(&b.sample));
        }
    }

    #[test]
    fn bad_files_name_the_line_and_field() {
        let p = Path::new("bad.csv");
        let header = COLUMNS.join(",");
        let e = parse("time,flexion\n", p).unwrap_err().to_string();
        assert!(e.starts_with("bad.csv: line 1: header must be"), "{e}");
        let e = parse(&format!("{header}\n0,1,2\n"), p)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "bad.csv: line 2: 3 fields, expected 8");
        let e = parse(&format!("{header}\n0,0.1,1,x,3,4,5,6\n"), p)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "bad.csv: line 2: force_y_n = `x` is not a number");
        let e = parse(
            &format!("{header}\n1,0,0,0,0,0,0,0\n# c\n0.5,0,0,0,0,0,0,0\n"),
            p,
        )
        .unwrap_err()
        .to_string();
        assert_eq!(
            e,
            "bad.csv: line 4: time_s = 0.5 is not finite or goes backwards"
        );
        let e = parse(&format!("# only a header\n{header}\n"), p)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "bad.csv: no samples");
        let e = read(Path::new("/nonexistent/s.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("/nonexistent/s.csv: "), "{e}");
    }
}
