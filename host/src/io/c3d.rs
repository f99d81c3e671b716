//! C3D motion-capture files into a [`Trial`].
//!
//! # Tour
//! - [`read_c3d`] reads a file, [`parse_c3d`] its bytes; both give a [`Trial`] or a
//!   [`C3dError`] whose message starts with the file name and says what was wrong.
//! - The reader is genu's own and bounded (`raw`): the header, the parameter section and the
//!   data section, in the file's processor format (Intel, DEC or MIPS), with float or 16-bit
//!   integer storage (the header's scale ≤ 0 or > 0). The header, the parameters and the file's
//!   length are checked against each other before the data section is decoded, so a corrupt
//!   header is an error naming what disagrees, and nothing larger than the file is allocated.
//! - Ground reactions are computed by [`ForcePlate`] from the analog channels, in f64; its
//!   module docs give the plate conventions.
//!
//! # Conversions
//! - Lab frame: the file's own, not rotated (JW: Vicon, Z up, millimetres in the file).
//! - Time: frame `f` is at `(f − 1) / rate` (see [`crate::io::trial`]); event times are the file's
//!   EVENT:TIMES (minutes · 60 + seconds), which use the same origin.
//! - Marker coordinates: floats as stored, or integers × |scale| (f32); then POINT:UNITS. The
//!   header's rate and |scale| must equal POINT:RATE and |POINT:SCALE| when the file has them.
//! - Analog samples: `(word − ANALOG:OFFSET) · ANALOG:SCALE · ANALOG:GEN_SCALE` per channel
//!   (in f64), for the first ANALOG:USED channels; integer words and offsets are unsigned
//!   16-bit when ANALOG:FORMAT is `UNSIGNED`, else signed.
//! - Marker coordinates, plate corners and ORIGIN: POINT:UNITS (`mm`, `cm`, `m`) to metres. A
//!   marker sample is missing (`NaN`) when its residual word is negative, or when it is exactly
//!   (0, 0, 0), which some writers use for "not seen". So a virtual point placed at the lab
//!   origin (JW's `Oglobal`) reads as missing too.
//! - Plate channels: ANALOG:UNITS `N` and `N·mm`/`N·m` (spelt `Nmm`, `N.mm`, `Nm`, …) to N and
//!   N·m. Unknown units are taken as N and N·(POINT unit). Moments 1000 times too large for their
//!   unit (gait-pig.c3d labels N·mm `Nm`, which would put its centre of pressure about 100 m
//!   off the plate) are read as N·mm. Each such repair adds a line to [`Trial::warnings`].
//! - Force plates of TYPE 2, 3 and 4 are supported. A file with any other TYPE is rejected with
//!   [`C3dError::UnsupportedPlate`].

mod plates;
mod raw;

use crate::io::trial::{Analog, Event, ForcePlate, Markers, Subject, Trial};
use raw::{DataSection, Header, HeaderFault, Parameters};
use std::path::{Path, PathBuf};

/// Why a C3D file could not be read. The message starts with the file name.
#[derive(Debug, thiserror::Error)]
pub enum C3dError {
    /// The file could not be read from disk.
    #[error("{}: cannot read: {source}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The bytes are not a C3D file.
    #[error("{}: not a C3D file: {reason}", .path.display())]
    NotC3d {
        /// The file.
        path: PathBuf,
        /// What gave it away.
        reason: String,
    },
    /// The file ends before the data its header and parameters describe.
    #[error("{}: truncated: {reason}", .path.display())]
    Truncated {
        /// The file.
        path: PathBuf,
        /// What is missing.
        reason: String,
    },
    /// The header, parameters or data are inconsistent.
    #[error("{}: corrupt: {reason}", .path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is inconsistent.
        reason: String,
    },
    /// A parameter is missing or has a value genu cannot use.
    #[error("{}: parameter {group}:{name}: {reason}", .path.display())]
    Parameter {
        /// The file.
        path: PathBuf,
        /// Parameter group (e.g. `POINT`).
        group: String,
        /// Parameter name (e.g. `UNITS`).
        name: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A force plate of a TYPE genu does not read.
    #[error("{}: force plate {plate}: unsupported TYPE {plate_type} (genu reads TYPE 2, 3 and 4)", .path.display())]
    UnsupportedPlate {
        /// The file.
        path: PathBuf,
        /// 1-based plate number.
        plate: usize,
        /// Its TYPE.
        plate_type: i64,
    },
    /// A force plate's parameters are unusable.
    #[error("{}: force plate {plate}: {reason}", .path.display())]
    Plate {
        /// The file.
        path: PathBuf,
        /// 1-based plate number.
        plate: usize,
        /// What is wrong.
        reason: String,
    },
}

impl C3dError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            C3dError::Io { path, .. }
            | C3dError::NotC3d { path, .. }
            | C3dError::Truncated { path, .. }
            | C3dError::Corrupt { path, .. }
            | C3dError::Parameter { path, .. }
            | C3dError::UnsupportedPlate { path, .. }
            | C3dError::Plate { path, .. } => path,
        }
    }
}

/// Reads a C3D file (see the module docs for what is converted and how).
pub fn read_c3d(path: &Path) -> Result<Trial, C3dError> {
    let bytes = std::fs::read(path).map_err(|source| C3dError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_c3d(path, &bytes)
}

/// Parses the bytes of a C3D file; `source` names it in the [`Trial`] and in errors.
pub fn parse_c3d(source: &Path, bytes: &[u8]) -> Result<Trial, C3dError> {
    let path = source.to_path_buf();
    let header = raw::read_header(bytes).map_err(|fault| match fault {
        HeaderFault::NotC3d(reason) => C3dError::NotC3d {
            path: path.clone(),
            reason,
        },
        HeaderFault::Truncated(reason) => C3dError::Truncated {
            path: path.clone(),
            reason,
        },
        HeaderFault::Corrupt(reason) => C3dError::Corrupt {
            path: path.clone(),
            reason,
        },
    })?;
    let params = raw::read_parameters(bytes, &header);
    let frames = check_layout(&path, bytes, &header, &params)?;
    check_plate_types(&path, &params)?;
    check_point_parameters(&path, &header, &params)?;
    let channels = analog_channels(&path, &params)?;
    let data = raw::read_data(bytes, &header, frames, channels.count(), channels.unsigned)
        .ok_or_else(|| C3dError::Truncated {
            path: path.clone(),
            reason: format!("the file ends before the data section's {frames} frames"),
        })?;
    let parsed = Parsed {
        path: &path,
        bytes,
        header: &header,
        params: &params,
        data: &data,
        frames,
    };
    let mut warnings = Vec::new();
    let length_to_m = point_length_to_m(&parsed, &mut warnings)?;
    let markers = markers(&parsed, length_to_m, &mut warnings)?;
    let analog = analog(&parsed, &channels, &mut warnings);
    let plates = plates::plates(&path, &params, &analog, length_to_m, &mut warnings)?;
    let events = events(bytes, &header, &params);
    Ok(Trial {
        source: path,
        markers,
        analog,
        plates,
        events,
        first_frame: first_frame(&header, &params),
        warnings,
        subject: subject(&params),
    })
}

/// The subject from the SUBJECTS and PROCESSING groups (Vicon Nexus): names, label prefixes,
/// `PROCESSING:Bodymass` (kg) and `PROCESSING:Height` (mm). Parameter names are looked up
/// in upper case, as the reader stores them.
fn subject(params: &Parameters) -> Subject {
    let positive = |name: &str| {
        params
            .floats("PROCESSING", name)
            .and_then(|v| v.first().copied())
            .filter(|v| v.is_finite() && *v > 0.0)
    };
    let uses_prefixes = params.int("SUBJECTS", "USES_PREFIXES").unwrap_or(0) != 0;
    let label_prefixes = if uses_prefixes {
        params
            .string_list("SUBJECTS", "LABEL_PREFIXES")
            .into_iter()
            .filter(|p| !p.is_empty())
            .collect()
    } else {
        Vec::new()
    };
    Subject {
        names: params
            .string_list("SUBJECTS", "NAMES")
            .into_iter()
            .filter(|n| !n.is_empty())
            .collect(),
        label_prefixes,
        body_mass_kg: positive("BODYMASS"),
        height_m: positive("HEIGHT").map(|mm| mm / 1000.0),
    }
}

/// What the conversions read from: the file, its header and parameters, and its data section.
struct Parsed<'a> {
    path: &'a Path,
    bytes: &'a [u8],
    header: &'a Header,
    params: &'a Parameters,
    data: &'a DataSection,
    /// Point frames in the data section.
    frames: usize,
}

/// Checks the frame layout against the file and returns the number of frames to read.
fn check_layout(
    path: &Path,
    bytes: &[u8],
    header: &Header,
    params: &Parameters,
) -> Result<usize, C3dError> {
    let corrupt = |reason: String| C3dError::Corrupt {
        path: path.to_path_buf(),
        reason,
    };
    if header.last_frame < header.first_frame {
        return Err(corrupt(format!(
            "the header's frame range {}..{} is reversed",
            header.first_frame, header.last_frame
        )));
    }
    let span = header.last_frame - header.first_frame + 1;
    let used = params
        .int("ANALOG", "USED")
        .map_or(0, |used| usize::from(used as i16 as u16)); // a 16-bit unsigned count
    if used == 0 && header.analog_per_frame > 0 {
        return Err(corrupt(format!(
            "the header declares {} analog samples per frame, but ANALOG:USED is {}",
            header.analog_per_frame,
            if params.get("ANALOG", "USED").is_some() {
                "0"
            } else {
                "missing"
            }
        )));
    }
    {
        if used > 0 && header.analog_per_frame != used * header.analog_per_channel {
            return Err(corrupt(format!(
                "the header declares {} analog samples per frame, but ANALOG:USED ({used}) × {} \
                 samples per channel is {}",
                header.analog_per_frame,
                header.analog_per_channel,
                used * header.analog_per_channel
            )));
        }
    }
    // The frame count: POINT:FRAMES (else the header's frame range), then
    // TRIAL:ACTUAL_*_FIELD (32-bit, for files longer than 65535 frames), then POINT:LONG_FRAMES
    // if larger; 16-bit counts are unsigned, counts stored as floats are truncated.
    let count = |group: &str, name: &str| match params.get(group, name).map(|p| &p.value) {
        Some(raw::Value::Floats(v)) => v.first().map(|&f| f as usize),
        Some(_) => params
            .int(group, name)
            .map(|f| usize::from(f as i16 as u16)),
        None => None,
    };
    let mut frames = count("POINT", "FRAMES").unwrap_or(span);
    let field = |name: &str| {
        let v = params.ints("TRIAL", name)?;
        (v.len() == 2)
            .then(|| usize::from(v[0] as i16 as u16) + usize::from(v[1] as i16 as u16) * 65535)
    };
    if let (Some(start), Some(end)) = (field("ACTUAL_START_FIELD"), field("ACTUAL_END_FIELD")) {
        if end < start {
            return Err(corrupt(format!(
                "TRIAL:ACTUAL_END_FIELD ({end}) is before TRIAL:ACTUAL_START_FIELD ({start})"
            )));
        }
        frames = end - start + 1;
    }
    if let Some(long) = count("POINT", "LONG_FRAMES") {
        frames = frames.max(long);
    }
    let per_frame = header.bytes_per_frame();
    if per_frame == 0 && frames > 0 {
        return Err(corrupt(format!(
            "the header declares no points and no analog samples per frame, yet {frames} frames"
        )));
    }
    let available = bytes.len() - header.data_offset();
    let needed = frames.checked_mul(per_frame);
    if needed.is_none_or(|n| n > available) {
        return Err(C3dError::Truncated {
            path: path.to_path_buf(),
            reason: format!(
                "the data section holds {available} bytes ({} whole frames of {per_frame} bytes), \
                 but the parameters declare {frames} frames",
                available / per_frame.max(1)
            ),
        });
    }
    Ok(frames)
}

/// Rejects plate TYPEs genu does not read, naming the plate.
fn check_plate_types(path: &Path, params: &Parameters) -> Result<(), C3dError> {
    let used = params.int("FORCE_PLATFORM", "USED").unwrap_or(0).max(0) as usize;
    let types = params.ints("FORCE_PLATFORM", "TYPE").unwrap_or_default();
    for (k, &plate_type) in types.iter().take(used).enumerate() {
        let supported = u16::try_from(plate_type)
            .ok()
            .and_then(ForcePlate::channel_count_for_type);
        if supported.is_none() {
            return Err(C3dError::UnsupportedPlate {
                path: path.to_path_buf(),
                plate: k + 1,
                plate_type,
            });
        }
    }
    Ok(())
}

/// The header's rate and |scale| against POINT:RATE and |POINT:SCALE|, when the file has
/// points and those parameters: a disagreement means one of them is corrupt.
#[expect(
    clippy::float_cmp,
    reason = "the same f32 written twice by the file's writer: any difference is corruption"
)]
fn check_point_parameters(
    path: &Path,
    header: &Header,
    params: &Parameters,
) -> Result<(), C3dError> {
    if header.point_count == 0 {
        return Ok(());
    }
    let first = |name: &str| {
        params
            .floats("POINT", name)
            .and_then(|v| v.first().copied())
    };
    let parameter = |name: &str, reason: String| C3dError::Parameter {
        path: path.to_path_buf(),
        group: "POINT".into(),
        name: name.into(),
        reason,
    };
    if let Some(rate) = first("RATE")
        && rate != f64::from(header.rate_hz)
    {
        return Err(parameter(
            "RATE",
            format!("{rate} Hz, but the header says {} Hz", header.rate_hz),
        ));
    }
    if let Some(scale) = first("SCALE")
        && scale.abs() != f64::from(header.scale.abs())
    {
        return Err(parameter(
            "SCALE",
            format!("{scale}, but the header says {}", header.scale),
        ));
    }
    Ok(())
}

/// The analog channels' parameters: per channel, the offset and the scale with GEN_SCALE.
#[derive(Debug)]
struct AnalogChannels {
    /// ANALOG:OFFSET per channel (unsigned words when `unsigned`).
    offsets: Vec<f64>,
    /// ANALOG:SCALE · ANALOG:GEN_SCALE per channel.
    scales: Vec<f64>,
    /// ANALOG:FORMAT is `UNSIGNED`.
    unsigned: bool,
    /// ANALOG:RATE (0 without channels).
    rate_hz: f64,
}

impl AnalogChannels {
    fn count(&self) -> usize {
        self.scales.len()
    }
}

/// The first ANALOG:USED channels' OFFSET, SCALE, GEN_SCALE and RATE, each required when there
/// are channels (the C3D format's rule), with at least one entry per channel.
fn analog_channels(path: &Path, params: &Parameters) -> Result<AnalogChannels, C3dError> {
    let used = params
        .int("ANALOG", "USED")
        .map_or(0, |used| usize::from(used as i16 as u16));
    let unsigned = params
        .string("ANALOG", "FORMAT")
        .is_some_and(|f| f.eq_ignore_ascii_case("UNSIGNED"));
    if used == 0 {
        return Ok(AnalogChannels {
            offsets: Vec::new(),
            scales: Vec::new(),
            unsigned,
            rate_hz: 0.0,
        });
    }
    let parameter = |name: &str, reason: String| C3dError::Parameter {
        path: path.to_path_buf(),
        group: "ANALOG".into(),
        name: name.into(),
        reason,
    };
    let per_channel = |name: &str, values: Option<Vec<f64>>| {
        let values = values.ok_or_else(|| parameter(name, "missing".into()))?;
        if values.len() < used {
            return Err(parameter(
                name,
                format!(
                    "has {} entries, fewer than ANALOG:USED ({used})",
                    values.len()
                ),
            ));
        }
        Ok(values[..used].to_vec())
    };
    let single = |name: &str| {
        params
            .floats("ANALOG", name)
            .and_then(|v| v.first().copied())
            .ok_or_else(|| parameter(name, "missing".into()))
    };
    let offsets = params.ints("ANALOG", "OFFSET").map(|v| {
        v.iter()
            .map(|&o| {
                if unsigned {
                    f64::from(o as i16 as u16)
                } else {
                    f64::from(o as i16)
                }
            })
            .collect()
    });
    let offsets = per_channel("OFFSET", offsets)?;
    let gen_scale = single("GEN_SCALE")?;
    let scales = per_channel("SCALE", params.floats("ANALOG", "SCALE"))?
        .into_iter()
        .map(|s| s * gen_scale)
        .collect();
    Ok(AnalogChannels {
        offsets,
        scales,
        unsigned,
        rate_hz: single("RATE")?,
    })
}

/// Metres per POINT:UNITS unit (mm when the file does not say).
fn point_length_to_m(parsed: &Parsed<'_>, warnings: &mut Vec<String>) -> Result<f64, C3dError> {
    let Parsed {
        path,
        header,
        params,
        ..
    } = *parsed;
    let units = params.string("POINT", "UNITS").unwrap_or_default();
    match units.to_ascii_lowercase().as_str() {
        "mm" => Ok(1e-3),
        "cm" => Ok(1e-2),
        "m" => Ok(1.0),
        "" => {
            let plates = params.int("FORCE_PLATFORM", "USED").unwrap_or(0);
            if header.point_count > 0 || plates > 0 {
                warnings
                    .push("POINT:UNITS is missing or empty; lengths taken as millimetres".into());
            }
            Ok(1e-3)
        }
        _ => Err(C3dError::Parameter {
            path: path.to_path_buf(),
            group: "POINT".into(),
            name: "UNITS".into(),
            reason: format!("unknown length unit {units:?} (genu reads mm, cm and m)"),
        }),
    }
}

/// `count` labels from `list`, numbering the ones the file does not name.
fn labels(
    mut list: Vec<String>,
    count: usize,
    what: &str,
    warnings: &mut Vec<String>,
) -> Vec<String> {
    if list.len() < count {
        warnings.push(format!(
            "{what}:LABELS names {} of {count} entries; the others are called {what}<n>",
            list.len()
        ));
        let named = list.len();
        list.extend((named..count).map(|i| format!("{what}{}", i + 1)));
    }
    list.truncate(count);
    list
}

fn markers(
    parsed: &Parsed<'_>,
    length_to_m: f64,
    warnings: &mut Vec<String>,
) -> Result<Markers, C3dError> {
    let Parsed {
        path,
        bytes,
        header,
        params,
        data,
        frames,
    } = *parsed;
    let invalid = raw::invalid_points(bytes, header, frames);
    let count = header.point_count;
    let rate_hz = f64::from(header.rate_hz);
    if !(rate_hz > 0.0 && rate_hz.is_finite()) {
        return Err(C3dError::Corrupt {
            path: path.to_path_buf(),
            reason: format!("the header's point rate is {rate_hz} Hz"),
        });
    }
    let mut positions_m = Vec::with_capacity(frames * count);
    for (k, point) in data.points.iter().enumerate() {
        let xyz = point.map(f64::from);
        let missing = invalid.get(k).copied().unwrap_or(true)
            || xyz.iter().all(|&c| c == 0.0)
            || xyz.iter().any(|c| !c.is_finite());
        positions_m.push(if missing {
            [f64::NAN; 3]
        } else {
            xyz.map(|c| c * length_to_m)
        });
    }
    Ok(Markers {
        labels: labels(
            params.string_list("POINT", "LABELS"),
            count,
            "POINT",
            warnings,
        ),
        rate_hz,
        frame_count: frames,
        positions_m,
    })
}

/// The analog channels in the file's units: `(word − offset) · scale · gen_scale`.
fn analog(parsed: &Parsed<'_>, channels: &AnalogChannels, warnings: &mut Vec<String>) -> Analog {
    let Parsed {
        header,
        params,
        data,
        ..
    } = *parsed;
    let samples: Vec<Vec<f64>> = data
        .analog
        .iter()
        .zip(channels.offsets.iter().zip(&channels.scales))
        .map(|(words, (&offset, &scale))| {
            words
                .iter()
                .map(|&w| (f64::from(w) - offset) * scale)
                .collect()
        })
        .collect();
    let count = samples.len();
    let per_frame = header.analog_per_channel;
    let rate_hz = channels.rate_hz;
    let point_rate = f64::from(header.rate_hz);
    if count > 0 && (rate_hz - point_rate * per_frame as f64).abs() > 1e-3 * rate_hz {
        warnings.push(format!(
            "ANALOG:RATE is {rate_hz} Hz, but {per_frame} samples per {point_rate} Hz frame make {} Hz",
            point_rate * per_frame as f64
        ));
    }
    let mut units = params.string_list("ANALOG", "UNITS");
    units.resize(count, String::new());
    Analog {
        labels: labels(
            params.string_list("ANALOG", "LABELS"),
            count,
            "ANALOG",
            warnings,
        ),
        units,
        rate_hz,
        samples_per_frame: per_frame,
        samples,
    }
}

/// Events from the EVENT group (TIMES are (minutes, seconds) pairs), else from the header,
/// sorted by time.
fn events(bytes: &[u8], header: &Header, params: &Parameters) -> Vec<Event> {
    let used = params.int("EVENT", "USED").unwrap_or(0).max(0) as usize;
    let mut events: Vec<Event> = if used > 0 {
        let times = params.floats("EVENT", "TIMES").unwrap_or_default();
        let labels = params.string_list("EVENT", "LABELS");
        let contexts = params.string_list("EVENT", "CONTEXTS");
        (0..used)
            .filter_map(|i| {
                let (minutes, seconds) = (times.get(2 * i)?, times.get(2 * i + 1)?);
                Some(Event {
                    label: labels.get(i).cloned().unwrap_or_default(),
                    context: contexts.get(i).cloned().unwrap_or_default(),
                    time_s: 60.0 * minutes + seconds,
                })
            })
            .collect()
    } else {
        raw::header_events(bytes, header)
            .into_iter()
            .map(|(label, time_s)| Event {
                label,
                context: String::new(),
                time_s,
            })
            .collect()
    };
    events.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    events
}

/// File number of the first frame: TRIAL:ACTUAL_START_FIELD (32-bit) if present, else the header.
fn first_frame(header: &Header, params: &Parameters) -> usize {
    match params.ints("TRIAL", "ACTUAL_START_FIELD").as_deref() {
        Some(&[lo, hi]) => {
            let frame = usize::from(lo as i16 as u16) + (usize::from(hi as i16 as u16) << 16);
            if frame > 0 { frame } else { header.first_frame }
        }
        _ => header.first_frame,
    }
}

#[cfg(test)]
mod tests {
    // Exact float comparisons below check that values were left untouched.
    #![allow(clippy::float_cmp)]
    use super::*;
    use crate::data_or_skip;

    const JW: &str = "gc4-jw/jw_ngait_og3.c3d";
    /// JW's body weight (66.7 kg, data README).
    const JW_WEIGHT_N: f64 = 66.7 * 9.81;

    /// Issue 18 item 10: a flipped FORCE_PLATFORM:USED that leaves no plates is said, not a
    /// silent trial without ground reactions.
    #[test]
    fn zero_plates_used_against_a_group_that_describes_plates_is_a_warning() {
        let path = data_or_skip!(JW);
        let mut bytes = std::fs::read(&path).unwrap();
        let header = raw::read_header(&bytes).unwrap();
        let params = raw::read_parameters(&bytes, &header);
        let used = params.get("FORCE_PLATFORM", "USED").unwrap().offset;
        bytes[used] = 0;
        bytes[used + 1] = 0;
        let trial = parse_c3d(Path::new("flipped.c3d"), &bytes).unwrap();
        assert!(trial.plates.is_empty());
        assert!(
            trial.warnings.iter().any(
                |w| w.contains("FORCE_PLATFORM:USED is 0") && w.contains("describe 3 plate(s)")
            ),
            "{:?}",
            trial.warnings
        );
    }

    fn copy_to(dir: &tempfile::TempDir, name: &str, bytes: &[u8]) -> PathBuf {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        path
    }

    /// Byte offset of the fourth word (residual) of `marker` in `frame` of a float file.
    fn point_word(header: &Header, frame: usize, marker: usize, word: usize) -> usize {
        header.data_offset() + frame * header.bytes_per_frame() + marker * 16 + 4 * word
    }

    #[test]
    fn jw_counts_rates_and_time_span_match_the_readme() {
        let path = data_or_skip!(JW);
        let t = read_c3d(&path).unwrap();
        assert_eq!(t.source, path);
        assert_eq!(t.markers.marker_count(), 56);
        for label in [
            "RAsis", "LAsis", "RPsis", "LPsis", "Sacral", "RPatella", "RHeel", "RToe", "LToe",
        ] {
            assert!(t.markers.index_of(label).is_some(), "{label} missing");
        }
        assert!((t.rate_hz() - 120.0).abs() < 1e-9);
        assert!((t.analog.rate_hz - 1200.0).abs() < 1e-9);
        assert_eq!(t.analog.samples_per_frame, 10);
        assert_eq!(t.analog.channel_count(), 36);
        assert_eq!(t.analog.sample_count(), 2910);
        assert_eq!(&t.analog.labels[6..9], ["Fx2", "Fy2", "Fz2"]);
        assert_eq!(&t.analog.units[8..10], ["N", "Nmm"]);
        assert_eq!(t.plates.len(), 3);
        assert!(t.plates.iter().all(|p| p.plate_type == 2));
        assert!(t.events.is_empty(), "the README says JW has no EVENT data");
        assert!(t.warnings.is_empty(), "{:?}", t.warnings);
        // Point frames 218 to 508: t = 1.807–4.223 s per the README, within half a frame.
        assert_eq!(t.first_frame, 218);
        assert_eq!(t.frame_count(), 508 - 218 + 1);
        let half_frame_s = 0.5 / t.rate_hz();
        assert!(
            (t.start_time_s() - 1.807).abs() < half_frame_s,
            "{}",
            t.start_time_s()
        );
        assert!(
            (t.end_time_s() - 4.223).abs() < half_frame_s,
            "{}",
            t.end_time_s()
        );
        assert!((t.duration_s() - 290.0 / 120.0).abs() < 1e-9);
    }

    #[test]
    fn jw_plate_corners_match_the_readme_geometry() {
        let path = data_or_skip!(JW);
        let t = read_c3d(&path).unwrap();
        // README: x and y ranges (mm) of plates 1..3, surface at z = −6 mm.
        let expected = [
            [-600.0, 0.0, -250.0, 650.0],
            [0.0, 600.0, 0.0, 400.0],
            [-1200.0, -600.0, 0.0, 400.0],
        ];
        for (plate, [x0, x1, y0, y1]) in t.plates.iter().zip(expected) {
            let xs = plate.corners_m.map(|c| c[0] * 1e3);
            let ys = plate.corners_m.map(|c| c[1] * 1e3);
            let min = |v: [f64; 4]| v.iter().copied().fold(f64::INFINITY, f64::min);
            let max = |v: [f64; 4]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            for (got, want) in [(min(xs), x0), (max(xs), x1), (min(ys), y0), (max(ys), y1)] {
                assert!((got - want).abs() < 0.01, "{got} vs {want} mm");
            }
            assert!(
                plate
                    .corners_m
                    .iter()
                    .all(|c| (c[2] * 1e3 + 6.0).abs() < 0.01)
            );
            // The plate's upward normal is the lab's +Z (Z up).
            let up = plate.up().unwrap();
            assert!((up[2] - 1.0).abs() < 1e-9, "{up:?}");
            assert_eq!(plate.origin_m, [0.0; 3]);
            assert_eq!(plate.channel_to_si, [1.0, 1.0, 1.0, 1e-3, 1e-3, 1e-3]);
        }
        assert_eq!(t.plates[1].channels, [6, 7, 8, 9, 10, 11]);
    }

    #[test]
    fn jw_peak_vertical_force_is_about_1_2_body_weights() {
        let path = data_or_skip!(JW);
        let t = read_c3d(&path).unwrap();
        let (plate, peak_n) = t.max_vertical_force_n().unwrap();
        println!(
            "JW peak vertical force {peak_n:.1} N on plate {} = {:.3} BW",
            plate + 1,
            peak_n / JW_WEIGHT_N
        );
        assert!((740.0..820.0).contains(&peak_n), "{peak_n}");
        // The reaction on the subject points up: no plate pulls down by more than noise.
        for p in &t.plates {
            let least = p
                .samples(&t.analog, f64::INFINITY)
                .iter()
                .map(|s| s.normal_force_n)
                .fold(f64::INFINITY, f64::min);
            assert!(least > -5.0, "{least}");
        }
    }

    #[test]
    fn jw_cop_stays_on_plate_2_and_under_the_right_foot() {
        let path = data_or_skip!(JW);
        let t = read_c3d(&path).unwrap();
        let plate = &t.plates[1];
        let (heel, toe) = (
            t.markers.index_of("RHeel").unwrap(),
            t.markers.index_of("RToe").unwrap(),
        );
        let tol = 0.010;
        let mut loaded = 0;
        let (mut behind_heel_m, mut off_line_m) = (f64::NEG_INFINITY, 0.0f64);
        for (f, s) in plate.frames(&t.analog, 50.0).iter().enumerate() {
            if s.normal_force_n <= 50.0 {
                continue;
            }
            loaded += 1;
            let cop = s.cop_m.unwrap();
            assert!(
                (-tol..=0.6 + tol).contains(&cop[0]) && (-tol..=0.4 + tol).contains(&cop[1]),
                "frame {f}: {cop:?}"
            );
            assert!((cop[2] + 0.006).abs() < 1e-9);
            // JW walks towards −X: the CoP lies between the toe and heel markers of the right foot.
            let (h, o) = (
                t.markers.get(f, heel).unwrap(),
                t.markers.get(f, toe).unwrap(),
            );
            behind_heel_m = behind_heel_m.max(cop[0] - h[0]);
            assert!(
                cop[0] > o[0] - 0.08,
                "frame {f}: CoP x {} ahead of the toe {}",
                cop[0],
                o[0]
            );
            off_line_m = off_line_m.max((cop[1] - 0.5 * (h[1] + o[1])).abs());
        }
        println!(
            "JW plate 2: {loaded} frames above 50 N; CoP at most {:.0} mm behind RHeel, {:.0} mm off the heel-toe line",
            behind_heel_m * 1e3,
            off_line_m * 1e3
        );
        assert!(loaded >= 80, "{loaded}"); // stance lasts about 0.7 s
        assert!(behind_heel_m < 0.03 && off_line_m < 0.06);
        // Per analog sample the CoP is noisier at light load; count the excursions for the record.
        let outside = plate
            .samples(&t.analog, 50.0)
            .iter()
            .filter_map(|s| s.cop_m)
            .filter(|c| !(-tol..=0.6 + tol).contains(&c[0]) || !(-tol..=0.4 + tol).contains(&c[1]))
            .count();
        println!(
            "JW plate 2: {outside} analog samples above 50 N with the CoP more than 10 mm off the plate"
        );
        assert!(outside <= 5, "{outside}");
    }

    #[test]
    fn jw_plate_2_filtered_reaction() {
        let c3d = data_or_skip!("gc4-jw/jw_ngait_og3.c3d");
        let trial = read_c3d(&c3d).unwrap();
        let plate = &trial.plates[1];
        let samples = plate.frames(&trial.analog, 20.0);
        let w = crate::io::trial::filtered_ground_reaction(
            &samples,
            plate.up().unwrap(),
            plate.centre_m(),
            trial.rate_hz(),
            Some(6.0),
            20.0,
        )
        .unwrap();
        let loaded: Vec<&crate::io::trial::Wrench> = w.iter().flatten().collect();
        let peak = loaded.iter().map(|x| x.force_n.z).fold(0.0, f64::max);
        let raw_peak = samples.iter().map(|s| s.normal_force_n).fold(0.0, f64::max);
        eprintln!(
            "JW plate 2: {} loaded frames, vertical peak {peak:.1} N filtered at 6 Hz ({raw_peak:.1} N raw)",
            loaded.len()
        );
        // Plate 2 spans x 0–0.6 m, y 0–0.4 m: every CoP is on it.
        assert!(
            loaded
                .iter()
                .all(|x| (-0.01..0.61).contains(&x.point_m.x)
                    && (-0.01..0.41).contains(&x.point_m.y))
        );
        assert!(peak > 0.9 * raw_peak && peak <= raw_peak * 1.01);
    }

    #[test]
    fn jw_markers_are_in_metres_and_missing_samples_are_nan() {
        let path = data_or_skip!(JW);
        let t = read_c3d(&path).unwrap();
        let m = &t.markers;
        let lowest = |label: &str| {
            let i = m.index_of(label).unwrap();
            m.trajectory(i)
                .iter()
                .flatten()
                .map(|p| p[2])
                .fold(f64::INFINITY, f64::min)
        };
        for foot in ["RHeel", "RToe", "LHeel", "LToe"] {
            let z = lowest(foot);
            println!("JW {foot}: lowest z {:.1} mm", z * 1e3);
            assert!((0.0..0.06).contains(&z), "{foot}: {z} m");
        }
        let asis = m.index_of("RAsis").unwrap();
        let heights: Vec<f64> = m.trajectory(asis).iter().flatten().map(|p| p[2]).collect();
        let mean = heights.iter().sum::<f64>() / heights.len() as f64;
        assert!(
            (0.8..1.1).contains(&mean),
            "RAsis at {mean} m for a 1.68 m subject"
        );
        // Samples are whole: three finite coordinates or three NaNs, never (0, 0, 0).
        assert!(
            m.positions_m
                .iter()
                .all(|p| p.iter().all(|c| c.is_finite()) || p.iter().all(|c| c.is_nan()))
        );
        assert!(m.positions_m.iter().all(|p| p != &[0.0; 3]));
        // The only missing samples are those of the virtual point Oglobal, stored at exactly
        // (0, 0, 0) like a vendor's "missing".
        let origin = m.index_of("Oglobal").unwrap();
        for f in 0..m.frame_count {
            for k in 0..m.marker_count() {
                assert_eq!(
                    m.get(f, k).is_none(),
                    k == origin,
                    "frame {f} marker {}",
                    m.labels[k]
                );
            }
        }
    }

    #[test]
    fn negative_residuals_and_zero_points_read_as_missing() {
        let path = data_or_skip!(JW);
        let mut bytes = std::fs::read(&path).unwrap();
        let header = raw::read_header(&bytes).unwrap();
        let original = parse_c3d(&path, &bytes).unwrap();
        let (heel, toe) = (
            original.markers.index_of("RHeel").unwrap(),
            original.markers.index_of("RToe").unwrap(),
        );
        let at = point_word(&header, 10, heel, 3);
        bytes[at..at + 4].copy_from_slice(&(-1.0f32).to_le_bytes());
        for word in 0..3 {
            let at = point_word(&header, 20, toe, word);
            bytes[at..at + 4].copy_from_slice(&0.0f32.to_le_bytes());
        }
        let dir = tempfile::tempdir().unwrap();
        let t = read_c3d(&copy_to(&dir, "jw_missing.c3d", &bytes)).unwrap();
        assert_eq!(t.markers.get(10, heel), None);
        assert_eq!(t.markers.get(20, toe), None);
        assert!(
            t.markers.positions_m[10 * 56 + heel]
                .iter()
                .all(|c| c.is_nan())
        );
        // Everything else is untouched.
        let changed = (0..t.markers.positions_m.len())
            .filter(|&i| {
                let (a, b) = (t.markers.positions_m[i], original.markers.positions_m[i]);
                !(a == b || a.iter().chain(&b).all(|c| c.is_nan()))
            })
            .count();
        assert_eq!(changed, 2);
    }

    #[test]
    fn a_bit_flip_in_the_data_section_still_reads() {
        let path = data_or_skip!(JW);
        let mut bytes = std::fs::read(&path).unwrap();
        let header = raw::read_header(&bytes).unwrap();
        let original = parse_c3d(&path, &bytes).unwrap();
        let heel = original.markers.index_of("RHeel").unwrap();
        bytes[point_word(&header, 100, heel, 0) + 3] ^= 0x80; // sign of RHeel x in frame 100
        let analog_at = header.data_offset() + 150 * header.bytes_per_frame() + 56 * 16 + 8 * 4;
        bytes[analog_at + 3] ^= 0x7f; // Fz2 of one analog sample: becomes huge or NaN
        let dir = tempfile::tempdir().unwrap();
        let t = read_c3d(&copy_to(&dir, "jw_flipped_data.c3d", &bytes)).unwrap();
        let (a, b) = (
            t.markers.get(100, heel).unwrap(),
            original.markers.get(100, heel).unwrap(),
        );
        assert!((a[0] + b[0]).abs() < 1e-12 && a[1] == b[1] && a[2] == b[2]);
        assert!(t.analog.samples[8][1500] != original.analog.samples[8][1500]);
        let _ = t.plates[1].frames(&t.analog, DEFAULT_COP_THRESHOLD);
    }

    const DEFAULT_COP_THRESHOLD: f64 = crate::io::trial::DEFAULT_COP_THRESHOLD_N;

    #[test]
    fn truncated_copies_fail_naming_the_file() {
        let path = data_or_skip!(JW);
        let bytes = std::fs::read(&path).unwrap();
        let data = raw::read_header(&bytes).unwrap().data_offset();
        let frame = 56 * 16 + 360 * 4;
        let dir = tempfile::tempdir().unwrap();
        for len in [
            0,
            1,
            300,
            511,
            512,
            515,
            1024,
            5000,
            data - 1,
            data,
            data + 100,
            bytes.len() / 2,
            bytes.len() - frame,
            bytes.len() - 1,
        ] {
            let name = format!("jw_truncated_{len}.c3d");
            let Err(err) = read_c3d(&copy_to(&dir, &name, &bytes[..len])) else {
                panic!("{name} was read without error");
            };
            let message = err.to_string();
            println!("{message}");
            assert!(message.contains(&name), "{message}");
            assert!(matches!(err, C3dError::Truncated { .. }), "{message}");
        }
    }

    #[test]
    fn inconsistent_parameters_fail_with_a_clear_message() {
        let path = data_or_skip!(JW);
        let bytes = std::fs::read(&path).unwrap();
        let header = raw::read_header(&bytes).unwrap();
        let params = raw::read_parameters(&bytes, &header);
        let at = |group: &str, name: &str| params.get(group, name).unwrap().offset;
        let dir = tempfile::tempdir().unwrap();
        let check = |name: &str, edit: &dyn Fn(&mut Vec<u8>), expect: &[&str]| {
            let mut b = bytes.clone();
            edit(&mut b);
            let Err(err) = read_c3d(&copy_to(&dir, name, &b)) else {
                panic!("{name} was read without error");
            };
            let message = err.to_string();
            println!("{message}");
            assert!(message.contains(name), "{message}");
            for e in expect {
                assert!(message.contains(e), "{message} lacks {e:?}");
            }
        };
        check(
            "units.c3d",
            &|b| b[at("POINT", "UNITS")..][..2].copy_from_slice(b"km"),
            &["POINT:UNITS", "\"km\""],
        );
        check(
            "type.c3d",
            &|b| b[at("FORCE_PLATFORM", "TYPE") + 2] = 5,
            &["force plate 2", "TYPE 5"],
        );
        check(
            "channel.c3d",
            &|b| b[at("FORCE_PLATFORM", "CHANNEL")] = 99,
            &["force plate 1", "analog channel 99", "36 analog channels"],
        );
        check(
            "used.c3d",
            &|b| b[at("ANALOG", "USED")] = 35,
            &["ANALOG:USED (35)", "360 analog samples"],
        );
        check(
            "rate.c3d",
            &|b| b[at("POINT", "RATE") + 2] ^= 0x10,
            &["POINT:RATE", "the header says 120 Hz"],
        );
        check(
            "processor.c3d",
            &|b| b[512 + 3] = 0x42,
            &["processor type byte is 0x42"],
        );
        check("magic.c3d", &|b| b[1] = 0x51, &["not a C3D file", "0x51"]);
        // Frames 218..777 instead of 218..508.
        check(
            "frames.c3d",
            &|b| b[at("TRIAL", "ACTUAL_END_FIELD")..][..2].copy_from_slice(&777u16.to_le_bytes()),
            &["truncated", "declare 560 frames"],
        );
    }

    #[test]
    fn a_missing_file_is_an_io_error_naming_it() {
        let err = read_c3d(Path::new("/nonexistent/walk.c3d")).unwrap_err();
        assert!(matches!(err, C3dError::Io { .. }));
        assert!(
            err.to_string()
                .starts_with("/nonexistent/walk.c3d: cannot read"),
            "{err}"
        );
        assert_eq!(err.path(), Path::new("/nonexistent/walk.c3d"));
    }

    #[test]
    fn every_header_bit_flip_reads_or_fails_cleanly() {
        let path = data_or_skip!(JW);
        let bytes = std::fs::read(&path).unwrap();
        let source = Path::new("flip.c3d");
        let (mut ok, mut failed) = (0, 0);
        for byte in (0..24).chain(296..304).chain(512..516) {
            for bit in 0..8 {
                let mut b = bytes.clone();
                b[byte] ^= 1 << bit;
                match parse_c3d(source, &b) {
                    Ok(_) => ok += 1,
                    Err(e) => {
                        failed += 1;
                        assert!(e.to_string().starts_with("flip.c3d: "), "{e}");
                        if byte == 1 {
                            assert!(matches!(e, C3dError::NotC3d { .. }), "{e}");
                        }
                    }
                }
            }
        }
        println!("header bit flips: {ok} still read, {failed} rejected");
        assert!(failed > 0);
    }

    #[test]
    fn random_header_and_parameter_bytes_never_panic() {
        use proptest::prelude::*;
        use proptest::test_runner::{Config, TestRunner};
        let path = data_or_skip!(JW);
        let bytes = std::fs::read(&path).unwrap();
        let parameters_end = raw::read_header(&bytes).unwrap().data_offset();
        let mut runner = TestRunner::new(Config {
            cases: 64,
            failure_persistence: None,
            ..Config::default()
        });
        let edits = proptest::collection::vec((0..parameters_end, any::<u8>()), 1..8);
        runner
            .run(&edits, |edits| {
                let mut b = bytes.clone();
                for (at, value) in edits {
                    b[at] = value;
                }
                if let Err(e) = parse_c3d(Path::new("mutated.c3d"), &b) {
                    prop_assert!(e.to_string().starts_with("mutated.c3d: "), "{}", e);
                }
                Ok(())
            })
            .unwrap();
    }

    #[test]
    fn every_c3d_org_file_loads_or_fails_cleanly() {
        let dir = data_or_skip!("c3d-org");
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        assert!(!files.is_empty());
        // Plate TYPEs of the files known to load.
        let known: &[(&str, &[u16])] = &[
            ("Gait_with_EMG.c3d", &[4, 4]),
            ("Walk1.c3d", &[4, 4]),
            ("admarche2.c3d", &[3]),
            ("gait-pig.c3d", &[2, 2]),
            ("marche281.c3d", &[]),
            ("pyCGM2_lower_limb_CGM24_Walking01.c3d", &[2]),
        ];
        for file in files {
            let name = file.file_name().unwrap().to_string_lossy().to_string();
            let t = match read_c3d(&file) {
                Ok(t) => t,
                Err(e) => {
                    println!("{name}: rejected: {e}");
                    assert!(e.to_string().contains(&name), "{e}");
                    assert!(known.iter().all(|(k, _)| *k != name), "{e}");
                    continue;
                }
            };
            let types: Vec<u16> = t.plates.iter().map(|p| p.plate_type).collect();
            println!(
                "{name}: {} markers × {} frames at {} Hz, {} analog channels at {} Hz, plates {types:?}, {} events, peak {:?} N, {} warnings",
                t.markers.marker_count(),
                t.frame_count(),
                t.rate_hz(),
                t.analog.channel_count(),
                t.analog.rate_hz,
                t.events.len(),
                t.max_vertical_force_n().map(|(_, f)| f.round()),
                t.warnings.len()
            );
            if let Some((_, expected)) = known.iter().find(|(k, _)| *k == name) {
                assert_eq!(&types, expected, "{name}");
            }
            let m = &t.markers;
            assert_eq!(m.positions_m.len(), m.frame_count * m.marker_count());
            assert!(m.positions_m.iter().all(|p| p != &[0.0; 3]));
            assert!(
                t.analog
                    .samples
                    .iter()
                    .all(|c| c.len() == t.frame_count() * t.analog.samples_per_frame)
            );
            let frame_s = 1.0 / t.rate_hz();
            for e in &t.events {
                assert!(
                    e.time_s > t.start_time_s() - frame_s && e.time_s < t.end_time_s() + frame_s,
                    "{name}: {e:?}"
                );
            }
            for (k, p) in t.plates.iter().enumerate() {
                assert!(p.channels.iter().all(|&c| c < t.analog.channel_count()));
                let axes = p.axes().unwrap();
                let centre = p.centre_m();
                let local = |q: [f64; 3]| {
                    let d = [q[0] - centre[0], q[1] - centre[1], q[2] - centre[2]];
                    [0, 1].map(|a| d[0] * axes[a][0] + d[1] * axes[a][1] + d[2] * axes[a][2])
                };
                let half = [0, 1].map(|a| {
                    p.corners_m
                        .iter()
                        .map(|&c| local(c)[a].abs())
                        .fold(0.0, f64::max)
                });
                for (f, s) in p.frames(&t.analog, 50.0).iter().enumerate() {
                    assert!(
                        s.normal_force_n > -20.0,
                        "{name} plate {}: frame {f} pulls {}",
                        k + 1,
                        s.normal_force_n
                    );
                    if let Some(cop) = s.cop_m {
                        let [x, y] = local(cop);
                        assert!(
                            x.abs() <= half[0] + 0.01 && y.abs() <= half[1] + 0.01,
                            "{name} plate {}: frame {f} CoP {cop:?}",
                            k + 1
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn events_come_from_the_event_parameters() {
        let path = data_or_skip!("c3d-org/gait-pig.c3d");
        let t = read_c3d(&path).unwrap();
        assert_eq!(t.events.len(), 9);
        let first = &t.events[0];
        assert_eq!(
            (first.label.as_str(), first.context.as_str()),
            ("Foot Strike", "Left")
        );
        assert!((first.time_s - 0.57).abs() < 1e-6);
        assert!(t.events.windows(2).all(|w| w[0].time_s <= w[1].time_s));
        // Its moment channels are labelled Nm but hold N·mm: the reader says so and corrects.
        assert!(
            t.warnings.iter().any(|w| w.contains("N·mm")),
            "{:?}",
            t.warnings
        );
        assert!(t.plates.iter().all(|p| p.channel_to_si[3..] == [1e-3; 3]));
    }

    /// A small C3D file written from scratch in `processor`'s format: 2 points and 2 analog
    /// channels (2 samples per frame), 3 frames at 50 Hz, float or integer storage, signed or
    /// UNSIGNED analog words. Point 2 is invalid (residual −1) in frame 2.
    fn synthetic(processor: raw::Processor, float: bool, unsigned: bool) -> Vec<u8> {
        use raw::Processor;
        let u16b = |v: u16| match processor {
            Processor::Mips => v.to_be_bytes(),
            _ => v.to_le_bytes(),
        };
        let f32b = |v: f32| match processor {
            Processor::Intel => v.to_le_bytes(),
            Processor::Mips => v.to_be_bytes(),
            Processor::Dec => {
                let le = (4.0 * v).to_le_bytes();
                [le[2], le[3], le[0], le[1]]
            }
        };
        let scale = if float { -0.1 } else { 0.1 };
        let mut b = vec![0u8; 3 * 512];
        b[0] = 2;
        b[1] = 0x50;
        for (word, v) in [(1, 2u16), (2, 4), (3, 1), (4, 3), (8, 4), (9, 2)] {
            b[2 * word..2 * word + 2].copy_from_slice(&u16b(v));
        }
        b[12..16].copy_from_slice(&f32b(scale));
        b[20..24].copy_from_slice(&f32b(50.0));
        b[512 + 2] = 2;
        b[512 + 3] = match processor {
            Processor::Intel => 0x54,
            Processor::Dec => 0x55,
            Processor::Mips => 0x56,
        };
        // Records: (group id, name, type, dims, data); a negative id is a group.
        let ints = |v: &[i16]| v.iter().flat_map(|&x| u16b(x as u16)).collect::<Vec<u8>>();
        let floats = |v: &[f32]| v.iter().flat_map(|&x| f32b(x)).collect::<Vec<u8>>();
        let chars = |t: &str| t.as_bytes().to_vec();
        let format = if unsigned { "UNSIGNED" } else { "SIGNED  " };
        let offsets: [i16; 2] = if unsigned {
            [2048u16 as i16, 0]
        } else {
            [-5, 3]
        };
        type Record<'a> = (i8, &'a str, i8, Vec<u8>, Vec<u8>);
        let records: Vec<Record<'_>> = vec![
            (-1, "POINT", 0, vec![], vec![]),
            (1, "USED", 2, vec![], ints(&[2])),
            (1, "RATE", 4, vec![], floats(&[50.0])),
            (1, "SCALE", 4, vec![], floats(&[scale])),
            (1, "FRAMES", 2, vec![], ints(&[3])),
            (1, "UNITS", -1, vec![2], chars("mm")),
            (1, "LABELS", -1, vec![4, 2], chars("P1  P2  ")),
            (-2, "ANALOG", 0, vec![], vec![]),
            (2, "USED", 2, vec![], ints(&[2])),
            (2, "RATE", 4, vec![], floats(&[100.0])),
            (2, "GEN_SCALE", 4, vec![], floats(&[2.0])),
            (2, "SCALE", 4, vec![2], floats(&[0.5, 0.25])),
            (2, "OFFSET", 2, vec![2], ints(&offsets)),
            (2, "LABELS", -1, vec![2, 2], chars("A1A2")),
            (2, "UNITS", -1, vec![1, 2], chars("VV")),
            (2, "FORMAT", -1, vec![8], chars(format)),
        ];
        let mut section = Vec::new();
        for (k, (id, name, kind, dims, data)) in records.iter().enumerate() {
            section.push(name.len() as u8);
            section.push(*id as u8);
            section.extend(name.as_bytes());
            let mut body = Vec::new();
            if *id > 0 {
                body.push(*kind as u8);
                body.push(dims.len() as u8);
                body.extend(dims);
                body.extend(data);
            }
            body.push(0); // no description
            let next = if k + 1 == records.len() {
                0
            } else {
                body.len() + 2
            };
            section.extend(u16b(next as u16));
            section.extend(body);
        }
        b[512 + 4..512 + 4 + section.len()].copy_from_slice(&section);
        for f in 0..3u16 {
            for point in 0..2u16 {
                let xyz = [1, 2, 3].map(|c| 100 * point + 10 * f + c);
                let residual: i16 = if point == 1 && f == 1 { -1 } else { 4 };
                if float {
                    for c in xyz {
                        b.extend(f32b(f32::from(c) * 0.1));
                    }
                    b.extend(f32b(f32::from(residual)));
                } else {
                    for c in xyz {
                        b.extend(u16b(c));
                    }
                    b.extend(u16b(residual as u16));
                }
            }
            for sample in 0..2 {
                for channel in 0..2 {
                    let word = analog_word(unsigned, f.into(), sample, channel);
                    if float {
                        b.extend(f32b(word as f32));
                    } else {
                        b.extend(u16b(word as i32 as u16));
                    }
                }
            }
        }
        b
    }

    /// The analog word of [`synthetic`]'s frame `f`, sample `s`, channel `c`.
    fn analog_word(unsigned: bool, f: usize, s: usize, c: usize) -> f64 {
        let base = if unsigned { 40_000.0 } else { -300.0 };
        base + (100 * c + 10 * f + s) as f64
    }

    /// The data section decoded for every processor type, float and integer storage, signed and
    /// unsigned analog words, against the values written: exact (the stored numbers and the
    /// scales are binary fractions or integers, the integer scale 0.1 is applied in f32).
    #[test]
    fn every_processor_and_storage_decodes_the_values_written() {
        use raw::Processor;
        for processor in [Processor::Intel, Processor::Dec, Processor::Mips] {
            for float in [true, false] {
                for unsigned in [false, true] {
                    let what = format!("{processor:?} float {float} unsigned {unsigned}");
                    let t = parse_c3d(
                        Path::new("synthetic.c3d"),
                        &synthetic(processor, float, unsigned),
                    )
                    .unwrap_or_else(|e| panic!("{what}: {e}"));
                    assert_eq!(t.markers.labels, ["P1", "P2"], "{what}");
                    assert_eq!(
                        (t.markers.frame_count, t.markers.rate_hz),
                        (3, 50.0),
                        "{what}"
                    );
                    for f in 0..3u16 {
                        for point in 0..2u16 {
                            let got = t.markers.get(f.into(), point.into());
                            if point == 1 && f == 1 {
                                assert_eq!(got, None, "{what}: an invalid sample is missing");
                                continue;
                            }
                            let got = got.unwrap_or_else(|| panic!("{what} frame {f}"));
                            let want = [1, 2, 3].map(|c| {
                                let stored = f32::from(100 * point + 10 * f + c);
                                // Float storage holds stored · 0.1; integers are scaled by 0.1.
                                let mm = stored * 0.1;
                                f64::from(mm) * 1e-3
                            });
                            assert_eq!(got, want, "{what} frame {f} point {point}");
                        }
                    }
                    assert_eq!(t.analog.labels, ["A1", "A2"], "{what}");
                    assert_eq!((t.analog.rate_hz, t.analog.samples_per_frame), (100.0, 2));
                    let offsets = if unsigned { [2048.0, 0.0] } else { [-5.0, 3.0] };
                    let scales = [0.5 * 2.0, 0.25 * 2.0];
                    for c in 0..2 {
                        let want: Vec<f64> = (0..6)
                            .map(|k| {
                                (analog_word(unsigned, k / 2, k % 2, c) - offsets[c]) * scales[c]
                            })
                            .collect();
                        assert_eq!(t.analog.samples[c], want, "{what} channel {c}");
                    }
                }
            }
        }
    }

    /// The header and POINT:RATE / POINT:SCALE must agree; ANALOG:SCALE needs an entry per
    /// channel; analog words need ANALOG:USED.
    #[test]
    fn disagreeing_point_and_analog_parameters_are_named() {
        let b = synthetic(raw::Processor::Intel, false, false);
        let header = raw::read_header(&b).unwrap();
        let params = raw::read_parameters(&b, &header);
        let at = |group: &str, name: &str| params.get(group, name).unwrap().offset;
        let fails = |edit: &dyn Fn(&mut Vec<u8>), expect: &str| {
            let mut c = b.clone();
            edit(&mut c);
            let e = parse_c3d(Path::new("s.c3d"), &c).unwrap_err().to_string();
            assert!(
                e.starts_with("s.c3d: ") && e.contains(expect),
                "{e} lacks {expect:?}"
            );
        };
        fails(
            &|c| c[at("POINT", "SCALE")..][..4].copy_from_slice(&0.2f32.to_le_bytes()),
            "parameter POINT:SCALE: 0.2",
        );
        fails(
            &|c| c[at("POINT", "RATE")..][..4].copy_from_slice(&60f32.to_le_bytes()),
            "parameter POINT:RATE: 60 Hz, but the header says 50 Hz",
        );
        // SCALE's dimension 2 → 1: one entry for two channels.
        fails(
            &|c| c[at("ANALOG", "SCALE") - 1] = 1,
            "parameter ANALOG:SCALE: has 1 entries, fewer than ANALOG:USED (2)",
        );
        fails(
            &|c| c[at("ANALOG", "USED")..][..2].copy_from_slice(&0u16.to_le_bytes()),
            "4 analog samples per frame, but ANALOG:USED is 0",
        );
    }

    #[test]
    fn channel_units_convert_to_si() {
        assert_eq!(plates::channel_to_si("N", false, 1e-3), (1.0, true));
        assert_eq!(plates::channel_to_si("Nmm", true, 1e-3), (1e-3, true));
        assert_eq!(plates::channel_to_si("N.m", true, 1e-3), (1.0, true));
        assert_eq!(plates::channel_to_si("N·mm", true, 1e-3), (1e-3, true));
        assert_eq!(plates::channel_to_si("Volt", false, 1e-3), (1.0, false));
        assert_eq!(plates::channel_to_si("V", true, 1e-2), (1e-2, false));
    }
}
