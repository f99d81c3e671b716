//! C3D motion-capture files into a [`Trial`].
//!
//! # Tour
//! - [`read_c3d`] reads a file, [`parse_c3d`] its bytes; both give a [`Trial`] or a
//!   [`C3dError`] whose message starts with the file name and says what was wrong.
//! - Who reads what. The `c3dio` crate parses the data section: point coordinates, and analog
//!   samples with ANALOG:OFFSET, SCALE and GEN_SCALE applied. It runs under
//!   [`std::panic::catch_unwind`], so a panic inside it becomes [`C3dError::Corrupt`]. genu's
//!   own bounded reader (`raw`) does the rest. It checks the header and section sizes against
//!   the file first, so a corrupt header cannot make c3dio allocate more than the file holds.
//!   It also reads the labels, units, FORCE_PLATFORM and EVENT groups, and the residual words:
//!   c3dio 0.8 drops CAL_MATRIX, takes event times from the header only and saturates float
//!   residual words.
//! - Ground reactions are computed by [`ForcePlate`] from the analog channels, in f64 (not with
//!   c3dio's f32 helpers); its module docs give the plate conventions.
//!
//! # Conversions
//! - Lab frame: the file's own, not rotated (JW: Vicon, Z up, millimetres in the file).
//! - Time: frame `f` is at `(f − 1) / rate` (see [`crate::io::trial`]); event times are the file's
//!   EVENT:TIMES (minutes · 60 + seconds), which use the same origin.
//! - Marker coordinates, plate corners and ORIGIN: POINT:UNITS (`mm`, `cm`, `m`) to metres. A
//!   marker sample is missing (`NaN`) when its residual word is negative, or when it is exactly
//!   (0, 0, 0), which some writers use for "not seen". So a virtual point placed at the lab
//!   origin (JW's `Oglobal`) reads as missing too.
//! - Plate channels: ANALOG:UNITS `N` and `N·mm`/`N·m` (spelt `Nmm`, `N.mm`, `Nm`, …) to N and
//!   N·m. Unknown units are taken as N and N·(POINT unit). Moments 1000 times too large for their
//!   unit (gait-pig.c3d labels N·mm `Nm`, which would put its centre of pressure about 100 m
//!   off the plate) are read as N·mm. Each such repair adds a line to [`Trial::warnings`].
//! - Force plates of TYPE 2, 3 and 4 are supported. A file with any other TYPE is rejected with
//!   [`C3dError::UnsupportedPlate`]; c3dio itself cannot read TYPE 5 and above.
//! - UNSIGNED integer analog words, which c3dio reads as signed, are corrected.

mod plates;
mod raw;

use crate::io::trial::{Analog, Event, ForcePlate, Markers, Subject, Trial};
use raw::{Header, HeaderFault, Parameters};
use std::cell::Cell;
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
    /// The header, parameters or data are inconsistent (or c3dio panicked on them).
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
    let c3d = run_c3dio(&path, &without_events(bytes, &params))?;
    let parsed = Parsed {
        path: &path,
        bytes,
        header: &header,
        params: &params,
        c3d: &c3d,
        frames,
    };
    let mut warnings = Vec::new();
    let length_to_m = point_length_to_m(&parsed, &mut warnings)?;
    let markers = markers(&parsed, length_to_m, &mut warnings)?;
    let analog = analog(&parsed, &mut warnings)?;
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

/// What the conversions read from: the file, its header and parameters, and c3dio's result.
struct Parsed<'a> {
    path: &'a Path,
    bytes: &'a [u8],
    header: &'a Header,
    params: &'a Parameters,
    c3d: &'a c3dio::C3d,
    /// Point frames in the data section.
    frames: usize,
}

/// Checks the frame layout against the file and returns the number of frames c3dio will read.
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
    // c3dio allocates this grid from the header before it looks at the data.
    let grid_bytes = span * header.point_count * std::mem::size_of::<c3dio::MarkerPoint>();
    if grid_bytes > 8 * bytes.len() + (64 << 20) {
        return Err(corrupt(format!(
            "the header declares {span} frames of {} points, far more than the {}-byte file holds",
            header.point_count,
            bytes.len()
        )));
    }
    if let Some(used) = params.int("ANALOG", "USED") {
        let used = usize::from(used as i16 as u16); // as c3dio reads it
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
    // The frame count as c3dio decides it: POINT:FRAMES, then TRIAL:ACTUAL_*_FIELD, then
    // POINT:LONG_FRAMES if larger (counts stored as floats are read as c3dio reads them).
    let count = |group: &str, name: &str| match params.get(group, name).map(|p| &p.value) {
        Some(raw::Value::Floats(v)) => v.first().map(|&f| f as usize),
        Some(_) => params
            .int(group, name)
            .map(|f| usize::from(f as i16 as u16)),
        None => None,
    };
    let mut frames = span;
    let point_frames = count("POINT", "FRAMES").unwrap_or(0);
    if frames != point_frames {
        frames = point_frames;
    }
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
    // c3dio loops over every analog sample slot, even without channels.
    if frames.saturating_mul(header.analog_per_channel) > 64 * bytes.len() {
        return Err(corrupt(format!(
            "{frames} frames of {} analog samples per channel are far more than the file holds",
            header.analog_per_channel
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

/// Rejects plate TYPEs genu does not read, before c3dio fails on them without naming the plate.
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

thread_local! {
    /// Set while c3dio runs on this thread, so that the panic hook stays quiet about it.
    static QUIET: Cell<bool> = const { Cell::new(false) };
}

/// Installs (once) a panic hook that defers to the previous one except on a thread inside c3dio:
/// its panics are reported as [`C3dError::Corrupt`] instead, with the panic message.
fn install_quiet_hook() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET.with(Cell::get) {
                previous(info);
            }
        }));
    });
}

fn run_c3dio(path: &Path, bytes: &[u8]) -> Result<c3dio::C3d, C3dError> {
    install_quiet_hook();
    QUIET.with(|q| q.set(true));
    let result = std::panic::catch_unwind(|| c3dio::C3d::from_bytes(bytes).map_err(Box::new));
    QUIET.with(|q| q.set(false));
    let path = path.to_path_buf();
    match result {
        Ok(Ok(c3d)) => Ok(c3d),
        Ok(Err(e)) => Err(from_c3dio(path, *e)),
        Err(payload) => {
            let message = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            Err(C3dError::Corrupt {
                path,
                reason: decoder_panic_reason(&message),
            })
        }
    }
}

fn from_c3dio(path: PathBuf, e: c3dio::C3dParseError) -> C3dError {
    use c3dio::C3dParseError as E;
    let parameter = |group: &str, name: &str, reason: String| C3dError::Parameter {
        path: path.clone(),
        group: group.to_string(),
        name: name.to_string(),
        reason,
    };
    match e {
        E::ReadError(source) => C3dError::Io { path, source },
        E::InsufficientBlocks(section) => C3dError::Truncated {
            path,
            reason: format!("the file ends before the {section} section"),
        },
        E::ParameterNotFound(group, name) => parameter(&group, &name, "missing".to_string()),
        E::FrameRateMismatch(header, param) => parameter(
            "POINT",
            "RATE",
            format!("{param} Hz, but the header says {header} Hz"),
        ),
        E::ScaleFactorMismatch(header, param) => parameter(
            "POINT",
            "SCALE",
            format!("{param}, but the header says {header}"),
        ),
        E::InvalidData(param, expected) => C3dError::Corrupt {
            path,
            reason: format!(
                "a parameter of dimensions {} is not a valid {expected}",
                if param.dimensions.is_empty() {
                    "(scalar)".to_owned()
                } else {
                    param
                        .dimensions
                        .iter()
                        .map(ToString::to_string)
                        .collect::<Vec<_>>()
                        .join("×")
                }
            ),
        },
        E::AnalogOffsetScaleMismatch => parameter(
            "ANALOG",
            "OFFSET",
            "has a different number of entries than ANALOG:SCALE".to_string(),
        ),
        E::InsufficientAnalogOffsets => parameter(
            "ANALOG",
            "OFFSET",
            "has fewer entries than ANALOG:USED".to_string(),
        ),
        _ => C3dError::Corrupt {
            path,
            reason: "the data section cannot be decoded with the file's header and parameters"
                .to_owned(),
        },
    }
}

/// A panic of the data-section decoder in words, without its internals: the parameter it
/// missed when its message names one (`ParameterNotFound("GROUP", "NAME")`), else what kind of
/// inconsistency it met.
fn decoder_panic_reason(message: &str) -> String {
    if let Some(rest) = message.split("ParameterNotFound(").nth(1) {
        let names: Vec<&str> = rest.split('"').skip(1).step_by(2).take(2).collect();
        if let [group, name] = names[..] {
            return format!(
                "parameter {group}:{name} is missing or unreadable (the parameter section is \
                 corrupt)"
            );
        }
    }
    if message.contains("out of bounds") || message.contains("out of range") {
        "a parameter's declared size does not match the data it describes (the parameter or \
         data section is corrupt)"
            .to_owned()
    } else {
        "the data section cannot be decoded with the file's header and parameters".to_owned()
    }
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
        c3d,
        frames,
    } = *parsed;
    let invalid = raw::invalid_points(bytes, header, frames);
    let points = &c3d.points;
    let count = header.point_count;
    if (points.rows() != frames && count > 0) || (points.cols() != count && frames > 0) {
        return Err(C3dError::Corrupt {
            path: path.to_path_buf(),
            reason: format!(
                "the data section holds {} frames of {} points, the header and parameters declare {frames} of {count}",
                points.rows(),
                points.cols()
            ),
        });
    }
    let rate_hz = f64::from(header.rate_hz);
    if !(rate_hz > 0.0 && rate_hz.is_finite()) {
        return Err(C3dError::Corrupt {
            path: path.to_path_buf(),
            reason: format!("the header's point rate is {rate_hz} Hz"),
        });
    }
    let mut positions_m = Vec::with_capacity(frames * count);
    for f in 0..frames {
        for m in 0..count {
            let p = points.get(f, m).map_or([f64::NAN; 3], |p| {
                let xyz = p.point.map(f64::from);
                let missing = invalid.get(f * count + m).copied().unwrap_or(true)
                    || xyz.iter().all(|&c| c == 0.0)
                    || xyz.iter().any(|c| !c.is_finite());
                if missing {
                    [f64::NAN; 3]
                } else {
                    xyz.map(|c| c * length_to_m)
                }
            });
            positions_m.push(p);
        }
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

fn analog(parsed: &Parsed<'_>, warnings: &mut Vec<String>) -> Result<Analog, C3dError> {
    let Parsed {
        path,
        header,
        params,
        c3d,
        frames,
        ..
    } = *parsed;
    let grid = &c3d.analog;
    let channels = grid.cols();
    let per_frame = header.analog_per_channel;
    if channels > 0 && grid.rows() != frames * per_frame {
        return Err(C3dError::Corrupt {
            path: path.to_path_buf(),
            reason: format!(
                "the data section holds {} analog samples per channel, the header declares {frames} frames × {per_frame}",
                grid.rows()
            ),
        });
    }
    let mut samples: Vec<Vec<f64>> = (0..channels)
        .map(|c| {
            (0..grid.rows())
                .map(|r| grid.get(r, c).copied().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    if let c3dio::AnalogOffset::Unsigned(offsets) = &grid.offset
        && !header.is_float()
    {
        for (c, channel) in samples.iter_mut().enumerate() {
            let scale =
                f64::from(grid.scales.get(c).copied().unwrap_or(0.0)) * f64::from(grid.gen_scale);
            let offset = f64::from(offsets.get(c).copied().unwrap_or(0));
            for v in channel.iter_mut() {
                *v = unsigned_word_value(*v, scale, offset);
            }
        }
    }
    let rate_hz = f64::from(grid.rate);
    let point_rate = f64::from(header.rate_hz);
    if channels > 0 && (rate_hz - point_rate * per_frame as f64).abs() > 1e-3 * rate_hz {
        warnings.push(format!(
            "ANALOG:RATE is {rate_hz} Hz, but {per_frame} samples per {point_rate} Hz frame make {} Hz",
            point_rate * per_frame as f64
        ));
    }
    let mut units = params.string_list("ANALOG", "UNITS");
    units.resize(channels, String::new());
    Ok(Analog {
        labels: labels(
            params.string_list("ANALOG", "LABELS"),
            channels,
            "ANALOG",
            warnings,
        ),
        units,
        rate_hz,
        samples_per_frame: per_frame,
        samples,
    })
}

/// Corrects a value c3dio computed from an UNSIGNED 16-bit word read as signed:
/// `value = (word − offset) · scale`, so a word read as negative lost 65536.
fn unsigned_word_value(value: f64, scale: f64, offset: f64) -> f64 {
    if scale == 0.0 || !value.is_finite() {
        return value;
    }
    let word = value / scale + offset;
    if word < -0.5 {
        value + 65536.0 * scale
    } else {
        value
    }
}

/// The bytes for c3dio, with its event counts set to zero: c3dio 0.8 takes event times from the
/// header only, and indexes the header with EVENT:USED (a panic beyond 51 events). genu reads
/// the events itself ([`events`]).
fn without_events(bytes: &[u8], params: &Parameters) -> Vec<u8> {
    let mut copy = bytes.to_vec();
    copy[300] = 0; // header word 151: number of header events
    copy[301] = 0;
    if let Some(used) = params.get("EVENT", "USED") {
        let n = match used.value {
            raw::Value::Ints(_) => 2,
            raw::Value::Floats(_) => 4,
            _ => 0,
        };
        if let Some(v) = copy.get_mut(used.offset..used.offset + n) {
            v.fill(0);
        }
    }
    copy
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

    #[test]
    fn unsigned_words_read_as_signed_are_corrected() {
        // word 40000 read as −25536, offset 2048, scale 0.5: c3dio gives (−25536 − 2048)·0.5.
        let read = (-25536.0 - 2048.0) * 0.5;
        assert!((unsigned_word_value(read, 0.5, 2048.0) - (40000.0 - 2048.0) * 0.5).abs() < 1e-9);
        let fine = (1000.0 - 2048.0) * 0.5;
        assert!((unsigned_word_value(fine, 0.5, 2048.0) - fine).abs() < 1e-12);
        assert!(unsigned_word_value(3.0, 0.0, 2048.0) == 3.0);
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
