//! `genu demo`: the device in the loop on genu's own fixtures, nothing from the data directory.
//!
//! # Tour
//! - [`DemoInputs::load`] takes the recorded-gait stream and the device configuration built
//!   into genu ([`EMBEDDED_STREAM`], [`EMBEDDED_CONFIG`]), or finds them in a directory
//!   ([`STREAM_FIXTURE`], [`CONFIG_FIXTURE`]), where a missing fixture falls back to
//!   the synthetic gait ([`genu_firmware_sim::gait`]) or the stand-in configuration
//!   ([`genu_core::reduced::stand_in`]) at [`STAND_IN_BODY_WEIGHT_N`], and [`DemoInputs`] says
//!   which was used.
//! - [`run`] starts the firmware loop (`genu-firmware-sim` with the configuration's estimator)
//!   on one end of a pseudo-terminal, uploads the configuration over the other end, and replays
//!   the stream through a seeded [`FaultInjector`] ([`DemoOptions::corruption`] of the sample
//!   frames dropped, bit-flipped, truncated, duplicated or delayed). The answers are compared
//!   with the same estimator run in-process (`link::replay`).
//! - [`DemoReport`]: the link counters ([`ReplaySummary`]), what the injector did, and the peak
//!   medial, lateral and total contact forces in body weights,
//!   `peak_bw = max over solved, fresh estimates of force_n / body_weight_n`
//!   (`body_weight_n` from the configuration's reduced model).
//! - [`write_csv`]: the estimates CSV (`link::replay::write_csv`'s columns); [`forces_bw`] and
//!   [`plot_title`]: what `genu demo` draws, the three forces in body weights over time.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use genu_core::config::DeviceConfig;
use genu_core::estimator::{DEFAULT_GROUPS, DEFAULT_VARIABLES, DefaultEstimator};
use genu_core::reduced::stand_in;
use genu_core::wire::{estimate_flags, estimate_status};
use serde::Serialize;

use crate::device::config::{self as device_config, DeviceConfigError};
use crate::device::fault_injector::{FaultCounts, FaultInjector, FaultRates};
use crate::device::link::replay::{self, ReplaySummary};
use crate::device::link::{self, DeviceOptions, LinkError, Session, StreamOptions, StreamRecord};
use crate::device::stream::{self, StreamError, StreamSample};

/// The recorded-gait stream fixture (JW og3).
pub const STREAM_FIXTURE: &str = "jw-og3-stream.csv";
/// The device configuration fixture (`genu reduce` of JW).
pub const CONFIG_FIXTURE: &str = "jw-og3-device-config.bin";
/// Body weight of the stand-in configuration and synthetic stream used when a fixture is
/// missing (a round adult value, the one genu's firmware tests use).
pub const STAND_IN_BODY_WEIGHT_N: f32 = 700.0;
/// Sample rate of the synthetic fallback stream.
pub const SYNTHETIC_RATE_HZ: u32 = 500;
/// Length of the synthetic fallback stream: two strides of [`genu_firmware_sim::gait`].
pub const SYNTHETIC_SAMPLES: u32 = 1100;
/// Environment variable naming a fixtures directory (`genu demo --fixtures`).
pub const FIXTURES_ENV: &str = "GENU_FIXTURES";
/// [`STREAM_FIXTURE`] as built into genu (the workspace's `fixtures/` at compile time), so an
/// installed `genu demo` needs no files beside it.
pub const EMBEDDED_STREAM: &str = include_str!("../../../fixtures/jw-og3-stream.csv");
/// [`CONFIG_FIXTURE`] as built into genu.
pub const EMBEDDED_CONFIG: &[u8] = include_bytes!("../../../fixtures/jw-og3-device-config.bin");
/// File names of `genu demo`'s outputs in its output directory.
pub const CSV_NAME: &str = "demo-estimates.csv";
/// See [`CSV_NAME`].
pub const PLOT_NAME: &str = "demo-forces.png";

/// Why the demo could not run.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    /// The stream fixture is unreadable or malformed.
    #[error(transparent)]
    Stream(#[from] StreamError),
    /// The configuration fixture is unreadable or rejected.
    #[error(transparent)]
    Config(#[from] DeviceConfigError),
    /// The stand-in or fixture configuration does not make an estimator.
    #[error("the device configuration makes no estimator: {0}")]
    Estimator(genu_core::config::ConfigError),
    /// The link, the upload or the stream failed.
    #[error(transparent)]
    Link(#[from] LinkError),
    /// The corruption rate is not a probability.
    #[error("corruption must be within 0..=1 of the frames, got {0}")]
    Corruption(f64),
    /// The output directory cannot be made.
    #[error("{}: cannot create the output directory: {source}", path.display())]
    OutDir {
        /// The directory.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// No sample was solved, so there is nothing to summarise or draw.
    #[error("no sample of {0} was solved by the device")]
    NothingSolved(String),
}

/// Where an input came from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// A file (a fixture, or one given on the command line).
    File(PathBuf),
    /// genu's built-in stand-in (synthetic gait or stand-in configuration).
    BuiltIn(&'static str),
    /// A fixture built into genu at compile time (its file name).
    Embedded(&'static str),
}

impl std::fmt::Display for Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::File(path) => write!(f, "{}", path.display()),
            Self::BuiltIn(what) => f.write_str(what),
            Self::Embedded(name) => write!(f, "{name} (built into genu)"),
        }
    }
}

/// The demo's stream and configuration, and where they came from.
#[derive(Debug, Clone)]
pub struct DemoInputs {
    /// The stream (100–1000 Hz).
    pub samples: Vec<StreamSample>,
    /// Where it came from.
    pub stream_source: Source,
    /// The configuration (validated).
    pub config: DeviceConfig<DEFAULT_GROUPS>,
    /// Where it came from.
    pub config_source: Source,
}

impl DemoInputs {
    /// The fixtures in `dir`, each replaced by genu's stand-in when its file does not exist
    /// (a fixture that exists but is bad is an error); `None`: the fixtures built into genu
    /// ([`EMBEDDED_STREAM`], [`EMBEDDED_CONFIG`]).
    ///
    /// # Errors
    /// [`DemoError::Stream`] or [`DemoError::Config`] naming the file.
    pub fn load(dir: Option<&Path>) -> Result<Self, DemoError> {
        let Some(dir) = dir else {
            return Ok(Self {
                samples: stream::parse(EMBEDDED_STREAM, Path::new(STREAM_FIXTURE))?,
                stream_source: Source::Embedded(STREAM_FIXTURE),
                config: device_config::decode(EMBEDDED_CONFIG, Path::new(CONFIG_FIXTURE))?,
                config_source: Source::Embedded(CONFIG_FIXTURE),
            });
        };
        let stream_path = dir.join(STREAM_FIXTURE);
        let (samples, stream_source) = if stream_path.is_file() {
            (stream::read(&stream_path)?, Source::File(stream_path))
        } else {
            (
                synthetic_stream(),
                Source::BuiltIn("synthetic gait (genu_firmware_sim::gait), no fixture"),
            )
        };
        let config_path = dir.join(CONFIG_FIXTURE);
        let (config, config_source) = if config_path.is_file() {
            (
                device_config::read::<DEFAULT_GROUPS>(&config_path)?,
                Source::File(config_path),
            )
        } else {
            (
                stand_in::config(STAND_IN_BODY_WEIGHT_N),
                Source::BuiltIn(
                    "stand-in configuration (genu_core::reduced::stand_in), no fixture",
                ),
            )
        };
        Ok(Self {
            samples,
            stream_source,
            config,
            config_source,
        })
    }
}

/// [`SYNTHETIC_SAMPLES`] of the synthetic gait at [`SYNTHETIC_RATE_HZ`] for
/// [`STAND_IN_BODY_WEIGHT_N`].
pub fn synthetic_stream() -> Vec<StreamSample> {
    stream::synthetic_gait(SYNTHETIC_SAMPLES, SYNTHETIC_RATE_HZ, STAND_IN_BODY_WEIGHT_N)
}

/// How the demo runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DemoOptions {
    /// Fraction of the sample frames (host to device) given a fault, spread evenly over drop,
    /// bit flip, truncate, duplicate and delay. The upload and the closing `Hello` go clean.
    pub corruption: f64,
    /// Seed of the fault injector.
    pub seed: u64,
}

impl Default for DemoOptions {
    fn default() -> Self {
        Self {
            corruption: 0.01,
            seed: 2026,
        }
    }
}

/// Peak contact forces in body weights.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PeaksBw {
    /// Medial.
    pub peak_medial_bw: f64,
    /// Lateral.
    pub peak_lateral_bw: f64,
    /// Total.
    pub peak_total_bw: f64,
}

/// What a demo run gives.
#[derive(Debug, Clone)]
pub struct DemoReport {
    /// The link counters and the comparison with the in-process estimator.
    pub summary: ReplaySummary,
    /// What the fault injector did to the sample frames.
    pub faults: FaultCounts,
    /// Peaks over the solved, fresh estimates.
    pub peaks: PeaksBw,
    /// Body weight of the configuration's model (N).
    pub body_weight_n: f32,
    /// Samples answered `SOLVED` (fresh).
    pub solved: u64,
    /// Wall time of the device-in-loop run (upload, stream, closing `Hello`).
    pub wall: Duration,
    /// Everything the device sent back, per sample.
    pub record: StreamRecord,
}

/// Runs the device in the loop on `inputs` (see the [module docs](self)).
///
/// # Errors
/// [`DemoError`]: a bad corruption rate, the pty, the loop, the upload or the stream.
pub fn run(
    inputs: &DemoInputs,
    options: &DemoOptions,
    progress: &mut dyn FnMut(u64),
) -> Result<DemoReport, DemoError> {
    if !(0.0..=1.0).contains(&options.corruption) {
        return Err(DemoError::Corruption(options.corruption));
    }
    // The estimator must accept the configuration before a device is started for it.
    DefaultEstimator::new(&inputs.config).map_err(DemoError::Estimator)?;
    let rate_hz = replay::stream_rate_hz(&inputs.samples)?;
    let start = Instant::now();
    let device = link::spawn_pty_device::<DefaultEstimator>(DeviceOptions::simulated(rate_hz))?;
    let handle = device.handle;
    let tx = FaultInjector::new(device.tx, FaultRates::default(), options.seed);
    let mut session = Session::new(tx, device.rx);
    let outcome = stream_through(&mut session, inputs, options, progress);
    let host_crc = session.counters().crc_errors;
    let faults = session.tx_mut().counts();
    drop(session);
    handle.stop();
    let record = outcome?;
    let wall = start.elapsed();

    let diff = replay::max_abs_diff_vs_in_process::<DEFAULT_GROUPS, DEFAULT_VARIABLES>(
        &inputs.config,
        &inputs.samples,
        &record,
    )
    .map_err(DemoError::Estimator)?;
    let summary = replay::summarize::<DEFAULT_GROUPS, DEFAULT_VARIABLES>(
        &inputs.config,
        &inputs.samples,
        &record,
        host_crc,
        diff,
    )
    .map_err(DemoError::Estimator)?;
    let body_weight_n = inputs.config.model.body_weight_n;
    let (peaks, solved) = peaks_bw(&record, body_weight_n)
        .ok_or_else(|| DemoError::NothingSolved(inputs.stream_source.to_string()))?;
    Ok(DemoReport {
        summary,
        faults,
        peaks,
        body_weight_n,
        solved,
        wall,
        record,
    })
}

/// Upload clean, stream with the faults on, `Hello` clean.
fn stream_through(
    session: &mut Session<FaultInjector<link::PtyTx>>,
    inputs: &DemoInputs,
    options: &DemoOptions,
    progress: &mut dyn FnMut(u64),
) -> Result<StreamRecord, DemoError> {
    let timeout = Duration::from_secs(5);
    let bytes = device_config::to_bytes(&inputs.config, Path::new("device configuration"))?;
    session.upload_config(&bytes, inputs.config.config_version, timeout)?;
    session
        .tx_mut()
        .set_rates(FaultRates::uniform(options.corruption));
    let stream_options = StreamOptions {
        // A loaded machine may starve the device thread: wait this long before counting the
        // samples in flight as lost.
        answer_timeout: Duration::from_millis(500),
        ..StreamOptions::default()
    };
    let mut record = session.stream(&replay::timed(&inputs.samples), &stream_options, progress)?;
    session.tx_mut().set_rates(FaultRates::default());
    let (_, stats) = session.hello(timeout)?;
    record.device_stats = Some(stats);
    Ok(record)
}

/// The solved, fresh estimates: `(seq, medial, lateral, total)` in N.
fn solved(record: &StreamRecord) -> impl Iterator<Item = (usize, [f32; 3])> + '_ {
    record
        .answers
        .iter()
        .enumerate()
        .filter_map(|(seq, answers)| {
            answers
                .iter()
                .find(|a| {
                    a.flags & estimate_flags::STALE == 0 && a.status == estimate_status::SOLVED
                })
                .map(|a| (seq, [a.medial_n, a.lateral_n, a.total_n]))
        })
}

/// Peaks in body weights and the number of solved samples; `None` if none was solved.
fn peaks_bw(record: &StreamRecord, body_weight_n: f32) -> Option<(PeaksBw, u64)> {
    let mut max = [f64::NEG_INFINITY; 3];
    let mut count = 0u64;
    for (_, forces) in solved(record) {
        count += 1;
        for (m, f) in max.iter_mut().zip(forces) {
            *m = m.max(f64::from(f));
        }
    }
    let w = f64::from(body_weight_n);
    (count > 0).then_some((
        PeaksBw {
            peak_medial_bw: max[0] / w,
            peak_lateral_bw: max[1] / w,
            peak_total_bw: max[2] / w,
        },
        count,
    ))
}

/// Writes [`CSV_NAME`] into `dir` (created if needed); returns its path.
///
/// # Errors
/// [`DemoError::OutDir`] or the CSV's [`LinkError::Csv`].
pub fn write_csv(
    dir: &Path,
    inputs: &DemoInputs,
    report: &DemoReport,
) -> Result<PathBuf, DemoError> {
    std::fs::create_dir_all(dir).map_err(|source| DemoError::OutDir {
        path: dir.to_path_buf(),
        source,
    })?;
    let csv = dir.join(CSV_NAME);
    replay::write_csv(&csv, &inputs.samples, &report.record)?;
    Ok(csv)
}

/// The solved, fresh estimates over time (what [`PLOT_NAME`] shows): the samples' times (s)
/// and the medial, lateral and total forces in body weights.
pub fn forces_bw(inputs: &DemoInputs, report: &DemoReport) -> (Vec<f64>, [Vec<f64>; 3]) {
    let w = f64::from(report.body_weight_n);
    let mut x = Vec::new();
    let mut y = [Vec::new(), Vec::new(), Vec::new()];
    for (seq, forces) in solved(&report.record) {
        if let Some(s) = inputs.samples.get(seq) {
            x.push(s.time_s);
            for (curve, f) in y.iter_mut().zip(forces) {
                curve.push(f64::from(f) / w);
            }
        }
    }
    (x, y)
}

/// The title of [`PLOT_NAME`]: `device in the loop:` and the stream's file name.
pub fn plot_title(inputs: &DemoInputs) -> String {
    format!(
        "device in the loop: {}",
        match &inputs.stream_source {
            Source::File(p) => p.file_name().map_or_else(
                || p.display().to_string(),
                |n| n.to_string_lossy().into_owned()
            ),
            Source::BuiltIn(_) => "synthetic gait".to_owned(),
            Source::Embedded(name) => (*name).to_owned(),
        }
    )
}

#[cfg(test)]
mod tests {
    #![allow(clippy::float_cmp)]
    use super::*;
    use genu_core::wire::EstimateReport;

    fn frame(seq: u32, total_n: f32, status: u8, flags: u8) -> EstimateReport {
        EstimateReport {
            seq,
            medial_n: 0.6 * total_n,
            lateral_n: 0.4 * total_n,
            total_n,
            status,
            iterations: 3,
            solve_cycles: 0,
            flags,
        }
    }

    #[test]
    fn peaks_count_only_solved_fresh_estimates() {
        let record = StreamRecord {
            answers: vec![
                vec![frame(0, 700.0, estimate_status::SOLVED, 0)],
                // A stale repeat larger than anything solved must not count.
                vec![
                    frame(1, 1400.0, estimate_status::SOLVED, 0),
                    frame(1, 9000.0, estimate_status::SOLVED, estimate_flags::STALE),
                ],
                vec![frame(2, 5000.0, estimate_status::SAMPLE_REJECTED, 0)],
                vec![],
            ],
            ..StreamRecord::default()
        };
        let (peaks, count) = peaks_bw(&record, 700.0).unwrap();
        assert_eq!(count, 2);
        assert_eq!(peaks.peak_total_bw, 2.0);
        assert_eq!(peaks.peak_medial_bw, f64::from(0.6f32 * 1400.0) / 700.0);
        assert_eq!(peaks.peak_lateral_bw, f64::from(0.4f32 * 1400.0) / 700.0);
        assert!(peaks_bw(&StreamRecord::default(), 700.0).is_none());
    }

    #[test]
    fn missing_fixtures_fall_back_and_bad_ones_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let inputs = DemoInputs::load(Some(dir.path())).unwrap();
        assert!(matches!(inputs.stream_source, Source::BuiltIn(_)));
        assert!(matches!(inputs.config_source, Source::BuiltIn(_)));
        assert_eq!(inputs.samples.len(), SYNTHETIC_SAMPLES as usize);
        std::fs::write(dir.path().join(STREAM_FIXTURE), "time_s\n").unwrap();
        let e = DemoInputs::load(Some(dir.path())).unwrap_err().to_string();
        assert!(e.contains(STREAM_FIXTURE) && e.contains("line 1"), "{e}");
        std::fs::remove_file(dir.path().join(STREAM_FIXTURE)).unwrap();
        std::fs::write(dir.path().join(CONFIG_FIXTURE), b"GENU").unwrap();
        let e = DemoInputs::load(Some(dir.path())).unwrap_err().to_string();
        assert!(e.contains(CONFIG_FIXTURE), "{e}");
    }

    #[test]
    fn the_built_in_fixtures_are_the_workspace_files() {
        let embedded = DemoInputs::load(None).unwrap();
        assert_eq!(embedded.stream_source, Source::Embedded(STREAM_FIXTURE));
        assert_eq!(embedded.config_source, Source::Embedded(CONFIG_FIXTURE));
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures");
        let files = DemoInputs::load(Some(&dir)).unwrap();
        assert!(matches!(files.stream_source, Source::File(_)));
        assert!(matches!(files.config_source, Source::File(_)));
        assert_eq!(embedded.samples, files.samples);
        assert_eq!(embedded.config, files.config);
    }
}
