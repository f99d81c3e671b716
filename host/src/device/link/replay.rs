//! `genu stream`: a recorded stream replayed to a device, its answers compared with the same
//! estimator run in-process.
//!
//! # Summary keys (`--json`)
//! - `samples_sent`, `estimates_received` (every `Estimate`, stale repeats included);
//! - `crc_errors`: frames that failed their CRC, on the device (its last `Stats`) and on the
//!   host together;
//! - `dropped`: samples sent that got no answer at all (lost on the link or dropped by the
//!   device's queue);
//! - `late`, `deadline_misses`: the device's counters (its last `Stats`);
//! - `max_abs_diff_vs_inprocess_n`: the largest |device − in-process| over medial, lateral and
//!   total force, the in-process estimator being fed exactly the samples the device solved, in
//!   the device's order (the estimator is stateful: warm starts), so 0 means bit-identical on
//!   the same f32 code.

use std::fmt;
use std::io::Write as _;
use std::path::Path;

use genu_core::config::DeviceConfig;
use genu_core::estimator::Estimator;
use genu_core::wire::{Message, estimate_flags};
use serde::Serialize;

use super::session::FrameSink;
use super::{LinkError, Session, StreamOptions, StreamRecord, TimedSample};
use crate::device::stream::StreamSample;

/// The `--json` summary of `genu stream` (keys in the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReplaySummary {
    /// Samples written to the link.
    pub samples_sent: u64,
    /// Estimates received.
    pub estimates_received: u64,
    /// CRC failures, device and host.
    pub crc_errors: u64,
    /// Samples with no answer.
    pub dropped: u64,
    /// The device's late samples.
    pub late: u64,
    /// The device's deadline misses.
    pub deadline_misses: u64,
    /// Largest difference from the in-process estimator (N).
    pub max_abs_diff_vs_inprocess_n: f64,
}

impl fmt::Display for ReplaySummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "samples sent {}, estimates received {}, no answer {}",
            self.samples_sent, self.estimates_received, self.dropped
        )?;
        writeln!(
            f,
            "link: {} CRC errors; device: {} late, {} deadline misses",
            self.crc_errors, self.late, self.deadline_misses
        )?;
        write!(
            f,
            "max |device − in-process| = {} N",
            self.max_abs_diff_vs_inprocess_n
        )
    }
}

/// The sample rate of a stream from its median interval, which must be 100–1000 Hz (the
/// firmware's tick range).
///
/// # Errors
/// [`LinkError::StreamRate`].
pub fn stream_rate_hz(samples: &[StreamSample]) -> Result<u32, LinkError> {
    let mut dt: Vec<f64> = samples
        .windows(2)
        .map(|w| w[1].time_s - w[0].time_s)
        .collect();
    dt.sort_by(f64::total_cmp);
    let median = dt.get(dt.len() / 2).copied().unwrap_or(0.0);
    let rate = if median > 0.0 {
        (1.0 / median).round()
    } else {
        0.0
    };
    if (100.0..=1000.0).contains(&rate) {
        Ok(rate as u32)
    } else {
        Err(LinkError::StreamRate { rate_hz: rate })
    }
}

/// The stream as the session sends it (time in µs from the file's times).
pub fn timed(samples: &[StreamSample]) -> Vec<TimedSample> {
    let t0 = samples.first().map_or(0.0, |s| s.time_s);
    samples
        .iter()
        .map(|s| TimedSample {
            time_us: ((s.time_s - t0) * 1e6).round().max(0.0) as u64,
            sample: s.sample,
        })
        .collect()
}

/// The largest |device − in-process| force over the fresh (non-stale) answers; the in-process
/// estimator sees those samples in seq order, as the device solved them.
///
/// # Errors
/// The configuration's error (it was validated before, so only if it changed).
pub fn max_abs_diff_vs_in_process<const K: usize, const N: usize>(
    config: &DeviceConfig<K>,
    samples: &[StreamSample],
    record: &StreamRecord,
) -> Result<f64, genu_core::config::ConfigError> {
    let mut estimator = Estimator::<K, N>::new(config)?;
    let mut max = 0.0f64;
    for (answers, sample) in record.answers.iter().zip(samples) {
        for a in answers
            .iter()
            .filter(|a| a.flags & estimate_flags::STALE == 0)
        {
            let e = estimator.step(&sample.sample);
            for (d, h) in [
                (a.medial_n, e.medial_n),
                (a.lateral_n, e.lateral_n),
                (a.total_n, e.total_n),
            ] {
                let diff = (f64::from(d) - f64::from(h)).abs();
                // NaN (never expected) counts as an infinite difference.
                max = if diff.is_nan() {
                    f64::INFINITY
                } else {
                    max.max(diff)
                };
            }
        }
    }
    Ok(max)
}

/// The summary of a finished stream.
pub fn summarize(
    record: &StreamRecord,
    host_crc_errors: u64,
    max_abs_diff_vs_inprocess_n: f64,
) -> ReplaySummary {
    let (crc, late, misses) = match record.device_stats {
        Some(Message::Stats {
            crc_errors,
            late,
            deadline_misses,
            ..
        }) => (
            u64::from(crc_errors),
            u64::from(late),
            u64::from(deadline_misses),
        ),
        _ => (0, 0, 0),
    };
    ReplaySummary {
        samples_sent: record.samples_sent,
        estimates_received: record.estimates_received() as u64,
        crc_errors: crc + host_crc_errors,
        dropped: record.answers.iter().filter(|a| a.is_empty()).count() as u64,
        late,
        deadline_misses: misses,
        max_abs_diff_vs_inprocess_n,
    }
}

/// Uploads `config`, streams `samples` and asks for the final `Stats`.
///
/// # Errors
/// [`LinkError`] from the upload, the stream or the closing `Hello`.
pub fn replay<W: FrameSink, const K: usize>(
    session: &mut Session<W>,
    config: &DeviceConfig<K>,
    samples: &[StreamSample],
    options: &StreamOptions,
    progress: &mut dyn FnMut(u64),
) -> Result<StreamRecord, LinkError> {
    let timeout = std::time::Duration::from_secs(5);
    let mut bytes = vec![0u8; DeviceConfig::<K>::ENCODED_LEN];
    config
        .to_bytes(&mut bytes)
        .map_err(|e| LinkError::ConfigEncode(e.to_string()))?;
    session.upload_config(&bytes, config.config_version, timeout)?;
    let mut record = session.stream(&timed(samples), options, progress)?;
    let (_, stats) = session.hello(timeout)?;
    record.device_stats = Some(stats);
    Ok(record)
}

/// Writes the estimates as CSV: `time_s,seq,medial_n,lateral_n,total_n,status,iterations,
/// solve_cycles,flags`, one row per estimate received (a stale repeat is a second row with the
/// same `seq`), lost samples left out.
///
/// # Errors
/// [`LinkError::Csv`] naming the file.
pub fn write_csv(
    path: &Path,
    samples: &[StreamSample],
    record: &StreamRecord,
) -> Result<(), LinkError> {
    let err = |source| LinkError::Csv {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::create(path).map_err(err)?;
    let mut w = std::io::BufWriter::new(file);
    writeln!(
        w,
        "time_s,seq,medial_n,lateral_n,total_n,status,iterations,solve_cycles,flags"
    )
    .map_err(err)?;
    for (answers, sample) in record.answers.iter().zip(samples) {
        for a in answers {
            writeln!(
                w,
                "{},{},{},{},{},{},{},{},{}",
                sample.time_s,
                a.seq,
                a.medial_n,
                a.lateral_n,
                a.total_n,
                a.status,
                a.iterations,
                a.solve_cycles,
                a.flags
            )
            .map_err(err)?;
        }
    }
    w.flush().map_err(err)
}
